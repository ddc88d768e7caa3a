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
  reference): per step the encoder + PLL, the adaptive SMC's reference and supervisor, two
  current-loop samples with the inverter limit, two RK4 steps of the dq plant. Random
  actions in [-1, 1] (residual on top of the adaptive SMC, so the plant stays in range).
* Ours, paper mode: the same on ``fig3`` (ideal current source, exact ZOH step).
* The vector environment steps N = 64 plants in one call (``PositionVectorEnv``).

Each measurement is the best of 3 runs of about BENCH_SECONDS (default 2) s.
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
    """Best steps/s over REPEATS runs, each stepping until SECONDS have passed."""
    best = 0.0
    per_call = actions.shape[1] if vector else 1
    for rep in range(REPEATS):
        env.reset(seed=rep)
        n = 0
        t0 = time.perf_counter()
        while True:
            for a in actions:
                _, _, terminated, truncated, _ = env.step(a)
                if not vector and (terminated or truncated):
                    env.reset()
            n += len(actions)
            wall = time.perf_counter() - t0
            if wall >= SECONDS:
                break
        best = max(best, n * per_call / wall)
    return best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/gym")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    results = {}

    env = gem_env()
    acts = rng.uniform(-0.2, 0.2, size=(2000,) + env.action_space.shape).astype(env.action_space.dtype)
    results["GEM Cont-CC-PMSM-v0 env.step"] = time_steps(env, acts)
    env.close()

    drive = {"friction.kind": "none", "timing.substeps": 2}
    single = rng.uniform(-1, 1, size=(20000, 1)).astype(np.float32)
    for label, scenario, sets in (("drive (fig3-drive)", "fig3-drive", drive), ("paper mode (fig3)", "fig3", None)):
        env = gymnasium.make("pmsm_servo/Position-v0", scenario=scenario, set=sets, controller="adaptive")
        results[f"ours {label}, gymnasium.make env.step"] = time_steps(env, single)
        raw = PositionEnv(scenario, set=sets, controller="adaptive")
        results[f"ours {label}, PositionEnv.step (no wrappers)"] = time_steps(raw, single)
        vec = PositionVectorEnv(N_VEC, scenario, set=sets, controller="adaptive")
        batch = rng.uniform(-1, 1, size=(2000, N_VEC, 1)).astype(np.float32)
        results[f"ours {label}, PositionVectorEnv N={N_VEC}"] = time_steps(vec, batch, vector=True)

    gem_rate = results["GEM Cont-CC-PMSM-v0 env.step"]
    rows = [(k, v, v / gem_rate) for k, v in results.items()]
    print(f"\n{'environment':<58} {'steps/s':>12} {'× GEM':>9}")
    for k, v, ratio in rows:
        print(f"{k:<58} {v:>12,.0f} {ratio:>9.1f}")
    machine = {
        "date": time.strftime("%Y-%m-%d"),
        "python": platform.python_version(),
        "cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?"),
        "cores": os.cpu_count(),
        "load": open("/proc/loadavg").read().split()[:3],
        "gem": gem.__version__ if hasattr(gem, "__version__") else "3.0.3",
        "pmsm_servo": pmsm_servo.__version__,
        "seconds_per_measurement": SECONDS,
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"machine": machine, "steps_per_second": results,
                   "ratio_vs_gem": {k: r for k, _, r in rows}}, f, indent=2)
    print(f"\n{machine}")


if __name__ == "__main__":
    main()
