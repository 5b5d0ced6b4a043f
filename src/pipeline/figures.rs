//! A study's figures from its cached cases: `figNN.png` and `figNN.svg` (or a descriptive
//! name) in the figures folder, built from the `[[studies.S.figures]]` specifications.
//!
//! Colours are the paper's, by model kind ([`crate::plot::colors`]). A figure any of whose
//! cases is not in the cache is not drawn: it is reported with the missing cases, never
//! rendered blank or partial.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::case::{match_cases, CaseDef};
use super::config::{FigureSpec, PanelKind, PanelSpec};
use super::expr::Value;
use super::measure::{jeffery_theta_over_pi, CaseData};
use crate::model::ModelKind;
use crate::plot::{colors, Axis, Figure, Mark, Panel, RefLine, Rgb, Series};

/// What became of one figure.
#[derive(Clone, Debug, Serialize)]
pub struct FigureOutcome {
    pub id: String,
    pub title: String,
    pub caption: String,
    /// The PNG and SVG written (empty when not drawn).
    pub files: Vec<PathBuf>,
    /// Cases the figure needs that are not in the cache.
    pub missing: Vec<String>,
    /// Why it could not be drawn otherwise.
    pub error: Option<String>,
    /// When not drawn: the figure's files left in the folder by an earlier render, now
    /// removed, so that the folder holds exactly what the report shows.
    pub removed: Vec<PathBuf>,
    /// When drawn: each series with data beyond a given axis range of its panel (its line
    /// clipped at the frame; [`crate::plot::Clipped`]), said on the terminal and in the
    /// report so that no data leaves a figure unsaid. Empty when everything is inside.
    pub clipped: Vec<String>,
}

/// For every figure of `figures` that was not drawn, removes `dir/ID.png` and `dir/ID.svg`
/// left by an earlier render (recorded in its `removed`); a file that cannot be removed is
/// an error naming it.
pub fn remove_stale(figures: &mut [FigureOutcome], dir: &Path) -> std::io::Result<()> {
    for f in figures.iter_mut().filter(|f| f.files.is_empty()) {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", f.id));
            if path.exists() {
                std::fs::remove_file(&path).map_err(|e| {
                    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
                })?;
                f.removed.push(path);
            }
        }
    }
    Ok(())
}

/// The paper's colour of a model kind.
pub fn model_color(kind: ModelKind) -> Rgb {
    match kind {
        ModelKind::Vesicle => colors::VESICLE,
        ModelKind::Capsule => colors::CAPSULE,
        ModelKind::VesicleCapsule => colors::VESICLE_CAPSULE,
        ModelKind::CapsuleCapsule => colors::CAPSULE_CAPSULE,
    }
}

/// `"line"`, `"dashed"`, `"dotted"`, `"points"`, `"line-points"`, `"open-points"`.
pub fn parse_mark(s: &str) -> Option<Mark> {
    match s {
        "line" => Some(Mark::Line),
        "dashed" => Some(Mark::Dashed),
        "dotted" => Some(Mark::Dotted),
        "points" => Some(Mark::Points),
        "line-points" => Some(Mark::LinePoints),
        "open-points" => Some(Mark::OpenPoints),
        _ => None,
    }
}

/// Everything a study's figures are drawn from.
pub struct StudyData<'a> {
    pub cases: &'a [CaseDef],
    /// By case name; `None` when the case is not in the cache.
    pub data: &'a BTreeMap<String, Option<CaseData>>,
    pub quantities: &'a BTreeMap<String, Option<BTreeMap<&'static str, Value>>>,
    /// The cache's record of each run (status, stop reason, steps).
    pub manifests: &'a BTreeMap<String, super::cache::Manifest>,
    /// The study point's Table 1 `C_f*` (reference lines `point = "friction"`).
    pub table1_friction: f64,
    /// A line for every figure's note: the profile and its resolution.
    pub note: String,
}

/// Renders every figure of a study into `dir`.
pub fn render_study(
    figures: &[FigureSpec],
    all_names: &[String],
    d: &StudyData,
    dir: &Path,
) -> Vec<FigureOutcome> {
    figures
        .iter()
        .map(|f| render_one(f, all_names, d, dir))
        .collect()
}

fn render_one(spec: &FigureSpec, all_names: &[String], d: &StudyData, dir: &Path) -> FigureOutcome {
    let mut out = FigureOutcome {
        id: spec.id.clone(),
        title: spec.title.clone(),
        caption: spec.caption.clone(),
        files: Vec::new(),
        missing: Vec::new(),
        removed: Vec::new(),
        error: None,
        clipped: Vec::new(),
    };
    // Every case the figure draws, once.
    let mut drawn: Vec<String> = Vec::new();
    for p in &spec.panels {
        for s in &p.series {
            for name in match_cases(all_names, &s.cases) {
                if !drawn.contains(&name) {
                    drawn.push(name);
                }
            }
        }
    }
    out.missing = drawn
        .iter()
        .filter(|name| !d.data.get(*name).is_some_and(|x| x.is_some()))
        .cloned()
        .collect();
    if !out.missing.is_empty() {
        return out;
    }
    // A drawn run that stopped before its span says so, or its curve would end unexplained.
    let stopped: Vec<String> = drawn
        .iter()
        .filter_map(|name| {
            let man = d.manifests.get(name).filter(|m| m.status == "failed")?;
            Some(format!(
                "{name} ({})",
                super::matrix_figures::short_reason(man.error.as_deref().unwrap_or(""))
            ))
        })
        .collect();
    let stopped_note = if stopped.is_empty() {
        String::new()
    } else {
        format!(
            " Stopped before the end of the span: {} (the report's case table).",
            stopped.join(", ")
        )
    };
    let cells = spec.panels.len() + usize::from(spec.key);
    let cols = spec.cols.unwrap_or(cells).max(1);
    let rows = cells.div_ceil(cols);
    let mut fig = Figure::new(rows, cols)
        .panel_size(
            spec.panel_size
                .map_or(crate::plot::DEFAULT_PANEL_SIZE.0, |s| s[0]),
            spec.panel_size
                .map_or(crate::plot::DEFAULT_PANEL_SIZE.1, |s| s[1]),
        )
        .title(spec.title.clone())
        .caption_note(format!("{}{} {}", spec.caption, stopped_note, d.note));
    for p in &spec.panels {
        match build_panel(p, all_names, d) {
            // With a key, the legend is the key's alone.
            Ok(panel) if spec.key => fig = fig.panel(panel.legend(false)),
            Ok(panel) => fig = fig.panel(panel),
            Err(e) => {
                out.error = Some(e);
                return out;
            }
        }
    }
    if spec.key {
        let key = Panel::key(fig.panels.iter().flat_map(|p| p.series.iter().cloned()));
        fig = fig.panel(key);
    }
    let png = dir.join(format!("{}.png", spec.id));
    let svg = dir.join(format!("{}.svg", spec.id));
    match crate::plot::render(&fig, &png, &svg) {
        Ok(clipped) => {
            out.files = vec![png, svg];
            out.clipped = clipped.iter().map(ToString::to_string).collect();
        }
        Err(e) => out.error = Some(e.to_string()),
    }
    out
}

pub(crate) fn case_by_name<'a>(d: &'a StudyData, name: &str) -> &'a CaseDef {
    d.cases
        .iter()
        .find(|c| c.name == name)
        .expect("a present case is a case of the study")
}

/// The number of a quantity (NaN when absent or not a number).
pub(crate) fn num(q: Option<&Value>) -> f64 {
    match q {
        Some(Value::Num(v)) => *v,
        _ => f64::NAN,
    }
}

fn build_panel(p: &PanelSpec, all_names: &[String], d: &StudyData) -> Result<Panel, String> {
    let axis = |label: &str, log: bool| {
        if log {
            Axis::log(label)
        } else {
            Axis::linear(label)
        }
    };
    let ranged = |a: Axis, r: Option<[f64; 2]>| match r {
        Some([lo, hi]) => a.range(lo, hi),
        None => a,
    };
    let mut panel = Panel::new(
        ranged(axis(&p.x_label, p.x_log), p.x_range),
        ranged(axis(&p.y_label, p.y_log), p.y_range),
    )
    .legend(p.legend.unwrap_or(true));
    if let Some(l) = &p.letter {
        panel = panel.letter(l.clone());
    }
    if let Some(t) = &p.title {
        panel = panel.title(t.clone());
    }
    match p.kind {
        PanelKind::Section => return super::shape_figures::section_panel(p, all_names, d, panel),
        PanelKind::SectionField => {
            return super::shape_figures::section_field_panel(p, all_names, d, panel)
        }
        PanelKind::Surface => return super::shape_figures::surface_panel(p, all_names, d, panel),
        PanelKind::Matrix => return super::matrix_figures::matrix_panel(p, all_names, d, panel),
        PanelKind::ConcavityField => {
            return super::concavity_figures::concavity_field_panel(p, all_names, d, panel)
        }
        _ => {}
    }
    let mut sweep_points: Vec<(f64, f64)> = Vec::new();
    for s in &p.series {
        let names = match_cases(all_names, &s.cases);
        let default_mark = match (p.kind, p.jeffery) {
            (PanelKind::Timeseries, true) => Mark::Points,
            (PanelKind::Timeseries, false) => Mark::Line,
            _ => Mark::LinePoints,
        };
        let mark = s
            .mark
            .as_deref()
            .and_then(parse_mark)
            .unwrap_or(default_mark);
        match p.kind {
            PanelKind::Timeseries => {
                for name in names {
                    let case = case_by_name(d, &name);
                    let data = d.data[&name].as_ref().expect("present");
                    let xc = p.x.as_deref().unwrap_or("t");
                    let xs = data
                        .series
                        .column(xc)
                        .ok_or_else(|| format!("no column {xc:?} in timeseries.csv"))?;
                    let yc = s.y.as_deref().unwrap_or(&p.y);
                    let ys = data
                        .series
                        .column(yc)
                        .ok_or_else(|| format!("no column {yc:?} in timeseries.csv"))?;
                    let color = model_color(case.resolved.model.kind);
                    let label = s.label.clone().unwrap_or_else(|| case.label.clone());
                    panel = panel.series(
                        Series::new(mark, color, xs.iter().copied().zip(ys.iter().copied()))
                            .label(label),
                    );
                    if p.jeffery {
                        if let Some(line) = jeffery_series(case, d, &xs, &ys, color) {
                            panel = panel.series(line);
                        }
                    }
                }
            }
            _ => {
                let xq = p.x.as_deref().expect("checked: a sweep has x");
                let mut pts: Vec<(f64, f64)> = names
                    .iter()
                    .filter_map(|n| d.quantities.get(n).and_then(|q| q.as_ref()))
                    .map(|q| (num(q.get(xq)), num(q.get(p.y.as_str()))))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let first = case_by_name(d, &names[0]);
                let color = model_color(first.resolved.model.kind);
                let label = s.label.clone().unwrap_or_else(|| {
                    s.cases
                        .trim_end_matches('*')
                        .trim_end_matches('_')
                        .to_string()
                });
                if s.fit.as_deref() == Some("power-law") {
                    if let Some(line) = power_law_series(&pts, color, &label) {
                        panel = panel.series(line);
                    }
                }
                sweep_points.extend(pts.iter().copied());
                panel = panel.series(Series::new(mark, color, pts).label(label));
            }
        }
    }
    for &slope in &p.slope_lines {
        if let Some(line) = slope_line(&sweep_points, slope) {
            panel = panel.series(line);
        }
    }
    for r in &p.ref_lines {
        let at = r.x.unwrap_or(d.table1_friction);
        panel = panel.ref_line(RefLine::vertical(at, colors::GREY).label(r.label.clone()));
    }
    Ok(panel)
}

/// The points with finite positive coordinates (what a log-log line can go through).
fn positive(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    pts.iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .collect()
}

/// The least-squares power law through `pts` over their x range, dashed, with the exponent
/// and its 95 % interval (`observe::fit::power_law`); `None` when it cannot be fitted.
fn power_law_series(pts: &[(f64, f64)], color: Rgb, label: &str) -> Option<Series> {
    let p = positive(pts);
    let (x, y): (Vec<f64>, Vec<f64>) = p.iter().copied().unzip();
    let f = crate::observe::fit::power_law(&x, &y).ok()?;
    let (lo, hi) = crate::observe::signal::min_max(x.iter().copied());
    let n = 50;
    let line = (0..=n).map(|k| {
        let xx = lo * (hi / lo).powf(k as f64 / n as f64);
        (xx, f.a * xx.powf(f.b))
    });
    Some(Series::new(Mark::Dashed, color, line).label(format!(
        "{label}: fit exponent {:.3} [{:.3}, {:.3}]",
        f.b, f.b_ci95.0, f.b_ci95.1
    )))
}

/// `y = y_c (x / x_c)^slope` through the geometric centre `(x_c, y_c)` of `pts`, over their
/// x range, grey.
fn slope_line(pts: &[(f64, f64)], slope: f64) -> Option<Series> {
    let p = positive(pts);
    if p.is_empty() {
        return None;
    }
    let n = p.len() as f64;
    let xc = (p.iter().map(|q| q.0.ln()).sum::<f64>() / n).exp();
    let yc = (p.iter().map(|q| q.1.ln()).sum::<f64>() / n).exp();
    let (lo, hi) = crate::observe::signal::min_max(p.iter().map(|q| q.0));
    let line = [lo, hi].map(|x| (x, yc * (x / xc).powf(slope)));
    Some(Series::new(Mark::Line, colors::GREY, line).label(format!("slope {slope}")))
}

/// Jeffery's orbit with `r` fitted to the case's tumbling frequency, in phase with the
/// case at its first passage of `theta/pi` through 1/2 (Jeffery's orbit passes there at
/// `rate t = (pi/2)(r + 1/r)`); `None` unless the case tumbles.
fn jeffery_series(
    case: &CaseDef,
    d: &StudyData,
    t: &[f64],
    theta: &[f64],
    color: Rgb,
) -> Option<Series> {
    let q = d.quantities.get(&case.name)?.as_ref()?;
    let r = num(q.get("jeffery_r"));
    if !r.is_finite() {
        return None;
    }
    let rate = case.resolved_rate();
    let k = theta
        .windows(2)
        .position(|w| (w[0] - 0.5) * (w[1] - 0.5) <= 0.0 && w[0] != w[1])?;
    let s = (0.5 - theta[k]) / (theta[k + 1] - theta[k]);
    let t_pass = t[k] + s * (t[k + 1] - t[k]);
    let half = 0.5 * std::f64::consts::PI * (r + 1.0 / r);
    let (t0, t1) = (t[0], *t.last()?);
    let n = 600;
    let pts = (0..=n).map(|i| {
        let ti = t0 + (t1 - t0) * i as f64 / n as f64;
        (ti, jeffery_theta_over_pi(r, rate * (ti - t_pass) + half))
    });
    Some(Series::new(Mark::Line, color, pts).label(format!("Jeffery r = {r:.2}")))
}
