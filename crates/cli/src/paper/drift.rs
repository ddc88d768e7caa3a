//! The adaptive law's drift (issue 10): the Fig. 3 adaptive controller over a long run
//! (50 × fig3's duration, 200 s by default) without friction and with the exact
//! integrator, its trace decimated to one row per 0.5 s, for the paper's law (eq. 35, no
//! safeguard) and for each safeguard of the controller core alone (dead zone, leakage,
//! projection). Reported: Ê(t) plotted, Ê at ⅙, ½ and all of the run, the drift rate and
//! the settled flag ([`pmsm_sim::Metrics::e_hat_settled`]); and for fig3-drive, when its
//! Ê would meet its bound at the measured drift rate.

use pmsm_control::{AdaptiveConfig, Switching};
use pmsm_output::PALETTE;
use pmsm_sim::ControllerRun;

use super::*;
use crate::plot::{render_png, render_svg, Figure, Panel, Series};

/// The id of the drift run in metrics.json and the output directory.
pub(super) const DRIFT: &str = "fig3-drift";

/// Length of the drift run in multiples of fig3's duration (4 s → 200 s). Not 600 s: that
/// run costs 2.2 s of CPU (measured, 4 variants, 2026-12-17), which would take `pmsm paper`
/// past its 2 s; the 600 s numbers are in the README (`adaptive_drift` example).
const LENGTH: f64 = 50.0;

/// Trace rows per second of the drift run.
const ROWS_PER_S: f64 = 2.0;

/// The variants: name and the safeguard added to the paper's law (SPEC §2 values, those of
/// fig3-drive).
fn variants(paper: AdaptiveConfig<f64>) -> [(&'static str, AdaptiveConfig<f64>); 4] {
    [
        ("paper (no safeguard)", paper),
        ("dead zone 0.5 rad/s", AdaptiveConfig { dead_zone: Some(0.5), ..paper }),
        ("leakage 0.1 /s", AdaptiveConfig { leakage: Some(0.1), ..paper }),
        ("projection <= 10 A", AdaptiveConfig { e_hat_max: Some(10.0), ..paper }),
    ]
}

/// The drift job: fig3 with the user's `sets`, then no friction, the exact integrator,
/// 50 × its duration, decimated, and the adaptive controller once per variant.
pub(super) fn job(sets: &[String]) -> Result<Job> {
    let b = builtin("fig3")?;
    let base = load_builtin(b, sets)?;
    let cfg = base.config();
    let duration = LENGTH * cfg.timing.duration;
    let decimation = ((1.0 / ROWS_PER_S / cfg.timing.ts).round() as u64).clamp(1, u32::MAX.into());
    let mut all = sets.to_vec();
    all.extend([
        "friction={ kind = \"none\" }".to_string(),
        "timing.integrator=\"exact\"".into(),
        format!("timing.duration={duration}"),
        format!("output.decimation={decimation}"),
    ]);
    let loaded = load_builtin(b, &all)?;
    let mut cfg = loaded.config().clone();
    let adaptive = cfg.controllers.iter().find(|c| c.name == "adaptive").cloned();
    let Some(adaptive) = adaptive else {
        return Err(CliError::Usage(
            "fig3 has no controller named `adaptive` (needed for the drift run)".into(),
        ));
    };
    let ControllerLaw::SlidingMode(law) = &adaptive.law else {
        return Err(CliError::Usage("fig3's `adaptive` is not a sliding-mode controller".into()));
    };
    let Switching::Adaptive(paper) = law.switching else {
        return Err(CliError::Usage("fig3's `adaptive` has no adaptive switching law".into()));
    };
    cfg.controllers = variants(paper)
        .into_iter()
        .map(|(name, a)| {
            let mut c = adaptive.clone();
            c.name = name.into();
            if let ControllerLaw::SlidingMode(s) = &mut c.law {
                s.switching = Switching::Adaptive(a);
            }
            c
        })
        .collect();
    let sim = Simulation::new(cfg).map_err(|e| sim_error(&loaded.doc, e))?;
    let title =
        format!("Fig. 3 adaptive, Ê over {} s (no friction, exact integrator)", num(duration));
    Ok(Job { loaded: Loaded { doc: loaded.doc, sim }, id: DRIFT.into(), title, files: false })
}

/// Ê at time `t` of a decimated trace (the last row at or before t).
fn e_hat_at(run: &ControllerRun, t: f64) -> Option<f64> {
    let tr = &run.trace;
    let i = tr.t().iter().rposition(|&x| x <= t + 1e-9)?;
    tr.e_hat().get(i).copied()
}

/// The measured notes: per variant Ê at ⅙, ½ and the end of the run, its max, drift and
/// flag; for fig3-drive when its Ê would meet its upper bound.
pub(super) fn notes(r: &Results<'_>) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(s) = r.scenario(DRIFT) {
        let t = s.config.n_ticks() as f64 * s.config.timing.ts;
        let parts: Vec<String> = s
            .runs
            .iter()
            .map(|run| {
                let m = &run.metrics;
                let at = |f: f64| e_hat_at(run, f * t).map_or("–".into(), num);
                format!(
                    "{}: Ê = {} / {} / {} A at {} / {} / {} s (max {} A), drift {} A/s, settled {}, peak |u| {} A",
                    run.name,
                    at(1.0 / 6.0),
                    at(0.5),
                    at(1.0),
                    num(t / 6.0),
                    num(t / 2.0),
                    num(t),
                    m.e_hat_max.map_or("–".into(), num),
                    m.e_hat_drift.map_or("–".into(), num),
                    m.e_hat_settled.map_or("–".into(), |b| b.to_string()),
                    num(m.peak_command),
                )
            })
            .collect();
        out.push(format!(
            "Adaptive drift over {} s (fig3, no friction, exact integrator; flag: settled when the running max of Ê grows by ≤ 1 % over the second half): {}.",
            num(t),
            parts.join("; ")
        ));
    }
    if let Some(d) = r.scenario(DRIVE) {
        for run in &d.runs {
            let bound = d.config.controllers.iter().find(|c| c.name == run.name).and_then(|c| {
                match &c.law {
                    ControllerLaw::SlidingMode(s) => match s.switching {
                        Switching::Adaptive(a) => Some(a.e_hat_max),
                        _ => None,
                    },
                    _ => None,
                }
            });
            let (Some(bound), Some(end), Some(drift)) =
                (bound, run.metrics.e_hat_end, run.metrics.e_hat_drift)
            else {
                continue;
            };
            let t = run.metrics.duration;
            let when = match bound {
                _ if drift <= 0.0 => "Ê is not growing: it does not approach its bound".to_string(),
                None => "Ê has no upper bound (no projection)".to_string(),
                Some(hi) if end >= hi => format!("Ê is at its bound {} A", num(hi)),
                Some(hi) => format!(
                    "at that rate Ê would meet its bound Ê_max = {} A at t ≈ {} s (an earliest estimate: the leakage slows Ê as it grows)",
                    num(hi),
                    num(t + (hi - end) / drift)
                ),
            };
            out.push(format!(
                "{DRIVE} {}: Ê = {} A at {} s, drift {} A/s over the second half, settled {}; {when}.",
                run.name,
                num(end),
                num(t),
                num(drift),
                run.metrics.e_hat_settled.map_or("–".into(), |b| b.to_string()),
            ));
        }
    }
    out
}

/// Stages `fig3-drift/e_hat.png` and `.svg`: Ê(t) of every variant, and the safeguarded
/// ones alone (their scale is lost beside the paper's law).
pub(super) fn write(out: &Path, r: &Results<'_>) -> Result<(Written, Staging)> {
    let mut written = Written::default();
    let mut staging = Staging::new();
    let Some(s) = r.scenario(DRIFT) else { return Ok((written, staging)) };
    let series = |skip: usize| -> Vec<Series<'_>> {
        s.runs
            .iter()
            .enumerate()
            .skip(skip)
            .map(|(i, run)| Series {
                label: run.name.clone(),
                t: run.trace.t(),
                y: run.trace.e_hat(),
                color: PALETTE[i % PALETTE.len()],
            })
            .collect()
    };
    let fig = Figure {
        title: s.title.clone(),
        cols: 2,
        panels: vec![
            Panel {
                caption: "(a) Ê(t), every variant".into(),
                y_label: "Ê (A)".into(),
                series: series(0),
            },
            Panel {
                caption: "(b) Ê(t), the safeguards".into(),
                y_label: "Ê (A)".into(),
                series: series(1),
            },
        ],
        panel_size: (600, 300),
    };
    let (png, svg) = rayon::join(|| render_png(&fig), || render_svg(&fig));
    let dir = out.join(DRIFT);
    staging.add(dir.join("e_hat.png"), png?);
    let svg = svg?;
    staging.add(dir.join("e_hat.svg"), svg.clone());
    written.files.extend([format!("{DRIFT}/e_hat.png"), format!("{DRIFT}/e_hat.svg")]);
    written.svg = Some(svg);
    Ok((written, staging))
}
