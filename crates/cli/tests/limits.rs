//! End-to-end tests of the guards a user can hit with a valid-looking file: traces too large
//! to keep in memory, controller names that would write the same file, unbounded substeps.
//! Each is bad input: exit 2, the key path and line named, nothing written.

use assert_cmd::Command;
use predicates::prelude::*;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

fn scenario(extra: &str) -> String {
    format!(
        "name = \"t\"\n[timing]\nduration = 0.01\n{extra}\n\
         [[controllers]]\nname = \"A\"\nkind = \"pid\"\n"
    )
}

fn rejects(text: &str, expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let mut assert = pmsm().arg("run").arg(&file).arg("--out").arg(&out).assert().code(2);
    for e in expected {
        assert = assert.stderr(predicate::str::contains(*e));
    }
    assert!(!out.exists(), "an output directory was created for bad input");
}

#[test]
fn a_trace_too_large_for_memory_names_output_decimation() {
    // 2e7 samples at T_s = 100 µs, one row each: over the 1e7-row limit.
    let text = scenario("").replace("duration = 0.01", "duration = 2000.0");
    rejects(&text, &["output.decimation", "set output.decimation >= 2"]);
    // With decimation the same run is accepted by `validate`.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, format!("{text}\n[output]\ndecimation = 2\n")).unwrap();
    pmsm().arg("validate").arg(&file).assert().success();
}

#[test]
fn names_that_differ_only_in_case_are_rejected() {
    let text = format!("{}\n[[controllers]]\nname = \"a\"\nkind = \"cascade\"\n", scenario(""));
    rejects(&text, &["controllers[1].name", "same output file `a`", "s.toml:"]);
}

#[test]
fn absurd_substeps_are_rejected() {
    let text = scenario("substeps = 4000000000");
    rejects(&text, &["timing.substeps", "[1, 100000]"]);
}
