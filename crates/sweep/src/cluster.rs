//! Sweeps on a cluster: the shard from a batch scheduler's array index (`--shard auto`),
//! the directory a shard writes, and the job files `pmsm sweep plan` emits (a Slurm array
//! script with its merge as a dependent job; a Kubernetes Indexed Job with its merge).
//!
//! # Array indices
//!
//! | scheduler | variables | shard K of M (1 ≤ K ≤ M) |
//! |---|---|---|
//! | Slurm (`sbatch --array=MIN-MAX[:STEP]`) | `SLURM_ARRAY_TASK_ID`, `_MIN`, `_STEP` (default 1), `_COUNT` or `_MAX` | K = (ID − MIN)/STEP + 1, M = COUNT = (MAX − MIN)/STEP + 1 |
//! | Kubernetes Indexed Job | `JOB_COMPLETION_INDEX` (from 0; the count is not in the environment: `--shards M` = `spec.completions`) | K = index + 1 |
//! | AWS Batch array job | `AWS_BATCH_JOB_ARRAY_INDEX` (from 0), the size from `AWS_BATCH_JOB_ARRAY_SIZE` or `--shards M` | K = index + 1 |
//!
//! A Slurm array given as a list (`--array=1,3,7`) has no contiguous numbering and is
//! refused, as is an environment in which two schedulers' indices are set.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::SweepError;
use crate::exec::Shard;

/// A shard found in the environment, and where it came from (for messages).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EnvShard {
    /// The shard.
    pub shard: Shard,
    /// E.g. `SLURM_ARRAY_TASK_ID=3 (array 0-3)`.
    pub from: String,
}

/// Every variable `--shard auto` reads, for the message when none is set.
const NONE_SET: &str = "--shard auto: no array index of a batch scheduler in the environment: \
    expected SLURM_ARRAY_TASK_ID (with SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT or \
    SLURM_ARRAY_TASK_MAX; an sbatch --array job), JOB_COMPLETION_INDEX (a Kubernetes Indexed Job, \
    with --shards M) or AWS_BATCH_JOB_ARRAY_INDEX (with AWS_BATCH_JOB_ARRAY_SIZE or --shards M); \
    outside a scheduler give --shard K/M";

fn usage(m: impl Into<String>) -> SweepError {
    SweepError::Usage(m.into())
}

/// Reads integer variable `name` (`None` if unset or empty).
fn int(env: &dyn Fn(&str) -> Option<String>, name: &str) -> Result<Option<u64>, SweepError> {
    match env(name) {
        None => Ok(None),
        Some(v) if v.trim().is_empty() => Ok(None),
        Some(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
            usage(format!("--shard auto: {name}=`{v}` is not a non-negative integer"))
        }),
    }
}

/// The shard of this process from the scheduler's environment (`--shard auto`); `env`
/// reads a variable (`std::env::var(name).ok()` in the command), `shards` is `--shards M`.
///
/// Errors ([`SweepError::Usage`], exit 2) name the variables: none set, two schedulers
/// set, a non-integer, an index outside the array, a count that disagrees with
/// `--shards`, a Kubernetes or AWS index without a count.
pub fn shard_from_env(
    env: &dyn Fn(&str) -> Option<String>,
    shards: Option<u64>,
) -> Result<EnvShard, SweepError> {
    if shards == Some(0) {
        return Err(usage("--shards must be >= 1"));
    }
    let slurm = int(env, "SLURM_ARRAY_TASK_ID")?;
    let k8s = int(env, "JOB_COMPLETION_INDEX")?;
    let aws = int(env, "AWS_BATCH_JOB_ARRAY_INDEX")?;
    let set: Vec<&str> = [
        (slurm, "SLURM_ARRAY_TASK_ID"),
        (k8s, "JOB_COMPLETION_INDEX"),
        (aws, "AWS_BATCH_JOB_ARRAY_INDEX"),
    ]
    .iter()
    .filter(|(v, _)| v.is_some())
    .map(|&(_, n)| n)
    .collect();
    if set.len() > 1 {
        return Err(usage(format!(
            "--shard auto: the array indices of two schedulers are set ({}); give --shard K/M",
            set.join(", ")
        )));
    }
    if let Some(id) = slurm {
        return slurm_shard(env, id, shards);
    }
    let (index, name, size_var) = match (k8s, aws) {
        (Some(i), _) => (i, "JOB_COMPLETION_INDEX", None),
        (_, Some(i)) => (i, "AWS_BATCH_JOB_ARRAY_INDEX", Some("AWS_BATCH_JOB_ARRAY_SIZE")),
        _ => return Err(usage(NONE_SET)),
    };
    let size = match size_var {
        Some(v) => int(env, v)?.map(|s| (s, v)),
        None => None,
    };
    let count = match (size, shards) {
        (Some((s, v)), Some(m)) if s != m => {
            return Err(usage(format!("--shard auto: {v}={s} but --shards {m}")))
        }
        (Some((s, _)), _) => s,
        (None, Some(m)) => m,
        (None, None) => {
            return Err(usage(format!(
                "--shard auto: {name}={index} is set, but the number of shards is not in the \
                 environment: add --shards M (a Kubernetes Indexed Job's spec.completions, an AWS \
                 Batch array's size)"
            )))
        }
    };
    if index >= count {
        return Err(usage(format!(
            "--shard auto: {name}={index} is outside the {count} shards (indices 0 to {})",
            count.saturating_sub(1)
        )));
    }
    Ok(EnvShard { shard: Shard { index: index + 1, count }, from: format!("{name}={index}") })
}

fn slurm_shard(
    env: &dyn Fn(&str) -> Option<String>,
    id: u64,
    shards: Option<u64>,
) -> Result<EnvShard, SweepError> {
    let min = int(env, "SLURM_ARRAY_TASK_MIN")?.ok_or_else(|| {
        usage("--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_MIN is not")
    })?;
    let step = int(env, "SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
    if step == 0 {
        return Err(usage("--shard auto: SLURM_ARRAY_TASK_STEP=0"));
    }
    let max = int(env, "SLURM_ARRAY_TASK_MAX")?;
    let from_max = max.map(|max| max.saturating_sub(min) / step + 1);
    let count =
        match (int(env, "SLURM_ARRAY_TASK_COUNT")?, from_max) {
            (Some(c), Some(r)) if c != r => {
                return Err(usage(format!(
                    "--shard auto: SLURM_ARRAY_TASK_COUNT={c} tasks do not fill the range \
                 SLURM_ARRAY_TASK_MIN={min} to SLURM_ARRAY_TASK_MAX={} (step {step}): submit the \
                 array as a range, e.g. --array=0-{}",
                    max.unwrap_or(0),
                    c.saturating_sub(1)
                )))
            }
            (Some(c), _) => c,
            (None, Some(r)) => r,
            (None, None) => return Err(usage(
                "--shard auto: SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor \
                 SLURM_ARRAY_TASK_MAX",
            )),
        };
    if id < min || (id - min) % step != 0 || (id - min) / step >= count {
        return Err(usage(format!(
            "--shard auto: SLURM_ARRAY_TASK_ID={id} is not a task of the array \
             {min}-{}:{step} ({count} tasks)",
            min + (count.saturating_sub(1)) * step
        )));
    }
    if let Some(m) = shards.filter(|&m| m != count) {
        return Err(usage(format!(
            "--shard auto: the Slurm array has {count} tasks (SLURM_ARRAY_TASK_COUNT) but --shards {m}"
        )));
    }
    let last = min + (count - 1) * step;
    let range = if step == 1 { format!("{min}-{last}") } else { format!("{min}-{last}:{step}") };
    Ok(EnvShard {
        shard: Shard { index: (id - min) / step + 1, count },
        from: format!("SLURM_ARRAY_TASK_ID={id} (array {range})"),
    })
}

/// The name of shard K of M's directory under the sweep's output directory:
/// `shard-K-of-M`.
pub fn shard_dir_name(s: Shard) -> String {
    format!("shard-{}-of-{}", s.index, s.count)
}

/// The inverse of [`shard_dir_name`]: `shard-K-of-M` → (K, M).
pub fn parse_shard_dir_name(name: &str) -> Option<(u64, u64)> {
    let rest = name.strip_prefix("shard-")?;
    let (k, m) = rest.split_once("-of-")?;
    Some((k.parse().ok()?, m.parse().ok()?))
}

/// What a job file runs: the sweep's spec and its overrides.
#[derive(Clone, Debug)]
pub struct JobPlan {
    /// Sweep name for job names (made a DNS label for Kubernetes).
    pub name: String,
    /// The spec argument: a built-in name, or (Slurm) the spec file's absolute path.
    pub spec_arg: String,
    /// The text of a spec file (Kubernetes embeds it in a ConfigMap); `None` for a built-in.
    pub spec_text: Option<String>,
    /// Number of shards M.
    pub shards: u64,
    /// `--runs` and `--seed` to pass on.
    pub runs: Option<u64>,
    /// See `runs`.
    pub seed: Option<u64>,
    /// CPUs per shard (`--cpus-per-task`, the container's CPU request), also `--jobs`.
    pub cpus: u64,
    /// Skip the plots in the merge.
    pub no_plots: bool,
}

/// A shell word: single-quoted unless it is plain.
fn sh(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// A YAML scalar: a JSON string is a valid YAML double-quoted scalar.
fn yq(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

impl JobPlan {
    /// `--runs N --seed S` as arguments.
    fn overrides(&self) -> Vec<String> {
        let mut a = Vec::new();
        for (flag, v) in [("--runs", self.runs), ("--seed", self.seed)] {
            if let Some(v) = v {
                a.push(flag.to_string());
                a.push(v.to_string());
            }
        }
        a
    }

    /// The Slurm files: (`shards.sbatch`, `merge.sbatch`, `submit.sh`) for the binary `exe`
    /// and the sweep directory `dir` (absolute; shared by the nodes), logs in `dir/logs`.
    pub fn slurm(&self, exe: &Path, dir: &Path) -> [(&'static str, String); 3] {
        let (exe, d) = (sh(&exe.to_string_lossy()), dir.to_string_lossy());
        let logs = sh(&format!("{d}/logs"));
        let job = format!("pmsm-{}", self.name);
        let mut shard_cmd = vec![exe.clone(), "sweep".into(), sh(&self.spec_arg)];
        shard_cmd.extend(self.overrides());
        shard_cmd.extend(["--shard".into(), "auto".into()]);
        shard_cmd.extend(["--jobs".into(), "\"${SLURM_CPUS_PER_TASK:-1}\"".into()]);
        shard_cmd.extend(["--out".into(), sh(&d)]);
        let mut merge_cmd = vec![exe, "sweep".into(), "merge".into(), sh(&d)];
        if self.no_plots {
            merge_cmd.push("--no-plots".into());
        }
        let m = self.shards;
        let shards = format!(
            "#!/bin/bash\n\
             # pmsm sweep {name}: {m} shards as a Slurm array job (written by `pmsm sweep plan`).\n\
             # Submit with submit.sh beside this file (it also queues the merge), or alone with\n\
             # `sbatch shards.sbatch` and merge afterwards with `pmsm sweep merge {d}`.\n\
             # Array task i computes shard i + 1 of {m} into {d}/shard-<i+1>-of-{m}.\n\
             #SBATCH --job-name={job}\n\
             #SBATCH --array=0-{last}\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task={cpus}\n\
             #SBATCH --output={logs}/shard-%a.out\n\
             set -euo pipefail\n\
             exec {cmd}\n",
            name = self.name,
            last = m - 1,
            cpus = self.cpus,
            cmd = shard_cmd.join(" "),
        );
        let merge = format!(
            "#!/bin/bash\n\
             # pmsm sweep {name}: merges the {m} shards in {d} into the output of one run\n\
             # (written by `pmsm sweep plan`; submit.sh queues it after the array).\n\
             #SBATCH --job-name={job}-merge\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --output={logs}/merge.out\n\
             set -euo pipefail\n\
             exec {cmd}\n",
            name = self.name,
            cmd = merge_cmd.join(" "),
        );
        let submit = format!(
            "#!/bin/sh\n\
             # Submits the sweep {name} ({m} shards) and its merge, which runs only when every\n\
             # shard succeeded (written by `pmsm sweep plan`). Prints the two job ids.\n\
             set -eu\n\
             mkdir -p {logs}\n\
             array=$(sbatch --parsable {sb})\n\
             array=${{array%%;*}}\n\
             merge=$(sbatch --parsable --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes {mb})\n\
             merge=${{merge%%;*}}\n\
             echo \"array job $array ({m} shards), merge job $merge -> {d}\"\n",
            name = self.name,
            sb = sh(&format!("{d}/shards.sbatch")),
            mb = sh(&format!("{d}/merge.sbatch")),
        );
        [("shards.sbatch", shards), ("merge.sbatch", merge), ("submit.sh", submit)]
    }

    /// The Kubernetes manifest (`sweep-k8s.yaml`) for container `image` (with `pmsm` on its
    /// `PATH`): outputs under `/data/<name>` on a ReadWriteMany claim.
    pub fn k8s(&self, image: &str) -> String {
        let name = dns_label(&format!("pmsm-{}", self.name), 52);
        let dir = format!("/data/{}", dns_label(&self.name, 63));
        let m = self.shards;
        let spec_arg = match &self.spec_text {
            Some(_) => "/etc/pmsm-sweep/spec.toml".to_string(),
            None => self.spec_arg.clone(),
        };
        let mut shard = vec!["pmsm".to_string(), "sweep".into(), spec_arg];
        shard.extend(self.overrides());
        shard.extend(["--shard", "auto", "--shards"].map(String::from));
        shard.push(m.to_string());
        shard.extend(["--jobs".into(), self.cpus.to_string(), "--out".into(), dir.clone()]);
        let mut merge: Vec<String> =
            ["pmsm", "sweep", "merge", &dir, "--wait", "86400"].map(String::from).into();
        if self.no_plots {
            merge.push("--no-plots".into());
        }
        let list = |v: &[String]| v.iter().map(|s| yq(s)).collect::<Vec<_>>().join(", ");
        let mut y = format!(
            "# pmsm sweep {n}: {m} shards as a Kubernetes Indexed Job, and the merge (written by\n\
             # `pmsm sweep plan`). Submit with `kubectl apply -f sweep-k8s.yaml`. Outputs go to\n\
             # {dir} on the claim {name}-data (ReadWriteMany: the pods may run on different\n\
             # nodes; set storageClassName if the default class cannot). The merge Job waits\n\
             # until every shard has finished, then writes the merged sweep into {dir}.\n\
             apiVersion: v1\n\
             kind: PersistentVolumeClaim\n\
             metadata:\n  name: {nq}\n\
             spec:\n  accessModes: [\"ReadWriteMany\"]\n  resources:\n    requests:\n      storage: \"1Gi\"\n",
            n = self.name,
            nq = yq(&format!("{name}-data")),
        );
        let mut mounts = String::from("        - name: data\n          mountPath: \"/data\"\n");
        let mut volumes = format!(
            "      - name: data\n        persistentVolumeClaim:\n          claimName: {}\n",
            yq(&format!("{name}-data"))
        );
        if let Some(text) = &self.spec_text {
            let _ = write!(
                y,
                "---\napiVersion: v1\nkind: ConfigMap\nmetadata:\n  name: {}\ndata:\n  spec.toml: {}\n",
                yq(&format!("{name}-spec")),
                yq(text)
            );
            mounts.push_str(
                "        - name: spec\n          mountPath: \"/etc/pmsm-sweep\"\n          readOnly: true\n",
            );
            let _ = write!(
                volumes,
                "      - name: spec\n        configMap:\n          name: {}\n",
                yq(&format!("{name}-spec"))
            );
        }
        let job = |jname: &str, head: &str, restart: &str, cmd: &[String], cpu: u64| {
            format!(
                "---\napiVersion: batch/v1\nkind: Job\nmetadata:\n  name: {}\nspec:\n{head}  \
                 template:\n    spec:\n      restartPolicy: {restart}\n      containers:\n      \
                 - name: pmsm\n        image: {}\n        command: [{}]\n        resources:\n          \
                 requests:\n            cpu: \"{cpu}\"\n            memory: \"512Mi\"\n        \
                 volumeMounts:\n{mounts}      volumes:\n{volumes}",
                yq(jname),
                yq(image),
                list(cmd)
            )
        };
        // Each index is retried on its own (a restarted shard rewrites only its directory).
        let shards_head = format!(
            "  completionMode: Indexed\n  completions: {m}\n  parallelism: {m}\n  \
             backoffLimitPerIndex: 3\n"
        );
        y.push_str(&job(&name, &shards_head, "Never", &shard, self.cpus));
        y.push_str(&job(&format!("{name}-merge"), "  backoffLimit: 0\n", "Never", &merge, 1));
        y
    }
}

/// A lowercase RFC 1123 label of at most `max` characters (Kubernetes object names).
fn dns_label(s: &str, max: usize) -> String {
    let mut out: String = s
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' })
        .collect();
    out.truncate(max);
    let t = out.trim_matches('-').to_string();
    if t.is_empty() {
        "sweep".into()
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let v: Vec<(String, String)> =
            vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |name: &str| v.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone())
    }

    fn shard(vars: &[(&str, &str)], shards: Option<u64>) -> Result<(u64, u64), String> {
        shard_from_env(&env(vars), shards)
            .map(|s| (s.shard.index, s.shard.count))
            .map_err(|e| e.to_string())
    }

    /// The variables sbatch set for `--array=0-3` and `--array=1-3` (recorded from a real
    /// slurmd 22.05), and a stepped array `--array=0-6:3`.
    #[test]
    fn slurm_arrays_from_0_from_1_and_stepped() {
        let zero = |id: &str| {
            vec![
                ("SLURM_ARRAY_TASK_ID", id.to_string()),
                ("SLURM_ARRAY_TASK_MIN", "0".into()),
                ("SLURM_ARRAY_TASK_MAX", "3".into()),
                ("SLURM_ARRAY_TASK_COUNT", "4".into()),
                ("SLURM_ARRAY_TASK_STEP", "1".into()),
            ]
        };
        for (id, k) in [("0", 1), ("3", 4)] {
            let v = zero(id);
            let v: Vec<(&str, &str)> = v.iter().map(|(a, b)| (*a, b.as_str())).collect();
            assert_eq!(shard(&v, None), Ok((k, 4)));
            assert_eq!(shard(&v, Some(4)), Ok((k, 4)));
            assert!(shard(&v, Some(5)).unwrap_err().contains("--shards 5"));
        }
        // 1-based, with only _MAX (older Slurm) or only _COUNT.
        let one = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ];
        assert_eq!(shard(&one, None), Ok((1, 3)));
        let one = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(shard(&one, None), Ok((3, 3)));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_STEP", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(shard(&stepped, None), Ok((3, 3)));
        let from = shard_from_env(&env(&stepped), None).unwrap().from;
        assert_eq!(from, "SLURM_ARRAY_TASK_ID=6 (array 0-6:3)");
    }

    #[test]
    fn slurm_refusals_name_the_variables() {
        // --array=1,3,7 (real values): 3 tasks do not fill 1-7.
        let list = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_STEP", "1"),
        ];
        let e = shard(&list, None).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT=3") && e.contains("--array=0-2"), "{e}");
        let e = shard(&[("SLURM_ARRAY_TASK_ID", "3")], None).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_MIN"), "{e}");
        let e = shard(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "0")], None)
            .unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT") && e.contains("SLURM_ARRAY_TASK_MAX"), "{e}");
        let out = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(shard(&out, None).unwrap_err().contains("SLURM_ARRAY_TASK_ID=4"));
        let bad = [("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_MIN", "0")];
        assert!(shard(&bad, None).unwrap_err().contains("SLURM_ARRAY_TASK_ID=`x`"));
    }

    #[test]
    fn kubernetes_index_from_0_needs_the_count_from_shards() {
        assert_eq!(shard(&[("JOB_COMPLETION_INDEX", "0")], Some(4)), Ok((1, 4)));
        assert_eq!(shard(&[("JOB_COMPLETION_INDEX", "3")], Some(4)), Ok((4, 4)));
        let e = shard(&[("JOB_COMPLETION_INDEX", "3")], None).unwrap_err();
        assert!(e.contains("JOB_COMPLETION_INDEX=3") && e.contains("--shards M"), "{e}");
        let e = shard(&[("JOB_COMPLETION_INDEX", "4")], Some(4)).unwrap_err();
        assert!(e.contains("outside the 4 shards"), "{e}");
        assert!(shard(&[("JOB_COMPLETION_INDEX", "0")], Some(0)).is_err());
    }

    #[test]
    fn aws_batch_index_with_size_or_shards() {
        let v = [("AWS_BATCH_JOB_ARRAY_INDEX", "2"), ("AWS_BATCH_JOB_ARRAY_SIZE", "5")];
        assert_eq!(shard(&v, None), Ok((3, 5)));
        assert!(shard(&v, Some(4)).unwrap_err().contains("AWS_BATCH_JOB_ARRAY_SIZE=5"));
        assert_eq!(shard(&[("AWS_BATCH_JOB_ARRAY_INDEX", "0")], Some(2)), Ok((1, 2)));
        assert!(shard(&[("AWS_BATCH_JOB_ARRAY_INDEX", "0")], None).is_err());
    }

    #[test]
    fn none_or_two_schedulers_is_an_error_naming_the_variables() {
        let e = shard(&[("HOME", "/root")], Some(4)).unwrap_err();
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_MIN",
            "JOB_COMPLETION_INDEX",
            "AWS_BATCH_JOB_ARRAY_INDEX",
            "--shard K/M",
        ] {
            assert!(e.contains(v), "{e}");
        }
        // An empty variable counts as unset.
        assert!(shard(&[("JOB_COMPLETION_INDEX", "")], Some(2)).is_err());
        let two = [("JOB_COMPLETION_INDEX", "0"), ("AWS_BATCH_JOB_ARRAY_INDEX", "0")];
        let e = shard(&two, Some(2)).unwrap_err();
        assert!(e.contains("JOB_COMPLETION_INDEX, AWS_BATCH_JOB_ARRAY_INDEX"), "{e}");
    }

    #[test]
    fn shard_dir_names_round_trip() {
        let s = Shard { index: 3, count: 12 };
        assert_eq!(shard_dir_name(s), "shard-3-of-12");
        assert_eq!(parse_shard_dir_name("shard-3-of-12"), Some((3, 12)));
        assert_eq!(parse_shard_dir_name("shard-3-12"), None);
        assert_eq!(parse_shard_dir_name("logs"), None);
    }

    #[test]
    fn shell_words_and_dns_labels() {
        assert_eq!(sh("/usr/bin/pmsm"), "/usr/bin/pmsm");
        assert_eq!(sh("a b'c"), "'a b'\\''c'");
        assert_eq!(dns_label("pmsm-Fig3_Robust", 63), "pmsm-fig3-robust");
        assert_eq!(dns_label("__", 63), "sweep");
    }
}
