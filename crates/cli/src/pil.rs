//! `pmsm pil`: processor-in-the-loop. The scenario's plant runs here in pmsm-sim; the
//! controller runs in `f32` on an emulated Cortex-M4F (QEMU `mps2-an386`, firmware
//! `firmware/pil-m4`), which gets every sample's reference and measurement over its UART
//! (QEMU's `-serial stdio`, i.e. this process's pipes) and sends the command back, in
//! lockstep: the simulator waits for each command before it integrates the next interval.
//!
//! The same controller is then run in `f32` on the host through the same conversion
//! (software-in-the-loop); the two command sequences are compared bit for bit. After the
//! run, NaN, infinite and out-of-range measurements are injected into both (0 A and a fault
//! bit expected, and the loop must go on), and every controller of the scenario is probed
//! for its instruction count per update in four input classes.
//!
//! Instruction counts: QEMU runs with `-icount shift=10,sleep=on`, so its virtual clock advances
//! 1024 ns per guest instruction; the firmware times each update with SysTick (processor
//! clock) and the host converts ticks to instructions with the calibration frame (an empty
//! measurement and 1000 `nop`s), see `firmware/pil-m4`.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command as Process, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::Duration;

use pmsm_control::{
    Cascade, Command, Fault, Measurement, Pid, PositionController, Reference, SlidingMode,
    SuperTwisting, Telemetry,
};
use pmsm_ffi::wire::{self, Reader, Wire, Writer};
use pmsm_ffi::{
    field_name, CConfig, PmsmCascadeConfig, PmsmMeasurement, PmsmOutput, PmsmPidConfig,
    PmsmReference, PmsmSmcConfig, PmsmStwConfig, PMSM_FAULT_API,
};
use pmsm_scenario::Kind;
use pmsm_sim::{ControllerLaw, MetricsSink, Trace};
use serde_json::{json, Value};

use crate::cli::PilArgs;
use crate::commands::{json_text, write_run_outputs};
use crate::csv::Precision;
use crate::error::{CliError, Result};
use crate::runs::{ControllerRun, ScenarioRun};
use crate::scenario::sim_error;
use pmsm_output::{Block, Section, Table};
use pmsm_sim::file_stem;

/// `-icount shift`: 2^10 ns of virtual time per instruction, i.e. 25.6 SysTick ticks of the
/// board's 25 MHz clock, so one instruction is resolved.
const ICOUNT_SHIFT: u32 = 10;
/// Longest wait for one reply from the emulator.
const REPLY_TIMEOUT: Duration = Duration::from_secs(20);

/// A controller's configuration as the firmware holds it: a C API config in `f32`.
#[derive(Clone, Copy, Debug)]
enum McuConfig {
    Smc(PmsmSmcConfig),
    Stw(PmsmStwConfig),
    Pid(PmsmPidConfig),
    Cascade(PmsmCascadeConfig),
}

impl McuConfig {
    /// The scenario's `f64` law rounded to `f32` (what `f32` firmware would be given).
    fn from_law(law: &ControllerLaw) -> Self {
        match law {
            ControllerLaw::SlidingMode(c) => McuConfig::Smc((*c).into()),
            ControllerLaw::SuperTwisting(c) => McuConfig::Stw((*c).into()),
            ControllerLaw::Pid(c) => McuConfig::Pid((*c).into()),
            ControllerLaw::Cascade(c) => McuConfig::Cascade((*c).into()),
        }
    }

    /// The same with the output limit set to `max` A (the saturated cost probe).
    fn with_limit(mut self, max: f32) -> Self {
        match &mut self {
            McuConfig::Smc(c) => c.limit.max = max,
            McuConfig::Stw(c) => c.limit.max = max,
            McuConfig::Pid(c) => c.limit.max = max,
            McuConfig::Cascade(c) => c.limit.max = max,
        }
        self
    }

    /// Surface slope C (1/s) where the law has one.
    fn c(&self) -> Option<f32> {
        match self {
            McuConfig::Smc(c) => Some(c.c),
            McuConfig::Stw(c) => Some(c.c),
            _ => None,
        }
    }

    /// The init frame: tag, kind, ts, config.
    fn init_frame(&self, ts: f32, buf: &mut [u8]) -> Option<usize> {
        let mut w = Writer::new(buf);
        w.put(&wire::TAG_INIT);
        match self {
            McuConfig::Smc(c) => w.put(&wire::KIND_SMC).put(&ts).put(c),
            McuConfig::Stw(c) => w.put(&wire::KIND_STW).put(&ts).put(c),
            McuConfig::Pid(c) => w.put(&wire::KIND_PID).put(&ts).put(c),
            McuConfig::Cascade(c) => w.put(&wire::KIND_CASCADE).put(&ts).put(c),
        };
        w.written()
    }

    /// The host `f32` controller of the same configuration (SIL).
    fn host(&self, ts: f32) -> std::result::Result<HostF32, String> {
        fn build<C: CConfig, T>(
            c: &C,
            f: impl FnOnce(C::Core) -> std::result::Result<T, pmsm_control::ConfigError>,
        ) -> std::result::Result<T, String> {
            let core =
                c.to_core().map_err(|e| format!("field `{}`", field_name(e.field as u16)))?;
            f(core).map_err(|e| e.to_string())
        }
        Ok(match self {
            McuConfig::Smc(c) => HostF32::Smc(build(c, |c| SlidingMode::new(c, ts))?),
            McuConfig::Stw(c) => HostF32::Stw(build(c, |c| SuperTwisting::new(c, ts))?),
            McuConfig::Pid(c) => HostF32::Pid(build(c, |c| Pid::new(c, ts))?),
            McuConfig::Cascade(c) => HostF32::Cascade(build(c, |c| Cascade::new(c, ts))?),
        })
    }
}

/// The SIL controller: the control core in `f32` on the host.
#[derive(Debug)]
enum HostF32 {
    Smc(SlidingMode<f32>),
    Stw(SuperTwisting<f32>),
    Pid(Pid<f32>),
    Cascade(Cascade<f32>),
}

impl HostF32 {
    fn ctl(&mut self) -> &mut dyn PositionController<f32> {
        match self {
            HostF32::Smc(c) => c,
            HostF32::Stw(c) => c,
            HostF32::Pid(c) => c,
            HostF32::Cascade(c) => c,
        }
    }
}

/// Where a sample's command comes from: the emulated MCU or the host `f32` controller.
trait Backend {
    /// One sample: the output, and on the MCU the update's cost in SysTick ticks.
    fn step(&mut self, r: &PmsmReference, m: &PmsmMeasurement) -> Result<(PmsmOutput, u32)>;
}

impl Backend for HostF32 {
    fn step(&mut self, r: &PmsmReference, m: &PmsmMeasurement) -> Result<(PmsmOutput, u32)> {
        let c = self.ctl();
        let cmd = c.update(&(*r).into(), &(*m).into());
        Ok((PmsmOutput::new(cmd, c.telemetry()), 0))
    }
}

/// QEMU running the firmware, its UART on our pipes.
struct Qemu {
    child: Child,
    stdin: ChildStdin,
    rx: Receiver<Vec<u8>>,
    pending: Vec<u8>,
}

impl Qemu {
    fn start(qemu: &Path, firmware: &Path) -> Result<Self> {
        if !firmware.is_file() {
            return Err(CliError::usage(format!(
                "no firmware image at {} (build it: cargo build --release --manifest-path \
                 firmware/pil-m4/Cargo.toml --target-dir firmware/pil-m4/target, or give \
                 --firmware)",
                firmware.display()
            )));
        }
        let mut child = Process::new(qemu)
            .args(["-M", "mps2-an386", "-display", "none", "-monitor", "none"])
            .args(["-serial", "stdio", "-icount"])
            .arg(format!("shift={ICOUNT_SHIFT},sleep=on"))
            .arg("-kernel")
            .arg(firmware)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| {
                CliError::usage(format!(
                    "cannot start {} ({e}); install Debian's qemu-system-arm or give --qemu",
                    qemu.display()
                ))
            })?;
        let (Some(stdin), Some(mut stdout)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            return Err(CliError::failed("cannot open the emulator's pipes"));
        };
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 256];
            while let Ok(n) = stdout.read(&mut buf) {
                if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                    break;
                }
            }
        });
        Ok(Self { child, stdin, rx, pending: Vec::new() })
    }

    fn send(&mut self, frame: &[u8]) -> Result<()> {
        self.stdin
            .write_all(frame)
            .and_then(|()| self.stdin.flush())
            .map_err(|e| CliError::failed(format!("the emulator's UART closed: {e}")))
    }

    fn recv(&mut self, n: usize) -> Result<Vec<u8>> {
        while self.pending.len() < n {
            match self.rx.recv_timeout(REPLY_TIMEOUT) {
                Ok(chunk) => self.pending.extend_from_slice(&chunk),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(CliError::failed(format!(
                        "no reply from the emulated MCU within {} s",
                        REPLY_TIMEOUT.as_secs()
                    )))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(CliError::failed("the emulator exited"));
                }
            }
        }
        Ok(self.pending.drain(..n).collect())
    }

    /// Sends `frame` and reads a reply of `n` bytes after the echoed tag.
    fn call(&mut self, frame: &[u8], n: usize) -> Result<Vec<u8>> {
        self.send(frame)?;
        let reply = self.recv(1 + n)?;
        if reply.first() != frame.first() {
            return Err(CliError::failed("the emulated MCU replied out of step (wrong frame tag)"));
        }
        Ok(reply[1..].to_vec())
    }

    fn init(&mut self, cfg: &McuConfig, ts: f32) -> Result<()> {
        let mut buf = [0u8; 256];
        let n =
            cfg.init_frame(ts, &mut buf).ok_or_else(|| CliError::failed("init frame too long"))?;
        let reply = self.call(&buf[..n], 1 + 2 + 8)?;
        let mut r = Reader::new(&reply);
        let (status, field) = (r.get::<u8>().unwrap_or(255), r.get::<u16>().unwrap_or(1));
        let value = r.get::<f64>().unwrap_or(f64::NAN);
        if status != 0 {
            return Err(CliError::usage(format!(
                "the MCU rejected the controller: status {status}, field `{}` = {value}",
                field_name(field)
            )));
        }
        Ok(())
    }

    /// (ticks of an empty measurement, ticks of `CALIBRATION_NOPS` nops).
    fn calibrate(&mut self) -> Result<(u32, u32)> {
        let reply = self.call(&[wire::TAG_CALIBRATE], 8)?;
        let mut r = Reader::new(&reply);
        Ok((r.get().unwrap_or(0), r.get().unwrap_or(0)))
    }
}

impl Backend for Qemu {
    fn step(&mut self, r: &PmsmReference, m: &PmsmMeasurement) -> Result<(PmsmOutput, u32)> {
        let mut buf = [0u8; 64];
        let mut w = Writer::new(&mut buf);
        w.put(&wire::TAG_UPDATE).put(r).put(m);
        let n = w.written().unwrap_or(0);
        let reply = self.call(&buf[..n], PmsmOutput::SIZE + 4)?;
        let mut rd = Reader::new(&reply);
        match (rd.get::<PmsmOutput>(), rd.get::<u32>()) {
            (Some(o), Some(t)) => Ok((o, t)),
            _ => Err(CliError::failed("short update reply from the MCU")),
        }
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A `Backend` as the simulator's `f64` position controller: inputs rounded to `f32`, the
/// `f32` command widened back; every output logged. A link failure is kept and the sample
/// returns the safe output with [`PMSM_FAULT_API`], which stops the run.
struct Lockstep<'a, B: Backend> {
    backend: &'a mut B,
    log: Vec<(PmsmOutput, u32)>,
    last: PmsmOutput,
    error: Option<CliError>,
}

impl<'a, B: Backend> Lockstep<'a, B> {
    fn new(backend: &'a mut B) -> Self {
        Self { backend, log: Vec::new(), last: PmsmOutput::default(), error: None }
    }
}

fn to_f32(r: &Reference<f64>, m: &Measurement<f64>) -> (PmsmReference, PmsmMeasurement) {
    let rf = PmsmReference { theta: r.theta as f32, omega: r.omega as f32, alpha: r.alpha as f32 };
    let (has, d, q) = m.currents.map_or((0, 0.0, 0.0), |c| (1, c.d as f32, c.q as f32));
    let mf = PmsmMeasurement {
        theta: m.theta as f32,
        omega: m.omega as f32,
        has_currents: has,
        i_d: d,
        i_q: q,
    };
    (rf, mf)
}

impl<B: Backend> PositionController<f64> for Lockstep<'_, B> {
    fn update(&mut self, r: &Reference<f64>, m: &Measurement<f64>) -> Command<f64> {
        let (rf, mf) = to_f32(r, m);
        match self.backend.step(&rf, &mf) {
            Ok((o, ticks)) => {
                self.log.push((o, ticks));
                self.last = o;
                Command {
                    iq_ref: f64::from(o.iq_ref),
                    saturated: o.saturated != 0,
                    fault: Fault(o.fault),
                }
            }
            Err(e) => {
                self.error.get_or_insert(e);
                self.last = PmsmOutput::api_fault();
                Command::safe(Fault(PMSM_FAULT_API))
            }
        }
    }

    fn reset(&mut self) {}

    fn telemetry(&self) -> Telemetry<f64> {
        let o = &self.last;
        let v = |x: f32| x.is_finite().then_some(f64::from(x));
        Telemetry {
            s: v(o.s),
            e_hat: v(o.e_hat),
            u_eq: v(o.u_eq),
            u_sw: v(o.u_sw),
            u_ks: v(o.u_ks),
            p: v(o.p),
            i: v(o.i),
            d: v(o.d),
        }
    }
}

/// One lockstep run: trace, metrics, logged outputs.
fn run_one<B: Backend>(
    loaded: &pmsm_scenario::Loaded,
    backend: &mut B,
    name: String,
) -> Result<(ControllerRun, Vec<(PmsmOutput, u32)>)> {
    let cfg = loaded.config();
    let mut ctl = Lockstep::new(backend);
    let mut sink = (Trace::new(cfg.output.decimation), MetricsSink::new(cfg.metrics.clone()));
    let res = loaded.sim.run(&mut ctl, &mut sink);
    if let Some(e) = ctl.error.take() {
        return Err(e);
    }
    res.map_err(|e| sim_error(&loaded.doc, e))?;
    let run =
        ControllerRun { stem: file_stem(&name), name, trace: sink.0, metrics: sink.1.finish() };
    Ok((run, ctl.log))
}

/// Ticks → instructions with the calibration `(empty, nops)`.
#[derive(Clone, Copy, Debug)]
struct Calibration {
    empty: u32,
    per_instruction: f64,
}

impl Calibration {
    fn new((empty, nops): (u32, u32)) -> Result<Self> {
        let per = f64::from(nops.saturating_sub(empty)) / f64::from(wire::CALIBRATION_NOPS);
        if per <= 0.0 {
            return Err(CliError::failed(format!(
                "SysTick does not advance under -icount (calibration: {empty}, {nops} ticks)"
            )));
        }
        Ok(Self { empty, per_instruction: per })
    }

    fn instructions(&self, ticks: u32) -> f64 {
        f64::from(ticks.saturating_sub(self.empty)) / self.per_instruction
    }
}

/// Bit-for-bit comparison of the PIL and SIL command sequences.
fn compare(pil: &[(PmsmOutput, u32)], sil: &[(PmsmOutput, u32)], ts: f64) -> Value {
    let n = pil.len().min(sil.len());
    let same = |a: &PmsmOutput, b: &PmsmOutput| {
        a.iq_ref.to_bits() == b.iq_ref.to_bits() && a.fault == b.fault
    };
    let first = (0..n).find(|&k| !same(&pil[k].0, &sil[k].0));
    let max_diff = (0..n)
        .map(|k| (f64::from(pil[k].0.iq_ref) - f64::from(sil[k].0.iq_ref)).abs())
        .fold(0.0, f64::max);
    json!({
        "samples_pil": pil.len(),
        "samples_sil": sil.len(),
        "identical": first.is_none() && pil.len() == sil.len(),
        "first_mismatch": first.map(|k| json!({
            "sample": k,
            "time_s": k as f64 * ts,
            "pil_iq_ref": pil[k].0.iq_ref,
            "sil_iq_ref": sil[k].0.iq_ref,
            "pil_fault": pil[k].0.fault,
            "sil_fault": sil[k].0.fault,
        })),
        "max_abs_iq_ref_difference_A": max_diff,
    })
}

/// Injected measurements: (label, measurement, fault bit expected).
fn injections(last: PmsmMeasurement) -> [(&'static str, PmsmMeasurement, u16); 4] {
    [
        (
            "θ = NaN",
            PmsmMeasurement { theta: f32::NAN, ..last },
            pmsm_ffi::PMSM_FAULT_NON_FINITE_INPUT,
        ),
        (
            "ω = +∞",
            PmsmMeasurement { omega: f32::INFINITY, ..last },
            pmsm_ffi::PMSM_FAULT_NON_FINITE_INPUT,
        ),
        (
            "θ = 1e30 rad",
            PmsmMeasurement { theta: 1e30, ..last },
            pmsm_ffi::PMSM_FAULT_ABSURD_INPUT,
        ),
        ("last good measurement again", last, 0),
    ]
}

/// Fault injection on both sides after the run; every reply is checked.
fn inject(
    mcu: &mut Qemu,
    sil: &mut HostF32,
    r: PmsmReference,
    last: PmsmMeasurement,
) -> Result<(Value, bool)> {
    let mut rows = Vec::new();
    let mut ok = true;
    for (label, m, want) in injections(last) {
        let (p, _) = mcu.step(&r, &m)?;
        let (s, _) = sil.step(&r, &m)?;
        let pass = if want == 0 {
            p.fault == 0 && p.iq_ref.to_bits() == s.iq_ref.to_bits()
        } else {
            p.iq_ref == 0.0 && p.fault & want != 0
        };
        ok &= pass;
        rows.push(json!({
            "input": label, "iq_ref": p.iq_ref, "fault": p.fault, "sil_iq_ref": s.iq_ref,
            "expected_fault": want, "pass": pass,
        }));
    }
    Ok((Value::Array(rows), ok))
}

/// Input classes of the cost probes: (name, reference, measurement, limit).
fn probes(c: Option<f32>) -> [(&'static str, PmsmReference, PmsmMeasurement, Option<f32>); 4] {
    let r = PmsmReference { theta: 1.0, omega: 0.0, alpha: 0.0 };
    let m = |theta: f32, omega: f32| PmsmMeasurement { theta, omega, ..Default::default() };
    // On the surface: e = 0.5 exactly and ω = C·0.5, so s = C·e − ω = 0 exactly in f32.
    let on_surface = m(0.5, c.unwrap_or(100.0) * 0.5);
    [
        ("tracking", r, m(0.9, 0.0), None),
        ("saturated (limit 1 A)", r, m(0.9, 0.0), Some(1.0)),
        ("at the surface (s = 0)", r, on_surface, None),
        ("NaN fault", r, m(f32::NAN, 0.0), None),
    ]
}

/// The controllers to probe: the scenario's, then a preset of every kind it lacks
/// (paper gains; super-twisting: the comparison preset), so that every kind is shown.
fn probe_controllers(loaded: &pmsm_scenario::Loaded) -> Vec<(String, McuConfig)> {
    let mut list: Vec<(String, McuConfig)> = loaded
        .config()
        .controllers
        .iter()
        .map(|c| (c.name.clone(), McuConfig::from_law(&c.law)))
        .collect();
    let presets = [
        ("adaptive (paper preset)", McuConfig::Smc(pmsm_ffi::pmsm_smc_config_paper_adaptive())),
        ("super-twisting (preset)", McuConfig::Stw(pmsm_ffi::pmsm_stw_config_paper_comparison())),
        ("PID (paper preset)", McuConfig::Pid(pmsm_ffi::pmsm_pid_config_paper())),
        ("P-PI cascade (paper preset)", McuConfig::Cascade(pmsm_ffi::pmsm_cascade_config_paper())),
    ];
    for (name, p) in presets {
        let same_kind = |c: &McuConfig| core::mem::discriminant(c) == core::mem::discriminant(&p);
        if !list.iter().any(|(_, c)| same_kind(c)) {
            list.push((name.to_string(), p));
        }
    }
    list
}

/// Instructions per update of every controller of the scenario in each input class: fresh
/// init, the probe sent three times, the third counted (state primed).
fn cost_probes(
    mcu: &mut Qemu,
    cal: &Calibration,
    loaded: &pmsm_scenario::Loaded,
) -> Result<(Table, Value)> {
    let cfg = loaded.config();
    let ts = cfg.timing.ts as f32;
    let mut t = Table::new([
        "controller",
        "tracking",
        "saturated (limit 1 A)",
        "at the surface (s = 0)",
        "NaN fault",
        "spread (max − min)",
    ]);
    let mut all = serde_json::Map::new();
    for (name, base) in probe_controllers(loaded) {
        let mut counts = Vec::new();
        let mut per = serde_json::Map::new();
        for (label, r, m, limit) in probes(base.c()) {
            let cfgk = limit.map_or(base, |l| base.with_limit(l));
            mcu.init(&cfgk, ts)?;
            let mut out = (PmsmOutput::default(), 0);
            for _ in 0..3 {
                out = mcu.step(&r, &m)?;
            }
            let n = cal.instructions(out.1).round();
            counts.push(n);
            per.insert(
                label.into(),
                json!({"instructions": n, "saturated": out.0.saturated, "fault": out.0.fault}),
            );
        }
        let (lo, hi) = counts.iter().fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        let mut row = vec![name.clone()];
        row.extend(counts.iter().map(|x| format!("{x:.0}")));
        row.push(format!("{:.0}", hi - lo));
        t.push(row);
        all.insert(name, Value::Object(per));
    }
    Ok((t, Value::Object(all)))
}

/// Instruction statistics of the lockstep run's updates by class.
fn lockstep_cost(log: &[(PmsmOutput, u32)], cal: &Calibration) -> (Table, Value) {
    let class = |o: &PmsmOutput| {
        if o.fault != 0 {
            "fault"
        } else if o.saturated != 0 {
            "saturated"
        } else if o.s == 0.0 {
            "at the surface (s = 0)"
        } else {
            "tracking"
        }
    };
    let mut t = Table::new(["class", "samples", "min", "mean", "max"]);
    let mut js = serde_json::Map::new();
    for name in ["tracking", "saturated", "at the surface (s = 0)", "fault"] {
        let xs: Vec<f64> = log
            .iter()
            .filter(|(o, _)| class(o) == name)
            .map(|&(_, ticks)| cal.instructions(ticks).round())
            .collect();
        if xs.is_empty() {
            continue;
        }
        let (lo, hi) = xs.iter().fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        t.push([
            name.to_string(),
            xs.len().to_string(),
            format!("{lo:.0}"),
            format!("{mean:.1}"),
            format!("{hi:.0}"),
        ]);
        js.insert(name.into(), json!({"samples": xs.len(), "min": lo, "mean": mean, "max": hi}));
    }
    (t, Value::Object(js))
}

/// `pmsm pil`.
pub fn pil(args: &PilArgs) -> Result<()> {
    let source =
        pmsm_scenario::open(Kind::Scenario, &args.scenario, None).map_err(CliError::Usage)?;
    let mut sets = Vec::new();
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::usage(format!(
                "--duration must be a positive number of seconds, got {d}"
            )));
        }
        sets.push(format!("timing.duration={d:?}"));
    }
    let loaded = pmsm_scenario::load(&source.name, &source.text, &sets)?;
    loaded.check_trace_size()?;
    let cfg = loaded.config();
    let Some(ctl) = cfg.controllers.iter().find(|c| c.name == args.controller) else {
        let names: Vec<&str> = cfg.controllers.iter().map(|c| c.name.as_str()).collect();
        return Err(CliError::usage(format!(
            "--controller: no controller `{}` in {}; available: {}",
            args.controller,
            source.name,
            names.join(", ")
        )));
    };
    let ts = cfg.timing.ts as f32;
    let mcu_cfg = McuConfig::from_law(&ctl.law);
    let mut sil = mcu_cfg
        .host(ts)
        .map_err(|e| CliError::usage(format!("controller `{}` in f32: {e}", ctl.name)))?;

    let mut mcu = Qemu::start(&args.qemu, &args.firmware)?;
    let cal = Calibration::new(mcu.calibrate()?)?;
    mcu.init(&mcu_cfg, ts)?;
    let (pil_run, pil_log) = run_one(&loaded, &mut mcu, format!("{} (PIL)", ctl.name))?;
    let (sil_run, sil_log) = run_one(&loaded, &mut sil, format!("{} (SIL f32)", ctl.name))?;
    let cmp = compare(&pil_log, &sil_log, cfg.timing.ts);

    // Fault injection continues both controllers from where the run left them.
    let end = cfg.timing.duration;
    let r_end = loaded.sim.reference().map_err(|e| sim_error(&loaded.doc, e))?.at(end);
    let last = pil_run.trace.theta().last().copied().unwrap_or(0.0);
    let (rf, mf) = to_f32(&r_end, &Measurement::new(last, 0.0));
    let (faults, faults_ok) = inject(&mut mcu, &mut sil, rf, mf)?;
    let (lock_table, lock_json) = lockstep_cost(&pil_log, &cal);
    let (probe_table, probe_json) = cost_probes(&mut mcu, &cal, &loaded)?;
    drop(mcu);

    let identical = cmp["identical"].as_bool().unwrap_or(false);
    let mut cmp_text = if identical {
        format!("PIL and SIL commands identical bit for bit over all {} samples.", pil_log.len())
    } else {
        format!("PIL and SIL commands DIFFER: {cmp}")
    };
    cmp_text.push_str(
        " Both run the same f32 code (pmsm-control through pmsm-ffi's configuration) on \
         IEEE-754 single precision; the MCU's inputs are the host's f64 values rounded to f32.",
    );
    let mut fault_table =
        Table::new(["injected", "i_q* (A)", "fault bits", "SIL i_q* (A)", "pass"]);
    for row in faults.as_array().into_iter().flatten() {
        fault_table.push([
            row["input"].as_str().unwrap_or("").to_string(),
            row["iq_ref"].to_string(),
            row["fault"].to_string(),
            row["sil_iq_ref"].to_string(),
            if row["pass"].as_bool() == Some(true) { "yes".into() } else { "NO".to_string() },
        ]);
    }
    let sections = vec![
        Section { heading: "PIL vs SIL".into(), blocks: vec![Block::Text(cmp_text)] },
        Section {
            heading: "Fault injection on the MCU (after the run)".into(),
            blocks: vec![Block::Table(fault_table)],
        },
        Section {
            heading: format!("Instructions per update of `{}` during the run", ctl.name),
            blocks: vec![
                Block::Text(format!(
                    "QEMU mps2-an386 Cortex-M4F, -icount shift={ICOUNT_SHIFT}; SysTick ticks per \
                     instruction {:.3} (calibrated on {} nops); counted through the C API \
                     (pmsm_*_update, called via a function pointer).",
                    cal.per_instruction,
                    wire::CALIBRATION_NOPS
                )),
                Block::Table(lock_table),
            ],
        },
        Section {
            heading: "Instructions per update by input class, every controller".into(),
            blocks: vec![Block::Table(probe_table)],
        },
    ];
    let report_json = json!({
        "scenario": source.name,
        "controller": ctl.name,
        "comparison": cmp,
        "fault_injection": {"pass": faults_ok, "samples": faults},
        "cost": {
            "icount_shift": ICOUNT_SHIFT,
            "ticks_per_instruction": cal.per_instruction,
            "lockstep": lock_json,
            "probes": probe_json,
        },
    });
    let id = file_stem(if cfg.name.is_empty() { "scenario" } else { &cfg.name });
    let run = ScenarioRun {
        id,
        title: format!("{}: PIL on QEMU mps2-an386 vs SIL", cfg.name),
        config: cfg.clone(),
        runs: vec![pil_run, sil_run],
    };
    // Everything is computed before anything is written.
    write_run_outputs(
        &args.out,
        Path::new(&source.name),
        &run,
        Precision::F32,
        sections,
        &[("pil.json", json_text(&report_json)?)],
    )?;
    if !identical {
        return Err(CliError::failed("PIL and SIL commands differ (see pil.json)"));
    }
    if !faults_ok {
        return Err(CliError::failed("fault injection on the MCU failed (see pil.json)"));
    }
    Ok(())
}

/// Default firmware image: the release build of `firmware/pil-m4` in its own target dir.
pub fn default_firmware() -> PathBuf {
    PathBuf::from("firmware/pil-m4/target/thumbv7em-none-eabihf/release/pil-m4")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn out(iq: f32, fault: u16) -> (PmsmOutput, u32) {
        (PmsmOutput { iq_ref: iq, fault, ..PmsmOutput::default() }, 0)
    }

    #[test]
    fn one_ulp_is_a_mismatch_located_in_time() {
        let a = [out(1.0, 0), out(2.0, 0), out(3.0, 0)];
        assert_eq!(compare(&a, &a, 1e-4)["identical"], true);
        let mut b = a;
        b[1].0.iq_ref = f32::from_bits(2.0f32.to_bits() + 1);
        let c = compare(&a, &b, 1e-4);
        assert_eq!(c["identical"], false);
        assert_eq!(c["first_mismatch"]["sample"], 1);
        assert!((c["first_mismatch"]["time_s"].as_f64().unwrap() - 1e-4).abs() < 1e-12);
        assert!(c["max_abs_iq_ref_difference_A"].as_f64().unwrap() > 0.0);
        // Same current, different fault bits: also a mismatch; a shorter run too.
        assert_eq!(compare(&a, &[out(1.0, 1), a[1], a[2]], 1e-4)["identical"], false);
        assert_eq!(compare(&a, &a[..2], 1e-4)["identical"], false);
    }

    #[test]
    fn calibration_converts_ticks_to_instructions() {
        // Board clock 25 MHz, 1024 ns per instruction: 25.6 ticks per instruction.
        let cal = Calibration::new((26, 26 + 25_600)).unwrap();
        assert!((cal.per_instruction - 25.6).abs() < 1e-12);
        assert_eq!(cal.instructions(26 + 250 * 256 / 10), 250.0); // 6400 ticks
        assert!(Calibration::new((5, 5)).is_err());
    }

    #[test]
    fn the_surface_probe_is_exactly_on_the_surface() {
        for c in [100.0f32, 37.3, 1e3] {
            let (_, r, m, _) = probes(Some(c))[2];
            assert_eq!(c * (r.theta - m.theta) + (r.omega - m.omega), 0.0, "C = {c}");
        }
    }
}
