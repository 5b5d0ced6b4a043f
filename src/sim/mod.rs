//! Time integration of `dy/dt = F(y)`, `y = [X | R]` ([`crate::model::State::flatten`]),
//! with step-size control, by one of two schemes ([`Scheme`]).
//!
//! # Explicit: Bogacki-Shampine 3(2)
//!
//! ```text
//! k1 = F(y_n)                    (= k4 of the previous accepted step: FSAL)
//! k2 = F(y_n + h/2 k1)
//! k3 = F(y_n + 3h/4 k2)
//! y_{n+1} = y_n + h (2/9 k1 + 1/3 k2 + 4/9 k3)          (order 3, propagated)
//! k4 = F(y_{n+1})
//! e = h (-5/72 k1 + 1/12 k2 + 1/9 k3 - 1/8 k4)          (y3 - y2, order-2 error estimate)
//! ```
//!
//! Three evaluations per step. Stable only for `h <~ eta l^3 / k_b` (bending) and
//! `h <~ eta l / (C G_s)` (elasticity): in slow flows the step is bound by the membrane
//! stiffness, not by the flow (2e-3 to 8e-3 t* for the Table 1 capsule at N = 2).
//!
//! # Linearly implicit: ROS2 (Rosenbrock-W)
//!
//! `W = I - gamma h J`, `W k1 = F(y_n)`, `W k2 = F(y_n + h k1) - 2 k1`,
//! `y_{n+1} = y_n + h (3/2 k1 + 1/2 k2)`, `e = h/2 (k1 + k2)`, `gamma = 1 + 1/sqrt 2`
//! ([`schemes`] has the derivation). `J` is the membrane linearisation
//! [`Model::linearize`] (`G M^-1 dF/dX`), refreshed every `jacobian_every` accepted steps;
//! the order is 2 for any `J`, and with the stiffness in `J` the step is bound by
//! accuracy only. Two evaluations and one dense LU of `W` per step.
//!
//! # Linearly implicit: ROS34PW2 (Rosenbrock-W, order 3)
//!
//! Four stages with the same `W` (Rang & Angermann 2005, [`schemes::ROS34PW2`]): order 3
//! for any `J`, an order-2 estimate (the controller exponent 1/3), four evaluations and one
//! LU of `W` per step. `J` and `W` are handled as for ROS2. Measured (docs/design.md, "A
//! third-order Rosenbrock-W scheme"): 5-7x more accurate than ROS2 at the same tolerance;
//! with a `J` kept over several steps its estimate rejects many attempts, with `J` every
//! step few.
//!
//! # Step control (both)
//!
//! Error norm `err = max_i |e_i| / tolerance` (absolute, in units of `R`, over all position
//! and reference-map coordinates). Accepted if `err <= 1`; next step
//! `h <- h min(4, max(0.2, 0.9 err^(-1/(p+1))))` with `p` the order of the estimate (2 for
//! BS3(2), 1 for ROS2), then capped by `max_step`, by the CFL-like
//! displacement cap `h <= cfl * l_min / max_i |dX_i/dt|` (`l_min` the shortest control-mesh
//! edge: no control point moves more than a fraction `cfl` of it per step), and clipped to
//! land exactly on output times.
//!
//! # Volume projection (`volume_projection`, linearly implicit scheme)
//!
//! The enclosed volume is an invariant of the exact flow (the velocity of an incompressible
//! interior has no flux), but not of a time scheme: the local errors of the steps move it,
//! and since nothing restores it these add up (shape errors are damped by the membrane's
//! elasticity, a volume error is not). Projected, each accepted `y_{n+1}` is moved by
//! `mu dV/dy` onto `V = V0` before its evaluation (the standard projection of Hairer,
//! Lubich & Wanner, *Geometric Numerical Integration*, IV.4: the smallest change of `y`
//! that restores the invariant; it keeps the order of the scheme). The flux of the computed
//! velocities, the boundary-integral solution's own error, is then measured on its own:
//! `volume_flux = int (1/V0) (dV/dy . F) dt` (trapezoidal over the steps), and the volume
//! limit applies to it; `volume_projected` sums the corrections (`StepStats`). Measured at
//! N = 3 (docs/design.md, "Where an N = 3 run's volume goes"): the transition capsule at
//! tolerance 1e-3 loses 1.2 % of its volume per flip to the time scheme (its velocities'
//! own flux is 5e-6 per t*), and stops on the 5 % limit at t* = 346.
//!
//! With `area_projection` (an incompressible bilayer, whose area is an invariant too) the
//! step is moved onto both, `y <- y + mu_V dV/dy + mu_A dA/dy` with `(mu_V, mu_A)` by
//! simplified Newton on the two constraints (the smallest change of `y` that restores
//! both). Along `dV/dy` alone the area would move: the level-2 transition vesicle, whose
//! velocities lose 2.2e-4 of the volume per t*, gained 8e-3 of its area in 100 t* that
//! way (docs/design.md, "The vesicle in the tumbling and transition studies").
//!
//! # Failure
//!
//! A run stops with [`SimError::Diverged`] naming time, step and quantity when a velocity
//! or position is not finite, when `|V/V0 - 1|` (projected: `|volume_flux|`) or `|A/A0 - 1|`
//! exceeds its limit, or with
//! [`SimError::StepTooSmall`] when the controller asks for a step below `min_step`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

mod schemes;
mod system;
#[cfg(test)]
mod tests;

use crate::model::{Evaluation, ModelError, State};
use schemes::{Attempt, StepContext, Stepper};
pub use system::{Jacobian, Rate, Solve, System};

/// The time scheme (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Bogacki-Shampine 3(2), explicit: cheap steps, bound by the membrane stiffness.
    Explicit,
    /// ROS2, a linearly implicit Rosenbrock-W method of order 2 with an embedded order-1
    /// estimate: steps bound by accuracy, not by the membrane stiffness.
    LinearlyImplicit,
    /// ROS34PW2 (Rang & Angermann 2005), a linearly implicit Rosenbrock-W method of order 3
    /// with an embedded order-2 estimate: four evaluations per step against two, one `W`
    /// as ROS2, longer steps at a given tolerance.
    Ros34pw2,
}

impl Scheme {
    /// Whether the scheme is linearly implicit (a Rosenbrock-W method with `J` and `W`).
    pub fn is_linearly_implicit(self) -> bool {
        matches!(self, Scheme::LinearlyImplicit | Scheme::Ros34pw2)
    }

    /// The scheme's name in a scene (`time.scheme`).
    pub fn key(self) -> &'static str {
        match self {
            Scheme::Explicit => "explicit",
            Scheme::LinearlyImplicit => "linearly-implicit",
            Scheme::Ros34pw2 => "ros34pw2",
        }
    }
}

/// Step-control parameters (dimensionless time `t*`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepParams {
    /// First trial step. Default 1e-3.
    pub initial_step: f64,
    /// Largest step. Default 0.1.
    pub max_step: f64,
    /// Smallest step before giving up. Default 1e-9.
    pub min_step: f64,
    /// Absolute local error tolerance on coordinates (in `R`). Default 1e-4.
    pub tolerance: f64,
    /// Largest displacement per step as a fraction of the shortest control edge. Default 0.25.
    pub cfl: f64,
    /// Largest `|V/V0 - 1|` before the run is declared diverged. Default 0.05.
    pub max_volume_drift: f64,
    /// Largest `|A/A0 - 1|` before the run is declared diverged. Default 0.2; `+inf`
    /// switches the check off (for area-compliant membranes, whose area change is physical).
    pub max_area_drift: f64,
    /// Largest number of steps (accepted + rejected). Default 1_000_000.
    pub max_steps: usize,
    /// The scheme. Default explicit.
    pub scheme: Scheme,
    /// Linearly implicit scheme: accepted steps between Jacobian updates (also updated
    /// after a rejection with an older Jacobian). Default 4.
    pub jacobian_every: usize,
    /// Project every accepted step back onto the initial volume ("Volume projection" in
    /// the module documentation; linearly implicit scheme only). Default false, and then
    /// absent from the serialised parameters, so that a cache key made before it existed
    /// is unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub volume_projection: bool,
    /// With the volume, project onto the initial area too ("Volume projection" in the
    /// module documentation): for a system whose area is an invariant (an incompressible
    /// bilayer), where a projection along `dV/dy` alone would move the area. Needs
    /// `volume_projection`. Default false, and then absent from the serialised parameters.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub area_projection: bool,
}

impl Default for StepParams {
    fn default() -> Self {
        Self {
            initial_step: 1e-3,
            max_step: 0.1,
            min_step: 1e-9,
            tolerance: 1e-4,
            cfl: 0.25,
            max_volume_drift: 0.05,
            max_area_drift: 0.2,
            max_steps: 1_000_000,
            scheme: Scheme::Explicit,
            jacobian_every: 4,
            volume_projection: false,
            area_projection: false,
        }
    }
}

impl StepParams {
    /// Range checks, naming the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let check = |name: &'static str, v: f64, ok: bool, allowed: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(SimError::InvalidParameter {
                    name,
                    value: v,
                    allowed,
                })
            }
        };
        let p = |v: f64| v.is_finite() && v > 0.0;
        check(
            "initial_step",
            self.initial_step,
            p(self.initial_step),
            "0 < value < inf",
        )?;
        check(
            "max_step",
            self.max_step,
            p(self.max_step),
            "0 < value < inf",
        )?;
        check(
            "min_step",
            self.min_step,
            p(self.min_step) && self.min_step <= self.initial_step.min(self.max_step),
            "0 < value <= min(initial_step, max_step)",
        )?;
        check(
            "tolerance",
            self.tolerance,
            p(self.tolerance),
            "0 < value < inf",
        )?;
        check("cfl", self.cfl, p(self.cfl), "0 < value < inf")?;
        check(
            "max_volume_drift",
            self.max_volume_drift,
            p(self.max_volume_drift),
            "0 < value < inf",
        )?;
        check(
            "max_area_drift",
            self.max_area_drift,
            self.max_area_drift > 0.0,
            "0 < value <= inf",
        )?;
        check(
            "jacobian_every",
            self.jacobian_every as f64,
            self.jacobian_every > 0,
            "1 <= value",
        )?;
        check(
            "max_steps",
            self.max_steps as f64,
            self.max_steps > 0,
            "1 <= value",
        )?;
        check(
            "volume_projection",
            1.0,
            !self.volume_projection || self.scheme.is_linearly_implicit(),
            "true only with a linearly implicit scheme (linearly-implicit, ros34pw2)",
        )?;
        check(
            "area_projection",
            1.0,
            !self.area_projection || self.volume_projection,
            "true only with volume_projection",
        )
    }
}

/// Why a run stopped.
#[derive(Debug, Error)]
pub enum SimError {
    #[error("time parameter {name} = {value} is out of range (allowed {allowed})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    #[error(
        "run diverged at t* = {time:.6} (step {step}): {quantity} = {value:e} (limit {limit:e})"
    )]
    Diverged {
        time: f64,
        step: usize,
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    /// `error` is the last error ratio, NaN when the last trial geometry was degenerate
    /// (a surface with a vanishing Jacobian: the mesh, not the error estimate, failed).
    #[error("step size {step_size:e} below min_step {min_step:e} at t* = {time:.6} (step {step}, error ratio {error:e}; NaN: the trial surfaces were degenerate): too stiff for this scheme at this tolerance, or the mesh is degenerating")]
    StepTooSmall {
        time: f64,
        step: usize,
        step_size: f64,
        min_step: f64,
        error: f64,
    },
    #[error("step budget max_steps = {max_steps} exhausted at t* = {time:.6}")]
    TooManySteps { max_steps: usize, time: f64 },
    #[error("model evaluation failed at t* = {time:.6} (step {step}): {source}")]
    Model {
        time: f64,
        step: usize,
        #[source]
        source: ModelError,
    },
}

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    pub accepted: usize,
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Jacobian evaluations (linearly implicit scheme).
    pub jacobians: usize,
    /// Factorisations of `W = I - gamma h J` (linearly implicit scheme; one per attempted
    /// step unless `h` and `J` are those of the last). Absent from checkpoints written
    /// before it was counted: read as 0.
    #[serde(default)]
    pub factorizations: usize,
    /// Volume projection: the signed sum of the volume changes it applied, over `V0` (the
    /// drift the run would have accumulated without it, from its time and its space
    /// errors). 0 without projection; absent from older checkpoints: read as 0.
    #[serde(default)]
    pub volume_projected: f64,
    /// Area projection: the signed sum of the area changes it applied, over `A0`. 0
    /// without it; absent from older checkpoints: read as 0.
    #[serde(default)]
    pub area_projected: f64,
    /// Volume projection: `int (1/V0) dV/dt dt` with `dV/dt = grad V . F` of the computed
    /// rates (the flux error of the velocity field alone, trapezoidal over the accepted
    /// steps), to which the volume limit applies when the volume is projected. 0 without
    /// projection; absent from older checkpoints: read as 0.
    #[serde(default)]
    pub volume_flux: f64,
    /// Last accepted step size.
    pub last_step: f64,
    /// Smallest and largest accepted step sizes.
    pub smallest_step: f64,
    pub largest_step: f64,
}

/// What the observer sees at an output time: the state and its evaluation (by default the
/// membrane model's).
pub struct Checkpoint<'a, S = State, E = Evaluation> {
    pub time: f64,
    /// Whether `time` is `t0`, an output time or `t_end` (otherwise an intermediate accepted
    /// step, reported for observers that integrate along the run, like surface tracers).
    pub output: bool,
    pub state: &'a S,
    pub evaluation: &'a E,
    pub stats: &'a StepStats,
    /// The controller's proposal for the next step (what [`Resume::next_step`] restores).
    pub next_step: f64,
}

/// Where an interrupted run continues: the controller's step proposal, the counters, and
/// the area and volume at the run's true start (the drift references; unused for a system
/// without them, [`System::area_volume`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Resume {
    pub next_step: f64,
    pub stats: StepStats,
    pub area0: f64,
    pub volume0: f64,
}

/// The observer's view of a checkpoint of `S`.
pub type CheckpointOf<'a, S> = Checkpoint<'a, <S as System>::State, <S as System>::Evaluation>;

/// Integrates `system` (a [`crate::model::Model`], or any [`System`]) from `state` over
/// `[t0, t_end]`, calling `observe` at `t0` and after every accepted step; the checkpoints
/// at `t0`, at every time in `outputs` (sorted, within `(t0, t_end]`) and at `t_end` have
/// `output` set. The observer returns `false` to stop early. Volume and area drift are
/// checked at every accepted step against `volume0`/`area0` (the values at `t0`).
pub fn integrate<S: System>(
    system: &S,
    state: S::State,
    t0: f64,
    t_end: f64,
    outputs: &[f64],
    params: &StepParams,
    observe: impl FnMut(&CheckpointOf<S>) -> bool,
) -> Result<(S::State, StepStats), SimError> {
    integrate_resumed(system, state, t0, t_end, outputs, params, None, observe)
}

/// [`integrate`], continuing an interrupted run when `resume` is given: the first step
/// tried is `resume.next_step`, the counters go on from `resume.stats` and the drifts are
/// measured against `resume.area0`/`resume.volume0`. With the explicit scheme the
/// continuation repeats the uninterrupted run's steps; the linearly implicit one starts
/// with a fresh Jacobian, so it agrees to within the error tolerance only.
#[allow(clippy::too_many_arguments)]
pub fn integrate_resumed<S: System>(
    system: &S,
    state: S::State,
    t0: f64,
    t_end: f64,
    outputs: &[f64],
    params: &StepParams,
    resume: Option<Resume>,
    mut observe: impl FnMut(&CheckpointOf<S>) -> bool,
) -> Result<(S::State, StepStats), SimError> {
    params.validate()?;
    let mut stats = resume.map(|r| r.stats).unwrap_or(StepStats {
        smallest_step: f64::INFINITY,
        ..StepStats::default()
    });
    let wrap =
        |time: f64, step: usize| move |source: ModelError| SimError::Model { time, step, source };
    let (area0, volume0) = match resume {
        Some(r) => (r.area0, r.volume0),
        None => system
            .area_volume(&state)
            .map_err(wrap(t0, 0))?
            .unwrap_or((f64::NAN, f64::NAN)),
    };
    let mut y = system.flatten(&state);
    let mut st = state;
    let mut ev = system.evaluate(&st, None, false).map_err(wrap(t0, 0))?;
    stats.evaluations += 1;
    let first_step = resume.map_or(params.initial_step, |r| r.next_step);
    // `dV/dt` of the rates at the last accepted state (volume projection only).
    let mut flux_rate = if params.volume_projection {
        volume_rate(system, &y, &ev).map_err(wrap(t0, 0))?
    } else {
        0.0
    };
    if !observe(&Checkpoint {
        time: t0,
        output: true,
        state: &st,
        evaluation: &ev,
        stats: &stats,
        next_step: first_step,
    }) {
        return Ok((st, stats));
    }
    let mut targets: Vec<f64> = outputs
        .iter()
        .copied()
        .filter(|&t| t > t0 && t < t_end)
        .collect();
    targets.push(t_end);
    let mut next_target = 0usize;
    let mut t = t0;
    // `h_ctrl`: the controller's proposal; `h`: the step tried (capped and clipped).
    let mut h_ctrl = first_step.min(params.max_step);
    let mut h;
    let mut l_min = system.displacement_length(&st);
    let mut steps = 0usize;
    let mut stepper = Stepper::new(params.scheme, params.jacobian_every);
    while next_target < targets.len() {
        if steps >= params.max_steps {
            return Err(SimError::TooManySteps {
                max_steps: params.max_steps,
                time: t,
            });
        }
        steps += 1;
        let step_no = stats.accepted + 1;
        // Caps.
        let vmax = ev.max_speed();
        if !vmax.is_finite() {
            return Err(SimError::Diverged {
                time: t,
                step: step_no,
                quantity: "max |dX/dt|",
                value: vmax,
                limit: f64::INFINITY,
            });
        }
        h = h_ctrl.min(params.max_step);
        if vmax > 0.0 {
            h = h.min(params.cfl * l_min / vmax);
        }
        let capped = h;
        let target = targets[next_target];
        let mut hits = false;
        if t + h >= target - 1e-12 * target.abs().max(1.0) {
            h = target - t;
            hits = true;
        } else if t + 2.0 * h > target {
            // Avoid a sliver step before the output time.
            h = 0.5 * (target - t);
        }
        let too_small = |step_size: f64, error: f64| SimError::StepTooSmall {
            time: t,
            step: step_no,
            step_size,
            min_step: params.min_step,
            error,
        };
        if h < params.min_step {
            return Err(too_small(h, f64::NAN));
        }
        let ctx = StepContext {
            h,
            tolerance: params.tolerance,
            t,
            step: step_no,
            volume_target: params.volume_projection.then_some(volume0),
            area_target: params.area_projection.then_some(area0),
        };
        let outcome = match &mut stepper {
            Stepper::Explicit => schemes::bs32_attempt(system, &y, &ev, ctx, &mut stats)?,
            Stepper::Implicit(ros) => ros.attempt(system, (&y, &st, &mut ev), ctx, &mut stats)?,
        };
        let (accepted, ratio) = match outcome {
            Attempt::Degenerate if h > params.min_step * 4.0 => {
                stats.rejected += 1;
                h_ctrl = 0.25 * h;
                continue;
            }
            Attempt::Degenerate => return Err(too_small(h, f64::NAN)),
            Attempt::NonFinite { index } => {
                return Err(SimError::Diverged {
                    time: t + h,
                    step: step_no,
                    quantity: system.component_name(index),
                    value: f64::NAN,
                    limit: f64::INFINITY,
                })
            }
            Attempt::Rejected { ratio } => (None, ratio),
            Attempt::Done {
                y,
                evaluation,
                ratio,
            } => (Some((y, *evaluation)), ratio),
        };
        let factor = if ratio > 0.0 {
            (0.9 * ratio.powf(-1.0 / stepper.error_power())).clamp(0.2, 4.0)
        } else {
            4.0
        };
        let Some((y_new, e4)) = accepted.filter(|_| ratio <= 1.0) else {
            stats.rejected += 1;
            if let Stepper::Implicit(ros) = &mut stepper {
                ros.rejected();
            }
            let h_new = h * factor.min(0.9);
            if h_new < params.min_step {
                return Err(too_small(h_new, ratio));
            }
            h_ctrl = h_new;
            continue;
        };
        if let Stepper::Implicit(ros) = &mut stepper {
            ros.accepted();
        }
        // Accept.
        t = if hits { target } else { t + h };
        stats.accepted += 1;
        stats.last_step = h;
        stats.smallest_step = stats.smallest_step.min(h);
        stats.largest_step = stats.largest_step.max(h);
        y = y_new;
        st = system.unflatten(&y).map_err(wrap(t, step_no))?;
        ev = e4;
        l_min = system.displacement_length(&st);
        if params.volume_projection {
            let r = volume_rate(system, &y, &ev).map_err(wrap(t, step_no))?;
            stats.volume_flux += 0.5 * h * (flux_rate + r) / volume0;
            flux_rate = r;
        }
        if let Some((a, v)) = system.area_volume(&st).map_err(wrap(t, step_no))? {
            let at = (t, step_no);
            if params.volume_projection {
                check_drift(
                    "volume flux |int dV/dt dt / V0| (volume projected)",
                    stats.volume_flux,
                    params.max_volume_drift,
                    at,
                )?;
            } else {
                check_drift(
                    "volume drift |V/V0 - 1|",
                    v / volume0 - 1.0,
                    params.max_volume_drift,
                    at,
                )?;
            }
            check_drift(
                "area drift |A/A0 - 1|",
                a / area0 - 1.0,
                params.max_area_drift,
                at,
            )?;
        }
        let proposed = h * factor;
        // A step shortened to land on an output time says little about the next one: keep
        // the previous proposal unless the error asks for less.
        h_ctrl = if h < capped {
            if factor < 1.0 {
                h_ctrl.min(proposed)
            } else {
                h_ctrl.max(proposed)
            }
        } else {
            proposed
        };
        if hits {
            next_target += 1;
        }
        if !observe(&Checkpoint {
            time: t,
            output: hits,
            state: &st,
            evaluation: &ev,
            stats: &stats,
            next_step: h_ctrl,
        }) {
            break;
        }
    }
    Ok((st, stats))
}

/// Iterations and relative residual of the volume projection's Newton solve.
const PROJECTION_ITERATIONS: usize = 8;
const PROJECTION_TOL: f64 = 1e-14;

/// What a projection changed: the volume and (area projection) the area, absolute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Projected {
    pub volume: f64,
    pub area: f64,
}

/// The standard projection onto the invariants (Hairer, Lubich & Wanner, *Geometric
/// Numerical Integration*, IV.4): `y <- y + sum_k mu_k g_k` with `g_k` the gradients of
/// the constrained quantities (the volume; with `area_target` the area too) at the
/// unprojected `y`, and `mu` by simplified Newton on `Q_k(y + sum mu g) = target_k`,
/// `mu <- mu + G^-1 (target - Q)` with the Gram matrix `G_kl = g_k . g_l` (one constraint:
/// `mu <- mu + (target - V)/|g|^2`). It is the smallest change of `y` that restores them;
/// a correction of relative size `d` converges by a factor ~`d` per iteration. `None` for
/// a system without a volume, or without an area when one is asked for.
fn project_invariants<S: System>(
    system: &S,
    y: &mut [f64],
    volume_target: f64,
    area_target: Option<f64>,
) -> Result<Option<Projected>, ModelError> {
    let Some((v_start, gv)) = system.volume_gradient(y)? else {
        return Ok(None);
    };
    let area = match area_target {
        None => None,
        Some(target) => match system.area_gradient(y)? {
            Some((a, ga)) => Some((target, a, ga)),
            None => return Ok(None),
        },
    };
    let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, z)| x * z).sum() };
    let gvv = dot(&gv, &gv);
    let base = y.to_vec();
    let (mut v, mut mu_v) = (v_start, 0.0);
    let Some((a_target, a_start, ga)) = area else {
        // The volume alone.
        for _ in 0..PROJECTION_ITERATIONS {
            if (v - volume_target).abs() <= PROJECTION_TOL * volume_target.abs() || gvv == 0.0 {
                break;
            }
            mu_v += (volume_target - v) / gvv;
            for ((yi, bi), gi) in y.iter_mut().zip(&base).zip(&gv) {
                *yi = bi + mu_v * gi;
            }
            v = match system.volume_gradient(y)? {
                Some((v, _)) => v,
                None => return Ok(None),
            };
        }
        return Ok(Some(Projected {
            volume: v - v_start,
            area: 0.0,
        }));
    };
    // Volume and area: G = [[gv.gv, gv.ga], [ga.gv, ga.ga]], solved by Cramer's rule.
    let (gva, gaa) = (dot(&gv, &ga), dot(&ga, &ga));
    let det = gvv * gaa - gva * gva;
    let (mut a, mut mu_a) = (a_start, 0.0);
    for _ in 0..PROJECTION_ITERATIONS {
        let (rv, ra) = (volume_target - v, a_target - a);
        if (rv.abs() <= PROJECTION_TOL * volume_target.abs()
            && ra.abs() <= PROJECTION_TOL * a_target.abs())
            || !(det > 0.0)
        {
            break;
        }
        mu_v += (gaa * rv - gva * ra) / det;
        mu_a += (gvv * ra - gva * rv) / det;
        for (((yi, bi), gvi), gai) in y.iter_mut().zip(&base).zip(&gv).zip(&ga) {
            *yi = bi + mu_v * gvi + mu_a * gai;
        }
        match (system.volume_gradient(y)?, system.area_gradient(y)?) {
            (Some((v1, _)), Some((a1, _))) => (v, a) = (v1, a1),
            _ => return Ok(None),
        }
    }
    Ok(Some(Projected {
        volume: v - v_start,
        area: a - a_start,
    }))
}

/// `dV/dt = (dV/dy) . F(y)` of `evaluation` at `y` (0 for a system without a volume).
fn volume_rate<S: System>(
    system: &S,
    y: &[f64],
    evaluation: &S::Evaluation,
) -> Result<f64, ModelError> {
    Ok(match system.volume_gradient(y)? {
        Some((_, g)) => g.iter().zip(evaluation.rate()).map(|(a, b)| a * b).sum(),
        None => 0.0,
    })
}

/// `Ok` when `|drift| <= limit`, otherwise [`SimError::Diverged`] at `(time, step)`.
fn check_drift(
    quantity: &'static str,
    drift: f64,
    limit: f64,
    (time, step): (f64, usize),
) -> Result<(), SimError> {
    if drift.abs() > limit || !drift.is_finite() {
        return Err(SimError::Diverged {
            time,
            step,
            quantity,
            value: drift.abs(),
            limit,
        });
    }
    Ok(())
}
