//! Restarted GMRES(m) for real, general (non-symmetric) linear systems
//! `A x = b`, with an optional right preconditioner.
//!
//! # Method
//!
//! Each cycle starts from the current iterate `x₀` with the *true* residual
//! `r₀ = b − A x₀`, `β = ‖r₀‖`, `v₁ = r₀ / β`, and builds an orthonormal basis
//! `V_{k+1} = [v₁ … v_{k+1}]` of the Krylov space of `A M⁻¹` by the Arnoldi
//! process,
//!
//! ```text
//! A M⁻¹ V_k = V_{k+1} H̄_k,     H̄_k ∈ R^{(k+1)×k} upper Hessenberg,
//! ```
//!
//! orthogonalising with modified Gram–Schmidt and one conditional second pass
//! ("twice is enough": repeated when the norm drops below `1/√2` of its value
//! before orthogonalisation). The least-squares problem
//! `min_y ‖β e₁ − H̄_k y‖` is updated incrementally with Givens rotations, whose
//! last rotated entry `|g_{k+1}|` equals the residual norm of the Arnoldi
//! solution (in exact arithmetic). At the end of a cycle
//! `x = x₀ + M⁻¹ V_k y` (`M⁻¹ = I` without preconditioner). With right
//! preconditioning the minimised residual is that of the original system,
//! `b − A x`, so the tolerance refers to the unpreconditioned residual.
//!
//! # Convergence test
//!
//! Inside a cycle the Arnoldi estimate `|g_{k+1}| / ‖b‖ ≤ rel_tol` ends the
//! cycle early; the solver only *reports* convergence after recomputing the
//! true relative residual `‖b − A x‖ / ‖b‖ ≤ rel_tol` (at every restart and at
//! the end), so the reported `relative_residual` is never an estimate.
//!
//! # Breakdown
//!
//! If the new Arnoldi vector vanishes (`h_{k+1,k} ≤ 10⁻¹³ ‖A M⁻¹ v_k‖`), the
//! Krylov space is invariant. If `H_k` is nonsingular this is a *happy
//! breakdown*: the cycle's solution is exact (up to rounding) and the cycle
//! ends. If `H_k` is (numerically) singular (`|r_kk| ≤ 10⁻¹³ · max_j ‖A M⁻¹ v_j‖`
//! after the rotations) the operator is singular on the Krylov space and no
//! further iteration can reduce the residual: the solver applies the best
//! update from the first `k − 1` directions and returns
//! [`GmresError::NotConverged`] at once instead of spinning until
//! `max_iterations`.

use thiserror::Error;

/// Parameters of [`gmres`] / [`gmres_preconditioned`].
///
/// `Default`: `restart = 50`, `max_iterations = 1000`, `rel_tol = 1e-12`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GmresParams {
    /// Krylov dimension `m` of one cycle before restarting (`≥ 1`). Memory is
    /// `min(m, n) · n` doubles for the basis plus `O(n + m²)`. Values larger than the
    /// system size `n` are capped at `n`.
    pub restart: usize,
    /// Maximum total number of Arnoldi steps (operator applications inside the
    /// Krylov cycles) over all restarts. `0` only checks the initial guess.
    pub max_iterations: usize,
    /// Target for the true relative residual `‖b − A x‖ / ‖b‖`, in `(0, 1)`.
    pub rel_tol: f64,
}

impl Default for GmresParams {
    fn default() -> Self {
        GmresParams {
            restart: 50,
            max_iterations: 1000,
            rel_tol: 1e-12,
        }
    }
}

impl GmresParams {
    /// Checks `restart ≥ 1` and `0 < rel_tol < 1` (finite).
    ///
    /// # Errors
    ///
    /// [`GmresError::InvalidRestart`] or [`GmresError::InvalidTolerance`],
    /// carrying the offending value.
    pub fn validate(&self) -> Result<(), GmresError> {
        if self.restart == 0 {
            return Err(GmresError::InvalidRestart {
                restart: self.restart,
            });
        }
        if !(self.rel_tol > 0.0 && self.rel_tol < 1.0) {
            return Err(GmresError::InvalidTolerance {
                rel_tol: self.rel_tol,
            });
        }
        Ok(())
    }
}

/// Outcome of a converged GMRES solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmresReport {
    /// Total Arnoldi steps (operator applications inside Krylov cycles).
    pub iterations: usize,
    /// True relative residual `‖b − A x‖ / ‖b‖` of the returned `x`
    /// (recomputed, not the Arnoldi estimate; 0 for `b = 0`).
    pub relative_residual: f64,
    /// Number of Krylov cycles started (1 = no restart was needed).
    pub cycles: usize,
    /// Total operator applications, including the residual recomputations:
    /// `iterations + cycles + 1` whenever `b ≠ 0` (0 for `b = 0`). Each
    /// preconditioned Arnoldi step also applies `M⁻¹` once, plus once per cycle.
    pub matvecs: usize,
}

/// Errors of [`gmres`] / [`gmres_preconditioned`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum GmresError {
    /// `restart` was 0.
    #[error("GMRES restart length must be at least 1, got {restart}")]
    InvalidRestart {
        /// The value given.
        restart: usize,
    },
    /// `rel_tol` was not in the open interval `(0, 1)`.
    #[error("GMRES rel_tol must lie in the open interval (0, 1), got {rel_tol:e}")]
    InvalidTolerance {
        /// The value given.
        rel_tol: f64,
    },
    /// `b` and `x` have different lengths.
    #[error(
        "GMRES: right-hand side has length {rhs_len} but the solution vector has length {x_len}"
    )]
    DimensionMismatch {
        /// Length of `b`.
        rhs_len: usize,
        /// Length of `x`.
        x_len: usize,
    },
    /// A NaN or infinity appeared (in `b`, `x₀`, or the output of the operator
    /// or preconditioner).
    #[error(
        "GMRES: a non-finite value (NaN or infinity) appeared after {iterations} iterations; \
         check the right-hand side, the initial guess, the operator and the preconditioner"
    )]
    NonFinite {
        /// Arnoldi steps completed when it was detected.
        iterations: usize,
    },
    /// The tolerance was not reached within `max_iterations`, or the iteration
    /// stagnated on an invariant Krylov space of a singular operator. `x` holds
    /// the last iterate, whose true relative residual is `relative_residual`.
    #[error(
        "GMRES did not converge: relative residual {relative_residual:e} after {iterations} \
         iterations, tolerance {rel_tol:e}"
    )]
    NotConverged {
        /// Arnoldi steps performed.
        iterations: usize,
        /// True relative residual `‖b − A x‖ / ‖b‖` of the returned `x`.
        relative_residual: f64,
        /// The requested tolerance.
        rel_tol: f64,
    },
}

/// Relative size below which a new Arnoldi vector counts as zero (breakdown)
/// and below which a rotated diagonal entry counts as singular.
const BREAKDOWN_TOL: f64 = 1e-13;

/// A `1/√2` drop of the norm during Gram–Schmidt triggers a second pass.
const REORTH_THRESHOLD: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Solves `A x = b` by restarted GMRES without preconditioner.
///
/// * `apply_a(v, y)` must compute `y = A v`; both slices have length
///   `n = b.len()`, and `y` is zero-filled before every call (so the closure
///   may either overwrite or accumulate into it).
/// * `x` holds the initial guess on entry and the solution on return (also on
///   [`GmresError::NotConverged`], then the last iterate).
///
/// `b = 0` sets `x = 0` and returns immediately with zero iterations.
///
/// # Errors
///
/// Invalid parameters ([`GmresParams::validate`]), length mismatch, non-finite
/// values, or [`GmresError::NotConverged`] with the iteration count and the
/// true relative residual. See the module documentation for the algorithm.
pub fn gmres<A>(
    mut apply_a: A,
    b: &[f64],
    x: &mut [f64],
    params: &GmresParams,
) -> Result<GmresReport, GmresError>
where
    A: FnMut(&[f64], &mut [f64]),
{
    gmres_impl(&mut apply_a, None, b, x, params)
}

/// Solves `A x = b` by restarted GMRES with the right preconditioner `M`:
/// GMRES is applied to `A M⁻¹ u = b`, `x = M⁻¹ u`.
///
/// `apply_m_inv(v, z)` must compute `z = M⁻¹ v` for a *fixed linear* `M`
/// (it is applied once more at the end of each cycle to form the update
/// `M⁻¹ V_k y`, which is only correct for a linear, unchanging `M`); `z` is
/// zero-filled before every call. Everything else as in [`gmres`]; the
/// tolerance refers to the true residual `‖b − A x‖ / ‖b‖` of the original
/// system.
///
/// # Errors
///
/// As for [`gmres`].
pub fn gmres_preconditioned<A, M>(
    mut apply_a: A,
    mut apply_m_inv: M,
    b: &[f64],
    x: &mut [f64],
    params: &GmresParams,
) -> Result<GmresReport, GmresError>
where
    A: FnMut(&[f64], &mut [f64]),
    M: FnMut(&[f64], &mut [f64]),
{
    gmres_impl(&mut apply_a, Some(&mut apply_m_inv), b, x, params)
}

type Operator<'a> = &'a mut dyn FnMut(&[f64], &mut [f64]);

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y ← y − c x`.
fn axpy_neg(c: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi -= c * xi;
    }
}

/// Calls `op(input, out)` after zero-filling `out`.
fn call(op: &mut dyn FnMut(&[f64], &mut [f64]), input: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    op(input, out);
}

/// Givens rotation `(c, s, r)` with `[c s; −s c] [a; b] = [r; 0]`.
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let r = a.hypot(b);
    if r == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / r, b / r, r)
    }
}

fn gmres_impl(
    apply_a: Operator<'_>,
    mut apply_m_inv: Option<Operator<'_>>,
    b: &[f64],
    x: &mut [f64],
    params: &GmresParams,
) -> Result<GmresReport, GmresError> {
    params.validate()?;
    let n = b.len();
    if x.len() != n {
        return Err(GmresError::DimensionMismatch {
            rhs_len: n,
            x_len: x.len(),
        });
    }
    let b_norm = norm(b);
    if !b_norm.is_finite() || x.iter().any(|v| !v.is_finite()) {
        return Err(GmresError::NonFinite { iterations: 0 });
    }
    if b_norm == 0.0 {
        x.fill(0.0);
        return Ok(GmresReport {
            iterations: 0,
            relative_residual: 0.0,
            cycles: 0,
            matvecs: 0,
        });
    }
    let rel_tol = params.rel_tol;
    let m = params.restart.min(n);

    // Krylov basis v_0..v_{m−1} (row i = v_i; v_m is never needed), Hessenberg
    // matrix (column-major, (m + 1) × m), rotations, rotated right-hand side.
    let mut basis = vec![0.0; m * n];
    let mut hess = vec![0.0; (m + 1) * m];
    let mut cs = vec![0.0; m];
    let mut sn = vec![0.0; m];
    let mut g = vec![0.0; m + 1];
    let mut y = vec![0.0; m];
    let mut w = vec![0.0; n];
    let mut z = vec![0.0; n];

    let mut iterations = 0;
    let mut cycles = 0;
    let mut matvecs = 0;
    let mut stagnated = false;

    loop {
        // True residual r = b − A x, stored in v_0.
        call(apply_a, x, &mut w);
        matvecs += 1;
        let v0 = &mut basis[..n];
        for ((ri, bi), ai) in v0.iter_mut().zip(b).zip(&w) {
            *ri = bi - ai;
        }
        let beta = norm(v0);
        let relative_residual = beta / b_norm;
        if !relative_residual.is_finite() {
            return Err(GmresError::NonFinite { iterations });
        }
        if relative_residual <= rel_tol {
            return Ok(GmresReport {
                iterations,
                relative_residual,
                cycles,
                matvecs,
            });
        }
        if stagnated || iterations >= params.max_iterations {
            return Err(GmresError::NotConverged {
                iterations,
                relative_residual,
                rel_tol,
            });
        }

        cycles += 1;
        for ri in v0.iter_mut() {
            *ri /= beta;
        }
        g.fill(0.0);
        g[0] = beta;
        let mut h_scale: f64 = 0.0;
        let mut k = 0; // number of columns of H̄ in the least-squares solve

        for j in 0..m {
            if iterations >= params.max_iterations {
                break;
            }
            // w = A M⁻¹ v_j
            {
                let vj = &basis[j * n..(j + 1) * n];
                match apply_m_inv.as_mut() {
                    Some(m_inv) => {
                        call(&mut **m_inv, vj, &mut z);
                        call(apply_a, &z, &mut w);
                    }
                    None => call(apply_a, vj, &mut w),
                }
            }
            iterations += 1;
            matvecs += 1;
            let norm_aw = norm(&w);
            if !norm_aw.is_finite() {
                return Err(GmresError::NonFinite { iterations });
            }
            h_scale = h_scale.max(norm_aw);

            // Modified Gram–Schmidt, with one conditional second pass.
            let col = &mut hess[j * (m + 1)..(j + 1) * (m + 1)];
            for (i, hij) in col.iter_mut().enumerate().take(j + 1) {
                let vi = &basis[i * n..(i + 1) * n];
                let h = dot(&w, vi);
                axpy_neg(h, vi, &mut w);
                *hij = h;
            }
            let mut h_next = norm(&w);
            if h_next < REORTH_THRESHOLD * norm_aw {
                for (i, hij) in col.iter_mut().enumerate().take(j + 1) {
                    let vi = &basis[i * n..(i + 1) * n];
                    let h = dot(&w, vi);
                    axpy_neg(h, vi, &mut w);
                    *hij += h;
                }
                h_next = norm(&w);
            }

            // Previous rotations, then a new one to annihilate h_{j+1,j}.
            for i in 0..j {
                let (a, bb) = (col[i], col[i + 1]);
                col[i] = cs[i] * a + sn[i] * bb;
                col[i + 1] = -sn[i] * a + cs[i] * bb;
            }
            let (c, s, r) = givens(col[j], h_next);
            cs[j] = c;
            sn[j] = s;
            col[j] = r;
            col[j + 1] = 0.0;
            g[j + 1] = -s * g[j];
            g[j] *= c;
            k = j + 1;

            let breakdown = h_next <= BREAKDOWN_TOL * norm_aw;
            if breakdown {
                if r.abs() <= BREAKDOWN_TOL * h_scale {
                    // Singular on an invariant subspace: drop the last column;
                    // nothing further can be gained.
                    k = j;
                    stagnated = true;
                }
                break;
            }
            if g[j + 1].abs() <= rel_tol * b_norm {
                break;
            }
            if j + 1 < m {
                let next = &mut basis[(j + 1) * n..(j + 2) * n];
                for (vi, wi) in next.iter_mut().zip(&w) {
                    *vi = wi / h_next;
                }
            }
        }

        // Back substitution R y = g, then x += M⁻¹ (V_k y).
        if k > 0 {
            for i in (0..k).rev() {
                let mut acc = g[i];
                for l in (i + 1)..k {
                    acc -= hess[l * (m + 1) + i] * y[l];
                }
                y[i] = acc / hess[i * (m + 1) + i];
            }
            w.fill(0.0);
            for (i, &yi) in y.iter().enumerate().take(k) {
                let vi = &basis[i * n..(i + 1) * n];
                for (wl, vl) in w.iter_mut().zip(vi) {
                    *wl += yi * vl;
                }
            }
            match apply_m_inv.as_mut() {
                Some(m_inv) => {
                    call(&mut **m_inv, &w, &mut z);
                    for (xi, zi) in x.iter_mut().zip(&z) {
                        *xi += zi;
                    }
                }
                None => {
                    for (xi, wi) in x.iter_mut().zip(&w) {
                        *xi += wi;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::sparse::CsrMatrix;

    /// SplitMix64: small deterministic generator for test data.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [-1, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// Row-major dense matrix as a closure-friendly operator.
    struct Dense {
        n: usize,
        a: Vec<f64>,
    }

    impl Dense {
        fn apply(&self, x: &[f64], y: &mut [f64]) {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = dot(&self.a[i * self.n..(i + 1) * self.n], x);
            }
        }
        fn mul(&self, x: &[f64]) -> Vec<f64> {
            let mut y = vec![0.0; self.n];
            self.apply(x, &mut y);
            y
        }
    }

    /// Random non-symmetric matrix with entries in [-1, 1) off the diagonal
    /// and `a_ii = margin · Σ_j≠i |a_ij|`, sign alternating.
    fn diag_dominant(n: usize, margin: f64, seed: u64) -> Dense {
        let mut rng = Rng(seed);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            let mut off = 0.0;
            for j in 0..n {
                if i != j {
                    let v = rng.uniform();
                    a[i * n + j] = v;
                    off += v.abs();
                }
            }
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            a[i * n + i] = sign * margin * off;
        }
        Dense { n, a }
    }

    fn rel_err(x: &[f64], exact: &[f64]) -> f64 {
        let num: f64 = x.iter().zip(exact).map(|(a, b)| (a - b).powi(2)).sum();
        (num / dot(exact, exact)).sqrt()
    }

    fn true_rel_residual(op: &Dense, x: &[f64], b: &[f64]) -> f64 {
        let ax = op.mul(x);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
        norm(&r) / norm(b)
    }

    #[test]
    fn default_params_and_validation() {
        let p = GmresParams::default();
        assert_eq!((p.restart, p.max_iterations, p.rel_tol), (50, 1000, 1e-12));
        assert!(p.validate().is_ok());
        let bad = GmresParams { restart: 0, ..p };
        let e = bad.validate().unwrap_err();
        assert_eq!(e, GmresError::InvalidRestart { restart: 0 });
        assert!(e.to_string().contains("at least 1, got 0"));
        for tol in [0.0, 1.0, -1e-3, 2.0, f64::NAN, f64::INFINITY] {
            let e = GmresParams { rel_tol: tol, ..p }.validate().unwrap_err();
            assert!(matches!(e, GmresError::InvalidTolerance { .. }), "{tol}");
            assert!(e.to_string().contains("(0, 1)"), "{e}");
        }
        let e = GmresParams { rel_tol: 1.5, ..p }.validate().unwrap_err();
        assert!(e.to_string().contains("1.5e0"), "{e}");
        // The solver validates too.
        let mut x = vec![0.0; 2];
        let e = gmres(|v, y| y.copy_from_slice(v), &[1.0, 1.0], &mut x, &bad).unwrap_err();
        assert_eq!(e, GmresError::InvalidRestart { restart: 0 });
    }

    #[test]
    fn random_diagonally_dominant_nonsymmetric_200() {
        let n = 200;
        let op = diag_dominant(n, 1.2, 42);
        let mut rng = Rng(1);
        let exact: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let b = op.mul(&exact);
        let mut x = vec![0.0; n];
        let rep = gmres(|v, y| op.apply(v, y), &b, &mut x, &GmresParams::default()).unwrap();
        let err = rel_err(&x, &exact);
        let res = true_rel_residual(&op, &x, &b);
        eprintln!(
            "n=200 dominant: {} iterations, {} cycles, reported residual {:.2e}, \
             recomputed {:.2e}, solution error {:.2e}",
            rep.iterations, rep.cycles, rep.relative_residual, res, err
        );
        assert!(rep.relative_residual <= 1e-12);
        assert!((res - rep.relative_residual).abs() <= 1e-14);
        assert!(err < 1e-11, "{err:e}");
        assert_eq!(rep.matvecs, rep.iterations + rep.cycles + 1);
    }

    /// 1D convection–diffusion −u'' + γ u' on a uniform grid (central
    /// differences, Dirichlet), non-symmetric tridiagonal, as a CSR matrix.
    fn convection_diffusion(n: usize, gamma: f64) -> CsrMatrix {
        let h = 1.0 / (n + 1) as f64;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 2.0 / (h * h)));
            if i > 0 {
                t.push((i, i - 1, -1.0 / (h * h) - gamma / (2.0 * h)));
            }
            if i + 1 < n {
                t.push((i, i + 1, -1.0 / (h * h) + gamma / (2.0 * h)));
            }
        }
        CsrMatrix::from_triplets(n, n, &t)
    }

    #[test]
    fn restarted_gmres5_converges_on_a_system_needing_restarts() {
        let n = 100;
        let op = diag_dominant(n, 1.5, 9);
        let mut rng = Rng(2);
        let exact: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let b = op.mul(&exact);
        let mut x = vec![0.0; n];
        let params = GmresParams {
            restart: 5,
            max_iterations: 2000,
            rel_tol: 1e-12,
        };
        let rep = gmres(|v, y| op.apply(v, y), &b, &mut x, &params).unwrap();
        let err = rel_err(&x, &exact);
        eprintln!(
            "GMRES(5): {} iterations in {} cycles, residual {:.2e}, error {:.2e}",
            rep.iterations, rep.cycles, rep.relative_residual, err
        );
        assert!(rep.cycles > 1, "expected restarts, got {rep:?}");
        assert!(rep.relative_residual <= 1e-12 && err < 1e-11);
    }

    #[test]
    fn sparse_convection_diffusion_with_csr_operator() {
        let n = 120;
        let a = convection_diffusion(n, 20.0);
        let exact: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.1).sin() + 0.5).collect();
        let b = a.mul_vec(&exact);
        let mut x = vec![0.0; n];
        let params = GmresParams {
            restart: 120,
            max_iterations: 400,
            rel_tol: 1e-12,
        };
        let rep = gmres(|v, y| a.mul_vec_into(v, y), &b, &mut x, &params).unwrap();
        let err = rel_err(&x, &exact);
        eprintln!(
            "convection-diffusion n=120: {} iterations, residual {:.2e}, error {:.2e}",
            rep.iterations, rep.relative_residual, err
        );
        // cond(A) ≈ 6e3 here, so the error may exceed the residual by that factor.
        assert!(rep.relative_residual <= 1e-12 && err < 1e-8, "{err:e}");
    }

    #[test]
    fn identity_converges_in_one_iteration() {
        let b: Vec<f64> = (0..10).map(|i| i as f64 - 3.5).collect();
        let mut x = vec![0.0; 10];
        let rep = gmres(
            |v, y| y.copy_from_slice(v),
            &b,
            &mut x,
            &GmresParams::default(),
        )
        .unwrap();
        assert_eq!(rep.iterations, 1);
        assert_eq!(rep.cycles, 1);
        // x = (β y) v_1 with v_1 = b / β: exact up to rounding.
        assert!(rep.relative_residual < 1e-15);
        for (xi, bi) in x.iter().zip(&b) {
            assert!((xi - bi).abs() <= 2e-16 * bi.abs());
        }
    }

    #[test]
    fn three_distinct_eigenvalues_converge_in_three_iterations() {
        // Diagonalizable with 3 distinct eigenvalues: the minimal polynomial
        // has degree 3, so GMRES is exact after 3 steps (happy breakdown).
        let n = 30;
        let d: Vec<f64> = (0..n).map(|i| [1.0, 3.0, -2.0][i % 3]).collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut x = vec![0.0; n];
        let op = |v: &[f64], y: &mut [f64]| {
            for i in 0..v.len() {
                y[i] = d[i] * v[i];
            }
        };
        let rep = gmres(op, &b, &mut x, &GmresParams::default()).unwrap();
        assert_eq!(rep.iterations, 3);
        assert_eq!(rep.cycles, 1);
        for i in 0..n {
            assert!((x[i] - b[i] / d[i]).abs() < 1e-13 * (b[i] / d[i]).abs());
        }
        assert!(rep.relative_residual < 1e-14);
    }

    #[test]
    fn zero_rhs_returns_zero_immediately() {
        let mut x = vec![3.0, -1.0, 2.0];
        let mut calls = 0;
        let rep = gmres(
            |v, y| {
                calls += 1;
                y.copy_from_slice(v)
            },
            &[0.0; 3],
            &mut x,
            &GmresParams::default(),
        )
        .unwrap();
        assert_eq!(x, vec![0.0; 3]);
        assert_eq!(
            (rep.iterations, rep.matvecs, rep.relative_residual),
            (0, 0, 0.0)
        );
        assert_eq!(calls, 0);
        // Empty system.
        let rep = gmres(|_, _| {}, &[], &mut [], &GmresParams::default()).unwrap();
        assert_eq!(rep.iterations, 0);
    }

    #[test]
    fn exact_initial_guess_needs_no_iterations() {
        let op = diag_dominant(20, 2.0, 5);
        let exact = vec![1.0; 20];
        let b = op.mul(&exact);
        let mut x = exact.clone();
        let params = GmresParams {
            rel_tol: 1e-10,
            ..GmresParams::default()
        };
        let rep = gmres(|v, y| op.apply(v, y), &b, &mut x, &params).unwrap();
        assert_eq!((rep.iterations, rep.cycles, rep.matvecs), (0, 0, 1));
        assert_eq!(x, exact);
    }

    #[test]
    fn singular_operator_with_rhs_outside_range_reports_not_converged() {
        // A = diag(1, …, 1, 0), b = e_n: A v_1 = 0, the Krylov space is
        // invariant and A is singular on it. Expected: immediate stop.
        let n = 8;
        let op = |v: &[f64], y: &mut [f64]| {
            y[..n - 1].copy_from_slice(&v[..n - 1]);
            y[n - 1] = 0.0;
        };
        let mut b = vec![0.0; n];
        b[n - 1] = 1.0;
        let mut x = vec![0.0; n];
        let e = gmres(op, &b, &mut x, &GmresParams::default()).unwrap_err();
        assert_eq!(
            e,
            GmresError::NotConverged {
                iterations: 1,
                relative_residual: 1.0,
                rel_tol: 1e-12
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains("after 1 iterations") && msg.contains("1e0"),
            "{msg}"
        );

        // b = e_1 + e_n: the Krylov space span{b, A b} = span{e_1, e_n} is
        // invariant after 2 steps with A singular on it. The best iterate from
        // the first direction is x = c b with c = argmin ‖b − c e_1‖ = 1, i.e.
        // x = e_1 + e_n, residual e_n, relative residual 1/√2 (optimal: e_n is
        // orthogonal to range(A)).
        let mut b = vec![0.0; n];
        b[0] = 1.0;
        b[n - 1] = 1.0;
        let mut x = vec![0.0; n];
        match gmres(op, &b, &mut x, &GmresParams::default()).unwrap_err() {
            GmresError::NotConverged {
                iterations,
                relative_residual,
                rel_tol,
            } => {
                assert_eq!(iterations, 2);
                assert!((relative_residual - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
                assert_eq!(rel_tol, 1e-12);
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(
            (x[0] - 1.0).abs() < 1e-15 && (x[n - 1] - 1.0).abs() < 1e-15,
            "{x:?}"
        );
        assert!(x[1..n - 1].iter().all(|v| v.abs() < 1e-15), "{x:?}");
    }

    #[test]
    fn cyclic_shift_stagnates_under_restart_and_hits_max_iterations() {
        // The cyclic shift S e_i = e_{i+1 mod n} with b = e_1: GMRES makes no
        // progress before step n, so GMRES(5) with n = 20 stagnates at
        // relative residual exactly 1 until max_iterations.
        let n = 20;
        let op = |v: &[f64], y: &mut [f64]| {
            for i in 0..n {
                y[(i + 1) % n] = v[i];
            }
        };
        let mut b = vec![0.0; n];
        b[0] = 1.0;
        let mut x = vec![0.0; n];
        let params = GmresParams {
            restart: 5,
            max_iterations: 40,
            rel_tol: 1e-8,
        };
        let e = gmres(op, &b, &mut x, &params).unwrap_err();
        assert_eq!(
            e,
            GmresError::NotConverged {
                iterations: 40,
                relative_residual: 1.0,
                rel_tol: 1e-8
            }
        );
        assert!(e.to_string().contains("after 40 iterations"));
        // Full GMRES (restart ≥ n) solves it in exactly n steps.
        let mut x = vec![0.0; n];
        let params = GmresParams {
            restart: 20,
            max_iterations: 40,
            rel_tol: 1e-8,
        };
        let rep = gmres(op, &b, &mut x, &params).unwrap();
        assert_eq!(rep.iterations, n);
        assert!((x[n - 1] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn max_iterations_zero_only_checks_initial_guess() {
        let b = vec![1.0, 2.0];
        let mut x = vec![0.0; 2];
        let params = GmresParams {
            max_iterations: 0,
            ..GmresParams::default()
        };
        let e = gmres(|v, y| y.copy_from_slice(v), &b, &mut x, &params).unwrap_err();
        assert_eq!(
            e,
            GmresError::NotConverged {
                iterations: 0,
                relative_residual: 1.0,
                rel_tol: 1e-12
            }
        );
    }

    #[test]
    fn right_jacobi_preconditioner_on_badly_scaled_system() {
        // Rows scaled over six orders of magnitude: A = D B.
        let n = 150;
        let mut op = diag_dominant(n, 1.3, 77);
        for i in 0..n {
            let s = 10f64.powf(6.0 * i as f64 / (n - 1) as f64);
            for j in 0..n {
                op.a[i * n + j] *= s;
            }
        }
        let diag: Vec<f64> = (0..n).map(|i| op.a[i * n + i]).collect();
        let mut rng = Rng(3);
        let exact: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let b = op.mul(&exact);
        let params = GmresParams {
            restart: 30,
            max_iterations: 600,
            rel_tol: 1e-12,
        };
        let mut x = vec![0.0; n];
        let rep = gmres_preconditioned(
            |v, y| op.apply(v, y),
            |v, z| {
                for i in 0..n {
                    z[i] = v[i] / diag[i];
                }
            },
            &b,
            &mut x,
            &params,
        )
        .unwrap();
        let err = rel_err(&x, &exact);
        let res = true_rel_residual(&op, &x, &b);
        let mut x_plain = vec![0.0; n];
        let plain = gmres(|v, y| op.apply(v, y), &b, &mut x_plain, &params);
        let plain_iterations = match plain {
            Ok(r) => r.iterations,
            Err(GmresError::NotConverged { iterations, .. }) => iterations,
            Err(e) => panic!("{e}"),
        };
        eprintln!(
            "Jacobi-preconditioned: {} iterations (unpreconditioned: {plain_iterations}), \
             residual {res:.2e}, error {err:.2e}",
            rep.iterations
        );
        assert!(rep.relative_residual <= 1e-12 && (res - rep.relative_residual).abs() < 1e-14);
        assert!(err < 1e-10, "{err:e}");
        assert!(2 * rep.iterations < plain_iterations);
    }

    #[test]
    fn operator_output_is_zeroed_before_each_call() {
        // An accumulating operator (y += A x) gives correct results.
        let op = diag_dominant(15, 2.0, 8);
        let exact = vec![0.5; 15];
        let b = op.mul(&exact);
        let mut x = vec![0.0; 15];
        let accumulate = |v: &[f64], y: &mut [f64]| {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi += dot(&op.a[i * 15..(i + 1) * 15], v);
            }
        };
        gmres(accumulate, &b, &mut x, &GmresParams::default()).unwrap();
        assert!(rel_err(&x, &exact) < 1e-11);
    }

    #[test]
    fn dimension_mismatch_and_non_finite_are_errors() {
        let mut x = vec![0.0; 3];
        let e = gmres(
            |v, y| y.copy_from_slice(v),
            &[1.0; 4],
            &mut x,
            &GmresParams::default(),
        )
        .unwrap_err();
        assert_eq!(
            e,
            GmresError::DimensionMismatch {
                rhs_len: 4,
                x_len: 3
            }
        );
        assert!(e.to_string().contains("length 4") && e.to_string().contains("length 3"));

        let e = gmres(
            |_, y| y.fill(f64::NAN),
            &[1.0; 3],
            &mut x,
            &GmresParams::default(),
        )
        .unwrap_err();
        assert!(matches!(e, GmresError::NonFinite { .. }), "{e:?}");
        let e = gmres(
            |v, y| y.copy_from_slice(v),
            &[1.0, f64::NAN, 0.0],
            &mut x,
            &GmresParams::default(),
        )
        .unwrap_err();
        assert_eq!(e, GmresError::NonFinite { iterations: 0 });
        let e = gmres_preconditioned(
            |v, y| y.copy_from_slice(v),
            |_, z| z.fill(f64::INFINITY),
            &[1.0; 3],
            &mut [0.0; 3],
            &GmresParams::default(),
        )
        .unwrap_err();
        assert_eq!(e, GmresError::NonFinite { iterations: 1 });
    }
}
