use crate::Real;

/// A pair of rotor-frame (d, q) quantities: currents in A or voltages in V.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dq<T> {
    /// d-axis component (A or V).
    pub d: T,
    /// q-axis component (A or V).
    pub q: T,
}

/// Position reference with its analytic derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference<T> {
    /// Desired rotor position θ_d, mechanical rad.
    pub theta: T,
    /// Desired rotor speed θ̇_d, mechanical rad/s.
    pub omega: T,
    /// Desired rotor acceleration θ̈_d, mechanical rad/s².
    pub alpha: T,
}

impl<T: Real> Reference<T> {
    /// A constant set-point `theta` (rad) with zero derivatives.
    pub fn hold(theta: T) -> Self {
        Self { theta, omega: T::zero(), alpha: T::zero() }
    }
}

/// What the drive measures (or estimates) at a sampling instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement<T> {
    /// Rotor position θ, mechanical rad.
    pub theta: T,
    /// Rotor speed ω = dθ/dt, mechanical rad/s (measured or estimated).
    pub omega: T,
    /// Rotor-frame stator currents (i_d, i_q) in A, where the drive measures them.
    pub currents: Option<Dq<T>>,
}

impl<T: Real> Measurement<T> {
    /// Position and speed only.
    pub fn new(theta: T, omega: T) -> Self {
        Self { theta, omega, currents: None }
    }
}

/// Latched or per-sample fault bits, in the spirit of ODrive's error bits.
///
/// A controller sets `NON_FINITE_INPUT` / `ABSURD_INPUT` / `NON_FINITE_STATE` for the
/// sample where it happened; the [`Supervisor`](crate::Supervisor) latches its own bits until cleared.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Fault(pub u16);

impl Fault {
    /// No fault.
    pub const NONE: Fault = Fault(0);
    /// A reference or measurement was NaN or ±∞.
    pub const NON_FINITE_INPUT: Fault = Fault(1 << 0);
    /// A reference or measurement was finite but beyond [`InputBounds`].
    pub const ABSURD_INPUT: Fault = Fault(1 << 1);
    /// An internal state (integrator, Ê, filter) would have become non-finite; it was held.
    pub const NON_FINITE_STATE: Fault = Fault(1 << 2);
    /// Supervisor: |e| exceeded the following-error bound.
    pub const FOLLOWING_ERROR: Fault = Fault(1 << 8);
    /// Supervisor: |ω| exceeded the overspeed limit.
    pub const OVERSPEED: Fault = Fault(1 << 9);
    /// Supervisor: no fresh measurement within the watchdog timeout.
    pub const STALE_MEASUREMENT: Fault = Fault(1 << 10);

    /// True if no bit is set.
    #[inline]
    pub const fn is_none(self) -> bool {
        self.0 == 0
    }
    /// True if any bit of `other` is set in `self`.
    #[inline]
    pub const fn contains(self, other: Fault) -> bool {
        self.0 & other.0 != 0
    }
    /// Union of two fault sets.
    #[inline]
    pub const fn union(self, other: Fault) -> Fault {
        Fault(self.0 | other.0)
    }
}

impl core::ops::BitOr for Fault {
    type Output = Fault;
    fn bitor(self, rhs: Fault) -> Fault {
        self.union(rhs)
    }
}

impl core::ops::BitOrAssign for Fault {
    fn bitor_assign(&mut self, rhs: Fault) {
        *self = self.union(rhs);
    }
}

impl Fault {
    /// Every named bit with its name in words, in bit order.
    pub const NAMES: [(Fault, &'static str); 6] = [
        (Fault::NON_FINITE_INPUT, "non-finite input"),
        (Fault::ABSURD_INPUT, "input beyond bounds"),
        (Fault::NON_FINITE_STATE, "non-finite internal state"),
        (Fault::FOLLOWING_ERROR, "following error beyond its bound"),
        (Fault::OVERSPEED, "overspeed"),
        (Fault::STALE_MEASUREMENT, "stale measurement"),
    ];
}

/// The names of the set bits, comma separated (bits without a name as `bit N`); `none` for
/// the empty set.
impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.is_none() {
            return f.write_str("none");
        }
        let known = Fault::NAMES.iter().fold(0u16, |a, (b, _)| a | b.0);
        let mut sep = "";
        for (bit, name) in Fault::NAMES {
            if self.contains(bit) {
                write!(f, "{sep}{name}")?;
                sep = ", ";
            }
        }
        for b in 0..16u16 {
            if self.0 & !known & (1 << b) != 0 {
                write!(f, "{sep}bit {b}")?;
                sep = ", ";
            }
        }
        Ok(())
    }
}

/// The controller's output for one sample.
///
/// On a fault the documented safe output is `iq_ref = 0` (no torque) with `fault` set and
/// the controller state left as it was before the bad sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command<T> {
    /// q-axis current command i_q*, A (already limited to the configured output limit).
    pub iq_ref: T,
    /// True when the unlimited command exceeded the output limit and was clipped.
    pub saturated: bool,
    /// Faults raised by this sample (empty when healthy).
    pub fault: Fault,
}

impl<T: Real> Command<T> {
    /// The safe output: zero current command with the given fault.
    #[inline]
    pub fn safe(fault: Fault) -> Self {
        Self { iq_ref: T::zero(), saturated: false, fault }
    }
}

/// Internal signals of the last `update`, for traces and tuning. `None` where the
/// controller has no such quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry<T> {
    /// Sliding variable s = C e + ė (eq. 38), rad/s.
    pub s: Option<T>,
    /// Adaptive switching gain Ê (eq. 35), A.
    pub e_hat: Option<T>,
    /// Equivalent control u_eq (eq. 39), A.
    pub u_eq: Option<T>,
    /// Switching term of a sliding-mode law, A: Q sgn(s) (eqs. 40–41), Q sat(s/φ) (eq. 28),
    /// Q |s|^α sgn(s) (eq. 29) or Ê sgn(s) (eq. 42); for super-twisting k₁|s|^½ sgn(s) + v.
    pub u_sw: Option<T>,
    /// Proportional reaching term K·s of a sliding-mode law (eqs. 23, 41–42), A.
    /// `u_eq + u_sw + u_ks` is the command before the output limit.
    pub u_ks: Option<T>,
    /// Proportional part of a PID/PI output, A.
    pub p: Option<T>,
    /// Integral part, A.
    pub i: Option<T>,
    /// Derivative part, A.
    pub d: Option<T>,
}

/// A sampled position controller: reference + measurement in, q-current command out.
///
/// Implementations run in bounded time (no data-dependent loops), never allocate and never
/// panic; a non-finite or absurd input yields [`Command::safe`] with a fault bit.
///
/// # Design notes
///
/// Signals exchanged between a position controller and the drive, with their units, and
/// the controller trait.
///
/// **Sign convention (stated once, used everywhere):** the tracking error is
/// `e = θ_d − θ` (reference minus measurement), so `ė = θ̇_d − ω` and a positive error asks
/// for positive torque, i.e. a positive q-axis current command.
pub trait PositionController<T: Real> {
    /// One sample: compute i_q* from the reference and the measurement.
    fn update(&mut self, reference: &Reference<T>, measurement: &Measurement<T>) -> Command<T>;
    /// Clears the dynamic state (integrators, Ê, filters); configuration is untouched.
    fn reset(&mut self);
    /// Internal signals of the last `update`.
    fn telemetry(&self) -> Telemetry<T>;
}

/// Magnitudes beyond which a finite input is treated as a sensor or planner fault.
///
/// The defaults are far outside any servo's operating range but well inside the range where
/// `f32` arithmetic on them stays finite.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct InputBounds<T> {
    /// Largest |θ|, |θ_d|, rad (default 1e6 rad ≈ 160 000 turns).
    pub angle: T,
    /// Largest |ω|, |θ̇_d|, rad/s (default 1e5 rad/s ≈ 955 000 rpm).
    pub speed: T,
    /// Largest |θ̈_d|, rad/s² (default 1e8 rad/s²).
    pub accel: T,
    /// Largest |i_d|, |i_q|, A (default 1e5 A).
    pub current: T,
}

impl<T: Real> Default for InputBounds<T> {
    fn default() -> Self {
        Self { angle: T::lit(1e6), speed: T::lit(1e5), accel: T::lit(1e8), current: T::lit(1e5) }
    }
}

impl<T: Real> InputBounds<T> {
    /// Checks every bound finite and `> 0`, for bounds held in a config field named `bounds`
    /// (errors name `bounds.angle`, …).
    pub fn validate(&self) -> Result<(), crate::ConfigError> {
        use crate::error::check;
        check::positive("bounds.angle", self.angle)?;
        check::positive("bounds.speed", self.speed)?;
        check::positive("bounds.accel", self.accel)?;
        check::positive("bounds.current", self.current)?;
        Ok(())
    }

    /// Checks every field of `r` and `m`; returns the fault (empty if all are sane).
    ///
    /// Straight-line code: a fixed number of comparisons whatever the values.
    #[inline]
    pub fn check(&self, r: &Reference<T>, m: &Measurement<T>) -> Fault {
        // Fast path: `|x| <= bound` is false for NaN, ±∞ and absurd values alike, so one
        // branch-free conjunction (`&`, not `&&`) decides the healthy case; the slow path
        // below only classifies the fault.
        let (cd, cq) = match m.currents {
            Some(c) => (c.d, c.q),
            None => (T::zero(), T::zero()),
        };
        let healthy = (r.theta.abs() <= self.angle)
            & (r.omega.abs() <= self.speed)
            & (r.alpha.abs() <= self.accel)
            & (m.theta.abs() <= self.angle)
            & (m.omega.abs() <= self.speed)
            & (cd.abs() <= self.current)
            & (cq.abs() <= self.current);
        if healthy {
            return Fault::NONE;
        }
        input_fault(r.theta, self.angle)
            | input_fault(r.omega, self.speed)
            | input_fault(r.alpha, self.accel)
            | input_fault(m.theta, self.angle)
            | input_fault(m.omega, self.speed)
            | input_fault(cd, self.current)
            | input_fault(cq, self.current)
    }
}

/// The fault of one input against its bound: [`Fault::NON_FINITE_INPUT`] if NaN or ±∞,
/// [`Fault::ABSURD_INPUT`] if `|x| > bound`, else none (the slow path of
/// [`InputBounds::check`] and of the current loop's input test).
#[inline]
pub(crate) fn input_fault<T: Real>(x: T, bound: T) -> Fault {
    if !x.is_finite() {
        Fault::NON_FINITE_INPUT
    } else if x.abs() > bound {
        Fault::ABSURD_INPUT
    } else {
        Fault::NONE
    }
}

/// Symmetric output (current) limit: |i_q*| ≤ `max`, A.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct OutputLimit<T> {
    /// Largest |i_q*|, A. `T::infinity()` means unlimited (the paper's ideal current source).
    pub max: T,
}

impl<T: Real> OutputLimit<T> {
    /// No limit (paper mode).
    pub fn unlimited() -> Self {
        Self { max: T::infinity() }
    }

    /// Validates `max > 0` (∞ allowed).
    pub fn new(max: T) -> Result<Self, crate::ConfigError> {
        let limit = Self { max };
        limit.validate()?;
        Ok(limit)
    }

    /// Checks `max > 0` (∞ allowed) for a limit held in a config field named `limit`; the
    /// error names `limit.max`.
    pub fn validate(&self) -> Result<(), crate::ConfigError> {
        if self.max.is_nan() || self.max <= T::zero() {
            return Err(crate::ConfigError {
                field: "limit.max",
                value: self.max.to_f64_lossy(),
                kind: crate::ConfigErrorKind::NotPositive,
            });
        }
        Ok(())
    }

    /// Applies the limit: returns the command and whether it was clipped. A non-finite `u`
    /// gives the safe output with [`Fault::NON_FINITE_STATE`], never a bound.
    #[inline]
    pub fn apply(&self, u: T) -> Command<T> {
        if u.is_nan() {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        if u > self.max {
            Command { iq_ref: self.max, saturated: true, fault: Fault::NONE }
        } else if u < -self.max {
            Command { iq_ref: -self.max, saturated: true, fault: Fault::NONE }
        } else if u.is_finite() {
            Command { iq_ref: u, saturated: false, fault: Fault::NONE }
        } else {
            // ±∞ with an infinite limit: no finite command exists.
            Command::safe(Fault::NON_FINITE_STATE)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_flag_nan_inf_and_huge() {
        let b = InputBounds::<f32>::default();
        let r = Reference::hold(0.0);
        let ok = Measurement::new(1.0, 2.0);
        assert!(b.check(&r, &ok).is_none());
        assert!(b.check(&r, &Measurement::new(f32::NAN, 0.0)).contains(Fault::NON_FINITE_INPUT));
        assert!(b
            .check(&r, &Measurement::new(0.0, f32::INFINITY))
            .contains(Fault::NON_FINITE_INPUT));
        assert!(b.check(&r, &Measurement::new(1e30, 0.0)).contains(Fault::ABSURD_INPUT));
        let m = Measurement {
            theta: 0.0,
            omega: 0.0,
            currents: Some(Dq { d: 0.0, q: f32::NEG_INFINITY }),
        };
        assert!(b.check(&r, &m).contains(Fault::NON_FINITE_INPUT));
    }

    #[test]
    fn limit_clips_and_flags() {
        let l = OutputLimit::new(5.0_f64).unwrap();
        assert_eq!(l.apply(7.0), Command { iq_ref: 5.0, saturated: true, fault: Fault::NONE });
        assert_eq!(l.apply(-7.0).iq_ref, -5.0);
        assert!(!l.apply(4.0).saturated);
        let nan = l.apply(f64::NAN);
        assert_eq!(nan.iq_ref, 0.0);
        assert!(nan.fault.contains(Fault::NON_FINITE_STATE));
        assert!(OutputLimit::new(0.0_f64).is_err());
        assert!(OutputLimit::new(f64::NAN).is_err());
        let inf = OutputLimit::<f64>::unlimited();
        assert_eq!(inf.apply(f64::INFINITY).iq_ref, 0.0);
        assert_eq!(inf.apply(1e9).iq_ref, 1e9);
    }
}
