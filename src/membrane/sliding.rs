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
//! constants: 15-25 %, `tests/membrane.rs`).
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
//! The pure vesicle's mesh ([`crate::model::VesicleMesh::Normal`]) uses the same
//! projector: nodes move with `v - Pi v`, whose weak normal velocity and area rate are
//! exactly those of the lipid velocity `v`.

use std::sync::Arc;

use super::mass::weighted_masses;
use super::{MassMatrix, MembraneError, MembraneQuadrature};
use crate::linalg::{gmres_preconditioned, CsrMatrix, GmresParams};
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
