use crate::error::check;
use crate::{ConfigError, ConfigErrorKind, Real};

/// One harmonic of the cogging torque: `amplitude · sin(order · N_c · θ + phase)`.
///
/// # Design notes
///
/// Cogging torque is the reluctance torque between the rotor magnets and the stator teeth
/// with no current; it is periodic in the mechanical angle θ with `N_c = lcm(Q_s, 2P)`
/// periods per revolution (`Q_s` slots, `2P` poles), and is written as a Fourier series of
/// that fundamental (Z. Q. Zhu, D. Howe, "Influence of design parameters on cogging torque
/// in permanent magnet machines", IEEE Trans. Energy Conversion 15(4), 2000, eq. 1;
/// N. Bianchi, S. Bolognani, "Design techniques for reducing the cogging torque in
/// surface-mounted PM motors", IEEE Trans. Ind. Appl. 38(5), 2002, §II):
///
/// ```text
/// T_cog(θ) = Σ_k A_k sin(k N_c θ + φ_k)          N·m, θ mechanical rad
/// ```
///
/// It acts on the rotor beside the electromagnetic torque (`J ω̇ = T_e − Bω − T_L − T_f +
/// T_cog`, eq. 7 with cogging) and, as the derivative of a periodic co-energy, it does no
/// net work over one period: its mean over `2π/N_c` is 0.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CoggingHarmonic<T> {
    /// Harmonic order k (≥ 1) of the fundamental `N_c` per revolution.
    pub order: u32,
    /// Amplitude A_k, N·m (finite).
    pub amplitude: T,
    /// Phase φ_k, rad (finite).
    pub phase: T,
}

impl<T: Real> CoggingHarmonic<T> {
    /// Checks `order ≥ 1`, finite amplitude and phase; errors name `order`, `amplitude`,
    /// `phase`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.order == 0 {
            return Err(ConfigError {
                field: "order",
                value: 0.0,
                kind: ConfigErrorKind::OutOfRange { min: 1.0, max: u32::MAX as f64 },
            });
        }
        check::finite("amplitude", self.amplitude)?;
        check::finite("phase", self.phase)?;
        Ok(())
    }
}

/// Cogging periods per mechanical revolution, `N_c = lcm(slots, 2·pole_pairs)` (Zhu & Howe
/// 2000). `None` if an argument is 0 or the result overflows `u32`.
pub fn cogging_periods(slots: u32, pole_pairs: u32) -> Option<u32> {
    let poles = pole_pairs.checked_mul(2)?;
    if slots == 0 || poles == 0 {
        return None;
    }
    let (mut a, mut b) = (slots, poles);
    while b != 0 {
        (a, b) = (b, a % b);
    }
    (slots / a).checked_mul(poles)
}

/// `T_cog(θ) = Σ_k A_k sin(k N_c θ + φ_k)`, N·m, for `n_c = N_c` periods per revolution
/// and mechanical angle `theta` (rad). See [`CoggingHarmonic`].
#[inline]
pub fn cogging_torque<T: Real>(n_c: T, harmonics: &[CoggingHarmonic<T>], theta: T) -> T {
    let x = n_c * theta;
    harmonics.iter().fold(T::zero(), |acc, h| {
        let k = T::lit(f64::from(h.order));
        acc + h.amplitude * (k * x + h.phase).sin()
    })
}

/// Anticogging table of the drive: the current `i_ac(θ) = −T̂_cog(θ)/K̂_t` (A) added to the
/// q-axis current command, looked up by the measured angle over one cogging period with
/// linear interpolation between `N` points.
///
/// # Design notes
///
/// Cogging compensation by a position-indexed current table (T. M. Jahns, W. L. Soong,
/// "Pulsating torque minimization techniques for permanent magnet AC motor drives — a
/// review", IEEE Trans. Ind. Electron. 43(2), 1996, §IV; H. Studer et al. 1997 for
/// identified tables). Point `i` holds `i_ac` at `θ_i = i·p/N`, `p = 2π/N_c`; a lookup at θ
/// takes `x = frac(θ/p)·N`, `i = ⌊x⌋` and interpolates between points `i` and `i + 1 mod N`
/// (the table is periodic). Two ways to fill it:
///
/// * [`from_harmonics`](Self::from_harmonics): from the motor's cogging harmonics (design
///   data or a fit) and the drive's K̂_t;
/// * [`AnticoggingIdentifier`]: from a slow constant-speed run without compensation. At
///   constant speed `K_t i_q = Bω + T_L + T_f − T_cog(θ)`, so `i_q(θ)` minus its mean is
///   `−T_cog(θ)/K_t`: the bin averages of `i_q` over θ, less their mean, are the table.
///
/// With `N` points and smooth harmonics the interpolation error is at most
/// `(2π k_max/N)²/8` of the largest amplitude (linear interpolation of a sine).
/// A non-finite θ gives 0 A (no compensation), never a bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnticoggingTable<T, const N: usize> {
    /// `N_c/(2π)·N`: table points per rad.
    per_rad: T,
    values: [T; N],
}

impl<T: Real, const N: usize> AnticoggingTable<T, N> {
    /// The table from `n_c` periods per revolution and points `values` (A) at
    /// `θ_i = i·2π/(N_c N)`. Errors name `n_c`, `values` (non-finite point, or `N < 2`).
    pub fn from_values(n_c: u32, values: [T; N]) -> Result<Self, ConfigError> {
        if n_c == 0 {
            return Err(ConfigError {
                field: "n_c",
                value: 0.0,
                kind: ConfigErrorKind::OutOfRange { min: 1.0, max: u32::MAX as f64 },
            });
        }
        if N < 2 {
            return Err(ConfigError {
                field: "values",
                value: N as f64,
                kind: ConfigErrorKind::Inconsistent("the table needs at least 2 points"),
            });
        }
        for v in &values {
            check::finite("values", *v)?;
        }
        let per_rad = T::lit(f64::from(n_c) * N as f64 / core::f64::consts::TAU);
        Ok(Self { per_rad, values })
    }

    /// The table `−T_cog(θ_i)/K̂_t` from `harmonics` ([`cogging_torque`]) with `n_c`
    /// periods per revolution and the drive's torque constant `kt` (N·m/A, > 0). Errors name
    /// `kt`, `n_c`, `harmonics.order`/`amplitude`/`phase`.
    pub fn from_harmonics(
        n_c: u32,
        harmonics: &[CoggingHarmonic<T>],
        kt: T,
    ) -> Result<Self, ConfigError> {
        let kt = check::positive("kt", kt)?;
        for h in harmonics {
            h.validate().map_err(|e| ConfigError {
                field: match e.field {
                    "order" => "harmonics.order",
                    "amplitude" => "harmonics.amplitude",
                    _ => "harmonics.phase",
                },
                ..e
            })?;
        }
        let n = T::lit(f64::from(n_c));
        let step = T::lit(core::f64::consts::TAU / (f64::from(n_c.max(1)) * N as f64));
        let mut values = [T::zero(); N];
        for (i, v) in values.iter_mut().enumerate() {
            *v = -cogging_torque(n, harmonics, T::lit(i as f64) * step) / kt;
        }
        Self::from_values(n_c, values)
    }

    /// The points, A.
    pub fn values(&self) -> &[T; N] {
        &self.values
    }

    /// The compensating current `i_ac(θ)`, A, at the measured mechanical angle `theta`
    /// (rad; any value, wrapped into the period). O(1): one floor, one interpolation.
    #[inline]
    pub fn current(&self, theta: T) -> T {
        let x = theta * self.per_rad;
        if !x.is_finite() {
            return T::zero();
        }
        let n = T::lit(N as f64);
        // x mod N in [0, N): the period index is irrelevant.
        let xm = x - (x / n).floor() * n;
        let i0 = xm.floor();
        let frac = xm - i0;
        let i = i0.to_usize().unwrap_or(0).min(N.saturating_sub(1));
        let j = if i + 1 >= N { 0 } else { i + 1 };
        match (self.values.get(i), self.values.get(j)) {
            (Some(&a), Some(&b)) => a + (b - a) * frac,
            _ => T::zero(),
        }
    }
}

/// Builds an [`AnticoggingTable`] from samples `(θ, i_q)` of a slow constant-speed run
/// without compensation (see the table's notes): bin averages of `i_q` over the cogging
/// period, less their mean. No allocation (`N` sums and counts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnticoggingIdentifier<T, const N: usize> {
    n_c: u32,
    per_rad: T,
    sums: [T; N],
    counts: [u32; N],
}

impl<T: Real, const N: usize> AnticoggingIdentifier<T, N> {
    /// An empty identifier for `n_c` cogging periods per revolution (≥ 1).
    pub fn new(n_c: u32) -> Result<Self, ConfigError> {
        // The table's checks (n_c ≥ 1, N ≥ 2) on a zero table.
        AnticoggingTable::<T, N>::from_values(n_c, [T::zero(); N])?;
        let per_rad = T::lit(f64::from(n_c) * N as f64 / core::f64::consts::TAU);
        Ok(Self { n_c, per_rad, sums: [T::zero(); N], counts: [0; N] })
    }

    /// Adds one sample: measured angle `theta` (rad) and q-axis current `iq` (A). Samples
    /// are binned to the nearest table point; non-finite samples are ignored.
    pub fn add(&mut self, theta: T, iq: T) {
        let x = theta * self.per_rad;
        if !(x.is_finite() && iq.is_finite()) {
            return;
        }
        let n = T::lit(N as f64);
        let xm = x - (x / n).floor() * n;
        let i = (xm + T::lit(0.5)).floor().to_usize().unwrap_or(0) % N;
        if let (Some(s), Some(c)) = (self.sums.get_mut(i), self.counts.get_mut(i)) {
            *s = *s + iq;
            *c = c.saturating_add(1);
        }
    }

    /// The table: bin means less their overall mean. Errors name `samples` if a bin is
    /// empty (the run did not cover the whole period at the table's resolution).
    pub fn finish(&self) -> Result<AnticoggingTable<T, N>, ConfigError> {
        let mut values = [T::zero(); N];
        let mut total = T::zero();
        for ((v, &s), &c) in values.iter_mut().zip(&self.sums).zip(&self.counts) {
            if c == 0 {
                return Err(ConfigError {
                    field: "samples",
                    value: 0.0,
                    kind: ConfigErrorKind::Inconsistent(
                        "a table point has no sample: run longer or slower over a whole cogging period",
                    ),
                });
            }
            *v = s / T::lit(f64::from(c));
            total = total + *v;
        }
        let mean = total / T::lit(N as f64);
        for v in &mut values {
            *v = *v - mean;
        }
        AnticoggingTable::from_values(self.n_c, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    fn harmonics() -> [CoggingHarmonic<f64>; 2] {
        [
            CoggingHarmonic { order: 1, amplitude: 0.05, phase: 0.3 },
            CoggingHarmonic { order: 3, amplitude: 0.02, phase: -1.0 },
        ]
    }

    #[test]
    fn periods_are_lcm_of_slots_and_poles() {
        // 12 slots / 4 poles: lcm = 12; 9 slots / 8 poles: 72; 36 slots / 6 poles: 36.
        assert_eq!(cogging_periods(12, 2), Some(12));
        assert_eq!(cogging_periods(9, 4), Some(72));
        assert_eq!(cogging_periods(36, 3), Some(36));
        assert_eq!(cogging_periods(0, 2), None);
        assert_eq!(cogging_periods(12, 0), None);
        assert_eq!(cogging_periods(u32::MAX, u32::MAX / 2), None);
    }

    #[test]
    fn cogging_torque_averages_to_zero_and_does_no_work_over_a_period() {
        // Mean over one period 2π/N_c (midpoint rule, 10 000 points: exact for the
        // harmonics up to order 9 999) and the work ∫T dθ over it: both 0, while the rms is
        // √(Σ A_k²/2) — the torque is not trivially zero.
        let h = harmonics();
        let n_c = 12.0;
        let period = TAU / n_c;
        let m = 10_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for i in 0..m {
            let th = 0.37 + (i as f64 + 0.5) * period / m as f64;
            let t = cogging_torque(n_c, &h, th);
            sum += t;
            sq += t * t;
        }
        let mean = sum / m as f64;
        let work = sum * period / m as f64;
        assert!(mean.abs() < 1e-15 && work.abs() < 1e-15, "{mean} {work}");
        let rms = (sq / m as f64).sqrt();
        assert!((rms - ((0.05f64.powi(2) + 0.02f64.powi(2)) / 2.0).sqrt()).abs() < 1e-12);
        // Periodic in 2π/N_c, by hand at one point: 0.05 sin(0.3) + 0.02 sin(−1).
        let t0 = 0.05 * 0.3f64.sin() + 0.02 * (-1.0f64).sin();
        assert!((cogging_torque(n_c, &h, 0.0) - t0).abs() < 1e-15);
        assert!((cogging_torque(n_c, &h, 5.0 * period) - t0).abs() < 1e-14);
    }

    #[test]
    fn table_interpolates_minus_t_cog_over_kt() {
        let h = harmonics();
        let kt = 0.6732;
        let t = AnticoggingTable::<f64, 256>::from_harmonics(12, &h, kt).unwrap();
        // Linear interpolation of sin(k·x) with spacing 2π/256 per period: error
        // ≤ Σ A_k (2πk/256)²/8 / K_t.
        let bound = (0.05 * (TAU / 256.0).powi(2) + 0.02 * (3.0 * TAU / 256.0).powi(2)) / 8.0 / kt;
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let th = -7.0 + i as f64 * 1e-3 * PI;
            let want = -cogging_torque(12.0, &h, th) / kt;
            worst = worst.max((t.current(th) - want).abs());
        }
        assert!(worst <= bound * 1.0001 && worst > 0.0, "{worst} vs {bound}");
        // Table points exactly.
        assert!((t.current(0.0) - t.values()[0]).abs() < 1e-15);
        assert_eq!(t.current(f64::NAN), 0.0);
        assert_eq!(t.current(f64::INFINITY), 0.0);
        assert!(t.current(1e12).is_finite());
        let e = AnticoggingTable::<f64, 8>::from_harmonics(12, &h, 0.0).unwrap_err();
        assert_eq!(e.field, "kt");
        let bad = [CoggingHarmonic { order: 0, amplitude: 0.1, phase: 0.0 }];
        let e = AnticoggingTable::<f64, 8>::from_harmonics(12, &bad, 1.0).unwrap_err();
        assert_eq!(e.field, "harmonics.order");
        let bad = [CoggingHarmonic { order: 1, amplitude: f64::NAN, phase: 0.0 }];
        let e = AnticoggingTable::<f64, 8>::from_harmonics(12, &bad, 1.0).unwrap_err();
        assert_eq!(e.field, "harmonics.amplitude");
        assert_eq!(
            AnticoggingTable::<f64, 8>::from_harmonics(0, &h, 1.0).unwrap_err().field,
            "n_c"
        );
        assert_eq!(AnticoggingTable::<f32, 1>::from_values(1, [0.0]).unwrap_err().field, "values");
        // Two points (the smallest table) over one revolution: 0 A at 0, 1 A at π, linear
        // in between and back to 0 A at 2π (periodic).
        let two = AnticoggingTable::<f64, 2>::from_values(1, [0.0, 1.0]).unwrap();
        assert!((two.current(PI / 2.0) - 0.5).abs() < 1e-15);
        assert!((two.current(1.5 * PI) - 0.5).abs() < 1e-15);
        assert!((two.current(-PI / 2.0) - 0.5).abs() < 1e-15);
        let e = AnticoggingTable::<f64, 2>::from_values(1, [0.0, f64::NAN]).unwrap_err();
        assert_eq!(e.field, "values");
    }

    #[test]
    fn identifier_recovers_the_table_from_a_constant_speed_run() {
        // i_q(θ) = 1.5 A (friction and load) − T_cog(θ)/K_t, sampled at constant speed:
        // the identified table equals the model table to the binning error.
        let h = harmonics();
        let kt = 0.6732;
        let model = AnticoggingTable::<f64, 64>::from_harmonics(12, &h, kt).unwrap();
        let mut id = AnticoggingIdentifier::<f64, 64>::new(12).unwrap();
        assert_eq!(id.finish().unwrap_err().field, "samples");
        // Constant speed over exactly two periods (20 000 samples, 2π/12 each): every bin
        // is covered evenly.
        let m = 20_000;
        for k in 0..m {
            let th = 2.0 * (TAU / 12.0) * k as f64 / m as f64;
            id.add(th, 1.5 - cogging_torque(12.0, &h, th) / kt);
        }
        id.add(f64::NAN, 1.0);
        let got = id.finish().unwrap();
        // The same run backwards over θ ∈ [−2 periods, 0) (angles below zero are wrapped
        // into the period too) gives the same table.
        let mut back = AnticoggingIdentifier::<f64, 64>::new(12).unwrap();
        for k in 1..=m {
            let th = -2.0 * (TAU / 12.0) * k as f64 / m as f64;
            back.add(th, 1.5 - cogging_torque(12.0, &h, th) / kt);
        }
        let back = back.finish().unwrap();
        // Each bin averages θ over ±half a point: the mean of sin over a window of width
        // δ = 2πk/64 is sinc(δ/2) times the centre value, an error ≤ A k²δ²/24 per harmonic.
        let bound = (0.05 * (TAU / 64.0).powi(2) + 0.02 * (3.0 * TAU / 64.0).powi(2)) / 24.0 / kt;
        for ((a, b), c) in got.values().iter().zip(model.values()).zip(back.values()) {
            assert!((a - b).abs() <= bound * 1.1 + 1e-12, "{a} {b} {bound}");
            assert!((c - b).abs() <= bound * 1.1 + 1e-12, "{c} {b} {bound}");
        }
    }
}
