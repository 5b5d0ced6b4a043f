//! Critical points and vortices of a planar vector field given at the vertices of a
//! triangulation (e.g. the velocity in a plane section of the flow around a cell), with the
//! field linear in each triangle.
//!
//! # Method
//!
//! In a triangle with vertices `x_0, x_1, x_2` and vectors `v_0, v_1, v_2` the interpolant
//! is `v(x) = v_0 + J (x - x_0)`, `J = [v_1 - v_0, v_2 - v_0] [x_1 - x_0, x_2 - x_0]^-1`
//! (constant). The triangle holds a zero iff the winding number of `v` along its boundary,
//! traversed counter-clockwise, is nonzero; that number is the zero's Poincare index
//! (`sign det J`): +1 for a centre, focus or node, -1 for a saddle. The zero is located by
//! solving `lambda_1 (v_1 - v_0) + lambda_2 (v_2 - v_0) = -v_0` for the barycentric
//! coordinates, `x = x_0 + lambda_1 (x_1 - x_0) + lambda_2 (x_2 - x_0)`.
//!
//! Kinds of an index +1 point: a **vortex** (centre or focus) when the eigenvalues of `J`
//! are complex, `tr(J)^2 < 4 det(J)`, otherwise a **node**. The sense of rotation is the
//! sign of the curl `J_21 - J_12` (`dv_y/dx - dv_x/dy`): positive is counter-clockwise. A
//! vortex always has a sense (complex eigenvalues need `J_12 J_21 < 0`).
//!
//! # Zeros on edges and vertices
//!
//! Each winding number is that of the field `v - o` with the origin shifted to `o = (e,
//! e^2)`, `e -> 0+` (a symbolic perturbation). It is counted by the crossings of the ray
//! from `o` along `+x` (a vector is below the ray iff `v_y <= 0`); an edge `a -> b` that
//! crosses upwards counts +1 if `o` is left of it, downwards -1 if right, where the side
//! of `o` is the sign of the first nonzero term of
//!
//! ```text
//! (b - a) x (o - a) = a x b + e (a_y - b_y) + e^2 (b_x - a_x).
//! ```
//!
//! On a crossing edge `a_y - b_y` is nonzero, negative upwards and positive downwards, so
//! an edge through the origin (`a x b = 0`, crossing at `x = O(e^2)`, left of `o`) never
//! counts, and the rule is: +1 for `a x b > 0` upwards, -1 for `a x b < 0` downwards.
//! The perturbed field has no zero on an edge or a vertex, so a zero of `v` exactly on an
//! edge or a vertex is counted once, in the one triangle that holds the perturbed zero
//! (`c + J^-1 o` for the zero `c`: just below it for a rotation); its reported location is
//! the exact zero, on that triangle's boundary. The contribution of an edge is exactly antisymmetric in floating
//! point (`a x b` is rounded the same way both ways), so the winding numbers of the
//! triangles add up, like exact ones, to the winding number along the boundary of the
//! region: no zero is gained or lost between neighbours even when rounding decides a
//! near-degenerate case. Zeros that are not isolated (a triangle whose three vectors are
//! zero, or an edge whose two are) become no zero at all under the shift: not reported.
//!
//! # Accuracy
//!
//! The interpolant reproduces a linear field exactly (zero located to rounding, the
//! Jacobian exact); for a smooth field the location and the Jacobian are those of the
//! piecewise linear interpolant, errors `O(h^2)` and `O(h)` for a mesh size `h` (the tests
//! measure the cellular flow's centres within 5.4e-4 on a 25 x 13 grid of `[0, 2 pi] x
//! [0, pi]`, and exactly where they are grid vertices).

use thiserror::Error;

/// What kind of critical point (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Index +1 with complex eigenvalues of `J` (centre or focus).
    Vortex,
    /// Index +1 with real eigenvalues.
    Node,
    /// Index -1.
    Saddle,
}

/// Sense of rotation, the sign of the curl.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    CounterClockwise,
    Clockwise,
}

/// A zero of the piecewise linear field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalPoint {
    /// The triangle holding it.
    pub triangle: usize,
    /// Where the interpolant vanishes.
    pub location: [f64; 2],
    /// Poincare index, +1 or -1.
    pub index: i32,
    pub kind: Kind,
    /// `J[i][j] = dv_i/dx_j` in the triangle.
    pub jacobian: [[f64; 2]; 2],
    /// `J_21 - J_12`.
    pub curl: f64,
    /// From the sign of the curl; `None` for a zero curl.
    pub sense: Option<Sense>,
}

/// Invalid input.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum VortexError {
    #[error("{vectors} vectors for {points} points")]
    LengthMismatch { points: usize, vectors: usize },
    #[error("triangle {triangle} has vertex index {index} but there are {n} points")]
    BadIndex {
        triangle: usize,
        index: usize,
        n: usize,
    },
    #[error("triangle {0} has zero area")]
    Degenerate(usize),
    #[error("vertex {0} has a non-finite position or vector")]
    NonFinite(usize),
}

/// The zeros of the piecewise linear interpolant of `vectors` (module documentation), in
/// triangle order.
pub fn critical_points(
    points: &[[f64; 2]],
    triangles: &[[usize; 3]],
    vectors: &[[f64; 2]],
) -> Result<Vec<CriticalPoint>, VortexError> {
    if points.len() != vectors.len() {
        return Err(VortexError::LengthMismatch {
            points: points.len(),
            vectors: vectors.len(),
        });
    }
    let finite = |v: &[f64; 2]| v[0].is_finite() && v[1].is_finite();
    if let Some(i) = (0..points.len()).find(|&i| !finite(&points[i]) || !finite(&vectors[i])) {
        return Err(VortexError::NonFinite(i));
    }
    let mut out = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i >= points.len()) {
            return Err(VortexError::BadIndex {
                triangle: t,
                index,
                n: points.len(),
            });
        }
        let x = tri.map(|i| points[i]);
        let v = tri.map(|i| vectors[i]);
        let area = cross(sub(x[1], x[0]), sub(x[2], x[0]));
        if area == 0.0 {
            return Err(VortexError::Degenerate(t));
        }
        let w = winding(&v);
        if w == 0 {
            continue;
        }
        let index = if area > 0.0 { w } else { -w };
        out.push(classify(t, index, &x, &v));
    }
    Ok(out)
}

/// Vortices counted by sense: `(counter-clockwise, clockwise)`.
pub fn vortex_count(
    points: &[[f64; 2]],
    triangles: &[[usize; 3]],
    vectors: &[[f64; 2]],
) -> Result<(usize, usize), VortexError> {
    let cps = critical_points(points, triangles, vectors)?;
    let count = |s: Sense| {
        cps.iter()
            .filter(|c| c.kind == Kind::Vortex && c.sense == Some(s))
            .count()
    };
    Ok((count(Sense::CounterClockwise), count(Sense::Clockwise)))
}

/// Location, Jacobian and kind of the zero in a triangle of index `index`.
fn classify(triangle: usize, index: i32, x: &[[f64; 2]; 3], v: &[[f64; 2]; 3]) -> CriticalPoint {
    let (e1, e2) = (sub(x[1], x[0]), sub(x[2], x[0]));
    let (d1, d2) = (sub(v[1], v[0]), sub(v[2], v[0]));
    // J = [d1 d2] [e1 e2]^-1.
    let de = cross(e1, e2);
    let inv = [[e2[1] / de, -e2[0] / de], [-e1[1] / de, e1[0] / de]];
    let d = [d1, d2];
    let jacobian = [0, 1].map(|i| [0, 1].map(|j| d[0][i] * inv[0][j] + d[1][i] * inv[1][j]));
    // Barycentrics of the zero: [d1 d2] lambda = -v_0 (the centroid if singular, which
    // a nonzero winding number excludes up to rounding).
    let dv = cross(d1, d2);
    let (l1, l2) = if dv != 0.0 {
        (cross(d2, v[0]) / dv, cross(v[0], d1) / dv)
    } else {
        (1.0 / 3.0, 1.0 / 3.0)
    };
    let location = [0, 1].map(|k| x[0][k] + l1 * e1[k] + l2 * e2[k]);
    let [[a, b], [c, d]] = jacobian;
    let (tr, det) = (a + d, a * d - b * c);
    let kind = match index {
        i if i < 0 => Kind::Saddle,
        _ if tr * tr < 4.0 * det => Kind::Vortex,
        _ => Kind::Node,
    };
    let curl = c - b;
    let sense = if curl > 0.0 {
        Some(Sense::CounterClockwise)
    } else if curl < 0.0 {
        Some(Sense::Clockwise)
    } else {
        None
    };
    CriticalPoint {
        triangle,
        location,
        index,
        kind,
        jacobian,
        curl,
        sense,
    }
}

/// Winding number of the closed polygon `v_0 -> v_1 -> v_2 -> v_0` about the perturbed
/// origin `(e, e^2)`: -1, 0 or 1.
fn winding(v: &[[f64; 2]; 3]) -> i32 {
    (0..3).map(|k| crossing(v[k], v[(k + 1) % 3])).sum()
}

/// The crossing of the edge `a -> b` with the ray from the perturbed origin along `+x`:
/// +1 upwards with `o` on the left (`a x b > 0`), -1 downwards with `o` on the right
/// (`a x b < 0`), 0 otherwise (module documentation).
fn crossing(a: [f64; 2], b: [f64; 2]) -> i32 {
    let below = |p: [f64; 2]| p[1] <= 0.0;
    let ab = a[0] * b[1] - a[1] * b[0];
    match (below(a), below(b)) {
        (true, false) if ab > 0.0 => 1,
        (false, true) if ab < 0.0 => -1,
        _ => 0,
    }
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A grid of `nx` by `ny` cells over `[x0, x1] x [y0, y1]`, each cell cut along the
    /// diagonal from its lower-left to its upper-right corner, triangles counter-clockwise.
    fn grid(nx: usize, ny: usize, x: [f64; 2], y: [f64; 2]) -> (Vec<[f64; 2]>, Vec<[usize; 3]>) {
        let mut pts = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                pts.push([
                    x[0] + (x[1] - x[0]) * i as f64 / nx as f64,
                    y[0] + (y[1] - y[0]) * j as f64 / ny as f64,
                ]);
            }
        }
        let id = |i: usize, j: usize| j * (nx + 1) + i;
        let mut tris = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        (pts, tris)
    }

    fn field(pts: &[[f64; 2]], f: impl Fn(f64, f64) -> [f64; 2]) -> Vec<[f64; 2]> {
        pts.iter().map(|p| f(p[0], p[1])).collect()
    }

    /// Centres: a grid vertex, the middle of a horizontal, a vertical and a diagonal edge
    /// (all dyadic, so the vectors are exact), and a point inside a triangle.
    const CENTRES: [[f64; 2]; 5] = [
        [0.0, 0.0],
        [0.125, 0.0],
        [0.0, -0.375],
        [0.625, 0.625],
        [0.3, -0.41],
    ];

    /// The single critical point of a linear field on the 8 x 8 grid over [-1, 1]^2.
    fn single(f: impl Fn(f64, f64) -> [f64; 2], c: [f64; 2]) -> CriticalPoint {
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let v = field(&pts, f);
        let cps = critical_points(&pts, &tris, &v).unwrap();
        assert_eq!(cps.len(), 1, "centre {c:?}: {cps:?}");
        let cp = cps[0];
        let err = (cp.location[0] - c[0]).hypot(cp.location[1] - c[1]);
        assert!(err < 1e-15, "centre {c:?}: at {:?}", cp.location);
        cp
    }

    #[test]
    fn solid_rotation_is_one_counter_clockwise_vortex_wherever_its_centre_lies() {
        for c in CENTRES {
            let cp = single(|x, y| [-(y - c[1]), x - c[0]], c);
            assert_eq!((cp.index, cp.kind), (1, Kind::Vortex));
            assert_eq!(cp.sense, Some(Sense::CounterClockwise));
            assert!((cp.curl - 2.0).abs() < 1e-13, "{cp:?}");
            let j = cp.jacobian;
            assert!(j[0][0].abs() < 1e-13 && j[1][1].abs() < 1e-13);
            assert!((j[0][1] + 1.0).abs() < 1e-13 && (j[1][0] - 1.0).abs() < 1e-13);
        }
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let v = field(&pts, |x, y| [-y, x]);
        assert_eq!(vortex_count(&pts, &tris, &v).unwrap(), (1, 0));
    }

    #[test]
    fn reversed_rotation_is_one_clockwise_vortex() {
        for c in CENTRES {
            let cp = single(|x, y| [y - c[1], -(x - c[0])], c);
            assert_eq!((cp.index, cp.kind), (1, Kind::Vortex));
            assert_eq!(cp.sense, Some(Sense::Clockwise));
            assert!((cp.curl + 2.0).abs() < 1e-13);
        }
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let v = field(&pts, |x, y| [y, -x]);
        assert_eq!(vortex_count(&pts, &tris, &v).unwrap(), (0, 1));
    }

    /// Whether `p` lies strictly inside the triangle `t`.
    fn holds(pts: &[[f64; 2]], t: [usize; 3], p: [f64; 2]) -> bool {
        (0..3).all(|k| {
            let (a, b) = (pts[t[k]], pts[t[(k + 1) % 3]]);
            cross(sub(b, a), sub(p, a)) > 0.0
        })
    }

    #[test]
    fn a_zero_on_an_edge_or_vertex_goes_to_the_triangle_of_the_perturbed_zero() {
        // The rule: the zero of v - o, o = (e, e^2), i.e. c + J^-1 o for a linear field
        // v = J (x - c). Checked with e = 1e-7 for rotations, a saddle and a focus about the
        // vertex, edge and interior centres.
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let js: [[[f64; 2]; 2]; 4] = [
            [[0.0, -1.0], [1.0, 0.0]],
            [[0.0, 1.0], [-1.0, 0.0]],
            [[1.0, 0.0], [0.0, -1.0]],
            [[1.0, -1.0], [1.0, 1.0]],
        ];
        let e = 1e-7;
        for c in CENTRES {
            for j in js {
                let v = field(&pts, |x, y| {
                    let d = [x - c[0], y - c[1]];
                    [0, 1].map(|i| j[i][0] * d[0] + j[i][1] * d[1])
                });
                let cps = critical_points(&pts, &tris, &v).unwrap();
                assert_eq!(cps.len(), 1);
                let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                let o = [e, e * e];
                let p = [
                    c[0] + (j[1][1] * o[0] - j[0][1] * o[1]) / det,
                    c[1] + (-j[1][0] * o[0] + j[0][0] * o[1]) / det,
                ];
                assert!(
                    holds(&pts, tris[cps[0].triangle], p),
                    "centre {c:?}, J {j:?}: triangle {} does not hold {p:?}",
                    cps[0].triangle
                );
            }
        }
    }

    #[test]
    fn saddle_node_and_focus_are_classified() {
        for c in CENTRES {
            let cp = single(|x, y| [x - c[0], -(y - c[1])], c);
            assert_eq!((cp.index, cp.kind), (-1, Kind::Saddle), "{c:?}");
            // Nodes (source, sink, and an improper one with unequal eigenvalues).
            for (sx, sy) in [(1.0, 1.0), (-1.0, -1.0), (2.0, 0.5)] {
                let cp = single(|x, y| [sx * (x - c[0]), sy * (y - c[1])], c);
                assert_eq!((cp.index, cp.kind, cp.sense), (1, Kind::Node, None));
            }
            // A focus (eigenvalues 1 +- i) is a vortex, turning counter-clockwise.
            let cp = single(|x, y| [(x - c[0]) - (y - c[1]), (x - c[0]) + (y - c[1])], c);
            assert_eq!((cp.index, cp.kind), (1, Kind::Vortex));
            assert_eq!(cp.sense, Some(Sense::CounterClockwise));
        }
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        for f in [|x: f64, y: f64| [x, -y], |x: f64, y: f64| [x, y]] {
            assert_eq!(vortex_count(&pts, &tris, &field(&pts, f)).unwrap(), (0, 0));
        }
    }

    #[test]
    fn a_uniform_field_has_no_critical_point() {
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        for u in [[1.0, 0.5], [0.0, -2.0], [3.0, 0.0]] {
            let v = vec![u; pts.len()];
            assert!(critical_points(&pts, &tris, &v).unwrap().is_empty());
        }
    }

    #[test]
    fn zeros_on_grid_vertices_are_counted_once() {
        // v = (p(x), p(y)), p(s) = s (s - 1/2)(s + 1/2): on the grid of step 1/4 the
        // interpolant vanishes exactly at the nine vertices with x, y in {-1/2, 0, 1/2}
        // (p'(0) = -1/4 < 0, p'(+-1/2) = 1/2 > 0): nodes where both slopes have the same
        // sign (the centre and the four corners), saddles elsewhere. Each is reported
        // exactly once, and the indices add up to the boundary's winding number, 1.
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let p = |s: f64| s * (s - 0.5) * (s + 0.5);
        let v = field(&pts, |x, y| [p(x), p(y)]);
        let cps = critical_points(&pts, &tris, &v).unwrap();
        assert_eq!(cps.len(), 9, "{cps:?}");
        let mut seen = Vec::new();
        for cp in &cps {
            let [x, y] = cp.location;
            let expected = if (x == 0.0) == (y == 0.0) {
                (1, Kind::Node)
            } else {
                (-1, Kind::Saddle)
            };
            assert_eq!((cp.index, cp.kind), expected, "{cp:?}");
            assert!([-0.5, 0.0, 0.5].contains(&x) && [-0.5, 0.0, 0.5].contains(&y));
            seen.push((x.to_bits(), y.to_bits()));
        }
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), 9, "a vertex counted twice");
        assert_eq!(cps.iter().map(|c| c.index).sum::<i32>(), 1);
    }

    #[test]
    fn cellular_flow_has_one_vortex_of_each_sense() {
        // psi = sin x sin y on [0, 2 pi] x [0, pi], v = (dpsi/dy, -dpsi/dx): a maximum of
        // psi at (pi/2, pi/2) (counter-clockwise) and a minimum at (3 pi/2, pi/2)
        // (clockwise). On the 24 x 12 grid both centres are vertices (with vectors of
        // rounding size, ~1e-16); on the 25 x 13 grid they lie inside triangles. Measured
        // location error: 0 (24 x 12), 5.4e-4 (25 x 13, from the curvature of the field).
        for (nx, ny, tol) in [(24, 12, 1e-15), (25, 13, 1e-3)] {
            let (pts, tris) = grid(nx, ny, [0.0, 2.0 * PI], [0.0, PI]);
            let v = field(&pts, |x, y| [x.sin() * y.cos(), -x.cos() * y.sin()]);
            assert_eq!(
                vortex_count(&pts, &tris, &v).unwrap(),
                (1, 1),
                "{nx} x {ny}"
            );
            let cps = critical_points(&pts, &tris, &v).unwrap();
            for cp in cps.iter().filter(|c| c.kind == Kind::Vortex) {
                let cx = match cp.sense {
                    Some(Sense::CounterClockwise) => 0.5 * PI,
                    _ => 1.5 * PI,
                };
                let err = (cp.location[0] - cx).hypot(cp.location[1] - 0.5 * PI);
                assert!(err < tol, "{nx} x {ny}: {cp:?} error {err}");
            }
            // Whatever else is found are the stagnation points on the boundary (saddles
            // of the flow, where the vectors are zero or of rounding size).
            for cp in cps.iter().filter(|c| c.kind != Kind::Vortex) {
                let [x, y] = cp.location;
                let on_boundary = y.abs() < 1e-9
                    || (y - PI).abs() < 1e-9
                    || x.abs() < 1e-9
                    || (x - 2.0 * PI).abs() < 1e-9;
                assert!(
                    on_boundary && cp.kind == Kind::Saddle,
                    "{nx} x {ny}: {cp:?}"
                );
            }
        }
    }

    #[test]
    fn triangle_orientation_does_not_matter() {
        // The triangles listed clockwise: the same zeros, indices, kinds and Jacobians (the
        // location only to rounding: the barycentric solve takes the vertices in another
        // order).
        let (pts, tris) = grid(8, 8, [-1.0, 1.0], [-1.0, 1.0]);
        let flipped: Vec<[usize; 3]> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let fields: [fn(f64, f64) -> [f64; 2]; 3] =
            [|x, y| [-y, x], |x, y| [x, -y], |x, y| [y - x, -x]];
        for c in CENTRES {
            for f in fields {
                let v = field(&pts, |x, y| f(x - c[0], y - c[1]));
                let a = critical_points(&pts, &tris, &v).unwrap();
                let b = critical_points(&pts, &flipped, &v).unwrap();
                assert_eq!(a.len(), 1);
                assert_eq!(b.len(), 1);
                let (a, b) = (a[0], b[0]);
                assert_eq!(
                    (a.triangle, a.index, a.kind, a.sense),
                    (b.triangle, b.index, b.kind, b.sense)
                );
                for k in 0..2 {
                    assert!((a.location[k] - b.location[k]).abs() < 1e-15);
                    for l in 0..2 {
                        assert!((a.jacobian[k][l] - b.jacobian[k][l]).abs() < 1e-13);
                    }
                }
            }
        }
    }

    #[test]
    fn bad_input_gives_named_errors() {
        let (pts, tris) = grid(2, 2, [0.0, 1.0], [0.0, 1.0]);
        let v = vec![[1.0, 0.0]; pts.len()];
        assert_eq!(
            critical_points(&pts, &tris, &v[1..]),
            Err(VortexError::LengthMismatch {
                points: 9,
                vectors: 8
            })
        );
        assert_eq!(
            critical_points(&pts, &[[0, 1, 9]], &v),
            Err(VortexError::BadIndex {
                triangle: 0,
                index: 9,
                n: 9
            })
        );
        assert_eq!(
            critical_points(&pts, &[[0, 1, 2]], &v),
            Err(VortexError::Degenerate(0))
        );
        let mut bad = v.clone();
        bad[4][1] = f64::NAN;
        assert_eq!(
            critical_points(&pts, &tris, &bad),
            Err(VortexError::NonFinite(4))
        );
    }
}
