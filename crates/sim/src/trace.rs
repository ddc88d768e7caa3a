//! Columnar trace of a run, with decimation: every column is a slice of one allocation.

use crate::sink::{Row, RunInfo, Sink};
use pmsm_control::Fault;
use std::cell::Cell;

/// Number of numeric columns ([`Trace::columns`]).
const NUMERIC: usize = 19;

/// The largest trace (rows per column) whose buffers [`SPARE`] keeps: 131,072 rows, ≈ 20 MB
/// (13 s at T_s = 100 µs).
const SPARE_MAX_ROWS: usize = 1 << 17;

/// Buffers of a trace: numeric columns, flags, faults (see [`Trace`]'s fields).
type Buffers = (Vec<f64>, Vec<bool>, Vec<Fault>);

thread_local! {
    /// The buffers of the last trace dropped on this thread (at most [`SPARE_MAX_ROWS`]
    /// rows), for the next trace of the same length: a new trace's buffers must otherwise be
    /// allocated zeroed (safe code cannot hand out memory it has not written), a 6 MB memset
    /// for a 40,000-row trace, which the trace then overwrites.
    static SPARE: Cell<Option<Buffers>> = const { Cell::new(None) };
}

/// Every `decimation`-th row of a run, column by column. Row `i` of the trace is run row
/// `k = i·decimation`, at `t = k·T_s`; see [`Row`] for what each column holds and its unit.
///
/// The numeric columns live in one buffer, column after column with a stride of the row
/// count the run announced ([`Sink::begin`]), the flags and faults in two more: a row is one
/// length check and 22 stores, and a new trace is three allocations (not 22; glibc returns
/// 22 freed 320 KB columns to the kernel and faults them in again for the next trace). A
/// dropped trace leaves its buffers to the next trace of the same length on the same thread
/// (a thread-local spare), which then needs no zeroed memory.
#[derive(Clone, Default)]
pub struct Trace {
    /// Keep every this-many rows (≥ 1).
    pub decimation: u32,
    /// Position sample period T_s of the run, s.
    pub ts: f64,
    /// Rows held.
    len: usize,
    /// Rows each column has room for.
    stride: usize,
    /// The numeric columns in [`Trace::columns`]' order: column `c` is
    /// `values[c·stride .. c·stride + len]`.
    values: Vec<f64>,
    /// `saturated` then `event`, each `stride` long.
    flags: Vec<bool>,
    /// Controller fault bits, `stride` long.
    faults: Vec<Fault>,
    /// Run row index of the next row to keep.
    next: u64,
}

/// The numeric columns, in [`Trace::columns`]' order: index, name (the [`Row`] field and the
/// CSV column), unit for the accessor's documentation. The one list that the accessors,
/// [`Trace::columns`], [`Trace::record`] and [`Trace::row`] are generated from.
macro_rules! numeric_columns {
    ($($i:literal $name:ident $doc:literal;)*) => {
        impl Trace {
            $(
                #[doc = $doc]
                pub fn $name(&self) -> &[f64] {
                    self.column($i)
                }
            )*

            /// The numeric columns with their CSV names, in output order
            /// (`t, theta_ref, omega_ref, theta, omega, theta_meas, omega_meas, iq_ref, iq, id,
            /// ud, uq, s, e_hat, load_torque, p_copper, u_eq, u_sw, u_ks`).
            pub fn columns(&self) -> [(&'static str, &[f64]); NUMERIC] {
                [$((stringify!($name), self.column($i))),*]
            }

            /// A row's numeric fields, in column order.
            #[inline(always)]
            fn numeric(r: &Row) -> [f64; NUMERIC] {
                [$(r.$name),*]
            }

            /// Row `i` of the trace, reassembled.
            pub fn row(&self, i: usize) -> Option<Row> {
                if i >= self.len {
                    return None;
                }
                Some(Row {
                    k: i as u64 * self.decimation as u64,
                    $($name: self.column($i)[i],)*
                    saturated: self.saturated()[i],
                    fault: self.fault()[i],
                    event: self.event()[i],
                })
            }
        }
    };
}

numeric_columns! {
    0 t "t, s.";
    1 theta_ref "θ_d, rad.";
    2 omega_ref "θ̇_d, rad/s.";
    3 theta "θ (true), rad.";
    4 omega "ω (true), rad/s.";
    5 theta_meas "θ seen by the controller, rad.";
    6 omega_meas "ω seen by the controller, rad/s.";
    7 iq_ref "i_q* sent to the current source / current loop, after the controller's limit and the drive's `current.limit`, A.";
    8 iq "i_q (true), A.";
    9 id "i_d (true), A.";
    10 ud "u_d applied, V (NaN in ideal mode).";
    11 uq "u_q applied, V (NaN in ideal mode).";
    12 s "s, rad/s (NaN if not applicable).";
    13 e_hat "Ê, A (NaN if not applicable).";
    14 load_torque "T_L, N·m.";
    15 p_copper "Copper loss power, W.";
    16 u_eq "u_eq (eq. 39), A (NaN if not applicable).";
    17 u_sw "Switching term u_sw, A (NaN if not applicable).";
    18 u_ks "Proportional term K·s, A (NaN if not applicable).";
}

impl Trace {
    /// An empty trace keeping every `decimation`-th row (0 is treated as 1).
    pub fn new(decimation: u32) -> Self {
        let mut t = Self::default();
        t.decimation = decimation.max(1);
        t
    }

    /// A trace of `rows` rows whose numbers are all 0 and flags and faults clear, to be
    /// filled through [`Trace::columns_mut`] and friends (a trace read back from elsewhere,
    /// a test's hand-made one).
    pub fn zeroed(decimation: u32, ts: f64, rows: usize) -> Self {
        let mut t = Self::new(decimation);
        t.ts = ts;
        t.reserve_exact(rows, false);
        t.len = rows;
        t
    }

    /// Number of rows held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if no row is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn column(&self, c: usize) -> &[f64] {
        &self.values[c * self.stride..][..self.len]
    }

    /// Command clipped by the controller's limit or the drive's current limit.
    pub fn saturated(&self) -> &[bool] {
        &self.flags[..self.len]
    }

    /// An event took effect at this row.
    pub fn event(&self) -> &[bool] {
        &self.flags[self.stride..][..self.len]
    }

    /// Controller fault bits.
    pub fn fault(&self) -> &[Fault] {
        &self.faults[..self.len]
    }

    /// The numeric columns, writable, in [`Trace::columns`]' order.
    pub fn columns_mut(&mut self) -> [&mut [f64]; NUMERIC] {
        let len = self.len;
        let mut cols = self.values.chunks_exact_mut(self.stride.max(1)).map(|c| &mut c[..len]);
        std::array::from_fn(|_| cols.next().unwrap_or_default())
    }

    /// The numeric column named `name` (a [`Trace::columns`] name), writable.
    pub fn column_mut(&mut self, name: &str) -> Option<&mut [f64]> {
        let c = self.columns().iter().position(|(n, _)| *n == name)?;
        self.columns_mut().into_iter().nth(c)
    }

    /// The `saturated` and `event` flags, writable.
    pub fn flags_mut(&mut self) -> (&mut [bool], &mut [bool]) {
        let (saturated, event) = self.flags.split_at_mut(self.stride);
        (&mut saturated[..self.len], &mut event[..self.len])
    }

    /// The controller fault bits, writable.
    pub fn fault_mut(&mut self) -> &mut [Fault] {
        &mut self.faults[..self.len]
    }

    /// The columns of the CSV trace files (README "Output contract"), in file order: the
    /// contract columns `t, theta_ref, theta, omega, iq_ref, iq, s, e_hat`, then `omega_ref,
    /// load_torque`; a dq-drive run (`drive`) adds `id, ud, uq, theta_meas, omega_meas`; last
    /// the sliding-mode terms `u_eq, u_sw, u_ks` (NaN for other controllers).
    /// The one list the `pmsm` command's CSV files and the Python package's traces share.
    pub fn csv_columns(&self, drive: bool) -> Vec<(&'static str, &[f64])> {
        let mut cols: Vec<(&'static str, &[f64])> = vec![
            ("t", self.t()),
            ("theta_ref", self.theta_ref()),
            ("theta", self.theta()),
            ("omega", self.omega()),
            ("iq_ref", self.iq_ref()),
            ("iq", self.iq()),
            ("s", self.s()),
            ("e_hat", self.e_hat()),
            ("omega_ref", self.omega_ref()),
            ("load_torque", self.load_torque()),
        ];
        if drive {
            cols.extend([
                ("id", self.id()),
                ("ud", self.ud()),
                ("uq", self.uq()),
                ("theta_meas", self.theta_meas()),
                ("omega_meas", self.omega_meas()),
            ]);
        }
        // The sliding-mode terms (Telemetry u_eq, u_sw, u_ks), after the columns that existed
        // before them so that readers indexing columns by position keep working.
        cols.extend([("u_eq", self.u_eq()), ("u_sw", self.u_sw()), ("u_ks", self.u_ks())]);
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
            && self.saturated() == other.saturated()
            && self.fault() == other.fault()
            && self.event() == other.event()
    }

    /// Iterates over the rows.
    pub fn rows(&self) -> impl Iterator<Item = Row> + '_ {
        (0..self.len()).filter_map(|i| self.row(i))
    }

    /// Makes room for exactly `rows` rows per column, keeping the rows held. Keeps the
    /// buffers (and their memory) when the stride does not change; with `reuse`, takes the
    /// [`SPARE`] buffers if they have that stride (their old numbers are never read: a row
    /// is written before `len` covers it), else allocates zeroed ones.
    fn reserve_exact(&mut self, rows: usize, reuse: bool) {
        let rows = rows.max(self.len);
        if rows == self.stride {
            return;
        }
        let len = self.len;
        if reuse && len == 0 {
            let spare = SPARE.try_with(Cell::take).ok().flatten();
            match spare {
                Some((values, flags, faults)) if faults.len() == rows => {
                    (self.values, self.flags, self.faults, self.stride) =
                        (values, flags, faults, rows);
                    return;
                }
                other => {
                    let _ = SPARE.try_with(|s| s.set(other));
                }
            }
        }
        let mut values = vec![0.0; NUMERIC * rows];
        let mut flags = vec![false; 2 * rows];
        let mut faults = vec![Fault::default(); rows];
        if len > 0 {
            for (new, old) in
                values.chunks_exact_mut(rows).zip(self.values.chunks_exact(self.stride))
            {
                new[..len].copy_from_slice(&old[..len]);
            }
            flags[..len].copy_from_slice(self.saturated());
            flags[rows..rows + len].copy_from_slice(self.event());
            faults[..len].copy_from_slice(self.fault());
        }
        (self.values, self.flags, self.faults, self.stride) = (values, flags, faults, rows);
    }

    /// Appends `r` (room for it made if the run produces more rows than it announced).
    #[inline]
    fn push(&mut self, r: &Row) {
        let (i, n) = (self.len, self.stride);
        if i == n {
            self.grow();
        }
        let n = self.stride;
        // Row i of every column: `values[i]`, `values[i + n]`, … (one bounds check each).
        let values = &mut self.values[i..];
        for (c, x) in Self::numeric(r).into_iter().enumerate() {
            values[c * n] = x;
        }
        self.flags[i] = r.saturated;
        self.flags[n + i] = r.event;
        self.faults[i] = r.fault;
        self.len = i + 1;
    }

    #[cold]
    fn grow(&mut self) {
        self.reserve_exact((2 * self.stride).max(16), false);
    }
}

/// Equal if they hold equal rows (by `==`, so a NaN makes two traces unequal; see
/// [`Trace::identical`]) with the same decimation and sample period.
impl PartialEq for Trace {
    fn eq(&self, other: &Self) -> bool {
        self.decimation == other.decimation
            && self.ts == other.ts
            && self.columns() == other.columns()
            && self.flags_eq(other)
    }
}

/// Hands the buffers to a thread-local spare for the next trace of this length on this thread.
impl Drop for Trace {
    fn drop(&mut self) {
        if self.stride > 0 && self.stride <= SPARE_MAX_ROWS {
            let spare = (
                std::mem::take(&mut self.values),
                std::mem::take(&mut self.flags),
                std::mem::take(&mut self.faults),
            );
            // A trace dropped while the thread's locals are torn down just frees its buffers.
            let _ = SPARE.try_with(|s| s.set(Some(spare)));
        }
    }
}

/// The shape of the trace, not its 22 columns of numbers.
impl std::fmt::Debug for Trace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trace")
            .field("decimation", &self.decimation)
            .field("ts", &self.ts)
            .field("len", &self.len)
            .finish_non_exhaustive()
    }
}

impl Trace {
    fn flags_eq(&self, other: &Self) -> bool {
        self.saturated() == other.saturated()
            && self.event() == other.event()
            && self.fault() == other.fault()
    }
}

impl Sink for Trace {
    /// Clears the trace and makes room for exactly the rows the run announced (keeping the
    /// buffers of a previous run of the same length).
    fn begin(&mut self, info: &RunInfo) {
        self.ts = info.ts;
        self.next = 0;
        self.len = 0;
        self.reserve_exact((info.n_ticks / self.decimation.max(1) as u64 + 1) as usize, true);
    }

    #[inline]
    fn record(&mut self, row: &Row) {
        if row.k == self.next {
            self.push(row);
            self.next += self.decimation.max(1) as u64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ControllerConfig, SimConfig, Simulation};

    /// Every row the sink was handed, as it was handed (the independent record).
    #[derive(Default)]
    struct Rows(Vec<Row>);

    impl Sink for Rows {
        fn record(&mut self, row: &Row) {
            self.0.push(*row);
        }
    }

    /// Row `k` of a made-up run: every field a different function of `k`, some NaN.
    fn made_up(k: u64) -> Row {
        let x = k as f64;
        Row {
            k,
            t: x * 1e-3,
            theta_ref: x + 0.25,
            omega_ref: -x,
            theta: x.sqrt(),
            omega: x * x,
            theta_meas: x + 1.5,
            omega_meas: x - 7.0,
            iq_ref: x / 3.0,
            iq: (x * 0.1).sin(),
            id: 2.0 * x,
            ud: f64::NAN,
            uq: x * 1e9,
            s: -x / 7.0,
            e_hat: x.ln_1p(),
            load_torque: 0.5 * x,
            p_copper: x * x * 1.5,
            u_eq: if k % 2 == 0 { f64::NAN } else { x },
            u_sw: -0.0,
            u_ks: x + 1e-300,
            saturated: k % 3 == 0,
            fault: Fault((k % 5) as u16),
            event: k % 7 == 0,
        }
    }

    /// Bitwise equality of two rows (NaN equal to NaN of the same bits).
    fn same(a: &Row, b: &Row) -> bool {
        let bits = |r: &Row| Trace::numeric(r).map(f64::to_bits);
        a.k == b.k
            && bits(a) == bits(b)
            && (a.saturated, a.fault, a.event) == (b.saturated, b.fault, b.event)
    }

    /// Feeds rows 0 … n − 1 of `made_up` after announcing `announced` of them.
    fn feed(trace: &mut Trace, announced: u64, n: u64) {
        trace.begin(&RunInfo { ts: 1e-3, n_ticks: announced });
        for k in 0..n {
            trace.record(&made_up(k));
        }
    }

    #[test]
    fn columns_hold_the_rows_received_at_every_decimation_and_past_the_announced_length() {
        // Announced exactly, announced too few (the columns grow, keeping the rows held),
        // announced none (record without room), and decimated.
        for (decimation, announced, n) in
            [(1, 1000, 1000), (1, 10, 1000), (1, 0, 37), (3, 1000, 1000)]
        {
            let mut tr = Trace::new(decimation);
            feed(&mut tr, announced, n);
            let kept: Vec<Row> = (0..n).step_by(decimation as usize).map(made_up).collect();
            assert_eq!(tr.len(), kept.len(), "decimation {decimation}, announced {announced}");
            for (i, want) in kept.iter().enumerate() {
                assert!(same(&tr.row(i).unwrap(), want), "row {i}: {:?} vs {want:?}", tr.row(i));
                assert_eq!(tr.t()[i], want.t);
                assert_eq!(tr.p_copper()[i], want.p_copper);
                assert_eq!(tr.ud()[i].to_bits(), want.ud.to_bits());
                assert_eq!(tr.u_ks()[i], want.u_ks);
                assert_eq!(tr.saturated()[i], want.saturated);
                assert_eq!(tr.event()[i], want.event);
                assert_eq!(tr.fault()[i], want.fault);
            }
            assert!(tr.row(kept.len()).is_none());
            // Every column by name is the field of that name.
            let i = kept.len() - 1;
            let by_name: Vec<(&str, f64)> = tr.columns().iter().map(|(n, c)| (*n, c[i])).collect();
            let r = &kept[i];
            let fields = [
                ("t", r.t),
                ("theta_ref", r.theta_ref),
                ("omega_ref", r.omega_ref),
                ("theta", r.theta),
                ("omega", r.omega),
                ("theta_meas", r.theta_meas),
                ("omega_meas", r.omega_meas),
                ("iq_ref", r.iq_ref),
                ("iq", r.iq),
                ("id", r.id),
                ("ud", r.ud),
                ("uq", r.uq),
                ("s", r.s),
                ("e_hat", r.e_hat),
                ("load_torque", r.load_torque),
                ("p_copper", r.p_copper),
                ("u_eq", r.u_eq),
                ("u_sw", r.u_sw),
                ("u_ks", r.u_ks),
            ];
            for ((name, got), (want_name, want)) in by_name.iter().zip(fields) {
                assert_eq!((*name, got.to_bits()), (want_name, want.to_bits()));
            }
        }
    }

    #[test]
    fn a_kept_trace_holds_only_the_latest_run() {
        let mut tr = Trace::new(1);
        feed(&mut tr, 500, 500);
        let first = tr.clone();
        // A shorter run into the same buffers, then one of the first length again.
        tr.begin(&RunInfo { ts: 2e-3, n_ticks: 500 });
        for k in 0..3 {
            tr.record(&Row { k, t: -1.0, ..made_up(k) });
        }
        assert_eq!((tr.len(), tr.ts), (3, 2e-3));
        assert_eq!(tr.t(), [-1.0; 3]);
        assert_eq!(tr.theta(), &first.theta()[..3]);
        assert!(!tr.identical(&first));
        feed(&mut tr, 500, 500);
        assert!(tr.identical(&first));
    }

    #[test]
    fn a_trace_on_a_dropped_traces_buffers_holds_only_its_own_rows() {
        // Same length announced: the second trace takes the first one's buffers (whose old
        // numbers must not show), `zeroed` does not (all zeros whatever was dropped).
        let mut first = Trace::new(1);
        feed(&mut first, 500, 500);
        let old = first.clone();
        drop(first);
        let mut tr = Trace::new(1);
        tr.begin(&RunInfo { ts: 1e-3, n_ticks: 500 });
        tr.record(&Row { k: 0, theta: 7.0, ..Row::default() });
        assert_eq!(tr.len(), 1);
        assert_eq!(tr.theta(), [7.0]);
        assert_eq!(tr.rows().collect::<Vec<_>>(), [Row { k: 0, theta: 7.0, ..Row::default() }]);
        assert!(tr.columns().iter().all(|(_, c)| c.len() == 1));
        drop(tr);
        drop(old);
        let z = Trace::zeroed(1, 1e-3, 501);
        assert!(z.columns().iter().all(|(_, c)| c.iter().all(|&x| x == 0.0)));
        assert!(z.saturated().iter().chain(z.event()).all(|&f| !f));
        assert!(z.fault().iter().all(|&f| f == Fault::NONE));
        // A full run on recycled buffers equals one on fresh ones.
        let mut a = Trace::new(1);
        feed(&mut a, 500, 500);
        drop(Trace::zeroed(1, 1.0, 501));
        let mut b = Trace::new(1);
        feed(&mut b, 500, 500);
        assert!(a.identical(&b));
    }

    #[test]
    fn equal_traces_are_equal_whatever_room_they_have() {
        // The same rows, once with room announced for them and once grown row by row.
        let rows =
            |n: u64| (0..n).map(|k| Row { k, t: k as f64, iq: -(k as f64), ..Row::default() });
        let mut a = Trace::new(1);
        a.begin(&RunInfo { ts: 0.1, n_ticks: 100 });
        let mut b = Trace::new(1);
        b.begin(&RunInfo { ts: 0.1, n_ticks: 0 });
        for r in rows(40) {
            a.record(&r);
            b.record(&r);
        }
        assert_eq!(a, b);
        assert!(a.identical(&b));
        b.column_mut("iq").unwrap()[39] = 1.0;
        assert_ne!(a, b);
        assert!(!a.identical(&b));
        assert_eq!(format!("{a:?}"), "Trace { decimation: 1, ts: 0.1, len: 40, .. }");
    }

    #[test]
    fn a_real_run_traces_every_row_its_sink_received_bit_for_bit() {
        // The Fig. 3 adaptive law (NaN u_d, u_q in ideal mode; s, Ê, terms reported) and a
        // dq-drive PD run, each fed to a trace and to a plain list of rows at once.
        let drive = SimConfig {
            current: crate::CurrentMode::Dq(crate::DqCurrent::default()),
            ..SimConfig::default()
        };
        for cfg in [SimConfig::default(), drive] {
            let cfg = SimConfig {
                controllers: vec![ControllerConfig::paper_adaptive()],
                timing: crate::Timing { duration: 0.3, ..cfg.timing.clone() },
                ..cfg
            };
            let sim = Simulation::new(cfg).unwrap();
            let mut c = sim.controller(0).unwrap();
            let mut both = (Trace::new(1), Rows::default());
            sim.run(&mut c, &mut both).unwrap();
            let (tr, rows) = both;
            assert_eq!(rows.0.len(), 3000);
            assert_eq!(tr.len(), rows.0.len());
            for (i, want) in rows.0.iter().enumerate() {
                assert!(same(&tr.row(i).unwrap(), want), "row {i}");
            }
            assert!(tr.rows().zip(&rows.0).all(|(a, b)| same(&a, b)));
        }
    }

    #[test]
    fn written_columns_read_back() {
        let mut tr = Trace::zeroed(2, 0.5, 4);
        assert_eq!((tr.len(), tr.decimation, tr.ts), (4, 2, 0.5));
        assert!(tr.columns().iter().all(|(_, c)| c == &[0.0; 4]));
        tr.column_mut("iq").unwrap().copy_from_slice(&[1.0, 2.0, 3.0, 4.0]);
        tr.flags_mut().1[2] = true;
        tr.fault_mut()[3] = Fault::ABSURD_INPUT;
        assert!(tr.column_mut("no such column").is_none());
        assert_eq!(tr.iq(), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(tr.id(), [0.0; 4]);
        assert_eq!(tr.event(), [false, false, true, false]);
        assert_eq!(tr.saturated(), [false; 4]);
        let r = tr.row(3).unwrap();
        assert_eq!((r.k, r.iq, r.fault), (6, 4.0, Fault::ABSURD_INPUT));
        assert!(Trace::zeroed(1, 1.0, 0).columns_mut().iter().all(|c| c.is_empty()));
    }
}
