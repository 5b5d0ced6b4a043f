//! Cost and accuracy of one velocity evaluation: the Hadamard-Rybczynski drop (a sphere of
//! radius 1 loaded by `(3/4 pi)(F.x) n`), assembled and solved from scratch.

use std::f64::consts::PI;
use std::time::Instant;

use serde::Serialize;

use crate::mesh::Point;
use crate::shapes::{Axis, ShapeKind, ShapeSpec};
use crate::stokes::{BackgroundFlow, SolveMethod, StokesError, StokesParams, StokesSolver};

/// One line of `rbcflow bench stokes`.
#[derive(Clone, Debug, Serialize)]
pub struct StokesBenchRecord {
    pub level: usize,
    pub lambda: f64,
    /// "lu" or "gmres" ("limit" for lambda = 1: no double layer, sparse L solve).
    pub method: &'static str,
    /// Geometry-independent tabulation of the quadrature plans (once per level).
    pub setup_s: f64,
    /// Assembly of the operators for the geometry (including the LU factorisation).
    pub assembly_s: f64,
    /// Solve for one right-hand side.
    pub solve_s: f64,
    pub iterations: usize,
    pub peak_mem_mb: Option<f64>,
    /// Largest error of the normal velocity against Hadamard-Rybczynski, relative to |U|.
    pub drop_error: f64,
    pub control_points: usize,
}

/// Runs the drop test at `level` for `lambda` with `method`.
pub fn drop_bench(
    level: usize,
    lambda: f64,
    method: SolveMethod,
) -> Result<StokesBenchRecord, StokesError> {
    let shape = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level,
    }
    .build()
    .expect("level validated by the caller");
    let force = Point::new(0.0, 0.0, 1.0);
    let limit = shape.surface.limit();
    let x = limit.positions(&shape.control);
    let normals = limit.normals(&shape.control);
    let density: Vec<Point> = x
        .iter()
        .zip(&normals)
        .map(|(x, n)| n * (3.0 / (4.0 * PI) * force.dot(x)))
        .collect();
    let q = limit.fit(&density).expect("limit fit on a sphere");
    let params = StokesParams {
        solve: method,
        ..StokesParams::default()
    };
    let t0 = Instant::now();
    let solver = StokesSolver::new(&shape.surface, params)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let op = solver.operator(&shape.control, lambda)?;
    let assembly_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let v = op.velocity(&q, &BackgroundFlow::None)?;
    let solve_s = t2.elapsed().as_secs_f64();
    let u = force * ((1.0 + lambda) / (2.0 * PI * (2.0 + 3.0 * lambda)));
    let drop_error = v
        .collocation
        .iter()
        .zip(&normals)
        .map(|(w, n)| (w.dot(n) - u.dot(n)).abs())
        .fold(0.0, f64::max)
        / u.norm();
    let method = if lambda == 1.0 {
        "limit"
    } else {
        match method {
            SolveMethod::Lu => "lu",
            SolveMethod::Gmres { .. } => "gmres",
        }
    };
    Ok(StokesBenchRecord {
        level,
        lambda,
        method,
        setup_s,
        assembly_s,
        solve_s,
        iterations: v.iterations,
        peak_mem_mb: super::peak_mem_mb(),
        drop_error,
        control_points: shape.surface.n_control_points(),
    })
}
