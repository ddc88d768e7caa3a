//! # pmsm-sweep
//!
//! Robustness sweeps for the pmsm-servo simulator: Monte Carlo over uncertain *plant*
//! parameters and grids over controller gains or the reference, run in parallel, reproducible
//! and shardable. The paper claims robustness from a handful of runs; a sweep tests it over
//! thousands.
//!
//! The `pmsm sweep SPEC.toml [--out DIR] [--runs N] [--seed S] [--jobs J] [--shard K/M]`
//! command calls [`run`]; `pmsm sweep merge DIR… --out DIR` calls [`merge`], and
//! `pmsm sweep merge DIR` (the parent of `shard-K-of-M` directories) [`merge_parent`].
//! `--shard auto` and `pmsm sweep plan` (Slurm and Kubernetes job files) are in [`cluster`].
//!
//! # Spec
//!
//! ```toml
//! name = "fig3-robust"
//! description = "Fig. 3 controllers under ±50 % J, B and T_L"
//! base = "fig3"        # a built-in scenario name (`pmsm scenario list`), or a path
//!                      # (ends in .toml or contains /; relative to the spec file)
//! runs = 1000          # Monte Carlo runs N (--runs overrides)
//! seed = 1             # (--seed overrides)
//! controllers = []     # optional subset of the base scenario's controllers, by name
//!
//! [set]                # fixed overrides of the base, key paths as for `pmsm run --set`
//! "timing.duration" = 4.0
//!
//! [[vary]]             # one uncertain plant parameter
//! path = "motor.j"     # or paths = ["motor.ld", "motor.lq"]: one draw for all of them
//! mode = "relative"    # relative: value = nominal·(1 + x); absolute: value = x
//! dist = "uniform"     # x uniform on [low, high]
//! low = -0.5
//! high = 0.5
//!
//! [[vary]]
//! path = "events[0].action.value"   # the load step of Fig. 3 (T_L = 2 N·m at 0.5 s)
//! mode = "relative"
//! dist = "normal"      # x = clamp(mean + sd·z, low, high), z ~ N(0, 1)
//! mean = 0.0
//! sd = 0.25
//! low = -0.5
//! high = 0.5
//!
//! [[grid]]             # Cartesian product of all grids, last fastest
//! path = "controllers[3].k"
//! values = [1.0, 5.0, 10.0]
//!
//! [pass]               # upper bounds on metric columns; never diverging is always required
//! settling_time = 0.3
//! peak_command = 2500.0
//!
//! [plots]              # optional: scatter of a metric against a parameter
//! scatter_x = "motor.j"  # default: the first parameter
//! scatter_y = "iae"      # default: iae
//! ```
//!
//! * **Plant only.** `[[vary]]` paths must be plant values: `motor.*` (J, B, R, L_d, L_q,
//!   λ_af — vary `motor.lambda_af` to vary K_t = 1.5·P·λ_af, eq. 8), `friction.*` (f_c, f_e,
//!   ω_s, …), `load.torque` (initial T_L), `events[i].action.value|factor` (event loads and
//!   parameter steps), `initial.*`, `current.v_dc` (the inverter's true DC link). The
//!   controllers' nominal models (`controllers[i].model`) are never touched. `[[grid]]`
//!   paths must be controller gains (`controllers[i].*`, `current.current_loop.*`) or the
//!   reference (`reference.*`, e.g. its amplitude).
//! * Relative variations take the nominal from the base scenario *with its defaults*, so
//!   a parameter the base file omits still has a nominal; a nominal of 0 must be varied in
//!   absolute terms. Both ends of every range (alone and all together) must give a valid
//!   plant; this is checked before anything runs.
//! * Every spec error names the key path, the file, line and column
//!   ([`SweepError::Spec`], exit status 2).
//!
//! # Reproducibility
//!
//! The draw of parameter k in run i is a pure function of (seed, i, k) ([`sample`]): the
//! results do not depend on `--jobs`, on sharding or on scheduling. All grid points and
//! controllers of run i see the same plant (common random numbers), so they are compared on
//! equal terms. `--shard K/M` computes the runs with `i mod M = K − 1`; [`merge`] checks that
//! the shards belong to the same sweep (fingerprint of spec, base, runs and seed) and are
//! complete, and writes exactly — byte for byte — the `runs.csv` and summary of a single run.
//!
//! # Outputs (in `--out DIR`)
//!
//! * `runs.csv`: one row per run × grid point × controller, in that order: `run`, `grid`,
//!   the grid values, `controller`, the sampled plant value of every parameter (its first
//!   path), `status` (`ok`, `diverged`, `invalid`), `diverged`, `divergence_time` (s),
//!   `pass`, the metrics of [`record::METRICS`], `message` (why it diverged). A divergent
//!   run is a row, never dropped, and does not stop the sweep.
//! * `summary.json`, `summary.md`: per controller (and grid point): runs, divergences, the
//!   fraction meeting `[pass]`, and the median, 5 %/95 % quantiles and worst case of every
//!   metric ([`summary`]).
//! * `box_iae.{png,svg}`, `box_chattering.{png,svg}`, `scatter.{png,svg}` ([`plot`]).
//! * `sweep.html`: a `<section>` for the HTML report (also [`SweepReport::html`]).
//! * `sweep.json`: the manifest `merge` reads. A shard writes only `runs.csv` and this.
//!
//! # Memory and order
//!
//! Simulations stream their metrics ([`pmsm_sim::MetricsSink`]); no trace is kept. Runs are
//! computed in blocks of about 2048 simulations: a block runs in parallel, its rows are
//! collected in order and written, then the next block starts. So rows come out in a fixed
//! order with at most one block in memory; the cost is a short idle tail per block (one
//! simulation per thread at most). The run indices of a shard are generated block by block.
//! [`merge`] streams too: run i is read from shard `i mod M + 1`, one row at a time. The only
//! O(N) state is the summary's one `f64` per row and metric, for exact quantiles
//! ([`summary`]; about 180 bytes per row).

#![forbid(unsafe_code)]
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cluster;
pub mod error;
mod exec;
pub mod merge_dir;
pub mod plot;
pub mod record;
pub mod sample;
pub mod spec;
pub mod summary;

use std::path::{Path, PathBuf};

pub use cluster::{shard_from_env, EnvShard};
pub use error::SweepError;
pub use exec::{ProgressMode, Shard, SweepOptions, SweepReport};
pub use merge_dir::merge_parent;
pub use spec::{Plan, MAX_RUNS};
pub use summary::Summary;

/// Key paths (`vary[0].path`, `controllers[3].k`): the shared syntax of every spec.
pub use pmsm_scenario::path;

/// The text of built-in sweep `name` (`scenarios/sweeps/NAME.toml`, embedded by
/// [`pmsm_scenario`], which lists them).
pub fn builtin_sweep(name: &str) -> Option<&'static str> {
    pmsm_scenario::builtin(pmsm_scenario::Kind::Sweep, name).ok().map(|b| b.text)
}

/// Runs the sweep described by `spec_source` and writes its outputs into `out_dir`
/// (created if needed; every file is written to a temporary file and renamed).
///
/// * `spec_name`: how messages name the spec (its path, or `built-in sweep fig3-robust`);
/// * `spec_path`: the spec's file, if any — a `base` given as a relative path is resolved
///   from its directory;
/// * `opts`: the command-line options (`--runs`, `--seed`, `--jobs`, `--shard`, progress).
///
/// Errors: [`SweepError::Spec`] / [`SweepError::Usage`] for bad input, [`SweepError::Io`] /
/// [`SweepError::Json`] / [`SweepError::Output`] if an output cannot be written. Divergent
/// simulations are not errors.
pub fn run(
    spec_source: &str,
    spec_name: &str,
    spec_path: Option<&Path>,
    opts: &SweepOptions,
    out_dir: &Path,
) -> Result<SweepReport, SweepError> {
    exec::run(spec_source, spec_name, spec_path, opts, out_dir)
}

/// Combines the output directories of the shards `1/M … M/M` of one sweep into `out_dir`:
/// the same `runs.csv`, `summary.json`, `summary.md`, plots and `sweep.html` as a single run
/// of the whole sweep. Shards from different sweeps (spec, base, runs, seed or pmsm
/// version), missing, unfinished or repeated shards (all named at once, before anything is
/// written; [`merge_dir`]), and rows outside their shard are [`SweepError::Usage`] errors.
/// A non-zero `stop` (a signal number, set by a handler) ends the merge with
/// [`SweepError::Interrupted`], its temporaries removed and nothing written.
pub fn merge(
    shard_dirs: &[PathBuf],
    out_dir: &Path,
    no_plots: bool,
    stop: Option<&std::sync::atomic::AtomicUsize>,
) -> Result<SweepReport, SweepError> {
    merge_dir::merge(shard_dirs, None, out_dir, no_plots, stop)
}

/// Reads and validates a spec without running anything: the [`Plan`] a run would follow.
pub fn check(
    spec_source: &str,
    spec_name: &str,
    spec_path: Option<&Path>,
) -> Result<Plan, SweepError> {
    spec::load(spec_source, spec_name, spec_path, None, None)
}
