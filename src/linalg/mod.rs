//! Linear algebra kernels: sparse CSR matrices ([`sparse`]) and restarted
//! GMRES for general real linear operators ([`mod@gmres`]).
//!
//! Dense linear algebra is left to nalgebra.

pub mod gmres;
pub mod sparse;

pub use gmres::{gmres, gmres_preconditioned, GmresError, GmresParams, GmresReport};
pub use sparse::{CsrMatrix, SparseError};
pub mod dense;
pub use dense::{DenseLu, DenseMatrix};
