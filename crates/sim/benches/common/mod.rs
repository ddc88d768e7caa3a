//! The project's published floor for paper-mode speed (`shared/perf/fused_fig3.rs`, issue
//! 11): the Fig. 3 adaptive two-phase run (eq. 42 with Ê by eq. 35, Table 1 motor,
//! T_L = 2 N·m at 0.5 s, B → 5B at 2.5 s, ideal current, ZOH at 100 µs, RK4 substeps, 4 s)
//! as one fused loop with no abstractions, and the same scenario through `pmsm-sim`.
//! Shared by the `sim` and `ratio` benches and `examples/profile_fig3.rs` (a file under
//! `benches/common/` is not a bench target of its own).

use pmsm_sim::{Action, ControllerConfig, Event, Param, SimConfig};

/// The Fig. 3 adaptive scenario as `pmsm-sim` runs it (the defaults are the paper's: Table 1
/// motor, square 0 → 4 rad with period 2 s, ideal current, T_s = 100 µs, RK4 × 10, 4 s).
pub fn fig3() -> SimConfig {
    SimConfig {
        controllers: vec![ControllerConfig::paper_adaptive()],
        events: vec![
            Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
            Event { time: 2.5, action: Action::Scale { param: Param::B, factor: 5.0 } },
        ],
        ..SimConfig::default()
    }
}

/// What the floor returns: θ(4 s), Ê(4 s), max |u| and (with `record`) θ, u, Ê per sample.
// Not every bench reads every field.
#[allow(dead_code)]
pub struct FloorOut {
    pub theta: f64,
    pub e_hat: f64,
    pub max_u: f64,
    pub rec: Vec<f64>,
}

/// The floor's arithmetic, as published in `shared/perf/fused_fig3.rs`: per sample it
/// computes a = B/J and fj = (K_t·u − T_L)/J once, so each RK4 stage is one multiply-add
/// on the dependency chain. `record` keeps (θ, u, Ê) per sample in a preallocated vector
/// (the published program runs with it on).
pub fn floor(nsub: usize, record: bool) -> FloorOut {
    const J: f64 = 1.32e-3;
    const KT: f64 = 0.6732;
    const B0: f64 = 0.093e-3;
    const C: f64 = 100.0;
    const K3: f64 = 5.0;
    const GAMMA: f64 = 2000.0;
    const TS: f64 = 1e-4;
    const N: usize = 40000;
    let (mut th, mut om, mut eh) = (0.0f64, 0.0f64, 0.0f64);
    let h = TS / nsub as f64;
    let mut rec = if record { Vec::with_capacity(N * 3) } else { Vec::new() };
    let mut maxu: f64 = 0.0;
    for k in 0..N {
        let thd = if (k / 10000) % 2 == 0 { 4.0 } else { 0.0 };
        let e = thd - th;
        let de = -om;
        let s = C * e + de;
        let sgn = if s > 0.0 {
            1.0
        } else if s < 0.0 {
            -1.0
        } else {
            0.0
        };
        let u = (J / KT) * (C * de + (B0 / J) * om) + eh * sgn + K3 * s;
        maxu = maxu.max(u.abs());
        if record {
            rec.push(th);
            rec.push(u);
            rec.push(eh);
        }
        eh += TS * (1.0 / GAMMA) * s.abs() * KT / J;
        let tl = if k >= 5000 { 2.0 } else { 0.0 };
        let b = if k >= 25000 { 5.0 * B0 } else { B0 };
        let a = b / J;
        let fj = (KT * u - tl) / J;
        for _ in 0..nsub {
            let w1 = om;
            let a1 = fj - a * w1;
            let w2 = om + 0.5 * h * a1;
            let a2 = fj - a * w2;
            let w3 = om + 0.5 * h * a2;
            let a3 = fj - a * w3;
            let w4 = om + h * a3;
            let a4 = fj - a * w4;
            th += h / 6.0 * (w1 + 2.0 * w2 + 2.0 * w3 + w4);
            om += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        }
    }
    FloorOut { theta: th, e_hat: eh, max_u: maxu, rec }
}
