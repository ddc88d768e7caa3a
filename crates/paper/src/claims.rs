//! The paper's five claims, each tested by a stated metric and threshold (SPEC §3).

use pmsm_output::{mean_present, num, Table};
use pmsm_sim::{ControllerLaw, Metrics};

use crate::{
    position_ripple, Results, CHATTER_FRACTION, K3_ID, NOFRICTION, ROBUST_FACTOR, ROBUST_SLACK,
    SPEEDUP,
};

/// The verdict on one claim for one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// The key number the verdict rests on, in a few words (the reason when `holds` is
    /// `None`).
    pub key: String,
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

impl Verdict {
    /// A claim that could not be evaluated, and why.
    fn none(why: impl Into<String>) -> Self {
        let why = why.into();
        Verdict { key: why.clone(), values: why, holds: None }
    }
}

/// The verdict in words: holds, does not hold, not evaluated.
pub fn verdict_word(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "holds",
        Some(false) => "does not hold",
        None => "not evaluated",
    }
}

/// An angle in rad, printed in mrad.
pub fn mrad(x: f64) -> String {
    format!("{} mrad", num(x * 1e3))
}

/// A time in s, printed in ms (`–` when absent).
pub fn ms(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), |v| format!("{} ms", num(v * 1e3)))
}

/// Mean 10–90 % rise time over the reference steps that reached 90 %, s.
pub fn mean_rise(m: &Metrics) -> Option<f64> {
    mean_present(m.steps.iter().map(|s| s.rise_time)).0
}

/// Mean 2 % settling time over the steps that settled, s.
pub fn mean_settling(m: &Metrics) -> Option<f64> {
    mean_present(m.steps.iter().map(|s| s.settling_time)).0
}

/// Claim 1: per disturbance event, the deviation the event causes, `max |e − e(t_event⁻)|`
/// over the event window ([`pmsm_sim::EventMetrics::peak_deviation`]), adaptive against
/// CVSC. The steady error each controller holds under the new conditions (at the end of the
/// event window) is reported beside it as a separate observation, with the error
/// `T_L/(K_t·K₃·C)` that the adaptive law's K₃·s term needs to carry the load `T_L` alone
/// (s = T_L/(K_t·K₃) on the surface s = C·e + ė with ė = 0); it does not decide the claim.
pub fn claim1(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict::none(format!("{fig3}: adaptive or CVSC missing"));
    };
    if a.events.is_empty() || a.events.len() != c.events.len() {
        return Verdict::none("no disturbance events to compare");
    }
    let mut parts = Vec::new();
    let mut holds = true;
    let worst = |m: &Metrics| m.events.iter().map(|e| e.peak_deviation).fold(0.0, f64::max);
    let key =
        format!("largest deviation caused adaptive {} vs CVSC {}", mrad(worst(a)), mrad(worst(c)));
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
    Verdict { key, values: parts.join("; "), holds: Some(holds) }
}

/// `T_L/(K_t·K₃·C)`, rad: the error at which the adaptive controller's K₃·s term alone
/// carries the largest load torque of the run (true K_t of the plant, K₃ and C of the
/// controller). `None` without a load or an adaptive sliding-mode controller.
pub fn k3_load_error(r: &Results<'_>, id: &str) -> Option<f64> {
    let s = r.scenario(id)?;
    let run = s.get("adaptive")?;
    let law = &s.config.controllers.iter().find(|c| c.name == "adaptive")?.law;
    let ControllerLaw::SlidingMode(cfg) = law else { return None };
    let tl = run.trace.load_torque().iter().fold(0.0f64, |m, &x| m.max(x.abs()));
    (tl > 0.0).then(|| tl / (s.config.motor.kt() * cfg.k * cfg.c))
}

/// The chattering measure of claims 2 and 4: steady-state total variation of the command
/// per second, A/s (`None` without quiet rows).
pub fn chatter(m: &Metrics) -> Option<f64> {
    m.tv_per_s_steady
}

/// [`position_ripple`] of controller `name` in scenario `id`, with the scenario's metric
/// settings, rad.
pub fn ripple(r: &Results<'_>, id: &str, name: &str) -> Option<f64> {
    let s = r.scenario(id)?;
    let run = s.get(name)?;
    position_ripple(
        &run.trace,
        &run.metrics,
        s.config.metrics.quiet_after,
        s.config.metrics.hp_cutoff,
    )
}

/// Claim 2: steady TV(u)/s of the adaptive controller ≤ [`CHATTER_FRACTION`] × CVSC's, and
/// its position ripple ≤ CVSC's, in scenario `fig3`.
pub fn claim2(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict::none(format!("{fig3}: adaptive or CVSC missing"));
    };
    let (Some(tva), Some(tvc)) = (chatter(a), chatter(c)) else {
        return Verdict::none("no quiet rows");
    };
    let (Some(ra), Some(rc)) = (ripple(r, fig3, "adaptive"), ripple(r, fig3, "CVSC")) else {
        return Verdict::none("no quiet rows");
    };
    let holds = tva <= CHATTER_FRACTION * tvc && ra <= rc;
    Verdict {
        key: format!("steady TV(u)/s adaptive {} vs CVSC {} A/s", num(tva), num(tvc)),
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

/// Claim 3: mean rise time of the adaptive controller < CVSC's in scenario `fig3`.
pub fn claim3(r: &Results<'_>, fig3: &str) -> Verdict {
    let (Some(a), Some(c)) = (r.metrics(fig3, "adaptive"), r.metrics(fig3, "CVSC")) else {
        return Verdict::none(format!("{fig3}: adaptive or CVSC missing"));
    };
    let (Some(ra), Some(rc)) = (mean_rise(a), mean_rise(c)) else {
        return Verdict::none("a step did not reach 90 %");
    };
    Verdict {
        key: format!("mean rise time adaptive {} vs CVSC {}", ms(Some(ra)), ms(Some(rc))),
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

/// Claim 4: over the K₃ sweep `sweep`, the largest K₃ cuts the mean rise time by
/// [`SPEEDUP`] and every run's TV(u)/s stays ≤ [`CHATTER_FRACTION`] × CVSC's in `fig3`.
pub fn claim4(r: &Results<'_>, sweep: &str, fig3: &str) -> Verdict {
    let Some(s) = r.scenario(sweep) else {
        return Verdict::none(format!("{sweep} missing"));
    };
    let Some(cvsc_tv) = r.metrics(fig3, "CVSC").and_then(chatter) else {
        return Verdict::none("CVSC chattering not available");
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
    let (first, last) = (rises.first().copied().flatten(), rises.last().copied().flatten());
    let faster = match (first, last) {
        (Some(slow), Some(fast)) => fast <= (1.0 - SPEEDUP) * slow,
        _ => false,
    };
    let names = (s.runs.first().map_or("", |r| &r.name), s.runs.last().map_or("", |r| &r.name));
    let key = format!("mean rise time {} {} vs {} {}", names.0, ms(first), names.1, ms(last));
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
    Verdict { key, values: parts.join("; "), holds: Some(faster && quiet_ok) }
}

/// Claim 5: IAE and the deviation caused by the 1.5 s change, adaptive < PID, in `fig6`.
pub fn claim5(r: &Results<'_>, fig6: &str) -> Verdict {
    let (Some(a), Some(p)) = (r.metrics(fig6, "adaptive"), r.metrics(fig6, "PID")) else {
        return Verdict::none(format!("{fig6}: adaptive or PID missing"));
    };
    let peak = |m: &Metrics| m.events.first().map(|e| e.peak_deviation);
    let (Some(pa), Some(pp)) = (peak(a), peak(p)) else {
        return Verdict::none("no disturbance event");
    };
    Verdict {
        key: format!("IAE adaptive {} vs PID {} rad·s", num(a.iae), num(p.iae)),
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
            with_friction: claim4(r, K3_ID, "fig3"),
            without_friction: claim4(r, &nf(K3_ID), &nf("fig3")),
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

/// One line per claim: the verdict with and without friction, each with its key number
/// (the criteria and the full values are in [`claims_table`]).
pub fn verdicts_table(claims: &[Claim]) -> Table {
    let mut t = Table::new([
        "#",
        "claim",
        "with friction (figures)",
        "key number",
        "without friction",
        "key number",
    ]);
    for c in claims {
        t.push([
            c.number.to_string(),
            c.text.to_string(),
            verdict_word(c.with_friction.holds).to_string(),
            c.with_friction.key.clone(),
            verdict_word(c.without_friction.holds).to_string(),
            c.without_friction.key.clone(),
        ]);
    }
    t
}
