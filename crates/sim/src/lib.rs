//! # pmsm-sim
//!
//! Sampled-data simulation of a PMSM position servo, for the controllers of
//! [`pmsm_control`]: the plant (paper eqs. 1–9, [`plant`]), friction ([`friction`]),
//! scheduled events ([`events`]), sensors, the loop ([`mod@run`]), traces ([`trace`]) and
//! metrics ([`metrics`]).
//!
//! Data flows one way: [`SimConfig`] (the scenario schema, read from TOML by the CLI) →
//! [`Simulation::new`] (validated once; errors name the dotted key path) →
//! [`Simulation::run_with_reference`] (a loop of [`Stepper::step`]) → a [`Sink`] ([`Trace`], [`MetricsSink`], both, or
//! [`NullSink`]) → [`Metrics`].
//!
//! The controller never sees the plant's true parameters ([`MotorParams`]): it has its own
//! nominal model in its configuration.
//!
//! ## Modes
//!
//! * **Cogging and anticogging** (`[cogging]`, `[anticogging]`, off by default): the
//!   motor's cogging torque in the mechanical equation and the drive's compensation table.
//! * **Paper mode** (`current.kind = "ideal"`, default): the paper's §5 simulation, an ideal
//!   current source `i_q = i_q*`, `T_e = K_t i_q`, plant state (θ, ω).
//! * **Drive mode** (`current.kind = "dq"`): the dq electrical dynamics (eqs. 1–2) driven by
//!   the controller core's current loop at an integer multiple of the position rate, an
//!   average-value inverter (|u| ≤ V_dc/√3, no PWM ripple), optional one-sample
//!   computation delay and current limit; encoder + speed estimator and seeded noise.
//!
//! Open-loop use of the dq plant ("apply u_d, u_q for dt", e.g. for peer comparisons):
//! [`DqPlant::apply`].
//!
//! ## Example
//!
//! ```
//! use pmsm_sim::{SimConfig, Simulation};
//! // An empty scenario is the paper's Fig. 3 setting without events; add a controller.
//! let cfg: SimConfig = toml::from_str(r#"
//!     [timing]
//!     duration = 0.5
//!     [[controllers]]
//!     kind = "sliding_mode"
//!     name = "adaptive"
//!     c = 100.0
//!     k = 5.0
//!     switching = { kind = "adaptive", gamma = 2000.0 }
//!     [[events]]
//!     time = 0.25
//!     action = { kind = "set", param = "load_torque", value = 2.0 }
//! "#).unwrap();
//! let sim = Simulation::new(cfg).unwrap();
//! let (trace, metrics) = sim.run_trace(0).unwrap();
//! assert_eq!(trace.len(), 5000);
//! assert!(metrics.steps[0].settling_time.unwrap() < 0.1);
//! ```
//!
//! ## The scenario schema (every table and key, with defaults)
//!
//! Every key is optional; unknown keys are rejected; enums are tagged by `kind`.
//!
//! ```toml
#![doc = include_str!("../examples/full_scenario.toml")]
//! ```
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate throughout validation and divergence checks: it is also true
// for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod columns;
pub mod config;
pub mod controller;
pub mod error;
pub mod events;
pub mod faults;
pub mod friction;
pub mod metrics;
pub mod motor;
pub mod piecewise;
pub mod plant;
mod results;
pub mod rng;
pub mod run;
mod sensors;
pub mod sink;
pub mod snapshot;
pub mod stepper;
pub mod trace;

pub use columns::{Column, ColumnValues, Columns};
pub use config::{
    Anticogging, Cogging, CurrentMode, DqCurrent, EncoderSensor, IdealCurrent, Initial, Integrator,
    Load, Noise, Output, RunawayLimits, Sensors, SimConfig, Timing, ANTICOGGING_POINTS,
};
pub use controller::{file_stem, AnyController, ControllerConfig, ControllerLaw};
pub use error::SimError;
pub use events::{Action, Event, Param};
pub use faults::{DelayFault, DropFault, SensorFault, Window};
pub use friction::{Friction, StickSlip, Stribeck};
pub use metrics::{EventMetrics, Metrics, MetricsConfig, MetricsSink, StepMetrics};
pub use motor::MotorParams;
pub use plant::{rk4, CoggingModel, DqExp, DqPlant, DqState, PlantParams, Zoh, DQ_EXP_ORDER};
pub use results::{ControllerRun, ScenarioRun};
pub use run::{run, ReferenceSource, RunEnd, Simulation};
pub use sink::{NullSink, Row, RunInfo, Sink};
pub use snapshot::Snapshot;
pub use stepper::{CommandOverride, StepInput, Stepper};
pub use trace::Trace;
