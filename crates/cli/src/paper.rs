//! `pmsm paper`: the reproduction of the paper's Figs. 3–6, the five claims tested with
//! numbers, and "the paper's controllers in a real drive" (fig3-drive).
//!
//! Runs (all from the embedded built-ins, with the user's `--set` applied to each):
//! * `fig3` … `fig6` as written in `scenarios/` — **with** the paper's friction (eq. 12 as a
//!   Karnopp stick–slip model). **\[assumed\]** The figures use these runs: §5 of the paper
//!   lists the friction parameters (f_e = 2, f_c = 0.95, ω_s = 0.1) among the simulation
//!   parameters, so we take them to be part of the simulated plant.
//! * `fig3-nofriction` … `fig6-nofriction`: the same with `friction = { kind = "none" }`.
//! * `fig3-k3` and `fig3-k3-nofriction`: the adaptive controller of Fig. 3 with
//!   K₃ ∈ {2.5, 5, 10, 20} A·s/rad, for claim 4 (metrics only).
//! * `fig3-drive`: SPEC §4's realistic drive with the Fig. 3 controllers.
//!
//! The claims are qualitative in the paper; each is tested here by a stated metric and a
//! stated threshold ([`claims`]), computed from the runs, never asserted.

use std::path::Path;

use pmsm_sim::{ControllerLaw, Metrics, Simulation, Trace};
use rayon::prelude::*;
use serde_json::Value;

use crate::cli::PaperArgs;
use crate::commands::{json_text, mean_present, metrics_json, metrics_table, num, print};
use crate::error::{CliError, Result};
use crate::report::{Block, Report, Section, Table};
use crate::runs::{simulate, write_scenario, ScenarioRun, Written};
use crate::scenario::{builtin, load_builtin, sim_error, Loaded};
use pmsm_output::{create_dir, write_atomic};

/// The paper's figures, in order.
pub const FIGURES: [&str; 4] = ["fig3", "fig4", "fig5", "fig6"];
/// The drive scenario.
pub const DRIVE: &str = "fig3-drive";
/// K₃ values of the claim-4 sweep, A·s/rad (the paper's value is 5).
pub const K3_SWEEP: [f64; 4] = [2.5, 5.0, 10.0, 20.0];
/// Suffix of the frictionless variants.
pub const NOFRICTION: &str = "-nofriction";

/// Claim 1 threshold: the adaptive controller is "as robust as CVSC" if at every
/// disturbance event the deviation the event causes (`max |e − e(t_event⁻)|`) is at most
/// this factor times CVSC's, plus
/// [`ROBUST_SLACK`].
pub const ROBUST_FACTOR: f64 = 1.5;
/// Claim 1 absolute slack, rad (1 mrad: well below any visible deviation on the paper's plots).
pub const ROBUST_SLACK: f64 = 1e-3;
/// Claims 2 and 4: "no chattering" if the steady-state total variation of the command per
/// second is at most this fraction of CVSC's.
pub const CHATTER_FRACTION: f64 = 0.1;

/// Claim 4: "speeds up the response" if the mean rise time at the largest K₃ of the sweep is
/// at least this fraction shorter than at the smallest (K₃ grows 8× over the sweep).
pub const SPEEDUP: f64 = 0.1;

/// One scenario to run and how to report it.
struct Job {
    loaded: Loaded,
    id: String,
    title: String,
    /// Write CSV traces and plots (not for the K₃ sweep).
    files: bool,
}

fn title_of(loaded: &Loaded, suffix: &str) -> String {
    let d = &loaded.config().description;
    let head = d.split(';').next().unwrap_or(d).trim();
    format!("{head}{suffix}")
}

/// Builds the K₃ sweep from a loaded Fig. 3 scenario: only its adaptive controller, once per
/// K₃, named `K3=<value>`.
fn k3_sweep(base: &Loaded, id: &str, title: &str) -> Result<Job> {
    let mut cfg = base.config().clone();
    let adaptive =
        cfg.controllers.iter().find(|c| c.name == "adaptive").cloned().ok_or_else(|| {
            CliError::Usage(
                "fig3 has no controller named `adaptive` (needed for the K3 sweep)".into(),
            )
        })?;
    cfg.controllers = K3_SWEEP
        .iter()
        .map(|&k3| {
            let mut c = adaptive.clone();
            if let ControllerLaw::SlidingMode(s) = &mut c.law {
                s.k = k3;
            }
            c.name = format!("K3={k3}");
            c
        })
        .collect();
    let sim = Simulation::new(cfg).map_err(|e| sim_error(&base.doc, e))?;
    Ok(Job {
        loaded: Loaded { doc: base.doc.clone(), sim },
        id: id.into(),
        title: title.into(),
        files: false,
    })
}

/// Loads every scenario of the paper (all validation happens here, before anything runs or
/// is written).
fn jobs(sets: &[String]) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    let mut no_friction = sets.to_vec();
    no_friction.push("friction={ kind = \"none\" }".into());
    for fig in FIGURES {
        let b = builtin(fig)?;
        let with = load_builtin(b, sets)?;
        let without = load_builtin(b, &no_friction)?;
        if fig == "fig3" {
            jobs.push(k3_sweep(&with, "fig3-k3", "Fig. 3 adaptive, K3 sweep")?);
            jobs.push(k3_sweep(
                &without,
                "fig3-k3-nofriction",
                "Fig. 3 adaptive, K3 sweep, no friction",
            )?);
        }
        let t_with = title_of(&with, "");
        let t_without = title_of(&without, " (no friction)");
        jobs.push(Job { loaded: with, id: fig.into(), title: t_with, files: true });
        jobs.push(Job {
            loaded: without,
            id: format!("{fig}{NOFRICTION}"),
            title: t_without,
            files: true,
        });
    }
    let drive = load_builtin(builtin(DRIVE)?, sets)?;
    let t = title_of(&drive, "");
    jobs.push(Job { loaded: drive, id: DRIVE.into(), title: t, files: true });
    Ok(jobs)
}

/// `pmsm paper`.
pub fn paper(args: &PaperArgs) -> Result<()> {
    let jobs = jobs(&args.set.set)?;
    let runs: Vec<(ScenarioRun, bool)> = jobs
        .par_iter()
        .map(|j| simulate(&j.loaded, &j.id, &j.title).map(|r| (r, j.files)))
        .collect::<Result<_>>()?;
    let results = Results::new(runs.iter().map(|(r, _)| r).collect());
    let verdicts = claims(&results);
    let notes = notes(&results);

    // Only now, with every run complete, is anything written.
    let out = &args.out;
    create_dir(out)?;
    let written: Vec<Written> = runs
        .par_iter()
        .filter(|(_, files)| *files)
        .map(|(r, _)| write_scenario(out, r, true))
        .collect::<Result<_>>()?;
    let all: Vec<&ScenarioRun> = runs.iter().map(|(r, _)| r).collect();
    let mut json = metrics_json(&all)?;
    add_derived(&mut json, &results);
    write_atomic(&out.join("metrics.json"), json_text(&json)?.as_bytes())?;

    let report = build_report(&results, &verdicts, &notes, &written, out);
    write_atomic(&out.join("summary.md"), report.to_markdown(true).as_bytes())?;
    write_atomic(&out.join("report.html"), report.to_html().as_bytes())?;
    print(&report.to_markdown(false));
    print(&format!(
        "\nWrote {} files under {}\n",
        written.iter().map(|w| w.files.len()).sum::<usize>() + 3,
        out.display()
    ));
    Ok(())
}

/// The runs, by id.
pub struct Results<'a> {
    runs: Vec<&'a ScenarioRun>,
}

impl<'a> Results<'a> {
    fn new(runs: Vec<&'a ScenarioRun>) -> Self {
        Results { runs }
    }

    fn scenario(&self, id: &str) -> Option<&'a ScenarioRun> {
        self.runs.iter().copied().find(|r| r.id == id)
    }

    fn metrics(&self, id: &str, controller: &str) -> Option<&'a Metrics> {
        self.scenario(id).and_then(|s| s.get(controller)).map(|r| &r.metrics)
    }
}

// ---------------------------------------------------------------------------------------
// Measures derived from traces (beyond the simulator's metrics)
// ---------------------------------------------------------------------------------------

/// Rows that are "quiet": at least `quiet_after` seconds after the start, the last reference
/// step and the last event (the simulator's definition for its steady chattering metrics).
fn quiet_rows(trace: &Trace, m: &Metrics, quiet_after: f64) -> Vec<bool> {
    let mut marks: Vec<f64> =
        m.steps.iter().map(|s| s.time).chain(m.events.iter().map(|e| e.time)).collect();
    marks.push(0.0);
    marks.sort_by(f64::total_cmp);
    let mut last = 0.0;
    let mut i = 0;
    trace
        .t
        .iter()
        .map(|&t| {
            while let Some(&next) = marks.get(i) {
                if next <= t + 1e-12 {
                    last = next;
                    i += 1;
                } else {
                    break;
                }
            }
            t - last >= quiet_after - 1e-12
        })
        .collect()
}

/// Position ripple: RMS over the quiet rows of the error `e = θ_d − θ` after the same
/// first-order high-pass the simulator applies to the command (cut-off `fc` Hz,
/// `y_k = a(y_{k−1} + e_k − e_{k−1})`, `a = τ/(τ + T_s)`, `τ = 1/(2π f_c)`), rad.
/// `None` if no row is quiet.
pub fn position_ripple(trace: &Trace, m: &Metrics, quiet_after: f64, fc: f64) -> Option<f64> {
    let quiet = quiet_rows(trace, m, quiet_after);
    let ts = trace.ts * f64::from(trace.decimation.max(1));
    let tau = 1.0 / (2.0 * std::f64::consts::PI * fc);
    let a = tau / (tau + ts);
    let (mut y, mut prev, mut sum, mut n) = (0.0, None::<f64>, 0.0, 0usize);
    for ((&r, &x), &q) in trace.theta_ref.iter().zip(&trace.theta).zip(&quiet) {
        let e = r - x;
        y = match prev {
            Some(p) => a * (y + e - p),
            None => 0.0,
        };
        prev = Some(e);
        if q {
            sum += y * y;
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// How much of a sliding-mode command each term supplies: `u = u_eq + u_sw + K s`, the
/// command before the output limit (eqs. 22, 39–42).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shares {
    /// ∫|u_eq| dt / Σ (eq. 39).
    pub u_eq: f64,
    /// ∫|u_sw| dt / Σ, `u_sw` = `Q sgn(s)`, `Ê sgn(s)`, … (the reaching law).
    pub switching: f64,
    /// ∫|K s| dt / Σ.
    pub proportional: f64,
}

/// Splits a sliding-mode command into its terms as the controller reported them (the
/// trace's `u_eq`, `u_sw`, `u_ks` columns, from its telemetry); `None` for controllers that
/// report none (NaN columns). Σ = ∫(|u_eq| + |u_sw| + |K s|) dt over the rows where `quiet`
/// says so (all rows with `None`).
pub fn shares(trace: &Trace, quiet: Option<&[bool]>) -> Option<Shares> {
    let (mut a_eq, mut a_sw, mut a_k) = (0.0, 0.0, 0.0);
    let terms = trace.u_eq.iter().zip(&trace.u_sw).zip(&trace.u_ks);
    for (i, ((&u_eq, &u_sw), &u_ks)) in terms.enumerate() {
        if quiet.is_some_and(|q| !q.get(i).copied().unwrap_or(false)) {
            continue;
        }
        if !(u_eq.is_finite() && u_sw.is_finite() && u_ks.is_finite()) {
            continue;
        }
        a_eq += u_eq.abs();
        a_sw += u_sw.abs();
        a_k += u_ks.abs();
    }
    let total = a_eq + a_sw + a_k;
    (total > 0.0).then(|| Shares {
        u_eq: a_eq / total,
        switching: a_sw / total,
        proportional: a_k / total,
    })
}

/// Adds the trace-derived measures to `metrics.json`, under `"derived"` in each
/// controller's object: `position_ripple_steady` (rad) and, for sliding-mode controllers,
/// `shares` and `shares_steady` (fractions of ∫|term| dt).
fn add_derived(json: &mut Value, results: &Results<'_>) {
    for s in &results.runs {
        let m_cfg = &s.config.metrics;
        for r in &s.runs {
            let Some(obj) =
                json.get_mut(&s.id).and_then(|v| v.get_mut(&r.name)).and_then(Value::as_object_mut)
            else {
                continue;
            };
            let quiet = quiet_rows(&r.trace, &r.metrics, m_cfg.quiet_after);
            let share_json = |sh: Option<Shares>| {
                sh.map_or(Value::Null, |x| {
                    serde_json::json!({ "u_eq": x.u_eq, "switching": x.switching, "proportional": x.proportional })
                })
            };
            let derived = serde_json::json!({
                "position_ripple_steady": position_ripple(&r.trace, &r.metrics, m_cfg.quiet_after, m_cfg.hp_cutoff),
                "shares": share_json(shares(&r.trace, None)),
                "shares_steady": share_json(shares(&r.trace, Some(&quiet))),
            });
            obj.insert("derived".into(), derived);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Claims
// ---------------------------------------------------------------------------------------

/// The verdict on one claim for one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// The measured values, in words.
    pub values: String,
    /// Whether the claim holds by the stated criterion (`None`: could not be evaluated).
    pub holds: Option<bool>,
}

/// One of the paper's claims, evaluated with and without friction.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// Number 1–5 (SPEC §3).
    pub number: u8,
    /// The claim, in the paper's words (abridged).
    pub text: &'static str,
    /// The metric and threshold that test it.
    pub test: String,
    /// With friction (the figures' variant).
    pub with_friction: Verdict,
    /// Without friction.
    pub without_friction: Verdict,
}

fn verdict_word(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "holds",
        Some(false) => "does not hold",
        None => "not evaluated",
    }
}

fn mrad(x: f64) -> String {
    format!("{} mrad", num(x * 1e3))
}

fn ms(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), |v| format!("{} ms", num(v * 1e3)))
}

fn mean_rise(m: &Metrics) -> Option<f64> {
    mean_present(m.steps.iter().map(|s| s.rise_time)).0
}

fn mean_settling(m: &Metrics) -> Option<f64> {
    mean_present(m.steps.iter().map(|s| s.settling_time)).0
}

/// Claim 1: per disturbance event, the deviation the event causes, `max |e − e(t_event⁻)|`
/// over the event window ([`pmsm_sim::EventMetrics::peak_deviation`]), adaptive against
/// CVSC. The steady error each controller holds under the new conditions (at the end of the
/// event window) is reported beside it as a separate observation, with the error
/// `T_L/(K_t·K₃·C)` that the adaptive law's K₃·s term needs to carry the load `T_L` alone
/// (s = T_L/(K_t·K₃) on the surface s = C·e + ė with ė = 0); it does not decide the claim.
fn claim1(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict { values: format!("{fig3}: adaptive or CVSC missing"), holds: None };
    };
    if a.events.is_empty() || a.events.len() != c.events.len() {
        return Verdict { values: "no disturbance events to compare".into(), holds: None };
    }
    let mut parts = Vec::new();
    let mut holds = true;
    for (ea, ec) in a.events.iter().zip(&c.events) {
        let ok = ea.peak_deviation <= ROBUST_FACTOR * ec.peak_deviation + ROBUST_SLACK;
        holds &= ok;
        parts.push(format!(
            "event at {} s: deviation caused adaptive {} vs CVSC {}, recovery {} vs {}",
            num(ea.time),
            mrad(ea.peak_deviation),
            mrad(ec.peak_deviation),
            ms(ea.recovery_time),
            ms(ec.recovery_time)
        ));
    }
    let held: Vec<String> = a
        .events
        .iter()
        .zip(&c.events)
        .map(|(ea, ec)| {
            format!(
                "after the {} s event adaptive {} vs CVSC {}",
                num(ea.time),
                mrad(ea.steady_error.abs()),
                mrad(ec.steady_error.abs())
            )
        })
        .collect();
    let mut note = format!(
        "separately, not part of the criterion: steady |e| at the end of each event window: {}",
        held.join(", ")
    );
    if let Some(expected) = k3_load_error(r, fig3) {
        note.push_str(&format!(
            " (the adaptive law keeps K₃·s carrying the load: T_L/(K_t·K₃·C) = {})",
            mrad(expected)
        ));
    }
    parts.push(note);
    Verdict { values: parts.join("; "), holds: Some(holds) }
}

/// `T_L/(K_t·K₃·C)`, rad: the error at which the adaptive controller's K₃·s term alone
/// carries the largest load torque of the run (true K_t of the plant, K₃ and C of the
/// controller). `None` without a load or an adaptive sliding-mode controller.
fn k3_load_error(r: &Results<'_>, id: &str) -> Option<f64> {
    let s = r.scenario(id)?;
    let run = s.get("adaptive")?;
    let law = &s.config.controllers.iter().find(|c| c.name == "adaptive")?.law;
    let ControllerLaw::SlidingMode(cfg) = law else { return None };
    let tl = run.trace.load_torque.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
    (tl > 0.0).then(|| tl / (s.config.motor.kt() * cfg.k * cfg.c))
}

fn chatter(m: &Metrics) -> Option<f64> {
    m.tv_per_s_steady
}

fn ripple(r: &Results<'_>, id: &str, name: &str) -> Option<f64> {
    let s = r.scenario(id)?;
    let run = s.get(name)?;
    position_ripple(
        &run.trace,
        &run.metrics,
        s.config.metrics.quiet_after,
        s.config.metrics.hp_cutoff,
    )
}

fn claim2(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict { values: format!("{fig3}: adaptive or CVSC missing"), holds: None };
    };
    let (Some(tva), Some(tvc)) = (chatter(a), chatter(c)) else {
        return Verdict { values: "no quiet rows".into(), holds: None };
    };
    let (Some(ra), Some(rc)) = (ripple(r, fig3, "adaptive"), ripple(r, fig3, "CVSC")) else {
        return Verdict { values: "no quiet rows".into(), holds: None };
    };
    let holds = tva <= CHATTER_FRACTION * tvc && ra <= rc;
    Verdict {
        values: format!(
            "steady TV(u)/s adaptive {} A/s vs CVSC {} A/s ({} %); HF RMS u {} vs {} A; position ripple {} vs {} µrad",
            num(tva),
            num(tvc),
            num(100.0 * tva / tvc.max(f64::MIN_POSITIVE)),
            num(a.hf_rms_steady.unwrap_or(f64::NAN)),
            num(c.hf_rms_steady.unwrap_or(f64::NAN)),
            num(ra * 1e6),
            num(rc * 1e6)
        ),
        holds: Some(holds),
    }
}

fn claim3(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict { values: format!("{fig3}: adaptive or CVSC missing"), holds: None };
    };
    let (Some(ra), Some(rc)) = (mean_rise(a), mean_rise(c)) else {
        return Verdict { values: "a step did not reach 90 %".into(), holds: None };
    };
    Verdict {
        values: format!(
            "mean rise time adaptive {} vs CVSC {}; mean 2 % settling {} vs {}",
            ms(Some(ra)),
            ms(Some(rc)),
            ms(mean_settling(a)),
            ms(mean_settling(c))
        ),
        holds: Some(ra < rc),
    }
}

fn claim4(r: &Results<'_>, sweep: &str, fig3: &str) -> Verdict {
    let Some(s) = r.scenario(sweep) else {
        return Verdict { values: format!("{sweep} missing"), holds: None };
    };
    let Some(cvsc_tv) = r.metrics(fig3, "CVSC").and_then(chatter) else {
        return Verdict { values: "CVSC chattering not available".into(), holds: None };
    };
    let mut parts = Vec::new();
    let mut rises = Vec::new();
    let mut quiet_ok = true;
    for run in &s.runs {
        let rise = mean_rise(&run.metrics);
        let tv = chatter(&run.metrics);
        rises.push(rise);
        quiet_ok &= tv.is_some_and(|tv| tv <= CHATTER_FRACTION * cvsc_tv);
        parts.push(format!(
            "{}: rise {}, steady TV(u)/s {} A/s",
            run.name,
            ms(rise),
            tv.map_or("–".into(), num)
        ));
    }
    // "Speeds up the response": the largest K₃ must cut the rise time of the smallest by a
    // visible margin, not by rounding noise.
    let faster = match (rises.first().copied().flatten(), rises.last().copied().flatten()) {
        (Some(slow), Some(fast)) => fast <= (1.0 - SPEEDUP) * slow,
        _ => false,
    };
    parts.push(format!("CVSC steady TV(u)/s {} A/s", num(cvsc_tv)));
    if let Some(c) = s.config.controllers.first().and_then(|c| match &c.law {
        ControllerLaw::SlidingMode(cfg) => Some(cfg.c),
        _ => None,
    }) {
        parts.push(format!(
            "on the surface s = 0 the error decays as e^(−Ct), whose 10–90 % rise time ln 9 / C = {} does not depend on K₃",
            ms(Some(9f64.ln() / c))
        ));
    }
    Verdict { values: parts.join("; "), holds: Some(faster && quiet_ok) }
}

fn claim5(r: &Results<'_>, fig6: &str) -> Verdict {
    let (Some(a), Some(p)) = (r.metrics(fig6, "adaptive"), r.metrics(fig6, "PID")) else {
        return Verdict { values: format!("{fig6}: adaptive or PID missing"), holds: None };
    };
    let peak = |m: &Metrics| m.events.first().map(|e| e.peak_deviation);
    let (Some(pa), Some(pp)) = (peak(a), peak(p)) else {
        return Verdict { values: "no disturbance event".into(), holds: None };
    };
    Verdict {
        values: format!(
            "IAE adaptive {} vs PID {} rad·s; deviation caused by the 1.5 s change {} vs {}; ITAE {} vs {} rad·s²",
            num(a.iae),
            num(p.iae),
            mrad(pa),
            mrad(pp),
            num(a.itae),
            num(p.itae)
        ),
        holds: Some(a.iae < p.iae && pa < pp),
    }
}

/// Evaluates the five claims of SPEC §3 with and without friction.
pub fn claims(r: &Results<'_>) -> Vec<Claim> {
    let nf = |id: &str| format!("{id}{NOFRICTION}");
    vec![
        Claim {
            number: 1,
            text: "The adaptive two-phase VSC is as robust as CVSC to the load step and the parameter change (Fig. 3)",
            test: format!(
                "Fig. 3, each disturbance event (T_L = 2 N·m at 0.5 s, B → 5B at 2.5 s): deviation the event causes, max |e − e(t_event⁻)| over the event window (to the next step or event), e(t_event⁻) the error at the last sample before it; holds if adaptive ≤ {ROBUST_FACTOR} × CVSC + {} mrad for every event",
                ROBUST_SLACK * 1e3
            ),
            with_friction: claim1(r, "fig3"),
            without_friction: claim1(r, &nf("fig3")),
        },
        Claim {
            number: 2,
            text: "Unlike CVSC, it shows no chattering in the control effort and no ripple in the position (Fig. 3)",
            test: format!(
                "Fig. 3, quiet rows (≥ 0.3 s after any step/event): total variation of i_q* per second and RMS of the 100 Hz high-passed position error; holds if adaptive TV/s ≤ {} % of CVSC's and adaptive ripple ≤ CVSC's",
                CHATTER_FRACTION * 100.0
            ),
            with_friction: claim2(r, "fig3"),
            without_friction: claim2(r, &nf("fig3")),
        },
        Claim {
            number: 3,
            text: "It responds faster than CVSC (Fig. 3)",
            test: "Fig. 3: mean 10–90 % rise time over the four steps; holds if adaptive < CVSC".into(),
            with_friction: claim3(r, "fig3"),
            without_friction: claim3(r, &nf("fig3")),
        },
        Claim {
            number: 4,
            text: "A larger K₃ speeds up the response without adding chattering",
            test: format!(
                "Fig. 3 adaptive with K₃ = 2.5, 5, 10, 20 A·s/rad: mean rise time and steady TV(u)/s; holds if the rise time at K₃ = 20 is at least {} % shorter than at K₃ = 2.5 and every TV/s ≤ {} % of CVSC's",
                SPEEDUP * 100.0,
                CHATTER_FRACTION * 100.0
            ),
            with_friction: claim4(r, "fig3-k3", "fig3"),
            without_friction: claim4(r, &nf("fig3-k3"), &nf("fig3")),
        },
        Claim {
            number: 5,
            text: "It beats PID when the nominal case changes to the disturbed case at 1.5 s (Fig. 6)",
            test: "Fig. 6: IAE over the run and the deviation caused by the 1.5 s change, max |e − e(1.5 s⁻)| over its window; holds if adaptive < PID on both".into(),
            with_friction: claim5(r, "fig6"),
            without_friction: claim5(r, &nf("fig6")),
        },
    ]
}

/// The claims as a table.
pub fn claims_table(claims: &[Claim]) -> Table {
    let mut t = Table::new([
        "#",
        "claim",
        "metric and criterion",
        "values with friction (figures)",
        "with friction",
        "values without friction",
        "without friction",
    ]);
    for c in claims {
        t.push([
            c.number.to_string(),
            c.text.to_string(),
            c.test.clone(),
            c.with_friction.values.clone(),
            verdict_word(c.with_friction.holds).to_string(),
            c.without_friction.values.clone(),
            verdict_word(c.without_friction.holds).to_string(),
        ]);
    }
    t
}

// ---------------------------------------------------------------------------------------
// Measured notes and the report
// ---------------------------------------------------------------------------------------

/// The measured notes the SPEC asks for: the command scale, Ê's growth, and whether K₃ s
/// does most of the work.
fn notes(r: &Results<'_>) -> Vec<String> {
    let mut out = Vec::new();
    for id in ["fig3".to_string(), format!("fig3{NOFRICTION}")] {
        let Some(s) = r.scenario(&id) else { continue };
        let Some(run) = s.get("adaptive") else { continue };
        let Some(law) = s.config.controllers.iter().find(|c| c.name == "adaptive").map(|c| &c.law)
        else {
            continue;
        };
        let (k3, c) = match law {
            ControllerLaw::SlidingMode(cfg) => (cfg.k, cfg.c),
            _ => continue,
        };
        let step = run.metrics.steps.first().map_or(0.0, |st| (st.to - st.from).abs());
        let m = &run.metrics;
        out.push(format!(
            "{id}: peak command of the adaptive controller {} A, against K₃·C·|Δθ_d| = {}·{}·{} = {} A expected at a step (the paper's gains assume an unlimited current source: the Table 1 motor is rated 3.71 A). Ê ends at {} A (max {} A) after 4 s: with γ = 2000 it grows by {} A/s per rad/s of |s|.",
            num(m.peak_command),
            num(k3),
            num(c),
            num(step),
            num(k3 * c * step),
            m.e_hat_end.map_or("–".into(), num),
            m.e_hat_max.map_or("–".into(), num),
            num(0.6732 / 1.32e-3 / 2000.0),
        ));
        let quiet = quiet_rows(&run.trace, m, s.config.metrics.quiet_after);
        if let (Some(all), Some(steady)) =
            (shares(&run.trace, None), shares(&run.trace, Some(&quiet)))
        {
            let verdict = if all.proportional > 0.5 {
                "K₃ s does most of the work"
            } else {
                "K₃ s does not do most of the work"
            };
            out.push(format!(
                "{id}: share of ∫|term| dt in u = u_eq + Ê sgn(s) + K₃ s over the whole run: u_eq {} %, Ê sgn(s) {} %, K₃ s {} % — {verdict}; in the quiet rows: u_eq {} %, Ê sgn(s) {} %, K₃ s {} %.",
                num(100.0 * all.u_eq),
                num(100.0 * all.switching),
                num(100.0 * all.proportional),
                num(100.0 * steady.u_eq),
                num(100.0 * steady.switching),
                num(100.0 * steady.proportional),
            ));
        }
    }
    if let Some(d) = r.scenario(DRIVE) {
        let parts: Vec<String> = d
            .runs
            .iter()
            .map(|run| {
                let moves = &run.metrics.moves;
                let settling = if moves.is_empty() {
                    "no planned moves".to_string()
                } else {
                    let (mean, settled, total) =
                        mean_present(moves.iter().map(|m| m.settling_after_end));
                    format!(
                        "2 % settling after the planned move ends {} ms (mean over the {settled} of {total} moves that settle), peak error during moves {}",
                        mean.map_or("–".into(), |t| num(1e3 * t)),
                        mrad(moves.iter().map(|m| m.peak_error).fold(0.0, f64::max))
                    )
                };
                format!(
                    "{}: IAE {} rad·s, max |e| {}, {settling}, clipped {} % of samples, steady TV(u)/s {} A/s",
                    run.name,
                    num(run.metrics.iae),
                    mrad(run.metrics.max_abs_error),
                    num(100.0 * run.metrics.saturated_fraction),
                    run.metrics.tv_per_s_steady.map_or("–".into(), num)
                )
            })
            .collect();
        out.push(format!(
            "The paper's controllers in a real drive ({DRIVE}): {}.",
            parts.join("; ")
        ));
    }
    out
}

/// Every assumption behind the runs (SPEC §§1–4 \[assumed\], and the CLI's own).
pub fn assumptions() -> Vec<String> {
    [
        "Controller sampled at T_s = 100 µs with zero-order hold; plant integrated by fixed-step RK4 at 10 µs; run length 4 s (the paper gives none of these).",
        "Paper mode: ideal current source, i_q = i_q*, no current limit (the paper's gains need it: a 4 rad step commands ≈ 2000 A).",
        "Pole pairs P = 2, from K_t = 1.5·P·λ_af with Table 1's K_t = 0.6732 N·m/A and λ_af = 0.2244 Wb.",
        "The controllers' nominal model is Table 1 (Ĵ, B̂, K̂_t) with T̂_L = 0 in u_eq (eq. 39): the load is the unknown disturbance.",
        "Adaptation law eq. 35, dÊ/dt = (1/γ)|s|·K̂_t/Ĵ with γ = 2000 (the text's \"according to (29)\" means (35)), Ê(0) = 0, forward Euler at T_s; no safeguards in paper mode.",
        "sgn(0) = 0 in every switching law.",
        "Fig. 3: square wave 0 → 4 rad, period 2 s, starting at 4 rad (\"two cycles of step commands\"); T_L = 2 N·m from 0.5 s; B → 5B from 2.5 s.",
        "Fig. 4: θ_d = 4 sin(2π·0.5·t) rad; Fig. 5: ±4 rad square wave, period 2 s; both on the nominal plant (no events).",
        "Fig. 6: T_L = 2 N·m from t = 0, and at 1.5 s T_L → 3 N·m, J → 10J, B → 10B; reference as in Fig. 3. PID derivative on the measurement, unfiltered (no impulse at the reference steps).",
        "Friction: eq. 12 read as the Stribeck law [f_c + (f_e − f_c)e^{−(ω/ω_s)²}] sgn(ω) + Bω (the printed Bω inside sign() is a typo), f_e = 2 N·m, f_c = 0.95 N·m, ω_s = 0.1 rad/s, simulated as a Karnopp stick–slip model so that the rotor really sticks.",
        "The figures use the runs WITH friction, because §5 lists the friction parameters among the simulation parameters; every figure is also run without friction and both are reported.",
        "Events take effect at the first sample at or after their time (here exactly on a sample).",
        "The claims are qualitative in the paper; the metrics and thresholds that test them (in the claims table) are this project's.",
        "fig3-drive (SPEC §4): dq model with PI current loops at 20 kHz, V_dc = 300 V (|u| ≤ V_dc/√3), one-sample computation delay, current limit 3× rated = 11.1 A (also the controllers' output limit), 4096-count encoder with a 100 Hz PLL speed estimator, seeded noise (θ 0.2 mrad, currents 20 mA), trapezoidal moves (40 rad/s, 2000 rad/s²) instead of steps, adaptive safeguards on (dead zone 0.5 rad/s, leakage 0.1 1/s, Ê ∈ [0, 10] A, frozen while clipped), and the drive's supervisor (following error ≤ 2π rad, |ω| ≤ 200 rad/s, watchdog 1 ms; a trip would stop the run).",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn build_report(
    r: &Results<'_>,
    claims: &[Claim],
    notes: &[String],
    written: &[Written],
    out: &Path,
) -> Report {
    let ids = |suffix: &str| -> Vec<&ScenarioRun> {
        FIGURES.iter().filter_map(|f| r.scenario(&format!("{f}{suffix}"))).collect()
    };
    let sweep: Vec<&ScenarioRun> = ["fig3-k3".to_string(), format!("fig3-k3{NOFRICTION}")]
        .iter()
        .filter_map(|id| r.scenario(id))
        .collect();
    let drive: Vec<&ScenarioRun> = r.scenario(DRIVE).into_iter().collect();
    let mut figures = Vec::new();
    for w in written {
        let Some(svg) = &w.svg else { continue };
        let Some(png) = w.files.iter().find(|f| f.ends_with(".png")) else { continue };
        let id = png.split('/').next().unwrap_or("");
        if id.ends_with(NOFRICTION) {
            continue;
        }
        let title = r.scenario(id).map_or_else(String::new, |s| s.title.clone());
        let caption = if id == DRIVE {
            format!("The paper's controllers in a real drive — {title}")
        } else {
            format!("{title} (with friction)")
        };
        figures.push(Block::Figure { caption, png: png.clone(), svg: svg.clone() });
    }
    let mut files: Vec<String> = written.iter().flat_map(|w| w.files.iter().cloned()).collect();
    files.extend(["metrics.json".to_string(), "summary.md".into(), "report.html".into()]);
    let holds =
        |f: fn(&Claim) -> Option<bool>| claims.iter().filter(|c| f(c) == Some(true)).count();
    let band = r.scenario("fig3").map_or(pmsm_sim::MetricsConfig::default().recovery_band, |s| {
        s.config.metrics.recovery_band
    });
    Report {
        title: "Reproduction of Sayed Ahmed, Zhang & Wu (2008): adaptive two-phase sliding-mode position control of a PMSM".into(),
        sections: vec![
            Section {
                heading: "Summary".into(),
                blocks: vec![Block::Text(format!(
                    "Figs. 3–6 of the paper re-simulated with the Table 1 motor (with the paper's friction, as used for the figures, and without), the paper's five claims tested with numbers, and the same controllers in a realistic drive. With friction {} of {} claims hold by the stated criteria; without friction {} of {}. Output directory: {}.",
                    holds(|c| c.with_friction.holds),
                    claims.len(),
                    holds(|c| c.without_friction.holds),
                    claims.len(),
                    out.display()
                ))],
            },
            Section { heading: "The paper's claims".into(), blocks: vec![Block::Table(claims_table(claims))] },
            Section { heading: "Measured notes".into(), blocks: vec![Block::List(notes.to_vec())] },
            Section {
                heading: "Metrics: the figures (with friction)".into(),
                blocks: vec![Block::Table(metrics_table(&ids("")))],
            },
            Section {
                heading: "Metrics: the figures without friction".into(),
                blocks: vec![Block::Table(metrics_table(&ids(NOFRICTION)))],
            },
            Section { heading: "Metrics: K₃ sweep (claim 4)".into(), blocks: vec![Block::Table(metrics_table(&sweep))] },
            Section {
                heading: "The paper's controllers in a real drive".into(),
                blocks: vec![
                    Block::Text("fig3-drive: the Fig. 3 comparison with dq current loops, an 11.1 A current limit, a 4096-count encoder, noise and planned moves (SPEC §4). The paper's gains were designed for an ideal current source; here every controller is clipped to 3× rated current.".into()),
                    Block::Table(metrics_table(&drive)),
                ],
            },
            Section { heading: "Figures".into(), blocks: figures },
            Section { heading: "Assumptions".into(), blocks: vec![Block::List(assumptions())] },
            Section {
                heading: "Metric definitions".into(),
                blocks: vec![Block::List(vec![
                    "e = θ_d − θ (rad); IAE = ∫|e| dt; rise time 10–90 % and 2 % settling per reference step; overshoot in % of the step.".into(),
                    format!("Per disturbance event, over its window (from the event to the next step or event): deviation caused = max |e − e(t_event⁻)|, with e(t_event⁻) the error at the last sample before the event; recovery time = from the event until |e − e(t_event⁻)| stays within {} (the recovery band; – if it is still outside at the window's end); steady error = e at the window's last sample; peak |e| in the window (includes any error held before the event).", mrad(band)),
                    "Command u = i_q* (A). TV(u)/s steady: Σ|Δu| per second over the quiet rows (≥ 0.3 s after the start, any step and any event). HF RMS: RMS of u after a 100 Hz first-order high-pass over the quiet rows.".into(),
                    "Position ripple (derived): RMS over the quiet rows of e after the same 100 Hz high-pass.".into(),
                    "Shares (derived): ∫|term| dt of each term of u = u_eq + u_sw + K s (the command before the output limit), each term as the controller reports it (trace columns u_eq, u_sw, u_ks).".into(),
                ])],
            },
            Section { heading: "Files".into(), blocks: vec![Block::List(files)] },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(t: &[f64], r: &[f64], th: &[f64]) -> Trace {
        let mut tr = Trace::new(1);
        tr.ts = t.get(1).copied().unwrap_or(1.0) - t.first().copied().unwrap_or(0.0);
        tr.t = t.to_vec();
        tr.theta_ref = r.to_vec();
        tr.theta = th.to_vec();
        tr
    }

    fn metrics_with_marks(steps: &[f64]) -> Metrics {
        let m = Metrics {
            duration: 0.0,
            iae: 0.0,
            ise: 0.0,
            itae: 0.0,
            max_abs_error: 0.0,
            final_error: 0.0,
            steps: steps
                .iter()
                .map(|&time| pmsm_sim::StepMetrics {
                    time,
                    from: 0.0,
                    to: 1.0,
                    rise_time: None,
                    overshoot: 0.0,
                    settling_time: None,
                    steady_state_error: 0.0,
                })
                .collect(),
            events: vec![],
            moves: vec![],
            peak_command: 0.0,
            rms_command: 0.0,
            copper_loss: 0.0,
            tv_per_s: 0.0,
            tv_per_s_steady: None,
            hf_rms: 0.0,
            hf_rms_steady: None,
            steady_time: 0.0,
            e_hat_end: None,
            e_hat_max: None,
            e_hat_drift: None,
            saturated_fraction: 0.0,
            fault_rows: 0,
        };
        m
    }

    #[test]
    fn quiet_rows_follow_the_last_mark() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let tr = trace(&t, &[0.0; 10], &[0.0; 10]);
        let q = quiet_rows(&tr, &metrics_with_marks(&[4.0]), 2.0);
        // Marks at 0 and 4: quiet from 2 to 3 and from 6 on.
        assert_eq!(q, [false, false, true, true, false, false, true, true, true, true]);
    }

    #[test]
    fn ripple_of_a_fast_square_wave_is_near_its_amplitude_and_zero_for_a_constant() {
        // e alternates ±1 mrad each sample (5 kHz at 10 kHz sampling): a 100 Hz high-pass
        // passes it almost unchanged, so the RMS is ≈ 1 mrad.
        let n = 20_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
        let th: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 1e-3 } else { -1e-3 }).collect();
        let tr = trace(&t, &vec![0.0; n], &th);
        let m = metrics_with_marks(&[]);
        let r = position_ripple(&tr, &m, 0.3, 100.0).unwrap();
        assert!((r - 1e-3).abs() < 0.05e-3, "{r}");
        let flat = trace(&t, &vec![4.0; n], &vec![3.99; n]);
        assert!(position_ripple(&flat, &m, 0.3, 100.0).unwrap() < 1e-12);
    }

    #[test]
    fn shares_come_from_the_reported_terms_not_the_clipped_command() {
        // The controller reported u_eq = 3, u_sw = Ê sgn(s) = 1, K s = 10 (sum 14 A, the
        // command before the limit) and the drive clipped the command to 11.1 A: the shares
        // are 3/14, 1/14, 10/14, whatever the sent command (a re-derivation from the clipped
        // i_q* would give u_eq = 11.1 − 1 − 10 = 0.1 A instead).
        let mut tr = Trace::new(1);
        tr.t = vec![0.0, 1.0, 2.0];
        tr.iq_ref = vec![11.1, 11.1, 11.1];
        tr.u_eq = vec![3.0, 3.0, f64::NAN];
        tr.u_sw = vec![1.0, 1.0, 1.0];
        tr.u_ks = vec![10.0, 10.0, 10.0];
        let sh = shares(&tr, None).unwrap();
        assert!((sh.u_eq - 3.0 / 14.0).abs() < 1e-12);
        assert!((sh.switching - 1.0 / 14.0).abs() < 1e-12);
        assert!((sh.proportional - 10.0 / 14.0).abs() < 1e-12);
        // Only the quiet rows: the second one alone, with a negative command (|term|).
        tr.u_eq[1] = -6.0;
        let sh = shares(&tr, Some(&[false, true, true])).unwrap();
        assert!((sh.u_eq - 6.0 / 17.0).abs() < 1e-12);
        // A controller that reports no terms (PID: NaN columns) has no shares.
        tr.u_eq = vec![f64::NAN; 3];
        assert!(shares(&tr, None).is_none());
    }
}
