//! Paper Fig. 3 (SPEC §3: ideal current source, square 0 ↔ 4 rad of period 2 s, T_L = 2 N·m
//! at 0.5 s, B → 5B at 2.5 s) with the implicit discrete-time sliding mode
//! (`switching = { kind = "implicit", q = … }`, read here from TOML) beside CVSC (eq. 40) at
//! the same switching current Q = 40 A: both track, and the implicit law has far less
//! high-frequency command activity (the chattering metrics `hf_rms`, `tv_per_s`).

use pmsm_control::{SlidingModeConfig, Switching};
use pmsm_sim::{Action, ControllerLaw, Event, MotorParams, Param, SimConfig, Simulation};

const SCENARIO: &str = r#"
[[controllers]]
kind = "sliding_mode"
name = "implicit"
c = 100.0
switching = { kind = "implicit", q = 40.0 }

[[controllers]]
kind = "sliding_mode"
name = "cvsc"
c = 100.0
switching = { kind = "sign", q = 40.0 }
"#;

#[test]
fn fig3_implicit_tracks_and_chatters_far_less_than_cvsc() {
    let mut cfg: SimConfig = toml::from_str(SCENARIO).unwrap();
    assert_eq!(
        cfg.controllers[0].law,
        ControllerLaw::SlidingMode(SlidingModeConfig {
            switching: Switching::Implicit { q: 40.0 },
            ..SlidingModeConfig::paper_cvsc()
        })
    );
    cfg.events = vec![
        Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
        Event { time: 2.5, action: Action::Scale { param: Param::B, factor: 5.0 } },
    ];
    // The schema round-trips the new kind.
    let back: SimConfig = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
    let sim = Simulation::new(cfg).unwrap();
    let (tr, imp) = sim.run_trace(0).unwrap();
    let (_, cvsc) = sim.run_trace(1).unwrap();
    assert!(tr.iq_ref().iter().all(|u| u.is_finite()));
    // Tracks: the four steps settle (2 %) within 0.1 s (reaching takes s₀/(b̂hQ) ≈
    // 400/(510·1.005e-4·40) ≈ 195 samples ≈ 20 ms, then e decays with 1/C = 10 ms).
    assert_eq!(imp.steps.len(), 4, "{:?}", imp.steps);
    for s in &imp.steps {
        assert!(s.settling_time.is_some_and(|t| t < 0.1), "{s:?}");
        assert!(s.overshoot < 1.0, "{s:?}");
    }
    // Under the unknown 2 N·m load (matched disturbance, held over each sample to first
    // order) the implicit law holds s = h·T_L/J with h = ts(1 + C ts/2) (SlidingMode docs),
    // i.e. a steady error e = s/C = 1.005e-4·2/1.32e-3/100 = 1.52 mrad: O(ts·disturbance).
    let e_ss = 1e-4 * (1.0 + 100.0 * 1e-4 / 2.0) * 2.0 / MotorParams::table1().j / 100.0;
    assert!((imp.final_error - e_ss).abs() < 0.1 * e_ss, "{} vs {e_ss}", imp.final_error);
    // Chattering: CVSC switches ±Q = ±40 A every sample or two at rest; the implicit law's
    // command is a continuous function of the state there. Measured (2026-12-17): 5e-13 vs 39 A hf_rms and 4e-11 vs 7.5e5 A/s on
    // the quiet rows; 1.4 vs 39 A and 141 vs 7.4e5 A/s over the run. Demand a factor 1e6 on
    // the quiet rows and 10 over the whole run (which includes the reference steps).
    let (hi, hc) = (imp.hf_rms_steady.unwrap(), cvsc.hf_rms_steady.unwrap());
    let (ti, tc) = (imp.tv_per_s_steady.unwrap(), cvsc.tv_per_s_steady.unwrap());
    println!("hf_rms_steady implicit {hi:e} cvsc {hc:e}; tv_per_s_steady {ti:e} vs {tc:e}");
    println!(
        "hf_rms {:e} vs {:e}; tv_per_s {:e} vs {:e}",
        imp.hf_rms, cvsc.hf_rms, imp.tv_per_s, cvsc.tv_per_s
    );
    assert!(hi * 1e6 < hc && ti * 1e6 < tc);
    assert!(imp.hf_rms * 10.0 < cvsc.hf_rms && imp.tv_per_s * 10.0 < cvsc.tv_per_s);
}
