//! The pipeline subcommands of the `rbcflow` binary: `run`, `list`, `figures`, `check`,
//! `case` (README "The pipeline"). Exit codes: 0 when every check expected to hold holds,
//! 1 when one does not, 2 for bad input or a failure to compute or write.

use std::path::PathBuf;

use rbcflow::pipeline::figures::FigureOutcome;
use rbcflow::pipeline::store::{Store, Tally, Transfer};
use rbcflow::pipeline::{self, cache::Cache, config::Pipeline, Options, Outcome};

/// The error that makes the exit code 1: a check expected to hold does not.
#[derive(Debug)]
pub struct ChecksFailed(pub usize);

impl std::fmt::Display for ChecksFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} check(s) expected to hold do not (see the report)",
            self.0
        )
    }
}

impl std::error::Error for ChecksFailed {}

/// Options common to the pipeline commands.
#[derive(clap::Args, Debug)]
pub struct Common {
    /// Profile (ci, quick, paper, or one defined in pipeline.toml; default: its
    /// [pipeline] default_profile).
    #[arg(long)]
    profile: Option<String>,
    /// Only this study (repeat for several); default: every study of the profile.
    #[arg(long = "study")]
    studies: Vec<String>,
    /// Cache directory (default $RBCFLOW_CACHE, else .rbcflow-cache).
    #[arg(long)]
    cache: Option<PathBuf>,
    /// The pipeline file.
    #[arg(long, default_value = "pipeline.toml")]
    pipeline: PathBuf,
    /// A store of archived results (`rbcflow archive`; the repository's is `results`):
    /// the profile's entries the cache lacks are copied from it into the cache first.
    #[arg(long)]
    store: Option<PathBuf>,
}

/// `rbcflow archive`.
#[derive(clap::Args, Debug)]
pub struct ArchiveArgs {
    #[command(flatten)]
    common: Common,
    /// The store to copy the cache's entries into (created if missing).
    #[arg(long)]
    to: PathBuf,
}

/// `rbcflow run` and `rbcflow figures`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Cases computed at once (the cores are shared between them).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Recompute the cases from t = 0 even when cached or partial (no checkpoint resumed).
    #[arg(long)]
    force: bool,
    /// Figures and report folder (default figures/<profile>).
    #[arg(long)]
    figures: Option<PathBuf>,
}

/// `rbcflow case`.
#[derive(clap::Args, Debug)]
pub struct CaseArgs {
    /// The case, as study/case (see `rbcflow list`).
    id: String,
    #[command(flatten)]
    common: Common,
    /// Recompute from t = 0 even when cached or partial (no checkpoint resumed).
    #[arg(long)]
    force: bool,
    /// Threads of the case (default $SLURM_CPUS_PER_TASK, else every core).
    #[arg(long)]
    threads: Option<usize>,
}

/// `rbcflow submit`.
#[derive(clap::Args, Debug)]
pub struct SubmitArgs {
    #[command(flatten)]
    common: Common,
    /// Slurm partition (default: the cluster's).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm account (default: the user's).
    #[arg(long)]
    account: Option<String>,
    /// Cores of each case's task (its threads).
    #[arg(long, default_value_t = 2)]
    cpus_per_task: usize,
    /// Figures and report folder of the final job (default figures/<profile>).
    #[arg(long)]
    figures: Option<PathBuf>,
    /// Where the batch scripts and the job logs go (default <cache>/slurm/<profile>).
    #[arg(long)]
    scripts: Option<PathBuf>,
    /// Print the scripts and the sbatch commands; write and submit nothing.
    #[arg(long)]
    dry_run: bool,
}

type Result = std::result::Result<(), Box<dyn std::error::Error>>;

fn setup(
    c: &Common,
    jobs: usize,
    force: bool,
    figures: Option<PathBuf>,
) -> std::result::Result<(Pipeline, Options), Box<dyn std::error::Error>> {
    let p = Pipeline::load(&c.pipeline)?;
    let profile = c
        .profile
        .clone()
        .unwrap_or_else(|| p.file.pipeline.default_profile.clone());
    p.profile(&profile)?;
    if jobs == 0 {
        return Err("--jobs 0: allowed 1 or more".into());
    }
    if let Some(dir) = &c.cache {
        // The quasi-sphere references of the runs go to the same cache (read through
        // $RBCFLOW_CACHE by the scene layer); set before any thread starts.
        std::env::set_var("RBCFLOW_CACHE", dir);
    }
    let figures = figures.unwrap_or_else(|| PathBuf::from("figures").join(&profile));
    let o = Options {
        profile,
        studies: c.studies.clone(),
        jobs,
        threads: None,
        force,
        cache: Cache::locate(c.cache.clone()),
        figures,
    };
    if let Some(dir) = &c.store {
        if !dir.is_dir() {
            return Err(format!("--store {}: not a directory", dir.display()).into());
        }
        let store = Store::new(dir);
        let mut tally = Tally::default();
        for (_, cases) in pipeline::resolve(&p, &o)? {
            for case in &cases {
                tally.add(&store.import(&o.cache, case)?);
            }
        }
        eprintln!(
            "store {} -> cache {}: {}",
            dir.display(),
            o.cache.root.display(),
            tally.summary()
        );
    }
    Ok((p, o))
}

/// `rbcflow archive`: copies the profile's cache entries (complete, and partial with
/// their checkpoints) into a store ([`rbcflow::pipeline::store`]).
pub fn archive(a: ArchiveArgs) -> Result {
    let (p, o) = setup(&a.common, 1, false, None)?;
    let store = Store::new(&a.to);
    let mut tally = Tally::default();
    for (_, cases) in pipeline::resolve(&p, &o)? {
        for case in &cases {
            let t = store.export(&o.cache, case)?;
            match t {
                Transfer::Complete(b) => {
                    eprintln!("{}: complete, {:.1} kB", case.id(), b as f64 / 1e3)
                }
                Transfer::Partial(b) => {
                    eprintln!("{}: partial, {:.1} kB", case.id(), b as f64 / 1e3)
                }
                Transfer::Unchanged | Transfer::Nothing => {}
            }
            tally.add(&t);
        }
    }
    println!(
        "cache {} -> store {}: {}",
        o.cache.root.display(),
        a.to.display(),
        tally.summary()
    );
    Ok(())
}

/// Says why a figure was not drawn, or which of its series reach beyond its axes when it
/// was, and which of its earlier files were removed.
fn say_figure_outcome(f: &FigureOutcome) {
    for c in &f.clipped {
        eprintln!("figure {}: data beyond the axes, drawn clipped: {c}", f.id);
    }
    if !f.missing.is_empty() {
        eprintln!(
            "figure {}: not drawn, cases missing from the cache: {}",
            f.id,
            f.missing.join(", ")
        );
    } else if let Some(e) = &f.error {
        eprintln!("figure {}: not drawn: {e}", f.id);
    }
    for r in &f.removed {
        eprintln!("figure {}: removed the earlier {}", f.id, r.display());
    }
}

fn summarise(o: &Options, out: &Outcome, report: bool) -> Result {
    for f in &out.figures {
        say_figure_outcome(f);
    }
    for r in &out.rows {
        if r.verdict == "skipped" {
            continue;
        }
        let flag = if r.fails() {
            "FAIL"
        } else if r.newly_holds() {
            "NOW HOLDS"
        } else {
            "ok"
        };
        let measured: Vec<String> = r
            .measured
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        println!(
            "{flag:>9}  {}/{}  expected {}, verdict {}  [{}]",
            r.study,
            r.id,
            r.expectation.word(),
            r.verdict,
            measured.join(", ")
        );
    }
    let drawn = out.figures.iter().filter(|f| !f.files.is_empty()).count();
    println!(
        "{} figure(s) drawn in {}{}",
        drawn,
        o.figures.display(),
        if report {
            "; report in REPORT.md and checks.json there"
        } else {
            ""
        }
    );
    let failed = out.rows.iter().filter(|r| r.fails()).count();
    if failed > 0 {
        return Err(Box::new(ChecksFailed(failed)));
    }
    Ok(())
}

pub fn run(a: RunArgs) -> Result {
    let (p, o) = setup(&a.common, a.jobs, a.force, a.figures)?;
    let out = pipeline::run(&p, &o)?;
    summarise(&o, &out, true)
}

pub fn figures(a: RunArgs) -> Result {
    if a.force || a.jobs != 1 {
        return Err(
            "rbcflow figures renders from the cache only: --force and --jobs do not apply".into(),
        );
    }
    let (p, o) = setup(&a.common, 1, false, a.figures)?;
    let out = pipeline::figures(&p, &o)?;
    for f in &out.figures {
        if !f.files.is_empty() {
            println!(
                "figure {}: {}",
                f.id,
                f.files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        say_figure_outcome(f);
    }
    Ok(())
}

pub fn check(a: RunArgs) -> Result {
    if a.force || a.jobs != 1 {
        return Err(
            "rbcflow check evaluates from the cache only: --force and --jobs do not apply".into(),
        );
    }
    let (p, o) = setup(&a.common, 1, false, a.figures)?;
    let out = pipeline::check(&p, &o)?;
    summarise(&o, &out, false)
}

pub fn list(c: Common) -> Result {
    let (p, o) = setup(&c, 1, false, None)?;
    print!("{}", pipeline::list(&p, &o)?);
    Ok(())
}

pub fn case(a: CaseArgs) -> Result {
    let (p, mut o) = setup(&a.common, 1, a.force, None)?;
    let threads = match a.threads {
        Some(n) => Some((n, "--threads".to_string())),
        None => match std::env::var("SLURM_CPUS_PER_TASK") {
            Ok(v) => Some((
                v.trim().parse::<usize>().map_err(|_| {
                    format!("SLURM_CPUS_PER_TASK = {v:?}: allowed a whole number 1 or more")
                })?,
                format!("SLURM_CPUS_PER_TASK = {v:?}"),
            )),
            Err(_) => None,
        },
    };
    if let Some((n, from)) = &threads {
        if *n == 0 {
            return Err(format!("{from}: 0 threads; allowed 1 or more").into());
        }
    }
    o.threads = threads.map(|(n, _)| n);
    let m = pipeline::run_case(&p, &o, &a.id)?;
    println!("{}", serde_json::to_string(&m)?);
    Ok(())
}

pub fn submit(a: SubmitArgs) -> Result {
    use rbcflow::pipeline::slurm;
    let (p, o) = setup(&a.common, 1, false, a.figures)?;
    let workdir = std::env::current_dir()?;
    let abs = |p: &std::path::Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            workdir.join(p)
        }
    };
    let scripts = a
        .scripts
        .as_deref()
        .map(abs)
        .unwrap_or_else(|| abs(&o.cache.root).join("slurm").join(&o.profile));
    let s = slurm::SubmitOptions {
        partition: a.partition,
        account: a.account,
        cpus_per_task: a.cpus_per_task,
        exe: std::env::current_exe()?,
        pipeline: abs(&a.common.pipeline),
        workdir: workdir.clone(),
        scripts,
    };
    let plan = slurm::plan(&p, &o, &s)?;
    for (id, est) in &plan.cases {
        if est.is_none() {
            eprintln!(
                "warning: {id}: no [cost] figure for its level and model in {}: its time limit is {}",
                p.path.display(),
                rbcflow::pipeline::fmt_duration(slurm::UNKNOWN_COST_LIMIT_S as f64)
            );
        }
    }
    let limit = rbcflow::pipeline::fmt_duration(plan.time_limit_s as f64);
    if a.dry_run {
        for sc in plan.array.iter().chain([&plan.finish]) {
            println!("# ---- {}\n{}", sc.path.display(), sc.text);
        }
        println!("# ---- submitted with:");
        for c in slurm::commands(&plan) {
            println!("{c}");
        }
        eprintln!(
            "dry run: {} missing case(s), time limit {limit} each; nothing written or submitted",
            plan.cases.len()
        );
        return Ok(());
    }
    slurm::write(&plan)?;
    let (array, finish) = slurm::submit(&plan, "sbatch")?;
    match array {
        Some(id) => println!(
            "submitted job array {id} ({} case(s), time limit {limit} each) and the final job {finish} (after it); scripts and logs in {}",
            plan.cases.len(),
            s.scripts.display()
        ),
        None => println!(
            "no case missing: submitted the final job {finish} only; scripts and logs in {}",
            s.scripts.display()
        ),
    }
    Ok(())
}
