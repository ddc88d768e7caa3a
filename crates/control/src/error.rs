use core::fmt;

/// What is wrong with a configuration value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigErrorKind {
    /// The value is NaN or infinite.
    NonFinite,
    /// The value must be `> 0`.
    NotPositive,
    /// The value must be `≥ 0`.
    Negative,
    /// The value must lie in `[min, max]` (bounds inclusive unless stated by the field doc).
    OutOfRange {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// The value is inconsistent with another field (the message says which).
    Inconsistent(&'static str),
}

/// A configuration error: which field (dotted path, e.g. `"adaptation.gamma"`), its value,
/// and what was expected.
///
/// # Design notes
///
/// Configuration errors: returned once, at construction, naming the bad field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfigError {
    /// Field name, as written in the config struct (dotted for nested structs).
    pub field: &'static str,
    /// The offending value (as `f64`; NaN for non-numeric problems).
    pub value: f64,
    /// What is wrong.
    pub kind: ConfigErrorKind,
}

/// A number in a message: its plain form for ordinary magnitudes, the shortest round-trip
/// exponent form (`1e-308`, `1e308`) outside [1e-5, 1e16), so that no bound or value prints
/// as hundreds of digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (min, max, value) = match self.kind {
            ConfigErrorKind::OutOfRange { min, max } => (Short(min), Short(max), Short(self.value)),
            _ => (Short(0.0), Short(0.0), Short(self.value)),
        };
        match self.kind {
            ConfigErrorKind::NonFinite => {
                write!(f, "`{}` must be finite, got {value}", self.field)
            }
            ConfigErrorKind::NotPositive => {
                write!(f, "`{}` must be > 0, got {value}", self.field)
            }
            ConfigErrorKind::Negative => {
                write!(f, "`{}` must be >= 0, got {value}", self.field)
            }
            ConfigErrorKind::OutOfRange { .. } => {
                write!(f, "`{}` must be in [{min}, {max}], got {value}", self.field)
            }
            ConfigErrorKind::Inconsistent(why) => {
                write!(f, "`{}` = {value}: {why}", self.field)
            }
        }
    }
}

impl core::error::Error for ConfigError {}

#[cfg(test)]
mod short_tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn extreme_numbers_print_in_shortest_exponent_form() {
        assert_eq!(Short(1e-308).to_string(), "1e-308");
        assert_eq!(Short(-1e308).to_string(), "-1e308");
        assert_eq!(Short(0.5).to_string(), "0.5");
        assert_eq!(Short(100000.0).to_string(), "100000");
        let e = ConfigError {
            field: "q",
            value: 1e308,
            kind: ConfigErrorKind::OutOfRange { min: 1e-308, max: 1.0 },
        };
        assert_eq!(e.to_string(), "`q` must be in [1e-308, 1], got 1e308");
    }
}

/// Validation helpers used by every `new(config, ts)`.
pub(crate) mod check {
    use super::{ConfigError, ConfigErrorKind};
    use crate::Real;

    fn err<T: Real>(field: &'static str, v: T, kind: ConfigErrorKind) -> ConfigError {
        ConfigError { field, value: v.to_f64_lossy(), kind }
    }

    /// `v` finite.
    pub fn finite<T: Real>(field: &'static str, v: T) -> Result<T, ConfigError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(err(field, v, ConfigErrorKind::NonFinite))
        }
    }

    /// `v` finite and `> 0`.
    pub fn positive<T: Real>(field: &'static str, v: T) -> Result<T, ConfigError> {
        let v = finite(field, v)?;
        if v > T::zero() {
            Ok(v)
        } else {
            Err(err(field, v, ConfigErrorKind::NotPositive))
        }
    }

    /// `v` finite and `≥ 0`.
    pub fn non_negative<T: Real>(field: &'static str, v: T) -> Result<T, ConfigError> {
        let v = finite(field, v)?;
        if v >= T::zero() {
            Ok(v)
        } else {
            Err(err(field, v, ConfigErrorKind::Negative))
        }
    }

    /// `v` finite and in `[min, max]`.
    pub fn in_range<T: Real>(
        field: &'static str,
        v: T,
        min: f64,
        max: f64,
    ) -> Result<T, ConfigError> {
        let v = finite(field, v)?;
        let x = v.to_f64_lossy();
        if x >= min && x <= max {
            Ok(v)
        } else {
            Err(err(field, v, ConfigErrorKind::OutOfRange { min, max }))
        }
    }

    /// A sample period: finite, `> 0` and at most 1 s.
    pub fn sample_period<T: Real>(v: T) -> Result<T, ConfigError> {
        let v = positive("ts", v)?;
        in_range("ts", v, 0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::check;
    use std::format;

    #[test]
    fn errors_name_the_field() {
        let e = check::positive("j", -1.0_f64).unwrap_err();
        assert_eq!(e.field, "j");
        let s = format!("{e}");
        assert!(s.contains("`j`") && s.contains("> 0"), "{s}");
        assert!(check::finite("c", f32::NAN).is_err());
        assert!(check::sample_period(0.0_f64).is_err());
        assert!(check::sample_period(1e-4_f64).is_ok());
        assert!(check::in_range("alpha", 1.5_f64, 0.0, 1.0).is_err());
    }
}
