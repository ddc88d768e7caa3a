//! Scenario documents: TOML text → overrides (`--set`) → typed value, with every error
//! naming the key path, the line and column, and what was expected.
//!
//! Pipeline, in one place so that the file and `--set` are checked the same way:
//! 1. the text is parsed twice: into a `toml::Table` (the data) and into toml's spanned
//!    `DeTable` (only to index the byte span of every key by its path);
//! 2. each `--set key.path=value` is parsed as a TOML value and written into the table;
//! 3. the table is deserialised into the target type through `serde_path_to_error`, so a
//!    type error, unknown key or missing key carries its dotted path;
//! 4. a later validation error that names a dotted path (the simulator's `motor.j`,
//!    `controllers[0].switching.q`) is located with the same index ([`Document::locate`]).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::{Table, Value};

use crate::error::CliError;

/// One segment of a key path.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// Splits a path written `a.b[0].c`, `a.b.0.c` or `a.b[0]` into segments. Every all-digit
/// segment is an index. Returns `None` for an empty path or an empty segment.
pub fn parse_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() && segs.is_empty() && rest.is_empty() {
            return None;
        }
        if !name.is_empty() {
            segs.push(match name.parse::<usize>() {
                Ok(i) if name.bytes().all(|b| b.is_ascii_digit()) => Seg::Index(i),
                _ => Seg::Key(name.to_string()),
            });
        } else if rest.is_empty() {
            return None;
        }
        while let Some(stripped) = rest.strip_prefix('[') {
            let end = stripped.find(']')?;
            segs.push(Seg::Index(stripped[..end].parse().ok()?));
            rest = &stripped[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    if segs.is_empty() {
        None
    } else {
        Some(segs)
    }
}

/// Formats segments as `a.b[0].c`, the form used in every message.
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

/// Where a value came from, for messages.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Line and column (1-based) in the file, with the text of that line.
    File {
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// The source line, for the snippet.
        text: String,
    },
    /// A `--set` override (the argument as given).
    Set(String),
    /// Neither: a key missing from the file (the message says which).
    Unknown,
}

/// A parsed scenario document with its overrides applied.
#[derive(Debug)]
pub struct Document {
    /// The file name used in messages.
    pub source_name: String,
    text: String,
    table: Table,
    spans: HashMap<Vec<Seg>, Range<usize>>,
    overrides: Vec<(Vec<Seg>, String)>,
}

fn line_col(text: &str, offset: usize) -> (usize, usize, String) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or("");
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = text.get(start..offset).map_or(0, |s| s.chars().count()) + 1;
    let end = text.get(start..).and_then(|s| s.find('\n')).map_or(text.len(), |i| start + i);
    (line, column, text.get(start..end).unwrap_or("").to_string())
}

fn index_spans(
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
        DeValue::Table(t) => index_spans(prefix, t, out),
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

/// Parses the value of a `--set`: TOML syntax (`1e-3`, `true`, `"text"`, `[1, 2]`,
/// `{ kind = "sign", q = 40 }`); a bare word such as `cvsc` is taken as a string.
fn parse_set_value(raw: &str) -> Option<Value> {
    if let Ok(mut t) = toml::from_str::<Table>(&format!("v = {raw}")) {
        return t.remove("v");
    }
    let bare = !raw.is_empty() && raw.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-');
    bare.then(|| Value::String(raw.to_string()))
}

/// Writes `value` at `segs` under `root`, creating missing tables; an array index must exist.
fn set_path(root: &mut Table, segs: &[Seg], value: Value) -> Result<(), String> {
    match segs.split_first() {
        Some((Seg::Key(k), [])) => {
            root.insert(k.clone(), value);
            Ok(())
        }
        Some((Seg::Key(k), _)) => {
            let child = root.entry(k.clone()).or_insert_with(|| Value::Table(Table::new()));
            set_value(child, segs, 1, value)
        }
        Some((Seg::Index(_), _)) => Err("a key path starts with a key, not an index".into()),
        None => Err("empty key path".into()),
    }
}

/// Continues [`set_path`] at `segs[depth]`, `here` being the value at `segs[..depth]`.
fn set_value(here: &mut Value, segs: &[Seg], depth: usize, value: Value) -> Result<(), String> {
    let at = format_path(segs.get(..depth).unwrap_or(&[]));
    let Some(seg) = segs.get(depth) else {
        *here = value;
        return Ok(());
    };
    let last = depth + 1 == segs.len();
    match (seg, here) {
        (Seg::Key(k), Value::Table(t)) => {
            if last {
                t.insert(k.clone(), value);
                return Ok(());
            }
            let child = t.entry(k.clone()).or_insert_with(|| Value::Table(Table::new()));
            set_value(child, segs, depth + 1, value)
        }
        (Seg::Index(i), Value::Array(a)) => {
            let len = a.len();
            let slot =
                a.get_mut(*i).ok_or_else(|| format!("`{at}` has {len} elements, no index {i}"))?;
            set_value(slot, segs, depth + 1, value)
        }
        (Seg::Key(_), other) => Err(format!("`{at}` is a {}, not a table", other.type_str())),
        (Seg::Index(_), other) => Err(format!("`{at}` is a {}, not an array", other.type_str())),
    }
}

impl Document {
    /// Parses `text`. A syntax error names the line and column.
    pub fn parse(source_name: &str, text: &str) -> Result<Document, CliError> {
        let table: Table = match toml::from_str(text) {
            Ok(t) => t,
            Err(e) => {
                let mut msg = format!("{source_name}: not valid TOML: {}", e.message().trim_end());
                if let Some(span) = e.span() {
                    let (line, column, src) = line_col(text, span.start);
                    msg = format!(
                        "{source_name}:{line}:{column}: not valid TOML: {}\n{}",
                        e.message().trim_end(),
                        snippet(line, column, &src)
                    );
                }
                return Err(CliError::input(msg));
            }
        };
        let mut spans = HashMap::new();
        if let Ok(de) = DeTable::parse(text) {
            index_spans(&mut Vec::new(), de.get_ref(), &mut spans);
        }
        Ok(Document {
            source_name: source_name.to_string(),
            text: text.to_string(),
            table,
            spans,
            overrides: Vec::new(),
        })
    }

    /// Applies one `--set KEY.PATH=VALUE`. Intermediate tables are created as needed; an
    /// array element must already exist. Errors name the argument and the path.
    pub fn apply_set(&mut self, arg: &str) -> Result<(), CliError> {
        let bad = |why: String| CliError::input(format!("bad --set `{arg}`: {why}"));
        let (key, raw) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected KEY.PATH=VALUE, e.g. `motor.j=2.64e-3`".into()))?;
        let segs = parse_path(key.trim()).ok_or_else(|| {
            bad(format!(
                "`{}` is not a key path (expected e.g. `motor.j` or `controllers[0].c`)",
                key.trim()
            ))
        })?;
        let value = parse_set_value(raw.trim()).ok_or_else(|| {
            bad(format!("`{}` is not a TOML value (quote strings: '\"text\"')", raw.trim()))
        })?;
        set_path(&mut self.table, &segs, value).map_err(bad)?;
        self.overrides.push((segs, arg.to_string()));
        Ok(())
    }

    /// Where the value at `path` came from: the last `--set` that wrote it or a parent of it,
    /// else the longest prefix of the path found in the file.
    pub fn locate(&self, path: &[Seg]) -> Origin {
        if let Some((_, arg)) = self.overrides.iter().rev().find(|(p, _)| path.starts_with(p)) {
            return Origin::Set(arg.clone());
        }
        for n in (1..=path.len()).rev() {
            if let Some(span) = path.get(..n).and_then(|p| self.spans.get(p)) {
                let (line, column, text) = line_col(&self.text, span.start);
                return Origin::File { line, column, text };
            }
        }
        Origin::Unknown
    }

    /// An input error about `path`, with its location and a source snippet.
    pub fn error_at(&self, path: &[Seg], message: &str) -> CliError {
        let shown = format_path(path);
        let head =
            if shown.is_empty() { message.to_string() } else { format!("`{shown}`: {message}") };
        CliError::input(match self.locate(path) {
            Origin::File { line, column, text } => {
                format!(
                    "{}:{line}:{column}: {head}\n{}",
                    self.source_name,
                    snippet(line, column, &text)
                )
            }
            Origin::Set(arg) => format!("{}: {head}\n  (value from --set {arg})", self.source_name),
            Origin::Unknown => format!("{}: {head}", self.source_name),
        })
    }

    /// Deserialises `value` (taken from this document at `prefix`) into `T`. Errors carry the
    /// full key path and its location.
    pub fn deserialize<T: DeserializeOwned>(
        &self,
        prefix: &[Seg],
        value: Value,
    ) -> Result<T, CliError> {
        serde_path_to_error::deserialize(value).map_err(|e| {
            let mut path = prefix.to_vec();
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
            let inner = e.into_inner();
            let message = inner.message().trim_end().to_string();
            let path = self.refine_path(path, &message);
            self.error_at(&path, &message)
        })
    }

    /// Completes a path that serde could only follow down to an internally tagged enum
    /// (serde buffers such a table, so the path of an error inside it stops at the table):
    /// finds, below `path`, the one key or value the message is about.
    ///
    /// * ``unknown field `x` ``: the key `x` (also when serde did report the full path);
    /// * `invalid type: string "ten", expected f64` and `invalid value: ...`: the one leaf
    ///   value below `path` that serde would describe as `string "ten"`;
    /// * ``unknown variant `x` ``: the one string value `x` below `path`.
    ///
    /// If there is no unique match the path is returned unchanged.
    fn refine_path(&self, path: Vec<Seg>, message: &str) -> Vec<Seg> {
        let mut leaves = Vec::new();
        if path.is_empty() {
            for (k, v) in &self.table {
                collect_leaves(&mut vec![Seg::Key(k.clone())], v, &mut leaves);
            }
        } else if let Some(start) = self.value_at(&path) {
            collect_leaves(&mut path.clone(), start, &mut leaves);
        }
        let unique =
            |found: Vec<Vec<Seg>>| if found.len() == 1 { found.into_iter().next() } else { None };
        if let Some(name) = backticked(message, "unknown field `") {
            let key = Seg::Key(name.to_string());
            if path.last() == Some(&key) {
                return path;
            }
            let found: Vec<Vec<Seg>> = self
                .spans
                .keys()
                .filter(|k| k.len() > path.len() && k.starts_with(&path) && k.last() == Some(&key))
                .cloned()
                .collect();
            if let Some(p) = unique(found) {
                return p;
            }
            let mut p = path;
            p.push(key);
            return p;
        }
        if let Some(name) = backticked(message, "unknown variant `") {
            let found = leaves
                .iter()
                .filter(|(_, v)| v.as_str() == Some(name))
                .map(|(p, _)| p.clone())
                .collect();
            return unique(found).unwrap_or(path);
        }
        let described = ["invalid type: ", "invalid value: "]
            .iter()
            .find_map(|pre| message.strip_prefix(pre))
            .and_then(|rest| rest.split(", expected").next());
        if let Some(d) = described {
            let found =
                leaves.iter().filter(|(_, v)| describe(v) == d).map(|(p, _)| p.clone()).collect();
            return unique(found).unwrap_or(path);
        }
        path
    }

    /// The value at a non-empty `path` (after overrides).
    fn value_at(&self, path: &[Seg]) -> Option<&Value> {
        let (Seg::Key(k), rest) = path.split_first()? else { return None };
        let mut v = self.table.get(k)?;
        for seg in rest {
            v = match (seg, v) {
                (Seg::Key(k), Value::Table(t)) => t.get(k)?,
                (Seg::Index(i), Value::Array(a)) => a.get(*i)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// Deserialises the whole document into `T`.
    pub fn deserialize_all<T: DeserializeOwned>(&self) -> Result<T, CliError> {
        self.deserialize(&[], Value::Table(self.table.clone()))
    }
}

/// The text between `prefix` and the next backtick, if `message` starts with `prefix`.
fn backticked<'m>(message: &'m str, prefix: &str) -> Option<&'m str> {
    message.strip_prefix(prefix).and_then(|r| r.split('`').next())
}

/// Every non-table, non-array value below `v`, with its path.
fn collect_leaves<'v>(prefix: &mut Vec<Seg>, v: &'v Value, out: &mut Vec<(Vec<Seg>, &'v Value)>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                prefix.push(Seg::Key(k.clone()));
                collect_leaves(prefix, child, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                collect_leaves(prefix, child, out);
                prefix.pop();
            }
        }
        leaf => out.push((prefix.clone(), leaf)),
    }
}

/// How serde's `Unexpected` describes a TOML leaf value in "invalid type" messages.
fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("string {s:?}"),
        Value::Integer(i) => format!("integer `{i}`"),
        Value::Float(f) => format!("floating point `{}`", FloatDisplay(*f)),
        Value::Boolean(b) => format!("boolean `{b}`"),
        Value::Datetime(d) => format!("string {:?}", d.to_string()),
        Value::Array(_) => "sequence".into(),
        Value::Table(_) => "map".into(),
    }
}

/// serde's rendering of a float in `Unexpected::Float` (always with a decimal point).
struct FloatDisplay(f64);

impl std::fmt::Display for FloatDisplay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e16 {
            write!(f, "{x:.1}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// A two-line source snippet with a caret under `column`.
fn snippet(line: usize, column: usize, text: &str) -> String {
    let num = line.to_string();
    let pad = " ".repeat(num.len());
    format!("{pad} |\n{num} | {text}\n{pad} | {}^", " ".repeat(column.saturating_sub(1)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Motor {
        j: f64,
        #[serde(default)]
        b: f64,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Ctl {
        name: String,
        c: f64,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        motor: Motor,
        #[serde(default)]
        controllers: Vec<Ctl>,
    }

    const TEXT: &str = "[motor]\nj = 1.32e-3\nb = 0.1\n\n[[controllers]]\nname = \"a\"\nc = 100.0\n\n[[controllers]]\nname = \"b\"\nc = 50.0\n";

    #[test]
    fn paths_parse_in_both_spellings() {
        let k = |s: &str| Seg::Key(s.into());
        assert_eq!(
            parse_path("controllers[1].c"),
            Some(vec![k("controllers"), Seg::Index(1), k("c")])
        );
        assert_eq!(parse_path("controllers.1.c"), parse_path("controllers[1].c"));
        assert_eq!(parse_path("a[0][2]"), Some(vec![k("a"), Seg::Index(0), Seg::Index(2)]));
        assert_eq!(parse_path(""), None);
        assert_eq!(parse_path("a..b"), None);
        assert_eq!(parse_path("a[x]"), None);
        assert_eq!(format_path(&parse_path("controllers.1.c").unwrap()), "controllers[1].c");
    }

    #[test]
    fn reads_the_file() {
        let doc = Document::parse("t.toml", TEXT).unwrap();
        let d: Doc = doc.deserialize_all().unwrap();
        assert_eq!((d.motor.j, d.motor.b), (1.32e-3, 0.1));
        assert_eq!((d.controllers[1].name.as_str(), d.controllers[1].c), ("b", 50.0));
    }

    #[test]
    fn syntax_error_names_line_and_column() {
        let e = Document::parse("t.toml", "[motor]\nj = = 1\n").unwrap_err();
        assert!(e.message.starts_with("t.toml:2:"), "{}", e.message);
    }

    #[test]
    fn type_error_names_path_line_and_column() {
        let doc = Document::parse("t.toml", &TEXT.replace("c = 50.0", "c = \"fast\"")).unwrap();
        let e = doc.deserialize_all::<Doc>().unwrap_err();
        assert!(
            e.message.starts_with("t.toml:11:1: `controllers[1].c`: invalid type: string"),
            "{}",
            e.message
        );
        assert!(e.message.contains("expected f64"), "{}", e.message);
    }

    #[test]
    fn unknown_key_points_at_the_key() {
        let doc = Document::parse("t.toml", &TEXT.replace("b = 0.1", "bb = 0.1")).unwrap();
        let e = doc.deserialize_all::<Doc>().unwrap_err();
        assert!(
            e.message.starts_with("t.toml:3:1: `motor.bb`: unknown field `bb`"),
            "{}",
            e.message
        );
    }

    #[test]
    fn missing_key_points_at_its_table() {
        let doc = Document::parse("t.toml", "[motor]\nb = 0.1\n").unwrap();
        let e = doc.deserialize_all::<Doc>().unwrap_err();
        assert!(e.message.contains("missing field `j`"), "{}", e.message);
        assert!(e.message.starts_with("t.toml:1:2: `motor`"), "{}", e.message);
    }

    #[test]
    fn validation_error_path_is_located() {
        let doc = Document::parse("t.toml", TEXT).unwrap();
        let e = doc.error_at(&parse_path("controllers[1].c").unwrap(), "must be > 0");
        assert!(
            e.message.starts_with("t.toml:11:1: `controllers[1].c`: must be > 0"),
            "{}",
            e.message
        );
        assert!(e.message.contains("11 | c = 50.0"), "{}", e.message);
    }

    #[test]
    fn set_overrides_and_is_checked_like_the_file() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        doc.apply_set("motor.j=2e-3").unwrap();
        doc.apply_set("controllers.0.name=fast").unwrap();
        let d: Doc = doc.deserialize_all().unwrap();
        assert_eq!(d.motor.j, 2e-3);
        assert_eq!(d.controllers[0].name, "fast");

        doc.apply_set("motor.k=1").unwrap();
        let e = doc.deserialize_all::<Doc>().unwrap_err();
        assert!(e.message.contains("`motor.k`: unknown field `k`"), "{}", e.message);
        assert!(e.message.contains("--set motor.k=1"), "{}", e.message);
    }

    #[test]
    fn bad_set_arguments_are_input_errors() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        for (arg, needle) in [
            ("motor.j", "expected KEY.PATH=VALUE"),
            ("=1", "not a key path"),
            ("motor.j=1 2", "not a TOML value"),
            ("controllers.5.c=1", "`controllers` has 2 elements, no index 5"),
            ("motor.j.x=1", "`motor.j` is a float, not a table"),
            ("motor.0=1", "`motor` is a table, not an array"),
        ] {
            let e = doc.apply_set(arg).unwrap_err();
            assert_eq!(e.class, crate::error::ErrorClass::Input);
            assert!(e.message.contains(needle), "{arg}: {}", e.message);
        }
    }

    #[test]
    fn nan_is_a_toml_float() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        doc.apply_set("motor.j=nan").unwrap();
        let d: Doc = doc.deserialize_all().unwrap();
        assert!(d.motor.j.is_nan());
    }
}
