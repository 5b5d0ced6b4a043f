//! Figure 8 of the paper: the shear-flow frame and the angles θ, φ (see
//! [`super::fig08_shear_frame`]).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;

use super::{INK, MUTED};
use crate::plot::canvas::{Canvas, Part, Res};
use crate::plot::output::Picture;

const FRAME_SIZE: (u32, u32) = (800, 565);
const FRAME_SCALE: f64 = 100.0;
/// Pixel of the world origin.
const FRAME_ORIGIN: (f64, f64) = (500.0, 320.0);
/// Oblique view: the shear plane (x, y) is the page, drawn true to scale (so θ is seen
/// at its true size); z recedes towards the lower left, foreshortened by `Z_DEPTH`.
const Z_ANGLE: f64 = 215.0 * std::f64::consts::PI / 180.0;
const Z_DEPTH: f64 = 0.55;
const THETA: f64 = 35.0 * std::f64::consts::PI / 180.0;
const PHI: f64 = 55.0 * std::f64::consts::PI / 180.0;

type V3 = [f64; 3];

/// Oblique (cabinet) projection of a 3D point on the drawing plane.
fn proj(p: V3) -> (f64, f64) {
    (
        p[0] + Z_DEPTH * Z_ANGLE.cos() * p[2],
        p[1] + Z_DEPTH * Z_ANGLE.sin() * p[2],
    )
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn mul(k: f64, a: V3) -> V3 {
    [k * a[0], k * a[1], k * a[2]]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(super) struct ShearFrame;

impl Picture for ShearFrame {
    fn size(&self) -> (u32, u32) {
        FRAME_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Res<DB> {
        let cv = Canvas {
            area: root,
            origin: FRAME_ORIGIN,
            scale: FRAME_SCALE,
        };
        let p = |v: V3| proj(v);
        let path = |pts: &[V3]| pts.iter().map(|&v| proj(v)).collect::<Vec<_>>();

        // The shear plane z = 0, as a pale patch.
        let patch = path(&[
            [-4.75, -2.2, 0.0],
            [2.7, -2.2, 0.0],
            [2.7, 2.3, 0.0],
            [-4.75, 2.3, 0.0],
            [-4.75, -2.2, 0.0],
        ]);
        cv.fill(&patch, RGBColor(244, 244, 244))?;
        cv.line(&patch, RGBColor(200, 200, 200), 1)?;
        cv.label(
            p([2.6, -2.05, 0.0]),
            "shear plane (x, y)",
            14.0,
            MUTED,
            HPos::Right,
        )?;

        // Velocity profile v = γ̇ y e_x at x = x0.
        let x0 = -3.4;
        let k = 0.7;
        cv.line(&path(&[[x0, -1.85, 0.0], [x0, 1.85, 0.0]]), INK, 1)?;
        cv.line(
            &path(&[[x0 - 1.6 * k, -1.6, 0.0], [x0 + 1.6 * k, 1.6, 0.0]]),
            INK,
            1,
        )?;
        for y in [-1.6, -0.8, 0.8, 1.6] {
            cv.arrow(p([x0, y, 0.0]), p([x0 + k * y, y, 0.0]), INK, 2, 10.0)?;
        }
        let profile = [
            Part::Bold("v"),
            Part::Plain(" = "),
            Part::Dotted("γ"),
            Part::Plain(" y "),
            Part::Bold("e"),
            Part::Sub("x"),
        ];
        cv.text(p([x0, 2.05, 0.0]), &profile, 19.0, INK, HPos::Center)?;

        // Flow frame.
        let axes: [(V3, &str, &str); 3] = [
            ([2.4, 0.0, 0.0], "x", "flow"),
            ([0.0, 2.35, 0.0], "y", "velocity gradient"),
            ([0.0, 0.0, 2.5], "z", "vorticity"),
        ];
        for (tip, name, role) in axes {
            cv.arrow(p([0.0; 3]), p(tip), INK, 2, 13.0)?;
            let (u, v) = p(add(tip, mul(0.12, tip)));
            cv.label((u, v + 0.05), name, 21.0, INK, HPos::Center)?;
            cv.label((u, v - 0.2), role, 14.0, MUTED, HPos::Center)?;
        }

        // The cell: a disc of radius 1.05 about its symmetry axis Z at (θ, φ). Its
        // in-plane axes X and Y are left out: in this view they fall onto x and y.
        let z_dir: V3 = [-PHI.sin() * THETA.sin(), PHI.sin() * THETA.cos(), PHI.cos()];
        let x_dir: V3 = [THETA.cos(), THETA.sin(), 0.0];
        let y_dir = cross(z_dir, x_dir);
        let ring = |r: f64, lift: f64| -> Vec<(f64, f64)> {
            (0..=96)
                .map(|i| f64::from(i) * std::f64::consts::TAU / 96.0)
                .map(|t| {
                    p(add(
                        mul(lift, z_dir),
                        add(mul(r * t.cos(), x_dir), mul(r * t.sin(), y_dir)),
                    ))
                })
                .collect()
        };
        let rim = ring(1.05, 0.0);
        cv.area.draw(&Polygon::new(
            rim.iter().map(|&q| cv.px(q)).collect::<Vec<_>>(),
            RGBColor(205, 205, 205).mix(0.55).filled(),
        ))?;
        cv.line(&rim, RGBColor(60, 60, 60), 2)?;
        cv.dashed(&ring(0.45, 0.0), RGBColor(90, 90, 90), 1, 5, 4)?;
        let cell_ink = RGBColor(70, 70, 70);
        cv.arrow(p([0.0; 3]), p(mul(1.9, z_dir)), cell_ink, 2, 12.0)?;
        cv.label(p(mul(2.08, z_dir)), "Z", 20.0, cell_ink, HPos::Center)?;
        let (u, v) = p(mul(2.08, z_dir));
        cv.label(
            (u + 0.12, v + 0.26),
            "symmetry axis",
            14.0,
            MUTED,
            HPos::Right,
        )?;

        // Projection of Z onto the shear plane, and the angles.
        let z_tip = mul(1.9, z_dir);
        let z_proj = [z_tip[0], z_tip[1], 0.0];
        cv.dashed(&path(&[[0.0; 3], z_proj]), INK, 2, 7, 5)?;
        cv.dashed(&path(&[z_tip, z_proj]), MUTED, 1, 3, 3)?;
        let theta_arc: Vec<V3> = (0..=30)
            .map(|i| THETA * f64::from(i) / 30.0)
            .map(|t| [-0.8 * t.sin(), 0.8 * t.cos(), 0.0])
            .collect();
        cv.line(&path(&theta_arc), INK, 2)?;
        let mid = THETA / 2.0;
        cv.label(
            p([-1.02 * mid.sin(), 1.02 * mid.cos(), 0.0]),
            "θ",
            21.0,
            INK,
            HPos::Center,
        )?;
        let in_plane: V3 = [-THETA.sin(), THETA.cos(), 0.0];
        let phi_arc: Vec<V3> = (0..=30)
            .map(|i| PHI * f64::from(i) / 30.0)
            .map(|t| {
                add(
                    mul(1.25 * t.cos(), [0.0, 0.0, 1.0]),
                    mul(1.25 * t.sin(), in_plane),
                )
            })
            .collect();
        cv.line(&path(&phi_arc), INK, 2)?;
        let mid = PHI / 2.0;
        let at = add(
            mul(1.5 * mid.cos(), [0.0, 0.0, 1.0]),
            mul(1.5 * mid.sin(), in_plane),
        );
        cv.label(p(at), "φ", 21.0, INK, HPos::Center)?;
        Ok(())
    }
}
