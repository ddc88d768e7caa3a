//! Chattering measured on a simulated run against the describing-function prediction on
//! the measured loop: the sampled sign law (CVSC) on the ideal current source chatters at
//! the period-2 frequency 1/(2T_s) with the amplitude the prediction gives; the implicit law
//! does not chatter.

use pmsm_analyze::chattering::{measure, predict, relay_height};
use pmsm_analyze::{log_grid, SineOptions};
use pmsm_sim::{SimConfig, Simulation};

fn cfg(switching: &str) -> SimConfig {
    let text = format!(
        r#"
        [timing]
        duration = 0.6
        [friction]
        kind = "none"
        [reference]
        kind = "step"
        amplitude = 1.0
        time = 0.0
        [[controllers]]
        kind = "sliding_mode"
        name = "smc"
        c = 100.0
        k = 0.0
        switching = {switching}
        "#
    );
    toml::from_str(&text).unwrap()
}

#[test]
fn cvsc_chatters_at_half_the_sample_rate_as_predicted() {
    let cfg = cfg(r#"{ kind = "sign", q = 40.0 }"#);
    let sim = Simulation::new(cfg.clone()).unwrap();
    let (m, _) = measure(&sim, 0).unwrap();
    let s = m.s.unwrap();
    let ts = cfg.timing.ts;
    assert_eq!(s.frequency, 0.5 / ts, "{m:?}");
    let q = relay_height(&cfg, 0, m.e_hat_end).unwrap();
    let mut grid = log_grid(50.0, 4900.0, 12);
    grid.push(std::f64::consts::PI / ts);
    let o = SineOptions { amplitude: 1.0, settle_time: 0.05, ..SineOptions::default() };
    let p = predict(&cfg, 0, q, &grid, &o).unwrap();
    assert_eq!(p.skipped, 0);
    let cycle = p.cycle.unwrap();
    assert!(cycle.nyquist, "{cycle:?}");
    assert!(
        (cycle.amplitude / s.amplitude - 1.0).abs() < 0.05,
        "predicted {cycle:?}, measured {s:?}"
    );
    // i_q* switches between u_eq ± Q: its period-2 line has amplitude Q.
    let iq = m.iq_ref.unwrap();
    assert!((iq.amplitude / q - 1.0).abs() < 0.05, "{iq:?}");
}

#[test]
fn the_implicit_law_has_no_relay_and_no_chattering_line() {
    let cfg = cfg(r#"{ kind = "implicit", q = 40.0 }"#);
    assert!(relay_height(&cfg, 0, None).is_err());
    let sim = Simulation::new(cfg).unwrap();
    let (m, _) = measure(&sim, 0).unwrap();
    // At rest on the surface the command is constant: no line, or one far below CVSC's 40 A.
    assert!(m.iq_ref.is_none_or(|p| p.amplitude < 1e-6), "{m:?}");
}
