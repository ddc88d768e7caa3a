//! The position controllers of pmsm-control on arbitrary f32/f64 inputs (raw bit patterns,
//! so NaN, ±∞, subnormals and huge values all occur), with a current limit. Checked after
//! every update: the command is never NaN or ∞, never beyond the limit, and a non-finite
//! input gives the safe output with the `NON_FINITE_INPUT` bit.
//!
//! Layout: byte 0 picks the controller and the precision, byte 1 the limit (1…256 A); then
//! samples of 5 values (θ_d, θ̇_d, θ̈_d, θ, ω), 4 or 8 bytes each, little-endian.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pmsm_control::{
    AdaptiveConfig, Cascade, CascadeConfig, DerivativeOn, Fault, Measurement, OutputLimit, Pid,
    PidConfig, PositionController, Real, Reference, SlidingMode, SlidingModeConfig, SuperTwisting,
    SuperTwistingConfig, Switching,
};

/// Reads one value of the precision from little-endian bytes.
trait Raw: Real {
    const SIZE: usize;
    fn read(b: &[u8]) -> Self;
}
impl Raw for f32 {
    const SIZE: usize = 4;
    fn read(b: &[u8]) -> Self {
        f32::from_le_bytes(b[..4].try_into().unwrap())
    }
}
impl Raw for f64 {
    const SIZE: usize = 8;
    fn read(b: &[u8]) -> Self {
        f64::from_le_bytes(b[..8].try_into().unwrap())
    }
}

const CONTROLLERS: u8 = 8;

fn drive<T: Raw>(c: &mut dyn PositionController<T>, max: T, data: &[u8]) {
    for chunk in data.chunks_exact(5 * T::SIZE).take(64) {
        let v: Vec<T> = chunk.chunks_exact(T::SIZE).map(T::read).collect();
        let r = Reference { theta: v[0], omega: v[1], alpha: v[2] };
        let m = Measurement::new(v[3], v[4]);
        let cmd = c.update(&r, &m);
        assert!(cmd.iq_ref.is_finite(), "non-finite command {cmd:?} for {r:?} {m:?}");
        assert!(cmd.iq_ref.abs() <= max, "beyond the limit {max:?}: {cmd:?} for {r:?} {m:?}");
        if v.iter().any(|x| !x.is_finite()) {
            assert!(cmd.fault.contains(Fault::NON_FINITE_INPUT), "{cmd:?} for {r:?} {m:?}");
            assert_eq!(cmd.iq_ref, T::zero());
        }
        // The telemetry never panics either.
        let _ = c.telemetry();
    }
}

fn run<T: Raw>(which: u8, max: T, data: &[u8]) {
    let ts = T::lit(1e-4);
    let limit = OutputLimit::new(max).unwrap();
    let smc = |switching: Switching<T>, k: f64| {
        let cfg = SlidingModeConfig {
            switching,
            k: T::lit(k),
            limit,
            ..SlidingModeConfig::paper_adaptive()
        };
        SlidingMode::new(cfg, ts).unwrap()
    };
    let mut guarded = AdaptiveConfig::new(T::lit(2000.0));
    guarded.dead_zone = Some(T::lit(0.5));
    guarded.leakage = Some(T::lit(0.1));
    guarded.e_hat_max = Some(T::lit(10.0));
    guarded.freeze_on_saturation = true;
    let mut c: Box<dyn PositionController<T>> = match which % CONTROLLERS {
        0 => Box::new(smc(Switching::Sign { q: T::lit(40.0) }, 0.0)),
        1 => Box::new(smc(Switching::Adaptive(AdaptiveConfig::new(T::lit(2000.0))), 5.0)),
        2 => Box::new(smc(Switching::Adaptive(guarded), 5.0)),
        3 => Box::new(smc(Switching::Saturation { q: T::lit(10.0), phi: T::lit(0.5) }, 0.5)),
        4 => Box::new(smc(Switching::PowerRate { q: T::lit(10.0), alpha: T::lit(0.5) }, 0.5)),
        5 => Box::new(
            SuperTwisting::new(
                SuperTwistingConfig { limit, ..SuperTwistingConfig::paper_comparison() },
                ts,
            )
            .unwrap(),
        ),
        6 => {
            let on = [DerivativeOn::Error, DerivativeOn::Measurement, DerivativeOn::Rate]
                [usize::from(which / CONTROLLERS) % 3];
            let cfg =
                PidConfig { limit, derivative_on: on, tf: T::lit(1e-3), ..PidConfig::default() };
            Box::new(Pid::new(cfg, ts).unwrap())
        }
        _ => {
            Box::new(Cascade::new(CascadeConfig { limit, ..CascadeConfig::default() }, ts).unwrap())
        }
    };
    drive(c.as_mut(), max, data);
}

fuzz_target!(|data: &[u8]| {
    let [which, lim, rest @ ..] = data else { return };
    let max = 1.0 + f64::from(*lim);
    if which & 0x80 == 0 {
        run::<f32>(*which, max as f32, rest);
    } else {
        run::<f64>(*which & 0x7f, max, rest);
    }
});
