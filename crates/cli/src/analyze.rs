//! `pmsm analyze`: chattering measured and predicted, the closed loop's frequency response,
//! gain and phase margins of one controller of a scenario. The numbers are
//! [`pmsm_analyze`]'s; this module wires the options, writes the files (all or nothing) and
//! prints the summary.

use std::path::{Path, PathBuf};

use pmsm_analyze::chattering::{self, MEASURED_METHOD, PREDICTED_METHOD};
use pmsm_analyze::{
    log_grid, margins, prepare, sinestream, unwrapped_phase_deg, FrPoint, Injection, SineOptions,
};
use pmsm_output::{Block, Report, Section, Staging, Table, PALETTE};
use pmsm_scenario::Kind;
use pmsm_sim::{file_stem, ControllerLaw, SimConfig};
use serde_json::{json, Value};

use crate::cli::{AnalyzeArgs, AnalyzeWhat, InjectAt};
use crate::commands::{json_text, num, opt, print};
use crate::csv::{to_csv, Column, Precision};
use crate::error::{CliError, Result};
use crate::plot::{render_xy, XyFigure, XyPanel, XySeries};

/// `pmsm analyze`.
pub fn analyze(a: &AnalyzeArgs) -> Result<()> {
    let source = pmsm_scenario::open(Kind::Scenario, &a.scenario, None).map_err(CliError::usage)?;
    let loaded = pmsm_scenario::load(&source.name, &source.text, &a.set.set)?;
    let cfg = loaded.config();
    let Some(index) = cfg.controllers.iter().position(|c| c.name == a.controller) else {
        let names: Vec<&str> = cfg.controllers.iter().map(|c| c.name.as_str()).collect();
        return Err(CliError::usage(format!(
            "--controller: no controller `{}` in {}; available: {}",
            a.controller,
            source.name,
            names.join(", ")
        )));
    };
    let grid = grid(a, cfg.timing.ts)?;
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out/analyze").join(format!(
            "{}-{}",
            file_stem(&cfg.name),
            file_stem(&a.controller)
        ))
    });
    let whats = match a.what {
        Some(w) => vec![w],
        None => vec![AnalyzeWhat::Chattering, AnalyzeWhat::Freqresp, AnalyzeWhat::Margins],
    };
    let mut staging = Staging::new();
    let mut sections = vec![Section {
        heading: "Analysed".into(),
        blocks: vec![Block::Text(format!(
            "Controller `{}` of {} ({} mode, T_s = {} s); frequency grid {} points, {} to {} Hz. Operating point of the injections: the scenario's plant at t = 0 (events removed), at rest, reference held at θ(0) = {} rad.",
            a.controller,
            source.name,
            if matches!(cfg.current, pmsm_sim::CurrentMode::Ideal(_)) { "paper" } else { "drive" },
            cfg.timing.ts,
            grid.len(),
            num(grid[0] / std::f64::consts::TAU),
            num(grid[grid.len() - 1] / std::f64::consts::TAU),
            cfg.initial.theta
        ))],
    }];
    if !matches!(cfg.friction, pmsm_sim::Friction::None) {
        sections[0].blocks.push(Block::Text("Friction is on (as configured): at rest, stick-slip friction holds the rotor against an injection whose torque is below the breakaway level, and the measured response is then ≈ 0; `--set 'friction={kind=\"none\"}'` analyses the frictionless loop.".into()));
    }
    let mut files = Vec::new();
    for what in whats {
        let section = match what {
            AnalyzeWhat::Chattering => {
                chattering_part(cfg, &loaded.sim, index, &grid, &out, &mut staging, &mut files)?
            }
            AnalyzeWhat::Freqresp => {
                let inj = match a.inject {
                    InjectAt::Reference => Injection::Reference,
                    InjectAt::PlantInput => Injection::PlantInput,
                    InjectAt::Load => Injection::Load,
                };
                let amp = (a.amplitude.unwrap_or(default_amplitude(inj)), a.amplitude_slope);
                freqresp_part(cfg, index, inj, amp, &grid, &out, &mut staging, &mut files)?
            }
            AnalyzeWhat::Margins => {
                let amp = (a.amplitude, a.amplitude_slope);
                margins_part(cfg, index, amp, &grid, &out, &mut staging, &mut files)?
            }
        };
        sections.push(section);
    }
    files.push("summary.md".into());
    sections.push(Section {
        heading: "Files".into(),
        blocks: vec![Block::List(files.iter().map(|f| format!("{}/{f}", out.display())).collect())],
    });
    let report = Report {
        title: format!("pmsm analyze {} --controller {}", a.scenario, a.controller),
        sections,
    };
    staging.add(out.join("summary.md"), report.to_markdown(true));
    staging.commit()?;
    print(&report.to_markdown(false));
    Ok(())
}

/// The frequency grid (rad/s) from the options; the last point is the Nyquist frequency
/// unless --f-max is lower.
fn grid(a: &AnalyzeArgs, ts: f64) -> Result<Vec<f64>> {
    let nyquist = 0.5 / ts;
    let f_max = a.f_max.unwrap_or(nyquist);
    if !(a.f_min.is_finite() && a.f_min > 0.0) {
        return Err(CliError::usage(format!("--f-min must be > 0 Hz, got {}", a.f_min)));
    }
    if !(f_max.is_finite() && f_max > a.f_min && f_max <= nyquist) {
        return Err(CliError::usage(format!(
            "--f-max must lie in (--f-min = {}, 1/(2 T_s) = {nyquist}] Hz, got {f_max}",
            a.f_min
        )));
    }
    if !(2..=2000).contains(&a.points) {
        return Err(CliError::usage(format!("--points must be 2 to 2000, got {}", a.points)));
    }
    if let Some(amp) = a.amplitude {
        if !(amp.is_finite() && amp > 0.0) {
            return Err(CliError::usage(format!("--amplitude must be > 0, got {amp}")));
        }
    }
    let mut g = log_grid(a.f_min, f_max, a.points);
    if let Some(last) = g.last_mut() {
        *last = std::f64::consts::TAU * f_max; // exactly (the Nyquist test is exact)
    }
    Ok(g)
}

/// The default injection amplitude: small against the paper's 4 rad steps and tens of A.
fn default_amplitude(inj: Injection) -> f64 {
    match inj {
        Injection::Reference => 0.01,
        Injection::PlantInput => 0.5,
        Injection::Load => 0.1,
        Injection::Surface => 1.0,
    }
}

fn fr_csv(points: &[FrPoint]) -> String {
    let col = |f: fn(&FrPoint) -> f64| points.iter().map(f).collect::<Vec<f64>>();
    let (w, re, im, db, th) =
        (col(|p| p.omega), col(|p| p.h.re), col(|p| p.h.im), col(|p| p.mag_db()), col(|p| p.thd));
    let ph = unwrapped_phase_deg(points);
    let cols = [
        Column { name: "omega", values: Some(&w) },
        Column { name: "re", values: Some(&re) },
        Column { name: "im", values: Some(&im) },
        Column { name: "mag_db", values: Some(&db) },
        Column { name: "phase_deg", values: Some(&ph) },
        Column { name: "thd", values: Some(&th) },
    ];
    // Exact f64: a few hundred rows, read back by python-control for the margins check.
    to_csv(&cols, Precision::F64)
}

/// Stages `dir/name.png|.svg` of `fig`, noting the file names.
fn stage_figure(
    fig: &XyFigure,
    dir: &Path,
    rel: &str,
    name: &str,
    staging: &mut Staging,
    files: &mut Vec<String>,
) -> Result<Block> {
    let (png, svg) = render_xy(fig)?;
    staging.add(dir.join(format!("{name}.png")), png);
    staging.add(dir.join(format!("{name}.svg")), svg.clone());
    files.push(format!("{rel}/{name}.png"));
    files.push(format!("{rel}/{name}.svg"));
    Ok(Block::Figure { caption: fig.title.clone(), png: format!("{rel}/{name}.png"), svg })
}

fn bode(title: String, points: &[FrPoint], unit: &str) -> XyFigure {
    let ph = unwrapped_phase_deg(points);
    let series = |label: &str, pts: Vec<(f64, f64)>| XySeries {
        label: label.into(),
        points: pts,
        color: PALETTE[0],
        markers: false,
    };
    XyFigure {
        title,
        panels: vec![
            XyPanel {
                caption: "Magnitude".into(),
                x_label: "ω (rad/s)".into(),
                y_label: format!("|H| (dB{unit})"),
                log_x: true,
                series: vec![series("|H|", points.iter().map(|p| (p.omega, p.mag_db())).collect())],
            },
            XyPanel {
                caption: "Phase".into(),
                x_label: "ω (rad/s)".into(),
                y_label: "arg H (°)".into(),
                log_x: true,
                series: vec![series(
                    "arg H",
                    points.iter().zip(&ph).map(|(p, &f)| (p.omega, f)).collect(),
                )],
            },
        ],
        panel_size: (800, 320),
    }
}

fn peak_row(name: &str, unit: &str, p: Option<&pmsm_analyze::Peak>) -> [String; 4] {
    match p {
        Some(p) => [
            name.into(),
            num(p.frequency),
            format!("{} {unit}", num(p.amplitude)),
            format!("{} {unit}", num(p.rms)),
        ],
        None => [name.into(), "–".into(), "–".into(), "–".into()],
    }
}

fn serialise<T: serde::Serialize>(v: &T) -> Result<Value> {
    serde_json::to_value(v).map_err(|source| CliError::Serialise { what: "the analysis", source })
}

/// `--what chattering`: `chattering/chattering.json`, `nyquist.csv`, `nyquist.png|.svg`.
fn chattering_part(
    cfg: &SimConfig,
    sim: &pmsm_sim::Simulation,
    index: usize,
    grid: &[f64],
    out: &Path,
    staging: &mut Staging,
    files: &mut Vec<String>,
) -> Result<Section> {
    let (m, _) = chattering::measure(sim, index)?;
    let mut blocks = Vec::new();
    let mut t =
        Table::new(["signal", "dominant frequency (Hz)", "amplitude", "RMS about the mean"]);
    t.push(peak_row("s", "rad/s", m.s.as_ref()));
    t.push(peak_row("i_q*", "A", m.iq_ref.as_ref()));
    t.push(peak_row("θ", "rad", m.theta.as_ref()));
    blocks.push(Block::Text(match m.window {
        Some((a, b)) => format!("Measured over the quiet window {} s to {} s. Method: {MEASURED_METHOD}.", num(a), num(b)),
        None => "No quiet window (the run has no stretch ≥ quiet_after after every step, event and move): nothing measured.".into(),
    }));
    blocks.push(Block::Table(t));
    let dir = out.join("chattering");
    let mut json = json!({ "measured": serialise(&m).unwrap_or(Value::Null), "measured_method": MEASURED_METHOD });
    match chattering::relay_height(cfg, index, m.e_hat_end) {
        Err(why) => {
            blocks.push(Block::Text(format!("Predicted: none — {why}.")));
            json["predicted"] = json!({ "none": why });
        }
        Ok(q) => {
            // Injected at the relay's own output amplitude Q, so that the loop is driven as
            // the switching term drives it (a small signal would leave a rotor held by
            // stick-slip friction at rest).
            // Within half the drive's current limit, if it has one.
            let limit = match &cfg.current {
                pmsm_sim::CurrentMode::Ideal(c) => c.limit,
                pmsm_sim::CurrentMode::Dq(c) => c.limit,
            };
            let amp = if q > 0.0 { q } else { default_amplitude(Injection::Surface) };
            let opts = SineOptions {
                amplitude: limit.map_or(amp, |l| amp.min(0.5 * l)),
                settle_time: 0.1,
                ..SineOptions::default()
            };
            let pr = chattering::predict(cfg, index, q, grid, &opts)?;
            let (g, cycle) = (pr.g, pr.cycle);
            if pr.skipped > 0 {
                blocks.push(Block::Text(format!("{} of the {} frequencies are left out of G: without its switching term the loop faulted or diverged there.", pr.skipped, grid.len())));
            }
            let measured_a = m.s.map(|p| p.amplitude);
            let text = match &cycle {
                Some(c) => format!(
                    "Predicted (relay height Q = {} A): limit cycle at {} Hz{} with amplitude of s {} rad/s (|G| = {} at the crossing, N(a) = {}·Q/a); measured {} Hz, {} rad/s — frequency ratio {}, amplitude ratio {}. Method: {PREDICTED_METHOD}.",
                    num(q),
                    num(c.frequency),
                    if c.nyquist { " (the period-2 oscillation, 1/(2T_s))" } else { "" },
                    num(c.amplitude),
                    num(c.gain),
                    num(c.coefficient),
                    opt(m.s.map(|p| p.frequency)),
                    opt(measured_a),
                    opt(m.s.map(|p| p.frequency / c.frequency)),
                    opt(measured_a.map(|x| x / c.amplitude)),
                ),
                None => format!("Predicted: no limit cycle — G(e^{{jωT_s}}) does not reach −180° on the grid (relay height Q = {} A). Method: {PREDICTED_METHOD}.", num(q)),
            };
            blocks.push(Block::Text(text));
            json["predicted"] = json!({ "relay_height": q, "limit_cycle": serialise(&cycle).unwrap_or(Value::Null), "method": PREDICTED_METHOD });
            staging.add(dir.join("nyquist.csv"), fr_csv(&g));
            files.push("chattering/nyquist.csv".into());
            // The Nyquist plane: G against the locus −1/N(a) (the negative real axis, a ≥ 0).
            let c = cycle.map_or(4.0 / std::f64::consts::PI, |c| c.coefficient);
            let reach = g.iter().map(|p| p.h.re).fold(0.0, f64::min).min(-1e-9) * 1.2;
            let mut series = vec![
                XySeries {
                    label: "G(e^{jωT_s}), u_sw → −s".into(),
                    points: g.iter().map(|p| (p.h.re, p.h.im)).collect(),
                    color: PALETTE[0],
                    markers: false,
                },
                XySeries {
                    label: "−1/N(a) = −a/(cQ), a ≥ 0".into(),
                    points: vec![(0.0, 0.0), (reach, 0.0)],
                    color: PALETTE[1],
                    markers: false,
                },
            ];
            if let Some(cy) = cycle {
                series.push(XySeries {
                    label: format!("predicted a = {} rad/s", num(cy.amplitude)),
                    points: vec![(-cy.gain, 0.0)],
                    color: PALETTE[2],
                    markers: true,
                });
            }
            if let Some(a) = measured_a {
                series.push(XySeries {
                    label: format!("measured a = {} rad/s on the locus", num(a)),
                    points: vec![(-a / (c * q.max(f64::MIN_POSITIVE)), 0.0)],
                    color: PALETTE[3],
                    markers: true,
                });
            }
            let fig = XyFigure {
                title: "Describing function: the loop seen by the switching term and −1/N(a)"
                    .into(),
                panels: vec![XyPanel {
                    caption: "Nyquist plane".into(),
                    x_label: "Re (rad/s per A)".into(),
                    y_label: "Im (rad/s per A)".into(),
                    log_x: false,
                    series,
                }],
                panel_size: (800, 560),
            };
            match stage_figure(&fig, &dir, "chattering", "nyquist", staging, files) {
                Ok(b) => blocks.push(b),
                Err(e) => {
                    blocks.push(Block::Text(format!("(the Nyquist plot could not be drawn: {e})")))
                }
            }
        }
    }
    staging.add(dir.join("chattering.json"), json_text(&json).unwrap_or_default());
    files.push("chattering/chattering.json".into());
    Ok(Section { heading: "Chattering".into(), blocks })
}

fn what_of(inj: Injection) -> (&'static str, &'static str, &'static str) {
    match inj {
        Injection::Reference => ("reference", "θ/θ_d (closed loop)", ""),
        Injection::PlantInput => ("plant input", "L = −u_c/u (loop at the plant input)", ""),
        Injection::Load => ("load", "θ/T_L (disturbance rejection)", " re 1 rad/(N·m)"),
        Injection::Surface => ("plant input", "−s/u_sw", ""),
    }
}

#[allow(clippy::too_many_arguments)]
fn freqresp_part(
    cfg: &SimConfig,
    index: usize,
    inj: Injection,
    (amplitude, slope): (f64, f64),
    grid: &[f64],
    out: &Path,
    staging: &mut Staging,
    files: &mut Vec<String>,
) -> Result<Section> {
    let sim = prepare(cfg)?;
    let opts = SineOptions { amplitude, amplitude_slope: slope, ..SineOptions::default() };
    let pts = sinestream(&sim, index, inj, grid, &opts)?;
    let (at, what, unit) = what_of(inj);
    let dir = out.join("freqresp");
    staging.add(dir.join("freqresp.csv"), fr_csv(&pts));
    files.push("freqresp/freqresp.csv".into());
    let max_thd = pts.iter().map(|p| p.thd).filter(|t| t.is_finite()).fold(0.0, f64::max);
    let mut blocks = vec![Block::Text(format!(
        "Sinestream at the {at} (amplitude {amplitude}·(f / 1 Hz)^{slope} at frequency f, at least {} periods and {} s discarded, at least {} periods and {} samples measured): {what}. Largest THD (harmonics 2–{} below Nyquist): {} %.",
        opts.settle_periods, opts.settle_time, opts.measure_periods, opts.min_samples, opts.harmonics, num(100.0 * max_thd)
    ))];
    let fig = bode(format!("Bode: {what}, sinestream at the {at}"), &pts, unit);
    blocks.push(stage_figure(&fig, &dir, "freqresp", "bode", staging, files)?);
    Ok(Section { heading: "Frequency response".into(), blocks })
}

fn margins_part(
    cfg: &SimConfig,
    index: usize,
    (amplitude, slope): (Option<f64>, f64),
    grid: &[f64],
    out: &Path,
    staging: &mut Staging,
    files: &mut Vec<String>,
) -> Result<Section> {
    let law = cfg.controllers.get(index).map(|c| &c.law);
    if !matches!(law, Some(ControllerLaw::Pid(_) | ControllerLaw::Cascade(_))) {
        return Ok(Section {
            heading: "Margins".into(),
            blocks: vec![Block::Text("Gain and phase margins are defined for the linear controllers (pid, cascade) only; a switching law has no loop gain to break (see the describing-function prediction under Chattering).".into())],
        });
    }
    let sim = prepare(cfg)?;
    let run = |inj, amp| {
        let opts = SineOptions { amplitude: amp, amplitude_slope: slope, ..SineOptions::default() };
        sinestream(&sim, index, inj, grid, &opts)
    };
    let l =
        run(Injection::PlantInput, amplitude.unwrap_or(default_amplitude(Injection::PlantInput)))?;
    let d = run(Injection::Load, default_amplitude(Injection::Load))?;
    let m = margins(&l);
    let worst = d.iter().max_by(|a, b| a.h.norm().total_cmp(&b.h.norm()));
    let dir = out.join("margins");
    staging.add(dir.join("freqresp.csv"), fr_csv(&l));
    staging.add(dir.join("disturbance.csv"), fr_csv(&d));
    let json = json!({
        "loop": "L = -u_c/u, broken at the plant input (i_q*), sinestream",
        "margins": serialise(&m)?,
        "gain_margin_db": m.gain_margin.map(|g| 20.0 * g.log10()),
        "disturbance_peak_rad_per_nm": worst.map(|p| p.h.norm()),
        "disturbance_peak_omega": worst.map(|p| p.omega),
        "disturbance_low_frequency_rad_per_nm": d.first().map(|p| p.h.norm()),
    });
    staging.add(dir.join("margins.json"), json_text(&json)?);
    files.extend([
        "margins/freqresp.csv".to_string(),
        "margins/disturbance.csv".into(),
        "margins/margins.json".into(),
    ]);
    let mut t = Table::new(["quantity", "value"]);
    t.push([
        "gain margin".to_string(),
        m.gain_margin.map_or("– (no phase crossover on the grid)".into(), |g| {
            format!("{} ({} dB) at {} rad/s", num(g), num(20.0 * g.log10()), opt(m.phase_crossover))
        }),
    ]);
    t.push([
        "phase margin".to_string(),
        m.phase_margin.map_or("– (no gain crossover on the grid)".into(), |p| {
            format!("{}° at {} rad/s", num(p), opt(m.gain_crossover))
        }),
    ]);
    t.push([
        "peak |θ/T_L|".to_string(),
        worst.map_or("–".into(), |p| {
            format!("{} rad/(N·m) at {} rad/s", num(p.h.norm()), num(p.omega))
        }),
    ]);
    t.push([
        "|θ/T_L| at the lowest frequency".to_string(),
        d.first().map_or("–".into(), |p| {
            format!("{} rad/(N·m) at {} rad/s", num(p.h.norm()), num(p.omega))
        }),
    ]);
    let fig = bode("Bode: loop transfer L at the plant input".into(), &l, "");
    let fig_d = bode("Bode: disturbance rejection θ/T_L".into(), &d, " re 1 rad/(N·m)");
    Ok(Section {
        heading: "Margins".into(),
        blocks: vec![
            Block::Text("The loop broken at the plant input: L = −u_c/u by sinestream (u = u_c + d the total command, d the injected cosine); margins as python-control's stability_margins defines them.".into()),
            Block::Table(t),
            stage_figure(&fig, &dir, "margins", "bode", staging, files)?,
            stage_figure(&fig_d, &dir, "margins", "disturbance", staging, files)?,
        ],
    })
}
