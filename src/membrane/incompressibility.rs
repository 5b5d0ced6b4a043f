//! Surface incompressibility of the lipid bilayer: the weak surface-divergence operator `D`
//! and the tension `gamma` as the Lagrange multiplier of `D v = r`, solved as a Schur
//! complement through a [`Mobility`].
//!
//! # The divergence operator
//!
//! With the tension basis = the Loop basis `N_j` on the same control points, and a velocity
//! `v = sum_i v_i N_i`,
//!
//! ```text
//! (D v)_j = int_S N_j div_s v dS,   div_s v = a^b . v_,b,   a^b = A^ab a_a (dual basis),
//! D_{j,(i,c)} = sum_q w_q J_q N_j (a^1_c N_i,1 + a^2_c N_i,2).
//! ```
//!
//! `D` is the exact Jacobian of the nodal areas `A_j = int_S N_j dS` (`dJ = J div_s(dx)`),
//! so `d A_j/dt = (D v)_j` holds exactly for the discrete surface. Checks: `div_s x = 2`
//! pointwise, so `D x = 2 A_j` and `sum_j (D x)_j = 2 S`; a rigid motion
//! `U + Omega x x` has `div_s v = 0` pointwise, so `D v = 0`. The transpose is the
//! tension force: `D^T gamma = d/dX int_S gamma dS`, and the nodal tension force is
//! `F_gamma = -D^T gamma` ([`super::area::SurfaceTension`]; continuous form
//! `f = 2 gamma H n + grad_s gamma`).
//!
//! # The tension solve
//!
//! Given the velocity `v_free` produced by all other forces, the bilayer velocity is
//! `v = v_free + Mob(q_gamma)` with the tension force density `q_gamma = -M^-1 D^T gamma`.
//! Requiring `D v = r` (the target divergence, zero for exact incompressibility) gives the
//! Schur-complement system
//!
//! ```text
//! S gamma = D v_free - r,      S gamma = D Mob(M^-1 D^T gamma),
//! ```
//!
//! solved by restarted GMRES, one mobility application per iteration (`S` is never formed
//! here; at level 3, `n = 642`, forming it would cost 642 mobility applications). For a
//! symmetric positive mobility (`Mob M^-1` SPD, e.g. [`super::mobility::LocalDrag`]) `S` is
//! symmetric positive semi-definite.
//!
//! # Preconditioning
//!
//! `S` is a first-order operator (`D ~ grad`, the mobility smooths by one order), so its
//! condition number grows like `sqrt(n)` and unpreconditioned GMRES needs ~100 iterations
//! at level 3. [`TensionSolver::solve_preconditioned`] applies GMRES to `S P~^-1 u = b`,
//! `gamma = P~^-1 u` (right preconditioning: the stopping test stays on the true residual
//! `|b - S gamma| / |b|`, so the solution agrees with the unpreconditioned one to the
//! tolerance) with `P~ = S(X~)` the dense Schur complement of a nearby geometry `X~`
//! ([`SchurPreconditioner`], formed by the linearisation of the implicit time scheme, which
//! has the dense mobility anyway). With the constant mode deflated, the preconditioner is
//! `P P~^-1 P` (`P = I - 1 1^T/n`), so that every Krylov vector stays zero-mean.
//!
//! # The constant-tension mode
//!
//! A constant tension `gamma = 1` gives the load `2 H n` and `sum_j (D v)_j = int div_s v dS
//! = -int 2 H v.n dS`. On a sphere (`H = -1/R`) with a volume-conserving mobility both
//! vanish: the constant mode is in the null space of `S` (a sphere cannot change its area at
//! fixed volume, and a uniform tension only changes its pressure), the mean tension is
//! undetermined, and the constant part of the target, `sum_j r_j`, cannot be met. On any
//! other shape the mode is determined (it holds the total area) but becomes ill-conditioned
//! as the shape approaches a sphere. [`NullMode::Detect`] (default) measures the relative
//! response `rho = |S 1| / (|1| |S z|/|z|)` (z a fixed zero-mean vector) and deflates when
//! `rho < null_mode_tol`: it solves `P S P gamma = P b` with `P = I - 1 1^T/n`, returns the
//! zero-mean tension (the mean is arbitrary), and reports the dropped component `|(1.b)/n|
//! sqrt(n) / |b|` of the constraint. The deflation assumes `1` is also the left null vector,
//! true for a symmetric `S`; the report's residual shows if that fails.
//!
//! # Local area drift
//!
//! Discretisation and time-stepping errors let the nodal areas drift. The target
//! `r_j = -k (A_j - A_j^ref)` ([`TensionSolver::local_area_target`]) makes the drift relax
//! exactly like `exp(-k t)` (since `dA_j/dt = (D v)_j`); `A_j^ref` must be the reference
//! areas of the same material (for a vesicle whose mesh does not follow the lipids, use the
//! global form [`TensionSolver::global_area_target`], `r_j = -k (S - S0) A_j/S`).

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{check_positive, MassMatrix, MembraneError, MembraneQuadrature, Mobility};
use crate::linalg::{gmres, gmres_preconditioned, CsrMatrix, DenseLu, GmresParams};
use crate::mesh::Point;

/// The weak surface divergence `D` (n x 3n, column `3 i + c` = component `c` of control
/// point `i`) and the nodal areas `A_j = int_S N_j dS` of one geometry.
#[derive(Clone, Debug)]
pub struct Divergence {
    matrix: CsrMatrix,
    nodal_areas: Vec<f64>,
}

/// Nodal areas `A_j = int_S N_j dS` alone (the quantity whose Jacobian is `D`).
pub fn nodal_areas(quad: &MembraneQuadrature, ctrl: &[Point]) -> Result<Vec<f64>, MembraneError> {
    let pts = quad.points(ctrl)?;
    let mut a = vec![0.0; quad.n_control()];
    let mut flat = 0;
    for row in &quad.tabulation().elements {
        for q in row {
            let wj = pts[flat].1;
            flat += 1;
            for (&j, &v) in q.basis.indices.iter().zip(&q.basis.value) {
                a[j] += wj * v;
            }
        }
    }
    Ok(a)
}

pub use crate::mesh::{flatten, unflatten};

/// Triplets of `D` and nodal-area contributions of one element.
type ElementBlock = (Vec<(usize, usize, f64)>, Vec<(usize, f64)>);

impl Divergence {
    /// Assembles `D` and the nodal areas on the surface `ctrl`.
    pub fn new(quad: &MembraneQuadrature, ctrl: &[Point]) -> Result<Self, MembraneError> {
        let pts = quad.points(ctrl)?;
        let tab = quad.tabulation();
        let n = quad.n_control();
        let per_element: Vec<ElementBlock> = tab
            .elements
            .par_iter()
            .enumerate()
            .map(|(e, row)| {
                let (idx, slots) = quad.element_slots(e);
                let m = idx.len();
                let mut dense = vec![[0.0f64; 3]; m * m];
                let mut areas = vec![0.0f64; m];
                for (k, (q, slots)) in row.iter().zip(slots).enumerate() {
                    let (p, wj) = &pts[quad.offset(e) + k];
                    let b = &q.basis;
                    let metric = p.metric();
                    let det = metric.determinant();
                    // Dual basis a^1 = (A22 a1 - A12 a2)/det, a^2 = (A11 a2 - A12 a1)/det.
                    let d1 = (metric[(1, 1)] * p.a1 - metric[(0, 1)] * p.a2) / det;
                    let d2 = (metric[(0, 0)] * p.a2 - metric[(0, 1)] * p.a1) / det;
                    for (r, &sr) in slots.iter().enumerate() {
                        let wn = wj * b.value[r];
                        areas[sr] += wn;
                        for (c, &sc) in slots.iter().enumerate() {
                            let g = (d1 * b.d1[0][c] + d2 * b.d1[1][c]) * wn;
                            for (cell, gc) in dense[sr * m + sc].iter_mut().zip(g.iter()) {
                                *cell += gc;
                            }
                        }
                    }
                }
                let mut trip = Vec::with_capacity(3 * m * m);
                for (r, &ir) in idx.iter().enumerate() {
                    for (c, &ic) in idx.iter().enumerate() {
                        for (comp, &v) in dense[r * m + c].iter().enumerate() {
                            trip.push((ir, 3 * ic + comp, v));
                        }
                    }
                }
                (trip, idx.iter().copied().zip(areas).collect())
            })
            .collect();
        let mut nodal_areas = vec![0.0; n];
        let mut all = Vec::new();
        for (t, a) in per_element {
            all.extend(t);
            for (j, v) in a {
                nodal_areas[j] += v;
            }
        }
        Ok(Self {
            matrix: CsrMatrix::from_triplets(n, 3 * n, &all),
            nodal_areas,
        })
    }

    /// The matrix (n x 3n).
    pub fn matrix(&self) -> &CsrMatrix {
        &self.matrix
    }

    /// Nodal areas `A_j = int_S N_j dS` (they sum to the area `S_h`).
    pub fn nodal_areas(&self) -> &[f64] {
        &self.nodal_areas
    }

    /// `(D v)_j`.
    pub fn apply(&self, v: &[Point]) -> Vec<f64> {
        self.matrix.mul_vec(&flatten(v))
    }

    /// `(D^T gamma)_i` (= `d/dX_i int gamma dS`; the nodal tension force is its negative).
    pub fn apply_transpose(&self, gamma: &[f64]) -> Vec<Point> {
        unflatten(&self.matrix.transpose_mul_vec(gamma))
    }
}

/// What to do with the constant-tension mode (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NullMode {
    /// Measure the response of the constant mode (two extra mobility applications) and
    /// deflate it when it is below `null_mode_tol`.
    Detect,
    /// Always deflate (the caller knows that the mode is null, e.g. a sphere).
    Deflate,
    /// Never deflate.
    Ignore,
}

/// Parameters of the tension solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TensionParams {
    /// GMRES on the Schur complement. Default: restart 200, at most 4000 iterations,
    /// relative residual 1e-10.
    pub gmres: GmresParams,
    /// Constant-mode handling. Default [`NullMode::Detect`].
    pub null_mode: NullMode,
    /// Relative constant-mode response below which it counts as null. Default 1e-8
    /// (quadrature-level; on a discrete sphere with a volume-conserving mobility the
    /// response is of the order of the curvature error, 1e-3, and the mode is solved for).
    pub null_mode_tol: f64,
}

impl Default for TensionParams {
    fn default() -> Self {
        Self {
            gmres: GmresParams {
                restart: 200,
                max_iterations: 4000,
                rel_tol: 1e-10,
            },
            null_mode: NullMode::Detect,
            null_mode_tol: 1e-8,
        }
    }
}

/// Diagnostics of one tension solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TensionReport {
    /// GMRES iterations.
    pub iterations: usize,
    /// Mobility applications in all (including the null-mode probe and the final velocity).
    pub mobility_calls: usize,
    /// GMRES relative residual of the Schur system.
    pub relative_residual: f64,
    /// Measured `|D v - r| / |D v_free - r|` of the returned velocity (recomputed).
    pub divergence_residual: f64,
    /// Relative constant-mode response `rho` (NaN if not measured).
    pub constant_mode_response: f64,
    /// Whether the constant mode was deflated.
    pub deflated: bool,
    /// Relative size of the constant part of the constraint that was dropped (0 if not
    /// deflated).
    pub dropped_component: f64,
}

/// Result of the tension solve.
#[derive(Clone, Debug)]
pub struct TensionSolution {
    /// `gamma_j` (Loop coefficients).
    pub tension: Vec<f64>,
    /// The projected velocity `v = v_free + Mob(q_gamma)`.
    pub velocity: Vec<Point>,
    /// The tension force density `q_gamma = -M^-1 D^T gamma`.
    pub force_density: Vec<Point>,
    /// Diagnostics.
    pub report: TensionReport,
}

/// The LU factors of a dense Schur complement `P~ = S(X~)` (`n x n`) of a geometry near the
/// one solved for, applied as `z = P~^-1 v` (module documentation, "Preconditioning"). A
/// singular `S(X~)` (constant mode null) must be regularised by the caller before
/// factorising, e.g. `S + s 1 1^T`, which acts as the pseudo-inverse on zero-mean vectors
/// when `S` is symmetric.
#[derive(Debug)]
pub struct SchurPreconditioner {
    lu: DenseLu,
}

impl SchurPreconditioner {
    /// Wraps the LU factors of `P~`.
    pub fn new(lu: DenseLu) -> Self {
        Self { lu }
    }

    /// `n`.
    pub fn order(&self) -> usize {
        self.lu.order()
    }

    /// `z = P~^-1 v`.
    pub fn apply(&self, v: &[f64], z: &mut [f64]) {
        z.copy_from_slice(v);
        self.lu.solve_in_place(z);
    }
}

/// Per-geometry operators of the tension solve.
#[derive(Clone, Debug)]
pub struct TensionSolver {
    div: Divergence,
    mass: Arc<MassMatrix>,
    params: TensionParams,
}

impl TensionSolver {
    /// Prepares the solve on the surface `ctrl` (`mass` must be that of the same geometry).
    pub fn new(
        quad: &MembraneQuadrature,
        ctrl: &[Point],
        mass: Arc<MassMatrix>,
        params: TensionParams,
    ) -> Result<Self, MembraneError> {
        params.gmres.validate()?;
        check_positive("null_mode_tol", params.null_mode_tol, true)?;
        if mass.dim() != quad.n_control() {
            return Err(MembraneError::WrongFieldLength {
                what: "mass matrix",
                got: mass.dim(),
                expected: quad.n_control(),
            });
        }
        Ok(Self {
            div: Divergence::new(quad, ctrl)?,
            mass,
            params,
        })
    }

    /// The divergence operator.
    pub fn divergence(&self) -> &Divergence {
        &self.div
    }

    /// The tension force density `-M^-1 D^T gamma`.
    pub fn tension_force_density(&self, gamma: &[f64]) -> Vec<Point> {
        let f = self.div.apply_transpose(gamma);
        self.mass.solve(&f).into_iter().map(|p| -p).collect()
    }

    /// Target `r_j = -rate (A_j - A_j^ref)` relaxing the local area drift.
    pub fn local_area_target(
        &self,
        reference_areas: &[f64],
        rate: f64,
    ) -> Result<Vec<f64>, MembraneError> {
        check_positive("area_relaxation_rate", rate, true)?;
        let a = self.div.nodal_areas();
        if reference_areas.len() != a.len() {
            return Err(MembraneError::WrongFieldLength {
                what: "reference nodal areas",
                got: reference_areas.len(),
                expected: a.len(),
            });
        }
        Ok(a.iter()
            .zip(reference_areas)
            .map(|(a, a0)| -rate * (a - a0))
            .collect())
    }

    /// Target `r_j = -rate (S - S0) A_j / S` relaxing the global area drift.
    pub fn global_area_target(
        &self,
        reference_area: f64,
        rate: f64,
    ) -> Result<Vec<f64>, MembraneError> {
        check_positive("area_relaxation_rate", rate, true)?;
        check_positive("reference_area", reference_area, false)?;
        let a = self.div.nodal_areas();
        let s: f64 = a.iter().sum();
        Ok(a.iter()
            .map(|aj| -rate * (s - reference_area) * aj / s)
            .collect())
    }

    /// Solves for the tension such that `D v = target` (zero if `None`); see the module
    /// documentation.
    pub fn solve(
        &self,
        mobility: &dyn Mobility,
        v_free: &[Point],
        target: Option<&[f64]>,
    ) -> Result<TensionSolution, MembraneError> {
        self.solve_preconditioned(mobility, v_free, target, None)
    }

    /// [`Self::solve`] with GMRES right-preconditioned by `precond` (module documentation,
    /// "Preconditioning"; `None` = unpreconditioned). The result agrees with [`Self::solve`]
    /// to the GMRES tolerance; only the iteration count changes.
    pub fn solve_preconditioned(
        &self,
        mobility: &dyn Mobility,
        v_free: &[Point],
        target: Option<&[f64]>,
        precond: Option<&SchurPreconditioner>,
    ) -> Result<TensionSolution, MembraneError> {
        let n = self.mass.dim();
        if let Some(p) = precond {
            if p.order() != n {
                return Err(MembraneError::WrongFieldLength {
                    what: "tension preconditioner",
                    got: p.order(),
                    expected: n,
                });
            }
        }
        if v_free.len() != n {
            return Err(MembraneError::WrongFieldLength {
                what: "free velocity",
                got: v_free.len(),
                expected: n,
            });
        }
        if let Some(t) = target {
            if t.len() != n {
                return Err(MembraneError::WrongFieldLength {
                    what: "target divergence",
                    got: t.len(),
                    expected: n,
                });
            }
        }
        let mut b = self.div.apply(v_free);
        if let Some(t) = target {
            for (bi, ti) in b.iter_mut().zip(t) {
                *bi -= ti;
            }
        }
        let b_norm = norm(&b);
        let mut calls = 0usize;
        let mut failure: Option<MembraneError> = None;
        // S gamma = D Mob(M^-1 D^T gamma).
        let schur = |g: &[f64], calls: &mut usize| -> Result<Vec<f64>, MembraneError> {
            let f = self.mass.solve(&self.div.apply_transpose(g));
            *calls += 1;
            let v = mobility.velocity(&f).map_err(MembraneError::Mobility)?;
            Ok(self.div.apply(&v))
        };
        // Null-mode probe.
        let ones = vec![1.0; n];
        let (rho, deflate) = match self.params.null_mode {
            NullMode::Ignore => (f64::NAN, false),
            NullMode::Deflate => (f64::NAN, true),
            NullMode::Detect => {
                let s1 = schur(&ones, &mut calls)?;
                let z = probe_vector(n);
                let sz = schur(&z, &mut calls)?;
                let rho = norm(&s1) / (norm(&ones) * norm(&sz) / norm(&z));
                (rho, rho < self.params.null_mode_tol)
            }
        };
        let project = |x: &mut [f64]| {
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            x.iter_mut().for_each(|v| *v -= mean);
        };
        let mut dropped = 0.0;
        if deflate {
            let mean = b.iter().sum::<f64>() / n as f64;
            dropped = if b_norm > 0.0 {
                mean.abs() * (n as f64).sqrt() / b_norm
            } else {
                0.0
            };
            project(&mut b);
        }
        let mut gamma = vec![0.0; n];
        let mut iterations = 0;
        let mut relative_residual = 0.0;
        if norm(&b) > 0.0 {
            let op = |x: &[f64], y: &mut [f64]| {
                if failure.is_some() {
                    return;
                }
                let mut xp = x.to_vec();
                if deflate {
                    project(&mut xp);
                }
                match schur(&xp, &mut calls) {
                    Ok(mut s) => {
                        if deflate {
                            project(&mut s);
                        }
                        y.copy_from_slice(&s);
                    }
                    Err(e) => failure = Some(e),
                }
            };
            let rep = match precond {
                None => gmres(op, &b, &mut gamma, &self.params.gmres),
                Some(p) => {
                    // z = P~^-1 v, projected onto the zero-mean space when deflating.
                    let m_inv = |v: &[f64], z: &mut [f64]| {
                        if deflate {
                            let mut vp = v.to_vec();
                            project(&mut vp);
                            p.apply(&vp, z);
                            project(z);
                        } else {
                            p.apply(v, z);
                        }
                    };
                    gmres_preconditioned(op, m_inv, &b, &mut gamma, &self.params.gmres)
                }
            };
            if let Some(e) = failure.take() {
                return Err(e);
            }
            let rep = rep?;
            iterations = rep.iterations;
            relative_residual = rep.relative_residual;
            if deflate {
                project(&mut gamma);
            }
        }
        let force_density = self.tension_force_density(&gamma);
        let dv = mobility
            .velocity(&force_density)
            .map_err(MembraneError::Mobility)?;
        calls += 1;
        let velocity: Vec<Point> = v_free.iter().zip(&dv).map(|(a, b)| a + b).collect();
        let mut res = self.div.apply(&velocity);
        if let Some(t) = target {
            for (r, ti) in res.iter_mut().zip(t) {
                *r -= ti;
            }
        }
        let divergence_residual = if b_norm > 0.0 {
            norm(&res) / b_norm
        } else {
            norm(&res)
        };
        Ok(TensionSolution {
            tension: gamma,
            velocity,
            force_density,
            report: TensionReport {
                iterations,
                mobility_calls: calls,
                relative_residual,
                divergence_residual,
                constant_mode_response: rho,
                deflated: deflate,
                dropped_component: dropped,
            },
        })
    }
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A fixed zero-mean vector of unit-size entries (deterministic), to estimate `|S|`.
fn probe_vector(n: usize) -> Vec<f64> {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut z: Vec<f64> = (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let mean = z.iter().sum::<f64>() / n as f64;
    z.iter_mut().for_each(|v| *v -= mean);
    z
}
