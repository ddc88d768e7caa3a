//! `pmsm_tune::problem::gain_value_mut` checked against the TOML schema itself, not against
//! its own mapping: for every controller of every built-in scenario, scenario file and
//! tuning spec, and for hand-built controllers of every law and `Switching` variant, a
//! distinctive value written through `gain_value_mut` must give exactly the controller that
//! writing the same value at the same key path of its TOML and deserialising gives. A
//! mapping arm pointing at the wrong field (`"j" => &mut m.b`) writes another field than the
//! text does, and the two controllers differ.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use pmsm_scenario::{builtin, builtins, format_path, key, parse_path, Kind, Seg};
use pmsm_sim::{ControllerConfig, ControllerLaw};
use pmsm_tune::problem::gain_value_mut;
use toml::Value;

/// Every numeric (float or integer) leaf of `v` with its key path below `prefix`.
fn numeric_leaves(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, bool)>) {
    match v {
        Value::Float(_) => out.push((prefix.clone(), false)),
        Value::Integer(_) => out.push((prefix.clone(), true)),
        Value::Table(t) => {
            for (k, x) in t {
                prefix.push(key(k));
                numeric_leaves(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                numeric_leaves(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// `v` with `x` written at `path` as a scenario text edit does: missing tables on the way
/// are created, an existing leaf is replaced. `None` if the path runs through a non-table
/// (or an array index that does not exist), or is empty.
fn toml_write(v: &Value, path: &[Seg], x: Value) -> Option<Value> {
    let mut out = v.clone();
    let (last, parents) = path.split_last()?;
    let mut at = &mut out;
    for s in parents {
        at = match (s, at) {
            (Seg::Key(k), Value::Table(t)) => {
                t.entry(k.clone()).or_insert_with(|| Value::Table(Default::default()))
            }
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    match (last, at) {
        (Seg::Key(k), Value::Table(t)) => {
            t.insert(k.clone(), x);
        }
        (Seg::Index(i), Value::Array(a)) => *a.get_mut(*i)? = x,
        _ => return None,
    }
    Some(out)
}

fn as_toml(c: &ControllerConfig) -> Value {
    Value::try_from(c).expect("a controller serialises to TOML")
}

/// The common gains: a float leaf with one of these last keys must have a typed field.
fn is_common_gain(path: &[Seg]) -> bool {
    let keys: Vec<&str> = path
        .iter()
        .filter_map(|s| match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        })
        .collect();
    match keys.as_slice() {
        ["model", _] | ["limit", "max"] => true,
        [.., last] => {
            ["c", "k", "q", "phi", "alpha", "gamma", "e_hat0", "e_hat_max"].contains(last)
                || last.starts_with("kp")
                || last.starts_with("ki")
                || last.starts_with("kd")
        }
        [] => false,
    }
}

/// What one path did on one controller.
#[derive(Default)]
struct Tally {
    /// Writes checked equal (typed and text).
    typed: usize,
    /// Numeric leaves of a controller for which `gain_value_mut` returned `None`.
    none_leaves: BTreeSet<String>,
    /// Paths absent from a controller's TOML that both writes set (an optional field).
    absent_set: BTreeSet<String>,
}

/// Checks `path` on `cfg` with the value `x`; `leaf` says whether the path is a numeric leaf
/// of `cfg`'s TOML (`int`: an integer one).
fn check_path(
    what: &str,
    cfg: &ControllerConfig,
    path: &[Seg],
    leaf: Option<bool>,
    x: f64,
    tally: &mut Tally,
) {
    let label = format_path(path);
    let at = format!("{what} `{}` ({}), path `{label}`", cfg.name, cfg.law.kind());
    let original = as_toml(cfg);
    let mut typed = cfg.law.clone();
    let wrote = match gain_value_mut(&mut typed, path) {
        Some(slot) => {
            *slot = x;
            true
        }
        None => false,
    };
    let new_leaf =
        if leaf == Some(true) { Value::Integer(x.round() as i64) } else { Value::Float(x) };
    let text: Option<ControllerConfig> =
        toml_write(&original, path, new_leaf).and_then(|v| v.try_into().ok());
    if wrote {
        assert_ne!(leaf, Some(true), "{at}: an integer leaf has no f64 field");
        let text = text.unwrap_or_else(|| {
            panic!("{at}: gain_value_mut wrote a field, but the TOML write is rejected")
        });
        assert_ne!(text, *cfg, "{at}: the distinctive value {x} is not new");
        assert_eq!(typed, text.law, "{at}: the typed write is not the TOML write of {x}");
        tally.typed += 1;
        if leaf.is_none() {
            tally.absent_set.insert(format!("{label} ({})", cfg.law.kind()));
        }
        return;
    }
    assert_eq!(typed, cfg.law, "{at}: gain_value_mut returned None but changed the law");
    match leaf {
        Some(int) => {
            assert!(
                int || !is_common_gain(path),
                "{at}: a common float gain has no typed field (gain_value_mut returned None)"
            );
            assert!(text.is_some(), "{at}: the text path rejects its own leaf");
            tally.none_leaves.insert(format!("{label} ({})", cfg.law.kind()));
        }
        None => {
            // Not in the law's TOML: if the text accepts the write (an optional field the
            // law does not set), gain_value_mut must set it too.
            if let Some(t) = text {
                assert_eq!(
                    t, *cfg,
                    "{at}: the TOML write sets an absent field, gain_value_mut returned None"
                );
            }
        }
    }
}

/// Runs every check on a set of controllers: each controller's own numeric leaves, then
/// every path seen on any of them (and some that exist nowhere) on each of them.
fn check_all(controllers: &[(String, ControllerConfig)]) -> Tally {
    let mut tally = Tally::default();
    let mut union: Vec<Vec<Seg>> = Vec::new();
    let mut own: Vec<Vec<(Vec<Seg>, bool)>> = Vec::new();
    for (_, c) in controllers {
        let mut leaves = Vec::new();
        numeric_leaves(&as_toml(c), &mut Vec::new(), &mut leaves);
        assert!(!leaves.is_empty(), "`{}` has numeric leaves", c.name);
        for (p, _) in &leaves {
            if !union.contains(p) {
                union.push(p.clone());
            }
        }
        own.push(leaves);
    }
    // Paths that are nowhere a gain: unknown keys, a table, a leaf's child, indices, empty.
    for bad in ["nope", "model.nope", "switching.q.x", "limit", "model", "switching.kind", "name"] {
        union.push(parse_path(bad).unwrap());
    }
    union.push(vec![key("model"), Seg::Index(0)]);
    union.push(vec![Seg::Index(0)]);
    union.push(Vec::new());
    for ((what, c), leaves) in controllers.iter().zip(&own) {
        for (i, p) in union.iter().enumerate() {
            // Distinctive per path: no two paths write the same value.
            let x = 1.2345 * (i + 1) as f64;
            let leaf = leaves.iter().find(|(q, _)| q == p).map(|&(_, int)| int);
            check_path(what, c, p, leaf, x, &mut tally);
        }
    }
    tally
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The controllers of a scenario text, loaded and validated as `pmsm run` does.
fn scenario_controllers(name: &str, text: &str) -> Vec<ControllerConfig> {
    let loaded = pmsm_scenario::load(name, text, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
    loaded.config().controllers.clone()
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_scenario_controllers_gains_are_their_toml_keys() {
    let mut controllers = Vec::new();
    for b in builtins(Kind::Scenario) {
        for c in scenario_controllers(b.name, b.text) {
            controllers.push((format!("built-in {}", b.name), c));
        }
    }
    let files = toml_files(&repo().join("scenarios"));
    assert!(files.len() >= 7, "the scenario files are found: {files:?}");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let name = f.display().to_string();
        for c in scenario_controllers(&name, &text) {
            controllers.push((name.clone(), c));
        }
    }
    let kinds: BTreeSet<&str> = controllers.iter().map(|(_, c)| c.law.kind()).collect();
    assert!(kinds.len() >= 3, "several laws among the scenarios: {kinds:?}");
    let tally = check_all(&controllers);
    println!(
        "scenarios: {} controllers, {} typed writes checked; numeric leaves returning None: {:?}; \
         absent optional paths set by both: {:?}",
        controllers.len(),
        tally.typed,
        tally.none_leaves,
        tally.absent_set
    );
    assert!(tally.typed > 100, "{} typed writes", tally.typed);
}

/// The tuning specs' controllers (in their base scenarios): every gain they tune has a
/// typed field, which is what lets `Problem::candidate` skip the TOML text.
#[test]
fn every_tuning_specs_gains_have_typed_fields_equal_to_the_text() {
    let mut specs: Vec<(String, String)> =
        builtins(Kind::Tune).map(|b| (b.name.to_string(), b.text.to_string())).collect();
    for f in toml_files(&repo().join("scenarios/tune")) {
        specs.push((f.display().to_string(), std::fs::read_to_string(&f).unwrap()));
    }
    assert!(specs.len() >= 2, "{} specs", specs.len());
    for (name, text) in specs {
        let spec: toml::Table = toml::from_str(&text).unwrap();
        let base = spec["scenario"].as_str().unwrap();
        let b = builtin(Kind::Scenario, base).unwrap();
        let controllers = scenario_controllers(b.name, b.text);
        let gains = spec["gains"].as_array().unwrap();
        assert!(!gains.is_empty(), "{name}: gains");
        for (i, g) in gains.iter().enumerate() {
            let path = parse_path(g["path"].as_str().unwrap()).unwrap();
            let [Seg::Key(k), Seg::Index(j), rest @ ..] = path.as_slice() else {
                panic!("{name}: gain path {path:?} is not under controllers[i]")
            };
            assert_eq!(k, "controllers");
            let c = &controllers[*j];
            let mut leaves = Vec::new();
            numeric_leaves(&as_toml(c), &mut Vec::new(), &mut leaves);
            let leaf = leaves.iter().find(|(q, _)| q == rest).map(|&(_, int)| int);
            assert!(
                gain_value_mut(&mut c.law.clone(), rest).is_some(),
                "{name}: gain `{}` has no typed field",
                format_path(&path)
            );
            let mut tally = Tally::default();
            check_path(&name, c, rest, leaf, 1.2345 * (i + 1) as f64, &mut tally);
            assert_eq!(tally.typed, 1, "{name}: `{}` checked", format_path(&path));
        }
    }
}

/// Hand-built controllers: every law, every `Switching` variant, the adaptive law with and
/// without its optional fields, the cascade and the PID with and without feed-forward.
#[test]
fn every_law_and_switching_variant_maps_its_toml_keys() {
    const MODEL: &str = "model = { j = 1.1e-3, b = 2.2e-4, kt = 0.7, tl = 0.3 }\n\
                         limit = { max = 9.5 }\n\
                         bounds = { angle = 11.0, speed = 22.0, accel = 33.0, current = 44.0 }\n";
    const FF: &str = "accel_feedforward = { j = 1.3e-3, kt = 0.66 }\n";
    let mut texts = Vec::new();
    for sw in [
        "{ kind = \"sign\", q = 3.1 }",
        "{ kind = \"saturation\", q = 3.2, phi = 0.01 }",
        "{ kind = \"power_rate\", q = 3.3, alpha = 0.5 }",
        "{ kind = \"implicit\", q = 3.4 }",
        "{ kind = \"adaptive\", gamma = 2000.0 }",
        "{ kind = \"adaptive\", gamma = 2100.0, e_hat0 = 0.2, dead_zone = 1e-4, leakage = 0.01, \
         e_hat_min = 0.1, e_hat_max = 11.1, freeze_on_saturation = true }",
        "{ kind = \"adaptive\", gamma = 2200.0, e_hat_max = 7.0 }",
    ] {
        texts.push(format!(
            "kind = \"sliding_mode\"\nc = 100.0\nk = 5.0\nswitching = {sw}\n{MODEL}"
        ));
    }
    texts.push(format!("kind = \"super_twisting\"\nc = 50.0\nk1 = 4.0\nk2 = 40.0\n{MODEL}"));
    let cascade = "kind = \"cascade\"\nkp_pos = 10.0\nkp_speed = 5.0\nki_speed = 50.0\n\
                   speed_feedforward = true\nspeed_limit = 200.0\nanti_windup = true\n\
                   deadband = 1e-4\nlimit = { max = 9.5 }\n\
                   bounds = { angle = 11.0, speed = 22.0, accel = 33.0, current = 44.0 }\n";
    texts.push(cascade.to_string());
    texts.push(format!("{cascade}{FF}"));
    let pid = "kind = \"pid\"\nkp = 200.0\nki = 10.0\nkd = 10.0\ntf = 1e-3\ndeadband = 2e-4\n\
               limit = { max = 9.5 }\n\
               bounds = { angle = 11.0, speed = 22.0, accel = 33.0, current = 44.0 }\n";
    texts.push(pid.to_string());
    texts.push(format!("{pid}{FF}"));
    let mut controllers = Vec::new();
    for (i, t) in texts.iter().enumerate() {
        let c: ControllerConfig = toml::from_str(&format!("name = \"hand {i}\"\n{t}"))
            .unwrap_or_else(|e| panic!("hand-built {i}: {e}\n{t}"));
        controllers.push(("hand-built".to_string(), c));
    }
    // Every law and every switching variant is here (the match fails to compile when a law
    // is added; the count when a variant is).
    let mut laws = BTreeSet::new();
    let mut variants = std::collections::HashSet::new();
    for (_, c) in &controllers {
        laws.insert(match &c.law {
            ControllerLaw::SlidingMode(m) => {
                variants.insert(std::mem::discriminant(&m.switching));
                "sliding_mode"
            }
            ControllerLaw::SuperTwisting(_) => "super_twisting",
            ControllerLaw::Cascade(_) => "cascade",
            ControllerLaw::Pid(_) => "pid",
        });
    }
    assert_eq!(laws.len(), 4, "{laws:?}");
    assert_eq!(variants.len(), 5, "sign, saturation, power_rate, adaptive, implicit");
    let tally = check_all(&controllers);
    println!(
        "hand-built: {} controllers, {} typed writes checked; numeric leaves returning None: \
         {:?}; absent optional paths set by both: {:?}",
        controllers.len(),
        tally.typed,
        tally.none_leaves,
        tally.absent_set
    );
    // The absent optional fields of the adaptive law are set by both writes (checked equal
    // in check_path); the absent feed-forward table is rejected by the text (its `j` and
    // `kt` are both required) and by gain_value_mut.
    let bare = &controllers[4].1;
    for f in ["dead_zone", "leakage", "e_hat_min", "e_hat_max"] {
        let mut law = bare.law.clone();
        *gain_value_mut(&mut law, &[key("switching"), key(f)]).expect(f) = 4.5;
        let text: ControllerConfig =
            toml_write(&as_toml(bare), &[key("switching"), key(f)], Value::Float(4.5))
                .unwrap()
                .try_into()
                .unwrap();
        assert_eq!(law, text.law, "{f} unset, then set");
        assert_ne!(law, bare.law, "{f} was unset");
    }
    for c in [&controllers[8].1, &controllers[10].1] {
        let mut law = c.law.clone();
        assert!(gain_value_mut(&mut law, &[key("accel_feedforward"), key("kt")]).is_none());
        assert_eq!(law, c.law);
    }
}
