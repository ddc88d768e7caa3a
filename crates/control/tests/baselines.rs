//! Closed-loop checks of the PID and cascade baselines on a rigid-body plant written here:
//! `J θ̈ = K_t i_q − T_L` (Table 1: K_t = 0.6732 N·m/A, J = 1.32e-3 kg·m², B = 0), ideal
//! current source, controller at T_s = 100 µs with zero-order hold. Between samples the plant
//! is integrated exactly (constant acceleration over the sample).
//!
//! Expected responses come from the closed-loop poles, computed by hand:
//! * PID (200, 10, 10), derivative on measurement: characteristic polynomial
//!   `s³ + 5100 s² + 102000 s + 5100` (K_t/J = 510 s⁻¹·A⁻¹·N·m ... i.e. 510 rad/s² per A),
//!   roots ≈ −5080, −20.08, −0.0500, numerator `102000 (s + 0.05)` cancels the slow pole, so
//!   `e(t) ≈ e^{−20 t}` for a unit step.
//! * Cascade (10; 5, 50): `s³ + 2550 s² + 51000 s + 255000`, roots ≈ −2530 and a pair at
//!   about −10, numerator `25500 (s + 10)`: `e(t) ≈ e^{−10 t}` (to within the pair's
//!   slight split, checked with a band).
use pmsm_control::{
    Cascade, CascadeConfig, Measurement, Pid, PidConfig, PositionController, Reference,
};

const KT: f64 = 0.6732;
const J: f64 = 1.32e-3;
const TS: f64 = 1e-4;

/// Runs `n` samples of a step to `theta_d` with load `tl` (N·m); returns e(t) at each sample.
fn run(c: &mut dyn PositionController<f64>, theta_d: f64, tl: f64, n: usize) -> Vec<f64> {
    let (mut th, mut w) = (0.0_f64, 0.0_f64);
    let mut es = Vec::with_capacity(n);
    for _ in 0..n {
        es.push(theta_d - th);
        let u = c.update(&Reference::hold(theta_d), &Measurement::new(th, w));
        assert!(u.fault.is_none());
        let a = (KT * u.iq_ref - tl) / J;
        th += w * TS + 0.5 * a * TS * TS;
        w += a * TS;
    }
    es
}

fn at(es: &[f64], t: f64) -> f64 {
    es[(t / TS).round() as usize]
}

#[test]
fn pid_tracks_a_step_with_first_order_time_constant_50ms() {
    let mut c = Pid::new(PidConfig::default(), TS).unwrap();
    let es = run(&mut c, 1.0, 0.0, 5000);
    // e^{−20·0.1} = 0.135, e^{−20·0.3} = 0.0025.
    assert!((0.11..0.16).contains(&at(&es, 0.1)), "{}", at(&es, 0.1));
    assert!(at(&es, 0.3).abs() < 0.01, "{}", at(&es, 0.3));
    // Overdamped: no overshoot beyond 0.5 % of the step.
    assert!(es.iter().all(|&e| e > -0.005));
}

#[test]
fn cascade_tracks_a_step_with_time_constant_near_100ms() {
    let mut c = Cascade::new(CascadeConfig::default(), TS).unwrap();
    let es = run(&mut c, 4.0, 0.0, 10000);
    // e ≈ 4 e^{−10 t}: 4·e^{−1} = 1.47 at 0.1 s; < 1 % of the step by 0.6 s (4·e^{−6} = 0.01).
    assert!((1.2..1.8).contains(&at(&es, 0.1)), "{}", at(&es, 0.1));
    assert!(at(&es, 0.6).abs() < 0.04, "{}", at(&es, 0.6));
    assert!(at(&es, 0.99).abs() < 0.002, "{}", at(&es, 0.99));
    assert!(es.iter().all(|&e| e > -0.02 * 4.0));
}

#[test]
fn cascade_integrator_removes_a_constant_load() {
    // T_L = 2 N·m needs i_q = 2/0.6732 = 2.971 A; the speed integrator supplies it, e → 0.
    let mut c = Cascade::new(CascadeConfig::default(), TS).unwrap();
    let es = run(&mut c, 1.0, 2.0, 30000);
    assert!(es.last().unwrap().abs() < 1e-3, "{}", es.last().unwrap());
    assert!((c.integral() - 2.0 / KT).abs() < 0.01, "{}", c.integral());
}

#[test]
fn pid_paper_gains_leave_a_p_only_offset_under_load_for_seconds() {
    // Rotor at the set-point, load 2 N·m from t = 0. With K_I = 10 the integral acts with a
    // time constant of about K_P/K_I = 20 s, so after 1 s the error is still close to the
    // P-only offset T_L/(K_t K_P) = 2/(0.6732·200) = 0.01485 rad, reduced by the integral
    // K_I ∫e ≈ 10 · 0.01485 · 0.95 s = 0.141 A, i.e. by 0.141/200 = 0.0007 rad: e ≈ 0.0141.
    let mut c = Pid::new(PidConfig::default(), TS).unwrap();
    let es = run(&mut c, 0.0, 2.0, 10001);
    let e1 = at(&es, 1.0);
    assert!((0.0135..0.0148).contains(&e1), "{e1}");
}
