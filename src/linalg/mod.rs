//! Linear algebra kernels: sparse CSR matrices ([`sparse`]), restarted
//! GMRES for general real linear operators ([`mod@gmres`]), and the sparse
//! envelope Cholesky factorisation of SPD matrices ([`cholesky`]).
//!
//! Dense linear algebra is left to nalgebra.

pub mod cholesky;
pub mod gmres;
pub mod sparse;

pub use cholesky::{CholeskyError, SparseCholesky};
pub use gmres::{gmres, gmres_preconditioned, GmresError, GmresParams, GmresReport};
pub use sparse::{CsrMatrix, SparseError};
pub mod dense;
pub use dense::{DenseLu, DenseMatrix};
