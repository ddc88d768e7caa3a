//! One row of `runs.csv`: the outcome of one (run, grid point, controller), and its CSV
//! form. Floats are written with `ryu` (shortest representation that parses back to the
//! same `f64`), so a merge that parses shard files recomputes exactly the same summary.

use pmsm_sim::{Column, Columns, Metrics};

/// The per-run metrics in `runs.csv`, in column order (definitions: `pmsm_sim::metrics`).
/// Per-step and per-event metrics are reduced to their worst case over the run:
///
/// | column | definition | unit |
/// |---|---|---|
/// | `iae`, `ise`, `itae` | ∫\|e\| dt, ∫e² dt, ∫t\|e\| dt over the run | rad·s, rad²·s, rad·s² |
/// | `max_abs_error` | max \|e\| | rad |
/// | `final_error` | mean \|e\| over the final window | rad |
/// | `settling_time` | max over steps of the 2 % settling time; empty if a step never settles or there is no step | s |
/// | `rise_time` | max over steps of the 10–90 % rise time; empty if a step never reaches 90 % | s |
/// | `overshoot` | max over steps | % |
/// | `peak_deviation` | max over events of the deviation the event causes, max \|e − e(t_event⁻)\| over its window; empty without events | rad |
/// | `recovery_time` | max over events of the time until \|e − e(t_event⁻)\| stays within `metrics.recovery_band`; empty if one never recovers | s |
/// | `move_peak_error` | max over planned moves of the peak \|e\| while the reference moves; empty without moves | rad |
/// | `move_settling_time` | max over planned moves of the 2 % settling time after the move ends; empty if one never settles or there is no move | s |
/// | `peak_command` | max \|i_q*\| | A |
/// | `rms_command` | RMS of i_q* | A |
/// | `copper_loss` | ∫1.5 R (i_d² + i_q²) dt | J |
/// | `tv_per_s`, `tv_per_s_steady` | chattering: total variation of i_q* per second (whole run / quiet rows) | A/s |
/// | `hf_rms`, `hf_rms_steady` | RMS of the high-passed i_q* (whole run / quiet rows) | A |
/// | `e_hat_end`, `e_hat_max`, `e_hat_drift` | adaptive gain Ê at the end, its maximum, drift rate | A, A, A/s |
/// | `saturated_fraction` | fraction of samples with the output clipped | – |
/// | `e_hat_settled` | 1 if the adaptive gain stopped growing, 0 if it still grows ([`Metrics::e_hat_settled`]: its running maximum grew by at most 1 % over the second half); empty without adaptation | – |
///
/// New columns are appended, so a column keeps its position across versions.
pub const METRICS: [&str; NM] = {
    let mut names = [""; NM];
    let mut i = 0;
    while i < NM {
        names[i] = Column::ALL[i].name();
        i += 1;
    }
    names
};

/// Number of metric columns.
pub const NM: usize = Column::COUNT;

/// The metric columns a sweep writes (to `runs.csv` and the summaries), chosen once per
/// sweep: its simulations compute only these ([`pmsm_sim::MetricsSink::for_columns`]).
pub const COLUMNS: Columns = Columns::ALL;

/// Index of metric `name` in [`METRICS`].
pub fn metric_index(name: &str) -> Option<usize> {
    Column::from_name(name).map(Column::index)
}

/// The metric columns of one run.
pub fn metric_values(m: &Metrics) -> [Option<f64>; NM] {
    COLUMNS.values(m)
}

/// How a simulation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Ran to the end.
    Ok,
    /// Stopped by the simulator's divergence check at `time` (s).
    Diverged {
        /// Simulated time of detection, s.
        time: f64,
        /// The simulator's message.
        message: String,
    },
    /// The sampled plant was rejected by the simulator's validation (e.g. a parameter that
    /// must stay positive); recorded, not dropped.
    Invalid {
        /// The simulator's message, naming the key path.
        message: String,
    },
}

impl Status {
    /// `ok`, `diverged` or `invalid`.
    pub fn word(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged { .. } => "diverged",
            Status::Invalid { .. } => "invalid",
        }
    }
}

/// One row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Run index i (its random parameters depend only on the seed and i).
    pub run: u64,
    /// Grid point index.
    pub grid: usize,
    /// Controller index (in the sweep's controller list).
    pub controller: usize,
    /// The sampled plant value of each uncertain parameter (its first path), in spec order.
    pub params: Vec<f64>,
    /// How the run ended.
    pub status: Status,
    /// Meets the pass/fail spec (never for a diverged or invalid run).
    pub pass: bool,
    /// Metric columns ([`METRICS`]); all `None` unless the run ended `Ok`.
    pub metrics: [Option<f64>; NM],
}

/// Appends a float in shortest round-trip form (`None` → empty field).
pub fn push_f64(out: &mut String, v: Option<f64>) {
    if let Some(x) = v {
        let mut b = ryu::Buffer::new();
        out.push_str(b.format(x));
    }
}

/// Appends a CSV field, quoted (RFC 4180) if it contains a comma, quote or newline.
pub fn push_text(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// The columns of `runs.csv` that every sweep has (besides the grid paths, the parameters
/// and [`METRICS`]): a `[[vary]] name` may not be one of them.
pub const FIXED: [&str; 8] =
    ["run", "grid", "controller", "status", "diverged", "divergence_time", "pass", "message"];

/// The header line (without newline).
pub fn header(grid_paths: &[String], param_names: &[String]) -> String {
    let mut h = String::from("run,grid");
    for g in grid_paths {
        h.push(',');
        push_text(&mut h, g);
    }
    h.push_str(",controller");
    for p in param_names {
        h.push(',');
        push_text(&mut h, p);
    }
    h.push_str(",status,diverged,divergence_time,pass");
    for m in METRICS {
        h.push(',');
        h.push_str(m);
    }
    h.push_str(",message");
    h
}

impl Record {
    /// The CSV line (without newline). `grid_labels` are the grid values of this row's grid
    /// point, `controller` its controller's name.
    pub fn to_line(&self, grid_labels: &[String], controller: &str) -> String {
        let mut s = String::with_capacity(400);
        s.push_str(&self.run.to_string());
        s.push(',');
        s.push_str(&self.grid.to_string());
        for g in grid_labels {
            s.push(',');
            push_text(&mut s, g);
        }
        s.push(',');
        push_text(&mut s, controller);
        for &p in &self.params {
            s.push(',');
            push_f64(&mut s, Some(p));
        }
        s.push(',');
        s.push_str(self.status.word());
        s.push_str(if matches!(self.status, Status::Diverged { .. }) {
            ",true,"
        } else {
            ",false,"
        });
        if let Status::Diverged { time, .. } = self.status {
            push_f64(&mut s, Some(time));
        }
        s.push_str(if self.pass { ",true" } else { ",false" });
        for m in self.metrics {
            s.push(',');
            push_f64(&mut s, m);
        }
        s.push(',');
        match &self.status {
            Status::Ok => {}
            Status::Diverged { message, .. } | Status::Invalid { message } => {
                push_text(&mut s, message)
            }
        }
        s
    }

    /// Parses a line written by [`Record::to_line`] for a sweep with `n_grid` grid paths,
    /// `n_params` parameters and the controller names `controllers`.
    pub fn parse(
        line: &str,
        n_grid: usize,
        n_params: usize,
        controllers: &[String],
    ) -> Result<Record, String> {
        let f = split_csv(line)?;
        let want = 2 + n_grid + 1 + n_params + 4 + NM + 1;
        if f.len() != want {
            return Err(format!("expected {want} fields, found {}", f.len()));
        }
        let num = |i: usize| -> Result<Option<f64>, String> {
            let s = f.get(i).map(String::as_str).unwrap_or("");
            if s.is_empty() {
                Ok(None)
            } else {
                // The writer never writes a non-finite value (it leaves the cell empty).
                s.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| format!("field {} `{s}` is not a finite number", i + 1))
            }
        };
        let text = |i: usize| f.get(i).cloned().unwrap_or_default();
        let int = |i: usize| -> Result<u64, String> {
            text(i)
                .parse::<u64>()
                .map_err(|_| format!("field {} `{}` is not an integer", i + 1, text(i)))
        };
        let run = int(0)?;
        let grid = int(1)? as usize;
        let mut at = 2 + n_grid;
        let name = text(at);
        let controller = controllers
            .iter()
            .position(|c| *c == name)
            .ok_or_else(|| format!("unknown controller `{name}`"))?;
        at += 1;
        let mut params = Vec::with_capacity(n_params);
        for _ in 0..n_params {
            params.push(num(at)?.ok_or("empty parameter value")?);
            at += 1;
        }
        let word = text(at);
        let time = num(at + 2)?;
        let pass = text(at + 3) == "true";
        at += 4;
        let mut metrics = [None; NM];
        for m in metrics.iter_mut() {
            *m = num(at)?;
            at += 1;
        }
        let message = text(at);
        let status = match word.as_str() {
            "ok" => Status::Ok,
            "diverged" => Status::Diverged { time: time.unwrap_or(f64::NAN), message },
            "invalid" => Status::Invalid { message },
            other => return Err(format!("unknown status `{other}`")),
        };
        Ok(Record { run, grid, controller, params, status, pass, metrics })
    }
}

/// Splits one CSV line into fields (RFC 4180 quoting).
pub fn split_csv(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut field_start = true;
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    cur.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                cur.push(c);
            }
        } else if c == '"' && field_start {
            quoted = true;
            field_start = false;
        } else if c == ',' {
            out.push(std::mem::take(&mut cur));
            field_start = true;
        } else {
            cur.push(c);
            field_start = false;
        }
    }
    if quoted {
        return Err("unterminated quoted field".into());
    }
    out.push(cur);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planned_moves_fill_the_move_columns_and_steps_leave_them_empty() {
        // Ideal current, frictionless, exact integrator, planned square 0 → 1 rad (moves of
        // 1 rad at 40 rad/s, 2000 rad/s²), the paper's adaptive controller, 1 s.
        let text = "[timing]\nduration = 1.0\nintegrator = \"exact\"\n\
                    [reference]\nkind = \"planned_square\"\nlow = 0.0\nhigh = 1.0\n\
                    period = 1.0\nv_max = 40.0\na_max = 2000.0\n\
                    [[controllers]]\nkind = \"sliding_mode\"\nc = 100.0\nk = 5.0\n\
                    switching = { kind = \"adaptive\", gamma = 2000.0 }\n";
        let cfg: pmsm_sim::SimConfig = toml::from_str(text).unwrap();
        let sim = pmsm_sim::Simulation::new(cfg).unwrap();
        let m = sim.run_metrics(0).unwrap();
        let v = metric_values(&m);
        let col = |n: &str| v[metric_index(n).unwrap()];
        assert_eq!(m.moves.len(), 2, "{:?}", m.moves);
        let peak = m.moves.iter().map(|x| x.peak_error).fold(0.0, f64::max);
        assert_eq!(col("move_peak_error"), Some(peak));
        assert!(col("move_settling_time").is_some_and(|t| (0.0..0.1).contains(&t)), "{v:?}");
        assert_eq!(col("settling_time"), None, "a planned move is not a step");
        // A square wave of steps has no moves.
        let steps =
            text.replace("planned_square", "square").replace("v_max = 40.0\na_max = 2000.0\n", "");
        let cfg: pmsm_sim::SimConfig = toml::from_str(&steps).unwrap();
        let m = pmsm_sim::Simulation::new(cfg).unwrap().run_metrics(0).unwrap();
        let v = metric_values(&m);
        assert_eq!(v[metric_index("move_peak_error").unwrap()], None);
        assert!(v[metric_index("settling_time").unwrap()].is_some());
    }

    #[test]
    fn a_line_round_trips() {
        let names = vec!["A".to_string(), "b,c".to_string()];
        let mut metrics = [None; NM];
        metrics[0] = Some(0.1 + 0.2);
        metrics[5] = Some(1e-300);
        for status in [
            Status::Ok,
            Status::Diverged {
                time: 0.0123,
                message: "non-finite state (theta = NaN, \"x\")".into(),
            },
            Status::Invalid { message: "invalid `motor.j`: must be > 0".into() },
        ] {
            let r = Record {
                run: 42,
                grid: 1,
                controller: 1,
                params: vec![1.32e-3 * 1.1, -0.0],
                status,
                pass: true,
                metrics,
            };
            let line = r.to_line(&["5.0".into(), "\"q\"".into()], "b,c");
            let back = Record::parse(&line, 2, 2, &names).unwrap();
            assert_eq!(back, r, "{line}");
        }
        assert_eq!(split_csv("a,\"b,\"\"c\",,d").unwrap(), vec!["a", "b,\"c", "", "d"]);
        assert_eq!(
            header(&["g".into()], &["motor.j".into()]).split(',').count(),
            2 + 1 + 1 + 1 + 4 + NM + 1
        );
    }
}
