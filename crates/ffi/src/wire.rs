//! A little-endian byte encoding of the C API's plain structs, field by field (no padding
//! bytes, no `unsafe`), shared by the processor-in-the-loop host (`pmsm pil`) and the
//! firmware (`firmware/pil-m4`) so that both sides read one definition.
//!
//! Frames host → MCU: a tag byte, then its payload:
//!
//! | tag | payload | reply |
//! |---|---|---|
//! | [`TAG_INIT`] | kind `u8` ([`KIND_SMC`], …), `ts: f32`, the kind's config | tag, status `u8`, field `u16`, value `f64` |
//! | [`TAG_UPDATE`] | [`PmsmReference`], [`PmsmMeasurement`] | tag, [`PmsmOutput`], cost `u32` (SysTick ticks of the update) |
//! | [`TAG_CALIBRATE`] | — | tag, ticks of an empty measurement `u32`, ticks of [`CALIBRATION_NOPS`] `nop`s `u32` |

use crate::{
    PmsmBounds, PmsmCascadeConfig, PmsmLimit, PmsmMeasurement, PmsmModel, PmsmOutput,
    PmsmPidConfig, PmsmReference, PmsmSmcConfig, PmsmStwConfig, PmsmSwitching,
};

/// Initialise the controller of the given kind.
pub const TAG_INIT: u8 = b'I';
/// One controller sample.
pub const TAG_UPDATE: u8 = b'U';
/// Measure the cost of the cost measurement itself and of a known instruction count.
pub const TAG_CALIBRATE: u8 = b'C';
/// Number of `nop` instructions in the calibration sequence.
pub const CALIBRATION_NOPS: u32 = 1000;
/// Kind: sliding mode ([`PmsmSmcConfig`]).
pub const KIND_SMC: u8 = 0;
/// Kind: super-twisting ([`PmsmStwConfig`]).
pub const KIND_STW: u8 = 1;
/// Kind: PID ([`PmsmPidConfig`]).
pub const KIND_PID: u8 = 2;
/// Kind: cascade ([`PmsmCascadeConfig`]).
pub const KIND_CASCADE: u8 = 3;

/// Writes into a byte buffer; a write past its end marks the writer failed.
#[derive(Debug)]
pub struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
    ok: bool,
}

impl<'a> Writer<'a> {
    /// A writer at the start of `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, pos: 0, ok: true }
    }
    /// Appends raw bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        match self.buf.get_mut(self.pos..self.pos + b.len()) {
            Some(dst) => {
                dst.copy_from_slice(b);
                self.pos += b.len();
            }
            None => self.ok = false,
        }
    }
    /// Appends a value.
    pub fn put<W: Wire>(&mut self, v: &W) -> &mut Self {
        v.put(self);
        self
    }
    /// The number of bytes written, or `None` if the buffer was too short.
    pub fn written(&self) -> Option<usize> {
        self.ok.then_some(self.pos)
    }
}

/// Reads from a byte buffer.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }
    /// The next `N` bytes.
    pub fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.buf.get(self.pos..self.pos.checked_add(N)?)?;
        self.pos += N;
        s.try_into().ok()
    }
    /// Reads a value.
    pub fn get<W: Wire>(&mut self) -> Option<W> {
        W::get(self)
    }
}

/// A value with a fixed little-endian encoding.
pub trait Wire: Sized {
    /// Encoded size, bytes.
    const SIZE: usize;
    /// Appends the encoding.
    fn put(&self, w: &mut Writer<'_>);
    /// Decodes (`None` if the buffer is too short).
    fn get(r: &mut Reader<'_>) -> Option<Self>;
}

macro_rules! wire_num {
    ($($t:ty),*) => {$(
        impl Wire for $t {
            const SIZE: usize = core::mem::size_of::<$t>();
            fn put(&self, w: &mut Writer<'_>) {
                w.bytes(&self.to_le_bytes());
            }
            fn get(r: &mut Reader<'_>) -> Option<Self> {
                r.take().map(<$t>::from_le_bytes)
            }
        }
    )*};
}
wire_num!(u8, u16, u32, i64, f32, f64);

/// Encodes a struct as its fields in order; the struct literal in `get` makes the list
/// complete (a field left out does not compile).
macro_rules! wire_struct {
    ($t:ty { $($f:ident: $ft:ty),* $(,)? }) => {
        impl Wire for $t {
            const SIZE: usize = 0 $(+ <$ft as Wire>::SIZE)*;
            fn put(&self, w: &mut Writer<'_>) {
                $(self.$f.put(w);)*
            }
            fn get(r: &mut Reader<'_>) -> Option<Self> {
                Some(Self { $($f: r.get::<$ft>()?),* })
            }
        }
    };
}

wire_struct!(PmsmModel { j: f32, b: f32, kt: f32, tl: f32 });
wire_struct!(PmsmLimit { max: f32 });
wire_struct!(PmsmBounds { angle: f32, speed: f32, accel: f32, current: f32 });
wire_struct!(PmsmSwitching {
    kind: u32,
    q: f32,
    phi: f32,
    alpha: f32,
    gamma: f32,
    e_hat0: f32,
    dead_zone: f32,
    leakage: f32,
    e_hat_min: f32,
    e_hat_max: f32,
    freeze_on_saturation: u8,
});
wire_struct!(PmsmSmcConfig {
    c: f32,
    model: PmsmModel,
    switching: PmsmSwitching,
    k: f32,
    limit: PmsmLimit,
    bounds: PmsmBounds,
});
wire_struct!(PmsmStwConfig {
    c: f32,
    model: PmsmModel,
    k1: f32,
    k2: f32,
    limit: PmsmLimit,
    bounds: PmsmBounds,
});
wire_struct!(PmsmPidConfig {
    kp: f32,
    ki: f32,
    kd: f32,
    tf: f32,
    derivative_on: u32,
    anti_windup: u8,
    limit: PmsmLimit,
    bounds: PmsmBounds,
});
wire_struct!(PmsmCascadeConfig {
    kp_pos: f32,
    kp_speed: f32,
    ki_speed: f32,
    speed_feedforward: u8,
    speed_limit: f32,
    anti_windup: u8,
    limit: PmsmLimit,
    bounds: PmsmBounds,
});
wire_struct!(PmsmReference { theta: f32, omega: f32, alpha: f32 });
wire_struct!(PmsmMeasurement { theta: f32, omega: f32, has_currents: u8, i_d: f32, i_q: f32 });
wire_struct!(PmsmOutput {
    iq_ref: f32,
    saturated: u8,
    fault: u16,
    s: f32,
    e_hat: f32,
    u_eq: f32,
    u_sw: f32,
    u_ks: f32,
    p: f32,
    i: f32,
    d: f32,
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configs_round_trip_and_short_buffers_fail() {
        let cfg = crate::pmsm_smc_config_paper_adaptive();
        let mut buf = [0u8; 256];
        let mut w = Writer::new(&mut buf);
        w.put(&cfg);
        assert_eq!(w.written(), Some(PmsmSmcConfig::SIZE));
        assert_eq!(Reader::new(&buf).get::<PmsmSmcConfig>(), Some(cfg));
        assert_eq!(Reader::new(&buf[..PmsmSmcConfig::SIZE - 1]).get::<PmsmSmcConfig>(), None);
        let mut small = [0u8; 3];
        let mut w = Writer::new(&mut small);
        w.put(&1.0f32);
        assert_eq!(w.written(), None);
    }
}
