//! Figure 1 of the paper: the four membrane models (see [`super::fig01_models`]).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;

use super::{INK, MUTED};
use crate::plot::canvas::{Canvas, Part, Res};
use crate::plot::output::Picture;
use crate::plot::{colors, Rgb};

/// Cell size of figure 1 and its scale (pixels per world unit).
const MODEL_CELL: (u32, u32) = (480, 340);
const MODEL_SCALE: f64 = 48.0;

/// What a model's outer layer (the lipid bilayer, or the single layer) is.
#[derive(Clone, Copy, PartialEq)]
enum Outer {
    /// Fluid and incompressible (projection): tension f^γ.
    Fluid,
    /// Elastic (a capsule): in-plane force f^e∥.
    Elastic,
}

struct Model {
    letter: &'static str,
    name: &'static str,
    color: Rgb,
    outer: Outer,
    /// A separate cytoskeleton under the bilayer (double-layer models).
    cytoskeleton: bool,
    lines: [&'static str; 2],
}

const MODELS: [Model; 4] = [
    Model {
        letter: "(a)",
        name: "Vesicle",
        color: colors::VESICLE,
        outer: Outer::Fluid,
        cytoskeleton: false,
        lines: [
            "single layer: the lipid bilayer (BL),",
            "fluid and incompressible, with bending",
        ],
    },
    Model {
        letter: "(b)",
        name: "Capsule",
        color: colors::CAPSULE,
        outer: Outer::Elastic,
        cytoskeleton: false,
        lines: [
            "single elastic layer: in-plane elasticity",
            "(Skalak) and bending",
        ],
    },
    Model {
        letter: "(c)",
        name: "Vesicle-capsule",
        color: colors::VESICLE_CAPSULE,
        outer: Outer::Fluid,
        cytoskeleton: true,
        lines: [
            "BL: fluid, incompressible, bending",
            "SC: elastic (Skalak); friction at the junctions",
        ],
    },
    Model {
        letter: "(d)",
        name: "Capsule-capsule",
        color: colors::CAPSULE_CAPSULE,
        outer: Outer::Elastic,
        cytoskeleton: true,
        lines: [
            "BL: capsule, Gₛ ≈ 0, high area modulus, bending",
            "SC: elastic (Skalak); friction at the junctions",
        ],
    },
];

pub(super) struct Models;

impl Picture for Models {
    fn size(&self) -> (u32, u32) {
        (2 * MODEL_CELL.0, 2 * MODEL_CELL.1)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Res<DB> {
        for (i, m) in MODELS.iter().enumerate() {
            let (col, row) = ((i % 2) as f64, (i / 2) as f64);
            let origin = (
                col * f64::from(MODEL_CELL.0),
                (row + 1.0) * f64::from(MODEL_CELL.1),
            );
            draw_model(
                &Canvas {
                    area: root,
                    origin,
                    scale: MODEL_SCALE,
                },
                m,
            )?;
        }
        // Thin separators between the cells.
        let (w, h) = self.size();
        let grey = RGBColor(210, 210, 210);
        root.draw(&PathElement::new(
            vec![((w / 2) as i32, 10), ((w / 2) as i32, h as i32 - 10)],
            grey,
        ))?;
        root.draw(&PathElement::new(
            vec![(10, (h / 2) as i32), (w as i32 - 10, (h / 2) as i32)],
            grey,
        ))
    }
}

/// The membrane patch: an arc of radius `ARC_R` about `ARC_C`; `s` is the arc length
/// from its top, `d` the offset along the outward normal.
const ARC_C: (f64, f64) = (5.0, -15.2);
const ARC_R: f64 = 19.0;
const S_MAX: f64 = 4.0;

fn on_arc(s: f64, d: f64) -> (f64, f64) {
    let a = s / ARC_R;
    (
        ARC_C.0 + (ARC_R + d) * a.sin(),
        ARC_C.1 + (ARC_R + d) * a.cos(),
    )
}

/// Offsets of the layers: the outer layer (or only layer) and the cytoskeleton.
const D_BL_DOUBLE: f64 = 0.32;
const D_SC: f64 = -0.5;
/// Half thickness of the drawn bilayer (head centres).
const LEAFLET: f64 = 0.18;

fn draw_model<DB: DrawingBackend>(cv: &Canvas<DB>, m: &Model) -> Res<DB> {
    let color: RGBColor = m.color.into();
    let top = f64::from(MODEL_CELL.1) / MODEL_SCALE;
    cv.label((0.2, top - 0.3), m.letter, 19.0, INK, HPos::Left)?;
    cv.label((1.0, top - 0.3), m.name, 19.0, color, HPos::Left)?;
    cv.label((9.8, top - 0.95), "outer fluid", 13.0, MUTED, HPos::Right)?;
    cv.label((9.8, 1.9), "cytoplasm", 13.0, MUTED, HPos::Right)?;

    let single_elastic = m.outer == Outer::Elastic && !m.cytoskeleton;
    let d_out = if m.cytoskeleton { D_BL_DOUBLE } else { 0.0 };
    let out_top = if single_elastic {
        d_out + 0.1
    } else {
        d_out + LEAFLET + 0.06
    };
    if single_elastic {
        spring_layer(cv, d_out, color)?;
    } else {
        bilayer(cv, d_out, color)?;
        cv.label(on_arc(-S_MAX - 0.15, d_out), "BL", 14.0, color, HPos::Right)?;
    }
    if m.cytoskeleton {
        junctions(cv, d_out - LEAFLET, D_SC, color)?;
        spring_layer(cv, D_SC, color)?;
        cv.label(on_arc(-S_MAX - 0.15, D_SC), "SC", 14.0, color, HPos::Right)?;
    }

    // Forces on the outer layer: bending (normal) and tension or in-plane elasticity.
    let (s_n, s_t) = (-3.4, -1.0);
    cv.arrow(
        on_arc(s_n, out_top + 0.05),
        on_arc(s_n, out_top + 1.25),
        INK,
        2,
        11.0,
    )?;
    cv.text(
        on_arc(s_n + 0.22, out_top + 1.05),
        &f_sup("e⊥"),
        17.0,
        INK,
        HPos::Left,
    )?;
    let d_t = out_top + 0.42;
    match m.outer {
        Outer::Fluid => {
            cv.arrow(
                on_arc(s_t - 0.15, d_t),
                on_arc(s_t - 1.25, d_t),
                INK,
                2,
                11.0,
            )?;
            cv.arrow(
                on_arc(s_t + 0.15, d_t),
                on_arc(s_t + 1.25, d_t),
                INK,
                2,
                11.0,
            )?;
            cv.text(
                on_arc(s_t, d_t + 0.42),
                &f_sup("γ"),
                17.0,
                INK,
                HPos::Center,
            )?;
        }
        Outer::Elastic => {
            cv.arrow(on_arc(s_t - 1.1, d_t), on_arc(s_t + 1.1, d_t), INK, 2, 11.0)?;
            cv.text(
                on_arc(s_t, d_t + 0.42),
                &f_sup("e∥"),
                17.0,
                INK,
                HPos::Center,
            )?;
        }
    }
    if m.cytoskeleton {
        let d_f = D_SC - 0.42;
        cv.arrow(on_arc(s_t - 1.1, d_f), on_arc(s_t + 1.1, d_f), INK, 2, 11.0)?;
        cv.text(
            on_arc(s_t, d_f - 0.42),
            &f_sup("e∥"),
            17.0,
            INK,
            HPos::Center,
        )?;
        // Sliding: the two layers move at different tangential velocities.
        let s_v = 1.55;
        let grey = RGBColor(120, 120, 120);
        cv.arrow(on_arc(s_v, d_t), on_arc(s_v + 2.1, d_t), grey, 2, 11.0)?;
        cv.text(
            on_arc(s_v + 1.05, d_t + 0.42),
            &v_sup("BL"),
            17.0,
            grey,
            HPos::Center,
        )?;
        cv.arrow(on_arc(s_v, d_f), on_arc(s_v + 1.1, d_f), grey, 2, 11.0)?;
        cv.text(
            on_arc(s_v + 0.55, d_f - 0.42),
            &v_sup("SC"),
            17.0,
            grey,
            HPos::Center,
        )?;
    }

    let mut y = 1.05;
    for line in m.lines {
        cv.label((0.35, y), line, 14.0, color, HPos::Left)?;
        y -= 0.42;
    }
    if m.cytoskeleton {
        let parts = [
            Part::Plain("sliding: "),
            Part::Bold("v"),
            Part::Sup("BL"),
            Part::Plain(" ≠ "),
            Part::Bold("v"),
            Part::Sup("SC"),
        ];
        cv.text((0.35, y), &parts, 14.0, color, HPos::Left)?;
    }
    Ok(())
}

/// "f" in bold with superscript `sup`.
fn f_sup(sup: &str) -> [Part<'_>; 2] {
    [Part::Bold("f"), Part::Sup(sup)]
}

/// "v" in bold with superscript `sup`.
fn v_sup(sup: &str) -> [Part<'_>; 2] {
    [Part::Bold("v"), Part::Sup(sup)]
}

/// A lipid bilayer centred on offset `d`: two leaflets of head dots with their tails
/// pointing to the mid-plane.
fn bilayer<DB: DrawingBackend>(cv: &Canvas<DB>, d: f64, color: RGBColor) -> Res<DB> {
    let n = (2.0 * S_MAX / 0.24).round() as i32;
    for k in 0..=n {
        let s = -S_MAX + 2.0 * S_MAX * f64::from(k) / f64::from(n);
        for side in [1.0, -1.0] {
            let head = d + side * LEAFLET;
            let tail_end = d + side * 0.035;
            for ds in [-0.035, 0.035] {
                cv.line(&[on_arc(s + ds, head), on_arc(s + ds, tail_end)], color, 1)?;
            }
            cv.dot(on_arc(s, head), 4, color)?;
        }
    }
    Ok(())
}

/// An elastic layer at offset `d`: a zigzag spring with junction nodes every 0.8.
fn spring_layer<DB: DrawingBackend>(cv: &Canvas<DB>, d: f64, color: RGBColor) -> Res<DB> {
    const STEP: f64 = 0.1;
    let n = (2.0 * S_MAX / STEP).round() as i32;
    let pts: Vec<(f64, f64)> = (0..=n)
        .map(|k| {
            let amp = match k % 8 {
                0 => 0.0,
                r if r % 2 == 1 => 0.1,
                _ => -0.1,
            };
            on_arc(-S_MAX + f64::from(k) * STEP, d + amp)
        })
        .collect();
    cv.line(&pts, color, 2)?;
    for k in (0..=n).step_by(8) {
        cv.dot(on_arc(-S_MAX + f64::from(k) * STEP, d), 5, color)?;
    }
    Ok(())
}

/// Junction links (dashed) from the cytoskeleton nodes at `d_sc` up to the inner
/// leaflet at `d_inner`.
fn junctions<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    d_inner: f64,
    d_sc: f64,
    color: RGBColor,
) -> Res<DB> {
    let n = (2.0 * S_MAX / 0.8).round() as i32;
    for k in 0..=n {
        let s = -S_MAX + f64::from(k) * 0.8;
        cv.dashed(&[on_arc(s, d_sc), on_arc(s, d_inner)], color, 1, 3, 3)?;
    }
    Ok(())
}
