//! The built-in scenarios, sweeps and tuning specs: the files under `scenarios/`, embedded
//! at compile time so that `pmsm paper`, `pmsm sweep fig3-robust` and
//! `pmsm tune fig3-drive-adaptive` need no files; and opening a document named on the
//! command line or in a spec (a built-in name or a file path).

use std::path::{Path, PathBuf};

/// What a built-in is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A scenario (`scenarios/*.toml`), read by `pmsm run`.
    Scenario,
    /// A sweep spec (`scenarios/sweeps/*.toml`), read by `pmsm sweep`.
    Sweep,
    /// A tuning spec (`scenarios/tune/*.toml`), read by `pmsm tune`.
    Tune,
}

impl Kind {
    /// The noun used in messages and listings.
    pub fn noun(self) -> &'static str {
        match self {
            Kind::Scenario => "scenario",
            Kind::Sweep => "sweep",
            Kind::Tune => "tuning spec",
        }
    }
}

/// A document shipped inside the binary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Builtin {
    /// What it is.
    pub kind: Kind,
    /// Name used on the command line and in specs, e.g. `fig3`.
    pub name: &'static str,
    /// The file under the repository root it was embedded from.
    pub file: &'static str,
    /// Its TOML text.
    pub text: &'static str,
}

impl Builtin {
    /// Its name in messages, `built-in fig3`: the user may not have the repository's file,
    /// and a line:column refers to `pmsm scenario show NAME`'s output.
    pub fn message_name(&self) -> String {
        format!("built-in {}", self.name)
    }

    /// One line about it: its top-level `description` string if it has one, else the first
    /// line of its leading comment.
    pub fn description(&self) -> String {
        if let Ok(t) = toml::from_str::<toml::Table>(self.text) {
            if let Some(d) = t.get("description").and_then(toml::Value::as_str) {
                return d.to_string();
            }
        }
        self.text
            .lines()
            .map_while(|l| l.strip_prefix('#'))
            .map(str::trim)
            .find(|l| !l.is_empty())
            .unwrap_or("")
            .to_string()
    }
}

macro_rules! builtin {
    ($kind:ident, $name:literal, $file:literal) => {
        Builtin {
            kind: Kind::$kind,
            name: $name,
            file: $file,
            text: include_str!(concat!("../../../", $file)),
        }
    };
}

/// Every built-in, scenarios first, then sweeps, then tuning specs.
pub const BUILTINS: [Builtin; 9] = [
    builtin!(Scenario, "fig3", "scenarios/fig3.toml"),
    builtin!(Scenario, "fig4", "scenarios/fig4.toml"),
    builtin!(Scenario, "fig5", "scenarios/fig5.toml"),
    builtin!(Scenario, "fig6", "scenarios/fig6.toml"),
    builtin!(Scenario, "fig3-drive", "scenarios/fig3-drive.toml"),
    builtin!(Scenario, "scurve-cogging", "scenarios/scurve-cogging.toml"),
    builtin!(Scenario, "fig3-drive-stale", "scenarios/fig3-drive-stale.toml"),
    builtin!(Sweep, "fig3-robust", "scenarios/sweeps/fig3-robust.toml"),
    builtin!(Tune, "fig3-drive-adaptive", "scenarios/tune/fig3-drive-adaptive.toml"),
];

/// The built-ins of one kind, in order.
pub fn builtins(kind: Kind) -> impl Iterator<Item = &'static Builtin> {
    BUILTINS.iter().filter(move |b| b.kind == kind)
}

/// The built-in `kind` called `name`, or a message listing the names of that kind.
pub fn builtin(kind: Kind, name: &str) -> Result<&'static Builtin, String> {
    builtins(kind).find(|b| b.name == name).ok_or_else(|| {
        let names: Vec<&str> = builtins(kind).map(|b| b.name).collect();
        format!("no built-in {} `{name}`; available: {}", kind.noun(), names.join(", "))
    })
}

/// A TOML text to read and where it came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Source {
    /// Name for messages: the file path as given (joined to the directory it is relative
    /// to), or the built-in's `file`.
    pub name: String,
    /// The text.
    pub text: String,
    /// The file, if it was read from one (paths inside it are relative to its directory).
    pub path: Option<PathBuf>,
}

/// Reads a file as UTF-8 text; the message names the file.
pub fn read_file(path: &Path) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|e| {
        // Located by line and column (1-based, the column in characters), like every
        // other error in a file.
        let valid = e.utf8_error().valid_up_to();
        let before = String::from_utf8_lossy(e.as_bytes().get(..valid).unwrap_or(&[])).into_owned();
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        format!("{}:{line}:{column}: not UTF-8 text (an invalid byte here)", path.display())
    })
}

/// Whether `reference` names a file rather than a built-in: it ends in `.toml` or contains
/// a path separator.
pub fn is_file_reference(reference: &str) -> bool {
    reference.ends_with(".toml") || reference.contains(['/', '\\'])
}

/// Opens `reference`: a file path (see [`is_file_reference`]; a relative path is taken
/// from `relative_to`, if given, else from the working directory) or the name of a
/// built-in of `kind`. The message says what could not be read or lists the built-ins.
pub fn open(kind: Kind, reference: &str, relative_to: Option<&Path>) -> Result<Source, String> {
    if !is_file_reference(reference) {
        return builtin(kind, reference)
            .map(|b| Source { name: b.message_name(), text: b.text.to_string(), path: None })
            .map_err(|m| format!("{m} (a file path must end in .toml or contain /)"));
    }
    let p = Path::new(reference);
    let full = match relative_to {
        Some(dir) if p.is_relative() => dir.join(p),
        _ => p.to_path_buf(),
    };
    let text = read_file(&full)?;
    Ok(Source { name: full.display().to_string(), text, path: Some(full) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_listed_by_kind() {
        for (i, a) in BUILTINS.iter().enumerate() {
            for b in &BUILTINS[i + 1..] {
                assert_ne!(a.name, b.name);
            }
            assert!(!a.description().is_empty(), "{} has no description", a.name);
        }
        let names: Vec<&str> = builtins(Kind::Scenario).map(|b| b.name).collect();
        assert_eq!(
            names,
            ["fig3", "fig4", "fig5", "fig6", "fig3-drive", "scurve-cogging", "fig3-drive-stale"]
        );
        assert_eq!(
            builtin(Kind::Sweep, "fig3-robust").unwrap().file,
            "scenarios/sweeps/fig3-robust.toml"
        );
        let e = builtin(Kind::Scenario, "fig9").unwrap_err();
        assert!(e.contains("no built-in scenario `fig9`; available: fig3, fig4"), "{e}");
        // A sweep is not a scenario.
        assert!(builtin(Kind::Scenario, "fig3-robust").is_err());
    }

    #[test]
    fn descriptions_come_from_the_key_or_the_leading_comment() {
        let sweep = builtin(Kind::Sweep, "fig3-robust").unwrap();
        assert!(sweep.description().starts_with("Fig. 3 controllers under ±50 %"));
        let tune = builtin(Kind::Tune, "fig3-drive-adaptive").unwrap();
        assert!(tune.description().starts_with("Tune the adaptive two-phase VSC"));
    }

    #[test]
    fn open_reads_files_relative_to_a_directory_and_built_ins_by_name() {
        let d = std::env::temp_dir().join(format!("pmsm-scenario-open-{}", std::process::id()));
        std::fs::create_dir_all(d.join("sub")).unwrap();
        std::fs::write(d.join("sub/a.toml"), "x = 1\n").unwrap();
        let s = open(Kind::Scenario, "sub/a.toml", Some(&d)).unwrap();
        assert_eq!(
            (s.text.as_str(), s.path.as_deref()),
            ("x = 1\n", Some(d.join("sub/a.toml").as_path()))
        );
        let e = open(Kind::Scenario, "sub/none.toml", Some(&d)).unwrap_err();
        assert!(e.starts_with("cannot read ") && e.contains("none.toml"), "{e}");
        std::fs::write(d.join("bad.toml"), [0xffu8, 0xfe]).unwrap();
        let e = open(Kind::Scenario, "bad.toml", Some(&d)).unwrap_err();
        assert!(e.contains("bad.toml:1:1: not UTF-8"), "{e}");
        std::fs::write(d.join("bad.toml"), b"a = 1\nbb = \"\xc3\xa9\xff\"\n").unwrap();
        let e = open(Kind::Scenario, "bad.toml", Some(&d)).unwrap_err();
        assert!(
            e.contains("bad.toml:2:8: not UTF-8"),
            "line 2, after the 7 characters `bb = \"é`: {e}"
        );
        let b = open(Kind::Scenario, "fig3", Some(&d)).unwrap();
        assert_eq!((b.name.as_str(), b.path), ("built-in fig3", None));
        assert!(open(Kind::Tune, "fig3", None).unwrap_err().contains("no built-in tuning spec"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
