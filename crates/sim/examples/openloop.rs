//! Open-loop run of the voltage-driven dq plant ([`DqPlant`], paper eqs. 1–9), for the
//! peer cross-check against gym-electric-motor (`bench/gem/`).
//!
//! A voltage sequence `(u_d, u_q)` in the rotor frame, one pair per sample of length `T_s`,
//! is held constant over each sample (zero-order hold) and applied to the Table 1 motor
//! from rest. The state is written after every sample.
//!
//! ```text
//! cargo run --release -p pmsm-sim --example openloop -- [options]
//!   --input FILE       CSV with header `t,u_d,u_q`: t = k·T_s (s), u in V. Without it the
//!                      built-in sequence below is used (the same formula as
//!                      bench/gem/compare.py's `voltage_sequence`).
//!   --ts SECONDS       sample time T_s (default 1e-4; with --input, taken from its t column)
//!   --duration SECONDS horizon of the built-in sequence (default 0.4)
//!   --h-max SECONDS    largest step (default 1e-4: one step per sample)
//!   --integrator NAME  `rk4` (default) or `exponential` (pmsm_sim::DqExp: the electrical
//!                      equations exact at the step's frozen speed + a Taylor correction)
//!   --omega-fixed W    constant-speed test: ω held at W rad/s (mechanical) by J = ∞
//!   --output FILE      CSV `t,theta,omega,i_d,i_q` (s, rad, rad/s, A, A), N+1 rows
//!   --min-wall SECONDS repeat the whole run until this much wall time has passed
//!                      (default 1.0) and report the speed
//! ```
//!
//! Speed is printed as one line on stdout:
//! `openloop samples=N sim_seconds=… runs=… best_wall_s=… sim_s_per_wall_s=…`, where
//! `sim_s_per_wall_s` = simulated seconds of one run / best wall time of one run. Only the
//! integration loop is timed (reading and writing CSV is not).
//!
//! Built-in sequence (t = k·T_s, period 0.2 s):
//!
//! | t mod 0.2 s | u_d (V) | u_q (V) |
//! |---|---|---|
//! | [0, 0.02) | 0 | 10 |
//! | [0.02, 0.05) | 5 | 24 |
//! | [0.05, 0.08) | −5 | −10 |
//! | [0.08, 0.2) | 3 sin(2π·50 t) | 12 + 8 sin(2π·25 t) |
use pmsm_control::Dq;
use pmsm_sim::{DqPlant, DqState, Friction, Integrator, MotorParams};
use std::hint::black_box;
use std::time::Instant;

struct Options {
    input: Option<String>,
    output: Option<String>,
    ts: f64,
    duration: f64,
    h_max: f64,
    integrator: Integrator,
    omega_fixed: Option<f64>,
    min_wall: f64,
}

fn parse_args() -> Result<Options, String> {
    let mut o = Options {
        input: None,
        output: None,
        ts: 1e-4,
        duration: 0.4,
        h_max: 1e-4,
        integrator: Integrator::Rk4,
        omega_fixed: None,
        min_wall: 1.0,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        let num = |s: String| s.parse::<f64>().map_err(|e| format!("{flag}: {e}"));
        match flag.as_str() {
            "--input" => o.input = Some(value()?),
            "--output" => o.output = Some(value()?),
            "--ts" => o.ts = num(value()?)?,
            "--duration" => o.duration = num(value()?)?,
            "--h-max" => o.h_max = num(value()?)?,
            "--integrator" => {
                o.integrator = match value()?.as_str() {
                    "rk4" => Integrator::Rk4,
                    "exponential" => Integrator::Exponential,
                    v => return Err(format!("--integrator: `{v}` is not rk4 or exponential")),
                }
            }
            "--omega-fixed" => o.omega_fixed = Some(num(value()?)?),
            "--min-wall" => o.min_wall = num(value()?)?,
            "-h" | "--help" => {
                return Err("usage: openloop [--input u.csv] [--ts S] [--duration S] \
                            [--h-max S] [--integrator rk4|exponential] [--omega-fixed W] [--output out.csv] [--min-wall S]"
                    .into())
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    for (name, v) in [("--ts", o.ts), ("--duration", o.duration), ("--h-max", o.h_max)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("{name} must be a positive number, got {v}"));
        }
    }
    Ok(o)
}

/// The built-in sequence (table in the module docs), sample k at t = k·T_s.
fn builtin_sequence(ts: f64, duration: f64) -> Vec<Dq<f64>> {
    use std::f64::consts::TAU;
    let n = (duration / ts).round() as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 * ts;
            // Phase within the period from the integer sample index, so that the Python
            // generator (same arithmetic) switches at exactly the same samples.
            let tp = (k % (0.2 / ts).round() as usize) as f64 * ts;
            if tp < 0.02 - 0.5 * ts {
                Dq { d: 0.0, q: 10.0 }
            } else if tp < 0.05 - 0.5 * ts {
                Dq { d: 5.0, q: 24.0 }
            } else if tp < 0.08 - 0.5 * ts {
                Dq { d: -5.0, q: -10.0 }
            } else {
                Dq { d: 3.0 * (TAU * 50.0 * t).sin(), q: 12.0 + 8.0 * (TAU * 25.0 * t).sin() }
            }
        })
        .collect()
}

/// Reads `t,u_d,u_q` rows; returns the sequence and T_s from the t column.
fn read_sequence(path: &str) -> Result<(Vec<Dq<f64>>, Option<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = text.lines();
    let header = lines.next().ok_or(format!("{path}: empty"))?;
    if header.trim() != "t,u_d,u_q" {
        return Err(format!("{path}: header must be `t,u_d,u_q`, got `{header}`"));
    }
    let mut t = Vec::new();
    let mut u = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let f: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
        match f.map_err(|e| format!("{path}:{}: {e}", i + 2))?.as_slice() {
            [tk, d, q] => {
                t.push(*tk);
                u.push(Dq { d: *d, q: *q });
            }
            _ => return Err(format!("{path}:{}: expected 3 fields", i + 2)),
        }
    }
    let ts = (t.len() >= 2).then(|| t[1] - t[0]);
    Ok((u, ts))
}

/// One open-loop run from rest (or from ω = `omega_fixed`); writes N+1 states into `out`.
fn run(u: &[Dq<f64>], ts: f64, o: &Options, out: &mut Vec<DqState>) {
    let mut plant = DqPlant::new(&MotorParams::table1(), Friction::None, 0.0, o.h_max)
        .with_integrator(o.integrator)
        .expect("frictionless, no cogging: every integrator of --integrator applies");
    if let Some(w) = o.omega_fixed {
        // Infinite inertia: dω/dt = (T_e − Bω − T_L)/J = 0 exactly, the speed stays at w.
        plant.params_mut().j = f64::INFINITY;
        plant.set_state(DqState { omega: w, ..DqState::default() });
    }
    out.clear();
    out.push(plant.state());
    for &uk in u {
        plant.apply(uk, ts);
        out.push(plant.state());
    }
}

fn main() {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let (u, ts) = match &o.input {
        Some(path) => match read_sequence(path) {
            Ok((u, ts)) => (u, ts.unwrap_or(o.ts)),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        },
        None => (builtin_sequence(o.ts, o.duration), o.ts),
    };
    let mut states = Vec::with_capacity(u.len() + 1);

    // Timing: whole runs, repeated until `min_wall` has passed (at least 3 runs).
    let mut best = f64::INFINITY;
    let mut runs = 0u32;
    let start = Instant::now();
    while runs < 3 || start.elapsed().as_secs_f64() < o.min_wall {
        let t0 = Instant::now();
        run(black_box(&u), black_box(ts), &o, &mut states);
        black_box(&states);
        best = best.min(t0.elapsed().as_secs_f64());
        runs += 1;
    }
    let sim_seconds = u.len() as f64 * ts;
    println!(
        "openloop samples={} sim_seconds={} runs={} best_wall_s={:.6e} sim_s_per_wall_s={:.6e}",
        u.len(),
        sim_seconds,
        runs,
        best,
        sim_seconds / best
    );

    if let Some(path) = &o.output {
        let mut csv = String::with_capacity(states.len() * 96);
        csv.push_str("t,theta,omega,i_d,i_q\n");
        for (k, s) in states.iter().enumerate() {
            // `{:e}` of f64 prints the shortest representation that reads back exactly.
            csv.push_str(&format!(
                "{:e},{:e},{:e},{:e},{:e}\n",
                k as f64 * ts,
                s.theta,
                s.omega,
                s.id,
                s.iq
            ));
        }
        if let Err(e) = std::fs::write(path, csv) {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    }
}
