//! `REPORT.md` and `checks.json` in the figures folder: per study its point, figures,
//! checks (the paper's statement and line, the measured numbers, expectation, verdict)
//! and the cost of each case. The report holds no date, so that regenerating it from an
//! unchanged cache gives the same file.

use std::fmt::Write as _;
use std::path::Path;

use super::cache::write_atomic;
use super::checks::CheckRow;
use super::config::{Expectation, Pipeline};
use super::figures::FigureOutcome;
use super::{fmt_duration, Options, PipelineError, StudyState};

fn io(path: &Path, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes `checks.json` (one object per row).
pub fn write_checks_json(dir: &Path, rows: &[CheckRow]) -> Result<(), PipelineError> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let path = dir.join("checks.json");
    let text = serde_json::to_vec_pretty(rows).expect("rows serialise");
    Ok(write_atomic(&path, &text)?)
}

fn verdict_cell(r: &CheckRow) -> String {
    match (r.expectation, r.verdict.as_str()) {
        (_, "skipped") => "skipped".into(),
        (Expectation::Holds, "holds") => "**holds**".into(),
        (Expectation::Holds, v) => format!("**FAILS** ({v})"),
        (Expectation::Differs, "holds") => "**now holds** (update the expectation)".into(),
        (Expectation::Differs, "differs") => "differs, as recorded".into(),
        (Expectation::Differs, v) => v.to_string(),
    }
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// Writes `checks.json` for `rbcflow check`: `rows` for the studies in `rerun`, the rows
/// of the other studies kept from the folder's previous `checks.json` of the same profile
/// (as [`write`] keeps them), so that `check --study S` changes S's rows only.
pub fn write_checks_merged(
    p: &Pipeline,
    o: &Options,
    rerun: &[&str],
    rows: &[CheckRow],
) -> Result<(), PipelineError> {
    let previous = Previous::read(&o.figures, &o.profile);
    write_checks_json(
        &o.figures,
        &previous.merged_rows(&p.file.pipeline.studies, rerun, rows),
    )
}

/// Writes `REPORT.md` (with the trade-off study's section when given) and `checks.json`.
pub fn write(
    p: &Pipeline,
    o: &Options,
    states: &[StudyState],
    rows: &[CheckRow],
    figs: &[FigureOutcome],
    tradeoff: Option<&str>,
) -> Result<(), PipelineError> {
    let prof = p.profile(&o.profile)?;
    // A selective run (`--study`) keeps what the folder's report says of the others.
    let previous = if o.studies.is_empty() {
        Previous::default()
    } else {
        Previous::read(&o.figures, &o.profile)
    };
    let rerun: Vec<&str> = states
        .iter()
        .map(|st| st.name.as_str())
        .chain(tradeoff.map(|_| "tradeoff"))
        .collect();
    let rows = &previous.merged_rows(&p.file.pipeline.studies, &rerun, rows);
    let mut s = String::new();
    let count = |f: &dyn Fn(&CheckRow) -> bool| rows.iter().filter(|r| f(r)).count();
    let _ = writeln!(
        s,
        "# rbcflow reproduction report: profile `{}`\n",
        o.profile
    );
    let _ = writeln!(
        s,
        "Puthumana et al., JFM 979 A44 (2024), reproduced by `rbcflow run --profile {}` from `{}` (physics version {}; a section kept from an earlier report names its own version, and one that names none is of version 2). {}\n",
        o.profile,
        p.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
        super::case::PHYSICS_VERSION,
        prof.description
    );
    let _ = writeln!(
        s,
        "Checks: {} hold as the paper says; {} differ from the paper, as recorded with the reason; {} FAIL (expected to hold; {} of them because they are not evaluated); {} newly hold; {} not evaluated (a case missing from the cache, or a quantity undetermined); {} skipped at this profile.\n",
        count(&|r| r.expectation == Expectation::Holds && r.verdict == "holds"),
        count(&|r| r.expectation == Expectation::Differs && r.verdict == "differs"),
        count(&|r| r.fails()),
        count(&|r| r.fails() && r.verdict == "not-evaluated"),
        count(&|r| r.newly_holds()),
        count(&|r| r.verdict == "not-evaluated"),
        count(&|r| r.verdict == "skipped"),
    );
    let _ = writeln!(s, "Verdicts: **holds**: the paper's statement comes out of our solver; *differs, as recorded*: it does not, and the reason is stated; **FAILS**: expected to hold and does not. A check is never loosened to pass.\n");
    // Each section's text, by its key (the study's name, "tradeoff", or the heading).
    let header_end = s.len();
    let mut sections: Vec<(String, String)> = Vec::new();
    for st in states {
        let study = &p.file.studies[&st.name];
        let start = s.len();
        let _ = writeln!(
            s,
            "## {}: {} (paper section {})\n",
            st.name, study.title, study.section
        );
        if let Some(c) = st.cases.first() {
            let d = &c.derived;
            let _ = writeln!(
                s,
                "Point: {:?}, eta_ext = {} mPa s{}; R = {:.4} um, t* = {:.4} ms, rate = {:.4} 1/s -> lambda = {:.4}, rate* = {:.4}, Table 1 C_f* = {:.4e} ({}).\n",
                c.point.flow,
                c.point.eta_ext_mPa_s,
                c.point.shear_stress_Pa.map(|t| format!(", tau = {t} Pa")).unwrap_or_default(),
                d.radius_um,
                d.time_unit_s * 1e3,
                d.rate_per_s,
                d.viscosity_ratio,
                d.rate,
                super::table1_friction(p, &st.name),
                d.formulas
            );
        }
        // A report merged from selective reruns can hold sections of different versions.
        let _ = writeln!(
            s,
            "Physics version {} (the version of the runs of this section).\n",
            super::case::PHYSICS_VERSION
        );
        if let Some(c) = study.conclusions.get(&o.profile) {
            let _ = writeln!(
                s,
                "**What this study finds at profile `{}`** (written from the runs below): {}\n",
                o.profile,
                c.trim()
            );
        }
        let ids: Vec<&str> = study.figures.iter().map(|f| f.id.as_str()).collect();
        for f in figs.iter().filter(|f| ids.contains(&f.id.as_str())) {
            let _ = writeln!(s, "### {}: {}\n", f.id, f.title);
            if !f.files.is_empty() {
                let _ = writeln!(s, "![{}]({}.png)\n", f.id, f.id);
                if !f.clipped.is_empty() {
                    let _ = writeln!(
                        s,
                        "**Data beyond the axes, drawn clipped:** {}.\n",
                        f.clipped.join("; ")
                    );
                }
            } else if !f.missing.is_empty() {
                let _ = writeln!(
                    s,
                    "**Not drawn: cases missing from the cache: {}.**\n",
                    f.missing.join(", ")
                );
            } else if let Some(e) = &f.error {
                let _ = writeln!(s, "**Not drawn: {e}.**\n");
            }
            let _ = writeln!(s, "{}\n", f.caption);
        }
        let _ = writeln!(s, "### Checks\n");
        if !rows.iter().any(|r| r.study == st.name) {
            let _ = writeln!(
                s,
                "None: this study checks no statement of the paper (its figure and its case table are the result)."
            );
        } else {
            let _ = writeln!(s, "| id | the paper (line) | measured | expectation | verdict | note |\n|---|---|---|---|---|---|");
        }
        for r in rows.iter().filter(|r| r.study == st.name) {
            let measured: Vec<String> = r
                .measured
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            let _ = writeln!(
                s,
                "| `{}` | {} (L{}) | {}{} | {} | {} | {} |",
                r.id,
                escape(&r.statement),
                r.paper_line,
                escape(&measured.join(", ")),
                // The tolerance, unless the expression's `tol` already lists it.
                r.tolerance
                    .filter(|_| !r.measured.contains_key("tol"))
                    .map(|t| format!("; tol = {t}"))
                    .unwrap_or_default(),
                r.expectation.word(),
                verdict_cell(r),
                escape(r.note.as_deref().unwrap_or(""))
            );
        }
        let _ = writeln!(s, "\n### Cases\n");
        let _ = writeln!(s, "Status: `finished`, or `stopped` with the time and the reason (the full message is in the entry's `complete.json`); drifts: the largest `|V/V0 - 1|` and `|A/A0 - 1|` over the run; mesh: the smallest triangle quality `4 sqrt(3) A / sum l^2` of the control mesh over the snapshots (1 equilateral; `-` without snapshots).\n");
        let _ = writeln!(s, "| case | model | N | lambda | rate* | C_f* | span (t*) | status | steps | wall | regime | volume drift | area drift | mesh |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        let mut cost = super::Measured::default();
        for c in &st.cases {
            let m = &c.resolved.model;
            if let Some(man) = st.manifests.get(&c.name) {
                cost.add(man);
            }
            let (status, steps, wall) = match st.manifests.get(&c.name) {
                Some(man) if man.status == "failed" => (
                    format!(
                        "stopped ({})",
                        super::matrix_figures::short_reason(man.error.as_deref().unwrap_or(""))
                    ),
                    man.steps.to_string(),
                    fmt_duration(man.wall_s),
                ),
                Some(man) => (
                    man.status.clone(),
                    man.steps.to_string(),
                    fmt_duration(man.wall_s),
                ),
                None => ("missing".into(), "-".into(), "-".into()),
            };
            let q = st.quantities[&c.name].as_ref();
            let regime = q
                .map(|q| match &q["regime"] {
                    super::expr::Value::Str(r) => r.clone(),
                    other => other.to_string(),
                })
                .unwrap_or_else(|| "-".into());
            let number = |k: &str| match q.map(|q| &q[k]) {
                Some(super::expr::Value::Num(v)) if v.is_finite() => super::expr::format_number(*v),
                _ => "-".into(),
            };
            // The initial shape alone is no measurement of the run's mesh.
            let has_snapshots = !c.resolved.snapshots.is_empty();
            let _ = writeln!(
                s,
                "| {} | {:?} | {} | {:.4} | {:.4} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.name,
                m.kind,
                c.resolved.shape.level,
                m.viscosity_ratio,
                c.resolved_rate(),
                if m.kind.is_double_layer() {
                    format!("{:.3e}", m.friction)
                } else {
                    "-".into()
                },
                c.resolved.end,
                status,
                steps,
                wall,
                regime,
                if c.resolved.steps.volume_projection {
                    format!(
                        "{} (projected; flux {})",
                        number("volume_drift"),
                        number("volume_flux")
                    )
                } else {
                    number("volume_drift")
                },
                number("area_drift"),
                if has_snapshots {
                    number("mesh_quality_min")
                } else {
                    "-".into()
                }
            );
        }
        let _ = writeln!(
            s,
            "\nCost: {} of {} (the wall time as the runs recorded it, on whatever the machine shared with them).\n",
            cost.describe(),
            st.cases.len()
        );
        sections.push((st.name.clone(), s[start..].to_string()));
        s.truncate(start);
    }
    if let Some(section) = tradeoff {
        sections.push(("tradeoff".into(), section.to_string()));
    }
    let others: Vec<&FigureOutcome> = figs
        .iter()
        .filter(|f| !f.id.starts_with("tradeoff-"))
        .filter(|f| {
            !states.iter().any(|st| {
                p.file.studies[&st.name]
                    .figures
                    .iter()
                    .any(|x| x.id == f.id)
            })
        })
        .collect();
    let start = s.len();
    if !others.is_empty() {
        let _ = writeln!(s, "## Schematics and the cost of a step\n");
        for f in others {
            let _ = writeln!(s, "### {}: {}\n", f.id, f.title);
            if f.files.is_empty() {
                let _ = writeln!(
                    s,
                    "**Not drawn: {}.**\n",
                    f.error.as_deref().unwrap_or("unknown error")
                );
            } else {
                let _ = writeln!(s, "![{}]({}.png)\n", f.id, f.id);
            }
            if f.id == "perf-scaling" {
                let _ = writeln!(s, "{}\n", f.caption);
            }
        }
    }
    if s.len() > start {
        sections.push((SCHEMATICS.into(), s[start..].to_string()));
        s.truncate(start);
    }
    debug_assert_eq!(s.len(), header_end);
    // The pipeline's order (the trade-off study among them, else after them), then the
    // schematics.
    let mut order: Vec<&str> = p.file.pipeline.studies.iter().map(String::as_str).collect();
    if !order.contains(&"tradeoff") {
        order.push("tradeoff");
    }
    order.push(SCHEMATICS);
    for key in order {
        let new = sections.iter().find(|(k, _)| k == key).map(|(_, t)| t);
        if let Some(text) = new.or_else(|| previous.sections.get(key)) {
            s += text;
        }
    }
    std::fs::create_dir_all(&o.figures).map_err(|e| io(&o.figures, e))?;
    let path = o.figures.join("REPORT.md");
    write_atomic(&path, s.as_bytes())?;
    write_checks_json(&o.figures, rows)
}

/// The key of the report's last section.
const SCHEMATICS: &str = "Schematics and the cost of a step";

/// What a folder's `REPORT.md` and `checks.json` already say (for a selective run): the
/// check rows and the `## ` sections by key (a study's name before the colon, or the
/// whole heading), of the same profile only; empty when absent, unreadable or of another
/// profile.
#[derive(Default)]
struct Previous {
    rows: Vec<CheckRow>,
    sections: std::collections::BTreeMap<String, String>,
}

impl Previous {
    fn read(dir: &Path, profile: &str) -> Self {
        let rows: Vec<CheckRow> = std::fs::read(dir.join("checks.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or_default();
        let report = std::fs::read_to_string(dir.join("REPORT.md")).unwrap_or_default();
        let title = format!("# rbcflow reproduction report: profile `{profile}`\n");
        if !report.starts_with(&title) || rows.iter().any(|r| r.profile != profile) {
            return Self::default();
        }
        // Sections start at a line beginning with "## " and run to the next one.
        let starts: Vec<usize> = report.match_indices("\n## ").map(|(i, _)| i + 1).collect();
        let ends = starts.iter().skip(1).copied().chain([report.len()]);
        let sections = starts
            .iter()
            .zip(ends)
            .map(|(&a, b)| {
                let text = &report[a..b];
                let heading = text.lines().next().unwrap_or_default();
                let key = heading[3..].split(':').next().unwrap_or_default().trim();
                (key.to_string(), text.to_string())
            })
            .collect();
        Self { rows, sections }
    }

    /// The rows of `order`'s studies: the new ones of the studies in `rerun`, the
    /// previous ones of the others.
    fn merged_rows(&self, order: &[String], rerun: &[&str], new: &[CheckRow]) -> Vec<CheckRow> {
        order
            .iter()
            .flat_map(|study| {
                let from = if rerun.contains(&study.as_str()) {
                    new
                } else {
                    &self.rows
                };
                from.iter().filter(move |r| &r.study == study).cloned()
            })
            .collect()
    }
}
