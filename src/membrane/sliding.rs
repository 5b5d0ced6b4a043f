//! Bilayer-cytoskeleton sliding (paper section 2.7): the cytoskeleton velocity
//! `v_SC = v_BL + (1/C_f) (I - n n) f_SC` as an L2 (mass-matrix) projection.
//!
//! Weak form (paper eq. 2.17), with `w = v_SC - v_BL = sum_i w_i N_i` and the tangential
//! projector `P_t = I - n n`:
//!
//! ```text
//! sum_j M_ij w_j = (1/C_f) int_S N_i P_t f_SC dS,      f_SC = sum_j q_j N_j,
//! ```
//!
//! i.e. `w = (1/C_f) M^-1 T q` with the tangential mass operator
//! `(T q)_i = int_S N_i P_t (sum_j q_j N_j) dS` (`T` is `M` with the normal part removed at
//! every point). The projection is linear in `1/C_f`: `C_f = +inf` gives `w = 0` and
//! `v_SC = v_BL` exactly (no sliding, the single-layer limit), large `C_f` a sliding
//! velocity proportional to `1/C_f`, and small `C_f` fast sliding (a stiff problem for the
//! time stepper, not for this projection). `C_f` is the dimensionless `C_f* = C_f R/eta_ext`.
//!
//! The projected `w` is tangential in the weak sense (`P_t` applied before projecting);
//! pointwise its normal part is a discretisation error, measured by
//! [`Sliding::normal_fraction`].

use std::sync::Arc;

use super::{MassMatrix, MembraneError, MembraneQuadrature};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// Per-geometry sliding operator.
#[derive(Clone, Debug)]
pub struct Sliding {
    quad: Arc<MembraneQuadrature>,
    mass: Arc<MassMatrix>,
    /// Unit normal and `w_q J_q` at every quadrature point (flat order).
    points: Vec<(Point, f64)>,
}

/// Checks `0 < C_f <= +inf` (NaN rejected).
fn check_friction(friction: f64) -> Result<(), MembraneError> {
    if friction > 0.0 {
        Ok(())
    } else {
        Err(MembraneError::InvalidParameter {
            name: "friction",
            value: friction,
            allowed: "0 < C_f <= +inf",
        })
    }
}

impl Sliding {
    /// Prepares the operator on the surface `ctrl` (`mass` of the same geometry).
    pub fn new(
        quad: Arc<MembraneQuadrature>,
        ctrl: &[Point],
        mass: Arc<MassMatrix>,
    ) -> Result<Self, MembraneError> {
        let points = quad
            .points(ctrl)?
            .into_iter()
            .map(|(p, wj): (SurfacePoint, f64)| (p.normal(), wj))
            .collect();
        Ok(Self { quad, mass, points })
    }

    /// `T q`: `int_S N_i (I - n n) f dS` for `f = sum_j q_j N_j`.
    pub fn tangential_load(&self, force_density: &[Point]) -> Result<Vec<Point>, MembraneError> {
        self.quad.check_field("force density", force_density)?;
        Ok(self.quad.load_vector(|flat, q| {
            let (n, wj) = self.points[flat];
            let b = &q.basis;
            let f: Point = b
                .indices
                .iter()
                .zip(&b.value)
                .map(|(&j, &v)| force_density[j] * v)
                .sum();
            (f - n * n.dot(&f)) * wj
        }))
    }

    /// The L2 projection of `(I - n n) f` onto the Loop space: `M^-1 T q`.
    pub fn tangential_projection(
        &self,
        force_density: &[Point],
    ) -> Result<Vec<Point>, MembraneError> {
        Ok(self.mass.solve(&self.tangential_load(force_density)?))
    }

    /// Sliding velocity `w = v_SC - v_BL = (1/C_f) M^-1 T q_SC`, from the cytoskeleton force
    /// density `q_SC` (Loop coefficients, `M q = F`); `C_f = +inf` gives exactly zero.
    pub fn sliding_velocity(
        &self,
        force_density: &[Point],
        friction: f64,
    ) -> Result<Vec<Point>, MembraneError> {
        check_friction(friction)?;
        self.quad.check_field("force density", force_density)?;
        let inv = 1.0 / friction;
        if inv == 0.0 {
            return Ok(vec![Point::zeros(); force_density.len()]);
        }
        Ok(self
            .tangential_projection(force_density)?
            .into_iter()
            .map(|p| p * inv)
            .collect())
    }

    /// `v_SC = v_BL + w`.
    pub fn cytoskeleton_velocity(
        &self,
        bilayer_velocity: &[Point],
        force_density: &[Point],
        friction: f64,
    ) -> Result<Vec<Point>, MembraneError> {
        self.quad
            .check_field("bilayer velocity", bilayer_velocity)?;
        let w = self.sliding_velocity(force_density, friction)?;
        Ok(bilayer_velocity
            .iter()
            .zip(&w)
            .map(|(v, w)| v + w)
            .collect())
    }

    /// `||w.n||_L2 / ||w||_L2` of a velocity field `w` (Loop coefficients) on this surface:
    /// how far from tangential it is (0 for an exactly tangential field).
    pub fn normal_fraction(&self, w: &[Point]) -> Result<f64, MembraneError> {
        self.quad.check_field("velocity", w)?;
        let tab = self.quad.tabulation();
        let (mut num, mut den) = (0.0, 0.0);
        for (e, row) in tab.elements.iter().enumerate() {
            for (k, q) in row.iter().enumerate() {
                let (n, wj) = self.points[self.quad.offset(e) + k];
                let b = &q.basis;
                let v: Point = b
                    .indices
                    .iter()
                    .zip(&b.value)
                    .map(|(&j, &c)| w[j] * c)
                    .sum();
                let vn = n.dot(&v);
                num += wj * vn * vn;
                den += wj * v.norm_squared();
            }
        }
        Ok(if den > 0.0 { (num / den).sqrt() } else { 0.0 })
    }
}
