//! Parsing, resolution and serialization of scenes (fast: nothing is run).

use super::*;
use crate::membrane::incompressibility::NullMode;

/// A minimal valid scene (also the base of the override tests, `scene::overrides`).
pub(super) const BASE: &str = r#"
[shape]
kind = "biconcave"
axis = "y"
level = 1
[model]
kind = "capsule"
[flow]
kind = "shear"
rate = 0.1
[time]
end = 1.0
"#;

/// A scene with every key given (every section, both layer sections, all numerics).
const FULL: &str = r#"
[shape]
kind = "spheroid"
aspect = 2.0
axis = "x"
level = 2
[model]
kind = "capsule-capsule"
reference = "quasi-sphere-c0"
reference_symmetry = "free"
sliding = false
area_relaxation = 0.5
friction = 100.0
[model.bilayer]
law = "neo-hookean"
shear_modulus = 0.5
bending = 1e-2
spontaneous_curvature = -1.5
area_modulus = 10.0
[model.cytoskeleton]
law = "skalak"
shear_modulus = 2.0
dilatation = 3.0
[flow]
kind = "planar-extension"
rate = -0.25
viscosity_ratio = 5.0
axis = "y"
[time]
end = 10.0
initial_step = 1e-4
max_step = 0.5
min_step = 1e-8
tolerance = 1e-5
cfl = 0.5
max_volume_drift = 0.01
max_area_drift = 0.02
max_steps = 1000
scheme = "linearly-implicit"
jacobian_every = 2
[output]
every = 0.5
snapshots = [0.0, 2.5, 10.0]
refine = 2
[numerics]
membrane_quadrature_degree = 7
membrane_irregular_depth = 4
measures_quadrature_degree = 9
measures_irregular_depth = 6
stokes_far_degree = 6
stokes_near_degree = 7
stokes_near_splits = 3
stokes_near_factor = 2.5
stokes_singular_depth = 5
stokes_singular_degree = 8
stokes_duffy_order = 7
solve = "gmres"
stokes_tolerance = 1e-9
stokes_max_iterations = 500
tension_tolerance = 1e-11
tension_max_iterations = 2000
stokes_volume_deflation = true
"#;

/// `text` with the key `path` (dotted) set to `value`, through `toml::Table` as the
/// pipeline's study overrides.
fn set(text: &str, path: &str, value: toml::Value) -> String {
    let mut doc: toml::Table = text.parse().unwrap();
    let mut keys: Vec<&str> = path.split('.').collect();
    let last = keys.pop().unwrap();
    let mut table = &mut doc;
    for k in keys {
        table = table
            .entry(k)
            .or_insert(toml::Value::Table(Default::default()))
            .as_table_mut()
            .unwrap();
    }
    table.insert(last.into(), value);
    toml::to_string(&doc).unwrap()
}

fn resolved(text: &str) -> Resolved {
    Scene::from_toml(text)
        .and_then(|s| s.resolve())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn error(text: &str) -> String {
    match Scene::from_toml(text).and_then(|s| s.resolve()) {
        Ok(_) => panic!("scene accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn double_layer() -> String {
    set(
        BASE,
        "model.kind",
        toml::Value::String("capsule-capsule".into()),
    )
}

/// Every enum key: an unknown string is refused naming the key path, the value, the line
/// and the allowed values.
#[test]
fn every_enum_key_rejects_an_unknown_value_naming_the_key() {
    let double = double_layer();
    let vesicle = set(BASE, "model.kind", toml::Value::String("vesicle".into()));
    let cases: [(&str, &str, &str); 13] = [
        (BASE, "shape.kind", "`sphere`, `spheroid`, `biconcave`"),
        (BASE, "shape.axis", "`x`, `y`, `z`"),
        (
            BASE,
            "model.kind",
            "`vesicle`, `capsule`, `vesicle-capsule`, `capsule-capsule`",
        ),
        (
            BASE,
            "model.reference",
            "`initial`, `sphere`, `quasi-sphere`, `quasi-sphere-c0`",
        ),
        (
            BASE,
            "model.reference_symmetry",
            "`axisymmetric`, `free`, `prolate-x`, `prolate-y`, `prolate-z`",
        ),
        (
            &vesicle,
            "model.vesicle_mesh",
            "`regularised`, `normal`, `material`",
        ),
        (BASE, "model.law", "`skalak` or `neo-hookean`"),
        (&double, "model.bilayer.law", "`skalak` or `neo-hookean`"),
        (
            &double,
            "model.cytoskeleton.law",
            "`skalak` or `neo-hookean`",
        ),
        (
            BASE,
            "flow.kind",
            "`shear`, `planar-extension`, `axisymmetric-extension`, `none`",
        ),
        (BASE, "flow.axis", "`x`, `y`, `z`"),
        (
            BASE,
            "time.scheme",
            "`explicit`, `linearly-implicit`, `ros34pw2`",
        ),
        (BASE, "numerics.solve", "`lu` or `gmres`"),
    ];
    for (base, key, allowed) in cases {
        let e = error(&set(base, key, toml::Value::String("bogus".into())));
        assert!(
            e.contains(&format!("scene key {key}:"))
                && e.contains("unknown variant `bogus`")
                && e.contains(allowed)
                && e.contains("line "),
            "{key}: {e}"
        );
    }
    // A value of the wrong type is named the same way.
    let e = error(&set(BASE, "shape.axis", toml::Value::Integer(2)));
    assert!(
        e.contains("scene key shape.axis:") && e.contains("wanted string"),
        "{e}"
    );
}

/// A third law name was refused before the typed scene too (as out of range); it still is,
/// in every layer section.
#[test]
fn a_third_law_name_is_rejected() {
    let mooney = toml::Value::String("mooney".into());
    for (base, key) in [
        (BASE.to_string(), "model.law"),
        (double_layer(), "model.bilayer.law"),
        (double_layer(), "model.cytoskeleton.law"),
    ] {
        let e = error(&set(&base, key, mooney.clone()));
        assert!(
            e.contains(key) && e.contains("mooney") && e.contains("`skalak` or `neo-hookean`"),
            "{e}"
        );
    }
    // The two known names resolve to their laws.
    let r = resolved(&set(
        BASE,
        "model.law",
        toml::Value::String("neo-hookean".into()),
    ));
    assert!(matches!(
        r.model.bilayer.law,
        Some(HyperelasticLaw::NeoHookean { .. })
    ));
}

/// Every `[numerics]` key refuses NaN, negative and too large values (and 0 where the
/// range is open or starts at 1), naming the key, the value and the range.
#[test]
fn every_numerics_key_rejects_nan_negative_and_out_of_range_values() {
    let gmres = set(BASE, "numerics.solve", toml::Value::String("gmres".into()));
    let ints: [(&str, i64, i64); 11] = [
        ("membrane_quadrature_degree", 1, 40),
        ("membrane_irregular_depth", 0, 16),
        ("measures_quadrature_degree", 1, 40),
        ("measures_irregular_depth", 0, 16),
        ("stokes_far_degree", 1, 40),
        ("stokes_near_degree", 1, 40),
        ("stokes_near_splits", 0, 5),
        ("stokes_singular_depth", 0, 12),
        ("stokes_singular_degree", 1, 40),
        ("stokes_duffy_order", 1, 20),
        ("tension_max_iterations", 1, 1_000_000),
    ];
    let ints = ints.iter().map(|&(k, lo, hi)| (BASE, k, lo, hi)).chain([(
        gmres.as_str(),
        "stokes_max_iterations",
        1,
        1_000_000,
    )]);
    for (base, k, lo, hi) in ints {
        let key = format!("numerics.{k}");
        resolved(&set(base, &key, toml::Value::Integer(lo)));
        resolved(&set(base, &key, toml::Value::Integer(hi)));
        for bad in [lo - 1, -1, hi + 1] {
            let e = error(&set(base, &key, toml::Value::Integer(bad)));
            assert!(
                e.contains(&key)
                    && e.contains(&bad.to_string())
                    && e.contains(&format!("allowed {lo}..={hi}")),
                "{e}"
            );
        }
        // An integer key given a float (NaN) is a type error naming the key.
        let e = error(&set(base, &key, toml::Value::Float(f64::NAN)));
        assert!(
            e.contains(&format!("scene key {key}:")) && e.contains("invalid type"),
            "{e}"
        );
    }
    let floats = [
        (BASE, "stokes_near_factor", 100.0),
        (BASE, "tension_tolerance", 0.1),
        (gmres.as_str(), "stokes_tolerance", 0.1),
    ];
    for (base, k, hi) in floats {
        let key = format!("numerics.{k}");
        resolved(&set(base, &key, toml::Value::Float(hi)));
        for bad in [f64::NAN, -1.0, 0.0, 10.0 * hi, f64::INFINITY] {
            let e = error(&set(base, &key, toml::Value::Float(bad)));
            assert!(
                e.contains(&key)
                    && e.contains(&bad.to_string())
                    && e.contains(&format!("allowed 0 < value <= {hi}")),
                "{e}"
            );
        }
    }
    // The GMRES keys of the velocity solve apply to solve = "gmres" only: refused for a
    // vesicle (LU by default) and with an explicit LU, accepted for a capsule (GMRES).
    let vesicle = set(BASE, "model.kind", toml::Value::String("vesicle".into()));
    let capsule_lu = set(BASE, "numerics.solve", toml::Value::String("lu".into()));
    for (k, v) in [
        ("stokes_tolerance", toml::Value::Float(1e-8)),
        ("stokes_max_iterations", toml::Value::Integer(10)),
    ] {
        for text in [&vesicle, &capsule_lu] {
            let e = error(&set(text, &format!("numerics.{k}"), v.clone()));
            assert!(
                e.contains(&format!("numerics.{k}")) && e.contains("solve = \"gmres\" only"),
                "{e}"
            );
        }
        resolved(&set(BASE, &format!("numerics.{k}"), v));
    }
    // Unknown numerics keys are refused.
    let e = error(&set(
        BASE,
        "numerics.membrane_degree",
        toml::Value::Integer(6),
    ));
    assert!(
        e.contains("membrane_degree") && e.contains("unknown field"),
        "{e}"
    );
}

/// Without `[numerics]` (or with an empty one) the resolved numerics are the hard-coded
/// defaults of the parameter types, which are those the code used before the section
/// existed (the literals pin them), but for the two defaults of `PHYSICS_VERSION` 3: the
/// velocity solve by model and the volume deflation.
#[test]
fn numerics_defaults_are_the_hard_coded_defaults() {
    let r = resolved(BASE);
    let empty = resolved(&format!("{BASE}[numerics]\n"));
    assert_eq!(r, empty);
    let n = r.numerics;
    assert_eq!(n.membrane, MechanicsParams::default());
    assert_eq!(n.stokes.quadrature, StokesParams::default().quadrature);
    assert!(n.stokes.deflate_volume);
    assert_eq!(n.tension, TensionParams::default());
    assert_eq!(n.measures, QuadratureParams::default());
    assert_eq!(n.model().stokes, n.stokes);
    assert_eq!(
        n.membrane.quadrature,
        QuadratureParams {
            degree: 6,
            irregular_depth: 3
        }
    );
    assert_eq!(
        n.measures,
        QuadratureParams {
            degree: 8,
            irregular_depth: 8
        }
    );
    let q = n.stokes.quadrature;
    assert_eq!(
        (
            q.far_degree,
            q.near_degree,
            q.near_splits,
            q.near_factor,
            q.singular_depth,
            q.singular_degree,
            q.duffy_order
        ),
        (5, 5, 2, 2.0, 4, 6, 6)
    );
    // BASE is a capsule: GMRES; a vesicle and a vesicle-capsule: LU.
    assert_eq!(
        n.stokes.solve,
        SolveMethod::Gmres {
            rel_tol: 1e-10,
            restart: 100,
            max_iterations: 1000
        }
    );
    for (kind, solve) in [
        ("capsule", "gmres"),
        ("capsule-capsule", "gmres"),
        ("vesicle", "lu"),
        ("vesicle-capsule", "lu"),
    ] {
        let text = set(BASE, "model.kind", toml::Value::String(kind.into()));
        let given = resolved(&format!("{text}[numerics]\nsolve = \"{solve}\"\n"));
        assert_eq!(resolved(&text).numerics, given.numerics, "{kind}");
    }
    assert_eq!(
        n.tension.gmres,
        GmresParams {
            rel_tol: 1e-10,
            restart: 200,
            max_iterations: 4000
        }
    );
    // Every key given at its default value changes nothing.
    let explicit = r#"[numerics]
membrane_quadrature_degree = 6
membrane_irregular_depth = 3
measures_quadrature_degree = 8
measures_irregular_depth = 8
stokes_far_degree = 5
stokes_near_degree = 5
stokes_near_splits = 2
stokes_near_factor = 2.0
stokes_singular_depth = 4
stokes_singular_degree = 6
stokes_duffy_order = 6
solve = "gmres"
stokes_tolerance = 1e-10
stokes_max_iterations = 1000
stokes_volume_deflation = true
tension_tolerance = 1e-10
tension_max_iterations = 4000
"#;
    assert_eq!(resolved(&format!("{BASE}{explicit}")).numerics, n);
}

/// Each `[numerics]` key sets the parameter it documents, and nothing else.
#[test]
fn numerics_keys_map_to_their_parameters() {
    let n = resolved(FULL).numerics;
    let d = Numerics::default();
    let expected = Numerics {
        membrane: MechanicsParams {
            quadrature: QuadratureParams {
                degree: 7,
                irregular_depth: 4,
            },
        },
        measures: QuadratureParams {
            degree: 9,
            irregular_depth: 6,
        },
        stokes: StokesParams {
            quadrature: StokesQuadParams {
                far_degree: 6,
                near_degree: 7,
                near_splits: 3,
                near_factor: 2.5,
                singular_depth: 5,
                singular_degree: 8,
                duffy_order: 7,
                ..d.stokes.quadrature
            },
            solve: SolveMethod::Gmres {
                rel_tol: 1e-9,
                restart: 100,
                max_iterations: 500,
            },
            deflate_volume: true,
        },
        tension: TensionParams {
            gmres: GmresParams {
                rel_tol: 1e-11,
                restart: 200,
                max_iterations: 2000,
            },
            null_mode: NullMode::Detect,
            null_mode_tol: 1e-8,
        },
    };
    assert_eq!(n, expected);
    // solve = "gmres" alone takes the documented GMRES defaults.
    let g = resolved(&set(
        BASE,
        "numerics.solve",
        toml::Value::String("gmres".into()),
    ))
    .numerics;
    assert_eq!(
        g.stokes.solve,
        SolveMethod::Gmres {
            rel_tol: 1e-10,
            restart: 100,
            max_iterations: 1000
        }
    );
    assert_eq!(g.stokes.quadrature, d.stokes.quadrature);
}

/// The resolved numerics are part of the resolved scene and of its JSON (`summary.json`'s
/// `parameters`, the checkpoint's scene key).
#[test]
fn resolved_numerics_are_serialized_with_the_scene() {
    let r = resolved(FULL);
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["numerics"]["membrane"]["quadrature"]["degree"], 7);
    assert_eq!(v["numerics"]["stokes"]["solve"]["kind"], "gmres");
    assert_eq!(v["numerics"]["tension"]["gmres"]["rel_tol"], 1e-11);
    assert_eq!(v["numerics"]["measures"]["irregular_depth"], 6);
    let back: Numerics = serde_json::from_value(v["numerics"].clone()).unwrap();
    assert_eq!(back, r.numerics);
}

fn scene_files() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["scenes", "docs/runs"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// The scenes of `scenes/` and `docs/runs/` parse and resolve.
#[test]
fn shipped_scenes_parse_and_resolve() {
    let files = scene_files();
    assert!(files.len() >= 12, "{files:?}");
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let r = Scene::from_toml(&text)
            .and_then(|s| s.resolve())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let defaults = NumericsSection::default().resolve(r.model.kind).unwrap();
        assert_eq!(r.numerics, defaults, "{}", path.display());
    }
}

/// parse -> serialize -> parse gives an equal scene (keys not given stay out of the text),
/// through a string and through a `toml::Value`.
#[test]
fn scenes_round_trip_through_toml() {
    let mut texts: Vec<(String, String)> = scene_files()
        .into_iter()
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    texts.push(("BASE".into(), BASE.into()));
    texts.push(("FULL".into(), FULL.into()));
    for (name, text) in texts {
        let scene = Scene::from_toml(&text).unwrap();
        let out = scene.to_toml_string().unwrap();
        let back = Scene::from_toml(&out).unwrap_or_else(|e| panic!("{name}: {e}\n{out}"));
        assert_eq!(back, scene, "{name}:\n{out}");
        assert_eq!(back.resolve().unwrap(), scene.resolve().unwrap(), "{name}");
        let value = toml::Value::try_from(&scene).unwrap();
        assert_eq!(Scene::from_toml_value(value).unwrap(), scene, "{name}");
    }
    let out = Scene::from_toml(BASE).unwrap().to_toml_string().unwrap();
    for absent in ["aspect", "output", "numerics", "reference", "scheme"] {
        assert!(!out.contains(absent), "{absent} in\n{out}");
    }
    let full = Scene::from_toml(FULL).unwrap().to_toml_string().unwrap();
    assert!(
        full.contains("[numerics]") && full.contains("solve = \"gmres\""),
        "{full}"
    );
    // An override applied through toml::Value is read back with its key path on error.
    let mut value = toml::Value::try_from(Scene::from_toml(BASE).unwrap()).unwrap();
    value["flow"]
        .as_table_mut()
        .unwrap()
        .insert("kind".into(), toml::Value::String("couette".into()));
    let e = Scene::from_toml_value(value).unwrap_err().to_string();
    assert!(
        e.contains("scene key flow.kind") && e.contains("couette"),
        "{e}"
    );
}

/// The cache key of a quasi-sphere holds the membrane quadrature only when it is not the
/// default: the default key (and so the file name of every cache written before) is
/// unchanged, another quadrature is another file.
#[test]
fn cache_key_holds_a_non_default_membrane_quadrature() {
    use crate::model::QuasiSphereParams;
    let spec = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Y,
        level: 1,
    };
    let shape = spec.build().unwrap();
    let params = QuasiSphereParams::paper(0.0);
    let plain = cache::CacheKey::new(&spec, &shape.control, &params);
    let same = plain.clone().with_membrane(MechanicsParams::default());
    assert_eq!(same, plain);
    assert!(!serde_json::to_string(&plain).unwrap().contains("membrane"));
    let finer = MechanicsParams {
        quadrature: QuadratureParams {
            degree: 8,
            irregular_depth: 3,
        },
    };
    let other = plain.clone().with_membrane(finer);
    assert_eq!(other.membrane, Some(finer));
    assert_ne!(other.file_name(), plain.file_name());
    let back: cache::CacheKey =
        serde_json::from_str(&serde_json::to_string(&other).unwrap()).unwrap();
    assert_eq!(back, other);
}
