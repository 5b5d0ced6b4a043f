//! The quantities of the shear-flow studies beyond the regime classification (tank-treading
//! point, reference shapes): the swinging of the inertia ellipsoid, the oscillation of D,
//! the concavities of the sections, the markers' excursions, and the time shift between
//! two runs of different initial orientation (paper section 4.2).
//!
//! `theta_ellipsoid_over_pi`: theta of the symmetry axis (the paper's angle, from `y`
//! towards `x`) is undefined for a start with the axis along the vorticity (its projection
//! on the shear plane is zero, inventory section 7 item 13). Both starts are therefore
//! compared by the cell's angle in the shear plane: theta of the symmetry axis (the inertia
//! ellipsoid's short axis) while that axis lies within 45 degrees of the shear plane, and
//! otherwise the shear-plane direction perpendicular to the long principal axis, i.e.
//! minus the long axis's inclination to `x` (for a cell whose axis is in the shear plane
//! and whose long axis is perpendicular to it the two are equal: the transition runs have
//! theta/pi = -0.116 and -inclination -0.116). The long axis alone would not do for the
//! in-plane start: when the disc's two large moments cross, it jumps between the shear
//! plane and the vorticity axis (the discocyte-reference capsule: spikes of 0.4). At
//! `t = 0` of the vorticity start the long axis is not defined (the disc is round in the
//! shear plane): that first sample is noise. The angle is kept in `[-1/2, 1/2)`.

use std::collections::BTreeMap;

use super::case::CaseDef;
use super::expr::Value;
use super::measure::{CaseData, Table};
use super::snapshots::{at_time, SectionPlane};
use crate::observe::signal::{best_shift, crossing_frequency, min_max, skewness};

/// Pockets of a section smaller than this fraction of its hull are not concavities: the
/// sampled convex section has pockets below 1e-5 (observe::convexity tests), a discocyte's
/// dimple ~0.1.
pub const CONCAVITY_THRESHOLD: f64 = 1e-3;

/// The quantities of this module with their meaning (part of `measure::QUANTITIES`).
pub const SHEAR_QUANTITIES: [(&str, &str); 19] = [
    ("theta_e_mean", "mean of theta_ellipsoid/pi over the second half (the cell's angle in the shear plane for either start: theta of the symmetry axis while it is within 45 degrees of the shear plane, else the direction perpendicular to the long axis; src/pipeline/shear_quantities.rs)"),
    ("theta_e_amplitude", "half the peak-to-peak range of theta_ellipsoid/pi over the second half (the swinging amplitude)"),
    ("swing_frequency", "frequency of theta_ellipsoid from its crossings of the mean, up and down, over the second half (cycles per t*; NaN with fewer than two crossings)"),
    ("d_frequency", "frequency of D from its crossings of the mean over the second half (cycles per t*)"),
    ("d_skewness", "skewness of D over the second half (0 for a waveform symmetric about its mean)"),
    ("t_settle", "the last time (t*) at which D or theta_ellipsoid/pi lies outside its late band, its range over its last period (its mean crossings over the second half; the second half if it has no shorter period) widened by 10 % of that range (+1e-3): the length of the transient"),
    ("concavity_yz_t11", "largest concave pocket of the (y, z) section through the centroid at t* = 11, relative to its convex hull (observe::convexity; below 1e-3 is convex)"),
    ("concavity_xy_t11", "the same for the (x, y) section at t* = 11"),
    ("xy_concave_fraction", "fraction of the snapshots of the second half whose (x, y) section has a concave pocket of at least 1e-3 of its hull (the S shape)"),
    ("xy_concavity_min_late", "smallest over the snapshots of the second half of the largest pocket of the (x, y) section"),
    ("xy_concavity_max_late", "largest over the snapshots of the second half of the largest pocket of the (x, y) section"),
    ("dimple_marker_y_range", "peak-to-peak y (R) over the second half of the cytoskeleton marker started at a dimple centre (the control vertex nearest the discocyte's axis)"),
    ("rim_marker_y_range", "peak-to-peak y (R) over the second half of the cytoskeleton marker started on the rim at +x"),
    ("time_shift_d", "the shift dt (t*) with D(t + dt) ~ D_partner(t) over the partner's second half, searched within half the partner's D period either way (NaN without a partner case)"),
    ("time_shift_theta", "the same for theta_ellipsoid/pi"),
    ("shift_misfit_d", "root-mean-square of D(t + dt) - D_partner(t) at the best shift over the partner's D half-range"),
    ("tt_frequency", "tank-treading frequency of the membrane (turns per t*, positive in the sense of the vorticity): the mean rotation frequency about the centroid over the second half of the two shear-plane markers started at +x and +y (the bilayer's tracers; the capsule: its mesh vertices)"),
    ("tt_frequency_hz", "tt_frequency in physical units (1/s): tt_frequency / t_ref, t_ref = eta_ext R / mu_s"),
    ("shear_rate_per_s", "the shear (or extension) rate of the case's point (1/s)"),
];

/// Appends the column `theta_ellipsoid_over_pi` (module documentation): `theta_over_pi`
/// where the symmetry axis lies within 45 degrees of the shear plane (`phi/pi` in
/// `[1/4, 3/4]`), else `-inclination_over_pi`, both in `[-1/2, 1/2)` (not continued
/// through wraps: the first sample of a vorticity start is noise, and a continuation from
/// it would offset the whole run by a turn; a tank-treading cell stays well inside the
/// range). Nothing if a column is absent.
pub fn add_theta_ellipsoid(series: &mut Table) {
    let col = |n: &str| series.columns.iter().position(|c| c == n);
    let (Some(kt), Some(kp), Some(ki)) = (
        col("theta_over_pi"),
        col("phi_over_pi"),
        col("inclination_over_pi"),
    ) else {
        return;
    };
    series.columns.push("theta_ellipsoid_over_pi".into());
    for r in &mut series.rows {
        let in_plane = (0.25..=0.75).contains(&r[kp]);
        let v = if in_plane { r[kt] } else { -r[ki] };
        r.push(v - (v + 0.5).floor());
    }
}

/// The range of `y` over the second half of the run.
fn late_range(t: &[f64], y: &[f64]) -> (f64, f64) {
    range_from(t, y, t.last().copied().unwrap_or(0.0) / 2.0)
}

/// The range of `y` over the samples with `t >= from`.
fn range_from(t: &[f64], y: &[f64], from: f64) -> (f64, f64) {
    min_max(
        t.iter()
            .zip(y)
            .filter(|(tt, _)| **tt >= from)
            .map(|(_, &v)| v),
    )
}

/// The last time at which `y` leaves its late band: its range over its last period (from
/// its mean crossings over the second half; the whole second half when it has no period or
/// a longer one) widened by 10 % of that range (+1e-3). A second-half band would count
/// swings that still decay inside the second half as settled, and so compare two runs by
/// where their last large swing falls against `t_end / 2` (the prolate tank-treading runs,
/// docs/design.md, seventeenth session).
fn settle_time(t: &[f64], y: &[f64]) -> f64 {
    let t_end = t.last().copied().unwrap_or(0.0);
    let half = t_end / 2.0;
    let period = 1.0 / crossing_frequency(t, y, half);
    let from = if period.is_finite() && period > 0.0 {
        half.max(t_end - period)
    } else {
        half
    };
    let (lo, hi) = range_from(t, y, from);
    if hi.is_nan() || lo.is_nan() || hi < lo {
        return f64::NAN;
    }
    let m = 0.1 * (hi - lo) + 1e-3;
    t.iter()
        .zip(y)
        .filter(|(_, &v)| v < lo - m || v > hi + m)
        .map(|(tt, _)| *tt)
        .fold(0.0, f64::max)
}

/// Inserts the quantities of [`SHEAR_QUANTITIES`] but the pair ones (NaN here).
pub fn insert(data: &CaseData, case: &CaseDef, q: &mut BTreeMap<&'static str, Value>) {
    let col = |n: &str| data.series.column(n).unwrap_or_default();
    let (t, d, th) = (col("t"), col("D"), col("theta_ellipsoid_over_pi"));
    let t_end = t.last().copied().unwrap_or(f64::NAN);
    let half = t_end / 2.0;
    let (th_lo, th_hi) = late_range(&t, &th);
    let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let mean_late = {
        let v: Vec<f64> = t
            .iter()
            .zip(&th)
            .filter(|(tt, _)| **tt >= half)
            .map(|(_, v)| *v)
            .collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let num = |n: &'static str, v: f64, q: &mut BTreeMap<&'static str, Value>| {
        q.insert(n, Value::Num(v));
    };
    num("theta_e_mean", mean_late, q);
    num("theta_e_amplitude", finite(0.5 * (th_hi - th_lo)), q);
    num("swing_frequency", crossing_frequency(&t, &th, half), q);
    num("d_frequency", crossing_frequency(&t, &d, half), q);
    num("d_skewness", skewness(&t, &d, half), q);
    num("t_settle", settle_time(&t, &d).max(settle_time(&t, &th)), q);
    let pocket = |tt: f64, plane: SectionPlane| {
        at_time(&data.states, tt)
            .and_then(|s| s.concavity(plane))
            .map_or(f64::NAN, |c| c.largest())
    };
    num("concavity_yz_t11", pocket(11.0, SectionPlane::Yz), q);
    num("concavity_xy_t11", pocket(11.0, SectionPlane::Xy), q);
    let late: Vec<f64> = data
        .states
        .iter()
        .filter(|s| s.time >= half && s.time > 0.0)
        .filter_map(|s| s.concavity(SectionPlane::Xy).map(|c| c.largest()))
        .collect();
    let (lo, hi) = min_max(late.iter().copied());
    let concave = late.iter().filter(|&&v| v >= CONCAVITY_THRESHOLD).count();
    num(
        "xy_concave_fraction",
        if late.is_empty() {
            f64::NAN
        } else {
            concave as f64 / late.len() as f64
        },
        q,
    );
    num("xy_concavity_min_late", finite(lo), q);
    num("xy_concavity_max_late", finite(hi), q);
    let marker_y_range = |k: usize| {
        let y = data.markers.column(&format!("m{k}_y")).unwrap_or_default();
        let tm = data.markers.column("t").unwrap_or_default();
        let (lo, hi) = late_range(&tm, &y);
        finite(hi - lo)
    };
    num(
        "dimple_marker_y_range",
        marker_y_range(case.resolved.shape.axis.index()),
        q,
    );
    num("rim_marker_y_range", marker_y_range(0), q);
    let tt = tt_frequency(data, case);
    num("tt_frequency", tt, q);
    num("tt_frequency_hz", tt / case.derived.time_unit_s, q);
    num("shear_rate_per_s", case.derived.rate_per_s, q);
    for n in ["time_shift_d", "time_shift_theta", "shift_misfit_d"] {
        num(n, f64::NAN, q);
    }
}

/// The membrane's tank-treading frequency (turns per t*): the mean of the rotation
/// frequencies (summary `marker_frequency`, `observe::rotation_frequency`) of the markers
/// started at `+x` and `+y`, which lie in the shear plane for a start with the symmetry
/// axis in it (the `+z` marker sits near the vorticity axis, where a rotation about it is
/// not defined). The lipid bilayer's: its tracers (`bilayer_marker_frequency`) for the
/// vesicle and the double layers (the bilayer slides over the cytoskeleton), the mesh's
/// vertices (`marker_frequency`, material points of its one layer) for the capsule.
fn tt_frequency(data: &CaseData, case: &CaseDef) -> f64 {
    let capsule = case.resolved.model.kind == crate::model::ModelKind::Capsule;
    membrane_frequency(&data.summary, capsule)
}

/// [`tt_frequency`] from a run's `summary.json`: NaN unless the run's classification is
/// tank-treading (the markers of a tumbling cell turn with the body: its tumbling rate, not
/// a tank-treading frequency) and both markers have a frequency.
fn membrane_frequency(summary: &serde_json::Value, capsule: bool) -> f64 {
    if summary["classification"]["regime"].as_str() != Some("tank-treading") {
        return f64::NAN;
    }
    let key = if capsule {
        "marker_frequency"
    } else {
        "bilayer_marker_frequency"
    };
    let f: Vec<f64> = summary[key]
        .as_array()
        .map(|a| {
            a.iter()
                .take(2)
                .map(|v| v.as_f64().unwrap_or(f64::NAN))
                .collect()
        })
        .unwrap_or_default();
    if f.len() == 2 {
        0.5 * (f[0] + f[1])
    } else {
        f64::NAN
    }
}

/// The pair quantities of a case against its `partner` (the run it is compared with):
/// the shifts of D and theta_ellipsoid over the partner's second half, within half the
/// partner's D period either way.
pub fn insert_pair(data: &CaseData, partner: &CaseData, q: &mut BTreeMap<&'static str, Value>) {
    let cols = |d: &CaseData, n: &str| {
        (
            d.series.column("t").unwrap_or_default(),
            d.series.column(n).unwrap_or_default(),
        )
    };
    let (ta, da) = cols(partner, "D");
    let (tb, db) = cols(data, "D");
    let t_end = ta.last().copied().unwrap_or(f64::NAN);
    let period = 1.0 / crossing_frequency(&ta, &da, t_end / 2.0);
    let step = ta
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let (mut sd, mut st, mut misfit) = (f64::NAN, f64::NAN, f64::NAN);
    if period.is_finite() && step.is_finite() && step > 0.0 {
        let range = (-0.5 * period, 0.5 * period);
        let window = (t_end / 2.0, t_end);
        if let Some((s, e)) = best_shift((&ta, &da), (&tb, &db), window, range, step) {
            let (lo, hi) = late_range(&ta, &da);
            sd = s;
            misfit = e / (0.5 * (hi - lo));
        }
        let (ta, tha) = cols(partner, "theta_ellipsoid_over_pi");
        let (tb, thb) = cols(data, "theta_ellipsoid_over_pi");
        if let Some((s, _)) = best_shift((&ta, &tha), (&tb, &thb), window, range, step) {
            st = s;
        }
    }
    q.insert("time_shift_d", Value::Num(sd));
    q.insert("time_shift_theta", Value::Num(st));
    q.insert("shift_misfit_d", Value::Num(misfit));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column is theta while the axis is near the shear plane, minus the inclination
    /// when it is near the vorticity, in [-1/2, 1/2).
    #[test]
    fn theta_ellipsoid_switches_with_the_axis() {
        let mut t = Table {
            columns: vec![
                "t".into(),
                "theta_over_pi".into(),
                "phi_over_pi".into(),
                "inclination_over_pi".into(),
            ],
            rows: vec![
                vec![0.0, -0.2, 0.5, 0.4],
                vec![1.0, 1.8, 0.3, 0.0],
                vec![2.0, 0.3, 0.1, 0.2],
                vec![3.0, 0.3, 0.9, -0.5],
            ],
        };
        add_theta_ellipsoid(&mut t);
        let c = t.column("theta_ellipsoid_over_pi").unwrap();
        let want = [-0.2, -0.2, -0.2, -0.5];
        for (a, b) in c.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{c:?}");
        }
    }

    /// The membrane frequency is the mean of the two shear-plane markers' (the bilayer's
    /// for the double layers), and none for a cell that does not tank-tread.
    #[test]
    fn membrane_frequency_only_of_a_tank_treading_cell() {
        let run = |regime: &str| {
            serde_json::json!({
                "classification": { "regime": regime },
                "marker_frequency": [0.02, 0.04, 0.5],
                "bilayer_marker_frequency": [0.01, 0.03, null],
            })
        };
        let tt = run("tank-treading");
        assert!((membrane_frequency(&tt, true) - 0.03).abs() < 1e-15);
        assert!((membrane_frequency(&tt, false) - 0.02).abs() < 1e-15);
        for regime in ["tumbling", "undetermined"] {
            assert!(membrane_frequency(&run(regime), true).is_nan(), "{regime}");
        }
        let one = serde_json::json!({
            "classification": { "regime": "tank-treading" },
            "marker_frequency": [0.02],
        });
        assert!(membrane_frequency(&one, true).is_nan());
    }

    /// The transient of a decaying start into a steady oscillation ends where the signal
    /// stays inside its late band.
    #[test]
    fn settle_time_of_a_decaying_transient() {
        let t: Vec<f64> = (0..=4000).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&s| 0.1 * (s).sin() + 2.0 * (-s).exp())
            .collect();
        // Band [-0.1, 0.1] widened by 0.021: 2 exp(-t) + 0.1 sin t < 0.121 near t ~ 2.9.
        let ts = settle_time(&t, &y);
        assert!(ts > 2.0 && ts < 3.5, "{ts}");
        let flat = vec![0.3; t.len()];
        assert_eq!(settle_time(&t, &flat), 0.0);
    }

    /// An oscillation whose amplitude still falls inside the second half has not settled
    /// there: the band is its last period's. sin(2 pi t / 10), amplitude 1 until t = 40
    /// and 0.5 after, over 64: the second-half band holds the large swings (t_settle 0);
    /// the last period's (0.5 widened by 10 % of its range and 1e-3, to 0.601) ends the
    /// transient where the last large swing, the trough at 37.5, comes back inside it.
    #[test]
    fn settle_time_of_an_oscillation_still_decaying_in_the_second_half() {
        let t: Vec<f64> = (0..=6400).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&s| {
                let a = if s < 40.0 { 1.0 } else { 0.5 };
                a * (2.0 * std::f64::consts::PI * s / 10.0).sin()
            })
            .collect();
        let ts = settle_time(&t, &y);
        // |sin| > 0.601 around the trough at 37.5 until 37.5 + 10 acos(0.601) / (2 pi).
        let end = 37.5 + 10.0 * (0.601f64).acos() / (2.0 * std::f64::consts::PI);
        assert!((ts - end).abs() < 0.02, "{ts} against {end}");
    }
}
