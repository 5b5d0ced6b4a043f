//! The persistence of the radial maxima of a cached run's snapshots (diagnostic of the
//! multilobe check): `cargo run --release --example lobe_spectrum -- CASE_DIR`.
fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("a case directory"));
    let scene_text = std::fs::read_to_string(dir.join("scene.toml")).expect("scene.toml");
    let scene = rbcflow::scene::Scene::from_table(toml::from_str(&scene_text).unwrap()).unwrap();
    let resolved = scene.resolve().unwrap();
    let states = rbcflow::pipeline::snapshots::load(&dir.join("run"), &resolved).unwrap();
    for s in states.iter().step_by(4) {
        let c = rbcflow::observe::lobes::area_centroid(&s.points, &s.triangles).unwrap();
        let r: Vec<f64> = s.points.iter().map(|p| (p - c).norm()).collect();
        let m = rbcflow::observe::lobes::persistent_maxima(&r, &s.triangles).unwrap();
        let top: Vec<String> = m
            .iter()
            .take(6)
            .map(|x| format!("{:.3}", x.persistence))
            .collect();
        println!(
            "t* = {:6.2}: persistence of the maxima {}",
            s.time,
            top.join(" ")
        );
    }
}
