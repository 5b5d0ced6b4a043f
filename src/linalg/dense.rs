//! Dense matrices and their LU factorisation. This is the only module that touches faer
//! (its API moves between versions): everything else sees `DenseMatrix` and `DenseLu`.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatMut, MatRef};

/// A dense real matrix, row-major access through `get`/`set`, stored by faer.
#[derive(Clone, Debug)]
pub struct DenseMatrix {
    m: Mat<f64>,
}

/// LU factorisation with partial pivoting of a square [`DenseMatrix`].
#[derive(Debug)]
pub struct DenseLu {
    lu: faer::linalg::solvers::PartialPivLu<f64>,
    n: usize,
}

impl DenseMatrix {
    /// The `nrows x ncols` zero matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self {
            m: Mat::zeros(nrows, ncols),
        }
    }

    /// Builds from a function of `(row, col)`.
    pub fn from_fn(nrows: usize, ncols: usize, f: impl FnMut(usize, usize) -> f64) -> Self {
        Self {
            m: Mat::from_fn(nrows, ncols, f),
        }
    }

    /// Builds from row-major data.
    pub fn from_row_major(nrows: usize, ncols: usize, data: &[f64]) -> Self {
        assert_eq!(
            data.len(),
            nrows * ncols,
            "row-major data of {} for {nrows} x {ncols}",
            data.len()
        );
        Self {
            m: MatRef::from_row_major_slice(data, nrows, ncols).to_owned(),
        }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.m.nrows()
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.m.ncols()
    }

    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.m[(i, j)]
    }

    /// Sets entry `(i, j)`.
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.m[(i, j)] = v;
    }

    /// `y = A x`.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        assert_eq!(
            x.len(),
            self.ncols(),
            "vector of {} for {} columns",
            x.len(),
            self.ncols()
        );
        let y = &self.m * MatRef::from_column_major_slice(x, x.len(), 1);
        (0..self.nrows()).map(|i| y[(i, 0)]).collect()
    }

    /// `A B`.
    pub fn matmul(&self, other: &DenseMatrix) -> DenseMatrix {
        assert_eq!(
            self.ncols(),
            other.nrows(),
            "product of {} x {} and {} x {}",
            self.nrows(),
            self.ncols(),
            other.nrows(),
            other.ncols()
        );
        DenseMatrix {
            m: &self.m * &other.m,
        }
    }

    /// The entries in row-major order.
    pub fn to_row_major(&self) -> Vec<f64> {
        let (r, c) = (self.nrows(), self.ncols());
        let mut out = vec![0.0; r * c];
        MatMut::from_row_major_slice_mut(&mut out, r, c).copy_from(&self.m);
        out
    }

    /// LU factorisation with partial pivoting (square matrices only).
    pub fn lu(&self) -> DenseLu {
        assert_eq!(
            self.nrows(),
            self.ncols(),
            "LU of a {} x {} matrix",
            self.nrows(),
            self.ncols()
        );
        DenseLu {
            lu: self.m.partial_piv_lu(),
            n: self.nrows(),
        }
    }
}

/// `C <- C + alpha A B` for row-major `A` (`m x k`), `B` (`k x n`) and `C` (`m x n`), read
/// and written in place (blocked, parallel in faer).
pub fn gemm_row_major(
    c: &mut [f64],
    alpha: f64,
    a: &[f64],
    b: &[f64],
    (m, k, n): (usize, usize, usize),
) {
    assert!(
        a.len() == m * k && b.len() == k * n && c.len() == m * n,
        "gemm of {} x {} and {} x {} into {}",
        m,
        k,
        k,
        n,
        c.len()
    );
    faer::linalg::matmul::matmul(
        MatMut::from_row_major_slice_mut(c, m, n),
        faer::Accum::Add,
        MatRef::from_row_major_slice(a, m, k),
        MatRef::from_row_major_slice(b, k, n),
        alpha,
        faer::get_global_parallelism(),
    );
}

impl DenseLu {
    /// LU factorisation of the `n x n` matrix given by its row-major entries, read in
    /// place (one copy, into the factors).
    pub fn from_row_major(n: usize, data: &[f64]) -> Self {
        assert_eq!(
            data.len(),
            n * n,
            "row-major data of {} for {n} x {n}",
            data.len()
        );
        DenseLu {
            lu: MatRef::from_row_major_slice(data, n, n).partial_piv_lu(),
            n,
        }
    }

    /// Solves `A x = b` in place (`b` becomes `x`), without allocating a matrix.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        assert_eq!(
            b.len(),
            self.n,
            "right-hand side of {} for order {}",
            b.len(),
            self.n
        );
        self.lu
            .solve_in_place(MatMut::from_column_major_slice_mut(b, self.n, 1));
    }

    /// Solves `A X = B` for the `ncols` columns of the row-major `n x ncols` matrix `B`,
    /// returning `X` row-major (blocked, parallel in faer).
    pub fn solve_row_major(&self, b: &[f64], ncols: usize) -> Vec<f64> {
        assert_eq!(
            b.len(),
            self.n * ncols,
            "right-hand side of {} entries for order {} and {ncols} columns",
            b.len(),
            self.n
        );
        let mut x = MatRef::from_row_major_slice(b, self.n, ncols).to_owned();
        self.lu.solve_in_place(&mut x);
        DenseMatrix { m: x }.to_row_major()
    }

    /// Solves `A x = b` (lengths checked by [`Self::solve_in_place`]).
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = b.to_vec();
        self.solve_in_place(&mut x);
        x
    }

    /// Solves `A X = B` for every column of `B` at once (blocked, parallel in faer).
    pub fn solve_matrix(&self, b: &DenseMatrix) -> DenseMatrix {
        assert_eq!(
            b.nrows(),
            self.n,
            "right-hand side of {} rows for order {}",
            b.nrows(),
            self.n
        );
        DenseMatrix {
            m: self.lu.solve(&b.m),
        }
    }

    /// Order of the factorised matrix.
    pub fn order(&self) -> usize {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_a_small_system() {
        let a = DenseMatrix::from_row_major(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, -1.0, 0.0, 2.0, 5.0]);
        let x = [1.0, -2.0, 0.5];
        let b = a.mul_vec(&x);
        let y = a.lu().solve(&b);
        for (p, q) in x.iter().zip(&y) {
            assert!((p - q).abs() < 1e-14);
        }
    }

    #[test]
    fn matrix_solve_matches_column_solves_and_row_major_round_trips() {
        let data = [4.0, 1.0, 0.0, 1.0, 3.0, -1.0, 0.0, 2.0, 5.0];
        let a = DenseMatrix::from_row_major(3, 3, &data);
        assert_eq!(a.to_row_major(), data.to_vec());
        let b = DenseMatrix::from_fn(3, 2, |i, j| (i + 2 * j) as f64 - 1.0);
        let lu = a.lu();
        let x = lu.solve_matrix(&b);
        for j in 0..2 {
            let col: Vec<f64> = (0..3).map(|i| b.get(i, j)).collect();
            let xj = lu.solve(&col);
            for (i, xij) in xj.iter().enumerate() {
                assert!((x.get(i, j) - xij).abs() < 1e-14);
            }
        }
        let b_rows = b.to_row_major();
        let x_rows = lu.solve_row_major(&b_rows, 2);
        assert_eq!(x_rows, x.to_row_major());
    }

    #[test]
    fn gemm_accumulates_a_row_major_product() {
        // [1 2 3; 4 5 6] [1 0; 0 1; 1 1] = [4 5; 10 11]; C = [1 1; 1 1] - 2 A B.
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [1.0; 4];
        gemm_row_major(&mut c, -2.0, &a, &b, (2, 3, 2));
        assert_eq!(c, [-7.0, -9.0, -19.0, -21.0]);
    }

    #[test]
    fn lu_from_row_major_data_solves_exactly() {
        // A x = b with x = (1, -2, 0.5) and A non-symmetric (row-major order matters).
        let data = [2.0, 1.0, 0.0, 4.0, -6.0, 0.0, -2.0, 7.0, 2.0];
        let b = [0.0, 16.0, -15.0];
        let lu = DenseLu::from_row_major(3, &data);
        let mut x = b.to_vec();
        lu.solve_in_place(&mut x);
        for (p, q) in x.iter().zip(&[1.0, -2.0, 0.5]) {
            assert!((p - q).abs() < 1e-14, "{x:?}");
        }
        assert_eq!(lu.order(), 3);
    }
}
