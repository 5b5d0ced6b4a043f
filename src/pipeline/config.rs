//! `pipeline.toml`: the paper's constants, the fidelity profiles and the studies, as data.
//!
//! Everything is parsed by serde with `deny_unknown_fields` and then checked as a whole
//! ([`Pipeline::load`]): study and profile names, the cases a profile selects, the
//! override paths (by resolving every case of every profile), the check expressions (their
//! references must name a case of the study and a known quantity) and the figures. Any
//! problem is a [`ConfigError`] naming the file, the key and what is allowed; the command
//! line exits with 2 on it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::expr::Expr;
use super::measure::all_quantities;
use super::tradeoff::TRADEOFF;
use super::units::{Constants, Point};

/// A `pipeline.toml` that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}: {message}")]
pub struct ConfigError {
    pub file: String,
    pub key: String,
    pub message: String,
}

/// `[pipeline]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineSection {
    /// The studies, in the order `rbcflow run` runs them.
    pub studies: Vec<String>,
    /// The profile of `rbcflow run` without `--profile`.
    pub default_profile: String,
}

/// `[profiles.NAME]`: a fidelity level, as overrides of every study's scenes.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub description: String,
    /// The studies run at this profile (default: all of `[pipeline] studies`).
    pub studies: Option<Vec<String>>,
    /// A named set of `[numerics]` rules (`[quadratures.NAME]`), merged into `set` when
    /// the file is read ([`Pipeline::parse`]).
    pub quadrature: Option<String>,
    /// Overrides of every scene (`"shape.level" = 2`).
    #[serde(default)]
    pub set: toml::Table,
    /// Per-study overrides and case selections.
    #[serde(default)]
    pub study: BTreeMap<String, ProfileStudy>,
}

/// `[profiles.NAME.study.STUDY]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileStudy {
    /// Overrides of this study's scenes, after the profile's.
    #[serde(default)]
    pub set: toml::Table,
    /// The cases run at this profile (default: all).
    pub cases: Option<Vec<String>>,
}

/// `[studies.NAME]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    pub title: String,
    /// Section of the paper.
    pub section: String,
    /// The flow point, as the paper gives it.
    pub point: Point,
    /// The scene template (the `rbcflow scene` format; flow rate, viscosity ratio and
    /// friction come from the point).
    pub scene: toml::Table,
    pub cases: Vec<CaseSpec>,
    #[serde(default)]
    pub figures: Vec<FigureSpec>,
    #[serde(default)]
    pub checks: Vec<CheckSpec>,
    #[serde(default)]
    pub fits: Vec<FitSpec>,
    /// What the study finds, by profile (`[studies.S.conclusions]`, `paper = "..."`):
    /// the answer to the question the study was run for, with the measured numbers, written
    /// after the runs (like a check's reason); into the report under the study's heading.
    #[serde(default)]
    pub conclusions: BTreeMap<String, String>,
}

/// `[[studies.NAME.fits]]`: a power law `y = a x^b` of two quantities across the cases
/// matching `cases` ([`super::fits`]); checks refer to `NAME.exponent` etc.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// An identifier, not a case name.
    pub name: String,
    /// A case name prefix followed by `*`, or a case name.
    pub cases: String,
    pub x: String,
    pub y: String,
}

/// `[[studies.NAME.cases]]`: one run, or a family of runs with `vary`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// An identifier (letters, digits, `_`): checks refer to `name.quantity`.
    pub name: String,
    /// Legend label (default: the name).
    pub label: Option<String>,
    /// Overrides of the template: scene paths, or `point.*` keys of the study point.
    #[serde(default)]
    pub set: toml::Table,
    /// Scene paths removed from the template.
    #[serde(default)]
    pub unset: Vec<String>,
    /// One case per value of a key, named `NAME_SUFFIX`.
    pub vary: Option<Vary>,
    /// Another case of the study that this one is compared with by a time shift (the
    /// quantities `time_shift_d`, `time_shift_theta`, `shift_misfit_d`; not with `vary`).
    pub partner: Option<String>,
}

/// `vary = { key = "model.friction", values = [1, 10], names = ["cf1", "cf10"] }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    pub key: String,
    pub values: Vec<toml::Value>,
    /// Suffixes of the case names, one per value.
    pub names: Vec<String>,
}

/// Whether the paper's statement is expected to come out of our solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Expectation {
    Holds,
    Differs,
}

impl Expectation {
    /// `"holds"` or `"differs"`, as written in `pipeline.toml`.
    pub fn word(self) -> &'static str {
        match self {
            Expectation::Holds => "holds",
            Expectation::Differs => "differs",
        }
    }
}

/// `[[studies.NAME.checks]]`: one conclusion of the paper.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSpec {
    pub id: String,
    /// The paper's statement, quoted or closely paraphrased.
    pub statement: String,
    /// Its line in `paper.tex`.
    pub line: u32,
    /// A boolean expression over `case.quantity` ([`Expr`]).
    pub expr: String,
    /// Bound to `tol` in the expression.
    pub tolerance: Option<f64>,
    pub expectation: Expectation,
    /// Required for `differs`: the measured numbers and why.
    pub reason: Option<String>,
    /// The profiles at which the check is meaningful (measured, not assumed).
    pub profiles: Vec<String>,
    /// The expectation measured at one profile where it is not the check's own
    /// (`[studies.S.checks.at.PROFILE]`, after the check's `[[studies.S.checks]]`): a
    /// conclusion can come out at the paper's resolution and not at the quick one, or the
    /// other way round. Each profile named here must be one of `profiles`.
    #[serde(default)]
    pub at: BTreeMap<String, ProfileExpectation>,
}

/// `[studies.S.checks.at.PROFILE]`: a check's expectation at one profile.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileExpectation {
    pub expectation: Expectation,
    /// Required for `differs`: the measured numbers and why, at this profile.
    pub reason: Option<String>,
}

impl CheckSpec {
    /// The expectation at `profile` and its reason: the profile's own
    /// (`at.PROFILE`) where there is one, else the check's.
    pub fn expectation_at(&self, profile: &str) -> (Expectation, Option<&str>) {
        match self.at.get(profile) {
            Some(e) => (e.expectation, e.reason.as_deref()),
            None => (self.expectation, self.reason.as_deref()),
        }
    }
}

/// `[[studies.NAME.figures]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    /// File stem in the figures folder: `fig09`, `friction-regime`.
    pub id: String,
    pub title: String,
    /// What the figure shows and how (caption; into the report).
    pub caption: String,
    /// Panels per row (default: all in one row).
    pub cols: Option<usize>,
    /// Pixels of one panel cell, `[width, height]` (default 480 x 360).
    pub panel_size: Option<[u32; 2]>,
    pub panels: Vec<PanelSpec>,
    /// Draw the legend of the panels in a cell of its own after the last panel (each label
    /// once), instead of inside the panels, where every corner may hold data. The panels'
    /// own legends are then off: a panel of such a figure may not set `legend = true`.
    #[serde(default)]
    pub key: bool,
}

/// What a panel plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PanelKind {
    /// A column of `timeseries.csv` against another (default `t`), one series per case.
    Timeseries,
    /// A measured quantity against another, one point per case, one series per group.
    Sweep,
    /// The section of each case's surface by the coordinate plane `plane` through the
    /// centroid at `time` (`t = 0`: the initial shape), equal axis scales.
    Section,
    /// The sliding speed along each case's section by `plane` (signed by its component
    /// along the section's tangent) against the coordinate `x`, at each of `times` (marks
    /// in the order line, dashed, points).
    SectionField,
    /// A shaded 3D view of the case's surface at `time`, coloured by the local area change
    /// of the elastic layer over `range`, with a colour bar (one case per panel).
    Surface,
    /// One coloured, labelled cell per case: rows the series, columns the model kinds
    /// (`y` = "outcome" or a quantity; [`super::matrix_figures`]).
    Matrix,
    /// The lipid bilayer velocity (lab frame) in the concavity at the snapshot of smallest
    /// D, projected on the plane perpendicular to the concavity, as arrows, with its
    /// vortices marked (one case per panel; [`super::concavity_figures`]).
    ConcavityField,
}

/// `[[studies.NAME.figures.panels]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelSpec {
    pub letter: Option<String>,
    pub title: Option<String>,
    pub kind: PanelKind,
    /// Timeseries: a column (default `t`); sweep: a quantity; section-field: the
    /// coordinate "x", "y" or "z" of the abscissa.
    pub x: Option<String>,
    /// Timeseries: a column; sweep: a quantity; unused by the other kinds.
    #[serde(default)]
    pub y: String,
    pub x_label: String,
    pub y_label: String,
    #[serde(default)]
    pub x_log: bool,
    #[serde(default)]
    pub y_log: bool,
    pub series: Vec<SeriesSpec>,
    /// Timeseries of `theta_over_pi`: also draw Jeffery's orbit with `r` fitted to each
    /// tumbling case's frequency (lines; the cases as points).
    #[serde(default)]
    pub jeffery: bool,
    #[serde(default)]
    pub ref_lines: Vec<RefLineSpec>,
    /// Draw the legend (default true; off when another panel has the same series).
    pub legend: Option<bool>,
    /// Section panels: "xy", "xz" or "yz" (abscissa first), or "yx", "zx", "zy".
    pub plane: Option<String>,
    /// Section and surface panels: the time (t*; 0 or a snapshot time of the cases).
    pub time: Option<f64>,
    /// Section and surface panels, instead of `time`: `"d_min"` or `"d_max"`, the
    /// snapshot of the second half with the smallest or largest D (its time is added to
    /// the panel's title).
    pub at: Option<String>,
    /// Section-field panels: the snapshot times drawn.
    pub times: Option<Vec<f64>>,
    /// Surface panels: the colour range `[min, max]` of the area change.
    pub range: Option<[f64; 2]>,
    /// Surface panels: the direction towards the viewer (default: 50 degrees above `x`
    /// towards `y`, the extension study's view) and the direction drawn to the right
    /// (projected normal to the view; default `z`).
    pub view: Option<[f64; 3]>,
    pub view_right: Option<[f64; 3]>,
    /// Surface panels: `"concavity"` looks along the concavity's axis at the snapshot
    /// ([`crate::observe::concavity`]), its plane basis `e1` to the right (instead of
    /// `view` and `view_right`).
    pub view_axis: Option<String>,
    /// Surface panels: the colour, `"area-change"` (default) or `"bilayer-speed"`
    /// (`|v_BL|`, lab frame, R/t*, a sequential scale over `range`).
    pub field: Option<String>,
    /// Sweep panels: reference lines `y ~ x^s` for these slopes, through the geometric
    /// centre of the panel's points (e.g. `[1.0]` on a log-log panel).
    #[serde(default)]
    pub slope_lines: Vec<f64>,
    /// Fixed axis ranges `[min, max]` (default: fitted to the data), e.g. the same for
    /// every panel of a figure of sections.
    pub x_range: Option<[f64; 2]>,
    pub y_range: Option<[f64; 2]>,
}

/// `series = [{ cases = "capsule" }, { cases = "vesicle_capsule_cf*", label = "VC" }]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSpec {
    /// A case name, or a prefix followed by `*` (sweep panels: the points of a series).
    pub cases: String,
    pub label: Option<String>,
    /// "line" (default), "dashed", "dotted", "points", "line-points", "open-points".
    pub mark: Option<String>,
    /// Timeseries: this series' column instead of the panel's `y` (e.g. a part of it).
    pub y: Option<String>,
    /// Sweep panels: `"power-law"` also draws the least-squares power law through the
    /// series' points (dashed), its exponent and 95 % interval in the legend.
    pub fit: Option<String>,
}

/// A vertical reference line: at `x`, or at the study point's derived `friction`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefLineSpec {
    pub x: Option<f64>,
    /// "friction": the point's Table 1 `C_f*`.
    pub point: Option<String>,
    pub label: String,
}

/// `[cost]`: what `rbcflow list` estimates a missing case from.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostModel {
    /// Where the figures come from (command, machine state).
    pub source: String,
    /// Seconds per implicit step by level (`"1"`, `"2"`, `"3"`) and model kind.
    pub seconds_per_step: BTreeMap<String, BTreeMap<String, f64>>,
    /// Typical strain `|rate| h` of one accepted step (the step is accuracy-bound, so the
    /// number of steps is about `|rate| end / strain_per_step`, capped below by
    /// `end / max_step`).
    pub strain_per_step: f64,
    /// `[cost.quadrature_factor.NAME]`: by level, the per-step cost of a case run with the
    /// named quadrature (`[quadratures.NAME]`, every key equal) relative to
    /// `seconds_per_step`, which is measured with the default rules.
    #[serde(default)]
    pub quadrature_factor: BTreeMap<String, BTreeMap<String, f64>>,
}

/// A parsed `pipeline.toml`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineFile {
    pub pipeline: PipelineSection,
    pub constants: Constants,
    pub cost: CostModel,
    pub profiles: BTreeMap<String, Profile>,
    /// `[quadratures.NAME]`: named sets of `[numerics]` keys (`membrane_quadrature_degree
    /// = 4`, ...) that a profile or a trade-off setting takes with `quadrature = "NAME"`,
    /// so that the quick profile and the trade-off's settings name one set of rules
    /// instead of repeating its keys.
    #[serde(default)]
    pub quadratures: BTreeMap<String, toml::Table>,
    pub studies: BTreeMap<String, Study>,
    /// The trade-off study (listed as `tradeoff` in `[pipeline] studies`).
    #[serde(default)]
    pub tradeoff: Option<super::tradeoff::TradeoffSpec>,
    /// The records of `rbcflow bench dynamics` behind `perf-scaling.png`.
    #[serde(default)]
    pub perf: Option<super::perf_figure::PerfSpec>,
}

/// A checked `pipeline.toml` and where it came from.
#[derive(Clone, Debug)]
pub struct Pipeline {
    pub path: PathBuf,
    pub file: PipelineFile,
}

/// Whether `s` is an identifier usable in check expressions.
fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

impl Pipeline {
    /// Reads and checks `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: path.display().to_string(),
            key: "(file)".into(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(path, &text)
    }

    /// Parses and checks `text` (read from `path`).
    pub fn parse(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let file: PipelineFile =
            toml::from_str(text).map_err(|e: toml::de::Error| ConfigError {
                file: path.display().to_string(),
                key: "(syntax)".into(),
                message: e.to_string().trim().replace('\n', " | "),
            })?;
        let mut p = Pipeline {
            path: path.to_path_buf(),
            file,
        };
        p.expand_quadratures()?;
        p.check()?;
        Ok(p)
    }

    /// Merges each `quadrature = "NAME"` of a profile or a trade-off setting into its
    /// `set` as `"numerics.KEY" = value`. Errors name an unknown set (with the allowed
    /// names), a key that is not a `[numerics]` key, and a key given both by the set and
    /// by `set` (one source per value: nothing is silently overridden).
    fn expand_quadratures(&mut self) -> Result<(), ConfigError> {
        let file = self.path.display().to_string();
        let err = |key: String, message: String| ConfigError {
            file: file.clone(),
            key,
            message,
        };
        let PipelineFile {
            quadratures,
            profiles,
            tradeoff,
            ..
        } = &mut self.file;
        for (name, q) in quadratures.iter() {
            if let Err(e) = q.clone().try_into::<crate::scene::NumericsSection>() {
                return Err(err(
                    format!("quadratures.{name}"),
                    format!("not a set of [numerics] keys: {}", e.to_string().trim()),
                ));
            }
        }
        let merge = |key: String, quadrature: &Option<String>, set: &mut toml::Table| {
            let Some(q) = quadrature else {
                return Ok(());
            };
            let rules = quadratures.get(q).ok_or_else(|| {
                let allowed: Vec<&str> = quadratures.keys().map(String::as_str).collect();
                err(
                    format!("{key}.quadrature"),
                    format!("unknown quadrature {q:?} (allowed: {})", allowed.join(", ")),
                )
            })?;
            for (k, v) in rules {
                let path = format!("numerics.{k}");
                if set.contains_key(&path) {
                    return Err(err(
                        format!("{key}.set.\"{path}\""),
                        format!("is also given by quadrature {q:?}: give it in one place"),
                    ));
                }
                set.insert(path, v.clone());
            }
            Ok(())
        };
        for (n, prof) in profiles.iter_mut() {
            merge(format!("profiles.{n}"), &prof.quadrature, &mut prof.set)?;
        }
        for s in tradeoff.iter_mut().flat_map(|t| t.settings.iter_mut()) {
            merge(
                format!("tradeoff.settings.{}", s.name),
                &s.quadrature,
                &mut s.set,
            )?;
        }
        Ok(())
    }

    pub(crate) fn err(&self, key: impl Into<String>, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.path.display().to_string(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// The study named `name`, or an error listing the allowed names.
    pub fn study(&self, name: &str) -> Result<&Study, ConfigError> {
        self.file.studies.get(name).ok_or_else(|| {
            self.err(
                "study",
                format!(
                    "unknown study {name:?} (allowed: {})",
                    self.file.pipeline.studies.join(", ")
                ),
            )
        })
    }

    /// The profile named `name`, or an error listing the allowed names.
    pub fn profile(&self, name: &str) -> Result<&Profile, ConfigError> {
        self.file
            .profiles
            .get(name)
            .ok_or_else(|| self.err("profile", self.unknown_profile(name)))
    }

    /// "unknown profile NAME (allowed: ...)": the message of a profile name not defined.
    fn unknown_profile(&self, name: &str) -> String {
        let allowed: Vec<&str> = self.file.profiles.keys().map(String::as_str).collect();
        format!("unknown profile {name:?} (allowed: {})", allowed.join(", "))
    }

    /// The studies run at `profile`, in pipeline order, restricted to `only` when not
    /// empty (each must exist).
    pub fn studies_for(&self, profile: &str, only: &[String]) -> Result<Vec<String>, ConfigError> {
        let prof = self.profile(profile)?;
        for s in only {
            if !(s == TRADEOFF && self.file.tradeoff.is_some()) {
                self.study(s)?;
            }
        }
        let at_profile = prof
            .studies
            .clone()
            .unwrap_or_else(|| self.file.pipeline.studies.clone());
        let mut out = Vec::new();
        for s in &self.file.pipeline.studies {
            if !only.is_empty() && !only.contains(s) {
                continue;
            }
            if only.is_empty() && !at_profile.contains(s) {
                continue;
            }
            out.push(s.clone());
        }
        Ok(out)
    }

    fn check(&self) -> Result<(), ConfigError> {
        let f = &self.file;
        if let Err((k, v)) = f.constants.validate() {
            return Err(self.err(k, format!("{v} (allowed: finite, > 0)")));
        }
        if !(f.cost.strain_per_step.is_finite() && f.cost.strain_per_step > 0.0) {
            return Err(self.err(
                "cost.strain_per_step",
                format!("{} (allowed: > 0)", f.cost.strain_per_step),
            ));
        }
        for (lvl, m) in &f.cost.seconds_per_step {
            for (k, v) in m {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(self.err(
                        format!("cost.seconds_per_step.{lvl}.{k}"),
                        format!("{v} (allowed: > 0)"),
                    ));
                }
            }
        }
        for (q, m) in &f.cost.quadrature_factor {
            if !f.quadratures.contains_key(q) {
                let allowed: Vec<&str> = f.quadratures.keys().map(String::as_str).collect();
                return Err(self.err(
                    format!("cost.quadrature_factor.{q}"),
                    format!("unknown quadrature {q:?} (allowed: {})", allowed.join(", ")),
                ));
            }
            for (lvl, v) in m {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(self.err(
                        format!("cost.quadrature_factor.{q}.{lvl}"),
                        format!("{v} (allowed: finite, > 0)"),
                    ));
                }
            }
        }
        let known: Vec<&String> = f.studies.keys().collect();
        if f.tradeoff.is_some() != f.pipeline.studies.iter().any(|s| s == TRADEOFF) {
            return Err(self.err(
                "pipeline.studies",
                "lists \"tradeoff\" exactly when a [tradeoff] section is defined",
            ));
        }
        if f.studies.contains_key(TRADEOFF) {
            return Err(self.err(
                "studies.tradeoff",
                "the name is that of the [tradeoff] section",
            ));
        }
        for s in &f.pipeline.studies {
            if s == TRADEOFF {
                continue;
            }
            if !f.studies.contains_key(s) {
                return Err(self.err(
                    "pipeline.studies",
                    format!("names {s:?}, which has no [studies.{s}] (defined: {known:?})"),
                ));
            }
        }
        for s in f.studies.keys() {
            if !f.pipeline.studies.contains(s) {
                return Err(self.err(
                    format!("studies.{s}"),
                    "is defined but not listed in [pipeline] studies".to_string(),
                ));
            }
        }
        self.profile(&f.pipeline.default_profile)
            .map_err(|e| self.err("pipeline.default_profile", e.message))?;
        for (name, study) in &f.studies {
            self.check_study(name, study)?;
        }
        if let Some(spec) = &f.tradeoff {
            super::tradeoff::check(self, spec)?;
        }
        for (pname, prof) in &f.profiles {
            for s in prof.studies.iter().flatten().chain(prof.study.keys()) {
                // `tradeoff` may be listed in a profile's studies (it has no per-study table).
                let tradeoff = s == TRADEOFF && !prof.study.contains_key(s) && f.tradeoff.is_some();
                if !(f.studies.contains_key(s) || tradeoff) {
                    return Err(self.err(
                        format!("profiles.{pname}"),
                        format!("names study {s:?}, which is not defined (defined: {known:?})"),
                    ));
                }
            }
            // Resolving every case checks every override path and value at this profile.
            for s in self.studies_for(pname, &[])? {
                if s == TRADEOFF {
                    let spec = f.tradeoff.as_ref().expect("checked above");
                    super::tradeoff::resolve(self, spec, pname)?;
                    continue;
                }
                let cases = super::case::resolve_study(self, pname, &s)?;
                // A fit's name stands for its cases (a profile may run fewer of them).
                let names: Vec<&str> = cases
                    .iter()
                    .map(|c| c.name.as_str())
                    .chain(f.studies[&s].fits.iter().map(|x| x.name.as_str()))
                    .collect();
                for check in &f.studies[&s].checks {
                    if !check.profiles.contains(pname) {
                        continue;
                    }
                    for r in Expr::parse(&check.expr).expect("checked").refs() {
                        if let Some((case, _)) = r.split_once('.') {
                            if !names.contains(&case) {
                                return Err(self.err(
                                    format!("studies.{s}.checks.{}", check.id),
                                    format!("is meaningful at profile {pname:?} but refers to case {case:?}, which that profile does not run (its cases: {names:?})"),
                                ));
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn check_study(&self, name: &str, study: &Study) -> Result<(), ConfigError> {
        let key = |k: &str| format!("studies.{name}.{k}");
        if study.cases.is_empty() {
            return Err(self.err(key("cases"), "a study needs at least one case"));
        }
        let names = super::case::case_names(study);
        for (i, n) in names.iter().enumerate() {
            if !is_identifier(n) {
                return Err(self.err(
                    key("cases"),
                    format!("case name {n:?} is not an identifier (letters, digits, _; not starting with a digit)"),
                ));
            }
            if names[..i].contains(n) {
                return Err(self.err(key("cases"), format!("case name {n:?} appears twice")));
            }
        }
        for c in &study.cases {
            if let Some(p) = &c.partner {
                let k = key(&format!("cases.{}.partner", c.name));
                if c.vary.is_some() {
                    return Err(self.err(k, "a case with `vary` cannot have a partner"));
                }
                if !names.contains(p) || p == &c.name {
                    return Err(self.err(
                        k,
                        format!("names {p:?}, which is not another case of the study (its cases: {names:?})"),
                    ));
                }
            }
            if let Some(v) = &c.vary {
                if v.values.len() != v.names.len() || v.values.is_empty() {
                    return Err(self.err(
                        key(&format!("cases.{}.vary", c.name)),
                        format!(
                            "{} values and {} names (one name per value, at least one)",
                            v.values.len(),
                            v.names.len()
                        ),
                    ));
                }
            }
        }
        for (pname, prof) in &self.file.profiles {
            if let Some(ps) = prof.study.get(name) {
                for c in ps.cases.iter().flatten() {
                    if !names.contains(c) {
                        return Err(self.err(
                            format!("profiles.{pname}.study.{name}.cases"),
                            format!("names case {c:?}, which study {name:?} does not have (its cases: {names:?})"),
                        ));
                    }
                }
            }
        }
        for pname in study.conclusions.keys() {
            if !self.file.profiles.contains_key(pname) {
                return Err(self.err(
                    key(&format!("conclusions.{pname}")),
                    self.unknown_profile(pname),
                ));
            }
        }
        for f in &study.fits {
            let k = key(&format!("fits.{}", f.name));
            if !is_identifier(&f.name) || names.contains(&f.name) {
                return Err(self.err(
                    k,
                    format!(
                        "fit name {:?} must be an identifier that is not a case name",
                        f.name
                    ),
                ));
            }
            let n = super::case::match_cases(&names, &f.cases).len();
            if n < 3 {
                return Err(self.err(
                    format!("{k}.cases"),
                    format!("{:?} matches {n} case(s); a fit needs at least 3", f.cases),
                ));
            }
            for q in [&f.x, &f.y] {
                if !all_quantities().any(|(m, _)| m == q) {
                    return Err(self.err(k.clone(), format!("{q:?} is not a measured quantity")));
                }
            }
        }
        let fit_names: Vec<&String> = study.fits.iter().map(|f| &f.name).collect();
        let mut ids: Vec<&str> = Vec::new();
        for c in &study.checks {
            let k = key(&format!("checks.{}", c.id));
            if ids.contains(&c.id.as_str()) {
                return Err(self.err(k, "check id appears twice"));
            }
            ids.push(&c.id);
            let e = Expr::parse(&c.expr).map_err(|m| self.err(format!("{k}.expr"), m))?;
            for r in e.refs() {
                if r == "tol" {
                    if c.tolerance.is_none() {
                        return Err(self.err(
                            format!("{k}.expr"),
                            "uses tol but the check has no tolerance",
                        ));
                    }
                    continue;
                }
                let (case, q) = r.split_once('.').expect("a reference has one dot");
                if fit_names.iter().any(|n| *n == case) {
                    if !super::fits::FIT_QUANTITIES.iter().any(|(n, _)| *n == q) {
                        return Err(self.err(
                            format!("{k}.expr"),
                            format!(
                                "refers to {q:?} of fit {case:?} (allowed: {})",
                                super::fits::FIT_QUANTITIES
                                    .iter()
                                    .map(|(n, _)| *n)
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        ));
                    }
                    continue;
                }
                if !names.iter().any(|n| n == case) {
                    return Err(self.err(
                        format!("{k}.expr"),
                        format!("refers to case {case:?}, which the study does not have (its cases: {names:?})"),
                    ));
                }
                if !all_quantities().any(|(n, _)| *n == q) {
                    return Err(self.err(
                        format!("{k}.expr"),
                        format!(
                            "refers to quantity {q:?}, which is not measured (allowed: {})",
                            all_quantities()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
            }
            if let Some(t) = c.tolerance {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(self.err(
                        format!("{k}.tolerance"),
                        format!("{t} (allowed: finite, >= 0)"),
                    ));
                }
            }
            let needs_reason =
                "an expectation \"differs\" needs its reason: the measured numbers and why";
            if c.expectation == Expectation::Differs
                && c.reason.as_deref().unwrap_or("").trim().is_empty()
            {
                return Err(self.err(format!("{k}.reason"), needs_reason));
            }
            for (p, e) in &c.at {
                if !c.profiles.contains(p) {
                    return Err(self.err(
                        format!("{k}.at.{p}"),
                        format!(
                            "profile {p:?} is not one at which the check is meaningful (its profiles: {:?})",
                            c.profiles
                        ),
                    ));
                }
                if e.expectation == Expectation::Differs
                    && e.reason.as_deref().unwrap_or("").trim().is_empty()
                {
                    return Err(self.err(format!("{k}.at.{p}.reason"), needs_reason));
                }
            }
            for p in &c.profiles {
                if !self.file.profiles.contains_key(p) {
                    return Err(self.err(format!("{k}.profiles"), format!("unknown profile {p:?}")));
                }
            }
        }
        for fig in &study.figures {
            let k = key(&format!("figures.{}", fig.id));
            if fig.panels.is_empty() {
                return Err(self.err(k, "a figure needs at least one panel"));
            }
            if let Some([w, h]) = fig.panel_size {
                if !(200..=2000).contains(&w) || !(150..=2000).contains(&h) {
                    return Err(self.err(
                        format!("{k}.panel_size"),
                        format!("[{w}, {h}] (allowed: width 200..=2000, height 150..=2000)"),
                    ));
                }
            }
            for (i, p) in fig.panels.iter().enumerate() {
                let pk = format!("{k}.panels[{i}]");
                if fig.key && p.legend == Some(true) {
                    return Err(self.err(
                        format!("{pk}.legend"),
                        "true in a figure with key = true (its legend is drawn in the key's \
                         cell; remove legend or set key = false)",
                    ));
                }
                if p.series.is_empty() {
                    return Err(self.err(pk, "a panel needs at least one series"));
                }
                for s in &p.series {
                    let matched = super::case::match_cases(&names, &s.cases);
                    if matched.is_empty() {
                        return Err(self.err(
                            format!("{pk}.series"),
                            format!("{:?} matches no case (cases: {names:?})", s.cases),
                        ));
                    }
                    if let Some(m) = &s.mark {
                        if crate::pipeline::figures::parse_mark(m).is_none() {
                            return Err(self.err(
                                format!("{pk}.series.mark"),
                                format!("{m:?} (allowed: line, dashed, dotted, points, line-points, open-points)"),
                            ));
                        }
                    }
                    if let Some(f) = &s.fit {
                        if f != "power-law" || p.kind != PanelKind::Sweep {
                            return Err(self.err(
                                format!("{pk}.series.fit"),
                                format!(
                                    "{f:?}: a sweep panel's series may have fit = \"power-law\""
                                ),
                            ));
                        }
                    }
                }
                if !p.slope_lines.is_empty()
                    && (p.kind != PanelKind::Sweep || p.slope_lines.iter().any(|v| !v.is_finite()))
                {
                    return Err(self.err(
                        format!("{pk}.slope_lines"),
                        format!("{:?}: finite slopes, on sweep panels only", p.slope_lines),
                    ));
                }
                let checked = if p.kind == PanelKind::Matrix {
                    super::matrix_figures::check_panel(p)
                } else {
                    super::shape_figures::check_panel(p, &names)
                };
                if let Err(m) = checked {
                    return Err(self.err(pk.clone(), m));
                }
                if p.kind == PanelKind::Sweep {
                    for q in [p.x.as_deref().unwrap_or(""), p.y.as_str()] {
                        if !all_quantities().any(|(n, _)| *n == q) {
                            return Err(self.err(
                                pk.clone(),
                                format!("sweep axis {q:?} is not a measured quantity"),
                            ));
                        }
                    }
                }
                for r in &p.ref_lines {
                    match (r.x, r.point.as_deref()) {
                        (Some(x), None) if x.is_finite() => {}
                        (None, Some("friction")) => {}
                        _ => {
                            return Err(self.err(
                                format!("{pk}.ref_lines"),
                                "give x (a finite number) or point = \"friction\"",
                            ))
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::is_identifier;

    #[test]
    fn identifiers() {
        assert!(is_identifier("vesicle_capsule") && is_identifier("cc_cf1e3"));
        assert!(!is_identifier("vesicle-capsule") && !is_identifier("1x") && !is_identifier(""));
    }
}
