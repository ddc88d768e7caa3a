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
    let lib = profile_dir().join("libpmsm_ffi.a");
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
