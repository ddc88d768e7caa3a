//! Frequency response of the sampled loop by sinestream injection.
//!
//! For each frequency ω the scenario's loop (plant, drive, sensors, controller, at T_s, run
//! by [`pmsm_sim::Stepper`]) is started from its initial state at rest with the reference
//! held at θ(0), and one cosine `d_k = A cos(ω k T_s)` is injected at one point
//! ([`Injection`]). The first periods are discarded (at least
//! [`SineOptions::settle_periods`] periods and [`SineOptions::settle_time`] seconds); then
//! the fundamental of the input and of the response is taken by correlation over an integer
//! number P of periods (ω is snapped to `2πP/(N T_s)` for an integer window N, so the
//! correlation has no leakage and harmonics fall on exact bins):
//! `X(ω) = Σ_k x_k e^{−jωkT_s}` over the window, `H(ω) = Y(ω)/U(ω)`. The THD is
//! `√(Σ_{h=2..H} |Y(hω)|²)/|Y(ω)|` over the harmonics below Nyquist. The Nyquist frequency
//! itself (`d_k = A(−1)^k`) is measurable and included when asked for.

use pmsm_sim::{CommandOverride, SimConfig, Simulation, StepInput, Stepper};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;

use crate::{AnalyzeError, FrPoint};

/// Where the cosine enters the loop, and what is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Injection {
    /// Added to the reference θ_d (with its derivatives); response θ/θ_d, the closed loop T.
    Reference,
    /// Added to the controller's command i_q* (the plant input, before the drive's current
    /// limit); response `−u_c/u`, u = u_c + d the total plant input: the loop transfer L
    /// broken at the plant input (margins).
    PlantInput,
    /// Added to the load torque T_L; response θ/T_L in rad/(N·m): disturbance rejection.
    Load,
    /// Added to the command like [`Injection::PlantInput`]; response `−s/d`: the loop seen by
    /// a sliding-mode switching term (the controller's switching gain set to 0 by the caller),
    /// for the describing-function prediction.
    Surface,
}

/// Options of [`sinestream`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineOptions {
    /// Amplitude A of the injected cosine at 1 Hz (rad, A or N·m by injection point); at
    /// other frequencies it follows [`SineOptions::amplitude_slope`].
    pub amplitude: f64,
    /// Amplitudes per frequency: A(f) = A·(f / 1 Hz)^slope ([`SineOptions::amplitude_at`]).
    /// 0 (the default) injects the same amplitude at every frequency; −2 at the reference
    /// keeps the injected acceleration A(2πf)² constant, so high frequencies do not saturate
    /// the current while low ones still stand out of the noise.
    pub amplitude_slope: f64,
    /// Periods discarded before measuring (at least).
    pub settle_periods: u32,
    /// Seconds discarded before measuring (at least), for the loop's own transient.
    pub settle_time: f64,
    /// Periods measured (at least; raised so the window has `min_samples`).
    pub measure_periods: u32,
    /// Samples measured (at least).
    pub min_samples: u32,
    /// Highest harmonic in the THD.
    pub harmonics: u32,
}

impl Default for SineOptions {
    fn default() -> Self {
        Self {
            amplitude: 0.01,
            amplitude_slope: 0.0,
            settle_periods: 3,
            settle_time: 0.3,
            measure_periods: 4,
            min_samples: 2000,
            harmonics: 5,
        }
    }
}

impl SineOptions {
    /// The injected amplitude at angular frequency `omega` (rad/s): A·(ω/2π)^slope.
    pub fn amplitude_at(&self, omega: f64) -> f64 {
        self.amplitude * (omega / std::f64::consts::TAU).powf(self.amplitude_slope)
    }

    fn validate(&self) -> Result<(), AnalyzeError> {
        let bad =
            |field, message: &str| Err(AnalyzeError::Invalid { field, message: message.into() });
        if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
            return bad("amplitude", "must be finite and > 0");
        }
        if !(self.amplitude_slope.is_finite() && self.amplitude_slope.abs() <= 4.0) {
            return bad("amplitude_slope", "must be finite and within [-4, 4]");
        }
        if !(self.settle_time.is_finite() && self.settle_time >= 0.0) {
            return bad("settle_time", "must be finite and >= 0");
        }
        if self.measure_periods == 0 {
            return bad("measure_periods", "must be >= 1");
        }
        Ok(())
    }
}

/// The scenario at its operating point for injection: the events removed (the loop is
/// analysed with the plant as configured at t = 0).
pub fn prepare(cfg: &SimConfig) -> Result<Simulation, AnalyzeError> {
    let mut cfg = cfg.clone();
    cfg.events.clear();
    Ok(Simulation::new(cfg)?)
}

/// The frequency response of controller `controller` of `sim` at the angular frequencies
/// `omegas` (rad/s, each in (0, π/T_s]; snapped as described in the module docs, the snapped
/// ω is returned), evaluated in parallel.
pub fn sinestream(
    sim: &Simulation,
    controller: usize,
    injection: Injection,
    omegas: &[f64],
    opts: &SineOptions,
) -> Result<Vec<FrPoint>, AnalyzeError> {
    opts.validate()?;
    let ts = sim.config().timing.ts;
    let nyquist = std::f64::consts::PI / ts;
    if let Some(&w) = omegas.iter().find(|&&w| !(w > 0.0 && w <= nyquist * (1.0 + 1e-9))) {
        return Err(AnalyzeError::Invalid {
            field: "frequencies",
            message: format!("ω = {w} rad/s is outside (0, π/T_s = {nyquist}]"),
        });
    }
    omegas.par_iter().map(|&w| one(sim, controller, injection, w, opts)).collect()
}

/// One frequency.
fn one(
    sim: &Simulation,
    controller: usize,
    injection: Injection,
    omega: f64,
    o: &SineOptions,
) -> Result<FrPoint, AnalyzeError> {
    let cfg = sim.config();
    let ts = cfg.timing.ts;
    let tau = std::f64::consts::TAU;
    // Samples per period, then an integer window of P whole periods.
    let per = tau / (omega * ts);
    let p = (o.measure_periods as f64).max((o.min_samples as f64 / per).ceil());
    let n = (p * per).round().max(2.0) as u64;
    let w = tau * p / (n as f64 * ts);
    let settle = ((o.settle_periods as f64 * per).max(o.settle_time / ts)).ceil() as u64;
    let theta0 = cfg.initial.theta;
    let mut st = Stepper::new(sim, sim.controller(controller)?, sim.reference()?)?;
    let mut sink = pmsm_sim::NullSink;
    let harmonics: Vec<u32> = (1..=o.harmonics.max(1))
        .filter(|&h| h == 1 || (h as f64) * w < std::f64::consts::PI / ts * (1.0 - 1e-9))
        .collect();
    let mut u_acc = Complex64::new(0.0, 0.0);
    let mut y_acc = vec![Complex64::new(0.0, 0.0); harmonics.len()];
    let a = o.amplitude_at(w);
    if !(a.is_finite() && a > 0.0) {
        return Err(AnalyzeError::Invalid {
            field: "amplitude",
            message: format!("the amplitude schedule gives {a} at ω = {w} rad/s"),
        });
    }
    for k in 0..settle + n {
        let phase = w * (k as f64) * ts;
        let (c, s) = (phase.cos(), phase.sin());
        let d = a * c;
        let mut input = StepInput {
            reference: Some(pmsm_control::Reference::hold(theta0)),
            ..StepInput::default()
        };
        match injection {
            Injection::Reference => {
                input.reference = Some(pmsm_control::Reference {
                    theta: theta0 + d,
                    omega: -a * w * s,
                    alpha: -a * w * w * c,
                })
            }
            Injection::PlantInput | Injection::Surface => input.command = CommandOverride::Add(d),
            Injection::Load => input.load_torque = d,
        }
        let row = st.step(&input, &mut sink)?;
        if k < settle {
            continue;
        }
        let (u, y) = match injection {
            Injection::Reference | Injection::Load => (d, row.theta - theta0),
            Injection::PlantInput => (row.iq_ref, -(row.iq_ref - d)),
            Injection::Surface => (d, -row.s),
        };
        let j = (k - settle) as f64;
        u_acc += Complex64::from_polar(u, -w * j * ts);
        for (acc, &h) in y_acc.iter_mut().zip(&harmonics) {
            *acc += Complex64::from_polar(y, -(h as f64) * w * j * ts);
        }
    }
    let y1 = y_acc.first().copied().unwrap_or_default();
    let thd = if harmonics.len() > 1 {
        (y_acc.iter().skip(1).map(|c| c.norm_sqr()).sum::<f64>()).sqrt() / y1.norm()
    } else {
        f64::NAN
    };
    Ok(FrPoint { omega: w, h: y1 / u_acc, thd })
}
