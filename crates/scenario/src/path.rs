//! Key paths into TOML documents: `controllers[3].k`, `controllers.3.k`,
//! `events[0].action.value` (an all-digit segment is an array index), the syntax of
//! `pmsm run --set`, of the sweep and tuning specs' paths, and of every error message.
//! Also reading and writing a value at a path in a plain [`toml::Table`].

use std::fmt::Write as _;

use toml::{Table, Value};

/// One segment of a key path.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A table key segment.
pub fn key(s: &str) -> Seg {
    Seg::Key(s.to_string())
}

/// Splits `a.b[0].c` or `a.b.0.c` into segments; `None` if it is not a key path (empty,
/// an empty segment, a bad or unclosed index, a stray `]`, or starting with an index).
pub fn parse_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (part.get(..i)?, part.get(i..)?),
            None => (part, ""),
        };
        if name.contains(']') {
            return None;
        }
        if name.is_empty() {
            if rest.is_empty() || segs.is_empty() {
                return None;
            }
        } else if name.bytes().all(|b| b.is_ascii_digit()) {
            segs.push(Seg::Index(name.parse().ok()?));
        } else {
            segs.push(Seg::Key(name.to_string()));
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

/// The value at `segs` under `root`.
pub fn get<'a>(root: &'a Table, segs: &[Seg]) -> Option<&'a Value> {
    let (Seg::Key(k), rest) = segs.split_first()? else { return None };
    let mut v = root.get(k)?;
    for seg in rest {
        v = match (seg, v) {
            (Seg::Key(k), Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// Writes `value` at `segs` under `root`. Missing tables on the way are created; an array
/// element must exist. The error says which prefix is in the way.
pub fn set(root: &mut Table, segs: &[Seg], value: Value) -> Result<(), String> {
    let Some((Seg::Key(k), rest)) = segs.split_first() else {
        return Err("a key path starts with a key, not an index".into());
    };
    if rest.is_empty() {
        root.insert(k.clone(), value);
        return Ok(());
    }
    let mut here = root.entry(k.clone()).or_insert_with(|| Value::Table(Table::new()));
    for (depth, seg) in rest.iter().enumerate() {
        let at = format_path(segs.get(..depth + 1).unwrap_or(&[]));
        let last = depth + 1 == rest.len();
        here = match (seg, here) {
            (Seg::Key(k), Value::Table(t)) => {
                if last {
                    t.insert(k.clone(), value);
                    return Ok(());
                }
                t.entry(k.clone()).or_insert_with(|| Value::Table(Table::new()))
            }
            (Seg::Index(i), Value::Array(a)) => {
                let len = a.len();
                let slot = a
                    .get_mut(*i)
                    .ok_or_else(|| format!("`{at}` has {len} elements, no index {i}"))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            (Seg::Key(k), Value::Array(a)) => {
                return Err(format!(
                    "`{at}` is an array of {} elements: `{k}` is not a valid index, give 0..={}",
                    a.len(),
                    a.len().saturating_sub(1)
                ))
            }
            (Seg::Key(_), other) => {
                return Err(format!("`{at}` is a {}, not a table", other.type_str()))
            }
            (Seg::Index(_), other) => {
                return Err(format!("`{at}` is a {}, not an array", other.type_str()))
            }
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_spellings_and_malformed_paths() {
        let k = |s: &str| Seg::Key(s.into());
        assert_eq!(
            parse_path("controllers[3].k"),
            Some(vec![k("controllers"), Seg::Index(3), k("k")])
        );
        assert_eq!(parse_path("controllers.3.k"), parse_path("controllers[3].k"));
        assert_eq!(parse_path("a[0][2]"), Some(vec![k("a"), Seg::Index(0), Seg::Index(2)]));
        assert_eq!(format_path(&parse_path("controllers.1.c").unwrap()), "controllers[1].c");
        assert_eq!(format_path(&parse_path("a.0.b[2]").unwrap()), "a[0].b[2]");
        assert_eq!(
            parse_path("events[0].action.value").map(|p| format_path(&p)).as_deref(),
            Some("events[0].action.value")
        );
        for bad in ["", "a..b", "a[x]", "[0].a", "0.a", "a[0", "a]", "a[1"] {
            assert_eq!(parse_path(bad), None, "{bad}");
        }
    }

    #[test]
    fn get_and_set() {
        let mut t: Table = toml::from_str("[m]\nj = 1.0\n[[c]]\nk = 2.0\n").unwrap();
        let p = parse_path("c[0].k").unwrap();
        assert_eq!(get(&t, &p), Some(&Value::Float(2.0)));
        set(&mut t, &p, Value::Float(3.0)).unwrap();
        assert_eq!(get(&t, &p), Some(&Value::Float(3.0)));
        set(&mut t, &parse_path("x.y").unwrap(), Value::Integer(1)).unwrap();
        assert_eq!(get(&t, &parse_path("x.y").unwrap()), Some(&Value::Integer(1)));
        assert!(set(&mut t, &parse_path("c[1].k").unwrap(), Value::Float(0.0))
            .unwrap_err()
            .contains("`c` has 1 elements, no index 1"));
        assert!(set(&mut t, &parse_path("m.j.z").unwrap(), Value::Float(0.0))
            .unwrap_err()
            .contains("`m.j` is a float, not a table"));
        assert!(set(&mut t, &parse_path("m.0").unwrap(), Value::Float(0.0))
            .unwrap_err()
            .contains("`m` is a table, not an array"));
    }
}
