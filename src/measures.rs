//! Global geometric measures of a closed limit surface.
//!
//! By the divergence theorem over the enclosed volume `Omega` (outward normal n):
//! `V = (1/3) int_S x.n dS`, `int_Omega x dV = (1/4) int_S x (x.n) dS`,
//! `int_Omega x x^T dV = (1/5) int_S x x^T (x.n) dS`
//! (from `div(x phi) = 3 phi + x . grad phi` for `phi` homogeneous of degree 0, 1, 2).

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::mesh::Point;
use crate::tabulate::Tabulation;

/// Area, volume and moments of a closed surface.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Measures {
    /// Surface area `A`.
    pub area: f64,
    /// Enclosed volume `V`.
    pub volume: f64,
    /// Centroid of the enclosed volume.
    pub centroid: [f64; 3],
    /// Second moment of the enclosed volume about its centroid,
    /// `Sigma = int (x - c)(x - c)^T dV`.
    pub second_moment: [[f64; 3]; 3],
    /// Reduced volume `v = 6 sqrt(pi) V / A^(3/2)` (1 for a sphere).
    pub reduced_volume: f64,
}

impl Measures {
    /// Computes all measures with the tabulated quadrature.
    pub fn compute(tab: &Tabulation, ctrl: &[Point]) -> Self {
        let points = tab.points(ctrl);
        let mut area = 0.0;
        let mut vol = 0.0;
        let mut first = Vector3::zeros();
        let mut second = Matrix3::zeros();
        for row in &points {
            for &(ref p, w) in row {
                let av = p.area_vector() * w; // n dS
                let xn = p.x.dot(&av);
                area += av.norm();
                vol += xn / 3.0;
                first += p.x * (xn / 4.0);
                second += p.x * p.x.transpose() * (xn / 5.0);
            }
        }
        let c = first / vol;
        let sigma = second - c * c.transpose() * vol;
        let mut sm = [[0.0; 3]; 3];
        for (i, row) in sm.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = sigma[(i, j)];
            }
        }
        Self {
            area,
            volume: vol,
            centroid: [c.x, c.y, c.z],
            second_moment: sm,
            reduced_volume: reduced_volume(area, vol),
        }
    }
}

/// `v = 6 sqrt(pi) V / A^(3/2)`.
pub fn reduced_volume(area: f64, volume: f64) -> f64 {
    6.0 * std::f64::consts::PI.sqrt() * volume / area.powf(1.5)
}
