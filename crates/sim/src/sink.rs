//! What the run loop hands out at every position sample, and the trait that receives it.

/// One position sample `k`, at `t = k·T_s`: the sampled (true) plant state, what the
/// controller saw and commanded at that instant, and the voltages applied from that instant.
///
/// Fields that do not apply are NaN (`ud`, `uq` in ideal current mode; `s`, `e_hat`, `u_eq`,
/// `u_sw`, `u_ks` for controllers without them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Row {
    /// Sample index k.
    pub k: u64,
    /// Time t = k·T_s, s.
    pub t: f64,
    /// Reference θ_d(t), rad.
    pub theta_ref: f64,
    /// Reference speed θ̇_d(t), rad/s.
    pub omega_ref: f64,
    /// True rotor position θ(t), rad.
    pub theta: f64,
    /// True rotor speed ω(t), rad/s.
    pub omega: f64,
    /// Position the controller saw (after encoder quantisation / noise), rad.
    pub theta_meas: f64,
    /// Speed the controller saw (measured, estimated or noisy), rad/s.
    pub omega_meas: f64,
    /// Current command i_q* computed at t and sent to the current source (ideal mode) or the
    /// current loop (dq mode), A: the controller's output after its own output limit and
    /// after the drive's current limit `current.limit`.
    pub iq_ref: f64,
    /// True q-axis current at t, A (ideal mode: the applied, drive-limited i_q*).
    pub iq: f64,
    /// True d-axis current at t, A (0 in ideal mode).
    pub id: f64,
    /// d-axis voltage applied from t, V (NaN in ideal mode).
    pub ud: f64,
    /// q-axis voltage applied from t, V (NaN in ideal mode).
    pub uq: f64,
    /// Sliding variable s (eq. 38), rad/s; NaN if the controller has none.
    pub s: f64,
    /// Adaptive gain Ê (eq. 35), A; NaN if the controller has none.
    pub e_hat: f64,
    /// Equivalent control u_eq (eq. 39) of a sliding-mode controller, A; NaN for others.
    pub u_eq: f64,
    /// Switching term u_sw of a sliding-mode law (Q sgn(s), Ê sgn(s), …; super-twisting
    /// k₁|s|^½ sgn(s) + v), A; NaN for other controllers.
    pub u_sw: f64,
    /// Proportional reaching term K·s (eqs. 23, 41–42), A; NaN for other controllers.
    /// `u_eq + u_sw + u_ks` is the controller's command before its output limit.
    pub u_ks: f64,
    /// Load torque T_L in force over [t, t + T_s), N·m.
    pub load_torque: f64,
    /// Copper loss power 1.5·R·(i_d² + i_q²) at t with the true R, W.
    pub p_copper: f64,
    /// The command was clipped at this sample: by the controller's own output limit or by the
    /// drive's current limit (`|controller output| > current.limit`).
    pub saturated: bool,
    /// Fault bits the controller raised at this sample. Non-empty only
    /// on the last row of a run: the loop stops there with `SimError::ControllerFault`.
    pub fault: pmsm_control::Fault,
    /// At least one scheduled event took effect at this sample.
    pub event: bool,
}

/// Facts about a run that a sink may need before the first row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunInfo {
    /// Position sample period T_s, s.
    pub ts: f64,
    /// Number of rows the run will produce (k = 0 … n − 1), if it does not diverge.
    pub n_ticks: u64,
}

/// Receives every row of a run, in order. `run` is generic over the sink, so a sink's
/// `record` is inlined into the loop.
pub trait Sink {
    /// Called once before the first row.
    fn begin(&mut self, _info: &RunInfo) {}
    /// Called for every position sample k = 0 … n − 1.
    fn record(&mut self, row: &Row);
}

/// Discards every row (for benchmarks and pure pass/fail runs).
#[derive(Clone, Copy, Debug, Default)]
pub struct NullSink;

impl Sink for NullSink {
    #[inline(always)]
    fn record(&mut self, _row: &Row) {}
}

/// Feeds both sinks (e.g. a trace and the streaming metrics).
impl<A: Sink, B: Sink> Sink for (A, B) {
    fn begin(&mut self, info: &RunInfo) {
        self.0.begin(info);
        self.1.begin(info);
    }
    #[inline(always)]
    fn record(&mut self, row: &Row) {
        self.0.record(row);
        self.1.record(row);
    }
}

impl<S: Sink + ?Sized> Sink for &mut S {
    fn begin(&mut self, info: &RunInfo) {
        (**self).begin(info);
    }
    #[inline(always)]
    fn record(&mut self, row: &Row) {
        (**self).record(row);
    }
}
