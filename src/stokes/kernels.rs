//! Free-space Stokes kernels (dimensionless, exterior viscosity 1).
//!
//! With `r = x - x0` (field point minus collocation point):
//! Stokeslet `G_ij(r) = delta_ij/|r| + r_i r_j/|r|^3`: the velocity at `x0` induced by a
//! point force `F` at `x` is `G F / (8 pi)`.
//! Stresslet `T_ijk(r) = -6 r_i r_j r_k/|r|^5`; the double layer of a field `u` on a surface
//! with outward normal `n` is `int u_i T_ijk n_k dS`, and for `x0` on a smooth closed
//! surface `PV int T_ijk n_k dS = -4 pi delta_ij` (`-8 pi` inside, 0 outside).

use nalgebra::{Matrix3, Vector3};

/// A symmetric 3x3 matrix as `(xx, xy, xz, yy, yz, zz)`.
pub type Sym3 = [f64; 6];

/// `r r^T` in symmetric form.
#[inline]
fn outer(r: &Vector3<f64>) -> Sym3 {
    [
        r.x * r.x,
        r.x * r.y,
        r.x * r.z,
        r.y * r.y,
        r.y * r.z,
        r.z * r.z,
    ]
}

/// Stokeslet times a weight, `w G(r) = w (I/|r| + r r^T/|r|^3)`, and stresslet contracted
/// with a vector area element, `T_ijk dS_k = -6 r_i r_j (r . dS)/|r|^5`, both symmetric, from
/// one evaluation of `|r|` (the assembly's inner loop).
#[inline]
pub fn kernels_sym(r: &Vector3<f64>, ds: &Vector3<f64>) -> (Sym3, Sym3) {
    let d2 = r.norm_squared();
    let inv = 1.0 / d2.sqrt();
    let inv3 = inv / d2;
    let w = ds.norm();
    let rr = outer(r);
    let c = -6.0 * r.dot(ds) * inv3 * inv * inv;
    let mut g: Sym3 = std::array::from_fn(|j| w * inv3 * rr[j]);
    for j in [0, 3, 5] {
        g[j] += w * inv;
    }
    (g, std::array::from_fn(|j| c * rr[j]))
}

/// The full matrix of a [`Sym3`].
pub fn full(m: &Sym3) -> Matrix3<f64> {
    Matrix3::new(m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5])
}

/// Stokeslet `G(r) = I/|r| + r r^T/|r|^3` (symmetric).
pub fn stokeslet(r: &Vector3<f64>) -> Matrix3<f64> {
    full(&kernels_sym(r, &Vector3::new(0.0, 0.0, 1.0)).0)
}

/// Stresslet contracted with a normal: `K_ij = T_ijk n_k = -6 r_i r_j (r . n)/|r|^5`
/// (symmetric), so that the double layer of `u` is `int K^T u dS = int K u dS`.
pub fn stresslet_normal(r: &Vector3<f64>, n: &Vector3<f64>) -> Matrix3<f64> {
    full(&kernels_sym(r, n).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Stokeslet is divergence-free in x0 and solves Stokes' equations with a point force:
    /// check symmetry, homogeneity of degree -1, and the divergence by finite differences.
    #[test]
    fn stokeslet_is_symmetric_homogeneous_and_solenoidal() {
        let r = Vector3::new(0.3, -0.7, 0.2);
        let g = stokeslet(&r);
        assert!((g - g.transpose()).norm() < 1e-15);
        assert!((stokeslet(&(r * 2.0)) * 2.0 - g).norm() < 1e-14);
        // d/dr_j G_ij = 0 for each i.
        let h = 1e-6;
        for i in 0..3 {
            let mut div = 0.0;
            for j in 0..3 {
                let mut e = Vector3::zeros();
                e[j] = h;
                div += (stokeslet(&(r + e))[(i, j)] - stokeslet(&(r - e))[(i, j)]) / (2.0 * h);
            }
            assert!(div.abs() < 1e-8, "divergence {div}");
        }
    }

    /// The stress of the Stokeslet flow is `-T/(8 pi)`-related: check the closed-form
    /// `T_ijk = -6 r_i r_j r_k / r^5` is the traction kernel by verifying that the total
    /// traction of a point force over a sphere around it balances the force:
    /// `int T_ijk n_k dS = -8 pi delta_ij` for x0 at the centre (quadrature on a sphere).
    #[test]
    fn stresslet_flux_through_a_sphere_is_minus_eight_pi() {
        let (nt, np) = (60, 120);
        let mut total = Matrix3::zeros();
        for a in 0..nt {
            let th = std::f64::consts::PI * (a as f64 + 0.5) / nt as f64;
            for b in 0..np {
                let ph = 2.0 * std::f64::consts::PI * (b as f64 + 0.5) / np as f64;
                let n = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                let x = n * 1.7;
                let ds = 1.7
                    * 1.7
                    * th.sin()
                    * (std::f64::consts::PI / nt as f64)
                    * (2.0 * std::f64::consts::PI / np as f64);
                total += stresslet_normal(&x, &n) * ds;
            }
        }
        let err = (total + Matrix3::identity() * 8.0 * std::f64::consts::PI).norm();
        assert!(err < 1e-2, "flux error {err}");
    }
}
