//! The measured quantities of a finished case, read from its outputs (`summary.json`,
//! `timeseries.csv`, the snapshots): what check expressions and sweep panels refer to as
//! `case.quantity`.
//!
//! Windows: like [`crate::observe::classify`], the statistics of `theta` and `D` are over
//! the second half of the samples (the first half is taken as transient).

use std::collections::BTreeMap;
use std::path::Path;

use super::case::CaseDef;
use super::expr::Value;
use super::snapshots::{SampledState, SectionPlane};
/// Linear interpolation of a sampled signal (NaN outside it): the one of `observe::signal`.
pub use crate::observe::signal::interpolate;
use crate::observe::signal::min_max;

/// Every quantity, with its meaning (and unit): these and
/// [`super::shear_quantities::SHEAR_QUANTITIES`] ([`all_quantities`]).
pub const QUANTITIES: [(&str, &str); 51] = [
    ("regime", "\"tumbling\" | \"tank-treading\" | \"undetermined\" (second half of the run, observe::classify) | \"failed\""),
    ("tumbling", "1 if the regime is tumbling, 0 otherwise"),
    ("frequency", "tumbling: full turns of theta per t*; tank-treading: swinging frequency (1/t*), 0 at a steady angle"),
    ("jeffery_r", "tumbling: Jeffery's r > 1 with r + 1/r = Ca / (2 pi frequency) (r tan theta = tan(gamma t/(r + 1/r)))"),
    ("theta_mean", "mean of theta/pi over the second half"),
    ("theta_amplitude", "half the peak-to-peak range of theta/pi over the second half"),
    ("theta_drift", "|d theta/dt| / rate over the last quarter (rad per unit strain)"),
    ("theta_final", "theta/pi at the last sample"),
    ("half_turns", "passages of theta/pi through half-integers over the whole run (half turns made)"),
    ("d_mean", "mean Taylor D over the second half"),
    ("d_amplitude", "half the peak-to-peak range of D over the second half"),
    ("d_min", "smallest D over the second half"),
    ("d_max", "largest D over the second half"),
    ("d_final", "D at the last sample"),
    ("max_sliding", "largest sliding speed |v_BL - v_SC| over the run (R/t*)"),
    ("area_drift", "largest |A/A0 - 1| over the samples"),
    ("volume_drift", "largest |V/V0 - 1| over the samples"),
    ("volume_flux", "volume projection: |int (1/V0) dV/dt dt| of the computed velocities at the end (their flux error; 0 without projection)"),
    ("volume_projected", "volume projection: |sum of the corrections| / V0 at the end (the drift it prevented; 0 without projection)"),
    ("t_end", "time reached (t*)"),
    ("non_finite", "number of non-finite values in timeseries.csv (0: the run wrote nothing non-finite)"),
    ("wall_s", "wall time of the run (s, all sessions)"),
    ("steps", "accepted time steps"),
    ("lambda", "viscosity ratio"),
    ("ca", "dimensionless flow rate (Ca in shear)"),
    ("cf_star", "friction C_f* = C_f R / eta_ext (double layers; NaN otherwise)"),
    ("level", "subdivision level N"),
    ("membrane_frequency", "rotation frequency of the bilayer markers about the centroid (turns per t*, mean of the three)"),
    ("zmax_final", "z_max (R) at the last sample: the tip in z relative to the centroid"),
    ("zmax_rel_final", "z_max/z_max(0) at the last sample"),
    ("zmax_rel_t1", "z_max/z_max(0) at t* = 1 (interpolated; NaN if not reached)"),
    ("zmax_rel_t3", "z_max/z_max(0) at t* = 3"),
    ("zmax_rel_t6", "z_max/z_max(0) at t* = 6"),
    ("zmax_rate_final", "|d(z_max/z_max(0))/dt| over the last t* of the run (per t*)"),
    ("zmax_growth_3_6", "z_max(6)/z_max(3) - 1: stretching after t* = 3"),
    ("energy_has_min", "1 if the energy W(t) falls below its initial value by more than 1 % before it rises (an interior minimum), 0 otherwise"),
    ("energy_min_zmax", "z_max (R) at the smallest energy (NaN without an interior minimum)"),
    ("energy_min_zmax_rel", "z_max/z_max(0) at the smallest energy (NaN without an interior minimum)"),
    ("energy_at_zrel_1p5", "energy (mu_s R^2) where z_max/z_max(0) first reaches 1.5 (interpolated; NaN if never)"),
    ("energy_final", "elastic energy W_BL + W_SC (mu_s R^2) at the last sample"),
    ("bending_fraction_final", "bending energy / total elastic energy at the last sample"),
    ("dimple_cross_0", "dimple depth 1 - h(centre)/max h across the discocyte's axis a of the cross section (the plane of a and the third axis, perpendicular to the stretch: (x, y) for a = y, stretch z), at t = 0 (observe::section::dimple_depth; NaN outside an extension)"),
    ("dimple_cross_last", "the same at the last snapshot"),
    ("dimple_axial_0", "dimple depth of the axial section (the plane of a and the stretch: (y, z) for a = y) at t = 0"),
    ("dimple_axial_last", "the same at the last snapshot"),
    ("sliding_axial_t1", "largest |v_BL - v_SC| (R/t*) along the axial section through the centroid ((y, z) for a = y) at t* = 1 (NaN without that snapshot)"),
    ("sliding_axial_t2", "the same at t* = 2"),
    ("sliding_axial_last", "the same at the last snapshot"),
    ("sliding_equatorial_t1", "largest |v_BL - v_SC| along the equatorial section (the plane of the stretch perpendicular to a: (x, z) for a = y) at t* = 1"),
    ("sliding_cross_t1", "largest |v_BL - v_SC| along the cross section ((x, y) for a = y) at t* = 1"),
    ("area_change_max_last", "largest |A/A_ref - 1| of the elastic layer's local area over the surface at the last snapshot"),
];

/// Every quantity a check or a sweep may name, with its meaning.
pub fn all_quantities() -> impl Iterator<Item = &'static (&'static str, &'static str)> {
    QUANTITIES
        .iter()
        .chain(super::shear_quantities::SHEAR_QUANTITIES.iter())
        .chain(super::shape_quantities::SHAPE_QUANTITIES.iter())
}

/// A time series table: column names (units stripped) and rows.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Parses a CSV with a header `name [unit],...`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut lines = text.lines();
        let header = lines.next().ok_or("empty file")?;
        let columns: Vec<String> = header
            .split(',')
            .map(|h| h.split(" [").next().unwrap_or(h).trim().to_string())
            .collect();
        let mut rows = Vec::new();
        for (i, l) in lines.enumerate() {
            if l.trim().is_empty() {
                continue;
            }
            let row: Vec<f64> = l
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("row {}: {e}", i + 2))?;
            if row.len() != columns.len() {
                return Err(format!(
                    "row {}: {} values for {} columns",
                    i + 2,
                    row.len(),
                    columns.len()
                ));
            }
            rows.push(row);
        }
        Ok(Self { columns, rows })
    }

    /// Appends the column `new` = column `of` divided by its first value (nothing if `of`
    /// is absent or the table empty).
    pub fn add_relative(&mut self, of: &str, new: &str) {
        let Some(k) = self.columns.iter().position(|c| c == of) else {
            return;
        };
        let Some(first) = self.rows.first().map(|r| r[k]) else {
            return;
        };
        self.columns.push(new.to_string());
        for r in &mut self.rows {
            let v = r[k] / first;
            r.push(v);
        }
    }

    /// The column `name`, or `None`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// The outputs of a finished case.
#[derive(Clone, Debug)]
pub struct CaseData {
    pub summary: serde_json::Value,
    /// `timeseries.csv` with the derived columns `zmax_rel = zmax / zmax(0)` and
    /// `theta_ellipsoid_over_pi` ([`super::shear_quantities::add_theta_ellipsoid`]).
    pub series: Table,
    /// `markers.csv` (empty when the run wrote none).
    pub markers: Table,
    /// The sampled surface at `t = 0` and at the snapshots (empty when the scene has no
    /// snapshots; [`super::snapshots`]).
    pub states: Vec<SampledState>,
}

impl CaseData {
    /// Reads `run/summary.json`, `run/timeseries.csv` and the snapshots of a cache entry
    /// of `case`.
    pub fn load(run_dir: &Path, case: &CaseDef) -> Result<Self, String> {
        let s = std::fs::read_to_string(run_dir.join("summary.json"))
            .map_err(|e| format!("summary.json: {e}"))?;
        let summary = serde_json::from_str(&s).map_err(|e| format!("summary.json: {e}"))?;
        let t = std::fs::read_to_string(run_dir.join("timeseries.csv"))
            .map_err(|e| format!("timeseries.csv: {e}"))?;
        let mut series = Table::parse(&t).map_err(|e| format!("timeseries.csv: {e}"))?;
        series.add_relative("zmax", "zmax_rel");
        super::shear_quantities::add_theta_ellipsoid(&mut series);
        let markers = match std::fs::read_to_string(run_dir.join("markers.csv")) {
            Ok(m) => Table::parse(&m).map_err(|e| format!("markers.csv: {e}"))?,
            Err(_) => Table::default(),
        };
        let states = if case.resolved.snapshots.is_empty() {
            Vec::new()
        } else {
            super::snapshots::load(run_dir, &case.resolved)?
        };
        Ok(Self {
            summary,
            series,
            markers,
            states,
        })
    }

    /// Every quantity of [`all_quantities`] (the pair quantities NaN: `insert_pair` of
    /// [`super::shear_quantities`] sets them).
    pub fn quantities(&self, case: &CaseDef) -> BTreeMap<&'static str, Value> {
        let s = &self.summary;
        let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let col = |n: &str| self.series.column(n).unwrap_or_default();
        let (t, theta, d) = (col("t"), col("theta_over_pi"), col("D"));
        let half = t.len() / 2;
        let late_d = &d[half.min(d.len())..];
        let (d_min, d_max) = min_max(late_d.iter().copied());
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let failed = !s["error"].is_null();
        let regime = if failed {
            "failed".to_string()
        } else {
            s["regime"].as_str().unwrap_or("undetermined").to_string()
        };
        let frequency = num(&s["frequency"]);
        let rate = case.resolved_rate();
        let jeffery_r = if regime == "tumbling" {
            jeffery_r(rate, frequency)
        } else {
            f64::NAN
        };
        let cls = &s["classification"];
        let mf = &s["bilayer_marker_frequency"];
        let membrane_frequency = mean(
            &mf.as_array()
                .map(|a| a.iter().map(num).collect::<Vec<_>>())
                .unwrap_or_default(),
        );
        let finite_or_nan = |v: f64| if v.is_finite() { v } else { f64::NAN };
        let mut q = BTreeMap::new();
        q.insert(
            "tumbling",
            Value::Num(if regime == "tumbling" { 1.0 } else { 0.0 }),
        );
        q.insert("regime", Value::Str(regime));
        q.insert("frequency", Value::Num(frequency));
        q.insert("jeffery_r", Value::Num(jeffery_r));
        q.insert("theta_mean", Value::Num(num(&cls["mean_theta_over_pi"])));
        q.insert(
            "theta_amplitude",
            Value::Num(num(&cls["amplitude_over_pi"])),
        );
        q.insert("theta_drift", Value::Num(num(&cls["drift_per_strain"])));
        q.insert(
            "theta_final",
            Value::Num(theta.last().copied().unwrap_or(f64::NAN)),
        );
        q.insert("half_turns", Value::Num(half_turns(&theta) as f64));
        q.insert("d_mean", Value::Num(mean(late_d)));
        q.insert(
            "d_amplitude",
            Value::Num(finite_or_nan(0.5 * (d_max - d_min))),
        );
        q.insert("d_min", Value::Num(finite_or_nan(d_min)));
        q.insert("d_max", Value::Num(finite_or_nan(d_max)));
        q.insert("d_final", Value::Num(d.last().copied().unwrap_or(f64::NAN)));
        q.insert(
            "max_sliding",
            Value::Num(col("max_sliding").into_iter().fold(f64::NAN, f64::max)),
        );
        q.insert("area_drift", Value::Num(num(&s["area_drift"])));
        q.insert("volume_drift", Value::Num(num(&s["volume_drift"])));
        // Absent from the summaries written before the projection existed: 0, as then.
        let step_stat = |k: &str| s["steps"][k].as_f64().unwrap_or(0.0).abs();
        q.insert("volume_flux", Value::Num(step_stat("volume_flux")));
        q.insert(
            "volume_projected",
            Value::Num(step_stat("volume_projected")),
        );
        q.insert("t_end", Value::Num(t.last().copied().unwrap_or(f64::NAN)));
        let non_finite = self.series.rows.iter().flatten().filter(|v| !v.is_finite());
        q.insert("non_finite", Value::Num(non_finite.count() as f64));
        q.insert("wall_s", Value::Num(num(&s["wall_s"])));
        q.insert("steps", Value::Num(num(&s["steps"]["accepted"])));
        q.insert("lambda", Value::Num(case.resolved.model.viscosity_ratio));
        q.insert("ca", Value::Num(rate));
        q.insert(
            "cf_star",
            Value::Num(if case.resolved.model.kind.is_double_layer() {
                case.resolved.model.friction
            } else {
                f64::NAN
            }),
        );
        q.insert("level", Value::Num(case.resolved.shape.level as f64));
        q.insert("membrane_frequency", Value::Num(membrane_frequency));
        self.extension_quantities(case, &mut q);
        super::shear_quantities::insert(self, case, &mut q);
        super::shape_quantities::insert(self, case, &mut q);
        debug_assert_eq!(q.len(), all_quantities().count());
        q
    }
}

impl CaseData {
    /// The elongation, energy and snapshot quantities (extension study; NaN where the run
    /// has no such data).
    fn extension_quantities(&self, case: &CaseDef, q: &mut BTreeMap<&'static str, Value>) {
        let col = |n: &str| self.series.column(n).unwrap_or_default();
        let (t, z, zr, e, eb) = (
            col("t"),
            col("zmax"),
            col("zmax_rel"),
            col("energy"),
            col("energy_bending"),
        );
        let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
        q.insert("zmax_final", Value::Num(last(&z)));
        q.insert("zmax_rel_final", Value::Num(last(&zr)));
        let z_at = |tt: f64| interpolate(&t, &zr, tt);
        q.insert("zmax_rel_t1", Value::Num(z_at(1.0)));
        q.insert("zmax_rel_t3", Value::Num(z_at(3.0)));
        q.insert("zmax_rel_t6", Value::Num(z_at(6.0)));
        let t_end = last(&t);
        q.insert(
            "zmax_rate_final",
            Value::Num((last(&zr) - z_at(t_end - 1.0)).abs()),
        );
        q.insert("zmax_growth_3_6", Value::Num(z_at(6.0) / z_at(3.0) - 1.0));
        let (has_min, k_min) = interior_minimum(&e, 0.01);
        q.insert(
            "energy_has_min",
            Value::Num(if has_min { 1.0 } else { 0.0 }),
        );
        let at_min = |v: &[f64]| {
            if has_min {
                v.get(k_min).copied().unwrap_or(f64::NAN)
            } else {
                f64::NAN
            }
        };
        q.insert("energy_min_zmax", Value::Num(at_min(&z)));
        q.insert("energy_min_zmax_rel", Value::Num(at_min(&zr)));
        q.insert(
            "energy_at_zrel_1p5",
            Value::Num(first_crossing(&zr, &e, 1.5)),
        );
        q.insert("energy_final", Value::Num(last(&e)));
        q.insert("bending_fraction_final", Value::Num(last(&eb) / last(&e)));
        let axis = case.resolved.shape.axis.index();
        let planes = extension_planes(case, axis);
        let first = self.states.first();
        let last_snap = self.states.last().filter(|s| s.time > 0.0);
        let dimple = |s: Option<&SampledState>, p: Option<SectionPlane>| match (s, p) {
            (Some(s), Some(p)) => s.dimple(p, axis),
            _ => f64::NAN,
        };
        let (axial, equatorial, cross) = match planes {
            Some((a, e, c)) => (Some(a), Some(e), Some(c)),
            None => (None, None, None),
        };
        q.insert("dimple_cross_0", Value::Num(dimple(first, cross)));
        q.insert("dimple_cross_last", Value::Num(dimple(last_snap, cross)));
        q.insert("dimple_axial_0", Value::Num(dimple(first, axial)));
        q.insert("dimple_axial_last", Value::Num(dimple(last_snap, axial)));
        let sliding = |s: Option<&SampledState>, p: Option<SectionPlane>| match (s, p) {
            (Some(s), Some(p)) => s.sliding_peak(p),
            _ => f64::NAN,
        };
        let at = |tt: f64| super::snapshots::at_time(&self.states, tt);
        q.insert("sliding_axial_t1", Value::Num(sliding(at(1.0), axial)));
        q.insert("sliding_axial_t2", Value::Num(sliding(at(2.0), axial)));
        q.insert("sliding_axial_last", Value::Num(sliding(last_snap, axial)));
        q.insert(
            "sliding_equatorial_t1",
            Value::Num(sliding(at(1.0), equatorial)),
        );
        q.insert("sliding_cross_t1", Value::Num(sliding(at(1.0), cross)));
        q.insert(
            "area_change_max_last",
            Value::Num(last_snap.map_or(f64::NAN, |s| s.area_change_max())),
        );
    }
}

/// The axial, equatorial and cross section planes of an extension with the discocyte's
/// axis `a` (index) and the stretch axis `s`, `a != s`: the plane of `a` and `s` (normal
/// to the third axis), the plane of `s` normal to `a`, and the plane normal to `s`. `None`
/// outside an extensional flow or when `a = s`.
fn extension_planes(
    case: &CaseDef,
    a: usize,
) -> Option<(SectionPlane, SectionPlane, SectionPlane)> {
    use crate::stokes::BackgroundFlow;
    let s = match case.resolved.flow {
        BackgroundFlow::AxisymmetricExtension { axis, .. }
        | BackgroundFlow::PlanarExtension { axis, .. } => axis.index(),
        _ => return None,
    };
    if a == s {
        return None;
    }
    let o = 3 - a - s;
    Some((
        SectionPlane::normal_to(o),
        SectionPlane::normal_to(a),
        SectionPlane::normal_to(s),
    ))
}

/// `y` where `x` first reaches `level` (interpolated; NaN if never).
pub fn first_crossing(x: &[f64], y: &[f64], level: f64) -> f64 {
    x.windows(2)
        .zip(y.windows(2))
        .find(|(w, _)| (w[0] - level) * (w[1] - level) <= 0.0 && w[0] != w[1])
        .map_or(f64::NAN, |(w, v)| {
            v[0] + (v[1] - v[0]) * (level - w[0]) / (w[1] - w[0])
        })
}

/// Whether `e` has an interior minimum: its smallest value lies below `e[0]` by more than
/// `drop` relative and is followed by a rise of more than `drop` relative (not the last
/// sample of a still-falling curve); with the index of the smallest value.
pub fn interior_minimum(e: &[f64], drop: f64) -> (bool, usize) {
    let Some((k, &m)) = e.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) else {
        return (false, 0);
    };
    let e0 = e[0];
    let after = e[k..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let scale = e0.abs().max(f64::MIN_POSITIVE);
    ((e0 - m) / scale > drop && (after - m) / scale > drop, k)
}

impl CaseDef {
    /// The scene's dimensionless flow rate.
    pub fn resolved_rate(&self) -> f64 {
        crate::observe::flow_rate(&self.resolved.flow)
    }
}

/// Jeffery's `r > 1` of an oblate body tumbling with `frequency` full turns per `t*` in a
/// shear of rate `rate`: `theta` advances by `pi` over `rate T/2 = pi (r + 1/r)`, so
/// `r + 1/r = rate / (2 pi frequency)`; NaN when that is below 2 (faster than any
/// spheroid) or not finite.
pub fn jeffery_r(rate: f64, frequency: f64) -> f64 {
    let s = rate.abs() / (2.0 * std::f64::consts::PI * frequency.abs());
    if s.is_finite() && s >= 2.0 {
        0.5 * (s + (s * s - 4.0).sqrt())
    } else {
        f64::NAN
    }
}

/// Jeffery's orbit `r tan theta = tan(rate t / (r + 1/r))`, continued through every half
/// turn: `theta/pi` at `rate t = phase`.
pub fn jeffery_theta_over_pi(r: f64, phase: f64) -> f64 {
    let a = phase / (r + 1.0 / r);
    let k = (a / std::f64::consts::PI + 0.5).floor();
    let base = (a - k * std::f64::consts::PI).tan().atan2(r);
    // atan2(tan(a'), r) with a' in (-pi/2, pi/2] gives theta in (-pi/2, pi/2].
    (base + k * std::f64::consts::PI) / std::f64::consts::PI
}

/// Passages of `theta/pi` through half-integers (each is half a turn).
pub fn half_turns(theta_over_pi: &[f64]) -> usize {
    theta_over_pi
        .windows(2)
        .map(|w| ((w[1] - 0.5).floor() - (w[0] - 0.5).floor()).abs() as usize)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `jeffery_r` inverts Jeffery's period, and the orbit has it.
    #[test]
    fn jeffery_period_round_trip() {
        for r in [1.5, 2.25, 4.15] {
            let rate = 5e-3;
            let f = rate / (2.0 * std::f64::consts::PI * (r + 1.0 / r));
            assert!((jeffery_r(rate, f) - r).abs() < 1e-12);
            // One full period of the orbit advances theta/pi by 2 (strain 2 pi (r + 1/r)).
            let period = 2.0 * std::f64::consts::PI * (r + 1.0 / r);
            let th0 = jeffery_theta_over_pi(r, 0.3);
            assert!((jeffery_theta_over_pi(r, 0.3 + period) - th0 - 2.0).abs() < 1e-12);
            // r tan theta = tan(phase/(r + 1/r)) at a generic phase.
            let ph = 1.1;
            let th = jeffery_theta_over_pi(r, ph) * std::f64::consts::PI;
            assert!((r * th.tan() - (ph / (r + 1.0 / r)).tan()).abs() < 1e-12);
        }
        assert!(jeffery_r(1.0, 1.0).is_nan());
    }

    #[test]
    fn half_turns_count_passages() {
        assert_eq!(half_turns(&[0.0, 0.4, 0.6, 1.2, 1.6, 2.4]), 2);
        assert_eq!(half_turns(&[0.0, -0.2, 0.1]), 0);
        assert_eq!(half_turns(&[0.0, 1.7]), 2);
    }

    #[test]
    fn interpolation_crossing_and_interior_minimum() {
        let x = [0.0, 1.0, 2.0, 4.0];
        let y = [1.0, 3.0, 2.0, 0.0];
        assert_eq!(interpolate(&x, &y, 0.5), 2.0);
        assert_eq!(interpolate(&x, &y, 3.0), 1.0);
        assert!(interpolate(&x, &y, 5.0).is_nan());
        // y at the first x reaching 1.5: between x = 1 and 2.
        assert_eq!(first_crossing(&x, &y, 1.5), 2.5);
        assert!(first_crossing(&x, &y, 9.0).is_nan());
        // A dip and rise: interior; a monotone rise or a still-falling curve: none.
        assert_eq!(interior_minimum(&[1.0, 0.9, 0.95, 2.0], 0.01), (true, 1));
        assert!(!interior_minimum(&[1.0, 1.1, 2.0], 0.01).0);
        assert!(!interior_minimum(&[1.0, 0.9, 0.8], 0.01).0);
        assert!(!interior_minimum(&[1.0, 0.995, 2.0], 0.01).0);
    }

    #[test]
    fn table_parses_units_and_rejects_ragged_rows() {
        let t = Table::parse("t [t*],D [1]\n0,0.1\n1,0.2\n").unwrap();
        assert_eq!(t.column("D").unwrap(), vec![0.1, 0.2]);
        assert!(Table::parse("t,D\n0\n").is_err());
    }
}
