//! Diagnostic: integrates a scene (optionally from a run's checkpoint.json) and prints, per
//! accepted step, the step size, the tension solve and the mesh quality (docs/design.md,
//! "The vesicle at the transition point", where it located the degeneration of the
//! normal-only vesicle mesh).
//!
//! `cargo run --release --example vesicle_diag -- SCENE.toml [CHECKPOINT.json|-] [T_END]`
//!
//! Columns (header line): time, step, accepted and rejected steps, tension GMRES iterations
//! and residual; control mesh: largest/smallest triangle area, smallest and largest angle
//! (degrees); limit surface: largest/smallest element area, largest/smallest surface
//! Jacobian `|a_1 x a_2|` at the quadrature points, largest aspect ratio of the metric;
//! nodal areas against the initial ones (largest, smallest ratio); largest mesh and lipid
//! speeds; bending energy; volume and area drift; shortest control edge and the step the
//! CFL cap allows; smallest and largest tension. `DIAG_SAVE=PATH` writes the last state
//! as a checkpoint this program reads.

use rbcflow::mesh::Point;
use rbcflow::model::State;
use rbcflow::scene::{prepare, Scene};
use rbcflow::sim::{integrate_resumed, Checkpoint, Resume};

fn angle(a: Point, b: Point) -> f64 {
    (a.dot(&b) / (a.norm() * b.norm()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("scene");
    let mut scene = Scene::from_toml(&text).unwrap().resolve().unwrap();
    let p = prepare(&scene).unwrap();
    let model = &p.model;
    let tris = p.shape.surface.mesh().triangles().to_vec();
    let (t0, state, resume) = match args.get(2).filter(|a| a.as_str() != "-") {
        Some(path) => {
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
            let pos: Vec<Point> = serde_json::from_value(v["positions"].clone()).unwrap();
            let r: Resume = serde_json::from_value(v["resume"].clone()).unwrap();
            (
                v["time"].as_f64().unwrap(),
                State {
                    positions: pos,
                    bilayer_reference: None,
                },
                Some(r),
            )
        }
        None => (0.0, model.initial_state(&p.shape.control), None),
    };
    if let Some(e) = args.get(3) {
        scene.end = e.parse().unwrap();
    }
    let quad = model.quadrature().clone();
    let tab = quad.tabulation();
    let x0 = p.shape.control.clone();
    let area0 = rbcflow::membrane::incompressibility::nodal_areas(&quad, &x0).unwrap();
    let s0 = rbcflow::membrane::area::area(&quad, &x0, None).unwrap();
    let v0 = rbcflow::membrane::area::volume(&quad, &x0, None).unwrap();
    println!("# t h acc rej tens_it tens_res ctrl_area_ratio ctrl_min_angle ctrl_max_angle lim_elem_area_ratio lim_j_ratio lim_max_aspect nodal_area_ratio_max nodal_area_ratio_min vmax_mesh vmax_bl E_bend dV dA l_min cfl_h tension_min tension_max");
    let mut last_acc = usize::MAX;
    let (area0_run, volume0_run) = match resume {
        Some(r) => (r.area0, r.volume0),
        None => (s0, v0),
    };
    let mut saved: Option<serde_json::Value> = None;
    let observe = |cp: &Checkpoint| {
        saved = Some(serde_json::json!({
            "time": cp.time,
            "positions": cp.state.positions,
            "resume": Resume { next_step: cp.next_step, stats: *cp.stats, area0: area0_run, volume0: volume0_run },
        }));
        if cp.stats.accepted == last_acc {
            return true;
        }
        last_acc = cp.stats.accepted;
        let x = &cp.state.positions;
        // Control mesh.
        let (mut amin, mut amax, mut angmin, mut angmax) =
            (f64::INFINITY, 0.0f64, 180.0f64, 0.0f64);
        for t in &tris {
            let (a, b, c) = (x[t[0]], x[t[1]], x[t[2]]);
            let ar = 0.5 * (b - a).cross(&(c - a)).norm();
            amin = amin.min(ar);
            amax = amax.max(ar);
            for (p0, p1, p2) in [(a, b, c), (b, c, a), (c, a, b)] {
                let g = angle(p1 - p0, p2 - p0);
                angmin = angmin.min(g);
                angmax = angmax.max(g);
            }
        }
        // Limit surface.
        let (mut jmin, mut jmax, mut emin, mut emax, mut asp) =
            (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64, 1.0f64);
        let s3 = 3f64.sqrt();
        match quad.points(x) {
            Ok(pts) => {
                for (e, row) in tab.elements.iter().enumerate() {
                    let mut ea = 0.0;
                    for k in 0..row.len() {
                        let (sp, wj) = &pts[quad.offset(e) + k];
                        ea += wj;
                        let j = sp.jacobian();
                        jmin = jmin.min(j);
                        jmax = jmax.max(j);
                        let a1 = sp.a1;
                        let a2 = sp.a2;
                        let tu = a1;
                        let tv = (2.0 * a2 - a1) / s3;
                        let (g11, g12, g22) = (tu.dot(&tu), tu.dot(&tv), tv.dot(&tv));
                        let tr = g11 + g22;
                        let det = g11 * g22 - g12 * g12;
                        let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
                        let (l1, l2) = (0.5 * tr + disc, 0.5 * tr - disc);
                        asp = asp.max((l1 / l2).sqrt());
                    }
                    emin = emin.min(ea);
                    emax = emax.max(ea);
                }
            }
            Err(e) => println!("# degenerate: {e}"),
        }
        let na = rbcflow::membrane::incompressibility::nodal_areas(&quad, x)
            .unwrap_or_else(|_| vec![f64::NAN; x.len()]);
        let (mut rmax, mut rmin) = (0.0f64, f64::INFINITY);
        for (a, b) in na.iter().zip(&area0) {
            rmax = rmax.max(a / b);
            rmin = rmin.min(a / b);
        }
        let ev = cp.evaluation;
        let vm = ev
            .mesh_velocity
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let vb = ev
            .bilayer_velocity
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let (ti, tr) = ev
            .tension_report
            .as_ref()
            .map(|r| (r.iterations, r.relative_residual))
            .unwrap_or((0, 0.0));
        let a = rbcflow::membrane::area::area(&quad, x, None).unwrap_or(f64::NAN);
        let v = rbcflow::membrane::area::volume(&quad, x, None).unwrap_or(f64::NAN);
        let l_min = model.shortest_edge(x);
        let (gmin, gmax) = ev
            .tension
            .as_ref()
            .map(|g| {
                g.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    })
            })
            .unwrap_or((0.0, 0.0));
        println!(
            "{:.5} {:.3e} {} {} {} {:.1e} {:.3} {:.2} {:.2} {:.3} {:.3} {:.3} {:.3} {:.3} {:.3e} {:.3e} {:.5e} {:.3e} {:.3e} {:.3e} {:.3e} {:.3e} {:.3e}",
            cp.time,
            cp.stats.last_step,
            cp.stats.accepted,
            cp.stats.rejected,
            ti,
            tr,
            amax / amin,
            angmin,
            angmax,
            emax / emin,
            jmax / jmin,
            asp,
            rmax,
            rmin,
            vm,
            vb,
            ev.energies.bending,
            v / v0 - 1.0,
            a / s0 - 1.0,
            l_min,
            scene.steps.cfl * l_min / vm,
            gmin,
            gmax,
        );
        true
    };
    let r = integrate_resumed(
        model,
        state,
        t0,
        scene.end,
        &rbcflow::scene::output_times(&scene),
        &scene.steps,
        resume,
        observe,
    );
    match r {
        Ok((_, s)) => println!("# done {s:?}"),
        Err(e) => println!("# error: {e}"),
    }
    if let (Ok(path), Some(v)) = (std::env::var("DIAG_SAVE"), saved) {
        std::fs::write(path, serde_json::to_string(&v).unwrap()).unwrap();
    }
}
