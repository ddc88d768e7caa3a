//! The paper's stick–slip friction in Figs. 3–6 (issue 11): the `exact` integrator
//! (event-located piecewise solution, `src/piecewise.rs`) and today's RK4 at 10 µs, each
//! against a tight reference written here: the same sampled-data loop (the crate's
//! controllers and reference generators, events at their ticks), with the plant integrated
//! by an adaptive Dormand–Prince 5(4) method at a 1e-12 tolerance whose stick/slip
//! transitions (ω = 0) are located by bisection on the step length.
//!
//! Goals (issue 11): for the smooth adaptive law θ within 1e-6 rad of the reference at every
//! sample; for the chattering laws (CVSC, two-phase, P-PI, PID) IAE and the event deviations
//! within 1 %.

use pmsm_control::{Measurement, PositionController};
use pmsm_sim::{
    events, Friction, Integrator, Metrics, MetricsSink, PlantParams, Row, RunInfo, SimConfig,
    Simulation, Sink, StickSlip,
};

fn scenario(text: &str) -> SimConfig {
    toml::from_str(text).expect("scenario parses")
}

/// The figures' scenarios as shipped: 4 s in a release build (`.ci/run` runs this file with
/// `--release`), cut to 0.6 s (the start-up and the load step at 0.5 s; Fig. 6 its
/// nominal phase) in a debug build, where the whole comparison would take minutes.
fn figures() -> Vec<SimConfig> {
    let mut v = vec![
        scenario(include_str!("../../../scenarios/fig3.toml")),
        scenario(include_str!("../../../scenarios/fig4.toml")),
        scenario(include_str!("../../../scenarios/fig5.toml")),
        scenario(include_str!("../../../scenarios/fig6.toml")),
    ];
    if cfg!(debug_assertions) {
        for c in &mut v {
            c.timing.duration = 0.6;
        }
    }
    v
}

/// The stick–slip law written out again (SPEC §1, eq. 12 corrected): branch σ of the
/// mechanics, `J ω̇ = F − B ω − σ [f_c + (f_e − f_c) e^{−(ω/ω_s)²}]`.
struct Branch {
    f: f64,
    b: f64,
    j: f64,
    fc: f64,
    fe: f64,
    ws: f64,
    sigma: f64,
}

impl Branch {
    fn rhs(&self, w: f64) -> f64 {
        let st = self.fc + (self.fe - self.fc) * (-(w / self.ws) * (w / self.ws)).exp();
        (self.f - self.b * w - self.sigma * st) / self.j
    }

    /// One Dormand–Prince 5(4) step (Hairer, Nørsett, Wanner, *Solving ODEs I*, §II.5,
    /// Table 5.2) of (θ, ω): the 5th-order solution and the error estimate on ω.
    fn dp5(&self, x: [f64; 2], h: f64) -> ([f64; 2], f64) {
        const A: [[f64; 6]; 6] = [
            [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
            [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
        ];
        const E: [f64; 7] = [
            71.0 / 57600.0,
            0.0,
            -71.0 / 16695.0,
            71.0 / 1920.0,
            -17253.0 / 339200.0,
            22.0 / 525.0,
            -1.0 / 40.0,
        ];
        let mut kw = [0.0; 7]; // ω̇ at the stages
        let mut kt = [0.0; 7]; // θ̇ = ω at the stages
        kw[0] = self.rhs(x[1]);
        kt[0] = x[1];
        for s in 0..6 {
            let w = x[1] + h * (0..=s).map(|i| A[s][i] * kw[i]).sum::<f64>();
            kt[s + 1] = w;
            kw[s + 1] = self.rhs(w);
        }
        let b = A[5];
        let theta = x[0] + h * (0..6).map(|i| b[i] * kt[i]).sum::<f64>();
        let omega = x[1] + h * (0..6).map(|i| b[i] * kw[i]).sum::<f64>();
        let err = h * (0..7).map(|i| E[i] * kw[i]).sum::<f64>();
        ([theta, omega], err.abs())
    }
}

/// Relative tolerance of the reference on ω per step (mixed with 1e-3 rad/s absolute).
const RTOL: f64 = 1e-12;

/// One sample of `ts` of the reference plant (held i_q): event-located adaptive DP5(4).
fn reference_sample(p: &PlantParams, f: &StickSlip, x: &mut [f64; 2], iq: f64, ts: f64, rtol: f64) {
    let tol = |w: f64| rtol * (1e-3 + w.abs());
    let force = p.kt() * iq - p.load_torque;
    let mut t = 0.0;
    let mut h = ts;
    while t < ts {
        let w = x[1];
        let sigma = if w != 0.0 {
            w.signum()
        } else if force.abs() <= f.fe {
            return; // stuck: |F| ≤ f_e at rest
        } else {
            force.signum()
        };
        let br = Branch { f: force, b: p.b, j: p.j, fc: f.fc, fe: f.fe, ws: f.omega_s, sigma };
        h = h.min(ts - t);
        let (y, err) = br.dp5(*x, h);
        if err > tol(w) {
            h *= (0.9 * (tol(w) / err).powf(0.2)).max(0.1);
            continue;
        }
        if sigma * y[1] < 0.0 || y[1] == 0.0 {
            // ω = 0 inside this step: bisection on the step length to 1e-16 s.
            let (mut lo, mut hi) = (0.0, h);
            while hi - lo > 1e-16 {
                let mid = 0.5 * (lo + hi);
                if sigma * br.dp5(*x, mid).0[1] > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            *x = br.dp5(*x, hi).0;
            x[1] = 0.0;
            t += hi;
            h = ts;
            continue;
        }
        *x = y;
        t += h;
        h *= (0.9 * (tol(w) / err.max(1e-300)).powf(0.2)).min(5.0);
    }
}

/// Collects θ of every row and the metrics.
struct Collect {
    theta: Vec<f64>,
    metrics: MetricsSink,
}

impl Sink for Collect {
    fn begin(&mut self, info: &RunInfo) {
        self.metrics.begin(info);
    }
    fn record(&mut self, row: &Row) {
        self.theta.push(row.theta);
        self.metrics.record(row);
    }
}

/// The reference run of controller `i` of `cfg`: θ per sample and the metrics.
fn reference_run(cfg: &SimConfig, i: usize, rtol: f64) -> (Vec<f64>, Metrics) {
    let Friction::StickSlip(f) = cfg.friction.clone() else { panic!("stick-slip scenario") };
    let sim = Simulation::new(cfg.clone()).unwrap();
    let mut c = sim.controller(i).unwrap();
    let r = sim.reference().unwrap();
    let ts = cfg.timing.ts;
    let mut p = PlantParams::new(&cfg.motor, cfg.friction.clone(), cfg.load.torque);
    let order = events::schedule(&cfg.events, ts, &p).unwrap();
    let mut sink = Collect { theta: Vec::new(), metrics: MetricsSink::new(cfg.metrics.clone()) };
    sink.begin(&RunInfo { ts, n_ticks: cfg.n_ticks() });
    let mut x = [cfg.initial.theta, cfg.initial.omega];
    let mut next = 0;
    for k in 0..cfg.n_ticks() {
        let mut event = false;
        while next < order.len() && order[next].0 <= k {
            cfg.events[order[next].1].action.apply(&mut p);
            next += 1;
            event = true;
        }
        let t = k as f64 * ts;
        let rf = r.at(t);
        let m = Measurement { theta: x[0], omega: x[1], currents: None };
        let cmd = c.update(&rf, &m);
        let iq = cmd.iq_ref;
        // The fields the compared metrics (IAE, event deviations) read.
        sink.record(&Row {
            k,
            t,
            theta_ref: rf.theta,
            omega_ref: rf.omega,
            theta: x[0],
            omega: x[1],
            iq_ref: iq,
            iq,
            load_torque: p.load_torque,
            event,
            ..Row::default()
        });
        reference_sample(&p, &f, &mut x, iq, ts, rtol);
    }
    (sink.theta, sink.metrics.finish())
}

/// The crate's run of controller `i` of `cfg` with `integrator`.
fn crate_run(cfg: &SimConfig, i: usize, integrator: Integrator) -> (Vec<f64>, Metrics) {
    let mut cfg = cfg.clone();
    cfg.timing.integrator = integrator;
    let sim = Simulation::new(cfg.clone()).unwrap();
    let mut c = sim.controller(i).unwrap();
    let mut sink = Collect { theta: Vec::new(), metrics: MetricsSink::new(cfg.metrics.clone()) };
    sim.run(&mut c, &mut sink).unwrap();
    (sink.theta, sink.metrics.finish())
}

struct Deviation {
    max_theta: f64,
    iae: f64,
    event: f64,
}

fn deviation(a: &(Vec<f64>, Metrics), r: &(Vec<f64>, Metrics)) -> Deviation {
    assert_eq!(a.0.len(), r.0.len());
    let max_theta = a.0.iter().zip(&r.0).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let iae = ((a.1.iae - r.1.iae) / r.1.iae).abs();
    assert_eq!(a.1.events.len(), r.1.events.len());
    let event =
        a.1.events
            .iter()
            .zip(&r.1.events)
            .map(|(x, y)| ((x.peak_deviation - y.peak_deviation) / y.peak_deviation).abs())
            .fold(0.0, f64::max);
    Deviation { max_theta, iae, event }
}

/// Runs every controller of Figs. 3–6 accepted by `pick` by the reference, `exact` and RK4.
fn compare(pick: impl Fn(&str) -> bool) -> Vec<(String, Deviation, Deviation)> {
    let mut out = Vec::new();
    for cfg in figures() {
        for (i, c) in cfg.controllers.iter().enumerate().filter(|(_, c)| pick(&c.name)) {
            let reference = reference_run(&cfg, i, RTOL);
            let exact = deviation(&crate_run(&cfg, i, Integrator::Exact), &reference);
            let rk4 = deviation(&crate_run(&cfg, i, Integrator::Rk4), &reference);
            let name = format!("{} {}", cfg.name, c.name);
            println!(
                "{name:<16} max|Δθ| exact {:.2e} rk4 {:.2e} rad; IAE exact {:.2e} rk4 {:.2e}; \
                 event peak exact {:.2e} rk4 {:.2e} (relative)",
                exact.max_theta, rk4.max_theta, exact.iae, rk4.iae, exact.event, rk4.event
            );
            out.push((name, exact, rk4));
        }
    }
    out
}

#[test]
fn adaptive_law_within_1e_6_rad_of_the_reference_in_figs_3_to_6() {
    // Measured (2026-12-17): exact ≤ 1.9e-10 rad (fig6), RK4 × 10 up to 1.6e-6 rad (fig6).
    for (name, exact, rk4) in compare(|n| n == "adaptive") {
        assert!(exact.max_theta < 1e-6, "{name}: {}", exact.max_theta);
        assert!(exact.max_theta <= rk4.max_theta, "{name}: less accurate than RK4");
        assert!(exact.iae < 1e-6 && exact.event < 1e-6, "{name}");
    }
}

#[test]
fn chattering_laws_iae_and_event_deviations_within_1_percent() {
    // Measured (2026-12-17): IAE exact ≤ 1.3e-4 (CVSC), RK4 × 10 up to 3.9e-3 (CVSC);
    // event peaks exact ≤ 5e-6 except CVSC (7.1e-2), RK4 × 10 up to 0.69 (CVSC) and 0.45
    // (two-phase): today's RK4 misses the 1 % event bound for two-phase and CVSC.
    for (name, exact, rk4) in compare(|n| n != "adaptive") {
        assert!(exact.iae < 0.01, "{name}: IAE {}", exact.iae);
        assert!(exact.iae <= rk4.iae && exact.event <= rk4.event, "{name}: less accurate than RK4");
        // CVSC (Q1 sgn(s) alone, ±27 N·m every sample) is chaotic in detail: its event peak
        // deviation depends on the last digits of the state (the reference at a 1e-9
        // tolerance differs from the one at 1e-12 by 20 %, see `cvsc_event_peak_is_chaotic`),
        // so 1 % is asserted for the other laws only.
        if name != "fig3 CVSC" {
            assert!(exact.event < 0.01, "{name}: event peak {}", exact.event);
        }
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "4 s references: run with --release (.ci/run does)")]
fn cvsc_event_peak_is_chaotic() {
    // Why the 1 % event bound is not asserted for CVSC: two tight references disagree.
    let cfg = &figures()[0];
    assert_eq!(cfg.timing.duration, 4.0);
    let tight = reference_run(cfg, 1, RTOL);
    let loose = deviation(&reference_run(cfg, 1, 1e3 * RTOL), &tight);
    println!(
        "CVSC reference at 1e-9 vs 1e-12: event peak {:.2e}, IAE {:.2e}",
        loose.event, loose.iae
    );
    assert!(loose.event > 0.01 && loose.iae < 0.01, "{}", loose.event);
}

/// The Table 1 motor without viscous damping, the paper's stick–slip law, T_L = 0.
fn undamped() -> (PlantParams, StickSlip) {
    let f = StickSlip::default();
    let m = pmsm_sim::MotorParams { b: 0.0, ..pmsm_sim::MotorParams::table1() };
    (PlantParams::new(&m, Friction::StickSlip(f.clone()), 0.0), f)
}

/// Composite Simpson quadrature of `g` on [a, b] with `n` (even) intervals.
fn simpson(g: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n).map(|i| g(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (g(a) + g(b) + inner) * h / 3.0
}

#[test]
fn coasting_rotor_stops_where_the_quadrature_says_and_stays() {
    // B = 0, no drive: J ω̇ = −S(ω) for ω > 0, so the stop comes after t = ∫₀^ω0 J/S dω
    // having turned θ = ∫₀^ω0 J ω/S dω (S(ω) = f_c + (f_e − f_c) e^{−(ω/ω_s)²}).
    let (p, f) = undamped();
    let s = |w: f64| f.fc + (f.fe - f.fc) * (-(w / f.omega_s).powi(2)).exp();
    let w0 = 3.0;
    let t_stop = simpson(|w| p.j / s(w), 0.0, w0, 200_000);
    let theta_stop = simpson(|w| p.j * w / s(w), 0.0, w0, 200_000);
    let ts = 1e-4;
    let zoh = p.zoh(ts);
    let mut x = [0.0, w0];
    let mut k = 0;
    while x[1] != 0.0 {
        p.step_ideal_zoh(&zoh, &mut x, 0.0, ts);
        k += 1;
        assert!(k < 1000, "does not stop: {x:?}");
    }
    assert_eq!(k, (t_stop / ts).ceil() as usize, "stop time {t_stop}");
    assert!((x[0] - theta_stop).abs() < 1e-10, "θ {} vs {theta_stop}", x[0]);
    let held = x;
    for _ in 0..10 {
        p.step_ideal_zoh(&zoh, &mut x, 0.0, ts);
        assert_eq!(x, held);
    }
}

#[test]
fn break_away_follows_the_quadrature_and_torque_below_f_e_holds() {
    let (p, f) = undamped();
    let ts = 1e-3;
    let zoh = p.zoh(ts);
    // K_t i_q = 1.9 N·m < f_e: held, exactly.
    let mut x = [0.5, 0.0];
    p.step_ideal_zoh(&zoh, &mut x, 1.9 / p.kt(), ts);
    assert_eq!(x, [0.5, 0.0]);
    // F = 2.5 N·m > f_e from rest: t(ω) = ∫₀^ω J/(F − S) dw and θ(ω) = ∫₀^ω J w/(F − S) dw
    // up to the band edge 6 ω_s, then the law is J ω̇ = F − f_c exactly (a parabola).
    let force = 2.5;
    let s = |w: f64| f.fc + (f.fe - f.fc) * (-(w / f.omega_s).powi(2)).exp();
    let edge = 6.0 * f.omega_s;
    let t_edge = simpson(|w| p.j / (force - s(w)), 0.0, edge, 200_000);
    let th_edge = simpson(|w| p.j * w / (force - s(w)), 0.0, edge, 200_000);
    let a = (force - f.fc) / p.j;
    let rest = ts - t_edge;
    assert!(rest > 0.0);
    let w_end = edge + a * rest;
    let th_end = th_edge + edge * rest + 0.5 * a * rest * rest;
    let mut x = [0.0, 0.0];
    p.step_ideal_zoh(&zoh, &mut x, force / p.kt(), ts);
    assert!((x[1] - w_end).abs() < 1e-8 * w_end, "ω {} vs {w_end}", x[1]);
    assert!((x[0] - th_end).abs() < 1e-11, "θ {} vs {th_end}", x[0]);
    // The mirror image.
    let mut y = [0.0, 0.0];
    p.step_ideal_zoh(&zoh, &mut y, -force / p.kt(), ts);
    assert_eq!(y, [-x[0], -x[1]]);
}

#[test]
fn reversal_through_zero_follows_the_quadrature() {
    // ω0 = 0.3 rad/s (in the Stribeck band), F = −3 N·m (|F| > f_e): the rotor decelerates
    // to 0 (J ω̇ = F − S), reverses without sticking and, with u = −ω, J u̇ = |F| − S(u)
    // up to the band edge; then J u̇ = |F| − f_c. Sample 1 ms.
    let (p, f) = undamped();
    let ts = 1e-3;
    let zoh = p.zoh(ts);
    let force = -3.0;
    let s = |w: f64| f.fc + (f.fe - f.fc) * (-(w / f.omega_s).powi(2)).exp();
    let (w0, edge) = (0.3, 6.0 * f.omega_s);
    let t1 = simpson(|w| p.j / (s(w) - force), 0.0, w0, 200_000);
    let th1 = simpson(|w| p.j * w / (s(w) - force), 0.0, w0, 200_000);
    let t2 = simpson(|u| p.j / (-force - s(u)), 0.0, edge, 200_000);
    let th2 = simpson(|u| p.j * u / (-force - s(u)), 0.0, edge, 200_000);
    let a = (-force - f.fc) / p.j;
    let rest = ts - t1 - t2;
    assert!(rest > 0.0);
    let u_end = edge + a * rest;
    let th_end = th1 - th2 - edge * rest - 0.5 * a * rest * rest;
    let mut x = [0.0, w0];
    p.step_ideal_zoh(&zoh, &mut x, force / p.kt(), ts);
    assert!((x[1] + u_end).abs() < 1e-8 * u_end, "ω {} vs {}", x[1], -u_end);
    assert!((x[0] - th_end).abs() < 1e-11, "θ {} vs {th_end}", x[0]);
}
