//! Sweep and tuning spec parsing through their public load functions (`pmsm_sweep::check`,
//! `pmsm_tune::Problem::load`). The first byte picks the kind; the rest is the spec text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, rest)) = data.split_first() else { return };
    let Ok(text) = std::str::from_utf8(rest) else { return };
    if kind % 2 == 0 {
        let _ = pmsm_sweep::check(text, "fuzz-sweep.toml", None);
    } else {
        let opts = pmsm_tune::TuneOptions::default();
        let _ = pmsm_tune::Problem::load(text, Path::new("fuzz-tune.toml"), &opts);
    }
});
