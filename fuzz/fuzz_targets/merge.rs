//! `pmsm_sweep::merge` on an arbitrary runs.csv: a real one-shard sweep directory is made
//! once (fig3-robust, 2 runs, shard 1/1), then for each input its runs.csv is replaced by the
//! input and merged into a fresh directory. A corrupt file must be an error, never a panic.
//! (It must be a shard: merge refuses the output of a whole sweep before reading its rows,
//! which left this target exercising only that refusal until session 5.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use pmsm_sweep::{ProgressMode, Shard, SweepOptions};
use std::path::PathBuf;
use std::sync::OnceLock;

fn shard() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("pmsm-fuzz-merge-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("shard");
        let spec = pmsm_sweep::builtin_sweep("fig3-robust").expect("built-in sweep");
        let opts = SweepOptions {
            runs: Some(2),
            jobs: Some(1),
            shard: Some(Shard { index: 1, count: 1 }),
            no_plots: true,
            progress: ProgressMode::Off,
            ..SweepOptions::default()
        };
        pmsm_sweep::run(spec, "fig3-robust", None, &opts, &dir).expect("a tiny sweep runs");
        // Kept for inspection and as the seed of the committed corpus.
        std::fs::copy(dir.join("runs.csv"), root.join("runs.orig.csv")).expect("copy runs.csv");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = shard();
    std::fs::write(dir.join("runs.csv"), data).unwrap();
    let out = dir.parent().unwrap().join("out");
    let _ = std::fs::remove_dir_all(&out);
    let _ = pmsm_sweep::merge(&[dir.clone()], &out, true, None);
});
