//! The consistent mass matrix `M_ij = int_S N_i N_j dS` of the Loop basis on the current
//! surface, and the force density `f = sum_i q_i N_i` from nodal forces, `M q = F`.
//!
//! `M` is sparse (two control points interact when their supports, the two-rings, share an
//! element) and SPD. It is assembled with the membrane quadrature and factorised once per
//! geometry by the envelope Cholesky of [`crate::linalg::cholesky`] (reverse Cuthill-McKee
//! ordering); each solve then costs `O(n^1.5)`.
//!
//! `M q = F` is the L2 projection: if `F_i = int_S f N_i dS` for some field `f`, then
//! `sum q_i N_i` is the best approximation of `f` in the Loop space.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::{local_slots, MembraneError, MembraneQuadrature};
use crate::linalg::{CsrMatrix, SparseCholesky};
use crate::mesh::Point;

/// Assembled and factorised mass matrix of one geometry.
#[derive(Clone, Debug)]
pub struct MassMatrix {
    matrix: CsrMatrix,
    factor: SparseCholesky,
}

/// Assembles `sum_q w_q J_q a(q) N_i N_j` over all quadrature points, with an optional
/// per-point scalar weight `a` (flat order); `None` gives the mass matrix.
pub(crate) fn weighted_mass(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    weight: Option<&[f64]>,
) -> Result<CsrMatrix, MembraneError> {
    let pts = quad.points(ctrl)?;
    let tab = quad.tabulation();
    let n = quad.n_control();
    let triplets: Vec<Vec<(usize, usize, f64)>> = tab
        .elements
        .par_iter()
        .enumerate()
        .map(|(e, row)| {
            let mut idx: Vec<usize> = Vec::new();
            let slots: Vec<Vec<usize>> = row
                .iter()
                .map(|q| local_slots(&mut idx, &q.basis.indices))
                .collect();
            let m = idx.len();
            let mut dense = vec![0.0; m * m];
            for (k, (q, slots)) in row.iter().zip(&slots).enumerate() {
                let flat = quad.offset(e) + k;
                let wj = pts[flat].1 * weight.map_or(1.0, |a| a[flat]);
                let b = &q.basis;
                for (r, &sr) in slots.iter().enumerate() {
                    let vr = wj * b.value[r];
                    for (c, &sc) in slots.iter().enumerate() {
                        dense[sr * m + sc] += vr * b.value[c];
                    }
                }
            }
            let mut local = Vec::with_capacity(m * m);
            for r in 0..m {
                for c in 0..m {
                    local.push((idx[r], idx[c], dense[r * m + c]));
                }
            }
            local
        })
        .collect();
    let all: Vec<(usize, usize, f64)> = triplets.into_iter().flatten().collect();
    Ok(CsrMatrix::from_triplets(n, n, &all))
}

impl MassMatrix {
    /// Assembles and factorises `M` on the surface with control points `ctrl`.
    pub fn new(quad: &MembraneQuadrature, ctrl: &[Point]) -> Result<Self, MembraneError> {
        let matrix = weighted_mass(quad, ctrl, None)?;
        // Exact symmetry: average with the transpose (assembly rounding differs by ulps).
        let t = matrix.transpose();
        let sym: Vec<(usize, usize, f64)> = (0..matrix.nrows())
            .flat_map(|i| {
                let t = &t;
                matrix
                    .row(i)
                    .map(move |(j, v)| (i, j, 0.5 * (v + t.get(i, j))))
            })
            .collect();
        let matrix = CsrMatrix::from_triplets(matrix.nrows(), matrix.ncols(), &sym);
        let factor = SparseCholesky::new(&matrix)?;
        Ok(Self { matrix, factor })
    }

    /// The matrix.
    pub fn matrix(&self) -> &CsrMatrix {
        &self.matrix
    }

    /// Dimension (number of control points).
    pub fn dim(&self) -> usize {
        self.matrix.nrows()
    }

    /// `M x` for vector coefficients.
    pub fn apply(&self, x: &[Point]) -> Vec<Point> {
        self.matrix.apply(x)
    }

    /// Solves `M q = F` (force density from nodal forces, or any L2 projection).
    ///
    /// # Panics
    /// If `rhs.len() != dim()`.
    pub fn solve(&self, rhs: &[Point]) -> Vec<Point> {
        self.factor.solve::<Vector3<f64>>(rhs)
    }

    /// Solves `M x = b` for a scalar field.
    pub fn solve_scalar(&self, rhs: &[f64]) -> Vec<f64> {
        self.factor.solve::<f64>(rhs)
    }

    /// The force density coefficients `q = M^-1 F` of nodal forces `F`
    /// (checked length).
    pub fn force_density(&self, forces: &[Point]) -> Result<Vec<Point>, MembraneError> {
        if forces.len() != self.dim() {
            return Err(MembraneError::WrongFieldLength {
                what: "nodal forces",
                got: forces.len(),
                expected: self.dim(),
            });
        }
        Ok(self.solve(forces))
    }
}
