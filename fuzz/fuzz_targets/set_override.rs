//! `--set key.path=value` parsing and application on the built-in fig3, then validation of
//! the result as a simulation. The input is one `--set` argument per line.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pmsm_scenario::{builtin, load_builtin, Kind};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let sets: Vec<String> = text.lines().take(8).map(str::to_string).collect();
    let fig3 = builtin(Kind::Scenario, "fig3").expect("built-in fig3");
    let _ = load_builtin(fig3, &sets);
});
