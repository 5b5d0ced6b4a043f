//! Quasi-spherical reference shapes (issue 5): relaxation from the discocyte with local
//! (nodal) area conservation, `rbcflow::model::reference`. Run with `--nocapture` to see
//! the measured numbers that the bounds are set against; `measure_quasi_spheres` (ignored)
//! prints the numbers of `docs/design.md` (`LEVEL=2 C0=4 SYMMETRY=free cargo test
//! --release --test physics reference:: -- --ignored --nocapture`; defaults level 2, C0 = 0,
//! axisymmetric).

use crate::common;

use common::build;
use nalgebra::{Matrix3, Vector3};
use rbcflow::measures::{reduced_volume, Measures};
use rbcflow::membrane::area::{area, volume};
use rbcflow::membrane::incompressibility::nodal_areas;
use rbcflow::membrane::{Hyperelastic, HyperelasticLaw, MembraneEnergy, MembraneQuadrature};
use rbcflow::model::reference::{relax, QuasiSphere, QuasiSphereParams, Symmetry};
use rbcflow::model::{Model, ModelError, ModelKind, ModelParams, ReferenceKind};
use rbcflow::scene::cache::{load_or_relax, CacheKey, Outcome};
use rbcflow::scene::Scene;
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec};
use rbcflow::stokes::{BackgroundFlow, StokesParams};
use rbcflow::Point;

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.3e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Prints the report and returns the semi-axes (ascending) of the ellipsoid with the same
/// volume second moment, `a_k = sqrt(5 lambda_k / V)`, with their directions.
fn summary(
    quad: &MembraneQuadrature,
    disc: &[Point],
    q: &QuasiSphere,
) -> ([f64; 3], [Vector3<f64>; 3]) {
    let r = &q.report;
    println!(
        "v {:.6} -> {:.8}; nodal |dA/A| max {:.2e} rms {:.2e}; pointwise |J/J0 - 1| max {:.3e} rms {:.3e}",
        r.initial_reduced_volume,
        r.reduced_volume,
        r.max_nodal_area_change,
        r.rms_nodal_area_change,
        r.max_point_area_change,
        r.rms_point_area_change
    );
    println!(
        "symmetry {:?} about e3 = ({:.4}, {:.4}, {:.4}): s_k = [{}], multipliers mu_k = [{}] K, |F_s|/|F_H| = {:.2e}",
        r.params.symmetry,
        r.frame[2][0],
        r.frame[2][1],
        r.frame[2][2],
        sci(&r.symmetry_residual),
        sci(&r.symmetry_multipliers),
        r.symmetry_force_ratio
    );
    println!(
        "W_H/(8 pi k_b) {:.5} -> {:.5}; regulariser {:.3e}; E {:.5} -> {:.5} (last functional at the start {:.5}); {} stages, {} iterations, {} evaluations",
        r.initial_bending,
        r.bending,
        r.regulariser,
        r.initial_energy,
        r.final_energy,
        r.final_functional_at_initial,
        r.stages.len(),
        r.iterations,
        r.evaluations
    );
    let sk = Hyperelastic::new(
        quad.clone().into(),
        HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 2.0,
        },
        &q.control,
    )
    .unwrap();
    println!(
        "Skalak (G_s = 1, C = 2) energy of the discocyte relative to the reference: {:.5} mu_s R^2",
        sk.energy(disc).unwrap()
    );
    let m = Measures::compute(quad.tabulation(), &q.control);
    let s = Matrix3::from_fn(|i, j| m.second_moment[i][j]);
    let eig = s.symmetric_eigen();
    let mut axes: Vec<(f64, Vector3<f64>)> = eig
        .eigenvalues
        .iter()
        .zip(eig.eigenvectors.column_iter())
        .map(|(l, v)| ((5.0 * l / m.volume).sqrt(), v.into_owned()))
        .collect();
    axes.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!(
        "equivalent-ellipsoid semi-axes {:.5} {:.5} {:.5} (shortest along ({:.3}, {:.3}, {:.3}), longest along ({:.3}, {:.3}, {:.3})); longest/shortest {:.4}",
        axes[0].0,
        axes[1].0,
        axes[2].0,
        axes[0].1.x,
        axes[0].1.y,
        axes[0].1.z,
        axes[2].1.x,
        axes[2].1.y,
        axes[2].1.z,
        axes[2].0 / axes[0].0
    );
    for (a, b) in axes.iter().zip(&r.semi_axes) {
        assert!(
            (a.0 - b).abs() < 1e-12,
            "report semi-axes {:?}",
            r.semi_axes
        );
    }
    (
        [axes[0].0, axes[1].0, axes[2].0],
        [axes[0].1, axes[1].1, axes[2].1],
    )
}

/// Azimuthal Fourier amplitudes `|int_S rho e^{i m phi} dS| / int_S rho dS`, `m = 1..=7`,
/// of the surface `ctrl` in cylindrical coordinates `(rho, phi)` about the axis `frame[2]`
/// through the area centroid (`frame` as in the report: `e1, e2, e3`). Zero for an
/// axisymmetric surface.
fn azimuthal_spectrum(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    frame: &[[f64; 3]; 3],
) -> Vec<f64> {
    let e = frame.map(|c| Vector3::new(c[0], c[1], c[2]));
    let pts = quad.points(ctrl).unwrap();
    let a: f64 = pts.iter().map(|(_, w)| w).sum();
    let c = pts.iter().map(|(p, w)| p.x * *w).sum::<Point>() / a;
    let mut sum = [(0.0f64, 0.0f64); 8];
    let mut norm = 0.0;
    for (p, w) in &pts {
        let y = p.x - c;
        let (u, v) = (y.dot(&e[0]), y.dot(&e[1]));
        let (rho, phi) = ((u * u + v * v).sqrt(), v.atan2(u));
        norm += w * rho;
        for (m, s) in sum.iter_mut().enumerate() {
            s.0 += w * rho * (m as f64 * phi).cos();
            s.1 += w * rho * (m as f64 * phi).sin();
        }
    }
    sum[1..].iter().map(|s| s.0.hypot(s.1) / norm).collect()
}

/// The constraints measured independently on the returned control points: reduced volume
/// and nodal areas of the discocyte, pointwise area ratio (only damped by the regulariser;
/// bounds above the measured maxima of `docs/design.md`, 2.4e-2 and 6.7e-3 at level 2).
fn check_constraints(quad: &MembraneQuadrature, disc: &[Point], q: &QuasiSphere) {
    let params = &q.report.params;
    let v = reduced_volume(
        area(quad, &q.control, None).unwrap(),
        volume(quad, &q.control, None).unwrap(),
    );
    assert!((v - 0.96).abs() < params.volume_tol, "v = {v}");
    let a0 = nodal_areas(quad, disc).unwrap();
    let a = nodal_areas(quad, &q.control).unwrap();
    let max_da = a
        .iter()
        .zip(&a0)
        .map(|(a, b)| (a / b - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(max_da < params.area_tol, "max |A_j/A0_j - 1| = {max_da}");
    assert!(
        q.report.max_point_area_change < 0.03 && q.report.rms_point_area_change < 0.01,
        "pointwise |J/J0 - 1| max {} rms {}",
        q.report.max_point_area_change,
        q.report.rms_point_area_change
    );
}

/// Every stage's energy is non-increasing, and the relaxed shape has a lower relaxation
/// energy (under the last stage's functional, and against the first stage's start) and a
/// lower Helfrich energy than the discocyte.
fn check_energies(q: &QuasiSphere) {
    let r = &q.report;
    for (k, s) in r.stages.iter().enumerate() {
        for w in s.energies.windows(2) {
            assert!(
                w[1] <= w[0],
                "stage {k}: energy rose from {} to {}",
                w[0],
                w[1]
            );
        }
    }
    assert!(
        r.final_energy < r.final_functional_at_initial,
        "final relaxation energy {} not below the same functional at the start, {}",
        r.final_energy,
        r.final_functional_at_initial
    );
    assert!(
        r.final_energy < r.initial_energy,
        "final relaxation energy {} not below the initial {}",
        r.final_energy,
        r.initial_energy
    );
    assert!(
        r.bending < r.initial_bending,
        "Helfrich energy {} not below the discocyte's {}",
        r.bending,
        r.initial_bending
    );
}

#[test]
fn quasi_sphere_from_the_discocyte_is_oblate_with_v_096_and_the_discocyte_nodal_areas() {
    check_oblate(0.0);
}

/// At C0* = 4 the oblate shape is also unstable to the m = 3 mode (not held by the l = 2
/// constraints alone, with which this relaxation did not converge).
#[test]
fn quasi_sphere_with_c0_4_is_oblate() {
    check_oblate(4.0);
}

/// The paper's quasi-sphere with `C0 = c0` at level 2 (default: axisymmetric).
fn check_oblate(c0: f64) {
    let (shape, quad) = build(ShapeKind::Biconcave, 2);
    let params = QuasiSphereParams::paper(c0);
    assert_eq!(params.symmetry, Symmetry::Axisymmetric);
    let t = std::time::Instant::now();
    let q = relax(&quad, &shape.control, &params).unwrap();
    println!("level 2, C0 = {c0}: {:.1} s", t.elapsed().as_secs_f64());
    let (axes, dirs) = summary(&quad, &shape.control, &q);
    check_constraints(&quad, &shape.control, &q);
    check_energies(&q);
    let r = &q.report;
    let max_s = r
        .symmetry_residual
        .iter()
        .fold(0.0f64, |m, s| m.max(s.abs()));
    assert!(
        max_s < params.symmetry_tol,
        "s_k = {:?}",
        r.symmetry_residual
    );
    // Axisymmetric beyond the constrained moments: the azimuthal modes m = 1..7 of the
    // result are at the level of the mesh's anisotropy (largest measured 6.1e-5 at C0 = 0,
    // 8.8e-5 at C0* = 4, both m = 4; 0.09 at m = 3 when C0* = 4 is relaxed without the
    // m = 3 constraint).
    let spectrum = azimuthal_spectrum(&quad, &q.control, &r.frame);
    println!("azimuthal amplitudes m = 1..7: [{}]", sci(&spectrum));
    assert!(
        spectrum.iter().all(|a| *a < 1e-3),
        "not axisymmetric: {spectrum:?}"
    );
    // Oblate about the discocyte's axis (z): two equal long semi-axes, a short one along
    // z. Measured 0.8843, 1.2975, 1.2976 (C0 = 0) and 0.8840, 1.2977, 1.2977 (C0* = 4):
    // the equal pair agrees to 3e-5, the mesh being only icosahedrally symmetric.
    assert!(
        (axes[2] - axes[1]).abs() < 1e-3 * axes[2],
        "long semi-axes not equal: {axes:?}"
    );
    assert!(axes[0] < 0.8 * axes[1], "not oblate: {axes:?}");
    assert!(dirs[0].z.abs() > 0.9999, "short axis along {:?}", dirs[0]);
    assert!(
        (r.frame[2][2].abs() - 1.0).abs() < 1e-12,
        "frame {:?}",
        r.frame
    );
    // The oblate shape is (nearly) a stationary point of the free problem: the constraint
    // force is small against the bending force (measured in docs/design.md).
    assert!(
        r.symmetry_force_ratio < 0.05,
        "|F_s|/|F_H| = {}",
        r.symmetry_force_ratio
    );
}

/// Semi-axes (ascending) of a prolate shape of aspect 1.5, axisymmetric to 1 %.
fn assert_prolate_of_aspect_1p5(axes: &[f64; 3]) {
    assert!(
        axes[2] / axes[0] > 1.4 && axes[2] / axes[0] < 1.6,
        "aspect {}",
        axes[2] / axes[0]
    );
    assert!(axes[1] / axes[0] < 1.01, "not axisymmetric: {axes:?}");
}

#[test]
fn free_quasi_sphere_from_the_discocyte_is_prolate() {
    let (shape, quad) = build(ShapeKind::Biconcave, 2);
    let params = QuasiSphereParams::paper(0.0).with_symmetry(Symmetry::Free);
    let t = std::time::Instant::now();
    let q = relax(&quad, &shape.control, &params).unwrap();
    println!("level 2, C0 = 0, free: {:.1} s", t.elapsed().as_secs_f64());
    let (axes, dirs) = summary(&quad, &shape.control, &q);
    check_constraints(&quad, &shape.control, &q);
    check_energies(&q);
    // The oblate branch is left for the prolate minimum (Seifert et al. 1991: prolate for
    // v > 0.65 at C0 = 0): measured semi-axes 0.996, 0.998, 1.50, i.e. a prolate spheroid-like
    // shape of aspect 1.5 (v = 0.96 exactly for a prolate spheroid of aspect 1.5), nearly
    // axisymmetric about its long axis, which lies in the discocyte's plane.
    assert_prolate_of_aspect_1p5(&axes);
    assert!(dirs[2].z.abs() < 1e-2, "long axis along {:?}", dirs[2]);
    assert_eq!(q.report.symmetry_multipliers, vec![0.0; 6]);
}

#[test]
fn prolate_quasi_sphere_takes_the_chosen_long_axis() {
    // The discocyte's axis is z; its plane is (x, y). The free relaxation lets the mesh
    // pick the long axis in that plane; `ProlateY` holds the shape axisymmetric about y.
    let (shape, quad) = build(ShapeKind::Biconcave, 2);
    let t = std::time::Instant::now();
    let params = QuasiSphereParams::paper(0.0).with_symmetry(Symmetry::ProlateY);
    let q = relax(&quad, &shape.control, &params).unwrap();
    println!(
        "level 2, C0 = 0, prolate about y: {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let (axes, dirs) = summary(&quad, &shape.control, &q);
    check_constraints(&quad, &shape.control, &q);
    check_energies(&q);
    assert_prolate_of_aspect_1p5(&axes);
    assert!(
        dirs[2].y.abs() > 1.0 - 1e-6,
        "long axis along {:?}",
        dirs[2]
    );
    // The same minimum as the free relaxation's, only oriented: the constraint holds
    // what the free problem would do anyway, so its force is small against the bending
    // force, and the bending energy is the free relaxation's (measured in docs/design.md).
    let free = relax(
        &quad,
        &shape.control,
        &QuasiSphereParams::paper(0.0).with_symmetry(Symmetry::Free),
    )
    .unwrap();
    println!(
        "bending: prolate about y {:.6}, free {:.6}",
        q.report.bending, free.report.bending
    );
    assert!(
        q.report.symmetry_force_ratio < 0.05,
        "|F_s|/|F_H| = {}",
        q.report.symmetry_force_ratio
    );
    assert!(
        (q.report.bending / free.report.bending - 1.0).abs() < 1e-2,
        "bending {} against the free {}",
        q.report.bending,
        free.report.bending
    );
}

#[test]
fn a_prolate_long_axis_off_the_discocyte_plane_is_rejected() {
    let (shape, quad) = build(ShapeKind::Biconcave, 1);
    let params = QuasiSphereParams::paper(0.0).with_symmetry(Symmetry::ProlateZ);
    let e = relax(&quad, &shape.control, &params)
        .unwrap_err()
        .to_string();
    assert!(e.contains("ProlateZ") && e.contains("plane"), "{e}");
}

#[test]
fn a_sphere_with_the_volume_of_a_sphere_stays_put() {
    let (_, control, quad, params) = sphere_case(2);
    let v0 = params.reduced_volume;
    let q = relax(&quad, &control, &params).unwrap();
    let moved = q
        .control
        .iter()
        .zip(&control)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!(
        "sphere: v_h = {v0:.8}, max displacement {moved:.3e}, {} stages, {} iterations",
        q.report.stages.len(),
        q.report.iterations
    );
    // Measured 2.9e-5 (the discrete sphere is not exactly a Helfrich critical point).
    assert!(moved < 1e-4, "the sphere moved by {moved}");
    assert!((q.report.bending - 1.0).abs() < 1e-3);
}

#[test]
fn invalid_parameters_are_rejected_by_name() {
    let (shape, quad) = build(ShapeKind::Biconcave, 1);
    for (p, name) in [
        (
            QuasiSphereParams {
                reduced_volume: 1.2,
                ..QuasiSphereParams::paper(0.0)
            },
            "reduced_volume",
        ),
        (
            QuasiSphereParams {
                area_modulus: 0.0,
                ..QuasiSphereParams::paper(0.0)
            },
            "area_modulus",
        ),
    ] {
        let e = relax(&quad, &shape.control, &p).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

#[test]
#[ignore]
fn measure_quasi_spheres() {
    let level: usize = std::env::var("LEVEL")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let c0: f64 = std::env::var("C0")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0);
    let symmetry = match std::env::var("SYMMETRY").as_deref() {
        Ok("free") => Symmetry::Free,
        Ok("prolate-x") => Symmetry::ProlateX,
        Ok("prolate-y") => Symmetry::ProlateY,
        Ok("prolate-z") => Symmetry::ProlateZ,
        Ok("axisymmetric") | Err(_) => Symmetry::Axisymmetric,
        Ok(other) => panic!(
            "SYMMETRY = {other:?}: allowed \"axisymmetric\" | \"free\" | \"prolate-x\" | \"prolate-y\" | \"prolate-z\""
        ),
    };
    // AXIS: the discocyte's symmetry axis ("x", "y", default "z").
    let axis = match std::env::var("AXIS").as_deref() {
        Ok("x") => Axis::X,
        Ok("y") => Axis::Y,
        _ => Axis::Z,
    };
    let shape = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis,
        level,
    }
    .build()
    .unwrap();
    let quad = MembraneQuadrature::new(&shape.surface, Default::default()).unwrap();
    let t = std::time::Instant::now();
    let params = QuasiSphereParams {
        max_stages: std::env::var("MAX_STAGES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(40),
        ..QuasiSphereParams::paper(c0).with_symmetry(symmetry)
    };
    let q = relax(&quad, &shape.control, &params).unwrap();
    println!(
        "level {level}, C0 = {c0}, {symmetry:?}: {:.1} s",
        t.elapsed().as_secs_f64()
    );
    summary(&quad, &shape.control, &q);
    println!(
        "azimuthal amplitudes m = 1..7: [{}]",
        sci(&azimuthal_spectrum(&quad, &q.control, &q.report.frame))
    );
    for (k, s) in q.report.stages.iter().enumerate() {
        println!(
            "  stage {k}: goal {:.4}, v {:.7}, max dA {:.2e}, max |s_k| {:.2e}, F.M^-1.F {:.2e}, {} steps",
            s.goal,
            s.reduced_volume,
            s.max_area_change,
            s.max_symmetry_residual,
            s.dissipation,
            s.energies.len() - 1
        );
    }
}

/// A unique empty directory under the system temporary directory.
fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rbcflow-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The sphere at `level` with its own reduced volume as the goal (a cheap relaxation).
fn sphere_case(
    level: usize,
) -> (
    ShapeSpec,
    Vec<Point>,
    std::sync::Arc<MembraneQuadrature>,
    QuasiSphereParams,
) {
    let spec = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level,
    };
    let (shape, quad) = build(ShapeKind::Sphere, level);
    let v0 = reduced_volume(
        area(&quad, &shape.control, None).unwrap(),
        volume(&quad, &shape.control, None).unwrap(),
    );
    let params = QuasiSphereParams {
        reduced_volume: v0,
        ..QuasiSphereParams::paper(0.0)
    };
    (spec, shape.control, quad, params)
}

fn bits(p: &[Point]) -> Vec<u64> {
    p.iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

#[test]
fn cached_reference_round_trips_bit_for_bit_and_mismatches_are_not_used() {
    let dir = temp_dir("cache");
    let (spec, ctrl, quad, params) = sphere_case(1);
    let key = CacheKey::new(&spec, &ctrl, &params);
    let mut relaxations = 0;
    let mut relax_counted = |p: &QuasiSphereParams| {
        relaxations += 1;
        relax(&quad, &ctrl, p)
    };
    // First run relaxes and saves.
    let (q1, o1) = load_or_relax(&dir, &key, || relax_counted(&params)).unwrap();
    let Outcome::Relaxed { path, saved, .. } = o1 else {
        panic!("first run loaded: {o1:?}")
    };
    assert!(saved && path.exists(), "{path:?}");
    // Second run loads the same points bit for bit, and the same report.
    let (q2, o2) = load_or_relax(&dir, &key, || -> Result<_, ModelError> {
        panic!("second run relaxed")
    })
    .unwrap();
    assert_eq!(o2, Outcome::Loaded(path.clone()));
    assert_eq!(bits(&q1.control), bits(&q2.control));
    assert_eq!(q1.report, q2.report);
    // A file holding another key under this key's name (e.g. a hash collision or a file
    // copied by hand) is not used.
    let other = QuasiSphereParams {
        symmetry_tol: 2e-6,
        ..params
    };
    let key2 = CacheKey::new(&spec, &ctrl, &other);
    assert_ne!(key2.file_name(), key.file_name());
    std::fs::copy(&path, dir.join(key2.file_name())).unwrap();
    let (q3, o3) = load_or_relax(&dir, &key2, || relax_counted(&other)).unwrap();
    match &o3 {
        Outcome::Relaxed { reason, saved, .. } => {
            assert!(reason.contains("has key") && *saved, "{reason}")
        }
        o => panic!("mismatching file used: {o:?}"),
    }
    assert_eq!(q3.report.params, other);
    // Different initial points: another key, another file.
    let moved: Vec<Point> = ctrl.iter().map(|p| p * (1.0 + 1e-15)).collect();
    assert_ne!(CacheKey::new(&spec, &moved, &params), key);
    // A corrupt file is reported and replaced.
    std::fs::write(&path, "{\"key\": ").unwrap();
    let (q4, o4) = load_or_relax(&dir, &key, || relax_counted(&params)).unwrap();
    match &o4 {
        Outcome::Relaxed { reason, .. } => assert!(reason.contains("corrupt"), "{reason}"),
        o => panic!("corrupt file used: {o:?}"),
    }
    assert_eq!(bits(&q4.control), bits(&q1.control));
    assert_eq!(relaxations, 3);
    // A precomputed reference with the wrong parameters is refused by the model.
    let mut model = ModelParams::paper(ModelKind::VesicleCapsule);
    model.reference = ReferenceKind::QuasiSphere;
    let (shape, _) = build(ShapeKind::Sphere, 1);
    let e = Model::with_reference(
        model,
        BackgroundFlow::None,
        &shape.surface,
        &spec,
        &shape.control,
        StokesParams::default(),
        Some(q1),
    )
    .err()
    .expect("a reference with other parameters was accepted")
    .to_string();
    assert!(e.contains("relaxed with"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two processes (here: threads, each with its own lock file handle) that miss the same
/// key at once relax it once: the second waits for the first's lock and loads its file.
#[test]
fn a_reference_missed_twice_at_once_is_relaxed_once() {
    let dir = temp_dir("cache-lock");
    let (spec, ctrl, quad, params) = sphere_case(1);
    let key = CacheKey::new(&spec, &ctrl, &params);
    let relaxations = std::sync::atomic::AtomicUsize::new(0);
    let run = || {
        load_or_relax(&dir, &key, || {
            relaxations.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            // Long enough that the other thread misses the file and reaches the lock.
            std::thread::sleep(std::time::Duration::from_millis(1500));
            relax(&quad, &ctrl, &params)
        })
        .unwrap()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(run);
        let b = s.spawn(run);
        (a.join().unwrap(), b.join().unwrap())
    });
    assert_eq!(relaxations.load(std::sync::atomic::Ordering::SeqCst), 1);
    let loaded = [&a.1, &b.1]
        .iter()
        .filter(|o| matches!(o, Outcome::Loaded(_)))
        .count();
    assert_eq!(loaded, 1, "{:?} {:?}", a.1, b.1);
    assert_eq!(bits(&a.0.control), bits(&b.0.control));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scene_key_reference_symmetry() {
    let base = r#"
[shape]
kind = "biconcave"
level = 1
[model]
kind = "vesicle-capsule"
reference = "quasi-sphere"
[flow]
kind = "shear"
rate = 0.1
[time]
end = 1.0
"#;
    let resolve = |extra: &str| {
        Scene::from_toml(&base.replace(
            "reference = \"quasi-sphere\"",
            &format!("reference = \"quasi-sphere\"\n{extra}"),
        ))
        .and_then(|s| s.resolve())
    };
    let m = resolve("").unwrap().model;
    assert_eq!(m.reference_symmetry, Symmetry::Axisymmetric);
    assert_eq!(m.quasi_sphere_params(), Some(QuasiSphereParams::paper(0.0)));
    let m = resolve("reference_symmetry = \"free\"").unwrap().model;
    assert_eq!(m.quasi_sphere_params().unwrap().symmetry, Symmetry::Free);
    let m = resolve("reference_symmetry = \"prolate-x\"").unwrap().model;
    assert_eq!(
        m.quasi_sphere_params().unwrap().symmetry,
        Symmetry::ProlateX
    );
    let e = resolve("reference_symmetry = \"prolate\"")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("model.reference_symmetry")
            && e.contains("prolate")
            && e.contains("`axisymmetric`, `free`, `prolate-x`, `prolate-y`, `prolate-z`"),
        "{e}"
    );
    let e = Scene::from_toml(&base.replace(
        "reference = \"quasi-sphere\"",
        "reference_symmetry = \"free\"",
    ))
    .and_then(|s| s.resolve())
    .unwrap_err()
    .to_string();
    assert!(e.contains("model.reference_symmetry"), "{e}");
}
