//! The implicit discrete sliding mode in the paper's comparison: Fig. 3 (with the paper's
//! friction) run with the implicit (backward-Euler) sign law beside CVSC and the adaptive
//! two-phase law — chattering, robustness at the two disturbance events, speed.
//!
//! The implicit controller is CVSC's (eq. 40: same C, K = 0, Q₁ = 40 A as the bound of the
//! switching term) with `switching = { kind = "implicit", q = Q₁ }` (Acary & Brogliato 2010,
//! pmsm-control `Switching::Implicit`): far from the surface it equals CVSC, near it the
//! projection lands on s = 0 instead of switching.

use super::*;
use pmsm_control::Switching;

/// Id of the scenario.
pub(super) const ID: &str = "fig3-implicit";
/// Name of the implicit controller.
const IMPLICIT: &str = "implicit";

/// The compared controllers of `fig3`, beside the implicit one.
const FROM_FIG3: [&str; 2] = ["CVSC", "adaptive"];

/// The Fig. 3 scenario `fig3` (loaded with the user's `--set`) with only the implicit law,
/// built from CVSC's gains. CVSC and the adaptive law are not run again: [`compose`] takes
/// their runs from `fig3` (the same configuration, so the same runs).
pub(super) fn job(fig3: &Loaded) -> Result<Job> {
    let mut cfg = fig3.config().clone();
    let mut implicit =
        cfg.controllers.iter().find(|c| c.name == "CVSC").cloned().ok_or_else(|| {
            CliError::Usage("fig3 has no controller named `CVSC` (needed for fig3-implicit)".into())
        })?;
    implicit.name = IMPLICIT.into();
    if let ControllerLaw::SlidingMode(s) = &mut implicit.law {
        let q = match s.switching {
            Switching::Sign { q } => q,
            _ => return Err(CliError::Usage("fig3's CVSC must use the sign law".into())),
        };
        s.switching = Switching::Implicit { q };
    }
    cfg.controllers = vec![implicit];
    let sim = Simulation::new(cfg).map_err(|e| sim_error(&fig3.doc, e))?;
    Ok(Job {
        loaded: Loaded { doc: fig3.doc.clone(), sim },
        id: ID.into(),
        title: "Fig. 3 with the implicit sliding mode: CVSC, adaptive two-phase, implicit (backward-Euler) VSC".into(),
        files: true,
    })
}

/// Puts `fig3`'s CVSC and adaptive runs before the implicit one in `fig3-implicit`.
pub(super) fn compose(runs: &mut [(ScenarioRun, bool)]) {
    let Some(fig3) = runs.iter().find(|(r, _)| r.id == "fig3").map(|(r, _)| r) else { return };
    let picked: Vec<_> = FROM_FIG3
        .iter()
        .filter_map(|n| {
            let run = fig3.runs.iter().find(|r| r.name == *n)?;
            let cfg = fig3.config.controllers.iter().find(|c| c.name == *n)?;
            Some((run.clone(), cfg.clone()))
        })
        .collect();
    let Some((s, _)) = runs.iter_mut().find(|(r, _)| r.id == ID) else { return };
    for (run, cfg) in picked.into_iter().rev() {
        s.runs.insert(0, run);
        s.config.controllers.insert(0, cfg);
    }
}

/// The report's section: per controller the chattering, the deviation each disturbance
/// causes and the speed, and a one-line verdict against CVSC.
pub(super) fn section(r: &Results<'_>) -> Section {
    let Some(s) = r.scenario(ID) else {
        return Section { heading: "The implicit sliding mode".into(), blocks: vec![] };
    };
    let mut t = Table::new([
        "controller",
        "TV(u)/s steady (A/s)",
        "HF RMS u steady (A)",
        "position ripple",
        "deviation at T_L step",
        "deviation at B → 5B",
        "rise 10–90 % (mean)",
        "settling 2 % (mean)",
        "IAE (rad·s)",
    ]);
    for run in &s.runs {
        let m = &run.metrics;
        let dev = |i: usize| m.events.get(i).map_or("–".into(), |e| mrad(e.peak_deviation));
        t.push([
            run.name.clone(),
            opt(chatter(m)),
            opt(m.hf_rms_steady),
            ripple(r, ID, &run.name).map_or("–".into(), mrad),
            dev(0),
            dev(1),
            ms(mean_rise(m)),
            ms(mean_settling(m)),
            num(m.iae),
        ]);
    }
    let ratio = |f: fn(&pmsm_sim::Metrics) -> Option<f64>| {
        let a = s.get(IMPLICIT).and_then(|x| f(&x.metrics))?;
        let b = s.get("CVSC").and_then(|x| f(&x.metrics))?;
        (b > 0.0).then_some(a / b)
    };
    let worst_dev =
        |m: &pmsm_sim::Metrics| m.events.iter().map(|e| e.peak_deviation).reduce(f64::max);
    let verdict = format!(
        "Implicit against CVSC (same C and Q₁, with friction): steady chattering TV(u)/s × {}, largest deviation at a disturbance event × {}, mean rise time × {}.",
        opt(ratio(chatter)),
        opt(ratio(worst_dev)),
        opt(ratio(mean_rise)),
    );
    Section {
        heading: "The implicit sliding mode beside CVSC and the adaptive law (Fig. 3)".into(),
        blocks: vec![
            Block::Text(format!("{ID}: the Fig. 3 scenario (with friction) with CVSC, the adaptive two-phase law and the implicit (backward-Euler) discretisation of CVSC's sign law, u_sw = Q₁·proj_[−1,1](ŝ_{{k+1}}/(Q₁ b̂ h)) (Acary & Brogliato 2010). {verdict}")),
            Block::Table(t),
        ],
    }
}
