//! Axis arithmetic: automatic ranges, tick positions and labels, and the cutting of a
//! series into drawable pieces (gaps at non-finite points, clipping to the ranges).
//! Pure functions of numbers; nothing here draws.

/// A linear or base-10 logarithmic axis mapping, in "transformed" units: `t(v) = v` on
/// a linear axis, `log10(v)` on a log axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scale {
    pub log: bool,
}

impl Scale {
    /// Whether `v` can be placed on this axis.
    pub fn admits(self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }
    /// Transformed coordinate of an admitted value.
    pub fn fwd(self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
    /// Inverse of [`Scale::fwd`].
    pub fn inv(self, t: f64) -> f64 {
        if self.log {
            10f64.powf(t)
        } else {
            t
        }
    }
}

/// Fraction of the data span added on each side of an automatic range.
pub(crate) const PAD: f64 = 0.05;

/// The automatic range of `values` on this scale: the admitted values' hull padded by
/// [`PAD`] of its span on each side (in decades on a log axis). A single value gets a
/// span of 10 % of its magnitude (a decade on a log axis, 1 when it is 0). `None` when
/// no value is admitted.
pub(crate) fn auto_range(
    values: impl IntoIterator<Item = f64>,
    scale: Scale,
) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|&v| scale.admits(v)) {
        let t = scale.fwd(v);
        lo = lo.min(t);
        hi = hi.max(t);
    }
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let (lo, hi) = if span > 0.0 {
        (lo - PAD * span, hi + PAD * span)
    } else {
        let half = if scale.log || lo == 0.0 {
            0.5
        } else {
            0.05 * lo.abs()
        };
        (lo - half, hi + half)
    };
    Some((scale.inv(lo), scale.inv(hi)))
}

/// Widens `x` or `y` (linear ranges) about its centre so that one unit has the same
/// pixel length on both axes of a `width` x `height` pixel box.
pub(crate) fn equalize(
    x: (f64, f64),
    y: (f64, f64),
    width: f64,
    height: f64,
) -> ((f64, f64), (f64, f64)) {
    let (sx, sy) = ((x.1 - x.0) / width, (y.1 - y.0) / height); // units per pixel
    let widen = |r: (f64, f64), units_per_px: f64, px: f64| {
        let (c, half) = ((r.0 + r.1) / 2.0, units_per_px * px / 2.0);
        (c - half, c + half)
    };
    if sx > sy {
        (x, widen(y, sx, height))
    } else {
        (widen(x, sy, width), y)
    }
}

/// Tick marks of one axis: labelled major ticks and unlabelled minor ones.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Ticks {
    pub major: Vec<f64>,
    pub labels: Vec<String>,
    pub minor: Vec<f64>,
}

impl Ticks {
    /// The label of the major tick nearest to `v` (plotters asks for labels by value).
    pub fn label_of(&self, v: f64) -> String {
        let nearest = self
            .major
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
            .map(|(i, _)| i);
        nearest.map(|i| self.labels[i].clone()).unwrap_or_default()
    }
}

/// Ticks of a categorical axis: `names[i]` at the value `i`, no minor ticks.
pub(crate) fn category_ticks(names: &[String]) -> Ticks {
    Ticks {
        major: (0..names.len()).map(|i| i as f64).collect(),
        labels: names.to_vec(),
        minor: Vec::new(),
    }
}

/// Ticks of an axis with range `(lo, hi)`, at most `max_count` labelled ones.
pub(crate) fn ticks(range: (f64, f64), scale: Scale, max_count: usize) -> Ticks {
    let max_count = max_count.max(2);
    if scale.log {
        log_ticks(range, max_count)
    } else {
        linear_ticks(range, max_count)
    }
}

/// Linear ticks at multiples of a step 1, 2 or 5 x 10^k, with 5, 4 or 5 minor
/// intervals per step; labels share one number of decimals, in scientific form
/// `m×10ⁿ` when the values are all below 1e-3 or reach 1e5.
fn linear_ticks((lo, hi): (f64, f64), max_count: usize) -> Ticks {
    let raw = (hi - lo) / max_count as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let (mantissa, minor_div) = [(1.0, 5.0), (2.0, 4.0), (5.0, 5.0), (10.0, 5.0)]
        .into_iter()
        .find(|(m, _)| m * mag >= raw * (1.0 - 1e-9))
        .unwrap_or((10.0, 5.0));
    let step = mantissa * mag;
    let multiples = |step: f64| -> Vec<f64> {
        let (k0, k1) = (
            (lo / step - 1e-9).ceil() as i64,
            (hi / step + 1e-9).floor() as i64,
        );
        (k0..=k1)
            .map(|k| if k == 0 { 0.0 } else { k as f64 * step })
            .collect()
    };
    let major = multiples(step);
    let minor = multiples(step / minor_div)
        .into_iter()
        .filter(|m| !major.iter().any(|t| (t - m).abs() < 1e-6 * step))
        .collect();
    let amax = major.iter().fold(0f64, |a, v| a.max(v.abs()));
    let labels = if amax >= 1e5 || (amax < 1e-3 && amax > 0.0) {
        let e = amax.log10().floor() as i32;
        let decimals = decimals_for(step / 10f64.powi(e));
        major.iter().map(|&v| scientific(v, e, decimals)).collect()
    } else {
        let decimals = decimals_for(step);
        major
            .iter()
            .map(|&v| with_minus(&format!("{v:.decimals$}")))
            .collect()
    };
    Ticks {
        major,
        labels,
        minor,
    }
}

/// Log ticks: at powers of ten labelled `10ⁿ` when the range holds two or more of
/// them (every k-th if crowded; minor ticks at 2..9 x 10^n), else at 1, 2, 5 (or 1..9)
/// x 10^n labelled as plain numbers; linear ticks when even those are too few.
fn log_ticks((lo, hi): (f64, f64), max_count: usize) -> Ticks {
    let eps = 1e-9;
    let (a, b) = (lo.log10(), hi.log10());
    let (k0, k1) = ((a - eps).ceil() as i32, (b + eps).floor() as i32);
    let inside = |v: f64| v >= lo * (1.0 - eps) && v <= hi * (1.0 + eps);
    let all_multiples = |ms: &[u32]| -> Vec<f64> {
        (k0 - 1..=k1)
            .flat_map(|k| ms.iter().map(move |&m| m as f64 * 10f64.powi(k)))
            .filter(|&v| inside(v))
            .collect()
    };
    let decades = k1 - k0 + 1;
    if decades >= 2 {
        let stride = (decades as usize).div_ceil(max_count) as i32;
        let major_k: Vec<i32> = (k0..=k1).filter(|k| k.rem_euclid(stride) == 0).collect();
        let major: Vec<f64> = major_k.iter().map(|&k| 10f64.powi(k)).collect();
        let labels = major_k
            .iter()
            .map(|&k| format!("10{}", superscript(k)))
            .collect();
        let minor = if stride == 1 {
            all_multiples(&[2, 3, 4, 5, 6, 7, 8, 9])
        } else {
            (k0..=k1)
                .filter(|k| k.rem_euclid(stride) != 0)
                .map(|k| 10f64.powi(k))
                .collect()
        };
        return Ticks {
            major,
            labels,
            minor,
        };
    }
    for ms in [&[1u32, 2, 5][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9][..]] {
        let major = all_multiples(ms);
        if major.len() >= 2 && major.len() <= max_count.max(3) {
            let labels = major.iter().map(|&v| plain(v)).collect();
            let minor = all_multiples(&[1, 2, 3, 4, 5, 6, 7, 8, 9])
                .into_iter()
                .filter(|m| !major.iter().any(|t| (t / m - 1.0).abs() < 1e-6))
                .collect();
            return Ticks {
                major,
                labels,
                minor,
            };
        }
    }
    let mut t = linear_ticks((lo, hi), max_count);
    t.minor.clear();
    t
}

/// Decimals needed to write multiples of `step` (a 1, 2 or 5 x 10^k value) exactly.
fn decimals_for(step: f64) -> usize {
    (-(step.log10()) - 1e-9).ceil().max(0.0) as usize
}

/// `m×10ⁿ` with `m = v / 10^e` written with `decimals` decimals; "0" for zero.
fn scientific(v: f64, e: i32, decimals: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let m = v / 10f64.powi(e);
    with_minus(&format!("{m:.decimals$}×10{}", superscript(e)))
}

/// A positive value m x 10^k (m integer) as a plain decimal, scientific outside
/// [1e-3, 1e5).
fn plain(v: f64) -> String {
    let k = v.log10().floor() as i32;
    if !(-3..5).contains(&k) {
        let m = v / 10f64.powi(k);
        return format!("{}×10{}", trim_zeros(&format!("{m:.3}")), superscript(k));
    }
    let decimals = (-k).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Drops trailing zeros (and a trailing point) of a decimal string.
fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// The typographic minus sign (U+2212) in place of a leading hyphen; "-0" becomes "0".
fn with_minus(s: &str) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        Some(rest) => format!("\u{2212}{rest}"),
        None => s.to_string(),
    }
}

/// An integer in Unicode superscript digits, e.g. -3 -> "⁻³".
pub(crate) fn superscript(k: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if k < 0 {
        s.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// The drawable pieces of a polyline: maximal runs of admitted points (a point the
/// scales do not admit is a gap), each clipped to the box `x` x `y` (clipping is done
/// in transformed coordinates, so a straight segment on a log axis stays straight).
/// Returns polylines in data units with at least two points each; isolated admitted
/// points are dropped (there is no line to draw through them).
pub(crate) fn line_pieces(
    points: &[(f64, f64)],
    (sx, sy): (Scale, Scale),
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let bx = (sx.fwd(x.0), sx.fwd(x.1));
    let by = (sy.fwd(y.0), sy.fwd(y.1));
    let mut pieces = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let flush = |current: &mut Vec<(f64, f64)>, pieces: &mut Vec<Vec<(f64, f64)>>| {
        if current.len() >= 2 {
            pieces.push(
                current
                    .iter()
                    .map(|&(a, b)| (sx.inv(a), sy.inv(b)))
                    .collect(),
            );
        }
        current.clear();
    };
    let mut prev: Option<(f64, f64)> = None;
    for &(px, py) in points {
        let here = (sx.admits(px) && sy.admits(py)).then(|| (sx.fwd(px), sy.fwd(py)));
        match (prev, here) {
            (Some(p), Some(q)) => match clip_segment(p, q, bx, by) {
                Some((c0, c1)) => {
                    if current.last() != Some(&c0) {
                        flush(&mut current, &mut pieces);
                        current.push(c0);
                    }
                    current.push(c1);
                    if c1 != q {
                        flush(&mut current, &mut pieces);
                    }
                }
                None => flush(&mut current, &mut pieces),
            },
            (_, None) => flush(&mut current, &mut pieces),
            (None, Some(_)) => {}
        }
        prev = here;
    }
    flush(&mut current, &mut pieces);
    pieces
}

/// The admitted points inside the box (the markers to draw).
pub(crate) fn visible_points(
    points: &[(f64, f64)],
    (sx, sy): (Scale, Scale),
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<(f64, f64)> {
    let within = |v: f64, r: (f64, f64)| v >= r.0.min(r.1) && v <= r.0.max(r.1);
    points
        .iter()
        .copied()
        .filter(|&(a, b)| sx.admits(a) && sy.admits(b) && within(a, x) && within(b, y))
        .collect()
}

/// Liang-Barsky clipping of the segment `p`-`q` to the box `bx` x `by`.
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    bx: (f64, f64),
    by: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let edges = [
        (-dx, p.0 - bx.0.min(bx.1)),
        (dx, bx.0.max(bx.1) - p.0),
        (-dy, p.1 - by.0.min(by.1)),
        (dy, by.0.max(by.1) - p.1),
    ];
    for (pk, qk) in edges {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            (p.0 + t * dx, p.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIN: Scale = Scale { log: false };
    const LOG: Scale = Scale { log: true };

    #[test]
    fn auto_range_pads_and_ignores_non_finite() {
        let r = auto_range([0.0, f64::NAN, 10.0, f64::INFINITY], LIN).unwrap();
        assert_eq!(r, (-0.5, 10.5));
        assert_eq!(auto_range([f64::NAN], LIN), None);
        assert_eq!(auto_range([2.0, 2.0], LIN), Some((1.9, 2.1)));
    }

    #[test]
    fn auto_range_log_ignores_non_positive_and_pads_in_decades() {
        let (lo, hi) = auto_range([-1.0, 0.0, 1e-2, 1e2], LOG).unwrap();
        assert!((lo.log10() + 2.2).abs() < 1e-12 && (hi.log10() - 2.2).abs() < 1e-12);
        assert_eq!(auto_range([0.0, -3.0], LOG), None);
    }

    #[test]
    fn linear_ticks_are_round_and_labelled_uniformly() {
        let t = ticks((-0.05, 1.05), LIN, 6);
        assert_eq!(t.major, vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert_eq!(t.labels, vec!["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = ticks((-2.2, 2.2), LIN, 5);
        assert_eq!(t.labels, vec!["\u{2212}2", "\u{2212}1", "0", "1", "2"]);
        let t = ticks((0.0, 3e-4), LIN, 4);
        assert_eq!(t.labels[1], "1×10⁻⁴");
    }

    #[test]
    fn log_ticks_use_powers_of_ten_or_plain_multiples() {
        let t = ticks((5e-4, 20.0), LOG, 8);
        assert_eq!(t.labels, vec!["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹"]);
        assert!(t.minor.contains(&0.002) && t.minor.contains(&20.0));
        let t = ticks((0.15, 0.9), LOG, 8);
        assert_eq!(t.labels, vec!["0.2", "0.5"]);
        let t = ticks((1e-8, 1e8), LOG, 5);
        assert_eq!(t.major.len(), 5); // every 4th decade
    }

    #[test]
    fn non_finite_points_split_lines() {
        let pts = [
            (0.0, 0.0),
            (1.0, 1.0),
            (2.0, f64::NAN),
            (3.0, 1.0),
            (4.0, 0.0),
        ];
        let pieces = line_pieces(&pts, (LIN, LIN), (0.0, 4.0), (0.0, 1.0));
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 1.0), (4.0, 0.0)]]
        );
    }

    #[test]
    fn lines_are_clipped_to_the_box() {
        let pts = [(0.0, 0.0), (2.0, 2.0), (4.0, 0.0)];
        let pieces = line_pieces(&pts, (LIN, LIN), (0.0, 4.0), (0.0, 1.0));
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 1.0), (4.0, 0.0)]]
        );
        let log = line_pieces(
            &[(0.0, 1.0), (1.0, 10.0), (2.0, 100.0)],
            (LIN, LOG),
            (0.0, 2.0),
            (1.0, 100.0),
        );
        assert_eq!(log.len(), 1);
        assert_eq!(
            visible_points(
                &[(1.0, -1.0), (1.0, 2.0)],
                (LIN, LOG),
                (0.0, 2.0),
                (1.0, 10.0)
            ),
            vec![(1.0, 2.0)]
        );
    }

    #[test]
    fn equal_aspect_widens_the_coarser_axis() {
        let (x, y) = equalize((0.0, 2.0), (0.0, 1.0), 400.0, 100.0);
        assert_eq!(x, (-1.0, 3.0));
        assert_eq!(y, (0.0, 1.0));
    }
}
