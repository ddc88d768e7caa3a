//! What the controllers and the current loop see: ideal or encoder position, measured or
//! estimated speed, and seeded Gaussian noise.

use crate::config::Noise;
use crate::faults::{FaultState, SensorFault};
use crate::rng::Rng;
use pmsm_control::{Dq, Encoder, Stateful, VelocityEstimator};

/// Runtime state of the sensors of one run.
#[derive(Clone, Debug)]
pub(crate) struct SensorState {
    rng: Rng,
    noise: Noise,
    encoder: Option<EncoderParts>,
    /// Sensor faults on the delivered measurement, if any.
    faults: Option<FaultState>,
    /// No noise, no encoder, no fault: the measurement is the true state.
    exact: bool,
}

/// The encoder, its speed estimator and its counts per radian (built by
/// [`crate::Simulation::new`]).
pub(crate) type EncoderParts = (Encoder, VelocityEstimator<f64>, f64);

impl SensorState {
    /// The sensors of a run from their validated parts: the encoder (if any), the noise and
    /// the sensor faults.
    pub(crate) fn new(
        encoder: Option<EncoderParts>,
        noise: &Noise,
        faults: &[SensorFault],
        ts: f64,
    ) -> Self {
        let faults = FaultState::new(faults, ts);
        let exact =
            encoder.is_none() && faults.is_none() && !(noise.theta > 0.0) && !(noise.omega > 0.0);
        Self { rng: Rng::new(noise.seed), noise: noise.clone(), encoder, faults, exact }
    }

    #[inline(always)]
    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma > 0.0 {
            sigma * self.rng.normal()
        } else {
            0.0
        }
    }

    /// Position and speed as the controller sees them at position sample `k`, from the
    /// true θ (rad) and ω (rad/s), and whether the sample is fresh (false when a sensor
    /// fault repeats an old one, [`crate::faults`]). Encoder: the counter reads
    /// `⌊(θ + n_θ)·cpr/2π⌋` (wrapping in the counter width), the core's `Encoder` unwraps it
    /// and its estimator gives ω.
    #[inline(always)]
    pub(crate) fn position(&mut self, k: u64, theta: f64, omega: f64) -> (f64, f64, bool) {
        // The noiseless ideal sensor (the paper's case) inline; noise, the encoder and
        // faults out of line, so the run loop carries only this test for them.
        if self.exact {
            return (theta, omega, true);
        }
        self.position_faulty(k, theta, omega)
    }

    /// [`Self::position`] with noise, an encoder or faults.
    #[inline(never)]
    fn position_faulty(&mut self, k: u64, theta: f64, omega: f64) -> (f64, f64, bool) {
        let sensed = self.position_sensed(theta, omega);
        match &mut self.faults {
            None => (sensed.0, sensed.1, true),
            Some(f) => {
                let ((th, w), fresh) = f.deliver(k, sensed);
                (th, w, fresh)
            }
        }
    }

    /// The sensed position and speed (noise, encoder), before any fault.
    fn position_sensed(&mut self, theta: f64, omega: f64) -> (f64, f64) {
        let th = theta + self.gauss(self.noise.theta);
        match &mut self.encoder {
            None => (th, omega + self.gauss(self.noise.omega)),
            Some((enc, est, counts_per_rad)) => {
                let count = floor_i64(th * *counts_per_rad);
                // Two's-complement truncation is how a hardware up/down counter wraps.
                let raw = count as u32;
                let theta_m: f64 = enc.update(raw);
                let w = est.update(theta_m).omega;
                (theta_m, w)
            }
        }
    }

    /// Currents as the current loop and the controllers see them, A.
    #[inline]
    pub(crate) fn currents(&mut self, id: f64, iq: f64) -> Dq<f64> {
        Dq { d: id + self.gauss(self.noise.current), q: iq + self.gauss(self.noise.current) }
    }
}

/// `x.floor() as i64` (saturating; NaN → 0) without the call to libm's `floor` that
/// `f64::floor` is on x86-64 without SSE4.1: the truncation toward zero, one less where it
/// rounded a negative non-integer up. The same value as `x.floor() as i64` for every `x`
/// (tested).
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

impl Stateful for SensorState {
    /// The noise generator, and the encoder's counter and speed estimator (if any).
    fn visit_state(&mut self, v: &mut dyn pmsm_control::StateVisitor) {
        self.rng.visit_state(v);
        if let Some((enc, est, _)) = &mut self.encoder {
            enc.visit_state(v);
            est.visit_state(v);
        }
        if let Some(f) = &mut self.faults {
            f.visit_state(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::floor_i64;

    #[test]
    fn floor_i64_is_floor_then_cast() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.5,
            -1.5,
            2.0 - 1e-16,
            -2.0 + 1e-16,
            4095.999,
            -4096.001,
            1e15 + 0.5,
            -1e15 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            i64::MAX as f64,
            i64::MIN as f64,
        ];
        // And a sweep over counts near integers, as the encoder sees them.
        xs.extend((-3000..3000).map(|k| k as f64 * 0.3717 + 1e-9 * k as f64));
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "x = {x}");
        }
    }
}
