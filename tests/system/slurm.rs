//! `rbcflow submit`: the generated batch scripts (run by bash here, without Slurm), the
//! sbatch calls (a stand-in sbatch on PATH), and, ignored by default, the tiny study on a
//! real Slurm against a local `rbcflow run` (`scripts/slurm-local.sh test` starts a
//! single-node Slurm and runs it; scripts/test.sh does).

use crate::common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use common::pipeline::{text, Env};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The text of the script printed after `# ---- <path ending in name>` by `--dry-run`.
fn printed_script(out: &str, name: &str) -> String {
    let start = out
        .lines()
        .position(|l| l.starts_with("# ---- ") && l.ends_with(name))
        .unwrap_or_else(|| panic!("no {name} in:\n{out}"));
    out.lines()
        .skip(start + 1)
        .take_while(|l| !l.starts_with("# ---- "))
        .collect::<Vec<_>>()
        .join("\n")
}

fn bash(script: &Path, dir: &Path, env: &[(&str, &str)]) -> std::process::Output {
    Command::new("bash")
        .arg(script)
        .envs(env.iter().copied())
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn submit_writes_an_array_and_a_final_job() {
    let env = Env::new("submit", false);
    let dry = env.run(&[
        "submit",
        "--dry-run",
        "--partition",
        "short",
        "--account",
        "proj-1",
        "--cpus-per-task",
        "3",
        "--scripts",
        "jobs",
    ]);
    assert!(dry.status.success(), "{}", text(&dry));
    let out = stdout(&dry);
    assert!(
        !env.dir.join("jobs").exists(),
        "--dry-run wrote the scripts"
    );
    let array = printed_script(&out, "cases.sbatch");
    let finish = printed_script(&out, "finish.sbatch");
    let cache = env.dir.join("cache");
    let figures = env.dir.join("figures/ci");
    for line in [
        "#SBATCH --array=0-1",
        "#SBATCH --cpus-per-task=3",
        "#SBATCH --partition=short",
        "#SBATCH --account=proj-1",
        "  tiny/a  # ",
        "  tiny/b  # ",
    ] {
        assert!(array.contains(line), "{line:?} not in:\n{array}");
    }
    // [cost] has a figure for the capsule at level 1 (a few steps: 0 s) and none for the
    // capsule-capsule: its time limit, the array's, is the 24 h fallback, and submit says so.
    assert!(array.contains("  tiny/a  # 0 s"), "{array}");
    assert!(array.contains("  tiny/b  # unknown s"), "{array}");
    assert!(array.contains("#SBATCH --time=1-00:00:00"), "{array}");
    assert!(
        String::from_utf8_lossy(&dry.stderr).contains("tiny/b: no [cost] figure"),
        "{}",
        text(&dry)
    );
    assert!(
        array.contains(&format!(
            "case \"${{cases[$SLURM_ARRAY_TASK_ID]}}\" --profile ci --pipeline {} --cache {} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"",
            env.dir.join("pipeline.toml").display(),
            cache.display()
        )),
        "{array}"
    );
    for cmd in ["figures", "check"] {
        assert!(
            finish.contains(&format!(
                " {cmd} --profile ci --pipeline {} --cache {} --figures {} || status=$?",
                env.dir.join("pipeline.toml").display(),
                cache.display(),
                figures.display()
            )),
            "{cmd}: {finish}"
        );
    }
    assert!(out.contains("sbatch --parsable --dependency=afterany:<array>"));

    // Submitted through a stand-in sbatch that records its arguments and answers ids.
    let bin = env.dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        "#!/bin/sh\necho \"$@\" >> \"$(dirname \"$0\")/calls\"\nn=$(wc -l < \"$(dirname \"$0\")/calls\")\necho \"$((4100 + n));cluster\"\n",
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&fake).status().unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let sub = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "submit",
            "--scripts",
            "jobs",
            "--pipeline",
            "pipeline.toml",
            "--cache",
            "cache",
        ])
        .env("PATH", &path)
        .current_dir(&env.dir)
        .output()
        .unwrap();
    assert!(sub.status.success(), "{}", text(&sub));
    assert!(
        stdout(&sub).contains("job array 4101 (2 case(s)") && stdout(&sub).contains("job 4102"),
        "{}",
        text(&sub)
    );
    let jobs = env.dir.join("jobs");
    let calls = std::fs::read_to_string(bin.join("calls")).unwrap();
    assert_eq!(
        calls,
        format!(
            "--parsable {}\n--parsable --dependency=afterany:4101 {}\n",
            jobs.join("cases.sbatch").display(),
            jobs.join("finish.sbatch").display()
        )
    );
    assert!(jobs.join("logs").is_dir());

    // The array script as Slurm would run task 1: computes tiny/b into the cache.
    let task = bash(
        &jobs.join("cases.sbatch"),
        &env.dir,
        &[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_CPUS_PER_TASK", "1")],
    );
    assert!(task.status.success(), "{}", text(&task));
    assert!(
        String::from_utf8_lossy(&task.stderr).contains("1 thread(s) each"),
        "{}",
        text(&task)
    );
    assert_eq!(env.entries().len(), 1);
    // Submitted again: only the missing case.
    let again = env.run(&["submit", "--dry-run", "--scripts", "jobs"]);
    let array2 = printed_script(&stdout(&again), "cases.sbatch");
    assert!(
        array2.contains("#SBATCH --array=0-0")
            && array2.contains("tiny/a")
            && !array2.contains("tiny/b"),
        "{array2}"
    );
    // The final job with tiny/a missing: figures not drawn, the checks cannot hold: exit 1,
    // checks.json written.
    let fin = bash(&jobs.join("finish.sbatch"), &env.dir, &[]);
    assert_eq!(fin.status.code(), Some(1), "{}", text(&fin));
    assert!(figures.join("checks.json").exists());
    assert!(
        String::from_utf8_lossy(&fin.stderr).contains("cases missing from the cache: a"),
        "{}",
        text(&fin)
    );
}

#[test]
fn submit_rejects_bad_options() {
    let env = Env::new("submit-bad", false);
    for (args, needle) in [
        (
            vec!["--cpus-per-task", "0"],
            "--cpus-per-task 0: allowed 1 to 4096",
        ),
        (
            vec!["--partition", "a b"],
            "--partition \"a b\": allowed a Slurm name",
        ),
        (
            vec!["--account", ""],
            "--account \"\": allowed a Slurm name",
        ),
        (vec!["--study", "nope"], "unknown study"),
        (vec!["--profile", "nope"], "unknown profile"),
    ] {
        let mut a = vec!["submit", "--dry-run"];
        a.extend(args);
        let o = env.run(&a);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(needle),
            "{needle}: {}",
            text(&o)
        );
    }
    // Without sbatch on PATH: exit 2, the way out named.
    let o = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(["submit", "--pipeline", "pipeline.toml", "--cache", "cache"])
        .env("PATH", "/nonexistent")
        .current_dir(&env.dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--dry-run"),
        "{}",
        text(&o)
    );
}

fn scontrol_field(job: &str, field: &str) -> Option<String> {
    let o = Command::new("scontrol")
        .args(["show", "job", job])
        .output()
        .ok()?;
    let t = String::from_utf8_lossy(&o.stdout);
    t.split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{field}=")).map(str::to_string))
}

/// The tiny study through a real Slurm (`scripts/slurm-local.sh test`): the same
/// checks.json as a local run.
#[test]
#[ignore = "needs a running Slurm: scripts/slurm-local.sh test"]
fn slurm_run_matches_a_local_run() {
    let up = Command::new("sinfo").arg("-h").output();
    assert!(
        up.as_ref().is_ok_and(|o| o.status.success()),
        "no Slurm (start one with scripts/slurm-local.sh start): {up:?}"
    );
    let env = Env::new("slurm-real", false);
    let local = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "run",
            "--jobs",
            "2",
            "--pipeline",
            "pipeline.toml",
            "--cache",
            "local-cache",
            "--figures",
            "local-figures",
        ])
        .current_dir(&env.dir)
        .output()
        .unwrap();
    assert!(local.status.success(), "{}", text(&local));
    // One thread per task, as the local run's two jobs on two cores.
    let sub = env.run(&[
        "submit",
        "--cpus-per-task",
        "1",
        "--figures",
        "slurm-figures",
    ]);
    assert!(sub.status.success(), "{}", text(&sub));
    let out = stdout(&sub);
    let ids: Vec<String> = out
        .split_whitespace()
        .filter(|w| w.chars().all(|c| c.is_ascii_digit()) && !w.is_empty())
        .map(str::to_string)
        .collect();
    assert!(ids.len() >= 2, "job ids in: {out}");
    let (array, finish) = (&ids[0], &ids[ids.len() - 1]);
    let start = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-j", &format!("{array},{finish}")])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "jobs still queued after 10 min: {}",
            String::from_utf8_lossy(&q.stdout)
        );
        std::thread::sleep(Duration::from_secs(2));
    }
    let logs = env.dir.join("cache/slurm/ci/logs");
    let log_text = || {
        std::fs::read_dir(&logs)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| {
                        format!(
                            "{}:\n{}",
                            e.path().display(),
                            std::fs::read_to_string(e.path()).unwrap_or_default()
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
            })
            .unwrap_or_default()
    };
    assert_eq!(
        scontrol_field(finish, "JobState").as_deref(),
        Some("COMPLETED"),
        "final job: {}",
        log_text()
    );
    assert_eq!(env.entries().len(), 2, "{}", log_text());
    let read = |dir: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(env.dir.join(dir).join("checks.json")).unwrap(),
        )
        .unwrap()
    };
    assert_eq!(
        read("slurm-figures"),
        read("local-figures"),
        "{}",
        log_text()
    );
    assert!(env.dir.join("slurm-figures/fig99.png").exists());
}
