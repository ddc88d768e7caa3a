//! Atomic output files.
//!
//! Every file the command writes goes through [`write_atomic`]: the bytes are written to a
//! named temporary file in the *same directory* as the target, flushed to disk, then renamed
//! over the target. A rename within one directory is atomic on POSIX file systems, so a
//! reader sees either the old file or the complete new one, and a failure (disk full, kill)
//! leaves no half-written target behind; the temporary file is removed when it is dropped.

use std::fs;
use std::io::Write;
use std::path::Path;

use crate::error::{CliError, Result};

/// Creates `dir` and its parents if needed.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir)
        .map_err(|e| CliError::run(format!("cannot create directory {}: {e}", dir.display())))
}

/// Writes `bytes` to `path` atomically (temporary file in the same directory, then rename).
/// The parent directory must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        CliError::run(format!("cannot write {}: {what}: {e}", path.display()))
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".pmsm-tmp-");
    // tempfile creates 0600 files; outputs are ordinary files (0644 before the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| fail("creating a temporary file", &e))?;
    tmp.write_all(bytes).map_err(|e| fail("writing", &e))?;
    tmp.as_file().sync_all().map_err(|e| fail("syncing", &e))?;
    tmp.persist(path).map_err(|e| fail("renaming into place", &e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_complete_file_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.txt");
        write_atomic(&target, b"first").unwrap();
        write_atomic(&target, b"second, longer").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"second, longer");
        let names: Vec<_> =
            fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
    }

    #[test]
    fn failure_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        // The target is an existing non-empty directory: the rename must fail.
        let target = dir.path().join("occupied");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("x"), b"x").unwrap();
        let err = write_atomic(&target, b"data").unwrap_err();
        assert!(err.message.contains("occupied"), "{}", err.message);
        let names: Vec<_> =
            fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("occupied")], "temporary file left behind");
    }

    #[test]
    fn missing_parent_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/dir/a.txt");
        assert!(write_atomic(&target, b"x").is_err());
        assert!(!target.exists());
    }
}
