//! Checking a [`Figure`] and settling everything about it that is not drawing: ranges,
//! ticks, pixel boxes, legend corners. A figure that passes here can be drawn.

use super::layout::{self, text, FigureLayout};
use super::scale::{self, Scale, Ticks};
use super::{Clipped, Figure, Mark, Panel, PlotError};

/// Smallest cell accepted, in pixels.
const MIN_CELL: (u32, u32) = (160, 120);

/// Where a panel's legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

/// Where along a vertical reference line its label goes (a horizontal line's label is
/// always at its right end, `Top`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LabelPlace {
    Top,
    Bottom,
    Middle,
}

impl LabelPlace {
    /// The label's vertical centre-line position in unit coordinates of the plot box.
    fn unit_height(self) -> f64 {
        match self {
            LabelPlace::Top => 1.0,
            LabelPlace::Bottom => 0.0,
            LabelPlace::Middle => 0.5,
        }
    }
}

/// One panel, ready to draw.
#[derive(Clone, Debug)]
pub(crate) struct PanelPlan<'a> {
    pub panel: &'a Panel,
    pub cell: ((i32, i32), (u32, u32)),
    pub y_label_area: u32,
    /// Plot box: top-left and size in pixels.
    pub plot: ((i32, i32), (u32, u32)),
    pub scales: (Scale, Scale),
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub x_ticks: Ticks,
    pub y_ticks: Ticks,
    pub legend_corner: Corner,
    /// Per reference line of the panel: where along the line its label goes
    /// ([`ref_label_places`]).
    pub ref_label_places: Vec<LabelPlace>,
    /// The series with data beyond the final ranges ([`clipped_series`]).
    pub clipped: Vec<Clipped>,
}

/// A whole figure, ready to draw.
#[derive(Clone, Debug)]
pub(crate) struct FigurePlan<'a> {
    pub fig: &'a Figure,
    pub layout: FigureLayout,
    pub panels: Vec<PanelPlan<'a>>,
}

impl<'a> FigurePlan<'a> {
    /// Checks `fig` and plans every panel.
    pub fn new(fig: &'a Figure) -> Result<Self, PlotError> {
        check_grid(fig)?;
        let layout = FigureLayout::new(fig);
        let panels = fig
            .panels
            .iter()
            .enumerate()
            .map(|(i, p)| plan_panel(p, i, layout.cell(fig, i)))
            .collect::<Result<_, _>>()?;
        Ok(FigurePlan {
            fig,
            layout,
            panels,
        })
    }
}

fn check_grid(fig: &Figure) -> Result<(), PlotError> {
    let (w, h) = fig.panel_size;
    if fig.rows == 0 || fig.cols == 0 {
        return Err(PlotError::Layout(format!(
            "a {} x {} grid has no cell",
            fig.rows, fig.cols
        )));
    }
    if w < MIN_CELL.0 || h < MIN_CELL.1 {
        return Err(PlotError::Layout(format!(
            "panel size {w} x {h} is below the minimum {} x {}",
            MIN_CELL.0, MIN_CELL.1
        )));
    }
    if fig.panels.is_empty() {
        return Err(PlotError::Layout("the figure has no panel".into()));
    }
    if fig.panels.len() > fig.rows * fig.cols {
        return Err(PlotError::Layout(format!(
            "{} panels do not fit a {} x {} grid",
            fig.panels.len(),
            fig.rows,
            fig.cols
        )));
    }
    Ok(())
}

fn plan_panel(
    panel: &Panel,
    index: usize,
    cell: ((i32, i32), (u32, u32)),
) -> Result<PanelPlan<'_>, PlotError> {
    let scales = (Scale { log: panel.x.log }, Scale { log: panel.y.log });
    let bad = |axis: &'static str, reason: String| PlotError::BadAxis {
        panel: index,
        axis,
        reason,
    };
    let xr = explicit_range(panel.x.range, scales.0).map_err(|r| bad("x", r))?;
    let yr = explicit_range(panel.y.range, scales.1).map_err(|r| bad("y", r))?;
    let admitted = |&(a, b): &(f64, f64)| scales.0.admits(a) && scales.1.admits(b);
    let all_points = || {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .chain(panel.fills.iter().flat_map(|f| f.points.iter()))
            .filter(|p| admitted(p))
    };
    // A legend panel (no axes, a legend, labelled series without points, both ranges
    // given) draws only its legend: a figure's key in a free slot of its grid.
    let legend_only = !panel.axes
        && panel.legend
        && xr.is_some()
        && yr.is_some()
        && !panel.series.is_empty()
        && panel
            .series
            .iter()
            .all(|s| s.label.is_some() && s.points.is_empty());
    if all_points().next().is_none() && !legend_only {
        return Err(PlotError::EmptyPanel { panel: index });
    }
    let within = |v: f64, r: Option<(f64, f64)>| r.is_none_or(|(lo, hi)| v >= lo && v <= hi);
    let refs = |vertical: bool| {
        panel
            .ref_lines
            .iter()
            .filter(move |r| r.vertical == vertical)
            .map(|r| r.at)
    };
    let x = match xr {
        Some(r) => r,
        None => {
            let xs = all_points()
                .filter(|p| within(p.1, yr))
                .map(|p| p.0)
                .chain(refs(true));
            scale::auto_range(xs, scales.0).ok_or(PlotError::EmptyPanel { panel: index })?
        }
    };
    let y = match yr {
        Some(r) => r,
        None => {
            let ys = all_points()
                .filter(|p| within(p.0, Some(x)))
                .map(|p| p.1)
                .chain(refs(false));
            scale::auto_range(ys, scales.1).ok_or(PlotError::EmptyPanel { panel: index })?
        }
    };
    for (name, a) in [("x", &panel.x), ("y", &panel.y)] {
        if let Some(c) = &a.categories {
            if c.is_empty() || a.log {
                return Err(bad(
                    name,
                    "a categorical axis needs at least one category and a linear scale".into(),
                ));
            }
        }
    }
    if panel.equal_aspect && (panel.x.log || panel.y.log) {
        return Err(bad(
            if panel.x.log { "x" } else { "y" },
            "equal_aspect needs linear axes".into(),
        ));
    }
    let drawable = !panel.fills.is_empty()
        || panel.series.iter().any(|s| {
            !scale::visible_points(&s.points, scales, x, y).is_empty()
                || !scale::line_pieces(&s.points, scales, x, y).is_empty()
        });
    if !drawable && !legend_only {
        return Err(PlotError::EmptyPanel { panel: index });
    }
    if legend_only {
        return plan_legend_only(panel, index, cell, scales, (x, y));
    }
    // Ticks decide the width of the y label area, which decides the box, which (with
    // equal_aspect) decides the ranges: two rounds settle it.
    let mut y_label_area = layout::Y_LABEL_AREA_MIN;
    let mut plan = None;
    for _ in 0..2 {
        let plot = layout::plot_box(cell, y_label_area);
        let (w, h) = (plot.1 .0.max(1) as f64, plot.1 .1.max(1) as f64);
        let (x, y) = if panel.equal_aspect {
            scale::equalize(x, y, w, h)
        } else {
            (x, y)
        };
        // Pixels per labelled tick: decade labels are narrower than decimals.
        let x_spacing = if scales.0.log { 55.0 } else { 75.0 };
        let x_ticks = panel.x.categories.as_deref().map_or_else(
            || scale::ticks(x, scales.0, ((w / x_spacing) as usize).clamp(2, 10)),
            scale::category_ticks,
        );
        let y_ticks = panel.y.categories.as_deref().map_or_else(
            || scale::ticks(y, scales.1, ((h / 38.0) as usize).clamp(2, 10)),
            scale::category_ticks,
        );
        let widest = y_ticks
            .labels
            .iter()
            .map(|l| layout::text_width(l, text::TICK))
            .max()
            .unwrap_or(0);
        let needed = widest + layout::MAJOR_TICK as u32 + 10 + (1.4 * text::AXIS_LABEL) as u32;
        plan = Some((plot, x, y, x_ticks, y_ticks));
        if needed <= y_label_area {
            break;
        }
        y_label_area = needed;
    }
    let (plot, x, y, x_ticks, y_ticks) = plan.expect("planned at least once");
    if panel.legend {
        legend_fits(panel, index, plot.1)?;
    }
    let samples = unit_samples(panel, scales, x, y);
    let ref_label_places = ref_label_places(panel, &samples, scales, x, plot.1);
    let legend_corner = legend_corner(panel, &samples, &ref_label_places, scales, x, y, plot.1);
    let clipped = clipped_series(panel, index, scales, x, y);
    Ok(PanelPlan {
        panel,
        cell,
        y_label_area,
        plot,
        scales,
        x,
        y,
        x_ticks,
        y_ticks,
        legend_corner,
        ref_label_places,
        clipped,
    })
}

/// The series of `panel` (its index `index`) with admitted points beyond the final ranges
/// `x`, `y` (after `equal_aspect` widened one): on each axis, the extent of the points and
/// the range, compared on the axis's scale (decades on a log axis) with a tolerance of
/// 1e-9 of the range's span. Such a line is drawn clipped and such points not at all:
/// data lost from the picture, which the caller reports.
pub(crate) fn clipped_series(
    panel: &Panel,
    index: usize,
    scales: (Scale, Scale),
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<Clipped> {
    let mut out = Vec::new();
    for (k, s) in panel.series.iter().enumerate() {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|&(a, b)| scales.0.admits(a) && scales.1.admits(b))
            .collect();
        let axes = [("x", scales.0, x), ("y", scales.1, y)];
        for (i, (axis, scale, range)) in axes.into_iter().enumerate() {
            let values = pts.iter().map(|p| if i == 0 { p.0 } else { p.1 });
            let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            if lo > hi {
                continue; // no admitted point
            }
            let (r0, r1) = (scale.fwd(range.0), scale.fwd(range.1));
            let tol = 1e-9 * (r1 - r0);
            if scale.fwd(lo) < r0 - tol || scale.fwd(hi) > r1 + tol {
                out.push(Clipped {
                    panel: index,
                    letter: panel.letter.clone(),
                    series: s.label.clone().unwrap_or_else(|| format!("series {k}")),
                    axis,
                    data: (lo, hi),
                    range,
                });
            }
        }
    }
    out
}

/// A legend panel: no tick labels, so the plot box takes the cell's width, and the legend
/// goes to the upper left corner. plotters places a legend wider than its box at a
/// negative offset, clipped, with its glyphs over its labels: such a key is refused, naming
/// its widest label, rather than drawn broken.
fn plan_legend_only(
    panel: &Panel,
    index: usize,
    cell: ((i32, i32), (u32, u32)),
    scales: (Scale, Scale),
    (x, y): ((f64, f64), (f64, f64)),
) -> Result<PanelPlan<'_>, PlotError> {
    let plot = layout::plot_box(cell, 0);
    legend_fits(panel, index, plot.1)?;
    let ticks = || scale::category_ticks(&[]);
    Ok(PanelPlan {
        panel,
        cell,
        y_label_area: 0,
        plot,
        scales,
        x,
        y,
        x_ticks: ticks(),
        y_ticks: ticks(),
        legend_corner: Corner::UpperLeft,
        ref_label_places: vec![LabelPlace::Top; panel.ref_lines.len()],
        clipped: Vec::new(),
    })
}

/// The pixel size of a panel's legend box and its widest label: 8 px margins, a 30 px glyph
/// area 5 px from the box's edge, 22 px a row.
fn legend_size(panel: &Panel) -> ((u32, u32), &str) {
    let labels: Vec<&str> = panel
        .series
        .iter()
        .filter_map(|s| s.label.as_deref())
        .collect();
    let widest = labels
        .iter()
        .copied()
        .max_by_key(|l| layout::text_width(l, text::LEGEND))
        .unwrap_or("");
    let width = layout::text_width(widest, text::LEGEND) + 2 * 8 + 30 + 5;
    (((width, labels.len() as u32 * 22 + 16)), widest)
}

/// A legend larger than its plot box is refused by name: plotters would place it at a
/// negative offset, clipped, its glyphs over its labels.
fn legend_fits(panel: &Panel, index: usize, plot: (u32, u32)) -> Result<(), PlotError> {
    if !panel.series.iter().any(|s| s.label.is_some()) {
        return Ok(());
    }
    let ((w, h), widest) = legend_size(panel);
    if w > plot.0 {
        return Err(PlotError::Layout(format!(
            "panel {index}: the legend needs {w} px for its label {widest:?}, its plot box \
             gives {} px (shorten the label or widen the panels)",
            plot.0
        )));
    }
    if h > plot.1 {
        return Err(PlotError::Layout(format!(
            "panel {index}: the legend needs {h} px for its rows, its plot box gives {} px \
             (fewer labelled series or taller panels)",
            plot.1
        )));
    }
    Ok(())
}

/// A given range, checked: finite, increasing, positive on a log axis.
fn explicit_range(range: Option<(f64, f64)>, scale: Scale) -> Result<Option<(f64, f64)>, String> {
    let Some((lo, hi)) = range else {
        return Ok(None);
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!("range ({lo}, {hi}) must be finite and increasing"));
    }
    if scale.log && lo <= 0.0 {
        return Err(format!("log range ({lo}, {hi}) must be positive"));
    }
    Ok(Some((lo, hi)))
}

/// The data samples of `panel` in unit coordinates of its plot box (0 to 1 along each
/// axis): its visible points, and nine points along each segment of the series drawn as
/// lines.
fn unit_samples(
    panel: &Panel,
    scales: (Scale, Scale),
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<(f64, f64)> {
    let mut samples: Vec<(f64, f64)> = Vec::new();
    for s in &panel.series {
        samples.extend(scale::visible_points(&s.points, scales, x, y));
        if matches!(s.mark, Mark::Points | Mark::OpenPoints) {
            continue;
        }
        for piece in scale::line_pieces(&s.points, scales, x, y) {
            for w in piece.windows(2) {
                let (p, q) = (
                    (scales.0.fwd(w[0].0), scales.1.fwd(w[0].1)),
                    (scales.0.fwd(w[1].0), scales.1.fwd(w[1].1)),
                );
                samples.extend((1..10).map(|k| {
                    let t = k as f64 / 10.0;
                    (
                        scales.0.inv(p.0 + t * (q.0 - p.0)),
                        scales.1.inv(p.1 + t * (q.1 - p.1)),
                    )
                }));
            }
        }
    }
    samples
        .into_iter()
        .map(|(a, b)| (unit(a, x, scales.0), unit(b, y, scales.1)))
        .collect()
}

/// `v` in unit coordinates of the range `r` on scale `s`.
fn unit(v: f64, r: (f64, f64), s: Scale) -> f64 {
    (s.fwd(v) - s.fwd(r.0)) / (s.fwd(r.1) - s.fwd(r.0))
}

/// The horizontal extent, in unit coordinates, of the label of a vertical line at unit
/// position `at`: beside the line, on its left when the line is in the right quarter
/// (the label would be cut by the border), `label_width` wide.
fn vertical_label_span(at: f64, label_width: f64) -> (f64, f64) {
    if at > 0.75 {
        (at - label_width, at)
    } else {
        (at, at + label_width)
    }
}

/// For each reference line of `panel`: where its label goes. A vertical line's label goes
/// to the place along the line (top, bottom, middle, preferred in that order) with the
/// fewest data samples under it, within a marker's radius; a horizontal line's stays at
/// its right end (`Top`).
fn ref_label_places(
    panel: &Panel,
    samples: &[(f64, f64)],
    scales: (Scale, Scale),
    x: (f64, f64),
    plot: (u32, u32),
) -> Vec<LabelPlace> {
    // A point marker's radius and the label's margin, in pixels.
    const MARGIN: f64 = 6.0;
    let (pw, ph) = (plot.0.max(1) as f64, plot.1.max(1) as f64);
    panel
        .ref_lines
        .iter()
        .map(|r| {
            let Some(label) = r.label.as_ref().filter(|_| r.vertical) else {
                return LabelPlace::Top;
            };
            if !(r.at.is_finite() && r.at >= x.0 && r.at <= x.1) {
                return LabelPlace::Top;
            }
            let wl = (layout::text_width(label, text::REF_LABEL) + 8) as f64 / pw;
            let (from, to) = vertical_label_span(unit(r.at, x, scales.0), wl);
            let (mx, my) = (MARGIN / pw, MARGIN / ph);
            let hl = (1.2 * text::REF_LABEL + 4.0) / ph;
            let under = |place: LabelPlace| {
                let (lo, hi) = match place {
                    LabelPlace::Top => (1.0 - hl, 1.0),
                    LabelPlace::Bottom => (0.0, hl),
                    LabelPlace::Middle => (0.5 - hl / 2.0, 0.5 + hl / 2.0),
                };
                samples
                    .iter()
                    .filter(|&&(u, v)| {
                        u >= from - mx && u <= to + mx && v >= lo - my && v <= hi + my
                    })
                    .count()
            };
            // `min_by_key` keeps the first of equal counts: the order is the preference.
            [LabelPlace::Top, LabelPlace::Bottom, LabelPlace::Middle]
                .into_iter()
                .min_by_key(|&place| under(place))
                .expect("three places")
        })
        .collect()
}

/// The corner whose legend-sized patch covers the fewest data samples (`samples`, in unit
/// coordinates) and no reference-line label if a corner can avoid them all, preferring
/// upper right, upper left, lower right, lower left. `label_places` tells, per reference
/// line, where along it its label is ([`ref_label_places`]).
fn legend_corner(
    panel: &Panel,
    samples: &[(f64, f64)],
    label_places: &[LabelPlace],
    scales: (Scale, Scale),
    x: (f64, f64),
    y: (f64, f64),
    plot: (u32, u32),
) -> Corner {
    let ((w, h), _) = legend_size(panel);
    let fw = (w as f64 / plot.0.max(1) as f64).min(1.0);
    let fh = (h as f64 / plot.1.max(1) as f64).min(1.0);
    // The labels of the reference lines, in unit coordinates along their extent (a
    // vertical line's at its place along the line, beside it; a horizontal line's at its
    // right end, leftwards): a corner that would hide one loses to any corner that hides
    // only data.
    let mut labels_at: Vec<(f64, f64)> = Vec::new();
    for (r, &place) in panel.ref_lines.iter().zip(label_places) {
        let Some(label) = &r.label else { continue };
        let (range, scale) = if r.vertical {
            (x, scales.0)
        } else {
            (y, scales.1)
        };
        if !(r.at.is_finite() && r.at >= range.0 && r.at <= range.1) {
            continue;
        }
        let at = unit(r.at, range, scale);
        let wl = (layout::text_width(label, text::REF_LABEL) + 8) as f64 / plot.0.max(1) as f64;
        let (from, to) = if r.vertical {
            vertical_label_span(at, wl)
        } else {
            (1.0 - wl, 1.0)
        };
        let end = place.unit_height();
        for k in 0..=8 {
            let t = from + (to - from) * k as f64 / 8.0;
            labels_at.push(if r.vertical { (t, end) } else { (t, at) });
        }
    }
    let count = |right: bool, upper: bool| {
        let inside = |u: f64, v: f64| {
            let in_x = if right { u >= 1.0 - fw } else { u <= fw };
            let in_y = if upper { v >= 1.0 - fh } else { v <= fh };
            in_x && in_y
        };
        let data = samples.iter().filter(|&&(u, v)| inside(u, v)).count();
        let hidden = labels_at.iter().filter(|&&(u, v)| inside(u, v)).count();
        data + hidden * (samples.len() + 1)
    };
    [
        (Corner::UpperRight, count(true, true)),
        (Corner::UpperLeft, count(false, true)),
        (Corner::LowerRight, count(true, false)),
        (Corner::LowerLeft, count(false, false)),
    ]
    .into_iter()
    .min_by_key(|&(_, n)| n)
    .map(|(c, _)| c)
    .unwrap_or(Corner::UpperRight)
}
