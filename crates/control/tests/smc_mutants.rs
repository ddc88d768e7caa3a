//! Tests that close what mutation testing of `smc.rs` found unchecked (issue 10, cargo
//! mutants): the implicit law's consistency check on C (each of its three clauses) and the
//! `1 − b̂hK` share of the `K s` term in its prediction (eq. I4), with K ≠ 0, and the
//! accessors (`ts`). Expectations
//! are computed here from the documented equations (SlidingMode docs, I3–I6), not from
//! the code's output.

use pmsm_control::{
    Measurement, NominalModel, PositionController, Reference, SlidingMode, SlidingModeConfig,
    Switching,
};

const TS: f64 = 1e-4;

fn implicit(c: f64, model: NominalModel<f64>, k: f64, q: f64) -> SlidingModeConfig<f64> {
    SlidingModeConfig {
        c,
        model,
        switching: Switching::Implicit { q },
        k,
        ..SlidingModeConfig::paper_cvsc()
    }
}

const TABLE1_NO_B: NominalModel<f64> = NominalModel { j: 1.32e-3, b: 0.0, kt: 0.6732, tl: 0.0 };

#[test]
fn the_implicit_law_refuses_a_c_whose_prediction_overflows() {
    // C²·ts²/2 overflows (C·ts = 1e196) while b̂·h = 510·ts·(1 + C ts/2) ≈ 2.6e194 is finite.
    let e = SlidingMode::new(implicit(1e200, TABLE1_NO_B, 0.0, 1.0), TS).unwrap_err();
    assert_eq!(e.field, "c", "{e}");
    // b̂·h overflows to +∞ while C² and C²ts²/2 stay finite: C = 1e150 (C² = 1e300,
    // C²ts²/2 = 5e291), h = ts(1 + C ts/2) ≈ 5e141 s, b̂ = 1e80/1e-87 = 1e167, b̂h ≈ 5e308 > f64::MAX.
    // Then 1/(b̂h) = +0 and only the `1/(b̂h) > 0` clause refuses it (with `≥ 0` the law would
    // be built with 1 − b̂hK = 1 − ∞·0 = NaN).
    let huge_gain = NominalModel { j: 1e-87, b: 0.0, kt: 1e80, tl: 0.0 };
    let (c, cb) = (1e150, 1e80 / 1e-87);
    assert!((c * c * TS * TS).is_finite() && (cb * (TS * (1.0 + c * TS / 2.0))).is_infinite());
    let e = SlidingMode::new(implicit(c, huge_gain, 0.0, 1.0), TS).unwrap_err();
    assert_eq!(e.field, "c", "{e}");
    // Both just inside: C·ts = 1e150 (C²ts²/2 = 5e299), b̂ = 510.
    SlidingMode::new(implicit(1e154, TABLE1_NO_B, 0.0, 1.0), TS).unwrap();
}

#[test]
fn the_implicit_prediction_keeps_one_minus_b_h_k_of_s() {
    // θ_d = 1 held, θ = 0.99, ω = 0: s = C·0.01 = 1 rad/s, ė = 0, u_eq = 0 (B̂ = T̂_L = 0,
    // θ̇_d = θ̈_d = 0). h = ts(1 + C ts/2) = 1.005e-4 s, b̂ = 0.6732/1.32e-3 = 510.
    // ŝ = (1 − b̂hK)·s (eq. I4); u_sw = clamp(ŝ/(b̂h), ±Q) (I6); u = u_eq + u_sw + K s.
    let (c, k, q) = (100.0, 5.0, 1000.0);
    let bh = 0.6732 / 1.32e-3 * TS * (1.0 + c * TS / 2.0);
    let s = 1.0;
    let u_sw = (1.0 - bh * k) * s / bh;
    let mut smc = SlidingMode::new(implicit(c, TABLE1_NO_B, k, q), TS).unwrap();
    let cmd = smc.update(&Reference::hold(1.0), &Measurement::new(0.99, 0.0));
    let tel = smc.telemetry();
    assert!((tel.s.unwrap() - s).abs() < 1e-12);
    assert!((tel.u_sw.unwrap() - u_sw).abs() < 1e-9 * u_sw, "{:?} vs {u_sw}", tel.u_sw);
    assert!((cmd.iq_ref - (u_sw + k * s)).abs() < 1e-9 * cmd.iq_ref, "{}", cmd.iq_ref);
    // u_sw = 14.51 A here (with 1 + b̂hK it would be 24.51 A; the total u = s/(b̂h) = 19.51 A).
    assert!((u_sw - 14.51).abs() < 0.01, "{u_sw}");
}

#[test]
fn the_sample_period_is_reported_as_given() {
    for ts in [1e-4, 2.5e-4, 5e-4] {
        let smc = SlidingMode::new(SlidingModeConfig::<f64>::paper_adaptive(), ts).unwrap();
        assert_eq!(smc.ts(), ts);
    }
}
