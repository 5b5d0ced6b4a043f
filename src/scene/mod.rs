//! A run described as data: the TOML scene format (README, "Scenes"), its validation, and
//! the runner that writes `timeseries.csv`, `summary.json` and VTU snapshots.
//!
//! Parsing ([`Scene::from_toml`]) rejects unknown keys (serde `deny_unknown_fields`); the
//! keys with a fixed set of values are enums parsed by serde (the model's own types where
//! they exist, [`ModelKind`], [`ReferenceKind`], [`Symmetry`], [`VesicleMesh`], [`Scheme`],
//! [`Axis`], and [`ShapeName`], [`LawName`], [`FlowName`], [`SolveName`]), so that a value
//! that is not allowed is refused with the key path, the line and the allowed values
//! ([`SceneError::Key`]). [`Scene::resolve`] fills the paper's defaults
//! ([`ModelParams::paper`]) and the numerical ones ([`NumericsSection`], [`Numerics`]) and
//! checks every value, naming the key, the value and the allowed range
//! ([`SceneError::OutOfRange`]). [`Scene::to_toml_string`] writes a scene back (keys not
//! given are left out), [`Scene::from_toml_value`] reads one from a `toml::Value` (as a
//! scene with overrides applied).
//! The runner ([`run`]) and the reference cache ([`cache`], used by [`prepare`]) are the
//! only parts that do I/O.

pub mod cache;
pub mod overrides;
mod run;
#[cfg(test)]
pub(crate) mod tests;

pub use run::{
    checkpoint_progress, output_times, prepare, resume, run, simulate, Prepared, Progress,
    RunSummary, Simulated, CHECKPOINT_FILE,
};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::linalg::GmresParams;
use crate::membrane::{HyperelasticLaw, MechanicsParams, TensionParams};
use crate::model::{
    LayerParams, ModelError, ModelKind, ModelNumerics, ModelParams, ReferenceKind, Symmetry,
    VesicleMesh, DEFAULT_FRICTION, DEFAULT_FRICTION_NOTE,
};
use crate::quadrature::{MAX_TRIANGLE_DEGREE, MIN_TRIANGLE_DEGREE};
use crate::shapes::{Axis, ShapeKind, ShapeSpec, ASPECT_RANGE, MAX_LEVEL};
use crate::sim::{Scheme, StepParams};
use crate::stokes::{BackgroundFlow, SolveMethod, StokesParams, StokesQuadParams};
use crate::tabulate::QuadratureParams;

/// A scene that cannot be used, with the key, the value and what is allowed.
#[derive(Debug, Error)]
pub enum SceneError {
    #[error("scene: {0}")]
    Parse(String),
    /// A value that cannot be read (unknown key, wrong type, a string that is not one of the
    /// allowed ones): the key path and toml's message, with the line.
    #[error("scene key {key}: {message}")]
    Key { key: String, message: String },
    #[error("scene key {key} = {value} is out of range (allowed {allowed})")]
    OutOfRange {
        key: String,
        value: String,
        allowed: String,
    },
    #[error("scene key {key}: {message}")]
    Inconsistent { key: String, message: String },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("I/O on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    #[error(transparent)]
    Vtu(#[from] crate::io::vtu::VtuError),
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    #[error("cannot resume from {path}: {why}")]
    Resume { path: String, why: String },
    /// Stopped by a signal while waiting for another process's quasi-sphere relaxation
    /// (nothing of this run to checkpoint yet).
    #[error("stopped by {} while waiting for the relaxation of {waiting_for} by another process", crate::interrupt::name(*signal))]
    Stopped { signal: i32, waiting_for: String },
    /// Stopped by a signal ([`crate::interrupt`]) after writing its checkpoint.
    #[error("stopped by {} at t* = {time:.6}; checkpoint {checkpoint} written (the next `rbcflow run` or `case` resumes it; `rbcflow scene` with --resume)", crate::interrupt::name(*signal))]
    Interrupted {
        signal: i32,
        time: f64,
        checkpoint: String,
    },
}

fn out_of_range(key: &str, value: impl std::fmt::Display, allowed: &str) -> SceneError {
    SceneError::OutOfRange {
        key: key.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// `[shape] kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeName {
    Sphere,
    Spheroid,
    Biconcave,
}

/// `law` of a layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawName {
    Skalak,
    NeoHookean,
}

/// `[flow] kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlowName {
    Shear,
    PlanarExtension,
    AxisymmetricExtension,
    None,
}

/// `[numerics] solve`: how the boundary-integral system is solved ([`SolveMethod`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveName {
    Lu,
    Gmres,
}

/// `[shape]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSection {
    /// "sphere" | "spheroid" | "biconcave".
    pub kind: ShapeName,
    /// Spheroid `r` in `X^2 + Y^2 + r^2 Z^2 = 1` (spheroid only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aspect: Option<f64>,
    /// Symmetry axis "x" | "y" | "z" (default "z").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
    /// Subdivision level (default 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level: Option<i64>,
}

/// Material keys of one layer (`[model]` for single layers, `[model.bilayer]` and
/// `[model.cytoskeleton]` for double layers).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSection {
    /// "skalak" | "neo-hookean".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub law: Option<LawName>,
    /// `G_s / mu_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_modulus: Option<f64>,
    /// Skalak `C`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dilatation: Option<f64>,
    /// `k_b / (R^2 mu_s)`; 0 = off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bending: Option<f64>,
    /// `C0 R`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spontaneous_curvature: Option<f64>,
    /// `k_s / mu_s`; 0 = off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_modulus: Option<f64>,
    /// `C_f*` (cytoskeleton section or `[model]` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
}

impl ModelSection {
    /// The single-layer keys of `[model]`.
    pub fn layer(&self) -> LayerSection {
        LayerSection {
            law: self.law,
            shear_modulus: self.shear_modulus,
            dilatation: self.dilatation,
            bending: self.bending,
            spontaneous_curvature: self.spontaneous_curvature,
            area_modulus: self.area_modulus,
            friction: self.friction,
        }
    }
}

impl LayerSection {
    fn is_empty(&self) -> bool {
        *self == LayerSection::default()
    }
}

/// `[model]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// "vesicle" | "capsule" | "vesicle-capsule" | "capsule-capsule".
    pub kind: ModelKind,
    /// "initial" | "sphere" | "quasi-sphere" | "quasi-sphere-c0" (default "initial").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceKind>,
    /// "axisymmetric" | "free" | "prolate-x" | "prolate-y" | "prolate-z": symmetry of a
    /// quasi-sphere reference's relaxation (default "axisymmetric", the oblate branch;
    /// "free" the prolate minimum with its long axis where the mesh puts it; "prolate-A"
    /// the prolate minimum with its long axis along A, which must lie in the discocyte's
    /// plane; quasi-sphere references only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_symmetry: Option<Symmetry>,
    /// Sliding between the layers (double layers; default true).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sliding: Option<bool>,
    /// Relaxation rate of the global area drift of an incompressible bilayer (default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_relaxation: Option<f64>,
    /// "regularised" | "normal" | "material": node motion of a pure vesicle (default
    /// "normal").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vesicle_mesh: Option<VesicleMesh>,
    /// Mobility `k` of the regularised vesicle mesh's tangential motion (t*^-1; default
    /// [`crate::model::DEFAULT_MESH_RELAXATION`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_relaxation: Option<f64>,
    /// Single-layer overrides (see [`LayerSection`]; no `serde(flatten)`, which does not
    /// combine with `deny_unknown_fields`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub law: Option<LawName>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_modulus: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dilatation: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bending: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spontaneous_curvature: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_modulus: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bilayer: Option<LayerSection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cytoskeleton: Option<LayerSection>,
}

/// `[flow]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// "shear" | "planar-extension" | "axisymmetric-extension" | "none".
    pub kind: FlowName,
    /// Dimensionless rate (Ca); required unless kind = "none".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// `lambda` (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscosity_ratio: Option<f64>,
    /// Stretching axis of the extensional flows (default "z").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
}

/// `[time]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// End time (t*).
    pub end: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_step: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_step: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cfl: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_volume_drift: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_area_drift: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<i64>,
    /// "explicit" (default) | "linearly-implicit" (ROS2) | "ros34pw2".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scheme: Option<Scheme>,
    /// Accepted steps between Jacobian updates of the linearly implicit scheme (default 4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jacobian_every: Option<i64>,
    /// Project every accepted step onto the initial volume (linearly implicit scheme only;
    /// default false; [`crate::sim::StepParams::volume_projection`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume_projection: Option<bool>,
    /// Project onto the initial area too (default: true for a projected incompressible
    /// bilayer, vesicle or vesicle-capsule; [`crate::sim::StepParams::area_projection`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_projection: Option<bool>,
}

/// `[output]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Sampling interval (t*); default `end/100`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub every: Option<f64>,
    /// Snapshot times (t*).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<Vec<f64>>,
    /// Extra subdivision levels of the VTU display mesh (default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refine: Option<i64>,
}

impl OutputSection {
    fn is_empty(&self) -> bool {
        *self == OutputSection::default()
    }
}

/// `[numerics]`: the numerical parameters, all optional; a missing key keeps the code's
/// default, so that a scene without the section runs exactly as before the section existed.
/// Resolved into [`Numerics`] (README, "rbcflow scene", for the table).
///
/// | key | default | allowed | maps to |
/// |---|---|---|---|
/// | `membrane_quadrature_degree` | 6 | 1..=40 | [`MechanicsParams`]`.quadrature.degree` |
/// | `membrane_irregular_depth` | 3 | 0..=16 | [`MechanicsParams`]`.quadrature.irregular_depth` |
/// | `measures_quadrature_degree` | 8 | 1..=40 | [`QuadratureParams`]`.degree` of the observables |
/// | `measures_irregular_depth` | 8 | 0..=16 | [`QuadratureParams`]`.irregular_depth` of the observables |
/// | `stokes_far_degree` | 5 | 1..=40 | [`StokesQuadParams`]`.far_degree` |
/// | `stokes_near_degree` | 5 | 1..=40 | [`StokesQuadParams`]`.near_degree` |
/// | `stokes_near_splits` | 2 | 0..=5 | [`StokesQuadParams`]`.near_splits` |
/// | `stokes_near_factor` | 2 | 0 < value <= 100 | [`StokesQuadParams`]`.near_factor` |
/// | `stokes_singular_depth` | 4 | 0..=12 | [`StokesQuadParams`]`.singular_depth` |
/// | `stokes_singular_degree` | 6 | 1..=40 | [`StokesQuadParams`]`.singular_degree` |
/// | `stokes_duffy_order` | 6 | 1..=20 | [`StokesQuadParams`]`.duffy_order` |
/// | `solve` | "gmres" (capsule, capsule-capsule), "lu" (vesicle, vesicle-capsule): [`default_solve`] | "lu", "gmres" | [`StokesParams`]`.solve` |
/// | `stokes_tolerance` | 1e-10 (gmres only) | 0 < value <= 0.1 | [`SolveMethod::Gmres`]`.rel_tol` |
/// | `stokes_max_iterations` | 1000 (gmres only) | 1..=1000000 | [`SolveMethod::Gmres`]`.max_iterations` |
/// | `tension_tolerance` | 1e-10 | 0 < value <= 0.1 | [`TensionParams`]`.gmres.rel_tol` |
/// | `tension_max_iterations` | 4000 | 1..=1000000 | [`TensionParams`]`.gmres.max_iterations` |
/// | `stokes_volume_deflation` | true (applied for lambda < 1) | true, false | [`StokesParams`]`.deflate_volume` |
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsSection {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub membrane_quadrature_degree: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub membrane_irregular_depth: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measures_quadrature_degree: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measures_irregular_depth: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_far_degree: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_near_degree: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_near_splits: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_near_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_singular_depth: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_singular_degree: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_duffy_order: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solve: Option<SolveName>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_tolerance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_max_iterations: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_tolerance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_max_iterations: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stokes_volume_deflation: Option<bool>,
}

impl NumericsSection {
    fn is_empty(&self) -> bool {
        *self == NumericsSection::default()
    }
}

/// A scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub shape: ShapeSection,
    pub model: ModelSection,
    pub flow: FlowSection,
    pub time: TimeSection,
    #[serde(default, skip_serializing_if = "OutputSection::is_empty")]
    pub output: OutputSection,
    #[serde(default, skip_serializing_if = "NumericsSection::is_empty")]
    pub numerics: NumericsSection,
}

/// The numerical parameters of a run, resolved from `[numerics]` (every parameter, the
/// exposed ones and those the scene cannot change). `Default` is what a scene without
/// `[numerics]` uses: the defaults of the parameter types.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Numerics {
    /// Quadrature of the membrane terms, the mass matrix and the quasi-sphere relaxation.
    pub membrane: MechanicsParams,
    /// Boundary-integral quadrature and velocity solve.
    pub stokes: StokesParams,
    /// Tension solve of the incompressible bilayers.
    pub tension: TensionParams,
    /// Quadrature of the observables (area, volume, moments; [`crate::measures`]).
    pub measures: QuadratureParams,
}

impl Numerics {
    /// The parameters of the model ([`Model::with_numerics`](crate::model::Model::with_numerics)).
    pub fn model(&self) -> ModelNumerics {
        ModelNumerics {
            membrane: self.membrane,
            stokes: self.stokes,
            tension: self.tension,
        }
    }
}

/// A scene with every default filled in and every value checked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resolved {
    pub shape: ShapeSpec,
    pub model: ModelParams,
    pub flow: BackgroundFlow,
    pub end: f64,
    pub steps: StepParams,
    pub every: f64,
    pub snapshots: Vec<f64>,
    pub refine: usize,
    pub numerics: Numerics,
    /// Where each default that matters came from (e.g. the friction).
    pub notes: Vec<String>,
}

/// The scene spelling of an enum value (`"vesicle-capsule"`).
fn spelling<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

/// An integer key in `lo..=hi`, or `dflt` when not given.
fn count(
    key: &str,
    v: Option<i64>,
    dflt: usize,
    lo: usize,
    hi: usize,
) -> Result<usize, SceneError> {
    match v {
        None => Ok(dflt),
        Some(n) if (lo as i64..=hi as i64).contains(&n) => Ok(n as usize),
        Some(n) => Err(out_of_range(key, n, &format!("{lo}..={hi}"))),
    }
}

fn finite(key: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<f64, SceneError> {
    let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
    if ok {
        Ok(v)
    } else {
        let l = if lo_open { "<" } else { "<=" };
        Err(out_of_range(key, v, &format!("{lo} {l} value <= {hi}")))
    }
}

/// Applies the overrides of `sec` (keys prefixed by `prefix`) to `layer`.
fn apply_layer(
    prefix: &str,
    sec: &LayerSection,
    layer: &mut LayerParams,
) -> Result<(), SceneError> {
    let key = |k: &str| format!("{prefix}.{k}");
    let (g_default, c_default) = match layer.law {
        Some(HyperelasticLaw::Skalak {
            shear_modulus,
            area_ratio,
        }) => (shear_modulus, area_ratio),
        Some(HyperelasticLaw::NeoHookean { shear_modulus }) => (shear_modulus, 0.0),
        None => (1.0, 0.0),
    };
    let g = match sec.shear_modulus {
        Some(g) => finite(&key("shear_modulus"), g, 0.0, 1e6, true)?,
        None => g_default,
    };
    let law = sec.law.or(layer.law.map(|l| match l {
        HyperelasticLaw::Skalak { .. } => LawName::Skalak,
        HyperelasticLaw::NeoHookean { .. } => LawName::NeoHookean,
    }));
    match law {
        Some(LawName::Skalak) => {
            let c = match sec.dilatation {
                Some(c) => finite(&key("dilatation"), c, 0.0, 1e6, false)?,
                None if matches!(layer.law, Some(HyperelasticLaw::Skalak { .. })) => c_default,
                None => return Err(SceneError::Inconsistent {
                    key: key("dilatation"),
                    message:
                        "law = \"skalak\" on this layer needs dilatation (Skalak C, 0 <= C <= 1e6)"
                            .into(),
                }),
            };
            layer.law = Some(HyperelasticLaw::Skalak {
                shear_modulus: g,
                area_ratio: c,
            });
        }
        Some(LawName::NeoHookean) => {
            if let Some(c) = sec.dilatation {
                return Err(SceneError::Inconsistent {
                    key: key("dilatation"),
                    message: format!("= {c} applies to law = \"skalak\" only"),
                });
            }
            layer.law = Some(HyperelasticLaw::NeoHookean { shear_modulus: g });
        }
        None => {
            for (k, v) in [
                ("shear_modulus", sec.shear_modulus),
                ("dilatation", sec.dilatation),
            ] {
                if let Some(v) = v {
                    return Err(SceneError::Inconsistent {
                        key: key(k),
                        message: format!("= {v}: this layer is a 2D fluid (no in-plane law)"),
                    });
                }
            }
        }
    }
    if let Some(b) = sec.bending {
        layer.bending = finite(&key("bending"), b, 0.0, 1e3, false)?;
    }
    if let Some(c) = sec.spontaneous_curvature {
        layer.spontaneous_curvature =
            finite(&key("spontaneous_curvature"), c, -100.0, 100.0, false)?;
    }
    if let Some(k) = sec.area_modulus {
        layer.area_modulus = finite(&key("area_modulus"), k, 0.0, 1e8, false)?;
    }
    Ok(())
}

/// A deserialization error with its key path (none for a syntax error of the document).
fn keyed(e: serde_path_to_error::Error<toml::de::Error>) -> SceneError {
    let key = e.path().to_string();
    let message = e.into_inner().to_string().trim_end().to_string();
    if key.is_empty() || key == "." {
        SceneError::Parse(message)
    } else {
        SceneError::Key { key, message }
    }
}

impl Scene {
    /// Parses TOML text (unknown keys are rejected).
    ///
    /// A value that cannot be read is reported with its key path and toml's message, which
    /// shows the line (for a string that is not allowed, serde's "unknown variant `foo`,
    /// expected one of ..." lists the allowed ones).
    pub fn from_toml(text: &str) -> Result<Self, SceneError> {
        serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(keyed)
    }

    /// Reads a scene from a TOML value (e.g. a scene with study overrides applied), with the
    /// same checks as [`Scene::from_toml`] (without line numbers).
    pub fn from_toml_value(value: toml::Value) -> Result<Self, SceneError> {
        serde_path_to_error::deserialize(value).map_err(keyed)
    }

    /// The scene as a TOML document that [`Scene::from_toml`] reads back to an equal scene
    /// (keys that are not given are left out).
    pub fn to_toml_string(&self) -> Result<String, SceneError> {
        toml::to_string(self).map_err(|e| SceneError::Parse(format!("cannot write TOML: {e}")))
    }

    /// Fills defaults and checks every value.
    pub fn resolve(&self) -> Result<Resolved, SceneError> {
        let mut notes = Vec::new();
        // [shape]
        let s = &self.shape;
        let kind = match (s.kind, s.aspect) {
            (ShapeName::Sphere, None) => ShapeKind::Sphere,
            (ShapeName::Biconcave, None) => ShapeKind::Biconcave,
            (ShapeName::Spheroid, Some(a)) => {
                let (lo, hi) = ASPECT_RANGE;
                ShapeKind::Spheroid {
                    aspect: finite("shape.aspect", a, lo, hi, false)?,
                }
            }
            (ShapeName::Spheroid, None) => {
                return Err(SceneError::Inconsistent {
                    key: "shape.aspect".into(),
                    message: format!(
                        "required for kind = \"spheroid\" (allowed {}..={})",
                        ASPECT_RANGE.0, ASPECT_RANGE.1
                    ),
                })
            }
            (ShapeName::Sphere | ShapeName::Biconcave, Some(a)) => {
                return Err(SceneError::Inconsistent {
                    key: "shape.aspect".into(),
                    message: format!("= {a} applies to kind = \"spheroid\" only"),
                })
            }
        };
        let axis = s.axis.unwrap_or(Axis::Z);
        let level = s.level.unwrap_or(2);
        if !(1..=MAX_LEVEL as i64).contains(&level) {
            return Err(out_of_range(
                "shape.level",
                level,
                &format!("1..={MAX_LEVEL}"),
            ));
        }
        let shape = ShapeSpec {
            kind,
            axis,
            level: level as usize,
        };
        // [model]
        let m = &self.model;
        let mkind = m.kind;
        let mut model = ModelParams::paper(mkind);
        model.reference = m.reference.unwrap_or(ReferenceKind::Initial);
        if let Some(v) = m.reference_symmetry {
            model.reference_symmetry = v;
            if model.quasi_sphere_params().is_none() {
                return Err(SceneError::Inconsistent {
                    key: "model.reference_symmetry".into(),
                    message: format!(
                        "= \"{}\" applies to reference = \"quasi-sphere\" | \"quasi-sphere-c0\" only",
                        spelling(&v)
                    ),
                });
            }
        }
        if let Some(v) = m.vesicle_mesh {
            if mkind != ModelKind::Vesicle {
                return Err(SceneError::Inconsistent {
                    key: "model.vesicle_mesh".into(),
                    message: "applies to kind = \"vesicle\" only".into(),
                });
            }
            model.vesicle_mesh = v;
            model.mesh_relaxation =
                (v == VesicleMesh::Regularised).then_some(crate::model::DEFAULT_MESH_RELAXATION);
        }
        if let Some(k) = m.mesh_relaxation {
            if model.tangential_mesh_motion() != Some(VesicleMesh::Regularised) {
                return Err(SceneError::Inconsistent {
                    key: "model.mesh_relaxation".into(),
                    message:
                        "applies to kind = \"vesicle\" with vesicle_mesh = \"regularised\" only"
                            .into(),
                });
            }
            model.mesh_relaxation = Some(finite("model.mesh_relaxation", k, 0.0, 1e6, true)?);
        }
        if let Some(k) = m.area_relaxation {
            model.area_relaxation = finite("model.area_relaxation", k, 0.0, 1e6, false)?;
        }
        let mut friction: Option<f64>;
        if mkind.is_double_layer() {
            let only_friction = LayerSection {
                friction: None,
                ..m.layer()
            }
            .is_empty();
            if !only_friction {
                return Err(SceneError::Inconsistent {
                    key: "model".into(),
                    message: format!(
                        "kind = \"{}\" is a double-layer model: put material keys in [model.bilayer] or [model.cytoskeleton] (only friction may stay in [model])",
                        spelling(&m.kind)
                    ),
                });
            }
            friction = m.friction;
            if let Some(b) = &m.bilayer {
                if b.friction.is_some() {
                    return Err(SceneError::Inconsistent {
                        key: "model.bilayer.friction".into(),
                        message: "friction belongs to [model.cytoskeleton] or [model]".into(),
                    });
                }
                apply_layer("model.bilayer", b, &mut model.bilayer)?;
            }
            let mut cyto = model.cytoskeleton.expect("double layer");
            if let Some(c) = &m.cytoskeleton {
                if c.bending.is_some()
                    || c.area_modulus.is_some()
                    || c.spontaneous_curvature.is_some()
                {
                    return Err(SceneError::Inconsistent {
                        key: "model.cytoskeleton".into(),
                        message: "bending, spontaneous_curvature and area_modulus belong to [model.bilayer]".into(),
                    });
                }
                if let (Some(a), Some(_)) = (c.friction, friction) {
                    return Err(SceneError::Inconsistent {
                        key: "model.cytoskeleton.friction".into(),
                        message: format!("= {a} given twice (also in [model])"),
                    });
                }
                friction = friction.or(c.friction);
                apply_layer("model.cytoskeleton", c, &mut cyto)?;
            }
            model.cytoskeleton = Some(cyto);
            model.sliding = m.sliding.unwrap_or(true);
            match friction {
                Some(f) => {
                    model.friction = finite("model.friction", f, 0.0, 1e12, true)?;
                }
                None => {
                    model.friction = DEFAULT_FRICTION;
                    notes.push(format!(
                        "friction not given: C_f* = {DEFAULT_FRICTION:.1} ({DEFAULT_FRICTION_NOTE})"
                    ));
                }
            }
        } else {
            for (name, sec) in [
                ("model.bilayer", &m.bilayer),
                ("model.cytoskeleton", &m.cytoskeleton),
            ] {
                if sec.is_some() {
                    return Err(SceneError::Inconsistent {
                        key: name.into(),
                        message: format!(
                            "kind = \"{}\" has one layer: put its keys in [model]",
                            spelling(&m.kind)
                        ),
                    });
                }
            }
            if let Some(s) = m.sliding {
                return Err(SceneError::Inconsistent {
                    key: "model.sliding".into(),
                    message: format!("= {s} applies to double-layer models only"),
                });
            }
            if let Some(f) = m.friction {
                return Err(SceneError::Inconsistent {
                    key: "model.friction".into(),
                    message: format!("= {f} applies to double-layer models only"),
                });
            }
            apply_layer("model", &m.layer(), &mut model.bilayer)?;
        }
        // [flow]
        let f = &self.flow;
        let lambda = finite(
            "flow.viscosity_ratio",
            f.viscosity_ratio.unwrap_or(1.0),
            0.0,
            1e4,
            true,
        )?;
        model.viscosity_ratio = lambda;
        let rate = || -> Result<f64, SceneError> {
            let name = spelling(&f.kind);
            match f.rate {
                Some(r) => finite("flow.rate", r, -1e3, 1e3, false),
                None => Err(SceneError::Inconsistent {
                    key: "flow.rate".into(),
                    message: format!(
                        "required for kind = \"{name}\" (allowed -1000 <= rate <= 1000)"
                    ),
                }),
            }
        };
        let faxis = f.axis.unwrap_or(Axis::Z);
        let flow = match f.kind {
            FlowName::None => {
                if let Some(r) = f.rate {
                    return Err(SceneError::Inconsistent {
                        key: "flow.rate".into(),
                        message: format!("= {r} given for kind = \"none\""),
                    });
                }
                BackgroundFlow::None
            }
            FlowName::Shear => {
                if f.axis.is_some() {
                    return Err(SceneError::Inconsistent {
                        key: "flow.axis".into(),
                        message: "shear is fixed as u = (rate y, 0, 0); axis applies to extensional flows".into(),
                    });
                }
                BackgroundFlow::Shear { rate: rate()? }
            }
            FlowName::PlanarExtension => BackgroundFlow::PlanarExtension {
                rate: rate()?,
                axis: faxis,
            },
            FlowName::AxisymmetricExtension => BackgroundFlow::AxisymmetricExtension {
                rate: rate()?,
                axis: faxis,
            },
        };
        // [time]
        let t = &self.time;
        // Area is conserved (up to numerical drift) only by an incompressible bilayer or a
        // global area penalty; otherwise its change is physical and not a divergence test.
        let area_compliant =
            !model.kind.incompressible_bilayer() && model.bilayer.area_modulus == 0.0;
        let end = finite("time.end", t.end, 0.0, 1e7, true)?;
        let d = StepParams::default();
        let opt = |key: &str, v: Option<f64>, dflt: f64| -> Result<f64, SceneError> {
            match v {
                Some(v) => finite(key, v, 0.0, 1e7, true),
                None => Ok(dflt),
            }
        };
        let mut steps = StepParams {
            initial_step: opt("time.initial_step", t.initial_step, d.initial_step)?,
            max_step: opt("time.max_step", t.max_step, d.max_step)?,
            min_step: opt("time.min_step", t.min_step, d.min_step)?,
            tolerance: opt("time.tolerance", t.tolerance, d.tolerance)?,
            cfl: opt("time.cfl", t.cfl, d.cfl)?,
            max_volume_drift: opt(
                "time.max_volume_drift",
                t.max_volume_drift,
                d.max_volume_drift,
            )?,
            max_area_drift: match t.max_area_drift {
                Some(v) => finite("time.max_area_drift", v, 0.0, 1e7, true)?,
                None if area_compliant => {
                    notes.push(
                        "time.max_area_drift not given and the model does not conserve area (no area modulus, no incompressible bilayer): the area limit is off; area change is reported".into(),
                    );
                    f64::INFINITY
                }
                None => d.max_area_drift,
            },
            max_steps: d.max_steps,
            scheme: t.scheme.unwrap_or(d.scheme),
            jacobian_every: d.jacobian_every,
            volume_projection: t.volume_projection.unwrap_or(d.volume_projection),
            area_projection: false,
        };
        // An incompressible bilayer's area is an invariant like its volume: projected, both
        // are kept (along dV/dX alone the area would move; src/sim/mod.rs).
        let incompressible = model.kind.incompressible_bilayer();
        steps.area_projection = match t.area_projection {
            Some(true) if !incompressible => {
                return Err(SceneError::Inconsistent {
                    key: "time.area_projection".into(),
                    message: format!(
                        "true needs an incompressible bilayer (model.kind \"vesicle\" or \"vesicle-capsule\"), whose area is an invariant; model.kind is \"{}\"",
                        model.kind.name()
                    ),
                })
            }
            Some(true) if !steps.volume_projection => {
                return Err(SceneError::Inconsistent {
                    key: "time.area_projection".into(),
                    message: "true needs time.volume_projection = true (the area is projected with the volume)".into(),
                })
            }
            Some(v) => v,
            None => steps.volume_projection && incompressible,
        };
        if steps.volume_projection && !steps.scheme.is_linearly_implicit() {
            return Err(SceneError::Inconsistent {
                key: "time.volume_projection".into(),
                message: "true needs a linearly implicit time.scheme, \"linearly-implicit\" or \"ros34pw2\" (the explicit scheme's error estimate uses the evaluation at the unprojected state)".into(),
            });
        }
        if let Some(n) = t.jacobian_every {
            if !(1..=1_000_000).contains(&n) {
                return Err(out_of_range("time.jacobian_every", n, "1..=1000000"));
            }
            steps.jacobian_every = n as usize;
        }
        if let Some(n) = t.max_steps {
            if !(1..=1_000_000_000).contains(&n) {
                return Err(out_of_range("time.max_steps", n, "1..=1000000000"));
            }
            steps.max_steps = n as usize;
        }
        if steps.min_step > steps.initial_step.min(steps.max_step) {
            return Err(out_of_range(
                "time.min_step",
                steps.min_step,
                "0 < value <= min(time.initial_step, time.max_step)",
            ));
        }
        // [output]
        let o = &self.output;
        let every = match o.every {
            Some(e) => finite("output.every", e, 0.0, end, true)?,
            None => end / 100.0,
        };
        if end / every > 1e6 {
            return Err(out_of_range(
                "output.every",
                every,
                &format!("time.end/1e6 = {} <= value <= time.end", end / 1e6),
            ));
        }
        let mut snapshots = o.snapshots.clone().unwrap_or_default();
        for (k, &s) in snapshots.iter().enumerate() {
            finite(&format!("output.snapshots[{k}]"), s, 0.0, end, false)?;
        }
        snapshots.sort_by(f64::total_cmp);
        snapshots.dedup();
        let refine = o.refine.unwrap_or(1);
        if !(0..=3).contains(&refine) {
            return Err(out_of_range("output.refine", refine, "0..=3"));
        }
        let numerics = self.numerics.resolve(model.kind)?;
        model.validate()?;
        Ok(Resolved {
            shape,
            model,
            flow,
            end,
            steps,
            every,
            snapshots,
            refine: refine as usize,
            numerics,
            notes,
        })
    }
}

impl NumericsSection {
    /// The numerics of a `kind` model with every default filled in and every value checked
    /// (keys `numerics.*`, table in [`NumericsSection`]). The velocity solve's default
    /// depends on the model ([`default_solve`]).
    pub fn resolve(&self, kind: ModelKind) -> Result<Numerics, SceneError> {
        let n = self;
        let key = |k: &str| format!("numerics.{k}");
        let degree = |k: &str, v: Option<i64>, dflt: usize| {
            count(&key(k), v, dflt, MIN_TRIANGLE_DEGREE, MAX_TRIANGLE_DEGREE)
        };
        let tolerance = |k: &str, v: Option<f64>, dflt: f64| match v {
            Some(v) => finite(&key(k), v, 0.0, 0.1, true),
            None => Ok(dflt),
        };
        let d = Numerics::default();
        let membrane = MechanicsParams {
            quadrature: QuadratureParams {
                degree: degree(
                    "membrane_quadrature_degree",
                    n.membrane_quadrature_degree,
                    d.membrane.quadrature.degree,
                )?,
                irregular_depth: count(
                    &key("membrane_irregular_depth"),
                    n.membrane_irregular_depth,
                    d.membrane.quadrature.irregular_depth,
                    0,
                    16,
                )?,
            },
        };
        let measures = QuadratureParams {
            degree: degree(
                "measures_quadrature_degree",
                n.measures_quadrature_degree,
                d.measures.degree,
            )?,
            irregular_depth: count(
                &key("measures_irregular_depth"),
                n.measures_irregular_depth,
                d.measures.irregular_depth,
                0,
                16,
            )?,
        };
        let q = d.stokes.quadrature;
        let quadrature = StokesQuadParams {
            far_degree: degree("stokes_far_degree", n.stokes_far_degree, q.far_degree)?,
            near_degree: degree("stokes_near_degree", n.stokes_near_degree, q.near_degree)?,
            near_splits: count(
                &key("stokes_near_splits"),
                n.stokes_near_splits,
                q.near_splits,
                0,
                5,
            )?,
            near_factor: match n.stokes_near_factor {
                Some(v) => finite(&key("stokes_near_factor"), v, 0.0, 100.0, true)?,
                None => q.near_factor,
            },
            singular_depth: count(
                &key("stokes_singular_depth"),
                n.stokes_singular_depth,
                q.singular_depth,
                0,
                12,
            )?,
            singular_degree: degree(
                "stokes_singular_degree",
                n.stokes_singular_degree,
                q.singular_degree,
            )?,
            duffy_order: count(
                &key("stokes_duffy_order"),
                n.stokes_duffy_order,
                q.duffy_order,
                1,
                20,
            )?,
            ..q
        };
        let solve = match n.solve.unwrap_or(default_solve(kind)) {
            SolveName::Gmres => {
                let g = STOKES_GMRES;
                SolveMethod::Gmres {
                    rel_tol: tolerance("stokes_tolerance", n.stokes_tolerance, g.rel_tol)?,
                    restart: g.restart,
                    max_iterations: count(
                        &key("stokes_max_iterations"),
                        n.stokes_max_iterations,
                        g.max_iterations,
                        1,
                        1_000_000,
                    )?,
                }
            }
            SolveName::Lu => {
                let given = [
                    (
                        "stokes_tolerance",
                        n.stokes_tolerance.map(|v| format!("{v:?}")),
                    ),
                    (
                        "stokes_max_iterations",
                        n.stokes_max_iterations.map(|v| v.to_string()),
                    ),
                ];
                for (k, v) in given {
                    if let Some(v) = v {
                        return Err(SceneError::Inconsistent {
                            key: key(k),
                            message: format!(
                                "= {v} applies to solve = \"gmres\" only (a {} solves by \"lu\" unless numerics.solve says otherwise)",
                                kind.name()
                            ),
                        });
                    }
                }
                SolveMethod::Lu
            }
        };
        let t = d.tension;
        let tension = TensionParams {
            gmres: GmresParams {
                rel_tol: tolerance("tension_tolerance", n.tension_tolerance, t.gmres.rel_tol)?,
                max_iterations: count(
                    &key("tension_max_iterations"),
                    n.tension_max_iterations,
                    t.gmres.max_iterations,
                    1,
                    1_000_000,
                )?,
                ..t.gmres
            },
            ..t
        };
        Ok(Numerics {
            membrane,
            stokes: StokesParams {
                quadrature,
                solve,
                deflate_volume: n
                    .stokes_volume_deflation
                    .unwrap_or(DEFAULT_VOLUME_DEFLATION),
            },
            tension,
            measures,
        })
    }
}

/// The velocity solve of a scene without `numerics.solve`: GMRES for the models whose
/// bilayer has no tension unknown (capsule, capsule-capsule: one right-hand side per
/// geometry), LU for the vesicle and the vesicle-capsule (their tension solve applies the
/// mobility ~100 times per geometry, and the LU is then paid once). Measured at level 3,
/// the transition point, 2 threads (docs/design.md, "GMRES against LU"): GMRES -12 % of
/// the wall time for the capsule and -9 % for the capsule-capsule, +42 % for the
/// vesicle-capsule; the runs agree to 1.6e-12 in volume drift and to 10 digits in every
/// column but the ill-conditioned inclination of a nearly axisymmetric shape (6.6e-5).
/// Default since `PHYSICS_VERSION` 3.
pub fn default_solve(kind: ModelKind) -> SolveName {
    if kind.incompressible_bilayer() {
        SolveName::Lu
    } else {
        SolveName::Gmres
    }
}

/// The volume-mode deflation without `numerics.stokes_volume_deflation`: on (applied for
/// lambda < 1 only, [`Model`](crate::model::Model)'s Stokes operator). It turns the
/// `1/lambda` amplification of the quadrature's flux error into `2/(1 + lambda)`
/// (docs/design.md, "Volume-mode deflation"); default since `PHYSICS_VERSION` 3.
pub const DEFAULT_VOLUME_DEFLATION: bool = true;

/// GMRES of the velocity solve with `solve = "gmres"` when its keys are not given (those of
/// `rbcflow bench stokes`): relative residual 1e-10, restart 100, at most 1000 iterations.
pub const STOKES_GMRES: GmresParams = GmresParams {
    rel_tol: 1e-10,
    restart: 100,
    max_iterations: 1000,
};
