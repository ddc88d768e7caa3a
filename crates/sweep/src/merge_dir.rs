//! `pmsm sweep merge DIR`: the shards of a sweep found in their parent directory
//! (`DIR/shard-K-of-M`, as `--shard auto` and `pmsm sweep plan` write them), and the checks
//! that every merge runs before it writes anything: each shard's manifest is there, all come
//! from the same spec, base scenario, runs, seed and pmsm version (this one's), and every
//! shard 1/M … M/M is there exactly once. Every problem is named, all at once.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;
use std::time::{Duration, Instant};

use crate::cluster::parse_shard_dir_name;
use crate::error::SweepError;
use crate::exec::{self, SweepReport};
use crate::summary::Meta;

/// The version of pmsm that writes and merges shards (`sweep.json`'s `version`): a merge
/// refuses shards of another version, whose rows it might not reproduce.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Is `dir` a parent directory of shards (rather than one shard's output)? Yes if it has a
/// subdirectory holding a `sweep.json` or named `shard-K-of-M`, or has no `sweep.json` of
/// its own (a parent whose shards have not started yet).
pub fn is_parent(dir: &Path) -> bool {
    !shard_dirs(dir).is_empty() || !dir.join("sweep.json").exists()
}

/// The subdirectories of `parent` that are shards (hold a `sweep.json` or are named
/// `shard-K-of-M`), sorted by name. Other entries (logs, job files) are ignored.
pub fn shard_dirs(parent: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(parent) else { return Vec::new() };
    let mut out: Vec<PathBuf> = rd
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .filter(|p| {
            p.join("sweep.json").is_file()
                || p.file_name().and_then(|n| n.to_str()).and_then(parse_shard_dir_name).is_some()
        })
        .collect();
    out.sort();
    out
}

/// What stops a merge: shards not (yet) there, and everything else.
#[derive(Debug, Default)]
pub(crate) struct Problems {
    /// Shards without a finished output (a merge that waits keeps waiting for these).
    pub missing: Vec<String>,
    /// Shards that can never be merged (another sweep, another version, duplicates).
    pub other: Vec<String>,
}

impl Problems {
    fn is_empty(&self) -> bool {
        self.missing.is_empty() && self.other.is_empty()
    }

    fn into_error(self) -> SweepError {
        let mut all = self.other;
        all.extend(self.missing);
        if all.len() == 1 {
            return SweepError::Usage(format!("cannot merge: {}", all.concat()));
        }
        SweepError::Usage(format!("cannot merge:\n  {}", all.join("\n  ")))
    }
}

fn read_manifest(dir: &Path) -> Result<Option<Meta>, String> {
    let p = dir.join("sweep.json");
    match std::fs::read_to_string(&p) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| format!("{}: not a sweep manifest: {e}", p.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: cannot read the shard manifest: {e}", p.display())),
    }
}

/// Checks that `dirs` are the complete shards of one sweep; `parent` (if the shards were
/// found there) names where a missing shard is expected.
pub(crate) fn check(dirs: &[PathBuf], parent: Option<&Path>) -> Problems {
    let mut p = Problems::default();
    let mut metas: Vec<(&Path, Meta)> = Vec::new();
    for d in dirs {
        match read_manifest(d) {
            Ok(Some(m)) => metas.push((d, m)),
            Ok(None) => p.missing.push(format!(
                "{}: no sweep.json: the shard has not finished (or failed)",
                d.display()
            )),
            Err(e) => p.other.push(e),
        }
    }
    // The reference is the sweep most shards belong to (the first of them), so that one
    // foreign shard is named as such and the others' missing shards are still found.
    let key = |m: &Meta| (m.version.clone(), m.seed, m.runs, m.fingerprint.clone());
    let votes = |m: &Meta| metas.iter().filter(|(_, o)| key(o) == key(m)).count();
    let best = metas.iter().map(|(_, m)| votes(m)).max().unwrap_or(0);
    let Some((d0, m0)) = metas.iter().find(|(_, m)| votes(m) == best).cloned() else {
        if p.is_empty() {
            let at = parent.map_or(String::new(), |d| format!(" in {}", d.display()));
            p.missing.push(format!("no shard has finished{at} (no shard-K-of-M/sweep.json)"));
        }
        return p;
    };
    let count = m0.shard.map_or(1, |s| s[1]);
    let mut seen: Vec<Vec<&Path>> = vec![Vec::new(); count as usize];
    for &(path, ref m) in &metas {
        let (d, d0s) = (path.display(), d0.display());
        let differs = if m.version != VERSION {
            Some(format!(
                "written by pmsm {}, but this is pmsm {VERSION}: merge with the pmsm that ran \
                 the shards, or re-run them",
                if m.version.is_empty() { "(unknown)" } else { &m.version }
            ))
        } else if m.seed != m0.seed {
            Some(format!("another sweep: seed {} differs from seed {} of {d0s}", m.seed, m0.seed))
        } else if m.runs != m0.runs {
            Some(format!("another sweep: {} runs differ from {} runs of {d0s}", m.runs, m0.runs))
        } else if m.fingerprint != m0.fingerprint || m.name != m0.name {
            Some(format!(
                "another sweep: from another spec than {d0s} (fingerprint {} vs {}: the spec or \
                 base scenario text differs)",
                m.fingerprint, m0.fingerprint
            ))
        } else {
            None
        };
        if let Some(why) = differs {
            p.other.push(format!("{d}: {why}"));
            continue;
        }
        let Some([k, mm]) = m.shard else {
            p.other.push(format!("{d}: not a shard (the output of a whole sweep)"));
            continue;
        };
        if mm != count {
            p.other.push(format!("{d}: shard {k}/{mm}, but {d0s} is a shard of {count}"));
            continue;
        }
        let named = path.file_name().and_then(|n| n.to_str()).and_then(parse_shard_dir_name);
        if let Some((nk, nm)) = named.filter(|&n| n != (k, mm)) {
            p.other.push(format!(
                "{d}: named shard-{nk}-of-{nm} but holds shard {k}/{mm} (a copied directory?)"
            ));
            continue;
        }
        if let Some(s) = seen.get_mut((k as usize).wrapping_sub(1)) {
            s.push(path);
        }
    }
    for (i, s) in seen.iter().enumerate() {
        let k = i + 1;
        match s.len() {
            0 if !dirs.iter().any(|d| {
                d.file_name().and_then(|n| n.to_str()).and_then(parse_shard_dir_name)
                    == Some((k as u64, count))
            }) =>
            {
                let at = parent.map_or(String::new(), |d| {
                    format!(" (no {})", d.join(format!("shard-{k}-of-{count}")).display())
                });
                p.missing.push(format!("shard {k}/{count} is missing{at}"));
            }
            0 | 1 => {}
            _ => {
                let names: Vec<String> = s.iter().map(|d| d.display().to_string()).collect();
                p.other.push(format!("shard {k}/{count} is given twice: {}", names.join(" and ")));
            }
        }
    }
    p
}

/// Checks the shard directories `dirs` (see [`check`]) and merges them into `out_dir`.
pub(crate) fn merge(
    dirs: &[PathBuf],
    parent: Option<&Path>,
    out_dir: &Path,
    no_plots: bool,
    stop: Option<&AtomicUsize>,
) -> Result<SweepReport, SweepError> {
    let p = check(dirs, parent);
    if !p.is_empty() {
        return Err(p.into_error());
    }
    exec::merge(dirs, out_dir, no_plots, stop)
}

/// Merges the shards in `parent` into `out_dir` (default: `parent` itself). With `wait`,
/// waits up to that long for shards that have not finished (polling every few seconds);
/// any other problem fails at once. A non-zero `stop` (a signal number, set by a handler)
/// ends the wait or the merge with [`SweepError::Interrupted`], writing nothing.
pub fn merge_parent(
    parent: &Path,
    out_dir: Option<&Path>,
    no_plots: bool,
    wait: Option<Duration>,
    stop: Option<&AtomicUsize>,
) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    loop {
        exec::stopped(stop)?;
        let dirs = shard_dirs(parent);
        let p = check(&dirs, Some(parent));
        if p.is_empty() {
            return exec::merge(&dirs, out_dir.unwrap_or(parent), no_plots, stop);
        }
        let left = wait.map_or(Duration::ZERO, |w| w.saturating_sub(start.elapsed()));
        if !p.other.is_empty() || left.is_zero() {
            return Err(p.into_error());
        }
        // Poll every few seconds, but answer a stop request within 50 ms.
        let until = Instant::now() + left.min(Duration::from_secs(3));
        while Instant::now() < until {
            exec::stopped(stop)?;
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Removes `dir/sweep.json` if it exists (before a run rewrites the rows).
pub(crate) fn remove_manifest(dir: &Path) -> Result<(), SweepError> {
    let p = dir.join("sweep.json");
    match std::fs::remove_file(&p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(SweepError::io(&p, e)),
        _ => Ok(()),
    }
}
