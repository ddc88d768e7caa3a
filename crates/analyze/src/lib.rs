//! # pmsm-analyze
//!
//! Analysis of a scenario's closed loop, for `pmsm analyze` (and any other front end):
//!
//! * [`mod@spectrum`]: the dominant frequency and amplitude of a signal over a window (Hann
//!   window, periodogram by FFT, peak refined by Gaussian interpolation, amplitude by the
//!   windowed correlation at the refined frequency) — chattering **measured**;
//! * [`mod@sinestream`]: the frequency response of the sampled loop estimated by sinestream
//!   injection (one cosine at a time at the reference, the plant input or the load; settling
//!   periods discarded; the fundamental by correlation over an integer number of periods;
//!   THD from the harmonics) — the stepper of [`pmsm_sim`] runs the real loop (ZOH, T_s,
//!   current loop, delay, sensors);
//! * [`mod@describing`]: the describing-function (harmonic balance) prediction of a relay limit
//!   cycle, `G(e^{jωT_s})·N(a) = −1`, on a measured frequency response — chattering
//!   **predicted**;
//! * [`mod@margins`]: gain and phase margins of a loop transfer given as frequency-response data.
//!
//! Everything works on frequency-response data (`&[FrPoint]`), so a result can be checked
//! against a peer tool (python-control's `frd` + `stability_margins`, `.ci/analyze.sh`).
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate: it is also true for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod chattering;
pub mod describing;
pub mod margins;
pub mod sinestream;
pub mod spectrum;

pub use describing::{harmonic_balance, relay_df, LimitCycle};
pub use margins::{margins, Margins};
pub use rustfft::num_complex::Complex64;
pub use sinestream::{prepare, sinestream, Injection, SineOptions};
pub use spectrum::{dominant, Peak};

/// One point of a frequency response: angular frequency ω (rad/s), the complex response and
/// the total harmonic distortion of the measured output (`NaN` where not measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrPoint {
    /// ω, rad/s.
    pub omega: f64,
    /// The response at ω.
    pub h: Complex64,
    /// THD of the response signal: RMS of harmonics 2…H (below Nyquist) over the fundamental.
    pub thd: f64,
}

impl FrPoint {
    /// |h| in dB.
    pub fn mag_db(&self) -> f64 {
        20.0 * self.h.norm().log10()
    }

    /// arg h in degrees, in (−180, 180].
    pub fn phase_deg(&self) -> f64 {
        self.h.arg().to_degrees()
    }
}

/// Phases of a response in degrees, unwrapped along the frequency axis (starting in
/// (−180, 180]).
pub fn unwrapped_phase_deg(points: &[FrPoint]) -> Vec<f64> {
    let mut out = Vec::with_capacity(points.len());
    let mut prev: Option<f64> = None;
    for p in points {
        let mut ph = p.phase_deg();
        if let Some(q) = prev {
            while ph - q > 180.0 {
                ph -= 360.0;
            }
            while ph - q < -180.0 {
                ph += 360.0;
            }
        }
        out.push(ph);
        prev = Some(ph);
    }
    out
}

/// `n` angular frequencies (rad/s) log-spaced from `f_lo` to `f_hi` Hz, both included.
pub fn log_grid(f_lo: f64, f_hi: f64, n: usize) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    if n < 2 {
        return vec![tau * f_lo];
    }
    let (a, b) = (f_lo.ln(), f_hi.ln());
    (0..n).map(|i| tau * (a + (b - a) * i as f64 / (n - 1) as f64).exp()).collect()
}

/// What can go wrong in an analysis.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// The simulation failed (divergence, a controller fault, an invalid configuration).
    #[error(transparent)]
    Sim(#[from] pmsm_sim::SimError),
    /// An option is out of range (the field is named).
    #[error("{field}: {message}")]
    Invalid {
        /// The option.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}
