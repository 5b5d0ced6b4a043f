//! Limit masks of Loop subdivision at the control vertices, and fitting control points to
//! prescribed limit positions.
//!
//! For a vertex `v` of valence `n` with counter-clockwise ring `v_0..v_{n-1}`:
//! limit position `(1 - n chi) v + chi sum v_k` with `chi = 1/(n + 3/(8 beta(n)))`
//! (n = 6: 1/2 and 1/12), and tangents `t_1 = sum cos(2 pi k/n) v_k`,
//! `t_2 = sum sin(2 pi k/n) v_k`, whose cross product `t_1 x t_2` points outward. The
//! tangents are exact in direction (they span the tangent plane), not parametric derivatives.

use crate::error::FitError;
use crate::linalg::{gmres, CsrMatrix, GmresParams};
use crate::mesh::{loop_beta, ControlMesh, Point};

/// Sparse maps from control points to limit positions and limit tangents at every vertex.
#[derive(Clone, Debug)]
pub struct LimitMasks {
    /// Limit positions: `x_limit = position * X`.
    pub position: CsrMatrix,
    /// First limit tangent mask.
    pub tangent1: CsrMatrix,
    /// Second limit tangent mask.
    pub tangent2: CsrMatrix,
}

/// Weight `chi(n) = 1/(n + 3/(8 beta(n)))` of each ring vertex in the limit position.
pub fn limit_chi(n: usize) -> f64 {
    1.0 / (n as f64 + 3.0 / (8.0 * loop_beta(n)))
}

impl LimitMasks {
    /// Builds the three masks for `mesh`.
    pub fn new(mesh: &ControlMesh) -> Self {
        let nv = mesh.n_vertices();
        let (mut p, mut t1, mut t2) = (Vec::new(), Vec::new(), Vec::new());
        for v in 0..nv {
            let ring = mesh.ring(v);
            let n = ring.len();
            let chi = limit_chi(n);
            p.push((v, v, 1.0 - n as f64 * chi));
            for (k, &w) in ring.iter().enumerate() {
                let angle = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                p.push((v, w, chi));
                t1.push((v, w, angle.cos()));
                t2.push((v, w, angle.sin()));
            }
        }
        Self {
            position: CsrMatrix::from_triplets(nv, nv, &p),
            tangent1: CsrMatrix::from_triplets(nv, nv, &t1),
            tangent2: CsrMatrix::from_triplets(nv, nv, &t2),
        }
    }

    /// Limit positions of all control vertices.
    pub fn positions(&self, ctrl: &[Point]) -> Vec<Point> {
        self.position.apply(ctrl)
    }

    /// Outward unit normals at the limit points of all control vertices.
    pub fn normals(&self, ctrl: &[Point]) -> Vec<Point> {
        let t1 = self.tangent1.apply(ctrl);
        let t2 = self.tangent2.apply(ctrl);
        t1.iter()
            .zip(&t2)
            .map(|(a, b)| a.cross(b).normalize())
            .collect()
    }

    /// Control points whose limit positions are `targets` (solves `L X = targets` by GMRES;
    /// `L` is well conditioned, its eigenvalues lying in about [1/4, 1]).
    pub fn fit(&self, targets: &[Point]) -> Result<Vec<Point>, FitError> {
        let n = self.position.nrows();
        if targets.len() != n {
            return Err(FitError::WrongCount {
                got: targets.len(),
                expected: n,
            });
        }
        let params = GmresParams {
            rel_tol: 1e-14,
            ..GmresParams::default()
        };
        let mut out = vec![Point::zeros(); n];
        for c in 0..3 {
            let b: Vec<f64> = targets.iter().map(|p| p[c]).collect();
            let mut x = b.clone();
            let op = |x: &[f64], y: &mut [f64]| y.copy_from_slice(&self.position.mul_vec(x));
            gmres(op, &b, &mut x, &params).map_err(FitError::Solver)?;
            for (o, xi) in out.iter_mut().zip(&x) {
                o[c] = *xi;
            }
        }
        Ok(out)
    }
}
