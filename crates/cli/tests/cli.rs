//! End-to-end tests of the `pmsm` binary: every command, every class of input error, the
//! output contract, and golden metrics of the paper scenarios derived from physics (with
//! tolerances, never exact floats).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scenario(name: &str) -> PathBuf {
    repo().join("scenarios").join(format!("{name}.toml"))
}

/// `pmsm run FILE --out OUT --set timing.duration=SECONDS` (shortened to keep tests fast).
fn run_short(file: &Path, out: &Path, seconds: f64) -> assert_cmd::assert::Assert {
    pmsm()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--set", &format!("timing.duration={seconds}")])
        .assert()
}

/// Writes `text` to a scenario file in a fresh temporary directory.
fn write_scenario(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn fig3_text() -> String {
    std::fs::read_to_string(scenario("fig3")).unwrap()
}

/// `pmsm paper` is run once per test binary; the tests read its output.
fn paper_out() -> &'static Path {
    static OUT: OnceLock<tempfile::TempDir> = OnceLock::new();
    OUT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        pmsm()
            .args(["paper", "--out"])
            .arg(dir.path().join("paper"))
            .assert()
            .success()
            .stdout(predicate::str::contains("The paper's claims"));
        dir
    })
    .path()
}

fn metrics() -> &'static Value {
    static M: OnceLock<Value> = OnceLock::new();
    M.get_or_init(|| {
        let text = std::fs::read_to_string(paper_out().join("paper/metrics.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    })
}

fn m(fig: &str, ctl: &str, key: &str) -> f64 {
    metrics()[fig][ctl][key].as_f64().unwrap_or_else(|| panic!("{fig}/{ctl}/{key} missing"))
}

fn mean_step(fig: &str, ctl: &str, key: &str) -> f64 {
    let steps = metrics()[fig][ctl]["steps"].as_array().unwrap();
    let v: Vec<f64> = steps.iter().map(|s| s[key].as_f64().unwrap()).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: got {got}, expected {want} ± {}%",
        rel * 100.0
    );
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    let reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let (w, h) = (reader.info().width, reader.info().height);
    assert!(w >= 600 && h >= 300, "{}: {w}×{h}", path.display());
}

fn assert_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let t = text.trim();
    assert!(
        t.starts_with("<svg") || t.starts_with("<?xml"),
        "{} does not start like SVG",
        path.display()
    );
    assert!(t.ends_with("</svg>"), "{} is not closed", path.display());
    assert!(t.contains("<polyline") || t.contains("<path"), "{} has no lines", path.display());
}

// ------------------------------------------------------------------------------------
// Commands and usage
// ------------------------------------------------------------------------------------

#[test]
fn help_for_every_command() {
    pmsm()
        .arg("--help")
        .assert()
        .success()
        .stdout(predicate::str::contains("paper").and(predicate::str::contains("Exit status")));
    for cmd in [
        &["paper"][..],
        &["run"],
        &["validate"],
        &["scenario"],
        &["scenario", "list"],
        &["scenario", "show"],
    ] {
        pmsm().args(cmd).arg("--help").assert().success().stdout(predicate::str::contains("Usage"));
    }
}

#[test]
fn usage_errors_exit_2() {
    pmsm().assert().code(2);
    pmsm()
        .arg("bogus")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unrecognized subcommand"));
    pmsm().args(["paper", "--no-such-flag"]).assert().code(2);
    pmsm().arg("run").assert().code(2).stderr(predicate::str::contains("SCENARIO.toml"));
}

#[test]
fn scenario_list_names_every_builtin() {
    let out = pmsm().args(["scenario", "list"]).assert().success().get_output().stdout.clone();
    let text = String::from_utf8(out).unwrap();
    for name in ["fig3", "fig4", "fig5", "fig6", "fig3-drive", "scurve-cogging"] {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{name} "))),
            "{name} not listed:\n{text}"
        );
    }
}

#[test]
fn scenario_show_round_trips_through_validate_and_run_for_every_builtin() {
    for name in ["fig3", "fig4", "fig5", "fig6", "fig3-drive", "scurve-cogging"] {
        let out =
            pmsm().args(["scenario", "show", name]).assert().success().get_output().stdout.clone();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            std::fs::read_to_string(scenario(name)).unwrap(),
            "{name}: show differs from the file"
        );
        let (dir, path) = write_scenario(&text);
        pmsm()
            .arg("validate")
            .arg(&path)
            .assert()
            .success()
            .stdout(predicate::str::starts_with("ok: "));
        // `run` accepts it unchanged (shortened with --set to keep the test fast).
        let out = dir.path().join("out");
        run_short(&path, &out, 0.05).success();
        assert!(out.join("metrics.json").is_file(), "{name}: no metrics.json");
    }
}

#[test]
fn scenario_show_unknown_name_exits_2_and_lists_names() {
    pmsm()
        .args(["scenario", "show", "fig9"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("fig3-drive"));
}

// ------------------------------------------------------------------------------------
// Input errors: exit 2, the field named with line and column, nothing written
// ------------------------------------------------------------------------------------

/// Runs `pmsm run` on `text` with `sets`; expects exit 2, every needle in stderr, and no
/// output directory.
fn rejects(text: &str, sets: &[&str], needles: &[&str]) {
    let (dir, path) = write_scenario(text);
    let out = dir.path().join("out");
    let mut cmd = pmsm();
    cmd.arg("run").arg(&path).arg("--out").arg(&out);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let assert = cmd.assert().code(2);
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks {n:?}:\n{stderr}");
    }
    assert!(!out.exists(), "output directory created for a bad input");
    // validate reports the same error.
    let mut v = pmsm();
    v.arg("validate").arg(&path);
    for s in sets {
        v.args(["--set", s]);
    }
    v.assert().code(2);
}

#[test]
fn unknown_key_is_named_with_line_and_column() {
    let text = fig3_text().replace("kp_pos = 10.0", "kp_poss = 10.0");
    let line = text.lines().position(|l| l.starts_with("kp_poss")).unwrap() + 1;
    rejects(
        &text,
        &[],
        &[
            &format!("s.toml:{line}:1"),
            "`controllers[0].kp_poss`",
            "unknown field",
            "expected one of",
        ],
    );
}

#[test]
fn unknown_key_inside_an_inline_table_is_located() {
    let text = fig3_text().replace("gamma = 2000.0,", "gamma = 2000.0, gama = 1.0,");
    rejects(&text, &[], &["`controllers[3].switching.gama`", "unknown field `gama`"]);
}

#[test]
fn wrong_type_names_field_and_expected_type() {
    let text = fig3_text().replace("kp_pos = 10.0", "kp_pos = \"ten\"");
    let line = text.lines().position(|l| l.starts_with("kp_pos")).unwrap() + 1;
    rejects(
        &text,
        &[],
        &[
            &format!(":{line}:1"),
            "`controllers[0].kp_pos`",
            "invalid type: string \"ten\", expected f64",
        ],
    );
    let text = fig3_text().replace("duration = 4.0", "duration = [4.0]");
    rejects(&text, &[], &["`timing.duration`", "expected f64"]);
}

#[test]
fn negative_or_zero_inertia_is_rejected() {
    for bad in ["-1.32e-3", "0.0"] {
        let text = fig3_text().replace("j = 1.32e-3\n", &format!("j = {bad}\n"));
        let line = text.lines().position(|l| l.starts_with("j = ")).unwrap() + 1;
        rejects(&text, &[], &[&format!("s.toml:{line}:1"), "`motor.j`", "must be > 0"]);
    }
}

#[test]
fn nan_is_rejected() {
    let text = fig3_text().replace("q = 40.0", "q = nan");
    rejects(&text, &[], &["`controllers[1].switching.q`", "finite"]);
    rejects(&fig3_text(), &["motor.r=nan"], &["`motor.r`", "finite", "--set motor.r=nan"]);
}

#[test]
fn empty_file_is_rejected() {
    rejects("", &[], &["empty"]);
    rejects("# only a comment\n", &[], &["controllers"]);
}

#[test]
fn syntax_error_has_line_and_column() {
    rejects("[timing]\nts = = 1\n", &[], &["s.toml:2:", "TOML"]);
}

#[test]
fn missing_file_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    pmsm()
        .args(["run", "/no/such/scenario.toml", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot read /no/such/scenario.toml"));
    assert!(!out.exists());
    pmsm().args(["validate", "/no/such/scenario.toml"]).assert().code(2);
}

#[test]
fn bad_set_exits_2_naming_the_argument() {
    let text = fig3_text();
    rejects(&text, &["motor.j"], &["bad --set `motor.j`", "KEY.PATH=VALUE"]);
    rejects(&text, &["motor.jj=1"], &["`motor.jj`", "unknown field"]);
    rejects(&text, &["controllers.9.c=1"], &["`controllers` has 4 elements, no index 9"]);
    rejects(&text, &["motor.j=-1"], &["`motor.j`", "must be > 0", "--set motor.j=-1"]);
    rejects(&text, &["timing.ts=fast"], &["`timing.ts`", "expected f64"]);
    rejects(&text, &["motor.j.x=1"], &["`motor.j` is a float, not a table"]);
}

#[test]
fn bad_set_on_paper_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    pmsm()
        .args(["paper", "--set", "motor.j=0", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`motor.j`"));
    assert!(!out.exists());
}

#[test]
fn divergence_exits_1_and_writes_nothing() {
    // The plant's inertia 1000× below the controllers' nominal model: the adaptive law's
    // sampled K₃ s term, (K_t/J)·K₃·T_s ≈ 255 ≫ 2, is unstable and the speed runs away.
    let text = fig3_text().replace("j = 1.32e-3\n", "j = 1.32e-6\n");
    let (dir, path) = write_scenario(&text);
    let out = dir.path().join("out");
    pmsm()
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("diverged").and(predicate::str::contains("t = ")));
    assert!(!out.exists());
}

// ------------------------------------------------------------------------------------
// pmsm run: output contract
// ------------------------------------------------------------------------------------

#[test]
fn run_writes_the_contract_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    run_short(&scenario("fig3"), &out, 1.0)
        .success()
        .stdout(predicate::str::contains("| fig3 | adaptive |"));
    for ctl in ["p-pi", "cvsc", "two-phase", "adaptive"] {
        let csv = std::fs::read_to_string(out.join(format!("fig3/{ctl}.csv"))).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t,theta_ref,theta,omega,iq_ref,iq,s,e_hat,omega_ref,load_torque,u_eq,u_sw,u_ks"
        );
        let rows: Vec<&str> = lines.collect();
        // Row k at t = k·T_s for k = 0 … n − 1, n = 1 s / 100 µs.
        assert_eq!(rows.len(), 10_000, "{ctl}");
        let t_last: f64 = rows[9_999].split(',').next().unwrap().parse().unwrap();
        assert!((t_last - 0.9999).abs() < 1e-6);
        let e_hat_empty = rows[1].split(',').nth(7).unwrap().is_empty();
        assert_eq!(e_hat_empty, ctl != "adaptive", "{ctl}: e_hat column");
    }
    assert_png(&out.join("fig3/fig3.png"));
    assert_svg(&out.join("fig3/fig3.svg"));
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(json["fig3"]["CVSC"]["iae"].as_f64().unwrap() > 0.0);
    assert!(std::fs::read_to_string(out.join("summary.md")).unwrap().contains("| fig3 | P-PI |"));
    // No temporary files left behind.
    for entry in std::fs::read_dir(out.join("fig3")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.starts_with(".pmsm-tmp"), "{name}");
    }
}

#[test]
fn drive_csv_has_the_drive_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    run_short(&scenario("fig3-drive"), &out, 0.2).success();
    let csv = std::fs::read_to_string(out.join("fig3-drive/adaptive.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "t,theta_ref,theta,omega,iq_ref,iq,s,e_hat,omega_ref,load_torque,id,ud,uq,theta_meas,omega_meas,u_eq,u_sw,u_ks"
    );
    // The drive clips every command to 11.1 A.
    for line in csv.lines().skip(1) {
        let iq_ref: f64 = line.split(',').nth(4).unwrap().parse().unwrap();
        assert!(iq_ref.abs() <= 11.1 + 1e-4, "{line}");
    }
}

// ------------------------------------------------------------------------------------
// pmsm paper: files and golden metrics
// ------------------------------------------------------------------------------------

#[test]
fn paper_writes_every_promised_file() {
    let root = paper_out().join("paper");
    for f in ["metrics.json", "summary.md", "report.html"] {
        assert!(std::fs::metadata(root.join(f)).unwrap().len() > 0, "{f} empty");
    }
    let figs: [(&str, &[&str]); 5] = [
        ("fig3", &["p-pi", "cvsc", "two-phase", "adaptive"]),
        ("fig4", &["adaptive"]),
        ("fig5", &["adaptive"]),
        ("fig6", &["pid", "adaptive"]),
        ("fig3-drive", &["p-pi", "cvsc", "two-phase", "adaptive"]),
    ];
    for (fig, ctls) in figs {
        let variants: Vec<String> = if fig == "fig3-drive" {
            vec![fig.into()]
        } else {
            vec![fig.into(), format!("{fig}-nofriction")]
        };
        for v in variants {
            for c in ctls {
                let p = root.join(format!("{v}/{c}.csv"));
                assert!(
                    std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false),
                    "{} missing or empty",
                    p.display()
                );
            }
            assert_png(&root.join(format!("{v}/{v}.png")));
            assert_svg(&root.join(format!("{v}/{v}.svg")));
        }
    }
}

#[test]
fn summary_has_five_computed_claims() {
    let md = std::fs::read_to_string(paper_out().join("paper/summary.md")).unwrap();
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| ") && l.chars().nth(2).is_some_and(|c| c.is_ascii_digit()))
        .collect();
    // The verdicts (one line per claim, with its key number), then the table with the
    // criteria and the full values (folded in the HTML): five claims each.
    assert_eq!(rows.len(), 10, "{md}");
    for (i, r) in rows.iter().enumerate() {
        assert!(r.starts_with(&format!("| {} |", i % 5 + 1)), "{r}");
        let verdicts = r.matches("| holds |").count() + r.matches("| does not hold |").count();
        assert_eq!(verdicts, 2, "claim row without two verdicts: {r}");
    }
    assert!(md.contains("**Criteria and full measured values**"));
    assert!(md.contains("## Metrics: the figures (with friction)"));
}

#[test]
fn report_is_self_contained_with_assumptions() {
    let html = std::fs::read_to_string(paper_out().join("paper/report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.matches("<svg").count() >= 5, "figures not inlined");
    assert!(html.contains("The paper&#39;s controllers in a real drive"));
    // It reads like a report: one short verdict table, the criteria and full values folded
    // away, then the figures (before any other table).
    let details = html.find("<details>\n<summary>Criteria and full measured values</summary>");
    let first_figure = html.find("<figure").unwrap();
    let after_details = html.find("</details>").unwrap();
    assert!(details.is_some_and(|d| d < first_figure), "criteria not folded before the figures");
    assert!(
        html[after_details..first_figure].find("<table").is_none(),
        "a table before the figures"
    );
    assert_eq!(html[..first_figure].matches("<section>").count(), 2, "figures not second");
    for needle in ["Assumptions", "2000 A", "K₃ s does", "WITH friction", "Pole pairs P = 2"] {
        assert!(html.contains(needle), "report lacks {needle:?}");
    }
    assert!(!html.contains("src=\"http") && !html.contains("<link"), "external resource");
}

#[test]
fn golden_command_peaks_follow_from_the_gains() {
    // At a step of Δθ_d the controllers see e = Δθ_d with ω = 0 and θ̇_d = θ̈_d = 0, so
    // u_eq = 0 and the first command is:
    // adaptive, eq. 42: K₃·s = K₃·C·Δθ_d = 5·100·4 = 2000 A (Fig. 5: Δθ_d = 8 → 4000 A);
    // P-PI: K_pω·K_pθ·Δθ_d = 5·10·4 = 200 A; PID (derivative on θ): K_P·Δθ_d = 800 A;
    // CVSC: ≤ |u_eq| + Q₁ — its peak comes later, when u_eq = (Ĵ/K̂_t)·C·(−ω) is large.
    assert_close("fig3 adaptive peak", m("fig3", "adaptive", "peak_command"), 2000.0, 0.01);
    assert_close("fig5 adaptive peak", m("fig5", "adaptive", "peak_command"), 4000.0, 0.01);
    assert_close("fig3 P-PI peak", m("fig3", "P-PI", "peak_command"), 200.0, 0.02);
    assert_close("fig6 PID peak", m("fig6", "PID", "peak_command"), 800.0, 0.01);
    assert_close(
        "fig3-nofriction adaptive peak",
        m("fig3-nofriction", "adaptive", "peak_command"),
        2000.0,
        0.01,
    );
}

#[test]
fn golden_sliding_mode_step_response_is_set_by_c() {
    // On the surface s = C e + ė = 0 the error decays as e^(−C t): 10–90 % rise time
    // ln 9 / C and 2 % settling time ln 50 / C, with C = 100 /s.
    for fig in ["fig3", "fig3-nofriction"] {
        for ctl in ["CVSC", "two-phase", "adaptive"] {
            let rise = mean_step(fig, ctl, "rise_time");
            assert!(
                rise >= 0.95 * 9f64.ln() / 100.0,
                "{fig}/{ctl}: rise {rise} faster than the surface allows"
            );
        }
        assert_close(
            &format!("{fig} adaptive rise"),
            mean_step(fig, "adaptive", "rise_time"),
            9f64.ln() / 100.0,
            0.05,
        );
        assert_close(
            &format!("{fig} adaptive settling"),
            mean_step(fig, "adaptive", "settling_time"),
            50f64.ln() / 100.0,
            0.05,
        );
    }
}

#[test]
fn golden_final_positions_reach_the_reference() {
    for (fig, ctls) in [
        ("fig3", &["P-PI", "CVSC", "two-phase", "adaptive"][..]),
        ("fig5", &["adaptive"]),
        ("fig6", &["PID", "adaptive"]),
    ] {
        for v in [fig.to_string(), format!("{fig}-nofriction")] {
            for c in ctls {
                let e = m(&v, c, "final_error");
                assert!(e < 0.02, "{v}/{c}: final |e| = {e} rad");
            }
        }
    }
    // Fig. 4 sine tracking: the error stays below 1 % of the amplitude throughout.
    assert!(m("fig4", "adaptive", "max_abs_error") < 0.04);
}

#[test]
fn golden_cvsc_chatters_at_its_switching_gain() {
    // Q₁ sgn(s) flipping every sample gives |Δu| = 2 Q₁ per sample: TV/s ≤ 2·40/100 µs =
    // 8e5 A/s; a sliding CVSC chatters at a large fraction of that. The adaptive law's
    // Ê sgn(s) has Ê < 1 A, so its steady TV/s is orders of magnitude below.
    for v in ["fig3", "fig3-nofriction"] {
        let tv = m(v, "CVSC", "tv_per_s_steady");
        assert!(tv <= 8e5 * 1.001 && tv > 0.5 * 8e5, "{v}: CVSC TV/s {tv}");
        assert!(m(v, "adaptive", "tv_per_s_steady") < 1e-3 * tv);
    }
}

#[test]
fn golden_adaptive_gain_integrates_eq_35_from_the_trace() {
    // Ê(t) = Σ ts·(K̂_t/Ĵ)/γ·|s_k| with Ê(0) = 0, recomputed from the CSV's s column.
    let csv = std::fs::read_to_string(paper_out().join("paper/fig3/adaptive.csv")).unwrap();
    let mut integral = 0.0;
    let mut last_e_hat = 0.0;
    let rate = 1e-4 * (0.6732 / 1.32e-3) / 2000.0;
    for line in csv.lines().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        last_e_hat = cols[7].parse().unwrap();
        let s: f64 = cols[6].parse().unwrap();
        // Ê in row k was computed from rows 0 … k−1: add |s_k| after reading Ê_k.
        integral += rate * s.abs();
    }
    let last_s_term =
        rate * csv.lines().last().unwrap().split(',').nth(6).unwrap().parse::<f64>().unwrap().abs();
    assert_close("Ê end from eq. 35", last_e_hat, integral - last_s_term, 0.01);
    assert_close("metrics e_hat_end", m("fig3", "adaptive", "e_hat_end"), last_e_hat, 1e-4);
}

#[test]
fn golden_load_step_deviation_is_what_k3_s_needs_to_carry_the_load() {
    // Fig. 3 without friction, adaptive: settled at 0.5 s (e decays with 1/C = 10 ms after the
    // step at 0), so e(0.5 s⁻) ≈ 0. The 2 N·m load needs i_q = T_L/K_t = 2.971 A; on the
    // surface (ė = 0, u_eq = 0 at rest) K₃·C·e + Ê = T_L/K_t, so the error the load causes is
    // (T_L/K_t − Ê)/(K₃·C), between (2.971 − Ê_max)/500 and 2.971/500 = 5.94 mrad, and the
    // error does not come back within 1 mrad of its pre-event value: no recovery time.
    let ev = &metrics()["fig3-nofriction"]["adaptive"]["events"];
    let f = |i: usize, k: &str| ev[i][k].as_f64().unwrap_or_else(|| panic!("events[{i}].{k}"));
    let i_load = 2.0 / 0.6732;
    let e_hat_max = m("fig3-nofriction", "adaptive", "e_hat_max");
    let (lo, hi) = ((i_load - e_hat_max) / 500.0, i_load / 500.0);
    assert!(f(0, "error_before").abs() < 1e-6);
    for k in ["peak_deviation", "steady_error"] {
        assert!(f(0, k) >= lo && f(0, k) <= hi * 1.001, "{k} {} not in [{lo}, {hi}]", f(0, k));
    }
    assert!(ev[0]["recovery_time"].is_null());
    // B → 5B at 2.5 s hits a rotor at rest (ω ≈ 0, so B ω ≈ 0): almost no deviation, though
    // the absolute error in that window is the load's ≈ 5 mrad.
    assert!(f(1, "peak_deviation") < 0.5e-3, "{}", f(1, "peak_deviation"));
    assert!(f(1, "peak_abs_error") > lo);
    assert_eq!(f(1, "recovery_time"), 0.0);
}

#[test]
fn controller_fault_at_t_0_exits_2_and_writes_nothing() {
    // A 1e300 rad reference is beyond every controller's input bounds (1e6 rad): each faults
    // at the first sample and outputs 0 A. Knowable before the run, so bad input (issue 10).
    let text = fig3_text().replace("high = 4.0\n", "high = 1e300\n");
    assert!(text.contains("high = 1e300"));
    let (dir, path) = write_scenario(&text);
    let out = dir.path().join("out");
    pmsm().arg("run").arg(&path).arg("--out").arg(&out).assert().code(2).stderr(
        predicate::str::contains("fails at t = 0: controller fault at t = 0.000000 s")
            .and(predicate::str::contains("input beyond bounds")),
    );
    assert!(!out.exists());
}

#[test]
fn paper_compares_the_implicit_law_with_cvsc_and_the_adaptive_law() {
    let root = paper_out().join("paper");
    for c in ["cvsc", "adaptive", "implicit"] {
        let p = root.join(format!("fig3-implicit/{c}.csv"));
        assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{p:?}");
    }
    assert_png(&root.join("fig3-implicit/fig3-implicit.png"));
    // The implicit law does not switch at rest: its steady chattering is a small fraction of
    // CVSC's (which switches ±Q₁ at the sample rate), with the same surface and bound.
    let (imp, cvsc) = (
        m("fig3-implicit", "implicit", "tv_per_s_steady"),
        m("fig3-implicit", "CVSC", "tv_per_s_steady"),
    );
    assert!(imp < 0.1 * cvsc, "implicit {imp} A/s vs CVSC {cvsc} A/s");
    let md = std::fs::read_to_string(root.join("summary.md")).unwrap();
    assert!(md.contains("## The implicit sliding mode beside CVSC and the adaptive law"), "{md}");
}
