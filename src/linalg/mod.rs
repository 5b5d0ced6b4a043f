//! Linear algebra kernels: sparse CSR matrices ([`sparse`]), restarted
//! GMRES for general real linear operators ([`mod@gmres`]), the sparse
//! envelope Cholesky factorisation of SPD matrices ([`cholesky`]), and dense
//! matrices, products and LU factorisations on row-major data ([`dense`], the
//! only module that uses faer), and L-BFGS minimisation ([`lbfgs`]).

pub mod cholesky;
pub mod gmres;
pub mod lbfgs;
pub mod sparse;

pub use cholesky::{CholeskyError, SparseCholesky};
pub use gmres::{gmres, gmres_preconditioned, GmresError, GmresParams, GmresReport};
pub use lbfgs::{lbfgs, LbfgsError, LbfgsParams, LbfgsReport, Objective};
pub use sparse::{CsrMatrix, SparseError};
pub mod dense;
pub use dense::{gemm_row_major, DenseLu, DenseMatrix};
