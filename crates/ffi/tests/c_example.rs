//! Builds `examples/c/pmsm_example.c` with the host's gcc against this crate's static
//! library and the committed header, runs it, and requires every check of the C program to
//! pass (it prints "N passed, M failed" and exits non-zero on a failure).

use std::path::{Path, PathBuf};
use std::process::Command;

/// `target/<profile>/`, where cargo puts `libpmsm_ffi.a` (the test binary is in `deps/`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

#[test]
fn the_c_example_compiles_and_passes_on_the_host() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // `cargo test` builds only the rlib for the tests: build the static library itself
    // (same target dir and profile; the test harness no longer holds cargo's lock).
    let dir = profile_dir();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = Command::new(cargo);
    build.args(["build", "--quiet", "-p", "pmsm-ffi", "--lib"]);
    if dir.file_name().is_some_and(|n| n == "release") {
        build.arg("--release");
    }
    assert!(build.status().unwrap().success(), "cargo build -p pmsm-ffi failed");
    let lib = dir.join("libpmsm_ffi.a");
    assert!(lib.exists(), "no static library at {}", lib.display());
    let exe = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pmsm_example");
    let gcc = Command::new("gcc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(root.join("include"))
        .arg(root.join("../../examples/c/pmsm_example.c"))
        .arg(&lib)
        // The libraries Rust's std needs (`rustc --print native-static-libs`).
        .args(["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc", "-o"])
        .arg(&exe)
        .output()
        .expect("gcc must be installed (it is on the project's machines)");
    assert!(gcc.status.success(), "gcc failed:\n{}", String::from_utf8_lossy(&gcc.stderr));
    let run = Command::new(&exe).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "the C example failed:\n{stdout}");
    assert!(stdout.contains(" passed, 0 failed"), "{stdout}");
    assert!(stdout.contains("field \"switching.gamma\""), "{stdout}");
}
