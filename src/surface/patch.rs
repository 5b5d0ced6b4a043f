//! Loop patches: which control points influence an element, and exact evaluation of the
//! basis, including patches with one extraordinary vertex.
//!
//! A regular patch (three valence-6 corners) is a quartic box spline over 12 control points
//! (see [`super::boxspline`]). A patch whose corner `c` has valence `n != 6` (the other two
//! corners regular) has `K = n + 6` control points, ordered
//!
//! ```text
//!   0: c,   1..=n: the ring r_1..r_n of c (counter-clockwise, r_1 and r_2 the other two
//!   corners of the element),   n+1..=n+5: o_1..o_5
//! ```
//!
//! where, in axial lattice coordinates with `c = (0,0)`, `r_1 = (1,0)`, `r_2 = (0,1)` (the
//! neighbourhood of the edge r_1 r_2 is regular), `o_1..o_5 = (2,-1), (2,0), (1,1), (0,2),
//! (-1,2)`. One Loop step maps these K points to `M = n + 12` finer points: the K points of
//! the same configuration one level down (corner sub-triangle, recursion) plus six more,
//! `e_1..e_6 = (3,-1), (3,0), (2,1), (1,2), (0,3), (-1,3)` in the finer lattice, which
//! complete the three regular sub-patches. A point at patch coordinates `(v, w)` (the corner
//! `c` at `v = w = 0`) is evaluated by subdividing `m` times until `v + w >= 1/2` at the
//! finer level (Stam 1998, "Evaluation of Loop subdivision surfaces", with the subdivision
//! done by explicit local stencils instead of the eigenbasis; the result is identical, the
//! cost is `O(m K^2)`).

use super::boxspline::{self, STAM_LATTICE};
use crate::mesh::{loop_beta, ControlMesh};

/// Smallest `v + w` at which an irregular patch is evaluated; closer to the extraordinary
/// corner the parametric derivatives degenerate (they scale as `(2 lambda)^m`).
pub const MIN_CORNER_DISTANCE: f64 = 1e-14;

/// The control points of one element's patch and how its corners map to the element.
#[derive(Clone, Debug)]
pub struct Patch {
    /// Control-vertex indices, in the order of the module doc (12 for a regular patch).
    pub indices: Vec<usize>,
    /// Valence of the patch's corner 0 (6 for a regular patch).
    pub valence: usize,
    /// Patch corner 0 is element vertex `rotation` (0, 1 or 2).
    pub rotation: usize,
}

impl Patch {
    /// Builds the patch of element `t` of `mesh`, or `None` if more than one of its corners
    /// is extraordinary (the caller then evaluates on a refined mesh).
    pub fn build(mesh: &ControlMesh, t: usize) -> Option<Patch> {
        let tri = mesh.triangles()[t];
        let irregular: Vec<usize> = (0..3).filter(|&k| mesh.valence(tri[k]) != 6).collect();
        match irregular.len() {
            0 => Some(Self::regular(mesh, tri)),
            1 => Some(Self::irregular(mesh, tri, irregular[0])),
            _ => None,
        }
    }

    fn regular(mesh: &ControlMesh, [a, b, c]: [usize; 3]) -> Patch {
        let ra = |k| mesh.ring_after(a, b, k);
        let rb = |k| mesh.ring_after(b, a, k);
        let rc = |k| mesh.ring_after(c, a, k);
        // Stam's order: see boxspline::STAM_LATTICE.
        let indices = vec![
            ra(4),
            ra(3),
            ra(5),
            a,
            ra(2),
            rb(2),
            b,
            c,
            rc(4),
            rb(3),
            rb(4),
            rc(3),
        ];
        debug_assert_eq!(rb(1), ra(5));
        debug_assert_eq!(rc(5), ra(2));
        Patch {
            indices,
            valence: 6,
            rotation: 0,
        }
    }

    fn irregular(mesh: &ControlMesh, tri: [usize; 3], k: usize) -> Patch {
        let (c, r1, r2) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
        let n = mesh.valence(c);
        let mut indices = Vec::with_capacity(n + 6);
        indices.push(c);
        for s in 0..n {
            indices.push(mesh.ring_after(c, r1, s));
        }
        debug_assert_eq!(indices[2], r2);
        for s in 2..=4 {
            indices.push(mesh.ring_after(r1, c, s));
        }
        for s in 3..=4 {
            indices.push(mesh.ring_after(r2, c, s));
        }
        debug_assert_eq!(mesh.ring_after(r2, c, 2), indices[n + 3]);
        Patch {
            indices,
            valence: n,
            rotation: k,
        }
    }

    /// Jacobian `J[i][j] = d(v, w)_i / d(xi, eta)_j` from element to patch coordinates, and
    /// the patch coordinates of the element point `(xi, eta)`. Element barycentrics are
    /// `(1 - xi - eta, xi, eta)`; patch barycentrics `(u, v, w)` are those rotated by
    /// `rotation`.
    pub fn to_patch(&self, xi: f64, eta: f64) -> ((f64, f64), [[f64; 2]; 2]) {
        let zeta = 1.0 - xi - eta;
        match self.rotation {
            0 => ((xi, eta), [[1.0, 0.0], [0.0, 1.0]]),
            1 => ((eta, zeta), [[0.0, 1.0], [-1.0, -1.0]]),
            _ => ((zeta, xi), [[-1.0, -1.0], [1.0, 0.0]]),
        }
    }

    /// Inverse of [`Patch::to_patch`]: element coordinates of patch point `(v, w)`.
    pub fn to_element(&self, v: f64, w: f64) -> [f64; 2] {
        match self.rotation {
            0 => [v, w],
            1 => [1.0 - v - w, v],
            _ => [w, 1.0 - v - w],
        }
    }
}

/// Basis weights over a patch's control points, in patch coordinates `(v, w)`:
/// `[value, d/dv, d/dw, d2/dv2, d2/dvdw, d2/dw2]`.
pub type PatchWeights = [Vec<f64>; 6];

/// Exact evaluation of a patch with one corner of valence `n`, from the local subdivision
/// stencils `Abar` (`M x K`, rows: fine points `c', r'_1..r'_n, o'_1..o'_5, e_1..e_6`),
/// precomputed for every depth.
#[derive(Clone, Debug)]
pub struct IrregularRule {
    n: usize,
    /// Limit mask `l` of the corner over the K patch points: the left eigenvector of the
    /// patch subdivision matrix `A` for eigenvalue 1.
    limit: Vec<f64>,
    /// `pullback[m][s]` (`K x 12`, row-major): the weights of the patch points from the 12
    /// Stam points of regular sub-patch `s` after `m` corner subdivisions,
    /// `W = (A^T)^m Abar^T P_s^T`, stored without its non-decaying part: `W - l 1^T`.
    /// Every column of `W` tends to `l`, while the part that carries the geometry decays
    /// like `lambda^m`; storing the difference keeps its relative accuracy (rounding in `W`
    /// itself would be relative to `|l| ~ 1`, and derivatives near the corner would lose
    /// `lambda^-m` digits).
    pullback: Vec<[Vec<f64>; 3]>,
}

/// Largest number of corner subdivisions: `v + w >= MIN_CORNER_DISTANCE` needs at most 47.
const MAX_CORNER_LEVELS: usize = 48;

/// Fine-lattice positions of the labelled fine points (see the module doc) other than the
/// ring points beyond r'_3 and before r'_n, which no regular sub-patch uses.
fn fine_label(n: usize, p: i32, q: i32) -> usize {
    match (p, q) {
        (0, 0) => 0,
        (1, 0) => 1,
        (0, 1) => 2,
        (-1, 1) => 3,
        (1, -1) => n,
        (2, -1) => n + 1,
        (2, 0) => n + 2,
        (1, 1) => n + 3,
        (0, 2) => n + 4,
        (-1, 2) => n + 5,
        (3, -1) => n + 6,
        (3, 0) => n + 7,
        (2, 1) => n + 8,
        (1, 2) => n + 9,
        (0, 3) => n + 10,
        (-1, 3) => n + 11,
        _ => unreachable!("no labelled fine point at ({p},{q})"),
    }
}

/// The three regular sub-triangles A (at r_1), B (at r_2) and C (middle), each as the fine
/// lattice position of its `u = 1` corner and the two lattice directions to its `v = 1` and
/// `w = 1` corners.
type LatticeTriangle = ((i32, i32), (i32, i32), (i32, i32));
const SUB_TRIANGLES: [LatticeTriangle; 3] = [
    ((1, 0), (1, 0), (0, 1)),
    ((0, 1), (1, 0), (0, 1)),
    ((1, 1), (-1, 0), (0, -1)),
];

/// The local subdivision stencils `Abar` (`M x K`) of a valence-`n` patch and, for each
/// regular sub-patch A, B, C, the fine-point index of each of its 12 Stam points.
fn local_stencils(n: usize) -> (Vec<Vec<f64>>, [[usize; 12]; 3]) {
    assert!(n >= 3, "valence {n} < 3 is not a surface vertex");
    let k = n + 6;
    let m = n + 12;
    let mut abar = vec![vec![0.0; k]; m];
    let r = |i: usize| 1 + (i + n - 1) % n; // ring point r_i (1-based, cyclic) -> index
    let o = |i: usize| n + i; // o_i, i = 1..=5
                              // c' (vertex point of c)
    let beta = loop_beta(n);
    abar[0][0] = 1.0 - n as f64 * beta;
    for i in 1..=n {
        abar[0][r(i)] = beta;
    }
    // r'_i: edge points of edges c-r_i, opposite vertices r_{i-1}, r_{i+1}.
    for i in 1..=n {
        let row = &mut abar[r(i)];
        row[0] += 0.375;
        row[r(i)] += 0.375;
        row[r(i + n - 1)] += 0.125;
        row[r(i + 1)] += 0.125;
    }
    let edge = |row: &mut Vec<f64>, a: usize, b: usize, c: usize, d: usize| {
        row[a] += 0.375;
        row[b] += 0.375;
        row[c] += 0.125;
        row[d] += 0.125;
    };
    let vertex6 = |row: &mut Vec<f64>, v: usize, ring: [usize; 6]| {
        row[v] += 0.625;
        for x in ring {
            row[x] += 0.0625;
        }
    };
    let (r1, r2, r3, rn) = (r(1), r(2), r(3), r(n));
    edge(&mut abar[n + 1], r1, rn, 0, o(1)); // o'_1 on edge r_1 r_n
    vertex6(&mut abar[n + 2], r1, [0, rn, r2, o(1), o(2), o(3)]); // o'_2 at r_1
    edge(&mut abar[n + 3], r1, r2, 0, o(3)); // o'_3 on edge r_1 r_2
    vertex6(&mut abar[n + 4], r2, [0, r1, r3, o(3), o(4), o(5)]); // o'_4 at r_2
    edge(&mut abar[n + 5], r2, r3, 0, o(5)); // o'_5 on edge r_2 r_3
    edge(&mut abar[n + 6], r1, o(1), rn, o(2)); // e_1 on r_1 o_1
    edge(&mut abar[n + 7], r1, o(2), o(1), o(3)); // e_2 on r_1 o_2
    edge(&mut abar[n + 8], r1, o(3), r2, o(2)); // e_3 on r_1 o_3
    edge(&mut abar[n + 9], r2, o(3), r1, o(4)); // e_4 on r_2 o_3
    edge(&mut abar[n + 10], r2, o(4), o(3), o(5)); // e_5 on r_2 o_4
    edge(&mut abar[n + 11], r2, o(5), o(4), r3); // e_6 on r_2 o_5
    let mut picks = [[0usize; 12]; 3];
    for (s, &(corner, d1, d2)) in SUB_TRIANGLES.iter().enumerate() {
        for (i, &(a, b)) in STAM_LATTICE.iter().enumerate() {
            let p = corner.0 + a * d1.0 + b * d2.0;
            let q = corner.1 + a * d1.1 + b * d2.1;
            picks[s][i] = fine_label(n, p, q);
        }
    }
    (abar, picks)
}

impl IrregularRule {
    /// Builds the evaluation tables for valence `n >= 3`.
    pub fn new(n: usize) -> Self {
        let k = n + 6;
        let (abar, picks) = local_stencils(n);
        let chi = crate::surface::limit::limit_chi(n);
        let mut limit = vec![0.0; k];
        limit[0] = 1.0 - n as f64 * chi;
        for x in &mut limit[1..=n] {
            *x = chi;
        }
        // Precompute the pull-backs for every depth (49 x 3 matrices of K x 12):
        // R_0 = Abar^T P_s^T - l 1^T, R_{m+1} = A^T R_m (A^T l = l).
        let mut pullback: Vec<[Vec<f64>; 3]> = Vec::with_capacity(MAX_CORNER_LEVELS + 1);
        let first: [Vec<f64>; 3] = [0, 1, 2].map(|s| {
            let mut w = vec![0.0; k * 12];
            for j in 0..12 {
                for i in 0..k {
                    w[i * 12 + j] += abar[picks[s][j]][i] - limit[i];
                }
            }
            w
        });
        pullback.push(first);
        for m in 0..MAX_CORNER_LEVELS {
            let next = [0, 1, 2].map(|s| {
                let prev = &pullback[m][s];
                let mut w = vec![0.0; k * 12];
                for (r, row) in abar[..k].iter().enumerate() {
                    for (i, &a) in row.iter().enumerate() {
                        if a != 0.0 {
                            for j in 0..12 {
                                w[i * 12 + j] += a * prev[r * 12 + j];
                            }
                        }
                    }
                }
                w
            });
            pullback.push(next);
        }
        // Columns of R sum to zero exactly; rounding leaves a residual sum that A^T does not
        // damp (it lies along l). Remove it at every depth.
        for level in pullback.iter_mut() {
            for r in level.iter_mut() {
                for j in 0..12 {
                    let sum: f64 = (0..k).map(|i| r[i * 12 + j]).sum();
                    for i in 0..k {
                        r[i * 12 + j] -= sum * limit[i];
                    }
                }
            }
        }
        Self { n, limit, pullback }
    }

    /// Valence of the extraordinary corner.
    pub fn valence(&self) -> usize {
        self.n
    }

    /// Weights over the `n + 6` patch points at patch coordinates `(v, w)`, `v + w >=`
    /// [`MIN_CORNER_DISTANCE`] (checked by the caller).
    pub fn weights(&self, v: f64, w: f64) -> PatchWeights {
        let SubPatch {
            levels,
            sub,
            b,
            s1,
            s2,
        } = locate(v, w);
        let sources: [(&[f64; 12], f64); 6] = [
            (&b.value, 1.0),
            (&b.dv, s1),
            (&b.dw, s1),
            (&b.dvv, s2),
            (&b.dvw, s2),
            (&b.dww, s2),
        ];
        let k = self.n + 6;
        assert!(
            levels as usize <= MAX_CORNER_LEVELS,
            "patch point {v:e}, {w:e} closer to the corner than MIN_CORNER_DISTANCE"
        );
        let pull = &self.pullback[levels as usize][sub];
        // W b = l (1^T b) + R b; the derivative arrays of b sum to zero exactly, so their
        // weights are R b alone.
        let mut d = 0;
        sources.map(|(vals, scale)| {
            let total: f64 = if d == 0 { vals.iter().sum() } else { 0.0 };
            d += 1;
            (0..k)
                .map(|i| {
                    let r: f64 = (0..12).map(|j| pull[i * 12 + j] * vals[j]).sum();
                    scale * r + total * self.limit[i]
                })
                .collect::<Vec<f64>>()
        })
    }
}

/// Where patch point `(v, w)` falls: after `levels` corner subdivisions (until
/// `v + w >= 1/2`) and one more, in regular sub-patch `sub` (A, B, C), with the box-spline
/// values there and the factors of the first (`s1`, signed) and second (`s2`) derivatives.
struct SubPatch {
    levels: u32,
    sub: usize,
    b: boxspline::BoxSplineValues,
    s1: f64,
    s2: f64,
}

fn locate(v: f64, w: f64) -> SubPatch {
    let (mut v, mut w) = (v, w);
    let mut levels = 0u32;
    while v + w < 0.5 {
        v *= 2.0;
        w *= 2.0;
        levels += 1;
    }
    let (sub, vl, wl, sign) = if v >= 0.5 {
        (0, 2.0 * v - 1.0, 2.0 * w, 1.0)
    } else if w >= 0.5 {
        (1, 2.0 * v, 2.0 * w - 1.0, 1.0)
    } else {
        (2, 1.0 - 2.0 * v, 1.0 - 2.0 * w, -1.0)
    };
    SubPatch {
        levels,
        sub,
        b: boxspline::evaluate(vl, wl),
        s1: sign * 2f64.powi(levels as i32 + 1),
        s2: 4f64.powi(levels as i32 + 1),
    }
}

/// Weights of a regular patch at `(v, w)`.
pub fn regular_weights(v: f64, w: f64) -> PatchWeights {
    let b = boxspline::evaluate(v, w);
    [b.value, b.dv, b.dw, b.dvv, b.dvw, b.dww].map(|a| a.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For valence 6 the irregular construction must reproduce the box spline exactly:
    /// the regular patch points in the irregular order are c, its ring, o_1..o_5.
    #[test]
    fn valence_six_reproduces_the_box_spline() {
        let rule = IrregularRule::new(6);
        // Irregular order -> lattice positions (ring of c counter-clockwise from (1,0)).
        let irregular_lattice: [(i32, i32); 12] = [
            (0, 0),
            (1, 0),
            (0, 1),
            (-1, 1),
            (-1, 0),
            (0, -1),
            (1, -1),
            (2, -1),
            (2, 0),
            (1, 1),
            (0, 2),
            (-1, 2),
        ];
        for &(v, w) in &[
            (0.3, 0.4),
            (0.1, 0.05),
            (0.6, 0.2),
            (0.01, 0.003),
            (0.2, 0.25),
        ] {
            let wi = rule.weights(v, w);
            let wr = regular_weights(v, w);
            for d in 0..6 {
                for (i, &(p, q)) in irregular_lattice.iter().enumerate() {
                    let j = STAM_LATTICE.iter().position(|&x| x == (p, q)).unwrap();
                    assert!(
                        (wi[d][i] - wr[d][j]).abs() < 1e-12 * (1.0 + wr[d][j].abs()),
                        "derivative {d}, point {i} at ({v},{w}): {} vs {}",
                        wi[d][i],
                        wr[d][j]
                    );
                }
            }
        }
    }

    /// Reference: the same weights by explicit repeated pull-back of the scattered
    /// box-spline weights through the stencils, one level at a time (no precomputation).
    fn reference_weights(rule: &IrregularRule, v: f64, w: f64) -> PatchWeights {
        let (n, k) = (rule.n, rule.n + 6);
        let (abar, picks) = local_stencils(n);
        let SubPatch {
            levels: m,
            sub,
            b,
            s1,
            s2,
        } = locate(v, w);
        let back = |y: &[f64], rows: usize| {
            let mut out = vec![0.0; k];
            for (row, &yi) in abar[..rows].iter().zip(y) {
                for (o, &a) in out.iter_mut().zip(row) {
                    *o += a * yi;
                }
            }
            out
        };
        [
            (b.value, 1.0),
            (b.dv, s1),
            (b.dw, s1),
            (b.dvv, s2),
            (b.dvw, s2),
            (b.dww, s2),
        ]
        .map(|(vals, scale)| {
            let mut fine = vec![0.0; n + 12];
            for (i, &x) in vals.iter().enumerate() {
                fine[picks[sub][i]] += scale * x;
            }
            let mut c = back(&fine, n + 12);
            for _ in 0..m {
                c = back(&c, k);
            }
            c
        })
    }

    /// The precomputed pull-backs agree with the step-by-step stencil pull-back. Both carry
    /// rounding along the limit mask `l` in the derivative weights (a component that cancels
    /// for any geometry, since derivative weights must sum to zero); the comparison removes
    /// it and is relative to the sum of absolute weights.
    #[test]
    fn precomputed_pullbacks_match_the_stencils() {
        for n in [5, 7] {
            let rule = IrregularRule::new(n);
            for &(v, w, tol) in &[
                (0.3, 0.4, 1e-14),
                (0.01, 0.003, 1e-12),
                (1e-4, 3e-5, 1e-10),
                (1e-7, 1e-7, 1e-7),
            ] {
                let fast = rule.weights(v, w);
                let slow = reference_weights(&rule, v, w);
                for d in 0..6 {
                    let scale: f64 = slow[d].iter().map(|x| x.abs()).sum();
                    let diff: Vec<f64> = fast[d].iter().zip(&slow[d]).map(|(a, b)| a - b).collect();
                    let along: f64 = if d == 0 { 0.0 } else { diff.iter().sum() };
                    let err: f64 = diff
                        .iter()
                        .zip(&rule.limit)
                        .map(|(x, l)| (x - along * l).abs())
                        .sum();
                    assert!(
                        err < tol * scale,
                        "n {n} ({v},{w}) d {d}: error {err:.2e}, |w| {scale:.2e}"
                    );
                }
            }
        }
    }

    #[test]
    fn irregular_weights_partition_unity() {
        for n in [3, 4, 5, 7, 8] {
            let rule = IrregularRule::new(n);
            for &(v, w) in &[(0.3, 0.4), (1e-6, 2e-6), (0.2, 0.1)] {
                let wts = rule.weights(v, w);
                assert!((wts[0].iter().sum::<f64>() - 1.0).abs() < 1e-13);
                assert!(wts[0].iter().all(|&x| x >= -1e-15), "negative weight");
            }
        }
    }
}
