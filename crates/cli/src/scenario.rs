//! Scenario files: the built-ins, loading, overrides and validation.
//!
//! A scenario file is exactly the simulator's [`SimConfig`] in TOML: there is no second
//! schema in the CLI. Every key is optional (defaults are the paper's values or the SPEC §3
//! assumptions), unknown keys are rejected, and every error names the key path, the line and
//! column, and what was expected.

use std::path::Path;

use pmsm_sim::{SimConfig, SimError, Simulation};

use crate::doc::{parse_path, Document};
use crate::error::{CliError, Result};

/// A scenario shipped inside the binary.
#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    /// Name used on the command line, e.g. `fig3`.
    pub name: &'static str,
    /// File under `scenarios/` it was embedded from.
    pub file: &'static str,
    /// Its TOML text.
    pub text: &'static str,
}

/// The built-in scenarios, embedded from `scenarios/*.toml` at compile time, so `pmsm paper`
/// needs no files.
pub const BUILTINS: [Builtin; 5] = [
    Builtin {
        name: "fig3",
        file: "scenarios/fig3.toml",
        text: include_str!("../../../scenarios/fig3.toml"),
    },
    Builtin {
        name: "fig4",
        file: "scenarios/fig4.toml",
        text: include_str!("../../../scenarios/fig4.toml"),
    },
    Builtin {
        name: "fig5",
        file: "scenarios/fig5.toml",
        text: include_str!("../../../scenarios/fig5.toml"),
    },
    Builtin {
        name: "fig6",
        file: "scenarios/fig6.toml",
        text: include_str!("../../../scenarios/fig6.toml"),
    },
    Builtin {
        name: "fig3-drive",
        file: "scenarios/fig3-drive.toml",
        text: include_str!("../../../scenarios/fig3-drive.toml"),
    },
];

/// The built-in called `name`, or an input error listing the names.
pub fn builtin(name: &str) -> Result<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name).ok_or_else(|| {
        let names: Vec<&str> = BUILTINS.iter().map(|b| b.name).collect();
        CliError::input(format!("no built-in scenario `{name}`; available: {}", names.join(", ")))
    })
}

/// A scenario read, overridden and validated, ready to run.
#[derive(Debug)]
pub struct Loaded {
    /// The document (for locating later errors).
    pub doc: Document,
    /// The validated simulation.
    pub sim: Simulation,
}

impl Loaded {
    /// The scenario's configuration.
    pub fn config(&self) -> &SimConfig {
        self.sim.config()
    }
}

/// Converts a simulator error into a CLI error: a validation error is located in the
/// document (exit 2), a divergence is a run failure (exit 1).
pub fn sim_error(doc: &Document, e: SimError) -> CliError {
    match e {
        SimError::Invalid { path, message } => match parse_path(&path) {
            Some(segs) => doc.error_at(&segs, strip_field(&path, &message)),
            None => CliError::input(format!("{}: invalid `{path}`: {message}", doc.source_name)),
        },
        d @ SimError::Diverged { .. } => CliError::run(format!("{}: {d}", doc.source_name)),
    }
}

/// The controller core words its messages "`switching.q` must be >= 0"; the path already
/// says which field, so a leading "`field` " that ends the path is dropped.
fn strip_field<'m>(path: &str, message: &'m str) -> &'m str {
    if let Some(rest) = message.strip_prefix('`') {
        if let Some((field, tail)) = rest.split_once("` ") {
            if path.ends_with(field) {
                return tail;
            }
        }
    }
    message
}

/// Parses `text` (named `source_name` in messages), applies the `--set` overrides, and
/// validates the result exactly as the simulator would.
pub fn load_text(source_name: &str, text: &str, sets: &[String]) -> Result<Loaded> {
    if text.trim().is_empty() {
        return Err(CliError::input(format!(
            "{source_name}: the file is empty; expected a scenario with at least one [[controllers]] \
             table (`pmsm scenario show fig3` prints an example)"
        )));
    }
    let mut doc = Document::parse(source_name, text)?;
    for s in sets {
        doc.apply_set(s)?;
    }
    let config: SimConfig = doc.deserialize_all()?;
    if config.controllers.is_empty() {
        return Err(doc.error_at(
            &parse_path("controllers").unwrap_or_default(),
            "at least one [[controllers]] table is required",
        ));
    }
    let sim = Simulation::new(config).map_err(|e| sim_error(&doc, e))?;
    Ok(Loaded { doc, sim })
}

/// Reads and loads a scenario file. A missing or unreadable file is an input error.
pub fn load_file(path: &Path, sets: &[String]) -> Result<Loaded> {
    let text = std::fs::read(path)
        .map_err(|e| CliError::input(format!("cannot read {}: {e}", path.display())))?;
    let text = String::from_utf8(text)
        .map_err(|e| CliError::input(format!("{}: not UTF-8 text: {e}", path.display())))?;
    load_text(&path.display().to_string(), &text, sets)
}

/// Loads a built-in scenario with overrides.
pub fn load_builtin(b: &Builtin, sets: &[String]) -> Result<Loaded> {
    load_text(b.file, b.text, sets)
}

/// A file-name-safe form of a controller or scenario name: lower case, runs of characters
/// other than ASCII letters, digits, `-` and `_` replaced by one `-`.
pub fn slug(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    let out = out.trim_matches('-').to_string();
    if out.is_empty() {
        "unnamed".into()
    } else {
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_loads_and_validates() {
        for b in &BUILTINS {
            let l = load_builtin(b, &[]).unwrap_or_else(|e| panic!("{}: {e}", b.name));
            assert_eq!(l.config().name, b.name, "name inside {} differs", b.file);
            assert!(!l.config().controllers.is_empty());
        }
    }

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(slug("P-PI"), "p-pi");
        assert_eq!(slug("adaptive two-phase (K3=5)"), "adaptive-two-phase-k3-5");
        assert_eq!(slug("../x"), "x");
        assert_eq!(slug("///"), "unnamed");
    }

    #[test]
    fn empty_and_controllerless_files_are_rejected() {
        let e = load_text("e.toml", " \n# nothing\n", &[]).unwrap_err();
        assert!(e.message.contains("empty") || e.message.contains("controllers"), "{}", e.message);
        let e = load_text("e.toml", "name = \"x\"\n", &[]).unwrap_err();
        assert!(e.message.contains("controllers"), "{}", e.message);
    }
}
