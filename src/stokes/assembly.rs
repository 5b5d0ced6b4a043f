//! Inner loops of the assembly, laid out for vectorisation.
//!
//! One collocation point's block row is accumulated in a compact form: for every control
//! point `i`, `W` numbers, the 6 symmetric components of `int G N_i dS` followed (when
//! `W = 12`) by the 6 of `int T.n N_i dS`. The far field of the whole surface is one point
//! cloud (every element's regular-rule points, structure of arrays) whose kernels are
//! evaluated in one vectorised pass; each far element then contracts its points' kernels
//! with its basis values into the rows of its control points. The remaining elements
//! (near, adaptive, singular) evaluate their plans' kernels one by one. Basis values are
//! stored per local control point, contiguous over the quadrature points, and shared
//! between elements with identical tables (see `rules`), so they stay in cache.

use crate::mesh::Point;

pub(crate) use super::rules::Cloud;
use super::rules::StokesRules;

/// Geometry-independent tables of the assembly.
#[derive(Clone, Debug)]
pub(crate) struct Tables {
    /// The far points of element `e` are `far_start[e]..far_start[e + 1]` of the cloud.
    pub far_start: Vec<usize>,
}

/// `values[q * m + i]` transposed to `[i * nq + q]`.
pub(crate) fn transpose(values: impl Fn(usize, usize) -> f64, nq: usize, m: usize) -> Vec<f64> {
    let mut vt = vec![0.0; nq * m];
    for i in 0..m {
        for q in 0..nq {
            vt[i * nq + q] = values(q, i);
        }
    }
    vt
}

impl Tables {
    pub fn new(rules: &StokesRules) -> Self {
        let mut far_start = Vec::with_capacity(rules.elements.len() + 1);
        far_start.push(0);
        for p in &rules.elements {
            far_start.push(far_start.last().unwrap() + p.far.len());
        }
        Self { far_start }
    }
}

/// The `W` kernel values (Stokeslet times `|dS|`, then stresslet contracted with `dS` if
/// `W = 12`) for `r = x - y`, as in [`super::kernels::kernels_sym`].
#[inline(always)]
fn kernel<const W: usize>(r: [f64; 3], ds: [f64; 3], w: f64, out: &mut [f64]) {
    let d2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let inv = 1.0 / d2.sqrt();
    let inv3 = inv / d2;
    let rr = [
        r[0] * r[0],
        r[0] * r[1],
        r[0] * r[2],
        r[1] * r[1],
        r[1] * r[2],
        r[2] * r[2],
    ];
    let wi3 = w * inv3;
    let wi = w * inv;
    out[0] = wi3 * rr[0] + wi;
    out[1] = wi3 * rr[1];
    out[2] = wi3 * rr[2];
    out[3] = wi3 * rr[3] + wi;
    out[4] = wi3 * rr[4];
    out[5] = wi3 * rr[5] + wi;
    if W == 12 {
        let c = -6.0 * (r[0] * ds[0] + r[1] * ds[1] + r[2] * ds[2]) * inv3 * inv * inv;
        for j in 0..6 {
            out[6 + j] = c * rr[j];
        }
    }
}

/// Kernels of the whole cloud seen from `y` into `out[q * W..(q + 1) * W]`.
#[inline(always)]
pub(crate) fn cloud_kernels<const W: usize>(cloud: &Cloud, y: &Point, out: &mut [f64]) {
    let n = cloud.len();
    let out = &mut out[..n * W];
    let (px, py, pz) = (&cloud.x[0][..n], &cloud.x[1][..n], &cloud.x[2][..n]);
    let (dx, dy, dz) = (&cloud.ds[0][..n], &cloud.ds[1][..n], &cloud.ds[2][..n]);
    let w = &cloud.w[..n];
    for (q, o) in out.chunks_exact_mut(W).enumerate() {
        kernel::<W>(
            [px[q] - y.x, py[q] - y.y, pz[q] - y.z],
            [dx[q], dy[q], dz[q]],
            w[q],
            o,
        );
    }
}

/// `a * b + c`, fused if `F` (only where the target has FMA: the fallback would be a
/// library call).
#[inline(always)]
fn fmadd<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Adds `sum_q N_i(x_q) K(x_q)` over the points of one element (kernels `kern`, basis
/// values `vt[i * nq + q]` of its local control points `indices`) to `row`, and the
/// stresslet flux to `ksum` (if `W = 12`).
#[inline(always)]
pub(crate) fn contract_element<const W: usize, const F: bool>(
    kern: &[f64],
    vt: &[f64],
    indices: &[usize],
    row: &mut [f64],
    ksum: &mut [f64; 6],
) {
    let nq = kern.len() / W;
    if W == 12 {
        for k in kern.chunks_exact(W) {
            for j in 0..6 {
                ksum[j] += k[6 + j];
            }
        }
    }
    // The regular rule on a regular patch (12 control points) with sizes known at compile
    // time, unrolled; anything else generic.
    if nq == 7 && indices.len() == 12 {
        contract_fixed::<W, F, 7>(kern, vt, indices, row);
    } else {
        contract_fixed::<W, F, 0>(kern, vt, indices, row);
    }
}

/// `row[indices[i]] += sum_q vt[i * nq + q] kern[q]` (kernels of `W` numbers) for `NQ`
/// points if `NQ > 0` (unrolled), else for `kern.len() / W`.
#[inline(always)]
fn contract_fixed<const W: usize, const F: bool, const NQ: usize>(
    kern: &[f64],
    vt: &[f64],
    indices: &[usize],
    row: &mut [f64],
) {
    let nq = if NQ > 0 { NQ } else { kern.len() / W };
    let kern = &kern[..nq * W];
    let m = indices.len();
    let vt = &vt[..m * nq];
    // Four control points at a time: independent accumulation chains, and each kernel
    // value loaded once for the four.
    let mut i0 = 0;
    while i0 + 4 <= m {
        contract_block::<W, F, NQ, 4>(kern, vt, &indices[i0..i0 + 4], i0, nq, row);
        i0 += 4;
    }
    while i0 < m {
        contract_block::<W, F, NQ, 1>(kern, vt, &indices[i0..i0 + 1], i0, nq, row);
        i0 += 1;
    }
}

#[inline(always)]
fn contract_block<const W: usize, const F: bool, const NQ: usize, const B: usize>(
    kern: &[f64],
    vt: &[f64],
    gis: &[usize],
    i0: usize,
    nq: usize,
    row: &mut [f64],
) {
    let nq = if NQ > 0 { NQ } else { nq };
    let v: [&[f64]; B] = std::array::from_fn(|b| &vt[(i0 + b) * nq..(i0 + b + 1) * nq]);
    let mut acc = [[0.0; W]; B];
    for (q, k) in kern.chunks_exact(W).take(nq).enumerate() {
        for b in 0..B {
            let vq = v[b][q];
            for j in 0..W {
                acc[b][j] = fmadd::<F>(vq, k[j], acc[b][j]);
            }
        }
    }
    for b in 0..B {
        let gi = gis[b];
        let r: &mut [f64; W] = (&mut row[gi * W..(gi + 1) * W]).try_into().unwrap();
        for j in 0..W {
            r[j] += acc[b][j];
        }
    }
}

/// Adds the contribution of one element's plan (geometry `g`, transposed basis values `vt`
/// of its local control points `indices`) seen from `y` to `row`, and its stresslet flux to
/// `ksum` (if `W = 12`). `tmp` is scratch.
#[inline(always)]
pub(crate) fn add_element<const W: usize, const F: bool>(
    g: &Cloud,
    vt: &[f64],
    indices: &[usize],
    y: &Point,
    row: &mut [f64],
    ksum: &mut [f64; 6],
    tmp: &mut Vec<f64>,
) {
    let nq = g.len();
    tmp.clear();
    tmp.resize(nq * W, 0.0);
    cloud_kernels::<W>(g, y, tmp);
    if W == 12 {
        for k in tmp.chunks_exact(W) {
            for j in 0..6 {
                ksum[j] += k[6 + j];
            }
        }
    }
    contract_fixed::<W, F, 0>(tmp, vt, indices, row);
}

/// A row-major dense matrix with a parallel product (the single layer, and the double-layer
/// system for GMRES, are only ever multiplied).
#[derive(Clone)]
pub(crate) struct RowMajor {
    pub n: usize,
    pub data: Vec<f64>,
}

impl RowMajor {
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        assert_eq!(
            x.len(),
            self.n,
            "vector of {} for order {}",
            x.len(),
            self.n
        );
        self.data
            .par_chunks(self.n)
            .with_min_len(32)
            .map(|r| dot(r, x))
            .collect()
    }
}

/// Dot product with 8 partial sums (vectorisable).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            s[j] += x[j] * y[j];
        }
    }
    let mut t = ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7]));
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// The assembly's inlined kernel is the tested one ([`super::super::kernels`]): the same
    /// Stokeslet and stresslet values, to rounding, from near to far distances (two
    /// implementations of one formula must not drift apart).
    #[test]
    fn the_assembly_kernel_is_the_tested_kernel() {
        let mut worst: f64 = 0.0;
        for (i, scale) in [1e-3, 0.1, 1.0, 7.0, 1e3].into_iter().enumerate() {
            for k in 0..20 {
                let t = (i * 20 + k) as f64;
                let r = Vector3::new(
                    (1.3 * t).sin(),
                    (0.7 * t + 1.0).cos(),
                    (2.1 * t).sin() - 0.3,
                ) * scale;
                let ds =
                    Vector3::new((0.9 * t).cos(), (1.7 * t).sin(), 0.5 + (0.3 * t).cos()) * 0.01;
                let (g, tk) = super::super::kernels::kernels_sym(&r, &ds);
                let mut out12 = [0.0; 12];
                kernel::<12>([r.x, r.y, r.z], [ds.x, ds.y, ds.z], ds.norm(), &mut out12);
                let mut out6 = [0.0; 6];
                kernel::<6>([r.x, r.y, r.z], [ds.x, ds.y, ds.z], ds.norm(), &mut out6);
                let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let tmax = tk.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
                for j in 0..6 {
                    worst = worst
                        .max((out12[j] - g[j]).abs() / gmax)
                        .max((out6[j] - g[j]).abs() / gmax)
                        .max((out12[6 + j] - tk[j]).abs() / tmax);
                }
            }
        }
        assert!(worst < 1e-14, "largest relative difference {worst:e}");
    }
}
