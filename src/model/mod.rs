//! The four membrane strategies of the paper (Table 1) as compositions of the membrane parts,
//! and the membrane velocity of a state (DESIGN.md section 1, eqs. 2.1-2.2 of the paper):
//!
//! ```text
//! f_RBC = f_BL + f_SC                      (force density ON the fluid, f = -dW/dx)
//! v_BL  = P( v_inf + G f_RBC )             (P: surface-incompressibility projection,
//!                                           vesicle bilayers only; identity otherwise)
//! v_SC  = v_BL + (1/C_f*) (I - n n) f_SC   (sliding, projected onto the discrete tangential
//!                                           fields; double layers only)
//! dX/dt = v_SC                             (the mesh is the cytoskeleton)
//! ```
//!
//! | kind | bilayer (`f_BL`) | cytoskeleton (`f_SC`) | `P` |
//! |---|---|---|---|
//! | vesicle | Helfrich + tension | - | yes |
//! | capsule | Skalak (G_s = 1, C = 80) + Helfrich + global area (k_s = 1e3/6) | - | no |
//! | vesicle-capsule | Helfrich + tension | Skalak (G_s = 1, C = 2) | yes |
//! | capsule-capsule | Skalak (G_s = 1e-3/6, C = 80) + Helfrich + k_s | Skalak (G_s = 1, C = 2) | no |
//!
//! Units (DESIGN.md): lengths in `R = 2.82 um`, moduli in `mu_s = 6 uN/m`, time in
//! `eta_ext R / mu_s`. Hence `K = k_b/(R^2 mu_s) = 2.4e-19/((2.82e-6)^2 6e-6) = 5.03e-3`,
//! `k_s = 1e3/6`, bilayer `G_s = 1e-3/6`, and the friction
//! `C_f* = C_f R / eta_ext = 144e6 * 2.82e-6 / 25e-3 = 1.62e4` for `C_f = 144 pN s um^-3`
//! (`= 1.44e8 Pa s m^-1`) and `eta_ext = 25 mPa s` ([`DEFAULT_FRICTION`]; the scene summary
//! records this choice).
//!
//! Mesh motion: the mesh follows `v_SC` exactly in the double-layer models and `v` in the
//! capsule. A pure vesicle carries no surface state; by default its nodes move with the
//! normal part of the lipid velocity only, `v_mesh = v - Pi v` (`Pi` the L2 projection onto
//! the discrete tangential fields, [`Sliding::tangential_part`]; [`VesicleMesh`]), so that
//! tank-treading does not shear the mesh. The part removed changes neither the weak normal
//! velocity nor the total area (`src/membrane/sliding.rs`): in both the double layers and
//! the vesicle the mesh moves with the bilayer's normal velocity, and the area rate of the
//! mesh is the `sum_j (D v_BL)_j = 0` of the tension solve.
//!
//! Capsule-capsule: the bilayer's stress-free state is carried by its reference map
//! `R(xi, t)` (a Loop field on the mesh, [`crate::membrane::ReferenceMap`]), advected with
//! the relative velocity `w = v_SC - v_BL`; the bilayer Skalak energy uses `R` as its
//! reference. Without sliding `w = 0` and `R` stays the reference shape.

pub mod linearize;
pub mod mobility;
pub mod reference;
pub mod terms;

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::membrane::incompressibility::TensionReport;
use crate::membrane::{
    AreaConstraint, Helfrich, Hyperelastic, HyperelasticLaw, MechanicsParams, MembraneEnergy,
    MembraneError, MembraneQuadrature, ReferenceMap, Sliding, TensionParams, TensionSolver,
};
use crate::mesh::Point;
use crate::shapes::{ShapeError, ShapeKind, ShapeSpec};
use crate::stokes::{BackgroundFlow, StokesError, StokesParams, StokesSolver};
use crate::surface::LoopSurface;

pub use linearize::{ImplicitSolver, Linearization};
pub use mobility::StokesMobility;
pub use reference::{QuasiSphere, QuasiSphereParams, QuasiSphereReport, Symmetry};

/// `C0 R` of the paper's second quasi-spherical reference (Peng et al. 2014), in the sign
/// convention of [`Helfrich`] (`C0 > 0` favours convex shapes).
pub const QUASI_SPHERE_C0: f64 = 4.0;

/// `K = k_b/(R^2 mu_s)` for `k_b = 2.4e-19 J`, `R = 2.82 um`, `mu_s = 6 uN/m`.
pub const DEFAULT_BENDING: f64 = 2.4e-19 / (2.82e-6 * 2.82e-6 * 6e-6);
/// `k_s/mu_s = 1e3/6` (`k_s = 1e3 uN/m`).
pub const DEFAULT_AREA_MODULUS: f64 = 1e3 / 6.0;
/// `C_f* = C_f R/eta_ext` for `C_f = 144 pN s um^-3`, `R = 2.82 um`, `eta_ext = 25 mPa s`.
pub const DEFAULT_FRICTION: f64 = 1.44e8 * 2.82e-6 / 25e-3;
/// Physical inputs behind [`DEFAULT_FRICTION`], for the record.
pub const DEFAULT_FRICTION_NOTE: &str =
    "C_f* = C_f R / eta_ext with C_f = 144 pN s um^-3 (Table 1), R = 2.82 um, eta_ext = 25 mPa s";

/// Errors of a model, naming the offending value.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("{name} = {value} is out of range (allowed {allowed})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    #[error("{0}")]
    Invalid(String),
    #[error("not implemented: {0}")]
    Unsupported(String),
    #[error("state has {got} values, the model expects {expected}")]
    StateLength { got: usize, expected: usize },
    #[error(transparent)]
    Membrane(#[from] MembraneError),
    #[error(transparent)]
    Stokes(#[from] StokesError),
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// The four strategies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    Vesicle,
    Capsule,
    VesicleCapsule,
    CapsuleCapsule,
}

impl ModelKind {
    /// The four kinds in the paper's order.
    pub const ALL: [ModelKind; 4] = [
        ModelKind::Vesicle,
        ModelKind::Capsule,
        ModelKind::VesicleCapsule,
        ModelKind::CapsuleCapsule,
    ];

    /// The scene's spelling (`model.kind`).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Vesicle => "vesicle",
            ModelKind::Capsule => "capsule",
            ModelKind::VesicleCapsule => "vesicle-capsule",
            ModelKind::CapsuleCapsule => "capsule-capsule",
        }
    }

    /// Whether the model has a separate cytoskeleton layer.
    pub fn is_double_layer(self) -> bool {
        matches!(self, ModelKind::VesicleCapsule | ModelKind::CapsuleCapsule)
    }

    /// Whether the bilayer is a 2D-incompressible fluid (tension as a Lagrange multiplier).
    pub fn incompressible_bilayer(self) -> bool {
        matches!(self, ModelKind::Vesicle | ModelKind::VesicleCapsule)
    }
}

/// Stress-free shape of the cytoskeleton (and of the capsule-capsule bilayer).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceKind {
    /// The initial shape itself.
    Initial,
    /// A sphere with the area of the initial shape, point `i` of the mesh mapped radially
    /// (the icosahedral direction of control point `i`, as used to build every shape).
    Sphere,
    /// Quasi-sphere of reduced volume 0.96 relaxed from the initial shape with local (nodal)
    /// area conservation, `C0 = 0` ([`reference::relax`], [`QuasiSphereParams::paper`]),
    /// with the symmetry [`ModelParams::reference_symmetry`] (default axisymmetric: oblate).
    QuasiSphere,
    /// The same with `C0* = C0 R = 4` ([`QUASI_SPHERE_C0`]).
    QuasiSphereC0,
}

/// The material of one layer. Terms switched off: `law = None`, `bending = 0`,
/// `area_modulus = 0`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerParams {
    /// In-plane hyperelastic law (moduli in `mu_s`), or none (fluid bilayer).
    pub law: Option<HyperelasticLaw>,
    /// `K = k_b/(R^2 mu_s)` (0 = no bending).
    pub bending: f64,
    /// `C0 R` (sign convention of [`Helfrich`]: `C0 = -2 H0`, positive favours convex).
    pub spontaneous_curvature: f64,
    /// `k_s/mu_s` of the global area penalty (0 = off).
    pub area_modulus: f64,
}

/// How a pure vesicle's nodes move (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VesicleMesh {
    /// The normal part of the lipid velocity plus a mesh-regularising tangential velocity:
    /// `v_mesh = (I - Pi) v + k Pi M^-1 F_mesh`, `F_mesh` the force of the
    /// fictitious elastic mesh [`MESH_LAW`] referred to the initial shape, `k` =
    /// [`ModelParams::mesh_relaxation`].
    Regularised,
    /// Normal part of the lipid velocity only (default): the mesh distorts as the shape
    /// changes.
    Normal,
    /// The full lipid velocity (material mesh; shears under tank-treading).
    Material,
}

/// The fictitious elastic mesh of [`VesicleMesh::Regularised`]: Skalak, `G_s = 1`, `C = 1`
/// (area modulus `3 G_s`), referred to the initial shape. Only its discretely tangential
/// part moves the nodes, so neither its moduli nor its energy enter the physics.
pub const MESH_LAW: HyperelasticLaw = HyperelasticLaw::Skalak {
    shear_modulus: 1.0,
    area_ratio: 1.0,
};

/// Default [`ModelParams::mesh_relaxation`] (`t*^-1`). Measured at the transition point
/// (level 2, docs/design.md "The vesicle at the transition point"): `k = 1` keeps the
/// control mesh sound to t* = 34 (smallest angle 17 degrees) but its tangential motion
/// then outruns the lipid 4-18 times (steps 0.01); `k = 0.1` runs with steps of 0.1-0.3
/// but lets the control mesh degenerate (smallest angle 1.6 degrees at t* = 31). The
/// default keeps the mesh; `k = 0.3` does both there (to t* = 288, where the level-2
/// volume flux, not the mesh, stopped it; the transition study sets it for its vesicle:
/// docs/design.md "The vesicle in the tumbling and transition studies"), and `k = 1`
/// carries the tumbling vesicle through two full turns.
pub const DEFAULT_MESH_RELAXATION: f64 = 1.0;

/// A complete model: kind, layers, coupling, viscosity ratio.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    pub kind: ModelKind,
    /// The single layer (vesicle, capsule) or the lipid bilayer (double layers).
    pub bilayer: LayerParams,
    /// The cytoskeleton (double layers only).
    pub cytoskeleton: Option<LayerParams>,
    /// Sliding between the layers (double layers only).
    pub sliding: bool,
    /// `C_f*` (double layers with sliding).
    pub friction: f64,
    /// `lambda = eta_int/eta_ext`.
    pub viscosity_ratio: f64,
    /// Reference shape of the elastic layers.
    pub reference: ReferenceKind,
    /// Symmetry of a quasi-sphere reference's relaxation (default axisymmetric: the oblate
    /// branch; ignored for the other reference kinds).
    #[serde(default)]
    pub reference_symmetry: Symmetry,
    /// Relaxation rate `k` of the global area drift of an incompressible bilayer (target
    /// `D v = -k (S - S0) A_j/S`, [`TensionSolver::global_area_target`]); 0 = exact
    /// `D v = 0`. A documented correction; the drift is reported either way.
    pub area_relaxation: f64,
    /// Node motion of a pure vesicle ([`ModelParams::paper`]: `Normal`; the other kinds do
    /// not use it).
    pub vesicle_mesh: VesicleMesh,
    /// `k` of [`VesicleMesh::Regularised`]: the mesh moves tangentially with `k Pi M^-1
    /// F_mesh` (a mobility, `t*^-1` per unit of the mesh modulus); `None` where the mesh
    /// is not regularised (not serialised then), [`DEFAULT_MESH_RELAXATION`] if `None`
    /// for a regularised mesh ([`ModelParams::mesh_relaxation`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_relaxation: Option<f64>,
}

impl ModelParams {
    /// The paper's Table 1 values for `kind` (dimensionless), lambda = 1, reference =
    /// initial shape (the quasi-sphere is not built yet), sliding on for double layers with
    /// [`DEFAULT_FRICTION`].
    pub fn paper(kind: ModelKind) -> Self {
        let helfrich_only = LayerParams {
            law: None,
            bending: DEFAULT_BENDING,
            spontaneous_curvature: 0.0,
            area_modulus: 0.0,
        };
        let cyto = LayerParams {
            law: Some(HyperelasticLaw::Skalak {
                shear_modulus: 1.0,
                area_ratio: 2.0,
            }),
            bending: 0.0,
            spontaneous_curvature: 0.0,
            area_modulus: 0.0,
        };
        let (bilayer, cytoskeleton) = match kind {
            ModelKind::Vesicle => (helfrich_only, None),
            ModelKind::Capsule => (
                LayerParams {
                    law: Some(HyperelasticLaw::Skalak {
                        shear_modulus: 1.0,
                        area_ratio: 80.0,
                    }),
                    bending: DEFAULT_BENDING,
                    spontaneous_curvature: 0.0,
                    area_modulus: DEFAULT_AREA_MODULUS,
                },
                None,
            ),
            ModelKind::VesicleCapsule => (helfrich_only, Some(cyto)),
            ModelKind::CapsuleCapsule => (
                LayerParams {
                    law: Some(HyperelasticLaw::Skalak {
                        shear_modulus: 1e-3 / 6.0,
                        area_ratio: 80.0,
                    }),
                    bending: DEFAULT_BENDING,
                    spontaneous_curvature: 0.0,
                    area_modulus: DEFAULT_AREA_MODULUS,
                },
                Some(cyto),
            ),
        };
        Self {
            kind,
            bilayer,
            cytoskeleton,
            sliding: kind.is_double_layer(),
            friction: DEFAULT_FRICTION,
            viscosity_ratio: 1.0,
            reference: ReferenceKind::Initial,
            reference_symmetry: Symmetry::Axisymmetric,
            area_relaxation: 0.0,
            // Normal for every kind, the vesicle included: the regularised mesh is the
            // scene's choice (`vesicle_mesh = "regularised"`, which every shear study of
            // pipeline.toml makes), not the default, so that the cached vesicle runs keep
            // their keys (docs/design.md, "The vesicle at the transition point").
            vesicle_mesh: VesicleMesh::Normal,
            mesh_relaxation: None,
        }
    }

    /// `k` of a regularised vesicle mesh ([`ModelParams::mesh_relaxation`] field).
    pub fn mesh_relaxation(&self) -> f64 {
        self.mesh_relaxation.unwrap_or(DEFAULT_MESH_RELAXATION)
    }

    /// The node motion of a pure vesicle whose mesh does not follow the lipid
    /// (`Regularised` or `Normal`); `None` for a material vesicle mesh and the other kinds.
    pub fn tangential_mesh_motion(&self) -> Option<VesicleMesh> {
        (self.kind == ModelKind::Vesicle && self.vesicle_mesh != VesicleMesh::Material)
            .then_some(self.vesicle_mesh)
    }

    /// The relaxation parameters of a quasi-sphere reference
    /// ([`QuasiSphereParams::paper`] with `C0 = 0` or [`QUASI_SPHERE_C0`] and
    /// `reference_symmetry`); `None` for the other reference kinds.
    pub fn quasi_sphere_params(&self) -> Option<QuasiSphereParams> {
        let c0 = match self.reference {
            ReferenceKind::QuasiSphere => 0.0,
            ReferenceKind::QuasiSphereC0 => QUASI_SPHERE_C0,
            ReferenceKind::Initial | ReferenceKind::Sphere => return None,
        };
        Some(QuasiSphereParams::paper(c0).with_symmetry(self.reference_symmetry))
    }

    /// Checks every value and the consistency of the composition.
    pub fn validate(&self) -> Result<(), ModelError> {
        let pos = |name: &'static str, v: f64, zero: bool| -> Result<(), ModelError> {
            if v.is_finite() && (v > 0.0 || (zero && v == 0.0)) {
                Ok(())
            } else {
                Err(ModelError::InvalidParameter {
                    name,
                    value: v,
                    allowed: if zero {
                        "0 <= value < inf"
                    } else {
                        "0 < value < inf"
                    },
                })
            }
        };
        pos("viscosity_ratio", self.viscosity_ratio, false)?;
        pos("area_relaxation", self.area_relaxation, true)?;
        if let Some(k) = self.mesh_relaxation {
            pos("mesh_relaxation", k, false)?;
        }
        if self.friction.is_nan() || self.friction <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "friction",
                value: self.friction,
                allowed: "0 < value <= inf",
            });
        }
        let layers: Vec<&LayerParams> = std::iter::once(&self.bilayer)
            .chain(self.cytoskeleton.iter())
            .collect();
        for l in layers {
            if let Some(law) = l.law {
                law.validate()?;
            }
            pos("bending", l.bending, true)?;
            pos("area_modulus", l.area_modulus, true)?;
            if !l.spontaneous_curvature.is_finite() {
                return Err(ModelError::InvalidParameter {
                    name: "spontaneous_curvature",
                    value: l.spontaneous_curvature,
                    allowed: "finite",
                });
            }
        }
        let k = self.kind;
        if k.is_double_layer() != self.cytoskeleton.is_some() {
            return Err(ModelError::Invalid(format!(
                "model {k:?}: a cytoskeleton layer is {} for this kind",
                if k.is_double_layer() {
                    "required"
                } else {
                    "not allowed"
                }
            )));
        }
        if k.incompressible_bilayer() && self.bilayer.law.is_some() {
            return Err(ModelError::Invalid(format!(
                "model {k:?}: the bilayer is a 2D fluid and takes no in-plane law"
            )));
        }
        if !k.incompressible_bilayer()
            && k != ModelKind::CapsuleCapsule
            && self.bilayer.law.is_none()
        {
            return Err(ModelError::Invalid(format!(
                "model {k:?}: the membrane needs an in-plane law"
            )));
        }
        if k == ModelKind::CapsuleCapsule && self.bilayer.law.is_none() {
            return Err(ModelError::Invalid(
                "model CapsuleCapsule: the bilayer needs an in-plane law".into(),
            ));
        }
        if let Some(c) = &self.cytoskeleton {
            if c.law.is_none() {
                return Err(ModelError::Invalid(
                    "the cytoskeleton needs an in-plane law".into(),
                ));
            }
        }
        if self.sliding && !k.is_double_layer() {
            return Err(ModelError::Invalid(format!(
                "sliding = true applies to double-layer models only, not {k:?}"
            )));
        }
        Ok(())
    }
}

/// The state of a run: control points of the mesh, plus the bilayer reference map of the
/// capsule-capsule model with sliding. Flattened for the integrator: `[X | R]`.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub positions: Vec<Point>,
    pub bilayer_reference: Option<Vec<Point>>,
}

impl State {
    /// `[x0, y0, z0, x1, ...]` followed by the reference map if any.
    pub fn flatten(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        if let Some(r) = &self.bilayer_reference {
            v.extend(r.iter().flat_map(|p| [p.x, p.y, p.z]));
        }
        v
    }
}

/// Energies of a state (dimensionless, in `mu_s R^2`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Energies {
    /// In-plane elastic energy of the bilayer / single layer.
    pub bilayer_elastic: f64,
    /// In-plane elastic energy of the cytoskeleton.
    pub cytoskeleton_elastic: f64,
    /// Helfrich energy.
    pub bending: f64,
    /// Global area penalty.
    pub area: f64,
    /// Sum of all.
    pub total: f64,
}

/// Everything computed for one state.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The Stokes operator of the state, if kept ([`EvaluationHints::keep_operator`]).
    operator: Option<Arc<crate::stokes::StokesOperator>>,
    /// `d/dt [X | R]`, flattened like [`State::flatten`].
    pub rate: Vec<f64>,
    /// Mesh (cytoskeleton) velocity `dX/dt`.
    pub mesh_velocity: Vec<Point>,
    /// Bilayer (fluid) velocity.
    pub bilayer_velocity: Vec<Point>,
    /// Cytoskeleton velocity (= bilayer velocity for single layers and without sliding).
    pub cytoskeleton_velocity: Vec<Point>,
    /// Tension coefficients of an incompressible bilayer.
    pub tension: Option<Vec<f64>>,
    /// Diagnostics of the tension solve.
    pub tension_report: Option<TensionReport>,
    /// Energies.
    pub energies: Energies,
    /// `max_i |v_SC,i - v_BL,i|` over control points (0 without sliding).
    pub max_sliding: f64,
}

impl Evaluation {
    /// Takes the kept Stokes operator of the evaluated state out (for
    /// [`Model::linearize_with`] at the same state), freeing it from the evaluation.
    pub fn take_operator(&mut self) -> Option<Arc<crate::stokes::StokesOperator>> {
        self.operator.take()
    }
}

/// Optional help for [`Model::evaluate_with`]; neither changes the result beyond the
/// tolerances of the iterative solves.
#[derive(Clone, Copy, Debug, Default)]
pub struct EvaluationHints<'a> {
    /// A linearisation at a nearby state: its dense tension Schur complement
    /// ([`Linearization::tension_preconditioner`]) preconditions the tension solve.
    pub linearization: Option<&'a Linearization>,
    /// Keep the assembled Stokes operator in the evaluation
    /// ([`Evaluation::take_operator`]) for a linearisation at the same state. It holds two
    /// dense `3n x 3n` matrices (60 MB at level 3, 0.9 GB at level 4).
    pub keep_operator: bool,
}

/// Checks a precomputed quasi-sphere against the model (see [`Model::with_reference`]).
fn check_precomputed(
    quad: &MembraneQuadrature,
    initial: &[Point],
    params: &ModelParams,
    q: &QuasiSphere,
) -> Result<(), ModelError> {
    let Some(expected) = params.quasi_sphere_params() else {
        return Err(ModelError::Invalid(format!(
            "a precomputed quasi-sphere reference was given, but reference = {:?}",
            params.reference
        )));
    };
    if q.report.params != expected {
        return Err(ModelError::Invalid(format!(
            "the precomputed quasi-sphere was relaxed with {:?}, the model needs {expected:?}",
            q.report.params
        )));
    }
    quad.check_ctrl(&q.control)?;
    let a0 = crate::membrane::incompressibility::nodal_areas(quad, initial)?;
    let a = crate::membrane::incompressibility::nodal_areas(quad, &q.control)?;
    let max_da = a
        .iter()
        .zip(&a0)
        .map(|(a, b)| (a / b - 1.0).abs())
        .fold(0.0, f64::max);
    if max_da.is_nan() || max_da >= expected.area_tol {
        return Err(ModelError::Invalid(format!(
            "the precomputed quasi-sphere does not conserve the nodal areas of the initial shape: max |A_j/A0_j - 1| = {max_da:.3e} (tolerance {:.1e})",
            expected.area_tol
        )));
    }
    Ok(())
}

/// The numerical parameters of a model: the membrane quadrature (every membrane term, the
/// mass matrix, the quasi-sphere relaxation), the boundary-integral quadrature and velocity
/// solve, and the tension solve of incompressible bilayers. `Default` is what
/// [`Model::new`] and [`Model::with_reference`] use (with their Stokes parameters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelNumerics {
    pub membrane: MechanicsParams,
    pub stokes: StokesParams,
    pub tension: TensionParams,
}

/// A model bound to a surface and a flow: the right-hand side of `d[X|R]/dt`.
pub struct Model {
    params: ModelParams,
    flow: BackgroundFlow,
    quad: Arc<MembraneQuadrature>,
    stokes: StokesSolver,
    /// Reference control points of the elastic layers.
    reference: Vec<Point>,
    /// How the reference was relaxed (quasi-spheres only).
    reference_report: Option<QuasiSphereReport>,
    /// Area of the initial shape (target of the vesicle area relaxation).
    initial_area: f64,
    bilayer_elastic: Option<Hyperelastic>,
    cytoskeleton_elastic: Option<Hyperelastic>,
    helfrich: Option<Helfrich>,
    area: Option<AreaConstraint>,
    tension_params: TensionParams,
    /// The fictitious elastic mesh of a regularised vesicle mesh ([`MESH_LAW`], referred
    /// to the initial shape).
    mesh_elastic: Option<Hyperelastic>,
    /// Control-mesh edges `(a, b)`, `a < b`.
    edges: Vec<(usize, usize)>,
}

impl Model {
    /// Builds the model on `surface`, starting from `initial` (control points) with the
    /// shape `spec` (used to build the reference sphere on the same mesh). A quasi-sphere
    /// reference is relaxed here from `initial` ([`reference::relax`] with
    /// [`ModelParams::quasi_sphere_params`]; ~30 s at level 2; its report is
    /// [`Model::reference_report`]); [`Model::with_reference`] takes a precomputed one.
    pub fn new(
        params: ModelParams,
        flow: BackgroundFlow,
        surface: &LoopSurface,
        spec: &ShapeSpec,
        initial: &[Point],
        stokes_params: StokesParams,
    ) -> Result<Self, ModelError> {
        Self::with_reference(params, flow, surface, spec, initial, stokes_params, None)
    }

    /// [`Model::new`] with an optional precomputed quasi-sphere reference (e.g. from the
    /// scene layer's cache, [`crate::scene::cache`]). A given reference must be a
    /// relaxation of `initial` with exactly the parameters the model would use
    /// (`report.params == params.quasi_sphere_params()`), have one point per control point,
    /// and conserve the nodal areas of `initial` to the relaxation's `area_tol`
    /// (re-measured here); otherwise an error names the mismatch. `None` relaxes as
    /// [`Model::new`].
    pub fn with_reference(
        params: ModelParams,
        flow: BackgroundFlow,
        surface: &LoopSurface,
        spec: &ShapeSpec,
        initial: &[Point],
        stokes_params: StokesParams,
        precomputed: Option<QuasiSphere>,
    ) -> Result<Self, ModelError> {
        let numerics = ModelNumerics {
            stokes: stokes_params,
            ..ModelNumerics::default()
        };
        Self::with_numerics(params, flow, surface, spec, initial, numerics, precomputed)
    }

    /// [`Model::with_reference`] with all the numerical parameters given (`numerics`); a
    /// precomputed quasi-sphere must have been relaxed with the membrane quadrature
    /// `numerics.membrane`.
    pub fn with_numerics(
        params: ModelParams,
        flow: BackgroundFlow,
        surface: &LoopSurface,
        spec: &ShapeSpec,
        initial: &[Point],
        numerics: ModelNumerics,
        precomputed: Option<QuasiSphere>,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        let quad = MembraneQuadrature::new(surface, numerics.membrane)?;
        quad.check_ctrl(initial)?;
        if let Some(q) = &precomputed {
            check_precomputed(&quad, initial, &params, q)?;
        }
        let initial_area = crate::membrane::area::area(&quad, initial, None)?;
        let mut reference_report = None;
        let reference = match params.reference {
            ReferenceKind::Initial => initial.to_vec(),
            ReferenceKind::Sphere => {
                let sphere = ShapeSpec {
                    kind: ShapeKind::Sphere,
                    ..*spec
                }
                .build()?;
                let a = crate::membrane::area::area(&quad, &sphere.control, None)?;
                let s = (initial_area / a).sqrt();
                sphere.control.iter().map(|p| p * s).collect()
            }
            ReferenceKind::QuasiSphere | ReferenceKind::QuasiSphereC0 => {
                let q = match precomputed {
                    Some(q) => q,
                    None => {
                        let p = params
                            .quasi_sphere_params()
                            .expect("a quasi-sphere reference kind");
                        reference::relax(&quad, initial, &p)?
                    }
                };
                reference_report = Some(q.report);
                q.control
            }
        };
        let b = &params.bilayer;
        let bilayer_elastic = match b.law {
            Some(law) => Some(Hyperelastic::new(quad.clone(), law, &reference)?),
            None => None,
        };
        let cytoskeleton_elastic = match params.cytoskeleton.and_then(|c| c.law) {
            Some(law) => Some(Hyperelastic::new(quad.clone(), law, &reference)?),
            None => None,
        };
        let helfrich = if b.bending > 0.0 {
            Some(Helfrich::new(
                quad.clone(),
                b.bending,
                b.spontaneous_curvature,
            )?)
        } else {
            None
        };
        let area = if b.area_modulus > 0.0 {
            let s0 = crate::membrane::area::area(&quad, &reference, None)?;
            Some(AreaConstraint::area(quad.clone(), b.area_modulus, s0)?)
        } else {
            None
        };
        if let Some(c) = &params.cytoskeleton {
            if c.bending > 0.0 || c.area_modulus > 0.0 {
                return Err(ModelError::Unsupported(
                    "bending or area modulus on the cytoskeleton layer (put them on the bilayer)"
                        .into(),
                ));
            }
        }
        let mesh_elastic = if params.tangential_mesh_motion() == Some(VesicleMesh::Regularised) {
            Some(Hyperelastic::new(quad.clone(), MESH_LAW, initial)?)
        } else {
            None
        };
        let stokes = StokesSolver::new(surface, numerics.stokes)?;
        let mut edges: Vec<(usize, usize)> = surface
            .mesh()
            .triangles()
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        Ok(Self {
            edges,
            params,
            flow,
            quad,
            stokes,
            reference,
            reference_report,
            initial_area,
            bilayer_elastic,
            cytoskeleton_elastic,
            helfrich,
            area,
            tension_params: numerics.tension,
            mesh_elastic,
        })
    }

    /// Shortest control-mesh edge of the control points `x`.
    pub fn shortest_edge(&self, x: &[Point]) -> f64 {
        self.edges
            .iter()
            .map(|&(a, b)| (x[a] - x[b]).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// The parameters.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// The background flow.
    pub fn flow(&self) -> &BackgroundFlow {
        &self.flow
    }

    /// The Stokes operator of the geometry `x` at the model's viscosity ratio, with the
    /// volume mode deflated when the numerics ask for it
    /// ([`StokesSolver::operator_deflated`]).
    pub(crate) fn stokes_operator(
        &self,
        x: &[Point],
    ) -> Result<crate::stokes::StokesOperator, ModelError> {
        let lambda = self.params.viscosity_ratio;
        if !self.stokes.params().deflate_volume {
            return Ok(self.stokes.operator(x, lambda)?);
        }
        let mut w = vec![Point::zeros(); x.len()];
        crate::membrane::area::volume(&self.quad, x, Some(&mut w))?;
        let area = crate::membrane::area::area(&self.quad, x, None)?;
        Ok(self.stokes.operator_deflated(x, lambda, &w, area)?)
    }

    /// The membrane quadrature.
    pub fn quadrature(&self) -> &Arc<MembraneQuadrature> {
        &self.quad
    }

    /// The reference control points of the elastic layers.
    pub fn reference(&self) -> &[Point] {
        &self.reference
    }

    /// The relaxation report of a quasi-sphere reference (`None` for the other kinds).
    pub fn reference_report(&self) -> Option<&QuasiSphereReport> {
        self.reference_report.as_ref()
    }

    /// Whether the state carries the bilayer reference map.
    pub fn has_reference_map(&self) -> bool {
        self.params.kind == ModelKind::CapsuleCapsule && self.params.sliding
    }

    /// The initial state for the control points `initial`.
    pub fn initial_state(&self, initial: &[Point]) -> State {
        State {
            positions: initial.to_vec(),
            bilayer_reference: self.has_reference_map().then(|| self.reference.clone()),
        }
    }

    /// Unflattens `[X | R]`.
    pub fn unflatten(&self, y: &[f64]) -> Result<State, ModelError> {
        let n = self.quad.n_control();
        let expected = if self.has_reference_map() {
            6 * n
        } else {
            3 * n
        };
        if y.len() != expected {
            return Err(ModelError::StateLength {
                got: y.len(),
                expected,
            });
        }
        let pts = |s: &[f64]| -> Vec<Point> {
            s.chunks(3).map(|c| Point::new(c[0], c[1], c[2])).collect()
        };
        Ok(State {
            positions: pts(&y[..3 * n]),
            bilayer_reference: self.has_reference_map().then(|| pts(&y[3 * n..])),
        })
    }

    /// Energies of a state (no velocity).
    pub fn energies(&self, state: &State) -> Result<Energies, ModelError> {
        let x = &state.positions;
        let bilayer = self.bilayer_layer(state)?;
        let mut e = Energies::default();
        for t in self.terms(bilayer.as_deref()) {
            e.add(t.group, t.energy.energy(x)?);
        }
        Ok(e.finish())
    }

    /// Forces, mass solve, Stokes, tension projection, sliding: the velocities of `state`
    /// (module documentation).
    pub fn evaluate(&self, state: &State) -> Result<Evaluation, ModelError> {
        self.evaluate_with(state, EvaluationHints::default())
    }

    /// [`Self::evaluate`] with `hints` (a tension preconditioner, keeping the operator).
    pub fn evaluate_with(
        &self,
        state: &State,
        hints: EvaluationHints,
    ) -> Result<Evaluation, ModelError> {
        let x = &state.positions;
        let n = self.quad.n_control();
        self.quad.check_ctrl(x)?;
        let mass = self.quad.mass_matrix(x)?;
        let mut tmp = vec![Point::zeros(); n];
        let mut f_bl = vec![Point::zeros(); n];
        let mut energies = Energies::default();
        let mut add =
            |term: &dyn MembraneEnergy, acc: &mut Vec<Point>| -> Result<f64, ModelError> {
                let w = term.forces(x, &mut tmp)?;
                for (a, t) in acc.iter_mut().zip(&tmp) {
                    *a += *t;
                }
                Ok(w)
            };
        let mut f_sc = vec![Point::zeros(); n];
        let bilayer = self.bilayer_layer(state)?;
        for t in self.terms(bilayer.as_deref()) {
            let layer = if t.group.on_cytoskeleton() {
                &mut f_sc
            } else {
                &mut f_bl
            };
            energies.add(t.group, add(t.energy, layer)?);
        }
        let energies = energies.finish();
        // Force densities q = M^-1 F.
        let q_bl = mass.solve(&f_bl);
        let q_sc = mass.solve(&f_sc);
        let q: Vec<Point> = q_bl.iter().zip(&q_sc).map(|(a, b)| a + b).collect();
        let op = self.stokes_operator(x)?;
        let v_free = op.velocity(&q, &self.flow)?.control;
        let (v_bl, tension, tension_report) = if self.params.kind.incompressible_bilayer() {
            let solver = TensionSolver::new(&self.quad, x, mass.clone(), self.tension_params)?;
            let target = if self.params.area_relaxation > 0.0 {
                Some(solver.global_area_target(self.initial_area, self.params.area_relaxation)?)
            } else {
                None
            };
            let mob = StokesMobility::new(&op);
            let precond = hints
                .linearization
                .and_then(Linearization::tension_preconditioner)
                .filter(|p| p.order() == n);
            let sol = solver.solve_preconditioned(&mob, &v_free, target.as_deref(), precond)?;
            (sol.velocity, Some(sol.tension), Some(sol.report))
        } else {
            (v_free, None, None)
        };
        let needs_sliding = self.params.kind.is_double_layer() && self.params.sliding;
        let vesicle_mesh = self.params.tangential_mesh_motion();
        let sliding_op = if needs_sliding || vesicle_mesh.is_some() {
            Some(Sliding::new(self.quad.clone(), x, mass.clone())?)
        } else {
            None
        };
        let v_sc = if needs_sliding {
            let s = sliding_op.as_ref().expect("built above");
            s.cytoskeleton_velocity(&v_bl, &q_sc, self.params.friction)?
        } else {
            v_bl.clone()
        };
        let max_sliding = v_sc
            .iter()
            .zip(&v_bl)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let mesh_velocity: Vec<Point> = match vesicle_mesh {
            // (I - Pi) v + Pi r = v + Pi (r - v), r = k M^-1 F_mesh (r = 0: normal only).
            Some(_) => {
                let s = sliding_op.as_ref().expect("built above");
                let mut d: Vec<Point> = v_bl.iter().map(|v| -v).collect();
                if let Some(h) = &self.mesh_elastic {
                    h.forces(x, &mut tmp)?;
                    let k = self.params.mesh_relaxation();
                    for (di, r) in d.iter_mut().zip(mass.solve(&tmp)) {
                        *di += r * k;
                    }
                }
                let t = s.tangential_part(&d)?;
                v_bl.iter().zip(&t).map(|(v, t)| v + t).collect()
            }
            None => v_sc.clone(),
        };
        let mut rate: Vec<f64> = mesh_velocity.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        if let Some(r) = &state.bilayer_reference {
            let w: Vec<Point> = v_sc.iter().zip(&v_bl).map(|(a, b)| a - b).collect();
            let map = ReferenceMap::new(self.quad.clone(), x, mass.clone())?;
            let dr = map.rate(r, &w)?;
            rate.extend(dr.iter().flat_map(|p| [p.x, p.y, p.z]));
        }
        Ok(Evaluation {
            operator: hints.keep_operator.then(|| Arc::new(op)),
            rate,
            mesh_velocity,
            bilayer_velocity: v_bl,
            cytoskeleton_velocity: v_sc,
            tension,
            tension_report,
            energies,
            max_sliding,
        })
    }

    /// Local area ratio `J/J0` of the cytoskeleton (or of the single elastic layer) at the
    /// quadrature points (flat order), if there is an elastic layer.
    pub fn area_ratios(&self, state: &State) -> Result<Option<Vec<f64>>, ModelError> {
        let h = self
            .cytoskeleton_elastic
            .as_ref()
            .or(self.bilayer_elastic.as_ref());
        Ok(match h {
            Some(h) => Some(h.area_ratios(&state.positions)?),
            None => None,
        })
    }
}
