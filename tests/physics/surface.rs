//! Exactness of the Loop surface evaluation: invariance under subdivision, limit masks,
//! C1 continuity across elements, and derivatives against finite differences.

use crate::common;

use std::collections::HashMap;

use common::{element_samples, perturb};
use rbcflow::mesh::{ControlMesh, Point};
use rbcflow::surface::{child_coordinates, LoopSurface};

/// A randomly perturbed control mesh at `level` (icosahedral topology).
fn perturbed(level: usize, seed: u64) -> (LoopSurface, Vec<Point>) {
    let (mesh, pts) = ControlMesh::icosahedral(level);
    let pts = perturb(seed, &pts, 0.05);
    (LoopSurface::new(mesh), pts)
}

/// Evaluating element e at (xi, eta) equals evaluating the refined mesh (control points
/// S X) in the child that contains the point: the surface does not change under refinement.
/// Covers regular patches, valence-5 patches (points down to 1e-7 from the corner) and the
/// level-0 icosahedron (every corner extraordinary, evaluated through one refinement).
#[test]
fn surface_is_invariant_under_subdivision() {
    for level in 0..=2 {
        let (coarse, x) = perturbed(level, 7 + level as u64);
        let (fine_mesh, s) = coarse.mesh().subdivide();
        let fine = LoopSurface::new(fine_mesh);
        let xf = s.apply(&x);
        // [position, tangents, second derivatives] away from corners, and within 1e-7 of a
        // corner, where rounding is amplified: the derivative weights there are differences
        // of O(1) numbers that shrink like lambda^m after m = 23 local subdivisions.
        let mut far = [0.0f64; 3];
        let mut near = [0.0f64; 3];
        for e in 0..coarse.n_elements() {
            for &(xi, eta) in &element_samples() {
                let p = coarse.evaluate(&x, e, xi, eta).unwrap();
                let (child, (xc, ec), jac) = child_coordinates(xi, eta);
                let q = fine.evaluate(&xf, 4 * e + child, xc, ec).unwrap();
                // d/dxi_j = sum_i jac[i][j] d/dchild_i; second derivatives J^T H J.
                let a = [q.a1, q.a2];
                let hq = [[q.a11, q.a12], [q.a12, q.a22]];
                let t = |j: usize| a[0] * jac[0][j] + a[1] * jac[1][j];
                let hh = |i: usize, j: usize| {
                    let mut s = rbcflow::Point::zeros();
                    for k in 0..2 {
                        for l in 0..2 {
                            s += hq[k][l] * (jac[k][i] * jac[l][j]);
                        }
                    }
                    s
                };
                let d1 =
                    ((p.a1 - t(0)).norm() + (p.a2 - t(1)).norm()) / (p.a1.norm() + p.a2.norm());
                let d2 = ((p.a11 - hh(0, 0)).norm()
                    + (p.a12 - hh(0, 1)).norm()
                    + (p.a22 - hh(1, 1)).norm())
                    / (p.a11.norm() + p.a12.norm() + p.a22.norm());
                let errs = [(p.x - q.x).norm(), d1, d2];
                let close = xi.min(eta).min(1.0 - xi - eta) < 1e-6
                    && xi.max(eta).max(1.0 - xi - eta) > 0.99;
                let slot = if close { &mut near } else { &mut far };
                for k in 0..3 {
                    slot[k] = slot[k].max(errs[k]);
                }
            }
        }
        println!(
            "level {level}: |x - x_fine| {:.1e}/{:.1e}, tangents rel {:.1e}/{:.1e}, second derivatives rel {:.1e}/{:.1e} (far/within 1e-7 of a corner)",
            far[0], near[0], far[1], near[1], far[2], near[2]
        );
        assert!(far[0] < 1e-14 && near[0] < 1e-14, "position mismatch");
        assert!(
            far[1] < 1e-12 && far[2] < 1e-11,
            "derivative mismatch away from corners"
        );
        assert!(
            near[1] < 1e-9 && near[2] < 1e-6,
            "derivative mismatch near corners"
        );
    }
}

/// The limit mask equals the limit of repeated subdivision. After k steps the vertex
/// positions differ from the limit by O(mu^k), mu = 1/4 at regular vertices (the tangential
/// eigenvalue 1/2 does not move the vertex itself) and about 0.2 at valence 5; we check the
/// decay and the final size.
#[test]
fn limit_mask_equals_repeated_subdivision() {
    let (surface, x) = perturbed(1, 11);
    let limit = surface.limit().positions(&x);
    let mut mesh = surface.mesh().clone();
    let mut pts = x.clone();
    let mut errors = Vec::new();
    for _ in 0..6 {
        let (fine, s) = mesh.subdivide();
        pts = s.apply(&pts);
        mesh = fine;
        let err = (0..x.len())
            .map(|v| (pts[v] - limit[v]).norm())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    println!("max |x_k - x_limit| for k = 1..6: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < 0.3 * w[0], "no geometric decay: {errors:?}");
    }
    assert!(errors[5] < 1e-4);
}

/// Evaluation approaching a corner tends to the limit position (and the normal to the
/// limit-mask normal), at regular and at extraordinary vertices.
#[test]
fn evaluation_at_corners_matches_limit_masks() {
    let (surface, x) = perturbed(2, 3);
    let lp = surface.limit().positions(&x);
    let ln = surface.limit().normals(&x);
    let mut worst_regular = 0.0f64;
    let mut worst_extra = (0.0f64, 0.0f64);
    for (e, tri) in surface.mesh().triangles().iter().enumerate() {
        let v = tri[0];
        let d = if surface.mesh().valence(v) == 6 {
            0.0
        } else {
            1e-10
        };
        let p = surface.evaluate(&x, e, d, d).unwrap();
        let dx = (p.x - lp[v]).norm();
        if d == 0.0 {
            worst_regular = worst_regular.max(dx);
            let dn = (p.normal() - ln[v]).norm();
            worst_regular = worst_regular.max(dn);
        } else {
            worst_extra.0 = worst_extra.0.max(dx);
            worst_extra.1 = worst_extra.1.max((p.normal() - ln[v]).norm());
        }
    }
    println!(
        "regular corners: {worst_regular:.2e}; valence-5 at 1e-10: position {:.2e}, normal {:.2e}",
        worst_extra.0, worst_extra.1
    );
    assert!(worst_regular < 1e-13);
    assert!(worst_extra.0 < 1e-9);
    assert!(worst_extra.1 < 1e-3);
}

/// Positions and normals agree across every element edge (the surface is C1), evaluated
/// from both sides at several points of the edge.
#[test]
fn positions_and_normals_continuous_across_edges() {
    let (surface, x) = perturbed(2, 5);
    let mut owner: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for (t, tri) in surface.mesh().triangles().iter().enumerate() {
        for k in 0..3 {
            owner.insert((tri[k], tri[(k + 1) % 3]), (t, k));
        }
    }
    // Point at fraction s from corner k to corner k+1 of an element.
    let corner = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)];
    let on_edge = |k: usize, s: f64| {
        let (a, b) = (corner[k], corner[(k + 1) % 3]);
        ((1.0 - s) * a.0 + s * b.0, (1.0 - s) * a.1 + s * b.1)
    };
    let (mut dx, mut dn) = (0.0f64, 0.0f64);
    for (&(p, q), &(t, k)) in &owner {
        let (t2, k2) = owner[&(q, p)];
        for s in [1e-6, 0.25, 0.5, 0.8] {
            let (u1, v1) = on_edge(k, s);
            let (u2, v2) = on_edge(k2, 1.0 - s);
            let a = surface.evaluate(&x, t, u1, v1).unwrap();
            let b = surface.evaluate(&x, t2, u2, v2).unwrap();
            dx = dx.max((a.x - b.x).norm());
            dn = dn.max((a.normal() - b.normal()).norm());
        }
    }
    println!("edge jumps: position {dx:.2e}, normal {dn:.2e}");
    assert!(dx < 1e-13);
    assert!(dn < 1e-9);
}

/// First and second parametric derivatives against central differences of the position,
/// in regular and irregular elements.
#[test]
fn derivatives_match_finite_differences() {
    let (surface, x) = perturbed(1, 9);
    let h = 1e-5;
    let mut worst = (0.0f64, 0.0f64);
    for e in 0..surface.n_elements() {
        for &(xi, eta) in &[(0.2, 0.3), (0.05, 0.02), (0.6, 0.35), (0.02, 0.9)] {
            let p = surface.evaluate(&x, e, xi, eta).unwrap();
            let ev = |a: f64, b: f64| surface.evaluate(&x, e, a, b).unwrap();
            let (px, mx) = (ev(xi + h, eta), ev(xi - h, eta));
            let (py, my) = (ev(xi, eta + h), ev(xi, eta - h));
            let fd1 = (px.x - mx.x) / (2.0 * h);
            let fd2 = (py.x - my.x) / (2.0 * h);
            let s1 = p.a1.norm() + p.a2.norm();
            worst.0 = worst
                .0
                .max(((fd1 - p.a1).norm() + (fd2 - p.a2).norm()) / s1);
            let fd11 = (px.a1 - mx.a1) / (2.0 * h);
            let fd12 = (py.a1 - my.a1) / (2.0 * h);
            let fd22 = (py.a2 - my.a2) / (2.0 * h);
            let s2 = p.a11.norm() + p.a12.norm() + p.a22.norm();
            let e2 = (fd11 - p.a11).norm() + (fd12 - p.a12).norm() + (fd22 - p.a22).norm();
            worst.1 = worst.1.max(e2 / s2);
        }
    }
    println!(
        "finite differences: first {:.2e}, second {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-8);
    // The limit surface is only C2 across the knots of the subdivision rings near a valence-5
    // corner, so a central difference of the second derivative there carries an O(h) error.
    assert!(worst.1 < 1e-4);
}
