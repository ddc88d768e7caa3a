//! Counter-based random draws: the value of uncertain parameter `k` in run `i` is a pure
//! function of `(seed, i, k)`, so a sweep gives the same numbers whatever the number of
//! threads, the shard it runs in, or the order runs are scheduled in.
//!
//! # Stream
//!
//! * key: `h = mix(mix(mix(seed) ⊕ i) ⊕ k)`, with `mix` the SplitMix64 output function
//!   (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom number generators",
//!   OOPSLA 2014; the finaliser of MurmurHash3 with Stafford's "Mix13" constants);
//! * the j-th 64-bit word of the stream is `mix(h + (j + 1)·γ)`, γ = 0x9E3779B97F4A7C15
//!   (SplitMix64 itself, started at `h`);
//! * uniform in `[0, 1)`: the top 53 bits, `(x >> 11)·2⁻⁵³`;
//! * standard normal: Box–Muller (G. Box, M. Muller, Ann. Math. Stat. 29(2), 1958),
//!   `z = √(−2 ln(1 − u₁)) cos(2π u₂)` from the first two words (`1 − u₁ ∈ (0, 1]`, so the
//!   logarithm is finite); the sine half is discarded so that every draw uses exactly two
//!   words of its own stream.
//!
//! Each parameter has its own stream, so adding a parameter to a spec does not change the
//! draws of the others.

const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Steele, Lea, Flood 2014).
#[inline]
pub fn mix(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The stream of parameter `k` in run `i` of a sweep seeded with `seed`.
#[derive(Clone, Debug)]
pub struct Stream {
    state: u64,
}

impl Stream {
    /// The stream for `(seed, run, param)`.
    pub fn new(seed: u64, run: u64, param: u64) -> Self {
        Self { state: mix(mix(mix(seed) ^ run) ^ param) }
    }

    /// Next 64 bits (SplitMix64).
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller, cosine half).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A distribution of the variation `x` of one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dist {
    /// Uniform on `[low, high]`: `x = low + (high − low)·u`.
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
    /// Normal N(mean, sd²) clipped (clamped, not resampled) to `[low, high]`:
    /// `x = min(max(mean + sd·z, low), high)`; the bounds carry the clipped probability mass.
    Normal {
        /// Mean before clipping.
        mean: f64,
        /// Standard deviation before clipping (> 0).
        sd: f64,
        /// Lower clip.
        low: f64,
        /// Upper clip.
        high: f64,
    },
}

impl Dist {
    /// One draw from `stream`.
    pub fn draw(&self, stream: &mut Stream) -> f64 {
        match *self {
            Dist::Uniform { low, high } => low + (high - low) * stream.uniform(),
            Dist::Normal { mean, sd, low, high } => (mean + sd * stream.normal()).clamp(low, high),
        }
    }

    /// The smallest and largest value a draw can take.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Dist::Uniform { low, high } | Dist::Normal { low, high, .. } => (low, high),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        (m, xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0))
    }

    /// Composite Simpson rule of `f` on [a, b] with 20 000 intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let n = 20_000;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    const N: u64 = 200_000;

    #[test]
    fn uniform_moments_match_the_analytic_values() {
        let d = Dist::Uniform { low: -0.5, high: 0.5 };
        let xs: Vec<f64> = (0..N).map(|i| d.draw(&mut Stream::new(7, i, 0))).collect();
        assert!(xs.iter().all(|&x| (-0.5..=0.5).contains(&x)));
        let (m, v) = moments(&xs);
        // Mean 0, variance (b − a)²/12 = 1/12. Standard error of the mean √(v/N) ≈ 6.5e-4,
        // of the variance ≈ v·√(0.8/N) ≈ 1.7e-4 (kurtosis 1.8): tolerances ≈ 5 standard errors.
        assert!(m.abs() < 3.5e-3, "{m}");
        assert!((v - 1.0 / 12.0).abs() < 1e-3, "{v}");
    }

    #[test]
    fn clipped_normal_moments_and_clip_mass_match_quadrature() {
        let (mean, sd, low, high) = (0.1, 0.3, -0.2, 0.5);
        let d = Dist::Normal { mean, sd, low, high };
        let xs: Vec<f64> = (0..N).map(|i| d.draw(&mut Stream::new(11, i, 3))).collect();
        assert!(xs.iter().all(|&x| (low..=high).contains(&x)), "clipping violated");
        let pdf = |x: f64| {
            (-(x - mean) * (x - mean) / (2.0 * sd * sd)).exp()
                / (sd * (std::f64::consts::TAU).sqrt())
        };
        // Independent expectation: mass below `low` and above `high` by quadrature, and the
        // moments of the clamped variable E[g(X)] = g(low)·P_lo + g(high)·P_hi + ∫ g·pdf.
        let p_lo = simpson(pdf, mean - 12.0 * sd, low);
        let p_hi = simpson(pdf, high, mean + 12.0 * sd);
        let m1 = low * p_lo + high * p_hi + simpson(|x| x * pdf(x), low, high);
        let m2 = low * low * p_lo + high * high * p_hi + simpson(|x| x * x * pdf(x), low, high);
        let var = m2 - m1 * m1;
        let (m, v) = moments(&xs);
        assert!((m - m1).abs() < 4e-3, "mean {m} vs {m1}");
        assert!((v - var).abs() < 2e-3, "var {v} vs {var}");
        let f_lo = xs.iter().filter(|&&x| x == low).count() as f64 / N as f64;
        let f_hi = xs.iter().filter(|&&x| x == high).count() as f64 / N as f64;
        // P_lo ≈ 0.159, P_hi ≈ 0.091; binomial standard error ≤ 9e-4.
        assert!((f_lo - p_lo).abs() < 5e-3, "{f_lo} vs {p_lo}");
        assert!((f_hi - p_hi).abs() < 5e-3, "{f_hi} vs {p_hi}");
    }

    #[test]
    fn streams_depend_on_seed_run_and_parameter() {
        let a = Stream::new(1, 2, 3).next_u64();
        assert_eq!(a, Stream::new(1, 2, 3).next_u64());
        assert_ne!(a, Stream::new(2, 2, 3).next_u64());
        assert_ne!(a, Stream::new(1, 3, 3).next_u64());
        assert_ne!(a, Stream::new(1, 2, 4).next_u64());
        // Known-answer check of the SplitMix64 output function (Vigna's reference
        // splitmix64.c, seed 0: first output 0xE220A8397B1DCDAF).
        assert_eq!(mix(GAMMA), 0xE220_A839_7B1D_CDAF);
    }
}
