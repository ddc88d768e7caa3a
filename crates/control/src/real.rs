use num_traits::{Float, FloatConst};

/// A floating-point scalar (`f32` or `f64`).
///
/// `num_traits::Float` is implemented through `libm` here, so `sqrt`, `powf`, `exp`, `tanh`
/// are available without `std`.
///
/// # Design notes
///
/// The scalar type every controller is generic over: `f32` on a microcontroller with an FPU,
/// `f64` in simulation.
pub trait Real: Float + FloatConst + Default + core::fmt::Debug + Send + Sync + 'static {
    /// Converts an `f64` constant (a literal or a validated parameter) into `Self`.
    fn lit(x: f64) -> Self;
    /// Converts `self` to `f64` (for error reports and telemetry).
    fn to_f64_lossy(self) -> f64;
}

impl Real for f32 {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64_lossy(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64_lossy(self) -> f64 {
        self
    }
}

/// Sign function with `sgn(0) = 0` (paper eq. 24).
///
/// `f32::signum(0.0)` is `1.0`, which would make an SMC at rest on the surface push full
/// switching gain in one direction; this returns `0` for `±0`. A NaN argument also gives `0`
/// (callers detect NaN separately and raise a fault).
#[inline(always)]
pub fn sgn<T: Real>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Saturation function of eq. 28: `sat(x) = x` for `|x| ≤ 1`, else `sgn(x)`.
/// NaN gives `0`.
#[inline(always)]
pub fn sat<T: Real>(x: T) -> T {
    if x > T::one() {
        T::one()
    } else if x < -T::one() {
        -T::one()
    } else if x.is_nan() {
        T::zero()
    } else {
        x
    }
}

/// Clamps `x` into `[lo, hi]`, mapping NaN to `nan_value`.
///
/// Never use `x.min(hi).max(lo)` on a possibly-NaN value: `NAN.min(hi)` is `hi`, so a NaN
/// would become a full-scale command. Here NaN is an explicit, caller-chosen value.
#[inline(always)]
pub fn clamp_or<T: Real>(x: T, lo: T, hi: T, nan_value: T) -> T {
    if x > hi {
        hi
    } else if x < lo {
        lo
    } else if x.is_nan() {
        nan_value
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sgn_of_zero_is_zero() {
        assert_eq!(sgn(0.0_f32), 0.0);
        assert_eq!(sgn(-0.0_f64), 0.0);
        assert_eq!(sgn(f64::NAN), 0.0);
        assert_eq!(sgn(1e-30_f32), 1.0);
        assert_eq!(sgn(-1e-30_f64), -1.0);
        // The trap this function exists to avoid:
        assert_eq!(0.0_f32.signum(), 1.0);
    }

    #[test]
    fn sat_is_identity_inside_and_sign_outside() {
        assert_eq!(sat(0.5_f64), 0.5);
        assert_eq!(sat(-1.0_f64), -1.0);
        assert_eq!(sat(3.0_f32), 1.0);
        assert_eq!(sat(-3.0_f32), -1.0);
        assert_eq!(sat(f32::NAN), 0.0);
    }

    #[test]
    fn clamp_or_maps_nan_to_the_chosen_value_not_a_bound() {
        assert_eq!(clamp_or(f32::NAN, -5.0, 5.0, 0.0), 0.0);
        #[allow(clippy::manual_clamp)]
        let trap = f32::NAN.min(5.0).max(-5.0);
        assert_eq!(trap, 5.0); // why clamp_or exists
        assert_eq!(clamp_or(f64::INFINITY, -5.0, 5.0, 0.0), 5.0);
        assert_eq!(clamp_or(-7.0_f64, -5.0, 5.0, 0.0), -5.0);
        assert_eq!(clamp_or(2.0_f64, -5.0, 5.0, 0.0), 2.0);
    }
}
