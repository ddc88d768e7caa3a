//! Simulated seconds per wall second for the paper-mode Fig. 3 adaptive run and a dq-drive
//! run (4 s each), against a hand-written loop of the same arithmetic as the in-run
//! baseline. Throughput is reported in "elements" = simulated seconds (4 per iteration), so
//! criterion's `elem/s` reads directly as simulated seconds per wall second.
//!
//! Run: `cargo bench -p pmsm-sim --bench sim`.

#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use pmsm_control::ReferenceConfig;
use pmsm_sim::{
    Action, ControllerConfig, CurrentMode, DqCurrent, EncoderSensor, Event, MetricsSink, NullSink,
    Param, Sensors, SimConfig, Simulation, Trace,
};

fn fig3() -> SimConfig {
    SimConfig {
        controllers: vec![ControllerConfig::paper_adaptive()],
        events: vec![
            Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
            Event { time: 2.5, action: Action::Scale { param: Param::B, factor: 5.0 } },
        ],
        ..SimConfig::default()
    }
}

fn drive() -> SimConfig {
    let mut cfg = fig3();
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

/// The paper-mode Fig. 3 adaptive run written out by hand: square reference, eq. 38/39/42
/// with Ê by eq. 35 (forward Euler), the two events, and 10 RK4 substeps of
/// J ω̇ = K_t i_q − B ω − T_L per sample. Returns θ(4 s) so nothing is optimised away.
fn hand_written() -> f64 {
    let (ts, n, sub) = (1e-4, 40_000u64, 10u32);
    let h = ts / sub as f64;
    let (j, kt) = (1.32e-3, 1.5 * 2.0 * 0.2244);
    let mut b = 0.093e-3;
    let mut tl = 0.0;
    // Controller (nominal Table 1 model, C = 100, K = 5, γ = 2000).
    let (jn, bn, ktn, c, k, gamma) = (1.32e-3, 0.093e-3, 0.6732, 100.0, 5.0, 2000.0);
    let rate = ts * (ktn / jn) / gamma;
    let mut e_hat = 0.0f64;
    let (mut th, mut w) = (0.0f64, 0.0f64);
    for step in 0..n {
        if step == 5000 {
            tl = 2.0;
        }
        if step == 25_000 {
            b *= 5.0;
        }
        let t = step as f64 * ts;
        let x = t / 2.0;
        let th_d = if x - x.floor() < 0.5 { 4.0 } else { 0.0 };
        let s = c * (th_d - th) + (0.0 - w);
        let u_eq = jn / ktn * (c * (0.0 - w) + 0.0 + bn / jn * w);
        let sg = if s > 0.0 {
            1.0
        } else if s < 0.0 {
            -1.0
        } else {
            0.0
        };
        let u = u_eq + e_hat * sg + k * s;
        e_hat += rate * s.abs();
        let inv_j = 1.0 / j;
        let te = kt * u;
        let f = |w: f64| (te - b * w - tl) * inv_j;
        for _ in 0..sub {
            let (k1t, k1w) = (w, f(w));
            let (k2t, k2w) = (w + 0.5 * h * k1w, f(w + 0.5 * h * k1w));
            let (k3t, k3w) = (w + 0.5 * h * k2w, f(w + 0.5 * h * k2w));
            let (k4t, k4w) = (w + h * k3w, f(w + h * k3w));
            th += h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
            w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        }
    }
    th
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_4s");
    g.throughput(Throughput::Elements(4));
    g.sample_size(30);

    g.bench_function("hand_written_paper_loop", |b| b.iter(|| black_box(hand_written())));

    let sim = Simulation::new(fig3()).unwrap();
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
    let mut exact = fig3();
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
