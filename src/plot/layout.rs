//! Pixel geometry of a figure: the title and note strips, the grid cells, and the plot
//! box inside a cell. One source of truth for the renderer (and the tests that look for
//! pixels at given data coordinates).

use plotters::style::{IntoFont, TextStyle};

use super::{font, Figure};

/// Font sizes (pixels) of the figure texts.
pub(crate) mod text {
    pub const TITLE: f64 = 22.0;
    pub const PANEL_TITLE: f64 = 17.0;
    pub const LETTER: f64 = 19.0;
    pub const AXIS_LABEL: f64 = 18.0;
    pub const TICK: f64 = 15.0;
    pub const LEGEND: f64 = 15.0;
    pub const REF_LABEL: f64 = 13.0;
    pub const NOTE: f64 = 14.0;
}

/// Height of the title strip when the figure has a title.
const TITLE_STRIP: u32 = 40;
/// The smallest title font size a long title is shrunk to.
const MIN_TITLE: f64 = 13.0;
/// Line height and padding of the note strip.
const NOTE_LINE: u32 = 19;
const NOTE_PAD: u32 = 12;

/// Margins of the plot box inside a cell (besides the label areas).
pub(crate) const CELL_TOP: u32 = 34;
pub(crate) const CELL_RIGHT: u32 = 20;
pub(crate) const CELL_LEFT: u32 = 6;
pub(crate) const CELL_BOTTOM: u32 = 4;
/// Height of the x tick-label and axis-label area under the box.
pub(crate) const X_LABEL_AREA: u32 = 56;
/// Smallest width of the y tick-label and axis-label area left of the box.
pub(crate) const Y_LABEL_AREA_MIN: u32 = 64;
/// Length of major and minor ticks (outward).
pub(crate) const MAJOR_TICK: i32 = 6;
pub(crate) const MINOR_TICK: i32 = 3;

/// Width in pixels of `s` in the embedded font at `size` (the font is registered on
/// the way; if that failed, a rough 0.6 em per character).
pub(crate) fn text_width(s: &str, size: f64) -> u32 {
    let fallback = (0.6 * size * s.chars().count() as f64) as u32;
    if font::ensure_registered().is_err() {
        return fallback;
    }
    let style: TextStyle = (font::FAMILY, size).into_font().into();
    style.font.box_size(s).map(|(w, _)| w).unwrap_or(fallback)
}

/// The figure-level strips and the size of the picture.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FigureLayout {
    pub size: (u32, u32),
    pub title_height: u32,
    /// Font size of the title: [`text::TITLE`], or smaller so that a long title fits
    /// the width (not below [`MIN_TITLE`]).
    pub title_size: f64,
    /// The caption note broken into lines that fit the width.
    pub note_lines: Vec<String>,
}

impl FigureLayout {
    pub fn new(fig: &Figure) -> Self {
        let width = fig.cols as u32 * fig.panel_size.0;
        let title_height = if fig.title.is_some() { TITLE_STRIP } else { 0 };
        let title_size = fig
            .title
            .as_deref()
            .map(|t| fitted_size(t, width.saturating_sub(2 * NOTE_PAD), text::TITLE))
            .unwrap_or(text::TITLE);
        let note_lines = fig
            .caption_note
            .as_deref()
            .map(|n| wrap(n, width.saturating_sub(2 * NOTE_PAD), text::NOTE))
            .unwrap_or_default();
        let note_height = if note_lines.is_empty() {
            0
        } else {
            note_lines.len() as u32 * NOTE_LINE + NOTE_PAD
        };
        let height = title_height + fig.rows as u32 * fig.panel_size.1 + note_height;
        FigureLayout {
            size: (width, height),
            title_height,
            title_size,
            note_lines,
        }
    }

    /// Top-left corner and size of the grid cell of panel `index`.
    pub fn cell(&self, fig: &Figure, index: usize) -> ((i32, i32), (u32, u32)) {
        let (w, h) = fig.panel_size;
        let (row, col) = ((index / fig.cols) as u32, (index % fig.cols) as u32);
        (
            ((col * w) as i32, (self.title_height + row * h) as i32),
            (w, h),
        )
    }

    /// Baseline-ish position (top of the text) of note line `i`.
    pub fn note_line_pos(&self, fig: &Figure, i: usize) -> (i32, i32) {
        let top = self.title_height + fig.rows as u32 * fig.panel_size.1 + NOTE_PAD / 2;
        (NOTE_PAD as i32, (top + i as u32 * NOTE_LINE) as i32)
    }
}

/// The plot box of a cell: `(x0, y0)` top-left and `(width, height)`, for a y label
/// area `y_label_area` pixels wide.
pub(crate) fn plot_box(
    cell: ((i32, i32), (u32, u32)),
    y_label_area: u32,
) -> ((i32, i32), (u32, u32)) {
    let ((cx, cy), (w, h)) = cell;
    let x0 = cx + (CELL_LEFT + y_label_area) as i32;
    let y0 = cy + CELL_TOP as i32;
    let width = w.saturating_sub(CELL_LEFT + y_label_area + CELL_RIGHT);
    let height = h.saturating_sub(CELL_TOP + X_LABEL_AREA + CELL_BOTTOM);
    ((x0, y0), (width, height))
}

/// The largest font size up to `size`, in steps of half a pixel, at which `s` is at most
/// `width` pixels wide; [`MIN_TITLE`] if none is.
fn fitted_size(s: &str, width: u32, size: f64) -> f64 {
    let mut f = size;
    while f > MIN_TITLE && text_width(s, f) > width {
        f -= 0.5;
    }
    f.max(MIN_TITLE)
}

/// Greedy word wrap of `s` to lines at most `width` pixels wide at `size`.
fn wrap(s: &str, width: u32, size: f64) -> Vec<String> {
    let mut lines = Vec::new();
    for paragraph in s.lines() {
        let mut line = String::new();
        for word in paragraph.split_whitespace() {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if !line.is_empty() && text_width(&candidate, size) > width {
                lines.push(std::mem::replace(&mut line, word.to_string()));
            } else {
                line = candidate;
            }
        }
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_title_is_shrunk_to_fit_and_a_short_one_is_not() {
        let short = "Figure 9";
        assert_eq!(fitted_size(short, 760, text::TITLE), text::TITLE);
        let long =
            "Tank-treading frequency against shear rate, eta_ext = 28.9 mPa s (paper figure 20)";
        assert!(
            text_width(long, text::TITLE) > 736,
            "the example must overflow"
        );
        let f = fitted_size(long, 736, text::TITLE);
        assert!((MIN_TITLE..text::TITLE).contains(&f));
        assert!(text_width(long, f) <= 736);
        // Half a pixel larger would not fit: the largest size that does.
        assert!(f == text::TITLE || text_width(long, f + 0.5) > 736);
        // A title that cannot fit at all stops at the floor.
        assert_eq!(fitted_size(&long.repeat(4), 736, text::TITLE), MIN_TITLE);
    }
}
