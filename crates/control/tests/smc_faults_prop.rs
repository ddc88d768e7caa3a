//! Sliding-mode family under bad inputs (NaN, ±∞, 1e30 on every input field), the non-finite
//! state guard, reset, and property tests (any sane finite input → finite output within the
//! limit).

mod common;
use common::to_f32;
use pmsm_control::{
    AdaptiveConfig, Command, Dq, Fault, Measurement, OutputLimit, PositionController, Real,
    Reference, SlidingMode, SlidingModeConfig, SuperTwisting, SuperTwistingConfig, Switching,
};
use proptest::prelude::*;

/// Every controller under test: the paper's three, saturation, power rate, adaptive with all
/// safeguards, super-twisting; all with a 20 A limit except the paper ones.
fn controllers<T: Real>() -> Vec<(&'static str, Box<dyn Ctl<T>>)> {
    let ts = T::lit(1e-4);
    let limit = OutputLimit::new(T::lit(20.0)).unwrap();
    let mut safe = AdaptiveConfig::new(T::lit(20.0));
    safe.e_hat0 = T::lit(1.0);
    safe.dead_zone = Some(T::lit(0.01));
    safe.leakage = Some(T::lit(1.0));
    safe.e_hat_min = Some(T::lit(0.5));
    safe.e_hat_max = Some(T::lit(10.0));
    safe.freeze_on_saturation = true;
    let smc = |cfg: SlidingModeConfig<T>| -> Box<dyn Ctl<T>> {
        Box::new(SlidingMode::new(cfg, ts).unwrap())
    };
    vec![
        ("cvsc", smc(SlidingModeConfig::paper_cvsc())),
        ("two_phase", smc(SlidingModeConfig::paper_two_phase())),
        ("adaptive", smc(SlidingModeConfig::paper_adaptive())),
        (
            "saturation",
            smc(SlidingModeConfig {
                switching: Switching::Saturation { q: T::lit(40.0), phi: T::lit(5.0) },
                limit,
                ..SlidingModeConfig::paper_cvsc()
            }),
        ),
        (
            "power_rate",
            smc(SlidingModeConfig {
                switching: Switching::PowerRate { q: T::lit(3.0), alpha: T::lit(0.5) },
                limit,
                ..SlidingModeConfig::paper_two_phase()
            }),
        ),
        (
            "implicit",
            smc(SlidingModeConfig {
                switching: Switching::Implicit { q: T::lit(10.0) },
                limit,
                ..SlidingModeConfig::paper_two_phase()
            }),
        ),
        (
            "adaptive_safe",
            smc(SlidingModeConfig {
                switching: Switching::Adaptive(safe),
                limit,
                ..SlidingModeConfig::paper_adaptive()
            }),
        ),
        (
            "super_twisting",
            Box::new(
                SuperTwisting::new(
                    SuperTwistingConfig { limit, ..SuperTwistingConfig::paper_comparison() },
                    ts,
                )
                .unwrap(),
            ),
        ),
    ]
}

/// A controller that can also be cloned behind a box (to compare "with" and "without" a bad
/// sample).
trait Ctl<T: Real>: PositionController<T> {
    fn boxed_clone(&self) -> Box<dyn Ctl<T>>;
}
impl<T: Real, C: PositionController<T> + Clone + 'static> Ctl<T> for C {
    fn boxed_clone(&self) -> Box<dyn Ctl<T>> {
        Box::new(self.clone())
    }
}

fn healthy<T: Real>(k: usize) -> (Reference<T>, Measurement<T>) {
    let t = k as f64 * 1e-4;
    let r = Reference { theta: T::lit(1.0 + 0.5 * t), omega: T::lit(0.5), alpha: T::zero() };
    let m = Measurement {
        theta: T::lit(0.9 + 0.6 * t),
        omega: T::lit(0.3 + 0.1 * (k % 3) as f64),
        currents: Some(Dq { d: T::lit(0.1), q: T::lit(2.0) }),
    };
    (r, m)
}

/// Sets input field `i` (0..7) of (r, m) to `x`.
fn poison<T: Real>(r: &mut Reference<T>, m: &mut Measurement<T>, i: usize, x: T) {
    match i {
        0 => r.theta = x,
        1 => r.omega = x,
        2 => r.alpha = x,
        3 => m.theta = x,
        4 => m.omega = x,
        5 => m.currents.as_mut().unwrap().d = x,
        _ => m.currents.as_mut().unwrap().q = x,
    }
}

fn bad_inputs_are_rejected_and_leave_no_trace<T: Real>() {
    let bad = [
        (T::nan(), Fault::NON_FINITE_INPUT),
        (T::infinity(), Fault::NON_FINITE_INPUT),
        (T::neg_infinity(), Fault::NON_FINITE_INPUT),
        (T::lit(1e30), Fault::ABSURD_INPUT),
        (T::lit(-1e30), Fault::ABSURD_INPUT),
    ];
    for (name, mut ctl) in controllers::<T>() {
        for k in 0..50 {
            let (r, m) = healthy::<T>(k);
            ctl.update(&r, &m);
        }
        for field in 0..7 {
            for &(x, expected) in &bad {
                let mut twin = ctl.boxed_clone();
                let (mut r, mut m) = healthy::<T>(50);
                poison(&mut r, &mut m, field, x);
                let telemetry_before = ctl.telemetry();
                let cmd = ctl.update(&r, &m);
                assert_eq!(cmd, Command::safe(expected), "{name} field {field} value {x:?}");
                assert_eq!(cmd.iq_ref, T::zero());
                assert_eq!(ctl.telemetry(), telemetry_before, "{name}: telemetry changed");
                // The next healthy samples are exactly what they would have been.
                for k in 51..55 {
                    let (r, m) = healthy::<T>(k);
                    assert_eq!(
                        ctl.update(&r, &m),
                        twin.update(&r, &m),
                        "{name} field {field} {x:?}"
                    );
                    assert_eq!(ctl.telemetry(), twin.telemetry());
                }
            }
        }
    }
}

#[test]
fn bad_inputs_give_the_safe_output_f32() {
    bad_inputs_are_rejected_and_leave_no_trace::<f32>();
}

#[test]
fn bad_inputs_give_the_safe_output_f64() {
    bad_inputs_are_rejected_and_leave_no_trace::<f64>();
}

/// Ê must never become non-finite: an update that would overflow is held and the sample
/// gives the safe output with NON_FINITE_STATE; a harmless sample afterwards still works.
#[test]
fn adaptive_gain_overflow_is_held_and_flagged() {
    // f32: Ê₀ = 3.4e38 (f32::MAX ≈ 3.403e38), γ = 1e-30 → per-sample increment
    // ts·510/γ·|s| = 5.1e28·|s|; with |s| = 1e8 (e = 1e6 rad) that is 5.1e36 → overflow.
    let mut a = AdaptiveConfig::new(1e-30_f32);
    a.e_hat0 = 3.4e38;
    let cfg = SlidingModeConfig {
        switching: Switching::Adaptive(a),
        k: 0.0,
        ..SlidingModeConfig::paper_adaptive()
    };
    let mut c = SlidingMode::new(cfg, 1e-4).unwrap();
    let cmd = c.update(&Reference::hold(1e6), &Measurement::new(0.0, 0.0));
    assert_eq!(cmd, Command::safe(Fault::NON_FINITE_STATE));
    assert_eq!(c.e_hat(), Some(3.4e38));
    assert_eq!(c.telemetry().s, None); // no healthy sample yet
                                       // On the surface (s = 0) the increment is 0: a finite command Ê·sgn(0) = 0 → u = u_eq = 0.
    let cmd = c.update(&Reference::hold(0.0), &Measurement::new(0.0, 0.0));
    assert_eq!(cmd, Command { iq_ref: 0.0, saturated: false, fault: Fault::NONE });
    assert_eq!(c.e_hat(), Some(3.4e38));
}

/// A command that overflows (huge but in-bounds input × huge gain) is the safe output, not a
/// full-scale current.
#[test]
fn overflowing_command_is_safe_not_full_scale() {
    let cfg = SlidingModeConfig {
        c: 1e33_f32,
        limit: OutputLimit::new(10.0).unwrap(),
        ..SlidingModeConfig::paper_cvsc()
    };
    let mut c = SlidingMode::new(cfg, 1e-4).unwrap();
    // s = 1e33·1e6 = 1e39 = ∞ in f32 (f32::MAX ≈ 3.4e38).
    let cmd = c.update(&Reference::hold(1e6), &Measurement::new(0.0, 0.0));
    assert_eq!(cmd, Command::safe(Fault::NON_FINITE_STATE));
}

/// reset() clears the state (Ê → Ê₀, v → 0, telemetry empty) and keeps the configuration:
/// afterwards the controller behaves like a freshly built one.
#[test]
fn reset_clears_state_only() {
    for (name, mut ctl) in controllers::<f64>() {
        let fresh = ctl.boxed_clone();
        let mut fresh = fresh;
        for k in 0..500 {
            let (r, m) = healthy::<f64>(k);
            ctl.update(&r, &m);
        }
        ctl.reset();
        assert_eq!(ctl.telemetry(), pmsm_control::Telemetry::default(), "{name}");
        for k in 0..20 {
            let (r, m) = healthy::<f64>(k * 7);
            assert_eq!(ctl.update(&r, &m), fresh.update(&r, &m), "{name}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Property tests
// ---------------------------------------------------------------------------------------

#[derive(Clone, Debug)]
struct Sample {
    r: Reference<f64>,
    m: Measurement<f64>,
}

fn sample() -> impl Strategy<Value = Sample> {
    (-1e3..1e3f64, -1e4..1e4f64, -1e6..1e6f64, -1e3..1e3f64, -1e4..1e4f64).prop_map(
        |(td, wd, ad, t, w)| Sample {
            r: Reference { theta: td, omega: wd, alpha: ad },
            m: Measurement::new(t, w),
        },
    )
}

/// Any valid switching law with random (valid) parameters.
fn switching() -> impl Strategy<Value = Switching<f64>> {
    prop_oneof![
        (0.0..100.0f64).prop_map(|q| Switching::Sign { q }),
        (0.0..100.0f64, 1e-3..100.0f64).prop_map(|(q, phi)| Switching::Saturation { q, phi }),
        (0.0..100.0f64, 0.01..0.99f64).prop_map(|(q, alpha)| Switching::PowerRate { q, alpha }),
        (
            1e-3..1e4f64,
            0.0..10.0f64,
            prop::option::of(0.0..5.0f64),
            prop::option::of(0.0..1e4f64),
            any::<bool>(),
            any::<bool>()
        )
            .prop_map(|(gamma, e0, dz, sigma, bounded, freeze)| {
                let mut a = AdaptiveConfig::new(gamma);
                a.e_hat0 = e0;
                a.dead_zone = dz;
                a.leakage = sigma;
                if bounded {
                    a.e_hat_min = Some(0.0);
                    a.e_hat_max = Some(e0 + 20.0);
                }
                a.freeze_on_saturation = freeze;
                Switching::Adaptive(a)
            }),
    ]
}

fn check_outputs<T: Real>(
    ctl: &mut dyn PositionController<T>,
    samples: &[Sample],
    limit: T,
) -> Result<(), TestCaseError> {
    for s in samples {
        let r = Reference {
            theta: T::lit(s.r.theta),
            omega: T::lit(s.r.omega),
            alpha: T::lit(s.r.alpha),
        };
        let m = Measurement::new(T::lit(s.m.theta), T::lit(s.m.omega));
        let cmd = ctl.update(&r, &m);
        prop_assert!(cmd.iq_ref.is_finite(), "{:?}", cmd);
        prop_assert!(cmd.iq_ref.abs() <= limit, "{:?}", cmd);
        prop_assert!(cmd.fault.is_none(), "{:?}", cmd);
        if let Some(e) = ctl.telemetry().e_hat {
            prop_assert!(e.is_finite() && e >= T::zero());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every switching law, f64 and f32, limited or unlimited: finite output within the limit.
    #[test]
    fn sliding_mode_output_is_finite_and_limited(
        sw in switching(),
        c in 1.0..1000.0f64,
        k in 0.0..30.0f64,
        limit in prop::option::of(0.1..100.0f64),
        samples in prop::collection::vec(sample(), 1..40),
    ) {
        let lim = limit.map_or(f64::INFINITY, |x| x);
        let cfg = SlidingModeConfig {
            c, switching: sw, k, limit: OutputLimit::new(lim).unwrap(), ..SlidingModeConfig::paper_cvsc()
        };
        let mut c64 = SlidingMode::new(cfg, 1e-4).unwrap();
        check_outputs(&mut c64, &samples, lim)?;
        let cfg32 = SlidingModeConfig {
            c: c as f32, switching: to_f32(sw), k: k as f32,
            limit: OutputLimit::new(lim as f32).unwrap(), ..SlidingModeConfig::paper_cvsc()
        };
        let mut c32 = SlidingMode::new(cfg32, 1e-4_f32).unwrap();
        check_outputs(&mut c32, &samples, lim as f32)?;
    }

    /// Super-twisting, f64 and f32, with random gains, limited or unlimited.
    #[test]
    fn super_twisting_output_is_finite_and_limited(
        c in 1.0..1000.0f64,
        rate in 1.0..1e5f64,
        limit in prop::option::of(0.1..100.0f64),
        samples in prop::collection::vec(sample(), 1..40),
    ) {
        let lim = limit.map_or(f64::INFINITY, |x| x);
        let cfg = SuperTwistingConfig {
            limit: OutputLimit::new(lim).unwrap(),
            ..SuperTwistingConfig::levant(c, Default::default(), rate)
        };
        let mut s64 = SuperTwisting::new(cfg, 1e-4).unwrap();
        check_outputs(&mut s64, &samples, lim)?;
        prop_assert!(s64.v().abs() <= lim);
        let cfg32 = SuperTwistingConfig {
            limit: OutputLimit::new(lim as f32).unwrap(),
            ..SuperTwistingConfig::levant(c as f32, Default::default(), rate as f32)
        };
        let mut s32 = SuperTwisting::new(cfg32, 1e-4_f32).unwrap();
        check_outputs(&mut s32, &samples, lim as f32)?;
    }
}
