//! Tiny controllers and helpers written for the tests (independent of the controller core).
#![allow(dead_code)]

use pmsm_control::{Command, Fault, Measurement, PositionController, Reference, Telemetry};
use pmsm_sim::{ControllerConfig, SimConfig};

/// Commands a constant i_q* regardless of the inputs.
pub struct Constant(pub f64);

impl PositionController<f64> for Constant {
    fn update(&mut self, _r: &Reference<f64>, _m: &Measurement<f64>) -> Command<f64> {
        Command { iq_ref: self.0, saturated: false, fault: Fault::NONE }
    }
    fn reset(&mut self) {}
    fn telemetry(&self) -> Telemetry<f64> {
        Telemetry::default()
    }
}

/// i_q* = kp·e + kd·ė, with e = θ_d − θ, ė = θ̇_d − ω.
pub struct Pd {
    pub kp: f64,
    pub kd: f64,
}

impl PositionController<f64> for Pd {
    fn update(&mut self, r: &Reference<f64>, m: &Measurement<f64>) -> Command<f64> {
        let u = self.kp * (r.theta - m.theta) + self.kd * (r.omega - m.omega);
        Command { iq_ref: u, saturated: false, fault: Fault::NONE }
    }
    fn reset(&mut self) {}
    fn telemetry(&self) -> Telemetry<f64> {
        Telemetry::default()
    }
}

/// A constant set-point reference.
pub fn hold(theta: f64) -> impl FnMut(f64) -> Reference<f64> {
    move |_t| Reference::hold(theta)
}

/// A scenario with one (unused by the tiny controllers) controller entry so it validates.
pub fn base() -> SimConfig {
    SimConfig { controllers: vec![ControllerConfig::paper_adaptive()], ..SimConfig::default() }
}
