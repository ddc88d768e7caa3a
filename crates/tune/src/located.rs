//! Key paths and source locations: every spec or scenario error names the key path, the
//! line and the column.
//!
//! Paths use the syntax of the CLI's `--set`: `controllers[3].k`, `controllers.3.k`,
//! `events[0].action.value` (an all-digit segment is an array index).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

use crate::error::TuneError;

/// One segment of a key path.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// Splits `a.b[0].c` or `a.b.0.c` into segments; `None` if it is not a key path (empty,
/// empty segment, bad index, or starting with an index).
pub fn parse_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (part.get(..i)?, part.get(i..)?),
            None => (part, ""),
        };
        if name.is_empty() && (segs.is_empty() || rest.is_empty()) {
            return None;
        }
        if !name.is_empty() {
            if name.bytes().all(|b| b.is_ascii_digit()) {
                segs.push(Seg::Index(name.parse().ok()?));
            } else {
                segs.push(Seg::Key(name.to_string()));
            }
        }
        while let Some(stripped) = rest.strip_prefix('[') {
            let end = stripped.find(']')?;
            segs.push(Seg::Index(stripped.get(..end)?.parse().ok()?));
            rest = stripped.get(end + 1..)?;
        }
        if !rest.is_empty() {
            return None;
        }
    }
    match segs.first() {
        Some(Seg::Key(_)) => Some(segs),
        _ => None,
    }
}

/// Formats segments as `a.b[0].c`.
pub fn format_path(segs: &[Seg]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => {
                let _ = write!(s, "[{i}]");
            }
        }
    }
    s
}

/// A TOML text with the byte span of every key (by path), for located messages.
#[derive(Clone, Debug)]
pub struct Source {
    /// Name used in messages (the file path or `builtin:NAME`).
    pub name: String,
    /// The text.
    pub text: String,
    spans: HashMap<Vec<Seg>, Range<usize>>,
}

impl Source {
    /// Indexes `text`; a TOML syntax error is a spec error with its line and column.
    pub fn new(name: &str, text: &str) -> Result<Source, TuneError> {
        let mut src =
            Source { name: name.to_string(), text: text.to_string(), spans: HashMap::new() };
        match DeTable::parse(text) {
            Ok(de) => index_table(&mut Vec::new(), de.get_ref(), &mut src.spans),
            Err(e) => {
                let at = e.span().map(|s| src.position(s.start));
                let head = match at {
                    Some((l, c)) => format!("{name}:{l}:{c}"),
                    None => name.to_string(),
                };
                return Err(TuneError::spec(format!(
                    "{head}: not valid TOML: {}",
                    e.message().trim_end()
                )));
            }
        }
        Ok(src)
    }

    /// 1-based (line, column) of a byte offset.
    fn position(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or("");
        let line = before.matches('\n').count() + 1;
        let start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = self.text.get(start..offset).map_or(0, |s| s.chars().count()) + 1;
        (line, column)
    }

    /// (line, column) of the longest prefix of `path` that is in the text.
    pub fn locate(&self, path: &[Seg]) -> Option<(usize, usize)> {
        (1..=path.len())
            .rev()
            .find_map(|n| path.get(..n).and_then(|p| self.spans.get(p)))
            .map(|span| self.position(span.start))
    }

    /// A spec error about `path`: `NAME:LINE:COL: `path`: message`.
    pub fn error_at(&self, path: &[Seg], message: &str) -> TuneError {
        let shown = format_path(path);
        let head = match self.locate(path) {
            Some((l, c)) => format!("{}:{l}:{c}", self.name),
            None => self.name.clone(),
        };
        if shown.is_empty() {
            TuneError::spec(format!("{head}: {message}"))
        } else {
            TuneError::spec(format!("{head}: `{shown}`: {message}"))
        }
    }

    /// Deserialises the whole text into `T`; errors carry the key path and its location.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, TuneError> {
        let table: toml::Table = toml::from_str(&self.text).map_err(|e| {
            TuneError::spec(format!("{}: not valid TOML: {}", self.name, e.message()))
        })?;
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let mut path = Vec::new();
            for seg in e.path().iter() {
                match seg {
                    serde_path_to_error::Segment::Seq { index } => path.push(Seg::Index(*index)),
                    serde_path_to_error::Segment::Map { key } => path.push(Seg::Key(key.clone())),
                    serde_path_to_error::Segment::Enum { variant } => {
                        path.push(Seg::Key(variant.clone()))
                    }
                    serde_path_to_error::Segment::Unknown => {}
                }
            }
            let message = e.into_inner().message().trim_end().to_string();
            // An unknown key is reported at the table holding it; point at the key itself.
            if let Some(key) =
                message.strip_prefix("unknown field `").and_then(|r| r.split('`').next())
            {
                if path.last() != Some(&Seg::Key(key.to_string())) {
                    path.push(Seg::Key(key.to_string()));
                }
            }
            self.error_at(&path, &message)
        })
    }
}

fn index_table(
    prefix: &mut Vec<Seg>,
    table: &DeTable<'_>,
    out: &mut HashMap<Vec<Seg>, Range<usize>>,
) {
    for (k, v) in table {
        prefix.push(Seg::Key(k.get_ref().to_string()));
        out.entry(prefix.clone()).or_insert_with(|| k.span());
        index_value(prefix, v.get_ref(), out);
        prefix.pop();
    }
}

fn index_value(prefix: &mut Vec<Seg>, v: &DeValue<'_>, out: &mut HashMap<Vec<Seg>, Range<usize>>) {
    match v {
        DeValue::Table(t) => index_table(prefix, t, out),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.entry(prefix.clone()).or_insert_with(|| item.span());
                index_value(prefix, item.get_ref(), out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_in_both_spellings() {
        let k = |s: &str| Seg::Key(s.into());
        assert_eq!(
            parse_path("controllers[3].k"),
            Some(vec![k("controllers"), Seg::Index(3), k("k")])
        );
        assert_eq!(parse_path("controllers.3.k"), parse_path("controllers[3].k"));
        assert_eq!(format_path(&parse_path("a.0.b[2]").unwrap()), "a[0].b[2]");
        for bad in ["", "a..b", "a[x]", "[0].a", "0.a", "a[1"] {
            assert_eq!(parse_path(bad), None, "{bad}");
        }
    }

    #[test]
    fn errors_name_path_line_and_column() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct G {
            path: String,
            min: f64,
        }
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct S {
            gains: Vec<G>,
        }
        let text = "[[gains]]\npath = \"k\"\nmin = 1.0\n\n[[gains]]\npath = \"c\"\nmin = \"x\"\n";
        let e = Source::new("s.toml", text).unwrap().deserialize::<S>().unwrap_err();
        assert!(e.is_spec());
        assert!(e.message.starts_with("s.toml:7:1: `gains[1].min`: invalid type"), "{}", e.message);
        let e = Source::new("s.toml", &text.replace("min = 1.0", "mni = 1.0"))
            .unwrap()
            .deserialize::<S>()
            .unwrap_err();
        assert!(
            e.message.starts_with("s.toml:3:1: `gains[0].mni`: unknown field"),
            "{}",
            e.message
        );
        let e = Source::new("s.toml", "a = = 1").unwrap_err();
        assert!(e.message.starts_with("s.toml:1:"), "{}", e.message);
    }
}
