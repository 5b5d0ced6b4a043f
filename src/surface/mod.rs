//! Loop subdivision surfaces on closed triangle control meshes: exact evaluation of the limit
//! surface and its derivatives, limit masks, and the differential geometry of a point.
//!
//! A [`LoopSurface`] holds topology and evaluation rules only; control-point positions are
//! passed to each call, so one surface serves every state of a simulation.
//!
//! Element parametrisation: element `t = (a, b, c)` is parametrised by `(xi, eta)` in the
//! reference triangle `xi, eta >= 0`, `xi + eta <= 1`, with barycentrics
//! `(1 - xi - eta, xi, eta)` at `(a, b, c)`. With counter-clockwise triangles,
//! `x_xi x x_eta` points outward.

pub mod boxspline;
pub mod geometry;
pub mod limit;
pub mod patch;

use std::collections::HashMap;

pub use geometry::SurfacePoint;
pub use patch::MIN_CORNER_DISTANCE;

use crate::error::EvalError;
use crate::linalg::CsrMatrix;
use crate::mesh::{ControlMesh, Point};
use patch::{IrregularRule, Patch, PatchWeights};

/// Basis functions of the limit surface at one parametric point of one element: the surface
/// point is `x = sum_i value[i] * X[indices[i]]` for control points `X`, and likewise for the
/// derivatives with respect to `(xi, eta)`.
#[derive(Clone, Debug, Default)]
pub struct BasisAt {
    /// Control-vertex indices (distinct).
    pub indices: Vec<usize>,
    /// `N_i`.
    pub value: Vec<f64>,
    /// `dN_i/dxi`, `dN_i/deta`.
    pub d1: [Vec<f64>; 2],
    /// `d2N_i/dxi2`, `d2N_i/dxi deta`, `d2N_i/deta2`.
    pub d2: [Vec<f64>; 3],
}

impl BasisAt {
    /// Surface point and its first and second parametric derivatives.
    pub fn point(&self, ctrl: &[Point]) -> SurfacePoint {
        let mut p = self.point_first_order(ctrl);
        for (k, &i) in self.indices.iter().enumerate() {
            let x = ctrl[i];
            p.a11 += self.d2[0][k] * x;
            p.a12 += self.d2[1][k] * x;
            p.a22 += self.d2[2][k] * x;
        }
        p
    }

    /// Surface point and its first parametric derivatives (the second ones left zero):
    /// [`Self::point`]'s first pass, so bit for bit its values.
    pub fn point_first_order(&self, ctrl: &[Point]) -> SurfacePoint {
        let mut p = SurfacePoint::default();
        for (k, &i) in self.indices.iter().enumerate() {
            let x = ctrl[i];
            p.x += self.value[k] * x;
            p.a1 += self.d1[0][k] * x;
            p.a2 += self.d1[1][k] * x;
        }
        p
    }

    /// This basis without its second derivatives, for tables that only need
    /// [`Self::point_first_order`] (two fifths of the memory).
    pub fn without_second_derivatives(mut self) -> Self {
        self.d2 = Default::default();
        self
    }

    /// Value of a scalar field given by its control values at this point.
    pub fn interpolate(&self, values: &[f64]) -> f64 {
        self.indices
            .iter()
            .zip(&self.value)
            .map(|(&i, &w)| w * values[i])
            .sum()
    }

    fn from_patch(indices: &[usize], w: PatchWeights, jac: [[f64; 2]; 2]) -> Self {
        // Chain rule: d/dxi_j = sum_i J[i][j] d/dv_i; second derivatives J^T H J.
        let [value, dv, dw, dvv, dvw, dww] = w;
        let n = indices.len();
        let mut d1 = [vec![0.0; n], vec![0.0; n]];
        let mut d2 = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for k in 0..n {
            let (g, h) = reparametrise([dv[k], dw[k]], [dvv[k], dvw[k], dww[k]], jac);
            d1[0][k] = g[0];
            d1[1][k] = g[1];
            for slot in 0..3 {
                d2[slot][k] = h[slot];
            }
        }
        Self {
            indices: indices.to_vec(),
            value,
            d1,
            d2,
        }
    }
}

/// How elements are evaluated: directly from their patches, or through the once-refined
/// mesh when an element has more than one extraordinary corner (the icosahedron itself).
#[derive(Clone, Debug)]
enum Evaluator {
    Direct {
        patches: Vec<Patch>,
        rules: HashMap<usize, IrregularRule>,
    },
    Refined {
        fine: Box<LoopSurface>,
        subdivision: CsrMatrix,
    },
}

/// A Loop subdivision surface (topology and evaluation rules).
#[derive(Clone, Debug)]
pub struct LoopSurface {
    mesh: ControlMesh,
    evaluator: Evaluator,
    limit: limit::LimitMasks,
}

impl LoopSurface {
    /// Prepares evaluation on `mesh`. Every vertex must have valence >= 3 (guaranteed for a
    /// closed manifold without degenerate triangles).
    pub fn new(mesh: ControlMesh) -> Self {
        let patches: Option<Vec<Patch>> = (0..mesh.n_triangles())
            .map(|t| Patch::build(&mesh, t))
            .collect();
        let evaluator = match patches {
            Some(patches) => {
                let mut rules = HashMap::new();
                for p in &patches {
                    if p.valence != 6 {
                        rules
                            .entry(p.valence)
                            .or_insert_with(|| IrregularRule::new(p.valence));
                    }
                }
                Evaluator::Direct { patches, rules }
            }
            None => {
                let (fine, subdivision) = mesh.subdivide();
                Evaluator::Refined {
                    fine: Box::new(LoopSurface::new(fine)),
                    subdivision,
                }
            }
        };
        let limit = limit::LimitMasks::new(&mesh);
        Self {
            mesh,
            evaluator,
            limit,
        }
    }

    /// The control mesh.
    pub fn mesh(&self) -> &ControlMesh {
        &self.mesh
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.mesh.n_triangles()
    }

    /// Number of control points.
    pub fn n_control_points(&self) -> usize {
        self.mesh.n_vertices()
    }

    /// Limit masks (limit positions and tangents at the control vertices).
    pub fn limit(&self) -> &limit::LimitMasks {
        &self.limit
    }

    /// Basis functions at parametric point `(xi, eta)` of element `element`.
    ///
    /// Exact on every patch, including those with an extraordinary corner, provided the point
    /// is not within [`MIN_CORNER_DISTANCE`] (in `v + w`) of that corner, where parametric
    /// derivatives degenerate; use the limit masks there.
    pub fn basis(&self, element: usize, xi: f64, eta: f64) -> Result<BasisAt, EvalError> {
        let tol = 1e-12;
        if element >= self.n_elements() {
            return Err(EvalError::ElementOutOfRange {
                element,
                n_elements: self.n_elements(),
            });
        }
        if !(xi >= -tol && eta >= -tol && xi + eta <= 1.0 + tol) {
            return Err(EvalError::OutsideElement { xi, eta });
        }
        let (xi, eta) = (xi.max(0.0), eta.max(0.0));
        match &self.evaluator {
            Evaluator::Direct { patches, rules } => {
                let patch = &patches[element];
                let ((v, w), jac) = patch.to_patch(xi, eta);
                let weights = if patch.valence == 6 {
                    patch::regular_weights(v, w)
                } else {
                    if v + w < MIN_CORNER_DISTANCE {
                        return Err(EvalError::AtExtraordinaryVertex {
                            element,
                            vertex: patch.indices[0],
                            distance: v + w,
                        });
                    }
                    rules[&patch.valence].weights(v, w)
                };
                Ok(BasisAt::from_patch(&patch.indices, weights, jac))
            }
            Evaluator::Refined { fine, subdivision } => {
                let (child, (xc, ec), jac) = child_coordinates(xi, eta);
                let b = fine.basis(4 * element + child, xc, ec)?;
                Ok(coarsen(&b, subdivision, jac))
            }
        }
    }

    /// Surface point (position and derivatives) at `(xi, eta)` of `element`.
    pub fn evaluate(
        &self,
        ctrl: &[Point],
        element: usize,
        xi: f64,
        eta: f64,
    ) -> Result<SurfacePoint, EvalError> {
        self.check_len(ctrl)?;
        Ok(self.basis(element, xi, eta)?.point(ctrl))
    }

    /// Checks that `ctrl` has one point per control vertex.
    pub fn check_len(&self, ctrl: &[Point]) -> Result<(), EvalError> {
        if ctrl.len() != self.n_control_points() {
            return Err(EvalError::WrongControlCount {
                got: ctrl.len(),
                expected: self.n_control_points(),
            });
        }
        Ok(())
    }
}

/// Chain rule for a linear change of parameters with `jac[i][j] = d(old)_i / d(new)_j`:
/// gradient `J^T g` and Hessian `J^T H J` (stored as `[h11, h12, h22]`).
fn reparametrise(g: [f64; 2], h: [f64; 3], jac: [[f64; 2]; 2]) -> ([f64; 2], [f64; 3]) {
    let hm = [[h[0], h[1]], [h[1], h[2]]];
    let grad = [0, 1].map(|j| jac[0][j] * g[0] + jac[1][j] * g[1]);
    let hess = [(0, 0), (0, 1), (1, 1)].map(|(a, b)| {
        let mut s = 0.0;
        for i in 0..2 {
            for l in 0..2 {
                s += jac[i][a] * hm[i][l] * jac[l][b];
            }
        }
        s
    });
    (grad, hess)
}

/// Polynomial pieces of an element, as triangles in its `(xi, eta)` coordinates.
///
/// A regular element is one quartic polynomial. An element with an extraordinary corner is
/// polynomial on each ring of its subdivision: the sub-triangles A, B, C of
/// [`patch`] at every level `0..depth`, plus the remaining corner triangle of size
/// `2^-depth` (not polynomial; integrate it with care or accept its small share).
pub type Piece = [[f64; 2]; 3];

impl LoopSurface {
    /// The polynomial pieces of `element` down to `depth` rings at an extraordinary corner.
    pub fn pieces(&self, element: usize, depth: usize) -> Vec<Piece> {
        match &self.evaluator {
            Evaluator::Direct { patches, .. } => {
                let patch = &patches[element];
                if patch.valence == 6 {
                    return vec![[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]];
                }
                let mut out = Vec::with_capacity(3 * depth + 1);
                let mut h = 1.0;
                let to_element = |(v, w): (f64, f64)| patch.to_element(v, w);
                for _ in 0..depth {
                    let a = [(0.5, 0.0), (1.0, 0.0), (0.5, 0.5)];
                    let b = [(0.0, 0.5), (0.5, 0.5), (0.0, 1.0)];
                    let c = [(0.5, 0.0), (0.5, 0.5), (0.0, 0.5)];
                    for tri in [a, b, c] {
                        out.push(tri.map(|(v, w)| to_element((h * v, h * w))));
                    }
                    h *= 0.5;
                }
                out.push([(0.0, 0.0), (h, 0.0), (0.0, h)].map(to_element));
                out
            }
            Evaluator::Refined { fine, .. } => (0..4)
                .flat_map(|child| {
                    fine.pieces(4 * element + child, depth)
                        .into_iter()
                        .map(move |piece| piece.map(|[x, y]| parent_coordinates(child, x, y)))
                })
                .collect(),
        }
    }
}

/// Inverse of [`child_coordinates`]: the parent's `(xi, eta)` of point `(x, y)` of `child`.
pub fn parent_coordinates(child: usize, x: f64, y: f64) -> [f64; 2] {
    match child {
        0 => [0.5 * x, 0.5 * y],
        1 => [0.5 * (x + 1.0), 0.5 * y],
        2 => [0.5 * x, 0.5 * (y + 1.0)],
        _ => [0.5 - 0.5 * y, 0.5 * (x + y)],
    }
}

/// Child of the 1-to-4 split containing `(xi, eta)` (children numbered as in
/// [`ControlMesh::subdivide`]), the child's coordinates, and `d(child coords)/d(xi, eta)`.
pub fn child_coordinates(xi: f64, eta: f64) -> (usize, (f64, f64), [[f64; 2]; 2]) {
    if xi + eta <= 0.5 {
        (0, (2.0 * xi, 2.0 * eta), [[2.0, 0.0], [0.0, 2.0]])
    } else if xi >= 0.5 {
        (1, (2.0 * xi - 1.0, 2.0 * eta), [[2.0, 0.0], [0.0, 2.0]])
    } else if eta >= 0.5 {
        (2, (2.0 * xi, 2.0 * eta - 1.0), [[2.0, 0.0], [0.0, 2.0]])
    } else {
        // Middle child (ab, bc, ca): xi_c = 2 xi + 2 eta - 1, eta_c = 1 - 2 xi.
        (
            3,
            (2.0 * xi + 2.0 * eta - 1.0, 1.0 - 2.0 * xi),
            [[2.0, 2.0], [-2.0, 0.0]],
        )
    }
}

/// Expresses a basis on the refined mesh in terms of the coarse control points
/// (`N_coarse = S^T N_fine`) and applies the parameter Jacobian `jac`.
fn coarsen(b: &BasisAt, s: &CsrMatrix, jac: [[f64; 2]; 2]) -> BasisAt {
    let mut slot: HashMap<usize, usize> = HashMap::new();
    let mut out = BasisAt::default();
    for (k, &f) in b.indices.iter().enumerate() {
        for (i, sv) in s.row(f) {
            let pos = *slot.entry(i).or_insert_with(|| {
                out.indices.push(i);
                out.value.push(0.0);
                for d in out.d1.iter_mut().chain(out.d2.iter_mut()) {
                    d.push(0.0);
                }
                out.indices.len() - 1
            });
            out.value[pos] += sv * b.value[k];
            let (g, h) = reparametrise(
                [b.d1[0][k], b.d1[1][k]],
                [b.d2[0][k], b.d2[1][k], b.d2[2][k]],
                jac,
            );
            for (d, gj) in out.d1.iter_mut().zip(g) {
                d[pos] += sv * gj;
            }
            for (d, hj) in out.d2.iter_mut().zip(h) {
                d[pos] += sv * hj;
            }
        }
    }
    out
}
