//! The drive's supervisor in the loop (`[supervisor]`): a trip forces the safe command and
//! stops the run with a controller fault naming the trip, at the sample where it happens.

mod common;

use common::{base, hold, Constant};
use pmsm_control::SupervisorConfig;
use pmsm_sim::{SimError, Simulation, Trace};

fn supervised(s: SupervisorConfig<f64>) -> Simulation {
    let mut cfg = base();
    cfg.timing.duration = 0.5;
    cfg.supervisor = Some(s);
    Simulation::new(cfg).unwrap()
}

#[test]
fn following_error_trips_at_the_first_sample() {
    let s = SupervisorConfig { max_following_error: 0.5, ..SupervisorConfig::default() };
    let err = supervised(s)
        .run_with_reference(&mut hold(1.0), &mut Constant(0.0), &mut Trace::new(1))
        .unwrap_err();
    match err {
        SimError::ControllerFault { time, fault } => {
            let message = fault.to_string();
            assert_eq!(time, 0.0);
            assert!(message.contains("following error"), "{message}");
        }
        other => panic!("expected a controller fault, got {other}"),
    }
}

#[test]
fn overspeed_trips_when_the_speed_crosses_the_bound() {
    // Constant 5 A from rest, Table 1 motor, no load: ω(t) = (a/β)(1 − e^{−βt}) with
    // a = K_t·5/J and β = B/J (paper eqs. 9, 11). The supervisor sees ω at t = k·T_s, so it
    // trips at the first sample with ω > 50 rad/s.
    let s = SupervisorConfig { max_speed: 50.0, ..SupervisorConfig::default() };
    let sim = supervised(s);
    let (j, b, kt): (f64, f64, f64) = (1.32e-3, 0.093e-3, 1.5 * 2.0 * 0.2244);
    let (a, beta) = (kt * 5.0 / j, b / j);
    let t_cross = -(1.0 - 50.0 * beta / a).ln() / beta;
    let ts = sim.config().timing.ts;
    let expected = (t_cross / ts).floor() * ts + ts;
    let mut trace = Trace::new(1);
    let err = sim.run_with_reference(&mut hold(0.0), &mut Constant(5.0), &mut trace).unwrap_err();
    match err {
        SimError::ControllerFault { time, fault } => {
            let message = fault.to_string();
            assert!((time - expected).abs() < 0.5 * ts, "tripped at {time}, expected {expected}");
            assert!(message.contains("overspeed"), "{message}");
        }
        other => panic!("expected a controller fault, got {other}"),
    }
    // The tripped sample is the last row: safe command, fault bit set.
    assert_eq!(trace.iq_ref().last(), Some(&0.0));
    assert!(!trace.fault().last().unwrap().is_none());
}

#[test]
fn without_a_trip_the_run_finishes() {
    let sim = supervised(SupervisorConfig::default());
    // 0.01 A from rest: θ(0.5 s) ≈ 0.64 rad and ω ≈ 2.6 rad/s, inside the default bounds.
    sim.run_with_reference(&mut hold(0.0), &mut Constant(0.01), &mut Trace::new(1)).unwrap();
    // The bounds are validated with the scenario.
    let mut cfg = base();
    cfg.supervisor = Some(SupervisorConfig { max_speed: -1.0, ..SupervisorConfig::default() });
    let e = Simulation::new(cfg).unwrap_err();
    assert_eq!(e.path(), Some("supervisor.max_speed"), "{e}");
}
