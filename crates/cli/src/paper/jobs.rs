//! The runs of `pmsm paper`: the built-in figures with and without friction, the K₃ sweep
//! and the drive.

use super::*;

/// One scenario to run and how to report it.
pub(super) struct Job {
    pub(super) loaded: Loaded,
    pub(super) id: String,
    pub(super) title: String,
    /// Write CSV traces and plots (not for the K₃ sweep).
    pub(super) files: bool,
}

pub(super) fn title_of(loaded: &Loaded, suffix: &str) -> String {
    let d = &loaded.config().description;
    let head = d.split(';').next().unwrap_or(d).trim();
    format!("{head}{suffix}")
}

/// Builds the K₃ sweep from a loaded Fig. 3 scenario: only its adaptive controller, once per
/// K₃, named `K3=<value>`.
pub(super) fn k3_sweep(base: &Loaded, id: &str, title: &str) -> Result<Job> {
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
pub(super) fn jobs(sets: &[String]) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    let mut no_friction = sets.to_vec();
    no_friction.push("friction={ kind = \"none\" }".into());
    for fig in FIGURES {
        let b = builtin(fig)?;
        let with = load_builtin(b, sets)?;
        let without = load_builtin(b, &no_friction)?;
        if fig == "fig3" {
            jobs.push(super::implicit::job(&with)?);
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
    jobs.push(super::drift::job(sets)?);
    Ok(jobs)
}
