//! A small, seeded, reproducible random source for sensor noise.
//!
//! Why not the `rand` crates: a scenario file names a `seed`, and the same seed must give
//! the same trace on every machine and with every later version of this project (the one
//! break so far: session 6, 2026-12-18, replaced the Box–Muller normals with the ziggurat
//! below, so noisy traces of earlier versions differ from today's; the uniform stream did not
//! change). `rand`'s
//! `StdRng` explicitly does not promise a stable stream across versions, and its normal
//! sampler lives in a separate crate with its own version churn. A hundred lines of three
//! published, fully specified algorithms make the stream part of this crate's contract:
//!
//! * uniform bits: **xoshiro256++** (D. Blackman, S. Vigna, "Scrambled linear pseudorandom
//!   number generators", ACM TOMS 47(4), 2021), state seeded by **SplitMix64** (G. Steele,
//!   D. Lea, C. Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014), as
//!   its authors recommend;
//! * uniform `f64` in `(0, 1]`: the top 53 bits, `(x >> 11 + 1) · 2⁻⁵³`;
//! * standard normal: the **ziggurat** method (G. Marsaglia, W. W. Tsang, "The Ziggurat
//!   Method for Generating Random Variables", J. Stat. Softw. 5(8), 2000) with 256 layers,
//!   the layer index and the sign taken from other bits of the same 64-bit word as the
//!   abscissa (J. A. Doornik, "An Improved Ziggurat Method to Generate Normal Random
//!   Samples", 2005, which removes the correlation of the original's shared bits), and
//!   Marsaglia's tail method beyond `r` (G. Marsaglia, "Generating a variable from the tail
//!   of the normal distribution", Technometrics 6(1), 1964). It is exact (the layers cover
//!   the density exactly; the rejections make the result N(0, 1) up to the rounding of the
//!   tables), and ≈ 98.8 % of the samples cost one 64-bit word, one multiplication and one
//!   comparison, where Box–Muller (used before 2026-12, session 6) cost a `ln`, a `sincos`
//!   and a `sqrt` per pair: the drive's five noise samples per position step were ≈ 20 %
//!   of a drive environment step.

use std::sync::OnceLock;

/// Layers of the ziggurat (the layer index is 8 bits of the word).
const LAYERS: usize = 256;
/// Right edge `r` of the base layer's rectangle for 256 layers of equal area under
/// `f(x) = exp(−x²/2)` (Marsaglia & Tsang 2000, §2, solved for 256 layers; checked by the
/// test `ziggurat_layers_have_equal_area_and_close_at_the_top`).
const ZIG_R: f64 = 3.654_152_885_361_009;
/// The layers' common area `v = r f(r) + ∫_r^∞ f(x) dx` (the base layer holds the tail).
const ZIG_V: f64 = 4.928_673_233_974_658e-3;
/// 2⁻⁵³.
const EPS53: f64 = 1.0 / (1u64 << 53) as f64;

/// The ziggurat's abscissae `x[0] = v/f(r) > x[1] = r > … > x[255] > x[256] = 0` (from
/// `x[i]·(f(x[i+1]) − f(x[i])) = v`) and `f[i] = f(x[i])`, computed once per process.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

impl std::fmt::Debug for Ziggurat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Ziggurat(256 layers)")
    }
}

/// The tables, built on first use (arithmetic only: the same on every call).
fn ziggurat() -> &'static Ziggurat {
    static TABLES: OnceLock<Ziggurat> = OnceLock::new();
    TABLES.get_or_init(|| {
        let density = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; LAYERS + 1];
        x[0] = ZIG_V / density(ZIG_R);
        x[1] = ZIG_R;
        for i in 1..LAYERS - 1 {
            x[i + 1] = (-2.0 * (ZIG_V / x[i] + density(x[i])).ln()).sqrt();
        }
        x[LAYERS] = 0.0;
        Ziggurat { x, f: x.map(density) }
    })
}

/// xoshiro256++ generator with a ziggurat normal sampler.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    zig: &'static Ziggurat,
}

impl Rng {
    /// A generator whose whole stream is determined by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            // SplitMix64 (Steele, Lea, Flood 2014).
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        let s = [next(), next(), next(), next()];
        Self::from_state(s)
    }

    fn from_state(s: [u64; 4]) -> Self {
        Self { s, zig: ziggurat() }
    }

    /// Next 64 uniform bits (xoshiro256++).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in `(0, 1]` (never 0, so `ln` is finite).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * EPS53
    }

    /// Standard normal N(0, 1) (ziggurat). One word `w`: bits 0–7 pick the layer `i`, bit 8
    /// the sign, bits 11–63 the abscissa `x = u·x[i]` with `u ∈ [0, 1)`; `x < x[i+1]` lies
    /// under the density (accepted at once), otherwise a rejection step decides (the
    /// layer's wedge, or the tail beyond r).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let w = self.next_u64();
        let i = (w & 0xff) as usize;
        let x = (w >> 11) as f64 * EPS53 * self.zig.x[i];
        let z = if x < self.zig.x[i + 1] { x } else { self.normal_edge(i, x) };
        if w & 0x100 != 0 {
            -z
        } else {
            z
        }
    }

    /// The rare part of [`Self::normal`] (≈ 1.2 % of the samples): the magnitude of a
    /// normal whose first try fell at `x` in layer `i` outside the layer below it. Base
    /// layer (`i = 0`): a sample of the tail beyond r (Marsaglia 1964: `a = −ln(u₁)/r`,
    /// `b = −ln(u₂)` until `2b > a²`, then `r + a`). Other layers: `x` is kept if a uniform
    /// height in the layer's band `[f(x[i]), f(x[i+1])]` falls under `f(x)`, else the whole
    /// draw is repeated (Marsaglia & Tsang 2000).
    #[cold]
    #[inline(never)]
    fn normal_edge(&mut self, mut i: usize, mut x: f64) -> f64 {
        loop {
            if i == 0 {
                loop {
                    let a = -self.uniform().ln() / ZIG_R;
                    let b = -self.uniform().ln();
                    if 2.0 * b > a * a {
                        return ZIG_R + a;
                    }
                }
            }
            let (lo, hi) = (self.zig.f[i], self.zig.f[i + 1]);
            if lo + self.uniform() * (hi - lo) < (-0.5 * x * x).exp() {
                return x;
            }
            // A fresh draw of the magnitude (the caller's sign bit is independent of it).
            let w = self.next_u64();
            i = (w & 0xff) as usize;
            x = (w >> 11) as f64 * EPS53 * self.zig.x[i];
            if x < self.zig.x[i + 1] {
                return x;
            }
        }
    }
}

impl pmsm_control::Stateful for Rng {
    /// The four xoshiro256++ words (the ziggurat keeps no state between samples).
    fn visit_state(&mut self, v: &mut dyn pmsm_control::StateVisitor) {
        for w in &mut self.s {
            v.word("rng.s", w, u64::MAX);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_reference_values() {
        // Reference: with state s = [1, 2, 3, 4] the first outputs of xoshiro256++ are
        // 41943041, 58720359, 3588806011781223 (from the published definition, evaluated
        // independently in Python; the first by hand:
        // rotl(1 + 4, 23) + 1 = 5·2^23 + 1 = 41943041).
        let mut r = Rng::from_state([1, 2, 3, 4]);
        assert_eq!(r.next_u64(), 41_943_041);
        assert_eq!(r.next_u64(), 58_720_359);
        assert_eq!(r.next_u64(), 3_588_806_011_781_223);
    }

    #[test]
    fn ziggurat_layers_have_equal_area_and_close_at_the_top() {
        // Independent of the recurrence that built them: every layer i ≥ 1 is the rectangle
        // [0, x[i]] × [f(x[i]), f(x[i+1])] of area v; the base layer is the rectangle
        // [0, r] × [0, f(r)] plus the tail, i.e. x[0]·f(r) = v; and the top layer reaches
        // f(0) = 1 exactly when r and v belong together (the last rectangle computed from r
        // and v ends at height v/x[255] + f(x[255]), which must be 1).
        let z = ziggurat();
        let f = |x: f64| (-0.5 * x * x).exp();
        assert!((z.x[0] * f(ZIG_R) - ZIG_V).abs() < 1e-18);
        for i in 1..LAYERS {
            let area = z.x[i] * (f(z.x[i + 1]) - f(z.x[i]));
            assert!((area - ZIG_V).abs() < 1e-12, "layer {i}: area {area}");
            assert!(z.x[i + 1] < z.x[i]);
        }
        assert!((ZIG_V / z.x[LAYERS - 1] + f(z.x[LAYERS - 1]) - 1.0).abs() < 1e-12);
        // v = r f(r) + ∫_r^∞ exp(−x²/2) dx = r f(r) + √(π/2) erfc(r/√2), the tail from the
        // normal CDF (Abramowitz–Stegun's erfc is accurate to 1.5e-7 absolute, i.e. the tail
        // ≈ 3.2e-4 to 1.9e-7: v to 4e-5 relative).
        let tail = (std::f64::consts::PI / 2.0).sqrt() * erfc(ZIG_R / std::f64::consts::SQRT_2);
        let v = ZIG_R * f(ZIG_R) + tail;
        assert!((v - ZIG_V).abs() < 2e-7, "v = {v} from r, ZIG_V = {ZIG_V}");
    }

    /// erfc(x) by Abramowitz & Stegun, *Handbook of Mathematical Functions* (1964),
    /// eq. 7.1.26 (|error of erf| ≤ 1.5e-7), extended to x < 0 by erfc(−x) = 2 − erfc(x).
    fn erfc(x: f64) -> f64 {
        let a = x.abs();
        let t = 1.0 / (1.0 + 0.327_591_1 * a);
        let poly = t
            * (0.254_829_592
                + t * (-0.284_496_736
                    + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
        let e = poly * (-a * a).exp();
        if x >= 0.0 {
            e
        } else {
            2.0 - e
        }
    }

    /// Kolmogorov–Smirnov D = sup |F_n − F| of a sample, given the model CDF F at its
    /// sorted values.
    fn ks_distance(cdf_at_sorted: impl ExactSizeIterator<Item = f64>) -> f64 {
        let n = cdf_at_sorted.len() as f64;
        cdf_at_sorted.enumerate().fold(0.0, |d: f64, (k, p)| {
            d.max((p - k as f64 / n).abs()).max(((k + 1) as f64 / n - p).abs())
        })
    }

    /// The standard normal CDF Φ(x) = erfc(−x/√2)/2.
    fn phi(x: f64) -> f64 {
        0.5 * erfc(-x / std::f64::consts::SQRT_2)
    }

    #[test]
    fn normal_has_unit_moments() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut m1, mut m2, mut m4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            m1 += z;
            m2 += z * z;
            m4 += z * z * z * z;
        }
        m1 /= n as f64;
        m2 /= n as f64;
        m4 /= n as f64;
        // Standard errors: 1/√n ≈ 0.0022 for the mean, √(2/n) ≈ 0.0032 for the variance,
        // √(96/n) ≈ 0.022 for the fourth moment (3 for a normal).
        assert!(m1.abs() < 0.012, "mean {m1}");
        assert!((m2 - 1.0).abs() < 0.016, "variance {m2}");
        assert!((m4 - 3.0).abs() < 0.11, "fourth moment {m4}");
    }

    #[test]
    fn normal_passes_kolmogorov_smirnov_against_the_normal_cdf() {
        // D = sup |F_n(x) − Φ(x)| of 100,000 samples; at the 1 % level the critical value
        // is 1.628/√n = 0.0051 (Kolmogorov's limit distribution). A ziggurat with a wrong
        // table (e.g. v 1 % off) or a lost sign shifts the CDF by far more than that.
        let mut r = Rng::new(11);
        let n = 100_000;
        let mut z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        z.sort_by(f64::total_cmp);
        let d = ks_distance(z.iter().map(|&x| phi(x)));
        assert!(d < 1.628 / (n as f64).sqrt(), "KS D = {d}");
    }

    #[test]
    fn the_base_layers_tail_is_the_normal_tail_beyond_r() {
        // Marsaglia's 1964 tail method alone (≈ 1 in 8,000 normals take it, too few for the
        // χ² test below): 100,000 draws, Kolmogorov–Smirnov against the normal distribution
        // conditioned on x > r, F(x) = ∫_r^x e^{−t²/2} dt / ∫_r^∞ e^{−t²/2} dt, the integrals
        // by Simpson's rule here (between consecutive sorted samples, and 10 beyond the last).
        // Critical value at 1 %: 1.628/√n = 0.0051; accepting on b > a² instead of 2b > a²
        // gives D ≈ 0.03.
        let mut rng = Rng::new(13);
        let n = 100_000;
        let mut z: Vec<f64> = (0..n).map(|_| rng.normal_edge(0, ZIG_R)).collect();
        z.sort_by(f64::total_cmp);
        assert!(z[0] > ZIG_R, "{}", z[0]);
        let g = |t: f64| (-0.5 * t * t).exp();
        let simpson = |a: f64, b: f64, m: usize| {
            let h = (b - a) / m as f64;
            let inner: f64 =
                (1..m).map(|j| g(a + j as f64 * h) * if j % 2 == 1 { 4.0 } else { 2.0 }).sum();
            h / 3.0 * (g(a) + inner + g(b))
        };
        let (mut acc, mut prev) = (0.0, ZIG_R);
        let cum: Vec<f64> = z
            .iter()
            .map(|&x| {
                acc += simpson(prev, x, 4);
                prev = x;
                acc
            })
            .collect();
        let total = acc + simpson(prev, prev + 10.0, 2000);
        let d = ks_distance(cum.iter().map(|c| c / total));
        assert!(d < 1.628 / (n as f64).sqrt(), "KS D = {d}");
    }

    #[test]
    fn normal_tails_and_wedges_have_the_normal_frequencies() {
        // Pearson's χ² of 1,000,000 samples in 34 bins: (−∞, −4), 32 bins of width 0.25
        // over [−4, 4), [4, ∞), so that the tail beyond r = 3.654 (the base layer's tail
        // algorithm) and the wedges are counted separately; expected counts from Φ (the
        // smallest, beyond ±4, ≈ 32). 33 degrees of freedom: P(χ² > 63.9) = 0.001.
        let mut r = Rng::new(5);
        let n = 1_000_000;
        let mut counts = [0u64; 34];
        for _ in 0..n {
            let z = r.normal();
            let bin = if z < -4.0 {
                0
            } else if z >= 4.0 {
                33
            } else {
                (1 + ((z + 4.0) / 0.25) as usize).min(32)
            };
            counts[bin] += 1;
        }
        let edge = |b: usize| -4.0 + 0.25 * b as f64;
        let mut chi2 = 0.0;
        for (b, &c) in counts.iter().enumerate() {
            let p = match b {
                0 => phi(-4.0),
                33 => 1.0 - phi(4.0),
                _ => phi(edge(b)) - phi(edge(b - 1)),
            };
            let e = p * n as f64;
            chi2 += (c as f64 - e).powi(2) / e;
        }
        assert!(chi2 < 63.9, "chi² = {chi2}, counts {counts:?}");
        // Beyond r: expected 2·(1 − Φ(3.654))·n ≈ 258 (Poisson σ ≈ 16).
        let mut r = Rng::new(6);
        let beyond = (0..n).filter(|_| r.normal().abs() > ZIG_R).count() as f64;
        let expect = 2.0 * (1.0 - phi(ZIG_R)) * n as f64;
        assert!(
            (beyond - expect).abs() < 5.0 * expect.sqrt(),
            "{beyond} beyond r, expected {expect}"
        );
    }

    #[test]
    fn seeds_give_distinct_reproducible_streams() {
        let a: Vec<u64> = {
            let mut r = Rng::new(1);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng::new(1);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let c: Vec<u64> = {
            let mut r = Rng::new(2);
            (0..4).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        let normals = |seed| -> Vec<f64> {
            let mut r = Rng::new(seed);
            (0..1000).map(|_| r.normal()).collect()
        };
        assert_eq!(normals(3), normals(3));
        assert_ne!(normals(3), normals(4));
    }
}
