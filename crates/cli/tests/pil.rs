//! `pmsm pil` input errors (exit 2, naming what is wrong) before any emulator is started.
//! The PIL run itself needs qemu-system-arm and the firmware: `.ci/ffi-pil.sh` runs it.

use assert_cmd::Command;
use predicates::prelude::*;
use predicates::str::contains;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

#[test]
fn an_unknown_controller_is_named_with_the_available_ones() {
    let dir = tempfile::tempdir().unwrap();
    pmsm()
        .args(["pil", "fig3", "--controller", "nope", "--out"])
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(contains("--controller: no controller `nope`").and(contains("adaptive")));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
}

#[test]
fn a_missing_firmware_image_says_how_to_build_it() {
    pmsm()
        .args(["pil", "fig3", "--controller", "adaptive", "--firmware", "/no/such.elf"])
        .assert()
        .code(2)
        .stderr(contains("no firmware image at /no/such.elf").and(contains("cargo build")));
}

#[test]
fn a_bad_duration_and_an_unknown_scenario_are_input_errors() {
    pmsm()
        .args(["pil", "fig3", "--controller", "adaptive", "--duration=-1"])
        .assert()
        .code(2)
        .stderr(contains("--duration must be a positive number of seconds, got -1"));
    pmsm()
        .args(["pil", "fig3", "--controller", "adaptive", "--duration", "0"])
        .assert()
        .code(2)
        .stderr(contains("--duration must be"));
    pmsm()
        .args(["pil", "fig9", "--controller", "adaptive"])
        .assert()
        .code(2)
        .stderr(contains("fig9"));
}
