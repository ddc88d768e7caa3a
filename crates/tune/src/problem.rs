//! The tuning problem: the spec checked against its base scenario (every error located),
//! the map from the optimiser's unit cube to gains, the plant samples, and the evaluation
//! of gain sets (in parallel over candidates × samples).

use std::path::Path;
use std::time::Duration;

use pmsm_sim::rng::Rng;
use pmsm_sim::{
    ControllerConfig, ControllerLaw, MetricsSink, SimConfig, SimError, Simulation, Trace,
};
use rayon::prelude::*;

use crate::de::DeSettings;
use pmsm_scenario::{format_path, parse_path, Document, Kind, Number, Seg};
use toml::Value;

use crate::error::TuneError;
use crate::objective::{cost, Cost, Outcome, PeakCurrent};
use crate::spec::{Aggregate, Spec};
use crate::TuneOptions;

/// One tuned value, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Gain {
    /// Key path in the scenario.
    pub path: Vec<Seg>,
    /// The path as text (`controllers[3].k`), used as the column name in outputs.
    pub label: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Logarithmic search.
    pub log: bool,
    /// The scenario holds an integer here: values are rounded.
    pub int: bool,
    /// Start value.
    pub start: f64,
}

impl Gain {
    /// The gain at unit-cube coordinate `u ∈ [0, 1]`: `min + u(max − min)`, or
    /// `min·(max/min)^u` on a log scale; clamped into `[min, max]` (rounded for integers).
    /// The start's own coordinate maps back to the start value exactly (not through a
    /// rounding `exp(ln(..))`), so evaluation 0 is the scenario as written.
    pub fn from_unit(&self, u: f64) -> f64 {
        if u.to_bits() == self.to_unit(self.start).to_bits() {
            return self.start;
        }
        let u = u.clamp(0.0, 1.0);
        let x = if self.log {
            self.min * (self.max / self.min).powf(u)
        } else {
            self.min + u * (self.max - self.min)
        };
        let x = x.clamp(self.min, self.max);
        if self.int {
            x.round().clamp(self.min.ceil(), self.max.floor())
        } else {
            x
        }
    }

    /// The inverse of [`Gain::from_unit`] (for the start point).
    pub fn to_unit(&self, x: f64) -> f64 {
        let u = if self.log {
            (x / self.min).ln() / (self.max / self.min).ln()
        } else {
            (x - self.min) / (self.max - self.min)
        };
        u.clamp(0.0, 1.0)
    }
}

/// What one candidate scored.
#[derive(Clone, Debug, PartialEq)]
pub struct Scored {
    /// Aggregated objective (mean or max over the samples).
    pub objective: f64,
    /// Per-sample cost terms.
    pub costs: Vec<Cost>,
    /// Samples that diverged or were rejected.
    pub failed: usize,
}

/// The checked problem.
#[derive(Debug)]
pub struct Problem {
    /// The spec as read.
    pub spec: Spec,
    /// The spec document (for messages).
    pub spec_src: Document,
    /// The base scenario document: every evaluated scenario is this text with values
    /// written in, comments kept.
    pub base: Document,
    /// Base scenario configuration (as read, start gains).
    pub base_config: SimConfig,
    /// Index of the tuned controller in the scenario.
    pub controller: usize,
    /// The tuned values.
    pub gains: Vec<Gain>,
    /// Per plant sample, the values written over the base (path, value, integer).
    pub samples: Vec<Vec<(Vec<Seg>, f64, bool)>>,
    /// Optimiser settings, budget included.
    pub settings: DeSettings,
    /// Aggregation over samples.
    pub aggregate: Aggregate,
    /// The typed scenario of every plant sample (index n) and of the nominal plant (last),
    /// with the start gains: read once, by [`Problem::load`], through the scenario text
    /// exactly as `tuned.toml` holds it. A run copies one and puts the candidate's
    /// controller in ([`Problem::candidate`]).
    plants: Vec<SimConfig>,
    /// Some plant sample writes a value of the tuned controller itself: a run then reads
    /// its scenario from the document with both the gains and the sample written.
    sample_in_controller: bool,
    /// The tuned controller with the start gains, typed: every gain has a real-valued
    /// field in it ([`gain_value_mut`]; not an integer), so a candidate is this with its
    /// gains written in. `None` otherwise: candidates are read through the scenario text.
    typed: Option<ControllerConfig>,
}

fn seg_path(s: &str) -> Vec<Seg> {
    parse_path(s).unwrap_or_default()
}

/// A simulator validation error, located in the scenario document.
fn sim_invalid(doc: &Document, e: &SimError, context: &str) -> TuneError {
    let mut located = doc.sim_error(e);
    located.message.push_str(context);
    located.into()
}

/// A tuned or sampled value as TOML: an integer (rounded) where the scenario has one.
fn number_value(x: f64, int: bool) -> Value {
    if int {
        Value::Integer(x.round() as i64)
    } else {
        Value::Float(x)
    }
}

/// A scenario document read as a scenario, through its text (types only;
/// [`pmsm_sim::Simulation::new`] validates): what is evaluated is exactly the text that
/// `tuned.toml` holds.
pub fn scenario_config(doc: &Document) -> Result<SimConfig, String> {
    toml::from_str(&doc.to_toml()).map_err(|e| e.message().trim_end().to_string())
}

/// The real-valued gain of controller law `law` at key path `p` (below
/// `controllers[i].`: `c`, `k`, `switching.gamma`, `model.j`, `limit.max`, …), or `None`
/// if the law has no such real number (an integer, a flag, a table the scenario does not
/// have). The typed counterpart of the key path, as `pmsm_sweep::spec::plant_value_mut` is
/// for plant values: a candidate's gains are written into its typed controller with no
/// TOML in between. An optional gain the law does not set yet (`switching.e_hat_max`) is
/// set, as writing it into the scenario text would.
pub fn gain_value_mut<'a>(law: &'a mut ControllerLaw, p: &[Seg]) -> Option<&'a mut f64> {
    use pmsm_control::{AccelFeedforward, InputBounds, NominalModel, OutputLimit, Switching};
    fn k(s: &Seg) -> Option<&str> {
        match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        }
    }
    let keys: Vec<&str> = p.iter().map(k).collect::<Option<_>>()?;
    fn model<'a>(m: &'a mut NominalModel<f64>, f: &str) -> Option<&'a mut f64> {
        Some(match f {
            "j" => &mut m.j,
            "b" => &mut m.b,
            "kt" => &mut m.kt,
            "tl" => &mut m.tl,
            _ => return None,
        })
    }
    fn bounds<'a>(b: &'a mut InputBounds<f64>, f: &str) -> Option<&'a mut f64> {
        Some(match f {
            "angle" => &mut b.angle,
            "speed" => &mut b.speed,
            "accel" => &mut b.accel,
            "current" => &mut b.current,
            _ => return None,
        })
    }
    /// The fields every law has (`limit.max`, `bounds.*`) and the acceleration
    /// feed-forward of the cascade and the PID (`ff`), if the law sets it.
    fn shared<'a>(
        limit: &'a mut OutputLimit<f64>,
        b: &'a mut InputBounds<f64>,
        ff: Option<&'a mut AccelFeedforward<f64>>,
        keys: &[&str],
    ) -> Option<&'a mut f64> {
        match keys {
            ["limit", "max"] => Some(&mut limit.max),
            ["bounds", f] => bounds(b, f),
            ["accel_feedforward", "j"] => ff.map(|a| &mut a.j),
            ["accel_feedforward", "kt"] => ff.map(|a| &mut a.kt),
            _ => None,
        }
    }
    match (law, keys.as_slice()) {
        (ControllerLaw::SlidingMode(c), keys) => match keys {
            ["c"] => Some(&mut c.c),
            ["k"] => Some(&mut c.k),
            ["model", f] => model(&mut c.model, f),
            ["switching", f] => match (&mut c.switching, *f) {
                (
                    Switching::Sign { q }
                    | Switching::Saturation { q, .. }
                    | Switching::PowerRate { q, .. }
                    | Switching::Implicit { q },
                    "q",
                ) => Some(q),
                (Switching::Saturation { phi, .. }, "phi") => Some(phi),
                (Switching::PowerRate { alpha, .. }, "alpha") => Some(alpha),
                (Switching::Adaptive(a), f) => match f {
                    "gamma" => Some(&mut a.gamma),
                    "e_hat0" => Some(&mut a.e_hat0),
                    "dead_zone" => Some(a.dead_zone.get_or_insert(0.0)),
                    "leakage" => Some(a.leakage.get_or_insert(0.0)),
                    "e_hat_min" => Some(a.e_hat_min.get_or_insert(0.0)),
                    "e_hat_max" => Some(a.e_hat_max.get_or_insert(0.0)),
                    _ => None,
                },
                _ => None,
            },
            keys => shared(&mut c.limit, &mut c.bounds, None, keys),
        },
        (ControllerLaw::SuperTwisting(c), keys) => match keys {
            ["c"] => Some(&mut c.c),
            ["k1"] => Some(&mut c.k1),
            ["k2"] => Some(&mut c.k2),
            ["model", f] => model(&mut c.model, f),
            keys => shared(&mut c.limit, &mut c.bounds, None, keys),
        },
        (ControllerLaw::Cascade(c), keys) => match keys {
            ["kp_pos"] => Some(&mut c.kp_pos),
            ["kp_speed"] => Some(&mut c.kp_speed),
            ["ki_speed"] => Some(&mut c.ki_speed),
            ["speed_limit"] => Some(&mut c.speed_limit),
            ["deadband"] => Some(&mut c.deadband),
            keys => shared(&mut c.limit, &mut c.bounds, c.accel_feedforward.as_mut(), keys),
        },
        (ControllerLaw::Pid(c), keys) => match keys {
            ["kp"] => Some(&mut c.kp),
            ["ki"] => Some(&mut c.ki),
            ["kd"] => Some(&mut c.kd),
            ["tf"] => Some(&mut c.tf),
            ["deadband"] => Some(&mut c.deadband),
            keys => shared(&mut c.limit, &mut c.bounds, c.accel_feedforward.as_mut(), keys),
        },
    }
}

impl Problem {
    /// Reads and checks the spec against its base scenario. Every error is a spec error
    /// naming the key path (of the spec, or of the scenario) with its line and column.
    pub fn load(
        spec_text: &str,
        spec_path: &Path,
        opts: &TuneOptions,
    ) -> Result<Problem, TuneError> {
        let spec_src = Document::parse(&spec_path.display().to_string(), spec_text)?;
        let spec: Spec = spec_src.deserialize()?;
        let at = |p: &str, m: &str| -> TuneError { spec_src.error_at(&seg_path(p), m).into() };

        // The base scenario: a built-in name, or a path relative to the spec's directory.
        let source = pmsm_scenario::open(Kind::Scenario, &spec.scenario, spec_path.parent())
            .map_err(|m| at("scenario", &m))?;
        let scen_name = source.name;
        let base = Document::parse(&scen_name, &source.text)?;
        let base_config: SimConfig = base.deserialize()?;
        Simulation::new(base_config.clone()).map_err(|e| sim_invalid(&base, &e, ""))?;

        let names: Vec<&str> = base_config.controllers.iter().map(|c| c.name.as_str()).collect();
        let controller = names.iter().position(|n| *n == spec.controller).ok_or_else(|| {
            at(
                "controller",
                &format!(
                    "no controller `{}` in {scen_name}; it has: {}",
                    spec.controller,
                    names.join(", ")
                ),
            )
        })?;

        let gains = parse_gains(&at, &spec, &base, controller, &scen_name)?;
        check_objective(&at, &spec.objective)?;
        let settings = settings(&at, &spec, opts, gains.len())?;
        let (samples, aggregate) =
            plant_samples(&at, &spec, &base, &base_config, &gains, &scen_name)?;
        let sample_in_controller = samples.iter().flatten().any(|(p, _, _)| {
            matches!(p.as_slice(), [Seg::Key(k), Seg::Index(j), ..] if k == "controllers" && *j == controller)
        });
        let mut problem = Problem {
            spec,
            spec_src,
            base,
            base_config,
            controller,
            gains,
            samples,
            settings,
            aggregate,
            plants: Vec::new(),
            sample_in_controller,
            typed: None,
        };
        problem.plants = problem.check_start()?;
        problem.typed = problem.typed_start();
        Ok(problem)
    }

    /// The start point must be a valid scenario for every plant sample: their typed
    /// scenarios, and the nominal one last.
    fn check_start(&self) -> Result<Vec<SimConfig>, TuneError> {
        let problem = self;
        let start = problem.start_gains();
        let mut plants = Vec::with_capacity(problem.samples.len() + 1);
        for n in 0..problem.samples.len() {
            let doc = problem.document(&start, Some(n)).map_err(|m| {
                TuneError::InvalidSpec(format!(
                    "{}: with the start gains: {m}",
                    problem.base.name()
                ))
            })?;
            let cfg = scenario_config(&doc).map_err(|m| {
                TuneError::InvalidSpec(format!(
                    "{}: with the start gains: {m}",
                    problem.base.name()
                ))
            })?;
            Simulation::new(cfg.clone()).map_err(|e| {
                let ctx = if n == 0 {
                    " (with the start gains)".to_string()
                } else {
                    format!(" (with the start gains, plant sample {n})")
                };
                sim_invalid(&problem.base, &e, &ctx)
            })?;
            plants.push(cfg);
        }
        let nominal = problem.document(&start, None).and_then(|d| scenario_config(&d));
        plants.push(nominal.map_err(|m| {
            TuneError::InvalidSpec(format!("{}: with the start gains: {m}", problem.base.name()))
        })?);
        Ok(plants)
    }

    /// The tuned controller of the nominal plant with the start gains, if every gain is a
    /// real-valued field of it (then [`Problem::candidate`] writes gains into a copy).
    fn typed_start(&self) -> Option<ControllerConfig> {
        let mut c = self.plants.last()?.controllers.get(self.controller)?.clone();
        for g in &self.gains {
            let rest = g.path.get(2..)?;
            if g.int || gain_value_mut(&mut c.law, rest).is_none() {
                return None;
            }
        }
        Some(c)
    }

    /// The tuned controller's configuration with `gains` (once per candidate; every plant
    /// sample then reuses it): the typed start controller with the gains written in
    /// ([`gain_value_mut`]), or, for a gain that has no typed field, read through the
    /// scenario text. Both give the same values (a float written into TOML reads back
    /// exactly).
    pub fn candidate(&self, gains: &[f64]) -> Result<ControllerConfig, String> {
        if let Some(start) = &self.typed {
            let mut c = start.clone();
            for (g, &x) in self.gains.iter().zip(gains) {
                let slot = g.path.get(2..).and_then(|rest| gain_value_mut(&mut c.law, rest));
                *slot.ok_or_else(|| format!("`{}` is not a gain of the controller", g.label))? = x;
            }
            return Ok(c);
        }
        let cfg = scenario_config(&self.document(gains, None)?)?;
        cfg.controllers.get(self.controller).cloned().ok_or_else(|| "no tuned controller".into())
    }

    /// The start gains.
    pub fn start_gains(&self) -> Vec<f64> {
        self.gains.iter().map(|g| g.start).collect()
    }

    /// Gains at a unit-cube point.
    pub fn gains_at(&self, u: &[f64]) -> Vec<f64> {
        self.gains.iter().zip(u).map(|(g, &x)| g.from_unit(x)).collect()
    }

    /// The start point in the unit cube.
    pub fn start_unit(&self) -> Vec<f64> {
        self.gains.iter().map(|g| g.to_unit(g.start)).collect()
    }

    /// The base document with `gains` written, and plant sample `sample`'s values (none for
    /// `None`: the nominal scenario).
    pub fn document(&self, gains: &[f64], sample: Option<usize>) -> Result<Document, String> {
        let mut doc = self.base.clone();
        for (g, &x) in self.gains.iter().zip(gains) {
            doc.set(&g.path, number_value(x, g.int))?;
        }
        if let Some(v) = sample.and_then(|n| self.samples.get(n)) {
            for (path, x, int) in v {
                doc.set(path, number_value(*x, *int))?;
            }
        }
        Ok(doc)
    }

    fn simulation(&self, gains: &[f64], sample: Option<usize>) -> Result<Simulation, Outcome> {
        let invalid = |message: String| Outcome::Invalid { message };
        let doc = self.document(gains, sample).map_err(invalid)?;
        let cfg = scenario_config(&doc).map_err(invalid)?;
        Simulation::new(cfg).map_err(|e| invalid(e.to_string()))
    }

    /// The scenario of `candidate` (its controller, [`Problem::candidate`] of `gains`) on
    /// plant sample `sample` (`None` or out of range: the nominal plant), built once: the
    /// typed plant sample with the candidate's controller put in, no TOML in between.
    fn sample_simulation(
        &self,
        gains: &[f64],
        candidate: &Result<ControllerConfig, String>,
        sample: Option<usize>,
    ) -> Result<Simulation, Outcome> {
        if self.sample_in_controller {
            return self.simulation(gains, sample);
        }
        let invalid = |message: String| Outcome::Invalid { message };
        let n = sample.filter(|&n| n < self.samples.len()).unwrap_or(self.samples.len());
        let mut cfg = self.plants.get(n).cloned().ok_or_else(|| invalid("no plant".into()))?;
        let c = candidate.clone().map_err(invalid)?;
        if let Some(slot) = cfg.controllers.get_mut(self.controller) {
            *slot = c;
        }
        Simulation::new(cfg).map_err(|e| invalid(e.to_string()))
    }

    /// Runs the tuned controller with `gains` on plant sample `sample`.
    pub fn run(&self, gains: &[f64], sample: usize) -> Outcome {
        self.run_candidate(gains, &self.candidate(gains), sample)
    }

    /// [`Problem::run`] with the candidate's controller already read.
    fn run_candidate(
        &self,
        gains: &[f64],
        candidate: &Result<ControllerConfig, String>,
        sample: usize,
    ) -> Outcome {
        let sim = match self.sample_simulation(gains, candidate, Some(sample)) {
            Ok(s) => s,
            Err(o) => return o,
        };
        let mut c = match sim.controller(self.controller) {
            Ok(c) => c,
            Err(e) => return Outcome::Invalid { message: e.to_string() },
        };
        let mut sink = (MetricsSink::new(sim.config().metrics.clone()), PeakCurrent::default());
        match sim.run(&mut c, &mut sink) {
            Ok(_) => {
                Outcome::Finished { metrics: Box::new(sink.0.finish()), peak_current: sink.1 .0 }
            }
            // A controller fault stops the run like a divergence and is penalised the same
            // way (a gain that makes the controller fault is as bad as one that diverges).
            Err(SimError::Diverged { time, message }) => {
                Outcome::Diverged { time, duration: sim.config().timing.duration, message }
            }
            Err(e @ SimError::ControllerFault { time, .. }) => Outcome::Diverged {
                time,
                duration: sim.config().timing.duration,
                message: e.to_string(),
            },
            Err(e) => Outcome::Invalid { message: e.to_string() },
        }
    }

    /// The nominal-scenario trace of the tuned controller with `gains` (up to the divergence
    /// if it diverges), with the error if it did.
    pub fn trace(&self, gains: &[f64]) -> (Trace, Option<String>) {
        let sim = match self.simulation(gains, None) {
            Ok(s) => s,
            Err(Outcome::Invalid { message }) => return (Trace::new(1), Some(message)),
            Err(_) => return (Trace::new(1), Some("not runnable".into())),
        };
        let mut trace = Trace::new(sim.config().output.decimation);
        let err = match sim.controller(self.controller) {
            Ok(mut c) => sim.run(&mut c, &mut trace).err().map(|e| e.to_string()),
            Err(e) => Some(e.to_string()),
        };
        (trace, err)
    }

    /// Aggregates per-sample outcomes.
    pub fn score(&self, outcomes: &[Outcome]) -> Scored {
        let costs: Vec<Cost> = outcomes.iter().map(|o| cost(&self.spec.objective, o)).collect();
        let failed = outcomes.iter().filter(|o| !matches!(o, Outcome::Finished { .. })).count();
        let totals = costs.iter().map(|c| c.total);
        let objective = match self.aggregate {
            Aggregate::Mean => totals.sum::<f64>() / costs.len().max(1) as f64,
            Aggregate::Max => totals.fold(f64::NEG_INFINITY, f64::max),
        };
        Scored { objective, costs, failed }
    }

    /// Evaluates gain sets on every sample, in parallel over all (candidate, sample) pairs
    /// on the current rayon pool; results in input order. Once `interrupted()` is true no
    /// further simulation starts (the rest are `Invalid`): the caller discards the batch.
    pub fn evaluate(
        &self,
        candidates: &[Vec<f64>],
        interrupted: &(dyn Fn() -> bool + Sync),
    ) -> Vec<(Scored, Vec<Outcome>)> {
        let ns = self.samples.len();
        let controllers: Vec<_> = candidates.par_iter().map(|g| self.candidate(g)).collect();
        let outcomes: Vec<Outcome> = (0..candidates.len() * ns)
            .into_par_iter()
            .map(|k| match (candidates.get(k / ns), controllers.get(k / ns)) {
                _ if interrupted() => Outcome::Invalid { message: "interrupted".into() },
                (Some(g), Some(c)) => self.run_candidate(g, c, k % ns),
                _ => Outcome::Invalid { message: "no candidate".into() },
            })
            .collect();
        outcomes.chunks(ns.max(1)).map(|o| (self.score(o), o.to_vec())).collect()
    }
}

/// A spec error at a key path of the spec (`gains[0].min`), located in the spec file.
type At<'a> = dyn Fn(&str, &str) -> TuneError + 'a;

/// The `[[gains]]`: each a key of the tuned controller (`controller`), within finite bounds,
/// with a start value inside them (given, or the base scenario's value).
fn parse_gains(
    at: &At<'_>,
    spec: &Spec,
    base: &Document,
    controller: usize,
    scen_name: &str,
) -> Result<Vec<Gain>, TuneError> {
    if spec.gains.is_empty() {
        return Err(at("gains", "at least one [[gains]] table is required"));
    }
    let mut gains: Vec<Gain> = Vec::new();
    for (i, g) in spec.gains.iter().enumerate() {
        let p = |f: &str| format!("gains[{i}].{f}");
        let path = parse_path(&g.path).ok_or_else(|| {
            at(
                &p("path"),
                &format!("`{}` is not a key path (e.g. `controllers[{controller}].k`)", g.path),
            )
        })?;
        // A gain is a key of the tuned controller: tuning plant or reference values would
        // make the before/after comparison meaningless (sweeps vary the plant).
        match path.as_slice() {
            [Seg::Key(k), Seg::Index(j), _, ..] if k == "controllers" && *j == controller => {}
            [Seg::Key(k), Seg::Index(j), ..] if k == "controllers" => {
                return Err(at(&p("path"), &format!(
                    "`{}` belongs to controller {j}, but the tuned controller `{}` is controllers[{controller}]",
                    g.path, spec.controller
                )));
            }
            _ => {
                return Err(at(
                    &p("path"),
                    &format!(
                        "`{}` is not a gain of the tuned controller: gain paths start with \
                     `controllers[{controller}].` (e.g. `controllers[{controller}].k`)",
                        g.path
                    ),
                ));
            }
        }
        let label = format_path(&path);
        if gains.iter().any(|o| o.label == label) {
            return Err(at(&p("path"), &format!("`{label}` is tuned twice")));
        }
        if !g.min.is_finite() {
            return Err(at(&p("min"), &format!("must be a finite number, got {}", g.min)));
        }
        if !g.max.is_finite() || !(g.max > g.min) {
            return Err(at(
                &p("max"),
                &format!("must be a finite number > min = {}, got {}", g.min, g.max),
            ));
        }
        if g.log && !(g.min > 0.0) {
            return Err(at(&p("min"), &format!("must be > 0 with log = true, got {}", g.min)));
        }
        let found = base.number(&path).map_err(|m| at(&p("path"), &m))?;
        let int = matches!(found, Some(Number::Int(_)));
        let start = match (g.start, found) {
            (Some(s), _) => s,
            (None, Some(n)) => n.value(),
            (None, None) => {
                return Err(at(
                    &p("path"),
                    &format!("`{label}` is not set in {scen_name}; give `start`"),
                ))
            }
        };
        if !(start >= g.min && start <= g.max) {
            let key = if g.start.is_some() { p("start") } else { p("path") };
            return Err(at(
                &key,
                &format!("start value {start} is outside [min, max] = [{}, {}]", g.min, g.max),
            ));
        }
        gains.push(Gain { path, label, min: g.min, max: g.max, log: g.log, int, start });
    }

    Ok(gains)
}

/// The objective's weights, penalty and limits.
fn check_objective(at: &At<'_>, o: &crate::spec::ObjectiveSpec) -> Result<(), TuneError> {
    for (name, w) in [
        ("w_tracking", o.w_tracking),
        ("w_chattering", o.w_chattering),
        ("w_peak_current", o.w_peak_current),
        ("w_violation", o.w_violation),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(at(
                &format!("objective.{name}"),
                &format!("must be a finite number >= 0, got {w}"),
            ));
        }
    }
    if !(o.divergence_penalty.is_finite() && o.divergence_penalty > 0.0) {
        return Err(at(
            "objective.divergence_penalty",
            &format!("must be a finite number > 0, got {}", o.divergence_penalty),
        ));
    }
    for (name, l) in
        [("peak_command", o.limits.peak_command), ("peak_current", o.limits.peak_current)]
    {
        if let Some(l) = l {
            if !(l.is_finite() && l > 0.0) {
                return Err(at(
                    &format!("objective.limits.{name}"),
                    &format!("must be a finite number > 0, got {l}"),
                ));
            }
        }
    }

    Ok(())
}

/// The optimiser's settings and the budget, with the command-line overrides (`opts`) for a
/// search over `d` gains.
fn settings(
    at: &At<'_>,
    spec: &Spec,
    opts: &TuneOptions,
    d: usize,
) -> Result<DeSettings, TuneError> {
    let population = spec.optimizer.population.unwrap_or((10 * d).clamp(8, 40));
    if !(4..=10_000).contains(&population) {
        return Err(at(
            "optimizer.population",
            &format!("must be an integer in [4, 10000], got {population}"),
        ));
    }
    let mutation = spec.optimizer.mutation.unwrap_or(0.7);
    if !(mutation > 0.0 && mutation <= 2.0) {
        return Err(at("optimizer.mutation", &format!("must be in (0, 2], got {mutation}")));
    }
    let crossover = spec.optimizer.crossover.unwrap_or(0.9);
    if !(0.0..=1.0).contains(&crossover) {
        return Err(at("optimizer.crossover", &format!("must be in [0, 1], got {crossover}")));
    }
    if spec.budget.max_evals == Some(0) {
        return Err(at("budget.max_evals", "must be an integer >= 1, got 0"));
    }
    if let Some(t) = spec.budget.max_time {
        if !(t.is_finite() && t > 0.0) {
            return Err(at(
                "budget.max_time",
                &format!("must be a finite number > 0 (s), got {t}"),
            ));
        }
    }
    let mut max_evals = opts.max_evals.or(spec.budget.max_evals);
    let max_time = opts.max_time.or(spec.budget.max_time);
    if max_evals.is_none() && max_time.is_none() {
        max_evals = Some(200);
    }
    if max_evals == Some(0) || max_time.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
        return Err(TuneError::InvalidSpec(
            "the budget override must be >= 1 evaluation and > 0 s".into(),
        ));
    }
    let seed = opts.seed.unwrap_or(spec.seed);
    Ok(DeSettings {
        population,
        mutation,
        crossover,
        seed,
        max_evals,
        max_time: max_time.map(Duration::from_secs_f64),
    })
}

/// The plant samples of `[robust]` (one nominal sample without it) and their aggregation.
#[allow(clippy::type_complexity)]
fn plant_samples(
    at: &At<'_>,
    spec: &Spec,
    base: &Document,
    base_config: &SimConfig,
    gains: &[Gain],
    scen_name: &str,
) -> Result<(Vec<Vec<(Vec<Seg>, f64, bool)>>, Aggregate), TuneError> {
    let mut samples = vec![Vec::new()];
    let mut aggregate = Aggregate::Mean;
    if let Some(r) = &spec.robust {
        if !(1..=10_000).contains(&r.samples) {
            return Err(at(
                "robust.samples",
                &format!("must be an integer in [1, 10000], got {}", r.samples),
            ));
        }
        aggregate = r.aggregate;
        let mut unc = Vec::new();
        for (i, u) in r.uncertain.iter().enumerate() {
            let p = |f: &str| format!("robust.uncertain[{i}].{f}");
            let path = parse_path(&u.path).ok_or_else(|| {
                at(&p("path"), &format!("`{}` is not a key path (e.g. `motor.j`)", u.path))
            })?;
            if gains.iter().any(|g| g.path == path) {
                return Err(at(&p("path"), "is also a tuned gain"));
            }
            let n = base.number(&path).map_err(|m| at(&p("path"), &m))?.ok_or_else(|| {
                at(
                    &p("path"),
                    &format!(
                        "`{}` is not set in {scen_name}: write its nominal value there",
                        u.path
                    ),
                )
            })?;
            if !(u.rel >= 0.0 && u.rel < 1.0) {
                return Err(at(&p("rel"), &format!("must be in [0, 1), got {}", u.rel)));
            }
            unc.push((path, n, u.rel));
        }
        let noise_path = seg_path("noise.seed");
        let noise_seed = base_config.noise.seed;
        let rseed = r.seed.unwrap_or(spec.seed);
        samples = (0..r.samples)
            .map(|n| {
                let mut v = Vec::new();
                if !(n == 0 && r.include_nominal) {
                    // Sample n's own stream: the same plants for every candidate.
                    let mut rng = Rng::new(rseed ^ (n as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                    for (path, nominal, rel) in &unc {
                        let f = 1.0 + rel * (2.0 * rng.uniform() - 1.0);
                        v.push((
                            path.clone(),
                            nominal.value() * f,
                            matches!(nominal, Number::Int(_)),
                        ));
                    }
                }
                if r.vary_noise_seed {
                    v.push((noise_path.clone(), noise_seed.wrapping_add(n as u64) as f64, true));
                }
                v
            })
            .collect();
    }

    Ok((samples, aggregate))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "scenario = \"fig3\"\ncontroller = \"adaptive\"\nseed = 3\n";
    const GAIN: &str = "[[gains]]\npath = \"controllers[3].k\"\nmin = 1.0\nmax = 20.0\n";

    fn load(text: &str, opts: &TuneOptions) -> Result<Problem, TuneError> {
        Problem::load(text, Path::new("spec.toml"), opts)
    }

    fn spec_error(text: &str) -> pmsm_scenario::LocatedError {
        match load(text, &TuneOptions::default()) {
            Err(TuneError::Spec(l)) => l,
            other => panic!("expected a located spec error, got {other:?}"),
        }
    }

    #[test]
    fn defaults_follow_the_documented_rules() {
        let p = load(&format!("{HEAD}{GAIN}"), &TuneOptions::default()).unwrap();
        assert_eq!(p.controller, 3, "fig3's fourth controller");
        let g = &p.gains[0];
        // The start is the base scenario's K₃ = 5 (Fig. 3, eq. 42); a float, not an integer.
        assert_eq!(
            (g.label.as_str(), g.start, g.int, g.log),
            ("controllers[3].k", 5.0, false, false)
        );
        // population = clamp(10·d, 8, 40) with d = 1; DE/rand/1/bin defaults; 200 evaluations.
        let s = &p.settings;
        assert_eq!((s.population, s.mutation, s.crossover, s.seed), (10, 0.7, 0.9, 3));
        assert_eq!((s.max_evals, s.max_time), (Some(200), None));
        assert_eq!(p.samples, vec![Vec::new()], "one nominal sample without [robust]");
    }

    /// The candidate read through the scenario text, as before typed gains.
    fn text_candidate(p: &Problem, gains: &[f64]) -> Result<ControllerConfig, String> {
        let cfg = scenario_config(&p.document(gains, None)?)?;
        Ok(cfg.controllers[p.controller].clone())
    }

    #[test]
    fn typed_gains_equal_the_scenario_texts_and_a_bad_gain_names_its_key() {
        // Fig. 3's adaptive law: K₃, C, γ and Ê_max (absent from fig3, so optional: set).
        let spec = format!(
            "{HEAD}{GAIN}[[gains]]\npath = \"controllers[3].c\"\nmin = 20.0\nmax = 400.0\n\
             [[gains]]\npath = \"controllers[3].switching.gamma\"\nmin = 10.0\nmax = 1e5\n\
             [[gains]]\npath = \"controllers[3].switching.e_hat_max\"\nmin = 0.5\nmax = 11.1\n\
             start = 3.0\n"
        );
        let p = load(&spec, &TuneOptions::default()).unwrap();
        assert!(p.typed.is_some(), "every gain has a typed field");
        for gains in [vec![5.0, 100.0, 2000.0, 3.0], vec![19.3, 20.000001, 1e5, 0.1 + 0.2]] {
            let typed = p.candidate(&gains).unwrap();
            assert_eq!(typed, text_candidate(&p, &gains).unwrap(), "{gains:?}");
            assert!(matches!(
                &typed.law,
                ControllerLaw::SlidingMode(c) if c.k == gains[0] && c.c == gains[1]
            ));
        }
        // A gain the controller rejects fails at the build, naming its key: (K̂t/Ĵ)·k·ts < 2
        // needs k < 39.2 for Fig. 3 (C = 100 and the sample period 100 µs).
        let spec_k = spec.replace("max = 20.0", "max = 60.0");
        let p = load(&spec_k, &TuneOptions::default()).unwrap();
        match p.run(&[50.0, 100.0, 2000.0, 3.0], 0) {
            Outcome::Invalid { message } => {
                assert!(message.contains("controllers[3].k"), "{message}")
            }
            other => panic!("expected an invalid outcome, got {other:?}"),
        }
        // An integer gain has no typed f64 field: read through the text, as before.
        let mut law = p.typed.clone().unwrap().law;
        assert!(gain_value_mut(&mut law, &seg_path("switching.freeze_on_saturation")).is_none());
        assert!(gain_value_mut(&mut law, &seg_path("nope")).is_none());
    }

    #[test]
    fn command_line_overrides_win() {
        let opts = TuneOptions { seed: Some(9), max_evals: Some(12), ..Default::default() };
        let p = load(&format!("{HEAD}{GAIN}[budget]\nmax_evals = 500\n"), &opts).unwrap();
        assert_eq!((p.settings.seed, p.settings.max_evals), (9, Some(12)));
        let zero = TuneOptions { max_evals: Some(0), ..Default::default() };
        let e = load(&format!("{HEAD}{GAIN}"), &zero).unwrap_err();
        assert!(matches!(e, TuneError::InvalidSpec(_)), "{e:?}");
    }

    #[test]
    fn gain_errors_name_the_field() {
        let gain = |body: &str| format!("{HEAD}[[gains]]\n{body}");
        let cases = [
            (
                "path = \"controllers[0].k\"\nmin = 1.0\nmax = 2.0\n",
                "gains[0].path",
                "belongs to controller 0",
            ),
            (
                "path = \"motor.j\"\nmin = 1.0\nmax = 2.0\n",
                "gains[0].path",
                "not a gain of the tuned controller",
            ),
            ("path = \"controllers[3].k\"\nmin = 2.0\nmax = 2.0\n", "gains[0].max", "> min = 2"),
            (
                "path = \"controllers[3].k\"\nmin = 0.0\nmax = 2.0\nlog = true\n",
                "gains[0].min",
                "log = true",
            ),
            (
                "path = \"controllers[3].k\"\nmin = 6.0\nmax = 9.0\n",
                "gains[0].path",
                "outside [min, max]",
            ),
            (
                "path = \"controllers[3].k\"\nmin = 1.0\nmax = 9.0\nstart = 10.0\n",
                "gains[0].start",
                "outside",
            ),
        ];
        for (body, path, needle) in cases {
            let e = spec_error(&gain(body));
            assert_eq!(e.path, path, "{e}");
            assert!(e.message.contains(needle), "{e}");
        }
        assert!(spec_error(&format!("{HEAD}{GAIN}{GAIN}")).message.contains("tuned twice"));
        assert_eq!(
            spec_error(&format!("{HEAD}[optimizer]\npopulation = 2\n{GAIN}")).path,
            "optimizer.population"
        );
    }

    /// A run's scenario (the typed plant sample with the candidate's controller put in) is
    /// the scenario the document route gives (gains and sample written into the text, read
    /// back), for samples of the plant and for samples inside the tuned controller.
    #[test]
    fn a_run_builds_the_scenario_of_the_document_route() {
        for unc in ["motor.j", "controllers[3].c"] {
            let robust = format!(
                "[robust]\nsamples = 3\n[[robust.uncertain]]\npath = \"{unc}\"\nrel = 0.2\n"
            );
            let p = load(&format!("{HEAD}{GAIN}{robust}"), &TuneOptions::default()).unwrap();
            assert_eq!(p.sample_in_controller, unc.starts_with("controllers"));
            for gains in [p.start_gains(), vec![7.25]] {
                let candidate = p.candidate(&gains);
                for n in [Some(0), Some(1), Some(2), None] {
                    let typed = p.sample_simulation(&gains, &candidate, n).unwrap();
                    let text = p.simulation(&gains, n).unwrap();
                    assert_eq!(typed.config(), text.config(), "{unc}, {gains:?}, {n:?}");
                }
            }
        }
    }

    #[test]
    fn robust_samples_are_seeded_draws_within_the_relative_band() {
        let robust = "[robust]\nsamples = 4\n[[robust.uncertain]]\npath = \"motor.j\"\nrel = 0.2\n";
        let text = format!("{HEAD}{GAIN}{robust}");
        let p = load(&text, &TuneOptions::default()).unwrap();
        assert_eq!(p.samples.len(), 4);
        assert!(p.samples[0].is_empty(), "sample 0 is the nominal plant (include_nominal)");
        let j = pmsm_sim::MotorParams::table1().j;
        for s in &p.samples[1..] {
            let [(path, x, int)] = s.as_slice() else { panic!("{s:?}") };
            assert_eq!((format_path(path).as_str(), *int), ("motor.j", false));
            assert!((x / j - 1.0).abs() <= 0.2 && *x != j, "{x} vs {j}");
        }
        // The same spec gives the same plants (each sample has its own seeded stream).
        assert_eq!(load(&text, &TuneOptions::default()).unwrap().samples, p.samples);
        let bad = format!("{HEAD}{GAIN}[robust]\nsamples = 2\n[[robust.uncertain]]\npath = \"controllers[3].k\"\nrel = 0.1\n");
        assert!(spec_error(&bad).message.contains("also a tuned gain"));
    }
}
