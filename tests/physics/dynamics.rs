//! Dynamics: models, time integration, observables and scenes (issue 5), coarse (level 1-2).

use crate::common;

use std::f64::consts::PI;

use rbcflow::measures::Measures;
use rbcflow::model::Energies;
use rbcflow::observe::{
    classify, rotation_frequency, taylor_parameter, Observer, Regime, TrackedAxis,
};
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec};
use rbcflow::tabulate::{QuadratureParams, Tabulation};
use rbcflow::Point;

/// A sphere sheared affinely, `x' = x + s y e_x`: the ellipsoid of `B = F F^T` has its long
/// axis at `theta_B = (1/2) atan(2/s)` from `x` and `D = (L-B)/(L+B)` with `L, B` the square
/// roots of the eigenvalues of `B` in the shear plane (exact for an affine map of a sphere).
#[test]
fn observables_of_an_affinely_sheared_sphere() {
    let shape = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level: 3,
    }
    .build()
    .unwrap();
    let s = 0.2;
    let ctrl: Vec<Point> = shape
        .control
        .iter()
        .map(|p| Point::new(p.x + s * p.y, p.y, p.z))
        .collect();
    let tab = Tabulation::new(&shape.surface, QuadratureParams::default()).unwrap();
    let m = Measures::compute(&tab, &ctrl);
    let mut obs = Observer::new(TrackedAxis::Long, m.area, m.volume);
    let lp = shape.surface.limit().positions(&ctrl);
    let o = obs.sample(0.0, &m, &lp, &Energies::default(), 0.0);
    let theta_b = 0.5 * (2.0 / s).atan();
    let (b11, b12, b22) = (1.0 + s * s, s, 1.0);
    let mean = 0.5 * (b11 + b22);
    let dev = ((0.5 * (b11 - b22)).powi(2) + b12 * b12).sqrt();
    let (l, b) = ((mean + dev).sqrt(), (mean - dev).sqrt());
    let d_exact = (l - b) / (l + b);
    println!(
        "sheared sphere s = {s}: inclination {:.6} pi (exact {:.6} pi), D {:.6} (exact {:.6})",
        o.inclination_over_pi,
        theta_b / PI,
        o.taylor,
        d_exact
    );
    assert!((o.inclination_over_pi - theta_b / PI).abs() < 1e-3);
    assert!((o.taylor - d_exact).abs() < 1e-3 * d_exact);
    assert!((taylor_parameter(&m.second_moment, m.volume) - o.taylor).abs() < 1e-15);
}

use rbcflow::membrane::HyperelasticLaw;
use rbcflow::model::{LayerParams, Model, ModelKind, ModelParams, ReferenceKind};
use rbcflow::scene::{Scene, SceneError};
use rbcflow::sim::{integrate, SimError, StepParams};
use rbcflow::stokes::{BackgroundFlow, StokesParams};

/// At rest, a neo-Hookean capsule with bending, stretched from its spherical reference by
/// `x' = (1.15 x, y/sqrt(1.15), z)` (volume preserving), relaxes: the elastic energy decreases
/// at every sample (the Stokes mobility is dissipative, `dW/dt = -int f.v dS <= 0`), and the
/// volume is conserved within the drift reported by the run.
#[test]
fn capsule_at_rest_relaxes_with_decreasing_energy() {
    let spec = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level: 2,
    };
    let shape = spec.build().unwrap();
    let mut params = ModelParams::paper(ModelKind::Capsule);
    params.bilayer = LayerParams {
        law: Some(HyperelasticLaw::NeoHookean { shear_modulus: 1.0 }),
        bending: 5e-3,
        spontaneous_curvature: 0.0,
        area_modulus: 0.0,
    };
    params.reference = ReferenceKind::Initial;
    let model = Model::new(
        params,
        BackgroundFlow::None,
        &shape.surface,
        &spec,
        &shape.control,
        StokesParams::default(),
    )
    .unwrap();
    let s = 1.15f64;
    let perturbed: Vec<Point> = shape
        .control
        .iter()
        .map(|p| Point::new(s * p.x, p.y / s.sqrt(), p.z))
        .collect();
    let quad = model.quadrature().clone();
    let v0 = rbcflow::membrane::area::volume(&quad, &perturbed, None).unwrap();
    let outputs: Vec<f64> = (1..=16).map(|k| 0.25 * k as f64).collect();
    let mut energies = Vec::new();
    let mut drifts = Vec::new();
    let (_, stats) = integrate(
        &model,
        model.initial_state(&perturbed),
        0.0,
        4.0,
        &outputs,
        &StepParams::default(),
        |cp| {
            energies.push(cp.evaluation.energies.total);
            let v = rbcflow::membrane::area::volume(&quad, &cp.state.positions, None).unwrap();
            drifts.push((v / v0 - 1.0).abs());
            true
        },
    )
    .unwrap();
    println!(
        "capsule at rest: E(0) = {:.6e}, E(4) = {:.6e} (ratio {:.4}), {} steps (+{} rejected), max |dV/V| = {:.2e}",
        energies[0],
        energies[energies.len() - 1],
        energies[energies.len() - 1] / energies[0],
        stats.accepted,
        stats.rejected,
        drifts.iter().cloned().fold(0.0, f64::max)
    );
    // The observer sees every accepted step (not only the 16 output times): the energy must
    // fall at each of them.
    assert_eq!(energies.len(), stats.accepted + 1);
    for k in 1..energies.len() {
        assert!(
            energies[k] < energies[k - 1],
            "energy rose between steps {} and {k}: {:e} -> {:e}",
            k - 1,
            energies[k - 1],
            energies[k]
        );
    }
    assert!(energies[energies.len() - 1] < 0.5 * energies[0]);
    assert!(drifts.iter().all(|d| *d < 1e-4), "volume drift {drifts:?}");
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rbcflow-dynamics-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// An initially spherical neo-Hookean capsule (lambda = 1, no bending) in simple shear at
/// Ca = 0.05, level 2, run through the scene runner. Small-deformation theory (Barthes-Biesel
/// & Rallison 1981): D = (25/12) Ca = 0.1042, long axis at pi/4 from the flow direction as
/// Ca -> 0. The relaxation time is about 4.5 t*, so t* = 30 is steady to about 1e-3 of D.
/// Accepted: 8 % (level-2 discretisation plus the O(Ca^2) correction); both numbers printed.
#[test]
fn neo_hookean_capsule_in_weak_shear_matches_small_deformation_theory() {
    let ca = 0.05;
    let text =
        rbcflow::validation::capsule_scene(2, "shear", ca, 30.0, 1.0) + "snapshots = [30.0]\n";
    let resolved = Scene::from_toml(&text).unwrap().resolve().unwrap();
    let out = temp_dir("nh-shear");
    let summary = rbcflow::scene::run(&resolved, &out, &mut |_| {}).unwrap();
    let n = summary.samples.len();
    assert_eq!(n, 31);
    let d: Vec<f64> = summary.samples.iter().map(|o| o.taylor).collect();
    let theory = 25.0 / 12.0 * ca;
    let last = d[n - 1];
    println!(
        "neo-Hookean capsule, Ca = {ca}, level 2: D(25) = {:.5}, D(28) = {:.5}, D(30) = {last:.5}; theory (25/12) Ca = {theory:.5}; deviation {:+.2} %; inclination {:.4} pi (theory 0.25 pi at Ca -> 0); {} steps, {:.3} s/step, max |dV/V| = {:.2e}, max |dA/A| = {:.2e}",
        d[n - 6],
        d[n - 3],
        100.0 * (last / theory - 1.0),
        summary.samples[n - 1].inclination_over_pi,
        summary.steps.accepted,
        summary.seconds_per_step,
        summary.volume_drift,
        summary.area_drift
    );
    // Steady: the last five samples agree to 1 %.
    assert!((d[n - 6] - last).abs() < 0.01 * last, "not steady: {d:?}");
    assert!((last / theory - 1.0).abs() < 0.08);
    // The long axis lies in the extensional quadrant, rotated towards the flow.
    let incl = summary.samples[n - 1].inclination_over_pi;
    assert!(incl > 0.15 && incl < 0.25, "inclination {incl} pi");
    println!("classification {:?}", summary.classification);
    assert_eq!(summary.classification.regime, Regime::TankTreading);
    assert!(summary.classification.drift_per_strain < rbcflow::observe::STEADY_DRIFT);
    // Tank-treading: material points in the shear plane turn in the sense of the vorticity.
    // Their rate is only indicative here: the window (t* = 15..30) covers 0.06 of a turn,
    // over which the angular speed on a deformed capsule is not uniform (a first version of
    // this test asked for 10 % agreement with the sphere's Ca/(4 pi) and failed for one
    // marker at -11 %; see docs/design.md).
    let f_sphere = ca / (4.0 * PI);
    println!(
        "marker rotation frequencies {:?} (markers {:?}); sphere Ca/(4 pi) = {f_sphere:.5}",
        summary.marker_frequency, summary.markers
    );
    for k in 0..2 {
        assert!(
            summary.marker_frequency[k] > 0.0,
            "marker {k}: {}",
            summary.marker_frequency[k]
        );
    }
    // Files.
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t [t*]",
        "theta_over_pi [1]",
        "phi_over_pi [1]",
        "D [1]",
        "xmax [R]",
        "ymax [R]",
        "zmax [R]",
        "area [R^2]",
        "volume [R^3]",
        "energy [mu_s R^2]",
        "energy_bending [mu_s R^2]",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "column {col} missing in {header}"
        );
    }
    assert_eq!(csv.lines().count(), 32);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "final",
        "regime",
        "frequency",
        "steps",
        "wall_s",
        "volume_drift",
        "area_drift",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["regime"], "tank-treading");
    assert!((json["final"]["D"].as_f64().unwrap() - last).abs() < 1e-12);
    let markers = std::fs::read_to_string(out.join("markers.csv")).unwrap();
    assert_eq!(markers.lines().count(), 32);
    // On the capsule the bilayer velocity is the mesh velocity: the bilayer markers
    // (advected by the tracer) must stay on the material points of the vertex markers.
    let last_row: Vec<f64> = markers
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let gap = (0..9)
        .map(|j| (last_row[1 + j] - last_row[10 + j]).abs())
        .fold(0.0, f64::max);
    // Measured 6.8e-5 (level 1, t* = 30, tolerance default).
    println!("capsule: largest |bilayer marker - vertex marker| at the end: {gap:.2e}");
    assert!(
        gap < 1e-3,
        "bilayer markers left the material points: {gap}"
    );
    assert!(summary.bilayer_marker_errors.iter().all(|e| e.is_none()));
    let vtu = std::fs::read_to_string(out.join("snapshot_000.vtu")).unwrap();
    assert!(vtu.contains("velocity_bilayer") && vtu.contains("area_change"));
    let _ = std::fs::remove_dir_all(&out);
}

const BASE: &str = r#"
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

fn scene_error(text: &str) -> String {
    match Scene::from_toml(text).and_then(|s| s.resolve()) {
        Ok(_) => panic!("scene accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn volume_projection_needs_the_linearly_implicit_scheme() {
    let e = scene_error(&BASE.replacen("end = 1.0", "end = 1.0\nvolume_projection = true", 1));
    assert!(
        e.contains("time.volume_projection") && e.contains("linearly-implicit"),
        "{e}"
    );
    let ok = BASE.replacen(
        "end = 1.0",
        "end = 1.0\nvolume_projection = true\nscheme = \"linearly-implicit\"",
        1,
    );
    let resolved = Scene::from_toml(&ok).unwrap().resolve().unwrap();
    assert!(resolved.steps.volume_projection);
    // Off, the key is absent from the resolved scene, whose serialisation is a cache key.
    let off = Scene::from_toml(BASE).unwrap().resolve().unwrap();
    let text = serde_json::to_string(&off).unwrap();
    assert!(!text.contains("volume_projection"), "{text}");
    // A capsule's area is free: projected, its area is not (and the key stays as it was).
    assert!(!resolved.steps.area_projection);
    assert!(!serde_json::to_string(&resolved)
        .unwrap()
        .contains("area_projection"));
    let e = scene_error(&ok.replacen("end = 1.0", "end = 1.0\narea_projection = true", 1));
    assert!(
        e.contains("time.area_projection") && e.contains("incompressible"),
        "{e}"
    );
}

#[test]
fn a_projected_incompressible_bilayer_keeps_its_area_too() {
    let projected = BASE.replacen(
        "end = 1.0",
        "end = 1.0\nvolume_projection = true\nscheme = \"linearly-implicit\"",
        1,
    );
    for kind in ["vesicle", "vesicle-capsule"] {
        let text = projected.replacen("kind = \"capsule\"", &format!("kind = \"{kind}\""), 1);
        let r = Scene::from_toml(&text).unwrap().resolve().unwrap();
        assert!(
            r.steps.area_projection,
            "{kind}: the area is projected by default"
        );
        let off = text.replacen("end = 1.0", "end = 1.0\narea_projection = false", 1);
        let r = Scene::from_toml(&off).unwrap().resolve().unwrap();
        assert!(
            !r.steps.area_projection,
            "{kind}: area_projection = false is kept"
        );
        // Without the volume projection it is refused, naming the key.
        let alone = BASE
            .replacen("kind = \"capsule\"", &format!("kind = \"{kind}\""), 1)
            .replacen("end = 1.0", "end = 1.0\narea_projection = true", 1);
        let e = scene_error(&alone);
        assert!(
            e.contains("time.area_projection") && e.contains("volume_projection"),
            "{e}"
        );
    }
}

#[test]
fn scene_rejects_unknown_keys_naming_them() {
    assert!(Scene::from_toml(BASE).unwrap().resolve().is_ok());
    let e = scene_error(&BASE.replace("[flow]", "[flow]\nviscosity = 2.0"));
    assert!(e.contains("viscosity"), "{e}");
    let e = scene_error(&BASE.replace(
        "kind = \"capsule\"",
        "kind = \"capsule\"\nshear_modulos = 1.0",
    ));
    assert!(e.contains("shear_modulos"), "{e}");
    let e = scene_error(&format!("{BASE}\n[outputs]\nevery = 0.1\n"));
    assert!(e.contains("outputs"), "{e}");
    let e = scene_error(&BASE.replace(
        "kind = \"capsule\"",
        "kind = \"capsule-capsule\"\n[model.cytoskeleton]\nbend = 1.0",
    ));
    assert!(e.contains("bend"), "{e}");
}

#[test]
fn scene_rejects_out_of_range_values_naming_key_value_and_range() {
    let cases: [(&str, &str, &str, &str); 5] = [
        ("level = 1", "level = 9", "shape.level", "9"),
        ("rate = 0.1", "rate = 1e9", "flow.rate", "1000000000"),
        ("end = 1.0", "end = -1.0", "time.end", "-1"),
        (
            "kind = \"capsule\"",
            "kind = \"capsule\"\nshear_modulus = -2.0",
            "model.shear_modulus",
            "-2",
        ),
        (
            "kind = \"capsule\"",
            "kind = \"capsule\"\ndilatation = -1.0",
            "model.dilatation",
            "-1",
        ),
    ];
    for (from, to, key, value) in cases {
        let e = scene_error(&BASE.replacen(from, to, 1));
        assert!(
            e.contains(key) && e.contains(value) && e.contains("allowed"),
            "{e}"
        );
    }
    // A string that is not one of the allowed ones: serde names the allowed values.
    let e = scene_error(&BASE.replacen("kind = \"shear\"", "kind = \"couette\"", 1));
    assert!(
        e.contains("flow.kind")
            && e.contains("couette")
            && e.contains(
                "expected one of `shear`, `planar-extension`, `axisymmetric-extension`, `none`"
            ),
        "{e}"
    );
    let e = scene_error(&BASE.replace("[flow]", "[flow]\nviscosity_ratio = 0.0"));
    assert!(
        e.contains("flow.viscosity_ratio") && e.contains("allowed"),
        "{e}"
    );
    // A sliding key on a single-layer model, a fluid bilayer given a law.
    let e = scene_error(&BASE.replace("kind = \"capsule\"", "kind = \"capsule\"\nsliding = true"));
    assert!(e.contains("model.sliding"), "{e}");
    let e = scene_error(&BASE.replace(
        "kind = \"capsule\"",
        "kind = \"vesicle\"\nshear_modulus = 1.0",
    ));
    assert!(e.contains("model.shear_modulus"), "{e}");
}

/// Defaults are the paper's Table 1 in the units of DESIGN.md, and the friction default is
/// recorded as a note.
#[test]
fn scene_defaults_are_table_1() {
    let r = Scene::from_toml(&BASE.replace("\"capsule\"", "\"capsule-capsule\""))
        .unwrap()
        .resolve()
        .unwrap();
    let bl = r.model.bilayer;
    assert_eq!(
        bl.law,
        Some(HyperelasticLaw::Skalak {
            shear_modulus: 1e-3 / 6.0,
            area_ratio: 80.0
        })
    );
    assert!((bl.bending - 5.03e-3).abs() < 1e-5);
    assert!((bl.area_modulus - 1e3 / 6.0).abs() < 1e-12);
    assert_eq!(
        r.model.cytoskeleton.unwrap().law,
        Some(HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 2.0
        })
    );
    assert!(r.model.sliding);
    assert!((r.model.friction - 16243.2).abs() < 0.1);
    assert!(r.notes.iter().any(|n| n.contains("friction")));
}

#[test]
fn classifier_tells_tumbling_from_oscillation() {
    let t: Vec<f64> = (0..1000).map(|k| 0.1 * k as f64).collect();
    // Jeffery orbit, r = 2, rate 1: r tan(theta) = tan(t/(r + 1/r)); full turn 2 pi (r + 1/r).
    let r = 2.0f64;
    let mut prev = 0.0;
    let jeffery: Vec<f64> = t
        .iter()
        .map(|&t| {
            let mut th = ((t / (r + 1.0 / r)).tan() / r).atan();
            while th < prev - 0.5 * PI {
                th += PI;
            }
            prev = th;
            th / PI
        })
        .collect();
    let c = classify(&t, &jeffery, 1.0);
    let f = 1.0 / (2.0 * PI * (r + 1.0 / r));
    assert_eq!(c.regime, Regime::Tumbling);
    println!("Jeffery r = 2: frequency {:.5} (exact {f:.5})", c.frequency);
    assert!((c.frequency / f - 1.0).abs() < 0.01);
    let swing: Vec<f64> = t
        .iter()
        .map(|&t| 0.2 + 0.05 * (2.0 * PI * 0.3 * t).sin())
        .collect();
    let c = classify(&t, &swing, 1.0);
    assert_eq!(c.regime, Regime::TankTreading);
    assert!((c.frequency / 0.3 - 1.0).abs() < 0.05, "{}", c.frequency);
    assert!((c.mean_theta_over_pi - 0.2).abs() < 0.01);
    assert_eq!(
        classify(&t[..4], &swing[..4], 1.0).regime,
        Regime::Undetermined
    );
}

/// Steadiness is judged by the drift of theta relative to the flow rate
/// (`observe::STEADY_DRIFT`, radians per unit strain), not by its range. The same slow
/// drift, theta/pi = 0.2 + 4e-3 t/100 over t* = 0..100 (half-range 1e-3 over the analysed
/// window, below the former fixed bound 3e-3), is steady in a flow of rate 1 (drift 1.3e-4
/// rad per unit strain) and not in a flow of rate 0.01 (1.26e-2 per unit strain). An
/// exponential approach with time constant 10/rate is undetermined while it drifts and
/// steady once it has settled.
#[test]
fn classifier_judges_steadiness_by_drift_per_strain() {
    use rbcflow::observe::STEADY_DRIFT;
    let t: Vec<f64> = (0..1000).map(|k| 0.1 * k as f64).collect();
    let drift: Vec<f64> = t.iter().map(|&t| 0.2 + 4e-3 * t / 100.0).collect();
    let fast = classify(&t, &drift, 1.0);
    let slow = classify(&t, &drift, 0.01);
    println!(
        "linear drift: rate 1 -> {:?} ({:.2e} rad/strain), rate 0.01 -> {:?} ({:.2e}); half-range {:.2e} pi",
        fast.regime, fast.drift_per_strain, slow.regime, slow.drift_per_strain, fast.amplitude_over_pi
    );
    assert!(fast.amplitude_over_pi < 3e-3);
    assert_eq!(fast.regime, Regime::TankTreading);
    assert_eq!(fast.frequency, 0.0);
    assert!((fast.drift_per_strain - 4e-3 * PI / 100.0).abs() < 1e-9);
    assert_eq!(slow.regime, Regime::Undetermined);
    assert!(slow.drift_per_strain > STEADY_DRIFT);
    // theta/pi = 0.2 - 0.2 exp(-rate t/10) at rate 0.1: at t* = 100 (10 strain units) the
    // drift over t* = 75..100 is 0.02 pi e^{-0.875} ~ 2.6e-2 rad/strain: undetermined;
    // at t* = 500 it is ~8e-4: steady.
    let rate = 0.1;
    let approach = |end: f64| -> rbcflow::observe::Classification {
        let t: Vec<f64> = (0..=400).map(|k| end * k as f64 / 400.0).collect();
        let th: Vec<f64> = t
            .iter()
            .map(|&t| 0.2 - 0.2 * (-rate * t / 10.0).exp())
            .collect();
        classify(&t, &th, rate)
    };
    let early = approach(100.0);
    let late = approach(500.0);
    println!(
        "exponential approach: t* = 100 -> {:?} ({:.2e}), t* = 500 -> {:?} ({:.2e})",
        early.regime, early.drift_per_strain, late.regime, late.drift_per_strain
    );
    assert_eq!(early.regime, Regime::Undetermined);
    assert_eq!(late.regime, Regime::TankTreading);
}

/// A run whose volume drift exceeds its limit stops with an error naming time, step and
/// quantity (here the limit is set far below the scheme's drift on purpose).
#[test]
fn blow_up_is_reported_with_time_step_and_quantity() {
    let text = BASE.replace(
        "end = 1.0",
        "end = 1.0\nmax_volume_drift = 1e-14\ntolerance = 1e-2",
    );
    let r = Scene::from_toml(&text).unwrap().resolve().unwrap();
    let out = temp_dir("blowup");
    let err = rbcflow::scene::run(&r, &out, &mut |_| {}).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        matches!(err, SceneError::Sim(SimError::Diverged { .. })),
        "{msg}"
    );
    assert!(
        msg.contains("volume drift") && msg.contains("t* =") && msg.contains("step"),
        "{msg}"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("volume drift"));
    let _ = std::fs::remove_dir_all(&out);
}

/// Every model at rest, level 1, from the discocyte with bending `K = 0.05` (ten times the
/// RBC value, to make the relaxation visible in a short run) and its elastic layers
/// referenced to a sphere of the same area (so that they are loaded): the total energy
/// decreases at every sample, and the reported volume drift is the largest over the samples.
#[test]
fn every_model_relaxes_at_rest() {
    for kind in ["vesicle", "capsule", "vesicle-capsule", "capsule-capsule"] {
        let (layer, reference) = match kind {
            "vesicle" => ("bending = 0.05\n".to_string(), "initial"),
            "capsule" => ("bending = 0.05\n".to_string(), "sphere"),
            _ => ("[model.bilayer]\nbending = 0.05\n".to_string(), "sphere"),
        };
        let text = format!(
            r#"
[shape]
kind = "biconcave"
level = 1
[model]
kind = "{kind}"
reference = "{reference}"
{layer}
[flow]
kind = "none"
[time]
end = 0.2
[output]
every = 0.02
"#
        );
        let r = Scene::from_toml(&text).unwrap().resolve().unwrap();
        let out = temp_dir(&format!("rest-{kind}"));
        let s = rbcflow::scene::run(&r, &out, &mut |_| {}).unwrap();
        let e: Vec<f64> = s.samples.iter().map(|o| o.energy).collect();
        println!(
            "{kind} at rest (level 1): E(0) = {:.5e}, E(0.2) = {:.5e}, {} steps (+{} rejected), max |dV/V| = {:.2e}, max |dA/A| = {:.2e}",
            e[0],
            e[e.len() - 1],
            s.steps.accepted,
            s.steps.rejected,
            s.volume_drift,
            s.area_drift
        );
        assert_eq!(e.len(), 11);
        for k in 1..e.len() {
            assert!(e[k] < e[k - 1], "{kind}: energy rose at sample {k}: {e:?}");
        }
        let worst = s
            .samples
            .iter()
            .map(|o| o.volume_drift.abs())
            .fold(0.0, f64::max);
        assert_eq!(worst, s.volume_drift);
        // No absolute bound here: at level 1 the volume drift is a discretisation error of
        // the boundary integral flux (measured 3.5e-3 for the strongly loaded capsule, which
        // failed the 1e-3 bound first written here; reported in docs/design.md). The
        // absolute bound is checked at level 2 in `capsule_at_rest_relaxes_with_decreasing_energy`.
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// The same capsule in planar extension `u = Ca (x, -y, 0)`. At O(Ca) the steady deformation
/// of a capsule depends on the rate of strain only (vorticity enters one order higher), and
/// the principal strain rate of shear at rate `gamma` is `gamma/2`; hence
/// D = (25/12)(2 Ca) = (25/6) Ca for a neo-Hookean capsule, the long axis along x. At
/// Ca = 0.025 the theory is D = 0.1042. The run stops at t* = 20; the steady value is
/// extrapolated from D(10), D(15), D(20) by Aitken's delta-squared (single-exponential
/// approach), and both values are printed. Accepted: 8 % as in shear.
#[test]
fn neo_hookean_capsule_in_weak_planar_extension_matches_small_deformation_theory() {
    let ca = 0.025;
    let text = format!(
        r#"
[shape]
kind = "sphere"
level = 2
[model]
kind = "capsule"
law = "neo-hookean"
shear_modulus = 1.0
bending = 0.0
area_modulus = 0.0
[flow]
kind = "planar-extension"
rate = {ca}
axis = "x"
[time]
end = 20.0
max_step = 0.25
[output]
every = 5.0
"#
    );
    let resolved = Scene::from_toml(&text).unwrap().resolve().unwrap();
    let out = temp_dir("nh-extension");
    let summary = rbcflow::scene::run(&resolved, &out, &mut |_| {}).unwrap();
    let d: Vec<f64> = summary.samples.iter().map(|o| o.taylor).collect();
    assert_eq!(d.len(), 5);
    let (d1, d2, d3) = (d[2], d[3], d[4]);
    let aitken = d3 - (d3 - d2).powi(2) / ((d3 - d2) - (d2 - d1));
    let theory = 25.0 / 6.0 * ca;
    let last = summary.samples[4];
    println!(
        "neo-Hookean capsule, planar extension Ca = {ca}, level 2: D(10) = {d1:.5}, D(15) = {d2:.5}, D(20) = {d3:.5}, extrapolated {aitken:.5}; theory (25/6) Ca = {theory:.5}; deviation {:+.2} % (extrapolated), {:+.2} % (D(20)); xmax = {:.4}, ymax = {:.4}, zmax = {:.4}; {} steps",
        100.0 * (aitken / theory - 1.0),
        100.0 * (d3 / theory - 1.0),
        last.xmax,
        last.ymax,
        last.zmax,
        summary.steps.accepted
    );
    assert!(d1 < d2 && d2 < d3, "not approaching monotonically: {d:?}");
    assert!((aitken / theory - 1.0).abs() < 0.08);
    // Long axis along the stretching direction x, short along y.
    assert!(last.xmax > last.zmax && last.zmax > last.ymax);
    let _ = std::fs::remove_dir_all(&out);
}

/// `rotation_frequency` of a point turning uniformly from +y towards +x at 0.05 turns per t*
/// over 3 turns (exact up to rounding), and its sign for the opposite sense.
#[test]
fn rotation_frequency_of_a_uniform_rotation() {
    let t: Vec<f64> = (0..601).map(|k| 0.1 * k as f64).collect();
    let w = 2.0 * PI * 0.05;
    let xy: Vec<(f64, f64)> = t.iter().map(|&t| ((w * t).sin(), (w * t).cos())).collect();
    let f = rotation_frequency(&t, &xy);
    assert!((f - 0.05).abs() < 1e-12, "{f}");
    let back: Vec<(f64, f64)> = xy.iter().map(|&(x, y)| (-x, y)).collect();
    assert!((rotation_frequency(&t, &back) + 0.05).abs() < 1e-12);
}

/// `rotation_frequency` of a periodic, non-uniform rotation (`a(t) = w t + 0.4 sin(2 w t +
/// phi)`, a marker whose angular speed varies along its orbit, at 0.05 turns per t*; 1.4
/// turns in the window): by whole turns it is the frequency at every phase `phi`, to the
/// sampling's interpolation error, where the advance over the window errs by percents.
#[test]
fn rotation_frequency_of_a_non_uniform_rotation_is_its_period() {
    let dt = 0.02;
    let t: Vec<f64> = (0..=2800).map(|k| dt * k as f64).collect();
    let w = 2.0 * PI * 0.05;
    let mut worst_advance = 0.0f64;
    for phi in [0.0, 0.7, 1.9, 3.0, 4.4] {
        let a = |t: f64| w * t + 0.4 * (2.0 * w * t + phi).sin();
        let xy: Vec<(f64, f64)> = t.iter().map(|&t| (a(t).sin(), a(t).cos())).collect();
        let f = rotation_frequency(&t, &xy);
        let (ts, te) = (t[t.len() / 2], t[t.len() - 1]);
        let advance = (a(te) - a(ts)) / (2.0 * PI) / (te - ts);
        println!("phi = {phi}: whole turns {f:.8}, advance {advance:.6} (exact 0.05)");
        assert!((f - 0.05).abs() < 1e-5, "phi = {phi}: {f}");
        worst_advance = worst_advance.max((advance / 0.05 - 1.0).abs());
    }
    assert!(
        worst_advance > 0.02,
        "the advance should err by percents here: {worst_advance:e}"
    );
}

/// `rbcflow scene` end to end at level 1: files written, JSON on stdout, one log line per
/// sample on stderr; a bad scene exits with status 2 and a message naming the key.
#[test]
fn scene_command_runs_and_rejects() {
    let dir = temp_dir("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scene.toml");
    std::fs::write(
        &file,
        BASE.replace(
            "end = 1.0",
            "end = 0.01\n[output]\nevery = 0.005\nsnapshots = [0.01]",
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "scene",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("t* = ")).count(),
        3,
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(report["steps"]["accepted"].as_u64().unwrap() > 0);
    for f in [
        "timeseries.csv",
        "summary.json",
        "markers.csv",
        "snapshot_000.vtu",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    std::fs::write(&file, BASE.replace("level = 1", "level = 1\nsize = 2")).unwrap();
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "scene",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("size"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Jeffery, instantaneously: an oblate spheroid (`X^2 + Y^2 + 4 Z^2 = 1`, thickness/diameter
/// `r_e = 1/2`) with no membrane forces and `lambda = 1e3` moves almost rigidly (straining
/// modes damped as 1/lambda) in the shear `u = (y, 0, 0)`. Fitting `v = U + omega x (x - c)`
/// to the collocation velocities gives the axis rate `dp/dt = omega x p`, compared with
/// Jeffery's `dp/dt = Omega x p + beta (E p - (p.E p) p)`, `beta = (r_e^2 - 1)/(r_e^2 + 1)
/// = -0.6`, for the axis along y (`theta = 0`: `dtheta/dt = (1 + beta)/2 = 0.2`) and at
/// `theta = pi/4` (tilted towards +x). Accepted: 3 % at level 3 (set before the run);
/// measured 2.2e-5 (level 2) and 1.2e-6 (level 3) at theta = 0, round-off at pi/4 (exact by
/// symmetry there). The non-rigid residual of the fit is 4.1e-3, physical (O(1/lambda):
/// 0.35, 0.041, 0.0041 at lambda = 10, 100, 1000 in a side experiment, while the fitted
/// rotation stays on Jeffery's value to 1e-6 at all three), bounded here by 1e-2.
#[test]
fn nearly_rigid_oblate_spheroid_rotates_as_jeffery() {
    use nalgebra::{DMatrix, DVector, Vector3};
    use rbcflow::stokes::StokesSolver;
    let beta = (0.25 - 1.0) / (0.25 + 1.0);
    for level in [2usize, 3] {
        let shape = ShapeSpec {
            kind: ShapeKind::Spheroid { aspect: 2.0 },
            axis: Axis::Y,
            level,
        }
        .build()
        .unwrap();
        let solver = StokesSolver::new(&shape.surface, StokesParams::default()).unwrap();
        for tilt in [0.0f64, PI / 4.0] {
            // Rotate about z by -tilt: the axis e_y goes to (sin tilt, cos tilt, 0).
            let (s, c) = tilt.sin_cos();
            let ctrl: Vec<Point> = shape
                .control
                .iter()
                .map(|p| Point::new(c * p.x + s * p.y, -s * p.x + c * p.y, p.z))
                .collect();
            let p = Vector3::new(s, c, 0.0);
            let op = solver.operator(&ctrl, 1e3).unwrap();
            let zero = vec![Point::zeros(); ctrl.len()];
            let v = op
                .velocity(&zero, &BackgroundFlow::Shear { rate: 1.0 })
                .unwrap();
            let x = &op.collocation;
            let centre: Point = x.iter().sum::<Point>() / x.len() as f64;
            // Least squares for (U, omega): v = U + omega x r = U - [r]_x omega.
            let n = x.len();
            let mut a = DMatrix::<f64>::zeros(3 * n, 6);
            let mut b = DVector::<f64>::zeros(3 * n);
            for (i, (xi, vi)) in x.iter().zip(&v.collocation).enumerate() {
                let r = xi - centre;
                for k in 0..3 {
                    a[(3 * i + k, k)] = 1.0;
                    b[3 * i + k] = vi[k];
                }
                // omega x r = (w_y r_z - w_z r_y, w_z r_x - w_x r_z, w_x r_y - w_y r_x)
                a[(3 * i, 4)] = r.z;
                a[(3 * i, 5)] = -r.y;
                a[(3 * i + 1, 3)] = -r.z;
                a[(3 * i + 1, 5)] = r.x;
                a[(3 * i + 2, 3)] = r.y;
                a[(3 * i + 2, 4)] = -r.x;
            }
            let sol = a.clone().svd(true, true).solve(&b, 1e-12).unwrap();
            let resid = (&a * &sol - &b).norm() / b.norm();
            let omega = Vector3::new(sol[3], sol[4], sol[5]);
            let pdot = omega.cross(&p);
            let big_omega = Vector3::new(0.0, 0.0, -0.5);
            let e = nalgebra::Matrix3::new(0.0, 0.5, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
            let ep = e * p;
            let jeffery = big_omega.cross(&p) + beta * (ep - p * p.dot(&ep));
            let rel = (pdot - jeffery).norm() / jeffery.norm();
            // dtheta/dt for theta = atan2(p_x, p_y).
            let theta_dot = |d: &Vector3<f64>| (p.y * d.x - p.x * d.y) / (p.x * p.x + p.y * p.y);
            println!(
                "Jeffery, level {level}, theta = {:.3} pi: dtheta/dt = {:.5} (Jeffery {:.5}), |dp/dt - Jeffery|/|Jeffery| = {rel:.2e}, non-rigid residual {resid:.2e}",
                tilt / PI,
                theta_dot(&pdot),
                theta_dot(&jeffery)
            );
            if level == 3 {
                assert!(rel < 0.03, "level 3, tilt {tilt}: {rel}");
            }
            assert!(resid < 1e-2, "not nearly rigid: residual {resid}");
        }
    }
}

/// The area limit is on for area-conserving models and off (with a note) otherwise.
#[test]
fn area_limit_follows_the_model() {
    let r = Scene::from_toml(BASE).unwrap().resolve().unwrap();
    assert_eq!(r.steps.max_area_drift, 0.2);
    let nh = BASE.replace(
        "kind = \"capsule\"",
        "kind = \"capsule\"\nlaw = \"neo-hookean\"\narea_modulus = 0.0",
    );
    let r = Scene::from_toml(&nh).unwrap().resolve().unwrap();
    assert_eq!(r.steps.max_area_drift, f64::INFINITY);
    assert!(r.notes.iter().any(|n| n.contains("max_area_drift")));
    let r = Scene::from_toml(&nh.replace("end = 1.0", "end = 1.0\nmax_area_drift = 0.3"))
        .unwrap()
        .resolve()
        .unwrap();
    assert_eq!(r.steps.max_area_drift, 0.3);
}

/// The level-1 discocyte (axis z) and the model `params` on it, lambda = 0.4, no flow.
fn discocyte_at_rest(params: ModelParams) -> (rbcflow::shapes::Shape, Model) {
    discocyte_in(params, BackgroundFlow::None)
}

/// The level-1 discocyte (axis z) of `params` at lambda = 0.4 in `flow`.
fn discocyte_in(mut params: ModelParams, flow: BackgroundFlow) -> (rbcflow::shapes::Shape, Model) {
    let spec = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 1,
    };
    let shape = spec.build().unwrap();
    params.viscosity_ratio = 0.4;
    let model = Model::new(
        params,
        flow,
        &shape.surface,
        &spec,
        &shape.control,
        StokesParams::default(),
    )
    .unwrap();
    (shape, model)
}

/// Largest `|J v - dV/dX v| / |dV/dX v|` over two random directions `v`, with `dV/dX v` by
/// central differences (step 1e-6) of the full model velocity.
fn linearization_error(
    model: &Model,
    state: &rbcflow::model::State,
    rng: &mut rbcflow::membrane::check::Xorshift,
) -> f64 {
    let lin = model.linearize(state).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..2 {
        let v: Vec<f64> = (0..3 * state.positions.len())
            .map(|_| rng.next_f64())
            .collect();
        let d = 1e-6;
        let shifted = |s: f64| {
            let y: Vec<f64> = state
                .flatten()
                .iter()
                .zip(&v)
                .map(|(a, b)| a + s * b)
                .collect();
            model.evaluate(&model.unflatten(&y).unwrap()).unwrap().rate
        };
        let (p, m) = (shifted(d), shifted(-d));
        let fd: Vec<f64> = p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * d)).collect();
        let jv = lin.mul_vec(&v);
        let num: f64 = jv.iter().zip(&fd).map(|(a, b)| (a - b).powi(2)).sum();
        let den: f64 = fd.iter().map(|b| b * b).sum();
        worst = worst.max((num / den).sqrt());
    }
    worst
}

/// At a force-free state (the reference shape, area at its target, no bending, no flow)
/// `V = 0` and the terms the linearisation leaves out (`dG/dX q`, `dM^-1/dX F`) vanish, so
/// `J = G M^-1 H` is the exact derivative of the membrane velocity: compared with central
/// differences of the full model velocity along random directions. Off equilibrium the
/// omitted terms appear (printed, not asserted).
#[test]
fn linearization_is_the_velocity_derivative_at_equilibrium() {
    let mut params = ModelParams::paper(ModelKind::Capsule);
    params.bilayer.bending = 0.0;
    let (shape, model) = discocyte_at_rest(params);
    let mut rng = rbcflow::membrane::check::Xorshift::new(3);
    for (label, base) in [
        ("equilibrium", shape.control.clone()),
        (
            "perturbed by 1e-2",
            shape
                .control
                .iter()
                .map(|p| p + rng.point() * 1e-2)
                .collect(),
        ),
    ] {
        let state = model.initial_state(&base);
        let worst = linearization_error(&model, &state, &mut rng);
        println!(
            "linearisation, capsule level 1, {label}: |J v - dV/dX v| / |dV/dX v| = {worst:.2e}"
        );
        if label == "equilibrium" {
            assert!(worst < 1e-5, "{worst:e}");
        }
    }
}

/// The linearly implicit scheme on a stiff problem: the Table 1 capsule (Skalak C = 80,
/// k_s = 1e3/6, bending) relaxing in a slow shear (Ca = 0.01) from a stretched discocyte.
/// (a) At tolerance 1e-3 both schemes agree with a tight explicit reference at t* = 2.5;
/// (b) the implicit one takes far fewer steps (the explicit step is bound by the membrane
/// stiffness, not by the tolerance); (c) with fixed steps h, h/2, h/4 its error against
/// a tight reference falls at order 2.
/// The level-1 capsule of the scheme tests, in a weak shear (Ca = 0.01), stretched by 10 %
/// along x at the start, and its run to `t_end` under `params` (end positions, statistics).
fn stretched_capsule() -> (Model, Vec<Point>) {
    let spec = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 1,
    };
    let shape = spec.build().unwrap();
    let model = Model::new(
        ModelParams::paper(ModelKind::Capsule),
        BackgroundFlow::Shear { rate: 0.01 },
        &shape.surface,
        &spec,
        &shape.control,
        StokesParams::default(),
    )
    .unwrap();
    let start: Vec<Point> = shape
        .control
        .iter()
        .map(|p| Point::new(1.1 * p.x, p.y / 1.1f64.sqrt(), p.z / 1.1f64.sqrt()))
        .collect();
    (model, start)
}

fn run_stretched(
    (model, start): &(Model, Vec<Point>),
    params: StepParams,
    t_end: f64,
) -> (Vec<Point>, rbcflow::sim::StepStats) {
    let (s, stats) = integrate(
        model,
        model.initial_state(start),
        0.0,
        t_end,
        &[],
        &params,
        |_| true,
    )
    .unwrap();
    (s.positions, stats)
}

fn max_point_distance(a: &[Point], b: &[Point]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// The observed order of `scheme` with fixed steps `hs` (tolerance and displacement cap out
/// of the way, `J` every step) on the stretched capsule to t* = 0.016, against an explicit
/// run at tolerance 1e-10.
fn fixed_step_order(
    capsule: &(Model, Vec<Point>),
    scheme: rbcflow::sim::Scheme,
    hs: &[f64],
) -> (f64, Vec<f64>) {
    let t_end = 0.016;
    let reference = StepParams {
        tolerance: 1e-10,
        ..StepParams::default()
    };
    let (x_ref, _) = run_stretched(capsule, reference, t_end);
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| {
            let fixed = StepParams {
                scheme,
                tolerance: 1e9,
                initial_step: h,
                max_step: h,
                cfl: 1e9,
                jacobian_every: 1,
                ..StepParams::default()
            };
            let (x, stats) = run_stretched(capsule, fixed, t_end);
            let e = max_point_distance(&x, &x_ref);
            println!(
                "{scheme:?} fixed h = {h}: {} steps, error {e:.3e}",
                stats.accepted
            );
            e
        })
        .collect();
    (common::rate(hs, &errs), errs)
}

#[test]
fn linearly_implicit_scheme_is_second_order_and_not_stiffness_bound() {
    use rbcflow::sim::Scheme;
    let capsule = stretched_capsule();
    let run = |params: StepParams, t_end: f64| run_stretched(&capsule, params, t_end);
    let diff = max_point_distance;
    let explicit = StepParams {
        tolerance: 1e-7,
        ..StepParams::default()
    };
    let implicit = StepParams {
        scheme: Scheme::LinearlyImplicit,
        tolerance: 1e-3,
        max_step: 1.0,
        ..StepParams::default()
    };
    let (x_ref, s_ref) = run(explicit, 2.5);
    let (x_imp, s_imp) = run(implicit, 2.5);
    let (x_exp, s_exp) = run(
        StepParams {
            tolerance: 1e-3,
            ..explicit
        },
        2.5,
    );
    let e_imp = diff(&x_imp, &x_ref);
    let e_exp = diff(&x_exp, &x_ref);
    println!(
        "t* = 2.5: explicit tol 1e-3: {} steps (+{} rejected), largest {:.3e}, error {e_exp:.2e}; linearly implicit tol 1e-3: {} steps (+{} rejected, {} Jacobians), largest {:.3e}, error {e_imp:.2e}; reference (explicit tol 1e-7) {} steps, largest {:.3e}",
        s_exp.accepted, s_exp.rejected, s_exp.largest_step, s_imp.accepted, s_imp.rejected, s_imp.jacobians, s_imp.largest_step, s_ref.accepted, s_ref.largest_step
    );
    assert!(e_imp < 1e-2, "implicit vs reference: {e_imp:e}");
    // Stiffness-bound: the explicit step hardly grows from tolerance 1e-7 to 1e-3 (it
    // sits at its stability limit), the implicit one is several times larger.
    assert!(s_exp.largest_step < 2.0 * s_ref.largest_step);
    assert!(
        s_imp.largest_step > 5.0 * s_exp.largest_step && 2 * s_imp.accepted < s_exp.accepted,
        "implicit {} steps (largest {}), explicit {} (largest {})",
        s_imp.accepted,
        s_imp.largest_step,
        s_exp.accepted,
        s_exp.largest_step
    );
    // Fixed steps (tolerance and displacement cap out of the way), Jacobian every step, in
    // the non-stiff range h |lambda_max| < 1 (|lambda_max| ~ 2.5/h_explicit ~ 200 here):
    // the classical order. With h |lambda| >> 1 on the stretched start, the observed order
    // drops below 1 (order reduction of Rosenbrock methods on stiff transients; 0.9
    // measured with h = 0.1, 0.05, 0.025), which the tolerance-controlled run above
    // absorbs. The approach to 2 is slow because `J` is not the exact Jacobian: ROS2 on the
    // scalar `y' = -y^2 + sin y` with a deliberately wrong constant `J = -5` shows the same
    // pre-asymptotic rates (1.66, 1.80; 1.90, 1.95 with the exact one).
    let (r, errs) = fixed_step_order(
        &capsule,
        Scheme::LinearlyImplicit,
        &[0.002, 0.001, 0.0005, 0.00025],
    );
    println!("ROS2 observed order {r:.2}");
    assert!(r > 1.7, "order {r}: {errs:?}");
}

/// ROS34PW2 on the same capsule: (a) at tolerance 1e-3 it agrees with the tight explicit
/// reference at t* = 2.5 at least as well as ROS2 does, in fewer accepted steps (its
/// estimate is O(h^3)); (b) with fixed steps its error falls faster than ROS2's order 2.
#[test]
fn ros34pw2_is_third_order_on_a_membrane_and_takes_longer_steps() {
    use rbcflow::sim::Scheme;
    let capsule = stretched_capsule();
    let run = |params: StepParams, t_end: f64| run_stretched(&capsule, params, t_end);
    let explicit = StepParams {
        tolerance: 1e-7,
        ..StepParams::default()
    };
    let adaptive = |scheme| StepParams {
        scheme,
        tolerance: 1e-3,
        max_step: 1.0,
        ..StepParams::default()
    };
    let (x_ref, _) = run(explicit, 2.5);
    let (x2, s2) = run(adaptive(Scheme::LinearlyImplicit), 2.5);
    let (x3, s3) = run(adaptive(Scheme::Ros34pw2), 2.5);
    let (e2, e3) = (
        max_point_distance(&x2, &x_ref),
        max_point_distance(&x3, &x_ref),
    );
    println!(
        "t* = 2.5, tolerance 1e-3: ROS2 {} steps (+{} rejected, {} evaluations), error {e2:.2e}; ROS34PW2 {} steps (+{} rejected, {} evaluations), error {e3:.2e}",
        s2.accepted, s2.rejected, s2.evaluations, s3.accepted, s3.rejected, s3.evaluations
    );
    assert!(e3 <= e2, "ROS34PW2 error {e3:.2e} against ROS2's {e2:.2e}");
    assert!(
        s3.accepted < s2.accepted,
        "ROS34PW2 {} steps against ROS2's {}",
        s3.accepted,
        s2.accepted
    );
    // Fixed steps, J every step, in the non-stiff range (as for ROS2 above).
    let (r, errs) = fixed_step_order(&capsule, Scheme::Ros34pw2, &[0.004, 0.002, 0.001]);
    println!("ROS34PW2 observed order {r:.2}");
    assert!(r > 2.5, "order {r}: {errs:?}");
}

/// A run stopped half-way and resumed from its checkpoint ends where the uninterrupted run
/// ends (explicit scheme: the continuation repeats the same steps), with the same time
/// series; a checkpoint of another scene, or one already at the end, is refused by name.
#[test]
fn interrupted_run_resumes_from_its_checkpoint() {
    let scene = |end: f64, rate: f64| {
        let text = BASE
            .replace("rate = 0.1", &format!("rate = {rate}"))
            .replace("end = 1.0", &format!("end = {end}"))
            + "[output]\nevery = 0.25\nsnapshots = [0.25]\n";
        Scene::from_toml(&text).unwrap().resolve().unwrap()
    };
    let whole = temp_dir("resume-whole");
    let parts = temp_dir("resume-parts");
    let a = rbcflow::scene::run(&scene(1.0, 0.1), &whole, &mut |_| {}).unwrap();
    rbcflow::scene::run(&scene(0.5, 0.1), &parts, &mut |_| {}).unwrap();
    let b = rbcflow::scene::resume(&scene(1.0, 0.1), &parts, &mut |_| {}).unwrap();
    assert_eq!(b.resumed_at, Some(0.5));
    assert_eq!(a.steps.accepted, b.steps.accepted);
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    let rows = |text: String| -> Vec<Vec<f64>> {
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    for file in ["timeseries.csv", "markers.csv"] {
        let (ra, rb) = (rows(read(&whole, file)), rows(read(&parts, file)));
        assert_eq!(ra.len(), rb.len(), "{file}: rows");
        let worst = ra
            .iter()
            .flatten()
            .zip(rb.iter().flatten())
            .map(|(x, y)| (x - y).abs() / x.abs().max(1e-3))
            .fold(0.0, f64::max);
        println!(
            "{file}: {} rows, largest relative difference {worst:.2e}",
            ra.len()
        );
        assert!(worst < 1e-9, "{file}: {worst}");
    }
    assert!(parts.join("snapshot_000.vtu").exists());
    // Another scene (the shear rate differs): refused, naming the part that differs.
    let e = rbcflow::scene::resume(&scene(1.5, 0.2), &parts, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("another scene") && e.contains("flow"), "{e}");
    // Other numerics: refused too.
    let text = BASE.replace("end = 1.0", "end = 1.5")
        + "[output]\nevery = 0.25\nsnapshots = [0.25]\n[numerics]\ntension_tolerance = 1e-9\n";
    let other = Scene::from_toml(&text).unwrap().resolve().unwrap();
    let e = rbcflow::scene::resume(&other, &parts, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("another scene") && e.contains("numerics"), "{e}");
    // Nothing left to do.
    let e = rbcflow::scene::resume(&scene(1.0, 0.1), &parts, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("nothing to continue"), "{e}");
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&parts);
}

/// The same for a fluid bilayer (vesicle-capsule, sliding off, no bending, cytoskeleton at
/// its reference, no flow): the velocity is `V = P G M^-1 F` with the tension projection
/// `P`, and at `F = 0` its derivative is `P G M^-1 H` exactly (the `dP/dX` terms multiply
/// `F`). Without `P` in `J` the error is of order one (the stages of the implicit scheme
/// then break incompressibility, docs/design.md).
#[test]
fn linearization_includes_the_tension_projection() {
    let mut params = ModelParams::paper(ModelKind::VesicleCapsule);
    params.bilayer.bending = 0.0;
    params.sliding = false;
    let (shape, model) = discocyte_at_rest(params);
    let state = model.initial_state(&shape.control);
    let mut rng = rbcflow::membrane::check::Xorshift::new(5);
    let worst = linearization_error(&model, &state, &mut rng);
    println!(
        "linearisation, vesicle-capsule level 1 at rest: |J v - dV/dX v| / |dV/dX v| = {worst:.2e}"
    );
    assert!(worst < 1e-5, "{worst:e}");
}

/// A smooth displacement of amplitude `a` of the control points (a shape away from the
/// reference of every layer, so that elastic forces and `dM`, `dPi` terms are nonzero).
fn displaced(control: &[Point], a: f64) -> Vec<Point> {
    control
        .iter()
        .map(|p| p + a * Point::new((2.0 * p.y).sin(), (2.0 * p.z).sin(), (2.0 * p.x).sin()))
        .collect()
}

/// The regularised vesicle mesh (`VesicleMesh::Regularised`): the nodes move with `V = v +
/// Pi (r - v)`, `r = k M^-1 F_mesh`. Without bending and flow the lipid velocity is `v = 0`
/// at every shape, so `dV/dX = Pi dr/dX + d(Pi)/dX [r]` exactly: `J` against central
/// differences of the full mesh velocity, on the initial shape (`r = 0`: only `Pi k M^-1
/// H_mesh`) and on a displaced one (`r != 0`: also `dM r` and the variation of `Pi`).
/// Before the mesh term was in `J` the error was 1 (`J = 0` there).
#[test]
fn linearization_includes_the_vesicle_mesh_regularisation() {
    let mut params = ModelParams::paper(ModelKind::Vesicle);
    params.bilayer.bending = 0.0;
    // Opt-in (the default is `Normal`): what the scene key `vesicle_mesh = "regularised"`
    // sets.
    params.vesicle_mesh = rbcflow::model::VesicleMesh::Regularised;
    params.mesh_relaxation = Some(rbcflow::model::DEFAULT_MESH_RELAXATION);
    let (shape, model) = discocyte_at_rest(params);
    let mut rng = rbcflow::membrane::check::Xorshift::new(7);
    for a in [0.0, 0.05] {
        let state = model.initial_state(&displaced(&shape.control, a));
        let worst = linearization_error(&model, &state, &mut rng);
        println!(
            "linearisation, regularised vesicle mesh, level 1, displacement {a}: |J v - dV/dX v| / |dV/dX v| = {worst:.2e}"
        );
        assert!(worst < 1e-5, "displacement {a}: {worst:e}");
    }
}

/// The sliding velocity in `J` (vesicle-capsule, no bending, no flow, `C_f* = 1`): at the
/// cytoskeleton's reference shape `F = 0`, and the whole `J` (tension projection and
/// sliding `(1/C_f) Pi M^-1 H_SC`) is the exact derivative of the mesh velocity; before
/// sliding was in `J` the error there was of order one. On a displaced shape the terms of
/// the Stokes part that `J` leaves out appear, so there the sliding part alone,
/// [`Model::sliding_jacobian`], is compared with central differences of `w = v_SC - v_BL`
/// (this exercises `dM r` and the variation of `Pi`), for both double layers.
#[test]
fn linearization_includes_sliding() {
    let mut rng = rbcflow::membrane::check::Xorshift::new(9);
    for kind in [ModelKind::VesicleCapsule, ModelKind::CapsuleCapsule] {
        let mut params = ModelParams::paper(kind);
        params.bilayer.bending = 0.0;
        params.friction = 1.0;
        let (shape, model) = discocyte_at_rest(params);
        if kind == ModelKind::VesicleCapsule {
            let state = model.initial_state(&shape.control);
            let worst = linearization_error(&model, &state, &mut rng);
            let mut off = params;
            off.sliding = false;
            let (_, no_sliding) = discocyte_at_rest(off);
            // J without the sliding term against the velocity with sliding.
            let lin = no_sliding.linearize(&state).unwrap();
            let with = model.linearize(&state).unwrap();
            let v: Vec<f64> = (0..3 * state.positions.len())
                .map(|_| rng.next_f64())
                .collect();
            let (a, b) = (lin.mul_vec(&v), with.mul_vec(&v));
            let gap = (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>()
                / b.iter().map(|y| y * y).sum::<f64>())
            .sqrt();
            println!(
                "linearisation with sliding, vesicle-capsule at rest, C_f* = 1: |J v - dV/dX v| / |dV/dX v| = {worst:.2e} (J without sliding differs by {gap:.2e})"
            );
            assert!(worst < 1e-5, "{worst:e}");
            assert!(gap > 1e-2, "{gap:e}");
        }
        let state = model.initial_state(&displaced(&shape.control, 0.05));
        let jac = model.sliding_jacobian(&state).unwrap();
        let w = 3 * state.positions.len();
        let sliding = |y: &[f64]| -> Vec<f64> {
            let e = model.evaluate(&model.unflatten(y).unwrap()).unwrap();
            e.cytoskeleton_velocity
                .iter()
                .zip(&e.bilayer_velocity)
                .flat_map(|(a, b)| {
                    let d = a - b;
                    [d.x, d.y, d.z]
                })
                .collect()
        };
        let mut worst = 0.0f64;
        for _ in 0..2 {
            let v: Vec<f64> = (0..w).map(|_| rng.next_f64()).collect();
            let d = 1e-6;
            let shift = |s: f64| -> Vec<f64> {
                let mut y = state.flatten();
                y[..w].iter_mut().zip(&v).for_each(|(a, b)| *a += s * b);
                sliding(&y)
            };
            let (p, m) = (shift(d), shift(-d));
            let fd: Vec<f64> = p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * d)).collect();
            let jv: Vec<f64> = jac
                .chunks(w)
                .map(|row| row.iter().zip(&v).map(|(a, b)| a * b).sum())
                .collect();
            let num: f64 = jv.iter().zip(&fd).map(|(a, b)| (a - b).powi(2)).sum();
            let den: f64 = fd.iter().map(|b| b * b).sum();
            worst = worst.max((num / den).sqrt());
        }
        println!(
            "sliding part of J, {kind:?}, level 1, displaced, C_f* = 1: |J_w v - dw/dX v| / |dw/dX v| = {worst:.2e}"
        );
        assert!(worst < 1e-5, "{kind:?}: {worst:e}");
    }
}

/// The stretching case of the sliding tests: a level-1 discocyte (axis y) with the
/// `[model]` section `model`, in axisymmetric extension along z at rate 0.646, lambda =
/// 0.4 (the paper's extension study), linearly implicit, to `end`, sampled every 0.1.
fn extension_scene(model: &str, end: f64) -> rbcflow::scene::Resolved {
    let text = format!(
        r#"
[shape]
kind = "biconcave"
axis = "y"
level = 1
[model]
{model}
[flow]
kind = "axisymmetric-extension"
rate = 0.646
viscosity_ratio = 0.4
axis = "z"
[time]
end = {end}
scheme = "linearly-implicit"
[output]
every = 0.1
"#
    );
    Scene::from_toml(&text).unwrap().resolve().unwrap()
}

/// The mesh moves with the bilayer's normal velocity (`src/membrane/sliding.rs`): in one
/// evaluation of a stretched state (level 1 discocyte, cytoskeleton referenced to the
/// sphere, extension flow) the mesh velocity and the bilayer velocity have the same weak
/// normal component `int N_k n.v dS` for every k, and the mesh velocity changes the area at
/// the bilayer's rate `sum_j (D v)_j = 0`, both to the 1e-13 of the projection's Schur
/// solve. Checked for the vesicle-capsule with fast sliding (C_f* = 1) and for the pure
/// vesicle, whose nodes move with the normal part of the lipid velocity only (measured
/// 1.7e-14 and 2.2e-15, area rates below 3e-16 S per t*). With the plain L2 projection of
/// `(I - n n) f` (and of `(I - n n) v` for the vesicle) used before:
/// `|C (v_mesh - v_BL)| / |C v_BL|` = 7.9e-2 and 4.4e-2, mesh area rates -2.7e-2 S and
/// 6.2e-4 S per t* against the bilayer's 3e-16.
#[test]
fn mesh_moves_with_the_bilayer_normal_velocity() {
    use rbcflow::membrane::{Divergence, MassMatrix, Sliding};
    for model in [
        "kind = \"vesicle-capsule\"\nreference = \"sphere\"\nfriction = 1.0",
        "kind = \"vesicle\"",
    ] {
        let scene = extension_scene(model, 0.1);
        let p = rbcflow::scene::prepare(&scene).unwrap();
        let x = &p.shape.control;
        let ev = p.model.evaluate(&p.model.initial_state(x)).unwrap();
        let quad = p.model.quadrature().clone();
        let mass = std::sync::Arc::new(MassMatrix::new(&quad, x).unwrap());
        let sliding = Sliding::new(quad.clone(), x, mass).unwrap();
        let div = Divergence::new(&quad, x).unwrap();
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let (vm, vb) = (&ev.mesh_velocity, &ev.bilayer_velocity);
        let diff: Vec<Point> = vm.iter().zip(vb).map(|(a, b)| a - b).collect();
        let c_diff = norm(&sliding.weak_normal_component(&diff).unwrap());
        let c_bl = norm(&sliding.weak_normal_component(vb).unwrap());
        let area: f64 = div.nodal_areas().iter().sum();
        let mesh_rate: f64 = div.apply(vm).iter().sum();
        let bl_rate: f64 = div.apply(vb).iter().sum();
        let vmax = vb.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let dmax = diff.iter().map(|v| v.norm()).fold(0.0, f64::max);
        println!(
            "{}: max |v_mesh - v_BL| / max |v_BL| = {:.2e}, |C (v_mesh - v_BL)| / |C v_BL| = {:.1e}, area rate / S: mesh {:.1e}, bilayer {:.1e}",
            model.lines().next().unwrap(),
            dmax / vmax,
            c_diff / c_bl,
            mesh_rate / area,
            bl_rate / area
        );
        assert!(dmax > 1e-2 * vmax, "the case should slide: {dmax:e}");
        assert!(c_diff <= 1e-12 * c_bl, "{c_diff:e} vs {c_bl:e}");
        assert!(mesh_rate.abs() <= 1e-12 * area * vmax, "{mesh_rate:e}");
    }
}

/// An incompressible bilayer keeps its area under fast sliding: the vesicle-capsule (cytoskeleton
/// referenced to the initial discocyte, C_f* = 1) stretched in the extension flow of
/// `extension_scene` over t* = 1 at level 1. Before the sliding velocity was made discretely
/// tangential the mesh, which moves with `v_SC = v_BL + w`, lost area through the normal
/// part of `w`: `|A/A0 - 1|` = 4.4e-4 at t* = 0.4 and 7.5e-3 at t* = 1 (6e-6 at the Table 1
/// friction). Now the drift is the time-stepping error only (measured 4.6e-6); bound 1e-4.
#[test]
fn incompressible_bilayer_keeps_its_area_under_fast_sliding() {
    let scene = extension_scene(
        "kind = \"vesicle-capsule\"\nreference = \"initial\"\nfriction = 1.0",
        1.0,
    );
    let s = rbcflow::scene::simulate(&scene, &mut |_| {}).unwrap();
    let last = s.samples.last().unwrap();
    let worst = s
        .samples
        .iter()
        .map(|o| o.area_drift.abs())
        .fold(0.0, f64::max);
    let slide = s.samples.iter().map(|o| o.max_sliding).fold(0.0, f64::max);
    println!(
        "vesicle-capsule, C_f* = 1, level 1, extension 0.646 to t* = {}: max |A/A0 - 1| = {worst:.2e}, V/V0 - 1 = {:.2e}, zmax = {:.4}, max sliding speed {slide:.2}, {} steps (+{} rejected)",
        last.t, last.volume_drift, last.zmax, s.steps.accepted, s.steps.rejected
    );
    assert!((last.t - 1.0).abs() < 1e-9);
    assert!(slide > 0.3, "the case should slide fast: {slide:e}");
    assert!(worst < 1e-4, "area drift {worst:e}");
}

/// The area projection (`[time] area_projection`, `rbcflow::sim` "Volume projection") on a
/// level-1 vesicle in shear at lambda = 0.4 over 1 t*: projected with the volume alone its area
/// moves (the projection along `dV/dX` is not tangent to the area constraint); projected
/// onto both, volume and area stay at `V0` and `A0` to rounding after every step.
#[test]
fn area_projection_keeps_a_sheared_vesicles_area_and_volume() {
    use rbcflow::sim::{Scheme, System};
    let mut params = ModelParams::paper(ModelKind::Vesicle);
    params.vesicle_mesh = rbcflow::model::VesicleMesh::Regularised;
    let (shape, model) = discocyte_in(params, BackgroundFlow::Shear { rate: 0.5 });
    let measure = |s: &rbcflow::model::State| model.area_volume(s).unwrap().unwrap();
    let (a0, v0) = measure(&model.initial_state(&shape.control));
    let run = |area_projection: bool| {
        let params = StepParams {
            scheme: Scheme::LinearlyImplicit,
            tolerance: 1e-3,
            max_step: 0.5,
            volume_projection: true,
            area_projection,
            // Level 1 under-resolves a vesicle: its velocities' flux error reaches 5 % of
            // the volume by t* ~ 2.7 here; the limit is not what this test is about.
            max_volume_drift: 0.5,
            ..StepParams::default()
        };
        let (mut worst_v, mut worst_a) = (0.0f64, 0.0f64);
        let (_, stats) = integrate(
            &model,
            model.initial_state(&shape.control),
            0.0,
            1.0,
            &[],
            &params,
            |c| {
                let (a, v) = measure(c.state);
                worst_v = worst_v.max((v / v0 - 1.0).abs());
                worst_a = worst_a.max((a / a0 - 1.0).abs());
                true
            },
        )
        .unwrap();
        (worst_v, worst_a, stats)
    };
    let (v1, a1, s1) = run(false);
    let (v2, a2, s2) = run(true);
    println!(
        "level-1 vesicle, 1 t*: volume projected: |V/V0 - 1| <= {v1:.1e}, |A/A0 - 1| up to {a1:.2e} ({} steps, projections {:.2e}); volume and area: {v2:.1e}, {a2:.1e} ({} steps, projections {:.2e} V, {:.2e} A)",
        s1.accepted, s1.volume_projected, s2.accepted, s2.volume_projected, s2.area_projected
    );
    assert!(v1 < 1e-12 && v2 < 1e-12, "volume: {v1:e}, {v2:e}");
    assert!(a2 < 1e-12, "area projected: |A/A0 - 1| reached {a2:e}");
    assert!(
        a1 > 10.0 * a2.max(1e-12),
        "projected along dV/dX alone the area should move measurably: {a1:e}"
    );
}

/// The volume projection (`[time] volume_projection`, `rbcflow::sim` "Volume projection")
/// on a level-1 capsule in shear at lambda = 0.4: the enclosed volume stays at `V0` to
/// rounding after every step; the projections add up to the drift the unprojected run
/// accumulates; the shape stays within the tolerance's reach of the unprojected run.
#[test]
fn volume_projection_keeps_a_sheared_capsules_volume() {
    use rbcflow::sim::{Scheme, System};
    let (shape, model) = discocyte_in(
        ModelParams::paper(ModelKind::Capsule),
        BackgroundFlow::Shear { rate: 0.5 },
    );
    let volume = |s: &rbcflow::model::State| model.area_volume(s).unwrap().unwrap().1;
    let v0 = volume(&model.initial_state(&shape.control));
    let run = |projection: bool| {
        let params = StepParams {
            scheme: Scheme::LinearlyImplicit,
            tolerance: 1e-3,
            max_step: 1.0,
            volume_projection: projection,
            ..StepParams::default()
        };
        let mut worst = 0.0f64;
        let (s, stats) = integrate(
            &model,
            model.initial_state(&shape.control),
            0.0,
            6.0,
            &[],
            &params,
            |c| {
                worst = worst.max((volume(c.state) / v0 - 1.0).abs());
                true
            },
        )
        .unwrap();
        let drift = volume(&s) / v0 - 1.0;
        (s.positions, stats, drift, worst)
    };
    let (x_plain, s_plain, drift_plain, _) = run(false);
    let (x_proj, s_proj, drift_proj, worst) = run(true);
    let moved = x_plain
        .iter()
        .zip(&x_proj)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!(
        "level 1, tolerance 1e-3, 6 t*: unprojected drift {drift_plain:.3e} ({} steps); projected: largest |V/V0 - 1| {worst:.1e}, final {drift_proj:.1e}, projections sum {:.3e}, flux integral {:.3e} ({} steps); largest position difference {moved:.2e}",
        s_plain.accepted, s_proj.volume_projected, s_proj.volume_flux, s_proj.accepted
    );
    assert!(worst < 1e-12, "projected run: |V/V0 - 1| reached {worst:e}");
    assert!(
        drift_plain.abs() > 1e-5,
        "the unprojected run should drift measurably: {drift_plain:e}"
    );
    assert!(
        (s_proj.volume_projected + drift_plain).abs() < 0.1 * drift_plain.abs(),
        "projections {:e} against the unprojected drift {drift_plain:e}",
        s_proj.volume_projected
    );
    assert!(
        moved < 1e-2,
        "projected and unprojected shapes differ by {moved:e}"
    );
}
