//! The sampled-data loop.
//!
//! Per position sample k (t = k·T_s, an integer tick count, so time never drifts):
//!
//! 1. apply the events due at k ([`crate::events`]);
//! 2. sample the plant through the sensors → measurement (θ, ω, and in dq mode i_d, i_q);
//! 3. evaluate the reference θ_d(t), θ̇_d(t), θ̈_d(t);
//! 4. the controller computes i_q*; the drive's current limit clips it;
//! 5. the row is handed to the sink (plant state at t, the command as sent to the current
//!    source or current loop after both limits, [`Row::iq_ref`]); if the controller raised
//!    a fault at this sample the run stops here with [`SimError::ControllerFault`] at t
//!    (the faulted row is the last one the sink sees);
//! 6. integrate the plant over [t, t + T_s) with the command held (zero-order hold):
//!    * ideal mode: `substeps` RK4 steps with i_q = i_q* held;
//!    * dq mode: `rate_multiple` current-loop samples, each computing (u_d, u_q) from the
//!      measured currents (applied at once, or one current sample later with `delay`),
//!      limited to the inverter's `v_dc/√3`, then `substeps/rate_multiple` RK4 steps;
//! 7. check for divergence (non-finite state or a runaway bound) → [`SimError::Diverged`]
//!    with t = (k + 1)·T_s.

use crate::config::{CurrentMode, RunawayLimits, SimConfig};
use crate::controller::AnyController;
use crate::error::SimError;
use crate::events::Action;
use crate::metrics::{Metrics, MetricsSink};
use crate::plant::{DqState, PlantParams};
use crate::sensors::SensorState;
use crate::sink::{Row, RunInfo, Sink};
use crate::trace::Trace;
use pmsm_control::{
    clamp_or, Command, CurrentLoop, Dq, Fault, Measurement, PositionController, Reference,
    ReferenceGenerator, Telemetry,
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

/// A validated scenario, ready to run any number of times.
#[derive(Clone, Debug)]
pub struct Simulation {
    cfg: SimConfig,
    schedule: Vec<(u64, Action)>,
}

impl Simulation {
    /// Validates `cfg` ([`SimConfig::validate`]) and prepares the event schedule.
    pub fn new(cfg: SimConfig) -> Result<Self, SimError> {
        cfg.validate()?;
        let base = PlantParams::new(&cfg.motor, cfg.friction.clone(), cfg.load.torque);
        let order = crate::events::schedule(&cfg.events, cfg.timing.ts, &base)?;
        let schedule = order.iter().map(|&(k, i)| (k, cfg.events[i].action)).collect();
        Ok(Self { cfg, schedule })
    }

    /// The validated configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Builds controller `i` of the scenario (fresh state).
    pub fn controller(&self, i: usize) -> Result<AnyController, SimError> {
        let c = self.cfg.controllers.get(i).ok_or_else(|| {
            SimError::invalid("controllers", format!("no controller with index {i}"))
        })?;
        c.build(self.cfg.timing.ts, &format!("controllers[{i}]"))
    }

    /// The scenario's reference generator.
    pub fn reference(&self) -> Result<ReferenceGenerator<f64>, SimError> {
        ReferenceGenerator::new(self.cfg.reference)
            .map_err(|e| SimError::from_control("reference", e))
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
    /// row to `sink`. Generic over all three, so the loop is monomorphised and inlined.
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
        let cfg = &self.cfg;
        let ts = cfg.timing.ts;
        let n = cfg.n_ticks();
        let mut p = PlantParams::new(&cfg.motor, cfg.friction.clone(), cfg.load.torque);
        let mut sensors = SensorState::new(&cfg.sensors, &cfg.noise, ts)?;
        sink.begin(&RunInfo { ts, n_ticks: n });
        let mut events = self.schedule.iter().peekable();
        let nsub = cfg.timing.substeps;
        let h = ts / nsub as f64;
        let lim = &cfg.limits;
        let mut supervisor = match cfg.supervisor {
            Some(sc) => Some(
                pmsm_control::Supervisor::new(sc, ts)
                    .map_err(|e| SimError::from_control("supervisor", e))?,
            ),
            None => None,
        };

        match &cfg.current {
            CurrentMode::Ideal(ideal) => {
                let imax = ideal.limit.unwrap_or(f64::INFINITY);
                let exact = cfg.timing.integrator == crate::config::Integrator::Exact;
                let mut zoh = p.zoh(ts);
                let mut x = [cfg.initial.theta, cfg.initial.omega];
                for k in 0..n {
                    let t = k as f64 * ts;
                    let mut event = false;
                    while let Some(&(_, a)) = events.next_if(|&&(ke, _)| ke <= k) {
                        a.apply(&mut p);
                        event = true;
                    }
                    let (theta_m, omega_m) = sensors.position(x[0], x[1]);
                    let r = reference.at(t);
                    let meas = Measurement { theta: theta_m, omega: omega_m, currents: None };
                    let cmd = supervise(&mut supervisor, &r, &meas, controller.update(&r, &meas));
                    let sent = Sent::new(&cmd, imax);
                    let iq = sent.iq_ref;
                    let at = At { k, t, event, r: &r, m: &meas };
                    let tel = controller.telemetry();
                    sink.record(&row(&at, &sent, &tel, [x[0], x[1], 0.0, iq], NO_VOLTAGE, &p));
                    if !sent.fault.is_none() {
                        return Err(faulted(t, sent.fault));
                    }
                    if exact {
                        if event {
                            zoh = p.zoh(ts); // J or B may have changed
                        }
                        zoh.step(&p, &mut x, iq);
                    } else {
                        p.step_ideal(&mut x, iq, h, nsub);
                    }
                    diverged(lim, (k + 1) as f64 * ts, x[0], x[1], 0.0, 0.0)?;
                }
                Ok(RunEnd {
                    state: DqState { theta: x[0], omega: x[1], id: 0.0, iq: 0.0 },
                    params: p,
                    ticks: n,
                })
            }
            CurrentMode::Dq(dq) => {
                let m = dq.rate_multiple;
                let sub = nsub / m;
                let mut cl = CurrentLoop::new(dq.current_loop, ts / m as f64)
                    .map_err(|e| SimError::from_control("current.current_loop", e))?;
                let imax = dq.limit.unwrap_or(f64::INFINITY);
                let vmax = dq.v_dc / 3f64.sqrt();
                let mut x = [cfg.initial.theta, cfg.initial.omega, 0.0, 0.0];
                let mut pending = Dq::default();
                for k in 0..n {
                    let t = k as f64 * ts;
                    let mut event = false;
                    while let Some(&(_, a)) = events.next_if(|&&(ke, _)| ke <= k) {
                        a.apply(&mut p);
                        event = true;
                    }
                    let (theta_m, omega_m) = sensors.position(x[0], x[1]);
                    let mut i_m = sensors.currents(x[2], x[3]);
                    let r = reference.at(t);
                    let meas = Measurement { theta: theta_m, omega: omega_m, currents: Some(i_m) };
                    let cmd = supervise(&mut supervisor, &r, &meas, controller.update(&r, &meas));
                    let sent = Sent::new(&cmd, imax);
                    let i_ref = Dq { d: 0.0, q: sent.iq_ref };
                    for j in 0..m {
                        if j > 0 {
                            i_m = sensors.currents(x[2], x[3]);
                        }
                        let v = cl.update(i_ref, i_m, omega_m).u;
                        let v = inverter(v, vmax);
                        let u = if dq.delay { std::mem::replace(&mut pending, v) } else { v };
                        if j == 0 {
                            let at = At { k, t, event, r: &r, m: &meas };
                            let tel = controller.telemetry();
                            sink.record(&row(&at, &sent, &tel, x, u, &p));
                            if !sent.fault.is_none() {
                                return Err(faulted(t, sent.fault));
                            }
                        }
                        p.step_dq(&mut x, u, h, sub);
                    }
                    diverged(lim, (k + 1) as f64 * ts, x[0], x[1], x[2], x[3])?;
                }
                Ok(RunEnd {
                    state: DqState { theta: x[0], omega: x[1], id: x[2], iq: x[3] },
                    params: p,
                    ticks: n,
                })
            }
        }
    }

    /// Like [`Simulation::run_trace`] with another reference: runs controller `i` and returns its full trace (decimated per `output.decimation`)
    /// and its metrics (from the streaming sink, i.e. over every sample).
    pub fn run_trace_with<R: ReferenceSource + ?Sized>(
        &self,
        reference: &mut R,
        i: usize,
    ) -> Result<(Trace, Metrics), SimError> {
        let mut c = self.controller(i)?;
        let mut sink =
            (Trace::new(self.cfg.output.decimation), MetricsSink::new(self.cfg.metrics.clone()));
        self.run_with_reference(reference, &mut c, &mut sink)?;
        Ok((sink.0, sink.1.finish()))
    }

    /// Like [`Simulation::run_metrics`] with another reference.
    pub fn run_metrics_with<R: ReferenceSource + ?Sized>(
        &self,
        reference: &mut R,
        i: usize,
    ) -> Result<Metrics, SimError> {
        let mut c = self.controller(i)?;
        let mut sink = MetricsSink::new(self.cfg.metrics.clone());
        self.run_with_reference(reference, &mut c, &mut sink)?;
        Ok(sink.finish())
    }
}

/// The voltages of an ideal-mode row: not applicable.
const NO_VOLTAGE: Dq<f64> = Dq { d: f64::NAN, q: f64::NAN };

/// The command as sent to the current source or current loop: the controller's output after
/// the drive's current limit `imax` (A; ∞ without one).
#[derive(Clone, Copy, Debug)]
struct Sent {
    /// Sent command, A (NaN → 0).
    iq_ref: f64,
    /// Clipped by the controller's own limit or by the drive's.
    saturated: bool,
    /// The controller's fault bits.
    fault: Fault,
}

impl Sent {
    #[inline(always)]
    fn new(cmd: &Command<f64>, imax: f64) -> Self {
        Sent {
            iq_ref: clamp_or(cmd.iq_ref, -imax, imax, 0.0),
            saturated: cmd.saturated || cmd.iq_ref.abs() > imax,
            fault: cmd.fault,
        }
    }
}

/// Where the loop is at a sample: index, time, events, and what the controller saw.
struct At<'a> {
    k: u64,
    t: f64,
    event: bool,
    r: &'a Reference<f64>,
    m: &'a Measurement<f64>,
}

/// The one place a [`Row`] is built (both current modes): the true state
/// `x` = (θ, ω, i_d, i_q) at t (ideal mode: i_d = 0, i_q = the sent command), the voltages
/// `u` applied from t (NaN in ideal mode), the plant's parameters in force.
#[inline(always)]
fn row(
    at: &At<'_>,
    sent: &Sent,
    tel: &Telemetry<f64>,
    x: [f64; 4],
    u: Dq<f64>,
    p: &PlantParams,
) -> Row {
    Row {
        k: at.k,
        t: at.t,
        theta_ref: at.r.theta,
        omega_ref: at.r.omega,
        theta: x[0],
        omega: x[1],
        theta_meas: at.m.theta,
        omega_meas: at.m.omega,
        iq_ref: sent.iq_ref,
        iq: x[3],
        id: x[2],
        ud: u.d,
        uq: u.q,
        s: tel.s.unwrap_or(f64::NAN),
        e_hat: tel.e_hat.unwrap_or(f64::NAN),
        u_eq: tel.u_eq.unwrap_or(f64::NAN),
        u_sw: tel.u_sw.unwrap_or(f64::NAN),
        u_ks: tel.u_ks.unwrap_or(f64::NAN),
        load_torque: p.load_torque,
        p_copper: 1.5 * p.r * (x[2] * x[2] + x[3] * x[3]),
        saturated: sent.saturated,
        fault: sent.fault,
        event: at.event,
    }
}

/// Passes the controller's command through the drive's supervisor, if there is one: a trip
/// (latched) forces the safe command and sets its fault bits, which stop the run.
#[inline(always)]
fn supervise(
    supervisor: &mut Option<pmsm_control::Supervisor<f64>>,
    r: &pmsm_control::Reference<f64>,
    m: &Measurement<f64>,
    cmd: pmsm_control::Command<f64>,
) -> pmsm_control::Command<f64> {
    match supervisor {
        None => cmd,
        Some(s) => {
            // The simulated drive delivers a fresh measurement every sample.
            s.check(r, m, true);
            s.gate(cmd)
        }
    }
}

/// The error that stops a run at the first faulted sample (off the hot path).
#[cold]
#[inline(never)]
fn faulted(t: f64, fault: Fault) -> SimError {
    SimError::controller_fault(t, fault)
}

/// Average-value inverter: the applied vector is the commanded one scaled into the circle
/// `|u| ≤ v_max = V_dc/√3` (the linear range of space-vector modulation; Holmes & Lipo,
/// *Pulse Width Modulation for Power Converters*, 2003, §6.4). NaN → 0.
#[inline(always)]
fn inverter(u: Dq<f64>, vmax: f64) -> Dq<f64> {
    let m2 = u.d * u.d + u.q * u.q;
    if m2 > vmax * vmax {
        let k = vmax / m2.sqrt();
        Dq { d: u.d * k, q: u.q * k }
    } else if m2.is_nan() {
        Dq::default()
    } else {
        u
    }
}

#[inline(always)]
fn diverged(
    lim: &RunawayLimits,
    t: f64,
    theta: f64,
    omega: f64,
    id: f64,
    iq: f64,
) -> Result<(), SimError> {
    // `!(a <= b)` is also true for NaN.
    if theta.abs() <= lim.theta
        && omega.abs() <= lim.omega
        && id.abs() <= lim.current
        && iq.abs() <= lim.current
    {
        return Ok(());
    }
    let message = if !(theta.is_finite() && omega.is_finite() && id.is_finite() && iq.is_finite()) {
        format!("non-finite state (theta = {theta}, omega = {omega}, id = {id}, iq = {iq})")
    } else if !(omega.abs() <= lim.omega) {
        format!("|omega| = {:.3e} rad/s > limits.omega = {:.3e}", omega.abs(), lim.omega)
    } else if !(theta.abs() <= lim.theta) {
        format!("|theta| = {:.3e} rad > limits.theta = {:.3e}", theta.abs(), lim.theta)
    } else {
        format!("|i| = {:.3e} A > limits.current = {:.3e}", id.abs().max(iq.abs()), lim.current)
    };
    Err(SimError::Diverged { time: t, message })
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
