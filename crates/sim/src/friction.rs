//! Friction torque models T_f(ω) acting on the rotor (paper eq. 12, corrected per SPEC §1).
//!
//! The paper prints eq. 12 as `[f_c + (f_e − f_c) e^{−(ω/ω_s)²} + Bω] sign(ω)`; the viscous
//! term inside the sign is a typo. Implemented here is the standard Stribeck law
//! (B. Armstrong-Hélouvry, P. Dupont, C. Canudas de Wit, "A survey of models, analysis tools
//! and compensation methods for the control of machines with friction", Automatica 30(7),
//! 1994, eq. 2):
//!
//! ```text
//! T_f(ω) = [f_c + (f_e − f_c) e^{−(ω/ω_s)²}] sgn(ω)        (+ B ω, which is motor.b)
//! ```
//!
//! The viscous part `B ω` is *not* part of these models: it is the motor's `b`
//! ([`crate::MotorParams::b`]), so it is counted once.
//!
//! A bare `sgn(ω)` has no stiction and makes the ODE discontinuous at ω = 0, which a
//! fixed-step integrator turns into a chattering limit cycle. Two remedies are offered:
//! [`Friction::Stribeck`] replaces `sgn(ω)` by `tanh(ω/ε)` (smooth, but it cannot hold a
//! rotor against a torque: it creeps at ω ≈ ε·T/f_e), and [`Friction::StickSlip`] is a
//! Karnopp-type model that really sticks.

use crate::error::{check, SimError};
use serde::{Deserialize, Serialize};

/// The friction model. TOML: `[friction] kind = "none" | "stribeck" | "stick_slip"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Friction {
    /// No friction beyond the motor's viscous `b` (default; the paper's Figs. use B only —
    /// whether they included eq. 12 is not stated, SPEC §1 \[assumed\]).
    #[default]
    None,
    /// Stribeck law with `sgn(ω)` regularised as `tanh(ω/ε)`.
    Stribeck(Stribeck),
    /// Stribeck law outside a small velocity window, stiction inside it (Karnopp).
    StickSlip(StickSlip),
}

/// Regularised Stribeck friction:
/// `T_f = [f_c + (f_e − f_c) e^{−(ω/ω_s)²}] tanh(ω/ε)`.
///
/// `tanh(ω/ε)` reaches 0.76 at |ω| = ε and 0.995 at 3ε. Its slope at 0 is `f_e/ε`
/// (N·m·s/rad), which makes the mechanical ODE stiff: classic RK4 with step h is stable only
/// while `h·f_e/(ε·J) ≲ 2.78`, so [`crate::SimConfig::validate`] rejects an `eps` below
/// `h·f_e/(2.5·J)` (for the Table 1 motor at h = 10 µs: 6.1e-3 rad/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Stribeck {
    /// Coulomb friction f_c, N·m (≥ 0). Default 0.95 N·m (paper §5).
    pub fc: f64,
    /// Static (break-away) friction f_e, N·m (≥ f_c). Default 2 N·m (paper §5).
    pub fe: f64,
    /// Stribeck velocity ω_s, rad/s (> 0). Default 0.1 rad/s (paper §5).
    pub omega_s: f64,
    /// Regularisation velocity ε of `tanh(ω/ε)`, rad/s (> 0). Default 0.01 rad/s.
    pub eps: f64,
}

impl Default for Stribeck {
    fn default() -> Self {
        Self { fc: 0.95, fe: 2.0, omega_s: 0.1, eps: 0.01 }
    }
}

/// Karnopp-type stick–slip friction (D. Karnopp, "Computer simulation of stick-slip
/// friction in mechanical dynamic systems", J. Dyn. Sys. Meas. Control 107(1), 1985).
///
/// Let `T_a = T_e − B ω − T_L` be the net torque on the rotor without friction.
/// * **Slip** (`|ω| ≥ window`): the Stribeck law with the true `sgn(ω)`.
/// * **Stick zone** (`|ω| < window`): if `|T_a| ≤ f_e` the friction balances it exactly
///   (`T_f = T_a`, so ω̇ = 0); otherwise the rotor breaks away with `T_f = f_e sgn(T_a)`.
/// * **Holding** (done by the integrator after every RK4 substep of length h, see
///   [`Friction::stuck`]): if the substep ended with `|ω| < max(window, h·f_e/J)`, or
///   crossed ω = 0, and `|T_a| ≤ f_e` at ω = 0, the speed is set to exactly 0. The rotor is
///   then held and θ does not creep. The widening to `h·f_e/J` (the speed change static
///   friction alone makes in one substep; 0.015 rad/s for Table 1 at h = 10 µs) is needed
///   because an RK4 step whose stages straddle ω = 0 sees the friction's sign flip and can
///   otherwise leave the rotor hovering just outside a narrower window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StickSlip {
    /// Coulomb friction f_c, N·m (≥ 0). Default 0.95 N·m (paper §5).
    pub fc: f64,
    /// Static (break-away) friction f_e, N·m (≥ f_c). Default 2 N·m (paper §5).
    pub fe: f64,
    /// Stribeck velocity ω_s, rad/s (> 0). Default 0.1 rad/s (paper §5).
    pub omega_s: f64,
    /// Half-width of the stick velocity window, rad/s (> 0). Default 1e-3 rad/s. Used by
    /// the `rk4` integrator only: `exact` locates the transitions at ω = 0 instead.
    pub window: f64,
}

impl Default for StickSlip {
    fn default() -> Self {
        Self { fc: 0.95, fe: 2.0, omega_s: 0.1, window: 1e-3 }
    }
}

#[inline(always)]
fn stribeck_level(fc: f64, fe: f64, omega_s: f64, omega: f64) -> f64 {
    let x = omega / omega_s;
    let x2 = x * x;
    // e^{−x²} is exactly 0.0 in f64 for x² ≥ 746 (it underflows below e^{−745.13}), so the
    // level is exactly f_c there: skipping the call gives the same bits, and avoids libm's
    // slow underflow path, which every sample above |ω| ≈ 27 ω_s took (≈ 9 % of
    // `pmsm paper`'s time in a profile). NaN compares false and still goes through exp.
    if x2 >= 746.0 {
        return fc;
    }
    fc + (fe - fc) * (-x2).exp()
}

#[inline(always)]
fn sgn(x: f64) -> f64 {
    pmsm_control::sgn(x)
}

impl Friction {
    /// Friction torque T_f, N·m, opposing the motion, at speed `omega` (rad/s) with the net
    /// non-friction torque `t_applied` = T_e − Bω − T_L (N·m; used by the stick–slip model
    /// only). The rotor equation is `J ω̇ = t_applied − T_f`.
    #[inline(always)]
    pub fn torque(&self, omega: f64, t_applied: f64) -> f64 {
        match self {
            Friction::None => 0.0,
            Friction::Stribeck(f) => {
                stribeck_level(f.fc, f.fe, f.omega_s, omega) * (omega / f.eps).tanh()
            }
            Friction::StickSlip(f) => {
                if omega.abs() >= f.window {
                    stribeck_level(f.fc, f.fe, f.omega_s, omega) * sgn(omega)
                } else if t_applied.abs() <= f.fe {
                    t_applied
                } else {
                    f.fe * sgn(t_applied)
                }
            }
        }
    }

    /// Stick–slip holding rule (see [`StickSlip`]): after a substep of `h` seconds from
    /// speed `omega_old` to `omega_new` with inertia `j`, and the net non-friction torque
    /// `t_applied_at_rest` evaluated at ω = 0, returns true if the rotor is stuck and its
    /// speed must be set to 0. Always false for the other models.
    #[inline(always)]
    pub fn stuck(
        &self,
        omega_old: f64,
        omega_new: f64,
        t_applied_at_rest: f64,
        h: f64,
        j: f64,
    ) -> bool {
        match self {
            Friction::StickSlip(f) => {
                let in_window = omega_new.abs() < f.window.max(h * f.fe / j);
                let crossed = omega_old * omega_new < 0.0;
                (in_window || crossed) && t_applied_at_rest.abs() <= f.fe
            }
            _ => false,
        }
    }

    /// True for the stick–slip model (the integrator applies [`Friction::stuck`]).
    #[inline(always)]
    pub fn is_stick_slip(&self) -> bool {
        matches!(self, Friction::StickSlip(_))
    }

    /// Validates the parameters; `h` is the RK4 substep (s) and `j` the smallest inertia the
    /// run will see (kg·m²), for the stability bound on `eps`.
    pub fn validate(&self, prefix: &str, h: f64, j: f64) -> Result<(), SimError> {
        let p = |f: &str| format!("{prefix}.{f}");
        let common = |fc: f64, fe: f64, omega_s: f64| -> Result<(), SimError> {
            check::non_negative(&p("fc"), fc)?;
            check::non_negative(&p("fe"), fe)?;
            if fe < fc {
                return Err(SimError::invalid(
                    p("fe"),
                    format!("static friction must be >= fc = {fc}, got {fe}"),
                ));
            }
            check::positive(&p("omega_s"), omega_s)?;
            Ok(())
        };
        match self {
            Friction::None => Ok(()),
            Friction::Stribeck(f) => {
                common(f.fc, f.fe, f.omega_s)?;
                check::positive(&p("eps"), f.eps)?;
                let min = h * f.fe / (2.5 * j);
                if f.eps < min {
                    return Err(SimError::invalid(
                        p("eps"),
                        format!(
                            "must be >= {min:.3e} rad/s for RK4 stability with substep {h:e} s and J = {j:e} kg·m² \
                             (h·fe/(eps·J) <= 2.5), got {}",
                            f.eps
                        ),
                    ));
                }
                Ok(())
            }
            Friction::StickSlip(f) => {
                common(f.fc, f.fe, f.omega_s)?;
                check::positive(&p("window"), f.window).map(|_| ())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stribeck_levels_by_hand() {
        let f = Friction::Stribeck(Stribeck::default());
        // Far above ε and ω_s: Coulomb level 0.95 N·m, sign of ω.
        assert!((f.torque(10.0, 0.0) - 0.95).abs() < 1e-9);
        assert!((f.torque(-10.0, 0.0) + 0.95).abs() < 1e-9);
        // At ω = ω_s = 0.1: [0.95 + 1.05 e^{-1}]·tanh(10) = 1.3363·1.0.
        let expect = (0.95 + 1.05 * (-1.0f64).exp()) * (10.0f64).tanh();
        assert!((f.torque(0.1, 0.0) - expect).abs() < 1e-12);
        assert_eq!(f.torque(0.0, 5.0), 0.0);
    }

    #[test]
    fn stick_slip_holds_below_break_away_and_slips_above() {
        let f = Friction::StickSlip(StickSlip::default());
        // At rest with 1.5 N·m applied (< f_e = 2): friction balances it.
        assert_eq!(f.torque(0.0, 1.5), 1.5);
        assert!(f.stuck(1e-2, 5e-4, 1.5, 1e-5, 1.32e-3));
        // 3 N·m applied: breaks away with f_e.
        assert_eq!(f.torque(0.0, 3.0), 2.0);
        assert!(!f.stuck(1e-2, 5e-4, 3.0, 1e-5, 1.32e-3));
        // Within h·f_e/J = 0.0152 rad/s of rest: held; beyond: sliding.
        assert!(f.stuck(0.02, 0.015, 1.0, 1e-5, 1.32e-3));
        assert!(!f.stuck(0.02, 0.016, 1.0, 1e-5, 1.32e-3));
        // Crossing zero in one substep with a small torque: stuck.
        assert!(f.stuck(0.5, -0.4, 0.0, 1e-5, 1.32e-3));
        // Sliding: Coulomb level far from ω_s.
        assert!((f.torque(-5.0, 0.0) + 0.95).abs() < 1e-9);
    }

    #[test]
    fn eps_below_the_rk4_stability_bound_is_rejected() {
        let f = Friction::Stribeck(Stribeck { eps: 1e-3, ..Stribeck::default() });
        let e = f.validate("friction", 1e-5, 1.32e-3).unwrap_err();
        assert_eq!(e.path(), Some("friction.eps"));
        assert!(Friction::Stribeck(Stribeck::default())
            .validate("friction", 1e-5, 1.32e-3)
            .is_ok());
        let f = Friction::StickSlip(StickSlip { fe: 0.5, ..StickSlip::default() });
        assert_eq!(f.validate("friction", 1e-5, 1.32e-3).unwrap_err().path(), Some("friction.fe"));
    }
}
