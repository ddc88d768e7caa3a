//! The objective of one run and its penalties.
//!
//! For a run that finishes (metrics from [`pmsm_sim::metrics`], SPEC §5):
//!
//! ```text
//! J = w_t·T + w_c·TV + w_p·I_peak + w_v·V
//! T      = ITAE = ∫ t|e| dt (rad·s²)  or  IAE = ∫ |e| dt (rad·s)
//! TV     = Σ|u_k − u_{k−1}| / T_run, u = i_q* (A/s)            (chattering)
//! I_peak = max_k |i_q,k|, the true q current (A)               (ideal mode: the applied i_q*)
//! V      = Σ_limits max(0, value − limit) / limit               (relative excess)
//! ```
//!
//! A run that **diverges** at `t_div` costs `P·(2 − t_div/T_run)` ∈ [P, 2P]: always above
//! any finite run that stays well within P, and smaller the later it diverges (so the
//! optimiser still sees a slope out of an unstable region). A candidate the simulator
//! **rejects** at construction (e.g. the sampled `K s` term unstable, `(K̂_t/Ĵ)·k·T_s ≥ 2`),
//! and any non-finite J, costs `2P`. The objective is therefore always finite, never NaN.

use pmsm_sim::{Metrics, Row, Sink};
use serde::Serialize;

use crate::spec::{ObjectiveSpec, Tracking};

/// Peak of the true |i_q| over a run (the simulator's metrics hold the peak command).
#[derive(Clone, Copy, Debug, Default)]
pub struct PeakCurrent(pub f64);

impl Sink for PeakCurrent {
    #[inline]
    fn record(&mut self, row: &Row) {
        let a = row.iq.abs();
        if a > self.0 || a.is_nan() {
            self.0 = a;
        }
    }
}

/// How one run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// It finished: its metrics and peak true |i_q| (A).
    Finished {
        /// Metrics of the run.
        metrics: Box<Metrics>,
        /// Peak true |i_q|, A.
        peak_current: f64,
    },
    /// It diverged at `time` (s) of a run of `duration` (s).
    Diverged {
        /// Time of divergence, s.
        time: f64,
        /// Run length, s.
        duration: f64,
        /// The simulator's message.
        message: String,
    },
    /// The simulator rejected the candidate scenario (`path`: what it names).
    Invalid {
        /// The simulator's message.
        message: String,
    },
}

/// The terms of J for one run (each already weighted), A/s etc. as in the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Cost {
    /// w_t·T.
    pub tracking: f64,
    /// w_c·TV.
    pub chattering: f64,
    /// w_p·I_peak.
    pub peak_current: f64,
    /// w_v·V.
    pub violation: f64,
    /// Divergence or invalid-candidate penalty (0 for a finished run).
    pub divergence: f64,
    /// J, the sum; always finite.
    pub total: f64,
}

/// J of one run.
pub fn cost(o: &ObjectiveSpec, outcome: &Outcome) -> Cost {
    let p = o.divergence_penalty;
    let worst = Cost { divergence: 2.0 * p, total: 2.0 * p, ..Cost::default() };
    match outcome {
        Outcome::Invalid { .. } => worst,
        Outcome::Diverged { time, duration, .. } => {
            let frac = if *duration > 0.0 { (time / duration).clamp(0.0, 1.0) } else { 0.0 };
            let d = p * (2.0 - frac);
            if d.is_finite() {
                Cost { divergence: d, total: d, ..Cost::default() }
            } else {
                worst
            }
        }
        Outcome::Finished { metrics: m, peak_current } => {
            let track = match o.tracking {
                Tracking::Itae => m.itae,
                Tracking::Iae => m.iae,
            };
            let excess = |v: f64, lim: Option<f64>| lim.map_or(0.0, |l| (v - l).max(0.0) / l);
            let v = excess(m.peak_command, o.limits.peak_command)
                + excess(*peak_current, o.limits.peak_current);
            let c = Cost {
                tracking: o.w_tracking * track,
                chattering: o.w_chattering * m.tv_per_s,
                peak_current: o.w_peak_current * peak_current,
                violation: o.w_violation * v,
                divergence: 0.0,
                total: 0.0,
            };
            let total = c.tracking + c.chattering + c.peak_current + c.violation;
            if total.is_finite() {
                Cost { total, ..c }
            } else {
                worst
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::LimitsSpec;
    use pmsm_sim::MetricsSink;

    fn metrics(itae: f64, iae: f64, tv: f64, peak_cmd: f64) -> Box<Metrics> {
        let mut m = MetricsSink::new(Default::default());
        m.begin(&pmsm_sim::RunInfo { ts: 1.0, n_ticks: 1 });
        let mut m = m.finish();
        m.itae = itae;
        m.iae = iae;
        m.tv_per_s = tv;
        m.peak_command = peak_cmd;
        Box::new(m)
    }

    fn spec() -> ObjectiveSpec {
        ObjectiveSpec {
            tracking: Tracking::Itae,
            w_tracking: 2.0,
            w_chattering: 0.001,
            w_peak_current: 0.5,
            w_violation: 10.0,
            divergence_penalty: 1e6,
            limits: LimitsSpec { peak_command: Some(10.0), peak_current: Some(8.0) },
        }
    }

    #[test]
    fn weighted_sum_by_hand() {
        // 2·0.3 + 0.001·500 + 0.5·6 = 0.6 + 0.5 + 3 = 4.1; no limit exceeded.
        let o = Outcome::Finished { metrics: metrics(0.3, 9.0, 500.0, 9.0), peak_current: 6.0 };
        let c = cost(&spec(), &o);
        assert!((c.total - 4.1).abs() < 1e-12, "{c:?}");
        assert_eq!(c.violation, 0.0);
        // Peak command 12 > 10 (excess 0.2) and current 10 > 8 (0.25): V = 0.45, ×10 = 4.5.
        let o = Outcome::Finished { metrics: metrics(0.3, 9.0, 500.0, 12.0), peak_current: 10.0 };
        let c = cost(&spec(), &o);
        assert!((c.violation - 4.5).abs() < 1e-12, "{c:?}");
        assert!((c.total - (0.6 + 0.5 + 5.0 + 4.5)).abs() < 1e-12);
        // IAE instead of ITAE.
        let s = ObjectiveSpec { tracking: Tracking::Iae, ..spec() };
        let o = Outcome::Finished { metrics: metrics(0.3, 9.0, 0.0, 0.0), peak_current: 0.0 };
        assert!((cost(&s, &o).total - 18.0).abs() < 1e-12);
    }

    #[test]
    fn divergence_and_nan_are_large_finite_penalties() {
        let p = 1e6;
        let d = |time| {
            cost(&spec(), &Outcome::Diverged { time, duration: 4.0, message: String::new() }).total
        };
        assert_eq!(d(0.0), 2.0 * p);
        assert_eq!(d(4.0), p);
        assert!(d(3.0) < d(1.0), "later divergence must cost less");
        assert_eq!(cost(&spec(), &Outcome::Invalid { message: String::new() }).total, 2.0 * p);
        let nan =
            Outcome::Finished { metrics: metrics(f64::NAN, 0.0, 0.0, 0.0), peak_current: 0.0 };
        assert_eq!(cost(&spec(), &nan).total, 2.0 * p);
        let inf =
            Outcome::Finished { metrics: metrics(0.0, 0.0, f64::INFINITY, 0.0), peak_current: 0.0 };
        assert_eq!(cost(&spec(), &inf).total, 2.0 * p);
    }
}
