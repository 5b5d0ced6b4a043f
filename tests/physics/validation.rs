//! Validation cases (issue 5) at coarse settings: the neo-Hookean capsule in weak shear
//! against small-deformation theory, the Jeffery comparison machinery, and the table printed
//! by `rbcflow validation`.

use std::f64::consts::PI;

use rbcflow::validation::{
    format_table, jeffery_period, jeffery_theta, observed_period, run_case, to_csv, CaseName,
    JefferySettings, Settings, NEO_HOOKEAN_SHEAR_SLOPE, TABLE_COLUMNS,
};

/// Case (a) at Ca = 0.05, level 2, t* = 20, through the validation module. Reference:
/// D = (25/12) Ca = 0.10417 (Barthes-Biesel & Rallison 1981, first order in Ca).
/// Tolerance 5 %, set before the run, from three parts: the neglected O(Ca^2) term,
/// relative size c Ca with c of order 1 (about 2 % at Ca = 0.05 if c = 0.4, the slope of
/// D/D_theory - 1 between Ca = 0.1 and 0.2 measured at level 2 (docs/design.md)); the
/// unsettled transient at t* = 20 (relaxation time about 4.5 t*, so about 1 % of D); and the
/// level-2 discretisation (D = 0.10430 at t* = 30 against 0.10432 at level 3). The
/// inclination is only bounded: its O(Ca) correction was not found in the literature, so
/// only the sense of the correction (towards the flow, below pi/4) is checked.
#[test]
fn capsule_in_weak_shear_agrees_with_small_deformation_theory() {
    let ca = 0.05;
    let settings = Settings {
        level: 2,
        capsule_ca: vec![ca],
        capsule_end: 20.0,
        ..Settings::default()
    };
    let r = run_case(CaseName::CapsuleShear, &settings, &mut |_| {}).unwrap();
    print!("{}", format_table(std::slice::from_ref(&r)));
    let d = r.rows.iter().find(|r| r.quantity == "D").unwrap();
    assert_eq!(d.reference, Some(NEO_HOOKEAN_SHEAR_SLOPE * ca));
    let rel = d.relative_difference().unwrap();
    assert!(
        rel.abs() < 0.05,
        "D = {} vs {:?}: {rel}",
        d.ours,
        d.reference
    );
    let incl = r
        .rows
        .iter()
        .find(|r| r.quantity == "inclination/pi")
        .unwrap();
    assert!(
        incl.ours > 0.15 && incl.ours < 0.25,
        "inclination {} pi",
        incl.ours
    );
    // No published boundary-integral point at this Ca (validation::published): no such row.
    assert!(!r
        .rows
        .iter()
        .any(|r| r.quantity.contains("boundary integral")));
    assert_eq!(r.runs.len(), 1);
    assert!(r.runs[0].steps.accepted > 0 && r.runs[0].wall_s > 0.0);
}

/// The Jeffery helpers on the exact orbit: `jeffery_theta` solves `r tan(theta) =
/// tan(t/(r + 1/r))` continuously through the turns, its initial rate is `1/(1 + r^2)`
/// (Jeffery's `(1 + beta)/2`), and `observed_period` recovers `2 pi (r + 1/r)` from samples
/// of it to the sampling accuracy.
#[test]
fn jeffery_helpers_on_the_exact_orbit() {
    let r = 2.0;
    let period = jeffery_period(r, 1.0);
    assert!((period - 5.0 * PI).abs() < 1e-12);
    let h = 1e-6;
    assert!((jeffery_theta(r, 1.0, h) / h - 0.2).abs() < 1e-6);
    for k in 0..=8 {
        let t = k as f64 * period / 8.0;
        let th = jeffery_theta(r, 1.0, t);
        assert!(
            (th - PI * k as f64 / 4.0).abs() < 1e-9 || k % 2 == 1,
            "t = {t}: {th}"
        );
        if k % 2 == 1 {
            // r tan(theta) = tan(s) off the quarter points.
            let s = t / (r + 1.0 / r);
            assert!((r * th.tan() - s.tan()).abs() < 1e-9 * (1.0 + s.tan().abs()));
        }
    }
    let t: Vec<f64> = (0..=300).map(|k| k as f64 * 2.2 * period / 300.0).collect();
    let th: Vec<f64> = t.iter().map(|&t| jeffery_theta(r, 1.0, t) / PI).collect();
    let p = observed_period(&t, &th).unwrap();
    println!("observed period {p:.5}, Jeffery {period:.5}");
    assert!((p / period - 1.0).abs() < 1e-3);
    assert!(observed_period(&t[..20], &th[..20]).is_none());
}

/// Case (d) at a cheap setting (level 1, 0.3 of a period): the nearly rigid oblate spheroid
/// (force-free membrane, lambda = 1e3) follows Jeffery's angle. Tolerance: 0.01 pi on the
/// largest deviation over the run, set before the run from the straining of the body
/// (O(1/lambda) per unit strain, 1e-3 over the run) and the level-1 error of the rotation
/// rate (the instantaneous rate is exact to 2e-5 at level 2; level 1 is coarser).
#[test]
fn nearly_rigid_spheroid_follows_jeffery_at_a_cheap_setting() {
    let settings = Settings {
        level: 1,
        jeffery: JefferySettings {
            periods: 0.3,
            sample_fraction: 0.02,
            ..JefferySettings::default()
        },
        ..Settings::default()
    };
    let r = run_case(CaseName::Jeffery, &settings, &mut |_| {}).unwrap();
    print!("{}", format_table(std::slice::from_ref(&r)));
    let dev = r
        .rows
        .iter()
        .find(|r| r.quantity.starts_with("max |theta"))
        .unwrap();
    assert!(dev.ours < 0.01, "max deviation {} pi", dev.ours);
    let end = r
        .rows
        .iter()
        .find(|r| r.quantity == "theta/pi at end")
        .unwrap();
    assert!(end.relative_difference().unwrap().abs() < 0.02, "{end:?}");
    // Too short for a period: reported as not measured, without a relative difference.
    let period = r.rows.iter().find(|r| r.quantity == "period").unwrap();
    assert!(period.ours.is_nan() && period.relative_difference().is_none());
    // CSV: header, one line per row, as many fields as columns (no commas in the fields
    // here except inside quotes).
    let csv = to_csv(std::slice::from_ref(&r));
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), TABLE_COLUMNS.join(","));
    assert_eq!(lines.count(), r.rows.len());
}

/// `rbcflow validation` prints the table (header with every column, a separator, one line per
/// compared number, notes and cost lines) and writes validation.json and validation.csv; an
/// unknown case exits with status 2 naming the allowed cases.
#[test]
fn validation_command_prints_the_table_and_writes_files() {
    let out = std::env::temp_dir().join(format!("rbcflow-validation-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "validation",
            "--case",
            "jeffery",
            "--level",
            "1",
            "--jeffery-periods",
            "0.1",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    println!("{stdout}");
    let mut lines = stdout.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split('|').map(|c| c.trim()).collect();
    assert_eq!(cols, TABLE_COLUMNS[..7].to_vec());
    let sep = lines.next().unwrap();
    assert!(sep.chars().all(|c| c == '-' || c == '+'), "{sep}");
    let rows: Vec<&str> = lines.by_ref().take_while(|l| !l.is_empty()).collect();
    assert_eq!(rows.len(), 3, "{stdout}");
    for r in &rows {
        let f: Vec<&str> = r.split(" | ").map(|c| c.trim()).collect();
        assert_eq!(f.len(), 7, "{r}");
        assert_eq!(f[0], "jeffery");
        // ours is a number or n/a; the relative difference a percentage or '-'.
        assert!(f[3] == "n/a" || f[3].parse::<f64>().is_ok(), "{r}");
        assert!(f[5] == "-" || f[5].ends_with(" %"), "{r}");
    }
    assert!(stdout.contains("\ncost:\n  jeffery level 1 "), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("validation.json")).unwrap())
            .unwrap();
    assert_eq!(json["cases"][0]["case"], "jeffery");
    assert_eq!(json["cases"][0]["rows"].as_array().unwrap().len(), 3);
    assert_eq!(json["settings"]["level"], 1);
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(["validation", "--case", "capsule"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("capsule-shear") && msg.contains("jeffery"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
