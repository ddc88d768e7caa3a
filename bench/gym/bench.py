#!/usr/bin/env python3
"""Steps per second of the pmsm_servo Gymnasium environments and of gym-electric-motor's
``env.step``, measured in the same process, with their ratios (issue 12).

Same motor on both sides: paper Table 1, P = 2 (R = 1.47 Ω, L_d = L_q = 5.33 mH,
ψ_p = 0.2244 Wb, J = 1.32e-3 kg·m², B = 0.093e-3 N·m·s/rad), τ = 100 µs per step.

* GEM 3.0.3: ``gem.make("Cont-CC-PMSM-v0", ...)`` with that motor (J split rotor/load as in
  bench/gem/compare.py), its default dopri5 solver, stepped with random actions in its
  action space; an episode end resets (counted in the time).
* Ours, drive mode: ``pmsm_servo/Position-v0`` on ``fig3-drive`` with friction off (GEM has
  no friction model) and ``timing.substeps = 2`` (one RK4 step per 20 kHz current-loop
  sample; bench/gem shows this step size is accurate to ~5e-8 A against a DOP853
  reference): per step the encoder + PLL and sensor noise, the adaptive SMC's reference and
  supervisor, two current-loop samples with the inverter limit, two RK4 steps of the dq
  plant. Random actions in [-1, 1] (residual on top of the adaptive SMC, so the plant stays
  in range).
* Ours, paper mode: ``fig3`` (ideal current source) with friction off as in the drive
  (the same motor as GEM's) and ``timing.integrator = "exact"``: the exact zero-order-hold
  step of the frictionless mechanics, plus the adaptive SMC.
* The vector environment steps N = 64 plants in one call (``PositionVectorEnv``), with its
  default ``copy=True`` (fresh arrays returned every step) and with ``copy=False`` (its own
  buffers returned), with its default ``threads=None`` (it times its steps and keeps the
  faster of serial and 2 threads), serially (``threads=1``) and with ``threads=2`` (the
  calling thread and one helper thread of the environment's, ``crates/crew``, each stepping
  its own half).

Load on a shared machine distorts timings, so the environments are measured in turns: each
of REPEATS rounds times every environment once for about BENCH_SECONDS (default 2) s, and
each rate is the best over the rounds. Two rates are reported: steps per wall-clock second
and per CPU second of the whole process (``time.process_time``: all its threads, so that
the pool thread of ``threads=2`` is counted; CPU time is the work done, whatever the load
let it run). Ratios are against GEM's rate of the same kind.
"""

import argparse
import json
import os
import platform
import time

import numpy as np

import gymnasium
import gym_electric_motor as gem
import gym_electric_motor.physical_systems as ps

import pmsm_servo
from pmsm_servo.gym import PositionEnv, PositionVectorEnv

R, LD, LQ, PSI, P, J, B = 1.47, 5.33e-3, 5.33e-3, 0.2244, 2, 1.32e-3, 0.093e-3
TAU = 1e-4
SECONDS = float(os.environ.get("BENCH_SECONDS", "2"))
REPEATS = 3
N_VEC = 64


def gem_env():
    motor = ps.PermanentMagnetSynchronousMotor(
        motor_parameter=dict(r_s=R, l_d=LD, l_q=LQ, psi_p=PSI, p=P, j_rotor=J / 2),
        limit_values=dict(i=100.0, u=100.0, omega=1000.0),
        nominal_values=dict(i=100.0, u=100.0, omega=1000.0),
    )
    load = ps.PolynomialStaticLoad(load_parameter=dict(a=0.0, b=B, c=0.0, j_load=J / 2), limits=dict(omega=1000.0))
    return gem.make("Cont-CC-PMSM-v0", motor=motor, load=load, supply=ps.IdealVoltageSupply(u_nominal=100.0),
                    ode_solver=ps.ScipyOdeSolver(), tau=TAU)


def time_steps(env, actions, vector=False):
    """(steps per wall-clock second, steps per CPU second) of one run stepping until SECONDS
    of wall time have passed."""
    per_call = actions.shape[1] if vector else 1
    n = 0
    w0, c0 = time.perf_counter(), time.process_time()
    while True:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if not vector and (terminated or truncated):
                env.reset()
        n += len(actions)
        wall = time.perf_counter() - w0
        if wall >= SECONDS:
            break
    cpu = time.process_time() - c0
    return n * per_call / wall, n * per_call / cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/gym")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    load_before = open("/proc/loadavg").read().split()[:3]

    # (label, env, actions, vector)
    cases = []
    env = gem_env()
    acts = rng.uniform(-0.2, 0.2, size=(2000,) + env.action_space.shape).astype(env.action_space.dtype)
    cases.append(("GEM Cont-CC-PMSM-v0 env.step", env, acts, False))
    drive = {"friction.kind": "none", "timing.substeps": 2}
    paper = {"friction.kind": "none", "timing.integrator": "exact"}
    single = rng.uniform(-1, 1, size=(20000, 1)).astype(np.float32)
    batch = rng.uniform(-1, 1, size=(2000, N_VEC, 1)).astype(np.float32)
    for label, scenario, sets in (("drive (fig3-drive)", "fig3-drive", drive), ("paper mode (fig3)", "fig3", paper)):
        made = gymnasium.make("pmsm_servo/Position-v0", scenario=scenario, set=sets, controller="adaptive")
        cases.append((f"ours {label}, gymnasium.make env.step", made, single, False))
        raw = PositionEnv(scenario, set=sets, controller="adaptive")
        cases.append((f"ours {label}, PositionEnv.step (no wrappers)", raw, single, False))
        for copy, threads in ((True, None), (False, None), (True, 1), (False, 1), (True, 2), (False, 2)):
            vec = PositionVectorEnv(N_VEC, scenario, set=sets, controller="adaptive", copy=copy, threads=threads)
            what = f"copy={copy}" + ("" if threads is None else f" threads={threads}")
            cases.append((f"ours {label}, PositionVectorEnv N={N_VEC} {what}", vec, batch, True))

    best = {label: (0.0, 0.0) for label, *_ in cases}
    for rep in range(REPEATS):
        for label, env, actions, vector in cases:
            env.reset(seed=rep)
            wall, cpu = time_steps(env, actions, vector)
            b = best[label]
            best[label] = (max(b[0], wall), max(b[1], cpu))

    gem_wall, gem_cpu = best[cases[0][0]]
    rows = [(k, w, c, w / gem_wall, c / gem_cpu) for k, (w, c) in best.items()]
    print(f"\n{'environment':<72} {'steps/s wall':>13} {'× GEM':>8} {'steps/s CPU':>13} {'× GEM':>8}")
    for k, w, c, rw, rc in rows:
        print(f"{k:<72} {w:>13,.0f} {rw:>8.1f} {c:>13,.0f} {rc:>8.1f}")
    machine = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "python": platform.python_version(),
        "cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?"),
        "cores": os.cpu_count(),
        "load_before": load_before,
        "load_after": open("/proc/loadavg").read().split()[:3],
        "gem": gem.__version__ if hasattr(gem, "__version__") else "3.0.3",
        "pmsm_servo": pmsm_servo.__version__,
        "seconds_per_measurement": SECONDS,
        "rounds": REPEATS,
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"machine": machine,
                   "steps_per_second_wall": {k: w for k, w, *_ in rows},
                   "steps_per_second_cpu": {k: c for k, _, c, *_ in rows},
                   "ratio_vs_gem_wall": {k: rw for k, _, _, rw, _ in rows},
                   "ratio_vs_gem_cpu": {k: rc for k, *_, rc in rows}}, f, indent=2)
    print(f"\n{machine}")


if __name__ == "__main__":
    main()
