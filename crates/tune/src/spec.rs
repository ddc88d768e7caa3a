//! The tuning spec (TOML): which scenario, which controller, which gains with which bounds,
//! the objective, the plant samples for robust tuning, the optimiser and the budget.
//!
//! ```toml
//! scenario = "fig3-drive"          # built-in name, or a path (relative to this file)
//! controller = "adaptive"          # the controller (by name) that is run and tuned
//! seed = 1                         # optimiser seed (default 0)
//!
//! [[gains]]                        # one table per tuned value
//! path = "controllers[3].k"        # key path into the scenario (the --set syntax)
//! min = 0.5                        # bounds (min < max)
//! max = 30.0
//! log = true                       # search log10 uniformly (needs min > 0); default false
//! # start = 5.0                    # default: the scenario's value at `path`
//!
//! [objective]
//! tracking = "itae"                # "itae" (rad·s²) or "iae" (rad·s)
//! w_tracking = 1.0                 # weights of the terms (≥ 0)
//! w_chattering = 2e-5              # × total variation of i_q* per second, A/s
//! w_peak_current = 0.0             # × peak true |i_q|, A
//! w_violation = 10.0               # × Σ relative excess over the limits below
//! divergence_penalty = 1e6         # P: a diverged run costs P·(2 − t_div/T), an invalid one 2P
//! limits = { peak_current = 12.0 } # A; also `peak_command` (|i_q*|, A)
//!
//! [robust]                         # optional: evaluate over plant samples
//! samples = 4                      # N (sample 0 is the nominal plant unless include_nominal = false)
//! seed = 7                         # default: the spec's seed
//! aggregate = "mean"               # or "max" (worst case)
//! uncertain = [{ path = "motor.j", rel = 0.5 }]   # value × U[1 − rel, 1 + rel]
//!
//! [optimizer]                      # differential evolution DE/rand/1/bin
//! population = 12                  # NP ≥ 4, default clamp(10·d, 8, 40)
//! mutation = 0.7                   # F in (0, 2]
//! crossover = 0.9                  # CR in [0, 1]
//!
//! [budget]
//! max_evals = 240                  # default 200 if neither is given
//! max_time = 60.0                  # s, checked between generations
//! ```

use serde::Deserialize;

/// The whole spec file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Base scenario: a built-in name (no `/`, not ending in `.toml`) or a file path,
    /// relative to the spec file's directory.
    pub scenario: String,
    /// Name of the controller in the scenario that is run and tuned.
    pub controller: String,
    /// Seed of the optimiser (and of the plant samples unless `robust.seed` is given).
    #[serde(default)]
    pub seed: u64,
    /// The tuned values.
    pub gains: Vec<GainSpec>,
    /// The objective.
    #[serde(default)]
    pub objective: ObjectiveSpec,
    /// Plant samples for robust tuning (absent: the single scenario).
    #[serde(default)]
    pub robust: Option<RobustSpec>,
    /// Optimiser settings.
    #[serde(default)]
    pub optimizer: OptimizerSpec,
    /// Budget.
    #[serde(default)]
    pub budget: BudgetSpec,
}

/// One tuned value.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    /// Key path into the scenario document, `--set` syntax, e.g. `controllers[3].k`.
    pub path: String,
    /// Lower bound (unit of the scenario value).
    pub min: f64,
    /// Upper bound (> min).
    pub max: f64,
    /// Search `log(value)` uniformly (needs `min > 0`). Default false.
    #[serde(default)]
    pub log: bool,
    /// Start value (default: the scenario's value at `path`), within the bounds.
    #[serde(default)]
    pub start: Option<f64>,
}

/// Tracking term of the objective.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracking {
    /// ITAE = ∫t|e|dt, rad·s² (weights late errors: settling and steady state).
    #[default]
    Itae,
    /// IAE = ∫|e|dt, rad·s.
    Iae,
}

/// Objective: `J = w_t·T + w_c·TV + w_p·I_peak + w_v·V` per run (see [`crate::objective`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectiveSpec {
    /// Which tracking integral. Default ITAE.
    pub tracking: Tracking,
    /// Weight of the tracking integral (≥ 0). Default 1.
    pub w_tracking: f64,
    /// Weight of the chattering, total variation of i_q* per second (A/s) (≥ 0). Default 0.
    pub w_chattering: f64,
    /// Weight of the peak true |i_q| (A) (≥ 0). Default 0.
    pub w_peak_current: f64,
    /// Weight of the limit violation V = Σ max(0, value − limit)/limit (≥ 0). Default 10.
    pub w_violation: f64,
    /// Penalty scale P for a diverged or invalid run (> 0, finite). Default 1e6.
    pub divergence_penalty: f64,
    /// Limits whose violation is penalised.
    pub limits: LimitsSpec,
}

impl Default for ObjectiveSpec {
    fn default() -> Self {
        Self {
            tracking: Tracking::Itae,
            w_tracking: 1.0,
            w_chattering: 0.0,
            w_peak_current: 0.0,
            w_violation: 10.0,
            divergence_penalty: 1e6,
            limits: LimitsSpec::default(),
        }
    }
}

/// Limits (absent = not checked).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSpec {
    /// Largest allowed peak |i_q*| (controller output before the drive's clip), A (> 0).
    pub peak_command: Option<f64>,
    /// Largest allowed peak true |i_q|, A (> 0).
    pub peak_current: Option<f64>,
}

/// How per-sample objectives are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregate {
    /// Mean over the samples.
    #[default]
    Mean,
    /// Worst sample.
    Max,
}

/// Robust tuning over N plant samples (common to every candidate: the same plants are used
/// for every gain set, so candidates are compared on equal terms).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSpec {
    /// Number of samples N (1 ..= 10 000).
    pub samples: usize,
    /// Seed of the samples (default: the spec's `seed`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Mean or worst case. Default mean.
    #[serde(default)]
    pub aggregate: Aggregate,
    /// Sample 0 is the nominal scenario. Default true.
    #[serde(default = "yes")]
    pub include_nominal: bool,
    /// Give sample n the noise seed `noise.seed + n`. Default false.
    #[serde(default)]
    pub vary_noise_seed: bool,
    /// The uncertain scenario values.
    #[serde(default)]
    pub uncertain: Vec<UncertainSpec>,
}

fn yes() -> bool {
    true
}

/// One uncertain scenario value: nominal × U[1 − rel, 1 + rel].
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertainSpec {
    /// Key path into the scenario (e.g. `motor.j`, `events[0].action.value`).
    pub path: String,
    /// Relative half-width, in [0, 1).
    pub rel: f64,
}

/// Differential evolution settings.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerSpec {
    /// Population NP (≥ 4). Default clamp(10·d, 8, 40) for d gains.
    pub population: Option<usize>,
    /// Differential weight F in (0, 2]. Default 0.7.
    pub mutation: Option<f64>,
    /// Crossover probability CR in [0, 1]. Default 0.9.
    pub crossover: Option<f64>,
}

/// Budget; default `max_evals = 200` when neither is given.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BudgetSpec {
    /// Largest number of objective evaluations (≥ 1); one evaluation = one gain set over
    /// all samples.
    pub max_evals: Option<u64>,
    /// Wall-time budget, s (> 0), checked between generations.
    pub max_time: Option<f64>,
}
