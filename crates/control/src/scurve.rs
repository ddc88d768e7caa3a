use crate::error::check;
use crate::{ConfigError, Real};

/// Speed, acceleration and jerk limits of a jerk-limited (S-curve) move.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SCurveLimits<T> {
    /// Largest speed |θ̇_d|, rad/s (> 0).
    pub v_max: T,
    /// Largest acceleration |θ̈_d|, rad/s² (> 0).
    pub a_max: T,
    /// Largest jerk |d³θ_d/dt³|, rad/s³ (> 0).
    pub j_max: T,
}

/// A rest-to-rest jerk-limited ("double S", seven-segment) velocity profile of distance
/// `d ≥ 0`, precomputed.
///
/// # Design notes
///
/// L. Biagiotti, C. Melchiorri, *Trajectory Planning for Automatic Machines and Robots*,
/// Springer 2008, §3.4 "trajectory with double S velocity profile", with zero initial and
/// final speed and acceleration (so the profile is symmetric: the deceleration phase is
/// the acceleration phase reversed in time). Notation: `T_j` jerk time, `T_a` acceleration
/// time, `T_v` cruise time, total `T = 2T_a + T_v`; the jerk is `±j_max` or 0, the
/// acceleration reaches `a_lim = j_max T_j ≤ a_max`, the speed `v_lim = a_lim (T_a − T_j)
/// ≤ v_max`.
///
/// Four cases, tried in order (B&M eqs. 3.19–3.27 with `v₀ = v₁ = 0`):
///
/// 1. `v_max` and `a_max` reached (`v_max j_max ≥ a_max²`): `T_j = a_max/j_max`,
///    `T_a = T_j + v_max/a_max`; otherwise `a_max` is not needed to reach `v_max`:
///    `T_j = √(v_max/j_max)`, `T_a = 2T_j`. Each of the two ramps covers `v_max T_a/2`,
///    so `T_v = d/v_max − T_a`; if `T_v ≥ 0` this is the profile, and then
///    `T = d/v_max + T_a` (for case 1: `T = d/v_max + v_max/a_max + a_max/j_max`).
/// 2. `T_v < 0`, `v_max` not reached but `a_max` is: `T_j = a_max/j_max`,
///    `T_a = (T_j + √(T_j² + 4d/a_max))/2` (from `d = v_lim T_a`, `v_lim = a_max(T_a − T_j)`),
///    valid while `T_a ≥ 2T_j`.
/// 3. otherwise neither is reached: `T_j = (d/(2 j_max))^(1/3)`, `T_a = 2T_j`
///    (from `d = 2 j_max T_j³`).
///
/// Acceleration phase, `0 ≤ τ ≤ T_a` (position `s` from the start, speed `v`, accel `a`):
///
/// ```text
/// τ < T_j:            a = j τ,            v = j τ²/2,               s = j τ³/6
/// T_j ≤ τ < T_a−T_j:  a = a_lim,          v = a_lim (τ − T_j/2),    s = a_lim (3τ² − 3T_j τ + T_j²)/6
/// T_a−T_j ≤ τ ≤ T_a:  a = j r (r = T_a−τ), v = v_lim − j r²/2,      s = v_lim (T_a/2 − r) + j r³/6
/// ```
///
/// then cruise `s = v_lim (τ − T_a/2)`, and the deceleration `s(τ) = d − s_acc(T − τ)`,
/// `v(τ) = v_acc(T − τ)`, `a(τ) = −a_acc(T − τ)`. Position is C², the jerk piecewise
/// constant; after `T` the profile is exactly `(d, 0, 0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SCurveProfile<T> {
    d: T,
    j: T,
    t_j: T,
    t_a: T,
    t_v: T,
    a_lim: T,
    v_lim: T,
    total: T,
}

impl<T: Real> SCurveProfile<T> {
    /// Plans a move of distance `distance ≥ 0` (rad) within `limits`. Errors name
    /// `distance`, `v_max`, `a_max`, `j_max`.
    pub fn new(distance: T, limits: SCurveLimits<T>) -> Result<Self, ConfigError> {
        let d = check::non_negative("distance", distance)?;
        let v = check::positive("v_max", limits.v_max)?;
        let a = check::positive("a_max", limits.a_max)?;
        let j = check::positive("j_max", limits.j_max)?;
        let two = T::lit(2.0);
        // Case 1: v_max reached (with or without a_max).
        let (mut t_j, mut t_a) = if v * j >= a * a {
            (a / j, a / j + v / a)
        } else {
            ((v / j).sqrt(), two * (v / j).sqrt())
        };
        let mut t_v = d / v - t_a;
        if t_v < T::zero() {
            t_v = T::zero();
            // Case 2: a_max reached, v_max not.
            t_j = a / j;
            t_a = (t_j + (t_j * t_j + T::lit(4.0) * d / a).sqrt()) / two;
            if t_a < two * t_j {
                // Case 3: neither.
                t_j = (d / (two * j)).cbrt();
                t_a = two * t_j;
            }
        }
        let a_lim = j * t_j;
        let v_lim = a_lim * (t_a - t_j);
        let total = two * t_a + t_v;
        if !(total.is_finite() && v_lim.is_finite()) {
            return Err(ConfigError {
                field: "distance",
                value: d.to_f64_lossy(),
                kind: crate::ConfigErrorKind::Inconsistent(
                    "the move's duration is not finite for these limits",
                ),
            });
        }
        Ok(Self { d, j, t_j, t_a, t_v, a_lim, v_lim, total })
    }

    /// Total move time `T = 2T_a + T_v`, s.
    pub fn duration(&self) -> T {
        self.total
    }

    /// Peak speed `v_lim ≤ v_max`, rad/s.
    pub fn peak_speed(&self) -> T {
        self.v_lim
    }

    /// Peak acceleration `a_lim = j_max T_j ≤ a_max`, rad/s².
    pub fn peak_accel(&self) -> T {
        self.a_lim
    }

    /// `(T_j, T_a, T_v)`: jerk, acceleration and cruise times, s.
    pub fn times(&self) -> (T, T, T) {
        (self.t_j, self.t_a, self.t_v)
    }

    /// Acceleration phase at `0 ≤ tau ≤ T_a`: `(s, v, a)`.
    #[inline]
    fn ramp(&self, tau: T) -> (T, T, T) {
        let (j, t_j, t_a) = (self.j, self.t_j, self.t_a);
        let (half, sixth) = (T::lit(0.5), T::lit(1.0 / 6.0));
        if tau < t_j {
            (j * tau * tau * tau * sixth, half * j * tau * tau, j * tau)
        } else if tau < t_a - t_j {
            let a = self.a_lim;
            (
                a * (T::lit(3.0) * tau * tau - T::lit(3.0) * t_j * tau + t_j * t_j) * sixth,
                a * (tau - half * t_j),
                a,
            )
        } else {
            let r = t_a - tau;
            (
                self.v_lim * (half * t_a - r) + j * r * r * r * sixth,
                self.v_lim - half * j * r * r,
                j * r,
            )
        }
    }

    /// Distance covered, speed and acceleration at `tau` s after the start (`(0, 0, 0)`
    /// before, `(d, 0, 0)` from `T` on). A fixed number of comparisons, no loop.
    #[inline]
    pub fn eval(&self, tau: T) -> (T, T, T) {
        if tau.is_nan() || tau <= T::zero() {
            (T::zero(), T::zero(), T::zero())
        } else if tau < self.t_a {
            self.ramp(tau)
        } else if tau < self.t_a + self.t_v {
            (self.v_lim * (tau - T::lit(0.5) * self.t_a), self.v_lim, T::zero())
        } else if tau < self.total {
            let (s, v, a) = self.ramp(self.total - tau);
            (self.d - s, v, -a)
        } else {
            (self.d, T::zero(), T::zero())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim(v_max: f64, a_max: f64, j_max: f64) -> SCurveLimits<f64> {
        SCurveLimits { v_max, a_max, j_max }
    }

    /// Samples the profile densely and checks, against the limits and by finite
    /// differences (independent of the closed forms): |v| ≤ v_max, |a| ≤ a_max, the jerk
    /// (difference of a) ≤ j_max, v is the derivative of s and a that of v, s monotone,
    /// exact (d, 0, 0) at and after T.
    fn check(p: &SCurveProfile<f64>, d: f64, l: SCurveLimits<f64>) {
        let t = p.duration();
        let n = 200_000;
        let dt = t / n as f64;
        let tol = 1e-9;
        let mut prev = p.eval(0.0);
        for k in 1..=n + 10 {
            let tau = k as f64 * dt;
            let (s, v, a) = p.eval(tau);
            assert!(v >= 0.0 && v <= l.v_max * (1.0 + tol), "v = {v} at {tau}");
            assert!(a.abs() <= l.a_max * (1.0 + tol), "a = {a} at {tau}");
            assert!((a - prev.2).abs() <= l.j_max * dt * (1.0 + tol) + 1e-9, "jerk at {tau}");
            assert!((v - prev.1).abs() <= l.a_max * dt * (1.0 + tol) + 1e-12, "accel at {tau}");
            // Trapezoidal rule on v and a: O(dt²) consistency of s and v.
            let ds = 0.5 * (v + prev.1) * dt;
            assert!((s - prev.0 - ds).abs() <= l.j_max * dt * dt * dt + 1e-12, "s' ≠ v at {tau}");
            let dv = 0.5 * (a + prev.2) * dt;
            assert!((v - prev.1 - dv).abs() <= l.j_max * dt * dt + 1e-12, "v' ≠ a at {tau}");
            assert!(s >= prev.0 - 1e-15, "s decreases at {tau}");
            prev = (s, v, a);
        }
        assert_eq!(p.eval(t), (d, 0.0, 0.0));
        assert_eq!(p.eval(t + 1.0), (d, 0.0, 0.0));
        // Continuity at the end: the last sample before T is close to (d, 0, 0).
        let (s, v, a) = p.eval(t * (1.0 - 1e-9));
        assert!((s - d).abs() < 1e-9 && v.abs() < 1e-6 && a.abs() < 1e-3, "{s} {v} {a}");
    }

    #[test]
    fn both_limits_reached_total_time_formula() {
        // d = 10, v = 10, a = 100, j = 10 000: v j = 1e5 ≥ a² = 1e4 -> T_j = 0.01,
        // T_a = 0.01 + 0.1 = 0.11, T_v = 10/10 − 0.11 = 0.89; T = d/v + v/a + a/j = 1.11 s.
        let l = lim(10.0, 100.0, 10_000.0);
        let p = SCurveProfile::new(10.0, l).unwrap();
        assert!((p.duration() - 1.11).abs() < 1e-12, "{}", p.duration());
        let (t_j, t_a, t_v) = p.times();
        assert!(
            (t_j - 0.01).abs() < 1e-15 && (t_a - 0.11).abs() < 1e-15 && (t_v - 0.89).abs() < 1e-12
        );
        assert!((p.peak_speed() - 10.0).abs() < 1e-12 && (p.peak_accel() - 100.0).abs() < 1e-12);
        check(&p, 10.0, l);
        // Symmetric: half-way at T/2.
        assert!((p.eval(0.5 * p.duration()).0 - 5.0).abs() < 1e-12);
    }

    #[test]
    fn v_max_reached_without_a_max() {
        // v j = 1 · 100 = 100 < a² = 10 000: T_j = √(v/j) = 0.1, T_a = 0.2, peak a = 10.
        // d = 2: T_v = 2 − 0.2 = 1.8, T = 2.2 s.
        let l = lim(1.0, 100.0, 100.0);
        let p = SCurveProfile::new(2.0, l).unwrap();
        assert!((p.duration() - 2.2).abs() < 1e-12);
        assert!((p.peak_accel() - 10.0).abs() < 1e-12 && (p.peak_speed() - 1.0).abs() < 1e-12);
        check(&p, 2.0, l);
    }

    #[test]
    fn a_max_reached_without_v_max() {
        // v = 100 (not reached), a = 100, j = 10 000, d = 1: T_j = 0.01,
        // T_a = (0.01 + √(1e-4 + 0.04))/2 = 0.105125 ≥ 0.02; v_lim = 100 (T_a − T_j).
        let l = lim(100.0, 100.0, 10_000.0);
        let p = SCurveProfile::new(1.0, l).unwrap();
        let t_a = (0.01 + (1e-4f64 + 0.04).sqrt()) / 2.0;
        assert!((p.duration() - 2.0 * t_a).abs() < 1e-12);
        assert!((p.peak_speed() - 100.0 * (t_a - 0.01)).abs() < 1e-9);
        assert!(p.peak_speed() < 100.0);
        check(&p, 1.0, l);
    }

    #[test]
    fn neither_limit_reached_and_zero_distance() {
        // d = 2e-3, j = 10 000: T_j = (1e-3/1e4)^(1/3) = (1e-7)^(1/3), T = 4 T_j; the peak
        // accel j T_j = 10 000 · 4.64e-3 = 46.4 < a_max = 100.
        let l = lim(100.0, 100.0, 10_000.0);
        let p = SCurveProfile::new(2e-3, l).unwrap();
        let t_j = (1e-7f64).cbrt();
        assert!((p.duration() - 4.0 * t_j).abs() < 1e-12);
        assert!(p.peak_accel() < 100.0);
        check(&p, 2e-3, l);
        let z = SCurveProfile::new(0.0, l).unwrap();
        assert_eq!(z.duration(), 0.0);
        assert_eq!(z.eval(0.1), (0.0, 0.0, 0.0));
    }

    #[test]
    fn errors_name_the_field_and_bad_times_are_safe() {
        let ok = lim(1.0, 1.0, 1.0);
        assert_eq!(SCurveProfile::new(-1.0, ok).unwrap_err().field, "distance");
        assert_eq!(SCurveProfile::new(1.0, lim(0.0, 1.0, 1.0)).unwrap_err().field, "v_max");
        assert_eq!(SCurveProfile::new(1.0, lim(1.0, f64::NAN, 1.0)).unwrap_err().field, "a_max");
        assert_eq!(SCurveProfile::new(1.0, lim(1.0, 1.0, -1.0)).unwrap_err().field, "j_max");
        assert_eq!(SCurveProfile::new(1e300, lim(1e-300, 1.0, 1.0)).unwrap_err().field, "distance");
        let p = SCurveProfile::new(1.0f32, SCurveLimits { v_max: 1.0, a_max: 1.0, j_max: 1.0 })
            .unwrap();
        assert_eq!(p.eval(f32::NAN), (0.0, 0.0, 0.0));
        assert_eq!(p.eval(f32::INFINITY), (1.0, 0.0, 0.0));
        assert_eq!(p.eval(-1.0), (0.0, 0.0, 0.0));
    }
}
