//! # pmsm-web
//!
//! The browser page's engine: [`pmsm_scenario`], [`pmsm_sim`] and [`pmsm_paper`] compiled to
//! `wasm32-unknown-unknown` (`crates/web/build.sh OUT_DIR` builds the page). The module has
//! no imports and needs no generated glue: JavaScript writes a JSON request into the
//! module's memory and reads a JSON answer and the drawn columns back ([`boundary`]).
//!
//! The page keeps a scenario text and a list of `--set KEY.PATH=VALUE` overrides, and nothing
//! else: every call re-reads both exactly as `pmsm run SCENARIO.toml --set …` does
//! ([`pmsm_scenario::load()`]), so a value the page accepts is one the CLI accepts, a value it
//! rejects gets the CLI's located message, and the exported TOML ([`export_toml`]) is the document
//! with the overrides written into its text ([`pmsm_scenario::Document::apply_set`] and
//! [`pmsm_scenario::Document::to_toml`]). Metrics are [`pmsm_sim::Metrics`], serialised as
//! in the CLI's `metrics.json`; traces are decimated for drawing only
//! ([`pmsm_output::decimate_min_max`]), after the metrics were computed over every sample.
//! Where the scenario is one of the paper's figures that a claim is tested on (Fig. 3:
//! claims 1–3, Fig. 6: claim 5), the answer carries the verdicts of [`pmsm_paper::claims`]
//! on the runs shown. [`Engine`] keeps the last runs and re-simulates only the controllers
//! whose configuration changed.
//!
//! Every answer is JSON text: `{"ok": true, …}` or `{"ok": false, "error": {…}}`,
//! the error being the [`LocatedError`] (its `display` is the CLI's message).

// The one exception to safe code is `boundary`, whose exported unmangled symbols are the
// module's interface to JavaScript (see its SAFETY note).
#![deny(unsafe_code)]

pub mod boundary;

use pmsm_paper::{claims, verdict_word, Results, NOFRICTION};
use pmsm_scenario::{builtins, format_path, load, Document, Kind, Loaded, LocatedError, Seg};
use pmsm_sim::{ControllerRun, CurrentMode, Friction, Metrics, ScenarioRun, SimConfig};
use serde::Serialize;
use serde_json::{json, Value};

/// The built-in scenarios: `[{name, file, description, text}]`.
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
pub fn describe(name: &str, text: &str, sets: &[String]) -> String {
    let loaded = match load(name, text, sets) {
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

/// The page refuses a run of more plant steps (samples × substeps) per controller than this:
/// a few seconds in the browser (the CLI's `--max-work` is for minutes on every core).
pub const PAGE_MAX_STEPS: u64 = 50_000_000;
/// The page refuses a trace of more rows per controller than this (≈ 240 B per row, and the
/// page keeps up to three runs): the wasm32 memory is 4 GiB at most.
pub const PAGE_MAX_ROWS: u64 = 1_000_000;

/// The page's size limits on a loaded scenario (each error names the field to lower).
fn check_page_size(loaded: &Loaded) -> Result<(), LocatedError> {
    let cfg = loaded.config();
    let steps = cfg.n_ticks().saturating_mul(u64::from(cfg.timing.substeps.max(1)));
    if steps > PAGE_MAX_STEPS {
        return Err(loaded.doc.error_at_dotted(
            "timing.substeps",
            &format!(
                "the run would take {steps} plant steps per controller ({} samples × {} \
                 substeps), more than the page's limit {PAGE_MAX_STEPS}; lower timing.substeps \
                 or timing.duration, or use `pmsm run`",
                cfg.n_ticks(),
                cfg.timing.substeps
            ),
        ));
    }
    let rows = cfg.n_ticks().div_ceil(u64::from(cfg.output.decimation.max(1)));
    if rows > PAGE_MAX_ROWS {
        return Err(loaded.doc.error_at_dotted(
            "output.decimation",
            &format!(
                "the trace would hold {rows} rows per controller, more than the page's limit \
                 {PAGE_MAX_ROWS}; raise output.decimation or shorten timing.duration"
            ),
        ));
    }
    loaded.check_trace_size()
}

/// The answer to a request: JSON text and, for a simulation, the drawn columns (each
/// series `{"at": i, "n": n}` in the JSON is `t = columns[i..i+n]`, `y = columns[i+n..i+2n]`).
#[derive(Debug, Default)]
pub struct Answer {
    /// `{"ok": true, …}` or `{"ok": false, "error": {…}}`.
    pub json: String,
    /// The decimated `(t, y)` columns the JSON points into.
    pub columns: Vec<f64>,
}

impl Answer {
    fn text(json: String) -> Self {
        Answer { json, columns: Vec::new() }
    }

    fn error(e: &LocatedError) -> Self {
        Answer::text(error(e))
    }
}

/// A paper figure a claim is tested on, as the page shows it: the id `pmsm paper` gives
/// that variant (`fig3`, `fig3-nofriction`, …), the claims it tests and the controllers
/// they compare (SPEC §3).
struct Figure {
    id: String,
    claims: &'static [u8],
    controllers: &'static [&'static str],
}

/// The figure `cfg` is, by its `name` (the built-in fig3 and fig6, or a file that keeps
/// their name), with or without friction.
fn figure_of(cfg: &SimConfig) -> Option<Figure> {
    let (claims, controllers): (&'static [u8], &'static [&'static str]) = match cfg.name.as_str() {
        "fig3" => (&[1, 2, 3], &["adaptive", "CVSC"]),
        "fig6" => (&[5], &["adaptive", "PID"]),
        _ => return None,
    };
    let suffix = if matches!(cfg.friction, Friction::None) { NOFRICTION } else { "" };
    Some(Figure { id: format!("{}{suffix}", cfg.name), claims, controllers })
}

/// A finished run and what it was run from.
struct Cached {
    key: String,
    run: ControllerRun,
}

/// The page's state between calls: the runs of the last simulation, each keyed by the
/// configuration it depends on (the whole scenario with only that controller in it, and
/// its index), so that an edit re-simulates only the controllers it changes.
#[derive(Default)]
pub struct Engine {
    cache: Vec<Cached>,
}

/// What controller `i`'s run depends on: the configuration without the other controllers.
fn run_key(cfg: &SimConfig, i: usize) -> String {
    let mut own = cfg.clone();
    own.controllers = cfg.controllers.get(i).cloned().into_iter().collect();
    serde_json::to_string(&(i, &own)).unwrap_or_default()
}

impl Engine {
    /// A fresh engine (nothing cached).
    pub fn new() -> Self {
        Engine::default()
    }

    /// Controller `i` of `loaded`, from the cache when its configuration is unchanged.
    fn run(&mut self, loaded: &Loaded, i: usize) -> Result<Cached, LocatedError> {
        let key = run_key(loaded.config(), i);
        if let Some(k) = self.cache.iter().position(|c| c.key == key) {
            return Ok(self.cache.swap_remove(k));
        }
        let (trace, metrics) = loaded.sim.run_trace(i).map_err(|e| loaded.doc.sim_error(&e))?;
        let name = loaded.config().controllers[i].name.clone();
        let run = ControllerRun { stem: pmsm_sim::file_stem(&name), name, trace, metrics };
        Ok(Cached { key, run })
    }

    /// Runs controller `controller` of `text` with `sets` (exactly `pmsm run`'s loading and
    /// validation): its [`Metrics`] (as in `metrics.json`), the metrics table, θ, θ_d, i_q*,
    /// i_q (drive mode), s and Ê decimated to at most `2·buckets` points each, and, for a
    /// paper figure, the verdicts of the claims it tests on the runs of its controllers.
    pub fn simulate(
        &mut self,
        name: &str,
        text: &str,
        sets: &[String],
        controller: usize,
        buckets: usize,
    ) -> Answer {
        let loaded = match load(name, text, sets).and_then(|l| check_page_size(&l).map(|()| l)) {
            Ok(l) => l,
            Err(e) => return Answer::error(&e),
        };
        let cfg = loaded.config();
        if controller >= cfg.controllers.len() {
            return Answer::error(&LocatedError::argument(format!(
                "controller {controller} does not exist: the scenario has {} controller(s)",
                cfg.controllers.len()
            )));
        }
        let figure = figure_of(cfg);
        let mut wanted = vec![controller];
        for c in figure.iter().flat_map(|f| f.controllers) {
            if let Some(i) = cfg.controllers.iter().position(|x| x.name == *c) {
                if !wanted.contains(&i) {
                    wanted.push(i);
                }
            }
        }
        let mut done = Vec::with_capacity(wanted.len());
        let mut failed = Vec::new();
        for &i in &wanted {
            match self.run(&loaded, i) {
                Ok(c) => done.push(c),
                // The selected controller's failure is the answer; another's only leaves its
                // claims unevaluated (and says why).
                Err(e) if i == controller => {
                    self.cache = done;
                    return Answer::error(&e);
                }
                Err(e) => failed.push(format!("{}: {}", cfg.controllers[i].name, e.message)),
            }
        }
        let keys: Vec<String> = done.iter().map(|c| c.key.clone()).collect();
        let scenario = ScenarioRun {
            id: figure.as_ref().map_or_else(|| cfg.name.clone(), |f| f.id.clone()),
            title: cfg.description.clone(),
            config: cfg.clone(),
            runs: done.into_iter().map(|c| c.run).collect(),
        };
        let verdicts = figure.as_ref().map(|f| verdicts(f, &scenario, &failed));
        let answer = answer(&scenario.runs[0], cfg, verdicts, buckets);
        self.cache =
            keys.into_iter().zip(scenario.runs).map(|(key, run)| Cached { key, run }).collect();
        answer
    }
}

/// The verdicts of the claims figure `f` tests, from [`pmsm_paper::claims`] on `scenario`
/// alone (the variant with or without friction that the page shows); claim 4 is named as
/// `pmsm paper`'s, since it needs the K₃ sweep.
fn verdicts(f: &Figure, scenario: &ScenarioRun, failed: &[String]) -> Value {
    let results = Results::new(vec![scenario]);
    let friction = !f.id.ends_with(NOFRICTION);
    let list: Vec<Value> = claims(&results)
        .into_iter()
        .filter(|c| f.claims.contains(&c.number) || (c.number == 4 && f.claims.contains(&1)))
        .map(|c| {
            let v = if friction { &c.with_friction } else { &c.without_friction };
            let mut row = json!({
                "number": c.number,
                "text": c.text,
                "test": c.test,
                "holds": v.holds,
                "verdict": verdict_word(v.holds),
                "key": v.key,
                "values": v.values,
            });
            if c.number == 4 {
                row["verdict"] = "evaluated by `pmsm paper` only".into();
                row["key"] = "needs the K₃ sweep (4 more runs of the adaptive controller)".into();
                row["values"] = Value::Null;
            }
            row
        })
        .collect();
    json!({"figure": f.id, "claims": list, "failed": failed})
}

/// The JSON answer for run `run` of `cfg`, with the drawn columns.
fn answer(run: &ControllerRun, cfg: &SimConfig, verdicts: Option<Value>, buckets: usize) -> Answer {
    let trace = &run.trace;
    let drive = matches!(cfg.current, CurrentMode::Dq(_));
    let rows: Vec<Value> = table(&run.metrics)
        .into_iter()
        .map(|(label, unit, value)| json!({"label": label, "unit": unit, "value": value}))
        .collect();
    let mut columns = Vec::new();
    let mut series = serde_json::Map::new();
    let mut columns_of = |key: &str, y: &[f64]| {
        let pts =
            pmsm_output::decimate_min_max(trace.t.iter().copied().zip(y.iter().copied()), buckets);
        series.insert(key.into(), json!({"at": columns.len(), "n": pts.len()}));
        columns.extend(pts.iter().map(|p| p.0));
        columns.extend(pts.iter().map(|p| p.1));
    };
    columns_of("theta", &trace.theta);
    columns_of("theta_ref", &trace.theta_ref);
    columns_of("iq_ref", &trace.iq_ref);
    if drive {
        columns_of("iq", &trace.iq);
    }
    columns_of("s", &trace.s);
    columns_of("e_hat", &trace.e_hat);
    let json = json!({
        "ok": true,
        "metrics": run.metrics,
        "table": rows,
        "series": series,
        "verdicts": verdicts,
    })
    .to_string();
    Answer { json, columns }
}

/// The scenario `text` with `sets` written into it (comments and layout kept), after
/// checking that it loads: the TOML `pmsm run` accepts unchanged and runs as the page did.
pub fn export_toml(name: &str, text: &str, sets: &[String]) -> String {
    let result = load(name, text, sets).and_then(|_| {
        let mut doc = Document::parse(name, text)?;
        for s in sets {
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

    fn sets(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    /// A series of an answer: (t, y).
    fn series(a: &Answer, key: &str) -> (Vec<f64>, Vec<f64>) {
        let j = parse(&a.json);
        let (at, n) = (
            j["series"][key]["at"].as_u64().unwrap() as usize,
            j["series"][key]["n"].as_u64().unwrap() as usize,
        );
        (a.columns[at..at + n].to_vec(), a.columns[at + n..at + 2 * n].to_vec())
    }

    #[test]
    fn describe_lists_the_adaptive_gains_with_their_paths() {
        let d = parse(&describe("fig3.toml", fig3(), &[]));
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
        let mut e = Engine::new();
        let edited = sets(&["controllers[3].k=2.5", "timing.duration=0.6"]);
        let a = e.simulate("fig3.toml", fig3(), &edited, 3, 400);
        let b = e.simulate("fig3.toml", fig3(), &sets(&["timing.duration=0.6"]), 3, 400);
        let (ja, jb) = (parse(&a.json), parse(&b.json));
        assert_eq!(ja["ok"], true, "{ja}");
        assert_ne!(ja["metrics"]["iae"], jb["metrics"]["iae"]);
        let (t, y) = series(&a, "theta");
        assert!(t.len() <= 800 && t.len() == y.len() && t.len() > 100, "{}", t.len());
        assert!(t.windows(2).all(|w| w[0] <= w[1]), "time is ordered");
        let x = parse(&export_toml("fig3.toml", fig3(), &edited));
        let text = x["toml"].as_str().unwrap();
        assert!(text.contains("# Paper Fig. 3"), "comments kept");
        let c = Engine::new().simulate("exported.toml", text, &[], 3, 400);
        assert_eq!(ja["metrics"], parse(&c.json)["metrics"]);
    }

    #[test]
    fn bad_input_gives_the_located_message() {
        let e = parse(
            &Engine::new().simulate("fig3.toml", fig3(), &sets(&["motor.j=-1"]), 3, 400).json,
        );
        assert_eq!(e["ok"], false);
        assert_eq!(e["error"]["path"], "motor.j");
        let want = load("fig3.toml", fig3(), &["motor.j=-1".into()]).unwrap_err().to_string();
        assert_eq!(e["error"]["display"], want.as_str());
        let e = parse(&describe("bad.toml", "[motor]\nj = = 1\n", &[]));
        assert_eq!(e["error"]["line"], 2, "{e}");
    }

    /// A cached run is the run itself: the same metrics as a fresh engine's, and an edit of
    /// one controller leaves the others' runs as they were (same metrics as fresh runs).
    #[test]
    fn the_cache_gives_what_a_fresh_run_gives() {
        let short = |extra: &[&str]| {
            let mut s = sets(&["timing.duration=0.8"]);
            s.extend(sets(extra));
            s
        };
        let mut e = Engine::new();
        let _ = e.simulate("fig3.toml", fig3(), &short(&[]), 3, 200);
        // CVSC (index 2) is cached from the first call; only adaptive's K changes.
        let a = e.simulate("fig3.toml", fig3(), &short(&["controllers[3].k=9"]), 2, 200);
        let fresh =
            Engine::new().simulate("fig3.toml", fig3(), &short(&["controllers[3].k=9"]), 2, 200);
        assert_eq!(a.json, fresh.json);
        assert_eq!(a.columns, fresh.columns);
        // A plant edit re-runs every controller.
        let b = e.simulate(
            "fig3.toml",
            fig3(),
            &short(&["controllers[3].k=9", "motor.b=1e-3"]),
            2,
            200,
        );
        assert_ne!(parse(&b.json)["metrics"], parse(&a.json)["metrics"]);
    }

    /// Fig. 3 carries claims 1–3 (and claim 4 named as `pmsm paper`'s), Fig. 6 claim 5,
    /// Fig. 4 none; turning friction off switches to the frictionless variant.
    #[test]
    fn paper_figures_carry_their_claims() {
        let mut e = Engine::new();
        let short = sets(&["timing.duration=0.8"]);
        let v = parse(&e.simulate("fig3.toml", fig3(), &short, 0, 100).json)["verdicts"].clone();
        assert_eq!(v["figure"], "fig3");
        let numbers: Vec<u64> =
            v["claims"].as_array().unwrap().iter().map(|c| c["number"].as_u64().unwrap()).collect();
        assert_eq!(numbers, [1, 2, 3, 4]);
        assert!(
            v["claims"][2]["key"].as_str().unwrap().starts_with("mean rise time adaptive"),
            "{v}"
        );
        assert!(v["claims"][3]["verdict"].as_str().unwrap().contains("pmsm paper"));
        let mut nf = short.clone();
        nf.push("friction={ kind = \"none\" }".into());
        let v = parse(&e.simulate("fig3.toml", fig3(), &nf, 3, 100).json)["verdicts"].clone();
        assert_eq!(v["figure"], "fig3-nofriction");
        let fig6 = pmsm_scenario::builtin(Kind::Scenario, "fig6").unwrap().text;
        let v = parse(&e.simulate("fig6.toml", fig6, &sets(&["timing.duration=1.8"]), 0, 100).json)
            ["verdicts"]
            .clone();
        assert_eq!(v["claims"][0]["number"], 5, "{v}");
        assert!(v["claims"][0]["holds"].is_boolean(), "{v}");
        let fig4 = pmsm_scenario::builtin(Kind::Scenario, "fig4").unwrap().text;
        let j = parse(&e.simulate("fig4.toml", fig4, &sets(&["timing.duration=0.5"]), 0, 100).json);
        assert!(j["verdicts"].is_null(), "{j}");
    }

    /// Hostile requests get an error answer, never a panic.
    #[test]
    fn hostile_requests_are_errors() {
        let mut e = Engine::new();
        let f3 = serde_json::to_string(fig3()).unwrap();
        for (req, want) in [
            ("".to_string(), "request is not valid"),
            ("[1,2]".into(), "request is not valid"),
            (r#"{"fn":"simulate","controller":-1}"#.into(), "request is not valid"),
            (r#"{"fn":"nope"}"#.into(), "no function `nope`"),
            (r#"{"fn":"simulate","name":"x.toml","text":""}"#.into(), ""),
            (
                format!(r#"{{"fn":"simulate","name":"f.toml","text":{f3},"controller":99}}"#),
                "controller 99 does not exist",
            ),
            (
                format!(
                    r#"{{"fn":"simulate","name":"f.toml","text":{f3},"sets":["timing.substeps=100000"]}}"#
                ),
                "page's limit",
            ),
            (
                format!(
                    r#"{{"fn":"simulate","name":"f.toml","text":{f3},"sets":["timing.duration=2000","timing.substeps=1"]}}"#
                ),
                "page's limit",
            ),
            (
                format!(
                    r#"{{"fn":"simulate","name":"f.toml","text":{f3},"sets":["controllers[3].k=nan"]}}"#
                ),
                "controllers[3].k",
            ),
            (format!(r#"{{"fn":"describe","name":"f.toml","text":{f3},"sets":["=1"]}}"#), ""),
        ] {
            let a = boundary::handle(&mut e, req.as_bytes());
            let j = parse(&a.json);
            assert_eq!(j["ok"], false, "{req}: {j}");
            assert!(j["error"]["display"].as_str().unwrap().contains(want), "{req}: {j}");
        }
    }
}
