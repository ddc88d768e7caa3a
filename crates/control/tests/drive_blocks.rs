//! Drive building blocks against independent expectations: transform identities and known
//! vectors, and the current loop on RL / dq plants written here (exact zero-order-hold
//! discretisation of `L di/dt = u − R i`: `i_{k+1} = a i_k + (1 − a) u_k / R`, `a = e^{−R T/L}`).
use pmsm_control::{clarke, inverse_clarke, inverse_park, park, Abc, AlphaBeta};
use pmsm_control::{CurrentLoop, CurrentLoopConfig, Dq};
use std::f64::consts::PI;

#[test]
fn clarke_park_round_trips_and_known_vectors() {
    let x = Abc { a: 1.0_f64, b: -0.3, c: -0.7 }; // zero-sequence free
    let y = inverse_clarke(clarke(x));
    assert!((y.a - x.a).abs() < 1e-12 && (y.b - x.b).abs() < 1e-12 && (y.c - x.c).abs() < 1e-12);
    let ab = AlphaBeta { alpha: 0.3_f64, beta: -1.2 };
    for th in [0.0, 0.5, 2.0, -3.0, 10.0] {
        let z = inverse_park(park(ab, th), th);
        assert!((z.alpha - ab.alpha).abs() < 1e-12 && (z.beta - ab.beta).abs() < 1e-12);
    }
    // The balanced set at θ = 0, (1, −0.5, −0.5) A, is α = 1, β = 0 (amplitude kept); seen
    // from a rotor frame at θ_e = π/2 it is (d, q) = (0, −1).
    let ab = clarke(Abc { a: 1.0_f64, b: -0.5, c: -0.5 });
    assert!((ab.alpha - 1.0).abs() < 1e-12 && ab.beta.abs() < 1e-12);
    let dq = park(ab, PI / 2.0);
    assert!(dq.d.abs() < 1e-12 && (dq.q + 1.0).abs() < 1e-12);
    // Balanced three-phase currents at any angle give the constant (I, 0) when aligned,
    // and (I cos φ, I sin φ) with a phase lead φ.
    let (i, phi) = (3.0, 0.4);
    for k in 0..50 {
        let th = 0.37 * k as f64;
        let abc = Abc {
            a: i * (th + phi).cos(),
            b: i * (th + phi - 2.0 * PI / 3.0).cos(),
            c: i * (th + phi + 2.0 * PI / 3.0).cos(),
        };
        let dq = park(clarke(abc), th);
        assert!(
            (dq.d - i * phi.cos()).abs() < 1e-12 && (dq.q - i * phi.sin()).abs() < 1e-12,
            "{dq:?}"
        );
    }
}

#[test]
fn current_loop_tuned_by_bandwidth_rule_is_first_order_with_tau_one_over_omega_c() {
    let ts = 5e-5;
    let omega_c = 2.0 * PI * 200.0; // τ = 0.796 ms = 15.9 samples
    let cfg = CurrentLoopConfig::<f64>::default().with_bandwidth(omega_c);
    let (r, l) = (cfg.r, cfg.lq);
    let a = (-r * ts / l).exp();
    let mut c = CurrentLoop::new(cfg, ts).unwrap();
    let mut i = Dq::default();
    let tau = 1.0 / omega_c;
    let mut trace = Vec::new();
    for _ in 0..400 {
        let v = c.update(Dq { d: 0.0, q: 1.0 }, i, 0.0);
        assert!(!v.saturated);
        i = Dq { d: a * i.d + (1.0 - a) * v.u.d / r, q: a * i.q + (1.0 - a) * v.u.q / r };
        trace.push(i.q);
    }
    // Sample k holds i at t = (k+1) ts. Expect 1 − e^{−t/τ}; the ZOH adds about half a
    // sample of delay, so allow 3 % of the step.
    for (k, &iq) in trace.iter().enumerate() {
        let t = (k + 1) as f64 * ts;
        let expect = 1.0 - (-t / tau).exp();
        assert!((iq - expect).abs() < 0.03, "k={k} iq={iq} expect={expect}");
    }
    assert!((trace.last().unwrap() - 1.0).abs() < 1e-4);
}

/// Runs the current loop on the dq plant of paper eqs. 1–2 at a fixed electrical speed and
/// returns the largest |i_d| during an i_q step.
fn id_excursion(decoupling: bool) -> f64 {
    let ts = 5e-5;
    let cfg = CurrentLoopConfig::<f64> { decoupling, ..CurrentLoopConfig::default() }
        .with_bandwidth(2.0 * PI * 300.0);
    let (r, ld, lq, lam, p) = (cfg.r, cfg.ld, cfg.lq, cfg.lambda_af, f64::from(cfg.pole_pairs));
    let omega_r = 100.0;
    let we = p * omega_r;
    let mut c = CurrentLoop::new(cfg, ts).unwrap();
    let mut i = Dq::default();
    let mut worst: f64 = 0.0;
    // Fine explicit substeps for the coupled plant.
    for _ in 0..2000 {
        let v = c.update(Dq { d: 0.0, q: 3.0 }, i, omega_r);
        let n = 50;
        let h = ts / n as f64;
        for _ in 0..n {
            let did = (v.u.d - r * i.d + we * lq * i.q) / ld;
            let diq = (v.u.q - r * i.q - we * (ld * i.d + lam)) / lq;
            i = Dq { d: i.d + h * did, q: i.q + h * diq };
        }
        worst = worst.max(i.d.abs());
    }
    assert!((i.q - 3.0).abs() < 1e-3 && i.d.abs() < 1e-3, "{i:?}");
    worst
}

#[test]
fn decoupling_feedforward_removes_cross_coupling() {
    let with = id_excursion(true);
    let without = id_excursion(false);
    assert!(with < 0.05, "{with}");
    assert!(without > 5.0 * with, "{without} vs {with}");
}

#[test]
fn voltage_vector_never_exceeds_vdc_over_sqrt3_under_random_demands() {
    let cfg = CurrentLoopConfig::<f64> { v_dc: 48.0, ..CurrentLoopConfig::default() };
    let vm = 48.0 / 3f64.sqrt();
    let mut c = CurrentLoop::new(cfg, 5e-5).unwrap();
    let mut x: u64 = 12345;
    let mut rnd = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut n_sat = 0;
    for _ in 0..20_000 {
        let v = c.update(
            Dq { d: 20.0 * rnd(), q: 20.0 * rnd() },
            Dq { d: 5.0 * rnd(), q: 5.0 * rnd() },
            300.0 * rnd(),
        );
        let mag = (v.u.d * v.u.d + v.u.q * v.u.q).sqrt();
        assert!(mag <= vm * (1.0 + 1e-12), "{mag} > {vm}");
        n_sat += v.saturated as usize;
    }
    assert!(n_sat > 1000, "the test must exercise the limit: {n_sat}");
}

#[test]
fn fault_display_names_every_bit() {
    use pmsm_control::Fault;
    assert_eq!(Fault::NONE.to_string(), "none");
    assert_eq!(Fault::ABSURD_INPUT.to_string(), "input beyond bounds");
    // Bits 0, 2 and 10 are named; bit 5 is unknown to this version.
    assert_eq!(
        Fault(1 | 1 << 2 | 1 << 5 | 1 << 10).to_string(),
        "non-finite input, non-finite internal state, stale measurement, bit 5"
    );
}
