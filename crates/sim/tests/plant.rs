//! The plant against analytic solutions: constant torque (parabola / exponential velocity),
//! locked-rotor RL response, steady speed under constant u_q, energy balance, RK4 order,
//! stick–slip holding.

mod common;

use common::{base, hold, Constant};
use pmsm_control::Dq;
use pmsm_sim::{
    CurrentMode, DqCurrent, DqPlant, DqState, Friction, MotorParams, NullSink, SimConfig,
    Simulation, StickSlip, Trace,
};

fn run_constant(cfg: SimConfig, iq: f64) -> Trace {
    let sim = Simulation::new(cfg).unwrap();
    let mut tr = Trace::new(1);
    sim.run_with_reference(&mut hold(0.0), &mut Constant(iq), &mut tr).unwrap();
    tr
}

#[test]
fn constant_torque_without_damping_is_a_parabola() {
    // B = 0, T_L = 0.5 N·m, i_q = 2 A: α = (K_t·2 − 0.5)/J, θ = θ0 + ω0 t + α t²/2.
    let mut cfg = base();
    cfg.motor.b = 0.0;
    cfg.load.torque = 0.5;
    cfg.initial.theta = 0.3;
    cfg.initial.omega = -1.0;
    cfg.timing.duration = 0.5;
    let tr = run_constant(cfg.clone(), 2.0);
    let alpha = (cfg.motor.kt() * 2.0 - 0.5) / cfg.motor.j;
    for (i, &t) in tr.t.iter().enumerate() {
        let theta = 0.3 - t + 0.5 * alpha * t * t;
        let omega = -1.0 + alpha * t;
        assert!(
            (tr.theta[i] - theta).abs() < 1e-9 * (1.0 + theta.abs()),
            "t = {t}: {} vs {theta}",
            tr.theta[i]
        );
        assert!((tr.omega[i] - omega).abs() < 1e-9 * (1.0 + omega.abs()));
    }
    // Row k is at t = k·Ts exactly (integer ticks).
    assert_eq!(tr.t[4321], 4321.0 * 1e-4);
}

#[test]
fn constant_torque_with_damping_gives_the_exponential_velocity() {
    // J ω̇ = T − B ω: ω = ω∞ + (ω0 − ω∞) e^{−t/τ}, τ = J/B, ω∞ = T/B;
    // θ = θ0 + ω∞ t + (ω0 − ω∞) τ (1 − e^{−t/τ}).
    let mut cfg = base();
    cfg.motor.b = 0.01;
    cfg.load.torque = 0.2;
    cfg.initial.omega = 5.0;
    cfg.timing.duration = 0.6;
    let tr = run_constant(cfg.clone(), 1.0);
    let (j, b) = (cfg.motor.j, cfg.motor.b);
    let torque = cfg.motor.kt() - 0.2;
    let (tau, w_inf) = (j / b, torque / b);
    for i in (0..tr.len()).step_by(97) {
        let t = tr.t[i];
        let e = (-t / tau).exp();
        let omega = w_inf + (5.0 - w_inf) * e;
        let theta = w_inf * t + (5.0 - w_inf) * tau * (1.0 - e);
        assert!((tr.omega[i] - omega).abs() < 1e-9 * omega.abs(), "{} vs {omega}", tr.omega[i]);
        assert!((tr.theta[i] - theta).abs() < 1e-9 * (1.0 + theta.abs()));
    }
}

fn locked(ld: f64, lq: f64) -> DqPlant {
    // An inertia of 1e12 kg·m² holds the rotor: ω stays below 1e-10 rad/s.
    let motor = MotorParams { ld, lq, j: 1e12, ..MotorParams::table1() };
    DqPlant::new(&motor, Friction::None, 0.0, 1e-6)
}

#[test]
fn locked_rotor_voltage_step_is_the_rl_response() {
    // ω = 0: L di/dt = u − R i → i(t) = (u/R)(1 − e^{−tR/L}) on each axis separately.
    let (ld, lq, r) = (4e-3, 6e-3, 1.47);
    let mut p = locked(ld, lq);
    let u = Dq { d: -5.0, q: 12.0 };
    let dt = 2e-4;
    for n in 1..=100 {
        p.apply(u, dt);
        let t = n as f64 * dt;
        let id = u.d / r * (1.0 - (-t * r / ld).exp());
        let iq = u.q / r * (1.0 - (-t * r / lq).exp());
        let s = p.state();
        assert!((s.id - id).abs() < 1e-9, "t = {t}: id {} vs {id}", s.id);
        assert!((s.iq - iq).abs() < 1e-9, "t = {t}: iq {} vs {iq}", s.iq);
        assert!(s.omega.abs() < 1e-8);
    }
}

/// Steady state of eqs. 1–2 and 7 with u_d = 0, u_q = U, T_L = 0, L_d = L_q = L, solved
/// by bisection on ω: i_q = Bω/(1.5Pλ), i_d = ω_e L i_q / R, U = R i_q + ω_e (L i_d + λ).
fn steady_speed(m: &MotorParams, u: f64) -> f64 {
    let p = m.pole_pairs as f64;
    let f = |w: f64| {
        let we = p * w;
        let iq = m.b * w / (1.5 * p * m.lambda_af);
        let id = we * m.lq * iq / m.r;
        m.r * iq + we * (m.ld * id + m.lambda_af) - u
    };
    let (mut lo, mut hi) = (0.0, u / (p * m.lambda_af) * 2.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn constant_uq_reaches_the_analytic_steady_speed() {
    // A large B so that the steady currents are far from zero and i_d ≠ 0 matters.
    let m = MotorParams { b: 5e-3, ..MotorParams::table1() };
    let w = steady_speed(&m, 20.0);
    let mut p = DqPlant::new(&m, Friction::None, 0.0, 1e-5);
    p.apply(Dq { d: 0.0, q: 20.0 }, 1.0);
    let s = p.state();
    assert!((s.omega - w).abs() < 1e-6 * w, "{} vs {w}", s.omega);
    let iq = m.b * w / (1.5 * 2.0 * m.lambda_af);
    assert!((s.iq - iq).abs() < 1e-6);
    assert!(s.id > 0.0 && (s.id - 2.0 * w * m.lq * iq / m.r).abs() < 1e-6);
}

#[test]
fn energy_balance_over_a_dq_run() {
    // Electrical input ∫1.5(u·i) = copper loss ∫1.5R|i|² + mechanical output
    // ∫(Bω + T_L)ω + Δ(½Jω² + ¾(L_d i_d² + L_q i_q²)). Trapezoidal quadrature at 1 µs.
    let m = MotorParams { ld: 4e-3, lq: 7e-3, b: 2e-3, ..MotorParams::table1() };
    let tl = 0.3;
    let mut p = DqPlant::new(&m, Friction::None, tl, 1e-6);
    let dt = 1e-6;
    let stored = |s: &DqState| {
        0.5 * m.j * s.omega * s.omega + 0.75 * (m.ld * s.id * s.id + m.lq * s.iq * s.iq)
    };
    let (mut e_in, mut e_cu, mut e_mech) = (0.0, 0.0, 0.0);
    let s0 = p.state();
    let mut s = s0;
    for n in 0..60_000 {
        let t = n as f64 * dt;
        let u = Dq { d: 3.0 * (300.0 * t).sin(), q: 15.0 + 10.0 * (50.0 * t).cos() };
        p.apply(u, dt);
        let s1 = p.state();
        let avg = |f: &dyn Fn(&DqState) -> f64| 0.5 * (f(&s) + f(&s1)) * dt;
        e_in += avg(&|x| 1.5 * (u.d * x.id + u.q * x.iq));
        e_cu += avg(&|x| 1.5 * m.r * (x.id * x.id + x.iq * x.iq));
        e_mech += avg(&|x| (m.b * x.omega + tl) * x.omega);
        s = s1;
    }
    let de = stored(&s) - stored(&s0);
    let residual = e_in - e_cu - e_mech - de;
    assert!(e_in > 1.0, "the test must move energy: {e_in} J");
    assert!(
        residual.abs() < 1e-6 * e_in,
        "in {e_in}, cu {e_cu}, mech {e_mech}, stored {de}: residual {residual}"
    );
}

#[test]
fn rk4_error_falls_sixteen_fold_per_halving() {
    // Global error at T = 20 ms against a 0.25 µs solution, steps 100, 50, 25 µs.
    let m = MotorParams { ld: 4e-3, lq: 7e-3, b: 2e-3, ..MotorParams::table1() };
    let solve = |h: f64| {
        let mut p = DqPlant::new(&m, Friction::None, 0.3, h);
        for n in 0..200 {
            let t = n as f64 * 1e-4;
            p.apply(Dq { d: 2.0 * (400.0 * t).sin(), q: 30.0 }, 1e-4);
        }
        p.state()
    };
    let r = solve(0.25e-6);
    let err = |s: DqState| {
        ((s.iq - r.iq).powi(2) + (s.id - r.id).powi(2) + (s.omega - r.omega).powi(2)).sqrt()
    };
    let (e1, e2, e3) = (err(solve(1e-4)), err(solve(5e-5)), err(solve(2.5e-5)));
    let (q1, q2) = (e1 / e2, e2 / e3);
    assert!(e1 > 1e-9, "error too small to measure the order: {e1}");
    assert!(
        (12.0..20.0).contains(&q1) && (12.0..20.0).contains(&q2),
        "ratios {q1}, {q2} (errors {e1}, {e2}, {e3})"
    );
}

#[test]
fn stick_slip_holds_the_rotor_below_break_away_torque() {
    let mut cfg = base();
    cfg.friction = Friction::StickSlip(StickSlip::default());
    cfg.timing.duration = 0.2;
    // K_t·2.5 A = 1.68 N·m < f_e = 2 N·m: the rotor does not move at all.
    let tr = run_constant(cfg.clone(), 2.5);
    assert!(tr.theta.iter().all(|&x| x == 0.0) && tr.omega.iter().all(|&x| x == 0.0));
    // 4 A → 2.69 N·m > f_e: breaks away, then slides against Coulomb 0.95 N·m.
    let tr = run_constant(cfg.clone(), 4.0);
    let w_end = *tr.omega.last().unwrap();
    // After break-away the net torque is ≈ 2.69 − 0.95 (Stribeck part decays within
    // ω_s = 0.1 rad/s): ω(0.2 s) ≈ 1.74/J·0.2 = 264 rad/s, within a few per cent.
    let expect = (cfg.motor.kt() * 4.0 - 0.95) / cfg.motor.j * 0.2;
    assert!((w_end - expect).abs() < 0.02 * expect, "{w_end} vs {expect}");

    // A spinning rotor with no drive torque stops and stays stopped (no creep, no chatter).
    cfg.initial.omega = 3.0;
    let tr = run_constant(cfg, 0.0);
    let stop = 0.95_f64.min(2.0); // decelerates at ≥ f_c/J: stopped after ≤ 3·J/0.95 ≈ 4.2 ms
    let k_stop = (3.0 * 1.32e-3 / stop / 1e-4) as usize + 2;
    assert!(tr.omega[k_stop..].iter().all(|&w| w == 0.0), "{:?}", &tr.omega[..k_stop + 5]);
    let th = tr.theta[k_stop];
    assert!(tr.theta[k_stop..].iter().all(|&x| x == th));
}

#[test]
fn dq_mode_without_controller_torque_stays_at_rest() {
    // Zero command through the current loop: i = 0, u = 0, nothing moves.
    let mut cfg = base();
    cfg.current = CurrentMode::Dq(DqCurrent::default());
    cfg.timing.duration = 0.05;
    let sim = Simulation::new(cfg).unwrap();
    let end = sim.run_with_reference(&mut hold(0.0), &mut Constant(0.0), &mut NullSink).unwrap();
    assert_eq!(end.state, DqState::default());
}
