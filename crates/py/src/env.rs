//! The core of the Gymnasium environments (`pmsm_servo.gym`): N copies of a scenario, each
//! advanced one position sample per action by the simulator's own loop body
//! ([`pmsm_sim::Stepper`]), with the observation, reward and episode end computed here so
//! that a step costs one call from Python (and a vector step one call for all N plants).
//!
//! Definitions (documented for users in `pmsm_servo/gym.py`):
//! * action a ∈ [−1, 1] (clipped; NaN → 0): i_q* = a·I_max, or with an in-loop controller
//!   the residual i_q* = u_ctrl + a·I_max ([`CommandOverride::Replace`] / `Add`);
//! * observation: θ/θ_s, ω/ω_s, θ_d/θ_s, θ̇_d/ω_s, e/θ_s (+ i_d/I_max, i_q/I_max in a
//!   drive), the true plant state and the reference at the time of the next action;
//! * reward: −(e/θ_s)² − λ a², e at the start of the step; −penalty when terminated;
//! * terminated: the stepper stopped (divergence, controller fault, supervisor trip);
//!   truncated: k reached the scenario's sample count.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyReadwriteArray1, PyReadwriteArray2,
};
use pmsm_control::{Reference, ReferenceGenerator};
use pmsm_sim::{
    AnyController, CommandOverride, ControllerConfig, ControllerLaw, CurrentMode, NullSink,
    SimConfig, Simulation, StepInput, Stepper,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::scenario::Scenario;
use pmsm_crew::{AutoThreads, Crew};

/// I_max when the scenario has no current limit: 3× the rated current of the paper's
/// motor (2.5 N·m / 0.6732 N·m/A = 3.71 A), as in the fig3-drive scenario.
const DEFAULT_CURRENT_LIMIT: f64 = 11.1;

/// The parallel candidate of `threads = None` for `n` plants: every core
/// ([`std::thread::available_parallelism`]), but at most one thread per
/// [`AUTO_MIN_PLANTS_PER_THREAD`] plants; 1 (always serial) below 2 threads.
fn auto_parallel(n: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    cores.min(n / AUTO_MIN_PLANTS_PER_THREAD).max(1)
}

/// Fewest plants per thread `threads = None` considers parallel for (a choice, not a
/// measured break-even: ≈ 4.5 µs of drive-mode work at the ≈ 0.28 µs per plant step
/// measured serially; below it the hand-over's fixed costs weigh more).
const AUTO_MIN_PLANTS_PER_THREAD: usize = 16;

/// The constants of an environment.
#[derive(Clone, Copy, Debug)]
struct Params {
    imax: f64,
    theta_scale: f64,
    omega_scale: f64,
    effort_weight: f64,
    penalty: f64,
    residual: bool,
    drive: bool,
    n_ticks: u64,
}

/// One plant: its stepper, the reference at the time of the next action, and how its
/// episode stands.
struct Plant {
    stepper: Stepper<'static, AnyController>,
    reference: ReferenceGenerator<f64>,
    next: Reference<f64>,
    done: bool,
    seed: u64,
}

/// N copies of a scenario stepped together (`pmsm_servo.gym`'s environments).
#[pyclass(module = "pmsm_servo")]
pub struct PositionCore {
    config: SimConfig,
    controller: Option<ControllerConfig>,
    p: Params,
    /// The plants, boxed so that a chunk of them moves to a worker's job as pointers.
    plants: Vec<Box<Plant>>,
    /// Threads of a vector step: 0 = automatic ([`PositionCore::threads_for`]).
    threads: usize,
    /// The measured choice of `threads = 0` between a serial and a parallel step.
    auto: AutoThreads,
    /// The helper threads and pieces of a parallel step (made at the first one).
    crew: Option<Crew<Chunk>>,
}

impl PositionCore {
    /// A fresh plant for episode seed `seed` (the scenario's noise seed).
    fn plant(&self, seed: u64) -> PyResult<Box<Plant>> {
        let mut cfg = self.config.clone();
        cfg.noise.seed = seed;
        let bad = |e: pmsm_sim::SimError| PyValueError::new_err(e.to_string());
        let sim = Simulation::new(cfg).map_err(bad)?;
        let ts = sim.config().timing.ts;
        // Without an in-loop controller the command is the action: the scenario's first
        // controller is built only to satisfy the stepper and its output replaced.
        let law = match &self.controller {
            Some(c) => c.clone(),
            None => sim.config().controllers.first().cloned().unwrap_or_else(|| {
                ControllerConfig::new("none", ControllerLaw::Cascade(Default::default()))
            }),
        };
        let ctl = law.build(ts, "controller").map_err(bad)?;
        let reference = sim.reference().map_err(bad)?;
        let next = reference.at(0.0);
        let stepper =
            Stepper::owned(sim.clone(), ctl, sim.reference().map_err(bad)?).map_err(bad)?;
        Ok(Box::new(Plant { stepper, reference, next, done: false, seed }))
    }

    fn obs_dim(&self) -> usize {
        if self.p.drive {
            7
        } else {
            5
        }
    }

    /// Writes plant `i`'s observation into `out`.
    fn observe(p: &Params, plant: &Plant, out: &mut [f32]) {
        let x = plant.stepper.state();
        let r = plant.next;
        let e = r.theta - x.theta;
        let vals = [
            x.theta / p.theta_scale,
            x.omega / p.omega_scale,
            r.theta / p.theta_scale,
            r.omega / p.omega_scale,
            e / p.theta_scale,
            x.id / p.imax,
            x.iq / p.imax,
        ];
        for (o, v) in out.iter_mut().zip(vals) {
            *o = v as f32;
        }
    }

    /// One step of plant `plant` with normalised action `a`: (reward, terminated, truncated).
    fn advance(p: &Params, plant: &mut Plant, a: f64) -> (f64, bool, bool) {
        let a = if a.is_nan() { 0.0 } else { a.clamp(-1.0, 1.0) };
        let r = plant.next;
        let e = r.theta - plant.stepper.state().theta;
        let command = if p.residual {
            CommandOverride::Add(a * p.imax)
        } else {
            CommandOverride::Replace(a * p.imax)
        };
        let input = StepInput { reference: Some(r), load_torque: 0.0, command };
        let stepped = plant.stepper.step(&input, &mut NullSink).is_ok();
        if !stepped {
            plant.done = true;
            return (-p.penalty, true, false);
        }
        let k = plant.stepper.tick();
        plant.next = plant.reference.at(plant.stepper.time());
        let truncated = k >= p.n_ticks;
        plant.done = truncated;
        let en = e / p.theta_scale;
        (-(en * en) - p.effort_weight * a * a, false, truncated)
    }

    /// The threads the next vector step of `n` plants uses: the constructor's `threads`
    /// (never more than plants), else [`AutoThreads`]'s choice.
    fn threads_for(&self, n: usize) -> usize {
        match self.threads {
            0 => self.auto.threads(),
            t => t.clamp(1, n.max(1)),
        }
    }
}

/// The caller's buffers of a vector step (or a chunk of them): actions (N,), observations
/// (N·d), rewards, terminated, truncated (N,).
struct Buffers<'a> {
    a: &'a [f32],
    obs: &'a mut [f32],
    rewards: &'a mut [f64],
    term: &'a mut [bool],
    trunc: &'a mut [bool],
}

/// A piece of a parallel vector step: the environment's constants, its plants (moved in for
/// the step and back after it) and its own buffers, copied from and to the caller's.
struct Chunk {
    p: Params,
    d: usize,
    plants: Vec<Box<Plant>>,
    a: Vec<f32>,
    obs: Vec<f32>,
    rewards: Vec<f64>,
    term: Vec<bool>,
    trunc: Vec<bool>,
    any_done: bool,
}

impl Chunk {
    /// An empty piece of an environment with constants `p` and observations of length `d`.
    fn new(p: Params, d: usize) -> Self {
        Chunk {
            p,
            d,
            plants: Vec::new(),
            a: Vec::new(),
            obs: Vec::new(),
            rewards: Vec::new(),
            term: Vec::new(),
            trunc: Vec::new(),
            any_done: false,
        }
    }

    /// The work of a [`Crew`] piece: [`step_chunk`] on its plants.
    fn run(&mut self) {
        let b = Buffers {
            a: &self.a,
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            term: &mut self.term,
            trunc: &mut self.trunc,
        };
        self.any_done = step_chunk(&self.p, self.d, &mut self.plants, b);
    }
}

/// Steps every plant of a chunk whose episode runs, writing its observation, reward and
/// flags; a plant whose episode ended at the previous step gets reward 0 and both flags
/// false (it is reset by the caller). Returns whether there was such a plant.
fn step_chunk(p: &Params, d: usize, plants: &mut [Box<Plant>], b: Buffers<'_>) -> bool {
    let mut any_done = false;
    for (i, plant) in plants.iter_mut().enumerate() {
        if plant.done {
            any_done = true;
            (b.rewards[i], b.term[i], b.trunc[i]) = (0.0, false, false);
            continue;
        }
        (b.rewards[i], b.term[i], b.trunc[i]) = PositionCore::advance(p, plant, f64::from(b.a[i]));
        PositionCore::observe(p, plant, &mut b.obs[i * d..(i + 1) * d]);
    }
    any_done
}

/// What a vector step whose plant step panicked raises (a bug: the step is panic-free by
/// design); the plants stay in order, those of the step partly stepped.
fn step_panicked() -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(
        "a plant's step panicked (a bug, please report it); reset the environment",
    )
}

/// Pieces per thread of a parallel vector step: each thread steps the pieces of its own
/// block, so more pieces only help when a thread stalls mid-block (the caller then takes
/// its unclaimed pieces), and each costs a lock and copies of its inputs and outputs. Two
/// measured faster than pieces of 8 plants for N = 64 on 2 threads (4.8 against 4.2 M
/// steps/s, 3 alternating pairs, 2026-12-18 03:30 UTC, machine otherwise idle).
const PIECES_PER_THREAD: usize = 2;

impl PositionCore {
    /// One vector step of every plant on `threads` threads: the plants are cut into m
    /// contiguous pieces (piece i holds plants [n·i/m, n·(i+1)/m), [`PIECES_PER_THREAD`]
    /// per thread, at most one per plant), which the calling thread and the crew's
    /// `threads − 1` workers step with [`step_chunk`] ([`Crew::run`]: each thread its own
    /// block of pieces, and those of a thread that is asleep or descheduled). Each
    /// plant's step reads and writes only its own state and buffer slots, so the result
    /// does not depend on the split or on who steps a piece (tested bit for bit against
    /// `threads = 1`). Returns whether some plant's episode had already ended (it is to be
    /// reset).
    fn step_split(&mut self, threads: usize, b: Buffers<'_>) -> PyResult<bool> {
        let (p, d, n) = (self.p, self.obs_dim(), self.plants.len());
        if threads <= 1 || n <= 1 {
            // Caught here as on the parallel path (`Crew::run`), so a panicking step raises
            // the same RuntimeError whatever the threads.
            let serial = || step_chunk(&p, d, &mut self.plants, b);
            return std::panic::catch_unwind(std::panic::AssertUnwindSafe(serial))
                .map_err(|_| step_panicked());
        }
        if self.crew.as_ref().is_none_or(|c| c.workers() != threads - 1) {
            let m = (PIECES_PER_THREAD * threads).min(n);
            let pieces = (0..m).map(|_| Chunk::new(p, d)).collect();
            let crew = Crew::new(pieces, threads - 1, Chunk::run).map_err(|e| {
                PyValueError::new_err(format!("cannot start {threads} step threads: {e}"))
            })?;
            self.crew = Some(crew);
        }
        let Some(crew) = self.crew.as_mut() else { return Ok(false) };
        let m = crew.pieces();
        let range = |i: usize| n * i / m..n * (i + 1) / m;
        // From the last piece: each takes the tail of `plants`.
        for i in (0..m).rev() {
            let r = range(i);
            let mut c = crew.piece(i);
            c.plants.extend(self.plants.drain(r.start..));
            c.a.clear();
            c.a.extend_from_slice(&b.a[r.clone()]);
            c.obs.resize(r.len() * d, 0.0);
            c.rewards.resize(r.len(), 0.0);
            c.term.resize(r.len(), false);
            c.trunc.resize(r.len(), false);
        }
        let ran = crew.run();
        // Every piece's plants come back, in order, whatever happened.
        let mut any_done = false;
        for i in 0..m {
            let r = range(i);
            let mut c = crew.piece(i);
            b.obs[r.start * d..r.end * d].copy_from_slice(&c.obs);
            b.rewards[r.clone()].copy_from_slice(&c.rewards);
            b.term[r.clone()].copy_from_slice(&c.term);
            b.trunc[r].copy_from_slice(&c.trunc);
            any_done |= c.any_done;
            self.plants.append(&mut c.plants);
        }
        ran.map_err(|_| step_panicked())?;
        Ok(any_done)
    }
}

#[pymethods]
impl PositionCore {
    /// PositionCore(scenario, num_envs, controller=None, current_limit=None,
    /// theta_scale=2π, omega_scale=100, effort_weight=0.01, termination_penalty=100,
    /// threads=None): `threads` of a vector step (None: automatic, 1: serial).
    #[new]
    #[pyo3(signature = (scenario, num_envs, controller = None, current_limit = None,
        theta_scale = std::f64::consts::TAU, omega_scale = 100.0, effort_weight = 0.01,
        termination_penalty = 100.0, threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &Scenario,
        num_envs: usize,
        controller: Option<&Bound<'_, PyAny>>,
        current_limit: Option<f64>,
        theta_scale: f64,
        omega_scale: f64,
        effort_weight: f64,
        termination_penalty: f64,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let config = scenario.loaded.config().clone();
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(PyValueError::new_err(format!("`{name}` must be a finite number > 0, got {v}")))
            }
        };
        if num_envs == 0 {
            return Err(PyValueError::new_err("`num_envs` must be >= 1"));
        }
        if threads == Some(0) {
            return Err(PyValueError::new_err("`threads` must be >= 1 (or None: automatic)"));
        }
        let (drive, limit) = match &config.current {
            CurrentMode::Ideal(c) => (false, c.limit),
            CurrentMode::Dq(c) => (true, c.limit),
        };
        let imax =
            positive("current_limit", current_limit.or(limit).unwrap_or(DEFAULT_CURRENT_LIMIT))?;
        let ctl = controller
            .map(|c| scenario.controller_index(c).map(|i| config.controllers[i].clone()))
            .transpose()?;
        if !(effort_weight >= 0.0 && effort_weight.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "`effort_weight` must be a finite number >= 0, got {effort_weight}"
            )));
        }
        let p = Params {
            imax,
            theta_scale: positive("theta_scale", theta_scale)?,
            omega_scale: positive("omega_scale", omega_scale)?,
            effort_weight,
            penalty: termination_penalty,
            residual: ctl.is_some(),
            drive,
            n_ticks: config.n_ticks(),
        };
        let mut core = PositionCore {
            config,
            controller: ctl,
            p,
            plants: Vec::new(),
            threads: threads.unwrap_or(0),
            auto: AutoThreads::new(auto_parallel(num_envs)),
            crew: None,
        };
        let seed = core.config.noise.seed;
        core.plants = (0..num_envs).map(|_| core.plant(seed)).collect::<PyResult<_>>()?;
        Ok(core)
    }

    /// Length of the observation vector: 5 (paper mode) or 7 (drive).
    #[getter(obs_dim)]
    fn get_obs_dim(&self) -> usize {
        self.obs_dim()
    }

    /// Number of plants.
    #[getter]
    fn num_envs(&self) -> usize {
        self.plants.len()
    }

    /// Threads the next vector step uses (the constructor's `threads`, or the automatic
    /// choice).
    #[getter]
    fn threads(&self) -> usize {
        self.threads_for(self.plants.len())
    }

    /// Sample period of one step, s.
    #[getter]
    fn ts(&self) -> f64 {
        self.config.timing.ts
    }

    /// I_max, A (the current of action 1).
    #[getter]
    fn current_limit(&self) -> f64 {
        self.p.imax
    }

    /// Steps per episode (the scenario's duration / T_s).
    #[getter]
    fn max_steps(&self) -> u64 {
        self.p.n_ticks
    }

    /// reset(index, seed) -> observation: plant `index` back to the scenario's initial
    /// state, noise seed `seed`.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        index: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let fresh = self.plant(seed)?;
        let mut obs = vec![0f32; self.obs_dim()];
        let slot = self
            .plants
            .get_mut(index)
            .ok_or_else(|| PyValueError::new_err(format!("no environment {index}")))?;
        *slot = fresh;
        Self::observe(&self.p, slot, &mut obs);
        Ok(PyArray1::from_vec(py, obs))
    }

    /// reset_all(seeds) -> observations (N, obs_dim).
    fn reset_all<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        if seeds.len() != self.plants.len() {
            return Err(PyValueError::new_err(format!(
                "{} seeds for {} environments",
                seeds.len(),
                self.plants.len()
            )));
        }
        self.plants = seeds.iter().map(|&s| self.plant(s)).collect::<PyResult<_>>()?;
        let d = self.obs_dim();
        let mut obs = vec![0f32; d * self.plants.len()];
        for (plant, o) in self.plants.iter().zip(obs.chunks_mut(d)) {
            Self::observe(&self.p, plant, o);
        }
        PyArray1::from_vec(py, obs).reshape([self.plants.len(), d])
    }

    /// step(action) -> (observation, reward, terminated, truncated) of plant 0.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let p = self.p;
        let d = self.obs_dim();
        let plant =
            self.plants.first_mut().ok_or_else(|| PyValueError::new_err("no environment"))?;
        if plant.done {
            return Err(PyValueError::new_err("the episode has ended: call reset()"));
        }
        let (reward, terminated, truncated) = Self::advance(&p, plant, action);
        let mut obs = [0f32; 7];
        Self::observe(&p, plant, &mut obs);
        Ok((PyArray1::from_slice(py, &obs[..d]), reward, terminated, truncated))
    }

    /// step_all(actions, obs, rewards, terminated, truncated): one step of every plant, in one
    /// call without the GIL, written into the caller's buffers (C-contiguous numpy arrays:
    /// actions float32 (N,) or (N, 1); obs float32 (N, d); rewards float64 (N,);
    /// terminated, truncated bool (N,)), so that a step allocates nothing. A plant whose
    /// episode ended at the previous step is reset instead (next-step autoreset: its action
    /// ignored, reward 0, both flags false), with its last seed + N.
    fn step_all(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArrayDyn<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.plants.len();
        let d = self.obs_dim();
        let contiguous =
            |what: &str| PyValueError::new_err(format!("`{what}` must be a C-contiguous array"));
        let a = actions.as_slice().map_err(|_| contiguous("actions"))?;
        let obs = obs.as_slice_mut().map_err(|_| contiguous("obs"))?;
        let rewards = rewards.as_slice_mut().map_err(|_| contiguous("rewards"))?;
        let term = terminated.as_slice_mut().map_err(|_| contiguous("terminated"))?;
        let trunc = truncated.as_slice_mut().map_err(|_| contiguous("truncated"))?;
        for (what, len, want) in [
            ("actions", a.len(), n),
            ("obs", obs.len(), n * d),
            ("rewards", rewards.len(), n),
            ("terminated", term.len(), n),
            ("truncated", trunc.len(), n),
        ] {
            if len != want {
                return Err(PyValueError::new_err(format!(
                    "`{what}` has {len} elements, expected {want} ({n} environments)"
                )));
            }
        }
        let threads = self.threads_for(n);
        py.detach(|| {
            let p = self.p;
            let bufs = Buffers { a, obs: &mut *obs, rewards, term, trunc };
            // Only the automatic choice reads the step's duration.
            let t0 = (self.threads == 0).then(std::time::Instant::now);
            let any_done = self.step_split(threads, bufs)?;
            if let Some(t0) = t0 {
                self.auto.record(t0.elapsed().as_secs_f64());
            }
            if any_done {
                for i in 0..n {
                    if self.plants[i].done {
                        let seed = self.plants[i].seed.wrapping_add(n as u64);
                        self.plants[i] = self.plant(seed)?;
                        Self::observe(&p, &self.plants[i], &mut obs[i * d..(i + 1) * d]);
                    }
                }
            }
            Ok(())
        })
    }

    /// reason(index) -> str: why plant `index`'s episode was terminated ('' if it was not).
    fn reason(&self, index: usize) -> String {
        self.plants
            .get(index)
            .and_then(|p| p.stepper.halted())
            .map(|e| e.to_string())
            .unwrap_or_default()
    }

    /// state(index) -> dict: t (s), theta (rad), omega (rad/s), i_d, i_q (A), iq_ref (A,
    /// the last command sent), theta_ref (rad, at t).
    fn state<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let plant = self
            .plants
            .get(index)
            .ok_or_else(|| PyValueError::new_err(format!("no environment {index}")))?;
        let x = plant.stepper.state();
        let d = PyDict::new(py);
        d.set_item("t", plant.stepper.time())?;
        d.set_item("theta", x.theta)?;
        d.set_item("omega", x.omega)?;
        d.set_item("i_d", x.id)?;
        d.set_item("i_q", x.iq)?;
        d.set_item("iq_ref", plant.stepper.row().iq_ref)?;
        d.set_item("theta_ref", plant.next.theta)?;
        Ok(d)
    }
}
