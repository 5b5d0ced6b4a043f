//! `rbcflow submit`: the missing cases of a profile as a Slurm job array, and a final job
//! that renders the figures and evaluates the checks once the array has ended.
//!
//! ```text
//! <scripts>/cases.sbatch    one array task per missing case: `rbcflow case ID --cache DIR`
//!                           with `--threads $SLURM_CPUS_PER_TASK`; time limit from [cost]
//! <scripts>/finish.sbatch   `rbcflow figures`, then `rbcflow check` (its exit code: 1 when
//!                           a check expected to hold does not); submitted with
//!                           `--dependency=afterany:<array>` so it runs whatever the tasks did
//! <scripts>/logs/           the jobs' output (case-<array>_<task>.log, finish-<job>.log)
//! ```
//!
//! The cache must be on a file system that every node sees (and that supports `flock`, the
//! entry locks). A task killed at its time limit gets SIGTERM first, writes its checkpoint
//! and stops; `rbcflow submit` again submits what is still missing, which resumes. Nothing
//! here schedules: Slurm does.

use std::path::{Path, PathBuf};

use super::cache::Status;
use super::config::Pipeline;
use super::{estimate_seconds, resolve, Options, PipelineError};

/// What `rbcflow submit` needs beyond [`Options`].
#[derive(Clone, Debug)]
pub struct SubmitOptions {
    pub partition: Option<String>,
    pub account: Option<String>,
    pub cpus_per_task: usize,
    /// The `rbcflow` binary the jobs run (absolute).
    pub exe: PathBuf,
    /// The pipeline file (absolute).
    pub pipeline: PathBuf,
    /// The jobs' working directory (absolute).
    pub workdir: PathBuf,
    /// Where the scripts and the logs go (absolute).
    pub scripts: PathBuf,
}

/// One batch script.
#[derive(Clone, Debug)]
pub struct Script {
    pub path: PathBuf,
    pub text: String,
}

/// The scripts of a submission.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The missing cases (`study/case`) with their estimated seconds (`None`: no [cost]
    /// figure for their level and model).
    pub cases: Vec<(String, Option<f64>)>,
    /// The array's time limit, seconds.
    pub time_limit_s: u64,
    /// The array (`None` when nothing is missing).
    pub array: Option<Script>,
    pub finish: Script,
}

/// The time limit of a case job when [cost] has no figure for it.
pub const UNKNOWN_COST_LIMIT_S: u64 = 24 * 3600;
/// The time limit of the final job (figures and checks).
pub const FINISH_LIMIT_S: u64 = 30 * 60;

/// Time limit for an estimate of `est` seconds (the [cost] figures are for 2 threads):
/// twice the estimate scaled to `cpus` threads (no faster than on 2), plus 10 minutes for
/// the start (the quasi-sphere reference, the mesh), rounded up to a minute.
pub fn time_limit(est: Option<f64>, cpus: usize) -> u64 {
    let Some(est) = est.filter(|e| e.is_finite() && *e >= 0.0) else {
        return UNKNOWN_COST_LIMIT_S;
    };
    let scaled = est * 2.0 / (cpus.clamp(1, 2) as f64);
    let s = 2.0 * scaled + 600.0;
    ((s / 60.0).ceil() as u64) * 60
}

/// Slurm's `[D-]HH:MM:SS`.
pub fn slurm_time(s: u64) -> String {
    let (d, h, m, sec) = (s / 86400, (s % 86400) / 3600, (s % 3600) / 60, s % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{sec:02}")
    } else {
        format!("{h:02}:{m:02}:{sec:02}")
    }
}

/// A word for the shell, single-quoted when needed.
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn path_word(p: &Path) -> String {
    shell_quote(&p.display().to_string())
}

/// Checks a value given to `#SBATCH` (no shell there: a partition or account name).
fn slurm_name(flag: &str, v: &str) -> Result<(), PipelineError> {
    if v.is_empty()
        || !v
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.,-".contains(c))
    {
        return Err(PipelineError::Usage(format!(
            "{flag} {v:?}: allowed a Slurm name (letters, digits, '_', '.', '-', ',' for a list)"
        )));
    }
    Ok(())
}

/// The common arguments of the pipeline commands in the jobs.
fn common_args(o: &Options, s: &SubmitOptions) -> String {
    let mut a = format!(
        "--profile {} --pipeline {} --cache {}",
        shell_quote(&o.profile),
        path_word(&s.pipeline),
        path_word(&absolute(&s.workdir, &o.cache.root)),
    );
    for st in &o.studies {
        a += &format!(" --study {}", shell_quote(st));
    }
    a
}

fn absolute(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

fn header(name: &str, s: &SubmitOptions, cpus: usize, limit: u64, log: &str) -> String {
    let mut h = String::from("#!/bin/bash\n");
    h += "# Written by `rbcflow submit`; submitted by it (see README \"The pipeline on a Slurm cluster\").\n";
    h += &format!("#SBATCH --job-name={name}\n");
    h += "#SBATCH --ntasks=1\n";
    h += &format!("#SBATCH --cpus-per-task={cpus}\n");
    h += &format!("#SBATCH --time={}\n", slurm_time(limit));
    if let Some(p) = &s.partition {
        h += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(a) = &s.account {
        h += &format!("#SBATCH --account={a}\n");
    }
    h += &format!("#SBATCH --chdir={}\n", s.workdir.display());
    h += &format!(
        "#SBATCH --output={}\n",
        s.scripts.join("logs").join(log).display()
    );
    h
}

/// The scripts for the missing cases of the selected studies at `o.profile`.
pub fn plan(p: &Pipeline, o: &Options, s: &SubmitOptions) -> Result<Plan, PipelineError> {
    if s.cpus_per_task == 0 || s.cpus_per_task > 4096 {
        return Err(PipelineError::Usage(format!(
            "--cpus-per-task {}: allowed 1 to 4096",
            s.cpus_per_task
        )));
    }
    for (flag, v) in [("--partition", &s.partition), ("--account", &s.account)] {
        if let Some(v) = v {
            slurm_name(flag, v)?;
        }
    }
    for path in [&s.exe, &s.pipeline, &s.workdir, &s.scripts] {
        if path.to_str().is_none_or(|t| t.contains('\n')) {
            return Err(PipelineError::Usage(format!(
                "{}: a path in a batch script must be UTF-8 without a newline",
                path.display()
            )));
        }
    }
    let mut cases: Vec<(String, Option<f64>)> = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    for (_, cs) in resolve(p, o)? {
        for c in cs {
            if keys.contains(&c.key) || matches!(o.cache.status(&c), Status::Complete(_)) {
                continue;
            }
            keys.push(c.key.clone());
            cases.push((c.id(), estimate_seconds(p, &c)));
        }
    }
    let time_limit_s = cases
        .iter()
        .map(|(_, e)| time_limit(*e, s.cpus_per_task))
        .max()
        .unwrap_or(0);
    let common = common_args(o, s);
    let exe = path_word(&s.exe);
    let tag = format!("rbcflow-{}", o.profile);
    let array = (!cases.is_empty()).then(|| {
        let mut t = header(
            &format!("{tag}-cases"),
            s,
            s.cpus_per_task,
            time_limit_s,
            "case-%A_%a.log",
        );
        t += &format!("#SBATCH --array=0-{}\n", cases.len() - 1);
        t += "set -eu\n";
        t += "# One task per case missing from the cache when submitted (estimated seconds on 2\n";
        t += "# threads from [cost]); a case already complete is not recomputed.\n";
        t += "cases=(\n";
        for (id, est) in &cases {
            let e = est.map_or("unknown".to_string(), |e| format!("{e:.0}"));
            t += &format!("  {}  # {e} s\n", shell_quote(id));
        }
        t += ")\n";
        t += &format!(
            "exec {exe} case \"${{cases[$SLURM_ARRAY_TASK_ID]}}\" {common} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n"
        );
        Script {
            path: s.scripts.join("cases.sbatch"),
            text: t,
        }
    });
    let figures = absolute(&s.workdir, &o.figures);
    let mut t = header(
        &format!("{tag}-finish"),
        s,
        1,
        FINISH_LIMIT_S,
        "finish-%j.log",
    );
    t += "set -u\n";
    t += "# After the array (afterany: whatever its tasks did): the figures from the cache, then\n";
    t += "# the checks (exit 1 when one expected to hold does not, 2 on an error).\n";
    t += "status=0\n";
    t += &format!(
        "{exe} figures {common} --figures {} || status=$?\n",
        path_word(&figures)
    );
    t += &format!(
        "{exe} check {common} --figures {} || status=$?\n",
        path_word(&figures)
    );
    t += "exit $status\n";
    let finish = Script {
        path: s.scripts.join("finish.sbatch"),
        text: t,
    };
    Ok(Plan {
        cases,
        time_limit_s,
        array,
        finish,
    })
}

/// The `sbatch` command lines of a plan (`<array>`: the array's job id).
pub fn commands(plan: &Plan) -> Vec<String> {
    let mut v = Vec::new();
    let finish = path_word(&plan.finish.path);
    match &plan.array {
        Some(a) => {
            v.push(format!("sbatch --parsable {}", path_word(&a.path)));
            v.push(format!(
                "sbatch --parsable --dependency=afterany:<array> {finish}"
            ));
        }
        None => v.push(format!("sbatch --parsable {finish}")),
    }
    v
}

/// Writes the scripts (and the logs folder).
pub fn write(plan: &Plan) -> Result<(), PipelineError> {
    let io = |p: &Path, e: std::io::Error| PipelineError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    let dir = plan.finish.path.parent().unwrap_or(Path::new("."));
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| io(&logs, e))?;
    for sc in plan.array.iter().chain([&plan.finish]) {
        super::cache::write_atomic(&sc.path, sc.text.as_bytes())?;
    }
    Ok(())
}

/// Submits a written plan with `sbatch`; returns the job ids (array, finish).
pub fn submit(plan: &Plan, sbatch: &str) -> Result<(Option<String>, String), PipelineError> {
    let run = |args: &[String]| -> Result<String, PipelineError> {
        let out = std::process::Command::new(sbatch)
            .args(args)
            .output()
            .map_err(|e| PipelineError::Io {
                path: sbatch.to_string(),
                message: format!(
                    "cannot run it ({e}): submit from a Slurm login node, or print the scripts with --dry-run"
                ),
            })?;
        if !out.status.success() {
            return Err(PipelineError::Io {
                path: sbatch.to_string(),
                message: format!(
                    "{} failed: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr).trim()
                ),
            });
        }
        // `--parsable`: "id" or "id;cluster".
        let text = String::from_utf8_lossy(&out.stdout);
        let id = text.trim().split(';').next().unwrap_or("").to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            return Err(PipelineError::Io {
                path: sbatch.to_string(),
                message: format!("unexpected output {:?} (expected a job id)", text.trim()),
            });
        }
        Ok(id)
    };
    let array = match &plan.array {
        Some(a) => Some(run(&["--parsable".into(), a.path.display().to_string()])?),
        None => None,
    };
    let mut args = vec!["--parsable".to_string()];
    if let Some(id) = &array {
        args.push(format!("--dependency=afterany:{id}"));
    }
    args.push(plan.finish.path.display().to_string());
    let finish = run(&args)?;
    Ok((array, finish))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits_have_a_margin() {
        // 100 s on 2 threads: 2 x 100 + 600 = 800 s -> 14 min.
        assert_eq!(time_limit(Some(100.0), 2), 840);
        // One thread: twice as long.
        assert_eq!(time_limit(Some(100.0), 1), 1020);
        // More threads than the [cost] figures: no faster.
        assert_eq!(time_limit(Some(100.0), 8), 840);
        assert_eq!(time_limit(None, 2), UNKNOWN_COST_LIMIT_S);
        assert_eq!(time_limit(Some(f64::NAN), 2), UNKNOWN_COST_LIMIT_S);
        assert_eq!(slurm_time(840), "00:14:00");
        assert_eq!(slurm_time(90061), "1-01:01:01");
    }

    #[test]
    fn quoting() {
        assert_eq!(shell_quote("tiny/a"), "tiny/a");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("$(rm)"), "'$(rm)'");
    }
}
