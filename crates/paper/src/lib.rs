//! The paper's claims, tested with numbers.
//!
//! Sayed Ahmed, Zhang & Wu (2008) make five qualitative claims (SPEC §3). Each is tested here
//! by a stated metric and a stated threshold ([`claims()`]), computed from simulated runs,
//! never asserted. The runs are the CLI's `pmsm paper` set (Figs. 3–6 with and without
//! friction, the K₃ sweep, the drive) or whatever subset a caller has: a claim whose runs are
//! missing is "not evaluated", with the reason. The browser page evaluates the claims of the
//! figure it shows with the same functions.
//!
//! Also here: measures derived from traces beyond the simulator's metrics ([`quiet_rows`],
//! [`position_ripple`], [`shares`]) and their place in metrics.json ([`add_derived`]).

mod claims;
mod measures;

pub use claims::{
    chatter, claim1, claim2, claim3, claim4, claim5, claims, claims_table, k3_load_error,
    mean_rise, mean_settling, mrad, ms, ripple, verdict_word, verdicts_table, Claim, Verdict,
};
pub use measures::{add_derived, position_ripple, quiet_rows, shares, Shares};

use pmsm_sim::{Metrics, ScenarioRun};

/// The paper's figures, in order.
pub const FIGURES: [&str; 4] = ["fig3", "fig4", "fig5", "fig6"];
/// The drive scenario.
pub const DRIVE: &str = "fig3-drive";
/// K₃ values of the claim-4 sweep, A·s/rad (the paper's value is 5).
pub const K3_SWEEP: [f64; 4] = [2.5, 5.0, 10.0, 20.0];
/// Suffix of the frictionless variants.
pub const NOFRICTION: &str = "-nofriction";
/// Id of the claim-4 sweep's scenario (the frictionless one adds [`NOFRICTION`]).
pub const K3_ID: &str = "fig3-k3";

/// Claim 1 threshold: the adaptive controller is "as robust as CVSC" if at every
/// disturbance event the deviation the event causes (`max |e − e(t_event⁻)|`) is at most
/// this factor times CVSC's, plus [`ROBUST_SLACK`].
pub const ROBUST_FACTOR: f64 = 1.5;
/// Claim 1 absolute slack, rad (1 mrad: well below any visible deviation on the paper's plots).
pub const ROBUST_SLACK: f64 = 1e-3;
/// Claims 2 and 4: "no chattering" if the steady-state total variation of the command per
/// second is at most this fraction of CVSC's.
pub const CHATTER_FRACTION: f64 = 0.1;
/// Claim 4: "speeds up the response" if the mean rise time at the largest K₃ of the sweep is
/// at least this fraction shorter than at the smallest (K₃ grows 8× over the sweep).
pub const SPEEDUP: f64 = 0.1;

/// The runs the claims are judged on, by id (`fig3`, `fig3-nofriction`, `fig3-k3`, …).
pub struct Results<'a> {
    runs: Vec<&'a ScenarioRun>,
}

impl<'a> Results<'a> {
    /// The runs, in any order; ids are expected to be unique (the first one wins).
    pub fn new(runs: Vec<&'a ScenarioRun>) -> Self {
        Results { runs }
    }

    /// Every scenario, in the order given.
    pub fn scenarios(&self) -> &[&'a ScenarioRun] {
        &self.runs
    }

    /// The scenario with this id.
    pub fn scenario(&self, id: &str) -> Option<&'a ScenarioRun> {
        self.runs.iter().copied().find(|r| r.id == id)
    }

    /// The metrics of `controller` in scenario `id`.
    pub fn metrics(&self, id: &str, controller: &str) -> Option<&'a Metrics> {
        self.scenario(id).and_then(|s| s.get(controller)).map(|r| &r.metrics)
    }
}
