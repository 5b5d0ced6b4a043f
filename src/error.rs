//! Typed errors of the library. Each variant carries the numbers that explain the failure.

use thiserror::Error;

/// Invalid control-mesh topology.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    #[error("triangle {triangle} refers to vertex {vertex}, but the mesh has {n_vertices} vertices (allowed 0..{n_vertices})")]
    VertexOutOfRange {
        triangle: usize,
        vertex: usize,
        n_vertices: usize,
    },
    #[error("triangle {triangle} repeats a vertex")]
    DegenerateTriangle { triangle: usize },
    #[error("directed edge {a}->{b} occurs twice: inconsistent orientation or non-manifold edge")]
    NonManifoldEdge { a: usize, b: usize },
    #[error("edge {a}-{b} has a triangle on one side only: the mesh is not closed")]
    OpenEdge { a: usize, b: usize },
    #[error("the triangles around vertex {vertex} do not form a single fan")]
    NonManifoldVertex { vertex: usize },
    #[error("vertex {vertex} belongs to no triangle")]
    IsolatedVertex { vertex: usize },
}

/// A surface evaluation request that cannot be honoured.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EvalError {
    #[error("element {element} out of range (allowed 0..{n_elements})")]
    ElementOutOfRange { element: usize, n_elements: usize },
    #[error("parametric point ({xi}, {eta}) is outside the reference triangle (xi, eta >= 0, xi + eta <= 1)")]
    OutsideElement { xi: f64, eta: f64 },
    #[error("point at distance {distance:e} (v + w) from extraordinary vertex {vertex} of element {element}: parametric derivatives degenerate below 1e-14; use the limit masks there")]
    AtExtraordinaryVertex {
        element: usize,
        vertex: usize,
        distance: f64,
    },
    #[error("{got} control points given, the surface has {expected}")]
    WrongControlCount { got: usize, expected: usize },
}

/// Failure to fit control points to prescribed limit positions.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FitError {
    #[error("{got} target points given, the mesh has {expected} control vertices")]
    WrongCount { got: usize, expected: usize },
    #[error("limit-mask solve failed: {0}")]
    Solver(#[from] crate::linalg::GmresError),
}
