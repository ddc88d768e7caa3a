//! The PMSM plant: the true parameters, the state equations (paper eqs. 1–9) and the
//! fixed-step RK4 integrator.
//!
//! Rotor (dq) frame, surface or salient PMSM, all quantities in SI units, θ and ω
//! mechanical:
//!
//! ```text
//! L_q di_q/dt = u_q − R i_q − ω_e (L_d i_d + λ_af)      eqs. 1, 3, 4     ω_e = P ω   (eq. 5)
//! L_d di_d/dt = u_d − R i_d + ω_e L_q i_q               eqs. 2, 3
//! T_e = (3P/2) [λ_af i_q + (L_d − L_q) i_d i_q]          eq. 6
//! J dω/dt = T_e − B ω − T_L − T_f(ω) + T_cog(θ)          eq. 7 (+ friction, eq. 12 / SPEC §1, + cogging)
//! dθ/dt = ω                                              eq. 9
//! ```
//!
//! `T_cog(θ) = Σ_k A_k sin(k N_c θ + φ_k)` is the optional cogging torque ([`CoggingModel`],
//! [`pmsm_control::CoggingHarmonic`]; not in the paper), in both current modes.
//!
//! In the **ideal** current mode (the paper's §5 simulation, eqs. 8, 10, 11) the currents
//! are not states: `i_d = 0`, `i_q = i_q*` and `T_e = K_t i_q` with `K_t = (3P/2) λ_af`.
//!
//! The inverter is an *average-value* model: the applied (u_d, u_q) is the voltage vector
//! the PWM produces on average over a switching period; there is no PWM ripple, dead time
//! or switching loss.

use crate::config::Integrator;
use crate::error::SimError;
use crate::friction::Friction;
use crate::motor::MotorParams;
use pmsm_control::{cogging_torque, CoggingHarmonic, Dq};

/// The plant's cogging torque `T_cog(θ) = Σ_k A_k sin(k N_c θ + φ_k)`, N·m, with
/// `N_c = lcm(slots, 2P)` periods per mechanical revolution (see
/// [`pmsm_control::CoggingHarmonic`] for the model and its sources).
#[derive(Clone, Debug, PartialEq)]
pub struct CoggingModel {
    /// `N_c`, periods per revolution.
    pub n_c: f64,
    /// The harmonics.
    pub harmonics: Vec<CoggingHarmonic<f64>>,
}

impl CoggingModel {
    /// `T_cog(θ)`, N·m, at mechanical angle `theta` (rad).
    #[inline(always)]
    pub fn torque(&self, theta: f64) -> f64 {
        cogging_torque(self.n_c, &self.harmonics, theta)
    }
}

/// The plant's true parameters at the current instant (events change them).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantParams {
    /// Stator resistance R, Ω.
    pub r: f64,
    /// d-axis inductance L_d, H.
    pub ld: f64,
    /// q-axis inductance L_q, H.
    pub lq: f64,
    /// Magnet flux linkage λ_af, Wb.
    pub lambda_af: f64,
    /// Pole pairs P (as a float for the arithmetic).
    pub pole_pairs: f64,
    /// Inertia J, kg·m².
    pub j: f64,
    /// Viscous damping B, N·m·s/rad.
    pub b: f64,
    /// Load torque T_L, N·m (opposes positive ω for T_L > 0).
    pub load_torque: f64,
    /// Friction law T_f(ω).
    pub friction: Friction,
    /// Cogging torque T_cog(θ) (`None`: none, the paper's motor).
    pub cogging: Option<CoggingModel>,
}

impl PlantParams {
    /// True plant parameters from the motor table, a friction law and an initial load.
    pub fn new(motor: &MotorParams, friction: Friction, load_torque: f64) -> Self {
        Self {
            r: motor.r,
            ld: motor.ld,
            lq: motor.lq,
            lambda_af: motor.lambda_af,
            pole_pairs: motor.pole_pairs as f64,
            j: motor.j,
            b: motor.b,
            load_torque,
            friction,
            cogging: None,
        }
    }

    /// Cogging torque at mechanical angle `theta` (rad), N·m (0 without cogging).
    #[inline(always)]
    pub fn cogging_torque(&self, theta: f64) -> f64 {
        match &self.cogging {
            Some(c) => c.torque(theta),
            None => 0.0,
        }
    }

    /// True when the mechanics are linear (no friction law, no cogging): the fast paths.
    #[inline(always)]
    fn is_linear(&self) -> bool {
        matches!(self.friction, Friction::None) && self.cogging.is_none()
    }

    /// K_t = (3P/2) λ_af, N·m/A (eq. 8).
    #[inline(always)]
    pub fn kt(&self) -> f64 {
        1.5 * self.pole_pairs * self.lambda_af
    }

    /// Electromagnetic torque T_e, N·m (eq. 6).
    #[inline(always)]
    pub fn torque(&self, id: f64, iq: f64) -> f64 {
        1.5 * self.pole_pairs * (self.lambda_af * iq + (self.ld - self.lq) * id * iq)
    }

    /// Net torque without friction, `T_e − B ω − T_L`, N·m.
    #[inline(always)]
    pub fn applied_torque(&self, te: f64, omega: f64) -> f64 {
        te - self.b * omega - self.load_torque
    }

    /// dω/dt, rad/s² (eq. 7 with friction), at an angle where the cogging torque is 0:
    /// `(T_a − T_f(ω, T_a)) / J`. [`Self::ideal_rhs`] and [`Self::dq_rhs`] include cogging.
    #[inline(always)]
    pub fn accel(&self, te: f64, omega: f64) -> f64 {
        let ta = self.applied_torque(te, omega);
        (ta - self.friction.torque(omega, ta)) / self.j
    }

    /// The reciprocals the right-hand sides use, computed once per integration call (the
    /// parameters are constant between samples) so each RK4 stage multiplies, not divides.
    #[inline(always)]
    fn coeffs(&self) -> Coeffs {
        Coeffs {
            inv_j: 1.0 / self.j,
            inv_ld: 1.0 / self.ld,
            inv_lq: 1.0 / self.lq,
            te_k: 1.5 * self.pole_pairs,
            ld_lq: self.ld - self.lq,
        }
    }

    /// dω/dt with friction and cogging: `T_a = T_e − Bω − T_L + T_cog(θ)`,
    /// `(T_a − T_f(ω, T_a)) / J` (the stick–slip friction balances cogging too).
    #[inline(always)]
    fn accel_with(&self, c: &Coeffs, te: f64, theta: f64, omega: f64) -> f64 {
        let ta = self.applied_torque(te, omega) + self.cogging_torque(theta);
        (ta - self.friction.torque(omega, ta)) * c.inv_j
    }

    /// [`Self::dq_rhs_with`] for `Friction::None` without cogging (the caller has checked).
    #[inline(always)]
    fn dq_rhs_frictionless(&self, c: &Coeffs, x: &[f64; 4], u: Dq<f64>) -> [f64; 4] {
        self.dq_rhs_gen(c, x, u, |te, omega| self.applied_torque(te, omega) * c.inv_j)
    }

    #[inline(always)]
    fn dq_rhs_with(&self, c: &Coeffs, x: &[f64; 4], u: Dq<f64>) -> [f64; 4] {
        self.dq_rhs_gen(c, x, u, |te, omega| self.accel_with(c, te, x[0], omega))
    }

    /// Eqs. 1–2 (electrical) and 7, 9 (mechanical) with `accel(T_e, ω)` = dω/dt.
    #[inline(always)]
    fn dq_rhs_gen(
        &self,
        c: &Coeffs,
        x: &[f64; 4],
        u: Dq<f64>,
        accel: impl Fn(f64, f64) -> f64,
    ) -> [f64; 4] {
        let [_, omega, id, iq] = *x;
        let we = self.pole_pairs * omega;
        let did = (u.d - self.r * id + we * self.lq * iq) * c.inv_ld;
        let diq = (u.q - self.r * iq - we * (self.ld * id + self.lambda_af)) * c.inv_lq;
        // `Self::torque` with its two parameter-only factors taken from `c` (the same values).
        let te = c.te_k * (self.lambda_af * iq + c.ld_lq * id * iq);
        [omega, accel(te, omega), did, diq]
    }

    /// Right-hand side of the ideal-current-mode state equations (eqs. 9, 11 + friction +
    /// cogging): state `[θ, ω]`, input i_q (A), `T_e = K_t i_q`.
    #[inline(always)]
    pub fn ideal_rhs(&self, x: &[f64; 2], iq: f64) -> [f64; 2] {
        [x[1], self.accel_with(&self.coeffs(), self.kt() * iq, x[0], x[1])]
    }

    /// Right-hand side of the full state equations (eqs. 1–9 + friction):
    /// state `[θ, ω, i_d, i_q]`, input (u_d, u_q) in V.
    #[inline(always)]
    pub fn dq_rhs(&self, x: &[f64; 4], u: Dq<f64>) -> [f64; 4] {
        self.dq_rhs_with(&self.coeffs(), x, u)
    }

    /// Applies the stick–slip holding rule after a substep (see [`Friction::stuck`]):
    /// sets `*omega = 0` when the rotor sticks. `te` is the torque and `theta` the angle at
    /// the end of the step.
    #[inline(always)]
    fn hold(&self, theta: f64, omega_old: f64, omega: &mut f64, te: f64, h: f64) {
        let at_rest = self.applied_torque(te, 0.0) + self.cogging_torque(theta);
        if self.friction.is_stick_slip()
            && self.friction.stuck(omega_old, *omega, at_rest, h, self.j)
        {
            *omega = 0.0;
        }
    }

    /// `n` RK4 substeps of length `h` of the ideal-mode plant with i_q held.
    #[inline(always)]
    pub fn step_ideal(&self, x: &mut [f64; 2], iq: f64, h: f64, n: u32) {
        // Dispatch on the friction model once, outside the substep loop, so that the
        // frictionless loop is compiled (and inlined into the run loop) without it.
        if self.is_linear() {
            self.step_ideal_frictionless(x, iq, h, n)
        } else {
            self.step_ideal_friction(x, iq, h, n)
        }
    }

    /// [`Self::step_ideal`] without friction or cogging. Eq. 11 with i_q held is ω̇ = f − a·ω with
    /// a = B/J and f = (K_t i_q − T_L)/J, both constant over the call: they are computed
    /// once (per sample), so each RK4 stage is one multiply and one subtract on the
    /// dependency chain (the arithmetic of the project's floor, `shared/perf/fused_fig3.rs`).
    /// Against the per-stage form (K_t i_q − B ω − T_L)/J this only changes the rounding
    /// (`tests/paper_arith.rs` bounds the effect on a whole Fig. 3 run).
    #[inline(always)]
    fn step_ideal_frictionless(&self, x: &mut [f64; 2], iq: f64, h: f64, n: u32) {
        let a = self.b / self.j;
        let f = (self.kt() * iq - self.load_torque) / self.j;
        for _ in 0..n {
            *x = rk4(x, h, |y| [y[1], f - a * y[1]]);
        }
    }

    /// [`Self::step_ideal`] with friction or cogging (kept out of line: the run loop inlines
    /// only the linear dispatch).
    #[inline(never)]
    fn step_ideal_friction(&self, x: &mut [f64; 2], iq: f64, h: f64, n: u32) {
        let c = self.coeffs();
        let te = self.kt() * iq;
        for _ in 0..n {
            let w0 = x[1];
            *x = rk4(x, h, |y| [y[1], self.accel_with(&c, te, y[0], y[1])]);
            self.hold(x[0], w0, &mut x[1], te, h);
        }
    }

    /// One step of length `h` of the ideal-mode plant *without friction*, solved exactly
    /// (see [`Zoh`]). Equal to `self.zoh(h).step(self, x, iq)`; a loop should build the
    /// [`Zoh`] once and rebuild it only when J or B change.
    #[inline]
    pub fn step_ideal_exact(&self, x: &mut [f64; 2], iq: f64, h: f64) {
        self.zoh(h).step(self, x, iq);
    }

    /// One sample of `ts` seconds of the ideal-mode plant with i_q held by the `exact`
    /// integrator: `zoh` (= `self.zoh(ts)`) without friction; with stick–slip friction the
    /// event-located piecewise solution of [`crate::piecewise`] (exact on the stuck and
    /// Coulomb pieces, RK4 in the Stribeck band). The validated config allows no other
    /// friction model here; one would be integrated as frictionless.
    #[inline(always)]
    pub fn step_ideal_zoh(&self, zoh: &Zoh, x: &mut [f64; 2], iq: f64, ts: f64) {
        match &self.friction {
            Friction::StickSlip(f) => crate::piecewise::step(self, f, zoh, x, iq, ts),
            _ => zoh.step(self, x, iq),
        }
    }

    /// The exact zero-order-hold coefficients of the frictionless mechanics over a step `h`
    /// for the current J and B.
    pub fn zoh(&self, h: f64) -> Zoh {
        let inv_j = 1.0 / self.j;
        let z = self.b * inv_j * h;
        // φ = h·g1(z), (h − φ)/β = h²·g2(z), g1 = (1 − e^{−z})/z, g2 = (z − 1 + e^{−z})/z².
        let (g1, g2) = if z < 1e-4 {
            // Taylor series through z², truncation error O(z³): z³/24 ≈ 4.2e-14 relative for
            // g1 and (z³/120)/g2 ≈ 1.7e-14 for g2 at the switch z = 1e-4, smaller below it
            // (checked against 50-digit arithmetic). The closed form above the switch loses
            // ≈ 2ε/z ≈ 1e-12 of g2 to cancellation in z − (1 − e^{−z}) at z = 1e-4, so the
            // switch costs no accuracy there.
            (1.0 - z / 2.0 + z * z / 6.0, 0.5 - z / 6.0 + z * z / 24.0)
        } else {
            let em1 = -(-z).exp_m1(); // 1 − e^{−z}
            (em1 / z, (z - em1) / (z * z))
        };
        Zoh { decay: 1.0 - z * g1, phi: h * g1, psi: h * h * g2, inv_j }
    }

    /// `n` RK4 substeps of length `h` of the dq plant with (u_d, u_q) held.
    #[inline]
    pub fn step_dq(&self, x: &mut [f64; 4], u: Dq<f64>, h: f64, n: u32) {
        self.dq_rk4().step(x, u, h, n);
    }

    /// The RK4 step of [`Self::step_dq`] with its parameter-only work done once (for a
    /// loop that integrates several current-loop samples with the same parameters).
    #[inline(always)]
    pub(crate) fn dq_rk4(&self) -> DqRk4<'_> {
        DqRk4 { p: self, c: self.coeffs(), linear: self.is_linear() }
    }
}

/// [`PlantParams::step_dq`] for parameters that stay fixed over several calls: the
/// reciprocals and the friction dispatch computed once ([`PlantParams::dq_rk4`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct DqRk4<'a> {
    p: &'a PlantParams,
    c: Coeffs,
    /// No friction law, no cogging.
    linear: bool,
}

impl DqRk4<'_> {
    /// `n` RK4 substeps of length `h` with (u_d, u_q) held.
    #[inline(always)]
    pub(crate) fn step(&self, x: &mut [f64; 4], u: Dq<f64>, h: f64, n: u32) {
        let (p, c) = (self.p, &self.c);
        // As in `step_ideal`: one friction dispatch per call, not per RK4 stage.
        if self.linear {
            for _ in 0..n {
                *x = rk4(x, h, |y| p.dq_rhs_frictionless(c, y, u));
            }
        } else {
            for _ in 0..n {
                let w0 = x[1];
                *x = rk4(x, h, |y| p.dq_rhs_with(c, y, u));
                let te = p.torque(x[2], x[3]);
                p.hold(x[0], w0, &mut x[1], te, h);
            }
        }
    }
}

impl PlantParams {
    /// The constants of the exponential dq step ([`DqExp`]) of length `h` for the current
    /// parameters (rebuild after an event changes R, L, J or λ_af).
    pub fn dq_exp(&self, h: f64) -> DqExp {
        let (inv_ld, inv_lq) = (1.0 / self.ld, 1.0 / self.lq);
        let (a, d) = (-self.r * inv_ld, -self.r * inv_lq);
        let m = 0.5 * (a + d);
        let inv_j = 1.0 / self.j;
        let hk_j: [f64; DQ_EXP_ORDER] = std::array::from_fn(|k| h * INV_K1[k] * inv_j);
        let kt = self.kt();
        DqExp {
            h,
            hk: std::array::from_fn(|k| h * INV_K1[k]),
            hk_j,
            hk_kt: hk_j.map(|c| c * kt),
            hk_b: hk_j.map(|c| c * self.b),
            hk_a: std::array::from_fn(|k| h * INV_K1[k] * a),
            hk_d: std::array::from_fn(|k| h * INV_K1[k] * d),
            hk_pkd: std::array::from_fn(|k| h * INV_K1[k] * self.pole_pairs * self.lq * inv_ld),
            hk_pkq: std::array::from_fn(|k| h * INV_K1[k] * self.pole_pairs * self.ld * inv_lq),
            pk_d: self.pole_pairs * self.lq * inv_ld,
            pk_q: self.pole_pairs * self.ld * inv_lq,
            p_psi_q: self.pole_pairs * self.lambda_af * inv_lq,
            a,
            d,
            m,
            q: 0.5 * (a - d),
            em1: (h * m).exp_m1(),
            inv_ld,
            inv_lq,
            inv_j,
            lq_ld: self.lq * inv_ld,
            ld_lq: self.ld * inv_lq,
        }
    }

    /// `n` steps of length `e.h` of the frictionless dq plant with (u_d, u_q) held, by the
    /// exponential integrator of [`DqExp`] (`e = self.dq_exp(h)`). Friction and cogging are
    /// not modelled by it: the validated configuration and [`DqPlant::with_integrator`]
    /// allow it only without them.
    #[inline]
    pub fn step_dq_exp(&self, e: &DqExp, x: &mut [f64; 4], u: Dq<f64>, n: u32) {
        if self.ld == self.lq {
            for _ in 0..n {
                *x = self.exp_step::<false>(e, x, u);
            }
        } else {
            for _ in 0..n {
                *x = self.exp_step::<true>(e, x, u);
            }
        }
    }

    /// One exponential step (see [`DqExp`]); `SALIENT`: L_d ≠ L_q (the reluctance torque and
    /// its Cauchy products are compiled out for L_d = L_q).
    #[inline(always)]
    fn exp_step<const SALIENT: bool>(&self, e: &DqExp, x: &[f64; 4], u: Dq<f64>) -> [f64; 4] {
        let [theta0, omega0, id0, iq0] = *x;
        let h = e.h;
        let pp = self.pole_pairs;
        let we = pp * omega0;
        // A(ω₀) = [[a, b], [c, d]] (eqs. 1–2 at frozen ω), A − mI = [[q, b], [c, −q]].
        let (b, c) = (we * e.lq_ld, -we * e.ld_lq);
        // det = R²/(L_d L_q) + ω_e² ≥ 0; 1/det early: the division then overlaps the series
        // below.
        let det = e.a * e.d - b * c;
        let inv_det = 1.0 / det;
        let z = h * h * (e.q * e.q + b * c); // (hδ)², δ² = q² + bc: eigenvalues m ± δ
        let (alpha, beta) = if z > 0.01 {
            // Real eigenvalues λ± = m ± δ far apart (a stiff salient motor): from e^{hλ±}
            // directly, since e^{hm}·cosh(hδ) would lose e^{hλ₋} to rounding.
            let dl = z.sqrt() / h;
            let (ep, en) = ((h * (e.m + dl)).exp_m1(), (h * (e.m - dl)).exp_m1());
            (0.5 * (ep + en), (ep - en) / (2.0 * dl))
        } else {
            let (cm1, s) = cosh_sinhc(z); // cosh(hδ) − 1, sinh(hδ)/(hδ)
            let em = 1.0 + e.em1; // e^{hm}
            (e.em1 * (1.0 + cm1) + cm1, em * h * s) // e^{hm} cosh(hδ) − 1, e^{hm} sinh(hδ)/δ
        };
        let phi = if h * h * det > 1e-12 {
            // Φ = A⁻¹(e^{hA} − I) = β I + (α − β m) A⁻¹, A⁻¹ = [[d, −b], [−c, a]]/det.
            let g = (alpha - beta * e.m) * inv_det;
            [[beta + g * e.d, -g * b], [-g * c, beta + g * e.a]]
        } else {
            // A nearly singular (R and ω_e both ≈ 0; det may be 0): the series
            // Φ = h (I + hA/2 + h²A²/6), whose next term is below (h|A|)³/24 ≲ 1e-18.
            let (h2, h3) = (0.5 * h * h, h * h * h / 6.0);
            let a2 = [[e.a * e.a + b * c, b * (e.a + e.d)], [c * (e.a + e.d), e.d * e.d + b * c]];
            [
                [h + h2 * e.a + h3 * a2[0][0], h2 * b + h3 * a2[0][1]],
                [h2 * c + h3 * a2[1][0], h + h2 * e.d + h3 * a2[1][1]],
            ]
        };
        // f₀ = A x₀ + b₀, the derivative at the start (eqs. 1–2).
        let f0 = [
            (u.d - self.r * id0 + we * self.lq * iq0) * e.inv_ld,
            (u.q - self.r * iq0 - we * (self.ld * id0 + self.lambda_af)) * e.inv_lq,
        ];
        // The frozen-ω solution: x_f(h) = x₀ + Φ f₀ (exact for the linear ODE ẋ = A x + b₀).
        let mut id = id0 + (phi[0][0] * f0[0] + phi[0][1] * f0[1]);
        let mut iq = iq0 + (phi[1][0] * f0[0] + phi[1][1] * f0[1]);
        if e.inv_j == 0.0 {
            // J = ∞: ω is constant, x_f is the exact solution (eq. 7 gives ω̇ = 0).
            return [theta0 + h * omega0, omega0, id, iq];
        }

        // The change of ω over the step, δω(t) = ω(t) − ω₀, adds P δω (K i − k_ψ) to
        // di/dt (K = [[0, L_q/L_d], [−L_d/L_q, 0]], k_ψ = (0, λ_af/L_q)). Taylor
        // coefficients scaled by h^k (x̂_k = X_k h^k) of the full solution (x̂: currents,
        // ŵ: δω) and of the correction ê = x − x_f, from the recurrences of eqs. 1–2, 6, 7
        // (bilinear: Cauchy products), ê₀ = ê₁ = 0, ŵ₀ = 0.
        let (kt, sal) = (1.5 * pp * self.lambda_af, 1.5 * pp * (self.ld - self.lq));
        let te0 = kt * iq0 + if SALIENT { sal * id0 * iq0 } else { 0.0 };
        let mut xd = [0.0; DQ_EXP_ORDER];
        let mut xq = [0.0; DQ_EXP_ORDER];
        let mut w = [0.0; DQ_EXP_ORDER + 1];
        let (mut ed, mut eq) = (0.0, 0.0);
        let (mut sum_w, mut sum_wt) = (0.0, 0.0);
        xd[0] = id0;
        xq[0] = iq0;
        xd[1] = h * f0[0];
        xq[1] = h * f0[1];
        w[1] = h * e.inv_j * (te0 - self.b * omega0 - self.load_torque);
        // P (K x̂₀ − k_ψ): the m = k term of ĝ_k is ŵ_k v₀.
        let v0 = [e.pk_d * iq0, -(e.pk_q * id0 + e.p_psi_q)];
        for k in 1..DQ_EXP_ORDER {
            // The factors h/(k+1) are folded into the coefficients, and the sums ordered
            // so that the newest term enters last: the dependency chain per order is short.
            let hk = e.hk[k];
            let (ha, hb, hc, hd) = (e.hk_a[k], hk * b, hk * c, e.hk_d[k]);
            // h/(k+1) ĝ_k, ĝ_k = P Σ_{m=1..k} ŵ_m K x̂_{k−m} − P ŵ_k k_ψ.
            let (mut sd, mut sq) = (0.0, 0.0);
            for mm in 1..k {
                sd += w[mm] * xq[k - mm];
                sq += w[mm] * xd[k - mm];
            }
            let hgd = e.hk_pkd[k] * sd + w[k] * (hk * v0[0]);
            let hgq = w[k] * (hk * v0[1]) - e.hk_pkq[k] * sq;
            // ê_{k+1} = h/(k+1) (A ê_k + ĝ_k).
            let ed1 = (ha * ed + hb * eq) + hgd;
            let eq1 = (hc * ed + hd * eq) + hgq;
            (ed, eq) = (ed1, eq1);
            id += ed;
            iq += eq;
            // ŵ_{k+1} = h/(k+1) (T̂_e,k − B ŵ_k)/J, T̂_e,k = K_t x̂q_k + (3P/2)(L_d − L_q) Σ x̂d_m x̂q_{k−m}.
            let mut wk1 = e.hk_kt[k] * xq[k] - e.hk_b[k] * w[k];
            if SALIENT {
                let mut cp = 0.0;
                for mm in 0..=k {
                    cp += xd[mm] * xq[k - mm];
                }
                wk1 += e.hk_j[k] * sal * cp;
            }
            w[k + 1] = wk1;
            sum_w += w[k];
            sum_wt += w[k] * INV_K1[k];
            if k + 1 < DQ_EXP_ORDER {
                // x̂_{k+1} = h/(k+1) (A x̂_k + ĝ_k).
                xd[k + 1] = (ha * xd[k] + hb * xq[k]) + hgd;
                xq[k + 1] = (hc * xd[k] + hd * xq[k]) + hgq;
            }
        }
        sum_w += w[DQ_EXP_ORDER];
        sum_wt += w[DQ_EXP_ORDER] * INV_K1[DQ_EXP_ORDER];
        // θ(h) = θ₀ + h Σ_k Ω_k h^k/(k+1) (eq. 9), ω(h) = ω₀ + Σ_k ŵ_k.
        [theta0 + h * (omega0 + sum_wt), omega0 + sum_w, id, iq]
    }
}

/// Order of the Taylor-series correction of [`DqExp`]: the terms through h⁶. At the GEM
/// bench's step (h = 100 µs, h|λ| ≈ 0.03) each order gains a factor ≈ 40: order 6 is
/// 1.4e-11 A from the reference over its 0.4 s free run, order 7 1e-13 A at ≈ 1.2× the
/// cost, order 5 1.7e-9 A (measured 2026-12-17, bench/gem/README.md).
pub const DQ_EXP_ORDER: usize = 6;

/// `1/(k + 1)` for k = 0..=[`DQ_EXP_ORDER`].
const INV_K1: [f64; DQ_EXP_ORDER + 1] = {
    let mut a = [0.0; DQ_EXP_ORDER + 1];
    let mut k = 0;
    while k <= DQ_EXP_ORDER {
        a[k] = 1.0 / (k + 1) as f64;
        k += 1;
    }
    a
};

/// `(cosh √z − 1, sinh(√z)/√z)` for real `z` of either sign (`√z` imaginary for `z < 0`:
/// `(cos √−z − 1, sin(√−z)/√−z)`), both entire in `z`. Series for |z| ≤ 0.01 (the first
/// neglected terms, z⁶/12! and z⁶/13!, are below 3e-21 there; Estrin's scheme, for a short
/// dependency chain), libm beyond (|hδ| > 0.1, where cos − 1 loses at most 8 of 53 bits
/// of its 5e-3 to cancellation, i.e. ≤ 1e-16 absolute).
#[inline(always)]
fn cosh_sinhc(z: f64) -> (f64, f64) {
    if z.abs() <= 0.01 {
        // Σ_{k≥1} z^k/(2k)! and Σ_{k≥0} z^k/(2k+1)!, k ≤ 5.
        let (z2, z4) = (z * z, (z * z) * (z * z));
        let cm1 = z
            * ((1.0 / 2.0 + z * (1.0 / 24.0))
                + z2 * (1.0 / 720.0 + z * (1.0 / 40_320.0))
                + z4 * (1.0 / 3_628_800.0));
        let s = (1.0 + z * (1.0 / 6.0))
            + z2 * (1.0 / 120.0 + z * (1.0 / 5_040.0))
            + z4 * (1.0 / 362_880.0 + z * (1.0 / 39_916_800.0));
        (cm1, s)
    } else if z < 0.0 {
        let r = (-z).sqrt();
        let (sn, cs) = r.sin_cos();
        (cs - 1.0, sn / r)
    } else {
        let r = z.sqrt();
        (r.cosh() - 1.0, r.sinh() / r)
    }
}

/// The constants of the **exponential** dq step (`timing.integrator = "exponential"`) of
/// length `h`, built by [`PlantParams::dq_exp`] (it holds R, L_d, L_q, λ_af, J and B:
/// rebuild it when they change).
///
/// Over a step the electrical equations (eqs. 1–2) at the speed ω₀ of its start are linear
/// with constant coefficients, `ẋ = A(ω₀) x + b₀`, x = (i_d, i_q),
/// `A = [[−R/L_d, ω_e L_q/L_d], [−ω_e L_d/L_q, −R/L_q]]`, `b₀ = (u_d/L_d, (u_q − ω_e λ_af)/L_q)`,
/// and solved exactly: `x(h) = x₀ + Φ (A x₀ + b₀)`, `Φ = A⁻¹(e^{hA} − I)`. The 2×2
/// exponential is in closed form (Cayley–Hamilton, e.g. Moler & Van Loan, *Nineteen dubious
/// ways to compute the exponential of a matrix*, SIAM Rev. 45, 2003, §4): with
/// `m = tr A/2`, `δ² = ((a − d)/2)² + bc` (eigenvalues m ± δ, complex for δ² < 0, real
/// for δ² > 0, e.g. a salient motor at low speed), `e^{hA} = e^{hm}[cosh(hδ) I +
/// sinh(hδ)/δ (A − mI)]`, cosh and sinh(x)/x taken as entire functions of (hδ)², so both
/// signs and δ = 0 are one formula. One sin/cos per step only when |hδ| > 0.1, a series
/// below. At constant speed (J = ∞) this is the whole step, exact up to rounding.
///
/// The speed's change over the step (eqs. 6, 7, 9) enters through the terms
/// `P δω(t) (K x − k_ψ)` of di/dt, which are added as a Taylor series of the correction
/// `x − x_f` (zero through order h¹) to order [`DQ_EXP_ORDER`], computed with the state's
/// own Taylor coefficients (the equations are bilinear: Cauchy products); ω and θ are
/// Taylor series of the same order. Local error O(h⁷) in the free case (global O(h⁶),
/// `tests/dq_exp.rs` measures it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DqExp {
    /// Step length h, s.
    h: f64,
    /// h/(k + 1) and h/((k + 1) J), the recurrences' factors.
    hk: [f64; DQ_EXP_ORDER],
    hk_j: [f64; DQ_EXP_ORDER],
    /// h K_t/((k + 1) J), h B/((k + 1) J).
    hk_kt: [f64; DQ_EXP_ORDER],
    hk_b: [f64; DQ_EXP_ORDER],
    /// h a/(k + 1), h d/(k + 1), h P L_q/((k + 1) L_d), h P L_d/((k + 1) L_q).
    hk_a: [f64; DQ_EXP_ORDER],
    hk_d: [f64; DQ_EXP_ORDER],
    hk_pkd: [f64; DQ_EXP_ORDER],
    hk_pkq: [f64; DQ_EXP_ORDER],
    /// P L_q/L_d, P L_d/L_q, P λ_af/L_q.
    pk_d: f64,
    pk_q: f64,
    p_psi_q: f64,
    /// −R/L_d, −R/L_q, 1/s.
    a: f64,
    d: f64,
    /// m = (a + d)/2, q = (a − d)/2, 1/s.
    m: f64,
    q: f64,
    /// e^{hm} − 1.
    em1: f64,
    inv_ld: f64,
    inv_lq: f64,
    inv_j: f64,
    /// L_q/L_d, L_d/L_q.
    lq_ld: f64,
    ld_lq: f64,
}

impl DqExp {
    /// The step length h, s.
    pub fn h(&self) -> f64 {
        self.h
    }
}

/// Reciprocals and products of the parameters, for the right-hand sides (computed once per
/// integration call, each exactly as [`PlantParams::torque`] and the rest compute them).
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    inv_j: f64,
    inv_ld: f64,
    inv_lq: f64,
    /// `3P/2` of eq. 6.
    te_k: f64,
    /// `L_d − L_q` of eq. 6.
    ld_lq: f64,
}

/// Exact zero-order-hold solution of the frictionless ideal-mode mechanics over one step.
///
/// With i_q held, `ω̇ = a − β ω`, `a = (K_t i_q − T_L)/J`, `β = B/J` (eqs. 9, 11) is linear
/// with constant coefficients, so (standard first-order solution, e.g. Ogata, *Modern
/// Control Engineering*, §2):
///
/// ```text
/// φ(h) = (1 − e^{−βh})/β                    (→ h as β → 0)
/// ω(h) = ω₀ e^{−βh} + a φ(h)
/// θ(h) = θ₀ + ω₀ φ(h) + a (h − φ(h))/β      (→ θ₀ + ω₀h + a h²/2 as β → 0)
/// ```
///
/// `1 − e^{−x}` is computed with `exp_m1` and `(h − φ)/β` with a series for small `βh`, so
/// B = 0 is exact too. Built by [`PlantParams::zoh`]; depends on J, B and h only, so a run
/// rebuilds it only after an event. Friction is not part of it: with stick–slip friction
/// [`PlantParams::step_ideal_zoh`] uses it only for whole samples of Coulomb sliding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zoh {
    /// e^{−βh}.
    decay: f64,
    /// φ(h), s.
    phi: f64,
    /// (h − φ(h))/β, s².
    psi: f64,
    /// 1/J, 1/(kg·m²).
    inv_j: f64,
}

impl Zoh {
    /// Advances `x = [θ, ω]` by one step with i_q held, T_L and K_t from `p`.
    #[inline(always)]
    pub fn step(&self, p: &PlantParams, x: &mut [f64; 2], iq: f64) {
        self.step_torque(x, p.kt() * iq - p.load_torque);
    }

    /// Advances `x = [θ, ω]` by one step of `J ω̇ = torque − B ω` (`torque` constant, N·m).
    #[inline(always)]
    pub(crate) fn step_torque(&self, x: &mut [f64; 2], torque: f64) {
        let a = torque * self.inv_j;
        let [theta0, omega0] = *x;
        x[1] = omega0 * self.decay + a * self.phi;
        x[0] = theta0 + omega0 * self.phi + a * self.psi;
    }
}

/// One step of the classical fourth-order Runge–Kutta method (Kutta 1901; E. Hairer,
/// S. Nørsett, G. Wanner, *Solving ODEs I*, 2nd ed., §II.1, Table 1.2) for the autonomous
/// system `ẋ = f(x)` (inputs are held constant over the step — zero-order hold):
///
/// `k₁ = f(x)`, `k₂ = f(x + h/2 k₁)`, `k₃ = f(x + h/2 k₂)`, `k₄ = f(x + h k₃)`,
/// `x⁺ = x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`. Local error O(h⁵), global error O(h⁴).
#[inline(always)]
pub fn rk4<const N: usize>(x: &[f64; N], h: f64, f: impl Fn(&[f64; N]) -> [f64; N]) -> [f64; N] {
    let axpy = |a: &[f64; N], s: f64, k: &[f64; N]| -> [f64; N] {
        std::array::from_fn(|i| a[i] + s * k[i])
    };
    let k1 = f(x);
    let k2 = f(&axpy(x, 0.5 * h, &k1));
    let k3 = f(&axpy(x, 0.5 * h, &k2));
    let k4 = f(&axpy(x, h, &k3));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The state of the dq plant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DqState {
    /// Rotor position θ, mechanical rad.
    pub theta: f64,
    /// Rotor speed ω, mechanical rad/s.
    pub omega: f64,
    /// d-axis current i_d, A.
    pub id: f64,
    /// q-axis current i_q, A.
    pub iq: f64,
}

/// The voltage-driven dq plant on its own, for open-loop use (peer comparisons, tests):
/// `apply(u, dt)` holds (u_d, u_q) for `dt` seconds.
///
/// ```
/// use pmsm_sim::{DqPlant, MotorParams, Friction};
/// use pmsm_control::Dq;
/// let mut p = DqPlant::new(&MotorParams::table1(), Friction::None, 0.0, 1e-5);
/// p.apply(Dq { d: 0.0, q: 10.0 }, 1e-3);
/// assert!(p.state().iq > 0.0);
/// ```
#[derive(Clone, Debug)]
pub struct DqPlant {
    params: PlantParams,
    x: [f64; 4],
    h_max: f64,
    t: f64,
    integrator: Integrator,
    /// The exponential step's constants for the last step length (cleared by
    /// [`DqPlant::params_mut`]).
    exp: Option<DqExp>,
}

impl DqPlant {
    /// A plant at rest (θ = ω = i = 0) with RK4 substeps of at most `h_max` seconds.
    pub fn new(motor: &MotorParams, friction: Friction, load_torque: f64, h_max: f64) -> Self {
        Self {
            params: PlantParams::new(motor, friction, load_torque),
            x: [0.0; 4],
            h_max,
            t: 0.0,
            integrator: Integrator::Rk4,
            exp: None,
        }
    }

    /// The same plant integrated by `integrator`: `rk4` (the default) or `exponential`
    /// ([`DqExp`], steps of at most `h_max` too), which needs `Friction::None` and no
    /// cogging. `exact` is refused (it is the ideal current mode's integrator). The error
    /// names `integrator`.
    pub fn with_integrator(mut self, integrator: Integrator) -> Result<Self, SimError> {
        crate::config::check_dq_integrator(
            "integrator",
            integrator,
            &self.params.friction,
            self.params.cogging.is_some(),
        )?;
        self.integrator = integrator;
        Ok(self)
    }

    /// Holds (u_d, u_q) in V for `dt` seconds: `ceil(dt/h_max)` equal steps (RK4, or
    /// exponential, see [`DqPlant::with_integrator`]).
    pub fn apply(&mut self, u: Dq<f64>, dt: f64) {
        if !(dt > 0.0) {
            return;
        }
        let n = (dt / self.h_max - 1e-9).ceil().max(1.0) as u32;
        let h = dt / n as f64;
        // A friction law or cogging set through `params_mut` after `with_integrator` falls
        // back to RK4: the exponential step does not model them.
        if self.integrator == Integrator::Exponential && self.params.is_linear() {
            if self.exp.as_ref().map(DqExp::h) != Some(h) {
                self.exp = Some(self.params.dq_exp(h));
            }
            if let Some(e) = &self.exp {
                self.params.step_dq_exp(e, &mut self.x, u, n);
            }
        } else {
            self.params.step_dq(&mut self.x, u, h, n);
        }
        self.t += dt;
    }

    /// Current state.
    pub fn state(&self) -> DqState {
        DqState { theta: self.x[0], omega: self.x[1], id: self.x[2], iq: self.x[3] }
    }

    /// Sets the state.
    pub fn set_state(&mut self, s: DqState) {
        self.x = [s.theta, s.omega, s.id, s.iq];
    }

    /// Time integrated so far, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The true parameters (mutable: change the load or a parameter between `apply` calls;
    /// with the exponential integrator, a friction law or cogging set here makes `apply` use
    /// RK4, which models them).
    pub fn params_mut(&mut self) -> &mut PlantParams {
        self.exp = None; // rebuilt from the changed parameters at the next `apply`
        &mut self.params
    }

    /// The true parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Electromagnetic torque at the current state, N·m (eq. 6).
    pub fn torque(&self) -> f64 {
        self.params.torque(self.x[2], self.x[3])
    }
}
