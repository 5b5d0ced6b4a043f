//! Property-based tests of the scene and pipeline parsers on random documents: arbitrary
//! text, the project's own files with random values put in, keys removed or added, and
//! lines cut, doubled or dropped. Whatever the document, parsing and resolving (every
//! study at every profile of a pipeline) returns a value or an error: never a panic.
//! Bounded: `RBCFLOW_PROPTEST_CASES` documents per property (default 384: about 4 s).

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::Config;

use rbcflow::pipeline::{case::resolve_study, config::Pipeline};
use rbcflow::scene::Scene;

fn config() -> Config {
    let cases = std::env::var("RBCFLOW_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(384);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

fn project_file(rel: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).unwrap()
}

fn scenes() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    v.sort();
    v
}

/// Parses and resolves a scene; only a panic fails.
fn scene_never_panics(text: &str) {
    if let Ok(s) = Scene::from_toml(text) {
        let _ = s.resolve();
    }
}

/// Parses a pipeline and resolves every study of every profile; only a panic fails.
fn pipeline_never_panics(text: &str) {
    let Ok(p) = Pipeline::parse(Path::new("pipeline.toml"), text) else {
        return;
    };
    let profiles: Vec<String> = p.file.profiles.keys().cloned().collect();
    for profile in profiles {
        if let Ok(studies) = p.studies_for(&profile, &[]) {
            for s in studies {
                let _ = resolve_study(&p, &profile, &s);
            }
        }
    }
}

/// A value of any TOML type, with the numbers a parser must refuse where a positive one is
/// needed (NaN, infinities, zero, negatives, huge).
fn value() -> impl Strategy<Value = toml::Value> {
    let special = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1e308),
        Just(5e-324),
        any::<f64>(),
    ];
    let words = prop_oneof![
        Just(String::new()),
        Just("sphere".to_string()),
        Just("capsule".to_string()),
        Just("shear".to_string()),
        Just("explicit".to_string()),
        Just("ci".to_string()),
        Just("a.b..c".to_string()),
        Just("*".to_string()),
        proptest::collection::vec(any::<char>(), 0..12).prop_map(|c| c.into_iter().collect()),
    ];
    let leaf = prop_oneof![
        special.prop_map(toml::Value::Float),
        prop_oneof![
            Just(0i64),
            Just(-1),
            Just(1),
            Just(7),
            Just(i64::MAX),
            Just(i64::MIN),
            any::<i64>()
        ]
        .prop_map(toml::Value::Integer),
        words.prop_map(toml::Value::String),
        any::<bool>().prop_map(toml::Value::Boolean),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..4).prop_map(toml::Value::Array),
            proptest::collection::vec(
                (
                    prop_oneof![
                        Just("kind".to_string()),
                        Just("end".to_string()),
                        Just("set".to_string()),
                        Just("nope".to_string())
                    ],
                    inner
                ),
                0..3
            )
            .prop_map(|kv| toml::Value::Table(kv.into_iter().collect())),
        ]
    })
}

/// One change to a document.
#[derive(Clone, Debug)]
enum Edit {
    /// Replace the `n`-th value (counting tables, arrays and leaves, depth first).
    Replace(usize, toml::Value),
    /// Remove the `n`-th value.
    Remove(usize),
    /// Add a key to the `n`-th table (or the root).
    Add(usize, String, toml::Value),
}

fn edit() -> impl Strategy<Value = Edit> {
    let key = prop_oneof![
        Just("nope".to_string()),
        Just("end".to_string()),
        Just("level".to_string()),
        Just("kind".to_string()),
        Just("friction".to_string()),
        Just("studies".to_string()),
    ];
    prop_oneof![
        (any::<usize>(), value()).prop_map(|(n, v)| Edit::Replace(n, v)),
        any::<usize>().prop_map(Edit::Remove),
        (any::<usize>(), key, value()).prop_map(|(n, k, v)| Edit::Add(n, k, v)),
    ]
}

fn count(v: &toml::Value) -> usize {
    1 + match v {
        toml::Value::Table(t) => t.values().map(count).sum(),
        toml::Value::Array(a) => a.iter().map(count).sum(),
        _ => 0,
    }
}

/// Applies `e` to the value numbered `*n` under `v` (depth first, `v` itself 0); returns
/// whether it was applied.
fn apply(v: &mut toml::Value, n: &mut usize, e: &Edit) -> bool {
    // Children are visited by index so that the edited child can be replaced or removed.
    match v {
        toml::Value::Table(t) => {
            if *n == 0 {
                if let Edit::Add(_, k, val) = e {
                    t.insert(k.clone(), val.clone());
                    return true;
                }
            }
            *n = n.wrapping_sub(1);
            let keys: Vec<String> = t.keys().cloned().collect();
            for k in keys {
                if *n == 0 {
                    match e {
                        Edit::Replace(_, val) => {
                            t.insert(k, val.clone());
                            return true;
                        }
                        Edit::Remove(_) => {
                            t.remove(&k);
                            return true;
                        }
                        Edit::Add(..) => {}
                    }
                }
                if apply(t.get_mut(&k).unwrap(), n, e) {
                    return true;
                }
            }
            false
        }
        toml::Value::Array(a) => {
            *n = n.wrapping_sub(1);
            for i in 0..a.len() {
                if *n == 0 {
                    match e {
                        Edit::Replace(_, val) => {
                            a[i] = val.clone();
                            return true;
                        }
                        Edit::Remove(_) => {
                            a.remove(i);
                            return true;
                        }
                        Edit::Add(..) => {}
                    }
                }
                if apply(&mut a[i], n, e) {
                    return true;
                }
            }
            false
        }
        _ => {
            *n = n.wrapping_sub(1);
            false
        }
    }
}

/// `text` with the edits applied (a document that no longer serialises is returned as the
/// original text).
fn edited(text: &str, edits: &[Edit]) -> String {
    let mut doc: toml::Value = toml::from_str(text).unwrap();
    for e in edits {
        let total = count(&doc);
        let target = match e {
            Edit::Replace(n, _) | Edit::Remove(n) | Edit::Add(n, ..) => n % total,
        };
        let mut n = target;
        apply(&mut doc, &mut n, e);
    }
    toml::to_string(&doc).unwrap_or_else(|_| text.to_string())
}

/// Line-level damage: drop, double or cut line `i` (modulo the number of lines).
fn damaged(text: &str, ops: &[(u8, usize, usize)]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(op, i, cut) in ops {
        if lines.is_empty() {
            break;
        }
        let i = i % lines.len();
        match op % 3 {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            _ => {
                let l = &lines[i];
                let mut k = cut % (l.len() + 1);
                while !l.is_char_boundary(k) {
                    k -= 1;
                }
                lines[i] = l[..k].to_string();
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_text_never_panics(chars in proptest::collection::vec(any::<char>(), 0..200)) {
        let text: String = chars.into_iter().collect();
        scene_never_panics(&text);
        pipeline_never_panics(&text);
    }

    #[test]
    fn edited_scenes_never_panic(which in any::<usize>(), edits in proptest::collection::vec(edit(), 1..5)) {
        let all = scenes();
        let text = edited(&all[which % all.len()], &edits);
        scene_never_panics(&text);
    }

    #[test]
    fn edited_pipelines_never_panic(edits in proptest::collection::vec(edit(), 1..5)) {
        let text = edited(&project_file("pipeline.toml"), &edits);
        pipeline_never_panics(&text);
    }

    #[test]
    fn damaged_files_never_panic(
        which in any::<usize>(),
        ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6),
    ) {
        let mut all = scenes();
        all.push(project_file("pipeline.toml"));
        let text = damaged(&all[which % all.len()], &ops);
        scene_never_panics(&text);
        pipeline_never_panics(&text);
    }
}

/// The edits do reach the parsers: a replaced value changes the document, and a NaN in
/// a scene's viscosity ratio is refused by name.
#[test]
fn the_edits_change_the_documents() {
    let text = project_file("scenes/capsule.toml");
    let doc: toml::Value = toml::from_str(&text).unwrap();
    let total = count(&doc);
    let mut changed = 0;
    for n in 1..total {
        let e = edited(&text, &[Edit::Replace(n, toml::Value::Float(f64::NAN))]);
        if e != toml::to_string(&doc).unwrap() {
            changed += 1;
        }
    }
    assert_eq!(changed, total - 1);
    let nan = text.replace("viscosity_ratio = 1.0", "viscosity_ratio = nan");
    let err = Scene::from_toml(&nan)
        .unwrap()
        .resolve()
        .unwrap_err()
        .to_string();
    assert!(err.contains("flow.viscosity_ratio"), "{err}");
}
