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
    /// `<out>/metrics.json` and `<out>/summary.md`, where <name> is the scenario's `name`.
    Run(RunArgs),
    /// Check a scenario file (syntax, unknown keys, types, ranges) without running it.
    ///
    /// Prints "ok" and a one-line description on success; on error names the key path,
    /// line and column and what was expected, and exits with status 2.
    Validate(ValidateArgs),
    /// List or print the built-in scenarios.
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
    /// Array elements are addressed by index, e.g. `controllers.0.gains.c=50`. Repeatable.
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
}

/// `pmsm scenario ...`
#[derive(Debug, Subcommand)]
pub enum ScenarioAction {
    /// List the built-in scenarios with a one-line description each.
    List,
    /// Print a built-in scenario as TOML (`pmsm run` accepts the output unchanged).
    Show {
        /// Built-in name, e.g. fig3 (see `pmsm scenario list`).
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
    fn run_requires_a_scenario() {
        assert!(Cli::try_parse_from(["pmsm", "run"]).is_err());
    }
}
