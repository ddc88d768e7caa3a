//! The per-controller summary: counts, pass fraction and quantiles of every metric, from
//! the rows of `runs.csv` (in memory during a run, parsed back in a merge — the same
//! numbers, because floats are written in shortest round-trip form).
//!
//! Memory: the exact quantiles need every value, so the accumulator keeps one `f64` per
//! (row, metric) and two per row for the scatter plot — about 180 bytes per row; traces are
//! never kept. A streaming quantile sketch (P², t-digest) would be flat but approximate,
//! and shard merging would then not reproduce the single-run summary exactly.

use serde::{Deserialize, Serialize};

use crate::record::{Record, Status, METRICS, NM};

/// What a summary needs to know about a sweep besides its rows (also the `sweep.json`
/// manifest that `merge` reads from each shard).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Manifest format version (1).
    pub format: u32,
    /// The pmsm version that computed the rows (`merge` refuses shards of another one;
    /// empty in manifests written before it was recorded).
    #[serde(default)]
    pub version: String,
    /// Sweep name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Hash of the spec text, base scenario text, runs and seed (hex).
    pub fingerprint: String,
    /// Seed.
    pub seed: u64,
    /// Number of Monte Carlo runs N of the whole sweep.
    pub runs: u64,
    /// Which slice this output holds: `[K, M]` (1-based K), or `None` for the whole sweep.
    pub shard: Option<[u64; 2]>,
    /// Controller names.
    pub controllers: Vec<String>,
    /// Grid paths.
    pub grid_paths: Vec<String>,
    /// Per grid point, the value of each grid path (TOML text).
    pub grid_labels: Vec<Vec<String>>,
    /// Uncertain parameters.
    pub parameters: Vec<ParamInfo>,
    /// Pass/fail spec: every bound must hold and the run must not diverge.
    pub pass: Vec<PassBound>,
    /// Scatter plot (parameter name, metric name).
    pub scatter: Option<[String; 2]>,
}

/// One uncertain parameter, as the summary states it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamInfo {
    /// Column name.
    pub name: String,
    /// Key paths written with the same draw.
    pub paths: Vec<String>,
    /// Nominal value of each path.
    pub nominal: Vec<f64>,
    /// E.g. `relative, uniform [-0.5, 0.5]`.
    pub distribution: String,
}

/// One bound of the pass/fail spec.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PassBound {
    /// Metric column.
    pub metric: String,
    /// Upper bound (inclusive), in the metric's unit.
    pub max: f64,
}

/// Quantiles of one metric over the rows of a group that ran to the end and have a value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricSummary {
    /// Metric column.
    pub metric: String,
    /// Number of values.
    pub n: u64,
    /// Rows of the group without a value (diverged, invalid, or undefined e.g. a step that
    /// never settled).
    pub missing: u64,
    /// Median.
    pub median: Option<f64>,
    /// 5 % quantile.
    pub q05: Option<f64>,
    /// 95 % quantile.
    pub q95: Option<f64>,
    /// Worst case = largest value (every metric here is "smaller is better").
    pub worst: Option<f64>,
}

/// Summary of one grid point × controller.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupSummary {
    /// Controller name plus grid values.
    pub label: String,
    /// Controller name.
    pub controller: String,
    /// Grid point index.
    pub grid: usize,
    /// Rows (= runs).
    pub runs: u64,
    /// Rows that ran to the end.
    pub ok: u64,
    /// Rows that diverged.
    pub diverged: u64,
    /// Rows whose sampled plant the simulator rejected.
    pub invalid: u64,
    /// Rows meeting the pass/fail spec.
    pub pass: u64,
    /// pass / runs.
    pub pass_fraction: f64,
    /// One entry per metric column.
    pub metrics: Vec<MetricSummary>,
}

/// The whole summary (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The sweep.
    pub sweep: Meta,
    /// Total rows.
    pub rows: u64,
    /// How the quantiles are computed.
    pub quantiles: String,
    /// One entry per grid point × controller.
    pub groups: Vec<GroupSummary>,
}

#[derive(Clone, Debug, Default)]
struct Group {
    runs: u64,
    ok: u64,
    diverged: u64,
    invalid: u64,
    pass: u64,
    values: Vec<Vec<f64>>,
    scatter: Vec<(f64, f64)>,
}

/// Collects rows for the summary and the plots.
#[derive(Clone, Debug)]
pub struct Accumulator {
    groups: Vec<Group>,
    n_controllers: usize,
    scatter: Option<(usize, usize)>,
    rows: u64,
}

/// Quantile of sorted `x` at probability `p`: linear interpolation between order statistics,
/// `h = (n − 1)p`, `q = x₍⌊h⌋₎ + (h − ⌊h⌋)(x₍⌊h⌋+1₎ − x₍⌊h⌋₎)` (Hyndman & Fan 1996, type 7,
/// R's default).
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let a = *sorted.get(lo)?;
    let b = *sorted.get(lo + 1).unwrap_or(&a);
    Some(a + (h - lo as f64) * (b - a))
}

impl Accumulator {
    /// For `n_groups` groups of `n_controllers` controllers; `scatter` = (parameter index,
    /// metric index) to collect for the scatter plot.
    pub fn new(n_groups: usize, n_controllers: usize, scatter: Option<(usize, usize)>) -> Self {
        let g = Group { values: vec![Vec::new(); NM], ..Group::default() };
        Self { groups: vec![g; n_groups], n_controllers: n_controllers.max(1), scatter, rows: 0 }
    }

    /// Adds one row.
    pub fn add(&mut self, r: &Record) {
        self.rows += 1;
        let Some(g) = self.groups.get_mut(r.grid * self.n_controllers + r.controller) else {
            return;
        };
        g.runs += 1;
        match r.status {
            Status::Ok => g.ok += 1,
            Status::Diverged { .. } => g.diverged += 1,
            Status::Invalid { .. } => g.invalid += 1,
        }
        g.pass += r.pass as u64;
        for (vals, m) in g.values.iter_mut().zip(r.metrics) {
            if let Some(x) = m {
                vals.push(x);
            }
        }
        if let Some((p, m)) = self.scatter {
            if let (Some(&x), Some(Some(y))) = (r.params.get(p), r.metrics.get(m)) {
                g.scatter.push((x, *y));
            }
        }
    }

    /// Sorted values of metric `m` per group (for the box plots).
    pub fn sorted_values(&self, m: usize) -> Vec<Vec<f64>> {
        self.groups
            .iter()
            .map(|g| {
                let mut v = g.values.get(m).cloned().unwrap_or_default();
                v.sort_by(f64::total_cmp);
                v
            })
            .collect()
    }

    /// Scatter points per group.
    pub fn scatter_points(&self) -> Vec<&[(f64, f64)]> {
        self.groups.iter().map(|g| g.scatter.as_slice()).collect()
    }

    /// Total rows added.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The summary.
    pub fn summary(&self, meta: &Meta, labels: &[String]) -> Summary {
        let groups = self
            .groups
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let metrics = METRICS
                    .iter()
                    .zip(&g.values)
                    .map(|(name, vals)| {
                        let mut v = vals.clone();
                        v.sort_by(f64::total_cmp);
                        MetricSummary {
                            metric: name.to_string(),
                            n: v.len() as u64,
                            missing: g.runs - v.len() as u64,
                            median: quantile(&v, 0.5),
                            q05: quantile(&v, 0.05),
                            q95: quantile(&v, 0.95),
                            worst: v.last().copied(),
                        }
                    })
                    .collect();
                GroupSummary {
                    label: labels.get(i).cloned().unwrap_or_default(),
                    controller: meta
                        .controllers
                        .get(i % self.n_controllers)
                        .cloned()
                        .unwrap_or_default(),
                    grid: i / self.n_controllers,
                    runs: g.runs,
                    ok: g.ok,
                    diverged: g.diverged,
                    invalid: g.invalid,
                    pass: g.pass,
                    pass_fraction: if g.runs > 0 { g.pass as f64 / g.runs as f64 } else { 0.0 },
                    metrics,
                }
            })
            .collect();
        Summary {
            sweep: meta.clone(),
            rows: self.rows,
            quantiles: "Hyndman & Fan (1996) type 7 (linear interpolation of order statistics, R's default) over the rows with a value".into(),
            groups,
        }
    }
}

/// A number with 4 significant digits, plain or in exponent form.
pub fn sig(x: Option<f64>) -> String {
    match x {
        None => "–".into(),
        Some(0.0) => "0".into(),
        Some(x) if (1e-3..1e5).contains(&x.abs()) => {
            let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
            format!("{x:.digits$}")
        }
        Some(x) => format!("{x:.3e}"),
    }
}

/// Metrics shown in the Markdown/HTML tables: (column, heading).
pub const SHOWN: [(&str, &str); 5] = [
    ("iae", "IAE (rad·s)"),
    ("settling_time", "settling (s)"),
    ("peak_command", "peak \\|i_q*\\| (A)"),
    ("tv_per_s_steady", "chattering TV (A/s)"),
    ("max_abs_error", "max \\|e\\| (rad)"),
];

impl Summary {
    /// `summary.md`.
    pub fn markdown(&self) -> String {
        let m = &self.sweep;
        let mut s = format!("# Sweep `{}`\n\n", m.name);
        if !m.description.is_empty() {
            s.push_str(&format!("{}\n\n", m.description));
        }
        s.push_str(&format!(
            "{} runs × {} grid point(s) × {} controller(s) = {} rows; seed {}.\n\n",
            m.runs,
            m.grid_labels.len(),
            m.controllers.len(),
            self.rows,
            m.seed
        ));
        if !m.parameters.is_empty() {
            s.push_str(
                "Uncertain plant parameters (the controllers keep their nominal models):\n\n",
            );
            for p in &m.parameters {
                s.push_str(&format!(
                    "- `{}`: {} (nominal {})\n",
                    p.paths.join("`, `"),
                    p.distribution,
                    p.nominal.iter().map(|x| sig(Some(*x))).collect::<Vec<_>>().join(", ")
                ));
            }
            s.push('\n');
        }
        s.push_str("Pass: the run does not diverge");
        for b in &m.pass {
            s.push_str(&format!(", `{}` ≤ {}", b.metric, b.max));
        }
        s.push_str(".\n\nCells: median [5 %, 95 %] (worst) over the rows that ran to the end.\n\n");
        s.push_str("| controller | runs | diverged | invalid | pass |");
        for (_, h) in SHOWN {
            s.push_str(&format!(" {h} |"));
        }
        s.push_str("\n|---|---:|---:|---:|---:|");
        for _ in SHOWN {
            s.push_str("---|");
        }
        s.push('\n');
        for g in &self.groups {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.1} % |",
                g.label.replace('|', "\\|"),
                g.runs,
                g.diverged,
                g.invalid,
                100.0 * g.pass_fraction
            ));
            for (col, _) in SHOWN {
                let ms = g.metrics.iter().find(|x| x.metric == col);
                s.push_str(&match ms {
                    Some(x) if x.n > 0 => format!(
                        " {} [{}, {}] ({}) |",
                        sig(x.median),
                        sig(x.q05),
                        sig(x.q95),
                        sig(x.worst)
                    ),
                    _ => " – |".into(),
                });
            }
            s.push('\n');
        }
        s.push_str(&format!(
            "\nQuantiles: {}. All metrics: `summary.json`; every row: `runs.csv`.\n",
            self.quantiles
        ));
        s
    }

    /// `summary.json`.
    pub fn json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type7_quantiles_by_hand() {
        let x = [1.0, 2.0, 3.0, 4.0, 10.0];
        // h = 4p: p = 0.5 → x₂ = 3; p = 0.05 → h = 0.2 → 1 + 0.2·1 = 1.2;
        // p = 0.95 → h = 3.8 → 4 + 0.8·6 = 8.8.
        assert_eq!(quantile(&x, 0.5), Some(3.0));
        assert!((quantile(&x, 0.05).unwrap() - 1.2).abs() < 1e-12);
        assert!((quantile(&x, 0.95).unwrap() - 8.8).abs() < 1e-12);
        assert_eq!(quantile(&[7.0], 0.95), Some(7.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(Some(1.23456)), "1.235");
        assert_eq!(sig(Some(123.456)), "123.5");
        assert_eq!(sig(Some(1.5e-5)), "1.500e-5");
        assert_eq!(sig(None), "–");
    }
}
