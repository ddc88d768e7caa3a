//! # pmsm-sim
//!
//! Sampled-data simulation of a PMSM position servo, for the controllers of
//! [`pmsm_control`]: the plant (paper eqs. 1–9, [`plant`]), friction ([`friction`]),
//! scheduled events ([`events`]), sensors, the loop ([`run`]), traces ([`trace`]) and
//! metrics ([`metrics`]).
//!
//! Data flows one way: [`SimConfig`] (the scenario schema, read from TOML by the CLI) →
//! [`Simulation::new`] (validated once; errors name the dotted key path) →
//! [`Simulation::run_with_reference`] → a [`Sink`] ([`Trace`], [`MetricsSink`], both, or
//! [`NullSink`]) → [`Metrics`].
//!
//! The controller never sees the plant's true parameters ([`MotorParams`]): it has its own
//! nominal model in its configuration.
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate throughout validation and divergence checks: it is also true
// for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod controller;
pub mod error;
pub mod events;
pub mod friction;
pub mod metrics;
pub mod motor;
pub mod plant;
pub mod rng;
pub mod run;
mod sensors;
pub mod sink;
pub mod trace;

pub use config::{
    CurrentMode, DqCurrent, EncoderSensor, IdealCurrent, Initial, Load, Noise, Output,
    RunawayLimits, Sensors, SimConfig, Timing,
};
pub use controller::{AnyController, ControllerConfig, ControllerLaw};
pub use error::SimError;
pub use events::{Action, Event, Param};
pub use friction::{Friction, StickSlip, Stribeck};
pub use metrics::{EventMetrics, Metrics, MetricsConfig, MetricsSink, StepMetrics};
pub use motor::MotorParams;
pub use plant::{rk4, DqPlant, DqState, PlantParams};
pub use run::{run, ReferenceSource, RunEnd, Simulation};
pub use sink::{NullSink, Row, RunInfo, Sink};
pub use trace::Trace;
