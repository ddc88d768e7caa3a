//! Motor parameters of the surface PMSM (paper §2, Table 1).

use crate::error::{check, SimError};
use serde::{Deserialize, Serialize};

/// Physical parameters of the PMSM and its mechanical load, as the *plant* has them (the
/// controllers have their own nominal models and never see these).
///
/// | field | symbol | unit | default | source |
/// |---|---|---|---|---|
/// | `r` | R | Ω | 1.47 | Table 1 |
/// | `ld` | L_d | H | 5.33e-3 | Table 1 ("stator inductance", L_d = L_q) |
/// | `lq` | L_q | H | 5.33e-3 | Table 1 |
/// | `lambda_af` | λ_af | Wb | 0.2244 | Table 1 |
/// | `pole_pairs` | P | – | 2 | not in the paper: K_t = 1.5·P·λ_af (eq. 8) with Table 1's K_t = 0.6732 N·m/A gives P = 2 (SPEC §1) |
/// | `j` | J | kg·m² | 1.32e-3 | Table 1 |
/// | `b` | B | N·m·s/rad | 0.093e-3 | Table 1 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorParams {
    /// Stator resistance R, Ω (> 0). Default 1.47 Ω (Table 1).
    pub r: f64,
    /// d-axis inductance L_d, H (> 0). Default 5.33 mH (Table 1).
    pub ld: f64,
    /// q-axis inductance L_q, H (> 0). Default 5.33 mH (Table 1).
    pub lq: f64,
    /// Permanent-magnet flux linkage λ_af, Wb (≥ 0). Default 0.2244 Wb (Table 1).
    pub lambda_af: f64,
    /// Number of pole pairs P (≥ 1); ω_e = P ω_r (eq. 5). Default 2 (from K_t, see above).
    pub pole_pairs: u32,
    /// Rotor + load moment of inertia J, kg·m² (> 0). Default 1.32e-3 kg·m² (Table 1).
    pub j: f64,
    /// Viscous damping B, N·m·s/rad (≥ 0). Default 0.093e-3 N·m·s/rad (Table 1). This is
    /// also the viscous part of the friction law of SPEC §1.
    pub b: f64,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self::table1()
    }
}

impl MotorParams {
    /// The paper's Table 1 motor with P = 2.
    pub fn table1() -> Self {
        Self {
            r: 1.47,
            ld: 5.33e-3,
            lq: 5.33e-3,
            lambda_af: 0.2244,
            pole_pairs: 2,
            j: 1.32e-3,
            b: 0.093e-3,
        }
    }

    /// Torque constant K_t = (3P/2) λ_af, N·m/A (eq. 8 with i_d = 0).
    pub fn kt(&self) -> f64 {
        1.5 * self.pole_pairs as f64 * self.lambda_af
    }

    /// Checks every field; errors are under `prefix` (normally `"motor"`).
    pub fn validate(&self, prefix: &str) -> Result<(), SimError> {
        let p = |f: &str| format!("{prefix}.{f}");
        check::positive(&p("r"), self.r)?;
        check::positive(&p("ld"), self.ld)?;
        check::positive(&p("lq"), self.lq)?;
        check::non_negative(&p("lambda_af"), self.lambda_af)?;
        if self.pole_pairs == 0 {
            return Err(SimError::invalid(p("pole_pairs"), "must be an integer >= 1, got 0"));
        }
        check::positive(&p("j"), self.j)?;
        check::non_negative(&p("b"), self.b)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_torque_constant_matches_the_paper() {
        // Table 1 prints K_t = 0.6732 N·m/A; 1.5 · 2 · 0.2244 = 0.6732.
        let m = MotorParams::table1();
        assert!((m.kt() - 0.6732).abs() < 5e-5, "{}", m.kt());
        assert!(m.validate("motor").is_ok());
    }

    #[test]
    fn validation_names_the_field() {
        let m = MotorParams { j: 0.0, ..MotorParams::table1() };
        assert_eq!(m.validate("motor").unwrap_err().path(), Some("motor.j"));
        let m = MotorParams { pole_pairs: 0, ..MotorParams::table1() };
        assert_eq!(m.validate("motor").unwrap_err().path(), Some("motor.pole_pairs"));
        let m = MotorParams { r: f64::NAN, ..MotorParams::table1() };
        assert_eq!(m.validate("motor").unwrap_err().path(), Some("motor.r"));
    }
}
