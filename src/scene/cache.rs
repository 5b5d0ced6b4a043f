//! On-disk cache of relaxed quasi-sphere references (the relaxation costs ~30 s at level 2
//! and ~3 min at level 3, [`crate::model::reference::relax`]).
//!
//! # Key
//!
//! A relaxation is determined by the initial control points and the
//! [`QuasiSphereParams`] (with its symmetry and `C0`), and by the code. The key
//! ([`CacheKey`]) holds the shape spec (kind, axis, level), the number of control points, a
//! 64-bit FNV-1a hash of the bit patterns of the initial control points (so that a change
//! in the shape construction misses), the full parameters, the membrane quadrature when it
//! is not the default one, and [`FORMAT_VERSION`], which must be bumped whenever the
//! relaxation or the file format changes.
//!
//! # Files
//!
//! `<dir>/quasi-sphere-<h>.json`, `h` the FNV-1a hash (16 hex digits) of the key's JSON
//! text; the file holds the full key, the control points and the
//! [`crate::model::QuasiSphereReport`] (serde_json with `float_roundtrip`: every `f64`
//! round-trips bit for bit). On load the stored key must equal the expected one and the
//! points must be finite and as many as the key says; a file that is unreadable, corrupt or
//! mismatching is reported on stderr, never used, and replaced by a new relaxation. The
//! directory is `$RBCFLOW_CACHE` if set, else `.rbcflow-cache/` in the current directory
//! ([`cache_dir`]). A file is written to a temporary name and renamed, so that concurrent
//! runs never read a partial file; a failed write is reported and the run goes on. A
//! relaxation holds the lock `<file>.lock` ([`crate::file_lock`]): a second process that
//! misses the same key waits for it and then loads the file instead of relaxing again.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::SceneError;
use crate::file_lock::{FileLock, LockError};
use crate::membrane::MechanicsParams;
use crate::mesh::Point;
use crate::model::{ModelError, QuasiSphere, QuasiSphereParams, QuasiSphereReport};
use crate::shapes::ShapeSpec;

/// Version of the cached relaxation and file format (part of the key; 2: the axisymmetric
/// relaxation holds the `m = 3` moment too).
pub const FORMAT_VERSION: u32 = 2;

/// Everything that determines a relaxed reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CacheKey {
    pub format: u32,
    pub shape: ShapeSpec,
    pub n_control: usize,
    /// FNV-1a hash of the initial control points' bit patterns (16 hex digits).
    pub initial_hash: String,
    pub params: QuasiSphereParams,
    /// The membrane quadrature of the relaxation when it is not the default one
    /// (`[numerics] membrane_*`); `None`, the default, is left out of the key's text so that
    /// files written before the key had it keep their names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub membrane: Option<MechanicsParams>,
}

impl CacheKey {
    /// The key of the relaxation of `initial` (the control points of `shape`) with
    /// `params`.
    pub fn new(shape: &ShapeSpec, initial: &[Point], params: &QuasiSphereParams) -> Self {
        let bytes: Vec<u8> = initial
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .flat_map(|v| v.to_bits().to_le_bytes())
            .collect();
        Self {
            format: FORMAT_VERSION,
            shape: *shape,
            n_control: initial.len(),
            initial_hash: format!("{:016x}", fnv1a(&bytes)),
            params: *params,
            membrane: None,
        }
    }

    /// The key of the same relaxation with the membrane quadrature `membrane`.
    pub fn with_membrane(self, membrane: MechanicsParams) -> Self {
        Self {
            membrane: (membrane != MechanicsParams::default()).then_some(membrane),
            ..self
        }
    }

    /// File name in the cache directory.
    pub fn file_name(&self) -> String {
        let text = serde_json::to_string(self).expect("the key serialises");
        format!("quasi-sphere-{:016x}.json", fnv1a(text.as_bytes()))
    }
}

/// 64-bit FNV-1a.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A cache file.
#[derive(Serialize, Deserialize)]
struct CacheFile {
    key: CacheKey,
    control: Vec<[f64; 3]>,
    report: QuasiSphereReport,
}

/// What [`load_or_relax`] did.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Read from this file.
    Loaded(PathBuf),
    /// Relaxed anew because of `reason` (no file, or why the file was not used); `saved`
    /// tells whether it was written.
    Relaxed {
        path: PathBuf,
        reason: String,
        saved: bool,
    },
}

/// The cache directory: `$RBCFLOW_CACHE` if set (and not empty), else `.rbcflow-cache`
/// in the current directory.
pub fn cache_dir() -> PathBuf {
    match std::env::var_os("RBCFLOW_CACHE") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => PathBuf::from(".rbcflow-cache"),
    }
}

/// Reads and checks the file at `path` against `key`; `Err` says why it cannot be used.
fn load(path: &Path, key: &CacheKey) -> Result<QuasiSphere, String> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err("not cached".into()),
        Err(e) => return Err(format!("{} unreadable: {e}", path.display())),
    };
    let file: CacheFile =
        serde_json::from_str(&text).map_err(|e| format!("{} is corrupt: {e}", path.display()))?;
    if file.key != *key {
        return Err(format!(
            "{} has key {} instead of {}",
            path.display(),
            serde_json::to_string(&file.key).unwrap_or_default(),
            serde_json::to_string(key).unwrap_or_default()
        ));
    }
    if file.control.len() != key.n_control
        || file.control.iter().flatten().any(|v| !v.is_finite())
        || file.report.params != key.params
    {
        return Err(format!(
            "{} is inconsistent: {} control points (expected {}), all finite: {}, report parameters match: {}",
            path.display(),
            file.control.len(),
            key.n_control,
            file.control.iter().flatten().all(|v| v.is_finite()),
            file.report.params == key.params
        ));
    }
    Ok(QuasiSphere {
        control: file
            .control
            .iter()
            .map(|p| Point::new(p[0], p[1], p[2]))
            .collect(),
        report: file.report,
    })
}

/// Writes `q` under `key` into `dir` (created if missing), via a temporary file.
fn save(dir: &Path, key: &CacheKey, q: &QuasiSphere) -> Result<PathBuf, SceneError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| SceneError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join(key.file_name());
    let file = CacheFile {
        key: key.clone(),
        control: q.control.iter().map(|p| [p.x, p.y, p.z]).collect(),
        report: q.report.clone(),
    };
    let tmp = dir.join(format!("{}.tmp-{}", key.file_name(), std::process::id()));
    std::fs::write(&tmp, serde_json::to_string(&file)?).map_err(io(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io(&path))?;
    Ok(path)
}

/// The reference of `key` from `dir`, or computed by `relax` and stored there. Logs on
/// stderr whether it was loaded or relaxed (and why, and where it was saved).
pub fn load_or_relax(
    dir: &Path,
    key: &CacheKey,
    relax: impl FnOnce() -> Result<QuasiSphere, ModelError>,
) -> Result<(QuasiSphere, Outcome), SceneError> {
    let path = dir.join(key.file_name());
    let loaded = |q: QuasiSphere, how: &str| {
        eprintln!(
            "reference: quasi-sphere ({:?}, C0 = {}) loaded from {}{how}",
            key.params.symmetry,
            key.params.spontaneous_curvature,
            path.display()
        );
        Ok((q, Outcome::Loaded(path.clone())))
    };
    let reason = match load(&path, key) {
        Ok(q) => return loaded(q, ""),
        Err(reason) => reason,
    };
    if reason != "not cached" {
        eprintln!("reference: cache file not used: {reason}");
    }
    // One relaxation per key: a second process that needs it waits for the first and
    // loads its file (two pipeline jobs starting cases with a new reference used to relax
    // it twice at once, 40 min each at level 2 with the fine quadrature). Without a lock
    // (the directory cannot be written) the run relaxes on its own.
    let _lock = match std::fs::create_dir_all(dir)
        .map_err(LockError::Io)
        .and_then(|_| FileLock::acquire(&dir.join(format!("{}.lock", key.file_name())), true))
    {
        Ok(lock) => lock,
        Err(LockError::Interrupted(signal)) => {
            return Err(SceneError::Stopped {
                signal,
                waiting_for: path.display().to_string(),
            })
        }
        Err(LockError::Io(e)) => {
            eprintln!("reference: no lock on the cache ({e}); relaxing without one");
            None
        }
    };
    if let Ok(q) = load(&path, key) {
        return loaded(q, ", relaxed meanwhile by another process");
    }
    let t = Instant::now();
    let q = relax()?;
    let saved = match save(dir, key, &q) {
        Ok(_) => true,
        Err(e) => {
            eprintln!("reference: could not save the relaxed reference: {e}");
            false
        }
    };
    eprintln!(
        "reference: quasi-sphere ({:?}, C0 = {}) relaxed in {:.1} s ({} stages, {} iterations){}",
        key.params.symmetry,
        key.params.spontaneous_curvature,
        t.elapsed().as_secs_f64(),
        q.report.stages.len(),
        q.report.iterations,
        if saved {
            format!(", saved to {}", path.display())
        } else {
            String::new()
        }
    );
    Ok((
        q,
        Outcome::Relaxed {
            path,
            reason,
            saved,
        },
    ))
}
