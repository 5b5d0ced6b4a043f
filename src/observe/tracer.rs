//! Surface tracers: material points of a layer that moves tangentially relative to the mesh
//! (the bilayer of the double-layer models, which slides over the cytoskeleton; the lipid of
//! the pure vesicle, whose mesh moves with the normal velocity only).
//!
//! A tracer is a parametric location `(e, xi, eta)` on the Loop surface carried by the mesh
//! (control points `X(t)`). It is a material point of a layer with velocity `v_L` (a Loop
//! field given by control coefficients, like every velocity of the models): `dp/dt =
//! v_L(p)`. Between two states of the run, `(X_n, V_n)` and `(X_{n+1}, V_{n+1})`, a step of
//! length `h` is Heun's rule in space followed by the nearest-point projection `P` onto the
//! end surface (second order in `h`; the projection moves the point by `O(h^3)`, the
//! distance by which the rule leaves the surface):
//!
//! ```text
//! p* = p_n + h v_L(p_n; n),      p_{n+1} = P[ p_n + h/2 (v_L(p_n; n) + v_L(P p*; n+1)) ]
//! ```
//!
//! Working in space rather than in the parameter plane keeps the rule independent of the
//! element charts, which around an extraordinary vertex are glued with a jump of the
//! parametric derivatives.
//!
//! Nearest point: Gauss-Newton `xi <- xi + g^-1 [a_a . (p - x(xi))]` (`a_a = dx/dxi^a`,
//! `g = a_a . a_b`) from the previous location. A parametric displacement that leaves the
//! element continues in the neighbour by the affine unfolding across the shared edge: with
//! barycentrics `lambda` and `k` the local vertex opposite that edge (`lambda_k < 0` past
//! it), the neighbour's barycentrics are `lambda_p + lambda_k` at the two shared vertices and
//! `-lambda_k` at its far vertex. The map is linear in `lambda`, so it carries displacement
//! vectors too; on the regular part of the mesh it is the planar lattice chart of the box
//! spline.
//!
//! Accuracy and cost (`cargo test --release --test physics tracer:: -- --nocapture`, numbers in the
//! tests' doc): the layer turning about z over a sphere whose mesh turns at half its rate
//! returns to its start within the surface's deviation from the sphere; the temporal
//! self-convergence rate is 2. Cost (`rbcflow bench dynamics --levels 2`, field
//! `markers_step_s`): 0.2-0.3 ms for the three markers of a scene run per step of 0.1 t* at
//! level 2, against 0.19-0.29 s for one model evaluation.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::mesh::{ControlMesh, Point};
use crate::surface::{BasisAt, LoopSurface};

/// Parametric location of a tracer: element and `(xi, eta)` in its reference triangle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceLocation {
    pub element: usize,
    pub xi: f64,
    pub eta: f64,
}

impl SurfaceLocation {
    /// The corner of an element at control vertex `vertex` (moved inside the element by
    /// `1e-9` in barycentrics, so that an extraordinary corner can be evaluated).
    pub fn at_vertex(mesh: &ControlMesh, vertex: usize) -> Option<Self> {
        let (element, tri) = mesh
            .triangles()
            .iter()
            .enumerate()
            .find(|(_, t)| t.contains(&vertex))?;
        let k = tri.iter().position(|&v| v == vertex)?;
        let mut l = [0.5e-9; 3];
        l[k] = 1.0 - 1e-9;
        Some(Self {
            element,
            xi: l[1],
            eta: l[2],
        })
    }

    fn barycentrics(&self) -> [f64; 3] {
        [1.0 - self.xi - self.eta, self.xi, self.eta]
    }
}

/// Failure to move a tracer.
#[derive(Debug, thiserror::Error)]
pub enum TracerError {
    #[error(transparent)]
    Eval(#[from] EvalError),
    #[error("tracer crossed more than {0} element edges in one step (step too long for the mesh)")]
    TooManyCrossings(usize),
    #[error("projection onto the surface did not converge in {iterations} iterations")]
    NoProjection { iterations: usize },
    #[error("degenerate metric at element {element} ({xi}, {eta})")]
    Degenerate { element: usize, xi: f64, eta: f64 },
}

/// Largest number of edges crossed in one displacement.
const MAX_CROSSINGS: usize = 256;

/// Across edge `k` (opposite local vertex `k`) of an element: the neighbour and, for each of
/// its local vertices, the local index in this element of the same vertex (`None`: the far
/// vertex).
#[derive(Clone, Copy, Debug)]
struct Across {
    element: usize,
    local: [Option<usize>; 3],
}

/// Tracers on a Loop surface: the edge adjacency of its elements.
#[derive(Clone, Debug)]
pub struct Tracers {
    across: Vec<[Across; 3]>,
}

impl Tracers {
    /// Adjacency of `mesh` (closed, consistently oriented).
    pub fn new(mesh: &ControlMesh) -> Self {
        let tris = mesh.triangles();
        let mut by_edge = std::collections::HashMap::new();
        for (e, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                by_edge.insert((a, b), e);
            }
        }
        let across = tris
            .iter()
            .map(|t| {
                [0, 1, 2].map(|k| {
                    let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                    // The twin directed edge (b, a) belongs to the neighbour.
                    let n = by_edge[&(b, a)];
                    let local = tris[n].map(|v| t.iter().position(|&u| u == v));
                    Across { element: n, local }
                })
            })
            .collect();
        Self { across }
    }

    /// Position of a tracer on the surface with control points `ctrl`.
    pub fn position(
        &self,
        surface: &LoopSurface,
        loc: &SurfaceLocation,
        ctrl: &[Point],
    ) -> Result<Point, TracerError> {
        Ok(basis(surface, loc)?.point(ctrl).x)
    }

    /// Value at `loc` of the Loop field with control coefficients `field`.
    pub fn field_at(
        &self,
        surface: &LoopSurface,
        loc: &SurfaceLocation,
        field: &[Point],
    ) -> Result<Point, TracerError> {
        let b = basis(surface, loc)?;
        Ok(b.indices
            .iter()
            .zip(&b.value)
            .fold(Point::zeros(), |acc, (&i, &n)| acc + n * field[i]))
    }

    /// Moves `loc` by the parametric displacement `d` (in its element's chart), crossing
    /// edges by the unfolding of the module documentation.
    pub fn displace(
        &self,
        loc: &SurfaceLocation,
        d: Vector2<f64>,
    ) -> Result<SurfaceLocation, TracerError> {
        let mut l = loc.barycentrics();
        let mut dl = [-d.x - d.y, d.x, d.y];
        let mut e = loc.element;
        for _ in 0..MAX_CROSSINGS {
            // Largest s in [0, 1] with l + s dl inside; the edge reached first.
            let mut s = 1.0;
            let mut exit = None;
            for k in 0..3 {
                if dl[k] < 0.0 && l[k] + s * dl[k] < 0.0 {
                    s = (-l[k] / dl[k]).max(0.0);
                    exit = Some(k);
                }
            }
            for k in 0..3 {
                l[k] += s * dl[k];
                dl[k] *= 1.0 - s;
            }
            let Some(k) = exit else {
                return Ok(SurfaceLocation {
                    element: e,
                    xi: l[1].max(0.0),
                    eta: l[2].max(0.0),
                });
            };
            l[k] = 0.0;
            let a = self.across[e][k];
            let unfold = |v: &[f64; 3]| -> [f64; 3] {
                a.local.map(|p| match p {
                    Some(p) => v[p] + v[k],
                    None => -v[k],
                })
            };
            l = unfold(&l);
            dl = unfold(&dl);
            e = a.element;
        }
        Err(TracerError::TooManyCrossings(MAX_CROSSINGS))
    }

    /// The point of the surface `ctrl` nearest to `p`, by Gauss-Newton iterations
    /// `xi <- xi + g^-1 [a_a . (p - x(xi))]` from `hint` (which must be within a fraction of
    /// the local radius of curvature of the answer).
    pub fn project(
        &self,
        surface: &LoopSurface,
        p: &Point,
        hint: &SurfaceLocation,
        ctrl: &[Point],
    ) -> Result<SurfaceLocation, TracerError> {
        let mut loc = *hint;
        for _ in 0..PROJECTION_ITERATIONS {
            let sp = basis(surface, &loc)?.point(ctrl);
            let r = p - sp.x;
            let rhs = Vector2::new(sp.a1.dot(&r), sp.a2.dot(&r));
            let d =
                sp.metric()
                    .try_inverse()
                    .map(|gi| gi * rhs)
                    .ok_or(TracerError::Degenerate {
                        element: loc.element,
                        xi: loc.xi,
                        eta: loc.eta,
                    })?;
            loc = self.displace(&loc, d)?;
            // Length of the tangential correction just made.
            if (d.x * sp.a1 + d.y * sp.a2).norm() <= PROJECTION_TOL * (1.0 + r.norm()) {
                return Ok(loc);
            }
        }
        Err(TracerError::NoProjection {
            iterations: PROJECTION_ITERATIONS,
        })
    }

    /// [`Tracers::step`] split into substeps, each carrying the point at most
    /// [`MAX_STEP_FRACTION`] of the local element size (`sqrt |a_1 x a_2|`), on the states
    /// interpolated linearly in time, so that the nearest-point iterations always start close
    /// to their answer.
    pub fn advance(
        &self,
        surface: &LoopSurface,
        loc: &SurfaceLocation,
        (x0, v0): (&[Point], &[Point]),
        (x1, v1): (&[Point], &[Point]),
        h: f64,
    ) -> Result<SurfaceLocation, TracerError> {
        let b = basis(surface, loc)?;
        let size = b.point(x0).jacobian().sqrt();
        let speed = self.field_at(surface, loc, v0)?.norm();
        let n = ((h * speed / (MAX_STEP_FRACTION * size)).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        if n == 1 {
            return self.step(surface, loc, (x0, v0), (x1, v1), h);
        }
        let lerp = |a: &[Point], b: &[Point], s: f64| -> Vec<Point> {
            a.iter().zip(b).map(|(p, q)| p + s * (q - p)).collect()
        };
        let mut l = *loc;
        let (mut xa, mut va) = (x0.to_vec(), v0.to_vec());
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let (xb, vb) = (lerp(x0, x1, s), lerp(v0, v1, s));
            l = self.step(surface, &l, (&xa, &va), (&xb, &vb), h / n as f64)?;
            (xa, va) = (xb, vb);
        }
        Ok(l)
    }

    /// One Heun step of length `h` of a material point of the layer whose velocity has
    /// control coefficients `v0` on the surface `ctrl0` at the start and `v1` on `ctrl1` at
    /// the end: `p* = p_n + h v(p_n)`, `p_{n+1} = p_n + h/2 [v(p_n) + v(P1 p*)]`, projected
    /// onto the end surface (`P1`: nearest point of the surface `ctrl1`).
    pub fn step(
        &self,
        surface: &LoopSurface,
        loc: &SurfaceLocation,
        (ctrl0, v0): (&[Point], &[Point]),
        (ctrl1, v1): (&[Point], &[Point]),
        h: f64,
    ) -> Result<SurfaceLocation, TracerError> {
        let p = self.position(surface, loc, ctrl0)?;
        let k1 = self.field_at(surface, loc, v0)?;
        let trial = self.project(surface, &(p + h * k1), loc, ctrl1)?;
        let k2 = self.field_at(surface, &trial, v1)?;
        self.project(surface, &(p + 0.5 * h * (k1 + k2)), &trial, ctrl1)
    }
}

/// Largest displacement of one tracer step, as a fraction of the local element size.
pub const MAX_STEP_FRACTION: f64 = 0.25;
/// Largest number of substeps a step is split into.
const MAX_SUBSTEPS: usize = 10_000;

/// Largest number of Gauss-Newton iterations of [`Tracers::project`].
const PROJECTION_ITERATIONS: usize = 50;
/// Relative size of the last tangential correction at which a projection has converged.
const PROJECTION_TOL: f64 = 1e-13;

/// Basis at a tracer; a point within the degenerate neighbourhood of an extraordinary corner
/// is evaluated `1e-9` further inside (a displacement far below any mesh size).
fn basis(surface: &LoopSurface, loc: &SurfaceLocation) -> Result<BasisAt, EvalError> {
    match surface.basis(loc.element, loc.xi, loc.eta) {
        Err(EvalError::AtExtraordinaryVertex { .. }) => {
            let c = 1.0 / 3.0;
            let s = 1e-9;
            surface.basis(
                loc.element,
                loc.xi + s * (c - loc.xi),
                loc.eta + s * (c - loc.eta),
            )
        }
        r => r,
    }
}

/// Material points of a layer followed along a run: each starts at the limit point of a
/// control vertex and is advanced by [`Tracers::step`] between consecutive accepted states.
/// A tracer that cannot be moved (failed projection) is lost: its error is kept and its
/// position reported as `None` from then on; the others go on.
#[derive(Clone, Debug)]
pub struct LayerMarkers {
    tracers: Tracers,
    state: MarkersState,
}

/// What [`LayerMarkers`] carries from step to step (saved with a resumable run).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarkersState {
    /// Location of each marker, or why it was lost.
    pub locations: Vec<Result<SurfaceLocation, String>>,
    /// Time, control points and layer velocity of the last state seen.
    pub last: Option<(f64, Vec<Point>, Vec<Point>)>,
}

impl LayerMarkers {
    /// Markers at the limit points of `vertices` of `mesh`.
    pub fn at_vertices(mesh: &ControlMesh, vertices: &[usize]) -> Self {
        let locations = vertices
            .iter()
            .map(|&v| {
                SurfaceLocation::at_vertex(mesh, v).ok_or(format!("vertex {v} is in no element"))
            })
            .collect();
        Self {
            tracers: Tracers::new(mesh),
            state: MarkersState {
                locations,
                last: None,
            },
        }
    }

    /// Markers on `mesh` continuing from a saved state.
    pub fn from_state(mesh: &ControlMesh, state: MarkersState) -> Self {
        Self {
            tracers: Tracers::new(mesh),
            state,
        }
    }

    /// The state to save.
    pub fn state(&self) -> &MarkersState {
        &self.state
    }

    /// Takes the state at time `t` (control points `ctrl`, layer velocity coefficients
    /// `velocity`), moving the markers from the previous state by one step.
    /// ([`Tracers::advance`]: long steps are split).
    pub fn advance(&mut self, surface: &LoopSurface, t: f64, ctrl: &[Point], velocity: &[Point]) {
        if let Some((t0, x0, v0)) = &self.state.last {
            let h = t - t0;
            if h > 0.0 {
                for loc in self.state.locations.iter_mut() {
                    if let Ok(l) = loc {
                        *loc = self
                            .tracers
                            .advance(surface, l, (x0, v0), (ctrl, velocity), h)
                            .map_err(|e| format!("lost at t* = {t}: {e}"));
                    }
                }
            }
        }
        self.state.last = Some((t, ctrl.to_vec(), velocity.to_vec()));
    }

    /// Current positions on the surface `ctrl` (`None`: lost).
    pub fn positions(&self, surface: &LoopSurface, ctrl: &[Point]) -> Vec<Option<Point>> {
        self.state
            .locations
            .iter()
            .map(|l| {
                l.as_ref()
                    .ok()
                    .and_then(|l| self.tracers.position(surface, l, ctrl).ok())
            })
            .collect()
    }

    /// Why each lost marker was lost.
    pub fn errors(&self) -> Vec<Option<String>> {
        self.state
            .locations
            .iter()
            .map(|l| l.clone().err())
            .collect()
    }
}
