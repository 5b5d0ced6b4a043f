//! `rbcflow bench jeffery`: one Jeffery period of a nearly rigid oblate spheroid, the
//! issue-5 benchmark of the linearly implicit scheme (one period at N = 3 within 30 minutes
//! on 2 cores).
//!
//! Set-up: the capsule of Table 1 (Skalak G_s = 1, C = 80, K = 5.03e-3, k_s = 1e3/6) on the
//! spheroid `X^2 + Y^2 + 4 Z^2 = 1` (axis ratio `r = 1/2`) as its own reference, symmetry
//! axis along the velocity gradient `y`, `lambda = 1`, simple shear `Ca = 0.01`: the elastic
//! deformation is `O(Ca)`, so the body is nearly rigid.
//!
//! Jeffery (1922) for the symmetry axis `p = (sin theta, cos theta, 0)` of a rigid spheroid
//! of axis ratio `a` in `u = (Ca y, 0, 0)`: `dtheta/dt = (Ca/2)(1 + beta cos 2 theta)` with
//! `beta = (a^2 - 1)/(a^2 + 1)`, whose solution from `theta(0) = 0` is
//! `tan theta = a tan(omega t)`, `omega = Ca/(a + 1/a)`: `theta` gains `2 pi` in the period
//! `T = 2 pi (a + 1/a)/Ca` (= 1570.8 t* here; [`crate::validation::jeffery_theta`]).
//!
//! The elastic membrane first takes up `O(Ca)` of the rotation as strain (a lag of
//! `theta` behind Jeffery's solution set in the first ~15 t*, 0.01 pi at N = 2, constant
//! afterwards): it is physics, not a numerical error, and vanishes as `Ca -> 0`. The period
//! is therefore measured free of that lag, from passages of `theta` through multiples of
//! `pi/2` half a turn apart ([`crate::validation::observed_period`]).
//!
//! Records: `level`, `scheme`, `tolerance`, `t_end`, `period_jeffery`, `period_measured`
//! (crossing times interpolated between 200 samples per period), `period_error`
//! (relative), `full_turn_time` (when `theta` reaches `2 pi`, lag included),
//! `max_theta_error_over_pi` (largest `|theta - theta_J|/pi` over the samples, lag
//! included), `steps`, `rejected`, `evaluations`, `jacobians`, `wall_s`,
//! `s_per_step`, `volume_drift`, `area_drift`.

use std::f64::consts::PI;

use serde_json::{json, Value};

use super::{check_level, BenchError};
use crate::observe::Observables;
use crate::scene::{simulate, Scene};
use crate::sim::Scheme;
use crate::validation::{jeffery_deviation, jeffery_period, observed_period};

/// Levels accepted by the benchmark.
pub const LEVELS: (usize, usize) = (1, 4);
/// Shear rate (capillary number).
pub const CA: f64 = 0.01;
/// The spheroid `X^2 + Y^2 + r^2 Z^2 = 1` (axis ratio `1/r`).
pub const ASPECT: f64 = 2.0;

/// Runs one period at `level` with `scheme` and `tolerance`; `periods` (> 0) scales the
/// end time. `progress` sees every sample. The run is a scene ([`crate::scene::simulate`]).
pub fn run(
    level: usize,
    scheme: Scheme,
    tolerance: f64,
    periods: f64,
    progress: &mut dyn FnMut(&Observables),
) -> Result<Vec<Value>, BenchError> {
    check_level(level, LEVELS)?;
    let period = jeffery_period(ASPECT, CA);
    let t_end = periods * period;
    let scheme_key = scheme.key();
    // Rigid rotation moves control points far without deforming the mesh: the displacement
    // cap (`cfl`) would bind long before the accuracy does, hence cfl = 1.
    let text = format!(
        r#"
[shape]
kind = "spheroid"
aspect = {ASPECT}
axis = "y"
level = {level}
[model]
kind = "capsule"
reference = "initial"
[flow]
kind = "shear"
rate = {CA}
viscosity_ratio = 1.0
[time]
end = {t_end}
scheme = "{scheme_key}"
tolerance = {tolerance}
max_step = {max_step}
cfl = 1.0
[output]
every = {every}
"#,
        max_step = period / 20.0,
        every = period / 200.0,
    );
    let scene = Scene::from_toml(&text)
        .and_then(|s| s.resolve())
        .map_err(|e| BenchError::Scene(Box::new(e)))?;
    let sim = simulate(&scene, progress).map_err(|e| BenchError::Scene(Box::new(e)))?;
    let (samples, stats, wall_s) = (sim.samples, sim.steps, sim.wall_s);
    let drifts = samples.iter().fold((0.0f64, 0.0f64), |d, o| {
        (d.0.max(o.volume_drift.abs()), d.1.max(o.area_drift.abs()))
    });
    let max_err = jeffery_deviation(&samples, ASPECT, CA) / PI;
    let ts: Vec<f64> = samples.iter().map(|o| o.t).collect();
    let th: Vec<f64> = samples.iter().map(|o| o.theta_over_pi).collect();
    let period_measured = observed_period(&ts, &th);
    let full_turn = ts.windows(2).zip(th.windows(2)).find_map(|(t, a)| {
        (a[0] < 2.0 && a[1] >= 2.0).then(|| t[0] + (t[1] - t[0]) * (2.0 - a[0]) / (a[1] - a[0]))
    });
    Ok(vec![json!({
        "level": level,
        "scheme": scheme,
        "tolerance": tolerance,
        "t_end": t_end,
        "period_jeffery": period,
        "period_measured": period_measured,
        "period_error": period_measured.map(|p| p / period - 1.0),
        "full_turn_time": full_turn,
        "max_theta_error_over_pi": max_err,
        "steps": stats.accepted,
        "rejected": stats.rejected,
        "evaluations": stats.evaluations,
        "jacobians": stats.jacobians,
        "wall_s": wall_s,
        "s_per_step": wall_s / stats.accepted.max(1) as f64,
        "volume_drift": drifts.0,
        "area_drift": drifts.1,
    })])
}
