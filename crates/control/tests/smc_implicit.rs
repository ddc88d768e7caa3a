//! The implicit (backward-Euler) sliding mode, `Switching::Implicit` (Acary & Brogliato 2010),
//! against expectations derived here, not from the code's output:
//! - a hand-computed sample in the linear (projection) region and one far from the surface;
//! - on the nominal plant — the paper's mechanics `J ω̇ = K_t i_q − T_L` with B = 0, integrated
//!   *exactly* over each zero-order-hold sample in this file — the state lands on `s = 0`
//!   (to rounding) in a number of steps bounded analytically, and stays there with no sign
//!   switching of `u_sw`, where the explicit `Sign` law chatters with period 2;
//! - under a matched disturbance torque held over each sample, `s_{k+1} = h·T_L[k]/J`
//!   exactly in the sliding phase (h = ts(1 + C ts/2)), i.e. `|s| = O(ts·disturbance)`;
//! - far from the surface the projection saturates at ±Q and equals the explicit law.

use pmsm_control::{
    Measurement, NominalModel, PositionController, Reference, SlidingMode, SlidingModeConfig,
    Switching,
};

const TS: f64 = 1e-4;
const C: f64 = 100.0;
/// Paper Table 1 inertia and torque constant; B = 0 so that the ZOH step below is exact.
const J: f64 = 1.32e-3;
const KT: f64 = 0.6732;
/// b̂ = K̂t/Ĵ = 510 1/(A·s²).
const CB: f64 = KT / J;
/// Exact ZOH control-to-s gain per sample divided by b̂ (SlidingMode docs, eq. I3), s.
const H: f64 = TS * (1.0 + C * TS / 2.0);

fn cfg(switching: Switching<f64>, k: f64) -> SlidingModeConfig<f64> {
    SlidingModeConfig {
        c: C,
        model: NominalModel { j: J, b: 0.0, kt: KT, tl: 0.0 },
        switching,
        k,
        ..SlidingModeConfig::paper_cvsc()
    }
}

/// One exact ZOH step of `J ω̇ = K_t i − T_L` (constant i and T_L over the sample):
/// constant acceleration a, so ω and θ follow a parabola.
fn plant_step(theta: f64, omega: f64, i: f64, tl: f64) -> (f64, f64) {
    let a = (KT * i - tl) / J;
    (theta + omega * TS + 0.5 * a * TS * TS, omega + a * TS)
}

/// A reference of constant acceleration `alpha` from rest at `theta0` (exact at the samples,
/// and constant θ̈_d over each sample, as eq. I1 assumes).
fn reference(k: usize, theta0: f64, alpha: f64) -> Reference<f64> {
    let t = k as f64 * TS;
    Reference { theta: theta0 + 0.5 * alpha * t * t, omega: alpha * t, alpha }
}

struct Run {
    s: Vec<f64>,
    u_sw: Vec<f64>,
}

/// Closed loop from θ = ω = 0 for `n` samples; `tl(k)` is the disturbance torque over sample k.
fn run(sw: Switching<f64>, k: f64, alpha: f64, n: usize, tl: impl Fn(usize) -> f64) -> Run {
    let mut c = SlidingMode::new(cfg(sw, k), TS).unwrap();
    let (mut th, mut w) = (0.0, 0.0);
    let mut out = Run { s: Vec::with_capacity(n), u_sw: Vec::with_capacity(n) };
    for i in 0..n {
        let cmd = c.update(&reference(i, 1.0, alpha), &Measurement::new(th, w));
        assert!(cmd.fault.is_none() && cmd.iq_ref.is_finite());
        let t = c.telemetry();
        out.s.push(t.s.unwrap());
        out.u_sw.push(t.u_sw.unwrap());
        (th, w) = plant_step(th, w, cmd.iq_ref, tl(i));
    }
    out
}

fn sign_changes(x: &[f64]) -> usize {
    x.windows(2).filter(|p| p[0] * p[1] < 0.0).count()
}

#[test]
fn hand_computed_samples() {
    // θ_d = 0 (hold), θ = −1e-4, ω = 0: e = 1e-4, ė = 0, s = 100·1e-4 = 0.01 rad/s.
    // K = 0: ŝ = s = 0.01 (eq. I4); u_sw = ŝ/(b̂h) = 0.01/(510·1.005e-4) = 0.195102… A,
    // inside ±Q for Q = 1, so the projection is linear; u_eq = 0 (ω = θ̇_d = θ̈_d = 0, B̂ = 0).
    let mut c = SlidingMode::new(cfg(Switching::Implicit { q: 1.0 }, 0.0), TS).unwrap();
    let cmd = c.update(&Reference::hold(0.0), &Measurement::new(-1e-4, 0.0));
    let expect = 0.01 / (CB * H);
    assert!((cmd.iq_ref - expect).abs() < 1e-12, "{} vs {expect}", cmd.iq_ref);
    let t = c.telemetry();
    assert!((t.u_sw.unwrap() - expect).abs() < 1e-12);
    assert_eq!(t.u_ks, Some(0.0));
    // With K = 2 and ω = 1 (ė = −1): s = 0.01 − 1 = −0.99,
    // ŝ = (1 − b̂hK)·s − (C²ts²/2)·ė = (1 − 0.10251)(−0.99) + 5e-5 = −0.8884651 (eq. I4),
    // ŝ/(b̂h) = −17.33 A → projected to −Q = −1; K s = −1.98; u_eq = (Ĵ/K̂t)·C·(−1) = −0.196078.
    let mut c = SlidingMode::new(cfg(Switching::Implicit { q: 1.0 }, 2.0), TS).unwrap();
    let cmd = c.update(&Reference::hold(0.0), &Measurement::new(-1e-4, 1.0));
    let u_eq = -(J / KT) * C;
    assert!((cmd.iq_ref - (u_eq - 1.0 - 1.98)).abs() < 1e-12, "{cmd:?}");
    let t = c.telemetry();
    assert_eq!(t.u_sw, Some(-1.0));
    assert!((t.u_ks.unwrap() + 1.98).abs() < 1e-12);
    // Q = 0 is allowed and switches nothing.
    let mut c = SlidingMode::new(cfg(Switching::Implicit { q: 0.0 }, 0.0), TS).unwrap();
    c.update(&Reference::hold(0.0), &Measurement::new(-1e-4, 0.0));
    assert_eq!(c.telemetry().u_sw, Some(0.0));
}

#[test]
fn nominal_plant_lands_exactly_on_the_surface_in_finite_steps_and_stays() {
    // Step θ_d = 1 from rest (α = 0) and a constant-acceleration reference (α = 2 rad/s²).
    for alpha in [0.0, 2.0] {
        let q = 10.0;
        let n = 3000;
        let r = run(Switching::Implicit { q }, 0.0, alpha, n, |_| 0.0);
        // s₀ = C·1 = 100 rad/s. In the reaching phase u_sw = Q (eq. I5) and, by eq. I3,
        // s_{k+1} = s_k − b̂hQ + (C²ts²/2)ω_k with 0 ≤ ω_k − θ̇_d ≤ b̂Q/C (the error speed
        // obeys ė̇ = −C ė − b̂Q there, so |ė| never exceeds b̂Q/C). Hence each step lowers s
        // by at least b̂hQ − (C²ts²/2)·b̂Q/C and at most b̂hQ: the arrival step lies in
        // [floor(s₀/(b̂hQ)), ceil(s₀/(b̂hQ − C ts² b̂Q/2)) + 1].
        let s0 = C;
        let fast = (s0 / (CB * H * q)).floor() as usize;
        let slow = (s0 / (CB * H * q - C * TS * TS * CB * q / 2.0)).ceil() as usize + 1;
        // Rounding of s = C(θ_d − θ) + (θ̇_d − ω) with θ ≈ 1: a few ulps of C·θ.
        let tol = 64.0 * C * f64::EPSILON;
        let arrival = r.s.iter().position(|s| s.abs() <= tol).unwrap();
        assert!((fast..=slow).contains(&arrival), "arrival {arrival} not in [{fast}, {slow}]");
        // Before arrival s decreases monotonically (no overshoot through the surface).
        assert!(r.s[..arrival].windows(2).all(|p| p[1] < p[0] && p[1] > 0.0));
        // After arrival it stays on the surface, to rounding, for the rest of the run.
        let worst = r.s[arrival..].iter().fold(0.0_f64, |m, s| m.max(s.abs()));
        assert!(worst <= tol, "left the surface: max |s| = {worst:e}");
        // On the surface u_sw = ŝ/(b̂h) is a continuous function of the state (eq. I5) that
        // decays with the error (ė = −C e): no sign switching. Once it has decayed to the
        // rounding level of s, tol/(b̂h), its sign is that of rounding noise, so only
        // samples above that level count.
        let u_round = tol / (CB * H);
        let settled = &r.u_sw[arrival..];
        assert!(settled.iter().all(|u| u.abs() <= settled[0].abs() && u.abs() < q));
        let above: Vec<f64> = settled.iter().copied().filter(|u| u.abs() > u_round).collect();
        assert!(above.len() > 500, "alpha = {alpha}: only {} samples above rounding", above.len());
        assert_eq!(sign_changes(&above), 0, "alpha = {alpha}");
        // The explicit sign law with the same Q chatters across the surface with period 2.
        let tail = n - 1000;
        let explicit = run(Switching::Sign { q }, 0.0, alpha, n, |_| 0.0);
        let flips = sign_changes(&explicit.u_sw[tail..]);
        assert!(flips >= 900, "explicit sign law: {flips} sign changes in 1000 samples");
        // The explicit band is of order b̂ Q ts (0.51 rad/s here), ≥ 10⁹ times the implicit one.
        let band = explicit.s[tail..].iter().fold(0.0_f64, |m, s| m.max(s.abs()));
        assert!(band > 0.1 * CB * q * TS, "explicit band {band}");
    }
}

#[test]
fn matched_disturbance_gives_s_of_order_ts_times_disturbance() {
    // T_L[k] = 0.5 sin(2π·20·t_k) N·m, held over each sample, unknown to the controller
    // (T̂_L = 0). It enters eq. I2 as ë = … + T_L/J, so eq. I3 becomes
    // s_{k+1} = ŝ_{k+1} − b̂h u_sw + h·T_L[k]/J. In the sliding phase the projection (eq. I5)
    // cancels ŝ, leaving exactly s_{k+1} = h·T_L[k]/J, |s| ≤ h·0.5/J = 0.0381 rad/s —
    // provided Q exceeds the current needed, |ŝ|/(b̂h) ≈ |T_L|/K_t = 0.74 A (Q = 5 here).
    let tl = |k: usize| 0.5 * (2.0 * std::f64::consts::PI * 20.0 * k as f64 * TS).sin();
    let q = 5.0;
    let n = 4000;
    let r = run(Switching::Implicit { q }, 0.0, 0.0, n, tl);
    let from = 1000; // well after reaching: s₀/(b̂hQ) ≈ 392 samples
    for k in from..n - 1 {
        let expect = H * tl(k) / J;
        assert!((r.s[k + 1] - expect).abs() < 1e-9, "k = {k}: s = {} vs {expect}", r.s[k + 1]);
    }
    let bound = H * 0.5 / J;
    let worst = r.s[from..].iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    assert!(worst <= bound * (1.0 + 1e-9) && worst > 0.9 * bound, "{worst} vs {bound}");
    // The explicit sign law under the same disturbance: band of order b̂ Q ts = 0.255 rad/s.
    let explicit = run(Switching::Sign { q }, 0.0, 0.0, n, tl);
    let band = explicit.s[from..].iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    assert!(band > 3.0 * bound, "explicit {band} vs implicit bound {bound}");
}

#[test]
fn far_from_the_surface_it_saturates_and_equals_the_explicit_law() {
    // |ŝ| > Q b̂ h ⇒ u_sw = Q sgn(ŝ) (eq. I5); with sgn(ŝ) = sgn(s) this is Sign { q }.
    // Q b̂ h = 10·510·1.005e-4 = 0.51 rad/s; the samples below have |s| ≥ 5 rad/s.
    let q = 10.0;
    for k in [0.0, 3.0] {
        let mut imp = SlidingMode::new(cfg(Switching::Implicit { q }, k), TS).unwrap();
        let mut exp = SlidingMode::new(cfg(Switching::Sign { q }, k), TS).unwrap();
        for (r, m) in [
            (Reference::hold(1.0), Measurement::new(0.0, 0.0)),
            (Reference::hold(-1.0), Measurement::new(0.0, 3.0)),
            (Reference { theta: 0.3, omega: 2.0, alpha: -5.0 }, Measurement::new(0.2, -1.0)),
            (Reference::hold(0.0), Measurement::new(0.05, 0.0)),
        ] {
            let (a, b) = (imp.update(&r, &m), exp.update(&r, &m));
            assert_eq!(a, b, "k = {k}, {r:?}, {m:?}");
            assert_eq!(imp.telemetry().u_sw.unwrap().abs(), q);
            assert_eq!(imp.telemetry(), exp.telemetry());
        }
    }
}

#[test]
fn f32_lands_on_the_surface_too() {
    // Same step as above in f32 (the firmware type): after reaching, |s| stays at the f32
    // rounding level of s = C(θ_d − θ) (≈ C·ulp(1) ≈ 1e-5) and u_sw never changes sign.
    let model = NominalModel { j: J as f32, b: 0.0, kt: KT as f32, tl: 0.0 };
    let cfg = SlidingModeConfig {
        c: 100.0_f32,
        model,
        switching: Switching::Implicit { q: 10.0_f32 },
        k: 0.0,
        ..SlidingModeConfig::paper_cvsc()
    };
    let mut c = SlidingMode::new(cfg, 1e-4_f32).unwrap();
    let (mut th, mut w) = (0.0_f64, 0.0_f64);
    let mut u_sw = Vec::new();
    let mut s_tail = 0.0_f32;
    for i in 0..3000 {
        let cmd = c.update(&Reference::hold(1.0_f32), &Measurement::new(th as f32, w as f32));
        let t = c.telemetry();
        if i >= 2000 {
            u_sw.push(f64::from(t.u_sw.unwrap()));
            s_tail = s_tail.max(t.s.unwrap().abs());
        }
        (th, w) = plant_step(th, w, f64::from(cmd.iq_ref), 0.0);
    }
    assert!(s_tail < 1e-3, "f32 max |s| at rest = {s_tail}");
    assert_eq!(sign_changes(&u_sw), 0);
}
