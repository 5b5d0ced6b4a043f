//! Restarted GMRES (Saad & Schultz 1986) for real non-symmetric systems `A x = b`, with the
//! operator given as a closure. Arnoldi by modified Gram-Schmidt with one
//! re-orthogonalisation pass, least squares by Givens rotations.

use thiserror::Error;

/// Parameters of [`gmres`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmresParams {
    /// Krylov dimension before a restart (>= 1). Default 50.
    pub restart: usize,
    /// Largest total number of iterations (matrix-vector products). Default 1000.
    pub max_iterations: usize,
    /// Target relative residual `||b - A x|| / ||b||`, in (0, 1). Default 1e-12.
    pub rel_tol: f64,
}

impl Default for GmresParams {
    fn default() -> Self {
        Self {
            restart: 50,
            max_iterations: 1000,
            rel_tol: 1e-12,
        }
    }
}

/// Outcome of a converged solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmresReport {
    /// Matrix-vector products used.
    pub iterations: usize,
    /// True relative residual at the end.
    pub relative_residual: f64,
}

/// Failure of [`gmres`].
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GmresError {
    #[error("GMRES restart {0} must be >= 1")]
    Restart(usize),
    #[error("GMRES rel_tol {0} must lie in (0, 1)")]
    Tolerance(f64),
    #[error("GMRES: right-hand side of length {b}, initial guess of length {x}")]
    Length { b: usize, x: usize },
    #[error("GMRES did not converge: relative residual {relative_residual:e} > {rel_tol:e} after {iterations} iterations")]
    NotConverged {
        iterations: usize,
        relative_residual: f64,
        rel_tol: f64,
    },
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// Solves `A x = b`; `x` holds the initial guess on entry and the solution on exit.
/// `op(x, y)` must write `y = A x`.
pub fn gmres(
    mut op: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    params: &GmresParams,
) -> Result<GmresReport, GmresError> {
    let n = b.len();
    if params.restart == 0 {
        return Err(GmresError::Restart(params.restart));
    }
    if !(params.rel_tol > 0.0 && params.rel_tol < 1.0) {
        return Err(GmresError::Tolerance(params.rel_tol));
    }
    if x.len() != n {
        return Err(GmresError::Length { b: n, x: x.len() });
    }
    let bnorm = norm(b);
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(GmresReport {
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let m = params.restart.min(n.max(1));
    let mut iterations = 0;
    let mut ax = vec![0.0; n];
    loop {
        op(x, &mut ax);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(bi, ai)| bi - ai).collect();
        let beta = norm(&r);
        let rel = beta / bnorm;
        if rel <= params.rel_tol {
            return Ok(GmresReport {
                iterations,
                relative_residual: rel,
            });
        }
        if iterations >= params.max_iterations {
            return Err(GmresError::NotConverged {
                iterations,
                relative_residual: rel,
                rel_tol: params.rel_tol,
            });
        }
        let mut basis: Vec<Vec<f64>> = vec![r.iter().map(|v| v / beta).collect()];
        let mut h = vec![vec![0.0; m]; m + 1]; // h[i][j]
        let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
        let mut g = vec![0.0; m + 1];
        g[0] = beta;
        let mut k = 0;
        while k < m && iterations < params.max_iterations {
            let mut w = vec![0.0; n];
            op(&basis[k], &mut w);
            iterations += 1;
            for _pass in 0..2 {
                for (i, v) in basis.iter().enumerate() {
                    let hij = dot(&w, v);
                    h[i][k] += hij;
                    w.iter_mut().zip(v).for_each(|(wi, vi)| *wi -= hij * vi);
                }
            }
            let hn = norm(&w);
            h[k + 1][k] = hn;
            for i in 0..k {
                let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
                h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
                h[i][k] = t;
            }
            let d = h[k][k].hypot(h[k + 1][k]);
            if d == 0.0 {
                // The operator maps the Krylov space to zero: singular.
                break;
            }
            cs[k] = h[k][k] / d;
            sn[k] = h[k + 1][k] / d;
            h[k][k] = d;
            h[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            k += 1;
            let breakdown = hn <= 1e-14 * beta;
            if g[k].abs() / bnorm <= 0.5 * params.rel_tol || breakdown {
                break;
            }
            basis.push(w.iter().map(|v| v / hn).collect());
        }
        // Back substitution of the k x k triangular system.
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| h[i][j] * y[j]).sum();
            y[i] = (g[i] - s) / h[i][i];
        }
        for (j, yj) in y.iter().enumerate() {
            x.iter_mut()
                .zip(&basis[j])
                .for_each(|(xi, vi)| *xi += yj * vi);
        }
        if k == 0 {
            op(x, &mut ax);
            let rel = norm(
                &b.iter()
                    .zip(&ax)
                    .map(|(bi, ai)| bi - ai)
                    .collect::<Vec<_>>(),
            ) / bnorm;
            return Err(GmresError::NotConverged {
                iterations,
                relative_residual: rel,
                rel_tol: params.rel_tol,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    fn dense_op(a: &[Vec<f64>]) -> impl FnMut(&[f64], &mut [f64]) + '_ {
        move |x, y| {
            for (yi, row) in y.iter_mut().zip(a) {
                *yi = dot(row, x);
            }
        }
    }

    fn system(n: usize, diag: f64) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
        let mut s = 42;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| lcg(&mut s) / (n as f64).sqrt() + if i == j { diag } else { 0.0 })
                    .collect()
            })
            .collect();
        let xe: Vec<f64> = (0..n).map(|_| lcg(&mut s)).collect();
        let b: Vec<f64> = a.iter().map(|row| dot(row, &xe)).collect();
        (a, xe, b)
    }

    #[test]
    fn solves_a_nonsymmetric_system() {
        let (a, xe, b) = system(200, 2.0);
        let mut x = vec![0.0; 200];
        let rep = gmres(dense_op(&a), &b, &mut x, &GmresParams::default()).unwrap();
        let err = x
            .iter()
            .zip(&xe)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-10, "error {err}");
        assert!(rep.relative_residual <= 1e-12);
    }

    #[test]
    fn converges_with_restarts() {
        let (a, xe, b) = system(100, 1.5);
        let mut x = vec![0.0; 100];
        let p = GmresParams {
            restart: 5,
            ..Default::default()
        };
        let rep = gmres(dense_op(&a), &b, &mut x, &p).unwrap();
        assert!(rep.iterations > 5);
        let err = x
            .iter()
            .zip(&xe)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9);
    }

    #[test]
    fn identity_in_one_iteration() {
        let b = vec![1.0, 2.0, 3.0];
        let mut x = vec![0.0; 3];
        let rep = gmres(
            |x: &[f64], y: &mut [f64]| y.copy_from_slice(x),
            &b,
            &mut x,
            &GmresParams::default(),
        )
        .unwrap();
        assert_eq!(rep.iterations, 1);
        assert_eq!(x, b);
    }

    #[test]
    fn singular_system_reports_the_numbers() {
        // A = diag(1, 0): b = (1, 1) has no solution.
        let b = vec![1.0, 1.0];
        let mut x = vec![0.0; 2];
        let op = |x: &[f64], y: &mut [f64]| {
            y[0] = x[0];
            y[1] = 0.0;
        };
        let p = GmresParams {
            max_iterations: 20,
            ..Default::default()
        };
        match gmres(op, &b, &mut x, &p) {
            Err(GmresError::NotConverged {
                relative_residual, ..
            }) => {
                assert!((relative_residual - 0.5f64.sqrt()).abs() < 1e-12)
            }
            other => panic!("expected NotConverged, got {other:?}"),
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let b = vec![1.0];
        let mut x = vec![0.0];
        let id = |x: &[f64], y: &mut [f64]| y.copy_from_slice(x);
        let p = GmresParams {
            rel_tol: 2.0,
            ..Default::default()
        };
        assert_eq!(gmres(id, &b, &mut x, &p), Err(GmresError::Tolerance(2.0)));
    }
}
