//! `pmsm sweep` and `pmsm tune`: the command-line front ends of the `pmsm-sweep` and
//! `pmsm-tune` libraries. Spec errors are bad input (exit 2), failures to write results are
//! run failures (exit 1).

use std::path::{Path, PathBuf};

use pmsm_scenario::Kind;
use pmsm_sweep::{ProgressMode, SweepOptions, SweepReport};
use pmsm_tune::TuneOptions;

use crate::cli::{SweepAction, SweepArgs, TuneArgs};
use crate::commands::print;
use crate::error::{CliError, Result};

/// A spec named on the command line: its text, its name for messages, its file (if any),
/// and the name its default output directory is called by.
pub(crate) struct Spec {
    pub(crate) source: pmsm_scenario::Source,
    pub(crate) stem: String,
}

pub(crate) fn open_spec(kind: Kind, reference: &str) -> Result<Spec> {
    let source = pmsm_scenario::open(kind, reference, None).map_err(CliError::Usage)?;
    let stem = match &source.path {
        Some(p) => p.file_stem().map_or("spec".into(), |s| s.to_string_lossy().into_owned()),
        None => reference.to_string(),
    };
    Ok(Spec { source, stem: pmsm_sim::file_stem(&stem) })
}

/// Threads per core that `--jobs` may ask for: more only adds scheduling overhead to
/// CPU-bound simulations (and 10 000 threads took longer to start than the sweep).
const JOBS_PER_CORE: usize = 4;

/// Refuses a `--jobs` outside `1..=JOBS_PER_CORE × cores` (bad input, exit 2), naming the
/// allowed range. The libraries also never start more threads than they have work items.
pub(crate) fn check_jobs(jobs: Option<usize>) -> Result<()> {
    let Some(j) = jobs else { return Ok(()) };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let max = JOBS_PER_CORE * cores;
    if (1..=max).contains(&j) {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "--jobs {j}: allowed 1..={max} ({JOBS_PER_CORE} threads per core, {cores} core(s) here)"
        )))
    }
}

/// `pmsm sweep` and `pmsm sweep merge`.
pub fn sweep(args: &SweepArgs) -> Result<()> {
    match &args.action {
        Some(SweepAction::Merge { dirs, out, no_plots, wait }) => {
            let report = crate::cluster::merge(dirs, out.as_deref(), *no_plots, *wait)?;
            return finish_sweep(&report, &format!("merged {}", report.out_dir.display()));
        }
        Some(plan @ SweepAction::Plan { .. }) => return crate::cluster::plan(plan),
        None => {}
    }
    let Some(reference) = args.spec.as_deref() else {
        return Err(CliError::Usage("give a sweep spec (SPEC.toml or a built-in name)".into()));
    };
    // Check the options before reading anything.
    let (shard, from) = crate::cluster::shard(args)?;
    check_jobs(args.jobs)?;
    if args.runs == Some(0) {
        return Err(CliError::Usage("--runs must be >= 1".into()));
    }
    if let Some(n) = args.runs.filter(|&n| n > pmsm_sweep::MAX_RUNS && !args.many_runs) {
        return Err(CliError::Usage(format!(
            "--runs {n}: more than {} runs needs --many-runs (every row's metrics are kept \
             in memory for the summary, about 200 bytes per row; or split it with --shard)",
            pmsm_sweep::MAX_RUNS
        )));
    }
    let spec = open_spec(Kind::Sweep, reference)?;
    let out = crate::cluster::out_dir(args, &spec.stem, shard, from.is_some());
    let opts = SweepOptions {
        runs: args.runs,
        seed: args.seed,
        jobs: args.jobs,
        shard,
        progress: ProgressMode::Auto,
        no_plots: args.no_plots,
        stop: Some(stop_on_signals()?),
    };
    let src = &spec.source;
    let report = pmsm_sweep::run(&src.text, &src.name, src.path.as_deref(), &opts, &out)?;
    if let Some(s) = shard {
        let from = from.map_or(String::new(), |f| format!(" (from {f})"));
        let parent = out.parent().map_or("DIR".into(), |p| p.display().to_string());
        print(&format!(
            "shard {}/{}{from}: {} rows ({} diverged, {} invalid) in {:.2} s -> {}\n\
             combine all {} shards with `pmsm sweep merge {parent}` (the parent of \
             shard-K-of-M directories) or `pmsm sweep merge DIR... --out DIR`\n",
            s.index,
            s.count,
            report.rows,
            report.diverged,
            report.invalid,
            report.elapsed,
            out.display(),
            s.count
        ));
        return Ok(());
    }
    finish_sweep(&report, &spec.source.name)
}

/// A flag that SIGINT or SIGTERM sets to its signal number (the sweep, merge or tuning then
/// stops and removes its temporaries; `main` exits 128 + the number: 130, 143).
pub(crate) fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register_usize(signal, stop.clone(), signal as usize)
            .map_err(|e| CliError::failed(format!("cannot handle signal {signal}: {e}")))?;
    }
    Ok(stop)
}

/// Prints the summary and the files written.
fn finish_sweep(report: &SweepReport, what: &str) -> Result<()> {
    let files: &[PathBuf] = &report.files;
    let mut text = report.summary_markdown.clone();
    text.push_str(&format!(
        "\n{what}: {} rows ({} diverged, {} invalid) in {:.2} s\n\nFiles:\n",
        report.rows, report.diverged, report.invalid, report.elapsed
    ));
    for f in files {
        text.push_str(&format!("- {}\n", f.display()));
    }
    print(&text);
    Ok(())
}

/// `pmsm tune`.
pub fn tune(args: &TuneArgs) -> Result<()> {
    check_jobs(args.jobs)?;
    let spec = open_spec(Kind::Tune, &args.spec)?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("out/tune").join(&spec.stem));
    let opts = TuneOptions {
        jobs: args.jobs,
        seed: args.seed,
        max_evals: args.max_evals,
        max_time: args.max_time,
        progress: true,
        stop: Some(stop_on_signals()?),
    };
    // A built-in is read as if it were its file in the repository (a relative `scenario`
    // path in it would be taken from there).
    let path = spec.source.path.clone().unwrap_or_else(|| PathBuf::from(&spec.source.name));
    let report = pmsm_tune::tune(&spec.source.text, &path, &opts, &out)?;
    let mut text = report.summary.clone();
    text.push_str(&format!(
        "\n{} evaluations in {:.2} s ({} generations, stopped by {})\n\nFiles:\n",
        report.history.len(),
        report.search_seconds,
        report.generations,
        if report.stopped_by_time { "time" } else { "the evaluation budget" }
    ));
    for f in &report.files {
        text.push_str(&format!("- {}\n", f.display()));
    }
    print(&text);
    Ok(())
}
