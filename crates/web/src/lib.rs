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
//! whose configuration changed. The page runs the controllers of one edit in parallel, one
//! Web Worker (one instance of this module) each: [`Engine::run_one`] in each worker, then
//! [`Engine::simulate`] in the selected controller's worker with the others' runs handed
//! over ([`pack`]ed traces, metrics recomputed by [`Metrics::from_trace`]).
//!
//! Every answer is JSON text: `{"ok": true, …}` or `{"ok": false, "error": {…}}`,
//! the error being the [`LocatedError`] (its `display` is the CLI's message).

// The one exception to safe code is `boundary`, whose exported unmangled symbols are the
// module's interface to JavaScript (see its SAFETY note).
#![deny(unsafe_code)]

pub mod boundary;

use pmsm_control::Fault;
use pmsm_paper::{claims, verdict_word, Results, NOFRICTION};
use pmsm_scenario::{builtins, format_path, load, Document, Kind, Loaded, LocatedError, Seg};
use pmsm_sim::{ControllerRun, CurrentMode, Friction, Metrics, ScenarioRun, SimConfig, Trace};
use serde::Serialize;
use serde_json::{json, Value};

/// A scenario as the page holds it: the file's name (in messages), its TOML text and the
/// `--set KEY.PATH=VALUE` overrides the page's edits make. Every function of the page takes
/// one and loads it exactly as `pmsm run FILE --set …` does.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// The file name errors are reported against.
    pub name: &'a str,
    /// The scenario file's text.
    pub text: &'a str,
    /// The overrides, applied in order after the file.
    pub sets: &'a [String],
}

impl Source<'_> {
    /// [`pmsm_scenario::load()`] on this source.
    fn load(&self) -> Result<Loaded, LocatedError> {
        load(self.name, self.text, self.sets)
    }
}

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

/// What the page can edit in `src`: the controllers (name, kind, numeric
/// fields with their key paths and values, defaults included), the controllers the figure's
/// claims compare (`companions`, indices: simulated beside the selected one), the plant and reference
/// fields, whether friction is on, the drive mode and the current limit.
pub fn describe(src: Source) -> String {
    let loaded = match src.load() {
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
        "companions": companions(cfg),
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
    /// The controller's index in the scenario.
    index: usize,
    key: String,
    run: ControllerRun,
}

/// The page's state between calls: the last run of each controller, keyed by the
/// configuration it depends on (the whole scenario with only that controller in it, and its
/// index), so that an edit re-simulates only the controllers it changes; and the last loaded
/// scenario, so that calls on the same text and overrides (a run and then the answer that
/// uses it, see [`Engine::run_one`]) load and validate it once.
#[derive(Default)]
pub struct Engine {
    cache: Vec<Cached>,
    loaded: Option<LoadedFor>,
    /// How many runs this engine has simulated (the tests count them).
    simulated: usize,
}

/// A loaded scenario and the request it was loaded from.
struct LoadedFor {
    name: String,
    text: String,
    sets: Vec<String>,
    loaded: Loaded,
}

/// What controller `i`'s run depends on: the configuration without the other controllers.
fn run_key(cfg: &SimConfig, i: usize) -> String {
    let mut own = cfg.clone();
    own.controllers = cfg.controllers.get(i).cloned().into_iter().collect();
    serde_json::to_string(&(i, &own)).unwrap_or_default()
}

/// A short name of a run key for the page (hex of a 64-bit hash): which runs an engine
/// holds. Only a hint: an engine stores a run handed to it under the key it computes itself.
fn key_id(key: &str) -> String {
    use std::hash::{Hash, Hasher};
    // SipHash with fixed keys: the same in every instance of the module.
    #[allow(deprecated)]
    let mut h = std::hash::SipHasher::new();
    key.hash(&mut h);
    format!("{:016x}", h.finish())
}

/// A run handed from another instance of the module ([`pack`]): the controller's index, the
/// id of the key it was run from, and where its packed trace is in the request's numbers.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Import {
    /// The controller's index.
    pub controller: usize,
    /// The id of the run's key (a 64-bit hash, hex) in the instance that ran it.
    pub id: String,
    /// First number of the packed trace.
    pub at: usize,
    /// How many numbers.
    pub len: usize,
}

/// The numbers before the columns of a packed trace: `ts, decimation, rows`.
const PACK_HEAD: usize = 3;

/// A whole trace as numbers, to hand a run to another instance of the module (a Web Worker):
/// `ts, decimation, rows`, then the 19 numeric columns, `saturated`, `event` (0/1) and the
/// fault bits, each as `n` and `n` numbers: `n = rows`, or `n = 1` for a column whose rows
/// all hold the same bits (NaN where a quantity does not apply, the flags of a quiet run),
/// which is not repeated.
pub fn pack(trace: &Trace) -> Vec<f64> {
    let rows = trace.len();
    let mut out = Vec::with_capacity(PACK_HEAD + 22 * (rows + 1));
    out.extend([trace.ts, f64::from(trace.decimation), rows as f64]);
    for (_, c) in trace.columns() {
        push_column(&mut out, c.iter().copied());
    }
    let flag = |b: &bool| f64::from(u8::from(*b));
    push_column(&mut out, trace.saturated().iter().map(flag));
    push_column(&mut out, trace.event().iter().map(flag));
    push_column(&mut out, trace.fault().iter().map(|f| f64::from(f.0)));
    out
}

/// One column of [`pack`]: its length and its numbers, or `1` and the one value of a
/// constant column (every row the same bits).
fn push_column(out: &mut Vec<f64>, col: impl Iterator<Item = f64> + Clone) {
    let mut rest = col.clone();
    if let Some(first) = rest.next() {
        if rest.all(|x| x.to_bits() == first.to_bits()) {
            out.extend([1.0, first]);
            return;
        }
    }
    let at = out.len();
    out.push(0.0);
    out.extend(col);
    out[at] = (out.len() - at - 1) as f64;
}

/// The trace [`pack`] packed, or `None` if `data` is not one.
pub fn unpack(data: &[f64]) -> Option<Trace> {
    let (&[ts, decimation, rows], mut rest) = data.split_first_chunk::<PACK_HEAD>()?;
    let ok = |x: f64, max: f64| x >= 0.0 && x <= max && x.fract() == 0.0;
    if !ok(decimation, f64::from(u32::MAX)) || !ok(rows, PAGE_MAX_ROWS as f64) {
        return None;
    }
    let rows = rows as usize;
    // The next column: `rows` numbers (a constant one repeated).
    let mut column = || -> Option<Vec<f64>> {
        let (&n, tail) = rest.split_first()?;
        let n = if n == 1.0 || (rows > 0 && n == rows as f64) { n as usize } else { return None };
        let (c, tail) = tail.split_at_checked(n)?;
        rest = tail;
        Some(if n == rows { c.to_vec() } else { vec![c[0]; rows] })
    };
    let mut t = Trace::zeroed(decimation as u32, ts, rows);
    if rows == 0 {
        return Some(t);
    }
    for c in t.columns_mut() {
        c.copy_from_slice(&column()?);
    }
    let (saturated, event) = t.flags_mut();
    for flags in [saturated, event] {
        for (f, x) in flags.iter_mut().zip(column()?) {
            *f = x != 0.0;
        }
    }
    for (f, x) in t.fault_mut().iter_mut().zip(column()?) {
        *f = Fault(x as u16);
    }
    rest.is_empty().then_some(t)
}

impl Engine {
    /// A fresh engine (nothing cached).
    pub fn new() -> Self {
        Engine::default()
    }

    /// `src`, loaded and validated as `pmsm run` does (and within the page's limits); kept
    /// for the next call with the same source.
    fn load(&mut self, src: Source) -> Result<&Loaded, LocatedError> {
        let same = |l: &LoadedFor| l.name == src.name && l.text == src.text && l.sets == src.sets;
        if !self.loaded.as_ref().is_some_and(same) {
            self.loaded = None;
            let loaded = src.load()?;
            check_page_size(&loaded)?;
            let (name, text, sets) = (src.name.into(), src.text.into(), src.sets.into());
            self.loaded = Some(LoadedFor { name, text, sets, loaded });
        }
        match &self.loaded {
            Some(l) => Ok(&l.loaded),
            None => Err(LocatedError::argument("internal: no scenario loaded")),
        }
    }

    /// Keeps `c` as controller `c.index`'s last run.
    fn keep(&mut self, c: Cached) {
        self.cache.retain(|x| x.index != c.index);
        self.cache.push(c);
    }

    /// The ids of the runs this engine holds.
    fn held(&self) -> Vec<String> {
        let mut ids: Vec<String> = self.cache.iter().map(|c| key_id(&c.key)).collect();
        ids.sort();
        ids
    }

    /// Runs controller `i` of `src` (or finds it cached) and keeps it: `{"ok",
    /// "id"}` (a hash of the configuration the run depends on), with the [`pack`]ed trace as the answer's columns
    /// unless `held` (the ids another engine holds) has it. The page's workers run one
    /// controller each this way; [`Engine::simulate`] with the runs as imports then answers.
    pub fn run_one(&mut self, src: Source, i: usize, held: &[String]) -> Answer {
        let key = self.load(src).and_then(|l| {
            check_controller(l.config(), i)?;
            Ok(run_key(l.config(), i))
        });
        let key = match key {
            Ok(k) => k,
            Err(e) => return Answer::error(&e),
        };
        let id = key_id(&key);
        let fresh = !self.cache.iter().any(|c| c.key == key);
        if let (true, Some(l)) = (fresh, &self.loaded) {
            match simulate_one(&l.loaded, i, &mut self.simulated) {
                Ok(run) => self.keep(Cached { index: i, key, run }),
                Err(e) => return Answer::error(&e),
            }
        }
        let columns = match self.cache.iter().find(|c| c.index == i) {
            Some(c) if !held.contains(&id) => pack(&c.run.trace),
            _ => Vec::new(),
        };
        Answer { json: json!({"ok": true, "id": id, "fresh": fresh}).to_string(), columns }
    }

    /// Stores the runs `imports` (packed in `numbers`) under the keys this engine computes
    /// for them from `loaded` (an import whose id differs was run from another
    /// configuration and is ignored); the metrics are recomputed from the trace
    /// ([`Metrics::from_trace`], equal to the streaming ones for an undecimated trace; a
    /// decimated one is not imported).
    fn import(&mut self, imports: &[Import], numbers: &[f64]) {
        let Some(l) = self.loaded.as_ref().map(|l| &l.loaded) else { return };
        let cfg = l.config();
        let mut got = Vec::new();
        for im in imports {
            let key = run_key(cfg, im.controller);
            let data = numbers.get(im.at..im.at.saturating_add(im.len));
            if im.controller >= cfg.controllers.len()
                || key_id(&key) != im.id
                || self.cache.iter().any(|c| c.key == key)
            {
                continue;
            }
            let Some(trace) = data.and_then(unpack).filter(|t| t.decimation == 1) else {
                continue;
            };
            let metrics = Metrics::from_trace(&trace, &cfg.metrics);
            let name = cfg.controllers[im.controller].name.clone();
            let run = ControllerRun { stem: pmsm_sim::file_stem(&name), name, trace, metrics };
            got.push(Cached { index: im.controller, key, run });
        }
        for c in got {
            self.keep(c);
        }
    }

    /// Runs controller `controller` of `src` (exactly `pmsm run`'s loading and
    /// validation): its [`Metrics`] (as in `metrics.json`), the metrics table, θ, θ_d, i_q*,
    /// i_q (drive mode), s and Ê decimated to at most `2·buckets` points each, and, for a
    /// paper figure, the verdicts of the claims it tests on the runs of its controllers.
    /// `imports` are runs other instances made ([`Engine::run_one`], packed in `numbers`);
    /// what is neither imported nor cached is simulated here.
    pub fn simulate(
        &mut self,
        src: Source,
        controller: usize,
        buckets: usize,
        imports: &[Import],
        numbers: &[f64],
    ) -> Answer {
        self.respond(src, controller, buckets, imports, numbers, true)
    }

    /// [`Engine::simulate`] without the verdicts (`"verdicts": null`): only the selected
    /// controller is run, so the page can draw it before the figure's other controllers,
    /// which the verdicts need, are in (the page then asks [`Engine::simulate`] for them).
    pub fn plot(&mut self, src: Source, controller: usize, buckets: usize) -> Answer {
        self.respond(src, controller, buckets, &[], &[], false)
    }

    fn respond(
        &mut self,
        src: Source,
        controller: usize,
        buckets: usize,
        imports: &[Import],
        numbers: &[f64],
        with_verdicts: bool,
    ) -> Answer {
        if let Err(e) = self.load(src).and_then(|l| check_controller(l.config(), controller)) {
            return Answer::error(&e);
        }
        self.import(imports, numbers);
        let Some(l) = self.loaded.take() else {
            return Answer::error(&LocatedError::argument("internal: no scenario loaded"));
        };
        let answer = self.answer_for(&l.loaded, controller, buckets, with_verdicts);
        self.loaded = Some(l);
        answer
    }

    /// The answer of [`Engine::simulate`] (or [`Engine::plot`]) on the loaded scenario.
    fn answer_for(
        &mut self,
        loaded: &Loaded,
        controller: usize,
        buckets: usize,
        with_verdicts: bool,
    ) -> Answer {
        let cfg = loaded.config();
        let figure = figure_of(cfg).filter(|_| with_verdicts);
        let mut wanted = vec![controller];
        for i in companions(cfg) {
            if with_verdicts && !wanted.contains(&i) {
                wanted.push(i);
            }
        }
        let mut done = Vec::with_capacity(wanted.len());
        let mut failed = Vec::new();
        for &i in &wanted {
            let key = run_key(cfg, i);
            let hit = self.cache.iter().position(|c| c.key == key);
            let run = match hit {
                Some(k) => Ok(self.cache.swap_remove(k).run),
                None => simulate_one(loaded, i, &mut self.simulated),
            };
            match run {
                Ok(run) => done.push(Cached { index: i, key, run }),
                // The selected controller's failure is the answer; another's only leaves its
                // claims unevaluated (and says why).
                Err(e) if i == controller => {
                    for c in done {
                        self.keep(c);
                    }
                    return Answer::error(&e);
                }
                Err(e) => failed.push(format!("{}: {}", cfg.controllers[i].name, e.message)),
            }
        }
        let index_key: Vec<(usize, String)> =
            done.iter().map(|c| (c.index, c.key.clone())).collect();
        let scenario = ScenarioRun {
            id: figure.as_ref().map_or_else(|| cfg.name.clone(), |f| f.id.clone()),
            title: cfg.description.clone(),
            config: cfg.clone(),
            runs: done.into_iter().map(|c| c.run).collect(),
        };
        let verdicts = figure.as_ref().map(|f| verdicts(f, &scenario, &failed));
        for ((index, key), run) in index_key.into_iter().zip(scenario.runs) {
            self.keep(Cached { index, key, run });
        }
        let Some(shown) = self.cache.iter().find(|c| c.index == controller).map(|c| &c.run) else {
            return Answer::error(&LocatedError::argument("internal: the run was not kept"));
        };
        answer(shown, cfg, verdicts, buckets, self.held())
    }
}

/// An error unless the scenario has controller `i`.
fn check_controller(cfg: &SimConfig, i: usize) -> Result<(), LocatedError> {
    if i < cfg.controllers.len() {
        return Ok(());
    }
    Err(LocatedError::argument(format!(
        "controller {i} does not exist: the scenario has {} controller(s)",
        cfg.controllers.len()
    )))
}

/// The controllers whose runs the claims of `cfg`'s figure compare (none if it is not one).
fn companions(cfg: &SimConfig) -> Vec<usize> {
    let names = figure_of(cfg).map_or(&[][..], |f| f.controllers);
    names.iter().filter_map(|n| cfg.controllers.iter().position(|c| c.name == *n)).collect()
}

/// Simulates controller `i` of `loaded`, counting it in `count`.
fn simulate_one(
    loaded: &Loaded,
    i: usize,
    count: &mut usize,
) -> Result<ControllerRun, LocatedError> {
    *count += 1;
    let (trace, metrics) = loaded.sim.run_trace(i).map_err(|e| loaded.doc.sim_error(&e))?;
    let name = loaded.config().controllers[i].name.clone();
    Ok(ControllerRun { stem: pmsm_sim::file_stem(&name), name, trace, metrics })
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
fn answer(
    run: &ControllerRun,
    cfg: &SimConfig,
    verdicts: Option<Value>,
    buckets: usize,
    held: Vec<String>,
) -> Answer {
    let trace = &run.trace;
    let drive = matches!(cfg.current, CurrentMode::Dq(_));
    let rows: Vec<Value> = table(&run.metrics)
        .into_iter()
        .map(|(label, unit, value)| json!({"label": label, "unit": unit, "value": value}))
        .collect();
    let mut columns = Vec::new();
    let mut series = serde_json::Map::new();
    let mut columns_of = |key: &str, y: &[f64]| {
        let pts = pmsm_output::decimate_min_max(
            trace.t().iter().copied().zip(y.iter().copied()),
            buckets,
        );
        series.insert(key.into(), json!({"at": columns.len(), "n": pts.len()}));
        columns.extend(pts.iter().map(|p| p.0));
        columns.extend(pts.iter().map(|p| p.1));
    };
    columns_of("theta", trace.theta());
    columns_of("theta_ref", trace.theta_ref());
    columns_of("iq_ref", trace.iq_ref());
    if drive {
        columns_of("iq", trace.iq());
    }
    columns_of("s", trace.s());
    columns_of("e_hat", trace.e_hat());
    let json = json!({
        "ok": true,
        "metrics": run.metrics,
        "table": rows,
        "series": series,
        "verdicts": verdicts,
        "held": held,
    })
    .to_string();
    Answer { json, columns }
}

/// The scenario `text` with `sets` written into it (comments and layout kept), after
/// checking that it loads: the TOML `pmsm run` accepts unchanged and runs as the page did.
pub fn export_toml(src: Source) -> String {
    let result = src.load().and_then(|_| {
        let mut doc = Document::parse(src.name, src.text)?;
        for s in src.sets {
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

    /// The built-in Fig. 3 scenario with `sets`.
    fn fig3_with(sets: &[String]) -> Source<'_> {
        Source { name: "fig3.toml", text: fig3(), sets }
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
        let d = parse(&describe(fig3_with(&[])));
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
        let a = e.simulate(fig3_with(&edited), 3, 400, &[], &[]);
        let b = e.simulate(fig3_with(&sets(&["timing.duration=0.6"])), 3, 400, &[], &[]);
        let (ja, jb) = (parse(&a.json), parse(&b.json));
        assert_eq!(ja["ok"], true, "{ja}");
        assert_ne!(ja["metrics"]["iae"], jb["metrics"]["iae"]);
        let (t, y) = series(&a, "theta");
        assert!(t.len() <= 800 && t.len() == y.len() && t.len() > 100, "{}", t.len());
        assert!(t.windows(2).all(|w| w[0] <= w[1]), "time is ordered");
        let x = parse(&export_toml(fig3_with(&edited)));
        let text = x["toml"].as_str().unwrap();
        assert!(text.contains("# Paper Fig. 3"), "comments kept");
        let c = Engine::new().simulate(
            Source { name: "exported.toml", text, sets: &[] },
            3,
            400,
            &[],
            &[],
        );
        assert_eq!(ja["metrics"], parse(&c.json)["metrics"]);
    }

    #[test]
    fn bad_input_gives_the_located_message() {
        let e = parse(
            &Engine::new().simulate(fig3_with(&sets(&["motor.j=-1"])), 3, 400, &[], &[]).json,
        );
        assert_eq!(e["ok"], false);
        assert_eq!(e["error"]["path"], "motor.j");
        let want = load("fig3.toml", fig3(), &["motor.j=-1".into()]).unwrap_err().to_string();
        assert_eq!(e["error"]["display"], want.as_str());
        let e =
            parse(&describe(Source { name: "bad.toml", text: "[motor]\nj = = 1\n", sets: &[] }));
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
        let _ = e.simulate(fig3_with(&short(&[])), 3, 200, &[], &[]);
        // CVSC (index 2) is cached from the first call; only adaptive's K changes.
        let a = e.simulate(fig3_with(&short(&["controllers[3].k=9"])), 2, 200, &[], &[]);
        let fresh =
            Engine::new().simulate(fig3_with(&short(&["controllers[3].k=9"])), 2, 200, &[], &[]);
        assert_eq!(a.json, fresh.json);
        assert_eq!(a.columns, fresh.columns);
        // A plant edit re-runs every controller.
        let b = e.simulate(
            fig3_with(&short(&["controllers[3].k=9", "motor.b=1e-3"])),
            2,
            200,
            &[],
            &[],
        );
        assert_ne!(parse(&b.json)["metrics"], parse(&a.json)["metrics"]);
    }

    /// Fig. 3 carries claims 1–3 (and claim 4 named as `pmsm paper`'s), Fig. 6 claim 5,
    /// Fig. 4 none; turning friction off switches to the frictionless variant.
    #[test]
    fn paper_figures_carry_their_claims() {
        let mut e = Engine::new();
        let short = sets(&["timing.duration=0.8"]);
        let v = parse(&e.simulate(fig3_with(&short), 0, 100, &[], &[]).json)["verdicts"].clone();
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
        let v = parse(&e.simulate(fig3_with(&nf), 3, 100, &[], &[]).json)["verdicts"].clone();
        assert_eq!(v["figure"], "fig3-nofriction");
        let fig6 = pmsm_scenario::builtin(Kind::Scenario, "fig6").unwrap().text;
        let v = parse(
            &e.simulate(
                Source { name: "fig6.toml", text: fig6, sets: &sets(&["timing.duration=1.8"]) },
                0,
                100,
                &[],
                &[],
            )
            .json,
        )["verdicts"]
            .clone();
        assert_eq!(v["claims"][0]["number"], 5, "{v}");
        assert!(v["claims"][0]["holds"].is_boolean(), "{v}");
        let fig4 = pmsm_scenario::builtin(Kind::Scenario, "fig4").unwrap().text;
        let j = parse(
            &e.simulate(
                Source { name: "fig4.toml", text: fig4, sets: &sets(&["timing.duration=0.5"]) },
                0,
                100,
                &[],
                &[],
            )
            .json,
        );
        assert!(j["verdicts"].is_null(), "{j}");
    }

    /// The page's workers: each runs one controller ([`Engine::run_one`]), the selected one's
    /// engine imports the others' packed runs and answers. The answer equals one engine's
    /// serial `simulate` of the same request, and an imported run is not simulated again.
    #[test]
    fn runs_from_other_engines_give_the_serial_answer() {
        let s = sets(&["timing.duration=0.8", "motor.b=2e-4"]);
        let d = parse(&describe(fig3_with(&s)));
        assert_eq!(d["companions"], json!([3, 1]), "adaptive and CVSC");
        assert_eq!(d["controllers"][1]["name"], "CVSC");
        let mut serial_engine = Engine::new();
        let serial = serial_engine.simulate(fig3_with(&s), 3, 300, &[], &[]);
        let (mut adaptive, mut cvsc) = (Engine::new(), Engine::new());
        let own = adaptive.run_one(fig3_with(&s), 3, &[]);
        assert!(own.columns.len() > 1000, "a run asked for without `held` is packed");
        let other = cvsc.run_one(fig3_with(&s), 1, &[]);
        let id = parse(&other.json)["id"].as_str().unwrap().to_string();
        assert_eq!(parse(&other.json)["fresh"], true);
        let trace = unpack(&other.columns).unwrap();
        assert!(trace.identical(&cvsc.cache[0].run.trace), "pack/unpack keep every column");
        // Paper mode: i_d, u_d, u_q and the fault bits are constant, sent once.
        assert!(other.columns.len() < 19 * trace.len(), "{} numbers", other.columns.len());
        let im = Import { controller: 1, id: id.clone(), at: 0, len: other.columns.len() };
        let a = adaptive.simulate(fig3_with(&s), 3, 300, &[im], &other.columns);
        assert_eq!(a.json, serial.json);
        assert_eq!(a.columns, serial.columns);
        assert_eq!((adaptive.simulated, serial_engine.simulated), (1, 2), "CVSC was imported");
        // The answer names what the engine holds; asked with it, the worker does not pack.
        let held: Vec<String> = parse(&a.json)["held"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_string())
            .collect();
        assert!(held.contains(&id), "{held:?}");
        let again = cvsc.run_one(fig3_with(&s), 1, &held);
        assert_eq!(parse(&again.json)["fresh"], false);
        assert!(again.columns.is_empty());
        // A run from another configuration (its id differs) is not imported, so it is
        // simulated here: still the serial answer.
        let s2 = sets(&["timing.duration=0.8", "motor.b=3e-4"]);
        let im = Import { controller: 1, id, at: 0, len: other.columns.len() };
        let b = Engine::new().simulate(fig3_with(&s2), 3, 300, &[im], &other.columns);
        let serial2 = Engine::new().simulate(fig3_with(&s2), 3, 300, &[], &[]);
        assert_eq!(b.json, serial2.json);
        assert!(unpack(&other.columns[..10]).is_none() && unpack(&[]).is_none());
    }

    /// `plot` answers the selected controller alone: `simulate`'s answer without the
    /// verdicts, simulating nothing else.
    #[test]
    fn plot_is_the_answer_without_verdicts() {
        let s = sets(&["timing.duration=0.6"]);
        let mut e = Engine::new();
        let p = parse(&e.plot(fig3_with(&s), 3, 200).json);
        assert_eq!(e.simulated, 1);
        let full = parse(&Engine::new().simulate(fig3_with(&s), 3, 200, &[], &[]).json);
        assert!(p["verdicts"].is_null() && full["verdicts"]["figure"] == "fig3");
        assert_eq!((&p["metrics"], &p["table"]), (&full["metrics"], &full["table"]));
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
            let a = boundary::handle(&mut e, req.as_bytes(), &[]);
            let j = parse(&a.json);
            assert_eq!(j["ok"], false, "{req}: {j}");
            assert!(j["error"]["display"].as_str().unwrap().contains(want), "{req}: {j}");
        }
    }
}
