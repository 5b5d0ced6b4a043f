//! The bilayer reference map of the capsule-capsule model.
//!
//! The mesh follows the cytoskeleton (`dx/dt = v_SC`), but the bilayer's elastic state must
//! follow the bilayer's own material, which slides with `v_BL = v_SC - w` (`w` tangential,
//! [`super::sliding`]). We carry the bilayer's reference (stress-free) position `rho` of the
//! material point currently at each mesh point as a Loop field on the mesh, `rho = sum_i
//! R_i N_i`; the bilayer's hyperelastic law is then evaluated against the reference surface
//! with control points `R` ([`super::Hyperelastic::set_reference`]).
//!
//! # Advection
//!
//! `rho` is a material label of the bilayer: `d rho/dt + v_BL . grad rho = 0` along bilayer
//! particles. At a mesh point, which moves with `v_SC`,
//!
//! ```text
//! d rho/dt |_mesh = (v_SC - v_BL) . grad_s rho = w^a rho_,a,     w^a = a^a . w,
//! ```
//!
//! with `a^a` the dual tangent basis of the current surface (only the tangential part of `w`
//! enters). Galerkin form: `M dR/dt = int_S N_i w^a rho_,a dS`. Check (rigid sliding): mesh at
//! rest, bilayer rotating, `v_BL = Omega x x`, so `w = -Omega x x` and
//! `rho(x, t) = exp(-[Omega]_x t) x`, i.e. `R_i(t) = Q(t)^T X_i` with `Q(t)` the rotation by
//! `Omega t`; the bilayer metric is unchanged, so its elastic energy stays zero.
//!
//! Galerkin advection has no numerical dissipation: over long runs it may need a
//! stabilisation (not implemented here).

use std::sync::Arc;

use super::{MassMatrix, MembraneError, MembraneQuadrature};
use crate::mesh::Point;

/// Advection of the bilayer reference map on one geometry.
#[derive(Clone, Debug)]
pub struct ReferenceMap {
    quad: Arc<MembraneQuadrature>,
    mass: Arc<MassMatrix>,
    /// Dual basis `a^1, a^2` and `w_q J_q` at every quadrature point (flat order).
    points: Vec<(Point, Point, f64)>,
}

impl ReferenceMap {
    /// Prepares the advection operator on the current surface `ctrl` (`mass` of the same
    /// geometry).
    pub fn new(
        quad: Arc<MembraneQuadrature>,
        ctrl: &[Point],
        mass: Arc<MassMatrix>,
    ) -> Result<Self, MembraneError> {
        let points = quad
            .points(ctrl)?
            .into_iter()
            .map(|(p, wj)| {
                let m = p.metric();
                let det = m.determinant();
                let d1 = (m[(1, 1)] * p.a1 - m[(0, 1)] * p.a2) / det;
                let d2 = (m[(0, 0)] * p.a2 - m[(0, 1)] * p.a1) / det;
                (d1, d2, wj)
            })
            .collect();
        Ok(Self { quad, mass, points })
    }

    /// `dR/dt = M^-1 int_S N_i (w^a rho_,a) dS` for the reference control points `reference`
    /// and the relative velocity `w = v_SC - v_BL` (Loop coefficients).
    pub fn rate(
        &self,
        reference: &[Point],
        relative_velocity: &[Point],
    ) -> Result<Vec<Point>, MembraneError> {
        self.quad.check_field("reference map", reference)?;
        self.quad
            .check_field("relative velocity", relative_velocity)?;
        let rhs = self.quad.load_vector(|flat, q| {
            let (d1, d2, wj) = self.points[flat];
            let b = &q.basis;
            let mut w = Point::zeros();
            let mut r1 = Point::zeros();
            let mut r2 = Point::zeros();
            for (m, &j) in b.indices.iter().enumerate() {
                w += relative_velocity[j] * b.value[m];
                r1 += reference[j] * b.d1[0][m];
                r2 += reference[j] * b.d1[1][m];
            }
            (r1 * d1.dot(&w) + r2 * d2.dot(&w)) * wj
        });
        Ok(self.mass.solve(&rhs))
    }
}
