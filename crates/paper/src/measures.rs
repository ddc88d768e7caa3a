//! Measures derived from traces, beyond the simulator's metrics: quiet rows, position
//! ripple, the share of each sliding-mode term.

use pmsm_sim::{Metrics, Trace};
use serde_json::Value;

use crate::Results;

/// Rows that are "quiet": at least `quiet_after` seconds after the start, the last reference
/// step and the last event (the simulator's definition for its steady chattering metrics).
pub fn quiet_rows(trace: &Trace, m: &Metrics, quiet_after: f64) -> Vec<bool> {
    let mut marks: Vec<f64> =
        m.steps.iter().map(|s| s.time).chain(m.events.iter().map(|e| e.time)).collect();
    marks.push(0.0);
    marks.sort_by(f64::total_cmp);
    let mut last = 0.0;
    let mut i = 0;
    trace
        .t()
        .iter()
        .map(|&t| {
            while let Some(&next) = marks.get(i) {
                if next <= t + 1e-12 {
                    last = next;
                    i += 1;
                } else {
                    break;
                }
            }
            t - last >= quiet_after - 1e-12
        })
        .collect()
}

/// Position ripple: RMS over the quiet rows of the error `e = θ_d − θ` after the same
/// first-order high-pass the simulator applies to the command (cut-off `fc` Hz,
/// `y_k = a(y_{k−1} + e_k − e_{k−1})`, `a = τ/(τ + T_s)`, `τ = 1/(2π f_c)`), rad.
/// `None` if no row is quiet.
pub fn position_ripple(trace: &Trace, m: &Metrics, quiet_after: f64, fc: f64) -> Option<f64> {
    let quiet = quiet_rows(trace, m, quiet_after);
    let ts = trace.ts * f64::from(trace.decimation.max(1));
    let tau = 1.0 / (2.0 * std::f64::consts::PI * fc);
    let a = tau / (tau + ts);
    let (mut y, mut prev, mut sum, mut n) = (0.0, None::<f64>, 0.0, 0usize);
    for ((&r, &x), &q) in trace.theta_ref().iter().zip(trace.theta()).zip(&quiet) {
        let e = r - x;
        y = match prev {
            Some(p) => a * (y + e - p),
            None => 0.0,
        };
        prev = Some(e);
        if q {
            sum += y * y;
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// How much of a sliding-mode command each term supplies: `u = u_eq + u_sw + K s`, the
/// command before the output limit (eqs. 22, 39–42).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shares {
    /// ∫|u_eq| dt / Σ (eq. 39).
    pub u_eq: f64,
    /// ∫|u_sw| dt / Σ, `u_sw` = `Q sgn(s)`, `Ê sgn(s)`, … (the reaching law).
    pub switching: f64,
    /// ∫|K s| dt / Σ.
    pub proportional: f64,
}

/// Splits a sliding-mode command into its terms as the controller reported them (the
/// trace's `u_eq`, `u_sw`, `u_ks` columns, from its telemetry); `None` for controllers that
/// report none (NaN columns). Σ = ∫(|u_eq| + |u_sw| + |K s|) dt over the rows where `quiet`
/// says so (all rows with `None`).
pub fn shares(trace: &Trace, quiet: Option<&[bool]>) -> Option<Shares> {
    let (mut a_eq, mut a_sw, mut a_k) = (0.0, 0.0, 0.0);
    let terms = trace.u_eq().iter().zip(trace.u_sw()).zip(trace.u_ks());
    for (i, ((&u_eq, &u_sw), &u_ks)) in terms.enumerate() {
        if quiet.is_some_and(|q| !q.get(i).copied().unwrap_or(false)) {
            continue;
        }
        if !(u_eq.is_finite() && u_sw.is_finite() && u_ks.is_finite()) {
            continue;
        }
        a_eq += u_eq.abs();
        a_sw += u_sw.abs();
        a_k += u_ks.abs();
    }
    let total = a_eq + a_sw + a_k;
    (total > 0.0).then(|| Shares {
        u_eq: a_eq / total,
        switching: a_sw / total,
        proportional: a_k / total,
    })
}

/// Adds the trace-derived measures to `metrics.json`, under `"derived"` in each
/// controller's object: `position_ripple_steady` (rad) and, for sliding-mode controllers,
/// `shares` and `shares_steady` (fractions of ∫|term| dt).
pub fn add_derived(json: &mut Value, results: &Results<'_>) {
    for s in results.scenarios() {
        let m_cfg = &s.config.metrics;
        for r in &s.runs {
            let Some(obj) =
                json.get_mut(&s.id).and_then(|v| v.get_mut(&r.name)).and_then(Value::as_object_mut)
            else {
                continue;
            };
            let quiet = quiet_rows(&r.trace, &r.metrics, m_cfg.quiet_after);
            let share_json = |sh: Option<Shares>| {
                sh.map_or(Value::Null, |x| {
                    serde_json::json!({ "u_eq": x.u_eq, "switching": x.switching, "proportional": x.proportional })
                })
            };
            let derived = serde_json::json!({
                "position_ripple_steady": position_ripple(&r.trace, &r.metrics, m_cfg.quiet_after, m_cfg.hp_cutoff),
                "shares": share_json(shares(&r.trace, None)),
                "shares_steady": share_json(shares(&r.trace, Some(&quiet))),
            });
            obj.insert("derived".into(), derived);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(t: &[f64], r: &[f64], th: &[f64]) -> Trace {
        let ts = t.get(1).copied().unwrap_or(1.0) - t.first().copied().unwrap_or(0.0);
        let mut tr = Trace::zeroed(1, ts, t.len());
        for (name, v) in [("t", t), ("theta_ref", r), ("theta", th)] {
            tr.column_mut(name).unwrap().copy_from_slice(v);
        }
        tr
    }

    fn metrics_with_marks(steps: &[f64]) -> Metrics {
        let m = Metrics {
            duration: 0.0,
            iae: 0.0,
            ise: 0.0,
            itae: 0.0,
            max_abs_error: 0.0,
            final_error: 0.0,
            steps: steps
                .iter()
                .map(|&time| pmsm_sim::StepMetrics {
                    time,
                    from: 0.0,
                    to: 1.0,
                    rise_time: None,
                    overshoot: 0.0,
                    settling_time: None,
                    steady_state_error: 0.0,
                })
                .collect(),
            events: vec![],
            moves: vec![],
            peak_command: 0.0,
            rms_command: 0.0,
            copper_loss: 0.0,
            tv_per_s: 0.0,
            tv_per_s_steady: None,
            hf_rms: 0.0,
            hf_rms_steady: None,
            steady_time: 0.0,
            e_hat_end: None,
            e_hat_max: None,
            e_hat_drift: None,
            e_hat_settled: None,
            saturated_fraction: 0.0,
            fault_rows: 0,
        };
        m
    }

    #[test]
    fn quiet_rows_follow_the_last_mark() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let tr = trace(&t, &[0.0; 10], &[0.0; 10]);
        let q = quiet_rows(&tr, &metrics_with_marks(&[4.0]), 2.0);
        // Marks at 0 and 4: quiet from 2 to 3 and from 6 on.
        assert_eq!(q, [false, false, true, true, false, false, true, true, true, true]);
    }

    #[test]
    fn ripple_of_a_fast_square_wave_is_near_its_amplitude_and_zero_for_a_constant() {
        // e alternates ±1 mrad each sample (5 kHz at 10 kHz sampling): a 100 Hz high-pass
        // passes it almost unchanged, so the RMS is ≈ 1 mrad.
        let n = 20_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
        let th: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 1e-3 } else { -1e-3 }).collect();
        let tr = trace(&t, &vec![0.0; n], &th);
        let m = metrics_with_marks(&[]);
        let r = position_ripple(&tr, &m, 0.3, 100.0).unwrap();
        assert!((r - 1e-3).abs() < 0.05e-3, "{r}");
        let flat = trace(&t, &vec![4.0; n], &vec![3.99; n]);
        assert!(position_ripple(&flat, &m, 0.3, 100.0).unwrap() < 1e-12);
    }

    #[test]
    fn shares_come_from_the_reported_terms_not_the_clipped_command() {
        // The controller reported u_eq = 3, u_sw = Ê sgn(s) = 1, K s = 10 (sum 14 A, the
        // command before the limit) and the drive clipped the command to 11.1 A: the shares
        // are 3/14, 1/14, 10/14, whatever the sent command (a re-derivation from the clipped
        // i_q* would give u_eq = 11.1 − 1 − 10 = 0.1 A instead).
        let mut tr = Trace::zeroed(1, 1.0, 3);
        for (name, v) in [
            ("t", [0.0, 1.0, 2.0]),
            ("iq_ref", [11.1, 11.1, 11.1]),
            ("u_eq", [3.0, 3.0, f64::NAN]),
            ("u_sw", [1.0, 1.0, 1.0]),
            ("u_ks", [10.0, 10.0, 10.0]),
        ] {
            tr.column_mut(name).unwrap().copy_from_slice(&v);
        }
        let sh = shares(&tr, None).unwrap();
        assert!((sh.u_eq - 3.0 / 14.0).abs() < 1e-12);
        assert!((sh.switching - 1.0 / 14.0).abs() < 1e-12);
        assert!((sh.proportional - 10.0 / 14.0).abs() < 1e-12);
        // Only the quiet rows: the second one alone, with a negative command (|term|).
        tr.column_mut("u_eq").unwrap()[1] = -6.0;
        let sh = shares(&tr, Some(&[false, true, true])).unwrap();
        assert!((sh.u_eq - 6.0 / 17.0).abs() < 1e-12);
        // A controller that reports no terms (PID: NaN columns) has no shares.
        tr.column_mut("u_eq").unwrap().fill(f64::NAN);
        assert!(shares(&tr, None).is_none());
    }
}
