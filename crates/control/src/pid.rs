use crate::error::check;
use crate::model::deadband;
use crate::state::{self, StateVisitor, Stateful};
use crate::{
    clamp_or, AccelFeedforward, Command, ConfigError, Fault, InputBounds, Measurement, OutputLimit,
    PositionController, Real, Reference, Telemetry,
};

/// Gains of a PI controller `u = K_p e + K_i ∫e dt` (units set by the owner: A/rad and
/// A/(rad·s) in the speed loop, V/A and V/(A·s) in the current loop).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct PiGains<T> {
    /// Proportional gain `K_p` (output unit per error unit), `≥ 0`.
    pub kp: T,
    /// Integral gain `K_i` (output unit per error unit per second), `≥ 0`.
    pub ki: T,
}

/// One proposed PI step (nothing committed yet): the parts and the total unlimited output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PiStep<T> {
    /// Proportional part `K_p e_k`.
    pub p: T,
    /// Integrator value after this step, `I_k` (the integral part of the output).
    pub i: T,
    /// Total unlimited output `p + I_k + offset`.
    pub u: T,
    /// True when anti-windup acted (integration held because the candidate output was
    /// beyond `[lo, hi]`, or the integrator was clamped): the owner reports saturation.
    pub clamped: bool,
}

/// A PI block with conditional-integration anti-windup (see [`Pid`]).
///
/// The gains are fixed at construction; the only state is the integrator. Used by the speed
/// loop of [`Cascade`](crate::Cascade), by [`Pid`] (with the D part as offset) and by the
/// current loop [`CurrentLoop`](crate::CurrentLoop) (with the decoupling feed-forward as offset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pi<T> {
    gains: PiGains<T>,
    ki_ts: T,
    anti_windup: bool,
    integral: T,
}

impl<T: Real> Pi<T> {
    /// Builds a PI block for sample period `ts` (s). Errors name `kp`, `ki` or `ts`.
    pub fn new(gains: PiGains<T>, ts: T, anti_windup: bool) -> Result<Self, ConfigError> {
        check::non_negative("kp", gains.kp)?;
        check::non_negative("ki", gains.ki)?;
        let ts = check::sample_period(ts)?;
        Ok(Self::from_valid(gains, ts, anti_windup))
    }

    /// Construction from already validated values (owners validate with their own field names).
    pub(crate) fn from_valid(gains: PiGains<T>, ts: T, anti_windup: bool) -> Self {
        Self { gains, ki_ts: gains.ki * ts, anti_windup, integral: T::zero() }
    }

    /// The gains.
    pub fn gains(&self) -> PiGains<T> {
        self.gains
    }

    /// Current integrator value `I_{k−1}` (output unit).
    pub fn integral(&self) -> T {
        self.integral
    }

    /// Proposes one step for error `e`, an `offset` added to the output (D part or
    /// feed-forward) and the limits `[lo, hi]` of the *total* output. Pure: call
    /// [`commit`](Self::commit) to keep it. Straight-line code.
    #[inline]
    pub fn propose(&self, e: T, offset: T, lo: T, hi: T) -> PiStep<T> {
        let p = self.gains.kp * e;
        let candidate = self.integral + self.ki_ts * e;
        let (i, clamped) = if self.anti_windup {
            let u_try = p + candidate + offset;
            let winding = (u_try > hi && e > T::zero()) || (u_try < lo && e < T::zero());
            let held = if winding { self.integral } else { candidate };
            let i = clamp_or(held, lo, hi, self.integral);
            (i, winding || i != held)
        } else {
            (candidate, false)
        };
        PiStep { p, i, u: p + i + offset, clamped }
    }

    /// Keeps a proposed step (sets the integrator to `step.i`).
    #[inline]
    pub fn commit(&mut self, step: &PiStep<T>) {
        self.integral = step.i;
    }

    /// Clears the integrator.
    pub fn reset(&mut self) {
        self.integral = T::zero();
    }
}

/// What the derivative term of [`Pid`] differentiates (see [`Pid`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum DerivativeOn {
    /// `x = e = θ_d − θ`: the textbook `K_D ė`; kicks on reference steps.
    Error,
    /// `x = −θ` ("derivative on measurement"): no kick on reference steps. Default, because
    /// the paper's square-wave references make `K_D ė` an impulse at every edge.
    #[default]
    Measurement,
    /// `ė = θ̇_d − ω` from the reference derivative and the measured/estimated speed,
    /// low-pass filtered (no differencing).
    Rate,
}

/// Configuration of [`Pid`]. `Default` gives the paper's Fig. 6 gains.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(
            serialize = "T: serde::Serialize",
            deserialize = "T: Real + serde::Deserialize<'de>"
        )
    )
)]
pub struct PidConfig<T> {
    /// Proportional gain `K_P`, A/rad, `≥ 0` (paper: 200).
    pub kp: T,
    /// Integral gain `K_I`, A/(rad·s), `≥ 0` (paper: 10).
    pub ki: T,
    /// Derivative gain `K_D`, A·s/rad, `≥ 0` (paper: 10).
    pub kd: T,
    /// Derivative filter time constant `T_f`, s, `≥ 0` (0 = unfiltered backward difference;
    /// default 0, the paper's ideal derivative).
    pub tf: T,
    /// What the derivative acts on (default [`DerivativeOn::Measurement`]).
    pub derivative_on: DerivativeOn,
    /// Conditional-integration anti-windup on (default `true`).
    pub anti_windup: bool,
    /// Output limit |i_q*| ≤ `limit.max`, A (default unlimited: the paper's ideal source).
    pub limit: OutputLimit<T>,
    /// Input sanity bounds (default [`InputBounds::default`]).
    pub bounds: InputBounds<T>,
    /// Acceleration feed-forward `(Ĵ/K̂_t) θ̈_d` added to i_q* (default `None`: off, as in
    /// the paper). See [`AccelFeedforward`].
    pub accel_feedforward: Option<AccelFeedforward<T>>,
    /// Position deadband against hunting, rad (`≥ 0`, default 0 = off): an error
    /// `|e| ≤ deadband` is taken as 0 by the P and I parts (the integrator holds); see [`Pid`].
    pub deadband: T,
}

impl<T: Real> Default for PidConfig<T> {
    fn default() -> Self {
        Self {
            kp: T::lit(200.0),
            ki: T::lit(10.0),
            kd: T::lit(10.0),
            tf: T::zero(),
            derivative_on: DerivativeOn::default(),
            anti_windup: true,
            limit: OutputLimit::unlimited(),
            bounds: InputBounds::default(),
            accel_feedforward: None,
            deadband: T::zero(),
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PidState<T> {
    /// `x_{k−1}` of the differenced signal.
    x_prev: T,
    /// `d_{k−1}`, the filtered derivative part, A.
    d_prev: T,
    /// False until the first good sample primes `x_prev`.
    primed: bool,
}

/// PID position controller (paper Fig. 6 baseline), filtered derivative, optional derivative
/// on measurement, conditional-integration anti-windup, output limit.
///
/// # Design notes
///
/// PID position controller (the paper's Fig. 6 baseline) and the PI block it shares with the
/// P/PI cascade ([`Cascade`](crate::Cascade)) and the d/q current loop ([`CurrentLoop`](crate::CurrentLoop)).
///
/// # The law (paper §5, Fig. 6; SPEC §2)
///
/// `i_q* = K_P e + K_I ∫e dt + K_D ė`, with `e = θ_d − θ`, paper gains `K_P = 200 A/rad`,
/// `K_I = 10 A/(rad·s)`, `K_D = 10 A·s/rad`.
///
/// # Discretisation (sample period `T_s`)
///
/// * Integral, rectangle rule including the current sample (backward Euler):
///   `I_k = I_{k−1} + K_I T_s e_k`.
/// * Derivative through a first-order filter `D(s) = K_D s / (T_f s + 1)`, discretised by
///   backward Euler (`s → (1 − z⁻¹)/T_s`):
///   `d_k = a d_{k−1} + b (x_k − x_{k−1})`, `a = T_f/(T_f + T_s)`, `b = K_D/(T_f + T_s)`.
///   Backward Euler is used rather than Tustin because Tustin's pole `(2T_f − T_s)/(2T_f + T_s)`
///   is negative for `T_f < T_s/2` (the filtered derivative rings at Nyquist, and is marginal
///   at `T_f = 0`), while backward Euler's pole `a ∈ [0, 1)` never rings and `T_f = 0` is the
///   plain backward difference `K_D (x_k − x_{k−1})/T_s`. On the first sample after
///   construction or `reset()` the history is primed with `x_{k−1} = x_k`, so `d = 0` (no kick
///   from the initial error).
/// * What is differentiated ([`DerivativeOn`]): the error `x = e`; or **derivative on
///   measurement** `x = −θ` (the standard trick against *derivative kick*: a step in `θ_d`
///   makes `ė` a Dirac impulse, while `−θ` is continuous; for a piecewise-constant reference
///   the two agree between steps because `θ̇_d = 0` there); or the rate `θ̇_d − ω` built from
///   the reference's analytic derivative and the measured/estimated speed (no differencing,
///   the same `ė` the sliding-mode controllers use), low-pass filtered by `1/(T_f s + 1)`:
///   `d_k = a d_{k−1} + K_D T_s/(T_f + T_s) · (θ̇_d − ω)_k`.
///
/// # Anti-windup: clamping (conditional integration)
///
/// Åström & Hägglund, *Advanced PID Control* (ISA, 2006), §3.5 "integrator windup",
/// "conditional integration"; Visioli, *Practical PID Control* (Springer, 2006), ch. 3.
/// With the candidate integrator `I' = I_{k−1} + K_I T_s e_k` and the total unlimited output
/// `u' = p + I' + v` (`v` = the D part, or a feed-forward term for the current loop):
/// if `u' > hi` and `e_k > 0`, or `u' < lo` and `e_k < 0`, integration stops (`I_k = I_{k−1}`),
/// otherwise `I_k = I'`; in both cases `I_k` is then clamped into `[lo, hi]`, so the
/// integrator can never hold more than the limit and recovery from saturation starts at once.
/// Disabled (`anti_windup = false`) the integrator is the plain sum, for comparison.
///
/// # Acceleration feed-forward and deadband (options, off by default)
///
/// * `accel_feedforward = { j, kt }` adds `i_ff = (Ĵ/K̂_t) θ̈_d` ([`AccelFeedforward`]) to the
///   output, as an offset of the PI step (so anti-windup sees the total):
///   `i_q* = K_P e + I + D + i_ff`.
/// * `deadband = δ` (rad): the P and I parts use `e_δ = 0` for `|e| ≤ δ`, `e_δ = e`
///   otherwise (the D part is unchanged: it only damps). Inside the band the integrator
///   **holds** its value rather than bleeding to 0: at rest the integrator carries the torque
///   that balances the load (T_L, gravity), and bleeding it would let the load push the
///   rotor out of the band and start the hunting again; with stiction (Karnopp friction)
///   the held torque is below break-away and the rotor stays put. Without the deadband a
///   PI(D) loop with stiction hunts: the integrator winds until the rotor breaks away, the
///   rotor jumps past the set-point and sticks, and the integrator winds back
///   (Armstrong-Hélouvry et al. 1994, §5 "hunting"; Olsson & Åström 2001).
#[derive(Clone, Copy, Debug)]
pub struct Pid<T> {
    cfg: PidConfig<T>,
    /// `Ĵ/K̂_t` of the feed-forward (0 when off), A·s²/rad.
    ff: T,
    /// `a = T_f/(T_f + T_s)`.
    a: T,
    /// `b = K_D/(T_f + T_s)` (differencing modes).
    b: T,
    /// `K_D T_s/(T_f + T_s)` (rate mode).
    b_rate: T,
    pi: Pi<T>,
    state: PidState<T>,
    tele: Telemetry<T>,
}

impl<T: Real> Pid<T> {
    /// Validates `cfg` with sample period `ts` (s). Errors name the field (`kp`, `ki`, `kd`,
    /// `tf`, `limit.max`, `bounds.*`, `accel_feedforward.*`, `deadband`, `ts`).
    pub fn new(cfg: PidConfig<T>, ts: T) -> Result<Self, ConfigError> {
        check::non_negative("kp", cfg.kp)?;
        check::non_negative("ki", cfg.ki)?;
        check::non_negative("kd", cfg.kd)?;
        check::non_negative("tf", cfg.tf)?;
        cfg.limit.validate()?;
        cfg.bounds.validate()?;
        let ff = AccelFeedforward::gain_of(cfg.accel_feedforward)?;
        check::non_negative("deadband", cfg.deadband)?;
        let ts = check::sample_period(ts)?;
        let den = cfg.tf + ts;
        Ok(Self {
            cfg,
            ff,
            a: cfg.tf / den,
            b: cfg.kd / den,
            b_rate: cfg.kd * ts / den,
            pi: Pi::from_valid(PiGains { kp: cfg.kp, ki: cfg.ki }, ts, cfg.anti_windup),
            state: PidState::default(),
            tele: Telemetry::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PidConfig<T> {
        &self.cfg
    }

    /// Integrator value `I`, A.
    pub fn integral(&self) -> T {
        self.pi.integral()
    }
}

impl<T: Real> PositionController<T> for Pid<T> {
    fn update(&mut self, r: &Reference<T>, m: &Measurement<T>) -> Command<T> {
        let fault = self.cfg.bounds.check(r, m);
        if !fault.is_none() {
            return Command::safe(fault);
        }
        let e = r.theta - m.theta;
        let (x, d) = match self.cfg.derivative_on {
            DerivativeOn::Rate => {
                let rate = r.omega - m.omega;
                (rate, self.a * self.state.d_prev + self.b_rate * rate)
            }
            mode => {
                let x = if mode == DerivativeOn::Error { e } else { -m.theta };
                let x_prev = if self.state.primed { self.state.x_prev } else { x };
                (x, self.a * self.state.d_prev + self.b * (x - x_prev))
            }
        };
        let max = self.cfg.limit.max;
        let ff = self.ff * r.alpha;
        let step = self.pi.propose(deadband(e, self.cfg.deadband), d + ff, -max, max);
        if !(step.u.is_finite() && d.is_finite() && step.i.is_finite()) {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        let mut cmd = self.cfg.limit.apply(step.u);
        if !cmd.fault.is_none() {
            return cmd;
        }
        cmd.saturated |= step.clamped;
        self.pi.commit(&step);
        self.state = PidState { x_prev: x, d_prev: d, primed: true };
        self.tele =
            Telemetry { p: Some(step.p), i: Some(step.i), d: Some(d), ..Telemetry::default() };
        cmd
    }

    fn reset(&mut self) {
        self.pi.reset();
        self.state = PidState::default();
        self.tele = Telemetry::default();
    }

    fn telemetry(&self) -> Telemetry<T> {
        self.tele
    }
}

impl<T: Real> Stateful for Pi<T> {
    /// The integral.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        state::real(v, "integral", &mut self.integral);
    }
}

impl<T: Real> Stateful for Pid<T> {
    /// The PI integral, the derivative filter's previous input and output, and telemetry.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        self.pi.visit_state(v);
        state::real(v, "x_prev", &mut self.state.x_prev);
        state::real(v, "d_prev", &mut self.state.d_prev);
        v.flag("primed", &mut self.state.primed);
        self.tele.visit_state(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn meas(theta: f64) -> Measurement<f64> {
        Measurement::new(theta, 0.0)
    }

    fn cfg(kp: f64, ki: f64, kd: f64, tf: f64, on: DerivativeOn) -> PidConfig<f64> {
        PidConfig { kp, ki, kd, tf, derivative_on: on, ..PidConfig::default() }
    }

    #[test]
    fn hand_computed_outputs_unfiltered_and_filtered() {
        // kp = 2, ki = 10, kd = 0.5, Ts = 0.01, reference 1 rad, θ = 0, 0.2, 0.3.
        // Unfiltered: k=1 e=1: p=2, I=0.1, d=0 (primed) -> 2.1
        //             k=2 e=0.8: p=1.6, I=0.18, d=0.5*(-0.2)/0.01=-10 -> -8.22
        let mut c = Pid::new(cfg(2.0, 10.0, 0.5, 0.0, DerivativeOn::Error), 0.01).unwrap();
        let r = Reference::hold(1.0);
        assert!((c.update(&r, &meas(0.0)).iq_ref - 2.1).abs() < 1e-12);
        assert!((c.update(&r, &meas(0.2)).iq_ref - (-8.22)).abs() < 1e-12);
        // Filtered, Tf = 0.01: a = 0.5, b = 0.5/0.02 = 25.
        //   k=2: d = 25*(-0.2) = -5 -> 1.6 + 0.18 - 5 = -3.22
        //   k=3 e=0.7: d = 0.5*(-5) + 25*(-0.1) = -5; I = 0.25; p = 1.4 -> -3.35
        let mut c = Pid::new(cfg(2.0, 10.0, 0.5, 0.01, DerivativeOn::Error), 0.01).unwrap();
        assert!((c.update(&r, &meas(0.0)).iq_ref - 2.1).abs() < 1e-12);
        assert!((c.update(&r, &meas(0.2)).iq_ref - (-3.22)).abs() < 1e-12);
        assert!((c.update(&r, &meas(0.3)).iq_ref - (-3.35)).abs() < 1e-12);
        let t = c.telemetry();
        assert!((t.p.unwrap() - 1.4).abs() < 1e-12);
        assert!((t.i.unwrap() - 0.25).abs() < 1e-12);
        assert!((t.d.unwrap() + 5.0).abs() < 1e-12);
    }

    #[test]
    fn feedforward_adds_j_over_kt_times_alpha_and_deadband_zeroes_p_and_i() {
        // kp = 2, ki = 10, kd = 0, Ts = 0.01, Ĵ/K̂t = 2/0.5 = 4, θ̈_d = 3: ff = 12.
        // e = 1: 2 + 0.1 + 12 = 14.1.
        let ff = Some(AccelFeedforward { j: 2.0, kt: 0.5 });
        let mut c = Pid::new(
            PidConfig { accel_feedforward: ff, ..cfg(2.0, 10.0, 0.0, 0.0, DerivativeOn::Error) },
            0.01,
        )
        .unwrap();
        let r = Reference { theta: 1.0, omega: 0.0, alpha: 3.0 };
        assert!((c.update(&r, &meas(0.0)).iq_ref - 14.1).abs() < 1e-12);
        // The feed-forward counts in the output limit and the anti-windup: limit 13 A,
        // e = 1 > 0, u' = 2 + 0.1 + 12 = 14.1 > 13 -> the integrator stays at 0.
        let lim = OutputLimit::new(13.0).unwrap();
        let mut c = Pid::new(
            PidConfig {
                accel_feedforward: ff,
                limit: lim,
                ..cfg(2.0, 10.0, 0.0, 0.0, DerivativeOn::Error)
            },
            0.01,
        )
        .unwrap();
        let u = c.update(&r, &meas(0.0));
        assert!(u.saturated && u.iq_ref == 13.0);
        assert!((c.integral() - 0.0).abs() < 1e-12, "{}", c.integral());
        // Deadband 0.05 rad: e = 0.04 -> P = I = 0, the integrator holds what it had.
        let mut c = Pid::new(
            PidConfig { deadband: 0.05, ..cfg(2.0, 10.0, 0.0, 0.0, DerivativeOn::Error) },
            0.01,
        )
        .unwrap();
        c.update(&Reference::hold(1.0), &meas(0.0)); // e = 1: I = 0.1
        for _ in 0..10 {
            let u = c.update(&Reference::hold(1.0), &meas(0.96));
            assert!((u.iq_ref - 0.1).abs() < 1e-12, "{}", u.iq_ref);
        }
        assert!((c.integral() - 0.1).abs() < 1e-12);
        // Just outside the band the error is used unchanged: e = 0.06 -> 0.12 + 0.1 + 0.006.
        let u = c.update(&Reference::hold(1.0), &meas(0.94));
        assert!((u.iq_ref - 0.226).abs() < 1e-12, "{}", u.iq_ref);
        let bad = |f: fn(&mut PidConfig<f64>)| {
            let mut c = PidConfig::default();
            f(&mut c);
            Pid::new(c, 1e-4).unwrap_err().field
        };
        assert_eq!(bad(|c| c.deadband = -1e-3), "deadband");
        assert_eq!(bad(|c| c.deadband = f64::NAN), "deadband");
        assert_eq!(
            bad(|c| c.accel_feedforward = Some(AccelFeedforward { j: -1.0, kt: 1.0 })),
            "accel_feedforward.j"
        );
    }

    #[test]
    fn rate_mode_uses_reference_and_measured_speed() {
        // kd = 2, Tf = 0, kp = ki = 0: d = kd (θ̇_d − ω) = 2*(1 − 3) = −4.
        let mut c = Pid::new(cfg(0.0, 0.0, 2.0, 0.0, DerivativeOn::Rate), 1e-3).unwrap();
        let r = Reference { theta: 0.0, omega: 1.0, alpha: 0.0 };
        assert!((c.update(&r, &Measurement::new(0.0, 3.0)).iq_ref + 4.0).abs() < 1e-12);
    }

    #[test]
    fn parts_sum_to_output_when_unsaturated() {
        let mut c = Pid::new(cfg(200.0, 10.0, 10.0, 1e-3, DerivativeOn::Error), 1e-4).unwrap();
        for k in 0..50 {
            let th = 0.01 * k as f64;
            let cmd = c.update(&Reference::hold(1.0), &meas(th));
            let t = c.telemetry();
            assert!(!cmd.saturated);
            assert!((t.p.unwrap() + t.i.unwrap() + t.d.unwrap() - cmd.iq_ref).abs() < 1e-9);
        }
    }

    #[test]
    fn derivative_on_measurement_has_no_kick_on_a_reference_step() {
        let ts = 1e-3;
        for (on, expect_kick) in [(DerivativeOn::Error, true), (DerivativeOn::Measurement, false)] {
            let mut c = Pid::new(cfg(0.0, 0.0, 1.0, 0.0, on), ts).unwrap();
            c.update(&Reference::hold(0.0), &meas(0.5));
            // reference steps 0 -> 2 rad while θ stays at 0.5: ė = 2/ts = 2000 rad/s.
            let cmd = c.update(&Reference::hold(2.0), &meas(0.5));
            if expect_kick {
                assert!((cmd.iq_ref - 2000.0).abs() < 1e-9, "{on:?}: {}", cmd.iq_ref);
            } else {
                assert_eq!(cmd.iq_ref, 0.0, "{on:?}");
            }
        }
    }

    #[test]
    fn anti_windup_bounds_integrator_and_recovers_fast() {
        // Pure I controller, ki = 10, Ts = 0.01, limit 1 A; e = +1 for 1 s (100 samples).
        // Without anti-windup I = 10*0.01*100 = 10 A; then with e = −1, I drops 0.1 A per
        // sample, so the output stays saturated until I < 1: 90 samples.
        // With clamping, I ≤ 1 A and the output leaves saturation on the first sample.
        let mk = |aw| {
            Pid::new(
                PidConfig {
                    anti_windup: aw,
                    limit: OutputLimit::new(1.0).unwrap(),
                    ..cfg(0.0, 10.0, 0.0, 0.0, DerivativeOn::Error)
                },
                0.01,
            )
            .unwrap()
        };
        for aw in [true, false] {
            let mut c = mk(aw);
            // I reaches the 1 A limit after 10 samples; the remaining 90 are saturated.
            let n =
                (0..100).filter(|_| c.update(&Reference::hold(1.0), &meas(0.0)).saturated).count();
            assert!((90..=91).contains(&n), "{n}");
            if aw {
                assert!(c.integral() <= 1.0 + 1e-12);
            } else {
                assert!((c.integral() - 10.0).abs() < 1e-9);
            }
            let mut n_sat = 0;
            for _ in 0..200 {
                let cmd = c.update(&Reference::hold(-1.0), &meas(0.0));
                if cmd.iq_ref >= 1.0 {
                    n_sat += 1;
                } else {
                    break;
                }
            }
            if aw {
                assert_eq!(n_sat, 0);
            } else {
                assert!((89..=90).contains(&n_sat), "{n_sat}");
            }
        }
    }

    /// A PI block with `kp`, `ki·ts = 1` and its integrator preset to `i0`.
    fn pi_at(kp: f64, i0: f64, anti_windup: bool) -> Pi<f64> {
        let mut pi = Pi::new(PiGains { kp, ki: 100.0 }, 0.01, anti_windup).unwrap();
        pi.commit(&PiStep { p: 0.0, i: i0, u: 0.0, clamped: false });
        assert_eq!(pi.integral(), i0);
        pi
    }

    #[test]
    fn conditional_integration_holds_only_when_winding_further_into_a_limit() {
        // kp = 10, ki·ts = 1, limits ±5 of the total output; I' = I + e (module docs).
        let (lo, hi) = (-5.0, 5.0);
        // Upper limit, e > 0: u' = 10·0.5 + (1 + 0.5) = 6.5 > 5 → hold I = 1 (P+I: the clamp
        // of I into [−5, 5] alone would have kept 1.5, so only the rule gives 1).
        let s = pi_at(10.0, 1.0, true).propose(0.5, 0.0, lo, hi);
        assert_eq!((s.p, s.i, s.u, s.clamped), (5.0, 1.0, 6.0, true));
        // Lower limit, e < 0: u' = −5 + (−1 − 0.5) = −6.5 < −5 → hold I = −1.
        let s = pi_at(10.0, -1.0, true).propose(-0.5, 0.0, lo, hi);
        assert_eq!((s.p, s.i, s.u, s.clamped), (-5.0, -1.0, -6.0, true));
        // Beyond the upper limit but e < 0 (an offset of 10 holds u' up): integrating
        // leads out of saturation, so it must go on: I = 1 − 0.25, u = −2.5 + 0.75 + 10.
        let s = pi_at(10.0, 1.0, true).propose(-0.25, 10.0, lo, hi);
        assert_eq!((s.p, s.i, s.u, s.clamped), (-2.5, 0.75, 8.25, false));
        // Beyond the lower limit but e > 0: integrate, I = −1 + 0.25.
        let s = pi_at(10.0, -1.0, true).propose(0.25, -10.0, lo, hi);
        assert_eq!((s.p, s.i, s.u, s.clamped), (2.5, -0.75, -8.25, false));
        // e = 0 beyond a limit: nothing to hold (I' = I), not reported as anti-windup.
        for off in [10.0, -10.0] {
            let s = pi_at(10.0, 1.0, true).propose(0.0, off, lo, hi);
            assert_eq!((s.i, s.clamped), (1.0, false), "offset {off}");
        }
        // The rule is strict: u' exactly at a limit still integrates. kp = 8, e = ±0.5,
        // I = 0: u' = ±(4 + 0.5) = ±4.5 = the limit.
        let s = pi_at(8.0, 0.0, true).propose(0.5, 0.0, -4.5, 4.5);
        assert_eq!((s.i, s.u, s.clamped), (0.5, 4.5, false));
        let s = pi_at(8.0, 0.0, true).propose(-0.5, 0.0, -4.5, 4.5);
        assert_eq!((s.i, s.u, s.clamped), (-0.5, -4.5, false));
        // Inside the limits both signs integrate.
        let s = pi_at(10.0, 1.0, true).propose(0.25, 0.0, lo, hi);
        assert_eq!((s.i, s.u, s.clamped), (1.25, 3.75, false));
        let s = pi_at(10.0, -1.0, true).propose(-0.25, 0.0, lo, hi);
        assert_eq!((s.i, s.u, s.clamped), (-1.25, -3.75, false));
        // The integrator itself is clamped into [lo, hi] even when u' is inside: I = 4,
        // e = 2, offset −10: u' = 0 + 6 − 10 = −4, I' = 6 → 5, reported.
        let s = pi_at(0.0, 4.0, true).propose(2.0, -10.0, lo, hi);
        assert_eq!((s.i, s.u, s.clamped), (5.0, -5.0, true));
        let s = pi_at(0.0, -4.0, true).propose(-2.0, 10.0, lo, hi);
        assert_eq!((s.i, s.u, s.clamped), (-5.0, 5.0, true));
        // Without anti-windup: the plain sum, never reported.
        let s = pi_at(10.0, 1.0, false).propose(0.5, 0.0, lo, hi);
        assert_eq!((s.i, s.u, s.clamped), (1.5, 6.5, false));
        // commit keeps the proposal; reset clears it.
        let mut pi = pi_at(10.0, 1.0, true);
        let s = pi.propose(0.25, 0.0, lo, hi);
        pi.commit(&s);
        assert_eq!(pi.integral(), 1.25);
        pi.reset();
        assert_eq!(pi.integral(), 0.0);
        assert_eq!(pi.gains(), PiGains { kp: 10.0, ki: 100.0 });
    }

    #[test]
    fn pid_saturated_at_either_limit_holds_its_integrator_and_reports_it() {
        // P+I through Pid: kp = 10, ki = 100, Ts = 0.01 (ki·Ts = 1), limit 2 A.
        for sign in [1.0, -1.0] {
            let mut c = Pid::new(
                PidConfig {
                    limit: OutputLimit::new(2.0).unwrap(),
                    ..cfg(10.0, 100.0, 0.0, 0.0, DerivativeOn::Error)
                },
                0.01,
            )
            .unwrap();
            // e = ±0.5: u' = ±(5 + 0.5) beyond ±2 → held at 0, output clipped to ±2.
            let cmd = c.update(&Reference::hold(0.5 * sign), &meas(0.0));
            assert_eq!((cmd.iq_ref, cmd.saturated), (2.0 * sign, true));
            assert_eq!(c.integral(), 0.0);
            // e = ±0.1: u' = ±(1 + 0.1) inside → integrates to ±0.1.
            let cmd = c.update(&Reference::hold(0.1 * sign), &meas(0.0));
            assert!(!cmd.saturated);
            assert!((cmd.iq_ref - 1.1 * sign).abs() < 1e-12);
            assert!((c.integral() - 0.1 * sign).abs() < 1e-15);
        }
    }

    #[test]
    fn rate_mode_filter_remembers_its_last_output() {
        // kd = 2, Tf = Ts = 0.01: a = 0.5, K_D·Ts/(Tf + Ts) = 1; kp = ki = 0 so u = d.
        // θ̇_d − ω = −2, −2, 0: d = −2, 0.5·(−2) − 2 = −3, 0.5·(−3) + 0 = −1.5.
        let mut c = Pid::new(cfg(0.0, 0.0, 2.0, 0.01, DerivativeOn::Rate), 0.01).unwrap();
        let r = Reference { theta: 0.0, omega: 1.0, alpha: 0.0 };
        for (w, d) in [(3.0, -2.0), (3.0, -3.0), (1.0, -1.5)] {
            let u = c.update(&r, &Measurement::new(0.0, w)).iq_ref;
            assert!((u - d).abs() < 1e-12, "{u} vs {d}");
            assert!((c.telemetry().d.unwrap() - d).abs() < 1e-12);
        }
        c.reset();
        assert_eq!(c.telemetry(), Telemetry::default());
        let u = c.update(&r, &Measurement::new(0.0, 1.0)).iq_ref;
        assert_eq!(u, 0.0); // the memory is cleared by reset
    }

    #[test]
    fn overflowing_gains_in_f32_give_the_safe_output_and_a_finite_next_sample() {
        // kp = 3e38 (finite in f32) times e = 10 overflows to +∞: with a 5 A limit the
        // clipped command would be full torque; it must be the safe output instead.
        let lim = OutputLimit::new(5.0_f32).unwrap();
        let mut c = Pid::new(
            PidConfig::<f32> { kp: 3e38, ki: 0.0, kd: 0.0, limit: lim, ..PidConfig::default() },
            1e-3,
        )
        .unwrap();
        let cmd = c.update(&Reference::hold(10.0), &Measurement::new(0.0, 0.0));
        assert_eq!(cmd, Command::safe(Fault::NON_FINITE_STATE));
        assert_eq!(c.telemetry(), Telemetry::default()); // nothing committed
                                                         // A small error next: p = 3e38·1e-38 = 3 A, finite and within the limit.
        let cmd = c.update(&Reference::hold(1e-38), &Measurement::new(0.0, 0.0));
        assert!(cmd.fault.is_none() && (cmd.iq_ref - 3.0).abs() < 1e-5, "{cmd:?}");

        // kd = 1e33 at Ts = 1 ms: b = 1e36, a 1000 rad move in one sample gives d = −∞.
        let mut c = Pid::new(
            PidConfig::<f32> { kp: 1.0, ki: 10.0, kd: 1e33, limit: lim, ..PidConfig::default() },
            1e-3,
        )
        .unwrap();
        let r = Reference::hold(0.0);
        assert!(c.update(&r, &Measurement::new(0.0, 0.0)).fault.is_none());
        let cmd = c.update(&r, &Measurement::new(1000.0, 0.0));
        assert_eq!(cmd, Command::safe(Fault::NON_FINITE_STATE));
        assert_eq!(c.integral(), 0.0); // held
                                       // Back at θ = 0: no motion since the last committed sample, d = 0, e = 0.
        let cmd = c.update(&r, &Measurement::new(0.0, 0.0));
        assert_eq!(cmd, Command { iq_ref: 0.0, saturated: false, fault: Fault::NONE });

        // ki·Ts·e overflows the integrator alone (p finite, d = 0).
        let mut c = Pid::new(
            PidConfig::<f32> {
                kp: 0.0,
                ki: 3e38,
                kd: 0.0,
                limit: lim,
                anti_windup: false,
                ..PidConfig::default()
            },
            1.0,
        )
        .unwrap();
        assert_eq!(
            c.update(&Reference::hold(10.0), &Measurement::new(0.0, 0.0)),
            Command::safe(Fault::NON_FINITE_STATE)
        );
        assert_eq!(c.integral(), 0.0);
    }

    #[test]
    fn bad_inputs_give_safe_output_and_keep_state() {
        let mut c = Pid::new(PidConfig::<f64>::default(), 1e-4).unwrap();
        c.update(&Reference::hold(1.0), &meas(0.0));
        c.update(&Reference::hold(1.0), &meas(0.1));
        let before = (c.integral(), c.state);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e30] {
            let rs = [
                Reference { theta: bad, ..Reference::hold(1.0) },
                Reference { omega: bad, ..Reference::hold(1.0) },
                Reference { alpha: bad, ..Reference::hold(1.0) },
            ];
            for r in rs {
                let cmd = c.update(&r, &meas(0.1));
                assert_eq!(cmd.iq_ref, 0.0);
                assert!(!cmd.fault.is_none());
            }
            let ms = [
                Measurement::new(bad, 0.0),
                Measurement::new(0.0, bad),
                Measurement { currents: Some(crate::Dq { d: bad, q: 0.0 }), ..meas(0.0) },
                Measurement { currents: Some(crate::Dq { d: 0.0, q: bad }), ..meas(0.0) },
            ];
            for m in ms {
                let cmd = c.update(&Reference::hold(1.0), &m);
                assert_eq!(cmd.iq_ref, 0.0);
                assert!(!cmd.fault.is_none());
            }
        }
        assert_eq!((c.integral(), c.state), before);
    }

    #[test]
    fn config_errors_name_the_field_and_reset_keeps_config() {
        let bad = |f: fn(&mut PidConfig<f64>)| {
            let mut c = PidConfig::default();
            f(&mut c);
            Pid::new(c, 1e-4).unwrap_err().field
        };
        assert_eq!(bad(|c| c.kp = -1.0), "kp");
        assert_eq!(bad(|c| c.ki = f64::NAN), "ki");
        assert_eq!(bad(|c| c.kd = -1.0), "kd");
        assert_eq!(bad(|c| c.tf = -1.0), "tf");
        assert_eq!(bad(|c| c.limit.max = 0.0), "limit.max");
        assert_eq!(bad(|c| c.bounds.speed = f64::INFINITY), "bounds.speed");
        assert_eq!(Pid::new(PidConfig::<f64>::default(), 0.0).unwrap_err().field, "ts");
        let mut c = Pid::new(PidConfig::<f32>::default(), 1e-4).unwrap();
        c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
        c.reset();
        assert_eq!(c.integral(), 0.0);
        assert_eq!(c.config(), &PidConfig::default());
        assert_eq!(c.config().kp, 200.0);
    }

    #[test]
    fn f32_and_f64_agree() {
        let mut a = Pid::new(PidConfig::<f32> { tf: 1e-3, ..PidConfig::default() }, 1e-4).unwrap();
        let mut b = Pid::new(PidConfig::<f64> { tf: 1e-3, ..PidConfig::default() }, 1e-4).unwrap();
        for k in 0..100 {
            let th = (k as f64 * 0.01).sin();
            let ua =
                a.update(&Reference::hold(1.0), &Measurement::new(th as f32, 0.0)).iq_ref as f64;
            let ub = b.update(&Reference::hold(1.0), &Measurement::new(th, 0.0)).iq_ref;
            assert!((ua - ub).abs() <= 1e-4 * (1.0 + ub.abs()), "{ua} {ub}");
        }
    }

    proptest! {
        #[test]
        fn any_finite_input_gives_finite_limited_output(
            seq in proptest::collection::vec((-1e7f64..1e7, -1e6f64..1e6, -1e6f64..1e6, -1e9f64..1e9), 1..20),
            max in 0.1f64..100.0,
            on in 0usize..3,
        ) {
            let on = [DerivativeOn::Error, DerivativeOn::Measurement, DerivativeOn::Rate][on % 3];
            let mut c = Pid::new(PidConfig::<f32> { derivative_on: on, tf: 1e-4, limit: OutputLimit::new(max as f32).unwrap(), ..PidConfig::default() }, 1e-4).unwrap();
            for (th_d, th, w, a) in seq {
                let r = Reference { theta: th_d as f32, omega: w as f32, alpha: a as f32 };
                let cmd = c.update(&r, &Measurement::new(th as f32, w as f32));
                prop_assert!(cmd.iq_ref.is_finite());
                prop_assert!(cmd.iq_ref.abs() <= max as f32);
            }
        }
    }
}
