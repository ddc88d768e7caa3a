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
//! * **Stribeck band** (`σω < 6 ω_s`): a piece that ends on an event inside the sample (ω
//!   reaches 0, or the band edge) is, since the speed is monotone on a branch, the pair of
//!   quadratures t = ∫ dω/ω̇(ω), Δθ = ∫ ω dω/ω̇(ω) from its start to that end (Gauss–Legendre,
//!   the private `crossing` in the source). Otherwise classical RK4 steps sized to the
//!   Stribeck curve (the rule is documented on the private `band`); a step that would cross
//!   ω = 0 is shortened to end on it (secant iteration on the step length), where the rotor
//!   sticks (|F| ≤ f_e) or reverses.
//!
//! Only the band pieces are not exact; `tests/stick_slip.rs` measures the whole sampled-data
//! loop against an independent event-located adaptive (Dormand–Prince) integration.

use crate::friction::StickSlip;
use crate::plant::{PlantParams, Zoh};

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
        self.accel_stribeck(sigma, w).0
    }

    /// ω̇ on the branch σ and the Stribeck factor e^{−(ω/ω_s)²} it used.
    #[inline(always)]
    fn accel_stribeck(&self, sigma: f64, w: f64) -> (f64, f64) {
        let x = w / self.f.omega_s;
        let e = (-x * x).exp();
        let s = self.f.fc + (self.f.fe - self.f.fc) * e;
        ((self.f0 - sigma * s) * self.inv_j - self.beta * w, e)
    }

    /// One classical RK4 step of length `h` of (θ̇, ω̇) = (ω, ω̇(ω)) on the branch σ from
    /// `x`, given `a` = ω̇(x[1]) (the first stage, which the caller has already evaluated):
    /// the same arithmetic as [`crate::plant::rk4`], with one `exp` fewer.
    #[inline(always)]
    fn rk4(&self, sigma: f64, x: &[f64; 2], a: f64, h: f64) -> [f64; 2] {
        let k1 = [x[1], a];
        let w2 = x[1] + 0.5 * h * k1[1];
        let k2 = [w2, self.accel(sigma, w2)];
        let w3 = x[1] + 0.5 * h * k2[1];
        let k3 = [w3, self.accel(sigma, w3)];
        let w4 = x[1] + h * k3[1];
        let k4 = [w4, self.accel(sigma, w4)];
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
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

/// Gauss–Legendre 8-point nodes (positive half) and weights on [−1, 1] (Abramowitz & Stegun,
/// *Handbook of Mathematical Functions*, Table 25.4, there to 15 digits; here to 25, rounded
/// by the compiler).
#[allow(clippy::excessive_precision)]
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_804_939_476_1, 0.362_683_783_378_361_982_965_150_4),
    (0.525_532_409_916_328_985_817_739_0, 0.313_706_645_877_887_287_337_962_2),
    (0.796_666_477_413_626_739_591_553_9, 0.222_381_034_453_374_470_544_356_0),
    (0.960_289_856_497_536_231_683_560_9, 0.101_228_536_290_376_259_152_531_4),
];

/// Panel edges of the band quadrature, in units of ω_s: the Stribeck term e^{−(ω/ω_s)²}
/// changes fastest below 2 ω_s (8 nodes per panel: relative error below 1e-12 for the
/// paper's friction at |ω̇| ≥ 3000 rad/s², 7e-11 at 1500, measured against an adaptive
/// quadrature).
const PANELS: [f64; 5] = [0.0, 1.0, 2.0, 3.5, BAND];

/// A whole band piece in closed form, if it ends on an event inside the sample: on the
/// branch σ the speed obeys the autonomous ω̇ = g(ω), monotone between its start and its
/// end (ω = 0 if it slows towards it, the band edge σ·6ω_s if it speeds away), so the time
/// and the angle of the piece are the quadratures t = ∫ dω/g(ω) and Δθ = ∫ ω dω/g(ω) from
/// the start to that end ([`GL8`] on [`PANELS`]; one `exp` per node). Used only when g
/// keeps its sign and varies by at most a factor 2 over the piece (g = A₀ − C·e^{−x²} − βω
/// with A₀ = (F − σf_c)/J, C = σ(f_e − f_c)/J, and e^{−x²} ∈ (0, 1] bound it), and when the
/// piece ends within `left`; otherwise `None`, and the RK4 steps of [`band`] take it. On
/// success `x` is the state at the event.
fn crossing(held: &Held, sigma: f64, x: &mut [f64; 2], left: f64) -> Option<BandEnd> {
    let f = held.f;
    let w0 = x[1];
    let a = held.accel(sigma, w0);
    let target = if sigma * a < 0.0 {
        0.0
    } else if sigma * a > 0.0 {
        sigma * held.edge
    } else {
        return None;
    };
    let a0 = (held.f0 - sigma * f.fc) * held.inv_j;
    let c = sigma * (f.fe - f.fc) * held.inv_j;
    let (b_lo, b_hi) = {
        let (p, q) = (held.beta * w0, held.beta * target);
        (p.min(q), p.max(q))
    };
    let (g_lo, g_hi) = (a0 - c.max(0.0) - b_hi, a0 - c.min(0.0) - b_lo);
    let (small, big) = (g_lo.abs().min(g_hi.abs()), g_lo.abs().max(g_hi.abs()));
    if !(g_lo * g_hi > 0.0 && 2.0 * small >= big) || (target - w0).abs() > big * left {
        return None;
    }
    let (u0, u1) = ((w0 / f.omega_s).abs(), (target / f.omega_s).abs());
    let (u_lo, u_hi) = (u0.min(u1), u0.max(u1));
    let (mut t, mut th) = (0.0, 0.0);
    for k in 0..PANELS.len() - 1 {
        let (pa, pb) = (PANELS[k].max(u_lo), PANELS[k + 1].min(u_hi));
        if !(pb > pa) {
            continue;
        }
        let (mid, half) = (0.5 * (pa + pb), 0.5 * (pb - pa));
        for (node, weight) in GL8 {
            for u in [mid - half * node, mid + half * node] {
                let w = sigma * u * f.omega_s;
                let inv_g = weight * half / held.accel(sigma, w);
                t += inv_g;
                th += w * inv_g;
            }
        }
    }
    // ω = σ u ω_s, dω = σ ω_s du, u from u0 to u1.
    let scale = if u1 >= u0 { sigma * f.omega_s } else { -sigma * f.omega_s };
    let (t, th) = (scale * t, scale * th);
    if !(t >= 0.0 && t <= left && th.is_finite()) {
        return None;
    }
    *x = [x[0] + th, target];
    Some(if target == 0.0 { BandEnd::Zero(t) } else { BandEnd::Left(t) })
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
    if let Some(end) = crossing(held, sigma, x, left) {
        return end;
    }
    let f = held.f;
    let stiff = held.beta
        + (f.fe - f.fc) * std::f64::consts::SQRT_2 * (-0.5f64).exp() / f.omega_s * held.inv_j;
    let h_cap = STIFF / stiff;
    let mut t = 0.0;
    loop {
        let rest = left - t;
        let (a, e) = held.accel_stribeck(sigma, x[1]);
        let base = (STEP * f.omega_s / a.abs()).min(h_cap);
        // e^{x²/4} = (e^{−x²})^{−1/4}: the start's factor from the Stribeck term just used.
        let grow0 = 1.0 / e.sqrt().sqrt();
        // The factor at the slower end of the step (an Euler estimate of its end speed; 0
        // if it would cross ω = 0): a step towards 0 must not take the step size of its start.
        let w1 = x[1] + a * base * grow0;
        let grow = if sigma * w1 <= 0.0 {
            1.0
        } else if x[1].abs() <= w1.abs() {
            grow0
        } else {
            let xs = w1 / f.omega_s;
            (0.25 * xs * xs).exp()
        };
        let h_step = base * grow;
        let last = h_step >= rest;
        let h = if last { rest } else { h_step };
        let y = held.rk4(sigma, x, a, h);
        if sigma * y[1] < 0.0 || (y[1] == 0.0 && sigma * a < 0.0) {
            let tau = to_zero(x, h, y[1], |tau| held.rk4(sigma, x, a, tau)[1]);
            *x = held.rk4(sigma, x, a, tau);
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
/// step of `h` ends at `w_h` on the other side (`speed(τ)`: the speed after a step of τ):
/// secant (regula falsi, Illinois variant) iterations on τ, to a speed below 1e-12 of the
/// step's speed change.
fn to_zero(x: &[f64; 2], h: f64, w_h: f64, speed: impl Fn(f64) -> f64) -> f64 {
    let (mut a, mut fa) = (0.0, x[1]);
    let (mut b, mut fb) = (h, w_h);
    let tol = 1e-12 * (x[1] - w_h).abs();
    let mut side = 0;
    for _ in 0..40 {
        let c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            break;
        }
        let fc = speed(c);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_8_is_exact_to_degree_15() {
        // An n-point Gauss rule integrates polynomials up to degree 2n − 1 exactly:
        // ∫_{−1}^{1} x^k dx = 2/(k + 1) for even k, 0 for odd k (by symmetry here).
        for k in (0..=14).step_by(2) {
            let q: f64 = GL8.iter().map(|&(x, w)| 2.0 * w * x.powi(k)).sum();
            let exact = 2.0 / (k + 1) as f64;
            assert!((q - exact).abs() < 4e-16, "x^{k}: {q} vs {exact}");
        }
        // Degree 16 is not exact (the rule has 8 points, not more).
        let q16: f64 = GL8.iter().map(|&(x, w)| 2.0 * w * x.powi(16)).sum();
        assert!((q16 - 2.0 / 17.0).abs() > 1e-6);
    }
}
