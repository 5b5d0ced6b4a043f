//! Assembly of the single- and double-layer operators for one geometry, and the solve.

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::adaptive::{self, PartBasis};
use super::assembly::{
    add_element, cloud_kernels, contract_element, transpose, Cloud, RowMajor, Tables,
};
use super::flow::BackgroundFlow;
use super::kernels::full;
use super::rules::{PlanGeometry, StokesQuadParams, StokesRules};
use crate::linalg::{gmres, CsrMatrix, DenseLu, GmresError, GmresParams};
use crate::mesh::{flatten, unflatten, Point};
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
    /// Wielandt deflation of the volume mode ([`StokesSolver::operator_deflated`]); off by
    /// default, and then not serialised, so that the keys of earlier scenes are unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub deflate_volume: bool,
}

impl Default for StokesParams {
    fn default() -> Self {
        Self {
            quadrature: StokesQuadParams::default(),
            solve: SolveMethod::Lu,
            deflate_volume: false,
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
    /// The limit-position mask `L` (shared with every operator).
    limit: Arc<CsrMatrix>,
    rules: StokesRules,
    tables: Tables,
    params: StokesParams,
    /// The basis of the adaptive split's parts, remembered (`adaptive`; shared by clones:
    /// it depends on the surface and the near rule only).
    part_basis: Arc<PartBasis>,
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
    Dense(RowMajor),
}

/// The operators of one geometry and viscosity ratio. Self-contained (no borrow of the
/// solver), so that it can be kept with an evaluation and reused by a linearisation of the
/// same geometry ([`Self::control`]).
pub struct StokesOperator {
    /// The limit-position mask `L`.
    limit: Arc<CsrMatrix>,
    /// How `A U = b` is solved.
    solve: SolveMethod,
    /// The control points the operator was assembled for.
    control: Vec<Point>,
    lambda: f64,
    /// Collocation points (limit points of the control vertices).
    pub collocation: Vec<Point>,
    /// Single layer `(1/8 pi) int G N_i dS` at the collocation points, `3n x 3n`.
    single: RowMajor,
    system: System,
}

/// Per-geometry data shared by the assembly and the diagnostics: collocation points, plan
/// geometries of every element (far, near; the singular ones, each used by one collocation
/// point only, are computed when needed), element centres and diameters.
struct Prepared {
    collocation: Vec<Point>,
    near: Vec<Cloud>,
    spheres: Vec<(Point, f64)>,
    /// The far points of all elements, in element order.
    cloud: Cloud,
}

/// Per-thread scratch of [`StokesSolver::point_row`].
#[derive(Default)]
struct Scratch {
    kern: Vec<f64>,
    row: Vec<f64>,
    tmp: Vec<f64>,
    special: Vec<(usize, usize)>,
}

impl Prepared {
    fn new(solver: &StokesSolver, ctrl: &[Point]) -> Self {
        let collocation = solver.surface.limit().positions(ctrl);
        let (far, near): (Vec<Cloud>, Vec<Cloud>) = solver
            .rules
            .elements
            .par_iter()
            .map(|p| {
                (
                    p.far.cloud(&p.indices, ctrl),
                    p.near.cloud(&p.indices, ctrl),
                )
            })
            .unzip();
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
        let mut cloud = Cloud::default();
        for g in &far {
            cloud.extend(g);
        }
        Self {
            collocation,
            near,
            spheres,
            cloud,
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

/// Position of component `(a, b)` in a symmetric 3x3 matrix `(xx, xy, xz, yy, yz, zz)`.
const SYM: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];

/// Flat index of component `a` of control point `i`.
#[inline]
fn dof(i: usize, a: usize) -> usize {
    3 * i + a
}

impl StokesSolver {
    /// Tabulates the quadrature plans of `surface`.
    pub fn new(surface: &LoopSurface, params: StokesParams) -> Result<Self, StokesError> {
        let rules = StokesRules::new(surface, params.quadrature)?;
        let tables = Tables::new(&rules);
        Ok(Self {
            surface: surface.clone(),
            limit: Arc::new(surface.limit().position.clone()),
            part_basis: Arc::new(PartBasis::new(surface.n_elements())),
            rules,
            tables,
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

    /// Parts of the adaptive split whose basis this solver (and its clones) remember, and
    /// how many of them hold the near rule's points (module `adaptive`): a diagnostic of
    /// what the memo holds (about 0.6 kB a part, 4 kB more for a final part at the default rule).
    pub fn adaptive_parts(&self) -> (usize, usize) {
        self.part_basis.counts()
    }

    fn limit(&self) -> &CsrMatrix {
        &self.limit
    }

    /// Assembles the operators for control points `ctrl` and viscosity ratio `lambda`.
    pub fn operator(&self, ctrl: &[Point], lambda: f64) -> Result<StokesOperator, StokesError> {
        self.assemble(ctrl, lambda, None)
    }

    /// [`Self::operator`] with the volume mode deflated (Wielandt; Pozrikidis 1992, sec.
    /// 4.5): the system `A U = b` becomes
    ///
    /// ```text
    /// A' U = A U + (1 - lambda)/2 nu(x0) (w . U) / S_h = b,
    /// ```
    ///
    /// with `w = dV_h/dX` (`volume_gradient`, so `w . U = dV_h/dt`, exact for the discrete
    /// surface), `nu_k = w_k / |w_k|` the unit normal at collocation point `k` and
    /// `S_h = area`. Why: the single layer and a linear flow have no flux through `S`,
    /// and `n` is the left null vector of `1/2 - K` (`K` the double-layer operator), so
    /// projecting the equation on `n` gives `lambda int u.n dS = int n.(rhs) dS = 0`: a
    /// quadrature error `e` of the right-hand side becomes a volume flux `e / lambda`,
    /// the error that made the vesicle at lambda = 0.01 lose 5 % of its volume in 4.7 t*
    /// (the `extremes` study). The added term vanishes for any velocity without flux, so
    /// the exact solution is unchanged; on the normal mode it adds `(1 - lambda)/2`, and
    /// the projected equation reads `(1 + lambda)/2 int u.n dS = int n.(rhs)`: the
    /// amplification `1/lambda` becomes `2/(1 + lambda)`. For lambda >= 1 the mode's
    /// eigenvalue `lambda` is already at least `(1 + lambda)/2` (the shift would double
    /// the flux error at large lambda: measured, `tests/physics/stokes.rs`), so nothing is added.
    ///
    /// Measured (`tests/physics/stokes.rs::deflating_the_volume_mode_removes_the_flux_error_at_small_lambda`,
    /// discocyte at level 2 under `f = n`, exact `u = 0`): the flux `(1/V) dV_h/dt` goes
    /// from 1.19e-2 to 2.4e-4 at lambda = 0.01, 1.2e-3 to 2.2e-4 at 0.1, 2.9e-4 to 1.7e-4
    /// at 0.417; `max |u|` from 4.8e-3 to 1.6e-3 at lambda = 0.01 (the rest is error
    /// without flux). Cost: one `3n x 3n` rank-one update, negligible beside the assembly.
    pub fn operator_deflated(
        &self,
        ctrl: &[Point],
        lambda: f64,
        volume_gradient: &[Point],
        area: f64,
    ) -> Result<StokesOperator, StokesError> {
        if volume_gradient.len() != ctrl.len() {
            return Err(StokesError::WrongCount {
                got: volume_gradient.len(),
                expected: ctrl.len(),
            });
        }
        self.assemble(ctrl, lambda, Some((volume_gradient, area)))
    }

    fn assemble(
        &self,
        ctrl: &[Point],
        lambda: f64,
        deflation: Option<(&[Point], f64)>,
    ) -> Result<StokesOperator, StokesError> {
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
        let scale = 1.0 / (8.0 * PI);
        let mut s_data = vec![0.0; width * width];
        let mut a_data = if with_double {
            vec![0.0; width * width]
        } else {
            Vec::new()
        };
        let s_rows = s_data.par_chunks_mut(3 * width);
        if with_double {
            // A = L - (1 - lambda)/(8 pi) (D - (sum K) L), the subtraction being
            // - u(x0) . sum K with u(x0) = sum_j L_kj U_j.
            let c = -(1.0 - lambda) * scale;
            s_rows
                .zip(a_data.par_chunks_mut(3 * width))
                .enumerate()
                .for_each_init(Scratch::default, |scratch, (k, (s_row, a_row))| {
                    let ksum =
                        self.point_row::<12>(&prep, ctrl, prep.collocation[k], Some(k), scratch);
                    for (j, r) in scratch.row.chunks_exact(12).enumerate() {
                        for a in 0..3 {
                            for b in 0..3 {
                                s_row[a * width + dof(j, b)] = scale * r[SYM[a][b]];
                                a_row[a * width + dof(j, b)] = c * r[6 + SYM[a][b]];
                            }
                        }
                    }
                    for (j, l) in self.limit().row(k) {
                        for a in 0..3 {
                            for b in 0..3 {
                                a_row[a * width + dof(j, b)] -= c * l * ksum[SYM[a][b]];
                            }
                            a_row[a * width + dof(j, a)] += l;
                        }
                    }
                });
        } else {
            s_rows
                .enumerate()
                .for_each_init(Scratch::default, |scratch, (k, s_row)| {
                    self.point_row::<6>(&prep, ctrl, prep.collocation[k], Some(k), scratch);
                    for (j, r) in scratch.row.chunks_exact(6).enumerate() {
                        for a in 0..3 {
                            for b in 0..3 {
                                s_row[a * width + dof(j, b)] = scale * r[SYM[a][b]];
                            }
                        }
                    }
                });
        }
        if let (true, Some((w, area))) = (with_double && lambda < 1.0, deflation) {
            let beta = 0.5 * (1.0 - lambda) / area;
            a_data
                .par_chunks_mut(3 * width)
                .enumerate()
                .for_each(|(k, a_row)| {
                    let nu = w[k] / w[k].norm();
                    for a in 0..3 {
                        for (j, wj) in w.iter().enumerate() {
                            for b in 0..3 {
                                a_row[a * width + dof(j, b)] += beta * nu[a] * wj[b];
                            }
                        }
                    }
                });
        }
        let single = RowMajor {
            n: width,
            data: s_data,
        };
        let system = if !with_double {
            System::Limit
        } else {
            match self.params.solve {
                SolveMethod::Lu => System::Lu(DenseLu::from_row_major(width, &a_data)),
                SolveMethod::Gmres { .. } => System::Dense(RowMajor {
                    n: width,
                    data: a_data,
                }),
            }
        };
        Ok(StokesOperator {
            limit: self.limit.clone(),
            solve: self.params.solve,
            control: ctrl.to_vec(),
            lambda,
            collocation: prep.collocation,
            single,
            system,
        })
    }
}

impl StokesSolver {
    /// Unscaled integrals seen from point `y` (the limit point of control vertex `vertex`,
    /// if given, which makes its elements singular), each element with its plan (far, near,
    /// adaptive or singular): `scratch.row[W * i..W * (i + 1)]` receives the symmetric
    /// components of `int G N_i dS` and (if `W = 12`) of `int T.n N_i dS` for every control
    /// point `i`; returns `int T.n dS` (symmetric; zero if `W = 6`).
    fn point_row<const W: usize>(
        &self,
        prep: &Prepared,
        ctrl: &[Point],
        y: Point,
        vertex: Option<usize>,
        scratch: &mut Scratch,
    ) -> [f64; 6] {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the features were detected at run time.
                return unsafe { self.point_row_avx2::<W>(prep, ctrl, y, vertex, scratch) };
            }
        }
        self.point_row_impl::<W, false>(prep, ctrl, y, vertex, scratch)
    }

    /// [`Self::point_row_impl`] compiled for AVX2 (the default target has only SSE2).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn point_row_avx2<const W: usize>(
        &self,
        prep: &Prepared,
        ctrl: &[Point],
        y: Point,
        vertex: Option<usize>,
        scratch: &mut Scratch,
    ) -> [f64; 6] {
        self.point_row_impl::<W, true>(prep, ctrl, y, vertex, scratch)
    }

    /// The body of [`Self::point_row`]; `F`: fused multiply-adds in the contractions.
    #[inline(always)]
    fn point_row_impl<const W: usize, const F: bool>(
        &self,
        prep: &Prepared,
        ctrl: &[Point],
        y: Point,
        vertex: Option<usize>,
        scratch: &mut Scratch,
    ) -> [f64; 6] {
        let quad = &self.params.quadrature;
        let tables = &self.tables;
        let n = prep.collocation.len();
        let Scratch {
            kern,
            row,
            tmp,
            special,
        } = scratch;
        kern.resize(prep.cloud.len() * W, 0.0);
        cloud_kernels::<W>(&prep.cloud, &y, kern);
        special.clear();
        row.clear();
        row.resize(n * W, 0.0);
        let mut ksum = [0.0; 6];
        for (e, tri) in self.surface.mesh().triangles().iter().enumerate() {
            let slot = prep.slot(&y, vertex, e, tri, quad.near_factor);
            if slot == 0 {
                let plans = &self.rules.elements[e];
                contract_element::<W, F>(
                    &kern[tables.far_start[e] * W..tables.far_start[e + 1] * W],
                    plans.far.values(plans.indices.len()),
                    &plans.indices,
                    row,
                    &mut ksum,
                );
            } else {
                special.push((e, slot));
            }
        }
        for &(e, slot) in special.iter() {
            let plans = &self.rules.elements[e];
            let (centre, diam) = prep.spheres[e];
            if slot == 1 && (y - centre).norm() < quad.adaptive_factor * diam {
                let (g, values) = self.adaptive_plan(e, &y, ctrl, diam, &plans.indices);
                let m = plans.indices.len();
                let vt = transpose(|q, i| values[q * m + i], g.x.len(), m);
                add_element::<W, F>(
                    &Cloud::from(&g),
                    &vt,
                    &plans.indices,
                    &y,
                    row,
                    &mut ksum,
                    tmp,
                );
            } else if slot == 1 {
                add_element::<W, F>(
                    &prep.near[e],
                    plans.near.values(plans.indices.len()),
                    &plans.indices,
                    &y,
                    row,
                    &mut ksum,
                    tmp,
                );
            } else {
                let plan = &plans.singular[slot - 2];
                add_element::<W, F>(
                    &plan.cloud(&plans.indices, ctrl),
                    plan.values(plans.indices.len()),
                    &plans.indices,
                    &y,
                    row,
                    &mut ksum,
                    tmp,
                );
            }
        }
        ksum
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
        let mut stack = vec![([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0usize, adaptive::ROOT)];
        while let Some((t, depth, key)) = stack.pop() {
            let part = self.part_basis.part(e, key, || {
                let c = [
                    (t[0][0] + t[1][0] + t[2][0]) / 3.0,
                    (t[0][1] + t[1][1] + t[2][1]) / 3.0,
                ];
                self.surface
                    .basis(e, c[0], c[1])
                    .expect("part centres lie inside the element")
                    .without_second_derivatives()
            });
            let centre = part.centre.point_first_order(ctrl).x;
            let size = diam * 0.5f64.powi(depth as i32);
            if depth < quad.adaptive_depth && (centre - y).norm() < quad.near_factor * size {
                let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                let (ab, bc, ca) = (mid(t[0], t[1]), mid(t[1], t[2]), mid(t[2], t[0]));
                let children = [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [ab, bc, ca]];
                for (c, child) in children.into_iter().enumerate() {
                    stack.push((child, depth + 1, adaptive::child_key(key, c)));
                }
                continue;
            }
            let leaf = part.leaf(|| {
                let sub = rule.mapped(t);
                sub.points
                    .iter()
                    .zip(&sub.weights)
                    .map(|(&[xi, eta], &w)| {
                        let b = self
                            .surface
                            .basis(e, xi, eta)
                            .expect("adaptive points lie inside the element");
                        (w, b.without_second_derivatives())
                    })
                    .collect()
            });
            for (w, b) in leaf {
                let p = b.point_first_order(ctrl);
                g.x.push(p.x);
                g.ds.push(p.area_vector() * *w);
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
            .map_init(Scratch::default, |scratch, k| {
                full(&self.point_row::<12>(&prep, ctrl, prep.collocation[k], Some(k), scratch))
            })
            .collect()
    }

    /// Diagnostic: `int_S T(x - y) . n dS` at arbitrary points `y` (`-8 pi I` inside, 0
    /// outside a closed surface), with the far, near and adaptive plans.
    pub fn stresslet_flux_at(&self, ctrl: &[Point], points: &[Point]) -> Vec<Matrix3<f64>> {
        let prep = Prepared::new(self, ctrl);
        points
            .par_iter()
            .map_init(Scratch::default, |scratch, &y| {
                full(&self.point_row::<12>(&prep, ctrl, y, None, scratch))
            })
            .collect()
    }
}

impl std::fmt::Debug for StokesOperator {
    /// Sizes only (the matrices hold `(3n)^2` numbers each).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StokesOperator")
            .field("control_points", &self.control.len())
            .field("lambda", &self.lambda)
            .field("solve", &self.solve)
            .finish_non_exhaustive()
    }
}

impl StokesOperator {
    /// The control points of the geometry this operator was assembled for.
    pub fn control(&self) -> &[Point] {
        &self.control
    }

    /// The mobility `G` of this geometry as a dense `3n x 3n` matrix, row-major: control
    /// velocities `U = G q` (flat, `3 i + a`) of the force density coefficients `q` without
    /// background flow, i.e. `G = A^-1 S` with `A` the system matrix of [`Self::velocity`]
    /// (`L` for lambda = 1) and `S` the single layer. Cost: one blocked LU solve with `3n`
    /// right-hand sides (plus the LU of `L` for lambda = 1, or of `A` when the operator was
    /// built for GMRES). Used by the linearly implicit time scheme.
    pub fn mobility_matrix(&self) -> Vec<f64> {
        let width = self.single.n;
        let s = &self.single.data;
        match &self.system {
            System::Lu(lu) => lu.solve_row_major(s, width),
            System::Dense(a) => DenseLu::from_row_major(width, &a.data).solve_row_major(s, width),
            System::Limit => {
                let mut l = vec![0.0; width * width];
                let limit = &self.limit;
                for k in 0..limit.nrows() {
                    for (j, v) in limit.row(k) {
                        for a in 0..3 {
                            l[dof(k, a) * width + dof(j, a)] = v;
                        }
                    }
                }
                DenseLu::from_row_major(width, &l).solve_row_major(s, width)
            }
        }
    }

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
        let limit = &self.limit;
        let gmres_params = match self.solve {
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

#[cfg(test)]
#[path = "operator_tests.rs"]
mod tests;
