//! Servo features beyond the paper (issue 17), in closed loop: acceleration feed-forward
//! on an S-curve move, the deadband against integrator hunting with stick–slip friction,
//! and cogging torque with the drive's anticogging table (model-based and identified).
//! Numbers measured on 2026-12-17 are quoted in the comments (and printed with
//! `--nocapture`).

use pmsm_control::{
    cogging_torque, AccelFeedforward, AnticoggingIdentifier, CascadeConfig, CoggingHarmonic,
    DerivativeOn, PidConfig, ReferenceConfig,
};
use pmsm_sim::{
    Anticogging, Cogging, CoggingModel, ControllerConfig, ControllerLaw, CurrentMode, Friction,
    MotorParams, PlantParams, SimConfig, Simulation, StickSlip, Trace, ANTICOGGING_POINTS,
};
use std::f64::consts::TAU;

fn run(cfg: &SimConfig) -> Trace {
    Simulation::new(cfg.clone()).unwrap().run_trace(0).unwrap().0
}

fn with(law: ControllerLaw, duration: f64) -> SimConfig {
    let mut cfg = SimConfig::default();
    cfg.timing.duration = duration;
    cfg.controllers = vec![ControllerConfig::new("c", law)];
    cfg
}

/// The controllers' Ĵ/K̂_t: Table 1, exact.
const FF: Option<AccelFeedforward<f64>> = Some(AccelFeedforward { j: 1.32e-3, kt: 0.6732 });

/// Position error e = θ_d − θ at sample k.
fn err(tr: &Trace, k: usize) -> f64 {
    tr.theta_ref()[k] - tr.theta()[k]
}

#[test]
fn acceleration_feedforward_cuts_the_tracking_error_of_an_s_curve_move() {
    // 0 → 4 rad with 40 rad/s, 2000 rad/s², 2e5 rad/s³ (T = 0.1 + 0.02 + 0.01 = 0.13 s),
    // paper mode. The cascade with speed feed-forward and the PID with the rate derivative
    // (θ̇_d − ω) both follow θ̇_d; what is left of their error comes from the acceleration
    // the feedback has to produce, which the feed-forward supplies. Measured IAE: cascade
    // 1.35e-3 → 4.7e-6 rad·s (289×), PID 6.46e-4 → 2.7e-6 rad·s (239×).
    let reference = ReferenceConfig::SCurveMove {
        from: 0.0,
        to: 4.0,
        start: 0.01,
        v_max: 40.0,
        a_max: 2000.0,
        j_max: 2e5,
    };
    let laws = |ff| {
        [
            ControllerLaw::Cascade(CascadeConfig {
                accel_feedforward: ff,
                speed_feedforward: true,
                ..CascadeConfig::default()
            }),
            ControllerLaw::Pid(PidConfig {
                accel_feedforward: ff,
                derivative_on: DerivativeOn::Rate,
                ..PidConfig::default()
            }),
        ]
    };
    for (without, with_ff) in laws(None).into_iter().zip(laws(FF)) {
        let iae = |law| {
            let mut cfg = with(law, 0.3);
            cfg.reference = reference;
            let tr = run(&cfg);
            // The planner's limits hold in the trace (independent of its unit tests).
            assert!(tr.omega_ref().iter().all(|w| (0.0..=40.0).contains(w)));
            assert_eq!(*tr.theta_ref().last().unwrap(), 4.0);
            (0..tr.len()).map(|k| err(&tr, k).abs()).sum::<f64>() * cfg.timing.ts
        };
        let (a, b) = (iae(without.clone()), iae(with_ff));
        println!("{}: IAE {a:.3e} -> {b:.3e} rad·s ({:.0}×)", without_kind(&without), a / b);
        assert!(b * 50.0 < a, "feed-forward: IAE {a:e} -> {b:e}");
    }
}

fn without_kind(law: &ControllerLaw) -> &'static str {
    law.kind()
}

/// Stick→slip transitions (ω leaves exactly 0) at or after sample `from`, and the time of
/// the last sample with ω ≠ 0.
fn slips(tr: &Trace, from: usize) -> (usize, f64) {
    let starts = (from..tr.len()).filter(|&k| tr.omega()[k] != 0.0 && tr.omega()[k - 1] == 0.0);
    let last = (0..tr.len()).rev().find(|&k| tr.omega()[k] != 0.0).map_or(0.0, |k| tr.t()[k]);
    (starts.count(), last)
}

#[test]
fn deadband_stops_integrator_hunting_with_stick_slip_friction() {
    // Karnopp stick–slip (f_e = 2 N·m > f_c = 0.95 N·m), a 1 rad step. Without deadband
    // the integrator winds to the break-away torque, the rotor jumps past the set-point and
    // sticks, and the integrator winds back: hunting to the end of the run (measured: PID
    // 803 slips after 2 s, cascade 145; with the deadband at rest from 1.06 s and 0.77 s). With the deadband the rotor comes to rest inside
    // it and the integrator holds: no slip after 2 s, i_q* constant.
    let stiff_pid = |deadband| {
        ControllerLaw::Pid(PidConfig {
            ki: 500.0,
            kd: 2.0,
            tf: 1e-3,
            derivative_on: DerivativeOn::Rate,
            deadband,
            ..PidConfig::default()
        })
    };
    let stiff_cascade = |deadband| {
        ControllerLaw::Cascade(CascadeConfig {
            ki_speed: 500.0,
            deadband,
            ..CascadeConfig::default()
        })
    };
    for (name, law, band) in [
        ("pid", stiff_pid as fn(f64) -> ControllerLaw, 2e-3),
        ("cascade", stiff_cascade as fn(f64) -> ControllerLaw, 1e-3),
    ] {
        let trace = |band| {
            let mut cfg = with(law(band), 5.0);
            cfg.friction = Friction::StickSlip(StickSlip::default());
            cfg.reference = ReferenceConfig::Step { amplitude: 1.0, time: 0.0 };
            run(&cfg)
        };
        let after = 20_000; // t = 2 s
        let hunting = trace(0.0);
        let (n, last) = slips(&hunting, after);
        println!("{name}: without deadband {n} slips after 2 s, last motion at {last:.3} s");
        assert!(n >= 100 && last > 4.9, "{name}: no hunting without deadband ({n}, {last})");
        let calm = trace(band);
        let (n, last) = slips(&calm, after);
        println!("{name}: deadband {band} rad: {n} slips after 2 s, at rest from {last:.3} s");
        assert_eq!(n, 0, "{name}: hunting with the deadband");
        let iq = calm.iq_ref()[after];
        for k in after..calm.len() {
            assert_eq!(calm.omega()[k], 0.0);
            assert!(err(&calm, k).abs() <= band, "{name}: e = {} outside ±{band}", err(&calm, k));
            assert_eq!(calm.iq_ref()[k], iq, "{name}: the integrator moved at rest");
        }
    }
}

/// Harmonics of the test motor's cogging (≈ 0.05 N·m, 2 % of the rated 2.5 N·m).
fn harmonics() -> Vec<CoggingHarmonic<f64>> {
    vec![
        CoggingHarmonic { order: 1, amplitude: 0.05, phase: 0.0 },
        CoggingHarmonic { order: 2, amplitude: 0.02, phase: 0.7 },
    ]
}

#[test]
fn cogging_does_no_net_work_over_a_period() {
    // Free rotor (no current, B = 0, no friction): ½J(ω² − ω₀²) = ∫₀^θ T_cog dθ
    // = Σ A_k/(k N_c) [cos φ_k − cos(k N_c θ + φ_k)], which is 0 again after one period.
    let motor = MotorParams { b: 0.0, ..MotorParams::table1() };
    let mut p = PlantParams::new(&motor, Friction::None, 0.0);
    let n_c = 12.0;
    p.cogging = Some(CoggingModel { n_c, harmonics: harmonics() });
    let work = |th: f64| -> f64 {
        harmonics()
            .iter()
            .map(|h| {
                let k = h.order as f64 * n_c;
                h.amplitude / k * (h.phase.cos() - (k * th + h.phase).cos())
            })
            .sum()
    };
    let (w0, j) = (5.0, motor.j);
    let mut x = [0.0, w0];
    let period = TAU / n_c;
    let (mut worst, mut swing): (f64, f64) = (0.0, 0.0);
    while x[0] < period {
        p.step_ideal(&mut x, 0.0, 1e-5, 1);
        let de = 0.5 * j * (x[1] * x[1] - w0 * w0);
        worst = worst.max((de - work(x[0])).abs());
        swing = swing.max((x[1] - w0).abs());
    }
    // RK4 at 10 µs: energy error ≪ the cogging work itself (≈ A/N_c = 4e-3 J).
    assert!(worst < 1e-12, "energy balance off by {worst:e} J");
    assert!(swing > 0.1, "the cogging torque did not act ({swing})");
    assert!(work(period).abs() < 1e-17 && work(0.3 * period).abs() > 1e-3);
    // The mean of T_cog over the period (also in the control crate's unit test).
    let m = 1000;
    let mean = (0..m).map(|i| p.cogging_torque((i as f64 + 0.5) * period / m as f64)).sum::<f64>();
    assert!(mean.abs() / m as f64 <= 1e-16);
    assert_eq!(cogging_torque(n_c, &harmonics(), 0.0), p.cogging_torque(0.0));
}

/// Peak-to-peak position error over t ∈ [0.8, 1.5) s of a constant-speed (2 rad/s) move.
fn ripple(tr: &Trace) -> f64 {
    let e: Vec<f64> = (8_000..tr.len()).map(|k| err(tr, k)).collect();
    e.iter().cloned().fold(f64::MIN, f64::max) - e.iter().cloned().fold(f64::MAX, f64::min)
}

fn constant_speed(dq: bool, anticogging: Option<Anticogging>) -> SimConfig {
    let law = ControllerLaw::Cascade(CascadeConfig {
        speed_feedforward: true,
        ..CascadeConfig::default()
    });
    let mut cfg = with(law, 1.5);
    if dq {
        cfg.current = CurrentMode::Dq(Default::default());
    }
    cfg.cogging = Some(Cogging { slots: 12, harmonics: harmonics() });
    cfg.anticogging = anticogging;
    cfg.reference =
        ReferenceConfig::Move { from: 0.0, to: 100.0, start: 0.0, v_max: 2.0, a_max: 100.0 };
    cfg
}

#[test]
fn anticogging_cuts_the_position_ripple_at_constant_speed() {
    // Cascade (speed feed-forward) at 2 rad/s, 12 slots / 4 poles: N_c = 12, the cogging
    // at 24 rad/s. Measured position ripple (peak-to-peak): paper mode 1.10e-3 → 3.4e-6 rad
    // (326×), dq drive 1.10e-3 → 7.6e-6 rad (145×), identified table 1.10e-3 → 1.2e-5 rad
    // (94×).
    let mut base = 0.0;
    for dq in [false, true] {
        let off = ripple(&run(&constant_speed(dq, None)));
        let on = ripple(&run(&constant_speed(dq, Some(Anticogging::default()))));
        println!("dq {dq}: ripple {off:.3e} -> {on:.3e} rad ({:.0}×)", off / on);
        assert!(off > 5e-4, "cogging not visible: {off:e}");
        assert!(on * 20.0 < off, "anticogging: {off:e} -> {on:e}");
        base = off;
    }
    // Identification from the uncompensated paper-mode run: i_q* against the measured θ
    // over whole cogging periods of the cruise (t ≥ 0.5 s), then the table from a file.
    let tr = run(&constant_speed(false, None));
    let period = TAU / 12.0;
    let start = tr.theta_meas()[5_000];
    let mut id = AnticoggingIdentifier::<f64, ANTICOGGING_POINTS>::new(12).unwrap();
    for k in 5_000..tr.len() {
        if tr.theta_meas()[k] < start + 2.0 * period {
            id.add(tr.theta_meas()[k], tr.iq_ref()[k]);
        }
    }
    let table = id.finish().unwrap();
    let anti = Anticogging { table: Some(table.values().to_vec()), ..Anticogging::default() };
    let on = ripple(&run(&constant_speed(false, Some(anti))));
    println!("identified table: ripple {base:.3e} -> {on:.3e} rad ({:.0}×)", base / on);
    assert!(on * 10.0 < base, "identified anticogging: {base:e} -> {on:e}");
}
