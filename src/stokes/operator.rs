//! Assembly of the single- and double-layer operators for one geometry, and the solve.

use std::f64::consts::PI;

use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::flow::BackgroundFlow;
use super::kernels::{full, kernels_sym};
use super::rules::{PlanGeometry, StokesQuadParams, StokesRules};
use crate::linalg::{gmres, CsrMatrix, DenseLu, DenseMatrix, GmresError, GmresParams};
use crate::mesh::Point;
use crate::quadrature::QuadratureError;
use crate::surface::LoopSurface;

/// How the double-layer system `A U = b` is solved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum SolveMethod {
    /// Dense LU factorisation (faer), reused for every right-hand side of the geometry.
    Lu,
    /// GMRES on the assembled dense operator.
    Gmres {
        rel_tol: f64,
        restart: usize,
        max_iterations: usize,
    },
}

/// Parameters of the Stokes solver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StokesParams {
    pub quadrature: StokesQuadParams,
    /// Default: LU (measured faster at N <= 3 when several right-hand sides share a geometry).
    pub solve: SolveMethod,
}

impl Default for StokesParams {
    fn default() -> Self {
        Self {
            quadrature: StokesQuadParams::default(),
            solve: SolveMethod::Lu,
        }
    }
}

/// Failures of the Stokes solver.
#[derive(Debug, Error)]
pub enum StokesError {
    #[error("viscosity ratio {0} out of range (allowed: finite, > 0)")]
    ViscosityRatio(f64),
    #[error("{got} control values given, the surface has {expected}")]
    WrongCount { got: usize, expected: usize },
    #[error(transparent)]
    Quadrature(#[from] QuadratureError),
    #[error("velocity solve: {0}")]
    Solve(#[from] GmresError),
    #[error("non-finite velocity at control point {index}: the geometry is degenerate or the solve diverged")]
    NonFinite { index: usize },
}

/// The geometry-independent part: surface, quadrature plans, limit masks.
#[derive(Clone, Debug)]
pub struct StokesSolver {
    surface: LoopSurface,
    rules: StokesRules,
    params: StokesParams,
}

/// Velocity of the membrane.
#[derive(Clone, Debug)]
pub struct Velocity {
    /// Control-point velocities `U` (`u = sum N_i U_i`).
    pub control: Vec<Point>,
    /// Velocities at the collocation (limit) points, `L U`.
    pub collocation: Vec<Point>,
    /// Krylov iterations (0 for a direct solve).
    pub iterations: usize,
}

enum System {
    /// lambda = 1: `A = L` (sparse), solved by GMRES.
    Limit,
    Lu(DenseLu),
    Dense(DenseMatrix),
}

/// The operators of one geometry and viscosity ratio.
pub struct StokesOperator<'a> {
    solver: &'a StokesSolver,
    lambda: f64,
    /// Collocation points (limit points of the control vertices).
    pub collocation: Vec<Point>,
    /// Single layer `(1/8 pi) int G N_i dS` at the collocation points, `3n x 3n`.
    single: DenseMatrix,
    system: System,
}

/// Per-geometry data shared by the assembly and the diagnostics: collocation points, plan
/// geometries of every element (far, near, singular at corners 0..3), element centres and
/// diameters.
struct Prepared {
    collocation: Vec<Point>,
    geo: Vec<[PlanGeometry; 5]>,
    spheres: Vec<(Point, f64)>,
}

impl Prepared {
    fn new(solver: &StokesSolver, ctrl: &[Point]) -> Self {
        let collocation = solver.surface.limit().positions(ctrl);
        let geo = solver
            .rules
            .elements
            .par_iter()
            .map(|p| {
                [
                    p.far.geometry(&p.indices, ctrl),
                    p.near.geometry(&p.indices, ctrl),
                    p.singular[0].geometry(&p.indices, ctrl),
                    p.singular[1].geometry(&p.indices, ctrl),
                    p.singular[2].geometry(&p.indices, ctrl),
                ]
            })
            .collect();
        let spheres = solver
            .surface
            .mesh()
            .triangles()
            .iter()
            .map(|t| {
                let c = (collocation[t[0]] + collocation[t[1]] + collocation[t[2]]) / 3.0;
                let d = (0..3)
                    .map(|k| (collocation[t[k]] - collocation[t[(k + 1) % 3]]).norm())
                    .fold(0.0, f64::max);
                (c, d)
            })
            .collect();
        Self {
            collocation,
            geo,
            spheres,
        }
    }

    /// Plan slot for point `y` on element `e` (triangle `tri`), `y` being the limit point
    /// of control vertex `vertex` if given: 0 far, 1 near, 2 + c singular at corner c.
    fn slot(
        &self,
        y: &Point,
        vertex: Option<usize>,
        e: usize,
        tri: &[usize; 3],
        near_factor: f64,
    ) -> usize {
        match vertex.and_then(|k| tri.iter().position(|&v| v == k)) {
            Some(c) => 2 + c,
            None if (y - self.spheres[e].0).norm() < near_factor * self.spheres[e].1 => 1,
            None => 0,
        }
    }
}

/// Accumulates the single- and double-layer contributions of one element's quadrature
/// points (geometry `g`, basis values `value(q, i)` of its local control points) seen from
/// collocation point `y`, per local control point in symmetric form, and the stresslet
/// flux for the singularity subtraction.
fn accumulate(
    g: &PlanGeometry,
    value: impl Fn(usize, usize) -> f64,
    y: &Point,
    with_double: bool,
    local_s: &mut [[f64; 6]],
    local_d: &mut [[f64; 6]],
    ksum6: &mut [f64; 6],
) {
    for q in 0..g.x.len() {
        let (g6, k6) = kernels_sym(&(g.x[q] - y), &g.ds[q]);
        if with_double {
            for j in 0..6 {
                ksum6[j] += k6[j];
            }
        }
        for (i, (ls, ld)) in local_s.iter_mut().zip(local_d.iter_mut()).enumerate() {
            let ni = value(q, i);
            for j in 0..6 {
                ls[j] += ni * g6[j];
            }
            if with_double {
                for j in 0..6 {
                    ld[j] += ni * k6[j];
                }
            }
        }
    }
}

/// Adds `scale * M` (symmetric, 6 components) to the 3x3 block of column point `i` in a
/// block row of 3 rows of length `width`.
#[inline]
fn scatter_symmetric(rows: &mut [f64], width: usize, i: usize, m: &[f64; 6], scale: f64) {
    let full = [[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]];
    for (a, row) in full.iter().enumerate() {
        for (b, v) in row.iter().enumerate() {
            rows[a * width + dof(i, b)] += scale * v;
        }
    }
}

/// Flat index of component `a` of control point `i`.
#[inline]
fn dof(i: usize, a: usize) -> usize {
    3 * i + a
}

impl StokesSolver {
    /// Tabulates the quadrature plans of `surface`.
    pub fn new(surface: &LoopSurface, params: StokesParams) -> Result<Self, StokesError> {
        let rules = StokesRules::new(surface, params.quadrature)?;
        Ok(Self {
            surface: surface.clone(),
            rules,
            params,
        })
    }

    /// The surface.
    pub fn surface(&self) -> &LoopSurface {
        &self.surface
    }

    /// The parameters.
    pub fn params(&self) -> &StokesParams {
        &self.params
    }

    fn limit(&self) -> &CsrMatrix {
        &self.surface.limit().position
    }

    /// Assembles the operators for control points `ctrl` and viscosity ratio `lambda`.
    pub fn operator(&self, ctrl: &[Point], lambda: f64) -> Result<StokesOperator<'_>, StokesError> {
        if !(lambda.is_finite() && lambda > 0.0) {
            return Err(StokesError::ViscosityRatio(lambda));
        }
        let n = self.surface.n_control_points();
        if ctrl.len() != n {
            return Err(StokesError::WrongCount {
                got: ctrl.len(),
                expected: n,
            });
        }
        let prep = Prepared::new(self, ctrl);
        let with_double = lambda != 1.0;
        let width = 3 * n;
        let rows: Vec<(Vec<f64>, Vec<f64>)> = (0..n)
            .into_par_iter()
            .map(|k| {
                let (mut s_row, mut d_row, ksum6) =
                    self.raw_row(&prep, ctrl, prep.collocation[k], Some(k), with_double);
                let ksum = full(&ksum6);
                let scale = 1.0 / (8.0 * PI);
                s_row.iter_mut().for_each(|v| *v *= scale);
                if with_double {
                    // Subtraction: - u(x0) . sum K, with u(x0) = sum_j L_kj U_j; then
                    // A = L - (1 - lambda)/(8 pi) D.
                    let c = -(1.0 - lambda) * scale;
                    for (j, l) in self.limit().row(k) {
                        for a in 0..3 {
                            for b in 0..3 {
                                d_row[a * width + dof(j, b)] -= l * ksum[(a, b)];
                            }
                        }
                    }
                    d_row.iter_mut().for_each(|v| *v *= c);
                    for (j, l) in self.limit().row(k) {
                        for a in 0..3 {
                            d_row[a * width + dof(j, a)] += l;
                        }
                    }
                }
                (s_row, d_row)
            })
            .collect();
        let mut s_data = Vec::with_capacity(width * width);
        let mut a_data = Vec::with_capacity(if with_double { width * width } else { 0 });
        for (s, d) in rows {
            s_data.extend(s);
            a_data.extend(d);
        }
        let single = DenseMatrix::from_row_major(width, width, &s_data);
        drop(s_data);
        let system = if !with_double {
            System::Limit
        } else {
            let a = DenseMatrix::from_row_major(width, width, &a_data);
            match self.params.solve {
                SolveMethod::Lu => System::Lu(a.lu()),
                SolveMethod::Gmres { .. } => System::Dense(a),
            }
        };
        Ok(StokesOperator {
            solver: self,
            lambda,
            collocation: prep.collocation,
            single,
            system,
        })
    }
}

impl StokesSolver {
    /// Unscaled integrals seen from point `y` (the limit point of control vertex `vertex`,
    /// if given, which makes its elements singular): the block row (3 x 3n) of
    /// `int G N_i dS`, of `int T.n N_i dS` (if `with_double`), and `int T.n dS`
    /// (symmetric), each element with its plan (far, near, adaptive or singular).
    fn raw_row(
        &self,
        prep: &Prepared,
        ctrl: &[Point],
        y: Point,
        vertex: Option<usize>,
        with_double: bool,
    ) -> (Vec<f64>, Vec<f64>, [f64; 6]) {
        let quad = &self.params.quadrature;
        let width = 3 * prep.collocation.len();
        let mut s_row = vec![0.0; 3 * width];
        let mut d_row = if with_double {
            vec![0.0; 3 * width]
        } else {
            Vec::new()
        };
        let mut ksum6 = [0.0; 6];
        let mut local_s: Vec<[f64; 6]> = Vec::new();
        let mut local_d: Vec<[f64; 6]> = Vec::new();
        for (e, tri) in self.surface.mesh().triangles().iter().enumerate() {
            let plans = &self.rules.elements[e];
            let slot = prep.slot(&y, vertex, e, tri, quad.near_factor);
            let m = plans.indices.len();
            local_s.clear();
            local_s.resize(m, [0.0; 6]);
            local_d.clear();
            local_d.resize(m, [0.0; 6]);
            let (centre, diam) = prep.spheres[e];
            if slot == 1 && (y - centre).norm() < quad.adaptive_factor * diam {
                let (g, values) = self.adaptive_plan(e, &y, ctrl, diam, &plans.indices);
                let value = |q: usize, i: usize| values[q * m + i];
                accumulate(
                    &g,
                    value,
                    &y,
                    with_double,
                    &mut local_s,
                    &mut local_d,
                    &mut ksum6,
                );
            } else {
                let plan = match slot {
                    0 => &plans.far,
                    1 => &plans.near,
                    s => &plans.singular[s - 2],
                };
                let value = |q: usize, i: usize| plan.value(q, i, m);
                let g = &prep.geo[e][slot];
                accumulate(
                    g,
                    value,
                    &y,
                    with_double,
                    &mut local_s,
                    &mut local_d,
                    &mut ksum6,
                );
            }
            for (i, &gi) in plans.indices.iter().enumerate() {
                scatter_symmetric(&mut s_row, width, gi, &local_s[i], 1.0);
                if with_double {
                    scatter_symmetric(&mut d_row, width, gi, &local_d[i], 1.0);
                }
            }
        }
        (s_row, d_row, ksum6)
    }

    /// Quadrature points of element `e` for a collocation point `y` very close to it (not a
    /// corner): the parametric triangle is split in four until each part is farther than
    /// `near_factor` times its size from `y` (size estimated as the element diameter `diam`
    /// times the square root of the part's area fraction), or `adaptive_depth` is reached;
    /// then the near rule is applied on the part. Returns the geometry and the basis values
    /// `values[q * m + i]` of the element's `m` local control points `indices`.
    fn adaptive_plan(
        &self,
        e: usize,
        y: &Point,
        ctrl: &[Point],
        diam: f64,
        indices: &[usize],
    ) -> (PlanGeometry, Vec<f64>) {
        let quad = &self.params.quadrature;
        let rule = crate::quadrature::TriangleRule::with_degree(quad.near_degree)
            .expect("degree validated when the plans were built");
        let m = indices.len();
        let mut g = PlanGeometry::default();
        let mut values = Vec::new();
        let mut stack = vec![([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0usize)];
        while let Some((t, depth)) = stack.pop() {
            let c = [
                (t[0][0] + t[1][0] + t[2][0]) / 3.0,
                (t[0][1] + t[1][1] + t[2][1]) / 3.0,
            ];
            let centre = self
                .surface
                .evaluate(ctrl, e, c[0], c[1])
                .expect("part centres lie inside the element")
                .x;
            let size = diam * 0.5f64.powi(depth as i32);
            if depth < quad.adaptive_depth && (centre - y).norm() < quad.near_factor * size {
                let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                let (ab, bc, ca) = (mid(t[0], t[1]), mid(t[1], t[2]), mid(t[2], t[0]));
                for child in [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [ab, bc, ca]] {
                    stack.push((child, depth + 1));
                }
                continue;
            }
            let sub = rule.mapped(t);
            for (&[xi, eta], &w) in sub.points.iter().zip(&sub.weights) {
                let b = self
                    .surface
                    .basis(e, xi, eta)
                    .expect("adaptive points lie inside the element");
                let p = b.point(ctrl);
                g.x.push(p.x);
                g.ds.push(p.area_vector() * w);
                let start = values.len();
                values.resize(start + m, 0.0);
                for (k, &gi) in b.indices.iter().enumerate() {
                    let slot = indices
                        .iter()
                        .position(|&x| x == gi)
                        .expect("basis within the element's patch");
                    values[start + slot] = b.value[k];
                }
            }
        }
        (g, values)
    }

    /// Diagnostic: `int_S T(x - x0) . n dS` at every collocation point `x0` with the same
    /// plans as the operator (exactly `-4 pi I` for a closed smooth surface).
    pub fn stresslet_flux(&self, ctrl: &[Point]) -> Vec<Matrix3<f64>> {
        let prep = Prepared::new(self, ctrl);
        (0..prep.collocation.len())
            .into_par_iter()
            .map(|k| {
                full(
                    &self
                        .raw_row(&prep, ctrl, prep.collocation[k], Some(k), true)
                        .2,
                )
            })
            .collect()
    }

    /// Diagnostic: `int_S T(x - y) . n dS` at arbitrary points `y` (`-8 pi I` inside, 0
    /// outside a closed surface), with the far, near and adaptive plans.
    pub fn stresslet_flux_at(&self, ctrl: &[Point], points: &[Point]) -> Vec<Matrix3<f64>> {
        let prep = Prepared::new(self, ctrl);
        points
            .par_iter()
            .map(|&y| full(&self.raw_row(&prep, ctrl, y, None, true).2))
            .collect()
    }
}

fn flatten(v: &[Point]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn unflatten(v: &[f64]) -> Vec<Point> {
    v.chunks(3).map(|c| Point::new(c[0], c[1], c[2])).collect()
}

impl StokesOperator<'_> {
    /// The viscosity ratio.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Velocity of the membrane for the force density with control coefficients `force`
    /// (`f = sum N_i q_i`, the force per area the membrane exerts on the fluid) in the
    /// background flow `flow`.
    pub fn velocity(
        &self,
        force: &[Point],
        flow: &BackgroundFlow,
    ) -> Result<Velocity, StokesError> {
        let n = self.collocation.len();
        if force.len() != n {
            return Err(StokesError::WrongCount {
                got: force.len(),
                expected: n,
            });
        }
        let mut rhs = self.single.mul_vec(&flatten(force));
        for (k, y) in self.collocation.iter().enumerate() {
            let u = flow.velocity(y);
            for a in 0..3 {
                rhs[dof(k, a)] += u[a];
            }
        }
        let limit = self.solver.limit();
        let gmres_params = match self.solver.params.solve {
            SolveMethod::Gmres {
                rel_tol,
                restart,
                max_iterations,
            } => GmresParams {
                rel_tol,
                restart,
                max_iterations,
            },
            SolveMethod::Lu => GmresParams {
                rel_tol: 1e-13,
                ..GmresParams::default()
            },
        };
        let (x, iterations) = match &self.system {
            System::Lu(lu) => (lu.solve(&rhs), 0),
            System::Dense(a) => {
                let mut x = rhs.clone();
                let rep = gmres(
                    |v, out| out.copy_from_slice(&a.mul_vec(v)),
                    &rhs,
                    &mut x,
                    &gmres_params,
                )?;
                (x, rep.iterations)
            }
            System::Limit => {
                let mut x = rhs.clone();
                let op = |v: &[f64], out: &mut [f64]| {
                    let p = limit.apply(&unflatten(v));
                    out.copy_from_slice(&flatten(&p));
                };
                let rep = gmres(op, &rhs, &mut x, &gmres_params)?;
                (x, rep.iterations)
            }
        };
        let control = unflatten(&x);
        if let Some(index) = control
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(StokesError::NonFinite { index });
        }
        let collocation = limit.apply(&control);
        Ok(Velocity {
            control,
            collocation,
            iterations,
        })
    }
}
