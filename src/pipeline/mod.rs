//! The reproduction pipeline: `pipeline.toml`'s studies run in order, their cases
//! computed into a content-addressed cache, their figures rendered and the paper's
//! conclusions evaluated as checks, with a report (`REPORT.md`, `checks.json`).
//!
//! - [`config`]: the file, checked as a whole; [`units`]: the paper's physical inputs to
//!   dimensionless parameters; [`case`]: a study's cases at a profile, with their keys;
//! - [`cache`]: the case results on disk; [`measure`]: the quantities of a result;
//! - [`expr`] and [`checks`]: the conclusions as expressions and their verdicts;
//! - [`figures`]: the plots; [`report`]: `REPORT.md` and `checks.json`;
//! - [`slurm`]: `rbcflow submit`, the missing cases as a Slurm job array;
//! - [`tradeoff`]: the trade-off study, every study's observables and verdicts at a ladder
//!   of settings against their cost;
//! - this module: the commands (`run`, `list`, `figures`, `check`, `case`) and the
//!   parallel runner with its progress display.

pub mod cache;
pub mod case;
pub mod checks;
pub mod concavity_figures;
pub mod config;
pub mod expr;
pub mod figures;
pub mod fits;
pub mod matrix_figures;
pub mod measure;
pub mod perf_figure;
pub mod report;
pub mod shape_figures;
pub mod shape_quantities;
pub mod shear_quantities;
pub mod slurm;
pub mod snapshots;
pub mod store;
pub mod tradeoff;
pub mod units;

use std::collections::{BTreeMap, VecDeque};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use cache::{Cache, CacheError, Status};
use case::CaseDef;
use checks::CheckRow;
use config::{ConfigError, Pipeline};
use expr::Value;
use figures::FigureOutcome;
use measure::CaseData;

/// Errors of a pipeline command: bad input (exit 2) or a failure to compute or write.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Cache(#[from] CacheError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// Options that cannot be used (contradictory, out of range).
    #[error("{0}")]
    Usage(String),
    #[error(
        "stopped by {signal}: the cases under way wrote their checkpoints; a rerun resumes them"
    )]
    Interrupted { signal: String },
}

/// Options shared by the commands.
#[derive(Clone, Debug)]
pub struct Options {
    pub profile: String,
    /// Only these studies (all of the profile's when empty).
    pub studies: Vec<String>,
    /// Cases run at once.
    pub jobs: usize,
    /// Threads of each case (default: the available cores divided by `jobs`).
    pub threads: Option<usize>,
    /// Recompute cached cases.
    pub force: bool,
    pub cache: Cache,
    /// Where figures and the report go.
    pub figures: PathBuf,
}

/// The outcome of `run` or `check`: every check row (and the figures drawn).
#[derive(Clone, Debug)]
pub struct Outcome {
    pub rows: Vec<CheckRow>,
    pub figures: Vec<FigureOutcome>,
}

impl Outcome {
    /// Whether a check expected to hold does not (exit code 1).
    pub fn failed(&self) -> bool {
        self.rows.iter().any(|r| r.fails())
    }
}

/// A study at a profile, with what the cache holds for it.
pub struct StudyState {
    pub name: String,
    pub cases: Vec<CaseDef>,
    pub data: BTreeMap<String, Option<CaseData>>,
    pub quantities: BTreeMap<String, Option<BTreeMap<&'static str, Value>>>,
    pub manifests: BTreeMap<String, cache::Manifest>,
}

/// Every case of the selected studies at the profile.
pub fn resolve(p: &Pipeline, o: &Options) -> Result<Vec<(String, Vec<CaseDef>)>, PipelineError> {
    let mut out = Vec::new();
    for s in p.studies_for(&o.profile, &o.studies)? {
        let cases = match &p.file.tradeoff {
            Some(spec) if s == tradeoff::TRADEOFF => tradeoff::resolve(p, spec, &o.profile)?
                .into_iter()
                .flat_map(|v| v.cases)
                .collect(),
            _ => case::resolve_study(p, &o.profile, &s)?,
        };
        out.push((s, cases));
    }
    Ok(out)
}

/// The title of a study (or of the trade-off study).
fn study_title(p: &Pipeline, name: &str) -> Result<String, ConfigError> {
    match &p.file.tradeoff {
        Some(spec) if name == tradeoff::TRADEOFF => Ok(spec.title.clone()),
        _ => Ok(p.study(name)?.title.clone()),
    }
}

/// Estimated wall seconds of `case` from the cost model (`None`: no figure for its level
/// and model): seconds per step of its level and model, times the factor of its named
/// quadrature at that level when `[cost.quadrature_factor]` gives one, times the steps.
pub fn estimate_seconds(p: &Pipeline, case: &CaseDef) -> Option<f64> {
    let cost = &p.file.cost;
    let level = case.resolved.shape.level.to_string();
    let kind = format!("{:?}", case.resolved.model.kind);
    let per_step = *cost.seconds_per_step.get(&level)?.get(&model_name(&kind))?;
    let factor = cost
        .quadrature_factor
        .iter()
        .find(|(q, _)| runs_quadrature(p, case, q))
        .and_then(|(_, by_level)| by_level.get(&level).copied())
        .unwrap_or(1.0);
    let end = case.resolved.end;
    let steps = (end / case.resolved.steps.max_step)
        .max(case.resolved_rate().abs() * end / cost.strain_per_step);
    Some(per_step * factor * steps)
}

/// Whether `case`'s scene gives every key of the named quadrature `q` its value.
fn runs_quadrature(p: &Pipeline, case: &CaseDef, q: &str) -> bool {
    let numerics = case.table.get("numerics").and_then(|n| n.as_table());
    p.file.quadratures.get(q).is_some_and(|rules| {
        rules
            .iter()
            .all(|(k, v)| numerics.and_then(|n| n.get(k)) == Some(v))
    })
}

fn model_name(debug: &str) -> String {
    match debug {
        "Vesicle" => "vesicle",
        "Capsule" => "capsule",
        "VesicleCapsule" => "vesicle-capsule",
        _ => "capsule-capsule",
    }
    .into()
}

fn status_word(s: &Status) -> String {
    match s {
        Status::Complete(m) if m.status == "failed" => "cached (failed run)".into(),
        Status::Complete(_) => "cached".into(),
        Status::Partial { checkpoint: true } => "partial (resumes from its checkpoint)".into(),
        Status::Partial { checkpoint: false } => "partial (restarts)".into(),
        Status::Missing => "missing".into(),
        Status::Corrupt(why) => format!("corrupt ({why})"),
    }
}

/// `rbcflow list`: the studies, their cases with the resolved parameters, cached or
/// missing, the measured cost of the cached ones (the wall time their runs recorded) and
/// the estimated cost of the missing ones (`estimate_seconds`), per study and in all.
pub fn list(p: &Pipeline, o: &Options) -> Result<String, PipelineError> {
    let mut s = String::new();
    let mut total = 0.0;
    let mut unknown = 0;
    // In all, an entry shared by studies (reference-shapes reuses the tank-treading runs,
    // the trade-off its reference settings) counts once.
    let mut measured = Measured::default();
    let mut counted = std::collections::BTreeSet::new();
    // The cost model against the runs, by level: the finished runs' wall time beside their
    // estimates, and the estimates of the missing cases.
    let mut calibration: BTreeMap<usize, Calibration> = BTreeMap::new();
    s += &format!(
        "profile {}: {}\n",
        o.profile,
        p.profile(&o.profile)?.description
    );
    for (study, cases) in resolve(p, o)? {
        s += &format!("\n{study}: {}\n", study_title(p, &study)?);
        // A trade-off case by its id, which `rbcflow case` takes.
        let name_of = |c: &CaseDef| match &c.variant {
            Some(_) => c.id(),
            None => c.name.clone(),
        };
        let w = cases
            .iter()
            .map(|c| name_of(c).len() + 1)
            .fold(28, usize::max);
        s += &format!(
            "  {:<w$} {:<16} {:>2} {:>7} {:>8} {:>9} {:>7}  {:<10} {}\n",
            "case", "model", "N", "lambda", "Ca/rate", "C_f*", "span", "cost", "status"
        );
        let mut study_measured = Measured::default();
        let mut study_estimate = 0.0;
        for c in &cases {
            let st = o.cache.status(c);
            // A run resuming from its checkpoint at time t has (end - t)/end of its span left.
            let progress = match st {
                Status::Partial { checkpoint: true } => o.cache.checkpoint_progress(c),
                _ => None,
            };
            let est = estimate_seconds(p, c).map(|e| match progress {
                Some((t, _)) if c.resolved.end > 0.0 => {
                    e * ((c.resolved.end - t) / c.resolved.end).clamp(0.0, 1.0)
                }
                _ => e,
            });
            let missing = !matches!(st, Status::Complete(_));
            let first = counted.insert(c.key.clone());
            let level = c.resolved.shape.level;
            if missing {
                match est {
                    Some(e) => {
                        study_estimate += e;
                        if first {
                            total += e;
                            calibration.entry(level).or_default().missing_s += e;
                        }
                    }
                    None => unknown += usize::from(first),
                }
            }
            let cost = match &st {
                Status::Complete(man) => {
                    study_measured.add(man);
                    if first {
                        measured.add(man);
                        // A stopped run did not pay for its span.
                        if let (Some(e), true) = (est, man.status != "failed") {
                            let cal = calibration.entry(level).or_default();
                            cal.runs += 1;
                            cal.wall_s += man.wall_s;
                            cal.estimated_s += e;
                        }
                    }
                    fmt_duration(man.wall_s)
                }
                _ => est
                    .map(|e| format!("est {}", fmt_duration(e)))
                    .unwrap_or("unknown".into()),
            };
            let m = &c.resolved.model;
            s += &format!(
                "  {:<w$} {:<16} {:>2} {:>7.4} {:>8.4} {:>9} {:>7}  {:<10} {}\n",
                name_of(c),
                model_name(&format!("{:?}", m.kind)),
                c.resolved.shape.level,
                m.viscosity_ratio,
                c.resolved_rate(),
                if m.kind.is_double_layer() {
                    format!("{:.3e}", m.friction)
                } else {
                    "-".into()
                },
                expr::format_number(c.resolved.end),
                cost,
                match progress {
                    Some((t, wall_s)) => format!(
                        "partial (resumes from its checkpoint at t* = {} of {}, {} spent)",
                        expr::format_number(t),
                        expr::format_number(c.resolved.end),
                        fmt_duration(wall_s)
                    ),
                    None => status_word(&st),
                }
            );
        }
        s += &format!(
            "  cost: {}; estimated for the {} not computed: {}\n",
            study_measured.describe(),
            cases.len() - study_measured.cases,
            fmt_duration(study_estimate)
        );
    }
    s += &format!(
        "\nmeasured cost: {} (an entry shared by studies once, here and below)\n",
        measured.describe()
    );
    s += &format!(
        "estimated cost of the missing cases: {} on one job{} (from [cost] in {}: {})\n",
        fmt_duration(total),
        if unknown > 0 {
            format!(", plus {unknown} without a cost figure")
        } else {
            String::new()
        },
        p.path.display(),
        p.file.cost.source
    );
    for (level, cal) in &calibration {
        if cal.runs > 0 && cal.estimated_s > 0.0 {
            let ratio = cal.wall_s / cal.estimated_s;
            s += &format!(
                "  level {level}: the {} finished run(s) took {ratio:.2}x their estimates; the \
                 missing ones at that ratio: {} (estimated {})\n",
                cal.runs,
                fmt_duration(ratio * cal.missing_s),
                fmt_duration(cal.missing_s)
            );
        }
    }
    Ok(s)
}

/// The cost model of one level against the runs `rbcflow list` sees.
#[derive(Default)]
struct Calibration {
    runs: usize,
    wall_s: f64,
    estimated_s: f64,
    missing_s: f64,
}

/// What the computed cases of a study cost: the wall time and the accepted steps their
/// runs recorded in the cache (a failed run counts too: it was paid for). The wall time is
/// as measured, on whatever the machine shared with the run then.
#[derive(Default)]
struct Measured {
    cases: usize,
    wall_s: f64,
    steps: usize,
}

impl Measured {
    fn add(&mut self, m: &cache::Manifest) {
        self.cases += 1;
        self.wall_s += m.wall_s;
        self.steps += m.steps;
    }

    fn describe(&self) -> String {
        format!(
            "{} summed wall time, {} accepted steps over {} computed case(s)",
            fmt_duration(self.wall_s),
            self.steps,
            self.cases
        )
    }
}

/// `1 h 05 min`, `12 min`, `40 s`.
pub fn fmt_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    if s >= 3600.0 {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    } else if s >= 60.0 {
        format!("{} min", (s / 60.0).round() as u64)
    } else {
        format!("{} s", s.round() as u64)
    }
}

/// Loads the state of a study from the cache (a corrupt entry is reported and treated as
/// missing), with its pair quantities (`partner`) and its fits, whose quantities are
/// entries of `quantities` under the fit's name.
pub fn load_study(
    o: &Options,
    name: &str,
    cases: Vec<CaseDef>,
    fit_specs: &[config::FitSpec],
) -> StudyState {
    let mut data = BTreeMap::new();
    let mut quantities = BTreeMap::new();
    let mut manifests = BTreeMap::new();
    for c in &cases {
        let (d, q) = match o.cache.status(c) {
            Status::Complete(m) => match CaseData::load(&o.cache.run_dir(c), c) {
                Ok(d) => {
                    let q = d.quantities(c);
                    manifests.insert(c.name.clone(), m);
                    (Some(d), Some(q))
                }
                Err(e) => {
                    eprintln!("warning: {}: {e}", c.id());
                    (None, None)
                }
            },
            Status::Corrupt(why) => {
                eprintln!("warning: {}: cache entry not used: {why}", c.id());
                (None, None)
            }
            _ => (None, None),
        };
        data.insert(c.name.clone(), d);
        quantities.insert(c.name.clone(), q);
    }
    for c in &cases {
        let (Some(p), Some(Some(d))) = (&c.partner, data.get(&c.name)) else {
            continue;
        };
        if let (Some(Some(pd)), Some(Some(q))) = (data.get(p), quantities.get_mut(&c.name)) {
            shear_quantities::insert_pair(d, pd, q);
        }
    }
    let names: Vec<String> = cases.iter().map(|c| c.name.clone()).collect();
    for f in fit_specs {
        let outcome = fits::evaluate(f, &names, &quantities);
        if let Some(left) = outcome.as_ref().filter(|o| !o.left_out.is_empty()) {
            eprintln!(
                "note: {name}/{}: left out of the fit (no finite positive {} or {}): {}",
                f.name,
                f.x,
                f.y,
                left.left_out.join(", ")
            );
        }
        quantities.insert(f.name.clone(), outcome.map(|o| o.quantities));
    }
    StudyState {
        name: name.into(),
        cases,
        data,
        quantities,
        manifests,
    }
}

/// Shared progress of a run.
struct Board {
    total: usize,
    done: usize,
    /// Cases that ended with an error (interrupted, or a failure that is not a result):
    /// not done, and shown apart.
    stopped: usize,
    running: BTreeMap<String, (f64, f64, String)>,
    estimates: BTreeMap<String, f64>,
    /// For each case that has reported progress in this run: when, and at which time of
    /// its span, it first did (a resumed case starts late in its span).
    first_progress: BTreeMap<String, (Instant, f64)>,
    /// Over the cases that ended in this run: the cost model's seconds for the part of
    /// their span they covered, and the wall seconds they took.
    measured: (f64, f64),
    started: Instant,
    terminal: bool,
    jobs: usize,
}

impl Board {
    /// The cost model's seconds and the wall seconds of the work done in this run (ended
    /// cases and the covered part of the running ones).
    fn progress_measured(&self) -> (f64, f64) {
        self.running
            .keys()
            .filter_map(|id| self.covered(id))
            .fold(self.measured, |m, c| (m.0 + c.0, m.1 + c.1))
    }

    /// For a running case that has reported progress: the cost model's seconds of the part
    /// of its span covered in this run, and the wall seconds since its first report.
    fn covered(&self, id: &str) -> Option<(f64, f64)> {
        let (since, t0) = self.first_progress.get(id)?;
        let (t, end, _) = self.running.get(id)?;
        let est = self.estimates.get(id)?;
        Some((
            est * ((t - t0) / end).max(0.0),
            since.elapsed().as_secs_f64(),
        ))
    }

    /// Wall seconds per second of the cost model, as measured in this run once a minute
    /// of modelled work is covered (the model is for one job on a quiet machine).
    fn measured_ratio(&self) -> Option<f64> {
        let (model, wall) = self.progress_measured();
        (model >= 60.0 && wall > 0.0).then(|| wall / model)
    }

    /// Records the end of case `id` (its last progress at time `t` of `end`).
    fn ended(&mut self, id: &str) {
        if let Some((model, wall)) = self.covered(id) {
            self.measured.0 += model;
            self.measured.1 += wall;
        }
        self.first_progress.remove(id);
    }

    /// The cost model's estimate of what is left, scaled by [`Self::measured_ratio`].
    fn eta(&self) -> f64 {
        self.eta_model() * self.measured_ratio().unwrap_or(1.0)
    }

    /// The cost model's seconds left: the queued cases whole, the running ones for the
    /// rest of their span (`estimates` holds both), over the jobs.
    fn eta_model(&self) -> f64 {
        let queued: f64 = self
            .estimates
            .iter()
            .filter(|(id, _)| !self.running.contains_key(*id))
            .map(|(_, e)| e)
            .sum();
        let running: f64 = self
            .running
            .iter()
            .map(|(id, (t, end, _))| {
                self.estimates.get(id).copied().unwrap_or(0.0) * (1.0 - t / end).max(0.0)
            })
            .sum();
        (queued + running) / self.jobs as f64
    }

    /// `[done/total done, (stopped,) running, elapsed, ETA]`.
    fn head(&self) -> String {
        let stopped = if self.stopped > 0 {
            format!("{} stopped, ", self.stopped)
        } else {
            String::new()
        };
        let scale = match self.measured_ratio() {
            Some(r) => format!(" (cost model x {r:.1}, measured)"),
            None => String::new(),
        };
        format!(
            "[{}/{} done, {stopped}{} running, {} elapsed, ETA ~{}{scale}]",
            self.done,
            self.total,
            self.running.len(),
            fmt_duration(self.started.elapsed().as_secs_f64()),
            fmt_duration(self.eta())
        )
    }

    fn show(&self, id: &str, line: &str) {
        let head = self.head();
        let mut err = std::io::stderr().lock();
        if self.terminal {
            let width = 160;
            let mut text = format!("{head} {id}: {line}");
            text.truncate(width);
            let _ = write!(err, "\r\x1b[K{text}");
        } else {
            let _ = writeln!(err, "{head} {id}: {line}");
        }
        let _ = err.flush();
    }
}

/// Computes every case of `cases` that the cache does not hold (all of them with
/// `force`), `jobs` at a time, the cores shared between them.
pub fn compute_missing(p: &Pipeline, o: &Options, cases: &[CaseDef]) -> Result<(), PipelineError> {
    let mut todo: Vec<&CaseDef> = Vec::new();
    for c in cases {
        if todo.iter().any(|t| t.key == c.key) {
            continue; // the same scene in two studies: computed once
        }
        // A corrupt entry is reported and cleared under its lock (Cache::compute).
        if !matches!(o.cache.status(c), Status::Complete(_)) || o.force {
            todo.push(c);
        }
    }
    if todo.is_empty() {
        return Ok(());
    }
    let jobs = o.jobs.clamp(1, todo.len());
    let threads = o.threads.unwrap_or_else(|| {
        (std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            / jobs)
            .max(1)
    });
    let board = Mutex::new(Board {
        total: todo.len(),
        done: 0,
        stopped: 0,
        running: BTreeMap::new(),
        estimates: todo
            .iter()
            .map(|c| (c.id(), estimate_seconds(p, c).unwrap_or(0.0)))
            .collect(),
        first_progress: BTreeMap::new(),
        measured: (0.0, 0.0),
        started: Instant::now(),
        terminal: std::io::stderr().is_terminal(),
        jobs,
    });
    eprintln!(
        "computing {} case(s), {jobs} at a time with {threads} thread(s) each; estimated {}",
        todo.len(),
        fmt_duration(board.lock().unwrap().eta())
    );
    // The cases not started yet, then those another process was computing when their turn
    // came (taken up again at the end, waiting for their lock: each case is computed once
    // however many runs share the cache).
    let queue = Mutex::new((todo.iter().copied().collect::<VecDeque<_>>(), Vec::new()));
    let failure: Mutex<Option<PipelineError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a thread pool");
                loop {
                    if crate::interrupt::requested().is_some() {
                        return; // a signal: no further case is started
                    }
                    let (c, wait) = {
                        let mut q = queue.lock().unwrap();
                        match q.0.pop_front() {
                            Some(c) => (c, false),
                            None => match q.1.pop() {
                                Some(c) => (c, true),
                                None => return,
                            },
                        }
                    };
                    let id = c.id();
                    {
                        let mut b = board.lock().unwrap();
                        b.running
                            .insert(id.clone(), (0.0, c.resolved.end, String::new()));
                        b.show(&id, "starting");
                    }
                    let mut log = |pr: &crate::scene::Progress| {
                        let mut b = board.lock().unwrap();
                        b.first_progress
                            .entry(id.clone())
                            .or_insert((Instant::now(), pr.time));
                        b.running
                            .insert(id.clone(), (pr.time, pr.end, pr.line.to_string()));
                        b.show(&id, pr.line);
                    };
                    let result = pool.install(|| o.cache.compute(c, o.force, wait, &mut log));
                    let mut b = board.lock().unwrap();
                    b.ended(&id);
                    b.running.remove(&id);
                    if let Ok(None) = result {
                        b.show(&id, "being computed by another process; taken up later");
                        if b.terminal {
                            eprintln!();
                        }
                        queue.lock().unwrap().1.push(c);
                        continue;
                    }
                    b.estimates.remove(&id);
                    if result.is_ok() {
                        b.done += 1;
                    } else {
                        b.stopped += 1;
                    }
                    match result {
                        Ok(None) => {}
                        Ok(Some(m)) => {
                            let what = match &m.error {
                                None => format!(
                                    "finished: {} steps, {}",
                                    m.steps,
                                    fmt_duration(m.wall_s)
                                ),
                                Some(e) => format!("FAILED (cached as a result): {e}"),
                            };
                            b.show(&id, &what);
                            if b.terminal {
                                eprintln!();
                            }
                        }
                        Err(e) => {
                            b.show(&id, &format!("error: {e}"));
                            if b.terminal {
                                eprintln!();
                            }
                            // The other cases go on; the first error is returned at the end.
                            failure.lock().unwrap().get_or_insert(e.into());
                        }
                    }
                }
            });
        }
    });
    match failure.into_inner().unwrap() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The Table 1 friction of a study's point (factor 1).
fn table1_friction(p: &Pipeline, study: &str) -> f64 {
    let mut point = p.file.studies[study].point;
    point.friction_factor = None;
    point
        .derive(&p.file.constants)
        .map(|d| d.friction)
        .unwrap_or(f64::NAN)
}

/// Evaluates and (when `draw`) renders a study from the cache.
fn finish_study(
    p: &Pipeline,
    o: &Options,
    st: &StudyState,
    draw: bool,
) -> (Vec<CheckRow>, Vec<FigureOutcome>) {
    let study = &p.file.studies[&st.name];
    let rows: Vec<CheckRow> = study
        .checks
        .iter()
        .map(|c| checks::evaluate(&st.name, &o.profile, c, &st.quantities))
        .collect();
    let figs = if draw {
        // Every case of the study, not only the profile's: a figure that needs a case the
        // profile does not run is reported as missing it, never drawn partial.
        let names = case::case_names(study);
        let levels: Vec<usize> = st.cases.iter().map(|c| c.resolved.shape.level).collect();
        let (lo, hi) = (
            levels.iter().min().copied().unwrap_or(0),
            levels.iter().max().copied().unwrap_or(0),
        );
        let note = format!(
            "rbcflow, profile {}: N = {}.",
            o.profile,
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}-{hi}")
            }
        );
        let d = figures::StudyData {
            cases: &st.cases,
            data: &st.data,
            quantities: &st.quantities,
            manifests: &st.manifests,
            table1_friction: table1_friction(p, &st.name),
            note,
        };
        figures::render_study(&study.figures, &names, &d, &o.figures)
    } else {
        Vec::new()
    };
    (rows, figs)
}

/// The trade-off study from the cache: its report section, and its figures when `draw`
/// (`tradeoff.json` beside them).
fn finish_tradeoff(
    p: &Pipeline,
    o: &Options,
    spec: &tradeoff::TradeoffSpec,
    draw: bool,
) -> Result<(String, Vec<FigureOutcome>), PipelineError> {
    let variants = tradeoff::resolve(p, spec, &o.profile)?;
    let states: Vec<StudyState> = variants
        .iter()
        .map(|v| {
            let fits = &p.file.studies[&v.study].fits;
            load_study(o, &v.study, v.cases.clone(), fits)
        })
        .collect();
    let results = tradeoff::measure(p, spec, &o.profile, &variants, &states);
    let figs = if draw {
        let note = format!(
            "rbcflow, profile {}: the settings of [tradeoff].",
            o.profile
        );
        tradeoff::render(spec, &results, &o.figures, &note)
    } else {
        Vec::new()
    };
    let drawn: Vec<String> = figs
        .iter()
        .filter(|f| !f.files.is_empty())
        .map(|f| f.id.clone())
        .collect();
    let path = o.figures.join("tradeoff.json");
    let json = serde_json::to_vec_pretty(&results).expect("serialises");
    cache::write_atomic(&path, &json).map_err(|e| PipelineError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok((tradeoff::markdown(spec, &results, &drawn), figs))
}

/// What `evaluate_all` gives: the outcome, the studies' states, the trade-off's report
/// section (when it was selected) and the first error of a case that could not be computed.
type Evaluated = (
    Outcome,
    Vec<StudyState>,
    Option<String>,
    Option<PipelineError>,
);

/// Evaluates (and with `draw` renders) the selected studies; with `compute`, first
/// computes their missing cases, study by study. A case that cannot be computed (an error
/// that is not a numerical result) does not stop the others: the first such error is
/// returned beside the outcome.
fn evaluate_all(
    p: &Pipeline,
    o: &Options,
    draw: bool,
    compute: bool,
) -> Result<Evaluated, PipelineError> {
    let studies = resolve(p, o)?;
    let mut first_error = None;
    if compute {
        // Study order: every case of the first study before the next study's.
        for (_, cases) in &studies {
            if let Err(e) = compute_missing(p, o, cases) {
                eprintln!("error: {e}");
                first_error.get_or_insert(e);
            }
        }
        // Stopped by a signal: the checkpoints are written; no figure or report now.
        if let Some(signal) = crate::interrupt::requested() {
            return Err(first_error.unwrap_or(PipelineError::Interrupted {
                signal: crate::interrupt::name(signal),
            }));
        }
    }
    std::fs::create_dir_all(&o.figures).map_err(|e| PipelineError::Io {
        path: o.figures.display().to_string(),
        message: format!("cannot create the figures folder: {e}"),
    })?;
    let mut rows = Vec::new();
    let mut figs = Vec::new();
    let mut states = Vec::new();
    let mut tradeoff_section = None;
    for (name, cases) in studies {
        if let (Some(spec), true) = (&p.file.tradeoff, name == tradeoff::TRADEOFF) {
            let (md, f) = finish_tradeoff(p, o, spec, draw)?;
            tradeoff_section = Some(md);
            figs.extend(f);
            continue;
        }
        let st = load_study(o, &name, cases, &p.file.studies[&name].fits);
        let (r, f) = finish_study(p, o, &st, draw);
        rows.extend(r);
        figs.extend(f);
        states.push(st);
    }
    if draw {
        figures::remove_stale(&mut figs, &o.figures).map_err(|e| PipelineError::Io {
            path: o.figures.display().to_string(),
            message: format!("cannot remove a figure no longer drawn: {e}"),
        })?;
    }
    Ok((
        Outcome {
            rows,
            figures: figs,
        },
        states,
        tradeoff_section,
        first_error,
    ))
}

/// `rbcflow run`: computes the missing cases, renders the figures, evaluates the checks
/// and writes the report.
pub fn run(p: &Pipeline, o: &Options) -> Result<Outcome, PipelineError> {
    let (out, states, tradeoff_section, error) = evaluate_all(p, o, true, true)?;
    let mut figs = out.figures.clone();
    // Figures 1 and 8 are schematics: drawn with every run of the whole pipeline.
    if o.studies.is_empty() {
        figs.extend(other_figures(p, &o.figures));
    }
    report::write(p, o, &states, &out.rows, &figs, tradeoff_section.as_deref())?;
    match error {
        Some(e) => Err(e),
        None => Ok(Outcome {
            rows: out.rows,
            figures: figs,
        }),
    }
}

/// Figures 1 and 8 (schematics, no data), and `perf-scaling` when `[perf]` names the
/// benchmark's records.
fn other_figures(p: &Pipeline, dir: &Path) -> Vec<FigureOutcome> {
    let mut out = Vec::new();
    type Draw = fn(&Path, &Path) -> Result<(), crate::plot::PlotError>;
    let list: [(&str, &str, Draw); 2] = [
        (
            "fig01",
            "The four membrane models (schematic)",
            crate::plot::fig01_models,
        ),
        (
            "fig08",
            "The shear-flow frame and the angles theta and phi (schematic)",
            crate::plot::fig08_shear_frame,
        ),
    ];
    for (id, title, draw) in list {
        let (png, svg) = (dir.join(format!("{id}.png")), dir.join(format!("{id}.svg")));
        let r = draw(&png, &svg);
        out.push(FigureOutcome {
            id: id.into(),
            title: title.into(),
            caption: "Schematic (paper figures 1 and 8).".into(),
            files: if r.is_ok() {
                vec![png, svg]
            } else {
                Vec::new()
            },
            missing: Vec::new(),
            removed: Vec::new(),
            error: r.err().map(|e| e.to_string()),
            clipped: Vec::new(),
        });
    }
    if let Some(spec) = &p.file.perf {
        let base = p.path.parent().unwrap_or(Path::new("."));
        out.push(perf_figure::render(spec, base, dir));
    }
    out
}

/// `rbcflow figures`: re-renders from the cache only (never runs a case), and writes the
/// report of what the cache holds.
pub fn figures(p: &Pipeline, o: &Options) -> Result<Outcome, PipelineError> {
    let (mut out, states, tradeoff_section, _) = evaluate_all(p, o, true, false)?;
    if o.studies.is_empty() {
        out.figures.extend(other_figures(p, &o.figures));
    }
    report::write(
        p,
        o,
        &states,
        &out.rows,
        &out.figures,
        tradeoff_section.as_deref(),
    )?;
    Ok(out)
}

/// `rbcflow check`: evaluates the checks from the cache only, writes `checks.json`.
pub fn check(p: &Pipeline, o: &Options) -> Result<Outcome, PipelineError> {
    let (out, states, _, _) = evaluate_all(p, o, false, false)?;
    let rerun: Vec<&str> = states.iter().map(|st| st.name.as_str()).collect();
    report::write_checks_merged(p, o, &rerun, &out.rows)?;
    Ok(out)
}

/// `rbcflow case ID`: computes one case (`study/case` at the profile) into the cache.
pub fn run_case(p: &Pipeline, o: &Options, id: &str) -> Result<cache::Manifest, PipelineError> {
    let (study, name) = id
        .split_once('/')
        .ok_or_else(|| p.err("case", format!("{id:?} is not study/case")))?;
    // `study/case@setting`: a case of the trade-off study.
    let (name, setting) = match name.split_once('@') {
        Some((n, s)) => (n, Some(s)),
        None => (name, None),
    };
    let cases = match setting {
        None => case::resolve_study(p, &o.profile, study)?,
        Some(s) => {
            let spec = p
                .file
                .tradeoff
                .as_ref()
                .and_then(|t| t.setting(s))
                .ok_or_else(|| {
                    p.err(
                        "case",
                        format!("{id:?}: {s:?} is not a setting of [tradeoff]"),
                    )
                })?;
            case::resolve_study_with(p, &o.profile, study, Some((s, &spec.set)))?
        }
    };
    let c = cases.iter().find(|c| c.name == name).ok_or_else(|| {
        p.err(
            "case",
            format!(
                "study {study:?} has no case {name:?} at profile {:?} (its cases: {})",
                o.profile,
                cases
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    compute_missing(
        p,
        &Options {
            studies: vec![study.into()],
            ..o.clone()
        },
        std::slice::from_ref(c),
    )?;
    match o.cache.status(c) {
        Status::Complete(m) => Ok(m),
        other => Err(PipelineError::Io {
            path: o.cache.entry(c).display().to_string(),
            message: format!("not complete after computing: {}", status_word(&other)),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_progress_line_does_not_count_a_stopped_case_as_done() {
        let mut b = Board {
            total: 3,
            done: 1,
            stopped: 0,
            running: BTreeMap::new(),
            estimates: BTreeMap::new(),
            first_progress: BTreeMap::new(),
            measured: (0.0, 0.0),
            started: Instant::now(),
            terminal: false,
            jobs: 1,
        };
        assert!(
            b.head().starts_with("[1/3 done, 0 running, "),
            "{}",
            b.head()
        );
        b.stopped = 1;
        assert!(
            b.head().starts_with("[1/3 done, 1 stopped, 0 running, "),
            "{}",
            b.head()
        );
    }

    #[test]
    fn the_eta_scales_the_cost_model_by_the_measured_speed() {
        let ago = |s: u64| Instant::now() - std::time::Duration::from_secs(s);
        let mut b = Board {
            total: 3,
            done: 0,
            stopped: 0,
            running: BTreeMap::new(),
            estimates: BTreeMap::from([("a".into(), 400.0), ("q".into(), 1000.0)]),
            first_progress: BTreeMap::new(),
            measured: (0.0, 0.0),
            started: ago(1000),
            terminal: false,
            jobs: 1,
        };
        // Nothing measured yet: the model alone (a not started, q queued).
        assert_eq!(b.eta(), 1400.0);
        assert!(!b.head().contains("measured"), "{}", b.head());
        // a resumed at t = 2 of 10 and reached t = 6 in 320 s: 40 % of its 400 modelled
        // seconds, i.e. 160 s of model in 320 s of wall, twice the model.
        b.running.insert("a".into(), (6.0, 10.0, String::new()));
        b.first_progress.insert("a".into(), (ago(320), 2.0));
        let r = b.measured_ratio().expect("160 s of model covered");
        assert!((r - 2.0).abs() < 0.02, "ratio {r}");
        // Left: 40 % of a and all of q, 1160 s of model, twice that.
        assert!((b.eta() - 2320.0).abs() < 30.0, "eta {}", b.eta());
        assert!(
            b.head().contains("(cost model x 2.0, measured)"),
            "{}",
            b.head()
        );
        // a ends there: the measurement is kept once it is no longer running.
        b.ended("a");
        b.running.remove("a");
        b.estimates.remove("a");
        let r = b.measured_ratio().expect("kept");
        assert!((r - 2.0).abs() < 0.02, "ratio {r}");
        assert!((b.eta() - 2000.0).abs() < 30.0, "eta {}", b.eta());
    }
}
