//! Bilayer-cytoskeleton sliding (paper section 2.7): the cytoskeleton velocity
//! `v_SC = v_BL + w` with the sliding velocity `w = (1/C_f) (I - n n) f_SC`, as the
//! Galerkin projection of the cytoskeleton force density onto the **discrete tangential
//! fields**.
//!
//! Sign convention: `f_SC = sum_j q_j N_j` is the force density the cytoskeleton exerts on
//! the fluid (`M q = F`, `F = -dW_SC/dX`), and `w = v_SC - v_BL` (paper: `v^{SC/BL} =
//! (1/C_f) I^S f^SC`). With the bilayer at rest the cytoskeleton then moves down its energy,
//! `dW_SC/dt = -F . w <= 0`. `C_f` is the dimensionless `C_f* = C_f R/eta_ext`; `C_f =
//! +inf` gives `w = 0` and `v_SC = v_BL` exactly (the single-layer limit), and `w` is linear
//! in `1/C_f`.
//!
//! # Why the projection is constrained
//!
//! The mesh is the cytoskeleton: its nodes move with `v_SC = v_BL + w`. Both layers share
//! one surface, whose normal velocity is the bilayer's, so `w` must not move the surface:
//! `w . n = 0`. The plain L2 projection `w = (1/C_f) M^-1 T q`, `(T q)_i = int_S N_i (I -
//! n n) f dS` (used before), is tangential only up to its projection error, and that error
//! is not small relative to `w`: `(I - n n) f = f - n f_n`, where the normal load `f_n` of
//! a stretched, curved cytoskeleton is much larger than its tangential part, and the Loop
//! space cannot represent `n f_n` exactly. Measured on the vesicle-capsule in axisymmetric
//! extension (level 1, `C_f* = 1`, rate 0.646): `||w.n||/||w|| = 0.2-0.4`, and the mesh
//! area changed at `sum_j (D w)_j / S` = up to `-1.9e-2` per `t*` (the bilayer's own rate
//! `sum_j (D v_BL)_j` is zero to 1e-16); integrated, this is the measured area drift of the
//! run (`-7.5e-3` at `t* = 1`) to three digits. `docs/design.md`, "Sliding keeps the bilayer
//! area".
//!
//! # The discrete tangential fields
//!
//! ```text
//! V_t = { w in (Loop)^3 :  (C w)_k = int_S N_k n . w dS = 0  for every k,   g . w = 0 },
//! g = dS_h/dX = D^T 1,   so   g . w = sum_j (D w)_j = int_S div_s w dS.
//! ```
//!
//! The first condition makes the normal velocity of `w` orthogonal to every scalar Loop
//! field, the space of the tension and of the nodal areas (a weakly zero normal
//! velocity); as `sum_k N_k = 1` it contains `int_S w . n dS = 0`, i.e. sliding does not
//! change the volume. The second is the discrete surface divergence theorem for a
//! tangential field (`int_S div_s w dS = -int_S 2 H w . n dS = 0`): the sum of the rows of
//! the incompressibility constraint `D` (`src/membrane/incompressibility.rs`), so that
//! `D v_BL = 0` conserves the area of the surface the mesh actually describes,
//! `dS_h/dt = g . v_SC = g . v_BL + g . w = 0`. `C w = 0` alone does not imply it, because
//! the mean curvature is not a Loop field (measured: an area rate of `1e-3` per `t*` left in
//! the case above).
//!
//! # The sliding velocity
//!
//! Galerkin form of `w = (1/C_f) (I - n n) f` (paper eq. 2.17) on `V_t`: find `w in V_t`
//! with
//!
//! ```text
//! int_S w . v dS = (1/C_f) int_S f . v dS     for every v in V_t,
//! ```
//!
//! (for a tangential test field `f . v = ((I - n n) f) . v`), i.e. `w = (1/C_f) Pi q` with
//! `Pi` the M-orthogonal projector onto `V_t`. Hence `F . w = q^T M w = (1/C_f) ||Pi
//! q||_M^2 >= 0`: discrete sliding dissipates exactly. As `h -> 0` it converges to the
//! pointwise `(I - n n) f` like the plain projection (same `O(h^2)`, 10-20 % larger
//! constants: 15-25 %, `tests/physics/membrane.rs`).
//!
//! `Pi` by Lagrange multipliers, in two steps. First the M-orthogonal projection onto
//! `ker C`,
//!
//! ```text
//! P_C u = u - M^-1 C^T mu,     S mu = C u,     S = C M^-1 C^T   (n x n, SPD),
//! ```
//!
//! then onto `ker g` within `ker C`: `Pi u = P_C u - z (g . P_C u)/(g . z)` with `z = P_C
//! M^-1 g` (the M-Riesz representer of `g` on `ker C`; if `g` lies in the row space of `C`
//! to within [`AREA_MODE_TOL`], `P_C` already conserves the area and this step is
//! skipped). For a scalar Loop field `a`, `M^-1 C^T a` is the L2 projection of the normal
//! field `a n`, so `S a` is the weak normal component of that projection, close to `M a`:
//! `S` is solved, without being formed, by GMRES preconditioned with `M^-1`
//! ([`SCHUR_GMRES`]; 14, 11, 8 iterations at levels 1, 2, 3 on the discocyte, fewer on the
//! sphere). Cost per geometry: the three normal-weighted mass matrices (`C` by components,
//! one quadrature pass), the area gradient and one solve for `z`; per projection one
//! solve, i.e. about twice as many mass solves as iterations.
//!
//! The pure vesicle's mesh ([`crate::model::VesicleMesh`]) uses the same projector: nodes
//! move with `v + Pi (r - v)` (`r` a mesh-regularising velocity, `0` for `Normal`), whose
//! weak normal velocity and area rate are exactly those of the lipid velocity `v`.
//!
//! # Derivatives for the linearisation
//!
//! [`Sliding::tangential_part_columns`] applies `Pi` to many columns through the dense
//! Schur complement; [`Sliding::projection_derivative`] and [`Sliding::mass_variation`] give
//! the variations of `Pi u` and `M l` with the control points, so that `d(Pi(X) M(X)^-1
//! F(X))/dX` is exact (`src/model/linearize.rs`; checked against central differences in
//! `tests/physics/membrane.rs` and `tests/physics/dynamics.rs`).

use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use super::mass::weighted_masses;
use super::{MassMatrix, MembraneError, MembraneQuadrature};
use crate::linalg::{gmres_preconditioned, CsrMatrix, DenseLu, DenseMatrix, GmresParams};
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// GMRES on the Schur complement `S = C M^-1 C^T`, preconditioned with `M^-1`: restart
/// 50, at most 500 iterations, relative residual 1e-13 (so `|C Pi u| <= 1e-13 |C u|`;
/// measured 2e-13 after the area step).
pub const SCHUR_GMRES: GmresParams = GmresParams {
    restart: 50,
    max_iterations: 500,
    rel_tol: 1e-13,
};

/// Below this share `g . P_C M^-1 g / g . M^-1 g` the area gradient counts as lying in the
/// row space of `C` (then `P_C` already conserves the area to rounding).
pub const AREA_MODE_TOL: f64 = 1e-12;

/// Per-geometry sliding operator: the projector onto the discrete tangential fields.
#[derive(Clone, Debug)]
pub struct Sliding {
    quad: Arc<MembraneQuadrature>,
    mass: Arc<MassMatrix>,
    /// The control points (for [`Sliding::normal_fraction`]).
    ctrl: Vec<Point>,
    /// `C` by components: `normal_mass[c]_ki = int_S N_k N_i n_c dS`.
    normal_mass: [CsrMatrix; 3],
    /// `g = dS_h/dX = D^T 1`.
    area_gradient: Vec<Point>,
    /// `z = P_C M^-1 g` and `g . z`; `None` when `g` is in the row space of `C`.
    area_mode: Option<(Vec<Point>, f64)>,
    /// `L = M^-1 C^T` and the LU of `S = C L`, built on first use by the dense operations
    /// of the linearisation ([`Sliding::tangential_part_columns`],
    /// [`Sliding::projection_derivative`]).
    dense: OnceLock<Arc<DenseProjector>>,
}

/// The dense parts of the projector (`n` mass solves and an `n x n` LU).
#[derive(Debug)]
struct DenseProjector {
    /// `L = M^-1 C^T`, `3n x n`.
    l: DenseMatrix,
    /// LU of `S = C M^-1 C^T`.
    s: DenseLu,
}

/// Checks `0 < C_f <= +inf` (NaN rejected).
fn check_friction(friction: f64) -> Result<(), MembraneError> {
    if friction > 0.0 {
        Ok(())
    } else {
        Err(MembraneError::InvalidParameter {
            name: "friction",
            value: friction,
            allowed: "0 < C_f <= +inf",
        })
    }
}

impl Sliding {
    /// Prepares the operator on the surface `ctrl` (`mass` of the same geometry).
    pub fn new(
        quad: Arc<MembraneQuadrature>,
        ctrl: &[Point],
        mass: Arc<MassMatrix>,
    ) -> Result<Self, MembraneError> {
        let normal_mass = weighted_masses(&quad, ctrl, mass.matrix(), |_, p| {
            let n = p.normal();
            [n.x, n.y, n.z]
        })?;
        let mut area_gradient = vec![Point::zeros(); quad.n_control()];
        super::area::area(&quad, ctrl, Some(&mut area_gradient))?;
        let mut op = Self {
            quad,
            mass,
            ctrl: ctrl.to_vec(),
            normal_mass,
            area_gradient,
            area_mode: None,
            dense: OnceLock::new(),
        };
        let u = op.mass.solve(&op.area_gradient);
        let z = op.project_weak_normal(&u)?;
        let (gz, gu) = (op.area_rate(&z), op.area_rate(&u));
        if gz > AREA_MODE_TOL * gu {
            op.area_mode = Some((z, gz));
        }
        Ok(op)
    }

    /// `(C u)_k = int_S N_k n . u dS`: the weak normal component of the Loop field `u`.
    pub fn weak_normal_component(&self, u: &[Point]) -> Result<Vec<f64>, MembraneError> {
        self.quad.check_field("field", u)?;
        Ok(self.apply_c(u))
    }

    /// `g . u = int_S div_s u dS = sum_j (D u)_j`: the rate of the area `S_h` under the
    /// velocity `u`.
    pub fn area_rate(&self, u: &[Point]) -> f64 {
        self.area_gradient
            .iter()
            .zip(u)
            .map(|(a, b)| a.dot(b))
            .sum()
    }

    fn apply_c(&self, u: &[Point]) -> Vec<f64> {
        let mut out = vec![0.0; u.len()];
        for (c, m) in self.normal_mass.iter().enumerate() {
            let uc: Vec<f64> = u.iter().map(|p| p[c]).collect();
            for (o, v) in out.iter_mut().zip(m.mul_vec(&uc)) {
                *o += v;
            }
        }
        out
    }

    /// `M^-1 C^T mu` (`M` symmetric, `C^T mu` has components `normal_mass[c] mu`).
    fn lift(&self, mu: &[f64]) -> Vec<Point> {
        let mut f = vec![Point::zeros(); mu.len()];
        for (c, m) in self.normal_mass.iter().enumerate() {
            for (fi, v) in f.iter_mut().zip(m.mul_vec(mu)) {
                fi[c] = v;
            }
        }
        self.mass.solve(&f)
    }

    /// `P_C u = u - M^-1 C^T S^-1 C u` (module documentation).
    fn project_weak_normal(&self, u: &[Point]) -> Result<Vec<Point>, MembraneError> {
        let b = self.apply_c(u);
        let mut mu = vec![0.0; b.len()];
        gmres_preconditioned(
            |x, y| y.copy_from_slice(&self.apply_c(&self.lift(x))),
            |v, z| z.copy_from_slice(&self.mass.solve_scalar(v)),
            &b,
            &mut mu,
            &SCHUR_GMRES,
        )?;
        Ok(u.iter().zip(self.lift(&mu)).map(|(a, b)| a - b).collect())
    }

    /// `Pi u`: the M-orthogonal (L2) projection of the Loop field `u` onto the discrete
    /// tangential fields `V_t = {w : C w = 0, g . w = 0}` (module documentation).
    pub fn tangential_part(&self, u: &[Point]) -> Result<Vec<Point>, MembraneError> {
        self.quad.check_field("field", u)?;
        let mut p = self.project_weak_normal(u)?;
        if let Some((z, gz)) = &self.area_mode {
            let s = self.area_rate(&p) / gz;
            p.iter_mut().zip(z).for_each(|(a, b)| *a -= b * s);
        }
        Ok(p)
    }

    /// `L = M^-1 C^T` and the LU of `S = C L`, built once. Column `k` of `L` is
    /// [`Sliding::lift`] of the unit vector `e_k`, whose right-hand side `C^T e_k` has at
    /// control point `i` the components `normal_mass[c]_ik`: all `3n` scalar right-hand
    /// sides are solved at once ([`MassMatrix::solve_rows_in_place`]), and `S = C L` is
    /// summed row by row as [`Sliding::apply_c`] sums each column (component by component,
    /// each product sum in row order), so that `L` and `S` are bit for bit those of `n`
    /// separate lifts (test `dense_projector_is_that_of_separate_lifts`) at a fraction of
    /// their cost (the lifts were 6 % of a level-3 vesicle-capsule run).
    fn dense(&self) -> &DenseProjector {
        self.dense.get_or_init(|| {
            let n = self.quad.n_control();
            let (l, s) = self.dense_parts();
            let s = DenseMatrix::from_row_major(n, n, &s).lu();
            Arc::new(DenseProjector { l, s })
        })
    }

    /// `L` (`3n x n`) and `S = C L` (row-major `n x n`) for [`Sliding::dense`].
    fn dense_parts(&self) -> (DenseMatrix, Vec<f64>) {
        let n = self.quad.n_control();
        let w = 3 * n;
        // Row-major n x 3n: row i, column 3 k + c = (C^T e_k)_i[c], then M^-1 of every
        // column.
        let mut x = vec![0.0; n * w];
        for (c, mat) in self.normal_mass.iter().enumerate() {
            for i in 0..n {
                for (k, v) in mat.row(i) {
                    x[i * w + 3 * k + c] = v;
                }
            }
        }
        self.mass.solve_rows_in_place(&mut x, w);
        let l = DenseMatrix::from_fn(w, n, |r, k| x[(r / 3) * w + 3 * k + r % 3]);
        // S_jk = sum_c (normal_mass[c] L_c)_jk, L_c the rows 3 i + c of L.
        let mut s = vec![0.0; n * n];
        s.par_chunks_mut(n).enumerate().for_each(|(j, s_row)| {
            let mut t = vec![0.0; n];
            for (c, mat) in self.normal_mass.iter().enumerate() {
                t.iter_mut().for_each(|v| *v = 0.0);
                for (i, v) in mat.row(j) {
                    let xi = &x[i * w..(i + 1) * w];
                    t.iter_mut()
                        .enumerate()
                        .for_each(|(k, tk)| *tk += xi[3 * k + c] * v);
                }
                s_row.iter_mut().zip(&t).for_each(|(o, tk)| *o += tk);
            }
        });
        (l, s)
    }

    /// The dense projector as `n` separate lifts, column by column: the definition
    /// [`Sliding::dense`] is checked against.
    #[cfg(test)]
    fn dense_by_lifts(&self) -> (DenseMatrix, Vec<f64>) {
        let n = self.quad.n_control();
        let w = 3 * n;
        let cols: Vec<Vec<Point>> = (0..n)
            .map(|k| {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                self.lift(&e)
            })
            .collect();
        let l = DenseMatrix::from_fn(w, n, |r, k| cols[k][r / 3][r % 3]);
        let s_cols: Vec<Vec<f64>> = cols.iter().map(|col| self.apply_c(col)).collect();
        let s = (0..n * n).map(|r| s_cols[r % n][r / n]).collect();
        (l, s)
    }

    /// `C Y` (`n x m`) for a row-major `3n x m` matrix `y`.
    fn c_columns(&self, y: &[f64], m: usize) -> Vec<f64> {
        let n = self.quad.n_control();
        let mut cy = vec![0.0; n * m];
        cy.par_chunks_mut(m).enumerate().for_each(|(k, row)| {
            for (c, mat) in self.normal_mass.iter().enumerate() {
                for (i, v) in mat.row(k) {
                    let yr = &y[(3 * i + c) * m..(3 * i + c + 1) * m];
                    row.iter_mut().zip(yr).for_each(|(o, a)| *o += v * a);
                }
            }
        });
        cy
    }

    /// `L S^-1 B` (`3n x m`) for a row-major `n x m` matrix `b`.
    fn lift_solved_columns(&self, b: &[f64], m: usize) -> Vec<f64> {
        let d = self.dense();
        let n = self.quad.n_control();
        let mu = d.s.solve_matrix(&DenseMatrix::from_row_major(n, m, b));
        d.l.matmul(&mu).to_row_major()
    }

    /// `P_C Y = Y - L S^-1 C Y` on the columns of a row-major `3n x m` matrix, in place.
    fn project_weak_normal_columns(&self, y: &mut [f64], m: usize) {
        let cy = self.c_columns(y, m);
        let lmu = self.lift_solved_columns(&cy, m);
        y.par_iter_mut().zip(&lmu).for_each(|(a, b)| *a -= b);
    }

    /// `Pi Y` for every column of the row-major `3n x m` matrix `y` (rows on the flat
    /// coordinates `3 i + a`), in place: the same projector as
    /// [`Sliding::tangential_part`], applied through the dense Schur complement `S = C
    /// M^-1 C^T` (`n` mass solves and an `n x n` LU, built once per operator) instead of
    /// one GMRES per column. For the linearisation of the mesh motion
    /// (`src/model/linearize.rs`); cost `O(n^2 m)`.
    pub fn tangential_part_columns(&self, y: &mut [f64], m: usize) {
        let n = self.quad.n_control();
        assert_eq!(y.len(), 3 * n * m, "a 3n x m matrix, n = {n}, m = {m}");
        self.project_weak_normal_columns(y, m);
        if let Some((z, gz)) = &self.area_mode {
            // Pi u = P_C u - z (g . P_C u)/(g . z), column by column.
            let s = self.dot_columns(&self.area_gradient, y, m);
            y.par_chunks_mut(m).enumerate().for_each(|(r, row)| {
                let zr = z[r / 3][r % 3] / gz;
                row.iter_mut().zip(&s).for_each(|(a, b)| *a -= zr * b);
            });
        }
    }

    /// `a^T Y` (length `m`) for a field `a` and a row-major `3n x m` matrix `y`.
    fn dot_columns(&self, a: &[Point], y: &[f64], m: usize) -> Vec<f64> {
        let mut s = vec![0.0; m];
        for (i, g) in a.iter().enumerate() {
            for c in 0..3 {
                let yr = &y[(3 * i + c) * m..(3 * i + c + 1) * m];
                s.iter_mut().zip(yr).for_each(|(o, v)| *o += g[c] * v);
            }
        }
        s
    }

    /// The variations with the geometry of the operators of the projector, as matrices
    /// acting on a displacement `dX` of the control points (flat `3 j + b`). With the area
    /// vector `A = a_1 x a_2` (`n dS = A dxi`) and its variation `dA = sum_j (N_j,1 dX_j x
    /// a_2 + a_1 x N_j,2 dX_j)`:
    ///
    /// ```text
    /// (dM l)_k     = int N_k l (n . dA) dxi           (3n x 3n, for a field l)
    /// (dC^T mu)_i  = int N_i mu dA dxi                (3n x 3n, for a scalar field mu)
    /// (dC p)_k     = int N_k p . dA dxi               (n x 3n, for a field p)
    /// ```
    ///
    /// Returns `alpha dM l + beta dC^T mu + sum_i s_i X_i` (`extra` = the `(s_i, X_i)`) and
    /// `dC p`.
    fn variations(
        &self,
        (alpha, l): (f64, &[Point]),
        (beta, mu): (f64, &[f64]),
        p: &[Point],
        extra: &[(f64, &CsrMatrix)],
    ) -> Result<(CsrMatrix, CsrMatrix), MembraneError> {
        type Triplets = Vec<(usize, usize, f64)>;
        let n = self.quad.n_control();
        let pts = self.quad.points(&self.ctrl)?;
        let tab = self.quad.tabulation();
        // Summed element by element into dense blocks over the element's control points
        // (`3m x 3m` and `m x 3m`), then one triplet per block entry: a triplet per
        // quadrature-point contribution was ~20 M triplets (0.5 GB) at level 3.
        let parts: Vec<(Triplets, Triplets)> = tab
            .elements
            .par_iter()
            .enumerate()
            .map(|(e, row)| {
                let (idx, slots) = self.quad.element_slots(e);
                let m = idx.len();
                let mut big = vec![0.0; 9 * m * m];
                let mut small = vec![0.0; 3 * m * m];
                for (k, (q, slots)) in row.iter().zip(slots).enumerate() {
                    let (sp, wj) = &pts[self.quad.offset(e) + k];
                    let w = wj / sp.jacobian();
                    let nrm = sp.normal();
                    let b = &q.basis;
                    // Values at the quadrature point: sum_i N_i f_i.
                    let shape = || b.indices.iter().zip(&b.value);
                    let at = |f: &[Point]| -> Point { shape().map(|(&i, &v)| f[i] * v).sum() };
                    let (lq, pq) = (at(l), at(p));
                    let mq: f64 = shape().map(|(&i, &v)| mu[i] * v).sum();
                    for (sj, &lj) in slots.iter().enumerate() {
                        let (d1, d2) = (b.d1[0][sj], b.d1[1][sj]);
                        // dA = T_j dX_j, T_j x = d1 (x x a_2) + d2 (a_1 x x); n . dA =
                        // s_j . dX_j with s_j = d1 (a_2 x n) + d2 (n x a_1).
                        let sv = d1 * sp.a2.cross(&nrm) + d2 * nrm.cross(&sp.a1);
                        // Columns of T_j: T_j e_c.
                        let t: [Point; 3] = std::array::from_fn(|c| {
                            let mut ec = Point::zeros();
                            ec[c] = 1.0;
                            d1 * ec.cross(&sp.a2) + d2 * sp.a1.cross(&ec)
                        });
                        // (p . T_j e_c) for dC p.
                        let pt: [f64; 3] = std::array::from_fn(|c| pq.dot(&t[c]));
                        for (si, &li) in slots.iter().enumerate() {
                            let ni = w * b.value[si];
                            for c in 0..3 {
                                let col = 3 * lj + c;
                                for a in 0..3 {
                                    big[(3 * li + a) * 3 * m + col] +=
                                        alpha * ni * lq[a] * sv[c] + beta * ni * mq * t[c][a];
                                }
                                small[li * 3 * m + col] += ni * pt[c];
                            }
                        }
                    }
                }
                let global = |local: usize, per: usize| per * idx[local / per] + local % per;
                let triplets = |block: &[f64], per: usize| -> Triplets {
                    block
                        .iter()
                        .enumerate()
                        .filter(|(_, &v)| v != 0.0)
                        .map(|(k, &v)| (global(k / (3 * m), per), global(k % (3 * m), 3), v))
                        .collect()
                };
                (triplets(&big, 3), triplets(&small, 1))
            })
            .collect();
        let (mut big, mut small): (Triplets, Triplets) = (Vec::new(), Vec::new());
        for (b, s) in parts {
            big.extend(b);
            small.extend(s);
        }
        for (scale, x) in extra {
            for r in 0..x.nrows() {
                big.extend(x.row(r).map(|(c, v)| (r, c, scale * v)));
            }
        }
        Ok((
            CsrMatrix::from_triplets(3 * n, 3 * n, &big),
            CsrMatrix::from_triplets(n, 3 * n, &small),
        ))
    }

    /// `(M^-1 (x) I_3) A` for a sparse `3n x 3n` matrix `a`, dense row-major (one mass
    /// solve per column).
    pub fn mass_solve_columns(&self, a: &CsrMatrix) -> Vec<f64> {
        let n = self.quad.n_control();
        let w = 3 * n;
        // Row-major `3n x 3n`, whose rows 3i, 3i + 1, 3i + 2 are contiguous: read as the
        // `n x 3w` matrix whose row i holds control point i's values of the 3w scalar
        // fields (component a of column j at a w + j), solved all at once.
        let mut out = vec![0.0; w * w];
        for r in 0..w {
            for (c, v) in a.row(r) {
                out[r * w + c] += v;
            }
        }
        self.mass.solve_rows_in_place(&mut out, 3 * w);
        out
    }

    /// `d(M) l` as a `3n x 3n` matrix acting on `dX` ([`Sliding::variations`]): with it,
    /// `d(M^-1 F) = M^-1 (dF - dM (M^-1 F))`.
    pub fn mass_variation(&self, l: &[Point]) -> Result<CsrMatrix, MembraneError> {
        self.quad.check_field("field", l)?;
        let n = self.quad.n_control();
        Ok(self
            .variations(
                (1.0, l),
                (0.0, &vec![0.0; n]),
                &vec![Point::zeros(); n],
                &[],
            )?
            .0)
    }

    /// `d(Pi u)/dX` at fixed `u` (the variation of the projector with the geometry),
    /// dense row-major `3n x 3n`. With `mu = S^-1 C u`, `l = L mu`, `p = P_C u = u - l`
    /// (`L = M^-1 C^T`), differentiating `M l = C^T mu`, `S mu = C u`:
    ///
    /// ```text
    /// d(P_C u) = P_C M^-1 (dM l - dC^T mu) - L S^-1 dC p,
    /// ```
    ///
    /// (from `dl = M^-1 (dC^T mu - dM l) + L dmu` and `C p = 0` at every `X`), and for the
    /// area step `Pi u = p - z sigma`, `sigma = g.p/g.z`, `z = P_C M^-1 g`:
    ///
    /// ```text
    /// d(Pi u) = dp - sigma dz - z dsigma,
    /// dz      = P_C M^-1 (H_S - dM z - dC^T mu_z) - L S^-1 dC z,
    /// dsigma  = (p^T H_S + g^T dp - sigma (z^T H_S + g^T dz)) / g.z,
    /// ```
    ///
    /// `mu_z = S^-1 C M^-1 g`, `H_S = d^2 S_h/dX^2 = dg/dX`. Checked against central
    /// differences (`tests/physics/membrane.rs`).
    pub fn projection_derivative(&self, u: &[Point]) -> Result<Vec<f64>, MembraneError> {
        self.tangential_linearization(u, None, &[])
    }

    /// `Pi Y + d(Pi u)/dX` (dense row-major `3n x 3n`) with `Y = y + (M^-1 (x) I_3) sum_i
    /// s_i A_i` (`y` dense row-major `3n x 3n` if given, the `A_i` sparse `3n x 3n`): the
    /// derivative of `Pi(X) r(X)` at `u = r` when `Y = dr/dX` (sliding, the vesicle's mesh
    /// motion; `src/model/linearize.rs`). The same as [`Sliding::tangential_part_columns`]
    /// of `Y` plus [`Sliding::projection_derivative`], folded so that one mass solve of
    /// `3n` columns and one `3n`-column solve with `S` serve all of it. With `E = dp -
    /// sigma dz` (notation of [`Sliding::projection_derivative`]), linear in the variations:
    ///
    /// ```text
    /// E            = P_C M^-1 At - L S^-1 Bt,
    /// At           = dM (l + sigma z) - dC^T (mu - sigma mu_z) - sigma H_S,
    /// Bt           = dC (p - sigma z),
    /// Q = P_C Y + E = X - L S^-1 (C X + Bt),     X = Y + M^-1 At,
    /// Pi Y + d(Pi u) = Q - z (g^T Q + (p - sigma z)^T H_S) / g.z
    /// ```
    ///
    /// (`sigma = 0`, no `z` terms, when the area step is skipped).
    pub fn tangential_linearization(
        &self,
        u: &[Point],
        y: Option<Vec<f64>>,
        sparse: &[(f64, &CsrMatrix)],
    ) -> Result<Vec<f64>, MembraneError> {
        self.quad.check_field("field", u)?;
        let n = self.quad.n_control();
        let w = 3 * n;
        let d = self.dense();
        let mu = d.s.solve(&self.apply_c(u));
        let lmu = d.l.mul_vec(&mu);
        let l: Vec<Point> = lmu
            .chunks(3)
            .map(|c| Point::new(c[0], c[1], c[2]))
            .collect();
        let p: Vec<Point> = u.iter().zip(&l).map(|(a, b)| a - b).collect();
        // The area step: sigma, z, mu_z and H_S (the area Hessian, minus the Jacobian of
        // the force of W = int 1 dS).
        let area = match &self.area_mode {
            None => None,
            Some((z, gz)) => {
                let ones = vec![1.0; n];
                let tension = super::SurfaceTension::new(self.quad.clone(), &ones)?;
                let hs_neg = super::force_jacobian(
                    &self.quad,
                    &[super::JacobianTerm::Local(&tension)],
                    &self.ctrl,
                )?
                .local;
                let g_solved = self.mass.solve(&self.area_gradient);
                let mu_z = d.s.solve(&self.apply_c(&g_solved));
                Some((z, *gz, self.area_rate(&p) / gz, mu_z, hs_neg))
            }
        };
        let (l_t, mu_t, p_t) = match &area {
            None => (l, mu, p),
            Some((z, _, sigma, mu_z, _)) => (
                l.iter()
                    .zip(z.iter())
                    .map(|(a, b)| a + b * *sigma)
                    .collect(),
                mu.iter().zip(mu_z).map(|(a, b)| a - sigma * b).collect(),
                p.iter()
                    .zip(z.iter())
                    .map(|(a, b)| a - b * *sigma)
                    .collect::<Vec<_>>(),
            ),
        };
        // -sigma H_S = sigma (-H_S), with the given sparse terms.
        let scaled_hs = area.as_ref().map(|(_, _, sigma, _, hs_neg)| {
            hs_neg.with_values(hs_neg.values().iter().map(|v| sigma * v).collect())
        });
        let mut extra: Vec<(f64, &CsrMatrix)> = sparse.to_vec();
        if let Some(h) = &scaled_hs {
            extra.push((1.0, h));
        }
        let (a_t, b_t) = self.variations((1.0, &l_t), (-1.0, &mu_t), &p_t, &extra)?;
        let mut x = self.mass_solve_columns(&a_t);
        if let Some(y) = y {
            assert_eq!(y.len(), w * w, "a 3n x 3n matrix, n = {n}");
            x.par_iter_mut().zip(&y).for_each(|(a, b)| *a += b);
        }
        // Q = X - L S^-1 (C X + Bt).
        let mut rhs = self.c_columns(&x, w);
        for r in 0..n {
            for (c, v) in b_t.row(r) {
                rhs[r * w + c] += v;
            }
        }
        let lift = self.lift_solved_columns(&rhs, w);
        x.par_iter_mut().zip(&lift).for_each(|(a, b)| *a -= b);
        let Some((z, gz, _, _, hs_neg)) = &area else {
            return Ok(x);
        };
        // Q - z (g^T Q + (p - sigma z)^T H_S) / g.z, with H_S = -hs_neg symmetric.
        let flat: Vec<f64> = p_t.iter().flat_map(|q| [q.x, q.y, q.z]).collect();
        let hp = hs_neg.mul_vec(&flat);
        let gq = self.dot_columns(&self.area_gradient, &x, w);
        let dsigma: Vec<f64> = (0..w).map(|j| (gq[j] - hp[j]) / gz).collect();
        x.par_chunks_mut(w).enumerate().for_each(|(r, row)| {
            let zr = z[r / 3][r % 3];
            row.iter_mut()
                .zip(&dsigma)
                .for_each(|(o, ds)| *o -= zr * ds);
        });
        Ok(x)
    }

    /// Sliding velocity `w = v_SC - v_BL = (1/C_f) Pi q_SC`, from the cytoskeleton force
    /// density `q_SC` (Loop coefficients, `M q = F`); `C_f = +inf` gives exactly zero.
    pub fn sliding_velocity(
        &self,
        force_density: &[Point],
        friction: f64,
    ) -> Result<Vec<Point>, MembraneError> {
        check_friction(friction)?;
        self.quad.check_field("force density", force_density)?;
        let inv = 1.0 / friction;
        if inv == 0.0 {
            return Ok(vec![Point::zeros(); force_density.len()]);
        }
        Ok(self
            .tangential_part(force_density)?
            .into_iter()
            .map(|p| p * inv)
            .collect())
    }

    /// `v_SC = v_BL + w`.
    pub fn cytoskeleton_velocity(
        &self,
        bilayer_velocity: &[Point],
        force_density: &[Point],
        friction: f64,
    ) -> Result<Vec<Point>, MembraneError> {
        self.quad
            .check_field("bilayer velocity", bilayer_velocity)?;
        let w = self.sliding_velocity(force_density, friction)?;
        Ok(bilayer_velocity
            .iter()
            .zip(&w)
            .map(|(v, w)| v + w)
            .collect())
    }

    /// `||w.n||_L2 / ||w||_L2` of a velocity field `w` (Loop coefficients) on this surface:
    /// how far from tangential it is pointwise (0 for an exactly tangential field; for
    /// fields of `V_t` the normal part is orthogonal to the Loop space but not zero).
    pub fn normal_fraction(&self, w: &[Point]) -> Result<f64, MembraneError> {
        self.quad.check_field("velocity", w)?;
        let points = self.quad.points(&self.ctrl)?;
        let tab = self.quad.tabulation();
        let (mut num, mut den) = (0.0, 0.0);
        for (e, row) in tab.elements.iter().enumerate() {
            for (k, q) in row.iter().enumerate() {
                let (p, wj): &(SurfacePoint, f64) = &points[self.quad.offset(e) + k];
                let n = p.normal();
                let b = &q.basis;
                let v: Point = b
                    .indices
                    .iter()
                    .zip(&b.value)
                    .map(|(&j, &c)| w[j] * c)
                    .sum();
                let vn = n.dot(&v);
                num += wj * vn * vn;
                den += wj * v.norm_squared();
            }
        }
        Ok(if den > 0.0 { (num / den).sqrt() } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`Sliding::dense`]'s block construction of `L = M^-1 C^T` and `S = C L` gives, bit
    /// for bit, the `n` separate lifts it replaced, on a deformed level-1 discocyte (`3n`
    /// = 126 right-hand sides: two blocks of the block solve). Positive zeros and negative
    /// zeros count as equal (a sum of `0 * a` terms may give either; neither reaches a
    /// nonzero value).
    #[test]
    fn dense_projector_is_that_of_separate_lifts() {
        let (control, quad) = crate::membrane::level1_discocyte();
        let x: Vec<Point> = control
            .iter()
            .map(|p| p + 0.05 * Point::new((2.0 * p.y).sin(), (2.0 * p.z).sin(), (2.0 * p.x).sin()))
            .collect();
        let mass = Arc::new(MassMatrix::new(&quad, &x).unwrap());
        let sliding = Sliding::new(quad, &x, mass).unwrap();
        let n = x.len();
        assert!(
            3 * n > crate::linalg::cholesky::ROWS_BLOCK,
            "more than one block"
        );
        let (l, s) = sliding.dense_parts();
        let (l_ref, s_ref) = sliding.dense_by_lifts();
        let mut nonzero = 0;
        for r in 0..3 * n {
            for k in 0..n {
                assert_eq!(l.get(r, k), l_ref.get(r, k), "L[{r}, {k}]");
                nonzero += usize::from(l.get(r, k) != 0.0);
            }
        }
        assert!(nonzero > n, "L has {nonzero} nonzero entries");
        for (r, (a, b)) in s.iter().zip(&s_ref).enumerate() {
            assert_eq!(a, b, "S[{}, {}]", r / n, r % n);
        }
    }
}
