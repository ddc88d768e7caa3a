//! The one located error: which file, where in it, which key, what is wrong.
//!
//! The `pmsm` command, the sweep and the tuner each convert it into their own bad-input
//! error (exit status 2).

use std::fmt;

/// An error about a value of a TOML document (line and column are `u32` to keep the error
/// small enough to return by value).
///
/// Shown as `FILE:LINE:COL: `key.path`: message`, then the snippet on the following lines;
/// the parts that are unknown are left out (`FILE: message` for an error about the whole
/// file, just the message for a bad command-line argument).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LocatedError {
    /// The document's name (its path, or `built-in fig3` for a built-in); empty when
    /// the error is about a command-line argument rather than a document.
    pub source: String,
    /// 1-based line of the value (or of the longest located prefix of its path).
    pub line: Option<u32>,
    /// 1-based column, in characters.
    pub column: Option<u32>,
    /// Dotted key path, `controllers[1].switching.q`; empty if the error is about no key.
    pub path: String,
    /// What is wrong and what was expected (one line).
    pub message: String,
    /// The source line with a caret under the column, or where the value came from
    /// (`(value from --set motor.j=-1)`); empty if neither is known.
    pub snippet: String,
}

impl LocatedError {
    /// An error about the whole document `source` (no key, no position).
    pub fn whole(source: &str, message: impl Into<String>) -> Self {
        LocatedError {
            source: source.to_string(),
            line: None,
            column: None,
            path: String::new(),
            message: message.into(),
            snippet: String::new(),
        }
    }

    /// An error about a command-line argument (no document).
    pub fn argument(message: impl Into<String>) -> Self {
        LocatedError::whole("", message)
    }
}

impl fmt::Display for LocatedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.source.is_empty() {
            f.write_str(&self.source)?;
            if let (Some(l), Some(c)) = (self.line, self.column) {
                write!(f, ":{l}:{c}")?;
            }
            f.write_str(": ")?;
        }
        if !self.path.is_empty() {
            write!(f, "`{}`: ", self.path)?;
        }
        f.write_str(&self.message)?;
        if !self.snippet.is_empty() {
            write!(f, "\n{}", self.snippet)?;
        }
        Ok(())
    }
}

impl std::error::Error for LocatedError {}

/// A two-line source snippet with a caret under `column`.
pub(crate) fn snippet(line: usize, column: usize, text: &str) -> String {
    let num = line.to_string();
    let pad = " ".repeat(num.len());
    format!("{pad} |\n{num} | {text}\n{pad} | {}^", " ".repeat(column.saturating_sub(1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_leaves_out_what_is_unknown() {
        let mut e = LocatedError::whole("s.toml", "must be > 0");
        assert_eq!(e.to_string(), "s.toml: must be > 0");
        e.path = "motor.j".into();
        assert_eq!(e.to_string(), "s.toml: `motor.j`: must be > 0");
        e.line = Some(12);
        e.column = Some(3);
        e.snippet = snippet(12, 3, "j = -1.0");
        assert_eq!(
            e.to_string(),
            "s.toml:12:3: `motor.j`: must be > 0\n   |\n12 | j = -1.0\n   |   ^"
        );
        assert_eq!(LocatedError::argument("bad --set `x`").to_string(), "bad --set `x`");
    }
}
