//! Sparse Cholesky factorisation `P A P^T = L L^T` of a symmetric positive definite matrix,
//! in envelope (profile) storage after a reverse Cuthill-McKee ordering `P`.
//!
//! Envelope storage keeps, for every row `i` of the permuted matrix `B = P A P^T`, the
//! entries `L_ij` for `first(i) <= j <= i`, where `first(i)` is the column of the first
//! nonzero of row `i` of `B`. Cholesky fill never leaves the envelope, so the factorisation
//! is exact (no dropping). Cost: `sum_i (i - first(i))^2` flops to factorise and
//! `2 sum_i (i - first(i))` per solve. For the mass matrix of a Loop surface on the
//! refined icosahedron the reverse Cuthill-McKee envelope is a band of width `O(sqrt n)`,
//! so factorising costs `O(n^2)` and a solve `O(n^1.5)`, far below dense Cholesky.
//!
//! Row-oriented (bordering) algorithm: for `i = 0..n`, for `j = first(i)..i`,
//! `L_ij = (B_ij - sum_{k = max(first(i), first(j))}^{j-1} L_ik L_jk) / L_jj`, then
//! `L_ii = sqrt(B_ii - sum_{k<i} L_ik^2)`; a pivot `<= 0` (or not finite) means that `A` is
//! not positive definite and is reported with its row and value.

use std::collections::VecDeque;

use thiserror::Error;

use super::CsrMatrix;

/// Failure of [`SparseCholesky::new`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CholeskyError {
    /// The matrix is not square.
    #[error("Cholesky needs a square matrix, got {nrows} x {ncols}")]
    NotSquare { nrows: usize, ncols: usize },
    /// `A_ij != A_ji` beyond the tolerance.
    #[error("matrix is not symmetric: A[{row}][{col}] = {a_ij:e} but A[{col}][{row}] = {a_ji:e} (allowed relative asymmetry {tol:e})")]
    NotSymmetric {
        row: usize,
        col: usize,
        a_ij: f64,
        a_ji: f64,
        tol: f64,
    },
    /// A non-positive (or non-finite) pivot: the matrix is not positive definite.
    #[error("matrix is not positive definite: pivot {pivot:e} at original row {row} (must be > 0 and finite)")]
    NotPositiveDefinite { row: usize, pivot: f64 },
}

/// Envelope Cholesky factor of a sparse SPD matrix (see the module documentation).
#[derive(Debug, Clone)]
pub struct SparseCholesky {
    n: usize,
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// First stored column of each (permuted) row.
    first: Vec<usize>,
    /// Start of each row in `values`; row `i` holds columns `first[i]..=i`.
    start: Vec<usize>,
    values: Vec<f64>,
}

/// Relative asymmetry `|A_ij - A_ji| / max|A|` accepted by [`SparseCholesky::new`]
/// (assembled matrices are symmetric up to the rounding of their assembly).
pub const SYMMETRY_TOL: f64 = 1e-12;

impl SparseCholesky {
    /// Orders (reverse Cuthill-McKee) and factorises the SPD matrix `a`. Only the lower
    /// triangle (after permutation) is read; the upper one is checked for symmetry.
    ///
    /// # Errors
    /// [`CholeskyError::NotSquare`], [`CholeskyError::NotSymmetric`] (relative tolerance
    /// [`SYMMETRY_TOL`]) or [`CholeskyError::NotPositiveDefinite`].
    pub fn new(a: &CsrMatrix) -> Result<Self, CholeskyError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(CholeskyError::NotSquare {
                nrows: n,
                ncols: a.ncols(),
            });
        }
        let scale = a.values().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            for (j, v) in a.row(i) {
                let t = a.get(j, i);
                if (v - t).abs() > SYMMETRY_TOL * scale {
                    return Err(CholeskyError::NotSymmetric {
                        row: i,
                        col: j,
                        a_ij: v,
                        a_ji: t,
                        tol: SYMMETRY_TOL,
                    });
                }
            }
        }
        let perm = reverse_cuthill_mckee(a);
        let mut inv = vec![0usize; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        // Envelope of the permuted matrix.
        let mut first: Vec<usize> = (0..n).collect();
        for (new, &old) in perm.iter().enumerate() {
            for (j, _) in a.row(old) {
                first[new] = first[new].min(inv[j]);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for i in 0..n {
            start.push(start[i] + (i - first[i] + 1));
        }
        let mut values = vec![0.0; start[n]];
        for (new, &old) in perm.iter().enumerate() {
            for (j, v) in a.row(old) {
                let jn = inv[j];
                if jn <= new {
                    values[start[new] + jn - first[new]] = v;
                }
            }
        }
        // Bordering factorisation, row by row.
        for i in 0..n {
            let fi = first[i];
            let row_i = start[i];
            for j in fi..i {
                let fj = first[j];
                let row_j = start[j];
                let k0 = fi.max(fj);
                let mut s = values[row_i + j - fi];
                for k in k0..j {
                    s -= values[row_i + k - fi] * values[row_j + k - fj];
                }
                values[row_i + j - fi] = s / values[row_j + j - fj];
            }
            let mut d = values[row_i + i - fi];
            for k in fi..i {
                let l = values[row_i + k - fi];
                d -= l * l;
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(CholeskyError::NotPositiveDefinite {
                    row: perm[i],
                    pivot: d,
                });
            }
            values[row_i + i - fi] = d.sqrt();
        }
        Ok(Self {
            n,
            perm,
            first,
            start,
            values,
        })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of stored entries of `L` (the envelope size).
    pub fn envelope_size(&self) -> usize {
        self.values.len()
    }

    /// Solves `A x = b` in place for any value type forming a real vector space (`f64`,
    /// `nalgebra::Vector3<f64>`: several right-hand sides at once).
    ///
    /// # Panics
    /// If `b.len() != dim()`.
    pub fn solve_in_place<T>(&self, b: &mut [T])
    where
        T: Copy
            + Default
            + std::ops::Sub<Output = T>
            + std::ops::Mul<f64, Output = T>
            + std::ops::SubAssign,
    {
        assert_eq!(
            b.len(),
            self.n,
            "SparseCholesky::solve: right-hand side has length {} but the matrix is {} x {}",
            b.len(),
            self.n,
            self.n
        );
        let mut y: Vec<T> = self.perm.iter().map(|&old| b[old]).collect();
        // L y = Pb.
        for i in 0..self.n {
            let fi = self.first[i];
            let row = &self.values[self.start[i]..self.start[i + 1]];
            let mut s = y[i];
            for k in fi..i {
                s -= y[k] * row[k - fi];
            }
            y[i] = s * (1.0 / row[i - fi]);
        }
        // L^T x = y (column-oriented sweep over the rows of L).
        for i in (0..self.n).rev() {
            let fi = self.first[i];
            let row = &self.values[self.start[i]..self.start[i + 1]];
            let xi = y[i] * (1.0 / row[i - fi]);
            y[i] = xi;
            for k in fi..i {
                let upd = xi * row[k - fi];
                y[k] -= upd;
            }
        }
        for (new, &old) in self.perm.iter().enumerate() {
            b[old] = y[new];
        }
    }

    /// Solves `A x = b`, returning `x`.
    pub fn solve<T>(&self, b: &[T]) -> Vec<T>
    where
        T: Copy
            + Default
            + std::ops::Sub<Output = T>
            + std::ops::Mul<f64, Output = T>
            + std::ops::SubAssign,
    {
        let mut x = b.to_vec();
        self.solve_in_place(&mut x);
        x
    }
}

impl SparseCholesky {
    /// Solves `A X = B` in place for the `k` columns of the row-major `n x k` matrix `b`
    /// (row `i` holds the `k` right-hand-side values of unknown `i`). The columns are
    /// solved in parallel blocks of [`ROWS_BLOCK`], each with the operations of
    /// [`Self::solve_in_place`] in the same order, so that every column is bit for bit its
    /// own [`Self::solve_in_place`]; the inner loops run along a block's contiguous
    /// columns instead of one right-hand side at a time.
    ///
    /// # Panics
    /// If `b.len() != dim() * k`.
    pub fn solve_rows_in_place(&self, b: &mut [f64], k: usize) {
        use rayon::prelude::*;
        let n = self.n;
        assert_eq!(
            b.len(),
            n * k,
            "SparseCholesky::solve_rows_in_place: {} values for {n} rows of {k} columns",
            b.len()
        );
        if k == 0 {
            return;
        }
        let blocks: Vec<(usize, Vec<f64>)> = (0..k)
            .step_by(ROWS_BLOCK)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|c0| {
                let m = ROWS_BLOCK.min(k - c0);
                // y = P b for the columns c0..c0 + m, row-major n x m.
                let mut y = vec![0.0; n * m];
                for (new, &old) in self.perm.iter().enumerate() {
                    y[new * m..(new + 1) * m].copy_from_slice(&b[old * k + c0..old * k + c0 + m]);
                }
                let mut s = vec![0.0; m];
                // L y = Pb.
                for i in 0..n {
                    let fi = self.first[i];
                    let row = &self.values[self.start[i]..self.start[i + 1]];
                    s.copy_from_slice(&y[i * m..(i + 1) * m]);
                    for kk in fi..i {
                        let l = row[kk - fi];
                        let yk = &y[kk * m..(kk + 1) * m];
                        s.iter_mut().zip(yk).for_each(|(a, &v)| *a -= v * l);
                    }
                    let inv = 1.0 / row[i - fi];
                    y[i * m..(i + 1) * m]
                        .iter_mut()
                        .zip(&s)
                        .for_each(|(a, &v)| *a = v * inv);
                }
                // L^T x = y.
                for i in (0..n).rev() {
                    let fi = self.first[i];
                    let row = &self.values[self.start[i]..self.start[i + 1]];
                    let inv = 1.0 / row[i - fi];
                    let (head, tail) = y.split_at_mut(i * m);
                    let xi = &mut tail[..m];
                    xi.iter_mut().for_each(|a| *a *= inv);
                    for kk in fi..i {
                        let l = row[kk - fi];
                        head[kk * m..(kk + 1) * m]
                            .iter_mut()
                            .zip(xi.iter())
                            .for_each(|(a, &v)| *a -= v * l);
                    }
                }
                (c0, y)
            })
            .collect();
        for (c0, y) in blocks {
            let m = y.len() / n;
            for (new, &old) in self.perm.iter().enumerate() {
                b[old * k + c0..old * k + c0 + m].copy_from_slice(&y[new * m..(new + 1) * m]);
            }
        }
    }
}

/// Columns per block of [`SparseCholesky::solve_rows_in_place`] (a block of a level-3
/// mass matrix, 642 rows, is 0.3 MB: it stays in the L2 cache).
pub const ROWS_BLOCK: usize = 64;

/// Reverse Cuthill-McKee ordering of the graph of `a` (`perm[new] = old`): breadth-first
/// from a pseudo-peripheral vertex of each connected component, neighbours in increasing
/// degree, then reversed. Reduces the envelope of a sparse symmetric matrix.
pub fn reverse_cuthill_mckee(a: &CsrMatrix) -> Vec<usize> {
    let n = a.nrows();
    let degree: Vec<usize> = (0..n)
        .map(|i| a.row(i).filter(|&(j, _)| j != i).count())
        .collect();
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let bfs_levels = |root: usize| -> (usize, usize) {
        // Returns (eccentricity, a vertex of the last level with minimum degree).
        let mut level = vec![usize::MAX; n];
        level[root] = 0;
        let mut queue = VecDeque::from([root]);
        let mut last = root;
        while let Some(v) = queue.pop_front() {
            for (w, _) in a.row(v) {
                if level[w] == usize::MAX {
                    level[w] = level[v] + 1;
                    queue.push_back(w);
                    if level[w] > level[last]
                        || (level[w] == level[last] && degree[w] < degree[last])
                    {
                        last = w;
                    }
                }
            }
        }
        (level[last], last)
    };
    for seed in 0..n {
        if visited[seed] {
            continue;
        }
        // Pseudo-peripheral root (George-Liu): move to the far end while eccentricity grows.
        let mut root = seed;
        let (mut ecc, mut far) = bfs_levels(root);
        for _ in 0..8 {
            let (e2, f2) = bfs_levels(far);
            if e2 <= ecc {
                break;
            }
            root = far;
            ecc = e2;
            far = f2;
        }
        let _ = ecc;
        visited[root] = true;
        let mut queue = VecDeque::from([root]);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            let mut next: Vec<usize> = a.row(v).map(|(w, _)| w).filter(|&w| !visited[w]).collect();
            next.sort_by_key(|&w| (degree[w], w));
            for w in next {
                visited[w] = true;
                queue.push_back(w);
            }
        }
    }
    order.reverse();
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// 2D five-point Laplacian on a `m x m` grid plus `shift * I` (SPD for shift > -lambda_min).
    fn laplacian(m: usize, shift: f64) -> CsrMatrix {
        let id = |i: usize, j: usize| i * m + j;
        let mut t = Vec::new();
        for i in 0..m {
            for j in 0..m {
                t.push((id(i, j), id(i, j), 4.0 + shift));
                if i > 0 {
                    t.push((id(i, j), id(i - 1, j), -1.0));
                }
                if i + 1 < m {
                    t.push((id(i, j), id(i + 1, j), -1.0));
                }
                if j > 0 {
                    t.push((id(i, j), id(i, j - 1), -1.0));
                }
                if j + 1 < m {
                    t.push((id(i, j), id(i, j + 1), -1.0));
                }
            }
        }
        CsrMatrix::from_triplets(m * m, m * m, &t)
    }

    #[test]
    fn the_row_solve_is_each_column_solved_alone() {
        // 150 columns: two full blocks and a partial one.
        let a = laplacian(9, 0.3);
        let ch = SparseCholesky::new(&a).unwrap();
        let (n, k) = (ch.dim(), 150);
        let b: Vec<f64> = (0..n * k).map(|t| ((t * 37 % 101) as f64).sin()).collect();
        let mut x = b.clone();
        ch.solve_rows_in_place(&mut x, k);
        for c in 0..k {
            let col: Vec<f64> = (0..n).map(|i| b[i * k + c]).collect();
            let alone = ch.solve(&col);
            for i in 0..n {
                assert_eq!(
                    x[i * k + c].to_bits(),
                    alone[i].to_bits(),
                    "column {c}, row {i}"
                );
            }
        }
        // And it solves: |A x - b| at rounding for a column.
        let col: Vec<f64> = (0..n).map(|i| x[i * k + 7]).collect();
        let r = a.mul_vec(&col);
        let err = (0..n)
            .map(|i| (r[i] - b[i * k + 7]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "residual {err:e}");
    }

    #[test]
    fn solves_spd_system_to_rounding() {
        let a = laplacian(17, 0.01);
        let chol = SparseCholesky::new(&a).unwrap();
        let x_true: Vec<f64> = (0..a.nrows())
            .map(|i| ((i * 7919) % 113) as f64 - 56.0)
            .collect();
        let b = a.mul_vec(&x_true);
        let x = chol.solve(&b);
        let err = x
            .iter()
            .zip(&x_true)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let xmax = x_true.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Condition number of the shifted Laplacian ~ 8/0.0x ~ 1e2..1e3: error ~ cond * eps.
        assert!(err / xmax < 1e-11, "relative error {err:e}");
        // Vector right-hand sides give the same as three scalar solves.
        let bv: Vec<Vector3<f64>> = b.iter().map(|&v| Vector3::new(v, 2.0 * v, -v)).collect();
        let xv = chol.solve(&bv);
        for (xi, xs) in xv.iter().zip(&x) {
            assert_eq!(xi.x, *xs);
        }
        // RCM keeps the envelope of a grid graph at about m per row (natural order: 2m).
        assert!(chol.envelope_size() <= 2 * 17 * a.nrows());
    }

    #[test]
    fn rejects_indefinite_and_asymmetric() {
        let a = laplacian(5, -5.0); // 4 - 5 < 0 on the diagonal: indefinite
        match SparseCholesky::new(&a) {
            Err(CholeskyError::NotPositiveDefinite { pivot, .. }) => assert!(pivot <= 0.0),
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
        let b = CsrMatrix::from_triplets(2, 2, &[(0, 0, 2.0), (0, 1, 1.0), (1, 1, 2.0)]);
        assert!(matches!(
            SparseCholesky::new(&b),
            Err(CholeskyError::NotSymmetric { .. })
        ));
    }
}
