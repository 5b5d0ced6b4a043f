//! The tiny pipeline of the pipeline tests (level 1, a capsule from a sphere) and a
//! scratch folder to run `rbcflow` in.

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rbcflow-pipeline-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A tiny pipeline: one study, two cases (capsule and capsule-capsule), three checks
/// (one holds, one is recorded as differing, and `failing` optionally expects to hold
/// and does not).
pub fn tiny(failing: bool) -> String {
    tiny_with(failing, 0.2)
}

/// [`tiny`] with the scene's end time `end` (the checks ask for 0.2 or more).
pub fn tiny_with(failing: bool, end: f64) -> String {
    let fail = if failing {
        r#"
[[studies.tiny.checks]]
id = "wrong-on-purpose"
statement = "a statement that does not hold"
line = 1
expr = "a.t_end > 1e9"
expectation = "holds"
profiles = ["ci"]
"#
    } else {
        ""
    };
    format!(
        r#"
[pipeline]
studies = ["tiny"]
default_profile = "ci"

[constants]
cell_volume_um3 = 94.0
shear_modulus_uN_per_m = 6.0
eta_int_mPa_s = 10.0
friction_pN_s_per_um3 = 144.0

[cost]
source = "test"
strain_per_step = 0.025
[cost.seconds_per_step.1]
capsule = 0.01

[profiles.ci]
description = "test profile"
set = {{ "shape.level" = 1 }}

[profiles.other]
description = "a longer span"
set = {{ "shape.level" = 1, "time.end" = 0.3 }}

[studies.tiny]
title = "tiny"
section = "test"
point = {{ flow = "shear", eta_ext_mPa_s = 10.0, shear_stress_Pa = 0.5 }}

[studies.tiny.scene]
shape = {{ kind = "sphere" }}
model = {{ kind = "capsule" }}
time = {{ end = {end:?}, scheme = "explicit" }}
output = {{ every = 0.05 }}

[studies.tiny.conclusions]
ci = "the tiny runs end where they should"

[[studies.tiny.cases]]
name = "a"
[[studies.tiny.cases]]
name = "b"
set = {{ "model.kind" = "capsule-capsule" }}

[[studies.tiny.figures]]
id = "fig99"
title = "tiny"
caption = "D against t*."
[[studies.tiny.figures.panels]]
letter = "(a)"
kind = "timeseries"
y = "D"
x_label = "t*"
y_label = "D"
series = [{{ cases = "a" }}, {{ cases = "b" }}]

[[studies.tiny.checks]]
id = "reaches-the-end"
statement = "the runs reach their end"
line = 1
expr = "a.t_end >= 0.2 - 1e-9 and b.t_end >= 0.2 - 1e-9"
expectation = "holds"
profiles = ["ci", "other"]

[[studies.tiny.checks]]
id = "recorded-difference"
statement = "a statement our solver does not reproduce"
line = 2
expr = "a.d_final < 0"
expectation = "differs"
reason = "D is positive in shear"
profiles = ["ci"]
{fail}"#
    )
}

pub struct Env {
    pub dir: PathBuf,
}

impl Env {
    pub fn new(name: &str, failing: bool) -> Self {
        Self::with_text(name, &tiny(failing))
    }

    /// A folder with `text` as its pipeline.toml.
    pub fn with_text(name: &str, text: &str) -> Self {
        let dir = tmp(name);
        std::fs::write(dir.join("pipeline.toml"), text).unwrap();
        Env { dir }
    }

    pub fn run(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_rbcflow"))
            .args(args)
            .args(["--pipeline", "pipeline.toml", "--cache", "cache"])
            .current_dir(&self.dir)
            .output()
            .expect("run rbcflow")
    }

    pub fn entries(&self) -> Vec<PathBuf> {
        let d = self.dir.join("cache/cases");
        let mut v: Vec<PathBuf> = std::fs::read_dir(&d)
            .map(|r| r.map(|e| e.unwrap().path()).collect())
            .unwrap_or_default();
        v.sort();
        v
    }
}

pub fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}
