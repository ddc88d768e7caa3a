//! Running a scenario's controllers and writing one scenario's outputs (CSV traces, the
//! figure as PNG and SVG).

use std::path::Path;

use std::io::IsTerminal as _;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pmsm_sim::{MetricsSink, Sink, Trace};
use rayon::prelude::*;

use crate::csv::{to_csv, Column, Precision};
use crate::error::Result;
use crate::plot::{render_png, render_svg, Figure, Panel, Series};
use crate::scenario::{sim_error, Loaded};
use pmsm_output::Staging;
use pmsm_output::PALETTE;

pub use pmsm_sim::{ControllerRun, ScenarioRun};

/// Runs every controller of `loaded` (in parallel). A divergence is a run failure (exit 1)
/// naming the controller and the time. With `progress` `Some(force)`, a run still going
/// after [`PROGRESS_AFTER`] shows its progress on stderr: a bar on a terminal, or (with
/// `force`) a line at every 10 % where stderr is not one.
pub fn simulate(
    loaded: &Loaded,
    id: &str,
    title: &str,
    progress: Option<bool>,
) -> Result<ScenarioRun> {
    let cfg = loaded.config();
    let total = cfg.n_ticks().saturating_mul(cfg.controllers.len() as u64);
    let done = AtomicU64::new(0);
    let finished = AtomicBool::new(false);
    let (done, finished) = (&done, &finished);
    let runs = std::thread::scope(|scope| {
        if let Some(force) = progress {
            scope.spawn(move || show_progress(done, finished, total, id, force));
        }
        let runs = (0..cfg.controllers.len())
            .into_par_iter()
            .map(|i| {
                let name = cfg.controllers.get(i).map(|c| c.name.clone()).unwrap_or_default();
                let context = || format!("(scenario `{id}`, controller `{name}`)");
                let fail = |e| sim_error(&loaded.doc, e).context(context());
                let mut c = loaded.sim.controller(i).map_err(fail)?;
                let mut sink = (
                    (Trace::new(cfg.output.decimation), MetricsSink::new(cfg.metrics.clone())),
                    Counter { done, rows: 0 },
                );
                loaded.sim.run(&mut c, &mut sink).map_err(fail)?;
                let ((trace, metrics), _) = sink;
                let metrics = metrics.finish();
                Ok(ControllerRun { stem: pmsm_sim::file_stem(&name), name, trace, metrics })
            })
            .collect::<Result<Vec<_>>>();
        finished.store(true, Ordering::Relaxed);
        runs
    })?;
    Ok(ScenarioRun { id: id.to_string(), title: title.to_string(), config: cfg.clone(), runs })
}

/// How long a run goes before its progress is shown.
pub const PROGRESS_AFTER: Duration = Duration::from_secs(2);

/// Counts the rows of a run into a shared counter (in batches, to keep the loop cheap).
struct Counter<'a> {
    done: &'a AtomicU64,
    rows: u64,
}

impl Sink for Counter<'_> {
    #[inline(always)]
    fn record(&mut self, _row: &pmsm_sim::Row) {
        self.rows += 1;
        if self.rows % 4096 == 0 {
            self.done.fetch_add(4096, Ordering::Relaxed);
        }
    }
}

/// The progress display of [`simulate`], until `finished`.
fn show_progress(done: &AtomicU64, finished: &AtomicBool, total: u64, id: &str, force: bool) {
    let start = Instant::now();
    let terminal = std::io::stderr().is_terminal();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut next_decile = 1;
    while !finished.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        if start.elapsed() < PROGRESS_AFTER {
            continue;
        }
        let d = done.load(Ordering::Relaxed).min(total);
        if terminal {
            let b = bar.get_or_insert_with(|| {
                let b = indicatif::ProgressBar::new(total);
                if let Ok(style) = indicatif::ProgressStyle::with_template(
                    "{prefix} [{elapsed_precise}] {wide_bar} {percent} %, ETA {eta}",
                ) {
                    b.set_style(style);
                }
                b.set_prefix(format!("run {id}"));
                b
            });
            b.set_position(d);
        } else if force && next_decile <= 10 && d * 10 >= next_decile * total {
            eprintln!(
                "run {id}: {:>3} % of {total} samples, elapsed {:.1} s",
                next_decile * 10,
                start.elapsed().as_secs_f64()
            );
            next_decile += 1;
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if next_decile > 1 {
        eprintln!("run {id}: done in {:.1} s", start.elapsed().as_secs_f64());
    }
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
        let t = r.trace.t();
        panels.push(Panel {
            caption: format!("({}) Position response of {}", letter(panels.len()), r.name),
            y_label: "θ (rad)".into(),
            series: vec![
                Series { label: "θ_d".into(), t, y: r.trace.theta_ref(), color: PALETTE[1] },
                Series { label: "θ".into(), t, y: r.trace.theta(), color: PALETTE[0] },
            ],
        });
        let mut input =
            vec![Series { label: "i_q*".into(), t, y: r.trace.iq_ref(), color: PALETTE[0] }];
        if run.is_drive() {
            input.push(Series { label: "i_q".into(), t, y: r.trace.iq(), color: PALETTE[2] });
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

/// Stages `root/<id>/<controller>.csv` (values at `precision`) for every controller and,
/// with `plots`, `root/<id>/<id>.png` and `.svg`.
pub fn write_scenario(
    root: &Path,
    run: &ScenarioRun,
    plots: bool,
    precision: Precision,
) -> Result<(Written, Staging)> {
    let dir = root.join(&run.id);
    let drive = run.is_drive();
    // Render in parallel: CSV formatting and PNG encoding dominate the output time.
    let csvs: Vec<(String, String)> = run
        .runs
        .par_iter()
        .map(|r| (format!("{}.csv", r.stem), to_csv(&csv_columns(&r.trace, drive), precision)))
        .collect();
    let mut written = Written::default();
    let mut staging = Staging::new();
    for (name, text) in csvs {
        staging.add(dir.join(&name), text);
        written.files.push(format!("{}/{name}", run.id));
    }
    if plots {
        let fig = figure(run);
        let (png, svg) = rayon::join(|| render_png(&fig), || render_svg(&fig));
        let (png, svg) = (png?, svg?);
        staging.add(dir.join(format!("{}.png", run.id)), png);
        staging.add(dir.join(format!("{}.svg", run.id)), svg.clone());
        written.files.push(format!("{}/{}.png", run.id, run.id));
        written.files.push(format!("{}/{}.svg", run.id, run.id));
        written.svg = Some(svg);
    }
    Ok((written, staging))
}
