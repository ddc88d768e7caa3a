use crate::error::check;
use crate::pid::{Pi, PiGains};
use crate::signals::input_fault;
use crate::state::{StateVisitor, Stateful};
use crate::{ConfigError, ConfigErrorKind, Dq, Fault, InputBounds, Real};

/// `1/√3` (written out: `f64::sqrt` is not available in `no_std`).
const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;
/// `√3/2`.
const SQRT_3_2: f64 = 0.866_025_403_784_438_6;

/// Stationary-frame two-axis quantity (α, β): A or V.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AlphaBeta<T> {
    /// α component (aligned with phase a), A or V.
    pub alpha: T,
    /// β component (90° ahead of α), A or V.
    pub beta: T,
}

/// Three phase quantities (a, b, c): A or V.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Abc<T> {
    /// Phase a, A or V.
    pub a: T,
    /// Phase b, A or V.
    pub b: T,
    /// Phase c, A or V.
    pub c: T,
}

/// Amplitude-invariant Clarke transform (see [`CurrentLoop`]).
#[inline]
pub fn clarke<T: Real>(x: Abc<T>) -> AlphaBeta<T> {
    let two_thirds = T::lit(2.0 / 3.0);
    let half = T::lit(0.5);
    AlphaBeta {
        alpha: two_thirds * (x.a - half * x.b - half * x.c),
        beta: (x.b - x.c) * T::lit(FRAC_1_SQRT_3),
    }
}

/// Inverse amplitude-invariant Clarke transform (zero-sequence component zero).
#[inline]
pub fn inverse_clarke<T: Real>(x: AlphaBeta<T>) -> Abc<T> {
    let half = T::lit(0.5);
    let r3_2 = T::lit(SQRT_3_2);
    Abc { a: x.alpha, b: -half * x.alpha + r3_2 * x.beta, c: -half * x.alpha - r3_2 * x.beta }
}

/// Park transform to the rotor frame at electrical angle `theta_e` (rad).
#[inline]
pub fn park<T: Real>(x: AlphaBeta<T>, theta_e: T) -> Dq<T> {
    let (s, c) = theta_e.sin_cos();
    Dq { d: x.alpha * c + x.beta * s, q: -x.alpha * s + x.beta * c }
}

/// Inverse Park transform from the rotor frame at electrical angle `theta_e` (rad).
#[inline]
pub fn inverse_park<T: Real>(x: Dq<T>, theta_e: T) -> AlphaBeta<T> {
    let (s, c) = theta_e.sin_cos();
    AlphaBeta { alpha: x.d * c - x.q * s, beta: x.d * s + x.q * c }
}

/// PI gains by the bandwidth (IMC) rule: `K_p = ω_c L` (V/A), `K_i = ω_c R` (V/(A·s)), for
/// resistance `r` (Ω), inductance `l` (H) and closed-loop bandwidth `omega_c` (rad/s).
pub fn bandwidth_gains<T: Real>(r: T, l: T, omega_c: T) -> PiGains<T> {
    PiGains { kp: omega_c * l, ki: omega_c * r }
}

/// Configuration of [`CurrentLoop`]. `Default` is the paper's Table 1 motor (P = 2, see
/// SPEC §1) with gains by the bandwidth rule at `ω_c = 2π·1000 rad/s` and an **\[assumed\]**
/// `V_dc = 300 V` (the paper gives no drive data).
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
pub struct CurrentLoopConfig<T> {
    /// Stator resistance R, Ω (> 0). Table 1: 1.47.
    pub r: T,
    /// d-axis inductance L_d, H (> 0). Table 1: 5.33e-3.
    pub ld: T,
    /// q-axis inductance L_q, H (> 0). Table 1: 5.33e-3.
    pub lq: T,
    /// Permanent-magnet flux linkage λ_af, Wb (≥ 0). Table 1: 0.2244.
    pub lambda_af: T,
    /// Pole pairs P (≥ 1); `ω_e = P ω_r` (eq. 5). SPEC §1: 2.
    pub pole_pairs: u16,
    /// DC-link voltage V_dc, V (> 0); the voltage vector is limited to `V_dc/√3`.
    pub v_dc: T,
    /// d-axis PI gains: `kp` V/A, `ki` V/(A·s).
    pub d: PiGains<T>,
    /// q-axis PI gains: `kp` V/A, `ki` V/(A·s).
    pub q: PiGains<T>,
    /// Decoupling feed-forward on (default `true`).
    pub decoupling: bool,
    /// Conditional-integration anti-windup on (default `true`).
    pub anti_windup: bool,
    /// Input sanity bounds: `current` for i*, i (A), `speed` for ω_r (rad/s).
    pub bounds: InputBounds<T>,
}

impl<T: Real> CurrentLoopConfig<T> {
    /// The same motor with both axes tuned by the bandwidth rule at `omega_c` (rad/s):
    /// `d = (ω_c L_d, ω_c R)`, `q = (ω_c L_q, ω_c R)`.
    pub fn with_bandwidth(self, omega_c: T) -> Self {
        Self {
            d: bandwidth_gains(self.r, self.ld, omega_c),
            q: bandwidth_gains(self.r, self.lq, omega_c),
            ..self
        }
    }

    /// Largest voltage-vector magnitude `V_dc/√3`, V.
    pub fn v_max(&self) -> T {
        self.v_dc / T::lit(3.0).sqrt()
    }
}

impl<T: Real> Default for CurrentLoopConfig<T> {
    fn default() -> Self {
        let zero = PiGains { kp: T::zero(), ki: T::zero() };
        Self {
            r: T::lit(1.47),
            ld: T::lit(5.33e-3),
            lq: T::lit(5.33e-3),
            lambda_af: T::lit(0.2244),
            pole_pairs: 2,
            v_dc: T::lit(300.0),
            d: zero,
            q: zero,
            decoupling: true,
            anti_windup: true,
            bounds: InputBounds::default(),
        }
        .with_bandwidth(T::lit(2.0 * core::f64::consts::PI * 1000.0))
    }
}

/// Output of one current-loop sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VoltageCommand<T> {
    /// Rotor-frame voltage command (u_d, u_q), V, with `|u| ≤ V_dc/√3`.
    pub u: Dq<T>,
    /// True when the voltage limit acted (or anti-windup held an integrator).
    pub saturated: bool,
    /// Faults of this sample (empty when healthy); on a fault `u = 0`.
    pub fault: Fault,
}

/// d/q current controller with decoupling feed-forward, anti-windup and the circular
/// voltage limit.
///
/// # Design notes
///
/// Drive building blocks for the realistic drive (SPEC §4): Clarke/Park transforms and the
/// d/q current loop with decoupling feed-forward, anti-windup and the inverter voltage limit.
///
/// # Transforms (amplitude-invariant)
///
/// Krause, Wasynczuk, Sudhoff, *Analysis of Electric Machinery and Drive Systems*, 2nd ed.
/// (IEEE Press/Wiley, 2002), §3.3–3.4, with the 2/3 scaling that keeps the amplitude:
///
/// ```text
/// Clarke:          i_α = (2/3)(i_a − i_b/2 − i_c/2),   i_β = (i_b − i_c)/√3
/// inverse Clarke:  i_a = i_α,  i_b = −i_α/2 + (√3/2) i_β,  i_c = −i_α/2 − (√3/2) i_β
/// Park:            i_d =  i_α cos θ_e + i_β sin θ_e,   i_q = −i_α sin θ_e + i_β cos θ_e
/// inverse Park:    i_α = i_d cos θ_e − i_q sin θ_e,    i_β = i_d sin θ_e + i_q cos θ_e
/// ```
///
/// `θ_e = P θ` is the electrical angle (rad). A balanced set `i_a = I cos θ_e`,
/// `i_b = I cos(θ_e − 2π/3)`, `i_c = I cos(θ_e + 2π/3)` maps to the constant `(i_d, i_q) = (I, 0)`.
///
/// # Current loop
///
/// From the rotor-frame voltage equations (paper eqs. 1–2, with `ψ_d = L_d i_d + λ_af`,
/// `ψ_q = L_q i_q`, eqs. 3–4, and `ω_e = P ω_r`, eq. 5):
///
/// ```text
/// u_d = R i_d + L_d di_d/dt − ω_e L_q i_q        (eq. 2)
/// u_q = R i_q + L_q di_q/dt + ω_e (L_d i_d + λ_af) (eq. 1)
/// ```
///
/// each axis is a PI on its current error plus a decoupling feed-forward that cancels the
/// speed-dependent terms, using the measured currents:
/// `u_d = PI_d(i_d* − i_d) − ω_e L_q i_q`, `u_q = PI_q(i_q* − i_q) + ω_e (L_d i_d + λ_af)`.
/// What remains per axis is the RL load `R + sL`.
///
/// **Gains by the bandwidth rule** ([`bandwidth_gains`]): `K_p = ω_c L`, `K_i = ω_c R`. The PI
/// zero `K_i/K_p = R/L` cancels the RL pole, the open loop becomes `ω_c/s` and the closed
/// loop `1/(1 + s/ω_c)`: first order with time constant `1/ω_c`. This is the internal-model
/// control (IMC) design of L. Harnefors, H.-P. Nee, "Model-based current control of AC
/// machines using the internal model control method", IEEE Trans. Ind. Appl. 34(1), 1998,
/// 133–141 (also known as the pole–zero-cancellation / "technical optimum" tuning).
///
/// **Voltage limit:** the largest voltage vector a two-level inverter with space-vector
/// modulation makes in the linear range has magnitude `V_dc/√3` (Holmes & Lipo, *Pulse Width
/// Modulation for Power Converters*, IEEE Press, 2003, §6.4). The limit is circular with
/// **d-axis priority**: `u_d` is limited to `±V_max` first, then `u_q` to
/// `±√(V_max² − u_d²)`. d priority keeps the flux-axis current (and thus `i_d = 0` or
/// field weakening) under control when the voltage runs out, at the expense of torque; it
/// also tells each axis's integrator its own bound, so the shared [`Pi`] anti-windup
/// (conditional integration against the axis bound) applies unchanged. A final rescale
/// guards against rounding so `|u| ≤ V_max` (to within one rounding of the magnitude).
///
/// **Discretisation:** each PI is the rectangle-rule PI of [`Pi`] at the current-loop
/// period `ts`; validation requires `K_p ts / L < 2` on each axis (beyond this the sampled
/// proportional loop on the RL load is unstable even without computation delay).
///
/// **Fault:** a non-finite or out-of-bounds current, reference or speed gives the zero
/// voltage vector with the fault bit and leaves the integrators untouched. Zero voltage is
/// the average-model equivalent of an active short circuit: torque is bounded but not zero at
/// speed, so a drive should also disable its PWM on a fault.
#[derive(Clone, Copy, Debug)]
pub struct CurrentLoop<T> {
    cfg: CurrentLoopConfig<T>,
    v_max: T,
    pole_pairs: T,
    pi_d: Pi<T>,
    pi_q: Pi<T>,
}

impl<T: Real> CurrentLoop<T> {
    /// Validates `cfg` with the current-loop period `ts` (s). Errors name the field (`r`,
    /// `ld`, `lq`, `lambda_af`, `pole_pairs`, `v_dc`, `d.kp`, `d.ki`, `q.kp`, `q.ki`,
    /// `bounds.*`, `ts`).
    pub fn new(cfg: CurrentLoopConfig<T>, ts: T) -> Result<Self, ConfigError> {
        check::positive("r", cfg.r)?;
        check::positive("ld", cfg.ld)?;
        check::positive("lq", cfg.lq)?;
        check::non_negative("lambda_af", cfg.lambda_af)?;
        if cfg.pole_pairs == 0 {
            return Err(ConfigError {
                field: "pole_pairs",
                value: 0.0,
                kind: ConfigErrorKind::NotPositive,
            });
        }
        check::positive("v_dc", cfg.v_dc)?;
        check::non_negative("d.kp", cfg.d.kp)?;
        check::non_negative("d.ki", cfg.d.ki)?;
        check::non_negative("q.kp", cfg.q.kp)?;
        check::non_negative("q.ki", cfg.q.ki)?;
        cfg.bounds.validate()?;
        let ts = check::sample_period(ts)?;
        let two = T::lit(2.0);
        if cfg.d.kp * ts / cfg.ld >= two {
            return Err(ConfigError {
                field: "d.kp",
                value: cfg.d.kp.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent(
                    "d.kp * ts / ld must be < 2 (sampled current loop unstable)",
                ),
            });
        }
        if cfg.q.kp * ts / cfg.lq >= two {
            return Err(ConfigError {
                field: "q.kp",
                value: cfg.q.kp.to_f64_lossy(),
                kind: ConfigErrorKind::Inconsistent(
                    "q.kp * ts / lq must be < 2 (sampled current loop unstable)",
                ),
            });
        }
        Ok(Self {
            cfg,
            v_max: cfg.v_max(),
            pole_pairs: T::lit(f64::from(cfg.pole_pairs)),
            pi_d: Pi::from_valid(cfg.d, ts, cfg.anti_windup),
            pi_q: Pi::from_valid(cfg.q, ts, cfg.anti_windup),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CurrentLoopConfig<T> {
        &self.cfg
    }

    /// Integrator values (d, q), V.
    pub fn integral(&self) -> Dq<T> {
        Dq { d: self.pi_d.integral(), q: self.pi_q.integral() }
    }

    /// Clears the integrators.
    pub fn reset(&mut self) {
        self.pi_d.reset();
        self.pi_q.reset();
    }

    /// One current-loop sample: reference `i_ref` (A; `i_ref.d = 0` for the paper's FOC),
    /// measured rotor-frame currents `i` (A) and rotor speed `omega_r` (mechanical rad/s).
    /// Straight-line code.
    #[inline]
    pub fn update(&mut self, i_ref: Dq<T>, i: Dq<T>, omega_r: T) -> VoltageCommand<T> {
        let b = &self.cfg.bounds;
        // Fast path (as `InputBounds::check`): the bounds are finite (validated), so
        // `|x| <= bound` is false for NaN, ±∞ and absurd values alike; one branch-free
        // conjunction decides the healthy case, `input_fault` only classifies the fault.
        let healthy = (i_ref.d.abs() <= b.current)
            & (i_ref.q.abs() <= b.current)
            & (i.d.abs() <= b.current)
            & (i.q.abs() <= b.current)
            & (omega_r.abs() <= b.speed);
        if !healthy {
            return inputs_fault(b, i_ref, i, omega_r);
        }
        let w_e = self.pole_pairs * omega_r;
        let (ff_d, ff_q) = if self.cfg.decoupling {
            (-w_e * self.cfg.lq * i.q, w_e * (self.cfg.ld * i.d + self.cfg.lambda_af))
        } else {
            (T::zero(), T::zero())
        };
        let vm = self.v_max;
        let sd = self.pi_d.propose(i_ref.d - i.d, ff_d, -vm, vm);
        let ud = clamp_sym(sd.u, vm);
        let vq = (vm * vm - ud * ud).max(T::zero()).sqrt();
        let sq = self.pi_q.propose(i_ref.q - i.q, ff_q, -vq, vq);
        let uq = clamp_sym(sq.u, vq);
        let (mut ud, mut uq) = (ud, uq);
        let mag2 = ud * ud + uq * uq;
        if mag2 > vm * vm {
            let k = vm / mag2.sqrt();
            ud = ud * k;
            uq = uq * k;
        }
        // `ud` is finite here: `clamp_sym` maps NaN to 0 and clips to the finite `±vm`, and
        // the rescale (only when `vm²` is finite) multiplies it by `k = vm/|u|` ≤ 1 to within
        // a rounding. `uq` may not be (`vq` is ∞ when `vm²` overflows).
        if !(uq.is_finite() && sd.i.is_finite() && sq.i.is_finite()) {
            return VoltageCommand {
                u: Dq::default(),
                saturated: false,
                fault: Fault::NON_FINITE_STATE,
            };
        }
        self.pi_d.commit(&sd);
        self.pi_q.commit(&sq);
        let saturated = sd.clamped || sq.clamped || sd.u.abs() > vm || sq.u.abs() > vq;
        VoltageCommand { u: Dq { d: ud, q: uq }, saturated, fault: Fault::NONE }
    }
}

/// The zero voltage vector with the fault bits of [`CurrentLoop::update`]'s inputs (called
/// only when one is non-finite or out of bounds).
#[cold]
#[inline(never)]
fn inputs_fault<T: Real>(
    b: &InputBounds<T>,
    i_ref: Dq<T>,
    i: Dq<T>,
    omega_r: T,
) -> VoltageCommand<T> {
    let fault = input_fault(i_ref.d, b.current)
        | input_fault(i_ref.q, b.current)
        | input_fault(i.d, b.current)
        | input_fault(i.q, b.current)
        | input_fault(omega_r, b.speed);
    VoltageCommand { u: Dq::default(), saturated: false, fault }
}

/// `x` clamped to `[−m, m]` (`x` finite here; NaN maps to 0).
#[inline]
fn clamp_sym<T: Real>(x: T, m: T) -> T {
    crate::clamp_or(x, -m, m, T::zero())
}

impl<T: Real> Stateful for CurrentLoop<T> {
    /// The d and q PI integrals.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        self.pi_d.visit_state(v);
        self.pi_q.visit_state(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hand_computed_current_loop_step() {
        // R = 1, L = 0.01, ω = 0, gains kp = 10, ki = 1000, Ts = 1e-4, V_dc large.
        // i* = (0, 2), i = 0: q: p = 20, I = 1000·1e-4·2 = 0.2 -> u_q = 20.2; d: 0.
        let cfg = CurrentLoopConfig {
            r: 1.0,
            ld: 0.01,
            lq: 0.01,
            v_dc: 1000.0,
            d: PiGains { kp: 10.0, ki: 1000.0 },
            q: PiGains { kp: 10.0, ki: 1000.0 },
            ..CurrentLoopConfig::<f64>::default()
        };
        let mut c = CurrentLoop::new(cfg, 1e-4).unwrap();
        let v = c.update(Dq { d: 0.0, q: 2.0 }, Dq::default(), 0.0);
        assert!((v.u.q - 20.2).abs() < 1e-12 && v.u.d == 0.0 && !v.saturated);
        // Decoupling at ω_r = 10 rad/s, P = 2 -> ω_e = 20; i = (1, 2), i* = i:
        // u_d = −20·0.01·2 = −0.4 (+ PI part 0); u_q = 20·(0.01·1 + 0.2244) = 4.688.
        let mut c = CurrentLoop::new(cfg, 1e-4).unwrap();
        let v = c.update(Dq { d: 1.0, q: 2.0 }, Dq { d: 1.0, q: 2.0 }, 10.0);
        assert!((v.u.d + 0.4).abs() < 1e-12, "{}", v.u.d);
        assert!((v.u.q - 4.688).abs() < 1e-12, "{}", v.u.q);
    }

    #[test]
    fn d_axis_priority_and_vector_limit() {
        let cfg = CurrentLoopConfig::<f64>::default();
        let vm = 300.0 / 3f64.sqrt();
        let mut c = CurrentLoop::new(cfg, 5e-5).unwrap();
        // Huge d and q demands: d takes the whole vector, q gets nothing.
        let v = c.update(Dq { d: 1e3, q: 1e3 }, Dq::default(), 0.0);
        assert!(v.saturated);
        assert!((v.u.d - vm).abs() < 1e-9 && v.u.q.abs() < 1e-6, "{:?}", v.u);
        // q demand alone: u_q = V_max.
        c.reset();
        let v = c.update(Dq { d: 0.0, q: -1e3 }, Dq::default(), 0.0);
        assert!((v.u.q + vm).abs() < 1e-9 && v.u.d == 0.0);
    }

    #[test]
    fn bad_inputs_give_zero_voltage_and_keep_state() {
        let mut c = CurrentLoop::new(CurrentLoopConfig::<f32>::default(), 5e-5).unwrap();
        c.update(Dq { d: 0.0, q: 1.0 }, Dq::default(), 0.0);
        let before = c.integral();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30] {
            let z = Dq::default();
            for (r, i, w) in [
                (Dq { d: bad, q: 0.0 }, z, 0.0),
                (Dq { d: 0.0, q: bad }, z, 0.0),
                (z, Dq { d: bad, q: 0.0 }, 0.0),
                (z, Dq { d: 0.0, q: bad }, 0.0),
                (z, z, bad),
            ] {
                let v = c.update(r, i, w);
                assert_eq!(v.u, Dq::default());
                assert!(!v.fault.is_none());
            }
        }
        assert_eq!(c.integral(), before);
    }

    #[test]
    fn config_errors_name_the_field() {
        let e = |f: fn(&mut CurrentLoopConfig<f64>)| {
            let mut c = CurrentLoopConfig::default();
            f(&mut c);
            CurrentLoop::new(c, 5e-5).unwrap_err().field
        };
        assert_eq!(e(|c| c.r = 0.0), "r");
        assert_eq!(e(|c| c.lq = f64::NAN), "lq");
        assert_eq!(e(|c| c.pole_pairs = 0), "pole_pairs");
        assert_eq!(e(|c| c.v_dc = -1.0), "v_dc");
        assert_eq!(e(|c| c.q.ki = -1.0), "q.ki");
        assert_eq!(e(|c| c.d.kp = 1e6), "d.kp");
        assert_eq!(e(|c| c.bounds.current = 0.0), "bounds.current");
        assert_eq!(
            CurrentLoop::new(CurrentLoopConfig::<f64>::default(), -1.0).unwrap_err().field,
            "ts"
        );
    }

    proptest! {
        #[test]
        fn any_finite_input_gives_finite_voltage_within_the_circle(
            seq in proptest::collection::vec((-1e5f64..1e5, -1e5f64..1e5, -1e5f64..1e5, -1e5f64..1e5, -1e5f64..1e5), 1..30),
            v_dc in 1.0f64..1000.0,
        ) {
            let cfg = CurrentLoopConfig::<f32> { v_dc: v_dc as f32, ..CurrentLoopConfig::default() };
            let vm = cfg.v_max();
            let mut c = CurrentLoop::new(cfg, 5e-5).unwrap();
            for (a, b, d, q, w) in seq {
                let v = c.update(Dq { d: a as f32, q: b as f32 }, Dq { d: d as f32, q: q as f32 }, w as f32);
                prop_assert!(v.u.d.is_finite() && v.u.q.is_finite());
                prop_assert!((v.u.d * v.u.d + v.u.q * v.u.q).sqrt() <= vm * (1.0 + 1e-6));
            }
        }
    }
}
