//! Scenario (and spec) documents: TOML text → overrides (`--set`) → typed value, with every
//! error naming the key path, the line and column, and what was expected.
//!
//! Pipeline, in one place so that a file, `--set` and the sweep's and tuner's edits are
//! checked the same way:
//! 1. the text is parsed three times: into a `toml::Table` (the data), into toml's spanned
//!    `DeTable` (only to index the byte span of every key by its path), and into a
//!    `toml_edit` document (the text to write back, comments and layout kept);
//! 2. each `--set key.path=value` is parsed as a TOML value and written, like every
//!    [`Document::set`], into the data and the text;
//! 3. the data is deserialised into the target type through `serde_path_to_error`, so a
//!    type error, unknown key or missing key carries its dotted path;
//! 4. a later validation error that names a dotted path (the simulator's `motor.j`,
//!    `controllers[0].switching.q`) is located with the same index ([`Document::locate`]).

use std::collections::HashMap;
use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::{Table, Value};

use crate::error::{snippet, LocatedError};
use crate::path::{format_path, parse_path, Seg};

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

/// A number found at a key path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Number {
    /// A TOML float.
    Float(f64),
    /// A TOML integer.
    Int(i64),
}

impl Number {
    /// The value as `f64`.
    pub fn value(self) -> f64 {
        match self {
            Number::Float(x) => x,
            Number::Int(i) => i as f64,
        }
    }
}

/// A parsed TOML document with its overrides and edits applied.
#[derive(Clone, Debug)]
pub struct Document {
    name: String,
    text: String,
    table: Table,
    edit: toml_edit::DocumentMut,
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

impl Document {
    /// Parses `text`, named `name` in messages. A syntax error names the line and column.
    pub fn parse(name: &str, text: &str) -> Result<Document, LocatedError> {
        let table: Table = match toml::from_str(text) {
            Ok(t) => t,
            Err(e) => {
                let mut err = LocatedError::whole(
                    name,
                    format!("not valid TOML: {}", e.message().trim_end()),
                );
                if let Some(span) = e.span() {
                    let (line, column, src) = line_col(text, span.start);
                    err.line = u32::try_from(line).ok();
                    err.column = u32::try_from(column).ok();
                    err.snippet = snippet(line, column, &src);
                }
                return Err(err);
            }
        };
        let edit = text.parse::<toml_edit::DocumentMut>().map_err(|e| {
            LocatedError::whole(name, format!("not valid TOML: {}", e.message().trim_end()))
        })?;
        let mut spans = HashMap::new();
        if let Ok(de) = DeTable::parse(text) {
            index_spans(&mut Vec::new(), de.get_ref(), &mut spans);
        }
        Ok(Document {
            name: name.to_string(),
            text: text.to_string(),
            table,
            edit,
            spans,
            overrides: Vec::new(),
        })
    }

    /// The name used in messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The data, after overrides and edits.
    pub fn table(&self) -> &Table {
        &self.table
    }

    /// The value at `path` (after overrides and edits).
    pub fn get(&self, path: &[Seg]) -> Option<&Value> {
        crate::path::get(&self.table, path)
    }

    /// The number at `path`: `Ok(None)` if the last key is absent (its table exists), `Err`
    /// saying why if the path does not lead to a number.
    pub fn number(&self, path: &[Seg]) -> Result<Option<Number>, String> {
        let full = format_path(path);
        let Some((Seg::Key(first), rest)) = path.split_first() else {
            return Err(format!("`{full}` is not a key path"));
        };
        let mut here: Option<&Value> = self.table.get(first);
        for (depth, seg) in rest.iter().enumerate() {
            let at = format_path(path.get(..depth + 1).unwrap_or(&[]));
            let last = depth + 1 == rest.len();
            here = match (seg, here) {
                (_, None) => return Err(format!("`{at}` is not in the scenario")),
                (Seg::Key(k), Some(Value::Table(t))) => match t.get(k) {
                    None if last => return Ok(None),
                    v => v,
                },
                (Seg::Index(i), Some(Value::Array(a))) => {
                    let v = a.get(*i);
                    if v.is_none() {
                        return Err(format!("`{at}` has {} elements, no index {i}", a.len()));
                    }
                    v
                }
                (Seg::Key(_), Some(Value::Array(_))) => {
                    return Err(format!("`{at}` is an array: index it, e.g. `{at}[0]`"))
                }
                (Seg::Key(_), Some(other)) => {
                    return Err(format!("`{at}` is a {}, not a table", other.type_str()))
                }
                (Seg::Index(_), Some(other)) => {
                    return Err(format!("`{at}` is a {}, not an array", other.type_str()))
                }
            };
        }
        match here {
            None if rest.is_empty() => Ok(None),
            None => Err(format!("`{full}` is not in the scenario")),
            Some(Value::Float(x)) => Ok(Some(Number::Float(*x))),
            Some(Value::Integer(i)) => Ok(Some(Number::Int(*i))),
            Some(other) => Err(format!("`{full}` holds a {}, not a number", other.type_str())),
        }
    }

    /// Writes `value` at `path`, into the data and into the text: tables missing on the way
    /// are created, an array element must exist, and a value that is replaced keeps the
    /// comment around it. The error says which prefix of the path is in the way.
    pub fn set(&mut self, path: &[Seg], value: Value) -> Result<(), String> {
        let text_value = value_text(&value)?;
        crate::path::set(&mut self.table, path, value)?;
        edit_table(self.edit.as_table_mut(), path, path, text_value)
    }

    /// Applies one `--set KEY.PATH=VALUE`. Intermediate tables are created as needed; an
    /// array element must already exist. Errors name the argument and the path; a later
    /// error about the value names the argument.
    pub fn apply_set(&mut self, arg: &str) -> Result<(), LocatedError> {
        let bad = |why: String| LocatedError::argument(format!("bad --set `{arg}`: {why}"));
        let (key, raw) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected KEY.PATH=VALUE, e.g. `motor.j=2.64e-3`".into()))?;
        // A key quoted as a whole (`'"timing.ts"=1e-4'`, as a shell habit) is the same path.
        let key = key.trim();
        let key =
            ['"', '\''].iter().find_map(|&q| key.strip_prefix(q)?.strip_suffix(q)).unwrap_or(key);
        let segs = parse_path(key.trim()).ok_or_else(|| {
            bad(format!(
                "`{}` is not a key path (expected e.g. `motor.j` or `controllers[0].c`)",
                key.trim()
            ))
        })?;
        let digits = raw.trim().trim_start_matches(['-', '+']);
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit() || b == b'_') {
            // Not a TOML integer (so not valid), and not to be taken as a string either.
            toml::from_str::<Table>(&format!("v = {}", raw.trim())).map_err(|_| {
                bad(format!("`{}` is an integer out of range (at most 64 bits)", raw.trim()))
            })?;
        }
        let value = parse_set_value(raw.trim()).ok_or_else(|| {
            bad(format!("`{}` is not a TOML value (quote strings: '\"text\"')", raw.trim()))
        })?;
        self.set(&segs, value).map_err(bad)?;
        self.overrides.push((segs, arg.to_string()));
        Ok(())
    }

    /// The document as TOML text, with its edits, and the comments and layout of the
    /// original text.
    pub fn to_toml(&self) -> String {
        self.edit.to_string()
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

    /// An error about `path`, with its location and a source snippet.
    pub fn error_at(&self, path: &[Seg], message: impl Into<String>) -> LocatedError {
        let mut e = LocatedError::whole(&self.name, message);
        e.path = format_path(path);
        match self.locate(path) {
            Origin::File { line, column, text } => {
                e.line = u32::try_from(line).ok();
                e.column = u32::try_from(column).ok();
                e.snippet = snippet(line, column, &text);
            }
            Origin::Set(arg) => e.snippet = format!("  (value from --set {arg})"),
            Origin::Unknown => {}
        }
        e
    }

    /// An error about the dotted `path` a validator reported (`controllers[0].switching.q`),
    /// located like [`Document::error_at`]. The controller core words its messages
    /// "`switching.q` must be >= 0"; the path already says which field, so a leading
    /// "`field` " that ends the path is dropped.
    pub fn error_at_dotted(&self, path: &str, message: &str) -> LocatedError {
        match parse_path(path) {
            Some(segs) => self.error_at(&segs, strip_field(path, message)),
            None => LocatedError::whole(&self.name, format!("invalid `{path}`: {message}")),
        }
    }

    /// Deserialises the whole document into `T`. Errors carry the full key path and its
    /// location.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, LocatedError> {
        serde_path_to_error::deserialize(Value::Table(self.table.clone())).map_err(|e| {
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
            let inner = e.into_inner();
            let message = inner.message().trim_end().to_string();
            let path = self.refine_path(path, &message);
            self.error_at(&path, message)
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
        } else if let Some(start) = self.get(&path) {
            collect_leaves(&mut path.clone(), start, &mut leaves);
        }
        let unique =
            |found: Vec<Vec<Seg>>| if found.len() == 1 { found.into_iter().next() } else { None };
        if let Some(name) = backticked(message, "unknown field `") {
            let key = Seg::Key(name.to_string());
            if path.last() == Some(&key) {
                return path;
            }
            // Keys written in the file (spans) and keys present in the data, which include
            // those a `--set` added (they have no span).
            let below = |k: &[Seg]| k.len() > path.len() && k.starts_with(&path);
            let mut found: Vec<Vec<Seg>> =
                self.spans.keys().filter(|k| below(k) && k.last() == Some(&key)).cloned().collect();
            for (leaf, _) in &leaves {
                for n in path.len() + 1..=leaf.len() {
                    if let Some(pre) = leaf.get(..n) {
                        if pre.last() == Some(&key) && !found.iter().any(|f| f == pre) {
                            found.push(pre.to_vec());
                        }
                    }
                }
            }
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
}

/// Drops a leading "`field` " from `message` if `path` ends with that field.
fn strip_field<'m>(path: &str, message: &'m str) -> &'m str {
    if let Some(rest) = message.strip_prefix('`') {
        if let Some((field, tail)) = rest.split_once("` ") {
            if path.ends_with(field) {
                return tail;
            }
        }
    }
    message
}

/// A data value as an editable-text value (TOML syntax round trip).
fn value_text(value: &Value) -> Result<toml_edit::Value, String> {
    let mut t = Table::new();
    t.insert("v".into(), value.clone());
    let text = toml::to_string(&t).map_err(|e| format!("cannot write the value: {e}"))?;
    let doc = text.parse::<toml_edit::DocumentMut>().map_err(|e| e.to_string())?;
    match doc.get("v") {
        Some(toml_edit::Item::Value(v)) => Ok(v.clone()),
        Some(item) => item
            .clone()
            .into_value()
            .map_err(|_| "cannot write the value as an inline value".to_string()),
        None => Err("cannot write the value".into()),
    }
}

/// Replaces `old` by `new`, keeping the comments and spacing around `old`.
fn replace_keeping_decor(old: &mut toml_edit::Value, mut new: toml_edit::Value) {
    *new.decor_mut() = old.decor().clone();
    *old = new;
}

/// [`Document::set`] on the editable text, below table `t` (`rest` of the `full` path).
fn edit_table(
    t: &mut toml_edit::Table,
    rest: &[Seg],
    full: &[Seg],
    value: toml_edit::Value,
) -> Result<(), String> {
    let at = || format_path(full.get(..full.len() - rest.len() + 1).unwrap_or(&[]));
    let Some((Seg::Key(k), tail)) = rest.split_first() else {
        return Err(format!("`{}`: a table is indexed by a key", format_path(full)));
    };
    if tail.is_empty() {
        match t.get_mut(k) {
            Some(toml_edit::Item::Value(old)) => replace_keeping_decor(old, value),
            _ => {
                t.insert(k, toml_edit::Item::Value(value));
            }
        }
        return Ok(());
    }
    if t.get(k).is_none_or(toml_edit::Item::is_none) {
        t.insert(k, toml_edit::table());
    }
    match t.get_mut(k) {
        Some(toml_edit::Item::Table(child)) => edit_table(child, tail, full, value),
        Some(toml_edit::Item::ArrayOfTables(a)) => match tail.split_first() {
            Some((Seg::Index(i), tail2)) => {
                let len = a.len();
                let child = a
                    .get_mut(*i)
                    .ok_or_else(|| format!("`{}` has {len} elements, no index {i}", at()))?;
                if tail2.is_empty() {
                    let inline = value
                        .as_inline_table()
                        .ok_or_else(|| format!("`{}` must be a table", format_path(full)))?;
                    *child = inline.clone().into_table();
                    return Ok(());
                }
                edit_table(child, tail2, full, value)
            }
            Some((Seg::Key(k), _)) => Err(format!(
                "`{}` is an array of {} tables: `{k}` is not a valid index, give 0..={} \
                 (e.g. `{}.0`)",
                at(),
                a.len(),
                a.len().saturating_sub(1),
                at()
            )),
            _ => Err(format!("`{}` is an array, not a table", at())),
        },
        Some(toml_edit::Item::Value(v)) => edit_value(v, tail, full, value),
        _ => Err(format!("`{}` cannot be written", at())),
    }
}

/// [`Document::set`] on the editable text, below the inline value `v`.
fn edit_value(
    v: &mut toml_edit::Value,
    rest: &[Seg],
    full: &[Seg],
    value: toml_edit::Value,
) -> Result<(), String> {
    let here = format_path(full.get(..full.len() - rest.len()).unwrap_or(&[]));
    match (rest.split_first(), v) {
        (None, v) => {
            replace_keeping_decor(v, value);
            Ok(())
        }
        (Some((Seg::Key(k), tail)), toml_edit::Value::InlineTable(t)) => {
            if tail.is_empty() {
                match t.get_mut(k) {
                    Some(old) => replace_keeping_decor(old, value),
                    None => {
                        t.insert(k, value);
                    }
                }
                return Ok(());
            }
            if !t.contains_key(k) {
                t.insert(k, toml_edit::Value::InlineTable(toml_edit::InlineTable::new()));
            }
            match t.get_mut(k) {
                Some(child) => edit_value(child, tail, full, value),
                None => Err(format!("`{here}.{k}` cannot be written")),
            }
        }
        (Some((Seg::Index(i), tail)), toml_edit::Value::Array(a)) => {
            let len = a.len();
            let child = a
                .get_mut(*i)
                .ok_or_else(|| format!("`{here}` has {len} elements, no index {i}"))?;
            edit_value(child, tail, full, value)
        }
        (Some((Seg::Key(_), _)), other) => {
            Err(format!("`{here}` is a {}, not a table", other.type_name()))
        }
        (Some((Seg::Index(_), _)), other) => {
            Err(format!("`{here}` is a {}, not an array", other.type_name()))
        }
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

    fn p(s: &str) -> Vec<Seg> {
        parse_path(s).unwrap()
    }

    #[test]
    fn reads_the_file() {
        let doc = Document::parse("t.toml", TEXT).unwrap();
        let d: Doc = doc.deserialize().unwrap();
        assert_eq!((d.motor.j, d.motor.b), (1.32e-3, 0.1));
        assert_eq!((d.controllers[1].name.as_str(), d.controllers[1].c), ("b", 50.0));
    }

    #[test]
    fn syntax_error_names_line_and_column() {
        let e = Document::parse("t.toml", "[motor]\nj = = 1\n").unwrap_err();
        assert_eq!((e.source.as_str(), e.line), ("t.toml", Some(2)));
        assert!(e.to_string().starts_with("t.toml:2:"), "{e}");
        assert!(e.message.starts_with("not valid TOML"), "{e}");
    }

    #[test]
    fn type_error_names_path_line_and_column() {
        let doc = Document::parse("t.toml", &TEXT.replace("c = 50.0", "c = \"fast\"")).unwrap();
        let e = doc.deserialize::<Doc>().unwrap_err().to_string();
        assert!(e.starts_with("t.toml:11:1: `controllers[1].c`: invalid type: string"), "{e}");
        assert!(e.contains("expected f64"), "{e}");
    }

    #[test]
    fn unknown_key_points_at_the_key() {
        let doc = Document::parse("t.toml", &TEXT.replace("b = 0.1", "bb = 0.1")).unwrap();
        let e = doc.deserialize::<Doc>().unwrap_err();
        assert_eq!((e.path.as_str(), e.line, e.column), ("motor.bb", Some(3), Some(1)));
        assert!(e.to_string().starts_with("t.toml:3:1: `motor.bb`: unknown field `bb`"), "{e}");
    }

    #[test]
    fn errors_inside_internally_tagged_tables_are_completed() {
        #[derive(Debug, Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        #[allow(dead_code)]
        enum Sw {
            Sign { q: f64 },
            Adaptive { gamma: f64 },
        }
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct C {
            switching: Sw,
        }
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct D {
            c: Vec<C>,
        }
        let text = "[[c]]\nswitching = { kind = \"sign\", q = 1.0 }\n[[c]]\nswitching = { kind = \"adaptive\", gama = 1.0 }\n";
        let e = Document::parse("t.toml", text).unwrap().deserialize::<D>().unwrap_err();
        assert_eq!(e.path, "c[1].switching.gama", "{e}");
        assert_eq!((e.line, e.column), (Some(4), Some(34)), "{e}");
        let text = "[[c]]\nswitching = { kind = \"sign\", q = \"x\" }\n";
        let e = Document::parse("t.toml", text).unwrap().deserialize::<D>().unwrap_err();
        assert_eq!(e.path, "c[0].switching.q", "{e}");
        let text = "[[c]]\nswitching = { kind = \"sgn\", q = 1.0 }\n";
        let e = Document::parse("t.toml", text).unwrap().deserialize::<D>().unwrap_err();
        assert_eq!(e.path, "c[0].switching.kind", "{e}");
    }

    #[test]
    fn unknown_key_from_set_inside_a_tagged_table_names_the_set() {
        let text = "[[controllers]]\nkind = \"sliding_mode\"\nc = 100.0\n\
                    switching = { kind = \"adaptive\", gamma = 2000.0 }\n";
        let mut d = Document::parse("s.toml", text).unwrap();
        d.apply_set("controllers[0].switching.gama=1").unwrap();
        let e = d.deserialize::<pmsm_sim::SimConfig>().unwrap_err();
        assert_eq!(e.path, "controllers[0].switching.gama", "{e}");
        assert!(e.snippet.contains("--set controllers[0].switching.gama=1"), "{e}");
    }

    #[test]
    fn missing_key_points_at_its_table() {
        let doc = Document::parse("t.toml", "[motor]\nb = 0.1\n").unwrap();
        let e = doc.deserialize::<Doc>().unwrap_err().to_string();
        assert!(e.contains("missing field `j`"), "{e}");
        assert!(e.starts_with("t.toml:1:2: `motor`"), "{e}");
    }

    #[test]
    fn validation_error_path_is_located() {
        let doc = Document::parse("t.toml", TEXT).unwrap();
        let e = doc.error_at(&p("controllers[1].c"), "must be > 0").to_string();
        assert!(e.starts_with("t.toml:11:1: `controllers[1].c`: must be > 0"), "{e}");
        assert!(e.contains("11 | c = 50.0"), "{e}");
        // The validator's "`c` must be > 0" is not repeated after the path.
        let e = doc.error_at_dotted("controllers[1].c", "`c` must be > 0").to_string();
        assert!(e.starts_with("t.toml:11:1: `controllers[1].c`: must be > 0"), "{e}");
        let e = doc.error_at_dotted("a..b", "odd");
        assert_eq!(e.to_string(), "t.toml: invalid `a..b`: odd");
    }

    #[test]
    fn set_overrides_and_is_checked_like_the_file() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        doc.apply_set("motor.j=2e-3").unwrap();
        doc.apply_set("controllers.0.name=fast").unwrap();
        let d: Doc = doc.deserialize().unwrap();
        assert_eq!(d.motor.j, 2e-3);
        assert_eq!(d.controllers[0].name, "fast");

        doc.apply_set("motor.k=1").unwrap();
        let e = doc.deserialize::<Doc>().unwrap_err().to_string();
        assert!(e.contains("`motor.k`: unknown field `k`"), "{e}");
        assert!(e.contains("--set motor.k=1"), "{e}");
    }

    #[test]
    fn bad_set_arguments_are_errors_naming_the_argument() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        for (arg, needle) in [
            ("motor.j", "expected KEY.PATH=VALUE"),
            ("=1", "not a key path"),
            ("0.a=1", "not a key path"),
            ("motor.j=1 2", "not a TOML value"),
            ("controllers.5.c=1", "`controllers` has 2 elements, no index 5"),
            ("motor.j.x=1", "`motor.j` is a float, not a table"),
            ("motor.0=1", "`motor` is a table, not an array"),
        ] {
            let e = doc.apply_set(arg).unwrap_err();
            assert!(e.source.is_empty() && e.line.is_none(), "{e:?}");
            assert!(e.message.starts_with(&format!("bad --set `{arg}`: ")), "{arg}: {e}");
            assert!(e.message.contains(needle), "{arg}: {e}");
        }
    }

    #[test]
    fn nan_is_a_toml_float() {
        let mut doc = Document::parse("t.toml", TEXT).unwrap();
        doc.apply_set("motor.j=nan").unwrap();
        let d: Doc = doc.deserialize().unwrap();
        assert!(d.motor.j.is_nan());
    }

    const SCEN: &str = "name = \"x\"\n[timing]\nsubsteps = 10 # RK4\n\n[[controllers]]\nkind = \"sliding_mode\"\nc = 100.0   # 1/s\nswitching = { kind = \"adaptive\", gamma = 2000.0 }\n";

    #[test]
    fn reads_and_writes_numbers_keeping_comments() {
        let mut d = Document::parse("s.toml", SCEN).unwrap();
        assert_eq!(d.number(&p("controllers[0].c")).unwrap(), Some(Number::Float(100.0)));
        assert_eq!(d.number(&p("timing.substeps")).unwrap(), Some(Number::Int(10)));
        assert_eq!(
            d.number(&p("controllers[0].switching.gamma")).unwrap(),
            Some(Number::Float(2000.0))
        );
        assert_eq!(d.number(&p("controllers[0].k")).unwrap(), None);
        d.set(&p("controllers[0].c"), Value::Float(42.5)).unwrap();
        d.set(&p("controllers[0].switching.gamma"), Value::Float(7.0)).unwrap();
        d.set(&p("controllers[0].k"), Value::Float(3.0)).unwrap();
        d.set(&p("timing.substeps"), Value::Integer(5)).unwrap();
        d.set(&p("name"), Value::String("x-tuned".into())).unwrap();
        d.apply_set("motor.j=2e-3").unwrap();
        let text = d.to_toml();
        assert!(text.contains("c = 42.5   # 1/s"), "{text}");
        assert!(text.contains("substeps = 5 # RK4"), "{text}");
        assert!(text.contains("gamma = 7.0"), "{text}");
        assert!(text.contains("name = \"x-tuned\""), "{text}");
        // The text reads back to the same data.
        let back: Table = toml::from_str(&text).unwrap();
        assert_eq!(&back, d.table());
        let cfg: pmsm_sim::SimConfig = toml::from_str(&text).unwrap();
        assert_eq!((cfg.timing.substeps, cfg.motor.j), (5, 2e-3));
        match &cfg.controllers[0].law {
            pmsm_sim::ControllerLaw::SlidingMode(s) => assert_eq!((s.c, s.k), (42.5, 3.0)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn whole_tables_and_array_elements_are_written_into_the_text() {
        let mut d = Document::parse("s.toml", SCEN).unwrap();
        d.apply_set("friction={ kind = \"none\" }").unwrap();
        d.apply_set("controllers[0].switching={ kind = \"sign\", q = 4.0 }").unwrap();
        d.apply_set("reference.steps=[1.0, 2.0]").unwrap();
        d.apply_set("reference.steps[1]=3.0").unwrap();
        let back: Table = toml::from_str(&d.to_toml()).unwrap();
        assert_eq!(&back, d.table(), "{}", d.to_toml());
        assert_eq!(crate::path::get(&back, &p("reference.steps[1]")), Some(&Value::Float(3.0)));
    }

    #[test]
    fn bad_number_paths_are_explained() {
        let d = Document::parse("s.toml", SCEN).unwrap();
        let e = |s: &str| d.number(&p(s)).unwrap_err();
        assert!(e("controllers[3].c").contains("`controllers` has 1 elements, no index 3"));
        assert!(e("name").contains("holds a string, not a number"), "{}", e("name"));
        assert!(e("timing").contains("not a number"));
        assert!(e("motor.j").contains("`motor` is not in the scenario"), "{}", e("motor.j"));
        assert!(e("controllers.c").contains("`controllers` is an array"), "{}", e("controllers.c"));
        assert!(e("controllers[0].switching.kind.x").contains("not a table"));
    }
}
