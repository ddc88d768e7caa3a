"""Gymnasium environments: position control of a PMSM servo, any scenario as the plant.

``PositionEnv`` (registered as ``pmsm_servo/Position-v0``) and ``PositionVectorEnv`` (N
plants stepped inside Rust in one call) wrap ``pmsm_servo._native.PositionCore``, which
advances the scenario with the simulator's own one-sample step (``pmsm_sim::Stepper``, the
loop body of every ``pmsm run``): events, sensors, reference, supervisor, current limit,
current loop and plant are the scenario's.

**Action**, shape (1,), in [-1, 1]: the q-axis current command as a fraction of the current
limit I_max (``current_limit``, default: the scenario's drive or ideal current limit, else
11.1 A, 3x rated current of the paper's motor): ``i_q* = a·I_max`` (paper mode: the ideal
current source's input; drive: the current loop's reference). With ``controller=NAME`` the
scenario's controller of that name runs in the loop and the action is a *residual* added to
its command: ``i_q* = u_ctrl + a·I_max`` (learning on top of, e.g., the adaptive SMC).
The drive's current limit still applies to the sum.

**Observation**, float32: ``[θ/θ_s, ω/ω_s, θ_d/θ_s, θ̇_d/ω_s, e/θ_s]`` and in a drive also
``[i_d/I_max, i_q/I_max]``, with e = θ_d − θ, the true plant state and the reference at the
time of the next action, θ_s = ``theta_scale`` (rad, default 2π) and ω_s = ``omega_scale``
(rad/s, default 100).

**Reward** per step: ``r = −(e/θ_s)² − λ·a²`` with λ = ``effort_weight`` (default 0.01), e
the tracking error at the start of the step, a the (clipped) action; ``−termination_penalty``
(default 100) on the step that terminates.

**Termination** when the simulator stops the run: divergence (non-finite state or a runaway
bound, ``[limits]``), a controller fault or a supervisor trip (``info["reason"]`` says
which). **Truncation** at the scenario's ``timing.duration``.

**Seeds**: ``reset(seed=s)`` runs the scenario with ``noise.seed = s`` (its sensor noise,
if it has any; the plant starts from the scenario's initial state), so the same seed and
actions give the same rollout, and ``reset(seed=S)`` with the scenario's own seed
reproduces ``pmsm run`` exactly. ``reset()`` without a seed draws the next noise seed from
the environment's generator. The vector environment seeds copy i with ``s + i`` and its
next-step autoreset gives copy i's next episode the seed of its last one plus ``num_envs``.
"""

from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

import gymnasium
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _native

__all__ = ["PositionEnv", "PositionVectorEnv", "register_envs"]

ScenarioLike = Union[str, "_native.Scenario"]


def _scenario(scenario: ScenarioLike, set: Optional[Dict[str, Any]]) -> "_native.Scenario":
    if isinstance(scenario, _native.Scenario):
        return scenario.with_set(set) if set else scenario
    return _native.scenario(scenario, set=set)


def _core(scenario, set, num_envs, controller, current_limit, theta_scale, omega_scale,
          effort_weight, termination_penalty, threads=None):
    return _native.PositionCore(
        _scenario(scenario, set),
        num_envs,
        controller=controller,
        current_limit=current_limit,
        theta_scale=theta_scale,
        omega_scale=omega_scale,
        effort_weight=effort_weight,
        termination_penalty=termination_penalty,
        threads=threads,
    )


def _seed_of(seed: Optional[int], rng: np.random.Generator) -> int:
    """The noise seed of an episode: the given seed, else the next draw of `rng`."""
    return int(seed) if seed is not None else int(rng.integers(0, 2**63 - 1))


class PositionEnv(gymnasium.Env):
    """One servo: see the module docstring for action, observation, reward and episode end.

    ``PositionEnv(scenario="fig3", set=None, controller=None, current_limit=None,
    theta_scale=2π, omega_scale=100.0, effort_weight=0.01, termination_penalty=100.0)``:
    ``scenario`` is a built-in name, a TOML path or a ``pmsm_servo.Scenario``; ``set``
    overrides its values like ``pmsm run --set``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: ScenarioLike = "fig3",
        set: Optional[Dict[str, Any]] = None,
        controller: Union[str, int, None] = None,
        current_limit: Optional[float] = None,
        theta_scale: float = 2 * np.pi,
        omega_scale: float = 100.0,
        effort_weight: float = 0.01,
        termination_penalty: float = 100.0,
        render_mode: Optional[str] = None,
    ):
        self._core = _core(scenario, set, 1, controller, current_limit, theta_scale, omega_scale,
                           effort_weight, termination_penalty)
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self._core.obs_dim,), dtype=np.float32)
        self._step = self._core.step

    @property
    def ts(self) -> float:
        """Sample period T_s of one step, s."""
        return self._core.ts

    @property
    def current_limit(self) -> float:
        """I_max, A: the current of action 1.0."""
        return self._core.current_limit

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        obs = self._core.reset(0, _seed_of(seed, self.np_random))
        return obs, {}

    def step(self, action) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        obs, reward, terminated, truncated = self._step(float(action[0]))
        if terminated:
            return obs, reward, True, truncated, {"reason": self._core.reason(0)}
        return obs, reward, False, truncated, {}

    def state(self) -> Dict[str, float]:
        """The plant at the current time: t (s), theta (rad), omega (rad/s), i_d, i_q (A),
        iq_ref (A, the last command sent)."""
        return self._core.state(0)


class PositionVectorEnv(VectorEnv):
    """``num_envs`` servos stepped inside Rust in one call (Gymnasium's VectorEnv API, next-step
    autoreset). Same arguments as PositionEnv; every copy runs the same scenario.

    The step writes into buffers the environment owns (no allocation in Rust). With
    ``copy=True`` (the default, as in Gymnasium's ``SyncVectorEnv``) ``step`` returns copies
    of them; with ``copy=False`` it returns the buffers themselves, which the next ``step``
    or ``reset`` overwrites (faster; copy what you keep).

    ``threads``: how many threads a step uses, with the GIL released: the calling thread
    and ``threads - 1`` helper threads of the environment (they spin for 50 µs after a step,
    then sleep). ``None`` (default): measured, the faster of serial and parallel on all cores
    (at least 16 plants per thread), re-checked now and then; ``1``: serial. The results do
    not depend on it (bit for bit, tested)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 64,
        scenario: ScenarioLike = "fig3",
        set: Optional[Dict[str, Any]] = None,
        controller: Union[str, int, None] = None,
        current_limit: Optional[float] = None,
        theta_scale: float = 2 * np.pi,
        omega_scale: float = 100.0,
        effort_weight: float = 0.01,
        termination_penalty: float = 100.0,
        copy: bool = True,
        threads: Optional[int] = None,
    ):
        self._core = _core(scenario, set, num_envs, controller, current_limit, theta_scale, omega_scale,
                           effort_weight, termination_penalty, threads)
        self.num_envs = num_envs
        self._copy = bool(copy)
        self._obs = np.zeros((num_envs, self._core.obs_dim), dtype=np.float32)
        self._rewards = np.zeros(num_envs, dtype=np.float64)
        self._terminated = np.zeros(num_envs, dtype=np.bool_)
        self._truncated = np.zeros(num_envs, dtype=np.bool_)
        self._step_all = self._core.step_all
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(self._core.obs_dim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(num_envs, 1), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(num_envs, self._core.obs_dim), dtype=np.float32)

    @property
    def threads(self) -> int:
        """Threads the next step uses (the ``threads`` argument, or the automatic choice)."""
        return self._core.threads

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        first = _seed_of(seed, self.np_random)
        self._obs[...] = self._core.reset_all([(first + i) % 2**64 for i in range(self.num_envs)])
        return (self._obs.copy() if self._copy else self._obs), {}

    def step(self, actions):
        # No copy for a C-contiguous float32 array (the action space's dtype).
        self._step_all(np.ascontiguousarray(actions, dtype=np.float32), self._obs, self._rewards,
                       self._terminated, self._truncated)
        if self._copy:
            return self._obs.copy(), self._rewards.copy(), self._terminated.copy(), self._truncated.copy(), {}
        return self._obs, self._rewards, self._terminated, self._truncated, {}


def register_envs() -> None:
    """Registers ``pmsm_servo/Position-v0`` (gymnasium's plugin entry point calls it)."""
    if "pmsm_servo/Position-v0" not in gymnasium.registry:
        gymnasium.register(
            id="pmsm_servo/Position-v0",
            entry_point="pmsm_servo.gym:PositionEnv",
            vector_entry_point="pmsm_servo.gym:PositionVectorEnv",
        )


register_envs()
