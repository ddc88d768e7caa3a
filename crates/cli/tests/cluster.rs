//! End-to-end tests of sweeps on a cluster: `--shard auto` from Slurm, Kubernetes and AWS
//! Batch environments into `DIR/shard-K-of-M`, `pmsm sweep merge DIR` (the same bytes as
//! the unsharded run; every refusal named, exit 2, nothing written), a re-run shard
//! replacing only its own files by rename, and `pmsm sweep plan`. A real Slurm runs the
//! emitted script in `.ci/slurm.sh`.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// A sweep of 5 runs over the Fig. 3 scenario cut to 0.6 s, frictionless with the exact
/// integrator, one controller and one uncertain parameter (quick in a debug build).
const SPEC: &str = r#"name = "tiny"
base = "fig3"
runs = 5
seed = 3
controllers = ["adaptive"]

[set]
friction = { kind = "none" }
"timing.integrator" = "exact"
"timing.duration" = 0.6

[[vary]]
path = "motor.j"
mode = "relative"
dist = "uniform"
low = -0.4
high = 0.4
"#;

/// Every variable `--shard auto` reads, removed so that the test's own environment (a CI
/// job inside Slurm, say) cannot leak in.
const VARS: [&str; 8] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
    "AWS_BATCH_JOB_ARRAY_INDEX",
    "AWS_BATCH_JOB_ARRAY_SIZE",
];

fn pmsm(env: &[(&str, &str)]) -> Command {
    let mut c = Command::cargo_bin("pmsm").unwrap();
    for v in VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c
}

struct Fixture {
    _dir: tempfile::TempDir,
    root: PathBuf,
    spec: PathBuf,
}

fn fixture() -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let spec = root.join("tiny.toml");
    std::fs::write(&spec, SPEC).unwrap();
    Fixture { _dir: dir, root, spec }
}

/// `pmsm sweep SPEC --shard auto --out DIR` with `env` (and `extra` arguments): stdout.
fn auto_shard(f: &Fixture, dir: &Path, env: &[(&str, &str)], extra: &[&str]) -> String {
    let a = pmsm(env)
        .arg("sweep")
        .arg(&f.spec)
        .args(["--shard", "auto", "--jobs", "1", "--out"])
        .arg(dir)
        .args(extra)
        .assert()
        .success();
    String::from_utf8(a.get_output().stdout.clone()).unwrap()
}

/// Shards 1..3 of 3: two from a Kubernetes index (from 0, count from --shards), one from a
/// 1-based Slurm array (count from SLURM_ARRAY_TASK_MAX).
fn three_shards(f: &Fixture, dir: &Path) {
    let s = auto_shard(f, dir, &[("JOB_COMPLETION_INDEX", "0")], &["--shards", "3"]);
    assert!(s.contains("shard 1/3 (from JOB_COMPLETION_INDEX=0)"), "{s}");
    auto_shard(
        f,
        dir,
        &[("AWS_BATCH_JOB_ARRAY_INDEX", "1"), ("AWS_BATCH_JOB_ARRAY_SIZE", "3")],
        &[],
    );
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "3"),
    ];
    let s = auto_shard(f, dir, &slurm, &[]);
    assert!(s.contains("shard 3/3 (from SLURM_ARRAY_TASK_ID=3 (array 1-3))"), "{s}");
}

fn merge(dir: &Path) -> assert_cmd::assert::Assert {
    pmsm(&[]).args(["sweep", "merge"]).arg(dir).arg("--no-plots").assert()
}

/// Expects `pmsm sweep merge DIR` to exit 2 with every needle in stderr, writing nothing.
fn merge_refuses(dir: &Path, needles: &[&str]) {
    let a = merge(dir).code(2);
    let stderr = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks {n:?}:\n{stderr}");
    }
    assert!(!dir.join("runs.csv").exists(), "a refused merge wrote runs.csv");
}

const COMPARED: [&str; 3] = ["runs.csv", "summary.json", "summary.md"];

#[test]
fn auto_shards_merge_from_their_parent_into_the_bytes_of_the_single_run() {
    let f = fixture();
    let whole = f.root.join("whole");
    pmsm(&[])
        .arg("sweep")
        .arg(&f.spec)
        .args(["--no-plots", "--jobs", "2", "--out"])
        .arg(&whole)
        .assert()
        .success();
    let sw = f.root.join("sw");
    three_shards(&f, &sw);
    for k in 1..=3 {
        assert!(sw.join(format!("shard-{k}-of-3/sweep.json")).is_file());
    }
    // Job files and logs beside the shards are ignored.
    std::fs::create_dir_all(sw.join("logs")).unwrap();
    merge(&sw).success();
    for file in COMPARED {
        assert_eq!(
            std::fs::read(whole.join(file)).unwrap(),
            std::fs::read(sw.join(file)).unwrap(),
            "merged {file} differs from the single run"
        );
    }
}

/// Copies every file of directory `from` into `to`.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn merge_names_missing_duplicated_and_foreign_shards_and_writes_nothing() {
    let f = fixture();
    let sw = f.root.join("sw");
    three_shards(&f, &sw);
    let (s2, s3) = (sw.join("shard-2-of-3"), sw.join("shard-3-of-3"));
    let aside = f.root.join("aside");
    copy_dir(&s3, &aside);

    // Missing: an unfinished shard (no manifest yet), then no directory at all.
    std::fs::remove_file(s3.join("sweep.json")).unwrap();
    merge_refuses(&sw, &["shard-3-of-3: no sweep.json: the shard has not finished"]);
    std::fs::remove_dir_all(&s3).unwrap();
    merge_refuses(&sw, &["shard 3/3 is missing (no ", "shard-3-of-3)"]);

    // Duplicated: shard 2 copied under another name, and a copy named as another shard.
    copy_dir(&aside, &s3);
    copy_dir(&s2, &sw.join("retry"));
    merge_refuses(&sw, &["shard 2/3 is given twice", "retry"]);
    std::fs::remove_dir_all(sw.join("retry")).unwrap();
    copy_dir(&s2, &sw.join("shard-1-of-3"));
    merge_refuses(&sw, &["named shard-1-of-3 but holds shard 2/3"]);
    std::fs::remove_dir_all(sw.join("shard-1-of-3")).unwrap();
    // Re-run from a 0-based Slurm array (count from SLURM_ARRAY_TASK_COUNT).
    let slurm0 = [
        ("SLURM_ARRAY_TASK_ID", "0"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    let s = auto_shard(&f, &sw, &slurm0, &[]);
    assert!(s.contains("shard 1/3 (from SLURM_ARRAY_TASK_ID=0 (array 0-2))"), "{s}");
    merge(&sw).success();
    std::fs::remove_file(sw.join("runs.csv")).unwrap();

    // Another seed, another spec, another version: named with both values, all at once.
    auto_shard(&f, &sw, &[("JOB_COMPLETION_INDEX", "2")], &["--shards", "3", "--seed", "4"]);
    merge_refuses(&sw, &["shard-3-of-3: seed 4 differs from seed 3"]);
    std::fs::write(&f.spec, SPEC.replace("high = 0.4", "high = 0.3")).unwrap();
    auto_shard(&f, &sw, &[("JOB_COMPLETION_INDEX", "2")], &["--shards", "3"]);
    merge_refuses(&sw, &["shard-3-of-3: from another spec", "fingerprint"]);
    std::fs::write(&f.spec, SPEC).unwrap();
    auto_shard(&f, &sw, &[("JOB_COMPLETION_INDEX", "2")], &["--shards", "3"]);
    let m = s2.join("sweep.json");
    let text = std::fs::read_to_string(&m).unwrap();
    let version = format!("\"version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version), "{text}");
    std::fs::write(&m, text.replace(&version, "\"version\": \"0.0.1\"")).unwrap();
    std::fs::remove_dir_all(sw.join("shard-1-of-3")).unwrap();
    merge_refuses(
        &sw,
        &["shard-2-of-3: written by pmsm 0.0.1, but this is pmsm", "shard 1/3 is missing"],
    );

    // A list of shard directories needs --out.
    pmsm(&[]).args(["sweep", "merge"]).arg(&s2).arg(&s3).assert().code(2);
}

/// Path → (bytes, modification time) of every file under `dir`.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>, std::time::SystemTime)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let t = std::fs::metadata(&p).unwrap().modified().unwrap();
                out.push((p.clone(), std::fs::read(&p).unwrap(), t));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_rerun_shard_replaces_only_its_own_files_by_rename() {
    let f = fixture();
    let sw = f.root.join("sw");
    three_shards(&f, &sw);
    merge(&sw).success();
    std::fs::write(sw.join("notes.txt"), "mine").unwrap();
    let s2 = sw.join("shard-2-of-3");
    // A reader holding the old rows open while the shard is re-run (a restarted pod).
    let mut old = std::fs::File::open(s2.join("runs.csv")).unwrap();
    let before = snapshot(&sw);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let k8s = [("JOB_COMPLETION_INDEX", "1")];
    // Two attempts of the same index at once, as Kubernetes may run them.
    let spawn = || {
        let mut c = std::process::Command::new(assert_cmd::cargo::cargo_bin("pmsm"));
        for v in VARS {
            c.env_remove(v);
        }
        c.envs(k8s).arg("sweep").arg(&f.spec).args(["--shard", "auto", "--shards", "3"]);
        c.arg("--out").arg(&sw).stdout(std::process::Stdio::null());
        c.stderr(std::process::Stdio::null()).spawn().unwrap()
    };
    let (mut a, mut b) = (spawn(), spawn());
    assert!(a.wait().unwrap().success() && b.wait().unwrap().success());
    let after = snapshot(&sw);
    assert_eq!(before.len(), after.len(), "files appeared or vanished");
    for ((p0, b0, t0), (p1, b1, t1)) in before.iter().zip(&after) {
        assert_eq!(p0, p1);
        assert_eq!(b0, b1, "{} changed", p0.display());
        if p0.starts_with(&s2) {
            assert_ne!(t0, t1, "{} was not rewritten", p0.display());
        } else {
            assert_eq!(t0, t1, "{} outside the shard was touched", p0.display());
        }
    }
    // The old file was replaced, not rewritten in place: the open handle still reads it whole.
    let mut text = String::new();
    std::io::Read::read_to_string(&mut old, &mut text).unwrap();
    let now = std::fs::read_to_string(s2.join("runs.csv")).unwrap();
    assert_eq!(text, now);
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let ino_old = old.metadata().unwrap().ino();
        let ino_new = std::fs::metadata(s2.join("runs.csv")).unwrap().ino();
        assert_ne!(ino_old, ino_new, "runs.csv was rewritten in place");
    }
}

#[test]
fn shard_auto_without_a_scheduler_exits_2_naming_the_variables() {
    let f = fixture();
    let out = f.root.join("out");
    let a = pmsm(&[])
        .arg("sweep")
        .arg(&f.spec)
        .args(["--shard", "auto", "--out"])
        .arg(&out)
        .assert()
        .code(2);
    let stderr = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    for v in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "AWS_BATCH_JOB_ARRAY_INDEX"] {
        assert!(stderr.contains(v), "{stderr}");
    }
    // Kubernetes gives no count.
    pmsm(&[("JOB_COMPLETION_INDEX", "0")])
        .arg("sweep")
        .arg(&f.spec)
        .args(["--shard", "auto", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--shards M"));
    assert!(!out.exists());
}

#[test]
fn merge_waits_for_the_last_shard() {
    let f = fixture();
    let sw = f.root.join("sw");
    auto_shard(&f, &sw, &[("JOB_COMPLETION_INDEX", "0")], &["--shards", "2"]);
    let mut waiting = std::process::Command::new(assert_cmd::cargo::cargo_bin("pmsm"))
        .args(["sweep", "merge", "--no-plots", "--wait", "120"])
        .arg(&sw)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    auto_shard(&f, &sw, &[("JOB_COMPLETION_INDEX", "1")], &["--shards", "2"]);
    assert!(waiting.wait().unwrap().success());
    assert!(sw.join("summary.md").is_file());
    // Without --wait a missing shard fails at once; with a short wait, after it.
    std::fs::remove_dir_all(sw.join("shard-2-of-2")).unwrap();
    let t = std::time::Instant::now();
    pmsm(&[]).args(["sweep", "merge", "--wait", "1"]).arg(&sw).assert().code(2);
    assert!(t.elapsed().as_secs_f64() >= 1.0);
}

#[test]
fn plan_writes_slurm_and_kubernetes_jobs() {
    let f = fixture();
    let s = f.root.join("slurm");
    pmsm(&[])
        .args(["sweep", "plan"])
        .arg(&f.spec)
        .args(["--shards", "3", "--emit", "slurm", "--runs", "4", "--out"])
        .arg(&s)
        .assert()
        .success()
        .stdout(predicates::str::contains("submit with: sh "));
    let exe = assert_cmd::cargo::cargo_bin("pmsm");
    let exe = std::fs::canonicalize(exe).unwrap();
    let array = std::fs::read_to_string(s.join("shards.sbatch")).unwrap();
    let spec = std::fs::canonicalize(&f.spec).unwrap();
    for needle in [
        "#SBATCH --array=0-2\n".to_string(),
        format!("exec {} sweep {} --runs 4 --shard auto", exe.display(), spec.display()),
        format!("--out {}\n", std::path::absolute(&s).unwrap().display()),
    ] {
        assert!(array.contains(&needle), "shards.sbatch lacks {needle:?}:\n{array}");
    }
    let submit = std::fs::read_to_string(s.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:\"$array\""), "{submit}");
    assert!(s.join("logs").is_dir(), "Slurm needs the log directory to exist");

    let k = f.root.join("k8s");
    let plan_k8s = |extra: &[&str]| {
        let mut c = pmsm(&[]);
        c.args(["sweep", "plan"]).arg(&f.spec).args(["--shards", "3", "--emit", "k8s", "--out"]);
        c.arg(&k).args(extra);
        c.assert()
    };
    plan_k8s(&[]).code(2).stderr(predicates::str::contains("--image"));
    plan_k8s(&["--image", "registry.example/pmsm:1"]).success();
    let y = std::fs::read_to_string(k.join("sweep-k8s.yaml")).unwrap();
    for needle in [
        "completionMode: Indexed",
        "completions: 3",
        "\"--shard\", \"auto\", \"--shards\", \"3\"",
        "\"merge\", \"/data/tiny\", \"--wait\"",
        "kind: ConfigMap",
    ] {
        assert!(y.contains(needle), "manifest lacks {needle:?}:\n{y}");
    }
    // The spec travels verbatim (as a JSON-quoted YAML scalar), so the fingerprint holds.
    let quoted = serde_json::to_string(SPEC).unwrap();
    assert!(y.contains(&format!("spec.toml: {quoted}\n")));
    // More shards than runs, and an image for Slurm, are refused.
    plan_k8s(&["--image", "x", "--runs", "2"]).code(2).stderr(predicates::str::contains("empty"));
    pmsm(&[])
        .args(["sweep", "plan", "fig3-robust", "--shards", "2", "--emit", "slurm", "--image", "x"])
        .assert()
        .code(2);
}
