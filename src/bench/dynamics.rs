//! `rbcflow bench dynamics`: cost of one right-hand-side evaluation of each model (paper
//! defaults, lambda = 0.4, simple shear Ca = 0.5, discocyte with its axis along y), and of
//! the Stokes operator assembly alone for the same geometry, per level. One accepted
//! Bogacki-Shampine step costs three evaluations (FSAL), plus rejections.
//!
//! The linearly implicit scheme (ROS2) costs two evaluations per accepted step, one
//! factorisation of `W = I - gamma h J` per attempt, and one linearisation `J` every
//! `jacobian_every` steps; as in the scheme, the linearisation reuses the Stokes operator
//! of the evaluation at its state, and the evaluations precondition their tension solve
//! with the Schur complement of the last `J` ([`EvaluationHints`]). Here `J` is taken at
//! the initial state `y0` and the evaluation at `y1 = y0 + 0.2 F(y0)`, two default maximal
//! steps (0.1 t*) away, where a `J` of age two is used on average.
//!
//! Each model runs with the Stokes numerics a scene of it gets by default
//! ([`NumericsSection::resolve`]: GMRES for the capsule models, LU for the other two, the
//! volume deflation on).
//!
//! Record fields: `level`, `model`, `control_points`, `evaluation_s` (at `y1`, preconditioned
//! by `J(y0)`; median of `repeats`), `evaluation_plain_s` (at `y0`, no hints: the explicit
//! scheme's evaluation), `stokes_assembly_s` (one `StokesSolver::operator`, the assembly
//! alone, not factorised; before 2026-12-17 (fifth session) with its LU),
//! `step_s_estimate` (3 plain evaluations), `linearize_s` ([`Model::linearize_with`] the
//! operator and the bilayer velocity of the evaluation at `y0`, as a run passes them),
//! `factor_s` (LU of `W`), `implicit_step_s_estimate` (2 evaluations + 1 factorisation +
//! `linearize_s / 4`), `tension_iterations` and `tension_mobility_calls` (incompressible
//! bilayers, at `y1`, preconditioned), `tension_iterations_plain` (at `y0`, unpreconditioned),
//! `markers_step_s` (advancing the three bilayer markers of a scene run by one step of
//! 0.1 t* on this state, [`crate::observe::tracer::LayerMarkers`], median of 20),
//! `peak_mem_mb` (peak resident memory of the process so far), `repeats`.

use serde_json::{json, Value};

use super::{check_level, median_time, peak_mem_mb, BenchError};
use crate::model::{EvaluationHints, Model, ModelKind, ModelParams};
use crate::observe::tracer::LayerMarkers;
use crate::scene::NumericsSection;
use crate::shapes::{Axis, ShapeKind, ShapeSpec};
use crate::stokes::{BackgroundFlow, StokesSolver};

/// Levels accepted by the benchmark.
pub const LEVELS: (usize, usize) = (1, 4);

/// Runs the benchmark at each level for the four models.
pub fn run(levels: &[usize]) -> Result<Vec<Value>, BenchError> {
    let mut out = Vec::new();
    for &level in levels {
        check_level(level, LEVELS)?;
        let spec = ShapeSpec {
            kind: ShapeKind::Biconcave,
            axis: Axis::Y,
            level,
        };
        let shape = spec.build()?;
        let repeats = if level <= 2 { 3 } else { 1 };
        // The Stokes numerics a scene of each model runs with by default.
        let scene_stokes = |kind: ModelKind| {
            NumericsSection::default()
                .resolve(kind)
                .map(|n| n.stokes)
                .map_err(|e| BenchError::Scene(Box::new(e)))
        };
        // The assembly alone: a capsule's numerics (GMRES) do not factorise the operator.
        let solver = StokesSolver::new(&shape.surface, scene_stokes(ModelKind::Capsule)?)?;
        let (assembly, op) = median_time(repeats, || solver.operator(&shape.control, 0.4));
        drop(op?);
        for kind in [
            ModelKind::Vesicle,
            ModelKind::Capsule,
            ModelKind::VesicleCapsule,
            ModelKind::CapsuleCapsule,
        ] {
            let mut params = ModelParams::paper(kind);
            params.viscosity_ratio = 0.4;
            let model = Model::new(
                params,
                BackgroundFlow::Shear { rate: 0.5 },
                &shape.surface,
                &spec,
                &shape.control,
                scene_stokes(kind)?,
            )?;
            let state = model.initial_state(&shape.control);
            let (plain_s, ev) = median_time(repeats, || model.evaluate(&state));
            let ev = ev?;
            let keep = EvaluationHints {
                keep_operator: true,
                ..EvaluationHints::default()
            };
            let op = model.evaluate_with(&state, keep)?.take_operator();
            let (lin_s, lin) = median_time(repeats, || {
                model.linearize_with(&state, Some(&ev.bilayer_velocity), op.as_deref())
            });
            drop(op);
            let lin = lin?;
            let (factor_s, _) = median_time(repeats, || lin.factor(0.1));
            let y1: Vec<f64> = state
                .flatten()
                .iter()
                .zip(&ev.rate)
                .map(|(y, f)| y + 0.2 * f)
                .collect();
            let near = model.unflatten(&y1)?;
            let hints = EvaluationHints {
                linearization: Some(&lin),
                keep_operator: false,
            };
            let (secs, ev1) = median_time(repeats, || model.evaluate_with(&near, hints));
            let ev1 = ev1?;
            let markers_s = {
                let m = LayerMarkers::at_vertices(shape.surface.mesh(), &[0, 1, 2]);
                median_time(20, || {
                    let mut m = m.clone();
                    m.advance(&shape.surface, 0.0, &state.positions, &ev.bilayer_velocity);
                    m.advance(&shape.surface, 0.1, &state.positions, &ev.bilayer_velocity);
                    m
                })
                .0
            };
            out.push(json!({
                "level": level,
                "model": kind,
                "control_points": shape.surface.n_control_points(),
                "evaluation_s": secs,
                "evaluation_plain_s": plain_s,
                "stokes_assembly_s": assembly,
                "step_s_estimate": 3.0 * plain_s,
                "linearize_s": lin_s,
                "factor_s": factor_s,
                "implicit_step_s_estimate": 2.0 * secs + factor_s + lin_s / 4.0,
                "tension_iterations": ev1.tension_report.map(|r| r.iterations),
                "tension_mobility_calls": ev1.tension_report.map(|r| r.mobility_calls),
                "tension_iterations_plain": ev.tension_report.map(|r| r.iterations),
                "markers_step_s": markers_s,
                "peak_mem_mb": peak_mem_mb(),
                "repeats": repeats,
            }));
        }
    }
    Ok(out)
}
