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

use super::{MembraneError, MembraneQuadrature};
use crate::linalg::{CsrMatrix, SparseCholesky};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// Assembled and factorised mass matrix of one geometry.
#[derive(Clone, Debug)]
pub struct MassMatrix {
    matrix: CsrMatrix,
    factor: SparseCholesky,
}

/// Dense blocks of `sum_q w_q J_q a_k(q) N_i N_j` per element, `K` weights at once
/// (`[a_0, .., a_K-1] = weight(flat, point)`, flat order of `pts`): the element's control
/// points and, row-major over their pairs, the `K` values.
type ElementBlock<'a, const K: usize> = (&'a [usize], Vec<[f64; K]>);

fn element_blocks<'a, const K: usize>(
    quad: &'a MembraneQuadrature,
    pts: &[(SurfacePoint, f64)],
    weight: impl Fn(usize, &SurfacePoint) -> [f64; K] + Sync,
) -> Vec<ElementBlock<'a, K>> {
    quad.tabulation()
        .elements
        .par_iter()
        .enumerate()
        .map(|(e, row)| {
            let (idx, slots) = quad.element_slots(e);
            let m = idx.len();
            let mut dense = vec![[0.0; K]; m * m];
            for (k, (q, slots)) in row.iter().zip(slots).enumerate() {
                let flat = quad.offset(e) + k;
                let (p, wj) = &pts[flat];
                let a = weight(flat, p);
                let b = &q.basis;
                for (r, &sr) in slots.iter().enumerate() {
                    let vr = wj * b.value[r];
                    for (c, &sc) in slots.iter().enumerate() {
                        let v = vr * b.value[c];
                        for (cell, ak) in dense[sr * m + sc].iter_mut().zip(&a) {
                            *cell += v * ak;
                        }
                    }
                }
            }
            (idx, dense)
        })
        .collect()
}

/// The mass matrix `M_ij = sum_q w_q J_q N_i N_j` (every pair of control points sharing an
/// element stored, even where the sum is zero: the pattern of [`weighted_masses`]).
fn assemble_mass(quad: &MembraneQuadrature, ctrl: &[Point]) -> Result<CsrMatrix, MembraneError> {
    let pts = quad.points(ctrl)?;
    let all: Vec<(usize, usize, f64)> = element_blocks(quad, &pts, |_, _| [1.0])
        .into_iter()
        .flat_map(|(idx, dense)| {
            let m = idx.len();
            (0..m * m).map(move |rc| (idx[rc / m], idx[rc % m], dense[rc][0]))
        })
        .collect();
    Ok(CsrMatrix::from_triplets(
        quad.n_control(),
        quad.n_control(),
        &all,
    ))
}

/// `K` weighted mass matrices `sum_q w_q J_q a_k(q) N_i N_j` (`[a_0, .., a_K-1] =
/// weight(flat, point)`) on the sparsity pattern of the mass matrix `pattern` of the same
/// surface, in one pass over the quadrature points (element contributions summed in
/// element order, as in the mass matrix). Used for the weak normal operator of
/// [`super::sliding`] (weights: the components of the normal).
pub(crate) fn weighted_masses<const K: usize>(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    pattern: &CsrMatrix,
    weight: impl Fn(usize, &SurfacePoint) -> [f64; K] + Sync,
) -> Result<[CsrMatrix; K], MembraneError> {
    let pts = quad.points(ctrl)?;
    let mut values = vec![vec![0.0; pattern.nnz()]; K];
    for (idx, dense) in element_blocks(quad, &pts, weight) {
        let m = idx.len();
        for (rc, cell) in dense.iter().enumerate() {
            let pos = pattern
                .position(idx[rc / m], idx[rc % m])
                .expect("pairs of control points sharing an element are in the mass pattern");
            for (v, c) in values.iter_mut().zip(cell) {
                v[pos] += c;
            }
        }
    }
    let mut values = values.into_iter();
    Ok(std::array::from_fn(|_| {
        pattern.with_values(values.next().expect("K value arrays"))
    }))
}

impl MassMatrix {
    /// Assembles and factorises `M` on the surface with control points `ctrl`.
    pub fn new(quad: &MembraneQuadrature, ctrl: &[Point]) -> Result<Self, MembraneError> {
        let matrix = assemble_mass(quad, ctrl)?;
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

    /// Solves `M X = B` in place for the `k` scalar fields that are the columns of the
    /// row-major `n x k` matrix `b` (row `i`: the `k` values at control point `i`), each
    /// column bit for bit [`Self::solve_scalar`] of it
    /// ([`crate::linalg::SparseCholesky::solve_rows_in_place`]).
    ///
    /// # Panics
    /// If `b.len() != dim() * k`.
    pub fn solve_rows_in_place(&self, b: &mut [f64], k: usize) {
        self.factor.solve_rows_in_place(b, k);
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
