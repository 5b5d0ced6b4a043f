//! The `rbcflow` command line: JSON report, VTU export checked by the Python mesh check,
//! and clear errors for bad input.

use std::path::PathBuf;
use std::process::Command;

fn rbcflow(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(args)
        .output()
        .expect("run rbcflow")
}

/// The Python interpreter with meshio + numpy: `RBCFLOW_PYTHON` (set by scripts/test.sh),
/// else the project's `.venv`. Missing both is a failure, not a skip.
fn python() -> PathBuf {
    if let Ok(p) = std::env::var("RBCFLOW_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        venv.exists(),
        "no Python with meshio: run the tests through scripts/test.sh (it creates .venv)"
    );
    venv
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn shape_prints_measures() {
    let v = json(&rbcflow(&["shape", "--shape", "sphere", "--level", "3"]));
    assert_eq!(v["level"], 3);
    assert_eq!(v["control_points"], 642);
    assert_eq!(v["elements"], 1280);
    let area = v["area"].as_f64().unwrap();
    assert!((area / (4.0 * std::f64::consts::PI) - 1.0).abs() < 1e-3);
    assert!(v["volume"].as_f64().is_some() && v["reduced_volume"].as_f64().is_some());
}

#[test]
fn exported_vtu_passes_the_mesh_check() {
    let dir = std::env::temp_dir().join(format!("rbcflow-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (shape, extra) in [
        ("biconcave", vec!["--axis", "y"]),
        ("spheroid", vec!["--aspect", "0.5"]),
        ("sphere", vec![]),
    ] {
        let file = dir.join(format!("{shape}.vtu"));
        let file_s = file.to_str().unwrap();
        let mut args = vec![
            "shape", "--shape", shape, "--level", "3", "--refine", "2", "--out", file_s,
        ];
        args.extend(extra);
        let v = json(&rbcflow(&args));
        let (area, volume) = (v["area"].as_f64().unwrap(), v["volume"].as_f64().unwrap());
        // The sampled triangulation is inscribed in the limit surface: its area and volume
        // differ from the surface's by O(h^2), h ~ 0.03 at level 5 (1e-3 relative for the
        // sphere; the rim of the discocyte is curved most, hence 5e-3).
        let check = Command::new(python())
            .arg(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/scripts/check_mesh.py"
            ))
            .args([
                file_s,
                "--area",
                &area.to_string(),
                "--volume",
                &volume.to_string(),
            ])
            .args(["--rtol", "5e-3"])
            .output()
            .unwrap();
        let report = String::from_utf8_lossy(&check.stdout);
        println!("{shape}:\n{report}");
        assert!(
            check.status.success(),
            "mesh check failed for {shape}:\n{report}"
        );
    }
}

/// The mesh check itself catches flipped, open and inward meshes.
#[test]
fn mesh_check_catches_bad_meshes() {
    let out = Command::new(python())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scripts/test_check_mesh.py"
        ))
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{report}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_input_is_rejected_with_the_value_and_range() {
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["shape", "--shape", "sphere", "--level", "9"],
            &["9", "0..=6"],
        ),
        (
            &[
                "shape", "--shape", "spheroid", "--aspect", "-2", "--level", "2",
            ],
            &["-2", "0.1..=10"],
        ),
        (
            &["shape", "--shape", "cube", "--level", "2"],
            &["cube", "sphere"],
        ),
        (
            &["shape", "--shape", "spheroid", "--level", "2"],
            &["--aspect"],
        ),
        (
            &[
                "shape", "--shape", "sphere", "--aspect", "2", "--level", "2",
            ],
            &["--aspect 2"],
        ),
    ];
    for (args, needles) in cases {
        let out = rbcflow(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        for n in needles {
            assert!(err.contains(n), "{args:?}: message {err:?} lacks {n:?}");
        }
    }
}

/// The README's first command on a fresh clone: `--out` into a folder that does not exist.
#[test]
fn shape_out_creates_missing_folders() {
    let dir = std::env::temp_dir().join(format!("rbcflow-cli-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let file = dir.join("new/deeper/rbc.vtu");
    let out = rbcflow(&[
        "shape",
        "--shape",
        "biconcave",
        "--level",
        "1",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(file.exists());
}

/// A scene with a value that is not allowed fails before running, naming the key path, the
/// line, the value and the allowed values (enum keys) or the range (`[numerics]` keys).
#[test]
fn bad_scene_values_are_rejected_with_key_and_allowed_values() {
    let dir = std::env::temp_dir().join(format!("rbcflow-cli-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = "[shape]\nkind = \"sphere\"\nlevel = 1\n[model]\nkind = \"capsule\"\n[flow]\nkind = \"shear\"\nrate = 0.1\n[time]\nend = 0.1\n";
    let cases: [(&str, &[&str]); 3] = [
        (
            "[numerics]\nsolve = \"cholesky\"\n",
            &[
                "scene key numerics.solve",
                "line 12",
                "cholesky",
                "expected `lu` or `gmres`",
            ],
        ),
        (
            "[numerics]\nmembrane_quadrature_degree = 0\n",
            &["numerics.membrane_quadrature_degree = 0", "allowed 1..=40"],
        ),
        (
            "[numerics]\ntension_tolerance = -1e-10\n",
            &[
                "numerics.tension_tolerance",
                "-0.0000000001",
                "allowed 0 < value <= 0.1",
            ],
        ),
    ];
    for (k, (extra, needles)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad{k}.toml"));
        std::fs::write(&file, format!("{base}{extra}")).unwrap();
        let out_dir = dir.join(format!("out{k}"));
        let out = rbcflow(&[
            "scene",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} should fail");
        assert!(
            !out_dir.exists(),
            "{extra:?}: a rejected scene wrote output"
        );
        for n in *needles {
            assert!(err.contains(n), "{extra:?}: message {err:?} lacks {n:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
