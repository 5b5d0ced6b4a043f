//! Compressed-sparse-row matrices with generic application, so that one matrix maps scalar
//! fields and 3-vector control points alike.

use std::ops::{Add, Mul};

/// A real sparse matrix in CSR form (columns sorted within each row, no duplicates).
#[derive(Clone, Debug, PartialEq)]
pub struct CsrMatrix {
    nrows: usize,
    ncols: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    values: Vec<f64>,
}

impl CsrMatrix {
    /// Builds from `(row, col, value)` triplets; duplicates are summed. Panics (with the
    /// offending triplet) if an index is out of range: triplets come from the library's own
    /// topology code, not from users.
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(usize, usize, f64)]) -> Self {
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nrows];
        for &(i, j, v) in triplets {
            assert!(
                i < nrows && j < ncols,
                "triplet ({i}, {j}) outside a {nrows} x {ncols} matrix"
            );
            rows[i].push((j, v));
        }
        let mut row_ptr = Vec::with_capacity(nrows + 1);
        let mut col_idx = Vec::with_capacity(triplets.len());
        let mut values = Vec::with_capacity(triplets.len());
        row_ptr.push(0);
        for mut row in rows {
            row.sort_by_key(|&(j, _)| j);
            for (j, v) in row {
                if col_idx.len() > *row_ptr.last().unwrap() && *col_idx.last().unwrap() == j {
                    *values.last_mut().unwrap() += v;
                } else {
                    col_idx.push(j);
                    values.push(v);
                }
            }
            row_ptr.push(col_idx.len());
        }
        Self {
            nrows,
            ncols,
            row_ptr,
            col_idx,
            values,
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

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Entries `(column, value)` of row `i`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        self.col_idx[r.clone()]
            .iter()
            .copied()
            .zip(self.values[r].iter().copied())
    }

    /// Entry `(i, j)` (zero if not stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.row(i).find(|&(c, _)| c == j).map_or(0.0, |(_, v)| v)
    }

    /// `y = A x` for any vector space element type (f64, Vector3, ...).
    pub fn apply<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        assert_eq!(
            x.len(),
            self.ncols,
            "apply: vector of {} for {} columns",
            x.len(),
            self.ncols
        );
        (0..self.nrows)
            .map(|i| self.row(i).fold(T::default(), |acc, (j, v)| acc + x[j] * v))
            .collect()
    }

    /// `y = A^T x`.
    pub fn apply_transpose<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        assert_eq!(
            x.len(),
            self.nrows,
            "apply_transpose: vector of {} for {} rows",
            x.len(),
            self.nrows
        );
        let mut y = vec![T::default(); self.ncols];
        for (i, &xi) in x.iter().enumerate() {
            for (j, v) in self.row(i) {
                y[j] = y[j] + xi * v;
            }
        }
        y
    }

    /// `y = A x` for scalars.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        self.apply(x)
    }

    /// Sparse product `A B`.
    pub fn matmul(&self, b: &CsrMatrix) -> CsrMatrix {
        assert_eq!(
            self.ncols, b.nrows,
            "matmul: {}x{} times {}x{}",
            self.nrows, self.ncols, b.nrows, b.ncols
        );
        let mut triplets = Vec::new();
        for i in 0..self.nrows {
            for (k, a) in self.row(i) {
                for (j, v) in b.row(k) {
                    triplets.push((i, j, a * v));
                }
            }
        }
        CsrMatrix::from_triplets(self.nrows, b.ncols, &triplets)
    }

    /// Dense copy (tests and small problems).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; self.ncols]; self.nrows];
        for (i, row) in d.iter_mut().enumerate() {
            for (j, v) in self.row(i) {
                row[j] = v;
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn example() -> CsrMatrix {
        CsrMatrix::from_triplets(
            3,
            4,
            &[
                (0, 1, 2.0),
                (2, 3, -1.0),
                (0, 1, 0.5),
                (1, 0, 3.0),
                (2, 0, 4.0),
                (0, 3, 1.0),
            ],
        )
    }

    #[test]
    fn triplets_are_summed_and_sorted() {
        let a = example();
        assert_eq!(a.nnz(), 5);
        assert_eq!(a.get(0, 1), 2.5);
        assert_eq!(a.row(2).map(|(j, _)| j).collect::<Vec<_>>(), vec![0, 3]);
    }

    #[test]
    fn products_match_dense() {
        let a = example();
        let d = a.to_dense();
        let x = [1.0, -2.0, 0.5, 3.0];
        let y = a.mul_vec(&x);
        for i in 0..3 {
            let e: f64 = (0..4).map(|j| d[i][j] * x[j]).sum();
            assert!((y[i] - e).abs() < 1e-15);
        }
        let z = [1.0, 2.0, -1.0];
        let yt = a.apply_transpose(&z);
        for j in 0..4 {
            let e: f64 = (0..3).map(|i| d[i][j] * z[i]).sum();
            assert!((yt[j] - e).abs() < 1e-15);
        }
        let b =
            CsrMatrix::from_triplets(4, 2, &[(0, 0, 1.0), (1, 1, 2.0), (3, 0, -1.0), (3, 1, 5.0)]);
        let ab = a.matmul(&b).to_dense();
        let bd = b.to_dense();
        for i in 0..3 {
            for j in 0..2 {
                let e: f64 = (0..4).map(|k| d[i][k] * bd[k][j]).sum();
                assert!((ab[i][j] - e).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn vector_application_equals_componentwise() {
        let a = example();
        let x: Vec<Vector3<f64>> = (0..4)
            .map(|k| Vector3::new(k as f64, 1.0, -(k as f64)))
            .collect();
        let y = a.apply(&x);
        for c in 0..3 {
            let xs: Vec<f64> = x.iter().map(|v| v[c]).collect();
            let ys = a.mul_vec(&xs);
            for i in 0..3 {
                assert_eq!(y[i][c], ys[i]);
            }
        }
    }
}
