//! Linear algebra kept in one place: compressed sparse rows and restarted GMRES.
//! (Dense factorisations, when needed, go through faer behind this module.)

pub mod gmres;
pub mod sparse;

pub use gmres::{gmres, GmresError, GmresParams, GmresReport};
pub use sparse::CsrMatrix;
