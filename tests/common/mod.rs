//! Helpers shared by the integration tests.
#![allow(dead_code)]

use rbcflow::mesh::Point;

/// Deterministic pseudo-random numbers in [-1, 1) (xorshift64*), for perturbed shapes.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E3779B97F4A7C15) | 1)
    }
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545F4914F6CDD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    pub fn perturb(&mut self, pts: &[Point], amplitude: f64) -> Vec<Point> {
        pts.iter()
            .map(|p| p + Point::new(self.next(), self.next(), self.next()) * amplitude)
            .collect()
    }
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
