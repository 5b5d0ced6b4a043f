//! The boundary integral solver against exact Stokes solutions on spheres.

use crate::common;

use std::f64::consts::PI;

use common::rate;
use common::reference::Table;
use rbcflow::mesh::Point;
use rbcflow::shapes::{Axis, Shape, ShapeKind, ShapeSpec};
use rbcflow::stokes::{BackgroundFlow, SolveMethod, StokesParams, StokesSolver};
use rbcflow::tabulate::{QuadratureParams, Tabulation};

fn sphere(level: usize) -> Shape {
    ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level,
    }
    .build()
    .unwrap()
}

/// Control coefficients of a vector field given at the limit points (interpolation).
fn coefficients(shape: &Shape, f: impl Fn(&Point, &Point) -> Point) -> Vec<Point> {
    let limit = shape.surface.limit();
    let x = limit.positions(&shape.control);
    let n = limit.normals(&shape.control);
    let values: Vec<Point> = x.iter().zip(&n).map(|(x, n)| f(x, n)).collect();
    limit.fit(&values).unwrap()
}

fn max_norm(v: &[Point]) -> f64 {
    v.iter().map(|p| p.norm()).fold(0.0, f64::max)
}

/// The errors against exact solutions on the sphere at levels 1-3, with their rates, in one
/// table (`tests/references/stokes-sphere.json`, docs/design.md "Stokes boundary integral
/// solver"):
/// - `PV int T.n dS = -4 pi I` at every collocation point, with the operator's quadrature;
/// - the single layer of the normal vanishes on a closed surface (scale: the single layer
///   of a unit density, 2/3);
/// - a sphere under the uniform traction 3U/(2a) translates with U (lambda = 1);
/// - Hadamard-Rybczynski: a spherical drop of radius a and viscosity ratio lambda, on which
///   the membrane exerts the force density (3/(4 pi a^3)) (F.x) n (net force F), has normal
///   surface velocity U.n with U = F (1 + lambda)/(2 pi a (2 + 3 lambda)).
#[test]
fn exact_sphere_solutions_converge() {
    let hs = [0.5, 0.25, 0.125];
    let mut table = Table::new(
        "stokes-sphere",
        &[
            "test (max error, relative)",
            "level 1",
            "level 2",
            "level 3",
            "rate",
        ],
        1e-6,
    );
    let mut add = |name: &str, errs: &[f64]| {
        let r = rate(&hs, errs);
        println!("{name}: {errs:?}, rate {r:.2}");
        table.row(name, &[errs.to_vec(), vec![r]].concat());
        r
    };
    let (mut flux, mut sn, mut tr) = (Vec::new(), Vec::new(), Vec::new());
    let u = Point::new(0.3, -0.2, 1.0);
    for level in [1, 2, 3] {
        let s = sphere(level);
        let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
        flux.push(
            solver
                .stresslet_flux(&s.control)
                .iter()
                .map(|m| (m + nalgebra::Matrix3::identity() * 4.0 * PI).norm() / (4.0 * PI))
                .fold(0.0, f64::max),
        );
        let op = solver.operator(&s.control, 1.0).unwrap();
        let v = op
            .velocity(&coefficients(&s, |_, n| *n), &BackgroundFlow::None)
            .unwrap();
        sn.push(max_norm(&v.collocation) / (2.0 / 3.0));
        let v = op
            .velocity(&coefficients(&s, |_, _| u * 1.5), &BackgroundFlow::None)
            .unwrap();
        tr.push(
            v.collocation
                .iter()
                .map(|w| (w - u).norm())
                .fold(0.0, f64::max)
                / u.norm(),
        );
    }
    add("`int T.n dS + 4 pi I`", &flux);
    assert!(flux[2] < flux[0] && flux[2] < 1e-3, "{flux:?}");
    let r = add("single layer of the normal", &sn);
    assert!(sn[2] < 1e-3 && r > 1.5, "{sn:?}");
    let r = add("translating sphere, u", &tr);
    assert!(tr[2] < 1e-3 && r > 1.5, "{tr:?}");
    let force = Point::new(0.0, 0.0, 1.0);
    for lambda in [0.1, 1.0, 5.0] {
        let mut errs = Vec::new();
        for level in [1, 2, 3] {
            let s = sphere(level);
            let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
            let op = solver.operator(&s.control, lambda).unwrap();
            let q = coefficients(&s, |x, n| n * (3.0 / (4.0 * PI) * force.dot(x)));
            let v = op.velocity(&q, &BackgroundFlow::None).unwrap();
            let ud = force * ((1.0 + lambda) / (2.0 * PI * (2.0 + 3.0 * lambda)));
            let normals = s.surface.limit().normals(&s.control);
            errs.push(
                v.collocation
                    .iter()
                    .zip(&normals)
                    .map(|(w, n)| (w.dot(n) - ud.dot(n)).abs())
                    .fold(0.0, f64::max)
                    / ud.norm(),
            );
        }
        let r = add(&format!("drop, lambda = {lambda}, u.n"), &errs);
        assert!(errs[2] < 1e-3 && r > 1.5, "lambda {lambda}: {errs:?}");
    }
    table.check();
}

/// A force-free membrane of any viscosity ratio is carried by a uniform flow and by a rigid
/// rotation.
#[test]
fn rigid_motions_carry_a_force_free_membrane() {
    let s = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::X,
        level: 2,
    }
    .build()
    .unwrap();
    let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    let zero = vec![Point::zeros(); s.control.len()];
    let flows = [
        BackgroundFlow::Uniform {
            velocity: [0.1, 0.5, -0.3],
        },
        BackgroundFlow::Rotation {
            omega: [0.2, -0.4, 0.7],
        },
    ];
    for lambda in [0.1, 1.0, 6.67] {
        let op = solver.operator(&s.control, lambda).unwrap();
        for flow in &flows {
            let v = op.velocity(&zero, flow).unwrap();
            let err = v
                .collocation
                .iter()
                .zip(&op.collocation)
                .map(|(w, y)| (w - flow.velocity(y)).norm())
                .fold(0.0, f64::max);
            println!("lambda {lambda}, {flow:?}: max error {err:.2e}");
            assert!(err < 1e-10, "{err}");
        }
    }
}

/// A very viscous sphere (lambda = 1e3) in simple shear rotates with angular velocity -1/2
/// about z (half the vorticity): omega = 3/(8 pi a^4) int x x u dS.
#[test]
fn viscous_sphere_rotates_at_half_the_shear_rate() {
    let s = sphere(3);
    let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    let op = solver.operator(&s.control, 1e3).unwrap();
    let zero = vec![Point::zeros(); s.control.len()];
    let v = op
        .velocity(&zero, &BackgroundFlow::Shear { rate: 1.0 })
        .unwrap();
    let tab = Tabulation::new(&s.surface, QuadratureParams::default()).unwrap();
    let mut omega = Point::zeros();
    for row in &tab.elements {
        for q in row {
            let p = q.basis.point(&s.control);
            let u = q.basis.point(&v.control).x;
            omega += p.x.cross(&u) * (q.weight * p.jacobian());
        }
    }
    omega *= 3.0 / (8.0 * PI);
    println!("omega = {omega:?} (exact (0, 0, -0.5))");
    assert!((omega - Point::new(0.0, 0.0, -0.5)).norm() < 1e-3);
}

/// For lambda across the paper's range, the solve converges (LU and GMRES agree) and the
/// enclosed-volume rate int u.n dS is near zero, on a loaded biconcave shape.
#[test]
fn volume_is_conserved_for_all_viscosity_ratios() {
    let s = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 2,
    }
    .build()
    .unwrap();
    // A smooth self-equilibrated load: f = (x.e)^2 n minus its mean normal part.
    let q = coefficients(&s, |x, n| n * (x.x * x.x - 0.5 * x.z));
    let tab = Tabulation::new(&s.surface, QuadratureParams::default()).unwrap();
    let gm = StokesParams {
        solve: SolveMethod::Gmres {
            rel_tol: 1e-12,
            restart: 60,
            max_iterations: 600,
        },
        ..StokesParams::default()
    };
    let lu_solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    let gm_solver = StokesSolver::new(&s.surface, gm).unwrap();
    for lambda in [0.1, 0.4, 1.0, 6.67, 100.0] {
        let v = lu_solver
            .operator(&s.control, lambda)
            .unwrap()
            .velocity(&q, &BackgroundFlow::Shear { rate: 0.5 })
            .unwrap();
        let w = gm_solver
            .operator(&s.control, lambda)
            .unwrap()
            .velocity(&q, &BackgroundFlow::Shear { rate: 0.5 })
            .unwrap();
        let flux = tab.integrate_vector_flux(&s.control, &v.control);
        let scale = max_norm(&v.collocation) * 4.0 * PI;
        let diff = v
            .control
            .iter()
            .zip(&w.control)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        println!("lambda {lambda}: volume rate / (max|u| 4 pi) = {:.2e}, GMRES iterations {}, |U_lu - U_gmres| {diff:.1e}", flux / scale, w.iterations);
        assert!((flux / scale).abs() < 1e-3);
        assert!(diff < 1e-9 * max_norm(&v.control));
    }
}

/// Near-singular integration: at points a distance 0.01 inside and outside the unit sphere
/// (level 2: elements about 0.6 across, so 60 times closer than an element's size),
/// `int T.n dS` is `-8 pi I` inside and 0 outside. The fixed 16-part near plan cannot resolve
/// the kernel there; the adaptive split (default) can.
#[test]
fn adaptive_quadrature_resolves_near_singular_points() {
    let s = sphere(2);
    let dirs = s.surface.limit().positions(&s.control);
    // Points above element centres and above vertices.
    let mut probes = Vec::new();
    for d in dirs.iter().step_by(7) {
        probes.push(d.normalize());
    }
    for e in (0..s.surface.n_elements()).step_by(11) {
        probes.push(
            s.surface
                .evaluate(&s.control, e, 0.3, 0.3)
                .unwrap()
                .x
                .normalize(),
        );
    }
    let mut errs = Vec::new();
    for adaptive_factor in [0.0, 0.75] {
        let mut params = StokesParams::default();
        params.quadrature.adaptive_factor = adaptive_factor;
        let solver = StokesSolver::new(&s.surface, params).unwrap();
        let mut worst = 0.0f64;
        for (scale, exact) in [(0.99, -8.0 * PI), (1.01, 0.0)] {
            let pts: Vec<Point> = probes.iter().map(|p| p * scale).collect();
            for m in solver.stresslet_flux_at(&s.control, &pts) {
                worst = worst.max((m - nalgebra::Matrix3::identity() * exact).norm() / (8.0 * PI));
            }
        }
        println!("adaptive_factor {adaptive_factor}: max |int T.n dS - exact|/8 pi at distance 0.01 = {worst:.2e}");
        errs.push(worst);
    }
    assert!(errs[1] < 0.1 * errs[0] && errs[1] < 1e-2, "{errs:?}");
}

/// The dense mobility `G` reproduces the velocity solve without background flow, for
/// lambda = 1 (limit system), an LU system and a GMRES system, on a loaded biconcave shape.
#[test]
fn mobility_matrix_reproduces_the_velocity_solve() {
    let s = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 1,
    }
    .build()
    .unwrap();
    let q = coefficients(&s, |x, n| {
        n * (x.x * x.x - 0.5 * x.z) + Point::new(0.0, x.z, 0.3)
    });
    let flat: Vec<f64> = q.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let gm = StokesParams {
        solve: SolveMethod::Gmres {
            rel_tol: 1e-13,
            restart: 60,
            max_iterations: 600,
        },
        ..StokesParams::default()
    };
    for (params, lambda) in [
        (StokesParams::default(), 1.0),
        (StokesParams::default(), 0.4),
        (gm, 5.0),
    ] {
        let solver = StokesSolver::new(&s.surface, params).unwrap();
        let op = solver.operator(&s.control, lambda).unwrap();
        let u = op.velocity(&q, &BackgroundFlow::None).unwrap().control;
        let g = op.mobility_matrix();
        let gu: Vec<f64> = g
            .chunks_exact(flat.len())
            .map(|row| row.iter().zip(&flat).map(|(a, b)| a * b).sum())
            .collect();
        let err = u
            .iter()
            .enumerate()
            .map(|(i, p)| (p - Point::new(gu[3 * i], gu[3 * i + 1], gu[3 * i + 2])).norm())
            .fold(0.0, f64::max);
        println!(
            "lambda {lambda}: max |G q - U| = {err:.1e} (max |U| {:.2e})",
            max_norm(&u)
        );
        assert!(err < 1e-10 * max_norm(&u), "lambda {lambda}: {err:e}");
    }
}

/// The volume-mode deflation ([`StokesSolver::operator_deflated`]) on exact solutions:
/// - a uniform normal force density `f = n` on a closed surface (a uniform pressure jump)
///   moves no fluid, `u = 0`, for any viscosity ratio; on the discocyte at level 2 the
///   discrete solution's volume flux `(1/V) dV_h/dt` is quadrature error, amplified by
///   `1/lambda` without the deflation, by `2/(1 + lambda)` with it;
/// - the Hadamard-Rybczynski drop at lambda = 0.01 (a flux-free exact solution) is
///   computed at least as well with it;
/// - for lambda >= 1 nothing is deflated (the mode is not amplified there).
#[test]
fn deflating_the_volume_mode_removes_the_flux_error_at_small_lambda() {
    let (s, quad) = common::build(ShapeKind::Biconcave, 2);
    let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    let mut w = vec![Point::zeros(); s.control.len()];
    let vol = rbcflow::membrane::area::volume(&quad, &s.control, Some(&mut w)).unwrap();
    let area = rbcflow::membrane::area::area(&quad, &s.control, None).unwrap();
    let q = coefficients(&s, |_, n| *n);
    let flux = |u: &[Point]| u.iter().zip(&w).map(|(a, b)| a.dot(b)).sum::<f64>() / vol;
    println!("lambda | flux plain | flux deflated | max|u| plain | max|u| deflated");
    let mut rows = Vec::new();
    for lambda in [0.01, 0.1, 0.417, 1.0, 10.0, 100.0] {
        let plain = solver.operator(&s.control, lambda).unwrap();
        let defl = solver
            .operator_deflated(&s.control, lambda, &w, area)
            .unwrap();
        let up = plain.velocity(&q, &BackgroundFlow::None).unwrap().control;
        let ud = defl.velocity(&q, &BackgroundFlow::None).unwrap().control;
        let row = (lambda, flux(&up), flux(&ud), max_norm(&up), max_norm(&ud));
        println!(
            "{:6} | {:+.3e} | {:+.3e} | {:.3e} | {:.3e}",
            row.0, row.1, row.2, row.3, row.4
        );
        rows.push(row);
    }
    // The continuous argument: the deflated flux is the plain one times 2 lambda/(1 +
    // lambda). Measured at lambda = 0.01: flux 1.19e-2 -> 2.4e-4, max |u| 4.8e-3 -> 1.6e-3
    // (the rest of the error has no flux). Required: the flux 10x smaller at lambda =
    // 0.01, max |u| halved, neither larger at any lambda, identical for lambda >= 1.
    let at = |l: f64| rows.iter().find(|r| r.0 == l).unwrap();
    let small = at(0.01);
    assert!(small.2.abs() * 10.0 < small.1.abs(), "{small:?}");
    assert!(small.4 * 2.0 < small.3, "{small:?}");
    for r in &rows {
        assert!(r.2.abs() <= r.1.abs() * 1.001 + 1e-14, "{r:?}");
        assert!(r.4 <= r.3 * 1.001 + 1e-14, "{r:?}");
        if r.0 >= 1.0 {
            assert_eq!((r.1, r.3), (r.2, r.4), "{r:?}");
        }
    }

    // Hadamard-Rybczynski at lambda = 0.01 on the sphere, levels 1 and 2.
    let lambda = 0.01;
    let force = Point::new(0.0, 0.0, 1.0);
    let ud = force * ((1.0 + lambda) / (2.0 * PI * (2.0 + 3.0 * lambda)));
    for level in [1, 2] {
        let (sp, quad) = common::build(ShapeKind::Sphere, level);
        let solver = StokesSolver::new(&sp.surface, StokesParams::default()).unwrap();
        let mut w = vec![Point::zeros(); sp.control.len()];
        rbcflow::membrane::area::volume(&quad, &sp.control, Some(&mut w)).unwrap();
        let area = rbcflow::membrane::area::area(&quad, &sp.control, None).unwrap();
        let q = coefficients(&sp, |x, n| n * (3.0 / (4.0 * PI) * force.dot(x)));
        let normals = sp.surface.limit().normals(&sp.control);
        let err = |op: &rbcflow::stokes::StokesOperator| {
            let v = op.velocity(&q, &BackgroundFlow::None).unwrap();
            v.collocation
                .iter()
                .zip(&normals)
                .map(|(w, n)| (w.dot(n) - ud.dot(n)).abs())
                .fold(0.0, f64::max)
                / ud.norm()
        };
        let e_plain = err(&solver.operator(&sp.control, lambda).unwrap());
        let e_defl = err(&solver
            .operator_deflated(&sp.control, lambda, &w, area)
            .unwrap());
        println!("drop, lambda = 0.01, level {level}: u.n error plain {e_plain:.3e}, deflated {e_defl:.3e}");
        assert!(
            e_defl <= e_plain * 1.05,
            "level {level}: {e_defl} against {e_plain}"
        );
    }
}
