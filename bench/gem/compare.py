#!/usr/bin/env python3
"""Peer cross-check of the pmsm-sim dq plant against gym-electric-motor (GEM).

Both simulators get the same motor (paper Table 1, P = 2) and the same rotor-frame voltage
sequence (u_d, u_q), held constant over each sample of T_s = 1e-4 s, from the same initial
state. Each is compared with a high-accuracy reference (scipy solve_ivp, DOP853, rtol 1e-10,
atol 1e-12, integrated sample by sample on the same equations, paper eqs. 1-9) and with each
other; both are timed on the same machine in the same run.

Two cases:
  const_speed  omega held at OMEGA_FIXED rad/s (GEM: ConstantSpeedLoad; ours: J = inf), so
               only the electrical equations (eqs. 1-5) act; the reference is also checked
               against the exact zero-order-hold solution (matrix exponential), since at
               constant speed the system is linear.
  free         rotor with J and B and no load (GEM: PolynomialStaticLoad(a=0, b=B, c=0));
               full eqs. 1-9.

GEM is driven through its physical system (SynchronousMotorSystem.simulate) directly, not
through a gymnasium env: the env adds reference generation, reward and limit checks, which
would only slow GEM down and stop the run at its limits. Timing GEM's physical system is
therefore an upper bound on GEM's speed.

Usage: compare.py --openloop PATH_TO_BINARY [--out DIR] [--tol-current AMPS]
Exit status 1 if |i_GEM - i_ours| exceeds --tol-current for GEM's default solver (dopri5).
"""

import argparse
import csv
import json
import math
import os
import platform
import subprocess
import sys
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import gym_electric_motor as gem
import gym_electric_motor.physical_systems as ps

# Paper Table 1 motor, P = 2 (SPEC section 1).
R = 1.47  # ohm
LD = 5.33e-3  # H
LQ = 5.33e-3  # H
PSI = 0.2244  # Wb (lambda_af)
P = 2  # pole pairs
J = 1.32e-3  # kg m^2
B = 0.093e-3  # N m s/rad

TS = 1e-4  # s, sample time (voltage held over each sample)
HORIZON = 0.4  # s (two periods of the sequence)
OMEGA_FIXED = 50.0  # rad/s (mechanical) for the constant-speed case
OUR_STEPS = (1e-4, 5e-5, 2.5e-5, 1e-4 / 6, 1.25e-5)  # s, RK4 substep: 1, 2, 4, 6, 8 per sample
# The exponential integrator (pmsm_sim::DqExp: the electrical equations exact at the step's
# frozen speed, the speed's change by a Taylor series): 1 and 2 steps per sample.
OUR_EXP_STEPS = (1e-4, 5e-5)
GEM_REPEATS = 3  # GEM timing: best of this many runs
U_SUP = 100.0  # V, GEM DC-link voltage: phase voltage range +-U_SUP/2 covers |u_dq| <= 25 V


def voltage_sequence(ts=TS, duration=HORIZON):
    """The built-in sequence of crates/sim/examples/openloop.rs (same arithmetic).

    Period 0.2 s: [0,0.02) u=(0,10); [0.02,0.05) (5,24); [0.05,0.08) (-5,-10);
    [0.08,0.2) (3 sin(2 pi 50 t), 12 + 8 sin(2 pi 25 t)).
    """
    n = int(round(duration / ts))
    period = int(round(0.2 / ts))
    u = np.empty((n, 2))
    for k in range(n):
        t = k * ts
        tp = (k % period) * ts
        if tp < 0.02 - 0.5 * ts:
            u[k] = (0.0, 10.0)
        elif tp < 0.05 - 0.5 * ts:
            u[k] = (5.0, 24.0)
        elif tp < 0.08 - 0.5 * ts:
            u[k] = (-5.0, -10.0)
        else:
            u[k] = (3.0 * math.sin(2 * math.pi * 50.0 * t), 12.0 + 8.0 * math.sin(2 * math.pi * 25.0 * t))
    return u


# ---------------------------------------------------------------------------------------
# Reference: the plant equations (paper eqs. 1-9) written out again here, independently of
# both simulators, integrated with a tight-tolerance adaptive solver sample by sample.
# State x = [theta, omega, i_d, i_q].


def rhs(_t, x, ud, uq, fixed_speed):
    theta, omega, i_d, i_q = x
    we = P * omega
    did = (ud - R * i_d + we * LQ * i_q) / LD  # eq. 2
    diq = (uq - R * i_q - we * (LD * i_d + PSI)) / LQ  # eqs. 1, 3-5
    te = 1.5 * P * (PSI * i_q + (LD - LQ) * i_d * i_q)  # eq. 6
    domega = 0.0 if fixed_speed else (te - B * omega) / J  # eq. 7
    return [omega, domega, did, diq]  # eq. 9


def reference(u, x0, fixed_speed):
    out = np.empty((len(u) + 1, 4))
    out[0] = x = np.array(x0, dtype=float)
    for k, (ud, uq) in enumerate(u):
        sol = solve_ivp(
            rhs, (0.0, TS), x, method="DOP853", rtol=1e-10, atol=1e-12, args=(ud, uq, fixed_speed)
        )
        x = sol.y[:, -1]
        out[k + 1] = x
    return out


def exact_const_speed(u, omega):
    """Exact ZOH solution at constant speed: d/dt [i_d, i_q, theta] = A x + Bu u + c."""
    we = P * omega
    a = np.array([[-R / LD, we * LQ / LD], [-we * LD / LQ, -R / LQ]])
    # Augmented system z = [i_d, i_q, u_d, u_q, 1]: dz/dt = M z, input and constant held.
    m = np.zeros((5, 5))
    m[:2, :2] = a
    m[0, 2] = 1 / LD
    m[1, 3] = 1 / LQ
    m[1, 4] = -we * PSI / LQ
    phi = expm(m * TS)
    out = np.zeros((len(u) + 1, 4))
    out[:, 1] = omega
    out[:, 0] = omega * TS * np.arange(len(u) + 1)
    i = np.zeros(2)
    for k, (ud, uq) in enumerate(u):
        i = phi[:2] @ np.array([i[0], i[1], ud, uq, 1.0])
        out[k + 1, 2:] = i
    return out


# ---------------------------------------------------------------------------------------
# GEM


def gem_system(case, solver):
    motor = ps.PermanentMagnetSynchronousMotor(
        motor_parameter=dict(r_s=R, l_d=LD, l_q=LQ, psi_p=PSI, p=P, j_rotor=J / 2),
        # Limits only scale GEM's normalised outputs; this script reads the ODE state.
        limit_values=dict(i=100.0, u=U_SUP, omega=1000.0),
        nominal_values=dict(i=100.0, u=U_SUP, omega=1000.0),
    )
    if case == "const_speed":
        load = ps.ConstantSpeedLoad(omega_fixed=OMEGA_FIXED)
    else:
        # J split evenly between rotor and load (j_load = 0 divides by zero in GEM's
        # PolynomialStaticLoad constructor); J/2 + J/2 == J exactly in binary.
        load = ps.PolynomialStaticLoad(load_parameter=dict(a=0.0, b=B, c=0.0, j_load=J / 2), limits=dict(omega=1000.0))
    return ps.SynchronousMotorSystem(
        converter=ps.ContB6BridgeConverter(),
        motor=motor,
        load=load,
        supply=ps.IdealVoltageSupply(u_nominal=U_SUP),
        ode_solver=solver,
        tau=TS,
        control_space="dq",
    )


GEM_SOLVERS = {
    # GEM's env default (gem.make for the PMSM envs): scipy.integrate.ode dopri5, scipy defaults
    "scipy.ode dopri5 (GEM default)": lambda: ps.ScipyOdeSolver(),
    "scipy.ode dopri5 rtol=1e-3": lambda: ps.ScipyOdeSolver(rtol=1e-3, atol=1e-6),
    "euler (1 step/sample)": lambda: ps.EulerSolver(nsteps=1),
    "euler (10 steps/sample)": lambda: ps.EulerSolver(nsteps=10),
}


def run_gem(case, u, solver_factory):
    """Best wall time of GEM_REPEATS runs (the runs are deterministic and identical)."""
    best = math.inf
    for _ in range(GEM_REPEATS):
        out, wall = run_gem_once(case, u, solver_factory)
        best = min(best, wall)
    return out, best


def run_gem_once(case, u, solver_factory):
    sysm = gem_system(case, solver_factory())
    sysm.reset()
    ode = sysm._ode_solver  # state [omega, i_sd, i_sq, epsilon]; GEM has no public getter
    out = np.empty((len(u) + 1, 4))
    # epsilon is GEM's electrical angle; theta = epsilon / P (unwrapped in the ODE state).
    y = np.asarray(ode.y)
    out[0] = (y[3] / P, y[0], y[1], y[2])
    actions = u / (0.5 * U_SUP)  # Cont-B6C: u_abc = action_abc * U_SUP / 2 (amplitude-invariant)
    t0 = time.perf_counter()
    for k in range(len(u)):
        sysm.simulate(actions[k])
        y = ode.y
        out[k + 1] = (y[3] / P, y[0], y[1], y[2])
    wall = time.perf_counter() - t0
    return out, wall


def run_gem_env(case, u):
    """GEM as a user runs it: gem.make("Cont-CC-PMSM-v0") with its default dopri5 solver,
    reference generator, reward and constraint, stepped with env.step. The env's action is
    abc; the dq voltage is turned into abc at the start-of-sample angle, which is exactly
    what SynchronousMotorSystem does for control_space="dq". Best of GEM_REPEATS runs."""
    motor = ps.PermanentMagnetSynchronousMotor(
        motor_parameter=dict(r_s=R, l_d=LD, l_q=LQ, psi_p=PSI, p=P, j_rotor=J / 2),
        limit_values=dict(i=100.0, u=U_SUP, omega=1000.0),
        nominal_values=dict(i=100.0, u=U_SUP, omega=1000.0),
    )
    if case == "const_speed":
        load = ps.ConstantSpeedLoad(omega_fixed=OMEGA_FIXED)
    else:
        load = ps.PolynomialStaticLoad(load_parameter=dict(a=0.0, b=B, c=0.0, j_load=J / 2), limits=dict(omega=1000.0))
    env = gem.make(
        "Cont-CC-PMSM-v0", motor=motor, load=load, supply=ps.IdealVoltageSupply(u_nominal=U_SUP),
        ode_solver=ps.ScipyOdeSolver(), tau=TS,
    )
    psys = env.unwrapped.physical_system
    actions = u / (0.5 * U_SUP)
    best = math.inf
    for _ in range(GEM_REPEATS):
        env.reset(seed=0)
        ode = psys._ode_solver
        out = np.empty((len(u) + 1, 4))
        y = np.asarray(ode.y)
        out[0] = (y[3] / P, y[0], y[1], y[2])
        t0 = time.perf_counter()
        for k in range(len(u)):
            _, _, terminated, _, _ = env.step(psys.dq_to_abc_space(actions[k], ode.y[3]))
            if terminated:
                raise RuntimeError(f"GEM env terminated at sample {k} (a limit was hit)")
            y = ode.y
            out[k + 1] = (y[3] / P, y[0], y[1], y[2])
        best = min(best, time.perf_counter() - t0)
    env.close()
    return out, best


# ---------------------------------------------------------------------------------------
# Ours


def run_ours(binary, case, input_csv, h_max, out_csv, integrator="rk4"):
    cmd = [binary, "--input", input_csv, "--h-max", repr(h_max), "--output", out_csv, "--min-wall", "1.0"]
    cmd += ["--integrator", integrator]
    if case == "const_speed":
        cmd += ["--omega-fixed", repr(OMEGA_FIXED)]
    line = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.strip()
    fields = dict(f.split("=") for f in line.split()[1:])
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    return data[:, 1:5], float(fields["best_wall_s"]), int(fields["runs"])


def diff(a, b):
    """Max and RMS of a - b per column [theta, omega, i_d, i_q]."""
    d = a - b
    return np.abs(d).max(axis=0), np.sqrt((d**2).mean(axis=0))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--openloop", required=True, help="path to target/release/examples/openloop")
    ap.add_argument("--out", default="out/gem")
    ap.add_argument("--tol-current", type=float, default=1e-5, help="A; GEM default vs ours, i_d and i_q")
    ap.add_argument("--tol-omega", type=float, default=1e-4, help="rad/s; GEM default vs ours")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    u = voltage_sequence()
    n = len(u)
    sim_seconds = n * TS
    input_csv = os.path.join(args.out, "u.csv")
    with open(input_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "u_d", "u_q"])
        for k, (ud, uq) in enumerate(u):
            w.writerow([repr(k * TS), repr(float(ud)), repr(float(uq))])

    results = {"gem_version": gem.__version__ if hasattr(gem, "__version__") else "?", "cases": {}}
    try:
        from importlib.metadata import version

        results["gem_version"] = version("gym-electric-motor")
        results["scipy_version"] = scipy.__version__
        results["numpy_version"] = np.__version__
    except Exception:  # pragma: no cover
        pass
    results["python"] = platform.python_version()
    ok = True
    traces = {}
    for case in ("const_speed", "free"):
        fixed = case == "const_speed"
        x0 = [0.0, OMEGA_FIXED if fixed else 0.0, 0.0, 0.0]
        t0 = time.perf_counter()
        ref = reference(u, x0, fixed)
        ref_wall = time.perf_counter() - t0
        c = {"reference_wall_s": ref_wall, "runs": {}}
        if fixed:
            ex = exact_const_speed(u, OMEGA_FIXED)
            mx, rms = diff(ref, ex)
            c["reference_vs_exact_max"] = mx.tolist()
        runs = {}
        for h in OUR_STEPS:
            name = f"ours RK4 h={h:g}"
            x, best, nruns = run_ours(args.openloop, case, input_csv, h, os.path.join(args.out, f"ours_{case}_{h:g}.csv"))
            runs[name] = (x, best, f"best of {nruns} runs")
        for h in OUR_EXP_STEPS:
            name = f"ours exponential h={h:g}"
            out_csv = os.path.join(args.out, f"ours_{case}_exp_{h:g}.csv")
            x, best, nruns = run_ours(args.openloop, case, input_csv, h, out_csv, "exponential")
            runs[name] = (x, best, f"best of {nruns} runs")
        for name, factory in GEM_SOLVERS.items():
            x, wall = run_gem(case, u, factory)
            runs[name] = (x, wall, f"best of {GEM_REPEATS} runs")
        x, wall = run_gem_env(case, u)
        runs["env.step, dopri5 (gem.make default)"] = (x, wall, f"best of {GEM_REPEATS} runs")
        for name, (x, wall, note) in runs.items():
            mx, rms = diff(x, ref)
            c["runs"][name] = {
                "wall_s": wall,
                "timing": note,
                "sim_s_per_wall_s": sim_seconds / wall,
                "max_err_vs_ref": mx.tolist(),
                "rms_err_vs_ref": rms.tolist(),
            }
        ours = runs["ours RK4 h=0.0001"][0]
        gdef = runs["scipy.ode dopri5 (GEM default)"][0]
        mx, rms = diff(gdef, ours)
        c["gem_default_vs_ours_max"] = mx.tolist()
        c["gem_default_vs_ours_rms"] = rms.tolist()
        c["agreement_ok"] = bool(max(mx[2], mx[3]) <= args.tol_current and mx[1] <= args.tol_omega)
        ok &= c["agreement_ok"]
        results["cases"][case] = c
        traces[case] = (ref, ours, gdef, runs["euler (1 step/sample)"][0])

    results["tol_current_A"] = args.tol_current
    results["tol_omega_rad_s"] = args.tol_omega
    # The example's built-in sequence must be the one written to u.csv (same arithmetic in
    # both languages): the free-rotor run from each must be bit-identical.
    builtin_csv = os.path.join(args.out, "ours_free_builtin.csv")
    subprocess.run(
        [args.openloop, "--duration", repr(HORIZON), "--ts", repr(TS), "--output", builtin_csv, "--min-wall", "0"],
        check=True,
        capture_output=True,
    )
    same = np.array_equal(np.loadtxt(builtin_csv, delimiter=",", skiprows=1)[:, 1:5], traces["free"][1])
    results["builtin_sequence_matches_csv"] = bool(same)
    if not same:
        print("FAIL: openloop's built-in sequence differs from compare.py's voltage_sequence")
        ok = False
    results["sim_seconds"] = sim_seconds
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    print_table(results)
    plot(traces, u, os.path.join(args.out, "overlay.png"))
    if not ok:
        print(f"FAIL: GEM (default solver) and ours differ by more than {args.tol_current} A or {args.tol_omega} rad/s")
        return 1
    print(
        f"OK: GEM (default solver) and ours (h=1e-4) agree within {args.tol_current} A in i_d, i_q and "
        f"{args.tol_omega} rad/s in omega; built-in sequence = CSV sequence"
    )
    return 0


def print_table(results):
    print(
        f"GEM {results.get('gem_version')}, scipy {results.get('scipy_version')}, numpy {results.get('numpy_version')}, "
        f"Python {results['python']}; horizon {results['sim_seconds']:g} s at T_s = {TS:g} s"
    )
    for case, c in results["cases"].items():
        print(f"\n## {case}" + (f" (omega = {OMEGA_FIXED:g} rad/s)" if case == "const_speed" else " (J, B, no load)"))
        print(f"reference: DOP853 rtol 1e-10, {c['reference_wall_s']:.1f} s wall", end="")
        if "reference_vs_exact_max" in c:
            e = c["reference_vs_exact_max"]
            print(f"; vs exact ZOH (expm): max |di_d| {e[2]:.1e} A, |di_q| {e[3]:.1e} A", end="")
        print()
        print(
            "| simulator | max|e i_d| A | max|e i_q| A | max|e omega| rad/s | max|e theta| rad | RMS e i_q A "
            "| sim-s per wall-s | timing |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for name, r in c["runs"].items():
            m, s = r["max_err_vs_ref"], r["rms_err_vs_ref"]
            print(
                f"| {name} | {m[2]:.2e} | {m[3]:.2e} | {m[1]:.2e} | {m[0]:.2e} | {s[3]:.2e} | {r['sim_s_per_wall_s']:.3g} | {r['timing']} |"
            )
        m, s = c["gem_default_vs_ours_max"], c["gem_default_vs_ours_rms"]
        print(
            f"GEM default vs ours (h=1e-4): max |d i_d| {m[2]:.2e} A, |d i_q| {m[3]:.2e} A, |d omega| {m[1]:.2e} rad/s; "
            f"RMS {s[2]:.2e}, {s[3]:.2e}, {s[1]:.2e}"
        )
        for line in speed_summary(c["runs"]):
            print(line)


def current_err(r):
    return max(r["max_err_vs_ref"][2], r["max_err_vs_ref"][3])


def speed_summary(runs):
    """Speed ratios: for each GEM configuration, the fastest of our runs (RK4 or exponential,
    any step size) whose max current error vs the reference is equal or better (issue 11's
    goal is >= 1000x)."""
    ours = {k: r for k, r in runs.items() if k.startswith("ours")}
    lines = []
    for name, g in runs.items():
        if name.startswith("ours"):
            continue
        ok = [(k, r) for k, r in ours.items() if current_err(r) <= current_err(g)]
        if not ok:
            lines.append(f"  vs GEM {name}: none of our step sizes is as accurate")
            continue
        k, r = max(ok, key=lambda kr: kr[1]["sim_s_per_wall_s"])
        ratio = r["sim_s_per_wall_s"] / g["sim_s_per_wall_s"]
        lines.append(
            f"  vs GEM {name} (max current error {current_err(g):.1e} A): {k} "
            f"(error {current_err(r):.1e} A) is {ratio:.0f}x faster"
            + (" [goal 1000x met]" if ratio >= 1000 else " [goal 1000x NOT met]")
        )
    return lines


def plot(traces, u, path):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return
    t = TS * np.arange(len(u) + 1)
    fig, axes = plt.subplots(5, 2, figsize=(12, 12), sharex=True)
    for col, (case, (ref, ours, gdef, geul)) in enumerate(traces.items()):
        axes[0, col].step(t[:-1], u[:, 0], where="post", label="u_d")
        axes[0, col].step(t[:-1], u[:, 1], where="post", label="u_q")
        axes[0, col].set_ylabel("V")
        axes[0, col].set_title(case)
        axes[0, col].legend(loc="upper right")
        for row, (idx, lab) in enumerate(((2, "i_d (A)"), (3, "i_q (A)"), (1, "omega (rad/s)")), start=1):
            ax = axes[row, col]
            ax.plot(t, ref[:, idx], "k-", lw=2.5, alpha=0.35, label="reference (DOP853 1e-10)")
            ax.plot(t, ours[:, idx], "C0-", lw=1, label="pmsm-sim RK4 h=1e-4")
            ax.plot(t, gdef[:, idx], "C1--", lw=1, label="GEM dopri5 (default)")
            ax.plot(t, geul[:, idx], "C3:", lw=1, label="GEM euler")
            ax.set_ylabel(lab)
        axes[1, col].legend(loc="upper right", fontsize=7)
        ax = axes[4, col]
        for x, style, lab in ((ours, "C0-", "pmsm-sim RK4 h=1e-4"), (gdef, "C1--", "GEM dopri5"), (geul, "C3:", "GEM euler")):
            err = np.maximum(np.abs(x[:, 2:4] - ref[:, 2:4]).max(axis=1), 1e-16)
            ax.semilogy(t, err, style, lw=1, label=lab)
        ax.set_ylabel("max(|e i_d|,|e i_q|) (A)")
        ax.legend(loc="lower right", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    print(f"plot: {path}")


if __name__ == "__main__":
    sys.exit(main())
