//! The pipeline end to end on a tiny study (level 1, a capsule from a sphere, t* = 0.2):
//! cache miss then hit, keys, `figures` and `check` from the cache only, the expectation
//! logic and exit codes, the figure files, bad `pipeline.toml` files, a corrupt entry.

use crate::common;

use std::path::Path;
use std::process::Command;

use common::pipeline::{text, tiny, tmp, Env};

/// Width, height and the RGB pixels of a PNG.
fn png_pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let bytes = std::fs::read(path).unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (
        info.width,
        info.height,
        buf.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
    )
}

#[test]
fn run_then_cached_rerun_figures_and_checks() {
    let env = Env::new("run", false);
    // `figures` and `check` on an empty cache never run a case.
    let f = env.run(&["figures"]);
    assert!(f.status.success(), "{}", text(&f));
    assert!(
        String::from_utf8_lossy(&f.stderr).contains("cases missing from the cache: a, b"),
        "{}",
        text(&f)
    );
    assert!(env.entries().is_empty(), "figures ran a case");
    let c = env.run(&["check"]);
    assert_eq!(
        c.status.code(),
        Some(1),
        "a check that cannot be evaluated does not hold: {}",
        text(&c)
    );
    assert!(env.entries().is_empty(), "check ran a case");

    // First run: both cases computed, figure drawn, checks as expected.
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("computing 2 case(s)"),
        "{}",
        text(&r)
    );
    let entries = env.entries();
    assert_eq!(entries.len(), 2);
    for e in &entries {
        assert!(e.join("complete.json").exists() && e.join("scene.toml").exists());
    }
    let figs = env.dir.join("figures/ci");
    // One panel: 480 x 360 plus the title and note strips; the capsule's curve in the
    // paper's blue, the capsule-capsule's in its green.
    let (w, h, px) = png_pixels(&figs.join("fig99.png"));
    assert_eq!(w, 480, "{w} x {h}");
    assert!(h > 360, "{w} x {h}");
    for (name, c) in [
        ("capsule blue", [0u8, 0, 255]),
        ("capsule-capsule green", [65, 171, 93]),
    ] {
        let n = px.iter().filter(|p| **p == c).count();
        assert!(n > 100, "{name}: {n} pixels");
    }
    let svg = std::fs::read_to_string(figs.join("fig99.svg")).unwrap();
    assert!(svg.trim_start().starts_with("<svg") || svg.trim_start().starts_with("<?xml"));
    assert!(svg.trim_end().ends_with("</svg>"));
    let report = std::fs::read_to_string(figs.join("REPORT.md")).unwrap();
    assert!(
        report.contains("reaches-the-end") && report.contains("differs, as recorded"),
        "{report}"
    );
    // The study's conclusion at this profile, under its heading.
    assert!(
        report.contains("**What this study finds at profile `ci`** (written from the runs below): the tiny runs end where they should"),
        "{report}"
    );
    let checks: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("checks.json")).unwrap()).unwrap();
    let rows = checks.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for key in [
        "study",
        "id",
        "statement",
        "paper_line",
        "measured",
        "expectation",
        "verdict",
        "profile",
    ] {
        assert!(rows[0].get(key).is_some(), "checks.json lacks {key}");
    }
    assert_eq!(rows[0]["verdict"], "holds");
    assert_eq!(rows[1]["verdict"], "differs");
    assert_eq!(rows[1]["expectation"], "differs");

    // Rerun with nothing changed: no case computed, same report.
    let manifest = std::fs::read(entries[0].join("complete.json")).unwrap();
    let r2 = env.run(&["run"]);
    assert_eq!(r2.status.code(), Some(0), "{}", text(&r2));
    assert!(
        !String::from_utf8_lossy(&r2.stderr).contains("computing"),
        "{}",
        text(&r2)
    );
    assert_eq!(
        std::fs::read(entries[0].join("complete.json")).unwrap(),
        manifest
    );
    assert_eq!(
        std::fs::read_to_string(figs.join("REPORT.md")).unwrap(),
        report
    );

    // `figures` from the cache writes the same report.
    let f2 = env.run(&["figures"]);
    assert_eq!(f2.status.code(), Some(0), "{}", text(&f2));
    assert_eq!(
        std::fs::read_to_string(figs.join("REPORT.md")).unwrap(),
        report
    );

    // `check` from the cache: exit 0, nothing computed.
    let c2 = env.run(&["check"]);
    assert_eq!(c2.status.code(), Some(0), "{}", text(&c2));

    // Another profile changes the scene (time.end): new keys, two new entries.
    let r3 = env.run(&["run", "--profile", "other"]);
    assert_eq!(r3.status.code(), Some(0), "{}", text(&r3));
    assert_eq!(env.entries().len(), 4);

    // A corrupt entry is reported and recomputed, never used.
    let ts = entries[0].join("run/timeseries.csv");
    let mut t = std::fs::read_to_string(&ts).unwrap();
    t.push_str("garbage\n");
    std::fs::write(&ts, t).unwrap();
    let r4 = env.run(&["run"]);
    assert_eq!(r4.status.code(), Some(0), "{}", text(&r4));
    let err = String::from_utf8_lossy(&r4.stderr);
    assert!(
        err.contains("not used") && err.contains("computing 1 case(s)"),
        "{}",
        text(&r4)
    );
    // The same verdicts and measured numbers (the report's wall times may differ).
    let checks2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("checks.json")).unwrap()).unwrap();
    assert_eq!(checks2, checks);

    // `list` shows both cached.
    let l = env.run(&["list"]);
    assert!(l.status.success());
    assert_eq!(
        String::from_utf8_lossy(&l.stdout).matches("cached").count(),
        2,
        "{}",
        text(&l)
    );
    // Their measured cost, summed from the manifests, beside the estimate of none missing.
    let manifests: Vec<serde_json::Value> = env
        .entries()
        .iter()
        .filter_map(|e| {
            let m: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(e.join("complete.json")).ok()?)
                    .ok()?;
            let c: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(e.join("case.json")).ok()?).ok()?;
            (c["profile"] != "other").then_some(m)
        })
        .collect();
    let steps: usize = manifests
        .iter()
        .map(|m| m["steps"].as_u64().unwrap() as usize)
        .sum();
    let listed = String::from_utf8_lossy(&l.stdout);
    assert!(
        listed.contains(&format!(
            "accepted steps over 2 computed case(s); estimated for the 0 not computed: 0 s"
        )) && listed.contains(&format!("{steps} accepted steps over 2 computed case(s)")),
        "{steps} steps: {listed}"
    );
    assert!(
        report.contains(&format!(
            "{steps} accepted steps over 2 computed case(s) of 2"
        )),
        "{report}"
    );
    // The cost model against the runs: the summed wall time of the runs with a cost
    // figure (the tiny pipeline has one for the capsule only) over their estimates.
    let p = rbcflow::pipeline::config::Pipeline::parse(Path::new("pipeline.toml"), &tiny(false))
        .unwrap();
    let (mut wall, mut estimated, mut runs) = (0.0, 0.0, 0);
    for c in rbcflow::pipeline::case::resolve_study(&p, "ci", "tiny").unwrap() {
        let Some(e) = rbcflow::pipeline::estimate_seconds(&p, &c) else {
            continue;
        };
        let m = manifests
            .iter()
            .find(|m| m["case"] == c.id().as_str())
            .unwrap();
        wall += m["wall_s"].as_f64().unwrap();
        estimated += e;
        runs += 1;
    }
    assert!(runs > 0);
    assert!(
        listed.contains(&format!(
            "level 1: the {runs} finished run(s) took {:.2}x their estimates",
            wall / estimated
        )),
        "{wall} s against {estimated} s: {listed}"
    );

    // A figure that can no longer be drawn (its cases gone) does not stay behind from the
    // earlier render: its files are removed, and the command says so.
    std::fs::rename(env.dir.join("cache"), env.dir.join("cache-aside")).unwrap();
    let f3 = env.run(&["figures"]);
    assert!(f3.status.success(), "{}", text(&f3));
    assert!(!figs.join("fig99.png").exists() && !figs.join("fig99.svg").exists());
    let err = String::from_utf8_lossy(&f3.stderr);
    assert!(
        err.contains("cases missing from the cache: a, b") && err.contains("removed the earlier"),
        "{}",
        text(&f3)
    );
}

#[test]
fn a_failing_holds_check_exits_one() {
    let env = Env::new("fail", true);
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        out.contains("FAIL") && out.contains("wrong-on-purpose"),
        "{}",
        text(&r)
    );
    let report = std::fs::read_to_string(env.dir.join("figures/ci/REPORT.md")).unwrap();
    assert!(report.contains("**FAILS**"), "{report}");
}

#[test]
fn case_command_computes_one_case() {
    let env = Env::new("case", false);
    let r = env.run(&["case", "tiny/b"]);
    assert!(r.status.success(), "{}", text(&r));
    assert_eq!(env.entries().len(), 1);
    let bad = env.run(&["case", "tiny/zz"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("no case \"zz\""),
        "{}",
        text(&bad)
    );
}

/// Each bad file exits with 2 and names the problem.
#[test]
fn bad_pipeline_files_exit_two_naming_the_problem() {
    let good = tiny(false);
    let cases: Vec<(String, &str)> = vec![
        (
            good.replace("studies = [\"tiny\"]", "studies = [\"tiny\", \"nope\"]"),
            "nope",
        ),
        (
            good.replace(
                "title = \"tiny\"\nsection",
                "title = \"tiny\"\ncolour = 1\nsection",
            ),
            "colour",
        ),
        (
            good.replace("\"model.kind\" = \"capsule-capsule\"", "\"flow.rat\" = 1.0"),
            "rat",
        ),
        (
            good.replace("shear_stress_Pa = 0.5", "shear_stress_Pa = nan"),
            "shear_stress_Pa",
        ),
        (
            good.replace(
                "[profiles.other]\ndescription",
                "[profiles.other]\nstudies = [\"missing\"]\ndescription",
            ),
            "missing",
        ),
        (
            good.replace("expr = \"a.d_final < 0\"", "expr = \"zz.d_final < 0\""),
            "zz",
        ),
        (
            good.replace("expr = \"a.d_final < 0\"", "expr = \"a.colour < 0\""),
            "colour",
        ),
        (
            good.replace("reason = \"D is positive in shear\"\n", ""),
            "reason",
        ),
        (
            good.replace(
                "\"model.kind\" = \"capsule-capsule\"",
                "\"flow.rate\" = 1.0",
            ),
            "study point",
        ),
        (
            good.replace(
                "\"model.kind\" = \"capsule-capsule\"",
                "\"model.kind\" = \"capsul\"",
            ),
            "capsul",
        ),
        (good.replace("[pipeline]", "[pipeline"), "syntax"),
        (
            good.replace(
                "caption = \"D against t*.\"\n",
                "caption = \"D against t*.\"\nkey = true\n",
            )
            .replace("y = \"D\"\nx_label", "legend = true\ny = \"D\"\nx_label"),
            "key = true",
        ),
        (
            good.replace("name = \"b\"", "name = \"b\"\npartner = \"c\""),
            "partner",
        ),
        (
            good.replace("[studies.tiny.conclusions]\nci", "[studies.tiny.conclusions]\nnope"),
            "conclusions.nope",
        ),
        // A profile's own expectation: only at a profile of the check, and `differs`
        // with its reason.
        (
            good.replace(
                "reason = \"D is positive in shear\"\nprofiles = [\"ci\"]\n",
                "reason = \"D is positive in shear\"\nprofiles = [\"ci\"]\n[studies.tiny.checks.at.other]\nexpectation = \"holds\"\n",
            ),
            "at.other",
        ),
        (
            good.replace(
                "reason = \"D is positive in shear\"\nprofiles = [\"ci\"]\n",
                "reason = \"D is positive in shear\"\nprofiles = [\"ci\", \"other\"]\n[studies.tiny.checks.at.other]\nexpectation = \"differs\"\n",
            ),
            "at.other.reason",
        ),
        // Named quadratures: an unknown name (in a profile, in the cost model), a key that
        // is not a [numerics] key, a key given twice.
        (
            good.replace(
                "capsule = 0.01",
                "capsule = 0.01\n[cost.quadrature_factor.rough]\n2 = 0.5",
            ),
            "cost.quadrature_factor.rough",
        ),
        (
            good.replace(
                "[profiles.other]\ndescription",
                "[profiles.other]\nquadrature = \"rough\"\ndescription",
            ),
            "unknown quadrature \"rough\"",
        ),
        (
            good.replace(
                "[profiles.ci]",
                "[quadratures.rough]\nmembrane_degree = 4\n\n[profiles.ci]",
            ),
            "quadratures.rough",
        ),
        (
            good.replace(
                "[profiles.ci]\ndescription = \"test profile\"\nset = { \"shape.level\" = 1 }",
                "[quadratures.rough]\nmembrane_quadrature_degree = 4\n\n[profiles.ci]\ndescription = \"test profile\"\nquadrature = \"rough\"\nset = { \"shape.level\" = 1, \"numerics.membrane_quadrature_degree\" = 5 }",
            ),
            "give it in one place",
        ),
    ];
    for (i, (text_, needle)) in cases.iter().enumerate() {
        let dir = tmp(&format!("bad{i}"));
        std::fs::write(dir.join("pipeline.toml"), text_).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
            .args(["list", "--pipeline", "pipeline.toml", "--cache", "cache"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(needle) && err.contains("pipeline.toml"),
            "case {i}: expected {needle:?} in: {err}"
        );
    }
    // An unknown study or profile on the command line.
    let env = Env::new("badargs", false);
    for (args, needle) in [
        (vec!["list", "--profile", "nope"], "unknown profile"),
        (vec!["run", "--study", "nope"], "unknown study"),
    ] {
        let o = env.run(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(needle),
            "{}",
            text(&o)
        );
    }
}

/// The cache key follows every scene value and the profile; not the case's label.
#[test]
fn keys_change_with_the_scene() {
    use rbcflow::pipeline::{case::resolve_study, config::Pipeline};
    let p = Pipeline::parse(Path::new("pipeline.toml"), &tiny(false)).unwrap();
    let a = resolve_study(&p, "ci", "tiny").unwrap();
    let b = resolve_study(&p, "other", "tiny").unwrap();
    assert_ne!(a[0].key, a[1].key);
    assert_ne!(a[0].key, b[0].key);
    let again = resolve_study(&p, "ci", "tiny").unwrap();
    assert_eq!(a[0].key, again[0].key);
    let relabelled = tiny(false).replace("name = \"a\"", "name = \"a\"\nlabel = \"A\"");
    let p2 = Pipeline::parse(Path::new("pipeline.toml"), &relabelled).unwrap();
    assert_eq!(resolve_study(&p2, "ci", "tiny").unwrap()[0].key, a[0].key);
    let tol = tiny(false).replace(
        "scheme = \"explicit\"",
        "scheme = \"explicit\", tolerance = 2e-4",
    );
    let p3 = Pipeline::parse(Path::new("pipeline.toml"), &tol).unwrap();
    assert_ne!(resolve_study(&p3, "ci", "tiny").unwrap()[0].key, a[0].key);
    // The point's conversion is recorded: Ca = tau R / mu_s.
    assert!((a[0].derived.rate - 0.5 * 2.8206e-6 / 6e-6).abs() < 1e-4);
}

/// A named quadrature is its keys: `quadrature = "NAME"` gives the cache key of the same
/// `numerics.*` keys written out in `set`, and a set that spells out the code's defaults
/// gives the key of a scene without `[numerics]` (checked on the project's `default`).
#[test]
fn a_named_quadrature_is_its_keys() {
    use rbcflow::pipeline::{case::resolve_study, config::Pipeline};
    let keys = |text: &str| -> Vec<String> {
        let p = Pipeline::parse(Path::new("pipeline.toml"), text).unwrap();
        resolve_study(&p, "ci", "tiny")
            .unwrap()
            .into_iter()
            .map(|c| c.key)
            .collect()
    };
    let ci = "[profiles.ci]\ndescription = \"test profile\"\nset = { \"shape.level\" = 1 }";
    let with = |sets: &str, profile: &str| tiny(false).replace(ci, &format!("{sets}\n{profile}"));
    let named = with(
        "[quadratures.rough]\nmembrane_quadrature_degree = 4\nstokes_far_degree = 3\n",
        "[profiles.ci]\ndescription = \"d\"\nquadrature = \"rough\"\nset = { \"shape.level\" = 1 }",
    );
    let spelt = with(
        "[quadratures.rough]\nmembrane_quadrature_degree = 4\nstokes_far_degree = 3\n",
        "[profiles.ci]\ndescription = \"d\"\nset = { \"shape.level\" = 1, \"numerics.membrane_quadrature_degree\" = 4, \"numerics.stokes_far_degree\" = 3 }",
    );
    assert_eq!(keys(&named), keys(&spelt));
    assert_ne!(keys(&named), keys(&tiny(false)));
    // The cost model's factor of a named quadrature applies to the cases that run it (by
    // their values, however they were set), at its level.
    let estimate = |text: &str| -> f64 {
        let p = Pipeline::parse(Path::new("pipeline.toml"), text).unwrap();
        let c = &resolve_study(&p, "ci", "tiny").unwrap()[0];
        rbcflow::pipeline::estimate_seconds(&p, c).unwrap()
    };
    let factor = "capsule = 0.01\n[cost.quadrature_factor.rough]\n1 = 0.25";
    let with_factor = |t: &str| t.replace("capsule = 0.01", factor);
    let base = estimate(&tiny(false));
    assert!((estimate(&with_factor(&named)) - 0.25 * base).abs() < 1e-12 * base);
    assert!((estimate(&with_factor(&spelt)) - 0.25 * base).abs() < 1e-12 * base);
    assert!(
        (estimate(&named) - base).abs() < 1e-12 * base,
        "no factor given"
    );
    // The project's `default` set is the code's defaults.
    let project =
        Pipeline::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("pipeline.toml")).unwrap();
    let default = toml::to_string(&project.file.quadratures["default"]).unwrap();
    let defaults = with(
        &format!("[quadratures.default]\n{default}"),
        "[profiles.ci]\ndescription = \"d\"\nquadrature = \"default\"\nset = { \"shape.level\" = 1 }",
    );
    assert_eq!(keys(&defaults), keys(&tiny(false)));
}

/// The quasi-sphere cases of `reference-shapes` are the scenes of `tank-treading`: the same
/// cache entries, computed once.
#[test]
fn reference_shapes_reuse_the_tank_treading_cases() {
    use rbcflow::pipeline::case::resolve_study;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipeline.toml");
    let p = rbcflow::pipeline::config::Pipeline::load(&path).unwrap();
    for profile in ["quick", "paper"] {
        let tt = resolve_study(&p, profile, "tank-treading").unwrap();
        let rs = resolve_study(&p, profile, "reference-shapes").unwrap();
        let key = |cases: &[rbcflow::pipeline::case::CaseDef], n: &str| {
            cases.iter().find(|c| c.name == n).unwrap().key.clone()
        };
        for (a, b) in [
            ("capsule_ip", "capsule_qs_ip"),
            ("capsule_vort", "capsule_qs_vort"),
            ("cc_ip", "cc_qs_ip"),
            ("cc_vort", "cc_qs_vort"),
        ] {
            assert_eq!(key(&tt, a), key(&rs, b), "{profile}: {a} against {b}");
        }
        assert_ne!(key(&rs, "capsule_disc_ip"), key(&rs, "capsule_qs_ip"));
        assert_ne!(key(&tt, "capsule_ip"), key(&tt, "capsule_vort"));
    }
}

/// A trade-off setting means the same runs at every profile that has no study overrides of
/// its own (quick and paper): a key the setting leaves out would otherwise come from the
/// profile (the paper profile projects the volume), and the paper profile's trade-off
/// would recompute runs the quick one has cached.
#[test]
fn a_tradeoff_setting_is_the_same_runs_at_quick_and_paper() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipeline.toml");
    let p = rbcflow::pipeline::config::Pipeline::load(&path).unwrap();
    let spec = p.file.tradeoff.as_ref().unwrap();
    let keys = |profile: &str| -> Vec<(String, String, String)> {
        rbcflow::pipeline::tradeoff::resolve(&p, spec, profile)
            .unwrap()
            .into_iter()
            .flat_map(|v| {
                v.cases
                    .into_iter()
                    .map(move |c| (v.setting.clone(), c.name.clone(), c.key))
            })
            .collect()
    };
    let (quick, paper) = (keys("quick"), keys("paper"));
    assert!(!quick.is_empty());
    assert_eq!(quick.len(), paper.len());
    for (q, pp) in quick.iter().zip(&paper) {
        assert_eq!(q, pp, "setting {} case {}", q.0, q.1);
    }
}

/// The project's own pipeline.toml is valid at every profile.
#[test]
fn the_project_pipeline_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipeline.toml");
    let p = rbcflow::pipeline::config::Pipeline::load(&path).unwrap();
    for profile in ["ci", "quick", "paper"] {
        for s in p.studies_for(profile, &[]).unwrap() {
            if s == rbcflow::pipeline::tradeoff::TRADEOFF {
                let spec = p.file.tradeoff.as_ref().unwrap();
                let variants = rbcflow::pipeline::tradeoff::resolve(&p, spec, profile).unwrap();
                assert!(variants.iter().all(|v| !v.cases.is_empty()));
                continue;
            }
            assert!(!rbcflow::pipeline::case::resolve_study(&p, profile, &s)
                .unwrap()
                .is_empty());
        }
    }
}

/// The README's table of checks is the pipeline's (scripts/check_table.py regenerates it).
#[test]
fn readme_lists_every_check() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = rbcflow::pipeline::config::Pipeline::load(&root.join("pipeline.toml")).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let mut n = 0;
    for (study, s) in &p.file.studies {
        for c in &s.checks {
            // The expectation at each profile where the check is evaluated.
            let marks: Vec<&str> = ["ci", "quick", "paper"]
                .iter()
                .map(|pr| {
                    if c.profiles.iter().any(|x| x == pr) {
                        c.expectation_at(pr).0.word()
                    } else {
                        ""
                    }
                })
                .collect();
            let row = format!(
                "| {study} | `{}` | L{} | {} |",
                c.id,
                c.line,
                marks.join(" | ")
            );
            assert!(
                readme.lines().any(|l| l == row),
                "README lacks {row:?}: run scripts/check_table.py"
            );
            n += 1;
        }
    }
    let table_rows = readme
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains(" | `") && l.contains(" | L"))
        .count();
    assert_eq!(
        table_rows, n,
        "the README's table has rows for checks that do not exist"
    );
}

/// A fit over cases end to end: three capsules at shear stresses 0.25, 0.5 and 1 Pa over
/// 0.2 t*, where the early deformation grows like Ca t (D ~ Ca at a fixed t*): the fitted
/// exponent of D against the shear rate is 1 within 10 %, the check on it holds, and the
/// sweep panel with the fitted line and a slope line is drawn.
#[test]
fn a_power_law_fit_over_cases() {
    let text_ = tiny(false)
        .replace(
            "[[studies.tiny.cases]]\nname = \"a\"\n",
            "[[studies.tiny.cases]]\nname = \"a\"\n[[studies.tiny.cases]]\nname = \"s_lo\"\nset = { \"point.shear_stress_Pa\" = 0.25 }\n[[studies.tiny.cases]]\nname = \"s_hi\"\nset = { \"point.shear_stress_Pa\" = 1.0 }\n",
        )
        .replace(
            "[[studies.tiny.checks]]\nid = \"reaches-the-end\"",
            "[[studies.tiny.fits]]\nname = \"dfit\"\ncases = \"s_*\"\nx = \"shear_rate_per_s\"\ny = \"d_final\"\n[[studies.tiny.fits]]\nname = \"dall\"\ncases = \"*\"\nx = \"shear_rate_per_s\"\ny = \"d_final\"\n\n[[studies.tiny.checks]]\nid = \"d-linear-in-ca\"\nstatement = \"D grows like Ca\"\nline = 3\nexpr = \"0.9 < dall.exponent < 1.1 and dall.points == 3\"\nexpectation = \"holds\"\nprofiles = [\"ci\"]\n\n[[studies.tiny.figures]]\nid = \"fig98\"\ntitle = \"fit\"\ncaption = \"D against the rate.\"\n[[studies.tiny.figures.panels]]\nkind = \"sweep\"\nx = \"shear_rate_per_s\"\ny = \"d_final\"\nx_log = true\ny_log = true\nx_label = \"rate\"\ny_label = \"D\"\nslope_lines = [1.0]\nseries = [{ cases = \"*\", label = \"capsule\", fit = \"power-law\", mark = \"points\" }]\n\n[[studies.tiny.checks]]\nid = \"reaches-the-end\"",
        );
    // `dfit` matches two cases: rejected when the pipeline is read.
    let bad = Env::with_text("fitbad", &text_);
    let o = bad.run(&["list"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a fit needs at least 3"));
    // Without it: b is a capsule-capsule, so fit the capsules a, s_lo, s_hi by "*" minus b.
    let good = text_
        .replace("name = \"dfit\"\ncases = \"s_*\"\nx = \"shear_rate_per_s\"\ny = \"d_final\"\n[[studies.tiny.fits]]\n", "")
        .replace("[[studies.tiny.cases]]\nname = \"b\"\nset = { \"model.kind\" = \"capsule-capsule\" }\n", "")
        .replace("series = [{ cases = \"a\" }, { cases = \"b\" }]", "series = [{ cases = \"a\" }]")
        .replace("a.t_end >= 0.2 - 1e-9 and b.t_end >= 0.2 - 1e-9", "a.t_end >= 0.2 - 1e-9");
    let env = Env::with_text("fit", &good);
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let checks: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(env.dir.join("figures/ci/checks.json")).unwrap(),
    )
    .unwrap();
    let row = checks
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "d-linear-in-ca")
        .unwrap();
    assert_eq!(row["verdict"], "holds", "{row}");
    let (w, h, _) = png_pixels(&env.dir.join("figures/ci/fig98.png"));
    assert!(w > 100 && h > 100);
}

/// The trade-off study of the tiny pipeline: three settings of case `a`, one of them the
/// study's own scene (so its cache entry is shared), errors against the finest, the
/// figure, the report's section, a setting's case run alone, and bad `[tradeoff]` input.
#[test]
fn the_tradeoff_study_measures_settings_against_the_finest() {
    let tradeoff = r#"
[tradeoff]
title = "speed against accuracy"
[[tradeoff.settings]]
name = "coarse"
set = { "time.tolerance" = 1e-2 }
[[tradeoff.settings]]
name = "same"
set = { "shape.level" = 1 }
[[tradeoff.settings]]
name = "fine"
label = "tolerance 1e-6"
set = { "time.tolerance" = 1e-6 }
[[tradeoff.studies]]
study = "tiny"
cases = ["a"]
settings = ["coarse", "same", "fine"]
reference = ["fine"]
observables = [
    { name = "D", expr = "a.d_final" },
    { name = "angle", expr = "a.theta_final", scale = 0.5 },
    { name = "regime", expr = "a.regime" },
]
"#;
    let good = tiny(false).replace("studies = [\"tiny\"]", "studies = [\"tiny\", \"tradeoff\"]")
        + tradeoff;
    let env = Env::with_text("tradeoff", &good);
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    // a and b of the study, a at "coarse" and at "fine"; "same" is the study's a.
    assert_eq!(env.entries().len(), 4, "{}", text(&r));
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(env.dir.join("figures/ci/tradeoff.json")).unwrap(),
    )
    .unwrap();
    let st = &json[0];
    assert_eq!(st["study"], "tiny");
    assert_eq!(st["reference"], "fine");
    let settings = st["settings"].as_array().unwrap();
    let names: Vec<&str> = settings
        .iter()
        .map(|s| s["setting"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["coarse", "same", "fine"]);
    for s in settings {
        assert_eq!(s["complete"], true, "{s}");
        assert!(s["wall_s"].as_f64().unwrap() > 0.0, "{s}");
        assert!(s["steps"].as_u64().unwrap() > 0, "{s}");
        // An observable costs the runs it reads: here case a, the setting's only case.
        assert_eq!(s["costs"]["D"].as_f64(), s["wall_s"].as_f64(), "{s}");
        // The check on `a` alone is evaluated at every setting; the one needing `b`
        // (not run by the trade-off) is not.
        assert_eq!(s["verdicts"]["recorded-difference"], "differs", "{s}");
        assert_eq!(s["verdicts"]["reaches-the-end"], "not-evaluated", "{s}");
        // 0.2 t* is too short to classify: the regime is undetermined, so it has no
        // value and no error (never a made-up 0).
        assert!(
            s["errors"]["regime"].is_null() && s["values"]["regime"].is_null(),
            "{s}"
        );
    }
    let err = |i: usize, o: &str| settings[i]["errors"][o].as_f64().unwrap();
    assert_eq!(err(2, "D"), 0.0);
    assert_eq!(err(2, "angle"), 0.0);
    // A looser tolerance is further from the reference than the study's 1e-4 default.
    assert!(err(0, "D") >= err(1, "D") && err(0, "D") > 0.0, "{st}");
    let report = std::fs::read_to_string(env.dir.join("figures/ci/REPORT.md")).unwrap();
    assert_eq!(
        report
            .matches("## tradeoff: speed against accuracy")
            .count(),
        1,
        "one trade-off section: {report}"
    );
    assert!(
        report.contains("Reference (error 0): setting `fine`"),
        "{report}"
    );
    assert!(report.contains("tolerance 1e-6"), "{report}");
    let (w, h, _) = png_pixels(&env.dir.join("figures/ci/tradeoff-tiny.png"));
    assert!(w > 100 && h > 100);
    // `list` names each setting's case; `case` runs one (what a Slurm task calls).
    let l = env.run(&["list", "--study", "tradeoff"]);
    assert!(
        String::from_utf8_lossy(&l.stdout).contains("tiny/a@coarse"),
        "{}",
        text(&l)
    );
    let c = env.run(&["case", "tiny/a@coarse"]);
    assert_eq!(c.status.code(), Some(0), "{}", text(&c));
    let c = env.run(&["case", "tiny/a@nope"]);
    assert_eq!(c.status.code(), Some(2), "{}", text(&c));
    assert!(
        String::from_utf8_lossy(&c.stderr).contains("nope"),
        "{}",
        text(&c)
    );

    for (i, (bad, needle)) in [
        (
            good.replace("reference = [\"fine\"]", "reference = [\"finest\"]"),
            "finest",
        ),
        (
            good.replace("expr = \"a.d_final\"", "expr = \"b.d_final\""),
            "\"b\"",
        ),
        (
            good.replace("expr = \"a.d_final\"", "expr = \"a.colour\""),
            "colour",
        ),
        (good.replace("scale = 0.5", "scale = -1.0"), "scale"),
        (good.replace("cases = [\"a\"]", "cases = [\"z\"]"), "\"z\""),
        (
            good.replace("\"time.tolerance\" = 1e-2", "\"time.tolerans\" = 1e-2"),
            "tolerans",
        ),
        (
            good.replace("studies = [\"tiny\", \"tradeoff\"]", "studies = [\"tiny\"]"),
            "tradeoff",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let e = Env::with_text(&format!("tradeoff-bad{i}"), &bad);
        let o = e.run(&["list"]);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", text(&o));
        let msg = String::from_utf8_lossy(&o.stderr);
        assert!(
            msg.contains(needle),
            "case {i}: expected {needle:?} in {msg}"
        );
    }
}

/// A matrix figure (the `extremes` study's kind): a run stopped by its step budget is a red
/// cell and a finished one green; the figure's caption and the report's case table name the
/// stop; a matrix of an unknown quantity is bad input.
#[test]
fn a_matrix_figure_shows_which_runs_ended_and_which_stopped() {
    let matrix = r#"
[[studies.tiny.cases]]
name = "stopped"
set = { "time.max_steps" = 2 }

[[studies.tiny.figures]]
id = "fig97"
title = "outcomes"
caption = "Which runs ended."
cols = 2
panel_size = [600, 400]
[[studies.tiny.figures.panels]]
kind = "matrix"
y = "outcome"
x_label = "model"
y_label = "corner"
series = [{ cases = "a", label = "the point" }, { cases = "b", label = "the point" }, { cases = "stopped", label = "2 steps" }]
[[studies.tiny.figures.panels]]
kind = "matrix"
y = "volume_drift"
y_log = true
x_label = "model"
y_label = "corner"
series = [{ cases = "a", label = "the point" }, { cases = "stopped", label = "2 steps" }]
"#;
    let good = format!("{}{matrix}", tiny(false));
    let env = Env::with_text("matrix", &good);
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let figs = env.dir.join("figures/ci");
    let (w, h, px) = png_pixels(&figs.join("fig97.png"));
    assert_eq!(w, 1200, "{w} x {h}");
    // Cell colours of src/pipeline/matrix_figures.rs: ended (a, b) and stopped.
    let count = |c: [u8; 3]| px.iter().filter(|p| **p == c).count();
    let (ended, stopped) = (count([170, 220, 170]), count([240, 150, 150]));
    assert!(
        ended > 2 * stopped && stopped > 2000,
        "ended {ended}, stopped {stopped} pixels"
    );
    // The caption names the drawn run that stopped, and only that one.
    let svg = std::fs::read_to_string(figs.join("fig97.svg")).unwrap();
    assert!(
        svg.contains("Stopped before the end of the span: stopped (t* = ")
            && !svg.contains(" a (t* = "),
        "caption of fig97.svg"
    );
    let report = std::fs::read_to_string(figs.join("REPORT.md")).unwrap();
    assert!(
        report.contains("| stopped | Capsule |")
            && report.contains("stopped (t* = ")
            && report.contains(": step budget)"),
        "{report}"
    );
    // A row with two capsules, and an unknown quantity: exit 2 naming the problem.
    let two = good.replace(
        "series = [{ cases = \"a\", label = \"the point\" }, { cases = \"stopped\", label = \"2 steps\" }]",
        "series = [{ cases = \"*\", label = \"all\" }]",
    );
    let env2 = Env::with_text("matrix-two", &two);
    let f = env2.run(&["run"]);
    assert!(
        String::from_utf8_lossy(&f.stderr).contains("has two Capsule cases"),
        "{}",
        text(&f)
    );
    let bad = good.replace("y = \"volume_drift\"", "y = \"volume_drift_typo\"");
    let env3 = Env::with_text("matrix-bad", &bad);
    let o = env3.run(&["list"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("matrix y = \"volume_drift_typo\""),
        "{}",
        text(&o)
    );
}

/// `perf-scaling.png` from the benchmark records named by `[perf]`, drawn by `figures`
/// without computing a case; a file that cannot be read is named in the report.
#[test]
fn the_cost_figure_is_drawn_from_the_benchmark_records() {
    let with_perf = format!(
        "{}\n[perf]\nrecords = \"bench.jsonl\"\nsource = \"test records\"\n",
        tiny(false)
    );
    let env = Env::with_text("perf", &with_perf);
    let mut records = String::new();
    for (level, n, s) in [(1, 42, 0.02), (2, 162, 0.2), (3, 642, 3.0)] {
        for (model, factor) in [("capsule", 1.0), ("vesicle", 2.0)] {
            records += &format!(
                "{{\"level\": {level}, \"model\": \"{model}\", \"control_points\": {n}, \"implicit_step_s_estimate\": {}, \"peak_mem_mb\": {}}}\n",
                s * factor,
                40.0 * level as f64
            );
        }
    }
    std::fs::write(env.dir.join("bench.jsonl"), records).unwrap();
    let f = env.run(&["figures"]);
    assert_eq!(f.status.code(), Some(0), "{}", text(&f));
    assert!(env.entries().is_empty(), "figures ran a case");
    let figs = env.dir.join("figures/ci");
    let (w, _, px) = png_pixels(&figs.join("perf-scaling.png"));
    assert_eq!(w, 1120);
    let blue = px.iter().filter(|p| **p == [0, 0, 255]).count();
    assert!(blue > 100, "{blue} capsule-blue pixels");
    std::fs::write(env.dir.join("bench.jsonl"), "{\"level\": 1}\n").unwrap();
    let f = env.run(&["figures"]);
    assert_eq!(f.status.code(), Some(0), "{}", text(&f));
    let report = std::fs::read_to_string(figs.join("REPORT.md")).unwrap();
    assert!(
        report.contains("**Not drawn: bench.jsonl: line 1:"),
        "{report}"
    );
}

#[test]
fn a_selective_rerun_keeps_the_report_of_the_other_studies() {
    // Two studies of the same scenes (so the same two cached cases).
    let base = tiny(false);
    let study = &base[base.find("[studies.tiny]").unwrap()..];
    let twin = study
        .replace("studies.tiny", "studies.twin")
        .replace("fig99", "fig98");
    let pipeline = base.replace("studies = [\"tiny\"]", "studies = [\"tiny\", \"twin\"]") + &twin;
    let env = Env::with_text("selective", &pipeline);
    let r = env.run(&["run"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
    let figs = env.dir.join("figures/ci");
    let read = |f: &str| std::fs::read_to_string(figs.join(f)).unwrap();
    let (report, checks) = (read("REPORT.md"), read("checks.json"));
    assert!(report.contains("\n## tiny: ") && report.contains("\n## twin: "));
    // `figures` and `run` of one study rewrite its section and rows only: with nothing
    // changed, both files come out byte for byte the same.
    for args in [
        &["figures", "--study", "twin"][..],
        &["run", "--study", "tiny"],
        &["check", "--study", "twin"],
    ] {
        let o = env.run(args);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
        assert_eq!(read("REPORT.md"), report, "{args:?}: REPORT.md changed");
        assert_eq!(read("checks.json"), checks, "{args:?}: checks.json changed");
    }
    // A folder without a report gets the selected study's alone.
    let o = env.run(&["figures", "--study", "twin", "--figures", "alone"]);
    assert!(o.status.success(), "{}", text(&o));
    let alone = std::fs::read_to_string(env.dir.join("alone/REPORT.md")).unwrap();
    assert!(alone.contains("\n## twin: ") && !alone.contains("\n## tiny: "));
}
