//! End-to-end tests of `pmsm analyze`: the files it promises, numbers with known answers, and
//! bad input (exit 2 naming the option, nothing written).

use std::path::Path;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

/// CVSC and a PID on the frictionless Table 1 motor, paper mode, 0.5 s after a 1 rad step.
const SCENARIO: &str = r#"
name = "an"
[timing]
duration = 0.5
[friction]
kind = "none"
[reference]
kind = "step"
amplitude = 1.0
time = 0.0
[[controllers]]
name = "CVSC"
kind = "sliding_mode"
c = 100.0
k = 0.0
switching = { kind = "sign", q = 40.0 }
[[controllers]]
name = "PID"
kind = "pid"
"#;

fn setup() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("an.toml");
    std::fs::write(&p, SCENARIO).unwrap();
    (dir, p)
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn chattering_of_cvsc_is_measured_and_predicted_at_half_the_sample_rate() {
    let (dir, s) = setup();
    let out = dir.path().join("out");
    pmsm()
        .arg("analyze")
        .arg(&s)
        .args(["--controller", "CVSC", "--what", "chattering", "--points", "8", "--f-min", "50"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("period-2"));
    let j = json(&out.join("chattering/chattering.json"));
    let measured = j["measured"]["s"]["frequency"].as_f64().unwrap();
    let predicted = &j["predicted"]["limit_cycle"];
    assert_eq!(measured, 5000.0);
    assert!((predicted["frequency"].as_f64().unwrap() - 5000.0).abs() < 1e-6);
    let (a, b) = (
        predicted["amplitude"].as_f64().unwrap(),
        j["measured"]["s"]["amplitude"].as_f64().unwrap(),
    );
    assert!((a / b - 1.0).abs() < 0.05, "predicted {a} measured {b}");
    for f in
        ["chattering/nyquist.csv", "chattering/nyquist.png", "chattering/nyquist.svg", "summary.md"]
    {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    let csv = std::fs::read_to_string(out.join("chattering/nyquist.csv")).unwrap();
    assert!(csv.starts_with("omega,re,im,mag_db,phase_deg,thd\n"));
}

#[test]
fn margins_and_freqresp_of_the_pid_are_written() {
    let (dir, s) = setup();
    let out = dir.path().join("out");
    pmsm()
        .arg("analyze")
        .arg(&s)
        .args(["--controller", "PID", "--points", "6", "--f-min", "20"])
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("phase margin"));
    for f in [
        "freqresp/freqresp.csv",
        "freqresp/bode.png",
        "margins/freqresp.csv",
        "margins/disturbance.csv",
        "margins/margins.json",
        "margins/bode.svg",
        "chattering/chattering.json",
    ] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    let csv = std::fs::read_to_string(out.join("freqresp/freqresp.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    // The PID has no switching term: no prediction, said so.
    let j = json(&out.join("chattering/chattering.json"));
    assert!(j["predicted"]["none"].as_str().unwrap().contains("no switching term"));
}

#[test]
fn bad_input_exits_2_naming_the_option_and_writes_nothing() {
    let (dir, s) = setup();
    let out = dir.path().join("out");
    for (args, needle) in [
        (vec!["--controller", "nope"], "--controller"),
        (vec!["--controller", "PID", "--f-min=-1"], "--f-min"),
        (vec!["--controller", "PID", "--f-min", "0"], "--f-min"),
        (vec!["--controller", "PID", "--f-max", "6000"], "--f-max"),
        (vec!["--controller", "PID", "--amplitude", "0"], "--amplitude"),
        (vec!["--controller", "PID", "--points", "1"], "--points"),
    ] {
        pmsm()
            .arg("analyze")
            .arg(&s)
            .args(&args)
            .arg("--out")
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(needle));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
