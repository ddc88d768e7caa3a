//! Chattering of one controller of a scenario: measured in the quiet part of its run, and
//! predicted by the describing function on the loop seen by its switching term.

use pmsm_control::Switching;
use pmsm_sim::{ControllerLaw, MetricsSink, SimConfig, Simulation, Trace};
use rayon::prelude::*;
use serde::Serialize;

use crate::describing::{harmonic_balance, LimitCycle};
use crate::sinestream::{prepare, sinestream, Injection, SineOptions};
use crate::spectrum::{dominant, Peak};
use crate::{AnalyzeError, FrPoint};

/// The method of the measurement, in words (written beside every measured number).
pub const MEASURED_METHOD: &str = "dominant line of the periodogram of the longest quiet \
window (≥ quiet_after after the start, every reference step and every event, reference at \
rest), every sample at T_s: mean removed, Hann window, FFT, peak refined by Gaussian \
interpolation, amplitude by the windowed correlation at the refined frequency";

/// The method of the prediction, in words.
pub const PREDICTED_METHOD: &str = "describing function: G(e^{jωT_s}) from the switching \
term u_sw to −s measured by sinestream on the scenario's loop (events removed, switching \
gain 0, everything else as configured: ZOH, T_s, current loop, delay, sensors); relay \
N(a) = 4Q/(πa), or N(a) = Q/a for the period-2 oscillation at Nyquist; G(e^{jωT_s})·N(a) = −1 \
solved at the phase crossover of −180°";

/// The measured chattering of one run.
#[derive(Clone, Debug, Serialize)]
pub struct Measured {
    /// The quiet window used, s (start, end).
    pub window: Option<(f64, f64)>,
    /// Dominant line of the sliding variable s (rad/s), if the controller has one.
    pub s: Option<Peak>,
    /// Dominant line of the command i_q* (A).
    pub iq_ref: Option<Peak>,
    /// Dominant line of θ (rad).
    pub theta: Option<Peak>,
    /// The adaptive gain Ê at the end of the run (A), if any.
    pub e_hat_end: Option<f64>,
}

/// Runs controller `i` of `sim` (every sample kept) and measures its chattering.
pub fn measure(sim: &Simulation, i: usize) -> Result<(Measured, Trace), AnalyzeError> {
    let cfg = sim.config();
    let mut c = sim.controller(i)?;
    let mut sink = (Trace::new(1), MetricsSink::new(cfg.metrics.clone()));
    sim.run(&mut c, &mut sink)?;
    let (trace, metrics) = (sink.0, sink.1.finish());
    let quiet = quiet_mask(&trace, &metrics, cfg.metrics.quiet_after);
    let window = longest_run(&quiet);
    let ts = cfg.timing.ts;
    let peak = |x: &[f64]| window.and_then(|(a, b)| x.get(a..b)).and_then(|w| dominant(w, ts));
    let s = if trace.s().iter().all(|v| v.is_nan()) { None } else { peak(trace.s()) };
    let m = Measured {
        window: window.map(|(a, b)| (trace.t()[a], trace.t()[b - 1])),
        s,
        iq_ref: peak(trace.iq_ref()),
        theta: peak(trace.theta()),
        e_hat_end: metrics.e_hat_end,
    };
    Ok((m, trace))
}

/// Quiet rows: [`pmsm_sim`]'s definition (at least `quiet_after` after the start, every
/// step and every event), and the reference at rest (no planned move under way).
fn quiet_mask(trace: &Trace, m: &pmsm_sim::Metrics, quiet_after: f64) -> Vec<bool> {
    let mut marks: Vec<f64> = m
        .steps
        .iter()
        .map(|s| s.time)
        .chain(m.events.iter().map(|e| e.time))
        .chain(m.moves.iter().map(|mv| mv.end))
        .collect();
    marks.push(0.0);
    marks.sort_by(f64::total_cmp);
    trace
        .t()
        .iter()
        .zip(trace.omega_ref())
        .map(|(&t, &w)| {
            let last = marks.iter().copied().filter(|&x| x <= t + 1e-12).fold(0.0, f64::max);
            w == 0.0 && t - last >= quiet_after - 1e-12
        })
        .collect()
}

/// The longest run of `true`, as a half-open index range.
fn longest_run(mask: &[bool]) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for (i, &q) in mask.iter().chain(std::iter::once(&false)).enumerate() {
        match (q, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                if best.is_none_or(|(x, y)| i - a > y - x) {
                    best = Some((a, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

/// The relay height Q of controller `i`'s switching term, or why there is none: the sign
/// law's q; the adaptive law's Ê (taken at `e_hat`, its value at the end of the run); the
/// other laws are not relays.
pub fn relay_height(cfg: &SimConfig, i: usize, e_hat: Option<f64>) -> Result<f64, String> {
    let Some(c) = cfg.controllers.get(i) else { return Err("no such controller".into()) };
    match &c.law {
        ControllerLaw::SlidingMode(s) => match s.switching {
            Switching::Sign { q } => Ok(q),
            Switching::Adaptive(_) => {
                e_hat.ok_or_else(|| "the adaptive gain Ê is not known".to_string())
            }
            Switching::Implicit { .. } => Err("the implicit law is a projection, linear near \
                s = 0 (deadbeat onto the surface): no relay, no limit cycle to predict"
                .into()),
            Switching::Saturation { .. } | Switching::PowerRate { .. } => {
                Err("the describing function is implemented for relay laws (sign, adaptive)".into())
            }
        },
        _ => Err(format!("a `{}` controller has no switching term", c.law.kind())),
    }
}

/// The loop seen by the switching term of controller `i`, `G = −s/u_sw`, by sinestream at
/// `omegas` (switching gain set to 0, events removed), and the harmonic-balance solution for
/// a relay of height `q`. A frequency at which the loop without its switching term faults
/// or diverges (e.g. the drive's supervisor trips on overspeed at a low frequency) is left
/// out of G; the number left out is returned.
pub fn predict(
    cfg: &SimConfig,
    i: usize,
    q: f64,
    omegas: &[f64],
    opts: &SineOptions,
) -> Result<Prediction, AnalyzeError> {
    let mut lin = cfg.clone();
    if let Some(ControllerLaw::SlidingMode(s)) = lin.controllers.get_mut(i).map(|c| &mut c.law) {
        s.switching = Switching::Sign { q: 0.0 };
    }
    let sim = prepare(&lin)?;
    let per: Vec<Result<Vec<FrPoint>, AnalyzeError>> =
        omegas.par_iter().map(|&w| sinestream(&sim, i, Injection::Surface, &[w], opts)).collect();
    let mut g = Vec::with_capacity(omegas.len());
    let mut skipped = 0;
    for r in per {
        match r {
            Ok(p) => g.extend(p),
            Err(AnalyzeError::Sim(_)) => skipped += 1,
            Err(e) => return Err(e),
        }
    }
    let cycle = harmonic_balance(&g, q, cfg.timing.ts);
    Ok(Prediction { g, cycle, skipped })
}

/// What [`predict`] returns.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// G = −s/u_sw at the frequencies that ran.
    pub g: Vec<FrPoint>,
    /// The predicted limit cycle, if G reaches −180°.
    pub cycle: Option<LimitCycle>,
    /// Frequencies left out (the loop faulted or diverged there).
    pub skipped: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_quiet_run_is_found() {
        assert_eq!(longest_run(&[true, false, true, true, false]), Some((2, 4)));
        assert_eq!(longest_run(&[false, true, true, true]), Some((1, 4)));
        assert_eq!(longest_run(&[false, false]), None);
    }
}
