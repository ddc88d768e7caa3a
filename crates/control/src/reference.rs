use crate::error::check;
use crate::{ConfigError, ConfigErrorKind, Real, Reference, SCurveLimits, SCurveProfile};

/// Velocity and acceleration limits of a planned move.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MoveLimits<T> {
    /// Largest speed |θ̇_d|, rad/s (> 0).
    pub v_max: T,
    /// Largest acceleration |θ̈_d|, rad/s² (> 0).
    pub a_max: T,
}

/// Which reference, with its parameters. Serde: internally tagged by `kind`
/// (`hold`, `step`, `square`, `sine`, `move`, `planned_square`, `s_curve_move`,
/// `s_curve_square`), e.g. in TOML
/// `reference = { kind = "planned_square", low = 0.0, high = 4.0, period = 2.0, v_max = 40.0, a_max = 400.0 }`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields))]
pub enum ReferenceConfig<T> {
    /// Constant `theta`, rad.
    Hold {
        /// Set-point, rad.
        theta: T,
    },
    /// `amplitude` (rad) from `time` (s) on, 0 before.
    Step {
        /// Step height, rad.
        amplitude: T,
        /// Step instant, s.
        time: T,
    },
    /// Square wave between `low` and `high` (rad), starting high, `period` (s, > 0).
    Square {
        /// Lower level, rad.
        low: T,
        /// Upper level, rad.
        high: T,
        /// Period, s.
        period: T,
    },
    /// `offset + amplitude·sin(2π·frequency·t + phase)`.
    Sine {
        /// Amplitude, rad.
        amplitude: T,
        /// Frequency, Hz (≥ 0).
        frequency: T,
        /// Phase, rad.
        phase: T,
        /// Offset, rad.
        offset: T,
    },
    /// Trapezoidal-velocity move from `from` to `to` (rad) starting at `start` (s).
    Move {
        /// Start position, rad.
        from: T,
        /// Target position, rad.
        to: T,
        /// Start time, s.
        start: T,
        /// Speed limit, rad/s (> 0).
        v_max: T,
        /// Acceleration limit, rad/s² (> 0).
        a_max: T,
    },
    /// Square wave whose edges are trapezoidal moves (see [`ReferenceGenerator`]).
    PlannedSquare {
        /// Lower level, rad.
        low: T,
        /// Upper level, rad.
        high: T,
        /// Period, s (> 0).
        period: T,
        /// Speed limit, rad/s (> 0).
        v_max: T,
        /// Acceleration limit, rad/s² (> 0).
        a_max: T,
    },
    /// Jerk-limited (S-curve, [`SCurveProfile`]) move from `from` to `to` (rad) starting at
    /// `start` (s).
    SCurveMove {
        /// Start position, rad.
        from: T,
        /// Target position, rad.
        to: T,
        /// Start time, s.
        start: T,
        /// Speed limit, rad/s (> 0).
        v_max: T,
        /// Acceleration limit, rad/s² (> 0).
        a_max: T,
        /// Jerk limit, rad/s³ (> 0).
        j_max: T,
    },
    /// Square wave whose edges are jerk-limited moves (as `planned_square`, with
    /// [`SCurveProfile`] edges).
    SCurveSquare {
        /// Lower level, rad.
        low: T,
        /// Upper level, rad.
        high: T,
        /// Period, s (> 0).
        period: T,
        /// Speed limit, rad/s (> 0).
        v_max: T,
        /// Acceleration limit, rad/s² (> 0).
        a_max: T,
        /// Jerk limit, rad/s³ (> 0).
        j_max: T,
    },
}

impl<T: Real> Default for ReferenceConfig<T> {
    /// The Fig. 3 square wave: 0 → 4 rad, period 2 s (SPEC §3).
    fn default() -> Self {
        Self::Square { low: T::zero(), high: T::lit(4.0), period: T::lit(2.0) }
    }
}

/// A trapezoidal (or triangular) velocity profile of distance `d ≥ 0`, precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrapezoidalProfile<T> {
    d: T,
    a: T,
    v_peak: T,
    t_a: T,
    t_c: T,
    total: T,
}

impl<T: Real> TrapezoidalProfile<T> {
    /// Plans a move of distance `distance ≥ 0` (rad) within `limits`. Errors name
    /// `distance`, `v_max`, `a_max`.
    pub fn new(distance: T, limits: MoveLimits<T>) -> Result<Self, ConfigError> {
        let d = check::non_negative("distance", distance)?;
        let v = check::positive("v_max", limits.v_max)?;
        let a = check::positive("a_max", limits.a_max)?;
        let (v_peak, t_a, t_c) = if d >= v * v / a {
            (v, v / a, d / v - v / a)
        } else {
            let vp = (a * d).sqrt();
            (vp, vp / a, T::zero())
        };
        Ok(Self { d, a, v_peak, t_a, t_c, total: t_a + t_a + t_c })
    }

    /// Total move time, s.
    pub fn duration(&self) -> T {
        self.total
    }

    /// Peak speed, rad/s (`v_max`, or `√(a_max d)` for a triangular profile).
    pub fn peak_speed(&self) -> T {
        self.v_peak
    }

    /// True if the profile never reaches `v_max` (short move).
    pub fn is_triangular(&self) -> bool {
        self.t_c == T::zero()
    }

    /// Distance covered, speed and acceleration at `tau` s after the start (`(0, 0, 0)`
    /// before, `(d, 0, 0)` after). Four comparisons, no loop.
    #[inline]
    pub fn eval(&self, tau: T) -> (T, T, T) {
        let half = T::lit(0.5);
        if tau.is_nan() || tau <= T::zero() {
            (T::zero(), T::zero(), T::zero())
        } else if tau < self.t_a {
            (half * self.a * tau * tau, self.a * tau, self.a)
        } else if tau < self.t_a + self.t_c {
            (
                half * self.a * self.t_a * self.t_a + self.v_peak * (tau - self.t_a),
                self.v_peak,
                T::zero(),
            )
        } else if tau < self.total {
            let r = self.total - tau;
            (self.d - half * self.a * r * r, self.a * r, -self.a)
        } else {
            (self.d, T::zero(), T::zero())
        }
    }
}

/// A point-to-point move `from → to` starting at `start` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrapezoidalMove<T> {
    from: T,
    to: T,
    dir: T,
    start: T,
    profile: TrapezoidalProfile<T>,
}

impl<T: Real> TrapezoidalMove<T> {
    /// Plans the move (errors name `from`, `to`, `start`, `v_max`, `a_max`).
    pub fn new(from: T, to: T, start: T, limits: MoveLimits<T>) -> Result<Self, ConfigError> {
        let from = check::finite("from", from)?;
        let to = check::finite("to", to)?;
        let start = check::finite("start", start)?;
        let profile = TrapezoidalProfile::new((to - from).abs(), limits)?;
        Ok(Self { from, to, dir: crate::sgn(to - from), start, profile })
    }

    /// The velocity profile.
    pub fn profile(&self) -> &TrapezoidalProfile<T> {
        &self.profile
    }

    /// Reference at time `t` (s).
    #[inline]
    pub fn at(&self, t: T) -> Reference<T> {
        let tau = t - self.start;
        if tau >= self.profile.total {
            return Reference::hold(self.to);
        }
        point(self.from, self.dir, self.profile.eval(tau))
    }
}

/// The reference `from + dir·s`, `dir·v`, `dir·a` of a profile value `(s, v, a)`.
#[inline(always)]
fn point<T: Real>(from: T, dir: T, (s, v, a): (T, T, T)) -> Reference<T> {
    Reference { theta: from + dir * s, omega: dir * v, alpha: dir * a }
}

/// The velocity profile of a planned move: trapezoidal or jerk-limited.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Shape<T> {
    Trapezoid(TrapezoidalProfile<T>),
    SCurve(SCurveProfile<T>),
}

impl<T: Real> Shape<T> {
    /// Plans `distance` with `v_max`, `a_max` and, if given, `j_max` (errors name them).
    fn new(distance: T, v_max: T, a_max: T, j_max: Option<T>) -> Result<Self, ConfigError> {
        Ok(match j_max {
            None => {
                Shape::Trapezoid(TrapezoidalProfile::new(distance, MoveLimits { v_max, a_max })?)
            }
            Some(j_max) => {
                Shape::SCurve(SCurveProfile::new(distance, SCurveLimits { v_max, a_max, j_max })?)
            }
        })
    }

    fn duration(&self) -> T {
        match self {
            Shape::Trapezoid(p) => p.duration(),
            Shape::SCurve(p) => p.duration(),
        }
    }

    #[inline(always)]
    fn eval(&self, tau: T) -> (T, T, T) {
        match self {
            Shape::Trapezoid(p) => p.eval(tau),
            Shape::SCurve(p) => p.eval(tau),
        }
    }
}

/// `⌊x⌋`, equal to `x.floor()` for every input (NaN, ±∞ and integers ≥ 2⁵² pass through)
/// but inlined: below 2⁵² in magnitude the truncating conversion to `i64` is exact and one
/// is subtracted for negative non-integers, where `Float::floor` is a libm call (the
/// reference is evaluated at every sample).
#[inline(always)]
fn floor<T: Real>(x: T) -> T {
    // 2⁵² ≥ the magnitude above which every f64 (and every f32, 2²³) is an integer.
    if x.abs() < T::lit(4_503_599_627_370_496.0) {
        if let Some(t) = x.to_i64().and_then(<T as num_traits::NumCast>::from) {
            // `t == x`: an integer, returned as is (keeps −0.0).
            return if t == x {
                x
            } else if t > x {
                t - T::one()
            } else {
                t
            };
        }
    }
    x
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Gen<T> {
    Hold(T),
    Step { amplitude: T, time: T },
    Square { low: T, high: T, period: T },
    Sine { amplitude: T, w: T, phase: T, offset: T },
    Move { from: T, to: T, dir: T, start: T, shape: Shape<T> },
    PlannedSquare { low: T, high: T, half: T, shape: Shape<T> },
}

/// A validated reference generator built from a [`ReferenceConfig`].
///
/// # Design notes
///
/// Position reference generators with analytic derivatives, evaluated at time `t` (s) in
/// O(1): step, square wave, sine, a trapezoidal-velocity point-to-point move, and a square
/// wave whose edges are shaped by that planner (SPEC §3, §4).
///
/// * **Step:** `θ_d = amplitude` for `t ≥ time`, else 0; derivatives 0 (the step is a
///   Dirac in `θ̇_d`, which is not representable and is not reported).
/// * **Square:** `θ_d = high` for `frac(t/period) < 1/2`, else `low` (it starts high at
///   `t = 0`, so the Fig. 3 wave "0 → 4 rad, period 2 s" is `low = 0, high = 4, period = 2`
///   starting from a rotor at 0); derivatives 0.
/// * **Sine:** `θ_d = offset + A sin(2π f t + φ)`, `θ̇_d = 2π f A cos(·)`,
///   `θ̈_d = −(2π f)² A sin(·)` (Fig. 4: `A = 4 rad`, `f = 0.5 Hz`).
/// * **Trapezoidal move** from `from` to `to` starting at `start`, with limits `v_max`,
///   `a_max` (e.g. Biagiotti & Melchiorri, *Trajectory Planning for Automatic Machines and
///   Robots*, Springer 2008, §3.2 "trajectory with trapezoidal velocity profile"). With
///   `d = |to − from|`: if `d ≥ v_max²/a_max` the profile is trapezoidal with accel time
///   `T_a = v_max/a_max`, cruise time `T_c = d/v_max − v_max/a_max` and total
///   `T = d/v_max + v_max/a_max`; otherwise it is triangular with peak speed `√(a_max d)`,
///   `T_a = √(d/a_max)`, `T_c = 0`, `T = 2√(d/a_max)`. Position is C¹ (continuous with
///   continuous speed), acceleration piecewise constant `±a_max` or 0; after `T` the
///   reference is exactly `to`.
/// * **Planned square:** the square wave above, but each edge at `t_n = n·period/2` starts a
///   trapezoidal move between the two levels (`low → high` for even `n`). Validated so that
///   each move ends before the next edge (`T ≤ period/2`), hence O(1) evaluation: the
///   segment index is `floor(2t/period)` and the move is evaluated at `t − t_n`.
///   This is the realistic drive's version of the Fig. 3 wave (scenario `fig3-drive`).
/// * **S-curve move / square** (`s_curve_move`, `s_curve_square`): the same with the
///   jerk-limited seven-segment profile [`SCurveProfile`] (Biagiotti & Melchiorri 2008,
///   §3.4) instead of the trapezoid: θ_d is C², θ̈_d continuous and piecewise linear with
///   |jerk| ≤ `j_max`, so an acceleration feed-forward `Ĵ/K̂_t · θ̈_d` has no steps.
///
/// A non-finite `t` returns the reference at `t = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceGenerator<T> {
    cfg: ReferenceConfig<T>,
    gen: Gen<T>,
}

impl<T: Real> ReferenceGenerator<T> {
    /// Validates the configuration; errors name the field (`theta`, `amplitude`, `time`,
    /// `low`, `high`, `period`, `frequency`, `phase`, `offset`, `from`, `to`, `start`,
    /// `v_max`, `a_max`).
    pub fn new(cfg: ReferenceConfig<T>) -> Result<Self, ConfigError> {
        let gen = match cfg {
            ReferenceConfig::Hold { theta } => Gen::Hold(check::finite("theta", theta)?),
            ReferenceConfig::Step { amplitude, time } => Gen::Step {
                amplitude: check::finite("amplitude", amplitude)?,
                time: check::finite("time", time)?,
            },
            ReferenceConfig::Square { low, high, period } => Gen::Square {
                low: check::finite("low", low)?,
                high: check::finite("high", high)?,
                period: check::positive("period", period)?,
            },
            ReferenceConfig::Sine { amplitude, frequency, phase, offset } => Gen::Sine {
                amplitude: check::finite("amplitude", amplitude)?,
                w: T::lit(core::f64::consts::TAU) * check::non_negative("frequency", frequency)?,
                phase: check::finite("phase", phase)?,
                offset: check::finite("offset", offset)?,
            },
            ReferenceConfig::Move { from, to, start, v_max, a_max } => {
                Self::planned_move(from, to, start, v_max, a_max, None)?
            }
            ReferenceConfig::SCurveMove { from, to, start, v_max, a_max, j_max } => {
                Self::planned_move(from, to, start, v_max, a_max, Some(j_max))?
            }
            ReferenceConfig::PlannedSquare { low, high, period, v_max, a_max } => {
                Self::planned_square(low, high, period, v_max, a_max, None)?
            }
            ReferenceConfig::SCurveSquare { low, high, period, v_max, a_max, j_max } => {
                Self::planned_square(low, high, period, v_max, a_max, Some(j_max))?
            }
        };
        Ok(Self { cfg, gen })
    }

    /// A move `from → to` from `start` (trapezoidal, or S-curve with `j_max`).
    fn planned_move(
        from: T,
        to: T,
        start: T,
        v_max: T,
        a_max: T,
        j_max: Option<T>,
    ) -> Result<Gen<T>, ConfigError> {
        let from = check::finite("from", from)?;
        let to = check::finite("to", to)?;
        let start = check::finite("start", start)?;
        let shape = Shape::new((to - from).abs(), v_max, a_max, j_max)?;
        Ok(Gen::Move { from, to, dir: crate::sgn(to - from), start, shape })
    }

    /// A square wave with planned edges, each ending within `period/2`.
    fn planned_square(
        low: T,
        high: T,
        period: T,
        v_max: T,
        a_max: T,
        j_max: Option<T>,
    ) -> Result<Gen<T>, ConfigError> {
        let low = check::finite("low", low)?;
        let high = check::finite("high", high)?;
        let period = check::positive("period", period)?;
        let shape = Shape::new((high - low).abs(), v_max, a_max, j_max)?;
        let half = period * T::lit(0.5);
        if shape.duration() > half {
            return Err(ConfigError {
                field: "period",
                value: period.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent(
                    "each planned move must end within period/2: raise v_max/a_max or the period",
                ),
            });
        }
        Ok(Gen::PlannedSquare { low, high, half, shape })
    }

    /// The configuration.
    pub fn config(&self) -> &ReferenceConfig<T> {
        &self.cfg
    }

    /// The reference at time `t` (s); O(1), no loop.
    ///
    /// `t` is absolute time. In `f32` its spacing exceeds a 100 µs sample after ≈ 1000 s
    /// (2¹⁰ s · 2⁻²³ ≈ 1.2e-4 s), so on an `f32` drive keep time as an integer tick count and
    /// pass `t` modulo the reference's period (square, sine) or relative to the move's start.
    #[inline(always)]
    pub fn at(&self, t: T) -> Reference<T> {
        let t = if t.is_finite() { t } else { T::zero() };
        match self.gen {
            Gen::Hold(theta) => Reference::hold(theta),
            Gen::Step { amplitude, time } => {
                Reference::hold(if t >= time { amplitude } else { T::zero() })
            }
            Gen::Square { low, high, period } => {
                let x = t / period;
                let frac = x - floor(x);
                Reference::hold(if frac < T::lit(0.5) { high } else { low })
            }
            Gen::Sine { amplitude, w, phase, offset } => {
                let (s, c) = (w * t + phase).sin_cos();
                Reference {
                    theta: offset + amplitude * s,
                    omega: w * amplitude * c,
                    alpha: -w * w * amplitude * s,
                }
            }
            Gen::Move { from, to, dir, start, shape } => {
                let tau = t - start;
                if tau >= shape.duration() {
                    Reference::hold(to)
                } else {
                    point(from, dir, shape.eval(tau))
                }
            }
            Gen::PlannedSquare { low, high, half, shape } => {
                let n = floor(t / half);
                let tau = t - n * half;
                // even segment: low → high; odd: high → low (n may be negative before t = 0).
                let even = floor(n * T::lit(0.5)) * T::lit(2.0) == n;
                let (from, to) = if even { (low, high) } else { (high, low) };
                if tau >= shape.duration() {
                    // Exactly the level, not `from ± d` rounded.
                    Reference::hold(to)
                } else {
                    point(from, crate::sgn(to - from), shape.eval(tau))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inlined_floor_is_bit_identical_to_float_floor() {
        let big = 4_503_599_627_370_496.0_f64; // 2^52
        let special = [
            0.0,
            -0.0,
            0.3,
            -0.3,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.999_999_999,
            -1.000_000_001,
            2.5e9,
            -2.5e9,
            big - 0.5,
            -(big - 0.5),
            big,
            -big,
            big * 3.0,
            1e300,
            -1e300,
            5e-324,
            -5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Every sample time of a long run over the square's period (t / 2 s).
        let times = (0..200_000).map(|k| (k as f64 * 1e-4 - 7.0) / 2.0);
        for x in special.into_iter().chain(times) {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "f64 {x:e}");
            let y = x as f32;
            assert_eq!(floor(y).to_bits(), y.floor().to_bits(), "f32 {y:e}");
        }
    }

    fn gen(c: ReferenceConfig<f64>) -> ReferenceGenerator<f64> {
        ReferenceGenerator::new(c).unwrap()
    }

    #[test]
    fn step_square_sine() {
        let s = gen(ReferenceConfig::Step { amplitude: 4.0, time: 0.5 });
        assert_eq!(s.at(0.49).theta, 0.0);
        assert_eq!(s.at(0.5).theta, 4.0);
        let q = gen(ReferenceConfig::default());
        for (t, v) in [(0.0, 4.0), (0.99, 4.0), (1.0, 0.0), (1.99, 0.0), (2.0, 4.0), (3.5, 0.0)] {
            assert_eq!(q.at(t), Reference::hold(v), "t={t}");
        }
        let w =
            gen(ReferenceConfig::Sine { amplitude: 4.0, frequency: 0.5, phase: 0.0, offset: 1.0 });
        // t = 0.5 s: sin(π/2) = 1 -> θ = 5, ω = 0, α = −π²·4.
        let r = w.at(0.5);
        assert!((r.theta - 5.0).abs() < 1e-12 && r.omega.abs() < 1e-12);
        assert!((r.alpha + 4.0 * core::f64::consts::PI.powi(2)).abs() < 1e-9);
        // ω is the derivative of θ (central difference), α of ω.
        for k in 0..40 {
            let t = 0.1 * k as f64;
            let h = 1e-6;
            assert!(
                ((w.at(t + h).theta - w.at(t - h).theta) / (2.0 * h) - w.at(t).omega).abs() < 1e-6
            );
            assert!(
                ((w.at(t + h).omega - w.at(t - h).omega) / (2.0 * h) - w.at(t).alpha).abs() < 1e-5
            );
        }
        assert_eq!(q.at(f64::NAN), q.at(0.0));
    }

    #[test]
    fn trapezoid_matches_analytic_time_limits_and_target() {
        // d = 4, v = 10, a = 100: d ≥ v²/a = 1 -> trapezoid, T = d/v + v/a = 0.4 + 0.1 = 0.5 s.
        let m =
            TrapezoidalMove::<f64>::new(1.0, 5.0, 0.2, MoveLimits { v_max: 10.0, a_max: 100.0 })
                .unwrap();
        assert!((m.profile().duration() - 0.5).abs() < 1e-12);
        assert!(!m.profile().is_triangular());
        check_profile(&m, 0.2, 0.7, 10.0, 100.0);
        assert_eq!(m.at(0.7).theta, 5.0);
        assert_eq!(m.at(100.0), Reference::hold(5.0));
        assert_eq!(m.at(0.0), Reference::hold(1.0));
        // Short move backwards: d = 0.25 < 1 -> triangular, T = 2√(d/a) = 0.1 s, v_peak = 5.
        let m =
            TrapezoidalMove::<f64>::new(0.0, -0.25, 0.0, MoveLimits { v_max: 10.0, a_max: 100.0 })
                .unwrap();
        assert!(m.profile().is_triangular());
        assert!((m.profile().duration() - 0.1).abs() < 1e-12);
        assert!((m.profile().peak_speed() - 5.0).abs() < 1e-12);
        check_profile(&m, 0.0, 0.1, 10.0, 100.0);
        assert_eq!(m.at(0.1).theta, -0.25);
        // Zero-length move stays put.
        let z = TrapezoidalMove::new(2.0, 2.0, 0.0, MoveLimits { v_max: 1.0, a_max: 1.0 }).unwrap();
        assert_eq!(z.at(0.5), Reference::hold(2.0));
    }

    /// Sampled checks: |v| ≤ v_max, |a| ≤ a_max, θ continuous (steps ≤ v_max·dt), ω is the
    /// derivative of θ, and θ reaches the target at `t_end`.
    fn check_profile(m: &TrapezoidalMove<f64>, t0: f64, t_end: f64, v: f64, a: f64) {
        let dt = 1e-5;
        let n = ((t_end - t0) / dt) as usize + 100;
        let mut prev = m.at(t0 - dt);
        for k in 0..n {
            let t = t0 + k as f64 * dt;
            let r = m.at(t);
            assert!(r.omega.abs() <= v * (1.0 + 1e-12) && r.alpha.abs() <= a);
            assert!((r.theta - prev.theta).abs() <= v * dt * (1.0 + 1e-9), "jump at {t}");
            assert!(
                (r.omega - prev.omega).abs() <= a * dt * (1.0 + 1e-9) + 1e-12,
                "speed jump at {t}"
            );
            prev = r;
        }
        let mid = t0 + 0.37 * (t_end - t0);
        let h = 1e-7;
        assert!(
            ((m.at(mid + h).theta - m.at(mid - h).theta) / (2.0 * h) - m.at(mid).omega).abs()
                < 1e-4
        );
    }

    #[test]
    fn s_curve_move_and_square_reach_the_levels_exactly() {
        // d = 4, v = 40, a = 2000, j = 1e6: T = 4/40 + 40/2000 + 2000/1e6 = 0.122 s.
        let m = gen(ReferenceConfig::SCurveMove {
            from: 1.0,
            to: -3.0,
            start: 0.5,
            v_max: 40.0,
            a_max: 2000.0,
            j_max: 1e6,
        });
        assert_eq!(m.at(0.5), Reference::hold(1.0));
        assert_eq!(m.at(0.6221), Reference::hold(-3.0));
        assert!(m.at(0.6).omega < 0.0 && m.at(0.6).omega >= -40.0);
        assert!((m.at(0.561).theta + 1.0).abs() < 1e-9); // symmetric: half-way at T/2
        let q = gen(ReferenceConfig::SCurveSquare {
            low: 0.0,
            high: 4.0,
            period: 2.0,
            v_max: 40.0,
            a_max: 2000.0,
            j_max: 1e6,
        });
        assert_eq!(q.at(0.0), Reference::hold(0.0));
        assert_eq!(q.at(0.1221), Reference::hold(4.0));
        assert_eq!(q.at(1.5), Reference::hold(0.0));
        // Second edge, one jerk time in: a = −j·T_j = −2000 rad/s² exactly at T_j = 2 ms.
        assert!((q.at(1.002).alpha + 2000.0).abs() < 1e-6);
        // The acceleration is continuous (no step as in the trapezoid).
        let h = 1e-7;
        for t in [0.0005, 0.002, 0.02, 0.1, 0.12, 1.002, 1.1] {
            assert!((q.at(t + h).alpha - q.at(t - h).alpha).abs() <= 1e6 * 2.0 * h * 1.001, "{t}");
        }
        let bad = |j_max: f64, period: f64| {
            ReferenceGenerator::new(ReferenceConfig::SCurveSquare {
                low: 0.0,
                high: 4.0,
                period,
                v_max: 40.0,
                a_max: 2000.0,
                j_max,
            })
            .unwrap_err()
            .field
        };
        assert_eq!(bad(0.0, 2.0), "j_max");
        assert_eq!(bad(f64::NAN, 2.0), "j_max");
        assert_eq!(bad(1e6, 0.2), "period"); // 0.122 s > period/2 = 0.1 s
    }

    #[test]
    fn planned_square_edges_start_moves_and_levels_are_held() {
        let g = gen(ReferenceConfig::PlannedSquare {
            low: 0.0,
            high: 4.0,
            period: 2.0,
            v_max: 10.0,
            a_max: 100.0,
        });
        // Each move takes 0.5 s (see above); levels held in between.
        assert_eq!(g.at(0.0).theta, 0.0);
        assert_eq!(g.at(0.6), Reference::hold(4.0));
        assert_eq!(g.at(1.0).theta, 4.0);
        assert!(g.at(1.25).omega < 0.0);
        assert_eq!(g.at(1.9), Reference::hold(0.0));
        assert!((g.at(2.25).theta - 2.0).abs() < 1e-9); // symmetric profile: half-way at T/2
        assert_eq!(g.at(3.7), Reference::hold(0.0));
        // Too slow a planner for the period is rejected.
        let e = ReferenceGenerator::new(ReferenceConfig::PlannedSquare {
            low: 0.0,
            high: 4.0,
            period: 2.0,
            v_max: 1.0,
            a_max: 100.0,
        });
        assert_eq!(e.unwrap_err().field, "period");
        let e = ReferenceGenerator::new(ReferenceConfig::Move {
            from: 0.0,
            to: 1.0,
            start: 0.0,
            v_max: 0.0,
            a_max: 1.0,
        });
        assert_eq!(e.unwrap_err().field, "v_max");
        let e = ReferenceGenerator::new(ReferenceConfig::<f64>::Square {
            low: 0.0,
            high: f64::NAN,
            period: 1.0,
        });
        assert_eq!(e.unwrap_err().field, "high");
    }
}
