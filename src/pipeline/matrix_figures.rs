//! Matrix panels (`kind = "matrix"`): one cell per case, the rows the panel's series
//! (top to bottom, each a case pattern and its label), the columns the model kinds in the
//! paper's order (vesicle, capsule, vesicle-capsule, capsule-capsule; those that occur).
//! A cell is coloured and labelled by
//!
//! - `y = "outcome"`: green when the run reached its end, red when it stopped, the text
//!   the accepted steps or the stop's time and reason ([`short_reason`]), and the count of
//!   non-finite values written to the time series when there are any;
//! - `y = QUANTITY`: the quantity's value on a light sequential scale over `range` (or the
//!   values' range), logarithmic with `y_log`, the value written in the cell
//!   ([`cell_number`]; no colour bar: the numbers are the scale).
//!
//! A row has at most one case per model kind; a cell without a case stays white, and so
//! does a value the scale cannot show (0 on a log scale is written "0", no value "-"). Used by
//! the `extremes` study (one row per parameter corner).

use super::config::PanelSpec;
use super::figures::{case_by_name, num, StudyData};
use crate::model::ModelKind;
use crate::plot::{colors, Axis, Fill, Panel, Rgb};

/// The colour of a run that reached its end, and of one that stopped.
const ENDED: Rgb = Rgb(170, 220, 170);
const STOPPED: Rgb = Rgb(240, 150, 150);

/// Checks a matrix panel's keys: `y` is "outcome" or a measured quantity, `range` is
/// `[min, max]` with `min < max` (positive on a log scale), no keys of other kinds.
pub fn check_panel(p: &PanelSpec) -> Result<(), String> {
    if p.y != "outcome" && !super::measure::all_quantities().any(|(n, _)| *n == p.y) {
        return Err(format!(
            "matrix y = {:?}: give \"outcome\" or a measured quantity",
            p.y
        ));
    }
    if let Some([a, b]) = p.range {
        let positive = !p.y_log || a > 0.0;
        if !(a.is_finite() && b.is_finite() && a < b && positive) {
            return Err(format!(
                "range = [{a}, {b}]: give [min, max] with min < max (min > 0 with y_log)"
            ));
        }
    }
    if p.x.is_some()
        || p.plane.is_some()
        || p.time.is_some()
        || p.at.is_some()
        || p.times.is_some()
        || p.view.is_some()
        || p.view_right.is_some()
        || p.jeffery
        || !p.ref_lines.is_empty()
        || !p.slope_lines.is_empty()
        || p.x_range.is_some()
        || p.y_range.is_some()
        || p.x_log
    {
        return Err("a matrix panel takes y, y_log, range and series (its rows) only".into());
    }
    Ok(())
}

/// A short form of a stop reason (the `Display` of [`crate::sim::SimError`], as the cache
/// records it): `"t* = 0.41: volume drift"`, `"t* = 3.1: step < min_step"`,
/// `"t* = 2: step budget"`, `"t* = 1: model"`; the first 24 characters of anything else.
pub fn short_reason(error: &str) -> String {
    let time = |s: &str| -> Option<String> {
        let rest = s.split("at t* = ").nth(1)?;
        let num: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-' || *c == 'e')
            .collect();
        let v: f64 = num.parse().ok()?;
        Some(format!("t* = {}", format_number_short(v)))
    };
    let what = if error.starts_with("run diverged") {
        error
            .split("): ")
            .nth(1)
            .and_then(|q| q.split(" = ").next())
            .map(|q| q.split(" |").next().unwrap_or(q).to_string())
    } else if error.starts_with("step size") {
        Some("step < min_step".to_string())
    } else if error.starts_with("step budget") {
        Some("step budget".to_string())
    } else if error.starts_with("model evaluation failed") {
        Some("model".to_string())
    } else {
        None
    };
    match (time(error), what) {
        (Some(t), Some(w)) => format!("{t}: {w}"),
        _ => error.chars().take(24).collect(),
    }
}

/// A cell's value: three significant digits between 0.01 and 1000 (`0.0499`, `65.3`,
/// `3174`), else two in scientific form (`5.1e-4`).
pub fn cell_number(v: f64) -> String {
    let a = v.abs();
    if (1e-2..1e3).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else if a >= 1e3 {
        format!("{v:.0}")
    } else {
        format!("{v:.1e}")
    }
}

/// Three decimals, trailing zeros removed (`0.413`, `2`).
fn format_number_short(v: f64) -> String {
    let s = format!("{:.3}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A light sequential scale for `t` in `[0, 1]` (clamped): pale blue-white
/// `(240, 246, 255)` to orange `(245, 150, 60)`, linear in RGB, dark text readable on
/// every colour.
pub fn sequential(t: f64) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    Rgb(mix(240.0, 245.0), mix(246.0, 150.0), mix(255.0, 60.0))
}

/// The matrix panel of `p` (module documentation); `panel` carries the letter and title.
pub fn matrix_panel(
    p: &PanelSpec,
    all_names: &[String],
    d: &StudyData,
    panel: Panel,
) -> Result<Panel, String> {
    // Rows top to bottom: row r sits at y = n_rows - 1 - r.
    let n_rows = p.series.len();
    let mut cells: Vec<(usize, ModelKind, String)> = Vec::new();
    for (r, s) in p.series.iter().enumerate() {
        let mut seen = Vec::new();
        for name in super::case::match_cases(all_names, &s.cases) {
            let kind = case_by_name(d, &name).resolved.model.kind;
            if seen.contains(&kind) {
                return Err(format!(
                    "matrix row {:?} has two {kind:?} cases (one per model kind)",
                    s.cases
                ));
            }
            seen.push(kind);
            cells.push((r, kind, name));
        }
    }
    let columns: Vec<ModelKind> = ModelKind::ALL
        .into_iter()
        .filter(|k| cells.iter().any(|c| c.1 == *k))
        .collect();
    let col_of = |k: ModelKind| columns.iter().position(|c| *c == k).expect("present");
    let row_labels: Vec<String> = p
        .series
        .iter()
        .rev()
        .map(|s| s.label.clone().unwrap_or_else(|| s.cases.clone()))
        .collect();
    let mut panel = Panel {
        x: Axis::categories(
            p.x_label.clone(),
            columns.iter().map(|c| c.name().to_string()).collect(),
        ),
        y: Axis::categories(p.y_label.clone(), row_labels),
        ..panel
    }
    .legend(false);
    let values: Vec<f64> = cells
        .iter()
        .map(|(_, _, n)| num(d.quantities[n].as_ref().and_then(|q| q.get(p.y.as_str()))))
        .collect();
    let usable = |v: f64| v.is_finite() && (!p.y_log || v > 0.0);
    let (lo, hi) = match p.range {
        Some([a, b]) => (a, b),
        None => crate::observe::signal::min_max(values.iter().copied().filter(|&v| usable(v))),
    };
    let to_t = |v: f64| {
        let (a, b, x) = if p.y_log {
            (lo.log10(), hi.log10(), v.log10())
        } else {
            (lo, hi, v)
        };
        if b > a {
            (x - a) / (b - a)
        } else {
            0.5
        }
    };
    for ((r, kind, name), v) in cells.iter().zip(&values) {
        let (x, y) = (col_of(*kind) as f64, (n_rows - 1 - r) as f64);
        let (color, text) = if p.y == "outcome" {
            let non_finite = num(d.quantities[name]
                .as_ref()
                .and_then(|q| q.get("non_finite")));
            let warn = if non_finite > 0.0 {
                format!(" ({non_finite} non-finite values written)")
            } else {
                String::new()
            };
            let (color, text) = match d.manifests.get(name) {
                Some(m) if m.status == "failed" => (
                    STOPPED,
                    short_reason(m.error.as_deref().unwrap_or("stopped")),
                ),
                Some(m) => (ENDED, format!("ended, {} steps", m.steps)),
                None => (Rgb(255, 255, 255), "-".into()),
            };
            (color, text + &warn)
        } else if usable(*v) {
            (sequential(to_t(*v)), cell_number(*v))
        } else if *v == 0.0 {
            (Rgb(255, 255, 255), "0".into())
        } else {
            (Rgb(255, 255, 255), "-".into())
        };
        let h = 0.47;
        panel = panel
            .fill(Fill {
                points: vec![
                    (x - h, y - h),
                    (x + h, y - h),
                    (x + h, y + h),
                    (x - h, y + h),
                ],
                color,
            })
            .text((x, y), text, colors::BLACK);
    }
    Ok(panel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelError;
    use crate::sim::SimError;

    /// The short form of every stop reason, from the error's own `Display`.
    #[test]
    fn stop_reasons_are_shortened_from_the_errors_display() {
        let diverged = SimError::Diverged {
            time: 0.4126,
            step: 12,
            quantity: "volume drift |V/V0 - 1|",
            value: 0.051,
            limit: 0.05,
        };
        assert_eq!(
            short_reason(&diverged.to_string()),
            "t* = 0.413: volume drift"
        );
        let small = SimError::StepTooSmall {
            time: 3.100975,
            step: 188,
            step_size: 4.9e-10,
            min_step: 1e-9,
            error: f64::NAN,
        };
        assert_eq!(
            short_reason(&small.to_string()),
            "t* = 3.101: step < min_step"
        );
        let budget = SimError::TooManySteps {
            max_steps: 3000,
            time: 2.0,
        };
        assert_eq!(short_reason(&budget.to_string()), "t* = 2: step budget");
        let model = SimError::Model {
            time: 1.0,
            step: 3,
            source: ModelError::Invalid("tension is not finite".into()),
        };
        assert_eq!(short_reason(&model.to_string()), "t* = 1: model");
        assert_eq!(
            short_reason("interrupted by a signal"),
            "interrupted by a signal"
        );
    }

    #[test]
    fn cell_numbers_are_short() {
        assert_eq!(cell_number(0.049862), "0.0499");
        assert_eq!(cell_number(65.2541), "65.3");
        assert_eq!(cell_number(3174.1), "3174");
        assert_eq!(cell_number(5.128e-4), "5.1e-4");
        assert_eq!(cell_number(1.0), "1.00");
    }

    #[test]
    fn the_sequential_scale_runs_from_pale_to_orange() {
        assert_eq!(sequential(0.0), Rgb(240, 246, 255));
        assert_eq!(sequential(1.0), Rgb(245, 150, 60));
        assert_eq!(sequential(7.0), sequential(1.0));
        assert_eq!(sequential(f64::NAN), sequential(0.0));
    }
}
