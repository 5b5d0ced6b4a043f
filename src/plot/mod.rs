//! Figure rendering: the paper's data figures as PNG and SVG, with `plotters`.
//!
//! Data only, no physics: the pipeline builds a [`Figure`] (a grid of [`Panel`]s, each
//! with [`Axis`]es, [`Series`] and [`RefLine`]s) and calls [`render`], which writes the
//! same picture as a PNG and as an SVG. [`schematic`] draws the two data-free figures of
//! the paper (figure 1, the membrane models; figure 8, the shear-flow frame).
//!
//! # Font
//! All text goes through `plotters`' `ab_glyph` text path with one font embedded in the
//! binary: DejaVu Sans 2.37, vendored as `assets/fonts/DejaVuSans.ttf` with its licence
//! (`assets/fonts/DejaVuSans-LICENSE.txt`: the Bitstream Vera licence, free to use and
//! redistribute). `plotters` is built without its `ttf` feature, so neither font-kit nor
//! fontconfig is linked and no system font is ever looked up: a machine without fonts
//! renders the same PNG byte for byte. DejaVu Sans has every glyph the figures use
//! (θ, π, λ, ε, φ, γ, ⊥, ∥, ≠, the minus sign and superscript digits for log ticks).
//! Vendoring one 0.75 MB file was preferred to the crates.io package `dejavu` (one
//! release, 2019, 5.5 MB for the whole family, no upkeep since) and to egui's
//! `epaint_default_fonts` (maintained, but its sans font is Ubuntu Light, too thin for
//! plots); see [`font`].
//!
//! # Layout
//! A figure is `cols * panel_size.0` pixels wide and `rows * panel_size.1` high, plus a
//! title strip on top when [`Figure::title`] is set and a strip for the wrapped
//! [`Figure::caption_note`] at the bottom ([`Figure::pixel_size`] gives the total).
//! Panels fill the grid row by row. Each panel is a boxed plot on a white background,
//! black frame and ticks (outward, minor ticks unlabelled), no grid, its letter
//! ("(a)") at the top-left corner of its cell and its title centred above the box.
//!
//! # Data rules
//! - Ranges left `None` are fitted to the data and to the reference lines of that axis,
//!   padded by 5 % of the span (in decades on a log axis); non-finite values are
//!   ignored, and so are values `<= 0` on a log axis.
//! - A non-finite point (or one `<= 0` on a log axis) breaks a line: it leaves a gap.
//! - Lines are clipped to the axis ranges; points outside them are not drawn. [`render`]
//!   returns every series with data beyond a range ([`Clipped`]), for the caller to report.
//! - A panel with nothing drawable is [`PlotError::EmptyPanel`], never a blank plot.
//! - `equal_aspect` widens one range so that one unit has the same length in pixels on
//!   both axes (linear axes only).

mod canvas;
pub mod font;
mod glyphs;
mod layout;
mod output;
mod plan;
mod render;
mod scale;
pub mod schematic;
#[cfg(test)]
mod tests;

use std::path::PathBuf;

pub use render::render;
pub use schematic::{fig01_models, fig08_shear_frame};

/// A colour, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl From<Rgb> for plotters::style::RGBColor {
    fn from(c: Rgb) -> Self {
        plotters::style::RGBColor(c.0, c.1, c.2)
    }
}

/// The paper's colour code (its section 2: "the vesicle is represented in black, the
/// capsule in blue, the vesicle-capsule in red, and the capsule-capsule in green"), with
/// the paper's own RGB values: LaTeX `black`, `blue`, `red` and its `mygreen`
/// (65, 171, 93).
pub mod colors {
    use super::Rgb;
    /// Single-layer vesicle model.
    pub const VESICLE: Rgb = Rgb(0, 0, 0);
    /// Single-layer capsule model.
    pub const CAPSULE: Rgb = Rgb(0, 0, 255);
    /// Double-layer vesicle-capsule model.
    pub const VESICLE_CAPSULE: Rgb = Rgb(255, 0, 0);
    /// Double-layer capsule-capsule model (the paper's `mygreen`).
    pub const CAPSULE_CAPSULE: Rgb = Rgb(65, 171, 93);
    /// Black, for theory curves and annotations.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Mid grey, for reference values and secondary marks.
    pub const GREY: Rgb = Rgb(110, 110, 110);

    /// A diverging map for `t` in `[-1, 1]` (clamped): blue `(40, 70, 200)` at -1, white at
    /// 0, red `(200, 40, 40)` at +1, linear in RGB on each side.
    pub fn diverging(t: f64) -> Rgb {
        let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
        let end = if t < 0.0 {
            (40.0, 70.0, 200.0)
        } else {
            (200.0, 40.0, 40.0)
        };
        let a = t.abs();
        let mix = |e: f64| (255.0 + (e - 255.0) * a).round() as u8;
        Rgb(mix(end.0), mix(end.1), mix(end.2))
    }

    /// A sequential map for `t` in `[0, 1]` (clamped): pale yellow `(255, 250, 205)` at 0,
    /// orange `(245, 140, 50)` at 1/2, dark purple `(90, 20, 110)` at 1, linear in RGB
    /// between (away from the models' pure blue, red and green).
    pub fn sequential(t: f64) -> Rgb {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let stops = [
            (255.0, 250.0, 205.0),
            (245.0, 140.0, 50.0),
            (90.0, 20.0, 110.0),
        ];
        let (a, b, s) = if t < 0.5 {
            (stops[0], stops[1], 2.0 * t)
        } else {
            (stops[1], stops[2], 2.0 * t - 1.0)
        };
        let mix = |x: f64, y: f64| (x + (y - x) * s).round() as u8;
        Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// Solid line, 2 px.
    Line,
    /// Dashed line, 2 px.
    Dashed,
    /// Dotted line, 2 px: dots 2 px long, 4 px apart (a third line style beside solid and
    /// dashed, e.g. the paper's figure 21).
    Dotted,
    /// Filled circles, no line.
    Points,
    /// Solid line with filled circles at the data points.
    LinePoints,
    /// Open circles (larger than the filled ones), no line: a comparison series drawn
    /// over another's points without hiding them.
    OpenPoints,
}

/// One curve or point set of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; a series without label has no legend entry.
    pub label: Option<String>,
    /// Data points in axis units; a non-finite point breaks the line.
    pub points: Vec<(f64, f64)>,
    pub color: Rgb,
    pub mark: Mark,
}

impl Series {
    /// A series of `points` drawn as `mark` in `color`, without label.
    pub fn new(mark: Mark, color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series {
            label: None,
            points: points.into_iter().collect(),
            color,
            mark,
        }
    }
    /// A solid line.
    pub fn line(color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(Mark::Line, color, points)
    }
    /// A dashed line.
    pub fn dashed(color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(Mark::Dashed, color, points)
    }
    pub fn dotted(color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(Mark::Dotted, color, points)
    }
    /// Filled circles.
    pub fn points(color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(Mark::Points, color, points)
    }
    /// A solid line with circles at the data points.
    pub fn line_points(color: Rgb, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(Mark::LinePoints, color, points)
    }
    /// Sets the legend text.
    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }
}

/// A filled polygon in axis units (e.g. a facet of a projected surface), drawn before the
/// series, in order (later fills cover earlier ones).
#[derive(Clone, Debug, PartialEq)]
pub struct Fill {
    pub points: Vec<(f64, f64)>,
    pub color: Rgb,
}

/// A vertical colour scale drawn at the right edge inside the plot box: `colors` from
/// `min` (bottom) to `max` (top), evenly spaced, labelled at both ends and the middle.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorBar {
    pub min: f64,
    pub max: f64,
    pub label: String,
    pub colors: Vec<Rgb>,
}

/// One axis of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Axis title with its unit as it should read, e.g. "θ/π", "D", "t*".
    pub label: String,
    /// `(min, max)` with `min < max`; `None` fits the data (see the module doc).
    pub range: Option<(f64, f64)>,
    /// Logarithmic (base 10) axis.
    pub log: bool,
    /// A categorical axis: category `i` sits at the value `i`, labelled by its name, with
    /// no minor ticks; the range is `(-0.5, n - 0.5)` ([`Axis::categories`]).
    pub categories: Option<Vec<String>>,
}

impl Axis {
    /// A linear axis with automatic range.
    pub fn linear(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            range: None,
            log: false,
            categories: None,
        }
    }
    /// A logarithmic axis with automatic range.
    pub fn log(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            range: None,
            log: true,
            categories: None,
        }
    }
    /// A categorical axis: `names[i]` labels the value `i`, the range is `(-0.5, n - 0.5)`.
    pub fn categories(label: impl Into<String>, names: Vec<String>) -> Self {
        let n = names.len() as f64;
        Axis {
            label: label.into(),
            range: Some((-0.5, n - 0.5)),
            log: false,
            categories: Some(names),
        }
    }
    /// Fixes the range to `[min, max]`.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.range = Some((min, max));
        self
    }
}

/// A straight reference line across a panel, e.g. a value of the paper's table 1, with
/// an optional label written beside it. Drawn thin and dashed.
#[derive(Clone, Debug, PartialEq)]
pub struct RefLine {
    /// `true`: the line `x = at`; `false`: the line `y = at`.
    pub vertical: bool,
    pub at: f64,
    pub label: Option<String>,
    pub color: Rgb,
}

impl RefLine {
    /// The vertical line `x = at`.
    pub fn vertical(at: f64, color: Rgb) -> Self {
        RefLine {
            vertical: true,
            at,
            label: None,
            color,
        }
    }
    /// The horizontal line `y = at`.
    pub fn horizontal(at: f64, color: Rgb) -> Self {
        RefLine {
            vertical: false,
            at,
            label: None,
            color,
        }
    }
    /// Sets the text written beside the line.
    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }
}

/// A text written centred at a point in axis units (e.g. the value in a cell of a
/// categorical map), in the tick font, drawn over the fills and under the series.
#[derive(Clone, Debug, PartialEq)]
pub struct TextMark {
    pub at: (f64, f64),
    pub text: String,
    pub color: Rgb,
}

/// One plot of a figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Panel letter written at the top-left corner, e.g. "(a)".
    pub letter: Option<String>,
    /// Title centred above the plot box.
    pub title: Option<String>,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub ref_lines: Vec<RefLine>,
    /// Draw a legend of the labelled series, in the corner with the least data.
    pub legend: bool,
    /// Same pixel length for one unit on both axes (for shape sections).
    pub equal_aspect: bool,
    /// Filled polygons under the series.
    pub fills: Vec<Fill>,
    /// Draw the axes, ticks and frame (default true; off for 3D views).
    pub axes: bool,
    pub colorbar: Option<ColorBar>,
    /// Texts at points, over the fills.
    pub texts: Vec<TextMark>,
}

impl Panel {
    /// An empty panel on these axes, without letter, title or legend.
    pub fn new(x: Axis, y: Axis) -> Self {
        Panel {
            letter: None,
            title: None,
            x,
            y,
            series: Vec::new(),
            ref_lines: Vec::new(),
            legend: false,
            equal_aspect: false,
            fills: Vec::new(),
            axes: true,
            colorbar: None,
            texts: Vec::new(),
        }
    }
    /// A legend panel: the key of `series` in a grid cell of its own, no axes. Each label
    /// is drawn once, in the style of its first series; unlabelled series are dropped and
    /// the points of the others are not drawn (the plan draws a panel without axes, with
    /// both ranges given and only labelled series without points, as its legend alone).
    pub fn key(series: impl IntoIterator<Item = Series>) -> Self {
        let mut panel = Panel::new(
            Axis::linear("").range(0.0, 1.0),
            Axis::linear("").range(0.0, 1.0),
        )
        .legend(true)
        .axes(false);
        for s in series {
            let Some(label) = &s.label else { continue };
            if panel.series.iter().any(|k| k.label.as_ref() == Some(label)) {
                continue;
            }
            panel.series.push(Series {
                points: Vec::new(),
                ..s
            });
        }
        panel
    }
    /// Sets the panel letter, e.g. "(a)".
    pub fn letter(mut self, letter: impl Into<String>) -> Self {
        self.letter = Some(letter.into());
        self
    }
    /// Sets the panel title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }
    /// Adds a series.
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
    /// Adds a reference line.
    pub fn ref_line(mut self, line: RefLine) -> Self {
        self.ref_lines.push(line);
        self
    }
    /// Turns the legend on or off.
    pub fn legend(mut self, on: bool) -> Self {
        self.legend = on;
        self
    }
    /// Turns equal axis scales on or off.
    pub fn equal_aspect(mut self, on: bool) -> Self {
        self.equal_aspect = on;
        self
    }
    /// Adds a filled polygon.
    pub fn fill(mut self, fill: Fill) -> Self {
        self.fills.push(fill);
        self
    }
    /// Turns the axes, ticks and frame on or off.
    pub fn axes(mut self, on: bool) -> Self {
        self.axes = on;
        self
    }
    /// Adds a text centred at `at` (axis units).
    pub fn text(mut self, at: (f64, f64), text: impl Into<String>, color: Rgb) -> Self {
        self.texts.push(TextMark {
            at,
            text: text.into(),
            color,
        });
        self
    }
    /// Sets the colour bar.
    pub fn colorbar(mut self, bar: ColorBar) -> Self {
        self.colorbar = Some(bar);
        self
    }
}

/// A grid of panels, written by [`render`].
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title written across the top.
    pub title: Option<String>,
    /// A note in small grey text under the panels (e.g. what was reproduced, with
    /// which resolution); wrapped to the figure width.
    pub caption_note: Option<String>,
    pub rows: usize,
    pub cols: usize,
    /// Panels in reading order (row by row); at most `rows * cols`, cells left over
    /// stay white.
    pub panels: Vec<Panel>,
    /// Size of one grid cell in pixels, `(width, height)`.
    pub panel_size: (u32, u32),
}

/// Default size of one panel cell, in pixels.
pub const DEFAULT_PANEL_SIZE: (u32, u32) = (480, 360);

impl Figure {
    /// An empty `rows` x `cols` grid with cells of [`DEFAULT_PANEL_SIZE`].
    pub fn new(rows: usize, cols: usize) -> Self {
        Figure {
            title: None,
            caption_note: None,
            rows,
            cols,
            panels: Vec::new(),
            panel_size: DEFAULT_PANEL_SIZE,
        }
    }
    /// A 1 x 1 figure holding `panel`.
    pub fn single(panel: Panel) -> Self {
        Self::new(1, 1).panel(panel)
    }
    /// Sets the title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }
    /// Sets the note under the panels.
    pub fn caption_note(mut self, note: impl Into<String>) -> Self {
        self.caption_note = Some(note.into());
        self
    }
    /// Adds the next panel.
    pub fn panel(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }
    /// Sets the cell size in pixels.
    pub fn panel_size(mut self, width: u32, height: u32) -> Self {
        self.panel_size = (width, height);
        self
    }
    /// Size of the whole picture in pixels, `(width, height)`: the grid plus the title
    /// and note strips.
    pub fn pixel_size(&self) -> (u32, u32) {
        layout::FigureLayout::new(self).size
    }
}

/// A series with data beyond a panel's axis range: its line drawn clipped at the frame,
/// its points outside left out ([`render`] returns every one).
#[derive(Clone, Debug, PartialEq)]
pub struct Clipped {
    /// The panel's index (0-based, in `Figure::panels`) and its letter.
    pub panel: usize,
    pub letter: Option<String>,
    /// The series' label (`series K` for an unlabelled one, K its index in the panel).
    pub series: String,
    /// "x" or "y".
    pub axis: &'static str,
    /// The smallest and largest of the series' values on that axis.
    pub data: (f64, f64),
    /// The axis range the panel was drawn with.
    pub range: (f64, f64),
}

impl std::fmt::Display for Clipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let panel = self
            .letter
            .clone()
            .unwrap_or_else(|| format!("panel {}", self.panel));
        write!(
            f,
            "{panel}: {} spans {} = {:.4} to {:.4}, beyond the {} range [{:.4}, {:.4}]",
            self.series, self.axis, self.data.0, self.data.1, self.axis, self.range.0, self.range.1
        )
    }
}

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The panel at this index (0-based, in `Figure::panels`) has no point to draw.
    #[error("panel {panel} (0-based) has no data point that can be drawn")]
    EmptyPanel { panel: usize },
    /// An axis range is unusable.
    #[error("panel {panel} (0-based), {axis} axis: {reason}")]
    BadAxis {
        panel: usize,
        axis: &'static str,
        reason: String,
    },
    /// The grid cannot hold the panels, or has no pixel.
    #[error("figure layout: {0}")]
    Layout(String),
    /// An output path is unusable (e.g. a PNG path not ending in `.png`).
    #[error("{}: {reason}", file.display())]
    Path { file: PathBuf, reason: String },
    /// A parent directory could not be created.
    #[error("cannot create directory {}: {source}", dir.display())]
    CreateDir {
        dir: PathBuf,
        source: std::io::Error,
    },
    /// Drawing or encoding failed; the cause is the backend's message.
    #[error("cannot write {}: {cause}", file.display())]
    Draw { file: PathBuf, cause: String },
    /// The embedded font could not be registered.
    #[error("embedded font: {0}")]
    Font(String),
}
