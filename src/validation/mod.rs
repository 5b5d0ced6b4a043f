//! Validation against independent published or analytic results (issue 5): each case runs
//! scenes through [`crate::scene::simulate`] (no I/O) and returns rows of
//! `(case, parameter, quantity, ours, reference, source)`, printed side by side by the
//! `rbcflow validation` command (README, "Validation"). I/O (printing, JSON/CSV files) is
//! done by the command line only; [`format_table`] and [`to_csv`] build the text.
//!
//! Units are those of DESIGN.md: lengths in `R`, times in `t* = eta R / mu_s`, so a shear
//! rate `rate` is the capillary number `Ca = eta gamma R / G_s` of a capsule of shear modulus
//! `G_s = mu_s` (`shear_modulus = 1`). For a vesicle of bending modulus `K = k_b/(R^2 mu_s)`,
//! `Ca_v = eta gamma R^3 / k_b = rate / K`.
//!
//! # References
//!
//! Analytic: the small-deformation theory of Barthes-Biesel & Rallison 1981 (`D = (25/12)
//! Ca` in shear, `(25/6) Ca` in planar extension, inclination `pi/4` as `Ca -> 0`) and
//! Jeffery 1922. Published numerical and experimental values, all digitised from figures
//! by third parties, are in [`published`] with their sources: the capsule's steady `D` at
//! `Ca = 0.15, 0.3, 0.6` (Ramanujan & Pozrikidis 1998; Doddi & Bagchi 2008) and the
//! vesicle's tank-treading inclination against `v` (Kraus et al. 1996; "Zhao 2009";
//! Kantsler & Steinberg 2005).
//!
//! Not found, so not compared: published capsule inclination angles at finite Ca (Lac et
//! al. 2004, Walter et al. 2010 were not readable here), the coefficient of the `O(Ca)`
//! correction to the capsule inclination, capsule data in planar extension beyond the
//! small-deformation theory, and the coefficients of the small-excess-area vesicle theories
//! (Misbah 2006; Vlahovska & Gracia 2007), which are not quoted from memory.

pub mod published;

use serde::Serialize;
use std::f64::consts::PI;
use thiserror::Error;

use crate::observe::{classify, flow_rate, Classification, Observables};
use crate::scene::{Scene, SceneError, Simulated};
use crate::sim::StepStats;

/// Why a validation case could not run.
#[derive(Debug, Error)]
pub enum ValidationError {
    #[error("validation case {name:?} is unknown (allowed {allowed})")]
    UnknownCase { name: String, allowed: String },
    #[error("validation setting {name} = {value} is out of range (allowed {allowed})")]
    OutOfRange {
        name: &'static str,
        value: String,
        allowed: &'static str,
    },
    #[error("validation case {case}: {source}")]
    Scene {
        case: &'static str,
        #[source]
        source: SceneError,
    },
}

/// One compared number.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    pub case: String,
    /// The varied parameter, e.g. `Ca = 0.05`.
    pub parameter: String,
    /// The compared quantity, e.g. `D` or `theta/pi`.
    pub quantity: String,
    pub ours: f64,
    /// `None` when no trustworthy reference value exists (the source says why).
    pub reference: Option<f64>,
    /// Paper and equation/table/figure, or "derived" with the derivation in the docs.
    pub source: String,
    /// Conditions of our number (time, extrapolation, steadiness).
    pub note: String,
}

impl Row {
    /// `(ours - reference) / |reference|`; `None` without a reference, for a zero one, or
    /// when ours is not a number (not measured).
    pub fn relative_difference(&self) -> Option<f64> {
        match self.reference {
            Some(r) if r != 0.0 && self.ours.is_finite() => Some((self.ours - r) / r.abs()),
            _ => None,
        }
    }
}

/// Cost of one simulation of a case.
#[derive(Clone, Debug, Serialize)]
pub struct RunCost {
    pub label: String,
    pub wall_s: f64,
    pub steps: StepStats,
}

impl RunCost {
    fn of(label: String, sim: &Simulated) -> Self {
        Self {
            label,
            wall_s: sim.wall_s,
            steps: sim.steps,
        }
    }
}

/// Result of one case.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    pub case: String,
    pub level: usize,
    pub rows: Vec<Row>,
    pub runs: Vec<RunCost>,
}

impl CaseResult {
    fn new(case: CaseName, s: &Settings, rows: Vec<Row>, runs: Vec<RunCost>) -> Self {
        Self {
            case: case.as_str().into(),
            level: s.level,
            rows,
            runs,
        }
    }
}

/// The cases of `rbcflow validation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CaseName {
    /// (a) neo-Hookean capsule in simple shear: `D` and inclination versus `Ca`.
    CapsuleShear,
    /// (b) the same capsule in planar extension at small `Ca`.
    CapsuleExtension,
    /// (c) quasi-spherical vesicle tank-treading in shear.
    VesicleShear,
    /// (d) Jeffery orbit of a nearly rigid oblate spheroid.
    Jeffery,
}

impl CaseName {
    pub const ALL: [CaseName; 4] = [
        CaseName::CapsuleShear,
        CaseName::CapsuleExtension,
        CaseName::VesicleShear,
        CaseName::Jeffery,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            CaseName::CapsuleShear => "capsule-shear",
            CaseName::CapsuleExtension => "capsule-extension",
            CaseName::VesicleShear => "vesicle-shear",
            CaseName::Jeffery => "jeffery",
        }
    }

    /// Parses a case name, or `all`.
    pub fn parse_list(name: &str) -> Result<Vec<CaseName>, ValidationError> {
        if name == "all" {
            return Ok(Self::ALL.to_vec());
        }
        Self::ALL
            .iter()
            .copied()
            .find(|c| c.as_str() == name)
            .map(|c| vec![c])
            .ok_or_else(|| ValidationError::UnknownCase {
                name: name.to_string(),
                allowed: format!(
                    "all | {}",
                    Self::ALL
                        .iter()
                        .map(|c| c.as_str())
                        .collect::<Vec<_>>()
                        .join(" | ")
                ),
            })
    }
}

/// Settings of the Jeffery case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JefferySettings {
    /// Spheroid `r` in `X^2 + Y^2 + r^2 Z^2 = 1` (oblate for `r > 1`), axis along `y`.
    pub aspect: f64,
    /// `G_s / mu_s` of the (neo-Hookean) membrane. The default, 1e-6, makes membrane
    /// forces negligible; the body is then nearly rigid through the viscosity ratio.
    pub shear_modulus: f64,
    /// Viscosity ratio; with `lambda = 1e3` the straining of the body is damped as
    /// `1/lambda` (tests/physics/dynamics.rs, `nearly_rigid_oblate_spheroid_rotates_as_jeffery`).
    pub viscosity_ratio: f64,
    /// Shear rate (1/t*).
    pub rate: f64,
    /// Run length in Jeffery periods `2 pi (r + 1/r)/rate`; above 1 the period is measured.
    pub periods: f64,
    /// Sampling interval as a fraction of the period.
    pub sample_fraction: f64,
}

impl Default for JefferySettings {
    fn default() -> Self {
        Self {
            aspect: 2.0,
            shear_modulus: 1e-6,
            viscosity_ratio: 1e3,
            rate: 1.0,
            periods: 1.1,
            sample_fraction: 0.01,
        }
    }
}

/// Settings of all cases. [`Settings::default`] runs each case in minutes at level 2 on
/// one core.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// Subdivision level of every shape (1..=6).
    pub level: usize,
    /// Capillary numbers of the capsule in shear.
    pub capsule_ca: Vec<f64>,
    /// End time (t*) of each capsule-in-shear run (relaxation time about 4.5 t*).
    pub capsule_end: f64,
    /// Capillary numbers of the capsule in planar extension.
    pub extension_ca: Vec<f64>,
    /// End time (t*) of each extension run (sampled at end/4, end/2, 3 end/4, end).
    pub extension_end: f64,
    /// Prolate spheroid aspect of the vesicle (`r < 1`; 0.6 gives v = 0.939 at level 2).
    pub vesicle_aspects: Vec<f64>,
    /// `Ca_v = eta gamma R^3 / k_b` of the vesicle.
    pub vesicle_ca: f64,
    /// Vesicle run length in units of strain (`rate t`).
    pub vesicle_strain: f64,
    pub jeffery: JefferySettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            level: 2,
            capsule_ca: vec![0.05, 0.15, 0.3, 0.6],
            capsule_end: 30.0,
            extension_ca: vec![0.025],
            extension_end: 20.0,
            vesicle_aspects: vec![0.6, 0.5],
            vesicle_ca: 10.0,
            vesicle_strain: 10.0,
            jeffery: JefferySettings::default(),
        }
    }
}

impl Settings {
    /// Range checks, naming the setting.
    pub fn validate(&self) -> Result<(), ValidationError> {
        let bad = |name: &'static str, v: f64, allowed: &'static str| {
            Err(ValidationError::OutOfRange {
                name,
                value: v.to_string(),
                allowed,
            })
        };
        if !(1..=crate::shapes::MAX_LEVEL).contains(&self.level) {
            return bad("level", self.level as f64, "1..=6");
        }
        for &ca in self.capsule_ca.iter().chain(&self.extension_ca) {
            if !(ca.is_finite() && ca > 0.0 && ca <= 10.0) {
                return bad("ca", ca, "0 < Ca <= 10");
            }
        }
        let j = &self.jeffery;
        if !(j.aspect > 1.0 && j.aspect <= 10.0) {
            return bad("jeffery.aspect", j.aspect, "1 < r <= 10 (oblate)");
        }
        if !(j.periods > 0.0 && j.periods <= 20.0) {
            return bad("jeffery.periods", j.periods, "0 < periods <= 20");
        }
        if !(j.sample_fraction > 0.0 && j.sample_fraction <= 0.25) {
            return bad(
                "jeffery.sample_fraction",
                j.sample_fraction,
                "0 < value <= 0.25",
            );
        }
        for &r in &self.vesicle_aspects {
            if !(r > 0.1 && r < 1.0) {
                return bad("vesicle_aspect", r, "0.1 < r < 1 (prolate)");
            }
        }
        if !(self.vesicle_ca > 0.0 && self.vesicle_ca <= 1e3) {
            return bad("vesicle_ca", self.vesicle_ca, "0 < Ca_v <= 1000");
        }
        Ok(())
    }
}

/// Small-deformation theory of an initially spherical capsule in simple shear
/// (Barthes-Biesel & Rallison 1981, J. Fluid Mech. 113, 251, first order in Ca; for the
/// Skalak law `D = (5/4)(3C + 2)/(2C + 1) Ca`, DESIGN.md; `C = 1` gives the neo-Hookean
/// value): `D = (25/12) Ca` with `Ca = eta gamma a / G_s`, independent of `lambda`.
/// Papers using `E_s = 3 G_s` (e.g. Ramanujan & Pozrikidis 1998) quote a Ca three times
/// smaller for the same flow.
pub const NEO_HOOKEAN_SHEAR_SLOPE: f64 = 25.0 / 12.0;

/// Largest capillary number at which the capsule is compared with the small-deformation
/// theory (first order in Ca; at 0.1 our level-2 D is 3.9 % below it, docs/design.md).
pub const SMALL_DEFORMATION_CA: f64 = 0.1;

/// Inclination of the long axis to the flow direction as `Ca -> 0`, over pi: the direction of
/// largest extension of simple shear (leading order of Barthes-Biesel & Rallison 1981).
pub const SMALL_CA_INCLINATION_OVER_PI: f64 = 0.25;

/// Planar extension `u = Ca (x, -y, 0)`. Derivation: at first order in Ca the deformation
/// of an initially spherical capsule is linear in the rate-of-strain tensor `E` and
/// independent of the vorticity (a rotation of the O(Ca) shape by the vorticity enters at
/// O(Ca^2)), `D = (25/12) Ca_E / (1/2)` where `Ca_E` is the principal strain rate in units
/// of `G_s/(eta a)`: the shear of rate `gamma` has principal strain rate `gamma/2` and gives
/// `D = (25/12) gamma`, so a principal strain rate `Ca` gives `D = (25/12)(2 Ca) =
/// (25/6) Ca`, with the long axis along the stretching direction.
pub const NEO_HOOKEAN_EXTENSION_SLOPE: f64 = 25.0 / 6.0;

/// Jeffery (1922) for a spheroid `X^2 + Y^2 + r^2 Z^2 = 1` with its symmetry axis in the
/// shear plane, the angle `theta` of the axis from the gradient direction: `r tan(theta) =
/// tan(rate t/(r + 1/r))` (the paper's equation for the Jeffery orbit), unwrapped.
pub fn jeffery_theta(r: f64, rate: f64, t: f64) -> f64 {
    let s = rate * t / (r + 1.0 / r);
    // atan(tan(s)/r) on the branch continuous in s.
    let k = (s / PI + 0.5).floor();
    (((s - k * PI).tan()) / r).atan() + k * PI
}

/// Jeffery's period of a full turn (`theta` advancing by `2 pi`).
pub fn jeffery_period(r: f64, rate: f64) -> f64 {
    2.0 * PI * (r + 1.0 / r) / rate
}

/// Period of a rotation from samples `(t, theta/pi)`: the times at which `theta/pi` passes
/// the multiples of 1/2 (linear interpolation), then the mean time between passages through
/// levels that differ by exactly 1 (half a turn, same phase of the orbit), doubled. `None`
/// with fewer than two such passages.
pub fn observed_period(t: &[f64], theta_over_pi: &[f64]) -> Option<f64> {
    let mut passages: Vec<(i64, f64)> = Vec::new();
    for k in 1..t.len().min(theta_over_pi.len()) {
        let (a, b) = (2.0 * theta_over_pi[k - 1], 2.0 * theta_over_pi[k]);
        let (fa, fb) = (a.floor(), b.floor());
        if fa != fb {
            let level = fa.max(fb);
            let s = (level - a) / (b - a);
            passages.push((level as i64, t[k - 1] + s * (t[k] - t[k - 1])));
        }
    }
    let mut halves = Vec::new();
    for (i, &(level, time)) in passages.iter().enumerate() {
        if let Some(&(_, later)) = passages[i + 1..].iter().find(|(l, _)| *l == level + 2) {
            halves.push(later - time);
        }
    }
    if halves.is_empty() {
        None
    } else {
        Some(2.0 * halves.iter().sum::<f64>() / halves.len() as f64)
    }
}

/// Aitken's delta-squared extrapolation of three equally spaced samples of a quantity
/// approaching its limit exponentially; `None` when the differences do not shrink.
pub fn aitken(d1: f64, d2: f64, d3: f64) -> Option<f64> {
    let (a, b) = (d2 - d1, d3 - d2);
    let den = b - a;
    if den == 0.0 || !den.is_finite() || a * b <= 0.0 || b.abs() >= a.abs() {
        None
    } else {
        Some(d3 - b * b / den)
    }
}

/// Excess area `Delta = A/R0^2 - 4 pi` of a shape of reduced volume `v` (`R0` the radius of
/// the sphere of equal volume): `Delta = 4 pi (v^(-2/3) - 1)`.
pub fn excess_area(v: f64) -> f64 {
    4.0 * PI * (v.powf(-2.0 / 3.0) - 1.0)
}

fn simulate(
    case: CaseName,
    text: &str,
    progress: &mut dyn FnMut(&str),
) -> Result<(Simulated, Classification), ValidationError> {
    let wrap = |source| ValidationError::Scene {
        case: case.as_str(),
        source,
    };
    let scene = Scene::from_toml(text)
        .and_then(|s| s.resolve())
        .map_err(wrap)?;
    let end = scene.end;
    let sim = crate::scene::simulate(&scene, &mut |o: &Observables| {
        progress(&format!(
            "{}: t* = {:.4} / {end}  D = {:.5}  theta/pi = {:.5}  inclination/pi = {:.5}",
            case.as_str(),
            o.t,
            o.taylor,
            o.theta_over_pi,
            o.inclination_over_pi
        ))
    })
    .map_err(wrap)?;
    let ts: Vec<f64> = sim.samples.iter().map(|o| o.t).collect();
    let th: Vec<f64> = sim.samples.iter().map(|o| o.theta_over_pi).collect();
    let c = classify(&ts, &th, flow_rate(&scene.flow));
    Ok((sim, c))
}

/// Scene text of the initially spherical neo-Hookean capsule (lambda = 1, no bending, no
/// area modulus) in `flow` at rate `ca` until `end`, sampled `every` t* (ends with its
/// `[output]` table, so further output keys may be appended).
pub fn capsule_scene(level: usize, flow: &str, ca: f64, end: f64, every: f64) -> String {
    // The extensional flow stretches along x (the shear has no axis key).
    let axis = if flow == "shear" { "" } else { "axis = \"x\"" };
    format!(
        r#"
[shape]
kind = "sphere"
level = {level}
[model]
kind = "capsule"
law = "neo-hookean"
shear_modulus = 1.0
bending = 0.0
area_modulus = 0.0
[flow]
kind = "{flow}"
rate = {ca}
viscosity_ratio = 1.0
{axis}
[time]
end = {end}
max_step = 0.25
[output]
every = {every}
"#
    )
}

fn row(case: CaseName, parameter: String, quantity: &str, ours: f64) -> Row {
    Row {
        case: case.as_str().to_string(),
        parameter,
        quantity: quantity.to_string(),
        ours,
        reference: None,
        source: String::new(),
        note: String::new(),
    }
}

impl Row {
    fn against(mut self, reference: Option<f64>, source: &str) -> Self {
        self.reference = reference;
        self.source = source.to_string();
        self
    }

    fn note(mut self, note: String) -> Self {
        self.note = note;
        self
    }
}

fn capsule_shear(
    s: &Settings,
    progress: &mut dyn FnMut(&str),
) -> Result<CaseResult, ValidationError> {
    let case = CaseName::CapsuleShear;
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for &ca in &s.capsule_ca {
        let (sim, c) = simulate(
            case,
            &capsule_scene(s.level, "shear", ca, s.capsule_end, 1.0),
            progress,
        )?;
        let n = sim.samples.len();
        let last = sim.samples[n - 1];
        // Steadiness of D over the last 5 t*.
        let back = sim
            .samples
            .iter()
            .rev()
            .find(|o| o.t <= last.t - 5.0 + 1e-9)
            .unwrap_or(&sim.samples[0]);
        let note = format!(
            "t* = {:.0}; D changed by {:+.1e} over the last 5 t*; {:?}, theta drift {:.1e} rad/strain; dA/A = {:+.3}",
            last.t,
            last.taylor - back.taylor,
            c.regime,
            c.drift_per_strain,
            last.area_drift
        );
        let p = format!("Ca = {ca}");
        // The small-deformation theory is first order in Ca: beyond SMALL_DEFORMATION_CA
        // the rows are printed without a reference rather than against a theory out of range.
        let small = ca <= SMALL_DEFORMATION_CA;
        let out_of_range = format!(
            "Barthes-Biesel & Rallison 1981 is O(Ca): not compared above Ca = {SMALL_DEFORMATION_CA}"
        );
        rows.push(
            row(case, p.clone(), "D", last.taylor)
                .against(
                    small.then_some(NEO_HOOKEAN_SHEAR_SLOPE * ca),
                    if small {
                        "Barthes-Biesel & Rallison 1981, O(Ca): D = (25/12) Ca"
                    } else {
                        &out_of_range
                    },
                )
                .note(note.clone()),
        );
        rows.push(
            row(case, p.clone(), "inclination/pi", last.inclination_over_pi)
                .against(
                    small.then_some(SMALL_CA_INCLINATION_OVER_PI),
                    if small {
                        "Barthes-Biesel & Rallison 1981, leading order (Ca -> 0): 1/4"
                    } else {
                        &out_of_range
                    },
                )
                .note(note),
        );
        if let Some(d) = published::entry(&published::CAPSULE_SHEAR_RP98, ca) {
            rows.push(
                row(case, p.clone(), "D (boundary integral)", last.taylor)
                    .against(Some(d), published::RP98_SOURCE),
            );
        }
        if let Some(d) = published::entry(&published::CAPSULE_SHEAR_DODDI_BAGCHI, ca) {
            rows.push(
                row(case, p, "D (immersed boundary)", last.taylor)
                    .against(Some(d), published::DODDI_BAGCHI_SOURCE),
            );
        }
        runs.push(RunCost::of(format!("Ca = {ca}"), &sim));
    }
    Ok(CaseResult::new(case, s, rows, runs))
}

fn capsule_extension(
    s: &Settings,
    progress: &mut dyn FnMut(&str),
) -> Result<CaseResult, ValidationError> {
    let case = CaseName::CapsuleExtension;
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for &ca in &s.extension_ca {
        let end = s.extension_end;
        let (sim, _) = simulate(
            case,
            &capsule_scene(s.level, "planar-extension", ca, end, end / 4.0),
            progress,
        )?;
        let d: Vec<f64> = sim.samples.iter().map(|o| o.taylor).collect();
        let n = d.len();
        let last = sim.samples[n - 1];
        let theory = NEO_HOOKEAN_EXTENSION_SLOPE * ca;
        let source = "derived from Barthes-Biesel & Rallison 1981: D = (25/6) Ca (module docs)";
        let p = format!("Ca = {ca}");
        let ext = if n >= 3 {
            aitken(d[n - 3], d[n - 2], d[n - 1])
        } else {
            None
        };
        if let Some(x) = ext {
            rows.push(
                row(case, p.clone(), "D (extrapolated)", x)
                    .against(Some(theory), source)
                    .note(format!(
                        "Aitken from D({:.0}, {:.0}, {:.0}) = {:.5}, {:.5}, {:.5}",
                        sim.samples[n - 3].t,
                        sim.samples[n - 2].t,
                        last.t,
                        d[n - 3],
                        d[n - 2],
                        d[n - 1]
                    )),
            );
        }
        rows.push(
            row(case, p.clone(), "D", last.taylor)
                .against(Some(theory), source)
                .note(format!("t* = {:.0}, not extrapolated", last.t)),
        );
        rows.push(
            row(case, p, "ymax/xmax", last.ymax / last.xmax)
                .against(None, "symmetry: long axis along x, short along y (< 1)")
                .note(format!(
                    "xmax {:.4}, zmax {:.4}, ymax {:.4}",
                    last.xmax, last.zmax, last.ymax
                )),
        );
        runs.push(RunCost::of(format!("Ca = {ca}"), &sim));
    }
    Ok(CaseResult::new(case, s, rows, runs))
}

fn vesicle_shear(
    s: &Settings,
    progress: &mut dyn FnMut(&str),
) -> Result<CaseResult, ValidationError> {
    let case = CaseName::VesicleShear;
    // K = 1 and rate = Ca_v: only Ca_v = rate/K matters; the run length is in strain units.
    let rate = s.vesicle_ca;
    let end = s.vesicle_strain / rate;
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for &aspect in &s.vesicle_aspects {
        let (r, cost) = vesicle_run(s, aspect, end, progress)?;
        rows.extend(r);
        runs.push(cost);
    }
    Ok(CaseResult::new(case, s, rows, runs))
}

/// One vesicle run from the prolate spheroid of aspect `aspect`: its rows and cost.
fn vesicle_run(
    s: &Settings,
    aspect: f64,
    end: f64,
    progress: &mut dyn FnMut(&str),
) -> Result<(Vec<Row>, RunCost), ValidationError> {
    let case = CaseName::VesicleShear;
    let rate = s.vesicle_ca;
    let text = format!(
        r#"
[shape]
kind = "spheroid"
aspect = {aspect}
axis = "x"
level = {level}
[model]
kind = "vesicle"
bending = 1.0
[flow]
kind = "shear"
rate = {rate}
viscosity_ratio = 1.0
[time]
end = {end}
tolerance = 3e-4
cfl = 1.0
[output]
every = {every}
"#,
        aspect = aspect,
        level = s.level,
        every = end / 60.0,
    );
    let (sim, c) = simulate(case, &text, progress)?;
    let first = sim.samples[0];
    let last = sim.samples[sim.samples.len() - 1];
    let v = first.reduced_volume;
    let p = format!(
        "v = {v:.3}, Delta = {:.3}, Ca_v = {}",
        excess_area(v),
        s.vesicle_ca
    );
    let note = format!(
        "strain {:.0}; {:?}, theta drift {:.1e} rad/strain, half-range {:.1e} pi; dV/V = {:+.1e}, dA/A = {:+.1e}",
        s.vesicle_strain,
        c.regime,
        c.drift_per_strain,
        c.amplitude_over_pi,
        last.volume_drift,
        last.area_drift
    );
    let incl = last.inclination_over_pi;
    let mut rows: Vec<Row> = [
        (&published::VESICLE_KRAUS1996[..], "Kraus et al. 1996 (simulation), digitised, interpolated in v; cselab/corpuscles"),
        (&published::VESICLE_ZHAO2009[..], "Zhao 2009 sim. lambda = 1, digitised, interpolated in v; cselab/corpuscles"),
        (&published::VESICLE_KANTSLER2005[..], "Kantsler & Steinberg 2005 (experiment), digitised, interpolated in v; cselab/corpuscles"),
    ]
    .iter()
    .map(|(table, source)| {
        let reference = published::lookup(table, v);
        let source = if reference.is_some() {
            source.to_string()
        } else {
            format!("{source}: v outside the table, not compared")
        };
        row(case, p.clone(), "inclination/pi", incl)
            .against(reference, &source)
            .note(note.clone())
    })
    .collect();
    rows.push(row(case, p, "D", last.taylor).against(None, "no reference"));
    Ok((
        rows,
        RunCost::of(format!("r = {aspect}, Ca_v = {}", s.vesicle_ca), &sim),
    ))
}

/// Largest `|theta - theta_Jeffery|` (radians) over the samples.
pub fn jeffery_deviation(samples: &[Observables], r: f64, rate: f64) -> f64 {
    samples
        .iter()
        .map(|o| (PI * o.theta_over_pi - jeffery_theta(r, rate, o.t)).abs())
        .fold(0.0, f64::max)
}

fn jeffery(s: &Settings, progress: &mut dyn FnMut(&str)) -> Result<CaseResult, ValidationError> {
    let case = CaseName::Jeffery;
    let j = &s.jeffery;
    let period = jeffery_period(j.aspect, j.rate);
    let end = j.periods * period;
    let text = format!(
        r#"
[shape]
kind = "spheroid"
aspect = {aspect}
axis = "y"
level = {level}
[model]
kind = "capsule"
law = "neo-hookean"
shear_modulus = {g}
bending = 0.0
area_modulus = 0.0
[flow]
kind = "shear"
rate = {rate}
viscosity_ratio = {lambda}
[time]
end = {end}
[output]
every = {every}
"#,
        aspect = j.aspect,
        level = s.level,
        g = j.shear_modulus,
        rate = j.rate,
        lambda = j.viscosity_ratio,
        every = j.sample_fraction * period,
    );
    let (sim, _) = simulate(case, &text, progress)?;
    let last = sim.samples[sim.samples.len() - 1];
    let p = format!(
        "r = {}, lambda = {}, G_s = {:e}",
        j.aspect, j.viscosity_ratio, j.shear_modulus
    );
    let source = "Jeffery 1922: r tan(theta) = tan(rate t/(r + 1/r))";
    let mut rows = vec![
        row(case, p.clone(), "theta/pi at end", last.theta_over_pi)
            .against(Some(jeffery_theta(j.aspect, j.rate, last.t) / PI), source)
            .note(format!(
                "t* = {:.3} ({:.2} periods)",
                last.t,
                last.t / period
            )),
        row(
            case,
            p.clone(),
            "max |theta - Jeffery|/pi",
            jeffery_deviation(&sim.samples, j.aspect, j.rate) / PI,
        )
        .against(
            None,
            "Jeffery 1922 (the deviation itself; 0 for a rigid body)",
        )
        .note(format!("D at end {:.2e}", last.taylor)),
    ];
    let ts: Vec<f64> = sim.samples.iter().map(|o| o.t).collect();
    let th: Vec<f64> = sim.samples.iter().map(|o| o.theta_over_pi).collect();
    match observed_period(&ts, &th) {
        Some(tp) => rows.push(
            row(case, p, "period", tp)
                .against(Some(period), "Jeffery 1922: 2 pi (r + 1/r)/rate")
                .note("from passages of theta through multiples of pi/2".into()),
        ),
        None => rows.push(
            row(case, p, "period", f64::NAN)
                .against(Some(period), "Jeffery 1922: 2 pi (r + 1/r)/rate")
                .note("run too short for two passages half a turn apart".into()),
        ),
    }
    Ok(CaseResult::new(
        case,
        s,
        rows,
        vec![RunCost::of(p_label(j), &sim)],
    ))
}

fn p_label(j: &JefferySettings) -> String {
    format!("r = {}, {} periods", j.aspect, j.periods)
}

/// Runs one case; `progress` receives a line per sample.
pub fn run_case(
    name: CaseName,
    settings: &Settings,
    progress: &mut dyn FnMut(&str),
) -> Result<CaseResult, ValidationError> {
    settings.validate()?;
    match name {
        CaseName::CapsuleShear => capsule_shear(settings, progress),
        CaseName::CapsuleExtension => capsule_extension(settings, progress),
        CaseName::VesicleShear => vesicle_shear(settings, progress),
        CaseName::Jeffery => jeffery(settings, progress),
    }
}

/// Column headers of the table and of the CSV.
pub const TABLE_COLUMNS: [&str; 8] = [
    "case",
    "parameter",
    "quantity",
    "ours",
    "reference",
    "rel_diff",
    "source",
    "note",
];

fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "n/a".into()
    } else {
        format!("{v:.5}")
    }
}

fn fmt_rel(r: &Row) -> String {
    r.relative_difference()
        .map(|d| format!("{:+.2} %", 100.0 * d))
        .unwrap_or_else(|| "-".into())
}

/// The side-by-side table (fixed-width columns, one row per compared number), followed by
/// one cost line per run.
pub fn format_table(results: &[CaseResult]) -> String {
    let rows: Vec<&Row> = results.iter().flat_map(|c| &c.rows).collect();
    let cells: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            [
                r.case.clone(),
                r.parameter.clone(),
                r.quantity.clone(),
                fmt_num(r.ours),
                r.reference.map(fmt_num).unwrap_or_else(|| "-".into()),
                fmt_rel(r),
                r.source.clone(),
            ]
        })
        .collect();
    let mut width = [0usize; 7];
    for (k, w) in width.iter_mut().enumerate() {
        *w = TABLE_COLUMNS[k].len();
        for c in &cells {
            *w = (*w).max(c[k].chars().count());
        }
    }
    let line = |c: &[String]| -> String {
        c.iter()
            .enumerate()
            .map(|(k, s)| format!("{s:<w$}", w = width[k]))
            .collect::<Vec<_>>()
            .join(" | ")
            .trim_end()
            .to_string()
    };
    let header: Vec<String> = TABLE_COLUMNS[..7].iter().map(|s| s.to_string()).collect();
    let mut out = line(&header) + "\n";
    out += &width
        .iter()
        .map(|&w| "-".repeat(w))
        .collect::<Vec<_>>()
        .join("-+-");
    out += "\n";
    for c in &cells {
        out += &line(c);
        out += "\n";
    }
    out += "\nnotes:\n";
    for r in &rows {
        if !r.note.is_empty() {
            out += &format!("  {} {} {}: {}\n", r.case, r.parameter, r.quantity, r.note);
        }
    }
    out += "\ncost:\n";
    for c in results {
        for run in &c.runs {
            out += &format!(
                "  {} level {} {}: {:.1} s wall, {} steps (+{} rejected), {} evaluations\n",
                c.case,
                c.level,
                run.label,
                run.wall_s,
                run.steps.accepted,
                run.steps.rejected,
                run.steps.evaluations
            );
        }
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The rows as CSV with the header [`TABLE_COLUMNS`]; missing values are empty.
pub fn to_csv(results: &[CaseResult]) -> String {
    let mut out = TABLE_COLUMNS.join(",") + "\n";
    for r in results.iter().flat_map(|c| &c.rows) {
        let fields = [
            csv_field(&r.case),
            csv_field(&r.parameter),
            csv_field(&r.quantity),
            format!("{:.10e}", r.ours),
            r.reference.map(|v| format!("{v:.10e}")).unwrap_or_default(),
            r.relative_difference()
                .map(|v| format!("{v:.6e}"))
                .unwrap_or_default(),
            csv_field(&r.source),
            csv_field(&r.note),
        ];
        out += &fields.join(",");
        out += "\n";
    }
    out
}
