//! The Stokes mobility as a [`Mobility`]: the membrane velocity induced by a force density
//! alone (no background flow), `v = G f` in the boundary-integral sense with the viscosity
//! contrast of the operator.

use crate::membrane::{Mobility, MobilityError};
use crate::mesh::Point;
use crate::stokes::{BackgroundFlow, StokesOperator};

/// Adapter around one assembled [`StokesOperator`] (one geometry, one viscosity ratio).
pub struct StokesMobility<'op> {
    op: &'op StokesOperator,
}

impl<'op> StokesMobility<'op> {
    /// Wraps `op`.
    pub fn new(op: &'op StokesOperator) -> Self {
        Self { op }
    }
}

impl Mobility for StokesMobility<'_> {
    /// `v = G q` (control-point velocities from the force-density coefficients `q`, the force
    /// per area exerted by the membrane on the fluid).
    fn velocity(&self, force_density: &[Point]) -> Result<Vec<Point>, MobilityError> {
        Ok(self
            .op
            .velocity(force_density, &BackgroundFlow::None)?
            .control)
    }
}
