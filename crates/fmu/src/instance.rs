//! One FMU instance in safe Rust: the FMI 2.0 co-simulation state machine, the variables'
//! values, `fmi2DoStep`, FMU states and their serialisation. `ffi` only converts the C
//! arguments and calls these methods.
//!
//! States (FMI 2.0 §4.2.4, simplified to what this slave needs): `Instantiated` →
//! `fmi2EnterInitializationMode` → `Initialization` → `fmi2ExitInitializationMode` (builds the
//! controller or the stepper from the parameters; an invalid one is refused there, naming
//! it) → `Stepping` → `fmi2Terminate` → `Terminated`; `fmi2Reset` returns to `Instantiated`.
//! A failed step (divergence, a supervisor trip) leaves the instance in `Failed`, where only
//! getters, `fmi2Reset`, `fmi2SetFMUstate` and `fmi2FreeInstance` are accepted.
//! Misuse (unknown value reference, wrong type or causality, a call in the wrong state, a
//! non-finite input) is refused with `fmi2Error` (`fmi2Discard` for a non-finite value) and a
//! message, and changes nothing.

use crate::model::{Causality, Fmu, Input, Output, Part, Role, Ty, Value, Variable, N_INPUTS};
use pmsm_control::{
    Command, Measurement, PositionController, Reference, StateVisitor, Stateful, Telemetry,
};
use pmsm_sim::{
    AnyController, CommandOverride, ControllerConfig, NullSink, Simulation, StepInput, Stepper,
};

/// The status a refused call returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// `fmi2Discard`.
    Discard,
    /// `fmi2Error`.
    Error,
}

/// A refused call: its status and the message for the logger.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    /// Status.
    pub status: Refusal,
    /// Why.
    pub message: String,
}

/// Result of an instance method.
pub type Res<T> = Result<T, Refused>;

fn error<T>(message: impl Into<String>) -> Res<T> {
    Err(Refused { status: Refusal::Error, message: message.into() })
}

fn discard<T>(message: impl Into<String>) -> Res<T> {
    Err(Refused { status: Refusal::Discard, message: message.into() })
}

/// Where the instance is in its life cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Ready for `fmi2DoStep`.
    Stepping,
    /// After `fmi2Terminate`.
    Terminated,
    /// After a failed step.
    Failed,
}

/// The running model (built at `fmi2ExitInitializationMode`; one per instance, so the
/// size difference of the variants does not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Run {
    /// The controller alone, with its last command and telemetry.
    Controller { ctrl: AnyController, cmd: Command<f64>, tel: Telemetry<f64> },
    /// The whole scenario.
    Closed(Stepper<'static, AnyController>),
}

impl Run {
    /// Visits the running model's dynamic state: the controller's (and, in the controller
    /// part, its last command and telemetry) or the whole loop's ([`Stepper`]'s
    /// [`Stateful`] impl: plant, sensors, supervisor, controller, last row).
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        match self {
            Run::Controller { ctrl, cmd, tel } => {
                ctrl.visit_state(v);
                v.signal("command.iq_ref", &mut cmd.iq_ref);
                v.flag("command.saturated", &mut cmd.saturated);
                v.fault("command.fault", &mut cmd.fault);
                tel.visit_state(v);
            }
            Run::Closed(st) => st.visit_state(v),
        }
    }

    /// The state as 64-bit words (f64 bits, flags 0/1, integers).
    fn save(&self) -> Vec<u64> {
        let mut saver = Saver(Vec::new());
        self.clone().visit_state(&mut saver);
        saver.0
    }
}

/// Collects the state words.
struct Saver(Vec<u64>);

impl StateVisitor for Saver {
    fn real(&mut self, _: &'static str, x: &mut f64) {
        self.0.push(x.to_bits());
    }
    fn signal(&mut self, _: &'static str, x: &mut f64) {
        self.0.push(x.to_bits());
    }
    fn flag(&mut self, _: &'static str, b: &mut bool) {
        self.0.push(u64::from(*b));
    }
    fn word(&mut self, _: &'static str, w: &mut u64, _: u64) {
        self.0.push(*w);
    }
}

/// Writes the state words back, checking each; the first violation is kept (the host
/// then discards the half-restored model).
struct Restorer<'a> {
    words: &'a [u64],
    at: usize,
    error: Option<String>,
}

impl Restorer<'_> {
    fn next(&mut self, name: &str) -> Option<u64> {
        if self.error.is_some() {
            return None;
        }
        let w = self.words.get(self.at).copied();
        if w.is_none() {
            self.error = Some(format!("the state ends before {name} (word {})", self.at));
        }
        self.at += 1;
        w
    }
    fn fail(&mut self, message: String) {
        if self.error.is_none() {
            self.error = Some(message);
        }
    }
}

impl StateVisitor for Restorer<'_> {
    fn real(&mut self, name: &'static str, x: &mut f64) {
        if let Some(w) = self.next(name) {
            let y = f64::from_bits(w);
            if y.is_finite() {
                *x = y;
            } else {
                self.fail(format!("state variable {name} (word {}) is {y}", self.at - 1));
            }
        }
    }
    fn signal(&mut self, name: &'static str, x: &mut f64) {
        if let Some(w) = self.next(name) {
            *x = f64::from_bits(w);
        }
    }
    fn flag(&mut self, name: &'static str, b: &mut bool) {
        match self.next(name) {
            Some(0) => *b = false,
            Some(1) => *b = true,
            Some(w) => self.fail(format!("flag {name} (word {}) is {w}, not 0 or 1", self.at - 1)),
            None => {}
        }
    }
    fn word(&mut self, name: &'static str, w: &mut u64, max: u64) {
        match self.next(name) {
            Some(x) if x <= max => *w = x,
            Some(x) => {
                self.fail(format!("{name} (word {}) = {x} exceeds {max}", self.at - 1));
            }
            None => {}
        }
    }
}

/// Everything that changes while the instance runs (an FMU state is a copy of it).
#[derive(Clone, Debug)]
pub struct Snapshot {
    phase: Phase,
    values: Vec<Value>,
    start_time: f64,
    /// Samples taken since the start.
    k: u64,
    run: Option<Run>,
}

/// An FMU instance.
#[derive(Debug)]
pub struct Instance {
    fmu: Fmu,
    vars: Vec<Variable>,
    ts: f64,
    s: Snapshot,
}

/// Magic of a serialised state.
const MAGIC: &[u8; 8] = b"PMSMFMUS";

/// Layout version of a serialised state (1: the replay log of earlier builds; 2: the state
/// itself, fixed size).
const VERSION: u32 = 2;

impl Instance {
    /// `fmi2Instantiate`: reads `resources/pmsm.toml` (its text) and checks the GUID.
    pub fn new(resource: &str, guid: &str) -> Result<Self, String> {
        let fmu = Fmu::from_resource(resource)?;
        if fmu.guid != guid {
            return Err(format!(
                "fmuGUID {guid:?} does not match the FMU's {:?} (modelDescription.xml and resources/pmsm.toml are from different FMUs)",
                fmu.guid
            ));
        }
        let vars = fmu.variables();
        let ts = fmu.scenario.timing.ts;
        let values = start_values(&vars);
        let s = Snapshot { phase: Phase::Instantiated, values, start_time: 0.0, k: 0, run: None };
        Ok(Self { fmu, vars, ts, s })
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.s.phase
    }

    /// Time of the instance, s.
    pub fn time(&self) -> f64 {
        self.s.start_time + self.s.k as f64 * self.ts
    }

    fn expect(&self, allowed: &[Phase], call: &str) -> Res<()> {
        if allowed.contains(&self.s.phase) {
            Ok(())
        } else {
            error(format!("{call} is not allowed in state {:?}", self.s.phase))
        }
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Res<()> {
        self.expect(&[Phase::Instantiated], "fmi2SetupExperiment")?;
        if !start.is_finite() {
            return error(format!("fmi2SetupExperiment: startTime = {start} is not finite"));
        }
        if let Some(stop) = stop {
            if stop.is_nan() || stop < start {
                return error(format!(
                    "fmi2SetupExperiment: stopTime = {stop} < startTime = {start}"
                ));
            }
        }
        self.s.start_time = start;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Res<()> {
        self.expect(&[Phase::Instantiated], "fmi2EnterInitializationMode")?;
        self.s.phase = Phase::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: builds the model from the parameters.
    pub fn exit_initialization(&mut self) -> Res<()> {
        self.expect(&[Phase::Initialization], "fmi2ExitInitializationMode")?;
        let run = self.build()?;
        self.s.run = Some(run);
        self.s.phase = Phase::Stepping;
        Ok(())
    }

    /// The controller's configuration with the parameter values.
    fn controller_config(&self) -> Res<ControllerConfig> {
        let base = self.fmu.controller_config();
        let mut table = toml::Value::try_from(base)
            .map_err(|e| Refused { status: Refusal::Error, message: format!("controller: {e}") })?;
        for (v, value) in self.vars.iter().zip(&self.s.values) {
            let Role::Param(path) = &v.role else { continue };
            let mut slot = &mut table;
            for key in path {
                slot = slot.get_mut(key.as_str()).expect("parameter paths come from this table");
            }
            *slot = match *value {
                Value::Real(x) => toml::Value::Float(x),
                Value::Integer(i) => toml::Value::Integer(i.into()),
                Value::Boolean(b) => toml::Value::Boolean(b),
            };
        }
        table.try_into::<ControllerConfig>().map_err(|e| Refused {
            status: Refusal::Error,
            message: format!("fmi2ExitInitializationMode: invalid controller parameters: {e}"),
        })
    }

    fn build(&self) -> Res<Run> {
        let cfg = self.controller_config()?;
        let refuse = |e: pmsm_sim::SimError| Refused {
            status: Refusal::Error,
            message: format!("fmi2ExitInitializationMode: {e}"),
        };
        let ctrl = cfg.build(self.ts, "").map_err(refuse)?;
        Ok(match self.fmu.part {
            Part::Controller => Run::Controller {
                ctrl,
                cmd: Command::safe(pmsm_control::Fault::NONE),
                tel: Telemetry::default(),
            },
            Part::ClosedLoop => {
                let sim = Simulation::new(self.fmu.scenario.clone()).map_err(refuse)?;
                let reference = sim.reference().map_err(refuse)?;
                Run::Closed(Stepper::owned(sim, ctrl, reference).map_err(refuse)?)
            }
        })
    }

    fn var(&self, vr: u32, ty: Ty, call: &str) -> Res<&Variable> {
        let Some(v) = self.vars.get(vr as usize) else {
            return error(format!("{call}: unknown value reference {vr}"));
        };
        if v.ty != ty {
            return error(format!(
                "{call}: value reference {vr} ({}) is a {:?}, not a {ty:?}",
                v.name, v.ty
            ));
        }
        Ok(v)
    }

    fn input(&self, i: Input) -> f64 {
        match self.vars.iter().zip(&self.s.values).find(|(v, _)| v.role == Role::Input(i)) {
            Some((_, Value::Real(x))) => *x,
            _ => 0.0,
        }
    }

    fn flag(&self, role: Role) -> Value {
        self.vars
            .iter()
            .zip(&self.s.values)
            .find(|(v, _)| v.role == role)
            .map_or(Value::Integer(0), |(_, value)| *value)
    }

    /// Checks a whole `fmi2Set*` call (every value reference, type, causality, phase and
    /// value) before it changes anything.
    pub fn set(&mut self, vrs: &[u32], values: &[Value], call: &str) -> Res<()> {
        self.expect(&[Phase::Instantiated, Phase::Initialization, Phase::Stepping], call)?;
        let mut at = Vec::with_capacity(vrs.len());
        for (&vr, value) in vrs.iter().zip(values) {
            let ty = match value {
                Value::Real(_) => Ty::Real,
                Value::Integer(_) => Ty::Integer,
                Value::Boolean(_) => Ty::Boolean,
            };
            let v = self.var(vr, ty, call)?;
            match v.causality {
                Causality::ContinuousOutput | Causality::DiscreteOutput => {
                    return error(format!("{call}: {} is an output", v.name));
                }
                Causality::Parameter if self.s.phase == Phase::Stepping => {
                    return error(format!(
                        "{call}: parameter {} is fixed after fmi2ExitInitializationMode",
                        v.name
                    ));
                }
                _ => {}
            }
            match *value {
                Value::Real(x)
                    if x.is_nan() || (v.causality == Causality::Input && !x.is_finite()) =>
                {
                    return discard(format!(
                        "{call}: {} = {x} refused (not finite); value unchanged",
                        v.name
                    ));
                }
                Value::Integer(i) if v.role == Role::CommandMode && !(0..=2).contains(&i) => {
                    return error(format!("{call}: command_mode = {i} is not 0, 1 or 2"));
                }
                _ => {}
            }
            at.push(vr as usize);
        }
        for (i, value) in at.into_iter().zip(values) {
            self.s.values[i] = *value;
        }
        Ok(())
    }

    /// `fmi2Get*` of one variable.
    pub fn get(&self, vr: u32, ty: Ty, call: &str) -> Res<Value> {
        self.expect(
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Stepping,
                Phase::Terminated,
                Phase::Failed,
            ],
            call,
        )?;
        let v = self.var(vr, ty, call)?;
        let Role::Output(o) = v.role else {
            return Ok(self.s.values[vr as usize]);
        };
        Ok(self.output(o))
    }

    /// An output's value: the initial state before the first step, then the state at the
    /// current time and the last sample's command and telemetry.
    fn output(&self, o: Output) -> Value {
        let nan_or = |x: Option<f64>| Value::Real(x.unwrap_or(f64::NAN));
        match &self.s.run {
            None => match o {
                Output::Theta => Value::Real(self.fmu.scenario.initial.theta),
                Output::Omega => Value::Real(self.fmu.scenario.initial.omega),
                Output::ThetaMeas
                | Output::OmegaMeas
                | Output::ThetaD
                | Output::OmegaD
                | Output::AlphaD => Value::Real(f64::NAN),
                Output::Saturated => Value::Boolean(false),
                Output::Fault => Value::Integer(0),
                _ => Value::Real(0.0),
            },
            Some(Run::Controller { cmd, tel, .. }) => match o {
                Output::IqRef => Value::Real(cmd.iq_ref),
                Output::S => nan_or(tel.s),
                Output::EHat => nan_or(tel.e_hat),
                Output::Saturated => Value::Boolean(cmd.saturated),
                Output::Fault => Value::Integer(i32::from(cmd.fault.0)),
                _ => Value::Real(f64::NAN),
            },
            Some(Run::Closed(st)) => {
                let x = st.state();
                let row = st.row();
                let ideal = matches!(self.fmu.scenario.current, pmsm_sim::CurrentMode::Ideal(_));
                let reference = || {
                    if self.flag(Role::ReferenceOverride) == Value::Boolean(true) {
                        Reference {
                            theta: self.input(Input::ThetaRef),
                            omega: self.input(Input::OmegaRef),
                            alpha: self.input(Input::AlphaRef),
                        }
                    } else {
                        st.next_reference()
                    }
                };
                match o {
                    Output::ThetaMeas => Value::Real(st.next_measurement().0),
                    Output::OmegaMeas => Value::Real(st.next_measurement().1),
                    Output::ThetaD => Value::Real(reference().theta),
                    Output::OmegaD => Value::Real(reference().omega),
                    Output::AlphaD => Value::Real(reference().alpha),
                    Output::Theta => Value::Real(x.theta),
                    Output::Omega => Value::Real(x.omega),
                    Output::Id => Value::Real(x.id),
                    Output::Iq => Value::Real(if ideal { row.iq } else { x.iq }),
                    Output::IqRef => Value::Real(row.iq_ref),
                    Output::Ud => Value::Real(row.ud),
                    Output::Uq => Value::Real(row.uq),
                    Output::S => Value::Real(row.s),
                    Output::EHat => Value::Real(row.e_hat),
                    Output::Saturated => Value::Boolean(row.saturated),
                    Output::Fault => Value::Integer(i32::from(row.fault.0)),
                }
            }
        }
    }

    /// `fmi2DoStep`: `h` must be a whole number of T_s and `t` the instance's time.
    pub fn do_step(&mut self, t: f64, h: f64) -> Res<()> {
        self.expect(&[Phase::Stepping], "fmi2DoStep")?;
        let ts = self.ts;
        if !(t.is_finite() && h.is_finite() && h > 0.0) {
            return error(format!("fmi2DoStep: currentCommunicationPoint = {t}, communicationStepSize = {h}: need finite values and h > 0"));
        }
        let now = self.time();
        if (t - now).abs() > 1e-6 * ts {
            return error(format!(
                "fmi2DoStep: currentCommunicationPoint = {t} s but the FMU is at t = {now} s"
            ));
        }
        let n = (h / ts).round();
        if n < 1.0 || (h / ts - n).abs() > 1e-6 {
            return error(format!(
                "fmi2DoStep: communicationStepSize = {h} s is not a whole number of the sample period T_s = {ts} s (the controller samples at T_s only)"
            ));
        }
        let mut inputs = [0.0; N_INPUTS];
        for (slot, i) in inputs.iter_mut().zip(INPUTS) {
            *slot = self.input(i);
        }
        let samples = n as u64;
        if let Err(message) = self.advance(&inputs, samples) {
            self.s.phase = Phase::Failed;
            return error(format!("fmi2DoStep at t = {now} s: {message}"));
        }
        Ok(())
    }

    /// `samples` samples with `inputs` held.
    fn advance(&mut self, inputs: &[f64; N_INPUTS], samples: u64) -> Result<(), String> {
        let reference_override = self.flag(Role::ReferenceOverride) == Value::Boolean(true);
        let mode = self.flag(Role::CommandMode);
        let r = Reference {
            theta: inputs[Input::ThetaRef as usize],
            omega: inputs[Input::OmegaRef as usize],
            alpha: inputs[Input::AlphaRef as usize],
        };
        let run = self.s.run.as_mut().ok_or("not initialised")?;
        match run {
            Run::Controller { ctrl, cmd, tel } => {
                let m = Measurement {
                    theta: inputs[Input::Theta as usize],
                    omega: inputs[Input::Omega as usize],
                    currents: None,
                };
                for _ in 0..samples {
                    *cmd = ctrl.update(&r, &m);
                    *tel = ctrl.telemetry();
                    self.s.k += 1;
                }
            }
            Run::Closed(st) => {
                let iq = inputs[Input::IqIn as usize];
                let input = StepInput {
                    reference: reference_override.then_some(r),
                    load_torque: inputs[Input::LoadTorque as usize],
                    command: match mode {
                        Value::Integer(1) => CommandOverride::Replace(iq),
                        Value::Integer(2) => CommandOverride::Add(iq),
                        _ => CommandOverride::None,
                    },
                };
                for _ in 0..samples {
                    st.step(&input, &mut NullSink).map_err(|e| e.to_string())?;
                    self.s.k += 1;
                }
            }
        }
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Res<()> {
        self.expect(&[Phase::Stepping, Phase::Failed], "fmi2Terminate")?;
        self.s.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the state after `fmi2Instantiate`.
    pub fn reset(&mut self) {
        self.s = Snapshot {
            phase: Phase::Instantiated,
            values: start_values(&self.vars),
            start_time: 0.0,
            k: 0,
            run: None,
        };
    }

    /// `fmi2GetFMUstate`.
    pub fn get_state(&self) -> Res<Snapshot> {
        self.expect(
            &[Phase::Instantiated, Phase::Initialization, Phase::Stepping, Phase::Terminated],
            "fmi2GetFMUstate",
        )?;
        Ok(self.s.clone())
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, s: &Snapshot) -> Res<()> {
        if s.values.len() != self.vars.len() {
            return error("fmi2SetFMUstate: the state is from another FMU");
        }
        self.s = s.clone();
        Ok(())
    }

    /// `fmi2SerializeFMUstate`: magic, layout version, total length, GUID, phase, start
    /// time, sample count, the variables' values, and the running model's state words
    /// ([`Stateful`]: plant, sensors, supervisor, controller; never its configuration, which
    /// the FMU rebuilds from its parameters). The size depends on the FMU and the phase only,
    /// never on the number of steps taken.
    pub fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        put_u64(&mut b, 0); // total length, filled in below
        put_u64(&mut b, self.fmu.guid.len() as u64);
        b.extend_from_slice(self.fmu.guid.as_bytes());
        b.push(match s.phase {
            Phase::Instantiated => 0,
            Phase::Initialization => 1,
            Phase::Stepping => 2,
            Phase::Terminated => 3,
            Phase::Failed => 4,
        });
        put_u64(&mut b, s.start_time.to_bits());
        put_u64(&mut b, s.k);
        put_u64(&mut b, s.values.len() as u64);
        for v in &s.values {
            let (tag, bits) = match *v {
                Value::Real(x) => (0u8, x.to_bits()),
                Value::Integer(i) => (1, i64::from(i) as u64),
                Value::Boolean(x) => (2, u64::from(x)),
            };
            b.push(tag);
            put_u64(&mut b, bits);
        }
        let words = s.run.as_ref().map(Run::save).unwrap_or_default();
        put_u64(&mut b, words.len() as u64);
        for w in words {
            put_u64(&mut b, w);
        }
        let n = b.len() as u64;
        b[12..20].copy_from_slice(&n.to_le_bytes());
        b
    }

    /// `fmi2DeSerializeFMUstate`: checks the header (magic, version, length, GUID), the
    /// values (types; no NaN, finite inputs), then builds the model from the parameters
    /// and writes the state words into it, each checked (reals of the state
    /// finite, flags 0 or 1, counts in range; exactly this FMU's number of words). Any
    /// violation is refused with its reason; nothing is kept of a refused state.
    pub fn deserialize(&self, bytes: &[u8]) -> Res<Snapshot> {
        let bad = |what: &str| Refused {
            status: Refusal::Error,
            message: format!("fmi2DeSerializeFMUstate: not a valid state of this FMU: {what}"),
        };
        let short = || bad(&format!("too short ({} bytes)", bytes.len()));
        let mut r = Reader { b: bytes };
        if r.take(8).ok_or_else(short)? != MAGIC {
            return Err(bad("bad magic (not a serialised pmsm fmu state)"));
        }
        let version = u32::from_le_bytes(r.take(4).ok_or_else(short)?.try_into().expect("4"));
        if version != VERSION {
            return Err(bad(&format!(
                "layout version {version}, this FMU reads version {VERSION}"
            )));
        }
        let n = r.u64().ok_or_else(short)?;
        if n != bytes.len() as u64 {
            return Err(bad(&format!("{} bytes, but its header says {n}", bytes.len())));
        }
        let n = r.u64().ok_or_else(short)? as usize;
        if r.take(n).ok_or_else(short)? != self.fmu.guid.as_bytes() {
            return Err(bad("made by an FMU with another GUID"));
        }
        let phase = match r.take(1).ok_or_else(short)?[0] {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::Stepping,
            3 => Phase::Terminated,
            p => return Err(bad(&format!("phase {p}"))),
        };
        let start_time = f64::from_bits(r.u64().ok_or_else(short)?);
        if !start_time.is_finite() {
            return Err(bad(&format!("start time {start_time}")));
        }
        let k = r.u64().ok_or_else(short)?;
        let nv = r.u64().ok_or_else(short)? as usize;
        if nv != self.vars.len() {
            return Err(bad(&format!("{nv} variables, this FMU has {}", self.vars.len())));
        }
        let mut values = Vec::with_capacity(nv);
        for v in &self.vars {
            let tag = r.take(1).ok_or_else(short)?[0];
            let bits = r.u64().ok_or_else(short)?;
            values.push(match (tag, v.ty) {
                (0, Ty::Real) => {
                    let x = f64::from_bits(bits);
                    if x.is_nan() || (v.causality == Causality::Input && !x.is_finite()) {
                        return Err(bad(&format!("{} = {x}", v.name)));
                    }
                    Value::Real(x)
                }
                (1, Ty::Integer) => Value::Integer(
                    i32::try_from(bits as i64).map_err(|_| bad(&format!("{} = {bits}", v.name)))?,
                ),
                (2, Ty::Boolean) if bits <= 1 => Value::Boolean(bits != 0),
                _ => return Err(bad(&format!("value of {} (tag {tag}, {bits:#x})", v.name))),
            });
        }
        let nw = r.u64().ok_or_else(short)?;
        let words: Vec<u64> = (0..nw)
            .map(|_| r.u64())
            .collect::<Option<_>>()
            .ok_or_else(|| bad(&format!("{nw} state words announced, fewer present")))?;
        if !r.b.is_empty() {
            return Err(bad("trailing bytes"));
        }
        let mut fresh = Instance {
            fmu: self.fmu.clone(),
            vars: self.vars.clone(),
            ts: self.ts,
            s: Snapshot { phase: Phase::Instantiated, values, start_time, k, run: None },
        };
        if matches!(phase, Phase::Stepping | Phase::Terminated) {
            // The model as fmi2ExitInitializationMode builds it from these parameters (an
            // invalid one is refused there), then its state from the words.
            let mut run = fresh.build().map_err(|e| bad(&e.message))?;
            let expected = run.save().len();
            if words.len() != expected {
                return Err(bad(&format!(
                    "{} state words, this FMU's model has {expected}",
                    words.len()
                )));
            }
            let mut restorer = Restorer { words: &words, at: 0, error: None };
            run.visit_state(&mut restorer);
            if let Some(e) = restorer.error {
                return Err(bad(&e));
            }
            if let Run::Closed(st) = &run {
                if st.tick() != k {
                    return Err(bad(&format!(
                        "sample count {k}, but the loop is at {}",
                        st.tick()
                    )));
                }
            }
            fresh.s.run = Some(run);
        } else if !words.is_empty() {
            return Err(bad(&format!("{} state words before initialisation", words.len())));
        }
        fresh.s.phase = phase;
        Ok(fresh.s)
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.time()
    }
}

/// The inputs in slot order.
const INPUTS: [Input; N_INPUTS] = [
    Input::ThetaRef,
    Input::OmegaRef,
    Input::AlphaRef,
    Input::Theta,
    Input::Omega,
    Input::LoadTorque,
    Input::IqIn,
];

/// Start values (outputs: a placeholder of their type, never read).
fn start_values(vars: &[Variable]) -> Vec<Value> {
    vars.iter()
        .map(|v| {
            v.start.unwrap_or(match v.ty {
                Ty::Real => Value::Real(0.0),
                Ty::Integer => Value::Integer(0),
                Ty::Boolean => Value::Boolean(false),
            })
        })
        .collect()
}

fn put_u64(b: &mut Vec<u8>, x: u64) {
    b.extend_from_slice(&x.to_le_bytes());
}

/// Reads a serialised state.
struct Reader<'a> {
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.b.len() < n {
            return None;
        }
        let (head, tail) = self.b.split_at(n);
        self.b = tail;
        Some(head)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8).map(|s| u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Fmu, Part};
    use pmsm_sim::{Row, SimConfig, Sink};

    struct Rows(Vec<Row>);
    impl Sink for Rows {
        fn record(&mut self, row: &Row) {
            self.0.push(*row);
        }
    }

    fn fig3(duration: f64) -> SimConfig {
        let mut cfg: SimConfig =
            toml::from_str(include_str!("../../../scenarios/fig3.toml")).unwrap();
        cfg.timing.duration = duration;
        cfg
    }

    fn started(fmu: &Fmu) -> Instance {
        let mut i = Instance::new(&fmu.resource(), &fmu.guid).unwrap();
        i.setup_experiment(0.0, None).unwrap();
        i.enter_initialization().unwrap();
        i.exit_initialization().unwrap();
        i
    }

    fn vr(i: &Instance, name: &str) -> u32 {
        i.vars.iter().position(|v| v.name == name).unwrap() as u32
    }

    #[test]
    fn the_closed_loop_instance_reproduces_the_run_sample_for_sample() {
        let cfg = fig3(0.6);
        let sim = Simulation::new(cfg.clone()).unwrap();
        let mut rows = Rows(Vec::new());
        sim.run(&mut sim.controller(3).unwrap(), &mut rows).unwrap();
        let fmu = Fmu::new(cfg, "adaptive", Part::ClosedLoop).unwrap();
        let mut i = started(&fmu);
        let theta = vr(&i, "theta");
        for (k, row) in rows.0.iter().enumerate() {
            assert_eq!(i.get(theta, Ty::Real, "get").unwrap(), Value::Real(row.theta), "tick {k}");
            i.do_step(k as f64 * 1e-4, 1e-4).unwrap();
        }
    }

    fn fig3_drive(duration: f64) -> SimConfig {
        let mut cfg: SimConfig =
            toml::from_str(include_str!("../../../scenarios/fig3-drive.toml")).unwrap();
        cfg.timing.duration = duration;
        cfg
    }

    /// Every output's value (bits), after `n` steps of 1 or 2 samples with inputs that vary.
    fn run(i: &mut Instance, n: usize) -> Vec<Vec<u64>> {
        let inputs: Vec<u32> = (0..i.vars.len() as u32)
            .filter(|&vr| i.vars[vr as usize].causality == Causality::Input)
            .collect();
        let outputs: Vec<(u32, Ty)> = (0..i.vars.len() as u32)
            .filter_map(|vr| {
                let v = &i.vars[vr as usize];
                matches!(v.role, Role::Output(_)).then_some((vr, v.ty))
            })
            .collect();
        let part = i.fmu.part;
        (0..n)
            .map(|j| {
                let k = i.s.k;
                let x = (k as f64 * 0.37).sin();
                let values: Vec<Value> = inputs
                    .iter()
                    .enumerate()
                    .map(|(n, _)| match part {
                        // theta_ref, omega_ref, alpha_ref, theta, omega: a tracking error of
                        // a few 0.01 rad (s of a few rad/s, beyond the adaptive dead zone,
                        // i_q* below the 11.1 A limit, so Ê grows)
                        Part::Controller => {
                            let th = 1e-3 * k as f64;
                            Value::Real([th + 0.02 + 0.01 * x, 0.0, 0.0, th, 0.1][n])
                        }
                        // a small extra load torque (the 4th input), the rest 0
                        Part::ClosedLoop => Value::Real(if n == 3 { 0.1 * x } else { 0.0 }),
                    })
                    .collect();
                i.set(&inputs, &values, "set").unwrap();
                let h = if j % 3 == 0 { 2e-4 } else { 1e-4 };
                i.do_step(i.time(), h).unwrap();
                outputs
                    .iter()
                    .map(|&(vr, ty)| match i.get(vr, ty, "get").unwrap() {
                        Value::Real(x) => x.to_bits(),
                        Value::Integer(n) => n as u64,
                        Value::Boolean(b) => u64::from(b),
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_serialised_state_is_the_real_state_of_fixed_size_and_continues_exactly() {
        for (cfg, part) in [
            (fig3(1.0), Part::ClosedLoop),
            (fig3_drive(1.0), Part::ClosedLoop),
            (fig3(1.0), Part::Controller),
            (fig3_drive(1.0), Part::Controller),
        ] {
            let fmu = Fmu::new(cfg, "adaptive", part).unwrap();
            let mut i = started(&fmu);
            let early = i.serialize(&i.get_state().unwrap());
            run(&mut i, 700);
            let state = i.get_state().unwrap();
            let bytes = i.serialize(&state);
            // Fixed size: the same after 0 and 700 steps (~1000 samples).
            assert_eq!(bytes.len(), early.len(), "{part:?}");
            let ahead = run(&mut i, 300);
            // Set state in the same instance, and deserialise into a fresh one (instantiated
            // only): the same continuation, bit for bit.
            i.set_state(&state).unwrap();
            assert_eq!(run(&mut i, 300), ahead, "{part:?}: set state");
            let mut fresh = Instance::new(&fmu.resource(), &fmu.guid).unwrap();
            let restored = fresh.deserialize(&bytes).unwrap();
            fresh.set_state(&restored).unwrap();
            assert_eq!(fresh.phase(), Phase::Stepping);
            assert_eq!(run(&mut fresh, 300), ahead, "{part:?}: deserialised");
            // And the state is not the initial one: a fresh start does not continue so.
            let mut cold = started(&fmu);
            cold.s.k = state.k;
            if part == Part::Controller {
                assert!(run(&mut cold, 300) != ahead, "{part:?}: the state made no difference");
            }
        }
    }

    #[test]
    fn a_corrupt_serialised_state_is_refused_with_its_reason() {
        let fmu = Fmu::new(fig3_drive(1.0), "adaptive", Part::ClosedLoop).unwrap();
        let mut i = started(&fmu);
        run(&mut i, 50);
        let good = i.serialize(&i.get_state().unwrap());
        let words = i.s.run.as_ref().unwrap().save().len();
        let refused = |b: &[u8]| i.deserialize(b).unwrap_err().message;
        assert!(i.deserialize(&good).is_ok());
        let mut v = good.clone();
        v[8] = 1; // layout version 1 (the old replay log)
        assert!(
            refused(&v).contains("layout version 1, this FMU reads version 2"),
            "{}",
            refused(&v)
        );
        assert!(refused(&good[..good.len() - 8]).contains("bytes, but its header says"));
        assert!(refused(&good[..5]).contains("too short"));
        let mut v = good.clone();
        v.push(0);
        assert!(refused(&v).contains("header says"));
        // θ (word 1, after k) replaced by NaN, then by +inf.
        let at = good.len() - words * 8 + 8;
        for bad in [f64::NAN, f64::INFINITY] {
            let mut v = good.clone();
            v[at..at + 8].copy_from_slice(&bad.to_bits().to_le_bytes());
            let m = refused(&v);
            assert!(m.contains("state variable theta (word 1) is"), "{m}");
        }
        // One state word fewer, with the lengths made consistent: a layout mismatch.
        let mut v = good[..good.len() - 8].to_vec();
        let n = v.len() as u64;
        v[12..20].copy_from_slice(&n.to_le_bytes());
        let start = v.len() - (words - 1) * 8;
        v[start - 8..start].copy_from_slice(&(words as u64 - 1).to_le_bytes());
        let m = refused(&v);
        assert!(
            m.contains(&format!("{} state words, this FMU's model has {words}", words - 1)),
            "{m}"
        );
        // A state of another FMU.
        let other = Fmu::new(fig3_drive(1.0), "CVSC", Part::ClosedLoop).unwrap();
        let o = started(&other);
        assert!(refused(&o.serialize(&o.get_state().unwrap())).contains("another GUID"));
    }
}
