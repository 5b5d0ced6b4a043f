//! Differential geometry of a point of a parametrised surface.
//!
//! With tangents `a_1 = x_xi`, `a_2 = x_eta`: outward unit normal `n = a_1 x a_2 / |a_1 x a_2|`,
//! metric `a_ab = a_a . a_b`, area element `sqrt(det a) = |a_1 x a_2|`, curvature tensor
//! `b_ab = x_ab . n`. Mean curvature `H = (1/2) a^ab b_ab` and Gaussian curvature
//! `K = det b / det a`. With the outward normal, a sphere of radius R has `H = -1/R` and
//! `K = 1/R^2` (the paper's convention: `C0 = -2 H0`).

use nalgebra::{Matrix2, Vector3};

/// Position and first and second parametric derivatives of a surface point.
#[derive(Clone, Copy, Debug, Default)]
pub struct SurfacePoint {
    /// Position.
    pub x: Vector3<f64>,
    /// `dx/dxi`.
    pub a1: Vector3<f64>,
    /// `dx/deta`.
    pub a2: Vector3<f64>,
    /// `d2x/dxi2`.
    pub a11: Vector3<f64>,
    /// `d2x/dxi deta`.
    pub a12: Vector3<f64>,
    /// `d2x/deta2`.
    pub a22: Vector3<f64>,
}

impl SurfacePoint {
    /// `a_1 x a_2` (outward, length = area element).
    pub fn area_vector(&self) -> Vector3<f64> {
        self.a1.cross(&self.a2)
    }

    /// Area element `|a_1 x a_2| = sqrt(det a)`.
    pub fn jacobian(&self) -> f64 {
        self.area_vector().norm()
    }

    /// Outward unit normal.
    pub fn normal(&self) -> Vector3<f64> {
        self.area_vector().normalize()
    }

    /// Covariant metric tensor `a_ab`.
    pub fn metric(&self) -> Matrix2<f64> {
        let m12 = self.a1.dot(&self.a2);
        Matrix2::new(self.a1.dot(&self.a1), m12, m12, self.a2.dot(&self.a2))
    }

    /// Curvature tensor `b_ab = x_ab . n` (covariant).
    pub fn curvature_tensor(&self) -> Matrix2<f64> {
        let n = self.normal();
        let b12 = self.a12.dot(&n);
        Matrix2::new(self.a11.dot(&n), b12, b12, self.a22.dot(&n))
    }

    /// Mean curvature `H = (1/2) tr(a^-1 b)` (negative on a sphere with outward normal).
    pub fn mean_curvature(&self) -> f64 {
        let a = self.metric();
        let b = self.curvature_tensor();
        let det = a.determinant();
        0.5 * (a[(1, 1)] * b[(0, 0)] - 2.0 * a[(0, 1)] * b[(0, 1)] + a[(0, 0)] * b[(1, 1)]) / det
    }

    /// Gaussian curvature `K = det b / det a`.
    pub fn gaussian_curvature(&self) -> f64 {
        self.curvature_tensor().determinant() / self.metric().determinant()
    }
}
