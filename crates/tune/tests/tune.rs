//! End-to-end tuning tests on a small, fast scenario (ideal current source, T_s = 1 ms,
//! 0.4 s), with expectations that do not come from the code under test.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pmsm_tune::{tune, TuneError, TuneOptions, TuneReport};

/// Two-phase SMC (eq. 41) on a 1 rad step. At T_s = 1 ms the controller rejects
/// (K̂_t/Ĵ)·k·T_s ≥ 2, i.e. k ≥ 2/(510·1e-3) = 3.92 A·s/rad.
const SCENARIO: &str = r#"
name = "small"
[timing]
ts = 1e-3
substeps = 2
duration = 0.4
[motor]
j = 1.32e-3
[reference]
kind = "step"
amplitude = 1.0
time = 0.0
[[controllers]]
kind = "pid"
name = "pid"
[[controllers]]
kind = "sliding_mode"
name = "smc"
c = 30.0
k = 0.01
switching = { kind = "sign", q = 0.5 }
"#;

/// A directory holding `small.toml` (the scenario above); specs are read as if they were
/// `spec.toml` next to it.
fn spec_path() -> PathBuf {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("small.toml"), SCENARIO).unwrap();
        d
    });
    dir.path().join("spec.toml")
}

fn spec(extra: &str) -> String {
    format!(
        r#"
scenario = "small.toml"
controller = "smc"
seed = 3
[[gains]]
path = "controllers[1].k"
min = 0.005
max = 10.0
log = true
[objective]
tracking = "itae"
w_chattering = 1e-6
[optimizer]
population = 8
[budget]
max_evals = 48
{extra}
"#
    )
}

fn run(spec_text: &str, opts: &TuneOptions, out: &Path) -> Result<TuneReport, TuneError> {
    tune(spec_text, &spec_path(), opts, out)
}

#[test]
fn reference_kind_is_known() {
    // Guard: the scenario above must be valid for the tests below to mean anything.
    let cfg: pmsm_sim::SimConfig = toml::from_str(SCENARIO).unwrap();
    pmsm_sim::Simulation::new(cfg).unwrap();
}

#[test]
fn tuning_k_improves_the_objective_penalises_the_unstable_region_and_writes_results() {
    let dir = tempfile::tempdir().unwrap();
    let r =
        run(&spec(""), &TuneOptions { jobs: Some(2), ..Default::default() }, dir.path()).unwrap();
    // The start (k = 0.01, a slow reaching phase) is evaluation 0 and exact.
    assert_eq!(r.history[0].gains, vec![0.01]);
    assert_eq!(r.history.len(), 48);
    assert!(
        r.best_objective < 0.8 * r.start_objective,
        "{} vs {}",
        r.best_objective,
        r.start_objective
    );
    // Independent check: a brute-force scan of 80 log-spaced k in the stable range, J computed
    // here from the simulator's metrics, finds nothing clearly better than the tuner.
    let mut grid_best = f64::INFINITY;
    for i in 0..80 {
        let k = 0.005 * (3.9f64 / 0.005).powf(i as f64 / 79.0);
        let mut cfg: pmsm_sim::SimConfig = toml::from_str(SCENARIO).unwrap();
        if let pmsm_sim::ControllerLaw::SlidingMode(s) = &mut cfg.controllers[1].law {
            s.k = k;
        }
        // Near the limit the loop can also diverge (|ω| > limits.omega): skipped here.
        if let Ok(m) = pmsm_sim::Simulation::new(cfg).unwrap().run_metrics(1) {
            grid_best = grid_best.min(m.itae + 1e-6 * m.tv_per_s);
        }
    }
    assert!(r.best_objective <= 1.02 * grid_best, "tuner {} vs grid {grid_best}", r.best_objective);
    // Every evaluated point is within the bounds.
    assert!(r.history.iter().all(|h| (0.005..=10.0).contains(&h.gains[0])));
    // Gains the controller rejects (k ≥ 3.92) were evaluated and cost exactly 2P = 2e6,
    // without stopping the search; nothing below the limit is penalised.
    let rejected: Vec<_> =
        r.history.iter().filter(|h| h.gains[0] >= 2.0 / (0.6732 / 1.32e-3 * 1e-3)).collect();
    assert!(!rejected.is_empty(), "the search never entered the unstable region");
    assert!(rejected.iter().all(|h| h.objective == 2e6 && h.failed_samples == 1));
    assert!(r.history.iter().filter(|h| h.gains[0] < 3.0).all(|h| h.objective < 1e6));
    assert!(r.best[0] < 3.92);

    for f in [
        "tuned.toml",
        "history.csv",
        "convergence.png",
        "convergence.svg",
        "comparison.md",
        "comparison.json",
        "comparison.png",
        "comparison.svg",
    ] {
        let p = dir.path().join(f);
        assert!(
            std::fs::metadata(&p).map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing or empty"
        );
    }
    let png = std::fs::read(dir.path().join("comparison.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The tuned scenario is a valid scenario with the tuned gain and everything else kept.
    let text = std::fs::read_to_string(dir.path().join("tuned.toml")).unwrap();
    let cfg: pmsm_sim::SimConfig = toml::from_str(&text).unwrap();
    assert_eq!(cfg.name, "small-tuned");
    assert_eq!(cfg.controllers.len(), 2);
    match &cfg.controllers[1].law {
        pmsm_sim::ControllerLaw::SlidingMode(s) => {
            assert_eq!(s.k, r.best[0]);
            assert_eq!(s.c, 30.0);
        }
        other => panic!("{other:?}"),
    }
    let sim = pmsm_sim::Simulation::new(cfg).unwrap();
    let m = sim.run_metrics(1).unwrap();
    // Rerunning the written file reproduces the tuned objective's tracking term.
    assert!(m.itae <= r.best_objective);
    let csv = std::fs::read_to_string(dir.path().join("history.csv")).unwrap();
    assert_eq!(csv.lines().count(), 49);
    assert!(csv.starts_with("eval,generation,objective,best,failed_samples,controllers[1].k\n"));
}

#[test]
fn same_seed_same_result_across_thread_counts() {
    let d1 = tempfile::tempdir().unwrap();
    let d2 = tempfile::tempdir().unwrap();
    let a =
        run(&spec(""), &TuneOptions { jobs: Some(1), ..Default::default() }, d1.path()).unwrap();
    let b =
        run(&spec(""), &TuneOptions { jobs: Some(2), ..Default::default() }, d2.path()).unwrap();
    assert_eq!(a.history, b.history);
    assert_eq!(a.best, b.best);
    let ta = std::fs::read(d1.path().join("tuned.toml")).unwrap();
    let tb = std::fs::read(d2.path().join("tuned.toml")).unwrap();
    assert_eq!(ta, tb);
    let c = run(
        &spec(""),
        &TuneOptions { jobs: Some(2), seed: Some(99), ..Default::default() },
        d2.path(),
    )
    .unwrap();
    assert_ne!(a.history, c.history, "the seed override has no effect");
}

#[test]
fn robust_tuning_reduces_to_the_nominal_case() {
    // One nominal sample, or three samples with zero spread, give the single-scenario
    // objective exactly (the mean of identical values).
    let d = tempfile::tempdir().unwrap();
    let o = TuneOptions { max_evals: Some(10), ..Default::default() };
    let single = run(&spec(""), &o, d.path()).unwrap();
    let one = run(
        &spec("[robust]\nsamples = 1\nuncertain = [{ path = \"motor.j\", rel = 0.5 }]\n"),
        &o,
        d.path(),
    )
    .unwrap();
    let flat = run(
        &spec("[robust]\nsamples = 3\nuncertain = [{ path = \"motor.j\", rel = 0.0 }]\n"),
        &o,
        d.path(),
    )
    .unwrap();
    assert_eq!(single.history, one.history);
    assert_eq!(single.history.len(), flat.history.len());
    for (a, b) in single.history.iter().zip(&flat.history) {
        assert_eq!(a.gains, b.gains);
        assert!((a.objective - b.objective).abs() <= 1e-12 * a.objective, "{a:?} vs {b:?}");
    }
    // With spread, the samples differ: the start's objective changes.
    let spread = run(
        &spec("[robust]\nsamples = 4\nuncertain = [{ path = \"motor.j\", rel = 0.5 }]\n"),
        &o,
        d.path(),
    )
    .unwrap();
    assert_ne!(spread.start_objective, single.start_objective);
}

#[test]
fn spec_errors_name_the_key_line_and_column_and_write_nothing() {
    let cases: Vec<(String, &str)> = vec![
        (spec("bogus = 1"), "spec.toml:17:1: `budget.bogus`: unknown field"),
        (
            spec("").replace("controllers[1].k", "controllers[0].k"),
            "spec.toml:6:1: `gains[0].path`: `controllers[0].k` belongs to controller 0",
        ),
        (
            spec("").replace("max = 10.0", "max = 0.001"),
            "spec.toml:8:1: `gains[0].max`: must be a finite number > min",
        ),
        (
            spec("").replace("controllers[1].k", "controllers[1].kk"),
            "`gains[0].path`: `controllers[1].kk` is not set",
        ),
        (
            spec("").replace("controllers[1].k", "friction.fc"),
            "`gains[0].path`: `friction.fc` is not a gain of the tuned controller",
        ),
        (
            spec("").replace("controllers[1].k", "motor.j"),
            "spec.toml:6:1: `gains[0].path`: `motor.j` is not a gain of the tuned controller",
        ),
        (
            spec("").replace("controller = \"smc\"", "controller = \"x\""),
            "spec.toml:3:1: `controller`: no controller `x`",
        ),
        (
            spec("").replace("scenario = \"small.toml\"", "scenario = \"nope\""),
            "spec.toml:2:1: `scenario`: no built-in scenario `nope`",
        ),
        (spec("").replace("min = 0.005", "min = 0.1"), "start value 0.01 is outside"),
        (
            spec("").replace("w_chattering = 1e-6", "w_chattering = -1.0"),
            "`objective.w_chattering`: must be a finite number >= 0",
        ),
        (
            spec("").replace("population = 8", "population = 2"),
            "`optimizer.population`: must be an integer in [4, 10000]",
        ),
        (
            spec("[robust]\nsamples = 2\nuncertain = [{ path = \"motor.b\", rel = 0.5 }]"),
            "`robust.uncertain[0].path`: `motor.b` is not set in ",
        ),
        (spec("").replace("[budget]", "[budget\n"), "spec.toml:15:"),
    ];
    for (text, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let e = run(&text, &TuneOptions::default(), &out).unwrap_err();
        assert!(matches!(e, TuneError::Spec(_) | TuneError::InvalidSpec(_)), "{e}");
        assert!(e.to_string().contains(needle), "expected `{needle}` in:\n{e}");
        assert!(!out.exists(), "output written for a bad spec");
    }
}

#[test]
fn an_invalid_start_point_is_a_spec_error_located_in_the_scenario() {
    // start k = 5 is inside the bounds but rejected by the controller at T_s = 1 ms.
    let text = spec("").replace("log = true", "log = true\nstart = 5.0");
    let e = run(&text, &TuneOptions::default(), Path::new("/nonexistent/out")).unwrap_err();
    assert!(matches!(e, TuneError::Spec(_) | TuneError::InvalidSpec(_)), "{e:?}");
    let m = e.to_string();
    assert!(m.contains("small.toml:") && m.contains("`controllers[1].k`"), "{e}");
    assert!(m.contains("start gains"), "{e}");
}

#[test]
fn the_builtin_example_spec_loads_against_fig3_drive() {
    let text = include_str!("../../../scenarios/tune/fig3-drive-adaptive.toml");
    let p = pmsm_tune::Problem::load(
        text,
        Path::new("scenarios/tune/fig3-drive-adaptive.toml"),
        &TuneOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // The start is the scenario's (paper) gains: C = 100, K3 = 5, γ = 2000, Ê_max = 10 A.
    assert_eq!(p.start_gains(), vec![100.0, 5.0, 2000.0, 10.0]);
    assert_eq!(p.settings.max_evals, Some(240));
}

/// A stop request (what `pmsm tune`'s SIGINT/SIGTERM handler and the Python binding's
/// Ctrl-C set) ends a tuning whose budget would take hours: `Interrupted` with the number
/// stored, nothing written. Set before the start and set from another thread mid-search.
#[test]
fn a_stop_request_returns_interrupted_and_writes_nothing() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    // 10⁹ evaluations of ≈ 20 µs: about 6 hours if the request were ignored.
    let huge = Some(1_000_000_000);
    let d = tempfile::tempdir().unwrap();
    for (signal, delay_ms) in [(2usize, None), (15, Some(100))] {
        let out = d.path().join(format!("out-{signal}"));
        let stop = Arc::new(AtomicUsize::new(0));
        let opts = TuneOptions { max_evals: huge, stop: Some(stop.clone()), ..Default::default() };
        let e = std::thread::scope(|s| {
            match delay_ms {
                None => stop.store(signal, Ordering::Relaxed),
                Some(ms) => {
                    let stop = &stop;
                    s.spawn(move || {
                        std::thread::sleep(std::time::Duration::from_millis(ms));
                        stop.store(signal, Ordering::Relaxed);
                    });
                }
            }
            run(&spec(""), &opts, &out).unwrap_err()
        });
        assert!(matches!(e, TuneError::Interrupted { signal: s } if s as usize == signal), "{e:?}");
        assert!(e.to_string().contains(&format!("signal {signal}")), "{e}");
        assert!(!out.exists(), "an interrupted tuning wrote {out:?}");
    }
}

/// The implicit discrete sliding mode (`switching = { kind = "implicit", q }`) is tunable:
/// its q is a gain path like any other, the tuned file keeps the law, and the tuner finds
/// what a brute-force scan of q finds.
#[test]
fn the_implicit_law_q_is_tunable() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = SCENARIO.replace("name = \"small\"", "name = \"small-implicit\"").replace(
        "switching = { kind = \"sign\", q = 0.5 }",
        "switching = { kind = \"implicit\", q = 0.2 }",
    );
    std::fs::write(dir.path().join("small-implicit.toml"), &scenario).unwrap();
    let text = r#"
scenario = "small-implicit.toml"
controller = "smc"
seed = 5
[[gains]]
path = "controllers[1].switching.q"
min = 0.05
max = 20.0
log = true
[objective]
tracking = "itae"
w_chattering = 1e-6
[optimizer]
population = 6
[budget]
max_evals = 30
"#;
    let out = dir.path().join("out");
    let r = tune(text, &dir.path().join("spec.toml"), &TuneOptions::default(), &out).unwrap();
    assert_eq!(r.paths, ["controllers[1].switching.q"]);
    assert_eq!(r.start, [0.2]);
    let mut grid_best = f64::INFINITY;
    for i in 0..30 {
        let q = 0.05 * (20.0f64 / 0.05).powf(i as f64 / 29.0);
        let mut cfg: pmsm_sim::SimConfig = toml::from_str(&scenario).unwrap();
        if let pmsm_sim::ControllerLaw::SlidingMode(s) = &mut cfg.controllers[1].law {
            s.switching = pmsm_control::Switching::Implicit { q };
        }
        let m = pmsm_sim::Simulation::new(cfg).unwrap().run_metrics(1).unwrap();
        grid_best = grid_best.min(m.itae + 1e-6 * m.tv_per_s);
    }
    assert!(r.best_objective <= 1.02 * grid_best, "tuner {} vs grid {grid_best}", r.best_objective);
    assert!(r.best_objective < r.start_objective);
    let tuned: pmsm_sim::SimConfig =
        toml::from_str(&std::fs::read_to_string(out.join("tuned.toml")).unwrap()).unwrap();
    match &tuned.controllers[1].law {
        pmsm_sim::ControllerLaw::SlidingMode(s) => {
            assert_eq!(s.switching, pmsm_control::Switching::Implicit { q: r.best[0] })
        }
        other => panic!("{other:?}"),
    }
}
