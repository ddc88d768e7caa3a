//! # pmsm-web
//!
//! The browser page's engine: [`pmsm_scenario`] and [`pmsm_sim`] compiled to
//! `wasm32-unknown-unknown`, exported to JavaScript as a few functions on strings
//! (`crates/web/build.sh OUT_DIR` builds the page).
//!
//! The page keeps a scenario text and a list of `--set KEY.PATH=VALUE` overrides, and nothing
//! else: every call re-reads both exactly as `pmsm run SCENARIO.toml --set …` does
//! ([`pmsm_scenario::load()`]), so a value the page accepts is one the CLI accepts, a value it
//! rejects gets the CLI's located message, and the exported TOML ([`export_toml`]) is the document
//! with the overrides written into its text ([`pmsm_scenario::Document::apply_set`] and
//! [`pmsm_scenario::Document::to_toml`]). Metrics are [`pmsm_sim::Metrics`], serialised as
//! in the CLI's `metrics.json`; traces are decimated for drawing only
//! ([`pmsm_output::decimate_min_max`]), after the metrics were computed over every sample.
//!
//! Every function returns JSON text: `{"ok": true, …}` or `{"ok": false, "error": {…}}`,
//! the error being the [`LocatedError`] (its `display` is the CLI's message).

#![forbid(unsafe_code)]

use pmsm_scenario::{builtins, format_path, load, Document, Kind, LocatedError, Seg};
use pmsm_sim::{CurrentMode, Metrics, Trace};
use serde::Serialize;
use serde_json::{json, Value};
use wasm_bindgen::prelude::wasm_bindgen;

/// The built-in scenarios: `[{name, file, description, text}]`.
#[wasm_bindgen]
pub fn scenarios() -> String {
    let list: Vec<Value> = builtins(Kind::Scenario)
        .map(|b| {
            json!({"name": b.name, "file": b.file, "description": b.description(), "text": b.text})
        })
        .collect();
    Value::Array(list).to_string()
}

/// The error half of every answer.
fn error(e: &LocatedError) -> String {
    json!({"ok": false, "error": {
        "display": e.to_string(),
        "source": e.source,
        "line": e.line,
        "column": e.column,
        "path": e.path,
        "message": e.message,
    }})
    .to_string()
}

/// The overrides, a JSON array of `KEY.PATH=VALUE` strings.
fn parse_sets(sets_json: &str) -> Result<Vec<String>, LocatedError> {
    serde_json::from_str(sets_json).map_err(|e| {
        LocatedError::argument(format!("the page's overrides are not a JSON list of strings: {e}"))
    })
}

/// A numeric field the page offers: its key path and current (validated) value.
#[derive(Serialize)]
struct Field {
    path: String,
    value: f64,
}

/// Every numeric leaf of `v` under `prefix`, skipping the keys in `skip`.
fn numeric_leaves(prefix: &mut Vec<Seg>, v: &toml::Value, skip: &[&str], out: &mut Vec<Field>) {
    match v {
        toml::Value::Float(x) => out.push(Field { path: format_path(prefix), value: *x }),
        toml::Value::Integer(i) => out.push(Field { path: format_path(prefix), value: *i as f64 }),
        toml::Value::Table(t) => {
            for (k, v) in t {
                if skip.contains(&k.as_str()) {
                    continue;
                }
                prefix.push(Seg::Key(k.clone()));
                numeric_leaves(prefix, v, skip, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The numeric fields of `value` (any serialisable part of the configuration) under `path`.
fn fields_of<T: Serialize>(path: &str, value: &T, skip: &[&str]) -> Vec<Field> {
    let mut out = Vec::new();
    if let Ok(v) = toml::Value::try_from(value) {
        let mut prefix = pmsm_scenario::parse_path(path).unwrap_or_default();
        numeric_leaves(&mut prefix, &v, skip, &mut out);
    }
    out
}

/// What the page can edit in `text` with `sets`: the controllers (name, kind, numeric
/// fields with their key paths and values, defaults included), the plant and reference
/// fields, whether friction is on, the drive mode and the current limit.
#[wasm_bindgen]
pub fn describe(name: &str, text: &str, sets_json: &str) -> String {
    let loaded = match parse_sets(sets_json).and_then(|sets| load(name, text, &sets)) {
        Ok(l) => l,
        Err(e) => return error(&e),
    };
    let cfg = loaded.config();
    let controllers: Vec<Value> = cfg
        .controllers
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let kind = toml::Value::try_from(c)
                .ok()
                .and_then(|v| v.get("kind").and_then(|k| k.as_str().map(String::from)))
                .unwrap_or_default();
            json!({
                "name": c.name,
                "kind": kind,
                "fields": fields_of(&format!("controllers[{i}]"), c, &["bounds"]),
            })
        })
        .collect();
    let (drive, limit) = match &cfg.current {
        CurrentMode::Ideal(c) => (false, c.limit),
        CurrentMode::Dq(c) => (true, c.limit),
    };
    let mut plant = fields_of("motor", &cfg.motor, &[]);
    plant.retain(|f| f.path == "motor.j" || f.path == "motor.b");
    plant.extend(fields_of("load", &cfg.load, &[]));
    json!({
        "ok": true,
        "name": cfg.name,
        "duration": cfg.timing.duration,
        "controllers": controllers,
        "plant": plant,
        "reference": fields_of("reference", &cfg.reference, &[]),
        "friction": !matches!(cfg.friction, pmsm_sim::Friction::None),
        "drive": drive,
        "limit": limit,
    })
    .to_string()
}

/// The rows of the metrics table, from [`Metrics`] (means over the reference steps, the
/// largest overshoot).
fn table(m: &Metrics) -> Vec<(&'static str, &'static str, Option<f64>)> {
    let mean = |xs: Vec<Option<f64>>| {
        let v: Vec<f64> = xs.into_iter().flatten().collect();
        (!v.is_empty() && v.len() == m.steps.len()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let overshoot = m
        .steps
        .iter()
        .map(|s| s.overshoot)
        .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))));
    vec![
        ("IAE", "rad·s", Some(m.iae)),
        ("ITAE", "rad·s²", Some(m.itae)),
        ("max |e|", "rad", Some(m.max_abs_error)),
        (
            "rise time 10–90 % (mean of steps)",
            "s",
            mean(m.steps.iter().map(|s| s.rise_time).collect()),
        ),
        (
            "settling 2 % (mean of steps)",
            "s",
            mean(m.steps.iter().map(|s| s.settling_time).collect()),
        ),
        ("overshoot (largest step)", "%", overshoot),
        ("chattering TV(i_q*)/s, steady", "A/s", m.tv_per_s_steady),
        ("chattering TV(i_q*)/s, whole run", "A/s", Some(m.tv_per_s)),
        ("HF RMS i_q*, steady", "A", m.hf_rms_steady),
        ("peak |i_q*|", "A", Some(m.peak_command)),
        ("RMS i_q*", "A", Some(m.rms_command)),
        ("saturated samples", "%", Some(100.0 * m.saturated_fraction)),
        ("Ê at the end", "A", m.e_hat_end),
        (
            "largest event deviation",
            "rad",
            m.events.iter().map(|e| e.peak_deviation).reduce(f64::max),
        ),
    ]
}

/// The decimated `(t, y)` series of a trace column, as two arrays.
fn series(trace: &Trace, y: &[f64], buckets: usize) -> Value {
    let pts =
        pmsm_output::decimate_min_max(trace.t.iter().copied().zip(y.iter().copied()), buckets);
    let (t, v): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
    json!({"t": t, "y": v})
}

/// Runs controller `controller` of `text` with `sets` (exactly `pmsm run`'s loading and
/// validation): its [`Metrics`] (as in `metrics.json`), the metrics table, and θ, θ_d,
/// i_q*, i_q (drive mode), s and Ê decimated to at most `2·buckets` points each.
#[wasm_bindgen]
pub fn simulate(
    name: &str,
    text: &str,
    sets_json: &str,
    controller: usize,
    buckets: usize,
) -> String {
    let loaded = match parse_sets(sets_json).and_then(|sets| load(name, text, &sets)) {
        Ok(l) => l,
        Err(e) => return error(&e),
    };
    let (trace, metrics) = match loaded.sim.run_trace(controller) {
        Ok(r) => r,
        Err(e) => return error(&loaded.doc.sim_error(&e)),
    };
    let drive = matches!(loaded.config().current, CurrentMode::Dq(_));
    let rows: Vec<Value> = table(&metrics)
        .into_iter()
        .map(|(label, unit, value)| json!({"label": label, "unit": unit, "value": value}))
        .collect();
    json!({
        "ok": true,
        "metrics": metrics,
        "table": rows,
        "theta": series(&trace, &trace.theta, buckets),
        "theta_ref": series(&trace, &trace.theta_ref, buckets),
        "iq_ref": series(&trace, &trace.iq_ref, buckets),
        "iq": if drive { series(&trace, &trace.iq, buckets) } else { Value::Null },
        "s": series(&trace, &trace.s, buckets),
        "e_hat": series(&trace, &trace.e_hat, buckets),
    })
    .to_string()
}

/// The scenario `text` with `sets` written into it (comments and layout kept), after
/// checking that it loads: the TOML `pmsm run` accepts unchanged and runs as the page did.
#[wasm_bindgen]
pub fn export_toml(name: &str, text: &str, sets_json: &str) -> String {
    let result = parse_sets(sets_json).and_then(|sets| {
        load(name, text, &sets)?;
        let mut doc = Document::parse(name, text)?;
        for s in &sets {
            doc.apply_set(s)?;
        }
        Ok(doc.to_toml())
    });
    match result {
        Ok(toml) => json!({"ok": true, "toml": toml}).to_string(),
        Err(e) => error(&e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig3() -> &'static str {
        pmsm_scenario::builtin(Kind::Scenario, "fig3").unwrap().text
    }

    fn parse(s: &str) -> Value {
        serde_json::from_str(s).unwrap()
    }

    #[test]
    fn describe_lists_the_adaptive_gains_with_their_paths() {
        let d = parse(&describe("fig3.toml", fig3(), "[]"));
        assert_eq!(d["ok"], true, "{d}");
        let adaptive = &d["controllers"][3];
        assert_eq!(adaptive["name"], "adaptive");
        let paths: Vec<&str> = adaptive["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["path"].as_str().unwrap())
            .collect();
        for p in ["controllers[3].c", "controllers[3].k", "controllers[3].switching.gamma"] {
            assert!(paths.contains(&p), "{p} not in {paths:?}");
        }
        assert_eq!(d["friction"], true);
    }

    #[test]
    fn an_override_changes_the_run_and_the_export_runs_the_same() {
        let sets = r#"["controllers[3].k=2.5", "timing.duration=0.6"]"#;
        let a = parse(&simulate("fig3.toml", fig3(), sets, 3, 400));
        let b = parse(&simulate("fig3.toml", fig3(), r#"["timing.duration=0.6"]"#, 3, 400));
        assert_eq!(a["ok"], true, "{a}");
        assert_ne!(a["metrics"]["iae"], b["metrics"]["iae"]);
        assert!(a["theta"]["t"].as_array().unwrap().len() <= 800);
        let e = parse(&export_toml("fig3.toml", fig3(), sets));
        let text = e["toml"].as_str().unwrap();
        assert!(text.contains("# Paper Fig. 3"), "comments kept");
        let c = parse(&simulate("exported.toml", text, "[]", 3, 400));
        assert_eq!(a["metrics"], c["metrics"]);
    }

    #[test]
    fn bad_input_gives_the_located_message() {
        let e = parse(&simulate("fig3.toml", fig3(), r#"["motor.j=-1"]"#, 3, 400));
        assert_eq!(e["ok"], false);
        assert_eq!(e["error"]["path"], "motor.j");
        let want = load("fig3.toml", fig3(), &["motor.j=-1".into()]).unwrap_err().to_string();
        assert_eq!(e["error"]["display"], want.as_str());
        let e = parse(&describe("bad.toml", "[motor]\nj = = 1\n", "[]"));
        assert_eq!(e["error"]["line"], 2, "{e}");
    }
}
