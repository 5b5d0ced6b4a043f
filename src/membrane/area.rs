//! Area and volume terms: the global area constraint (penalty with modulus `k_s`), a
//! global volume constraint, and the energy `int_S gamma dS` of a given tension field.
//!
//! # Global area
//!
//! `W = (k_s/2) (S - S0)^2 / S0`, so `dW = T dS` with the isotropic tension
//! `T = k_s (S - S0)/S0` (paper section 2.2: "a contribution of the same type as W^gamma with
//! gamma replaced by the constant tension k_s (S - S0)/S0"). Since `dS = int_S div_s(dx) dS
//! = -int_S 2H n.dx dS` on a closed surface, the force density is `f = 2 T H n`
//! (`-2T/R n` on a sphere: inward for a stretched membrane).
//!
//! Discrete: `S_h = sum_q w_q |a_1 x a_2|`, `dJ/da_1 = a_2 x n`, `dJ/da_2 = n x a_1`.
//!
//! # Global volume
//!
//! `V_h = sum_q w_q (1/3) (x - c).(a_1 x a_2)` (divergence theorem; `c` the mean control
//! point, see [`volume`]), `W = (k_v/2)(V - V0)^2/V0`,
//! `dW = P dV` with `P = k_v (V - V0)/V0`: the force density is `f = -P n` (a pressure
//! difference `p_in - p_out = -P` holding the volume). Gradient of the density:
//! `d/dx = nu/3`, `d/da_1 = (a_2 x x)/3`, `d/da_2 = (x x a_1)/3`.
//!
//! # Tension field
//!
//! `W^gamma = int_S gamma dS` with `gamma = sum_j gamma_j N_j` held fixed: its nodal force
//! `F = -dW/dX = -D^T gamma` is the tension force of the incompressibility constraint
//! ([`super::incompressibility`]); continuous form `f = 2 gamma H n + grad_s gamma`.

use std::sync::Arc;

use super::{
    assemble, check_positive, density_forces, DensityError, LocalGradient, MembraneEnergy,
    MembraneError, MembraneQuadrature, PointDensity,
};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// Area density `J` per parametric area (gradient as in the module documentation).
struct AreaDensity;

impl PointDensity for AreaDensity {
    fn reads(&self) -> [bool; 6] {
        [false, true, true, false, false, false]
    }

    fn density(
        &self,
        _flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        area_element(p, grad)
    }
}

/// The area element `J = |a_1 x a_2|` at `p` and, if asked, its gradient (`dJ/da_1 = a_2 x
/// n`, `dJ/da_2 = n x a_1`, the other fields zero); errors if `J` is not positive.
pub fn area_element(
    p: &SurfacePoint,
    grad: Option<&mut LocalGradient>,
) -> Result<f64, DensityError> {
    let nu = p.a1.cross(&p.a2);
    let j = nu.norm();
    if !(j > 0.0 && j.is_finite()) {
        return Err(DensityError::Surface(j));
    }
    if let Some(g) = grad {
        let n = nu / j;
        *g = LocalGradient {
            a1: p.a2.cross(&n),
            a2: n.cross(&p.a1),
            ..LocalGradient::default()
        };
    }
    Ok(j)
}

/// Volume density `(1/3) (x - c).(a_1 x a_2)` about the fixed point `c`.
struct VolumeDensity(Point);

impl PointDensity for VolumeDensity {
    fn reads(&self) -> [bool; 6] {
        [true, true, true, false, false, false]
    }

    fn density(
        &self,
        _flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        let nu = p.a1.cross(&p.a2);
        let x = p.x - self.0;
        if let Some(g) = grad {
            *g = LocalGradient {
                x: nu / 3.0,
                a1: p.a2.cross(&x) / 3.0,
                a2: x.cross(&p.a1) / 3.0,
                ..LocalGradient::default()
            };
        }
        Ok(x.dot(&nu) / 3.0)
    }
}

/// Discrete area `S_h` and, if asked, its gradient `dS_h/dX` (= `D^T 1`).
pub fn area(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    gradient: Option<&mut [Point]>,
) -> Result<f64, MembraneError> {
    assemble(quad, ctrl, &AreaDensity, gradient)
}

/// Discrete enclosed volume `V_h` and, if asked, its gradient `dV_h/dX`
/// (`~ int_S N_i n dS`).
///
/// `V_h = (1/3) sum_q w_q (x_q - c).nu_q` with `c = (1/n) sum_i X_i` the mean control
/// point. For exact integration `int nu = 0` and `c` drops out; with quadrature (inexact on
/// the non-polynomial corner triangles of the valence-5 elements, share `4^-depth`) it
/// makes `V_h` exactly translation invariant, so the volume force has zero resultant. The
/// gradient includes `c`'s dependence: `dV/dX_i = g_i - (1/n) sum_k g_k`, since
/// `dV/dc = -(1/3) sum_q w_q nu_q = -sum_k g_k` (`g` the gradient at fixed `c`).
pub fn volume(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    gradient: Option<&mut [Point]>,
) -> Result<f64, MembraneError> {
    quad.check_ctrl(ctrl)?;
    let c = ctrl.iter().sum::<Point>() / ctrl.len() as f64;
    match gradient {
        None => assemble(quad, ctrl, &VolumeDensity(c), None),
        Some(g) => {
            let v = assemble(quad, ctrl, &VolumeDensity(c), Some(&mut *g))?;
            let mean = g.iter().sum::<Point>() / g.len() as f64;
            g.iter_mut().for_each(|gi| *gi -= mean);
            Ok(v)
        }
    }
}

/// Which global quantity a [`GlobalConstraint`] penalises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlobalMeasure {
    /// Surface area `S`.
    Area,
    /// Enclosed volume `V`.
    Volume,
}

/// Global penalty `W = (k/2)(Q - Q0)^2/Q0` on the area (`k = k_s`, tension
/// `k_s (S - S0)/S0`) or the volume (`k = k_v`, pressure `k_v (V - V0)/V0`).
#[derive(Clone, Debug)]
pub struct GlobalConstraint {
    quad: Arc<MembraneQuadrature>,
    measure: GlobalMeasure,
    modulus: f64,
    reference: f64,
}

/// The global area constraint of the capsule models.
pub type AreaConstraint = GlobalConstraint;
/// A global volume constraint.
pub type VolumeConstraint = GlobalConstraint;

impl GlobalConstraint {
    /// Area penalty: `k_s >= 0` (paper: `k_s = 1e3 uN/m`, i.e. about 167 in units of
    /// `mu_s`), `S0 > 0`.
    pub fn area(
        quad: Arc<MembraneQuadrature>,
        modulus: f64,
        reference_area: f64,
    ) -> Result<Self, MembraneError> {
        check_positive("area_modulus", modulus, true)?;
        check_positive("reference_area", reference_area, false)?;
        Ok(Self {
            quad,
            measure: GlobalMeasure::Area,
            modulus,
            reference: reference_area,
        })
    }

    /// Volume penalty: `k_v >= 0`, `V0 > 0`.
    pub fn volume(
        quad: Arc<MembraneQuadrature>,
        modulus: f64,
        reference_volume: f64,
    ) -> Result<Self, MembraneError> {
        check_positive("volume_modulus", modulus, true)?;
        check_positive("reference_volume", reference_volume, false)?;
        Ok(Self {
            quad,
            measure: GlobalMeasure::Volume,
            modulus,
            reference: reference_volume,
        })
    }

    /// The measured quantity, and its gradient into `grad` if given.
    fn measure(&self, ctrl: &[Point], grad: Option<&mut [Point]>) -> Result<f64, MembraneError> {
        match self.measure {
            GlobalMeasure::Area => area(&self.quad, ctrl, grad),
            GlobalMeasure::Volume => volume(&self.quad, ctrl, grad),
        }
    }

    /// The measured quantity `Q(ctrl)` and its gradient `dQ/dX` into `grad`.
    pub fn measure_with_gradient(
        &self,
        ctrl: &[Point],
        grad: &mut [Point],
    ) -> Result<f64, MembraneError> {
        self.measure(ctrl, Some(grad))
    }

    /// The density of the measured quantity at `ctrl` (for the volume, about the mean
    /// control point of `ctrl`, held fixed): `Q = assemble(density)`.
    pub fn measure_density(&self, ctrl: &[Point]) -> Box<dyn PointDensity> {
        match self.measure {
            GlobalMeasure::Area => Box::new(AreaDensity),
            GlobalMeasure::Volume => Box::new(VolumeDensity(
                ctrl.iter().sum::<Point>() / ctrl.len() as f64,
            )),
        }
    }

    /// `d^2W/dQ^2 = k/Q0`: the weight of the rank-one part `-(k/Q0) (dQ/dX)(dQ/dX)^T` of the
    /// force Jacobian (the rest, `-(dW/dQ) d^2Q/dX^2`, is local).
    pub fn stiffness(&self) -> f64 {
        self.modulus / self.reference
    }

    /// `dW/dQ = k (Q - Q0)/Q0` at `ctrl`: the isotropic tension of an area constraint, the
    /// pressure of a volume constraint.
    pub fn tension(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        Ok(quadratic_penalty(self.modulus, self.measure(ctrl, None)?, self.reference).1)
    }
}

impl MembraneEnergy for GlobalConstraint {
    fn name(&self) -> &'static str {
        match self.measure {
            GlobalMeasure::Area => "area",
            GlobalMeasure::Volume => "volume",
        }
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        Ok(quadratic_penalty(self.modulus, self.measure(ctrl, None)?, self.reference).0)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        let q = self.measure(ctrl, Some(forces))?;
        let (w, t) = quadratic_penalty(self.modulus, q, self.reference);
        forces.iter_mut().for_each(|f| *f *= -t);
        Ok(w)
    }
}

/// `W = (k/2)(Q - Q0)^2/Q0` and its derivative `dW/dQ = k (Q - Q0)/Q0`.
fn quadratic_penalty(modulus: f64, value: f64, reference: f64) -> (f64, f64) {
    let d = value - reference;
    (0.5 * modulus * d * d / reference, modulus * d / reference)
}

/// `W = int_S gamma dS` for a tension field `gamma = sum_j gamma_j N_j` (held fixed).
#[derive(Clone, Debug)]
pub struct SurfaceTension {
    quad: Arc<MembraneQuadrature>,
    /// `gamma` at every quadrature point (flat order).
    at_points: Vec<f64>,
}

impl SurfaceTension {
    /// `gamma` given by its Loop coefficients (one per control point).
    pub fn new(quad: Arc<MembraneQuadrature>, gamma: &[f64]) -> Result<Self, MembraneError> {
        quad.check_field("tension", gamma)?;
        if let Some(&bad) = gamma.iter().find(|g| !g.is_finite()) {
            return Err(MembraneError::InvalidParameter {
                name: "tension",
                value: bad,
                allowed: "finite values",
            });
        }
        let at_points = quad
            .tabulation()
            .elements
            .iter()
            .flat_map(|row| row.iter().map(|q| q.basis.interpolate(gamma)))
            .collect();
        Ok(Self { quad, at_points })
    }
}

impl PointDensity for SurfaceTension {
    fn reads(&self) -> [bool; 6] {
        [false, true, true, false, false, false]
    }

    fn density(
        &self,
        flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        let gamma = self.at_points[flat];
        match grad {
            Some(g) => {
                let j = AreaDensity.density(flat, p, Some(&mut *g))?;
                g.a1 *= gamma;
                g.a2 *= gamma;
                Ok(gamma * j)
            }
            None => Ok(gamma * AreaDensity.density(flat, p, None)?),
        }
    }
}

impl MembraneEnergy for SurfaceTension {
    fn name(&self) -> &'static str {
        "tension"
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        assemble(&self.quad, ctrl, self, None)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        density_forces(&self.quad, ctrl, self, forces)
    }
}
