//! The drive-mode step of the Gymnasium vector environment without Python, for an
//! instruction-count profile (issue 12): 64 `fig3-drive` plants (friction off, RK4 at one
//! step per current-loop sample, as `bench/gym` runs them), the adaptive SMC in the loop,
//! a residual command added as `pmsm_servo.gym` does, stepped `STEPS` times (default 2000)
//! into a `NullSink`.
//!
//! ```text
//! cargo build --release -p pmsm-scenario --example profile_drive
//! valgrind --tool=callgrind target/release/examples/profile_drive 500
//! ```

use pmsm_scenario::{builtin, load_builtin, Kind};
use pmsm_sim::{CommandOverride, NullSink, StepInput, Stepper};

fn main() {
    let steps: u64 = std::env::args().nth(1).map_or(2000, |a| a.parse().expect("steps"));
    let b = builtin(Kind::Scenario, "fig3-drive").expect("built-in fig3-drive");
    let sets = ["friction.kind=\"none\"".to_string(), "timing.substeps=2".to_string()];
    let loaded = load_builtin(b, &sets).unwrap_or_else(|e| panic!("{e}"));
    let sim = loaded.sim;
    let c = &sim.config().controllers[3];
    assert_eq!(c.name, "adaptive");
    let mut plants: Vec<_> = (0..64)
        .map(|_| {
            let ctl = c.build(sim.config().timing.ts, "controllers[3]").expect("controller");
            Stepper::owned(sim.clone(), ctl, sim.reference().expect("reference")).expect("stepper")
        })
        .collect();
    // A fixed pseudo-random residual in [-1, 1] A (xorshift), as a random policy would add.
    let mut x = 0x9E37_79B9_7F4A_7C15_u64;
    let mut sum = 0.0;
    for _ in 0..steps {
        for p in &mut plants {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let a = (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let input = StepInput { command: CommandOverride::Add(a), ..StepInput::default() };
            if let Ok(row) = p.step(&input, &mut NullSink) {
                sum += row.theta;
            }
        }
    }
    println!("{steps} steps x 64 plants; sum of theta {sum:.6}");
}
