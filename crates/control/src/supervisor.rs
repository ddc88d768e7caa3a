use crate::error::check;
use crate::state::{StateVisitor, Stateful};
use crate::{Command, ConfigError, ConfigErrorKind, Fault, Measurement, Real, Reference};

/// Supervisor limits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(
            serialize = "T: serde::Serialize",
            deserialize = "T: Real + serde::Deserialize<'de>"
        )
    )
)]
pub struct SupervisorConfig<T> {
    /// Largest allowed |e| = |θ_d − θ|, rad (> 0, `∞` = off). Default 2π (one turn).
    pub max_following_error: T,
    /// Largest allowed |ω|, rad/s (> 0, `∞` = off). Default 600 rad/s (≈ 5700 rpm).
    pub max_speed: T,
    /// Longest time without a fresh measurement, s (> 0, `∞` = off). Default 1 ms.
    pub watchdog_timeout: T,
}

impl<T: Real> Default for SupervisorConfig<T> {
    fn default() -> Self {
        Self {
            max_following_error: T::lit(core::f64::consts::TAU),
            max_speed: T::lit(600.0),
            watchdog_timeout: T::lit(1e-3),
        }
    }
}

/// Latched-fault supervisor.
///
/// # Design notes
///
/// A small supervisor that runs beside the position controller, in the spirit of ODrive's
/// latched error bits (`axis.error`, `controller.error`): following-error bound, overspeed
/// trip and a stale-measurement watchdog. Faults latch until an explicit [`Supervisor::clear`];
/// while any is latched, [`Supervisor::gate`] replaces the controller's command by the safe
/// output ([`Command::safe`], zero current).
///
/// Per sample the drive calls [`Supervisor::check`] with the reference, the measurement and
/// whether that measurement is fresh (a new encoder/ADC sample arrived since the last
/// call), then passes the controller's command through [`Supervisor::gate`]:
///
/// * `FOLLOWING_ERROR` when `|θ_d − θ| > max_following_error` (rad);
/// * `OVERSPEED` when `|ω| > max_speed` (rad/s);
/// * `STALE_MEASUREMENT` when more than `watchdog_timeout` (s) has passed without a fresh
///   measurement, counted in samples: the trip comes at the first sample with
///   `k · ts > watchdog_timeout`, `k` = samples since the last fresh one;
/// * a non-finite θ, θ_d or ω latches `NON_FINITE_INPUT` (the comparisons above are false on
///   NaN and would otherwise let it through).
///
/// Any bound may be `∞` to disable it. Integer sample counter with saturating add: no
/// overflow, no loop.
#[derive(Clone, Copy, Debug)]
pub struct Supervisor<T> {
    cfg: SupervisorConfig<T>,
    /// Samples allowed without a fresh measurement (`u32::MAX` = watchdog off).
    timeout_samples: u32,
    stale_samples: u32,
    latched: Fault,
}

fn positive_or_inf<T: Real>(field: &'static str, v: T) -> Result<T, ConfigError> {
    if v.is_nan() || v <= T::zero() {
        return Err(ConfigError {
            field,
            value: v.to_f64_lossy(),
            kind: ConfigErrorKind::NotPositive,
        });
    }
    Ok(v)
}

impl<T: Real> Supervisor<T> {
    /// Validates `cfg` with the sample period `ts` (s); errors name the field.
    pub fn new(cfg: SupervisorConfig<T>, ts: T) -> Result<Self, ConfigError> {
        positive_or_inf("max_following_error", cfg.max_following_error)?;
        positive_or_inf("max_speed", cfg.max_speed)?;
        let timeout = positive_or_inf("watchdog_timeout", cfg.watchdog_timeout)?;
        let ts = check::sample_period(ts)?;
        // k·ts > timeout  ⇔  k > timeout/ts; allowed samples = floor(timeout/ts), with a
        // relative 1e-9 so that 1 ms / 100 µs counts as 10, not 9.999….
        let ratio = (timeout / ts).to_f64_lossy() * (1.0 + 1e-9);
        let timeout_samples = if ratio >= f64::from(u32::MAX) { u32::MAX } else { ratio as u32 };
        Ok(Self { cfg, timeout_samples, stale_samples: 0, latched: Fault::NONE })
    }

    /// The configuration.
    pub fn config(&self) -> &SupervisorConfig<T> {
        &self.cfg
    }

    /// Evaluates one sample and latches any new fault; returns the latched set.
    #[inline]
    pub fn check(&mut self, r: &Reference<T>, m: &Measurement<T>, fresh: bool) -> Fault {
        let mut f = Fault::NONE;
        if !(r.theta.is_finite() && m.theta.is_finite() && m.omega.is_finite()) {
            f |= Fault::NON_FINITE_INPUT;
        } else {
            if (r.theta - m.theta).abs() > self.cfg.max_following_error {
                f |= Fault::FOLLOWING_ERROR;
            }
            if m.omega.abs() > self.cfg.max_speed {
                f |= Fault::OVERSPEED;
            }
        }
        self.stale_samples = if fresh { 0 } else { self.stale_samples.saturating_add(1) };
        if self.timeout_samples != u32::MAX && self.stale_samples > self.timeout_samples {
            f |= Fault::STALE_MEASUREMENT;
        }
        self.latched |= f;
        self.latched
    }

    /// The controller's command, or the safe output (with the latched bits added) while a
    /// fault is latched.
    #[inline]
    pub fn gate(&self, cmd: Command<T>) -> Command<T> {
        if self.latched.is_none() {
            cmd
        } else {
            Command::safe(self.latched | cmd.fault)
        }
    }

    /// Latched faults.
    pub fn latched(&self) -> Fault {
        self.latched
    }

    /// Clears the latched faults and the watchdog counter (the explicit operator action).
    pub fn clear(&mut self) {
        self.latched = Fault::NONE;
        self.stale_samples = 0;
    }
}

impl<T: Real> Stateful for Supervisor<T> {
    /// Samples since the last fresh measurement, and the latched trip bits.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        v.word32("supervisor.stale_samples", &mut self.stale_samples);
        v.fault("supervisor.latched", &mut self.latched);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sup() -> Supervisor<f64> {
        let cfg =
            SupervisorConfig { max_following_error: 0.5, max_speed: 100.0, watchdog_timeout: 1e-3 };
        Supervisor::new(cfg, 1e-4).unwrap()
    }

    fn ok_cmd() -> Command<f64> {
        Command { iq_ref: 3.0, saturated: false, fault: Fault::NONE }
    }

    #[test]
    fn each_fault_trips_latches_and_clears() {
        let r = Reference::hold(1.0);
        let cases: [(Measurement<f64>, Fault); 3] = [
            (Measurement::new(0.4, 0.0), Fault::FOLLOWING_ERROR), // |e| = 0.6 > 0.5
            (Measurement::new(1.0, -101.0), Fault::OVERSPEED),
            (Measurement::new(1.0, f64::NAN), Fault::NON_FINITE_INPUT),
        ];
        for (bad, fault) in cases {
            let mut s = sup();
            assert!(s.check(&r, &Measurement::new(0.6, 99.0), true).is_none());
            assert_eq!(s.gate(ok_cmd()), ok_cmd());
            assert!(s.check(&r, &bad, true).contains(fault));
            // Latched: a healthy sample does not clear it, the output stays safe.
            assert!(s.check(&r, &Measurement::new(1.0, 0.0), true).contains(fault));
            let g = s.gate(ok_cmd());
            assert_eq!(g.iq_ref, 0.0);
            assert!(g.fault.contains(fault));
            s.clear();
            assert!(s.latched().is_none());
            assert!(s.check(&r, &Measurement::new(1.0, 0.0), true).is_none());
            assert_eq!(s.gate(ok_cmd()), ok_cmd());
        }
    }

    #[test]
    fn thresholds_are_strict_and_latched_reports_exactly_the_tripped_bits() {
        // |e| = 0.5 and |ω| = 100 exactly at the bounds (binary-exact values): no trip.
        let mut s = sup();
        for m in [Measurement::new(0.5, 100.0), Measurement::new(1.5, -100.0)] {
            assert!(s.check(&Reference::hold(1.0), &m, true).is_none(), "{m:?}");
        }
        assert_eq!(s.latched(), Fault::NONE);
        // One step beyond each: exactly those two bits, reported by check, latched and gate.
        let m = Measurement::new(0.5 - 1e-12, 100.0 + 1e-9);
        let both = Fault::FOLLOWING_ERROR | Fault::OVERSPEED;
        assert_eq!(s.check(&Reference::hold(1.0), &m, true), both);
        assert_eq!(s.latched(), both);
        assert_eq!(s.gate(ok_cmd()), Command::safe(both));
        // Still latched after healthy samples; a command's own fault bit is kept by gate.
        s.check(&Reference::hold(0.0), &Measurement::new(0.0, 0.0), true);
        assert_eq!(s.latched(), both);
        let own = Command { fault: Fault::ABSURD_INPUT, ..ok_cmd() };
        assert_eq!(s.gate(own), Command::safe(both | Fault::ABSURD_INPUT));
        s.clear();
        assert_eq!(s.latched(), Fault::NONE);
        assert_eq!(s.config().max_speed, 100.0);
    }

    #[test]
    fn clear_restarts_the_watchdog_count() {
        // 10 stale samples are allowed (1 ms at 100 µs). After 10 stale ones and a clear,
        // another 10 are allowed again, the 11th trips.
        let mut s = sup();
        let (r, m) = (Reference::hold(0.0), Measurement::new(0.0, 0.0));
        for _ in 0..10 {
            assert!(s.check(&r, &m, false).is_none());
        }
        s.clear();
        for _ in 0..10 {
            assert!(s.check(&r, &m, false).is_none());
        }
        assert_eq!(s.check(&r, &m, false), Fault::STALE_MEASUREMENT);
    }

    #[test]
    fn watchdog_trips_after_timeout_without_fresh_samples() {
        // timeout 1 ms at 100 µs: 10 stale samples are allowed, the 11th trips.
        let mut s = sup();
        let (r, m) = (Reference::hold(0.0), Measurement::new(0.0, 0.0));
        s.check(&r, &m, true);
        for _ in 0..10 {
            assert!(s.check(&r, &m, false).is_none());
        }
        assert!(s.check(&r, &m, false).contains(Fault::STALE_MEASUREMENT));
        assert!(s.check(&r, &m, true).contains(Fault::STALE_MEASUREMENT)); // latched
        s.clear();
        assert!(s.check(&r, &m, true).is_none());
    }

    #[test]
    fn huge_and_infinite_inputs_trip_and_disabled_bounds_do_not() {
        let mut s = sup();
        assert!(s
            .check(&Reference::hold(1e30), &Measurement::new(0.0, 0.0), true)
            .contains(Fault::FOLLOWING_ERROR));
        let mut s2 = sup();
        assert!(s2
            .check(&Reference::hold(0.0), &Measurement::new(f64::INFINITY, 0.0), true)
            .contains(Fault::NON_FINITE_INPUT));
        let cfg = SupervisorConfig {
            max_following_error: f64::INFINITY,
            max_speed: f64::INFINITY,
            watchdog_timeout: f64::INFINITY,
        };
        let mut off = Supervisor::new(cfg, 1e-4).unwrap();
        for _ in 0..100 {
            assert!(off
                .check(&Reference::hold(1e20), &Measurement::new(0.0, 1e20), false)
                .is_none());
        }
        assert_eq!(
            Supervisor::new(SupervisorConfig { max_speed: 0.0, ..cfg }, 1e-4).unwrap_err().field,
            "max_speed"
        );
        assert_eq!(
            Supervisor::new(SupervisorConfig { watchdog_timeout: f64::NAN, ..cfg }, 1e-4)
                .unwrap_err()
                .field,
            "watchdog_timeout"
        );
    }
}
