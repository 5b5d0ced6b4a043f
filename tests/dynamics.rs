//! Dynamics: models, time integration, observables and scenes (issue 5), coarse (level 1-2).

use std::f64::consts::PI;

use rbcflow::measures::Measures;
use rbcflow::model::Energies;
use rbcflow::observe::{classify, taylor_parameter, Observer, Regime, TrackedAxis};
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec};
use rbcflow::tabulate::{QuadratureParams, Tabulation};
use rbcflow::Point;

/// A sphere sheared affinely, `x' = x + s y e_x`: the ellipsoid of `B = F F^T` has its long
/// axis at `theta_B = (1/2) atan(2/s)` from `x` and `D = (L-B)/(L+B)` with `L, B` the square
/// roots of the eigenvalues of `B` in the shear plane (exact for an affine map of a sphere).
#[test]
fn observables_of_an_affinely_sheared_sphere() {
    let shape = ShapeSpec {
        kind: ShapeKind::Sphere,
        axis: Axis::Z,
        level: 3,
    }
    .build()
    .unwrap();
    let s = 0.2;
    let ctrl: Vec<Point> = shape
        .control
        .iter()
        .map(|p| Point::new(p.x + s * p.y, p.y, p.z))
        .collect();
    let tab = Tabulation::new(&shape.surface, QuadratureParams::default()).unwrap();
    let m = Measures::compute(&tab, &ctrl);
    let mut obs = Observer::new(TrackedAxis::Long, m.area, m.volume);
    let lp = shape.surface.limit().positions(&ctrl);
    let o = obs.sample(0.0, &m, &lp, &Energies::default(), 0.0);
    let theta_b = 0.5 * (2.0 / s).atan();
    let (b11, b12, b22) = (1.0 + s * s, s, 1.0);
    let mean = 0.5 * (b11 + b22);
    let dev = ((0.5 * (b11 - b22)).powi(2) + b12 * b12).sqrt();
    let (l, b) = ((mean + dev).sqrt(), (mean - dev).sqrt());
    let d_exact = (l - b) / (l + b);
    println!(
        "sheared sphere s = {s}: inclination {:.6} pi (exact {:.6} pi), D {:.6} (exact {:.6})",
        o.inclination_over_pi,
        theta_b / PI,
        o.taylor,
        d_exact
    );
    assert!((o.inclination_over_pi - theta_b / PI).abs() < 1e-3);
    assert!((o.taylor - d_exact).abs() < 1e-3 * d_exact);
    assert!((taylor_parameter(&m.second_moment, m.volume) - o.taylor).abs() < 1e-15);
}
