//! The base scenario as an editable TOML document: numbers are read and written at key
//! paths (the `--set` syntax) with `toml_edit`, so the tuned scenario keeps the base file's
//! comments and layout, and what is evaluated is exactly the text that is written out.

use pmsm_sim::SimConfig;
use toml_edit::{DocumentMut, InlineTable, Item, Table, Value};

use crate::located::{format_path, Seg};

/// A number found at a key path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Number {
    /// A TOML float.
    Float(f64),
    /// A TOML integer (tuned values written there are rounded).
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

/// The base scenario document.
#[derive(Clone, Debug)]
pub struct ScenarioDoc {
    doc: DocumentMut,
}

enum Slot<'a> {
    Present(&'a mut Value),
    MissingInTable(&'a mut Table, String),
    MissingInInline(&'a mut InlineTable, String),
}

impl ScenarioDoc {
    /// Parses `text` (already checked to be valid TOML).
    pub fn parse(text: &str) -> Result<ScenarioDoc, String> {
        text.parse::<DocumentMut>().map(|doc| ScenarioDoc { doc }).map_err(|e| e.to_string())
    }

    /// The number at `path`: `Ok(None)` if the last key is absent (its table exists),
    /// `Err` if the path does not lead to a number.
    pub fn get(&self, path: &[Seg]) -> Result<Option<Number>, String> {
        let mut copy = self.doc.clone();
        match slot(copy.as_table_mut(), path, path)? {
            Slot::Present(v) => number(v).map(Some).ok_or_else(|| {
                format!("`{}` holds a {}, not a number", format_path(path), v.type_name())
            }),
            _ => Ok(None),
        }
    }

    /// Writes `x` at `path` (rounded if the value there, `int`, is an integer), keeping the
    /// comment that decorates the old value. A missing last key is inserted.
    pub fn set(&mut self, path: &[Seg], x: f64, int: bool) -> Result<(), String> {
        let new = if int { Value::from(x.round() as i64) } else { Value::from(x) };
        match slot(self.doc.as_table_mut(), path, path)? {
            Slot::Present(v) => {
                let decor = v.decor().clone();
                *v = new;
                *v.decor_mut() = decor;
            }
            Slot::MissingInTable(t, k) => {
                t.insert(&k, Item::Value(new));
            }
            Slot::MissingInInline(t, k) => {
                t.insert(&k, new);
            }
        }
        Ok(())
    }

    /// Sets a top-level string (e.g. `name`).
    pub fn set_string(&mut self, key: &str, s: &str) {
        let mut new = Value::from(s);
        if let Some(Item::Value(old)) = self.doc.get(key) {
            *new.decor_mut() = old.decor().clone();
        }
        self.doc.insert(key, Item::Value(new));
    }

    /// The document as TOML text.
    pub fn text(&self) -> String {
        self.doc.to_string()
    }

    /// The document read as a scenario (types only; [`pmsm_sim::Simulation::new`] validates).
    pub fn config(&self) -> Result<SimConfig, String> {
        toml::from_str(&self.text()).map_err(|e| e.message().trim_end().to_string())
    }
}

fn number(v: &Value) -> Option<Number> {
    match v {
        Value::Float(f) => Some(Number::Float(*f.value())),
        Value::Integer(i) => Some(Number::Int(*i.value())),
        _ => None,
    }
}

fn slot<'a>(t: &'a mut Table, rest: &[Seg], full: &[Seg]) -> Result<Slot<'a>, String> {
    let at = |n: usize| format_path(full.get(..full.len() - n).unwrap_or(&[]));
    match rest {
        [Seg::Key(k)] => {
            if t.get(k).is_none_or(Item::is_none) {
                return Ok(Slot::MissingInTable(t, k.clone()));
            }
            match t.get_mut(k) {
                Some(Item::Value(v)) => Ok(Slot::Present(v)),
                _ => Err(format!("`{}` is a table, not a number", format_path(full))),
            }
        }
        [Seg::Key(k), tail @ ..] => match t.get_mut(k) {
            Some(Item::Table(child)) => slot(child, tail, full),
            Some(Item::ArrayOfTables(a)) => match tail {
                [Seg::Index(i), tail2 @ ..] => {
                    let len = a.len();
                    let child = a.get_mut(*i).ok_or_else(|| {
                        format!("`{}` has {len} elements, no index {i}", at(tail.len()))
                    })?;
                    if tail2.is_empty() {
                        return Err(format!("`{}` is a table, not a number", format_path(full)));
                    }
                    slot(child, tail2, full)
                }
                _ => Err(format!(
                    "`{}` is an array: index it, e.g. `{}[0]`",
                    at(tail.len()),
                    at(tail.len())
                )),
            },
            Some(Item::Value(v)) => value_slot(v, tail, full),
            Some(Item::None) | None => Err(format!("`{}` is not in the scenario", at(tail.len()))),
        },
        _ => Err(format!("`{}` is not a key path", format_path(full))),
    }
}

fn value_slot<'a>(v: &'a mut Value, rest: &[Seg], full: &[Seg]) -> Result<Slot<'a>, String> {
    let here = format_path(full.get(..full.len() - rest.len()).unwrap_or(&[]));
    match (rest, v) {
        ([], v) => Ok(Slot::Present(v)),
        ([Seg::Key(k)], Value::InlineTable(t)) => {
            if !t.contains_key(k) {
                return Ok(Slot::MissingInInline(t, k.clone()));
            }
            t.get_mut(k).map(Slot::Present).ok_or_else(|| format!("`{here}.{k}` vanished"))
        }
        ([Seg::Key(k), tail @ ..], Value::InlineTable(t)) => match t.get_mut(k) {
            Some(v) => value_slot(v, tail, full),
            None => Err(format!("`{here}.{k}` is not in the scenario")),
        },
        ([Seg::Index(i), tail @ ..], Value::Array(a)) => {
            let len = a.len();
            let v = a
                .get_mut(*i)
                .ok_or_else(|| format!("`{here}` has {len} elements, no index {i}"))?;
            value_slot(v, tail, full)
        }
        ([Seg::Key(_), ..], other) => {
            Err(format!("`{here}` is a {}, not a table", other.type_name()))
        }
        ([Seg::Index(_), ..], other) => {
            Err(format!("`{here}` is a {}, not an array", other.type_name()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::located::parse_path;

    const TEXT: &str = "name = \"x\"\n[timing]\nsubsteps = 10 # RK4\n\n[[controllers]]\nkind = \"sliding_mode\"\nc = 100.0   # 1/s\nswitching = { kind = \"adaptive\", gamma = 2000.0 }\n";

    #[test]
    fn reads_and_writes_numbers_keeping_comments() {
        let mut d = ScenarioDoc::parse(TEXT).unwrap();
        let p = |s: &str| parse_path(s).unwrap();
        assert_eq!(d.get(&p("controllers[0].c")).unwrap(), Some(Number::Float(100.0)));
        assert_eq!(d.get(&p("timing.substeps")).unwrap(), Some(Number::Int(10)));
        assert_eq!(
            d.get(&p("controllers[0].switching.gamma")).unwrap(),
            Some(Number::Float(2000.0))
        );
        assert_eq!(d.get(&p("controllers[0].k")).unwrap(), None);
        d.set(&p("controllers[0].c"), 42.5, false).unwrap();
        d.set(&p("controllers[0].switching.gamma"), 7.0, false).unwrap();
        d.set(&p("controllers[0].k"), 3.0, false).unwrap();
        d.set(&p("timing.substeps"), 4.6, true).unwrap();
        let text = d.text();
        assert!(text.contains("c = 42.5   # 1/s"), "{text}");
        assert!(text.contains("substeps = 5 # RK4"), "{text}");
        let cfg = d.config().unwrap();
        assert_eq!(cfg.timing.substeps, 5);
        match &cfg.controllers[0].law {
            pmsm_sim::ControllerLaw::SlidingMode(s) => {
                assert_eq!((s.c, s.k), (42.5, 3.0));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_paths_are_explained() {
        let d = ScenarioDoc::parse(TEXT).unwrap();
        let e = |s: &str| d.get(&parse_path(s).unwrap()).unwrap_err();
        assert!(e("controllers[3].c").contains("has 1 elements, no index 3"));
        assert!(e("name").contains("not a number"));
        assert!(e("timing").contains("not a number"));
        assert!(e("motor.j").contains("`motor` is not in the scenario"), "{}", e("motor.j"));
        assert!(e("controllers.c").contains("is an array"));
        assert!(e("controllers[0].switching.kind.x").contains("not a table"));
    }
}
