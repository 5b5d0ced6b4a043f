//! Numerical quadrature on the unit interval and on the reference triangle.
//!
//! # Conventions
//!
//! * One-dimensional rules live on the unit interval `[0, 1]` (not `[-1, 1]`):
//!   `∫_0^1 g(x) dx ≈ Σ_i w_i g(x_i)`, nodes returned in increasing order.
//! * The reference triangle is
//!   `T = {(ξ, η) : ξ ≥ 0, η ≥ 0, ξ + η ≤ 1}` with area `|T| = 1/2`, so the
//!   weights of every [`TriangleRule`] sum to `1/2`:
//!   `∫_T f(ξ, η) dξ dη ≈ Σ_q w_q f(ξ_q, η_q)`.
//! * A rule has (polynomial) *degree* `d` if it integrates every polynomial of
//!   total degree `≤ d` exactly (up to rounding); on `T` the monomial moments
//!   are
//!
//!   ```text
//!   ∫_T ξ^a η^b dξ dη = a! b! / (a + b + 2)!
//!   ```
//!
//!   The `degree` stored in a rule is its true degree: the unit tests check
//!   that every monomial of degree `≤ d` is integrated to a relative error
//!   below `1e-13` and exhibit a polynomial of degree `d + 1` that is not
//!   integrated exactly (for the Duffy rule the witness for `d + 1` is checked
//!   for `n ≤ 10`, where the defect is above rounding level).
//! * Every triangle rule in this module has strictly positive weights and all
//!   points strictly inside `T`, so integrands that are singular or undefined
//!   on the boundary are never evaluated there.
//!
//! # Rules
//!
//! | rule | points | degree |
//! |------|--------|--------|
//! | [`TriangleRule::centroid`] | 1 | 1 |
//! | [`TriangleRule::three_point`] | 3 | 2 |
//! | [`TriangleRule::six_point`] | 6 | 4 |
//! | [`TriangleRule::seven_point`] (Radon) | 7 | 5 |
//! | [`TriangleRule::twelve_point`] | 12 | 6 |
//! | [`TriangleRule::collapsed_gauss`]`(n)` | n² | 2n − 1 |
//! | [`TriangleRule::duffy`]`(n)` (for a `1/r` vertex singularity) | n² | 2n − 2 |
//!
//! [`TriangleRule::with_degree`] picks the cheapest of these for a degree,
//! [`TriangleRule::mapped`] moves a rule to a sub-triangle. One-dimensional:
//! [`gauss_legendre`] and [`gauss_jacobi_1_0`] (weight `1 − x`).

use thiserror::Error;

/// Largest polynomial degree accepted by [`TriangleRule::with_degree`].
pub const MAX_TRIANGLE_DEGREE: usize = 40;

/// Smallest polynomial degree accepted by [`TriangleRule::with_degree`].
pub const MIN_TRIANGLE_DEGREE: usize = 1;

/// Errors raised when a quadrature rule is requested with invalid parameters.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum QuadratureError {
    /// The requested polynomial degree is not in `min..=max`.
    #[error(
        "triangle quadrature degree {degree} is not supported: the allowed range is {min}..={max}"
    )]
    DegreeOutOfRange {
        /// The degree that was asked for.
        degree: usize,
        /// Smallest supported degree.
        min: usize,
        /// Largest supported degree.
        max: usize,
    },
}

// ---------------------------------------------------------------------------
// One-dimensional Gauss rules
// ---------------------------------------------------------------------------

/// One node of a Gauss–Jacobi rule on `[0, 1]`, with its complement `1 - t`
/// computed without cancellation.
#[derive(Debug, Clone, Copy)]
struct Node01 {
    t: f64,
    one_minus_t: f64,
    weight: f64,
}

/// Minimal double-double number `hi + lo` (`|lo| ≤ ulp(hi)/2`), used only to
/// evaluate the Jacobi recurrence with ~32 significant digits so that Newton's
/// method can place each node within an ulp (error-free transformations of
/// Knuth (two-sum) and Dekker (two-product via Veltkamp splitting)).
#[derive(Debug, Clone, Copy)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    const fn from_f64(x: f64) -> Self {
        Dd { hi: x, lo: 0.0 }
    }

    /// `a + b = s + e` exactly, assuming `|a| ≥ |b|`.
    fn quick_two_sum(a: f64, b: f64) -> Self {
        let s = a + b;
        Dd {
            hi: s,
            lo: b - (s - a),
        }
    }

    /// `a + b = s + e` exactly (Knuth).
    fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }

    /// Veltkamp splitting `a = hi + lo` with 26-bit halves.
    fn split(a: f64) -> (f64, f64) {
        const SPLITTER: f64 = 134_217_729.0; // 2^27 + 1
        let t = SPLITTER * a;
        let hi = t - (t - a);
        (hi, a - hi)
    }

    /// `a · b = p + e` exactly (Dekker), barring overflow.
    fn two_prod(a: f64, b: f64) -> (f64, f64) {
        let p = a * b;
        let (ah, al) = Self::split(a);
        let (bh, bl) = Self::split(b);
        let e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
        (p, e)
    }

    fn add(self, other: Dd) -> Dd {
        let (s, e) = Self::two_sum(self.hi, other.hi);
        Self::quick_two_sum(s, e + (self.lo + other.lo))
    }

    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    fn mul(self, other: Dd) -> Dd {
        let (p, e) = Self::two_prod(self.hi, other.hi);
        Self::quick_two_sum(p, e + (self.hi * other.lo + self.lo * other.hi))
    }

    fn mul_f64(self, b: f64) -> Dd {
        let (p, e) = Self::two_prod(self.hi, b);
        Self::quick_two_sum(p, e + self.lo * b)
    }

    fn div_f64(self, b: f64) -> Dd {
        let q1 = self.hi / b;
        let (p, e) = Self::two_prod(q1, b);
        let q2 = (((self.hi - p) - e) + self.lo) / b;
        Self::quick_two_sum(q1, q2)
    }
}

/// Evaluates `P_n^{(α,β)}(1 − y)` and its derivative `d/dy`, for `n ≥ 1`, where
/// `P_n^{(α,β)}` is the Jacobi polynomial in the standard normalisation
/// (`P_n^{(α,β)}(1) = binom(n + α, n)`).
///
/// The argument is the distance `y = 1 − x` to the end point `x = 1`, so that
/// roots close to that end point are resolved to full *relative* precision in
/// `y` (evaluating at `x = fl(1 − y)` would perturb the argument by up to
/// `2^-53` and limit the relative accuracy of small `y` to `≈ 1e-16 / y`).
/// The three-term recurrence (`s = 2k + α + β`)
///
/// ```text
/// P_0 = 1,  P_1 = (α + 1) − (α + β + 2) y / 2,
/// 2k (k + α + β)(s − 2) P_k
///     = (s − 1) [ s (s − 2) x + α² − β² ] P_{k−1} − 2 (k + α − 1)(k + β − 1) s P_{k−2}
/// ```
///
/// is used with `s (s − 2) x + α² − β² = (s (s − 2) + α² − β²) − s (s − 2) y`,
/// and differentiated term by term for `dP/dy`. All coefficients are integers
/// (exact in `f64` for `n < 10^4`); the recurrence runs in double-double
/// arithmetic, because in plain `f64` its rounding noise alone limits the
/// relative accuracy of the outermost roots to `≈ 1e-14` at `n = 64`.
fn jacobi_eval_y(n: usize, alpha: f64, beta: f64, y: f64) -> (f64, f64) {
    debug_assert!(n >= 1);
    let mut p_prev = Dd::from_f64(1.0);
    let mut p = Dd::from_f64(alpha + 1.0).add(Dd::from_f64(y).mul_f64(-0.5 * (alpha + beta + 2.0)));
    let mut dp_prev = Dd::from_f64(0.0);
    let mut dp = Dd::from_f64(-0.5 * (alpha + beta + 2.0));
    for k in 2..=n {
        let k = k as f64;
        let s = 2.0 * k + alpha + beta;
        let a1 = 2.0 * k * (k + alpha + beta) * (s - 2.0);
        let c1 = (s - 1.0) * s * (s - 2.0);
        let c0 = c1 + (s - 1.0) * (alpha * alpha - beta * beta);
        let a3 = 2.0 * (k + alpha - 1.0) * (k + beta - 1.0) * s;
        // a2 = c0 − c1 y, exactly representable as a double-double.
        let (py, ey) = Dd::two_prod(c1, y);
        let a2 = Dd::from_f64(c0).add(Dd { hi: -py, lo: -ey });
        let minus_a3 = -a3;
        let p_next = a2.mul(p).add(p_prev.mul_f64(minus_a3)).div_f64(a1);
        let dp_next = a2
            .mul(dp)
            .add(p.mul_f64(c1).neg())
            .add(dp_prev.mul_f64(minus_a3))
            .div_f64(a1);
        p_prev = p;
        p = p_next;
        dp_prev = dp;
        dp = dp_next;
    }
    (p.hi + p.lo, dp.hi + dp.lo)
}

/// Newton iteration in `y = 1 − x` for one root of `P_n^{(α,β)}(1 − y)`,
/// started from `y0`. Returns the root `y` and `dP/dy` there.
fn jacobi_root_y(n: usize, alpha: f64, beta: f64, y0: f64) -> (f64, f64) {
    const MAX_NEWTON: usize = 100;
    let mut y = y0;
    let mut converged = false;
    for _ in 0..MAX_NEWTON {
        let (f, df) = jacobi_eval_y(n, alpha, beta, y);
        let delta = f / df;
        y -= delta;
        if delta.abs() <= 2.0 * f64::EPSILON * y.abs() {
            converged = true;
            break;
        }
    }
    assert!(
        converged,
        "internal error: Newton iteration for a Gauss-Jacobi node did not converge \
         (n = {n}, alpha = {alpha}, beta = {beta}, start y = {y0})"
    );
    // Final polishing step (moves y by at most about an ulp), then P' there.
    let (f, df) = jacobi_eval_y(n, alpha, beta, y);
    y -= f / df;
    let (_, df) = jacobi_eval_y(n, alpha, beta, y);
    (y, df)
}

/// Gauss–Jacobi nodes on `[0, 1]` for the weight `(1 − t)^α t^β` with
/// `(α, β) ∈ {(0, 0), (1, 0)}`, in increasing order of `t`.
///
/// With `x = 2t − 1`, roots in `x ≥ 0` are found by Newton's method on
/// `P_n^{(α,β)}(1 − y)` in `y = 1 − x = 2 (1 − t)`; roots in `x < 0` through the
/// reflection `P_n^{(α,β)}(−x) = (−1)^n P_n^{(β,α)}(x)` in `y = 1 + x = 2t`.
/// So each node is computed as its distance to the nearer end point, and both
/// `t` and `1 − t` keep (nearly) full relative precision.
///
/// Weights: on `[−1, 1]` the Gauss–Jacobi weights are
/// `w = Γ(n+α+1) Γ(n+β+1) / (Γ(n+α+β+1) n!) · 2^{α+β+1} / ((1 − x²) P_n'(x)²)`;
/// mapping to `[0, 1]` divides by `2^{α+β+1}`, the Gamma-function factor is 1
/// for the two supported parameter pairs, and `1 − x² = y (2 − y)`:
/// `w = 1 / (y (2 − y) (dP/dy)²)`.
///
/// Initial guesses: `x_k = cos θ_k`, `θ_k = (k + α/2 − 1/4) π / (n + (α + β + 1)/2)`,
/// the zeros of the leading term of the Darboux asymptotic formula, taken as
/// `y = 2 sin²(θ/2)` (or `2 cos²(θ/2)` for the reflected roots).
fn gauss_jacobi_nodes_01(n: usize, alpha: u32, beta: u32) -> Vec<Node01> {
    assert!(
        matches!((alpha, beta), (0, 0) | (1, 0)),
        "internal error: unsupported Jacobi parameters ({alpha}, {beta})"
    );
    let (a, b) = (f64::from(alpha), f64::from(beta));
    let big_n = n as f64 + 0.5 * (a + b + 1.0);
    let mut nodes = Vec::with_capacity(n);
    for k in 1..=n {
        let theta = (k as f64 + 0.5 * a - 0.25) * std::f64::consts::PI / big_n;
        let (s, c) = (0.5 * theta).sin_cos();
        let node = if theta <= std::f64::consts::FRAC_PI_2 {
            let (y, dp) = jacobi_root_y(n, a, b, 2.0 * s * s);
            Node01 {
                t: 1.0 - 0.5 * y,
                one_minus_t: 0.5 * y,
                weight: 1.0 / (y * (2.0 - y) * dp * dp),
            }
        } else {
            let (y, dp) = jacobi_root_y(n, b, a, 2.0 * c * c);
            Node01 {
                t: 0.5 * y,
                one_minus_t: 1.0 - 0.5 * y,
                weight: 1.0 / (y * (2.0 - y) * dp * dp),
            }
        };
        nodes.push(node);
    }
    // Guesses increase in θ, i.e. decrease in t.
    nodes.reverse();
    nodes
}

/// Gauss–Legendre nodes on `[0, 1]` with complements, exactly symmetric:
/// `t_{n−1−i} = 1 − t_i` bit for bit, the middle node (odd `n`) exactly `1/2`.
fn gauss_legendre_nodes_01(n: usize) -> Vec<Node01> {
    assert!(
        n >= 1,
        "gauss_legendre: the number of points n must be at least 1, got {n}"
    );
    let mut nodes = vec![
        Node01 {
            t: 0.0,
            one_minus_t: 0.0,
            weight: 0.0
        };
        n
    ];
    let half = n / 2;
    let big_n = n as f64 + 0.5;
    for k in 1..=half {
        // θ_k < π/2: root near x = 1 (t = 1); its mirror image is near t = 0.
        let theta = (k as f64 - 0.25) * std::f64::consts::PI / big_n;
        let s = (0.5 * theta).sin();
        let (y, dp) = jacobi_root_y(n, 0.0, 0.0, 2.0 * s * s);
        let (t_hi, t_lo) = (1.0 - 0.5 * y, 0.5 * y);
        let weight = 1.0 / (y * (2.0 - y) * dp * dp);
        nodes[n - k] = Node01 {
            t: t_hi,
            one_minus_t: t_lo,
            weight,
        };
        nodes[k - 1] = Node01 {
            t: t_lo,
            one_minus_t: t_hi,
            weight,
        };
    }
    if n % 2 == 1 {
        // Root x = 0 (y = 1) of the odd-degree Legendre polynomial.
        let (_, dp) = jacobi_eval_y(n, 0.0, 0.0, 1.0);
        nodes[half] = Node01 {
            t: 0.5,
            one_minus_t: 0.5,
            weight: 1.0 / (dp * dp),
        };
    }
    nodes
}

/// Gauss–Legendre rule with `n` points on `[0, 1]`:
/// `∫_0^1 g(x) dx ≈ Σ_i w_i g(x_i)`, exact for polynomials of degree `≤ 2n − 1`.
///
/// Returns `(nodes, weights)`, nodes in increasing order, weights positive and
/// summing to 1. The nodes are the zeros of `P_n(2x − 1)`, found by Newton's
/// method (started from the asymptotic guesses `2x − 1 = cos((k − 1/4)π/(n + 1/2))`)
/// on the Legendre three-term recurrence `k P_k = (2k − 1) s P_{k−1} − (k − 1) P_{k−2}` (`s = 2x − 1`); the
/// weights are `w_i = 1 / ((1 − s_i²) P_n'(s_i)²)`. Each root is iterated in its
/// distance to the nearer end point with the recurrence evaluated in
/// double-double arithmetic, so every node, including those close to 0, is
/// accurate to about an ulp *relative* to its own size, and the
/// rule is exactly symmetric (`x_{n−1−i} = 1 − x_i` bitwise, middle node
/// exactly 1/2 for odd `n`). Tested up to `n = 200`; the cost is `O(n²)`.
///
/// # Panics
///
/// If `n == 0` (a rule needs at least one point).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let nodes = gauss_legendre_nodes_01(n);
    (
        nodes.iter().map(|p| p.t).collect(),
        nodes.iter().map(|p| p.weight).collect(),
    )
}

/// Gauss–Jacobi rule with `n` points on `[0, 1]` for the weight `1 − x`:
/// `∫_0^1 (1 − x) g(x) dx ≈ Σ_i w_i g(x_i)`, exact for polynomials `g` of
/// degree `≤ 2n − 1`.
///
/// These are the Jacobi parameters `α = 1, β = 0` in the usual `[−1, 1]`
/// convention (weight `(1 − s)^α (1 + s)^β`, `s = 2x − 1`). Returns
/// `(nodes, weights)`, nodes increasing, weights positive and summing to
/// `∫_0^1 (1 − x) dx = 1/2`. Computed like [`gauss_legendre`] (Newton on the
/// Jacobi three-term recurrence, each root iterated in its distance to the
/// nearer end point).
///
/// The mirrored rule (nodes `1 − x_i`, same weights) integrates against the
/// weight `x`; [`TriangleRule::collapsed_gauss`] uses it for the Duffy
/// Jacobian.
///
/// # Panics
///
/// If `n == 0`.
pub fn gauss_jacobi_1_0(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(
        n >= 1,
        "gauss_jacobi_1_0: the number of points n must be at least 1, got {n}"
    );
    let nodes = gauss_jacobi_nodes_01(n, 1, 0);
    (
        nodes.iter().map(|p| p.t).collect(),
        nodes.iter().map(|p| p.weight).collect(),
    )
}

// ---------------------------------------------------------------------------
// Triangle rules
// ---------------------------------------------------------------------------

/// A quadrature rule on the reference triangle
/// `T = {(ξ, η) : ξ ≥ 0, η ≥ 0, ξ + η ≤ 1}`:
/// `∫_T f(ξ, η) dξ dη ≈ Σ_q weights[q] · f(points[q][0], points[q][1])`.
///
/// `points[q] = [ξ_q, η_q]`; for rules on `T` the weights sum to `1/2` (the
/// area of `T`). `degree` is the largest `d` such that all polynomials of total
/// degree `≤ d` are integrated exactly. Rules produced by [`TriangleRule::mapped`]
/// live on a sub-triangle instead (weights sum to its area).
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleRule {
    /// Quadrature points `[ξ, η]`.
    pub points: Vec<[f64; 2]>,
    /// Quadrature weights (same length as `points`).
    pub weights: Vec<f64>,
    /// Polynomial degree of exactness.
    pub degree: usize,
}

impl TriangleRule {
    /// Adds the 3-point orbit of the barycentric point `(a, a, 1 − 2a)`:
    /// `(a, a)`, `(1 − 2a, a)`, `(a, 1 − 2a)`, each with weight `w`.
    fn push_s21(&mut self, a: f64, w: f64) {
        let b = 1.0 - 2.0 * a;
        self.points.extend_from_slice(&[[a, a], [b, a], [a, b]]);
        self.weights.extend_from_slice(&[w, w, w]);
    }

    /// Adds the 6-point orbit of the barycentric point `(a, b, c)`
    /// (`a + b + c = 1`, all distinct), each point with weight `w`.
    fn push_s111(&mut self, a: f64, b: f64, c: f64, w: f64) {
        self.points
            .extend_from_slice(&[[a, b], [b, a], [a, c], [c, a], [b, c], [c, b]]);
        self.weights.extend_from_slice(&[w; 6]);
    }

    fn empty(degree: usize, capacity: usize) -> Self {
        TriangleRule {
            points: Vec::with_capacity(capacity),
            weights: Vec::with_capacity(capacity),
            degree,
        }
    }

    /// One-point centroid rule: `(1/3, 1/3)`, weight `1/2`. Degree 1.
    pub fn centroid() -> Self {
        TriangleRule {
            points: vec![[1.0 / 3.0, 1.0 / 3.0]],
            weights: vec![0.5],
            degree: 1,
        }
    }

    /// Three-point interior rule (Strang & Fix): the points
    /// `(1/6, 1/6)`, `(2/3, 1/6)`, `(1/6, 2/3)`, each with weight `1/6`.
    /// Degree 2.
    pub fn three_point() -> Self {
        let mut rule = Self::empty(2, 3);
        rule.push_s21(1.0 / 6.0, 1.0 / 6.0);
        rule
    }

    /// Fully symmetric six-point rule of degree 4 (Strang & Fix; Dunavant's
    /// degree-4 rule), two orbits `(a, a, 1 − 2a)` with the closed-form values
    /// (`r = √(95 − 22√10)`):
    ///
    /// ```text
    /// a± = 4/9 − √10/18 ± √10 r / 90,            (a+ ≈ 0.44594849, a− ≈ 0.09157621)
    /// w± = 1/12 ± (45 − √10) r / 7440,           (w+ ≈ 0.11169079, w− ≈ 0.05497587)
    /// ```
    ///
    /// obtained by solving the moment equations for `1, ξ², ξ³, ξ⁴` exactly
    /// (weights per point on the area-1/2 triangle).
    pub fn six_point() -> Self {
        let s10 = 10.0_f64.sqrt();
        let r = (95.0 - 22.0 * s10).sqrt();
        let base = 4.0 / 9.0 - s10 / 18.0;
        let da = s10 * r / 90.0;
        let dw = (45.0 - s10) * r / 7440.0;
        let mut rule = Self::empty(4, 6);
        rule.push_s21(base + da, 1.0 / 12.0 + dw);
        rule.push_s21(base - da, 1.0 / 12.0 - dw);
        rule
    }

    /// Radon's seven-point rule of degree 5: the centroid with weight `9/80`
    /// and two orbits `(a, a, 1 − 2a)` with
    ///
    /// ```text
    /// a∓ = (6 ∓ √15) / 21,   w∓ = (155 ∓ √15) / 2400.
    /// ```
    pub fn seven_point() -> Self {
        let s15 = 15.0_f64.sqrt();
        let mut rule = Self::empty(5, 7);
        rule.points.push([1.0 / 3.0, 1.0 / 3.0]);
        rule.weights.push(9.0 / 80.0);
        rule.push_s21((6.0 - s15) / 21.0, (155.0 - s15) / 2400.0);
        rule.push_s21((6.0 + s15) / 21.0, (155.0 + s15) / 2400.0);
        rule
    }

    /// Fully symmetric twelve-point rule of degree 6 (the configuration of
    /// Dunavant's degree-6 rule): two orbits `(a, a, 1 − 2a)` and one orbit of
    /// six points `(c₁, c₂, 1 − c₁ − c₂)`. The values below were obtained by
    /// solving the seven moment equations (for `1, ξ², ξ³, ξ⁴, ξ⁵, ξ⁶, ξ⁴η²`) to
    /// 60 digits and rounded to the nearest double; the unit tests verify
    /// exactness for all 28 monomials of degree `≤ 6`.
    pub fn twelve_point() -> Self {
        let mut rule = Self::empty(6, 12);
        rule.push_s21(0.063_089_014_491_502_23, 0.025_422_453_185_103_41);
        rule.push_s21(0.249_286_745_170_910_43, 0.058_393_137_863_189_684);
        rule.push_s111(
            0.053_145_049_844_816_945,
            0.310_352_451_033_784_4,
            0.636_502_499_121_398_7,
            0.041_425_537_809_186_785,
        );
        rule
    }

    /// Conical-product (collapsed, Duffy) Gauss rule with `n × n` points,
    /// degree `2n − 1`.
    ///
    /// The unit square is mapped onto `T` by
    ///
    /// ```text
    /// ξ = u (1 − v),   η = u v,   dξ dη = u du dv,
    /// ```
    ///
    /// which collapses the edge `u = 0` onto the vertex `(0, 0)`. The `u`
    /// direction uses `n`-point Gauss–Jacobi for the weight `u` (the Jacobian),
    /// the `v` direction `n`-point Gauss–Legendre; the monomial `ξ^a η^b`
    /// becomes `u^{a+b} · (1 − v)^a v^b`, so the rule is exact for
    /// `a + b ≤ 2n − 1`. All weights are positive and all points strictly
    /// inside `T`. Points are ordered with `v` varying fastest.
    ///
    /// This is the most economical product rule for smooth integrands. It is
    /// *not* meant for a `1/r` singularity at the collapsed vertex: there the
    /// integrand divided by the Gauss–Jacobi weight `u` still behaves like
    /// `1/u`; use [`duffy`](Self::duffy) for that case.
    ///
    /// # Panics
    ///
    /// If `n == 0`.
    pub fn collapsed_gauss(n: usize) -> Self {
        assert!(
            n >= 1,
            "TriangleRule::collapsed_gauss: n must be at least 1, got {n}"
        );
        // Weight (1 − y) rule mirrored (u = 1 − y) gives the weight u.
        let radial = gauss_jacobi_nodes_01(n, 1, 0);
        let angular = gauss_legendre_nodes_01(n);
        let mut rule = Self::empty(2 * n - 1, n * n);
        for pu in radial.iter().rev() {
            let u = pu.one_minus_t;
            for pv in &angular {
                rule.points.push([u * pv.one_minus_t, u * pv.t]);
                rule.weights.push(pu.weight * pv.weight);
            }
        }
        rule
    }

    /// Duffy rule for integrands with a `1/r` singularity at the vertex
    /// `(0, 0)`: `n × n` points, polynomial degree `2n − 2`.
    ///
    /// Same collapse as [`collapsed_gauss`](Self::collapsed_gauss),
    /// `ξ = u (1 − v)`, `η = u v`, `dξ dη = u du dv`, but with `n`-point
    /// Gauss–Legendre in *both* `u` and `v` and the Jacobian `u` kept in the
    /// weights (`w = w_u w_v u`). For `f = q(ξ, η) / r` with `r = √(ξ² + η²)`
    /// and `q` a polynomial,
    ///
    /// ```text
    /// f dξ dη = q(u (1 − v), u v) / √((1 − v)² + v²) du dv,
    /// ```
    ///
    /// which is a polynomial in `u` (integrated exactly if `deg q ≤ 2n − 1`) and
    /// analytic in `v`, so the rule converges exponentially in `n` where an
    /// ordinary rule converges only algebraically. For polynomials the degree
    /// is `2n − 2` (one less than [`collapsed_gauss`](Self::collapsed_gauss),
    /// which absorbs the Jacobian into a Gauss–Jacobi weight and therefore loses
    /// this property). All weights are positive and all points strictly inside
    /// `T`; `v` varies fastest. Use [`mapped`](Self::mapped) to move the
    /// singular vertex to `c₀`.
    ///
    /// # Panics
    ///
    /// If `n == 0`.
    pub fn duffy(n: usize) -> Self {
        assert!(n >= 1, "TriangleRule::duffy: n must be at least 1, got {n}");
        let gl = gauss_legendre_nodes_01(n);
        let mut rule = Self::empty(2 * n - 2, n * n);
        for pu in &gl {
            let u = pu.t;
            for pv in &gl {
                rule.points.push([u * pv.one_minus_t, u * pv.t]);
                rule.weights.push(pu.weight * pv.weight * u);
            }
        }
        rule
    }

    /// The cheapest built-in rule (fewest points) whose degree is at least `d`.
    ///
    /// | `d`      | rule                                   | points |
    /// |----------|----------------------------------------|--------|
    /// | 1        | [`centroid`](Self::centroid)           | 1      |
    /// | 2        | [`three_point`](Self::three_point)     | 3      |
    /// | 3        | [`collapsed_gauss(2)`](Self::collapsed_gauss) | 4 |
    /// | 4        | [`six_point`](Self::six_point)         | 6      |
    /// | 5        | [`seven_point`](Self::seven_point)     | 7      |
    /// | 6        | [`twelve_point`](Self::twelve_point)   | 12     |
    /// | 7..=40   | `collapsed_gauss(⌈(d+1)/2⌉)`           | `⌈(d+1)/2⌉²` |
    ///
    /// The returned rule's `degree` field is its true degree (may exceed `d`).
    ///
    /// # Errors
    ///
    /// [`QuadratureError::DegreeOutOfRange`] if `d` is not in
    /// `MIN_TRIANGLE_DEGREE..=MAX_TRIANGLE_DEGREE` (`1..=40`).
    pub fn with_degree(d: usize) -> Result<Self, QuadratureError> {
        match d {
            1 => Ok(Self::centroid()),
            2 => Ok(Self::three_point()),
            3 => Ok(Self::collapsed_gauss(2)),
            4 => Ok(Self::six_point()),
            5 => Ok(Self::seven_point()),
            6 => Ok(Self::twelve_point()),
            7..=MAX_TRIANGLE_DEGREE => Ok(Self::collapsed_gauss((d + 2) / 2)),
            _ => Err(QuadratureError::DegreeOutOfRange {
                degree: d,
                min: MIN_TRIANGLE_DEGREE,
                max: MAX_TRIANGLE_DEGREE,
            }),
        }
    }

    /// Number of quadrature points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// `true` if the rule has no points (never the case for built-in rules).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Sum of the weights: `1/2` on `T`, the area of the sub-triangle for a
    /// [`mapped`](Self::mapped) rule.
    pub fn weight_sum(&self) -> f64 {
        self.weights.iter().sum()
    }

    /// `Σ_q w_q f(ξ_q, η_q)`, the approximation of `∫ f(ξ, η) dξ dη` over the
    /// rule's triangle.
    pub fn integrate(&self, mut f: impl FnMut(f64, f64) -> f64) -> f64 {
        self.points
            .iter()
            .zip(&self.weights)
            .map(|(p, w)| w * f(p[0], p[1]))
            .sum()
    }

    /// The rule transported to the triangle with corners `c₀, c₁, c₂` (given in
    /// `(ξ, η)` coordinates) by the affine map
    ///
    /// ```text
    /// x(ξ, η) = c₀ + ξ (c₁ − c₀) + η (c₂ − c₀),
    /// ```
    ///
    /// with weights multiplied by `|det J| = |(c₁ − c₀) × (c₂ − c₀)|`, the ratio
    /// of the sub-triangle's area to `|T| = 1/2`. The degree is unchanged; the
    /// corners may have either orientation. Typical use: adaptive splitting of
    /// `T` (e.g. into four midpoint sub-triangles), or placing the collapsed
    /// vertex of [`collapsed_gauss`](Self::collapsed_gauss) at `c₀`.
    ///
    /// A degenerate (zero-area) triangle gives all-zero weights, and non-finite
    /// corners give non-finite points and weights; neither is checked.
    pub fn mapped(&self, corners: [[f64; 2]; 3]) -> TriangleRule {
        let [c0, c1, c2] = corners;
        let e1 = [c1[0] - c0[0], c1[1] - c0[1]];
        let e2 = [c2[0] - c0[0], c2[1] - c0[1]];
        let jac = (e1[0] * e2[1] - e1[1] * e2[0]).abs();
        TriangleRule {
            points: self
                .points
                .iter()
                .map(|&[xi, eta]| {
                    [
                        c0[0] + xi * e1[0] + eta * e2[0],
                        c0[1] + xi * e1[1] + eta * e2[1],
                    ]
                })
                .collect(),
            weights: self.weights.iter().map(|w| w * jac).collect(),
            degree: self.degree,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫_T ξ^a η^b = a! b! / (a + b + 2)! = 1 / ((a+b+1)(a+b+2) binom(a+b, a))`,
    /// with the binomial coefficient computed exactly in integers (a single
    /// rounding at the end).
    fn triangle_moment(a: usize, b: usize) -> f64 {
        let n = a + b;
        let mut binom: u128 = 1;
        for i in 0..a.min(b) {
            binom = binom * (n - i) as u128 / (i + 1) as u128;
        }
        1.0 / (((n + 1) * (n + 2)) as f64 * binom as f64)
    }

    fn monomial_rel_error(rule: &TriangleRule, a: usize, b: usize) -> f64 {
        let q = rule.integrate(|x, y| x.powi(a as i32) * y.powi(b as i32));
        let exact = triangle_moment(a, b);
        ((q - exact) / exact).abs()
    }

    /// Max relative error over all monomials of total degree exactly `d`.
    fn max_error_at_degree(rule: &TriangleRule, d: usize) -> f64 {
        (0..=d)
            .map(|a| monomial_rel_error(rule, a, d - a))
            .fold(0.0, f64::max)
    }

    /// Checks exactness up to `rule.degree` (returns the max relative monomial
    /// error), positive weights, points strictly inside, weight sum 1/2.
    fn check_rule(name: &str, rule: &TriangleRule) -> f64 {
        assert_eq!(rule.points.len(), rule.weights.len(), "{name}");
        assert!(!rule.is_empty(), "{name}");
        let mut max_err: f64 = 0.0;
        for d in 0..=rule.degree {
            max_err = max_err.max(max_error_at_degree(rule, d));
        }
        assert!(
            max_err < 1e-13,
            "{name}: max monomial error {max_err:e} up to degree {}",
            rule.degree
        );
        for (&[x, y], &w) in rule.points.iter().zip(&rule.weights) {
            assert!(w > 0.0, "{name}: non-positive weight {w}");
            assert!(
                x > 0.0 && y > 0.0 && x + y < 1.0,
                "{name}: point ({x}, {y}) not strictly inside T"
            );
        }
        assert!((rule.weight_sum() - 0.5).abs() < 1e-15, "{name}");
        max_err
    }

    /// Non-exactness witness for a *product* rule whose points have radial
    /// coordinate `u = ξ + η` in `{u_i}`: `p(ξ, η) = π(ξ + η)²` with
    /// `π(u) = Π_i (u − u_i)` has total degree `2n`, is non-negative, and
    /// vanishes at every quadrature point, while `∫_T p = ∫_0^1 u π(u)² du > 0`.
    /// The integral is computed with an (n + 2)-point Gauss–Legendre rule
    /// (exact for this degree-(2n + 1) integrand; all terms non-negative, so no
    /// cancellation). Returns (quadrature value, exact value).
    fn product_rule_defect(rule: &TriangleRule, radial: &[f64]) -> (f64, f64) {
        let n = radial.len();
        let p = |u: f64| radial.iter().map(|ui| u - ui).product::<f64>().powi(2);
        let q = rule.integrate(|x, y| p(x + y));
        let (gx, gw) = gauss_legendre(n + 2);
        let exact: f64 = gx.iter().zip(&gw).map(|(u, w)| w * u * p(*u)).sum();
        (q, exact)
    }

    #[test]
    fn triangle_moment_reference_values() {
        assert_eq!(triangle_moment(0, 0), 0.5);
        assert_eq!(triangle_moment(1, 0), 1.0 / 6.0);
        assert_eq!(triangle_moment(1, 1), 1.0 / 24.0);
        assert_eq!(triangle_moment(2, 0), 1.0 / 12.0);
        // 3! 2! / 7! = 12 / 5040
        assert!((triangle_moment(3, 2) - 12.0 / 5040.0).abs() < 1e-18);
    }

    #[test]
    fn builtin_rules_exact_to_stated_degree_and_tight() {
        let rules = [
            ("centroid", TriangleRule::centroid(), 1, 1),
            ("three_point", TriangleRule::three_point(), 2, 3),
            ("six_point", TriangleRule::six_point(), 4, 6),
            ("seven_point", TriangleRule::seven_point(), 5, 7),
            ("twelve_point", TriangleRule::twelve_point(), 6, 12),
        ];
        for (name, rule, degree, len) in rules {
            assert_eq!(rule.degree, degree, "{name}");
            assert_eq!(rule.len(), len, "{name}");
            let err = check_rule(name, &rule);
            let above = max_error_at_degree(&rule, degree + 1);
            eprintln!(
                "{name}: degree {degree}, max monomial rel. error {err:.2e}, \
                 at degree {}: {above:.2e}",
                degree + 1
            );
            assert!(above > 1e-6, "{name}: also exact at degree {}", degree + 1);
        }
    }

    #[test]
    fn collapsed_gauss_exact_to_degree_2n_minus_1_and_tight() {
        let mut worst: f64 = 0.0;
        for n in 1..=21 {
            let rule = TriangleRule::collapsed_gauss(n);
            assert_eq!(rule.degree, 2 * n - 1);
            assert_eq!(rule.len(), n * n);
            let err = check_rule(&format!("collapsed_gauss({n})"), &rule);
            worst = worst.max(err);
            // Radial nodes: u = 1 − (Gauss–Jacobi (1,0) node).
            let radial: Vec<f64> = gauss_jacobi_1_0(n).0.iter().map(|x| 1.0 - x).collect();
            // π(ξ + η)² has degree 2n = degree + 1: the stated degree is tight.
            let (q, exact) = product_rule_defect(&rule, &radial);
            assert!(
                exact > 0.0 && q.abs() < 1e-10 * exact,
                "n = {n}: {q:e} vs {exact:e}"
            );
        }
        eprintln!("collapsed_gauss(1..=21): max monomial rel. error {worst:.2e}");
        // Moderate n: the defect is visible directly on monomials too.
        for n in 1..=6 {
            let rule = TriangleRule::collapsed_gauss(n);
            assert!(max_error_at_degree(&rule, 2 * n) > 1e-8, "n = {n}");
        }
    }

    #[test]
    fn duffy_exact_to_degree_2n_minus_2_and_tight() {
        let mut worst: f64 = 0.0;
        for n in 1..=21 {
            let rule = TriangleRule::duffy(n);
            assert_eq!(rule.degree, 2 * n - 2);
            assert_eq!(rule.len(), n * n);
            let err = check_rule(&format!("duffy({n})"), &rule);
            worst = worst.max(err);
            // Not exact at degree 2n (witness π(ξ + η)², all n).
            let (q, exact) = product_rule_defect(&rule, &gauss_legendre(n).0);
            assert!(
                exact > 0.0 && q.abs() < 1e-10 * exact,
                "n = {n}: {q:e} vs {exact:e}"
            );
            // Not exact at degree 2n − 1: for p = (ξ + η)^{2n−1} the radial
            // integrand is u^{2n}, integrated by n-point Gauss–Legendre with the
            // known defect (n!)^4 / ((2n + 1) ((2n)!)^2) (the v-integral is 1).
            // Measurable above rounding for n ≤ 10.
            if n <= 10 {
                let fact = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
                let predicted = fact(n).powi(4) / ((2 * n + 1) as f64 * fact(2 * n).powi(2));
                let q = rule.integrate(|x, y| (x + y).powi(2 * n as i32 - 1));
                let defect = 1.0 / (2 * n + 1) as f64 - q;
                let rel = ((defect - predicted) / predicted).abs();
                assert!(
                    rel < 1e-3,
                    "n = {n}: defect {defect:e}, predicted {predicted:e}"
                );
            }
        }
        eprintln!("duffy(1..=21): max monomial rel. error {worst:.2e}");
    }

    #[test]
    fn with_degree_picks_an_exact_rule_for_every_supported_degree() {
        let mut prev_len = 0;
        for d in MIN_TRIANGLE_DEGREE..=MAX_TRIANGLE_DEGREE {
            let rule = TriangleRule::with_degree(d).unwrap();
            assert!(rule.degree >= d, "d = {d}: got degree {}", rule.degree);
            assert!(rule.len() >= prev_len, "cost must not decrease with d");
            prev_len = rule.len();
            for dd in 0..=d {
                let err = max_error_at_degree(&rule, dd);
                assert!(err < 1e-13, "with_degree({d}), degree {dd}: error {err:e}");
            }
        }
        assert_eq!(TriangleRule::with_degree(3).unwrap().len(), 4);
        assert_eq!(TriangleRule::with_degree(6).unwrap().len(), 12);
        assert_eq!(TriangleRule::with_degree(7).unwrap().len(), 16);
        assert_eq!(TriangleRule::with_degree(40).unwrap().len(), 441);
    }

    #[test]
    fn with_degree_rejects_out_of_range() {
        for d in [0, 41, 1000] {
            let err = TriangleRule::with_degree(d).unwrap_err();
            assert_eq!(
                err,
                QuadratureError::DegreeOutOfRange {
                    degree: d,
                    min: 1,
                    max: 40
                }
            );
            let msg = err.to_string();
            assert!(
                msg.contains(&d.to_string()) && msg.contains("1..=40"),
                "{msg}"
            );
        }
    }

    #[test]
    fn closed_form_rules_match_published_decimals() {
        // Dunavant (1985) degree-4 values (barycentric a and area-1 weights).
        let r = TriangleRule::six_point();
        assert!((r.points[0][0] - 0.445_948_490_915_965).abs() < 1e-15);
        assert!((r.points[3][0] - 0.091_576_213_509_771).abs() < 1e-15);
        assert!((2.0 * r.weights[0] - 0.223_381_589_678_011).abs() < 1e-15);
        assert!((2.0 * r.weights[3] - 0.109_951_743_655_322).abs() < 1e-15);
        let r = TriangleRule::seven_point();
        assert!((r.points[1][0] - 0.101_286_507_323_456).abs() < 1e-15);
        assert!((2.0 * r.weights[1] - 0.125_939_180_544_827).abs() < 1e-15);
        assert!((2.0 * r.weights[4] - 0.132_394_152_788_506).abs() < 1e-15);
    }

    #[test]
    fn gauss_legendre_small_n_closed_forms() {
        let close = |a: f64, b: f64| (a - b).abs() <= 4e-16 * b.abs();
        let (x, w) = gauss_legendre(1);
        assert_eq!((x, w), (vec![0.5], vec![1.0]));
        let (x, w) = gauss_legendre(2);
        let d = 3.0_f64.sqrt() / 6.0;
        assert!(close(x[0], 0.5 - d) && close(x[1], 0.5 + d), "{x:?}");
        assert!(close(w[0], 0.5) && close(w[1], 0.5), "{w:?}");
        let (x, w) = gauss_legendre(3);
        let d = 15.0_f64.sqrt() / 10.0;
        assert!(
            close(x[0], 0.5 - d) && x[1] == 0.5 && close(x[2], 0.5 + d),
            "{x:?}"
        );
        assert!(close(w[0], 5.0 / 18.0) && close(w[1], 8.0 / 18.0), "{w:?}");
        assert_eq!(w[0], w[2]);
    }

    #[test]
    fn gauss_legendre_exact_for_degree_2n_minus_1() {
        let mut worst: f64 = 0.0;
        for n in 1..=64 {
            let (x, w) = gauss_legendre(n);
            assert_eq!(x.len(), n);
            for k in 0..=(2 * n - 1) {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = 1.0 / (k as f64 + 1.0);
                let err = ((q - exact) / exact).abs();
                worst = worst.max(err);
                assert!(err < 1e-13, "n = {n}, k = {k}: error {err:e}");
            }
            if n <= 8 {
                // Gauss error formula on [0, 1] for x^{2n}:
                // ∫ x^{2n} − Q = (n!)^4 / ((2n + 1) ((2n)!)^2).
                let fact = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
                let predicted = fact(n).powi(4) / ((2 * n + 1) as f64 * fact(2 * n).powi(2));
                let q: f64 = x
                    .iter()
                    .zip(&w)
                    .map(|(x, w)| w * x.powi(2 * n as i32))
                    .sum();
                let defect = 1.0 / (2 * n + 1) as f64 - q;
                let rel = ((defect - predicted) / predicted).abs();
                assert!(
                    rel < 1e-4,
                    "n = {n}: defect {defect:e}, predicted {predicted:e}"
                );
            }
        }
        eprintln!("gauss_legendre(1..=64): max rel. error of x^k moments {worst:.2e}");
    }

    /// Legendre polynomials on [0, 1] (argument 2x − 1), all degrees ≤ kmax.
    fn shifted_legendre(x: f64, kmax: usize) -> Vec<f64> {
        let s = 2.0 * x - 1.0;
        let mut p = vec![1.0, s];
        for k in 2..=kmax {
            let kf = k as f64;
            let next = ((2.0 * kf - 1.0) * s * p[k - 1] - (kf - 1.0) * p[k - 2]) / kf;
            p.push(next);
        }
        p.truncate(kmax + 1);
        p
    }

    #[test]
    fn gauss_legendre_discrete_orthogonality_n64() {
        // Σ w P_j P_k = δ_jk / (2k + 1) for j + k ≤ 2n − 1: a well-conditioned
        // test of all nodes and weights at once.
        let n = 64;
        let (x, w) = gauss_legendre(n);
        let vals: Vec<Vec<f64>> = x.iter().map(|&x| shifted_legendre(x, n)).collect();
        let mut worst: f64 = 0.0;
        for j in 0..n {
            for k in 0..n {
                let q: f64 = vals.iter().zip(&w).map(|(p, w)| w * p[j] * p[k]).sum();
                let exact = if j == k {
                    1.0 / (2.0 * k as f64 + 1.0)
                } else {
                    0.0
                };
                worst = worst.max((q - exact).abs());
            }
        }
        eprintln!("gauss_legendre(64): max orthogonality defect {worst:.2e}");
        assert!(worst < 1e-14, "{worst:e}");
    }

    #[test]
    fn gauss_legendre_structure_large_n() {
        for n in (65..=200).step_by(5) {
            let (x, w) = gauss_legendre(n);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14, "n = {n}");
            assert!(x[0] > 0.0 && x[n - 1] < 1.0);
            for i in 0..n {
                assert!(w[i] > 0.0);
                if i < n / 2 {
                    assert_eq!(x[n - 1 - i], 1.0 - x[i], "symmetry n = {n}, i = {i}");
                }
                if i > 0 {
                    assert!(x[i] > x[i - 1], "nodes not increasing: n = {n}, i = {i}");
                }
            }
            // A few moments, including high degree ones.
            for k in [1, 10, 2 * n - 1] {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = 1.0 / (k as f64 + 1.0);
                assert!(((q - exact) / exact).abs() < 1e-13, "n = {n}, k = {k}");
            }
        }
    }

    #[test]
    // The references are quoted to 19-20 digits as computed; parsing rounds
    // them to the nearest double.
    #[allow(clippy::excessive_precision)]
    fn end_nodes_match_high_precision_references() {
        // References: 40-digit roots of P_64(2x − 1) and P_30^{(1,0)}(2x − 1)
        // (mpmath), weights from the same formulas in extended precision.
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        let (x, w) = gauss_legendre(64);
        let (x_gl, w_gl) = (x[0], w[0]);
        let (x, w) = gauss_jacobi_1_0(30);
        let nodes = gauss_jacobi_nodes_01(30, 1, 0);
        let errors = [
            ("GL64 x[0]", rel(x_gl, 3.474_791_321_139_302_715e-4)),
            ("GL64 w[0]", rel(w_gl, 8.916_403_608_482_164_736e-4)),
            ("GJ30 x[0]", rel(x[0], 1.503_977_326_638_774_097e-3)),
            ("GJ30 w[0]", rel(w[0], 3.851_953_763_338_571_166e-3)),
            ("GJ30 x[29]", rel(x[29], 0.996_185_409_253_289_614_6)),
            (
                "GJ30 1-x[29]",
                rel(nodes[29].one_minus_t, 3.814_590_746_710_385_397e-3),
            ),
            ("GJ30 w[29]", rel(w[29], 2.440_769_324_253_499_180e-5)),
        ];
        for (name, err) in errors {
            eprintln!("{name}: relative error {err:.2e}");
            assert!(err < 5e-16, "{name}: relative error {err:e}");
        }
    }

    #[test]
    fn gauss_jacobi_exact_for_degree_2n_minus_1() {
        let mut worst: f64 = 0.0;
        for n in 1..=64 {
            let (x, w) = gauss_jacobi_1_0(n);
            assert_eq!(x.len(), n);
            assert!((w.iter().sum::<f64>() - 0.5).abs() < 1e-15);
            for i in 0..n {
                assert!(w[i] > 0.0 && x[i] > 0.0 && x[i] < 1.0);
                if i > 0 {
                    assert!(x[i] > x[i - 1]);
                }
            }
            // ∫_0^1 (1 − x) x^k dx = 1 / ((k + 1)(k + 2)).
            let moment = |k: usize| {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = 1.0 / ((k as f64 + 1.0) * (k as f64 + 2.0));
                ((q - exact) / exact).abs()
            };
            for k in 0..=(2 * n - 1) {
                let err = moment(k);
                worst = worst.max(err);
                assert!(err < 1e-13, "n = {n}, k = {k}: error {err:e}");
            }
            // Not exact at degree 2n: g = π(x)² (π the node polynomial)
            // vanishes at every node but ∫ (1 − x) g > 0 (computed with the
            // (n + 1)-point rule, exact for degree 2n + 1, all terms ≥ 0).
            let g = |t: f64| x.iter().map(|xi| t - xi).product::<f64>().powi(2);
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * g(*x)).sum();
            let (x1, w1) = gauss_jacobi_1_0(n + 1);
            let exact: f64 = x1.iter().zip(&w1).map(|(x, w)| w * g(*x)).sum();
            assert!(
                exact > 0.0 && q.abs() < 1e-10 * exact,
                "n = {n}: {q:e} vs {exact:e}"
            );
            if n <= 6 {
                assert!(moment(2 * n) > 1e-8, "n = {n}: exact at 2n");
            }
        }
        eprintln!("gauss_jacobi_1_0(1..=64): max rel. moment error {worst:.2e}");
        // n = 1: node 1/3, weight 1/2.
        let (x, w) = gauss_jacobi_1_0(1);
        assert!((x[0] - 1.0 / 3.0).abs() < 1e-16 && (w[0] - 0.5).abs() < 1e-16);
    }

    #[test]
    fn gauss_jacobi_structure_large_n() {
        for n in (65..=200).step_by(5) {
            let (x, w) = gauss_jacobi_1_0(n);
            assert!((w.iter().sum::<f64>() - 0.5).abs() < 1e-14);
            assert!(x.windows(2).all(|p| p[1] > p[0]) && x[0] > 0.0 && x[n - 1] < 1.0);
            let k = 2 * n - 1;
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
            let exact = 1.0 / ((k as f64 + 1.0) * (k as f64 + 2.0));
            assert!(((q - exact) / exact).abs() < 1e-12);
        }
    }

    #[test]
    #[should_panic(expected = "at least 1")]
    fn gauss_legendre_zero_points_panics() {
        let _ = gauss_legendre(0);
    }

    #[test]
    #[should_panic(expected = "at least 1")]
    fn collapsed_gauss_zero_panics() {
        let _ = TriangleRule::collapsed_gauss(0);
    }

    /// The four midpoint sub-triangles of T (the middle one with reversed
    /// orientation).
    fn midpoint_split() -> [[[f64; 2]; 3]; 4] {
        [
            [[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]],
            [[0.5, 0.0], [1.0, 0.0], [0.5, 0.5]],
            [[0.0, 0.5], [0.5, 0.5], [0.0, 1.0]],
            [[0.5, 0.0], [0.0, 0.5], [0.5, 0.5]],
        ]
    }

    #[test]
    fn mapped_rules_on_midpoint_split_reproduce_polynomial_integrals() {
        // p(ξ, η) = 3 − 2ξ + 5 ξ η² − ξ³ η + 7 η⁴ + ξ^5 (degree 5).
        let p = |x: f64, y: f64| {
            3.0 - 2.0 * x + 5.0 * x * y * y - x.powi(3) * y + 7.0 * y.powi(4) + x.powi(5)
        };
        let exact = 3.0 * triangle_moment(0, 0) - 2.0 * triangle_moment(1, 0)
            + 5.0 * triangle_moment(1, 2)
            - triangle_moment(3, 1)
            + 7.0 * triangle_moment(0, 4)
            + triangle_moment(5, 0);
        for rule in [
            TriangleRule::seven_point(),
            TriangleRule::twelve_point(),
            TriangleRule::collapsed_gauss(3),
        ] {
            let mut total = 0.0;
            for corners in midpoint_split() {
                let sub = rule.mapped(corners);
                assert_eq!(sub.degree, rule.degree);
                assert!((sub.weight_sum() - 0.125).abs() < 1e-16);
                for &[x, y] in &sub.points {
                    assert!(x > 0.0 && y > 0.0 && x + y < 1.0);
                }
                total += sub.integrate(p);
            }
            let err = ((total - exact) / exact).abs();
            assert!(err < 1e-14, "degree {}: error {err:e}", rule.degree);
        }
    }

    #[test]
    fn mapped_identity_and_arbitrary_triangle() {
        let rule = TriangleRule::collapsed_gauss(4);
        let same = rule.mapped([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert_eq!(same, rule);
        // Triangle with corners (1,1), (3,2), (0,4): area 3.5; ∫ x dA = area · mean(x).
        let sub = rule.mapped([[1.0, 1.0], [3.0, 2.0], [0.0, 4.0]]);
        assert!((sub.weight_sum() - 3.5).abs() < 1e-14);
        let ix = sub.integrate(|x, _| x);
        assert!((ix - 3.5 * 4.0 / 3.0).abs() < 1e-13);
        // Degenerate triangle: zero weights.
        let flat = rule.mapped([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert!(flat.weights.iter().all(|&w| w == 0.0));
    }

    #[test]
    fn duffy_handles_one_over_r_vertex_singularity() {
        // ∫_T 1/√(ξ² + η²) = √2 ln(1 + √2): in Duffy coordinates the integrand
        // times the Jacobian is 1/√((1 − v)² + v²), analytic on [0, 1] with
        // poles at v = 1/2 ± i/2, so the error decays like (1 + √2)^(−2n).
        let exact = 2.0_f64.sqrt() * (1.0 + 2.0_f64.sqrt()).ln();
        let mut errors = Vec::new();
        for n in [4, 8, 12, 20] {
            let q = TriangleRule::duffy(n).integrate(|x, y| 1.0 / x.hypot(y));
            errors.push(((q - exact) / exact).abs());
        }
        eprintln!("duffy(4, 8, 12, 20) on 1/r: relative errors {errors:?}");
        assert!(errors[3] < 1e-14, "{errors:?}");
        assert!(errors[0] > errors[1] && errors[1] > errors[2]);
        // Same singularity for an ordinary rule of comparable cost: far worse.
        let q = TriangleRule::collapsed_gauss(20).integrate(|x, y| 1.0 / x.hypot(y));
        assert!(((q - exact) / exact).abs() > 1e-6);
        // Singularity at the vertex (1, 0): put the collapsed corner there.
        // ∫_T 1/|x − (1, 0)| = ln(1 + √2) (45° corner, opposite edge at distance 1).
        let exact = (1.0 + 2.0_f64.sqrt()).ln();
        let moved = TriangleRule::duffy(20).mapped([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]);
        let q = moved.integrate(|x, y| 1.0 / (x - 1.0).hypot(y));
        assert!(((q - exact) / exact).abs() < 1e-14, "{q} vs {exact}");
    }

    #[test]
    #[should_panic(expected = "at least 1")]
    fn duffy_zero_panics() {
        let _ = TriangleRule::duffy(0);
    }
}
