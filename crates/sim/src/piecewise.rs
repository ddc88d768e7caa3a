//! Event-located piecewise integration of the ideal-mode mechanics with stick–slip friction
//! over one held sample (`timing.integrator = "exact"`, `friction.kind = "stick_slip"`).
//!
//! With i_q, T_L, J and B held over the sample, the rotor obeys (eqs. 9, 11 with eq. 12 as
//! corrected in SPEC §1, in its stick–slip form):
//!
//! ```text
//! ω ≠ 0:            J ω̇ = F − B ω − sgn(ω) S(ω),   S(ω) = f_c + (f_e − f_c) e^{−(ω/ω_s)²}
//! ω = 0, |F| ≤ f_e: stuck, ω̇ = 0                   (F = K_t i_q − T_L, the torque at rest)
//! ω = 0, |F| > f_e: breaks away in the direction of F
//! ```
//!
//! This is the Karnopp model of [`crate::StickSlip`] in the limit of a vanishing window:
//! the transitions are located in time instead of being caught by a velocity window. The
//! sample is split into smooth pieces, each with a fixed direction σ = ±1:
//!
//! * **stuck**: nothing moves for the rest of the sample (exact);
//! * **Coulomb** (`σω ≥ 6 ω_s`): there `(f_e − f_c) e^{−36} < 2.5e-16 N·m`, below the
//!   rounding of S, so the law is linear, `J ω̇ = F − σ f_c − B ω`, and is solved in closed
//!   form ([`crate::Zoh`]); the time the speed reaches the band edge 6 ω_s is solved in
//!   closed form too (the solution is monotone);
//! * **Stribeck band** (`σω < 6 ω_s`): classical RK4 steps sized to the Stribeck curve
//!   (the rule is documented on the private `band` in the source); a step that would cross
//!   ω = 0 is shortened to end on it (secant iteration on the step length), where the rotor
//!   sticks (|F| ≤ f_e) or reverses.
//!
//! Only the band steps are not exact; `tests/stick_slip.rs` measures the whole sampled-data
//! loop against an independent event-located adaptive (Dormand–Prince) integration.

use crate::friction::StickSlip;
use crate::plant::{rk4, PlantParams, Zoh};

/// The band edge in units of ω_s: beyond it the Stribeck term is below the rounding of S.
const BAND: f64 = 6.0;

/// Band step scale: a step moves ω by about `STEP·ω_s·e^{(ω/ω_s)²/4}` (see `band`).
const STEP: f64 = 0.25;

/// Band step cap as a fraction of the time constant of the band's stiffest linearisation.
const STIFF: f64 = 0.01;

/// The held inputs of one sample.
struct Held<'a> {
    f: &'a StickSlip,
    /// F = K_t i_q − T_L, N·m.
    f0: f64,
    /// 1/J.
    inv_j: f64,
    /// B/J, 1/s.
    beta: f64,
    /// Band edge 6 ω_s, rad/s.
    edge: f64,
}

impl Held<'_> {
    /// ω̇ on the branch of direction σ (smoothly continued through ω = 0).
    #[inline(always)]
    fn accel(&self, sigma: f64, w: f64) -> f64 {
        let x = w / self.f.omega_s;
        let s = self.f.fc + (self.f.fe - self.f.fc) * (-x * x).exp();
        (self.f0 - sigma * s) * self.inv_j - self.beta * w
    }
}

/// How a run of band steps ended.
enum BandEnd {
    /// The sample ended.
    Done,
    /// ω reached 0 after this many seconds (x[1] is exactly 0).
    Zero(f64),
    /// ω left the band outwards after this many seconds.
    Left(f64),
}

/// Advances `x = [θ, ω]` over one sample of `ts` seconds with i_q held (see the module docs);
/// `zoh` is the frictionless-damping step of length `ts` for the current J and B.
pub(crate) fn step(p: &PlantParams, f: &StickSlip, zoh: &Zoh, x: &mut [f64; 2], iq: f64, ts: f64) {
    let inv_j = 1.0 / p.j;
    let held = Held {
        f,
        f0: p.kt() * iq - p.load_torque,
        inv_j,
        beta: p.b * inv_j,
        edge: BAND * f.omega_s,
    };
    let mut left = ts;
    let mut whole = true; // `left` is the whole sample: `zoh` applies
                          // Each pass consumes time or changes the piece; the band always consumes time, so the
                          // loop ends (bounded as a safety net against rounding cycles).
    for _ in 0..10_000 {
        if !(left > 0.0) {
            return;
        }
        let w = x[1];
        let sigma = if w > 0.0 {
            1.0
        } else if w < 0.0 {
            -1.0
        } else if held.f0.abs() <= f.fe {
            return; // stuck for the rest of the sample
        } else {
            held.f0.signum()
        };
        if sigma * w >= held.edge {
            let torque = held.f0 - sigma * f.fc;
            let z = if whole { *zoh } else { p.zoh(left) };
            let mut y = *x;
            z.step_torque(&mut y, torque);
            if sigma * y[1] >= held.edge {
                *x = y;
                return;
            }
            // The monotone solution ω(t) = ω∞ + (ω0 − ω∞) e^{−βt} reaches σ·edge at
            // t* = −ln(1 − r)/β with r = β Δ/ω̇0, Δ = σ·edge − ω0 (t* = Δ/ω̇0 as β → 0).
            let d = torque * inv_j - held.beta * w;
            let delta = sigma * held.edge - w;
            let r = held.beta * delta / d;
            let g = if r.abs() < 1e-8 { 1.0 + 0.5 * r } else { -(-r).ln_1p() / r };
            let t = (delta / d * g).clamp(0.0, left);
            p.zoh(t).step_torque(x, torque);
            x[1] = sigma * held.edge;
            left -= t;
        }
        let used = match band(&held, sigma, x, left) {
            BandEnd::Done => return,
            BandEnd::Zero(t) | BandEnd::Left(t) => t,
        };
        left -= used;
        whole = false;
    }
}

/// RK4 steps in the Stribeck band on the branch σ, for at most `left` seconds.
///
/// Step length `h = min(STEP·τ, STIFF/L)·e^{x²/4}`, x = ω/ω_s taken at the slower end of
/// the step (an Euler estimate; 0 if the step would reach ω = 0). τ = ω_s/|ω̇| is the time ω
/// takes to cross one ω_s; L = B/J + max|S'|/J, with max|S'| = (f_e − f_c)·√2·e^{−1/2}/ω_s,
/// bounds the band's stiffness where ω moves slowly. Every derivative of the Stribeck term
/// carries e^{−x²}, so RK4's local error (∝ h⁵ times fourth derivatives) stays about
/// constant with the factor e^{x²/4}: a fast traversal of the band costs ≈ √π/STEP ≈ 7
/// steps. STEP and STIFF were chosen against the reference of `tests/stick_slip.rs`
/// (STIFF = 0.05 left 8e-8 relative error in a reversal, 0.01 leaves 2e-9).
fn band(held: &Held, sigma: f64, x: &mut [f64; 2], left: f64) -> BandEnd {
    let f = held.f;
    let stiff = held.beta
        + (f.fe - f.fc) * std::f64::consts::SQRT_2 * (-0.5f64).exp() / f.omega_s * held.inv_j;
    let h_cap = STIFF / stiff;
    let rhs = |y: &[f64; 2]| [y[1], held.accel(sigma, y[1])];
    let mut t = 0.0;
    loop {
        let rest = left - t;
        let a = held.accel(sigma, x[1]);
        let base = (STEP * f.omega_s / a.abs()).min(h_cap);
        let grow = |w: f64| {
            let xs = w / f.omega_s;
            (0.25 * xs * xs).exp()
        };
        // The factor at the slower end of the step (an Euler estimate of its end speed; 0
        // if it would cross ω = 0): a step towards 0 must not take the step size of its start.
        let h1 = base * grow(x[1]);
        let w1 = x[1] + a * h1;
        let slow = if sigma * w1 <= 0.0 { 0.0 } else { w1.abs().min(x[1].abs()) };
        let h_step = base * grow(slow);
        let last = h_step >= rest;
        let h = if last { rest } else { h_step };
        let y = rk4(x, h, rhs);
        if sigma * y[1] < 0.0 || (y[1] == 0.0 && sigma * a < 0.0) {
            let tau = to_zero(x, h, y[1], &rhs);
            *x = rk4(x, tau, rhs);
            x[1] = 0.0;
            return BandEnd::Zero(t + tau);
        }
        *x = y;
        if last {
            return BandEnd::Done;
        }
        t += h;
        if sigma * x[1] >= held.edge {
            return BandEnd::Left(t);
        }
    }
}

/// The step length τ ∈ (0, h] after which one RK4 step from `x` ends on ω = 0, given that a
/// step of `h` ends at `w_h` on the other side: secant (regula falsi, Illinois variant)
/// iterations on τ, to a speed below 1e-12 of the step's speed change.
fn to_zero(x: &[f64; 2], h: f64, w_h: f64, rhs: &impl Fn(&[f64; 2]) -> [f64; 2]) -> f64 {
    let (mut a, mut fa) = (0.0, x[1]);
    let (mut b, mut fb) = (h, w_h);
    let tol = 1e-12 * (x[1] - w_h).abs();
    let mut side = 0;
    for _ in 0..40 {
        let c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            break;
        }
        let fc = rk4(x, c, rhs)[1];
        if fc.abs() <= tol {
            return c;
        }
        if (fc > 0.0) == (fa > 0.0) {
            (a, fa) = (c, fc);
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            (b, fb) = (c, fc);
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + b)
}
