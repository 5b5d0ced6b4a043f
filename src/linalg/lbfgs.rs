//! Limited-memory BFGS minimisation with an Armijo backtracking line search, for
//! objectives that may refuse a trial point (a degenerate surface) and whose stopping
//! measure is a metric of the gradient (`g^T M^-1 g`, the energy decrease per unit time of
//! the gradient flow in the metric `M`).
//!
//! One iteration: the direction `d = -H g` by the two-loop recursion over the last
//! `memory` pairs `(s, y) = (x_{k+1} - x_k, g_{k+1} - g_k)` (pairs with
//! `s.y <= 1e-12 |s| |y|` are not stored), the initial inverse Hessian the diagonal `hinv`
//! scaled by Shanno's factor `gamma = s.y / (y^T diag(hinv) y)` of the last pair; if `d` is
//! not a descent direction the history is dropped and `d = -diag(hinv) g`. The line search
//! starts at `t = 1` (after a reset: `t = min(1, 1e-2 / max|d_i|)`, at most `1e-2` per
//! coordinate) and halves `t` up to 60 times until `f(x + t d) <= f(x) + 1e-4 t g.d` at an
//! admissible point. The stopping measure is the objective's metric
//! ([`Objective::metric`]), computed every 10 iterations or whenever the lumped estimate
//! `sum_i g_i^2 hinv_i` is below the threshold; the threshold is
//! `max(tol, reduction * measure at the start)` (an inexact inner solve of an outer
//! iteration), and `converged` says whether `tol` itself was met.

/// What [`lbfgs`] minimises.
pub trait Objective {
    type Error;
    /// The value and gradient at `x`; `Ok(None)` when `x` is not admissible (the line
    /// search backs off).
    #[allow(clippy::type_complexity)]
    fn eval(&self, x: &[f64]) -> Result<Option<(f64, Vec<f64>)>, Self::Error>;
    /// The stopping measure `g^T M^-1 g` of the gradient `g` at `x`.
    fn metric(&self, x: &[f64], g: &[f64]) -> Result<f64, Self::Error>;
}

/// Parameters of [`lbfgs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LbfgsParams {
    /// Convergence threshold on the metric.
    pub tol: f64,
    /// Also stop when the metric has dropped by this factor from its starting value.
    pub reduction: f64,
    pub max_iterations: usize,
    /// Number of stored `(s, y)` pairs.
    pub memory: usize,
}

/// Outcome of [`lbfgs`].
#[derive(Clone, Debug, PartialEq)]
pub struct LbfgsReport {
    /// The value at the start and after every iteration.
    pub energies: Vec<f64>,
    /// The metric at the end.
    pub metric: f64,
    /// The metric is below `tol`.
    pub converged: bool,
    pub iterations: usize,
    pub evaluations: usize,
}

/// Why [`lbfgs`] could not run.
#[derive(Debug, thiserror::Error)]
pub enum LbfgsError<E> {
    #[error("the start point is not admissible")]
    StartNotAdmissible,
    #[error(transparent)]
    Objective(E),
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `fun` from `x` (overwritten with the last iterate), with the diagonal inverse
/// metric `hinv` (module documentation). Running out of iterations or of representable
/// decrease is not an error: the report says whether `tol` was met.
pub fn lbfgs<F: Objective>(
    fun: &F,
    x: &mut Vec<f64>,
    hinv: &[f64],
    params: &LbfgsParams,
) -> Result<LbfgsReport, LbfgsError<F::Error>> {
    let (tol, reduction) = (params.tol, params.reduction);
    let metric = |x: &[f64], g: &[f64]| fun.metric(x, g).map_err(LbfgsError::Objective);
    let (mut e, mut g) = fun
        .eval(x)
        .map_err(LbfgsError::Objective)?
        .ok_or(LbfgsError::StartNotAdmissible)?;
    let mut out = LbfgsReport {
        energies: vec![e],
        metric: f64::INFINITY,
        converged: false,
        iterations: 0,
        evaluations: 1,
    };
    let mut hist: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)> = Default::default();
    let mut since_check = usize::MAX;
    let mut tol_stage = tol;
    for it in 0..params.max_iterations {
        let lumped: f64 = g.iter().zip(hinv).map(|(g, h)| g * g * h).sum();
        since_check = since_check.saturating_add(1);
        if lumped < tol_stage || since_check >= 10 {
            since_check = 0;
            out.metric = metric(x, &g)?;
            if it == 0 {
                tol_stage = tol.max(reduction * out.metric);
            }
            if out.metric < tol_stage {
                out.converged = out.metric < tol;
                return Ok(out);
            }
        }
        // Two-loop recursion: d = -H g.
        let mut d: Vec<f64> = g.clone();
        let mut alphas = Vec::with_capacity(hist.len());
        for (s, y, rho) in hist.iter().rev() {
            let a = rho * dot(s, &d);
            d.iter_mut().zip(y).for_each(|(di, yi)| *di -= a * yi);
            alphas.push(a);
        }
        let gamma = hist.back().map_or(1.0, |(s, y, _)| {
            let hy: f64 = y.iter().zip(hinv).map(|(y, h)| y * y * h).sum();
            dot(s, y) / hy
        });
        d.iter_mut().zip(hinv).for_each(|(di, h)| *di *= gamma * h);
        for ((s, y, rho), a) in hist.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &d);
            d.iter_mut().zip(s).for_each(|(di, si)| *di += (a - b) * si);
        }
        d.iter_mut().for_each(|di| *di = -*di);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 {
            hist.clear();
            d = g.iter().zip(hinv).map(|(g, h)| -g * h).collect();
            slope = dot(&g, &d);
        }
        // First step (or after a reset): at most 1e-2 per coordinate.
        let mut t = if hist.is_empty() {
            let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            (1e-2 / dmax).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..60 {
            let xt: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x + t * d).collect();
            out.evaluations += 1;
            if let Some((et, gt)) = fun.eval(&xt).map_err(LbfgsError::Objective)? {
                if et <= e + 1e-4 * t * slope {
                    accepted = Some((xt, et, gt));
                    break;
                }
            }
            t *= 0.5;
        }
        let Some((xt, et, gt)) = accepted else {
            // No decrease representable: at round-off.
            out.metric = metric(x, &g)?;
            out.converged = out.metric < tol;
            return Ok(out);
        };
        let s: Vec<f64> = xt.iter().zip(x.iter()).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if hist.len() == params.memory {
                hist.pop_front();
            }
            hist.push_back((s, y, 1.0 / sy));
        }
        *x = xt;
        e = et;
        g = gt;
        out.energies.push(e);
        out.iterations = it + 1;
    }
    out.metric = metric(x, &g)?;
    out.converged = out.metric < tol;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f(x) = 1/2 sum_i c_i (x_i - a_i)^2` (metric `g^T g`), admissible inside `|x| < r`.
    struct Quadratic {
        c: Vec<f64>,
        a: Vec<f64>,
        r: f64,
    }

    impl Objective for Quadratic {
        type Error = ();
        fn eval(&self, x: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ()> {
            if dot(x, x).sqrt() >= self.r {
                return Ok(None);
            }
            let g: Vec<f64> = (0..x.len())
                .map(|i| self.c[i] * (x[i] - self.a[i]))
                .collect();
            let f = 0.5 * (0..x.len()).map(|i| g[i] * (x[i] - self.a[i])).sum::<f64>();
            Ok(Some((f, g)))
        }
        fn metric(&self, _x: &[f64], g: &[f64]) -> Result<f64, ()> {
            Ok(dot(g, g))
        }
    }

    struct Rosenbrock;

    impl Objective for Rosenbrock {
        type Error = ();
        fn eval(&self, x: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ()> {
            let (a, b) = (x[0], x[1]);
            let f = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
            let g = vec![
                -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                200.0 * (b - a * a),
            ];
            Ok(Some((f, g)))
        }
        fn metric(&self, _x: &[f64], g: &[f64]) -> Result<f64, ()> {
            Ok(dot(g, g))
        }
    }

    fn params(tol: f64) -> LbfgsParams {
        LbfgsParams {
            tol,
            reduction: 0.0,
            max_iterations: 500,
            memory: 8,
        }
    }

    /// A quadratic of condition 100 in 20 unknowns whose minimum lies near the edge of the
    /// admissible ball (radius 1.05 |a|): the minimiser reaches it to the tolerance
    /// (|g| < 1e-8), every value decreases, and trial points outside the ball are refused,
    /// not taken. With the exact diagonal as `hinv` it converges at once.
    #[test]
    fn minimises_an_ill_conditioned_quadratic_inside_an_admissible_ball() {
        let n = 20;
        let c: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(2.0 * i as f64 / (n - 1) as f64))
            .collect();
        let a: Vec<f64> = (0..n)
            .map(|i| 0.2 * ((i as f64) * 0.7).sin() + 0.05)
            .collect();
        let fun = Quadratic {
            c: c.clone(),
            a: a.clone(),
            r: 1.05 * dot(&a, &a).sqrt(),
        };
        let mut x = vec![0.0; n];
        let r = lbfgs(&fun, &mut x, &vec![1.0; n], &params(1e-16)).unwrap();
        assert!(r.converged, "{r:?}");
        let err = x
            .iter()
            .zip(&a)
            .map(|(x, a)| (x - a).abs())
            .fold(0.0, f64::max);
        assert!(
            err < 1e-8,
            "max |x - a| = {err:e} after {} iterations",
            r.iterations
        );
        assert!(r.iterations < 200, "{} iterations", r.iterations);
        assert!(r.energies.windows(2).all(|w| w[1] <= w[0]));
        assert!(dot(&x, &x).sqrt() < fun.r);
        eprintln!(
            "condition 100, n = 20: {} iterations, {} evaluations",
            r.iterations, r.evaluations
        );
        let exact: Vec<f64> = c.iter().map(|c| 1.0 / c).collect();
        let mut x = vec![0.0; n];
        let r = lbfgs(&fun, &mut x, &exact, &params(1e-16)).unwrap();
        assert!(r.converged && r.iterations <= 3, "{r:?}");
    }

    /// Rosenbrock's valley from (-1.2, 1): the minimum (1, 1).
    #[test]
    fn finds_the_minimum_of_rosenbrock() {
        let mut x = vec![-1.2, 1.0];
        let r = lbfgs(&Rosenbrock, &mut x, &[1.0, 1.0], &params(1e-18)).unwrap();
        assert!(r.converged, "{r:?}");
        assert!(
            (x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8,
            "{x:?}"
        );
    }

    /// The relative stop (`reduction`) ends an inexact solve early without claiming
    /// convergence; an inadmissible start is an error.
    #[test]
    fn stops_on_the_reduction_and_rejects_an_inadmissible_start() {
        let mut x = vec![-1.2, 1.0];
        let p = LbfgsParams {
            reduction: 1e-2,
            ..params(1e-18)
        };
        let r = lbfgs(&Rosenbrock, &mut x, &[1.0, 1.0], &p).unwrap();
        assert!(!r.converged && r.iterations > 0, "{r:?}");
        let g = Rosenbrock.eval(&x).unwrap().unwrap().1;
        let g0 = Rosenbrock.eval(&[-1.2, 1.0]).unwrap().unwrap().1;
        assert!(dot(&g, &g) < 1e-2 * dot(&g0, &g0));
        let fun = Quadratic {
            c: vec![1.0],
            a: vec![0.0],
            r: 1.0,
        };
        let mut far = vec![2.0];
        assert!(matches!(
            lbfgs(&fun, &mut far, &[1.0], &params(1e-12)),
            Err(LbfgsError::StartNotAdmissible)
        ));
    }
}
