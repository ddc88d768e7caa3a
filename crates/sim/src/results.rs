//! The results of running a scenario: one [`ControllerRun`] per controller, gathered in a
//! [`ScenarioRun`]. Produced by the CLI (`pmsm run`, `pmsm paper`) and the browser page,
//! read by the claim evaluation in `pmsm-paper`.

use crate::{CurrentMode, Metrics, SimConfig, Trace};

/// One controller's run.
#[derive(Clone, Debug)]
pub struct ControllerRun {
    /// The controller's name in the scenario.
    pub name: String,
    /// Its file-name form ([`crate::file_stem`]).
    pub stem: String,
    /// The trace (every sample unless `output.decimation` says otherwise).
    pub trace: Trace,
    /// The metrics (over every sample).
    pub metrics: Metrics,
}

/// All controllers of one scenario, run.
#[derive(Clone, Debug)]
pub struct ScenarioRun {
    /// Output id: the directory name under the output root and the key in metrics.json
    /// (e.g. `fig3`, `fig3-nofriction`).
    pub id: String,
    /// Heading for plots and reports.
    pub title: String,
    /// The configuration that was run.
    pub config: SimConfig,
    /// One entry per controller, in the scenario's order.
    pub runs: Vec<ControllerRun>,
}

impl ScenarioRun {
    /// The run of the controller called `name`.
    pub fn get(&self, name: &str) -> Option<&ControllerRun> {
        self.runs.iter().find(|r| r.name == name)
    }

    /// Whether the scenario uses the dq drive model.
    pub fn is_drive(&self) -> bool {
        matches!(self.config.current, CurrentMode::Dq(_))
    }
}
