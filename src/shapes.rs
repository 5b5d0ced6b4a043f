//! Initial and reference membrane shapes as Loop surfaces on the refined icosahedron.
//!
//! Each shape is built in a local frame whose symmetry axis is `Z`, then rotated so that
//! the symmetry axis lies along the requested global axis (a cyclic permutation of the
//! coordinates, which preserves orientation). Control points are fitted so that the limit
//! points of the control vertices lie exactly on the analytic shape.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::error::{FitError, MeshError};
use crate::mesh::{ControlMesh, Point};
use crate::quadrature::gauss_legendre;
use crate::surface::LoopSurface;

/// Largest supported subdivision level (40962 control points).
pub const MAX_LEVEL: usize = 6;
/// Allowed range of the spheroid aspect ratio `r`.
pub const ASPECT_RANGE: (f64, f64) = (0.1, 10.0);

/// Evans & Fung (1972) biconcave profile coefficients (lengths in units of the cell radius):
/// `z = +-(1/2) sqrt(1 - rho^2) (C0 + C1 rho^2 + C2 rho^4)`.
pub const EVANS_FUNG: [f64; 3] = [0.2072, 2.0026, -1.1228];

/// Coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// Maps a local point (symmetry axis Z) to global coordinates (symmetry axis `self`).
    pub fn from_local(self, p: Point) -> Point {
        match self {
            Axis::Z => p,
            Axis::X => Point::new(p.z, p.x, p.y),
            Axis::Y => Point::new(p.y, p.z, p.x),
        }
    }

    /// Index of the axis (0, 1, 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// Which shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ShapeKind {
    /// Sphere of radius 1.
    Sphere,
    /// `X^2 + Y^2 + r^2 Z^2 = 1` scaled to volume `4 pi/3` (`r > 1` oblate, `r < 1` prolate).
    Spheroid { aspect: f64 },
    /// Evans-Fung discocyte scaled to volume `4 pi/3`.
    Biconcave,
}

/// Full description of a shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeSpec {
    /// The shape.
    #[serde(flatten)]
    pub kind: ShapeKind,
    /// Symmetry axis.
    pub axis: Axis,
    /// Subdivision level of the icosahedron (0..=MAX_LEVEL).
    pub level: usize,
}

/// Invalid shape request or failure to build it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ShapeError {
    #[error("level {level} is out of range (allowed 0..={max})")]
    Level { level: usize, max: usize },
    #[error("spheroid aspect {aspect} is out of range (allowed {min}..={max})")]
    Aspect { aspect: f64, min: f64, max: f64 },
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// A built shape: the surface (topology), its control points, and the analytic points that
/// its limit points interpolate.
#[derive(Clone, Debug)]
pub struct Shape {
    pub spec: ShapeSpec,
    pub surface: LoopSurface,
    pub control: Vec<Point>,
    /// Target limit positions (on the analytic shape).
    pub targets: Vec<Point>,
}

impl ShapeSpec {
    /// Checks the ranges of every parameter.
    pub fn validate(&self) -> Result<(), ShapeError> {
        if self.level > MAX_LEVEL {
            return Err(ShapeError::Level {
                level: self.level,
                max: MAX_LEVEL,
            });
        }
        if let ShapeKind::Spheroid { aspect } = self.kind {
            let (min, max) = ASPECT_RANGE;
            if !(aspect >= min && aspect <= max) {
                return Err(ShapeError::Aspect { aspect, min, max });
            }
        }
        Ok(())
    }

    /// Builds the surface and fits its control points.
    pub fn build(&self) -> Result<Shape, ShapeError> {
        self.validate()?;
        let (mesh, pts) = ControlMesh::icosahedral(self.level);
        let surface = LoopSurface::new(mesh);
        // Directions: the limit points of the subdivided icosahedron, projected radially.
        let dirs: Vec<Point> = surface
            .limit()
            .positions(&pts)
            .into_iter()
            .map(|p| p.normalize())
            .collect();
        let local: Vec<Point> = match self.kind {
            ShapeKind::Sphere => dirs,
            ShapeKind::Spheroid { aspect } => {
                let s = aspect.cbrt();
                dirs.iter()
                    .map(|d| Point::new(d.x * s, d.y * s, d.z * s / aspect))
                    .collect()
            }
            ShapeKind::Biconcave => {
                let profile = EvansFung::new();
                dirs.iter().map(|d| profile.place(d)).collect()
            }
        };
        let targets: Vec<Point> = local.into_iter().map(|p| self.axis.from_local(p)).collect();
        let control = surface.limit().fit(&targets)?;
        Ok(Shape {
            spec: *self,
            surface,
            control,
            targets,
        })
    }
}

/// The Evans-Fung profile in the meridian plane, parametrised by `tau in [0, pi/2]` on the
/// upper half: `rho = sin tau`, `z = (1/2) cos tau (C0 + C1 sin^2 tau + C2 sin^4 tau)`
/// (smooth in `tau`, unlike `z(rho)` at the rim), then scaled by `scale` to volume `4 pi/3`.
#[derive(Clone, Debug)]
pub struct EvansFung {
    /// Factor from units of the cell radius to units of the volume radius.
    pub scale: f64,
    /// Arc length of the upper half meridian (unscaled), tabulated: `(tau, s)`.
    arc: Vec<(f64, f64)>,
}

impl Default for EvansFung {
    fn default() -> Self {
        Self::new()
    }
}

impl EvansFung {
    /// Builds the profile with its arc-length table and volume scaling.
    pub fn new() -> Self {
        let n_seg = 400;
        let (gx, gw) = gauss_legendre(8);
        let mut arc = vec![(0.0, 0.0)];
        let mut s = 0.0;
        let h = 0.5 * PI / n_seg as f64;
        for k in 0..n_seg {
            let t0 = k as f64 * h;
            for (x, w) in gx.iter().zip(&gw) {
                s += h * w * Self::speed(t0 + h * x);
            }
            arc.push((t0 + h, s));
        }
        let volume = Self::unscaled_volume();
        Self {
            scale: (4.0 * PI / 3.0 / volume).cbrt(),
            arc,
        }
    }

    /// `(rho, z)` of the unscaled upper profile at `tau`.
    pub fn profile(tau: f64) -> (f64, f64) {
        let [c0, c1, c2] = EVANS_FUNG;
        let s2 = tau.sin().powi(2);
        (tau.sin(), 0.5 * tau.cos() * (c0 + c1 * s2 + c2 * s2 * s2))
    }

    /// `d(rho, z)/dtau`.
    fn derivative(tau: f64) -> (f64, f64) {
        let [c0, c1, c2] = EVANS_FUNG;
        let (s, c) = (tau.sin(), tau.cos());
        let s2 = s * s;
        let poly = c0 + c1 * s2 + c2 * s2 * s2;
        let dpoly = (2.0 * c1 * s + 4.0 * c2 * s2 * s) * c;
        (c, 0.5 * (-s * poly + c * dpoly))
    }

    fn speed(tau: f64) -> f64 {
        let (dr, dz) = Self::derivative(tau);
        dr.hypot(dz)
    }

    fn integrate(f: impl Fn(f64) -> f64) -> f64 {
        let (gx, gw) = gauss_legendre(8);
        let n_seg = 400;
        let h = 0.5 * PI / n_seg as f64;
        (0..n_seg)
            .map(|k| {
                let t0 = k as f64 * h;
                gx.iter()
                    .zip(&gw)
                    .map(|(x, w)| h * w * f(t0 + h * x))
                    .sum::<f64>()
            })
            .sum()
    }

    /// Enclosed volume of the unscaled shape, `4 pi int rho z drho`.
    pub fn unscaled_volume() -> f64 {
        Self::integrate(|t| {
            let (rho, z) = Self::profile(t);
            4.0 * PI * rho * z * t.cos()
        })
    }

    /// Area of the unscaled shape, `4 pi int rho ds`.
    pub fn unscaled_area() -> f64 {
        Self::integrate(|t| 4.0 * PI * Self::profile(t).0 * Self::speed(t))
    }

    /// Reduced volume of the exact Evans-Fung shape (scale-free).
    pub fn reduced_volume() -> f64 {
        crate::measures::reduced_volume(Self::unscaled_area(), Self::unscaled_volume())
    }

    /// Arc length of the upper half meridian (unscaled).
    pub fn half_length(&self) -> f64 {
        self.arc.last().map(|a| a.1).unwrap_or(0.0)
    }

    /// `tau` at unscaled arc length `s` from the pole (Newton from the tabulated guess).
    fn tau_at(&self, s: f64) -> f64 {
        let k = self
            .arc
            .partition_point(|a| a.1 < s)
            .clamp(1, self.arc.len() - 1);
        let (t0, s0) = self.arc[k - 1];
        let (t1, s1) = self.arc[k];
        let mut t = t0 + (t1 - t0) * (s - s0) / (s1 - s0);
        for _ in 0..4 {
            // s(t) - s on this segment by an 8-point rule from t0.
            let (gx, gw) = gauss_legendre(8);
            let h = t - t0;
            let st = s0
                + gx.iter()
                    .zip(&gw)
                    .map(|(x, w)| h * w * Self::speed(t0 + h * x))
                    .sum::<f64>();
            t -= (st - s) / Self::speed(t);
        }
        t
    }

    /// Places a unit direction `d` (polar angle theta from +Z, azimuth phi) on the shape:
    /// equal polar-angle steps map to equal arc-length steps along the meridian, which keeps
    /// elements of comparable size around the rim.
    pub fn place(&self, d: &Point) -> Point {
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = d.y.atan2(d.x);
        let half = self.half_length();
        let s = 2.0 * half * theta / PI;
        let (tau, sign) = if s <= half {
            (self.tau_at(s), 1.0)
        } else {
            (self.tau_at(2.0 * half - s), -1.0)
        };
        let (rho, z) = Self::profile(tau);
        Point::new(rho * phi.cos(), rho * phi.sin(), sign * z) * self.scale
    }

    /// Distance from a local point (symmetry axis Z, volume-radius units) to the scaled
    /// profile surface.
    pub fn distance(&self, p: &Point) -> f64 {
        let rho = p.x.hypot(p.y) / self.scale;
        let z = p.z.abs() / self.scale;
        // Coarse search, then Newton on the squared distance.
        let n = 2000;
        let mut best = (f64::INFINITY, 0.0);
        for k in 0..=n {
            let t = 0.5 * PI * k as f64 / n as f64;
            let (r, zz) = Self::profile(t);
            let d = (r - rho).hypot(zz - z);
            if d < best.0 {
                best = (d, t);
            }
        }
        // Gauss-Newton on the squared distance: t -= (r - rho, z - z0).x' / |x'|^2.
        let mut t = best.1;
        for _ in 0..30 {
            let (r, zz) = Self::profile(t);
            let (dr, dz) = Self::derivative(t);
            t = (t - ((r - rho) * dr + (zz - z) * dz) / (dr * dr + dz * dz)).clamp(0.0, 0.5 * PI);
        }
        let (r, zz) = Self::profile(t);
        (r - rho).hypot(zz - z).min(best.0) * self.scale
    }
}
