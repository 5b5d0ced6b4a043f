//! The concavity and the vortices of v_BL (lab frame) projected in it, for a cached run's
//! snapshots, at several curvature thresholds (diagnostic of the `concavity-vortices`
//! check): `cargo run --release --example concavity_vortices -- CASE_DIR [EVERY] [rigid]`.
//! With `rigid`, the cell's rigid motion is removed from v_BL first (a diagnostic of the
//! frame, not the check's definition): `v - U - omega x (x - c)`, with `U`, `omega` the
//! least-squares rigid motion over the sample points (`U` the mean velocity, `c` the mean
//! position, `(sum |r|^2 I - r r^T) omega = sum r x v`, `r = x - c`).
use rbcflow::observe::concavity::{concave_regions, project_region};
use rbcflow::observe::vortices::Kind;

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("a case directory"));
    let every: usize = std::env::args().nth(2).map_or(1, |s| s.parse().unwrap());
    let rigid = std::env::args().nth(3).as_deref() == Some("rigid");
    let scene_text = std::fs::read_to_string(dir.join("scene.toml")).expect("scene.toml");
    let scene = rbcflow::scene::Scene::from_table(toml::from_str(&scene_text).unwrap()).unwrap();
    let resolved = scene.resolve().unwrap();
    let states = rbcflow::pipeline::snapshots::load(&dir.join("run"), &resolved).unwrap();
    for s in states.iter().skip(1).step_by(every) {
        let (geo, mut v) = rbcflow::pipeline::snapshots::bilayer_field(&resolved, s).unwrap();
        if rigid {
            use nalgebra::{Matrix3, Vector3};
            let n = geo.points.len() as f64;
            let c: Vector3<f64> = geo.points.iter().sum::<Vector3<f64>>() / n;
            let u: Vector3<f64> = v.iter().sum::<Vector3<f64>>() / n;
            let mut m = Matrix3::zeros();
            let mut b = Vector3::zeros();
            for (x, w) in geo.points.iter().zip(&v) {
                let r = x - c;
                m += Matrix3::identity() * r.norm_squared() - r * r.transpose();
                b += r.cross(&(w - u));
            }
            let omega = m.lu().solve(&b).unwrap();
            for (x, w) in geo.points.iter().zip(v.iter_mut()) {
                *w -= u + omega.cross(&(x - c));
            }
            if s.time == states[1].time {
                println!("omega at t* = {}: {:?}", s.time, omega.as_slice());
            }
        }
        let mut line = format!("t* = {:6.2}:", s.time);
        for h0 in [0.0, 0.05, 0.1, 0.2, 0.3] {
            let regions = concave_regions(&geo.points, &geo.triangles, &geo.normals, h0).unwrap();
            let Some(r) = regions.first() else {
                line += &format!(" | h0 {h0}: none");
                continue;
            };
            let f = project_region(r, &geo.points, &geo.triangles, &v).unwrap();
            let (a, b) = f.vortex_count();
            let nodes = f.critical.iter().filter(|c| c.kind == Kind::Node).count();
            let saddles = f.critical.iter().filter(|c| c.kind == Kind::Saddle).count();
            line += &format!(
                " | h0 {h0}: {} regions, A {:.3}, axis ({:.2} {:.2} {:.2}), folded {}/{}, ccw {a} cw {b} nodes {nodes} saddles {saddles}",
                regions.len(),
                r.area,
                r.axis.x,
                r.axis.y,
                r.axis.z,
                f.folded,
                f.triangles.len()
            );
        }
        println!("{line}");
    }
}
