use crate::error::check;
use crate::model::{surface, EquivalentControl, NominalModel};
use crate::smc::validate_common;
use crate::state::{self, StateVisitor, Stateful};
use crate::{
    clamp_or, sgn, Command, ConfigError, ConfigErrorKind, Fault, InputBounds, Measurement,
    OutputLimit, PositionController, Real, Reference, Telemetry,
};

/// Configuration of [`SuperTwisting`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: serde::Serialize",
        deserialize = "T: crate::Real + serde::Deserialize<'de>"
    ))
)]
pub struct SuperTwistingConfig<T> {
    /// Surface slope C of eq. 38, 1/s (> 0).
    pub c: T,
    /// The controller's nominal plant model used by `u_eq` (eq. 39).
    #[cfg_attr(feature = "serde", serde(default))]
    pub model: NominalModel<T>,
    /// Gain k₁ of the `k₁|s|^½ sgn(s)` term, A·(s/rad)^½ (> 0).
    pub k1: T,
    /// Gain k₂ of the integral term `v̇ = k₂ sgn(s)`, A/s (> 0).
    pub k2: T,
    /// Output current limit |i_q*| ≤ `limit.max`, A (`∞` = ideal current source). Also
    /// bounds |v| (anti-windup).
    #[cfg_attr(feature = "serde", serde(default = "OutputLimit::unlimited"))]
    pub limit: OutputLimit<T>,
    /// Input sanity bounds; a sample beyond them gives the safe output.
    #[cfg_attr(feature = "serde", serde(default))]
    pub bounds: InputBounds<T>,
}

impl<T: Real> SuperTwistingConfig<T> {
    /// Levant's gains for a matched disturbance with rate bound `disturbance_rate`
    /// `|ḋ| ≤ L_d` (A/s): `k₁ = 1.5 √(L_d Ĵ/K̂_t)`, `k₂ = 1.1 L_d` (see [`SuperTwisting`]).
    /// Unlimited output, default input bounds. A non-positive or non-finite `L_d` gives gains
    /// that [`SuperTwisting::new`] rejects (field `"k1"`).
    pub fn levant(c: T, model: NominalModel<T>, disturbance_rate: T) -> Self {
        let k1 = T::lit(1.5) * (disturbance_rate * model.j / model.kt).sqrt();
        let k2 = T::lit(1.1) * disturbance_rate;
        Self { c, model, k1, k2, limit: OutputLimit::unlimited(), bounds: InputBounds::default() }
    }

    /// The comparison preset used beside the paper's controllers: C = 100, Table 1 model,
    /// Levant gains for `L_d = 1000 A/s` **\[assumed\]** (a 3 A load step, the paper's 2 N·m,
    /// is absorbed by `v` in about 3 A / 1100 A/s ≈ 3 ms), i.e. k₁ = 1.5 √(1000/510)
    /// ≈ 2.10 A·(s/rad)^½ and k₂ = 1100 A/s. Unlimited output.
    pub fn paper_comparison() -> Self {
        Self::levant(T::lit(100.0), NominalModel::default(), T::lit(1000.0))
    }
}

/// Dynamic state, cleared by `reset`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State<T> {
    /// Integral term v for the next sample, A.
    v: T,
    /// Telemetry of the last healthy sample.
    s: T,
    u_eq: T,
    /// Switching part k₁|s|^½ sgn(s) + v, A.
    u_sw: T,
    valid: bool,
}

impl<T: Real> State<T> {
    fn initial() -> Self {
        let z = T::zero();
        Self { v: z, s: z, u_eq: z, u_sw: z, valid: false }
    }
}

/// Super-twisting sliding-mode position controller (Levant 2003).
///
/// # Design notes
///
/// Super-twisting sliding-mode position controller (second-order sliding mode; the paper's
/// ref. \[9\] line of work), as the modern comparison for the paper's controllers.
///
/// Source: A. Levant, "Higher-order sliding modes, differentiation and output-feedback
/// control", Int. J. Control 76(9–10), 2003, 924–941 (the super-twisting algorithm, first in
/// A. Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J. Control
/// 58(6), 1993). On the surface of eq. 38, with `u_eq` of eq. 39:
///
/// ```text
/// u = u_eq + k₁ |s|^½ sgn(s) + v,      v̇ = k₂ sgn(s)                    A, A/s
/// ```
///
/// Substituting `ṡ = −(K_t/J)(u − u_eq − d)` (a matched disturbance `d` in A, e.g. a load
/// torque `T_L/K_t`) gives the standard form `ṡ = −λ₁|s|^½ sgn(s) + z`,
/// `ż = −λ₂ sgn(s) + (K_t/J) ḋ`, with `λ₁ = (K_t/J)k₁`, `λ₂ = (K_t/J)k₂`,
/// `z = (K_t/J)(d − v)`: `s` and `ṡ` reach 0 in finite time and `v` converges to `d`,
/// a *continuous* control that rejects the disturbance without chattering.
///
/// **Default gains** ([`SuperTwistingConfig::levant`]): for a disturbance whose rate is
/// bounded, `|ḋ| ≤ L_d` (A/s), the perturbation of `ż` is bounded by `L = (K̂_t/Ĵ) L_d`
/// (rad/s³), and Levant's choice (Levant 1998, "Robust exact differentiation via sliding mode
/// technique", Automatica 34(3), and Levant 2003, §"super-twisting") is `λ₁ = 1.5 √L`,
/// `λ₂ = 1.1 L`. In current units:
///
/// ```text
/// k₁ = 1.5 √(L_d Ĵ/K̂_t)   A·(s/rad)^½        k₂ = 1.1 L_d   A/s
/// ```
///
/// so `v̇` outruns the disturbance rate by 10 % (`k₂ > L_d` is necessary). Sufficient
/// conditions for other gain pairs are given by Lyapunov analysis in J. A. Moreno,
/// M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE TAC 57(4),
/// 2012.
///
/// **Sampled implementation.** Forward Euler at `ts`: `v[k+1] = v[k] + ts·k₂·sgn(s[k])`,
/// after `u[k]` has been computed with `v[k]`; `v` is clamped to `±limit.max` (anti-windup:
/// the integral part alone never asks for more than the drive can give). With sampling, the
/// STA keeps the second-order sliding accuracy `|s| ≤ μ₀ ts²`, `|ṡ| ≤ μ₁ ts` for constants
/// μ₀, μ₁ depending on the gains and L (Levant 1993, 2003), against `|s| = O(ts)` for the
/// first-order laws of [`SlidingMode`](crate::SlidingMode).
#[derive(Clone, Debug)]
pub struct SuperTwisting<T> {
    cfg: SuperTwistingConfig<T>,
    ts: T,
    ueq: EquivalentControl<T>,
    /// `ts·k₂`, A per sample.
    dv: T,
    state: State<T>,
}

impl<T: Real> SuperTwisting<T> {
    /// Validates `config` with the sample period `ts` (s, in (0, 1]). Errors name the field:
    /// `"ts"`, `"c"`, `"k1"`, `"k2"`, `"model.j"`, `"limit.max"`, `"bounds.angle"`, …
    pub fn new(config: SuperTwistingConfig<T>, ts: T) -> Result<Self, ConfigError> {
        let ts = check::sample_period(ts)?;
        validate_common(config.c, &config.model, &config.limit, &config.bounds)?;
        check::positive("k1", config.k1)?;
        let k2 = check::positive("k2", config.k2)?;
        let dv = ts * k2;
        if !dv.is_finite() {
            return Err(ConfigError {
                field: "k2",
                value: k2.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent("ts·k2 overflows"),
            });
        }
        let ueq = EquivalentControl::new(config.c, &config.model);
        Ok(Self { cfg: config, ts, ueq, dv, state: State::initial() })
    }

    /// The validated configuration.
    pub fn config(&self) -> &SuperTwistingConfig<T> {
        &self.cfg
    }

    /// The sample period, s.
    pub fn ts(&self) -> T {
        self.ts
    }

    /// The integral term v the next sample will use, A (converges to the matched
    /// disturbance current).
    pub fn v(&self) -> T {
        self.state.v
    }
}

impl<T: Real> PositionController<T> for SuperTwisting<T> {
    /// One sample: `u = u_eq + k₁|s|^½ sgn(s) + v`, then `v ← clamp(v + ts·k₂·sgn(s))`.
    /// Straight-line code. A non-finite or out-of-bounds input, or a non-finite
    /// intermediate, returns [`Command::safe`] with the fault bit, state untouched.
    #[inline]
    fn update(&mut self, r: &Reference<T>, m: &Measurement<T>) -> Command<T> {
        let fault = self.cfg.bounds.check(r, m);
        if !fault.is_none() {
            return Command::safe(fault);
        }
        let s = surface(self.cfg.c, r, m);
        let u_eq = self.ueq.eval(r, m);
        let sg = sgn(s);
        let v = self.state.v;
        let u_sw = self.cfg.k1 * s.abs().sqrt() * sg + v;
        let u = u_eq + u_sw;
        if !u.is_finite() {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        let next = v + self.dv * sg;
        if !next.is_finite() {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        let max = self.cfg.limit.max;
        self.state.v = clamp_or(next, -max, max, v);
        self.state.s = s;
        self.state.u_eq = u_eq;
        self.state.u_sw = u_sw;
        self.state.valid = true;
        self.cfg.limit.apply(u)
    }

    /// Clears the state: v ← 0, telemetry emptied.
    fn reset(&mut self) {
        self.state = State::initial();
    }

    /// `s` (rad/s), `u_eq` and `u_sw` = k₁|s|^½ sgn(s) + v (A; `u_ks` = 0, super-twisting
    /// has no K·s term) of the last healthy sample (`None` before the first).
    fn telemetry(&self) -> Telemetry<T> {
        if !self.state.valid {
            return Telemetry::default();
        }
        Telemetry {
            s: Some(self.state.s),
            u_eq: Some(self.state.u_eq),
            u_sw: Some(self.state.u_sw),
            u_ks: Some(T::zero()),
            ..Telemetry::default()
        }
    }
}

impl<T: Real> Stateful for SuperTwisting<T> {
    /// The integral term v, the last sample's s, u_eq, u_sw, and whether one was healthy.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        let st = &mut self.state;
        state::real(v, "v", &mut st.v);
        state::real(v, "s", &mut st.s);
        state::real(v, "u_eq", &mut st.u_eq);
        state::real(v, "u_sw", &mut st.u_sw);
        v.flag("valid", &mut st.valid);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levant_gains_by_hand() {
        // L_d = 1000 A/s, Ĵ/K̂t = 1.32e-3/0.6732 = 1.96078e-3 A·s²:
        // k1 = 1.5·sqrt(1.96078) = 1.5·1.40028 = 2.10042, k2 = 1100.
        let c = SuperTwistingConfig::<f64>::paper_comparison();
        assert!((c.k1 - 2.10042).abs() < 1e-4, "{}", c.k1);
        assert!((c.k2 - 1100.0).abs() < 1e-9);
        assert!(SuperTwisting::new(c, 1e-4).is_ok());
    }

    #[test]
    fn errors_name_the_field() {
        let base = SuperTwistingConfig::<f32>::paper_comparison();
        let f = |c: SuperTwistingConfig<f32>| SuperTwisting::new(c, 1e-4).unwrap_err().field;
        assert_eq!(f(SuperTwistingConfig { k1: 0.0, ..base }), "k1");
        assert_eq!(f(SuperTwistingConfig { k2: f32::NAN, ..base }), "k2");
        assert_eq!(f(SuperTwistingConfig { c: 0.0, ..base }), "c");
        assert_eq!(f(SuperTwistingConfig::levant(100.0, NominalModel::default(), -1.0)), "k1");
        assert_eq!(SuperTwisting::new(base, 2.0).unwrap_err().field, "ts");
    }
}
