//! Paper-mode speed as a ratio to the project's floor (issue 11), measured in one process:
//! the Fig. 3 adaptive run (RK4, 10 substeps, 4 s) through `pmsm-sim` with a null sink, the
//! streaming metrics and a full trace, each against the fused loop of
//! `shared/perf/fused_fig3.rs` ([`common::floor`], with its per-sample record on, as
//! published). Then the friction row: the Fig. 3 adaptive run with the paper's stick–slip
//! friction by `exact` (event-located piecewise) and by RK4 × 10, against the frictionless
//! `exact` run.
//!
//! The host is shared and loaded, so wall time is not used: each run is timed in *thread
//! CPU time*, the variants are interleaved within every round (the best of `REPS` runs
//! each), and the report is the median over `ROUNDS` rounds of the per-round ratio, with
//! the min–max range. Before timing it asserts that θ(4 s) of every variant agrees with the
//! floor's to 9 significant digits.
//!
//! Run: `cargo bench -p pmsm-sim --bench ratio` (env `RATIO_ROUNDS`, default 15).

mod common;

use cpu_time::ThreadTime;
use pmsm_sim::{Friction, Integrator, MetricsSink, NullSink, Simulation, StickSlip, Trace};
use std::hint::black_box;

const REPS: usize = 3;

/// Best thread-CPU time of `REPS` calls of `f`, s.
fn best(mut f: impl FnMut()) -> f64 {
    (0..REPS)
        .map(|_| {
            let t0 = ThreadTime::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The friction row (issue 11): one Fig. 3 adaptive run with the paper's stick–slip friction
/// (as a sweep runs it, streaming metrics), by the `exact` integrator (event-located
/// piecewise) and by RK4 × 10, each against the frictionless run with `exact` in the same
/// round.
fn friction(rounds: usize) {
    let make = |friction: Friction, integrator: Integrator| {
        let mut cfg = common::fig3();
        cfg.friction = friction;
        cfg.timing.integrator = integrator;
        Simulation::new(cfg).expect("fig3 config")
    };
    let base = make(Friction::None, Integrator::Exact);
    let variants = [
        (
            "stick-slip, exact (piecewise)",
            make(Friction::StickSlip(StickSlip::default()), Integrator::Exact),
        ),
        ("stick-slip, RK4 x 10", make(Friction::StickSlip(StickSlip::default()), Integrator::Rk4)),
    ];
    let run = |sim: &Simulation| {
        black_box(sim.run_metrics(0).unwrap());
    };
    let mut ratios = vec![Vec::new(); variants.len()];
    let mut bases = Vec::new();
    for _ in 0..rounds {
        let b = best(|| run(&base));
        bases.push(b);
        for (r, (_, sim)) in ratios.iter_mut().zip(&variants) {
            r.push(best(|| run(sim)) / b);
        }
    }
    println!(
        "friction: Fig. 3 adaptive with metrics, 4 s; {rounds} rounds, best of {REPS} each, thread CPU time"
    );
    println!("  frictionless, exact: median {:.3} ms CPU", median(&mut bases) * 1e3);
    for ((name, _), r) in variants.iter().zip(ratios.iter_mut()) {
        let (lo, hi) = (
            r.iter().copied().fold(f64::INFINITY, f64::min),
            r.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        println!("  {name:<32} {:.3}x frictionless exact (range {lo:.3}-{hi:.3})", median(r));
    }
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` runs this once as a smoke test.
    let quick = !std::env::args().any(|a| a == "--bench");
    let rounds: usize = if quick {
        1
    } else {
        std::env::var("RATIO_ROUNDS").ok().and_then(|s| s.parse().ok()).unwrap_or(15)
    };
    let sim = Simulation::new(common::fig3()).expect("fig3 config");
    let run_null = || {
        let mut c = sim.controller(0).unwrap();
        sim.run(&mut c, &mut NullSink).unwrap().state.theta
    };
    let run_metrics = || {
        let mut c = sim.controller(0).unwrap();
        let mut m = MetricsSink::new(sim.config().metrics.clone());
        let th = sim.run(&mut c, &mut m).unwrap().state.theta;
        black_box(m.finish());
        th
    };
    // A trace sink kept across runs: `begin` clears it and keeps its buffers (≈ 6 MB of
    // columns for 40,000 rows). The fresh trace of `run_trace` gets its buffers from the
    // allocator each run: glibc hands back the previous run's (one 6 MB block, not trimmed),
    // zeroed by `calloc`, so it pays a 6 MB memset but no page faults.
    let mut kept = Trace::new(1);
    let mut run_trace_kept = || {
        let mut c = sim.controller(0).unwrap();
        let th = sim.run(&mut c, &mut kept).unwrap().state.theta;
        black_box(&kept);
        th
    };
    let run_trace = || {
        let mut c = sim.controller(0).unwrap();
        let mut t = Trace::new(1);
        let th = sim.run(&mut c, &mut t).unwrap().state.theta;
        black_box(&t);
        th
    };

    // Same answer first: θ(4 s) to 9 significant digits.
    let fl = common::floor(10, true);
    let checks = [
        ("null", run_null()),
        ("metrics", run_metrics()),
        ("trace", run_trace()),
        ("kept trace", run_trace_kept()),
    ];
    for (name, th) in checks {
        let rel = ((th - fl.theta) / fl.theta).abs();
        assert!(
            rel < 1e-9,
            "{name}: theta(4 s) = {th:.12} vs floor {:.12} (rel {rel:.1e})",
            fl.theta
        );
    }
    println!(
        "floor: theta(4 s) = {:.9} rad, E_hat = {:.9} A, max|u| = {:.3} A; pmsm-sim agrees to 1e-9",
        fl.theta, fl.e_hat, fl.max_u
    );

    let names =
        ["null sink", "metrics", "full trace", "full trace, kept buffer", "floor without record"];
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut floors = Vec::new();
    for _ in 0..rounds {
        let f = best(|| {
            black_box(common::floor(black_box(10), true));
        });
        let t = [
            best(|| {
                black_box(run_null());
            }),
            best(|| {
                black_box(run_metrics());
            }),
            best(|| {
                black_box(run_trace());
            }),
            best(|| {
                black_box(run_trace_kept());
            }),
            best(|| {
                black_box(common::floor(black_box(10), false));
            }),
        ];
        floors.push(f);
        for (r, ti) in ratios.iter_mut().zip(t) {
            r.push(ti / f);
        }
    }
    friction(rounds);
    println!(
        "paper-mode Fig. 3 adaptive, RK4 x 10, 4 s; {rounds} rounds, best of {REPS} each, thread CPU time"
    );
    println!("  floor (fused_fig3, record on): median {:.3} ms CPU", median(&mut floors) * 1e3);
    for (name, r) in names.iter().zip(ratios.iter_mut()) {
        let (lo, hi) = (
            r.iter().copied().fold(f64::INFINITY, f64::min),
            r.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        println!("  {name:<24} {:.3}x the floor (range {lo:.3}-{hi:.3})", median(r));
    }
}
