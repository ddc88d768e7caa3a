//! Link-time proof that the update paths cannot panic.
//!
//! Each wrapper below is marked `#[no_panic]` (crate `no-panic`): if the optimiser cannot
//! prove that no panic path remains in the monomorphised update (f32 and f64), the test
//! binary **fails to link**. That is stronger than the crate's clippy lints
//! (`panic`, `unwrap_used`, `expect_used`, `indexing_slicing` denied in `lib.rs`), which only
//! see the source text, not arithmetic overflow or calls into dependencies.
//!
//! `no-panic` needs optimisation and the whole update path in one codegen unit, so this
//! file is compiled only without debug assertions, and CI runs it with the workspace's
//! `proof` profile (release + `codegen-units = 1`, like a firmware build with LTO):
//!
//! ```sh
//! cargo test -p pmsm-control --profile proof --test no_panic
//! ```
//!
//! The building blocks the controllers share (`Pi::propose`, `InputBounds::check`,
//! `OutputLimit::apply`) are proved separately too.
#![cfg(not(debug_assertions))]

use no_panic::no_panic;
use pmsm_control::{
    Cascade, Command, CurrentLoop, Dq, Encoder, Fault, Measurement, Pid, PositionController,
    Reference, ReferenceGenerator, SlidingMode, SpeedEstimate, SuperTwisting, Supervisor,
    VelocityEstimator, VoltageCommand,
};

macro_rules! proof {
    ($($name:ident: $ty:ty),* $(,)?) => {$(
        #[no_panic]
        #[inline(never)]
        fn $name(c: &mut $ty, r: &Reference<<$ty as HasScalar>::T>, m: &Measurement<<$ty as HasScalar>::T>) -> Command<<$ty as HasScalar>::T> {
            c.update(r, m)
        }
    )*};
}

trait HasScalar {
    type T;
}
macro_rules! scalar {
    ($($ty:ty => $t:ty),*) => {$(impl HasScalar for $ty { type T = $t; })*};
}
scalar!(SlidingMode<f32> => f32, SlidingMode<f64> => f64, SuperTwisting<f32> => f32,
        SuperTwisting<f64> => f64, Pid<f32> => f32, Pid<f64> => f64, Cascade<f32> => f32,
        Cascade<f64> => f64);

proof!(
    smc_f32: SlidingMode<f32>,
    smc_f64: SlidingMode<f64>,
    st_f32: SuperTwisting<f32>,
    st_f64: SuperTwisting<f64>,
    pid_f32: Pid<f32>,
    pid_f64: Pid<f64>,
    cascade_f32: Cascade<f32>,
    cascade_f64: Cascade<f64>,
);

#[no_panic]
#[inline(never)]
fn current_loop_f32(
    c: &mut CurrentLoop<f32>,
    i_ref: Dq<f32>,
    i: Dq<f32>,
    w: f32,
) -> VoltageCommand<f32> {
    c.update(i_ref, i, w)
}

#[no_panic]
#[inline(never)]
fn encoder(e: &mut Encoder, raw: u32) -> i64 {
    e.update_counts(raw)
}

#[no_panic]
#[inline(never)]
fn estimator_f32(v: &mut VelocityEstimator<f32>, theta: f32) -> SpeedEstimate<f32> {
    v.update(theta)
}

#[no_panic]
#[inline(never)]
fn supervise_f32(
    s: &mut Supervisor<f32>,
    r: &Reference<f32>,
    m: &Measurement<f32>,
    cmd: Command<f32>,
) -> (Fault, Command<f32>) {
    let f = s.check(r, m, true);
    (f, s.gate(cmd))
}

#[no_panic]
#[inline(never)]
fn reference_f32(g: &ReferenceGenerator<f32>, t: f32) -> Reference<f32> {
    g.at(t)
}

#[no_panic]
#[inline(never)]
fn anticogging_f32(t: &pmsm_control::AnticoggingTable<f32, 256>, theta: f32) -> f32 {
    t.current(theta)
}

fn implicit<T: pmsm_control::Real>(q: T) -> pmsm_control::SlidingModeConfig<T> {
    pmsm_control::SlidingModeConfig {
        switching: pmsm_control::Switching::Implicit { q },
        ..pmsm_control::SlidingModeConfig::paper_two_phase()
    }
}

#[test]
fn update_paths_link_without_panic_paths() {
    use pmsm_control::*;
    let ts = 1e-4_f32;
    let r = Reference { theta: 4.0, omega: 1.0, alpha: 0.5 };
    let m = Measurement::new(std::hint::black_box(0.5), 0.1);
    let mut a = SlidingMode::new(SlidingModeConfig::paper_adaptive(), ts).unwrap();
    let mut a64 = SlidingMode::new(SlidingModeConfig::<f64>::paper_adaptive(), 1e-4).unwrap();
    let r64 = Reference { theta: 4.0, omega: 1.0, alpha: 0.5 };
    let m64 = Measurement::new(0.5, 0.1);
    assert!(smc_f32(&mut a, &r, &m).iq_ref.is_finite());
    assert!(smc_f64(&mut a64, &r64, &m64).iq_ref.is_finite());
    // The implicit law (a projection, eq. I6) is a branch of the same monomorphised update;
    // run it through the proved wrappers too.
    let mut i32_ = SlidingMode::new(implicit(10.0_f32), ts).unwrap();
    let mut i64_ = SlidingMode::new(implicit(10.0_f64), 1e-4).unwrap();
    assert!(smc_f32(&mut i32_, &r, &m).iq_ref.is_finite());
    assert!(smc_f64(&mut i64_, &r64, &m64).iq_ref.is_finite());
    let mut st = SuperTwisting::new(SuperTwistingConfig::paper_comparison(), ts).unwrap();
    let mut st64 =
        SuperTwisting::new(SuperTwistingConfig::<f64>::paper_comparison(), 1e-4).unwrap();
    assert!(st_f32(&mut st, &r, &m).iq_ref.is_finite());
    assert!(st_f64(&mut st64, &r64, &m64).iq_ref.is_finite());
    let mut p = Pid::new(PidConfig::default(), ts).unwrap();
    let mut p64 = Pid::new(PidConfig::<f64>::default(), 1e-4).unwrap();
    assert!(pid_f32(&mut p, &r, &m).iq_ref.is_finite());
    assert!(pid_f64(&mut p64, &r64, &m64).iq_ref.is_finite());
    let mut c = Cascade::new(CascadeConfig::default(), ts).unwrap();
    let mut c64 = Cascade::new(CascadeConfig::<f64>::default(), 1e-4).unwrap();
    assert!(cascade_f32(&mut c, &r, &m).iq_ref.is_finite());
    assert!(cascade_f64(&mut c64, &r64, &m64).iq_ref.is_finite());
    let mut cl = CurrentLoop::new(CurrentLoopConfig::default(), 5e-5).unwrap();
    let v = current_loop_f32(&mut cl, Dq { d: 0.0, q: 1.0 }, Dq::default(), 10.0);
    assert!(v.u.q.is_finite());
    let mut e = Encoder::new(EncoderConfig::default()).unwrap();
    let _ = encoder(&mut e, std::hint::black_box(12345));
    let mut est = VelocityEstimator::new(VelocityEstimatorConfig::default(), ts).unwrap();
    assert!(estimator_f32(&mut est, 0.1).omega.is_finite());
    let mut sup = Supervisor::new(SupervisorConfig::default(), ts).unwrap();
    let (_, g) = supervise_f32(&mut sup, &r, &m, Command::safe(Fault::NONE));
    assert_eq!(g.iq_ref, 0.0);
    let gen = ReferenceGenerator::new(ReferenceConfig::default()).unwrap();
    assert!(reference_f32(&gen, 0.7).theta.is_finite());
    let s_curve = ReferenceConfig::SCurveSquare {
        low: 0.0,
        high: 4.0,
        period: 2.0,
        v_max: 40.0,
        a_max: 2000.0,
        j_max: 2e5,
    };
    let gen = ReferenceGenerator::new(s_curve).unwrap();
    assert!(reference_f32(&gen, 1.05).alpha.is_finite());
    let h = [CoggingHarmonic { order: 1, amplitude: 0.05, phase: 0.0 }];
    let table = AnticoggingTable::<f32, 256>::from_harmonics(12, &h, 0.6732).unwrap();
    assert!(anticogging_f32(&table, std::hint::black_box(1.3)).is_finite());
    assert_eq!(anticogging_f32(&table, std::hint::black_box(f32::NAN)), 0.0);
}

#[no_panic]
#[inline(never)]
fn pi_propose(p: &pmsm_control::Pi<f32>, e: f32, o: f32) -> pmsm_control::PiStep<f32> {
    p.propose(e, o, -5.0, 5.0)
}
#[no_panic]
#[inline(never)]
fn bounds_check(
    b: &pmsm_control::InputBounds<f32>,
    r: &Reference<f32>,
    m: &Measurement<f32>,
) -> Fault {
    b.check(r, m)
}
#[no_panic]
#[inline(never)]
fn limit_apply(b: &pmsm_control::OutputLimit<f32>, u: f32) -> Command<f32> {
    b.apply(u)
}
