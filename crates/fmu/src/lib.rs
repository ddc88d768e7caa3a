//! # pmsm-fmu
//!
//! FMI 2.0 co-simulation FMUs of a scenario: `--part controller` (the position controller
//! alone, a sampled block at T_s) or `--part closed-loop` (plant, drive, sensors, controller
//! and events through [`pmsm_sim::Stepper`]). `pmsm fmu` (crates/cli) writes the archive;
//! this crate is both its binary (`cdylib`, every `fmi2*` function of the co-simulation
//! interface, in a private module) and the generator of its `modelDescription.xml`
//! ([`model`]), so the two share one variable table.
//!
//! Unsafe code lives in the private `ffi` module only, each block with its `// SAFETY:`
//! invariant; the FMI state machine, the variables, `fmi2DoStep` and the FMU states are
//! safe Rust in [`instance`].

pub mod instance;
pub mod model;

#[allow(unsafe_code)]
mod ffi;

pub use model::{Fmu, Part};
