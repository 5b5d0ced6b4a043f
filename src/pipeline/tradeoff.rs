//! The trade-off study (`[tradeoff]` of `pipeline.toml`, `rbcflow run --study tradeoff`):
//! what each study's headline observables and check verdicts cost at a ladder of
//! settings, and how far they are from the finest setting run.
//!
//! A *setting* is a set of overrides (`shape.level = 1`, `time.tolerance = 1e-4`, a
//! `[numerics]` knob) applied to a study's cases after every other override
//! ([`super::case::resolve_study_with`]). Its cases are ordinary cache entries: a setting
//! that equals what a study already ran shares its entries (the key is the resolved
//! scene), so the reference runs of the profile are not computed twice.
//!
//! For a study and a setting `s`:
//!
//! - the cost `C_s` is the sum of the recorded wall seconds of the cases (resumed runs
//!   included; the cases run with the threads `rbcflow run` gave them);
//! - an observable is an expression over the cases' quantities (as in a check); its error
//!   is `|x_s - x_ref| / |x_ref|`, or `|x_s - x_ref| / scale` when the observable gives a
//!   `scale` (for quantities that can be near zero, such as an angle), where `ref` is the
//!   first setting of the study's `reference` list whose cases are all in the cache; a
//!   categorical observable (a regime) has error 0 when it equals the reference's, 1
//!   otherwise;
//! - every check of the study is evaluated with the setting's cases, and compared with
//!   its verdict at the reference;
//! - an observable that reads a failed run (a numerical failure cached as a result) has no
//!   value: a truncated run's averages do not measure the flow. The setting's other
//!   observables keep theirs, and the failed run's cost still counts;
//! - the cost of an observable at a setting is the wall time of the cases it reads (a
//!   capsule observable is not charged with the capsule-capsule run of the same setting);
//! - the accepted time steps of the cases are given beside the wall time: they do not
//!   depend on the machine's load, the wall time does (the runs share 2 cores with other
//!   jobs), so the steps compare tolerances and the wall time compares per-step costs.
//!
//! The Pareto front of a set of (cost, error) points is the set of points that no other
//! point beats in both (cost no larger and error no larger, one of them smaller).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::case::CaseDef;
use super::config::{ConfigError, Pipeline};
use super::expr::{format_number, Expr, Value};
use super::StudyState;

/// The name of the trade-off study in `[pipeline] studies`.
pub const TRADEOFF: &str = "tradeoff";

/// The error levels of the report's "cheapest setting within" columns.
pub const ERROR_LEVELS: [f64; 3] = [0.01, 0.05, 0.10];

/// `[tradeoff]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeoffSpec {
    pub title: String,
    /// Said under every trade-off figure and in the report.
    #[serde(default)]
    pub caption: String,
    pub settings: Vec<SettingSpec>,
    pub studies: Vec<TradeoffStudy>,
}

/// `[[tradeoff.settings]]`: a named set of overrides.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingSpec {
    pub name: String,
    /// Shown in the table and beside the points (default: the name).
    pub label: Option<String>,
    /// A named set of `[numerics]` rules (`[quadratures.NAME]`), merged into `set` when
    /// the file is read.
    pub quadrature: Option<String>,
    #[serde(default)]
    pub set: toml::Table,
}

/// `[[tradeoff.studies]]`: one study measured at several settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeoffStudy {
    pub study: String,
    /// The study's cases that are run at every setting (default: those of the profile).
    pub cases: Option<Vec<String>>,
    /// The settings, cheapest first (the table's order).
    pub settings: Vec<String>,
    /// Candidates for the reference, finest first: the first whose cases are all cached.
    pub reference: Vec<String>,
    pub observables: Vec<ObservableSpec>,
}

/// A headline observable: an expression over `case.quantity` references.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservableSpec {
    pub name: String,
    pub expr: String,
    /// Absolute error over this scale instead of the relative error.
    pub scale: Option<f64>,
}

/// The cases of one study at one setting.
#[derive(Clone, Debug)]
pub struct Variant {
    pub study: String,
    pub setting: String,
    pub cases: Vec<CaseDef>,
}

impl TradeoffSpec {
    pub(crate) fn setting(&self, name: &str) -> Option<&SettingSpec> {
        self.settings.iter().find(|s| s.name == name)
    }

    fn label(&self, name: &str) -> String {
        self.setting(name)
            .and_then(|s| s.label.clone())
            .unwrap_or_else(|| name.to_string())
    }
}

/// Every (study, setting) of the trade-off at `profile`, with its cases.
pub fn resolve(
    p: &Pipeline,
    spec: &TradeoffSpec,
    profile: &str,
) -> Result<Vec<Variant>, ConfigError> {
    let mut out = Vec::new();
    for (i, ts) in spec.studies.iter().enumerate() {
        for s in &ts.settings {
            let set = &spec.setting(s).expect("checked").set;
            let all = super::case::resolve_study_with(p, profile, &ts.study, Some((s, set)))
                .map_err(|e| ConfigError {
                    key: format!(
                        "tradeoff.studies[{i}] ({}), setting {s}: {}",
                        ts.study, e.key
                    ),
                    ..e
                })?;
            let cases = all
                .into_iter()
                .filter(|c| ts.cases.as_ref().is_none_or(|n| n.contains(&c.name)))
                .collect();
            out.push(Variant {
                study: ts.study.clone(),
                setting: s.clone(),
                cases,
            });
        }
    }
    Ok(out)
}

/// Checks `[tradeoff]` against the studies (names, cases, settings, expressions).
pub fn check(p: &Pipeline, spec: &TradeoffSpec) -> Result<(), ConfigError> {
    let is_name = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    let mut seen = Vec::new();
    for s in &spec.settings {
        if !is_name(&s.name) || seen.contains(&&s.name) {
            return Err(p.err(
                "tradeoff.settings",
                format!("setting name {:?} is empty, repeated or not made of letters, digits, '_' and '-'", s.name),
            ));
        }
        seen.push(&s.name);
    }
    let setting_names: Vec<&str> = spec.settings.iter().map(|s| s.name.as_str()).collect();
    if spec.studies.is_empty() {
        return Err(p.err("tradeoff.studies", "needs at least one study"));
    }
    for (i, ts) in spec.studies.iter().enumerate() {
        let key = |k: &str| format!("tradeoff.studies[{i}].{k}");
        if ts.study == TRADEOFF {
            return Err(p.err(key("study"), "the trade-off cannot measure itself"));
        }
        let study = p
            .study(&ts.study)
            .map_err(|e| p.err(key("study"), e.message))?;
        let names = super::case::case_names(study);
        for c in ts.cases.iter().flatten() {
            if !names.contains(c) {
                return Err(p.err(
                    key("cases"),
                    format!(
                        "names case {c:?}, which study {:?} does not have (its cases: {names:?})",
                        ts.study
                    ),
                ));
            }
        }
        if ts.settings.is_empty() || ts.reference.is_empty() {
            return Err(p.err(
                key("settings"),
                "needs at least one setting and one reference",
            ));
        }
        for s in ts.settings.iter().chain(&ts.reference) {
            if !setting_names.contains(&s.as_str()) {
                return Err(p.err(
                    key("settings"),
                    format!("names setting {s:?}, which [[tradeoff.settings]] does not define (defined: {setting_names:?})"),
                ));
            }
        }
        for r in &ts.reference {
            if !ts.settings.contains(r) {
                return Err(p.err(
                    key("reference"),
                    format!("{r:?} is not one of the study's settings {:?}", ts.settings),
                ));
            }
        }
        let known: Vec<&str> = names
            .iter()
            .filter(|n| ts.cases.as_ref().is_none_or(|c| c.contains(n)))
            .map(|n| n.as_str())
            .chain(study.fits.iter().map(|f| f.name.as_str()))
            .collect();
        for ob in &ts.observables {
            let k = key(&format!("observables.{}", ob.name));
            if let Some(s) = ob.scale {
                if !(s.is_finite() && s > 0.0) {
                    return Err(p.err(k, format!("scale {s} (allowed: finite, > 0)")));
                }
            }
            let e = Expr::parse(&ob.expr).map_err(|m| p.err(&k, m))?;
            for r in e.refs() {
                let Some((case, q)) = r.split_once('.') else {
                    return Err(p.err(&k, format!("{r}: an observable refers to case.quantity")));
                };
                if !known.contains(&case) {
                    return Err(p.err(
                        &k,
                        format!("refers to case {case:?}, which the trade-off does not run (its cases: {known:?})"),
                    ));
                }
                let is_fit = study.fits.iter().any(|f| f.name == case);
                let ok = if is_fit {
                    super::fits::FIT_QUANTITIES.iter().any(|(n, _)| *n == q)
                } else {
                    super::measure::all_quantities().any(|(n, _)| *n == q)
                };
                if !ok {
                    return Err(p.err(&k, format!("{r}: unknown quantity {q:?}")));
                }
            }
        }
    }
    Ok(())
}

/// One setting of one study, measured.
#[derive(Clone, Debug, Serialize)]
pub struct SettingResult {
    pub setting: String,
    pub label: String,
    /// Every case of the setting is in the cache.
    pub complete: bool,
    pub missing: Vec<String>,
    /// Cases whose run stopped on a numerical failure (with the reason): the observables
    /// that read them have no value (a truncated run's averages are not measurements of
    /// the flow).
    pub failed: Vec<String>,
    /// Sum of the recorded wall seconds of the cached cases.
    pub wall_s: f64,
    /// Sum of the accepted time steps of the cached cases.
    pub steps: usize,
    /// Observable -> summed wall seconds of the cached cases it reads.
    pub costs: BTreeMap<String, f64>,
    /// The observables' values (`None`: missing or undetermined).
    pub values: BTreeMap<String, Option<String>>,
    /// Error against the reference (`None`: no value, or no reference).
    pub errors: BTreeMap<String, Option<f64>>,
    /// Check id -> verdict.
    pub verdicts: BTreeMap<String, String>,
}

/// One study of the trade-off.
#[derive(Clone, Debug, Serialize)]
pub struct StudyTradeoff {
    pub study: String,
    /// The setting errors are measured against (`None`: no candidate is complete).
    pub reference: Option<String>,
    pub settings: Vec<SettingResult>,
    pub observables: Vec<String>,
}

/// The error of `x` against `reference` (module documentation).
pub fn error_of(x: &Value, reference: &Value, scale: Option<f64>) -> Option<f64> {
    match (x, reference) {
        (Value::Num(a), Value::Num(b)) if a.is_finite() && b.is_finite() => {
            let d = (a - b).abs();
            match scale {
                Some(s) => Some(d / s),
                None if *b != 0.0 => Some(d / b.abs()),
                None => None,
            }
        }
        (Value::Str(a), Value::Str(b)) if a != "failed" && a != "undetermined" => {
            Some(if a == b { 0.0 } else { 1.0 })
        }
        (Value::Bool(a), Value::Bool(b)) => Some(if a == b { 0.0 } else { 1.0 }),
        _ => None,
    }
}

/// Indices of the Pareto front of `(cost, error)` points, cheapest first; points with a
/// non-finite coordinate are not on it.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The cheapest of `points` (cost, error) whose error is at most `level`.
pub fn cheapest_within(points: &[(f64, f64)], level: f64) -> Option<usize> {
    (0..points.len())
        .filter(|&i| points[i].1 <= level && points[i].0.is_finite())
        .min_by(|&a, &b| points[a].0.total_cmp(&points[b].0))
}

fn evaluate_observable(e: &Expr, st: &StudyState) -> Value {
    let lookup = |r: &str| -> Result<Value, String> {
        let (case, q) = r.split_once('.').expect("checked");
        match st.quantities.get(case) {
            Some(Some(qs)) => Ok(match qs.get(q) {
                Some(Value::Str(s)) if s == "failed" || s == "undetermined" => Value::Unknown,
                Some(v) => v.clone(),
                None => Value::Unknown,
            }),
            _ => Err(format!("case {case} is not in the cache")),
        }
    };
    e.eval(&lookup).unwrap_or(Value::Unknown)
}

/// The cases an observable reads (`case.quantity` references), each once.
fn cases_read(e: &Expr) -> Vec<String> {
    let mut cases: Vec<String> = e
        .refs()
        .iter()
        .map(|r| r.split_once('.').map_or(r.as_str(), |(c, _)| c).to_string())
        .collect();
    cases.sort_unstable();
    cases.dedup();
    cases
}

/// The observables' values at one setting: `Unknown` for one that reads a failed run
/// (module documentation), whatever the run left in its quantities.
fn observable_values(exprs: &[Expr], st: &StudyState) -> Vec<Value> {
    let failed = |case: &String| st.manifests.get(case).is_some_and(|m| m.status == "failed");
    exprs
        .iter()
        .map(|e| {
            if cases_read(e).iter().any(failed) {
                Value::Unknown
            } else {
                evaluate_observable(e, st)
            }
        })
        .collect()
}

/// The summed wall seconds of the cached cases that `e` reads.
fn cases_wall(e: &Expr, st: &StudyState) -> f64 {
    cases_read(e)
        .iter()
        .filter_map(|c| st.manifests.get(c))
        .map(|m| m.wall_s)
        .sum()
}

/// Measures every (study, setting) from the loaded states (`states[i]` holds the cases of
/// `variants[i]`).
pub fn measure(
    p: &Pipeline,
    spec: &TradeoffSpec,
    profile: &str,
    variants: &[Variant],
    states: &[StudyState],
) -> Vec<StudyTradeoff> {
    let mut out = Vec::new();
    for ts in &spec.studies {
        let study = &p.file.studies[&ts.study];
        let exprs: Vec<Expr> = ts
            .observables
            .iter()
            .map(|o| Expr::parse(&o.expr).expect("checked"))
            .collect();
        let mut values: Vec<Vec<Value>> = Vec::new();
        let mut results = Vec::new();
        for s in &ts.settings {
            let i = variants
                .iter()
                .position(|v| v.study == ts.study && &v.setting == s)
                .expect("resolved");
            let st = &states[i];
            let missing: Vec<String> = st
                .cases
                .iter()
                .filter(|c| !st.manifests.contains_key(&c.name))
                .map(|c| c.name.clone())
                .collect();
            let wall_s = st.manifests.values().map(|m| m.wall_s).sum();
            let steps = st.manifests.values().map(|m| m.steps).sum();
            let failed: Vec<String> = st
                .manifests
                .iter()
                .filter(|(_, m)| m.status == "failed")
                .map(|(n, m)| format!("{n} ({})", m.error.as_deref().unwrap_or("failed")))
                .collect();
            let vals = observable_values(&exprs, st);
            let costs = ts
                .observables
                .iter()
                .zip(&exprs)
                .map(|(o, e)| (o.name.clone(), cases_wall(e, st)))
                .collect();
            let verdicts = study
                .checks
                .iter()
                .map(|c| {
                    let row = super::checks::evaluate(&ts.study, profile, c, &st.quantities);
                    (c.id.clone(), row.verdict)
                })
                .collect();
            results.push(SettingResult {
                setting: s.clone(),
                label: spec.label(s),
                complete: missing.is_empty(),
                missing,
                failed,
                wall_s,
                steps,
                costs,
                values: ts
                    .observables
                    .iter()
                    .zip(&vals)
                    .map(|(o, v)| {
                        let shown = (!matches!(v, Value::Unknown)).then(|| v.to_string());
                        (o.name.clone(), shown)
                    })
                    .collect(),
                errors: BTreeMap::new(),
                verdicts,
            });
            values.push(vals);
        }
        let reference = ts.reference.iter().find_map(|r| {
            let k = ts.settings.iter().position(|s| s == r)?;
            (results[k].complete && results[k].failed.is_empty()).then_some(k)
        });
        if let Some(k) = reference {
            for (j, res) in results.iter_mut().enumerate() {
                for (m, o) in ts.observables.iter().enumerate() {
                    let e = res
                        .complete
                        .then(|| error_of(&values[j][m], &values[k][m], o.scale))
                        .flatten();
                    res.errors.insert(o.name.clone(), e);
                }
            }
        }
        out.push(StudyTradeoff {
            study: ts.study.clone(),
            reference: reference.map(|k| ts.settings[k].clone()),
            settings: results,
            observables: ts.observables.iter().map(|o| o.name.clone()).collect(),
        });
    }
    out
}

fn escape_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

fn cell(v: Option<f64>) -> String {
    v.map(format_number).unwrap_or_else(|| "-".into())
}

/// The report's section: per study, the settings with their cost, observables and errors;
/// for each check the cheapest setting with the reference's verdict; for each observable
/// the cheapest setting within 1, 5 and 10 %.
pub fn markdown(spec: &TradeoffSpec, results: &[StudyTradeoff], figures: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## tradeoff: {}\n", spec.title);
    if !spec.caption.is_empty() {
        let _ = writeln!(s, "{}\n", spec.caption);
    }
    for st in results {
        let _ = writeln!(s, "### tradeoff: {}\n", st.study);
        let fig = format!("tradeoff-{}", st.study);
        if figures.contains(&fig) {
            let _ = writeln!(s, "![{fig}]({fig}.png)\n");
        }
        match &st.reference {
            Some(r) => {
                let _ = writeln!(s, "Reference (error 0): setting `{r}`.\n");
            }
            None => {
                let _ = writeln!(
                    s,
                    "No reference: none of the reference settings has all its cases in the cache.\n"
                );
            }
        }
        let _ = write!(s, "| setting | cases | wall | steps |");
        for o in &st.observables {
            let _ = write!(s, " {o} (error) |");
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "|---|---|---|---|{}",
            "---|".repeat(st.observables.len())
        );
        for r in &st.settings {
            let _ = write!(
                s,
                "| {} | {} | {} | {} |",
                r.label,
                if !r.complete {
                    format!("missing: {}", r.missing.join(", "))
                } else if !r.failed.is_empty() {
                    format!("failed: {}", escape_cell(&r.failed.join("; ")))
                } else {
                    "all cached".to_string()
                },
                if r.complete {
                    super::fmt_duration(r.wall_s)
                } else {
                    "-".into()
                },
                if r.complete {
                    r.steps.to_string()
                } else {
                    "-".into()
                }
            );
            for o in &st.observables {
                let _ = write!(
                    s,
                    " {} ({}) |",
                    r.values[o].as_deref().unwrap_or("-"),
                    cell(r.errors.get(o).copied().flatten())
                );
            }
            let _ = writeln!(s);
        }
        let _ = writeln!(s);
        let Some(k) = st
            .settings
            .iter()
            .position(|r| Some(&r.setting) == st.reference.as_ref())
        else {
            continue;
        };
        let reference_result = &st.settings[k];
        let _ = writeln!(
            s,
            "| observable | within 1 % | within 5 % | within 10 % |\n|---|---|---|---|"
        );
        for o in &st.observables {
            let pts: Vec<(f64, f64)> = st
                .settings
                .iter()
                .map(|r| {
                    (
                        r.costs.get(o).copied().unwrap_or(f64::NAN),
                        r.errors.get(o).copied().flatten().unwrap_or(f64::NAN),
                    )
                })
                .collect();
            let cells: Vec<String> = ERROR_LEVELS
                .iter()
                .map(|&l| match cheapest_within(&pts, l) {
                    Some(i) => format!(
                        "{} ({})",
                        st.settings[i].label,
                        super::fmt_duration(pts[i].0)
                    ),
                    None => "none".into(),
                })
                .collect();
            let _ = writeln!(s, "| {o} | {} |", cells.join(" | "));
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "| check | verdict at the reference | cheapest setting with that verdict | settings that differ |\n|---|---|---|---|");
        for (id, v) in &reference_result.verdicts {
            if v == "skipped" || v == "not-evaluated" {
                continue;
            }
            let same: Vec<&SettingResult> = st
                .settings
                .iter()
                .filter(|r| r.complete && r.verdicts.get(id) == Some(v))
                .collect();
            let cheapest = same
                .iter()
                .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
                .map(|r| format!("{} ({})", r.label, super::fmt_duration(r.wall_s)))
                .unwrap_or_else(|| "-".into());
            let differ: Vec<String> = st
                .settings
                .iter()
                .filter(|r| r.complete && r.verdicts.get(id) != Some(v))
                .map(|r| {
                    format!(
                        "{}: {}",
                        r.label,
                        r.verdicts.get(id).map_or("-", |x| x.as_str())
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "| `{id}` | {v} | {cheapest} | {} |",
                if differ.is_empty() {
                    "none".into()
                } else {
                    differ.join(", ")
                }
            );
        }
        let _ = writeln!(s);
    }
    s
}

/// Colours of the settings, in the order of `[[tradeoff.settings]]`.
const SETTING_COLORS: [crate::plot::Rgb; 8] = [
    crate::plot::Rgb(0, 0, 255),
    crate::plot::Rgb(255, 0, 0),
    crate::plot::Rgb(65, 171, 93),
    crate::plot::Rgb(0, 0, 0),
    crate::plot::Rgb(230, 140, 0),
    crate::plot::Rgb(140, 60, 170),
    crate::plot::Rgb(0, 170, 200),
    crate::plot::Rgb(200, 60, 140),
];

/// The glyph of the setting `name` by its place `g` in `[[tradeoff.settings]]` (one glyph
/// per setting in every figure): its colour from [`SETTING_COLORS`], filled for the first
/// eight settings and open for the next eight, so that no two of sixteen look alike.
fn setting_series(
    spec: &TradeoffSpec,
    name: &str,
    points: impl IntoIterator<Item = (f64, f64)>,
) -> crate::plot::Series {
    use crate::plot::{Mark, Series};
    let g = spec
        .settings
        .iter()
        .position(|x| x.name == name)
        .unwrap_or(0);
    let n = SETTING_COLORS.len();
    let mark = if (g / n) % 2 == 0 {
        Mark::Points
    } else {
        Mark::OpenPoints
    };
    Series::new(mark, SETTING_COLORS[g % n], points)
}

/// A panel without axes that holds only the legend of the settings drawn in `panels`
/// (their series carry no point, so nothing but the legend is drawn).
fn legend_panel(
    spec: &TradeoffSpec,
    st: &StudyTradeoff,
    panels: &[crate::plot::Panel],
) -> crate::plot::Panel {
    let drawn: std::collections::BTreeSet<&str> = panels
        .iter()
        .flat_map(|p| p.series.iter().filter_map(|s| s.label.as_deref()))
        .collect();
    crate::plot::Panel::key(
        st.settings
            .iter()
            .filter(|r| drawn.contains(r.label.as_str()))
            .map(|r| setting_series(spec, &r.setting, std::iter::empty()).label(r.label.clone())),
    )
}

/// `tradeoff-STUDY.png` and `.svg` in `dir`: one panel per observable, its error against
/// the wall time of the setting's runs (log-log), one point per setting in the setting's
/// colour (the legend in a slot of its own), the Pareto front dashed. Points of error 0 (the
/// reference, or a categorical observable that agrees) cannot be drawn on a log axis and
/// are left to the table.
pub fn render(
    spec: &TradeoffSpec,
    results: &[StudyTradeoff],
    dir: &std::path::Path,
    note: &str,
) -> Vec<super::figures::FigureOutcome> {
    use crate::plot::{colors, Axis, Figure, Panel, Series};
    let mut out = Vec::new();
    for st in results {
        let id = format!("tradeoff-{}", st.study);
        let reference_label = st
            .settings
            .iter()
            .find(|r| Some(&r.setting) == st.reference.as_ref())
            .map(|r| r.label.clone())
            .unwrap_or_else(|| "none".into());
        let mut outcome = super::figures::FigureOutcome {
            id: id.clone(),
            title: format!("Error against cost, study {}", st.study),
            caption: format!(
                "Error of each observable against the finest setting run ({reference_label}; error 0, not drawn: its cost is the dotted vertical line), against the summed wall time of the cases the observable reads, one colour per setting; dashed: the Pareto front. A panel is left out where every setting agrees with the reference (error 0 throughout, e.g. a regime). {}",
                spec.caption
            ),
            files: Vec::new(),
            // Drawn with the settings that are complete; the others are named in the caption
            // (a trade-off fills in setting by setting).
            missing: Vec::new(),
            removed: Vec::new(),
            error: None,
            clipped: Vec::new(),
        };
        let pending: Vec<&str> = st
            .settings
            .iter()
            .filter(|r| !r.complete)
            .map(|r| r.label.as_str())
            .collect();
        if !pending.is_empty() {
            outcome.caption += &format!(" Not yet in the cache: {}.", pending.join(", "));
        }
        let failed: Vec<&str> = st
            .settings
            .iter()
            .filter(|r| !r.failed.is_empty())
            .map(|r| r.label.as_str())
            .collect();
        if !failed.is_empty() {
            outcome.caption += &format!(
                " Runs failed (the observables that read them have no value): {}.",
                failed.join(", ")
            );
        }
        if st.reference.is_none() {
            outcome.error = Some("no reference setting has all its cases in the cache".into());
            out.push(outcome);
            continue;
        }
        let reference_result = st
            .settings
            .iter()
            .find(|r| Some(&r.setting) == st.reference.as_ref());
        let mut panels = Vec::new();
        for o in &st.observables {
            let pts: Vec<(usize, (f64, f64))> = st
                .settings
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    (
                        k,
                        (
                            r.costs.get(o).copied().unwrap_or(f64::NAN),
                            r.errors.get(o).copied().flatten().unwrap_or(f64::NAN),
                        ),
                    )
                })
                .filter(|&(_, (c, e))| c > 0.0 && e > 0.0 && c.is_finite() && e.is_finite())
                .collect();
            if pts.is_empty() {
                continue;
            }
            let xy: Vec<(f64, f64)> = pts.iter().map(|p| p.1).collect();
            let front: Vec<(f64, f64)> = pareto_front(&xy).into_iter().map(|i| xy[i]).collect();
            let mut panel = Panel::new(
                Axis::log("wall time of the runs it reads (s)"),
                Axis::log("error"),
            )
            .title(o.clone())
            .series(Series::dashed(colors::GREY, front));
            if let Some(c) = reference_result
                .and_then(|r| r.costs.get(o))
                .filter(|c| **c > 0.0)
            {
                let mut line = crate::plot::RefLine::vertical(*c, colors::GREY);
                line.label = Some("reference".into());
                panel = panel.ref_line(line);
            }
            for (k, p) in &pts {
                let r = &st.settings[*k];
                panel = panel.series(setting_series(spec, &r.setting, [*p]).label(r.label.clone()));
            }
            panels.push(panel);
        }
        if panels.is_empty() {
            outcome.error = Some("no setting other than the reference has a finite error".into());
            out.push(outcome);
            continue;
        }
        // The legend of every drawn setting in a slot of its own, so that it covers no
        // data (with ten and more settings it is as tall as a panel).
        let key = legend_panel(spec, st, &panels);
        panels.push(key);
        let cols = panels.len().min(3);
        let rows = panels.len().div_ceil(cols);
        let mut fig = Figure::new(rows, cols)
            .title(format!(
                "{}: {} (reference {reference_label})",
                spec.title, st.study
            ))
            .caption_note(note.to_string())
            .panel_size(520, 400);
        for p in panels {
            fig = fig.panel(p);
        }
        let (png, svg) = (dir.join(format!("{id}.png")), dir.join(format!("{id}.svg")));
        match crate::plot::render(&fig, &png, &svg) {
            Ok(clipped) => {
                outcome.files = vec![png, svg];
                outcome.clipped = clipped.iter().map(ToString::to_string).collect();
            }
            Err(e) => outcome.error = Some(e.to_string()),
        }
        out.push(outcome);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_the_points_nothing_beats() {
        // (cost, error): 1 beats 3 (cheaper and better); 0, 1, 2 and 4 trade one for the
        // other; 5 is not finite.
        let pts = [
            (1.0, 0.5),
            (2.0, 0.1),
            (10.0, 0.01),
            (3.0, 0.2),
            (0.5, 0.9),
            (f64::NAN, 0.0),
        ];
        assert_eq!(pareto_front(&pts), vec![4, 0, 1, 2]);
        // Equal cost: only the better one; equal error at a higher cost: dominated.
        assert_eq!(pareto_front(&[(1.0, 0.3), (1.0, 0.2), (2.0, 0.2)]), vec![1]);
        assert_eq!(cheapest_within(&pts, 0.2), Some(1));
        assert_eq!(cheapest_within(&pts, 0.001), None);
    }

    /// A setting where one case's run failed: the observables that read it have no value,
    /// even where the truncated run left a number; the other case's observables keep
    /// theirs, and so does an expression over the finished case alone.
    #[test]
    fn only_the_observables_that_read_a_failed_run_lose_their_value() {
        let manifest = |status: &str| super::super::cache::Manifest {
            key: String::new(),
            case: String::new(),
            status: status.into(),
            error: None,
            wall_s: 1.0,
            steps: 10,
            files: Vec::new(),
        };
        let quantities = |d: f64| Some(BTreeMap::from([("d_mean", Value::Num(d))]));
        let st = StudyState {
            name: "s".into(),
            cases: Vec::new(),
            data: BTreeMap::new(),
            quantities: BTreeMap::from([
                ("ok".to_string(), quantities(0.5)),
                ("broke".to_string(), quantities(0.3)),
            ]),
            manifests: BTreeMap::from([
                ("ok".to_string(), manifest("finished")),
                ("broke".to_string(), manifest("failed")),
            ]),
        };
        let exprs: Vec<Expr> = [
            "ok.d_mean",
            "broke.d_mean",
            "ok.d_mean - broke.d_mean",
            "2 * ok.d_mean",
        ]
        .iter()
        .map(|e| Expr::parse(e).unwrap())
        .collect();
        let v = observable_values(&exprs, &st);
        assert!(matches!(v[0], Value::Num(x) if x == 0.5), "{v:?}");
        assert!(matches!(v[1], Value::Unknown), "{v:?}");
        assert!(matches!(v[2], Value::Unknown), "{v:?}");
        assert!(matches!(v[3], Value::Num(x) if x == 1.0), "{v:?}");
    }

    #[test]
    fn errors_are_relative_scaled_or_categorical() {
        let n = Value::Num;
        assert_eq!(error_of(&n(1.1), &n(1.0), None), Some((1.1f64 - 1.0).abs()));
        assert_eq!(error_of(&n(-0.02), &n(0.0), None), None);
        assert_eq!(error_of(&n(-0.02), &n(0.0), Some(0.5)), Some(0.04));
        assert_eq!(error_of(&n(f64::NAN), &n(1.0), None), None);
        let s = |x: &str| Value::Str(x.into());
        assert_eq!(error_of(&s("tumbling"), &s("tumbling"), None), Some(0.0));
        assert_eq!(error_of(&s("swinging"), &s("tumbling"), None), Some(1.0));
        assert_eq!(error_of(&s("failed"), &s("tumbling"), None), None);
    }
}
