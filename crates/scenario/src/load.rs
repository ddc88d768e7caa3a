//! Loading a scenario: text + `--set` overrides → a validated [`Simulation`], every error
//! located.
//!
//! A scenario file is exactly the simulator's [`SimConfig`] in TOML: there is no second
//! schema. Every key is optional (defaults are the paper's values or the SPEC §3
//! assumptions), unknown keys are rejected, and every error names the key path, the line and
//! column, and what was expected.

use pmsm_sim::{SimConfig, SimError, Simulation};

use crate::builtin::Builtin;
use crate::document::Document;
use crate::error::LocatedError;
use crate::path::key;

/// A scenario read, overridden and validated, ready to run.
#[derive(Debug)]
pub struct Loaded {
    /// The document (for locating later errors).
    pub doc: Document,
    /// The validated simulation.
    pub sim: Simulation,
}

/// Traces are kept in memory (≈ 240 B per row and controller) until they are written or
/// handed over: a scenario whose traces would exceed this many rows per controller is
/// refused by [`Loaded::check_trace_size`], naming `output.decimation`, instead of
/// exhausting memory.
pub const MAX_TRACE_ROWS: u64 = 10_000_000;

impl Loaded {
    /// The scenario's configuration.
    pub fn config(&self) -> &SimConfig {
        self.sim.config()
    }

    /// Refuses a scenario whose full traces would not fit [`MAX_TRACE_ROWS`] (the error is
    /// located at `output.decimation` and says which value would do).
    pub fn check_trace_size(&self) -> Result<(), LocatedError> {
        let cfg = self.config();
        let dec = u64::from(cfg.output.decimation.max(1));
        let rows = cfg.n_ticks().div_ceil(dec);
        if rows > MAX_TRACE_ROWS {
            let need = cfg.n_ticks().div_ceil(MAX_TRACE_ROWS);
            return Err(self.doc.error_at_dotted(
                "output.decimation",
                &format!(
                    "the trace would hold {rows} rows per controller (more than {MAX_TRACE_ROWS}); \
                     set output.decimation >= {need} or shorten timing.duration"
                ),
            ));
        }
        Ok(())
    }
}

impl Document {
    /// A simulator error about this document: a validation error located at its path; a
    /// divergence or a controller fault as an error about the whole document.
    pub fn sim_error(&self, e: &SimError) -> LocatedError {
        match e.invalid_value() {
            Some((path, message)) => self.error_at_dotted(path, &message),
            None => LocatedError::whole(self.name(), e.to_string()),
        }
    }
}

/// Parses `text` (named `name` in messages), applies the `--set` overrides, and validates
/// the result exactly as the simulator would.
pub fn load(name: &str, text: &str, sets: &[String]) -> Result<Loaded, LocatedError> {
    if text.trim().is_empty() {
        return Err(LocatedError::whole(
            name,
            "the file is empty; expected a scenario with at least one [[controllers]] table \
             (`pmsm scenario show fig3` prints an example)",
        ));
    }
    let mut doc = Document::parse(name, text)?;
    for s in sets {
        doc.apply_set(s)?;
    }
    let config: SimConfig = doc.deserialize()?;
    if config.controllers.is_empty() {
        return Err(
            doc.error_at(&[key("controllers")], "at least one [[controllers]] table is required")
        );
    }
    let sim = Simulation::new(config).map_err(|e| doc.sim_error(&e))?;
    Ok(Loaded { doc, sim })
}

/// Loads a built-in scenario with overrides.
pub fn load_builtin(b: &Builtin, sets: &[String]) -> Result<Loaded, LocatedError> {
    load(&b.message_name(), b.text, sets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin::{builtins, Kind};

    #[test]
    fn every_builtin_scenario_loads_and_validates() {
        for b in builtins(Kind::Scenario) {
            let l = load_builtin(b, &[]).unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert_eq!(l.config().name, b.name, "name inside {} differs", b.file);
            assert!(!l.config().controllers.is_empty());
        }
    }

    #[test]
    fn servo_feature_errors_are_located_at_their_line() {
        // scurve-cogging: a bad jerk limit, a bad cogging harmonic, an unknown controller
        // key and a bad deadband, each named by path and found at its line.
        let b = crate::builtin::builtin(Kind::Scenario, "scurve-cogging").unwrap();
        // (text, its replacement, the path named, a text found only on the bad line).
        let cases = [
            ("j_max = 2e5", "j_max = -1.0", "reference.j_max", "j_max = -1.0"),
            (
                "{ order = 2, amplitude = 0.02, phase = 0.7 }",
                "{ order = 0, amplitude = 0.02, phase = 0.7 }",
                "cogging.harmonics[1].order",
                "order = 0",
            ),
            (
                "deadband = 2e-3    # rad",
                "deadbnd = 2e-3    # rad",
                "controllers[1].deadbnd",
                "deadbnd",
            ),
            (
                "kt = 0.6732 }\ndeadband = 2e-3\n",
                "kt = 0.6732 }\ndeadband = -2e-3\n",
                "controllers[2].deadband",
                "deadband = -2e-3",
            ),
            ("kt = 0.6732\n\n[current]", "kt = 0.0\n\n[current]", "anticogging.kt", "kt = 0.0"),
        ];
        for (from, to, path, marker) in cases {
            assert!(b.text.contains(from), "{from}");
            let text = b.text.replacen(from, to, 1);
            let line = text.lines().position(|l| l.contains(marker)).map(|i| i as u32 + 1);
            let e = load("s.toml", &text, &[]).unwrap_err();
            assert_eq!((e.path.as_str(), e.line), (path, line), "{e}");
        }
    }

    #[test]
    fn empty_and_controllerless_files_are_rejected() {
        let e = load("e.toml", " \n", &[]).unwrap_err();
        assert!(e.message.contains("empty"), "{e}");
        let e = load("e.toml", "# nothing\nname = \"x\"\n", &[]).unwrap_err();
        assert!(e.message.contains("[[controllers]]"), "{e}");
    }

    #[test]
    fn simulator_errors_are_located_at_their_path_or_set() {
        let fig3 = crate::builtin::builtin(Kind::Scenario, "fig3").unwrap();
        let line = fig3.text.lines().position(|l| l.starts_with("j = 1.32e-3")).unwrap() + 1;
        let e = load("f.toml", &fig3.text.replace("j = 1.32e-3\n", "j = -1.0\n"), &[]).unwrap_err();
        assert_eq!((e.path.as_str(), e.line), ("motor.j", u32::try_from(line).ok()), "{e}");
        assert!(e.message.contains("must be > 0"), "{e}");
        let e = load("f.toml", fig3.text, &["motor.r=nan".into()]).unwrap_err();
        assert_eq!(e.path, "motor.r");
        assert!(e.to_string().contains("(value from --set motor.r=nan)"), "{e}");
    }
}
