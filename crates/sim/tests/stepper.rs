//! `Stepper`: driven one sample at a time it reproduces `Simulation::run` row for row (both
//! current modes, with events, friction, encoder, noise and the supervisor), and its host
//! inputs (reference override, extra load torque, command override) act exactly like the
//! scenario features they stand in for.

use pmsm_control::{Reference, ReferenceGenerator};
use pmsm_sim::{
    Action, CommandOverride, Event, Param, Row, SimConfig, SimError, Simulation, Sink, StepInput,
    Stepper,
};

/// Keeps every row.
#[derive(Default)]
struct Rows(Vec<Row>);

impl Sink for Rows {
    fn record(&mut self, row: &Row) {
        self.0.push(*row);
    }
}

fn scenario(text: &str, duration: f64) -> Simulation {
    let mut cfg: SimConfig = toml::from_str(text).unwrap();
    cfg.timing.duration = duration;
    Simulation::new(cfg).unwrap()
}

/// Paper mode: ideal current source, square reference, T_L step at 0.5 s, B → 5B at 2.5 s.
fn fig3(duration: f64) -> Simulation {
    scenario(include_str!("../../../scenarios/fig3.toml"), duration)
}

/// Drive mode: dq current loops, stick-slip friction, encoder + PLL, noise, supervisor.
fn fig3_drive(duration: f64) -> Simulation {
    scenario(include_str!("../../../scenarios/fig3-drive.toml"), duration)
}

/// Bitwise row equality (NaN = NaN, as in the ud/uq columns of ideal mode): `{:?}` prints
/// every f64 as its shortest round-trip form.
fn assert_rows_eq(a: &[Row], b: &[Row]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "row {}", x.k);
    }
}

/// The run of controller `i` through `Simulation::run`.
fn run_rows(sim: &Simulation, i: usize) -> Vec<Row> {
    let mut rows = Rows::default();
    sim.run(&mut sim.controller(i).unwrap(), &mut rows).unwrap();
    rows.0
}

/// Steps controller `i` through the whole scenario with `input(k)`.
fn step_rows(
    sim: &Simulation,
    i: usize,
    reference: impl FnMut(f64) -> Reference<f64>,
    input: impl Fn(u64) -> StepInput,
) -> Vec<Row> {
    let mut st = Stepper::new(sim, sim.controller(i).unwrap(), reference).unwrap();
    let mut rows = Rows::default();
    for k in 0..sim.config().n_ticks() {
        assert_eq!(st.tick(), k);
        let row = *st.step(&input(k), &mut rows).unwrap();
        assert_eq!(format!("{row:?}"), format!("{:?}", st.row()));
        assert_eq!(st.time(), (k + 1) as f64 * sim.config().timing.ts);
    }
    rows.0
}

#[test]
fn a_stepper_run_equals_simulation_run_row_for_row_in_both_modes_and_previews_its_inputs() {
    for (sim, i) in [(fig3(3.0), 3), (fig3(3.0), 0), (fig3_drive(3.0), 3), (fig3_drive(3.0), 0)] {
        let expected = run_rows(&sim, i);
        assert_eq!(expected.len(), 30_000);
        assert!(expected.iter().filter(|r| r.event).count() == 2, "both events inside");
        let mut st =
            Stepper::new(&sim, sim.controller(i).unwrap(), sim.reference().unwrap()).unwrap();
        let mut rows = Rows::default();
        let g = sim.reference().unwrap();
        for _ in 0..sim.config().n_ticks() {
            // What the controller will see, read before the step without disturbing it
            // (drive mode: encoder, PLL and seeded noise, whose state must not advance).
            let (theta_m, omega_m) = st.next_measurement();
            let r = st.next_reference();
            let row = *st.step(&StepInput::default(), &mut rows).unwrap();
            assert_eq!([theta_m, omega_m], [row.theta_meas, row.omega_meas], "k = {}", row.k);
            assert_eq!([r.theta, r.omega], [row.theta_ref, row.omega_ref], "k = {}", row.k);
            assert_eq!(r.alpha, g.at(row.t).alpha, "k = {}", row.k);
        }
        assert_rows_eq(&rows.0, &expected);
        // The state it exposes is the one the rows continue from.
        let end = sim.run(&mut sim.controller(i).unwrap(), &mut pmsm_sim::NullSink).unwrap();
        assert_eq!(st.state(), end.state);
        assert_eq!(st.params(), &end.params);
    }
}

#[test]
fn a_reference_override_replaces_the_source_which_is_then_not_evaluated() {
    for sim in [fig3(1.0), fig3_drive(1.0)] {
        let expected = run_rows(&sim, 3);
        let g = ReferenceGenerator::new(sim.config().reference).unwrap();
        let ts = sim.config().timing.ts;
        let never = |_t: f64| -> Reference<f64> { panic!("the override replaces the source") };
        let got = step_rows(&sim, 3, never, |k| StepInput {
            reference: Some(g.at(k as f64 * ts)),
            ..StepInput::default()
        });
        assert_rows_eq(&got, &expected);
    }
}

#[test]
fn an_extra_load_torque_acts_like_the_scenario_load_event() {
    // fig3 applies T_L = 2 N·m from t = 0.5 s (tick 5000) by an event; the same scenario
    // without that event, with the host adding 2 N·m from tick 5000, gives the same rows
    // (only the `event` flag of tick 5000 differs).
    for text in [
        include_str!("../../../scenarios/fig3.toml"),
        include_str!("../../../scenarios/fig3-drive.toml"),
    ] {
        let with_event = scenario(text, 1.0);
        let mut cfg = with_event.config().clone();
        let load =
            Event { time: 0.5, action: Action::Set { param: Param::LoadTorque, value: 2.0 } };
        assert_eq!(cfg.events[0], load);
        cfg.events.remove(0);
        let without = Simulation::new(cfg).unwrap();
        let expected = run_rows(&with_event, 3);
        let g = without.reference().unwrap();
        let mut got = step_rows(
            &without,
            3,
            |t| g.at(t),
            |k| StepInput {
                load_torque: if k >= 5000 { 2.0 } else { 0.0 },
                ..StepInput::default()
            },
        );
        assert!(expected[5000].event && !got[5000].event);
        got[5000].event = true;
        assert_rows_eq(&got, &expected);
    }
}

#[test]
fn a_command_override_replaces_or_offsets_the_controller_output() {
    // Replace with what a twin controller fed the same samples commands → the same run.
    // Add a residual of +1 A → the drive sees the controller's command + 1 A, and the plant
    // differs from the unperturbed run.
    let sim = fig3(0.2);
    let expected = run_rows(&sim, 3);
    let g = sim.reference().unwrap();
    let got = step_rows(
        &sim,
        3,
        |t| g.at(t),
        |k| StepInput {
            command: CommandOverride::Replace(expected[k as usize].iq_ref),
            ..StepInput::default()
        },
    );
    assert_rows_eq(&got, &expected);
    let mut st = Stepper::new(&sim, sim.controller(3).unwrap(), sim.reference().unwrap()).unwrap();
    let mut twin = sim.controller(3).unwrap();
    for k in 0..100u64 {
        let input = StepInput { command: CommandOverride::Add(1.0), ..StepInput::default() };
        let before = st.state();
        let row = *st.step(&input, &mut pmsm_sim::NullSink).unwrap();
        // The twin sees the same measurement (ideal sensors, no noise in fig3).
        let m =
            pmsm_control::Measurement { theta: before.theta, omega: before.omega, currents: None };
        let own = pmsm_control::PositionController::update(&mut twin, &g.at(k as f64 * 1e-4), &m);
        assert_eq!(row.iq_ref, own.iq_ref + 1.0, "tick {k}");
    }
    assert!(st.state().theta != expected[100].theta);
}

#[test]
fn after_an_error_the_stepper_stays_halted_with_that_error() {
    let mut cfg: SimConfig = toml::from_str(include_str!("../../../scenarios/fig3.toml")).unwrap();
    cfg.limits.omega = 1.0; // the first move exceeds 1 rad/s within a few samples
    let sim = Simulation::new(cfg).unwrap();
    let mut st = Stepper::new(&sim, sim.controller(3).unwrap(), sim.reference().unwrap()).unwrap();
    let err = loop {
        if let Err(e) = st.step(&StepInput::default(), &mut pmsm_sim::NullSink) {
            break e;
        }
    };
    assert!(matches!(err, SimError::Diverged { .. }), "{err:?}");
    let k = st.tick();
    assert_eq!(st.step(&StepInput::default(), &mut pmsm_sim::NullSink).unwrap_err(), err);
    assert_eq!(st.tick(), k);
    assert_eq!(st.halted(), Some(&err));
}
