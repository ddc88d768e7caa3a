//! One paper-mode Fig. 3 adaptive run (RK4 × 10, 4 s) for an instruction-count profile, which
//! does not depend on the host's load:
//!
//! ```text
//! cargo build --release -p pmsm-sim --example profile_fig3
//! valgrind --tool=callgrind target/release/examples/profile_fig3 metrics
//! ```
//!
//! The argument picks the variant: `floor` (the fused loop of `shared/perf/fused_fig3.rs`),
//! `null`, `metrics` or `trace` (default `metrics`; `trace` makes a fresh [`Trace`] per run).
//! Compare the total instruction counts (`Ir`) of two variants for a load-independent ratio.
//! An optional second argument repeats the run that many times (default 1), e.g. to count
//! the page faults of a run in steady state: `perf stat -e page-faults … trace 100`.

#[path = "../benches/common/mod.rs"]
mod common;

use pmsm_sim::{MetricsSink, NullSink, Simulation, Trace};
use std::hint::black_box;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "metrics".into());
    let repeat: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let sim = Simulation::new(common::fig3()).expect("fig3 config");
    let mut theta = 0.0;
    for _ in 0..repeat {
        theta = one(&sim, &which);
    }
    println!("{which}: theta(4 s) = {theta:.12}");
}

/// One run of variant `which`: θ(4 s).
fn one(sim: &Simulation, which: &str) -> f64 {
    let mut c = sim.controller(0).expect("controller 0");
    match which {
        "floor" => common::floor(black_box(10), true).theta,
        "null" => sim.run(&mut c, &mut NullSink).expect("run").state.theta,
        "metrics" => {
            let mut m = MetricsSink::new(sim.config().metrics.clone());
            let th = sim.run(&mut c, &mut m).expect("run").state.theta;
            black_box(m.finish());
            th
        }
        "trace" => {
            let mut t = Trace::new(1);
            let th = sim.run(&mut c, &mut t).expect("run").state.theta;
            black_box(&t);
            th
        }
        other => {
            eprintln!("unknown variant {other:?}: floor, null, metrics or trace");
            std::process::exit(2);
        }
    }
}
