//! A hyperelastic law added in one file: Evans' law for the red cell membrane (Evans and
//! Skalak 1980), a shear term and an area term decoupled,
//!
//! ```text
//! w = (G/2) (lambda1/lambda2 + lambda2/lambda1 - 2) + (K/2) (lambda1 lambda2 - 1)^2
//!   = (G/2) ((I1 + 2)/J - 2) + (K/2) (J - 1)^2,        J = lambda1 lambda2 = sqrt(I2 + 1),
//! dw/dI1 = G/(2J),    dw/dI2 = (K (J - 1) - (G/2)(I1 + 2)/J^2) / (2J),
//! ```
//!
//! whose isotropic tension is `T(s) = K (s^2 - 1)` (the shear term does no work under an
//! isotropic stretch). It is an implementation of `rbcflow::membrane::StrainEnergy` and
//! nothing else; `tests/physics/membrane.rs` includes this file and gives it the tests of every
//! term (forces, rigid motions, point Hessian) and the inflated-sphere check.
//!
//! `cargo run --release --example evans_law` prints the inflated-sphere check.

use std::sync::Arc;

use rbcflow::membrane::{
    area, Hyperelastic, MechanicsParams, MembraneEnergy, MembraneQuadrature, StrainEnergy,
};
use rbcflow::mesh::Point;
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec};

/// Evans' law with shear modulus `G` and area modulus `K`.
#[derive(Clone, Copy, Debug)]
pub struct Evans {
    pub shear_modulus: f64,
    pub area_modulus: f64,
}

impl StrainEnergy for Evans {
    fn name(&self) -> &'static str {
        "evans"
    }

    fn density(&self, i1: f64, i2: f64) -> (f64, f64, f64) {
        let (g, k) = (self.shear_modulus, self.area_modulus);
        let j = (i2 + 1.0).sqrt();
        let w = 0.5 * g * ((i1 + 2.0) / j - 2.0) + 0.5 * k * (j - 1.0) * (j - 1.0);
        let w1 = 0.5 * g / j;
        let w2 = (k * (j - 1.0) - 0.5 * g * (i1 + 2.0) / (j * j)) / (2.0 * j);
        (w, w1, w2)
    }

    fn isotropic_tension(&self, s: f64) -> f64 {
        self.area_modulus * (s * s - 1.0)
    }
}

#[allow(dead_code)]
fn main() {
    let shape = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level: 3,
    }
    .build()
    .expect("a sphere");
    let quad = MembraneQuadrature::new(&shape.surface, MechanicsParams::default()).expect("quad");
    let law = Evans {
        shear_modulus: 1.0,
        area_modulus: 10.0,
    };
    let term = Hyperelastic::with_law(quad.clone(), Arc::new(law), &shape.control).expect("term");
    for s in [0.95, 1.1] {
        let cur: Vec<Point> = shape.control.iter().map(|p| p * s).collect();
        let mut f = vec![Point::zeros(); cur.len()];
        let w = term.forces(&cur, &mut f).expect("forces");
        let s0 = area::area(&quad, &shape.control, None).expect("area");
        let s_cur = area::area(&quad, &cur, None).expect("area");
        let t = law.isotropic_tension(s);
        let fx: f64 = f.iter().zip(&cur).map(|(f, x)| f.dot(x)).sum();
        println!(
            "stretch {s}: W = {w:.6} (exact {:.6}), sum F.X = {fx:.6} (exact -2 T S = {:.6})",
            s0 * law.density_from_stretches(s, s),
            -2.0 * t * s_cur
        );
    }
}
