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
//! * `fig3-drift`: the adaptive law's drift over 200 s ([`drift`]).
//!
//! The claims are qualitative in the paper; each is tested here by a stated metric and a
//! stated threshold ([`pmsm_paper::claims()`]), computed from the runs, never asserted.

use std::path::Path;

use pmsm_sim::{ControllerLaw, Simulation};
use rayon::prelude::*;

use crate::cli::PaperArgs;
use crate::commands::{json_text, mean_present, metrics_json, metrics_table, num, opt, print};
use crate::csv::Precision;
use crate::error::{CliError, Result};
use crate::runs::{simulate, write_scenario, ScenarioRun, Written};
use crate::scenario::{builtin, load_builtin, sim_error, Loaded};
use pmsm_output::Staging;
use pmsm_output::{Block, Report, Section, Table};

mod drift;
mod implicit;
mod jobs;
mod report;

use jobs::*;
use report::*;

// The claims, their thresholds and the derived measures live in pmsm-paper (shared with the
// browser page).
pub use pmsm_paper::*;

/// `pmsm paper`.
pub fn paper(args: &PaperArgs) -> Result<()> {
    let jobs = jobs(&args.set.set)?;
    let mut runs: Vec<(ScenarioRun, bool)> = jobs
        .par_iter()
        .map(|j| simulate(&j.loaded, &j.id, &j.title, None).map(|r| (r, j.files)))
        .collect::<Result<_>>()?;
    implicit::compose(&mut runs);
    let results = Results::new(runs.iter().map(|(r, _)| r).collect());
    let verdicts = claims(&results);
    let notes = notes(&results);

    // Only now, with every run complete, is anything written.
    let out = &args.out;
    let staged: Vec<(Written, Staging)> = runs
        .par_iter()
        .filter(|(_, files)| *files)
        .map(|(r, _)| write_scenario(out, r, true, Precision::F32))
        .collect::<Result<_>>()?;
    let mut staging = Staging::new();
    let mut written = Vec::with_capacity(staged.len());
    for (w, s) in staged.into_iter().chain([drift::write(out, &results)?]) {
        written.push(w);
        staging.append(s);
    }
    let all: Vec<&ScenarioRun> = runs.iter().map(|(r, _)| r).collect();
    let mut json = metrics_json(&all)?;
    add_derived(&mut json, &results);
    staging.add(out.join("metrics.json"), json_text(&json)?);

    let report = build_report(&results, &verdicts, &notes, &written, out);
    staging.add(out.join("summary.md"), report.to_markdown(true));
    staging.add(out.join("report.html"), report.to_html());
    // Every destination is checked before the first file is renamed into place.
    staging.commit()?;
    print(&report.to_markdown(false));
    print(&format!(
        "\nWrote {} files under {}\n",
        written.iter().map(|w| w.files.len()).sum::<usize>() + 3,
        out.display()
    ));
    Ok(())
}
