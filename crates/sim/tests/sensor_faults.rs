//! Sensor faults in a scenario (`[[sensor_faults]]`): the drive's supervisor trips on a
//! frozen encoder after exactly its watchdog timeout, not on a shorter freeze nor on a
//! stuck (still "fresh") sensor; the adaptive law integrates the frozen |s| linearly
//! (eq. 35 by hand) until its projection stops it.

use pmsm_control::Fault;
use pmsm_sim::{SimConfig, SimError, Simulation};

/// Paper mode, hold θ_d = 1 rad from θ(0) = 0, the paper's adaptive law with an explicit
/// model (so the expected rates below use these literals), then `extra` TOML.
fn scenario(extra: &str) -> SimConfig {
    let src = format!(
        r#"
        [timing]
        duration = 0.1
        [reference]
        kind = "hold"
        theta = 1.0
        [[controllers]]
        kind = "sliding_mode"
        name = "adaptive"
        c = 100.0
        k = 5.0
        model = {{ j = 1.32e-3, b = 0.093e-3, kt = 0.6732, tl = 0.0 }}
        switching = {{ kind = "adaptive", gamma = 2000.0 }}
        {extra}
        "#
    );
    toml::from_str(&src).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

const SUPERVISOR: &str =
    "[supervisor]\nwatchdog_timeout = 1e-3\nmax_following_error = 1e9\nmax_speed = 1e9\n";

fn freeze(kind: &str, start: f64, duration: f64) -> String {
    format!("[[sensor_faults]]\nkind = \"{kind}\"\nstart = {start}\nduration = {duration}\n")
}

#[test]
fn the_watchdog_trips_on_a_frozen_encoder_after_its_timeout() {
    // Freeze from t = 0.05 s (k = 500). 1 ms at 100 µs allows 10 stale samples
    // (k = 500..=509); the 11th, k = 510, trips: t = 0.051 s.
    let cfg = scenario(&format!("{SUPERVISOR}{}", freeze("freeze", 0.05, 0.01)));
    let sim = Simulation::new(cfg).unwrap();
    match sim.run_trace(0) {
        Err(SimError::ControllerFault { time, fault }) => {
            assert!((time - 0.051).abs() < 1e-12, "{time}");
            assert_eq!(fault, Fault::STALE_MEASUREMENT, "{fault}");
        }
        other => panic!("expected a watchdog trip, got {other:?}"),
    }
    // A 1 ms freeze (10 samples) is within the timeout: the run completes.
    let cfg = scenario(&format!("{SUPERVISOR}{}", freeze("freeze", 0.05, 0.001)));
    Simulation::new(cfg).unwrap().run_trace(0).unwrap();
    // A stuck sensor still reports fresh samples: the watchdog cannot see it.
    let cfg = scenario(&format!("{SUPERVISOR}{}", freeze("stuck", 0.05, 0.01)));
    let (trace, _) = Simulation::new(cfg).unwrap().run_trace(0).unwrap();
    let rows: Vec<_> = trace.rows().collect();
    assert!(rows[500..600].iter().all(|r| r.theta_meas == rows[499].theta_meas));
    assert_ne!(rows[600].theta_meas, rows[499].theta_meas);
    // Without the fault the same scenario runs through.
    Simulation::new(scenario(SUPERVISOR)).unwrap().run_trace(0).unwrap();
}

#[test]
fn isolated_drops_pass_the_watchdog_and_are_reproducible() {
    // p = 0.2: a run of 11 lost samples has probability 0.2^11 ≈ 2e-8 per sample.
    let drops = "[[sensor_faults]]\nkind = \"drop\"\nprobability = 0.2\nseed = 5\n";
    let cfg = scenario(&format!("{SUPERVISOR}{drops}"));
    let sim = Simulation::new(cfg).unwrap();
    let (a, ma) = sim.run_trace(0).unwrap();
    let (b, mb) = sim.run_trace(0).unwrap();
    assert_eq!(ma, mb);
    let theta_m = |t: &pmsm_sim::Trace| t.rows().map(|r| r.theta_meas).collect::<Vec<_>>();
    assert_eq!(theta_m(&a), theta_m(&b));
    // While the rotor moves, a lost sample shows as a repeated θ_m: about 20 % of them.
    let rows: Vec<_> = a.rows().collect();
    let moving: Vec<_> = rows.windows(2).filter(|w| w[1].theta != w[0].theta).collect();
    let repeated = moving.iter().filter(|w| w[1].theta_meas == w[0].theta_meas).count();
    let frac = repeated as f64 / moving.len() as f64;
    assert!(moving.len() > 500 && (frac - 0.2).abs() < 0.05, "{repeated}/{}", moving.len());
}

#[test]
fn the_adaptive_law_integrates_a_frozen_surface_linearly() {
    // Freeze during the transient from t = 0.2 ms (k = 2) for 5 ms, no supervisor. The
    // controller sees the measurement of k = 1 for k = 2..=51, so s is constant from k = 1
    // and eq. 35 (forward Euler) adds ts·(K̂t/Ĵ)/γ·|s| to Ê every sample.
    let cfg = scenario(&freeze("freeze", 0.0002, 0.005));
    let (trace, _) = Simulation::new(cfg).unwrap().run_trace(0).unwrap();
    let rows: Vec<_> = trace.rows().collect();
    let last_fresh = &rows[1];
    let s = 100.0 * (1.0 - last_fresh.theta_meas) + (0.0 - last_fresh.omega_meas);
    let rate = 1e-4 * (0.6732 / 1.32e-3) / 2000.0 * s.abs();
    assert!(s.abs() > 10.0, "the freeze must catch the transient, s = {s}");
    for n in [1usize, 20, 50] {
        // Row k reports Ê[k], the value used at k (before its update).
        let expected = last_fresh.e_hat + n as f64 * rate;
        let got = rows[1 + n].e_hat;
        assert!((got - expected).abs() < 1e-9 * expected, "n = {n}: {got} vs {expected}");
    }
    // It does not stop by itself, and the command grows with it while θ overshoots the
    // 1 rad target by more than a radian (the controller still sees θ_m ≈ 1 mrad).
    assert!(rows[51].iq_ref.abs() > rows[2].iq_ref.abs());
    assert!(rows[51].theta > 2.0, "{}", rows[51].theta);

    // With the projection Ê ≤ 0.05 A it stops at the bound (reached after ~26 samples).
    let mut cfg = scenario(&freeze("freeze", 0.0002, 0.005));
    if let pmsm_sim::ControllerLaw::SlidingMode(c) = &mut cfg.controllers[0].law {
        if let pmsm_control::Switching::Adaptive(a) = &mut c.switching {
            a.e_hat_max = Some(0.05);
        }
    }
    let (trace, _) = Simulation::new(cfg).unwrap().run_trace(0).unwrap();
    let rows: Vec<_> = trace.rows().collect();
    assert_eq!(rows[51].e_hat, 0.05);
    assert!(rows.iter().all(|r| r.e_hat <= 0.05));
}

#[test]
fn faults_parse_validate_with_located_paths_and_round_trip() {
    let cfg = scenario(
        "[[sensor_faults]]\nkind = \"delay\"\nsamples = 3\n\
         [[sensor_faults]]\nkind = \"drop\"\nprobability = 0.1\nseed = 2\nstart = 0.01\nduration = 0.02\n",
    );
    cfg.validate().unwrap();
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(toml::from_str::<SimConfig>(&text).unwrap(), cfg, "{text}");
    let bad = scenario("[[sensor_faults]]\nkind = \"freeze\"\n[[sensor_faults]]\nkind = \"drop\"\nprobability = 2.0\n");
    assert_eq!(bad.validate().unwrap_err().path(), Some("sensor_faults[1].probability"));
    // Unknown keys and kinds are refused.
    for src in [
        "[[sensor_faults]]\nkind = \"freeze\"\nprobability = 0.1\n",
        "[[sensor_faults]]\nkind = \"melt\"\n",
    ] {
        assert!(toml::from_str::<SimConfig>(src).is_err(), "{src}");
    }
    // A delay shifts the delivered position by exactly its samples.
    let (trace, _) =
        Simulation::new(scenario("[[sensor_faults]]\nkind = \"delay\"\nsamples = 3\n"))
            .unwrap()
            .run_trace(0)
            .unwrap();
    let rows: Vec<_> = trace.rows().collect();
    for k in [3usize, 100, 999] {
        assert_eq!(rows[k].theta_meas, rows[k - 3].theta, "k = {k}");
    }
}
