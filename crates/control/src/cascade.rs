use crate::error::check;
use crate::model::deadband;
use crate::pid::{Pi, PiGains};
use crate::state::{self, StateVisitor, Stateful};
use crate::{
    clamp_or, AccelFeedforward, Command, ConfigError, Fault, InputBounds, Measurement, OutputLimit,
    PositionController, Real, Reference, Telemetry,
};

/// Configuration of [`Cascade`]. `Default` gives the paper's Fig. 3 gains.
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
pub struct CascadeConfig<T> {
    /// Position gain `K_pθ`, (rad/s)/rad = s⁻¹, `≥ 0` (paper: 10).
    pub kp_pos: T,
    /// Speed-loop proportional gain `K_pω`, A/(rad/s), `≥ 0` (paper: 5).
    pub kp_speed: T,
    /// Speed-loop integral gain `K_iω`, A/rad, `≥ 0` (paper: 50).
    pub ki_speed: T,
    /// Add the reference speed `θ̇_d` to `ω*` (default `false`, as in the paper).
    pub speed_feedforward: bool,
    /// Limit on |ω*|, rad/s, `> 0`, `∞` allowed (default `∞`).
    pub speed_limit: T,
    /// Conditional-integration anti-windup on the speed integrator (default `true`).
    pub anti_windup: bool,
    /// Output limit |i_q*| ≤ `limit.max`, A (default unlimited).
    pub limit: OutputLimit<T>,
    /// Input sanity bounds.
    pub bounds: InputBounds<T>,
    /// Acceleration feed-forward `(Ĵ/K̂_t) θ̈_d` added to i_q* (default `None`: off, as in
    /// the paper). See [`AccelFeedforward`].
    pub accel_feedforward: Option<AccelFeedforward<T>>,
    /// Position deadband against hunting, rad (`≥ 0`, default 0 = off): a position error
    /// `|e| ≤ deadband` is taken as 0 in `ω*` (see [`Cascade`]).
    pub deadband: T,
}

impl<T: Real> Default for CascadeConfig<T> {
    fn default() -> Self {
        Self {
            kp_pos: T::lit(10.0),
            kp_speed: T::lit(5.0),
            ki_speed: T::lit(50.0),
            speed_feedforward: false,
            speed_limit: T::infinity(),
            anti_windup: true,
            limit: OutputLimit::unlimited(),
            bounds: InputBounds::default(),
            accel_feedforward: None,
            deadband: T::zero(),
        }
    }
}

/// P-position / PI-speed cascade controller (paper Fig. 3 baseline).
///
/// # Design notes
///
/// P-position / PI-speed cascade, the paper's Fig. 3 baseline (§5, SPEC §2).
///
/// ```text
/// ω*  = K_pθ e  (+ θ̇_d if speed_feedforward)      e = θ_d − θ, clamped to ±speed_limit
/// i_q* = K_pω (ω* − ω) + K_iω ∫(ω* − ω) dt
/// ```
///
/// Paper gains: `K_pθ = 10 s⁻¹`, `K_pω = 5 A·s/rad`, `K_iω = 50 A/rad`. The speed PI is the
/// shared [`Pi`] block (rectangle-rule integral `I_k = I_{k−1} + K_iω T_s (ω* − ω)_k`,
/// conditional-integration anti-windup against the output limit; see [`Pi`]).
/// The speed feed-forward `θ̇_d` (velocity feed-forward from the reference's analytic
/// derivative) is off in the paper's configuration.
///
/// Options (off by default): `accel_feedforward` adds `(Ĵ/K̂_t) θ̈_d` to i_q* (as the PI
/// block's offset, so anti-windup sees the total); `deadband = δ` replaces the position
/// error by 0 for `|e| ≤ δ` in `ω* = K_pθ e_δ (+ θ̇_d)`. At rest in the band `ω* = 0`, the
/// speed error is `−ω = 0` and the speed integrator **holds** the torque it has (the same
/// choice and reasons as [`Pid`](crate::Pid)'s deadband).
#[derive(Clone, Copy, Debug)]
pub struct Cascade<T> {
    cfg: CascadeConfig<T>,
    /// `Ĵ/K̂_t` of the feed-forward (0 when off), A·s²/rad.
    ff: T,
    speed_pi: Pi<T>,
    omega_ref: T,
    tele: Telemetry<T>,
}

impl<T: Real> Cascade<T> {
    /// Validates `cfg` with sample period `ts` (s); errors name the field (`kp_pos`,
    /// `kp_speed`, `ki_speed`, `speed_limit`, `limit.max`, `bounds.*`,
    /// `accel_feedforward.*`, `deadband`, `ts`).
    pub fn new(cfg: CascadeConfig<T>, ts: T) -> Result<Self, ConfigError> {
        check::non_negative("kp_pos", cfg.kp_pos)?;
        check::non_negative("kp_speed", cfg.kp_speed)?;
        check::non_negative("ki_speed", cfg.ki_speed)?;
        if cfg.speed_limit.is_nan() || cfg.speed_limit <= T::zero() {
            return Err(ConfigError {
                field: "speed_limit",
                value: cfg.speed_limit.to_f64_lossy(),
                kind: crate::ConfigErrorKind::NotPositive,
            });
        }
        cfg.limit.validate()?;
        cfg.bounds.validate()?;
        let ff = AccelFeedforward::gain_of(cfg.accel_feedforward)?;
        check::non_negative("deadband", cfg.deadband)?;
        let ts = check::sample_period(ts)?;
        Ok(Self {
            cfg,
            ff,
            speed_pi: Pi::from_valid(
                PiGains { kp: cfg.kp_speed, ki: cfg.ki_speed },
                ts,
                cfg.anti_windup,
            ),
            omega_ref: T::zero(),
            tele: Telemetry::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CascadeConfig<T> {
        &self.cfg
    }

    /// Speed reference `ω*` of the last good sample, rad/s.
    pub fn omega_ref(&self) -> T {
        self.omega_ref
    }

    /// Speed integrator, A.
    pub fn integral(&self) -> T {
        self.speed_pi.integral()
    }
}

impl<T: Real> PositionController<T> for Cascade<T> {
    #[inline(always)]
    fn update(&mut self, r: &Reference<T>, m: &Measurement<T>) -> Command<T> {
        let fault = self.cfg.bounds.check(r, m);
        if !fault.is_none() {
            return Command::safe(fault);
        }
        let e = deadband(r.theta - m.theta, self.cfg.deadband);
        let ff = if self.cfg.speed_feedforward { r.omega } else { T::zero() };
        let w_lim = self.cfg.speed_limit;
        let omega_ref = clamp_or(self.cfg.kp_pos * e + ff, -w_lim, w_lim, T::zero());
        let max = self.cfg.limit.max;
        let i_ff = self.ff * r.alpha;
        let step = self.speed_pi.propose(omega_ref - m.omega, i_ff, -max, max);
        if !(step.u.is_finite() && step.i.is_finite()) {
            return Command::safe(Fault::NON_FINITE_STATE);
        }
        let mut cmd = self.cfg.limit.apply(step.u);
        if !cmd.fault.is_none() {
            return cmd;
        }
        cmd.saturated |= step.clamped;
        self.speed_pi.commit(&step);
        self.omega_ref = omega_ref;
        self.tele = Telemetry { p: Some(step.p), i: Some(step.i), ..Telemetry::default() };
        cmd
    }

    fn reset(&mut self) {
        self.speed_pi.reset();
        self.omega_ref = T::zero();
        self.tele = Telemetry::default();
    }

    fn telemetry(&self) -> Telemetry<T> {
        self.tele
    }
}

impl<T: Real> Stateful for Cascade<T> {
    /// The speed PI's integral, the last ω*, and telemetry.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        self.speed_pi.visit_state(v);
        state::real(v, "omega_ref", &mut self.omega_ref);
        self.tele.visit_state(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hand_computed_outputs() {
        // Paper gains, Ts = 1e-3. θ_d = 1, θ = 0.5, ω = 2:
        // ω* = 10*0.5 = 5; e_ω = 3; p = 15; I = 50*1e-3*3 = 0.15 -> 15.15.
        // Next: θ = 0.6, ω = 1: ω* = 4, e_ω = 3: p = 15, I = 0.3 -> 15.3.
        let mut c = Cascade::new(CascadeConfig::<f64>::default(), 1e-3).unwrap();
        let r = Reference::hold(1.0);
        let u = c.update(&r, &Measurement::new(0.5, 2.0));
        assert!((u.iq_ref - 15.15).abs() < 1e-12);
        assert!((c.omega_ref() - 5.0).abs() < 1e-12);
        let u = c.update(&r, &Measurement::new(0.6, 1.0));
        assert!((u.iq_ref - 15.3).abs() < 1e-12);
        let t = c.telemetry();
        assert!((t.p.unwrap() + t.i.unwrap() - u.iq_ref).abs() < 1e-12);
        assert_eq!(t.d, None);
    }

    #[test]
    fn feedforward_and_speed_limit() {
        // θ_d = 1, θ̇_d = 2, θ = 0, ω = 0, kp_pos = 10: ω* = 10 + 2 = 12, limited to 8.
        let cfg = CascadeConfig {
            speed_feedforward: true,
            speed_limit: 8.0,
            ki_speed: 0.0,
            ..CascadeConfig::<f64>::default()
        };
        let mut c = Cascade::new(cfg, 1e-3).unwrap();
        let u = c
            .update(&Reference { theta: 1.0, omega: 2.0, alpha: 0.0 }, &Measurement::new(0.0, 0.0));
        assert_eq!(c.omega_ref(), 8.0);
        assert!((u.iq_ref - 40.0).abs() < 1e-12);
        let cfg = CascadeConfig {
            speed_feedforward: true,
            ki_speed: 0.0,
            ..CascadeConfig::<f64>::default()
        };
        let mut c = Cascade::new(cfg, 1e-3).unwrap();
        c.update(&Reference { theta: 1.0, omega: 2.0, alpha: 0.0 }, &Measurement::new(0.0, 0.0));
        assert_eq!(c.omega_ref(), 12.0);
    }

    #[test]
    fn accel_feedforward_and_deadband() {
        // Paper gains, Ts = 1e-3, Ĵ/K̂t = 1.32e-3/0.6732, θ̈_d = 510 -> i_ff = 1 A.
        // θ_d = 1, θ = 0.5, ω = 2: 15.15 (see above) + 1.
        let ff = Some(AccelFeedforward { j: 1.32e-3, kt: 0.6732 });
        let cfg = CascadeConfig { accel_feedforward: ff, ..CascadeConfig::<f64>::default() };
        let mut c = Cascade::new(cfg, 1e-3).unwrap();
        let r = Reference { theta: 1.0, omega: 0.0, alpha: 0.6732 / 1.32e-3 };
        assert!((c.update(&r, &Measurement::new(0.5, 2.0)).iq_ref - 16.15).abs() < 1e-9);
        // Deadband 0.1 rad, e = 0.05 at rest: ω* = 0, e_ω = 0, the integrator holds.
        let cfg = CascadeConfig { deadband: 0.1, ..CascadeConfig::<f64>::default() };
        let mut c = Cascade::new(cfg, 1e-3).unwrap();
        c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0)); // ω* = 10: I = 0.5
        for _ in 0..5 {
            let u = c.update(&Reference::hold(1.0), &Measurement::new(0.95, 0.0));
            assert_eq!(c.omega_ref(), 0.0);
            assert!((u.iq_ref - 0.5).abs() < 1e-12);
        }
        // Outside the band: e = 0.2 -> ω* = 2 (not shifted by the band).
        c.update(&Reference::hold(1.0), &Measurement::new(0.8, 0.0));
        assert!((c.omega_ref() - 2.0).abs() < 1e-12);
        let e =
            Cascade::new(CascadeConfig { deadband: -0.1, ..CascadeConfig::<f64>::default() }, 1e-3);
        assert_eq!(e.unwrap_err().field, "deadband");
        let bad_ff = Some(AccelFeedforward { j: 1.0, kt: 0.0 });
        let e = Cascade::new(
            CascadeConfig { accel_feedforward: bad_ff, ..CascadeConfig::<f64>::default() },
            1e-3,
        );
        assert_eq!(e.unwrap_err().field, "accel_feedforward.kt");
    }

    #[test]
    fn anti_windup_bounds_the_speed_integrator() {
        // e_ω stays 10 rad/s for 1 s with ki = 50, Ts = 1e-3: without anti-windup
        // I = 50*10*1 = 500 A; with it and a 3 A limit, |I| ≤ 3 A.
        for (aw, expect) in [(true, 3.0), (false, 500.0)] {
            let cfg = CascadeConfig {
                anti_windup: aw,
                limit: OutputLimit::new(3.0).unwrap(),
                kp_speed: 0.0,
                ..CascadeConfig::<f64>::default()
            };
            let mut c = Cascade::new(cfg, 1e-3).unwrap();
            for _ in 0..1000 {
                let u = c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
                assert!(u.iq_ref.abs() <= 3.0);
            }
            assert!((c.integral() - expect).abs() < 1e-6, "{aw}: {}", c.integral());
        }
    }

    #[test]
    fn bad_inputs_and_bad_config() {
        let mut c = Cascade::new(CascadeConfig::<f32>::default(), 1e-4).unwrap();
        c.update(&Reference::hold(1.0), &Measurement::new(0.0, 0.0));
        let i0 = c.integral();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30] {
            for (r, m) in [
                (Reference::hold(bad), Measurement::new(0.0, 0.0)),
                (Reference { omega: bad, ..Reference::hold(0.0) }, Measurement::new(0.0, 0.0)),
                (Reference { alpha: bad, ..Reference::hold(0.0) }, Measurement::new(0.0, 0.0)),
                (Reference::hold(0.0), Measurement::new(bad, 0.0)),
                (Reference::hold(0.0), Measurement::new(0.0, bad)),
                (
                    Reference::hold(0.0),
                    Measurement {
                        currents: Some(crate::Dq { d: 0.0, q: bad }),
                        ..Measurement::new(0.0, 0.0)
                    },
                ),
            ] {
                let u = c.update(&r, &m);
                assert_eq!(u.iq_ref, 0.0);
                assert!(!u.fault.is_none());
            }
        }
        assert_eq!(c.integral(), i0);
        let e = Cascade::new(
            CascadeConfig { speed_limit: 0.0, ..CascadeConfig::<f64>::default() },
            1e-4,
        );
        assert_eq!(e.unwrap_err().field, "speed_limit");
        let e =
            Cascade::new(CascadeConfig { ki_speed: -1.0, ..CascadeConfig::<f64>::default() }, 1e-4);
        assert_eq!(e.unwrap_err().field, "ki_speed");
        assert_eq!(Cascade::new(CascadeConfig::<f64>::default(), 2.0).unwrap_err().field, "ts");
        c.reset();
        assert_eq!(c.integral(), 0.0);
        assert_eq!(c.config().kp_pos, 10.0);
    }

    proptest! {
        #[test]
        fn any_finite_input_gives_finite_limited_output(
            seq in proptest::collection::vec((-1e7f64..1e7, -1e6f64..1e6, -1e6f64..1e6), 1..20),
            max in 0.1f64..100.0,
            ff in any::<bool>(),
        ) {
            let cfg = CascadeConfig::<f32> { speed_feedforward: ff, limit: OutputLimit::new(max as f32).unwrap(), ..CascadeConfig::default() };
            let mut c = Cascade::new(cfg, 1e-4).unwrap();
            for (th_d, th, w) in seq {
                let r = Reference { theta: th_d as f32, omega: w as f32, alpha: 0.0 };
                let cmd = c.update(&r, &Measurement::new(th as f32, -w as f32));
                prop_assert!(cmd.iq_ref.is_finite());
                prop_assert!(cmd.iq_ref.abs() <= max as f32);
            }
        }
    }
}
