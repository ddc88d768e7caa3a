//! Sensor faults: what reaches the controller and the supervisor when the position/speed
//! measurement is lost, frozen, stuck or late. TOML array `[[sensor_faults]]`, each entry
//! tagged by `kind`:
//!
//! ```toml
//! [[sensor_faults]]      # each sample in the window is lost with probability p (seeded)
//! kind = "drop"
//! probability = 0.01
//! seed = 7
//! start = 0.0            # s (default 0)
//! duration = 4.0         # s (default: to the end of the run)
//!
//! [[sensor_faults]]      # no new sample arrives: the last one is repeated, marked stale
//! kind = "freeze"
//! start = 1.2
//! duration = 0.005
//!
//! [[sensor_faults]]      # the value stays at the last good one but is reported fresh
//! kind = "stuck"
//! start = 2.0
//! duration = 0.01
//!
//! [[sensor_faults]]      # the delivered sample is `samples` position samples old
//! kind = "delay"
//! samples = 3
//! ```
//!
//! The faults act on the measurement (θ_m, ω_m) as *delivered* to the controllers and the
//! drive's supervisor, after the encoder and its speed estimator (a lost or late frame on
//! the sensor link; the sensor itself keeps sampling). Per position sample k:
//!
//! 1. the sensed value `y[k]` is kept in a history; with an active `delay` of n samples the
//!    candidate is `y[k − n]` (`y[0]` while k < n);
//! 2. an active `freeze`, or a `drop` whose seeded draw (`uniform < probability`) falls in
//!    this sample, delivers the last delivered value again and tells the supervisor the
//!    sample is **not fresh** (its watchdog counts it);
//! 3. else an active `stuck` delivers the last delivered value again as **fresh** (a stuck
//!    sensor the watchdog cannot see);
//! 4. else the candidate is delivered (fresh) and becomes the last delivered value.
//!
//! A window `[start, start + duration)` covers the samples with
//! [`crate::events::event_tick`]`(start) ≤ k < event_tick(start + duration)`, the same
//! rounding as events. Each `drop` has its own random stream ([`crate::rng::Rng`] seeded by
//! its `seed`, drawn only inside its window), so adding a fault changes no noise stream.

use crate::error::{check, SimError};
use crate::events::event_tick;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// Longest `delay`, samples (the history is allocated once, at construction).
pub const MAX_DELAY_SAMPLES: u32 = 10_000;

/// One sensor fault. TOML `[[sensor_faults]]` with `kind = "drop" | "freeze" | "stuck" |
/// "delay"` (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorFault {
    /// Samples lost at random (seeded): the last value is repeated, marked stale.
    Drop(DropFault),
    /// No new sample for the whole window: the last value is repeated, marked stale.
    Freeze(Window),
    /// The value is stuck at the last good one for the window, still marked fresh.
    Stuck(Window),
    /// The delivered sample is `samples` position samples old (marked fresh).
    Delay(DelayFault),
}

/// The time window of a fault. TOML keys `start`, `duration`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Window {
    /// Start, s (finite, ≥ 0). Default 0.
    pub start: f64,
    /// Length, s (> 0); absent = to the end of the run.
    pub duration: Option<f64>,
}

/// Random sample drops.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DropFault {
    /// Probability that a sample in the window is lost, in [0, 1]. Default 0.
    pub probability: f64,
    /// Seed of this fault's random stream. Default 0.
    pub seed: u64,
    /// Start, s (finite, ≥ 0). Default 0.
    pub start: f64,
    /// Length, s (> 0); absent = to the end of the run.
    pub duration: Option<f64>,
}

/// A late measurement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DelayFault {
    /// Age of the delivered sample, position samples, in [1, 10000]. Default 1.
    pub samples: u32,
    /// Start, s (finite, ≥ 0). Default 0.
    pub start: f64,
    /// Length, s (> 0); absent = to the end of the run.
    pub duration: Option<f64>,
}

impl Default for DelayFault {
    fn default() -> Self {
        Self { samples: 1, start: 0.0, duration: None }
    }
}

impl SensorFault {
    /// `(start, duration)` of its window.
    fn window(&self) -> (f64, Option<f64>) {
        match self {
            SensorFault::Drop(d) => (d.start, d.duration),
            SensorFault::Freeze(w) | SensorFault::Stuck(w) => (w.start, w.duration),
            SensorFault::Delay(d) => (d.start, d.duration),
        }
    }

    /// Checks the fault's values; errors are under `prefix` (`"sensor_faults[i]"`).
    pub fn validate(&self, prefix: &str) -> Result<(), SimError> {
        let (start, duration) = self.window();
        check::non_negative(&format!("{prefix}.start"), start)?;
        if let Some(d) = duration {
            check::positive(&format!("{prefix}.duration"), d)?;
            check::finite(&format!("{prefix}.duration"), start + d)?;
        }
        match self {
            SensorFault::Drop(d) => {
                check::in_range(&format!("{prefix}.probability"), d.probability, 0.0, 1.0)?;
            }
            SensorFault::Delay(d) => {
                if !(1..=MAX_DELAY_SAMPLES).contains(&d.samples) {
                    return Err(SimError::invalid(
                        format!("{prefix}.samples"),
                        format!(
                            "must be an integer in [1, {MAX_DELAY_SAMPLES}], got {}",
                            d.samples
                        ),
                    ));
                }
            }
            SensorFault::Freeze(_) | SensorFault::Stuck(_) => {}
        }
        Ok(())
    }
}

/// What a fault does while active.
#[derive(Clone, Debug)]
enum Effect {
    Drop { p: f64, rng: Rng },
    Freeze,
    Stuck,
    Delay(usize),
}

/// One fault at run time: its window in ticks and its effect.
#[derive(Clone, Debug)]
struct Active {
    from: u64,
    to: u64,
    effect: Effect,
}

/// The run-time state of the faults of one run (no allocation after construction).
#[derive(Clone, Debug)]
pub(crate) struct FaultState {
    faults: Vec<Active>,
    /// Ring buffer of the sensed (θ, ω), `len` = the longest delay + 1 (1 without delay).
    history: Vec<(f64, f64)>,
    /// The last delivered (θ, ω); `None` before the first sample.
    last: Option<(f64, f64)>,
}

impl FaultState {
    /// The faults of a validated scenario at sample period `ts`; `None` without faults.
    pub(crate) fn new(faults: &[SensorFault], ts: f64) -> Option<Self> {
        if faults.is_empty() {
            return None;
        }
        let mut longest = 0usize;
        let faults = faults
            .iter()
            .map(|f| {
                let (start, duration) = f.window();
                let from = event_tick(start, ts);
                let to = duration.map_or(u64::MAX, |d| event_tick(start + d, ts));
                let effect = match f {
                    SensorFault::Drop(d) => {
                        Effect::Drop { p: d.probability, rng: Rng::new(d.seed) }
                    }
                    SensorFault::Freeze(_) => Effect::Freeze,
                    SensorFault::Stuck(_) => Effect::Stuck,
                    SensorFault::Delay(d) => {
                        longest = longest.max(d.samples as usize);
                        Effect::Delay(d.samples as usize)
                    }
                };
                Active { from, to, effect }
            })
            .collect();
        Some(Self { faults, history: vec![(0.0, 0.0); longest + 1], last: None })
    }

    /// The measurement delivered at sample `k` for the sensed `(θ, ω)`, and whether it is
    /// fresh (the steps of the [module docs](self)).
    pub(crate) fn deliver(&mut self, k: u64, sensed: (f64, f64)) -> ((f64, f64), bool) {
        let n = self.history.len();
        let slot = |j: u64| (j % n as u64) as usize;
        self.history[slot(k)] = sensed;
        if k == 0 {
            self.history.fill(sensed); // y[k − n] = y[0] while k < n
        }
        let (mut delay, mut stale, mut stuck) = (0usize, false, false);
        for f in &mut self.faults {
            if k < f.from || k >= f.to {
                continue;
            }
            match &mut f.effect {
                Effect::Drop { p, rng } => stale |= rng.uniform() < *p,
                Effect::Freeze => stale = true,
                Effect::Stuck => stuck = true,
                Effect::Delay(d) => delay = delay.max(*d),
            }
        }
        let candidate = self.history[slot(k + n as u64 - delay as u64)];
        match self.last {
            Some(last) if stale => (last, false),
            Some(last) if stuck => (last, true),
            // A stale first sample: nothing was ever delivered; the sensor's value is
            // used, still marked stale.
            _ => {
                self.last = Some(candidate);
                (candidate, !stale)
            }
        }
    }
}

/// The dynamic state of the faults (for FMU states: `fmi2GetFMUstate` and the serialised
/// form): each drop fault's generator, the delay ring and the last delivered sample. The
/// fault windows and effects are configuration, rebuilt from the scenario.
impl pmsm_control::Stateful for FaultState {
    fn visit_state(&mut self, v: &mut dyn pmsm_control::StateVisitor) {
        for f in &mut self.faults {
            if let Effect::Drop { rng, .. } = &mut f.effect {
                pmsm_control::Stateful::visit_state(rng, v);
            }
        }
        for (theta, omega) in &mut self.history {
            v.real("sensor_faults.history.theta", theta);
            v.real("sensor_faults.history.omega", omega);
        }
        let mut has_last = self.last.is_some();
        let (mut theta, mut omega) = self.last.unwrap_or((0.0, 0.0));
        v.flag("sensor_faults.has_last", &mut has_last);
        v.real("sensor_faults.last.theta", &mut theta);
        v.real("sensor_faults.last.omega", &mut omega);
        self.last = has_last.then_some((theta, omega));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(faults: &[SensorFault], n: u64) -> Vec<((f64, f64), bool)> {
        let mut s = FaultState::new(faults, 1e-3).unwrap();
        (0..n).map(|k| s.deliver(k, (k as f64, -(k as f64)))).collect()
    }

    #[test]
    fn freeze_repeats_the_last_value_stale_and_stuck_fresh() {
        let w = Window { start: 0.003, duration: Some(0.002) }; // samples 3 and 4
        let out = run(&[SensorFault::Freeze(w.clone())], 7);
        let th: Vec<f64> = out.iter().map(|o| o.0 .0).collect();
        let fresh: Vec<bool> = out.iter().map(|o| o.1).collect();
        assert_eq!(th, [0.0, 1.0, 2.0, 2.0, 2.0, 5.0, 6.0]);
        assert_eq!(fresh, [true, true, true, false, false, true, true]);
        assert_eq!(out[4].0 .1, -2.0, "the speed freezes with the position");
        let out = run(&[SensorFault::Stuck(w)], 7);
        assert_eq!(
            out.iter().map(|o| o.0 .0).collect::<Vec<_>>(),
            [0.0, 1.0, 2.0, 2.0, 2.0, 5.0, 6.0]
        );
        assert!(out.iter().all(|o| o.1));
    }

    #[test]
    fn delay_delivers_old_samples_and_the_first_until_there_are_enough() {
        let d = DelayFault { samples: 3, start: 0.0, duration: None };
        let out = run(&[SensorFault::Delay(d)], 6);
        assert_eq!(out.iter().map(|o| o.0 .0).collect::<Vec<_>>(), [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]);
        assert!(out.iter().all(|o| o.1));
    }

    #[test]
    fn drops_follow_their_seed_and_probability() {
        let drop = |p, seed| {
            SensorFault::Drop(DropFault { probability: p, seed, start: 0.0, duration: None })
        };
        let n = 20_000;
        let a = run(&[drop(0.1, 3)], n);
        let lost = a.iter().filter(|o| !o.1).count() as f64;
        // Binomial(20000, 0.1): mean 2000, σ = 42.4; 5σ bounds.
        assert!((lost - 2000.0).abs() < 5.0 * 42.4, "{lost}");
        assert_eq!(a, run(&[drop(0.1, 3)], n), "same seed, same drops");
        assert_ne!(a, run(&[drop(0.1, 4)], n));
        assert!(run(&[drop(0.0, 3)], 1000).iter().all(|o| o.1));
        assert!(run(&[drop(1.0, 3)], 1000).iter().skip(1).all(|o| !o.1 && o.0 .0 == 0.0));
    }

    #[test]
    fn bad_values_name_the_field() {
        let path = |f: SensorFault| {
            f.validate("sensor_faults[2]").unwrap_err().path().unwrap().to_string()
        };
        let w = |start, duration| Window { start, duration };
        assert_eq!(path(SensorFault::Freeze(w(-1.0, None))), "sensor_faults[2].start");
        assert_eq!(path(SensorFault::Freeze(w(f64::NAN, None))), "sensor_faults[2].start");
        assert_eq!(path(SensorFault::Stuck(w(0.0, Some(0.0)))), "sensor_faults[2].duration");
        assert_eq!(path(SensorFault::Stuck(w(1e308, Some(1e308)))), "sensor_faults[2].duration");
        let d = DropFault { probability: 1.5, ..DropFault::default() };
        assert_eq!(path(SensorFault::Drop(d)), "sensor_faults[2].probability");
        let d = DelayFault { samples: 0, ..DelayFault::default() };
        assert_eq!(path(SensorFault::Delay(d)), "sensor_faults[2].samples");
        let d = DelayFault { samples: MAX_DELAY_SAMPLES + 1, ..DelayFault::default() };
        assert_eq!(path(SensorFault::Delay(d)), "sensor_faults[2].samples");
        assert!(SensorFault::Delay(DelayFault::default()).validate("x").is_ok());
    }

    /// Saving the state (what an FMU's fmi2GetFMUstate does), running on, restoring it and
    /// running again gives the same deliveries: the drop generator, the delay ring and the
    /// last sample are all in the state (a fault state missing one of them would diverge).
    #[test]
    fn the_visited_state_restores_the_same_continuation() {
        let faults = [
            SensorFault::Drop(DropFault { probability: 0.5, seed: 7, start: 0.0, duration: None }),
            SensorFault::Delay(DelayFault { samples: 3, start: 0.0, duration: None }),
        ];
        let mut s = FaultState::new(&faults, 1e-3).unwrap();
        let feed = |s: &mut FaultState, ks: std::ops::Range<u64>| -> Vec<((f64, f64), bool)> {
            ks.map(|k| s.deliver(k, (k as f64, 2.0 * k as f64))).collect()
        };
        feed(&mut s, 0..5);
        let saved = crate::Snapshot::of(&mut s);
        let first = feed(&mut s, 5..25);
        saved.restore(&mut s).unwrap();
        let again = feed(&mut s, 5..25);
        assert_eq!(first, again);
        assert!(first.iter().any(|d| !d.1) && first.iter().any(|d| d.1), "{first:?}");
    }
}
