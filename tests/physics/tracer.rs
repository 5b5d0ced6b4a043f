//! Surface tracers against an exact answer: the layer on a sphere turns rigidly about z at
//! `Omega_L = 1` while the mesh carrying the surface turns at `Omega_m = 0.3`, so after
//! `t = 2 pi` every material point of the layer is back where it started, on a surface
//! turned by 0.6 pi (not a symmetry of the icosahedral mesh: the error includes the
//! surface's deviation from the sphere).

use crate::common;

use std::f64::consts::PI;

use common::rate;
use rbcflow::mesh::Point;
use rbcflow::observe::tracer::{SurfaceLocation, Tracers};
use rbcflow::shapes::{Shape, ShapeKind};

/// Angular velocity of the mesh about z (the layer's is 1).
const MESH_RATE: f64 = 0.3;

fn sphere(level: usize) -> Shape {
    common::build(ShapeKind::Sphere, level).0
}

fn rotate(p: &Point, a: f64) -> Point {
    let (s, c) = a.sin_cos();
    Point::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
}

/// Control points of the mesh at time `t` (turned by `MESH_RATE t`) and the layer
/// velocity `e_z x x` (exact on the surface: Loop bases reproduce linear fields).
fn turning(shape: &Shape, t: f64) -> (Vec<Point>, Vec<Point>) {
    let x: Vec<Point> = shape
        .control
        .iter()
        .map(|p| rotate(p, MESH_RATE * t))
        .collect();
    let w: Vec<Point> = x.iter().map(|p| Point::new(-p.y, p.x, 0.0)).collect();
    (x, w)
}

/// Runs the tracers through one full turn of the layer in `n` Heun steps; returns each
/// tracer's final position and the number of distinct elements it visited.
fn one_turn(shape: &Shape, starts: &[SurfaceLocation], n: usize) -> Vec<(Point, usize)> {
    let tracers = Tracers::new(shape.surface.mesh());
    let h = 2.0 * PI / n as f64;
    let state = |k: usize| turning(shape, k as f64 * h);
    starts
        .iter()
        .map(|start| {
            let mut loc = *start;
            let mut seen = std::collections::HashSet::new();
            let mut s0 = state(0);
            for k in 0..n {
                let s1 = state(k + 1);
                loc = tracers
                    .step(&shape.surface, &loc, (&s0.0, &s0.1), (&s1.0, &s1.1), h)
                    .unwrap();
                seen.insert(loc.element);
                s0 = s1;
            }
            let x = tracers.position(&shape.surface, &loc, &s0.0).unwrap();
            (x, seen.len())
        })
        .collect()
}

fn starts(shape: &Shape) -> Vec<SurfaceLocation> {
    let mesh = shape.surface.mesh();
    // A valence-5 vertex (through the singular corner of its elements) and a generic point.
    let v5 = (0..mesh.n_vertices())
        .find(|&v| mesh.valence(v) == 5)
        .unwrap();
    vec![
        SurfaceLocation::at_vertex(mesh, v5).unwrap(),
        SurfaceLocation {
            element: mesh.n_triangles() / 3,
            xi: 0.2,
            eta: 0.3,
        },
    ]
}

/// Error of a layer at rest against the mesh level (steps fine enough that time errors are
/// negligible): it falls with the surface's deviation from the sphere.
#[test]
fn tracer_returns_after_one_turn_converging_with_level() {
    let levels = [2usize, 3, 4];
    let mut errors = Vec::new();
    for &level in &levels {
        let shape = sphere(level);
        let st = starts(&shape);
        let x0: Vec<Point> = st
            .iter()
            .map(|l| {
                Tracers::new(shape.surface.mesh())
                    .position(&shape.surface, l, &shape.control)
                    .unwrap()
            })
            .collect();
        let out = one_turn(&shape, &st, 16000);
        let err = out
            .iter()
            .zip(&x0)
            .map(|((x, _), p)| (x - p).norm())
            .fold(0.0, f64::max);
        let visited: Vec<usize> = out.iter().map(|o| o.1).collect();
        println!(
            "level {level}: largest |x(2 pi) - x(0)| = {err:.3e}, elements visited {visited:?}"
        );
        assert!(visited.iter().all(|&v| v > 2 << level), "{visited:?}");
        errors.push(err);
    }
    let hs: Vec<f64> = levels.iter().map(|&n| 0.5f64.powi(n as i32)).collect();
    let r = rate(&hs, &errors);
    println!("measured rate in the mesh size: {r:.2}");
    // Measured: 8.2e-5, 5.9e-6, 1.7e-6 at levels 2-4 (rate 2.8); the time error of 16000
    // steps is below 1e-7.
    assert!(errors[2] < 1e-5, "level 4 error {}", errors[2]);
    assert!(r > 2.0, "rate {r}");
}

/// Temporal self-convergence of Heun's rule at level 3: rate 2 (measured 2.01; errors
/// 8.2e-3 ... 1.3e-4 for 50 ... 400 steps per turn).
#[test]
fn tracer_time_step_is_second_order() {
    let shape = sphere(3);
    let st = starts(&shape);
    let fine = one_turn(&shape, &st, 3200);
    let ns = [50usize, 100, 200, 400];
    let errs: Vec<f64> = ns
        .iter()
        .map(|&n| {
            one_turn(&shape, &st, n)
                .iter()
                .zip(&fine)
                .map(|((x, _), (y, _))| (x - y).norm())
                .fold(0.0, f64::max)
        })
        .collect();
    let hs: Vec<f64> = ns.iter().map(|&n| 2.0 * PI / n as f64).collect();
    let r = rate(&hs, &errs);
    println!("steps {ns:?}: errors {errs:?}, rate {r:.2}");
    assert!((r - 2.0).abs() < 0.3, "rate {r}");
}

/// Steps far longer than an element (8 per turn, each carrying the point over about 0.75 R
/// at level 3, several elements) are split by `Tracers::advance` so that every substep moves
/// at most a quarter of the local element size: the turn then ends as accurately as about
/// 160 plain Heun steps would (1e-3, from the convergence table above).
#[test]
fn long_steps_are_split_into_substeps() {
    let shape = sphere(3);
    let st = starts(&shape);
    let tracers = Tracers::new(shape.surface.mesh());
    let n = 8;
    let h = 2.0 * PI / n as f64;
    let state = |k: usize| turning(&shape, k as f64 * h);
    for start in &st {
        let x0 = tracers
            .position(&shape.surface, start, &shape.control)
            .unwrap();
        let mut loc = *start;
        for k in 0..n {
            let (s0, s1) = (state(k), state(k + 1));
            loc = tracers
                .advance(&shape.surface, &loc, (&s0.0, &s0.1), (&s1.0, &s1.1), h)
                .unwrap();
        }
        let err = (tracers.position(&shape.surface, &loc, &state(n).0).unwrap() - x0).norm();
        println!("8 long steps: |x(2 pi) - x(0)| = {err:.2e}");
        assert!(err < 2e-3, "{err}");
    }
}
