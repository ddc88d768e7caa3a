//! Describing-function (harmonic balance) prediction of a relay limit cycle.
//!
//! A switching term `u_sw = Q sgn(s)` (the sign law, or the adaptive law with its gain Ê
//! frozen at its value) closes a loop over the linear part G from u_sw to −s: `s = −G u_sw`.
//! With `s = a cos ωt` the relay's first harmonic is `N(a) a cos ωt`, `N(a) = 4Q/(πa)`
//! (Gelb & Vander Velde 1968; Slotine & Li 1991, §5.2), and a limit cycle needs
//! `G(jω)·N(a) = −1`: G on the negative real axis (arg G = −180°, the phase crossover ω*)
//! and `a = |G(ω*)|·4Q/π`. The locus `−1/N(a) = −πa/(4Q)` is the negative real axis.
//!
//! In the sampled loop G is the discrete response `G(e^{jωT_s})` (ZOH, T_s, and in the drive
//! the current loop, the delay and the sensors), measured by sinestream
//! ([`crate::Injection::Surface`]). Where G reaches −180° only at the Nyquist frequency
//! π/T_s, the oscillation is the period-2 one, `s_k = ±a`, and the relay output `±Q` is
//! itself a sampled sinusoid at Nyquist with amplitude Q: there `N(a) = Q/a` exactly and
//! `a = |G(−1)|·Q` (for `G(z) = b/(z − p)`: `s_{k+1} = p s_k − bQ sgn(s_k)` has the orbit
//! ±bQ/(1 + p), which this gives).

use serde::Serialize;

use crate::{unwrapped_phase_deg, FrPoint};

/// The relay's describing function `N(a) = 4Q/(πa)`.
pub fn relay_df(q: f64, a: f64) -> f64 {
    4.0 * q / (std::f64::consts::PI * a)
}

/// A predicted limit cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LimitCycle {
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Amplitude a of s (in s's unit, rad/s).
    pub amplitude: f64,
    /// |G| at the crossing.
    pub gain: f64,
    /// The relay's first-harmonic coefficient used: 4/π, or 1 at Nyquist.
    pub coefficient: f64,
    /// The crossing is at the Nyquist frequency (the period-2 oscillation).
    pub nyquist: bool,
}

/// The harmonic-balance solution of `G(e^{jωT_s})·N(a) = −1` for a relay of height `q` on
/// the response `g` (increasing ω, from the linear part u_sw → −s), sampled at `ts`: the
/// lowest phase crossover of −180° (interpolated linearly in log ω), or the Nyquist crossing
/// if g's last point is at π/T_s on the negative real axis (within 1°). `None` if G never
/// reaches −180° on the grid (no limit cycle predicted).
pub fn harmonic_balance(g: &[FrPoint], q: f64, ts: f64) -> Option<LimitCycle> {
    let ph = unwrapped_phase_deg(g);
    let tau = std::f64::consts::TAU;
    let nyq = std::f64::consts::PI / ts;
    for i in 0..g.len().saturating_sub(1) {
        let (p0, p1) = (ph[i] + 180.0, ph[i + 1] + 180.0);
        if p0 > 0.0 && p1 <= 0.0 {
            let (a, b) = (&g[i], &g[i + 1]);
            let last_is_nyquist = i + 2 == g.len() && (b.omega - nyq).abs() < 1e-9 * nyq;
            if last_is_nyquist && p1 > -1.0 {
                break;
            }
            let t = p0 / (p0 - p1);
            let omega = (a.omega.ln() + t * (b.omega.ln() - a.omega.ln())).exp();
            let gain = (a.h.norm().ln() + t * (b.h.norm().ln() - a.h.norm().ln())).exp();
            let c = 4.0 / std::f64::consts::PI;
            return Some(LimitCycle {
                omega,
                frequency: omega / tau,
                amplitude: gain * c * q,
                gain,
                coefficient: c,
                nyquist: false,
            });
        }
    }
    let last = g.last()?;
    let at_nyquist = (last.omega - nyq).abs() < 1e-9 * nyq;
    let on_axis = (ph.last()? + 180.0).abs() < 1.0 || (ph.last()? - 180.0).abs() < 1.0;
    if at_nyquist && on_axis && last.h.re < 0.0 {
        let gain = last.h.norm();
        return Some(LimitCycle {
            omega: nyq,
            frequency: nyq / tau,
            amplitude: gain * q,
            gain,
            coefficient: 1.0,
            nyquist: true,
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{dominant, log_grid, Complex64};

    /// Relay with an integrator and a delay, G(s) = K e^{−sτ}/s: arg G = −90° − ωτ, so
    /// ω* = π/(2τ) and a = 4QK/(πω*) = 8QKτ/π². The true limit cycle is a triangle wave of
    /// period 4τ (the integrator ramps at ±QK for τ after each sign change), i.e. exactly
    /// ω*; its fundamental is 8/π² of its peak QKτ, i.e. exactly the DF amplitude.
    #[test]
    fn relay_with_integrator_and_delay() {
        let (k, tau_d, q) = (3.0, 2e-3, 0.5);
        let ts = 1e-9; // continuous: the grid stays far below Nyquist
        let g: Vec<FrPoint> = log_grid(1.0, 2000.0, 300)
            .into_iter()
            .map(|w| FrPoint {
                omega: w,
                h: Complex64::from_polar(k / w, -std::f64::consts::FRAC_PI_2 - w * tau_d),
                thd: f64::NAN,
            })
            .collect();
        let lc = harmonic_balance(&g, q, ts).unwrap();
        let w_star = std::f64::consts::PI / (2.0 * tau_d);
        assert!((lc.omega / w_star - 1.0).abs() < 1e-3, "{lc:?}");
        let a = 8.0 * q * k * tau_d / std::f64::consts::PI.powi(2);
        assert!((lc.amplitude / a - 1.0).abs() < 2e-3, "{lc:?} vs {a}");
        assert!(!lc.nyquist);

        // The relay loop itself, ẋ = K u(t − τ), u = −Q sgn(x), simulated by Euler at
        // τ/200: the measured oscillation has the predicted frequency, and its fundamental
        // the predicted amplitude.
        let h = tau_d / 200.0;
        let delay = 200;
        let mut x: f64 = 0.01;
        let mut u_hist = vec![0.0; delay];
        let mut xs = Vec::new();
        for i in 0..400_000 {
            let u_now = -q * x.signum();
            let u_del = u_hist[i % delay];
            u_hist[i % delay] = u_now;
            x += h * k * u_del;
            if i >= 100_000 {
                xs.push(x);
            }
        }
        let p = dominant(&xs, h).unwrap();
        assert!((p.frequency / lc.frequency - 1.0).abs() < 0.01, "{p:?} vs {lc:?}");
        assert!((p.amplitude / lc.amplitude - 1.0).abs() < 0.02, "{p:?} vs {lc:?}");
    }

    /// The sampled sign law on s_{k+1} = p s_k − b u_k, u = Q sgn(s): G(z) = b/(z − p) is on
    /// the negative real axis only at z = −1 (Nyquist), the prediction is the period-2 orbit
    /// a = bQ/(1 + p), which the iteration reaches.
    #[test]
    fn sampled_sign_law_period_two() {
        let (p, b, q, ts) = (0.9, 0.02, 3.0, 1e-4);
        let nyq = std::f64::consts::PI / ts;
        let mut grid = log_grid(10.0, 4999.0, 100);
        grid.push(nyq);
        let g: Vec<FrPoint> = grid
            .into_iter()
            .map(|w| {
                let z = Complex64::from_polar(1.0, w * ts);
                FrPoint { omega: w, h: b / (z - p), thd: f64::NAN }
            })
            .collect();
        let lc = harmonic_balance(&g, q, ts).unwrap();
        assert!(lc.nyquist, "{lc:?}");
        assert!((lc.frequency * ts - 0.5).abs() < 1e-12, "{lc:?}");
        let a = b * q / (1.0 + p);
        assert!((lc.amplitude / a - 1.0).abs() < 1e-12, "{lc:?} vs {a}");
        let mut s = 0.3;
        let mut xs = Vec::new();
        for i in 0..2000 {
            s = p * s
                - b * q
                    * if s > 0.0 {
                        1.0
                    } else if s < 0.0 {
                        -1.0
                    } else {
                        0.0
                    };
            if i >= 1000 {
                xs.push(s);
            }
        }
        let m = dominant(&xs, ts).unwrap();
        assert_eq!(m.frequency, 0.5 / ts);
        assert!((m.amplitude / a - 1.0).abs() < 1e-9, "{m:?} vs {a}");
    }

    #[test]
    fn a_loop_that_never_reaches_minus_180_has_no_limit_cycle() {
        let g: Vec<FrPoint> = log_grid(1.0, 100.0, 50)
            .into_iter()
            .map(|w| FrPoint { omega: w, h: 1.0 / Complex64::new(1.0, w), thd: f64::NAN })
            .collect();
        assert!(harmonic_balance(&g, 1.0, 1e-4).is_none());
        assert!((relay_df(1.0, 1.0) - 4.0 / std::f64::consts::PI).abs() < 1e-15);
    }
}
