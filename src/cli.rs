//! Subcommands of the `rbcflow` binary: argument parsing, file output, JSON reports.

use std::fs::File;
use std::io::{BufWriter, IsTerminal};
use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;

use rbcflow::io::vtu::{write_vtu, TriangleSurface};
use rbcflow::measures::Measures;
use rbcflow::sample::sample;
use rbcflow::shapes::{Axis, ShapeKind, ShapeSpec, MAX_LEVEL};
use rbcflow::tabulate::{QuadratureParams, Tabulation};

/// Errors of the command line, with the offending value.
type CliResult = Result<(), Box<dyn std::error::Error>>;

#[derive(Parser, Debug)]
#[command(
    name = "rbcflow",
    version,
    about = "Red blood cell membranes in Stokes flow on Loop subdivision surfaces"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Build a shape, print its measures as one JSON object, optionally export a VTU.
    Shape(ShapeArgs),
    /// Measure cost and accuracy; one JSON object per line and measured part.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Run a scene (TOML, see README "Scenes"): writes timeseries.csv, summary.json and VTU
    /// snapshots into --out; one log line per sample on stderr.
    Scene(SceneArgs),
    /// Run validation cases against published or analytic results and print them side by
    /// side (README "Validation"); writes validation.json and validation.csv into --out.
    Validation(ValidationArgs),
    /// The pipeline: run the studies of pipeline.toml (missing cases), render the figures,
    /// evaluate the paper's conclusions, write figures/<profile>/REPORT.md. Exit 1 when a
    /// check expected to hold does not.
    Run(crate::pipeline_cli::RunArgs),
    /// List the studies and cases of a profile: parameters, cached or missing, estimated cost.
    List(crate::pipeline_cli::Common),
    /// Re-render the figures from the cache only (never runs a case).
    Figures(crate::pipeline_cli::RunArgs),
    /// Evaluate the checks from the cache only; writes checks.json.
    Check(crate::pipeline_cli::RunArgs),
    /// Compute one case (study/case) into the cache (what a cluster job calls).
    Case(crate::pipeline_cli::CaseArgs),
    /// Copy the profile's cache entries into a store kept under version control (the
    /// repository's `results/`), from which `--store` brings them back on another machine.
    Archive(crate::pipeline_cli::ArchiveArgs),
    /// Submit the missing cases to Slurm: a job array (one `rbcflow case` per task) and a
    /// final job (figures, checks) after it; --dry-run prints the scripts.
    Submit(crate::pipeline_cli::SubmitArgs),
}

#[derive(clap::Args, Debug)]
struct ValidationArgs {
    /// Case: all, capsule-shear, capsule-extension, vesicle-shear or jeffery.
    #[arg(long, default_value = "all")]
    case: String,
    /// Subdivision level of every shape (1..=6; 2 runs each case in minutes on one core).
    #[arg(long, default_value_t = 2)]
    level: usize,
    /// Output directory for validation.json and validation.csv (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Capillary numbers of the capsule in shear, comma separated.
    #[arg(long, value_delimiter = ',')]
    ca: Option<Vec<f64>>,
    /// End time (t*) of each capsule-in-shear run.
    #[arg(long)]
    capsule_end: Option<f64>,
    /// Jeffery case: run length in Jeffery periods.
    #[arg(long)]
    jeffery_periods: Option<f64>,
    /// Jeffery case: membrane shear modulus G_s/mu_s (stiff capsule instead of the default
    /// nearly force-free membrane).
    #[arg(long)]
    jeffery_modulus: Option<f64>,
    /// Jeffery case: viscosity ratio.
    #[arg(long)]
    jeffery_lambda: Option<f64>,
    /// Vesicle case: run length in units of strain.
    #[arg(long)]
    vesicle_strain: Option<f64>,
    /// Vesicle case: Ca_v = eta gamma R^3 / k_b.
    #[arg(long)]
    vesicle_ca: Option<f64>,
    /// Vesicle case: aspects r of the initial prolate spheroids, comma separated (0.6 gives
    /// v = 0.939, 0.5 gives v = 0.895).
    #[arg(long, value_delimiter = ',')]
    vesicle_aspect: Option<Vec<f64>>,
}

#[derive(clap::Args, Debug)]
struct SceneArgs {
    /// The scene file.
    file: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Continue the interrupted (or finished, with a later `[time] end`) run in --out from
    /// its checkpoint.json instead of starting afresh.
    #[arg(long)]
    resume: bool,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// One velocity evaluation (assembly + solve) of the Hadamard-Rybczynski drop, for
    /// lambda = 1 and lambda = 5, with LU and GMRES.
    Stokes {
        /// Subdivision levels, comma separated (each 0..=6).
        #[arg(long, value_delimiter = ',', default_value = "2,3")]
        levels: Vec<usize>,
        /// Viscosity ratios, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,5")]
        lambdas: Vec<f64>,
    },
    /// Membrane mechanics: cost and finite-difference error of each part (skalak,
    /// neo-hookean, helfrich, area, tension, sliding, mass) on the perturbed discocyte.
    Membrane {
        /// Subdivision levels, comma separated (1..=5).
        #[arg(long, value_delimiter = ',', default_value = "2,3")]
        levels: Vec<usize>,
    },
    /// One Jeffery period of a nearly rigid oblate spheroid (capsule, Ca = 0.01) against
    /// Jeffery's solution: wall time, steps, period error.
    Jeffery {
        /// Subdivision level (1..=4).
        #[arg(long, default_value_t = 3)]
        level: usize,
        /// Time scheme.
        #[arg(long, value_enum, default_value = "linearly-implicit")]
        scheme: SchemeName,
        /// Local error tolerance (in R).
        #[arg(long, default_value_t = 1e-3)]
        tolerance: f64,
        /// Number of periods (a fraction for a quick run).
        #[arg(long, default_value_t = 1.0)]
        periods: f64,
    },
    /// Dynamics: one right-hand-side evaluation of each model (paper defaults, lambda = 0.4,
    /// shear Ca = 0.5) and the Stokes assembly alone, per level.
    Dynamics {
        /// Subdivision levels, comma separated (1..=4).
        #[arg(long, value_delimiter = ',', default_value = "2,3")]
        levels: Vec<usize>,
    },
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum SchemeName {
    Explicit,
    LinearlyImplicit,
    Ros34pw2,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum ShapeName {
    Sphere,
    Spheroid,
    Biconcave,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum AxisName {
    X,
    Y,
    Z,
}

#[derive(clap::Args, Debug)]
struct ShapeArgs {
    /// Shape kind.
    #[arg(long)]
    shape: ShapeName,
    /// Spheroid aspect r in X^2 + Y^2 + r^2 Z^2 = 1 (r > 1 oblate, r < 1 prolate); spheroid only.
    #[arg(long, allow_negative_numbers = true)]
    aspect: Option<f64>,
    /// Symmetry axis.
    #[arg(long, default_value = "z")]
    axis: AxisName,
    /// Subdivision level of the icosahedron (0..=6).
    #[arg(long)]
    level: usize,
    /// Extra subdivision levels of the exported display mesh.
    #[arg(long, default_value_t = 0)]
    refine: usize,
    /// Polynomial degree of the triangle quadrature used for the measures (1..=40).
    #[arg(long, default_value_t = 8)]
    quadrature: usize,
    /// Write the sampled limit surface to this VTU file.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Largest `--refine` accepted (level + refine beyond this makes huge files).
const MAX_TOTAL_LEVEL: usize = 8;

pub fn run(cli: Cli) -> CliResult {
    // The commands that run cases stop cleanly on SIGINT/SIGTERM (checkpoint, then exit
    // 128 + signal); the others keep the default (an immediate stop).
    if matches!(
        cli.command,
        Command::Run(_) | Command::Case(_) | Command::Scene(_)
    ) {
        if let Err(e) = rbcflow::interrupt::install() {
            eprintln!("warning: no clean stop on SIGINT/SIGTERM: {e}");
        }
    }
    match cli.command {
        Command::Run(a) => crate::pipeline_cli::run(a),
        Command::List(a) => crate::pipeline_cli::list(a),
        Command::Archive(a) => crate::pipeline_cli::archive(a),
        Command::Figures(a) => crate::pipeline_cli::figures(a),
        Command::Check(a) => crate::pipeline_cli::check(a),
        Command::Case(a) => crate::pipeline_cli::case(a),
        Command::Submit(a) => crate::pipeline_cli::submit(a),
        Command::Shape(args) => shape(args),
        Command::Bench(BenchCommand::Stokes { levels, lambdas }) => bench_stokes(&levels, &lambdas),
        Command::Bench(BenchCommand::Membrane { levels }) => {
            print_records(rbcflow::bench::membrane::run(&levels)?)
        }
        Command::Bench(BenchCommand::Jeffery {
            level,
            scheme,
            tolerance,
            periods,
        }) => {
            if !(tolerance.is_finite() && tolerance > 0.0) {
                return Err(format!(
                    "--tolerance {tolerance} out of range (allowed 0 < value < inf)"
                )
                .into());
            }
            if !(periods.is_finite() && periods > 0.0 && periods <= 100.0) {
                return Err(
                    format!("--periods {periods} out of range (allowed 0 < value <= 100)").into(),
                );
            }
            let scheme = match scheme {
                SchemeName::Explicit => rbcflow::sim::Scheme::Explicit,
                SchemeName::LinearlyImplicit => rbcflow::sim::Scheme::LinearlyImplicit,
                SchemeName::Ros34pw2 => rbcflow::sim::Scheme::Ros34pw2,
            };
            let wall = std::time::Instant::now();
            let mut samples = 0usize;
            let mut log = |o: &rbcflow::observe::Observables| {
                // One line per 10 samples (the bench samples 200 times per period: 5 % of it).
                if samples.is_multiple_of(10) {
                    eprintln!(
                        "t* = {:.1}  theta/pi = {:.4}  wall {:.0} s",
                        o.t,
                        o.theta_over_pi,
                        wall.elapsed().as_secs_f64()
                    );
                }
                samples += 1;
            };
            print_records(rbcflow::bench::jeffery::run(
                level, scheme, tolerance, periods, &mut log,
            )?)
        }
        Command::Bench(BenchCommand::Dynamics { levels }) => {
            print_records(rbcflow::bench::dynamics::run(&levels)?)
        }
        Command::Scene(args) => scene(args),
        Command::Validation(args) => validation(args),
    }
}

fn validation(args: ValidationArgs) -> CliResult {
    use rbcflow::validation::{format_table, run_case, to_csv, CaseName, Settings};
    let cases = CaseName::parse_list(&args.case)?;
    let mut settings = Settings {
        level: args.level,
        ..Settings::default()
    };
    if let Some(ca) = args.ca {
        settings.capsule_ca = ca;
    }
    if let Some(e) = args.capsule_end {
        settings.capsule_end = e;
    }
    if let Some(p) = args.jeffery_periods {
        settings.jeffery.periods = p;
    }
    if let Some(g) = args.jeffery_modulus {
        settings.jeffery.shear_modulus = g;
    }
    if let Some(l) = args.jeffery_lambda {
        settings.jeffery.viscosity_ratio = l;
    }
    if let Some(s) = args.vesicle_strain {
        settings.vesicle_strain = s;
    }
    if let Some(c) = args.vesicle_ca {
        settings.vesicle_ca = c;
    }
    if let Some(r) = args.vesicle_aspect {
        settings.vesicle_aspects = r;
    }
    settings.validate()?;
    let mut results = Vec::new();
    // A failing case stops the run, but the cases done so far are still printed and written.
    let mut failure = None;
    for case in cases {
        eprintln!(
            "validation case {} (level {})",
            case.as_str(),
            settings.level
        );
        match run_case(case, &settings, &mut |line: &str| eprintln!("{line}")) {
            Ok(r) => results.push(r),
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    print!("{}", format_table(&results));
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let json_path = dir.join("validation.json");
        let doc = json!({ "settings": settings, "cases": results });
        std::fs::write(&json_path, serde_json::to_string_pretty(&doc)?)
            .map_err(|e| format!("cannot write {}: {e}", json_path.display()))?;
        let csv_path = dir.join("validation.csv");
        std::fs::write(&csv_path, to_csv(&results))
            .map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    }
    match failure {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn scene(args: SceneArgs) -> CliResult {
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| format!("cannot read {}: {e}", args.file.display()))?;
    let resolved = rbcflow::scene::Scene::from_toml(&text)
        .and_then(|s| s.resolve())
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    for note in &resolved.notes {
        eprintln!("note: {note}");
    }
    // A progress bar on a terminal, plain log lines otherwise.
    let terminal = std::io::stderr().is_terminal();
    let mut log = |p: &rbcflow::scene::Progress| {
        if terminal {
            let frac = (p.time / p.end).clamp(0.0, 1.0);
            let filled = (frac * 40.0).round() as usize;
            eprint!(
                "\r[{}{}] {:5.1} %  {}",
                "#".repeat(filled),
                " ".repeat(40 - filled),
                100.0 * frac,
                p.line
            );
            if frac >= 1.0 {
                eprintln!();
            }
        } else {
            eprintln!("{}", p.line);
        }
    };
    let summary = if args.resume {
        rbcflow::scene::resume(&resolved, &args.out, &mut log)?
    } else {
        rbcflow::scene::run(&resolved, &args.out, &mut log)?
    };
    println!(
        "{}",
        json!({
            "out": args.out.display().to_string(),
            "resumed_at": summary.resumed_at,
            "steps": summary.steps,
            "wall_s": summary.wall_s,
            "regime": summary.classification.regime,
            "frequency": summary.classification.frequency,
            "volume_drift": summary.volume_drift,
            "area_drift": summary.area_drift,
        })
    );
    Ok(())
}

/// Prints benchmark records, one JSON object per line.
fn print_records(records: Vec<serde_json::Value>) -> CliResult {
    for r in records {
        println!("{r}");
    }
    Ok(())
}

fn shape(args: ShapeArgs) -> CliResult {
    let kind = match (args.shape, args.aspect) {
        (ShapeName::Spheroid, Some(aspect)) => ShapeKind::Spheroid { aspect },
        (ShapeName::Spheroid, None) => {
            return Err("--shape spheroid needs --aspect R (allowed 0.1..=10)".into())
        }
        (_, Some(a)) => return Err(format!("--aspect {a} applies to --shape spheroid only").into()),
        (ShapeName::Sphere, None) => ShapeKind::Sphere,
        (ShapeName::Biconcave, None) => ShapeKind::Biconcave,
    };
    let axis = match args.axis {
        AxisName::X => Axis::X,
        AxisName::Y => Axis::Y,
        AxisName::Z => Axis::Z,
    };
    let spec = ShapeSpec {
        kind,
        axis,
        level: args.level,
    };
    spec.validate()?;
    if args.level + args.refine > MAX_TOTAL_LEVEL {
        return Err(format!(
            "--level {} + --refine {} = {} exceeds {MAX_TOTAL_LEVEL} (allowed refine 0..={})",
            args.level,
            args.refine,
            args.level + args.refine,
            MAX_TOTAL_LEVEL.saturating_sub(args.level)
        )
        .into());
    }
    let shape = spec.build()?;
    let params = QuadratureParams {
        degree: args.quadrature,
        ..QuadratureParams::default()
    };
    let tab = Tabulation::new(&shape.surface, params)?;
    let m = Measures::compute(&tab, &shape.control);
    let element_areas = tab.element_integrals(&shape.control, |_| 1.0);
    let (amin, amax) = element_areas
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    if let Some(path) = &args.out {
        let s = sample(&shape.surface, &shape.control, args.refine);
        let points: Vec<[f64; 3]> = s.points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let normals: Vec<[f64; 3]> = s.normals.iter().map(|p| [p.x, p.y, p.z]).collect();
        let surface = TriangleSurface {
            points: &points,
            triangles: &s.triangles,
            point_vectors: vec![("normal", &normals)],
            point_scalars: vec![("mean_curvature", &s.mean_curvature)],
            field_scalars: vec![("area", m.area), ("volume", m.volume)],
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        let file =
            File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        write_vtu(&surface, BufWriter::new(file))?;
    }
    let report = json!({
        "shape": format!("{:?}", args.shape).to_lowercase(),
        "aspect": args.aspect,
        "axis": format!("{:?}", args.axis).to_lowercase(),
        "level": spec.level,
        "control_points": shape.surface.n_control_points(),
        "elements": shape.surface.n_elements(),
        "quadrature": tab.params,
        "quadrature_points": tab.n_points(),
        "area": m.area,
        "volume": m.volume,
        "reduced_volume": m.reduced_volume,
        "centroid": m.centroid,
        "second_moment": m.second_moment,
        "element_area_min": amin,
        "element_area_max": amax,
        "element_area_ratio": amax / amin,
        "vtu": args.out.as_ref().map(|p| p.display().to_string()),
        "refine": args.refine,
    });
    println!("{report}");
    Ok(())
}

fn bench_stokes(levels: &[usize], lambdas: &[f64]) -> CliResult {
    use rbcflow::bench::stokes::drop_bench;
    use rbcflow::stokes::SolveMethod;
    for &level in levels {
        if level > MAX_LEVEL {
            return Err(
                format!("--levels {level} is out of range (allowed 0..={MAX_LEVEL})").into(),
            );
        }
    }
    let gmres = SolveMethod::Gmres {
        rel_tol: 1e-10,
        restart: 100,
        max_iterations: 1000,
    };
    for &level in levels {
        for &lambda in lambdas {
            let methods: &[SolveMethod] = if lambda == 1.0 {
                &[SolveMethod::Lu]
            } else {
                &[SolveMethod::Lu, gmres]
            };
            for &m in methods {
                let rec = drop_bench(level, lambda, m)?;
                println!("{}", serde_json::to_string(&rec)?);
            }
        }
    }
    Ok(())
}
