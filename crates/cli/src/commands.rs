//! The commands: `run`, `validate`, `scenario list|show` (and `paper`, in [`crate::paper`]).

use std::io::Write as _;
use std::path::Path;

use serde_json::{Map, Value};

use crate::cli::{RunArgs, ScenarioAction, ValidateArgs};
use crate::csv::Precision;
use crate::error::{CliError, Result};
use crate::runs::{simulate, write_scenario, ScenarioRun};
use crate::scenario::{check_first_sample, check_work, load_builtin, load_file, work};
pub use pmsm_output::{mean_present, num};
use pmsm_output::{Block, Report, Section, Table};
use pmsm_sim::file_stem;

/// Prints to stdout; a closed pipe (`pmsm ... | head`) is not an error worth a panic.
pub fn print(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

/// An optional number, `–` when absent.
pub fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), num)
}

/// The metrics table of several scenario runs (units in the headers).
pub fn metrics_table(runs: &[&ScenarioRun]) -> Table {
    let mut t = Table::new([
        "scenario",
        "controller",
        "IAE (rad·s)",
        "max |e| (rad)",
        "final |e| (rad)",
        "rise 10–90 % (ms, mean)",
        "overshoot (%, max)",
        "settling 2 % (ms, mean)",
        "peak |u| (A)",
        "RMS u (A)",
        "TV(u)/s steady (A/s)",
        "HF RMS u steady (A)",
        "Ê end (A)",
    ]);
    for s in runs {
        for r in &s.runs {
            let m = &r.metrics;
            let ms = |v: Option<f64>| v.map(|x| x * 1e3);
            let with_count = |(mean, n, total): (Option<f64>, usize, usize)| {
                let v = opt(ms(mean));
                if n < total {
                    format!("{v} ({n}/{total} steps)")
                } else {
                    v
                }
            };
            let rise = with_count(mean_present(m.steps.iter().map(|s| s.rise_time)));
            let settle = with_count(mean_present(m.steps.iter().map(|s| s.settling_time)));
            let overshoot = m
                .steps
                .iter()
                .map(|s| s.overshoot)
                .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
            t.push([
                s.id.clone(),
                r.name.clone(),
                num(m.iae),
                num(m.max_abs_error),
                num(m.final_error),
                rise,
                opt(overshoot),
                settle,
                num(m.peak_command),
                num(m.rms_command),
                opt(m.tv_per_s_steady),
                opt(m.hf_rms_steady),
                opt(m.e_hat_end),
            ]);
        }
    }
    t
}

/// `metrics.json`: `{ scenario id: { controller name: metrics } }`.
pub fn metrics_json(runs: &[&ScenarioRun]) -> Result<Value> {
    let mut root = Map::new();
    for s in runs {
        let mut per = Map::new();
        for r in &s.runs {
            let v = serde_json::to_value(&r.metrics)
                .map_err(|source| CliError::Serialise { what: "the metrics", source })?;
            per.insert(r.name.clone(), v);
        }
        root.insert(s.id.clone(), Value::Object(per));
    }
    Ok(Value::Object(root))
}

/// Pretty JSON text with a final newline.
pub fn json_text(v: &Value) -> Result<String> {
    serde_json::to_string_pretty(v)
        .map(|mut s| {
            s.push('\n');
            s
        })
        .map_err(|source| CliError::Serialise { what: "JSON", source })
}

/// `pmsm run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let loaded = load_file(&args.scenario, &args.set.set)?;
    check_work(&loaded, args.work.max_work)?;
    check_first_sample(&loaded)?;
    let cfg = loaded.config();
    let id = file_stem(if cfg.name.is_empty() { "scenario" } else { &cfg.name });
    let head = cfg.description.split(';').next().unwrap_or("").trim();
    let title = if head.is_empty() { cfg.name.clone() } else { head.to_string() };
    let run = simulate(&loaded, &id, &title, Some(args.progress))?;
    // Nothing is written before the whole run succeeded.
    write_run_outputs(&args.out, &args.scenario, &run, args.precision, Vec::new(), &[])
}

/// Writes what `pmsm run` writes (traces, plots, metrics.json, summary.md, printed), with
/// traces at `precision`, `extra` sections after the metrics and `files` (name, text)
/// beside them (`pmsm pil`).
pub fn write_run_outputs(
    out: &Path,
    scenario: &Path,
    run: &ScenarioRun,
    precision: Precision,
    extra: Vec<Section>,
    files: &[(&str, String)],
) -> Result<()> {
    // Every file is staged and the destinations checked before the first is renamed.
    let (written, mut staging) = write_scenario(out, run, true, precision)?;
    staging.add(out.join("metrics.json"), json_text(&metrics_json(&[run])?)?);
    for (name, text) in files {
        staging.add(out.join(name), text.clone());
    }
    let names = files.iter().map(|(n, _)| n.to_string());
    let files: Vec<String> = written
        .files
        .iter()
        .cloned()
        .chain(names)
        .chain(["metrics.json".into(), "summary.md".into()])
        .collect();
    let mut sections = vec![
        Section {
            heading: "Scenario".into(),
            blocks: vec![Block::Text(format!("{}: {}", run.id, run.title))],
        },
        Section { heading: "Metrics".into(), blocks: vec![Block::Table(metrics_table(&[run]))] },
    ];
    sections.extend(extra);
    sections.push(Section {
        heading: "Files".into(),
        blocks: vec![Block::List(files.iter().map(|f| format!("{}/{f}", out.display())).collect())],
    });
    let report = Report { title: format!("pmsm run {}", scenario.display()), sections };
    staging.add(out.join("summary.md"), report.to_markdown(true));
    staging.commit()?;
    print(&report.to_markdown(false));
    Ok(())
}

/// `pmsm validate`: a scenario, or a sweep spec (top-level `base`) or a tuning spec
/// (top-level `gains`), each checked as what it is.
pub fn validate(args: &ValidateArgs) -> Result<()> {
    let text = pmsm_scenario::read_file(&args.scenario).map_err(CliError::Usage)?;
    // The top-level keys, before the first table header (a scenario has neither).
    let top: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with('['))
        .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim().trim_matches('"')))
        .collect();
    let kind = if top.contains(&"base") {
        Some("sweep")
    } else if text.lines().any(|l| l.trim().starts_with("[[gains]]")) {
        Some("tuning")
    } else {
        None
    };
    if let Some(kind) = kind {
        if !args.set.set.is_empty() {
            return Err(CliError::usage(format!(
                "--set applies to scenarios, not to a {kind} spec"
            )));
        }
        let name = args.scenario.display().to_string();
        let what = if kind == "sweep" {
            let plan = pmsm_sweep::check(&text, &name, Some(&args.scenario))?;
            format!(
                "{} runs × {} grid point(s) × {} controller(s)",
                plan.runs,
                plan.n_grid(),
                plan.controllers.len()
            )
        } else {
            let opts = pmsm_tune::TuneOptions::default();
            let p = pmsm_tune::Problem::load(&text, &args.scenario, &opts)?;
            format!("{} gain(s) of `{}`", p.gains.len(), p.spec.controller)
        };
        print(&format!("ok: {name} — a {kind} spec: {what}\n"));
        return Ok(());
    }
    let loaded = load_file(&args.scenario, &args.set.set)?;
    check_work(&loaded, args.work.max_work)?;
    check_first_sample(&loaded)?;
    let cfg = loaded.config();
    let names: Vec<&str> = cfg.controllers.iter().map(|c| c.name.as_str()).collect();
    print(&format!(
        "ok: {} — {}: {} controller(s) ({}), {} s at T_s = {} s, {} event(s); work {} plant steps (limit {})\n",
        args.scenario.display(),
        if cfg.name.is_empty() {
            "(unnamed scenario)".to_string()
        } else {
            format!("`{}`", cfg.name)
        },
        names.len(),
        names.join(", "),
        cfg.timing.duration,
        cfg.timing.ts,
        cfg.events.len(),
        work(&loaded),
        args.work.max_work
    ));
    Ok(())
}

/// `pmsm scenario list|show`.
pub fn scenario(action: &ScenarioAction) -> Result<()> {
    match action {
        ScenarioAction::List => {
            use pmsm_scenario::{builtins, Kind};
            let width = pmsm_scenario::BUILTINS.iter().map(|b| b.name.len()).max().unwrap_or(0);
            let mut text = String::new();
            for (kind, heading) in [
                (Kind::Scenario, "Scenarios (`pmsm run`, `pmsm paper`):"),
                (Kind::Sweep, "Sweeps (`pmsm sweep NAME`):"),
                (Kind::Tune, "Tuning specs (`pmsm tune NAME`):"),
            ] {
                if !text.is_empty() {
                    text.push('\n');
                }
                text.push_str(heading);
                text.push('\n');
                for b in builtins(kind) {
                    // A scenario's description is checked by loading it.
                    let description = match kind {
                        Kind::Scenario => load_builtin(b, &[])?.config().description.clone(),
                        _ => b.description(),
                    };
                    text.push_str(&format!("{:<width$} {description}\n", b.name));
                }
            }
            text.push_str("\n`pmsm scenario show NAME` prints one.\n");
            print(&text);
        }
        ScenarioAction::Show { name } => {
            let b = pmsm_scenario::BUILTINS.iter().find(|b| b.name == name).ok_or_else(|| {
                let names: Vec<&str> = pmsm_scenario::BUILTINS.iter().map(|b| b.name).collect();
                CliError::Usage(format!("no built-in `{name}`; available: {}", names.join(", ")))
            })?;
            print(b.text);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_four_significant_digits() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1234.5678), "1235");
        assert_eq!(num(1.23456), "1.235");
        assert_eq!(num(0.012345), "0.01235");
        assert_eq!(num(2000.4), "2000");
        assert_eq!(num(1.5e-5), "1.500e-5");
        assert_eq!(num(-2.5e6), "-2.500e6");
        assert_eq!(opt(None), "–");
    }

    #[test]
    fn mean_counts_missing_values() {
        assert_eq!(mean_present([Some(1.0), None, Some(3.0)].into_iter()), (Some(2.0), 2, 3));
        assert_eq!(mean_present([None].into_iter()), (None, 0, 1));
    }
}
