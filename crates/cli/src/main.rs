//! `pmsm`: the command-line front end of pmsm-servo.
//!
//! `main` → [`run`] → [`ExitCode`]: 0 success, 2 bad input or usage, 1 run failure.

mod cli;
mod cluster;
mod commands;
mod csv;
mod error;
mod output;
mod paper;
mod pil;
mod plot;
mod report;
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
        Command::Validate(a) => commands::validate(a),
        Command::Sweep(a) => studies::sweep(a),
        Command::Tune(a) => studies::tune(a),
        Command::Pil(a) => pil::pil(a),
        Command::Scenario { action } => commands::scenario(action),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", e.message);
            e.exit_code()
        }
    }
}
