//! A case's surface at its snapshot times (`run/snapshot_NNN.json`, [`crate::io::snapshot`])
//! and at `t = 0` (the scene's initial shape), sampled on the limit surface, with the plane
//! sections and the surface quantities the figures and checks use.
//!
//! Sections are taken through the centroid of the sampled points, in the coordinate
//! planes `xy`, `xz`, `yz` ([`crate::observe::section`]). The sliding velocity along a
//! section is `dv = v_BL - v_SC` (the paper's figure 5 caption); its scalar is `|dv|`
//! signed by `dv . t` with `t` the section's counter-clockwise tangent (the paper does not
//! say which scalar it plots).

use std::path::Path;

use crate::io::snapshot::{read_json, NodalSnapshot};
use crate::mesh::Point;
use crate::observe::convexity::{concavity, Concavity};
use crate::observe::section::{dimple_depth, plane_section, Plane, SectionLoop};
use crate::sample::{sample, SampledSurface};
use crate::scene::Resolved;
use crate::surface::LoopSurface;

/// Level of the sampled surface (the control mesh refined up to it): 10242 points, at which
/// a section's chordal error is ~2e-4 R ([`crate::observe::section`]), below a line width.
pub const SAMPLE_LEVEL: usize = 5;

/// A coordinate plane of a section, with the order of its two axes on the page: `Xy` draws
/// x to the right and y up, `Yx` the same plane with y to the right and x up (for a case
/// whose cell is turned by 90 degrees against another's, e.g. the extension's prolate
/// references, drawn as the paper's frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectionPlane {
    Xy,
    Xz,
    Yz,
    Yx,
    Zx,
    Zy,
}

impl SectionPlane {
    /// `"xy"`, `"xz"`, `"yz"`, and the same planes with their axes swapped on the page,
    /// `"yx"`, `"zx"`, `"zy"`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "xy" => Some(Self::Xy),
            "xz" => Some(Self::Xz),
            "yz" => Some(Self::Yz),
            "yx" => Some(Self::Yx),
            "zx" => Some(Self::Zx),
            "zy" => Some(Self::Zy),
            _ => None,
        }
    }

    /// The in-plane axes `(u, v)` drawn as abscissa and ordinate, and the normal axis
    /// (the section is the same for both orders; its loops run counter-clockwise about
    /// `+e_normal`).
    pub fn axes(self) -> (usize, usize, usize) {
        match self {
            Self::Xy => (0, 1, 2),
            Self::Xz => (0, 2, 1),
            Self::Yz => (1, 2, 0),
            Self::Yx => (1, 0, 2),
            Self::Zx => (2, 0, 1),
            Self::Zy => (2, 1, 0),
        }
    }

    /// The coordinate plane normal to the axis `k` (0, 1, 2).
    pub fn normal_to(k: usize) -> Self {
        match k {
            0 => Self::Yz,
            1 => Self::Xz,
            _ => Self::Xy,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Xy => "xy",
            Self::Xz => "xz",
            Self::Yz => "yz",
            Self::Yx => "yx",
            Self::Zx => "zx",
            Self::Zy => "zy",
        }
    }
}

/// The surface of a case at one time, sampled.
#[derive(Clone, Debug)]
pub struct SampledState {
    pub time: f64,
    pub points: Vec<Point>,
    pub triangles: Vec<[usize; 3]>,
    /// `v_BL - v_SC` at the points (zero at `t = 0`, where no velocity is stored).
    pub sliding: Vec<Point>,
    /// Nodal area change of the elastic layer, at the points (zero at `t = 0`).
    pub area_change: Vec<f64>,
    /// Centroid of the sample points.
    pub centre: Point,
    /// The state on the control points it was sampled from.
    pub nodal: NodalSnapshot,
    /// The smallest triangle quality of the control mesh ([`triangle_quality`]).
    pub mesh_quality: f64,
}

/// The quality `q = 4 sqrt(3) A / (l_1^2 + l_2^2 + l_3^2)` of a triangle: 1 for an
/// equilateral one, 0 for a degenerate one (`A` its area, `l_k` its edges).
pub fn triangle_quality(a: &Point, b: &Point, c: &Point) -> f64 {
    let area = 0.5 * (b - a).cross(&(c - a)).norm();
    let l2 = (b - a).norm_squared() + (c - b).norm_squared() + (a - c).norm_squared();
    if l2 > 0.0 {
        4.0 * 3f64.sqrt() * area / l2
    } else {
        0.0
    }
}

impl SampledState {
    /// The section by the coordinate plane `plane` through the centroid: its loops, the
    /// sliding velocity as their field 0.
    pub fn section(&self, plane: SectionPlane) -> Result<Vec<SectionLoop>, String> {
        let (_, _, n) = plane.axes();
        plane_section(
            &self.points,
            &self.triangles,
            &Plane::coordinate(self.centre, n),
            &[&self.sliding],
        )
        .map_err(|e| e.to_string())
    }

    /// Largest `|v_BL - v_SC|` along the section by `plane` (NaN if it misses the surface).
    pub fn sliding_peak(&self, plane: SectionPlane) -> f64 {
        match self.section(plane) {
            Ok(loops) => loops
                .iter()
                .flat_map(|l| l.fields[0].iter().map(|v| v.norm()))
                .fold(f64::NAN, f64::max),
            Err(_) => f64::NAN,
        }
    }

    /// The dimple depth ([`dimple_depth`]) of the section by `plane` across the symmetry
    /// axis `axis` (0, 1, 2), which must lie in the plane (NaN otherwise).
    pub fn dimple(&self, plane: SectionPlane, axis: usize) -> f64 {
        let (u, v, _) = plane.axes();
        let along = if axis == u {
            v
        } else if axis == v {
            u
        } else {
            return f64::NAN;
        };
        let unit = |k: usize| {
            let mut e = Point::zeros();
            e[k] = 1.0;
            e
        };
        match self.section(plane) {
            Ok(loops) if !loops.is_empty() => {
                dimple_depth(&loops[0], &unit(along), &unit(axis), &self.centre, 400)
                    .unwrap_or(f64::NAN)
            }
            _ => f64::NAN,
        }
    }

    /// The concavities ([`crate::observe::convexity`]) of the section by `plane` through
    /// the centroid (its first loop; `None` if it misses the surface).
    pub fn concavity(&self, plane: SectionPlane) -> Option<Concavity> {
        let (u, v, _) = plane.axes();
        let loops = self.section(plane).ok()?;
        let pts: Vec<[f64; 2]> = loops
            .first()?
            .points
            .iter()
            .map(|p| [p[u] - self.centre[u], p[v] - self.centre[v]])
            .collect();
        concavity(&pts)
    }

    /// Largest `|A/A_ref - 1|` over the surface.
    pub fn area_change_max(&self) -> f64 {
        self.area_change
            .iter()
            .fold(f64::NAN, |m, v| m.max(v.abs()))
    }
}

/// Samples a snapshot (or the initial shape: velocities and area change zero) refined
/// `refine` times.
fn sampled(surface: &LoopSurface, snap: &NodalSnapshot, refine: usize) -> SampledState {
    let s = sample(surface, &snap.positions, refine);
    let dv: Vec<Point> = snap
        .bilayer_velocity
        .iter()
        .zip(&snap.cytoskeleton_velocity)
        .map(|(b, c)| b - c)
        .collect();
    let sliding = sample(surface, &dv, refine).points;
    let area: Vec<Point> = snap
        .area_change
        .iter()
        .map(|&a| Point::new(a, 0.0, 0.0))
        .collect();
    let area_change = sample(surface, &area, refine)
        .points
        .iter()
        .map(|p| p.x)
        .collect();
    let centre = s.points.iter().sum::<Point>() / s.points.len() as f64;
    let x = &snap.positions;
    let mesh_quality = surface
        .mesh()
        .triangles()
        .iter()
        .map(|t| triangle_quality(&x[t[0]], &x[t[1]], &x[t[2]]))
        .fold(f64::INFINITY, f64::min);
    SampledState {
        mesh_quality,
        time: snap.time,
        points: s.points,
        triangles: s.triangles,
        sliding,
        area_change,
        centre,
        nodal: snap.clone(),
    }
}

/// The initial shape and every `snapshot_NNN.json` of `run_dir`, in time order. Cases
/// without snapshots give the initial shape only; a run that stopped (a numerical failure)
/// before a snapshot time has the snapshots up to there (snapshots are written in time
/// order, and the cache's manifest guards a finished run's files).
pub fn load(run_dir: &Path, scene: &Resolved) -> Result<Vec<SampledState>, String> {
    let shape = scene.shape.build().map_err(|e| e.to_string())?;
    let n = shape.control.len();
    let initial = NodalSnapshot {
        time: 0.0,
        positions: shape.control.clone(),
        bilayer_velocity: vec![Point::zeros(); n],
        cytoskeleton_velocity: vec![Point::zeros(); n],
        area_change: vec![0.0; n],
    };
    let refine = SAMPLE_LEVEL.saturating_sub(scene.shape.level);
    let mut out = vec![sampled(&shape.surface, &initial, refine)];
    for k in 0..scene.snapshots.len() {
        let p = run_dir.join(format!("snapshot_{k:03}.json"));
        if !p.exists() {
            break;
        }
        let f = std::fs::File::open(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        let snap =
            read_json(std::io::BufReader::new(f)).map_err(|e| format!("{}: {e}", p.display()))?;
        if snap.positions.len() != n {
            return Err(format!(
                "{}: {} control points, the scene's shape has {n}",
                p.display(),
                snap.positions.len()
            ));
        }
        out.push(sampled(&shape.surface, &snap, refine));
    }
    Ok(out)
}

/// The surface of `st` sampled at [`SAMPLE_LEVEL`] (points, triangles, outward normals,
/// the same points as `st.points`) and the lipid bilayer velocity `v_BL` at its points, in
/// the lab frame (the snapshot's velocities as stored).
pub fn bilayer_field(
    scene: &Resolved,
    st: &SampledState,
) -> Result<(SampledSurface, Vec<Point>), String> {
    let shape = scene.shape.build().map_err(|e| e.to_string())?;
    let refine = SAMPLE_LEVEL.saturating_sub(scene.shape.level);
    let geo = sample(&shape.surface, &st.nodal.positions, refine);
    let v = sample(&shape.surface, &st.nodal.bilayer_velocity, refine).points;
    Ok((geo, v))
}

/// The state at time `t` (within `1e-6` relative), if sampled.
pub fn at_time(states: &[SampledState], t: f64) -> Option<&SampledState> {
    states
        .iter()
        .find(|s| (s.time - t).abs() <= 1e-6 * t.abs().max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every plane name parses back to itself; a swapped plane has its partner's normal
    /// and its two axes the other way round; the normal is the axis not drawn.
    #[test]
    fn swapped_planes_draw_the_same_plane_the_other_way_round() {
        for (a, b) in [("xy", "yx"), ("xz", "zx"), ("yz", "zy")] {
            let (pa, pb) = (
                SectionPlane::parse(a).unwrap(),
                SectionPlane::parse(b).unwrap(),
            );
            assert_eq!((pa.name(), pb.name()), (a, b));
            let ((u, v, n), (ub, vb, nb)) = (pa.axes(), pb.axes());
            assert_eq!((ub, vb, nb), (v, u, n));
            assert_eq!(u + v + n, 3, "{a}: three distinct axes");
            assert_eq!(SectionPlane::normal_to(n), pa);
            let letter = |k: usize| ["x", "y", "z"][k];
            assert_eq!(format!("{}{}", letter(ub), letter(vb)), b);
        }
        assert!(SectionPlane::parse("xx").is_none());
    }

    /// 1 for an equilateral triangle, sqrt(3)/2 for the right isosceles one, 0 when flat.
    #[test]
    fn triangle_quality_of_known_triangles() {
        let p = |x: f64, y: f64| Point::new(x, y, 0.0);
        let eq = triangle_quality(&p(0.0, 0.0), &p(1.0, 0.0), &p(0.5, 0.75f64.sqrt()));
        assert!((eq - 1.0).abs() < 1e-14);
        let right = triangle_quality(&p(0.0, 0.0), &p(1.0, 0.0), &p(0.0, 1.0));
        assert!((right - 0.75f64.sqrt()).abs() < 1e-14);
        assert_eq!(
            triangle_quality(&p(0.0, 0.0), &p(1.0, 0.0), &p(2.0, 0.0)),
            0.0
        );
    }
}
