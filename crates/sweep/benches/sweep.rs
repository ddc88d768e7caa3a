//! Sweep throughput and 1 → 2 thread scaling on the built-in `fig3-robust` sweep (Fig. 3
//! paper mode: ideal current source, 4 s, T_s = 100 µs; four controllers per run), as shipped
//! (frictionless, exact zero-order-hold integrator) and with the paper's stick–slip friction
//! (RK4, 10 substeps of 10 µs).
//!
//! Run: `cargo bench -p pmsm-sweep --bench sweep` (default 1000 runs = 4000 simulations for
//! the shipped sweep, 40 runs for the RK4 variant; `SWEEP_BENCH_RUNS=10000` for the full
//! issue-5 size of the shipped sweep). Reports, in the same run, the wall time with
//! `--jobs 1` and `--jobs 2`, their ratio, the cost of one simulation, and the time 10 000
//! runs take at the measured rate. The outputs of the two thread counts are also compared
//! (they must be identical).
//!
//! A plain timed program (`harness = false`) rather than criterion: one sample of a sweep
//! is already thousands of simulations, and repeating it for statistics would multiply a
//! minutes-long benchmark.

use std::time::Instant;

use pmsm_sweep::{run, ProgressMode, SweepOptions};

fn main() {
    let runs: u64 =
        std::env::var("SWEEP_BENCH_RUNS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let base = pmsm_sweep::builtin_sweep("fig3-robust").unwrap_or_default();
    // Without its two [set] lines the sweep runs the paper's Fig. 3 plant as `pmsm paper`
    // draws it: stick–slip friction, RK4 at 10 µs.
    let friction = base
        .replace("\"friction\" = { kind = \"none\" }\n", "")
        .replace("\"timing.integrator\" = \"exact\"\n", "");
    assert_ne!(friction, base, "fig3-robust no longer has the expected [set] lines");
    println!("sweep bench: fig3-robust, 4 controllers per run, paper mode (4 s at 100 us)");
    for (label, spec, runs) in [
        ("as shipped: no friction, exact ZOH", base.to_string(), runs),
        ("stick-slip friction, RK4 10 substeps", friction, 40),
    ] {
        let mut times = Vec::new();
        let mut outputs = Vec::new();
        for jobs in [1usize, 2] {
            let dir = tempfile::tempdir().expect("temp dir");
            let opts = SweepOptions {
                runs: Some(runs),
                jobs: Some(jobs),
                progress: ProgressMode::Off,
                no_plots: true,
                ..SweepOptions::default()
            };
            let t = Instant::now();
            let report = run(&spec, "fig3-robust", None, &opts, dir.path()).expect("sweep");
            let dt = t.elapsed().as_secs_f64();
            times.push(dt);
            outputs.push(std::fs::read(dir.path().join("runs.csv")).unwrap_or_default());
            let sims = report.rows as f64;
            println!(
                "  {label:<38} jobs={jobs}: {dt:8.3} s  {:8.3} ms/simulation  ({} diverged)  -> 10000 runs: {:7.1} s",
                1e3 * dt * jobs as f64 / sims,
                report.diverged,
                dt * 10_000.0 / runs as f64
            );
        }
        println!(
            "  {label:<38} scaling 1 -> 2 threads: {:.2}x; outputs identical: {}",
            times[0] / times[1],
            outputs[0] == outputs[1]
        );
    }
}
