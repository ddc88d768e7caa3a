//! The scenario schema: a full TOML file parses, validates, runs and round-trips; unknown
//! keys are rejected at every level; validation errors name the dotted key path.

use pmsm_sim::{SimConfig, SimError, Simulation};

const FULL: &str = include_str!("../examples/full_scenario.toml");

fn parse(src: &str) -> SimConfig {
    toml::from_str(src).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_full_example_parses_validates_and_runs() {
    let mut cfg = parse(FULL);
    assert_eq!(cfg.controllers.len(), 4);
    assert_eq!(cfg.events.len(), 2);
    cfg.validate().unwrap();
    cfg.timing.duration = 0.05;
    let sim = Simulation::new(cfg).unwrap();
    for i in 0..4 {
        let (trace, m) = sim.run_trace(i).unwrap();
        assert_eq!(trace.len(), 50, "decimation 10 of 500 samples");
        assert!(m.iae.is_finite());
    }
}

#[test]
fn configs_round_trip_through_toml() {
    for cfg in [parse(FULL), SimConfig::default()] {
        let text = toml::to_string(&cfg).unwrap();
        let back: SimConfig = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, cfg, "{text}");
    }
    // An empty file is the default scenario (paper Table 1, Fig. 3 square, 4 s).
    assert_eq!(parse(""), SimConfig::default());
}

#[test]
fn unknown_keys_are_rejected_everywhere() {
    let cases = [
        ("bogus = 1\n", "top level"),
        ("[motor]\nbogus = 1\n", "motor"),
        ("[timing]\nts_us = 100\n", "timing"),
        ("[friction]\nkind = \"stribeck\"\nfcc = 1.0\n", "friction"),
        ("[current]\nkind = \"dq\"\nvdc = 300.0\n", "current"),
        ("[sensors]\nkind = \"encoder\"\ncpr = 10\n", "sensors"),
        ("[[controllers]]\nkind = \"pid\"\nkpp = 1.0\n", "controllers"),
        ("[[controllers]]\nkind = \"sliding_mode\"\nc = 1.0\nswitching = { kind = \"sign\", qq = 1.0 }\n", "switching"),
        ("[[events]]\ntime = 1.0\naction = { kind = \"set\", param = \"j\", value = 1.0, extra = 2 }\n", "events"),
        ("[[events]]\ntime = 1.0\naction = { kind = \"set\", param = \"mass\", value = 1.0 }\n", "param"),
        ("[metrics]\nbandd = 0.1\n", "metrics"),
        ("[cogging]\nslot = 12\n", "cogging"),
        ("[cogging]\nharmonics = [{ order = 1, amplitude = 0.1, phase = 0.0, k = 2 }]\n", "cogging harmonic"),
        ("[cogging]\nharmonics = [{ order = 1, amplitude = 0.1 }]\n", "cogging harmonic without phase"),
        ("[anticogging]\nk_t = 0.6\n", "anticogging"),
        ("[[controllers]]\nkind = \"pid\"\naccel_feedforward = { j = 1.0, kt = 1.0, b = 0.0 }\n", "accel_feedforward"),
        ("[[controllers]]\nkind = \"cascade\"\ndead_band = 0.1\n", "cascade"),
        ("[reference]\nkind = \"s_curve_move\"\nfrom = 0.0\nto = 1.0\nstart = 0.0\nv_max = 1.0\na_max = 1.0\n", "s_curve_move without j_max"),
    ];
    for (src, what) in cases {
        assert!(toml::from_str::<SimConfig>(src).is_err(), "{what}: `{src}` was accepted");
    }
}

fn path_of(src: &str) -> String {
    let cfg = parse(src);
    match cfg.validate() {
        Err(SimError::Invalid { path, .. } | SimError::Control { path, .. }) => path,
        other => panic!("expected an invalid-config error for `{src}`, got {other:?}"),
    }
}

#[test]
fn validation_errors_name_the_key_path() {
    assert_eq!(path_of("[motor]\nj = 0.0\n"), "motor.j");
    assert_eq!(path_of("[motor]\nr = -1.0\n"), "motor.r");
    assert_eq!(path_of("[timing]\nts = 0.0\n"), "timing.ts");
    // The Nyquist rule: a sine at or above 1/(2 T_s) = 5 kHz, a square of period ≤ 2 T_s.
    let sine = |f: f64| {
        format!("[reference]\nkind = \"sine\"\namplitude = 1.0\nfrequency = {f}\nphase = 0.0\noffset = 0.0\n")
    };
    assert_eq!(path_of(&sine(5000.0)), "reference.frequency");
    assert_eq!(path_of(&sine(1e6)), "reference.frequency");
    parse(&sine(4990.0)).validate().unwrap();
    let square =
        |p: f64| format!("[reference]\nkind = \"square\"\nlow = 0.0\nhigh = 1.0\nperiod = {p}\n");
    assert_eq!(path_of(&square(2e-4)), "reference.period");
    parse(&square(2.1e-4)).validate().unwrap();
    assert_eq!(path_of("[timing]\nsubsteps = 0\n"), "timing.substeps");
    assert_eq!(path_of("[current]\nkind = \"dq\"\nrate_multiple = 3\n"), "timing.substeps");
    assert_eq!(path_of("[current]\nkind = \"dq\"\nv_dc = 0.0\n"), "current.v_dc");
    assert_eq!(
        path_of("[current]\nkind = \"dq\"\n[current.current_loop]\nr = 0.0\n"),
        "current.current_loop.r"
    );
    assert_eq!(path_of("[friction]\nkind = \"stribeck\"\neps = 1e-5\n"), "friction.eps");
    assert_eq!(
        path_of("[sensors]\nkind = \"encoder\"\ncounts_per_rev = 0\n"),
        "sensors.counts_per_rev"
    );
    assert_eq!(
        path_of("[sensors]\nkind = \"encoder\"\nspeed = { kind = \"pll\", bandwidth = 1e5 }\n"),
        "sensors.speed.bandwidth"
    );
    assert_eq!(path_of("[noise]\ntheta = -1.0\n"), "noise.theta");
    assert_eq!(
        path_of("[reference]\nkind = \"square\"\nlow = 0.0\nhigh = 1.0\nperiod = 0.0\n"),
        "reference.period"
    );
    assert_eq!(
        path_of("[[controllers]]\nkind = \"pid\"\n[[controllers]]\nkind = \"sliding_mode\"\nc = 100.0\nswitching = { kind = \"sign\", q = -1.0 }\n"),
        "controllers[1].switching.q"
    );
    assert_eq!(
        path_of("[[controllers]]\nkind = \"pid\"\n[[controllers]]\nkind = \"pid\"\n"),
        "controllers[1].name"
    );
    let events = "[[events]]\ntime = 1.0\naction = { kind = \"set\", param = \"load_torque\", value = 1.0 }\n\
                  [[events]]\ntime = -1.0\naction = { kind = \"set\", param = \"load_torque\", value = 1.0 }\n";
    assert_eq!(path_of(events), "events[1].time");
    let events =
        "[[events]]\ntime = 1.0\naction = { kind = \"scale\", param = \"j\", factor = -1.0 }\n";
    assert_eq!(path_of(events), "events[0].action.factor");
    assert_eq!(path_of("[metrics]\nhp_cutoff = 6000.0\n"), "metrics.hp_cutoff");
    assert_eq!(path_of("[output]\ndecimation = 0\n"), "output.decimation");
    assert_eq!(path_of("[limits]\nomega = nan\n"), "limits.omega");
    assert_eq!(path_of("[cogging]\nslots = 0\n"), "cogging.slots");
    let cog = "[cogging]\nharmonics = [{ order = 1, amplitude = 0.1, phase = 0.0 }, { order = 0, amplitude = 0.1, phase = 0.0 }]\n";
    assert_eq!(path_of(cog), "cogging.harmonics[1].order");
    let cog = "[cogging]\nharmonics = [{ order = 1, amplitude = inf, phase = 0.0 }]\n";
    assert_eq!(path_of(cog), "cogging.harmonics[0].amplitude");
    assert_eq!(path_of("[anticogging]\n"), "anticogging");
    assert_eq!(path_of("[cogging]\n[anticogging]\nkt = 0.0\n"), "anticogging.kt");
    let anti =
        "[cogging]\n[anticogging]\nharmonics = [{ order = 2, amplitude = 0.1, phase = nan }]\n";
    assert_eq!(path_of(anti), "anticogging.harmonics[0].phase");
    assert_eq!(path_of("[cogging]\n[anticogging]\ntable = [0.0, 1.0]\n"), "anticogging.table");
    let table = format!("[cogging]\n[anticogging]\ntable = [nan{}]\n", ", 0.0".repeat(255));
    assert_eq!(path_of(&table), "anticogging.table");
    let table =
        format!("[cogging]\n[anticogging]\nharmonics = []\ntable = [0.0{}]\n", ", 0.0".repeat(255));
    assert_eq!(path_of(&table), "anticogging.table");
    assert_eq!(path_of("[timing]\nintegrator = \"exact\"\n[cogging]\n"), "timing.integrator");
    assert_eq!(
        path_of("[[controllers]]\nkind = \"pid\"\ndeadband = -1.0\n"),
        "controllers[0].deadband"
    );
    assert_eq!(
        path_of(
            "[[controllers]]\nkind = \"cascade\"\naccel_feedforward = { j = 1e-3, kt = 0.0 }\n"
        ),
        "controllers[0].accel_feedforward.kt"
    );
    let r = "[reference]\nkind = \"s_curve_square\"\nlow = 0.0\nhigh = 4.0\nperiod = 2.0\nv_max = 40.0\na_max = 2000.0\nj_max = 0.0\n";
    assert_eq!(path_of(r), "reference.j_max");
}

#[test]
fn first_sample_reports_only_what_fails_at_t_0() {
    let with = |extra: &str| {
        let src = format!(
            "[[controllers]]\nkind = \"sliding_mode\"\nc = 100.0\nk = 5.0\n\
             switching = {{ kind = \"sign\", q = 10.0 }}\n{extra}"
        );
        Simulation::new(parse(&src)).unwrap()
    };
    with("").first_sample(0).unwrap();
    // A 1e308 set-point is beyond the controller's input bounds: a fault at t = 0.
    let e = with("[reference]\nkind = \"hold\"\ntheta = 1e308\n").first_sample(0).unwrap_err();
    assert!(matches!(e, SimError::ControllerFault { time, .. } if time == 0.0), "{e:?}");
    // A runaway bound crossed during the first sample's integration is the run's failure,
    // not bad input (the full run reports it at t = T_s).
    let sim = with("[limits]\nomega = 1e-9\n");
    sim.first_sample(0).unwrap();
    match sim.run_metrics(0) {
        Err(SimError::Diverged { time, .. }) => assert!((time - 1e-4).abs() < 1e-15),
        other => panic!("{other:?}"),
    }
    assert!(with("").first_sample(1).is_err(), "no controller 1");
}
