//! Running a scenario's controllers and writing one scenario's outputs (CSV traces, the
//! figure as PNG and SVG).

use std::path::Path;

use pmsm_sim::{CurrentMode, Metrics, SimConfig, Trace};
use rayon::prelude::*;

use crate::csv::{to_csv, Column};
use crate::error::Result;
use crate::plot::{render_png, render_svg, Figure, Panel, Series};
use crate::scenario::{sim_error, Loaded};
use pmsm_output::PALETTE;
use pmsm_output::{create_dir, write_atomic};

/// One controller's run.
#[derive(Debug)]
pub struct ControllerRun {
    /// The controller's name in the scenario.
    pub name: String,
    /// Its file-name form.
    pub stem: String,
    /// The trace (every sample unless `output.decimation` says otherwise).
    pub trace: Trace,
    /// The metrics (over every sample).
    pub metrics: Metrics,
}

/// All controllers of one scenario, run.
#[derive(Debug)]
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

/// Runs every controller of `loaded` (in parallel). A divergence is a run failure (exit 1)
/// naming the controller and the time.
pub fn simulate(loaded: &Loaded, id: &str, title: &str) -> Result<ScenarioRun> {
    let cfg = loaded.config();
    let runs = (0..cfg.controllers.len())
        .into_par_iter()
        .map(|i| {
            let name = cfg.controllers.get(i).map(|c| c.name.clone()).unwrap_or_default();
            let (trace, metrics) = loaded.sim.run_trace(i).map_err(|e| {
                sim_error(&loaded.doc, e).context(format!("(scenario `{id}`, controller `{name}`)"))
            })?;
            Ok(ControllerRun { stem: pmsm_sim::file_stem(&name), name, trace, metrics })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ScenarioRun { id: id.to_string(), title: title.to_string(), config: cfg.clone(), runs })
}

/// The CSV columns of a trace ([`Trace::csv_columns`], README "Output contract").
pub fn csv_columns(trace: &Trace, drive: bool) -> Vec<Column<'_>> {
    trace.csv_columns(drive).into_iter().map(|(name, v)| Column { name, values: Some(v) }).collect()
}

/// The figure of a scenario, laid out like the paper's Fig. 3: one row per controller, left
/// the position response (θ_d and θ), right the control input i_q* (and, in the drive, the
/// actual i_q); panels lettered (a), (b), … row by row.
pub fn figure<'a>(run: &'a ScenarioRun) -> Figure<'a> {
    let mut panels = Vec::new();
    let letter = |i: usize| char::from(b'a' + (i % 26) as u8);
    for r in &run.runs {
        let t = &r.trace.t;
        panels.push(Panel {
            caption: format!("({}) Position response of {}", letter(panels.len()), r.name),
            y_label: "θ (rad)".into(),
            series: vec![
                Series { label: "θ_d".into(), t, y: &r.trace.theta_ref, color: PALETTE[1] },
                Series { label: "θ".into(), t, y: &r.trace.theta, color: PALETTE[0] },
            ],
        });
        let mut input =
            vec![Series { label: "i_q*".into(), t, y: &r.trace.iq_ref, color: PALETTE[0] }];
        if run.is_drive() {
            input.push(Series { label: "i_q".into(), t, y: &r.trace.iq, color: PALETTE[2] });
        }
        panels.push(Panel {
            caption: format!("({}) Control input of {}", letter(panels.len()), r.name),
            y_label: "i_q* (A)".into(),
            series: input,
        });
    }
    Figure { title: run.title.clone(), cols: 2, panels, panel_size: (600, 300) }
}

/// Files written for one scenario, relative to the output root.
#[derive(Debug, Default)]
pub struct Written {
    /// Relative paths, in writing order.
    pub files: Vec<String>,
    /// The figure as SVG (for the HTML report), if plots were written.
    pub svg: Option<String>,
}

/// Writes `root/<id>/<controller>.csv` for every controller and, with `plots`,
/// `root/<id>/<id>.png` and `.svg`.
pub fn write_scenario(root: &Path, run: &ScenarioRun, plots: bool) -> Result<Written> {
    let dir = root.join(&run.id);
    create_dir(&dir)?;
    let drive = run.is_drive();
    // Render in parallel: CSV formatting and PNG encoding dominate the output time.
    let csvs: Vec<(String, String)> = run
        .runs
        .par_iter()
        .map(|r| (format!("{}.csv", r.stem), to_csv(&csv_columns(&r.trace, drive))))
        .collect();
    let mut written = Written::default();
    for (name, text) in &csvs {
        write_atomic(&dir.join(name), text.as_bytes())?;
        written.files.push(format!("{}/{name}", run.id));
    }
    if plots {
        let fig = figure(run);
        let (png, svg) = rayon::join(|| render_png(&fig), || render_svg(&fig));
        let (png, svg) = (png?, svg?);
        write_atomic(&dir.join(format!("{}.png", run.id)), &png)?;
        write_atomic(&dir.join(format!("{}.svg", run.id)), svg.as_bytes())?;
        written.files.push(format!("{}/{}.png", run.id, run.id));
        written.files.push(format!("{}/{}.svg", run.id, run.id));
        written.svg = Some(svg);
    }
    Ok(written)
}
