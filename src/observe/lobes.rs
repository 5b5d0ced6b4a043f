//! The number of lobes of a closed triangulated surface (multilobed cell shapes): the
//! persistent local maxima of the distance from the centroid.
//!
//! # Definition
//!
//! With the centroid `c` of the surface, the height of a vertex is `r_i = |x_i - c|`. The
//! vertices form a graph whose edges are the triangles' edges. Vertices are ordered by
//! decreasing `r`, ties broken by increasing index (a symbolic perturbation that makes the
//! order total, so that a plateau holds one maximum, not none or several). A vertex is a
//! local maximum when it precedes all its neighbours in that order.
//!
//! Persistence (0-dimensional persistent homology of the superlevel sets `{r >= h}`):
//! sweep the vertices in that order, adding each to the graph with union-find. A vertex with
//! no neighbour added yet is a maximum and opens a component (its *birth* `r_max`). A vertex
//! whose added neighbours lie in several components joins them: all but the *elder*
//! component (the one whose maximum comes first in the order) die there, and the
//! persistence of a dying component's maximum is `r_max - r_saddle`, `r_saddle` the height
//! of the joining vertex. The first maximum of each connected component never dies: its
//! persistence is infinite. The lobe count for a threshold `p_min` is the number of maxima
//! whose persistence exceeds `p_min` (strictly).
//!
//! So a sphere, or any shape whose height has one dominant maximum, has **one** lobe (not
//! zero): the count is the number of significant bumps of `r`, and a convex shape with
//! `k` bumps (a `k`-lobed cell) has `k`; a prolate spheroid (two tips) has 2. A discocyte,
//! whose maximum is the rim, a ring of nearly equal height, should count 1 once the
//! threshold exceeds the variation along the rim (not tested). The threshold is in the length unit of the points; a
//! scale-free one is a fraction of the mean radius.
//!
//! # Centroid
//!
//! The area-weighted centroid of the triangles, `c = sum A_t (x_a + x_b + x_c)/3 / sum
//! A_t` (the centroid of the surface, not of the enclosed volume): it needs neither a
//! consistent orientation nor closure, and it is invariant under rotation and translation
//! like the volume centroid. The two coincide for centrally symmetric shapes.
//!
//! # Accuracy
//!
//! Heights are sampled at the vertices only: a maximum is placed at the highest vertex of
//! its bump and a saddle at the vertex where two components first touch, so both are off
//! by up to the variation of `r` over one edge near a critical point, `O(h^2 |r''|)` for
//! an edge length `h` (measured in the tests: the persistence `eps` of the bumps of
//! `r = 1 + eps cos(k phi) sin^2 theta` is found within 1.0 % at 2562 vertices, with no
//! spurious maxima). Bumps narrower than the mesh spacing are not resolved.

use thiserror::Error;

use crate::mesh::Point;

/// A local maximum of the height over the vertex graph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Maximum {
    /// Vertex index.
    pub vertex: usize,
    /// Height at the vertex.
    pub height: f64,
    /// Height minus the height of the saddle where its component merges with an elder one;
    /// infinite for the highest vertex of each connected component.
    pub persistence: f64,
}

/// Invalid input for the lobe count.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum LobeError {
    #[error("triangle {triangle} has vertex index {index} but there are {n} values")]
    BadIndex {
        triangle: usize,
        index: usize,
        n: usize,
    },
    #[error("vertex {0} has a non-finite position or height")]
    NonFinite(usize),
    #[error("the triangles have zero total area: no centroid")]
    ZeroArea,
}

/// Area-weighted centroid of the triangles (module documentation).
pub fn area_centroid(points: &[Point], triangles: &[[usize; 3]]) -> Result<Point, LobeError> {
    check(points.len(), triangles)?;
    if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(LobeError::NonFinite(i));
    }
    let mut area = 0.0;
    let mut moment = Point::zeros();
    for t in triangles {
        let (a, b, c) = (points[t[0]], points[t[1]], points[t[2]]);
        let da = 0.5 * (b - a).cross(&(c - a)).norm();
        area += da;
        moment += (a + b + c) * (da / 3.0);
    }
    if area > 0.0 {
        Ok(moment / area)
    } else {
        Err(LobeError::ZeroArea)
    }
}

/// The maxima of the distance from the area centroid over the vertex graph, by decreasing
/// persistence (then decreasing height).
pub fn radial_maxima(
    points: &[Point],
    triangles: &[[usize; 3]],
) -> Result<Vec<Maximum>, LobeError> {
    let c = area_centroid(points, triangles)?;
    let r: Vec<f64> = points.iter().map(|p| (p - c).norm()).collect();
    persistent_maxima(&r, triangles)
}

/// The number of lobes: radial maxima ([`radial_maxima`]) of persistence above
/// `min_persistence`. 1 for a sphere; 0 only without triangles.
pub fn lobe_count(
    points: &[Point],
    triangles: &[[usize; 3]],
    min_persistence: f64,
) -> Result<usize, LobeError> {
    Ok(radial_maxima(points, triangles)?
        .iter()
        .filter(|m| m.persistence > min_persistence)
        .count())
}

/// The maxima of a vertex function `values` over the graph of the triangles' edges with
/// their persistence (module documentation), by decreasing persistence (then decreasing
/// height). Vertices in no triangle are ignored.
pub fn persistent_maxima(
    values: &[f64],
    triangles: &[[usize; 3]],
) -> Result<Vec<Maximum>, LobeError> {
    let n = values.len();
    check(n, triangles)?;
    let nbrs = neighbours(n, triangles);
    if let Some(i) = (0..n).find(|&i| !nbrs[i].is_empty() && !values[i].is_finite()) {
        return Err(LobeError::NonFinite(i));
    }
    let mut order: Vec<usize> = (0..n).filter(|&i| !nbrs[i].is_empty()).collect();
    order.sort_by(|&i, &j| values[j].total_cmp(&values[i]).then(i.cmp(&j)));
    let mut rank = vec![usize::MAX; n];
    for (k, &v) in order.iter().enumerate() {
        rank[v] = k;
    }
    // Union-find over added vertices; `birth[root]` is the component's first vertex.
    let mut parent: Vec<usize> = (0..n).collect();
    let birth: Vec<usize> = (0..n).collect();
    let mut maxima: Vec<Maximum> = Vec::new();
    let mut slot = vec![usize::MAX; n];
    for &v in &order {
        let mut roots: Vec<usize> = nbrs[v]
            .iter()
            .filter(|&&u| rank[u] < rank[v])
            .map(|&u| find(&mut parent, u))
            .collect();
        roots.sort_unstable();
        roots.dedup();
        let Some(&elder) = roots.iter().min_by_key(|&&r| rank[birth[r]]) else {
            slot[v] = maxima.len();
            maxima.push(Maximum {
                vertex: v,
                height: values[v],
                persistence: f64::INFINITY,
            });
            continue;
        };
        for &r in roots.iter().filter(|&&r| r != elder) {
            let m = &mut maxima[slot[birth[r]]];
            m.persistence = m.height - values[v];
            parent[r] = elder;
        }
        parent[v] = elder;
    }
    maxima.sort_by(|a, b| {
        b.persistence
            .total_cmp(&a.persistence)
            .then(b.height.total_cmp(&a.height))
    });
    Ok(maxima)
}

/// Every index of `triangles` below `n`.
fn check(n: usize, triangles: &[[usize; 3]]) -> Result<(), LobeError> {
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i >= n) {
            return Err(LobeError::BadIndex {
                triangle: t,
                index,
                n,
            });
        }
    }
    Ok(())
}

/// Neighbour lists of the edge graph (sorted, without repetition).
fn neighbours(n: usize, triangles: &[[usize; 3]]) -> Vec<Vec<usize>> {
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                nbrs[a].push(b);
                nbrs[b].push(a);
            }
        }
    }
    for l in &mut nbrs {
        l.sort_unstable();
        l.dedup();
    }
    nbrs
}

/// Root of `v` with path halving.
fn find(parent: &mut [usize], mut v: usize) -> usize {
    while parent[v] != v {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ControlMesh;
    use nalgebra::{Rotation3, Unit};

    /// The icosahedron subdivided `level` times, projected onto the unit sphere.
    fn sphere(level: usize) -> (Vec<Point>, Vec<[usize; 3]>) {
        let (mesh, pts) = ControlMesh::icosahedral(level);
        let pts = pts.iter().map(|p| p / p.norm()).collect();
        (pts, mesh.triangles().to_vec())
    }

    /// The sphere displaced radially: `x = u (1 + eps cos(k phi) sin^2 theta)`.
    fn lobed(level: usize, k: i32, eps: f64) -> (Vec<Point>, Vec<[usize; 3]>) {
        let (pts, tris) = sphere(level);
        let pts = pts
            .iter()
            .map(|u| {
                let phi = u.y.atan2(u.x);
                u * (1.0 + eps * (k as f64 * phi).cos() * (1.0 - u.z * u.z))
            })
            .collect();
        (pts, tris)
    }

    fn persistences(pts: &[Point], tris: &[[usize; 3]]) -> Vec<f64> {
        radial_maxima(pts, tris)
            .unwrap()
            .iter()
            .map(|m| m.persistence)
            .collect()
    }

    #[test]
    fn octahedron_persistence_by_hand() {
        // Vertices +-x at radius 3, +-y at 2, +-z at 1 (centroid 0 by symmetry). +x comes
        // first (index 0 before 1), -x is not adjacent to it: a second maximum; +y, adjacent
        // to both, merges them at height 2: persistence 3 - 2 = 1. No other maximum.
        let pts = vec![
            Point::new(3.0, 0.0, 0.0),
            Point::new(-3.0, 0.0, 0.0),
            Point::new(0.0, 2.0, 0.0),
            Point::new(0.0, -2.0, 0.0),
            Point::new(0.0, 0.0, 1.0),
            Point::new(0.0, 0.0, -1.0),
        ];
        let mut tris = Vec::new();
        for x in [0, 1] {
            for y in [2, 3] {
                for z in [4, 5] {
                    tris.push([x, y, z]);
                }
            }
        }
        let m = radial_maxima(&pts, &tris).unwrap();
        assert_eq!(m.len(), 2, "{m:?}");
        assert_eq!((m[0].vertex, m[0].persistence), (0, f64::INFINITY));
        assert_eq!(m[1].vertex, 1);
        assert!((m[1].persistence - 1.0).abs() < 1e-12, "{m:?}");
        assert!((m[1].height - 3.0).abs() < 1e-12);
        assert_eq!(lobe_count(&pts, &tris, 0.999).unwrap(), 2);
        assert_eq!(lobe_count(&pts, &tris, 1.001).unwrap(), 1);
    }

    #[test]
    fn k_lobed_shapes_have_k_lobes_of_persistence_eps() {
        // r = 1 + eps cos(k phi) sin^2 theta: k maxima of height 1 + eps on the equator,
        // merging at the poles at height 1 (persistence eps, one of them infinite); the
        // mesh could add maxima of persistence O(eps h^2). Level 4: 2562 vertices.
        // Measured (k = 2..5): exactly k maxima, the k - 1 finite persistences within 1.0 %
        // of eps (0.1980 to 0.2005).
        let eps = 0.2;
        for k in 2..=5 {
            let (pts, tris) = lobed(4, k, eps);
            let p = persistences(&pts, &tris);
            assert_eq!(
                lobe_count(&pts, &tris, 0.5 * eps).unwrap(),
                k as usize,
                "{p:?}"
            );
            assert_eq!(p[0], f64::INFINITY);
            for &q in &p[1..k as usize] {
                assert!((q / eps - 1.0).abs() < 0.015, "k {k}: {q}");
            }
            assert_eq!(p.len(), k as usize, "k {k}: spurious maxima {p:?}");
        }
    }

    #[test]
    fn prolate_spheroid_has_two_lobes() {
        // Semi-axes (1.6, 1, 1): tips at r = 1.6 merging on the equator r = 1 (persistence
        // 0.6, low by the vertex sampling of the tips and the equator: measured 0.5988).
        let (pts, tris) = sphere(4);
        let pts: Vec<Point> = pts
            .iter()
            .map(|u| Point::new(1.6 * u.x, u.y, u.z))
            .collect();
        let p = persistences(&pts, &tris);
        assert_eq!(lobe_count(&pts, &tris, 0.1).unwrap(), 2, "{p:?}");
        assert!((p[1] - 0.6).abs() < 0.005, "{p:?}");
    }

    #[test]
    fn a_sphere_with_small_noise_is_one_lobe() {
        // r = 1 + 1e-4 n_i with a deterministic n_i in [-1, 1): many maxima, all of
        // persistence below 2e-4 (measured: 399 maxima, the second most persistent 1.16e-4),
        // so one lobe for any threshold above that.
        let (pts, tris) = sphere(4);
        let pts: Vec<Point> = pts
            .iter()
            .enumerate()
            .map(|(i, u)| {
                let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
                let noise = 2.0 * (h as f64 / (1u64 << 53) as f64) - 1.0;
                u * (1.0 + 1e-4 * noise)
            })
            .collect();
        let p = persistences(&pts, &tris);
        assert!(p.len() > 50, "noise makes many maxima: {}", p.len());
        assert!(p[1] < 2e-4, "{}", p[1]);
        assert_eq!(lobe_count(&pts, &tris, 1e-3).unwrap(), 1);
        // The exact sphere: one lobe too (the maxima are rounding noise).
        let (pts, tris) = sphere(4);
        assert_eq!(lobe_count(&pts, &tris, 1e-9).unwrap(), 1);
    }

    #[test]
    fn the_count_is_invariant_under_rotation_and_translation() {
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Point::new(0.3, -1.0, 0.7)), 1.1);
        let shift = Point::new(5.0, -2.5, 0.75);
        for k in [3, 4] {
            let (pts, tris) = lobed(4, k, 0.2);
            let moved: Vec<Point> = pts.iter().map(|p| rot * p + shift).collect();
            for thr in [0.01, 0.1, 0.15] {
                assert_eq!(
                    lobe_count(&pts, &tris, thr).unwrap(),
                    lobe_count(&moved, &tris, thr).unwrap(),
                    "k {k}, threshold {thr}"
                );
            }
            assert_eq!(lobe_count(&moved, &tris, 0.1).unwrap(), k as usize);
            let (a, b) = (persistences(&pts, &tris), persistences(&moved, &tris));
            assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(&b).skip(1) {
                assert!((x - y).abs() < 1e-12, "{x} vs {y}");
            }
        }
    }

    #[test]
    fn disjoint_components_and_bad_input() {
        // Two separate surfaces: each has a maximum of infinite persistence.
        let (pts, tris) = sphere(2);
        let n = pts.len();
        let mut both: Vec<Point> = pts.iter().map(|p| p - Point::new(3.0, 0.0, 0.0)).collect();
        both.extend(pts.iter().map(|p| p + Point::new(3.0, 0.0, 0.0)));
        let mut t2 = tris.clone();
        t2.extend(tris.iter().map(|t| [t[0] + n, t[1] + n, t[2] + n]));
        let p = persistences(&both, &t2);
        assert_eq!(p.iter().filter(|q| q.is_infinite()).count(), 2);
        assert_eq!(lobe_count(&both, &t2, 0.1).unwrap(), 2);
        assert_eq!(
            lobe_count(&pts, &[[0, 1, n]], 0.1),
            Err(LobeError::BadIndex {
                triangle: 0,
                index: n,
                n
            })
        );
        let mut bad = pts.clone();
        bad[3].x = f64::NAN;
        assert_eq!(lobe_count(&bad, &tris, 0.1), Err(LobeError::NonFinite(3)));
        assert_eq!(
            lobe_count(&pts, &[[0, 0, 0]], 0.1),
            Err(LobeError::ZeroArea)
        );
        assert_eq!(persistent_maxima(&[1.0, 2.0], &[]).unwrap(), vec![]);
    }
}
