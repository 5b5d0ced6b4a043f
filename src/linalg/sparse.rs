//! Compressed sparse row (CSR) matrices with `f64` entries.
//!
//! A [`CsrMatrix`] `A` of size `nrows × ncols` stores, for each row `i`, the
//! column indices `col_idx[row_ptr[i]..row_ptr[i + 1]]` (strictly increasing)
//! and the matching `values`. Invariants (established by every constructor and
//! relied upon by every method): `row_ptr.len() == nrows + 1`, `row_ptr[0] == 0`,
//! `row_ptr` non-decreasing, `row_ptr[nrows] == col_idx.len() == values.len()`,
//! every column index `< ncols`, no duplicate columns within a row, all values
//! finite.
//!
//! Besides scalar matrix–vector products the matrix acts on vectors of any
//! value type `T` that forms a real vector space (`T: Copy + Default +
//! Add<Output = T> + Mul<f64, Output = T>`, with `T::default()` the zero), e.g.
//! `nalgebra::Vector3<f64>`: `y_i = Σ_j x_j · A_ij`, which is how a subdivision
//! or limit-evaluation matrix maps control points to limit points.
//!
//! # Error policy
//!
//! Every fallible operation comes in two forms:
//!
//! * `try_*` ([`CsrMatrix::try_from_triplets`], [`CsrMatrix::try_matmul`])
//!   returns [`SparseError`], naming the offending triplet or the two shapes —
//!   use it for data that comes from users or files;
//! * the plain form ([`CsrMatrix::from_triplets`], [`CsrMatrix::matmul`])
//!   panics with the same message — for matrices assembled by the library's own
//!   topology code, where a bad index is a bug.
//!
//! The matrix–vector products are hot paths and panic on a length mismatch,
//! with both sizes in the message (see each method's `# Panics`); so does
//! [`CsrMatrix::get`] for an index outside the matrix.

use std::ops::{Add, Mul};
use thiserror::Error;

/// Errors from building or combining sparse matrices.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SparseError {
    /// A triplet refers to a position outside the matrix.
    #[error(
        "triplet #{index} = ({row}, {col}) lies outside the {nrows} x {ncols} matrix \
         (allowed rows 0..{nrows}, columns 0..{ncols})"
    )]
    IndexOutOfBounds {
        /// Position of the offending triplet in the input slice.
        index: usize,
        /// Its row index.
        row: usize,
        /// Its column index.
        col: usize,
        /// Number of rows of the matrix.
        nrows: usize,
        /// Number of columns of the matrix.
        ncols: usize,
    },
    /// A triplet carries a NaN or infinite value.
    #[error(
        "triplet #{index} = ({row}, {col}) has non-finite value {value} (entries must be finite)"
    )]
    NonFiniteValue {
        /// Position of the offending triplet in the input slice.
        index: usize,
        /// Its row index.
        row: usize,
        /// Its column index.
        col: usize,
        /// The value.
        value: f64,
    },
    /// `A · B` with `A.ncols() != B.nrows()`.
    #[error(
        "matrix product A * B: A is {left_nrows} x {left_ncols} but B is {right_nrows} x {right_ncols} \
         (A.ncols must equal B.nrows)"
    )]
    InnerDimensionMismatch {
        /// Rows of the left factor.
        left_nrows: usize,
        /// Columns of the left factor.
        left_ncols: usize,
        /// Rows of the right factor.
        right_nrows: usize,
        /// Columns of the right factor.
        right_ncols: usize,
    },
}

/// A real sparse matrix in compressed sparse row format (see the module
/// documentation for the storage invariants).
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    nrows: usize,
    ncols: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    values: Vec<f64>,
}

impl CsrMatrix {
    /// Builds an `nrows × ncols` matrix from `(row, col, value)` triplets
    /// (coordinate format); for input that may be invalid. See
    /// [`from_triplets`](Self::from_triplets) for the panicking form.
    ///
    /// Duplicate positions are **summed**, in the order in which they appear in
    /// `triplets` (so the result is deterministic bit for bit). Columns end up
    /// sorted within each row. Every position that occurs in `triplets` is
    /// stored, even if its value (or the sum of its duplicates) is zero:
    /// the sparsity pattern is exactly the set of input positions. Cost
    /// `O(nnz log(nnz per row) + nrows)`.
    ///
    /// # Errors
    ///
    /// * [`SparseError::IndexOutOfBounds`] if some `row >= nrows` or
    ///   `col >= ncols` (naming the triplet, its position and the shape);
    /// * [`SparseError::NonFiniteValue`] if some value is NaN or infinite.
    pub fn try_from_triplets(
        nrows: usize,
        ncols: usize,
        triplets: &[(usize, usize, f64)],
    ) -> Result<Self, SparseError> {
        for (index, &(row, col, value)) in triplets.iter().enumerate() {
            if row >= nrows || col >= ncols {
                return Err(SparseError::IndexOutOfBounds {
                    index,
                    row,
                    col,
                    nrows,
                    ncols,
                });
            }
            if !value.is_finite() {
                return Err(SparseError::NonFiniteValue {
                    index,
                    row,
                    col,
                    value,
                });
            }
        }
        // Counting sort by row (stable: keeps the input order within a row).
        let mut start = vec![0usize; nrows + 1];
        for &(row, _, _) in triplets {
            start[row + 1] += 1;
        }
        for i in 0..nrows {
            start[i + 1] += start[i];
        }
        let mut next = start.clone();
        let mut bucket = vec![(0usize, 0.0f64); triplets.len()];
        for &(row, col, value) in triplets {
            bucket[next[row]] = (col, value);
            next[row] += 1;
        }
        // Each row summed in a dense accumulator over the columns, in input order (the
        // first entry of a column sets it, the later ones are added: the same sums, bit for
        // bit, as a stable sort by column followed by a running sum); only the distinct
        // columns of the row are sorted (the element blocks give tens of duplicates per
        // stored entry; measured on a level-2 run: docs/design.md, "Triplets to CSR").
        let mut row_ptr = Vec::with_capacity(nrows + 1);
        let mut col_idx = Vec::with_capacity(triplets.len());
        let mut values = Vec::with_capacity(triplets.len());
        let mut acc = vec![0.0f64; ncols];
        let mut seen = vec![usize::MAX; ncols];
        let mut cols: Vec<usize> = Vec::new();
        row_ptr.push(0);
        for i in 0..nrows {
            cols.clear();
            for &(col, value) in &bucket[start[i]..start[i + 1]] {
                if seen[col] == i {
                    acc[col] += value;
                } else {
                    seen[col] = i;
                    acc[col] = value;
                    cols.push(col);
                }
            }
            cols.sort_unstable();
            col_idx.extend_from_slice(&cols);
            values.extend(cols.iter().map(|&c| acc[c]));
            row_ptr.push(col_idx.len());
        }
        Ok(CsrMatrix {
            nrows,
            ncols,
            row_ptr,
            col_idx,
            values,
        })
    }

    /// As [`try_from_triplets`](Self::try_from_triplets), for triplets that are
    /// valid by construction (assembled by library code).
    ///
    /// Duplicates are summed in input order, columns sorted within each row,
    /// every input position stored (even if it sums to zero).
    ///
    /// # Panics
    ///
    /// If a triplet lies outside the matrix or has a non-finite value; the
    /// message is that of the corresponding [`SparseError`] (triplet position,
    /// indices, shape or value).
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(usize, usize, f64)]) -> Self {
        Self::try_from_triplets(nrows, ncols, triplets)
            .unwrap_or_else(|e| panic!("CsrMatrix::from_triplets: {e}"))
    }

    /// The `nrows × ncols` matrix with no stored entries.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        CsrMatrix {
            nrows,
            ncols,
            row_ptr: vec![0; nrows + 1],
            col_idx: Vec::new(),
            values: Vec::new(),
        }
    }

    /// The `n × n` identity matrix.
    pub fn identity(n: usize) -> Self {
        CsrMatrix {
            nrows: n,
            ncols: n,
            row_ptr: (0..=n).collect(),
            col_idx: (0..n).collect(),
            values: vec![1.0; n],
        }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Number of stored entries (including explicitly stored zeros).
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Row pointer array (length `nrows + 1`).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }

    /// Column indices of the stored entries, row by row, increasing within a row.
    pub fn col_idx(&self) -> &[usize] {
        &self.col_idx
    }

    /// Values of the stored entries, in the order of [`col_idx`](Self::col_idx).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Entry `A_ij` (0.0 if not stored). Binary search within row `i`.
    ///
    /// # Panics
    ///
    /// If `i >= nrows` or `j >= ncols` (message gives the index and the shape).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(
            i < self.nrows && j < self.ncols,
            "CsrMatrix::get: index ({i}, {j}) outside the {} x {} matrix",
            self.nrows,
            self.ncols
        );
        self.position(i, j).map_or(0.0, |k| self.values[k])
    }

    /// Index into [`values`](Self::values) of the stored entry `(i, j)`, `None` if it is
    /// not stored (binary search within row `i`; `i < nrows` is the caller's to ensure).
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        let range = self.row_ptr[i]..self.row_ptr[i + 1];
        self.col_idx[range.clone()]
            .binary_search(&j)
            .ok()
            .map(|k| range.start + k)
    }

    /// The matrix with this sparsity pattern and `values` in the order of
    /// [`values`](Self::values).
    ///
    /// # Panics
    ///
    /// If `values.len() != nnz()`.
    pub fn with_values(&self, values: Vec<f64>) -> Self {
        assert_eq!(
            values.len(),
            self.nnz(),
            "CsrMatrix::with_values: {} values for {} stored entries",
            values.len(),
            self.nnz()
        );
        CsrMatrix {
            nrows: self.nrows,
            ncols: self.ncols,
            row_ptr: self.row_ptr.clone(),
            col_idx: self.col_idx.clone(),
            values,
        }
    }

    /// The stored entries `(column, value)` of row `i`, columns increasing.
    ///
    /// # Panics
    ///
    /// If `i >= nrows`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        assert!(
            i < self.nrows,
            "CsrMatrix::row: row {i} outside the {} x {} matrix",
            self.nrows,
            self.ncols
        );
        let range = self.row_ptr[i]..self.row_ptr[i + 1];
        self.col_idx[range.clone()]
            .iter()
            .copied()
            .zip(self.values[range].iter().copied())
    }

    /// `y = A x` for real vectors.
    ///
    /// # Panics
    ///
    /// If `x.len() != ncols`.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        self.apply(x)
    }

    /// `y = A x` written into `y` (no allocation; `y` is overwritten).
    ///
    /// # Panics
    ///
    /// If `x.len() != ncols` or `y.len() != nrows`.
    pub fn mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(
            x.len(),
            self.ncols,
            "CsrMatrix::mul_vec_into: x has length {} but the matrix has {} columns",
            x.len(),
            self.ncols
        );
        assert_eq!(
            y.len(),
            self.nrows,
            "CsrMatrix::mul_vec_into: y has length {} but the matrix has {} rows",
            y.len(),
            self.nrows
        );
        for (i, yi) in y.iter_mut().enumerate() {
            let range = self.row_ptr[i]..self.row_ptr[i + 1];
            *yi = self.col_idx[range.clone()]
                .iter()
                .zip(&self.values[range])
                .fold(0.0, |acc, (&j, &a)| acc + x[j] * a);
        }
    }

    /// `y = Aᵀ x` for real vectors.
    ///
    /// # Panics
    ///
    /// If `x.len() != nrows`.
    pub fn transpose_mul_vec(&self, x: &[f64]) -> Vec<f64> {
        self.apply_transpose(x)
    }

    /// `y_i = Σ_j x_j · A_ij` for values of any real vector space type `T`, e.g.
    /// maps `ncols` control points (`nalgebra::Vector3<f64>`) to `nrows` limit
    /// points. Equivalent to applying [`mul_vec`](Self::mul_vec) to each scalar
    /// component (bitwise, for nalgebra vectors). Terms are summed in
    /// increasing column order, starting from `T::default()`, which must be the
    /// additive zero (true for `f64` and all nalgebra matrices and vectors).
    ///
    /// (The zero comes from `Default` rather than `num_traits::Zero` so that
    /// callers need no extra dependency; nalgebra does not re-export
    /// `num_traits`.)
    ///
    /// # Panics
    ///
    /// If `x.len() != ncols`.
    pub fn apply<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        assert_eq!(
            x.len(),
            self.ncols,
            "CsrMatrix::apply: input has length {} but the matrix has {} columns",
            x.len(),
            self.ncols
        );
        (0..self.nrows)
            .map(|i| {
                let range = self.row_ptr[i]..self.row_ptr[i + 1];
                self.col_idx[range.clone()]
                    .iter()
                    .zip(&self.values[range])
                    .fold(T::default(), |acc, (&j, &a)| acc + x[j] * a)
            })
            .collect()
    }

    /// `y_j = Σ_i x_i · A_ij` (i.e. `y = Aᵀ x`) for any value type accepted by
    /// [`apply`](Self::apply).
    ///
    /// # Panics
    ///
    /// If `x.len() != nrows`.
    pub fn apply_transpose<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        assert_eq!(
            x.len(),
            self.nrows,
            "CsrMatrix::apply_transpose: input has length {} but the matrix has {} rows",
            x.len(),
            self.nrows
        );
        let mut y = vec![T::default(); self.ncols];
        for (i, &xi) in x.iter().enumerate() {
            let range = self.row_ptr[i]..self.row_ptr[i + 1];
            for (&j, &a) in self.col_idx[range.clone()].iter().zip(&self.values[range]) {
                y[j] = y[j] + xi * a;
            }
        }
        y
    }

    /// The transpose `Aᵀ` (`ncols × nrows`), with the same stored positions.
    pub fn transpose(&self) -> CsrMatrix {
        let nnz = self.nnz();
        let mut row_ptr = vec![0usize; self.ncols + 1];
        for &j in &self.col_idx {
            row_ptr[j + 1] += 1;
        }
        for j in 0..self.ncols {
            row_ptr[j + 1] += row_ptr[j];
        }
        let mut next = row_ptr.clone();
        let mut col_idx = vec![0usize; nnz];
        let mut values = vec![0.0; nnz];
        // Rows visited in increasing order: columns of Aᵀ come out sorted.
        for i in 0..self.nrows {
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                let j = self.col_idx[k];
                col_idx[next[j]] = i;
                values[next[j]] = self.values[k];
                next[j] += 1;
            }
        }
        CsrMatrix {
            nrows: self.ncols,
            ncols: self.nrows,
            row_ptr,
            col_idx,
            values,
        }
    }

    /// Sparse product `C = A · B` (Gustavson's row-by-row algorithm), e.g. to
    /// compose subdivision matrices.
    ///
    /// `C_ij = Σ_k A_ik B_kj`, the sum running over increasing `k`. The pattern
    /// of `C` is the symbolic product of the patterns: a position reached by
    /// some `A_ik B_kj` is stored even if the sum cancels to zero. Cost
    /// `O(Σ_ik∈A nnz(B row k) + nrows(A) + ncols(B))` plus sorting each output row.
    ///
    /// # Errors
    ///
    /// [`SparseError::InnerDimensionMismatch`] if `self.ncols() != other.nrows()`.
    pub fn try_matmul(&self, other: &CsrMatrix) -> Result<CsrMatrix, SparseError> {
        if self.ncols != other.nrows {
            return Err(SparseError::InnerDimensionMismatch {
                left_nrows: self.nrows,
                left_ncols: self.ncols,
                right_nrows: other.nrows,
                right_ncols: other.ncols,
            });
        }
        const UNSEEN: usize = usize::MAX;
        // position[j]: index in the output arrays of column j in the current
        // row, or UNSEEN. Reset after each row for the columns touched.
        let mut position = vec![UNSEEN; other.ncols];
        let mut row_ptr = Vec::with_capacity(self.nrows + 1);
        let mut col_idx: Vec<usize> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut scratch: Vec<(usize, f64)> = Vec::new();
        row_ptr.push(0);
        for i in 0..self.nrows {
            let row_start = col_idx.len();
            for ka in self.row_ptr[i]..self.row_ptr[i + 1] {
                let k = self.col_idx[ka];
                let a = self.values[ka];
                for kb in other.row_ptr[k]..other.row_ptr[k + 1] {
                    let j = other.col_idx[kb];
                    let prod = a * other.values[kb];
                    if position[j] == UNSEEN {
                        position[j] = col_idx.len();
                        col_idx.push(j);
                        values.push(prod);
                    } else {
                        values[position[j]] += prod;
                    }
                }
            }
            // Sort the new row by column (columns are unique here).
            scratch.clear();
            scratch.extend(
                col_idx[row_start..]
                    .iter()
                    .copied()
                    .zip(values[row_start..].iter().copied()),
            );
            scratch.sort_unstable_by_key(|&(j, _)| j);
            for (slot, &(j, v)) in scratch.iter().enumerate() {
                col_idx[row_start + slot] = j;
                values[row_start + slot] = v;
                position[j] = UNSEEN;
            }
            row_ptr.push(col_idx.len());
        }
        Ok(CsrMatrix {
            nrows: self.nrows,
            ncols: other.ncols,
            row_ptr,
            col_idx,
            values,
        })
    }

    /// As [`try_matmul`](Self::try_matmul), for factors whose shapes match by
    /// construction (e.g. composing subdivision matrices level by level).
    ///
    /// # Panics
    ///
    /// If `self.ncols() != other.nrows()` (the message gives both shapes).
    pub fn matmul(&self, other: &CsrMatrix) -> CsrMatrix {
        self.try_matmul(other)
            .unwrap_or_else(|e| panic!("CsrMatrix::matmul: {e}"))
    }

    /// `C = B A` for a dense row-major `B` (`m x nrows`, `m = b.len() / nrows`), returned
    /// row-major (`m x ncols`): `C_rj = sum_k B_rk A_kj`, summed over `k` in increasing order
    /// (as the row-by-row product would). Rows of `B` are taken [`Self::LEFT_MUL_BLOCK`] at a
    /// time, transposed, so that each stored entry `A_kj` updates a contiguous block of
    /// outputs (vectorised), in parallel over blocks.
    pub fn left_mul_dense(&self, b: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        const R: usize = CsrMatrix::LEFT_MUL_BLOCK;
        let (n, w) = (self.nrows, self.ncols);
        assert!(
            n > 0 && b.len().is_multiple_of(n),
            "CsrMatrix::left_mul_dense: {} entries for {n} columns",
            b.len()
        );
        let mut c = vec![0.0; (b.len() / n) * w];
        c.par_chunks_mut(R * w)
            .zip(b.par_chunks(R * n))
            .for_each(|(c_blk, b_blk)| {
                let rows = b_blk.len() / n;
                // bt[k * R + i] = B_(r0 + i) k, ct[j * R + i] = C_(r0 + i) j.
                let mut bt = vec![0.0; n * R];
                for (i, b_row) in b_blk.chunks_exact(n).enumerate() {
                    for (k, &v) in b_row.iter().enumerate() {
                        bt[k * R + i] = v;
                    }
                }
                let mut ct = vec![0.0; w * R];
                for (k, bk) in bt.chunks_exact(R).enumerate() {
                    if bk.iter().all(|&v| v == 0.0) {
                        continue;
                    }
                    let range = self.row_ptr[k]..self.row_ptr[k + 1];
                    for (&j, &a) in self.col_idx[range.clone()].iter().zip(&self.values[range]) {
                        let out = &mut ct[j * R..(j + 1) * R];
                        for (o, &bv) in out.iter_mut().zip(bk) {
                            *o += bv * a;
                        }
                    }
                }
                for (i, c_row) in c_blk.chunks_exact_mut(w).enumerate().take(rows) {
                    for (j, cv) in c_row.iter_mut().enumerate() {
                        *cv = ct[j * R + i];
                    }
                }
            });
        c
    }

    /// Rows of `B` per block in [`Self::left_mul_dense`].
    pub const LEFT_MUL_BLOCK: usize = 8;

    /// Dense copy, `dense[i][j] = A_ij` (for tests and small problems).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let mut dense = vec![vec![0.0; self.ncols]; self.nrows];
        for (i, row) in dense.iter_mut().enumerate() {
            for (j, a) in self.row(i) {
                row[j] = a;
            }
        }
        dense
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// SplitMix64: small deterministic generator for test data.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [-1, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
    }

    fn random_triplets(
        rng: &mut Rng,
        nrows: usize,
        ncols: usize,
        count: usize,
    ) -> Vec<(usize, usize, f64)> {
        (0..count)
            .map(|_| (rng.below(nrows), rng.below(ncols), rng.uniform()))
            .collect()
    }

    #[test]
    fn left_mul_dense_matches_the_exact_product() {
        // B (2 x 3) times A = [1 0 2; 0 3 0; 4 0 5] (stored sparse): exact small integers.
        let a = CsrMatrix::from_triplets(
            3,
            3,
            &[
                (0, 0, 1.0),
                (0, 2, 2.0),
                (1, 1, 3.0),
                (2, 0, 4.0),
                (2, 2, 5.0),
            ],
        );
        let b = [1.0, 2.0, 3.0, -1.0, 0.0, 1.0];
        assert_eq!(a.left_mul_dense(&b), vec![13.0, 6.0, 17.0, 3.0, 0.0, 3.0]);
        // More rows than one block, a rectangular A, against the dense reference.
        let mut rng = Rng(7);
        let (m, n, w) = (2 * CsrMatrix::LEFT_MUL_BLOCK + 3, 11, 7);
        let t = random_triplets(&mut rng, n, w, 30);
        let a = CsrMatrix::from_triplets(n, w, &t);
        let d = dense_from_triplets(n, w, &t);
        let b: Vec<f64> = (0..m * n).map(|_| rng.uniform()).collect();
        let c = a.left_mul_dense(&b);
        for r in 0..m {
            for j in 0..w {
                let exact: f64 = (0..n).map(|k| b[r * n + k] * d[k][j]).sum();
                assert!((c[r * w + j] - exact).abs() < 1e-14, "({r}, {j})");
            }
        }
    }

    /// Dense reference built by plain accumulation of the triplets.
    fn dense_from_triplets(
        nrows: usize,
        ncols: usize,
        triplets: &[(usize, usize, f64)],
    ) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; ncols]; nrows];
        for &(i, j, v) in triplets {
            d[i][j] += v;
        }
        d
    }

    fn assert_invariants(a: &CsrMatrix) {
        assert_eq!(a.row_ptr().len(), a.nrows() + 1);
        assert_eq!(a.row_ptr()[0], 0);
        assert_eq!(a.row_ptr()[a.nrows()], a.nnz());
        assert_eq!(a.col_idx().len(), a.values().len());
        for i in 0..a.nrows() {
            let cols = &a.col_idx()[a.row_ptr()[i]..a.row_ptr()[i + 1]];
            assert!(
                cols.windows(2).all(|w| w[0] < w[1]),
                "row {i} not strictly sorted"
            );
            assert!(cols.iter().all(|&j| j < a.ncols()));
        }
    }

    #[test]
    fn from_triplets_sums_duplicates_and_sorts_columns() {
        let t = [
            (0, 2, 1.0),
            (1, 0, -2.0),
            (0, 0, 3.0),
            (0, 2, 0.5),
            (2, 1, 4.0),
            (0, 2, 0.25),
            (1, 0, 2.0), // cancels to an explicit zero
        ];
        let a = CsrMatrix::try_from_triplets(3, 3, &t).unwrap();
        assert_invariants(&a);
        assert_eq!(a.row_ptr(), &[0, 2, 3, 4]);
        assert_eq!(a.col_idx(), &[0, 2, 0, 1]);
        assert_eq!(a.values(), &[3.0, 1.75, 0.0, 4.0]);
        assert_eq!(a.nnz(), 4);
        assert_eq!(a.get(0, 2), 1.75);
        assert_eq!(a.get(1, 0), 0.0);
        assert_eq!(a.get(2, 2), 0.0);
        assert_eq!(a.row(0).collect::<Vec<_>>(), vec![(0, 3.0), (2, 1.75)]);
        assert_eq!(a.row(1).count(), 1);
        assert_eq!(
            a.to_dense(),
            vec![
                vec![3.0, 0.0, 1.75],
                vec![0.0, 0.0, 0.0],
                vec![0.0, 4.0, 0.0]
            ]
        );
    }

    #[test]
    fn from_triplets_random_matches_dense_accumulation() {
        let mut rng = Rng(7);
        for &(m, n, count) in &[(1, 1, 5), (13, 7, 60), (40, 55, 500), (30, 30, 0)] {
            let t = random_triplets(&mut rng, m, n, count);
            let a = CsrMatrix::try_from_triplets(m, n, &t).unwrap();
            assert_invariants(&a);
            let d = dense_from_triplets(m, n, &t);
            let ad = a.to_dense();
            for i in 0..m {
                for j in 0..n {
                    assert!((ad[i][j] - d[i][j]).abs() < 1e-15, "({i}, {j})");
                    assert_eq!(a.get(i, j), ad[i][j]);
                }
            }
        }
    }

    #[test]
    fn from_triplets_sums_duplicates_in_input_order_bit_for_bit() {
        // 1e16 + 1 rounds to 1e16: in input order (1e16, 1, -1e16) the entry is 0, in any
        // order that adds 1 last it is 1.
        let t = [
            (0, 1, 1e16),
            (0, 1, 1.0),
            (1, 0, 5.0),
            (0, 1, -1e16),
            (0, 0, 2.0),
        ];
        let a = CsrMatrix::try_from_triplets(2, 2, &t).unwrap();
        assert_eq!(a.get(0, 1), 0.0);
        let t = [(0, 1, 1e16), (0, 1, -1e16), (0, 1, 1.0)];
        assert_eq!(
            CsrMatrix::try_from_triplets(1, 2, &t).unwrap().get(0, 1),
            1.0
        );
        // Many duplicates of mixed magnitude against the definition: a stable sort of each
        // row by column and a running sum from the first entry.
        let mut rng = Rng(11);
        for &(m, n, count) in &[(9, 7, 2000), (50, 80, 20000), (3, 300, 5000)] {
            let t: Vec<_> = random_triplets(&mut rng, m, n, count)
                .into_iter()
                .map(|(r, c, v)| (r, c, (v - 0.5) * 10f64.powi((rng.below(33) as i32) - 16)))
                .collect();
            let a = CsrMatrix::try_from_triplets(m, n, &t).unwrap();
            assert_invariants(&a);
            for i in 0..m {
                let mut row: Vec<(usize, f64)> =
                    t.iter().filter(|e| e.0 == i).map(|e| (e.1, e.2)).collect();
                row.sort_by_key(|e| e.0);
                let mut want: Vec<(usize, f64)> = Vec::new();
                for (c, v) in row {
                    match want.last_mut() {
                        Some(last) if last.0 == c => last.1 += v,
                        _ => want.push((c, v)),
                    }
                }
                let got: Vec<(usize, f64)> = a.row(i).collect();
                assert_eq!(got.len(), want.len(), "row {i}");
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!(g.0, w.0, "row {i}");
                    assert_eq!(g.1.to_bits(), w.1.to_bits(), "row {i}, column {}", g.0);
                }
            }
        }
    }

    #[test]
    fn from_triplets_rejects_bad_input() {
        let err = CsrMatrix::try_from_triplets(2, 3, &[(0, 0, 1.0), (1, 3, 1.0)]).unwrap_err();
        assert_eq!(
            err,
            SparseError::IndexOutOfBounds {
                index: 1,
                row: 1,
                col: 3,
                nrows: 2,
                ncols: 3
            }
        );
        let msg = err.to_string();
        assert!(msg.contains("(1, 3)") && msg.contains("2 x 3"), "{msg}");
        let err = CsrMatrix::try_from_triplets(2, 3, &[(2, 0, 1.0)]).unwrap_err();
        assert!(matches!(err, SparseError::IndexOutOfBounds { row: 2, .. }));
        let err = CsrMatrix::try_from_triplets(2, 3, &[(1, 1, f64::NAN)]).unwrap_err();
        assert!(matches!(
            err,
            SparseError::NonFiniteValue {
                index: 0,
                row: 1,
                col: 1,
                ..
            }
        ));
        assert!(err.to_string().contains("NaN"));
        let err = CsrMatrix::try_from_triplets(2, 3, &[(1, 1, f64::INFINITY)]).unwrap_err();
        assert!(matches!(err, SparseError::NonFiniteValue { .. }));
    }

    #[test]
    fn empty_and_degenerate_shapes() {
        let a = CsrMatrix::try_from_triplets(0, 0, &[]).unwrap();
        assert_eq!(a.mul_vec(&[]), Vec::<f64>::new());
        let a = CsrMatrix::try_from_triplets(3, 0, &[]).unwrap();
        assert_eq!(a.mul_vec(&[]), vec![0.0; 3]);
        assert_eq!(a.transpose_mul_vec(&[1.0, 2.0, 3.0]), Vec::<f64>::new());
        let z = CsrMatrix::zeros(2, 4);
        assert_invariants(&z);
        assert_eq!(z.mul_vec(&[1.0; 4]), vec![0.0; 2]);
        let id = CsrMatrix::identity(4);
        assert_invariants(&id);
        assert_eq!(id.mul_vec(&[1.0, 2.0, 3.0, 4.0]), vec![1.0, 2.0, 3.0, 4.0]);
    }

    fn dense_mul(d: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
        d.iter()
            .map(|row| row.iter().zip(x).map(|(a, b)| a * b).sum())
            .collect()
    }

    #[test]
    fn mul_vec_and_transpose_mul_vec_match_dense() {
        let mut rng = Rng(11);
        let (m, n) = (37, 23);
        let t = random_triplets(&mut rng, m, n, 300);
        let a = CsrMatrix::try_from_triplets(m, n, &t).unwrap();
        let d = a.to_dense();
        let x: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let y = a.mul_vec(&x);
        let y_ref = dense_mul(&d, &x);
        let mut y_into = vec![f64::NAN; m];
        a.mul_vec_into(&x, &mut y_into);
        for i in 0..m {
            assert!((y[i] - y_ref[i]).abs() < 1e-14);
            assert_eq!(y[i], y_into[i]);
        }
        // Aᵀ via the dense transpose.
        let dt: Vec<Vec<f64>> = (0..n).map(|j| (0..m).map(|i| d[i][j]).collect()).collect();
        let u: Vec<f64> = (0..m).map(|_| rng.uniform()).collect();
        let v = a.transpose_mul_vec(&u);
        let v_ref = dense_mul(&dt, &u);
        assert_eq!(v.len(), n);
        for j in 0..n {
            assert!((v[j] - v_ref[j]).abs() < 1e-14);
        }
        // Explicit transpose agrees with the dense transpose and with transpose_mul_vec.
        let at = a.transpose();
        assert_invariants(&at);
        assert_eq!(at.to_dense(), dt);
        let v2 = at.mul_vec(&u);
        for j in 0..n {
            assert!((v2[j] - v[j]).abs() < 1e-14);
        }
        assert_eq!(at.transpose(), a);
    }

    #[test]
    fn apply_vector3_equals_three_scalar_matvecs() {
        let mut rng = Rng(5);
        let (m, n) = (29, 17);
        let t = random_triplets(&mut rng, m, n, 150);
        let a = CsrMatrix::try_from_triplets(m, n, &t).unwrap();
        let pts: Vec<Vector3<f64>> = (0..n)
            .map(|_| Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect();
        let mapped = a.apply(&pts);
        let back: Vec<Vector3<f64>> = (0..m)
            .map(|_| Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect();
        let mapped_t = a.apply_transpose(&back);
        for c in 0..3 {
            let comp: Vec<f64> = pts.iter().map(|p| p[c]).collect();
            let y = a.mul_vec(&comp);
            for i in 0..m {
                // Same operations in the same order: bitwise equal.
                assert_eq!(mapped[i][c], y[i]);
            }
            let comp_t: Vec<f64> = back.iter().map(|p| p[c]).collect();
            let yt = a.transpose_mul_vec(&comp_t);
            for j in 0..n {
                assert_eq!(mapped_t[j][c], yt[j]);
            }
        }
    }

    #[test]
    fn apply_reproduces_affine_combinations() {
        // Row sums 1 (like a subdivision stencil): constants are reproduced.
        let a = CsrMatrix::try_from_triplets(
            2,
            3,
            &[
                (0, 0, 0.5),
                (0, 1, 0.5),
                (1, 0, 0.125),
                (1, 1, 0.375),
                (1, 2, 0.5),
            ],
        )
        .unwrap();
        let p = Vector3::new(1.5, -2.0, 0.25);
        let out = a.apply(&[p, p, p]);
        for q in out {
            assert!((q - p).norm() < 1e-15);
        }
    }

    #[test]
    fn matmul_matches_dense_product() {
        let mut rng = Rng(3);
        let (m, k, n) = (21, 34, 15);
        let a = CsrMatrix::try_from_triplets(m, k, &random_triplets(&mut rng, m, k, 120)).unwrap();
        let b = CsrMatrix::try_from_triplets(k, n, &random_triplets(&mut rng, k, n, 140)).unwrap();
        let c = a.try_matmul(&b).unwrap();
        assert_invariants(&c);
        assert_eq!((c.nrows(), c.ncols()), (m, n));
        let (da, db, dc) = (a.to_dense(), b.to_dense(), c.to_dense());
        let mut worst: f64 = 0.0;
        for i in 0..m {
            for j in 0..n {
                let r: f64 = (0..k).map(|l| da[i][l] * db[l][j]).sum();
                worst = worst.max((dc[i][j] - r).abs());
            }
        }
        assert!(worst < 1e-14, "{worst:e}");
        // Identity is neutral; associativity with a vector.
        assert_eq!(CsrMatrix::identity(m).try_matmul(&a).unwrap(), a);
        assert_eq!(a.try_matmul(&CsrMatrix::identity(k)).unwrap(), a);
        let x: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let lhs = c.mul_vec(&x);
        let rhs = a.mul_vec(&b.mul_vec(&x));
        for i in 0..m {
            assert!((lhs[i] - rhs[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn matmul_keeps_symbolic_pattern_and_rejects_mismatch() {
        // [1 1] * [1; -1] = [0]: stored as an explicit zero.
        let a = CsrMatrix::try_from_triplets(1, 2, &[(0, 0, 1.0), (0, 1, 1.0)]).unwrap();
        let b = CsrMatrix::try_from_triplets(2, 1, &[(0, 0, 1.0), (1, 0, -1.0)]).unwrap();
        let c = a.try_matmul(&b).unwrap();
        assert_eq!((c.nnz(), c.get(0, 0)), (1, 0.0));
        let err = a.try_matmul(&a).unwrap_err();
        assert_eq!(
            err,
            SparseError::InnerDimensionMismatch {
                left_nrows: 1,
                left_ncols: 2,
                right_nrows: 1,
                right_ncols: 2
            }
        );
        assert!(err.to_string().contains("1 x 2"));
    }

    #[test]
    fn panicking_forms_agree_with_try_forms() {
        let mut rng = Rng(13);
        let t = random_triplets(&mut rng, 9, 6, 40);
        let a = CsrMatrix::from_triplets(9, 6, &t);
        assert_eq!(a, CsrMatrix::try_from_triplets(9, 6, &t).unwrap());
        let b = CsrMatrix::from_triplets(6, 4, &random_triplets(&mut rng, 6, 4, 20));
        assert_eq!(a.matmul(&b), a.try_matmul(&b).unwrap());
    }

    #[test]
    #[should_panic(
        expected = "CsrMatrix::from_triplets: triplet #0 = (0, 5) lies outside the 2 x 3 matrix"
    )]
    fn from_triplets_out_of_range_panics_with_message() {
        let _ = CsrMatrix::from_triplets(2, 3, &[(0, 5, 1.0)]);
    }

    #[test]
    #[should_panic(expected = "CsrMatrix::matmul: matrix product A * B: A is 2 x 3 but B is 2 x 3")]
    fn matmul_mismatch_panics_with_shapes() {
        let a = CsrMatrix::zeros(2, 3);
        let _ = a.matmul(&a);
    }

    #[test]
    #[should_panic(expected = "x has length 2 but the matrix has 3 columns")]
    fn mul_vec_into_length_mismatch_panics() {
        let a = CsrMatrix::identity(3);
        let mut y = vec![0.0; 3];
        a.mul_vec_into(&[1.0, 2.0], &mut y);
    }

    #[test]
    #[should_panic(expected = "input has length 4 but the matrix has 3 columns")]
    fn apply_length_mismatch_panics() {
        let _ = CsrMatrix::identity(3).mul_vec(&[1.0; 4]);
    }

    #[test]
    #[should_panic(expected = "input has length 2 but the matrix has 3 rows")]
    fn apply_transpose_length_mismatch_panics() {
        let _ = CsrMatrix::identity(3).transpose_mul_vec(&[1.0; 2]);
    }

    #[test]
    #[should_panic(expected = "outside the 3 x 3 matrix")]
    fn get_out_of_range_panics() {
        let _ = CsrMatrix::identity(3).get(0, 3);
    }
}
