//! The exponential dq integrator (`timing.integrator = "exponential"`, `pmsm_sim::DqExp`)
//! against independent expectations: at constant speed an augmented-matrix exponential
//! summed as a Taylor series here (to convergence), for L_d = L_q and L_d ≠ L_q, complex
//! and real eigenvalues and every branch of the closed form; at ω = 0 the analytic R–L
//! decay; in the free case the order of convergence against RK4 at a tiny step; the
//! configuration rules (typed errors naming `timing.integrator`), and a closed-loop drive
//! run with an event against fine RK4.

mod common;

use common::{base, hold, Pd};
use pmsm_control::Dq;
use pmsm_sim::{
    Action, CurrentMode, DqCurrent, DqPlant, Event, Friction, Integrator, MotorParams, NullSink,
    Param, PlantParams, SimError, Snapshot, StepInput, Stepper, StickSlip, Trace,
};

/// A salient motor with round numbers: R = 2 Ω, L_d = 4 mH, L_q = 8 mH, λ = 0.1 Wb, P = 3,
/// J = 0.01 kg·m², B = 0.02 N·m·s/rad.
fn salient() -> MotorParams {
    MotorParams { r: 2.0, ld: 4e-3, lq: 8e-3, lambda_af: 0.1, pole_pairs: 3, j: 0.01, b: 0.02 }
}

/// exp(hM) for the 3×3 augmented matrix M = [[A, b], [0, 0]] of the frozen-speed electrical
/// equations (eqs. 1–2: x = (i_d, i_q), ẋ = A x + b), by its Taylor series Σ (hM)^k/k!
/// summed until the terms stop changing the sum; applied to (i_d0, i_q0, 1).
fn expm_reference(m: &MotorParams, omega: f64, u: Dq<f64>, x0: [f64; 2], h: f64) -> [f64; 2] {
    let we = m.pole_pairs as f64 * omega;
    let a = [
        [-m.r / m.ld, we * m.lq / m.ld, u.d / m.ld],
        [-we * m.ld / m.lq, -m.r / m.lq, (u.q - we * m.lambda_af) / m.lq],
        [0.0, 0.0, 0.0],
    ];
    let v0 = [x0[0], x0[1], 1.0];
    let (mut term, mut sum) = (v0, v0);
    for k in 1..200 {
        let next: Vec<f64> =
            (0..3).map(|i| (0..3).map(|j| a[i][j] * term[j]).sum::<f64>() * h / k as f64).collect();
        term = [next[0], next[1], next[2]];
        let before = sum;
        for i in 0..3 {
            sum[i] += term[i];
        }
        if k > 5 && sum == before {
            break;
        }
    }
    [sum[0], sum[1]]
}

/// One exponential step of `h` at constant speed (J = ∞) from (θ0, ω, i_d0, i_q0).
fn exp_const(m: &MotorParams, omega: f64, u: Dq<f64>, x0: [f64; 2], h: f64) -> [f64; 4] {
    let mut p = PlantParams::new(m, Friction::None, 0.0);
    p.j = f64::INFINITY;
    let e = p.dq_exp(h);
    let mut x = [0.25, omega, x0[0], x0[1]];
    p.step_dq_exp(&e, &mut x, u, 1);
    x
}

#[test]
fn constant_speed_step_is_the_matrix_exponential() {
    let u = Dq { d: 7.0, q: -12.0 };
    let x0 = [3.0, -5.0];
    // (motor, ω, h): round motor and Table 1 (L_d = L_q); complex eigenvalues via the series
    // (|hδ| ≤ 0.1) and via sin/cos, real eigenvalues (salient, low speed) via the series
    // and via cosh/sinh, and δ ≈ 0.
    let salient_real = 0.5 * (2.0 / 4e-3 - 2.0 / 8e-3); // |ω_e| below this: real eigenvalues
    let cases = [
        (MotorParams::table1(), 50.0, 1e-4),
        (MotorParams::table1(), 900.0, 1e-3),
        (MotorParams::table1(), 0.0, 1e-3),
        (salient(), 40.0, 1e-4),
        (salient(), 400.0, 1e-3),
        (salient(), 10.0, 1e-4),
        (salient(), 10.0, 2e-3),
        (salient(), salient_real / 3.0, 1e-3),
        // Either side of the series / sin-cos switch at |hδ| = 0.1 (ω_e h = 0.0998, 0.1001).
        (MotorParams::table1(), 499.0, 1e-4),
        (MotorParams::table1(), 500.5, 1e-4),
    ];
    for (m, omega, h) in cases {
        let want = expm_reference(&m, omega, u, x0, h);
        let got = exp_const(&m, omega, u, x0, h);
        let scale = want[0].abs().max(want[1].abs()).max(1.0);
        for i in 0..2 {
            let err = (got[2 + i] - want[i]).abs();
            assert!(err <= 4e-15 * scale, "ω={omega} h={h}: {:?} vs {want:?} ({err:e})", got);
        }
        assert_eq!(got[1], omega, "J = ∞ keeps ω");
        assert_eq!(got[0], 0.25 + h * omega);
    }
}

#[test]
fn constant_speed_stays_exact_over_many_steps() {
    // 1000 steps of 100 µs against the reference exponential applied 1000 times: no drift
    // beyond rounding (the step is the exact flow, so errors do not accumulate as h^p).
    for m in [MotorParams::table1(), salient()] {
        let (omega, h, u) = (60.0, 1e-4, Dq { d: 2.0, q: 40.0 });
        let mut p = PlantParams::new(&m, Friction::None, 0.0);
        p.j = f64::INFINITY;
        let e = p.dq_exp(h);
        let mut x = [0.0, omega, 0.0, 0.0];
        let mut r = [0.0, 0.0];
        let mut worst = 0.0f64;
        for _ in 0..1000 {
            p.step_dq_exp(&e, &mut x, u, 1);
            r = expm_reference(&m, omega, u, r, h);
            worst = worst.max((x[2] - r[0]).abs()).max((x[3] - r[1]).abs());
        }
        assert!(worst < 1e-13, "{worst:e}");
        assert!(r[1].abs() > 1.0, "anti-test: the currents moved ({r:?})");
    }
}

#[test]
fn zero_speed_is_the_rl_decay() {
    // ω = 0: the axes decouple, L di/dt = u − R i, i(t) = u/R + (i0 − u/R) e^{−Rt/L}.
    let m = salient();
    let (u, x0, h) = (Dq { d: 3.0, q: -8.0 }, [1.0, 2.0], 3e-3);
    let got = exp_const(&m, 0.0, u, x0, h);
    let decay = |u: f64, i0: f64, l: f64| u / m.r + (i0 - u / m.r) * (-m.r * h / l).exp();
    assert!((got[2] - decay(u.d, x0[0], m.ld)).abs() < 1e-15, "{got:?}");
    assert!((got[3] - decay(u.q, x0[1], m.lq)).abs() < 1e-15, "{got:?}");
}

#[test]
fn stiff_salient_motor_at_rest_is_the_rl_decay() {
    // Real eigenvalues −R/L_d, −R/L_q far apart (h R/L_d up to 735): e^{hm} cosh(hδ) would
    // lose e^{−hR/L_q} to rounding; the step must still be each axis's R–L decay.
    let decay = |u: f64, i0: f64, r: f64, l: f64, h: f64| u / r + (i0 - u / r) * (-r * h / l).exp();
    let (u, x0) = (Dq { d: 3.0, q: -8.0 }, [1.0, 2.0]);
    for (ld, h) in [(2e-6, 1e-4), (2e-5, 1e-3), (1e-4, 1e-2)] {
        let m = MotorParams { ld, lq: 5e-3, ..MotorParams::table1() };
        let got = exp_const(&m, 0.0, u, x0, h);
        let want = [decay(u.d, x0[0], m.r, m.ld, h), decay(u.q, x0[1], m.r, m.lq, h)];
        for i in 0..2 {
            let err = (got[2 + i] - want[i]).abs();
            assert!(err <= 1e-14 * want[i].abs().max(1.0), "L_d={ld} h={h}: {got:?} vs {want:?}");
        }
    }
}

#[test]
fn no_resistance_at_rest_is_the_pure_inductance() {
    // R = 0 (or so small that det = R²/(L_d L_q) underflows) and ω = 0: A = 0, the currents
    // ramp at u/L (di/dt = u/L exactly), with no 0·∞ on the way.
    let (u, x0, h) = (Dq { d: 3.0, q: -8.0 }, [1.0, 2.0], 1e-4);
    for r in [0.0, 1e-170] {
        let m = MotorParams { r, ..salient() };
        let got = exp_const(&m, 0.0, u, x0, h);
        let want = [x0[0] + u.d / m.ld * h, x0[1] + u.q / m.lq * h];
        for i in 0..2 {
            assert!((got[2 + i] - want[i]).abs() <= 1e-14 * want[i].abs(), "R={r}: {got:?}");
        }
    }
}

#[test]
fn friction_set_after_choosing_the_exponential_step_is_integrated_by_rk4() {
    // The exponential step does not model friction: a friction law set through params_mut
    // afterwards must still act (stiction f_e = 2 N·m holds the rotor against ≈ 0.1 N·m).
    let m = MotorParams::table1();
    let stick = Friction::StickSlip(StickSlip::default());
    let mut exp = DqPlant::new(&m, Friction::None, 0.0, 1e-5)
        .with_integrator(Integrator::Exponential)
        .unwrap();
    exp.params_mut().friction = stick.clone();
    let mut rk4 = DqPlant::new(&m, stick, 0.0, 1e-5);
    for p in [&mut exp, &mut rk4] {
        p.apply(Dq { d: 0.0, q: 1.0 }, 1e-3);
    }
    assert_eq!(exp.state(), rk4.state());
    assert!(exp.state().iq > 0.1, "anti-test: the current rose ({:?})", exp.state());
    assert_eq!(exp.state().omega, 0.0, "stiction holds the rotor");
}

/// The free plant (J, B, load) from a moving state over `t_end` with u held: exponential
/// with `n` steps, or RK4 with `n` steps.
fn free_run(m: &MotorParams, integrator: Integrator, n: u32, t_end: f64) -> [f64; 4] {
    let mut p =
        DqPlant::new(m, Friction::None, 0.3, t_end / n as f64).with_integrator(integrator).unwrap();
    p.set_state(pmsm_sim::DqState { theta: 0.5, omega: 30.0, id: -2.0, iq: 6.0 });
    p.apply(Dq { d: -4.0, q: 25.0 }, t_end);
    let s = p.state();
    [s.theta, s.omega, s.id, s.iq]
}

fn max_diff(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn free_rotor_converges_at_order_six() {
    // Global error of the Taylor correction is O(h⁶): halving h divides it by ≈ 64. Steps
    // of 1–4 ms (h|λ| ≈ 0.3–1.2, far above the bench's 0.03) keep it above rounding.
    let t_end = 8e-3;
    for m in [MotorParams::table1(), salient()] {
        let reference = free_run(&m, Integrator::Rk4, 80_000, t_end); // h = 0.1 µs
        let errs: Vec<f64> = [2, 4, 8]
            .iter()
            .map(|&n| max_diff(&free_run(&m, Integrator::Exponential, n, t_end), &reference))
            .collect();
        eprintln!("L_d = {} H: errors at 4, 2, 1 ms steps {errs:?}", m.ld);
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((5.3..7.5).contains(&order), "{errs:?}: order {order}");
        }
        // At the bench's 100 µs the error is near rounding.
        let fine = max_diff(&free_run(&m, Integrator::Exponential, 80, t_end), &reference);
        assert!(fine < 3e-12, "{fine:e}"); // measured 2e-13 / 4e-13
                                           // RK4 at the same 100 µs is far less accurate (the point of the integrator).
        let rk4 = max_diff(&free_run(&m, Integrator::Rk4, 80, t_end), &reference);
        eprintln!("100 µs: exponential {fine:e}, rk4 {rk4:e}");
        assert!(rk4 > 100.0 * fine, "rk4 {rk4:e} vs exponential {fine:e}");
    }
}

fn invalid_path(e: SimError) -> String {
    match e {
        SimError::Invalid { path, .. } => path,
        other => panic!("expected an Invalid error, got {other}"),
    }
}

fn dq(mut cfg: pmsm_sim::SimConfig, integrator: Integrator) -> pmsm_sim::SimConfig {
    cfg.current = CurrentMode::Dq(DqCurrent::default());
    cfg.timing.integrator = integrator;
    cfg
}

#[test]
fn integrator_rules_are_typed_errors_naming_the_field() {
    let ok = dq(base(), Integrator::Exponential);
    assert!(pmsm_sim::Simulation::new(ok).is_ok());
    let mut friction = dq(base(), Integrator::Exponential);
    friction.friction = Friction::StickSlip(StickSlip::default());
    let mut cogging = dq(base(), Integrator::Exponential);
    cogging.cogging = Some(pmsm_sim::Cogging::default());
    let exact_dq = dq(base(), Integrator::Exact);
    let mut ideal = base();
    ideal.timing.integrator = Integrator::Exponential;
    for cfg in [friction, cogging, exact_dq, ideal] {
        let e = pmsm_sim::Simulation::new(cfg).unwrap_err();
        assert_eq!(invalid_path(e), "timing.integrator");
    }
    // The open-loop plant has the same rule, naming its argument.
    let m = MotorParams::table1();
    let stick = Friction::StickSlip(StickSlip::default());
    let e = DqPlant::new(&m, stick, 0.0, 1e-4).with_integrator(Integrator::Exponential);
    assert_eq!(invalid_path(e.unwrap_err()), "integrator");
    let e = DqPlant::new(&m, Friction::None, 0.0, 1e-4).with_integrator(Integrator::Exact);
    assert_eq!(invalid_path(e.unwrap_err()), "integrator");
}

fn drive_trace(integrator: Integrator, substeps: u32) -> Trace {
    let mut cfg = dq(base(), integrator);
    cfg.timing.duration = 0.2;
    cfg.timing.substeps = substeps;
    // R, L and J change mid-run: the exponential step's constants must be rebuilt.
    cfg.events = vec![
        Event { time: 0.05, action: Action::Scale { param: Param::R, factor: 1.5 } },
        Event { time: 0.08, action: Action::Scale { param: Param::L, factor: 0.7 } },
        Event { time: 0.12, action: Action::Scale { param: Param::J, factor: 2.0 } },
    ];
    let sim = pmsm_sim::Simulation::new(cfg).unwrap();
    let mut tr = Trace::new(1);
    let mut reference = hold(1.0);
    sim.run_with_reference(&mut reference, &mut Pd { kp: 30.0, kd: 1.0 }, &mut tr).unwrap();
    tr
}

#[test]
fn closed_loop_drive_with_events_matches_fine_rk4() {
    // The drive (current loop at 20 kHz, 1 exponential step per current sample) against RK4
    // at 1 µs; and RK4 at the default 10 µs for scale.
    let fine = drive_trace(Integrator::Rk4, 100);
    let exp = drive_trace(Integrator::Exponential, 2);
    let rk4 = drive_trace(Integrator::Rk4, 10);
    let dev = |t: &Trace| {
        let th = t.theta().iter().zip(fine.theta()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let iq = t.iq().iter().zip(fine.iq()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        (th, iq)
    };
    let (th, iq) = dev(&exp);
    // Measured θ 6e-15 rad, i_q 1.2e-12 A.
    assert!(th < 6e-14 && iq < 1.2e-11, "exponential: θ {th:e} rad, i_q {iq:e} A");
    let (th_rk4, iq_rk4) = dev(&rk4);
    eprintln!("vs RK4 ×100: exponential θ {th:e} i_q {iq:e}; RK4 ×10 θ {th_rk4:e} i_q {iq_rk4:e}");
    assert!(th <= th_rk4, "exponential {th:e} vs rk4 ×10 {th_rk4:e}");
    assert!((fine.theta().last().unwrap() - 1.0).abs() < 0.05, "anti-test: the drive moved");
}

#[test]
fn a_parameter_change_between_applies_is_used() {
    // DqPlant caches the step's constants; params_mut must invalidate them.
    let m = MotorParams::table1();
    let u = Dq { d: 1.0, q: 15.0 };
    let plant = |r: f64| {
        let mut p = DqPlant::new(&MotorParams { r, ..m }, Friction::None, 0.0, 1e-4)
            .with_integrator(Integrator::Exponential)
            .unwrap();
        p.set_state(pmsm_sim::DqState { theta: 0.0, omega: 20.0, id: 0.5, iq: 3.0 });
        p
    };
    let mut a = plant(m.r);
    a.apply(u, 1e-4);
    a.params_mut().r = 3.0;
    a.apply(u, 1e-4);
    let mut b = plant(3.0);
    let mut first = plant(m.r);
    first.apply(u, 1e-4);
    b.set_state(first.state());
    b.apply(u, 1e-4);
    assert_eq!(a.state(), b.state());
    let mut c = plant(m.r);
    c.apply(u, 1e-4);
    c.apply(u, 1e-4);
    assert_ne!(a.state(), c.state(), "anti-test: R matters");
}

#[test]
fn a_restore_to_before_an_event_rebuilds_the_step_constants() {
    // Save at 40 ms, run past R × 1.5 at 50 ms to 70 ms, restore the 40 ms state and run to
    // 70 ms again: the second pass must repeat the first bit for bit (with the constants of
    // the 70 ms parameters kept, it would integrate 40–50 ms with R × 1.5).
    let mut cfg = dq(base(), Integrator::Exponential);
    cfg.timing.substeps = 2;
    cfg.events = vec![Event { time: 0.05, action: Action::Scale { param: Param::R, factor: 1.5 } }];
    let sim = pmsm_sim::Simulation::new(cfg).unwrap();
    let mut s = Stepper::new(&sim, sim.controller(0).unwrap(), sim.reference().unwrap()).unwrap();
    let input = StepInput::default();
    let run_to = |s: &mut Stepper<_, _>, k: u64| {
        let mut rows = Vec::new();
        while s.tick() < k {
            rows.push(*s.step(&input, &mut NullSink).unwrap());
        }
        rows
    };
    run_to(&mut s, 400);
    let saved = Snapshot::of(&mut s);
    let first = run_to(&mut s, 700);
    saved.restore(&mut s).unwrap();
    assert_eq!(s.tick(), 400);
    let second = run_to(&mut s, 700);
    assert_eq!(first, second);
    assert!(first.iter().any(|r| r.event), "anti-test: the event is in the replayed stretch");
}
