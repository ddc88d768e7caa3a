//! Drift of the adaptive gain Ê in Fig. 3 over long runs (issue 10), for the paper's law
//! (eq. 35, no safeguard) and for each safeguard of the core (fig3-drive's values: dead zone
//! 0.5 rad/s, leakage 0.1 /s, projection Ê ≤ 10 A). Exact integrator, frictionless plant,
//! the built-in fig3's adaptive controller.
//!
//! `cargo run --release -p pmsm-scenario --example adaptive_drift [seconds ...]`
//! (default 4 100 300 600). Not run in CI: a 600 s run is 6e6 samples.

use pmsm_scenario::{builtin, load_builtin, Kind};
use pmsm_sim::MetricsSink;
use std::time::Instant;

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("seconds")).collect();
    let durations = if args.is_empty() { vec![4.0, 100.0, 300.0, 600.0] } else { args };
    let fig3 = builtin(Kind::Scenario, "fig3").expect("built-in fig3");
    let law = "controllers.3.switching";
    let variants: [(&str, Vec<String>); 5] = [
        ("paper (no safeguard)", vec![]),
        ("dead zone 0.5 rad/s", vec![format!("{law}.dead_zone=0.5")]),
        ("leakage 0.1 /s", vec![format!("{law}.leakage=0.1")]),
        ("projection <= 10 A", vec![format!("{law}.e_hat_max=10.0")]),
        (
            "all three",
            vec![
                format!("{law}.dead_zone=0.5"),
                format!("{law}.leakage=0.1"),
                format!("{law}.e_hat_max=10.0"),
            ],
        ),
    ];
    println!("| run (s) | law | Ê end (A) | max Ê (A) | drift: growth of max Ê over the 2nd half (A/s) | settled | peak |u| (A) | wall (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    for &d in &durations {
        for (label, extra) in &variants {
            let mut sets = vec![
                "timing.integrator=\"exact\"".to_string(),
                "friction.kind=\"none\"".to_string(),
                format!("timing.duration={d:?}"),
            ];
            sets.extend(extra.iter().cloned());
            let loaded = load_builtin(fig3, &sets).unwrap_or_else(|e| panic!("{e}"));
            let cfg = loaded.config();
            let c = &cfg.controllers[3];
            assert_eq!(c.name, "adaptive");
            let mut ctl = c.build(cfg.timing.ts, "controllers[3]").expect("valid controller");
            let mut sink = MetricsSink::new(cfg.metrics.clone());
            let t0 = Instant::now();
            loaded.sim.run(&mut ctl, &mut sink).unwrap_or_else(|e| panic!("{e}"));
            let wall = t0.elapsed().as_secs_f64();
            let m = sink.finish();
            println!(
                "| {d} | {label} | {:.3} | {:.3} | {:.3e} | {} | {:.1} | {wall:.2} |",
                m.e_hat_end.unwrap_or(f64::NAN),
                m.e_hat_max.unwrap_or(f64::NAN),
                m.e_hat_drift.unwrap_or(f64::NAN),
                m.e_hat_settled.map_or("–".into(), |s| s.to_string()),
                m.peak_command,
            );
        }
    }
}
