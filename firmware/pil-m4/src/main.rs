//! Processor-in-the-loop firmware for QEMU `mps2-an386` (Cortex-M4F).
//!
//! Serves the frames of `pmsm_ffi::wire` on UART0 (CMSDK APB UART at 0x4000_4000, QEMU's
//! first `-serial`): the host (`pmsm pil`) initialises one position controller through the
//! C API (`pmsm_smc_init`, …), then sends one reference + measurement per sample and reads
//! the command back, in lockstep with its plant simulation.
//!
//! Cost: every update is timed with SysTick (24-bit down-counter on the processor clock).
//! Under `qemu-system-arm -icount shift=N` the virtual clock advances 2^N ns per guest
//! instruction, so SysTick ticks measure instructions; the host converts them with the
//! calibration frame (ticks of an empty measurement and of 1000 `nop`s). The update is
//! called through a function pointer hidden from the optimiser, so it is measured as C
//! firmware calls it and no code is moved across the timer reads.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::mem::MaybeUninit;
use core::ptr::{read_volatile, write_volatile};

use cortex_m_rt::entry;
use pmsm_ffi::wire::{self, Reader, Wire, Writer};
use pmsm_ffi::{
    PmsmCascade, PmsmCascadeConfig, PmsmInitResult, PmsmMeasurement, PmsmOutput, PmsmPid,
    PmsmPidConfig, PmsmReference, PmsmSmc, PmsmSmcConfig, PmsmStatus, PmsmStw, PmsmStwConfig,
};

const UART0: usize = 0x4000_4000;
const UART_DATA: usize = UART0;
const UART_STATE: usize = UART0 + 0x04;
const UART_CTRL: usize = UART0 + 0x08;
const UART_BAUDDIV: usize = UART0 + 0x10;
const STATE_TX_FULL: u32 = 1;
const STATE_RX_FULL: u32 = 2;

const SYST_CSR: usize = 0xE000_E010;
const SYST_RVR: usize = 0xE000_E014;
const SYST_CVR: usize = 0xE000_E018;

fn reg(addr: usize) -> *mut u32 {
    addr as *mut u32
}

fn uart_init() {
    // SAFETY: documented CMSDK UART registers of the board; this is the only code that
    // touches them. BAUDDIV >= 16 is required for QEMU's model to transmit.
    unsafe {
        write_volatile(reg(UART_BAUDDIV), 16);
        write_volatile(reg(UART_CTRL), 0b11); // TX and RX enable
    }
}

fn getc() -> u8 {
    // SAFETY: UART registers as above; DATA is read only once RX is full.
    unsafe {
        while read_volatile(reg(UART_STATE)) & STATE_RX_FULL == 0 {}
        read_volatile(reg(UART_DATA)) as u8
    }
}

fn putc(b: u8) {
    // SAFETY: UART registers as above; DATA is written only when TX is not full.
    unsafe {
        while read_volatile(reg(UART_STATE)) & STATE_TX_FULL != 0 {}
        write_volatile(reg(UART_DATA), u32::from(b));
    }
}

fn read_exact(buf: &mut [u8]) {
    for b in buf {
        *b = getc();
    }
}

fn send(buf: &[u8]) {
    for &b in buf {
        putc(b);
    }
}

fn systick_start() {
    // SAFETY: architectural SysTick registers; reload = 2^24 − 1, processor clock, no IRQ.
    unsafe {
        write_volatile(reg(SYST_RVR), 0x00FF_FFFF);
        write_volatile(reg(SYST_CVR), 0);
        write_volatile(reg(SYST_CSR), 0b101);
    }
}

#[inline(always)]
fn now() -> u32 {
    // SAFETY: reading SysTick's current value has no side effect.
    unsafe { read_volatile(reg(SYST_CVR)) }
}

/// Ticks between two readings of the down-counter (one wrap at most).
fn elapsed(t0: u32, t1: u32) -> u32 {
    t0.wrapping_sub(t1) & 0x00FF_FFFF
}

type Update<S> = unsafe extern "C" fn(
    *mut S,
    *const PmsmReference,
    *const PmsmMeasurement,
    *mut PmsmOutput,
) -> PmsmStatus;

/// One timed update of the controller in `storage`.
fn timed<S>(
    f: Update<S>,
    storage: *mut S,
    r: &PmsmReference,
    m: &PmsmMeasurement,
) -> (PmsmOutput, u32) {
    let f = black_box(f);
    let mut out = PmsmOutput::default();
    let t0 = now();
    // SAFETY: `storage` is this firmware's storage of the matching type (initialised or
    // not: the API checks), the other pointers are to locals.
    unsafe { f(storage, r, m, &mut out) };
    let t1 = now();
    (out, elapsed(t0, t1))
}

/// The controller being served: storages of every kind (a few hundred bytes of stack).
struct Controllers {
    kind: u8,
    smc: MaybeUninit<PmsmSmc>,
    stw: MaybeUninit<PmsmStw>,
    pid: MaybeUninit<PmsmPid>,
    cascade: MaybeUninit<PmsmCascade>,
}

impl Controllers {
    fn init(&mut self, kind: u8, ts: f32, cfg: &mut Reader<'_>) -> PmsmInitResult {
        let bad = PmsmInitResult::error(PmsmStatus::NullPointer, pmsm_ffi::PmsmField::Config);
        self.kind = kind;
        // SAFETY: the storages are this struct's own, the configs locals.
        unsafe {
            match kind {
                wire::KIND_SMC => cfg.get::<PmsmSmcConfig>().map_or(bad, |c| {
                    pmsm_ffi::pmsm_smc_init(self.smc.as_mut_ptr(), &c, ts)
                }),
                wire::KIND_STW => cfg.get::<PmsmStwConfig>().map_or(bad, |c| {
                    pmsm_ffi::pmsm_stw_init(self.stw.as_mut_ptr(), &c, ts)
                }),
                wire::KIND_PID => cfg.get::<PmsmPidConfig>().map_or(bad, |c| {
                    pmsm_ffi::pmsm_pid_init(self.pid.as_mut_ptr(), &c, ts)
                }),
                wire::KIND_CASCADE => cfg.get::<PmsmCascadeConfig>().map_or(bad, |c| {
                    pmsm_ffi::pmsm_cascade_init(self.cascade.as_mut_ptr(), &c, ts)
                }),
                _ => bad,
            }
        }
    }

    fn update(&mut self, r: &PmsmReference, m: &PmsmMeasurement) -> (PmsmOutput, u32) {
        match self.kind {
            wire::KIND_SMC => timed(pmsm_ffi::pmsm_smc_update, self.smc.as_mut_ptr(), r, m),
            wire::KIND_STW => timed(pmsm_ffi::pmsm_stw_update, self.stw.as_mut_ptr(), r, m),
            wire::KIND_PID => timed(pmsm_ffi::pmsm_pid_update, self.pid.as_mut_ptr(), r, m),
            _ => timed(pmsm_ffi::pmsm_cascade_update, self.cascade.as_mut_ptr(), r, m),
        }
    }
}

/// Payload size of an init frame of `kind` after the kind byte: ts + config.
fn init_len(kind: u8) -> usize {
    4 + match kind {
        wire::KIND_SMC => PmsmSmcConfig::SIZE,
        wire::KIND_STW => PmsmStwConfig::SIZE,
        wire::KIND_PID => PmsmPidConfig::SIZE,
        _ => PmsmCascadeConfig::SIZE,
    }
}

fn calibrate() -> (u32, u32) {
    let t0 = now();
    let t1 = now();
    let t2 = now();
    // SAFETY: `nop`s have no effect; exactly CALIBRATION_NOPS (1000) of them.
    unsafe { core::arch::asm!(".rept 1000", "nop", ".endr", options(nomem, nostack)) };
    let t3 = now();
    (elapsed(t0, t1), elapsed(t2, t3))
}

#[entry]
fn main() -> ! {
    uart_init();
    systick_start();
    let mut ctl = Controllers {
        kind: wire::KIND_SMC,
        smc: MaybeUninit::zeroed(),
        stw: MaybeUninit::zeroed(),
        pid: MaybeUninit::zeroed(),
        cascade: MaybeUninit::zeroed(),
    };
    let mut buf = [0u8; 160];
    let mut reply = [0u8; 64];
    loop {
        let tag = getc();
        let mut w = Writer::new(&mut reply);
        w.put(&tag);
        match tag {
            wire::TAG_INIT => {
                let kind = getc();
                let n = init_len(kind).min(buf.len());
                let payload = buf.get_mut(..n).unwrap_or(&mut []);
                read_exact(payload);
                let mut r = Reader::new(payload);
                let ts = r.get::<f32>().unwrap_or(0.0);
                let res = ctl.init(kind, ts, &mut r);
                w.put(&(res.status as u8)).put(&(res.field as u16)).put(&res.value);
            }
            wire::TAG_UPDATE => {
                let n = PmsmReference::SIZE + PmsmMeasurement::SIZE;
                let payload = buf.get_mut(..n).unwrap_or(&mut []);
                read_exact(payload);
                let mut r = Reader::new(payload);
                let rf = r.get::<PmsmReference>().unwrap_or_default();
                let m = r.get::<PmsmMeasurement>().unwrap_or_default();
                let (out, ticks) = ctl.update(&rf, &m);
                w.put(&out).put(&ticks);
            }
            wire::TAG_CALIBRATE => {
                let (empty, nops) = calibrate();
                w.put(&empty).put(&nops);
            }
            _ => {} // unknown tag: echoed alone, the host reports the desynchronisation
        }
        let n = w.written().unwrap_or(1);
        send(reply.get(..n).unwrap_or(&[]));
    }
}
