//! Result files: atomic writes, the history CSV, the comparison table (Markdown + JSON).

use std::fmt::Write as _;

use serde::Serialize;

use crate::objective::{Cost, Outcome};

/// Shortest round-trip formatting of a float (`{}` of f64 round-trips in Rust).
pub fn num(x: f64) -> String {
    format!("{x}")
}

/// The metrics of one side of the comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Side {
    /// Gains by path.
    pub gains: Vec<(String, f64)>,
    /// Objective (aggregated over the samples).
    pub objective: f64,
    /// Cost terms on the nominal scenario.
    pub nominal_cost: Cost,
    /// How the nominal run ended: "finished", "diverged: ..." or "invalid: ...".
    pub status: String,
    /// Metrics of the nominal run (absent if it did not finish).
    pub iae: Option<f64>,
    /// ITAE, rad·s².
    pub itae: Option<f64>,
    /// max |e|, rad.
    pub max_abs_error: Option<f64>,
    /// Mean |e| over the final window, rad.
    pub final_error: Option<f64>,
    /// Σ|Δi_q*|/T, A/s.
    pub tv_per_s: Option<f64>,
    /// The same over quiet rows, A/s.
    pub tv_per_s_steady: Option<f64>,
    /// High-passed RMS of i_q*, A.
    pub hf_rms: Option<f64>,
    /// Peak |i_q*|, A.
    pub peak_command: Option<f64>,
    /// Peak true |i_q|, A.
    pub peak_current: Option<f64>,
    /// RMS i_q*, A.
    pub rms_command: Option<f64>,
    /// Fraction of rows with the controller's output clipped.
    pub saturated_fraction: Option<f64>,
    /// Copper loss, J.
    pub copper_loss: Option<f64>,
    /// max Ê, A.
    pub e_hat_max: Option<f64>,
    /// Plant samples that diverged or were rejected.
    pub failed_samples: usize,
}

impl Side {
    /// Builds a side from the nominal outcome.
    pub fn new(
        gains: Vec<(String, f64)>,
        objective: f64,
        cost: Cost,
        o: &Outcome,
        failed: usize,
    ) -> Side {
        let mut s = Side {
            gains,
            objective,
            nominal_cost: cost,
            status: "finished".into(),
            iae: None,
            itae: None,
            max_abs_error: None,
            final_error: None,
            tv_per_s: None,
            tv_per_s_steady: None,
            hf_rms: None,
            peak_command: None,
            peak_current: None,
            rms_command: None,
            saturated_fraction: None,
            copper_loss: None,
            e_hat_max: None,
            failed_samples: failed,
        };
        match o {
            Outcome::Finished { metrics: m, peak_current } => {
                s.iae = Some(m.iae);
                s.itae = Some(m.itae);
                s.max_abs_error = Some(m.max_abs_error);
                s.final_error = Some(m.final_error);
                s.tv_per_s = Some(m.tv_per_s);
                s.tv_per_s_steady = m.tv_per_s_steady;
                s.hf_rms = Some(m.hf_rms);
                s.peak_command = Some(m.peak_command);
                s.peak_current = Some(*peak_current);
                s.rms_command = Some(m.rms_command);
                s.saturated_fraction = Some(m.saturated_fraction);
                s.copper_loss = Some(m.copper_loss);
                s.e_hat_max = m.e_hat_max;
            }
            Outcome::Diverged { time, message, .. } => {
                s.status = format!("diverged at {time} s: {message}")
            }
            Outcome::Invalid { message } => s.status = format!("invalid: {message}"),
        }
        s
    }
}

fn cell(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.4}"))
}

/// A table row: its label and how to read the value from a side.
type Row = (&'static str, fn(&Side) -> Option<f64>);

/// The before/after table in Markdown.
pub fn markdown(title: &str, start: &Side, tuned: &Side, notes: &[String]) -> String {
    let mut s = format!("# {title}\n\n| | start | tuned |\n|---|---:|---:|\n");
    for ((k, a), (_, b)) in start.gains.iter().zip(&tuned.gains) {
        let _ = writeln!(s, "| `{k}` | {} | {} |", num(*a), num(*b));
    }
    let _ = writeln!(s, "| **objective J** | {:.6} | {:.6} |", start.objective, tuned.objective);
    let rows: [Row; 13] = [
        ("IAE (rad·s)", |x| x.iae),
        ("ITAE (rad·s²)", |x| x.itae),
        ("max abs error (rad)", |x| x.max_abs_error),
        ("final error (rad)", |x| x.final_error),
        ("TV of i_q* (A/s)", |x| x.tv_per_s),
        ("TV of i_q*, steady (A/s)", |x| x.tv_per_s_steady),
        ("HF RMS of i_q* (A)", |x| x.hf_rms),
        ("peak i_q* (A)", |x| x.peak_command),
        ("peak i_q (A)", |x| x.peak_current),
        ("RMS i_q* (A)", |x| x.rms_command),
        ("saturated fraction", |x| x.saturated_fraction),
        ("copper loss (J)", |x| x.copper_loss),
        ("max Ê (A)", |x| x.e_hat_max),
    ];
    for (name, f) in rows {
        let _ = writeln!(s, "| {name} | {} | {} |", cell(f(start)), cell(f(tuned)));
    }
    let _ = writeln!(s, "| nominal run | {} | {} |", start.status, tuned.status);
    let _ = writeln!(
        s,
        "| failed plant samples | {} | {} |",
        start.failed_samples, tuned.failed_samples
    );
    s.push('\n');
    for n in notes {
        let _ = writeln!(s, "- {n}");
    }
    s
}
