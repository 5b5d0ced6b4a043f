//! Background (imposed) linear flows, dimensionless (`rate` is the shear or extension rate,
//! i.e. the capillary number in the units of DESIGN.md).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::shapes::Axis;

/// An imposed flow `u_inf(x)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum BackgroundFlow {
    /// No flow.
    None,
    /// `u = U`.
    Uniform { velocity: [f64; 3] },
    /// `u = omega x x`.
    Rotation { omega: [f64; 3] },
    /// Simple shear `u = (rate y, 0, 0)`: flow along x, gradient along y, vorticity
    /// `-rate` along z.
    Shear { rate: f64 },
    /// Planar extension: stretching along `axis`, compression along the next axis
    /// (cyclic: x -> y -> z -> x), `u_a = rate x_a`, `u_b = -rate x_b`.
    PlanarExtension { rate: f64, axis: Axis },
    /// Axisymmetric extension about `axis`: `u_a = rate x_a`, `-rate/2` times the other two
    /// coordinates for the other components.
    AxisymmetricExtension { rate: f64, axis: Axis },
}

impl BackgroundFlow {
    /// The velocity at `x`.
    pub fn velocity(&self, x: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            BackgroundFlow::None => Vector3::zeros(),
            BackgroundFlow::Uniform { velocity } => Vector3::from(velocity),
            BackgroundFlow::Rotation { omega } => Vector3::from(omega).cross(x),
            BackgroundFlow::Shear { rate } => Vector3::new(rate * x.y, 0.0, 0.0),
            BackgroundFlow::PlanarExtension { rate, axis } => {
                let (a, b) = (axis.index(), (axis.index() + 1) % 3);
                let mut u = Vector3::zeros();
                u[a] = rate * x[a];
                u[b] = -rate * x[b];
                u
            }
            BackgroundFlow::AxisymmetricExtension { rate, axis } => {
                let a = axis.index();
                let mut u = -0.5 * rate * x;
                u[a] = rate * x[a];
                u
            }
        }
    }

    /// The velocity gradient `grad u` (constant for these flows): `u(x) = u(0) + J x`.
    pub fn gradient(&self) -> nalgebra::Matrix3<f64> {
        let e = |k: usize| {
            let mut v = Vector3::zeros();
            v[k] = 1.0;
            v
        };
        let cols: Vec<Vector3<f64>> = (0..3)
            .map(|k| self.velocity(&e(k)) - self.velocity(&Vector3::zeros()))
            .collect();
        nalgebra::Matrix3::from_columns(&cols)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flows_are_divergence_free_and_as_documented() {
        let flows = [
            BackgroundFlow::Shear { rate: 2.0 },
            BackgroundFlow::PlanarExtension {
                rate: 1.5,
                axis: Axis::Y,
            },
            BackgroundFlow::AxisymmetricExtension {
                rate: 0.7,
                axis: Axis::X,
            },
            BackgroundFlow::Rotation {
                omega: [0.1, 0.2, 0.3],
            },
        ];
        for f in flows {
            assert!(f.gradient().trace().abs() < 1e-15, "{f:?}");
        }
        let x = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(
            BackgroundFlow::Shear { rate: 2.0 }.velocity(&x),
            Vector3::new(4.0, 0.0, 0.0)
        );
        let p = BackgroundFlow::PlanarExtension {
            rate: 1.0,
            axis: Axis::Y,
        }
        .velocity(&x);
        assert_eq!(p, Vector3::new(0.0, 2.0, -3.0));
        let a = BackgroundFlow::AxisymmetricExtension {
            rate: 1.0,
            axis: Axis::Y,
        }
        .velocity(&x);
        assert_eq!(a, Vector3::new(-0.5, 2.0, -1.5));
    }
}
