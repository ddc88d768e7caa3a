//! Status codes and configuration field ids returned to C.

use core::ffi::{c_char, CStr};

use pmsm_control::{ConfigError, ConfigErrorKind};

/// Outcome of a C API call.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PmsmStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument was NULL (the field id names which: `storage`, `config`, `out`…).
    NullPointer = 1,
    /// A pointer argument was not aligned for its type (the field id names which).
    Misaligned = 2,
    /// The storage was not initialised by the matching `*_init` (or its init failed).
    NotInitialized = 3,
    /// A configuration value is NaN or infinite.
    NonFinite = 4,
    /// A configuration value must be `> 0`.
    NotPositive = 5,
    /// A configuration value must be `>= 0`.
    Negative = 6,
    /// A configuration value is outside its allowed range.
    OutOfRange = 7,
    /// A configuration value is inconsistent with another (or with `ts`).
    Inconsistent = 8,
    /// An enumeration-valued configuration field holds an unknown value.
    UnknownKind = 9,
    /// A panic was caught at the boundary (a bug: please report it); nothing was changed.
    Panic = 10,
}

/// Result of a `*_init` call: the status, the configuration field it concerns, and the
/// offending value (NaN when not numeric).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PmsmInitResult {
    /// What happened.
    pub status: PmsmStatus,
    /// Which field ([`PmsmField::None`] on success); `pmsm_field_name` gives its name.
    pub field: PmsmField,
    /// The offending value, NaN when not numeric.
    pub value: f64,
}

impl PmsmInitResult {
    /// Success.
    pub const OK: Self = Self { status: PmsmStatus::Ok, field: PmsmField::None, value: 0.0 };

    /// A failure about `field`.
    pub const fn error(status: PmsmStatus, field: PmsmField) -> Self {
        Self { status, field, value: f64::NAN }
    }
}

impl From<ConfigError> for PmsmInitResult {
    fn from(e: ConfigError) -> Self {
        let status = match e.kind {
            ConfigErrorKind::NonFinite => PmsmStatus::NonFinite,
            ConfigErrorKind::NotPositive => PmsmStatus::NotPositive,
            ConfigErrorKind::Negative => PmsmStatus::Negative,
            ConfigErrorKind::OutOfRange { .. } => PmsmStatus::OutOfRange,
            ConfigErrorKind::Inconsistent(_) => PmsmStatus::Inconsistent,
        };
        Self { status, field: PmsmField::from_name(e.field), value: e.value }
    }
}

/// A configuration field (or pointer argument) named by a status. The names are the
/// C member paths, e.g. `switching.gamma` is `config.switching.gamma`.
#[repr(u16)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PmsmField {
    /// No field (success).
    None = 0,
    /// A field the control core named that this table does not know (see the name).
    Unknown = 1,
    /// Pointer argument `storage`.
    Storage = 2,
    /// Pointer argument `config`.
    Config = 3,
    /// Pointer argument `reference`.
    Reference = 4,
    /// Pointer argument `measurement`.
    Measurement = 5,
    /// Pointer argument `out`.
    Out = 6,
    /// Sample period `ts`, s.
    Ts = 7,
    /// Surface slope C.
    C = 8,
    /// Proportional reaching gain K.
    K = 9,
    /// `model.j`.
    ModelJ = 10,
    /// `model.b`.
    ModelB = 11,
    /// `model.kt`.
    ModelKt = 12,
    /// `model.tl`.
    ModelTl = 13,
    /// `limit.max`.
    LimitMax = 14,
    /// `bounds.angle`.
    BoundsAngle = 15,
    /// `bounds.speed`.
    BoundsSpeed = 16,
    /// `bounds.accel`.
    BoundsAccel = 17,
    /// `bounds.current`.
    BoundsCurrent = 18,
    /// `switching.kind`.
    SwitchingKind = 19,
    /// `switching.q`.
    SwitchingQ = 20,
    /// `switching.phi`.
    SwitchingPhi = 21,
    /// `switching.alpha`.
    SwitchingAlpha = 22,
    /// `switching.gamma`.
    SwitchingGamma = 23,
    /// `switching.e_hat0`.
    SwitchingEHat0 = 24,
    /// `switching.dead_zone`.
    SwitchingDeadZone = 25,
    /// `switching.leakage`.
    SwitchingLeakage = 26,
    /// `switching.e_hat_min`.
    SwitchingEHatMin = 27,
    /// `switching.e_hat_max`.
    SwitchingEHatMax = 28,
    /// Super-twisting `k1`.
    K1 = 29,
    /// Super-twisting `k2`.
    K2 = 30,
    /// PID `kp`.
    Kp = 31,
    /// PID `ki`.
    Ki = 32,
    /// PID `kd`.
    Kd = 33,
    /// PID `tf`.
    Tf = 34,
    /// PID `derivative_on`.
    DerivativeOn = 35,
    /// Cascade `kp_pos`.
    KpPos = 36,
    /// Cascade `kp_speed`.
    KpSpeed = 37,
    /// Cascade `ki_speed`.
    KiSpeed = 38,
    /// Cascade `speed_limit`.
    SpeedLimit = 39,
    /// Current loop `r`.
    R = 40,
    /// Current loop `ld`.
    Ld = 41,
    /// Current loop `lq`.
    Lq = 42,
    /// Current loop `lambda_af`.
    LambdaAf = 43,
    /// Current loop `pole_pairs`.
    PolePairs = 44,
    /// Current loop `v_dc`.
    VDc = 45,
    /// Current loop `d.kp`.
    DKp = 46,
    /// Current loop `d.ki`.
    DKi = 47,
    /// Current loop `q.kp`.
    QKp = 48,
    /// Current loop `q.ki`.
    QKi = 49,
    /// Encoder `counts_per_rev`.
    CountsPerRev = 50,
    /// Encoder `counter_bits`.
    CounterBits = 51,
    /// Velocity estimator `kind`.
    Kind = 52,
    /// Velocity estimator `bandwidth`.
    Bandwidth = 53,
    /// Velocity estimator `tau`.
    Tau = 54,
    /// Supervisor `max_following_error`.
    MaxFollowingError = 55,
    /// Supervisor `max_speed`.
    MaxSpeed = 56,
    /// Supervisor `watchdog_timeout`.
    WatchdogTimeout = 57,
}

/// Every field with its name, in discriminant order (checked by a test).
const FIELDS: [(PmsmField, &CStr); 58] = {
    use PmsmField as F;
    [
        (F::None, c""),
        (F::Unknown, c"unknown"),
        (F::Storage, c"storage"),
        (F::Config, c"config"),
        (F::Reference, c"reference"),
        (F::Measurement, c"measurement"),
        (F::Out, c"out"),
        (F::Ts, c"ts"),
        (F::C, c"c"),
        (F::K, c"k"),
        (F::ModelJ, c"model.j"),
        (F::ModelB, c"model.b"),
        (F::ModelKt, c"model.kt"),
        (F::ModelTl, c"model.tl"),
        (F::LimitMax, c"limit.max"),
        (F::BoundsAngle, c"bounds.angle"),
        (F::BoundsSpeed, c"bounds.speed"),
        (F::BoundsAccel, c"bounds.accel"),
        (F::BoundsCurrent, c"bounds.current"),
        (F::SwitchingKind, c"switching.kind"),
        (F::SwitchingQ, c"switching.q"),
        (F::SwitchingPhi, c"switching.phi"),
        (F::SwitchingAlpha, c"switching.alpha"),
        (F::SwitchingGamma, c"switching.gamma"),
        (F::SwitchingEHat0, c"switching.e_hat0"),
        (F::SwitchingDeadZone, c"switching.dead_zone"),
        (F::SwitchingLeakage, c"switching.leakage"),
        (F::SwitchingEHatMin, c"switching.e_hat_min"),
        (F::SwitchingEHatMax, c"switching.e_hat_max"),
        (F::K1, c"k1"),
        (F::K2, c"k2"),
        (F::Kp, c"kp"),
        (F::Ki, c"ki"),
        (F::Kd, c"kd"),
        (F::Tf, c"tf"),
        (F::DerivativeOn, c"derivative_on"),
        (F::KpPos, c"kp_pos"),
        (F::KpSpeed, c"kp_speed"),
        (F::KiSpeed, c"ki_speed"),
        (F::SpeedLimit, c"speed_limit"),
        (F::R, c"r"),
        (F::Ld, c"ld"),
        (F::Lq, c"lq"),
        (F::LambdaAf, c"lambda_af"),
        (F::PolePairs, c"pole_pairs"),
        (F::VDc, c"v_dc"),
        (F::DKp, c"d.kp"),
        (F::DKi, c"d.ki"),
        (F::QKp, c"q.kp"),
        (F::QKi, c"q.ki"),
        (F::CountsPerRev, c"counts_per_rev"),
        (F::CounterBits, c"counter_bits"),
        (F::Kind, c"kind"),
        (F::Bandwidth, c"bandwidth"),
        (F::Tau, c"tau"),
        (F::MaxFollowingError, c"max_following_error"),
        (F::MaxSpeed, c"max_speed"),
        (F::WatchdogTimeout, c"watchdog_timeout"),
    ]
};

impl PmsmField {
    /// The id of a field name as the control core writes it (`"switching.gamma"`), or
    /// [`PmsmField::Unknown`].
    pub fn from_name(name: &str) -> Self {
        FIELDS
            .iter()
            .find(|(_, n)| n.to_bytes() == name.as_bytes())
            .map_or(PmsmField::Unknown, |&(f, _)| f)
    }

    /// The field's name (empty for [`PmsmField::None`]).
    pub fn name(self) -> &'static CStr {
        FIELDS.get(usize::from(self as u16)).map_or(c"unknown", |&(_, n)| n)
    }
}

/// The name of field `id` (a [`PmsmField`] value), `"unknown"` out of range (for Rust callers).
pub fn field_name(id: u16) -> &'static str {
    FIELDS.get(usize::from(id)).map_or("unknown", |&(_, n)| n.to_str().unwrap_or("unknown"))
}

/// The name of field `id` (a [`PmsmField`] value) as a NUL-terminated static string, e.g.
/// `"switching.gamma"`; `"unknown"` for an id out of range. Never NULL; do not free.
#[no_mangle]
pub extern "C" fn pmsm_field_name(id: u16) -> *const c_char {
    FIELDS.get(usize::from(id)).map_or(c"unknown", |&(_, n)| n).as_ptr()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_discriminant_order_and_names_round_trip() {
        for (i, (f, n)) in FIELDS.iter().enumerate() {
            assert_eq!(*f as u16 as usize, i, "{n:?}");
            if i > 1 {
                assert_eq!(PmsmField::from_name(n.to_str().unwrap()), *f);
            }
        }
        assert_eq!(PmsmField::from_name("no.such.field"), PmsmField::Unknown);
        assert_eq!(PmsmField::WatchdogTimeout.name(), c"watchdog_timeout");
    }
}
