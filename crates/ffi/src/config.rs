//! C configuration structs, their presets, and their conversion to the control core's
//! configurations. Member names mirror the core's field paths (`switching.gamma`,
//! `limit.max`), so a status's field name is the C member to fix.
//!
//! C cannot be trusted to hold a valid Rust `enum` or `bool`: selectors are `u32` constants
//! (an unknown value is [`PmsmStatus::UnknownKind`]) and flags are `u8` (non-zero = true).

use pmsm_control::{
    AdaptiveConfig, CascadeConfig, CurrentLoopConfig, DerivativeOn, EncoderConfig, InputBounds,
    NominalModel, OutputLimit, PiGains, PidConfig, SlidingModeConfig, SuperTwistingConfig,
    SupervisorConfig, Switching, VelocityEstimatorConfig,
};

use pmsm_control::Real;

use crate::status::{PmsmField, PmsmInitResult, PmsmStatus};

/// A core value in `f32`, rounded to nearest (exact for `f32` itself): how a host `f64`
/// configuration is held by the `f32` firmware.
fn f<T: Real>(x: T) -> f32 {
    x.to_f64_lossy() as f32
}

/// The controller's nominal plant model (eq. 39): Ĵ kg·m², B̂ N·m·s/rad, K̂_t N·m/A, T̂_L N·m.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmModel {
    /// Nominal inertia Ĵ, kg·m² (> 0).
    pub j: f32,
    /// Nominal viscous damping B̂, N·m·s/rad (>= 0).
    pub b: f32,
    /// Nominal torque constant K̂_t, N·m/A (> 0).
    pub kt: f32,
    /// Known load torque T̂_L, N·m.
    pub tl: f32,
}

/// Output current limit |i_q*| <= `max`, A (`INFINITY` = unlimited).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmLimit {
    /// Largest |i_q*|, A (> 0, `INFINITY` allowed).
    pub max: f32,
}

/// Input sanity bounds: a sample beyond them gives 0 A and a fault bit.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmBounds {
    /// Largest |θ|, |θ_d|, rad.
    pub angle: f32,
    /// Largest |ω|, |θ̇_d|, rad/s.
    pub speed: f32,
    /// Largest |θ̈_d|, rad/s².
    pub accel: f32,
    /// Largest |i_d|, |i_q|, A.
    pub current: f32,
}

/// `switching.kind`: constant rate `q sgn(s)` (eqs. 24–26, 40).
pub const PMSM_SWITCHING_SIGN: u32 = 0;
/// `switching.kind`: boundary layer `q sat(s/phi)` (eqs. 27–28).
pub const PMSM_SWITCHING_SATURATION: u32 = 1;
/// `switching.kind`: power rate `q |s|^alpha sgn(s)` (eq. 29).
pub const PMSM_SWITCHING_POWER_RATE: u32 = 2;
/// `switching.kind`: adaptive `Ê sgn(s)`, `dÊ/dt = (1/gamma)|s| K̂t/Ĵ` (eqs. 35–37, 42).
pub const PMSM_SWITCHING_ADAPTIVE: u32 = 3;
/// `switching.kind`: implicit (backward-Euler) sign law `q proj(ŝ_{k+1}/(q b̂ h))`,
/// chattering-free (Acary & Brogliato 2010); reads `q` only.
pub const PMSM_SWITCHING_IMPLICIT: u32 = 4;

/// The switching term (reaching law) of the sliding-mode controller. Only the members of
/// the selected `kind` are read.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmSwitching {
    /// One of `PMSM_SWITCHING_*`.
    pub kind: u32,
    /// Switching current Q, A (sign, saturation, power rate, implicit; >= 0).
    pub q: f32,
    /// Boundary-layer half-width φ, rad/s (saturation; > 0).
    pub phi: f32,
    /// Exponent α in (0, 1) (power rate).
    pub alpha: f32,
    /// Adaptation gain γ (adaptive; > 0). Paper: 2000.
    pub gamma: f32,
    /// Initial gain Ê(0), A (adaptive; >= 0).
    pub e_hat0: f32,
    /// Dead zone on |s|, rad/s (adaptive; 0 = off).
    pub dead_zone: f32,
    /// Leakage σ, 1/s (adaptive; 0 = off).
    pub leakage: f32,
    /// Lower projection bound on Ê, A (adaptive; `-INFINITY` = off).
    pub e_hat_min: f32,
    /// Upper projection bound on Ê, A (adaptive; `INFINITY` = off).
    pub e_hat_max: f32,
    /// Non-zero: hold Ê in samples whose output was clipped (adaptive).
    pub freeze_on_saturation: u8,
}

/// Sliding-mode controller `u = u_eq + u_sw(s) + K s`, `s = C e + ė` (eqs. 38–42).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmSmcConfig {
    /// Surface slope C, 1/s (> 0). Paper: 100.
    pub c: f32,
    /// Nominal model for u_eq (eq. 39).
    pub model: PmsmModel,
    /// Switching term.
    pub switching: PmsmSwitching,
    /// Proportional gain K, A·s/rad (>= 0).
    pub k: f32,
    /// Output limit.
    pub limit: PmsmLimit,
    /// Input bounds.
    pub bounds: PmsmBounds,
}

/// Super-twisting controller `u = u_eq + k1|s|^½ sgn(s) + v`, `v̇ = k2 sgn(s)`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmStwConfig {
    /// Surface slope C, 1/s (> 0).
    pub c: f32,
    /// Nominal model for u_eq (eq. 39).
    pub model: PmsmModel,
    /// Gain k1, A·(s/rad)^½ (> 0).
    pub k1: f32,
    /// Gain k2, A/s (> 0).
    pub k2: f32,
    /// Output limit (also bounds |v|).
    pub limit: PmsmLimit,
    /// Input bounds.
    pub bounds: PmsmBounds,
}

/// `derivative_on`: the error e = θ_d − θ.
pub const PMSM_DERIVATIVE_ON_ERROR: u32 = 0;
/// `derivative_on`: the measurement (−θ); no kick on reference steps.
pub const PMSM_DERIVATIVE_ON_MEASUREMENT: u32 = 1;
/// `derivative_on`: θ̇_d − ω, low-pass filtered.
pub const PMSM_DERIVATIVE_ON_RATE: u32 = 2;

/// PID position controller (paper Fig. 6 baseline).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmPidConfig {
    /// K_P, A/rad (>= 0).
    pub kp: f32,
    /// K_I, A/(rad·s) (>= 0).
    pub ki: f32,
    /// K_D, A·s/rad (>= 0).
    pub kd: f32,
    /// Derivative filter time constant, s (>= 0).
    pub tf: f32,
    /// One of `PMSM_DERIVATIVE_ON_*`.
    pub derivative_on: u32,
    /// Non-zero: conditional-integration anti-windup.
    pub anti_windup: u8,
    /// Output limit.
    pub limit: PmsmLimit,
    /// Input bounds.
    pub bounds: PmsmBounds,
}

/// P-position / PI-speed cascade (paper Fig. 3 baseline).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmCascadeConfig {
    /// K_pθ, 1/s (>= 0).
    pub kp_pos: f32,
    /// K_pω, A/(rad/s) (>= 0).
    pub kp_speed: f32,
    /// K_iω, A/rad (>= 0).
    pub ki_speed: f32,
    /// Non-zero: add θ̇_d to ω*.
    pub speed_feedforward: u8,
    /// Limit on |ω*|, rad/s (> 0, `INFINITY` allowed).
    pub speed_limit: f32,
    /// Non-zero: anti-windup on the speed integrator.
    pub anti_windup: u8,
    /// Output limit.
    pub limit: PmsmLimit,
    /// Input bounds.
    pub bounds: PmsmBounds,
}

/// PI gains: `kp` V/A, `ki` V/(A·s).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmPiGains {
    /// Proportional gain.
    pub kp: f32,
    /// Integral gain.
    pub ki: f32,
}

/// d/q current loop with decoupling and the voltage limit V_dc/√3.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmCurrentConfig {
    /// Stator resistance, Ω (> 0).
    pub r: f32,
    /// L_d, H (> 0).
    pub ld: f32,
    /// L_q, H (> 0).
    pub lq: f32,
    /// λ_af, Wb (>= 0).
    pub lambda_af: f32,
    /// Pole pairs (>= 1).
    pub pole_pairs: u16,
    /// DC-link voltage, V (> 0).
    pub v_dc: f32,
    /// d-axis PI.
    pub d: PmsmPiGains,
    /// q-axis PI.
    pub q: PmsmPiGains,
    /// Non-zero: decoupling feed-forward.
    pub decoupling: u8,
    /// Non-zero: anti-windup.
    pub anti_windup: u8,
    /// Input bounds (`current` and `speed` are used).
    pub bounds: PmsmBounds,
}

/// Incremental encoder with counter wrap.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmEncoderConfig {
    /// Counts per mechanical revolution (>= 1).
    pub counts_per_rev: u32,
    /// Hardware counter width, bits, in [2, 32].
    pub counter_bits: u8,
}

/// `kind`: second-order tracking PLL of bandwidth `bandwidth`.
pub const PMSM_VELOCITY_PLL: u32 = 0;
/// `kind`: backward difference low-passed with time constant `tau`.
pub const PMSM_VELOCITY_FILTERED_DIFFERENCE: u32 = 1;

/// Speed estimator from a position signal.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmVelocityConfig {
    /// One of `PMSM_VELOCITY_*`.
    pub kind: u32,
    /// PLL bandwidth ω_o, rad/s (> 0, ω_o·ts <= 0.5).
    pub bandwidth: f32,
    /// Low-pass time constant, s (>= 0).
    pub tau: f32,
}

/// Latched-fault supervisor.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmSupervisorConfig {
    /// Largest |e|, rad (> 0, `INFINITY` = off).
    pub max_following_error: f32,
    /// Largest |ω|, rad/s (> 0, `INFINITY` = off).
    pub max_speed: f32,
    /// Longest time without a fresh measurement, s (> 0, `INFINITY` = off).
    pub watchdog_timeout: f32,
}

/// A C configuration that converts to a core configuration (selectors checked).
pub trait CConfig: Copy {
    /// The core's configuration.
    type Core;
    /// The conversion; an unknown selector is an error naming it.
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult>;
}

fn flag(x: u8) -> bool {
    x != 0
}

fn unknown(field: PmsmField, v: u32) -> PmsmInitResult {
    PmsmInitResult { value: f64::from(v), ..PmsmInitResult::error(PmsmStatus::UnknownKind, field) }
}

impl<T: Real> From<NominalModel<T>> for PmsmModel {
    fn from(m: NominalModel<T>) -> Self {
        Self { j: f(m.j), b: f(m.b), kt: f(m.kt), tl: f(m.tl) }
    }
}
impl From<PmsmModel> for NominalModel<f32> {
    fn from(m: PmsmModel) -> Self {
        Self { j: m.j, b: m.b, kt: m.kt, tl: m.tl }
    }
}
impl<T: Real> From<OutputLimit<T>> for PmsmLimit {
    fn from(l: OutputLimit<T>) -> Self {
        Self { max: f(l.max) }
    }
}
impl From<PmsmLimit> for OutputLimit<f32> {
    fn from(l: PmsmLimit) -> Self {
        Self { max: l.max }
    }
}
impl<T: Real> From<InputBounds<T>> for PmsmBounds {
    fn from(b: InputBounds<T>) -> Self {
        Self { angle: f(b.angle), speed: f(b.speed), accel: f(b.accel), current: f(b.current) }
    }
}
impl From<PmsmBounds> for InputBounds<f32> {
    fn from(b: PmsmBounds) -> Self {
        Self { angle: b.angle, speed: b.speed, accel: b.accel, current: b.current }
    }
}
impl<T: Real> From<PiGains<T>> for PmsmPiGains {
    fn from(g: PiGains<T>) -> Self {
        Self { kp: f(g.kp), ki: f(g.ki) }
    }
}
impl From<PmsmPiGains> for PiGains<f32> {
    fn from(g: PmsmPiGains) -> Self {
        Self { kp: g.kp, ki: g.ki }
    }
}

impl<T: Real> From<Switching<T>> for PmsmSwitching {
    fn from(s: Switching<T>) -> Self {
        let mut c = PmsmSwitching {
            kind: PMSM_SWITCHING_SIGN,
            q: 0.0,
            phi: 0.0,
            alpha: 0.0,
            gamma: 0.0,
            e_hat0: 0.0,
            dead_zone: 0.0,
            leakage: 0.0,
            e_hat_min: f32::NEG_INFINITY,
            e_hat_max: f32::INFINITY,
            freeze_on_saturation: 0,
        };
        match s {
            Switching::Sign { q } => c.q = f(q),
            Switching::Saturation { q, phi } => {
                (c.kind, c.q, c.phi) = (PMSM_SWITCHING_SATURATION, f(q), f(phi));
            }
            Switching::PowerRate { q, alpha } => {
                (c.kind, c.q, c.alpha) = (PMSM_SWITCHING_POWER_RATE, f(q), f(alpha));
            }
            Switching::Implicit { q } => (c.kind, c.q) = (PMSM_SWITCHING_IMPLICIT, f(q)),
            Switching::Adaptive(a) => {
                c.kind = PMSM_SWITCHING_ADAPTIVE;
                c.gamma = f(a.gamma);
                c.e_hat0 = f(a.e_hat0);
                c.dead_zone = a.dead_zone.map_or(0.0, f);
                c.leakage = a.leakage.map_or(0.0, f);
                c.e_hat_min = a.e_hat_min.map_or(f32::NEG_INFINITY, f);
                c.e_hat_max = a.e_hat_max.map_or(f32::INFINITY, f);
                c.freeze_on_saturation = u8::from(a.freeze_on_saturation);
            }
        }
        c
    }
}

impl PmsmSwitching {
    fn to_core(self) -> Result<Switching<f32>, PmsmInitResult> {
        // "Off" values map to `None`; dead zone 0 and leakage 0 are the core's "off" exactly.
        let off = |v: f32, inf: f32| if v == inf { None } else { Some(v) };
        Ok(match self.kind {
            PMSM_SWITCHING_SIGN => Switching::Sign { q: self.q },
            PMSM_SWITCHING_SATURATION => Switching::Saturation { q: self.q, phi: self.phi },
            PMSM_SWITCHING_POWER_RATE => Switching::PowerRate { q: self.q, alpha: self.alpha },
            PMSM_SWITCHING_IMPLICIT => Switching::Implicit { q: self.q },
            PMSM_SWITCHING_ADAPTIVE => Switching::Adaptive(AdaptiveConfig {
                gamma: self.gamma,
                e_hat0: self.e_hat0,
                dead_zone: Some(self.dead_zone),
                leakage: Some(self.leakage),
                e_hat_min: off(self.e_hat_min, f32::NEG_INFINITY),
                e_hat_max: off(self.e_hat_max, f32::INFINITY),
                freeze_on_saturation: flag(self.freeze_on_saturation),
            }),
            k => return Err(unknown(PmsmField::SwitchingKind, k)),
        })
    }
}

impl<T: Real> From<SlidingModeConfig<T>> for PmsmSmcConfig {
    fn from(c: SlidingModeConfig<T>) -> Self {
        Self {
            c: f(c.c),
            model: c.model.into(),
            switching: c.switching.into(),
            k: f(c.k),
            limit: c.limit.into(),
            bounds: c.bounds.into(),
        }
    }
}

impl CConfig for PmsmSmcConfig {
    type Core = SlidingModeConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(SlidingModeConfig {
            c: self.c,
            model: self.model.into(),
            switching: self.switching.to_core()?,
            k: self.k,
            limit: self.limit.into(),
            bounds: self.bounds.into(),
        })
    }
}

impl<T: Real> From<SuperTwistingConfig<T>> for PmsmStwConfig {
    fn from(c: SuperTwistingConfig<T>) -> Self {
        Self {
            c: f(c.c),
            model: c.model.into(),
            k1: f(c.k1),
            k2: f(c.k2),
            limit: c.limit.into(),
            bounds: c.bounds.into(),
        }
    }
}

impl CConfig for PmsmStwConfig {
    type Core = SuperTwistingConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(SuperTwistingConfig {
            c: self.c,
            model: self.model.into(),
            k1: self.k1,
            k2: self.k2,
            limit: self.limit.into(),
            bounds: self.bounds.into(),
        })
    }
}

impl<T: Real> From<PidConfig<T>> for PmsmPidConfig {
    fn from(c: PidConfig<T>) -> Self {
        Self {
            kp: f(c.kp),
            ki: f(c.ki),
            kd: f(c.kd),
            tf: f(c.tf),
            derivative_on: match c.derivative_on {
                DerivativeOn::Error => PMSM_DERIVATIVE_ON_ERROR,
                DerivativeOn::Measurement => PMSM_DERIVATIVE_ON_MEASUREMENT,
                DerivativeOn::Rate => PMSM_DERIVATIVE_ON_RATE,
            },
            anti_windup: u8::from(c.anti_windup),
            limit: c.limit.into(),
            bounds: c.bounds.into(),
        }
    }
}

impl CConfig for PmsmPidConfig {
    type Core = PidConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        let derivative_on = match self.derivative_on {
            PMSM_DERIVATIVE_ON_ERROR => DerivativeOn::Error,
            PMSM_DERIVATIVE_ON_MEASUREMENT => DerivativeOn::Measurement,
            PMSM_DERIVATIVE_ON_RATE => DerivativeOn::Rate,
            k => return Err(unknown(PmsmField::DerivativeOn, k)),
        };
        Ok(PidConfig {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
            tf: self.tf,
            derivative_on,
            anti_windup: flag(self.anti_windup),
            limit: self.limit.into(),
            bounds: self.bounds.into(),
            // Not in the C struct (its layout is kept): off, as in the paper.
            accel_feedforward: None,
            deadband: 0.0,
        })
    }
}

impl<T: Real> From<CascadeConfig<T>> for PmsmCascadeConfig {
    fn from(c: CascadeConfig<T>) -> Self {
        Self {
            kp_pos: f(c.kp_pos),
            kp_speed: f(c.kp_speed),
            ki_speed: f(c.ki_speed),
            speed_feedforward: u8::from(c.speed_feedforward),
            speed_limit: f(c.speed_limit),
            anti_windup: u8::from(c.anti_windup),
            limit: c.limit.into(),
            bounds: c.bounds.into(),
        }
    }
}

impl CConfig for PmsmCascadeConfig {
    type Core = CascadeConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(CascadeConfig {
            kp_pos: self.kp_pos,
            kp_speed: self.kp_speed,
            ki_speed: self.ki_speed,
            speed_feedforward: flag(self.speed_feedforward),
            speed_limit: self.speed_limit,
            anti_windup: flag(self.anti_windup),
            limit: self.limit.into(),
            bounds: self.bounds.into(),
            // Not in the C struct (its layout is kept): off, as in the paper.
            accel_feedforward: None,
            deadband: 0.0,
        })
    }
}

impl<T: Real> From<CurrentLoopConfig<T>> for PmsmCurrentConfig {
    fn from(c: CurrentLoopConfig<T>) -> Self {
        Self {
            r: f(c.r),
            ld: f(c.ld),
            lq: f(c.lq),
            lambda_af: f(c.lambda_af),
            pole_pairs: c.pole_pairs,
            v_dc: f(c.v_dc),
            d: c.d.into(),
            q: c.q.into(),
            decoupling: u8::from(c.decoupling),
            anti_windup: u8::from(c.anti_windup),
            bounds: c.bounds.into(),
        }
    }
}

impl CConfig for PmsmCurrentConfig {
    type Core = CurrentLoopConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(CurrentLoopConfig {
            r: self.r,
            ld: self.ld,
            lq: self.lq,
            lambda_af: self.lambda_af,
            pole_pairs: self.pole_pairs,
            v_dc: self.v_dc,
            d: self.d.into(),
            q: self.q.into(),
            decoupling: flag(self.decoupling),
            anti_windup: flag(self.anti_windup),
            bounds: self.bounds.into(),
        })
    }
}

impl From<EncoderConfig> for PmsmEncoderConfig {
    fn from(c: EncoderConfig) -> Self {
        Self { counts_per_rev: c.counts_per_rev, counter_bits: c.counter_bits }
    }
}

impl CConfig for PmsmEncoderConfig {
    type Core = EncoderConfig;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(EncoderConfig { counts_per_rev: self.counts_per_rev, counter_bits: self.counter_bits })
    }
}

impl<T: Real> From<VelocityEstimatorConfig<T>> for PmsmVelocityConfig {
    fn from(c: VelocityEstimatorConfig<T>) -> Self {
        match c {
            VelocityEstimatorConfig::Pll { bandwidth } => {
                Self { kind: PMSM_VELOCITY_PLL, bandwidth: f(bandwidth), tau: 0.0 }
            }
            VelocityEstimatorConfig::FilteredDifference { tau } => {
                Self { kind: PMSM_VELOCITY_FILTERED_DIFFERENCE, bandwidth: 0.0, tau: f(tau) }
            }
        }
    }
}

impl CConfig for PmsmVelocityConfig {
    type Core = VelocityEstimatorConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(match self.kind {
            PMSM_VELOCITY_PLL => VelocityEstimatorConfig::Pll { bandwidth: self.bandwidth },
            PMSM_VELOCITY_FILTERED_DIFFERENCE => {
                VelocityEstimatorConfig::FilteredDifference { tau: self.tau }
            }
            k => return Err(unknown(PmsmField::Kind, k)),
        })
    }
}

impl<T: Real> From<SupervisorConfig<T>> for PmsmSupervisorConfig {
    fn from(c: SupervisorConfig<T>) -> Self {
        Self {
            max_following_error: f(c.max_following_error),
            max_speed: f(c.max_speed),
            watchdog_timeout: f(c.watchdog_timeout),
        }
    }
}

impl CConfig for PmsmSupervisorConfig {
    type Core = SupervisorConfig<f32>;
    fn to_core(&self) -> Result<Self::Core, PmsmInitResult> {
        Ok(SupervisorConfig {
            max_following_error: self.max_following_error,
            max_speed: self.max_speed,
            watchdog_timeout: self.watchdog_timeout,
        })
    }
}
