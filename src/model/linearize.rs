//! Linearisation of the membrane velocity for the linearly implicit time scheme
//! ([`crate::sim`]):
//!
//! ```text
//! dX/dt = V(X) = v_inf + G(X) M(X)^-1 F(X)        (capsule; G the Stokes mobility)
//! J = G (M^-1 (x) I_3) H,   H = dF/dX              (geometry of G and M frozen)
//! ```
//!
//! `H` is the force Jacobian of every membrane term of both layers
//! ([`crate::membrane::jacobian`], a global area penalty through its exact rank-one part).
//! Added to it where the model has them: the tension projection of incompressible bilayers
//! (`J = P B H`, [`project_incompressible`]); the sliding velocity of double layers, `w =
//! (1/C_f) Pi M^-1 F_SC`, with its exact derivative ([`Model::add_sliding`]; stiff at small
//! friction, `k_s/(C_f h^2)`); for a pure vesicle whose nodes do not follow the lipid, the
//! mesh motion `V = v + Pi (r - v)` ([`Model::project_vesicle_mesh`]). What `J` leaves out,
//! deliberately: the change of the mobility and of the mass matrix with the geometry in the
//! Stokes part (`dG/dX q`, `dM^-1/dX F`, `dP/dX`), the background-flow gradient and the
//! reference-map rows of the capsule-capsule state (`J` acts on the positions only). They
//! vary on the flow time scale. The scheme is of order 2 for any `J`, so `J` decides
//! stability and step acceptance only, not the order, and the error control sees the
//! omissions.
//!
//! Cost at `n` control points: the Stokes assembly of the geometry, one LU solve with `3n`
//! right-hand sides for `G`, `3n` mass solves, the point Hessians of `H`,
//! and a dense-times-sparse product (`rbcflow bench dynamics` reports it).

use std::sync::Arc;

use rayon::prelude::*;

use super::{Model, ModelError, State, VesicleMesh};
use crate::linalg::{gemm_row_major, CsrMatrix, DenseLu};
use crate::membrane::incompressibility::Divergence;
use crate::membrane::{
    force_jacobian, Hyperelastic, JacobianTerm, MassMatrix, MembraneEnergy, SchurPreconditioner,
    Sliding,
};
use crate::mesh::Point;
use crate::stokes::StokesOperator;

/// `J` of one state (row-major, `3n x 3n` on the flat positions `3 i + a`).
#[derive(Clone, Debug)]
pub struct Linearization {
    /// `3n`.
    width: usize,
    /// Length of the flattened state (`3n`, or `6n` with a reference map).
    state_len: usize,
    jacobian: Vec<f64>,
    /// The LU of the dense tension Schur complement `S = D G M^-1 D^T` of this state
    /// (incompressible bilayers; shifted by `(|S|_F/n) 1 1^T` when its constant mode is
    /// null), to precondition the tension solves of nearby states
    /// ([`Model::evaluate_with`]).
    tension_preconditioner: Option<Arc<SchurPreconditioner>>,
}

/// `W = I - c J` factorised, acting on whole flattened states (identity on the rows
/// [`Linearization`] leaves out).
pub struct ImplicitSolver {
    width: usize,
    state_len: usize,
    lu: DenseLu,
}

impl Linearization {
    /// `J` row-major.
    pub fn jacobian(&self) -> &[f64] {
        &self.jacobian
    }

    /// `J y` on a flattened state (zero on the rows left out).
    pub fn mul_vec(&self, y: &[f64]) -> Vec<f64> {
        let w = self.width;
        let mut out = vec![0.0; self.state_len];
        out[..w].par_iter_mut().enumerate().for_each(|(i, o)| {
            *o = self.jacobian[i * w..(i + 1) * w]
                .iter()
                .zip(&y[..w])
                .map(|(a, b)| a * b)
                .sum()
        });
        out
    }

    /// The tension preconditioner of this state (incompressible bilayers only).
    pub fn tension_preconditioner(&self) -> Option<&SchurPreconditioner> {
        self.tension_preconditioner.as_deref()
    }

    /// Factorises `I - c J` (`c = gamma h` in the scheme).
    pub fn factor(&self, c: f64) -> ImplicitSolver {
        let w = self.width;
        let mut m: Vec<f64> = self.jacobian.par_iter().map(|j| -c * j).collect();
        m.par_chunks_mut(w)
            .enumerate()
            .for_each(|(i, row)| row[i] += 1.0);
        ImplicitSolver {
            width: w,
            state_len: self.state_len,
            lu: DenseLu::from_row_major(w, &m),
        }
    }
}

impl ImplicitSolver {
    /// Solves `W k = b` for a flattened state `b`.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        assert_eq!(
            b.len(),
            self.state_len,
            "state of {} for {}",
            b.len(),
            self.state_len
        );
        let mut k = b.to_vec();
        self.lu.solve_in_place(&mut k[..self.width]);
        k
    }
}

impl Model {
    /// The linearisation `J` at `state` (module documentation).
    pub fn linearize(&self, state: &State) -> Result<Linearization, ModelError> {
        self.linearize_with(state, None, None)
    }

    /// [`Self::linearize`] given the lipid velocity of `state` if known (e.g. from its
    /// evaluation; a vesicle whose nodes do not follow the lipid needs it, and it is
    /// evaluated here otherwise), reusing `operator` if it was assembled for this geometry
    /// and viscosity ratio (e.g. kept by the evaluation at the same state,
    /// [`super::Evaluation::take_operator`]); any other operator is ignored and the
    /// geometry assembled anew. The result is the same either way.
    pub fn linearize_with(
        &self,
        state: &State,
        lipid_velocity: Option<&[Point]>,
        operator: Option<&StokesOperator>,
    ) -> Result<Linearization, ModelError> {
        let x = &state.positions;
        let n = self.quad.n_control();
        let w = 3 * n;
        self.quad.check_ctrl(x)?;
        let bilayer = self.bilayer_layer(state)?;
        let terms: Vec<JacobianTerm> = self
            .terms(bilayer.as_deref())
            .into_iter()
            .map(|t| t.jacobian)
            .collect();
        let h = force_jacobian(&self.quad, &terms, x)?;
        let mass = self.quad.mass_matrix(x)?;
        let lambda = self.params.viscosity_ratio;
        let assembled;
        let op = match operator {
            Some(op) if op.control() == x.as_slice() && op.lambda() == lambda => op,
            _ => {
                assembled = self.stokes_operator(x)?;
                &assembled
            }
        };
        let g = op.mobility_matrix();
        // B = G (M^-1 (x) I_3): row r of B is M^-1 applied to row r of G read as n points
        // (M symmetric).
        // As one `n x 3w` system: row i holds, for every row r of G and component c, the
        // value G[r][3i + c] at 3r + c; solved at once (each column bit for bit a single
        // mass solve), then read back.
        let mut z = vec![0.0; w * w];
        z.par_chunks_mut(3 * w).enumerate().for_each(|(i, z_row)| {
            for (dst, g_row) in z_row.chunks_exact_mut(3).zip(g.chunks_exact(w)) {
                dst.copy_from_slice(&g_row[3 * i..3 * i + 3]);
            }
        });
        mass.solve_rows_in_place(&mut z, 3 * w);
        let mut b = vec![0.0; w * w];
        b.par_chunks_mut(w).enumerate().for_each(|(r, b_row)| {
            for i in 0..n {
                b_row[3 * i..3 * i + 3]
                    .copy_from_slice(&z[i * 3 * w + 3 * r..i * 3 * w + 3 * r + 3]);
            }
        });
        // J = B H_local - sum c (B g) g^T.
        let mut jac = h.local.left_mul_dense(&b);
        for (c, gvec) in &h.rank_one {
            let bg: Vec<f64> = b
                .par_chunks(w)
                .map(|row| row.iter().zip(gvec).map(|(p, q)| p * q).sum::<f64>())
                .collect();
            jac.par_chunks_mut(w).zip(&bg).for_each(|(row, &s)| {
                row.iter_mut()
                    .zip(gvec)
                    .for_each(|(r, gj)| *r -= c * s * gj);
            });
        }
        let tension_preconditioner = if self.params.kind.incompressible_bilayer() {
            let div = Divergence::new(&self.quad, x)?;
            Some(Arc::new(project_incompressible(
                &mut jac,
                &b,
                div.matrix(),
                self.tension_params.null_mode_tol,
            )))
        } else {
            None
        };
        if let Some(kind) = self.params.tangential_mesh_motion() {
            let v = match lipid_velocity {
                Some(v) => v.to_vec(),
                None => self.evaluate(state)?.bilayer_velocity,
            };
            self.project_vesicle_mesh(&mut jac, x, &mass, kind, &v)?;
        }
        if self.params.kind.is_double_layer() && self.params.sliding {
            self.add_sliding(&mut jac, x, &mass)?;
        }
        Ok(Linearization {
            width: w,
            state_len: if self.has_reference_map() { 2 * w } else { w },
            jacobian: jac,
            tension_preconditioner,
        })
    }
}

impl Model {
    /// `r = c M^-1 F_term` and its derivative `dr/dX = M^-1 (c H_term - dM r)`, returned
    /// unsolved as the sparse `3n x 3n` matrix `c H_term - dM r` (`H_term = dF_term/dX`, `dM
    /// r` the variation of the mass matrix applied to `r`, [`Sliding::mass_variation`]):
    /// from `M r = c F`. The mass solve is left to [`Sliding::tangential_linearization`],
    /// which folds it into its own.
    fn density_derivative(
        &self,
        term: &Hyperelastic,
        c: f64,
        x: &[Point],
        mass: &MassMatrix,
        sliding: &Sliding,
    ) -> Result<(Vec<Point>, CsrMatrix), ModelError> {
        let n = x.len();
        let w = 3 * n;
        let mut f = vec![Point::zeros(); n];
        term.forces(x, &mut f)?;
        let r: Vec<Point> = mass.solve(&f).into_iter().map(|p| p * c).collect();
        let h = force_jacobian(&self.quad, &[JacobianTerm::Local(term)], x)?;
        let dm = sliding.mass_variation(&r)?;
        let mut trip: Vec<(usize, usize, f64)> = Vec::new();
        for row in 0..w {
            trip.extend(h.local.row(row).map(|(col, v)| (row, col, c * v)));
            trip.extend(dm.row(row).map(|(col, v)| (row, col, -v)));
        }
        Ok((r, CsrMatrix::from_triplets(w, w, &trip)))
    }

    /// `J <- J + Pi (dr/dX - J) + d(Pi)/dX [r - v]` for a pure vesicle whose nodes do not
    /// follow the lipid: the mesh velocity is `V = v + Pi (r - v)` with `r = k M^-1
    /// F_mesh` (`r = 0` for [`VesicleMesh::Normal`]; [`Model::density_derivative`]), so
    ///
    /// ```text
    /// dV/dX = J_v + Pi (dr/dX - J_v) + d(Pi)/dX [r - v]
    /// ```
    ///
    /// with `J_v` the lipid velocity's (the `jac` given: its `dG/dX`, `dP/dX` terms are
    /// left out as for every model) and `d(Pi)/dX [u]` the variation of the projector with
    /// the geometry at fixed `u` ([`Sliding::projection_derivative`]). That last term is
    /// not small: `Pi` removes the large tangential lipid velocity of tank-treading.
    /// Checked against central differences of the mesh velocity (`tests/physics/dynamics.rs`).
    fn project_vesicle_mesh(
        &self,
        jac: &mut [f64],
        x: &[Point],
        mass: &std::sync::Arc<MassMatrix>,
        kind: VesicleMesh,
        lipid_velocity: &[Point],
    ) -> Result<(), ModelError> {
        let sliding = Sliding::new(self.quad.clone(), x, mass.clone())?;
        // u = r - v and Y = dr/dX - J_v = -J_v + M^-1 (k H_mesh - dM r) (row-major 3n x 3n).
        let mut u: Vec<Point> = lipid_velocity.iter().map(|v| -v).collect();
        let y: Vec<f64> = jac.par_iter().map(|v| -v).collect();
        let mut unsolved = None;
        if let (VesicleMesh::Regularised, Some(mesh)) = (kind, &self.mesh_elastic) {
            let k = self.params.mesh_relaxation();
            let (r, rhs) = self.density_derivative(mesh, k, x, mass, &sliding)?;
            u.iter_mut().zip(&r).for_each(|(a, b)| *a += b);
            unsolved = Some(rhs);
        }
        let sparse: Vec<(f64, &CsrMatrix)> = unsolved.iter().map(|m| (1.0, m)).collect();
        let d = sliding.tangential_linearization(&u, Some(y), &sparse)?;
        jac.par_iter_mut().zip(&d).for_each(|(a, b)| *a += b);
        Ok(())
    }

    /// `J <- J + dw/dX` for the sliding velocity of a double layer, `w = (1/C_f) Pi q_SC =
    /// Pi r`, `r = (1/C_f) M^-1 F_SC` (the cytoskeleton nodes move with `v_BL + w`,
    /// [`crate::membrane::Sliding`]):
    ///
    /// ```text
    /// dw/dX = Pi M^-1 ((1/C_f) H_SC - dM r) + d(Pi)/dX [r],
    /// ```
    ///
    /// `H_SC = dF_SC/dX` ([`Model::density_derivative`]). The stiff part at small friction
    /// is `(1/C_f) Pi M^-1 H_SC` (eigenvalues of order `k_s/(C_f h^2)`); the other two
    /// terms are first order in the load and complete the exact derivative of `w`
    /// (`tests/physics/dynamics.rs`). Since `g . Pi = 0` the area rate of the stages is unchanged.
    pub(crate) fn add_sliding(
        &self,
        jac: &mut [f64],
        x: &[Point],
        mass: &std::sync::Arc<MassMatrix>,
    ) -> Result<(), ModelError> {
        let Some(sc) = &self.cytoskeleton_elastic else {
            return Ok(());
        };
        let inv = 1.0 / self.params.friction;
        if inv == 0.0 {
            return Ok(());
        }
        let sliding = Sliding::new(self.quad.clone(), x, mass.clone())?;
        let (r, rhs) = self.density_derivative(sc, inv, x, mass, &sliding)?;
        let d = sliding.tangential_linearization(&r, None, &[(1.0, &rhs)])?;
        jac.par_iter_mut().zip(&d).for_each(|(a, b)| *a += b);
        Ok(())
    }

    /// The derivative of the sliding velocity `w = v_SC - v_BL` alone (dense row-major
    /// `3n x 3n`; zero without sliding): the part [`Model::linearize`] adds for a double
    /// layer with sliding. For tests.
    pub fn sliding_jacobian(&self, state: &State) -> Result<Vec<f64>, ModelError> {
        let x = &state.positions;
        let w = 3 * x.len();
        let mut jac = vec![0.0; w * w];
        if self.params.kind.is_double_layer() && self.params.sliding {
            let mass = self.quad.mass_matrix(x)?;
            self.add_sliding(&mut jac, x, &mass)?;
        }
        Ok(jac)
    }
}

/// `J <- P J` with `P = I - C S^-1 D`, `C = B D^T` (`3n x n`), `S = D C` (module
/// documentation); `jac` and `b` are row-major `3n x 3n`, `d` is `n x 3n`. Returns the LU
/// of `S` (shifted when its constant mode is null) as the tension preconditioner.
fn project_incompressible(
    jac: &mut [f64],
    b: &[f64],
    d: &CsrMatrix,
    null_mode_tol: f64,
) -> SchurPreconditioner {
    let n = d.nrows();
    let w = d.ncols();
    // C = B D^T: row r of C holds the rows of D dotted with row r of B.
    let mut c = vec![0.0; w * n];
    c.par_chunks_mut(n)
        .zip(b.par_chunks(w))
        .for_each(|(c_row, b_row)| {
            for (j, cj) in c_row.iter_mut().enumerate() {
                *cj = d.row(j).map(|(col, v)| v * b_row[col]).sum();
            }
        });
    // Rows of D applied to a row-major matrix with `cols` columns: (D X)_i = sum_c D_ic X_c.
    let d_times = |x: &[f64], cols: usize| -> Vec<f64> {
        let mut out = vec![0.0; n * cols];
        out.par_chunks_mut(cols).enumerate().for_each(|(i, row)| {
            for (col, v) in d.row(i) {
                for (o, xv) in row.iter_mut().zip(&x[col * cols..(col + 1) * cols]) {
                    *o += v * xv;
                }
            }
        });
        out
    };
    let mut s = d_times(&c, n);
    let mut dj = d_times(jac, w);
    // Constant-tension mode: relative response |S 1| / (|1| |S|_F / sqrt(n)) = |S 1| / |S|_F.
    let s_norm = s.iter().map(|v| v * v).sum::<f64>().sqrt();
    let s1: f64 = s
        .chunks(n)
        .map(|row| row.iter().sum::<f64>().powi(2))
        .sum::<f64>()
        .sqrt();
    let rho = s1 / s_norm;
    if rho < null_mode_tol {
        let shift = s_norm / n as f64;
        s.iter_mut().for_each(|v| *v += shift);
        for col in 0..w {
            let mean = (0..n).map(|i| dj[i * w + col]).sum::<f64>() / n as f64;
            (0..n).for_each(|i| dj[i * w + col] -= mean);
        }
    }
    let lu = DenseLu::from_row_major(n, &s);
    let x = lu.solve_row_major(&dj, w);
    gemm_row_major(jac, -1.0, &c, &x, (w, n, w));
    SchurPreconditioner::new(lu)
}
