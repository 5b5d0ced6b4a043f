//! The concavity of a closed surface and the vortices of a surface velocity field inside
//! it, projected on the plane perpendicular to the concavity (the paper's figure 25 and
//! its claim L624: "two counter-rotating vortices in the concavity").
//!
//! # Discrete mean curvature
//!
//! On a closed triangulation, outward oriented (counter-clockwise from outside), with unit
//! outward vertex normals `n_i`, the cotangent Laplacian of the position is
//!
//! ```text
//! (L x)_i = 1/(2 A_i) sum_{j in ring(i)} (cot a_ij + cot b_ij) (x_j - x_i)
//! ```
//!
//! (`a_ij`, `b_ij` the angles opposite the edge `ij` in its two triangles; `A_i` the mixed
//! Voronoi area of Meyer et al. 2003: the Voronoi part of each non-obtuse incident
//! triangle, `(|x_i - x_j|^2 cot(angle at k) + |x_i - x_k|^2 cot(angle at j))/8`, half of
//! an incident triangle obtuse at `i`, a quarter of one obtuse elsewhere; the `A_i` sum to
//! the surface area). Since `L x = -2 H n` on a smooth surface (Laplace-Beltrami of the
//! position), the mean curvature is
//!
//! ```text
//! H_i = -(L x)_i . n_i / 2,
//! ```
//!
//! signed **positive where the surface is convex** seen from outside (`H = 1/r` on a sphere
//! of radius `r`; note that [`crate::sample`] and the surface evaluation use the opposite
//! sign). Tests: a sphere, and the exact limit-surface curvature of the discocyte.
//!
//! # Concavity
//!
//! The concave regions are the connected components (through the triangulation's edges)
//! of the vertices with `H_i < -h0`, `h0 >= 0` the threshold (in 1/length; with lengths in
//! `R`, [`DEFAULT_THRESHOLD`] = 0.1: concave with a mean radius of curvature below 10 R,
//! above the discretisation error of `H` where a level-5 sampled surface is concave: at
//! most 4.5e-2 on the discocyte, median 1.4e-3, tests; the pipeline also reports the
//! counts at `h0 = 0` and `0.2`).
//! A region has the area `sum A_i`, the centre `sum A_i x_i / sum A_i` and the **axis**
//! `a = sum A_i n_i / |sum A_i n_i|` (area-weighted mean outward normal: it points out of
//! the concavity, towards an observer looking into it). The **concavity** is the region of
//! largest area.
//!
//! # Projected field and its vortices
//!
//! The plane perpendicular to `a` through the centre `c` has the basis `(e1, e2)`: `e1` the
//! coordinate axis least aligned with `a` made normal to it (Gram-Schmidt), `e2 = a x e1`,
//! so that `(e1, e2, a)` is right-handed and counter-clockwise in `(e1, e2)` is
//! counter-clockwise **seen from outside** the concavity. A vertex projects to
//! `((x - c) . e1, (x - c) . e2)`, a field vector `v` to `(v . e1, v . e2)` (the component
//! along `a` dropped). The region's triangles (all three vertices in the region) are
//! projected likewise; one whose projection has zero area is left out (it holds no
//! isolated zero); one projected clockwise is seen from behind (the region folds over
//! itself in the projection) and is counted as `folded`. The critical points and vortices
//! of the projected piecewise linear field are those of [`super::vortices`] (a vortex: an
//! index +1 zero with complex eigenvalues; its sense: the sign of the curl).

use super::vortices::{critical_points, CriticalPoint, Kind, Sense, VortexError};
use crate::mesh::Point;

/// The curvature threshold `h0` (1/R) of the concave regions (module documentation).
pub const DEFAULT_THRESHOLD: f64 = 0.1;

/// A connected region of `H < -h0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Its vertices, ascending.
    pub vertices: Vec<usize>,
    /// The triangles with all three vertices in it (indices into the input triangles).
    pub triangles: Vec<usize>,
    /// `sum A_i`.
    pub area: f64,
    /// `sum A_i x_i / sum A_i`.
    pub centre: Point,
    /// `sum A_i n_i / |sum A_i n_i|`, out of the concavity.
    pub axis: Point,
    /// The most negative `H` in it.
    pub min_curvature: f64,
}

/// The field inside the concavity, projected (module documentation).
#[derive(Clone, Debug)]
pub struct ConcavityFlow {
    pub region: Region,
    /// The plane's basis `(e1, e2)`; `e1 x e2 = axis`.
    pub basis: [Point; 2],
    /// The region's vertices projected (in the order of `region.vertices`).
    pub points: Vec<[f64; 2]>,
    /// The projected field at them.
    pub vectors: Vec<[f64; 2]>,
    /// The projected triangles kept (indices into `points`).
    pub triangles: Vec<[usize; 3]>,
    /// How many of them are seen from behind.
    pub folded: usize,
    /// Critical points of the projected field ([`critical_points`]).
    pub critical: Vec<CriticalPoint>,
}

impl ConcavityFlow {
    /// Vortices counted by sense, seen from outside: `(counter-clockwise, clockwise)`.
    pub fn vortex_count(&self) -> (usize, usize) {
        let count = |s: Sense| {
            self.critical
                .iter()
                .filter(|c| c.kind == Kind::Vortex && c.sense == Some(s))
                .count()
        };
        (count(Sense::CounterClockwise), count(Sense::Clockwise))
    }
}

/// Invalid input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConcavityError {
    #[error("{what}: {got} values for {points} points")]
    LengthMismatch {
        what: &'static str,
        points: usize,
        got: usize,
    },
    #[error("triangle {triangle} has vertex index {index} but there are {n} points")]
    BadIndex {
        triangle: usize,
        index: usize,
        n: usize,
    },
    #[error("vertex {0} has zero mixed area (isolated or in degenerate triangles only)")]
    ZeroArea(usize),
    #[error("threshold {0} (allowed: finite, >= 0)")]
    Threshold(f64),
    #[error(transparent)]
    Vortex(#[from] VortexError),
}

fn check(
    points: &[Point],
    triangles: &[[usize; 3]],
    other: &[(&'static str, usize)],
) -> Result<(), ConcavityError> {
    for &(what, got) in other {
        if got != points.len() {
            return Err(ConcavityError::LengthMismatch {
                what,
                points: points.len(),
                got,
            });
        }
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i >= points.len()) {
            return Err(ConcavityError::BadIndex {
                triangle: t,
                index,
                n: points.len(),
            });
        }
    }
    Ok(())
}

/// Cotangent of the angle at `o` between `a - o` and `b - o`.
fn cot(o: &Point, a: &Point, b: &Point) -> f64 {
    let (u, v) = (a - o, b - o);
    u.dot(&v) / u.cross(&v).norm()
}

/// The mixed Voronoi areas `A_i` (module documentation).
pub fn mixed_areas(points: &[Point], triangles: &[[usize; 3]]) -> Vec<f64> {
    let mut area = vec![0.0; points.len()];
    for tri in triangles {
        let x = tri.map(|i| points[i]);
        let full = 0.5 * (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
        if full == 0.0 {
            continue;
        }
        let angle_dot = |k: usize| (x[(k + 1) % 3] - x[k]).dot(&(x[(k + 2) % 3] - x[k]));
        let obtuse = (0..3).find(|&k| angle_dot(k) < 0.0);
        for k in 0..3 {
            let (j, l) = ((k + 1) % 3, (k + 2) % 3);
            area[tri[k]] += match obtuse {
                None => {
                    0.125
                        * ((x[k] - x[j]).norm_squared() * cot(&x[l], &x[k], &x[j])
                            + (x[k] - x[l]).norm_squared() * cot(&x[j], &x[k], &x[l]))
                }
                Some(o) if o == k => 0.5 * full,
                Some(_) => 0.25 * full,
            };
        }
    }
    area
}

/// The discrete mean curvature `H_i = -(L x)_i . n_i / 2`, positive where convex
/// (module documentation).
pub fn mean_curvature(
    points: &[Point],
    triangles: &[[usize; 3]],
    normals: &[Point],
) -> Result<Vec<f64>, ConcavityError> {
    check(points, triangles, &[("normals", normals.len())])?;
    let area = mixed_areas(points, triangles);
    let mut lap = vec![Point::zeros(); points.len()];
    for tri in triangles {
        let x = tri.map(|i| points[i]);
        if (x[1] - x[0]).cross(&(x[2] - x[0])).norm() == 0.0 {
            continue;
        }
        for k in 0..3 {
            // The edge (j, l) opposite the vertex k, weighted by cot(angle at k).
            let (j, l) = ((k + 1) % 3, (k + 2) % 3);
            let w = cot(&x[k], &x[j], &x[l]);
            lap[tri[j]] += w * (x[l] - x[j]);
            lap[tri[l]] += w * (x[j] - x[l]);
        }
    }
    (0..points.len())
        .map(|i| {
            if area[i] > 0.0 {
                Ok(-lap[i].dot(&normals[i]) / (4.0 * area[i]))
            } else {
                Err(ConcavityError::ZeroArea(i))
            }
        })
        .collect()
}

/// The concave regions `H < -threshold` (module documentation), largest area first.
pub fn concave_regions(
    points: &[Point],
    triangles: &[[usize; 3]],
    normals: &[Point],
    threshold: f64,
) -> Result<Vec<Region>, ConcavityError> {
    if !(threshold.is_finite() && threshold >= 0.0) {
        return Err(ConcavityError::Threshold(threshold));
    }
    let h = mean_curvature(points, triangles, normals)?;
    let area = mixed_areas(points, triangles);
    let inside: Vec<bool> = h.iter().map(|&v| v < -threshold).collect();
    // Union-find over the edges joining two concave vertices.
    let mut parent: Vec<usize> = (0..points.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for tri in triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if inside[a] && inside[b] {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut by_root: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in (0..points.len()).filter(|&i| inside[i]) {
        let r = root(&mut parent, i);
        by_root.entry(r).or_default().push(i);
    }
    let mut regions: Vec<Region> = by_root
        .into_values()
        .map(|vertices| {
            let a: f64 = vertices.iter().map(|&i| area[i]).sum();
            let centre = vertices.iter().map(|&i| area[i] * points[i]).sum::<Point>() / a;
            let n = vertices
                .iter()
                .map(|&i| area[i] * normals[i])
                .sum::<Point>();
            let min_curvature = vertices.iter().map(|&i| h[i]).fold(f64::INFINITY, f64::min);
            Region {
                vertices,
                triangles: Vec::new(),
                area: a,
                centre,
                axis: n / n.norm(),
                min_curvature,
            }
        })
        .collect();
    regions.sort_by(|a, b| b.area.total_cmp(&a.area));
    let mut which = vec![usize::MAX; points.len()];
    for (r, reg) in regions.iter().enumerate() {
        for &i in &reg.vertices {
            which[i] = r;
        }
    }
    for (t, tri) in triangles.iter().enumerate() {
        let r = which[tri[0]];
        if r != usize::MAX && which[tri[1]] == r && which[tri[2]] == r {
            regions[r].triangles.push(t);
        }
    }
    Ok(regions)
}

/// The basis `(e1, e2)` of the plane perpendicular to the unit `axis`, `e1 x e2 = axis`.
pub fn plane_basis(axis: &Point) -> [Point; 2] {
    let k = (0..3)
        .min_by(|&i, &j| axis[i].abs().total_cmp(&axis[j].abs()))
        .expect("three components");
    let mut e = Point::zeros();
    e[k] = 1.0;
    let e1 = (e - axis * axis.dot(&e)).normalize();
    [e1, axis.cross(&e1)]
}

/// `region`'s vertices and the field `field` (at every point) projected on the plane
/// perpendicular to its axis, with the critical points of the projected field (module
/// documentation).
pub fn project_region(
    region: &Region,
    points: &[Point],
    triangles: &[[usize; 3]],
    field: &[Point],
) -> Result<ConcavityFlow, ConcavityError> {
    check(points, triangles, &[("field", field.len())])?;
    let basis = plane_basis(&region.axis);
    let mut local = vec![usize::MAX; points.len()];
    for (k, &i) in region.vertices.iter().enumerate() {
        local[i] = k;
    }
    let proj = |v: &Point| [v.dot(&basis[0]), v.dot(&basis[1])];
    let pts: Vec<[f64; 2]> = region
        .vertices
        .iter()
        .map(|&i| proj(&(points[i] - region.centre)))
        .collect();
    let vectors: Vec<[f64; 2]> = region.vertices.iter().map(|&i| proj(&field[i])).collect();
    let mut tris = Vec::new();
    let mut folded = 0;
    for &t in &region.triangles {
        let tri = triangles[t].map(|i| local[i]);
        let [a, b, c] = tri.map(|i| pts[i]);
        let twice = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if twice == 0.0 {
            continue;
        }
        if twice < 0.0 {
            folded += 1;
        }
        tris.push(tri);
    }
    let critical = critical_points(&pts, &tris, &vectors)?;
    Ok(ConcavityFlow {
        region: region.clone(),
        basis,
        points: pts,
        vectors,
        triangles: tris,
        folded,
        critical,
    })
}

/// The concavity (the largest region of `H < -threshold`) and the projected field in it;
/// `None` when the surface has no concave vertex.
pub fn concavity_flow(
    points: &[Point],
    triangles: &[[usize; 3]],
    normals: &[Point],
    field: &[Point],
    threshold: f64,
) -> Result<Option<ConcavityFlow>, ConcavityError> {
    let regions = concave_regions(points, triangles, normals, threshold)?;
    match regions.first() {
        Some(r) => project_region(r, points, triangles, field).map(Some),
        None => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ControlMesh;
    use crate::sample::sample;
    use crate::shapes::{Axis, ShapeKind, ShapeSpec};

    /// The subdivided icosahedron with its vertices moved onto the unit sphere.
    fn sphere(level: usize) -> (Vec<Point>, Vec<[usize; 3]>) {
        let (mesh, pts) = ControlMesh::icosahedral(level);
        let pts = pts.into_iter().map(|p| p.normalize()).collect();
        (pts, mesh.triangles().to_vec())
    }

    #[test]
    fn mean_curvature_of_an_inscribed_sphere_is_exact() {
        // Vertices on the unit sphere, exact normals: the cotangent formula with mixed
        // areas gives H = 1 to rounding (measured max |H - 1| from 4.7e-15 at level 2 to
        // 4.2e-13 at level 5: the edges' circumcentres lie on the sphere's radii), and the
        // mixed areas sum to the triangulation's area.
        for level in 2..=5 {
            let (pts, tris) = sphere(level);
            let h = mean_curvature(&pts, &tris, &pts).unwrap();
            let err = h.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
            let total: f64 = mixed_areas(&pts, &tris).iter().sum();
            let flat: f64 = tris
                .iter()
                .map(|t| {
                    0.5 * (pts[t[1]] - pts[t[0]])
                        .cross(&(pts[t[2]] - pts[t[0]]))
                        .norm()
                })
                .sum();
            println!("level {level}: max |H - 1| = {err:.3e}");
            assert!(err < 1e-11, "level {level}: {err}");
            assert!(
                (total - flat).abs() < 1e-12 * flat,
                "areas sum {total} {flat}"
            );
        }
    }

    #[test]
    fn mean_curvature_of_a_spheroid_converges_in_the_median_only() {
        // The sphere's vertices mapped to the oblate spheroid x^2 + y^2 + (z/c)^2 = 1,
        // c = 1/2: outward normal (x, y, z/c^2)/g and
        // H = (2 + c^2 - |x|^2) / (2 c^2 g^3), g = sqrt(x^2 + y^2 + z^2/c^4)
        // (c = 0.5 at the poles, (1 + c^2)/(2 c^2) = 2.5 at the equator). Measured, levels
        // 2 to 5: median error 1.6e-2, 4.0e-3, 1.1e-3, 2.6e-4 (second order), max error
        // 0.17, 0.12, 0.14, 0.15: no convergence in the max norm on this mesh, whose
        // vertices are not those of a smooth parametrisation (the known pointwise
        // inconsistency of the cotangent Laplacian on irregular meshes). On the sampled
        // subdivision surfaces of the pipeline the max error does converge (first order,
        // the discocyte test).
        let c = 0.5;
        let mut med = Vec::new();
        for level in 2..=5 {
            let (sph, tris) = sphere(level);
            let pts: Vec<Point> = sph.iter().map(|p| Point::new(p.x, p.y, c * p.z)).collect();
            let g = |p: &Point| (p.x * p.x + p.y * p.y + p.z * p.z / c.powi(4)).sqrt();
            let normals: Vec<Point> = pts
                .iter()
                .map(|p| Point::new(p.x, p.y, p.z / (c * c)) / g(p))
                .collect();
            let exact = |p: &Point| (2.0 + c * c - p.norm_squared()) / (2.0 * c * c * g(p).powi(3));
            let h = mean_curvature(&pts, &tris, &normals).unwrap();
            let mut e: Vec<f64> = h
                .iter()
                .zip(&pts)
                .map(|(v, p)| (v - exact(p)).abs())
                .collect();
            e.sort_by(f64::total_cmp);
            let (max, median) = (e[e.len() - 1], e[e.len() / 2]);
            println!("spheroid level {level}: max error {max:.3e}, median {median:.3e}");
            assert!(max < 0.2, "level {level}: {max}");
            med.push(median);
        }
        let rates: Vec<f64> = med.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("median rates: {rates:?}");
        assert!(rates.iter().all(|&r| r > 1.8), "{med:?} {rates:?}");
    }

    #[test]
    fn a_sphere_has_no_concavity() {
        let (pts, tris) = sphere(4);
        let field: Vec<Point> = pts.iter().map(|p| Point::new(-p.y, p.x, 0.0)).collect();
        for h0 in [0.0, DEFAULT_THRESHOLD] {
            assert!(concave_regions(&pts, &tris, &pts, h0).unwrap().is_empty());
            assert!(concavity_flow(&pts, &tris, &pts, &field, h0)
                .unwrap()
                .is_none());
        }
    }

    /// The Evans-Fung discocyte (axis y) at level 2, sampled `refine` times.
    fn discocyte_at(refine: usize) -> crate::sample::SampledSurface {
        let shape = ShapeSpec {
            kind: ShapeKind::Biconcave,
            axis: Axis::Y,
            level: 2,
        }
        .build()
        .unwrap();
        sample(&shape.surface, &shape.control, refine)
    }

    /// The discocyte sampled at level 5, as in the pipeline.
    fn discocyte() -> crate::sample::SampledSurface {
        discocyte_at(3)
    }

    /// The errors of the discrete `H` against the exact limit-surface curvature of the
    /// discocyte (sign flipped: `sample` gives `H < 0` on a sphere) sampled `refine` times
    /// from level 2: (max, median, max over the vertices where the limit `H < 0`).
    fn discocyte_errors(refine: usize) -> (f64, f64, f64) {
        let s = discocyte_at(refine);
        let h = mean_curvature(&s.points, &s.triangles, &s.normals).unwrap();
        let mut e: Vec<f64> = h
            .iter()
            .zip(&s.mean_curvature)
            .map(|(a, b)| (a + b).abs())
            .collect();
        let concave = e
            .iter()
            .zip(&s.mean_curvature)
            .filter(|(_, &b)| -b < 0.0)
            .map(|(x, _)| *x)
            .fold(0.0, f64::max);
        e.sort_by(f64::total_cmp);
        (e[e.len() - 1], e[e.len() / 2], concave)
    }

    #[test]
    fn discrete_curvature_converges_to_the_limit_surfaces() {
        // Measured (refine 2, 3, 4 from level 2; 3 is the pipeline's level 5): max error
        // 0.137, 0.073, 0.037 (first order: at the rim's valence-5 vertices, where the
        // cotangent Laplacian is known to be only first order), median 6.4e-3, 1.4e-3,
        // 2.7e-4 (second order), against H in [-1.5, 1.9].
        let errs: Vec<(f64, f64, f64)> = (2..=4).map(discocyte_errors).collect();
        for (k, e) in errs.iter().enumerate() {
            println!(
                "refine {}: max {:.3e}, median {:.3e}, max where concave {:.3e}",
                k + 2,
                e.0,
                e.1,
                e.2
            );
        }
        for w in errs.windows(2) {
            let rate = |a: f64, b: f64| (a / b).log2();
            assert!(rate(w[0].0, w[1].0) > 0.8, "{errs:?}");
            assert!(rate(w[0].1, w[1].1) > 1.8, "{errs:?}");
        }
        let level5 = errs[1];
        assert!(level5.1 < 2e-3 && level5.0 < 0.1, "{level5:?}");
        // Where the surface is concave the error is well below the threshold h0 = 0.1.
        assert!(level5.2 < 0.5 * DEFAULT_THRESHOLD, "{level5:?}");
    }

    #[test]
    fn the_discocytes_two_dimples_are_found_on_its_axis() {
        let s = discocyte();
        let regions =
            concave_regions(&s.points, &s.triangles, &s.normals, DEFAULT_THRESHOLD).unwrap();
        assert_eq!(
            regions.len(),
            2,
            "{:?}",
            regions.iter().map(|r| r.area).collect::<Vec<_>>()
        );
        let (a, b) = (&regions[0], &regions[1]);
        assert!(
            (a.area - b.area).abs() < 1e-2 * a.area,
            "{} {}",
            a.area,
            b.area
        );
        for r in [a, b] {
            // Centred on the y axis, the axis along +-y pointing away from the centre.
            assert!(
                r.centre.x.abs() < 1e-3 && r.centre.z.abs() < 1e-3,
                "{:?}",
                r.centre
            );
            assert!(r.axis.y.abs() > 1.0 - 1e-6, "{:?}", r.axis);
            assert!(r.axis.y * r.centre.y > 0.0);
            println!(
                "dimple: area {:.4}, centre {:?}, {} vertices, min H {:.3}",
                r.area,
                r.centre.as_slice(),
                r.vertices.len(),
                r.min_curvature
            );
        }
        assert!(a.centre.y * b.centre.y < 0.0);
    }

    /// The discocyte's first dimple and a field built from in-plane coordinates
    /// `f(u, w) -> (v_u, v_w)` in its plane basis, plus a normal part along the axis
    /// (which the projection must drop).
    fn dimple_flow(f: impl Fn(f64, f64) -> [f64; 2]) -> ConcavityFlow {
        let s = discocyte();
        let regions =
            concave_regions(&s.points, &s.triangles, &s.normals, DEFAULT_THRESHOLD).unwrap();
        let r = &regions[0];
        let [e1, e2] = plane_basis(&r.axis);
        let field: Vec<Point> = s
            .points
            .iter()
            .map(|p| {
                let d = p - r.centre;
                let [a, b] = f(d.dot(&e1), d.dot(&e2));
                a * e1 + b * e2 + 0.7 * d.norm() * r.axis
            })
            .collect();
        project_region(r, &s.points, &s.triangles, &field).unwrap()
    }

    #[test]
    fn a_rotation_about_the_axis_is_one_vortex_of_its_sense() {
        // omega a x (x - c): counter-clockwise seen from outside for omega > 0.
        let ccw = dimple_flow(|u, w| [-w, u]);
        assert_eq!(ccw.vortex_count(), (1, 0), "{:?}", ccw.critical);
        assert_eq!(ccw.folded, 0);
        let cw = dimple_flow(|u, w| [2.0 * w, -2.0 * u]);
        assert_eq!(cw.vortex_count(), (0, 1), "{:?}", cw.critical);
        // The vortex sits at the dimple's centre (the projection's origin).
        for f in [&ccw, &cw] {
            let v = f.critical.iter().find(|c| c.kind == Kind::Vortex).unwrap();
            assert!(v.location[0].hypot(v.location[1]) < 1e-9, "{v:?}");
        }
    }

    #[test]
    fn two_counter_rotating_cells_are_two_vortices_of_opposite_senses() {
        // psi = u exp(-(u^2 + w^2)/s^2), v = (dpsi/dw, -dpsi/du): a maximum of psi at
        // u = s/sqrt 2 (turning counter-clockwise) and a minimum at -s/sqrt 2 (clockwise),
        // both inside the dimple for s = 0.4 R.
        let s2 = 0.16;
        let flow = dimple_flow(|u, w| {
            let g = (-(u * u + w * w) / s2).exp();
            [-2.0 * u * w / s2 * g, -(1.0 - 2.0 * u * u / s2) * g]
        });
        assert_eq!(flow.vortex_count(), (1, 1), "{:?}", flow.critical);
        let x0 = (s2 / 2.0).sqrt();
        for v in flow.critical.iter().filter(|c| c.kind == Kind::Vortex) {
            let u = match v.sense {
                Some(Sense::CounterClockwise) => x0,
                _ => -x0,
            };
            let err = (v.location[0] - u).hypot(v.location[1]);
            assert!(err < 2e-2, "{v:?}: error {err}");
        }
    }

    #[test]
    fn a_source_has_no_vortex() {
        let flow = dimple_flow(|u, w| [u, w]);
        assert_eq!(flow.vortex_count(), (0, 0));
        assert!(flow.critical.iter().any(|c| c.kind == Kind::Node));
        let uniform = dimple_flow(|_, _| [1.0, 0.3]);
        assert_eq!(uniform.vortex_count(), (0, 0));
    }

    #[test]
    fn bad_input_gives_named_errors() {
        let (pts, tris) = sphere(1);
        assert!(matches!(
            mean_curvature(&pts, &tris, &pts[1..]),
            Err(ConcavityError::LengthMismatch { .. })
        ));
        assert_eq!(
            concave_regions(&pts, &tris, &pts, -1.0),
            Err(ConcavityError::Threshold(-1.0))
        );
        assert!(matches!(
            mean_curvature(&pts, &[[0, 1, 99]], &pts),
            Err(ConcavityError::BadIndex { index: 99, .. })
        ));
    }
}
