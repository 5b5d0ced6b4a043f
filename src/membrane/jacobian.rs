//! The force Jacobian `H = dF/dX` of membrane terms (`F = -dW/dX`, so `H = -d^2W/dX^2`,
//! symmetric negative semi-definite at a stable state). Needed by the linearly implicit
//! time scheme ([`crate::sim`]); an approximate `H` costs no order there (the scheme is of
//! order 2 for any Jacobian), only stability margin.
//!
//! # Local terms
//!
//! A density term `W = sum_q w_q Phi_q(g_q)` depends at each quadrature point on the local
//! derivatives `g = (x, a_1, a_2, a_11, a_12, a_22)` (18 numbers), each linear in the
//! control points: `g^alpha = sum_i N_i^alpha X_i` (`N^alpha` the basis value and its
//! derivatives). Hence, exactly,
//!
//! ```text
//! d^2W/dX_i dX_j = sum_q w_q sum_{alpha,beta} N_i^alpha N_j^beta d^2Phi/dg^alpha dg^beta
//! ```
//!
//! with the `18 x 18` point Hessian `d^2Phi/dg^2` obtained by central differences of the
//! density's analytic gradient ([`PointDensity`]) with step `delta = 1e-6 max(|a_1|, |a_2|)`
//! (truncation `~1e-12`, rounding `~1e-10` relative), then symmetrised.
//!
//! # Global penalties
//!
//! `W = (k/2)(Q - Q0)^2/Q0` on the area or volume couples all points:
//! `H = -(dW/dQ) d^2Q/dX^2 - (k/Q0) g g^T` with `g = dQ/dX`. The first part is local (the
//! density of `Q` weighted by the frozen `dW/dQ`); the second is kept exactly as a
//! rank-one term. For the volume the centre `c` of [`super::area::volume`] is frozen in the
//! local part (exact for exactly integrated volume, where `c` drops out).
//!
//! # Cost
//!
//! 36 gradient evaluations per point and term (fewer for a term that reads fewer of the six
//! fields, [`PointDensity::reads`]: 12 for a hyperelastic law), then a `(3m)^2` block per point (`m` the
//! patch size, 12 for regular patches); `rbcflow bench dynamics` reports it inside
//! `linearize_s`.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::{
    DensityError, GlobalConstraint, LocalGradient, MembraneError, MembraneQuadrature, PointDensity,
};
use crate::linalg::CsrMatrix;
use crate::mesh::Point;
use crate::surface::SurfacePoint;

/// `(row, column, value)` of a sparse entry.
type Triplet = (usize, usize, f64);

/// One part of the force.
#[derive(Clone, Copy)]
pub enum JacobianTerm<'a> {
    /// A density term (hyperelastic, Helfrich, a fixed tension field).
    Local(&'a dyn PointDensity),
    /// A global area or volume penalty (split as in the module documentation).
    Global(&'a GlobalConstraint),
}

/// `H = local - sum_k c_k g_k g_k^T` on flat coordinates (`3 i + a`).
#[derive(Clone, Debug)]
pub struct ForceJacobian {
    /// The local part, `3n x 3n`.
    pub local: CsrMatrix,
    /// Rank-one parts `(c, g)`, `c >= 0`, `g` flat of length `3n`.
    pub rank_one: Vec<(f64, Vec<f64>)>,
}

impl ForceJacobian {
    /// `H v`.
    pub fn mul_vec(&self, v: &[f64]) -> Vec<f64> {
        let mut out = self.local.mul_vec(v);
        for (c, g) in &self.rank_one {
            let s = c * g.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
            out.iter_mut().zip(g).for_each(|(o, gi)| *o -= s * gi);
        }
        out
    }
}

/// The six local vectors of a surface point, in the order of [`LocalGradient`].
fn fields(p: &mut SurfacePoint) -> [&mut Vector3<f64>; 6] {
    [
        &mut p.x, &mut p.a1, &mut p.a2, &mut p.a11, &mut p.a12, &mut p.a22,
    ]
}

fn gradient_fields(g: &LocalGradient) -> [Vector3<f64>; 6] {
    [g.x, g.a1, g.a2, g.a11, g.a12, g.a22]
}

/// A density term of the sum, with its weight and the fields it reads
/// ([`PointDensity::reads`]).
type Weighted<'a> = (f64, &'a dyn PointDensity, [bool; 6]);

/// `d^2(sum_t s_t Phi_t)/dg^2` at one point, `h[18 * r + c]` with `r, c = 3 alpha + a`.
/// A term is differenced only along the fields it reads: along the others its gradient
/// does not change (its columns there are zero) and its gradient there is zero (so are
/// its rows, by symmetry). For the capsule this is 54 gradient evaluations a point
/// instead of 108 (Skalak 12, Helfrich 30, area 12).
fn point_hessian(
    weighted: &[Weighted],
    flat: usize,
    p: &SurfacePoint,
) -> Result<[f64; 324], DensityError> {
    let delta = 1e-6 * p.a1.norm().max(p.a2.norm());
    let mut h = [0.0; 324];
    let mut g = LocalGradient::default();
    for alpha in 0..6 {
        for a in 0..3 {
            let col = 3 * alpha + a;
            for (sign, s) in [(1.0, delta), (-1.0, -delta)] {
                let mut q = *p;
                fields(&mut q)[alpha][a] += s;
                for (w, d, reads) in weighted {
                    if !reads[alpha] {
                        continue;
                    }
                    d.density(flat, &q, Some(&mut g))?;
                    for (beta, v) in gradient_fields(&g).iter().enumerate() {
                        for b in 0..3 {
                            h[18 * (3 * beta + b) + col] += sign * w * v[b] / (2.0 * delta);
                        }
                    }
                }
            }
        }
    }
    for r in 0..18 {
        for c in 0..r {
            let m = 0.5 * (h[18 * r + c] + h[18 * c + r]);
            h[18 * r + c] = m;
            h[18 * c + r] = m;
        }
    }
    Ok(h)
}

/// The force Jacobian of the sum of `terms` at control points `ctrl`.
pub fn force_jacobian(
    quad: &MembraneQuadrature,
    terms: &[JacobianTerm],
    ctrl: &[Point],
) -> Result<ForceJacobian, MembraneError> {
    let pts = quad.surface_points(ctrl)?;
    let n = ctrl.len();
    let mut rank_one = Vec::new();
    let mut owned: Vec<(f64, Box<dyn PointDensity>)> = Vec::new();
    for term in terms {
        if let JacobianTerm::Global(g) = term {
            let mut grad = vec![Point::zeros(); n];
            g.measure_with_gradient(ctrl, &mut grad)?;
            owned.push((g.tension(ctrl)?, g.measure_density(ctrl)));
            rank_one.push((
                g.stiffness(),
                grad.iter().flat_map(|p| [p.x, p.y, p.z]).collect(),
            ));
        }
    }
    let mut weighted: Vec<Weighted> = terms
        .iter()
        .filter_map(|t| match t {
            JacobianTerm::Local(d) => Some((1.0, *d, d.reads())),
            JacobianTerm::Global(_) => None,
        })
        .collect();
    weighted.extend(owned.iter().map(|(w, d)| (*w, d.as_ref(), d.reads())));
    let tab = quad.tabulation();
    let per_element: Result<Vec<Vec<Triplet>>, MembraneError> = tab
        .elements
        .par_iter()
        .enumerate()
        .map(|(e, row)| {
            let (idx, all_slots) = quad.element_slots(e);
            let m = idx.len();
            let mut block = vec![0.0; 9 * m * m];
            for (k, (q, slots)) in row.iter().zip(all_slots).enumerate() {
                let b = &q.basis;
                let p = pts[quad.offset(e) + k];
                let h = point_hessian(&weighted, quad.offset(e) + k, &p).map_err(|d| {
                    let jacobian = match d {
                        DensityError::Surface(j) | DensityError::Reference(j) => j,
                    };
                    MembraneError::DegenerateSurface {
                        element: e,
                        xi: q.xi,
                        eta: q.eta,
                        jacobian,
                    }
                })?;
                let coeff = |s: usize| {
                    [
                        b.value[s], b.d1[0][s], b.d1[1][s], b.d2[0][s], b.d2[1][s], b.d2[2][s],
                    ]
                };
                // t_i[beta][a][b'] = sum_alpha N_i^alpha h[(alpha a), (beta b')].
                let t: Vec<[f64; 54]> = (0..slots.len())
                    .map(|s| {
                        let ni = coeff(s);
                        let mut t = [0.0; 54];
                        for (alpha, &na) in ni.iter().enumerate() {
                            if na == 0.0 {
                                continue;
                            }
                            for a in 0..3 {
                                for beta in 0..6 {
                                    for bb in 0..3 {
                                        t[9 * beta + 3 * a + bb] +=
                                            na * h[18 * (3 * alpha + a) + 3 * beta + bb];
                                    }
                                }
                            }
                        }
                        t
                    })
                    .collect();
                let w = q.weight;
                for (si, &li) in slots.iter().enumerate() {
                    for (sj, &lj) in slots.iter().enumerate() {
                        let nj = coeff(sj);
                        for a in 0..3 {
                            for bb in 0..3 {
                                let v: f64 = (0..6)
                                    .map(|beta| t[si][9 * beta + 3 * a + bb] * nj[beta])
                                    .sum();
                                block[(3 * li + a) * 3 * m + 3 * lj + bb] -= w * v;
                            }
                        }
                    }
                }
            }
            let mut out = Vec::with_capacity(9 * m * m);
            for (li, &i) in idx.iter().enumerate() {
                for (lj, &j) in idx.iter().enumerate() {
                    for a in 0..3 {
                        for bb in 0..3 {
                            out.push((
                                3 * i + a,
                                3 * j + bb,
                                block[(3 * li + a) * 3 * m + 3 * lj + bb],
                            ));
                        }
                    }
                }
            }
            Ok(out)
        })
        .collect();
    let triplets: Vec<(usize, usize, f64)> = per_element?.into_iter().flatten().collect();
    Ok(ForceJacobian {
        local: CsrMatrix::from_triplets(3 * n, 3 * n, &triplets),
        rank_one,
    })
}
