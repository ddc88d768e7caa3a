//! Columnar trace of a run (struct of `Vec<f64>`), with decimation.

use crate::sink::{Row, RunInfo, Sink};
use pmsm_control::Fault;

/// Every `decimation`-th row of a run, column by column. Row `i` of the trace is run row
/// `k = i·decimation`, at `t = k·T_s`; see [`Row`] for what each column holds and its unit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Keep every this-many rows (≥ 1).
    pub decimation: u32,
    /// Position sample period T_s of the run, s.
    pub ts: f64,
    /// t, s.
    pub t: Vec<f64>,
    /// θ_d, rad.
    pub theta_ref: Vec<f64>,
    /// θ̇_d, rad/s.
    pub omega_ref: Vec<f64>,
    /// θ (true), rad.
    pub theta: Vec<f64>,
    /// ω (true), rad/s.
    pub omega: Vec<f64>,
    /// θ seen by the controller, rad.
    pub theta_meas: Vec<f64>,
    /// ω seen by the controller, rad/s.
    pub omega_meas: Vec<f64>,
    /// i_q* sent to the current source / current loop, after the controller's limit and the
    /// drive's `current.limit`, A.
    pub iq_ref: Vec<f64>,
    /// i_q (true), A.
    pub iq: Vec<f64>,
    /// i_d (true), A.
    pub id: Vec<f64>,
    /// u_d applied, V (NaN in ideal mode).
    pub ud: Vec<f64>,
    /// u_q applied, V (NaN in ideal mode).
    pub uq: Vec<f64>,
    /// s, rad/s (NaN if not applicable).
    pub s: Vec<f64>,
    /// Ê, A (NaN if not applicable).
    pub e_hat: Vec<f64>,
    /// u_eq (eq. 39), A (NaN if not applicable).
    pub u_eq: Vec<f64>,
    /// Switching term u_sw, A (NaN if not applicable).
    pub u_sw: Vec<f64>,
    /// Proportional term K·s, A (NaN if not applicable).
    pub u_ks: Vec<f64>,
    /// T_L, N·m.
    pub load_torque: Vec<f64>,
    /// Copper loss power, W.
    pub p_copper: Vec<f64>,
    /// Command clipped by the controller's limit or the drive's current limit.
    pub saturated: Vec<bool>,
    /// Controller fault bits.
    pub fault: Vec<Fault>,
    /// An event took effect at this row.
    pub event: Vec<bool>,
    next: u64,
}

impl Trace {
    /// An empty trace keeping every `decimation`-th row (0 is treated as 1).
    pub fn new(decimation: u32) -> Self {
        Self { decimation: decimation.max(1), ..Self::default() }
    }

    /// Number of rows held.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if no row is held.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The numeric columns with their CSV names, in output order
    /// (`t, theta_ref, omega_ref, theta, omega, theta_meas, omega_meas, iq_ref, iq, id, ud,
    /// uq, s, e_hat, load_torque, p_copper, u_eq, u_sw, u_ks`).
    pub fn columns(&self) -> [(&'static str, &[f64]); 19] {
        [
            ("t", &self.t),
            ("theta_ref", &self.theta_ref),
            ("omega_ref", &self.omega_ref),
            ("theta", &self.theta),
            ("omega", &self.omega),
            ("theta_meas", &self.theta_meas),
            ("omega_meas", &self.omega_meas),
            ("iq_ref", &self.iq_ref),
            ("iq", &self.iq),
            ("id", &self.id),
            ("ud", &self.ud),
            ("uq", &self.uq),
            ("s", &self.s),
            ("e_hat", &self.e_hat),
            ("load_torque", &self.load_torque),
            ("p_copper", &self.p_copper),
            ("u_eq", &self.u_eq),
            ("u_sw", &self.u_sw),
            ("u_ks", &self.u_ks),
        ]
    }

    /// The columns of the CSV trace files (README "Output contract"), in file order: the
    /// contract columns `t, theta_ref, theta, omega, iq_ref, iq, s, e_hat`, then `omega_ref,
    /// load_torque`; a dq-drive run (`drive`) adds `id, ud, uq, theta_meas, omega_meas`; last
    /// the sliding-mode terms `u_eq, u_sw, u_ks` (NaN for other controllers).
    /// The one list the `pmsm` command's CSV files and the Python package's traces share.
    pub fn csv_columns(&self, drive: bool) -> Vec<(&'static str, &[f64])> {
        let mut cols: Vec<(&'static str, &[f64])> = vec![
            ("t", &self.t),
            ("theta_ref", &self.theta_ref),
            ("theta", &self.theta),
            ("omega", &self.omega),
            ("iq_ref", &self.iq_ref),
            ("iq", &self.iq),
            ("s", &self.s),
            ("e_hat", &self.e_hat),
            ("omega_ref", &self.omega_ref),
            ("load_torque", &self.load_torque),
        ];
        if drive {
            cols.extend([
                ("id", &self.id[..]),
                ("ud", &self.ud),
                ("uq", &self.uq),
                ("theta_meas", &self.theta_meas),
                ("omega_meas", &self.omega_meas),
            ]);
        }
        // The sliding-mode terms (Telemetry u_eq, u_sw, u_ks), after the columns that existed
        // before them so that readers indexing columns by position keep working.
        cols.extend([("u_eq", &self.u_eq[..]), ("u_sw", &self.u_sw), ("u_ks", &self.u_ks)]);
        cols
    }

    /// True if both traces hold bit-identical values (NaN equal to NaN of the same bits),
    /// which `==` cannot say for columns that hold NaN where a quantity does not apply.
    pub fn identical(&self, other: &Trace) -> bool {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        self.decimation == other.decimation
            && self.ts.to_bits() == other.ts.to_bits()
            && self.columns().iter().zip(other.columns().iter()).all(|(a, b)| same(a.1, b.1))
            && self.saturated == other.saturated
            && self.fault == other.fault
            && self.event == other.event
    }

    /// Row `i` of the trace, reassembled.
    pub fn row(&self, i: usize) -> Option<Row> {
        if i >= self.len() {
            return None;
        }
        Some(Row {
            k: i as u64 * self.decimation as u64,
            t: self.t[i],
            theta_ref: self.theta_ref[i],
            omega_ref: self.omega_ref[i],
            theta: self.theta[i],
            omega: self.omega[i],
            theta_meas: self.theta_meas[i],
            omega_meas: self.omega_meas[i],
            iq_ref: self.iq_ref[i],
            iq: self.iq[i],
            id: self.id[i],
            ud: self.ud[i],
            uq: self.uq[i],
            s: self.s[i],
            e_hat: self.e_hat[i],
            load_torque: self.load_torque[i],
            p_copper: self.p_copper[i],
            u_eq: self.u_eq[i],
            u_sw: self.u_sw[i],
            u_ks: self.u_ks[i],
            saturated: self.saturated[i],
            fault: self.fault[i],
            event: self.event[i],
        })
    }

    /// Iterates over the rows.
    pub fn rows(&self) -> impl Iterator<Item = Row> + '_ {
        (0..self.len()).filter_map(|i| self.row(i))
    }

    fn push(&mut self, r: &Row) {
        self.t.push(r.t);
        self.theta_ref.push(r.theta_ref);
        self.omega_ref.push(r.omega_ref);
        self.theta.push(r.theta);
        self.omega.push(r.omega);
        self.theta_meas.push(r.theta_meas);
        self.omega_meas.push(r.omega_meas);
        self.iq_ref.push(r.iq_ref);
        self.iq.push(r.iq);
        self.id.push(r.id);
        self.ud.push(r.ud);
        self.uq.push(r.uq);
        self.s.push(r.s);
        self.e_hat.push(r.e_hat);
        self.load_torque.push(r.load_torque);
        self.p_copper.push(r.p_copper);
        self.u_eq.push(r.u_eq);
        self.u_sw.push(r.u_sw);
        self.u_ks.push(r.u_ks);
        self.saturated.push(r.saturated);
        self.fault.push(r.fault);
        self.event.push(r.event);
    }
}

impl Sink for Trace {
    fn begin(&mut self, info: &RunInfo) {
        self.ts = info.ts;
        self.next = 0;
        let n = (info.n_ticks / self.decimation as u64 + 1) as usize;
        for v in [
            &mut self.t,
            &mut self.theta_ref,
            &mut self.omega_ref,
            &mut self.theta,
            &mut self.omega,
            &mut self.theta_meas,
            &mut self.omega_meas,
            &mut self.iq_ref,
            &mut self.iq,
            &mut self.id,
            &mut self.ud,
            &mut self.uq,
            &mut self.s,
            &mut self.e_hat,
            &mut self.load_torque,
            &mut self.p_copper,
            &mut self.u_eq,
            &mut self.u_sw,
            &mut self.u_ks,
        ] {
            v.clear();
            v.reserve(n);
        }
        self.saturated.clear();
        self.saturated.reserve(n);
        self.fault.clear();
        self.fault.reserve(n);
        self.event.clear();
        self.event.reserve(n);
    }

    #[inline]
    fn record(&mut self, row: &Row) {
        if row.k == self.next {
            self.push(row);
            self.next += self.decimation as u64;
        }
    }
}
