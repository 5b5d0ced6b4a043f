//! In-plane hyperelastic membrane laws measured against a reference (stress-free) surface
//! with the same connectivity: Skalak and neo-Hookean.
//!
//! # Kinematics
//!
//! At a quadrature point the current and reference surfaces share the parameters
//! `(xi, eta)`. With covariant metrics `A_ab = a_a . a_b` (current) and `A0_ab` (reference),
//! the right Cauchy-Green tensor has the invariants
//!
//! ```text
//! lambda1^2 + lambda2^2 = tr(A0^-1 A),    lambda1^2 lambda2^2 = det A / det A0,
//! I1 = lambda1^2 + lambda2^2 - 2,         I2 = lambda1^2 lambda2^2 - 1,
//! ```
//!
//! with `lambda1, lambda2` the principal stretches. The energy is per *reference* area:
//! `W = int_{S0} w(I1, I2) dS0`, so `Phi = sqrt(det A0) w` per parametric area.
//!
//! # Laws
//!
//! - Skalak (Skalak et al. 1973): `w = (G_s/4) (I1^2 + 2 I1 - 2 I2 + C I2^2)`, shear modulus
//!   `G_s`, area-dilatation ratio `C` (the area modulus is `G_s (1 + 2C)`).
//! - Neo-Hookean, in the incompressible-membrane form used for capsules (Barthes-Biesel,
//!   Lac et al. 2004): `w = (G_s/2) (lambda1^2 + lambda2^2 + 1/(lambda1^2 lambda2^2) - 3)
//!   = (G_s/2) (I1 - 1 + 1/(I2 + 1))`.
//!
//! # Gradient (used for the nodal forces)
//!
//! With `g^ab = (A0^-1)^ab`: `d tr(A0^-1 A)/d a_1 = 2 (g^11 a_1 + g^12 a_2)`,
//! `d tr(A0^-1 A)/d a_2 = 2 (g^12 a_1 + g^22 a_2)`, `d det A/d a_1 = 2 (A_22 a_1 - A_12 a_2)`,
//! `d det A/d a_2 = 2 (A_11 a_2 - A_12 a_1)`; then
//! `dPhi/d a_k = sqrt(det A0) (w_1 dI1/d a_k + w_2 dI2/d a_k)` with `w_1 = dw/dI1`,
//! `w_2 = dw/dI2`.
//!
//! # Isotropic tension (the analytic check)
//!
//! Under an isotropic stretch `lambda1 = lambda2 = s` the Cauchy tension (force per current
//! length) is `T = (1/s) dw/dlambda1`:
//!
//! ```text
//! Skalak:       dw/dlambda1 = G_s lambda1 (lambda1^2 - 1 + C lambda2^2 I2)
//!               => T = G_s (s^2 - 1) (1 + C s^2 (s^2 + 1)),
//! neo-Hookean:  dw/dlambda1 = G_s (lambda1 - lambda1^-3 lambda2^-2)
//!               => T = G_s (1 - s^-6).
//! ```
//!
//! For a sphere of reference radius `R0` inflated to `R = s R0`, `W(s) = 4 pi R0^2 w(s, s)`
//! and `dW/ds = 8 pi R0^2 dw/dlambda1 = 8 pi R0^2 s T`. A uniform radial virtual
//! displacement `dR n` changes `W` by `dW = -int f.n dR dS`, so the force density the
//! membrane exerts on the fluid is `f = -(dW/dR)/(4 pi R^2) n = -(2T/R) n` (inward for
//! `T > 0`), i.e. `f = 2 T H n` with `H = -1/R`: the uniform normal load `2T/R`
//! (`2T/s` for `R0 = 1`).

use std::sync::Arc;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{
    check_positive, density_forces, DensityError, LocalGradient, MembraneEnergy, MembraneError,
    MembraneQuadrature, PointDensity,
};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// A strain-energy function `w(I1, I2)` per unit reference area: what a hyperelastic
/// law provides ([`Hyperelastic::with_law`] takes any). A new law is one implementation of
/// this trait (`examples/evans_law.rs` is one, tested in `tests/physics/membrane.rs`); to make it
/// selectable in scene files it also becomes a variant of [`HyperelasticLaw`].
pub trait StrainEnergy: Send + Sync + std::fmt::Debug {
    /// Short name ("skalak", ...).
    fn name(&self) -> &'static str;
    /// `(w, dw/dI1, dw/dI2)` at `(I1, I2)`.
    fn density(&self, i1: f64, i2: f64) -> (f64, f64, f64);
    /// The Cauchy tension `T(s)` under the isotropic stretch `s` (`T = (1/s) dw/dlambda1`
    /// at `lambda1 = lambda2 = s`): the law's analytic check on an inflated sphere.
    fn isotropic_tension(&self, s: f64) -> f64;
    /// Energy per reference area under principal stretches `(l1, l2)`.
    fn density_from_stretches(&self, l1: f64, l2: f64) -> f64 {
        let (a, b) = (l1 * l1, l2 * l2);
        self.density(a + b - 2.0, a * b - 1.0).0
    }
}

/// The built-in strain-energy functions of the two invariants (the laws a scene names).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case")]
pub enum HyperelasticLaw {
    /// `w = (G_s/4)(I1^2 + 2 I1 - 2 I2 + C I2^2)`.
    Skalak {
        /// `G_s > 0` (1 for the cytoskeleton in units of `mu_s`).
        shear_modulus: f64,
        /// `C >= 0` (paper: 80 for capsules, 2 for the cytoskeleton of double layers).
        area_ratio: f64,
    },
    /// `w = (G_s/2)(I1 - 1 + 1/(I2 + 1))`.
    NeoHookean {
        /// `G_s > 0`.
        shear_modulus: f64,
    },
}

impl HyperelasticLaw {
    /// Checks `G_s > 0` and (Skalak) `C >= 0`, all finite.
    pub fn validate(&self) -> Result<(), MembraneError> {
        match *self {
            HyperelasticLaw::Skalak {
                shear_modulus,
                area_ratio,
            } => {
                check_positive("shear_modulus", shear_modulus, false)?;
                check_positive("area_ratio", area_ratio, true)
            }
            HyperelasticLaw::NeoHookean { shear_modulus } => {
                check_positive("shear_modulus", shear_modulus, false)
            }
        }
    }
}

impl StrainEnergy for HyperelasticLaw {
    /// `(w, dw/dI1, dw/dI2)` at `(I1, I2)`.
    #[inline]
    fn density(&self, i1: f64, i2: f64) -> (f64, f64, f64) {
        match *self {
            HyperelasticLaw::Skalak {
                shear_modulus: g,
                area_ratio: c,
            } => (
                0.25 * g * (i1 * i1 + 2.0 * i1 - 2.0 * i2 + c * i2 * i2),
                0.5 * g * (i1 + 1.0),
                0.5 * g * (c * i2 - 1.0),
            ),
            HyperelasticLaw::NeoHookean { shear_modulus: g } => {
                let j2 = i2 + 1.0;
                (
                    0.5 * g * (i1 - 1.0 + 1.0 / j2),
                    0.5 * g,
                    -0.5 * g / (j2 * j2),
                )
            }
        }
    }

    /// Cauchy tension `T(s)` under the isotropic stretch `s` (see the module documentation).
    fn isotropic_tension(&self, s: f64) -> f64 {
        let s2 = s * s;
        match *self {
            HyperelasticLaw::Skalak {
                shear_modulus: g,
                area_ratio: c,
            } => g * (s2 - 1.0) * (1.0 + c * s2 * (s2 + 1.0)),
            HyperelasticLaw::NeoHookean { shear_modulus: g } => g * (1.0 - s.powi(-6)),
        }
    }

    fn name(&self) -> &'static str {
        match self {
            HyperelasticLaw::Skalak { .. } => "skalak",
            HyperelasticLaw::NeoHookean { .. } => "neo-hookean",
        }
    }
}

/// Reference data at one quadrature point.
#[derive(Clone, Copy, Debug)]
struct RefPoint {
    /// `g^11, g^12, g^22` (inverse reference metric).
    inv: [f64; 3],
    /// `det A0`.
    det: f64,
    /// `sqrt(det A0)`.
    jac: f64,
}

/// A hyperelastic membrane: law plus reference surface (the reference control points on
/// the same mesh), evaluated with the shared quadrature.
#[derive(Clone, Debug)]
pub struct Hyperelastic {
    quad: Arc<MembraneQuadrature>,
    law: Arc<dyn StrainEnergy>,
    reference: Vec<RefPoint>,
}

impl Hyperelastic {
    /// Builds the term; `reference` are the control points of the stress-free surface.
    pub fn new(
        quad: Arc<MembraneQuadrature>,
        law: HyperelasticLaw,
        reference: &[Point],
    ) -> Result<Self, MembraneError> {
        law.validate()?;
        Self::with_law(quad, Arc::new(law), reference)
    }

    /// Builds the term with any strain-energy function (its parameters checked by whoever
    /// built it).
    pub fn with_law(
        quad: Arc<MembraneQuadrature>,
        law: Arc<dyn StrainEnergy>,
        reference: &[Point],
    ) -> Result<Self, MembraneError> {
        let mut s = Self {
            quad,
            law,
            reference: Vec::new(),
        };
        s.set_reference(reference)?;
        Ok(s)
    }

    /// Replaces the reference surface (e.g. the advected bilayer reference map).
    pub fn set_reference(&mut self, reference: &[Point]) -> Result<(), MembraneError> {
        let pts = self.quad.points(reference).map_err(|e| match e {
            MembraneError::DegenerateSurface {
                element,
                xi,
                eta,
                jacobian,
            } => MembraneError::DegenerateReference {
                element,
                xi,
                eta,
                jacobian,
            },
            other => other,
        })?;
        self.reference = pts
            .iter()
            .map(|(p, _)| {
                let m = p.metric();
                let det = m.determinant();
                RefPoint {
                    inv: [m[(1, 1)] / det, -m[(0, 1)] / det, m[(0, 0)] / det],
                    det,
                    jac: det.sqrt(),
                }
            })
            .collect();
        Ok(())
    }

    /// The law.
    pub fn law(&self) -> &dyn StrainEnergy {
        self.law.as_ref()
    }

    /// Local area ratio `sqrt(det A / det A0) = lambda1 lambda2` at every quadrature point
    /// (flat order), e.g. for the local relative area change of the cytoskeleton.
    pub fn area_ratios(&self, ctrl: &[Point]) -> Result<Vec<f64>, MembraneError> {
        let pts = self.quad.points(ctrl)?;
        Ok(pts
            .iter()
            .zip(&self.reference)
            .map(|((p, _), r)| p.jacobian() / r.jac)
            .collect())
    }
}

impl PointDensity for Hyperelastic {
    /// The first fundamental form only.
    fn reads(&self) -> [bool; 6] {
        [false, true, true, false, false, false]
    }

    fn density(
        &self,
        flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        let r = &self.reference[flat];
        let (a1, a2) = (p.a1, p.a2);
        let (m11, m12, m22) = (a1.dot(&a1), a1.dot(&a2), a2.dot(&a2));
        let det = m11 * m22 - m12 * m12;
        if !(det > 0.0 && det.is_finite()) {
            return Err(DensityError::Surface(det.max(0.0).sqrt()));
        }
        let [g11, g12, g22] = r.inv;
        let i1 = g11 * m11 + 2.0 * g12 * m12 + g22 * m22 - 2.0;
        let i2 = det / r.det - 1.0;
        let (w, w1, w2) = self.law.density(i1, i2);
        if let Some(g) = grad {
            let c2 = w2 / r.det;
            let d1: Vector3<f64> =
                2.0 * w1 * (g11 * a1 + g12 * a2) + 2.0 * c2 * (m22 * a1 - m12 * a2);
            let d2: Vector3<f64> =
                2.0 * w1 * (g12 * a1 + g22 * a2) + 2.0 * c2 * (m11 * a2 - m12 * a1);
            *g = LocalGradient {
                a1: r.jac * d1,
                a2: r.jac * d2,
                ..LocalGradient::default()
            };
        }
        Ok(r.jac * w)
    }
}

impl MembraneEnergy for Hyperelastic {
    fn name(&self) -> &'static str {
        self.law.name()
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        super::assemble(&self.quad, ctrl, self, None)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        density_forces(&self.quad, ctrl, self, forces)
    }
}
