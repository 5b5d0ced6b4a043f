//! The twelve quartic box-spline basis functions of a regular Loop patch (Stam 1998).
//!
//! Parameter domain: the triangle with barycentric coordinates `(u, v, w)`, `u = 1 - v - w`;
//! the patch's own triangle has corners `u = 1` (control point 4), `v = 1` (point 7) and
//! `w = 1` (point 8). The twelve control points sit on a triangular lattice; in axial lattice
//! coordinates relative to point 4 (first axis towards point 7, second towards point 8):
//!
//! ```text
//!   1 (0,-1)   2 (-1,0)   3 (1,-1)   4 (0,0)    5 (-1,1)   6 (2,-1)
//!   7 (1,0)    8 (0,1)    9 (-1,2)  10 (2,0)   11 (1,1)   12 (0,2)
//! ```
//!
//! (Indices here are 0-based: `STAM_LATTICE[i]` belongs to Stam's point `i + 1`.)
//! Each function is stored as a bivariate polynomial in `(v, w)` so that its derivatives are
//! exact.

use std::sync::OnceLock;

/// Axial lattice offsets of the 12 control points of a regular patch, relative to the
/// `u = 1` corner, in Stam's order (see the module doc).
pub const STAM_LATTICE: [(i32, i32); 12] = [
    (0, -1),
    (-1, 0),
    (1, -1),
    (0, 0),
    (-1, 1),
    (2, -1),
    (1, 0),
    (0, 1),
    (-1, 2),
    (2, 0),
    (1, 1),
    (0, 2),
];

/// Values and first and second derivatives with respect to `(v, w)` of the 12 functions.
#[derive(Clone, Copy, Debug, Default)]
pub struct BoxSplineValues {
    /// `N_i(v, w)`.
    pub value: [f64; 12],
    /// `dN_i/dv`.
    pub dv: [f64; 12],
    /// `dN_i/dw`.
    pub dw: [f64; 12],
    /// `d2N_i/dv2`.
    pub dvv: [f64; 12],
    /// `d2N_i/dvdw`.
    pub dvw: [f64; 12],
    /// `d2N_i/dw2`.
    pub dww: [f64; 12],
}

/// Coefficients `c[i][j]` of `v^i w^j` (i + j <= 4) of each basis function.
type Poly = [[f64; 5]; 5];

/// Stam's basis, written as `sum coef * u^a v^b w^c / 12` with terms `(coef, a, b, c)`.
const STAM_TERMS: [&[(f64, u32, u32, u32)]; 12] = [
    &[(1.0, 4, 0, 0), (2.0, 3, 1, 0)],
    &[(1.0, 4, 0, 0), (2.0, 3, 0, 1)],
    &[
        (1.0, 4, 0, 0),
        (2.0, 3, 0, 1),
        (6.0, 3, 1, 0),
        (6.0, 2, 1, 1),
        (12.0, 2, 2, 0),
        (6.0, 1, 2, 1),
        (6.0, 1, 3, 0),
        (2.0, 0, 3, 1),
        (1.0, 0, 4, 0),
    ],
    &[
        (6.0, 4, 0, 0),
        (24.0, 3, 0, 1),
        (24.0, 2, 0, 2),
        (8.0, 1, 0, 3),
        (1.0, 0, 0, 4),
        (24.0, 3, 1, 0),
        (60.0, 2, 1, 1),
        (36.0, 1, 1, 2),
        (6.0, 0, 1, 3),
        (24.0, 2, 2, 0),
        (36.0, 1, 2, 1),
        (12.0, 0, 2, 2),
        (8.0, 1, 3, 0),
        (6.0, 0, 3, 1),
        (1.0, 0, 4, 0),
    ],
    &[
        (1.0, 4, 0, 0),
        (6.0, 3, 0, 1),
        (12.0, 2, 0, 2),
        (6.0, 1, 0, 3),
        (1.0, 0, 0, 4),
        (2.0, 3, 1, 0),
        (6.0, 2, 1, 1),
        (6.0, 1, 1, 2),
        (2.0, 0, 1, 3),
    ],
    &[(2.0, 1, 3, 0), (1.0, 0, 4, 0)],
    &[
        (1.0, 4, 0, 0),
        (6.0, 3, 0, 1),
        (12.0, 2, 0, 2),
        (6.0, 1, 0, 3),
        (1.0, 0, 0, 4),
        (8.0, 3, 1, 0),
        (36.0, 2, 1, 1),
        (36.0, 1, 1, 2),
        (8.0, 0, 1, 3),
        (24.0, 2, 2, 0),
        (60.0, 1, 2, 1),
        (24.0, 0, 2, 2),
        (24.0, 1, 3, 0),
        (24.0, 0, 3, 1),
        (6.0, 0, 4, 0),
    ],
    &[
        (1.0, 4, 0, 0),
        (8.0, 3, 0, 1),
        (24.0, 2, 0, 2),
        (24.0, 1, 0, 3),
        (6.0, 0, 0, 4),
        (6.0, 3, 1, 0),
        (36.0, 2, 1, 1),
        (60.0, 1, 1, 2),
        (24.0, 0, 1, 3),
        (12.0, 2, 2, 0),
        (36.0, 1, 2, 1),
        (24.0, 0, 2, 2),
        (6.0, 1, 3, 0),
        (8.0, 0, 3, 1),
        (1.0, 0, 4, 0),
    ],
    &[(2.0, 1, 0, 3), (1.0, 0, 0, 4)],
    &[(2.0, 0, 3, 1), (1.0, 0, 4, 0)],
    &[
        (2.0, 1, 0, 3),
        (1.0, 0, 0, 4),
        (6.0, 1, 1, 2),
        (6.0, 0, 1, 3),
        (6.0, 1, 2, 1),
        (12.0, 0, 2, 2),
        (2.0, 1, 3, 0),
        (6.0, 0, 3, 1),
        (1.0, 0, 4, 0),
    ],
    &[(1.0, 0, 0, 4), (2.0, 0, 1, 3)],
];

fn binomial(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Expands `u^a v^b w^c` with `u = 1 - v - w` into monomials `v^i w^j`.
fn expand_term(poly: &mut Poly, coef: f64, a: u32, b: u32, c: u32) {
    // (1 - v - w)^a = sum_{p+q+r=a} a!/(p! q! r!) (-v)^q (-w)^r
    for q in 0..=a {
        for r in 0..=(a - q) {
            let multinomial = binomial(a, q) * binomial(a - q, r);
            let sign = if (q + r) % 2 == 0 { 1.0 } else { -1.0 };
            poly[(b + q) as usize][(c + r) as usize] += coef * sign * multinomial;
        }
    }
}

fn polynomials() -> &'static [Poly; 12] {
    static POLYS: OnceLock<[Poly; 12]> = OnceLock::new();
    POLYS.get_or_init(|| {
        let mut polys = [[[0.0; 5]; 5]; 12];
        for (poly, terms) in polys.iter_mut().zip(STAM_TERMS.iter()) {
            for &(coef, a, b, c) in terms.iter() {
                expand_term(poly, coef / 12.0, a, b, c);
            }
        }
        polys
    })
}

/// Evaluates the 12 basis functions and their derivatives at `(v, w)`.
pub fn evaluate(v: f64, w: f64) -> BoxSplineValues {
    let mut vp = [1.0; 5];
    let mut wp = [1.0; 5];
    for k in 1..5 {
        vp[k] = vp[k - 1] * v;
        wp[k] = wp[k - 1] * w;
    }
    let mut out = BoxSplineValues::default();
    for (n, poly) in polynomials().iter().enumerate() {
        let (mut f, mut fv, mut fw, mut fvv, mut fvw, mut fww) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..5 {
            for j in 0..(5 - i) {
                let c = poly[i][j];
                if c == 0.0 {
                    continue;
                }
                let (fi, fj) = (i as f64, j as f64);
                f += c * vp[i] * wp[j];
                if i >= 1 {
                    fv += c * fi * vp[i - 1] * wp[j];
                }
                if j >= 1 {
                    fw += c * fj * vp[i] * wp[j - 1];
                }
                if i >= 2 {
                    fvv += c * fi * (fi - 1.0) * vp[i - 2] * wp[j];
                }
                if i >= 1 && j >= 1 {
                    fvw += c * fi * fj * vp[i - 1] * wp[j - 1];
                }
                if j >= 2 {
                    fww += c * fj * (fj - 1.0) * vp[i] * wp[j - 2];
                }
            }
        }
        out.value[n] = f;
        out.dv[n] = fv;
        out.dw[n] = fw;
        out.dvv[n] = fvv;
        out.dvw[n] = fvw;
        out.dww[n] = fww;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLES: [(f64, f64); 6] = [
        (0.0, 0.0),
        (1.0, 0.0),
        (0.0, 1.0),
        (0.2, 0.3),
        (0.7, 0.1),
        (1.0 / 3.0, 1.0 / 3.0),
    ];

    /// Lattice point in the plane: axial (p, q) -> p e1 + q e2 with e1, e2 at 60 degrees.
    fn plane(p: i32, q: i32) -> (f64, f64) {
        let (p, q) = (p as f64, q as f64);
        (p + 0.5 * q, 0.5 * 3f64.sqrt() * q)
    }

    #[test]
    fn partition_of_unity_and_nonnegativity() {
        for &(v, w) in &SAMPLES {
            let b = evaluate(v, w);
            assert!((b.value.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            for d in [b.dv, b.dw, b.dvv, b.dvw, b.dww] {
                assert!(d.iter().sum::<f64>().abs() < 1e-13);
            }
            assert!(b.value.iter().all(|&x| x >= -1e-15));
        }
    }

    /// Box splines reproduce linear functions: control points on the planar lattice give the
    /// point u P4 + v P7 + w P8, i.e. the lattice position (v, w) itself.
    #[test]
    fn linear_precision_on_the_lattice() {
        for &(v, w) in &SAMPLES {
            let b = evaluate(v, w);
            let (mut x, mut y) = (0.0, 0.0);
            let (mut xv, mut yv, mut xw, mut yw) = (0.0, 0.0, 0.0, 0.0);
            for (i, &(p, q)) in STAM_LATTICE.iter().enumerate() {
                let (px, py) = plane(p, q);
                x += b.value[i] * px;
                y += b.value[i] * py;
                xv += b.dv[i] * px;
                yv += b.dv[i] * py;
                xw += b.dw[i] * px;
                yw += b.dw[i] * py;
            }
            let (ex, ey) = (v + 0.5 * w, 0.5 * 3f64.sqrt() * w);
            assert!(
                (x - ex).abs() < 1e-14 && (y - ey).abs() < 1e-14,
                "({v},{w})"
            );
            assert!((xv - 1.0).abs() < 1e-13 && yv.abs() < 1e-13);
            assert!((xw - 0.5).abs() < 1e-13 && (yw - 0.5 * 3f64.sqrt()).abs() < 1e-13);
        }
    }

    /// At the corner u = 1 the weights are the regular limit mask: 1/2 and six times 1/12.
    #[test]
    fn corner_weights_are_the_limit_mask() {
        let b = evaluate(0.0, 0.0);
        for (i, &(p, q)) in STAM_LATTICE.iter().enumerate() {
            let expect = match (p, q) {
                (0, 0) => 0.5,
                (1, 0) | (0, 1) | (-1, 1) | (-1, 0) | (0, -1) | (1, -1) => 1.0 / 12.0,
                _ => 0.0,
            };
            assert!((b.value[i] - expect).abs() < 1e-15, "point {}", i + 1);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (v, w, h) = (0.23, 0.31, 1e-5);
        let b = evaluate(v, w);
        let bp = evaluate(v + h, w);
        let bm = evaluate(v - h, w);
        let cp = evaluate(v, w + h);
        let cm = evaluate(v, w - h);
        for i in 0..12 {
            assert!(((bp.value[i] - bm.value[i]) / (2.0 * h) - b.dv[i]).abs() < 1e-9);
            assert!(((cp.value[i] - cm.value[i]) / (2.0 * h) - b.dw[i]).abs() < 1e-9);
            assert!(((bp.dv[i] - bm.dv[i]) / (2.0 * h) - b.dvv[i]).abs() < 1e-8);
            assert!(((cp.dv[i] - cm.dv[i]) / (2.0 * h) - b.dvw[i]).abs() < 1e-8);
            assert!(((cp.dw[i] - cm.dw[i]) / (2.0 * h) - b.dww[i]).abs() < 1e-8);
        }
    }
}
