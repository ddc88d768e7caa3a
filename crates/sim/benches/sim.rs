//! Simulated seconds per wall second for the paper-mode Fig. 3 adaptive run and a dq-drive
//! run (4 s each; the drive with RK4 at 10 µs and with the exponential dq step), against the project's fused floor (`shared/perf/fused_fig3.rs`, see
//! `common/mod.rs`) as the in-run baseline. The ratios themselves are measured more robustly
//! (thread CPU time, interleaved rounds) by the `ratio` bench. Throughput is reported in
//! "elements" = simulated seconds (4 per iteration), so criterion's `elem/s` reads directly
//! as simulated seconds per wall second.
//!
//! Run: `cargo bench -p pmsm-sim --bench sim`.

#![allow(missing_docs)] // criterion_group! generates an undocumented function

mod common;

use common::floor;
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use pmsm_control::ReferenceConfig;
use pmsm_sim::{
    CurrentMode, DqCurrent, EncoderSensor, MetricsSink, NullSink, Sensors, SimConfig, Simulation,
    Trace,
};

fn drive() -> SimConfig {
    let mut cfg = common::fig3();
    cfg.current =
        CurrentMode::Dq(DqCurrent { delay: true, limit: Some(11.1), ..DqCurrent::default() });
    cfg.sensors = Sensors::Encoder(EncoderSensor::default());
    cfg.noise.seed = 1;
    cfg.noise.current = 0.01;
    cfg.reference = ReferenceConfig::PlannedSquare {
        low: 0.0,
        high: 4.0,
        period: 2.0,
        v_max: 40.0,
        a_max: 400.0,
    };
    cfg
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_4s");
    g.throughput(Throughput::Elements(4));
    g.sample_size(30);

    // The baseline: the project's fused floor (shared/perf/fused_fig3.rs), record on.
    g.bench_function("floor_fused_fig3", |b| b.iter(|| black_box(floor(black_box(10), true))));

    let sim = Simulation::new(common::fig3()).unwrap();
    g.bench_function("paper_fig3_adaptive_null_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            black_box(sim.run(&mut ctl, &mut NullSink).unwrap())
        })
    });
    g.bench_function("paper_fig3_adaptive_metrics_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            let mut m = MetricsSink::new(sim.config().metrics.clone());
            sim.run(&mut ctl, &mut m).unwrap();
            black_box(m.finish())
        })
    });
    g.bench_function("paper_fig3_adaptive_trace", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            let mut t = Trace::new(1);
            sim.run(&mut ctl, &mut t).unwrap();
            black_box(t.len())
        })
    });

    // The same run with the exact zero-order-hold integrator (one step per sample), the
    // sweep/tuning configuration for frictionless paper-mode scenarios.
    let mut exact = common::fig3();
    exact.timing.integrator = pmsm_sim::Integrator::Exact;
    let sim = Simulation::new(exact).unwrap();
    g.bench_function("paper_fig3_adaptive_exact_null_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            black_box(sim.run(&mut ctl, &mut NullSink).unwrap())
        })
    });
    g.bench_function("paper_fig3_adaptive_exact_metrics_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            let mut m = MetricsSink::new(sim.config().metrics.clone());
            sim.run(&mut ctl, &mut m).unwrap();
            black_box(m.finish())
        })
    });

    let sim = Simulation::new(drive()).unwrap();
    g.bench_function("dq_drive_adaptive_null_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            black_box(sim.run(&mut ctl, &mut NullSink).unwrap())
        })
    });
    // The same drive with the exponential dq step (pmsm_sim::DqExp), one step per
    // current-loop sample (substeps = rate_multiple = 2) instead of RK4 at 10 µs.
    let mut exp = drive();
    exp.timing.integrator = pmsm_sim::Integrator::Exponential;
    exp.timing.substeps = 2;
    let sim = Simulation::new(exp).unwrap();
    g.bench_function("dq_drive_adaptive_exponential_null_sink", |b| {
        b.iter(|| {
            let mut ctl = sim.controller(0).unwrap();
            black_box(sim.run(&mut ctl, &mut NullSink).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
