//! The `concavity-field` panel (the paper's figure 25 b, d): the lipid bilayer velocity
//! `v_BL` (lab frame) inside the concavity at the snapshot of smallest D, projected on the
//! plane perpendicular to the concavity ([`crate::observe::concavity`]), seen from outside
//! (`e1` to the right, `e2` up, the axis towards the viewer; lengths in R relative to the
//! concavity's centre).
//!
//! Drawn: the concavity's boundary (grey; the edges of one projected triangle only), the
//! projected field as arrows at the nodes of a regular grid (about [`GRID`] nodes over the
//! region's bounding box; interpolated linearly in the projected triangle holding the node, a node
//! outside every triangle drawing none), the longest arrow 0.9 steps long and the others
//! in proportion (the largest speed is in the title), and the vortices (counter-clockwise
//! black, clockwise grey) with the saddles and nodes (hollow marks: `points` series).

use super::config::PanelSpec;
use super::figures::{case_by_name, model_color, StudyData};
use super::shape_quantities::concavity_at_dmin;
use crate::mesh::Point;
use crate::observe::concavity::{ConcavityFlow, DEFAULT_THRESHOLD};
use crate::observe::signal::min_max;
use crate::observe::vortices::{Kind, Sense};
use crate::plot::{colors, Axis, Fill, Panel, Rgb, Series};

/// About this many grid nodes over the region's bounding box.
const GRID: f64 = 130.0;

/// Checks a concavity-field panel: one case, `at = "d_min"`, no keys of other kinds.
pub fn check_panel(p: &PanelSpec, names: &[String]) -> Result<(), String> {
    if p.at.as_deref() != Some("d_min") {
        return Err(format!(
            "at = {:?}: a concavity-field panel is drawn at = \"d_min\"",
            p.at
        ));
    }
    if p.time.is_some()
        || p.plane.is_some()
        || p.times.is_some()
        || p.range.is_some()
        || p.view.is_some()
        || p.view_right.is_some()
    {
        return Err("a concavity-field panel takes at, series and labels only".into());
    }
    super::shape_figures::one_case(p, names, "concavity-field")
}

/// The edges of `flow`'s projected triangulation that belong to one triangle (its
/// boundary), as pairs of local vertex indices.
fn boundary_edges(flow: &ConcavityFlow) -> Vec<[usize; 2]> {
    let mut count = std::collections::BTreeMap::new();
    for t in &flow.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry([a.min(b), a.max(b)]).or_insert(0) += 1;
        }
    }
    count
        .into_iter()
        .filter(|&(_, n)| n == 1)
        .map(|(e, _)| e)
        .collect()
}

/// The concavity's boundary put back in 3D on its plane (`c + u e1 + w e2`: not on the
/// surface, but seen along the axis where the surface's boundary is), NaN-separated
/// segments for a line series.
pub fn outline_3d(flow: &ConcavityFlow) -> Vec<Point> {
    let [e1, e2] = flow.basis;
    // The region's vertices are stored projected; their height along the axis is not
    // needed for a view along the axis, which drops it.
    let lift = |k: usize| {
        let [u, w] = flow.points[k];
        flow.region.centre + u * e1 + w * e2
    };
    let mut out = Vec::new();
    for [i, j] in boundary_edges(flow) {
        out.push(lift(i));
        out.push(lift(j));
        out.push(Point::repeat(f64::NAN));
    }
    out
}

/// An arrow from `p` along `v` (axis units) as a polygon: a shaft of width `width` and a
/// head of length `min(0.4 |v|, 2.5 width)` and width `3 width`.
fn arrow(p: [f64; 2], v: [f64; 2], width: f64) -> Vec<(f64, f64)> {
    let len = v[0].hypot(v[1]);
    let (t, n) = ([v[0] / len, v[1] / len], [-v[1] / len, v[0] / len]);
    let head = (0.4 * len).min(2.5 * width);
    let at = |s: f64, q: f64| (p[0] + s * t[0] + q * n[0], p[1] + s * t[1] + q * n[1]);
    let (hw, sw) = (1.5 * width, 0.5 * width);
    vec![
        at(0.0, -sw),
        at(len - head, -sw),
        at(len - head, -hw),
        at(len, 0.0),
        at(len - head, hw),
        at(len - head, sw),
        at(0.0, sw),
    ]
}

/// The projected field at `q` from the first triangle holding it (barycentric
/// interpolation), preferring triangles seen from the front.
fn interpolate(flow: &ConcavityFlow, q: [f64; 2]) -> Option<[f64; 2]> {
    let mut back = None;
    for t in &flow.triangles {
        let [a, b, c] = t.map(|i| flow.points[i]);
        let det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        let l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (q[1] - a[1]) * (c[0] - a[0])) / det;
        let l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) / det;
        if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
            let [va, vb, vc] = t.map(|i| flow.vectors[i]);
            let v = [0, 1].map(|k| va[k] + l1 * (vb[k] - va[k]) + l2 * (vc[k] - va[k]));
            if det > 0.0 {
                return Some(v);
            }
            back.get_or_insert(v);
        }
    }
    back
}

/// A concavity-field panel (module documentation).
pub fn concavity_field_panel(
    p: &PanelSpec,
    all_names: &[String],
    d: &StudyData,
    panel: Panel,
) -> Result<Panel, String> {
    let name = super::shape_figures::the_case(p, all_names);
    let case = case_by_name(d, &name);
    let data = d.data[&name].as_ref().expect("present");
    let (st, flow) = concavity_at_dmin(data, case, DEFAULT_THRESHOLD)?
        .ok_or_else(|| format!("case {name} has no snapshot in the second half of its run"))?;
    let flow = flow.ok_or_else(|| format!("case {name} has no concavity at t* = {}", st.time))?;
    let color = model_color(case.resolved.model.kind);
    let (x0, x1) = min_max(flow.points.iter().map(|q| q[0]));
    let (y0, y1) = min_max(flow.points.iter().map(|q| q[1]));
    let step = ((x1 - x0) * (y1 - y0) / GRID).sqrt();
    let mut arrows = Vec::new();
    let (nx, ny) = (
        ((x1 - x0) / step).floor() as usize,
        ((y1 - y0) / step).floor() as usize,
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let q = [x0 + (i as f64 + 0.5) * step, y0 + (j as f64 + 0.5) * step];
            if let Some(v) = interpolate(&flow, q) {
                arrows.push((q, v));
            }
        }
    }
    let vmax = arrows
        .iter()
        .map(|(_, v)| v[0].hypot(v[1]))
        .fold(0.0, f64::max);
    let mut panel = panel;
    let width = 0.11 * step;
    for (q, v) in &arrows {
        let s = 0.9 * step / vmax;
        let v = [v[0] * s, v[1] * s];
        // Centred on the grid node.
        let base = [q[0] - 0.5 * v[0], q[1] - 0.5 * v[1]];
        if v[0].hypot(v[1]) > 0.05 * step {
            panel = panel.fill(Fill {
                points: arrow(base, v, width),
                color,
            });
        }
    }
    let mut edges = Vec::new();
    for [i, j] in boundary_edges(&flow) {
        let (a, b) = (flow.points[i], flow.points[j]);
        edges.extend([(a[0], a[1]), (b[0], b[1]), (f64::NAN, f64::NAN)]);
    }
    panel = panel.series(Series::line(colors::GREY, edges).label("concavity boundary"));
    let mark = |kind: Kind, sense: Option<Sense>| {
        flow.critical
            .iter()
            .filter(move |c| c.kind == kind && (kind != Kind::Vortex || c.sense == sense))
            .map(|c| (c.location[0], c.location[1]))
            .collect::<Vec<_>>()
    };
    let (ccw, cw) = flow.vortex_count();
    type Marks = (Vec<(f64, f64)>, Rgb, String);
    let marks: [Marks; 4] = [
        (
            mark(Kind::Vortex, Some(Sense::CounterClockwise)),
            colors::BLACK,
            format!("vortex, counter-clockwise ({ccw})"),
        ),
        (
            mark(Kind::Vortex, Some(Sense::Clockwise)),
            colors::GREY,
            format!("vortex, clockwise ({cw})"),
        ),
        (mark(Kind::Saddle, None), Rgb(0, 120, 200), "saddle".into()),
        (mark(Kind::Node, None), Rgb(200, 120, 0), "node".into()),
    ];
    for (pts, c, label) in marks {
        if !pts.is_empty() {
            panel = panel.series(Series::points(c, pts).label(label));
        }
    }
    let title = panel.title.clone().unwrap_or_else(|| case.label.clone());
    let verdict = match ccw + cw {
        0 => "no vortex".to_string(),
        n => format!("{n} vortices"),
    };
    let pad = 0.06 * (x1 - x0).max(y1 - y0);
    let mut panel = panel
        .title(format!(
            "{title} (t* = {:.2}): {verdict}, max |v| = {:.2} R/t*",
            st.time, vmax
        ))
        .equal_aspect(true);
    panel.x = Axis::linear(p.x_label.clone()).range(x0 - pad, x1 + pad);
    panel.y = Axis::linear(p.y_label.clone()).range(y0 - pad, y1 + 3.0 * pad);
    Ok(panel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arrow_ends_at_its_tip_and_has_the_given_width() {
        let poly = arrow([1.0, 2.0], [3.0, 4.0], 0.1);
        assert_eq!(poly.len(), 7);
        // The tip at base + v; the shaft's corners 0.05 either side of the base.
        assert!((poly[3].0 - 4.0).abs() < 1e-12 && (poly[3].1 - 6.0).abs() < 1e-12);
        let (a, b) = (poly[0], poly[6]);
        assert!(((a.0 - b.0).hypot(a.1 - b.1) - 0.1).abs() < 1e-12);
        assert!(((a.0 + b.0) / 2.0 - 1.0).abs() < 1e-12 && ((a.1 + b.1) / 2.0 - 2.0).abs() < 1e-12);
    }

    /// Two triangles of the unit square, a field linear in it.
    fn square() -> ConcavityFlow {
        let points = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let vectors: Vec<[f64; 2]> = points.iter().map(|p| [p[0] + 2.0 * p[1], -p[0]]).collect();
        ConcavityFlow {
            region: crate::observe::concavity::Region {
                vertices: vec![0, 1, 2, 3],
                triangles: vec![0, 1],
                area: 1.0,
                centre: Point::zeros(),
                axis: Point::z(),
                min_curvature: -1.0,
            },
            basis: [Point::x(), Point::y()],
            points,
            vectors,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            folded: 0,
            critical: Vec::new(),
        }
    }

    #[test]
    fn the_boundary_is_the_edges_of_one_triangle_and_the_field_is_interpolated() {
        let f = square();
        assert_eq!(boundary_edges(&f), vec![[0, 1], [0, 3], [1, 2], [2, 3]]);
        // A linear field is reproduced inside; nothing outside.
        let v = interpolate(&f, [0.25, 0.6]).unwrap();
        assert!((v[0] - (0.25 + 1.2)).abs() < 1e-12 && (v[1] + 0.25).abs() < 1e-12);
        assert!(interpolate(&f, [1.5, 0.5]).is_none());
        // The outline lies on the plane through the centre, here z = 0.
        let o = outline_3d(&f);
        assert_eq!(o.len(), 12);
        assert!(o.iter().filter(|p| p.x.is_finite()).all(|p| p.z == 0.0));
    }
}
