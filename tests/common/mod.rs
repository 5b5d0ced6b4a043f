//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod pipeline;
pub mod reference;

use std::sync::Arc;

use rbcflow::membrane::check::Xorshift;
use rbcflow::membrane::{MechanicsParams, MembraneQuadrature};
use rbcflow::mesh::Point;
use rbcflow::shapes::{Axis, Shape, ShapeKind, ShapeSpec};

/// The shape `kind` about the z axis at subdivision `level`, with its membrane quadrature.
pub fn build(kind: ShapeKind, level: usize) -> (Shape, Arc<MembraneQuadrature>) {
    let shape = ShapeSpec {
        kind,
        axis: Axis::Z,
        level,
    }
    .build()
    .unwrap();
    let quad = MembraneQuadrature::new(&shape.surface, MechanicsParams::default()).unwrap();
    (shape, quad)
}

/// `pts` moved by deterministic pseudo-random offsets with components in
/// `[-amplitude, amplitude)`.
pub fn perturb(seed: u64, pts: &[Point], amplitude: f64) -> Vec<Point> {
    let mut rng = Xorshift::new(seed);
    pts.iter().map(|p| p + rng.point() * amplitude).collect()
}

/// Least-squares slope of log(err) against log(h) (the convergence rate).
pub fn rate(h: &[f64], err: &[f64]) -> f64 {
    let n = h.len() as f64;
    let lx: Vec<f64> = h.iter().map(|x| x.ln()).collect();
    let ly: Vec<f64> = err.iter().map(|x| x.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Parametric sample points of an element: interior points, points near each corner
/// (within 1e-3 and 1e-7), and edge points.
pub fn element_samples() -> Vec<(f64, f64)> {
    let mut s = vec![
        (1.0 / 3.0, 1.0 / 3.0),
        (0.1, 0.2),
        (0.6, 0.3),
        (0.2, 0.7),
        (0.45, 0.05),
    ];
    for d in [1e-3, 1e-7] {
        s.push((d, d));
        s.push((1.0 - 2.0 * d, d));
        s.push((d, 1.0 - 2.0 * d));
    }
    s.push((0.5, 0.0));
    s.push((0.0, 0.5));
    s.push((0.5, 0.5));
    s
}
