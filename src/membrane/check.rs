//! Finite-difference verification of nodal forces against their energy (used by the tests
//! and by `rbcflow bench membrane`).
//!
//! For a direction `d` (one vector per control point), the analytic directional derivative
//! of the energy is `dW/dX . d = -F . d`; the central difference is
//! `(W(X + h d) - W(X - h d)) / (2h)`, with truncation error `h^2 W''' / 6` and rounding
//! error about `eps |W| / h`.

use super::{MembraneEnergy, MembraneError};
use crate::mesh::Point;

/// Outcome of one directional check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FdCheck {
    /// `-F . d`.
    pub analytic: f64,
    /// Central difference.
    pub numeric: f64,
    /// `|numeric - analytic| / |analytic|`.
    pub rel_error: f64,
}

/// Central-difference check of `energy`'s forces at `ctrl` along `direction` with step `h`.
pub fn directional_check(
    energy: &dyn MembraneEnergy,
    ctrl: &[Point],
    direction: &[Point],
    h: f64,
) -> Result<FdCheck, MembraneError> {
    let mut f = vec![Point::zeros(); ctrl.len()];
    energy.forces(ctrl, &mut f)?;
    let analytic: f64 = -f.iter().zip(direction).map(|(a, b)| a.dot(b)).sum::<f64>();
    let shifted =
        |s: f64| -> Vec<Point> { ctrl.iter().zip(direction).map(|(x, d)| x + d * s).collect() };
    let wp = energy.energy(&shifted(h))?;
    let wm = energy.energy(&shifted(-h))?;
    let numeric = (wp - wm) / (2.0 * h);
    Ok(FdCheck {
        analytic,
        numeric,
        rel_error: (numeric - analytic).abs() / analytic.abs(),
    })
}

/// Deterministic pseudo-random numbers in `[-1, 1)` (xorshift64*), for reproducible
/// perturbations and directions.
#[derive(Clone, Debug)]
pub struct Xorshift(u64);

impl Xorshift {
    /// Seeded generator (any seed).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Next number in `[-1, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// A vector with components in `[-1, 1)`.
    pub fn point(&mut self) -> Point {
        Point::new(self.next_f64(), self.next_f64(), self.next_f64())
    }

    /// `n` random vectors.
    pub fn points(&mut self, n: usize) -> Vec<Point> {
        (0..n).map(|_| self.point()).collect()
    }
}
