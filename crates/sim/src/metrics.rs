//! Performance metrics of a run (SPEC §5), computed in one streaming pass over the rows, so
//! the same code serves a full trace ([`Metrics::from_trace`]) and flat-memory sweeps
//! ([`MetricsSink`]).
//!
//! # Conventions
//!
//! * Sampling: every metric uses the position-rate rows k = 0 … n − 1 (t_k = k·T_s) of the
//!   *true* plant state; integrals are rectangle sums `Σ f(t_k)·T_s` over `[0, T)`, with
//!   `T = n·T_s` the run length.
//! * Error: `e = θ_d − θ` (rad), the controller core's sign convention.
//! * Command: `u = i_q*` (A) as sent to the current source or loop, after the controller's
//!   output limit and the drive's current limit ([`Row::iq_ref`]).
//! * **Reference steps** are detected from the reference itself: row k is a step when
//!   `|θ_d,k − θ_d,k−1 − θ̇_d,k−1·T_s| > step_threshold` (a jump its own derivative does not
//!   explain, so sines and planner moves are not steps); row 0 is a step when
//!   `|θ_d,0 − θ_0| > step_threshold`, from θ_0. A step goes from `from` (the previous
//!   reference, or θ_0) to `to = θ_d,k`.
//! * **Windows:** a step's window runs from its row to the row before the next step or event
//!   (or the end); an event's window from its row to the row before the next event or step.
//! * **Event effect:** an event is measured against the error just before it,
//!   `e(t_event⁻)` = e at the last row before the event's row (the event acts from its row
//!   on, so that row's error is the last one it cannot have changed). A rotor that already
//!   holds a steady error when the event hits (a stiction-held rotor, a proportional term
//!   carrying a load) therefore shows no deviation unless the event moves it. For an event on
//!   row 0 there is no earlier row; `e(t_event⁻)` is then the error of row 0.
//! * **Planned moves** (planner-shaped references, e.g. `planned_square`): a move starts at
//!   the first row with `θ̇_d ≠ 0` after rows with `θ̇_d = 0` and ends at the first row where
//!   `θ̇_d = 0` again; it goes from θ_d at its start to θ_d at its end. Its settling window
//!   runs from its end to the row before the next move, step or event (or the end of the run).
//!   Moves are measured from their end, since the planner sets the travel time.
//! * **Quiet rows** (for the "steady" chattering figures): rows at least `quiet_after`
//!   seconds after the last step, event or the start of the run.

use crate::columns::{Column, ColumnValues, Columns};
use crate::error::{check, SimError};
use crate::sink::{Row, RunInfo, Sink};
use crate::trace::Trace;
use serde::{Deserialize, Serialize};

/// Parameters of the metric definitions. TOML table `[metrics]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Settling band as a fraction of the step size, in (0, 1). Default 0.02 (2 %).
    pub band: f64,
    /// Smallest unexplained reference jump counted as a step, rad (> 0). Default 1e-3 rad.
    pub step_threshold: f64,
    /// Band for "recovered" after an event, rad (> 0): the error is back within this distance
    /// of its value just before the event, `|e − e(t_event⁻)| ≤ recovery_band`. Default
    /// 1e-3 rad (1 mrad: well below the ≈ 6 mrad steady error T_L/(K_t·K₃·C) that K₃·s
    /// needs to carry Fig. 3's 2 N·m load, so an event that shifts the steady error counts
    /// as not recovered).
    pub recovery_band: f64,
    /// Cut-off of the high-pass filter for the high-frequency RMS of u, Hz (> 0, below the
    /// Nyquist frequency 1/(2T_s)). Default 100 Hz.
    pub hp_cutoff: f64,
    /// A row is quiet this long after the last step or event, s (≥ 0). Default 0.3 s.
    pub quiet_after: f64,
    /// Window at the end of the run for the final error, s (> 0). Default 0.2 s.
    pub final_window: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            band: 0.02,
            step_threshold: 1e-3,
            recovery_band: 1e-3,
            hp_cutoff: 100.0,
            quiet_after: 0.3,
            final_window: 0.2,
        }
    }
}

impl MetricsConfig {
    /// Validates the fields under `prefix` (normally `"metrics"`) for sample period `ts`.
    pub fn validate(&self, prefix: &str, ts: f64) -> Result<(), SimError> {
        let p = |f: &str| format!("{prefix}.{f}");
        check::in_range(&p("band"), self.band, f64::MIN_POSITIVE, 0.999)?;
        check::positive(&p("step_threshold"), self.step_threshold)?;
        check::positive(&p("recovery_band"), self.recovery_band)?;
        check::positive(&p("hp_cutoff"), self.hp_cutoff)?;
        if self.hp_cutoff >= 0.5 / ts {
            return Err(SimError::invalid(
                p("hp_cutoff"),
                format!(
                    "must be below the Nyquist frequency {} Hz, got {}",
                    0.5 / ts,
                    self.hp_cutoff
                ),
            ));
        }
        check::non_negative(&p("quiet_after"), self.quiet_after)?;
        check::positive(&p("final_window"), self.final_window)?;
        Ok(())
    }
}

/// Response to one reference step (window: see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepMetrics {
    /// Time of the step, s.
    pub time: f64,
    /// Value before the step, rad.
    pub from: f64,
    /// Target, rad.
    pub to: f64,
    /// Rise time 10–90 %: time between the first rows where the progress
    /// `(θ − from)/(to − from)` reaches 0.1 and 0.9, s; `None` if 90 % is not reached.
    pub rise_time: Option<f64>,
    /// Overshoot: `max(0, max progress − 1)·100`, % of the step.
    pub overshoot: f64,
    /// 2 % settling time: from the step to the end of the last row outside
    /// `|θ − to| ≤ band·|to − from|`, s; `None` if the window's last row is outside.
    pub settling_time: Option<f64>,
    /// Steady-state error: `e` at the window's last row, rad.
    pub steady_state_error: f64,
}

/// Response to one scheduled event. Window: from the event's row to the row before the next
/// step or event (or the end of the run); `e(t_event⁻)`: see the module docs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventMetrics {
    /// Time of the row where the event took effect, s.
    pub time: f64,
    /// Error just before the event, `e(t_event⁻)` (signed), rad.
    pub error_before: f64,
    /// Peak deviation caused by the event: `max |e − e(t_event⁻)|` over the window, rad.
    pub peak_deviation: f64,
    /// Recovery time: from the event to the end of the last row of the window with
    /// `|e − e(t_event⁻)| > recovery_band`, s (0 if no row is outside); `None` if the
    /// window's last row is outside (the error did not return to its pre-event value within
    /// the band before the window closed).
    pub recovery_time: Option<f64>,
    /// Peak absolute error `max |e|` over the window, rad (includes any error held before
    /// the event).
    pub peak_abs_error: f64,
    /// Steady error under the new conditions: `e` (signed) at the window's last row, rad.
    pub steady_error: f64,
}

/// Response to one planned move (see the module docs): how well the servo follows the
/// planner and how fast it settles once the planner has arrived.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MoveMetrics {
    /// First row of the move (θ̇_d ≠ 0), s.
    pub start: f64,
    /// First row after it with θ̇_d = 0, s.
    pub end: f64,
    /// θ_d at the start, rad.
    pub from: f64,
    /// θ_d at the end, rad.
    pub to: f64,
    /// Peak tracking error while the reference moves, `max |e|` over [start, end), rad.
    pub peak_error: f64,
    /// Settling after the move: from `end` to the end of the last row of the window outside
    /// `|θ − to| ≤ band·|to − from|`, s (0 if none is outside); `None` if the window's last
    /// row is outside.
    pub settling_after_end: Option<f64>,
    /// Overshoot past `to` after the end, `max(0, (θ − from)/(to − from) − 1)·100`, % of the
    /// move.
    pub overshoot: f64,
}

/// The metrics of one run (SPEC §5). Units: rad, s, A, J.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Run length T = n·T_s covered by the rows, s.
    pub duration: f64,
    /// IAE = ∫|e| dt over [0, T), rad·s.
    pub iae: f64,
    /// ISE = ∫e² dt over [0, T), rad²·s.
    pub ise: f64,
    /// ITAE = ∫t|e| dt over [0, T), rad·s².
    pub itae: f64,
    /// max |e| over the run, rad.
    pub max_abs_error: f64,
    /// Mean |e| over the last `final_window` seconds, rad.
    pub final_error: f64,
    /// One entry per detected reference step.
    pub steps: Vec<StepMetrics>,
    /// One entry per row where an event took effect.
    pub events: Vec<EventMetrics>,
    /// One entry per planned move that ended (planner-shaped references only).
    pub moves: Vec<MoveMetrics>,
    /// Peak command max |u|, A.
    pub peak_command: f64,
    /// RMS command √(∫u² dt / T), A.
    pub rms_command: f64,
    /// Copper loss ∫1.5·R·(i_d² + i_q²) dt with the true R and currents, J.
    pub copper_loss: f64,
    /// Chattering, total variation per second over the whole run: Σ_{k≥1}|u_k − u_{k−1}| / T,
    /// A/s (includes the jumps at reference steps).
    pub tv_per_s: f64,
    /// The same sum over quiet rows only, divided by their duration, A/s; `None` if no row is
    /// quiet.
    pub tv_per_s_steady: Option<f64>,
    /// RMS of the high-passed command over the whole run, A. Filter: first-order RC
    /// high-pass, `y_k = a(y_{k−1} + u_k − u_{k−1})`, `a = τ/(τ + T_s)`,
    /// `τ = 1/(2π f_c)`, `y_0 = 0` (backward-Euler discretisation of `τs/(τs + 1)`).
    pub hf_rms: f64,
    /// The same RMS over quiet rows only, A; `None` if no row is quiet.
    pub hf_rms_steady: Option<f64>,
    /// Duration of the quiet rows, s.
    pub steady_time: f64,
    /// Ê at the last row, A (`None` without adaptation).
    pub e_hat_end: Option<f64>,
    /// max Ê over the run, A.
    pub e_hat_max: Option<f64>,
    /// Ê drift rate, A/s: the growth of the running maximum of Ê over the second half of
    /// the run, `(max Ê over rows k ≥ n/2 − max Ê over rows k < n/2) / ((n − n/2)·T_s)`
    /// (`n/2` rounded down). For a monotone Ê it is the mean growth rate over the second half;
    /// a gain that only oscillates within a bounded range (leakage under a periodic
    /// reference) gives ≤ 0. `None` without adaptation or with fewer than 2 rows. See
    /// [`Metrics::e_hat_settled`] for the flag.
    pub e_hat_drift: Option<f64>,
    /// Whether the adaptive gain has stopped growing (`None` without adaptation): its
    /// maximum over the second half of the run exceeds its maximum over the first half by at
    /// most 1 % ([`E_HAT_SETTLED_GROWTH`]) of max Ê (floor [`E_HAT_SETTLED_FLOOR`]), i.e.
    ///
    /// `settled ⇔ e_hat_drift · T/2 ≤ 0.01 · max(max Ê, 0.1 A)`
    ///
    /// (`T/2` the second half of the run; exact for an even number of rows). The running
    /// maximum, not the end value, so a gain that rises at each reference step and leaks
    /// between them (a bounded periodic Ê) is settled, while the paper's law (eq. 35, no
    /// safeguard), which grows without bound while `s` chatters — about doubling every
    /// 100 s in Fig. 3 (issue 10) — is not, at any run length. `false` flags unbounded (or
    /// not yet bounded) adaptation; a run too short to reach the bound is honestly `false`.
    /// In `metrics.json` as `e_hat_settled`, in a sweep's `runs.csv` as 1/0.
    pub e_hat_settled: Option<bool>,
    /// Fraction of rows whose command was clipped, by the controller's output limit or the
    /// drive's current limit ([`Row::saturated`]).
    pub saturated_fraction: f64,
    /// Number of rows with a controller fault bit set (0 for a run that finished: the loop
    /// stops at the first faulted sample; at most 1 for the rows of a faulted run).
    pub fault_rows: u64,
}

/// Largest growth of max Ê over the second half of a run, as a fraction of max Ê, for
/// which Ê counts as settled (see [`Metrics::e_hat_settled`]): 1 %.
pub const E_HAT_SETTLED_GROWTH: f64 = 0.01;

/// Floor on max |Ê| in the settled test, A: a gain that stays near 0 may grow by up to
/// `0.01 · 0.1 A = 1 mA` over the second half and still count as settled.
pub const E_HAT_SETTLED_FLOOR: f64 = 0.1;

/// [`Metrics::e_hat_settled`] from the drift rate (A/s), max Ê (A) and the run length (s).
fn e_hat_settled(drift: Option<f64>, max: Option<f64>, duration: f64) -> Option<bool> {
    let (rate, max) = (drift?, max?);
    let growth = rate * 0.5 * duration;
    Some(growth <= E_HAT_SETTLED_GROWTH * max.abs().max(E_HAT_SETTLED_FLOOR))
}

#[derive(Clone, Debug)]
struct StepAcc {
    t0: f64,
    from: f64,
    to: f64,
    t10: Option<f64>,
    t90: Option<f64>,
    max_progress: f64,
    last_outside_end: Option<f64>,
    last_inside: bool,
    last_e: f64,
    /// `to − from`, and the settling band `band·|to − from|` (constant over the window).
    span: f64,
    tol: f64,
}

#[derive(Clone, Debug)]
struct EventAcc {
    t0: f64,
    e_before: f64,
    peak_dev: f64,
    peak_abs: f64,
    last_outside_end: Option<f64>,
    last_inside: bool,
    last_e: f64,
}

#[derive(Clone, Debug)]
struct MoveAcc {
    start: f64,
    from: f64,
    peak_error: f64,
    /// `Some((end, to))` once the reference has stopped: the settling phase.
    end: Option<(f64, f64)>,
    max_progress: f64,
    last_outside_end: Option<f64>,
    last_inside: bool,
}

/// Which accumulators a [`MetricsSink`] runs, from its [`Columns`] (the others' work is
/// skipped where it is a window of its own: steps, events, moves).
#[derive(Clone, Copy, Debug)]
struct Wanted {
    steps: bool,
    events: bool,
    moves: bool,
}

impl Wanted {
    fn of(c: Columns) -> Self {
        use Column::*;
        Self {
            steps: c.any(&[SettlingTime, RiseTime, Overshoot]),
            events: c.any(&[PeakDeviation, RecoveryTime]),
            moves: c.any(&[MovePeakError, MoveSettlingTime]),
        }
    }
}

/// Streaming metrics: a [`Sink`] that keeps only running sums (flat memory apart from one
/// entry per step and per event). Call [`MetricsSink::finish`] after the run.
#[derive(Clone, Debug)]
pub struct MetricsSink {
    cfg: MetricsConfig,
    columns: Columns,
    wanted: Wanted,
    ts: f64,
    /// Rows after the last step or event from which a row is quiet: the least `d` with
    /// `d·T_s ≥ quiet_after` (a row is quiet when `k − last_disturb ≥ quiet_rows`).
    quiet_rows: u64,
    final_start: u64,
    hp_a: f64,
    rows: u64,
    iae: f64,
    ise: f64,
    itae: f64,
    max_abs_e: f64,
    final_sum: f64,
    final_rows: u64,
    steps: Vec<StepMetrics>,
    events: Vec<EventMetrics>,
    moves: Vec<MoveMetrics>,
    step: Option<StepAcc>,
    event: Option<EventAcc>,
    mv: Option<MoveAcc>,
    peak_u: f64,
    sum_u2: f64,
    copper: f64,
    tv: f64,
    tv_steady: f64,
    hp_y: f64,
    hp_sum2: f64,
    hp_sum2_steady: f64,
    steady_rows: u64,
    last_disturb: u64,
    /// A previous row exists: `prev_u`, `prev_th`, `prev_om`, `prev_e` are its i_q*, θ_d,
    /// θ̇_d and e.
    has_prev: bool,
    prev_u: f64,
    prev_th: f64,
    prev_om: f64,
    prev_e: f64,
    /// Ê of the last row with a finite Ê (NaN before one).
    e_hat_end: f64,
    /// max Ê so far, and over rows k < n/2 and k ≥ n/2; −∞ before a finite Ê (Ê is
    /// finite where it is counted, so −∞ never survives a row that has one).
    e_hat_max: f64,
    e_hat_half: u64, // first row of the second half, n/2
    e_hat_max_halves: [f64; 2],
    saturated: u64,
    fault_rows: u64,
}

impl MetricsSink {
    /// A fresh accumulator with the given definitions.
    pub fn new(cfg: MetricsConfig) -> Self {
        Self::for_columns(cfg, Columns::ALL)
    }

    /// An accumulator that needs to give only the `columns` ([`MetricsSink::finish_columns`]):
    /// the step, event and move windows of columns not selected are not tracked, so the
    /// [`Metrics`] of [`MetricsSink::finish`] then lack those entries.
    pub fn for_columns(cfg: MetricsConfig, columns: Columns) -> Self {
        Self {
            cfg,
            columns,
            wanted: Wanted::of(columns),
            ts: f64::NAN,
            quiet_rows: u64::MAX, // no row is quiet before `begin` gives T_s (as with T_s = NaN)
            final_start: 0,
            hp_a: 0.0,
            rows: 0,
            iae: 0.0,
            ise: 0.0,
            itae: 0.0,
            max_abs_e: 0.0,
            final_sum: 0.0,
            final_rows: 0,
            steps: Vec::new(),
            events: Vec::new(),
            moves: Vec::new(),
            step: None,
            event: None,
            mv: None,
            peak_u: 0.0,
            sum_u2: 0.0,
            copper: 0.0,
            tv: 0.0,
            tv_steady: 0.0,
            hp_y: 0.0,
            hp_sum2: 0.0,
            hp_sum2_steady: 0.0,
            steady_rows: 0,
            last_disturb: 0,
            has_prev: false,
            prev_u: 0.0,
            prev_th: 0.0,
            prev_om: 0.0,
            prev_e: 0.0,
            e_hat_end: f64::NAN,
            e_hat_max: f64::NEG_INFINITY,
            e_hat_half: 0,
            e_hat_max_halves: [f64::NEG_INFINITY; 2],
            saturated: 0,
            fault_rows: 0,
        }
    }

    fn close_step(&mut self) {
        if let Some(s) = self.step.take() {
            let rise_time = match (s.t10, s.t90) {
                (Some(a), Some(b)) => Some(b - a),
                _ => None,
            };
            let settling_time = if s.last_inside {
                Some(s.last_outside_end.map_or(0.0, |t| t - s.t0))
            } else {
                None
            };
            self.steps.push(StepMetrics {
                time: s.t0,
                from: s.from,
                to: s.to,
                rise_time,
                overshoot: 100.0 * (s.max_progress - 1.0).max(0.0),
                settling_time,
                steady_state_error: s.last_e,
            });
        }
    }

    /// Records the current move if it has ended (a move cut short by a step, an event or the
    /// end of the run before its reference stopped is not a completed move).
    fn close_move(&mut self) {
        if let Some(m) = self.mv.take() {
            if let Some((end, to)) = m.end {
                let settling_after_end = if m.last_inside {
                    Some(m.last_outside_end.map_or(0.0, |t| t - end))
                } else {
                    None
                };
                self.moves.push(MoveMetrics {
                    start: m.start,
                    end,
                    from: m.from,
                    to,
                    peak_error: m.peak_error,
                    settling_after_end,
                    overshoot: 100.0 * (m.max_progress - 1.0).max(0.0),
                });
            }
        }
    }

    /// Planned-move bookkeeping for one row (see the module docs).
    #[inline]
    fn track_move(&mut self, r: &Row, ae: f64, disturbed: bool) {
        // No open move and a reference at rest: nothing to close, start or update (the
        // common row of a reference without planned moves).
        if self.mv.is_none() && r.omega_ref == 0.0 {
            return;
        }
        if disturbed {
            self.close_move();
        }
        let moving = r.omega_ref != 0.0;
        let was_moving = self.has_prev && self.prev_om != 0.0;
        if moving && !was_moving {
            self.close_move();
            let from = if self.has_prev { self.prev_th } else { r.theta_ref };
            self.mv = Some(MoveAcc {
                start: r.t,
                from,
                peak_error: ae,
                end: None,
                max_progress: f64::NEG_INFINITY,
                last_outside_end: None,
                last_inside: false,
            });
            return;
        }
        let (ts, band) = (self.ts, self.cfg.band);
        if let Some(m) = self.mv.as_mut() {
            if moving {
                m.peak_error = m.peak_error.max(ae);
                return;
            }
            let (_, to) = *m.end.get_or_insert((r.t, r.theta_ref));
            let span = to - m.from;
            if span != 0.0 {
                m.max_progress = m.max_progress.max((r.theta - m.from) / span);
            }
            m.last_inside = (r.theta - to).abs() <= band * span.abs();
            if !m.last_inside {
                m.last_outside_end = Some(r.t + ts);
            }
        }
    }

    fn close_event(&mut self) {
        if let Some(ev) = self.event.take() {
            let recovery_time = if ev.last_inside {
                Some(ev.last_outside_end.map_or(0.0, |t| t - ev.t0))
            } else {
                None
            };
            self.events.push(EventMetrics {
                time: ev.t0,
                error_before: ev.e_before,
                peak_deviation: ev.peak_dev,
                recovery_time,
                peak_abs_error: ev.peak_abs,
                steady_error: ev.last_e,
            });
        }
    }

    /// The metrics of the rows seen so far (closes the open step and event windows).
    pub fn finish(mut self) -> Metrics {
        self.close_step();
        self.close_event();
        self.close_move();
        let n = self.rows.max(1) as f64;
        let duration = self.rows as f64 * self.ts;
        let steady_time = self.steady_rows as f64 * self.ts;
        let seen = |m: f64| (m != f64::NEG_INFINITY).then_some(m);
        let e_hat_max = seen(self.e_hat_max);
        let e_hat_drift = match self.e_hat_max_halves.map(seen) {
            [Some(m0), Some(m1)] if self.rows > self.e_hat_half => {
                Some((m1 - m0) / ((self.rows - self.e_hat_half) as f64 * self.ts))
            }
            _ => None,
        };
        Metrics {
            duration,
            iae: self.iae,
            ise: self.ise,
            itae: self.itae,
            max_abs_error: self.max_abs_e,
            final_error: if self.final_rows > 0 {
                self.final_sum / self.final_rows as f64
            } else {
                f64::NAN
            },
            steps: self.steps,
            events: self.events,
            moves: self.moves,
            peak_command: self.peak_u,
            rms_command: (self.sum_u2 / n).sqrt(),
            copper_loss: self.copper,
            tv_per_s: if duration > 0.0 { self.tv / duration } else { 0.0 },
            tv_per_s_steady: (self.steady_rows > 0).then(|| self.tv_steady / steady_time),
            hf_rms: (self.hp_sum2 / n).sqrt(),
            hf_rms_steady: (self.steady_rows > 0)
                .then(|| (self.hp_sum2_steady / self.steady_rows as f64).sqrt()),
            steady_time,
            e_hat_end: e_hat_max.map(|_| self.e_hat_end),
            e_hat_max,
            e_hat_drift,
            e_hat_settled: e_hat_settled(e_hat_drift, e_hat_max, duration),
            saturated_fraction: self.saturated as f64 / n,
            fault_rows: self.fault_rows,
        }
    }

    /// The values of the columns this sink was made for ([`MetricsSink::for_columns`]; all
    /// of them for [`MetricsSink::new`]), the others `None`: equal to
    /// `columns.values(&full_metrics)` of the same rows.
    pub fn finish_columns(self) -> ColumnValues {
        let columns = self.columns;
        columns.values(&self.finish())
    }
}

impl Sink for MetricsSink {
    fn begin(&mut self, info: &RunInfo) {
        let cfg = self.cfg.clone();
        *self = MetricsSink::for_columns(cfg, self.columns);
        self.ts = info.ts;
        self.quiet_rows = quiet_rows(self.cfg.quiet_after, info.ts);
        let w = (self.cfg.final_window / info.ts).round() as u64;
        self.final_start = info.n_ticks.saturating_sub(w.max(1));
        self.e_hat_half = info.n_ticks / 2;
        let tau = 1.0 / (std::f64::consts::TAU * self.cfg.hp_cutoff);
        self.hp_a = tau / (tau + info.ts);
    }

    #[inline(always)]
    fn record(&mut self, r: &Row) {
        let ts = self.ts;
        let e = r.theta_ref - r.theta;
        let ae = e.abs();
        let u = r.iq_ref;
        self.rows += 1;

        // Integrals of the error.
        self.iae += ae * ts;
        self.ise += e * e * ts;
        self.itae += r.t * ae * ts;
        if ae > self.max_abs_e || ae.is_nan() {
            self.max_abs_e = ae;
        }
        if r.k >= self.final_start {
            self.final_sum += ae;
            self.final_rows += 1;
        }

        // Steps and events open/close windows.
        let is_step = if self.has_prev {
            (r.theta_ref - self.prev_th - self.prev_om * ts).abs() > self.cfg.step_threshold
        } else {
            (r.theta_ref - r.theta).abs() > self.cfg.step_threshold
        };
        if is_step || r.event {
            self.close_step();
            self.close_event();
            self.last_disturb = r.k;
        }
        if self.wanted.moves {
            self.track_move(r, ae, is_step || r.event);
        }
        if is_step && self.wanted.steps {
            let from = if self.has_prev { self.prev_th } else { r.theta };
            let span = r.theta_ref - from;
            self.step = Some(StepAcc {
                t0: r.t,
                from,
                to: r.theta_ref,
                t10: None,
                t90: None,
                max_progress: f64::NEG_INFINITY,
                last_outside_end: None,
                last_inside: false,
                last_e: e,
                span,
                tol: self.cfg.band * span.abs(),
            });
        }
        if r.event && self.wanted.events {
            self.event = Some(EventAcc {
                t0: r.t,
                e_before: if self.has_prev { self.prev_e } else { e },
                peak_dev: 0.0,
                peak_abs: 0.0,
                last_outside_end: None,
                last_inside: false,
                last_e: e,
            });
        }
        if let Some(s) = self.step.as_mut() {
            let p = (r.theta - s.from) / s.span;
            if s.t10.is_none() && p >= 0.1 {
                s.t10 = Some(r.t);
            }
            if s.t90.is_none() && p >= 0.9 {
                s.t90 = Some(r.t);
            }
            if p > s.max_progress {
                s.max_progress = p;
            }
            s.last_inside = (r.theta - s.to).abs() <= s.tol;
            if !s.last_inside {
                s.last_outside_end = Some(r.t + ts);
            }
            s.last_e = e;
        }
        if let Some(ev) = self.event.as_mut() {
            let dev = (e - ev.e_before).abs();
            if dev > ev.peak_dev || dev.is_nan() {
                ev.peak_dev = dev;
            }
            if ae > ev.peak_abs || ae.is_nan() {
                ev.peak_abs = ae;
            }
            ev.last_inside = dev <= self.cfg.recovery_band;
            if !ev.last_inside {
                ev.last_outside_end = Some(r.t + ts);
            }
            ev.last_e = e;
        }

        // Effort and chattering.
        let quiet = r.k - self.last_disturb >= self.quiet_rows;
        if u.abs() > self.peak_u {
            self.peak_u = u.abs();
        }
        self.sum_u2 += u * u;
        self.copper += r.p_copper * ts;
        if self.has_prev {
            let du = u - self.prev_u;
            self.tv += du.abs();
            self.hp_y = self.hp_a * (self.hp_y + du);
            if quiet {
                self.tv_steady += du.abs();
            }
        }
        self.hp_sum2 += self.hp_y * self.hp_y;
        if quiet {
            self.hp_sum2_steady += self.hp_y * self.hp_y;
            self.steady_rows += 1;
        }

        // Adaptation.
        if r.e_hat.is_finite() {
            self.e_hat_end = r.e_hat;
            self.e_hat_max = self.e_hat_max.max(r.e_hat);
            let half = &mut self.e_hat_max_halves[usize::from(r.k >= self.e_hat_half)];
            *half = half.max(r.e_hat);
        }
        if r.saturated {
            self.saturated += 1;
        }
        if !r.fault.is_none() {
            self.fault_rows += 1;
        }
        self.has_prev = true;
        self.prev_u = u;
        self.prev_th = r.theta_ref;
        self.prev_om = r.omega_ref;
        self.prev_e = e;
    }
}

/// The least row count `d` with `d·ts ≥ quiet_after` (`fl(d·ts)` grows with `d`, so
/// `(k − k₀)·ts ≥ quiet_after ⇔ k − k₀ ≥ d`, the same test with one integer compare).
fn quiet_rows(quiet_after: f64, ts: f64) -> u64 {
    let reached = |d: u64| d as f64 * ts >= quiet_after;
    if !reached(u64::MAX) {
        return u64::MAX; // never quiet (a NaN or zero `ts`)
    }
    // An estimate within a few rows, then the exact boundary.
    let mut d = (quiet_after / ts).floor().max(0.0) as u64;
    while d > 0 && reached(d - 1) {
        d -= 1;
    }
    while !reached(d) && d < u64::MAX {
        d += 1;
    }
    d
}

impl Metrics {
    /// Metrics of a recorded trace. Equal to the streaming metrics of the same run when the
    /// trace kept every row (`decimation = 1`); a decimated trace is treated as a run sampled
    /// at `decimation·T_s` (events on dropped rows are lost).
    pub fn from_trace(trace: &Trace, cfg: &MetricsConfig) -> Metrics {
        let mut sink = MetricsSink::new(cfg.clone());
        let ts = trace.ts * trace.decimation.max(1) as f64;
        sink.begin(&RunInfo { ts, n_ticks: trace.len() as u64 });
        for (i, mut row) in trace.rows().enumerate() {
            row.k = i as u64;
            sink.record(&row);
        }
        sink.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `n` rows at `ts` built by `f(k, t) -> Row`.
    fn run(cfg: MetricsConfig, ts: f64, n: u64, f: impl Fn(u64, f64) -> Row) -> Metrics {
        let mut m = MetricsSink::new(cfg);
        m.begin(&RunInfo { ts, n_ticks: n });
        for k in 0..n {
            let t = k as f64 * ts;
            let mut r = f(k, t);
            r.k = k;
            r.t = t;
            m.record(&r);
        }
        m.finish()
    }

    fn row() -> Row {
        Row { s: f64::NAN, e_hat: f64::NAN, ud: f64::NAN, uq: f64::NAN, ..Row::default() }
    }

    /// Rows with steps, a planned move, events, saturation, a chattering command and an
    /// adaptive gain: every accumulator has work.
    fn busy_row(k: u64, t: f64) -> Row {
        let theta_ref = match k {
            0..=499 => 1.0,
            500..=599 => 1.0 + 0.01 * (k - 500) as f64, // a planned ramp at 10 rad/s
            600..=1199 => 2.0,
            _ => -0.5,
        };
        let omega_ref = if (500..600).contains(&k) { 10.0 } else { 0.0 };
        // A decaying 5 mrad kick after each event (recovers within the 1 mrad band).
        let kick = |k0: u64| if k >= k0 { 0.005 * (-((k - k0) as f64) / 20.0).exp() } else { 0.0 };
        let theta =
            theta_ref * (1.0 - (-t / 0.02).exp()) + 3e-4 * (40.0 * t).sin() - kick(300) - kick(900);
        Row {
            theta_ref,
            omega_ref,
            theta,
            iq_ref: if k % 3 == 0 { 2.0 } else { -1.5 } + t,
            p_copper: 0.5 + 0.1 * t,
            e_hat: if k > 100 { 3.0 + (7.0 * t).sin() } else { f64::NAN },
            saturated: k % 17 == 0,
            event: k == 300 || k == 900,
            ..row()
        }
    }

    #[test]
    fn a_sink_for_some_columns_gives_the_full_sinks_values_for_them() {
        let (ts, n) = (1e-3, 1600);
        let feed = |mut m: MetricsSink| {
            m.begin(&RunInfo { ts, n_ticks: n });
            for k in 0..n {
                let t = k as f64 * ts;
                m.record(&Row { k, t, ..busy_row(k, t) });
            }
            m
        };
        let full = feed(MetricsSink::new(MetricsConfig::default())).finish();
        assert!(!full.steps.is_empty() && !full.events.is_empty() && !full.moves.is_empty());
        let want = Columns::ALL.values(&full);
        assert!(want.iter().all(Option::is_some), "every column has a value: {want:?}");
        let bits = |v: &ColumnValues| v.map(|x| x.map(f64::to_bits));
        // Every single column, each window group alone, and all of them.
        let mut sets: Vec<Columns> =
            Column::ALL.into_iter().map(|c| Columns::NONE.with(c)).collect();
        use Column::*;
        for group in [
            &[SettlingTime, RiseTime, Overshoot][..],
            &[PeakDeviation, RecoveryTime],
            &[MovePeakError, MoveSettlingTime, TvPerSSteady],
            &[Iae, EHatDrift, HfRmsSteady],
        ] {
            sets.push(group.iter().copied().collect());
        }
        sets.push(Columns::ALL);
        for set in sets {
            let got =
                feed(MetricsSink::for_columns(MetricsConfig::default(), set)).finish_columns();
            for c in Column::ALL {
                let expect = if set.contains(c) { want[c.index()] } else { None };
                assert_eq!(
                    got[c.index()].map(f64::to_bits),
                    expect.map(f64::to_bits),
                    "{c:?} of {set:?}"
                );
            }
        }
        assert_eq!(
            bits(&feed(MetricsSink::new(MetricsConfig::default())).finish_columns()),
            bits(&want)
        );
    }

    #[test]
    fn quiet_rows_is_the_float_test_as_a_count() {
        for (qa, ts) in
            [(0.3, 1e-4), (0.3, 1e-3), (0.0, 1e-4), (0.25, 0.05), (1.0, 0.1), (0.3, 0.1)]
        {
            let d = quiet_rows(qa, ts);
            assert!(d as f64 * ts >= qa, "{qa} {ts} {d}");
            assert!(d == 0 || !((d - 1) as f64 * ts >= qa), "{qa} {ts} {d}");
        }
        assert_eq!(quiet_rows(0.3, f64::NAN), u64::MAX);
        assert_eq!(quiet_rows(f64::INFINITY, 1e-4), u64::MAX);
    }

    #[test]
    fn planned_move_by_hand() {
        // Reference: rest at 0 for 10 rows, a ramp of 1 rad/s for rows 10..20 (0.1 rad per
        // row at ts = 0.1 s, θ_d,k = θ_d,k−1 + θ̇_d,k−1·ts as a planner's is), then rest at
        // 1 rad. The plant lags the reference by 0.05 rad
        // while it moves, overshoots to 1.03 rad at row 21, reaches 1.015 at row 22 and is
        // at 1.01 (inside the 2 % band: |θ − 1| ≤ 0.02) from row 23 on.
        let ts = 0.1;
        let m = run(MetricsConfig::default(), ts, 40, |k, _| {
            let (theta_ref, omega_ref) = match k {
                0..=9 => (0.0, 0.0),
                10..=19 => (0.1 * (k - 10) as f64, 1.0),
                _ => (1.0, 0.0),
            };
            let theta = match k {
                0..=9 => 0.0,
                10..=19 => theta_ref - 0.05,
                20 => 0.99,
                21 => 1.03,
                22 => 1.015,
                _ => 1.01,
            };
            Row { theta_ref, omega_ref, theta, ..row() }
        });
        assert_eq!(m.moves.len(), 1, "{:?}", m.moves);
        let mv = &m.moves[0];
        assert!((mv.start - 1.0).abs() < 1e-12 && (mv.end - 2.0).abs() < 1e-12, "{mv:?}");
        assert_eq!((mv.from, mv.to), (0.0, 1.0));
        assert!((mv.peak_error - 0.05).abs() < 1e-12, "{mv:?}");
        // Last row outside the band: row 21 (1.03); its end is t = 2.2 s, 0.2 s after the end.
        assert!((mv.settling_after_end.unwrap() - 0.2).abs() < 1e-12, "{mv:?}");
        assert!((mv.overshoot - 3.0).abs() < 1e-9, "{mv:?}");
        // A ramp is not a step: no step metrics for it.
        assert!(m.steps.is_empty(), "{:?}", m.steps);
    }

    #[test]
    fn error_integrals_of_a_constant_error() {
        // e = 0.1 rad for 1 s at 1 ms: IAE = 0.1, ISE = 0.01,
        // ITAE = 0.1·Σ k·ts·ts = 0.1·ts²·n(n−1)/2 = 0.1·0.4995.
        let m = run(MetricsConfig::default(), 1e-3, 1000, |_, _| Row { theta_ref: 0.1, ..row() });
        assert!((m.iae - 0.1).abs() < 1e-12);
        assert!((m.ise - 0.01).abs() < 1e-12);
        assert!((m.itae - 0.04995).abs() < 1e-12);
        assert!((m.final_error - 0.1).abs() < 1e-12);
        assert_eq!(m.duration, 1.0);
        // A step from θ_0 = 0 to 0.1 at t = 0 is detected, never approached.
        assert_eq!(m.steps.len(), 1);
        assert_eq!(m.steps[0].rise_time, None);
        assert_eq!(m.steps[0].settling_time, None);
    }

    #[test]
    fn first_order_step_response_by_hand() {
        // θ = 1 − e^{−t/τ}, τ = 0.1 s: rise 10–90 % = τ ln 9 = 0.2197 s,
        // 2 % settling = τ ln 50 = 0.3912 s, no overshoot, ss error e^{−T/τ} at the end.
        let tau = 0.1;
        let ts = 1e-4;
        let m = run(MetricsConfig::default(), ts, 20_000, |_, t| Row {
            theta_ref: 1.0,
            theta: 1.0 - (-t / tau).exp(),
            ..row()
        });
        let s = &m.steps[0];
        assert_eq!((s.from, s.to), (0.0, 1.0));
        assert!((s.rise_time.unwrap() - tau * 9f64.ln()).abs() < 2.0 * ts, "{s:?}");
        assert!((s.settling_time.unwrap() - tau * 50f64.ln()).abs() < 2.0 * ts, "{s:?}");
        assert_eq!(s.overshoot, 0.0);
        assert!(s.steady_state_error.abs() < 1e-8);
    }

    #[test]
    fn second_order_overshoot_by_hand() {
        // Underdamped unit step, ζ = 0.5, ω_n = 20 rad/s: overshoot
        // 100·exp(−πζ/√(1−ζ²)) = 16.303 %.
        let (z, wn) = (0.5f64, 20.0f64);
        let wd = wn * (1.0 - z * z).sqrt();
        let phi = (z / (1.0 - z * z).sqrt()).atan();
        let m = run(MetricsConfig::default(), 1e-4, 20_000, |_, t| Row {
            theta_ref: 2.0,
            theta: 2.0
                * (1.0
                    - (-z * wn * t).exp() * (wd * t).cos()
                    - (-z * wn * t).exp() * phi.tan() * (wd * t).sin()),
            ..row()
        });
        let expect = 100.0 * (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!(
            (m.steps[0].overshoot - expect).abs() < 0.01,
            "{} vs {expect}",
            m.steps[0].overshoot
        );
    }

    #[test]
    fn steps_events_and_windows() {
        // Square reference 0 → 1 at t = 0, 1 → 0 at t = 0.5; θ follows exactly one row late.
        // Event at t = 0.25 with a 0.05 rad error bump over rows of [0.25, 0.3).
        let ts = 1e-3;
        let refv = |k: u64| if k < 500 { 1.0 } else { 0.0 };
        let m = run(MetricsConfig::default(), ts, 1000, |k, _| {
            let theta = if k == 0 { 0.0 } else { refv(k - 1) };
            let bump = if (250..300).contains(&k) { 0.05 } else { 0.0 };
            Row { theta_ref: refv(k), theta: theta - bump, event: k == 250, ..row() }
        });
        assert_eq!(m.steps.len(), 2);
        assert_eq!(m.steps[1].time, 0.5);
        assert_eq!((m.steps[1].from, m.steps[1].to), (1.0, 0.0));
        // The step's window closes at the event: settled one row after the step.
        assert!((m.steps[0].settling_time.unwrap() - ts).abs() < 1e-12);
        assert_eq!(m.events.len(), 1);
        let ev = &m.events[0];
        assert_eq!(ev.time, 0.25);
        assert!((ev.peak_deviation - 0.05).abs() < 1e-12);
        // Outside the 0.01 band over [0.25, 0.3): recovered 0.05 s after the event.
        assert!((ev.recovery_time.unwrap() - 0.05).abs() < 1e-9, "{ev:?}");
    }

    #[test]
    fn event_deviation_is_measured_from_the_error_just_before_it() {
        // The rotor holds e = 10 mrad (θ = −0.01, θ_d = 0) from the start. Event 1 at row 400
        // adds a triangular bump b_k = 4 mrad·(1 − |k − 450|/50) over rows 400…500; event 2 at
        // row 700 shifts the error to 12 mrad for good. By hand, at ts = 1 ms:
        // * event 1: e(t⁻) = 10 mrad, peak deviation 4 mrad (row 450), peak |e| 14 mrad;
        //   |b_k| > 1 mrad ⇔ |k − 450| < 37.5 ⇔ rows 413…487, so the last row outside ends at
        //   0.488 s: recovery 0.088 s; steady error (row 699) 10 mrad;
        // * event 2: deviation 2 mrad > band on every row to the end: not recovered, peak |e|
        //   12 mrad, steady error 12 mrad.
        let ts = 1e-3;
        let bump = |k: u64| {
            let d = (k as f64 - 450.0).abs();
            if d <= 50.0 {
                4e-3 * (1.0 - d / 50.0)
            } else {
                0.0
            }
        };
        let m = run(MetricsConfig::default(), ts, 1000, |k, _| {
            let e = if k < 700 { 0.01 + bump(k) } else { 0.012 };
            Row { theta_ref: 0.0, theta: -e, event: k == 400 || k == 700, ..row() }
        });
        assert_eq!(m.events.len(), 2);
        let (e1, e2) = (&m.events[0], &m.events[1]);
        assert_eq!(e1.time, 0.4);
        assert!((e1.error_before - 0.01).abs() < 1e-15);
        assert!((e1.peak_deviation - 4e-3).abs() < 1e-15, "{e1:?}");
        assert!((e1.peak_abs_error - 0.014).abs() < 1e-15);
        assert!((e1.recovery_time.unwrap() - 0.088).abs() < 1e-12, "{e1:?}");
        assert!((e1.steady_error - 0.01).abs() < 1e-15);
        assert!((e2.time - 0.7).abs() < 1e-12);
        assert!((e2.error_before - 0.01).abs() < 1e-15);
        assert!((e2.peak_deviation - 2e-3).abs() < 1e-15, "{e2:?}");
        assert_eq!(e2.recovery_time, None);
        assert!((e2.peak_abs_error - 0.012).abs() < 1e-15);
        assert!((e2.steady_error - 0.012).abs() < 1e-15);
        // A constant held error with no bump is no deviation at all, and recovered at once.
        let m = run(MetricsConfig::default(), ts, 1000, |k, _| Row {
            theta: -0.01,
            event: k == 400,
            ..row()
        });
        assert_eq!((m.events[0].peak_deviation, m.events[0].recovery_time), (0.0, Some(0.0)));
        assert!((m.events[0].peak_abs_error - 0.01).abs() < 1e-15);
    }

    #[test]
    fn sine_reference_is_not_a_step() {
        let w = std::f64::consts::TAU * 0.5;
        let m = run(MetricsConfig::default(), 1e-4, 40_000, |_, t| Row {
            theta_ref: 4.0 * (w * t).sin(),
            omega_ref: 4.0 * w * (w * t).cos(),
            theta: 4.0 * (w * t).sin(),
            ..row()
        });
        assert!(m.steps.is_empty());
        assert_eq!(m.iae, 0.0);
    }

    #[test]
    fn chattering_total_variation_and_high_pass_rms() {
        // u alternating ±1 each row: Σ|Δu| = 2(n − 1) over T = n·ts.
        let ts = 1e-4;
        let n = 10_000u64;
        let m = run(MetricsConfig::default(), ts, n, |k, _| Row {
            iq_ref: if k % 2 == 0 { 1.0 } else { -1.0 },
            ..row()
        });
        assert!((m.tv_per_s - 2.0 * (n - 1) as f64 / (n as f64 * ts)).abs() < 1e-6);
        assert_eq!(m.peak_command, 1.0);
        assert!((m.rms_command - 1.0).abs() < 1e-12);
        // At Nyquist (5 kHz ≫ 100 Hz) the high-pass passes u almost whole: the steady-state
        // alternating output has amplitude 2a/(1 + a) ≈ 0.969 for a = τ/(τ + ts).
        let tau = 1.0 / (std::f64::consts::TAU * 100.0);
        let a = tau / (tau + ts);
        let amp = 2.0 * a / (1.0 + a);
        assert!((m.hf_rms_steady.unwrap() - amp).abs() < 1e-3, "{:?} vs {amp}", m.hf_rms_steady);
        // Quiet from 0.3 s (no steps: the start counts as the last disturbance).
        assert!((m.steady_time - 0.7).abs() < 1e-9);

        // A slow 1 Hz sine (≪ 100 Hz): high-passed RMS ≈ (f/f_c)·A/√2 = 0.00707.
        let m = run(MetricsConfig::default(), ts, 20_000, |_, t| Row {
            iq_ref: (std::f64::consts::TAU * t).sin(),
            ..row()
        });
        let expect = 0.01 / 2f64.sqrt();
        assert!((m.hf_rms_steady.unwrap() - expect).abs() < 0.1 * expect, "{:?}", m.hf_rms_steady);
        // Total variation of a 1 Hz unit sine is 4 per period.
        assert!((m.tv_per_s - 4.0).abs() < 0.01);
    }

    #[test]
    fn adaptation_end_max_and_drift() {
        // Ê = 2 t A: drift 2 A/s, end ≈ 2·(T − ts), max = end.
        let ts = 1e-3;
        let m = run(MetricsConfig::default(), ts, 1000, |_, t| Row { e_hat: 2.0 * t, ..row() });
        assert!((m.e_hat_drift.unwrap() - 2.0).abs() < 1e-9);
        assert!((m.e_hat_end.unwrap() - 2.0 * 0.999).abs() < 1e-12);
        assert_eq!(m.e_hat_max, m.e_hat_end);
        let m = run(MetricsConfig::default(), ts, 10, |_, _| row());
        assert_eq!(m.e_hat_end, None);
        assert_eq!(m.e_hat_settled, None);
    }

    #[test]
    fn e_hat_settled_flags_growth_but_not_a_plateau_or_a_bounded_periodic_gain() {
        // 5000 rows at 1 ms: T = 5 s, the second half is rows 2500.. (t ≥ 2.5 s).
        let settled = |f: &dyn Fn(f64) -> f64| {
            let m = run(MetricsConfig::default(), 1e-3, 5000, |_, t| Row { e_hat: f(t), ..row() });
            (m.e_hat_drift.unwrap(), m.e_hat_settled.unwrap())
        };
        // A ramp of 2 A/s: the maximum grows by 2·2.5 = 5 A over the second half.
        let (rate, ok) = settled(&|t| 2.0 * t);
        assert!((rate - 2.0).abs() < 1e-9 && !ok, "{rate}");
        // Doubling every 100 s (the paper law's drift in Fig. 3): Ê = 5·2^(t/100); the
        // rate is (Ê(4.999) − Ê(2.499))/2.5 s, the growth 0.088 A > 1 % of 5.2 A.
        let e = |t: f64| 5.0 * (t / 100.0).exp2();
        let (rate, ok) = settled(&e);
        let want = (e(4.999) - e(2.499)) / 2.5;
        assert!((rate - want).abs() < 1e-12 && !ok, "{rate} vs {want}");
        // A plateau (a projection bound reached at t = 2 s), a leakage-like approach and a
        // decay: no growth of the maximum.
        assert!(settled(&|t| (3.0 * t).min(6.0)).1);
        assert!(settled(&|t| 8.0 * (1.0 - (-t / 0.3).exp())).1);
        let (rate, ok) = settled(&|t| 5.0 - t);
        assert!((rate + 1.0).abs() < 1e-9 && ok, "{rate}"); // (2.5 − 5)/2.5
                                                            // A bounded periodic gain (rises by 0.3 A at every 1 s step, leaks in between):
                                                            // the maximum 1.3 A is the same in both halves. The same plus 0.2 A/s is not.
        let periodic = |t: f64| 1.0 + 0.3 * (-(t % 1.0) / 0.2).exp();
        let (rate, ok) = settled(&periodic);
        assert!(rate.abs() < 1e-12 && ok, "{rate}");
        assert!(!settled(&|t| periodic(t) + 0.2 * t).1);
        // The 1 % threshold: Ê = 5 + g·t grows by ≈ 2.5·g; 1 % of ≈ 5.05 A is 0.0505 A.
        assert!(settled(&|t| 5.0 + 0.015 * t).1);
        assert!(!settled(&|t| 5.0 + 0.03 * t).1);
        // Near zero the 0.1 A floor applies: 1 mA of growth is allowed.
        assert!(settled(&|t| 2e-4 * t).1);
        assert!(!settled(&|t| 1e-3 * t).1);
    }
}
