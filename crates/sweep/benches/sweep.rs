//! Sweep throughput and 1 → 2 thread scaling on the built-in `fig3-robust` sweep (Fig. 3
//! paper mode: ideal current source, 4 s, T_s = 100 µs; four controllers per run), as shipped
//! (frictionless, exact zero-order-hold integrator) and with the paper's stick–slip friction
//! (the exact integrator's event-located stick/slip pieces, as the figures use it).
//!
//! Run: `cargo bench -p pmsm-sweep --bench sweep` (default 1000 runs = 4000 simulations for
//! the shipped sweep, 200 for the friction variant; `SWEEP_BENCH_RUNS=10000` for the full
//! issue-5 size of the shipped sweep; `SWEEP_BENCH_FRICTION_RUNS=N` for the friction
//! variant, 0 to skip it). Reports, in the same run, the wall time with
//! `--jobs 1` and `--jobs 2`, their ratio, the cost of one simulation, and the time 10 000
//! runs take at the measured rate. The outputs of the two thread counts are also compared
//! (they must be identical).
//!
//! A plain timed program (`harness = false`) rather than criterion: one sample of a sweep
//! is already thousands of simulations, and repeating it for statistics would multiply a
//! minutes-long benchmark.

use std::time::Instant;

use pmsm_sweep::{run, ProgressMode, SweepOptions};

// The floor shared with pmsm-sim's benches (its `fig3` is not used here).
#[allow(dead_code)]
#[path = "../../sim/benches/common/mod.rs"]
mod common;

/// The issue-11 baseline for a sweep, in the same process: the project's floor
/// (`shared/perf/fused_fig3.rs`, [`common::floor`]) at 1 substep without its record, run
/// `count` times on `threads` threads (split evenly). Wall time, s.
fn floor_wall(count: u64, threads: u64) -> f64 {
    let t = Instant::now();
    std::thread::scope(|s| {
        for i in 0..threads {
            let n = count / threads + u64::from(i < count % threads);
            s.spawn(move || {
                for _ in 0..n {
                    std::hint::black_box(common::floor(std::hint::black_box(1), false).theta);
                }
            });
        }
    });
    t.elapsed().as_secs_f64()
}

fn main() {
    let runs: u64 =
        std::env::var("SWEEP_BENCH_RUNS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let base = pmsm_sweep::builtin_sweep("fig3-robust").unwrap_or_default();
    // Without its friction line the sweep runs the paper's Fig. 3 plant as `pmsm paper`
    // draws it: stick–slip friction, exact integrator (event-located).
    let friction = base.replace("\"friction\" = { kind = \"none\" }\n", "");
    assert_ne!(friction, base, "fig3-robust no longer has the expected [set] lines");
    println!("sweep bench: fig3-robust, 4 controllers per run, paper mode (4 s at 100 us)");
    // `SWEEP_BENCH_FRICTION_RUNS` (default min(runs, 200); 0 skips the friction variant).
    let friction_runs: u64 = std::env::var("SWEEP_BENCH_FRICTION_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(runs.min(200));
    for (label, spec, runs) in [
        ("as shipped: no friction, exact ZOH", base.to_string(), runs),
        ("stick-slip friction, exact (events)", friction, friction_runs),
    ] {
        if runs == 0 {
            continue;
        }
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
        // The floor for as many simulations as the sweep ran (4 controllers per run), on as
        // many threads, right after it (issue 11: ratio ≤ 0.25 at 2 threads).
        let sims = 4 * runs;
        let floors = [floor_wall(sims, 1), floor_wall(sims, 2)];
        println!(
            "  {label:<38} scaling 1 -> 2 threads: {:.2}x; outputs identical: {}",
            times[0] / times[1],
            outputs[0] == outputs[1]
        );
        println!(
            "  {label:<38} vs the floor (fused_fig3, 1 substep) x {sims}: jobs=1 {:.3} s -> {:.2}x, jobs=2 {:.3} s -> {:.2}x",
            floors[0],
            times[0] / floors[0],
            floors[1],
            times[1] / floors[1]
        );
    }
}
