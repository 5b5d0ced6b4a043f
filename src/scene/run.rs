//! The scene runner: builds shape and model, integrates, samples the observables and writes
//! `timeseries.csv`, `summary.json`, `snapshot_NNN.vtu` and `snapshot_NNN.json` (the same
//! state on the control points, [`crate::io::snapshot`]) into the output directory.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use serde_json::json;

use super::{cache, Resolved, SceneError};
use crate::io::snapshot::{write_json as write_snapshot_json, NodalSnapshot};
use crate::io::vtu::{write_vtu, TriangleSurface};
use crate::measures::Measures;
use crate::membrane::incompressibility::nodal_areas;
use crate::membrane::MembraneQuadrature;
use crate::mesh::Point;
use crate::model::reference::relax;
use crate::model::{Evaluation, Model, State};
use crate::observe::tracer::{LayerMarkers, MarkersState};
use crate::observe::{
    classify, flow_rate, marker_vertices, rotation_frequency, Classification, Observables,
    Observer, TrackedAxis, COLUMNS,
};
use crate::sample::sample;
use crate::sim::{integrate, integrate_resumed, Checkpoint, Resume, StepStats};
use crate::surface::LoopSurface;
use crate::tabulate::Tabulation;

/// What a finished (or failed) run reports.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub steps: StepStats,
    pub wall_s: f64,
    /// Largest `|V/V0 - 1|` over the samples.
    pub volume_drift: f64,
    /// Largest `|A/A0 - 1|` over the samples.
    pub area_drift: f64,
    pub final_observables: Option<Observables>,
    pub classification: Classification,
    pub samples: Vec<Observables>,
    /// Wall seconds per accepted step.
    pub seconds_per_step: f64,
    pub tracked_axis: TrackedAxis,
    /// Control vertices followed as markers (nearest to +x, +y, +z initially).
    pub markers: [usize; 3],
    /// Rotation frequency of each marker about the centroid in the shear plane (turns per
    /// t*, [`rotation_frequency`]); for a tank-treading cell, the membrane frequency.
    pub marker_frequency: [f64; 3],
    /// The same for the bilayer markers (material points of the bilayer started at the
    /// same places, [`LayerMarkers`]): the lipid tank-treading frequency. On the pure
    /// vesicle only these are material points.
    pub bilayer_marker_frequency: [f64; 3],
    /// Why a bilayer marker was lost, if it was (`None`: followed to the end).
    pub bilayer_marker_errors: Vec<Option<String>>,
    /// The checkpoint time a resumed run continued from (`None`: run from the start).
    pub resumed_at: Option<f64>,
    /// The error that stopped the run, if any.
    pub error: Option<String>,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SceneError + '_ {
    move |source| SceneError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn to_arr(p: &[Point]) -> Vec<[f64; 3]> {
    p.iter().map(|p| [p.x, p.y, p.z]).collect()
}

/// Writes one VTU snapshot: positions, normals, velocity of each layer, tension (vesicle
/// bilayers), local relative area change of the elastic layer (nodal areas `A_j/A_j^ref - 1`,
/// `A_j = int N_j dS`), sampled on the limit surface refined `refine` times.
#[allow(clippy::too_many_arguments)]
fn write_snapshot(
    path: &Path,
    surface: &LoopSurface,
    model: &Model,
    state: &State,
    ev: &Evaluation,
    reference_areas: &[f64],
    refine: usize,
    time: f64,
) -> Result<(), SceneError> {
    let s = sample(surface, &state.positions, refine);
    let v_bl = sample(surface, &ev.bilayer_velocity, refine).points;
    let v_sc = sample(surface, &ev.cytoskeleton_velocity, refine).points;
    let scalar = |vals: &[f64]| -> Vec<f64> {
        let pts: Vec<Point> = vals.iter().map(|&v| Point::new(v, 0.0, 0.0)).collect();
        sample(surface, &pts, refine)
            .points
            .iter()
            .map(|p| p.x)
            .collect()
    };
    let areas = nodal_areas(model.quadrature(), &state.positions)
        .map_err(crate::model::ModelError::from)?;
    let change: Vec<f64> = areas
        .iter()
        .zip(reference_areas)
        .map(|(a, a0)| a / a0 - 1.0)
        .collect();
    let nodal_change = change.clone();
    let change = scalar(&change);
    let tension = ev.tension.as_deref().map(scalar);
    let points = to_arr(&s.points);
    let normals = to_arr(&s.normals);
    let vb = to_arr(&v_bl);
    let vs = to_arr(&v_sc);
    let mut surf = TriangleSurface::new(&points, &s.triangles)
        .with_point_vectors("normal", &normals)
        .with_point_vectors("velocity_bilayer", &vb)
        .with_point_vectors("velocity_cytoskeleton", &vs)
        .with_point_scalars("mean_curvature", &s.mean_curvature)
        .with_point_scalars("area_change", &change)
        .with_field_scalar("time", time);
    if let Some(t) = &tension {
        surf = surf.with_point_scalars("tension", t);
    }
    let file = File::create(path).map_err(io_err(path))?;
    write_vtu(&surf, BufWriter::new(file))?;
    let nodal = NodalSnapshot {
        time,
        positions: state.positions.clone(),
        bilayer_velocity: ev.bilayer_velocity.clone(),
        cytoskeleton_velocity: ev.cytoskeleton_velocity.clone(),
        area_change: nodal_change,
    };
    let json = path.with_extension("json");
    let file = File::create(&json).map_err(io_err(&json))?;
    let mut w = BufWriter::new(file);
    write_snapshot_json(&nodal, &mut w)?;
    w.flush().map_err(io_err(&json))?;
    Ok(())
}

/// Shape, model, tabulation and observer of a resolved scene, ready to integrate.
pub struct Prepared {
    pub shape: crate::shapes::Shape,
    pub model: Model,
    pub tab: Tabulation,
    pub observer: Observer,
    /// Measures of the initial shape.
    pub m0: Measures,
    pub tracked: TrackedAxis,
}

/// Builds the shape, the model (with the numerics of `scene`) and the observer of `scene`.
/// The only I/O: a quasi-sphere reference is taken from the cache in [`cache::cache_dir`]
/// or relaxed and stored there ([`cache::load_or_relax`]; logged on stderr).
pub fn prepare(scene: &Resolved) -> Result<Prepared, SceneError> {
    let shape = scene
        .shape
        .build()
        .map_err(crate::model::ModelError::from)?;
    let precomputed = match scene.model.quasi_sphere_params() {
        Some(params) => {
            let membrane = scene.numerics.membrane;
            let key =
                cache::CacheKey::new(&scene.shape, &shape.control, &params).with_membrane(membrane);
            let (q, _) = cache::load_or_relax(&cache::cache_dir(), &key, || {
                let quad = MembraneQuadrature::new(&shape.surface, membrane)?;
                relax(&quad, &shape.control, &params)
            })?;
            Some(q)
        }
        None => None,
    };
    let model = Model::with_numerics(
        scene.model,
        scene.flow,
        &shape.surface,
        &scene.shape,
        &shape.control,
        scene.numerics.model(),
        precomputed,
    )?;
    let tab = Tabulation::new(&shape.surface, scene.numerics.measures)
        .map_err(|e| SceneError::Model(crate::model::ModelError::Membrane(e.into())))?;
    let m0 = Measures::compute(&tab, &shape.control);
    let tracked = TrackedAxis::for_shape(&m0.second_moment);
    let observer = Observer::new(tracked, m0.area, m0.volume);
    Ok(Prepared {
        shape,
        model,
        tab,
        observer,
        m0,
        tracked,
    })
}

/// Output times of a scene: every multiple of `every` up to `end`, and the snapshots.
pub fn output_times(scene: &Resolved) -> Vec<f64> {
    let n_samples = (scene.end / scene.every + 1e-9).floor() as usize;
    let mut times: Vec<f64> = (1..=n_samples).map(|k| k as f64 * scene.every).collect();
    times.extend(scene.snapshots.iter().copied());
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * scene.end);
    // The end is always integrated to; an output time within rounding of it (e.g. 110
    // times end/110) would leave a step of 1e-15 before the end, which the step control
    // rejects.
    times.retain(|&t| t < scene.end * (1.0 - 1e-9));
    times
}

/// Whether `t` is a sampling time (a multiple of `every`, or the end).
fn is_sample_time(scene: &Resolved, t: f64) -> bool {
    let k = (t / scene.every).round();
    (t - k * scene.every).abs() < 1e-9 * scene.end.max(1.0) || (t - scene.end).abs() < 1e-12
}

/// The observables of a checkpoint, with its measures and the limit points of its control
/// vertices.
fn observe_checkpoint(
    tab: &Tabulation,
    surface: &LoopSurface,
    observer: &mut Observer,
    cp: &Checkpoint,
) -> (Observables, Measures, Vec<Point>) {
    let m = Measures::compute(tab, &cp.state.positions);
    let lp = surface.limit().positions(&cp.state.positions);
    let o = observer.sample(
        cp.time,
        &m,
        &lp,
        &cp.evaluation.energies,
        cp.evaluation.max_sliding,
    );
    (o, m, lp)
}

/// What [`simulate`] returns: the samples (at `t = 0` and every output time), the step
/// counters and the wall time.
#[derive(Clone, Debug, Serialize)]
pub struct Simulated {
    pub samples: Vec<Observables>,
    pub steps: StepStats,
    pub wall_s: f64,
}

/// Integrates a resolved scene without writing anything: the observables at `t = 0` and at
/// every multiple of `every` (snapshot times are stepped to but not sampled). `progress`
/// receives each sample.
pub fn simulate(
    scene: &Resolved,
    progress: &mut dyn FnMut(&Observables),
) -> Result<Simulated, SceneError> {
    let wall = Instant::now();
    let Prepared {
        shape,
        model,
        tab,
        mut observer,
        ..
    } = prepare(scene)?;
    let state = model.initial_state(&shape.control);
    let times = output_times(scene);
    let mut samples = Vec::new();
    let (_, steps) = integrate(
        &model,
        state,
        0.0,
        scene.end,
        &times,
        &scene.steps,
        |cp: &Checkpoint| {
            if cp.output && (cp.time == 0.0 || is_sample_time(scene, cp.time)) {
                let (o, _, _) = observe_checkpoint(&tab, &shape.surface, &mut observer, cp);
                progress(&o);
                samples.push(o);
            }
            true
        },
    )?;
    Ok(Simulated {
        samples,
        steps,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// Progress of a run, passed to the caller at every sample.
#[derive(Clone, Debug)]
pub struct Progress<'a> {
    /// Current time (t*).
    pub time: f64,
    /// End time (t*).
    pub end: f64,
    /// A plain log line describing the sample.
    pub line: &'a str,
}

/// Runs a resolved scene, writing into `out` (created if missing). `log` receives the
/// progress at every output sample. On a failed run the time series so far and a summary with the
/// error are written before the error is returned. A checkpoint (`checkpoint.json`) is
/// rewritten at every sample, from which [`resume`] continues an interrupted run.
pub fn run(
    scene: &Resolved,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, SceneError> {
    run_from(scene, out, None, log)
}

/// Continues the run of `scene` in `out` from its `checkpoint.json`: the time series and
/// marker files are cut back to the checkpoint time and appended to. The scene must be the
/// one of the checkpoint except for `[time] end` (so a finished run can also be extended).
pub fn resume(
    scene: &Resolved,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, SceneError> {
    let saved = RunCheckpoint::load(&out.join(CHECKPOINT_FILE), scene)?;
    run_from(scene, out, Some(saved), log)
}

/// Name of the checkpoint file in a run's output directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

/// Version of the checkpoint format (a checkpoint of another version is refused).
const CHECKPOINT_VERSION: u32 = 1;

/// How far the checkpoint at `path` got: its time (t*) and the wall seconds spent up to it
/// (over all sessions); `None` without a readable checkpoint of this format version. What
/// `rbcflow list` shows of a partial case: a checkpoint is checked against its scene only
/// when the run resumes from it.
pub fn checkpoint_progress(path: &Path) -> Option<(f64, f64)> {
    #[derive(serde::Deserialize)]
    struct Head {
        version: u32,
        time: f64,
        wall_s: f64,
    }
    let text = std::fs::read_to_string(path).ok()?;
    let head: Head = serde_json::from_str(&text).ok()?;
    (head.version == CHECKPOINT_VERSION && head.time.is_finite())
        .then_some((head.time, head.wall_s))
}

/// Everything a run carries from sample to sample.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
struct RunCheckpoint {
    version: u32,
    /// The resolved scene with `end` removed (what must match on resume).
    scene: serde_json::Value,
    time: f64,
    positions: Vec<Point>,
    bilayer_reference: Option<Vec<Point>>,
    resume: Resume,
    /// Wall seconds spent up to this checkpoint (over all sessions).
    wall_s: f64,
    observer: Observer,
    bilayer: MarkersState,
    samples: Vec<Observables>,
    marker_xy: [Vec<(f64, f64)>; 3],
    bilayer_xy: [Vec<(f64, f64)>; 3],
    snap_index: usize,
}

/// The part of a scene a checkpoint must match: all of it but the end time.
fn scene_key(scene: &Resolved) -> Result<serde_json::Value, SceneError> {
    let mut v = serde_json::to_value(scene)?;
    if let Some(m) = v.as_object_mut() {
        m.remove("end");
    }
    Ok(v)
}

impl RunCheckpoint {
    fn load(path: &Path, scene: &Resolved) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        let bad = |why: String| SceneError::Resume {
            path: path.display().to_string(),
            why,
        };
        let c: RunCheckpoint =
            serde_json::from_str(&text).map_err(|e| bad(format!("unreadable: {e}")))?;
        if c.version != CHECKPOINT_VERSION {
            return Err(bad(format!(
                "format version {} (this build reads {CHECKPOINT_VERSION})",
                c.version
            )));
        }
        let key = scene_key(scene)?;
        if c.scene != key {
            let differing: Vec<String> = match (c.scene.as_object(), key.as_object()) {
                (Some(a), Some(b)) => b
                    .iter()
                    .filter(|(k, v)| a.get(*k) != Some(*v))
                    .map(|(k, _)| k.clone())
                    .collect(),
                _ => vec!["(whole scene)".into()],
            };
            return Err(bad(format!(
                "it belongs to another scene (differing: {}); only [time] end may change",
                differing.join(", ")
            )));
        }
        if c.time >= scene.end * (1.0 - 1e-12) {
            return Err(bad(format!(
                "nothing to continue: the checkpoint is at t* = {} and the scene ends at {}",
                c.time, scene.end
            )));
        }
        Ok(c)
    }

    /// Takes the state of the accepted step `cp` (and the bilayer markers advanced to it).
    fn record(&mut self, cp: &Checkpoint, bilayer: &LayerMarkers, wall_s: f64) {
        self.time = cp.time;
        self.positions.clone_from(&cp.state.positions);
        self.bilayer_reference
            .clone_from(&cp.state.bilayer_reference);
        self.resume.next_step = cp.next_step;
        self.resume.stats = *cp.stats;
        self.wall_s = wall_s;
        self.bilayer = bilayer.state().clone();
    }

    /// Written to a temporary file and renamed, so that an interruption never leaves a
    /// truncated checkpoint.
    fn save(&self, path: &Path) -> Result<(), SceneError> {
        let tmp = path.with_extension("json.tmp");
        let written = serde_json::to_vec(self)
            .map_err(std::io::Error::other)
            .and_then(|bytes| std::fs::write(&tmp, bytes));
        if let Err(e) = written {
            // A full disk: the previous checkpoint stays as it was.
            let _ = std::fs::remove_file(&tmp);
            return Err(io_err(&tmp)(e));
        }
        std::fs::rename(&tmp, path).map_err(io_err(path))
    }
}

/// Opens a CSV for appending after cutting it back to its header and the rows with
/// `t <= time` (first column), or creates it with `header` when `time` is `None`.
fn open_csv(path: &Path, header: &str, time: Option<f64>) -> Result<BufWriter<File>, SceneError> {
    let Some(t_max) = time else {
        let mut f = BufWriter::new(File::create(path).map_err(io_err(path))?);
        writeln!(f, "{header}").map_err(io_err(path))?;
        return Ok(f);
    };
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let mut kept = String::new();
    for (i, line) in text.lines().enumerate() {
        let keep = i == 0
            || line
                .split(',')
                .next()
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|t| t <= t_max * (1.0 + 1e-12));
        if keep {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    std::fs::write(path, kept).map_err(io_err(path))?;
    let f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(io_err(path))?;
    Ok(BufWriter::new(f))
}

fn run_from(
    scene: &Resolved,
    out: &Path,
    saved: Option<RunCheckpoint>,
    log: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, SceneError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let wall = Instant::now();
    let Prepared {
        shape,
        model,
        tab,
        observer,
        m0,
        tracked,
    } = prepare(scene)?;
    let reference_areas = nodal_areas(model.quadrature(), model.reference())
        .map_err(crate::model::ModelError::from)?;
    let c0 = Point::new(m0.centroid[0], m0.centroid[1], m0.centroid[2]);
    let markers = marker_vertices(&shape.surface.limit().positions(&shape.control), &c0);
    let key = scene_key(scene)?;
    let resumed_at = saved.as_ref().map(|c| c.time);
    // The state carried from sample to sample, fresh or from the checkpoint. The bilayer
    // markers are the same material points as the vertex markers, moving with v_BL (on the
    // capsule this is the mesh velocity, so they coincide up to the tracer's O(h^2)).
    let (t0, state, resume_info, mut ck) = match saved {
        Some(c) => {
            let state = State {
                positions: c.positions.clone(),
                bilayer_reference: c.bilayer_reference.clone(),
            };
            (c.time, state, Some(c.resume), c)
        }
        None => {
            let state = model.initial_state(&shape.control);
            let ck = RunCheckpoint {
                version: CHECKPOINT_VERSION,
                scene: key,
                time: 0.0,
                positions: Vec::new(),
                bilayer_reference: None,
                resume: Resume {
                    next_step: scene.steps.initial_step,
                    stats: StepStats::default(),
                    area0: m0.area,
                    volume0: m0.volume,
                },
                wall_s: 0.0,
                observer,
                bilayer: LayerMarkers::at_vertices(shape.surface.mesh(), &markers)
                    .state()
                    .clone(),
                samples: Vec::new(),
                marker_xy: Default::default(),
                bilayer_xy: Default::default(),
                snap_index: 0,
            };
            (0.0, state, None, ck)
        }
    };
    let wall_before = ck.wall_s;
    let mut bilayer = LayerMarkers::from_state(shape.surface.mesh(), ck.bilayer.clone());
    let checkpoint_path = out.join(CHECKPOINT_FILE);
    let markers_path = out.join("markers.csv");
    let markers_header = format!(
        "t [t*],{},{}",
        (0..3)
            .map(|k| format!("m{k}_x [R],m{k}_y [R],m{k}_z [R]"))
            .collect::<Vec<_>>()
            .join(","),
        (0..3)
            .map(|k| format!("b{k}_x [R],b{k}_y [R],b{k}_z [R]"))
            .collect::<Vec<_>>()
            .join(",")
    );
    let mut markers_csv = open_csv(&markers_path, &markers_header, resumed_at)?;
    let csv_path = out.join("timeseries.csv");
    let header: Vec<String> = COLUMNS.iter().map(|(n, u)| format!("{n} [{u}]")).collect();
    let mut csv = open_csv(&csv_path, &header.join(","), resumed_at)?;

    let times: Vec<f64> = output_times(scene)
        .into_iter()
        .filter(|&t| t > t0 * (1.0 + 1e-12))
        .collect();
    let is_sample = |t: f64| is_sample_time(scene, t);
    let mut failure: Option<SceneError> = None;
    let surface = shape.surface.clone();
    let result = integrate_resumed(
        &model,
        state,
        t0,
        scene.end,
        &times,
        &scene.steps,
        resume_info,
        |cp: &Checkpoint| {
            let t = cp.time;
            bilayer.advance(
                &surface,
                t,
                &cp.state.positions,
                &cp.evaluation.bilayer_velocity,
            );
            // A stop requested by a signal: the state of this accepted step is the
            // checkpoint (an output time's samples are then taken again on resume).
            if let Some(signal) = crate::interrupt::requested() {
                if Some(t) != resumed_at {
                    ck.record(cp, &bilayer, wall_before + wall.elapsed().as_secs_f64());
                    if let Err(e) = ck.save(&checkpoint_path) {
                        failure = Some(e);
                        return false;
                    }
                }
                failure = Some(SceneError::Interrupted {
                    signal,
                    time: t,
                    checkpoint: checkpoint_path.display().to_string(),
                });
                return false;
            }
            // Not an output time, or the resumed checkpoint itself (already written).
            if !cp.output || Some(t) == resumed_at {
                return true;
            }
            if is_sample(t) || t == 0.0 {
                let (o, m, lp) = observe_checkpoint(&tab, &surface, &mut ck.observer, cp);
                let c = Point::new(m.centroid[0], m.centroid[1], m.centroid[2]);
                let mut mrow = vec![format!("{t:.10e}")];
                for (k, &i) in markers.iter().enumerate() {
                    let d = lp[i] - c;
                    ck.marker_xy[k].push((d.x, d.y));
                    mrow.extend(
                        [lp[i].x, lp[i].y, lp[i].z]
                            .iter()
                            .map(|v| format!("{v:.10e}")),
                    );
                }
                for (k, p) in bilayer
                    .positions(&surface, &cp.state.positions)
                    .iter()
                    .enumerate()
                {
                    let p = p.unwrap_or(Point::repeat(f64::NAN));
                    let d = p - c;
                    ck.bilayer_xy[k].push((d.x, d.y));
                    mrow.extend([p.x, p.y, p.z].iter().map(|v| format!("{v:.10e}")));
                }
                if let Err(e) =
                    writeln!(markers_csv, "{}", mrow.join(",")).and_then(|_| markers_csv.flush())
                {
                    failure = Some(io_err(&markers_path)(e));
                    return false;
                }
                let row: Vec<String> = o.values().iter().map(|v| format!("{v:.10e}")).collect();
                if let Err(e) = writeln!(csv, "{}", row.join(",")).and_then(|_| csv.flush()) {
                    failure = Some(io_err(&csv_path)(e));
                    return false;
                }
                let line = format!(
                    "t* = {t:.4}  steps {} (+{} rejected)  h = {:.3e}  D = {:.4}  theta/pi = {:.4}  dV/V = {:.2e}  dA/A = {:.2e}  E = {:.5e}",
                    cp.stats.accepted,
                    cp.stats.rejected,
                    cp.stats.last_step,
                    o.taylor,
                    o.theta_over_pi,
                    o.volume_drift,
                    o.area_drift,
                    o.energy
                );
                log(&Progress {
                    time: t,
                    end: scene.end,
                    line: &line,
                });
                ck.samples.push(o);
            }
            while ck.snap_index < scene.snapshots.len()
                && scene.snapshots[ck.snap_index] <= t + 1e-9 * scene.end.max(1.0)
            {
                let p = out.join(format!("snapshot_{:03}.vtu", ck.snap_index));
                if let Err(e) = write_snapshot(
                    &p,
                    &surface,
                    &model,
                    cp.state,
                    cp.evaluation,
                    &reference_areas,
                    scene.refine,
                    t,
                ) {
                    failure = Some(e);
                    return false;
                }
                ck.snap_index += 1;
            }
            ck.record(cp, &bilayer, wall_before + wall.elapsed().as_secs_f64());
            if let Err(e) = ck.save(&checkpoint_path) {
                failure = Some(e);
                return false;
            }
            true
        },
    );
    let wall_s = wall_before + wall.elapsed().as_secs_f64();
    let (stats, error) = match &result {
        Ok((_, s)) => (*s, failure.as_ref().map(|e| e.to_string())),
        Err(e) => (ck.resume.stats, Some(e.to_string())),
    };
    let samples = std::mem::take(&mut ck.samples);
    let ts: Vec<f64> = samples.iter().map(|o| o.t).collect();
    let th: Vec<f64> = samples.iter().map(|o| o.theta_over_pi).collect();
    let classification = classify(&ts, &th, flow_rate(&scene.flow));
    let marker_frequency = [0, 1, 2].map(|k| rotation_frequency(&ts, &ck.marker_xy[k]));
    let bilayer_marker_frequency = [0, 1, 2].map(|k| rotation_frequency(&ts, &ck.bilayer_xy[k]));
    let bilayer_marker_errors = bilayer.errors();
    let volume_drift = samples
        .iter()
        .map(|o| o.volume_drift.abs())
        .fold(0.0, f64::max);
    let area_drift = samples
        .iter()
        .map(|o| o.area_drift.abs())
        .fold(0.0, f64::max);
    let summary = RunSummary {
        steps: stats,
        wall_s,
        volume_drift,
        area_drift,
        final_observables: samples.last().copied(),
        classification,
        seconds_per_step: if stats.accepted > 0 {
            wall_s / stats.accepted as f64
        } else {
            f64::NAN
        },
        tracked_axis: tracked,
        markers,
        marker_frequency,
        bilayer_marker_frequency,
        bilayer_marker_errors: bilayer_marker_errors.clone(),
        resumed_at,
        error,
        samples: Vec::new(),
    };
    let json_path = out.join("summary.json");
    let doc = json!({
        "parameters": scene,
        "final": summary.final_observables,
        "regime": summary.classification.regime,
        "frequency": summary.classification.frequency,
        "classification": summary.classification,
        "steps": summary.steps,
        "wall_s": wall_s,
        "seconds_per_step": summary.seconds_per_step,
        "volume_drift": volume_drift,
        "area_drift": area_drift,
        "tracked_axis": tracked,
        "markers": markers,
        "marker_frequency": marker_frequency,
        "bilayer_marker_frequency": bilayer_marker_frequency,
        // How the two frequencies above were measured (`observe::rotation_frequency`);
        // absent in summaries written before 2026-12-24, which measured the advance over
        // the window.
        "marker_frequency_method": "whole-turns",
        "bilayer_marker_errors": bilayer_marker_errors,
        "resumed_at": resumed_at,
        "control_points": shape.surface.n_control_points(),
        "error": summary.error,
    });
    let bytes = serde_json::to_vec_pretty(&doc)?;
    std::fs::write(&json_path, bytes).map_err(io_err(&json_path))?;
    if let Some(e) = failure {
        return Err(e);
    }
    result?;
    Ok(RunSummary { samples, ..summary })
}
