//! The dominant frequency and amplitude of a sampled signal over a window.
//!
//! Method (stated in every output that uses it): the mean is removed, a Hann window
//! `w_k = sin²(πk/N)` applied and the periodogram `|X_m|²` computed by FFT (rustfft, any N).
//! The peak bin m* (excluding DC) is refined by Gaussian interpolation of the three bins
//! around it (log-magnitude parabola; exact for a Gaussian, a few 10⁻³ bin for Hann), and
//! the amplitude is the windowed correlation at the refined frequency f,
//! `A = 2|Σ w_k x_k e^{−j2πf kT}| / Σ w_k` (coherent gain of the window removed), so an
//! off-bin tone is not under-read by the window's scalloping loss. At the Nyquist bin the
//! sequence `x_k = A(−1)^k` has all its energy in one real bin: `A = |X_{N/2}|/Σ w_k`.

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;
use serde::Serialize;

/// The dominant spectral line of a signal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Peak {
    /// Frequency, Hz.
    pub frequency: f64,
    /// Amplitude of the sinusoid at that frequency (peak, not RMS), in the signal's unit.
    pub amplitude: f64,
    /// RMS of the signal about its mean over the window, in the signal's unit.
    pub rms: f64,
    /// Samples in the window.
    pub samples: usize,
}

/// The dominant spectral line of `x` sampled at period `ts` (see the module docs), or `None`
/// for fewer than 16 samples, a non-finite sample or a constant signal.
pub fn dominant(x: &[f64], ts: f64) -> Option<Peak> {
    let n = x.len();
    if n < 16 || !x.iter().all(|v| v.is_finite()) || !(ts > 0.0) {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let rms = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    if !(rms > 0.0) {
        return None;
    }
    let w: Vec<f64> =
        (0..n).map(|k| (std::f64::consts::PI * k as f64 / n as f64).sin().powi(2)).collect();
    let sum_w: f64 = w.iter().sum();
    let mut buf: Vec<Complex64> =
        x.iter().zip(&w).map(|(v, w)| Complex64::new((v - mean) * w, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let half = n / 2;
    let mag = |m: usize| buf.get(m).map_or(0.0, |c| c.norm());
    let m_star = (1..=half).max_by(|&a, &b| mag(a).total_cmp(&mag(b)))?;
    let nyquist = n % 2 == 0 && m_star == half;
    if nyquist {
        return Some(Peak { frequency: 0.5 / ts, amplitude: mag(half) / sum_w, rms, samples: n });
    }
    // Gaussian interpolation of the peak (log-magnitude parabola through three bins).
    let delta = if m_star > 1 && m_star < half {
        let (a, b, c) = (mag(m_star - 1).ln(), mag(m_star).ln(), mag(m_star + 1).ln());
        let den = a - 2.0 * b + c;
        if den < 0.0 && den.is_finite() {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    let bin = m_star as f64 + delta;
    let frequency = bin / (n as f64 * ts);
    let step = -std::f64::consts::TAU * bin / n as f64;
    let corr: Complex64 = x
        .iter()
        .zip(&w)
        .enumerate()
        .map(|(k, (v, w))| Complex64::from_polar((v - mean) * w, step * k as f64))
        .sum();
    Some(Peak { frequency, amplitude: 2.0 * corr.norm() / sum_w, rms, samples: n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_off_bin_tone_is_found_with_its_amplitude() {
        // 1234.5 Hz, amplitude 0.7, plus a weaker 300 Hz line and an offset, T_s = 100 µs.
        let ts = 1e-4;
        let x: Vec<f64> = (0..10_000)
            .map(|k| {
                let t = k as f64 * ts;
                3.0 + 0.7 * (std::f64::consts::TAU * 1234.5 * t + 0.3).sin()
                    + 0.2 * (std::f64::consts::TAU * 300.0 * t).cos()
            })
            .collect();
        let p = dominant(&x, ts).unwrap();
        assert!((p.frequency - 1234.5).abs() < 0.05, "{p:?}");
        assert!((p.amplitude - 0.7).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn the_period_two_sequence_is_at_nyquist_with_its_amplitude() {
        let x: Vec<f64> = (0..1000).map(|k| if k % 2 == 0 { 0.25 } else { -0.25 }).collect();
        let p = dominant(&x, 1e-4).unwrap();
        assert_eq!(p.frequency, 5000.0);
        assert!((p.amplitude - 0.25).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn constant_short_or_non_finite_signals_have_no_peak() {
        assert!(dominant(&[1.0; 100], 1e-4).is_none());
        assert!(dominant(&[1.0, 2.0], 1e-4).is_none());
        let mut x: Vec<f64> = (0..100).map(|k| k as f64).collect();
        x[5] = f64::NAN;
        assert!(dominant(&x, 1e-4).is_none());
    }
}
