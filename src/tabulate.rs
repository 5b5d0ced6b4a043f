//! Basis functions tabulated at the quadrature points of every element, computed once per
//! surface (level) and quadrature choice, reused for every state of the control points.
//!
//! Regular elements use the rule as it is. An element with an extraordinary corner is not
//! one polynomial: it is split into its polynomial rings ([`LoopSurface::pieces`]) down to
//! `irregular_depth` levels, and the rule is applied on each piece, so that only the corner
//! triangle of relative area `4^-depth` is integrated inexactly.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::mesh::Point;
use crate::quadrature::{QuadratureError, TriangleRule};
use crate::surface::{BasisAt, LoopSurface, SurfacePoint};

/// Quadrature choices for surface integrals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct QuadratureParams {
    /// Polynomial degree of the triangle rule (the basis is quartic; products of its
    /// derivatives need 6-8). Default 8.
    pub degree: usize,
    /// Ring levels resolved at an extraordinary corner. Default 8 (corner share 1.5e-5).
    pub irregular_depth: usize,
}

impl Default for QuadratureParams {
    fn default() -> Self {
        Self {
            degree: 8,
            irregular_depth: 8,
        }
    }
}

/// One quadrature point of one element.
#[derive(Clone, Debug)]
pub struct QuadPoint {
    /// Element coordinates.
    pub xi: f64,
    /// Element coordinates.
    pub eta: f64,
    /// Weight in the reference triangle (weights of an element sum to 1/2).
    pub weight: f64,
    /// Basis at the point.
    pub basis: BasisAt,
}

/// `elements[e]` holds the quadrature points of element `e`.
#[derive(Clone, Debug)]
pub struct Tabulation {
    /// What was tabulated.
    pub params: QuadratureParams,
    /// Quadrature points per element.
    pub elements: Vec<Vec<QuadPoint>>,
}

impl Tabulation {
    /// Tabulates the quadrature on every element of `surface` (in parallel).
    pub fn new(surface: &LoopSurface, params: QuadratureParams) -> Result<Self, QuadratureError> {
        let rule = TriangleRule::with_degree(params.degree)?;
        let elements = (0..surface.n_elements())
            .into_par_iter()
            .map(|e| {
                surface
                    .pieces(e, params.irregular_depth)
                    .into_iter()
                    .flat_map(|piece| {
                        let sub = rule.mapped(piece);
                        sub.points
                            .into_iter()
                            .zip(sub.weights)
                            .map(|([xi, eta], weight)| QuadPoint {
                                xi,
                                eta,
                                weight,
                                basis: surface
                                    .basis(e, xi, eta)
                                    .expect("quadrature points lie strictly inside the element"),
                            })
                            .collect::<Vec<_>>()
                    })
                    .collect()
            })
            .collect();
        Ok(Self { params, elements })
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// Total number of quadrature points.
    pub fn n_points(&self) -> usize {
        self.elements.iter().map(|e| e.len()).sum()
    }

    /// Surface points at every quadrature point, with their weights: `[element][q]`.
    pub fn points(&self, ctrl: &[Point]) -> Vec<Vec<(SurfacePoint, f64)>> {
        self.elements
            .par_iter()
            .map(|row| {
                row.iter()
                    .map(|q| (q.basis.point(ctrl), q.weight))
                    .collect()
            })
            .collect()
    }

    /// The surface integral of `f`, `sum_e sum_q w_q f(point) |a_1 x a_2|`.
    pub fn integrate(&self, ctrl: &[Point], f: impl Fn(&SurfacePoint) -> f64 + Sync) -> f64 {
        self.element_integrals(ctrl, f).iter().sum()
    }

    /// Flux `int_S u . n dS` of the field with control values `u` (the rate of change of the
    /// enclosed volume when `u` is the surface velocity).
    pub fn integrate_vector_flux(&self, ctrl: &[Point], u: &[Point]) -> f64 {
        self.elements
            .par_iter()
            .map(|row| {
                row.iter()
                    .map(|q| {
                        let p = q.basis.point(ctrl);
                        let v = q.basis.point(u).x;
                        q.weight * v.dot(&p.area_vector())
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    /// Surface integral of `f` over each element.
    pub fn element_integrals(
        &self,
        ctrl: &[Point],
        f: impl Fn(&SurfacePoint) -> f64 + Sync,
    ) -> Vec<f64> {
        self.elements
            .par_iter()
            .map(|row| {
                row.iter()
                    .map(|q| {
                        let p = q.basis.point(ctrl);
                        q.weight * f(&p) * p.jacobian()
                    })
                    .sum()
            })
            .collect()
    }
}
