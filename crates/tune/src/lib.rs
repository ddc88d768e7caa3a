//! # pmsm-tune
//!
//! Gain tuning for the pmsm-servo controllers (issue 6): chooses the gains of one controller
//! of a scenario, within bounds, to minimise a stated objective over the scenario or over a
//! set of plant samples (robust tuning), with seeded, parallel, reproducible differential
//! evolution.
//!
//! * Spec format: [`spec`] (TOML, unknown keys rejected, every error located).
//! * Objective and penalties: [`objective`]; a candidate that diverges or that the
//!   simulator rejects is penalised (large, finite), never fatal.
//! * Optimiser: [`de`] (DE/rand/1/bin, Storn & Price 1997); same seed ⇒ same result and
//!   history whatever the number of threads.
//! * Entry point for the `pmsm tune` command: [`tune`].
//!
//! ## Outputs (in the output directory)
//!
//! | file | content |
//! |---|---|
//! | `tuned.toml` | the base scenario with the tuned values written in (comments kept), `name` suffixed `-tuned`; `pmsm run` accepts it (checked: parsed back and validated) |
//! | `history.csv` | `eval,generation,objective,best,failed_samples,<gain paths…>`, one row per evaluation |
//! | `convergence.png`, `.svg` | best objective vs evaluation |
//! | `comparison.md`, `.json` | start vs tuned: gains, objective, nominal-run metrics |
//! | `comparison.png`, `.svg` | position and command traces, start vs tuned gains, nominal scenario |

#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate in validation: it is also true for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod de;
pub mod error;
pub mod objective;
pub mod output;
pub mod plot;
pub mod problem;
pub mod progress;
pub mod spec;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub use error::TuneError;
pub use problem::Problem;

use crate::de::Stop;
use crate::output::{markdown, round_trip, Side};
use crate::plot::{Panel, Series};
use pmsm_output::Staging;
use pmsm_output::PALETTE;

/// Options of [`tune`] set by the caller (command line), overriding the spec.
#[derive(Clone, Debug, Default)]
pub struct TuneOptions {
    /// Worker threads (`None`: all cores).
    pub jobs: Option<usize>,
    /// Overrides the spec's `seed`.
    pub seed: Option<u64>,
    /// Overrides `budget.max_evals`.
    pub max_evals: Option<u64>,
    /// Overrides `budget.max_time`, s.
    pub max_time: Option<f64>,
    /// Show progress on stderr (a bar on a terminal, lines otherwise).
    pub progress: bool,
    /// A stop request, as `pmsm_sweep::SweepOptions::stop`: when it becomes non-zero (a
    /// signal number, set by a signal handler or a host) no further simulation starts and
    /// [`tune`] returns [`TuneError::Interrupted`] with that number, writing nothing.
    pub stop: Option<Arc<AtomicUsize>>,
}

/// One evaluation of the history, in gain units.
#[derive(Clone, Debug, PartialEq)]
pub struct HistoryRow {
    /// 0-based evaluation index.
    pub eval: u64,
    /// DE generation (0 = initial population; evaluation 0 is the start point).
    pub generation: u32,
    /// The gains, in the order of the spec's `[[gains]]`.
    pub gains: Vec<f64>,
    /// Objective J.
    pub objective: f64,
    /// Best J so far.
    pub best: f64,
    /// Plant samples that diverged or were rejected.
    pub failed_samples: usize,
}

/// What [`tune`] found and wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneReport {
    /// Gain paths (`controllers[3].k`), in spec order.
    pub paths: Vec<String>,
    /// Start gains.
    pub start: Vec<f64>,
    /// Best gains.
    pub best: Vec<f64>,
    /// Objective at the start gains.
    pub start_objective: f64,
    /// Objective at the best gains.
    pub best_objective: f64,
    /// Every evaluation.
    pub history: Vec<HistoryRow>,
    /// Generations evaluated.
    pub generations: u32,
    /// True if the wall-time budget stopped the search (else the evaluation budget).
    pub stopped_by_time: bool,
    /// Wall time of the search, s.
    pub search_seconds: f64,
    /// The comparison table (Markdown), also in `comparison.md`.
    pub summary: String,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Runs a tuning spec and writes its results to `out_dir` (created if needed).
///
/// * `spec_text`, `spec_path`: the spec file's text and path (the path names it in messages
///   and anchors a relative `scenario = "file.toml"`);
/// * the spec's `scenario` is a built-in scenario name ([`pmsm_scenario::builtin()`]) or a
///   file path;
/// * `opts`: threads, seed and budget overrides, progress on/off.
///
/// Errors: [`TuneError::Spec`] / [`TuneError::InvalidSpec`] for a bad spec or base scenario
/// (message `FILE:LINE:COL: `key.path`: what is wrong`), [`TuneError::Interrupted`] if
/// `opts.stop` was set (checked before every simulation; nothing is written), the other
/// variants if the tuning cannot be carried out or its results written. Candidates that
/// diverge are penalised, not errors.
pub fn tune(
    spec_text: &str,
    spec_path: &Path,
    opts: &TuneOptions,
    out_dir: &Path,
) -> Result<TuneReport, TuneError> {
    let problem = Problem::load(spec_text, spec_path, opts)?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = opts.jobs {
        // Never more threads than one generation's simulations (population × samples).
        let work = problem.settings.population.max(1) * problem.samples.len().max(1);
        builder = builder.num_threads(j.clamp(1, work));
    }
    let pool = builder.build()?;
    let signal = || opts.stop.as_ref().map_or(0, |s| s.load(Ordering::Relaxed));
    let interrupted = || signal() != 0;
    let check = || match signal() {
        0 => Ok(()),
        s => Err(TuneError::Interrupted { signal: i32::try_from(s).unwrap_or(i32::MAX) }),
    };

    let (result, history, search_seconds) = search(&problem, &pool, opts.progress, &interrupted);
    check()?;
    let start = problem.start_gains();
    let best = problem.gains_at(&result.best_x);
    let paths: Vec<String> = problem.gains.iter().map(|g| g.label.clone()).collect();

    // Before/after on every sample (the start's aggregate recomputed, not taken from the
    // history, in case the start was clamped) and the nominal run.
    let both = pool.install(|| problem.evaluate(&[start.clone(), best.clone()], &interrupted));
    check()?;
    // A sample index past the samples writes no sample values: the nominal scenario.
    let nominal = |g: &[f64]| pool.install(|| problem.run(g, usize::MAX));
    let side = |g: &[f64], k: usize| -> Side {
        let (scored, _) = &both[k];
        let o = nominal(g);
        let c = objective::cost(&problem.spec.objective, &o);
        Side::new(
            paths.iter().cloned().zip(g.iter().copied()).collect(),
            scored.objective,
            c,
            &o,
            scored.failed,
        )
    };
    let (s_start, s_best) = (side(&start, 0), side(&best, 1));

    // Every file is staged and written only when all are ready (all or nothing).
    let mut staging = Staging::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), TuneError> {
        staging.add(out_dir.join(name), bytes);
        Ok(())
    };

    let base_name = problem.base_config.name.clone();
    let text = tuned_toml(&problem, &start, &best, &paths, history.len(), (&s_start, &s_best))?;
    put("tuned.toml", text.as_bytes())?;

    let csv = history_csv(&paths, &history);
    put("history.csv", csv.as_bytes())?;

    // convergence plot
    let conv = Panel {
        caption: "Best objective so far".into(),
        x_label: "evaluation".into(),
        y_label: "J".into(),
        log_y: true,
        series: vec![Series {
            label: "best J".into(),
            points: history.iter().map(|h| (h.eval as f64, h.best)).collect(),
            color: PALETTE[0],
        }],
    };
    let (svg, png) = plot::render(
        &format!("Convergence: {} in {}", problem.spec.controller, base_name),
        &[conv],
        800,
        420,
    )?;
    put("convergence.svg", svg.as_bytes())?;
    put("convergence.png", &png)?;

    // comparison
    let notes = vec![
        format!("Objective: {}, aggregated by {} over {} plant sample(s); metrics are of the nominal scenario.", format!("{:?}", problem.spec.objective.tracking).to_uppercase(), format!("{:?}", problem.aggregate).to_lowercase(), problem.samples.len()),
        format!("Search: {} evaluations, {} generations, {:.2} s, stopped by {}.", history.len(), result.generations, search_seconds, if result.stop == Stop::Time { "time" } else { "evaluation budget" }),
    ];
    let summary = markdown(
        &format!("Tuning `{}` in `{}`", problem.spec.controller, base_name),
        &s_start,
        &s_best,
        &notes,
    );
    put("comparison.md", summary.as_bytes())?;
    let json = serde_json::json!({ "start": s_start, "tuned": s_best, "evaluations": history.len(), "generations": result.generations, "search_seconds": search_seconds, "seed": problem.settings.seed });
    let json = serde_json::to_string_pretty(&json)?;
    put("comparison.json", json.as_bytes())?;

    let (ta, ea) = pool.install(|| problem.trace(&start));
    let (tb, eb) = pool.install(|| problem.trace(&best));
    let pts = |t: &[f64], y: &[f64]| t.iter().copied().zip(y.iter().copied()).collect::<Vec<_>>();
    let tag = |e: &Option<String>| if e.is_some() { " (diverged)" } else { "" };
    let panels = [
        Panel {
            caption: "Position".into(),
            x_label: "t (s)".into(),
            y_label: "θ (rad)".into(),
            log_y: false,
            series: vec![
                Series {
                    label: "θ_d".into(),
                    points: pts(tb.t(), tb.theta_ref()),
                    color: PALETTE[6],
                },
                Series {
                    label: format!("θ, start{}", tag(&ea)),
                    points: pts(ta.t(), ta.theta()),
                    color: PALETTE[1],
                },
                Series {
                    label: format!("θ, tuned{}", tag(&eb)),
                    points: pts(tb.t(), tb.theta()),
                    color: PALETTE[0],
                },
            ],
        },
        Panel {
            caption: "Command i_q*".into(),
            x_label: "t (s)".into(),
            y_label: "i_q* (A)".into(),
            log_y: false,
            series: vec![
                Series {
                    label: "start".into(),
                    points: pts(ta.t(), ta.iq_ref()),
                    color: PALETTE[1],
                },
                Series {
                    label: "tuned".into(),
                    points: pts(tb.t(), tb.iq_ref()),
                    color: PALETTE[0],
                },
            ],
        },
    ];
    let (svg, png) = plot::render(
        &format!("{}: start vs tuned gains ({base_name})", problem.spec.controller),
        &panels,
        900,
        360,
    )?;
    put("comparison.svg", svg.as_bytes())?;
    put("comparison.png", &png)?;
    // The last check: a request that arrived during the nominal runs or the plots.
    check()?;
    let files = staging.commit()?;

    Ok(TuneReport {
        paths,
        start,
        best,
        start_objective: s_start.objective,
        best_objective: s_best.objective,
        history,
        generations: result.generations,
        stopped_by_time: result.stop == Stop::Time,
        search_seconds,
        summary,
        files,
    })
}

/// The differential-evolution search on `pool`, with its history (gains, objective, failed
/// samples per evaluation) and its wall time in seconds.
fn search(
    problem: &Problem,
    pool: &rayon::ThreadPool,
    progress: bool,
    interrupted: &(dyn Fn() -> bool + Sync),
) -> (de::DeResult, Vec<HistoryRow>, f64) {
    let t0 = Instant::now();
    let mut failed: Vec<usize> = Vec::new();
    let mut prog = progress::Progress::new(progress, problem.settings.max_evals);
    let dim = problem.gains.len();
    let start_u = problem.start_unit();
    let result = pool.install(|| {
        de::minimise(
            dim,
            Some(&start_u),
            &problem.settings,
            &mut |pts| {
                let gains: Vec<Vec<f64>> = pts.iter().map(|u| problem.gains_at(u)).collect();
                problem
                    .evaluate(&gains, interrupted)
                    .into_iter()
                    .map(|(s, _)| {
                        failed.push(s.failed);
                        s.objective
                    })
                    .collect()
            },
            &mut |done, best| prog.update(done, best),
            interrupted,
        )
    });
    prog.finish();
    let search_seconds = t0.elapsed().as_secs_f64();
    let history: Vec<HistoryRow> = result
        .history
        .iter()
        .map(|e| HistoryRow {
            eval: e.index,
            generation: e.generation,
            gains: problem.gains_at(&e.x),
            objective: e.f,
            best: e.best,
            failed_samples: failed.get(e.index as usize).copied().unwrap_or(0),
        })
        .collect();
    (result, history, search_seconds)
}

/// `tuned.toml`: the base scenario with the tuned gains, renamed `<name>-tuned`, headed by
/// how it was tuned; verified to read back with the tuned values.
fn tuned_toml(
    problem: &Problem,
    start: &[f64],
    best: &[f64],
    paths: &[String],
    evaluations: usize,
    sides: (&Side, &Side),
) -> Result<String, TuneError> {
    let mut doc = problem.document(best, None).map_err(TuneError::Internal)?;
    let base_name = problem.base_config.name.clone();
    let tuned_name =
        format!("{}-tuned", if base_name.is_empty() { "scenario" } else { &base_name });
    doc.set(&[pmsm_scenario::key("name")], toml::Value::String(tuned_name))
        .map_err(TuneError::Internal)?;
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# Tuned by `pmsm tune {}` (seed {}, {} evaluations).",
        problem.spec_src.name(),
        problem.settings.seed,
        evaluations
    );
    let _ = writeln!(
        text,
        "# Controller `{}`; objective {} (start) -> {} (tuned).",
        problem.spec.controller, sides.0.objective, sides.1.objective
    );
    for (p, (a, b)) in paths.iter().zip(start.iter().zip(best)) {
        let _ = writeln!(text, "#   {p}: {} -> {}", round_trip(*a), round_trip(*b));
    }
    text.push_str(&doc.to_toml());
    verify_tuned(problem, &text, best)?;
    Ok(text)
}

/// `history.csv`: one row per evaluation, the gains last.
fn history_csv(paths: &[String], history: &[HistoryRow]) -> String {
    let mut csv = String::from("eval,generation,objective,best,failed_samples");
    for p in paths {
        let _ = write!(csv, ",{p}");
    }
    csv.push('\n');
    for h in history {
        let _ = write!(
            csv,
            "{},{},{},{},{}",
            h.eval,
            h.generation,
            round_trip(h.objective),
            round_trip(h.best),
            h.failed_samples
        );
        for g in &h.gains {
            let _ = write!(csv, ",{}", round_trip(*g));
        }
        csv.push('\n');
    }
    csv
}

/// Parses the tuned scenario back, validates it, and checks it holds the tuned values.
fn verify_tuned(problem: &Problem, text: &str, best: &[f64]) -> Result<(), TuneError> {
    let bad = |m: String| {
        TuneError::Internal(format!("internal error: the tuned scenario does not read back: {m}"))
    };
    let back =
        pmsm_scenario::Document::parse("tuned.toml", text).map_err(|e| bad(e.to_string()))?;
    let cfg = problem::scenario_config(&back).map_err(bad)?;
    pmsm_sim::Simulation::new(cfg).map_err(|e| bad(e.to_string()))?;
    for (g, &x) in problem.gains.iter().zip(best) {
        let v = back.number(&g.path).map_err(bad)?.map(|n| n.value());
        let want = if g.int { x.round() } else { x };
        if v != Some(want) {
            return Err(bad(format!("`{}` reads {v:?}, expected {want}", g.label)));
        }
    }
    Ok(())
}
