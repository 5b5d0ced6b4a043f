//! Membrane mechanics on Loop subdivision surfaces: in-plane hyperelastic laws (Skalak,
//! neo-Hookean), Helfrich bending, global area and volume constraints, the consistent mass
//! matrix, the weak surface-incompressibility constraint with its tension (Lagrange
//! multiplier) solved through an abstract mobility, bilayer-cytoskeleton sliding, and the
//! reference map that carries the bilayer's stress-free state in the capsule-capsule model.
//!
//! # Conventions (DESIGN.md section 1)
//!
//! Dimensionless: lengths in `R`, moduli in `mu_s`. Outward normal `n`, mean curvature
//! `H = -1/R` on a sphere. Every energy `W` is discretised by quadrature on the limit
//! surface, `W_h(X) = sum_e sum_q w_q Phi(x_q, a_1, a_2, a_11, a_12, a_22)`, where `Phi` is
//! the energy per unit *parametric* area (the physical density times `|a_1 x a_2|` or times
//! the reference area element) and `X` are the control points. The **nodal force** is the
//! exact derivative of the discrete energy,
//!
//! ```text
//! F_i = -dW_h/dX_i = -sum_q w_q [ g_x N_i + g_1 N_i,1 + g_2 N_i,2
//!                                 + g_11 N_i,11 + g_12 N_i,12 + g_22 N_i,22 ],
//! ```
//!
//! with `g_k = dPhi/d(local derivative k)` (a [`LocalGradient`]), and is the force the
//! membrane exerts on the fluid in the weak sense: `F_i = int_S f N_i dS`. The **force
//! density** `f = sum_i q_i N_i` follows from the consistent mass matrix, `M q = F`
//! ([`mass::MassMatrix`]).
//!
//! # Structure
//!
//! - [`MembraneQuadrature`]: the tabulated basis shared by all terms of one surface;
//! - [`PointDensity`] + [`assemble`]: a term is an energy density at a quadrature point with
//!   its gradient; assembly is generic, parallel over elements (rayon) and deterministic
//!   (element contributions are scattered in element order);
//! - [`MembraneEnergy`]: energy and nodal forces of each part separately
//!   ([`hyperelastic::Hyperelastic`], [`helfrich::Helfrich`], [`area::AreaConstraint`],
//!   [`area::VolumeConstraint`], [`area::SurfaceTension`]);
//! - per-geometry operators: [`mass::MassMatrix`], [`incompressibility::Divergence`] and
//!   [`incompressibility::TensionSolver`], [`sliding::Sliding`],
//!   [`reference_map::ReferenceMap`];
//! - [`mobility`]: the abstract velocity-from-force map and simple SPD stand-ins.
//!
//! Physics code here does no I/O.

pub mod area;
pub mod check;
pub mod helfrich;
pub mod hyperelastic;
pub mod incompressibility;
pub mod jacobian;
pub mod mass;
pub mod mobility;
mod net_memo;
pub mod reference_map;
pub mod sliding;

use std::sync::Arc;

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::linalg::{CholeskyError, GmresError};
use crate::mesh::Point;
use crate::quadrature::QuadratureError;
use crate::surface::{LoopSurface, SurfacePoint};
use crate::tabulate::{QuadPoint, QuadratureParams, Tabulation};

pub use area::{AreaConstraint, GlobalConstraint, GlobalMeasure, SurfaceTension, VolumeConstraint};
pub use helfrich::Helfrich;
pub use hyperelastic::{Hyperelastic, HyperelasticLaw, StrainEnergy};
pub use incompressibility::{
    Divergence, SchurPreconditioner, TensionParams, TensionSolution, TensionSolver,
};
pub use jacobian::{force_jacobian, ForceJacobian, JacobianTerm};
pub use mass::MassMatrix;
pub use mobility::{LocalDrag, Mobility, MobilityError, ProjectedDrag};
pub use reference_map::ReferenceMap;
pub use sliding::Sliding;

/// Errors of membrane mechanics, each naming the offending value and what is allowed.
#[derive(Debug, Error)]
pub enum MembraneError {
    #[error("{got} control points given, the surface has {expected}")]
    WrongControlCount { got: usize, expected: usize },
    #[error("{what}: {got} values given, expected {expected} (one per control point)")]
    WrongFieldLength {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("degenerate current surface at element {element}, (xi, eta) = ({xi:.4}, {eta:.4}): area element |a1 x a2| = {jacobian:e} (must be > 0 and finite)")]
    DegenerateSurface {
        element: usize,
        xi: f64,
        eta: f64,
        jacobian: f64,
    },
    #[error("degenerate reference surface at element {element}, (xi, eta) = ({xi:.4}, {eta:.4}): reference area element = {jacobian:e} (must be > 0 and finite)")]
    DegenerateReference {
        element: usize,
        xi: f64,
        eta: f64,
        jacobian: f64,
    },
    #[error("energy density at element {element}, (xi, eta) = ({xi:.4}, {eta:.4}) is not finite ({value})")]
    NonFiniteDensity {
        element: usize,
        xi: f64,
        eta: f64,
        value: f64,
    },
    #[error("parameter {name} = {value} is out of range (allowed {allowed})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    #[error(transparent)]
    Quadrature(#[from] QuadratureError),
    #[error("mass matrix factorisation failed: {0}")]
    Cholesky(#[from] CholeskyError),
    #[error("tension (Schur complement) solve failed: {0}")]
    Gmres(#[from] GmresError),
    #[error("mobility failed: {0}")]
    Mobility(#[source] MobilityError),
}

/// Checks that `value` is finite and `> 0` (or `>= 0` with `allow_zero`).
pub(crate) fn check_positive(
    name: &'static str,
    value: f64,
    allow_zero: bool,
) -> Result<(), MembraneError> {
    let ok = value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0));
    if ok {
        Ok(())
    } else {
        Err(MembraneError::InvalidParameter {
            name,
            value,
            allowed: if allow_zero {
                "0 <= value < inf"
            } else {
                "0 < value < inf"
            },
        })
    }
}

/// Quadrature used by the membrane terms.
///
/// Default: degree 6 (the 12-point rule, exact for the degree-6 polynomials `a_1 x a_2` of
/// regular elements) and 3 rings resolved at the valence-5 corners (corner share 1/64 of
/// those 60 elements). Measured on the sphere against degree 12 / depth 10 (`docs/design.md`,
/// "Membrane mechanics"): the Helfrich energy error `W/(8 pi k_b) - 1` changes from
/// 8.28e-6 to 8.23e-6 at level 3 and the inflated-sphere load error from 5.25e-4 to
/// 5.23e-4, i.e. the quadrature error is far below the discretisation error, with 21 840
/// instead of 150 920 points. Finite-difference force checks are exact for any choice (the
/// force is the derivative of the discrete energy, whatever the quadrature).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MechanicsParams {
    /// Triangle rule and ring depth.
    pub quadrature: QuadratureParams,
}

impl Default for MechanicsParams {
    fn default() -> Self {
        Self {
            quadrature: QuadratureParams {
                degree: 6,
                irregular_depth: 3,
            },
        }
    }
}

/// The basis tabulated at the quadrature points of one surface, shared (through `Arc`) by
/// every membrane term and operator on that surface. Quadrature points are numbered
/// element by element (`flat = offsets[e] + q`) so that terms can store per-point data.
#[derive(Clone, Debug)]
pub struct MembraneQuadrature {
    tab: Tabulation,
    offsets: Vec<usize>,
    n_control: usize,
    /// Per element: its control points (local order) and, per quadrature point, the
    /// local slots of its basis indices ([`element_slots`]), computed once.
    slots: Vec<ElementSlots>,
    points: net_memo::NetMemo<Vec<SurfacePoint>>,
    mass: net_memo::NetMemo<MassMatrix>,
}

/// An element's control points in local order, and per quadrature point the local slot of
/// each basis index.
type ElementSlots = (Vec<usize>, Vec<Vec<usize>>);

impl MembraneQuadrature {
    /// Tabulates `surface` with `params`.
    pub fn new(surface: &LoopSurface, params: MechanicsParams) -> Result<Arc<Self>, MembraneError> {
        let tab = Tabulation::new(surface, params.quadrature)?;
        let mut offsets = Vec::with_capacity(tab.n_elements() + 1);
        offsets.push(0);
        for row in &tab.elements {
            offsets.push(offsets.last().unwrap() + row.len());
        }
        let slots = tab.elements.iter().map(|row| element_slots(row)).collect();
        Ok(Arc::new(Self {
            tab,
            offsets,
            n_control: surface.n_control_points(),
            slots,
            points: Default::default(),
            mass: Default::default(),
        }))
    }

    /// The tabulation.
    pub fn tabulation(&self) -> &Tabulation {
        &self.tab
    }

    /// Element `e`'s control points in local order, and per quadrature point the local
    /// slot of each of its basis indices.
    pub(crate) fn element_slots(&self, e: usize) -> (&[usize], &[Vec<usize>]) {
        let (idx, slots) = &self.slots[e];
        (idx, slots)
    }

    /// Number of control points.
    pub fn n_control(&self) -> usize {
        self.n_control
    }

    /// Total number of quadrature points.
    pub fn n_points(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// Flat index of the first quadrature point of element `e`.
    pub fn offset(&self, e: usize) -> usize {
        self.offsets[e]
    }

    /// Checks the number of control points.
    pub fn check_ctrl(&self, ctrl: &[Point]) -> Result<(), MembraneError> {
        if ctrl.len() != self.n_control {
            return Err(MembraneError::WrongControlCount {
                got: ctrl.len(),
                expected: self.n_control,
            });
        }
        Ok(())
    }

    /// Checks the length of a per-control-point field.
    pub fn check_field<T>(&self, what: &'static str, field: &[T]) -> Result<(), MembraneError> {
        if field.len() != self.n_control {
            return Err(MembraneError::WrongFieldLength {
                what,
                got: field.len(),
                expected: self.n_control,
            });
        }
        Ok(())
    }

    /// The surface points `x, a_1, a_2, a_11, a_12, a_22` of `ctrl` at every quadrature
    /// point, flat order, from a memo of the last few control nets (exact: a hit needs
    /// the same control points bit for bit; [`net_memo`]).
    pub fn surface_points(&self, ctrl: &[Point]) -> Result<Arc<Vec<SurfacePoint>>, MembraneError> {
        self.check_ctrl(ctrl)?;
        self.points.get_or_try_insert(ctrl, || {
            let rows: Vec<Vec<SurfacePoint>> = self
                .tab
                .elements
                .par_iter()
                .map(|row| row.iter().map(|q| q.basis.point(ctrl)).collect())
                .collect();
            Ok(rows.into_iter().flatten().collect())
        })
    }

    /// The assembled and factorised mass matrix of the surface `ctrl`
    /// ([`MassMatrix::new`]), from a memo of the last few control nets (exact, as
    /// [`Self::surface_points`]).
    pub fn mass_matrix(&self, ctrl: &[Point]) -> Result<Arc<MassMatrix>, MembraneError> {
        self.check_ctrl(ctrl)?;
        self.mass
            .get_or_try_insert(ctrl, || MassMatrix::new(self, ctrl))
    }

    /// Surface points at every quadrature point, with `weight * |a1 x a2|`, flat order.
    /// Errors on a non-positive area element.
    pub fn points(&self, ctrl: &[Point]) -> Result<Vec<(SurfacePoint, f64)>, MembraneError> {
        let pts = self.surface_points(ctrl)?;
        let rows: Result<Vec<Vec<(SurfacePoint, f64)>>, MembraneError> = self
            .tab
            .elements
            .par_iter()
            .enumerate()
            .map(|(e, row)| {
                let first = self.offsets[e];
                row.iter()
                    .enumerate()
                    .map(|(k, q)| {
                        let p = pts[first + k];
                        let j = p.jacobian();
                        if !(j > 0.0 && j.is_finite()) {
                            return Err(MembraneError::DegenerateSurface {
                                element: e,
                                xi: q.xi,
                                eta: q.eta,
                                jacobian: j,
                            });
                        }
                        Ok((p, q.weight * j))
                    })
                    .collect()
            })
            .collect();
        Ok(rows?.into_iter().flatten().collect())
    }

    /// Load vector `b_i = sum_q N_i(q) g(flat, q)` over all quadrature points, where `g`
    /// returns the weighted integrand (already multiplied by `w_q |a1 x a2|` or whatever
    /// measure applies) from the flat point index and the tabulated point.
    pub fn load_vector(&self, g: impl Fn(usize, &QuadPoint) -> Point + Sync) -> Vec<Point> {
        let per_element: Vec<Vec<(usize, Point)>> = self
            .tab
            .elements
            .par_iter()
            .enumerate()
            .map(|(e, row)| {
                let mut out = Vec::new();
                for (k, q) in row.iter().enumerate() {
                    let v = g(self.offsets[e] + k, q);
                    let b = &q.basis;
                    out.extend(b.indices.iter().zip(&b.value).map(|(&i, &n)| (i, v * n)));
                }
                out
            })
            .collect();
        let mut load = vec![Point::zeros(); self.n_control];
        for el in per_element {
            for (i, v) in el {
                load[i] += v;
            }
        }
        load
    }
}

/// The control points of an element's quadrature points, in order of first appearance,
/// and each point's basis indices as positions in that list ([`local_slots`]): the layout
/// of an element's dense block.
fn element_slots(row: &[crate::tabulate::QuadPoint]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut idx: Vec<usize> = Vec::new();
    let slots = row
        .iter()
        .map(|q| local_slots(&mut idx, &q.basis.indices))
        .collect();
    (idx, slots)
}

/// Positions of `indices` in the element's local index list `idx`, appending the new ones.
pub(crate) fn local_slots(idx: &mut Vec<usize>, indices: &[usize]) -> Vec<usize> {
    if idx.as_slice() == indices {
        return (0..indices.len()).collect();
    }
    indices
        .iter()
        .map(|&i| match idx.iter().position(|&j| j == i) {
            Some(s) => s,
            None => {
                idx.push(i);
                idx.len() - 1
            }
        })
        .collect()
}

/// Gradient of an energy density `Phi` with respect to the local derivatives of the surface
/// at a quadrature point: `x`, `a_1 = x_xi`, `a_2 = x_eta`, `a_11`, `a_12`, `a_22`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocalGradient {
    pub x: Vector3<f64>,
    pub a1: Vector3<f64>,
    pub a2: Vector3<f64>,
    pub a11: Vector3<f64>,
    pub a12: Vector3<f64>,
    pub a22: Vector3<f64>,
}

/// Why a density could not be evaluated (converted to a [`MembraneError`] with the element
/// and parametric point by [`assemble`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DensityError {
    /// Current area element not positive.
    Surface(f64),
    /// Reference area element not positive.
    Reference(f64),
}

/// An energy term as a density at quadrature points.
pub trait PointDensity: Sync {
    /// Energy per unit parametric area `Phi` at quadrature point `flat` (see
    /// [`MembraneQuadrature`]) where the surface is `p`; if `grad` is given, writes
    /// `dPhi/d(x, a_1, a_2, a_11, a_12, a_22)` into it (every field overwritten).
    fn density(
        &self,
        flat: usize,
        p: &SurfacePoint,
        grad: Option<&mut LocalGradient>,
    ) -> Result<f64, DensityError>;

    /// Which of the local fields `(x, a_1, a_2, a_11, a_12, a_22)` (the order of
    /// [`LocalGradient`]) the density reads. Along a field it does not read, its value and
    /// gradient do not change and its gradient is zero, so the point Hessian of the
    /// linearisation does not perturb that field for it ([`jacobian`]). Default: all six;
    /// a wrong `false` is caught by the per-term test of `tests/physics/membrane.rs`.
    fn reads(&self) -> [bool; 6] {
        [true; 6]
    }
}

/// `W_h = sum_q w_q Phi_q` and, if `gradient` is given, `dW_h/dX_i` written into it
/// (overwritten; note: the *gradient*, i.e. minus the force).
///
/// Parallel over elements; the result is bitwise reproducible (element sums are formed
/// independently, then added in element order).
pub fn assemble(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    density: &dyn PointDensity,
    gradient: Option<&mut [Point]>,
) -> Result<f64, MembraneError> {
    let pts = quad.surface_points(ctrl)?;
    if let Some(g) = gradient.as_deref() {
        quad.check_field("gradient output", g)?;
    }
    let want_grad = gradient.is_some();
    /// Energy, element, gradient over the element's control points.
    type ElementResult = (f64, usize, Vec<Point>);
    let per_element: Vec<Result<ElementResult, MembraneError>> = quad
        .tab
        .elements
        .par_iter()
        .enumerate()
        .map(|(e, row)| {
            let mut energy = 0.0;
            let (idx, all_slots) = quad.element_slots(e);
            let mut acc: Vec<Point> = if want_grad {
                vec![Point::zeros(); idx.len()]
            } else {
                Vec::new()
            };
            let mut g = LocalGradient::default();
            for (k, q) in row.iter().enumerate() {
                let flat = quad.offsets[e] + k;
                let p = pts[flat];
                let phi = density
                    .density(flat, &p, if want_grad { Some(&mut g) } else { None })
                    .map_err(|d| match d {
                        DensityError::Surface(j) => MembraneError::DegenerateSurface {
                            element: e,
                            xi: q.xi,
                            eta: q.eta,
                            jacobian: j,
                        },
                        DensityError::Reference(j) => MembraneError::DegenerateReference {
                            element: e,
                            xi: q.xi,
                            eta: q.eta,
                            jacobian: j,
                        },
                    })?;
                if !phi.is_finite() {
                    return Err(MembraneError::NonFiniteDensity {
                        element: e,
                        xi: q.xi,
                        eta: q.eta,
                        value: phi,
                    });
                }
                energy += q.weight * phi;
                if want_grad {
                    let b = &q.basis;
                    for (m, &slot) in all_slots[k].iter().enumerate() {
                        acc[slot] += q.weight
                            * (g.x * b.value[m]
                                + g.a1 * b.d1[0][m]
                                + g.a2 * b.d1[1][m]
                                + g.a11 * b.d2[0][m]
                                + g.a12 * b.d2[1][m]
                                + g.a22 * b.d2[2][m]);
                    }
                }
            }
            Ok((energy, e, acc))
        })
        .collect();
    let mut total = 0.0;
    let mut out = gradient;
    if let Some(o) = out.as_deref_mut() {
        o.iter_mut().for_each(|v| *v = Point::zeros());
    }
    for r in per_element {
        let (en, e, acc) = r?;
        let (idx, _) = quad.element_slots(e);
        total += en;
        if let Some(o) = out.as_deref_mut() {
            for (i, a) in idx.iter().zip(&acc) {
                o[*i] += *a;
            }
        }
    }
    Ok(total)
}

/// Energy and nodal forces of one membrane part (see the module documentation for the
/// discretisation and sign conventions).
pub trait MembraneEnergy: Sync {
    /// Short name ("skalak", "helfrich", ...).
    fn name(&self) -> &'static str;

    /// The discrete energy `W_h(X)`.
    fn energy(&self, ctrl: &[Point]) -> Result<f64, MembraneError>;

    /// Writes the nodal forces `F_i = -dW_h/dX_i` into `forces` (overwritten) and returns
    /// `W_h`.
    fn forces(&self, ctrl: &[Point], forces: &mut [Point]) -> Result<f64, MembraneError>;
}

/// Energy and forces of a density-based term: `W = assemble(...)`, `F = -gradient`.
pub(crate) fn density_forces(
    quad: &MembraneQuadrature,
    ctrl: &[Point],
    density: &dyn PointDensity,
    forces: &mut [Point],
) -> Result<f64, MembraneError> {
    let w = assemble(quad, ctrl, density, Some(forces))?;
    forces.iter_mut().for_each(|f| *f = -*f);
    Ok(w)
}

/// Sum of several parts: total energy, and total nodal forces written into `forces`.
/// Returns the energy of each part, in order (for observables that report them apart).
pub fn total_forces(
    parts: &[&dyn MembraneEnergy],
    ctrl: &[Point],
    forces: &mut [Point],
) -> Result<Vec<f64>, MembraneError> {
    let mut tmp = vec![Point::zeros(); ctrl.len()];
    forces.iter_mut().for_each(|f| *f = Point::zeros());
    let mut energies = Vec::with_capacity(parts.len());
    for part in parts {
        energies.push(part.forces(ctrl, &mut tmp)?);
        for (f, t) in forces.iter_mut().zip(&tmp) {
            *f += *t;
        }
    }
    Ok(energies)
}

/// Test fixture: the level-1 biconcave control net (axis z) and its membrane quadrature.
#[cfg(test)]
pub(crate) fn level1_discocyte() -> (Vec<Point>, Arc<MembraneQuadrature>) {
    let shape = crate::shapes::ShapeSpec {
        kind: crate::shapes::ShapeKind::Biconcave,
        axis: crate::shapes::Axis::Z,
        level: 1,
    }
    .build()
    .expect("the level-1 discocyte");
    let quad = MembraneQuadrature::new(&shape.surface, MechanicsParams::default())
        .expect("its quadrature");
    (shape.control, quad)
}
