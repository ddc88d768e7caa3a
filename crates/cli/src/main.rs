//! `pmsm`: the command-line front end of pmsm-servo.
//!
//! `main` → [`run`] → [`ExitCode`]: 0 success, 2 bad input or usage, 1 run failure,
//! 128 + N a sweep or tuning stopped by signal N (130 SIGINT, 143 SIGTERM).

mod analyze;
mod cli;
mod cluster;
mod commands;
mod csv;
mod error;
mod fmu;
mod paper;
mod pil;
mod plot;
mod runs;
mod scenario;
mod studies;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command};

fn main() -> ExitCode {
    run(std::env::args_os())
}

/// Parses the arguments, runs the command, reports an error on stderr and returns the exit
/// status.
fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are "errors" printed on stdout with status 0; usage
            // errors go to stderr with status 2.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let result = match &cli.command {
        Command::Paper(a) => paper::paper(a),
        Command::Run(a) => commands::run(a),
        Command::Analyze(a) => analyze::analyze(a),
        Command::Validate(a) => commands::validate(a),
        Command::Sweep(a) => studies::sweep(a),
        Command::Tune(a) => studies::tune(a),
        Command::Pil(a) => pil::pil(a),
        Command::Fmu(a) => fmu::fmu(a),
        Command::Scenario { action } => commands::scenario(action),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The exit-status policy (README "Output contract"), the only one in the workspace:
/// `2` bad input or usage (an unreadable or invalid scenario or spec, a bad `--set` or
/// option, an unknown built-in), `1` run failure (a simulation diverged or faulted, an
/// output could not be written). Every variant is matched by name, so a new error variant
/// does not compile until it is classified here.
fn exit_code(e: &error::CliError) -> u8 {
    use error::CliError;
    use pmsm_output::OutputError;
    use pmsm_sim::SimError;
    use pmsm_sweep::SweepError;
    use pmsm_tune::TuneError;
    const INPUT: u8 = 2;
    const RUN: u8 = 1;
    // The shell's convention: 128 + the signal number (130 SIGINT, 143 SIGTERM).
    let interrupted = |signal: i32| 128u8.saturating_add(u8::try_from(signal).unwrap_or(u8::MAX));
    let output = |e: &OutputError| match e {
        OutputError::Write { .. }
        | OutputError::CreateDir { .. }
        | OutputError::Font
        | OutputError::Png(_)
        | OutputError::Draw(_) => RUN,
    };
    match e {
        CliError::Usage(_) | CliError::Document(_) => INPUT,
        CliError::Sim { source, .. } => match source {
            SimError::Invalid { .. } | SimError::Control { .. } => INPUT,
            SimError::Diverged { .. } | SimError::ControllerFault { .. } => RUN,
        },
        CliError::Context { source, .. } => exit_code(source),
        CliError::Output(e) => output(e),
        CliError::Serialise { .. } | CliError::Failed(_) => RUN,
        CliError::Sweep(e) => match e {
            SweepError::Spec(_) | SweepError::Usage(_) => INPUT,
            SweepError::Io { .. } | SweepError::Json { .. } => RUN,
            SweepError::Output(e) => output(e),
            SweepError::Interrupted { signal } => interrupted(*signal),
        },
        CliError::Analyze(e) => match e {
            pmsm_analyze::AnalyzeError::Invalid { .. } => INPUT,
            pmsm_analyze::AnalyzeError::Sim(s) => match s {
                SimError::Invalid { .. } | SimError::Control { .. } => INPUT,
                SimError::Diverged { .. } | SimError::ControllerFault { .. } => RUN,
            },
        },
        CliError::Tune(e) => match e {
            TuneError::Spec(_) | TuneError::InvalidSpec(_) => INPUT,
            TuneError::Threads(_) | TuneError::Json(_) | TuneError::Internal(_) => RUN,
            TuneError::Output(e) => output(e),
            TuneError::Interrupted { signal } => interrupted(*signal),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::CliError;

    #[test]
    fn a_failed_write_is_a_run_failure_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no/such/dir/a.txt");
        let err: CliError = pmsm_output::write_atomic(&target, b"x").unwrap_err().into();
        assert_eq!(exit_code(&err), 1);
        assert!(err.to_string().contains("a.txt"), "{err}");
        assert!(std::error::Error::source(&err).is_some(), "the I/O error is kept as the cause");
    }

    #[test]
    fn input_errors_exit_2_and_run_failures_1_through_every_wrapper() {
        let usage = CliError::Usage("--jobs must be >= 1".into());
        assert_eq!(exit_code(&usage), 2);
        let diverged = pmsm_sim::SimError::Diverged { time: 0.5, message: "|ω| > 1e6".into() };
        let sim = CliError::Sim { scenario: "fig3".into(), source: diverged };
        assert_eq!(sim.to_string(), "fig3: simulation diverged at t = 0.500000 s: |ω| > 1e6");
        let wrapped = sim.context("(scenario `fig3`, controller `cvsc`)".into());
        assert_eq!(exit_code(&wrapped), 1);
        assert!(wrapped.to_string().ends_with("|ω| > 1e6 (scenario `fig3`, controller `cvsc`)"));
        let shard: CliError = "0/3".parse::<pmsm_sweep::Shard>().unwrap_err().into();
        assert_eq!(exit_code(&shard), 2);
        let tune = CliError::Tune(pmsm_tune::TuneError::Internal("x".into()));
        assert_eq!(exit_code(&tune), 1);
        for (signal, code) in [(2, 130), (15, 143)] {
            let tune = CliError::Tune(pmsm_tune::TuneError::Interrupted { signal });
            let sweep = CliError::Sweep(pmsm_sweep::SweepError::Interrupted { signal });
            assert_eq!((exit_code(&tune), exit_code(&sweep)), (code, code));
        }
    }
}
