//! Helfrich bending energy `W = int_S (k_b/2) (2H + C0)^2 dS` per current area.
//!
//! # Sign convention
//!
//! Outward normal, `H = (1/2) a^ab b_ab` with `b_ab = x_ab . n`, so a sphere of radius `R`
//! has `H = -1/R`. The spontaneous curvature is `C0 = -2 H0` (paper, eq. 2.4): a sphere of
//! radius `R` has zero bending energy when `C0 = 2/R`, and `C0 > 0` favours convex shapes.
//! The paper's quasi-spherical reference with `C0* = 4` is therefore "positive curvature":
//! its preferred radius is `2/C0 = 0.5`.
//!
//! # Sphere loads (the analytic checks)
//!
//! On a sphere of radius `R`: `W(R) = 4 pi R^2 (k_b/2)(C0 - 2/R)^2 = 2 pi k_b (C0 R - 2)^2`,
//! so `W = 8 pi k_b` for `C0 = 0` at every radius, and `dW/dR = 4 pi k_b C0 (C0 R - 2)`.
//! By virtual work (`dW = -int f.n dR dS` for a uniform radial displacement), the
//! force density on the fluid is uniform and normal,
//!
//! ```text
//! f = -(dW/dR)/(4 pi R^2) n = -k_b C0 (C0 R - 2)/R^2 n.
//! ```
//!
//! It vanishes for `C0 = 0` (the sphere is a critical point of the Willmore energy) and at
//! the preferred radius `R = 2/C0`; for `C0 R > 2` it points inward (the membrane wants a
//! smaller sphere).
//!
//! # Discrete density and its gradient
//!
//! With `nu = a_1 x a_2`, `J = |nu|`, `n = nu/J`, `det A = J^2` and
//! `P = A_22 (a_11.nu) - 2 A_12 (a_12.nu) + A_11 (a_22.nu)`, the mean curvature is
//! `H = P / (2 J^3)` and the density per parametric area is
//! `Phi = (k_b/2) u^2 J`, `u = P/J^3 + C0 = 2H + C0`. Its gradient:
//!
//! ```text
//! dP/da_11 = A_22 nu,   dP/da_12 = -2 A_12 nu,   dP/da_22 = A_11 nu,
//! c = A_22 a_11 - 2 A_12 a_12 + A_11 a_22,
//! dP/da_1 = 2 (a_22.nu) a_1 - 2 (a_12.nu) a_2 + a_2 x c,
//! dP/da_2 = 2 (a_11.nu) a_2 - 2 (a_12.nu) a_1 + c x a_1,
//! dJ/da_1 = a_2 x n,    dJ/da_2 = n x a_1,
//! du = J^-3 dP - 3 P J^-4 dJ,     dPhi = k_b u J du + (k_b/2) u^2 dJ.
//! ```
//!
//! The Gaussian-curvature term is omitted (Gauss-Bonnet: it is constant for a closed
//! surface of fixed topology).

use std::sync::Arc;

use super::{
    check_positive, density_forces, DensityError, LocalGradient, MembraneEnergy, MembraneError,
    MembraneQuadrature, PointDensity,
};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// Helfrich bending with modulus `k_b` and spontaneous curvature `C0`.
#[derive(Clone, Debug)]
pub struct Helfrich {
    quad: Arc<MembraneQuadrature>,
    bending_modulus: f64,
    spontaneous_curvature: f64,
}

impl Helfrich {
    /// `k_b > 0` (dimensionless `K = k_b/(R^2 mu_s)`, about 5e-3 for the RBC) and any finite
    /// `C0` (in units of `1/R`).
    pub fn new(
        quad: Arc<MembraneQuadrature>,
        bending_modulus: f64,
        spontaneous_curvature: f64,
    ) -> Result<Self, MembraneError> {
        check_positive("bending_modulus", bending_modulus, false)?;
        if !spontaneous_curvature.is_finite() {
            return Err(MembraneError::InvalidParameter {
                name: "spontaneous_curvature",
                value: spontaneous_curvature,
                allowed: "any finite value",
            });
        }
        Ok(Self {
            quad,
            bending_modulus,
            spontaneous_curvature,
        })
    }

    /// `k_b`.
    pub fn bending_modulus(&self) -> f64 {
        self.bending_modulus
    }

    /// `C0`.
    pub fn spontaneous_curvature(&self) -> f64 {
        self.spontaneous_curvature
    }

    /// Analytic force density on the fluid for a sphere of radius `r`, along the outward
    /// normal: `-k_b C0 (C0 R - 2)/R^2` (module documentation).
    pub fn sphere_normal_load(&self, r: f64) -> f64 {
        let c0 = self.spontaneous_curvature;
        -self.bending_modulus * c0 * (c0 * r - 2.0) / (r * r)
    }

    /// Analytic energy of a sphere of radius `r`: `2 pi k_b (C0 R - 2)^2`.
    pub fn sphere_energy(&self, r: f64) -> f64 {
        let c0 = self.spontaneous_curvature;
        2.0 * std::f64::consts::PI * self.bending_modulus * (c0 * r - 2.0).powi(2)
    }
}

impl PointDensity for Helfrich {
    /// Both fundamental forms, not the position.
    fn reads(&self) -> [bool; 6] {
        [false, true, true, true, true, true]
    }

    fn density(
        &self,
        _flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        let k = self.bending_modulus;
        let (a1, a2) = (p.a1, p.a2);
        let nu = a1.cross(&a2);
        let j = nu.norm();
        if !(j > 0.0 && j.is_finite()) {
            return Err(DensityError::Surface(j));
        }
        let (m11, m12, m22) = (a1.dot(&a1), a1.dot(&a2), a2.dot(&a2));
        let (b11, b12, b22) = (p.a11.dot(&nu), p.a12.dot(&nu), p.a22.dot(&nu));
        let pp = m22 * b11 - 2.0 * m12 * b12 + m11 * b22;
        let j3 = j * j * j;
        let u = pp / j3 + self.spontaneous_curvature;
        if let Some(g) = grad {
            let n = nu / j;
            let c = m22 * p.a11 - 2.0 * m12 * p.a12 + m11 * p.a22;
            let dp1 = 2.0 * b22 * a1 - 2.0 * b12 * a2 + a2.cross(&c);
            let dp2 = 2.0 * b11 * a2 - 2.0 * b12 * a1 + c.cross(&a1);
            let dj1 = a2.cross(&n);
            let dj2 = n.cross(&a1);
            // dPhi = k u J (dP/J^3 - 3 P dJ/J^4) + (k/2) u^2 dJ
            let cp = k * u / (j * j); // coefficient of dP
            let cj = -3.0 * k * u * pp / j3 + 0.5 * k * u * u; // coefficient of dJ
            *g = LocalGradient {
                x: Point::zeros(),
                a1: cp * dp1 + cj * dj1,
                a2: cp * dp2 + cj * dj2,
                a11: (cp * m22) * nu,
                a12: (-2.0 * cp * m12) * nu,
                a22: (cp * m11) * nu,
            };
        }
        Ok(0.5 * k * u * u * j)
    }
}

impl MembraneEnergy for Helfrich {
    fn name(&self) -> &'static str {
        "helfrich"
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        super::assemble(&self.quad, ctrl, self, None)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        density_forces(&self.quad, ctrl, self, forces)
    }
}
