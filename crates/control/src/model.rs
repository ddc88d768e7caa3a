use crate::error::check;
use crate::{ConfigError, ConfigErrorKind, Measurement, Real, Reference};

/// The controller's nominal model of the mechanical plant (paper Table 1 by default).
///
/// | field | symbol | unit | default (Table 1) |
/// |---|---|---|---|
/// | `j`  | Ĵ    | kg·m²      | 1.32e-3 |
/// | `b`  | B̂    | N·m·s/rad  | 0.093e-3 |
/// | `kt` | K̂_t  | N·m/A      | 0.6732 |
/// | `tl` | T̂_L  | N·m        | 0 **\[assumed\]**: the load is the unknown disturbance |
///
/// # Design notes
///
/// The sliding-mode controllers' own nominal plant model, the sliding surface (eq. 38) and the
/// equivalent control (eq. 39).
///
/// The controller never sees the plant's true parameters: `u_eq` is computed from the
/// *nominal* values `Ĵ, B̂, K̂_t, T̂_L` held here, and any mismatch is left to the switching
/// term (the paper's uncertainty `r(t)`, eq. 31). Shared by [`SlidingMode`](crate::SlidingMode) and
/// [`SuperTwisting`](crate::SuperTwisting).
///
/// ## Error dynamics used throughout
///
/// With `e = θ_d − θ` and the mechanical model `J ω̇ = K_t u − B ω − T_L` (eqs. 7, 8 with
/// i_q = u), the sliding variable `s = C e + ė` (eq. 38) obeys
///
/// ```text
/// ṡ = C(θ̇_d − ω) + θ̈_d − ω̇ = −(K_t/J) (u − u_eq)     (exact when the model is exact)
/// ```
///
/// so a switching *current* `Q` (A) produces a reaching *rate* `η = (K̂_t/Ĵ) Q` (rad/s²) in
/// `ṡ`. This is the mapping between the reaching laws of §3 (stated on `ṡ`) and the control
/// terms of §5 (stated on `u`), and `|CB| = K̂_t/Ĵ` in eq. 35.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct NominalModel<T> {
    /// Nominal rotor + load inertia Ĵ, kg·m² (must be > 0).
    pub j: T,
    /// Nominal viscous damping B̂, N·m·s/rad (must be ≥ 0).
    pub b: T,
    /// Nominal torque constant K̂_t, N·m/A (must be > 0; eq. 8, `T_e = K_t i_q`).
    pub kt: T,
    /// Nominal (known) load torque T̂_L, N·m (finite; default 0).
    pub tl: T,
}

impl<T: Real> Default for NominalModel<T> {
    /// Paper Table 1: Ĵ = 1.32e-3 kg·m², B̂ = 0.093e-3 N·m·s/rad, K̂_t = 0.6732 N·m/A,
    /// T̂_L = 0 N·m (assumed).
    fn default() -> Self {
        Self { j: T::lit(1.32e-3), b: T::lit(0.093e-3), kt: T::lit(0.6732), tl: T::zero() }
    }
}

impl<T: Real> NominalModel<T> {
    /// Checks every field; errors name the field as `"model.j"`, `"model.b"`, `"model.kt"`,
    /// `"model.tl"` (the path inside the controllers' configs).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive("model.j", self.j)?;
        check::non_negative("model.b", self.b)?;
        check::positive("model.kt", self.kt)?;
        check::finite("model.tl", self.tl)?;
        // The ratios formed in `u_eq` and `|CB|` must stay finite and non-zero.
        let (g, cb) = (self.j / self.kt, self.kt / self.j);
        if !(g > T::zero() && g.is_finite() && cb > T::zero() && cb.is_finite()) {
            return Err(ConfigError {
                field: "model.j",
                value: self.j.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent("Ĵ/K̂t and K̂t/Ĵ must be finite and > 0"),
            });
        }
        Ok(())
    }

    /// Control-to-`ṡ` gain `|CB| = K̂_t/Ĵ`, 1/(A·s²) (eq. 35 with B = (0, −K_t/J)ᵀ, C = (C, 1)).
    /// A switching current Q (A) gives the reaching rate `η = cb()·Q` (rad/s²).
    #[inline]
    pub fn cb(&self) -> T {
        self.kt / self.j
    }

    /// Equivalent control, eq. 39, in A (the q-axis current that keeps `ṡ = 0` for the
    /// nominal plant):
    ///
    /// `u_eq = (Ĵ/K̂_t) [ C(θ̇_d − ω) + θ̈_d + (B̂/Ĵ) ω + T̂_L/Ĵ ]`
    ///
    /// `c` is the surface slope C, 1/s. This is the literal formula; the controllers use
    /// [`EquivalentControl`], the same expression with the divisions done once.
    #[inline]
    pub fn u_eq(&self, c: T, r: &Reference<T>, m: &Measurement<T>) -> T {
        (self.j / self.kt)
            * (c * (r.omega - m.omega) + r.alpha + (self.b / self.j) * m.omega + self.tl / self.j)
    }
}

/// Acceleration feed-forward of the linear baselines ([`Pid`](crate::Pid),
/// [`Cascade`](crate::Cascade)): `i_ff = (Ĵ/K̂_t) θ̈_d`, A, added to their command.
///
/// # Design notes
///
/// With the mechanics `J ω̇ = K_t i_q − B ω − T_L` (eqs. 7–8), the current that makes the
/// rotor follow `θ̈_d` is `(J/K_t) θ̈_d` plus what B and T_L take; the feedback then only has
/// to correct the model error, so the tracking error of a move shrinks (classic
/// feed-forward, e.g. Åström & Murray, *Feedback Systems*, 2nd ed. 2021, §8.5; Lorenz,
/// "motion control with feedforward", and the S-curve planner's smooth θ̈_d). It is the
/// `g·θ̈_d` term of the sliding-mode equivalent control (eq. 39, [`EquivalentControl`]),
/// which [`SlidingMode`](crate::SlidingMode) and [`SuperTwisting`](crate::SuperTwisting)
/// already contain: they have no such option (it would count θ̈_d twice).
/// TOML: `accel_feedforward = { j = 1.32e-3, kt = 0.6732 }`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AccelFeedforward<T> {
    /// Nominal inertia Ĵ, kg·m² (> 0).
    pub j: T,
    /// Nominal torque constant K̂_t, N·m/A (> 0).
    pub kt: T,
}

impl<T: Real> AccelFeedforward<T> {
    /// The gain `Ĵ/K̂_t`, A·s²/rad, for a field named `accel_feedforward` (errors name
    /// `accel_feedforward.j`, `accel_feedforward.kt`; the ratio must be finite).
    pub fn gain(&self) -> Result<T, ConfigError> {
        let j = check::positive("accel_feedforward.j", self.j)?;
        let kt = check::positive("accel_feedforward.kt", self.kt)?;
        let g = j / kt;
        if !(g.is_finite() && g > T::zero()) {
            return Err(ConfigError {
                field: "accel_feedforward.j",
                value: j.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent("Ĵ/K̂t must be finite and > 0"),
            });
        }
        Ok(g)
    }

    /// The gain of an optional feed-forward (0 when `None`).
    pub(crate) fn gain_of(ff: Option<Self>) -> Result<T, ConfigError> {
        ff.map_or(Ok(T::zero()), |f| f.gain())
    }
}

/// The position-error deadband of the linear baselines: `e` if `|e| > band`, else 0.
///
/// Outside the band the error passes unchanged (not shifted by the band), so the loop's
/// gains and its small-signal response away from rest are those without deadband.
#[inline(always)]
pub(crate) fn deadband<T: Real>(e: T, band: T) -> T {
    if e.abs() <= band {
        T::zero()
    } else {
        e
    }
}

/// Sliding variable, eq. 38: `s = C e + ė` with `e = θ_d − θ`, `ė = θ̇_d − ω`; rad/s.
///
/// `c` is the surface slope C, 1/s (paper: C = 100). On `s = 0` the error obeys
/// `ė = −C e`, i.e. decays with time constant 1/C.
#[inline]
pub fn surface<T: Real>(c: T, r: &Reference<T>, m: &Measurement<T>) -> T {
    c * (r.theta - m.theta) + (r.omega - m.omega)
}

/// Eq. 39 with its coefficients precomputed once from a validated [`NominalModel`] and C,
/// for the update path (three multiply-adds, no division).
///
/// `u_eq = a·(θ̇_d − ω) + g·θ̈_d + h·ω + l` with `g = Ĵ/K̂_t` (A·s²/rad), `a = C·g`
/// (A·s/rad), `h = B̂/K̂_t` (A·s/rad), `l = T̂_L/K̂_t` (A) — algebraically identical to eq. 39.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquivalentControl<T> {
    a: T,
    g: T,
    h: T,
    l: T,
}

impl<T: Real> EquivalentControl<T> {
    /// Precomputes eq. 39 for surface slope `c` (1/s) and the (already validated) model.
    pub fn new(c: T, model: &NominalModel<T>) -> Self {
        let g = model.j / model.kt;
        Self { a: c * g, g, h: model.b / model.kt, l: model.tl / model.kt }
    }

    /// `u_eq` in A (eq. 39).
    #[inline(always)]
    pub fn eval(&self, r: &Reference<T>, m: &Measurement<T>) -> T {
        self.a * (r.omega - m.omega) + self.g * r.alpha + self.h * m.omega + self.l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_table_1() {
        let m = NominalModel::<f64>::default();
        assert_eq!((m.j, m.b, m.kt, m.tl), (1.32e-3, 0.093e-3, 0.6732, 0.0));
        // |CB| = 0.6732 / 1.32e-3 = 510 s^-1 (SPEC §2).
        assert!((m.cb() - 510.0).abs() < 1e-9);
    }

    #[test]
    fn surface_and_u_eq_by_hand() {
        // C = 100, θ_d = 1, θ̇_d = 2, θ̈_d = 3, θ = 0.5, ω = 1.5.
        let r = Reference::<f64> { theta: 1.0, omega: 2.0, alpha: 3.0 };
        let m = Measurement::new(0.5, 1.5);
        // s = 100·0.5 + 0.5 = 50.5
        assert!((surface(100.0, &r, &m) - 50.5).abs() < 1e-12);
        // J = 2, B = 0.4, Kt = 0.5, TL = 1:
        // u_eq = (2/0.5)·[100·0.5 + 3 + (0.4/2)·1.5 + 1/2] = 4·[50 + 3 + 0.3 + 0.5] = 215.2
        let model = NominalModel { j: 2.0, b: 0.4, kt: 0.5, tl: 1.0 };
        assert!((model.u_eq(100.0, &r, &m) - 215.2).abs() < 1e-9);
        assert!((EquivalentControl::new(100.0, &model).eval(&r, &m) - 215.2).abs() < 1e-9);
    }

    #[test]
    fn feedforward_gain_and_deadband() {
        let f = AccelFeedforward { j: 2.0_f64, kt: 0.5 };
        assert_eq!(f.gain().unwrap(), 4.0);
        assert_eq!(AccelFeedforward::gain_of(None::<AccelFeedforward<f64>>).unwrap(), 0.0);
        let e = AccelFeedforward { j: 0.0_f64, kt: 0.5 }.gain().unwrap_err();
        assert_eq!(e.field, "accel_feedforward.j");
        let e = AccelFeedforward { j: 1.0_f64, kt: f64::NAN }.gain().unwrap_err();
        assert_eq!(e.field, "accel_feedforward.kt");
        let e = AccelFeedforward { j: 1e30_f32, kt: 1e-30 }.gain().unwrap_err();
        assert_eq!(e.field, "accel_feedforward.j");
        // Ĵ/K̂t underflows to 0 (f32): refused, not a silent "off".
        let e = AccelFeedforward { j: 1e-30_f32, kt: 1e30 }.gain().unwrap_err();
        assert_eq!(e.field, "accel_feedforward.j");
        assert_eq!(deadband(0.01_f64, 0.01), 0.0);
        assert_eq!(deadband(-0.01_f64, 0.01), 0.0);
        assert_eq!(deadband(0.0101_f64, 0.01), 0.0101);
        assert_eq!(deadband(-0.5_f64, 0.0), -0.5);
        assert_eq!(deadband(0.0_f64, 0.0), 0.0);
    }

    #[test]
    fn validation_names_the_field() {
        let ok = NominalModel::<f32>::default();
        assert!(ok.validate().is_ok());
        let bad = |f: fn(&mut NominalModel<f32>)| {
            let mut m = ok;
            f(&mut m);
            m.validate().unwrap_err().field
        };
        assert_eq!(bad(|m| m.j = 0.0), "model.j");
        assert_eq!(bad(|m| m.j = f32::NAN), "model.j");
        assert_eq!(bad(|m| m.b = -1e-6), "model.b");
        assert_eq!(bad(|m| m.kt = -0.5), "model.kt");
        assert_eq!(bad(|m| m.tl = f32::INFINITY), "model.tl");
        assert_eq!(bad(|m| m.j = 1e-45), "model.j"); // K̂t/Ĵ overflows f32
                                                     // Each ratio on its own: Ĵ/K̂t overflows while K̂t/Ĵ = 3.3e-42 is a finite subnormal.
        assert_eq!(bad(|m| (m.j, m.kt) = (3e38, 1e-3)), "model.j");
        // K̂t/Ĵ overflows while Ĵ/K̂t = 1e-40 is a finite subnormal (not a multiple of Ĵ).
        assert_eq!(bad(|m| (m.j, m.kt) = (1e-40, 0.75)), "model.j");
        // Extreme but representable both ways: accepted.
        let mut wide = ok;
        (wide.j, wide.kt) = (1e18, 1e-18);
        assert!(wide.validate().is_ok());
        (wide.j, wide.kt) = (1e-18, 1e18);
        assert!(wide.validate().is_ok());
    }
}
