//! Scheduled changes of the plant: load torque and parameter steps (paper §5: T_L at 0.5 s,
//! B → 5B at 2.5 s; J → 10J, B → 10B, T_L 2 → 3 N·m at 1.5 s).
//!
//! **Timing:** an event with `time = t_e` takes effect at the first position-sample tick
//! `k` with `k·T_s ≥ t_e`, i.e. `k = ⌈t_e/T_s⌉`, where a `t_e` within `1e-9·T_s` of a tick
//! counts as on it (so 0.5 s at T_s = 100 µs lands at k = 5000 despite rounding). It is
//! applied before the plant is sampled at that tick, so the plant runs with the new value
//! over `[k·T_s, (k+1)·T_s)` and row `k` of the trace already shows it. Events never land
//! between samples.

use crate::error::{check, SimError};
use crate::plant::PlantParams;
use serde::{Deserialize, Serialize};

/// One scheduled event. TOML:
/// `[[events]] time = 0.5, action = { kind = "set", param = "load_torque", value = 2.0 }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When, s (finite, ≥ 0); see the module docs for the tick it lands on.
    pub time: f64,
    /// What changes.
    pub action: Action,
}

/// A change of one plant quantity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Action {
    /// Set `param` to `value` (in the parameter's unit).
    Set {
        /// Which quantity.
        param: Param,
        /// New value, in the unit of `param`.
        value: f64,
    },
    /// Multiply `param` by `factor` (dimensionless).
    Scale {
        /// Which quantity.
        param: Param,
        /// Multiplier.
        factor: f64,
    },
}

/// A plant quantity an event can change.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Load torque T_L, N·m.
    LoadTorque,
    /// Inertia J, kg·m² (must stay > 0).
    J,
    /// Viscous damping B, N·m·s/rad (must stay ≥ 0).
    B,
    /// Stator resistance R, Ω (must stay > 0).
    R,
    /// Both inductances L_d and L_q, H (must stay > 0): `set` sets both to `value`, `scale`
    /// scales both.
    L,
    /// Magnet flux linkage λ_af, Wb (must stay ≥ 0).
    LambdaAf,
}

impl Param {
    /// Its value in `p` (L: L_d, which an event keeps equal to L_q's scale).
    fn get(self, p: &PlantParams) -> f64 {
        match self {
            Param::LoadTorque => p.load_torque,
            Param::J => p.j,
            Param::B => p.b,
            Param::R => p.r,
            Param::L => p.ld.max(p.lq),
            Param::LambdaAf => p.lambda_af,
        }
    }

    /// Its symbol in messages.
    fn symbol(self) -> &'static str {
        match self {
            Param::LoadTorque => "T_L",
            Param::J => "J",
            Param::B => "B",
            Param::R => "R",
            Param::L => "L",
            Param::LambdaAf => "lambda_af",
        }
    }
}

impl Action {
    /// Applies the action to the plant parameters.
    pub fn apply(&self, p: &mut PlantParams) {
        let f = |old: f64| match *self {
            Action::Set { value, .. } => value,
            Action::Scale { factor, .. } => old * factor,
        };
        let param = match *self {
            Action::Set { param, .. } | Action::Scale { param, .. } => param,
        };
        match param {
            Param::LoadTorque => p.load_torque = f(p.load_torque),
            Param::J => p.j = f(p.j),
            Param::B => p.b = f(p.b),
            Param::R => p.r = f(p.r),
            Param::L => {
                p.ld = f(p.ld);
                p.lq = f(p.lq);
            }
            Param::LambdaAf => p.lambda_af = f(p.lambda_af),
        }
    }
}

/// The tick an event at `time` lands on: `⌈time/T_s⌉` with a 1e-9-tick tolerance.
pub fn event_tick(time: f64, ts: f64) -> u64 {
    let x = time / ts;
    (x - 1e-9).ceil().max(0.0) as u64
}

/// Validates every event and that the parameters stay physical when they are applied in
/// time order (stable for equal times: file order). Returns the events sorted by tick, with
/// their index in the file.
pub fn schedule(
    events: &[Event],
    ts: f64,
    base: &PlantParams,
) -> Result<Vec<(u64, usize)>, SimError> {
    for (i, e) in events.iter().enumerate() {
        check::non_negative(&format!("events[{i}].time"), e.time)?;
        match e.action {
            Action::Set { value, .. } => {
                check::finite(&format!("events[{i}].action.value"), value)?
            }
            Action::Scale { factor, .. } => {
                check::finite(&format!("events[{i}].action.factor"), factor)?
            }
        };
    }
    let mut order: Vec<(u64, usize)> =
        events.iter().enumerate().map(|(i, e)| (event_tick(e.time, ts), i)).collect();
    order.sort_by_key(|&(k, i)| (k, i));
    let mut p = base.clone();
    // Where each quantity's current value came from: the scenario key of its base value
    // until an event sets it. A scale that overflows is blamed there: `motor.b = 1e308`
    // scaled by 5 is an infinite B that the motor's value caused, not the factor.
    // Indexed by `Param as usize` (declaration order).
    let mut origin: [String; 6] =
        ["load.torque", "motor.j", "motor.b", "motor.r", "motor.ld", "motor.lambda_af"]
            .map(String::from);
    for &(_, i) in &order {
        let e = &events[i];
        let (param, key) = match e.action {
            Action::Set { param, .. } => (param, "value"),
            Action::Scale { param, .. } => (param, "factor"),
        };
        let path = format!("events[{i}].action.{key}");
        let before = param.get(&p);
        e.action.apply(&mut p);
        let after = param.get(&p);
        let from = &mut origin[param as usize];
        if let (false, Action::Scale { factor, .. }) = (after.is_finite(), e.action) {
            // `before` and the factor are finite (checked above), so the product overflowed.
            let at = match (param, from.as_str()) {
                (Param::L, "motor.ld") if p.ld.is_finite() => "motor.lq".to_string(),
                _ => from.clone(),
            };
            return Err(SimError::invalid(
                at,
                format!(
                    "{} = {} overflows to {after} when events[{i}] scales it by {}",
                    param.symbol(),
                    pmsm_control::Short(before),
                    pmsm_control::Short(factor),
                ),
            ));
        }
        if let Action::Set { .. } = e.action {
            *from = path.clone();
        }
        let bad =
            |what: &str, v: f64| Err(SimError::invalid(&path, format!("would make {what} = {v}")));
        if !(p.j > 0.0) {
            return bad("J (must stay > 0)", p.j);
        }
        if !(p.b >= 0.0) {
            return bad("B (must stay >= 0)", p.b);
        }
        if !(p.r > 0.0) {
            return bad("R (must stay > 0)", p.r);
        }
        if !(p.ld > 0.0 && p.lq > 0.0) {
            return bad("L_d, L_q (must stay > 0)", p.ld.min(p.lq));
        }
        if !(p.lambda_af >= 0.0) {
            return bad("lambda_af (must stay >= 0)", p.lambda_af);
        }
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Friction, MotorParams};

    #[test]
    fn ticks_round_to_the_next_sample_with_tolerance() {
        assert_eq!(event_tick(0.5, 1e-4), 5000);
        assert_eq!(event_tick(0.0, 1e-4), 0);
        assert_eq!(event_tick(0.50001, 1e-4), 5001);
        assert_eq!(event_tick(0.49999, 1e-4), 5000);
        assert_eq!(event_tick(2.5, 1e-4), 25000);
    }

    #[test]
    fn actions_by_hand_and_validation_names_the_event() {
        let base = PlantParams::new(&MotorParams::table1(), Friction::None, 0.0);
        let mut p = base.clone();
        Action::Scale { param: Param::B, factor: 5.0 }.apply(&mut p);
        assert!((p.b - 5.0 * 0.093e-3).abs() < 1e-15);
        Action::Set { param: Param::L, value: 1e-3 }.apply(&mut p);
        assert_eq!((p.ld, p.lq), (1e-3, 1e-3));
        let evs = vec![
            Event { time: 1.0, action: Action::Set { param: Param::LoadTorque, value: 2.0 } },
            Event { time: 0.5, action: Action::Scale { param: Param::J, factor: 0.0 } },
        ];
        let e = schedule(&evs, 1e-4, &base).unwrap_err();
        assert_eq!(e.path(), Some("events[1].action.factor"));
        let evs = vec![Event {
            time: -1.0,
            action: Action::Set { param: Param::LoadTorque, value: 2.0 },
        }];
        assert_eq!(schedule(&evs, 1e-4, &base).unwrap_err().path(), Some("events[0].time"));
    }

    #[test]
    fn an_overflowing_scale_is_blamed_on_where_the_value_came_from() {
        // motor.b = 1e308 scaled by 5: B = inf, caused by the motor's value (issue 10: it was
        // reported as `events[1].action.factor` = NaN).
        let motor = MotorParams { b: 1e308, ..MotorParams::table1() };
        let base = PlantParams::new(&motor, Friction::None, 0.0);
        let scale = |param, factor| Action::Scale { param, factor };
        let set = |param, value| Action::Set { param, value };
        let evs = vec![
            Event { time: 0.5, action: set(Param::LoadTorque, 2.0) },
            Event { time: 2.5, action: scale(Param::B, 5.0) },
        ];
        let e = schedule(&evs, 1e-4, &base).unwrap_err();
        assert_eq!(e.path(), Some("motor.b"), "{e}");
        let text = e.to_string();
        assert!(text.contains("B = 1e308 overflows to inf when events[1] scales it by 5"), "{e}");
        assert!(!text.contains("NaN"), "{e}");
        // A value set by an earlier event is blamed on that event; L on the inductance that
        // overflowed; every quantity is checked (L and lambda_af were not).
        let base = PlantParams::new(&MotorParams::table1(), Friction::None, 0.0);
        let evs = vec![
            Event { time: 0.1, action: set(Param::J, 1e300) },
            Event { time: 0.2, action: scale(Param::J, 1e10) },
        ];
        assert_eq!(schedule(&evs, 1e-4, &base).unwrap_err().path(), Some("events[0].action.value"));
        let motor = MotorParams { lq: 1e308, ..MotorParams::table1() };
        let base = PlantParams::new(&motor, Friction::None, 0.0);
        let evs = vec![Event { time: 0.1, action: scale(Param::L, 10.0) }];
        assert_eq!(schedule(&evs, 1e-4, &base).unwrap_err().path(), Some("motor.lq"));
        let motor = MotorParams { lambda_af: 1e308, ..MotorParams::table1() };
        let base = PlantParams::new(&motor, Friction::None, 1e308);
        for (param, at) in
            [(Param::LambdaAf, "motor.lambda_af"), (Param::LoadTorque, "load.torque")]
        {
            let evs = vec![Event { time: 0.1, action: scale(param, -3.0) }];
            assert_eq!(schedule(&evs, 1e-4, &base).unwrap_err().path(), Some(at));
        }
    }
}
