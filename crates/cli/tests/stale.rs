//! Issue 10 through the CLI: stale inputs, the drift flag, signals in `sweep merge`. The built-in
//! `fig3-drive-stale` stops at the supervisor's watchdog trip and writes nothing; shortened
//! below the watchdog it completes; `metrics.json` carries `e_hat_settled`.

use std::path::Path;
use std::time::Duration;

use assert_cmd::Command;
use predicates::prelude::*;

fn pmsm() -> Command {
    let mut c = Command::cargo_bin("pmsm").unwrap();
    c.timeout(Duration::from_secs(120));
    c
}

fn shown(dir: &Path, name: &str) {
    let out = pmsm().args(["scenario", "show", name]).output().unwrap();
    assert!(out.status.success());
    std::fs::write(dir.join(format!("{name}.toml")), out.stdout).unwrap();
}

#[test]
fn the_stale_builtin_trips_the_watchdog_and_completes_when_the_freeze_is_short() {
    let d = tempfile::tempdir().unwrap();
    shown(d.path(), "fig3-drive-stale");
    // The freeze starts at sample 15000 (1.5 s); 10 stale samples are allowed (1 ms at
    // 100 µs), the 11th, t = 1.5010 s, trips. The run is a failure (exit 1), nothing written.
    pmsm()
        .current_dir(d.path())
        .args(["run", "fig3-drive-stale.toml", "--set", "timing.duration=1.6", "--out", "o"])
        .assert()
        .code(1)
        .stderr(
            predicate::str::contains("controller fault at t = 1.501000 s")
                .and(predicate::str::contains("stale measurement")),
        );
    assert!(!d.path().join("o").exists());
    // validate passes: nothing is wrong at t = 0.
    pmsm().current_dir(d.path()).args(["validate", "fig3-drive-stale.toml"]).assert().success();
    // A 0.5 ms freeze (5 samples) is within the watchdog: the run completes.
    pmsm()
        .current_dir(d.path())
        .args(["run", "fig3-drive-stale.toml", "--set", "timing.duration=1.6"])
        .args(["--set", "sensor_faults[2].duration=5e-4", "--out", "o"])
        .assert()
        .success();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("o/metrics.json")).unwrap())
            .unwrap();
    let a = &m["fig3-drive-stale"]["adaptive"];
    assert_eq!(a["fault_rows"], 0, "{a}");
    // The safeguarded law (projection to [0, 10] A) stays within its bound.
    assert!(a["e_hat_max"].as_f64().unwrap() <= 10.0, "{a}");
    // A bad fault field is located by validate.
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig3-drive-stale.toml", "--set", "sensor_faults[0].probability=2"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("sensor_faults[0].probability"));
}

#[test]
fn metrics_json_flags_unsettled_adaptation() {
    let d = tempfile::tempdir().unwrap();
    shown(d.path(), "fig3");
    pmsm()
        .current_dir(d.path())
        .args(["run", "fig3.toml", "--set", "timing.duration=0.6", "--out", "o"])
        .assert()
        .success();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("o/metrics.json")).unwrap())
            .unwrap();
    let fig3 = m["fig3"].as_object().unwrap();
    let mut adaptive = 0;
    for (name, r) in fig3 {
        match (r["e_hat_drift"].as_f64(), r["e_hat_max"].as_f64()) {
            (Some(drift), Some(max)) => {
                // The documented threshold, on the file's own numbers: drift·T/2 ≤ 1 % of
                // max(max Ê, 0.1 A), T = 0.6 s.
                let expected = drift * 0.3 <= 0.01 * max.abs().max(0.1);
                assert_eq!(r["e_hat_settled"].as_bool(), Some(expected), "{name}: {r}");
                adaptive += 1;
            }
            _ => assert!(r["e_hat_settled"].is_null(), "{name}: {r}"),
        }
    }
    assert_eq!(adaptive, 1, "fig3 has one adaptive controller");
    // The paper's law (no safeguard) is still growing after the 0.5 s load step.
    assert_eq!(fig3["adaptive"]["e_hat_settled"], false);
}

/// `pmsm sweep merge` sent SIGINT or SIGTERM (here while it waits for a missing shard) stops
/// at once, writes nothing and exits 130 or 143 (it had no handler: the default action
/// killed it).
#[test]
fn an_interrupted_merge_writes_nothing_and_exits_128_plus_the_signal() {
    let d = tempfile::tempdir().unwrap();
    let spec = "name = \"tiny\"\nbase = \"fig3\"\nruns = 2\nseed = 1\ncontrollers = [\"CVSC\"]\n\
                [set]\nfriction = { kind = \"none\" }\n\"timing.integrator\" = \"exact\"\n\
                \"timing.duration\" = 0.2\n";
    std::fs::write(d.path().join("tiny.toml"), spec).unwrap();
    let sw = d.path().join("sw");
    pmsm()
        .env("JOB_COMPLETION_INDEX", "0")
        .current_dir(d.path())
        .args(["sweep", "tiny.toml", "--shard", "auto", "--shards", "2", "--out", "sw"])
        .assert()
        .success();
    let listing = |dir: &Path| {
        let mut v: Vec<String> = walk(dir);
        v.sort();
        v
    };
    let before = listing(&sw);
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("pmsm"))
            .args(["sweep", "merge", "--no-plots", "--wait", "120"])
            .arg(&sw)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(700));
        assert!(child.try_wait().unwrap().is_none(), "the merge did not wait");
        let pid = child.id().to_string();
        let kill = std::process::Command::new("kill").args([&format!("-{signal}"), &pid]).status();
        assert!(kill.unwrap().success());
        let t = std::time::Instant::now();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}: {status:?}");
        assert!(t.elapsed() < Duration::from_secs(2), "it kept waiting after the signal");
        assert_eq!(listing(&sw), before, "SIG{signal} changed the sweep directory");
    }
}

/// Every path under `dir`, relative.
fn walk(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            out.push(p.strip_prefix(dir).unwrap().display().to_string());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out
}

/// Messages of issue 10: `motor.b = 1e308` (B → 5B at 2.5 s overflows) is blamed on the
/// motor and called inf; a reference at the Nyquist frequency is refused by validate naming
/// the field.
#[test]
fn overflow_and_nyquist_messages_name_the_field() {
    let d = tempfile::tempdir().unwrap();
    shown(d.path(), "fig3");
    shown(d.path(), "fig4");
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig3.toml", "--set", "motor.b=1e308"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("motor.b")
                .and(predicate::str::contains("overflows to inf"))
                .and(predicate::str::contains("events[1]"))
                .and(predicate::str::contains("NaN").not())
                .and(predicate::str::contains("action.factor").not()),
        );
    pmsm()
        .current_dir(d.path())
        .args(["validate", "fig4.toml", "--set", "reference.frequency=5000"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("reference.frequency")
                .and(predicate::str::contains("Nyquist"))
                .and(predicate::str::contains("fails at t = 0").not()),
        );
}

/// `pmsm paper` runs the adaptive drift study (50 × fig3's duration: 10 s here) and
/// reports it: the plot, the four variants in metrics.json, the numbers in the summary.
#[test]
fn paper_reports_the_adaptive_drift() {
    let d = tempfile::tempdir().unwrap();
    let out = pmsm()
        .current_dir(d.path())
        .args(["paper", "--set", "timing.duration=0.2", "--out", "p"])
        .timeout(Duration::from_secs(300))
        .assert()
        .success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("Adaptive drift over 10.00 s"), "{stdout}");
    assert!(stdout.contains("fig3-drive adaptive: Ê = "), "{stdout}");
    let p = d.path().join("p");
    for f in ["fig3-drift/e_hat.png", "fig3-drift/e_hat.svg"] {
        assert!(std::fs::metadata(p.join(f)).unwrap().len() > 1000, "{f}");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("metrics.json")).unwrap()).unwrap();
    let drift = m["fig3-drift"].as_object().unwrap();
    let names: Vec<&str> = drift.keys().map(String::as_str).collect();
    for n in ["paper (no safeguard)", "dead zone 0.5 rad/s", "leakage 0.1 /s", "projection <= 10 A"]
    {
        assert!(names.contains(&n), "{names:?}");
    }
    let paper = &drift["paper (no safeguard)"];
    assert!((paper["duration"].as_f64().unwrap() - 10.0).abs() < 1e-9, "{paper}");
    // The paper's law is still growing after 10 s; the projection holds Ê ≤ 10 A.
    assert_eq!(paper["e_hat_settled"], false, "{paper}");
    assert!(drift["projection <= 10 A"]["e_hat_max"].as_f64().unwrap() <= 10.0);
}
