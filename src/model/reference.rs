//! Quasi-spherical reference shapes by relaxation with local area conservation.
//!
//! The paper's quasi-sphere "achieved through a relaxation process, corresponds to the
//! deflated shape of a vesicle with a reduced volume of v = 0.96". Here it is built on the
//! control mesh of the initial discocyte `X0` (same connectivity and point order) as a
//! *material map* of it: point `i` of the result is the stress-free position of material
//! point `i`. The cell is inflated from `v = 0.64` to `v* = 0.96` at fixed **nodal areas**
//! `A_j = int_S N_j dS` (the weak local incompressibility of the vesicle model, whose
//! Jacobian is the divergence operator `D` of [`crate::membrane::incompressibility`]), so
//! that the cytoskeleton has no isotropic prestress in the discocyte relative to the
//! reference, only shear.
//!
//! # Relaxation energy
//!
//! With `K = 1` (the minimiser depends on the ratios of the moduli only),
//!
//! ```text
//! E(X) = W_H(X; K, C0)                                        Helfrich (membrane::Helfrich)
//!      + (k_v/2) (V - V_t)^2 / V_t                            volume (GlobalConstraint::volume)
//!      + sum_j [ sigma_j (A_j - A0_j) + (k_a/2) (A_j - A0_j)^2 / A0_j ]   nodal areas
//!      + W_S(X; X0, G_r, C_r)                                 regulariser (Skalak)
//!      [+ W_s(X)                                              symmetry, below]
//! ```
//!
//! `A0_j` are the nodal areas of the discocyte. The nodal-area term is an augmented
//! Lagrangian: its nodal force is the tension force `-D^T gamma` of the field
//! `gamma_j = sigma_j + k_a (A_j - A0_j)/A0_j` ([`crate::membrane::SurfaceTension`]), and
//! after each minimisation `sigma_j <- gamma_j`, so that at convergence `A_j = A0_j` exactly
//! and `sigma` is the vesicle's tension field. The volume is held by the same device on the
//! penalty target: `V_t <- V_t + (V* - V)` after each minimisation (`V* = v* A0^{3/2} /
//! (6 sqrt(pi))`, `A0 = sum_j A0_j` the discocyte area, which the nodal areas conserve).
//! The constraints are *weak* (one per control point): the pointwise area ratio `J/J0` at
//! quadrature points is not constrained and deviates by a discretisation error (reported).
//! The Skalak term relative to the discocyte, with a small shear modulus `G_r` and a
//! pointwise area modulus `G_r (1 + 2 C_r)` small against `k_a` but not negligible, removes
//! the null space of tangential reparametrisations that leave every `A_j` unchanged (among
//! the maps with the right nodal areas it picks one of least shear) and damps the pointwise
//! oscillation of `J/J0` inside the supports of the `N_j`.
//!
//! # Symmetry ([`Symmetry::Axisymmetric`], the default)
//!
//! At `v* = 0.96` the oblate branch reached first from the discocyte is a saddle of the
//! Helfrich energy at fixed area and volume (Seifert, Berndl & Lipowsky 1991); unconstrained
//! ([`Symmetry::Free`]) the minimiser leaves it for the prolate minimum. To stay on the
//! oblate, axisymmetric branch, the low non-axisymmetric moments of the surface about its
//! symmetry axis are held at zero. With the frame `(e1, e2, e3)` of the initial shape
//! ([`symmetry_frame`]: eigenvectors of its area second moment `I = int_S (x - c)(x -
//! c)^T dS`, `c = int_S x dS / A` the area centroid, `e3` the symmetry axis) and the
//! components `(u, v, w)` of `y = x - c` along it, the six constraints are
//!
//! ```text
//! s_k = int_S P_k(y) dS / (A0 R_A^deg P_k),   R_A = sqrt(A0 / (4 pi)),
//! P_k = u^2 - v^2, 2 u v, 2 u w, 2 v w,   Re (u + i v)^3, Im (u + i v)^3
//! ```
//!
//! i.e. the `l = 2, m != 0` second moments `I_11 - I_22, 2 I_12, 2 I_13, 2 I_23` and the
//! `m = 3` moment (dimensionless; `s_k = O(1)` for an `O(1)` deformation of a unit
//! sphere). Only the `m = 0` second moment stays free among the second moments, so the
//! shape can only become oblate or prolate about `e3`. The `m = 3` pair is needed at
//! `C0* = 4`: with the four `l = 2` constraints only, that relaxation finds an unstable
//! triangular (`m = 3`) mode (amplitude `|int rho e^{3 i phi} dS| / int rho dS = 0.09`
//! after 11 stages at level 2) and never converges; at `C0 = 0` the `m = 3` moment stays at
//! `1e-7` without it. They are imposed by the same augmented Lagrangian,
//!
//! ```text
//! W_s = sum_k [ mu_k s_k + (k_s/2) s_k^2 ],    mu_k <- mu_k + k_s s_k after each stage,
//! ```
//!
//! with the exact gradient, centroid included: `ds_k/dX = ds_k/dX|_c + (ds_k/dc) dc/dX`,
//! where `(ds_k/dc) dc/dX = d/dX [int_S (ds_k/dc).(x - c) dS / A]|_c` because `int_S (x -
//! c) dS = 0` (and `ds_k/dc = -int grad P_k dS / (A0 R_A^deg) = 0` for the quadratic
//! `P_k`). At convergence `max_k |s_k| < symmetry_tol`. If the oblate shape is a
//! stationary point of the free problem (an unstable one), the multipliers, i.e. the
//! constraint forces, are small: the report gives `mu_k` and the ratio of the constraint
//! force to the bending force. The discrete discocyte is only icosahedrally symmetric
//! (`s_1 = -8.5e-5` at level 2), so holding `s_1 = 0` costs a small force.
//!
//! # Procedure
//!
//! 1. Continuation: the goal `V*_k` is ramped linearly in the reduced volume from that of the
//!    discocyte to `v*` over `continuation_steps` stages; then `V*_k = V*`.
//! 2. Each stage minimises `E` (+ `W_s` if axisymmetric) at fixed multipliers (`sigma`,
//!    `V_t`, `mu`) by L-BFGS ([`crate::linalg::lbfgs`]) with an Armijo backtracking line search, preconditioned by the
//!    lumped mass (discocyte nodal areas); trial points where the surface degenerates are
//!    rejected like an energy increase.
//! 3. Stop criterion of a stage: the energy decrease per unit time of the gradient flow
//!    `X' = M^-1 F` (`F = -dE/dX`, `M` the consistent mass matrix of the current surface,
//!    [`crate::membrane::MassMatrix`]), `-dE/dt = F^T M^-1 F = int_S |f|^2 dS` (`f` the
//!    residual force density), below `dissipation_tol`. The minimiser has the same fixed
//!    points as that gradient flow and decreases `E` at every step, like it; it is only
//!    faster (the flow is stiff, `dt ~ h^4 / K`).
//!    A stage also ends when `F^T M^-1 F` has dropped by `stage_reduction` from its start
//!    (inexact inner solves) or after `max_iterations`.
//! 4. Multiplier updates (above); stop when `max_j |A_j/A0_j - 1| < area_tol`,
//!    `|v - v*| < volume_tol`, `F^T M^-1 F < dissipation_tol` and (axisymmetric)
//!    `max_k |s_k| < symmetry_tol` after a stage at the final goal.
//!
//! # Outcome (measured in `docs/design.md`)
//!
//! Axisymmetric (level 2): an oblate shape, semi-axes of the equal-second-moment ellipsoid
//! 0.884, 1.298, 1.298 at `C0 = 0` and `C0* = 4`, short axis along the discocyte's axis;
//! multipliers `|mu_k| < 6.2e-3 K`, constraint force 4e-4 (`C0 = 0`) and 9e-5 (`C0* = 4`)
//! of the bending force (a stationary point of the free problem up to the mesh's
//! anisotropy). Free: the minimiser leaves the oblate saddle for a prolate shape of aspect
//! 1.5 (the Helfrich minimum at this reduced volume), nearly axisymmetric about a long axis
//! in the discocyte's plane. Prolate about `y` (discocyte axis `z`, level 2, `C0 = 0`):
//! semi-axes 0.9965, 0.9966, 1.4994, long axis along `y` to 1e-6, `W_H/(8 pi k_b)` =
//! 1.077155 against the free relaxation's 1.077156, constraint force 1.3e-3 of the bending
//! force: the free minimum, oriented (`tests/physics/reference.rs`, 27 s).

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::ModelError;
use crate::linalg::{lbfgs, LbfgsError, LbfgsParams, LbfgsReport, Objective};
use crate::measures::{reduced_volume, Measures};
use crate::membrane::area::area_element;
use crate::membrane::incompressibility::nodal_areas;
use crate::membrane::{
    assemble, total_forces, DensityError, GlobalConstraint, Helfrich, Hyperelastic,
    HyperelasticLaw, LocalGradient, MassMatrix, MembraneEnergy, MembraneError, MembraneQuadrature,
    PointDensity, SurfaceTension,
};
use crate::mesh::{flatten, unflatten, Point};
use crate::surface::SurfacePoint;

/// Symmetry imposed on the relaxation (module documentation, "Symmetry").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Symmetry {
    /// The non-axisymmetric moments `s_k` (the `l = 2, m != 0` second moments and the
    /// `m = 3` moment) about the initial shape's symmetry axis are held at zero: the shape
    /// stays on the axisymmetric (oblate) branch.
    #[default]
    Axisymmetric,
    /// No symmetry constraint: from the discocyte the minimiser leaves the oblate saddle
    /// for the prolate minimum (long axis in the discocyte's plane, its direction there
    /// picked by the mesh).
    Free,
    /// The same moments held at zero about the coordinate axis `x` instead of the
    /// discocyte's axis: the shape stays axisymmetric about `x` and relaxes to the prolate
    /// minimum with its long axis along `x` (which must lie in the discocyte's plane). The
    /// long axis is chosen, not left to the mesh.
    ProlateX,
    /// [`Symmetry::ProlateX`] about `y`.
    ProlateY,
    /// [`Symmetry::ProlateX`] about `z`.
    ProlateZ,
}

impl Symmetry {
    /// The coordinate axis a prolate relaxation is held axisymmetric about (`None` for the
    /// axisymmetric-about-the-discocyte and free relaxations).
    pub fn prolate_axis(self) -> Option<usize> {
        match self {
            Symmetry::Axisymmetric | Symmetry::Free => None,
            Symmetry::ProlateX => Some(0),
            Symmetry::ProlateY => Some(1),
            Symmetry::ProlateZ => Some(2),
        }
    }
}

/// Largest `|cos|` between a prolate reference's long axis and the discocyte's axis: the
/// long axis must lie in the discocyte's plane.
const PROLATE_AXIS_TOL: f64 = 1e-6;

/// The frame of the moments held at zero: the initial shape's own frame ([`symmetry_frame`])
/// or, for a prolate relaxation about the coordinate axis `a`, the frame `(e3, a x e3, a)`
/// whose third vector is `a` (so that the same moments make the shape axisymmetric about
/// `a`). Errors if `a` is not in the plane of the initial shape (perpendicular to `e3`).
fn constraint_frame(frame: &Matrix3<f64>, symmetry: Symmetry) -> Result<Matrix3<f64>, ModelError> {
    let Some(k) = symmetry.prolate_axis() else {
        return Ok(*frame);
    };
    let axis = Vector3::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
    let e3 = frame.column(2).into_owned();
    let c = axis.dot(&e3);
    if c.abs() > PROLATE_AXIS_TOL {
        return Err(ModelError::Invalid(format!(
            "reference_symmetry = {:?}: the prolate long axis must lie in the plane of the initial shape, but it makes cos = {c:.3} with its symmetry axis ({:.3}, {:.3}, {:.3}); allowed: an axis perpendicular to it",
            symmetry, e3.x, e3.y, e3.z
        )));
    }
    let e2 = axis.cross(&e3);
    Ok(Matrix3::from_columns(&[e3, e2, axis]))
}

/// Parameters of the quasi-sphere relaxation (moduli relative to the bending modulus,
/// `K = 1`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasiSphereParams {
    /// Target reduced volume `v*` (paper: 0.96).
    pub reduced_volume: f64,
    /// Spontaneous curvature `C0 R` (sign convention of [`Helfrich`]: `C0 > 0` favours
    /// convex shapes; paper: 0, or 4).
    pub spontaneous_curvature: f64,
    /// `k_v` of the volume penalty.
    pub volume_modulus: f64,
    /// `k_a` of the nodal-area augmented Lagrangian.
    pub area_modulus: f64,
    /// Shear modulus `G_r` of the Skalak regulariser.
    pub shear_modulus: f64,
    /// Area-dilatation ratio `C_r` of the Skalak regulariser (its pointwise area modulus is
    /// `G_r (1 + 2 C_r)`): damps the pointwise oscillation of `J/J0` that the weak nodal
    /// constraint leaves free.
    pub regulariser_area_ratio: f64,
    /// Number of continuation stages in the reduced volume (>= 1).
    pub continuation_steps: usize,
    /// Stage stop criterion on `F^T M^-1 F` (energy decrease per unit time of the gradient
    /// flow, in `K^2/R^2`).
    pub dissipation_tol: f64,
    /// A stage also stops when `F^T M^-1 F` has dropped by this factor from its value at
    /// the start of the stage (inexact inner solves; the last stage must meet
    /// `dissipation_tol`).
    pub stage_reduction: f64,
    /// Final tolerance on `max_j |A_j/A0_j - 1|`.
    pub area_tol: f64,
    /// Final tolerance on `|v - v*|`.
    pub volume_tol: f64,
    /// Largest number of stages (continuation + multiplier updates).
    pub max_stages: usize,
    /// Largest number of L-BFGS iterations of one stage.
    pub max_iterations: usize,
    /// L-BFGS memory.
    pub memory: usize,
    /// Symmetry constraint ([`Symmetry`]).
    pub symmetry: Symmetry,
    /// `k_s` of the moment augmented Lagrangian (axisymmetric relaxation only).
    pub symmetry_modulus: f64,
    /// Final tolerance on `max_k |s_k|` (axisymmetric relaxation only).
    pub symmetry_tol: f64,
}

impl QuasiSphereParams {
    /// The paper's quasi-sphere (`v* = 0.96`) with spontaneous curvature `c0` (`C0 R`), and
    /// the relaxation settings measured in `docs/design.md`.
    pub fn paper(c0: f64) -> Self {
        Self {
            reduced_volume: 0.96,
            spontaneous_curvature: c0,
            volume_modulus: 1e3,
            area_modulus: 1e3,
            shear_modulus: 1e-2,
            regulariser_area_ratio: 1e3,
            continuation_steps: 2,
            dissipation_tol: 1e-5,
            stage_reduction: 1e-2,
            area_tol: 1e-4,
            volume_tol: 1e-5,
            max_stages: 40,
            max_iterations: 1000,
            memory: 20,
            symmetry: Symmetry::Axisymmetric,
            symmetry_modulus: 1e3,
            symmetry_tol: 1e-6,
        }
    }

    /// The same with the symmetry constraint `symmetry`.
    pub fn with_symmetry(self, symmetry: Symmetry) -> Self {
        Self { symmetry, ..self }
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), ModelError> {
        let check = |name: &'static str, v: f64, ok: bool, allowed: &'static str| {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(ModelError::InvalidParameter {
                    name,
                    value: v,
                    allowed,
                })
            }
        };
        let v = self.reduced_volume;
        check("reduced_volume", v, v > 0.0 && v <= 1.0, "0 < value <= 1")?;
        let c0 = self.spontaneous_curvature;
        check("spontaneous_curvature", c0, true, "finite")?;
        for (name, x) in [
            ("volume_modulus", self.volume_modulus),
            ("area_modulus", self.area_modulus),
            ("shear_modulus", self.shear_modulus),
            ("regulariser_area_ratio", self.regulariser_area_ratio),
            ("dissipation_tol", self.dissipation_tol),
            ("stage_reduction", self.stage_reduction),
            ("area_tol", self.area_tol),
            ("volume_tol", self.volume_tol),
            ("symmetry_modulus", self.symmetry_modulus),
            ("symmetry_tol", self.symmetry_tol),
        ] {
            check(name, x, x > 0.0, "0 < value < inf")?;
        }
        for (name, n) in [
            ("continuation_steps", self.continuation_steps),
            ("max_stages", self.max_stages),
            ("max_iterations", self.max_iterations),
            ("memory", self.memory),
        ] {
            check(name, n as f64, n >= 1, "integer >= 1")?;
        }
        Ok(())
    }
}

/// One minimisation stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Reduced-volume goal of the stage.
    pub goal: f64,
    /// Relaxation energy after every accepted step (first entry: at the start of the
    /// stage); non-increasing by construction of the line search.
    pub energies: Vec<f64>,
    /// Final `F^T M^-1 F`.
    pub dissipation: f64,
    /// Whether the stage met `dissipation_tol` (otherwise it hit `max_iterations` or the
    /// line search stalled at round-off).
    pub converged: bool,
    /// Reduced volume and `max_j |A_j/A0_j - 1|` at the end of the stage.
    pub reduced_volume: f64,
    pub max_area_change: f64,
    /// `max_k |s_k|` at the end of the stage (measured for either symmetry).
    pub max_symmetry_residual: f64,
}

/// Measured result of a relaxation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasiSphereReport {
    pub params: QuasiSphereParams,
    /// Reduced volume of the initial shape and of the result.
    pub initial_reduced_volume: f64,
    pub reduced_volume: f64,
    /// Nodal area change `A_j/A0_j - 1`: max of the absolute value, RMS.
    pub max_nodal_area_change: f64,
    pub rms_nodal_area_change: f64,
    /// Pointwise area ratio `J/J0 - 1` at the quadrature points: max of the absolute value,
    /// RMS (weighted by the reference area).
    pub max_point_area_change: f64,
    pub rms_point_area_change: f64,
    /// Helfrich energy `W_H / (8 pi k_b)` of the initial shape and of the result (with the
    /// relaxation's `C0`).
    pub initial_bending: f64,
    pub bending: f64,
    /// Shear-regulariser energy of the result (units of `K`).
    pub regulariser: f64,
    /// Relaxation energy of the initial shape (first stage's functional) and of the result
    /// (last stage's functional).
    pub initial_energy: f64,
    pub final_energy: f64,
    /// The last stage's functional evaluated at the initial shape (compare with
    /// `final_energy`: the same functional).
    pub final_functional_at_initial: f64,
    /// Frame `(e1, e2, e3)` of the moments `s_k` (`e3` the axis of symmetry they measure):
    /// the initial shape's ([`symmetry_frame`]) or, for a prolate relaxation, the one whose
    /// `e3` is the chosen long axis ([`Symmetry::ProlateX`]).
    pub frame: [[f64; 3]; 3],
    /// The six non-axisymmetric moments `s_k` of the result in that frame (module
    /// documentation; large for [`Symmetry::Free`], which does not constrain them).
    pub symmetry_residual: Vec<f64>,
    /// Their multipliers `mu_k` at convergence (zero for [`Symmetry::Free`]); units of `K`.
    pub symmetry_multipliers: Vec<f64>,
    /// Size of the symmetry constraint force against the bending force at the result,
    /// `sqrt(F_s^T M^-1 F_s / F_H^T M^-1 F_H)` (`F_s = -sum_k mu_k ds_k/dX`; zero if free):
    /// small when the constrained shape is a stationary point of the free problem.
    pub symmetry_force_ratio: f64,
    /// Semi-axes (ascending) of the ellipsoid with the same volume second moment as the
    /// result, `a_k = sqrt(5 lambda_k / V)` (`lambda_k` the eigenvalues of
    /// `int_V (x - c)(x - c)^T dV`).
    pub semi_axes: [f64; 3],
    /// All stages.
    pub stages: Vec<Stage>,
    /// Total L-BFGS iterations and energy evaluations.
    pub iterations: usize,
    pub evaluations: usize,
}

/// Result: the reference control points and the report.
#[derive(Clone, Debug)]
pub struct QuasiSphere {
    pub control: Vec<Point>,
    pub report: QuasiSphereReport,
}

/// The nodal-area augmented Lagrangian term (module documentation).
#[derive(Clone, Debug)]
struct NodalAreaPenalty {
    quad: Arc<MembraneQuadrature>,
    reference: Vec<f64>,
    multiplier: Vec<f64>,
    modulus: f64,
}

impl NodalAreaPenalty {
    /// `gamma_j = sigma_j + k_a (A_j - A0_j)/A0_j` and the energy at the areas `a`.
    fn tension(&self, a: &[f64]) -> (Vec<f64>, f64) {
        let mut w = 0.0;
        let gamma = a
            .iter()
            .zip(&self.reference)
            .zip(&self.multiplier)
            .map(|((a, a0), s)| {
                let d = a - a0;
                w += s * d + 0.5 * self.modulus * d * d / a0;
                s + self.modulus * d / a0
            })
            .collect();
        (gamma, w)
    }
}

impl MembraneEnergy for NodalAreaPenalty {
    fn name(&self) -> &'static str {
        "nodal-area"
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        Ok(self.tension(&nodal_areas(&self.quad, ctrl)?).1)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        let (gamma, w) = self.tension(&nodal_areas(&self.quad, ctrl)?);
        SurfaceTension::new(self.quad.clone(), &gamma)?.forces(ctrl, forces)?;
        Ok(w)
    }
}

/// Area, area centroid `c = int x dS / A` and area second moment about it,
/// `I = int (x - c)(x - c)^T dS`, with the membrane quadrature.
fn area_moments(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
) -> Result<(f64, Point, Matrix3<f64>), MembraneError> {
    let pts = quad.points(ctrl)?;
    let area: f64 = pts.iter().map(|(_, w)| w).sum();
    let c = pts.iter().map(|(p, w)| p.x * *w).sum::<Point>() / area;
    let i = pts.iter().fold(Matrix3::zeros(), |m, (p, w)| {
        let y = p.x - c;
        m + y * y.transpose() * *w
    });
    Ok((area, c, i))
}

/// The symmetry frame of `ctrl`: columns `(e1, e2, e3)`, orthonormal and right-handed,
/// eigenvectors of the area second moment `I = int_S (x - c)(x - c)^T dS` about the area
/// centroid `c`. `e3`, the symmetry axis, is the eigenvector of the eigenvalue farthest
/// from the other two (the smallest for an oblate shape such as the discocyte, the largest
/// for a prolate one); `e1`, `e2` span the other eigenspace, so that `I_12 = I_13 = I_23 =
/// 0` in this frame.
pub fn symmetry_frame(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
) -> Result<Matrix3<f64>, MembraneError> {
    let (_, _, i) = area_moments(quad, ctrl)?;
    let eig = i.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let l = order.map(|k| eig.eigenvalues[k]);
    // Oblate (l0 isolated) or prolate (l2 isolated).
    let (first, axis) = if l[1] - l[0] >= l[2] - l[1] {
        (order[1], order[0])
    } else {
        (order[0], order[2])
    };
    let e1 = eig.eigenvectors.column(first).into_owned();
    let e3 = eig.eigenvectors.column(axis).into_owned();
    let e2 = e3.cross(&e1);
    Ok(Matrix3::from_columns(&[e1, e2, e3]))
}

/// A polynomial `P(y)` of the position `y = x - c` relative to the area centroid, whose
/// surface moment `int_S P dS` is held at zero by the axisymmetric relaxation.
#[derive(Clone, Copy, Debug)]
enum Moment {
    /// `y^T Q y`.
    Quadratic(Matrix3<f64>),
    /// `Re (u + i v)^3` (or `Im`), `u = e1.y`, `v = e2.y`: the `m = 3` moment.
    Cubic {
        e1: Point,
        e2: Point,
        imaginary: bool,
    },
}

impl Moment {
    /// `P(y)` and `grad P(y)`.
    fn eval(&self, y: &Point) -> (f64, Point) {
        match self {
            Moment::Quadratic(q) => {
                let qy = q * y;
                (y.dot(&qy), qy * 2.0)
            }
            Moment::Cubic { e1, e2, imaginary } => {
                let (u, v) = (e1.dot(y), e2.dot(y));
                // z^3 = (u^3 - 3 u v^2) + i (3 u^2 v - v^3), d(z^3)/du = 3 z^2,
                // d(z^3)/dv = 3 i z^2, 3 z^2 = 3 (u^2 - v^2) + 6 i u v.
                let (re2, im2) = (3.0 * (u * u - v * v), 6.0 * u * v);
                if *imaginary {
                    (3.0 * u * u * v - v * v * v, e1 * im2 + e2 * re2)
                } else {
                    (u * u * u - 3.0 * u * v * v, e1 * re2 - e2 * im2)
                }
            }
        }
    }

    /// Polynomial degree.
    fn degree(&self) -> i32 {
        match self {
            Moment::Quadratic(_) => 2,
            Moment::Cubic { .. } => 3,
        }
    }
}

/// The six non-axisymmetric moments in the frame `e` (columns `e1, e2, e3`): `P_k = u^2 -
/// v^2, 2 u v, 2 u w, 2 v w, Re (u + i v)^3, Im (u + i v)^3` (`u, v, w` the components of
/// `y` along `e1, e2, e3`), i.e. `I_11 - I_22, 2 I_12, 2 I_13, 2 I_23` and the `m = 3` pair.
fn symmetry_moments(e: &Matrix3<f64>) -> [Moment; 6] {
    let (e1, e2, e3) = (
        e.column(0).into_owned(),
        e.column(1).into_owned(),
        e.column(2).into_owned(),
    );
    let sym = |a: &Point, b: &Point| a * b.transpose() + b * a.transpose();
    [
        Moment::Quadratic(e1 * e1.transpose() - e2 * e2.transpose()),
        Moment::Quadratic(sym(&e1, &e2)),
        Moment::Quadratic(sym(&e1, &e3)),
        Moment::Quadratic(sym(&e2, &e3)),
        Moment::Cubic {
            e1,
            e2,
            imaginary: false,
        },
        Moment::Cubic {
            e1,
            e2,
            imaginary: true,
        },
    ]
}

/// Density `(sum_k t_k P_k(y) + b.y) |a_1 x a_2|`, `y = x - c` about the fixed point `c`
/// (gradient: `d/dx = (sum_k t_k grad P_k + b) J`, `d/da_1 = phi (a_2 x n)`, `d/da_2 =
/// phi (n x a_1)`, `phi = sum_k t_k P_k + b.y`).
struct MomentDensity {
    centre: Point,
    terms: Vec<(Moment, f64)>,
    linear: Point,
}

impl PointDensity for MomentDensity {
    fn density(
        &self,
        _flat: usize,
        p: &SurfacePoint,
        mut grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError> {
        let j = area_element(p, grad.as_deref_mut())?;
        let y = p.x - self.centre;
        let (mut phi, mut dphi) = (self.linear.dot(&y), self.linear);
        for (m, t) in &self.terms {
            let (v, d) = m.eval(&y);
            phi += t * v;
            dphi += d * *t;
        }
        if let Some(g) = grad {
            // Product rule on the gradient of J.
            g.x = dphi * j;
            g.a1 *= phi;
            g.a2 *= phi;
        }
        Ok(phi * j)
    }
}

/// Moments of one surface: the values `s_k`, the derivatives `ds_k/dc = -scale_k int_S
/// grad P_k dS` with respect to the centroid, the area and the centroid.
struct MomentValues {
    s: Vec<f64>,
    dc: Vec<Point>,
    area: f64,
    centre: Point,
}

/// The non-axisymmetric-moment augmented Lagrangian term of the axisymmetric relaxation
/// (module documentation): `W_s = sum_k [mu_k s_k + (k_s/2) s_k^2]`, `s_k = int_S P_k dS /
/// (A0 R_A^deg_k)`, `R_A = sqrt(A0/(4 pi))`.
#[derive(Clone, Debug)]
struct SymmetryPenalty {
    quad: Arc<MembraneQuadrature>,
    moments: [Moment; 6],
    /// `1/(A0 R_A^deg_k)`.
    scale: [f64; 6],
    multiplier: Vec<f64>,
    modulus: f64,
}

impl SymmetryPenalty {
    fn new(quad: Arc<MembraneQuadrature>, frame: &Matrix3<f64>, area0: f64, modulus: f64) -> Self {
        let moments = symmetry_moments(frame);
        let r = (area0 / (4.0 * std::f64::consts::PI)).sqrt();
        Self {
            quad,
            scale: moments.map(|m| 1.0 / (area0 * r.powi(m.degree()))),
            moments,
            multiplier: vec![0.0; 6],
            modulus,
        }
    }

    /// The moments at `ctrl`.
    fn values(&self, ctrl: &[Point]) -> Result<MomentValues, MembraneError> {
        let pts = self.quad.points(ctrl)?;
        let area: f64 = pts.iter().map(|(_, w)| w).sum();
        let centre = pts.iter().map(|(p, w)| p.x * *w).sum::<Point>() / area;
        let mut s = vec![0.0; 6];
        let mut dc = vec![Point::zeros(); 6];
        for (p, w) in &pts {
            let y = p.x - centre;
            for (k, m) in self.moments.iter().enumerate() {
                let (v, d) = m.eval(&y);
                s[k] += w * v * self.scale[k];
                dc[k] -= d * (w * self.scale[k]);
            }
        }
        Ok(MomentValues {
            s,
            dc,
            area,
            centre,
        })
    }

    /// `s_k` at `ctrl`.
    fn residual(&self, ctrl: &[Point]) -> Result<Vec<f64>, MembraneError> {
        Ok(self.values(ctrl)?.s)
    }

    /// `W_s` and `dW_s/ds_k = mu_k + k_s s_k` at the residual `s`.
    fn penalty(&self, s: &[f64]) -> (f64, Vec<f64>) {
        let mut w = 0.0;
        let d = s
            .iter()
            .zip(&self.multiplier)
            .map(|(s, mu)| {
                w += mu * s + 0.5 * self.modulus * s * s;
                mu + self.modulus * s
            })
            .collect();
        (w, d)
    }

    /// Writes `-sum_k t_k ds_k/dX` into `forces`. With the centroid `c = int x dS / A`,
    /// `ds_k/dX = d s_k/dX|_c + (ds_k/dc) dc/dX` and `(ds_k/dc) dc/dX = d/dX [int_S
    /// (ds_k/dc).(x - c) dS / A]` at fixed `c` and `ds_k/dc` (because `int_S (x - c) dS =
    /// 0`): one density ([`MomentDensity`]) at fixed `c` with the linear term `b = sum_k
    /// t_k (ds_k/dc) / A`. (For the quadratic moments `ds_k/dc = 0`.)
    fn force(
        &self,
        ctrl: &[Point],
        m: &MomentValues,
        t: &[f64],
        forces: &mut [Point],
    ) -> Result<(), MembraneError> {
        let terms = self
            .moments
            .iter()
            .zip(&self.scale)
            .zip(t)
            .map(|((m, s), t)| (*m, s * t))
            .collect();
        let linear = m.dc.iter().zip(t).map(|(d, t)| d * *t).sum::<Point>() / m.area;
        let density = MomentDensity {
            centre: m.centre,
            terms,
            linear,
        };
        assemble(&self.quad, ctrl, &density, Some(&mut *forces))?;
        forces.iter_mut().for_each(|f| *f = -*f);
        Ok(())
    }
}

impl MembraneEnergy for SymmetryPenalty {
    fn name(&self) -> &'static str {
        "symmetry"
    }

    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError> {
        Ok(self.penalty(&self.residual(ctrl)?).0)
    }

    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError> {
        let m = self.values(ctrl)?;
        let (w, d) = self.penalty(&m.s);
        self.force(ctrl, &m, &d, forces)?;
        Ok(w)
    }
}

/// `max |r - 1|` and the RMS of `r - 1` with weights `w`.
fn change_stats(ratio: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    let (mut max, mut s2, mut sw) = (0.0f64, 0.0, 0.0);
    for (r, w) in ratio {
        max = max.max((r - 1.0).abs());
        s2 += w * (r - 1.0) * (r - 1.0);
        sw += w;
    }
    (max, (s2 / sw).sqrt())
}

/// Whether a membrane error means "this trial surface is not admissible" (rejected by the
/// line search) rather than a programming or input error.
fn inadmissible(e: &MembraneError) -> bool {
    matches!(
        e,
        MembraneError::DegenerateSurface { .. }
            | MembraneError::DegenerateReference { .. }
            | MembraneError::NonFiniteDensity { .. }
            | MembraneError::Cholesky(_)
    )
}

/// The relaxation energy at fixed multipliers.
struct Functional {
    helfrich: Helfrich,
    volume: GlobalConstraint,
    area: NodalAreaPenalty,
    shear: Hyperelastic,
    /// Axisymmetric relaxation only.
    symmetry: Option<SymmetryPenalty>,
}

impl Functional {
    fn parts(&self) -> Vec<&dyn MembraneEnergy> {
        let mut p: Vec<&dyn MembraneEnergy> =
            vec![&self.helfrich, &self.volume, &self.area, &self.shear];
        if let Some(s) = &self.symmetry {
            p.push(s);
        }
        p
    }

    /// Energy and gradient (`-F`, flattened); `None` if `x` is not admissible.
    fn eval(&self, x: &[f64]) -> Result<Option<(f64, Vec<f64>)>, MembraneError> {
        let ctrl = unflatten(x);
        let mut f = vec![Point::zeros(); ctrl.len()];
        match total_forces(&self.parts(), &ctrl, &mut f) {
            Ok(e) => Ok(Some((
                e.iter().sum(),
                flatten(&f).iter().map(|v| -v).collect(),
            ))),
            Err(e) if inadmissible(&e) => Ok(None),
            Err(e) => Err(e),
        }
    }
}

/// `F^T M^-1 F` on the surface `x` for the gradient `g = -F`.
fn dissipation(quad: &MembraneQuadrature, x: &[f64], g: &[f64]) -> Result<f64, MembraneError> {
    let ctrl = unflatten(x);
    let mass = MassMatrix::new(quad, &ctrl)?;
    let f = unflatten(g);
    let q = mass.solve(&f);
    Ok(f.iter().zip(&q).map(|(a, b)| a.dot(b)).sum())
}

/// The relaxation energy on its surface, as an [`Objective`] of the minimiser: the
/// stopping metric is the dissipation `F^T M^-1 F` with the consistent mass matrix.
struct Relaxation<'a> {
    fun: &'a Functional,
    quad: &'a MembraneQuadrature,
}

impl Objective for Relaxation<'_> {
    type Error = MembraneError;
    fn eval(&self, x: &[f64]) -> Result<Option<(f64, Vec<f64>)>, MembraneError> {
        self.fun.eval(x)
    }
    fn metric(&self, x: &[f64], g: &[f64]) -> Result<f64, MembraneError> {
        dissipation(self.quad, x, g)
    }
}

/// [`lbfgs`] on the relaxation energy from `x` (overwritten).
fn minimise(
    fun: &Functional,
    quad: &MembraneQuadrature,
    x: &mut Vec<f64>,
    hinv: &[f64],
    params: &LbfgsParams,
) -> Result<LbfgsReport, ModelError> {
    lbfgs(&Relaxation { fun, quad }, x, hinv, params).map_err(|e| match e {
        LbfgsError::StartNotAdmissible => {
            ModelError::Invalid("quasi-sphere relaxation: the start surface is degenerate".into())
        }
        LbfgsError::Objective(m) => m.into(),
    })
}

/// Relaxes the initial shape `initial` (control points on the surface of `quad`) to the
/// quasi-sphere of `params` (module documentation). Errors if a parameter is out of range,
/// if the start surface is degenerate, or if the constraints are not met within
/// `max_stages` stages.
pub fn relax(
    quad: &Arc<MembraneQuadrature>,
    initial: &[Point],
    params: &QuasiSphereParams,
) -> Result<QuasiSphere, ModelError> {
    params.validate()?;
    quad.check_ctrl(initial)?;
    let a0 = nodal_areas(quad, initial)?;
    let area0: f64 = a0.iter().sum();
    let volume_of = |v: f64| v * area0.powf(1.5) / (6.0 * std::f64::consts::PI.sqrt());
    let v_start = reduced_volume(area0, crate::membrane::area::volume(quad, initial, None)?);
    let goal = volume_of(params.reduced_volume);
    let c0 = params.spontaneous_curvature;
    let frame = constraint_frame(&symmetry_frame(quad, initial)?, params.symmetry)?;
    // Measures s_k for every symmetry; constrains them unless free.
    let moments = SymmetryPenalty::new(quad.clone(), &frame, area0, params.symmetry_modulus);
    let mut fun = Functional {
        helfrich: Helfrich::new(quad.clone(), 1.0, c0)?,
        volume: GlobalConstraint::volume(quad.clone(), params.volume_modulus, goal)?,
        area: NodalAreaPenalty {
            quad: quad.clone(),
            reference: a0.clone(),
            multiplier: vec![0.0; a0.len()],
            modulus: params.area_modulus,
        },
        shear: Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::Skalak {
                shear_modulus: params.shear_modulus,
                area_ratio: params.regulariser_area_ratio,
            },
            initial,
        )?,
        symmetry: (params.symmetry != Symmetry::Free).then(|| moments.clone()),
    };
    let hinv: Vec<f64> = a0.iter().flat_map(|a| [1.0 / a; 3]).collect();
    let mut x = flatten(initial);
    let mut stages = Vec::new();
    let mut offset = 0.0;
    let (mut iterations, mut evaluations) = (0, 0);
    let mut initial_energy = None;
    let mut done = false;
    for k in 1..=params.max_stages {
        let frac = (k as f64 / params.continuation_steps as f64).min(1.0);
        let v_goal = v_start + (params.reduced_volume - v_start) * frac;
        let target = volume_of(v_goal) + offset;
        fun.volume = GlobalConstraint::volume(quad.clone(), params.volume_modulus, target)?;
        let m = minimise(
            &fun,
            quad,
            &mut x,
            &hinv,
            &LbfgsParams {
                tol: params.dissipation_tol,
                reduction: params.stage_reduction,
                max_iterations: params.max_iterations,
                memory: params.memory,
            },
        )?;
        initial_energy.get_or_insert(m.energies[0]);
        iterations += m.iterations;
        evaluations += m.evaluations;
        let ctrl = unflatten(&x);
        let a = nodal_areas(quad, &ctrl)?;
        let vol = crate::membrane::area::volume(quad, &ctrl, None)?;
        let v = reduced_volume(area0, vol);
        let (max_da, _) = change_stats(a.iter().zip(&a0).map(|(a, b)| (a / b, 1.0)));
        let sym = moments.residual(&ctrl)?;
        let max_sym = sym.iter().fold(0.0f64, |m, s| m.max(s.abs()));
        stages.push(Stage {
            goal: v_goal,
            energies: m.energies,
            dissipation: m.metric,
            converged: m.converged,
            reduced_volume: v,
            max_area_change: max_da,
            max_symmetry_residual: max_sym,
        });
        if frac >= 1.0
            && m.converged
            && max_da < params.area_tol
            && (v - params.reduced_volume).abs() < params.volume_tol
            && (fun.symmetry.is_none() || max_sym < params.symmetry_tol)
        {
            done = true;
            break;
        }
        // Multiplier updates.
        offset += volume_of(v_goal) - vol;
        let (gamma, _) = fun.area.tension(&a);
        fun.area.multiplier = gamma;
        if let Some(s) = fun.symmetry.as_mut() {
            s.multiplier = s.penalty(&sym).1;
        }
    }
    if !done {
        let last = stages.last().expect("max_stages >= 1");
        return Err(ModelError::Invalid(format!(
            "quasi-sphere relaxation ({:?}) did not converge in {} stages: v = {:.8} (goal {}), max |A_j/A0_j - 1| = {:.3e} (tol {:.1e}), F^T M^-1 F = {:.3e} (tol {:.1e}), max |s_k| = {:.3e} (tol {:.1e}{})",
            params.symmetry,
            params.max_stages,
            last.reduced_volume,
            params.reduced_volume,
            last.max_area_change,
            params.area_tol,
            last.dissipation,
            params.dissipation_tol,
            last.max_symmetry_residual,
            params.symmetry_tol,
            if fun.symmetry.is_some() { "" } else { ", not imposed" }
        )));
    }
    let control = unflatten(&x);
    let a = nodal_areas(quad, &control)?;
    let (max_nodal, rms_nodal) = change_stats(a.iter().zip(&a0).map(|(a, b)| (a / b, *b)));
    let disc = Hyperelastic::new(
        quad.clone(),
        HyperelasticLaw::Skalak {
            shear_modulus: 1.0,
            area_ratio: 0.0,
        },
        initial,
    )?;
    let ratios = disc.area_ratios(&control)?;
    let weights: Vec<f64> = quad.points(initial)?.iter().map(|p| p.1).collect();
    let (max_point, rms_point) = change_stats(ratios.iter().copied().zip(weights));
    let bend = |c: &[Point]| -> Result<f64, MembraneError> {
        Ok(fun.helfrich.energy(c)? / (8.0 * std::f64::consts::PI))
    };
    // Symmetry constraint force against the bending force (M^-1 norms).
    let values = moments.values(&control)?;
    let residual = values.s.clone();
    let (multipliers, force_ratio) = match &fun.symmetry {
        Some(s) => {
            let n = control.len();
            let mut fs = vec![Point::zeros(); n];
            s.force(&control, &values, &s.multiplier, &mut fs)?;
            let mut fh = vec![Point::zeros(); n];
            fun.helfrich.forces(&control, &mut fh)?;
            let cx = flatten(&control);
            let ratio = (dissipation(quad, &cx, &flatten(&fs))?
                / dissipation(quad, &cx, &flatten(&fh))?)
            .sqrt();
            (s.multiplier.clone(), ratio)
        }
        None => (vec![0.0; residual.len()], 0.0),
    };
    let measures = Measures::compute(quad.tabulation(), &control);
    let eig = Matrix3::from_fn(|i, j| measures.second_moment[i][j]).symmetric_eigen();
    let mut semi_axes: [f64; 3] =
        [0, 1, 2].map(|k| (5.0 * eig.eigenvalues[k] / measures.volume).sqrt());
    semi_axes.sort_by(f64::total_cmp);
    let report = QuasiSphereReport {
        params: *params,
        initial_reduced_volume: v_start,
        reduced_volume: reduced_volume(
            crate::membrane::area::area(quad, &control, None)?,
            crate::membrane::area::volume(quad, &control, None)?,
        ),
        max_nodal_area_change: max_nodal,
        rms_nodal_area_change: rms_nodal,
        max_point_area_change: max_point,
        rms_point_area_change: rms_point,
        initial_bending: bend(initial)?,
        bending: bend(&control)?,
        regulariser: fun.shear.energy(&control)?,
        initial_energy: initial_energy.expect("one stage ran"),
        final_energy: *stages
            .last()
            .and_then(|s| s.energies.last())
            .expect("one stage ran"),
        final_functional_at_initial: fun
            .eval(&flatten(initial))?
            .map_or(f64::INFINITY, |(e, _)| e),
        frame: [0, 1, 2].map(|k| {
            let c = frame.column(k);
            [c[0], c[1], c[2]]
        }),
        symmetry_residual: residual,
        symmetry_multipliers: multipliers,
        symmetry_force_ratio: force_ratio,
        semi_axes,
        stages,
        iterations,
        evaluations,
    };
    Ok(QuasiSphere { control, report })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::check::{directional_check, Xorshift};
    use crate::membrane::MechanicsParams;
    use crate::shapes::{Axis, ShapeKind, ShapeSpec};

    fn discocyte(level: usize) -> (Vec<Point>, Arc<MembraneQuadrature>) {
        let shape = ShapeSpec {
            kind: ShapeKind::Biconcave,
            axis: Axis::Z,
            level,
        }
        .build()
        .unwrap();
        let quad = MembraneQuadrature::new(&shape.surface, MechanicsParams::default()).unwrap();
        (shape.control, quad)
    }

    /// The discocyte about z: `e3 = +-z`, the frame is orthonormal and right-handed, and
    /// the off-diagonal moments vanish in it (`I_11 - I_22` nearly, by the mesh's near
    /// symmetry).
    #[test]
    fn symmetry_frame_of_the_discocyte_is_its_axis() {
        let (ctrl, quad) = discocyte(2);
        let e = symmetry_frame(&quad, &ctrl).unwrap();
        assert!((e.transpose() * e - Matrix3::identity()).norm() < 1e-12);
        assert!((e.determinant() - 1.0).abs() < 1e-12);
        assert!(
            (e.column(2).z.abs() - 1.0).abs() < 1e-12,
            "axis {:?}",
            e.column(2)
        );
        let area0: f64 = nodal_areas(&quad, &ctrl).unwrap().iter().sum();
        let p = SymmetryPenalty::new(quad.clone(), &e, area0, 1.0);
        let s = p.residual(&ctrl).unwrap();
        println!("discocyte s_k = {s:?}");
        assert!(s[1..].iter().all(|s| s.abs() < 1e-12), "s = {s:?}");
        // The icosahedral mesh is not axisymmetric: measured s_1 = -8.5e-5 at level 2
        // (-0.24 for the free relaxation's prolate result).
        assert!(s[0].abs() < 1e-3, "s = {s:?}");
    }

    /// Forces of the symmetry term against central differences of its energy, on a
    /// perturbed discocyte, in a tilted frame, with non-zero multipliers.
    #[test]
    fn symmetry_forces_match_finite_differences() {
        let (ctrl, quad) = discocyte(1);
        let mut rng = Xorshift::new(7);
        let x: Vec<Point> = ctrl.iter().map(|p| p + rng.point() * 0.03).collect();
        let frame = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let area0: f64 = nodal_areas(&quad, &ctrl).unwrap().iter().sum();
        let mut p = SymmetryPenalty::new(quad.clone(), &frame, area0, 50.0);
        p.multiplier = vec![0.4, -1.3, 0.8, 2.1, -0.9, 1.7];
        let s = p.residual(&x).unwrap();
        assert!(
            s.iter().all(|s| s.abs() > 1e-4),
            "residual too small to test: {s:?}"
        );
        for seed in 0..3 {
            let d = Xorshift::new(100 + seed).points(x.len());
            let c = directional_check(&p, &x, &d, 1e-5).unwrap();
            println!("seed {seed}: {c:?}");
            assert!(c.rel_error < 1e-6, "{c:?}");
        }
        // The constraint values themselves: translation invariant (centroid), and each
        // gradient has zero resultant.
        let shifted: Vec<Point> = x.iter().map(|q| q + Point::new(0.3, -0.2, 0.5)).collect();
        let s2 = p.residual(&shifted).unwrap();
        for (a, b) in s.iter().zip(&s2) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        let mut f = vec![Point::zeros(); x.len()];
        p.forces(&x, &mut f).unwrap();
        let total: Point = f.iter().sum();
        let scale = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!(total.norm() < 1e-10 * scale, "resultant {total:?}");
    }
}
