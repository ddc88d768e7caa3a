//! The sampled-data loop: [`Simulation`] runs a scenario as a loop of
//! [`Stepper::step`](crate::Stepper::step) (what one position sample does is documented in
//! [`crate::stepper`]).

use crate::columns::{ColumnValues, Columns};
use crate::config::{CurrentMode, Integrator, SimConfig, ANTICOGGING_POINTS};
use crate::controller::AnyController;
use crate::error::SimError;
use crate::events::Action;
use crate::metrics::{Metrics, MetricsSink};
use crate::plant::{DqState, PlantParams};
use crate::sensors::SensorState;
use crate::sink::Sink;
use crate::stepper::{ModeState, StepInput, Stepper};
use crate::trace::Trace;
use pmsm_control::{
    AnticoggingTable, Command, Dq, Measurement, PositionController, Reference, ReferenceGenerator,
    Supervisor, Telemetry,
};

/// A source of the position reference at time t (s).
pub trait ReferenceSource {
    /// θ_d, θ̇_d, θ̈_d at `t`.
    fn at(&mut self, t: f64) -> Reference<f64>;
}

/// The controller core's generators (the scenario's `reference`).
impl ReferenceSource for ReferenceGenerator<f64> {
    #[inline(always)]
    fn at(&mut self, t: f64) -> Reference<f64> {
        ReferenceGenerator::at(self, t)
    }
}

impl<F: FnMut(f64) -> Reference<f64>> ReferenceSource for F {
    #[inline(always)]
    fn at(&mut self, t: f64) -> Reference<f64> {
        self(t)
    }
}

/// How a run ended (when it did not diverge).
#[derive(Clone, Debug, PartialEq)]
pub struct RunEnd {
    /// Plant state at t = n·T_s (after the last sample interval).
    pub state: DqState,
    /// True plant parameters at the end (after all events).
    pub params: PlantParams,
    /// Number of rows produced, n.
    pub ticks: u64,
}

/// A validated scenario, ready to run any number of times: the configuration and the
/// runtime parts built from it once, by [`Simulation::new`] (every run clones them).
#[derive(Clone, Debug)]
pub struct Simulation {
    cfg: SimConfig,
    schedule: Vec<(u64, Action)>,
    parts: Parts,
}

/// The runtime parts of a scenario, as a run starts (built once by [`Simulation::new`]; a
/// [`Stepper`] clones them).
#[derive(Clone, Debug)]
pub(crate) struct Parts {
    /// True plant parameters before any event (with the cogging model).
    pub(crate) plant: PlantParams,
    /// The drive's anticogging table.
    pub(crate) anticogging: Option<AnticoggingTable<f64, ANTICOGGING_POINTS>>,
    /// The sensors (encoder, speed estimator, noise, sensor faults).
    pub(crate) sensors: SensorState,
    /// The drive's supervisor.
    pub(crate) supervisor: Option<Supervisor<f64>>,
    /// The mode's initial state (plant state; the exact step or the current loop).
    pub(crate) mode: ModeState,
    /// The drive's current limit, A (∞ without one).
    pub(crate) imax: f64,
    /// The reference generator.
    reference: ReferenceGenerator<f64>,
    /// Every controller of the scenario, fresh.
    controllers: Vec<AnyController>,
}

impl Simulation {
    /// Validates `cfg` and builds its runtime parts (validating is building: this is the
    /// one place a scenario's controllers, reference, plant, sensors, supervisor, current
    /// loop and event schedule are made). The error names the dotted key path of the first
    /// bad value; the checks run in a fixed order (timing, motor, integrator, cogging,
    /// friction, load and initial state, current, sensors, noise, sensor faults, reference,
    /// supervisor, controllers, events, metrics, limits, output).
    pub fn new(cfg: SimConfig) -> Result<Self, SimError> {
        cfg.validate_timing()?;
        cfg.motor.validate("motor")?;
        cfg.validate_integrator()?;
        let anticogging = cfg.validate_cogging()?;
        let t = &cfg.timing;
        let (ts, h) = (t.ts, t.ts / t.substeps as f64);
        cfg.friction.validate("friction", h, cfg.motor.j)?;
        cfg.validate_load_initial()?;
        let current_loop = cfg.validate_current()?;
        let encoder = cfg.validate_sensors()?;
        cfg.validate_noise()?;
        for (i, f) in cfg.sensor_faults.iter().enumerate() {
            f.validate(&format!("sensor_faults[{i}]"))?;
        }
        let reference = ReferenceGenerator::new(cfg.reference)
            .map_err(|e| SimError::from_control("reference", e))?;
        cfg.validate_nyquist()?;
        let supervisor = match cfg.supervisor {
            Some(sc) => {
                Some(Supervisor::new(sc, ts).map_err(|e| SimError::from_control("supervisor", e))?)
            }
            None => None,
        };
        let controllers = cfg.validate_controllers()?;
        let mut plant = PlantParams::new(&cfg.motor, cfg.friction.clone(), cfg.load.torque);
        let schedule = cfg.validate_events(h, &plant)?;
        cfg.metrics.validate("metrics", ts)?;
        cfg.validate_limits_and_output()?;

        plant.cogging = cfg.cogging_model();
        let sensors = SensorState::new(encoder, &cfg.noise, &cfg.sensor_faults, ts);
        let (mode, imax) = match (&cfg.current, current_loop) {
            (CurrentMode::Ideal(ideal), _) => {
                let zoh = (t.integrator == Integrator::Exact).then(|| plant.zoh(ts));
                let x = [cfg.initial.theta, cfg.initial.omega];
                (ModeState::Ideal { x, zoh }, ideal.limit.unwrap_or(f64::INFINITY))
            }
            (CurrentMode::Dq(dq), Some(cl)) => {
                let m = dq.rate_multiple;
                let mode = ModeState::Dq {
                    x: [cfg.initial.theta, cfg.initial.omega, 0.0, 0.0],
                    cl,
                    pending: Dq::default(),
                    m,
                    sub: t.substeps / m,
                    exp: (t.integrator == Integrator::Exponential).then(|| plant.dq_exp(h)),
                    vmax: dq.v_dc / 3f64.sqrt(),
                    delay: dq.delay,
                };
                (mode, dq.limit.unwrap_or(f64::INFINITY))
            }
            (CurrentMode::Dq(_), None) => {
                return Err(SimError::invalid("current.current_loop", "was not built"))
            }
        };
        let parts =
            Parts { plant, anticogging, sensors, supervisor, mode, imax, reference, controllers };
        Ok(Self { cfg, schedule, parts })
    }

    /// The runtime parts as a run starts.
    pub(crate) fn parts(&self) -> &Parts {
        &self.parts
    }

    /// The validated configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Controller `i` of the scenario, fresh (a copy of the one built by
    /// [`Simulation::new`]).
    pub fn controller(&self, i: usize) -> Result<AnyController, SimError> {
        self.parts.controllers.get(i).cloned().ok_or_else(|| {
            SimError::invalid("controllers", format!("no controller with index {i}"))
        })
    }

    /// The scenario's reference generator (a copy of the one built by [`Simulation::new`]).
    pub fn reference(&self) -> Result<ReferenceGenerator<f64>, SimError> {
        Ok(self.parts.reference)
    }

    /// Runs only the first sample (t = 0) of controller `i`: `Err` with the
    /// [`SimError::ControllerFault`] at t = 0 if the controller faults there, before the
    /// plant has moved (an initial state or a reference beyond its input bounds, e.g. a
    /// 1e308 step): bad input a front end can refuse before any run. A divergence during
    /// the first sample's integration is not reported here (it is the run's failure).
    pub fn first_sample(&self, i: usize) -> Result<(), SimError> {
        let mut st = Stepper::new(self, self.controller(i)?, self.reference()?)?;
        match st.step(&StepInput::default(), &mut crate::sink::NullSink) {
            Ok(_) | Err(SimError::Diverged { .. }) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// Runs `controller` against the scenario (its own `reference`), handing every row to
    /// `sink`.
    pub fn run<C, S>(&self, controller: &mut C, sink: &mut S) -> Result<RunEnd, SimError>
    where
        C: PositionController<f64> + ?Sized,
        S: Sink + ?Sized,
    {
        let mut r = self.reference()?;
        self.run_with_reference(&mut r, controller, sink)
    }

    /// Runs controller `i` of the scenario: its trace (decimated per `output.decimation`)
    /// and its metrics (streaming, over every sample).
    pub fn run_trace(&self, i: usize) -> Result<(Trace, Metrics), SimError> {
        let mut r = self.reference()?;
        self.run_trace_with(&mut r, i)
    }

    /// Runs controller `i` of the scenario keeping only the metrics (flat memory).
    pub fn run_metrics(&self, i: usize) -> Result<Metrics, SimError> {
        let mut r = self.reference()?;
        self.run_metrics_with(&mut r, i)
    }

    /// Runs `controller` against the scenario with the reference `reference`, handing every
    /// row to `sink`: a loop of [`Stepper::step`] over the scenario's `n_ticks` samples.
    /// Generic over all three, so the loop is monomorphised and inlined.
    pub fn run_with_reference<R, C, S>(
        &self,
        reference: &mut R,
        controller: &mut C,
        sink: &mut S,
    ) -> Result<RunEnd, SimError>
    where
        R: ReferenceSource + ?Sized,
        C: PositionController<f64> + ?Sized,
        S: Sink + ?Sized,
    {
        let mut st = Stepper::new(self, ByRef(controller), ByRef(reference))?;
        let n = self.cfg.n_ticks();
        sink.begin(&st.info());
        st.run_ticks(n, sink)?;
        Ok(RunEnd { state: st.state(), params: st.params().clone(), ticks: n })
    }

    /// The event schedule: (sample index, action), in order of application.
    pub(crate) fn schedule(&self) -> &[(u64, Action)] {
        &self.schedule
    }

    /// Like [`Simulation::run_trace`] with another reference: runs controller `i` and returns its full trace (decimated per `output.decimation`)
    /// and its metrics (from the streaming sink, i.e. over every sample).
    pub fn run_trace_with<R: ReferenceSource + ?Sized>(
        &self,
        reference: &mut R,
        i: usize,
    ) -> Result<(Trace, Metrics), SimError> {
        let mut sink =
            (Trace::new(self.cfg.output.decimation), MetricsSink::new(self.cfg.metrics.clone()));
        self.run_controller(reference, i, &mut sink)?;
        Ok((sink.0, sink.1.finish()))
    }

    /// Runs controller `i` and returns only the metric `columns` (the others `None`), with a
    /// sink that computes no more than they need ([`MetricsSink::for_columns`]): the values
    /// of [`Columns::values`] of [`Simulation::run_metrics`], bit for bit.
    pub fn run_columns(&self, i: usize, columns: Columns) -> Result<ColumnValues, SimError> {
        let mut sink = MetricsSink::for_columns(self.cfg.metrics.clone(), columns);
        self.run_controller(&mut self.reference()?, i, &mut sink)?;
        Ok(sink.finish_columns())
    }

    /// Like [`Simulation::run_metrics`] with another reference.
    pub fn run_metrics_with<R: ReferenceSource + ?Sized>(
        &self,
        reference: &mut R,
        i: usize,
    ) -> Result<Metrics, SimError> {
        let mut sink = MetricsSink::new(self.cfg.metrics.clone());
        self.run_controller(reference, i, &mut sink)?;
        Ok(sink.finish())
    }
}

impl Simulation {
    /// Runs a fresh copy of controller `i` with `reference` into `sink`, its law matched
    /// once per run: each arm's loop calls that law directly (an [`AnyController`] would
    /// be matched twice per sample, for the command and for the telemetry).
    fn run_controller<R, S>(
        &self,
        reference: &mut R,
        i: usize,
        sink: &mut S,
    ) -> Result<RunEnd, SimError>
    where
        R: ReferenceSource + ?Sized,
        S: Sink + ?Sized,
    {
        match self.controller(i)? {
            AnyController::Cascade(mut c) => self.run_with_reference(reference, &mut c, sink),
            AnyController::Pid(mut c) => self.run_with_reference(reference, &mut c, sink),
            AnyController::SlidingMode(mut c) => self.run_with_reference(reference, &mut c, sink),
            AnyController::SuperTwisting(mut c) => self.run_with_reference(reference, &mut c, sink),
        }
    }
}

/// Validates `cfg` and runs `controller` on it into `sink` (one-shot form of
/// [`Simulation::new`] + [`Simulation::run`]; for many runs of one scenario build the
/// `Simulation` once).
pub fn run<C, S>(cfg: &SimConfig, controller: &mut C, sink: &mut S) -> Result<RunEnd, SimError>
where
    C: PositionController<f64> + ?Sized,
    S: Sink + ?Sized,
{
    Simulation::new(cfg.clone())?.run(controller, sink)
}

/// Lends a `&mut` controller or reference source (possibly unsized) to a [`Stepper`], which
/// owns its controller and source.
struct ByRef<'a, T: ?Sized>(&'a mut T);

impl<C: PositionController<f64> + ?Sized> PositionController<f64> for ByRef<'_, C> {
    #[inline(always)]
    fn update(&mut self, r: &Reference<f64>, m: &Measurement<f64>) -> Command<f64> {
        self.0.update(r, m)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
    #[inline(always)]
    fn telemetry(&self) -> Telemetry<f64> {
        self.0.telemetry()
    }
}

impl<R: ReferenceSource + ?Sized> ReferenceSource for ByRef<'_, R> {
    #[inline(always)]
    fn at(&mut self, t: f64) -> Reference<f64> {
        self.0.at(t)
    }
}
