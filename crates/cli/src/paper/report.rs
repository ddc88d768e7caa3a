//! The measured notes and the report page (`summary.md`, `report.html`).

use super::*;

/// The measured notes the SPEC asks for: the command scale, Ê's growth, and whether K₃ s
/// does most of the work.
pub(super) fn notes(r: &Results<'_>) -> Vec<String> {
    let mut out = Vec::new();
    for id in ["fig3".to_string(), format!("fig3{NOFRICTION}")] {
        let Some(s) = r.scenario(&id) else { continue };
        let Some(run) = s.get("adaptive") else { continue };
        let Some(law) = s.config.controllers.iter().find(|c| c.name == "adaptive").map(|c| &c.law)
        else {
            continue;
        };
        let (k3, c) = match law {
            ControllerLaw::SlidingMode(cfg) => (cfg.k, cfg.c),
            _ => continue,
        };
        let step = run.metrics.steps.first().map_or(0.0, |st| (st.to - st.from).abs());
        let m = &run.metrics;
        out.push(format!(
            "{id}: peak command of the adaptive controller {} A, against K₃·C·|Δθ_d| = {}·{}·{} = {} A expected at a step (the paper's gains assume an unlimited current source: the Table 1 motor is rated 3.71 A). Ê ends at {} A (max {} A) after 4 s: with γ = 2000 it grows by {} A/s per rad/s of |s|.",
            num(m.peak_command),
            num(k3),
            num(c),
            num(step),
            num(k3 * c * step),
            m.e_hat_end.map_or("–".into(), num),
            m.e_hat_max.map_or("–".into(), num),
            num(0.6732 / 1.32e-3 / 2000.0),
        ));
        let quiet = quiet_rows(&run.trace, m, s.config.metrics.quiet_after);
        if let (Some(all), Some(steady)) =
            (shares(&run.trace, None), shares(&run.trace, Some(&quiet)))
        {
            let verdict = if all.proportional > 0.5 {
                "K₃ s does most of the work"
            } else {
                "K₃ s does not do most of the work"
            };
            out.push(format!(
                "{id}: share of ∫|term| dt in u = u_eq + Ê sgn(s) + K₃ s over the whole run: u_eq {} %, Ê sgn(s) {} %, K₃ s {} % — {verdict}; in the quiet rows: u_eq {} %, Ê sgn(s) {} %, K₃ s {} %.",
                num(100.0 * all.u_eq),
                num(100.0 * all.switching),
                num(100.0 * all.proportional),
                num(100.0 * steady.u_eq),
                num(100.0 * steady.switching),
                num(100.0 * steady.proportional),
            ));
        }
    }
    if let Some(d) = r.scenario(DRIVE) {
        let parts: Vec<String> = d
            .runs
            .iter()
            .map(|run| {
                let moves = &run.metrics.moves;
                let settling = if moves.is_empty() {
                    "no planned moves".to_string()
                } else {
                    let (mean, settled, total) =
                        mean_present(moves.iter().map(|m| m.settling_after_end));
                    format!(
                        "2 % settling after the planned move ends {} ms (mean over the {settled} of {total} moves that settle), peak error during moves {}",
                        mean.map_or("–".into(), |t| num(1e3 * t)),
                        mrad(moves.iter().map(|m| m.peak_error).fold(0.0, f64::max))
                    )
                };
                format!(
                    "{}: IAE {} rad·s, max |e| {}, {settling}, clipped {} % of samples, steady TV(u)/s {} A/s",
                    run.name,
                    num(run.metrics.iae),
                    mrad(run.metrics.max_abs_error),
                    num(100.0 * run.metrics.saturated_fraction),
                    run.metrics.tv_per_s_steady.map_or("–".into(), num)
                )
            })
            .collect();
        out.push(format!(
            "The paper's controllers in a real drive ({DRIVE}): {}.",
            parts.join("; ")
        ));
    }
    out.extend(super::drift::notes(r));
    out
}

/// Every assumption behind the runs (SPEC §§1–4 \[assumed\], and the CLI's own).
pub fn assumptions() -> Vec<String> {
    [
        "Controller sampled at T_s = 100 µs with zero-order hold; plant integrated by fixed-step RK4 at 10 µs; run length 4 s (the paper gives none of these).",
        "Paper mode: ideal current source, i_q = i_q*, no current limit (the paper's gains need it: a 4 rad step commands ≈ 2000 A).",
        "Pole pairs P = 2, from K_t = 1.5·P·λ_af with Table 1's K_t = 0.6732 N·m/A and λ_af = 0.2244 Wb.",
        "The controllers' nominal model is Table 1 (Ĵ, B̂, K̂_t) with T̂_L = 0 in u_eq (eq. 39): the load is the unknown disturbance.",
        "Adaptation law eq. 35, dÊ/dt = (1/γ)|s|·K̂_t/Ĵ with γ = 2000 (the text's \"according to (29)\" means (35)), Ê(0) = 0, forward Euler at T_s; no safeguards in paper mode.",
        "sgn(0) = 0 in every switching law.",
        "Fig. 3: square wave 0 → 4 rad, period 2 s, starting at 4 rad (\"two cycles of step commands\"); T_L = 2 N·m from 0.5 s; B → 5B from 2.5 s.",
        "Fig. 4: θ_d = 4 sin(2π·0.5·t) rad; Fig. 5: ±4 rad square wave, period 2 s; both on the nominal plant (no events).",
        "Fig. 6: T_L = 2 N·m from t = 0, and at 1.5 s T_L → 3 N·m, J → 10J, B → 10B; reference as in Fig. 3. PID derivative on the measurement, unfiltered (no impulse at the reference steps).",
        "Friction: eq. 12 read as the Stribeck law [f_c + (f_e − f_c)e^{−(ω/ω_s)²}] sgn(ω) + Bω (the printed Bω inside sign() is a typo), f_e = 2 N·m, f_c = 0.95 N·m, ω_s = 0.1 rad/s, simulated as a Karnopp stick–slip model so that the rotor really sticks.",
        "The figures use the runs WITH friction, because §5 lists the friction parameters among the simulation parameters; every figure is also run without friction and both are reported.",
        "Events take effect at the first sample at or after their time (here exactly on a sample).",
        "The claims are qualitative in the paper; the metrics and thresholds that test them (in the claims table) are this project's.",
        "fig3-drive (SPEC §4): dq model with PI current loops at 20 kHz, V_dc = 300 V (|u| ≤ V_dc/√3), one-sample computation delay, current limit 3× rated = 11.1 A (also the controllers' output limit), 4096-count encoder with a 100 Hz PLL speed estimator, seeded noise (θ 0.2 mrad, currents 20 mA), trapezoidal moves (40 rad/s, 2000 rad/s²) instead of steps, adaptive safeguards on (dead zone 0.5 rad/s, leakage 0.1 1/s, Ê ∈ [0, 10] A, frozen while clipped), and the drive's supervisor (following error ≤ 2π rad, |ω| ≤ 200 rad/s, watchdog 1 ms; a trip would stop the run).",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

pub(super) fn build_report(
    r: &Results<'_>,
    claims: &[Claim],
    notes: &[String],
    written: &[Written],
    out: &Path,
) -> Report {
    let ids = |suffix: &str| -> Vec<&ScenarioRun> {
        FIGURES.iter().filter_map(|f| r.scenario(&format!("{f}{suffix}"))).collect()
    };
    let sweep: Vec<&ScenarioRun> = ["fig3-k3".to_string(), format!("fig3-k3{NOFRICTION}")]
        .iter()
        .filter_map(|id| r.scenario(id))
        .collect();
    let drive: Vec<&ScenarioRun> = r.scenario(DRIVE).into_iter().collect();
    let mut figures = Vec::new();
    for w in written {
        let Some(svg) = &w.svg else { continue };
        let Some(png) = w.files.iter().find(|f| f.ends_with(".png")) else { continue };
        let id = png.split('/').next().unwrap_or("");
        if id.ends_with(NOFRICTION) {
            continue;
        }
        let title = r.scenario(id).map_or_else(String::new, |s| s.title.clone());
        let caption = if id == DRIVE {
            format!("The paper's controllers in a real drive — {title}")
        } else if id == super::drift::DRIFT {
            title
        } else {
            format!("{title} (with friction)")
        };
        figures.push(Block::Figure { caption, png: png.clone(), svg: svg.clone() });
    }
    let mut files: Vec<String> = written.iter().flat_map(|w| w.files.iter().cloned()).collect();
    files.extend(["metrics.json".to_string(), "summary.md".into(), "report.html".into()]);
    let holds =
        |f: fn(&Claim) -> Option<bool>| claims.iter().filter(|c| f(c) == Some(true)).count();
    let band = r.scenario("fig3").map_or(pmsm_sim::MetricsConfig::default().recovery_band, |s| {
        s.config.metrics.recovery_band
    });
    Report {
        title: "Reproduction of Sayed Ahmed, Zhang & Wu (2008): adaptive two-phase sliding-mode position control of a PMSM".into(),
        // A report, not a wall of numbers: one short verdict per claim with its key number
        // (the criteria and the full values folded), then the figures.
        sections: vec![
            Section {
                heading: "The paper's claims".into(),
                blocks: vec![
                    Block::Text(format!(
                        "With friction {} of {} claims hold by the stated criteria; without friction {} of {}.",
                        holds(|c| c.with_friction.holds),
                        claims.len(),
                        holds(|c| c.without_friction.holds),
                        claims.len(),
                    )),
                    Block::Table(verdicts_table(claims)),
                    Block::Details {
                        summary: "Criteria and full measured values".into(),
                        blocks: vec![Block::Table(claims_table(claims))],
                    },
                ],
            },
            Section { heading: "Figures".into(), blocks: figures },
            Section {
                heading: "What was run".into(),
                blocks: vec![Block::Text(format!(
                    "Figs. 3–6 of the paper re-simulated with the Table 1 motor (with the paper's friction, as used for the figures, and without), the paper's five claims tested with numbers, and the same controllers in a realistic drive. Output directory: {}.",
                    out.display()
                ))],
            },
            Section { heading: "Measured notes".into(), blocks: vec![Block::List(notes.to_vec())] },
            Section {
                heading: "Metrics: the figures (with friction)".into(),
                blocks: vec![Block::Table(metrics_table(&ids("")))],
            },
            Section {
                heading: "Metrics: the figures without friction".into(),
                blocks: vec![Block::Table(metrics_table(&ids(NOFRICTION)))],
            },
            Section { heading: "Metrics: K₃ sweep (claim 4)".into(), blocks: vec![Block::Table(metrics_table(&sweep))] },
            super::implicit::section(r),
            Section {
                heading: "The paper's controllers in a real drive".into(),
                blocks: vec![
                    Block::Text("fig3-drive: the Fig. 3 comparison with dq current loops, an 11.1 A current limit, a 4096-count encoder, noise and planned moves (SPEC §4). The paper's gains were designed for an ideal current source; here every controller is clipped to 3× rated current.".into()),
                    Block::Table(metrics_table(&drive)),
                ],
            },
            Section { heading: "Assumptions".into(), blocks: vec![Block::List(assumptions())] },
            Section {
                heading: "Metric definitions".into(),
                blocks: vec![Block::List(vec![
                    "e = θ_d − θ (rad); IAE = ∫|e| dt; rise time 10–90 % and 2 % settling per reference step; overshoot in % of the step.".into(),
                    format!("Per disturbance event, over its window (from the event to the next step or event): deviation caused = max |e − e(t_event⁻)|, with e(t_event⁻) the error at the last sample before the event; recovery time = from the event until |e − e(t_event⁻)| stays within {} (the recovery band; – if it is still outside at the window's end); steady error = e at the window's last sample; peak |e| in the window (includes any error held before the event).", mrad(band)),
                    "Command u = i_q* (A). TV(u)/s steady: Σ|Δu| per second over the quiet rows (≥ 0.3 s after the start, any step and any event). HF RMS: RMS of u after a 100 Hz first-order high-pass over the quiet rows.".into(),
                    "Position ripple (derived): RMS over the quiet rows of e after the same 100 Hz high-pass.".into(),
                    "Shares (derived): ∫|term| dt of each term of u = u_eq + u_sw + K s (the command before the output limit), each term as the controller reports it (trace columns u_eq, u_sw, u_ks).".into(),
                ])],
            },
            Section {
                heading: "Files".into(),
                blocks: vec![Block::Details {
                    summary: format!("The {} files written", files.len()),
                    blocks: vec![Block::List(files)],
                }],
            },
        ],
    }
}
