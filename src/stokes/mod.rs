//! Stokes flow around a closed membrane: the boundary integral equation of the second kind
//! with viscosity contrast, on Loop surfaces.
//!
//! For collocation points `x0` on S (limit points of the control vertices), outward normal
//! `n`, exterior viscosity 1, viscosity ratio `lambda = eta_int/eta_ext`, and `f` the force
//! density the membrane exerts on the fluid (Pozrikidis' traction jump with the opposite
//! sign):
//!
//! ```text
//! (1 + lambda)/2 u(x0) = u_inf(x0) + 1/(8 pi) int_S G(x - x0) f(x) dS
//!                        + (1 - lambda)/(8 pi) PV int_S u(x) . T(x - x0) . n(x) dS
//! ```
//!
//! With the singularity subtraction `PV int u.T.n = int (u - u(x0)).T.n dS - 4 pi u(x0)`
//! (the identity `PV int T.n dS = -4 pi I` on a closed surface), this becomes
//!
//! ```text
//! u(x0) - (1 - lambda)/(8 pi) int_S (u(x) - u(x0)) . T . n dS = u_inf(x0) + (1/8 pi) int G f dS,
//! ```
//!
//! whose double-layer integrand is bounded. Rigid motions are exact: `(u - u(x0)) . T` vanishes
//! for a translation and, since `T_ijk (omega x r)_i = 0`, for a rotation. Unknowns are the
//! control-point velocities `U` (`u = sum N_i U_i`, so `u(x0_k) = (L U)_k` with the
//! limit-mask matrix `L`); `f = sum N_i q_i` is given by its control coefficients `q`.

mod adaptive;
mod assembly;
pub mod flow;
pub mod kernels;
pub mod operator;
pub mod rules;

pub use flow::BackgroundFlow;
pub use operator::{
    SolveMethod, StokesError, StokesOperator, StokesParams, StokesSolver, Velocity,
};
pub use rules::StokesQuadParams;
