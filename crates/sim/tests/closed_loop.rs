//! The loop: event timing, divergence, determinism, streaming vs trace metrics, the paper's
//! Fig. 3 adaptive run, the dq drive.

mod common;

use common::{base, hold, Constant, Pd};
use pmsm_control::{
    Command, Fault, Measurement, PositionController, Reference, ReferenceConfig, Telemetry,
};
use pmsm_sim::{
    Action, ControllerConfig, CurrentMode, DqCurrent, EncoderSensor, Event, IdealCurrent, Metrics,
    MetricsSink, Param, Sensors, SimError, Simulation, Trace,
};

#[test]
fn events_land_on_the_first_sample_at_or_after_their_time() {
    // Constant i_q = 1 A, B = 0. T_L set to 0.5 N·m at t = 0.05 s (exactly tick 500) and to
    // 0.2 N·m at 0.05004 s (between ticks: lands at tick 501).
    let mut cfg = base();
    cfg.motor.b = 0.0;
    cfg.timing.duration = 0.1;
    cfg.events = vec![
        Event { time: 0.05004, action: Action::Set { param: Param::LoadTorque, value: 0.2 } },
        Event { time: 0.05, action: Action::Set { param: Param::LoadTorque, value: 0.5 } },
    ];
    let sim = Simulation::new(cfg.clone()).unwrap();
    let mut tr = Trace::new(1);
    sim.run_with_reference(&mut hold(0.0), &mut Constant(1.0), &mut tr).unwrap();
    assert_eq!(tr.load_torque()[499], 0.0);
    assert_eq!(tr.load_torque()[500], 0.5);
    assert_eq!(tr.load_torque()[501], 0.2);
    assert!(tr.event()[500] && tr.event()[501] && tr.event().iter().filter(|&&e| e).count() == 2);
    // The plant feels it from that tick on: ω is piecewise linear with slopes
    // (K_t − T_L)/J, so ω(501·Ts) − ω(500·Ts) = (K_t − 0.5)/J·Ts exactly (to rounding).
    let (kt, j, ts) = (cfg.motor.kt(), cfg.motor.j, 1e-4);
    let d1 = tr.omega()[500] - tr.omega()[499];
    let d2 = tr.omega()[501] - tr.omega()[500];
    let d3 = tr.omega()[502] - tr.omega()[501];
    assert!((d1 - kt / j * ts).abs() < 1e-9);
    assert!((d2 - (kt - 0.5) / j * ts).abs() < 1e-9);
    assert!((d3 - (kt - 0.2) / j * ts).abs() < 1e-9);
}

#[test]
fn a_runaway_stops_with_the_time_it_happened() {
    // 100 A with B = 0: ω = K_t·100/J·t crosses 1e4 rad/s at t* = 1e4·J/(K_t·100) = 0.19608 s;
    // detected at the end of the sample interval containing t*.
    let mut cfg = base();
    cfg.motor.b = 0.0;
    cfg.timing.duration = 1.0;
    let sim = Simulation::new(cfg.clone()).unwrap();
    let err = sim
        .run_with_reference(&mut hold(0.0), &mut Constant(100.0), &mut Trace::new(1))
        .unwrap_err();
    let t_star = 1e4 * cfg.motor.j / (cfg.motor.kt() * 100.0);
    match err {
        SimError::Diverged { time, ref message } => {
            assert!(time >= t_star && time < t_star + 1e-4 + 1e-12, "{time} vs {t_star}");
            assert!(message.contains("omega"), "{message}");
        }
        e => panic!("expected divergence, got {e}"),
    }

    // An infinite command makes the state non-finite within the first sample.
    struct Inf;
    impl PositionController<f64> for Inf {
        fn update(&mut self, _: &Reference<f64>, _: &Measurement<f64>) -> Command<f64> {
            Command { iq_ref: f64::INFINITY, saturated: false, fault: Fault::NONE }
        }
        fn reset(&mut self) {}
        fn telemetry(&self) -> Telemetry<f64> {
            Telemetry::default()
        }
    }
    let err = sim.run_with_reference(&mut hold(0.0), &mut Inf, &mut Trace::new(1)).unwrap_err();
    assert!(matches!(err, SimError::Diverged { time, .. } if (time - 1e-4).abs() < 1e-15), "{err}");
}

#[test]
fn a_controller_fault_stops_the_run_at_that_sample() {
    // The adaptive controller checks |θ_d| ≤ bounds.angle = 1e6 rad: a 2e6 rad reference
    // faults it at the first sample. The run stops at t = 0 with the fault named, in both
    // current modes; the sink saw exactly the faulted row (zero command, fault bit set).
    for current in
        [CurrentMode::Ideal(IdealCurrent::default()), CurrentMode::Dq(DqCurrent::default())]
    {
        let mut cfg = base();
        cfg.current = current;
        cfg.reference = ReferenceConfig::Step { amplitude: 2e6, time: 0.0 };
        let sim = Simulation::new(cfg).unwrap();
        let mut c = sim.controller(0).unwrap();
        let mut tr = Trace::new(1);
        let err = sim.run(&mut c, &mut tr).unwrap_err();
        match &err {
            SimError::ControllerFault { time, fault } => {
                assert_eq!(*time, 0.0);
                assert_eq!(*fault, Fault::ABSURD_INPUT);
                assert_eq!(fault.to_string(), "input beyond bounds");
            }
            e => panic!("expected a controller fault, got {e}"),
        }
        assert!(err.to_string().contains("controller fault at t = 0.000000 s"), "{err}");
        assert_eq!(err.path(), None);
        assert_eq!(tr.len(), 1);
        assert_eq!((tr.iq_ref()[0], tr.fault()[0]), (0.0, Fault::ABSURD_INPUT));
    }
    // A fault later in the run stops it at that sample: a controller faulting at sample 250.
    struct NanAt(u64);
    impl PositionController<f64> for NanAt {
        fn update(&mut self, _: &Reference<f64>, _: &Measurement<f64>) -> Command<f64> {
            self.0 = self.0.saturating_sub(1);
            if self.0 == 0 {
                Command::safe(Fault::NON_FINITE_INPUT | Fault::OVERSPEED)
            } else {
                Command { iq_ref: 0.0, saturated: false, fault: Fault::NONE }
            }
        }
        fn reset(&mut self) {}
        fn telemetry(&self) -> Telemetry<f64> {
            Telemetry::default()
        }
    }
    let sim = Simulation::new(base()).unwrap();
    let mut tr = Trace::new(1);
    let err = sim.run_with_reference(&mut hold(0.0), &mut NanAt(251), &mut tr).unwrap_err();
    let SimError::ControllerFault { time, fault } = err else { panic!("{err}") };
    assert!((time - 250.0 * 1e-4).abs() < 1e-15, "{time}");
    assert_eq!(fault.to_string(), "non-finite input, overspeed");
    assert_eq!(tr.len(), 251);
}

/// A realistic drive scenario: dq currents, current loop with delay, current limit,
/// encoder + PLL, noise on position and currents.
fn noisy_drive(seed: u64) -> pmsm_sim::SimConfig {
    let mut cfg = base();
    cfg.timing.duration = 0.3;
    cfg.current =
        CurrentMode::Dq(DqCurrent { delay: true, limit: Some(11.1), ..DqCurrent::default() });
    cfg.sensors = Sensors::Encoder(EncoderSensor::default());
    cfg.noise.seed = seed;
    cfg.noise.theta = 2e-4;
    cfg.noise.current = 0.02;
    cfg.reference = ReferenceConfig::Step { amplitude: 1.0, time: 0.0 };
    cfg
}

fn c_of(a: &Trace) -> Trace {
    let mut c = a.clone();
    let theta = c.column_mut("theta").unwrap();
    theta[17] = f64::from_bits(theta[17].to_bits() ^ 1);
    c
}

fn pd_trace(cfg: pmsm_sim::SimConfig) -> Trace {
    let sim = Simulation::new(cfg).unwrap();
    let mut tr = Trace::new(1);
    sim.run(&mut Pd { kp: 30.0, kd: 1.0 }, &mut tr).unwrap();
    tr
}

#[test]
fn same_seed_same_trace_different_seed_different_trace() {
    let a = pd_trace(noisy_drive(7));
    let b = pd_trace(noisy_drive(7));
    assert!(a.identical(&b), "same seed must reproduce the trace bit for bit");
    assert!(!a.identical(&c_of(&a)), "identical() must see a one-bit change");
    let c = pd_trace(noisy_drive(8));
    assert_ne!(a.theta_meas(), c.theta_meas(), "anti-test: another seed must give another trace");
    assert_ne!(a.iq(), c.iq());
    // The drive still does its job with either seed: the 1 rad step is reached.
    for tr in [&a, &c] {
        let e = tr.theta_ref().last().unwrap() - tr.theta().last().unwrap();
        assert!(e.abs() < 0.02, "final error {e}");
    }
}

#[test]
fn dq_drive_current_follows_its_command_and_respects_the_limits() {
    let cfg = noisy_drive(1);
    let tr = pd_trace(cfg.clone());
    // The current limit clips i_q* at 11.1 A; the true current follows it within the
    // current-loop bandwidth (1 kHz): a few samples after the command settles.
    // PD asks kp·1 rad = 30 A at t = 0: the row records the clipped command and the clip.
    assert_eq!(tr.iq_ref()[0], 11.1, "the row records the command sent to the current loop");
    assert!(tr.saturated()[0]);
    assert!(
        tr.iq().iter().all(|&i| i.abs() < 11.1 * 1.2),
        "max {}",
        tr.iq().iter().fold(0.0f64, |m, &i| m.max(i.abs()))
    );
    // 2 ms into the step: θ ≈ 0.01 rad, ω ≈ 11 rad/s, PD asks ≈ 19 A, clipped to 11.1 A since
    // t = 0; the current loop (1 kHz bandwidth, τ = 0.16 ms) has followed it.
    let k = 20;
    assert!(
        tr.iq_ref()[..=k].iter().all(|&i| i == 11.1) && tr.saturated()[..=k].iter().all(|&s| s)
    );
    assert!((tr.iq()[k] - 11.1).abs() < 0.5, "iq {} at {}", tr.iq()[k], tr.t()[k]);
    // Voltage vector within V_dc/√3; with the one-sample delay the first applied voltage is 0.
    let vmax = 300.0 / 3f64.sqrt();
    assert!(tr
        .ud()
        .iter()
        .zip(tr.uq())
        .all(|(d, q)| (d * d + q * q).sqrt() <= vmax * (1.0 + 1e-12)));
    assert_eq!((tr.ud()[0], tr.uq()[0]), (0.0, 0.0));
    // The encoder quantises θ: 4096 counts/rev.
    let lsb = std::f64::consts::TAU / 4096.0;
    assert!(tr.theta_meas().iter().all(|&x| ((x / lsb) - (x / lsb).round()).abs() < 1e-6));
}

/// Commands `amp·sin(2π k/100)` at sample k and reports its own limit as active at every
/// 100th sample (where the sine is 0, so the drive limit cannot be the reason).
struct Sine {
    k: u64,
    amp: f64,
}

impl Sine {
    fn at(&self, k: u64) -> f64 {
        self.amp * (std::f64::consts::TAU * k as f64 / 100.0).sin()
    }
}

impl PositionController<f64> for Sine {
    fn update(&mut self, _: &Reference<f64>, _: &Measurement<f64>) -> Command<f64> {
        let c =
            Command { iq_ref: self.at(self.k), saturated: self.k % 100 == 0, fault: Fault::NONE };
        self.k += 1;
        c
    }
    fn reset(&mut self) {
        self.k = 0;
    }
    fn telemetry(&self) -> Telemetry<f64> {
        Telemetry::default()
    }
}

#[test]
fn the_row_records_the_command_after_the_drive_current_limit() {
    // A controller asking up to 10 A through a 5 A drive limit, ideal and dq modes: each row's
    // i_q* is the command actually sent, clamp(10 sin, ±5), and `saturated` is set where
    // either limit clipped it (|10 sin| > 5, or the controller's own flag).
    for current in [
        CurrentMode::Ideal(IdealCurrent { limit: Some(5.0) }),
        CurrentMode::Dq(DqCurrent { limit: Some(5.0), ..DqCurrent::default() }),
    ] {
        let mut cfg = base();
        cfg.timing.duration = 0.1;
        cfg.current = current;
        let sim = Simulation::new(cfg.clone()).unwrap();
        let mut sink = (Trace::new(1), MetricsSink::new(cfg.metrics.clone()));
        let mut c = Sine { k: 0, amp: 10.0 };
        sim.run_with_reference(&mut hold(0.0), &mut c, &mut sink).unwrap();
        let (tr, m) = (sink.0, sink.1.finish());
        assert_eq!(tr.len(), 1000);
        let mut clipped = 0;
        for k in 0..1000u64 {
            let want = c.at(k);
            let i = k as usize;
            assert_eq!(tr.iq_ref()[i], want.clamp(-5.0, 5.0), "row {k}");
            assert!(tr.iq_ref()[i].abs() <= 5.0);
            let sat = want.abs() > 5.0 || k % 100 == 0;
            assert_eq!(tr.saturated()[i], sat, "row {k}");
            clipped += sat as u64;
        }
        // |sin| > 1/2 on 2/3 of a period: rows 9…41 and 59…91 of each 100 (66 rows) plus row 0.
        assert_eq!(clipped, 10 * 67);
        assert_eq!(m.peak_command, 5.0);
        assert!((m.saturated_fraction - 0.67).abs() < 1e-12);
        if matches!(cfg.current, CurrentMode::Ideal(_)) {
            assert_eq!(tr.iq(), tr.iq_ref(), "ideal mode: the current is the command sent");
        }
    }
}

#[test]
fn streaming_metrics_equal_the_metrics_of_the_full_trace() {
    let mut cfg = noisy_drive(3);
    cfg.events =
        vec![Event { time: 0.15, action: Action::Set { param: Param::LoadTorque, value: 1.0 } }];
    cfg.reference = ReferenceConfig::Square { low: 0.0, high: 1.0, period: 0.2 };
    let sim = Simulation::new(cfg.clone()).unwrap();
    let mut sink = (Trace::new(1), MetricsSink::new(cfg.metrics.clone()));
    sim.run(&mut Pd { kp: 30.0, kd: 1.0 }, &mut sink).unwrap();
    let streamed = sink.1.finish();
    let replayed = Metrics::from_trace(&sink.0, &cfg.metrics);
    assert_eq!(streamed, replayed);
    // Square 0 ↔ 1 rad, period 0.2 s, from a rotor at 0: steps at 0, 0.1 and 0.2 s.
    assert_eq!(streamed.steps.len(), 3);
    assert_eq!(streamed.events.len(), 1);
    // And a decimated trace keeps every 10th row at t = 10·i·Ts.
    let mut tr = Trace::new(10);
    sim.run(&mut Pd { kp: 30.0, kd: 1.0 }, &mut tr).unwrap();
    assert_eq!(tr.len(), 300);
    assert_eq!(tr.t()[7], 70.0 * 1e-4);
    assert_eq!(tr.theta()[7], sink.0.theta()[70]);
}

#[test]
fn paper_fig3_adaptive_run_stays_finite_and_tracks() {
    // Paper mode (SPEC §3): ideal current source, square 0 → 4 rad period 2 s, T_L = 2 N·m
    // at 0.5 s, B → 5B at 2.5 s, adaptive two-phase VSC with the paper's gains.
    let mut cfg = base();
    cfg.controllers = vec![ControllerConfig::paper_adaptive()];
    cfg.events = vec![
        Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
        Event { time: 2.5, action: Action::Scale { param: Param::B, factor: 5.0 } },
    ];
    let sim = Simulation::new(cfg).unwrap();
    let (tr, m) = sim.run_trace(0).unwrap();
    assert_eq!(tr.len(), 40_000);
    assert!(tr.theta().iter().chain(tr.iq_ref()).chain(tr.e_hat()).all(|x| x.is_finite()));
    // Four steps (0, 1, 2, 3 s), each settled to 2 % within 0.2 s (on s = 0, e decays with
    // 1/C = 10 ms). Under the 2 N·m load the K₃s term carries it: i_q ≈ T_L/K_t = 2.97 A
    // needs s ≈ 2.97/K₃ ≈ 0.6 rad/s, e ≈ s/C ≈ 6 mrad, less what Ê (≈ 0.255·|s| A/s) has
    // grown to: the final error is a few mrad, not zero.
    assert_eq!(m.steps.len(), 4, "{:?}", m.steps);
    for s in &m.steps {
        assert!(s.settling_time.is_some_and(|t| t < 0.2), "{s:?}");
        assert!(s.overshoot < 5.0, "{s:?}");
    }
    let e_ss = 2.0 / cfg_kt() / (5.0 * 100.0);
    assert!(m.final_error < e_ss && m.final_error > 0.2 * e_ss, "{} vs {e_ss}", m.final_error);
    // Ê starts at 0 and only grows (no safeguards).
    assert!(tr.e_hat().windows(2).all(|w| w[1] >= w[0]));
    assert!(m.e_hat_end.unwrap() > 0.0);
    // The 2 N·m load step is rejected: peak deviation below 0.05 rad and recovered.
    assert_eq!(m.events.len(), 2);
    assert!(m.events[0].peak_deviation < 0.05, "{:?}", m.events[0]);
    println!("{m:#?}");
}

fn cfg_kt() -> f64 {
    pmsm_sim::MotorParams::table1().kt()
}

#[test]
fn trace_rows_carry_the_sliding_mode_terms_whose_sum_is_the_command_before_the_limit() {
    // Adaptive two-phase VSC with a 5 A output limit on a 0 → 4 rad step: the first
    // samples ask for K₃·C·4 = 5·100·4 = 2000 A and are clipped. On every row the reported terms must
    // sum to the command before the limit (eq. 42: u = u_eq + Ê sgn(s) + K₃ s): equal to
    // the sent i_q* where not clipped, beyond ±5 A with the same sign where clipped.
    let mut cfg = base();
    cfg.timing.duration = 0.3;
    let mut smc = pmsm_control::SlidingModeConfig::paper_adaptive();
    assert_eq!((smc.k, smc.c), (5.0, 100.0));
    smc.limit.max = 5.0;
    cfg.controllers =
        vec![ControllerConfig::new("adaptive", pmsm_sim::ControllerLaw::SlidingMode(smc))];
    let (tr, _) = Simulation::new(cfg.clone()).unwrap().run_trace(0).unwrap();
    let (mut clipped, mut free) = (0, 0);
    for r in tr.rows() {
        let u = r.u_eq + r.u_sw + r.u_ks;
        assert!(u.is_finite(), "{r:?}");
        // u_sw = Ê sgn(s), u_ks = K₃ s with K₃ = 5 (eq. 42), from the reported s and Ê.
        assert_eq!(r.u_sw, r.e_hat * pmsm_control::sgn(r.s), "{r:?}");
        assert!((r.u_ks - 5.0 * r.s).abs() <= 1e-9 * r.u_ks.abs(), "{r:?}");
        if r.saturated {
            clipped += 1;
            assert!(u.abs() > 5.0 && r.iq_ref == 5.0 * u.signum(), "{r:?}");
        } else {
            free += 1;
            assert!((u - r.iq_ref).abs() <= 1e-9 * (1.0 + u.abs()), "{r:?}");
        }
    }
    assert!(clipped > 0 && free > 0, "{clipped} clipped, {free} free");
    // A controller without these terms leaves the columns NaN.
    cfg.controllers = vec![ControllerConfig::new(
        "pid",
        pmsm_sim::ControllerLaw::Pid(pmsm_control::PidConfig::default()),
    )];
    let (tr, _) = Simulation::new(cfg).unwrap().run_trace(0).unwrap();
    assert!(tr.u_eq().iter().chain(tr.u_sw()).chain(tr.u_ks()).all(|x| x.is_nan()));
}
