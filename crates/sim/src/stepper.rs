//! One position sample of the sampled-data loop as a reusable object: [`Stepper`].
//!
//! [`Simulation::run_with_reference`](crate::Simulation::run_with_reference) is a loop over
//! [`Stepper::step`]; co-simulation (the FMU), a gym environment or any host that advances
//! the scenario one T_s at a time uses the same step, so there is one copy of the loop body.
//!
//! Per position sample k (t = k·T_s, an integer tick count, so time never drifts):
//!
//! 1. apply the events due at k ([`crate::events`]);
//! 2. sample the plant through the sensors → measurement (θ, ω, and in dq mode i_d, i_q),
//!    with the sensor faults applied ([`crate::faults`]: a repeated sample is not fresh);
//! 3. evaluate the reference θ_d(t), θ̇_d(t), θ̈_d(t) (or take [`StepInput::reference`]);
//! 4. the controller computes i_q* ([`StepInput::command`] may replace it or add to it);
//!    the drive's anticogging table, if any, adds `−T̂_cog(θ_meas)/K̂_t`; the supervisor,
//!    if any, gates it; the drive's current limit clips it;
//! 5. the row is handed to the sink (plant state at t, the command as sent to the current
//!    source or current loop after both limits, [`Row::iq_ref`]); if the controller raised
//!    a fault at this sample the step stops here with [`SimError::ControllerFault`] at t
//!    (the faulted row is the last one the sink sees);
//! 6. integrate the plant over [t, t + T_s) with the command held (zero-order hold) and the
//!    load torque T_L + [`StepInput::load_torque`]:
//!    * ideal mode: `substeps` RK4 steps with i_q = i_q* held (or the exact ZOH step);
//!    * dq mode: `rate_multiple` current-loop samples, each computing (u_d, u_q) from the
//!      measured currents (applied at once, or one current sample later with `delay`),
//!      limited to the inverter's `v_dc/√3`, then `substeps/rate_multiple` RK4 steps (or
//!      exponential steps, [`crate::plant::DqExp`]);
//! 7. check for divergence (non-finite state or a runaway bound) → [`SimError::Diverged`]
//!    with t = (k + 1)·T_s.
//!
//! After an error the stepper is halted: every later [`Stepper::step`] returns that error.

use crate::config::{RunawayLimits, ANTICOGGING_POINTS};
use crate::error::SimError;
use crate::plant::{DqExp, DqState, PlantParams, Zoh};
use crate::run::{ReferenceSource, Simulation};
use crate::sensors::SensorState;
use crate::sink::{Row, RunInfo, Sink};
use pmsm_control::{
    clamp_or, AnticoggingTable, Command, CurrentLoop, Dq, Fault, Measurement, PositionController,
    Reference, ReferenceGenerator, StateVisitor, Stateful, Supervisor, Telemetry,
};
use std::borrow::Cow;

/// What a host may impose on one step besides the scenario. The default imposes nothing:
/// a step with `StepInput::default()` is exactly a sample of [`Simulation::run`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInput {
    /// Replaces the reference source's θ_d, θ̇_d, θ̈_d at this sample (the source is then
    /// not evaluated).
    pub reference: Option<Reference<f64>>,
    /// Load torque added to the scenario's T_L over this sample interval, N·m (shown in
    /// [`Row::load_torque`]).
    pub load_torque: f64,
    /// Replaces or offsets the controller's i_q* (before the supervisor and the drive's
    /// current limit).
    pub command: CommandOverride,
}

/// How [`StepInput::command`] combines with the controller's i_q*. The controller is updated
/// in every case (its state and telemetry evolve as usual).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum CommandOverride {
    /// The controller's command is used.
    #[default]
    None,
    /// i_q* = this value, A (the controller's own saturation flag is dropped).
    Replace(f64),
    /// i_q* = the controller's + this residual, A.
    Add(f64),
}

/// The mode-specific state of the loop. One per run: the size difference between the
/// variants costs nothing, boxing the large one would add an indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub(crate) enum ModeState {
    /// Ideal current source: x = (θ, ω).
    Ideal {
        /// Plant state.
        x: [f64; 2],
        /// Exact zero-order-hold step, if the integrator is `exact`.
        zoh: Option<Zoh>,
    },
    /// dq electrical dynamics under the current loop: x = (θ, ω, i_d, i_q).
    Dq {
        /// Plant state.
        x: [f64; 4],
        /// The current loop (runs `m` times per position sample).
        cl: CurrentLoop<f64>,
        /// The voltage computed one current sample ago (with `delay`).
        pending: Dq<f64>,
        /// Current-loop samples per position sample.
        m: u32,
        /// Plant steps (RK4 or exponential) per current-loop sample.
        sub: u32,
        /// The exponential step's constants, if the integrator is `exponential`.
        exp: Option<DqExp>,
        /// Inverter limit V_dc/√3, V.
        vmax: f64,
        /// One-current-sample computation delay.
        delay: bool,
    },
}

/// The scenario advanced one position sample T_s at a time by [`Stepper::step`] (see the
/// [module docs](self) for what a step does). Built from a validated [`Simulation`]
/// (borrowed, [`Stepper::new`], or owned, [`Stepper::owned`]), one controller `C` and a
/// reference source `R`; generic over both so the step is monomorphised and inlined.
#[derive(Clone, Debug)]
pub struct Stepper<'a, C, R = ReferenceGenerator<f64>> {
    sim: Cow<'a, Simulation>,
    controller: C,
    reference: R,
    /// True plant parameters in force (after the events applied so far).
    p: PlantParams,
    sensors: SensorState,
    supervisor: Option<Supervisor<f64>>,
    /// The drive's anticogging table.
    anticogging: Option<AnticoggingTable<f64, ANTICOGGING_POINTS>>,
    mode: ModeState,
    /// Index of the next event of the schedule to apply.
    next_event: usize,
    /// Its sample index (`u64::MAX` when none is left): the one per-sample event test.
    next_event_tick: u64,
    /// The next sample index k.
    k: u64,
    ts: f64,
    /// RK4 step h = T_s / substeps, s.
    h: f64,
    nsub: u32,
    /// The drive's current limit, A (∞ without one).
    imax: f64,
    /// The scenario's runaway bounds (a copy, read every sample).
    lim: RunawayLimits,
    /// The row of the last step (all NaN-free defaults before the first).
    last: Row,
    /// The error that halted the stepper.
    halted: Option<SimError>,
}

impl<C, R> Stepper<'static, C, R>
where
    C: PositionController<f64>,
    R: ReferenceSource,
{
    /// A stepper that owns its scenario (for hosts that keep it, e.g. an FMU instance).
    pub fn owned(sim: Simulation, controller: C, reference: R) -> Result<Self, SimError> {
        Self::from_cow(Cow::Owned(sim), controller, reference)
    }
}

impl<'a, C, R> Stepper<'a, C, R>
where
    C: PositionController<f64>,
    R: ReferenceSource,
{
    /// A stepper at k = 0 on `sim` (the initial state of the scenario), with `controller`
    /// (used as is: pass a fresh one for a fresh run) and `reference`.
    pub fn new(sim: &'a Simulation, controller: C, reference: R) -> Result<Self, SimError> {
        Self::from_cow(Cow::Borrowed(sim), controller, reference)
    }

    fn from_cow(sim: Cow<'a, Simulation>, controller: C, reference: R) -> Result<Self, SimError> {
        // Every part was built (and validated) once by `Simulation::new`: a run copies them.
        let parts = sim.parts();
        let timing = &sim.config().timing;
        let (ts, nsub) = (timing.ts, timing.substeps);
        Ok(Self {
            controller,
            reference,
            p: parts.plant.clone(),
            sensors: parts.sensors.clone(),
            supervisor: parts.supervisor,
            anticogging: parts.anticogging,
            mode: parts.mode.clone(),
            next_event: 0,
            next_event_tick: event_tick(sim.schedule(), 0),
            k: 0,
            ts,
            h: ts / nsub as f64,
            nsub,
            imax: parts.imax,
            lim: sim.config().limits.clone(),
            last: Row::default(),
            halted: None,
            sim,
        })
    }

    /// What a sink needs before the first row (T_s and the scenario's sample count).
    pub fn info(&self) -> RunInfo {
        RunInfo { ts: self.ts, n_ticks: self.sim.config().n_ticks() }
    }

    /// The scenario.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The next sample index k (= the number of steps taken).
    pub fn tick(&self) -> u64 {
        self.k
    }

    /// Time of the plant state, k·T_s, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.ts
    }

    /// True plant state at [`Stepper::time`]. Ideal mode has no current states: i_d = i_q = 0
    /// here (the applied i_q of the last interval is [`Row::iq`] of [`Stepper::row`]).
    pub fn state(&self) -> DqState {
        match &self.mode {
            ModeState::Ideal { x, .. } => DqState { theta: x[0], omega: x[1], id: 0.0, iq: 0.0 },
            ModeState::Dq { x, .. } => DqState { theta: x[0], omega: x[1], id: x[2], iq: x[3] },
        }
    }

    /// The measured θ (rad) and ω (rad/s) the controller gets at the next [`Stepper::step`]:
    /// the sensors (noise, encoder, speed estimator, sensor faults) read the plant state at
    /// [`Stepper::time`] on a copy of their state, so the next step is unchanged and reads
    /// the same values (events act on the plant's parameters only, never on the sensors).
    /// For hosts that run the controller outside (the FMU's `theta_meas`, `omega_meas`).
    pub fn next_measurement(&self) -> (f64, f64) {
        let x = self.state();
        let (theta, omega, _fresh) = self.sensors.clone().position(self.k, x.theta, x.omega);
        (theta, omega)
    }

    /// The reference θ_d, θ̇_d, θ̈_d the source gives at [`Stepper::time`], i.e. what the
    /// controller gets at the next [`Stepper::step`] without [`StepInput::reference`]
    /// (evaluated on a copy of the source).
    pub fn next_reference(&self) -> Reference<f64>
    where
        R: Clone,
    {
        self.reference.clone().at(self.time())
    }

    /// True plant parameters in force (after the events applied so far).
    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    /// The row of the last step ([`Row::default`] before the first).
    pub fn row(&self) -> &Row {
        &self.last
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The error that halted the stepper, if any.
    pub fn halted(&self) -> Option<&SimError> {
        self.halted.as_ref()
    }

    /// Advances one position sample T_s (see the [module docs](self)): the row of sample k
    /// goes to `sink` and is kept ([`Stepper::row`]); the plant state moves to (k + 1)·T_s.
    #[inline]
    pub fn step<S: Sink + ?Sized>(
        &mut self,
        input: &StepInput,
        sink: &mut S,
    ) -> Result<&Row, SimError> {
        if let Some(e) = &self.halted {
            return Err(e.clone());
        }
        self.advance(input, sink, true)?;
        Ok(&self.last)
    }

    /// [`Stepper::step`] `n` times with [`StepInput::default`], for
    /// [`Simulation::run_with_reference`]: the same samples, without the per-sample work a
    /// run loop does not need (the halted test, and keeping each row for [`Stepper::row`],
    /// which is left as it was: the rows go to `sink` only).
    pub(crate) fn run_ticks<S: Sink + ?Sized>(
        &mut self,
        n: u64,
        sink: &mut S,
    ) -> Result<(), SimError> {
        if let Some(e) = &self.halted {
            return Err(e.clone());
        }
        let input = StepInput::default();
        for _ in 0..n {
            self.advance(&input, sink, false)?;
        }
        Ok(())
    }

    /// Steps 1–7 of sample k, then k + 1 (on an error the stepper halts); `keep`: the row
    /// is also kept as [`Stepper::row`].
    #[inline(always)]
    fn advance<S: Sink + ?Sized>(
        &mut self,
        input: &StepInput,
        sink: &mut S,
        keep: bool,
    ) -> Result<(), SimError> {
        // 1. The events due at k (the schedule is read only at the tick of the next one).
        let mut event = false;
        if self.k >= self.next_event_tick {
            let schedule = self.sim.schedule();
            while let Some(&(ke, a)) = schedule.get(self.next_event) {
                if ke > self.k {
                    break;
                }
                a.apply(&mut self.p);
                self.next_event += 1;
                event = true;
            }
            self.next_event_tick = event_tick(schedule, self.next_event);
        }
        // The host's extra load over this interval only (the scenario's T_L is restored).
        let base = self.p.load_torque;
        if input.load_torque != 0.0 {
            self.p.load_torque = base + input.load_torque;
        }
        let res = self.sample_and_integrate(input, event, sink, keep);
        self.p.load_torque = base;
        match res {
            Ok(()) => {
                self.k += 1;
                Ok(())
            }
            Err(e) => Err(self.halt(e)),
        }
    }

    #[cold]
    #[inline(never)]
    fn halt(&mut self, e: SimError) -> SimError {
        self.halted = Some(e.clone());
        e
    }

    /// Steps 2–7 of sample k (without advancing k); `event`: an event took effect at k;
    /// `keep`: the row is kept as [`Stepper::row`].
    #[inline(always)]
    fn sample_and_integrate<S: Sink + ?Sized>(
        &mut self,
        input: &StepInput,
        event: bool,
        sink: &mut S,
        keep: bool,
    ) -> Result<(), SimError> {
        let k = self.k;
        let ts = self.ts;
        let t = tick_time(k, ts);
        let p = &mut self.p;
        let lim = &self.lim;
        match &mut self.mode {
            ModeState::Ideal { x, zoh } => {
                let (theta_m, omega_m, fresh) = self.sensors.position(k, x[0], x[1]);
                let r = match input.reference {
                    Some(r) => r,
                    None => self.reference.at(t),
                };
                let meas = Measurement { theta: theta_m, omega: omega_m, currents: None };
                let cmd = overridden(self.controller.update(&r, &meas), input.command);
                let cmd = anticog(&self.anticogging, theta_m, cmd);
                let cmd = supervise(&mut self.supervisor, &r, &meas, fresh, cmd);
                let sent = Sent::new(&cmd, self.imax);
                let iq = sent.iq_ref;
                let at = At { k, t, event, r: &r, m: &meas };
                let tel = self.controller.telemetry();
                let row = row(&at, &sent, &tel, [x[0], x[1], 0.0, iq], NO_VOLTAGE, p);
                sink.record(&row);
                if keep {
                    self.last = row;
                }
                if !sent.fault.is_none() {
                    return Err(faulted(t, sent.fault));
                }
                match zoh {
                    Some(z) => {
                        if event {
                            *z = p.zoh(ts); // J or B may have changed
                        }
                        p.step_ideal_zoh(z, x, iq, ts);
                    }
                    None => p.step_ideal(x, iq, self.h, self.nsub),
                }
                diverged(lim, tick_time(k + 1, ts), x[0], x[1], 0.0, 0.0)
            }
            ModeState::Dq { x, cl, pending, m, sub, exp, vmax, delay } => {
                if let (Some(e), true) = (exp.as_mut(), event) {
                    *e = p.dq_exp(self.h); // R, L, J may have changed
                }
                let (theta_m, omega_m, fresh) = self.sensors.position(k, x[0], x[1]);
                let mut i_m = self.sensors.currents(x[2], x[3]);
                let r = match input.reference {
                    Some(r) => r,
                    None => self.reference.at(t),
                };
                let meas = Measurement { theta: theta_m, omega: omega_m, currents: Some(i_m) };
                let cmd = overridden(self.controller.update(&r, &meas), input.command);
                let cmd = anticog(&self.anticogging, theta_m, cmd);
                let cmd = supervise(&mut self.supervisor, &r, &meas, fresh, cmd);
                let sent = Sent::new(&cmd, self.imax);
                let i_ref = Dq { d: 0.0, q: sent.iq_ref };
                // The RK4 step's parameter-only work once per sample, not per current sample.
                let rk4 = p.dq_rk4();
                for j in 0..*m {
                    if j > 0 {
                        i_m = self.sensors.currents(x[2], x[3]);
                    }
                    let v = cl.update(i_ref, i_m, omega_m).u;
                    let v = inverter(v, *vmax);
                    let u = if *delay { std::mem::replace(pending, v) } else { v };
                    if j == 0 {
                        let at = At { k, t, event, r: &r, m: &meas };
                        let tel = self.controller.telemetry();
                        let row = row(&at, &sent, &tel, *x, u, p);
                        sink.record(&row);
                        if keep {
                            self.last = row;
                        }
                        if !sent.fault.is_none() {
                            return Err(faulted(t, sent.fault));
                        }
                    }
                    match exp {
                        Some(e) => p.step_dq_exp(e, x, u, *sub),
                        None => rk4.step(x, u, self.h, *sub),
                    }
                }
                diverged(lim, tick_time(k + 1, ts), x[0], x[1], x[2], x[3])
            }
        }
    }
}

/// The dynamic state of the loop (for hosts that roll back: FMU states). Visited: the sample
/// index k, the plant state (θ, ω and, in dq mode, i_d, i_q, the current loop's integrators
/// and the delayed voltage), the sensors (noise generator, encoder, speed estimator), the
/// supervisor, the controller and the last row. Not visited, because they follow from the
/// scenario and k: the events applied so far (those due before k, re-applied in order to the
/// scenario's plant parameters, and the exact ZOH or exponential step recomputed from them),
/// and everything else the scenario fixes. The reference generator is a function of time. A halted
/// stepper's error is not part of the state (a restored stepper runs).
impl<C> Stateful for Stepper<'_, C, ReferenceGenerator<f64>>
where
    C: PositionController<f64> + Stateful,
{
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        v.word("k", &mut self.k, u64::MAX);
        let schedule = self.sim.schedule();
        self.next_event = schedule.iter().take_while(|(ke, _)| *ke < self.k).count();
        self.next_event_tick = event_tick(schedule, self.next_event);
        let mut p = self.sim.parts().plant.clone();
        for (_, a) in schedule.iter().take(self.next_event) {
            a.apply(&mut p);
        }
        match &mut self.mode {
            ModeState::Ideal { x, zoh } => {
                v.real("theta", &mut x[0]);
                v.real("omega", &mut x[1]);
                if let Some(z) = zoh {
                    *z = p.zoh(self.ts);
                }
            }
            ModeState::Dq { x, cl, pending, exp, .. } => {
                for (name, x) in ["theta", "omega", "i_d", "i_q"].into_iter().zip(x.iter_mut()) {
                    v.real(name, x);
                }
                if let Some(e) = exp {
                    *e = p.dq_exp(self.h);
                }
                cl.visit_state(v);
                v.real("pending.u_d", &mut pending.d);
                v.real("pending.u_q", &mut pending.q);
            }
        }
        self.p = p;
        self.sensors.visit_state(v);
        if let Some(s) = &mut self.supervisor {
            s.visit_state(v);
        }
        self.controller.visit_state(v);
        visit_row(v, &mut self.last);
    }
}

/// Every field of a row (the outputs of the last sample: NaN where not applicable).
fn visit_row(v: &mut dyn StateVisitor, r: &mut Row) {
    v.word("row.k", &mut r.k, u64::MAX);
    for (name, x) in [
        ("row.t", &mut r.t),
        ("row.theta_ref", &mut r.theta_ref),
        ("row.omega_ref", &mut r.omega_ref),
        ("row.theta", &mut r.theta),
        ("row.omega", &mut r.omega),
        ("row.theta_meas", &mut r.theta_meas),
        ("row.omega_meas", &mut r.omega_meas),
        ("row.iq_ref", &mut r.iq_ref),
        ("row.iq", &mut r.iq),
        ("row.id", &mut r.id),
        ("row.ud", &mut r.ud),
        ("row.uq", &mut r.uq),
        ("row.s", &mut r.s),
        ("row.e_hat", &mut r.e_hat),
        ("row.u_eq", &mut r.u_eq),
        ("row.u_sw", &mut r.u_sw),
        ("row.u_ks", &mut r.u_ks),
        ("row.load_torque", &mut r.load_torque),
        ("row.p_copper", &mut r.p_copper),
    ] {
        v.signal(name, x);
    }
    v.flag("row.saturated", &mut r.saturated);
    v.fault("row.fault", &mut r.fault);
    v.flag("row.event", &mut r.event);
}

/// The sample index of event `i` of `schedule` (`u64::MAX` past the last one).
fn event_tick(schedule: &[(u64, crate::events::Action)], i: usize) -> u64 {
    schedule.get(i).map_or(u64::MAX, |&(k, _)| k)
}

/// t = k·T_s: `k as f64 * ts`, bit for bit, with the one-instruction signed conversion for
/// every k below 2⁶³ (where `k as i64 as f64 == k as f64`: both round the same integer).
#[inline(always)]
fn tick_time(k: u64, ts: f64) -> f64 {
    match i64::try_from(k) {
        Ok(k) => k as f64 * ts,
        Err(_) => k as f64 * ts,
    }
}

/// The controller's command with the host's override applied.
#[inline(always)]
fn overridden(mut cmd: Command<f64>, o: CommandOverride) -> Command<f64> {
    match o {
        CommandOverride::None => {}
        CommandOverride::Replace(v) => {
            cmd.iq_ref = v;
            cmd.saturated = false;
        }
        CommandOverride::Add(v) => cmd.iq_ref += v,
    }
    cmd
}

/// The command with the drive's anticogging current `i_ac(θ_meas)` added (not to a
/// faulted, safe command).
#[inline(always)]
fn anticog(
    table: &Option<AnticoggingTable<f64, ANTICOGGING_POINTS>>,
    theta_m: f64,
    mut cmd: Command<f64>,
) -> Command<f64> {
    if let Some(t) = table {
        if cmd.fault.is_none() {
            cmd.iq_ref += t.current(theta_m);
        }
    }
    cmd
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

/// Passes the controller's command through the drive's supervisor, if there is one (its
/// watchdog counts the samples that are not `fresh`, [`crate::faults`]): a trip
/// (latched) forces the safe command and sets its fault bits, which stop the run.
#[inline(always)]
fn supervise(
    supervisor: &mut Option<pmsm_control::Supervisor<f64>>,
    r: &pmsm_control::Reference<f64>,
    m: &Measurement<f64>,
    fresh: bool,
    cmd: pmsm_control::Command<f64>,
) -> pmsm_control::Command<f64> {
    match supervisor {
        None => cmd,
        Some(s) => {
            // `fresh` is false only when a sensor fault repeated an old sample.
            s.check(r, m, fresh);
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
    Err(divergence(lim, t, theta, omega, id, iq))
}

/// The error of a state [`diverged`] found outside the limits (off the hot path, so the
/// per-sample check keeps no formatting code around).
#[cold]
#[inline(never)]
fn divergence(lim: &RunawayLimits, t: f64, theta: f64, omega: f64, id: f64, iq: f64) -> SimError {
    let message = if !(theta.is_finite() && omega.is_finite() && id.is_finite() && iq.is_finite()) {
        format!("non-finite state (theta = {theta}, omega = {omega}, id = {id}, iq = {iq})")
    } else if !(omega.abs() <= lim.omega) {
        format!("|omega| = {:.3e} rad/s > limits.omega = {:.3e}", omega.abs(), lim.omega)
    } else if !(theta.abs() <= lim.theta) {
        format!("|theta| = {:.3e} rad > limits.theta = {:.3e}", theta.abs(), lim.theta)
    } else {
        format!("|i| = {:.3e} A > limits.current = {:.3e}", id.abs().max(iq.abs()), lim.current)
    };
    SimError::Diverged { time: t, message }
}
