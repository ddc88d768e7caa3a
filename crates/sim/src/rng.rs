//! A small, seeded, reproducible random source for sensor noise.
//!
//! Why not the `rand` crates: a scenario file names a `seed`, and the same seed must give
//! the same trace on every machine and with every future version of this project. `rand`'s
//! `StdRng` explicitly does not promise a stable stream across versions, and its normal
//! sampler lives in a separate crate with its own version churn. Forty lines of two
//! published, fully specified algorithms make the stream part of this crate's contract:
//!
//! * uniform bits: **xoshiro256++** (D. Blackman, S. Vigna, "Scrambled linear pseudorandom
//!   number generators", ACM TOMS 47(4), 2021), state seeded by **SplitMix64** (G. Steele,
//!   D. Lea, C. Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014), as
//!   its authors recommend;
//! * uniform `f64` in `(0, 1]`: the top 53 bits, `(x >> 11 + 1) · 2⁻⁵³`;
//! * standard normal: the **Box–Muller** transform (G. Box, M. Muller, Ann. Math. Stat.
//!   29(2), 1958): `z₁ = √(−2 ln u₁) cos(2π u₂)`, `z₂ = √(−2 ln u₁) sin(2π u₂)`; the second
//!   value is kept for the next call (a fixed amount of work per pair, no rejection loop).

/// xoshiro256++ generator with a Box–Muller normal sampler.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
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
        Self { s, spare: None }
    }

    /// Next 64 uniform bits (xoshiro256++).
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
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1) (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let phi = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * phi.sin());
        r * phi.cos()
    }
}

impl pmsm_control::Stateful for Rng {
    /// The four xoshiro256++ words and the spare normal of Box–Muller.
    fn visit_state(&mut self, v: &mut dyn pmsm_control::StateVisitor) {
        for w in &mut self.s {
            v.word("rng.s", w, u64::MAX);
        }
        v.optional("rng.spare", &mut self.spare);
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
        let mut r = Rng { s: [1, 2, 3, 4], spare: None };
        assert_eq!(r.next_u64(), 41_943_041);
        assert_eq!(r.next_u64(), 58_720_359);
        assert_eq!(r.next_u64(), 3_588_806_011_781_223);
    }

    #[test]
    fn normal_has_unit_moments() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut m1, mut m2) = (0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            m1 += z;
            m2 += z * z;
        }
        m1 /= n as f64;
        m2 /= n as f64;
        // Standard errors: 1/√n ≈ 0.0022 for the mean, √(2/n) ≈ 0.0032 for the variance.
        assert!(m1.abs() < 0.012, "mean {m1}");
        assert!((m2 - 1.0).abs() < 0.016, "variance {m2}");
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
    }
}
