//! The plant against analytic solutions: constant torque (parabola / exponential velocity),
//! locked-rotor RL response, steady speed under constant u_q, energy balance, RK4 order,
//! stick–slip holding.

mod common;

use common::{base, hold, Constant};
use pmsm_control::Dq;
use pmsm_sim::{
    CurrentMode, DqCurrent, DqPlant, DqState, Friction, MotorParams, NullSink, PlantParams,
    SimConfig, Simulation, StickSlip, Stribeck, Trace,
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
    for (i, &t) in tr.t().iter().enumerate() {
        let theta = 0.3 - t + 0.5 * alpha * t * t;
        let omega = -1.0 + alpha * t;
        assert!(
            (tr.theta()[i] - theta).abs() < 1e-9 * (1.0 + theta.abs()),
            "t = {t}: {} vs {theta}",
            tr.theta()[i]
        );
        assert!((tr.omega()[i] - omega).abs() < 1e-9 * (1.0 + omega.abs()));
    }
    // Row k is at t = k·Ts exactly (integer ticks).
    assert_eq!(tr.t()[4321], 4321.0 * 1e-4);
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
        let t = tr.t()[i];
        let e = (-t / tau).exp();
        let omega = w_inf + (5.0 - w_inf) * e;
        let theta = w_inf * t + (5.0 - w_inf) * tau * (1.0 - e);
        assert!((tr.omega()[i] - omega).abs() < 1e-9 * omega.abs(), "{} vs {omega}", tr.omega()[i]);
        assert!((tr.theta()[i] - theta).abs() < 1e-9 * (1.0 + theta.abs()));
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

/// Steady state of eqs. 1–2 and 7 with u_d = 0, u_q = U, L_d = L_q = L and a constant
/// opposing torque `t0` (load, or Coulomb friction at ω ≫ ω_s), solved by bisection on ω:
/// i_q = (Bω + t0)/(1.5Pλ), i_d = ω_e L i_q / R, U = R i_q + ω_e (L i_d + λ).
fn steady_speed(m: &MotorParams, u: f64, t0: f64) -> f64 {
    let p = m.pole_pairs as f64;
    let f = |w: f64| {
        let we = p * w;
        let iq = (m.b * w + t0) / (1.5 * p * m.lambda_af);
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
    let w = steady_speed(&m, 20.0, 0.0);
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
    assert!(tr.theta().iter().all(|&x| x == 0.0) && tr.omega().iter().all(|&x| x == 0.0));
    // 4 A → 2.69 N·m > f_e: breaks away, then slides against Coulomb 0.95 N·m.
    let tr = run_constant(cfg.clone(), 4.0);
    let w_end = *tr.omega().last().unwrap();
    // After break-away the net torque is ≈ 2.69 − 0.95 (Stribeck part decays within
    // ω_s = 0.1 rad/s): ω(0.2 s) ≈ 1.74/J·0.2 = 264 rad/s, within a few per cent.
    let expect = (cfg.motor.kt() * 4.0 - 0.95) / cfg.motor.j * 0.2;
    assert!((w_end - expect).abs() < 0.02 * expect, "{w_end} vs {expect}");

    // A spinning rotor with no drive torque stops and stays stopped (no creep, no chatter).
    cfg.initial.omega = 3.0;
    let tr = run_constant(cfg, 0.0);
    let stop = 0.95_f64.min(2.0); // decelerates at ≥ f_c/J: stopped after ≤ 3·J/0.95 ≈ 4.2 ms
    let k_stop = (3.0 * 1.32e-3 / stop / 1e-4) as usize + 2;
    assert!(tr.omega()[k_stop..].iter().all(|&w| w == 0.0), "{:?}", &tr.omega()[..k_stop + 5]);
    let th = tr.theta()[k_stop];
    assert!(tr.theta()[k_stop..].iter().all(|&x| x == th));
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

/// A motor with round numbers for hand computation: R = 2 Ω, L_d = 4 mH, L_q = 8 mH,
/// λ = 0.1 Wb, P = 3, J = 0.01 kg·m², B = 0.02 N·m·s/rad.
fn hand_motor() -> MotorParams {
    MotorParams { r: 2.0, ld: 4e-3, lq: 8e-3, lambda_af: 0.1, pole_pairs: 3, j: 0.01, b: 0.02 }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

#[test]
fn equation_functions_match_eqs_1_2_6_7_by_hand() {
    let p = PlantParams::new(&hand_motor(), Friction::None, 0.5);
    // Eq. 8: K_t = 1.5·3·0.1 = 0.45 N·m/A.
    assert!(close(p.kt(), 0.45));
    // Eq. 6 at i_d = −2, i_q = 4: 1.5·3·[0.1·4 + (4e-3 − 8e-3)·(−2)·4] = 4.5·0.432 = 1.944.
    assert!(close(p.torque(-2.0, 4.0), 1.944));
    // Eq. 7 at ω = 10: T_a = 1.944 − 0.02·10 − 0.5 = 1.244, ω̇ = 1.244/0.01 = 124.4.
    assert!(close(p.applied_torque(1.944, 10.0), 1.244));
    assert!(close(p.accel(1.944, 10.0), 124.4));
    // Eqs. 9, 11 (ideal mode) at ω = 10, i_q = 4: [10, (0.45·4 − 0.2 − 0.5)/0.01 = 110].
    let d = p.ideal_rhs(&[1.0, 10.0], 4.0);
    assert!(close(d[0], 10.0) && close(d[1], 110.0), "{d:?}");
    // Eqs. 1, 2 at ω = 10 (ω_e = 30), i = (−2, 4), u = (3, 20):
    //   di_d/dt = (3 + 2·2 + 30·8e-3·4)/4e-3 = 7.96/4e-3 = 1990,
    //   di_q/dt = (20 − 2·4 − 30·(4e-3·(−2) + 0.1))/8e-3 = 9.24/8e-3 = 1155.
    let d = p.dq_rhs(&[1.0, 10.0, -2.0, 4.0], Dq { d: 3.0, q: 20.0 });
    for (got, want) in d.iter().zip([10.0, 124.4, 1990.0, 1155.0]) {
        assert!(close(*got, want), "{d:?}");
    }
    // With Stribeck friction (SPEC §1): T_f = [f_c + (f_e − f_c) e^{−(ω/ω_s)²}] tanh(ω/ε).
    let st = Stribeck { fc: 0.2, fe: 0.4, omega_s: 1.0, eps: 0.5 };
    let pf = PlantParams::new(&hand_motor(), Friction::Stribeck(st), 0.5);
    for w in [10.0_f64, 0.5, -0.3] {
        let tf = (0.2 + 0.2 * (-(w * w)).exp()) * (w / 0.5).tanh();
        let ta = 1.944 - 0.02 * w - 0.5;
        assert!(close(pf.accel(1.944, w), (ta - tf) / 0.01), "ω = {w}");
        let d = pf.dq_rhs(&[0.0, w, -2.0, 4.0], Dq { d: 3.0, q: 20.0 });
        assert!(close(d[1], (ta - tf) / 0.01), "ω = {w}");
        let d = pf.ideal_rhs(&[0.0, w], 4.0);
        assert!(close(d[1], (1.8 - 0.02 * w - 0.5 - tf) / 0.01), "ω = {w}");
    }
    // Stick–slip at rest with |T_a| ≤ f_e: friction balances T_a, ω̇ = 0; beyond f_e the
    // rotor breaks away with f_e opposing T_a.
    let ss = StickSlip { fc: 0.2, fe: 0.4, omega_s: 1.0, window: 1e-3 };
    let ps = PlantParams::new(&hand_motor(), Friction::StickSlip(ss), 0.0);
    assert_eq!(ps.accel(0.3, 0.0), 0.0);
    assert!(close(ps.accel(1.0, 0.0), (1.0 - 0.4) / 0.01));
    assert!(close(ps.accel(-1.0, 0.0), (-1.0 + 0.4) / 0.01));
}

#[test]
fn dq_plant_state_time_and_torque_accessors() {
    let mut p = DqPlant::new(&hand_motor(), Friction::None, 0.5, 1e-5);
    assert_eq!((p.state(), p.time()), (DqState::default(), 0.0));
    let s = DqState { theta: 1.0, omega: 10.0, id: -2.0, iq: 4.0 };
    p.set_state(s);
    assert_eq!(p.state(), s);
    assert!(close(p.torque(), 1.944)); // eq. 6, as above
                                       // A non-positive dt changes nothing.
    p.apply(Dq { d: 3.0, q: 20.0 }, 0.0);
    p.apply(Dq { d: 3.0, q: 20.0 }, -1.0);
    assert_eq!((p.state(), p.time()), (s, 0.0));
    // One tiny step from the set state: (x(dt) − x(0))/dt = the hand-computed rates of
    // eqs. 9, 7, 2, 1 above, up to the O(dt) second-order term (≤ 3e-5 relative here).
    let dt = 1e-7;
    p.apply(Dq { d: 3.0, q: 20.0 }, dt);
    let x = p.state();
    let rates = [(x.theta - 1.0) / dt, (x.omega - 10.0) / dt, (x.id + 2.0) / dt, (x.iq - 4.0) / dt];
    for (got, w) in rates.iter().zip([10.0, 124.4, 1990.0, 1155.0]) {
        assert!((got - w).abs() < 1e-4 * w.abs(), "{rates:?}");
    }
    p.apply(Dq { d: 0.0, q: 0.0 }, 2e-3);
    assert!((p.time() - (dt + 2e-3)).abs() < 1e-18);
    assert_eq!(p.params().load_torque, 0.5);
    p.params_mut().load_torque = -1.0;
    assert_eq!(p.params().load_torque, -1.0);
}

#[test]
fn dq_plant_with_stribeck_friction_reaches_the_analytic_steady_speed() {
    // At ω ≫ ω_s and ≫ ε the regularised Stribeck law is exactly f_c (e^{−(ω/ω_s)²} = 0,
    // tanh = 1 in f64), so the steady state is the one with a constant torque f_c.
    let m = MotorParams { b: 5e-3, ..MotorParams::table1() };
    let st = Stribeck::default();
    let w = steady_speed(&m, 20.0, st.fc);
    let w_free = steady_speed(&m, 20.0, 0.0);
    assert!(w_free - w > 1.0, "friction must matter: {w} vs {w_free}");
    let mut p = DqPlant::new(&m, Friction::Stribeck(st.clone()), 0.0, 1e-5);
    p.apply(Dq { d: 0.0, q: 20.0 }, 1.0);
    let s = p.state();
    assert!((s.omega - w).abs() < 1e-6 * w, "{} vs {w}", s.omega);
    let iq = (m.b * w + st.fc) / (1.5 * 2.0 * m.lambda_af);
    assert!((s.iq - iq).abs() < 1e-6, "{} vs {iq}", s.iq);
    assert!((s.id - 2.0 * w * m.lq * iq / m.r).abs() < 1e-6);
}

#[test]
fn dq_plant_with_stick_slip_holds_below_break_away_and_stops_without_creep() {
    let m = MotorParams::table1();
    let ss = StickSlip::default();
    // Held rotor: u_q = 2R gives i_q → 2 A, T_e = K_t·2 = 1.35 N·m < f_e = 2 N·m. With
    // ω = 0 there is no back-EMF, so the currents follow the RL response exactly.
    let mut p = DqPlant::new(&m, Friction::StickSlip(ss.clone()), 0.0, 1e-6);
    let uq = 2.0 * m.r;
    for n in 1..=50 {
        p.apply(Dq { d: 0.0, q: uq }, 2e-4);
        let t = n as f64 * 2e-4;
        let s = p.state();
        assert_eq!((s.theta, s.omega, s.id), (0.0, 0.0, 0.0), "t = {t}");
        let iq = uq / m.r * (1.0 - (-t * m.r / m.lq).exp());
        assert!((s.iq - iq).abs() < 1e-9, "t = {t}: {} vs {iq}", s.iq);
    }
    // Spinning at 3 rad/s with shorted windings (u = 0): friction ≥ f_c and the braking
    // currents both oppose ω, so it stops within J·ω0/f_c = 4.2 ms and then stays at exactly
    // ω = 0 with θ constant (the holding rule; a bare sgn would chatter around 0).
    let mut p = DqPlant::new(&m, Friction::StickSlip(ss), 0.0, 1e-5);
    p.set_state(DqState { omega: 3.0, ..DqState::default() });
    p.apply(Dq { d: 0.0, q: 0.0 }, m.j * 3.0 / 0.95 + 1e-4);
    let stopped = p.state();
    assert_eq!(stopped.omega, 0.0, "{stopped:?}");
    assert!(stopped.theta > 0.0 && stopped.theta < 3.0 * m.j * 3.0 / 0.95);
    for _ in 0..100 {
        p.apply(Dq { d: 0.0, q: 0.0 }, 1e-4);
        assert_eq!((p.state().omega, p.state().theta), (0.0, stopped.theta));
    }
}

/// RK4 on the linear `ẏ = λ(y − y∞)` is exactly `y⁺ − y∞ = P(λh)(y − y∞)` with the degree-4
/// Taylor polynomial of the exponential, `P(z) = 1 + z + z²/2 + z³/6 + z⁴/24` (Hairer,
/// Nørsett, Wanner, *Solving ODEs I*, §IV.2, the stability function of RK4).
fn rk4_factor(z: f64) -> f64 {
    1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0
}

/// A dq plant whose rotor cannot accelerate (J = ∞, so ω̇ = T/J = 0 exactly): the currents
/// then follow eqs. 1–2 at the frozen speed of the state.
fn frozen(friction: Friction, h_max: f64) -> DqPlant {
    let mut p = DqPlant::new(&hand_motor(), friction, 0.0, h_max);
    p.params_mut().j = f64::INFINITY;
    p
}

#[test]
fn apply_takes_ceil_dt_over_h_max_equal_substeps() {
    // At ω = 0 the axes decouple: L di/dt = u − R i, λ_d = −R/L_d = −500/s, λ_q = −250/s,
    // i∞ = u/R. `apply(u, dt)` with n substeps of dt/n gives i = i∞(1 − P(λ dt/n)ⁿ) from 0.
    // dt = 1 ms: h_max = 2 ms → n = 1, h_max = 1 ms → 1, 0.25 ms → 4, 0.4 ms → ceil(2.5) = 3.
    // (P(λdt/n)ⁿ differs between n and n + 1 by ≈ 1e-5 here, far above the 1e-13 tolerance.)
    let u = Dq { d: 5.0, q: 10.0 };
    let dt = 1e-3;
    for (h_max, n) in [(2e-3, 1), (1e-3, 1), (2.5e-4, 4), (4e-4, 3)] {
        let mut p = frozen(Friction::None, h_max);
        p.apply(u, dt);
        let s = p.state();
        let h = dt / n as f64;
        let id = 2.5 * (1.0 - rk4_factor(-500.0 * h).powi(n));
        let iq = 5.0 * (1.0 - rk4_factor(-250.0 * h).powi(n));
        assert!((s.id - id).abs() < 1e-13, "h_max {h_max}, n {n}: id {} vs {id}", s.id);
        assert!((s.iq - iq).abs() < 1e-13, "h_max {h_max}, n {n}: iq {} vs {iq}", s.iq);
        assert_eq!((s.theta, s.omega), (0.0, 0.0));
        assert_eq!(p.time(), dt);
    }
}

#[test]
fn currents_at_a_frozen_speed_settle_to_the_steady_state_of_eqs_1_2() {
    // ω = 50 rad/s held (ω_e = 150 rad/s), u = (3, 20) V. Steady state of eqs. 1–2:
    //   R i_d − ω_e L_q i_q = u_d,   ω_e L_d i_d + R i_q = u_q − ω_e λ,
    // solved by Cramer's rule. The transient decays with Re(eig) = −R(L_d + L_q)/(2 L_d L_q)
    // = −375/s: after 0.1 s, e^{−37.5} ≈ 5e-17 of it is left. θ = θ0 + ω t exactly (eq. 9).
    // The same with the friction laws (the path fig3-drive takes): at ω = 50 rad/s ≫ ω_s
    // they only change the torque, which an infinite inertia ignores.
    let m = hand_motor();
    let (w, theta0) = (50.0, 0.2);
    let we = 3.0 * w;
    let (ud, uq) = (3.0, 20.0);
    let (a, b, c, d) = (m.r, -we * m.lq, we * m.ld, m.r);
    let (e, f) = (ud, uq - we * m.lambda_af);
    let det = a * d - b * c;
    let (id, iq) = ((e * d - b * f) / det, (a * f - e * c) / det);
    let te = 1.5 * 3.0 * (m.lambda_af * iq + (m.ld - m.lq) * id * iq); // eq. 6
    for friction in [
        Friction::None,
        Friction::Stribeck(Stribeck::default()),
        Friction::StickSlip(StickSlip::default()),
    ] {
        let mut p = frozen(friction.clone(), 1e-5);
        p.set_state(DqState { theta: theta0, omega: w, id: 0.0, iq: 0.0 });
        p.apply(Dq { d: ud, q: uq }, 0.1);
        let s = p.state();
        assert!((s.id - id).abs() < 1e-9 && (s.iq - iq).abs() < 1e-9, "{friction:?}: {s:?}");
        assert_eq!(s.omega, w, "{friction:?}");
        assert!((s.theta - (theta0 + w * 0.1)).abs() < 1e-10, "{friction:?}: {}", s.theta);
        assert!((p.torque() - te).abs() < 1e-9, "{friction:?}: {} vs {te}", p.torque());
    }
    // i_d = 12/4.72 = 2.54 A and i_q = 8.2/4.72 = 1.74 A here: the cross-coupling terms
    // and the reluctance torque all matter.
    assert!((id - 12.0 / 4.72).abs() < 1e-12 && (iq - 8.2 / 4.72).abs() < 1e-12, "{id} {iq}");
}

#[test]
fn a_zero_length_apply_leaves_a_sliding_stick_slip_rotor_alone() {
    // ω = 5e-4 rad/s is inside the stick window (1e-3): a real substep with no torque would
    // stick it, but `apply` with dt ≤ 0 integrates nothing and must not stick it either.
    let m = MotorParams::table1();
    let mut p = DqPlant::new(&m, Friction::StickSlip(StickSlip::default()), 0.0, 1e-5);
    let s = DqState { theta: 0.1, omega: 5e-4, id: 0.0, iq: 0.0 };
    p.set_state(s);
    for dt in [0.0, -1e-3, f64::NAN] {
        p.apply(Dq { d: 0.0, q: 0.0 }, dt);
        assert_eq!((p.state(), p.time()), (s, 0.0), "dt = {dt}");
    }
    // One real substep does stick it (no drive torque, |T_a| = 0 ≤ f_e).
    p.apply(Dq { d: 0.0, q: 0.0 }, 1e-5);
    assert_eq!(p.state().omega, 0.0);
}

/// The Table 1 motor without viscous damping, stick–slip friction (f_e = 2 N·m,
/// f_c = 0.95 N·m) and one cogging harmonic `T_cog(θ) = 0.8 sin(12θ + φ)` N·m.
fn sticky_cogged(phase: f64) -> PlantParams {
    let m = MotorParams { b: 0.0, ..MotorParams::table1() };
    let mut p = PlantParams::new(&m, Friction::StickSlip(StickSlip::default()), 0.0);
    let harmonics = vec![pmsm_control::CoggingHarmonic { order: 1, amplitude: 0.8, phase }];
    p.cogging = Some(pmsm_sim::CoggingModel { n_c: 12.0, harmonics });
    p
}

#[test]
fn the_stuck_rotor_balances_drive_and_cogging_torque_against_static_friction() {
    // At rest the rotor stays stuck iff |T_e + T_cog(θ)| ≤ f_e (the friction's torque
    // balance, SPEC §1 / Karnopp). T_e = 1.6 N·m alone is below f_e = 2 N·m.
    use std::f64::consts::FRAC_PI_2;
    let kt = 1.5 * 2.0 * 0.2244;
    let (h, n) = (1e-5, 100); // 1 ms
    let t = h * n as f64;
    for sign in [1.0, -1.0] {
        let iq = sign * 1.6 / kt;
        // Cogging opposing the drive: |1.6 − 0.8| = 0.8 ≤ 2, held exactly.
        let p = sticky_cogged(-sign * FRAC_PI_2);
        assert!((p.cogging_torque(0.0) + sign * 0.8).abs() < 1e-15);
        let mut x = [0.0, 0.0];
        p.step_ideal(&mut x, iq, h, n);
        assert_eq!(x, [0.0, 0.0], "sign {sign}: cogging against the drive");
        // Cogging with the drive: |1.6 + 0.8| = 2.4 > 2, it breaks away. While it slides
        // the friction is between f_c and f_e, and T_cog stays within 2e-6 of 0.8 (θ moves
        // < 2e-4 rad in 1 ms), so 0.4/J·t ≤ |ω(t)| ≤ 1.45/J·t.
        let p = sticky_cogged(sign * FRAC_PI_2);
        let mut x = [0.0, 0.0];
        p.step_ideal(&mut x, iq, h, n);
        let (lo, hi) = (0.4 / 1.32e-3 * t, 1.45 / 1.32e-3 * t);
        assert!(x[1] * sign >= lo && x[1] * sign <= hi, "sign {sign}: ω {} ∉ [{lo}, {hi}]", x[1]);
        assert!(x[0] * sign > 0.0, "{x:?}");
        // Without the cogging the same drive is held.
        let mut held = sticky_cogged(0.0);
        held.cogging = None;
        let mut x = [0.0, 0.0];
        held.step_ideal(&mut x, iq, h, n);
        assert_eq!(x, [0.0, 0.0]);
    }
}
