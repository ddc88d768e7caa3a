//! Runs a tuning spec: `cargo run --release -p pmsm-tune --example tune -- SPEC.toml [OUT] [JOBS]`
//! (what `pmsm tune` does; built-in scenario names are `pmsm scenario list`'s).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(spec) = args.first().map(PathBuf::from) else {
        eprintln!("usage: tune SPEC.toml [OUT] [JOBS]");
        return ExitCode::from(2);
    };
    let out = args.get(1).map_or_else(|| PathBuf::from("out/tune"), PathBuf::from);
    let jobs = args.get(2).and_then(|j| j.parse().ok());
    let text = match std::fs::read_to_string(&spec) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", spec.display());
            return ExitCode::from(2);
        }
    };
    let opts = pmsm_tune::TuneOptions { jobs, progress: true, ..Default::default() };
    let t = std::time::Instant::now();
    match pmsm_tune::tune(&text, &spec, &opts, &out) {
        Ok(r) => {
            println!("{}", r.summary);
            println!("search {:.2} s, total {:.2} s", r.search_seconds, t.elapsed().as_secs_f64());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            // The `pmsm` command's exit-status policy lives in its main.rs; an example just fails.
            ExitCode::FAILURE
        }
    }
}
