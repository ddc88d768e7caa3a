//! Sweep throughput and 1 → 2 thread scaling on the built-in `fig3-robust` sweep (Fig. 3
//! paper mode: ideal current source, 4 s, T_s = 100 µs, 10 RK4 substeps; four controllers
//! per run), with the scenario's stick–slip friction and with friction off.
//!
//! Run: `cargo bench -p pmsm-sweep --bench sweep` (default 40 runs = 160 simulations per
//! case; `SWEEP_BENCH_RUNS=10000` for the full issue-5 benchmark, which takes minutes).
//! Reports, in the same run, the wall time with `--jobs 1` and `--jobs 2`, their ratio, the
//! cost of one simulation, and the time 10 000 runs would take at the measured rate. The
//! outputs of the two thread counts are also compared (they must be identical).
//!
//! A plain timed program (`harness = false`) rather than criterion: one sample of a sweep
//! is already hundreds of simulations, and repeating it for statistics would multiply a
//! minutes-long benchmark.

use std::time::Instant;

use pmsm_sweep::{run, ProgressMode, SweepOptions};

fn main() {
    let runs: u64 =
        std::env::var("SWEEP_BENCH_RUNS").ok().and_then(|s| s.parse().ok()).unwrap_or(40);
    let base = pmsm_sweep::builtin_sweep("fig3-robust").unwrap_or_default();
    let no_friction = format!("{base}\n[set]\nfriction.kind = \"none\"\n");
    println!("sweep bench: fig3-robust, {runs} runs x 4 controllers, paper mode (4 s, 10 RK4 substeps per 100 us)");
    // A proxy for the cost of a plant update as cheap as the exact zero-order-hold solution
    // of the linear mechanics: one RK4 step per sample instead of ten (not accurate enough to
    // use, but about the arithmetic of the exact update). What remains is the floor set by the
    // controller, the reference, the metrics and the loop.
    let one_step = format!("{no_friction}\"timing.substeps\" = 1\n");
    for (label, spec) in [
        ("stick-slip friction (as fig3.toml)", base.to_string()),
        ("friction off", no_friction),
        ("friction off, 1 RK4 step (ZOH proxy)", one_step),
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
