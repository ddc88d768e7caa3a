//! The scenario schema: [`SimConfig`] and its parts, read straight from TOML by the CLI.
//!
//! Every struct rejects unknown keys and has defaults for every field (the paper's values
//! where the paper gives them, SPEC §3 assumptions otherwise), so a scenario file states
//! only what differs. [`crate::Simulation::new`] checks everything once, building the
//! runtime parts as it goes, and names the dotted key path of the first bad value
//! ([`SimConfig::validate`] is the same call).

use crate::controller::ControllerConfig;
use crate::error::{check, SimError};
use crate::events::Event;
use crate::faults::SensorFault;
use crate::friction::Friction;
use crate::metrics::MetricsConfig;
use crate::motor::MotorParams;
use pmsm_control::{
    CoggingHarmonic, CurrentLoopConfig, ReferenceConfig, Short, SupervisorConfig,
    VelocityEstimatorConfig,
};
use serde::{Deserialize, Serialize};

/// A complete scenario: plant, drive, sensors, reference, controllers, events, metrics.
/// See the crate docs for a full TOML example.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Scenario name (free text, for reports).
    pub name: String,
    /// What the scenario shows (free text).
    pub description: String,
    /// Sample period, integration substeps and run length.
    pub timing: Timing,
    /// True motor parameters (default: paper Table 1).
    pub motor: MotorParams,
    /// Friction law (default none).
    pub friction: Friction,
    /// Cogging torque of the motor, TOML table `[cogging]`; absent = none (the paper's
    /// motor).
    pub cogging: Option<Cogging>,
    /// The drive's anticogging table, TOML table `[anticogging]`; absent = none.
    pub anticogging: Option<Anticogging>,
    /// Initial load torque.
    pub load: Load,
    /// Initial mechanical state.
    pub initial: Initial,
    /// Ideal current source (paper mode, default) or the dq drive.
    pub current: CurrentMode,
    /// Position/speed sensors.
    pub sensors: Sensors,
    /// Seeded Gaussian sensor noise (default off).
    pub noise: Noise,
    /// Position reference θ_d(t) with analytic derivatives (the controller core's
    /// generators). Default: the Fig. 3 square wave 0 → 4 rad, period 2 s.
    pub reference: ReferenceConfig<f64>,
    /// The controllers to run, each on its own copy of the scenario.
    pub controllers: Vec<ControllerConfig>,
    /// Scheduled plant changes.
    pub events: Vec<Event>,
    /// Metric definitions.
    pub metrics: MetricsConfig,
    /// Runaway bounds that stop a diverging run.
    pub limits: RunawayLimits,
    /// The drive's supervisor beside the controller ([`pmsm_control::Supervisor`]: following
    /// error, overspeed, stale-input watchdog), fed the same measurement as the controller
    /// every sample, marked stale when a [`SensorFault`] repeated an old one. A trip forces the safe command and stops the run with
    /// [`SimError::ControllerFault`] naming the fault. TOML table `[supervisor]`; absent =
    /// no supervisor (paper mode).
    pub supervisor: Option<SupervisorConfig<f64>>,
    /// Sensor faults on the delivered position/speed measurement (dropped, frozen, stuck or
    /// late samples; [`crate::faults`]). TOML array `[[sensor_faults]]`; default none.
    pub sensor_faults: Vec<SensorFault>,
    /// Trace output options.
    pub output: Output,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            name: String::new(),
            description: String::new(),
            timing: Timing::default(),
            motor: MotorParams::table1(),
            friction: Friction::None,
            cogging: None,
            anticogging: None,
            load: Load::default(),
            initial: Initial::default(),
            current: CurrentMode::default(),
            sensors: Sensors::default(),
            noise: Noise::default(),
            reference: ReferenceConfig::default(),
            controllers: Vec::new(),
            events: Vec::new(),
            metrics: MetricsConfig::default(),
            limits: RunawayLimits::default(),
            supervisor: None,
            sensor_faults: Vec::new(),
            output: Output::default(),
        }
    }
}

/// Sampling and integration. TOML table `[timing]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    /// Position-controller sample period T_s, s, in (0, 1]. Default 100 µs **\[assumed\]**
    /// (SPEC §3).
    pub ts: f64,
    /// RK4 (or `exponential`) steps per T_s (≥ 1). Default 10, i.e. a 10 µs step
    /// **\[assumed\]** (SPEC §3). In dq mode it must be a multiple of
    /// `current.rate_multiple`.
    pub substeps: u32,
    /// Run length T, s (> 0); the run has `round(T/T_s)` samples. Default 4 s (SPEC §3).
    pub duration: f64,
    /// How the plant is integrated over each sample. Default `rk4` (SPEC §3).
    pub integrator: Integrator,
}

impl Default for Timing {
    fn default() -> Self {
        Self { ts: 1e-4, substeps: 10, duration: 4.0, integrator: Integrator::Rk4 }
    }
}

/// Plant integration method. TOML `timing.integrator = "rk4" | "exact" | "exponential"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Fixed-step classical RK4, `substeps` steps per sample (any mode, any friction).
    #[default]
    Rk4,
    /// The exact solution of the mechanics over one held sample, for the ideal current
    /// mode without friction or with stick–slip friction; `substeps` is ignored. Without
    /// friction (`J ω̇ = K_t i_q − B ω − T_L`, linear with i_q, T_L, J, B constant between
    /// samples) it is one closed-form step per sample, exact up to rounding, see
    /// [`crate::plant::PlantParams::step_ideal_exact`]. With [`crate::StickSlip`] the sample
    /// is split at the located stick/slip transitions into pieces solved in closed form
    /// (stuck; Coulomb sliding, |ω| ≥ 6 ω_s) and RK4 steps sized to the Stribeck curve
    /// where |ω| < 6 ω_s (`friction.window` is not used: transitions are located, not
    /// caught by a window), see [`crate::plant::PlantParams::step_ideal_zoh`]. The fast
    /// choice for sweeps and tuning, and more accurate than `rk4` at 10 µs against an
    /// event-located reference (`tests/stick_slip.rs`).
    Exact,
    /// The dq current mode only, without friction and cogging: each of the `substeps`
    /// steps per sample solves the electrical equations (eqs. 1–2) exactly at the speed
    /// frozen at the step's start (closed-form 2×2 matrix exponential, L_d = L_q or not)
    /// and adds the effect of the speed's change over the step, with ω and θ, as a Taylor
    /// series of order [`crate::plant::DQ_EXP_ORDER`] (eqs. 6, 7, 9); see
    /// [`crate::plant::DqExp`]. Exact up to rounding at constant speed; in the free case
    /// global error O(h⁶). At T_s = 100 µs one step per sample is about as accurate as RK4
    /// with 8 substeps (1.4e-11 A), at the cost of ≈ 1.4 RK4 steps (bench/gem/README.md).
    Exponential,
}

/// The dq plant's integrator rule (shared by [`SimConfig::validate_integrator`] and
/// [`crate::DqPlant::with_integrator`]): `exponential` needs no friction law and no
/// cogging; `exact` is the ideal current mode's. Errors name `path`.
pub(crate) fn check_dq_integrator(
    path: &str,
    integrator: Integrator,
    friction: &Friction,
    cogging: bool,
) -> Result<(), SimError> {
    match integrator {
        Integrator::Rk4 => Ok(()),
        Integrator::Exact => Err(SimError::invalid(
            path,
            "\"exact\" is for current.kind = \"ideal\"; the dq drive's closed-form step is \
             \"exponential\" (no friction, no cogging), or use \"rk4\"",
        )),
        Integrator::Exponential if !matches!(friction, Friction::None) || cogging => {
            Err(SimError::invalid(
                path,
                "\"exponential\" needs friction.kind = \"none\" and no [cogging] (its Taylor \
                 series does not cover the friction's kinks and stick phases); use \"rk4\"",
            ))
        }
        Integrator::Exponential => Ok(()),
    }
}

/// Cogging torque of the motor (not in the paper): `T_cog(θ) = Σ_k A_k sin(k N_c θ + φ_k)`
/// with `N_c = lcm(slots, 2·motor.pole_pairs)` periods per mechanical revolution (Zhu & Howe
/// 2000; see [`pmsm_control::CoggingHarmonic`]), added to the mechanical equation (eq. 7) in
/// both current modes. TOML table `[cogging]`, e.g.
/// `slots = 12`, `harmonics = [{ order = 1, amplitude = 0.05, phase = 0.0 }]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Cogging {
    /// Stator slots Q_s (≥ 1). Default 12 (with P = 2: N_c = lcm(12, 4) = 12).
    pub slots: u32,
    /// The harmonics (order k ≥ 1, amplitude A_k in N·m, phase φ_k in rad). Default none.
    pub harmonics: Vec<CoggingHarmonic<f64>>,
}

impl Default for Cogging {
    fn default() -> Self {
        Self { slots: 12, harmonics: Vec::new() }
    }
}

/// The drive's anticogging table ([`pmsm_control::AnticoggingTable`], 256 points over one
/// cogging period): `i_q* += −T̂_cog(θ_meas)/K̂_t` after the controller (before the supervisor
/// and the current limit), indexed by the *measured* angle. The period comes from
/// `[cogging]`, which must be present. TOML table `[anticogging]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Anticogging {
    /// The drive's torque constant K̂_t, N·m/A (> 0). Default 0.6732 (Table 1).
    pub kt: f64,
    /// The harmonics the table is built from (the drive's knowledge of the motor). Default
    /// absent: the plant's `[cogging]` harmonics (exact design data).
    pub harmonics: Option<Vec<CoggingHarmonic<f64>>>,
    /// Or the table itself: [`ANTICOGGING_POINTS`] currents (A) at `θ_i = i·2π/(N_c·256)`,
    /// e.g. identified from a slow constant-speed run with
    /// [`pmsm_control::AnticoggingIdentifier`]. Exclusive with `harmonics`; `kt` is then
    /// unused.
    pub table: Option<Vec<f64>>,
}

impl Default for Anticogging {
    fn default() -> Self {
        Self { kt: 0.6732, harmonics: None, table: None }
    }
}

/// Points of the drive's anticogging table over one cogging period.
pub const ANTICOGGING_POINTS: usize = 256;

impl SimConfig {
    /// The plant's cogging model (`None` without `[cogging]` or for an invalid one, which
    /// [`SimConfig::validate`] rejects).
    pub fn cogging_model(&self) -> Option<crate::plant::CoggingModel> {
        let c = self.cogging.as_ref()?;
        let n_c = pmsm_control::cogging_periods(c.slots, self.motor.pole_pairs)?;
        Some(crate::plant::CoggingModel { n_c: f64::from(n_c), harmonics: c.harmonics.clone() })
    }

    /// The drive's anticogging table, if configured; errors name `anticogging.*`.
    pub fn anticogging_table(
        &self,
    ) -> Result<Option<pmsm_control::AnticoggingTable<f64, ANTICOGGING_POINTS>>, SimError> {
        let Some(a) = &self.anticogging else { return Ok(None) };
        let Some(c) = &self.cogging else {
            return Err(SimError::invalid(
                "anticogging",
                "needs a [cogging] table (its slots and the motor's pole pairs set the table's period)",
            ));
        };
        let n_c =
            pmsm_control::cogging_periods(c.slots, self.motor.pole_pairs).ok_or_else(|| {
                SimError::invalid("cogging.slots", "lcm(slots, 2·pole_pairs) overflows")
            })?;
        if let Some(t) = &a.table {
            if a.harmonics.is_some() {
                return Err(SimError::invalid(
                    "anticogging.table",
                    "give either `table` or `harmonics`, not both",
                ));
            }
            let values: [f64; ANTICOGGING_POINTS] = t.as_slice().try_into().map_err(|_| {
                SimError::invalid(
                    "anticogging.table",
                    format!("must have {ANTICOGGING_POINTS} values, got {}", t.len()),
                )
            })?;
            return pmsm_control::AnticoggingTable::from_values(n_c, values)
                .map(Some)
                .map_err(|e| SimError::invalid("anticogging.table", e.to_string()));
        }
        let harmonics = a.harmonics.as_ref().unwrap_or(&c.harmonics);
        let prefix = if a.harmonics.is_some() { "anticogging" } else { "cogging" };
        for (i, h) in harmonics.iter().enumerate() {
            h.validate()
                .map_err(|e| SimError::from_control(&format!("{prefix}.harmonics[{i}]"), e))?;
        }
        pmsm_control::AnticoggingTable::from_harmonics(n_c, harmonics, a.kt)
            .map(Some)
            .map_err(|e| SimError::from_control("anticogging", e))
    }
}

/// Initial load. TOML table `[load]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Load {
    /// Load torque T_L at t = 0, N·m (finite). Default 0. Changed by events.
    pub torque: f64,
}

/// Initial mechanical state (currents start at 0). TOML table `[initial]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// θ(0), rad. Default 0.
    pub theta: f64,
    /// ω(0), rad/s. Default 0.
    pub omega: f64,
}

/// How the q-axis current follows the controller's command. TOML table `[current]`,
/// `kind = "ideal" | "dq"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CurrentMode {
    /// Paper mode (§5, eqs. 8–11): an ideal current source, `i_q = i_q*`, `i_d = 0`,
    /// `T_e = K_t i_q`; the plant state is (θ, ω).
    Ideal(IdealCurrent),
    /// The drive: voltage-driven dq electrical dynamics (eqs. 1–2), the controller core's
    /// [`pmsm_control::CurrentLoop`] at `rate_multiple` times the position rate, and an
    /// average-value inverter limited to `V_dc/√3` (no PWM ripple).
    Dq(DqCurrent),
}

impl Default for CurrentMode {
    fn default() -> Self {
        CurrentMode::Ideal(IdealCurrent::default())
    }
}

/// Ideal current source options.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdealCurrent {
    /// Drive current limit |i_q*| ≤ `limit`, A (> 0); absent = unlimited (paper).
    pub limit: Option<f64>,
}

/// The dq drive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqCurrent {
    /// The current controller (its own nominal motor model, gains, its `v_dc` belief).
    /// Default: the core's default (Table 1 motor, 1 kHz bandwidth, V_dc = 300 V).
    pub current_loop: CurrentLoopConfig<f64>,
    /// Current-loop samples per position sample (≥ 1): the current loop runs at
    /// `rate_multiple / T_s`. Default 2 (20 kHz at T_s = 100 µs, SPEC §4).
    pub rate_multiple: u32,
    /// True DC-link voltage of the inverter, V (> 0): the applied vector is limited to
    /// `|u| ≤ v_dc/√3` (average-value model: the mean voltage over a PWM period, no ripple).
    /// Default 300 V **\[assumed\]**.
    pub v_dc: f64,
    /// One-sample computation delay: the voltage computed at current-loop sample j is
    /// applied over sample j + 1 (as on a real drive that updates the PWM at the next
    /// period). Default false.
    pub delay: bool,
    /// Drive current limit |i_q*| ≤ `limit`, A (> 0); absent = unlimited. SPEC §4 suggests
    /// 3× rated ≈ 11.1 A.
    pub limit: Option<f64>,
}

impl Default for DqCurrent {
    fn default() -> Self {
        Self {
            current_loop: CurrentLoopConfig::default(),
            rate_multiple: 2,
            v_dc: 300.0,
            delay: false,
            limit: None,
        }
    }
}

/// Position/speed sensing. TOML table `[sensors]`, `kind = "ideal" | "encoder"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sensors {
    /// θ and ω exactly (plus the configured noise).
    #[default]
    Ideal,
    /// Incremental encoder (quantised θ) with a speed estimator from the controller core.
    Encoder(EncoderSensor),
}

/// Encoder and speed estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderSensor {
    /// Counts per mechanical revolution after quadrature decoding (≥ 1). Default 4096.
    /// The simulated counter reads `⌊θ·counts_per_rev/2π⌋` (θ including position noise).
    pub counts_per_rev: u32,
    /// Hardware counter width, bits, in [2, 32] (the counter wraps; the core's
    /// [`pmsm_control::Encoder`] unwraps it). Default 16.
    pub counter_bits: u8,
    /// Speed estimator run at the position rate on the encoder angle. Default: PLL at
    /// 2π·100 rad/s.
    pub speed: VelocityEstimatorConfig<f64>,
}

impl Default for EncoderSensor {
    fn default() -> Self {
        Self { counts_per_rev: 4096, counter_bits: 16, speed: VelocityEstimatorConfig::default() }
    }
}

/// Seeded Gaussian sensor noise (standard deviations; 0 = off). TOML table `[noise]`.
/// The stream is [`crate::rng::Rng`] seeded by `seed`: the same seed gives the same trace.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    /// Seed of the noise stream. Default 0.
    pub seed: u64,
    /// Position noise σ_θ, rad (≥ 0); added before encoder quantisation. Default 0.
    pub theta: f64,
    /// Speed noise σ_ω, rad/s (≥ 0); ideal sensors only (an encoder's speed comes from its
    /// estimator). Default 0.
    pub omega: f64,
    /// Current noise σ_i on each of i_d, i_q as the current loop and the controllers see
    /// them, A (≥ 0). Default 0.
    pub current: f64,
}

/// Runaway bounds: a run whose state leaves them (or becomes non-finite) stops with
/// [`SimError::Diverged`]. TOML table `[limits]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunawayLimits {
    /// Largest |ω|, rad/s (> 0). Default 1e4 rad/s (≈ 95 500 rpm).
    pub omega: f64,
    /// Largest |θ|, rad (> 0). Default 1e6 rad.
    pub theta: f64,
    /// Largest |i_d|, |i_q| (dq mode), A (> 0). Default 1e5 A.
    pub current: f64,
}

impl Default for RunawayLimits {
    fn default() -> Self {
        Self { omega: 1e4, theta: 1e6, current: 1e5 }
    }
}

/// Trace options. TOML table `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Keep every this-many position samples in the trace (≥ 1). Default 1.
    pub decimation: u32,
}

impl Default for Output {
    fn default() -> Self {
        Self { decimation: 1 }
    }
}

impl SimConfig {
    /// Number of position samples of the run, `round(duration/ts)`.
    pub fn n_ticks(&self) -> u64 {
        (self.timing.duration / self.timing.ts).round() as u64
    }

    /// Checks every value (plant, drive, sensors, reference, each controller, events,
    /// metrics); the error names the dotted key path of the first bad one. Validating is
    /// building: this is [`Simulation::new`](crate::Simulation::new), the one place that
    /// builds the runtime parts of a scenario, with the result dropped.
    pub fn validate(&self) -> Result<(), SimError> {
        crate::Simulation::new(self.clone()).map(drop)
    }

    /// `timing.integrator = "exact"` applies to the ideal current mode without friction or
    /// with stick–slip friction, and without cogging; `"exponential"` to the dq mode
    /// without friction and cogging ([`check_dq_integrator`]).
    pub(crate) fn validate_integrator(&self) -> Result<(), SimError> {
        let path = "timing.integrator";
        match (&self.current, self.timing.integrator) {
            (_, Integrator::Rk4) => Ok(()),
            (CurrentMode::Dq(_), i) => {
                check_dq_integrator(path, i, &self.friction, self.cogging.is_some())
            }
            (CurrentMode::Ideal(_), Integrator::Exponential) => Err(SimError::invalid(
                path,
                "\"exponential\" is for current.kind = \"dq\"; the ideal current mode's \
                 closed-form step is \"exact\"",
            )),
            (CurrentMode::Ideal(_), Integrator::Exact)
                if !(matches!(self.friction, Friction::None | Friction::StickSlip(_))
                    && self.cogging.is_none()) =>
            {
                Err(SimError::invalid(
                    path,
                    "\"exact\" needs friction.kind = \"none\" or \"stick_slip\", and no \
                     [cogging]; use \"rk4\"",
                ))
            }
            (CurrentMode::Ideal(_), Integrator::Exact) => Ok(()),
        }
    }

    /// `[load]` and `[initial]`: finite values.
    pub(crate) fn validate_load_initial(&self) -> Result<(), SimError> {
        check::finite("load.torque", self.load.torque)?;
        check::finite("initial.theta", self.initial.theta)?;
        check::finite("initial.omega", self.initial.omega)?;
        Ok(())
    }

    /// `[noise]`: non-negative deviations.
    pub(crate) fn validate_noise(&self) -> Result<(), SimError> {
        check::non_negative("noise.theta", self.noise.theta)?;
        check::non_negative("noise.omega", self.noise.omega)?;
        check::non_negative("noise.current", self.noise.current)?;
        Ok(())
    }

    /// `[limits]` and `[output]`.
    pub(crate) fn validate_limits_and_output(&self) -> Result<(), SimError> {
        check::positive("limits.omega", self.limits.omega)?;
        check::positive("limits.theta", self.limits.theta)?;
        check::positive("limits.current", self.limits.current)?;
        if self.output.decimation == 0 {
            return Err(SimError::invalid("output.decimation", "must be an integer >= 1, got 0"));
        }
        Ok(())
    }

    /// `[cogging]` and `[anticogging]`: slots, harmonics; builds the drive's table.
    pub(crate) fn validate_cogging(
        &self,
    ) -> Result<Option<pmsm_control::AnticoggingTable<f64, ANTICOGGING_POINTS>>, SimError> {
        if let Some(c) = &self.cogging {
            if c.slots == 0 {
                return Err(SimError::invalid("cogging.slots", "must be an integer >= 1, got 0"));
            }
            if pmsm_control::cogging_periods(c.slots, self.motor.pole_pairs).is_none() {
                return Err(SimError::invalid(
                    "cogging.slots",
                    "lcm(slots, 2·motor.pole_pairs) overflows a 32-bit integer",
                ));
            }
            for (i, h) in c.harmonics.iter().enumerate() {
                h.validate()
                    .map_err(|e| SimError::from_control(&format!("cogging.harmonics[{i}]"), e))?;
            }
        }
        self.anticogging_table()
    }

    /// `[timing]`: the sample period, the substeps and the duration.
    pub(crate) fn validate_timing(&self) -> Result<(), SimError> {
        let t = &self.timing;
        if !(t.ts > 0.0 && t.ts <= 1.0) {
            return Err(SimError::invalid(
                "timing.ts",
                format!("must be in (0, 1] s, got {}", t.ts),
            ));
        }
        if t.substeps == 0 || t.substeps > 100_000 {
            return Err(SimError::invalid(
                "timing.substeps",
                format!("must be an integer in [1, 100000], got {}", t.substeps),
            ));
        }
        check::positive("timing.duration", t.duration)?;
        if self.n_ticks() == 0 {
            return Err(SimError::invalid(
                "timing.duration",
                format!("must be at least one sample ts = {}", t.ts),
            ));
        }
        if self.n_ticks() > 1_000_000_000 {
            return Err(SimError::invalid("timing.duration", "more than 1e9 samples"));
        }
        Ok(())
    }

    /// `[reference]`: its (fundamental) frequency must lie below the Nyquist frequency
    /// 1/(2 T_s) of the position loop, or the samples alias it (a sine at exactly 1/(2 T_s)
    /// is sampled at its zeros or peaks only).
    pub(crate) fn validate_nyquist(&self) -> Result<(), SimError> {
        use pmsm_control::ReferenceConfig as R;
        let ts = self.timing.ts;
        let nyquist = 0.5 / ts;
        let (path, f) = match self.reference {
            R::Sine { frequency, .. } => ("reference.frequency", frequency),
            R::Square { period, .. } | R::PlannedSquare { period, .. } => {
                ("reference.period", 1.0 / period)
            }
            _ => return Ok(()),
        };
        if f >= nyquist {
            let what = if path.ends_with("period") {
                format!(
                    "must be more than 2·timing.ts = {} s (its frequency {} Hz is at or above                      the Nyquist frequency 1/(2·ts) = {} Hz)",
                    Short(2.0 * ts),
                    Short(f),
                    Short(nyquist)
                )
            } else {
                format!(
                    "must be below the Nyquist frequency 1/(2·timing.ts) = {} Hz, got {} Hz",
                    Short(nyquist),
                    Short(f)
                )
            };
            return Err(SimError::invalid(path, what));
        }
        Ok(())
    }

    /// `[current]`: the limit; for the dq drive its rates, DC link, and its current loop
    /// (built).
    pub(crate) fn validate_current(
        &self,
    ) -> Result<Option<pmsm_control::CurrentLoop<f64>>, SimError> {
        let t = &self.timing;
        match &self.current {
            CurrentMode::Ideal(c) => {
                if let Some(l) = c.limit {
                    check::positive("current.limit", l)?;
                }
                Ok(None)
            }
            CurrentMode::Dq(c) => {
                if c.rate_multiple == 0 {
                    return Err(SimError::invalid(
                        "current.rate_multiple",
                        "must be an integer >= 1, got 0",
                    ));
                }
                if t.substeps % c.rate_multiple != 0 {
                    return Err(SimError::invalid(
                        "timing.substeps",
                        format!(
                            "must be a multiple of current.rate_multiple = {}, got {}",
                            c.rate_multiple, t.substeps
                        ),
                    ));
                }
                check::positive("current.v_dc", c.v_dc)?;
                if let Some(l) = c.limit {
                    check::positive("current.limit", l)?;
                }
                pmsm_control::CurrentLoop::new(c.current_loop, t.ts / c.rate_multiple as f64)
                    .map(Some)
                    .map_err(|e| SimError::from_control("current.current_loop", e))
            }
        }
    }

    /// `[sensors]`: builds the encoder and its speed estimator (with the encoder's counts
    /// per radian).
    pub(crate) fn validate_sensors(
        &self,
    ) -> Result<Option<crate::sensors::EncoderParts>, SimError> {
        let t = &self.timing;
        match &self.sensors {
            Sensors::Ideal => Ok(None),
            Sensors::Encoder(e) => {
                let enc = pmsm_control::Encoder::new(pmsm_control::EncoderConfig {
                    counts_per_rev: e.counts_per_rev,
                    counter_bits: e.counter_bits,
                })
                .map_err(|err| SimError::from_control("sensors", err))?;
                let est = pmsm_control::VelocityEstimator::new(e.speed, t.ts)
                    .map_err(|err| SimError::from_control("sensors.speed", err))?;
                if self.noise.omega != 0.0 {
                    return Err(SimError::invalid(
                        "noise.omega",
                        "applies to ideal sensors only (an encoder's speed comes from its estimator); set 0",
                    ));
                }
                Ok(Some((enc, est, e.counts_per_rev as f64 / std::f64::consts::TAU)))
            }
        }
    }

    /// `[[controllers]]`: each is built at `ts`, and no two write the same output file.
    pub(crate) fn validate_controllers(
        &self,
    ) -> Result<Vec<crate::controller::AnyController>, SimError> {
        let t = &self.timing;
        let mut names = std::collections::HashMap::new();
        let mut built = Vec::with_capacity(self.controllers.len());
        for (i, c) in self.controllers.iter().enumerate() {
            let prefix = format!("controllers[{i}]");
            built.push(c.build(t.ts, &prefix)?);
            let stem = crate::controller::file_stem(&c.name);
            if let Some(j) = names.insert(stem.clone(), i) {
                return Err(SimError::invalid(
                    format!("{prefix}.name"),
                    format!(
                        "`{}` names the same output file `{stem}` as controllers[{j}] `{}` \
                         (names must differ in more than case and punctuation)",
                        c.name, self.controllers[j].name
                    ),
                ));
            }
        }
        Ok(built)
    }

    /// `[[events]]`: their schedule (sample index, action), and the RK4 stiffness bound on
    /// the friction for the smallest J an event sets (`h`: the integration step; `base`: the
    /// plant before any event).
    pub(crate) fn validate_events(
        &self,
        h: f64,
        base: &crate::plant::PlantParams,
    ) -> Result<Vec<(u64, crate::events::Action)>, SimError> {
        let t = &self.timing;
        let order = crate::events::schedule(&self.events, t.ts, base)?;
        // The stiffness bound on the Stribeck regularisation must hold for the smallest J.
        let mut p = base.clone();
        for &(_, i) in &order {
            self.events[i].action.apply(&mut p);
            if p.j < self.motor.j {
                self.friction.validate(&format!("events[{i}].action"), h, p.j).map_err(|_| {
                    SimError::invalid(
                        format!("events[{i}].action"),
                        "lowers J below the value for which friction.eps keeps RK4 stable",
                    )
                })?;
            }
        }
        Ok(order.iter().map(|&(k, i)| (k, self.events[i].action)).collect())
    }
}
