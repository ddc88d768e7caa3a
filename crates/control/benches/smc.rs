//! ns per `update` for the sliding-mode family, f32 and f64.
//!
//! `cargo bench -p pmsm-control --bench smc -- --warm-up-time 1 --measurement-time 2`
//!
//! Each iteration feeds the next of 1024 precomputed, varying samples (a sine reference and a
//! lagging noisy measurement) through `black_box`, so nothing is constant-folded; the time
//! includes loading one sample from the ring.

// `criterion_group!` generates an undocumented `pub fn`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use pmsm_control::{
    Measurement, OutputLimit, PositionController, Real, Reference, SlidingMode, SlidingModeConfig,
    SuperTwisting, SuperTwistingConfig, Switching,
};

const N: usize = 1024;

fn inputs<T: Real>() -> Vec<(Reference<T>, Measurement<T>)> {
    let mut seed: u32 = 0x1234_5678;
    (0..N)
        .map(|i| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let noise = (seed >> 8) as f64 / (1u32 << 24) as f64 - 0.5;
            let t = i as f64 * 1e-4;
            let w = 2.0 * core::f64::consts::PI * 0.5;
            let r = Reference {
                theta: T::lit(4.0 * (w * t).sin()),
                omega: T::lit(4.0 * w * (w * t).cos()),
                alpha: T::lit(-4.0 * w * w * (w * t).sin()),
            };
            let m = Measurement::new(
                T::lit(4.0 * (w * t - 0.01).sin() + 1e-3 * noise),
                T::lit(4.0 * w * (w * t - 0.01).cos() + 0.1 * noise),
            );
            (r, m)
        })
        .collect()
}

fn bench_one<T: Real, C: PositionController<T>>(c: &mut Criterion, name: &str, mut ctl: C) {
    let data = inputs::<T>();
    let mut i = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) & (N - 1);
            // The sample is read in place through a black-boxed reference to the ring: no
            // copy of it and no black-boxed `Command` (copying a packed `Measurement<f32>`
            // or `Command<f32>` through the stack caused store-forwarding stalls of several
            // ns that are not part of `update`). `get` keeps the bench free of indexing panics.
            let Some((r, m)) = black_box(&data).get(i) else { return T::zero() };
            black_box(ctl.update(r, m).iq_ref)
        })
    });
}

fn family<T: Real>(c: &mut Criterion, ty: &str) {
    let ts = T::lit(1e-4);
    let limit = OutputLimit::new(T::lit(11.0)).unwrap();
    let smc = |cfg| SlidingMode::new(cfg, ts).unwrap();
    bench_one(c, &format!("cvsc/{ty}"), smc(SlidingModeConfig::<T>::paper_cvsc()));
    bench_one(c, &format!("two_phase/{ty}"), smc(SlidingModeConfig::<T>::paper_two_phase()));
    bench_one(
        c,
        &format!("adaptive_two_phase/{ty}"),
        smc(SlidingModeConfig::<T>::paper_adaptive()),
    );
    bench_one(
        c,
        &format!("saturation/{ty}"),
        smc(SlidingModeConfig {
            switching: Switching::Saturation { q: T::lit(40.0), phi: T::lit(5.0) },
            limit,
            ..SlidingModeConfig::paper_cvsc()
        }),
    );
    bench_one(
        c,
        &format!("power_rate/{ty}"),
        smc(SlidingModeConfig {
            switching: Switching::PowerRate { q: T::lit(3.0), alpha: T::lit(0.5) },
            limit,
            ..SlidingModeConfig::paper_two_phase()
        }),
    );
    bench_one(
        c,
        &format!("implicit/{ty}"),
        smc(SlidingModeConfig {
            switching: Switching::Implicit { q: T::lit(10.0) },
            ..SlidingModeConfig::paper_two_phase()
        }),
    );
    bench_one(
        c,
        &format!("super_twisting/{ty}"),
        SuperTwisting::new(SuperTwistingConfig::<T>::paper_comparison(), ts).unwrap(),
    );
}

/// Harness overhead: the same ring access and `black_box`, no controller.
fn overhead<T: Real>(c: &mut Criterion, ty: &str) {
    let data = inputs::<T>();
    let mut i = 0usize;
    c.bench_function(&format!("overhead/{ty}"), |b| {
        b.iter(|| {
            i = (i + 1) & (N - 1);
            let Some((r, m)) = black_box(&data).get(i) else { return T::zero() };
            black_box(r.theta - m.theta)
        })
    });
}

fn benches(c: &mut Criterion) {
    overhead::<f32>(c, "f32");
    overhead::<f64>(c, "f64");
    family::<f32>(c, "f32");
    family::<f64>(c, "f64");
}

criterion_group!(smc_benches, benches);
criterion_main!(smc_benches);
