//! Quantities of a run's shapes over its snapshots (multilobe study, paper section 4.4):
//! the number of lobes (`observe::lobes`: maxima of the distance from the centroid over the
//! sampled surface, of topological persistence at least [`LOBE_PERSISTENCE`]) at the
//! snapshots of smallest and largest D in the second half, and the control mesh's triangle
//! quality over the run (the "mesh quality over the run is measured and reported"),
//! and the vortices of the lipid bilayer velocity `v_BL` (lab frame) in the concavity at the
//! snapshot of smallest D (paper figure 25, L624; [`crate::observe::concavity`]: the
//! largest connected region of discrete mean curvature `H < -h0`, `h0 = 0.1/R`, the field
//! projected on the plane perpendicular to its area-weighted mean normal, the vortices of
//! the projected field counted by sense seen from outside).

use std::collections::BTreeMap;

use super::case::CaseDef;
use super::expr::Value;
use super::measure::{interpolate, CaseData};
use super::snapshots::{bilayer_field, SampledState};
use crate::mesh::Point;
use crate::observe::concavity::{concavity_flow, ConcavityFlow, DEFAULT_THRESHOLD};
use crate::observe::lobes::lobe_count;
use crate::sample::SampledSurface;

/// A lobe is a radial maximum standing at least this high (in R) above the saddle where it
/// merges with a higher one: a discocyte's rim or a sheared ellipsoid's two ends count,
/// the sampling's ripple (below 1e-3) does not.
pub const LOBE_PERSISTENCE: f64 = 0.05;

/// The quantities of this module with their meaning (part of `measure::all_quantities`).
pub const SHAPE_QUANTITIES: [(&str, &str); 14] = [
    ("lobes_max_late", "largest number of lobes over the snapshots of the second half (radial maxima of persistence >= 0.05 R, observe::lobes)"),
    ("lobes_at_dmin", "number of lobes at the snapshot of the second half with the smallest D"),
    ("lobes_at_dmax", "number of lobes at the snapshot of the second half with the largest D"),
    ("t_dmin", "time (t*) of the snapshot of the second half with the smallest D"),
    ("t_dmax", "time (t*) of the snapshot of the second half with the largest D"),
    ("mesh_quality_min", "smallest triangle quality 4 sqrt(3) A / sum l^2 of the control mesh over the snapshots (1 equilateral, 0 degenerate)"),
    ("mesh_quality_0", "the same at t = 0"),
    ("concavity_vortices", "vortices of v_BL (lab frame) projected on the plane perpendicular to the concavity (largest region of mean curvature H < -0.1/R), at the snapshot of the second half with the smallest D (observe::concavity; 0 without a concavity)"),
    ("concavity_vortices_ccw", "those turning counter-clockwise seen from outside the concavity"),
    ("concavity_vortices_cw", "those turning clockwise seen from outside the concavity"),
    ("concavity_area", "area of the concavity (R^2) at that snapshot (0 without one)"),
    ("concavity_folded", "fraction of the concavity's triangles seen from behind in the projection"),
    ("concavity_vortices_h0", "concavity_vortices with the threshold h0 = 0 (H < 0)"),
    ("concavity_vortices_h0p2", "concavity_vortices with the threshold h0 = 0.2/R"),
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

/// The second half's snapshot of smallest D, sampled with its normals and `v_BL`
/// ([`bilayer_field`]); `Ok(None)` for a run without snapshots in its second half.
type Field<'a> = (&'a SampledState, SampledSurface, Vec<Point>);
fn dmin_field<'a>(data: &'a CaseData, case: &CaseDef) -> Result<Option<Field<'a>>, String> {
    let Some(st) = late_extreme(data, false) else {
        return Ok(None);
    };
    let (geo, v) = bilayer_field(&case.resolved, st)?;
    Ok(Some((st, geo, v)))
}

/// The concavity and the projected `v_BL` in it at the second half's snapshot of smallest
/// D, with curvature threshold `h0` (1/R), and that state. `Ok(None)` for a run without
/// snapshots in its second half; `(state, None)` for a surface without a concavity.
pub fn concavity_at_dmin<'a>(
    data: &'a CaseData,
    case: &CaseDef,
    h0: f64,
) -> Result<Option<(&'a SampledState, Option<ConcavityFlow>)>, String> {
    let Some((st, geo, v)) = dmin_field(data, case)? else {
        return Ok(None);
    };
    let flow = concavity_flow(&geo.points, &geo.triangles, &geo.normals, &v, h0)
        .map_err(|e| format!("concavity at t* = {}: {e}", st.time))?;
    Ok(Some((st, flow)))
}

fn insert_concavity(data: &CaseData, case: &CaseDef, q: &mut BTreeMap<&'static str, Value>) {
    let nan = f64::NAN;
    let field = dmin_field(data, case).ok().flatten();
    let counts = |h0: f64| match &field {
        Some((_, geo, v)) => {
            match concavity_flow(&geo.points, &geo.triangles, &geo.normals, v, h0) {
                Ok(Some(f)) => {
                    let (a, b) = f.vortex_count();
                    let folded = f.folded as f64 / f.triangles.len().max(1) as f64;
                    (a as f64, b as f64, f.region.area, folded)
                }
                Ok(None) => (0.0, 0.0, 0.0, nan),
                Err(_) => (nan, nan, nan, nan),
            }
        }
        None => (nan, nan, nan, nan),
    };
    let (ccw, cw, area, folded) = counts(DEFAULT_THRESHOLD);
    q.insert("concavity_vortices", Value::Num(ccw + cw));
    q.insert("concavity_vortices_ccw", Value::Num(ccw));
    q.insert("concavity_vortices_cw", Value::Num(cw));
    q.insert("concavity_area", Value::Num(area));
    q.insert("concavity_folded", Value::Num(folded));
    for (name, h0) in [
        ("concavity_vortices_h0", 0.0),
        ("concavity_vortices_h0p2", 0.2),
    ] {
        let (a, b, _, _) = counts(h0);
        q.insert(name, Value::Num(a + b));
    }
}

/// Inserts the quantities of [`SHAPE_QUANTITIES`].
pub fn insert(data: &CaseData, case: &CaseDef, q: &mut BTreeMap<&'static str, Value>) {
    insert_concavity(data, case, q);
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
