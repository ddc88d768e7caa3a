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
//! **Sign convention:** `e = θ_d − θ` everywhere (see [`signals`]).
//!
//! Configuration is immutable and validated once, with the sample period, at construction
//! (`new(config, ts) -> Result<_, ConfigError>`, the error naming the field); dynamic state
//! is separate and `reset()` clears only the state.
#![no_std]
#![forbid(unsafe_code)]
// The update paths must not panic: these lints are denied in library code (tests may unwrap).
#![cfg_attr(
    not(test),
    deny(clippy::panic, clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::unreachable, clippy::todo, clippy::unimplemented)
)]

#[cfg(test)]
extern crate std;

pub mod error;
pub mod real;
pub mod signals;

pub use error::{ConfigError, ConfigErrorKind};
pub use real::{clamp_or, sat, sgn, Real};
pub use signals::{Command, Dq, Fault, InputBounds, Measurement, OutputLimit, PositionController, Reference, Telemetry};
