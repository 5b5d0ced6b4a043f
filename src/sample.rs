//! Sampling of a limit surface for display and checking: the control mesh refined `K` more
//! times, with every refined vertex moved to its limit position. All sample points lie
//! exactly on the limit surface; the triangulation is closed and outward oriented.

use crate::mesh::Point;
use crate::surface::LoopSurface;

/// A triangulation of sample points on the limit surface, with point data.
#[derive(Clone, Debug)]
pub struct SampledSurface {
    /// Sample points (limit positions).
    pub points: Vec<Point>,
    /// Triangles, counter-clockwise from outside.
    pub triangles: Vec<[usize; 3]>,
    /// Outward unit normals (from the limit tangent masks).
    pub normals: Vec<Point>,
    /// Mean curvature `H` (negative on a sphere). At extraordinary vertices, where the
    /// parametric derivatives degenerate, it is the mean of the values in the incident
    /// elements at parametric distance 1e-6 from the vertex.
    pub mean_curvature: Vec<f64>,
}

/// Offset from an extraordinary vertex at which its mean curvature is sampled.
const CORNER_OFFSET: f64 = 1e-6;

/// Samples `surface` with control points `ctrl`, refined `refine` extra times.
pub fn sample(surface: &LoopSurface, ctrl: &[Point], refine: usize) -> SampledSurface {
    let mut mesh = surface.mesh().clone();
    let mut pts = ctrl.to_vec();
    for _ in 0..refine {
        let (fine, s) = mesh.subdivide();
        pts = s.apply(&pts);
        mesh = fine;
    }
    let fine_surface = LoopSurface::new(mesh);
    let limit = fine_surface.limit();
    let points = limit.positions(&pts);
    let normals = limit.normals(&pts);
    let mesh = fine_surface.mesh();
    let mut sum = vec![0.0; mesh.n_vertices()];
    let mut count = vec![0usize; mesh.n_vertices()];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let regular = mesh.valence(v) == 6;
            if regular && count[v] > 0 {
                continue;
            }
            let d = if regular { 0.0 } else { CORNER_OFFSET };
            let (xi, eta) = match k {
                0 => (d, d),
                1 => (1.0 - 2.0 * d, d),
                _ => (d, 1.0 - 2.0 * d),
            };
            let h = fine_surface
                .evaluate(&pts, t, xi, eta)
                .expect("sample points avoid extraordinary corners")
                .mean_curvature();
            sum[v] += h;
            count[v] += 1;
        }
    }
    let mean_curvature = sum.iter().zip(&count).map(|(s, &c)| s / c as f64).collect();
    SampledSurface {
        points,
        triangles: mesh.triangles().to_vec(),
        normals,
        mean_curvature,
    }
}
