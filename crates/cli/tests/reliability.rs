//! End-to-end tests of the failures a hostile run found (issue 10): each reproduces the
//! failure first, then checks the fix. Bad input exits 2 naming the field; a failed command
//! leaves the output directory as it was.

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
