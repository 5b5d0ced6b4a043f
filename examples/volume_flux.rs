//! Diagnostic of the volume drift: the rate of change of the enclosed volume, `dV/dt =
//! sum_i w_i . V_i` with `w_i = dV/dX_i = int phi_i n dA` (exact for the discrete surface),
//! of a run's state under its own numerics and under finer or coarser quadrature. The
//! velocity of an incompressible interior has zero flux, so any `dV/dt` is discretisation
//! error; the variant that changes it tells where it comes from.
//!
//! `cargo run --release --example volume_flux -- SCENE.toml CHECKPOINT.json`
use rbcflow::mesh::Point;
use rbcflow::model::State;
use rbcflow::scene::{prepare, Scene};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("scene");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&args[2]).expect("checkpoint")).unwrap();
    let positions: Vec<Point> = serde_json::from_value(v["positions"].clone()).unwrap();
    let bilayer_reference: Option<Vec<Point>> =
        serde_json::from_value(v["bilayer_reference"].clone()).unwrap_or(None);
    let state = State {
        positions,
        bilayer_reference,
    };
    let variants: [(&str, &str); 4] = [
        ("as run", ""),
        (
            "Stokes quadrature fine",
            "stokes_far_degree = 7\nstokes_near_degree = 7\nstokes_near_splits = 3\nstokes_singular_depth = 5\nstokes_singular_degree = 8\nstokes_duffy_order = 8\n",
        ),
        (
            "Stokes near field finer",
            "stokes_near_splits = 4\nstokes_near_factor = 4.0\n",
        ),
        ("membrane quadrature fine", "membrane_quadrature_degree = 10\n"),
    ];
    println!("t* = {}", v["time"]);
    // The same limit surface one level finer: Loop subdivision of the control points.
    let level = state.positions.len();
    let coarse = (0..6)
        .find(|&l| rbcflow::mesh::ControlMesh::icosahedral(l).0.n_vertices() == level)
        .expect("an icosahedral level");
    let (mesh, _) = rbcflow::mesh::ControlMesh::icosahedral(coarse);
    let (fine_mesh, s) = mesh.subdivide();
    let fine = State {
        positions: s.apply(&state.positions),
        bilayer_reference: state.bilayer_reference.as_ref().map(|r| s.apply(r)),
    };
    let finer_level = format!("level {} (the same surface subdivided)", coarse + 1);
    let runs = variants
        .iter()
        .map(|(n, x)| (n.to_string(), x.to_string(), false))
        .chain([(finer_level, String::new(), true)]);
    for (name, numerics, refine) in runs {
        // The variant's keys go into the scene's own `[numerics]` table (a pipeline case's
        // scene has one), replacing the keys it gives.
        let mut table: toml::Table = text.parse().expect("scene TOML");
        let extra: toml::Table = numerics.parse().expect("variant TOML");
        if !extra.is_empty() {
            let section = table
                .entry("numerics")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("[numerics] is a table");
            section.extend(extra);
        }
        let mut scene_text = toml::to_string(&table).expect("scene TOML");
        if refine {
            scene_text = scene_text.replace(
                &format!("level = {coarse}"),
                &format!("level = {}", coarse + 1),
            );
        }
        let state = if refine { &fine } else { &state };
        let scene = Scene::from_toml(&scene_text).unwrap().resolve().unwrap();
        let p = prepare(&scene).unwrap();
        if refine {
            assert_eq!(
                p.shape.surface.mesh().triangles(),
                fine_mesh.triangles(),
                "subdivided mesh"
            );
        }
        let quad = p.model.quadrature().clone();
        let mut w = vec![Point::zeros(); state.positions.len()];
        let vol = rbcflow::membrane::area::volume(&quad, &state.positions, Some(&mut w)).unwrap();
        let ev = p.model.evaluate(state).unwrap();
        let rate = |u: &[Point]| u.iter().zip(&w).map(|(a, b)| a.dot(b)).sum::<f64>() / vol;
        let vmax = ev
            .bilayer_velocity
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max);
        println!(
            "{name:26} (1/V) dV/dt: mesh {:+.3e}, lipid {:+.3e}; max |v| {vmax:.3}",
            rate(&ev.mesh_velocity),
            rate(&ev.bilayer_velocity)
        );
    }
}
