//! Closed triangle control meshes: topology (ordered one-rings, valences), the icosahedron,
//! and one step of Loop subdivision as a sparse linear map.
//!
//! Conventions: triangles are listed counter-clockwise seen from outside, so that for a
//! triangle `(a, b, c)` the vector `(x_b - x_a) x (x_c - x_a)` points outward. The one-ring
//! of a vertex `v` lists its neighbours counter-clockwise (seen from outside): if `(v, a, b)`
//! is a triangle, `b` follows `a` in the ring of `v`.

use std::collections::HashMap;

use nalgebra::Vector3;

use crate::error::MeshError;
use crate::linalg::CsrMatrix;

/// Position type of control points and limit points.
pub type Point = Vector3<f64>;

/// Topology of a closed, orientable, manifold triangle mesh.
#[derive(Clone, Debug)]
pub struct ControlMesh {
    triangles: Vec<[usize; 3]>,
    rings: Vec<Vec<usize>>,
}

impl ControlMesh {
    /// Builds the topology from counter-clockwise triangles over `n_vertices` vertices.
    ///
    /// Errors if an index is out of range, a triangle is degenerate, a directed edge appears
    /// twice (inconsistent orientation or non-manifold edge), an edge has no twin (open mesh),
    /// or the triangles around a vertex do not form a single fan (non-manifold vertex).
    pub fn new(n_vertices: usize, triangles: Vec<[usize; 3]>) -> Result<Self, MeshError> {
        let mut next: Vec<HashMap<usize, usize>> = vec![HashMap::new(); n_vertices];
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (v, a, b) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                if v >= n_vertices {
                    return Err(MeshError::VertexOutOfRange {
                        triangle: t,
                        vertex: v,
                        n_vertices,
                    });
                }
                if v == a || v == b || a == b {
                    return Err(MeshError::DegenerateTriangle { triangle: t });
                }
                if next[v].insert(a, b).is_some() {
                    return Err(MeshError::NonManifoldEdge { a: v, b: a });
                }
            }
        }
        let mut rings = Vec::with_capacity(n_vertices);
        for (v, map) in next.iter().enumerate() {
            let start = match map.keys().min() {
                Some(&s) => s,
                None => return Err(MeshError::IsolatedVertex { vertex: v }),
            };
            let mut ring = vec![start];
            let mut cur = start;
            loop {
                let nxt = *map.get(&cur).ok_or(MeshError::OpenEdge { a: v, b: cur })?;
                if nxt == start {
                    break;
                }
                if ring.len() > map.len() {
                    return Err(MeshError::NonManifoldVertex { vertex: v });
                }
                ring.push(nxt);
                cur = nxt;
            }
            if ring.len() != map.len() {
                return Err(MeshError::NonManifoldVertex { vertex: v });
            }
            rings.push(ring);
        }
        // A closed fan around every vertex implies that every edge has both its triangles.
        Ok(Self { triangles, rings })
    }

    /// The regular icosahedron with vertices on the unit sphere (level 0).
    pub fn icosahedron() -> (Self, Vec<Point>) {
        let phi = 0.5 * (1.0 + 5f64.sqrt());
        let mut pts = Vec::with_capacity(12);
        for &(s1, s2) in &[(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            pts.push(Point::new(0.0, s1, s2 * phi));
            pts.push(Point::new(s1, s2 * phi, 0.0));
            pts.push(Point::new(s2 * phi, 0.0, s1));
        }
        // Faces: triples of mutually adjacent vertices (edge length 2), oriented outward.
        let mut tris = Vec::with_capacity(20);
        let adjacent = |i: usize, j: usize| ((pts[i] - pts[j]).norm() - 2.0).abs() < 1e-9;
        for i in 0..12 {
            for j in i + 1..12 {
                for k in j + 1..12 {
                    if adjacent(i, j) && adjacent(j, k) && adjacent(i, k) {
                        let n = (pts[j] - pts[i]).cross(&(pts[k] - pts[i]));
                        if n.dot(&(pts[i] + pts[j] + pts[k])) > 0.0 {
                            tris.push([i, j, k]);
                        } else {
                            tris.push([i, k, j]);
                        }
                    }
                }
            }
        }
        let pts = pts.into_iter().map(|p| p.normalize()).collect();
        let mesh = Self::new(12, tris).expect("the icosahedron is a closed manifold");
        (mesh, pts)
    }

    /// The icosahedron refined `level` times by Loop subdivision (positions included), as in
    /// the paper: `20 * 4^level` elements, `10 * 4^level + 2` control points.
    pub fn icosahedral(level: usize) -> (Self, Vec<Point>) {
        let (mut mesh, mut pts) = Self::icosahedron();
        for _ in 0..level {
            let (fine, s) = mesh.subdivide();
            pts = s.apply(&pts);
            mesh = fine;
        }
        (mesh, pts)
    }

    /// Number of control vertices.
    pub fn n_vertices(&self) -> usize {
        self.rings.len()
    }

    /// Number of triangles (elements).
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// The triangles, counter-clockwise seen from outside.
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Counter-clockwise one-ring of vertex `v`.
    pub fn ring(&self, v: usize) -> &[usize] {
        &self.rings[v]
    }

    /// Number of neighbours of vertex `v`.
    pub fn valence(&self, v: usize) -> usize {
        self.rings[v].len()
    }

    /// Neighbour of `v` that lies `steps` counter-clockwise positions after `from` in its
    /// ring. Panics if `from` is not a neighbour of `v` (a topology bug, not user input).
    pub fn ring_after(&self, v: usize, from: usize, steps: usize) -> usize {
        let ring = &self.rings[v];
        let k = ring
            .iter()
            .position(|&x| x == from)
            .unwrap_or_else(|| panic!("vertex {from} is not a neighbour of {v}"));
        ring[(k + steps) % ring.len()]
    }

    /// Number of undirected edges.
    pub fn n_edges(&self) -> usize {
        self.rings.iter().map(|r| r.len()).sum::<usize>() / 2
    }

    /// One step of Loop subdivision: the refined topology and the sparse matrix `S`
    /// (fine x coarse) with `x_fine = S x_coarse`.
    ///
    /// Rules (Loop 1987): the vertex point of a coarse vertex of valence n is
    /// `(1 - n beta) v + beta sum(ring)` with `beta = (1/n)(5/8 - (3/8 + cos(2 pi/n)/4)^2)`;
    /// the edge point of edge (a, b) with opposite vertices c, d is `3/8(a+b) + 1/8(c+d)`.
    /// Coarse vertex `i` keeps index `i`; edge points follow. Each triangle `(a, b, c)` with
    /// edge points `ab, bc, ca` becomes `(a, ab, ca)`, `(ab, b, bc)`, `(ca, bc, c)`,
    /// `(ab, bc, ca)`, in that order (child `4 t + k`).
    pub fn subdivide(&self) -> (ControlMesh, CsrMatrix) {
        let nv = self.n_vertices();
        let mut triplets = Vec::new();
        for v in 0..nv {
            let n = self.valence(v);
            let beta = loop_beta(n);
            triplets.push((v, v, 1.0 - n as f64 * beta));
            for &w in self.ring(v) {
                triplets.push((v, w, beta));
            }
        }
        let mut edge_index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut next_index = nv;
        for v in 0..nv {
            for &a in self.ring(v) {
                if v < a {
                    edge_index.insert((v, a), next_index);
                    // Opposite vertices: the one after a and the one before a in the ring of v.
                    let c = self.ring_after(v, a, 1);
                    let d = self.ring_after(v, a, self.valence(v) - 1);
                    triplets.push((next_index, v, 0.375));
                    triplets.push((next_index, a, 0.375));
                    triplets.push((next_index, c, 0.125));
                    triplets.push((next_index, d, 0.125));
                    next_index += 1;
                }
            }
        }
        let edge = |a: usize, b: usize| edge_index[&(a.min(b), a.max(b))];
        let mut tris = Vec::with_capacity(4 * self.n_triangles());
        for &[a, b, c] in &self.triangles {
            let (ab, bc, ca) = (edge(a, b), edge(b, c), edge(c, a));
            tris.push([a, ab, ca]);
            tris.push([ab, b, bc]);
            tris.push([ca, bc, c]);
            tris.push([ab, bc, ca]);
        }
        let fine = ControlMesh::new(next_index, tris).expect("subdivision keeps a closed manifold");
        let s = CsrMatrix::from_triplets(next_index, nv, &triplets);
        (fine, s)
    }
}

/// Flattens points to `[x0, y0, z0, x1, ...]` (the layout of the dense operators).
pub fn flatten(v: &[Point]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// Inverse of [`flatten`].
pub fn unflatten(v: &[f64]) -> Vec<Point> {
    v.chunks_exact(3)
        .map(|c| Point::new(c[0], c[1], c[2]))
        .collect()
}

/// Loop's vertex weight `beta(n) = (1/n)(5/8 - (3/8 + cos(2 pi/n)/4)^2)` (1/16 for n = 6).
pub fn loop_beta(n: usize) -> f64 {
    let nf = n as f64;
    let c = 0.375 + 0.25 * (2.0 * std::f64::consts::PI / nf).cos();
    (0.625 - c * c) / nf
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosahedral_counts_and_valences() {
        for level in 0..=4 {
            let (mesh, pts) = ControlMesh::icosahedral(level);
            let p = 4usize.pow(level as u32);
            assert_eq!(mesh.n_triangles(), 20 * p);
            assert_eq!(mesh.n_vertices(), 10 * p + 2);
            assert_eq!(pts.len(), mesh.n_vertices());
            assert_eq!(mesh.n_edges(), 30 * p);
            let five = (0..mesh.n_vertices())
                .filter(|&v| mesh.valence(v) == 5)
                .count();
            let six = (0..mesh.n_vertices())
                .filter(|&v| mesh.valence(v) == 6)
                .count();
            assert_eq!(five, 12);
            assert_eq!(five + six, mesh.n_vertices());
        }
    }

    #[test]
    fn icosahedron_is_outward_oriented() {
        let (mesh, pts) = ControlMesh::icosahedron();
        for &[a, b, c] in mesh.triangles() {
            let n = (pts[b] - pts[a]).cross(&(pts[c] - pts[a]));
            assert!(n.dot(&(pts[a] + pts[b] + pts[c])) > 0.0);
        }
    }

    #[test]
    fn loop_weights() {
        assert!((loop_beta(6) - 1.0 / 16.0).abs() < 1e-15);
        assert!((loop_beta(3) - 3.0 / 16.0).abs() < 1e-15);
    }

    #[test]
    fn subdivision_rows_sum_to_one() {
        let (mesh, _) = ControlMesh::icosahedral(1);
        let (_, s) = mesh.subdivide();
        let ones = vec![1.0; mesh.n_vertices()];
        for v in s.mul_vec(&ones) {
            assert!((v - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn rejects_open_and_flipped_meshes() {
        let (mesh, _) = ControlMesh::icosahedron();
        let mut tris = mesh.triangles().to_vec();
        tris.pop();
        assert!(ControlMesh::new(12, tris.clone()).is_err());
        let mut flipped = mesh.triangles().to_vec();
        flipped[0].swap(1, 2);
        assert!(ControlMesh::new(12, flipped).is_err());
        assert!(ControlMesh::new(11, mesh.triangles().to_vec()).is_err());
    }
}
