//! Membrane mechanics (issue 4): finite-difference checks of every force, rigid-motion
//! invariance, analytic sphere and spheroid loads, the divergence operator and the tension
//! solve, sliding, and the bilayer reference map. Run with `--nocapture` to see the measured
//! numbers that the bounds are set against.

use crate::common;

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rbcflow::membrane::check::{directional_check, Xorshift};
use rbcflow::membrane::incompressibility::{NullMode, TensionParams};
use rbcflow::membrane::*;
use rbcflow::quadrature::gauss_legendre;
use rbcflow::shapes::{Axis, Shape, ShapeKind, ShapeSpec};
use rbcflow::surface::SurfacePoint;
use rbcflow::Point;

use common::build;

/// A law added in one file (`examples/evans_law.rs`), tested like the built-in ones.
#[path = "../../examples/evans_law.rs"]
mod evans_law;

/// The biconcave shape with every control point displaced by up to 0.02 per component
/// (about 10% of the level-3 control spacing), deterministic.
fn perturbed_biconcave(level: usize, seed: u64) -> (Shape, Arc<MembraneQuadrature>, Vec<Point>) {
    let (shape, quad) = build(ShapeKind::Biconcave, level);
    let mut rng = Xorshift::new(seed);
    let cur = shape
        .control
        .iter()
        .map(|p| p + rng.point() * 0.02)
        .collect();
    (shape, quad, cur)
}

fn forces(e: &dyn MembraneEnergy, ctrl: &[Point]) -> (f64, Vec<Point>) {
    let mut f = vec![Point::zeros(); ctrl.len()];
    let w = e.forces(ctrl, &mut f).unwrap();
    (w, f)
}

fn max_norm(v: &[Point]) -> f64 {
    v.iter().map(|p| p.norm()).fold(0.0, f64::max)
}

/// Relative L2 and max errors of the Loop field with coefficients `coeffs` against `exact`
/// over the quadrature points of `ctrl`'s surface (both relative to the L2 / max norm of
/// the exact field).
fn field_error(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    coeffs: &[Point],
    exact: impl Fn(&SurfacePoint) -> Point,
) -> (f64, f64) {
    let pts = quad.points(ctrl).unwrap();
    let (mut num, mut den, mut emax, mut fmax) = (0.0, 0.0, 0.0f64, 0.0f64);
    let mut flat = 0;
    for row in &quad.tabulation().elements {
        for q in row {
            let (p, wj) = &pts[flat];
            flat += 1;
            let v: Point = q
                .basis
                .indices
                .iter()
                .zip(&q.basis.value)
                .map(|(&j, &c)| coeffs[j] * c)
                .sum();
            let fa = exact(p);
            num += wj * (v - fa).norm_squared();
            den += wj * fa.norm_squared();
            emax = emax.max((v - fa).norm());
            fmax = fmax.max(fa.norm());
        }
    }
    ((num / den).sqrt(), emax / fmax)
}

/// Root mean square over the surface of the Loop field with coefficients `coeffs`.
fn rms(quad: &MembraneQuadrature, ctrl: &[Point], coeffs: &[Point]) -> f64 {
    let pts = quad.points(ctrl).unwrap();
    let (mut num, mut area) = (0.0, 0.0);
    let mut flat = 0;
    for row in &quad.tabulation().elements {
        for q in row {
            let wj = pts[flat].1;
            flat += 1;
            let v: Point = q
                .basis
                .indices
                .iter()
                .zip(&q.basis.value)
                .map(|(&j, &c)| coeffs[j] * c)
                .sum();
            num += wj * v.norm_squared();
            area += wj;
        }
    }
    (num / area).sqrt()
}

/// A membrane term under test, as the linearisation sees it.
enum TermUnderTest {
    /// A density term (point Hessians).
    Local(Box<dyn LocalTerm>),
    /// A global constraint (local part and rank-one terms).
    Global(GlobalConstraint),
}

/// A density term: an energy with point densities.
trait LocalTerm: MembraneEnergy + PointDensity {}
impl<T: MembraneEnergy + PointDensity> LocalTerm for T {}

impl TermUnderTest {
    fn energy(&self) -> &dyn MembraneEnergy {
        match self {
            TermUnderTest::Local(t) => t.as_ref(),
            TermUnderTest::Global(g) => g,
        }
    }
    fn jacobian(&self) -> JacobianTerm<'_> {
        match self {
            TermUnderTest::Local(t) => JacobianTerm::Local(t.as_ref()),
            TermUnderTest::Global(g) => JacobianTerm::Global(g),
        }
    }
}

/// Builds a term on the shape `shape` (its reference) for the current surface `cur` (the
/// constraints' targets are set off `cur`, so that each term does work).
type Build = fn(&Shape, &Arc<MembraneQuadrature>, &[Point]) -> TermUnderTest;

fn skalak(area_ratio: f64) -> HyperelasticLaw {
    HyperelasticLaw::Skalak {
        shear_modulus: 1.0,
        area_ratio,
    }
}

/// The example law with `G = 1`, `K = 10` (a cytoskeleton-like area modulus).
const EVANS: evans_law::Evans = evans_law::Evans {
    shear_modulus: 1.0,
    area_modulus: 10.0,
};

/// A hyperelastic term of `law` referred to the shape.
fn hyperelastic(q: &Arc<MembraneQuadrature>, law: HyperelasticLaw, s: &Shape) -> TermUnderTest {
    TermUnderTest::Local(Box::new(
        Hyperelastic::new(q.clone(), law, &s.control).unwrap(),
    ))
}

/// Each term gets its own named tests, so that a new term is covered by one line and a
/// failing term does not hide the others: forces against central differences of the
/// energy ([`check_forces`]), rigid-motion invariance ([`check_rigid`]), and the point
/// Hessian of the linearisation against central differences of the forces
/// ([`check_point_hessian`]). The laws' isotropic tension is
/// `inflated_sphere_gives_analytic_tension_and_normal_load`.
macro_rules! term_tests {
    ($($name:ident => $build:expr;)*) => {$(
        mod $name {
            use super::*;
            const BUILD: Build = $build;
            #[test]
            fn forces_are_the_derivative_of_the_energy() {
                check_forces(stringify!($name), BUILD);
            }
            #[test]
            fn rigid_motions_change_nothing() {
                check_rigid(stringify!($name), BUILD);
            }
            #[test]
            fn point_hessian_is_the_derivative_of_the_forces() {
                check_point_hessian(stringify!($name), BUILD);
            }
            #[test]
            fn fields_it_does_not_read_change_nothing() {
                check_reads(stringify!($name), BUILD);
            }
        }
    )*};
}

term_tests! {
    // Cytoskeleton-like (C = 2) and capsule-like (C = 80) Skalak, neo-Hookean.
    skalak_c2 => |s, q, _| hyperelastic(q, skalak(2.0), s);
    skalak_c80 => |s, q, _| hyperelastic(q, skalak(80.0), s);
    neo_hookean => |s, q, _| hyperelastic(q, HyperelasticLaw::NeoHookean { shear_modulus: 1.0 }, s);
    evans => |s, q, _| TermUnderTest::Local(Box::new(
        Hyperelastic::with_law(q.clone(), Arc::new(EVANS), &s.control).unwrap(),
    ));
    helfrich => |_, q, _| TermUnderTest::Local(Box::new(Helfrich::new(q.clone(), 5e-3, 4.0).unwrap()));
    area_penalty => |_, q, cur| {
        let s = area::area(q, cur, None).unwrap();
        TermUnderTest::Global(AreaConstraint::area(q.clone(), 167.0, 0.98 * s).unwrap())
    };
    volume_penalty => |_, q, cur| {
        let v = area::volume(q, cur, None).unwrap();
        TermUnderTest::Global(VolumeConstraint::volume(q.clone(), 10.0, 0.97 * v).unwrap())
    };
    surface_tension => |_, q, cur| {
        let mut rng = Xorshift::new(99);
        let gamma: Vec<f64> = (0..cur.len()).map(|_| rng.next_f64()).collect();
        TermUnderTest::Local(Box::new(SurfaceTension::new(q.clone(), &gamma).unwrap()))
    };
}

/// Every force is the exact derivative of its discrete energy, checked by central
/// differences (h = 1e-5; the error falls as h^2 from h = 1e-3 to 1e-5 and is ~1e-9 at
/// 1e-5, where rounding starts to show) along three kinds of directions:
/// - the force itself (`d = F / max|F_i|`, no cancellation in `F.d`): relative error of the
///   directional derivative, bound 1e-6 (the issue's);
/// - three random directions: error relative to `|F|_2 |d|_2` (a random `d` can make `F.d`
///   nearly vanish, and a plain relative error then only measures rounding), bound 1e-8;
/// - single control-point components at a valence-5 vertex and at a regular one, error
///   relative to `max|F_i|`, bound 1e-6.
///
/// Any wrong term in a gradient gives an O(1) error on the elements it touches.
fn check_forces(name: &str, build: Build) {
    let h = 1e-5;
    for level in [2, 3] {
        let (shape, quad, cur) = perturbed_biconcave(level, 7);
        // The stretched state of the hyperelastic terms: current = perturbed and scaled.
        let cur: Vec<Point> = cur.iter().map(|p| p * 1.05).collect();
        let mut rng = Xorshift::new(11);
        let term = build(&shape, &quad, &cur);
        let part = term.energy();
        let (_, f) = forces(part, &cur);
        let fmax = max_norm(&f);
        let fnorm = f.iter().map(|v| v.norm_squared()).sum::<f64>().sqrt();
        let along: Vec<Point> = f.iter().map(|v| v / fmax).collect();
        let main = directional_check(part, &cur, &along, h).unwrap();
        let mut worst_random: f64 = 0.0;
        for _ in 0..3 {
            let dir = rng.points(cur.len());
            let dnorm = dir.iter().map(|v| v.norm_squared()).sum::<f64>().sqrt();
            let c = directional_check(part, &cur, &dir, h).unwrap();
            worst_random = worst_random.max((c.numeric - c.analytic).abs() / (fnorm * dnorm));
        }
        let mut worst_node: f64 = 0.0;
        for node in [0usize, 3 * cur.len() / 4] {
            for c in 0..3 {
                let mut dir = vec![Point::zeros(); cur.len()];
                dir[node][c] = 1.0;
                let chk = directional_check(part, &cur, &dir, h).unwrap();
                worst_node = worst_node.max((chk.numeric - chk.analytic).abs() / fmax);
            }
        }
        println!(
            "level {level} {name:15} along F: rel. error {:.2e}; random: {worst_random:.2e}; single node: {worst_node:.2e}",
            main.rel_error
        );
        assert!(
            main.rel_error < 1e-6,
            "{name} level {level}: {:e}",
            main.rel_error
        );
        assert!(
            worst_random < 1e-8,
            "{name} level {level}: {worst_random:e}"
        );
        assert!(worst_node < 1e-6, "{name} level {level}: {worst_node:e}");
    }
}

/// Rigid motions: the energy is unchanged, forces rotate with the body, and each force has
/// zero resultant and zero torque (exact consequences of invariance of the discrete energy,
/// so the bounds are rounding-level).
fn check_rigid(name: &str, build: Build) {
    let (shape, quad, cur) = perturbed_biconcave(2, 5);
    let rot = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
    let shift = Vector3::new(0.4, -2.0, 1.3);
    let moved: Vec<Point> = cur.iter().map(|p| rot * p + shift).collect();
    let term = build(&shape, &quad, &cur);
    let part = term.energy();
    let (w0, f0) = forces(part, &cur);
    let (w1, f1) = forces(part, &moved);
    let fscale: f64 = f0.iter().map(|f| f.norm()).sum();
    let tscale: f64 = f0.iter().zip(&cur).map(|(f, x)| f.norm() * x.norm()).sum();
    let resultant: Point = f0.iter().sum();
    let torque: Point = cur.iter().zip(&f0).map(|(x, f)| x.cross(f)).sum();
    let rot_err = f0
        .iter()
        .zip(&f1)
        .map(|(a, b)| (rot * a - b).norm())
        .fold(0.0, f64::max)
        / max_norm(&f0);
    println!(
        "{name:15} |dW|/W {:.1e}  |F(QX+t) - Q F(X)| {:.1e}  |sum F| {:.1e}  |sum x x F| {:.1e}",
        ((w1 - w0) / w0).abs(),
        rot_err,
        resultant.norm() / fscale,
        torque.norm() / tscale
    );
    assert!(((w1 - w0) / w0).abs() < 1e-12, "{name}");
    assert!(rot_err < 1e-10, "{name}");
    assert!(resultant.norm() / fscale < 1e-12, "{name}");
    assert!(torque.norm() / tscale < 1e-12, "{name}");
}

/// The largest relative L2 error of `H v` against central differences (step 1e-6) of the
/// flat forces `f` along three random directions `v` at `x`.
fn hessian_error(h: &ForceJacobian, x: &[Point], f: impl Fn(&[Point]) -> Vec<f64>) -> f64 {
    let mut rng = Xorshift::new(5);
    let mut worst = 0.0f64;
    for _ in 0..3 {
        let v = rng.points(x.len());
        let d = 1e-6;
        let plus: Vec<Point> = x.iter().zip(&v).map(|(p, w)| p + w * d).collect();
        let minus: Vec<Point> = x.iter().zip(&v).map(|(p, w)| p - w * d).collect();
        let fd: Vec<f64> = f(&plus)
            .iter()
            .zip(f(&minus))
            .map(|(a, b)| (a - b) / (2.0 * d))
            .collect();
        let flat: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let hv = h.mul_vec(&flat);
        let num = hv
            .iter()
            .zip(&fd)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
        let den = fd.iter().map(|b| b * b).sum::<f64>();
        worst = worst.max((num / den).sqrt());
    }
    worst
}

/// The term's part of the linearisation `H = dF/dX` ([`force_jacobian`] of the term
/// alone) against central differences of its forces (step 1e-6) along three random
/// directions, levels 1 and 2: relative L2 error below 1e-6.
fn check_point_hessian(name: &str, build: Build) {
    for level in [1usize, 2] {
        let (shape, quad, x) = perturbed_biconcave(level, 11);
        let x: Vec<Point> = x.iter().map(|p| p * 1.05).collect();
        let term = build(&shape, &quad, &x);
        let h = force_jacobian(&quad, &[term.jacobian()], &x).unwrap();
        let flat_forces = |y: &[Point]| -> Vec<f64> {
            let (_, f) = forces(term.energy(), y);
            f.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
        };
        let worst = hessian_error(&h, &x, flat_forces);
        println!("level {level} {name:15} |Hv - FD|/|FD| = {worst:.1e}");
        assert!(worst < 1e-6, "{name} level {level}: {worst:e}");
    }
}

/// A density's [`PointDensity::reads`] names every field it reads: moving a field it says
/// it does not read leaves its value and gradient unchanged to the bit, and its gradient
/// along such a field is zero (what the point Hessian relies on to skip it). Checked at
/// every quadrature point of a perturbed, stretched discocyte at level 1, each unread field
/// moved by a random vector of size ~0.5.
fn check_reads(name: &str, build: Build) {
    let (shape, quad, x) = perturbed_biconcave(1, 13);
    let x: Vec<Point> = x.iter().map(|p| p * 1.05).collect();
    let term = build(&shape, &quad, &x);
    let owned;
    let density: &dyn PointDensity = match &term {
        TermUnderTest::Local(t) => t.as_ref(),
        TermUnderTest::Global(g) => {
            owned = g.measure_density(&x);
            owned.as_ref()
        }
    };
    let reads = density.reads();
    let mut rng = Xorshift::new(5);
    let bits = |g: &LocalGradient| -> Vec<u64> {
        [g.x, g.a1, g.a2, g.a11, g.a12, g.a22]
            .iter()
            .flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
            .collect()
    };
    let points = quad.surface_points(&x).unwrap();
    for (flat, p) in points.iter().enumerate() {
        let mut g0 = LocalGradient::default();
        let w0 = density.density(flat, p, Some(&mut g0)).unwrap();
        let along = [g0.x, g0.a1, g0.a2, g0.a11, g0.a12, g0.a22];
        for alpha in (0..6).filter(|&a| !reads[a]) {
            assert_eq!(
                along[alpha],
                Vector3::zeros(),
                "{name}: gradient along field {alpha} at {flat}"
            );
            let mut q = *p;
            let shift = rng.points(1)[0] * 0.5;
            match alpha {
                0 => q.x += shift,
                1 => q.a1 += shift,
                2 => q.a2 += shift,
                3 => q.a11 += shift,
                4 => q.a12 += shift,
                _ => q.a22 += shift,
            }
            let mut g = LocalGradient::default();
            let w = density.density(flat, &q, Some(&mut g)).unwrap();
            assert_eq!(
                w.to_bits(),
                w0.to_bits(),
                "{name}: value moved with field {alpha} at {flat}"
            );
            assert_eq!(
                bits(&g),
                bits(&g0),
                "{name}: gradient moved with field {alpha} at {flat}"
            );
        }
    }
    println!(
        "{name:15} reads {reads:?}: the others checked at {} points",
        points.len()
    );
}

/// A rigidly moved reference state carries no energy and no force.
#[test]
fn a_rigidly_moved_reference_carries_no_energy() {
    let (_, quad, cur) = perturbed_biconcave(2, 5);
    let rot = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
    let shift = Vector3::new(0.4, -2.0, 1.3);
    let moved: Vec<Point> = cur.iter().map(|p| rot * p + shift).collect();
    for law in [
        HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 80.0,
        },
        HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
    ] {
        let e = Hyperelastic::new(quad.clone(), law, &cur).unwrap();
        let (w, f) = forces(&e, &moved);
        // Force scale: the same law under a 1% stretch.
        let stretched: Vec<Point> = cur.iter().map(|p| p * 1.01).collect();
        let (ws, fs) = forces(&e, &stretched);
        println!(
            "{law:?}: rigid W/W(1% stretch) {:.1e}, |F|/|F(1%)| {:.1e}",
            w / ws,
            max_norm(&f) / max_norm(&fs)
        );
        assert!(w.abs() / ws < 1e-12);
        assert!(max_norm(&f) / max_norm(&fs) < 1e-11);
    }
}

/// Sphere of radius 1 inflated to radius s. Because the current surface is exactly `s`
/// times the reference, the stretch is exactly isotropic at every quadrature point, so
/// (i) `W = S0_h w(s, s)` and (ii) the hyperelastic nodal force equals `-T(s) dS_h/dX` with
/// the analytic tension `T(s)` (module doc of `hyperelastic`) up to rounding, and (iii)
/// `sum_i F_i . X_i = -2 T S_h` (Euler's identity). The force density `q = M^-1 F` then
/// approximates the uniform normal load `-(2T/s) n`; its error is purely geometric (the
/// L2 projection of the discrete `2 H n`), measured at levels 2 and 3: L2 1.5e-3 and
/// 5.2e-4 (rate ~1.5), max about 5e-3 next to the valence-5 vertices, where Loop surfaces
/// carry a level-independent curvature defect (docs/design.md). The bounds are those
/// measurements with a 35% margin, plus a convergence factor of at least 2 from level 2
/// to 3.
#[test]
fn inflated_sphere_gives_analytic_tension_and_normal_load() {
    let laws = [
        HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 2.0,
        },
        HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 80.0,
        },
        HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
    ];
    let laws: Vec<Arc<dyn StrainEnergy>> = laws
        .into_iter()
        .map(|l| Arc::new(l) as Arc<dyn StrainEnergy>)
        .chain([Arc::new(EVANS) as Arc<dyn StrainEnergy>])
        .collect();
    for law in laws {
        let mut l2 = Vec::new();
        for level in [2, 3] {
            let (shape, quad) = build(ShapeKind::Sphere, level);
            let s0 = area::area(&quad, &shape.control, None).unwrap();
            for s in [1.1, 0.95] {
                let e = Hyperelastic::with_law(quad.clone(), law.clone(), &shape.control).unwrap();
                let cur: Vec<Point> = shape.control.iter().map(|p| p * s).collect();
                let (w, f) = forces(&e, &cur);
                let t = law.isotropic_tension(s);
                let w_exact = s0 * law.density_from_stretches(s, s);
                assert!(
                    ((w - w_exact) / w_exact).abs() < 1e-12,
                    "W {w} vs {w_exact}"
                );
                let mut ds = vec![Point::zeros(); cur.len()];
                let s_cur = area::area(&quad, &cur, Some(&mut ds)).unwrap();
                let dev = f
                    .iter()
                    .zip(&ds)
                    .map(|(a, b)| (a + b * t).norm())
                    .fold(0.0, f64::max)
                    / max_norm(&f);
                assert!(dev < 1e-11, "F + T dS/dX = {dev:e}");
                let fx: f64 = f.iter().zip(&cur).map(|(f, x)| f.dot(x)).sum();
                assert!(((fx + 2.0 * t * s_cur) / (2.0 * t * s_cur)).abs() < 1e-11);
                let mass = MassMatrix::new(&quad, &cur).unwrap();
                let q = mass.force_density(&f).unwrap();
                let load = -2.0 * t / s;
                let (el2, emax) = field_error(&quad, &cur, &q, |p| p.normal() * load);
                println!(
                    "{law:?} level {level} s {s}: T = {t:.5}, load 2T/s = {:.5}, q error L2 {el2:.2e} max {emax:.2e}",
                    -load
                );
                let bound = if level == 2 { 2.0e-3 } else { 7.0e-4 };
                assert!(el2 < bound, "L2 error {el2:e} above {bound:e}");
                assert!(emax < 7.5e-3, "max error {emax:e}");
                if s == 1.1 {
                    l2.push(el2);
                }
            }
        }
        assert!(l2[0] / l2[1] > 2.0, "no convergence: {l2:?}");
    }
}

/// Analytic energy of the sphere of radius `rho` measured against the spheroid
/// `(a u_x, a u_y, c u_z)` (u on the unit sphere) with the correspondence `u -> rho u`:
/// meridional stretch `lambda1^2 = rho^2 / (a^2 cos^2 t + c^2 sin^2 t)`, azimuthal
/// `lambda2^2 = rho^2/a^2`, reference area element `2 pi a sin t sqrt(a^2 cos^2 t +
/// c^2 sin^2 t) dt`. Returns (energy, reference area) by 200-point Gauss-Legendre.
fn spheroid_to_sphere_energy(law: HyperelasticLaw, a: f64, c: f64, rho: f64) -> (f64, f64) {
    let (x, w) = gauss_legendre(200);
    let (mut energy, mut area) = (0.0, 0.0);
    for (xi, wi) in x.iter().zip(&w) {
        let t = PI * xi;
        let m = (a * t.cos()).powi(2) + (c * t.sin()).powi(2);
        let ds0 = 2.0 * PI * a * t.sin() * m.sqrt() * PI * wi;
        let l1 = rho / m.sqrt();
        let l2 = rho / a;
        energy += law.density_from_stretches(l1, l2) * ds0;
        area += ds0;
    }
    (energy, area)
}

/// A spheroid reference (aspect 1.5 oblate and 0.7 prolate) against the sphere of the same
/// area: the discrete spheroid is exactly the linear image of the discrete sphere (Loop
/// surfaces are affine invariant and the fit is linear), so the discrete stretches are those
/// of the analytic map on the discrete surfaces and the energy converges like the geometry
/// (area errors 7.7e-5 / 4.5e-6 at levels 2 / 3). The total area is unchanged, so the
/// energy is that of shear plus the local (zero-mean) dilatation of this correspondence; the
/// Skalak energy is affine in C, and its C = 0 part and the dilatational slope are checked
/// separately. Bounds: 5x the level's area error (measured errors are printed).
#[test]
fn spheroid_reference_energy_matches_analytic_integral() {
    for aspect in [1.5, 0.7] {
        let a: f64 = f64::cbrt(aspect);
        let c = a / aspect;
        for level in [2, 3] {
            let (sphere, quad) = build(ShapeKind::Sphere, level);
            let reference: Vec<Point> = sphere
                .control
                .iter()
                .map(|p| Point::new(a * p.x, a * p.y, c * p.z))
                .collect();
            // Same as building the spheroid shape directly (the fit is linear).
            let direct = ShapeSpec {
                kind: ShapeKind::Spheroid { aspect },
                axis: Axis::Z,
                level,
            }
            .build()
            .unwrap();
            let dev = reference
                .iter()
                .zip(&direct.control)
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max);
            assert!(dev < 1e-12, "spheroid fit not linear: {dev:e}");
            let (_, s_ref) = spheroid_to_sphere_energy(
                HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
                a,
                c,
                1.0,
            );
            let rho = (s_ref / (4.0 * PI)).sqrt();
            let cur: Vec<Point> = sphere.control.iter().map(|p| p * rho).collect();
            let area_err = (area::area(&quad, &cur, None).unwrap()
                / area::area(&quad, &reference, None).unwrap()
                - 1.0)
                .abs();
            let tol = if level == 2 {
                5.0 * 7.7e-5
            } else {
                5.0 * 4.5e-6
            };
            let mut skalak = Vec::new();
            for law in [
                HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
                HyperelasticLaw::Skalak {
                    shear_modulus: 1.0,
                    area_ratio: 0.0,
                },
                HyperelasticLaw::Skalak {
                    shear_modulus: 1.0,
                    area_ratio: 2.0,
                },
            ] {
                let e = Hyperelastic::new(quad.clone(), law, &reference).unwrap();
                let w = e.energy(&cur).unwrap();
                let (w_exact, _) = spheroid_to_sphere_energy(law, a, c, rho);
                let rel = (w / w_exact - 1.0).abs();
                println!(
                    "aspect {aspect} level {level} {law:?}: W = {w:.8e}, analytic {w_exact:.8e}, rel. error {rel:.1e} (area mismatch {area_err:.1e})"
                );
                assert!(rel < tol, "rel. error {rel:e} above {tol:e}");
                if let HyperelasticLaw::Skalak { .. } = law {
                    skalak.push((w, w_exact));
                }
            }
            // Dilatational part (G_s/4) C int I2^2 dS0 = W(C=2) - W(C=0): positive, about 36%
            // of the C = 2 energy for this correspondence (its local area change has zero
            // mean, not zero size).
            let dil = skalak[1].0 - skalak[0].0;
            let dil_exact = skalak[1].1 - skalak[0].1;
            println!(
                "   dilatational share at C = 2: {:.3}",
                dil_exact / skalak[1].1
            );
            assert!(dil > 0.0 && (dil / dil_exact - 1.0).abs() < 10.0 * tol);
        }
    }
}

/// Helfrich on spheres.
///
/// C0 = 0: the discrete energy is exactly scale invariant, so `W(r X) = W(X)` to rounding and
/// `sum F.X = 0` (Euler); its value converges to `8 pi k_b` (measured relative errors 5.5e-5,
/// 8.2e-6, 1.6e-6 at levels 2, 3, 4: rate ~2.6; bounds 2x those). The force vanishes in the
/// continuum. Discretely it vanishes *weakly*: the virtual work against a smooth field,
/// relative to that of the C0 = 4 load, is 4e-7, 9e-8, 2e-8 at levels 2, 3, 4 (bounds 2x,
/// and a factor >= 3 per level). Pointwise it does not converge near the 12 valence-5
/// vertices: the force density is a fourth derivative of the surface and inherits the
/// curvature defect of Loop surfaces there (RMS |q| / (8 k_b) = 3.0e-2, 3.9e-2, 7.0e-2,
/// printed, not asserted; away from those vertices it falls like O(h)). This is a property
/// of the discretisation (the paper's platform uses the same surfaces), recorded in
/// docs/design.md.
///
/// C0 = 4 (the paper's C0*), R = 1: the analytic uniform normal load is
/// `-k_b C0 (C0 R - 2)/R^2 = -8 k_b`. The C0-dependent part of the discrete load,
/// `q(C0) - q(0)` (the forces of `2 k_b C0 int H dS + (k_b/2) C0^2 S`), matches it to
/// L2 relative errors 6.6e-4, 3.2e-4, 6.5e-4 at levels 2, 3, 4 (bounds: 1.35x). Away from
/// the valence-5 vertices (distance > 0.3) this error falls with the level (to 4e-5 at level
/// 4); within 0.1 of them it grows (normal part 4e-4, 1.2e-3, 3.4e-3): the same curvature
/// defect, so the L2 error stalls near 5e-4;
/// the full load matches it weakly (virtual work against a smooth field, relative error
/// below 1e-5). The energy is zero at the preferred radius R = 2/C0 = 0.5 up to the squared
/// curvature error (below 1% of the energy at R = 0.45 or 0.55, and falling with the level)
/// and minimal there: positive C0 favours convex spheres.
#[test]
fn helfrich_sphere_energy_and_loads() {
    let k = 5e-3;
    let smooth = |x: &[Point]| -> Vec<Point> {
        x.iter()
            .map(|p| Point::new(p.x * p.x + 0.3, p.y * p.z, p.z.sin() + p.x))
            .collect()
    };
    let mut weak = Vec::new();
    let mut preferred = Vec::new();
    // Rows of the stored reference `helfrich-sphere` (docs/design.md, membrane mechanics).
    let (mut energy_err, mut rms_err, mut c0_l2, mut c0_max, mut weak_c0) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for level in [2, 3, 4] {
        let (shape, quad) = build(ShapeKind::Sphere, level);
        let x = &shape.control;
        let h0 = Helfrich::new(quad.clone(), k, 0.0).unwrap();
        let h4 = Helfrich::new(quad.clone(), k, 4.0).unwrap();
        let w1 = h0.energy(x).unwrap();
        for r in [0.3, 2.0, 7.0] {
            let scaled: Vec<Point> = x.iter().map(|p| p * r).collect();
            let wr = h0.energy(&scaled).unwrap();
            assert!(
                ((wr - w1) / w1).abs() < 1e-13,
                "not scale invariant: {wr} vs {w1}"
            );
        }
        let rel = w1 / (8.0 * PI * k) - 1.0;
        let (_, f0) = forces(&h0, x);
        let (w4, f4) = forces(&h4, x);
        let fx: f64 = f0.iter().zip(x).map(|(f, x)| f.dot(x)).sum();
        let fxs: f64 = f0.iter().zip(x).map(|(f, x)| f.norm() * x.norm()).sum();
        let delta = smooth(x);
        let work = |f: &[Point]| f.iter().zip(&delta).map(|(a, b)| a.dot(b)).sum::<f64>();
        let weak0 = (work(&f0) / work(&f4)).abs();
        // Analytic virtual work of the uniform load -8k n: int (-8k n).delta dS, with the
        // Loop field delta = sum delta_i N_i.
        let pts = quad.points(x).unwrap();
        let mut exact_work = 0.0;
        let mut flat = 0;
        for row in &quad.tabulation().elements {
            for q in row {
                let (p, wj) = &pts[flat];
                flat += 1;
                let d: Point = q
                    .basis
                    .indices
                    .iter()
                    .zip(&q.basis.value)
                    .map(|(&j, &c)| delta[j] * c)
                    .sum();
                exact_work += wj * (-8.0 * k) * p.normal().dot(&d);
            }
        }
        let weak4 = (work(&f4) / exact_work - 1.0).abs();
        let mass = MassMatrix::new(&quad, x).unwrap();
        let q0 = mass.solve(&f0);
        let q4 = mass.solve(&f4);
        let dq: Vec<Point> = q4.iter().zip(&q0).map(|(a, b)| a - b).collect();
        let load = h4.sphere_normal_load(1.0);
        assert!((load + 8.0 * k).abs() < 1e-15);
        let (el2, emax) = field_error(&quad, x, &dq, |p| p.normal() * load);
        let (full_l2, _) = field_error(&quad, x, &q4, |p| p.normal() * load);
        println!(
            "level {level}: C0 = 0: W/(8 pi k) - 1 = {rel:.2e}, sum F.X/sum |F||X| = {:.1e}, weak residual {weak0:.1e}, RMS |q|/(8k) = {:.2e}",
            fx / fxs,
            rms(&quad, x, &q0) / (8.0 * k)
        );
        println!(
            "          C0 = 4: W/analytic - 1 = {:.1e}, C0-part load error L2 {el2:.2e} max {emax:.2e}, full load L2 {full_l2:.2e}, weak {weak4:.1e}",
            w4 / h4.sphere_energy(1.0) - 1.0
        );
        energy_err.push(rel.abs());
        rms_err.push(rms(&quad, x, &q0) / (8.0 * k));
        c0_l2.push(el2);
        c0_max.push(emax);
        weak_c0.push(weak4);
        assert!(rel.abs() < [1.1e-4, 1.7e-5, 3.2e-6][level - 2], "{rel:e}");
        assert!((fx / fxs).abs() < 1e-11);
        assert!(weak0 < [8e-7, 1.8e-7, 4e-8][level - 2], "{weak0:e}");
        assert!(weak4 < 1e-5, "{weak4:e}");
        assert!((w4 / h4.sphere_energy(1.0) - 1.0).abs() < 1e-4);
        assert!(el2 < C0_PART_L2[level - 2] * 1.35, "{el2:e}");
        weak.push(weak0);
        if level < 4 {
            // Preferred radius 2/C0: zero energy (discretisation level) and minimal.
            let at = |r: f64| {
                let y: Vec<Point> = x.iter().map(|p| p * r).collect();
                h4.energy(&y).unwrap()
            };
            let (wm, wz, wp) = (at(0.45), at(0.5), at(0.55));
            println!("          W(0.45) = {wm:.3e}, W(0.5) = {wz:.3e}, W(0.55) = {wp:.3e}");
            // W(0.5) = (k/2) int (2 H_h + C0)^2 dS is quadratic in the curvature error.
            assert!(wz < 1e-2 * wm && wz < 1e-2 * wp);
            preferred.push(wz);
            // Away from the minimum the analytic energy plus that same additive
            // curvature-error energy.
            for (r, wr) in [(0.45, wm), (0.55, wp)] {
                let dev = (wr - h4.sphere_energy(r)).abs();
                assert!(
                    dev < 1.5 * wz,
                    "R = {r}: |W - analytic| = {dev:e}, W(0.5) = {wz:e}"
                );
            }
        }
    }
    assert!(
        weak[0] > 3.0 * weak[1] && weak[1] > 3.0 * weak[2],
        "{weak:?}"
    );
    assert!(preferred[1] < preferred[0] / 2.0, "{preferred:?}");
    let hs = [0.25, 0.125, 0.0625];
    let mut table = common::reference::Table::new(
        "helfrich-sphere",
        &[
            "Helfrich energy and loads on the unit sphere",
            "level 2",
            "level 3",
            "level 4",
            "rate",
        ],
        1e-6,
    );
    for (name, e) in [
        ("`W/(8 pi k) - 1` (C0 = 0)", &energy_err),
        (
            "weak residual force, C0 = 0 (virtual work / that of C0 = 4)",
            &weak,
        ),
        ("RMS residual force density, C0 = 0, / (8 k_b)", &rms_err),
        ("C0 = 4: C0-part of the load against `-8 k_b n`, L2", &c0_l2),
        (
            "C0 = 4: C0-part of the load against `-8 k_b n`, max",
            &c0_max,
        ),
        (
            "C0 = 4: virtual work against the analytic load, relative",
            &weak_c0,
        ),
    ] {
        table.row(name, &[e.clone(), vec![common::rate(&hs, e)]].concat());
    }
    table.check();
}

/// Measured L2 errors of the C0-dependent Helfrich load on the sphere at levels 2, 3, 4.
const C0_PART_L2: [f64; 3] = [6.63e-4, 3.19e-4, 6.52e-4];

/// The divergence operator: `D x = 2 A_j` and `sum_j (D x)_j = 2 S` (div_s x = 2 exactly),
/// `D (U + Omega x x) = 0`, and `D^T gamma` is the derivative of `int gamma dS` (minus the
/// tension force); all exact identities, rounding-level bounds. And `D` is the Jacobian of
/// the nodal areas `A_j = int N_j dS` (finite differences, bound 1e-6).
#[test]
fn divergence_operator_identities() {
    for level in [2, 3] {
        let (_, quad, cur) = perturbed_biconcave(level, 13);
        let div = Divergence::new(&quad, &cur).unwrap();
        let s = area::area(&quad, &cur, None).unwrap();
        let dx = div.apply(&cur);
        let total: f64 = dx.iter().sum();
        assert!(
            (total / (2.0 * s) - 1.0).abs() < 1e-13,
            "{total} vs {}",
            2.0 * s
        );
        for (d, a) in dx.iter().zip(div.nodal_areas()) {
            assert!((d - 2.0 * a).abs() < 1e-13 * s);
        }
        let omega = Vector3::new(0.3, -0.8, 1.7);
        let u = Vector3::new(1.0, 2.0, -0.5);
        let rigid: Vec<Point> = cur.iter().map(|x| u + omega.cross(x)).collect();
        let dr = div.apply(&rigid);
        let rel = dr.iter().map(|v| v.abs()).fold(0.0, f64::max)
            / dx.iter().map(|v| v.abs()).fold(0.0, f64::max);
        println!(
            "level {level}: sum D x / 2S - 1 = {:.1e}, |D rigid| / |D x| = {rel:.1e}",
            total / (2.0 * s) - 1.0
        );
        assert!(rel < 1e-13);
        let mut rng = Xorshift::new(2);
        // D is the Jacobian of the nodal areas (so dA_j/dt = (D v)_j exactly, which the
        // local area correction relies on): central differences, h = 1e-5.
        let d = rng.points(cur.len());
        let h = 1e-5;
        let shift = |s: f64| -> Vec<Point> { cur.iter().zip(&d).map(|(x, v)| x + v * s).collect() };
        let ap = rbcflow::membrane::incompressibility::nodal_areas(&quad, &shift(h)).unwrap();
        let am = rbcflow::membrane::incompressibility::nodal_areas(&quad, &shift(-h)).unwrap();
        let dd = div.apply(&d);
        let fd: Vec<f64> = ap
            .iter()
            .zip(&am)
            .map(|(p, m)| (p - m) / (2.0 * h))
            .collect();
        let diff: Vec<f64> = fd.iter().zip(&dd).map(|(a, b)| a - b).collect();
        let rel_fd = norm(&diff) / norm(&dd);
        println!("   |FD(A_j) - D d| / |D d| = {rel_fd:.1e}");
        assert!(rel_fd < 1e-6, "{rel_fd:e}");
        let gamma: Vec<f64> = (0..cur.len()).map(|_| rng.next_f64()).collect();
        let (_, f) = forces(&SurfaceTension::new(quad.clone(), &gamma).unwrap(), &cur);
        let dtg = div.apply_transpose(&gamma);
        let dev = f
            .iter()
            .zip(&dtg)
            .map(|(a, b)| (a + b).norm())
            .fold(0.0, f64::max)
            / max_norm(&f);
        assert!(dev < 1e-12, "{dev:e}");
    }
}

/// The tension solve. (a) Perturbed biconcave, drag mobility: after the solve the projected
/// velocity has zero weak divergence to the GMRES tolerance (1e-10, recomputed here from the
/// returned velocity), and projecting again changes nothing. (b) A target divergence (local
/// area relaxation) is met to the same tolerance. (c) Unit sphere, drag 1, free velocity x
/// (uniform expansion): the tension that stops the expansion is gamma = c R^2/2 = 0.5 (from
/// f = 2 gamma H n = -2 gamma n); measured spread 2.8e-4 / 1.8e-4 at levels 2 / 3 (the
/// valence-5 curvature defect); bound 1e-3. (d) The constant mode: with a mobility that
/// conserves the area gradient it is exactly null, is detected (response < 1e-8) and
/// deflated, and the solve still reaches the tolerance; with a volume-conserving mobility on
/// the discrete sphere it is nearly null (response ~1e-4), is not deflated, and is solved.
#[test]
fn tension_solve_projects_onto_divergence_free_velocities() {
    let params = TensionParams::default();
    let tol = params.gmres.rel_tol;
    for level in [2, 3] {
        let (_, quad, cur) = perturbed_biconcave(level, 17);
        let mass = Arc::new(MassMatrix::new(&quad, &cur).unwrap());
        let solver = TensionSolver::new(&quad, &cur, mass.clone(), params).unwrap();
        let v_free: Vec<Point> = cur
            .iter()
            .map(|x| Point::new(x.x * x.y, x.z * x.z, (2.0 * x.x).sin()))
            .collect();
        let drag = LocalDrag::new(2.0).unwrap();
        let sol = solver.solve(&drag, &v_free, None).unwrap();
        let d_free = solver.divergence().apply(&v_free);
        let d_proj = solver.divergence().apply(&sol.velocity);
        let ratio = norm(&d_proj) / norm(&d_free);
        println!(
            "level {level}: {:?}, |D v| / |D v_free| = {ratio:.2e}",
            sol.report
        );
        assert!(ratio < 1.5 * tol, "{ratio:e}");
        assert!(!sol.report.deflated);
        let again = solver.solve(&drag, &sol.velocity, None).unwrap();
        let change = again
            .velocity
            .iter()
            .zip(&sol.velocity)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
            / max_norm(&sol.velocity);
        assert!(change < 1e-9, "second projection changed v by {change:e}");
        // (b) local area relaxation target.
        let reference: Vec<f64> = solver
            .divergence()
            .nodal_areas()
            .iter()
            .map(|a| a * 1.01)
            .collect();
        let target = solver.local_area_target(&reference, 0.5).unwrap();
        let sol = solver.solve(&drag, &v_free, Some(&target)).unwrap();
        let res: Vec<f64> = solver
            .divergence()
            .apply(&sol.velocity)
            .iter()
            .zip(&target)
            .map(|(d, t)| d - t)
            .collect();
        let b: Vec<f64> = d_free.iter().zip(&target).map(|(d, t)| d - t).collect();
        assert!(norm(&res) / norm(&b) < 1.5 * tol);
    }
    for level in [2, 3] {
        let (sphere, quad) = build(ShapeKind::Sphere, level);
        let x = &sphere.control;
        let mass = Arc::new(MassMatrix::new(&quad, x).unwrap());
        let solver = TensionSolver::new(&quad, x, mass.clone(), params).unwrap();
        // (c) uniform expansion.
        let sol = solver
            .solve(&LocalDrag::new(1.0).unwrap(), x, None)
            .unwrap();
        let spread = sol
            .tension
            .iter()
            .map(|g| (g - 0.5).abs())
            .fold(0.0, f64::max);
        println!("sphere level {level}: expansion tension max |gamma - 0.5| = {spread:.2e}");
        assert!(spread < 1e-3);
        assert!(sol.report.divergence_residual < 1.5 * tol);
        // (d) exactly null constant mode.
        let n = x.len();
        let mut ha = vec![Point::zeros(); n];
        area::area(&quad, x, Some(&mut ha)).unwrap();
        let mob = ProjectedDrag::new(1.0, &mass, ha).unwrap();
        let mut rng = Xorshift::new(4);
        let v_free = mob.velocity(&rng.points(n)).unwrap();
        let sol = solver.solve(&mob, &v_free, None).unwrap();
        println!("   area-conserving mobility: {:?}", sol.report);
        assert!(sol.report.deflated && sol.report.constant_mode_response < 1e-12);
        assert!(sol.report.divergence_residual < 1.5 * tol);
        assert!(
            sol.tension.iter().sum::<f64>().abs() < 1e-12 * norm(&sol.tension) * (n as f64).sqrt()
        );
        // Forcing the deflation off must not be needed to converge, but the detector must
        // not fire on the merely near-null volume-conserving case.
        let mut hv = vec![Point::zeros(); n];
        area::volume(&quad, x, Some(&mut hv)).unwrap();
        let mob = ProjectedDrag::new(1.0, &mass, hv).unwrap();
        let v_free = mob.velocity(&rng.points(n)).unwrap();
        let sol = solver.solve(&mob, &v_free, None).unwrap();
        println!("   volume-conserving mobility: {:?}", sol.report);
        assert!(!sol.report.deflated);
        assert!(
            sol.report.constant_mode_response > 1e-7 && sol.report.constant_mode_response < 1e-3
        );
        assert!(sol.report.divergence_residual < 1.5 * tol);
        let forced = TensionSolver::new(
            &quad,
            x,
            mass.clone(),
            TensionParams {
                null_mode: NullMode::Ignore,
                ..params
            },
        )
        .unwrap()
        .solve(&mob, &v_free, None)
        .unwrap();
        assert!(forced.report.divergence_residual < 1.5 * tol);
    }
}

/// The dense Schur complement `S = D Mob(M^-1 D^T)` of `solver` and `mob` (row-major,
/// column `j` = `S e_j`), shifted by `shift 1 1^T`, factorised as a preconditioner.
fn schur_preconditioner(
    solver: &TensionSolver,
    mob: &dyn Mobility,
    shift: impl Fn(&[f64]) -> f64,
) -> SchurPreconditioner {
    let n = solver.divergence().nodal_areas().len();
    let mut s = vec![0.0; n * n];
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        // tension_force_density is -M^-1 D^T gamma.
        let q: Vec<Point> = solver
            .tension_force_density(&e)
            .iter()
            .map(|p| -p)
            .collect();
        let col = solver.divergence().apply(&mob.velocity(&q).unwrap());
        for i in 0..n {
            s[i * n + j] = col[i];
        }
    }
    let c = shift(&s);
    s.iter_mut().for_each(|v| *v += c);
    SchurPreconditioner::new(rbcflow::linalg::DenseLu::from_row_major(n, &s))
}

/// The preconditioned tension solve gives the unpreconditioned solution in far fewer
/// iterations. Perturbed discocyte (level 2), volume-conserving drag mobility: with the
/// exact `S` as preconditioner GMRES converges in 1-2 iterations; with the `S` of a nearby
/// geometry (a smooth displacement of 0.02, larger than one implicit step moves the
/// membrane) in a few (measured 1 and 6, bounds 2 and 12), against 80 unpreconditioned; the
/// tension agrees to 1e-8 relative (measured 1.5e-9, the plain solve's own error)
/// and both velocities meet the divergence tolerance. On the sphere with an exactly null
/// constant mode (area-conserving mobility), `S + (|S|_F/n) 1 1^T` preconditions the
/// deflated solve, which stays zero-mean.
#[test]
fn preconditioned_tension_solve_matches_the_plain_one() {
    let params = TensionParams::default();
    let tol = params.gmres.rel_tol;
    let (_, quad, cur) = perturbed_biconcave(2, 17);
    let near: Vec<Point> = cur
        .iter()
        .map(|p| p + 0.02 * Point::new((2.0 * p.y).sin(), (2.0 * p.z).sin(), (2.0 * p.x).sin()))
        .collect();
    let setup = |x: &[Point]| {
        let mass = Arc::new(MassMatrix::new(&quad, x).unwrap());
        let solver = TensionSolver::new(&quad, x, mass.clone(), params).unwrap();
        let mut hv = vec![Point::zeros(); x.len()];
        area::volume(&quad, x, Some(&mut hv)).unwrap();
        let mob = ProjectedDrag::new(2.0, &mass, hv).unwrap();
        (solver, mob)
    };
    let (solver, mob) = setup(&cur);
    let v_free: Vec<Point> = cur
        .iter()
        .map(|x| Point::new(x.x * x.y, x.z * x.z, (2.0 * x.x).sin()))
        .collect();
    let plain = solver.solve(&mob, &v_free, None).unwrap();
    let exact = schur_preconditioner(&solver, &mob, |_| 0.0);
    let (near_solver, near_mob) = setup(&near);
    let nearby = schur_preconditioner(&near_solver, &near_mob, |_| 0.0);
    let gn = norm(&plain.tension);
    for (name, p, max_it) in [("exact", &exact, 2), ("nearby", &nearby, 12)] {
        let sol = solver
            .solve_preconditioned(&mob, &v_free, None, Some(p))
            .unwrap();
        let dg = distance(&sol.tension, &plain.tension);
        println!(
            "{name}: {} iterations (plain {}), |dgamma|/|gamma| = {:.1e}, residual {:.1e}",
            sol.report.iterations,
            plain.report.iterations,
            dg / gn,
            sol.report.divergence_residual
        );
        assert!(sol.report.iterations <= max_it, "{:?}", sol.report);
        assert!(plain.report.iterations > 5 * max_it);
        assert!(sol.report.divergence_residual < 1.5 * tol);
        assert!(dg < 1e-8 * gn);
    }
    // Deflated constant mode.
    let (sphere, quad) = build(ShapeKind::Sphere, 2);
    let x = &sphere.control;
    let n = x.len();
    let mass = Arc::new(MassMatrix::new(&quad, x).unwrap());
    let solver = TensionSolver::new(&quad, x, mass.clone(), params).unwrap();
    let mut ha = vec![Point::zeros(); n];
    area::area(&quad, x, Some(&mut ha)).unwrap();
    let mob = ProjectedDrag::new(1.0, &mass, ha).unwrap();
    let v_free = mob.velocity(&Xorshift::new(4).points(n)).unwrap();
    let plain = solver.solve(&mob, &v_free, None).unwrap();
    let p = schur_preconditioner(&solver, &mob, |s| {
        s.iter().map(|v| v * v).sum::<f64>().sqrt() / n as f64
    });
    let sol = solver
        .solve_preconditioned(&mob, &v_free, None, Some(&p))
        .unwrap();
    println!(
        "deflated: {} iterations (plain {}), {:?}",
        sol.report.iterations, plain.report.iterations, sol.report
    );
    assert!(sol.report.deflated && sol.report.iterations <= 2);
    assert!(sol.report.divergence_residual < 1.5 * tol);
    assert!(sol.tension.iter().sum::<f64>().abs() < 1e-12 * norm(&sol.tension) * (n as f64).sqrt());
    assert!(distance(&sol.tension, &plain.tension) < 1e-8 * norm(&plain.tension));
}

/// `|a - b|` (Euclidean).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Sliding. With C_f = +inf the cytoskeleton velocity is the bilayer velocity bit for bit;
/// with C_f = 1e12 the difference is exactly the O(1/C_f) sliding term (w(C_f) = w(1)/C_f
/// to rounding), i.e. v_SC equals v_BL up to 1e-12 relative, the size of that term. The
/// sliding velocity is discretely tangential (`src/membrane/sliding.rs`): its weak normal
/// component `int N_k n.w dS` vanishes for every k, and so does its area rate
/// `sum_j (D w)_j` (D of the incompressibility constraint), both to the Schur solve's
/// 1e-13 (measured 2e-13 and 1e-17 relative; the plain L2 projection used before gave
/// 6e-3 and 1.4e-3 at level 2). Pointwise its normal part is a discretisation error,
/// measured on a smoothly deformed discocyte as `||w.n|| / ||w||` = 6.0e-2, 1.15e-2 at
/// levels 2, 3 (the force density itself has a normal fraction 0.4); bounds 0.08 / 0.02 and
/// a factor >= 3 per level; its L2 distance to the pointwise `(I - n n) f` is 7.5e-2,
/// 1.4e-2 (plain projection 6.1e-2, 1.2e-2). And the sign: sliding alone (bilayer at rest)
/// lowers the cytoskeleton's elastic energy, exactly at the discrete rate
/// `F.w = C_f w^T M w`.
#[test]
fn sliding_limits_and_tangentiality() {
    let mut fractions = Vec::new();
    let mut distances = Vec::new();
    for level in [2, 3] {
        let (shape, quad) = build(ShapeKind::Biconcave, level);
        // A smooth in-plane-and-normal deformation of the discocyte (a random control-point
        // perturbation would give a force density that the level does not resolve).
        let cur: Vec<Point> = shape
            .control
            .iter()
            .map(|p| p + 0.05 * Point::new((2.0 * p.y).sin(), (2.0 * p.z).sin(), (2.0 * p.x).sin()))
            .collect();
        let sk = Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::Skalak {
                shear_modulus: 1.0,
                area_ratio: 2.0,
            },
            &shape.control,
        )
        .unwrap();
        let (_, f) = forces(&sk, &cur);
        let mass = Arc::new(MassMatrix::new(&quad, &cur).unwrap());
        let q = mass.solve(&f);
        let sliding = Sliding::new(quad.clone(), &cur, mass.clone()).unwrap();
        let v_bl: Vec<Point> = cur
            .iter()
            .map(|x| Point::new(-x.y, x.x, 0.1 * x.z))
            .collect();
        let v_inf = sliding
            .cytoskeleton_velocity(&v_bl, &q, f64::INFINITY)
            .unwrap();
        assert!(v_inf == v_bl);
        let w1 = sliding.sliding_velocity(&q, 1.0).unwrap();
        let v_big = sliding.cytoskeleton_velocity(&v_bl, &q, 1e12).unwrap();
        let vmax = max_norm(&v_bl);
        let dev = v_big
            .iter()
            .zip(&v_bl)
            .zip(&w1)
            .map(|((a, b), w)| (a - b - w / 1e12).norm())
            .fold(0.0, f64::max);
        let diff = v_big
            .iter()
            .zip(&v_bl)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        println!(
            "level {level}: C_f = 1e12: |v_SC - v_BL|/|v_BL| = {:.1e}, |v_SC - v_BL - w(1)/C_f| / |v_BL| = {:.1e}",
            diff / vmax,
            dev / vmax
        );
        assert!(dev <= 4.0 * f64::EPSILON * vmax);
        assert!(diff / vmax < 1e-11);
        let w10 = sliding.sliding_velocity(&q, 10.0).unwrap();
        for (a, b) in w10.iter().zip(&w1) {
            assert!((a * 10.0 - b).norm() <= 1e-14 * max_norm(&w1));
        }
        // Sliding relaxes the cytoskeleton: with the bilayer at rest the energy rate is
        // dW/dt = -F . w = -(1/C_f) q^T T q <= 0 (T is positive semi-definite).
        let power: f64 = f.iter().zip(&w1).map(|(a, b)| a.dot(b)).sum();
        assert!(
            power > 0.0,
            "sliding increases the cytoskeleton energy: F.w = {power:e}"
        );
        let mw: f64 = mass.apply(&w1).iter().zip(&w1).map(|(a, b)| a.dot(b)).sum();
        assert!(
            (power - mw).abs() <= 1e-12 * power,
            "F.w = {power:e}, w.Mw = {mw:e}"
        );
        // Discretely tangential: weak normal component and area rate (through D).
        let cw = norm(&sliding.weak_normal_component(&w1).unwrap());
        let cq = norm(&sliding.weak_normal_component(&q).unwrap());
        let div = Divergence::new(&quad, &cur).unwrap();
        let area_rate: f64 = div.apply(&w1).iter().sum();
        let g = div.apply_transpose(&vec![1.0; cur.len()]);
        let area_scale = field_norm(&g) * field_norm(&w1);
        let dist = tangential_distance(&quad, &cur, &q, &w1);
        let frac_w = sliding.normal_fraction(&w1).unwrap();
        let frac_q = sliding.normal_fraction(&q).unwrap();
        println!(
            "   |C w|/|C q| = {:.1e}, sum_j (D w)_j / (|D^T 1| |w|) = {:.1e}, ||w - (I - nn) f|| / ||(I - nn) f|| = {dist:.2e}",
            cw / cq,
            area_rate.abs() / area_scale
        );
        println!("   normal fraction: force density {frac_q:.2e}, sliding velocity {frac_w:.2e}");
        assert!(cw <= 1e-12 * cq, "{cw:e} vs {cq:e}");
        assert!(area_rate.abs() <= 1e-12 * area_scale, "{area_rate:e}");
        assert!(dist < [0.1, 0.02][level - 2], "{dist:e}");
        distances.push(dist);
        assert!(frac_w < [0.08, 0.02][level - 2], "{frac_w:e}");
        assert!(frac_q > 0.3);
        fractions.push(frac_w);
        assert!(matches!(
            sliding.sliding_velocity(&q, 0.0),
            Err(MembraneError::InvalidParameter {
                name: "friction",
                ..
            })
        ));
    }
    assert!(fractions[1] < fractions[0] / 3.0, "{fractions:?}");
    assert!(distances[1] < distances[0] / 3.0, "{distances:?}");
}

fn field_norm(x: &[Point]) -> f64 {
    x.iter().map(|p| p.norm_squared()).sum::<f64>().sqrt()
}

/// `||w - (I - n n) f|| / ||(I - n n) f||` in L2 on the surface `ctrl`, for the Loop fields
/// `f` and `w` (coefficients), with the pointwise normal of the surface.
fn tangential_distance(quad: &MembraneQuadrature, ctrl: &[Point], f: &[Point], w: &[Point]) -> f64 {
    let pts = quad.points(ctrl).unwrap();
    let (mut num, mut den) = (0.0, 0.0);
    for (e, row) in quad.tabulation().elements.iter().enumerate() {
        for (k, q) in row.iter().enumerate() {
            let (p, wj) = &pts[quad.offset(e) + k];
            let n = p.normal();
            let at = |c: &[Point]| -> Point {
                q.basis
                    .indices
                    .iter()
                    .zip(&q.basis.value)
                    .map(|(&j, &v)| c[j] * v)
                    .sum()
            };
            let fq = at(f);
            let pt = fq - n * n.dot(&fq);
            num += wj * (at(w) - pt).norm_squared();
            den += wj * pt.norm_squared();
        }
    }
    (num / den).sqrt()
}

/// Reference map under a pure rigid sliding: the mesh (a sphere) is at rest and the bilayer
/// rotates with angular velocity Omega, so w = v_SC - v_BL = -Omega x x. The bilayer starts
/// prestressed, with reference map rho_0(x) = L x (L = diag(1.2, 1, 0.9)); its labels rotate
/// with it, so the exact map is rho(x, t) = L Q(t)^T x, i.e. R_i(t) = L Q(t)^T X_i (Loop
/// surfaces are affine invariant), with Q(t) the rotation by Omega t (module doc of
/// `reference_map`). Integrated with RK4, dt = 0.05, to t = 1 (a rotation of 1.07 rad).
/// Errors: RK4 (~dt^4) and the non-tangential part of Omega x x on the discrete sphere (the
/// rate sees only the tangential part); measured 6.5e-4 and 1.6e-4 at levels 2 and 3
/// (rate 2, so the geometric part dominates); bounds 1.5x those.
/// Then the bilayer's elastic forces (the prestress pattern must turn with the material):
/// against the advected map they match those against the exact map, while a frozen
/// (non-advected) map is wrong by O(1). (The total energy cannot tell: on a sphere it does
/// not depend on how the ellipsoidal reference is turned.)
#[test]
fn reference_map_follows_rigid_sliding() {
    let omega = Vector3::new(0.2, -0.3, 1.0);
    let l = Matrix3::from_diagonal(&Vector3::new(1.2, 1.0, 0.9));
    let mut errors = Vec::new();
    for level in [2, 3] {
        let (sphere, quad) = build(ShapeKind::Sphere, level);
        let x = &sphere.control;
        let mass = Arc::new(MassMatrix::new(&quad, x).unwrap());
        let map = ReferenceMap::new(quad.clone(), x, mass).unwrap();
        let w: Vec<Point> = x.iter().map(|p| -omega.cross(p)).collect();
        let r0: Vec<Point> = x.iter().map(|p| l * p).collect();
        let mut r = r0.clone();
        let (dt, steps) = (0.05, 20);
        let add = |a: &[Point], b: &[Point], s: f64| -> Vec<Point> {
            a.iter().zip(b).map(|(p, q)| p + q * s).collect()
        };
        for _ in 0..steps {
            let k1 = map.rate(&r, &w).unwrap();
            let k2 = map.rate(&add(&r, &k1, dt / 2.0), &w).unwrap();
            let k3 = map.rate(&add(&r, &k2, dt / 2.0), &w).unwrap();
            let k4 = map.rate(&add(&r, &k3, dt), &w).unwrap();
            for i in 0..r.len() {
                r[i] += (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) * (dt / 6.0);
            }
        }
        let t = dt * steps as f64;
        let q_t: Matrix3<f64> = *Rotation3::from_scaled_axis(omega * t).matrix();
        let exact: Vec<Point> = x.iter().map(|p| l * (q_t.transpose() * p)).collect();
        let err = r
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let moved = r0
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let law = HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 2.0,
        };
        let bilayer_forces = |reference: &[Point]| {
            forces(&Hyperelastic::new(quad.clone(), law, reference).unwrap(), x).1
        };
        let (f_adv, f_exact, f_frozen) = (
            bilayer_forces(&r),
            bilayer_forces(&exact),
            bilayer_forces(&r0),
        );
        let dev = |a: &[Point]| {
            a.iter()
                .zip(&f_exact)
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max)
                / max_norm(&f_exact)
        };
        println!(
            "level {level}: max |R - L Q^T X| = {err:.2e} (labels moved by {moved:.2}); bilayer force vs exact map: advected {:.1e}, frozen {:.2}",
            dev(&f_adv),
            dev(&f_frozen)
        );
        errors.push(err);
        assert!(dev(&f_adv) < 0.02, "{:e}", dev(&f_adv));
        assert!(dev(&f_frozen) > 0.3);
    }
    assert!(
        errors[0] < 1.5 * MAP_ERR[0] && errors[1] < 1.5 * MAP_ERR[1],
        "{errors:?}"
    );
}

/// Measured reference-map errors at levels 2 and 3 (see the test above).
const MAP_ERR: [f64; 2] = [6.5e-4, 1.6e-4];

/// Bad inputs give typed errors that name the value.
#[test]
fn invalid_inputs_are_reported() {
    let (shape, quad) = build(ShapeKind::Sphere, 1);
    let err = Hyperelastic::new(
        quad.clone(),
        HyperelasticLaw::Skalak {
            shear_modulus: -1.0,
            area_ratio: 2.0,
        },
        &shape.control,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        MembraneError::InvalidParameter {
            name: "shear_modulus",
            value,
            ..
        } if value == -1.0
    ));
    assert!(err.to_string().contains("-1") && err.to_string().contains("allowed"));
    let e = Helfrich::new(quad.clone(), 1.0, 0.0).unwrap();
    assert!(matches!(
        e.energy(&shape.control[1..]),
        Err(MembraneError::WrongControlCount { got, expected }) if got + 1 == expected
    ));
    let collapsed = vec![Point::zeros(); shape.control.len()];
    assert!(matches!(
        e.energy(&collapsed),
        Err(MembraneError::DegenerateSurface { .. })
    ));
    assert!(matches!(
        Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
            &collapsed
        ),
        Err(MembraneError::DegenerateReference { .. })
    ));
    assert!(LocalDrag::new(0.0).is_err());
    assert!(AreaConstraint::area(quad.clone(), 1.0, -2.0).is_err());
}

/// Mass matrix: partition of unity (`sum M_ij = S`), symmetry, and the L2 projection of a
/// Loop field returns its coefficients (rounding-level bounds).
#[test]
fn mass_matrix_projection_is_exact_on_the_loop_space() {
    let (_, quad, cur) = perturbed_biconcave(3, 3);
    let mass = MassMatrix::new(&quad, &cur).unwrap();
    let m = mass.matrix();
    let total: f64 = m.values().iter().sum();
    let s = area::area(&quad, &cur, None).unwrap();
    assert!((total / s - 1.0).abs() < 1e-13);
    for i in (0..m.nrows()).step_by(37) {
        for (j, v) in m.row(i) {
            assert_eq!(v, m.get(j, i));
        }
    }
    let mut rng = Xorshift::new(8);
    let c = rng.points(cur.len());
    let f = mass.apply(&c);
    let back = mass.solve(&f);
    let err = back
        .iter()
        .zip(&c)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(err < 1e-11, "{err:e}");
}

/// `rbcflow bench membrane --levels 2` prints one JSON object per line and part, with the
/// required fields; finite-difference errors meet the bound; a bad level is
/// rejected naming the allowed range.
#[test]
fn bench_membrane_prints_one_record_per_part() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(["bench", "membrane", "--levels", "2"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let records: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    let parts: Vec<&str> = records
        .iter()
        .map(|r| r["part"].as_str().unwrap())
        .collect();
    for p in [
        "skalak",
        "neo-hookean",
        "helfrich",
        "area",
        "tension",
        "sliding",
    ] {
        assert!(parts.contains(&p), "missing part {p}: {parts:?}");
    }
    for r in &records {
        assert_eq!(r["level"], 2);
        assert!(r["seconds"].as_f64().unwrap() > 0.0);
        assert!(r.get("fd_rel_error").is_some());
        if let Some(e) = r["fd_rel_error"].as_f64() {
            assert!(e < 1e-6, "{r}");
        }
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(["bench", "membrane", "--levels", "2,9"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains('9') && err.contains("1..=5"), "{err}");
}

/// The force Jacobian (point Hessians by differences of the analytic density gradients) (Skalak + Helfrich + a stretched global
/// area penalty, on a perturbed discocyte) against directional central differences of the
/// total force, `H v = (F(X + d v) - F(X - d v))/(2 d)`, for random directions `v`; and its
/// symmetry (`H = -d^2 W/dX^2`). A missed coupling or a wrong basis coefficient shows as
/// an O(1) error.
#[test]
fn force_jacobian_matches_directional_derivatives() {
    for level in [1usize, 2] {
        let (shape, quad, x) = perturbed_biconcave(level, 11);
        let skalak = Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::Skalak {
                shear_modulus: 1.0,
                area_ratio: 80.0,
            },
            &shape.control,
        )
        .unwrap();
        let helfrich = Helfrich::new(quad.clone(), 0.05, 0.0).unwrap();
        let a0 = area::area(&quad, &shape.control, None).unwrap();
        let penalty = AreaConstraint::area(quad.clone(), 1e3 / 6.0, 0.97 * a0).unwrap();
        let terms = [
            JacobianTerm::Local(&skalak),
            JacobianTerm::Local(&helfrich),
            JacobianTerm::Global(&penalty),
        ];
        let h = force_jacobian(&quad, &terms, &x).unwrap();
        let parts: [&dyn MembraneEnergy; 3] = [&skalak, &helfrich, &penalty];
        let total = |y: &[Point]| -> Vec<f64> {
            let mut f = vec![Point::zeros(); y.len()];
            total_forces(&parts, y, &mut f).unwrap();
            f.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
        };
        let worst = hessian_error(&h, &x, total);
        let dense = h.local.to_dense();
        let (mut asym, mut norm) = (0.0f64, 0.0f64);
        for (i, row) in dense.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                asym = asym.max((v - dense[j][i]).abs());
                norm = norm.max(v.abs());
            }
        }
        println!(
            "level {level}: {} points, nnz {}, |Hv - FD|/|FD| = {worst:.1e}, max|H - H^T|/max|H| = {:.1e}",
            x.len(),
            h.local.nnz(),
            asym / norm
        );
        assert!(worst < 1e-6, "level {level}: {worst:e}");
        assert!(asym / norm < 1e-6, "level {level}: {:e}", asym / norm);
    }
}

/// The tangential projector tests' setting: a smoothly deformed discocyte at level 1 (its
/// quadrature and control points) and a field `u` with large tangential and normal parts
/// (a rotation plus a normal field).
fn deformed_discocyte_with_field() -> (Arc<MembraneQuadrature>, Vec<Point>, Vec<Point>) {
    let (shape, quad) = build(ShapeKind::Biconcave, 1);
    let cur: Vec<Point> = shape
        .control
        .iter()
        .map(|p| p + 0.05 * Point::new((2.0 * p.y).sin(), (2.0 * p.z).sin(), (2.0 * p.x).sin()))
        .collect();
    let u: Vec<Point> = cur
        .iter()
        .map(|x| Point::new(-x.y, x.x, 0.1 * x.z) + 0.3 * x)
        .collect();
    (quad, cur, u)
}

/// The variation of the tangential projector with the geometry,
/// `Sliding::projection_derivative(u)` = `d(Pi(X) u)/dX` at fixed `u` (used by the
/// linearisation of the vesicle's mesh motion), against central differences (step 1e-6)
/// along random directions, on a smoothly deformed discocyte at level 1 for a field `u`
/// with large tangential and normal parts (a rotation plus a normal field). Also checks
/// that the dense projector `tangential_part_columns` is the GMRES one.
#[test]
fn projection_derivative_matches_central_differences() {
    let (quad, cur, u) = deformed_discocyte_with_field();
    let n = cur.len();
    let project = |x: &[Point]| -> Vec<Point> {
        let mass = Arc::new(MassMatrix::new(&quad, x).unwrap());
        Sliding::new(quad.clone(), x, mass)
            .unwrap()
            .tangential_part(&u)
            .unwrap()
    };
    let mass = Arc::new(MassMatrix::new(&quad, &cur).unwrap());
    let sliding = Sliding::new(quad.clone(), &cur, mass).unwrap();
    // Dense against GMRES projector on u.
    let mut col: Vec<f64> = u.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    sliding.tangential_part_columns(&mut col, 1);
    let pu = project(&cur);
    let dense_err = pu
        .iter()
        .enumerate()
        .map(|(i, p)| (p - Point::new(col[3 * i], col[3 * i + 1], col[3 * i + 2])).norm())
        .fold(0.0, f64::max);
    let d = sliding.projection_derivative(&u).unwrap();
    let w = 3 * n;
    let mut rng = Xorshift::new(11);
    let mut worst = 0.0f64;
    for _ in 0..3 {
        let dir: Vec<Point> = (0..n).map(|_| rng.point()).collect();
        let h = 1e-6;
        let shifted = |s: f64| -> Vec<Point> {
            let x: Vec<Point> = cur.iter().zip(&dir).map(|(a, b)| a + b * s).collect();
            project(&x)
        };
        let (p, m) = (shifted(h), shifted(-h));
        let fd: Vec<f64> = p
            .iter()
            .zip(&m)
            .flat_map(|(a, b)| {
                let v = (a - b) / (2.0 * h);
                [v.x, v.y, v.z]
            })
            .collect();
        let flat: Vec<f64> = dir.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let jd: Vec<f64> = (0..w)
            .map(|r| {
                d[r * w..(r + 1) * w]
                    .iter()
                    .zip(&flat)
                    .map(|(a, b)| a * b)
                    .sum()
            })
            .collect();
        let num: f64 = jd.iter().zip(&fd).map(|(a, b)| (a - b).powi(2)).sum();
        let den: f64 = fd.iter().map(|b| b * b).sum();
        worst = worst.max((num / den).sqrt());
    }
    println!(
        "projector: dense vs GMRES {dense_err:.1e} (|Pi u| {:.2}); d(Pi u)/dX against central differences: {worst:.2e}",
        max_norm(&pu)
    );
    assert!(dense_err < 1e-10 * max_norm(&pu), "{dense_err:e}");
    assert!(worst < 1e-6, "{worst:e}");
}

/// `Sliding::tangential_linearization(u, Y, A)` = `Pi (Y + M^-1 A) + d(Pi u)/dX`, folded
/// into one mass solve and one Schur solve of `3n` columns, against the same sum done term
/// by term: the column projector `tangential_part_columns` of `Y + mass_solve_columns(A)`
/// plus `projection_derivative(u)` (itself checked against central differences above), on
/// the deformed discocyte at level 1 with a random dense `Y` and a sparse `A` (a mass
/// variation, scaled).
#[test]
fn tangential_linearization_is_the_projection_of_its_columns_plus_the_variation() {
    let (quad, cur, u) = deformed_discocyte_with_field();
    let w = 3 * cur.len();
    let mass = Arc::new(MassMatrix::new(&quad, &cur).unwrap());
    let sliding = Sliding::new(quad.clone(), &cur, mass).unwrap();
    let mut rng = Xorshift::new(5);
    let y: Vec<f64> = (0..w * w).map(|_| rng.next_f64() - 0.5).collect();
    let a = sliding.mass_variation(&u).unwrap();
    let folded = sliding
        .tangential_linearization(&u, Some(y.clone()), &[(0.7, &a)])
        .unwrap();
    let scaled = a.with_values(a.values().iter().map(|v| 0.7 * v).collect());
    let mut by_terms: Vec<f64> = sliding
        .mass_solve_columns(&scaled)
        .iter()
        .zip(&y)
        .map(|(p, q)| p + q)
        .collect();
    sliding.tangential_part_columns(&mut by_terms, w);
    let dpi = sliding.projection_derivative(&u).unwrap();
    by_terms.iter_mut().zip(&dpi).for_each(|(p, q)| *p += q);
    let scale = by_terms.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let gap = folded
        .iter()
        .zip(&by_terms)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    println!("tangential linearisation folded against term by term: {gap:.1e} of {scale:.2}");
    assert!(gap < 1e-12 * scale, "{gap:e} of {scale:e}");
}
