//! Paper-mode RK4 with the right-hand side rearranged for speed (issue 11): per sample the
//! plant computes a = B/J and f = (K_t i_q − T_L)/J once and each RK4 stage evaluates
//! ω̇ = f − a·ω (eq. 11 rearranged), instead of (K_t i_q − B ω − T_L)/J per stage. The two
//! are the same function of ω; only the rounding differs. This checks, on the whole Fig. 3
//! adaptive run, that the trajectory moved by far less than the RK4 error itself (measured
//! against the exact zero-order-hold solution of the same sampled-data loop).

use pmsm_control::{Measurement, PositionController};
use pmsm_sim::{
    rk4, Action, ControllerConfig, Event, Integrator, Param, SimConfig, Simulation, Trace,
};

fn fig3(integrator: Integrator, substeps: u32) -> SimConfig {
    let mut cfg = SimConfig::default();
    cfg.timing.integrator = integrator;
    cfg.timing.substeps = substeps;
    cfg.controllers = vec![ControllerConfig::paper_adaptive()];
    cfg.events = vec![
        Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
        Event { time: 2.5, action: Action::Scale { param: Param::B, factor: 5.0 } },
    ];
    cfg
}

/// The same sampled-data loop written out with the per-stage form (K_t i_q − B ω − T_L)/J
/// (the form before issue 11), using the scenario's own controller and reference.
fn per_stage_form(sim: &Simulation) -> Vec<f64> {
    let cfg = sim.config();
    let (ts, n, nsub) = (cfg.timing.ts, cfg.n_ticks(), cfg.timing.substeps);
    let h = ts / nsub as f64;
    let m = &cfg.motor;
    let kt = 1.5 * m.pole_pairs as f64 * m.lambda_af;
    let (j, mut b, mut tl) = (m.j, m.b, 0.0);
    let mut ctl = sim.controller(0).unwrap();
    let reference = sim.reference().unwrap();
    let mut x = [0.0f64, 0.0];
    let mut theta = Vec::with_capacity(n as usize);
    for k in 0..n {
        // The two events, at the sample they fall on (0.5 s and 2.5 s at T_s = 100 µs).
        if k == 5000 {
            tl = 2.0;
        }
        if k == 25_000 {
            b *= 5.0;
        }
        theta.push(x[0]);
        let r = reference.at(k as f64 * ts);
        let iq = ctl.update(&r, &Measurement { theta: x[0], omega: x[1], currents: None }).iq_ref;
        let te = kt * iq;
        for _ in 0..nsub {
            x = rk4(&x, h, |y| [y[1], (te - b * y[1] - tl) * (1.0 / j)]);
        }
    }
    theta
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn rearranged_rhs_moves_theta_far_less_than_the_rk4_error() {
    let sim = Simulation::new(fig3(Integrator::Rk4, 10)).unwrap();
    let mut now = Trace::new(1);
    sim.run(&mut sim.controller(0).unwrap(), &mut now).unwrap();
    let (exact, _) = Simulation::new(fig3(Integrator::Exact, 1)).unwrap().run_trace(0).unwrap();
    let old = per_stage_form(&sim);

    let rounding = max_diff(now.theta(), &old);
    let rk4_error = max_diff(now.theta(), exact.theta());
    eprintln!(
        "max |Δθ| rearranged vs per-stage: {rounding:.3e} rad; RK4 vs exact: {rk4_error:.3e} rad"
    );
    // Measured (2026-12-17): 4.4e-16 rad (a few ulp of θ) against an RK4 error of 9.7e-14 rad.
    // Rounding differences of an ulp per stage, over 400,000 substeps of a stable loop, stay
    // at the rounding level of θ, well below what RK4 itself is off by.
    assert!(rounding < 1e-12, "rearranged vs per-stage: {rounding:e}");
    assert!(rounding < 0.05 * rk4_error, "rounding {rounding:e} vs RK4 error {rk4_error:e}");
}
