//! Drawing in world units on a pixel area, for the schematics: polylines, arrows, dots,
//! filled shapes and text with superscripts, subscripts and over-dots (the embedded
//! font has no bold or italic face: bold is drawn twice, one pixel apart).

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::layout::text_width;
use super::render::style;

pub(crate) type Res<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A piece of rich text.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Part<'s> {
    Plain(&'s str),
    /// Fake bold (vectors).
    Bold(&'s str),
    Sup(&'s str),
    Sub(&'s str),
    /// With a dot above (a time derivative, γ̇).
    Dotted(&'s str),
}

/// Size of superscripts and subscripts relative to the text.
const SCRIPT: f64 = 0.68;

/// World-to-pixel mapping: `origin` is the pixel of world (0, 0), `scale` pixels per
/// unit, world y upwards.
pub(crate) struct Canvas<'a, DB: DrawingBackend> {
    pub area: &'a DrawingArea<DB, Shift>,
    pub origin: (f64, f64),
    pub scale: f64,
}

impl<DB: DrawingBackend> Canvas<'_, DB> {
    /// The pixel of world point `p`.
    pub fn px(&self, p: (f64, f64)) -> (i32, i32) {
        (
            (self.origin.0 + self.scale * p.0).round() as i32,
            (self.origin.1 - self.scale * p.1).round() as i32,
        )
    }

    fn pxs(&self, pts: &[(f64, f64)]) -> Vec<(i32, i32)> {
        pts.iter().map(|&p| self.px(p)).collect()
    }

    /// A polyline `width` pixels wide.
    pub fn line(&self, pts: &[(f64, f64)], color: RGBColor, width: u32) -> Res<DB> {
        self.area
            .draw(&PathElement::new(self.pxs(pts), color.stroke_width(width)))
    }

    /// A dashed polyline (dash and gap in pixels).
    pub fn dashed(
        &self,
        pts: &[(f64, f64)],
        color: RGBColor,
        width: u32,
        dash: u32,
        gap: u32,
    ) -> Res<DB> {
        self.area.draw(&DashedPathElement::new(
            self.pxs(pts),
            dash,
            gap,
            color.stroke_width(width),
        ))
    }

    /// A filled polygon.
    pub fn fill(&self, pts: &[(f64, f64)], color: RGBColor) -> Res<DB> {
        self.area.draw(&Polygon::new(self.pxs(pts), color.filled()))
    }

    /// A dot of `radius` pixels.
    pub fn dot(&self, p: (f64, f64), radius: u32, color: RGBColor) -> Res<DB> {
        self.area
            .draw(&Circle::new(self.px(p), radius, color.filled()))
    }

    /// An arrow from `from` to `to`: a shaft `width` pixels wide and a filled head
    /// `head` pixels long.
    pub fn arrow(
        &self,
        from: (f64, f64),
        to: (f64, f64),
        color: RGBColor,
        width: u32,
        head: f64,
    ) -> Res<DB> {
        let (a, b) = (self.px(from), self.px(to));
        let (dx, dy) = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
        let len = dx.hypot(dy).max(1e-9);
        let (ux, uy) = (dx / len, dy / len);
        let base = (f64::from(b.0) - head * ux, f64::from(b.1) - head * uy);
        let half = 0.38 * head;
        let corner = |s: f64| {
            (
                (base.0 - s * half * uy).round() as i32,
                (base.1 + s * half * ux).round() as i32,
            )
        };
        let shaft_end = (
            (base.0 + 0.3 * head * ux).round() as i32,
            (base.1 + 0.3 * head * uy).round() as i32,
        );
        self.area.draw(&PathElement::new(
            vec![a, shaft_end],
            color.stroke_width(width),
        ))?;
        self.area.draw(&Polygon::new(
            vec![b, corner(1.0), corner(-1.0)],
            color.filled(),
        ))
    }

    /// Rich text at world point `p`, anchored horizontally by `h` and vertically centred
    /// on the text's middle (scripts raised or lowered from there).
    pub fn text(
        &self,
        p: (f64, f64),
        parts: &[Part],
        size: f64,
        color: RGBColor,
        h: HPos,
    ) -> Res<DB> {
        let widths: Vec<f64> = parts.iter().map(|&q| part_width(q, size)).collect();
        let total: f64 = widths.iter().sum();
        let (x, y) = self.px(p);
        let mut pen = f64::from(x)
            - match h {
                HPos::Left => 0.0,
                HPos::Center => total / 2.0,
                HPos::Right => total,
            };
        let left = Pos::new(HPos::Left, VPos::Center);
        for (&part, w) in parts.iter().zip(widths) {
            let at = |dy: f64| (pen.round() as i32, (f64::from(y) + dy).round() as i32);
            match part {
                Part::Plain(s) => {
                    self.area
                        .draw(&Text::new(s, at(0.0), style(size, color).pos(left)))?
                }
                Part::Bold(s) => {
                    for shift in [0, 1] {
                        let (ax, ay) = at(0.0);
                        self.area.draw(&Text::new(
                            s,
                            (ax + shift, ay),
                            style(size, color).pos(left),
                        ))?;
                    }
                }
                Part::Sup(s) => self.area.draw(&Text::new(
                    s,
                    at(-0.36 * size),
                    style(SCRIPT * size, color).pos(left),
                ))?,
                Part::Sub(s) => self.area.draw(&Text::new(
                    s,
                    at(0.26 * size),
                    style(SCRIPT * size, color).pos(left),
                ))?,
                Part::Dotted(s) => {
                    self.area
                        .draw(&Text::new(s, at(0.0), style(size, color).pos(left)))?;
                    let (ax, ay) = at(-0.56 * size);
                    let r = (0.08 * size).round().max(2.0) as u32;
                    self.area.draw(&Circle::new(
                        (ax + (w / 2.0).round() as i32, ay),
                        r,
                        color.filled(),
                    ))?;
                }
            }
            pen += w;
        }
        Ok(())
    }

    /// Plain text (one part).
    pub fn label(&self, p: (f64, f64), s: &str, size: f64, color: RGBColor, h: HPos) -> Res<DB> {
        self.text(p, &[Part::Plain(s)], size, color, h)
    }
}

/// Advance width of a part in pixels.
fn part_width(part: Part, size: f64) -> f64 {
    let w = |s: &str, size: f64| f64::from(text_width(s, size));
    match part {
        Part::Plain(s) | Part::Dotted(s) => w(s, size),
        Part::Bold(s) => w(s, size) + 1.0,
        Part::Sup(s) | Part::Sub(s) => w(s, SCRIPT * size) + 1.0,
    }
}
