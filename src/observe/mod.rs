//! Observables of a membrane state (DESIGN.md section 3) and the regime classifier.
//!
//! # Orientation
//!
//! The tracked axis `a` is an eigenvector of the second moment of the enclosed volume about
//! its centroid, `Sigma = int (x - c)(x - c)^T dV` ([`crate::measures::Measures`]): the one
//! of smallest eigenvalue (the symmetry axis of an oblate discocyte, [`TrackedAxis::Short`])
//! or of largest (the long axis of a prolate or deformed sphere, [`TrackedAxis::Long`]).
//! Its sign is chosen continuous in time (`a_n . a_{n-1} >= 0`), starting with `a_y >= 0`.
//! When `a` is (nearly) along the vorticity axis `z`, its projection on the shear plane is
//! tiny and `theta` is ill-defined (noise); `phi` is the meaningful angle there.
//!
//! - Inclination `theta` (paper's figure 8): angle in the shear plane `(x, y)` between the
//!   projection of `a` and the velocity-gradient direction `y`, measured from `+y` towards
//!   `+x`: `theta = atan2(a_x, a_y)`, unwrapped so that it is continuous. In the shear
//!   `u = (Ca y, 0, 0)` (vorticity `-Ca e_z`) a rigid body rotates from `+y` to `+x`, so
//!   tumbling makes `theta` increase through `pi`.
//! - Orbit angle `phi = acos(a_z)`: angle between `a` and the vorticity axis `z`
//!   (`pi/2` for an axis in the shear plane).
//! - Inclination of the long axis to the flow direction, `atan2(l_y, l_x)` in
//!   `(-pi/2, pi/2]` (the angle of the capsule literature, `pi/4` at small Ca).
//! - Taylor parameter `D = (L - B)/(L + B)` from the semi-axes `a_k = sqrt(5 sigma_k / V)` of
//!   the ellipsoid with the same volume and second moment (`L` largest, `B` smallest).
//! - `xmax, ymax, zmax`: largest centroid-relative coordinate of the limit points of the
//!   control vertices.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
pub mod concavity;
pub mod convexity;
pub mod fit;
pub mod lobes;
pub mod section;
pub mod signal;
pub mod tracer;
pub mod vortices;

use crate::measures::Measures;
use crate::mesh::Point;
use crate::model::Energies;

/// Which principal axis to follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackedAxis {
    /// Smallest second moment (symmetry axis of an oblate body).
    Short,
    /// Largest second moment.
    Long,
}

impl TrackedAxis {
    /// Short axis for an oblate body (`sigma_min` further from `sigma_mid` than `sigma_max`
    /// is), long axis otherwise (prolate body, or a sphere: spread of the eigenvalues below
    /// 1e-6 relative).
    pub fn for_shape(second_moment: &[[f64; 3]; 3]) -> Self {
        let e = SymmetricEigen::new(Matrix3::from_fn(|i, j| second_moment[i][j]));
        let mut s = [e.eigenvalues[0], e.eigenvalues[1], e.eigenvalues[2]];
        s.sort_by(f64::total_cmp);
        // A sphere (spread below 1e-6 relative) has no axis yet: follow the long axis that
        // the flow will create.
        if s[2] - s[0] > 1e-6 * s[2].abs() && s[1] - s[0] > s[2] - s[1] {
            TrackedAxis::Short
        } else {
            TrackedAxis::Long
        }
    }
}

/// One sample of the observables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    pub t: f64,
    pub theta_over_pi: f64,
    pub phi_over_pi: f64,
    /// Inclination of the long axis to the flow direction `x`, over pi.
    pub inclination_over_pi: f64,
    #[serde(rename = "D")]
    pub taylor: f64,
    pub xmax: f64,
    pub ymax: f64,
    pub zmax: f64,
    pub area: f64,
    pub volume: f64,
    pub reduced_volume: f64,
    pub energy: f64,
    pub energy_bending: f64,
    pub energy_bilayer: f64,
    pub energy_cytoskeleton: f64,
    pub max_sliding: f64,
    pub volume_drift: f64,
    pub area_drift: f64,
}

/// Column names and units of [`Observables`] in CSV order.
pub const COLUMNS: [(&str, &str); 18] = [
    ("t", "t*"),
    ("theta_over_pi", "1"),
    ("phi_over_pi", "1"),
    ("inclination_over_pi", "1"),
    ("D", "1"),
    ("xmax", "R"),
    ("ymax", "R"),
    ("zmax", "R"),
    ("area", "R^2"),
    ("volume", "R^3"),
    ("reduced_volume", "1"),
    ("energy", "mu_s R^2"),
    ("energy_bending", "mu_s R^2"),
    ("energy_bilayer", "mu_s R^2"),
    ("energy_cytoskeleton", "mu_s R^2"),
    ("max_sliding", "R/t*"),
    ("volume_drift", "1"),
    ("area_drift", "1"),
];

impl Observables {
    /// Values in [`COLUMNS`] order.
    pub fn values(&self) -> [f64; 18] {
        [
            self.t,
            self.theta_over_pi,
            self.phi_over_pi,
            self.inclination_over_pi,
            self.taylor,
            self.xmax,
            self.ymax,
            self.zmax,
            self.area,
            self.volume,
            self.reduced_volume,
            self.energy,
            self.energy_bending,
            self.energy_bilayer,
            self.energy_cytoskeleton,
            self.max_sliding,
            self.volume_drift,
            self.area_drift,
        ]
    }
}

/// Principal axes of `Sigma`, eigenvalues ascending.
fn principal(second_moment: &[[f64; 3]; 3]) -> ([f64; 3], [Vector3<f64>; 3]) {
    let e = SymmetricEigen::new(Matrix3::from_fn(|i, j| second_moment[i][j]));
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    (
        idx.map(|k| e.eigenvalues[k]),
        idx.map(|k| e.eigenvectors.column(k).into_owned()),
    )
}

/// `D = (L - B)/(L + B)` with `a_k = sqrt(5 sigma_k / V)`.
pub fn taylor_parameter(second_moment: &[[f64; 3]; 3], volume: f64) -> f64 {
    let (s, _) = principal(second_moment);
    let l = (5.0 * s[2].max(0.0) / volume).sqrt();
    let b = (5.0 * s[0].max(0.0) / volume).sqrt();
    (l - b) / (l + b)
}

/// Follows the orientation through time (sign continuity and unwrapping of `theta`).
/// Serialisable, so that a resumed run continues the same unwrapping.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Observer {
    axis: TrackedAxis,
    previous: Option<Vector3<f64>>,
    previous_long: Option<Vector3<f64>>,
    theta: Option<f64>,
    area0: f64,
    volume0: f64,
}

impl Observer {
    /// Tracks `axis`; drifts are measured against `area0`, `volume0`.
    pub fn new(axis: TrackedAxis, area0: f64, volume0: f64) -> Self {
        Self {
            axis,
            previous: None,
            previous_long: None,
            theta: None,
            area0,
            volume0,
        }
    }

    /// The tracked axis.
    pub fn axis(&self) -> TrackedAxis {
        self.axis
    }

    /// Observables at time `t` from the measures, the limit points of the control
    /// vertices, the energies and the largest sliding velocity.
    pub fn sample(
        &mut self,
        t: f64,
        m: &Measures,
        limit_points: &[Point],
        energies: &Energies,
        max_sliding: f64,
    ) -> Observables {
        let (_, vecs) = principal(&m.second_moment);
        let mut a = match self.axis {
            TrackedAxis::Short => vecs[0],
            TrackedAxis::Long => vecs[2],
        };
        match self.previous {
            Some(p) if a.dot(&p) < 0.0 => a = -a,
            Some(_) => {}
            // First sample: the sign with a_y > 0 (a_x > 0 if a_y = 0), so that the
            // initial theta lies in (-pi/2, pi/2].
            None if a.y < 0.0 || (a.y == 0.0 && a.x < 0.0) => a = -a,
            None => {}
        }
        self.previous = Some(a);
        let mut l = vecs[2];
        if let Some(p) = self.previous_long {
            if l.dot(&p) < 0.0 {
                l = -l;
            }
        }
        self.previous_long = Some(l);
        let raw = a.x.atan2(a.y);
        let theta = match self.theta {
            None => raw,
            Some(prev) => {
                let mut th = raw;
                while th - prev > PI {
                    th -= 2.0 * PI;
                }
                while th - prev < -PI {
                    th += 2.0 * PI;
                }
                th
            }
        };
        self.theta = Some(theta);
        let mut incl = l.y.atan2(l.x);
        if incl > PI / 2.0 {
            incl -= PI;
        } else if incl <= -PI / 2.0 {
            incl += PI;
        }
        let c = Point::new(m.centroid[0], m.centroid[1], m.centroid[2]);
        let mut ext = [f64::NEG_INFINITY; 3];
        for p in limit_points {
            let d = p - c;
            for k in 0..3 {
                ext[k] = ext[k].max(d[k]);
            }
        }
        Observables {
            t,
            theta_over_pi: theta / PI,
            phi_over_pi: a.z.clamp(-1.0, 1.0).acos() / PI,
            inclination_over_pi: incl / PI,
            taylor: taylor_parameter(&m.second_moment, m.volume),
            xmax: ext[0],
            ymax: ext[1],
            zmax: ext[2],
            area: m.area,
            volume: m.volume,
            reduced_volume: m.reduced_volume,
            energy: energies.total,
            energy_bending: energies.bending,
            energy_bilayer: energies.bilayer_elastic + energies.area,
            energy_cytoskeleton: energies.cytoskeleton_elastic,
            max_sliding,
            volume_drift: m.volume / self.volume0 - 1.0,
            area_drift: m.area / self.area0 - 1.0,
        }
    }
}

/// Dynamic regime from the inclination history.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Regime {
    /// `theta` runs through `pi` (rotation of the whole body).
    Tumbling,
    /// `theta` oscillates about a mean (tank-treading with swinging) or is steady.
    TankTreading,
    /// Too short a history to tell.
    Undetermined,
}

/// Result of [`classify`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Classification {
    pub regime: Regime,
    /// Tumbling: full turns (`theta` advancing by `2 pi`) per `t*`. Tank-treading: frequency
    /// of the `theta` oscillation (swinging, 1/t*); 0 if no oscillation was resolved.
    pub frequency: f64,
    /// Mean of `theta/pi` over the analysed window.
    pub mean_theta_over_pi: f64,
    /// Half the peak-to-peak range of `theta/pi` over the window.
    pub amplitude_over_pi: f64,
    /// Drift of the inclination relative to the flow rate, `|d theta/dt| / |rate|` (radians
    /// per unit strain), from the least-squares slope of `theta` over the last half of the
    /// window (the last quarter of the run).
    pub drift_per_strain: f64,
}

/// The rate of a background flow (1/t*): the shear rate, the strain rate of the extensional
/// flows, the angular speed of a rotation; 0 for no flow or a uniform flow.
pub fn flow_rate(flow: &crate::stokes::BackgroundFlow) -> f64 {
    use crate::stokes::BackgroundFlow as F;
    match *flow {
        F::None | F::Uniform { .. } => 0.0,
        F::Rotation { omega } => {
            (omega[0] * omega[0] + omega[1] * omega[1] + omega[2] * omega[2]).sqrt()
        }
        F::Shear { rate }
        | F::PlanarExtension { rate, .. }
        | F::AxisymmetricExtension { rate, .. } => rate.abs(),
    }
}

/// Largest drift of the inclination, `|d theta/dt| / |rate|` in radians per unit strain
/// over the last half of the analysed window, that counts as a steady inclination.
///
/// Justification: a body that rotates with the flow turns at every phase of its orbit at
/// least as fast as Jeffery's slowest rate, `rate r^2/(1 + r^2)` for an aspect ratio
/// `r <= 1` (0.2 for r = 1/2, 0.055 for r = 1/4.15, the most elongated fit of the paper's
/// tumbling RBCs, 0.0099 for r = 1/10), so 1e-2 is not reached by a tumbling body of aspect
/// ratio above 1/10 at any point of its orbit, even when the window is shorter than a turn.
/// Measured at level 2 (neo-Hookean capsule, Ca = 0.05, lambda = 1, sampled every t*): at
/// t* = 20 the drift is 2.3e-2 (undetermined: D still grows by 2 % over the last 5 t*), at
/// t* = 30 it is 4.4e-3 (steady: D changes by 0.3 % over the last 5 t*). A first choice of
/// 1e-3 would have called the t* = 30 capsule undetermined, although its remaining change
/// of angle (drift times the relaxation time, about 1e-3 rad) is below what the level-2
/// observables resolve; at small Ca a membrane relaxation time of a few t* is a small
/// fraction of a strain unit, so the drift per unit strain overstates the unsteadiness.
pub const STEADY_DRIFT: f64 = 1e-2;

/// Least-squares slope of `y` against `t`.
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len().min(y.len()) as f64;
    let tm = t.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for (a, b) in t.iter().zip(y) {
        num += (a - tm) * (b - ym);
        den += (a - tm) * (a - tm);
    }
    if den > 0.0 {
        num / den
    } else {
        f64::NAN
    }
}

/// Classifies from samples `(t, theta/pi)` over the second half of the run (the first half
/// is taken as transient), for a flow of rate `rate` (1/t*; shear rate or strain rate).
/// Tumbling if `theta` changes by more than `pi` over the window (frequency from the
/// passages through `theta = pi/2 (mod pi)`, so the window should span at least one full
/// turn for an accurate value); tank-treading (swinging) with the oscillation frequency from
/// the crossings of the mean (two per period) when at least three crossings exist;
/// tank-treading with a steady inclination (frequency 0 here: the membrane rotation is
/// measured by the markers) when the drift `|d theta/dt|/|rate|` over the last half of the
/// window is below [`STEADY_DRIFT`]; otherwise undetermined (the run is too short or still
/// transient). Without a flow (`rate` 0 or not finite) steadiness cannot be judged against a
/// flow time: the drift is then measured per `t*` (rate taken as 1).
pub fn classify(t: &[f64], theta_over_pi: &[f64], rate: f64) -> Classification {
    let n = t.len().min(theta_over_pi.len());
    if n < 8 {
        return Classification {
            regime: Regime::Undetermined,
            frequency: f64::NAN,
            mean_theta_over_pi: f64::NAN,
            amplitude_over_pi: f64::NAN,
            drift_per_strain: f64::NAN,
        };
    }
    let start = n / 2;
    let (tw, th) = (&t[start..n], &theta_over_pi[start..n]);
    let dt = tw[tw.len() - 1] - tw[0];
    let mean = th.iter().sum::<f64>() / th.len() as f64;
    let (lo, hi) = signal::min_max(th.iter().copied());
    let amplitude = 0.5 * (hi - lo);
    let scale = if rate.is_finite() && rate != 0.0 {
        rate.abs()
    } else {
        1.0
    };
    let late = th.len() / 2;
    let drift = (PI * slope(&tw[late..], &th[late..])).abs() / scale;
    let change = th[th.len() - 1] - th[0];
    if change.abs() > 1.0 {
        // Passages of theta/pi through half-integers (one per half turn): the frequency of
        // whole periods between the first and last passage, unbiased by the non-uniform
        // angular speed of a Jeffery orbit; with fewer than 3 passages, the mean rate.
        let mut passages = Vec::new();
        for k in 1..th.len() {
            let (a, b) = (th[k - 1] - 0.5, th[k] - 0.5);
            let (fa, fb) = (a.floor(), b.floor());
            if fa != fb {
                let level = fa.max(fb);
                let s = (level - a) / (b - a);
                passages.push(tw[k - 1] + s * (tw[k] - tw[k - 1]));
            }
        }
        let frequency = if passages.len() >= 3 {
            0.5 * (passages.len() - 1) as f64 / (passages[passages.len() - 1] - passages[0])
        } else {
            change.abs() / 2.0 / dt
        };
        return Classification {
            regime: Regime::Tumbling,
            frequency,
            mean_theta_over_pi: mean,
            amplitude_over_pi: amplitude,
            drift_per_strain: drift,
        };
    }
    let mut crossings = Vec::new();
    for k in 1..th.len() {
        let (a, b) = (th[k - 1] - mean, th[k] - mean);
        if a == 0.0 || a * b < 0.0 {
            let s = if a == b { 0.0 } else { a / (a - b) };
            crossings.push(tw[k - 1] + s * (tw[k] - tw[k - 1]));
        }
    }
    let frequency = if crossings.len() >= 3 {
        let span = crossings[crossings.len() - 1] - crossings[0];
        0.5 * (crossings.len() - 1) as f64 / span
    } else if drift <= STEADY_DRIFT {
        // Steady inclination (tank-treading without swinging): no oscillation to time.
        0.0
    } else {
        // Neither a turn nor an oscillation nor a steady angle in the window: the run is
        // too short (or still transient) to tell.
        return Classification {
            regime: Regime::Undetermined,
            frequency: f64::NAN,
            mean_theta_over_pi: mean,
            amplitude_over_pi: amplitude,
            drift_per_strain: drift,
        };
    };
    Classification {
        regime: Regime::TankTreading,
        frequency,
        mean_theta_over_pi: mean,
        amplitude_over_pi: amplitude,
        drift_per_strain: drift,
    }
}

/// Marker vertices: for each axis `+x, +y, +z`, the control vertex whose limit point (relative
/// to `centroid`) makes the smallest angle with it. On the models whose mesh follows the
/// cytoskeleton (all but the pure vesicle) these are material points of the cytoskeleton.
pub fn marker_vertices(limit_points: &[Point], centroid: &Point) -> [usize; 3] {
    let mut out = [0usize; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut best = f64::NEG_INFINITY;
        for (i, p) in limit_points.iter().enumerate() {
            let d = p - centroid;
            let c = d[k] / d.norm();
            if c > best {
                best = c;
                *o = i;
            }
        }
    }
    out
}

/// Rotation frequency (turns per t*, positive in the sense of the shear vorticity, i.e.
/// from `+y` towards `+x`) of a point about the centroid in the shear plane, from samples
/// of its centroid-relative `(x, y)` over the second half of the samples. With `a(t)` the
/// unwrapped angle `atan2(x, y)` from the window's start `t_s` and `K >= 1` the whole turns
/// it makes in the window: `K / (t_K - t_s)`, `t_K` the first time `|a - a(t_s)|` reaches
/// `2 pi K` (linear between samples). For a periodic motion (a marker of a steadily
/// tank-treading or swinging membrane, whose angular speed varies along its orbit) that is
/// the period whatever the phase at `t_s`, where the advance over the whole window,
/// `(a(t_end) - a(t_s)) / (2 pi (t_end - t_s))`, errs by the part turn's share of the
/// non-uniformity: the two markers of the level-2 capsule at 55 1/s (1.5 turns in the
/// window) turn at 0.0438 and 0.0385 per t* by the advance, 0.04043 and 0.04042 by whole
/// turns (docs/design.md, "Tank-treading frequency by whole turns"). With less than one
/// whole turn in the window, the advance. `NaN` with fewer than 4 samples in the window.
pub fn rotation_frequency(t: &[f64], xy: &[(f64, f64)]) -> f64 {
    let n = t.len().min(xy.len());
    let start = n / 2;
    if n - start < 4 {
        return f64::NAN;
    }
    // The unwrapped angle from the window's start.
    let first = xy[start].0.atan2(xy[start].1);
    let mut angle = Vec::with_capacity(n - start);
    let mut prev = first;
    for &(x, y) in &xy[start..n] {
        let mut a = x.atan2(y);
        while a - prev > PI {
            a -= 2.0 * PI;
        }
        while a - prev < -PI {
            a += 2.0 * PI;
        }
        angle.push(a - first);
        prev = a;
    }
    let times = &t[start..n];
    let advance = angle[angle.len() - 1];
    let turns = (advance.abs() / (2.0 * PI)).floor();
    if turns < 1.0 {
        return advance / (2.0 * PI) / (times[times.len() - 1] - times[0]);
    }
    let (sign, target) = (advance.signum(), 2.0 * PI * turns);
    for k in 1..angle.len() {
        let (a0, a1) = (sign * angle[k - 1], sign * angle[k]);
        if a1 >= target {
            let t_k = times[k - 1] + (target - a0) / (a1 - a0) * (times[k] - times[k - 1]);
            return sign * turns / (t_k - times[0]);
        }
    }
    unreachable!("the last sample's angle reaches the whole turns it counts")
}
