//! Command-line syntax (clap derive). Parsing only: the commands live in `commands`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Position control of a PMSM servo drive with sliding-mode controllers: runs scenarios,
/// reproduces the figures of Sayed Ahmed, Zhang & Wu (2008), writes traces, plots and a report.
#[derive(Debug, Parser)]
#[command(name = "pmsm", version, propagate_version = true)]
#[command(
    after_help = "Exit status: 0 success, 2 bad input or usage, 1 run failure (e.g. divergence).\n\
Start with `pmsm paper`; see `pmsm help <command>` for each command."
)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Reproduce the paper: Figs. 3–6 (with and without friction) and fig3-drive.
    ///
    /// Runs the built-in scenarios fig3, fig4, fig5, fig6 and fig3-drive (no files needed)
    /// and writes, under --out: per figure PNG and SVG plots and one CSV trace per controller
    /// (`<figure>/<controller>.csv`; the frictionless variants under `<figure>-nofriction/`),
    /// `metrics.json`, `summary.md` (metrics table and the paper's five claims, each with the
    /// metric that tests it and whether it holds) and a self-contained `report.html`.
    /// The summary is also printed.
    Paper(PaperArgs),
    /// Run one scenario file and write its traces, plots and metrics.
    ///
    /// Writes `<out>/<name>/<controller>.csv`, `<out>/<name>/<name>.png|.svg`,
    /// `<out>/metrics.json` and `<out>/summary.md`, where `<name>` is the scenario's `name`.
    Run(RunArgs),
    /// Analyse one controller of a scenario: chattering measured and predicted, frequency
    /// response, gain and phase margins.
    ///
    /// `--what chattering`: the dominant frequency and amplitude of s, i_q* and θ in the
    /// quiet part of the run (windowed periodogram), and the describing-function prediction
    /// of the limit cycle on the sampled loop (chattering/chattering.json, nyquist.csv,
    /// nyquist.png|.svg: the loop seen by the switching term against −1/N(a)).
    /// `--what freqresp`: the frequency response by sinestream injection at --inject
    /// (freqresp/freqresp.csv with omega, re, im, mag_db, phase_deg, thd; bode.png|.svg).
    /// `--what margins` (pid, cascade): the loop broken at the plant input, gain and phase
    /// margins and the disturbance rejection |θ/T_L| (margins/freqresp.csv is L,
    /// margins.json, disturbance.csv, plots). Without --what, all three. Writes
    /// summary.md and prints it; nothing is written unless everything succeeded.
    Analyze(AnalyzeArgs),
    /// Check a scenario file (syntax, unknown keys, types, ranges) without running it.
    ///
    /// Prints "ok" and a one-line description on success; on error names the key path,
    /// line and column and what was expected, and exits with status 2.
    Validate(ValidateArgs),
    /// Robustness sweep: Monte Carlo over the plant's uncertain parameters and grids over
    /// gains, in parallel, reproducible, shardable.
    ///
    /// Runs the sweep spec (a file, or a built-in such as `fig3-robust`; `pmsm scenario
    /// list` lists them, `pmsm scenario show fig3-robust` prints one to start from) and
    /// writes, under --out: `runs.csv` (one row per run × grid point × controller: sampled
    /// plant values, status, metrics), `summary.md` and `summary.json` (per controller:
    /// median, 5/95 % quantiles, worst case, divergences, fraction passing the spec's
    /// `[pass]` bounds), box and scatter plots (PNG + SVG), `sweep.html` (the section for a
    /// report), `report.html` (that section as a page) and `sweep.json` (the manifest
    /// `merge` reads). The same seed gives the same files whatever --jobs. The summary is
    /// printed. Progress: a bar on a terminal, a line every 10 % otherwise.
    ///
    /// `--shard K/M` computes only the runs i with i mod M = K - 1 (writes `runs.csv` and
    /// `sweep.json`); `pmsm sweep merge` combines the M shard directories into exactly the
    /// output of one unsharded run. On a cluster, `--shard auto` takes K and M from the
    /// scheduler's array index (Slurm, Kubernetes, AWS Batch) and writes `DIR/shard-K-of-M`,
    /// `pmsm sweep merge DIR` merges them into DIR, and `pmsm sweep plan` writes the job
    /// files (a Slurm array script or a Kubernetes Indexed Job, each with the merge).
    Sweep(SweepArgs),
    /// Gain tuning: the gains of one controller that minimise an objective, within bounds.
    ///
    /// Runs the tuning spec (a file, or a built-in such as `fig3-drive-adaptive`) with
    /// seeded, parallel differential evolution and writes, under --out: `tuned.toml` (the
    /// base scenario with the tuned gains, comments kept; `pmsm run` accepts it),
    /// `history.csv` (every evaluation), `convergence.png|.svg`, `comparison.md|.json`
    /// and `comparison.png|.svg` (start vs tuned gains). The comparison is printed.
    Tune(TuneArgs),
    /// Processor-in-the-loop: one controller of a scenario on an emulated Cortex-M4F.
    ///
    /// Runs the scenario's plant here and the controller `--controller` in f32 on QEMU's
    /// mps2-an386 (firmware/pil-m4, over its UART, in lockstep), then the same controller in
    /// f32 on the host (SIL), and writes what `pmsm run` writes (both runs as controllers
    /// `NAME (PIL)` and `NAME (SIL f32)`) plus `pil.json`: the bit-for-bit comparison of the
    /// commands, fault injection (NaN, ∞, out-of-range measurements) and instructions per
    /// update by input class for every controller of the scenario. Exits 1 if PIL and SIL
    /// differ or a fault injection fails.
    Pil(PilArgs),
    /// Write an FMI 2.0 co-simulation FMU of one controller of a scenario.
    ///
    /// `--part controller`: the position controller alone, a sampled block at the
    /// scenario's T_s (inputs theta_ref, omega_ref, alpha_ref, theta, omega; outputs iq_ref,
    /// s, e_hat, saturated, fault; its gains and nominal model as parameters).
    /// `--part closed-loop`: the whole scenario (plant, drive, sensors, controller, events;
    /// inputs: reference override, extra load torque, current command override; outputs
    /// theta, omega, i_d, i_q, iq_ref, u_d, u_q, s, e_hat). The archive holds
    /// modelDescription.xml, resources/pmsm.toml (the scenario) and
    /// binaries/linux64/MODEL.so, copied from libpmsm_fmu.so next to this executable
    /// (`cargo build --release` builds it) or from $PMSM_FMU_LIB.
    Fmu(FmuArgs),
    /// List or print the built-in scenarios, sweeps and tuning specs.
    Scenario {
        /// What to do with the built-ins.
        #[command(subcommand)]
        action: ScenarioAction,
    },
}

/// Overrides shared by `run`, `paper` and `validate`.
#[derive(Debug, Args, Clone, Default)]
pub struct SetArgs {
    /// Override one scenario value: KEY.PATH=VALUE, VALUE in TOML syntax (a bare word is
    /// taken as a string). Applied to the file before it is checked, exactly like the file.
    /// Array elements are addressed by index, e.g. `controllers.3.k=10`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Arguments of `pmsm paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output directory (created if needed; existing files of the same name are replaced).
    #[arg(long, value_name = "DIR", default_value = "out/paper")]
    pub out: PathBuf,
    /// Overrides applied to every built-in scenario of the paper.
    #[command(flatten)]
    pub set: SetArgs,
}

/// Arguments of `pmsm run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file (TOML); `pmsm scenario show fig3` prints an example.
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Output directory (default: `out`).
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Overrides.
    #[command(flatten)]
    pub set: SetArgs,
    /// The work limit.
    #[command(flatten)]
    pub work: WorkArgs,
    /// Show progress on stderr even when it is not a terminal (on a terminal a bar appears
    /// by itself once the run takes longer than 2 s).
    #[arg(long)]
    pub progress: bool,
    /// Precision of the CSV values: `f32` (≤ 9 significant digits, the default) or `f64`
    /// (shortest round-trip of the exact values, ≤ 17 digits, about twice the size).
    #[arg(long, value_enum, default_value = "f32")]
    pub precision: crate::csv::Precision,
}

/// The work limit of `run` and `validate`.
#[derive(Debug, Args, Clone)]
pub struct WorkArgs {
    /// Refuse a scenario whose work estimate (samples × substeps × controllers, i.e. plant
    /// integration steps) exceeds N; a release build does roughly 10 million a second per core.
    #[arg(long, value_name = "N", default_value_t = crate::scenario::DEFAULT_MAX_WORK)]
    pub max_work: u64,
}

/// What `pmsm analyze` computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AnalyzeWhat {
    /// Chattering: measured (spectrum of the quiet window) and predicted (describing function).
    Chattering,
    /// Frequency response by sinestream injection (--inject).
    Freqresp,
    /// Gain and phase margins at the plant input, disturbance rejection (pid, cascade).
    Margins,
}

/// Where `pmsm analyze --what freqresp` injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum InjectAt {
    /// The reference θ_d: the closed loop θ/θ_d.
    Reference,
    /// The plant input i_q*: the loop transfer L = −u_c/u.
    PlantInput,
    /// The load torque T_L: θ/T_L.
    Load,
}

/// Arguments of `pmsm analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The scenario: a file (SCENARIO.toml) or a built-in name such as `fig3`.
    #[arg(value_name = "SCENARIO.toml|NAME")]
    pub scenario: String,
    /// The controller to analyse (its `name` in the scenario).
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// What to compute (default: all three).
    #[arg(long, value_enum)]
    pub what: Option<AnalyzeWhat>,
    /// Injection point of --what freqresp.
    #[arg(long, value_enum, default_value = "reference")]
    pub inject: InjectAt,
    /// Injection amplitude (rad at the reference, A at the plant input, N·m at the load;
    /// default 0.01 rad, 0.5 A, 0.1 N·m).
    #[arg(long, value_name = "X")]
    pub amplitude: Option<f64>,
    /// Amplitudes per frequency of --what freqresp/margins: the amplitude at f is
    /// X·(f / 1 Hz)^K (0: the same at every frequency; e.g. −2 at the reference keeps the
    /// injected acceleration constant). K in [−4, 4].
    #[arg(long, value_name = "K", default_value_t = 0.0, allow_negative_numbers = true)]
    pub amplitude_slope: f64,
    /// Lowest frequency of the grid, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 1.0)]
    pub f_min: f64,
    /// Highest frequency of the grid, Hz (default: the Nyquist frequency 1/(2 T_s)).
    #[arg(long, value_name = "HZ")]
    pub f_max: Option<f64>,
    /// Number of frequencies (log-spaced).
    #[arg(long, value_name = "N", default_value_t = 40)]
    pub points: usize,
    /// Output directory (default: `out/analyze/<scenario>-<controller>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Overrides applied to the scenario.
    #[command(flatten)]
    pub set: SetArgs,
}

/// Arguments of `pmsm pil`.
#[derive(Debug, Args)]
pub struct PilArgs {
    /// The scenario: a file (SCENARIO.toml) or a built-in name such as `fig3`.
    #[arg(value_name = "SCENARIO.toml|NAME")]
    pub scenario: String,
    /// The controller to run on the MCU (its `name` in the scenario).
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/pil")]
    pub out: PathBuf,
    /// Simulated duration, s (default: the scenario's `timing.duration`).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// The firmware image (ELF) of firmware/pil-m4.
    #[arg(long, value_name = "ELF", default_value_os_t = crate::pil::default_firmware())]
    pub firmware: PathBuf,
    /// The emulator.
    #[arg(long, value_name = "PATH", default_value = "qemu-system-arm")]
    pub qemu: PathBuf,
}

/// Which part of the scenario an FMU holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FmuPart {
    /// The position controller alone.
    Controller,
    /// Plant, drive, sensors, controller and events.
    ClosedLoop,
}

/// Arguments of `pmsm fmu`.
#[derive(Debug, Args)]
pub struct FmuArgs {
    /// The scenario: a file (ends in .toml or contains /) or a built-in name such as fig3.
    #[arg(value_name = "SCENARIO.toml|NAME")]
    pub scenario: String,
    /// The controller, by its `name` in the scenario.
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// What the FMU holds.
    #[arg(long, value_enum)]
    pub part: FmuPart,
    /// The archive to write (default: `<modelIdentifier>.fmu` in the working directory).
    #[arg(long, value_name = "X.fmu")]
    pub out: Option<PathBuf>,
    /// Overrides.
    #[command(flatten)]
    pub set: SetArgs,
}

/// Arguments of `pmsm validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The scenario file (TOML).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Overrides, checked like in `run`.
    #[command(flatten)]
    pub set: SetArgs,
    /// The work limit, checked like in `run`.
    #[command(flatten)]
    pub work: WorkArgs,
}

/// Arguments of `pmsm sweep`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge`: combine shard outputs.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep spec: a TOML file, or a built-in name (e.g. fig3-robust).
    #[arg(value_name = "SPEC.toml|NAME", required = true)]
    pub spec: Option<String>,
    /// Output directory (default: `out/sweep/<name>`, `<name>` the built-in's name or the
    /// file's stem). A shard's default is `out/sweep/<name>/shard-K-of-M`; with
    /// `--shard auto`, DIR is the sweep's directory and the shard writes `DIR/shard-K-of-M`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Number of Monte Carlo runs (overrides the spec's `runs`; more than 1000000 needs
    /// --many-runs).
    #[arg(long, value_name = "N")]
    pub runs: Option<u64>,
    /// Confirms a --runs above 1000000 (the summary keeps every row's metrics in memory,
    /// about 200 bytes per row).
    #[arg(long)]
    pub many_runs: bool,
    /// Seed of the draws (overrides the spec's `seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads, 1 to 4 per core (default: all cores); the results do not depend on it.
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Compute only shard K of M (1 <= K <= M), or `auto`: the shard from a batch
    /// scheduler's array index (SLURM_ARRAY_TASK_ID with _MIN and _COUNT or _MAX;
    /// JOB_COMPLETION_INDEX of a Kubernetes Indexed Job with --shards M;
    /// AWS_BATCH_JOB_ARRAY_INDEX with _SIZE or --shards M).
    #[arg(long, value_name = "K/M|auto")]
    pub shard: Option<String>,
    /// With `--shard auto`: the number of shards M, where the environment does not say
    /// (Kubernetes: the Job's `completions`); checked against it where it does.
    #[arg(long, value_name = "M", requires = "shard")]
    pub shards: Option<u64>,
    /// Do not write the PNG/SVG plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// `pmsm sweep merge ...`, `pmsm sweep plan ...`
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Combine the output directories of shards 1/M ... M/M of one sweep into the output of
    /// a single run (byte for byte the same `runs.csv` and summary).
    ///
    /// Give the sweep's directory (the parent of its `shard-K-of-M` directories, as
    /// `--shard auto` and `pmsm sweep plan` write them; the merged output then goes into it),
    /// or every shard directory and --out. Any missing or repeated shard, and any shard of
    /// another spec, seed or pmsm version, is named and nothing is written (exit 2).
    Merge {
        /// The sweep's directory, or all M shard directories (any order).
        #[arg(value_name = "DIR|SHARD_DIR...", required = true, num_args = 1..)]
        dirs: Vec<PathBuf>,
        /// Output directory of the merged sweep (default: the sweep's directory DIR).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Do not write the PNG/SVG plots.
        #[arg(long)]
        no_plots: bool,
        /// Wait up to SECONDS for shards that have not finished (with the sweep's directory;
        /// e.g. a merge Job started beside the shards).
        #[arg(long, value_name = "SECONDS")]
        wait: Option<u64>,
    },
    /// Write ready-to-submit cluster jobs for a sweep in M shards, and its merge.
    ///
    /// `--emit slurm` writes into DIR `shards.sbatch` (an array job of M tasks running
    /// `pmsm sweep SPEC --shard auto --out DIR` with this binary's absolute path; the nodes
    /// must share DIR), `merge.sbatch` and `submit.sh` (submits both, the merge depending on
    /// the whole array; run it with `sh DIR/submit.sh`). `--emit k8s` writes
    /// `DIR/sweep-k8s.yaml` (a ReadWriteMany PersistentVolumeClaim, a ConfigMap with a spec
    /// file, an Indexed Job of M completions running --image, and the merge Job; submit with
    /// `kubectl apply -f`).
    Plan {
        /// The sweep spec: a TOML file, or a built-in name (e.g. fig3-robust).
        #[arg(value_name = "SPEC.toml|NAME")]
        spec: String,
        /// Number of shards M (array tasks, Kubernetes completions).
        #[arg(long, value_name = "M")]
        shards: u64,
        /// Which scheduler's job files to write.
        #[arg(long, value_enum)]
        emit: EmitKind,
        /// Where the job files go (default `out/sweep/<name>`); for Slurm also the sweep's
        /// output (the shards and the merged result).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Container image with `pmsm` on its PATH (required for k8s).
        #[arg(long, value_name = "IMAGE")]
        image: Option<String>,
        /// Number of Monte Carlo runs, passed on to the shards (overrides the spec's `runs`).
        #[arg(long, value_name = "N")]
        runs: Option<u64>,
        /// Seed, passed on to the shards (overrides the spec's `seed`).
        #[arg(long, value_name = "S")]
        seed: Option<u64>,
        /// CPUs per shard (Slurm --cpus-per-task, the pod's CPU request; the shard's --jobs).
        #[arg(long, value_name = "C", default_value_t = 1)]
        cpus_per_task: u64,
        /// The merge writes no PNG/SVG plots.
        #[arg(long)]
        no_plots: bool,
    },
}

/// `--emit` of `pmsm sweep plan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EmitKind {
    /// A Slurm array job (sbatch), the merge as a dependent job.
    Slurm,
    /// A Kubernetes Indexed Job and a merge Job.
    K8s,
}

/// Arguments of `pmsm tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The tuning spec: a TOML file, or a built-in name (e.g. fig3-drive-adaptive).
    #[arg(value_name = "SPEC.toml|NAME")]
    pub spec: String,
    /// Output directory (default: `out/tune/<name>`, `<name>` the built-in's name or the
    /// file's stem).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads, 1 to 4 per core (default: all cores); the result does not depend on it.
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Seed of the optimiser (overrides the spec's `seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Evaluation budget (overrides `budget.max_evals`).
    #[arg(long, value_name = "N")]
    pub max_evals: Option<u64>,
    /// Wall-time budget in seconds, checked between generations (overrides
    /// `budget.max_time`).
    #[arg(long, value_name = "SECONDS")]
    pub max_time: Option<f64>,
}

/// `pmsm scenario ...`
#[derive(Debug, Subcommand)]
pub enum ScenarioAction {
    /// List the built-in scenarios, sweeps and tuning specs, one line each.
    List,
    /// Print a built-in as TOML (`pmsm run`, `pmsm sweep` or `pmsm tune` accepts the output
    /// unchanged as a file).
    Show {
        /// Built-in name, e.g. fig3 or fig3-robust (see `pmsm scenario list`).
        name: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn parses_repeated_set_and_defaults() {
        let cli = Cli::try_parse_from(["pmsm", "paper", "--set", "a.b=1", "--set", "c=2"]).unwrap();
        match cli.command {
            Command::Paper(p) => {
                assert_eq!(p.out, PathBuf::from("out/paper"));
                assert_eq!(p.set.set, ["a.b=1", "c=2"]);
            }
            other => panic!("parsed as {other:?}"),
        }
    }

    #[test]
    fn sweep_takes_a_spec_or_merge() {
        let cli = Cli::try_parse_from(["pmsm", "sweep", "fig3-robust", "--runs", "4"]).unwrap();
        let Command::Sweep(s) = cli.command else { panic!() };
        assert_eq!(
            (s.spec.as_deref(), s.runs, s.action.is_none()),
            (Some("fig3-robust"), Some(4), true)
        );
        let cli = Cli::try_parse_from(["pmsm", "sweep", "merge", "a", "b", "--out", "m"]).unwrap();
        let Command::Sweep(s) = cli.command else { panic!() };
        assert!(matches!(s.action, Some(SweepAction::Merge { ref dirs, .. }) if dirs.len() == 2));
        assert!(Cli::try_parse_from(["pmsm", "sweep"]).is_err());
        assert!(
            Cli::try_parse_from(["pmsm", "sweep", "merge"]).is_err(),
            "a directory is required"
        );
    }

    #[test]
    fn run_requires_a_scenario() {
        assert!(Cli::try_parse_from(["pmsm", "run"]).is_err());
    }
}
