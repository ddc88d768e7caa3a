//! Runs the built-in `fig3-robust` sweep through the library entry point, as `pmsm sweep
//! fig3-robust` does:
//!
//! `cargo run --release -p pmsm-sweep --example fig3_robust -- OUT_DIR [RUNS] [K/M]`

use std::path::PathBuf;

use pmsm_sweep::{run, SweepOptions};

fn main() -> std::process::ExitCode {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/fig3-robust".into()));
    let runs = args.next().and_then(|s| s.parse().ok());
    let shard = match args.next().map(|s| s.parse()) {
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
        None => None,
    };
    let spec = pmsm_sweep::builtin_sweep("fig3-robust").unwrap_or_default();
    let opts = SweepOptions { runs, shard, ..SweepOptions::default() };
    match run(spec, "built-in sweep fig3-robust", None, &opts, &out) {
        Ok(r) => {
            println!("{}", r.summary_markdown);
            println!(
                "{} rows ({} diverged) in {:.2} s -> {}",
                r.rows,
                r.diverged,
                r.elapsed,
                out.display()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            // The `pmsm` command's exit-status policy lives in its main.rs; an example just fails.
            std::process::ExitCode::FAILURE
        }
    }
}
