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
use pmsm_control::{Command, Measurement, PositionController, Reference, Telemetry};
use pmsm_sim::{
    AnyController, CommandOverride, ControllerConfig, NullSink, Simulation, StepInput, Stepper,
};
use std::sync::Arc;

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

/// One logged `fmi2DoStep`: the inputs it held and how many samples it took, `count` times
/// in a row. The log is what a serialised state replays (the model is deterministic: seeded
/// noise, integer sample clock), shared between FMU states as a persistent list.
#[derive(Debug)]
struct LogNode {
    prev: Option<Arc<LogNode>>,
    inputs: [f64; N_INPUTS],
    samples: u64,
    count: u64,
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
    log: Option<Arc<LogNode>>,
}

/// An FMU instance.
#[derive(Debug)]
pub struct Instance {
    fmu: Fmu,
    vars: Vec<Variable>,
    ts: f64,
    s: Snapshot,
}

/// Magic and version of a serialised state.
const MAGIC: &[u8; 8] = b"PMSMFMU1";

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
        let s = Snapshot {
            phase: Phase::Instantiated,
            values,
            start_time: 0.0,
            k: 0,
            run: None,
            log: None,
        };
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
                match o {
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
        self.push_log(inputs, samples);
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

    fn push_log(&mut self, inputs: [f64; N_INPUTS], samples: u64) {
        if let Some(head) = self.s.log.as_mut().and_then(Arc::get_mut) {
            if head.inputs.map(f64::to_bits) == inputs.map(f64::to_bits) && head.samples == samples
            {
                head.count += 1;
                return;
            }
        }
        let prev = self.s.log.take();
        self.s.log = Some(Arc::new(LogNode { prev, inputs, samples, count: 1 }));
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
            log: None,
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

    /// `fmi2SerializeFMUstate`: GUID, phase, values, start time, and the log of steps that
    /// [`Instance::deserialize`] replays (exact: the model is deterministic).
    pub fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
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
        let mut nodes = Vec::new();
        let mut at = s.log.as_deref();
        while let Some(n) = at {
            nodes.push(n);
            at = n.prev.as_deref();
        }
        put_u64(&mut b, nodes.len() as u64);
        for n in nodes.iter().rev() {
            for x in n.inputs {
                put_u64(&mut b, x.to_bits());
            }
            put_u64(&mut b, n.samples);
            put_u64(&mut b, n.count);
        }
        b
    }

    /// `fmi2DeSerializeFMUstate`: rebuilds the state by replaying its log from the start.
    pub fn deserialize(&self, bytes: &[u8]) -> Res<Snapshot> {
        let bad = |what: &str| Refused {
            status: Refusal::Error,
            message: format!("fmi2DeSerializeFMUstate: not a state of this FMU ({what})"),
        };
        let mut r = Reader { b: bytes };
        if r.take(8).ok_or_else(|| bad("too short"))? != MAGIC {
            return Err(bad("bad magic"));
        }
        let n = r.u64().ok_or_else(|| bad("too short"))? as usize;
        if r.take(n).ok_or_else(|| bad("too short"))? != self.fmu.guid.as_bytes() {
            return Err(bad("other GUID"));
        }
        let phase = match r.take(1).ok_or_else(|| bad("too short"))?[0] {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::Stepping,
            3 => Phase::Terminated,
            4 => Phase::Failed,
            _ => return Err(bad("phase")),
        };
        let start_time = f64::from_bits(r.u64().ok_or_else(|| bad("too short"))?);
        let k = r.u64().ok_or_else(|| bad("too short"))?;
        let nv = r.u64().ok_or_else(|| bad("too short"))? as usize;
        if nv != self.vars.len() {
            return Err(bad("variable count"));
        }
        let mut values = Vec::with_capacity(nv);
        for v in &self.vars {
            let tag = r.take(1).ok_or_else(|| bad("too short"))?[0];
            let bits = r.u64().ok_or_else(|| bad("too short"))?;
            values.push(match (tag, v.ty) {
                (0, Ty::Real) => Value::Real(f64::from_bits(bits)),
                (1, Ty::Integer) => Value::Integer(bits as i64 as i32),
                (2, Ty::Boolean) => Value::Boolean(bits != 0),
                _ => return Err(bad("variable type")),
            });
        }
        let nodes = r.u64().ok_or_else(|| bad("too short"))?;
        let mut log = Vec::new();
        for _ in 0..nodes {
            let mut inputs = [0.0; N_INPUTS];
            for x in &mut inputs {
                *x = f64::from_bits(r.u64().ok_or_else(|| bad("too short"))?);
            }
            let samples = r.u64().ok_or_else(|| bad("too short"))?;
            let count = r.u64().ok_or_else(|| bad("too short"))?;
            log.push((inputs, samples, count));
        }
        if !r.b.is_empty() {
            return Err(bad("trailing bytes"));
        }
        let mut replay = Instance {
            fmu: self.fmu.clone(),
            vars: self.vars.clone(),
            ts: self.ts,
            s: Snapshot {
                phase: Phase::Instantiated,
                values,
                start_time,
                k: 0,
                run: None,
                log: None,
            },
        };
        if matches!(phase, Phase::Stepping | Phase::Terminated | Phase::Failed) {
            replay.s.run = Some(replay.build()?);
            for (inputs, samples, count) in log {
                for _ in 0..count {
                    // A logged step succeeded when it was taken, and replays identically;
                    // the last step of a failed state is not logged.
                    replay.advance(&inputs, samples).map_err(|e| bad(&e))?;
                    replay.push_log(inputs, samples);
                }
            }
        }
        if replay.s.k != k {
            return Err(bad("sample count"));
        }
        replay.s.phase = phase;
        Ok(replay.s)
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
}
