//! The position controllers a scenario can run, as one serde-tagged configuration type and
//! one enum-dispatched controller (no `Box<dyn>` on the hot path).
//!
//! TOML: the controller's own fields sit beside `kind` and `name`:
//!
//! ```toml
//! [[controllers]]
//! kind = "sliding_mode"          # cascade | pid | sliding_mode | super_twisting
//! name = "adaptive two-phase"    # label for outputs (default: the kind)
//! c = 100.0
//! k = 5.0
//! switching = { kind = "adaptive", gamma = 2000.0 }
//! ```
//!
//! Unknown keys are rejected (by the controller core's `deny_unknown_fields` configs), and
//! the core's validation errors are reported as `controllers[i].<field>`.

use crate::error::SimError;
use pmsm_control::{
    Cascade, CascadeConfig, Command, Measurement, Pid, PidConfig, PositionController, Reference,
    SlidingMode, SlidingModeConfig, SuperTwisting, SuperTwistingConfig, Telemetry,
};
use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// The control law and its gains (the controller core's configuration types).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerLaw {
    /// P-position / PI-speed cascade (paper Fig. 3 baseline).
    Cascade(CascadeConfig<f64>),
    /// PID (paper Fig. 6 baseline).
    Pid(PidConfig<f64>),
    /// Sliding-mode family: CVSC (eq. 40), two-phase (eq. 41), adaptive two-phase (eq. 42),
    /// boundary layer, power rate.
    SlidingMode(SlidingModeConfig<f64>),
    /// Super-twisting second-order SMC (paper ref. \[9\]).
    SuperTwisting(SuperTwistingConfig<f64>),
}

impl ControllerLaw {
    /// The `kind` tag as written in TOML.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerLaw::Cascade(_) => "cascade",
            ControllerLaw::Pid(_) => "pid",
            ControllerLaw::SlidingMode(_) => "sliding_mode",
            ControllerLaw::SuperTwisting(_) => "super_twisting",
        }
    }
}

/// One controller of a scenario: a name for outputs and the law.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Label used in output file names and tables (default: the kind). Unique within a
    /// scenario.
    pub name: String,
    /// The law and its gains.
    pub law: ControllerLaw,
}

/// A file-name-safe form of a controller or scenario name, as output files are named: lower
/// case, runs of characters other than ASCII letters, digits, `-` and `_` replaced by one `-`,
/// `unnamed` if nothing is left. Controller names must be unique under this mapping (checked
/// by [`crate::SimConfig::validate`]), so two controllers never write the same file.
pub fn file_stem(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    let out = out.trim_matches('-').to_string();
    if out.is_empty() {
        "unnamed".into()
    } else {
        out
    }
}

impl ControllerConfig {
    /// A named controller.
    pub fn new(name: impl Into<String>, law: ControllerLaw) -> Self {
        Self { name: name.into(), law }
    }

    /// The paper's adaptive two-phase VSC (eq. 42, §5 gains), named `"adaptive"`.
    pub fn paper_adaptive() -> Self {
        Self::new("adaptive", ControllerLaw::SlidingMode(SlidingModeConfig::paper_adaptive()))
    }

    /// Builds the controller for sample period `ts`; errors are under `prefix`
    /// (e.g. `"controllers[0]"`).
    pub fn build(&self, ts: f64, prefix: &str) -> Result<AnyController, SimError> {
        let e = |err| SimError::from_control(prefix, err);
        Ok(match &self.law {
            ControllerLaw::Cascade(c) => AnyController::Cascade(Cascade::new(*c, ts).map_err(e)?),
            ControllerLaw::Pid(c) => AnyController::Pid(Pid::new(*c, ts).map_err(e)?),
            ControllerLaw::SlidingMode(c) => {
                AnyController::SlidingMode(SlidingMode::new(*c, ts).map_err(e)?)
            }
            ControllerLaw::SuperTwisting(c) => {
                AnyController::SuperTwisting(SuperTwisting::new(*c, ts).map_err(e)?)
            }
        })
    }
}

/// Any of the controllers, dispatched by `match` (inlined; no virtual call).
#[derive(Clone, Debug)]
pub enum AnyController {
    /// See [`ControllerLaw::Cascade`].
    Cascade(Cascade<f64>),
    /// See [`ControllerLaw::Pid`].
    Pid(Pid<f64>),
    /// See [`ControllerLaw::SlidingMode`].
    SlidingMode(SlidingMode<f64>),
    /// See [`ControllerLaw::SuperTwisting`].
    SuperTwisting(SuperTwisting<f64>),
}

impl pmsm_control::Stateful for AnyController {
    fn visit_state(&mut self, v: &mut dyn pmsm_control::StateVisitor) {
        match self {
            AnyController::Cascade(c) => c.visit_state(v),
            AnyController::Pid(c) => c.visit_state(v),
            AnyController::SlidingMode(c) => c.visit_state(v),
            AnyController::SuperTwisting(c) => c.visit_state(v),
        }
    }
}

impl PositionController<f64> for AnyController {
    #[inline(always)]
    fn update(&mut self, r: &Reference<f64>, m: &Measurement<f64>) -> Command<f64> {
        match self {
            AnyController::Cascade(c) => c.update(r, m),
            AnyController::Pid(c) => c.update(r, m),
            AnyController::SlidingMode(c) => c.update(r, m),
            AnyController::SuperTwisting(c) => c.update(r, m),
        }
    }
    fn reset(&mut self) {
        match self {
            AnyController::Cascade(c) => c.reset(),
            AnyController::Pid(c) => c.reset(),
            AnyController::SlidingMode(c) => c.reset(),
            AnyController::SuperTwisting(c) => c.reset(),
        }
    }
    #[inline(always)]
    fn telemetry(&self) -> Telemetry<f64> {
        match self {
            AnyController::Cascade(c) => c.telemetry(),
            AnyController::Pid(c) => c.telemetry(),
            AnyController::SlidingMode(c) => c.telemetry(),
            AnyController::SuperTwisting(c) => c.telemetry(),
        }
    }
}

// ---- serde: `name` beside the law's own fields, unknown keys still rejected ----
//
// `#[serde(flatten)]` would silently accept unknown keys (it disables
// `deny_unknown_fields`), so deserialisation filters the `name` entry out of the map and
// hands the rest to the internally tagged `ControllerLaw`, whose configs reject unknown keys.
// Serialisation can use `flatten` safely.

#[derive(Serialize)]
struct FlatOut<'a> {
    name: &'a str,
    #[serde(flatten)]
    law: &'a ControllerLaw,
}

impl Serialize for ControllerConfig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        FlatOut { name: &self.name, law: &self.law }.serialize(s)
    }
}

impl<'de> Deserialize<'de> for ControllerConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(ConfigVisitor)
    }
}

struct ConfigVisitor;

impl<'de> Visitor<'de> for ConfigVisitor {
    type Value = ControllerConfig;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a controller table with `kind` (cascade, pid, sliding_mode, super_twisting)")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ControllerConfig, A::Error> {
        let mut name: Option<String> = None;
        let law = ControllerLaw::deserialize(de::value::MapAccessDeserializer::new(WithoutName {
            inner: map,
            name: &mut name,
        }))?;
        let name = name.unwrap_or_else(|| law.kind().to_string());
        Ok(ControllerConfig { name, law })
    }
}

/// A map view that removes (and keeps) the `name` entry.
struct WithoutName<'a, A> {
    inner: A,
    name: &'a mut Option<String>,
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for WithoutName<'_, A> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        loop {
            match self.inner.next_key::<String>()? {
                None => return Ok(None),
                Some(k) if k == "name" => {
                    if self.name.is_some() {
                        return Err(de::Error::duplicate_field("name"));
                    }
                    *self.name = Some(self.inner.next_value()?);
                }
                Some(k) => {
                    return seed
                        .deserialize(IntoDeserializer::<A::Error>::into_deserializer(k))
                        .map(Some)
                }
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.inner.next_value_seed(seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_toml_round_trips_and_rejects_unknown_keys() {
        let src = r#"
            kind = "sliding_mode"
            name = "adaptive two-phase"
            c = 100
            k = 5.0
            switching = { kind = "adaptive", gamma = 2000.0 }
        "#;
        let c: ControllerConfig = toml::from_str(src).unwrap();
        assert_eq!(c.name, "adaptive two-phase");
        assert_eq!(c.law, ControllerLaw::SlidingMode(SlidingModeConfig::paper_adaptive()));
        let back = toml::to_string(&c).unwrap();
        let again: ControllerConfig = toml::from_str(&back).unwrap();
        assert_eq!(again, c);

        let bad = format!("{src}\nbogus = 1\n");
        let err = toml::from_str::<ControllerConfig>(&bad).unwrap_err().to_string();
        assert!(err.contains("bogus"), "{err}");
        let no_kind = "name = \"x\"\nc = 1.0\n";
        assert!(toml::from_str::<ControllerConfig>(no_kind).is_err());
    }

    #[test]
    fn name_defaults_to_kind_and_errors_carry_the_prefix() {
        let c: ControllerConfig = toml::from_str("kind = \"pid\"\n").unwrap();
        assert_eq!(c.name, "pid");
        assert_eq!(c.law, ControllerLaw::Pid(PidConfig::default()));
        let bad: ControllerConfig = toml::from_str("kind = \"pid\"\nkp = -1.0\n").unwrap();
        let e = bad.build(1e-4, "controllers[2]").unwrap_err();
        assert_eq!(e.path(), Some("controllers[2].kp"), "{e}");
    }

    #[test]
    fn file_stems_and_names_that_collide_only_in_case_or_punctuation() {
        assert_eq!(file_stem("P-PI"), "p-pi");
        assert_eq!(file_stem("adaptive two-phase (K3=5)"), "adaptive-two-phase-k3-5");
        assert_eq!(file_stem("¿?"), "unnamed");
        assert_eq!(file_stem("../x"), "x");
        assert_eq!(file_stem("///"), "unnamed");
        let cfg = crate::SimConfig {
            controllers: vec![
                ControllerConfig::new("A b", ControllerLaw::Pid(PidConfig::default())),
                ControllerConfig::new("a-B", ControllerLaw::Pid(PidConfig::default())),
            ],
            ..crate::SimConfig::default()
        };
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.path(), Some("controllers[1].name"), "{e}");
        assert!(e.to_string().contains("same output file `a-b`"), "{e}");
    }

    #[test]
    fn sample_period_and_substeps_errors_are_readable() {
        let mut cfg = crate::SimConfig::default();
        cfg.timing.ts = 0.0;
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("(0, 1] s, got 0") && e.len() < 200, "{e}");
        let mut cfg = crate::SimConfig::default();
        cfg.timing.substeps = 4_000_000_000;
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.path(), Some("timing.substeps"), "{e}");
    }
}
