//! The panels drawn from a case's surface rather than its time series: plane sections
//! (the paper's figures 2-4, 10, 11, 13, 14, 17), the sliding speed along them (figure 5)
//! and shaded 3D views coloured by the local area change (figures 6, 12, 15). Data:
//! [`super::snapshots`].
//!
//! Coordinates are relative to the centroid of the sampled surface, in units of `R`. The
//! 3D view is an orthographic projection seen from the direction `w` (the panel's `view`;
//! default `(cos e, sin e, 0)`, `e` = 50 degrees above the `x` axis towards the
//! discocyte's axis `y`), the panel's `view_right` (default the stretch axis `z`, made
//! normal to `w`) to the right; facets facing away are culled, the rest drawn far to near
//! (painter's order, exact for a convex surface and for the views drawn here, where no
//! facet facing the viewer is hidden behind another), shaded by `0.45 + 0.55 |n . w|`.

use super::case::match_cases;
use super::config::{PanelKind, PanelSpec};
use super::figures::{case_by_name, model_color, parse_mark, StudyData};
use super::snapshots::{at_time, SampledState, SectionPlane};
use crate::mesh::Point;
use crate::observe::signal::min_max;
use crate::plot::{colors, Axis, ColorBar, Fill, Mark, Panel, Rgb, Series};
use crate::sample::sample;

/// Level of the surface drawn in a 3D view (5120 facets: smooth at panel size, and an SVG
/// of a few MB).
const VIEW_LEVEL: usize = 4;
/// Elevation of the viewing direction above the `x` axis towards `y` (degrees).
const VIEW_ELEVATION_DEG: f64 = 50.0;

/// Checks the keys of a panel that only some kinds use (`names`: the study's cases).
pub fn check_panel(p: &PanelSpec, names: &[String]) -> Result<(), String> {
    for (k, r) in [("x_range", p.x_range), ("y_range", p.y_range)] {
        if let Some([a, b]) = r {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(format!("{k} = [{a}, {b}]: give [min, max] with min < max"));
            }
        }
    }
    if p.kind != PanelKind::Surface && (p.view_axis.is_some() || p.field.is_some()) {
        return Err("view_axis and field are keys of surface panels only".into());
    }
    if p.kind == PanelKind::ConcavityField {
        return super::concavity_figures::check_panel(p, names);
    }
    let shape_kind = matches!(
        p.kind,
        PanelKind::Section | PanelKind::SectionField | PanelKind::Surface
    );
    if !shape_kind {
        if p.plane.is_some()
            || p.time.is_some()
            || p.at.is_some()
            || p.times.is_some()
            || p.range.is_some()
        {
            return Err("plane, time, at, times and range are keys of section, section-field and surface panels only".into());
        }
        if p.view.is_some() || p.view_right.is_some() {
            return Err("view and view_right are keys of surface panels only".into());
        }
        if p.y.is_empty() {
            return Err("a timeseries or sweep panel needs y".into());
        }
        return Ok(());
    }
    let time_ok = |t: f64| t.is_finite() && t >= 0.0;
    match p.kind {
        PanelKind::Section | PanelKind::SectionField => {
            let plane = p.plane.as_deref().unwrap_or("");
            if SectionPlane::parse(plane).is_none() {
                return Err(format!(
                    "plane = {plane:?} (allowed: \"xy\", \"xz\", \"yz\", or swapped on the page: \"yx\", \"zx\", \"zy\")"
                ));
            }
        }
        _ => {}
    }
    match p.kind {
        PanelKind::Section | PanelKind::Surface => match (p.time, p.at.as_deref()) {
            (Some(t), None) if time_ok(t) => {}
            (None, Some("d_min" | "d_max")) => {}
            (t, at) => {
                return Err(format!(
                    "time = {t:?}, at = {at:?}: give a time >= 0 (t*) or at = \"d_min\" | \"d_max\""
                ))
            }
        },
        _ => {
            let times = p.times.as_deref().unwrap_or(&[]);
            if times.is_empty() || times.len() > 3 || !times.iter().all(|&t| time_ok(t)) {
                return Err(format!(
                    "times = {times:?}: give one to three snapshot times >= 0"
                ));
            }
            let x = p.x.as_deref().unwrap_or("");
            if !matches!(x, "x" | "y" | "z") {
                return Err(format!("x = {x:?} (allowed: \"x\", \"y\", \"z\")"));
            }
        }
    }
    if p.kind != PanelKind::Surface && (p.view.is_some() || p.view_right.is_some()) {
        return Err("view and view_right are keys of surface panels only".into());
    }
    if p.kind == PanelKind::Surface {
        match (
            p.view_axis.as_deref(),
            p.view.is_some() || p.view_right.is_some(),
        ) {
            (None, _) | (Some("concavity"), false) => {}
            (other, _) => {
                return Err(format!(
                    "view_axis = {other:?}: allowed \"concavity\", without view and view_right"
                ))
            }
        }
        if !matches!(
            p.field.as_deref(),
            None | Some("area-change" | "bilayer-speed")
        ) {
            return Err(format!(
                "field = {:?} (allowed: \"area-change\", \"bilayer-speed\")",
                p.field
            ));
        }
        let w = p.view.map(Point::from).unwrap_or(Point::x());
        let r = p.view_right.map(Point::from).unwrap_or(Point::z());
        let usable = w.norm() > 0.0
            && w.iter().all(|v| v.is_finite())
            && w.cross(&r).norm() > 1e-6 * w.norm() * r.norm();
        if !usable {
            return Err(format!(
                "view = {:?}, view_right = {:?}: give a nonzero view direction and a right direction not parallel to it",
                p.view, p.view_right
            ));
        }
        match p.range {
            Some([a, b]) if a.is_finite() && b.is_finite() && a < b => {}
            other => return Err(format!("range = {other:?}: give [min, max] with min < max")),
        }
        one_case(p, names, "surface")?;
    }
    Ok(())
}

/// The one case of a panel checked by [`one_case`].
pub fn the_case(p: &PanelSpec, all_names: &[String]) -> String {
    p.series
        .iter()
        .flat_map(|s| match_cases(all_names, &s.cases))
        .next()
        .expect("checked: one case")
}

/// An error unless the series of a `kind` panel match exactly one case.
pub fn one_case(p: &PanelSpec, names: &[String], kind: &str) -> Result<(), String> {
    let n: usize = p
        .series
        .iter()
        .map(|s| match_cases(names, &s.cases).len())
        .sum();
    if n != 1 {
        return Err(format!(
            "a {kind} panel draws one case; its series match {n}"
        ));
    }
    Ok(())
}

fn axis_index(name: &str) -> usize {
    match name {
        "x" => 0,
        "y" => 1,
        _ => 2,
    }
}

/// The state a section or surface panel draws for case `name`: at its `time`, or the
/// second half's snapshot of smallest or largest D (`at`), with the time it was taken at.
fn panel_state<'a>(
    p: &PanelSpec,
    d: &'a StudyData,
    name: &str,
) -> Result<&'a SampledState, String> {
    match p.at.as_deref() {
        Some(which) => {
            let data = d.data[name].as_ref().expect("present");
            super::shape_quantities::late_extreme(data, which == "d_max")
                .ok_or_else(|| format!("case {name} has no snapshot in the second half of its run"))
        }
        None => state_at(d, name, p.time.expect("checked")),
    }
}

/// The state of a case at `t`, or an error naming what is missing.
fn state_at<'a>(d: &'a StudyData, name: &str, t: f64) -> Result<&'a SampledState, String> {
    let data = d.data[name].as_ref().expect("present");
    at_time(&data.states, t).ok_or_else(|| {
        format!(
            "case {name} has no snapshot at t* = {t} (snapshots at {:?})",
            data.states.iter().map(|s| s.time).collect::<Vec<_>>()
        )
    })
}

/// A section panel (module documentation).
pub fn section_panel(
    p: &PanelSpec,
    all_names: &[String],
    d: &StudyData,
    mut panel: Panel,
) -> Result<Panel, String> {
    let plane = SectionPlane::parse(p.plane.as_deref().unwrap_or("")).expect("checked");
    let (u, v, _) = plane.axes();
    for s in &p.series {
        for name in match_cases(all_names, &s.cases) {
            let st = panel_state(p, d, &name)?;
            let case = case_by_name(d, &name);
            let mark = s.mark.as_deref().and_then(parse_mark).unwrap_or(Mark::Line);
            let loops = st.section(plane)?;
            for (k, lp) in loops.iter().enumerate() {
                let pts = lp
                    .points
                    .iter()
                    .chain(lp.points.first())
                    .map(|q| (q[u] - st.centre[u], q[v] - st.centre[v]));
                let mut series = Series::new(mark, model_color(case.resolved.model.kind), pts);
                if k == 0 {
                    series = series.label(s.label.clone().unwrap_or_else(|| case.label.clone()));
                }
                panel = panel.series(series);
            }
        }
    }
    Ok(panel.equal_aspect(true))
}

/// A section-field panel: the signed sliding speed along the section (module
/// documentation).
pub fn section_field_panel(
    p: &PanelSpec,
    all_names: &[String],
    d: &StudyData,
    mut panel: Panel,
) -> Result<Panel, String> {
    let plane = SectionPlane::parse(p.plane.as_deref().unwrap_or("")).expect("checked");
    let x = axis_index(p.x.as_deref().unwrap_or("x"));
    let marks = [Mark::Line, Mark::Dashed, Mark::Points];
    for s in &p.series {
        for name in match_cases(all_names, &s.cases) {
            let case = case_by_name(d, &name);
            let base = s.label.clone().unwrap_or_else(|| case.label.clone());
            for (k, &t) in p.times.as_deref().expect("checked").iter().enumerate() {
                let st = state_at(d, &name, t)?;
                let loops = st.section(plane)?;
                let Some(lp) = loops.first() else {
                    return Err(format!(
                        "the {} section of {name} at t* = {t} is empty",
                        plane.name()
                    ));
                };
                let n = lp.points.len();
                let pts = (0..=n).map(|i| {
                    let i = i % n;
                    let dv = lp.fields[0][i];
                    let sign = if dv.dot(&lp.tangent(i)) < 0.0 {
                        -1.0
                    } else {
                        1.0
                    };
                    (lp.points[i][x] - st.centre[x], sign * dv.norm())
                });
                panel = panel.series(
                    Series::new(marks[k], model_color(case.resolved.model.kind), pts)
                        .label(format!("{base}, t* = {t}")),
                );
            }
        }
    }
    Ok(panel)
}

/// A projected facet: depth along the viewing direction, corners on the screen, colour.
type Facet = (f64, Vec<(f64, f64)>, Rgb);

/// Orthographic view basis `(right, up, toward the viewer)` (module documentation):
/// `w` normalised, `right` made normal to it (Gram-Schmidt), `up = w x right`.
fn view_basis(view: Option<[f64; 3]>, right: Option<[f64; 3]>) -> (Point, Point, Point) {
    let e = VIEW_ELEVATION_DEG.to_radians();
    let w = view.map_or(Point::new(e.cos(), e.sin(), 0.0), Point::from);
    let w = w / w.norm();
    let r = right.map_or(Point::z(), Point::from);
    let r = r - w * r.dot(&w);
    let r = r / r.norm();
    let up = w.cross(&r);
    (r, up, w)
}

/// A surface panel: the shaded, coloured 3D view of one case (module documentation).
pub fn surface_panel(
    p: &PanelSpec,
    all_names: &[String],
    d: &StudyData,
    mut panel: Panel,
) -> Result<Panel, String> {
    let [lo, hi] = p.range.expect("checked");
    let name = the_case(p, all_names);
    let case = case_by_name(d, &name);
    let st = panel_state(p, d, &name)?;
    let shape = case.resolved.shape.build().map_err(|e| e.to_string())?;
    let refine = VIEW_LEVEL.saturating_sub(case.resolved.shape.level);
    let geo = sample(&shape.surface, &st.nodal.positions, refine);
    let speed = p.field.as_deref() == Some("bilayer-speed");
    let values: Vec<f64> = if speed {
        sample(&shape.surface, &st.nodal.bilayer_velocity, refine)
            .points
            .iter()
            .map(|v| v.norm())
            .collect()
    } else {
        let field: Vec<Point> = st
            .nodal
            .area_change
            .iter()
            .map(|&a| Point::new(a, 0.0, 0.0))
            .collect();
        sample(&shape.surface, &field, refine)
            .points
            .iter()
            .map(|q| q.x)
            .collect()
    };
    // The colour of a value: diverging about the range's middle, or sequential.
    let colour = |v: f64| {
        if speed {
            colors::sequential((v - lo) / (hi - lo))
        } else {
            colors::diverging((v - 0.5 * (lo + hi)) / (0.5 * (hi - lo)))
        }
    };
    let mut outline: Vec<Point> = Vec::new();
    let (r, up, w) = match p.view_axis.as_deref() {
        Some(_) => {
            let data = d.data[&name].as_ref().expect("present");
            let (_, flow) = super::shape_quantities::concavity_at_dmin(
                data,
                case,
                crate::observe::concavity::DEFAULT_THRESHOLD,
            )?
            .ok_or_else(|| format!("case {name} has no snapshot in the second half"))?;
            let flow = flow.ok_or_else(|| format!("case {name} has no concavity"))?;
            let [e1, _] = flow.basis;
            outline = super::concavity_figures::outline_3d(&flow);
            view_basis(Some(flow.region.axis.into()), Some(e1.into()))
        }
        None => view_basis(p.view, p.view_right),
    };
    let c = geo.points.iter().sum::<Point>() / geo.points.len() as f64;
    let mut facets: Vec<Facet> = geo
        .triangles
        .iter()
        .filter_map(|tri| {
            let [a, b, cc] = tri.map(|i| geo.points[i] - c);
            let n = (b - a).cross(&(cc - a));
            let nn = n.norm();
            if nn == 0.0 || n.dot(&w) <= 0.0 {
                return None;
            }
            let shade = 0.45 + 0.55 * (n.dot(&w) / nn).abs();
            let mean = tri.iter().map(|&i| values[i]).sum::<f64>() / 3.0;
            let Rgb(cr, cg, cb) = colour(mean);
            let sh = |v: u8| (f64::from(v) * shade).round() as u8;
            let depth = (a + b + cc).dot(&w) / 3.0;
            let pts = [a, b, cc].iter().map(|q| (q.dot(&r), q.dot(&up))).collect();
            Some((depth, pts, Rgb(sh(cr), sh(cg), sh(cb))))
        })
        .collect();
    facets.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Room at the right for the colour bar: the x range extended by 45 %.
    let (xmin, xmax) = min_max(facets.iter().flat_map(|f| f.1.iter().map(|q| q.0)));
    let (ymin, ymax) = min_max(facets.iter().flat_map(|f| f.1.iter().map(|q| q.1)));
    let pad = 0.05 * (xmax - xmin);
    for (_, pts, color) in facets {
        panel = panel.fill(Fill { points: pts, color });
    }
    if !outline.is_empty() {
        // The concavity's boundary (NaN-separated segments), in the view's coordinates.
        let pts = outline.iter().map(|q| {
            let q = q - c;
            (q.dot(&r), q.dot(&up))
        });
        panel = panel.series(Series::line(colors::BLACK, pts).label("concavity"));
    }
    panel.x = Axis::linear("").range(xmin - pad, xmax + 0.45 * (xmax - xmin));
    panel.y = Axis::linear("").range(ymin - pad, ymax + pad);
    let n = 64;
    let bar = ColorBar {
        min: lo,
        max: hi,
        label: p.y_label.clone(),
        colors: (0..n)
            .map(|k| colour(lo + (hi - lo) * (k as f64 + 0.5) / n as f64))
            .collect(),
    };
    let mut title = panel.title.clone().unwrap_or_else(|| case.label.clone());
    if p.at.is_some() {
        title = format!("{title} (t* = {:.2})", st.time);
    }
    Ok(panel
        .title(title)
        .equal_aspect(true)
        .axes(false)
        .legend(p.legend.unwrap_or(false) && p.view_axis.is_some())
        .colorbar(bar))
}
