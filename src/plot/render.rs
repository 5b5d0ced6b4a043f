//! Drawing a planned [`Figure`]: title, panels (box, ticks, labels, series, reference
//! lines, legend, letter) and the note, on any `plotters` backend.

use std::iter::once;
use std::path::Path;

use plotters::chart::SeriesAnno;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::layout::{self, text};
use super::output::{self, Picture};
use super::plan::{Corner, FigurePlan, LabelPlace, PanelPlan};
use super::scale::Scale;
use super::{font, scale, Clipped, Figure, Mark, PlotError};

/// Draws `fig` and writes it to `png` (must end in `.png`) and `svg`, creating their
/// parent directories. Checks the whole figure first: a panel without drawable data is
/// [`PlotError::EmptyPanel`] and nothing is written. Returns the series drawn with data
/// beyond a given axis range ([`Clipped`]; empty when every point is inside the frame).
pub fn render(fig: &Figure, png: &Path, svg: &Path) -> Result<Vec<Clipped>, PlotError> {
    font::ensure_registered()?;
    let plan = FigurePlan::new(fig)?;
    output::write_both(&plan, png, svg)?;
    Ok(plan
        .panels
        .iter()
        .flat_map(|p| p.clipped.iter().cloned())
        .collect())
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A text style of the embedded font.
pub(crate) fn style(size: f64, color: RGBColor) -> TextStyle<'static> {
    (font::FAMILY, size).into_font().color(&color)
}

impl Picture for FigurePlan<'_> {
    fn size(&self) -> (u32, u32) {
        self.layout.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        if let Some(title) = &self.fig.title {
            let pos = Pos::new(HPos::Center, VPos::Center);
            let at = (
                (self.layout.size.0 / 2) as i32,
                (self.layout.title_height / 2) as i32,
            );
            root.draw(&Text::new(
                title.as_str(),
                at,
                style(self.layout.title_size, BLACK).pos(pos),
            ))?;
        }
        for panel in &self.panels {
            draw_panel(root, panel)?;
        }
        let grey = RGBColor(80, 80, 80);
        for (i, line) in self.layout.note_lines.iter().enumerate() {
            let at = self.layout.note_line_pos(self.fig, i);
            root.draw(&Text::new(line.as_str(), at, style(text::NOTE, grey)))?;
        }
        Ok(())
    }
}

/// One panel: the chart in its cell, then the letter and the title.
fn draw_panel<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &PanelPlan) -> DrawResult<DB> {
    let ((cx, cy), (cw, ch)) = p.cell;
    let cell = root.clone().shrink((cx, cy), (cw, ch));
    let mut b = ChartBuilder::on(&cell);
    b.margin_top(layout::CELL_TOP)
        .margin_bottom(layout::CELL_BOTTOM)
        .margin_left(layout::CELL_LEFT)
        .margin_right(layout::CELL_RIGHT)
        .x_label_area_size(layout::X_LABEL_AREA)
        .y_label_area_size(p.y_label_area);
    let x = AxisCoord {
        scale: p.scales.0,
        range: p.x,
        ticks: p.x_ticks.major.clone(),
    };
    let y = AxisCoord {
        scale: p.scales.1,
        range: p.y,
        ticks: p.y_ticks.major.clone(),
    };
    draw_chart(b.build_cartesian_2d(x, y)?, root, p)?;
    if let Some(letter) = &p.panel.letter {
        root.draw(&Text::new(
            letter.as_str(),
            (cx + 8, cy + 8),
            style(text::LETTER, BLACK),
        ))?;
    }
    if let Some(title) = &p.panel.title {
        let ((px, _), (pw, _)) = p.plot;
        let at = (px + pw as i32 / 2, cy + 10);
        root.draw(&Text::new(
            title.as_str(),
            at,
            style(text::PANEL_TITLE, BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
    }
    Ok(())
}

/// The chart of a panel: axes and tick labels, series, reference lines, frame, minor ticks, legend.
fn draw_chart<'a, DB: DrawingBackend + 'a>(
    mut chart: ChartContext<'a, DB, Cartesian2d<AxisCoord, AxisCoord>>,
    root: &DrawingArea<DB, Shift>,
    p: &PanelPlan,
) -> DrawResult<DB> {
    let panel = p.panel;
    let x_fmt = |v: &f64| p.x_ticks.label_of(*v);
    let y_fmt = |v: &f64| p.y_ticks.label_of(*v);
    for f in &panel.fills {
        let color: RGBColor = f.color.into();
        chart.draw_series(once(Polygon::new(f.points.clone(), color.filled())))?;
    }
    for t in &panel.texts {
        let st = style(text::TICK, t.color.into()).pos(Pos::new(HPos::Center, VPos::Center));
        chart.draw_series(once(
            EmptyElement::at(t.at) + Text::new(t.text.clone(), (0, 0), st),
        ))?;
    }
    if !panel.axes {
        draw_series_and_legend(&mut chart, p)?;
        if let Some(bar) = &panel.colorbar {
            draw_colorbar(root, p, bar)?;
        }
        return Ok(());
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(p.x_ticks.major.len().max(2))
        .y_labels(p.y_ticks.major.len().max(2))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(style(text::TICK, BLACK))
        .axis_desc_style(style(text::AXIS_LABEL, BLACK))
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .axis_style(BLACK.stroke_width(1))
        .set_all_tick_mark_size(layout::MAJOR_TICK)
        .draw()?;

    for (r, &place) in panel.ref_lines.iter().zip(&p.ref_label_places) {
        let (range, other) = if r.vertical { (p.x, p.y) } else { (p.y, p.x) };
        if !(r.at.is_finite() && r.at >= range.0 && r.at <= range.1) {
            continue;
        }
        let color: RGBColor = r.color.into();
        let ends = if r.vertical {
            [(r.at, other.0), (r.at, other.1)]
        } else {
            [(other.0, r.at), (other.1, r.at)]
        };
        chart.draw_series(DashedLineSeries::new(ends, 6, 4, color.stroke_width(1)))?;
        if let Some(label) = &r.label {
            let st = style(text::REF_LABEL, color);
            if r.vertical {
                // Beside the line, on its left when it is near the right edge (the label
                // would be cut by the panel's border); at the top, bottom or middle of
                // the line, where the plan found the fewest data.
                let px = chart.backend_coord(&(r.at, other.1)).0;
                let span = chart.plotting_area().get_pixel_range().0;
                let near_right = px > span.start + 3 * (span.end - span.start) / 4;
                let (h, dx) = if near_right {
                    (HPos::Right, -4)
                } else {
                    (HPos::Left, 4)
                };
                let (v, end, dy) = match place {
                    LabelPlace::Top => (VPos::Top, other.1, 4),
                    LabelPlace::Bottom => (VPos::Bottom, other.0, -4),
                    LabelPlace::Middle => (VPos::Center, middle(other, p.scales.1), 0),
                };
                chart.draw_series(once(
                    EmptyElement::at((r.at, end))
                        + Text::new(label.clone(), (dx, dy), st.pos(Pos::new(h, v))),
                ))?;
            } else {
                let st = st.pos(Pos::new(HPos::Right, VPos::Bottom));
                chart.draw_series(once(
                    EmptyElement::at((other.1, r.at)) + Text::new(label.clone(), (-4, -3), st),
                ))?;
            }
        }
    }

    draw_series_and_legend(&mut chart, p)?;

    // Close the frame (plotters draws the left and bottom axis lines just outside the
    // plotting area), then minor ticks outward on the bottom and left sides.
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let (left, right, top, bottom) = (xs.start - 1, xs.end - 1, ys.start, ys.end);
    root.draw(&PathElement::new(
        vec![(left, top), (right, top), (right, bottom)],
        BLACK,
    ))?;
    for &v in &p.x_ticks.minor {
        let (px, py) = chart.backend_coord(&(v, p.y.0));
        root.draw(&PathElement::new(
            vec![(px, py), (px, py + layout::MINOR_TICK)],
            BLACK,
        ))?;
    }
    for &v in &p.y_ticks.minor {
        let (px, py) = chart.backend_coord(&(p.x.0, v));
        root.draw(&PathElement::new(
            vec![(px, py), (px - layout::MINOR_TICK, py)],
            BLACK,
        ))?;
    }

    if let Some(bar) = &panel.colorbar {
        draw_colorbar(root, p, bar)?;
    }
    Ok(())
}

/// The series of a panel and its legend.
fn draw_series_and_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<AxisCoord, AxisCoord>>,
    p: &PanelPlan,
) -> DrawResult<DB> {
    let panel = p.panel;
    for s in &panel.series {
        let color: RGBColor = s.color.into();
        let line = color.stroke_width(2);
        if let Some(label) = &s.label {
            let anno = chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
                .label(label.as_str());
            legend_glyph(anno, s.mark, color);
        }
        let pieces = scale::line_pieces(&s.points, p.scales, p.x, p.y);
        match s.mark {
            Mark::Line | Mark::LinePoints => {
                for piece in pieces {
                    chart.draw_series(LineSeries::new(piece, line))?;
                }
            }
            Mark::Dashed => {
                for piece in pieces {
                    chart.draw_series(DashedLineSeries::new(piece, 9, 6, line))?;
                }
            }
            Mark::Dotted => {
                for piece in pieces {
                    // A 1 px dash of the 2 px stroke draws a 2 px dot; 5 px gaps leave 4.
                    chart.draw_series(DashedLineSeries::new(piece, 1, 5, line))?;
                }
            }
            Mark::Points | Mark::OpenPoints => {}
        }
        let pts = || scale::visible_points(&s.points, p.scales, p.x, p.y);
        match s.mark {
            Mark::Points | Mark::LinePoints => {
                chart.draw_series(
                    pts()
                        .into_iter()
                        .map(|pt| Circle::new(pt, 3, color.filled())),
                )?;
            }
            Mark::OpenPoints => {
                chart.draw_series(pts().into_iter().map(|pt| Circle::new(pt, 6, line)))?;
            }
            Mark::Line | Mark::Dashed | Mark::Dotted => {}
        }
    }

    if panel.legend && panel.series.iter().any(|s| s.label.is_some()) {
        let position = match p.legend_corner {
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        };
        chart
            .configure_series_labels()
            .position(position)
            .margin(8)
            .legend_area_size(30)
            .label_font(style(text::LEGEND, BLACK))
            .background_style(WHITE)
            .border_style(BLACK.stroke_width(1))
            .draw()?;
    }
    Ok(())
}

/// A vertical colour bar at the right edge of the plot box, with its end and middle values
/// and its label.
fn draw_colorbar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &PanelPlan,
    bar: &super::ColorBar,
) -> DrawResult<DB> {
    let ((px, py), (pw, ph)) = p.plot;
    let (x0, x1) = (px + pw as i32 - 70, px + pw as i32 - 56);
    let (top, bottom) = (py + (ph as i32) / 6, py + 5 * (ph as i32) / 6);
    let n = bar.colors.len().max(1) as i32;
    for (k, c) in bar.colors.iter().enumerate() {
        let k = k as i32;
        let y1 = bottom - (bottom - top) * k / n;
        let y0 = bottom - (bottom - top) * (k + 1) / n;
        let color: RGBColor = (*c).into();
        root.draw(&Rectangle::new([(x0, y0), (x1, y1)], color.filled()))?;
    }
    root.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))?;
    let mid = 0.5 * (bar.min + bar.max);
    for (v, y) in [(bar.max, top), (mid, (top + bottom) / 2), (bar.min, bottom)] {
        root.draw(&Text::new(
            format!("{v}"),
            (x1 + 4, y),
            style(text::TICK, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    root.draw(&Text::new(
        bar.label.clone(),
        ((x0 + x1) / 2, top - 6),
        style(text::TICK, BLACK).pos(Pos::new(HPos::Center, VPos::Bottom)),
    ))?;
    Ok(())
}

/// Sets the legend sample of a series drawn as `mark`: a short line, dashes, dots, a dot,
/// or a line with a dot (pixel offsets from the sample's anchor).
fn legend_glyph<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    mark: Mark,
    color: RGBColor,
) {
    let line = color.stroke_width(2);
    let dot = color.filled();
    match mark {
        Mark::Line => anno
            .legend(move |at| EmptyElement::at(at) + PathElement::new(vec![(0, 0), (24, 0)], line)),
        Mark::Dashed => anno.legend(move |at| {
            EmptyElement::at(at)
                + PathElement::new(vec![(0, 0), (8, 0)], line)
                + PathElement::new(vec![(14, 0), (24, 0)], line)
        }),
        Mark::Dotted => anno.legend(move |at| {
            let dot = |x: i32| PathElement::new(vec![(x, 0), (x + 2, 0)], line);
            EmptyElement::at(at) + dot(0) + dot(6) + dot(12) + dot(18)
        }),
        Mark::Points => anno.legend(move |at| EmptyElement::at(at) + Circle::new((12, 0), 3, dot)),
        Mark::OpenPoints => {
            anno.legend(move |at| EmptyElement::at(at) + Circle::new((12, 0), 6, line))
        }
        Mark::LinePoints => anno.legend(move |at| {
            EmptyElement::at(at)
                + PathElement::new(vec![(0, 0), (24, 0)], line)
                + Circle::new((12, 0), 3, dot)
        }),
    };
}

/// One axis as a `plotters` coordinate: linear or log mapping of `range`, with the
/// planned major ticks as its key points (light points: none, there is no grid).
#[derive(Clone, Debug)]
struct AxisCoord {
    scale: Scale,
    range: (f64, f64),
    ticks: Vec<f64>,
}

impl Ranged for AxisCoord {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.scale.fwd(self.range.0), self.scale.fwd(self.range.1));
        let v = if self.scale.admits(*value) {
            self.scale.fwd(*value)
        } else {
            a
        };
        let t = (v - a) / (b - a);
        limit.0 + (f64::from(limit.1 - limit.0) * t + 1e-3).floor() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// The middle of the range `r` on the scale `s` (the geometric mean on a log axis).
fn middle(r: (f64, f64), s: Scale) -> f64 {
    s.inv(0.5 * (s.fwd(r.0) + s.fwd(r.1)))
}
