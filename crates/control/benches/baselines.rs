//! ns per `update` for the baselines and drive blocks, f32 and f64: PID, P/PI cascade,
//! d/q current loop, PLL and filtered-difference speed estimators, encoder, trapezoidal
//! planner evaluation, supervisor check + gate.
//!
//! `cargo bench -p pmsm-control --bench baselines -- --warm-up-time 1 --measurement-time 2`
//!
//! Each iteration takes the next of 1024 precomputed, varying samples through `black_box`,
//! so nothing is constant-folded; the time includes loading one sample from the ring.

// `criterion_group!` generates an undocumented `pub fn`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use pmsm_control::{
    Cascade, CascadeConfig, CurrentLoop, CurrentLoopConfig, DerivativeOn, Dq, Encoder,
    EncoderConfig, Measurement, OutputLimit, Pid, PidConfig, PositionController, Real, Reference,
    ReferenceConfig, ReferenceGenerator, Supervisor, SupervisorConfig, VelocityEstimator,
    VelocityEstimatorConfig,
};

const N: usize = 1024;

fn noise(seed: &mut u32) -> f64 {
    *seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
    (*seed >> 8) as f64 / (1u32 << 24) as f64 - 0.5
}

fn inputs<T: Real>() -> Vec<(Reference<T>, Measurement<T>)> {
    let mut seed: u32 = 0x1234_5678;
    (0..N)
        .map(|i| {
            let n = noise(&mut seed);
            let t = i as f64 * 1e-4;
            let w = 2.0 * core::f64::consts::PI * 0.5;
            let r = Reference {
                theta: T::lit(4.0 * (w * t).sin()),
                omega: T::lit(4.0 * w * (w * t).cos()),
                alpha: T::lit(-4.0 * w * w * (w * t).sin()),
            };
            let currents = Some(Dq { d: T::lit(0.1 * n), q: T::lit(2.0 + n) });
            let m = Measurement {
                theta: T::lit(4.0 * (w * t - 0.01).sin() + 1e-3 * n),
                omega: T::lit(4.0 * w * (w * t - 0.01).cos() + 0.1 * n),
                currents,
            };
            (r, m)
        })
        .collect()
}

/// Feeds the ring's samples, read in place through a black-boxed reference (no copy of the
/// sample through the stack, whose store-forwarding stalls on packed f32 structs cost
/// several ns that are not part of the update), to `f`.
fn ring<I, O>(c: &mut Criterion, name: &str, data: Vec<I>, mut f: impl FnMut(&I) -> O) {
    let mut i = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) & (N - 1);
            if let Some(x) = black_box(&data).get(i) {
                black_box(f(x));
            }
        })
    });
}

fn position<T: Real, C: PositionController<T>>(c: &mut Criterion, name: &str, mut ctl: C) {
    // i_q* only: see the note in benches/smc.rs on black-boxing a packed `Command<f32>`.
    ring(c, name, inputs::<T>(), move |(r, m)| ctl.update(r, m).iq_ref);
}

fn all<T: Real>(c: &mut Criterion, ty: &str) {
    let ts = T::lit(1e-4);
    let limit = OutputLimit::new(T::lit(11.0)).unwrap();
    let pid = PidConfig::<T> {
        tf: T::lit(2e-4),
        derivative_on: DerivativeOn::Measurement,
        limit,
        ..PidConfig::default()
    };
    position(c, &format!("pid/{ty}"), Pid::new(pid, ts).unwrap());
    let cas = CascadeConfig::<T> { limit, ..CascadeConfig::default() };
    position(c, &format!("cascade/{ty}"), Cascade::new(cas, ts).unwrap());

    let mut cl = CurrentLoop::new(CurrentLoopConfig::<T>::default(), T::lit(5e-5)).unwrap();
    ring(
        c,
        &format!("current_loop/{ty}"),
        inputs::<T>(),
        move |(_, m): &(Reference<T>, Measurement<T>)| {
            cl.update(Dq { d: T::zero(), q: T::lit(2.0) }, m.currents.unwrap_or_default(), m.omega)
                .u
                .q
        },
    );

    let thetas: Vec<T> = inputs::<T>().iter().map(|(_, m)| m.theta).collect();
    let mut pll = VelocityEstimator::new(VelocityEstimatorConfig::default(), ts).unwrap();
    ring(c, &format!("pll/{ty}"), thetas.clone(), move |th| pll.update(*th).omega);
    let fd = VelocityEstimatorConfig::FilteredDifference { tau: T::lit(1e-3) };
    let mut fd = VelocityEstimator::new(fd, ts).unwrap();
    ring(c, &format!("filtered_difference/{ty}"), thetas, move |th| fd.update(*th).omega);

    let planner = ReferenceConfig::PlannedSquare {
        low: T::zero(),
        high: T::lit(4.0),
        period: T::lit(2.0),
        v_max: T::lit(40.0),
        a_max: T::lit(800.0),
    };
    let g = ReferenceGenerator::new(planner).unwrap();
    let times: Vec<T> = (0..N).map(|i| T::lit(i as f64 * 4.0 / N as f64)).collect();
    ring(c, &format!("planned_square_at/{ty}"), times, move |t| g.at(*t).theta);

    let mut sup = Supervisor::new(SupervisorConfig::<T>::default(), ts).unwrap();
    let cmd = pmsm_control::Command {
        iq_ref: T::lit(1.0),
        saturated: false,
        fault: pmsm_control::Fault::NONE,
    };
    ring(c, &format!("supervisor/{ty}"), inputs::<T>(), move |(r, m)| {
        sup.check(r, m, true);
        sup.gate(cmd).iq_ref
    });
}

fn benches(c: &mut Criterion) {
    all::<f32>(c, "f32");
    all::<f64>(c, "f64");
    let mut seed: u32 = 7;
    let raws: Vec<u32> = (0..N as u32)
        .map(|i| i.wrapping_mul(977).wrapping_add((noise(&mut seed) * 8.0) as u32))
        .collect();
    let mut enc = Encoder::new(EncoderConfig::default()).unwrap();
    ring(c, "encoder/f32", raws, move |raw| enc.update::<f32>(*raw));
}

criterion_group!(group, benches);
criterion_main!(group);
