//! How a vector step with `threads = None` picks its thread count: by measuring both.
//!
//! Whether a second thread pays depends on the machine at that moment, not on N alone: with
//! a free core, 64 drive plants step 1.6× faster on 2 threads; on a host whose cores are
//! taken by other processes the helper thread is descheduled mid-step and the same step
//! runs at a fraction of the serial rate (README, "Speed against gym-electric-motor"). So
//! the environment times its steps (two clock reads per step) and keeps the faster of
//! serial and parallel, probing the other one now and then:
//!
//! * it runs the chosen mode for a period of calls, then [`PROBE`] calls of the other mode
//!   (the first of them not counted: it wakes the helper threads and warms their caches);
//! * the probed mode is chosen if its median time per call is at least [`MARGIN`] below the
//!   current mode's (an exponential average of its recent calls); the median, so that one
//!   call slowed by the host does not decide;
//! * a probe that confirms the current mode doubles the period (up to [`MAX_PERIOD`]), so
//!   on a machine whose state does not change, probing costs ≈ 0.1 % of the calls; a
//!   switch resets it to [`MIN_PERIOD`].
//!
//! The results never depend on it: a step's plants are stepped with the same operations by
//! whichever thread (tested bit for bit).

/// Calls of the chosen mode before the first probe and after a switch.
pub const MIN_PERIOD: u32 = 64;
/// The longest period between two probes.
pub const MAX_PERIOD: u32 = 8192;
/// Calls of a probe, the first not counted.
pub const PROBE: u32 = 8;
/// Relative gain a probed mode must show to be chosen.
pub const MARGIN: f64 = 0.05;
/// Weight of the newest call in the chosen mode's average time.
const EMA_WEIGHT: f64 = 0.125;

/// The state of the choice between 1 and `parallel` threads.
#[derive(Clone, Debug)]
pub struct AutoThreads {
    /// Thread counts of the two modes: `[1, parallel]`.
    modes: [usize; 2],
    /// The chosen mode (index into `modes`).
    current: usize,
    /// Mean seconds per call of the chosen mode (None until measured).
    average: Option<f64>,
    /// Calls of the chosen mode left before the next probe.
    until_probe: u32,
    /// The current period between probes.
    period: u32,
    /// While probing: calls made, and the counted ones' seconds.
    probe: Option<(u32, [f64; PROBE as usize - 1])>,
}

impl AutoThreads {
    /// Chooses between 1 and `parallel` threads (1 or 0: always serial).
    pub fn new(parallel: usize) -> Self {
        AutoThreads {
            modes: [1, parallel.max(1)],
            current: 0,
            average: None,
            until_probe: MIN_PERIOD,
            period: MIN_PERIOD,
            probe: None,
        }
    }

    /// The threads of the next call.
    pub fn threads(&self) -> usize {
        match self.probe {
            Some(_) => self.modes[1 - self.current],
            None => self.modes[self.current],
        }
    }

    /// Records that the call made with [`AutoThreads::threads`] threads took `seconds`.
    pub fn record(&mut self, seconds: f64) {
        if self.modes[1] == 1 || !(seconds.is_finite() && seconds >= 0.0) {
            return;
        }
        match self.probe {
            None => {
                self.average = Some(match self.average {
                    Some(a) => a + EMA_WEIGHT * (seconds - a),
                    None => seconds,
                });
                self.until_probe = self.until_probe.saturating_sub(1);
                if self.until_probe == 0 {
                    self.probe = Some((0, [0.0; PROBE as usize - 1]));
                }
            }
            Some((calls, mut times)) => {
                if calls > 0 {
                    times[calls as usize - 1] = seconds;
                }
                if calls + 1 < PROBE {
                    self.probe = Some((calls + 1, times));
                    return;
                }
                times.sort_by(f64::total_cmp);
                let probed = times[times.len() / 2];
                let current = self.average.unwrap_or(f64::INFINITY);
                if probed < current * (1.0 - MARGIN) {
                    self.current = 1 - self.current;
                    self.average = Some(probed);
                    self.period = MIN_PERIOD;
                } else {
                    self.period = (2 * self.period).min(MAX_PERIOD);
                }
                self.until_probe = self.period;
                self.probe = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `calls` calls whose time is `time(threads)` and returns the threads of each.
    fn drive(a: &mut AutoThreads, calls: usize, mut time: impl FnMut(usize) -> f64) -> Vec<usize> {
        (0..calls)
            .map(|_| {
                let t = a.threads();
                a.record(time(t));
                t
            })
            .collect()
    }

    /// Call times: `parallel` s with 2 threads, `serial` s with 1.
    fn times(parallel: f64, serial: f64) -> impl FnMut(usize) -> f64 {
        move |t| if t == 2 { parallel } else { serial }
    }

    #[test]
    fn a_faster_parallel_step_is_chosen_after_the_first_probe() {
        let mut a = AutoThreads::new(2);
        let used = drive(&mut a, 200, times(6e-6, 10e-6));
        // MIN_PERIOD serial calls, then the probe, which wins.
        assert!(used[..MIN_PERIOD as usize].iter().all(|&t| t == 1));
        let after = (MIN_PERIOD + PROBE) as usize;
        assert!(used[MIN_PERIOD as usize..after].iter().all(|&t| t == 2));
        assert_eq!(a.threads(), 2);
        // From then on parallel, except the probes of serial (which lose).
        let serial = used[after..].iter().filter(|&&t| t == 1).count();
        assert!(serial <= PROBE as usize, "{serial} serial calls after the switch");
    }

    #[test]
    fn a_slower_parallel_step_is_probed_ever_more_rarely() {
        let mut a = AutoThreads::new(2);
        let n = 100_000;
        let used = drive(&mut a, n, times(30e-6, 10e-6));
        let parallel = used.iter().filter(|&&t| t == 2).count();
        // Periods 64, 128, …, 8192, then 8192 each: ≈ 20 probes of 8 calls in 100,000.
        assert!(parallel <= 25 * PROBE as usize, "{parallel} parallel calls");
        assert!(parallel >= 10 * PROBE as usize, "{parallel} parallel calls: it stopped probing");
        assert_eq!(a.threads(), 1);
    }

    #[test]
    fn it_follows_the_machine_when_the_faster_mode_changes() {
        let mut a = AutoThreads::new(2);
        drive(&mut a, 1000, times(6e-6, 10e-6));
        assert_eq!(a.threads(), 2);
        // The cores fill up: parallel now 3× slower than serial. Within one period (the
        // longest after 1000 calls is 1024) plus a probe, it is back to serial.
        let used = drive(&mut a, 2 * MAX_PERIOD as usize, times(30e-6, 10e-6));
        assert_eq!(a.threads(), 1);
        // The first run of MIN_PERIOD serial calls (not a probe) starts within 1024 + PROBE.
        let back = used.windows(MIN_PERIOD as usize).position(|w| w.iter().all(|&t| t == 1));
        assert!(back.is_some_and(|i| i <= 1024 + PROBE as usize), "{back:?}");
    }

    #[test]
    fn one_slow_probe_call_does_not_decide() {
        // Parallel is faster, but one of the counted probe calls is hit by the host (1 ms):
        // the median of the seven still picks parallel.
        let mut a = AutoThreads::new(2);
        let mut k = 0;
        drive(&mut a, (MIN_PERIOD + PROBE) as usize, |t| {
            k += 1;
            match (t, k) {
                (2, k) if k == (MIN_PERIOD + 3) as usize => 1e-3,
                (2, _) => 6e-6,
                _ => 10e-6,
            }
        });
        assert_eq!(a.threads(), 2);
    }

    #[test]
    fn within_the_margin_it_keeps_the_current_mode() {
        let mut a = AutoThreads::new(2);
        drive(&mut a, 10_000, times(9.8e-6, 10e-6));
        assert_eq!(a.threads(), 1);
    }

    #[test]
    fn one_core_or_unusable_times_never_probe() {
        let mut a = AutoThreads::new(1);
        assert!(drive(&mut a, 10_000, |_| 1e-6).iter().all(|&t| t == 1));
        let mut b = AutoThreads::new(4);
        assert!(drive(&mut b, 10_000, |_| f64::NAN).iter().all(|&t| t == 1));
        let mut c = AutoThreads::new(4);
        let used = drive(&mut c, 200, |t| if t == 4 { 1e-6 } else { 5e-6 });
        assert_eq!(used.iter().copied().max(), Some(4));
    }
}
