use crate::error::check;
use crate::state::{self, StateVisitor, Stateful};
use crate::{ConfigError, ConfigErrorKind, Fault, Real};

/// Encoder configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EncoderConfig {
    /// Counts per mechanical revolution (after quadrature decoding), ≥ 1.
    pub counts_per_rev: u32,
    /// Width of the hardware counter, bits, in `[2, 32]`.
    pub counter_bits: u8,
}

impl Default for EncoderConfig {
    /// 4096 counts/rev (a 1024-line quadrature encoder) on a 16-bit timer counter.
    fn default() -> Self {
        Self { counts_per_rev: 4096, counter_bits: 16 }
    }
}

/// Incremental encoder with counter wrap handled (see [`VelocityEstimator`]).
#[derive(Clone, Copy, Debug)]
pub struct Encoder {
    cfg: EncoderConfig,
    mask: u32,
    half: u32,
    last_raw: u32,
    count: i64,
    primed: bool,
    /// `2π / counts_per_rev`, rad per count, computed once (no division per sample).
    rad_per_count: f64,
}

impl Encoder {
    /// Validates the configuration (errors name `counts_per_rev` or `counter_bits`).
    pub fn new(cfg: EncoderConfig) -> Result<Self, ConfigError> {
        if cfg.counts_per_rev == 0 {
            return Err(ConfigError {
                field: "counts_per_rev",
                value: 0.0,
                kind: ConfigErrorKind::NotPositive,
            });
        }
        if !(2..=32).contains(&cfg.counter_bits) {
            return Err(ConfigError {
                field: "counter_bits",
                value: f64::from(cfg.counter_bits),
                kind: ConfigErrorKind::OutOfRange { min: 2.0, max: 32.0 },
            });
        }
        let mask = u32::MAX >> (32 - u32::from(cfg.counter_bits));
        let rad_per_count = core::f64::consts::TAU / f64::from(cfg.counts_per_rev);
        Ok(Self {
            cfg,
            mask,
            half: (mask >> 1) + 1,
            last_raw: 0,
            count: 0,
            primed: false,
            rad_per_count,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EncoderConfig {
        &self.cfg
    }

    /// Sign-extends a `bits`-wide value.
    #[inline]
    fn signed(&self, v: u32) -> i64 {
        let v = v & self.mask;
        if v >= self.half {
            i64::from(v) - i64::from(self.mask) - 1
        } else {
            i64::from(v)
        }
    }

    /// Takes a raw counter reading and returns the accumulated count.
    #[inline]
    pub fn update_counts(&mut self, raw: u32) -> i64 {
        let raw = raw & self.mask;
        let delta = if self.primed {
            self.signed(raw.wrapping_sub(self.last_raw))
        } else {
            self.signed(raw)
        };
        self.count = self.count.wrapping_add(delta);
        self.last_raw = raw;
        self.primed = true;
        self.count
    }

    /// Takes a raw counter reading and returns the position, mechanical rad.
    #[inline]
    pub fn update<T: Real>(&mut self, raw: u32) -> T {
        let c = self.update_counts(raw);
        self.angle(c)
    }

    /// Position of an accumulated count, rad: `2π c / counts_per_rev`.
    ///
    /// Computed in `T`: for `f32` (a Cortex-M4F has a single-precision FPU only) the count is
    /// converted to `f32` and multiplied in `f32` by the step precomputed at construction;
    /// the only double-precision operation left per sample is the f64 → f32 conversion of
    /// that stored step (no f64 multiply or division). `f32` is exact to 2²⁴ counts (4096 revolutions of a
    /// 4096-count encoder); beyond that the angle is rounded to the `f32` spacing (≈ 6e-8 of
    /// its magnitude), as any `f32` angle is.
    #[inline]
    pub fn angle<T: Real>(&self, count: i64) -> T {
        // i64 → f32/f64 is always representable (rounded), so the fallback is never taken.
        let c: T = num_traits::NumCast::from(count).unwrap_or_else(T::zero);
        c * T::lit(self.rad_per_count)
    }

    /// Accumulated count.
    pub fn counts(&self) -> i64 {
        self.count
    }

    /// Forgets the counter history (the next reading re-primes).
    pub fn reset(&mut self) {
        self.count = 0;
        self.last_raw = 0;
        self.primed = false;
    }
}

/// Which speed estimator, with its parameter. Serde: internally tagged by `kind`
/// (`"pll"` or `"filtered_difference"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields))]
pub enum VelocityEstimatorConfig<T> {
    /// Tracking PLL observer with bandwidth `bandwidth` = ω_o, rad/s (> 0, `ω_o T ≤ 0.5`).
    Pll {
        /// Observer bandwidth ω_o, rad/s.
        bandwidth: T,
    },
    /// Backward difference with a first-order low-pass of time constant `tau`, s (≥ 0).
    FilteredDifference {
        /// Low-pass time constant τ, s.
        tau: T,
    },
}

impl<T: Real> Default for VelocityEstimatorConfig<T> {
    /// PLL at 2π·100 rad/s.
    fn default() -> Self {
        Self::Pll { bandwidth: T::lit(2.0 * core::f64::consts::PI * 100.0) }
    }
}

/// Output of one estimator sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedEstimate<T> {
    /// Position estimate, rad (the PLL's θ̂; the measured θ for the filtered difference).
    pub theta: T,
    /// Speed estimate, rad/s.
    pub omega: T,
    /// `NON_FINITE_INPUT` when the sample was rejected (the estimate is the last good one).
    pub fault: Fault,
}

#[derive(Clone, Copy, Debug)]
enum Kind<T> {
    Pll { kp_t: T, ki_t: T },
    Diff { a: T },
}

/// Speed estimator from a position signal.
///
/// # Design notes
///
/// Encoder handling and speed estimation (SPEC §4).
///
/// # Encoder counter
///
/// A hardware counter of `counter_bits` bits wraps modulo `2^bits`. Each sample the new raw
/// value is differenced with the previous one in modular arithmetic,
/// `Δ = (raw_k − raw_{k−1}) mod 2^bits` (`u32::wrapping_sub` then a mask), and `Δ` is
/// sign-extended from `bits` bits, so a step of fewer than `2^(bits−1)` counts per sample in
/// either direction is recovered exactly across the wrap. The signed count is accumulated in
/// an `i64` (wrapping add: no overflow panic, ~10¹⁴ turns at 2¹⁶ counts/rev before it
/// wraps), and `θ = 2π · count / counts_per_rev` rad. The first sample takes the
/// sign-extended raw value as the initial count (a counter reset to 0 at power-up starts at
/// θ = 0). Raw bits above `counter_bits` are masked off.
///
/// # Speed estimators
///
/// **Tracking PLL observer (2nd order)**, e.g. R. D. Lorenz, K. W. Van Patten, "High-resolution
/// velocity estimation for all-digital, ac servo drives", IEEE Trans. Ind. Appl. 27(4), 1991;
/// the same predictor–corrector form as ODrive's encoder PLL. Continuous model
/// `dθ̂/dt = ω̂ + k_p ε`, `dω̂/dt = k_i ε`, `ε = θ − θ̂`, with `k_p = 2 ω_o`, `k_i = ω_o²`
/// (error dynamics `s² + k_p s + k_i = (s + ω_o)²`, critically damped, bandwidth `ω_o`).
/// Per sample: `θ̂⁻ = θ̂ + T ω̂`, `ε = θ_k − θ̂⁻`, `θ̂ = θ̂⁻ + T k_p ε`, `ω̂ = ω̂ + T k_i ε`.
/// Theory (final-value theorem on `ω − ω̂ = s(s + k_p)/(s² + k_p s + k_i) · ω`): zero
/// steady-state error at constant speed; on a speed ramp of slope `α` a constant lag
/// `k_p α / k_i = 2α/ω_o` (a type-2 loop has zero *position* lag for a speed step and a
/// constant position lag `α/k_i` on a ramp; the integrator state ω̂ lags by `2α/ω_o`).
/// Validated: `ω_o T ≤ 0.5` (the discrete loop is stable for `ω_o T < 0.83`, Jury test).
///
/// **Filtered difference:** `ω_raw = (θ_k − θ_{k−1})/T`, then the backward-Euler first-order
/// low-pass `ω_k = a ω_{k−1} + (1 − a) ω_raw`, `a = τ/(τ + T)`. At constant speed it is exact
/// after the transient; on a speed ramp `α` the difference lags by `αT/2` (it is the mean
/// speed over the last sample) and the filter by `ατ`: total lag `α(τ + T/2)`.
///
/// Both run in bounded time. A non-finite position leaves the estimator untouched and returns
/// the last estimate with [`Fault::NON_FINITE_INPUT`].
#[derive(Clone, Copy, Debug)]
pub struct VelocityEstimator<T> {
    cfg: VelocityEstimatorConfig<T>,
    ts: T,
    kind: Kind<T>,
    theta: T,
    omega: T,
    primed: bool,
}

impl<T: Real> VelocityEstimator<T> {
    /// Validates `cfg` with sample period `ts` (s). Errors name `bandwidth`, `tau` or `ts`.
    pub fn new(cfg: VelocityEstimatorConfig<T>, ts: T) -> Result<Self, ConfigError> {
        let ts = check::sample_period(ts)?;
        let kind = match cfg {
            VelocityEstimatorConfig::Pll { bandwidth } => {
                let w = check::positive("bandwidth", bandwidth)?;
                if w * ts > T::lit(0.5) {
                    return Err(ConfigError {
                        field: "bandwidth",
                        value: w.to_f64_lossy(),
                        kind: ConfigErrorKind::Inconsistent("bandwidth * ts must be <= 0.5"),
                    });
                }
                Kind::Pll { kp_t: T::lit(2.0) * w * ts, ki_t: w * w * ts }
            }
            VelocityEstimatorConfig::FilteredDifference { tau } => {
                let tau = check::non_negative("tau", tau)?;
                Kind::Diff { a: tau / (tau + ts) }
            }
        };
        Ok(Self { cfg, ts, kind, theta: T::zero(), omega: T::zero(), primed: false })
    }

    /// The configuration.
    pub fn config(&self) -> &VelocityEstimatorConfig<T> {
        &self.cfg
    }

    /// One sample with measured position `theta` (rad). Straight-line code.
    #[inline]
    pub fn update(&mut self, theta: T) -> SpeedEstimate<T> {
        if !theta.is_finite() {
            return SpeedEstimate {
                theta: self.theta,
                omega: self.omega,
                fault: Fault::NON_FINITE_INPUT,
            };
        }
        if !self.primed {
            self.theta = theta;
            self.omega = T::zero();
            self.primed = true;
            return SpeedEstimate { theta, omega: T::zero(), fault: Fault::NONE };
        }
        let (th, w) = match self.kind {
            Kind::Pll { kp_t, ki_t } => {
                let pred = self.theta + self.ts * self.omega;
                let eps = theta - pred;
                (pred + kp_t * eps, self.omega + ki_t * eps)
            }
            Kind::Diff { a } => {
                let raw = (theta - self.theta) / self.ts;
                (theta, a * self.omega + (T::one() - a) * raw)
            }
        };
        if !(th.is_finite() && w.is_finite()) {
            return SpeedEstimate {
                theta: self.theta,
                omega: self.omega,
                fault: Fault::NON_FINITE_STATE,
            };
        }
        self.theta = th;
        self.omega = w;
        SpeedEstimate { theta: th, omega: w, fault: Fault::NONE }
    }

    /// Clears the state (the next sample re-primes at its position with ω̂ = 0).
    pub fn reset(&mut self) {
        self.theta = T::zero();
        self.omega = T::zero();
        self.primed = false;
    }
}

impl Stateful for Encoder {
    /// The last raw count, the unwrapped count, and whether a count was seen.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        v.word32("encoder.last_raw", &mut self.last_raw);
        v.int("encoder.count", &mut self.count);
        v.flag("encoder.primed", &mut self.primed);
    }
}

impl<T: Real> Stateful for VelocityEstimator<T> {
    /// The position and speed estimates, and whether a sample was seen.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        state::real(v, "estimator.theta", &mut self.theta);
        state::real(v, "estimator.omega", &mut self.omega);
        v.flag("estimator.primed", &mut self.primed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_wrap_gives_continuous_position() {
        // 16-bit counter, 4096 counts/rev: run forward 3 wraps in steps of 1000 counts, then back.
        let mut e = Encoder::new(EncoderConfig::default()).unwrap();
        let mut true_count: i64 = 65_000; // near the top: the first steps cross the wrap
        e.update_counts(true_count as u32);
        // 65000 as a signed 16-bit value is 65000 − 65536 = −536.
        assert_eq!(e.counts(), -536);
        let offset = -536 - 65_000;
        for _ in 0..200 {
            true_count += 1000;
            let c = e.update_counts((true_count as u64 & 0xFFFF_FFFF) as u32);
            assert_eq!(c, true_count + offset);
        }
        for _ in 0..400 {
            true_count -= 1000;
            let raw = true_count.rem_euclid(1 << 16) as u32 | 0xABCD_0000; // junk above the width
            let c = e.update_counts(raw);
            assert_eq!(c, true_count + offset);
        }
        let th: f64 = e.angle(4096);
        assert!((th - core::f64::consts::TAU).abs() < 1e-12);
    }

    #[test]
    fn full_width_counter_wraps_without_panic() {
        let mut e = Encoder::new(EncoderConfig { counts_per_rev: 1000, counter_bits: 32 }).unwrap();
        e.update_counts(u32::MAX - 5);
        assert_eq!(e.counts(), -6);
        e.update_counts(10);
        assert_eq!(e.counts(), 10);
        assert!(Encoder::new(EncoderConfig { counts_per_rev: 0, counter_bits: 16 }).is_err());
        assert_eq!(
            Encoder::new(EncoderConfig { counts_per_rev: 1, counter_bits: 33 }).unwrap_err().field,
            "counter_bits"
        );
    }

    fn run(
        cfg: VelocityEstimatorConfig<f64>,
        ts: f64,
        n: usize,
        alpha: f64,
        w0: f64,
    ) -> (f64, f64) {
        let mut v = VelocityEstimator::new(cfg, ts).unwrap();
        let mut out = 0.0;
        let mut w_true = 0.0;
        for k in 0..n {
            let t = k as f64 * ts;
            w_true = w0 + alpha * t;
            out = v.update(w0 * t + 0.5 * alpha * t * t).omega;
        }
        (out, w_true)
    }

    #[test]
    fn pll_converges_to_constant_speed_and_lags_a_ramp_by_2_alpha_over_bandwidth() {
        let ts = 1e-4;
        let bw = 200.0;
        let cfg = VelocityEstimatorConfig::Pll { bandwidth: bw };
        let (w, wt) = run(cfg, ts, 20_000, 0.0, 50.0);
        assert!((w - wt).abs() < 1e-6, "{w} {wt}");
        // Ramp α = 1000 rad/s²: theory lag 2α/ω_o = 10 rad/s.
        let (w, wt) = run(cfg, ts, 20_000, 1000.0, 0.0);
        let lag = wt - w;
        assert!((lag - 10.0).abs() < 0.2, "{lag}");
    }

    #[test]
    fn filtered_difference_converges_and_lags_a_ramp_by_alpha_tau_plus_half_sample() {
        let ts = 1e-3;
        let tau = 0.01;
        let cfg = VelocityEstimatorConfig::FilteredDifference { tau };
        let (w, wt) = run(cfg, ts, 2000, 0.0, 50.0);
        assert!((w - wt).abs() < 1e-9);
        let alpha = 100.0;
        let (w, wt) = run(cfg, ts, 2000, alpha, 0.0);
        let lag = wt - w;
        assert!((lag - alpha * (tau + ts / 2.0)).abs() < 1e-6, "{lag}");
    }

    #[test]
    fn non_finite_position_is_rejected_and_state_kept() {
        let mut v =
            VelocityEstimator::new(VelocityEstimatorConfig::<f32>::default(), 1e-4).unwrap();
        for k in 0..100 {
            v.update(k as f32 * 1e-3);
        }
        let before = v.update(0.1);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let s = v.update(bad);
            assert!(s.fault.contains(Fault::NON_FINITE_INPUT));
            assert!(s.omega.is_finite());
            assert_eq!(s.omega, before.omega);
        }
        assert_eq!(
            VelocityEstimator::new(VelocityEstimatorConfig::Pll { bandwidth: 1e4_f64 }, 1e-4)
                .unwrap_err()
                .field,
            "bandwidth"
        );
        assert_eq!(
            VelocityEstimator::new(
                VelocityEstimatorConfig::FilteredDifference { tau: -1.0_f64 },
                1e-4
            )
            .unwrap_err()
            .field,
            "tau"
        );
    }
}
