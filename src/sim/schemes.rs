//! One attempted step of each scheme (the step-size control is in [`super::integrate`]).

use super::system::{Jacobian, Rate, Solve, System};
use super::{SimError, StepStats};
use crate::model::ModelError;

/// Where and how large the attempted step is.
#[derive(Clone, Copy)]
pub(super) struct StepContext {
    /// Step size.
    pub h: f64,
    /// Absolute error tolerance.
    pub tolerance: f64,
    /// Time at the start of the step.
    pub t: f64,
    /// Number of the step (for error reports).
    pub step: usize,
    /// The volume an accepted step is projected onto (`None`: no projection).
    pub volume_target: Option<f64>,
    /// The area it is projected onto with the volume (`None`: the volume alone).
    pub area_target: Option<f64>,
}

/// What an attempted step produced (`E`: the system's evaluation).
pub(super) enum Attempt<E> {
    /// A stage geometry was degenerate: retry with a smaller step.
    Degenerate,
    /// A proposed state value is not finite (flat index).
    NonFinite { index: usize },
    /// Rejected before the evaluation at the proposal, with the error ratio.
    Rejected { ratio: f64 },
    /// The proposal, its evaluation, and the error ratio `err / tolerance`.
    Done {
        y: Vec<f64>,
        evaluation: Box<E>,
        ratio: f64,
    },
}

/// The scheme with its state between steps (`J`: the system's linearisation).
pub(super) enum Stepper<J: Jacobian> {
    Explicit,
    Implicit(Rosenbrock<J>),
}

impl<J: Jacobian> Stepper<J> {
    /// The stepper of `scheme`, with `J` refreshed every `jacobian_every` accepted steps.
    pub(super) fn new(scheme: super::Scheme, jacobian_every: usize) -> Self {
        use super::Scheme as S;
        match scheme {
            S::Explicit => Stepper::Explicit,
            S::LinearlyImplicit => Stepper::Implicit(Rosenbrock::ros2(jacobian_every)),
            S::Ros34pw2 => Stepper::Implicit(Rosenbrock::tableau(&ROS34PW2, jacobian_every)),
        }
    }

    /// The power `q` in `err ~ h^q` of the local error estimate (`p + 1` for an estimate of
    /// order `p`): the controller exponent is `1/q`.
    pub(super) fn error_power(&self) -> f64 {
        match self {
            Stepper::Explicit => 3.0,
            Stepper::Implicit(r) => r.error_power(),
        }
    }
}

/// `base + sum c k`.
fn axpy(base: &[f64], terms: &[(f64, &[f64])]) -> Vec<f64> {
    let mut out = base.to_vec();
    for (c, k) in terms {
        for (o, v) in out.iter_mut().zip(k.iter()) {
            *o += c * v;
        }
    }
    out
}

/// Whether a model failure is a degenerate trial geometry (retry with a smaller step)
/// rather than a defect of the model.
fn is_geometric(e: &ModelError) -> bool {
    use crate::membrane::MembraneError as M;
    matches!(
        e,
        ModelError::Membrane(M::DegenerateSurface { .. })
            | ModelError::Membrane(M::NonFiniteDensity { .. })
            | ModelError::Stokes(crate::stokes::StokesError::NonFinite { .. })
    )
}

/// Evaluates the rate at the flat state `y` (with the hints `near` and `keep`,
/// [`System::evaluate`]): `Ok(None)` for a degenerate geometry.
fn evaluate<S: System>(
    system: &S,
    y: &[f64],
    (time, step): (f64, usize),
    (near, keep): (Option<&S::Jacobian>, bool),
    stats: &mut StepStats,
) -> Result<Option<S::Evaluation>, SimError> {
    stats.evaluations += 1;
    let wrap = |source: ModelError| SimError::Model { time, step, source };
    let s = system.unflatten(y).map_err(wrap)?;
    match system.evaluate(&s, near, keep) {
        Ok(e) => Ok(Some(e)),
        Err(e) if is_geometric(&e) => Ok(None),
        Err(e) => Err(wrap(e)),
    }
}

fn non_finite(y: &[f64]) -> Option<usize> {
    y.iter().position(|v| !v.is_finite())
}

/// Bogacki-Shampine 3(2) (module documentation of [`super`]); `ev` is `F(y)` (FSAL).
pub(super) fn bs32_attempt<S: System>(
    system: &S,
    y: &[f64],
    ev: &S::Evaluation,
    ctx: StepContext,
    stats: &mut StepStats,
) -> Result<Attempt<S::Evaluation>, SimError> {
    let StepContext {
        h,
        tolerance,
        t,
        step,
        ..
    } = ctx;
    let k1 = ev.rate();
    let plain = (None, false);
    let Some(e2) = evaluate(
        system,
        &axpy(y, &[(0.5 * h, k1)]),
        (t + 0.5 * h, step),
        plain,
        stats,
    )?
    else {
        return Ok(Attempt::Degenerate);
    };
    let k2 = e2.rate();
    let Some(e3) = evaluate(
        system,
        &axpy(y, &[(0.75 * h, k2)]),
        (t + 0.75 * h, step),
        plain,
        stats,
    )?
    else {
        return Ok(Attempt::Degenerate);
    };
    let k3 = e3.rate();
    let y_new = axpy(
        y,
        &[
            (2.0 / 9.0 * h, k1),
            (1.0 / 3.0 * h, k2),
            (4.0 / 9.0 * h, k3),
        ],
    );
    if let Some(index) = non_finite(&y_new) {
        return Ok(Attempt::NonFinite { index });
    }
    let Some(e4) = evaluate(system, &y_new, (t + h, step), plain, stats)? else {
        return Ok(Attempt::Degenerate);
    };
    let k4 = e4.rate();
    let mut err = 0.0f64;
    for i in 0..y.len() {
        let e =
            h * (-5.0 / 72.0 * k1[i] + 1.0 / 12.0 * k2[i] + 1.0 / 9.0 * k3[i] - 1.0 / 8.0 * k4[i]);
        err = err.max(e.abs());
    }
    Ok(Attempt::Done {
        y: y_new,
        evaluation: Box::new(e4),
        ratio: err / tolerance,
    })
}

/// `gamma = 1 + 1/sqrt(2)`: ROS2 is L-stable with this value.
const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// The relative change of `h` within which the factorised `W` of the previous attempt is
/// reused. `W(h0) = I - gamma h J'` with `J' = (h0/h) J`, and a W-method keeps its order
/// for any `J'`, so the reuse keeps the order; it catches the steps that are nominally
/// equal but differ in the last bits (a step that lands on an output time is `t_out - t`).
/// Since `PHYSICS_VERSION` 3 (before: bit-for-bit equal `h` only).
const W_REUSE_REL: f64 = 1e-9;

/// A Rosenbrock-W method of at most four stages in its published form (Hairer & Wanner,
/// *Solving ODEs II*, IV.7, (7.1), autonomous):
///
/// ```text
/// (I - gamma h J) k_i = h F(y_n + sum_{j<i} alpha_ij k_j) + h J sum_{j<i} gamma_ij k_j
/// y_{n+1} = y_n + sum b_i k_i,   y^_{n+1} = y_n + sum b^_i k_i   (embedded)
/// ```
///
/// `gamma` holds `gamma_ij` with the diagonal `gamma_ii = gamma`. A W-method keeps its
/// order for any `J` (the order conditions treat `J` and `F'` as separate differentials;
/// `src/sim/tests.rs` checks them on the coefficients).
pub(super) struct Tableau {
    pub alpha: [[f64; 4]; 4],
    pub gamma: [[f64; 4]; 4],
    pub b: [f64; 4],
    pub b_hat: [f64; 4],
}

/// ROS34PW2 (Rang & Angermann, BIT 45, 2005, table "ROS34PW2"): four stages, order 3 for
/// any `J` (a W-method), embedded order 2, L-stable and stiffly accurate (`b_i = alpha_4i +
/// gamma_4i`), `gamma = 0.4358665215084590` (the L-stable root of the SDIRK3 polynomial).
pub(super) const ROS34PW2: Tableau = {
    const G: f64 = 4.358_665_215_084_590e-1;
    Tableau {
        alpha: [
            [0.0; 4],
            [8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
            [
                8.445_706_001_536_942_3e-1,
                -1.129_906_423_648_418_5e-1,
                0.0,
                0.0,
            ],
            [0.0, 0.0, 1.0, 0.0],
        ],
        gamma: [
            [G, 0.0, 0.0, 0.0],
            [-8.717_330_430_169_180_1e-1, G, 0.0, 0.0],
            [
                -9.033_805_701_304_408_2e-1,
                5.418_067_238_809_532_6e-2,
                G,
                0.0,
            ],
            [
                2.421_238_070_609_534_6e-1,
                -1.223_250_583_904_514_7,
                5.452_602_553_351_021_4e-1,
                G,
            ],
        ],
        b: [
            2.421_238_070_609_534_6e-1,
            -1.223_250_583_904_514_7,
            1.545_260_255_335_102_0,
            G,
        ],
        b_hat: [
            3.781_090_314_581_936_9e-1,
            -9.604_229_221_242_317_8e-2,
            0.5,
            2.179_332_607_542_295_0e-1,
        ],
    }
};

/// A [`Tableau`] in the transformed variables `u_i = sum_{j<=i} gamma_ij k_j` (Hairer &
/// Wanner IV.7, (7.4)), which need `W` and `F` only, never a product with `J`:
///
/// ```text
/// W u_i = gamma h F(y_n + sum_{j<i} a_ij u_j) + gamma sum_{j<i} c_ij u_j,   W = I - gamma h J
/// y_{n+1} = y_n + sum m_i u_i,   error = sum (m_i - m^_i) u_i
/// ```
///
/// with `(a_ij) = (alpha_ij) G^-1`, `(c_ij) = diag(1/gamma) - G^-1` (below the diagonal),
/// `m = b G^-1`, `m^ = b^ G^-1` and `G = (gamma_ij)`.
struct Transformed {
    gamma: f64,
    a: [[f64; 4]; 4],
    c: [[f64; 4]; 4],
    m: [f64; 4],
    m_err: [f64; 4],
}

impl Transformed {
    fn of(t: &Tableau) -> Self {
        let g = t.gamma[0][0];
        // `G^-1` of the lower-triangular `G`, column by column by forward substitution.
        let mut inv = [[0.0f64; 4]; 4];
        for col in 0..4 {
            for i in col..4 {
                let mut r = if i == col { 1.0 } else { 0.0 };
                for k in col..i {
                    r -= t.gamma[i][k] * inv[k][col];
                }
                inv[i][col] = r / t.gamma[i][i];
            }
        }
        let row_times_inv = |v: &[f64; 4]| -> [f64; 4] {
            std::array::from_fn(|j| (0..4).map(|k| v[k] * inv[k][j]).sum())
        };
        let a = std::array::from_fn(|i| row_times_inv(&t.alpha[i]));
        let c =
            std::array::from_fn(|i| std::array::from_fn(|j| if j < i { -inv[i][j] } else { 0.0 }));
        let m = row_times_inv(&t.b);
        let m_hat = row_times_inv(&t.b_hat);
        Self {
            gamma: g,
            a,
            c,
            m,
            m_err: std::array::from_fn(|i| m[i] - m_hat[i]),
        }
    }
}

/// Which Rosenbrock-W method a [`Rosenbrock`] stepper runs.
enum Method {
    /// ROS2, with its own arithmetic (the runs of the cache were made with it).
    Ros2,
    /// A tableau in the transformed variables.
    Tableau(Box<Transformed>),
}

/// The linearly implicit schemes, Rosenbrock-W methods with the same handling of `J`
/// and `W`. ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999):
///
/// ```text
/// W = I - gamma h J
/// W k1 = F(y_n)
/// W k2 = F(y_n + h k1) - 2 k1
/// y_{n+1} = y_n + (3/2) h k1 + (1/2) h k2                      (order 2 for ANY J)
/// e = y_{n+1} - (y_n + h k1) = (h/2)(k1 + k2)                  (order-1 estimate)
/// ```
///
/// Order 2 for any `J` (expand `k1 = F + gamma h J F`, `k2 = -F + h F'F - 3 gamma h J F`:
/// the `J` terms cancel in `y_{n+1} = y_n + h F + h^2/2 F'F + O(h^3)`). With the exact
/// Jacobian the stability function is L-stable, so a step is bound by accuracy only.
/// ROS34PW2 ([`ROS34PW2`]): four stages (three new evaluations and the one at `y_{n+1}`,
/// against one for ROS2), order 3 for any `J`, an order-2 estimate, so that at a given
/// tolerance its steps grow as `tol^(1/3)` instead of `tol^(1/2)`.
///
/// `J` is [`System::linearize`], refreshed every `every` accepted steps and after a rejected
/// step taken with an older `J`; `W` is factorised for an attempted step size and kept
/// while `J` is unchanged and `h` within a relative [`W_REUSE_REL`] of the size it was
/// factorised for (a run at its step cap factorises once per `J`). The
/// evaluation at an accepted `y_{n+1}` keeps what the linearisation can reuse when `J` is
/// due at the next step (for the membrane model its Stokes operator,
/// [`crate::model::Model::linearize_with`]); every evaluation of the step is given `J` as a
/// preconditioner (for the membrane model, of the tension solve,
/// [`crate::model::EvaluationHints`]).
pub(super) struct Rosenbrock<J: Jacobian> {
    method: Method,
    every: usize,
    lin: Option<J>,
    /// Accepted steps since `lin` was computed.
    age: usize,
    /// `W = I - gamma h J` of `lin`, factorised for the step size `h` it holds.
    factor: Option<(f64, J::Factor)>,
}

impl<J: Jacobian> Rosenbrock<J> {
    /// ROS2 with `J` refreshed every `every` accepted steps.
    pub(super) fn ros2(every: usize) -> Self {
        Self::with(Method::Ros2, every)
    }

    /// The method of `tableau` with `J` refreshed every `every` accepted steps.
    pub(super) fn tableau(tableau: &Tableau, every: usize) -> Self {
        Self::with(Method::Tableau(Box::new(Transformed::of(tableau))), every)
    }

    fn with(method: Method, every: usize) -> Self {
        Self {
            method,
            every,
            lin: None,
            age: 0,
            factor: None,
        }
    }

    /// The power `q` in `err ~ h^q` of the local error estimate.
    pub(super) fn error_power(&self) -> f64 {
        match self.method {
            Method::Ros2 => 2.0,
            Method::Tableau(_) => 3.0,
        }
    }

    fn gamma(&self) -> f64 {
        match &self.method {
            Method::Ros2 => GAMMA,
            Method::Tableau(t) => t.gamma,
        }
    }

    pub(super) fn accepted(&mut self) {
        self.age += 1;
    }

    pub(super) fn rejected(&mut self) {
        if self.age > 0 {
            self.lin = None;
            self.factor = None;
        }
    }

    pub(super) fn attempt<S: System<Jacobian = J>>(
        &mut self,
        system: &S,
        (y, state, ev): (&[f64], &S::State, &mut S::Evaluation),
        ctx: StepContext,
        stats: &mut StepStats,
    ) -> Result<Attempt<S::Evaluation>, SimError> {
        let StepContext {
            h,
            tolerance,
            t,
            step,
            volume_target,
            area_target,
        } = ctx;
        if self.lin.is_none() || self.age >= self.every {
            let lin = system
                .linearize(state, ev)
                .map_err(|source| SimError::Model {
                    time: t,
                    step,
                    source,
                })?;
            stats.jacobians += 1;
            self.lin = Some(lin);
            self.factor = None;
            self.age = 0;
        } else {
            ev.release();
        }
        let gamma = self.gamma();
        let lin = self.lin.as_ref().expect("set above");
        if !matches!(&self.factor, Some((h0, _)) if (h - *h0).abs() <= W_REUSE_REL * *h0) {
            self.factor = Some((h, lin.factor(gamma * h)));
            stats.factorizations += 1;
        }
        let w = &self.factor.as_ref().expect("set above").1;
        let proposal = match &self.method {
            Method::Ros2 => ros2_stages(system, (y, ev), (lin, w), ctx, stats)?,
            Method::Tableau(tab) => tableau_stages(system, (y, ev), (lin, w), tab, ctx, stats)?,
        };
        let (mut y_new, err) = match proposal {
            Ok(p) => p,
            Err(attempt) => return Ok(attempt),
        };
        let ratio = err / tolerance;
        if ratio.is_nan() || ratio > 1.0 {
            // Rejected: the evaluation at the proposal is not needed.
            return Ok(Attempt::Rejected { ratio });
        }
        // Accepted: projected before its evaluation, which is then the next step's `F(y_n)`.
        if let Some(target) = volume_target {
            let applied = super::project_invariants(system, &mut y_new, target, area_target)
                .map_err(|source| SimError::Model {
                    time: t + h,
                    step,
                    source,
                })?;
            if let Some(d) = applied {
                stats.volume_projected += d.volume / target;
                if let Some(a0) = area_target {
                    stats.area_projected += d.area / a0;
                }
            }
        }
        // This step ages `J` by one: keep the operator if `J` is due next.
        let keep = self.age + 1 >= self.every;
        let Some(e_new) = evaluate(system, &y_new, (t + h, step), (Some(lin), keep), stats)? else {
            return Ok(Attempt::Degenerate);
        };
        Ok(Attempt::Done {
            y: y_new,
            evaluation: Box::new(e_new),
            ratio,
        })
    }
}

/// The stages of an attempt: the proposal `y_{n+1}` with its error estimate (max norm),
/// or the attempt that ends it early (a degenerate or non-finite stage).
type Stages<E> = Result<(Vec<f64>, f64), Attempt<E>>;

/// ROS2's two stages ([`Rosenbrock`]).
fn ros2_stages<S: System>(
    system: &S,
    (y, ev): (&[f64], &S::Evaluation),
    (lin, w): (&S::Jacobian, &<S::Jacobian as Jacobian>::Factor),
    ctx: StepContext,
    stats: &mut StepStats,
) -> Result<Stages<S::Evaluation>, SimError> {
    let StepContext { h, t, step, .. } = ctx;
    let k1 = w.solve(ev.rate());
    let y2 = axpy(y, &[(h, &k1)]);
    if let Some(index) = non_finite(&y2) {
        return Ok(Err(Attempt::NonFinite { index }));
    }
    let Some(e2) = evaluate(system, &y2, (t + h, step), (Some(lin), false), stats)? else {
        return Ok(Err(Attempt::Degenerate));
    };
    let rhs = axpy(e2.rate(), &[(-2.0, &k1)]);
    let k2 = w.solve(&rhs);
    let y_new = axpy(y, &[(1.5 * h, &k1), (0.5 * h, &k2)]);
    if let Some(index) = non_finite(&y_new) {
        return Ok(Err(Attempt::NonFinite { index }));
    }
    let err = k1
        .iter()
        .zip(&k2)
        .map(|(a, b)| (0.5 * h * (a + b)).abs())
        .fold(0.0, f64::max);
    Ok(Ok((y_new, err)))
}

/// The stages of a tableau in the transformed variables ([`Transformed`]); the first
/// stage's `F(y_n)` is the evaluation the step starts from.
fn tableau_stages<S: System>(
    system: &S,
    (y, ev): (&[f64], &S::Evaluation),
    (lin, w): (&S::Jacobian, &<S::Jacobian as Jacobian>::Factor),
    tab: &Transformed,
    ctx: StepContext,
    stats: &mut StepStats,
) -> Result<Stages<S::Evaluation>, SimError> {
    let StepContext { h, t, step, .. } = ctx;
    let g = tab.gamma;
    let mut u: Vec<Vec<f64>> = Vec::with_capacity(4);
    for i in 0..4 {
        let rhs = if i == 0 {
            ev.rate().iter().map(|f| g * h * f).collect::<Vec<f64>>()
        } else {
            let shifts: Vec<(f64, &[f64])> =
                (0..i).map(|j| (tab.a[i][j], u[j].as_slice())).collect();
            let yi = axpy(y, &shifts);
            if let Some(index) = non_finite(&yi) {
                return Ok(Err(Attempt::NonFinite { index }));
            }
            let Some(ei) = evaluate(system, &yi, (t + h, step), (Some(lin), false), stats)? else {
                return Ok(Err(Attempt::Degenerate));
            };
            let coupling: Vec<(f64, &[f64])> =
                (0..i).map(|j| (g * tab.c[i][j], u[j].as_slice())).collect();
            let scaled: Vec<f64> = ei.rate().iter().map(|f| g * h * f).collect();
            axpy(&scaled, &coupling)
        };
        u.push(w.solve(&rhs));
    }
    let terms: Vec<(f64, &[f64])> = (0..4).map(|i| (tab.m[i], u[i].as_slice())).collect();
    let y_new = axpy(y, &terms);
    if let Some(index) = non_finite(&y_new) {
        return Ok(Err(Attempt::NonFinite { index }));
    }
    let err = (0..y.len())
        .map(|k| (0..4).map(|i| tab.m_err[i] * u[i][k]).sum::<f64>().abs())
        .fold(0.0, f64::max);
    Ok(Ok((y_new, err)))
}
