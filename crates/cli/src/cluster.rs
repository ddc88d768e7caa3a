//! Sweeps on a cluster: `--shard auto` and the shard's output directory, `pmsm sweep merge`
//! of a sweep's directory, and `pmsm sweep plan` (job files for Slurm and Kubernetes). The
//! mapping and the job files themselves live in `pmsm_sweep::cluster`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use pmsm_scenario::Kind;
use pmsm_sweep::cluster::{shard_dir_name, JobPlan};
use pmsm_sweep::{Shard, SweepReport};

use crate::cli::{EmitKind, SweepAction, SweepArgs};
use crate::commands::print;
use crate::error::{CliError, Result};
use crate::studies::open_spec;
use pmsm_output::write_atomic;

/// `--shard K/M` or `--shard auto` (with `--shards M`): the shard, and for `auto` where it
/// came from.
pub fn shard(args: &SweepArgs) -> Result<(Option<Shard>, Option<String>)> {
    match args.shard.as_deref() {
        Some("auto") => {
            let env = |name: &str| std::env::var(name).ok();
            let s = pmsm_sweep::shard_from_env(&env, args.shards)?;
            Ok((Some(s.shard), Some(s.from)))
        }
        Some(text) => {
            if args.shards.is_some() {
                return Err(CliError::usage(
                    "--shards M applies to --shard auto (--shard K/M already says M)",
                ));
            }
            Ok((Some(text.parse()?), None))
        }
        None => Ok((None, None)),
    }
}

/// The sweep's default directory, `out/sweep/<stem>`.
fn default_dir(stem: &str) -> PathBuf {
    Path::new("out/sweep").join(stem)
}

/// Where a sweep writes: `--out` or `out/sweep/<stem>`; a shard's default is
/// `out/sweep/<stem>/shard-K-of-M`, and with `--shard auto` (`auto`) `--out` is the
/// sweep's directory and the shard writes `DIR/shard-K-of-M` (every task is given the same
/// command line, so each needs its own directory).
pub fn out_dir(args: &SweepArgs, stem: &str, shard: Option<Shard>, auto: bool) -> PathBuf {
    match (shard, &args.out) {
        (Some(s), Some(d)) if auto => d.join(shard_dir_name(s)),
        (_, Some(d)) => d.clone(),
        (Some(s), None) => default_dir(stem).join(shard_dir_name(s)),
        (None, None) => default_dir(stem),
    }
}

/// `pmsm sweep merge`: a sweep's directory (one directory that is a parent of shards), or
/// the list of shard directories with `--out`.
pub fn merge(
    dirs: &[PathBuf],
    out: Option<&Path>,
    no_plots: bool,
    wait: Option<u64>,
) -> Result<SweepReport> {
    let stop = crate::studies::stop_on_signals()?;
    if let [parent] = dirs {
        if pmsm_sweep::merge_dir::is_parent(parent) {
            let wait = wait.map(Duration::from_secs);
            return Ok(pmsm_sweep::merge_parent(parent, out, no_plots, wait, Some(&stop))?);
        }
    }
    if wait.is_some() {
        return Err(CliError::usage("--wait needs the sweep's directory (the shards' parent)"));
    }
    let out = out.ok_or_else(|| {
        CliError::usage(
            "--out DIR is required when merging a list of shard directories (a sweep's \
             directory, the parent of shard-K-of-M, is merged into itself)",
        )
    })?;
    Ok(pmsm_sweep::merge(dirs, out, no_plots, Some(&stop))?)
}

/// `pmsm sweep plan`.
pub fn plan(action: &SweepAction) -> Result<()> {
    let SweepAction::Plan { spec, shards, emit, out, image, runs, seed, cpus_per_task, no_plots } =
        action
    else {
        return Ok(());
    };
    let (m, cpus) = (*shards, *cpus_per_task);
    for (flag, v) in [("--shards", Some(m)), ("--cpus-per-task", Some(cpus)), ("--runs", *runs)] {
        if v == Some(0) {
            return Err(CliError::usage(format!("{flag} must be >= 1")));
        }
    }
    let spec_src = open_spec(Kind::Sweep, spec)?;
    let src = &spec_src.source;
    let checked = pmsm_sweep::check(&src.text, &src.name, src.path.as_deref())?;
    let n = runs.unwrap_or(checked.runs);
    if m > n {
        return Err(CliError::usage(format!(
            "--shards {m} is more than the sweep's {n} runs: some shards would be empty"
        )));
    }
    let dir = out.clone().unwrap_or_else(|| default_dir(&spec_src.stem));
    let dir = std::path::absolute(&dir)
        .map_err(|e| CliError::failed(format!("{}: {e}", dir.display())))?;
    let mut job = JobPlan {
        name: spec_src.stem.clone(),
        spec_arg: spec.clone(),
        spec_text: None,
        shards: m,
        runs: *runs,
        seed: *seed,
        cpus,
        no_plots: *no_plots,
    };
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    let how = match emit {
        EmitKind::Slurm => {
            if image.is_some() {
                return Err(CliError::usage(
                    "--image applies to --emit k8s (Slurm runs this binary)",
                ));
            }
            if let Some(p) = &src.path {
                job.spec_arg = std::fs::canonicalize(p)
                    .map_err(|e| CliError::usage(format!("{}: {e}", p.display())))?
                    .to_string_lossy()
                    .into_owned();
            }
            let exe = std::env::current_exe()
                .map_err(|e| CliError::failed(format!("cannot find this binary's path: {e}")))?;
            for (name, text) in job.slurm(&exe, &dir) {
                files.push((dir.join(name), text));
            }
            format!("sh {}", dir.join("submit.sh").display())
        }
        EmitKind::K8s => {
            let image = image.as_deref().ok_or_else(|| {
                CliError::usage(
                    "--emit k8s needs --image IMAGE (a container image with pmsm on its PATH)",
                )
            })?;
            if src.path.is_some() {
                let doc = pmsm_scenario::Document::parse(&src.name, &src.text)
                    .map_err(|e| CliError::usage(e.to_string()))?;
                let base = doc.get(&[pmsm_scenario::path::key("base")]);
                let base = base.and_then(|v| v.as_str()).unwrap_or("");
                if pmsm_scenario::builtin::is_file_reference(base) {
                    return Err(CliError::usage(format!(
                        "{}: `base` = \"{base}\" is a file; the Kubernetes manifest carries only \
                         the spec (in a ConfigMap): use a built-in base scenario, or an image \
                         that holds both files",
                        src.name
                    )));
                }
                job.spec_text = Some(src.text.clone());
            }
            let f = dir.join("sweep-k8s.yaml");
            files.push((f.clone(), job.k8s(image)));
            format!("kubectl apply -f {}", f.display())
        }
    };
    // Slurm opens the tasks' log files before they run: their directory must exist.
    pmsm_output::create_dir(&if *emit == EmitKind::Slurm {
        dir.join("logs")
    } else {
        dir.clone()
    })?;
    let mut text = format!("{} shards of sweep {} ({n} runs):\n", m, checked.name);
    for (p, body) in &files {
        write_atomic(p, body.as_bytes())?;
        if p.extension().is_some_and(|e| e == "sh") {
            make_executable(p)?;
        }
        text.push_str(&format!("- {}\n", p.display()));
    }
    text.push_str(&format!("submit with: {how}\n"));
    print(&text);
    Ok(())
}

/// `chmod +x` (the submit script).
fn make_executable(p: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mut perm = std::fs::metadata(p)
            .map_err(|e| CliError::failed(format!("{}: {e}", p.display())))?
            .permissions();
        perm.set_mode(perm.mode() | 0o111);
        std::fs::set_permissions(p, perm)
            .map_err(|e| CliError::failed(format!("{}: {e}", p.display())))?;
    }
    #[cfg(not(unix))]
    let _ = p;
    Ok(())
}
