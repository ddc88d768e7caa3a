//! Scenario text → validated simulation (pmsm-scenario `load`, i.e. `Simulation::new`);
//! when valid, a short run of every controller with the work capped (≤ 200 samples,
//! ≤ 20 substeps). Any panic is a finding; errors are the expected outcome for bad text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pmsm_sim::{NullSink, Simulation};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(loaded) = pmsm_scenario::load("fuzz.toml", text, &[]) else { return };
    let mut cfg = loaded.config().clone();
    cfg.timing.duration = cfg.timing.duration.min(200.0 * cfg.timing.ts);
    cfg.timing.substeps = cfg.timing.substeps.min(20);
    // The cap may make the config invalid (e.g. a friction stability bound): skip it then.
    let Ok(sim) = Simulation::new(cfg) else { return };
    for (i, c) in sim.config().controllers.iter().enumerate() {
        let Ok(mut ctl) = c.build(sim.config().timing.ts, &format!("controllers[{i}]")) else {
            continue;
        };
        let _ = sim.run(&mut ctl, &mut NullSink);
    }
});
