//! # pmsm-scenario
//!
//! Scenario documents for pmsm-servo, shared by the `pmsm` command, the sweeps
//! (`pmsm-sweep`) and the tuner (`pmsm-tune`):
//!
//! * [`path`]: key paths `controllers[3].k` / `controllers.3.k` ([`Seg`], [`parse_path`],
//!   [`format_path`]) and reading/writing a value at a path of a [`toml::Table`];
//! * [`Document`]: a TOML text with the span of every key: `--set KEY.PATH=VALUE`
//!   ([`Document::apply_set`]), writing a value at a path into the data and into the text
//!   with its comments kept ([`Document::set`], [`Document::to_toml`]), locating a path
//!   ([`Document::locate`]), and deserialising into any serde type with located errors
//!   ([`Document::deserialize`]; paths are completed inside internally tagged tables);
//! * [`LocatedError`]: the one error about a document value, shown as
//!   `FILE:LINE:COL: `key.path`: message` and a source snippet;
//! * [`builtin`](mod@builtin): the built-in scenarios, sweeps and tuning specs (`scenarios/**/*.toml`,
//!   embedded), and [`open`] for a name that is a built-in or a file;
//! * [`load`](mod@load): a scenario text and overrides → a validated [`pmsm_sim::Simulation`], with
//!   the simulator's error paths located in the document.

#![forbid(unsafe_code)]

pub mod builtin;
pub mod document;
pub mod error;
pub mod load;
pub mod path;

pub use builtin::{builtin, builtins, open, read_file, Builtin, Kind, Source, BUILTINS};
pub use document::{Document, Number, Origin};
pub use error::LocatedError;
pub use load::{load, load_builtin, Loaded, MAX_TRACE_ROWS};
pub use path::{format_path, key, parse_path, Seg};
