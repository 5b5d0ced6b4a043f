//! The mobility: the map from a force density on the membrane to the membrane velocity it
//! induces, `v = Mob(f)`, both given by Loop coefficients on the control points.
//!
//! The real mobility is the Stokes boundary-integral solve (`v = P(v_inf + G f)` without
//! the projection, from the Stokes module). The tension solve of
//! [`super::incompressibility`] only sees it through [`Mobility`], so that it can be
//! developed and tested with the simple SPD stand-ins below:
//!
//! - [`LocalDrag`]: `v = f / c` (a membrane in a medium of uniform drag `c`);
//! - [`ProjectedDrag`]: `v = (1/c)(f - u (h.f)/(h.u))`, `u = M^-1 h`, the drag mobility
//!   made to conserve one linear functional `h.X` (e.g. the volume, `h = dV/dX`), as the
//!   Stokes mobility conserves the volume. In terms of nodal forces `F = M f` this is
//!   `v = K F` with `K = (1/c)(M^-1 - M^-1 h h^T M^-1 / (h^T M^-1 h))`, symmetric positive
//!   semi-definite with null space `span{h}` in the sense `h^T K = 0`.

use super::MassMatrix;
use super::{check_positive, MembraneError};
use crate::mesh::Point;

/// Error of a mobility evaluation (e.g. a Stokes solve that did not converge).
pub type MobilityError = Box<dyn std::error::Error + Send + Sync>;

/// Velocity (Loop coefficients at the control points) induced by a force density (Loop
/// coefficients `q`, `f = sum q_i N_i`, the force per area the membrane exerts on the fluid).
pub trait Mobility {
    /// `v = Mob(q)`.
    fn velocity(&self, force_density: &[Point]) -> Result<Vec<Point>, MobilityError>;
}

/// `v = f / c`.
#[derive(Clone, Copy, Debug)]
pub struct LocalDrag {
    drag: f64,
}

impl LocalDrag {
    /// Drag coefficient `c > 0`.
    pub fn new(drag: f64) -> Result<Self, MembraneError> {
        check_positive("drag", drag, false)?;
        Ok(Self { drag })
    }
}

impl Mobility for LocalDrag {
    fn velocity(&self, force_density: &[Point]) -> Result<Vec<Point>, MobilityError> {
        Ok(force_density.iter().map(|f| f / self.drag).collect())
    }
}

/// Drag mobility that conserves the functional `h . X` (see the module documentation).
#[derive(Clone, Debug)]
pub struct ProjectedDrag {
    drag: f64,
    h: Vec<Point>,
    /// `u = M^-1 h`.
    u: Vec<Point>,
    /// `h . u`.
    hu: f64,
}

impl ProjectedDrag {
    /// `c > 0`; `h` the gradient of the conserved functional (e.g. `dV_h/dX`), not zero.
    pub fn new(drag: f64, mass: &MassMatrix, h: Vec<Point>) -> Result<Self, MembraneError> {
        check_positive("drag", drag, false)?;
        if h.len() != mass.dim() {
            return Err(MembraneError::WrongFieldLength {
                what: "conserved-functional gradient",
                got: h.len(),
                expected: mass.dim(),
            });
        }
        let u = mass.solve(&h);
        let hu: f64 = h.iter().zip(&u).map(|(a, b)| a.dot(b)).sum();
        check_positive("h^T M^-1 h", hu, false)?;
        Ok(Self { drag, h, u, hu })
    }
}

impl Mobility for ProjectedDrag {
    fn velocity(&self, force_density: &[Point]) -> Result<Vec<Point>, MobilityError> {
        let hf: f64 = self
            .h
            .iter()
            .zip(force_density)
            .map(|(a, b)| a.dot(b))
            .sum();
        let s = hf / self.hu;
        Ok(force_density
            .iter()
            .zip(&self.u)
            .map(|(f, u)| (f - u * s) / self.drag)
            .collect())
    }
}
