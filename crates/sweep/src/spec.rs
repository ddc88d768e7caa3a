//! The sweep spec: TOML text → a validated [`Plan`], with every error naming the key path,
//! the file, the line and the column.
//!
//! Location: the spec and the base scenario are [`pmsm_scenario::Document`]s, so every
//! error (a syntax or type error, an unknown key, a later validation error naming a path)
//! is located at the longest prefix of its key path found in the file.

use std::path::Path;

use pmsm_scenario::path::{format_path, get, parse_path, set, Seg};
use pmsm_scenario::{Document, Kind, LocatedError};
use pmsm_sim::{SimConfig, SimError, Simulation};
use serde::Deserialize;
use toml::{Table, Value};

use crate::error::SweepError;
use crate::record::{metric_index, METRICS};
use crate::sample::Dist;

/// A located [`SweepError::Spec`] about `path` of a document.
trait Err {
    fn err(&self, path: &[Seg], message: impl Into<String>) -> SweepError;
}

impl Err for Document {
    fn err(&self, path: &[Seg], message: impl Into<String>) -> SweepError {
        SweepError::Spec(self.error_at(path, message))
    }
}

/// `relative`: plant value = nominal·(1 + x); `absolute`: plant value = x.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// value = nominal·(1 + x), x dimensionless (−0.5 … 0.5 is ±50 %).
    Relative,
    /// value = x, in the parameter's unit.
    Absolute,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum DistKind {
    Uniform,
    Normal,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVary {
    path: Option<String>,
    paths: Option<Vec<String>>,
    name: Option<String>,
    mode: Mode,
    dist: DistKind,
    low: f64,
    high: f64,
    mean: Option<f64>,
    sd: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    path: String,
    values: Vec<Value>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlots {
    scatter_x: Option<String>,
    scatter_y: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    #[serde(default)]
    name: String,
    #[serde(default)]
    description: String,
    base: String,
    runs: u64,
    seed: u64,
    #[serde(default)]
    controllers: Vec<String>,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    vary: Vec<RawVary>,
    #[serde(default)]
    grid: Vec<RawGrid>,
    #[serde(default)]
    pass: Table,
    #[serde(default)]
    plots: RawPlots,
}

/// One uncertain plant parameter.
#[derive(Clone, Debug)]
pub struct Vary {
    /// Column name in `runs.csv` (default: the first path).
    pub name: String,
    /// Paths written with the same draw (e.g. `motor.ld` and `motor.lq`).
    pub paths: Vec<Vec<Seg>>,
    /// Nominal value at each path (from the base scenario with its defaults).
    pub nominal: Vec<f64>,
    /// Relative or absolute.
    pub mode: Mode,
    /// Distribution of the draw x.
    pub dist: Dist,
}

impl Vary {
    /// Writes the plant values for draw `x` into `cfg` (typed: no TOML in between). Every
    /// path was checked to name a plant value of `cfg` when the plan was built
    /// ([`plant_value_mut`]).
    pub fn apply(&self, cfg: &mut SimConfig, x: f64) {
        for (pi, p) in self.paths.iter().enumerate() {
            if let Some(slot) = plant_value_mut(cfg, p) {
                *slot = self.value(pi, x);
            }
        }
    }

    /// The plant value at path `p` for draw `x`.
    pub fn value(&self, p: usize, x: f64) -> f64 {
        let nominal = self.nominal.get(p).copied().unwrap_or(f64::NAN);
        match self.mode {
            Mode::Relative => nominal * (1.0 + x),
            Mode::Absolute => x,
        }
    }
}

/// A validated sweep, ready to run.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Sweep name (free text).
    pub name: String,
    /// Description (free text).
    pub description: String,
    /// Number of Monte Carlo runs N (run indices 0 … N − 1).
    pub runs: u64,
    /// Seed of the draws.
    pub seed: u64,
    /// Uncertain plant parameters, in spec order.
    pub vary: Vec<Vary>,
    /// Grid paths (Cartesian product, last fastest).
    pub grid_paths: Vec<String>,
    /// Per grid point: the value labels (TOML text) of each grid path.
    pub grid_labels: Vec<Vec<String>>,
    /// Controller names, in scenario order (after the `controllers` subset).
    pub controllers: Vec<String>,
    /// Per grid point × controller (index `g·C + c`): the typed scenario (with defaults)
    /// holding only that controller; a run writes its sampled plant values into a copy
    /// ([`Vary::apply`]) and builds it once ([`Simulation::new`]).
    pub(crate) configs: Vec<SimConfig>,
    /// Pass/fail spec: (metric index, upper bound), in metric order.
    pub pass: Vec<(usize, f64)>,
    /// Scatter plot: (parameter index, metric index), if there is a parameter.
    pub scatter: Option<(usize, usize)>,
    /// Hash of everything that determines the results (spec text, base text, runs, seed).
    pub fingerprint: u64,
}

impl Plan {
    /// Number of grid points.
    pub fn n_grid(&self) -> usize {
        self.grid_labels.len()
    }

    /// Summary groups: grid point × controller.
    pub fn n_groups(&self) -> usize {
        self.n_grid() * self.controllers.len()
    }
}

/// FNV-1a, 64 bit (Fowler, Noll, Vo): a stable fingerprint of the inputs of a sweep.
pub(crate) fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Top-level sections of a scenario whose values belong to the plant (may be varied).
const PLANT: [&str; 4] = ["motor", "friction", "load", "initial"];

fn is_plant_path(p: &[Seg]) -> bool {
    match p {
        [Seg::Key(k), ..] if PLANT.contains(&k.as_str()) => true,
        // The inverter's true DC-link voltage (the current loop's belief is
        // `current.current_loop.v_dc`, a controller value).
        [Seg::Key(c), Seg::Key(v)] => c == "current" && v == "v_dc",
        [Seg::Key(e), Seg::Index(_), Seg::Key(a), Seg::Key(f)] => {
            e == "events" && a == "action" && (f == "value" || f == "factor")
        }
        _ => false,
    }
}

/// The real-valued plant parameter of `cfg` at key path `p` (the paths `[[vary]]` accepts:
/// `motor.*`, `friction.*` of the configured law, `load.torque`, `initial.*`,
/// `current.v_dc` of the dq drive, `events[i].action.value|factor`), or `None` if `cfg`
/// has no such real number. The typed counterpart of the key path, so a sweep sample is
/// written into the scenario without going through TOML.
pub fn plant_value_mut<'a>(cfg: &'a mut SimConfig, p: &[Seg]) -> Option<&'a mut f64> {
    use pmsm_sim::{Action, CurrentMode, Friction};
    fn k(s: &Seg) -> Option<&str> {
        match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        }
    }
    match p {
        [a, b] => match (k(a)?, k(b)?) {
            ("motor", f) => {
                let m = &mut cfg.motor;
                Some(match f {
                    "r" => &mut m.r,
                    "ld" => &mut m.ld,
                    "lq" => &mut m.lq,
                    "lambda_af" => &mut m.lambda_af,
                    "j" => &mut m.j,
                    "b" => &mut m.b,
                    _ => return None,
                })
            }
            ("friction", f) => match &mut cfg.friction {
                Friction::None => None,
                Friction::Stribeck(s) => Some(match f {
                    "fc" => &mut s.fc,
                    "fe" => &mut s.fe,
                    "omega_s" => &mut s.omega_s,
                    "eps" => &mut s.eps,
                    _ => return None,
                }),
                Friction::StickSlip(s) => Some(match f {
                    "fc" => &mut s.fc,
                    "fe" => &mut s.fe,
                    "omega_s" => &mut s.omega_s,
                    "window" => &mut s.window,
                    _ => return None,
                }),
            },
            ("load", "torque") => Some(&mut cfg.load.torque),
            ("initial", "theta") => Some(&mut cfg.initial.theta),
            ("initial", "omega") => Some(&mut cfg.initial.omega),
            ("current", "v_dc") => match &mut cfg.current {
                CurrentMode::Dq(d) => Some(&mut d.v_dc),
                CurrentMode::Ideal(_) => None,
            },
            _ => None,
        },
        [Seg::Key(e), Seg::Index(i), Seg::Key(a), Seg::Key(f)]
            if e == "events" && a == "action" =>
        {
            match (&mut cfg.events.get_mut(*i)?.action, f.as_str()) {
                (Action::Set { value, .. }, "value") => Some(value),
                (Action::Scale { factor, .. }, "factor") => Some(factor),
                _ => None,
            }
        }
        _ => None,
    }
}

fn is_grid_path(p: &[Seg]) -> bool {
    match p {
        [Seg::Key(k), ..] if k == "controllers" || k == "reference" => true,
        [Seg::Key(c), Seg::Key(l), ..] => c == "current" && l == "current_loop",
        _ => false,
    }
}

fn key(s: &str) -> Seg {
    Seg::Key(s.to_string())
}

/// Flattens the `[set]` table into (path, value): nested tables are descended, each leaf is
/// one override; a key may itself be a quoted path (`"timing.duration" = 1.0`).
fn flatten_set(
    prefix: &mut Vec<Seg>,
    spec_path: &mut Vec<Seg>,
    t: &Table,
    out: &mut Vec<(Vec<Seg>, Vec<Seg>, Value)>,
    loc: &Document,
) -> Result<(), SweepError> {
    for (k, v) in t {
        spec_path.push(Seg::Key(k.clone()));
        let segs = parse_path(k).ok_or_else(|| {
            loc.err(spec_path, format!("`{k}` is not a key path (expected e.g. `timing.duration`)"))
        })?;
        let n = segs.len();
        prefix.extend(segs);
        match v {
            Value::Table(inner) => flatten_set(prefix, spec_path, inner, out, loc)?,
            leaf => out.push((prefix.clone(), spec_path.clone(), leaf.clone())),
        }
        prefix.truncate(prefix.len() - n);
        spec_path.pop();
    }
    Ok(())
}

/// The most runs a spec's `runs` may ask for; the command line can ask for more with an
/// explicit confirmation. The summary keeps every row's metrics in memory (about 200 bytes
/// per row and controller).
pub const MAX_RUNS: u64 = 1_000_000;

/// Reads and validates a sweep spec.
///
/// * `spec_name` names the spec in messages; `spec_path` (if the spec is a file) is where a
///   `base` given as a path is resolved from; a `base` that is not a path (no `/`, not
///   ending in `.toml`) is a built-in scenario ([`pmsm_scenario::builtin()`]);
/// * `runs`, `seed` override the spec's values (command-line options).
pub fn load(
    spec_source: &str,
    spec_name: &str,
    spec_path: Option<&Path>,
    runs: Option<u64>,
    seed: Option<u64>,
) -> Result<Plan, SweepError> {
    if spec_source.trim().is_empty() {
        return Err(SweepError::Spec(LocatedError::whole(
            spec_name,
            "the sweep spec is empty; expected at least `base`, `runs` and `seed` (see `fig3-robust`)",
        )));
    }
    let loc = Document::parse(spec_name, spec_source)?;
    let raw: RawSpec = loc.deserialize()?;
    if runs.is_none() && raw.runs > MAX_RUNS {
        let m = format!(
            "must be an integer in [1, {MAX_RUNS}], got {} (more: `--runs N --many-runs`)",
            raw.runs
        );
        return Err(loc.err(&[key("runs")], &m));
    }
    let runs = runs.unwrap_or(raw.runs);
    let seed = seed.unwrap_or(raw.seed);
    if runs == 0 {
        return Err(loc.err(&[key("runs")], "must be an integer >= 1, got 0"));
    }

    let base = load_base(&loc, &raw, spec_path)?;
    let selected = select_controllers(&loc, &raw.controllers, &base.cfg)?;
    let controllers: Vec<String> = selected
        .iter()
        .filter_map(|&c| base.cfg.controllers.get(c).map(|c| c.name.clone()))
        .collect();
    let mut vary: Vec<Vary> = Vec::new();
    for (k, v) in raw.vary.iter().enumerate() {
        let parsed = parse_vary(&loc, k, v, &base, &vary)?;
        vary.push(parsed);
    }
    let (grid_paths, grid_segs) = parse_grid(&loc, &raw.grid)?;
    if let Some((k, v)) = vary.iter().enumerate().find(|(_, v)| grid_paths.contains(&v.name)) {
        let at = [key("vary"), Seg::Index(k), key("name")];
        return Err(loc.err(&at, format!("`{}` is already a [[grid]] column of runs.csv", v.name)));
    }
    let (grid_labels, configs) =
        expand_grid(&loc, &raw.grid, &grid_segs, &base.nominal, &selected)?;
    check_extremes(&loc, &vary, &configs)?;
    let pass = parse_pass(&loc, &raw.pass)?;
    let scatter = parse_plots(&loc, &raw.plots, &vary)?;
    let base_text = base.text;

    let fingerprint = fnv1a(&[
        spec_source.as_bytes(),
        base_text.as_bytes(),
        &runs.to_le_bytes(),
        &seed.to_le_bytes(),
    ]);
    Ok(Plan {
        name: if raw.name.is_empty() { spec_name.to_string() } else { raw.name },
        description: raw.description,
        runs,
        seed,
        vary,
        grid_paths,
        grid_labels,
        controllers,
        configs,
        pass,
        scatter,
        fingerprint,
    })
}

/// The base scenario after the spec's `[set]` overrides, validated, and its nominal document
/// (every field explicit, so relative variations have a nominal value even where the base
/// file relies on a default).
struct Base {
    /// The base scenario's text (for the fingerprint).
    text: String,
    /// Its configuration.
    cfg: SimConfig,
    /// Its nominal document.
    nominal: Table,
}

/// Reads the base scenario (a built-in name, or a path relative to the spec file), applies
/// `[set]` and validates it.
fn load_base(loc: &Document, raw: &RawSpec, spec_path: Option<&Path>) -> Result<Base, SweepError> {
    let base_key = [key("base")];
    let source = pmsm_scenario::open(Kind::Scenario, &raw.base, spec_path.and_then(Path::parent))
        .map_err(|m| loc.err(&base_key, format!("base scenario: {m}")))?;
    let base_text = source.text;
    let mut base = Document::parse(&source.name, &base_text)?;
    let mut sets = Vec::new();
    flatten_set(&mut Vec::new(), &mut vec![key("set")], &raw.set, &mut sets, loc)?;
    for (p, sp, v) in &sets {
        base.set(p, v.clone()).map_err(|m| loc.err(sp, m))?;
    }
    // A base error is located in the base file, or at the `[set]` key that wrote it.
    let locate_base = |e: LocatedError| -> SweepError {
        let path = parse_path(&e.path).unwrap_or_default();
        match sets.iter().rev().find(|(p, _, _)| path.starts_with(p) || p.starts_with(&path)) {
            Some((_, sp, _)) => {
                loc.err(sp, format!("in the base scenario: `{}`: {}", e.path, e.message))
            }
            None => SweepError::Spec(e),
        }
    };
    let cfg: SimConfig = base.deserialize().map_err(locate_base)?;
    Simulation::new(cfg.clone()).map_err(|e| locate_base(base.sim_error(&e)))?;
    if cfg.controllers.is_empty() {
        return Err(base.err(&[], "the base scenario has no [[controllers]]"));
    }
    let nominal = Table::try_from(&cfg)
        .map_err(|e| base.err(&[], format!("cannot re-serialise the scenario: {e}")))?;

    Ok(Base { text: base_text, cfg, nominal })
}

/// The controllers to run, as indices into the base scenario's list (grid paths such as
/// `controllers[3].k` use the base scenario's indices, whatever the subset); all of them if
/// the spec names none.
fn select_controllers(
    loc: &Document,
    names: &[String],
    cfg: &SimConfig,
) -> Result<Vec<usize>, SweepError> {
    let mut selected: Vec<usize> = Vec::new();
    if names.is_empty() {
        selected.extend(0..cfg.controllers.len());
    }
    for (i, name) in names.iter().enumerate() {
        let at = [key("controllers"), Seg::Index(i)];
        let c = cfg.controllers.iter().position(|c| c.name == *name).ok_or_else(|| {
            let names: Vec<&str> = cfg.controllers.iter().map(|c| c.name.as_str()).collect();
            loc.err(
                &at,
                format!(
                    "no controller `{name}` in the base scenario; it has: {}",
                    names.join(", ")
                ),
            )
        })?;
        if selected.contains(&c) {
            return Err(loc.err(&at, format!("`{name}` is listed twice")));
        }
        selected.push(c);
    }
    Ok(selected)
}

/// One `[[vary]]` entry (index `k`), checked against the base scenario (its nominal
/// document and its typed configuration) and the entries before it (`earlier`).
fn parse_vary(
    loc: &Document,
    k: usize,
    v: &RawVary,
    base: &Base,
    earlier: &[Vary],
) -> Result<Vary, SweepError> {
    let nominal = &base.nominal;
    let at = |f: &str| vec![key("vary"), Seg::Index(k), key(f)];
    let texts: Vec<(String, Vec<Seg>)> = match (&v.path, &v.paths) {
        (Some(p), None) => vec![(p.clone(), at("path"))],
        (None, Some(ps)) if !ps.is_empty() => ps
            .iter()
            .enumerate()
            .map(|(j, p)| {
                (p.clone(), vec![key("vary"), Seg::Index(k), key("paths"), Seg::Index(j)])
            })
            .collect(),
        _ => {
            return Err(loc.err(
                &[key("vary"), Seg::Index(k)],
                "give exactly one of `path` (a key path) or `paths` (a non-empty list)",
            ))
        }
    };
    let mut paths = Vec::new();
    let mut nominals = Vec::new();
    for (text, sp) in &texts {
        let p = parse_path(text).ok_or_else(|| {
            loc.err(sp, format!("`{text}` is not a key path (expected e.g. `motor.j`)"))
        })?;
        if !is_plant_path(&p) {
            return Err(loc.err(sp, format!(
                "`{text}` is not a plant parameter: the controllers keep their nominal models, only the plant varies \
                 (motor.*, friction.*, load.*, initial.*, events[i].action.value|factor, current.v_dc); sweep controller gains with [[grid]]"
            )));
        }
        let nominal_v = match get(nominal, &p) {
            Some(Value::Float(x)) => *x,
            Some(other) => {
                return Err(loc.err(
                    sp,
                    format!(
                        "`{text}` is a {} in the scenario, not a real number",
                        other.type_str()
                    ),
                ))
            }
            None => {
                return Err(loc.err(
                    sp,
                    format!("`{text}` is not a value of the base scenario (with its defaults)"),
                ))
            }
        };
        if plant_value_mut(&mut base.cfg.clone(), &p).is_none() {
            return Err(loc.err(sp, format!("`{text}` is not a plant value a sweep can set")));
        }
        if v.mode == Mode::Relative && nominal_v == 0.0 {
            return Err(loc.err(&at("mode"), format!("`{text}` is 0 in the base scenario, so a relative variation is always 0; use mode = \"absolute\"")));
        }
        if earlier.iter().any(|o| o.paths.contains(&p)) || paths.contains(&p) {
            return Err(loc.err(sp, format!("`{text}` is varied twice")));
        }
        paths.push(p);
        nominals.push(nominal_v);
    }
    for (f, x) in [("low", v.low), ("high", v.high)] {
        if !x.is_finite() {
            return Err(loc.err(&at(f), format!("must be a finite number, got {x}")));
        }
    }
    if !(v.low <= v.high) {
        return Err(loc.err(&at("high"), format!("must be >= low = {}, got {}", v.low, v.high)));
    }
    let dist = match v.dist {
        DistKind::Uniform => {
            for (f, x) in [("mean", v.mean), ("sd", v.sd)] {
                if x.is_some() {
                    return Err(loc.err(&at(f), "applies to dist = \"normal\" only"));
                }
            }
            Dist::Uniform { low: v.low, high: v.high }
        }
        DistKind::Normal => {
            let mean = v.mean.ok_or_else(|| {
                loc.err(&[key("vary"), Seg::Index(k)], "dist = \"normal\" needs `mean` and `sd`")
            })?;
            let sd = v.sd.ok_or_else(|| {
                loc.err(&[key("vary"), Seg::Index(k)], "dist = \"normal\" needs `mean` and `sd`")
            })?;
            if !mean.is_finite() {
                return Err(loc.err(&at("mean"), format!("must be a finite number, got {mean}")));
            }
            if !(sd > 0.0 && sd.is_finite()) {
                return Err(loc.err(&at("sd"), format!("must be > 0 and finite, got {sd}")));
            }
            Dist::Normal { mean, sd, low: v.low, high: v.high }
        }
    };
    let name =
        v.name.clone().unwrap_or_else(|| texts.first().map(|t| t.0.clone()).unwrap_or_default());
    if earlier.iter().any(|o| o.name == name) {
        return Err(loc.err(&at("name"), format!("column name `{name}` is used twice")));
    }
    if name.trim().is_empty() {
        return Err(
            loc.err(&at("name"), "must not be empty: it is the column's header in runs.csv")
        );
    }
    if crate::record::FIXED.contains(&name.as_str()) || METRICS.contains(&name.as_str()) {
        return Err(loc.err(
            &at("name"),
            format!("`{name}` is already a column of runs.csv; choose another column name"),
        ));
    }
    Ok(Vary { name, paths, nominal: nominals, mode: v.mode, dist })
}

/// The `[[grid]]` paths: their text form and parsed form, in spec order.
fn parse_grid(
    loc: &Document,
    grid: &[RawGrid],
) -> Result<(Vec<String>, Vec<Vec<Seg>>), SweepError> {
    let mut grid_paths = Vec::new();
    let mut grid_segs = Vec::new();
    for (j, g) in grid.iter().enumerate() {
        let sp = vec![key("grid"), Seg::Index(j), key("path")];
        let p = parse_path(&g.path).ok_or_else(|| {
            loc.err(
                &sp,
                format!("`{}` is not a key path (expected e.g. `controllers[0].k`)", g.path),
            )
        })?;
        if !is_grid_path(&p) {
            return Err(loc.err(&sp, format!(
                "`{}` is not a controller gain or the reference (controllers[i].*, reference.*, current.current_loop.*); \
                 vary plant parameters with [[vary]]",
                g.path
            )));
        }
        if g.values.is_empty() {
            return Err(loc.err(
                &[key("grid"), Seg::Index(j), key("values")],
                "must list at least one value",
            ));
        }
        if grid_segs.contains(&p) {
            return Err(loc.err(&sp, format!("`{}` is a grid path twice", g.path)));
        }
        grid_paths.push(format_path(&p));
        grid_segs.push(p);
    }
    Ok((grid_paths, grid_segs))
}

/// Every grid point (mixed radix, last grid fastest): its labels and, per selected
/// controller, the scenario to run; each point must be a valid scenario.
#[allow(clippy::type_complexity)]
fn expand_grid(
    loc: &Document,
    grid: &[RawGrid],
    grid_segs: &[Vec<Seg>],
    nominal: &Table,
    selected: &[usize],
) -> Result<(Vec<Vec<String>>, Vec<SimConfig>), SweepError> {
    let n_grid: usize = grid
        .iter()
        .map(|g| g.values.len())
        .try_fold(1usize, |a, n| a.checked_mul(n))
        .unwrap_or(usize::MAX);
    if n_grid > 100_000 {
        return Err(loc.err(&[key("grid")], format!("{n_grid} grid points; at most 100000")));
    }
    let mut grid_labels = Vec::with_capacity(n_grid);
    let mut configs = Vec::with_capacity(n_grid * selected.len());
    for gi in 0..n_grid {
        // Mixed radix, last grid fastest.
        let mut rem = gi;
        let mut choice = vec![0usize; grid.len()];
        for (j, g) in grid.iter().enumerate().rev() {
            if let Some(c) = choice.get_mut(j) {
                *c = rem % g.values.len();
            }
            rem /= g.values.len();
        }
        let mut doc = nominal.clone();
        let mut labels = Vec::new();
        for (j, g) in grid.iter().enumerate() {
            let vi = choice.get(j).copied().unwrap_or(0);
            let vp = vec![key("grid"), Seg::Index(j), key("values"), Seg::Index(vi)];
            let value = g.values.get(vi).cloned().unwrap_or(Value::Boolean(false));
            labels.push(value.to_string());
            if let Some(p) = grid_segs.get(j) {
                set(&mut doc, p, value).map_err(|m| loc.err(&vp, m))?;
            }
        }
        // Each grid point must be a valid scenario; an error is blamed on the grid value
        // whose path leads to it.
        let blame = |path: &str, message: String| -> SweepError {
            let ep = parse_path(path).unwrap_or_default();
            let j = grid_segs.iter().rposition(|p| ep.starts_with(p) || p.starts_with(&ep));
            match j {
                Some(j) => {
                    let vi = choice.get(j).copied().unwrap_or(0);
                    loc.err(
                        &[key("grid"), Seg::Index(j), key("values"), Seg::Index(vi)],
                        format!("gives an invalid scenario: `{path}`: {message}"),
                    )
                }
                None => loc
                    .err(&[key("grid")], format!("gives an invalid scenario: `{path}`: {message}")),
            }
        };
        let cfg_g: SimConfig = match serde_path_to_error::deserialize(Value::Table(doc)) {
            Ok(c) => c,
            Err(e) => {
                let path = e.path().to_string();
                return Err(blame(&path, e.into_inner().message().trim_end().to_string()));
            }
        };
        if let Some((path, message)) =
            Simulation::new(cfg_g.clone()).err().as_ref().and_then(SimError::invalid_value)
        {
            return Err(blame(path, message));
        }
        for &c in selected {
            let mut one = cfg_g.clone();
            one.controllers = cfg_g.controllers.get(c).cloned().into_iter().collect();
            configs.push(one);
        }
        grid_labels.push(labels);
    }

    Ok((grid_labels, configs))
}

/// The extremes of each parameter must give a valid plant (others nominal), and so must
/// all parameters at their low ends together and at their high ends together.
fn check_extremes(loc: &Document, vary: &[Vary], configs: &[SimConfig]) -> Result<(), SweepError> {
    let check_at = |which: &[(usize, bool)]| -> Result<(), (usize, bool, String)> {
        let mut c = configs.first().cloned().unwrap_or_default();
        for &(k, hi) in which {
            if let Some(v) = vary.get(k) {
                let (lo_x, hi_x) = v.dist.bounds();
                v.apply(&mut c, if hi { hi_x } else { lo_x });
            }
        }
        let first = which.first().map_or((0, false), |&(k, h)| (k, h));
        match Simulation::new(c).err().as_ref().and_then(SimError::invalid_value) {
            Some((path, message)) => {
                let ep = parse_path(path).unwrap_or_default();
                let k = which.iter().find(|(k, _)| {
                    vary.get(*k).is_some_and(|v| {
                        v.paths.iter().any(|p| ep.starts_with(p) || p.starts_with(&ep))
                    })
                });
                let (k, h) = k.copied().unwrap_or(first);
                Err((k, h, format!("`{path}`: {message}")))
            }
            None => Ok(()),
        }
    };
    let mut cases: Vec<Vec<(usize, bool)>> = Vec::new();
    for k in 0..vary.len() {
        cases.push(vec![(k, false)]);
        cases.push(vec![(k, true)]);
    }
    cases.push((0..vary.len()).map(|k| (k, false)).collect());
    cases.push((0..vary.len()).map(|k| (k, true)).collect());
    for case in cases.iter().filter(|c| !c.is_empty()) {
        if let Err((k, hi, m)) = check_at(case) {
            let f = if hi { "high" } else { "low" };
            let together = if case.len() > 1 { " (with every parameter at that end)" } else { "" };
            return Err(loc.err(
                &[key("vary"), Seg::Index(k), key(f)],
                format!("this end of the range gives an invalid plant{together}: {m}"),
            ));
        }
    }

    Ok(())
}

/// The `[pass]` bounds as (metric index, upper bound), in metric order.
fn parse_pass(loc: &Document, pass_table: &Table) -> Result<Vec<(usize, f64)>, SweepError> {
    let mut pass = Vec::new();
    for (name, v) in pass_table {
        let sp = [key("pass"), key(name)];
        let m = metric_index(name).ok_or_else(|| {
            loc.err(&sp, format!("unknown metric `{name}`; expected one of {}", METRICS.join(", ")))
        })?;
        let x = match v {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            other => {
                return Err(loc.err(
                    &sp,
                    format!("must be a number (upper bound), got a {}", other.type_str()),
                ))
            }
        };
        if !(x >= 0.0 && x.is_finite()) {
            return Err(loc.err(&sp, format!("must be a finite bound >= 0, got {x}")));
        }
        pass.push((m, x));
    }
    pass.sort_by_key(|&(m, _)| m);

    Ok(pass)
}

/// The scatter plot's axes: (varied parameter index, metric index), `None` without a
/// varied parameter.
fn parse_plots(
    loc: &Document,
    plots: &RawPlots,
    vary: &[Vary],
) -> Result<Option<(usize, usize)>, SweepError> {
    let scatter_y = match &plots.scatter_y {
        Some(n) => metric_index(n).ok_or_else(|| {
            loc.err(
                &[key("plots"), key("scatter_y")],
                format!("unknown metric `{n}`; expected one of {}", METRICS.join(", ")),
            )
        })?,
        None => 0,
    };
    let scatter_x = match &plots.scatter_x {
        Some(n) => Some(vary.iter().position(|v| v.name == *n).ok_or_else(|| {
            let names: Vec<&str> = vary.iter().map(|v| v.name.as_str()).collect();
            loc.err(
                &[key("plots"), key("scatter_x")],
                format!("`{n}` is not a varied parameter; expected one of: {}", names.join(", ")),
            )
        })?),
        None => (!vary.is_empty()).then_some(0),
    };

    Ok(scatter_x.map(|x| (x, scatter_y)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(spec: &str) -> Result<Plan, SweepError> {
        load(spec, "t.toml", None, None, None)
    }

    fn spec_error(spec: &str) -> LocatedError {
        match plan(spec) {
            Err(SweepError::Spec(l)) => l,
            other => panic!("expected a spec error, got {other:?}"),
        }
    }

    const HEAD: &str = "base = \"fig3\"\nruns = 3\nseed = 1\n";

    #[test]
    fn a_minimal_spec_runs_every_controller_of_the_base() {
        let p = plan(HEAD).unwrap();
        assert_eq!((p.runs, p.seed, p.name.as_str()), (3, 1, "t.toml"));
        assert_eq!(p.controllers, ["P-PI", "CVSC", "two-phase", "adaptive"]);
        assert_eq!((p.n_grid(), p.configs.len()), (1, 4));
        assert!(p.vary.is_empty() && p.scatter.is_none() && p.pass.is_empty());
    }

    #[test]
    fn controllers_are_selected_by_name_and_checked() {
        let p = plan(&format!("{HEAD}controllers = [\"adaptive\", \"CVSC\"]\n")).unwrap();
        assert_eq!(p.controllers, ["adaptive", "CVSC"]);
        let e = spec_error(&format!("{HEAD}controllers = [\"adaptive\", \"PID\"]\n"));
        assert_eq!(e.path, "controllers[1]");
        assert!(e.message.contains("P-PI, CVSC, two-phase, adaptive"), "{e}");
        let e = spec_error(&format!("{HEAD}controllers = [\"CVSC\", \"CVSC\"]\n"));
        assert!(e.message.contains("listed twice"), "{e}");
    }

    #[test]
    fn a_relative_vary_takes_its_nominal_from_the_base_with_defaults() {
        let spec = format!(
            "{HEAD}[[vary]]\npath = \"motor.j\"\nmode = \"relative\"\ndist = \"uniform\"\nlow = -0.5\nhigh = 0.5\n"
        );
        let p = plan(&spec).unwrap();
        let v = &p.vary[0];
        let j = pmsm_sim::MotorParams::table1().j;
        assert_eq!((v.name.as_str(), v.nominal.as_slice()), ("motor.j", &[j][..]));
        // value = nominal·(1 + x) at both ends.
        assert_eq!((v.value(0, -0.5), v.value(0, 0.5)), (0.5 * j, 1.5 * j));
        assert_eq!(p.scatter, Some((0, 0)), "defaults: the first parameter against IAE");
    }

    #[test]
    fn vary_errors_name_the_field() {
        let vary = |body: &str| {
            let dist = if body.contains("dist") { "" } else { "dist = \"uniform\"\n" };
            format!("{HEAD}[[vary]]\nmode = \"absolute\"\n{dist}{body}")
        };
        let cases = [
            (
                "path = \"controllers[0].k\"\nlow = 0.0\nhigh = 1.0\n",
                "vary[0].path",
                "not a plant parameter",
            ),
            ("path = \"motor.j\"\nlow = 1.0\nhigh = 0.5\n", "vary[0].high", "must be >= low"),
            (
                "path = \"motor.j\"\npaths = [\"motor.b\"]\nlow = 0.0\nhigh = 1.0\n",
                "vary[0]",
                "exactly one of",
            ),
            (
                "path = \"motor.j\"\ndist = \"normal\"\nlow = 0.0\nhigh = 1.0\n",
                "vary[0]",
                "needs `mean` and `sd`",
            ),
            (
                "path = \"motor.j\"\nlow = 0.0\nhigh = 1.0\nmean = 0.1\n",
                "vary[0].mean",
                "normal\" only",
            ),
        ];
        for (body, path, needle) in cases {
            let e = spec_error(&vary(body));
            assert_eq!(e.path, path, "{e}");
            assert!(e.message.contains(needle), "{e}");
        }
        // The same parameter twice, across entries.
        let twice = format!(
            "{HEAD}{v}{v}",
            v = "[[vary]]\npath = \"motor.j\"\nmode = \"relative\"\ndist = \"uniform\"\nlow = 0.0\nhigh = 0.1\n"
        );
        assert!(spec_error(&twice).message.contains("varied twice"));
    }

    #[test]
    fn the_grid_is_a_cartesian_product_last_fastest() {
        let spec = format!(
            "{HEAD}controllers = [\"adaptive\"]\n[[grid]]\npath = \"controllers[3].k\"\nvalues = [1.0, 2.0]\n\
             [[grid]]\npath = \"controllers[3].c\"\nvalues = [50.0, 100.0, 200.0]\n"
        );
        let p = plan(&spec).unwrap();
        assert_eq!(p.grid_paths, ["controllers[3].k", "controllers[3].c"]);
        let labels: Vec<String> = p.grid_labels.iter().map(|l| l.join(" ")).collect();
        assert_eq!(
            labels,
            ["1.0 50.0", "1.0 100.0", "1.0 200.0", "2.0 50.0", "2.0 100.0", "2.0 200.0"]
        );
        assert_eq!(p.configs.len(), 6, "one scenario per grid point and selected controller");
        // Each scenario holds only the selected controller, with that point's gains.
        let [c] = p.configs[4].controllers.as_slice() else { panic!("one controller") };
        let pmsm_sim::ControllerLaw::SlidingMode(smc) = &c.law else { panic!("{c:?}") };
        assert_eq!((c.name.as_str(), smc.k, smc.c), ("adaptive", 2.0, 100.0));
        let e = spec_error(&format!("{HEAD}[[grid]]\npath = \"motor.j\"\nvalues = [1.0]\n"));
        assert_eq!(e.path, "grid[0].path");
    }

    /// Every real-valued plant leaf of a scenario's document (with defaults) is a typed
    /// field, and writing it there gives the scenario the TOML route gives (the document
    /// with the value set, deserialised): the independent expectation.
    #[test]
    fn every_plant_value_is_a_typed_field_equal_to_the_toml_route() {
        fn leaves(t: &Table, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
            for (k, v) in t {
                prefix.push(key(k));
                match v {
                    Value::Table(inner) => leaves(inner, prefix, out),
                    Value::Array(a) => {
                        for (i, x) in a.iter().enumerate() {
                            if let Value::Table(inner) = x {
                                prefix.push(Seg::Index(i));
                                leaves(inner, prefix, out);
                                prefix.pop();
                            }
                        }
                    }
                    Value::Float(_) if is_plant_path(prefix) => out.push(prefix.clone()),
                    _ => {}
                }
                prefix.pop();
            }
        }
        let stribeck = "[friction]\nkind = \"stribeck\"\n";
        let mut cfgs: Vec<SimConfig> = ["fig3", "fig3-drive"]
            .iter()
            .map(|n| {
                toml::from_str(pmsm_scenario::builtin(Kind::Scenario, n).unwrap().text).unwrap()
            })
            .collect();
        cfgs.push(toml::from_str(stribeck).unwrap());
        let mut seen = 0;
        for cfg in &cfgs {
            let table = Table::try_from(cfg).unwrap();
            let mut paths = Vec::new();
            leaves(&table, &mut Vec::new(), &mut paths);
            for p in &paths {
                let x = 0.123_456_789_012_345_67;
                let mut doc = table.clone();
                set(&mut doc, p, Value::Float(x)).unwrap();
                let via_toml: SimConfig = SimConfig::deserialize(Value::Table(doc)).unwrap();
                let mut typed = cfg.clone();
                *plant_value_mut(&mut typed, p).unwrap_or_else(|| panic!("{}", format_path(p))) = x;
                assert_eq!(typed, via_toml, "{}", format_path(p));
                seen += 1;
            }
        }
        // motor (6 reals) ×3, stick-slip and Stribeck (4 each), load, initial (2) ×3,
        // v_dc, and the events' values and factors.
        assert!(seen >= 3 * 6 + 8 + 3 * 3 + 1 + 2, "{seen}");
        assert!(plant_value_mut(&mut cfgs[0].clone(), &parse_path("motor.pole_pairs").unwrap())
            .is_none());
        assert!(
            plant_value_mut(&mut cfgs[0].clone(), &parse_path("current.v_dc").unwrap()).is_none()
        );
    }

    #[test]
    fn pass_bounds_and_plots_are_checked() {
        let p = plan(&format!("{HEAD}[pass]\niae = 0.5\nsettling_time = 1\n")).unwrap();
        let names: Vec<(&str, f64)> = p.pass.iter().map(|&(m, x)| (METRICS[m], x)).collect();
        assert!(names.contains(&("iae", 0.5)) && names.contains(&("settling_time", 1.0)));
        assert_eq!(spec_error(&format!("{HEAD}[pass]\nnope = 1.0\n")).path, "pass.nope");
        assert_eq!(spec_error(&format!("{HEAD}[pass]\niae = -1.0\n")).path, "pass.iae");
        let e = spec_error(&format!("{HEAD}[plots]\nscatter_x = \"motor.j\"\n"));
        assert_eq!(e.path, "plots.scatter_x", "no varied parameter of that name");
    }
}
