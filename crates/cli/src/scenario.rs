//! Scenario files for the commands: the built-ins, reading a file, and the exit class of a
//! simulator error. Documents, `--set`, located errors and the built-in files themselves are
//! [`pmsm_scenario`]'s.

use std::path::Path;

use pmsm_scenario::{Builtin, Document, Kind};
use pmsm_sim::SimError;

pub use pmsm_scenario::{load_builtin, Loaded};

use crate::error::{CliError, Result};

/// The built-in scenario called `name`, or an input error listing the names.
pub fn builtin(name: &str) -> Result<&'static Builtin> {
    pmsm_scenario::builtin(Kind::Scenario, name).map_err(CliError::Usage)
}

/// Converts a simulator error into a CLI error: a validation error is located in the
/// document (exit 2), a divergence is a run failure (exit 1).
pub fn sim_error(doc: &Document, e: SimError) -> CliError {
    match e {
        SimError::Invalid { .. } => doc.sim_error(&e).into(),
        // Divergence, a controller fault, ...: the run failed (exit 1).
        source => CliError::Sim { scenario: doc.name().to_string(), source },
    }
}

/// Reads and loads a scenario file. A missing or unreadable file is an input error.
pub fn load_file(path: &Path, sets: &[String]) -> Result<Loaded> {
    let text = pmsm_scenario::read_file(path).map_err(CliError::Usage)?;
    let loaded = pmsm_scenario::load(&path.display().to_string(), &text, sets)?;
    loaded.check_trace_size()?;
    Ok(loaded)
}

/// The default `--max-work`: plant integration steps (samples × substeps × controllers)
/// of one `run`: about a minute on two cores at roughly 10 million steps per second and core.
pub const DEFAULT_MAX_WORK: u64 = 1_000_000_000;

/// The work estimate of a scenario: samples × substeps × controllers.
pub fn work(loaded: &Loaded) -> u64 {
    let cfg = loaded.config();
    cfg.n_ticks()
        .saturating_mul(u64::from(cfg.timing.substeps.max(1)))
        .saturating_mul(cfg.controllers.len() as u64)
}

/// Refuses a scenario whose [`work`] exceeds `max_work`, naming `timing.substeps` (with the
/// numbers) and the flag that raises the limit.
pub fn check_work(loaded: &Loaded, max_work: u64) -> Result<()> {
    let w = work(loaded);
    if w <= max_work {
        return Ok(());
    }
    let cfg = loaded.config();
    Err(loaded
        .doc
        .error_at_dotted(
            "timing.substeps",
            &format!(
                "the run would take {w} plant steps ({} samples × {} substeps × {} controllers), \
                 more than the limit {max_work}; lower timing.substeps or timing.duration, or \
                 raise the limit with --max-work {w}",
                cfg.n_ticks(),
                cfg.timing.substeps,
                cfg.controllers.len()
            ),
        )
        .into())
}

/// Runs the first sample of every controller: what fails at t = 0, before the plant moves
/// (an initial state beyond
/// `limits`, a reference or its derivative beyond the controller's input bounds, e.g. a
/// 1e308 step or a sine near the Nyquist frequency) is bad input, found by `validate`
/// before any run, naming the controller.
pub fn check_first_sample(loaded: &Loaded) -> Result<()> {
    for (i, c) in loaded.config().controllers.iter().enumerate() {
        match loaded.sim.first_sample(i) {
            Ok(()) => {}
            Err(e @ SimError::ControllerFault { .. }) => {
                let message = format!("controller `{}` fails at t = 0: {e}", c.name);
                let at = format!("controllers[{i}]");
                return Err(loaded.doc.error_at_dotted(&at, &message).into());
            }
            Err(e) => return Err(sim_error(&loaded.doc, e)),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_builtin_is_an_input_error_listing_the_names() {
        let e = builtin("fig9").unwrap_err();
        assert!(matches!(e, CliError::Usage(_)), "{e:?}");
        assert!(e.to_string().contains("fig3-drive"), "{e}");
    }

    #[test]
    fn divergence_is_a_run_failure_and_invalid_values_are_input_errors() {
        let l = load_builtin(builtin("fig3").unwrap(), &[]).unwrap();
        let d = SimError::Diverged { time: 0.5, message: "|ω| > 1e6".into() };
        assert!(matches!(sim_error(&l.doc, d), CliError::Sim { .. }));
        let e = sim_error(&l.doc, SimError::invalid("motor.j", "must be > 0"));
        assert!(matches!(e, CliError::Document(_)), "{e:?}");
        assert!(e.to_string().starts_with("built-in fig3:"), "{e}");
    }
}
