//! Gain and phase margins of a loop transfer L given as frequency-response data (the loop
//! broken at the plant input, [`crate::Injection::PlantInput`]).
//!
//! Definitions as in python-control's `stability_margins` (which `.ci/analyze.sh` compares
//! against, version 0.10): the phase crossovers are the frequencies where L is on the
//! negative real axis (Im L changes sign with Re L < 0, or a grid point such as the Nyquist
//! frequency of a sampled loop lies on it); of several, the gain margin `1/|L|` closest to 1
//! (smallest |ln GM|) is reported. The gain crossovers are where |L| crosses 1; of several,
//! the phase margin `180° + arg L` (arg in (−180°, 180°]) smallest in magnitude. Between grid points L is interpolated linearly in log ω
//! (real and imaginary parts for the phase crossover, log |L| for the gain crossover).

use serde::Serialize;

use crate::FrPoint;

/// Stability margins; `None` where the loop has no crossover on the grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Margins {
    /// Gain margin, ratio (`1/|L|` at the phase crossover).
    pub gain_margin: Option<f64>,
    /// The phase crossover of the gain margin, rad/s.
    pub phase_crossover: Option<f64>,
    /// Phase margin, degrees.
    pub phase_margin: Option<f64>,
    /// The gain crossover of the phase margin, rad/s.
    pub gain_crossover: Option<f64>,
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// The margins of the loop transfer `l` (points in increasing ω).
pub fn margins(l: &[FrPoint]) -> Margins {
    let mut m = Margins::default();
    // python-control 0.10 reports, of several crossovers, the gain margin closest to 1 (the
    // smallest |ln GM|) and the phase margin smallest in magnitude.
    let mut take_gm = |gm: f64, w: f64| {
        if m.gain_margin.is_none_or(|g: f64| gm.ln().abs() < g.ln().abs()) {
            m.gain_margin = Some(gm);
            m.phase_crossover = Some(w);
        }
    };
    for p in l {
        // A point on the negative real axis itself (the Nyquist point of a sampled loop).
        if p.h.re < 0.0 && p.h.im.abs() <= 1e-9 * p.h.norm() {
            take_gm(1.0 / p.h.norm(), p.omega);
        }
    }
    let mut pm_best: Option<(f64, f64)> = None;
    for pair in l.windows(2) {
        let [p, q] = pair else { continue };
        let (lw0, lw1) = (p.omega.ln(), q.omega.ln());
        // Phase crossover: Im L changes sign on the negative real half-axis.
        let (i0, i1) = (p.h.im, q.h.im);
        if i0 * i1 < 0.0 {
            let t = i0 / (i0 - i1);
            let re = lerp(p.h.re, q.h.re, t);
            if re < 0.0 {
                take_gm(1.0 / re.abs(), lerp(lw0, lw1, t).exp());
            }
        }
        // Gain crossover: log |L| crosses 0.
        let (g0, g1) = (p.h.norm().ln(), q.h.norm().ln());
        if (g0 >= 0.0) != (g1 >= 0.0) {
            let t = g0 / (g0 - g1);
            let h = p.h + (q.h - p.h) * t;
            let pm = 180.0 + h.arg().to_degrees();
            if pm_best.is_none_or(|(x, _)| pm.abs() < x.abs()) {
                pm_best = Some((pm, lerp(lw0, lw1, t).exp()));
            }
        }
    }
    if let Some((pm, w)) = pm_best {
        m.phase_margin = Some(pm);
        m.gain_crossover = Some(w);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Complex64;

    #[test]
    fn margins_of_k_over_s_cubed_plus_lag() {
        // L(s) = K/(s(s+1)²): the phase crossover is at ω = 1 (−90° − 2·45°), where
        // |L| = K/2, so GM = 2/K; with K = 0.5, GM = 4. |L| = 1 at ω³ + ω = K (ω ≈ 0.4534),
        // PM = 180 − 90 − 2 atan ω.
        let k = 0.5;
        let pts: Vec<FrPoint> = crate::log_grid(0.01, 1.0, 400)
            .into_iter()
            .map(|w| {
                let s = Complex64::new(0.0, w);
                FrPoint { omega: w, h: k / (s * (s + 1.0) * (s + 1.0)), thd: f64::NAN }
            })
            .collect();
        let m = margins(&pts);
        assert!((m.gain_margin.unwrap() - 4.0).abs() < 1e-3, "{m:?}");
        assert!((m.phase_crossover.unwrap() - 1.0).abs() < 1e-3, "{m:?}");
        // ω_c: ω(1 + ω²) = K by bisection.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid: f64 = 0.5 * (lo + hi);
            if mid * (1.0 + mid * mid) < k {
                lo = mid
            } else {
                hi = mid
            }
        }
        let pm = 90.0 - 2.0 * lo.atan().to_degrees();
        assert!((m.gain_crossover.unwrap() - lo).abs() < 1e-3, "{m:?} vs {lo}");
        assert!((m.phase_margin.unwrap() - pm).abs() < 0.05, "{m:?} vs {pm}");
    }

    #[test]
    fn of_two_phase_crossovers_the_margin_closest_to_one_is_reported() {
        // Points on the negative real axis at |L| = 500 (GM 0.002, a conditionally stable
        // loop's low-frequency crossing) and, at the last point, |L| = 0.25 (GM 4).
        let pt =
            |w: f64, re: f64, im: f64| FrPoint { omega: w, h: Complex64::new(re, im), thd: 0.0 };
        let l = [
            pt(1.0, -500.0, -10.0),
            pt(2.0, -500.0, 10.0),
            pt(3.0, -0.5, -0.1),
            pt(4.0, -0.25, 0.0),
        ];
        let m = margins(&l);
        assert_eq!((m.gain_margin, m.phase_crossover), (Some(4.0), Some(4.0)), "{m:?}");
    }
}
