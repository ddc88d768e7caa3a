//! End-to-end tests of the failures a hostile run found (issue 10): each reproduces the
//! failure first, then checks the fix. Bad input exits 2 naming the field; a failed command
//! leaves the output directory as it was.

use std::path::Path;
use std::time::Duration;

use assert_cmd::Command;
use predicates::prelude::*;

fn pmsm() -> Command {
    let mut c = Command::cargo_bin("pmsm").unwrap();
    // Any hang is a failure, not a stuck test suite.
    c.timeout(Duration::from_secs(120));
    c
}

/// `--jobs` far beyond the machine is refused with the allowed range, before anything is
/// read or written (it used to start 10 000 threads).
#[test]
fn absurd_jobs_are_refused_with_the_allowed_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    for jobs in ["10000", "100000000"] {
        pmsm()
            .args(["sweep", "fig3-robust", "--runs", "2", "--no-plots", "--jobs", jobs, "--out"])
            .arg(&out)
            .timeout(Duration::from_secs(20))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--jobs").and(predicate::str::contains("1..=")));
        pmsm()
            .args(["tune", "fig3-drive-adaptive", "--max-evals", "12", "--jobs", jobs, "--out"])
            .arg(&out)
            .timeout(Duration::from_secs(20))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--jobs").and(predicate::str::contains("1..=")));
    }
    assert!(!out.exists(), "refused input wrote {}", out.display());
}

/// Every path under `dir` with a hash of its file's contents, sorted.
fn snapshot(dir: &Path) -> Vec<(String, u64)> {
    use std::hash::{Hash, Hasher};
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let mut h = std::collections::hash_map::DefaultHasher::new();
            if p.is_dir() {
                stack.push(p.clone());
            } else {
                std::fs::read(&p).unwrap().hash(&mut h);
            }
            let body = h.finish();
            out.push((p.display().to_string(), body));
        }
    }
    out.sort();
    out
}

/// An output directory `o` holding an old file and a directory where the command wants to
/// write `blocked`: the command must fail (exit 1) and leave `o` exactly as it was.
fn fails_and_changes_nothing(dir: &Path, blocked: &str, args: &[&str]) {
    let o = dir.join("o");
    std::fs::create_dir_all(o.join(blocked)).unwrap();
    std::fs::write(o.join("old.txt"), b"kept").unwrap();
    let before = snapshot(dir);
    pmsm()
        .current_dir(dir)
        .args(args)
        .args(["--out", "o"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains(blocked));
    assert_eq!(snapshot(dir), before, "`pmsm {}` changed its output directory", args.join(" "));
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).unwrap();
}

fn shown(name: &str) -> String {
    let out = pmsm().args(["scenario", "show", name]).output().unwrap();
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn a_failed_run_or_paper_changes_nothing_visible() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "fig3.toml", &shown("fig3"));
    let run = ["run", "fig3.toml", "--set", "timing.duration=0.2"];
    fails_and_changes_nothing(d.path(), "metrics.json", &run);
    let d = tempfile::tempdir().unwrap();
    fails_and_changes_nothing(d.path(), "report.html", &["paper", "--set", "timing.duration=0.3"]);
}

const SWEEP: &str = r#"name = "tiny"
base = "fig3"
runs = 2
seed = 1
controllers = ["CVSC"]
[set]
friction = { kind = "none" }
"timing.integrator" = "exact"
"timing.duration" = 0.2
[[vary]]
path = "motor.j"
mode = "relative"
dist = "uniform"
low = -0.5
high = 0.5
"#;

#[test]
fn a_failed_sweep_or_merge_changes_nothing_visible() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "tiny.toml", SWEEP);
    fails_and_changes_nothing(d.path(), "summary.json", &["sweep", "tiny.toml", "--no-plots"]);
    for k in ["1/2", "2/2"] {
        let out = format!("s{}", &k[..1]);
        pmsm()
            .current_dir(d.path())
            .args(["sweep", "tiny.toml", "--shard", k, "--out", &out])
            .assert()
            .success();
    }
    let d2 = d.path().join("m");
    std::fs::create_dir(&d2).unwrap();
    for s in ["s1", "s2"] {
        std::fs::rename(d.path().join(s), d2.join(s)).unwrap();
    }
    fails_and_changes_nothing(&d2, "summary.md", &["sweep", "merge", "s1", "s2"]);
}

const SMALL: &str = r#"name = "small"
[timing]
ts = 1e-3
duration = 0.2
[reference]
kind = "step"
amplitude = 1.0
time = 0.0
[[controllers]]
kind = "sliding_mode"
name = "smc"
c = 30.0
k = 0.01
switching = { kind = "sign", q = 0.5 }
"#;

const TUNE: &str = r#"scenario = "small.toml"
controller = "smc"
seed = 3
[[gains]]
path = "controllers[0].k"
min = 0.005
max = 1.0
[optimizer]
population = 4
[budget]
max_evals = 8
"#;

#[test]
fn a_failed_tune_changes_nothing_visible() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "small.toml", SMALL);
    write(d.path(), "tune.toml", TUNE);
    fails_and_changes_nothing(d.path(), "comparison.png", &["tune", "tune.toml"]);
}

/// `timing.substeps = 100000` on fig3-drive validated (≈ 14 minutes of work): the work
/// estimate is refused with the numbers and the flag, and the flag raises the limit.
#[test]
fn unbounded_work_is_refused_by_validate_and_run_and_a_flag_raises_the_limit() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "drive.toml", &shown("fig3-drive"));
    for cmd in ["validate", "run"] {
        pmsm()
            .current_dir(d.path())
            .args([cmd, "drive.toml", "--set", "timing.substeps=100000"])
            .assert()
            .code(2)
            .stderr(
                predicate::str::contains("timing.substeps")
                    .and(predicate::str::contains("--max-work"))
                    .and(predicate::str::contains("drive.toml:")),
            );
    }
    assert!(!d.path().join("out").exists());
    pmsm()
        .current_dir(d.path())
        .args(["validate", "drive.toml", "--set", "timing.substeps=100000"])
        .args(["--max-work", "100000000000"])
        .assert()
        .success()
        .stdout(predicate::str::contains("work"));
}

/// A run longer than two seconds reports its progress on stderr (here forced, stderr being
/// a pipe); a short one prints nothing there.
#[test]
fn a_long_run_shows_progress_with_the_flag() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "fig3.toml", &shown("fig3"));
    // Four controllers × 3 s with 80 RK4 substeps: several seconds in a debug build (the
    // figures' default `exact` integrator ignores substeps, so RK4 is asked for).
    let long = [
        "run",
        "fig3.toml",
        "--set",
        "timing.duration=3",
        "--set",
        "timing.integrator=\"rk4\"",
        "--set",
        "timing.substeps=80",
    ];
    pmsm().current_dir(d.path()).args(long).arg("--progress").assert().success().stderr(
        predicate::str::contains("run fig3:  10 %").and(predicate::str::contains("done in")),
    );
    pmsm()
        .current_dir(d.path())
        .args(["run", "fig3.toml", "--set", "timing.duration=0.05", "--progress"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
}

/// `--runs 1000000000000` was accepted (and ran while memory grew): it needs --many-runs.
#[test]
fn absurd_runs_need_a_confirmation() {
    let d = tempfile::tempdir().unwrap();
    pmsm()
        .args(["sweep", "fig3-robust", "--runs", "1000000000000", "--out"])
        .arg(d.path().join("x"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--many-runs"));
    write(d.path(), "big.toml", &SWEEP.replace("runs = 2", "runs = 5000000"));
    pmsm()
        .current_dir(d.path())
        .args(["sweep", "big.toml", "--out", "x"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("big.toml:").and(predicate::str::contains("runs")));
    assert!(!d.path().join("x").exists());
}

/// A `[[vary]] name` equal to a fixed column, a metric, a grid column or empty gave an
/// ambiguous runs.csv header: refused, naming `vary[k].name` with file and line.
#[test]
fn vary_names_that_clash_or_are_empty_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let grid = "\n[[grid]]\npath = \"controllers[0].c\"\nvalues = [50.0, 100.0]\n";
    for (name, extra, why) in [
        ("status", "", "already a column"),
        ("iae", "", "already a column"),
        ("", "", "must not be empty"),
        ("controllers[0].c", grid, "[[grid]] column"),
    ] {
        let spec = SWEEP.replace("high = 0.5\n", &format!("high = 0.5\nname = \"{name}\"\n"));
        write(d.path(), "v.toml", &format!("{spec}{extra}"));
        pmsm()
            .current_dir(d.path())
            .args(["sweep", "v.toml", "--out", "x"])
            .assert()
            .code(2)
            .stderr(
                predicate::str::contains("v.toml:")
                    .and(predicate::str::contains("vary[0].name"))
                    .and(predicate::str::contains(why)),
            );
    }
    assert!(!d.path().join("x").exists());
}

/// A shard whose metric cell reads `NaN` merged with exit 0 (null quantiles): refused with
/// the file and line.
#[test]
fn merge_refuses_a_nan_metric_cell_with_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "tiny.toml", SWEEP);
    for k in ["1/2", "2/2"] {
        let out = format!("s{}", &k[..1]);
        pmsm()
            .current_dir(d.path())
            .args(["sweep", "tiny.toml", "--shard", k, "--out", &out])
            .assert()
            .success();
    }
    // Replace the first metric (iae) of the first row of shard 2 by NaN.
    let csv = d.path().join("s2/runs.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let iae = header.iter().position(|h| *h == "iae").unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    cells[iae] = "NaN".into();
    lines[1] = cells.join(",");
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    pmsm()
        .current_dir(d.path())
        .args(["sweep", "merge", "s1", "s2", "--out", "m"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("runs.csv:2:").and(predicate::str::contains("NaN")));
    assert!(!d.path().join("m").exists());
}

/// A sweep sent SIGINT or SIGTERM while it runs stops, removes its temporary files (the
/// `.pmsm-tmp-*` runs.csv being streamed and the output directory it created) and exits
/// 130 or 143. The signal is a real one, sent by `kill` to the child process.
#[test]
fn an_interrupted_sweep_removes_its_temporaries_and_exits_128_plus_the_signal() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("x");
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("pmsm"))
            .args(["sweep", "fig3-robust", "--runs", "400", "--no-plots", "--jobs", "1", "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the sweep streams its rows into a temporary file.
        let start = std::time::Instant::now();
        let streaming = || {
            std::fs::read_dir(&out).is_ok_and(|rd| {
                rd.flatten().any(|e| e.file_name().to_string_lossy().starts_with(".pmsm-tmp-"))
            })
        };
        while !streaming() {
            assert!(start.elapsed() < Duration::from_secs(60), "the sweep never started");
            assert!(child.try_wait().unwrap().is_none(), "the sweep ended before the signal");
            std::thread::sleep(Duration::from_millis(50));
        }
        let pid = child.id().to_string();
        let kill = std::process::Command::new("kill").args([&format!("-{signal}"), &pid]).status();
        assert!(kill.unwrap().success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}: {status:?}");
        assert!(!out.exists(), "SIG{signal} left {:?}", std::fs::read_dir(&out).map(|r| r.count()));
    }
}

/// `pmsm tune` sent SIGINT or SIGTERM while it searches stops between simulations, writes
/// nothing (the output directory is not created) and exits 130 or 143, like a sweep. The
/// spec is the built-in example with a 600 s time budget instead of its 240 evaluations, so
/// that progress is printed after every generation (the signal is sent after the first)
/// and the tuning cannot end on its own first.
#[test]
fn an_interrupted_tuning_writes_nothing_and_exits_128_plus_the_signal() {
    use std::io::BufRead;
    let text = include_str!("../../../scenarios/tune/fig3-drive-adaptive.toml");
    assert!(text.contains("max_evals = 240"));
    let text = text.replace("max_evals = 240", "max_time = 600.0");
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "long.toml", &text);
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let out = d.path().join("x");
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("pmsm"))
            .args(["tune", "long.toml", "--jobs", "1", "--out"])
            .arg(&out)
            .current_dir(d.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        assert!(line.starts_with("tune: "), "not a progress line: {line:?}");
        let pid = child.id().to_string();
        let kill = std::process::Command::new("kill").args([&format!("-{signal}"), &pid]).status();
        assert!(kill.unwrap().success());
        let start = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                panic!("SIG{signal}: the tuning did not stop within 60 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut rest = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut rest);
        assert_eq!(status.code(), Some(code), "SIG{signal}: {status:?}, stderr {rest}");
        assert!(rest.contains("interrupted by signal"), "{rest}");
        assert!(!out.exists(), "SIG{signal} left {:?}", std::fs::read_dir(&out).map(|r| r.count()));
    }
}

/// What fails at t = 0 validated and then exited 1 at the run: `validate` (and `run`) now
/// run the first sample and refuse it as bad input naming the controller.
#[test]
fn validate_catches_what_fails_at_t_0() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "fig3.toml", &shown("fig3"));
    write(d.path(), "fig4.toml", &shown("fig4"));
    for (file, set) in [
        ("fig3.toml", "initial.theta=2e6"),
        ("fig3.toml", "reference.high=1e308"),
        ("fig4.toml", "reference.frequency=4999"),
    ] {
        for cmd in ["validate", "run"] {
            pmsm()
                .current_dir(d.path())
                .args(
                    [cmd, file, "--set", set, "--out", "o"]
                        .get(..if cmd == "run" { 6 } else { 4 })
                        .unwrap(),
                )
                .assert()
                .code(2)
                .stderr(
                    predicate::str::contains("fails at t = 0")
                        .and(predicate::str::contains("controllers[")),
                );
        }
    }
    assert!(!d.path().join("o").exists());
}

/// Messages of issue 10: a negative index, a quoted key, a non-UTF-8 file, a built-in.
#[test]
fn messages_name_the_index_range_the_quoted_key_the_line_and_the_built_in() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "fig3.toml", &shown("fig3"));
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig3.toml", "--set", "controllers.-1.k=1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a valid index, give 0..=3"));
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig3.toml", "--set", "\"timing.ts\"=2e-4"])
        .assert()
        .success()
        .stdout(predicate::str::contains("T_s = 0.0002 s"));
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig3.toml", "--set", "timing.substeps=100000000000000000000"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("out of range").and(predicate::str::contains("string").not()),
        );
    std::fs::write(d.path().join("bad.toml"), b"name = \"x\"\n# caf\xe9\n").unwrap();
    pmsm()
        .current_dir(d.path())
        .args(["validate", "bad.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.toml:2:6: not UTF-8"));
    pmsm()
        .current_dir(d.path())
        .args(["paper", "--set", "motor.j=-1", "--out", "p"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("built-in fig3")
                .and(predicate::str::contains("scenarios/").not()),
        );
}

/// `pmsm validate` on a sweep or tuning spec said "unknown field `base`": it now checks each
/// as what it is, with the spec's own errors.
#[test]
fn validate_recognises_sweep_and_tuning_specs() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "tiny.toml", SWEEP);
    write(d.path(), "small.toml", SMALL);
    write(d.path(), "tune.toml", TUNE);
    pmsm()
        .current_dir(d.path())
        .args(["validate", "tiny.toml"])
        .assert()
        .success()
        .stdout(predicate::str::contains("a sweep spec: 2 runs"));
    pmsm()
        .current_dir(d.path())
        .args(["validate", "tune.toml"])
        .assert()
        .success()
        .stdout(predicate::str::contains("a tuning spec: 1 gain(s) of `smc`"));
    write(d.path(), "bad.toml", &SWEEP.replace("low = -0.5", "low = 2.0"));
    pmsm().current_dir(d.path()).args(["validate", "bad.toml"]).assert().code(2).stderr(
        predicate::str::contains("vary[0].high")
            .and(predicate::str::contains("unknown field").not()),
    );
}
