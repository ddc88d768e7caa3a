//! The adaptive law's drift in Fig. 3 (issue 10) over a long run with the exact integrator:
//! the paper's law (eq. 35, no safeguard) keeps growing and is flagged, the core's leakage
//! and projection safeguards bound Ê and are reported settled.

use pmsm_scenario::{builtin, load_builtin, Kind};
use pmsm_sim::{Metrics, MetricsSink};

/// Built-in fig3's adaptive controller, frictionless, exact integrator, for
/// `seconds`, with extra `--set` overrides of its switching law.
fn fig3_adaptive(seconds: f64, law: &[&str]) -> Metrics {
    let mut sets = vec![
        "timing.integrator=\"exact\"".to_string(),
        "friction.kind=\"none\"".to_string(),
        format!("timing.duration={seconds:?}"),
    ];
    sets.extend(law.iter().map(|s| format!("controllers.3.switching.{s}")));
    let loaded = load_builtin(builtin(Kind::Scenario, "fig3").unwrap(), &sets).unwrap();
    let cfg = loaded.config();
    assert_eq!(cfg.controllers[3].name, "adaptive");
    let mut ctl = cfg.controllers[3].build(cfg.timing.ts, "controllers[3]").unwrap();
    let mut sink = MetricsSink::new(cfg.metrics.clone());
    loaded.sim.run(&mut ctl, &mut sink).unwrap();
    sink.finish()
}

#[test]
fn safeguards_bound_the_adaptive_gain_the_paper_law_does_not() {
    // 40 s = 20 periods of the square wave (4e5 samples); the leakage runs are 100 s,
    // five leakage time constants 1/σ = 10 s per half of the run.
    let (t, t_leak) = (40.0, 100.0);
    let paper = fig3_adaptive(t, &[]);
    let (paper_end, paper_rate) = (paper.e_hat_end.unwrap(), paper.e_hat_drift.unwrap());
    // Monotone law: the running max is the end value, and it grows over the second half.
    assert_eq!(paper.e_hat_max, paper.e_hat_end);
    assert!(paper_rate > 0.0 && paper.e_hat_settled == Some(false), "{paper_rate}");

    // Leakage σ = 0.1 /s: Ê rises at each step and leaks between them, a bounded cycle.
    let leak = fig3_adaptive(t_leak, &["leakage=0.1"]);
    assert_eq!(leak.e_hat_settled, Some(true), "{:?}", leak.e_hat_drift);
    assert!(leak.e_hat_max.unwrap() < 0.5 * paper_end, "{:?} vs {paper_end}", leak.e_hat_max);

    // Projection onto Ê ≤ 1 A: reached within the run, then held exactly.
    let proj = fig3_adaptive(t, &["e_hat_max=1.0"]);
    assert_eq!((proj.e_hat_max, proj.e_hat_end), (Some(1.0), Some(1.0)));
    assert_eq!((proj.e_hat_drift, proj.e_hat_settled), (Some(0.0), Some(true)));

    // All three (fig3-drive's values): settled, and below the leakage-only cycle.
    let all = fig3_adaptive(t_leak, &["dead_zone=0.5", "leakage=0.1", "e_hat_max=10.0"]);
    assert_eq!(all.e_hat_settled, Some(true), "{:?}", all.e_hat_drift);
    assert!(all.e_hat_max.unwrap() <= leak.e_hat_max.unwrap());
}
