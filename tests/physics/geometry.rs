//! Geometry of the limit surfaces against exact answers: sphere area, volume and curvature
//! with measured convergence rates, Gauss-Bonnet, the spheroid and the Evans-Fung shape.

use crate::common;

use std::f64::consts::PI;

use common::reference::Table;
use common::{element_samples, rate};
use rbcflow::measures::Measures;
use rbcflow::shapes::{Axis, EvansFung, Shape, ShapeKind, ShapeSpec};
use rbcflow::tabulate::{QuadratureParams, Tabulation};

fn build(kind: ShapeKind, axis: Axis, level: usize) -> Shape {
    ShapeSpec { kind, axis, level }.build().unwrap()
}

fn measures(shape: &Shape) -> (Measures, Tabulation) {
    let tab = Tabulation::new(&shape.surface, QuadratureParams::default()).unwrap();
    (Measures::compute(&tab, &shape.control), tab)
}

/// Mesh size of the icosahedral level: the edge length of the level-N geodesic sphere is
/// about 1.05 * 2^-N.
fn h(level: usize) -> f64 {
    1.05 / 2f64.powi(level as i32)
}

#[test]
fn sphere_area_volume_converge() {
    let levels = [1usize, 2, 3, 4, 5];
    let mut ea = Vec::new();
    let mut ev = Vec::new();
    println!("level  area error   volume error");
    for &n in &levels {
        let (m, _) = measures(&build(ShapeKind::Sphere, Axis::Z, n));
        let a = (m.area - 4.0 * PI).abs() / (4.0 * PI);
        let v = (m.volume - 4.0 * PI / 3.0).abs() / (4.0 * PI / 3.0);
        println!("{n:5}  {a:.3e}    {v:.3e}");
        ea.push(a);
        ev.push(v);
    }
    let hs: Vec<f64> = levels.iter().map(|&n| h(n)).collect();
    let (ra, rv) = (rate(&hs[2..], &ea[2..]), rate(&hs[2..], &ev[2..]));
    println!("measured rates (levels 3-5): area {ra:.2}, volume {rv:.2}");
    let mut t = Table::new(
        "sphere-measures",
        &["quantity", "level 1", "2", "3", "4", "5", "rate (3-5)"],
        1e-6,
    );
    t.row("sphere area rel. error", &[ea.clone(), vec![ra]].concat());
    t.row("sphere volume rel. error", &[ev.clone(), vec![rv]].concat());
    t.check();
    assert!(ra > 3.5 && rv > 3.5, "rates {ra} {rv}");
    assert!(
        ea[2] < 1e-3 && ev[2] < 1e-3,
        "level 3 errors {} {}",
        ea[2],
        ev[2]
    );
}

/// H = -1 on the unit sphere. Loop surfaces are not curvature-continuous at extraordinary
/// vertices, and the surface near one is self-similar under subdivision: the mean-curvature
/// defect is a fixed function of the ring distance from a valence-5 vertex (about 0.7% in
/// its first two rings at every level, 1.8% at the vertex itself), so the largest error does
/// not vanish with refinement; the region it occupies shrinks as 2^-N. We therefore assert:
/// the area-weighted RMS error converges at a measured rate; the largest error at physical
/// distance > 0.3 from every valence-5 vertex converges at a measured rate; the largest error
/// anywhere (samples within 1e-7 of corners and on edges included) stays bounded (measured
/// 2.04%, 1.78%, 1.81%, 1.81% at levels 2-5; asserted below 2.1%).
#[test]
fn sphere_mean_curvature_converges_and_is_bounded_at_valence_5() {
    let levels = [2usize, 3, 4, 5];
    let (mut rms, mut far, mut all) = (Vec::new(), Vec::new(), Vec::new());
    for &n in &levels {
        let s = build(ShapeKind::Sphere, Axis::Z, n);
        let mesh = s.surface.mesh();
        let limit = s.surface.limit().positions(&s.control);
        let evs: Vec<_> = (0..mesh.n_vertices())
            .filter(|&v| mesh.valence(v) == 5)
            .map(|v| limit[v])
            .collect();
        let (mut f, mut a) = (0.0f64, 0.0f64);
        for e in 0..s.surface.n_elements() {
            for &(xi, eta) in &element_samples() {
                let p = s.surface.evaluate(&s.control, e, xi, eta).unwrap();
                let err = (p.mean_curvature() * p.x.norm() + 1.0).abs();
                a = a.max(err);
                if evs.iter().all(|c| (p.x - c).norm() > 0.3) {
                    f = f.max(err);
                }
            }
        }
        let tab = Tabulation::new(&s.surface, QuadratureParams::default()).unwrap();
        let e2 = tab.integrate(&s.control, |p| (p.mean_curvature() + 1.0).powi(2));
        let r = (e2 / (4.0 * PI)).sqrt();
        println!("level {n}: mean curvature RMS error {r:.3e}, max at distance > 0.3 from valence 5 {f:.3e}, max anywhere {a:.3e}");
        rms.push(r);
        far.push(f);
        all.push(a);
    }
    let hs: Vec<f64> = levels.iter().map(|&n| h(n)).collect();
    let (r_rms, r_far) = (rate(&hs, &rms), rate(&hs[1..], &far[1..]));
    println!("rates: RMS {r_rms:.2}, far max {r_far:.2}");
    let mut t = Table::new(
        "sphere-mean-curvature",
        &["quantity", "level 2", "3", "4", "5", "rate"],
        1e-6,
    );
    t.row("sphere H RMS error", &[rms.clone(), vec![r_rms]].concat());
    t.row(
        "sphere max H error, > 0.3 from valence 5 (rate 3-5)",
        &[far.clone(), vec![r_far]].concat(),
    );
    t.row(
        "sphere max H error anywhere",
        &[all.clone(), vec![rate(&hs, &all)]].concat(),
    );
    t.check();
    assert!(r_rms > 0.8, "RMS rate {r_rms}");
    assert!(r_far > 1.5, "far-field rate {r_far}");
    assert!(all.iter().all(|&e| e < 0.021), "largest errors {all:?}");
}

/// The integral of the Gaussian curvature is 4 pi (Gauss-Bonnet, genus 0) on every shape.
/// The only error is quadrature error: it is below 5e-6 with the default rule and falls to
/// rounding with a finer one (degree 24, 20 rings at valence-5 corners), which shows that
/// the evaluation itself is exact, including at the extraordinary vertices.
#[test]
fn gauss_bonnet_on_every_shape() {
    let kinds = [
        ShapeKind::Sphere,
        ShapeKind::Spheroid { aspect: 2.0 },
        ShapeKind::Spheroid { aspect: 0.5 },
        ShapeKind::Biconcave,
    ];
    let fine = QuadratureParams {
        degree: 24,
        irregular_depth: 20,
    };
    let (mut worst_default, mut worst_fine) = (0.0f64, 0.0f64);
    for kind in kinds {
        for level in 0..=3 {
            let s = build(kind, Axis::X, level);
            let mut errs = [0.0; 2];
            for (k, params) in [QuadratureParams::default(), fine].into_iter().enumerate() {
                let tab = Tabulation::new(&s.surface, params).unwrap();
                let total = tab.integrate(&s.control, |p| p.gaussian_curvature());
                errs[k] = (total / (4.0 * PI) - 1.0).abs();
            }
            println!(
                "{kind:?} level {level}: int K dA / 4 pi - 1 = {:.2e} (default), {:.2e} (fine)",
                errs[0], errs[1]
            );
            worst_default = worst_default.max(errs[0]);
            worst_fine = worst_fine.max(errs[1]);
        }
    }
    assert!(worst_default < 5e-6, "Gauss-Bonnet error {worst_default:e}");
    assert!(
        worst_fine < 1e-9,
        "Gauss-Bonnet error with the fine rule {worst_fine:e}"
    );
}

#[test]
fn biconcave_volume_reduced_volume_and_profile() {
    let exact_v = EvansFung::reduced_volume();
    let profile = EvansFung::new();
    println!("Evans-Fung exact reduced volume {exact_v:.6}");
    assert!((exact_v - 0.64).abs() < 0.01);
    let (mut mid_err, mut vol_err, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for level in 2..=4 {
        let s = build(ShapeKind::Biconcave, Axis::Z, level);
        let (m, tab) = measures(&s);
        let on_profile = s
            .surface
            .limit()
            .positions(&s.control)
            .iter()
            .map(|p| profile.distance(p))
            .fold(0.0, f64::max);
        let mid = (0..s.surface.n_elements())
            .map(|e| {
                let p = s
                    .surface
                    .evaluate(&s.control, e, 1.0 / 3.0, 1.0 / 3.0)
                    .unwrap();
                profile.distance(&p.x)
            })
            .fold(0.0, f64::max);
        let areas = tab.element_integrals(&s.control, |_| 1.0);
        let ratio = areas.iter().cloned().fold(0.0, f64::max)
            / areas.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "level {level}: V = {:.6} (4pi/3 = {:.6}), v = {:.5}, limit points off profile {on_profile:.1e}, element centroids off profile {mid:.2e}, element area ratio {ratio:.2}",
            m.volume,
            4.0 * PI / 3.0,
            m.reduced_volume
        );
        assert!(on_profile < 1e-10);
        assert!((m.reduced_volume - exact_v).abs() < 0.01);
        assert!((m.volume / (4.0 * PI / 3.0) - 1.0).abs() < 2e-3);
        assert!(ratio < 4.0, "element area ratio {ratio}");
        mid_err.push(mid);
        vol_err.push((m.volume / (4.0 * PI / 3.0) - 1.0).abs());
        ratios.push(ratio);
    }
    assert!(
        mid_err[2] < mid_err[0] / 4.0,
        "centroid distance does not converge: {mid_err:?}"
    );
    let hs = [h(2), h(3), h(4)];
    let mut t = Table::new(
        "biconcave-profile",
        &["quantity", "level 2", "3", "4", "rate"],
        1e-6,
    );
    t.row(
        "biconcave volume error, abs(V/(4 pi/3) - 1)",
        &[vol_err.clone(), vec![rate(&hs, &vol_err)]].concat(),
    );
    t.row(
        "biconcave element centroid off the Evans-Fung profile",
        &[mid_err.clone(), vec![rate(&hs, &mid_err)]].concat(),
    );
    t.row(
        "biconcave element-area ratio max/min (rate: its growth exponent)",
        &[ratios.clone(), vec![rate(&hs, &ratios)]].concat(),
    );
    t.check();
}

/// Spheroid: volume 4 pi/3, semi-axes from the second moment, symmetry axis where asked.
#[test]
fn spheroid_volume_and_axes() {
    for (aspect, axis) in [(2.0, Axis::Z), (0.5, Axis::X), (1.5, Axis::Y)] {
        let s = build(ShapeKind::Spheroid { aspect }, axis, 3);
        let (m, _) = measures(&s);
        assert!(
            (m.volume / (4.0 * PI / 3.0) - 1.0).abs() < 1e-3,
            "volume {}",
            m.volume
        );
        // Solid ellipsoid: Sigma_kk = V c_k^2 / 5 with semi-axes c_k.
        let sc = aspect.cbrt();
        let i = axis.index();
        let along = (5.0 * m.second_moment[i][i] / m.volume).sqrt();
        let across = (5.0 * m.second_moment[(i + 1) % 3][(i + 1) % 3] / m.volume).sqrt();
        println!("aspect {aspect} axis {axis:?}: semi-axes {along:.5} (exact {:.5}), {across:.5} (exact {:.5})", sc / aspect, sc);
        assert!((along - sc / aspect).abs() < 1e-3);
        assert!((across - sc).abs() < 1e-3);
        assert!(m.centroid.iter().all(|c| c.abs() < 1e-12));
    }
}

/// The local area change of figure 6 (nodal areas `A_j = int N_j dS` of the deformed
/// surface over the reference's, minus 1) against the exact area ratio of an affine
/// stretch `x -> diag(a, 1, 1) x` of the sphere, `J = det F |F^-T n| = (n_x^2 + a^2 (1 -
/// n_x^2))^(1/2)`, at the limit normals of the control vertices. `A_j` averages `J` over
/// the support of `N_j` (width `O(h)`), so the error falls as `h^2`.
#[test]
fn nodal_area_change_of_a_stretched_sphere_converges_to_the_exact_ratio() {
    use rbcflow::membrane::incompressibility::nodal_areas;
    use rbcflow::membrane::{MechanicsParams, MembraneQuadrature};
    let a = 1.3;
    let mut errors = Vec::new();
    for level in [2usize, 3, 4] {
        let shape = build(ShapeKind::Sphere, Axis::Z, level);
        let quad = MembraneQuadrature::new(&shape.surface, MechanicsParams::default()).unwrap();
        let stretched: Vec<_> = shape
            .control
            .iter()
            .map(|p| rbcflow::mesh::Point::new(a * p.x, p.y, p.z))
            .collect();
        let before = nodal_areas(&quad, &shape.control).unwrap();
        let after = nodal_areas(&quad, &stretched).unwrap();
        let normals = shape.surface.limit().normals(&shape.control);
        let err = before
            .iter()
            .zip(&after)
            .zip(&normals)
            .map(|((b, f), n)| {
                let exact = (n.x * n.x + a * a * (1.0 - n.x * n.x)).sqrt();
                (f / b - exact).abs()
            })
            .fold(0.0, f64::max);
        println!("level {level}: max |A_j/A_j0 - J| = {err:.3e}");
        errors.push(err);
    }
    // Measured: 1.57e-2, 4.11e-3, 1.04e-3 (levels 2-4): order 1.9-2.0.
    for w in errors.windows(2) {
        let r = (w[0] / w[1]).log2();
        assert!(r > 1.7 && r < 2.4, "rate {r}, errors {errors:?}");
    }
}
