//! Plane sections of a triangulated surface: the closed polylines where the surface meets
//! a plane, with point fields interpolated along them (the contours of the paper's
//! figures 2-4, 10, 11, 13, 14, 17, 24, and the sliding velocity along them, figure 5).
//!
//! # Method
//!
//! With the plane `n . (x - o) = 0` (`n` a unit normal) and the signed distances `d_i = n .
//! (x_i - o)` of the vertices, a vertex is *above* when `d_i >= 0`. An edge `(i, j)` with
//! one end above and one below is crossed at `x = x_i + t (x_j - x_i)`, `t = d_i / (d_i -
//! d_j)` in `[0, 1)`, where the fields are interpolated with the same `t` (linearly, like
//! the surface between its vertices). A triangle with its vertices on both sides has
//! exactly two crossed edges and contributes the segment between their crossings; on a
//! closed surface every crossed edge belongs to two triangles, so the segments chain into
//! closed loops. Vertices on the plane are counted above, which keeps the construction
//! topologically consistent (a loop may pass through a vertex: it is one point of the loop).
//!
//! The surface given is a sampled limit surface ([`crate::sample::sample`]), whose vertices
//! lie on the limit surface; the polyline's vertices lie on the flat triangles, i.e. within
//! the chordal error `O(h^2)` of the limit surface (measured in the tests: order 2 on a
//! sphere and a spheroid, relative
//! error 3.3e-3 at 642 vertices, 2.1e-4 at 10242).
//!
//! # Orientation
//!
//! Each loop is ordered counter-clockwise about `n` (positive signed area
//! `(1/2) sum (x_k - c) x (x_{k+1} - c) . n`), so that its tangent `t_k = (x_{k+1} -
//! x_{k-1}) / |...|` has a definite sense: with the in-plane axes `(e_u, e_v)`, `e_u x e_v =
//! n`, the loop turns from `+e_u` towards `+e_v`.

use std::collections::HashMap;

use crate::mesh::Point;

/// The plane `normal . (x - origin) = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub origin: Point,
    /// Unit normal.
    pub normal: Point,
}

impl Plane {
    /// The plane through `origin` normal to the coordinate axis `axis` (0, 1, 2 for x, y, z).
    pub fn coordinate(origin: Point, axis: usize) -> Self {
        let mut normal = Point::zeros();
        normal[axis] = 1.0;
        Self { origin, normal }
    }
}

/// One closed polyline of a section, its vertices counter-clockwise about the plane normal,
/// and the fields at them (the last vertex connects to the first; no vertex is repeated:
/// where the loop passes through a mesh vertex on the plane, that vertex is one point).
#[derive(Clone, Debug, PartialEq)]
pub struct SectionLoop {
    pub points: Vec<Point>,
    /// `fields[f][k]`: field `f` at vertex `k`.
    pub fields: Vec<Vec<Point>>,
}

impl SectionLoop {
    /// Unit tangent at vertex `k` (central difference along the loop; zero where the two
    /// neighbours coincide).
    pub fn tangent(&self, k: usize) -> Point {
        let n = self.points.len();
        let d = self.points[(k + 1) % n] - self.points[(k + n - 1) % n];
        let l = d.norm();
        if l > 0.0 {
            d / l
        } else {
            Point::zeros()
        }
    }

    /// Length of the closed polyline.
    pub fn length(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|k| (self.points[(k + 1) % n] - self.points[k]).norm())
            .sum()
    }

    /// Signed area about `normal` (positive for the counter-clockwise loops returned).
    pub fn signed_area(&self, normal: &Point) -> f64 {
        signed_area(&self.points, normal)
    }
}

/// Why a section could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SectionError {
    #[error("plane normal {0:?} is not a finite nonzero vector")]
    BadNormal([f64; 3]),
    #[error("triangle {triangle} has vertex index {index} but there are {n} points")]
    BadIndex {
        triangle: usize,
        index: usize,
        n: usize,
    },
    #[error("field {field} has {len} values for {n} points")]
    FieldLength { field: usize, len: usize, n: usize },
    #[error("the surface is not closed: edge ({0}, {1}) crossed by the plane belongs to {2} triangle(s), not 2")]
    NotClosed(usize, usize, usize),
}

fn signed_area(points: &[Point], normal: &Point) -> f64 {
    let n = points.len();
    if n < 3 {
        return 0.0;
    }
    let c = points.iter().sum::<Point>() / n as f64;
    0.5 * (0..n)
        .map(|k| {
            (points[k] - c)
                .cross(&(points[(k + 1) % n] - c))
                .dot(normal)
        })
        .sum::<f64>()
}

/// The section of the closed triangulated surface `(points, triangles)` by `plane`, with
/// the point fields `fields` (one value per point each) interpolated (module
/// documentation). Loops are returned longest first. An empty result: the plane misses
/// the surface.
pub fn plane_section(
    points: &[Point],
    triangles: &[[usize; 3]],
    plane: &Plane,
    fields: &[&[Point]],
) -> Result<Vec<SectionLoop>, SectionError> {
    let len = plane.normal.norm();
    if !(len.is_finite() && len > 0.0) {
        return Err(SectionError::BadNormal(plane.normal.into()));
    }
    let normal = plane.normal / len;
    for (f, v) in fields.iter().enumerate() {
        if v.len() != points.len() {
            return Err(SectionError::FieldLength {
                field: f,
                len: v.len(),
                n: points.len(),
            });
        }
    }
    let d: Vec<f64> = points
        .iter()
        .map(|p| normal.dot(&(p - plane.origin)))
        .collect();
    let above = |i: usize| d[i] >= 0.0;
    let key = |i: usize, j: usize| if i < j { (i, j) } else { (j, i) };
    // Crossed edges: their triangles (two on a closed surface).
    let mut edges: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    let mut segments: Vec<[(usize, usize); 2]> = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i >= points.len()) {
            return Err(SectionError::BadIndex {
                triangle: t,
                index,
                n: points.len(),
            });
        }
        let crossed: Vec<(usize, usize)> = (0..3)
            .map(|k| (tri[k], tri[(k + 1) % 3]))
            .filter(|&(i, j)| above(i) != above(j))
            .map(|(i, j)| key(i, j))
            .collect();
        if crossed.len() == 2 {
            for e in &crossed {
                edges.entry(*e).or_default().push(segments.len());
            }
            segments.push([crossed[0], crossed[1]]);
        }
    }
    if let Some((e, ts)) = edges.iter().find(|(_, ts)| ts.len() != 2) {
        return Err(SectionError::NotClosed(e.0, e.1, ts.len()));
    }
    let crossing = |(i, j): (usize, usize)| {
        // t from the end below to the end above is irrelevant: x is the same point.
        let t = d[i] / (d[i] - d[j]);
        let p = points[i] + (points[j] - points[i]) * t;
        let f: Vec<Point> = fields.iter().map(|v| v[i] + (v[j] - v[i]) * t).collect();
        (p, f)
    };
    let mut used = vec![false; segments.len()];
    let mut loops = Vec::new();
    for start in 0..segments.len() {
        if used[start] {
            continue;
        }
        // Walk: from segment s entered through edge `from`, leave through its other edge.
        let mut order = Vec::new();
        let (mut s, mut from) = (start, segments[start][0]);
        loop {
            used[s] = true;
            let next_edge = if segments[s][0] == from {
                segments[s][1]
            } else {
                segments[s][0]
            };
            order.push(next_edge);
            let ts = &edges[&next_edge];
            let t = if ts[0] == s { ts[1] } else { ts[0] };
            if used[t] {
                break;
            }
            s = t;
            from = next_edge;
        }
        let mut pts: Vec<Point> = Vec::with_capacity(order.len());
        let mut fs: Vec<Vec<Point>> = vec![Vec::with_capacity(order.len()); fields.len()];
        for e in order {
            let (p, f) = crossing(e);
            // Crossings at a vertex on the plane (t = 0 on each of its crossed edges) are
            // one point: keep it once.
            if pts.last() == Some(&p) || (pts.first() == Some(&p) && pts.len() > 1) {
                continue;
            }
            pts.push(p);
            for (k, v) in f.into_iter().enumerate() {
                fs[k].push(v);
            }
        }
        if signed_area(&pts, &normal) < 0.0 {
            pts.reverse();
            fs.iter_mut().for_each(|f| f.reverse());
        }
        loops.push(SectionLoop {
            points: pts,
            fields: fs,
        });
    }
    loops.sort_by(|a, b| b.length().total_cmp(&a.length()));
    Ok(loops)
}

/// The thickness of a loop across the direction `across` at the position `s` along
/// `along` (both unit, in the plane of the loop): the distance between the extreme
/// crossings of the loop with the line `x . along = s`, `None` if the line misses it. For a
/// section containing a discocyte's symmetry axis (`across`), the thickness at the centre
/// and at the rim give the dimple ([`dimple_depth`]).
pub fn thickness_at(lp: &SectionLoop, along: &Point, across: &Point, s: f64) -> Option<f64> {
    let n = lp.points.len();
    let mut hits: Vec<f64> = Vec::new();
    for k in 0..n {
        let (a, b) = (lp.points[k], lp.points[(k + 1) % n]);
        let (sa, sb) = (a.dot(along) - s, b.dot(along) - s);
        if (sa >= 0.0) != (sb >= 0.0) {
            let t = sa / (sa - sb);
            hits.push((a + (b - a) * t).dot(across));
        }
    }
    let lo = hits.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = hits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (hits.len() >= 2).then_some(hi - lo)
}

/// The dimple of a section containing the symmetry axis `across` (unit), relative to the
/// loop's centre `c` (e.g. the cell's centroid): `1 - h(c)/max_s h(s)` with `h` the
/// thickness across `across` ([`thickness_at`]) sampled at `samples` positions along
/// `along` over the loop's extent. 0 when the centre is the thickest place (no dimple,
/// "complete flattening"); the discocyte's is `1 - 2 h_centre / (2 h_rim)`.
pub fn dimple_depth(
    lp: &SectionLoop,
    along: &Point,
    across: &Point,
    c: &Point,
    samples: usize,
) -> Option<f64> {
    let s: Vec<f64> = lp.points.iter().map(|p| p.dot(along)).collect();
    let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let centre = thickness_at(lp, along, across, c.dot(along))?;
    let max = (1..samples)
        .filter_map(|k| {
            thickness_at(
                lp,
                along,
                across,
                lo + (hi - lo) * k as f64 / samples as f64,
            )
        })
        .fold(centre, f64::max);
    Some(1.0 - centre / max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ControlMesh;

    /// An icosphere of `level` mapped onto the ellipsoid of semi-axes `a` by scaling the
    /// unit-sphere points (so the vertices lie on the ellipsoid exactly).
    fn ellipsoid(level: usize, a: [f64; 3]) -> (Vec<Point>, Vec<[usize; 3]>) {
        let (mesh, pts) = ControlMesh::icosahedral(level);
        let pts = pts
            .iter()
            .map(|p| {
                let u = p / p.norm();
                Point::new(a[0] * u.x, a[1] * u.y, a[2] * u.z)
            })
            .collect();
        (pts, mesh.triangles().to_vec())
    }

    /// Largest `|x^2/a^2 + z^2/c^2 - 1|/2` (relative radial error) of a loop in the plane
    /// y = 0 of the ellipsoid (a, b, c).
    fn ellipse_error(lp: &SectionLoop, a: f64, c: f64) -> f64 {
        lp.points
            .iter()
            .map(|p| ((p.x / a).powi(2) + (p.z / c).powi(2) - 1.0).abs() / 2.0)
            .fold(0.0, f64::max)
    }

    #[test]
    fn sphere_sections_converge_to_circles_at_order_two() {
        // Plane z = 0.3 through the unit sphere: the circle of radius sqrt(1 - 0.09).
        let r = (1.0f64 - 0.09).sqrt();
        let plane = Plane {
            origin: Point::new(0.0, 0.0, 0.3),
            normal: Point::new(0.0, 0.0, 2.0),
        };
        let mut errors = Vec::new();
        for level in 3..=6 {
            let (pts, tris) = ellipsoid(level, [1.0; 3]);
            let loops = plane_section(&pts, &tris, &plane, &[]).unwrap();
            assert_eq!(loops.len(), 1, "one loop");
            let lp = &loops[0];
            for p in &lp.points {
                assert!((p.z - 0.3).abs() < 1e-14, "in the plane: {p:?}");
            }
            // Chords inside the sphere: every vertex at radius <= r, and the length below
            // the circumference.
            let err = lp
                .points
                .iter()
                .map(|p| (r - (p.x * p.x + p.y * p.y).sqrt()) / r)
                .fold(0.0, f64::max);
            assert!(lp.length() < 2.0 * std::f64::consts::PI * r);
            assert!(lp.signed_area(&plane.normal) > 0.0, "counter-clockwise");
            errors.push(err);
        }
        // Measured: 3.32e-3, 8.50e-4, 2.11e-4, 5.28e-5 (levels 3-6): order 2.0.
        for w in errors.windows(2) {
            let rate = (w[0] / w[1]).log2();
            assert!(rate > 1.8 && rate < 2.2, "rate {rate}, errors {errors:?}");
        }
    }

    #[test]
    fn spheroid_section_is_its_ellipse_and_carries_fields() {
        // Oblate spheroid (1, 0.4, 1.3) cut by y = 0: the ellipse x^2 + z^2/1.69 = 1. The
        // field f(x) = x interpolates exactly (it is linear).
        let (a, c) = (1.0, 1.3);
        let plane = Plane::coordinate(Point::zeros(), 1);
        let mut errors = Vec::new();
        for level in 3..=5 {
            let (pts, tris) = ellipsoid(level, [a, 0.4, c]);
            let f: Vec<Point> = pts.clone();
            let loops = plane_section(&pts, &tris, &plane, &[&f]).unwrap();
            assert_eq!(loops.len(), 1);
            let lp = &loops[0];
            for (p, v) in lp.points.iter().zip(&lp.fields[0]) {
                assert!((p - v).norm() < 1e-14, "linear field reproduced");
                assert!(p.y.abs() < 1e-14);
            }
            errors.push(ellipse_error(lp, a, c));
            // Counter-clockwise about +y: from +z towards +x (e_u = z, e_v = x).
            let k = (0..lp.points.len())
                .max_by(|&i, &j| lp.points[i].z.total_cmp(&lp.points[j].z))
                .unwrap();
            let t = lp.tangent(k);
            assert!(t.x > 0.9, "tangent at the top {t:?}");
        }
        // Measured: 3.08e-3, 7.75e-4, 1.94e-4 (levels 3-5): order 2.0.
        for w in errors.windows(2) {
            let rate = (w[0] / w[1]).log2();
            assert!(rate > 1.7 && rate < 2.3, "rate {rate}, errors {errors:?}");
        }
    }

    #[test]
    fn a_plane_missing_the_surface_gives_no_loop_and_two_spheres_give_two() {
        let (pts, tris) = ellipsoid(2, [1.0; 3]);
        let far = Plane::coordinate(Point::new(0.0, 0.0, 1.5), 2);
        assert!(plane_section(&pts, &tris, &far, &[]).unwrap().is_empty());
        // Two unit spheres centred at x = -1.5 and x = 2, cut by y = 0: two loops.
        let n = pts.len();
        let mut both: Vec<Point> = pts.iter().map(|p| p - Point::new(1.5, 0.0, 0.0)).collect();
        both.extend(pts.iter().map(|p| p + Point::new(2.0, 0.0, 0.0)));
        let mut t2 = tris.clone();
        t2.extend(tris.iter().map(|t| [t[0] + n, t[1] + n, t[2] + n]));
        let loops = plane_section(&both, &t2, &Plane::coordinate(Point::zeros(), 1), &[]).unwrap();
        assert_eq!(loops.len(), 2);
    }

    #[test]
    fn open_surfaces_and_bad_input_are_errors() {
        let (pts, tris) = ellipsoid(2, [1.0; 3]);
        let plane = Plane::coordinate(Point::zeros(), 2);
        // Removing a triangle the plane crosses leaves two crossed edges with one triangle.
        let crossed = tris
            .iter()
            .position(|t| {
                let s: Vec<bool> = t.iter().map(|&i| pts[i].z >= 0.0).collect();
                s.iter().any(|&b| b) && s.iter().any(|&b| !b)
            })
            .unwrap();
        let mut holed = tris.clone();
        holed.remove(crossed);
        assert!(matches!(
            plane_section(&pts, &holed, &plane, &[]),
            Err(SectionError::NotClosed(..))
        ));
        let bad = Plane {
            origin: Point::zeros(),
            normal: Point::zeros(),
        };
        assert!(matches!(
            plane_section(&pts, &tris, &bad, &[]),
            Err(SectionError::BadNormal(_))
        ));
        let short = vec![Point::zeros(); 3];
        assert!(matches!(
            plane_section(&pts, &tris, &plane, &[&short]),
            Err(SectionError::FieldLength { .. })
        ));
    }

    #[test]
    fn dimple_of_a_dumbbell_profile_and_none_of_an_ellipse() {
        // Loops in the plane z = 0 (along x, across y): the ellipse x^2/4 + y^2 = 1 has
        // no dimple (thickest at the centre); a polygon thick at the rim (thickness 2 at
        // |x| = 1.5) and thin at the centre (0.4) has the depth 1 - 0.4/2 = 0.8.
        let ell: Vec<Point> = (0..400)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / 400.0;
                Point::new(2.0 * t.cos(), t.sin(), 0.0)
            })
            .collect();
        let lp = SectionLoop {
            points: ell,
            fields: vec![],
        };
        let (ex, ey) = (Point::x(), Point::y());
        let d = dimple_depth(&lp, &ex, &ey, &Point::zeros(), 200).unwrap();
        assert!(d.abs() < 1e-12, "ellipse dimple {d}");
        let dog = vec![
            Point::new(-2.0, 0.0, 0.0),
            Point::new(-1.5, -1.0, 0.0),
            Point::new(0.0, -0.2, 0.0),
            Point::new(1.5, -1.0, 0.0),
            Point::new(2.0, 0.0, 0.0),
            Point::new(1.5, 1.0, 0.0),
            Point::new(0.0, 0.2, 0.0),
            Point::new(-1.5, 1.0, 0.0),
        ];
        let lp = SectionLoop {
            points: dog,
            fields: vec![],
        };
        let h = thickness_at(&lp, &ex, &ey, 0.0).unwrap();
        assert!((h - 0.4).abs() < 1e-12, "{h}");
        // Sampled at 1/200 steps of the extent [-2, 2]: the rim (x = +-1.5) is a sample.
        let d = dimple_depth(&lp, &ex, &ey, &Point::zeros(), 200).unwrap();
        assert!((d - 0.8).abs() < 1e-12, "depth {d}");
    }
}
