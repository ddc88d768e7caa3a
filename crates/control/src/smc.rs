use crate::error::check;
use crate::model::{surface, EquivalentControl, NominalModel};
use crate::state::{self, StateVisitor, Stateful};
use crate::{
    clamp_or, sat, sgn, Command, ConfigError, ConfigErrorKind, Fault, InputBounds, Measurement,
    OutputLimit, PositionController, Real, Reference, Telemetry,
};

/// The switching term `u_sw(s)` of `u = u_eq + u_sw(s) + K s`, i.e. the reaching law
/// (paper §3). Gains are currents in A; the resulting reaching rate on `ṡ` is
/// `(K̂_t/Ĵ)` times the current (see [`SlidingMode`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: serde::Serialize",
        deserialize = "T: crate::Real + serde::Deserialize<'de>"
    ))
)]
pub enum Switching<T> {
    /// Constant rate, eqs. 24–26 / 40: `u_sw = q sgn(s)`, i.e. `ṡ = −η sgn(s)` with
    /// `η = (K̂_t/Ĵ) q` rad/s².
    Sign {
        /// Switching current Q, A (≥ 0). Paper: Q₁ = 40 (CVSC), Q₂ = 10 (two-phase).
        q: T,
    },
    /// Saturation with a boundary layer, eqs. 27–28: `u_sw = q sat(s/φ)`.
    Saturation {
        /// Switching current Q outside the layer, A (≥ 0).
        q: T,
        /// Boundary-layer half-width φ, rad/s (> 0), measured on s.
        phi: T,
    },
    /// Power rate, eq. 29: `u_sw = q |s|^α sgn(s)`, i.e. `ṡ = −(K̂_t/Ĵ) q |s|^α sgn(s)`.
    /// Reaches `s = 0` in finite time `|s₀|^(1−α) / ((K̂_t/Ĵ) q (1 − α))`.
    PowerRate {
        /// Gain q, A·(rad/s)^(−α) (≥ 0): the current at |s| = 1 rad/s.
        q: T,
        /// Exponent α, dimensionless, strictly inside (0, 1).
        alpha: T,
    },
    /// Adaptive switching gain Ê, eqs. 35, 36, 42: `u_sw = Ê sgn(s)`.
    Adaptive(AdaptiveConfig<T>),
    /// Implicit (backward-Euler) discretisation of the sign law (Acary & Brogliato 2010;
    /// Acary, Brogliato & Orlov 2012 for the ZOH plant): `u_sw = q·proj_[−1,1](ŝ_{k+1}/(q·b̂·h))`,
    /// a projection instead of `q sgn(s)`, with `ŝ_{k+1}` the surface predicted one sample
    /// ahead without the switching term, `b̂ = K̂_t/Ĵ` and `h = ts(1 + C·ts/2)`. On the
    /// nominal plant it lands exactly on `s = 0` in finite steps and stays there without
    /// chattering; derivation in [`SlidingMode`] (eqs. I1–I6).
    Implicit {
        /// Switching current bound Q, A (≥ 0): `|u_sw| ≤ q`, reached far from the surface
        /// where the law equals `Sign { q }`.
        q: T,
    },
}

/// Adaptation law of the adaptive two-phase controller (eq. 35) and its optional
/// safeguards (all off by default, as in the paper).
///
/// Continuous law, with `|CB| = K̂_t/Ĵ` (1/(A·s²)):
///
/// ```text
/// dÊ/dt = (1/γ) |s| |CB| · [|s| ≥ dead_zone]  −  σ (Ê − Ê₀)          (eq. 35 + σ-modification)
/// ```
///
/// discretised explicitly (forward Euler at the sample period `ts`), using the `s` of the
/// current sample, *after* the output has been computed with the current Ê:
///
/// ```text
/// Ê[k+1] = P( Ê[k] + ts·(1/γ)|s[k]|·K̂_t/Ĵ·[|s[k]| ≥ dead_zone] − ts·σ·(Ê[k] − Ê₀) )
/// ```
///
/// where `P` is the projection (clamp) onto `[e_hat_min, e_hat_max]`. With
/// `freeze_on_saturation`, `Ê[k+1] = Ê[k]` whenever the output of sample k was clipped.
/// If the update would be non-finite, Ê is held and the sample returns
/// [`Command::safe`]`(`[`Fault::NON_FINITE_STATE`]`)`.
///
/// Units: Ê is a current (A); γ is in rad·A⁻²·s⁻² so that dÊ/dt is in A/s. With the paper's
/// values (γ = 2000, |CB| = 510 s⁻¹·A⁻¹·s⁻¹) dÊ/dt ≈ 0.255 A/s per rad/s of |s|.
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
pub struct AdaptiveConfig<T> {
    /// Adaptation gain γ of eq. 35, rad·A⁻²·s⁻² (> 0); larger is slower. Paper: 2000.
    pub gamma: T,
    /// Initial gain Ê(0), A (≥ 0; default 0 **\[assumed\]**, the paper does not say). Also the
    /// value the leakage pulls towards, and what [`PositionController::reset`] restores.
    #[cfg_attr(feature = "serde", serde(default))]
    pub e_hat0: T,
    /// Dead-zone half-width on |s|, rad/s (≥ 0): no adaptation while `|s| < dead_zone`.
    /// `None` = off.
    #[cfg_attr(feature = "serde", serde(default))]
    pub dead_zone: Option<T>,
    /// Leakage (σ-modification) rate σ, 1/s (≥ 0, with `σ·ts ≤ 1`): Ê decays towards
    /// `e_hat0` with time constant 1/σ when not driven. `None` = off.
    #[cfg_attr(feature = "serde", serde(default))]
    pub leakage: Option<T>,
    /// Lower projection bound Ê_min, A (≥ 0, ≤ `e_hat0`). `None` = off.
    #[cfg_attr(feature = "serde", serde(default))]
    pub e_hat_min: Option<T>,
    /// Upper projection bound Ê_max, A (≥ `e_hat0`). `None` = off.
    #[cfg_attr(feature = "serde", serde(default))]
    pub e_hat_max: Option<T>,
    /// Hold Ê (no adaptation, no leakage) in samples whose output was clipped by the limit.
    #[cfg_attr(feature = "serde", serde(default))]
    pub freeze_on_saturation: bool,
}

impl<T: Real> AdaptiveConfig<T> {
    /// The paper's law (eq. 35) with gain `gamma`, Ê(0) = 0 and every safeguard off.
    pub fn new(gamma: T) -> Self {
        Self {
            gamma,
            e_hat0: T::zero(),
            dead_zone: None,
            leakage: None,
            e_hat_min: None,
            e_hat_max: None,
            freeze_on_saturation: false,
        }
    }
}

/// Configuration of [`SlidingMode`]: `u = u_eq + u_sw(s) + K s` with `s = C e + ė`.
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
pub struct SlidingModeConfig<T> {
    /// Surface slope C of eq. 38, 1/s (> 0). Paper: 100.
    pub c: T,
    /// The controller's nominal plant model used by `u_eq` (eq. 39) and `|CB|` (eq. 35).
    #[cfg_attr(feature = "serde", serde(default))]
    pub model: NominalModel<T>,
    /// Switching term / reaching law (eqs. 24–29, 35).
    pub switching: Switching<T>,
    /// Proportional gain K of the `K s` term (eqs. 41, 42), A·s/rad (≥ 0, and
    /// `(K̂_t/Ĵ)·k·ts < 2` so that the sampled proportional term is stable).
    /// Paper: 0 (CVSC), K₂ = 0.5 (two-phase), K₃ = 5 (adaptive two-phase).
    #[cfg_attr(feature = "serde", serde(default))]
    pub k: T,
    /// Output current limit |i_q*| ≤ `limit.max`, A (`∞` = the paper's ideal current source).
    #[cfg_attr(feature = "serde", serde(default = "OutputLimit::unlimited"))]
    pub limit: OutputLimit<T>,
    /// Input sanity bounds; a sample beyond them gives the safe output.
    #[cfg_attr(feature = "serde", serde(default))]
    pub bounds: InputBounds<T>,
}

impl<T: Real> SlidingModeConfig<T> {
    fn paper(switching: Switching<T>, k: f64) -> Self {
        Self {
            c: T::lit(100.0),
            model: NominalModel::default(),
            switching,
            k: T::lit(k),
            limit: OutputLimit::unlimited(),
            bounds: InputBounds::default(),
        }
    }

    /// Conventional VSC, eq. 40 (paper §5): C = 100, `Sign { q: 40 }`, K = 0, Table 1 model,
    /// no current limit.
    pub fn paper_cvsc() -> Self {
        Self::paper(Switching::Sign { q: T::lit(40.0) }, 0.0)
    }

    /// Two-phase VSC, eq. 41 (paper §5): C = 100, `Sign { q: 10 }`, K = 0.5 A·s/rad,
    /// Table 1 model, no current limit.
    pub fn paper_two_phase() -> Self {
        Self::paper(Switching::Sign { q: T::lit(10.0) }, 0.5)
    }

    /// Adaptive two-phase VSC, eq. 42 (paper §5): C = 100, `Adaptive` with γ = 2000,
    /// Ê(0) = 0 and no safeguards, K = 5 A·s/rad, Table 1 model, no current limit.
    pub fn paper_adaptive() -> Self {
        Self::paper(Switching::Adaptive(AdaptiveConfig::new(T::lit(2000.0))), 5.0)
    }
}

/// The switching law with its constants precomputed for the update path.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Law<T> {
    Sign { q: T },
    Saturation { q: T, inv_phi: T },
    PowerRate { q: T, alpha: T },
    Adaptive(Adapt<T>),
    Implicit(Implicit<T>),
}

/// Precomputed constants of the implicit law (eqs. I4–I6 in [`SlidingMode`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Implicit<T> {
    q: T,
    /// `1 − b̂·h·K`, dimensionless: the `K s` term's share of the prediction (eq. I4).
    keep: T,
    /// `C²·ts²/2`, dimensionless: the drift of `s` over a sample caused by `ė` (eq. I3).
    drift: T,
    /// `1/(b̂·h)`, A·s/rad: current that moves `s_{k+1}` by 1 rad/s (eq. I5).
    inv_gain: T,
}

/// Precomputed adaptation constants (see [`AdaptiveConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Adapt<T> {
    /// `ts·|CB|/γ`, Ê increment per rad/s of |s| per sample, A·s/rad.
    rate: T,
    /// `ts·σ`, per sample (0 when off).
    leak: T,
    e_hat0: T,
    /// Dead-zone width, rad/s (0 when off).
    dead_zone: T,
    lo: T,
    hi: T,
    freeze: bool,
}

/// Dynamic state, cleared by `reset`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State<T> {
    /// Adaptive gain Ê for the next sample, A (unused by the fixed laws).
    e_hat: T,
    /// Telemetry of the last healthy sample: s (rad/s), u_eq, u_sw, K·s and Ê used (A).
    s: T,
    u_eq: T,
    u_sw: T,
    u_ks: T,
    e_hat_used: T,
    /// False until the first healthy update after construction/reset.
    valid: bool,
}

/// Sliding-mode position controller: CVSC, two-phase, boundary-layer, power-rate,
/// adaptive two-phase and implicit (chattering-free discrete) VSC as configurations of one
/// type.
///
/// # Design notes
///
/// The sliding-mode position controller of the paper (§§3–5, eqs. 24–29, 35–42): one type,
/// [`SlidingMode`], whose configuration selects the reaching law.
///
/// ```text
/// s    = C e + ė                                   (eq. 38)   rad/s
/// u    = u_eq + u_sw(s) + K s                      (eqs. 22, 40–42)   A
/// u_eq = (Ĵ/K̂_t)[C(θ̇_d − ω) + θ̈_d + (B̂/Ĵ)ω + T̂_L/Ĵ]   (eq. 39, nominal model only)
/// ```
///
/// Since `ṡ = −(K_t/J)(u − u_eq)` for the nominal plant (see [`NominalModel`]), a control
/// term `u_sw` (A) produces the reaching rate `(K̂_t/Ĵ)·u_sw` (rad/s²) on `ṡ`:
///
/// | [`Switching`] | `u_sw` (A) | reaching law on `ṡ` | paper |
/// |---|---|---|---|
/// | `Sign { q }` | `q sgn(s)` | `ṡ = −η sgn(s)`, `η = (K̂_t/Ĵ) q` | eqs. 24–26, 40 |
/// | `Saturation { q, phi }` | `q sat(s/φ)` | `ṡ = −η sat(s/φ)` | eqs. 27–28 |
/// | `PowerRate { q, alpha }` | `q |s|^α sgn(s)` | `ṡ = −(K̂_t/Ĵ) q |s|^α sgn(s)` | eq. 29 |
/// | `Adaptive(..)` | `Ê sgn(s)`, `dÊ/dt = (1/γ)|s|·K̂_t/Ĵ` | `ṡ = −(K̂_t/Ĵ) Ê sgn(s)` | eqs. 35–37, 42 |
/// | `Implicit { q }` | `clamp(ŝ_{k+1}/(b̂ h), −q, q)` | `s_{k+1} ∈ ŝ_{k+1} − b̂ h q Sgn(s_{k+1})` | eqs. I1–I6 below |
///
/// and the proportional term `K s` adds `−(K̂_t/Ĵ) K s` (eq. 23 with `f(s) = s`, the
/// "constant plus proportional rate" law). The paper's three controllers are presets:
/// [`SlidingModeConfig::paper_cvsc`] (eq. 40), [`SlidingModeConfig::paper_two_phase`]
/// (eq. 41), [`SlidingModeConfig::paper_adaptive`] (eq. 42).
///
/// `sgn(0) = 0` ([`crate::sgn`]): exactly on the surface there is no switching term.
///
/// **Sampled implementation.** `update` is called every `ts` seconds; the output is held
/// (zero-order hold) until the next call. With the constant-rate law the sampled loop cannot
/// stay exactly on `s = 0`: after reaching, `|s|` chatters in a band of order `η·ts`
/// (quasi-sliding mode). The boundary layer of width φ removes that chatter when
/// `φ ≥ η·ts`; for thinner layers the linear part has a discrete gain `η·ts/φ > 1` and the
/// band is again of order `η·ts`.
///
/// **Implicit law** ([`Switching::Implicit`]; Acary & Brogliato 2010, *Syst. Control Lett.*
/// 59; Acary, Brogliato & Orlov 2012, *IEEE TAC* 57, for a ZOH-sampled plant; Huber, Acary &
/// Brogliato 2016, *IEEE TCST* 24, for the experiments). Over one sample `[t_k, t_k + ts]`
/// with the output held (ZOH), the nominal plant `Ĵ ω̇ = K̂_t u − T̂_L` (B̂ = 0) and a reference
/// of constant acceleration `θ̈_d` (exact for the trapezoidal planner inside a segment), the
/// error `e = θ_d − θ` has constant `ë = θ̈_d − ω̇`, so eq. 38 gives exactly
///
/// ```text
/// s_{k+1} = s_k + C ė_k ts + ë_k (ts + C ts²/2)                                  (I1)
/// ë_k = −C ė_k − b̂ v_k,   u = u_eq + v,   b̂ = K̂_t/Ĵ = |CB|                       (I2)
/// ```
///
/// ((I2) is `ṡ = −b̂(u − u_eq)` of [`NominalModel`] with eq. 39's `u_eq`). With `h = ts(1 +
/// C ts/2)` (s) and `v = K s_k + u_sw`:
///
/// ```text
/// s_{k+1} = ŝ_{k+1} − b̂ h u_sw                                                   (I3)
/// ŝ_{k+1} = (1 − b̂ h K) s_k − (C² ts²/2) ė_k    (predicted, without u_sw)        (I4)
/// ```
///
/// The explicit law takes `u_sw = Q sgn(s_k)`; the implicit (backward-Euler) law takes
/// `u_sw ∈ Q·Sgn(s_{k+1})` with the set-valued sign `Sgn(0) = [−1, 1]`. Solving (I3) with that
/// inclusion has one solution, in closed form:
///
/// ```text
/// |ŝ_{k+1}| ≤ Q b̂ h:  s_{k+1} = 0,  u_sw = ŝ_{k+1}/(b̂ h)                          (I5)
/// otherwise:         u_sw = Q sgn(ŝ_{k+1}),  |s_{k+1}| = |ŝ_{k+1}| − Q b̂ h
/// u_sw = Q·proj_[−1,1]( ŝ_{k+1} / (Q b̂ h) ) = clamp(ŝ_{k+1}/(b̂ h), −Q, Q)          (I6)
/// ```
///
/// (the second form also holds for Q = 0). Sign convention: the issue writes
/// `u_sw = −Q·proj(ŝ/(Q b̂ ts))` for a plant with `ṡ = +b̂ u`; here `ṡ = −b̂(u − u_eq)`
/// (e = θ_d − θ, more current reduces e), hence the `+`. `h = ts(1 + C ts/2)` is the exact
/// ZOH control-to-`s` gain (`C·Γ` of Acary–Brogliato–Orlov); the first-order value is `ts`
/// (0.5 % apart for the paper's C = 100, ts = 100 µs). Consequences: on the nominal plant
/// the state lands *exactly* on `s = 0` once `|ŝ| ≤ Q b̂ h` and stays there (the switching
/// term is then a continuous function of the state, with no sign switching at rest); a
/// matched disturbance torque `T_L` held over the sample adds `h·T_L/Ĵ` to (I3), so in the
/// sliding phase `|s| = h|T_L|/Ĵ = O(ts·disturbance)` instead of the explicit band
/// `O(ts·b̂ Q)`. B̂ ≠ 0 leaves a residual `O((B̂/Ĵ) ts² |ω̇|)` per sample (eq. I1 treats `B̂ω` as
/// constant over the sample).
#[derive(Clone, Debug)]
pub struct SlidingMode<T> {
    cfg: SlidingModeConfig<T>,
    ts: T,
    ueq: EquivalentControl<T>,
    law: Law<T>,
    state: State<T>,
}

fn inconsistent<T: Real>(field: &'static str, v: T, why: &'static str) -> ConfigError {
    ConfigError { field, value: v.to_f64_lossy(), kind: ConfigErrorKind::Inconsistent(why) }
}

/// Validates the fields shared by the sliding-mode family: `c`, `model`, `limit`, `bounds`.
pub(crate) fn validate_common<T: Real>(
    c: T,
    model: &NominalModel<T>,
    limit: &OutputLimit<T>,
    bounds: &InputBounds<T>,
) -> Result<(), ConfigError> {
    check::positive("c", c)?;
    model.validate()?;
    limit.validate()?;
    bounds.validate()?;
    Ok(())
}

fn build_law<T: Real>(
    sw: &Switching<T>,
    cfg_c: T,
    k: T,
    cb: T,
    ts: T,
) -> Result<Law<T>, ConfigError> {
    Ok(match *sw {
        Switching::Sign { q } => Law::Sign { q: check::non_negative("switching.q", q)? },
        Switching::Saturation { q, phi } => {
            let q = check::non_negative("switching.q", q)?;
            let phi = check::positive("switching.phi", phi)?;
            let inv_phi = T::one() / phi;
            if !inv_phi.is_finite() {
                return Err(inconsistent("switching.phi", phi, "1/phi must be finite"));
            }
            Law::Saturation { q, inv_phi }
        }
        Switching::PowerRate { q, alpha } => {
            let q = check::non_negative("switching.q", q)?;
            let alpha = check::finite("switching.alpha", alpha)?;
            if !(alpha > T::zero() && alpha < T::one()) {
                return Err(ConfigError {
                    field: "switching.alpha",
                    value: alpha.to_f64_lossy(),
                    kind: ConfigErrorKind::OutOfRange { min: 0.0, max: 1.0 },
                });
            }
            Law::PowerRate { q, alpha }
        }
        Switching::Implicit { q } => {
            let q = check::non_negative("switching.q", q)?;
            let c = cfg_c;
            let h = ts * (T::one() + c * ts * T::lit(0.5));
            let gain = cb * h;
            let inv_gain = T::one() / gain;
            let drift = c * c * ts * ts * T::lit(0.5);
            if !(inv_gain.is_finite() && inv_gain > T::zero() && drift.is_finite()) {
                return Err(inconsistent(
                    "c",
                    c,
                    "(K̂t/Ĵ)·ts·(1 + c·ts/2) and c²ts² must be finite",
                ));
            }
            Law::Implicit(Implicit { q, keep: T::one() - gain * k, drift, inv_gain })
        }
        Switching::Adaptive(a) => {
            let gamma = check::positive("switching.gamma", a.gamma)?;
            let rate = ts * cb / gamma;
            if !rate.is_finite() {
                return Err(inconsistent("switching.gamma", gamma, "ts·(K̂t/Ĵ)/gamma overflows"));
            }
            let e_hat0 = check::non_negative("switching.e_hat0", a.e_hat0)?;
            let dead_zone = match a.dead_zone {
                Some(w) => check::non_negative("switching.dead_zone", w)?,
                None => T::zero(),
            };
            let leak = match a.leakage {
                Some(sigma) => {
                    let sigma = check::non_negative("switching.leakage", sigma)?;
                    if sigma * ts > T::one() {
                        return Err(inconsistent(
                            "switching.leakage",
                            sigma,
                            "leakage·ts must be <= 1 (forward-Euler decay must not overshoot)",
                        ));
                    }
                    sigma * ts
                }
                None => T::zero(),
            };
            let lo = match a.e_hat_min {
                Some(v) => check::non_negative("switching.e_hat_min", v)?,
                None => T::neg_infinity(),
            };
            let hi = match a.e_hat_max {
                Some(v) => check::non_negative("switching.e_hat_max", v)?,
                None => T::infinity(),
            };
            if hi < lo {
                return Err(inconsistent("switching.e_hat_max", hi, "must be >= e_hat_min"));
            }
            if e_hat0 < lo || e_hat0 > hi {
                return Err(inconsistent(
                    "switching.e_hat0",
                    e_hat0,
                    "must lie in [e_hat_min, e_hat_max]",
                ));
            }
            Law::Adaptive(Adapt {
                rate,
                leak,
                e_hat0,
                dead_zone,
                lo,
                hi,
                freeze: a.freeze_on_saturation,
            })
        }
    })
}

impl<T: Real> SlidingMode<T> {
    /// Validates `config` with the sample period `ts` (s, in (0, 1]) and builds the
    /// controller. Errors name the field: `"ts"`, `"c"`, `"k"`, `"model.j"`, `"limit.max"`,
    /// `"bounds.speed"`, `"switching.q"`, `"switching.phi"`, `"switching.alpha"`,
    /// `"switching.gamma"`, `"switching.e_hat0"`, `"switching.leakage"`, …
    pub fn new(config: SlidingModeConfig<T>, ts: T) -> Result<Self, ConfigError> {
        let ts = check::sample_period(ts)?;
        validate_common(config.c, &config.model, &config.limit, &config.bounds)?;
        let cb = config.model.cb();
        let k = check::non_negative("k", config.k)?;
        // Sampled `K s` term: s[k+1] ≈ (1 − (K̂t/Ĵ)·K·ts)·s[k]; unstable for a gain ≥ 2.
        if cb * k * ts >= T::lit(2.0) {
            return Err(inconsistent("k", k, "(K̂t/Ĵ)·k·ts must be < 2 (sampled loop unstable)"));
        }
        let law = build_law(&config.switching, config.c, k, cb, ts)?;
        let ueq = EquivalentControl::new(config.c, &config.model);
        let mut ctl = Self { cfg: config, ts, ueq, law, state: State::initial(T::zero()) };
        ctl.reset();
        Ok(ctl)
    }

    /// The validated configuration.
    pub fn config(&self) -> &SlidingModeConfig<T> {
        &self.cfg
    }

    /// The sample period, s.
    pub fn ts(&self) -> T {
        self.ts
    }

    /// Current adaptive gain Ê (the value the next sample will use), A; `None` for the
    /// fixed-gain laws.
    pub fn e_hat(&self) -> Option<T> {
        match self.law {
            Law::Adaptive(_) => Some(self.state.e_hat),
            _ => None,
        }
    }
}

impl<T: Real> State<T> {
    fn initial(e_hat: T) -> Self {
        let z = T::zero();
        Self { e_hat, s: z, u_eq: z, u_sw: z, u_ks: z, e_hat_used: e_hat, valid: false }
    }
}

impl<T: Real> PositionController<T> for SlidingMode<T> {
    /// One sample of eqs. 38–42. Straight-line code (no data-dependent loops).
    ///
    /// A non-finite or out-of-bounds input, or a non-finite intermediate, returns
    /// [`Command::safe`] with the fault bit, leaving state and telemetry untouched.
    #[inline(always)]
    fn update(&mut self, r: &Reference<T>, m: &Measurement<T>) -> Command<T> {
        let fault = self.cfg.bounds.check(r, m);
        if !fault.is_none() {
            return Command::safe(fault);
        }
        let s = surface(self.cfg.c, r, m);
        let u_eq = self.ueq.eval(r, m);
        let e_hat = self.state.e_hat;
        let u_sw = match self.law {
            Law::Sign { q } => q * sgn(s),
            Law::Saturation { q, inv_phi } => q * sat(s * inv_phi),
            // |s|^α is 0 at s = 0 (α > 0), so sgn(0) = 0 is kept.
            Law::PowerRate { q, alpha } => q * s.abs().powf(alpha) * sgn(s),
            Law::Adaptive(_) => e_hat * sgn(s),
            // Eqs. I4, I6 with `ė = θ̇_d − ω`. An overflowed prediction is a fault, not ±q.
            Law::Implicit(i) => {
                let s_hat = i.keep * s - i.drift * (r.omega - m.omega);
                if !s_hat.is_finite() {
                    return Command::safe(Fault::NON_FINITE_STATE);
                }
                // `s_hat` is finite, so the NaN fallback is never taken.
                clamp_or(s_hat * i.inv_gain, -i.q, i.q, T::zero())
            }
        };
        let u_ks = self.cfg.k * s;
        let u = u_eq + u_sw + u_ks;
        if !u.is_finite() {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        let cmd = self.cfg.limit.apply(u);
        if let Law::Adaptive(a) = self.law {
            if !(a.freeze && cmd.saturated) {
                let abs_s = s.abs();
                let drive = if abs_s >= a.dead_zone { a.rate * abs_s } else { T::zero() };
                let next = e_hat + drive - a.leak * (e_hat - a.e_hat0);
                if !next.is_finite() {
                    return Command::safe(Fault::NON_FINITE_STATE);
                }
                // `next` is finite here, so the NaN fallback is never taken.
                self.state.e_hat = clamp_or(next, a.lo, a.hi, e_hat);
            }
        }
        self.state.s = s;
        self.state.u_eq = u_eq;
        self.state.u_sw = u_sw;
        self.state.u_ks = u_ks;
        self.state.e_hat_used = e_hat;
        self.state.valid = true;
        cmd
    }

    /// Clears the state: Ê ← `e_hat0`, telemetry emptied. Configuration is untouched.
    fn reset(&mut self) {
        let e0 = match self.law {
            Law::Adaptive(a) => a.e_hat0,
            _ => T::zero(),
        };
        self.state = State::initial(e0);
    }

    /// `s` (rad/s), `u_eq`, `u_sw` and `u_ks` = K·s (A; their sum is the command before the
    /// limit) of the last healthy sample, and for the adaptive law the
    /// Ê (A) that sample used; all `None` before the first healthy sample.
    fn telemetry(&self) -> Telemetry<T> {
        if !self.state.valid {
            return Telemetry::default();
        }
        Telemetry {
            s: Some(self.state.s),
            e_hat: match self.law {
                Law::Adaptive(_) => Some(self.state.e_hat_used),
                _ => None,
            },
            u_eq: Some(self.state.u_eq),
            u_sw: Some(self.state.u_sw),
            u_ks: Some(self.state.u_ks),
            ..Telemetry::default()
        }
    }
}

impl<T: Real> Stateful for SlidingMode<T> {
    /// Ê, the last sample's s, u_eq, u_sw, K·s and Ê used, and whether one was healthy.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        let st = &mut self.state;
        state::real(v, "e_hat", &mut st.e_hat);
        state::real(v, "s", &mut st.s);
        state::real(v, "u_eq", &mut st.u_eq);
        state::real(v, "u_sw", &mut st.u_sw);
        state::real(v, "u_ks", &mut st.u_ks);
        state::real(v, "e_hat_used", &mut st.e_hat_used);
        v.flag("valid", &mut st.valid);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_match_the_paper() {
        let ts = 1e-4_f64;
        let c = SlidingMode::new(SlidingModeConfig::<f64>::paper_cvsc(), ts).unwrap();
        assert_eq!(c.config().switching, Switching::Sign { q: 40.0 });
        assert_eq!(c.config().k, 0.0);
        let t = SlidingMode::new(SlidingModeConfig::<f64>::paper_two_phase(), ts).unwrap();
        assert_eq!((t.config().switching, t.config().k), (Switching::Sign { q: 10.0 }, 0.5));
        let a = SlidingMode::new(SlidingModeConfig::<f32>::paper_adaptive(), 1e-4).unwrap();
        assert_eq!(a.config().k, 5.0);
        assert_eq!(a.config().c, 100.0);
        assert_eq!(a.e_hat(), Some(0.0));
        assert_eq!(c.e_hat(), None);
    }

    /// An adaptive controller with C = 100, K = 0, the hand model Ĵ = K̂t = 1 (|CB| = 1),
    /// γ = 1 and the given safeguards.
    fn adaptive(a: AdaptiveConfig<f64>, ts: f64) -> Result<SlidingMode<f64>, ConfigError> {
        let model = NominalModel { j: 1.0, b: 0.0, kt: 1.0, tl: 0.0 };
        let cfg = SlidingModeConfig {
            model,
            switching: Switching::Adaptive(a),
            k: 0.0,
            ..SlidingModeConfig::paper_adaptive()
        };
        SlidingMode::new(cfg, ts)
    }

    #[test]
    fn the_boundaries_the_docs_allow_are_accepted_and_behave() {
        // σ·ts = 1 exactly (ts = 0.5, σ = 2) is allowed: the forward-Euler leak then takes Ê
        // to Ê₀ in one sample. With s = 0 (no drive): Ê = 3 → 3 − 1·(3 − 1) = 1 = Ê₀.
        let a = AdaptiveConfig { e_hat0: 1.0, leakage: Some(2.0), ..AdaptiveConfig::new(1.0) };
        let mut c = adaptive(a, 0.5).unwrap();
        c.state.e_hat = 3.0;
        c.update(&Reference::hold(0.0), &Measurement::new(0.0, 0.0));
        assert_eq!(c.e_hat(), Some(1.0));
        let above = AdaptiveConfig { leakage: Some(2.0 + 1e-12), ..a };
        assert_eq!(adaptive(above, 0.5).unwrap_err().field, "switching.leakage");
        // e_hat_min = e_hat_max = e_hat0 is allowed (a fixed gain): Ê stays 2 although
        // |s| = 100·1 = 100 would drive it up by ts·|s|·|CB|/γ = 0.5·100 = 50 per sample.
        let pinned = AdaptiveConfig {
            e_hat0: 2.0,
            e_hat_min: Some(2.0),
            e_hat_max: Some(2.0),
            ..AdaptiveConfig::new(1.0)
        };
        let mut c = adaptive(pinned, 0.5).unwrap();
        for _ in 0..3 {
            let cmd = c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
            // u = u_eq + Ê sgn(s) = 0 + 2 (u_eq = Ĵ/K̂t·C·(θ̇_d − ω) = 0).
            assert_eq!(cmd.iq_ref, 2.0);
            assert_eq!(c.e_hat(), Some(2.0));
        }
        // e_hat0 on either bound of a wider range is allowed, just outside it is not.
        let range = |e0: f64| AdaptiveConfig {
            e_hat0: e0,
            e_hat_min: Some(1.0),
            e_hat_max: Some(4.0),
            ..AdaptiveConfig::new(1.0)
        };
        assert!(adaptive(range(1.0), 0.5).is_ok());
        assert!(adaptive(range(4.0), 0.5).is_ok());
        assert_eq!(adaptive(range(0.5), 0.5).unwrap_err().field, "switching.e_hat0");
        assert_eq!(adaptive(range(4.5), 0.5).unwrap_err().field, "switching.e_hat0");
        // A dead zone exactly |s| still adapts (|s| ≥ dead_zone): |s| = 100 → Ê = 0 + 50.
        let dz = AdaptiveConfig { dead_zone: Some(100.0), ..AdaptiveConfig::new(1.0) };
        let mut c = adaptive(dz, 0.5).unwrap();
        c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
        assert_eq!(c.e_hat(), Some(50.0));
        let dz = AdaptiveConfig { dead_zone: Some(100.0 + 1e-9), ..dz };
        let mut c = adaptive(dz, 0.5).unwrap();
        c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
        assert_eq!(c.e_hat(), Some(0.0));
        // (K̂t/Ĵ)·k·ts just below 2 is allowed, at 2 it is not: |CB| = 1, ts = 0.5, k → 4.
        let k = |k: f64| {
            SlidingMode::new(SlidingModeConfig { k, ..SlidingModeConfig::paper_two_phase() }, 1e-4)
        };
        let cb = NominalModel::<f64>::default().cb();
        assert!(k(1.999 / (cb * 1e-4)).is_ok());
        assert_eq!(k(2.0 / (cb * 1e-4) * (1.0 + 1e-12)).unwrap_err().field, "k");
        // A boundary layer 1/φ that overflows is refused; the smallest normal φ is not.
        let sat = |phi: f64| {
            SlidingMode::new(
                SlidingModeConfig {
                    switching: Switching::Saturation { q: 1.0, phi },
                    ..SlidingModeConfig::paper_two_phase()
                },
                1e-4,
            )
        };
        assert!(sat(f64::MIN_POSITIVE).is_ok());
        assert_eq!(sat(1e-310).unwrap_err().field, "switching.phi"); // 1/1e-310 = ∞
                                                                     // γ so small that ts·|CB|/γ overflows is refused.
        let g = AdaptiveConfig::new(1e-310);
        assert_eq!(adaptive(g, 0.5).unwrap_err().field, "switching.gamma");
    }

    #[test]
    fn errors_name_the_field_with_a_dotted_path() {
        let ts = 1e-4_f64;
        let field =
            |cfg: SlidingModeConfig<f64>, ts: f64| SlidingMode::new(cfg, ts).unwrap_err().field;
        let base = SlidingModeConfig::<f64>::paper_adaptive();
        assert_eq!(field(base, 0.0), "ts");
        assert_eq!(field(SlidingModeConfig { c: -1.0, ..base }, ts), "c");
        assert_eq!(field(SlidingModeConfig { k: f64::NAN, ..base }, ts), "k");
        assert_eq!(field(SlidingModeConfig { k: 40.0, ..base }, ts), "k"); // 510·40·1e-4 = 2.04
        let mut m = base;
        m.model.j = 0.0;
        assert_eq!(field(m, ts), "model.j");
        let mut l = base;
        l.limit.max = 0.0;
        assert_eq!(field(l, ts), "limit.max");
        let mut b = base;
        b.bounds.speed = f64::NAN;
        assert_eq!(field(b, ts), "bounds.speed");
        let sw = |s: Switching<f64>| field(SlidingModeConfig { switching: s, ..base }, ts);
        assert_eq!(sw(Switching::Sign { q: -1.0 }), "switching.q");
        assert_eq!(sw(Switching::Saturation { q: 1.0, phi: 0.0 }), "switching.phi");
        assert_eq!(sw(Switching::PowerRate { q: 1.0, alpha: 1.0 }), "switching.alpha");
        assert_eq!(sw(Switching::PowerRate { q: 1.0, alpha: 0.0 }), "switching.alpha");
        assert_eq!(sw(Switching::Implicit { q: -1.0 }), "switching.q");
        assert_eq!(sw(Switching::Implicit { q: f64::NAN }), "switching.q");
        assert_eq!(sw(Switching::Implicit { q: f64::INFINITY }), "switching.q");
        let ad = |f: fn(&mut AdaptiveConfig<f64>)| {
            let mut a = AdaptiveConfig::new(2000.0);
            f(&mut a);
            sw(Switching::Adaptive(a))
        };
        assert_eq!(ad(|a| a.gamma = 0.0), "switching.gamma");
        assert_eq!(ad(|a| a.e_hat0 = -1.0), "switching.e_hat0");
        assert_eq!(ad(|a| a.dead_zone = Some(-1.0)), "switching.dead_zone");
        assert_eq!(ad(|a| a.leakage = Some(2e4)), "switching.leakage"); // σ·ts = 2 > 1
        assert_eq!(ad(|a| a.e_hat_min = Some(-1.0)), "switching.e_hat_min");
        assert_eq!(
            ad(|a| (a.e_hat_min, a.e_hat_max) = (Some(2.0), Some(1.0))),
            "switching.e_hat_max"
        );
        assert_eq!(ad(|a| (a.e_hat0, a.e_hat_max) = (5.0, Some(1.0))), "switching.e_hat0");
        // Unlimited output is valid (paper mode).
        assert!(SlidingMode::new(base, ts).is_ok());
    }
}
