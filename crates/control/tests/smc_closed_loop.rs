//! Sliding-mode family: hand-computed outputs, sgn(0) = 0, f32/f64 agreement, and closed-loop
//! behaviour on a double integrator written here (exact zero-order-hold integration).

mod common;
use common::to_f32;
use pmsm_control::{
    AdaptiveConfig, Measurement, NominalModel, OutputLimit, PositionController, Reference,
    SlidingMode, SlidingModeConfig, SuperTwisting, SuperTwistingConfig, Switching,
};

// ---------------------------------------------------------------------------------------
// Hand-computed outputs
// ---------------------------------------------------------------------------------------

/// J = 2, B = 0.4, Kt = 0.5, TL = 1: Ĵ/K̂t = 4, B̂/Ĵ = 0.2, T̂L/Ĵ = 0.5, K̂t/Ĵ = 0.25.
fn hand_model() -> NominalModel<f64> {
    NominalModel { j: 2.0, b: 0.4, kt: 0.5, tl: 1.0 }
}

fn hand_cfg(switching: Switching<f64>, k: f64) -> SlidingModeConfig<f64> {
    SlidingModeConfig {
        c: 100.0,
        model: hand_model(),
        switching,
        k,
        ..SlidingModeConfig::paper_cvsc()
    }
}

// θ_d = 1, θ̇_d = 2, θ̈_d = 3, θ = 0.5, ω = 1.5:
// e = 0.5, ė = 0.5, s = 100·0.5 + 0.5 = 50.5
// u_eq = 4·[100·0.5 + 3 + 0.2·1.5 + 0.5] = 4·53.8 = 215.2
const R: Reference<f64> = Reference { theta: 1.0, omega: 2.0, alpha: 3.0 };
const M: Measurement<f64> = Measurement { theta: 0.5, omega: 1.5, currents: None };
const TS: f64 = 1e-3;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn constant_rate_and_two_phase_by_hand() {
    // CVSC-like: u = 215.2 + 3·sgn(50.5) = 218.2
    let mut c = SlidingMode::new(hand_cfg(Switching::Sign { q: 3.0 }, 0.0), TS).unwrap();
    let u = c.update(&R, &M);
    assert!(close(u.iq_ref, 218.2, 1e-12), "{u:?}");
    assert!(!u.saturated && u.fault.is_none());
    let t = c.telemetry();
    assert!(close(t.s.unwrap(), 50.5, 1e-12) && close(t.u_eq.unwrap(), 215.2, 1e-12));
    assert_eq!(t.e_hat, None);

    // Two-phase: + K s = 0.2·50.5 = 10.1 → 228.3
    let mut c = SlidingMode::new(hand_cfg(Switching::Sign { q: 3.0 }, 0.2), TS).unwrap();
    assert!(close(c.update(&R, &M).iq_ref, 228.3, 1e-12));

    // Negative s: θ_d = 0 (hold), θ = 0.01, ω = 3 → s = 100·(−0.01) − 3 = −4,
    // u_eq = 4·[100·(−3) + 0 + 0.2·3 + 0.5] = 4·(−298.9) = −1195.6,
    // u = −1195.6 + 3·(−1) + 0.2·(−4) = −1199.4
    let r = Reference::hold(0.0);
    let m = Measurement::new(0.01, 3.0);
    assert!(close(c.update(&r, &m).iq_ref, -1199.4, 1e-12));

    // Same with a 100 A limit: clipped and flagged.
    let cfg = SlidingModeConfig {
        limit: OutputLimit::new(100.0).unwrap(),
        ..hand_cfg(Switching::Sign { q: 3.0 }, 0.2)
    };
    let mut c = SlidingMode::new(cfg, TS).unwrap();
    let u = c.update(&r, &m);
    assert_eq!((u.iq_ref, u.saturated), (-100.0, true));
}

#[test]
fn boundary_layer_by_hand() {
    // φ = 101: sat(50.5/101) = 0.5 → u = 215.2 + 3·0.5 + 0.2·50.5 = 226.8
    let mut c =
        SlidingMode::new(hand_cfg(Switching::Saturation { q: 3.0, phi: 101.0 }, 0.2), TS).unwrap();
    assert!(close(c.update(&R, &M).iq_ref, 226.8, 1e-12));
    // φ = 10: outside the layer, sat = 1 → 215.2 + 3 + 10.1 = 228.3
    let mut c =
        SlidingMode::new(hand_cfg(Switching::Saturation { q: 3.0, phi: 10.0 }, 0.2), TS).unwrap();
    assert!(close(c.update(&R, &M).iq_ref, 228.3, 1e-12));
}

#[test]
fn power_rate_by_hand() {
    // α = 0.5: 3·√50.5 = 3·7.106335... = 21.319006 → u = 215.2 + 21.319006 + 10.1 = 246.619006
    let mut c =
        SlidingMode::new(hand_cfg(Switching::PowerRate { q: 3.0, alpha: 0.5 }, 0.2), TS).unwrap();
    assert!(close(c.update(&R, &M).iq_ref, 246.619_006, 1e-8));
    // α = 0.25: 50.5^0.25 = 2.665771 → 3·2.665771 = 7.997314 → 215.2 + 7.997314 = 223.197314
    let mut c =
        SlidingMode::new(hand_cfg(Switching::PowerRate { q: 3.0, alpha: 0.25 }, 0.0), TS).unwrap();
    assert!(close(c.update(&R, &M).iq_ref, 223.197_314, 1e-8));
}

#[test]
fn adaptive_by_hand_including_the_forward_euler_update() {
    let mut a = AdaptiveConfig::new(4.0);
    a.e_hat0 = 2.0;
    let mut c = SlidingMode::new(hand_cfg(Switching::Adaptive(a), 0.2), TS).unwrap();
    // Sample 0 uses Ê = 2: u = 215.2 + 2 + 10.1 = 227.3
    assert!(close(c.update(&R, &M).iq_ref, 227.3, 1e-12));
    assert_eq!(c.telemetry().e_hat, Some(2.0));
    // Ê ← 2 + ts·(1/γ)|s|·K̂t/Ĵ = 2 + 1e-3·50.5·0.25/4 = 2.00315625
    assert!(close(c.e_hat().unwrap(), 2.003_156_25, 1e-14));
    // Sample 1 uses it: 227.30315625
    assert!(close(c.update(&R, &M).iq_ref, 227.303_156_25, 1e-12));
    assert!(close(c.telemetry().e_hat.unwrap(), 2.003_156_25, 1e-14));

    // Leakage σ = 10 1/s towards Ê₀ = 2, starting from 2: the first step is pure drive;
    // the second: Ê = 2.00315625 + 0.00315625 − 1e-3·10·0.00315625 = 2.0062809375
    a.leakage = Some(10.0);
    let mut c = SlidingMode::new(hand_cfg(Switching::Adaptive(a), 0.2), TS).unwrap();
    c.update(&R, &M);
    c.update(&R, &M);
    assert!(close(c.e_hat().unwrap(), 2.006_280_937_5, 1e-14));
}

#[test]
fn super_twisting_by_hand() {
    let cfg = SuperTwistingConfig {
        c: 100.0,
        model: hand_model(),
        k1: 2.0,
        k2: 50.0,
        ..SuperTwistingConfig::paper_comparison()
    };
    let mut c = SuperTwisting::new(cfg, TS).unwrap();
    // u = 215.2 + 2·√50.5 + v(=0) = 215.2 + 14.212670 = 229.412670
    assert!(close(c.update(&R, &M).iq_ref, 229.412_670, 1e-8));
    // v ← 0 + 1e-3·50·sgn(50.5) = 0.05
    assert!(close(c.v(), 0.05, 1e-14));
    assert!(close(c.update(&R, &M).iq_ref, 229.462_670, 1e-8));
    // v is clamped to the output limit (anti-windup): limit 0.07 A → v stops at 0.07.
    let cfg = SuperTwistingConfig { limit: OutputLimit::new(0.07).unwrap(), ..cfg };
    let mut c = SuperTwisting::new(cfg, TS).unwrap();
    for _ in 0..3 {
        c.update(&R, &M);
    }
    assert!(close(c.v(), 0.07, 1e-14));
}

/// Exactly on the surface (s = 0) no law adds a switching term: u = u_eq.
#[test]
fn on_the_surface_sgn_zero_gives_no_switching_term() {
    // θ_d = 0, θ̇_d = 25, θ = 0.25, ω = 0: s = 100·(−0.25) + 25 = 0 exactly (binary fractions).
    // Model with T̂L = 0: u_eq = 4·[100·25 + 0 + 0.2·0 + 0] = 10000 exactly.
    let model = NominalModel { tl: 0.0, ..hand_model() };
    let r = Reference { theta: 0.0, omega: 25.0, alpha: 0.0 };
    let m = Measurement::new(0.25, 0.0);
    let mut a = AdaptiveConfig::new(4.0);
    a.e_hat0 = 5.0;
    for sw in [
        Switching::Sign { q: 40.0 },
        Switching::Saturation { q: 40.0, phi: 0.1 },
        Switching::PowerRate { q: 40.0, alpha: 0.5 },
        Switching::Adaptive(a),
    ] {
        let cfg = SlidingModeConfig { model, ..hand_cfg(sw, 0.2) };
        let mut c = SlidingMode::new(cfg, TS).unwrap();
        let u = c.update(&r, &m);
        assert_eq!(u.iq_ref, 10000.0, "{sw:?}");
        assert_eq!(c.telemetry().s, Some(0.0));
        // |s| = 0: no adaptation.
        if let Switching::Adaptive(_) = sw {
            assert_eq!(c.e_hat(), Some(5.0));
        }
    }
    let cfg = SuperTwistingConfig {
        c: 100.0,
        model,
        k1: 2.0,
        k2: 50.0,
        ..SuperTwistingConfig::paper_comparison()
    };
    let mut c = SuperTwisting::new(cfg, TS).unwrap();
    assert_eq!(c.update(&r, &m).iq_ref, 10000.0);
    assert_eq!(c.v(), 0.0); // v̇ = k2·sgn(0) = 0
}

fn switchings_f64() -> [(Switching<f64>, f64); 5] {
    let mut a = AdaptiveConfig::new(20.0);
    a.e_hat0 = 1.0;
    a.leakage = Some(2.0);
    a.e_hat_max = Some(8.0);
    [
        (Switching::Sign { q: 40.0 }, 0.0),
        (Switching::Sign { q: 10.0 }, 0.5),
        (Switching::Saturation { q: 20.0, phi: 3.0 }, 0.5),
        (Switching::PowerRate { q: 5.0, alpha: 0.6 }, 0.5),
        (Switching::Adaptive(a), 5.0),
    ]
}

/// The same configuration in f32 and f64 gives the same commands (relative 1e-4) over a
/// sequence of samples, so adaptive and integral state evolve alike too.
#[test]
fn f32_and_f64_agree() {
    let inputs: Vec<(Reference<f64>, Measurement<f64>)> = (0..2000)
        .map(|i| {
            let t = i as f64 * 1e-4;
            let r = Reference {
                theta: 2.0 * (3.0 * t).sin(),
                omega: 6.0 * (3.0 * t).cos(),
                alpha: -18.0 * (3.0 * t).sin(),
            };
            let m =
                Measurement::new(1.9 * (3.0 * t - 0.05).sin(), 5.5 * (3.0 * t - 0.1).cos() + 0.3);
            (r, m)
        })
        .collect();
    let r32 = |r: &Reference<f64>| Reference {
        theta: r.theta as f32,
        omega: r.omega as f32,
        alpha: r.alpha as f32,
    };
    let m32 = |m: &Measurement<f64>| Measurement::new(m.theta as f32, m.omega as f32);
    for (sw, k) in switchings_f64() {
        let cfg64 = SlidingModeConfig { switching: sw, k, ..SlidingModeConfig::paper_cvsc() };
        let cfg32 = SlidingModeConfig {
            switching: to_f32(sw),
            k: k as f32,
            ..SlidingModeConfig::paper_cvsc()
        };
        let mut c64 = SlidingMode::new(cfg64, 1e-4).unwrap();
        let mut c32 = SlidingMode::new(cfg32, 1e-4_f32).unwrap();
        for (r, m) in &inputs {
            let u64_ = c64.update(r, m).iq_ref;
            let u32_ = c32.update(&r32(r), &m32(m)).iq_ref as f64;
            assert!((u64_ - u32_).abs() <= 1e-4 * (1.0 + u64_.abs()), "{sw:?}: {u64_} vs {u32_}");
        }
        if let (Some(a), Some(b)) = (c64.e_hat(), c32.e_hat()) {
            assert!((a - b as f64).abs() <= 1e-4 * (1.0 + a.abs()));
        }
    }
    let mut s64 = SuperTwisting::new(SuperTwistingConfig::<f64>::paper_comparison(), 1e-4).unwrap();
    let mut s32 = SuperTwisting::new(SuperTwistingConfig::<f32>::paper_comparison(), 1e-4).unwrap();
    for (r, m) in &inputs {
        let a = s64.update(r, m).iq_ref;
        let b = s32.update(&r32(r), &m32(m)).iq_ref as f64;
        assert!((a - b).abs() <= 1e-4 * (1.0 + a.abs()), "{a} vs {b}");
    }
}

// ---------------------------------------------------------------------------------------
// Closed loop on a double integrator with viscous damping
// ---------------------------------------------------------------------------------------

/// J ω̇ = Kt u − B ω − T_d, θ̇ = ω, integrated exactly for a held (ZOH) u and T_d.
#[derive(Clone, Copy, Debug)]
struct Plant {
    j: f64,
    b: f64,
    kt: f64,
    theta: f64,
    omega: f64,
}

impl Plant {
    /// Table 1, at rest at θ = 0.
    fn table1() -> Self {
        Plant { j: 1.32e-3, b: 0.093e-3, kt: 0.6732, theta: 0.0, omega: 0.0 }
    }

    /// Advances by `dt` with constant current `u` (A) and load torque `td` (N·m):
    /// with β = B/J, w = (Kt u − T_d)/J,
    /// ω(t) = ω₀ e^{−βt} + (w/β)(1 − e^{−βt}),
    /// θ(t) = θ₀ + (w/β) t + (ω₀ − w/β)(1 − e^{−βt})/β.
    fn step(&mut self, u: f64, td: f64, dt: f64) {
        let beta = self.b / self.j;
        let w = (self.kt * u - td) / self.j;
        let one_minus = -(-beta * dt).exp_m1(); // 1 − e^{−β dt}
        let winf = w / beta;
        let theta = self.theta + winf * dt + (self.omega - winf) * one_minus / beta;
        self.omega = self.omega * (1.0 - one_minus) + winf * one_minus;
        self.theta = theta;
    }

    fn measure(&self) -> Measurement<f64> {
        Measurement::new(self.theta, self.omega)
    }
}

const TS_LOOP: f64 = 1e-4;
const CB: f64 = 0.6732 / 1.32e-3; // K̂t/Ĵ = 510 1/(A·s²)

struct Trace {
    s: Vec<f64>,
    u: Vec<f64>,
    omega_max: f64,
    e_hat: Vec<f64>,
    saturated: Vec<bool>,
}

/// Runs `n` samples; `td(t)` is the load torque (N·m), held per sample.
fn run(
    ctl: &mut dyn PositionController<f64>,
    r: Reference<f64>,
    n: usize,
    td: impl Fn(f64) -> f64,
    e_hat: impl Fn(&dyn PositionController<f64>) -> f64,
) -> Trace {
    let mut p = Plant::table1();
    let mut tr = Trace { s: vec![], u: vec![], omega_max: 0.0, e_hat: vec![], saturated: vec![] };
    for k in 0..n {
        let cmd = ctl.update(&r, &p.measure());
        assert!(cmd.fault.is_none());
        tr.s.push(ctl.telemetry().s.unwrap());
        tr.u.push(cmd.iq_ref);
        tr.saturated.push(cmd.saturated);
        tr.e_hat.push(e_hat(ctl));
        p.step(cmd.iq_ref, td(k as f64 * TS_LOOP), TS_LOOP);
        tr.omega_max = tr.omega_max.max(p.omega.abs());
    }
    tr
}

fn first_crossing(s: &[f64]) -> usize {
    let s0 = s[0].signum();
    s.iter().position(|&x| x * s0 <= 0.0).expect("s never reached 0")
}

/// Constant rate (CVSC, paper gains): ṡ = −η sgn(s) with η = (K̂t/Ĵ)·Q₁ = 510·40 = 20400 rad/s²,
/// so from s₀ = C·4 rad = 400 rad/s the surface is reached at t = |s₀|/η = 19.6 ms.
///
/// Sampled with ZOH (derivation for the exact model, B ≈ 0): per sample
/// Δs = −η Ts (1 + C Ts/2) sgn(s_k) + (C² Ts²/2) ω_k, so the reaching time is
/// |s₀|/η to within 0.5 % (C Ts/2) plus one sample, and afterwards |s| stays within the
/// quasi-sliding band η Ts (1 + C Ts/2) + (C² Ts²/2) |ω|max.
#[test]
fn constant_rate_reaches_the_surface_in_s0_over_eta() {
    let mut c = SlidingMode::new(SlidingModeConfig::paper_cvsc(), TS_LOOP).unwrap();
    let tr = run(&mut c, Reference::hold(4.0), 2000, |_| 0.0, |_| 0.0);
    assert!((tr.s[0] - 400.0).abs() < 1e-12);
    let eta = CB * 40.0;
    let t_reach = first_crossing(&tr.s) as f64 * TS_LOOP;
    let t_ideal = 400.0 / eta;
    assert!(t_reach <= t_ideal + 2.0 * TS_LOOP, "{t_reach} vs {t_ideal}");
    assert!(t_reach >= t_ideal * (1.0 - 100.0 * TS_LOOP / 2.0) - TS_LOOP, "{t_reach} vs {t_ideal}");
    let k0 = first_crossing(&tr.s);
    let band = eta * TS_LOOP * (1.0 + 100.0 * TS_LOOP / 2.0)
        + 1e4 * TS_LOOP * TS_LOOP / 2.0 * tr.omega_max;
    let worst = tr.s[k0..].iter().fold(0.0_f64, |a, &x| a.max(x.abs()));
    assert!(worst <= band * 1.01, "band {worst} > {band}");
    // ... and it does chatter (CVSC's known weakness): the command switches sign repeatedly.
    let flips = tr.s[k0..].windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    assert!(flips > 100, "{flips}");
}

/// Power rate (eq. 29): ds/dt = −(K̂t/Ĵ) q |s|^α sgn(s) reaches 0 at
/// t_r = |s₀|^(1−α) / ((K̂t/Ĵ) q (1 − α)); with q = 1, α = 0.5, s₀ = 400: 20/255 = 78.4 ms.
#[test]
fn power_rate_reaches_in_its_finite_time() {
    let cfg = SlidingModeConfig {
        switching: Switching::PowerRate { q: 1.0, alpha: 0.5 },
        ..SlidingModeConfig::paper_cvsc()
    };
    let mut c = SlidingMode::new(cfg, TS_LOOP).unwrap();
    let tr = run(&mut c, Reference::hold(4.0), 1500, |_| 0.0, |_| 0.0);
    let t_r = 400.0_f64.sqrt() / (CB * 1.0 * 0.5);
    let t = first_crossing(&tr.s) as f64 * TS_LOOP;
    assert!((t - t_r).abs() <= 0.02 * t_r + 2.0 * TS_LOOP, "{t} vs {t_r}");
}

/// Boundary layer (eqs. 27–28), φ = 10 rad/s, Q = 40 A, with a 2 N·m matched load
/// (d = 2/0.6732 = 2.971 A < Q). Inside the layer u − u_eq = Q s/φ, so the sampled map is
/// s_{k+1} = s_k (1 − ρ) + ρ s* + (C² Ts²/2) ω_k, ρ = η Ts (1 + C Ts/2)/φ ≈ 0.205 < 1,
/// a contraction towards s* = φ d/Q = 0.743 rad/s: once inside, |s| ≤ φ + (C² Ts²/2)|ω|max,
/// and s settles at s*.
#[test]
fn boundary_layer_bounds_the_steady_band() {
    let (q, phi) = (40.0, 10.0);
    let cfg = SlidingModeConfig {
        switching: Switching::Saturation { q, phi },
        ..SlidingModeConfig::paper_cvsc()
    };
    let mut c = SlidingMode::new(cfg, TS_LOOP).unwrap();
    let tl = 2.0;
    let tr = run(&mut c, Reference::hold(4.0), 10_000, |_| tl, |_| 0.0);
    let k_in = tr.s.iter().position(|x| x.abs() <= phi).unwrap();
    let margin = 1e4 * TS_LOOP * TS_LOOP / 2.0 * tr.omega_max;
    let worst = tr.s[k_in..].iter().fold(0.0_f64, |a, &x| a.max(x.abs()));
    assert!(worst <= phi + margin, "{worst} > {phi} + {margin}");
    let s_star = phi * (tl / 0.6732) / q;
    let s_end = *tr.s.last().unwrap();
    assert!((s_end - s_star).abs() < 0.01 * s_star, "{s_end} vs {s_star}");
    // No chattering in steady state: the last 0.5 s of command is constant to 1e-6 A.
    let tail = &tr.u[5000..];
    let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi - lo < 1e-6, "{lo}..{hi}");
}

fn adaptive_cfg(a: AdaptiveConfig<f64>) -> SlidingModeConfig<f64> {
    SlidingModeConfig { switching: Switching::Adaptive(a), ..SlidingModeConfig::paper_adaptive() }
}

fn ehat_of(c: &SlidingMode<f64>) -> f64 {
    c.e_hat().unwrap()
}

/// A pseudo-random, deterministic load disturbance (N·m) so that |s| keeps being excited.
fn noisy_load(t: f64) -> f64 {
    2.0 + 0.5 * (173.0 * t).sin() + 0.3 * (911.0 * t).sin().signum()
}

fn run_adaptive(cfg: SlidingModeConfig<f64>, n: usize) -> (Trace, SlidingMode<f64>) {
    let mut c = SlidingMode::new(cfg, TS_LOOP).unwrap();
    let mut p = Plant::table1();
    let r = Reference::hold(4.0);
    let mut tr = Trace { s: vec![], u: vec![], omega_max: 0.0, e_hat: vec![], saturated: vec![] };
    for k in 0..n {
        let cmd = c.update(&r, &p.measure());
        assert!(cmd.fault.is_none());
        let t = c.telemetry();
        tr.s.push(t.s.unwrap());
        assert_eq!(t.e_hat.unwrap(), tr.e_hat.last().copied().unwrap_or(cfg_e0(&cfg)));
        tr.e_hat.push(ehat_of(&c));
        tr.u.push(cmd.iq_ref);
        tr.saturated.push(cmd.saturated);
        p.step(cmd.iq_ref, noisy_load(k as f64 * TS_LOOP), TS_LOOP);
    }
    (tr, c)
}

fn cfg_e0(cfg: &SlidingModeConfig<f64>) -> f64 {
    match cfg.switching {
        Switching::Adaptive(a) => a.e_hat0,
        _ => unreachable!(),
    }
}

/// Eq. 35 without safeguards: Ê never decreases, and its total growth equals
/// ∫ (1/γ)|s|·K̂t/Ĵ dt evaluated by the rectangle rule on the telemetry s.
#[test]
fn adaptive_gain_is_monotone_without_safeguards() {
    let cfg = SlidingModeConfig::paper_adaptive();
    let (tr, _) = run_adaptive(cfg, 10_000);
    for w in tr.e_hat.windows(2) {
        assert!(w[1] >= w[0]);
    }
    let integral: f64 = tr.s.iter().map(|s| s.abs() * CB / 2000.0 * TS_LOOP).sum();
    let last = *tr.e_hat.last().unwrap();
    assert!(last > 0.0);
    assert!((last - integral).abs() <= 1e-9 * integral, "{last} vs {integral}");
}

/// Projection: with a fast adaptation (γ = 1) and bounds [0.5, 3] A (Ê₀ = 0.5), Ê stays in
/// the interval and reaches the upper bound.
#[test]
fn adaptive_gain_stays_within_bounds() {
    let mut a = AdaptiveConfig::new(1.0);
    a.e_hat0 = 0.5;
    a.e_hat_min = Some(0.5);
    a.e_hat_max = Some(3.0);
    let (tr, _) = run_adaptive(adaptive_cfg(a), 5000);
    assert!(tr.e_hat.iter().all(|&e| (0.5..=3.0).contains(&e)));
    assert_eq!(*tr.e_hat.last().unwrap(), 3.0);
    // Without the bound the same run goes far beyond 3 A.
    let (free, _) = run_adaptive(adaptive_cfg(AdaptiveConfig { e_hat_max: None, ..a }), 5000);
    assert!(*free.e_hat.last().unwrap() > 10.0);
}

/// Leakage: once |s| is inside a dead zone (no drive), Ê decays geometrically towards Ê₀:
/// Ê_{n} − Ê₀ = (Ê_m − Ê₀)(1 − σ Ts)^{n−m}; and overall it ends below the run without leakage.
#[test]
fn leakage_makes_the_gain_decay() {
    let mut a = AdaptiveConfig::new(20.0);
    a.leakage = Some(5.0);
    a.dead_zone = Some(1.0);
    let cfg = SlidingModeConfig {
        switching: Switching::Adaptive(a),
        ..SlidingModeConfig::paper_adaptive()
    };
    let mut c = SlidingMode::new(cfg, TS_LOOP).unwrap();
    let mut p = Plant::table1();
    let r = Reference::hold(4.0);
    let mut quiet_start: Option<(usize, f64)> = None;
    for k in 0..20_000 {
        let cmd = c.update(&r, &p.measure());
        p.step(cmd.iq_ref, 0.0, TS_LOOP);
        let s = c.telemetry().s.unwrap();
        if k >= 10_000 {
            assert!(s.abs() < 1.0, "precondition: inside the dead zone, s = {s}");
            let (m, em) = *quiet_start.get_or_insert((k, c.telemetry().e_hat.unwrap()));
            let expect = em * (1.0 - 5.0 * TS_LOOP).powi((k + 1 - m) as i32);
            let got = c.e_hat().unwrap();
            assert!((got - expect).abs() <= 1e-9 * em, "{got} vs {expect}");
        }
    }
    let (_, em) = quiet_start.unwrap();
    assert!(em > 0.0, "the transient must have raised Ê");
    assert!(c.e_hat().unwrap() < 0.01 * em); // e^{−5·1 s} = 0.0067
}

/// Dead zone: no adaptation in any sample with |s| < width (exactly constant Ê), and
/// adaptation outside it.
#[test]
fn dead_zone_stops_adaptation_inside_the_zone() {
    let mut a = AdaptiveConfig::new(20.0);
    a.dead_zone = Some(0.5);
    let (tr, _) = run_adaptive(adaptive_cfg(a), 10_000);
    let (mut inside, mut outside) = (0, 0);
    for k in 1..tr.s.len() {
        let (before, after) = (tr.e_hat[k - 1], tr.e_hat[k]);
        if tr.s[k].abs() < 0.5 {
            assert_eq!(after, before, "adapted inside the zone at k = {k}");
            inside += 1;
        } else {
            assert!(after > before);
            outside += 1;
        }
    }
    assert!(inside > 1000 && outside > 10, "{inside} {outside}");
}

/// Freeze on saturation: with a 5 A limit the 4 rad step saturates for a long time; Ê holds
/// exactly in every saturated sample, and grows in the same run without the freeze.
#[test]
fn freeze_holds_the_gain_while_saturated() {
    let mut a = AdaptiveConfig::new(20.0);
    a.freeze_on_saturation = true;
    let limited =
        |a| SlidingModeConfig { limit: OutputLimit::new(5.0).unwrap(), ..adaptive_cfg(a) };
    let (tr, _) = run_adaptive(limited(a), 5000);
    let mut saturated = 0;
    for k in 1..tr.s.len() {
        if tr.saturated[k] {
            assert_eq!(tr.e_hat[k], tr.e_hat[k - 1], "adapted while saturated at k = {k}");
            saturated += 1;
        }
    }
    assert!(saturated > 100, "{saturated}");
    assert!(tr.saturated[0] && tr.e_hat[0] == 0.0);
    let (free, _) =
        run_adaptive(limited(AdaptiveConfig { freeze_on_saturation: false, ..a }), 5000);
    assert!(free.e_hat[saturated / 2] > 0.0);
}

/// Super-twisting on the double integrator with a bounded, smoothly varying matched load
/// T_d(t) = 0.5 + 0.3 sin(2π·5 t) N·m (|ḋ| ≤ 0.3·10π/0.6732 = 14 A/s < L_d = 50 A/s):
/// s → 0 (to within a small sampling band), and v converges to the disturbance current.
#[test]
fn super_twisting_converges_under_a_bounded_disturbance() {
    let cfg = SuperTwistingConfig::levant(100.0, NominalModel::default(), 50.0);
    let mut c = SuperTwisting::new(cfg, TS_LOOP).unwrap();
    let mut p = Plant::table1();
    let r = Reference::hold(0.5);
    let td = |t: f64| 0.5 + 0.3 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
    let sub = 10; // fine steps of 10 µs for the time-varying load
    let mut worst_s: f64 = 0.0;
    let mut worst_v: f64 = 0.0;
    for k in 0..20_000 {
        let cmd = c.update(&r, &p.measure());
        assert!(cmd.fault.is_none());
        let t = k as f64 * TS_LOOP;
        if t >= 1.0 {
            worst_s = worst_s.max(c.telemetry().s.unwrap().abs());
            worst_v = worst_v.max((c.v() - td(t) / 0.6732).abs());
        }
        for i in 0..sub {
            let ti = t + i as f64 * TS_LOOP / sub as f64;
            p.step(cmd.iq_ref, td(ti), TS_LOOP / sub as f64);
        }
    }
    assert!(worst_s < 0.02, "|s| after 1 s: {worst_s}");
    assert!(worst_v < 0.05, "|v − d| after 1 s: {worst_v}"); // d ≈ 0.3 .. 1.2 A
    assert!((p.theta - 0.5).abs() < 1e-3, "{}", p.theta);
}

// ---------------------------------------------------------------------------------------
// Per-term telemetry: u_eq + u_sw + K·s is the command before the limit
// ---------------------------------------------------------------------------------------

#[test]
fn per_term_telemetry_by_hand_and_sums_to_the_unclipped_command() {
    // Two-phase at R, M: u_eq = 215.2, u_sw = 3·sgn(50.5) = 3, K·s = 0.2·50.5 = 10.1.
    let mut c = SlidingMode::new(hand_cfg(Switching::Sign { q: 3.0 }, 0.2), TS).unwrap();
    let u = c.update(&R, &M);
    let t = c.telemetry();
    assert!(close(t.u_eq.unwrap(), 215.2, 1e-12), "{t:?}");
    assert!(close(t.u_sw.unwrap(), 3.0, 1e-12), "{t:?}");
    assert!(close(t.u_ks.unwrap(), 10.1, 1e-12), "{t:?}");
    assert!(close(u.iq_ref, 228.3, 1e-12));

    // With a 100 A limit the command is clipped, the terms still sum to 228.3.
    let mut cfg = hand_cfg(Switching::Sign { q: 3.0 }, 0.2);
    cfg.limit = OutputLimit { max: 100.0 };
    let mut c = SlidingMode::new(cfg, TS).unwrap();
    let u = c.update(&R, &M);
    let t = c.telemetry();
    assert!(u.saturated && u.iq_ref == 100.0, "{u:?}");
    assert!(close(t.u_eq.unwrap() + t.u_sw.unwrap() + t.u_ks.unwrap(), 228.3, 1e-12));

    // Adaptive, Ê(0) = 2: u_sw = Ê·sgn(s) = 2 at the first sample (the Ê it used).
    let mut a = AdaptiveConfig::new(2000.0);
    a.e_hat0 = 2.0;
    let mut c = SlidingMode::new(hand_cfg(Switching::Adaptive(a), 0.2), TS).unwrap();
    let u = c.update(&R, &M);
    let t = c.telemetry();
    assert!(close(t.u_sw.unwrap(), 2.0, 1e-12) && close(t.e_hat.unwrap(), 2.0, 1e-12), "{t:?}");
    assert!(close(u.iq_ref, 215.2 + 2.0 + 10.1, 1e-12));

    // Super-twisting: no K·s term; u_eq + u_sw is the command (v(0) = 0, so
    // u_sw = k₁·sqrt(50.5)).
    let cfg = SuperTwistingConfig {
        model: hand_model(),
        c: 100.0,
        ..SuperTwistingConfig::paper_comparison()
    };
    let k1 = cfg.k1;
    let mut st = SuperTwisting::new(cfg, TS).unwrap();
    let u = st.update(&R, &M);
    let t = st.telemetry();
    assert_eq!(t.u_ks, Some(0.0));
    assert!(close(t.u_sw.unwrap(), k1 * 50.5_f64.sqrt(), 1e-12), "{t:?}");
    assert!(close(t.u_eq.unwrap() + t.u_sw.unwrap(), u.iq_ref, 1e-12));
}
