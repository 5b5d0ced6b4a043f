//! Tests of the operator assembly that need its internals: the adaptive split's memo
//! (`adaptive.rs`) against the split evaluating every basis anew.

use super::*;
use crate::shapes::{Axis, ShapeKind, ShapeSpec};
use crate::surface::BasisAt;

/// The parametric triangle of a part from its key, read independently of the split's
/// own traversal: the key's base-4 digits after the leading 1, each a child (0, 1, 2 at
/// the corners 0, 1, 2, 3 the middle).
fn triangle_of(key: u64) -> [[f64; 2]; 3] {
    let depth = (63 - key.leading_zeros()) / 2;
    let mut t = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    for level in (0..depth).rev() {
        let c = (key >> (2 * level)) & 3;
        let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let (ab, bc, ca) = (mid(t[0], t[1]), mid(t[1], t[2]), mid(t[2], t[0]));
        t = [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [ab, bc, ca]][c as usize];
    }
    t
}

fn same(a: &BasisAt, b: &BasisAt) -> bool {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    a.indices == b.indices
        && bits(&a.value) == bits(&b.value)
        && bits(&a.d1[0]) == bits(&b.d1[0])
        && bits(&a.d1[1]) == bits(&b.d1[1])
}

/// The split as it was before the memo: every part's basis evaluated anew.
fn direct_plan(
    solver: &StokesSolver,
    e: usize,
    y: &Point,
    ctrl: &[Point],
    diam: f64,
    indices: &[usize],
) -> (PlanGeometry, Vec<f64>) {
    let quad = &solver.params.quadrature;
    let rule = crate::quadrature::TriangleRule::with_degree(quad.near_degree).unwrap();
    let m = indices.len();
    let mut g = PlanGeometry::default();
    let mut values = Vec::new();
    let mut stack = vec![([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0usize)];
    while let Some((t, depth)) = stack.pop() {
        let c = [
            (t[0][0] + t[1][0] + t[2][0]) / 3.0,
            (t[0][1] + t[1][1] + t[2][1]) / 3.0,
        ];
        let centre = solver.surface.evaluate(ctrl, e, c[0], c[1]).unwrap().x;
        let size = diam * 0.5f64.powi(depth as i32);
        if depth < quad.adaptive_depth && (centre - y).norm() < quad.near_factor * size {
            let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            let (ab, bc, ca) = (mid(t[0], t[1]), mid(t[1], t[2]), mid(t[2], t[0]));
            for child in [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [ab, bc, ca]] {
                stack.push((child, depth + 1));
            }
            continue;
        }
        let sub = rule.mapped(t);
        for (&[xi, eta], &w) in sub.points.iter().zip(&sub.weights) {
            let b = solver.surface.basis(e, xi, eta).unwrap();
            let p = b.point(ctrl);
            g.x.push(p.x);
            g.ds.push(p.area_vector() * w);
            let start = values.len();
            values.resize(start + m, 0.0);
            for (k, &gi) in b.indices.iter().enumerate() {
                values[start + indices.iter().position(|&x| x == gi).unwrap()] = b.value[k];
            }
        }
    }
    (g, values)
}

/// The remembered split gives every adaptive plan of an assembly bit for bit as the
/// split evaluating every basis anew ([`direct_plan`]), for every collocation point and
/// element it runs on, at level 3 (the discocyte, then the same cell sheared and
/// flattened, read with what the first geometry left).
#[test]
fn remembered_split_gives_the_plans_of_the_direct_one() {
    let s = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 3,
    }
    .build()
    .unwrap();
    let moved: Vec<Point> = s
        .control
        .iter()
        .map(|p| {
            Point::new(
                1.04 * p.x + 0.05 * p.z,
                0.98 * p.y,
                0.8 * p.z + 0.03 * p.x * p.x,
            )
        })
        .collect();
    let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    let quad = solver.params.quadrature;
    let mut pairs = 0;
    for ctrl in [&s.control, &moved] {
        let prep = Prepared::new(&solver, ctrl);
        for (k, y) in prep.collocation.iter().enumerate() {
            for (e, tri) in solver.surface.mesh().triangles().iter().enumerate() {
                let (centre, diam) = prep.spheres[e];
                if prep.slot(y, Some(k), e, tri, quad.near_factor) != 1
                    || (y - centre).norm() >= quad.adaptive_factor * diam
                {
                    continue;
                }
                let indices = &solver.rules.elements[e].indices;
                let (g, v) = solver.adaptive_plan(e, y, ctrl, diam, indices);
                let (gd, vd) = direct_plan(&solver, e, y, ctrl, diam, indices);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let flat = |v: &[Point]| v.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
                assert_eq!(bits(&v), bits(&vd), "point {k}, element {e}: basis values");
                assert_eq!(
                    bits(&flat(&g.x)),
                    bits(&flat(&gd.x)),
                    "point {k}, element {e}: points"
                );
                assert_eq!(
                    bits(&flat(&g.ds)),
                    bits(&flat(&gd.ds)),
                    "point {k}, element {e}: area vectors"
                );
                pairs += 1;
            }
        }
    }
    println!(
        "{pairs} adaptive pairs, {:?} parts (final) remembered",
        solver.adaptive_parts()
    );
    assert!(pairs > 0);
}

/// Every part the adaptive split remembered holds, bit for bit, the Loop basis at the
/// centre of its triangle and at the near rule's points on it: what the split evaluated
/// before it remembered anything. A discocyte at level 2 flattened by 20 %, whose
/// dimples are closer than an element.
#[test]
fn remembered_parts_hold_the_basis_of_their_triangles() {
    let s = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level: 2,
    }
    .build()
    .unwrap();
    let flat: Vec<Point> = s
        .control
        .iter()
        .map(|p| Point::new(p.x, p.y, 0.8 * p.z))
        .collect();
    let solver = StokesSolver::new(&s.surface, StokesParams::default()).unwrap();
    solver.operator(&flat, 0.4).unwrap();
    let rule =
        crate::quadrature::TriangleRule::with_degree(solver.params.quadrature.near_degree).unwrap();
    let (mut parts, mut leaves, mut deepest) = (0, 0, 0);
    solver.part_basis.for_each(|e, key, part| {
        let t = triangle_of(key);
        let c = [
            (t[0][0] + t[1][0] + t[2][0]) / 3.0,
            (t[0][1] + t[1][1] + t[2][1]) / 3.0,
        ];
        let centre = s.surface.basis(e, c[0], c[1]).unwrap();
        assert!(
            same(&part.centre, &centre),
            "element {e}, part {key:b}: centre"
        );
        parts += 1;
        deepest = deepest.max((63 - key.leading_zeros()) / 2);
        if let Some(leaf) = part.leaf_if_made() {
            let sub = rule.mapped(t);
            assert_eq!(leaf.len(), sub.points.len());
            for ((w, b), (&[xi, eta], &ws)) in leaf.iter().zip(sub.points.iter().zip(&sub.weights))
            {
                assert_eq!(
                    w.to_bits(),
                    ws.to_bits(),
                    "element {e}, part {key:b}: weight"
                );
                let direct = s.surface.basis(e, xi, eta).unwrap();
                assert!(same(b, &direct), "element {e}, part {key:b}: rule point");
            }
            leaves += 1;
        }
    });
    println!("{parts} parts, {leaves} final, {deepest} splits deep");
    assert!(
        leaves > 0 && deepest >= 2,
        "{parts} parts, {leaves} final, depth {deepest}"
    );
}
