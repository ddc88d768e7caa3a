//! End-to-end tests of `pmsm sweep`, `pmsm sweep merge` and `pmsm tune`: outputs written,
//! determinism across --jobs, shard + merge = one run byte for byte, bad input → exit 2
//! naming the field with line and column and writing nothing. Small run counts and short
//! scenarios keep them quick in a debug build.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use predicates::prelude::*;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A sweep over the built-in Fig. 3 scenario cut to 1.2 s (position steps at 0 and 1 s,
/// the load step at 0.5 s), frictionless with the exact integrator, two controllers.
const SPEC: &str = r#"name = "small"
base = "fig3"
runs = 6
seed = 11
controllers = ["CVSC", "adaptive"]

[set]
friction = { kind = "none" }
"timing.integrator" = "exact"
"timing.duration" = 1.2

[[vary]]
path = "motor.j"
mode = "relative"
dist = "uniform"
low = -0.5
high = 0.5

[[vary]]
path = "events[0].action.value"
name = "load_torque"
mode = "relative"
dist = "normal"
mean = 0.0
sd = 0.2
low = -0.5
high = 0.5

[pass]
settling_time = 0.1
"#;

/// Writes `text` as `spec.toml` in a fresh directory.
fn spec_file(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spec.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> String {
    let a = pmsm().arg("sweep").arg(spec).arg("--out").arg(out).args(extra).assert().success();
    String::from_utf8(a.get_output().stdout.clone()).unwrap()
}

fn assert_png(p: &Path) {
    let b = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(b.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", p.display());
}

#[test]
fn sweep_writes_rows_summaries_plots_and_a_page() {
    let (dir, spec) = spec_file(SPEC);
    let out = dir.path().join("out");
    let stdout = sweep(&spec, &out, &["--runs", "4", "--jobs", "2"]);
    // The summary is printed: one row per controller.
    assert!(stdout.contains("| CVSC | 4 |") && stdout.contains("| adaptive | 4 |"), "{stdout}");
    let csv = read(&out.join("runs.csv"));
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in ["run", "controller", "motor.j", "load_torque", "status", "pass", "iae"] {
        assert!(header.contains(&col), "runs.csv lacks `{col}`: {header:?}");
    }
    // --runs 4 overrides the spec's 6: 4 runs × 2 controllers.
    assert_eq!(lines.count(), 8, "{csv}");
    let j = header.iter().position(|c| *c == "motor.j").unwrap();
    for row in csv.lines().skip(1) {
        let x: f64 = row.split(',').nth(j).unwrap().parse().unwrap();
        // Nominal 1.32e-3 ± 50 %.
        assert!((0.66e-3..=1.98e-3).contains(&x), "sampled J = {x}");
    }
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert!(json.is_object());
    assert!(read(&out.join("summary.md")).contains("| CVSC |"));
    for stem in ["box_iae", "box_chattering", "scatter"] {
        assert_png(&out.join(format!("{stem}.png")));
        assert!(read(&out.join(format!("{stem}.svg"))).contains("<svg"));
    }
    assert!(read(&out.join("sweep.html")).starts_with("<section"));
    let page = read(&out.join("report.html"));
    assert!(page.starts_with("<!DOCTYPE html>") && page.contains("<section id=\"sweep-small\""));
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.starts_with('.'), "temporary file left: {name}");
    }
}

#[test]
fn sweep_results_do_not_depend_on_jobs_and_shards_merge_into_the_single_run() {
    let (dir, spec) = spec_file(SPEC);
    let d = dir.path();
    sweep(&spec, &d.join("j1"), &["--jobs", "1", "--no-plots"]);
    sweep(&spec, &d.join("j2"), &["--jobs", "2", "--no-plots"]);
    for f in ["runs.csv", "summary.json", "summary.md"] {
        assert_eq!(read(&d.join("j1").join(f)), read(&d.join("j2").join(f)), "{f} differs");
    }
    let s1 = sweep(&spec, &d.join("s1"), &["--shard", "1/2", "--jobs", "2"]);
    assert!(s1.contains("shard 1/2") && s1.contains("pmsm sweep merge"), "{s1}");
    sweep(&spec, &d.join("s2"), &["--shard", "2/2", "--jobs", "1"]);
    // A shard holds only its rows and the manifest.
    assert!(!d.join("s1/summary.md").exists());
    assert_eq!(read(&d.join("s1/runs.csv")).lines().count(), 1 + 3 * 2);
    pmsm()
        .args(["sweep", "merge"])
        .arg(d.join("s2"))
        .arg(d.join("s1"))
        .arg("--out")
        .arg(d.join("merged"))
        .arg("--no-plots")
        .assert()
        .success()
        .stdout(predicate::str::contains("| CVSC | 6 |"));
    for f in ["runs.csv", "summary.json", "summary.md"] {
        assert_eq!(
            std::fs::read(d.join("j1").join(f)).unwrap(),
            std::fs::read(d.join("merged").join(f)).unwrap(),
            "merged {f} differs from the single run"
        );
    }
    // An incomplete set of shards is refused.
    pmsm()
        .args(["sweep", "merge"])
        .arg(d.join("s1"))
        .arg("--out")
        .arg(d.join("half"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("shard 2/2 is missing"));
}

/// Runs `pmsm <command> SPEC --out DIR <extra>` with DIR in a fresh directory; expects
/// exit 2, every needle in stderr, and no output directory.
fn rejects(command: &str, spec: &Path, extra: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let a = pmsm().arg(command).arg(spec).arg("--out").arg(&out).args(extra).assert().code(2);
    let stderr = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks {n:?}:\n{stderr}");
    }
    assert!(!out.exists(), "{command} {extra:?}: output written for bad input");
}

#[test]
fn bad_sweep_spec_exits_2_naming_the_field_and_writes_nothing() {
    let text =
        SPEC.replace("low = -0.5\nhigh = 0.5\n\n[[vary]]", "low = \"x\"\nhigh = 0.5\n\n[[vary]]");
    let line = text.lines().position(|l| l == "low = \"x\"").unwrap() + 1;
    let (_dir, spec) = spec_file(&text);
    rejects("sweep", &spec, &[], &[&format!("spec.toml:{line}:1: `vary[0].low`"), "invalid type"]);
    // A value the simulator rejects is located at the spec key that wrote it.
    let (_dir, spec) =
        spec_file(&SPEC.replace("\"timing.duration\" = 1.2", "\"timing.duration\" = -1.0"));
    rejects("sweep", &spec, &[], &["`set.timing.duration`", "in the base scenario"]);
    rejects("sweep", Path::new("no-such-sweep"), &[], &["fig3-robust"]);
    rejects("sweep", Path::new("/no/such/spec.toml"), &[], &["cannot read"]);
}

#[test]
fn bad_shard_or_jobs_exits_2_and_writes_nothing() {
    let (_dir, spec) = spec_file(SPEC);
    for (flag, value) in
        [("--shard", "3/2"), ("--shard", "0/2"), ("--shard", "x"), ("--jobs", "0"), ("--runs", "0")]
    {
        rejects("sweep", &spec, &[flag, value], &[flag]);
    }
}

/// Two-phase SMC (eq. 41) on a 1 rad step with an ideal current source at T_s = 1 ms; the
/// controller rejects (K̂_t/Ĵ)·k·T_s ≥ 2, i.e. k ≥ 2/(510·1e-3) = 3.92 A·s/rad, so the
/// upper part of the search range is penalised.
const SMALL: &str = r#"# A small scenario for tuning tests.
name = "small"
[timing]
ts = 1e-3
substeps = 2
duration = 0.4
[reference]
kind = "step"
amplitude = 1.0
time = 0.0
[[controllers]]
kind = "sliding_mode"
name = "smc"
c = 30.0
k = 0.01   # A·s/rad: a slow reaching phase
switching = { kind = "sign", q = 0.5 }
"#;

const TUNE: &str = r#"scenario = "small.toml"
controller = "smc"
seed = 3
[[gains]]
path = "controllers[0].k"
min = 0.005
max = 10.0
log = true
[objective]
tracking = "itae"
[optimizer]
population = 6
[budget]
max_evals = 100
"#;

fn tune_dir(spec: &str) -> (tempfile::TempDir, PathBuf) {
    let (dir, path) = spec_file(spec);
    std::fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    (dir, path)
}

#[test]
fn tune_writes_a_tuned_scenario_that_validate_and_run_accept() {
    let (dir, spec) = tune_dir(TUNE);
    let out = dir.path().join("out");
    pmsm()
        .arg("tune")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--max-evals", "12", "--jobs", "2", "--seed", "5"])
        .assert()
        .success()
        .stdout(predicate::str::contains("12 evaluations"));
    for f in ["tuned.toml", "history.csv", "comparison.md", "comparison.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert_png(&out.join("convergence.png"));
    // --max-evals overrides the spec's 100: one row per evaluation.
    assert_eq!(read(&out.join("history.csv")).lines().count(), 1 + 12);
    let tuned = read(&out.join("tuned.toml"));
    // The base file's comments are kept, the gain is within its bounds.
    assert!(
        tuned.contains("# A small scenario for tuning tests.") && tuned.contains("# A·s/rad"),
        "{tuned}"
    );
    let table: toml::Table = toml::from_str(&tuned).unwrap();
    let k = table["controllers"][0]["k"].as_float().unwrap();
    assert!((0.005..=10.0).contains(&k), "k = {k}");
    let tuned_path = out.join("tuned.toml");
    pmsm()
        .arg("validate")
        .arg(&tuned_path)
        .assert()
        .success()
        .stdout(predicate::str::starts_with("ok: "));
    let run_out = dir.path().join("run");
    pmsm().arg("run").arg(&tuned_path).arg("--out").arg(&run_out).assert().success();
    assert!(run_out.join("small-tuned/smc.csv").is_file());
}

#[test]
fn bad_tune_spec_exits_2_naming_the_field_and_writes_nothing() {
    for (text, needle) in [
        (TUNE.replace("max = 10.0", "max = 0.001"), "spec.toml:7:1: `gains[0].max`"),
        (TUNE.replace("population = 6", "populaton = 6"), "spec.toml:12:1: `optimizer.populaton`"),
        (TUNE.replace("small.toml", "none.toml"), "`scenario`: cannot read"),
    ] {
        let (_dir, spec) = tune_dir(&text);
        rejects("tune", &spec, &[], &[needle]);
    }
    let (_dir, spec) = tune_dir(TUNE);
    rejects("tune", &spec, &["--max-time", "0"], &["budget"]);
    rejects("tune", Path::new("no-such-spec"), &[], &["fig3-drive-adaptive"]);
}

#[test]
fn scenario_list_and_show_cover_sweeps_and_tuning_specs() {
    let a = pmsm().args(["scenario", "list"]).assert().success();
    let text = String::from_utf8(a.get_output().stdout.clone()).unwrap();
    let sweeps = text.find("Sweeps").expect("no sweeps section");
    let tunes = text.find("Tuning specs").expect("no tuning section");
    let at = |name: &str| {
        text.find(&format!("\n{name} ")).unwrap_or_else(|| panic!("{name} not listed"))
    };
    assert!(at("fig3-drive") < sweeps && sweeps < at("fig3-robust") && at("fig3-robust") < tunes);
    assert!(tunes < at("fig3-drive-adaptive"));
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (name, file) in [
        ("fig3-robust", "scenarios/sweeps/fig3-robust.toml"),
        ("fig3-drive-adaptive", "scenarios/tune/fig3-drive-adaptive.toml"),
    ] {
        let a = pmsm().args(["scenario", "show", name]).assert().success();
        assert_eq!(
            String::from_utf8(a.get_output().stdout.clone()).unwrap(),
            read(&repo.join(file))
        );
    }
}

#[test]
fn help_for_sweep_and_tune() {
    for cmd in [&["sweep"][..], &["sweep", "merge"], &["tune"]] {
        pmsm().args(cmd).arg("--help").assert().success().stdout(predicate::str::contains("Usage"));
    }
    pmsm()
        .arg("--help")
        .assert()
        .success()
        .stdout(predicate::str::contains("sweep").and(predicate::str::contains("tune")));
    pmsm().arg("sweep").assert().code(2);
}
