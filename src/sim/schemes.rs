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
    Implicit(Ros2<J>),
}

impl<J: Jacobian> Stepper<J> {
    /// The power `q` in `err ~ h^q` of the local error estimate (`p + 1` for an estimate of
    /// order `p`): the controller exponent is `1/q`.
    pub(super) fn error_power(&self) -> f64 {
        match self {
            Stepper::Explicit => 3.0,
            Stepper::Implicit(_) => 2.0,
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
/// reused. `W(h0) = I - gamma h J'` with `J' = (h0/h) J`, and the scheme is of order 2 for
/// any `J'`, so the reuse keeps the order; it catches the steps that are nominally equal
/// but differ in the last bits (a step that lands on an output time is `t_out - t`).
/// Since `PHYSICS_VERSION` 3 (before: bit-for-bit equal `h` only).
const W_REUSE_REL: f64 = 1e-9;

/// ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999), a Rosenbrock-W method:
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
/// `J` is [`System::linearize`], refreshed every `every` accepted steps and after a rejected
/// step taken with an older `J`; `W` is factorised for an attempted step size and kept
/// while `J` is unchanged and `h` within a relative [`W_REUSE_REL`] of the size it was
/// factorised for (a run at its step cap factorises once per `J`). The
/// evaluation at an accepted `y_{n+1}` keeps what the linearisation can reuse when `J` is
/// due at the next step (for the membrane model its Stokes operator,
/// [`crate::model::Model::linearize_with`]); every evaluation of the step is given `J` as a
/// preconditioner (for the membrane model, of the tension solve,
/// [`crate::model::EvaluationHints`]).
pub(super) struct Ros2<J: Jacobian> {
    every: usize,
    lin: Option<J>,
    /// Accepted steps since `lin` was computed.
    age: usize,
    /// `W = I - gamma h J` of `lin`, factorised for the step size `h` it holds.
    factor: Option<(f64, J::Factor)>,
}

impl<J: Jacobian> Ros2<J> {
    pub(super) fn new(every: usize) -> Self {
        Self {
            every,
            lin: None,
            age: 0,
            factor: None,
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
        let lin = self.lin.as_ref().expect("set above");
        if !matches!(&self.factor, Some((h0, _)) if (h - *h0).abs() <= W_REUSE_REL * *h0) {
            self.factor = Some((h, lin.factor(GAMMA * h)));
            stats.factorizations += 1;
        }
        let w = &self.factor.as_ref().expect("set above").1;
        let k1 = w.solve(ev.rate());
        let y2 = axpy(y, &[(h, &k1)]);
        if let Some(index) = non_finite(&y2) {
            return Ok(Attempt::NonFinite { index });
        }
        let Some(e2) = evaluate(system, &y2, (t + h, step), (Some(lin), false), stats)? else {
            return Ok(Attempt::Degenerate);
        };
        let rhs = axpy(e2.rate(), &[(-2.0, &k1)]);
        let k2 = w.solve(&rhs);
        let mut y_new = axpy(y, &[(1.5 * h, &k1), (0.5 * h, &k2)]);
        if let Some(index) = non_finite(&y_new) {
            return Ok(Attempt::NonFinite { index });
        }
        let err = k1
            .iter()
            .zip(&k2)
            .map(|(a, b)| (0.5 * h * (a + b)).abs())
            .fold(0.0, f64::max);
        let ratio = err / tolerance;
        if ratio.is_nan() || ratio > 1.0 {
            // Rejected: the evaluation at the proposal is not needed.
            return Ok(Attempt::Rejected { ratio });
        }
        // Accepted: projected before its evaluation, which is then the next step's `F(y_n)`.
        if let Some(target) = volume_target {
            let applied = super::project_volume(system, &mut y_new, target).map_err(|source| {
                SimError::Model {
                    time: t + h,
                    step,
                    source,
                }
            })?;
            if let Some(dv) = applied {
                stats.volume_projected += dv / target;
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
