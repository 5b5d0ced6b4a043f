//! Concavities of a closed planar curve: where a section of the cell is not convex (the
//! dimple of a discocyte's axial section; the inflexions of the capsule's "S shape" in the
//! shear plane, paper L422 and L497).
//!
//! # Definition
//!
//! The curve is a simple closed polygon `p_0 ... p_{n-1}`. Its convex hull `H` touches it
//! at the hull vertices, which a simple polygon visits in the hull's cyclic order. Between
//! two consecutive hull vertices `p_i`, `p_j` the polygon's chain `p_i ... p_j` and the
//! hull chord `p_j p_i` close a *pocket*; its area (shoelace) is zero when the chain is
//! the chord itself. The pockets tile `H` minus the polygon:
//!
//! ```text
//! sum_pockets |P_k| = |H| - |polygon|
//! ```
//!
//! (checked in the tests). A pocket of relative area `|P_k|/|H|` above a threshold is a
//! concave stretch of the curve, bounded by two inflexions: an ellipse has none, a
//! discocyte's axial section two (the dimples), an S two (one on each side).
//!
//! A polygon sampled from a smooth convex curve has pockets of the order of the sampling's
//! chordal error, `O(h^2)` relative (below 1e-5 for a section of a level-5 sampled surface,
//! tests), which sets the smallest meaningful threshold.

/// The area of the convex hull, of the polygon, and the pockets' relative areas.
#[derive(Clone, Debug, PartialEq)]
pub struct Concavity {
    pub hull_area: f64,
    pub area: f64,
    /// `|P_k| / |H|` of every pocket with a nonzero area, in the polygon's order.
    pub pockets: Vec<f64>,
}

impl Concavity {
    /// `1 - |polygon| / |H|`: the sum of the pockets.
    pub fn deficit(&self) -> f64 {
        1.0 - self.area / self.hull_area
    }

    /// The number of pockets of relative area at least `threshold` (concave stretches).
    pub fn count(&self, threshold: f64) -> usize {
        self.pockets.iter().filter(|&&a| a >= threshold).count()
    }

    /// The largest pocket's relative area (0 for a convex curve).
    pub fn largest(&self) -> f64 {
        self.pockets.iter().copied().fold(0.0, f64::max)
    }
}

/// Twice the signed area of the polygon `pts` (shoelace, counter-clockwise positive).
fn twice_signed_area(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|k| {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum()
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Indices of the convex hull's vertices (Andrew's monotone chain; collinear points left
/// out), counter-clockwise.
pub fn convex_hull(pts: &[[f64; 2]]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| {
        pts[a][0]
            .total_cmp(&pts[b][0])
            .then(pts[a][1].total_cmp(&pts[b][1]))
    });
    if idx.len() < 3 {
        return idx;
    }
    let mut hull: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = hull.len();
        let seq: Box<dyn Iterator<Item = &usize>> = if pass == 0 {
            Box::new(idx.iter())
        } else {
            Box::new(idx.iter().rev())
        };
        for &i in seq {
            while hull.len() >= start + 2
                && cross(pts[hull[hull.len() - 2]], pts[hull[hull.len() - 1]], pts[i]) <= 0.0
            {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

/// The concavities of the simple closed polygon `pts` (either orientation; at least 3
/// points, else `None`; `None` too for a degenerate polygon of zero area).
pub fn concavity(pts: &[[f64; 2]]) -> Option<Concavity> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let signed = twice_signed_area(pts);
    if signed == 0.0 || !signed.is_finite() {
        return None;
    }
    let hull = convex_hull(pts);
    if hull.len() < 3 {
        return None;
    }
    let hull_pts: Vec<[f64; 2]> = hull.iter().map(|&i| pts[i]).collect();
    let hull_area = 0.5 * twice_signed_area(&hull_pts).abs();
    // The hull vertices in the polygon's own order.
    let mut on_hull = hull.clone();
    on_hull.sort_unstable();
    let mut pockets = Vec::new();
    for (k, &i) in on_hull.iter().enumerate() {
        let j = on_hull[(k + 1) % on_hull.len()];
        let len = (j + n - i) % n;
        if len <= 1 {
            continue;
        }
        let chain: Vec<[f64; 2]> = (0..=len).map(|m| pts[(i + m) % n]).collect();
        let a = 0.5 * twice_signed_area(&chain).abs();
        if a > 0.0 {
            pockets.push(a / hull_area);
        }
    }
    Some(Concavity {
        hull_area,
        area: 0.5 * signed.abs(),
        pockets,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ellipse(n: usize, a: f64, b: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                [a * t.cos(), b * t.sin()]
            })
            .collect()
    }

    #[test]
    fn a_convex_polygon_has_no_pocket() {
        let c = concavity(&ellipse(400, 1.4, 0.6)).unwrap();
        assert!(c.pockets.is_empty());
        assert!(c.deficit().abs() < 1e-14);
        assert_eq!(c.count(0.0), 0);
    }

    /// The unit square with a triangular notch of depth 0.3 in its top side (width 0.4):
    /// one pocket of area 0.06 (hull area 1), in either orientation.
    #[test]
    fn a_notch_is_one_pocket_of_its_area() {
        let mut p = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.7, 1.0],
            [0.5, 0.7],
            [0.3, 1.0],
            [0.0, 1.0],
        ];
        let c = concavity(&p).unwrap();
        assert_eq!(c.pockets.len(), 1);
        assert!((c.pockets[0] - 0.06).abs() < 1e-14, "{:?}", c.pockets);
        assert!((c.hull_area - 1.0).abs() < 1e-14);
        p.reverse();
        let r = concavity(&p).unwrap();
        assert!((r.pockets[0] - 0.06).abs() < 1e-14);
    }

    /// A discocyte-like profile (Evans-Fung) has two pockets, one per dimple, equal by
    /// symmetry; the pockets sum to the deficit; an "S" (an ellipse sheared by a cubic)
    /// has two on opposite sides.
    #[test]
    fn two_dimples_and_an_s_shape() {
        let n = 2000;
        let disc: Vec<[f64; 2]> = (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                let x = t.cos();
                let z =
                    0.5 * (1.0 - x * x).max(0.0).sqrt() * (0.21 + 2.0 * x * x - 1.12 * x.powi(4));
                [1.39 * x, z * t.sin().signum()]
            })
            .collect();
        let c = concavity(&disc).unwrap();
        assert_eq!(c.count(1e-3), 2, "{:?}", c.pockets);
        let big: Vec<f64> = c.pockets.iter().copied().filter(|&a| a > 1e-3).collect();
        assert!((big[0] - big[1]).abs() < 1e-3 * big[0]);
        let sum: f64 = c.pockets.iter().sum();
        assert!((sum - c.deficit()).abs() < 1e-12);
        let s: Vec<[f64; 2]> = ellipse(2000, 1.0, 0.35)
            .into_iter()
            .map(|[x, y]| [x, y + 0.5 * (x - x.powi(3))])
            .collect();
        let c = concavity(&s).unwrap();
        assert_eq!(c.count(1e-3), 2, "{:?}", c.pockets);
    }

    /// The noise floor of the definition: the section through the centre of an ellipsoid
    /// sampled like the pipeline's surfaces (10242 vertices, level 5 of the icosahedron) is
    /// convex up to pockets below 1e-5 of its hull.
    #[test]
    fn sampled_convex_section_is_convex_to_the_chordal_error() {
        use crate::mesh::{ControlMesh, Point};
        use crate::observe::section::{plane_section, Plane};
        let (mesh, pts) = ControlMesh::icosahedral(5);
        let a = [1.35, 0.55, 1.1];
        let pts: Vec<Point> = pts
            .iter()
            .map(|p| {
                let u = p / p.norm();
                Point::new(a[0] * u.x, a[1] * u.y, a[2] * u.z)
            })
            .collect();
        let loops = plane_section(
            &pts,
            mesh.triangles(),
            &Plane::coordinate(Point::zeros(), 2),
            &[],
        )
        .unwrap();
        let xy: Vec<[f64; 2]> = loops[0].points.iter().map(|p| [p.x, p.y]).collect();
        let c = concavity(&xy).unwrap();
        assert!(c.largest() < 1e-5, "largest pocket {}", c.largest());
        assert_eq!(c.count(1e-3), 0);
    }

    #[test]
    fn degenerate_input() {
        assert!(concavity(&[[0.0, 0.0], [1.0, 0.0]]).is_none());
        assert!(concavity(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).is_none());
        assert_eq!(
            convex_hull(&[[0.0, 0.0], [1.0, 0.0], [0.5, 0.1], [0.5, 1.0]]).len(),
            3
        );
        assert_eq!(
            convex_hull(&[
                [0.0, 0.0],
                [1.0, 0.0],
                [0.5, 0.5],
                [0.5, 0.2],
                [0.0, 1.0],
                [1.0, 1.0]
            ])
            .len(),
            4
        );
    }
}
