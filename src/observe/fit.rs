//! Power-law fits `y = a x^b` with a confidence interval of the exponent (e.g. a frequency or
//! a deformation against the capillary number over a sweep).
//!
//! # Method
//!
//! Ordinary least squares of `Y = ln y` on `X = ln x`, `Y = ln a + b X`, with `n` points:
//!
//! ```text
//! S_XX = sum (X_i - Xm)^2,   S_XY = sum (X_i - Xm)(Y_i - Ym),   b = S_XY / S_XX,
//! ln a = Ym - b Xm,   e_i = Y_i - ln a - b X_i,   s^2 = sum e_i^2 / (n - 2),
//! se(b) = sqrt(s^2 / S_XX),   b +- t_{0.975, n-2} se(b),   R^2 = 1 - sum e_i^2 / S_YY,
//! ```
//!
//! (`Xm`, `Ym` the means; sums over centred values, two passes, so that the rounding error is
//! that of the data, about 1e-15 relative for exact power-law data). The interval is the
//! 95 % one of Student's t with `n - 2` degrees of freedom, i.e. it assumes independent
//! normal errors of `ln y` with a common variance. `R^2` is that of the log fit; it is 1
//! when `S_YY = 0` (all `y` equal, fitted exactly by `b = 0`).
//!
//! # Student's t
//!
//! The upper tail `P(T > t) = I_z(nu/2, 1/2) / 2`, `z = nu / (nu + t^2)`, is the regularised
//! incomplete beta function, evaluated by its continued fraction
//!
//! ```text
//! I_z(a, b) = z^a (1 - z)^b / (a B(a, b)) / (1 + d_1 / (1 + d_2 / (1 + ...))),
//! d_{2m+1} = -(a + m)(a + b + m) z / ((a + 2m)(a + 2m + 1)),
//! d_{2m}   = m (b - m) z / ((a + 2m - 1)(a + 2m)),
//! ```
//!
//! (modified Lentz evaluation) where `z <= 1/2` (`t^2 >= nu`), and through
//! `I_z(a, b) = 1 - I_{1-z}(b, a)` where `1 - z = t^2/(nu + t^2) < 1/2`, both `z`, `1 - z`
//! and their logarithms formed directly. (The usual switch at `z = (a + 1)/(a + b + 2)`
//! keeps the fraction in `z` for `z` near 1 at large `nu`, where it cancels: 1e-7 error in
//! the quantile at `nu = 1e10`.)
//! `ln B(nu/2, 1/2) = ln Gamma(1/2) + ln Gamma(a) - ln Gamma(a + 1/2)`: the difference of
//! log-gammas comes from Stirling's series written as a difference (no cancellation of the
//! large terms at large `nu`) for `a >= 16`, and from the recurrence `Gamma(x + 1) = x
//! Gamma(x)` below. The quantile inverts the tail by bisection to the resolution of `f64`.
//! Measured: tails within 8.5e-15 relative of the closed forms for `nu` = 1, 2, 4 over
//! `t` in `[1e-3, 1e4]`; quantiles within 1e-13 relative of the closed forms, and within
//! 1.5e-14 of the Cornish-Fisher expansion from `nu = 1e4` to `1e14`.

use thiserror::Error;

/// Result of [`power_law`]: `y = a x^b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLawFit {
    /// Prefactor `a = exp(ln a)`.
    pub a: f64,
    /// Exponent `b`.
    pub b: f64,
    /// Standard error of `b`, `sqrt(s^2 / S_XX)`.
    pub b_std_error: f64,
    /// 95 % confidence interval of `b`, `b -+ t_{0.975, n-2} se(b)`.
    pub b_ci95: (f64, f64),
    /// Number of points.
    pub n: usize,
    /// Coefficient of determination of the log fit.
    pub r_squared: f64,
}

/// Why a fit could not be made.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum FitError {
    #[error("x has {x} values and y has {y}")]
    LengthMismatch { x: usize, y: usize },
    #[error("{0} point(s): a fit with an error estimate needs at least 3")]
    TooFewPoints(usize),
    #[error("point {index} (x = {x}, y = {y}) is not finite and positive")]
    NotPositive { index: usize, x: f64, y: f64 },
    #[error("all x are equal ({0}): the exponent is undetermined")]
    AllXEqual(f64),
}

/// Least-squares fit of `ln y = ln a + b ln x` (module documentation).
pub fn power_law(x: &[f64], y: &[f64]) -> Result<PowerLawFit, FitError> {
    if x.len() != y.len() {
        return Err(FitError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    let n = x.len();
    if n < 3 {
        return Err(FitError::TooFewPoints(n));
    }
    let good = |v: f64| v.is_finite() && v > 0.0;
    if let Some(index) = (0..n).find(|&i| !good(x[i]) || !good(y[i])) {
        return Err(FitError::NotPositive {
            index,
            x: x[index],
            y: y[index],
        });
    }
    if x.iter().all(|&v| v == x[0]) {
        return Err(FitError::AllXEqual(x[0]));
    }
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let nf = n as f64;
    let xm = lx.iter().sum::<f64>() / nf;
    let ym = ly.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (u, v) in lx.iter().zip(&ly) {
        sxx += (u - xm) * (u - xm);
        sxy += (u - xm) * (v - ym);
        syy += (v - ym) * (v - ym);
    }
    let b = sxy / sxx;
    let ln_a = ym - b * xm;
    // Residuals about the centred line (the same as about ln a + b X, with less rounding).
    let sse: f64 = lx
        .iter()
        .zip(&ly)
        .map(|(u, v)| {
            let e = (v - ym) - b * (u - xm);
            e * e
        })
        .sum();
    let se = (sse / (nf - 2.0) / sxx).sqrt();
    let half = student_t_quantile(0.975, nf - 2.0) * se;
    let r_squared = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    Ok(PowerLawFit {
        a: ln_a.exp(),
        b,
        b_std_error: se,
        b_ci95: (b - half, b + half),
        n,
        r_squared,
    })
}

/// `P(T <= t)` for Student's t with `dof > 0` degrees of freedom (NaN for a NaN `t` or
/// `dof <= 0`).
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    if t.is_nan() || dof.is_nan() || dof <= 0.0 {
        return f64::NAN;
    }
    let tail = upper_tail(t.abs(), dof);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The `p`-quantile of Student's t with `dof > 0` degrees of freedom, `0 < p < 1` (NaN
/// otherwise): `t` with `P(T <= t) = p`, by bisection of the tail.
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    if p.is_nan() || p <= 0.0 || p >= 1.0 || dof.is_nan() || dof <= 0.0 {
        return f64::NAN;
    }
    if p == 0.5 {
        return 0.0;
    }
    // Solve the tail equation on the side where it is small (no cancellation in 1 - p).
    let q = if p > 0.5 { 1.0 - p } else { p };
    let mut hi = 1.0;
    while upper_tail(hi, dof) > q {
        hi *= 2.0;
        if !hi.is_finite() {
            return f64::NAN;
        }
    }
    let mut lo = 0.0;
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if upper_tail(mid, dof) > q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = 0.5 * (lo + hi);
    if p > 0.5 {
        t
    } else {
        -t
    }
}

/// `P(T > t)` for `t >= 0`: `I_z(nu/2, 1/2) / 2`, `z = nu/(nu + t^2)`.
fn upper_tail(t: f64, dof: f64) -> f64 {
    if t == f64::INFINITY {
        return 0.0;
    }
    let t2 = t * t;
    if t2 == 0.0 {
        return 0.5;
    }
    let arg = Beta {
        z: dof / (dof + t2),
        w: t2 / (dof + t2),
        // ln z = -ln(1 + t^2/nu), ln w = -ln(1 + nu/t^2): accurate when z or w is near 1.
        ln_z: -(t2 / dof).ln_1p(),
        ln_w: -(dof / t2).ln_1p(),
    };
    0.5 * arg.regularised(0.5 * dof, 0.5, ln_beta_half(0.5 * dof))
}

/// The argument `z` of an incomplete beta function with `w = 1 - z` and both logarithms,
/// each formed without cancellation.
struct Beta {
    z: f64,
    w: f64,
    ln_z: f64,
    ln_w: f64,
}

impl Beta {
    /// `I_z(a, b)` with `ln_b = ln B(a, b)`.
    fn regularised(&self, a: f64, b: f64, ln_b: f64) -> f64 {
        if self.z <= 0.0 {
            return 0.0;
        }
        if self.w <= 0.0 {
            return 1.0;
        }
        let front = (a * self.ln_z + b * self.ln_w - ln_b).exp();
        if self.z <= self.w {
            front / a / beta_fraction(self.z, a, b)
        } else {
            1.0 - front / b / beta_fraction(self.w, b, a)
        }
    }
}

/// `1 + d_1/(1 + d_2/(1 + ...))` by the modified Lentz method, to a relative change of the
/// last factor below 1e-16.
fn beta_fraction(z: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (mut f, mut c, mut d) = (1.0f64, 1.0f64, 0.0f64);
    for j in 1..200_000usize {
        let m = (j / 2) as f64;
        let coef = if j % 2 == 1 {
            -(a + m) * (a + b + m) * z / ((a + 2.0 * m) * (a + 2.0 * m + 1.0))
        } else {
            m * (b - m) * z / ((a + 2.0 * m - 1.0) * (a + 2.0 * m))
        };
        d = 1.0 + coef * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + coef / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            return f;
        }
    }
    f
}

/// `ln B(a, 1/2) = ln Gamma(1/2) + ln Gamma(a) - ln Gamma(a + 1/2)`, `a > 0`.
fn ln_beta_half(a: f64) -> f64 {
    0.5 * std::f64::consts::PI.ln() + ln_gamma_ratio_half(a)
}

/// `ln Gamma(a) - ln Gamma(a + 1/2)`, `a > 0`: Stirling's series as a difference for
/// `a >= 16` (truncation below 1e-16), upward recurrence below.
fn ln_gamma_ratio_half(a: f64) -> f64 {
    let mut x = a;
    let mut acc = 0.0;
    // Gamma(x + 1) = x Gamma(x): D(x) = D(x + 1) + ln((x + 1/2) / x).
    while x < 16.0 {
        acc += ((x + 0.5) / x).ln();
        x += 1.0;
    }
    // Stirling: ln Gamma(x) = (x - 1/2) ln x - x + ln(2 pi)/2 + S(x), so that
    // D(x) = -ln(x)/2 - x ln(1 + 1/(2x)) + 1/2 + S(x) - S(x + 1/2).
    let s = |x: f64| {
        let r = 1.0 / (x * x);
        (1.0 / 12.0 + r * (-1.0 / 360.0 + r * (1.0 / 1260.0 + r * (-1.0 / 1680.0 + r / 1188.0))))
            / x
    };
    acc - 0.5 * x.ln() - x * (0.5 / x).ln_1p() + 0.5 + (s(x) - s(x + 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn log_gamma_ratio_matches_known_values() {
        // D(1/2) = ln Gamma(1/2) = ln(pi)/2; D(1) = -ln Gamma(3/2) = -ln(sqrt(pi)/2);
        // D(5/2) = ln Gamma(5/2) - ln Gamma(3) = ln(3 sqrt(pi)/4) - ln 2 (recurrence region);
        // D(20) = ln(19!) - ln Gamma(20.5) with Gamma(20.5) = 39!! sqrt(pi) / 2^20 (series).
        assert!((ln_gamma_ratio_half(0.5) - 0.5 * PI.ln()).abs() < 1e-14);
        assert!((ln_gamma_ratio_half(1.0) + (PI.sqrt() / 2.0).ln()).abs() < 1e-14);
        let d52 = (3.0 * PI.sqrt() / 4.0).ln() - 2f64.ln();
        assert!((ln_gamma_ratio_half(2.5) - d52).abs() < 1e-14);
        let ln_fact19: f64 = (1..=19).map(|k| (k as f64).ln()).sum();
        let ln_g205: f64 = (1..=20).map(|k| ((2 * k - 1) as f64).ln()).sum::<f64>() + 0.5 * PI.ln()
            - 20.0 * 2f64.ln();
        assert!((ln_gamma_ratio_half(20.0) - (ln_fact19 - ln_g205)).abs() < 1e-13);
    }

    #[test]
    fn t_tails_match_closed_forms_over_six_decades() {
        // Upper tails, in forms without cancellation: nu = 1, atan(1/t)/pi; nu = 2,
        // 1/(r (r + t)) with r = sqrt(2 + t^2); nu = 4, u^2 (3 - u)/4 with r = sqrt(4 + t^2),
        // u = 1 - t/r = 4/(r (r + t)). t from 1e-3 to 1e4 (tails down to 1e-16); measured
        // worst relative error 8.5e-15.
        let mut worst = 0.0f64;
        for k in 0..=3000 {
            let t = 1e-3 * 10f64.powf(k as f64 / 3000.0 * 7.0);
            let r2 = (2.0 + t * t).sqrt();
            let r4 = (4.0 + t * t).sqrt();
            let u = 4.0 / (r4 * (r4 + t));
            for (dof, exact) in [
                (1.0, f64::atan(1.0 / t) / PI),
                (2.0, 1.0 / (r2 * (r2 + t))),
                (4.0, u * u * (3.0 - u) / 4.0),
            ] {
                worst = worst.max(rel(upper_tail(t, dof), exact));
                assert!(rel(student_t_cdf(-t, dof), exact) < 2e-14);
            }
        }
        assert!(worst < 2e-14, "worst relative error {worst}");
    }

    #[test]
    fn t_cdf_matches_closed_forms_for_one_and_two_dof() {
        // nu = 1 (Cauchy): 1/2 + atan(t)/pi. nu = 2: 1/2 + t / (2 sqrt(2 + t^2)).
        for &t in &[-30.0, -3.0, -0.7, 0.0, 0.2, 1.0, 2.5, 12.0, 400.0] {
            let c1 = 0.5 + f64::atan(t) / PI;
            let c2 = 0.5 + t / (2.0 * (2.0 + t * t).sqrt());
            assert!((student_t_cdf(t, 1.0) - c1).abs() < 1e-14, "nu 1, t {t}");
            assert!((student_t_cdf(t, 2.0) - c2).abs() < 1e-14, "nu 2, t {t}");
        }
        assert!(student_t_cdf(1.0, 0.0).is_nan());
    }

    #[test]
    fn t_quantiles_match_closed_forms_and_tables() {
        // Closed forms of the p-quantile: nu = 1, 1/tan(pi (1 - p)) (= tan(pi (p - 1/2)),
        // written so that it is well conditioned near p = 1); nu = 2,
        // (2p - 1)/sqrt(2 p (1 - p)); nu = 4, 2 sqrt(q - 1) with alpha = 4 p (1 - p),
        // q = cos(acos(sqrt(alpha))/3)/sqrt(alpha).
        for &p in &[0.6, 0.9, 0.975, 0.995, 0.9999] {
            let t1 = 1.0 / (PI * (1.0 - p)).tan();
            let t2 = (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
            let al: f64 = 4.0 * p * (1.0 - p);
            let q = (al.sqrt().acos() / 3.0).cos() / al.sqrt();
            let t4 = 2.0 * (q - 1.0).sqrt();
            for (dof, exact) in [(1.0, t1), (2.0, t2), (4.0, t4)] {
                let t = student_t_quantile(p, dof);
                assert!(rel(t, exact) < 1e-13, "p {p} nu {dof}: {t} vs {exact}");
                let tm = student_t_quantile(1.0 - p, dof);
                assert!(rel(-tm, exact) < 1e-12, "lower tail p {p} nu {dof}: {tm}");
            }
        }
        // Tabulated t_{0.975} (4 decimals, so to half a unit of the last place).
        for (dof, tab) in [
            (1.0, 12.7062),
            (2.0, 4.3027),
            (4.0, 2.7764),
            (10.0, 2.2281),
            (30.0, 2.0423),
        ] {
            let t = student_t_quantile(0.975, dof);
            assert!((t - tab).abs() < 5e-5, "nu {dof}: {t} vs {tab}");
        }
        // Large nu: the normal quantile z = 1.959963984540054 plus the Cornish-Fisher terms
        // g1/nu + g2/nu^2 + g3/nu^3, g1 = (z^3 + z)/4, g2 = (5 z^5 + 16 z^3 + 3 z)/96,
        // g3 = (3 z^7 + 19 z^5 + 17 z^3 - 15 z)/384 (next term about 1e-16 at nu = 1e4).
        // Measured: within 1.5e-14 from nu = 1e4 to 1e14 (the branch choice z <= w matters:
        // the continued fraction in z near 1 lost 1e-7 at nu = 1e10).
        let z = 1.959963984540054f64;
        for dof in [1e4, 1e5, 1e6, 1e7, 1e9, 1e10, 1e12, 1e14] {
            let cf = z
                + (z.powi(3) + z) / (4.0 * dof)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * dof * dof)
                + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z)
                    / (384.0 * dof.powi(3));
            let t = student_t_quantile(0.975, dof);
            assert!((t - cf).abs() < 5e-14, "nu {dof}: {t} vs {cf}");
        }
        // nu = 1e20: the normal quantile itself (measured 8e-15 off).
        assert!((student_t_quantile(0.975, 1e20) - z).abs() < 5e-14);
        assert_eq!(student_t_quantile(0.5, 3.0), 0.0);
        assert!(student_t_quantile(1.0, 3.0).is_nan());
        assert!(student_t_quantile(0.9, -1.0).is_nan());
    }

    #[test]
    fn exact_power_law_is_recovered_with_a_zero_width_interval() {
        for (a, b) in [(2.5, 1.5), (0.03, -0.75), (7.0, 0.0)] {
            let x: Vec<f64> = (1..=9).map(|k| 0.1 * 1.7f64.powi(k)).collect();
            let y: Vec<f64> = x.iter().map(|&v| a * v.powf(b)).collect();
            let f = power_law(&x, &y).unwrap();
            assert!((f.b - b).abs() < 1e-12, "b {} vs {b}", f.b);
            assert!(rel(f.a, a) < 1e-12, "a {} vs {a}", f.a);
            assert!(f.b_ci95.1 - f.b_ci95.0 < 1e-12, "width {:?}", f.b_ci95);
            assert!(f.b_ci95.0 <= f.b && f.b <= f.b_ci95.1);
            assert!((f.r_squared - 1.0).abs() < 1e-12, "R^2 {}", f.r_squared);
            assert_eq!(f.n, 9);
        }
    }

    #[test]
    fn three_points_with_an_orthogonal_perturbation_match_the_closed_form() {
        // X = ln x = (-1, 0, 1), Y = ln 2 + 1.5 X + d (1, -2, 1): the perturbation is
        // orthogonal to 1 and X, so a = 2, b = 1.5 exactly, SSE = 6 d^2, S_XX = 2,
        // se(b) = sqrt(6 d^2 / 1 / 2) = sqrt(3) d, S_YY = 2.25 * 2 + 6 d^2, and the half
        // width is t_{0.975,1} sqrt(3) d with t_{0.975,1} = tan(0.475 pi).
        let d = 0.05;
        let x = [(-1f64).exp(), 1.0, 1f64.exp()];
        let e = [d, -2.0 * d, d];
        let y: Vec<f64> = (0..3)
            .map(|i| 2.0 * x[i].powf(1.5) * f64::exp(e[i]))
            .collect();
        let f = power_law(&x, &y).unwrap();
        let se = 3f64.sqrt() * d;
        let half = (0.475 * PI).tan() * se;
        assert!((f.b - 1.5).abs() < 1e-14);
        assert!(rel(f.a, 2.0) < 1e-14);
        assert!(rel(f.b_std_error, se) < 1e-12, "{} vs {se}", f.b_std_error);
        assert!((f.b_ci95.0 - (1.5 - half)).abs() < 1e-12);
        assert!((f.b_ci95.1 - (1.5 + half)).abs() < 1e-12);
        let r2 = 4.5 / (4.5 + 6.0 * d * d);
        assert!((f.r_squared - r2).abs() < 1e-13, "{} vs {r2}", f.r_squared);
    }

    #[test]
    fn perturbed_data_match_the_normal_equations() {
        // A non-orthogonal perturbation: the fit against the normal equations
        // [n, sum X; sum X, sum X^2] (ln a, b) = (sum Y, sum XY), solved by Cramer's rule,
        // and the standard error from (X^T X)^{-1}_{bb} = n / det.
        let x: Vec<f64> = (1..=7).map(|k| k as f64 * 0.3).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, &v)| 0.8 * v.powf(-2.2) * (0.1 * ((i * i) % 5) as f64 - 0.17).exp())
            .collect();
        let f = power_law(&x, &y).unwrap();
        let (lx, ly): (Vec<f64>, Vec<f64>) =
            x.iter().zip(&y).map(|(u, v)| (u.ln(), v.ln())).unzip();
        let n = 7.0;
        let sx: f64 = lx.iter().sum();
        let sy: f64 = ly.iter().sum();
        let sxx: f64 = lx.iter().map(|u| u * u).sum();
        let sxy: f64 = lx.iter().zip(&ly).map(|(u, v)| u * v).sum();
        let det = n * sxx - sx * sx;
        let b = (n * sxy - sx * sy) / det;
        let ln_a = (sxx * sy - sx * sxy) / det;
        let sse: f64 = lx
            .iter()
            .zip(&ly)
            .map(|(u, v)| (v - ln_a - b * u).powi(2))
            .sum();
        let se = (sse / (n - 2.0) * n / det).sqrt();
        let ym = sy / n;
        let syy: f64 = ly.iter().map(|v| (v - ym).powi(2)).sum();
        assert!((f.b - b).abs() < 1e-12, "{} vs {b}", f.b);
        assert!(rel(f.a, ln_a.exp()) < 1e-12);
        assert!(rel(f.b_std_error, se) < 1e-10, "{} vs {se}", f.b_std_error);
        // t_{0.975, 5} = 2.5706 (table).
        let half = 0.5 * (f.b_ci95.1 - f.b_ci95.0);
        assert!((half / se - 2.5706).abs() < 5e-5, "t {}", half / se);
        assert!((f.r_squared - (1.0 - sse / syy)).abs() < 1e-12);
        assert!(f.r_squared > 0.9 && f.r_squared < 1.0);
    }

    #[test]
    fn bad_input_gives_named_errors() {
        assert_eq!(
            power_law(&[1.0, 2.0], &[1.0, 2.0]),
            Err(FitError::TooFewPoints(2))
        );
        assert_eq!(
            power_law(&[1.0, 2.0, 3.0], &[1.0, 2.0]),
            Err(FitError::LengthMismatch { x: 3, y: 2 })
        );
        assert_eq!(
            power_law(&[1.0, 2.0, 3.0], &[1.0, 0.0, 2.0]),
            Err(FitError::NotPositive {
                index: 1,
                x: 2.0,
                y: 0.0
            })
        );
        assert!(matches!(
            power_law(&[1.0, -2.0, 3.0], &[1.0, 1.0, 2.0]),
            Err(FitError::NotPositive { index: 1, .. })
        ));
        assert!(matches!(
            power_law(&[1.0, 2.0, f64::INFINITY], &[1.0, 1.0, 2.0]),
            Err(FitError::NotPositive { index: 2, .. })
        ));
        assert!(matches!(
            power_law(&[1.0, 2.0, 3.0], &[f64::NAN, 1.0, 2.0]),
            Err(FitError::NotPositive { index: 0, .. })
        ));
        assert_eq!(
            power_law(&[2.0, 2.0, 2.0], &[1.0, 3.0, 2.0]),
            Err(FitError::AllXEqual(2.0))
        );
    }
}
