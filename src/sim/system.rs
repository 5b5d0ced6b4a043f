//! What the integrator needs of the system it integrates: [`System`], with its
//! implementation for the membrane [`Model`].
//!
//! The schemes and the step control of [`super::integrate`] see a system only through this
//! trait, so that their orders and their step control are tested on scalar ODEs with exact
//! solutions (`src/sim/tests.rs`, milliseconds) instead of on a membrane (minutes).

use crate::mesh::Point;
use crate::model::{
    Evaluation, EvaluationHints, ImplicitSolver, Linearization, Model, ModelError, State,
};

/// An autonomous system `dy/dt = F(y)` with a flat state vector `y`.
///
/// Errors are [`ModelError`]s: a degenerate geometry
/// ([`crate::membrane::MembraneError::DegenerateSurface`], ...) makes the schemes retry with a
/// smaller step, any other error stops the run.
pub trait System {
    /// The structured state (`flatten` and `unflatten` convert it to and from `y`).
    type State;
    /// `F(y)` together with what the observer and the next step need.
    type Evaluation: Rate;
    /// A linearisation `J` of `F` (any `J` keeps ROS2 of order 2; the exact one makes it
    /// L-stable).
    type Jacobian: Jacobian;

    /// The flat vector `y` of `state`.
    fn flatten(&self, state: &Self::State) -> Vec<f64>;
    /// The state of the flat vector `y`.
    fn unflatten(&self, y: &[f64]) -> Result<Self::State, ModelError>;
    /// `F` at `state`. `near`: a linearisation at a nearby state, which the evaluation may
    /// use as a preconditioner; `keep`: keep in the evaluation what a linearisation at the
    /// same state can reuse ([`Self::linearize`] takes it out again). Neither may change the
    /// result beyond the tolerance of an iterative solve.
    fn evaluate(
        &self,
        state: &Self::State,
        near: Option<&Self::Jacobian>,
        keep: bool,
    ) -> Result<Self::Evaluation, ModelError>;
    /// `J` at `state`, whose evaluation is `evaluation` (what it kept is taken out of it).
    fn linearize(
        &self,
        state: &Self::State,
        evaluation: &mut Self::Evaluation,
    ) -> Result<Self::Jacobian, ModelError>;
    /// The length `l` of the displacement cap `h <= cfl l / max speed`
    /// ([`Rate::max_speed`]); `inf` for a system without one.
    fn displacement_length(&self, state: &Self::State) -> f64;
    /// Area and volume, whose drifts stop a run past their limits; `None` for a system that
    /// has neither.
    fn area_volume(&self, state: &Self::State) -> Result<Option<(f64, f64)>, ModelError>;
    /// The volume `V(y)` of [`Self::area_volume`] with its gradient `dV/dy` (as long as `y`;
    /// zero along the components that do not move the surface), for the volume projection
    /// ([`super::StepParams::volume_projection`]); `None` for a system without a volume.
    fn volume_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        let _ = y;
        Ok(None)
    }
    /// The area `A(y)` of [`Self::area_volume`] with its gradient `dA/dy`, for the area
    /// projection ([`super::StepParams::area_projection`]); `None` for a system without an
    /// area.
    fn area_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        let _ = y;
        Ok(None)
    }
    /// What the component `index` of `y` is, for the report of a non-finite value.
    fn component_name(&self, index: usize) -> &'static str;
}

/// What the integrator reads of an evaluation.
pub trait Rate {
    /// `F(y)`, flat like `y`.
    fn rate(&self) -> &[f64];
    /// The largest speed of a point of the system, for the displacement cap (its
    /// non-finite value stops a run).
    fn max_speed(&self) -> f64;
    /// Drops what the evaluation kept for a linearisation that is not computed.
    fn release(&mut self) {}
}

/// A linearisation `J` and the factorisation of `W = I - c J`.
pub trait Jacobian {
    /// The factorised `W`.
    type Factor: Solve;
    /// Factorises `W = I - c J`.
    fn factor(&self, c: f64) -> Self::Factor;
}

/// A factorised linear system.
pub trait Solve {
    /// `x` with `W x = b`.
    fn solve(&self, b: &[f64]) -> Vec<f64>;
}

impl System for Model {
    type State = State;
    type Evaluation = Evaluation;
    type Jacobian = Linearization;

    fn flatten(&self, state: &State) -> Vec<f64> {
        state.flatten()
    }

    fn unflatten(&self, y: &[f64]) -> Result<State, ModelError> {
        Model::unflatten(self, y)
    }

    fn evaluate(
        &self,
        state: &State,
        near: Option<&Linearization>,
        keep: bool,
    ) -> Result<Evaluation, ModelError> {
        self.evaluate_with(
            state,
            EvaluationHints {
                linearization: near,
                keep_operator: keep,
            },
        )
    }

    /// [`Model::linearize_with`] at the evaluated state, with its bilayer velocity and the
    /// Stokes operator it kept.
    fn linearize(
        &self,
        state: &State,
        evaluation: &mut Evaluation,
    ) -> Result<Linearization, ModelError> {
        let operator = evaluation.take_operator();
        self.linearize_with(
            state,
            Some(&evaluation.bilayer_velocity),
            operator.as_deref(),
        )
    }

    /// The shortest control-mesh edge: no control point moves more than `cfl` of it.
    fn displacement_length(&self, state: &State) -> f64 {
        self.shortest_edge(&state.positions)
    }

    fn area_volume(&self, state: &State) -> Result<Option<(f64, f64)>, ModelError> {
        let quad = self.quadrature();
        let a = crate::membrane::area::area(quad, &state.positions, None)?;
        let v = crate::membrane::area::volume(quad, &state.positions, None)?;
        Ok(Some((a, v)))
    }

    /// `dV/dX_i = int phi_i n dA` over the positions `X` (exact for the discrete surface,
    /// [`crate::membrane::area::volume`]); zero along the bilayer reference map.
    fn volume_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        position_gradient(self, y, crate::membrane::area::volume).map(Some)
    }

    /// `dA/dX_i` over the positions `X` (exact for the discrete surface,
    /// [`crate::membrane::area::area`]); zero along the bilayer reference map.
    fn area_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        position_gradient(self, y, crate::membrane::area::area).map(Some)
    }

    /// `y = [X | R]` ([`State::flatten`]): positions first, then the bilayer reference map.
    fn component_name(&self, index: usize) -> &'static str {
        if index < 3 * self.quadrature().n_control() {
            "control-point position"
        } else {
            "bilayer reference map"
        }
    }
}

impl Rate for Evaluation {
    fn rate(&self) -> &[f64] {
        &self.rate
    }

    /// `max_i |dX_i/dt|` over the control points.
    fn max_speed(&self) -> f64 {
        self.mesh_velocity
            .iter()
            .map(Point::norm)
            .fold(0.0, f64::max)
    }

    fn release(&mut self) {
        drop(self.take_operator());
    }
}

impl Jacobian for Linearization {
    type Factor = ImplicitSolver;

    fn factor(&self, c: f64) -> ImplicitSolver {
        Linearization::factor(self, c)
    }
}

impl Solve for ImplicitSolver {
    fn solve(&self, b: &[f64]) -> Vec<f64> {
        ImplicitSolver::solve(self, b)
    }
}

/// A surface measure `Q(X)` (volume or area, with its gradient over the control points)
/// of the positions in `y = [X | R]`, with `dQ/dy` as long as `y` (zero along `R`).
fn position_gradient(
    model: &Model,
    y: &[f64],
    measure: fn(
        &crate::membrane::MembraneQuadrature,
        &[Point],
        Option<&mut [Point]>,
    ) -> Result<f64, crate::membrane::MembraneError>,
) -> Result<(f64, Vec<f64>), ModelError> {
    let quad = model.quadrature();
    let n = quad.n_control();
    let x: Vec<Point> = y[..3 * n]
        .chunks_exact(3)
        .map(|c| Point::new(c[0], c[1], c[2]))
        .collect();
    let mut w = vec![Point::zeros(); n];
    let q = measure(quad, &x, Some(&mut w))?;
    let mut g = vec![0.0; y.len()];
    for (gi, wi) in g.chunks_exact_mut(3).zip(&w) {
        gi.copy_from_slice(&[wi.x, wi.y, wi.z]);
    }
    Ok((q, g))
}
