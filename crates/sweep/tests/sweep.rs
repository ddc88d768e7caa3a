//! End-to-end tests of the sweep: determinism across thread counts, shard + merge = one
//! run (byte for byte), divergent runs recorded, spec errors located, outputs present.

use std::path::{Path, PathBuf};

use pmsm_sweep::{merge, run, ProgressMode, Shard, SweepError, SweepOptions};

const FIG3: &str = include_str!("../../../scenarios/fig3.toml");

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn opts(jobs: usize) -> SweepOptions {
    SweepOptions { jobs: Some(jobs), progress: ProgressMode::Off, ..SweepOptions::default() }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The Fig. 3 scenario shortened to 0.7 s (steps at 0 s, load step at 0.5 s) with coarse
/// integration, so a test sweep of a few dozen simulations is quick in a debug build.
const SHORT: &str = r#"
name = "short"
base = "fig3"
runs = 7
seed = 42

[set]
"timing.duration" = 0.7
"timing.substeps" = 2
friction.kind = "none"

[[vary]]
path = "motor.j"
mode = "relative"
dist = "uniform"
low = -0.5
high = 0.5

[[vary]]
paths = ["motor.ld", "motor.lq"]
name = "L"
mode = "relative"
dist = "normal"
mean = 0.0
sd = 0.2
low = -0.3
high = 0.3

[[vary]]
path = "events[0].action.value"
name = "load_torque"
mode = "absolute"
dist = "uniform"
low = 1.0
high = 3.0

[pass]
settling_time = 0.3
peak_command = 2500.0
"#;

fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines().skip(1).map(|l| pmsm_sweep::record::split_csv(l).unwrap()).collect()
}

fn col(csv: &str, name: &str) -> usize {
    let h = csv.lines().next().unwrap();
    pmsm_sweep::record::split_csv(h)
        .unwrap()
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let (a, b, c) = (tmp(), tmp(), tmp());
    let ra = run(SHORT, "short.toml", None, &opts(1), a.path()).unwrap();
    run(SHORT, "short.toml", None, &opts(2), b.path()).unwrap();
    for f in ["runs.csv", "summary.json", "summary.md"] {
        assert_eq!(
            read(&a.path().join(f)),
            read(&b.path().join(f)),
            "{f} differs between 1 and 2 threads"
        );
    }
    // 7 runs × 4 controllers, none dropped.
    let csv = read(&a.path().join("runs.csv"));
    assert_eq!(ra.rows, 28);
    assert_eq!(rows(&csv).len(), 28);
    // Anti-test: another seed gives other plants.
    let o = SweepOptions { seed: Some(43), ..opts(2) };
    run(SHORT, "short.toml", None, &o, c.path()).unwrap();
    assert_ne!(read(&c.path().join("runs.csv")), csv);

    // Sampled values respect their ranges: J within ±50 % of 1.32e-3, L_d within ±30 % of
    // 5.33e-3, T_L absolute in [1, 3]; every controller of one run sees the same plant.
    let (j, l, tl, run_c) =
        (col(&csv, "motor.j"), col(&csv, "L"), col(&csv, "load_torque"), col(&csv, "run"));
    let rs = rows(&csv);
    for r in &rs {
        let x: f64 = r[j].parse().unwrap();
        assert!((0.5 * 1.32e-3..=1.5 * 1.32e-3).contains(&x), "{x}");
        let x: f64 = r[l].parse().unwrap();
        assert!((0.7 * 5.33e-3 - 1e-18..=1.3 * 5.33e-3 + 1e-18).contains(&x), "{x}");
        let x: f64 = r[tl].parse().unwrap();
        assert!((1.0..=3.0).contains(&x), "{x}");
    }
    for pair in rs.windows(2) {
        if pair[0][run_c] == pair[1][run_c] {
            assert_eq!(pair[0][j], pair[1][j]);
        }
    }
    // The pass column agrees with the stated bounds, recomputed from the row's columns.
    let (st, pk, ps, status) = (
        col(&csv, "settling_time"),
        col(&csv, "peak_command"),
        col(&csv, "pass"),
        col(&csv, "status"),
    );
    for r in &rs {
        let ok = r[status] == "ok"
            && r[st].parse::<f64>().is_ok_and(|x| x <= 0.3)
            && r[pk].parse::<f64>().is_ok_and(|x| x <= 2500.0);
        assert_eq!(r[ps] == "true", ok, "{r:?}");
    }

    // e_hat_settled (appended after saturated_fraction, before message) is 1/0 exactly as
    // its definition on the row's own columns: drift·T/2 ≤ 1 % of max(max Ê, 0.1 A), T =
    // 0.7 s; empty for the non-adaptive controllers.
    assert!(csv.lines().next().unwrap().ends_with(",saturated_fraction,e_hat_settled,message"));
    let (settled, drift, emax) =
        (col(&csv, "e_hat_settled"), col(&csv, "e_hat_drift"), col(&csv, "e_hat_max"));
    let mut flags = 0;
    for r in &rs {
        match (r[drift].parse::<f64>(), r[emax].parse::<f64>()) {
            (Ok(d), Ok(m)) => {
                let expected = if d * 0.35 <= 0.01 * m.abs().max(0.1) { 1.0 } else { 0.0 };
                assert_eq!(r[settled].parse::<f64>(), Ok(expected), "{r:?}");
                flags += 1;
            }
            _ => assert_eq!(r[settled], "", "{r:?}"),
        }
    }
    assert_eq!(flags, 7, "one adaptive controller in each of the 7 runs");

    // Outputs: plots are PNG/SVG, the HTML section is there.
    for f in ["box_iae", "box_chattering", "scatter"] {
        let png = std::fs::read(a.path().join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert!(read(&a.path().join(format!("{f}.svg"))).contains("<svg"));
    }
    let html = read(&a.path().join("sweep.html"));
    assert!(html.starts_with("<section") && html.contains("adaptive") && html.contains("<svg"));
    assert_eq!(html, ra.html);
}

#[test]
fn shards_merge_into_exactly_the_single_run() {
    let whole = tmp();
    run(SHORT, "short.toml", None, &opts(2), whole.path()).unwrap();
    let dirs: Vec<tempfile::TempDir> = (0..3).map(|_| tmp()).collect();
    for (k, d) in dirs.iter().enumerate() {
        let o = SweepOptions {
            shard: Some(Shard { index: k as u64 + 1, count: 3 }),
            ..opts(1 + k % 2)
        };
        let r = run(SHORT, "short.toml", None, &o, d.path()).unwrap();
        assert!(r.summary.is_none());
        // Round-robin: shard 1 has runs 0, 3, 6; shards 2 and 3 two runs each.
        assert_eq!(r.rows, [12, 8, 8][k]);
    }
    // Merge in a scrambled order.
    let paths: Vec<PathBuf> = [2, 0, 1].iter().map(|&i| dirs[i].path().to_path_buf()).collect();
    let out = tmp();
    let rep = merge(&paths, out.path(), false, None).unwrap();
    assert_eq!(rep.rows, 28);
    for f in ["runs.csv", "summary.json", "summary.md", "sweep.html", "box_iae.svg", "scatter.svg"]
    {
        assert_eq!(
            read(&whole.path().join(f)),
            read(&out.path().join(f)),
            "{f} differs after merge"
        );
    }

    // A missing shard, a repeated one, and a shard of another sweep are refused.
    let e = merge(&paths[..2], &tmp().path().join("x"), true, None).unwrap_err();
    assert!(matches!(&e, SweepError::Usage(m) if m.contains("shard 2/3 is missing")), "{e}");
    let e = merge(
        &[paths[0].clone(), paths[0].clone(), paths[1].clone()],
        &tmp().path().join("x"),
        true,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("given twice"), "{e}");
    // A truncated shard (last row lost) is refused, not merged into a short result.
    let cut = tmp();
    for f in ["runs.csv", "sweep.json"] {
        std::fs::copy(paths[1].join(f), cut.path().join(f)).unwrap();
    }
    let csv = read(&cut.path().join("runs.csv"));
    let n = csv.trim_end().rfind('\n').unwrap();
    std::fs::write(cut.path().join("runs.csv"), &csv[..n + 1]).unwrap();
    let e = merge(
        &[paths[0].clone(), cut.path().to_path_buf(), paths[2].clone()],
        &tmp().path().join("x"),
        true,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("ends before the rows of run"), "{e}");
    let other = tmp();
    let o = SweepOptions { seed: Some(1), shard: Some(Shard { index: 1, count: 3 }), ..opts(2) };
    run(SHORT, "short.toml", None, &o, other.path()).unwrap();
    let e = merge(
        &[other.path().to_path_buf(), paths[0].clone(), paths[2].clone()],
        &tmp().path().join("x"),
        true,
        None,
    )
    .unwrap_err();
    // merge names what differs (every problem at once, see merge_dir.rs), measured against
    // the sweep most of the shards belong to (seed 42): the odd one out is the seed-1 shard.
    assert!(e.to_string().contains("another sweep: seed 1 differs from seed 42"), "{e}");
    assert!(matches!(e, SweepError::Usage(_)), "{e:?}");
}

#[test]
fn divergent_runs_are_recorded_and_do_not_stop_the_sweep() {
    // Adaptive two-phase VSC (K₃ = 5, nominal Ĵ = 1.32e-3) on a plant whose true J is drawn
    // from [1e-5, 6e-4]. Near s = 0 the sampled loop is s⁺ ≈ (1 − K₃·(K_t/J)·T_s)·s: with
    // K_t = 0.6732, T_s = 1e-4 the factor is 1 − 3.4 (|·| > 1, unstable) for J = 1e-4 and
    // below, and 1 − 0.67 (stable) for J = 5e-4 and above. (The core rejects an unstable
    // *gain* at construction, so the instability must come from the plant.)
    let spec = r#"
name = "unstable"
base = "fig3"
runs = 24
seed = 3
controllers = ["adaptive"]
[set]
"timing.duration" = 0.3
"timing.substeps" = 2
friction.kind = "none"
[[vary]]
path = "motor.j"
mode = "absolute"
dist = "uniform"
low = 1e-5
high = 6e-4
[[grid]]
path = "controllers[3].k"
values = [5.0]
"#;
    let d = tmp();
    let r = run(spec, "unstable.toml", None, &opts(2), d.path()).unwrap();
    assert_eq!(r.rows, 24);
    let csv = read(&d.path().join("runs.csv"));
    let (j, div, t, st, iae, msg) = (
        col(&csv, "motor.j"),
        col(&csv, "diverged"),
        col(&csv, "divergence_time"),
        col(&csv, "status"),
        col(&csv, "iae"),
        col(&csv, "message"),
    );
    let (mut low, mut high) = (0, 0);
    for row in rows(&csv) {
        let jv: f64 = row[j].parse().unwrap();
        if row[div] == "true" {
            assert_eq!(row[st], "diverged");
            let time: f64 = row[t].parse().unwrap();
            assert!(time > 0.0 && time <= 0.3, "{time}");
            assert!(row[iae].is_empty() && !row[msg].is_empty(), "{row:?}");
        } else {
            assert_eq!(row[st], "ok");
            assert!(row[iae].parse::<f64>().unwrap() > 0.0);
        }
        if jv <= 1e-4 {
            assert_eq!(row[div], "true", "J = {jv} should diverge");
            low += 1;
        }
        if jv >= 5e-4 {
            assert_eq!(row[div], "false", "J = {jv} should not diverge");
            high += 1;
        }
    }
    // The seed gives runs in both bands (so both branches above are exercised).
    assert!(low >= 1 && high >= 1, "{low} {high}");
    let s = r.summary.unwrap();
    assert_eq!(s.groups[0].diverged, r.diverged);
    assert!(r.diverged >= low as u64);
    assert_eq!(s.groups[0].runs, 24);
    assert!(s.groups[0].label.contains("controllers[3].k=5.0"));
    let iae_sum = s.groups[0].metrics.iter().find(|m| m.metric == "iae").unwrap();
    assert_eq!(iae_sum.n + iae_sum.missing, 24);
    assert_eq!(iae_sum.missing, r.diverged);
}

fn spec_err(spec: &str) -> SweepError {
    match pmsm_sweep::check(spec, "bad.toml", None) {
        Ok(_) => panic!("accepted:\n{spec}"),
        Err(e) => e,
    }
}

const HEAD: &str = "base = \"fig3\"\nruns = 2\nseed = 1\n";

#[test]
fn spec_errors_name_the_path_line_and_column() {
    let vary = |body: &str| format!("{HEAD}[[vary]]\n{body}\n");
    let ok_vary =
        "path = \"motor.j\"\nmode = \"relative\"\ndist = \"uniform\"\nlow = -0.5\nhigh = 0.5";
    let cases: Vec<(String, &str, Option<u32>, &str)> = vec![
        // (spec, path, line, message fragment)
        (
            vary(&ok_vary.replace("motor.j", "controllers[1].c")),
            "vary[0].path",
            Some(5),
            "not a plant parameter",
        ),
        (
            vary(&ok_vary.replace("motor.j", "controllers[1].model.j")),
            "vary[0].path",
            Some(5),
            "nominal models",
        ),
        (vary(&ok_vary.replace("low", "lo")), "vary[0].lo", Some(8), "unknown field `lo`"),
        (
            vary(&ok_vary.replace("low = -0.5", "low = 0.6")),
            "vary[0].high",
            Some(9),
            "must be >= low",
        ),
        (
            vary(&ok_vary.replace("low = -0.5", "low = -1.5")),
            "vary[0].low",
            Some(8),
            "`motor.j`: must be > 0",
        ),
        (
            vary(&ok_vary.replace("\"uniform\"", "\"gauss\"")),
            "vary[0].dist",
            Some(7),
            "unknown variant",
        ),
        (
            vary(&ok_vary.replace("\"uniform\"", "\"normal\"")),
            "vary[0]",
            Some(4),
            "needs `mean` and `sd`",
        ),
        (
            vary(&ok_vary.replace("motor.j", "motor.pole_pairs")),
            "vary[0].path",
            Some(5),
            "not a real number",
        ),
        (
            vary(&ok_vary.replace("motor.j", "load.torque")),
            "vary[0].mode",
            Some(6),
            "use mode = \"absolute\"",
        ),
        (
            vary(&ok_vary.replace("motor.j", "motor.jj")),
            "vary[0].path",
            Some(5),
            "not a value of the base",
        ),
        (
            format!("{HEAD}[[grid]]\npath = \"motor.j\"\nvalues = [1e-3]\n"),
            "grid[0].path",
            Some(5),
            "not a controller gain",
        ),
        (
            format!("{HEAD}[[grid]]\npath = \"controllers[3].k\"\nvalues = [1.0, -2.0]\n"),
            "grid[0].values[1]",
            Some(6),
            "`controllers[3].k`: `k` must be >= 0",
        ),
        (format!("{HEAD}[pass]\nsettle = 0.3\n"), "pass.settle", Some(5), "unknown metric"),
        (format!("{HEAD}[set]\n\"motor.j\" = -1.0\n"), "set.motor.j", Some(5), "must be > 0"),
        (
            format!("{HEAD}controllers = [\"CVSC\", \"LQR\"]\n"),
            "controllers[1]",
            Some(4),
            "no controller `LQR`",
        ),
        ("base = \"fig9\"\nruns = 2\nseed = 1\n".to_string(), "base", Some(1), "available: fig3"),
        (
            "base = \"fig3\"\nruns = 0\nseed = 1\n".to_string(),
            "runs",
            Some(2),
            "must be an integer >= 1",
        ),
        (
            "base = \"fig3\"\nruns = \"many\"\nseed = 1\n".to_string(),
            "runs",
            Some(2),
            "invalid type",
        ),
        ("base = \"fig3\"\nseed = 1\n".to_string(), "", None, "missing field `runs`"),
    ];
    for (spec, path, line, needle) in cases {
        let e = spec_err(&spec);
        let SweepError::Spec(l) = &e else { panic!("{e:?}") };
        assert_eq!(l.source, "bad.toml");
        assert_eq!(l.path, path, "{e}");
        assert_eq!(l.line, line, "{e}");
        let message = &l.message;
        assert!(message.contains(needle), "expected `{needle}` in:\n{e}");
    }
    // The column is reported too: `values = [1.0, -2.0]`, the second value at column 16.
    let e =
        spec_err(&format!("{HEAD}[[grid]]\npath = \"controllers[3].k\"\nvalues = [1.0, -2.0]\n"));
    assert!(matches!(&e, SweepError::Spec(l) if l.column == Some(16)), "{e:?}");
    assert!(e.to_string().starts_with("bad.toml:6:16: `grid[0].values[1]`"), "{e}");
}

#[test]
fn the_builtin_fig3_robust_sweep_is_valid() {
    let text = pmsm_sweep::builtin_sweep("fig3-robust").unwrap();
    let plan = pmsm_sweep::check(text, "fig3-robust", None).unwrap();
    assert_eq!(plan.controllers, ["P-PI", "CVSC", "two-phase", "adaptive"]);
    let names: Vec<&str> = plan.vary.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["motor.j", "motor.b", "load_torque"]);
    // ±50 % around the Table 1 / Fig. 3 values.
    assert_eq!(plan.vary[0].nominal, [1.32e-3]);
    assert_eq!(plan.vary[1].nominal, [0.093e-3]);
    assert_eq!(plan.vary[2].nominal, [2.0]);
    for v in &plan.vary {
        assert_eq!(v.dist.bounds(), (-0.5, 0.5));
    }
}

#[test]
fn shard_strings() {
    assert_eq!("2/8".parse::<Shard>().unwrap(), Shard { index: 2, count: 8 });
    for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
        let e = bad.parse::<Shard>().unwrap_err();
        assert!(matches!(e, SweepError::Usage(_)), "{bad}: {e:?}");
    }
}

#[test]
fn a_base_path_is_resolved_from_the_spec_file_directory() {
    let d = tmp();
    std::fs::create_dir(d.path().join("sub")).unwrap();
    std::fs::write(d.path().join("sub/base.toml"), FIG3).unwrap();
    let spec = "base = \"sub/base.toml\"\nruns = 1\nseed = 1\ncontrollers = [\"CVSC\"]\n";
    let spec_path = d.path().join("spec.toml");
    let plan = pmsm_sweep::check(spec, "spec.toml", Some(&spec_path)).unwrap();
    assert_eq!(plan.controllers, ["CVSC"]);
    // A missing file is an error at `base`.
    let bad = "base = \"sub/nope.toml\"\nruns = 1\nseed = 1\n";
    let e = pmsm_sweep::check(bad, "spec.toml", Some(&spec_path)).unwrap_err();
    assert_eq!(e.path(), Some("base"));
    assert!(e.to_string().contains("base scenario: cannot read"), "{e}");
    // An error inside the base file is located in the base file.
    std::fs::write(d.path().join("sub/base.toml"), FIG3.replace("j = 1.32e-3\n", "j = -1.0\n"))
        .unwrap();
    let e = pmsm_sweep::check(spec, "spec.toml", Some(&spec_path)).unwrap_err();
    let SweepError::Spec(l) = &e else { panic!("{e:?}") };
    assert!(l.source.ends_with("base.toml"), "{e}");
    assert_eq!(l.path, "motor.j");
    let expect = FIG3.lines().position(|l| l.starts_with("j = 1.32e-3")).unwrap() + 1;
    assert_eq!(l.line, u32::try_from(expect).ok(), "{e}");
}

#[test]
fn a_controller_fault_is_recorded_like_a_divergence() {
    // The adaptive controller's input bounds default to |θ| ≤ 1e6 rad: a 2e6 rad reference
    // faults the controller at the first sample, t = 0; a 4 rad one runs normally.
    let spec = r#"
name = "fault"
base = "fig3"
runs = 1
seed = 1
controllers = ["adaptive"]
[set]
"timing.duration" = 0.05
"timing.substeps" = 2
friction.kind = "none"
[[grid]]
path = "reference.high"
values = [4.0, 2e6]
"#;
    let d = tmp();
    let r = run(spec, "fault.toml", None, &opts(1), d.path()).unwrap();
    assert_eq!(r.rows, 2, "the faulted run is recorded, not dropped");
    let csv = read(&d.path().join("runs.csv"));
    let (st, div, t, msg, iae) = (
        col(&csv, "status"),
        col(&csv, "diverged"),
        col(&csv, "divergence_time"),
        col(&csv, "message"),
        col(&csv, "iae"),
    );
    let rs = rows(&csv);
    assert_eq!(rs[0][st], "ok", "{:?}", rs[0]);
    assert_eq!((rs[1][st].as_str(), rs[1][div].as_str()), ("diverged", "true"), "{:?}", rs[1]);
    assert_eq!(rs[1][t].parse::<f64>().unwrap(), 0.0);
    assert!(rs[1][msg].contains("controller fault") && rs[1][msg].contains("input beyond bounds"));
    assert!(rs[1][iae].is_empty());
}

#[test]
fn a_cancelled_sweep_stops_and_writes_no_runs_csv() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    let flag = Arc::new(AtomicUsize::new(2)); // a stop request: SIGINT's number
    let out = tmp();
    let o = SweepOptions { stop: Some(flag.clone()), ..opts(2) };
    assert!(matches!(
        run(SHORT, "short.toml", None, &o, out.path()),
        Err(SweepError::Interrupted { signal: 2 })
    ));
    assert!(!out.path().join("runs.csv").exists());
    assert!(!out.path().join("summary.json").exists());
    // The same options with the flag cleared run to the end.
    flag.store(0, Ordering::Relaxed);
    let r = run(SHORT, "short.toml", None, &o, out.path()).unwrap();
    assert_eq!(r.rows, 28);
}

/// The implicit discrete sliding mode runs in a sweep like any controller, its q is a
/// [[grid]] path, and under the sampled plants it does not chatter: its steady total
/// variation of i_q* is a small fraction of CVSC's (the sign law switches ±Q every sample
/// at rest) in every run and grid point.
#[test]
fn the_implicit_law_sweeps_and_does_not_chatter() {
    let dir = tmp();
    let scenario = r#"
name = "implicit-vs-cvsc"
[timing]
duration = 0.8
substeps = 2
[friction]
kind = "none"
[reference]
kind = "step"
amplitude = 1.0
time = 0.0
[[controllers]]
name = "CVSC"
kind = "sliding_mode"
c = 100.0
k = 0.0
switching = { kind = "sign", q = 40.0 }
[[controllers]]
name = "implicit"
kind = "sliding_mode"
c = 100.0
k = 0.0
switching = { kind = "implicit", q = 40.0 }
"#;
    std::fs::write(dir.path().join("implicit.toml"), scenario).unwrap();
    let spec = r#"
name = "implicit-sweep"
base = "implicit.toml"
runs = 3
seed = 7
[[vary]]
path = "motor.j"
mode = "relative"
dist = "uniform"
low = -0.3
high = 0.3
[[grid]]
path = "controllers[1].switching.q"
values = [20.0, 40.0]
"#;
    let spec_path = dir.path().join("spec.toml");
    let out = dir.path().join("out");
    let r = run(spec, "spec.toml", Some(&spec_path), &opts(2), &out).unwrap();
    // 3 runs × 2 grid points × 2 controllers.
    assert_eq!(r.rows, 12);
    let csv = read(&out.join("runs.csv"));
    let (name, tv, status, run_c, q) = (
        col(&csv, "controller"),
        col(&csv, "tv_per_s_steady"),
        col(&csv, "status"),
        col(&csv, "run"),
        col(&csv, "controllers[1].switching.q"),
    );
    let rs = rows(&csv);
    assert!(rs.iter().all(|r| r[status] == "ok"), "{csv}");
    for r in rs.iter().filter(|r| r[name] == "implicit") {
        let cvsc =
            rs.iter().find(|c| c[name] == "CVSC" && c[run_c] == r[run_c] && c[q] == r[q]).unwrap();
        let (a, b): (f64, f64) = (r[tv].parse().unwrap(), cvsc[tv].parse().unwrap());
        assert!(a < 0.1 * b, "implicit {a} A/s vs CVSC {b} A/s: {r:?}");
    }
}
