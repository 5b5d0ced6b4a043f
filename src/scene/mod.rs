//! A run described as data: the TOML scene format (README, "Scenes"), its validation, and
//! the runner that writes `timeseries.csv`, `summary.json` and VTU snapshots.
//!
//! Parsing ([`Scene::from_toml`]) rejects unknown keys (serde `deny_unknown_fields`);
//! [`Scene::resolve`] fills the paper's defaults ([`ModelParams::paper`]) and checks every
//! value, naming the key, the value and the allowed range ([`SceneError::OutOfRange`]).
//! The runner ([`run`]) and the reference cache ([`cache`], used by [`prepare`]) are the
//! only parts that do I/O.

pub mod cache;
pub mod overrides;
mod run;

pub use run::{
    output_times, prepare, resume, run, simulate, Prepared, Progress, RunSummary, Simulated,
    CHECKPOINT_FILE,
};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::membrane::HyperelasticLaw;
use crate::model::{
    LayerParams, ModelError, ModelKind, ModelParams, ReferenceKind, Symmetry, VesicleMesh,
    DEFAULT_FRICTION, DEFAULT_FRICTION_NOTE,
};
use crate::shapes::{Axis, ShapeKind, ShapeSpec, ASPECT_RANGE, MAX_LEVEL};
use crate::sim::{Scheme, StepParams};
use crate::stokes::BackgroundFlow;

/// A scene that cannot be used, with the key, the value and what is allowed.
#[derive(Debug, Error)]
pub enum SceneError {
    #[error("scene: {0}")]
    Parse(String),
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
}

fn out_of_range(key: &str, value: impl std::fmt::Display, allowed: &str) -> SceneError {
    SceneError::OutOfRange {
        key: key.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// `[shape]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSection {
    /// "sphere" | "spheroid" | "biconcave".
    pub kind: String,
    /// Spheroid `r` in `X^2 + Y^2 + r^2 Z^2 = 1` (spheroid only).
    pub aspect: Option<f64>,
    /// Symmetry axis "x" | "y" | "z" (default "z").
    pub axis: Option<String>,
    /// Subdivision level (default 2).
    pub level: Option<i64>,
}

/// Material keys of one layer (`[model]` for single layers, `[model.bilayer]` and
/// `[model.cytoskeleton]` for double layers).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSection {
    /// "skalak" | "neo-hookean".
    pub law: Option<String>,
    /// `G_s / mu_s`.
    pub shear_modulus: Option<f64>,
    /// Skalak `C`.
    pub dilatation: Option<f64>,
    /// `k_b / (R^2 mu_s)`; 0 = off.
    pub bending: Option<f64>,
    /// `C0 R`.
    pub spontaneous_curvature: Option<f64>,
    /// `k_s / mu_s`; 0 = off.
    pub area_modulus: Option<f64>,
    /// `C_f*` (cytoskeleton section or `[model]` only).
    pub friction: Option<f64>,
}

impl ModelSection {
    /// The single-layer keys of `[model]`.
    pub fn layer(&self) -> LayerSection {
        LayerSection {
            law: self.law.clone(),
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
    pub kind: String,
    /// "initial" | "sphere" | "quasi-sphere" | "quasi-sphere-c0" (default "initial").
    pub reference: Option<String>,
    /// "axisymmetric" | "free": symmetry of a quasi-sphere reference's relaxation (default
    /// "axisymmetric", the oblate branch; quasi-sphere references only).
    pub reference_symmetry: Option<String>,
    /// Sliding between the layers (double layers; default true).
    pub sliding: Option<bool>,
    /// Relaxation rate of the global area drift of an incompressible bilayer (default 0).
    pub area_relaxation: Option<f64>,
    /// "normal" | "material": node motion of a pure vesicle (default "normal").
    pub vesicle_mesh: Option<String>,
    /// Single-layer overrides (see [`LayerSection`]; no `serde(flatten)`, which does not
    /// combine with `deny_unknown_fields`).
    pub law: Option<String>,
    pub shear_modulus: Option<f64>,
    pub dilatation: Option<f64>,
    pub bending: Option<f64>,
    pub spontaneous_curvature: Option<f64>,
    pub area_modulus: Option<f64>,
    pub friction: Option<f64>,
    pub bilayer: Option<LayerSection>,
    pub cytoskeleton: Option<LayerSection>,
}

/// `[flow]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// "shear" | "planar-extension" | "axisymmetric-extension" | "none".
    pub kind: String,
    /// Dimensionless rate (Ca); required unless kind = "none".
    pub rate: Option<f64>,
    /// `lambda` (default 1).
    pub viscosity_ratio: Option<f64>,
    /// Stretching axis of the extensional flows (default "z").
    pub axis: Option<String>,
}

/// `[time]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// End time (t*).
    pub end: f64,
    pub initial_step: Option<f64>,
    pub max_step: Option<f64>,
    pub min_step: Option<f64>,
    pub tolerance: Option<f64>,
    pub cfl: Option<f64>,
    pub max_volume_drift: Option<f64>,
    pub max_area_drift: Option<f64>,
    pub max_steps: Option<i64>,
    /// "explicit" (default) | "linearly-implicit".
    pub scheme: Option<String>,
    /// Accepted steps between Jacobian updates of the linearly implicit scheme (default 4).
    pub jacobian_every: Option<i64>,
}

/// `[output]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Sampling interval (t*); default `end/100`.
    pub every: Option<f64>,
    /// Snapshot times (t*).
    pub snapshots: Option<Vec<f64>>,
    /// Extra subdivision levels of the VTU display mesh (default 1).
    pub refine: Option<i64>,
}

/// A scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub shape: ShapeSection,
    pub model: ModelSection,
    pub flow: FlowSection,
    pub time: TimeSection,
    #[serde(default)]
    pub output: OutputSection,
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
    /// Where each default that matters came from (e.g. the friction).
    pub notes: Vec<String>,
}

fn parse_axis(key: &str, v: &str) -> Result<Axis, SceneError> {
    match v {
        "x" => Ok(Axis::X),
        "y" => Ok(Axis::Y),
        "z" => Ok(Axis::Z),
        _ => Err(out_of_range(
            key,
            format!("\"{v}\""),
            "\"x\" | \"y\" | \"z\"",
        )),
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
    let law = match sec.law.as_deref() {
        None => layer.law.map(|l| match l {
            HyperelasticLaw::Skalak { .. } => "skalak",
            HyperelasticLaw::NeoHookean { .. } => "neo-hookean",
        }),
        Some(s @ ("skalak" | "neo-hookean")) => Some(s),
        Some(other) => {
            return Err(out_of_range(
                &key("law"),
                format!("\"{other}\""),
                "\"skalak\" | \"neo-hookean\"",
            ))
        }
    };
    match law {
        Some("skalak") => {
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
        Some(_) => {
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

impl Scene {
    /// Parses TOML text (unknown keys are rejected).
    pub fn from_toml(text: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))
    }

    /// Fills defaults and checks every value.
    pub fn resolve(&self) -> Result<Resolved, SceneError> {
        let mut notes = Vec::new();
        // [shape]
        let s = &self.shape;
        let kind = match (s.kind.as_str(), s.aspect) {
            ("sphere", None) => ShapeKind::Sphere,
            ("biconcave", None) => ShapeKind::Biconcave,
            ("spheroid", Some(a)) => {
                let (lo, hi) = ASPECT_RANGE;
                ShapeKind::Spheroid {
                    aspect: finite("shape.aspect", a, lo, hi, false)?,
                }
            }
            ("spheroid", None) => {
                return Err(SceneError::Inconsistent {
                    key: "shape.aspect".into(),
                    message: format!(
                        "required for kind = \"spheroid\" (allowed {}..={})",
                        ASPECT_RANGE.0, ASPECT_RANGE.1
                    ),
                })
            }
            ("sphere" | "biconcave", Some(a)) => {
                return Err(SceneError::Inconsistent {
                    key: "shape.aspect".into(),
                    message: format!("= {a} applies to kind = \"spheroid\" only"),
                })
            }
            (other, _) => {
                return Err(out_of_range(
                    "shape.kind",
                    format!("\"{other}\""),
                    "\"sphere\" | \"spheroid\" | \"biconcave\"",
                ))
            }
        };
        let axis = parse_axis("shape.axis", s.axis.as_deref().unwrap_or("z"))?;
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
        let mkind = match m.kind.as_str() {
            "vesicle" => ModelKind::Vesicle,
            "capsule" => ModelKind::Capsule,
            "vesicle-capsule" => ModelKind::VesicleCapsule,
            "capsule-capsule" => ModelKind::CapsuleCapsule,
            other => {
                return Err(out_of_range(
                    "model.kind",
                    format!("\"{other}\""),
                    "\"vesicle\" | \"capsule\" | \"vesicle-capsule\" | \"capsule-capsule\"",
                ))
            }
        };
        let mut model = ModelParams::paper(mkind);
        model.reference = match m.reference.as_deref().unwrap_or("initial") {
            "initial" => ReferenceKind::Initial,
            "sphere" => ReferenceKind::Sphere,
            "quasi-sphere" => ReferenceKind::QuasiSphere,
            "quasi-sphere-c0" => ReferenceKind::QuasiSphereC0,
            other => {
                return Err(out_of_range(
                    "model.reference",
                    format!("\"{other}\""),
                    "\"initial\" | \"sphere\" | \"quasi-sphere\" | \"quasi-sphere-c0\"",
                ))
            }
        };
        if let Some(v) = m.reference_symmetry.as_deref() {
            model.reference_symmetry = match v {
                "axisymmetric" => Symmetry::Axisymmetric,
                "free" => Symmetry::Free,
                other => {
                    return Err(out_of_range(
                        "model.reference_symmetry",
                        format!("\"{other}\""),
                        "\"axisymmetric\" | \"free\"",
                    ))
                }
            };
            if model.quasi_sphere_params().is_none() {
                return Err(SceneError::Inconsistent {
                    key: "model.reference_symmetry".into(),
                    message: format!(
                        "= \"{v}\" applies to reference = \"quasi-sphere\" | \"quasi-sphere-c0\" only"
                    ),
                });
            }
        }
        if let Some(v) = m.vesicle_mesh.as_deref() {
            if mkind != ModelKind::Vesicle {
                return Err(SceneError::Inconsistent {
                    key: "model.vesicle_mesh".into(),
                    message: "applies to kind = \"vesicle\" only".into(),
                });
            }
            model.vesicle_mesh = match v {
                "normal" => VesicleMesh::Normal,
                "material" => VesicleMesh::Material,
                other => {
                    return Err(out_of_range(
                        "model.vesicle_mesh",
                        format!("\"{other}\""),
                        "\"normal\" | \"material\"",
                    ))
                }
            };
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
                        m.kind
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
                            m.kind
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
        let rate = |name: &str| -> Result<f64, SceneError> {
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
        let faxis = parse_axis("flow.axis", f.axis.as_deref().unwrap_or("z"))?;
        let flow = match f.kind.as_str() {
            "none" => {
                if let Some(r) = f.rate {
                    return Err(SceneError::Inconsistent {
                        key: "flow.rate".into(),
                        message: format!("= {r} given for kind = \"none\""),
                    });
                }
                BackgroundFlow::None
            }
            "shear" => {
                if f.axis.is_some() {
                    return Err(SceneError::Inconsistent {
                        key: "flow.axis".into(),
                        message: "shear is fixed as u = (rate y, 0, 0); axis applies to extensional flows".into(),
                    });
                }
                BackgroundFlow::Shear {
                    rate: rate("shear")?,
                }
            }
            "planar-extension" => BackgroundFlow::PlanarExtension {
                rate: rate("planar-extension")?,
                axis: faxis,
            },
            "axisymmetric-extension" => BackgroundFlow::AxisymmetricExtension {
                rate: rate("axisymmetric-extension")?,
                axis: faxis,
            },
            other => {
                return Err(out_of_range(
                    "flow.kind",
                    format!("\"{other}\""),
                    "\"shear\" | \"planar-extension\" | \"axisymmetric-extension\" | \"none\"",
                ))
            }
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
            scheme: match t.scheme.as_deref() {
                None => d.scheme,
                Some("explicit") => Scheme::Explicit,
                Some("linearly-implicit") => Scheme::LinearlyImplicit,
                Some(other) => {
                    return Err(out_of_range(
                        "time.scheme",
                        format!("\"{other}\""),
                        "\"explicit\" | \"linearly-implicit\"",
                    ))
                }
            },
            jacobian_every: d.jacobian_every,
        };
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
            notes,
        })
    }
}
