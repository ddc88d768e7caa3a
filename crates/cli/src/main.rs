//! `pmsm`: the command-line front end of pmsm-servo.
//!
//! `main` → [`run`] → [`ExitCode`]: 0 success, 2 bad input or usage, 1 run failure.

mod cli;
// The output plumbing is used by the commands, wired in once the simulator lands.
#[allow(dead_code)]
mod csv;
#[allow(dead_code)]
mod doc;
#[allow(dead_code)]
mod error;
#[allow(dead_code)]
mod output;
#[allow(dead_code)]
mod plot;
#[allow(dead_code)]
mod report;

use std::process::ExitCode;

use clap::Parser;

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
    let cli = match cli::Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are "errors" printed on stdout with status 0; usage
            // errors go to stderr with status 2.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let _ = cli;
    ExitCode::SUCCESS
}
