//! What an FMU of a scenario exposes, in one table ([`Fmu::variables`]): value references,
//! names, types, units, causality, variability, start values and what each variable is bound
//! to in the running instance. `pmsm fmu` writes `modelDescription.xml`
//! ([`Fmu::model_description`]) and `resources/pmsm.toml` ([`Fmu::resource`]) from it; the
//! binary reads the resource back at `fmi2Instantiate` ([`Fmu::from_resource`]) and serves the
//! same table, so the two cannot disagree.

use pmsm_sim::{ControllerConfig, SimConfig, Simulation};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Which part of the scenario the FMU holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Part {
    /// The position controller alone, as a sampled block (period T_s).
    Controller,
    /// The whole scenario (plant, drive, sensors, controller, events) through
    /// [`pmsm_sim::Stepper`].
    ClosedLoop,
}

impl Part {
    /// The name used on the command line and in the resource file.
    pub fn as_str(self) -> &'static str {
        match self {
            Part::Controller => "controller",
            Part::ClosedLoop => "closed-loop",
        }
    }
}

/// FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    /// `fmi2Real` (f64).
    Real,
    /// `fmi2Integer` (i32).
    Integer,
    /// `fmi2Boolean`.
    Boolean,
}

/// FMI causality (with the variability that goes with it here).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// A parameter, settable before the end of initialisation (`variability="fixed"`).
    Parameter,
    /// An input, set before each `fmi2DoStep` (held over the step).
    Input,
    /// An output that changes continuously (the plant state).
    ContinuousOutput,
    /// An output that changes only at the controller's samples (`variability="discrete"`).
    DiscreteOutput,
}

/// The inputs of the instance (an index into its input vector).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// θ_d, rad.
    ThetaRef = 0,
    /// θ̇_d, rad/s.
    OmegaRef = 1,
    /// θ̈_d, rad/s².
    AlphaRef = 2,
    /// Measured θ, rad (controller part).
    Theta = 3,
    /// Measured ω, rad/s (controller part).
    Omega = 4,
    /// Extra load torque, N·m (closed-loop part).
    LoadTorque = 5,
    /// i_q* override or residual, A (closed-loop part, per `command_mode`).
    IqIn = 6,
}

/// Number of [`Input`] slots.
pub const N_INPUTS: usize = 7;

/// The outputs of the instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// θ, rad.
    Theta,
    /// ω, rad/s.
    Omega,
    /// Measured θ the controller gets at the next sample, rad.
    ThetaMeas,
    /// Measured ω the controller gets at the next sample, rad/s.
    OmegaMeas,
    /// θ_d the controller gets at the next sample, rad.
    ThetaD,
    /// θ̇_d the controller gets at the next sample, rad/s.
    OmegaD,
    /// θ̈_d the controller gets at the next sample, rad/s².
    AlphaD,
    /// i_d, A.
    Id,
    /// i_q, A.
    Iq,
    /// i_q* as sent, A.
    IqRef,
    /// u_d, V.
    Ud,
    /// u_q, V.
    Uq,
    /// Sliding variable s, rad/s.
    S,
    /// Adaptive gain Ê, A.
    EHat,
    /// The command was clipped.
    Saturated,
    /// Fault bits.
    Fault,
}

/// What a variable is bound to in the running instance.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    /// An input slot.
    Input(Input),
    /// An output.
    Output(Output),
    /// A controller parameter: its key path inside the controller's table of the scenario.
    Param(Vec<String>),
    /// Closed-loop: use the θ_d, θ̇_d, θ̈_d inputs instead of the scenario's reference.
    ReferenceOverride,
    /// Closed-loop: 0 = the controller's i_q*, 1 = replaced by `iq_in`, 2 = plus `iq_in`.
    CommandMode,
}

/// A value of any of the base types.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// Real.
    Real(f64),
    /// Integer.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
}

/// One model variable. Its value reference is its index in [`Fmu::variables`].
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Name (structured naming: `model.j`, `switching.gamma`).
    pub name: String,
    /// Base type.
    pub ty: Ty,
    /// Causality and variability.
    pub causality: Causality,
    /// Unit (declared in `UnitDefinitions`).
    pub unit: Option<&'static str>,
    /// Description.
    pub description: String,
    /// Start value (parameters and inputs; outputs have none: `initial="calculated"`).
    pub start: Option<Value>,
    /// Minimum (Real parameters whose validation needs it).
    pub min: Option<f64>,
    /// Maximum.
    pub max: Option<f64>,
    /// Binding.
    pub role: Role,
}

/// An FMU of one scenario, controller and part: everything the binary needs, in
/// `resources/pmsm.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fmu {
    /// Which part.
    pub part: Part,
    /// Index of the controller in `scenario.controllers`.
    pub controller: usize,
    /// GUID of the model description (a hash of everything else).
    pub guid: String,
    /// The scenario, fully resolved.
    pub scenario: SimConfig,
}

/// The first `m` of a 64-bit FNV-1a over `bytes` with offset basis `seed`.
fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(seed, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

impl Fmu {
    /// The FMU of controller `controller` (by name) of `scenario`, validated.
    pub fn new(scenario: SimConfig, controller: &str, part: Part) -> Result<Self, String> {
        let sim = Simulation::new(scenario).map_err(|e| e.to_string())?;
        let index = sim.config().controllers.iter().position(|c| c.name == controller).ok_or_else(
            || {
                let names: Vec<_> =
                    sim.config().controllers.iter().map(|c| c.name.as_str()).collect();
                format!(
                    "--controller: no controller named {controller:?} (the scenario has {names:?})"
                )
            },
        )?;
        sim.controller(index).map_err(|e| e.to_string())?;
        let mut fmu =
            Fmu { part, controller: index, guid: String::new(), scenario: sim.config().clone() };
        let body = toml::to_string(&fmu).map_err(|e| format!("scenario: {e}"))?;
        let (a, b) = (
            fnv1a(body.as_bytes(), 0xcbf2_9ce4_8422_2325),
            fnv1a(body.as_bytes(), 0x84222325cbf29ce4),
        );
        fmu.guid = format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        );
        Ok(fmu)
    }

    /// The text of `resources/pmsm.toml`.
    pub fn resource(&self) -> String {
        // Every field of the scenario types serialises (the CLI's `scenario show` relies on it).
        toml::to_string(self).expect("the scenario types serialise to TOML")
    }

    /// Reads `resources/pmsm.toml` back (and checks the scenario again).
    pub fn from_resource(text: &str) -> Result<Self, String> {
        let fmu: Fmu = toml::from_str(text).map_err(|e| format!("resources/pmsm.toml: {e}"))?;
        let sim = Simulation::new(fmu.scenario.clone()).map_err(|e| e.to_string())?;
        sim.controller(fmu.controller).map_err(|e| e.to_string())?;
        Ok(fmu)
    }

    /// The controller's configuration.
    pub fn controller_config(&self) -> &ControllerConfig {
        &self.scenario.controllers[self.controller]
    }

    /// `modelIdentifier`: the name of the binary and of the archive's model, `[a-z0-9_]`.
    pub fn model_identifier(&self) -> String {
        let name = if self.scenario.name.is_empty() { "scenario" } else { &self.scenario.name };
        let raw = format!("pmsm_{}_{}_{}", name, self.controller_config().name, self.part.as_str());
        pmsm_sim::file_stem(&raw).replace('-', "_")
    }

    /// Every variable; the value reference of `variables()[i]` is `i`.
    pub fn variables(&self) -> Vec<Variable> {
        let mut v = Vec::new();
        let real_in = |name: &str, unit, input, description: &str| Variable {
            name: name.into(),
            ty: Ty::Real,
            causality: Causality::Input,
            unit: Some(unit),
            description: description.into(),
            start: Some(Value::Real(0.0)),
            min: None,
            max: None,
            role: Role::Input(input),
        };
        use Causality::{ContinuousOutput as Cont, DiscreteOutput as Disc};
        match self.part {
            Part::Controller => {
                v.push(real_in("theta_ref", "rad", Input::ThetaRef, "reference position theta_d"));
                v.push(real_in(
                    "omega_ref",
                    "rad/s",
                    Input::OmegaRef,
                    "reference speed dtheta_d/dt",
                ));
                v.push(real_in(
                    "alpha_ref",
                    "rad/s2",
                    Input::AlphaRef,
                    "reference acceleration d2theta_d/dt2",
                ));
                v.push(real_in("theta", "rad", Input::Theta, "measured rotor position theta"));
                v.push(real_in("omega", "rad/s", Input::Omega, "measured rotor speed omega"));
                v.push(out("iq_ref", Ty::Real, Disc, Some("A"), Output::IqRef,
                    "q-axis current command i_q* of the last sample (after the controller's own limit), held until the next"));
                telemetry(&mut v, "the last command was clipped by the controller's output limit");
                let table = toml::Value::try_from(self.controller_config())
                    .expect("a controller configuration serialises to TOML");
                params(&table, &mut Vec::new(), &mut v);
            }
            Part::ClosedLoop => {
                v.push(Variable {
                    name: "reference_override".into(),
                    ty: Ty::Boolean,
                    causality: Causality::Parameter,
                    unit: None,
                    description: "use the inputs theta_ref, omega_ref, alpha_ref instead of the scenario's reference".into(),
                    start: Some(Value::Boolean(false)),
                    min: None,
                    max: None,
                    role: Role::ReferenceOverride,
                });
                v.push(Variable {
                    name: "command_mode".into(),
                    ty: Ty::Integer,
                    causality: Causality::Parameter,
                    unit: None,
                    description: "0: the controller's i_q*; 1: i_q* replaced by the input iq_in (the controller runs but is not used); 2: the controller's i_q* plus iq_in".into(),
                    start: Some(Value::Integer(0)),
                    min: Some(0.0),
                    max: Some(2.0),
                    role: Role::CommandMode,
                });
                v.push(real_in(
                    "theta_ref",
                    "rad",
                    Input::ThetaRef,
                    "reference position theta_d (used with reference_override)",
                ));
                v.push(real_in(
                    "omega_ref",
                    "rad/s",
                    Input::OmegaRef,
                    "reference speed (used with reference_override)",
                ));
                v.push(real_in(
                    "alpha_ref",
                    "rad/s2",
                    Input::AlphaRef,
                    "reference acceleration (used with reference_override)",
                ));
                v.push(real_in(
                    "load_torque",
                    "N.m",
                    Input::LoadTorque,
                    "load torque added to the scenario's T_L over the step",
                ));
                v.push(real_in(
                    "iq_in",
                    "A",
                    Input::IqIn,
                    "current command override or residual (per command_mode)",
                ));
                v.push(out(
                    "theta",
                    Ty::Real,
                    Cont,
                    Some("rad"),
                    Output::Theta,
                    "true rotor position theta",
                ));
                v.push(out(
                    "omega",
                    Ty::Real,
                    Cont,
                    Some("rad/s"),
                    Output::Omega,
                    "true rotor speed omega",
                ));
                v.push(out("theta_meas", Ty::Real, Cont, Some("rad"), Output::ThetaMeas,
                    "measured rotor position the controller gets at the next sample: the sensors (noise, encoder) read theta at this communication point (NaN before fmi2ExitInitializationMode)"));
                v.push(out("omega_meas", Ty::Real, Cont, Some("rad/s"), Output::OmegaMeas,
                    "measured rotor speed the controller gets at the next sample (noise, or the encoder's speed estimator) at this communication point (NaN before fmi2ExitInitializationMode)"));
                v.push(out("theta_d", Ty::Real, Cont, Some("rad"), Output::ThetaD,
                    "reference position theta_d the controller gets at the next sample (the scenario's reference at this communication point, or the input theta_ref with reference_override; NaN before fmi2ExitInitializationMode)"));
                v.push(out(
                    "omega_d",
                    Ty::Real,
                    Cont,
                    Some("rad/s"),
                    Output::OmegaD,
                    "reference speed the controller gets at the next sample (as theta_d)",
                ));
                v.push(out(
                    "alpha_d",
                    Ty::Real,
                    Cont,
                    Some("rad/s2"),
                    Output::AlphaD,
                    "reference acceleration the controller gets at the next sample (as theta_d)",
                ));
                v.push(out(
                    "i_d",
                    Ty::Real,
                    Cont,
                    Some("A"),
                    Output::Id,
                    "true d-axis current (0 with the ideal current source)",
                ));
                v.push(out("i_q", Ty::Real, Cont, Some("A"), Output::Iq,
                    "true q-axis current (ideal current source: the command applied over the last sample)"));
                v.push(out("iq_ref", Ty::Real, Disc, Some("A"), Output::IqRef,
                    "i_q* sent at the last sample (after the supervisor and the drive's current limit)"));
                v.push(out("u_d", Ty::Real, Disc, Some("V"), Output::Ud,
                    "d-axis voltage applied from the last sample (NaN with the ideal current source)"));
                v.push(out("u_q", Ty::Real, Disc, Some("V"), Output::Uq,
                    "q-axis voltage applied from the last sample (NaN with the ideal current source)"));
                telemetry(&mut v, "the last command was clipped (controller or drive limit)");
            }
        }
        v
    }

    /// `modelDescription.xml` (FMI 2.0, co-simulation).
    pub fn model_description(&self) -> String {
        let vars = self.variables();
        let cfg = &self.scenario;
        let id = self.model_identifier();
        let mut x = String::new();
        let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let description = format!(
            "{} of scenario {:?} (controller {:?}), T_s = {} s. {}",
            match self.part {
                Part::Controller => "Position controller",
                Part::ClosedLoop => "Closed-loop servo (plant, drive, controller, events)",
            },
            cfg.name,
            self.controller_config().name,
            cfg.timing.ts,
            cfg.description
        );
        let _ = writeln!(
            x,
            r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="pmsm fmu" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
            esc(&id),
            esc(&self.guid),
            esc(&description)
        );
        let _ = writeln!(
            x,
            r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
            esc(&id)
        );
        let mut units: Vec<&str> = vars.iter().filter_map(|v| v.unit).collect();
        units.sort_unstable();
        units.dedup();
        x.push_str("  <UnitDefinitions>\n");
        for u in &units {
            let _ = writeln!(x, r#"    <Unit name="{}"/>"#, esc(u));
        }
        x.push_str("  </UnitDefinitions>\n");
        x.push_str("  <LogCategories>\n");
        x.push_str(
            r#"    <Category name="logStatusError" description="calls that return fmi2Error"/>"#,
        );
        x.push('\n');
        x.push_str(r#"    <Category name="logStatusDiscard" description="calls that return fmi2Discard"/>"#);
        x.push('\n');
        x.push_str("  </LogCategories>\n");
        let _ = writeln!(
            x,
            r#"  <DefaultExperiment startTime="0" stopTime="{}" stepSize="{}"/>"#,
            real(cfg.n_ticks() as f64 * cfg.timing.ts),
            real(cfg.timing.ts)
        );
        x.push_str("  <ModelVariables>\n");
        for (vr, v) in vars.iter().enumerate() {
            let (causality, variability, initial) = match v.causality {
                Causality::Parameter => ("parameter", "fixed", Some("exact")),
                Causality::Input => {
                    ("input", if v.ty == Ty::Real { "continuous" } else { "discrete" }, None)
                }
                Causality::ContinuousOutput => ("output", "continuous", Some("calculated")),
                Causality::DiscreteOutput => ("output", "discrete", Some("calculated")),
            };
            let _ = write!(
                x,
                r#"    <ScalarVariable name="{}" valueReference="{vr}" description="{}" causality="{causality}" variability="{variability}""#,
                esc(&v.name),
                esc(&v.description)
            );
            if let Some(i) = initial {
                let _ = write!(x, r#" initial="{i}""#);
            }
            x.push_str(">\n      <");
            x.push_str(match v.ty {
                Ty::Real => "Real",
                Ty::Integer => "Integer",
                Ty::Boolean => "Boolean",
            });
            if let Some(u) = v.unit {
                let _ = write!(x, r#" unit="{}""#, esc(u));
            }
            if let Some(m) = v.min {
                let _ = write!(x, r#" min="{}""#, bound(v.ty, m));
            }
            if let Some(m) = v.max {
                let _ = write!(x, r#" max="{}""#, bound(v.ty, m));
            }
            match v.start {
                Some(Value::Real(s)) => {
                    let _ = write!(x, r#" start="{}""#, real(s));
                }
                Some(Value::Integer(s)) => {
                    let _ = write!(x, r#" start="{s}""#);
                }
                Some(Value::Boolean(s)) => {
                    let _ = write!(x, r#" start="{s}""#);
                }
                None => {}
            }
            x.push_str("/>\n    </ScalarVariable>\n");
        }
        x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
        // Outputs change only inside fmi2DoStep: no direct feedthrough from the inputs.
        let outputs: Vec<usize> = vars
            .iter()
            .enumerate()
            .filter(|(_, v)| matches!(v.role, Role::Output(_)))
            .map(|(i, _)| i + 1)
            .collect();
        for i in &outputs {
            let _ = writeln!(x, r#"      <Unknown index="{i}" dependencies=""/>"#);
        }
        x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
        for i in &outputs {
            let _ = writeln!(x, r#"      <Unknown index="{i}" dependencies=""/>"#);
        }
        x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
        x
    }
}

/// An output variable.
fn out(
    name: &str,
    ty: Ty,
    causality: Causality,
    unit: Option<&'static str>,
    output: Output,
    description: &str,
) -> Variable {
    Variable {
        name: name.into(),
        ty,
        causality,
        unit,
        description: description.into(),
        start: None,
        min: None,
        max: None,
        role: Role::Output(output),
    }
}

/// The outputs both parts end with: s, Ê, saturated, fault (of the last sample).
fn telemetry(v: &mut Vec<Variable>, saturated: &str) {
    let d = Causality::DiscreteOutput;
    v.push(out(
        "s",
        Ty::Real,
        d,
        Some("rad/s"),
        Output::S,
        "sliding variable s of eq. 38 at the last sample (NaN if the controller has none)",
    ));
    v.push(out("e_hat", Ty::Real, d, Some("A"), Output::EHat,
        "adaptive switching gain E_hat of eq. 35 after the last sample (NaN if the controller has none)"));
    v.push(out("saturated", Ty::Boolean, d, None, Output::Saturated, saturated));
    v.push(out("fault", Ty::Integer, d, None, Output::Fault, FAULT_BITS));
}

/// The `fault` output's description.
const FAULT_BITS: &str =
    "fault bits of the last sample: 1 non-finite input, 2 input beyond its bounds, \
     4 non-finite controller state, 256 following error, 512 overspeed, 1024 stale measurement \
     (the last three from the drive's supervisor, closed-loop only)";

/// The controller's numeric and Boolean settings as parameters (structured names, the key
/// path inside the controller's table); `name` and the `kind` tags are structure, not
/// parameters.
fn params(table: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Variable>) {
    let Some(t) = table.as_table() else { return };
    for (key, value) in t {
        if path.is_empty() && key == "name" {
            continue;
        }
        path.push(key.clone());
        let name = path.join(".");
        let (unit, what, min, max) = meta(&name);
        let start = match value {
            toml::Value::Float(f) => Some(Value::Real(*f)),
            toml::Value::Integer(i) => i32::try_from(*i).ok().map(Value::Integer),
            toml::Value::Boolean(b) => Some(Value::Boolean(*b)),
            toml::Value::Table(_) => {
                params(value, path, out);
                None
            }
            _ => None,
        };
        if let Some(start) = start {
            let ty = match start {
                Value::Real(_) => Ty::Real,
                Value::Integer(_) => Ty::Integer,
                Value::Boolean(_) => Ty::Boolean,
            };
            out.push(Variable {
                name: name.clone(),
                ty,
                causality: Causality::Parameter,
                unit: if ty == Ty::Real { unit } else { None },
                description: format!(
                    "{what} (controller key {name}; checked at fmi2ExitInitializationMode)"
                ),
                start: Some(start),
                min: if ty == Ty::Real { min } else { None },
                max: if ty == Ty::Real { max } else { None },
                role: Role::Param(path.clone()),
            });
        }
        path.pop();
    }
}

/// Unit, description, min and max of a controller key (the controllers' documented ranges;
/// the full validation is the controller's own, at initialisation).
fn meta(path: &str) -> (Option<&'static str>, &'static str, Option<f64>, Option<f64>) {
    let pos = Some(0.0);
    match path {
        "c" => (Some("1/s"), "surface slope C of eq. 38", pos, None),
        "k" => (Some("A.s/rad"), "gain K of the K*s term (eqs. 41, 42)", pos, None),
        "model.j" => (Some("kg.m2"), "nominal inertia J_hat (eq. 39)", pos, None),
        "model.b" => (Some("N.m.s/rad"), "nominal viscous damping B_hat (eq. 39)", pos, None),
        "model.kt" => (Some("N.m/A"), "nominal torque constant Kt_hat (eq. 8)", pos, None),
        "model.tl" => (Some("N.m"), "nominal known load torque TL_hat", None, None),
        "switching.q" => (Some("A"), "switching current Q (eqs. 40, 41)", pos, None),
        "switching.phi" => (Some("rad/s"), "boundary-layer half-width phi (eq. 28)", pos, None),
        "switching.alpha" => {
            (Some("1"), "power-rate exponent alpha (eq. 29), inside (0, 1)", pos, Some(1.0))
        }
        "switching.gamma" => {
            (Some("rad/(A2.s2)"), "adaptation gain gamma of eq. 35 (larger is slower)", pos, None)
        }
        "switching.e_hat0" => (Some("A"), "initial adaptive gain E_hat(0) (eq. 35)", pos, None),
        "switching.dead_zone" => (Some("rad/s"), "no adaptation while |s| < dead_zone", pos, None),
        "switching.leakage" => (Some("1/s"), "leakage rate sigma of the adaptation", pos, None),
        "switching.e_hat_min" => (Some("A"), "lower projection bound of E_hat", pos, None),
        "switching.e_hat_max" => (Some("A"), "upper projection bound of E_hat", pos, None),
        "switching.freeze_on_saturation" => {
            (None, "hold E_hat while the output is clipped", None, None)
        }
        "limit.max" => (Some("A"), "output current limit |i_q*| <= max (INF: none)", pos, None),
        "bounds.angle" => (Some("rad"), "largest accepted |theta|, |theta_d|", pos, None),
        "bounds.speed" => (Some("rad/s"), "largest accepted |omega|, |omega_d|", pos, None),
        "bounds.accel" => (Some("rad/s2"), "largest accepted |alpha_d|", pos, None),
        "bounds.current" => (Some("A"), "largest accepted |i_d|, |i_q|", pos, None),
        "kp_pos" => (Some("1/s"), "position gain K_p_theta", pos, None),
        "kp_speed" => (Some("A.s/rad"), "speed-loop proportional gain K_p_omega", pos, None),
        "ki_speed" => (Some("A/rad"), "speed-loop integral gain K_i_omega", pos, None),
        "speed_limit" => (Some("rad/s"), "limit on |omega*| (INF: none)", pos, None),
        "speed_feedforward" => (None, "add the reference speed to omega*", None, None),
        "anti_windup" => (None, "conditional-integration anti-windup", None, None),
        "kp" => (Some("A/rad"), "proportional gain K_P", pos, None),
        "ki" => (Some("A/(rad.s)"), "integral gain K_I", pos, None),
        "kd" => (Some("A.s/rad"), "derivative gain K_D", pos, None),
        "tf" => (Some("s"), "derivative filter time constant T_f", pos, None),
        "k1" => (Some("A.s0.5/rad0.5"), "super-twisting gain k1 of k1*|s|^0.5*sgn(s)", pos, None),
        "k2" => (Some("A/s"), "super-twisting gain k2 of the integral term", pos, None),
        _ => (None, "controller setting", None, None),
    }
}

/// XML attribute escaping.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\n' | '\r' | '\t' => o.push(' '),
            c if (c as u32) < 0x20 => {}
            c => o.push(c),
        }
    }
    o
}

/// An xs:double: shortest round-trip digits, `INF`/`-INF` for infinities.
fn real(v: f64) -> String {
    if v == f64::INFINITY {
        "INF".into()
    } else if v == f64::NEG_INFINITY {
        "-INF".into()
    } else {
        format!("{v:?}")
    }
}

/// A min/max attribute of type `ty`.
fn bound(ty: Ty, v: f64) -> String {
    match ty {
        Ty::Integer => format!("{}", v as i64),
        _ => real(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig3() -> SimConfig {
        toml::from_str(include_str!("../../../scenarios/fig3.toml")).unwrap()
    }

    #[test]
    fn the_resource_round_trips_and_the_guid_follows_the_content() {
        let fmu = Fmu::new(fig3(), "adaptive", Part::Controller).unwrap();
        assert_eq!(Fmu::from_resource(&fmu.resource()).unwrap(), fmu);
        let other = Fmu::new(fig3(), "adaptive", Part::ClosedLoop).unwrap();
        assert_ne!(fmu.guid, other.guid);
        assert_eq!(Fmu::new(fig3(), "adaptive", Part::Controller).unwrap().guid, fmu.guid);
        assert_eq!(fmu.guid.len(), 38);
        assert_eq!(fmu.model_identifier(), "pmsm_fig3_adaptive_controller");
    }

    #[test]
    fn the_adaptive_controller_exposes_its_gains_and_nominal_model_with_units() {
        let fmu = Fmu::new(fig3(), "adaptive", Part::Controller).unwrap();
        let vars = fmu.variables();
        let get = |n: &str| vars.iter().find(|v| v.name == n).unwrap_or_else(|| panic!("{n}"));
        assert_eq!(get("c").start, Some(Value::Real(100.0)));
        assert_eq!(get("k").start, Some(Value::Real(5.0)));
        assert_eq!(get("switching.gamma").start, Some(Value::Real(2000.0)));
        assert_eq!(get("model.j").unit, Some("kg.m2"));
        assert_eq!(get("model.kt").start, Some(Value::Real(0.6732)));
        assert!(vars
            .iter()
            .all(|v| v.name != "name" && v.name != "kind" && v.name != "switching.kind"));
        assert!(Fmu::new(fig3(), "nope", Part::Controller).unwrap_err().contains("adaptive"));
        let xml = fmu.model_description();
        assert!(xml.contains(r#"name="switching.gamma""#), "{xml}");
        assert!(xml.contains(r#"<Unit name="kg.m2"/>"#));
    }
}
