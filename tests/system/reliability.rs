//! Nothing lost, with real processes and signals: two `rbcflow run` on one cache, a case
//! killed (SIGKILL) or stopped (SIGTERM, SIGINT) in its middle and resumed. The tiny
//! pipeline of tests/system/pipeline.rs (level 1, a capsule from a sphere), a longer span.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::pipeline::{text, tiny_with, Env};

fn spawn(dir: &Path, args: &[&str], cache: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(args)
        .args(["--pipeline", "pipeline.toml", "--cache", cache])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start rbcflow")
}

/// The run folder of the only entry of `cache`.
fn run_dir(dir: &Path, cache: &str) -> Option<PathBuf> {
    let d = std::fs::read_dir(dir.join(cache).join("cases")).ok()?;
    d.filter_map(|e| e.ok())
        .map(|e| e.path().join("run"))
        .next()
}

/// The time of the checkpoint of the only entry of `cache`, if any.
fn checkpoint_time(dir: &Path, cache: &str) -> Option<f64> {
    let p = run_dir(dir, cache)?.join("checkpoint.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    v["time"].as_f64()
}

/// Waits until the case in `cache` has a checkpoint past `t` (the process still running).
fn wait_for_checkpoint(child: &mut Child, dir: &Path, cache: &str, t: f64) -> f64 {
    let start = Instant::now();
    loop {
        if let Some(tc) = checkpoint_time(dir, cache).filter(|&tc| tc > t) {
            return tc;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the case ended ({status}) before a checkpoint past t* = {t}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint past t* = {t} after 300 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The last row of the time series of the only entry of `cache`.
fn last_row(dir: &Path, cache: &str) -> Vec<f64> {
    last_csv_row(&run_dir(dir, cache).unwrap().join("timeseries.csv"))
}

/// The last row of the CSV file `path`, as numbers.
fn last_csv_row(path: &Path) -> Vec<f64> {
    let t = std::fs::read_to_string(path).unwrap();
    t.lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The span of the interrupted runs: long enough to stop one in its middle.
const END: f64 = 1.0;

/// A run killed (SIGKILL) in its middle resumes from its last checkpoint; one stopped by
/// SIGTERM or SIGINT writes a checkpoint at the step it was in, exits with 128 + the
/// signal, leaves no manifest, and resumes. Each ends where an uninterrupted run ends, to
/// the scheme's tolerance (1e-4 R per step, explicit).
#[test]
fn killed_and_stopped_cases_resume_to_the_same_result() {
    let env = Env::with_text("signals", &tiny_with(false, END));
    let whole = spawn(&env.dir, &["case", "tiny/a"], "whole");
    let out = whole.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let reference = last_row(&env.dir, "whole");
    assert!((reference[0] - END).abs() < 1e-9, "{reference:?}");

    for (sig, code) in [("KILL", None), ("TERM", Some(143)), ("INT", Some(130))] {
        let cache = format!("cache-{sig}");
        let mut child = spawn(&env.dir, &["case", "tiny/a"], &cache);
        let before = wait_for_checkpoint(&mut child, &env.dir, &cache, 0.3 * END);
        signal(&child, sig);
        let out = child.wait_with_output().unwrap();
        let entry = run_dir(&env.dir, &cache).unwrap();
        let entry = entry.parent().unwrap();
        assert!(
            !entry.join("complete.json").exists(),
            "{sig}: manifest written"
        );
        let at = checkpoint_time(&env.dir, &cache).unwrap();
        assert!(at >= before && at < END, "{sig}: checkpoint at {at}");
        // `rbcflow list` tells how far the partial case got.
        let listed = spawn(&env.dir, &["list"], &cache)
            .wait_with_output()
            .unwrap();
        let listing = String::from_utf8_lossy(&listed.stdout);
        let shown: f64 = listing
            .split("resumes from its checkpoint at t* = ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{sig}: no checkpoint time listed:\n{listing}"));
        assert!(
            // Four decimals listed; the span END = 1 as "of 1".
            (shown - at).abs() <= 1e-4 && listing.contains(&format!("of {END}, ")),
            "{sig}: listed t* = {shown}, checkpoint at {at}:\n{listing}"
        );
        match code {
            None => assert_eq!(out.status.code(), None, "{sig}: {}", text(&out)),
            Some(c) => {
                assert_eq!(out.status.code(), Some(c), "{sig}: {}", text(&out));
                let err = String::from_utf8_lossy(&out.stderr);
                assert!(
                    err.contains(&format!("stopped by SIG{sig} at t* = "))
                        && !err.contains("panick"),
                    "{sig}: {}",
                    text(&out)
                );
                // The checkpoint is of the step the signal found, not only of a sample.
                assert!(
                    err.contains(&format!("{at:.6}")),
                    "{sig}: checkpoint at {at}: {}",
                    text(&out)
                );
            }
        }
        let again = spawn(&env.dir, &["case", "tiny/a"], &cache)
            .wait_with_output()
            .unwrap();
        assert!(again.status.success(), "{sig}: {}", text(&again));
        assert!(
            String::from_utf8_lossy(&again.stderr).contains("resuming from its checkpoint"),
            "{sig}: {}",
            text(&again)
        );
        assert!(entry.join("complete.json").exists());
        let row = last_row(&env.dir, &cache);
        assert_eq!(row.len(), reference.len());
        // Columns: t, then the observables (D, angles, drifts, energy, ...).
        for (k, (a, b)) in row.iter().zip(&reference).enumerate() {
            let tol = 1e-3 * (1.0 + b.abs());
            assert!(
                (a - b).abs() <= tol,
                "{sig}: column {k}: resumed {a} vs uninterrupted {b}"
            );
        }
        // The time series has one row per sample, none twice.
        let ts = std::fs::read_to_string(entry.join("run/timeseries.csv")).unwrap();
        let whole_ts =
            std::fs::read_to_string(run_dir(&env.dir, "whole").unwrap().join("timeseries.csv"))
                .unwrap();
        assert_eq!(ts.lines().count(), whole_ts.lines().count(), "{sig}:\n{ts}");
    }
}

/// `--force` on a case stopped in its middle runs it from t = 0: the checkpoint is not
/// resumed (no note, `resumed_at` null in the summary), and the forced run ends where an
/// uninterrupted one does, with one time-series row per sample.
#[test]
fn force_runs_a_partial_case_from_the_start() {
    let env = Env::with_text("force-partial", &tiny_with(false, END));
    let cache = "cache";
    let mut child = spawn(&env.dir, &["case", "tiny/a"], cache);
    let at = wait_for_checkpoint(&mut child, &env.dir, cache, 0.3 * END);
    signal(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(143), "{}", text(&out));
    let forced = spawn(&env.dir, &["case", "tiny/a", "--force"], cache)
        .wait_with_output()
        .unwrap();
    assert!(forced.status.success(), "{}", text(&forced));
    assert!(
        !String::from_utf8_lossy(&forced.stderr).contains("resuming"),
        "checkpoint at t* = {at} resumed under --force: {}",
        text(&forced)
    );
    let run = run_dir(&env.dir, cache).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary["resumed_at"].is_null(), "{}", summary["resumed_at"]);
    assert!(run.parent().unwrap().join("complete.json").exists());
    let whole = spawn(&env.dir, &["case", "tiny/a"], "whole")
        .wait_with_output()
        .unwrap();
    assert!(whole.status.success(), "{}", text(&whole));
    let ts = |c: &str| {
        std::fs::read_to_string(run_dir(&env.dir, c).unwrap().join("timeseries.csv")).unwrap()
    };
    assert_eq!(ts(cache), ts("whole"));
}

/// Two `rbcflow run` on one cache at once: each case is computed by one of them (its
/// progress lines appear once over both), neither fails, both write the same checks.
#[test]
fn concurrent_runs_compute_each_case_once() {
    let env = Env::with_text("concurrent", &tiny_with(false, 0.4));
    let a = spawn(&env.dir, &["run", "--figures", "fig-a"], "cache");
    let b = spawn(&env.dir, &["run", "--figures", "fig-b"], "cache");
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", text(&a));
    assert!(b.status.success(), "{}", text(&b));
    let both = format!(
        "{}{}",
        String::from_utf8_lossy(&a.stderr),
        String::from_utf8_lossy(&b.stderr)
    );
    for case in ["tiny/a", "tiny/b"] {
        let n = both
            .lines()
            .filter(|l| l.contains(&format!("{case}: t* = 0.4000")))
            .count();
        assert_eq!(n, 1, "{case} computed {n} times:\n{both}");
    }
    assert!(!both.contains("corrupt"), "{both}");
    assert_eq!(env.entries().len(), 2);
    let checks = |d: &str| std::fs::read_to_string(env.dir.join(d).join("checks.json")).unwrap();
    assert_eq!(checks("fig-a"), checks("fig-b"));
    // The entries are complete and valid for a third run, which computes nothing.
    let c = env.run(&["run", "--figures", "fig-c"]);
    assert!(c.status.success(), "{}", text(&c));
    assert!(
        !String::from_utf8_lossy(&c.stderr).contains("computing"),
        "{}",
        text(&c)
    );
}

/// A truncated checkpoint and a garbage manifest are reported, never used, and the case is
/// computed again; the other entry is untouched.
#[test]
fn truncated_checkpoint_and_garbage_manifest_are_not_used() {
    let env = Env::new("corrupt", false);
    let r = env.run(&["run"]);
    assert!(r.status.success(), "{}", text(&r));
    let checks = std::fs::read(env.dir.join("figures/ci/checks.json")).unwrap();
    let entries = env.entries();
    let other = std::fs::read(entries[1].join("run/timeseries.csv")).unwrap();
    // Entry 0: killed before its manifest with a half-written checkpoint (as a disk
    // full would leave it, were it not written through a rename).
    std::fs::remove_file(entries[0].join("complete.json")).unwrap();
    let cp = entries[0].join("run/checkpoint.json");
    let text_ = std::fs::read(&cp).unwrap();
    std::fs::write(&cp, &text_[..text_.len() / 2]).unwrap();
    let r = env.run(&["run"]);
    assert!(r.status.success(), "{}", text(&r));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("not usable (unreadable") && err.contains("running from the start"),
        "{}",
        text(&r)
    );
    assert_eq!(
        std::fs::read(env.dir.join("figures/ci/checks.json")).unwrap(),
        checks
    );
    // Entry 1: garbage in its manifest.
    std::fs::write(entries[1].join("complete.json"), b"{\"key\": 3").unwrap();
    let r = env.run(&["run"]);
    assert!(r.status.success(), "{}", text(&r));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("unreadable manifest") && err.contains("computing 1 case(s)"),
        "{}",
        text(&r)
    );
    assert_eq!(
        std::fs::read(entries[1].join("run/timeseries.csv")).unwrap(),
        other
    );
    assert_eq!(
        std::fs::read(env.dir.join("figures/ci/checks.json")).unwrap(),
        checks
    );
}

/// Unmounts the tmpfs of [`a_full_disk_loses_nothing_computed`] however the test ends.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A cache on a full file system (a tmpfs of 84 KiB, mounted for the test: needs root, as
/// the project's machines and CI run): the case that does not fit fails with exit 2 and a
/// message naming the file; the complete entry beside it is untouched and still used; with
/// space again, the case is computed.
#[test]
fn a_full_disk_loses_nothing_computed() {
    let env = Env::new("diskfull", false);
    let pre = env.run(&["case", "tiny/b"]);
    assert!(pre.status.success(), "{}", text(&pre));
    let full = env.dir.join("full");
    std::fs::create_dir_all(&full).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=84k", "tmpfs"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(
        m.status.success(),
        "this test mounts a tmpfs (root needed): {}",
        text(&m)
    );
    let _mount = Mount(full.clone());
    let copied = Command::new("cp")
        .args(["-r", "cache/cases", "full/"])
        .current_dir(&env.dir)
        .status()
        .unwrap();
    assert!(copied.success());
    let b = env.entries()[0].clone();
    let b_full = full.join("cases").join(b.file_name().unwrap());
    let snapshot = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir.join("run"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .collect();
        v.push((
            "complete.json".into(),
            std::fs::read(dir.join("complete.json")).unwrap(),
        ));
        v.sort();
        v
    };
    let before = snapshot(&b_full);
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_rbcflow"))
            .args(args)
            .args(["--pipeline", "pipeline.toml", "--cache", "full"])
            .current_dir(&env.dir)
            .output()
            .unwrap()
    };
    let r = run(&["run", "--figures", "figs"]);
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("No space left on device")
            && err.contains("full/cases/")
            && !err.contains("panick"),
        "{}",
        text(&r)
    );
    assert_eq!(snapshot(&b_full), before, "the complete entry changed");
    let l = run(&["list"]);
    let listed = String::from_utf8_lossy(&l.stdout);
    assert!(
        listed
            .lines()
            .any(|x| x.trim_start().starts_with("b ") && x.ends_with("cached")),
        "{listed}"
    );
    assert!(
        listed
            .lines()
            .any(|x| x.trim_start().starts_with("a ") && x.contains("partial")),
        "{listed}"
    );
    // Space again: the missing case is computed, the other still used as it was.
    let grow = Command::new("mount")
        .args(["-o", "remount,size=2m"])
        .arg(&full)
        .status()
        .unwrap();
    assert!(grow.success());
    let r = run(&["run", "--figures", "figs"]);
    assert!(r.status.success(), "{}", text(&r));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("computing 1 case(s)"),
        "{}",
        text(&r)
    );
    assert_eq!(snapshot(&b_full), before);
}

/// The same scene gives the same result on 1 and 2 threads: a vesicle-capsule (dense
/// Stokes assembly, tension GMRES, sliding, the linearly implicit Jacobian) at level 1 in
/// shear, every column of `timeseries.csv` (11 significant digits) within 1e-9 relative
/// (of the column's largest magnitude). Measured: identical files (the parallel loops
/// write disjoint rows; no reduction depends on the thread count).
#[test]
fn one_and_two_threads_give_the_same_run() {
    let dir = common::pipeline::tmp("threads");
    let scene = r#"
[shape]
kind = "biconcave"
axis = "y"
level = 1
[model]
kind = "vesicle-capsule"
[flow]
kind = "shear"
rate = 0.5
viscosity_ratio = 0.4
[time]
end = 0.4
scheme = "linearly-implicit"
[output]
every = 0.05
"#;
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let run = |threads: &str| -> String {
        let out = format!("out-{threads}");
        let o = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
            .args(["scene", "scene.toml", "--out", &out])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        std::fs::read_to_string(dir.join(&out).join("timeseries.csv")).unwrap()
    };
    let (a, b) = (run("1"), run("2"));
    let table = |s: &str| -> Vec<Vec<f64>> {
        s.lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let (ta, tb) = (table(&a), table(&b));
    assert!(ta.len() >= 9, "{} rows", ta.len());
    assert_eq!(ta.len(), tb.len(), "different sample counts");
    let cols = ta[0].len();
    for c in 0..cols {
        let scale = ta
            .iter()
            .map(|r| r[c].abs())
            .fold(0.0, f64::max)
            .max(1e-300);
        let diff = ta
            .iter()
            .zip(&tb)
            .map(|(x, y)| (x[c] - y[c]).abs())
            .fold(0.0, f64::max);
        assert!(
            diff <= 1e-9 * scale,
            "column {c}: {diff:e} against {scale:e}"
        );
    }
    if a != b {
        println!("1 and 2 threads: files differ within 1e-9");
    }
}

/// Runs `rbcflow ARGS` on `cache` to its end and asserts that it succeeded.
fn succeeded(dir: &Path, args: &[&str], cache: &str) -> std::process::Output {
    let out = spawn(dir, args, cache).wait_with_output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", text(&out));
    out
}

/// The files of the entries of the store `dir/store` (relative paths, sorted).
fn store_files(dir: &Path, store: &str) -> Vec<String> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().display().to_string());
            }
        }
    }
    let mut v = Vec::new();
    walk(&dir.join(store), &dir.join(store), &mut v);
    v.sort();
    v
}

/// A machine that is replaced takes its cache with it; an archived store brings the
/// results back: `archive` copies complete entries without their checkpoints and display
/// copies, `check --store` on an empty cache gives the same checks without computing
/// anything, a partial entry archived mid-run resumes on the new cache from its
/// checkpoint to an uninterrupted run's end, a complete stored entry replaces a partial
/// one of the cache, and a store entry that does not verify is not used.
#[test]
fn an_archived_store_brings_the_results_to_a_new_cache() {
    let env = Env::with_text("store", &tiny_with(false, END));
    succeeded(&env.dir, &["run", "--figures", "fig-a"], "old");
    let archived = succeeded(&env.dir, &["archive", "--to", "store"], "old");
    assert!(
        String::from_utf8_lossy(&archived.stdout).contains("2 complete and 0 partial"),
        "{}",
        text(&archived)
    );
    let files = store_files(&env.dir, "store");
    assert_eq!(
        files
            .iter()
            .filter(|f| f.ends_with("complete.json"))
            .count(),
        2
    );
    assert!(
        files
            .iter()
            .all(|f| !f.ends_with("checkpoint.json") && !f.ends_with(".vtu")),
        "{files:?}"
    );
    // Archiving again copies nothing.
    let again = spawn(&env.dir, &["archive", "--to", "store"], "old")
        .wait_with_output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&again.stdout)
            .contains("0 complete and 0 partial entries (0.0 MB) copied, 2 already there"),
        "{}",
        text(&again)
    );
    // A case recomputed (`case --force`) replaces its stored entry: the store then holds
    // the new run's manifest (its wall time differs), the other entry is left.
    let manifest = |root: &str| {
        let dir = env.dir.join(root).join("cases");
        let entry = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                std::fs::read_to_string(p.join("case.json"))
                    .is_ok_and(|t| t.contains("\"name\": \"a\""))
            })
            .unwrap();
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(entry.join("complete.json")).unwrap())
                .unwrap();
        m
    };
    let before = manifest("store");
    succeeded(&env.dir, &["case", "tiny/a", "--force"], "old");
    let recomputed = succeeded(&env.dir, &["archive", "--to", "store"], "old");
    assert!(
        String::from_utf8_lossy(&recomputed.stdout).contains("1 complete and 0 partial")
            && String::from_utf8_lossy(&recomputed.stdout).contains("1 already there"),
        "{}",
        text(&recomputed)
    );
    let after = manifest("store");
    assert_ne!(before["wall_s"], after["wall_s"]);
    assert_eq!(after["wall_s"], manifest("old")["wall_s"]);
    let check = succeeded(
        &env.dir,
        &["run", "--store", "store", "--figures", "fig-b"],
        "new",
    );
    let err = String::from_utf8_lossy(&check.stderr);
    assert!(err.contains("2 complete and 0 partial"), "{}", text(&check));
    assert!(
        !err.contains("computing"),
        "a case was recomputed: {}",
        text(&check)
    );
    let checks = |d: &str| std::fs::read_to_string(env.dir.join(d).join("checks.json")).unwrap();
    assert_eq!(checks("fig-a"), checks("fig-b"));

    // A case archived in its middle resumes from the store's checkpoint elsewhere.
    let whole = last_row_of(&env.dir, "old", "tiny/a");
    let mut child = spawn(&env.dir, &["case", "tiny/a"], "mid");
    wait_for_checkpoint(&mut child, &env.dir, "mid", 0.3 * END);
    signal(&child, "KILL");
    child.wait().unwrap();
    let part = spawn(
        &env.dir,
        &["archive", "--to", "store-mid", "--study", "tiny"],
        "mid",
    )
    .wait_with_output()
    .unwrap();
    assert!(
        String::from_utf8_lossy(&part.stdout).contains("0 complete and 1 partial"),
        "{}",
        text(&part)
    );
    let resumed = succeeded(
        &env.dir,
        &["case", "tiny/a", "--store", "store-mid"],
        "fresh",
    );
    assert!(
        String::from_utf8_lossy(&resumed.stderr).contains("resuming from its checkpoint"),
        "{}",
        text(&resumed)
    );
    let row = last_row(&env.dir, "fresh");
    for (k, (a, b)) in row.iter().zip(&whole).enumerate() {
        assert!(
            (a - b).abs() <= 1e-3 * (1.0 + b.abs()),
            "column {k}: resumed from the store {a} vs uninterrupted {b}"
        );
    }

    // A complete stored entry replaces a partial one of the cache (the killed tiny/a).
    let over = succeeded(
        &env.dir,
        &["check", "--store", "store", "--figures", "fig-d"],
        "mid",
    );
    assert!(
        String::from_utf8_lossy(&over.stderr).contains("2 complete and 0 partial"),
        "{}",
        text(&over)
    );
    assert_eq!(checks("fig-a"), checks("fig-d"));

    // A store entry whose file does not match its manifest is not used: recomputed.
    let ts = files
        .iter()
        .find(|f| f.ends_with("timeseries.csv"))
        .unwrap();
    let p = env.dir.join("store").join(ts);
    let mut t = std::fs::read_to_string(&p).unwrap();
    t.push_str("garbage\n");
    std::fs::write(&p, t).unwrap();
    let r = succeeded(
        &env.dir,
        &["run", "--store", "store", "--figures", "fig-c"],
        "third",
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("store entry not used")
            && err.contains("1 complete and 0 partial")
            && err.contains("computing 1 case(s)"),
        "{}",
        text(&r)
    );
    assert_eq!(checks("fig-a"), checks("fig-c"));
}

/// The last row of the time series of `case`'s entry in `cache` (several entries).
fn last_row_of(dir: &Path, cache: &str, case: &str) -> Vec<f64> {
    for e in std::fs::read_dir(dir.join(cache).join("cases")).unwrap() {
        let p = e.unwrap().path();
        let record = std::fs::read_to_string(p.join("case.json")).unwrap_or_default();
        let v: serde_json::Value = serde_json::from_str(&record).unwrap_or_default();
        if v["study"]
            .as_str()
            .zip(v["name"].as_str())
            .map(|(s, n)| format!("{s}/{n}"))
            == Some(case.into())
        {
            return last_csv_row(&p.join("run/timeseries.csv"));
        }
    }
    panic!("{case} not in {cache}");
}
