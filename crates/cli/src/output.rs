//! Atomic output files.
//!
//! Every file the command writes goes through [`write_atomic`]: the bytes are written to a
//! named temporary file in the *same directory* as the target, flushed to disk, then renamed
//! over the target. A rename within one directory is atomic on POSIX file systems, so a
//! reader sees either the old file or the complete new one, and a failure (disk full, kill)
//! leaves no half-written target behind; the temporary file is removed when it is dropped.

use std::fs;
use std::path::Path;

use crate::error::{CliError, Result};

/// Creates `dir` and its parents if needed.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir)
        .map_err(|e| CliError::run(format!("cannot create directory {}: {e}", dir.display())))
}

/// Writes `bytes` to `path` atomically ([`pmsm_output::write_atomic`]); a failure is a run
/// failure (exit status 1). The parent directory must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    pmsm_output::write_atomic(path, bytes).map_err(|e| CliError::run(e.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_is_a_run_failure_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/dir/a.txt");
        let err = write_atomic(&target, b"x").unwrap_err();
        assert_eq!(err.exit_code(), std::process::ExitCode::from(1));
        assert!(err.message.contains("a.txt"), "{}", err.message);
    }
}
