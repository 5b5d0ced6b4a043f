//! Quantities of a run's shapes over its snapshots (multilobe study, paper section 4.4):
//! the number of lobes (`observe::lobes`: maxima of the distance from the centroid over the
//! sampled surface, of topological persistence at least [`LOBE_PERSISTENCE`]) at the
//! snapshots of smallest and largest D in the second half, and the control mesh's triangle
//! quality over the run (the "mesh quality over the run is measured and reported").

use std::collections::BTreeMap;

use super::expr::Value;
use super::measure::{interpolate, CaseData};
use super::snapshots::SampledState;
use crate::observe::lobes::lobe_count;

/// A lobe is a radial maximum standing at least this high (in R) above the saddle where it
/// merges with a higher one: a discocyte's rim or a sheared ellipsoid's two ends count,
/// the sampling's ripple (below 1e-3) does not.
pub const LOBE_PERSISTENCE: f64 = 0.05;

/// The quantities of this module with their meaning (part of `measure::all_quantities`).
pub const SHAPE_QUANTITIES: [(&str, &str); 7] = [
    ("lobes_max_late", "largest number of lobes over the snapshots of the second half (radial maxima of persistence >= 0.05 R, observe::lobes)"),
    ("lobes_at_dmin", "number of lobes at the snapshot of the second half with the smallest D"),
    ("lobes_at_dmax", "number of lobes at the snapshot of the second half with the largest D"),
    ("t_dmin", "time (t*) of the snapshot of the second half with the smallest D"),
    ("t_dmax", "time (t*) of the snapshot of the second half with the largest D"),
    ("mesh_quality_min", "smallest triangle quality 4 sqrt(3) A / sum l^2 of the control mesh over the snapshots (1 equilateral, 0 degenerate)"),
    ("mesh_quality_0", "the same at t = 0"),
];

fn lobes(s: &SampledState) -> f64 {
    lobe_count(&s.points, &s.triangles, LOBE_PERSISTENCE).map_or(f64::NAN, |n| n as f64)
}

/// The snapshot of the second half with the smallest (`largest = false`) or largest D,
/// D read from the time series at the snapshot's time.
pub fn late_extreme(data: &CaseData, largest: bool) -> Option<&SampledState> {
    let t = data.series.column("t").unwrap_or_default();
    let d = data.series.column("D").unwrap_or_default();
    let half = t.last().copied()? / 2.0;
    data.states
        .iter()
        .filter(|s| s.time >= half && s.time > 0.0)
        .map(|s| (interpolate(&t, &d, s.time), s))
        .filter(|(v, _)| v.is_finite())
        .max_by(|a, b| {
            if largest {
                a.0.total_cmp(&b.0)
            } else {
                b.0.total_cmp(&a.0)
            }
        })
        .map(|(_, s)| s)
}

/// Inserts the quantities of [`SHAPE_QUANTITIES`].
pub fn insert(data: &CaseData, q: &mut BTreeMap<&'static str, Value>) {
    let t_end = data.series.column("t").and_then(|t| t.last().copied());
    let half = t_end.unwrap_or(f64::NAN) / 2.0;
    let late_max = data
        .states
        .iter()
        .filter(|s| s.time >= half && s.time > 0.0)
        .map(lobes)
        .fold(f64::NAN, f64::max);
    q.insert("lobes_max_late", Value::Num(late_max));
    let (lo, hi) = (late_extreme(data, false), late_extreme(data, true));
    q.insert("lobes_at_dmin", Value::Num(lo.map_or(f64::NAN, lobes)));
    q.insert("lobes_at_dmax", Value::Num(hi.map_or(f64::NAN, lobes)));
    q.insert("t_dmin", Value::Num(lo.map_or(f64::NAN, |s| s.time)));
    q.insert("t_dmax", Value::Num(hi.map_or(f64::NAN, |s| s.time)));
    let qmin = data
        .states
        .iter()
        .map(|s| s.mesh_quality)
        .fold(f64::NAN, f64::min);
    q.insert("mesh_quality_min", Value::Num(qmin));
    q.insert(
        "mesh_quality_0",
        Value::Num(data.states.first().map_or(f64::NAN, |s| s.mesh_quality)),
    );
}
