//! `perf-scaling.png`: how the cost of a time step grows with the number of control
//! points, from the records of `rbcflow bench dynamics --levels ...` kept in the file named
//! by `[perf] records` of `pipeline.toml` (one JSON object per line, as the benchmark
//! prints them; [`crate::bench::dynamics`]).
//!
//! Panel (a): the implicit step estimate (2 evaluations, one LU of `W`, a quarter of a
//! linearisation) of each model against the control points `n`, log-log, with the slope
//! between the two finest levels in the legend and the grey guides `n^2` and `n^3`
//! through the finest capsule point (dark and light grey). Panel (b): the peak resident memory of the benchmark
//! process after each level (the largest record of the level: the peak only grows).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use super::figures::{model_color, FigureOutcome};
use crate::model::ModelKind;
use crate::plot::{colors, Axis, Figure, Panel, Rgb, Series};

/// `[perf]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerfSpec {
    /// The benchmark's output, relative to `pipeline.toml`.
    pub records: String,
    /// The command and the machine state the records come from (in the caption).
    pub source: String,
}

/// One record of `rbcflow bench dynamics` (the fields used here).
#[derive(Clone, Debug, Deserialize)]
pub struct Record {
    pub level: usize,
    pub model: ModelKind,
    pub control_points: usize,
    pub implicit_step_s_estimate: f64,
    pub peak_mem_mb: f64,
}

/// Parses the records (blank lines skipped); the error names the line.
pub fn parse(text: &str) -> Result<Vec<Record>, String> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| format!("line {}: {e}", i + 1)))
        .collect()
}

/// The slope of `log y` against `log x` between two points.
pub fn slope((x0, y0): (f64, f64), (x1, y1): (f64, f64)) -> f64 {
    (y1 / y0).ln() / (x1 / x0).ln()
}

/// Renders `perf-scaling` into `dir` from `spec.records` (relative to `base`).
pub fn render(spec: &PerfSpec, base: &Path, dir: &Path) -> FigureOutcome {
    let mut out = FigureOutcome {
        id: "perf-scaling".into(),
        title: "Cost of a time step against the number of control points".into(),
        caption: format!(
            "(a) Estimated implicit step (2 evaluations, the LU of W, a quarter of a linearisation) per model against the control points n (levels 1, 2, 3, ...: n = 42, 162, 642, ...), log-log; the slope between the two finest levels in the legend; dashed grey: n^2 (dark) and n^3 (light) through the finest capsule point. (b) Peak resident memory of the benchmark process after each level. Source: {}.",
            spec.source
        ),
        files: Vec::new(),
        missing: Vec::new(),
        removed: Vec::new(),
        error: None,
        clipped: Vec::new(),
    };
    let path = base.join(&spec.records);
    let records = match std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| parse(&t))
    {
        Ok(r) if !r.is_empty() => r,
        Ok(_) => {
            out.error = Some(format!("{}: no record", path.display()));
            return out;
        }
        Err(e) => {
            out.error = Some(format!("{}: {e}", path.display()));
            return out;
        }
    };
    // (control points, step estimate) of each model, by increasing control points.
    let points = |kind: ModelKind| -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = records
            .iter()
            .filter(|r| r.model == kind)
            .map(|r| (r.control_points as f64, r.implicit_step_s_estimate))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts
    };
    let mut step = Panel::new(
        Axis::log("control points n"),
        Axis::log("implicit step estimate (s)"),
    )
    .letter("(a)")
    .legend(true);
    for kind in ModelKind::ALL {
        let pts = points(kind);
        let name = kind.name();
        let label = match pts.len() {
            0 => continue,
            1 => name.to_string(),
            k => format!("{name}: slope {:.2}", slope(pts[k - 2], pts[k - 1])),
        };
        step = step.series(Series::line_points(model_color(kind), pts).label(label));
    }
    // Sorted by control points: the guides span the capsule's range, through its last point.
    if let [(lo, _), .., (xa, ya)] = points(ModelKind::Capsule).as_slice() {
        for (p, label, grey) in [(2.0, "n^2", colors::GREY), (3.0, "n^3", Rgb(180, 180, 180))] {
            let line = [*lo, *xa].map(|x| (x, ya * (x / xa).powf(p)));
            step = step.series(Series::dashed(grey, line).label(label));
        }
    }
    let mut mem: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    for r in &records {
        let e = mem.entry(r.level).or_insert((r.control_points as f64, 0.0));
        e.1 = e.1.max(r.peak_mem_mb);
    }
    let memory = Panel::new(Axis::log("control points n"), Axis::log("peak memory (MB)"))
        .letter("(b)")
        .series(Series::line_points(colors::BLACK, mem.values().copied()));
    let fig = Figure::new(1, 2)
        .title(out.title.clone())
        .caption_note(out.caption.clone())
        .panel_size(560, 420)
        .panel(step)
        .panel(memory);
    let (png, svg) = (dir.join("perf-scaling.png"), dir.join("perf-scaling.svg"));
    match crate::plot::render(&fig, &png, &svg) {
        Ok(clipped) => {
            out.files = vec![png, svg];
            out.clipped = clipped.iter().map(ToString::to_string).collect();
        }
        Err(e) => out.error = Some(e.to_string()),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_parse_and_slopes_are_log_log() {
        let text = "{\"level\": 1, \"model\": \"capsule\", \"control_points\": 42, \"implicit_step_s_estimate\": 0.1, \"peak_mem_mb\": 30.0, \"other\": 1}\n\n{\"level\": 2, \"model\": \"vesicle-capsule\", \"control_points\": 162, \"implicit_step_s_estimate\": 0.5, \"peak_mem_mb\": 90.0}\n";
        let r = parse(text).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].model, ModelKind::VesicleCapsule);
        assert!(parse("{\"level\": 1}").unwrap_err().starts_with("line 1:"));
        assert!((slope((10.0, 2.0), (100.0, 200.0)) - 2.0).abs() < 1e-12);
    }
}
