//! The exact zero-order-hold integrator (`timing.integrator = "exact"`) against independent
//! expectations: the closed-form parabola for B = 0, a very fine RK4 for B > 0, and a whole
//! paper-mode Fig. 3 run against fine RK4.

use pmsm_sim::{
    Action, ControllerConfig, Event, Friction, Integrator, MotorParams, Param, PlantParams,
    SimConfig, Simulation, Stribeck,
};

fn plant(b: f64, tl: f64) -> PlantParams {
    let mut m = MotorParams::table1();
    m.b = b;
    PlantParams::new(&m, Friction::None, tl)
}

#[test]
fn b_zero_gives_the_parabola() {
    // J θ̈ = K_t i_q − T_L with B = 0: θ = θ0 + ω0 t + a t²/2, a = (K_t i_q − T_L)/J.
    let p = plant(0.0, 0.3);
    let (iq, h) = (2.0, 1e-3);
    let a = (1.5 * 2.0 * 0.2244 * iq - 0.3) / 1.32e-3;
    let mut x = [0.1, -3.0];
    p.step_ideal_exact(&mut x, iq, h);
    let theta = 0.1 - 3.0 * h + a * h * h / 2.0;
    assert!((x[0] - theta).abs() < 1e-15 * (1.0 + theta.abs()), "{} vs {theta}", x[0]);
    assert!((x[1] - (-3.0 + a * h)).abs() < 1e-12);
}

#[test]
fn damped_step_matches_fine_rk4_and_both_branches_agree() {
    // B large enough that βh crosses the series/exp_m1 switch at 1e-4 for the two steps.
    for (b, h) in [(0.093e-3, 1e-4), (5.0 * 0.093e-3, 1e-4), (0.5, 1e-3), (0.5, 1e-1)] {
        let p = plant(b, 2.0);
        let mut exact = [0.0, 50.0];
        p.step_ideal_exact(&mut exact, 7.0, h);
        let mut fine = [0.0, 50.0];
        p.step_ideal(&mut fine, 7.0, h / 20_000.0, 20_000);
        let tol = 1e-9 * (1.0 + fine[1].abs());
        assert!((exact[0] - fine[0]).abs() < tol, "b={b} h={h}: θ {exact:?} vs {fine:?}");
        assert!((exact[1] - fine[1]).abs() < tol, "b={b} h={h}: ω {exact:?} vs {fine:?}");
    }
    // The series branch (βh < 1e-4) and the exp_m1 branch agree across the switch.
    let (h, j) = (1e-4, 1.32e-3);
    let b_switch = 1e-4 * j / h;
    let (mut lo, mut hi) = ([0.0, 10.0], [0.0, 10.0]);
    plant(b_switch * (1.0 - 1e-13), 0.0).step_ideal_exact(&mut lo, 1.0, h);
    plant(b_switch * (1.0 + 1e-13), 0.0).step_ideal_exact(&mut hi, 1.0, h);
    assert!((lo[0] - hi[0]).abs() < 1e-15 && (lo[1] - hi[1]).abs() < 1e-13, "{lo:?} {hi:?}");
}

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

#[test]
fn paper_run_with_exact_matches_fine_rk4() {
    let (te, me) = Simulation::new(fig3(Integrator::Exact, 1)).unwrap().run_trace(0).unwrap();
    let (tr, mr) = Simulation::new(fig3(Integrator::Rk4, 100)).unwrap().run_trace(0).unwrap();
    let worst = te.theta().iter().zip(tr.theta()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "max |Δθ| = {worst}");
    assert!((me.iae - mr.iae).abs() < 1e-6 * mr.iae, "{} vs {}", me.iae, mr.iae);
    assert!((me.peak_command - mr.peak_command).abs() < 1e-3 * mr.peak_command);
}

#[test]
fn exact_is_refused_where_the_mechanics_are_not_linear() {
    let mut cfg = fig3(Integrator::Exact, 1);
    cfg.friction = Friction::Stribeck(Stribeck::default());
    let err = Simulation::new(cfg).unwrap_err();
    assert_eq!(err.path(), Some("timing.integrator"), "{err}");
}
