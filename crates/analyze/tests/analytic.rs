//! The sinestream estimate of the linear baselines' loops against the analytic
//! sampled-data response: the ZOH plant `K_t/(Js² + Bs)` (exact discretisation, written out
//! here independently of the simulator) in closed loop with the PID's and the cascade's
//! difference equations (pmsm-control's documented discretisations: rectangle-rule integral
//! including the current sample, backward-difference derivative on the measurement).

use pmsm_analyze::{margins, sinestream, Complex64, FrPoint, Injection, SineOptions};
use pmsm_sim::{SimConfig, Simulation};

const TS: f64 = 1e-4;
const J: f64 = 1.32e-3;
const B: f64 = 0.093e-3;
const KT: f64 = 1.5 * 2.0 * 0.2244;

fn sim(controller: &str) -> Simulation {
    let text = format!(
        r#"
        [timing]
        ts = {TS}
        integrator = "exact"
        [motor]
        j = {J}
        b = {B}
        [friction]
        kind = "none"
        [[controllers]]
        {controller}
        "#
    );
    let cfg: SimConfig = toml::from_str(&text).unwrap();
    Simulation::new(cfg).unwrap()
}

/// Θ/U and Ω/U of the ZOH plant at z: x_{k+1} = A x_k + b u_k with
/// A = [[1, (1−β)/a], [0, β]], b = (K/a)·[T − (1−β)/a, 1 − β], β = e^{−aT}, a = B/J, K = K_t/J.
fn plant(z: Complex64) -> (Complex64, Complex64) {
    let (a, k) = (B / J, KT / J);
    let beta = (-a * TS).exp();
    let alpha = (1.0 - beta) / a;
    let (b1, b2) = (k / a * (TS - alpha), k / a * (1.0 - beta));
    let omega = b2 / (z - beta);
    let theta = (b1 + alpha * omega) / (z - 1.0);
    (theta, omega)
}

fn z_of(w: f64) -> Complex64 {
    Complex64::from_polar(1.0, w * TS)
}

fn close(measured: &[FrPoint], expected: impl Fn(f64) -> Complex64, what: &str) {
    for p in measured {
        let e = expected(p.omega);
        let mag = p.h.norm() / e.norm();
        let dphase = (p.h / e).arg().to_degrees();
        assert!(
            (mag - 1.0).abs() < 1e-3 && dphase.abs() < 0.1,
            "{what} at ω = {} rad/s: measured {} expected {} (|ratio| {mag}, Δphase {dphase}°)",
            p.omega,
            p.h,
            e
        );
    }
}

fn grid() -> Vec<f64> {
    [2.0, 20.0, 150.0, 900.0, 3000.0].iter().map(|f| std::f64::consts::TAU * f).collect()
}

#[test]
fn pid_closed_loop_and_loop_gain_match_the_analytic_sampled_data_response() {
    let (kp, ki, kd) = (200.0, 10.0, 10.0);
    let s = sim(&format!("kind = \"pid\"\nkp = {kp}\nki = {ki}\nkd = {kd}"));
    // u_k = K_P e_k + I_k − (K_D/T)(θ_k − θ_{k−1}), I_k = I_{k−1} + K_I T e_k.
    let c_e = |z: Complex64| kp + ki * TS * z / (z - 1.0);
    let c_d = |z: Complex64| kd / TS * (1.0 - 1.0 / z);
    let analytic_t = |w: f64| {
        let z = z_of(w);
        let (p, _) = plant(z);
        p * c_e(z) / (1.0 + p * (c_e(z) + c_d(z)))
    };
    let o = SineOptions { amplitude: 1e-3, ..SineOptions::default() };
    let t = sinestream(&s, 0, Injection::Reference, &grid(), &o).unwrap();
    close(&t, analytic_t, "PID T = θ/θ_d");
    // Amplitudes per frequency (A(f) = A·(f/1 Hz)^slope): the loop is linear, so a schedule
    // injecting 3000× less at 3 kHz than at 1 Hz still gives the analytic response.
    let o = SineOptions { amplitude: 2e-3, amplitude_slope: -1.0, ..SineOptions::default() };
    let t = sinestream(&s, 0, Injection::Reference, &grid(), &o).unwrap();
    close(&t, analytic_t, "PID T with amplitude slope -1");
    let o = SineOptions { amplitude: 0.1, ..SineOptions::default() };
    let l = sinestream(&s, 0, Injection::PlantInput, &grid(), &o).unwrap();
    let analytic_l = |w: f64| {
        let z = z_of(w);
        plant(z).0 * (c_e(z) + c_d(z))
    };
    close(&l, analytic_l, "PID L at the plant input");
    // The margins of the measured L agree with those of the analytic L on a fine grid.
    let fine: Vec<FrPoint> = pmsm_analyze::log_grid(1.0, 4999.0, 2000)
        .into_iter()
        .map(|w| FrPoint { omega: w, h: analytic_l(w), thd: f64::NAN })
        .collect();
    let (m, e) = (margins(&l), margins(&fine));
    // The 5-point grid is coarse: only the existence of the crossovers is compared here
    // (the CI compares the margins of the dense default grid with python-control's).
    assert_eq!(m.phase_margin.is_some(), e.phase_margin.is_some(), "{m:?} vs {e:?}");
    // Disturbance: θ/T_L = P_θ/(K_t (1 + L)) (the load enters as −T_L/K_t at the input).
    let o = SineOptions { amplitude: 0.05, ..SineOptions::default() };
    let d = sinestream(&s, 0, Injection::Load, &grid(), &o).unwrap();
    close(&d, |w| -plant(z_of(w)).0 / KT / (1.0 + analytic_l(w)), "PID θ/T_L");
    // A linear loop has no harmonics (NaN: no harmonic below Nyquist; what is left is the
    // slow integral mode still decaying after the settling time).
    assert!(t.iter().all(|p| p.thd.is_nan() || p.thd < 1e-4), "{t:?}");
}

#[test]
fn cascade_closed_loop_and_loop_gain_match_the_analytic_sampled_data_response() {
    let (kpt, kpw, kiw) = (10.0, 5.0, 50.0);
    let s = sim(&format!("kind = \"cascade\"\nkp_pos = {kpt}\nkp_speed = {kpw}\nki_speed = {kiw}"));
    // ω* = K_pθ(θ_d − θ), u = K_pω(ω* − ω) + I, I_k = I_{k−1} + K_iω T (ω* − ω)_k.
    let c_w = |z: Complex64| kpw + kiw * TS * z / (z - 1.0);
    let o = SineOptions { amplitude: 1e-3, ..SineOptions::default() };
    let t = sinestream(&s, 0, Injection::Reference, &grid(), &o).unwrap();
    close(
        &t,
        |w| {
            let z = z_of(w);
            let (pt, pw) = plant(z);
            c_w(z) * kpt * pt / (1.0 + c_w(z) * (kpt * pt + pw))
        },
        "cascade T",
    );
    let o = SineOptions { amplitude: 0.1, ..SineOptions::default() };
    let l = sinestream(&s, 0, Injection::PlantInput, &grid(), &o).unwrap();
    close(
        &l,
        |w| {
            let z = z_of(w);
            let (pt, pw) = plant(z);
            c_w(z) * (kpt * pt + pw)
        },
        "cascade L",
    );
}

/// The amplitude schedule is the stated formula A(f) = A·(f/1 Hz)^slope, and bad slopes are
/// refused naming the field.
#[test]
fn the_amplitude_schedule_is_the_stated_power_law_and_bad_slopes_are_refused() {
    let o = SineOptions { amplitude: 2e-3, amplitude_slope: -1.0, ..SineOptions::default() };
    let tau = std::f64::consts::TAU;
    assert!((o.amplitude_at(tau) - 2e-3).abs() < 1e-18);
    assert!((o.amplitude_at(tau * 100.0) - 2e-5).abs() < 1e-18);
    let s = sim("kind = \"pid\"\nkp = 200.0");
    for slope in [f64::NAN, 5.0, -1e9] {
        let bad = SineOptions { amplitude_slope: slope, ..SineOptions::default() };
        let e = sinestream(&s, 0, Injection::Reference, &grid(), &bad).unwrap_err();
        assert!(e.to_string().contains("amplitude_slope"), "{e}");
    }
}
