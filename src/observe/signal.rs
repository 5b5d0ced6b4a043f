//! Time signals of a run: the time shift that best maps one signal onto another, the
//! frequency of an oscillation from its crossings of the mean, and the asymmetry of its
//! waveform (tank-treading study: the two initial orientations of the paper's section 4.2
//! give "the same curves with a time shift of 11.6", L482; "oscillations much less
//! symmetrical" for the capsule, L486).
//!
//! Signals are samples `(t_k, y_k)` with increasing `t`, read between samples by linear
//! interpolation.

/// The shift `delta` for which the lagging signal `b` repeats the leading signal `a`,
/// `b(t + delta) ~ a(t)`, over the window `t in [from, to]` of `a`'s samples: the
/// minimiser of the root-mean-square difference
///
/// ```text
/// e(delta) = sqrt( mean_{t_k in [from, to]} ( b(t_k + delta) - a(t_k) )^2 )
/// ```
///
/// over `delta in [lo, hi]`, searched on a grid of spacing `step` and refined by golden
/// section in the bracket of the best grid point. Samples whose `t_k + delta` falls outside
/// `b` are left out; a `delta` that leaves fewer than half of the window's samples is not
/// considered. Returns `(delta, e(delta))`, `None` when no `delta` qualifies.
///
/// A periodic signal repeats under every shift by its period: the shift is unique only
/// within a period, so `[lo, hi]` should span one period at most.
pub fn best_shift(
    a: (&[f64], &[f64]),
    b: (&[f64], &[f64]),
    window: (f64, f64),
    range: (f64, f64),
    step: f64,
) -> Option<(f64, f64)> {
    let (ta, ya) = a;
    let idx: Vec<usize> = (0..ta.len().min(ya.len()))
        .filter(|&k| ta[k] >= window.0 && ta[k] <= window.1)
        .collect();
    if idx.is_empty() || step.is_nan() || step <= 0.0 || range.1 < range.0 {
        return None;
    }
    let misfit = |delta: f64| -> f64 {
        let mut sum = 0.0;
        let mut n = 0usize;
        for &k in &idx {
            let v = interpolate(b.0, b.1, ta[k] + delta);
            if v.is_finite() {
                sum += (v - ya[k]).powi(2);
                n += 1;
            }
        }
        if 2 * n < idx.len() {
            f64::NAN
        } else {
            (sum / n as f64).sqrt()
        }
    };
    let steps = ((range.1 - range.0) / step).ceil() as usize;
    let (mut best, mut best_e) = (f64::NAN, f64::INFINITY);
    for i in 0..=steps {
        let d = (range.0 + i as f64 * step).min(range.1);
        let e = misfit(d);
        if e < best_e {
            best = d;
            best_e = e;
        }
    }
    if !best.is_finite() {
        return None;
    }
    // Golden section on [best - step, best + step] (inside the range).
    let (mut lo, mut hi) = ((best - step).max(range.0), (best + step).min(range.1));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut e1, mut e2) = (misfit(x1), misfit(x2));
    for _ in 0..60 {
        // A NaN misfit (too little overlap) counts as infinitely bad.
        if e1.is_nan() || (!e2.is_nan() && e2 < e1) {
            lo = x1;
            x1 = x2;
            e1 = e2;
            x2 = lo + g * (hi - lo);
            e2 = misfit(x2);
        } else {
            hi = x2;
            x2 = x1;
            e2 = e1;
            x1 = hi - g * (hi - lo);
            e1 = misfit(x1);
        }
    }
    let d = 0.5 * (lo + hi);
    let e = misfit(d);
    if e.is_finite() && e <= best_e {
        Some((d, e))
    } else {
        Some((best, best_e))
    }
}

/// Frequency (cycles per unit time) of an oscillation from its crossings of its mean, up
/// and down, over the samples with `t >= from`: consecutive crossings are half a period
/// apart, so `(m - 1) / (2 (t_m - t_1))` for `m >= 2` crossings at interpolated times `t_1
/// < ... < t_m` (one and a half periods suffice); NaN with fewer than two.
pub fn crossing_frequency(t: &[f64], y: &[f64], from: f64) -> f64 {
    let k0 = t.iter().position(|&v| v >= from).unwrap_or(t.len());
    let n = t.len().min(y.len());
    if n < k0 + 2 {
        return f64::NAN;
    }
    let mean = y[k0..n].iter().sum::<f64>() / (n - k0) as f64;
    let crossings: Vec<f64> = (k0..n - 1)
        .filter(|&k| (y[k] < mean) != (y[k + 1] < mean))
        .map(|k| t[k] + (t[k + 1] - t[k]) * (mean - y[k]) / (y[k + 1] - y[k]))
        .collect();
    match (crossings.first(), crossings.last()) {
        (Some(a), Some(b)) if crossings.len() >= 2 && b > a => {
            (crossings.len() - 1) as f64 / (2.0 * (b - a))
        }
        _ => f64::NAN,
    }
}

/// Skewness `m_3 / m_2^(3/2)` of the samples with `t >= from` (central moments): 0 for a
/// sine and any waveform symmetric about its mean; NaN with fewer than 3 samples or no
/// variation.
pub fn skewness(t: &[f64], y: &[f64], from: f64) -> f64 {
    let v: Vec<f64> = t
        .iter()
        .zip(y)
        .filter(|(tt, _)| **tt >= from)
        .map(|(_, yy)| *yy)
        .collect();
    if v.len() < 3 {
        return f64::NAN;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let m2 = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    let m3 = v.iter().map(|x| (x - m).powi(3)).sum::<f64>() / n;
    if m2 > 0.0 {
        m3 / m2.powf(1.5)
    } else {
        f64::NAN
    }
}

/// The smallest and largest of `values` (`(inf, -inf)` when there are none; NaNs are
/// skipped, as `f64::min` does).
pub fn min_max(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    values
        .into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
}

/// `y` at `at` by linear interpolation in the increasing `x` (NaN outside `[x_0, x_last]`).
pub fn interpolate(x: &[f64], y: &[f64], at: f64) -> f64 {
    let n = x.len().min(y.len());
    if n == 0 || !(at >= x[0] && at <= x[n - 1]) {
        return f64::NAN;
    }
    let k = x[..n].partition_point(|&v| v <= at).clamp(1, n - 1);
    let (x0, x1) = (x[k - 1], x[k]);
    if x1 == x0 {
        return y[k - 1];
    }
    y[k - 1] + (y[k] - y[k - 1]) * (at - x0) / (x1 - x0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sampled(dt: f64, end: f64, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let n = (end / dt).round() as usize;
        let t: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
        let y = t.iter().map(|&s| f(s)).collect();
        (t, y)
    }

    /// A two-harmonic periodic signal and the same signal delayed by 3.71 (not a multiple of the sample spacing): the shift is
    /// recovered, its error falls like dt^2 (linear interpolation), the misfit vanishes
    /// with it.
    #[test]
    fn shift_of_a_delayed_periodic_signal() {
        let w = 2.0 * PI / 10.0;
        let s = |t: f64| (w * t).sin() + 0.3 * (2.0 * w * t + 1.0).sin();
        let mut errors = Vec::new();
        for dt in [0.2, 0.1, 0.05] {
            let a = sampled(dt, 60.0, s);
            let b = sampled(dt, 60.0, |t| s(t - 3.71));
            let (d, e) =
                best_shift((&a.0, &a.1), (&b.0, &b.1), (20.0, 50.0), (-5.0, 5.0), dt).unwrap();
            errors.push((d - 3.71).abs());
            assert!(e < 1e-2, "misfit {e} at dt {dt}");
        }
        assert!(errors[2] < 1e-4, "{errors:?}");
        // Second order (or exact on a symmetric grid): no worse than 2^1.5 per halving.
        assert!(errors[1] <= errors[0] / 2.8 + 1e-9 && errors[2] <= errors[1] / 2.8 + 1e-9);
    }

    /// A transient (no period): the delay of a sigmoid, and a negative shift for a lead.
    #[test]
    fn shift_of_a_transient_and_a_lead() {
        let a = sampled(0.05, 30.0, |t| (t - 8.0).tanh());
        let b = sampled(0.05, 30.0, |t| (t - 10.5).tanh());
        let (d, _) =
            best_shift((&a.0, &a.1), (&b.0, &b.1), (2.0, 20.0), (-6.0, 6.0), 0.05).unwrap();
        assert!((d - 2.5).abs() < 1e-3, "{d}");
        let (d, _) =
            best_shift((&b.0, &b.1), (&a.0, &a.1), (5.0, 25.0), (-6.0, 6.0), 0.05).unwrap();
        assert!((d + 2.5).abs() < 1e-3, "{d}");
        // No overlap at all: nothing.
        assert!(best_shift((&a.0, &a.1), (&b.0, &b.1), (2.0, 20.0), (100.0, 110.0), 1.0).is_none());
    }

    /// A sine over many periods, and over one and a half (two crossings of one sense
    /// only, three in all).
    #[test]
    fn frequency_from_mean_crossings() {
        let (t, y) = sampled(0.1, 200.0, |t| 0.4 + 0.1 * (2.0 * PI * 0.13 * t).sin());
        let f = crossing_frequency(&t, &y, 100.0);
        assert!((f / 0.13 - 1.0).abs() < 2e-3, "{f}");
        let (t, y) = sampled(0.05, 64.0, |t| {
            0.6 + 0.02 * (2.0 * PI * t / 20.0 + 0.7).sin()
        });
        let f = crossing_frequency(&t, &y, 32.0);
        assert!((f * 20.0 - 1.0).abs() < 0.05, "{f}");
        let (t, y) = sampled(0.1, 10.0, |t| t);
        assert!(crossing_frequency(&t, &y, 0.0).is_nan());
    }

    /// A sine (whole periods) is symmetric; a half-wave-rectified one is skewed to +.
    #[test]
    fn skewness_of_symmetric_and_skewed_waves() {
        let (t, y) = sampled(0.01, 100.0, |t| (2.0 * PI * t / 5.0).sin());
        assert!(skewness(&t, &y, 0.0).abs() < 1e-3);
        let (t, y) = sampled(0.01, 100.0, |t| (2.0 * PI * t / 5.0).sin().max(0.0));
        // Of max(sin, 0): mean 1/pi, m2 = 1/4 - 1/pi^2, m3 = 1/(3pi) ... > 0.
        assert!(skewness(&t, &y, 0.0) > 0.5);
        assert!(skewness(&t, &[1.0; 10001], 0.0).is_nan());
    }

    #[test]
    fn interpolation_inside_and_outside() {
        let x = [0.0, 1.0, 3.0];
        let y = [0.0, 2.0, 6.0];
        assert_eq!(interpolate(&x, &y, 2.0), 4.0);
        assert_eq!(interpolate(&x, &y, 3.0), 6.0);
        assert_eq!(interpolate(&x, &y, 0.0), 0.0);
        assert!(interpolate(&x, &y, 3.1).is_nan());
    }
}
