"""Gymnasium environments: check_env, reproducible seeds, random-policy and
controller-in-the-loop rollouts (the latter equal to the scenario's own run), the vector
environment equal to N single ones."""

import gc
import os
import time
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pmsm_servo as ps
from pmsm_servo.gym import PositionEnv, PositionVectorEnv

SHORT = {"timing.duration": 0.2}


@pytest.mark.parametrize("scenario,controller", [("fig3", None), ("fig3-drive", None), ("fig3-drive", "adaptive")])
def test_check_env_passes(scenario, controller):
    env = gymnasium.make("pmsm_servo/Position-v0", scenario=scenario, set=SHORT, controller=controller)
    with warnings.catch_warnings():
        # Normalised observations are unbounded on purpose (Box(-inf, inf)): check_env warns.
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped)
    assert env.observation_space.shape == ((7,) if scenario == "fig3-drive" else (5,))
    assert env.action_space.shape == (1,)


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_same_seed_same_rollout_and_the_seed_matters():
    env = PositionEnv("fig3-drive", set=SHORT, controller="adaptive")
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, size=(500, 1)).astype(np.float32)
    a, b, c = rollout(env, acts, 7), rollout(env, acts, 7), rollout(env, acts, 8)
    np.testing.assert_array_equal(a, b)
    # fig3-drive has sensor noise: another noise seed gives another rollout.
    assert not np.array_equal(a, c)


def test_random_policy_rollout_ends_by_truncation_with_finite_values():
    env = PositionEnv("fig3", set=SHORT)
    env.action_space.seed(3)
    obs, _ = env.reset(seed=0)
    steps, total = 0, 0.0
    while True:
        a = env.action_space.sample()
        obs, r, term, trunc, info = env.step(a)
        steps += 1
        assert np.isfinite(obs).all() and np.isfinite(r) and r <= 0.0
        # The command sent is the action times the current limit (11.1 A without a limit).
        assert env.state()["iq_ref"] == pytest.approx(float(a[0]) * 11.1, rel=1e-6)
        total += r
        if term or trunc:
            break
    assert trunc and not term and steps == round(0.2 / 1e-4)


@pytest.mark.parametrize("scenario,seconds", [("fig3", 1.0), ("fig3-drive", 0.3)])
def test_controller_in_the_loop_with_zero_residual_is_the_scenarios_run(scenario, seconds):
    """With the adaptive SMC in the loop and a zero residual, the environment is the
    scenario's own run: its state after step k is the trace's row k + 1 (same arithmetic)."""
    sets = {"timing.duration": seconds}
    sc = ps.scenario(scenario, set=sets)
    tr = sc.run("adaptive").trace
    seed = 1 if scenario == "fig3-drive" else 0  # fig3-drive's noise.seed
    env = PositionEnv(sc, controller="adaptive")
    env.reset(seed=seed)
    n = len(tr["t"])
    theta = np.empty(n - 1)
    iq = np.empty(n - 1)
    for k in range(n - 1):
        _, r, term, trunc, _ = env.step(np.zeros(1, np.float32))
        s = env.state()
        theta[k], iq[k] = s["theta"], s["iq_ref"]
        assert not term
    np.testing.assert_array_equal(theta, tr["theta"][1:])
    np.testing.assert_array_equal(iq, tr["iq_ref"][:-1])


def test_divergence_terminates_with_the_penalty_and_a_reason():
    env = PositionEnv("fig3", set={"timing.duration": 0.5, "limits.omega": 1.0}, termination_penalty=50.0)
    env.reset(seed=0)
    for _ in range(5000):
        obs, r, term, trunc, info = env.step(np.ones(1, np.float32))
        if term:
            break
    assert term and not trunc and r == -50.0
    assert "diverged" in info["reason"]
    with pytest.raises(ValueError, match="call reset"):
        env.step(np.ones(1, np.float32))


@pytest.mark.parametrize("threads", [None, 1, 2, 3])
def test_vector_env_equals_single_envs_including_autoreset(threads):
    """Serial (1), automatic (None: serial for 5 plants) and parallel steps (2, 3 threads:
    chunks of 2/3 and 1/2/2 plants) all equal 5 independent single environments."""
    n, sets = 5, {"timing.duration": 0.005}  # 50 steps per episode
    vec = PositionVectorEnv(n, "fig3-drive", set=sets, controller="adaptive", threads=threads)
    assert vec.threads == (threads or 1)
    singles = [PositionEnv("fig3-drive", set=sets, controller="adaptive") for _ in range(n)]
    rng = np.random.default_rng(1)
    obs, _ = vec.reset(seed=10)
    ref = np.array([e.reset(seed=10 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(obs, ref)
    done = np.zeros(n, bool)
    for step in range(120):
        a = rng.uniform(-0.5, 0.5, size=(n, 1)).astype(np.float32)
        obs, rew, term, trunc, _ = vec.step(a)
        for i, e in enumerate(singles):
            if done[i]:  # next-step autoreset: the copy restarts with seed + n
                o, _ = e.reset(seed=10 + i + n * ((step + 1) // 51))
                r, te, tt = 0.0, False, False
            else:
                o, r, te, tt, _ = e.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert (rew[i], term[i], trunc[i]) == (r, te, tt)
        done = term | trunc
    assert vec.observation_space.shape == (n, 7)


def test_parallel_vector_step_is_bit_identical_to_the_serial_one():
    """The same rollout stepped by 1, 2 and 4 threads: every observation, reward and flag
    equal bit for bit, through terminations (large actions without a controller trip the
    supervisor or diverge) and autoresets; 130 plants cut into chunks of 65 or 32-33."""
    n, sets = 130, {"timing.duration": 0.003}  # 30 steps per episode
    envs = [PositionVectorEnv(n, "fig3-drive", set=sets, copy=True, threads=t) for t in (1, 2, 4, None)]
    assert [e.threads for e in envs[:3]] == [1, 2, 4]
    first = [e.reset(seed=3)[0] for e in envs]
    for o in first[1:]:
        assert o.tobytes() == first[0].tobytes()
    rng = np.random.default_rng(5)
    ended = 0
    for _ in range(70):
        a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        out = [e.step(a)[:4] for e in envs]
        for o in out[1:]:
            for x, y in zip(o, out[0]):
                assert x.tobytes() == y.tobytes()
        ended += int(out[0][2].sum() + out[0][3].sum())
    assert ended >= n  # every copy ended an episode at least once (autoresets exercised)
    with pytest.raises(ValueError, match="`threads` must be >= 1"):
        PositionVectorEnv(2, "fig3", threads=0)


def _os_threads():
    """Threads of this process, as the OS counts them (Linux)."""
    return len(os.listdir("/proc/self/task"))


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux's /proc")
def test_parallel_step_after_idle_pauses_and_its_threads_end_with_the_env():
    """Through idle pauses far longer than the step threads' 50 µs spin (they sleep), a
    parallel step keeps the results of a serial step (whichever thread steps a piece: that
    sleeping workers wake and take their share is `crates/crew/tests/crew.rs`'s test); the
    threads are started at the first parallel step (threads - 1 of them) and joined when the
    environment is dropped, so making and dropping environments leaks no thread."""
    n, sets = 6, {"timing.duration": 0.002}  # 20 steps per episode: autoresets included
    warm = PositionVectorEnv(n, "fig3-drive", set=sets)  # whatever a first one starts, before counting
    warm.reset(seed=1)
    warm.step(np.zeros((n, 1), np.float32))
    before = _os_threads()
    for _ in range(3):
        par = PositionVectorEnv(n, "fig3-drive", set=sets, controller="adaptive", threads=3)
        ser = PositionVectorEnv(n, "fig3-drive", set=sets, controller="adaptive", threads=1)
        assert par.reset(seed=7)[0].tobytes() == ser.reset(seed=7)[0].tobytes()
        rng = np.random.default_rng(3)
        for step in range(30):
            a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
            for x, y in zip(par.step(a)[:4], ser.step(a)[:4]):
                assert x.tobytes() == y.tobytes()
            if step == 0:
                assert _os_threads() >= before + 2  # the two workers of threads=3
            if step % 10 == 0:
                time.sleep(0.02)  # the workers park; the next step wakes them
        del par, ser
        gc.collect()
        # A joined thread leaves /proc/self/task a moment after `join` returns.
        deadline = time.monotonic() + 2.0
        while _os_threads() != before and time.monotonic() < deadline:
            time.sleep(0.001)
        assert _os_threads() == before


def test_vector_env_without_copies_returns_its_buffers_with_the_same_values():
    n, sets = 3, {"timing.duration": 0.002}  # 20 steps per episode: autoresets included
    a, b = (PositionVectorEnv(n, "fig3-drive", set=sets, controller="adaptive", copy=c) for c in (True, False))
    np.testing.assert_array_equal(a.reset(seed=4)[0], b.reset(seed=4)[0])
    rng = np.random.default_rng(2)
    first = None
    for _ in range(45):
        act = rng.uniform(-1, 1, size=(n, 1))  # float64: converted to the action space's float32
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            np.testing.assert_array_equal(x, y)
        first = first or rb
        assert all(x is y for x, y in zip(rb[:4], first[:4])), "copy=False returns the same buffers"
        assert ra[0] is not a._obs, "copy=True returns copies"
    with pytest.raises(ValueError, match="`actions` has 2 elements, expected 3"):
        a.step(np.zeros((2, 1), np.float32))


def test_make_vec_and_bad_arguments():
    v = gymnasium.make_vec("pmsm_servo/Position-v0", num_envs=3, vectorization_mode="vector_entry_point",
                           scenario="fig3", set=SHORT)
    obs, _ = v.reset(seed=0)
    assert obs.shape == (3, 5)
    with pytest.raises(ValueError, match="theta_scale"):
        PositionEnv("fig3", theta_scale=0.0)
    with pytest.raises(KeyError, match="no controller `x`"):
        PositionEnv("fig3", controller="x")
