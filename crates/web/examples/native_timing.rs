//! The native baseline of the page's benchmark (.ci/web-test.mjs runs it right after the
//! browser's, on the same machine at the same load): the same [`pmsm_web::Engine`] calls
//! as the page makes for 40 edits, timed natively, median and p90 in ms.
//!
//! `cargo run --release -p pmsm-web --example native_timing -- BUCKETS`

use std::time::Instant;

use pmsm_scenario::Kind;
use pmsm_web::{Engine, Source};

/// A benchmark: its label, the fixed overrides, the edited key and its values.
type Bench<'a> = (&'a str, &'a [&'a str], &'a str, &'a dyn Fn(usize) -> String);

fn main() {
    let buckets: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let fig3 = pmsm_scenario::builtin(Kind::Scenario, "fig3").expect("fig3 is built in").text;
    let no_friction = ["friction={ kind = \"none\" }", "timing.integrator=\"exact\""];
    let gamma = |i: usize| (1000 + 50 * i).to_string();
    let benches: [Bench; 4] = [
        // An edit of a controller the page does not show (P-PI): every shown run is cached,
        // so this is the fixed cost of a request (loading, validation, verdicts, answer).
        ("fixed", &[], "controllers[0].kp_pos", &|i| (10.0 + 0.1 * i as f64).to_string()),
        ("gamma", &[], "controllers[3].switching.gamma", &gamma),
        ("plant_b", &[], "motor.b", &|i| format!("{}e-4", 1.0 + 0.05 * i as f64)),
        ("exact_gamma", &no_friction, "controllers[3].switching.gamma", &gamma),
    ];
    for (label, fixed, key, value) in benches {
        let mut engine = Engine::new();
        let base: Vec<String> = fixed.iter().map(|s| s.to_string()).collect();
        let _ = engine.simulate(
            Source { name: "scenarios/fig3.toml", text: fig3, sets: &base },
            3,
            buckets,
            &[],
            &[],
        );
        let mut ms: Vec<f64> = (0..40)
            .map(|i| {
                let mut sets = base.clone();
                sets.push(format!("{key}={}", value(i)));
                let t = Instant::now();
                let a = engine.simulate(
                    Source { name: "scenarios/fig3.toml", text: fig3, sets: &sets },
                    3,
                    buckets,
                    &[],
                    &[],
                );
                let dt = t.elapsed().as_secs_f64() * 1e3;
                let j: serde_json::Value = serde_json::from_str(&a.json).expect("JSON");
                assert_eq!(j["ok"], true, "{j}");
                dt
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "NATIVE {label} median {:.2} p90 {:.2} n {}",
            ms[ms.len() / 2],
            ms[ms.len() * 9 / 10],
            ms.len()
        );
    }
}
