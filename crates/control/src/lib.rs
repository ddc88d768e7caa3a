//! # pmsm-control
//!
//! Position controllers for permanent-magnet synchronous motor (PMSM) servo drives, as they
//! would run on the drive: `#![no_std]`, no allocation, no `unsafe`, no panics, bounded
//! time, generic over `f32` and `f64`.
//!
//! Implements the controllers of M. S. Sayed Ahmed, P. Zhang, Y.-J. Wu, *Position Control of
//! Synchronous Motor Drive by Modified Adaptive Two-phase Sliding Mode Controller*,
//! Int. J. Automation and Computing 5(4), 2008, 406–412, plus the baselines and the drive
//! building blocks a real drive needs.
//!
//! **Sign convention:** `e = θ_d − θ` everywhere (see [`PositionController`]).
//!
//! Configuration is immutable and validated once, with the sample period, at construction
//! (`new(config, ts) -> Result<_, ConfigError>`, the error naming the field); dynamic state
//! is separate and `reset()` clears only the state.
//!
//! ## Paper equations → code: sliding-mode family (eqs. 24, 27–29, 35–42)
//!
//! | paper | what | where |
//! |---|---|---|
//! | eq. 38 | sliding surface `s = C e + ė` | [`surface`] |
//! | eq. 39 | equivalent control `u_eq` from the nominal model (Ĵ, B̂, K̂_t, T̂_L) | [`NominalModel::u_eq`], [`EquivalentControl`] |
//! | eq. 35, `\|CB\|` | `K̂_t/Ĵ`, control-to-`ṡ` gain | [`NominalModel::cb`] |
//! | eqs. 24–26, 40 | constant rate `ṡ = −Q sgn(s)`; CVSC `u = u_eq + Q₁ sgn(s)` | [`Switching::Sign`], [`SlidingModeConfig::paper_cvsc`] |
//! | eqs. 27–28 | saturation / boundary layer `sat(s/φ)` | [`Switching::Saturation`], [`sat`] |
//! | eq. 29 | power rate `ṡ = −k\|s\|^α sgn(s)` | [`Switching::PowerRate`] |
//! | eqs. 23, 41 | constant plus proportional; two-phase `u = u_eq + Q₂ sgn(s) + K₂ s` | [`SlidingModeConfig::k`], [`SlidingModeConfig::paper_two_phase`] |
//! | eqs. 35–37, 42 | adaptive two-phase `u = u_eq + Ê sgn(s) + K₃ s`, `dÊ/dt = (1/γ)\|s·CB\|` | [`Switching::Adaptive`], [`AdaptiveConfig`], [`SlidingModeConfig::paper_adaptive`] |
//! | Acary & Brogliato 2010 (not in the paper) | implicit (backward-Euler) sign law `u_sw = Q·proj_[−1,1](ŝ_{k+1}/(Q b̂ h))`, chattering-free | [`Switching::Implicit`] |
//! | ref. \[9\] (Levant 2003) | super-twisting `u = u_eq + k₁\|s\|^½ sgn(s) + v`, `v̇ = k₂ sgn(s)` | [`SuperTwisting`] |
//!
//! One controller type, [`SlidingMode`], covers CVSC, two-phase, boundary-layer, power-rate,
//! adaptive two-phase and implicit VSC.
//! <!-- end of sliding-mode section -->
//!
//! ## Paper equations / external sources → code: baselines and drive blocks
//!
//! | source | what | where |
//! |---|---|---|
//! | §5, Fig. 6 | PID `i_q* = K_P e + K_I ∫e + K_D ė` (200, 10, 10); backward-Euler filtered derivative, derivative on measurement, conditional-integration anti-windup (Åström & Hägglund 2006, §3.5) | [`Pid`], [`PidConfig`], [`DerivativeOn`] |
//! | §5, Fig. 3 | P-position / PI-speed cascade `ω* = K_pθ e`, `i_q* = K_pω(ω*−ω) + K_iω∫(ω*−ω)` (10; 5, 50) | [`Cascade`], [`CascadeConfig`] |
//! | — | PI block shared by the cascade, PID and current loop | [`Pi`], [`PiGains`] |
//! | Krause et al. 2002, §3.3 | amplitude-invariant Clarke / Park and inverses | [`clarke`], [`inverse_clarke`], [`park`], [`inverse_park`] |
//! | eqs. 1–5 | d/q current PI with decoupling `u_d −= ω_e L_q i_q`, `u_q += ω_e(L_d i_d + λ_af)` | [`CurrentLoop`], [`CurrentLoopConfig`] |
//! | Harnefors & Nee 1998 (IMC) | bandwidth rule `K_p = ω_c L`, `K_i = ω_c R` | [`bandwidth_gains`], [`CurrentLoopConfig::with_bandwidth`] |
//! | Holmes & Lipo 2003, §6.4 | voltage vector limit `\|u\| ≤ V_dc/√3`, d-axis priority | [`CurrentLoop::update`] |
//! | — | encoder counter with wrap (`wrapping_sub` + sign extension) | [`Encoder`] |
//! | Lorenz & Van Patten 1991 | 2nd-order tracking PLL `k_p = 2ω_o`, `k_i = ω_o²`; filtered difference | [`VelocityEstimator`], [`VelocityEstimatorConfig`] |
//! | §5, Figs. 3–5; Biagiotti & Melchiorri 2008, §3.2 | step, square, sine, trapezoidal move, planner-shaped square | [`ReferenceGenerator`], [`ReferenceConfig`], [`TrapezoidalMove`] |
//! | Biagiotti & Melchiorri 2008, §3.4 | jerk-limited (double S) move and square | [`SCurveProfile`], [`SCurveLimits`], [`ReferenceConfig::SCurveMove`], [`ReferenceConfig::SCurveSquare`] |
//! | eq. 39's `Ĵ/K̂_t θ̈_d` term | acceleration feed-forward option of PID and cascade (the SMC laws have it in `u_eq`) | [`AccelFeedforward`], [`PidConfig::accel_feedforward`], [`CascadeConfig::accel_feedforward`] |
//! | Armstrong-Hélouvry et al. 1994 (hunting) | position deadband of PID and cascade, integrator holds | [`PidConfig::deadband`], [`CascadeConfig::deadband`] |
//! | Zhu & Howe 2000; Jahns & Soong 1996 | cogging torque `Σ A_k sin(k N_c θ + φ_k)`, `N_c = lcm(slots, 2P)`; anticogging table `−T_cog/K̂_t`, identified or from harmonics | [`cogging_torque`], [`cogging_periods`], [`CoggingHarmonic`], [`AnticoggingTable`], [`AnticoggingIdentifier`] |
//! | ODrive error bits (spirit) | following error, overspeed, stale-measurement watchdog, latched | [`Supervisor`] |
#![no_std]
#![forbid(unsafe_code)]
// The update paths must not panic: these lints are denied in library code (tests may unwrap).
#![cfg_attr(
    not(test),
    deny(
        clippy::panic,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]

#[cfg(test)]
extern crate std;

// One path per item: the modules are private and every public item is re-exported here, so
// `pmsm_control::SlidingMode` is the only name (as in embedded-hal and idsp).

mod cascade;
mod cogging;
mod drive;
mod error;
mod model;
mod pid;
mod real;
mod reference;
mod scurve;
mod signals;
mod smc;
mod state;
mod super_twisting;
mod supervisor;
mod velocity;

pub use cascade::{Cascade, CascadeConfig};
pub use cogging::{
    cogging_periods, cogging_torque, AnticoggingIdentifier, AnticoggingTable, CoggingHarmonic,
};
pub use drive::{
    bandwidth_gains, clarke, inverse_clarke, inverse_park, park, Abc, AlphaBeta, CurrentLoop,
    CurrentLoopConfig, VoltageCommand,
};
pub use error::{ConfigError, ConfigErrorKind, Short};
pub use model::{surface, AccelFeedforward, EquivalentControl, NominalModel};
pub use pid::{DerivativeOn, Pi, PiGains, PiStep, Pid, PidConfig};
pub use real::{clamp_or, sat, sgn, Real};
pub use reference::{
    MoveLimits, ReferenceConfig, ReferenceGenerator, TrapezoidalMove, TrapezoidalProfile,
};
pub use scurve::{SCurveLimits, SCurveProfile};
pub use signals::{
    Command, Dq, Fault, InputBounds, Measurement, OutputLimit, PositionController, Reference,
    Telemetry,
};
pub use smc::{AdaptiveConfig, SlidingMode, SlidingModeConfig, Switching};
pub use state::{StateVisitor, Stateful};
pub use super_twisting::{SuperTwisting, SuperTwistingConfig};
pub use supervisor::{Supervisor, SupervisorConfig};
pub use velocity::{
    Encoder, EncoderConfig, SpeedEstimate, VelocityEstimator, VelocityEstimatorConfig,
};
