//! The content-addressed cache of case results.
//!
//! ```text
//! <root>/cases/<key20>/case.json     the resolved case and the full key text (written first)
//!                      scene.toml    the scene as run (`rbcflow scene scene.toml` reruns it)
//!                      run/          the runner's outputs (timeseries.csv, markers.csv,
//!                                    summary.json, checkpoint.json, snapshots)
//!                      complete.json the manifest: every output file with its size and
//!                                    SHA-256; written last, atomically (temporary + rename)
//!                      lock          locked (flock) by the process computing the case;
//!                                    holds its host and pid
//! ```
//!
//! An entry is used only when its manifest is present, its stored key equals the case's
//! and every listed file has its size and hash ([`Cache::status`]); otherwise it is
//! reported and recomputed. A run killed before its manifest resumes from
//! `run/checkpoint.json` on the next run. A run that stopped on a numerical failure
//! (divergence, step below the minimum) is a result: it is marked complete with
//! `status = "failed"` and its error, and is not rerun unless forced.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::case::CaseDef;
use crate::file_lock::{FileLock, LockError};
use crate::scene::{Progress, SceneError};

/// The manifest of a complete entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub key: String,
    pub case: String,
    /// "finished" or "failed".
    pub status: String,
    pub error: Option<String>,
    pub wall_s: f64,
    pub steps: usize,
    pub files: Vec<FileEntry>,
}

/// One output file of an entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    pub name: String,
    pub bytes: u64,
    pub sha256: String,
}

/// What the cache holds for a case.
#[derive(Clone, Debug)]
pub enum Status {
    Complete(Manifest),
    /// Started, not finished; `checkpoint` when a resumable checkpoint exists.
    Partial {
        checkpoint: bool,
    },
    Missing,
    /// Present but not usable, with why.
    Corrupt(String),
}

/// Errors of the cache: I/O, or a run that could not start (bad scene).
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("stopped by {signal} while waiting for the lock {path}")]
    Interrupted { signal: String, path: String },
    #[error("case {case}: {source}")]
    Run {
        case: String,
        #[source]
        source: SceneError,
    },
}

/// The error of an I/O failure on `path`.
pub(super) fn io(path: &Path) -> impl Fn(std::io::Error) -> CacheError + '_ {
    move |e| CacheError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The cache rooted at a directory.
#[derive(Clone, Debug)]
pub struct Cache {
    pub root: PathBuf,
}

pub(super) const MANIFEST: &str = "complete.json";

fn hash_file(path: &Path) -> std::io::Result<(u64, String)> {
    let bytes = std::fs::read(path)?;
    let h = Sha256::digest(&bytes);
    Ok((
        bytes.len() as u64,
        h.iter().map(|b| format!("{b:02x}")).collect(),
    ))
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CacheError> {
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        // A full disk: `path` keeps its previous content; no partial temporary is left.
        let _ = std::fs::remove_file(&tmp);
        return Err(io(&tmp)(e));
    }
    std::fs::rename(&tmp, path).map_err(io(path))
}

impl Cache {
    /// `dir`, else `$RBCFLOW_CACHE`, else `.rbcflow-cache` (the quasi-sphere references
    /// live there too, [`crate::scene::cache`]).
    pub fn locate(dir: Option<PathBuf>) -> Self {
        Self {
            root: dir.unwrap_or_else(crate::scene::cache::cache_dir),
        }
    }

    /// The entry directory of `case`.
    pub fn entry(&self, case: &CaseDef) -> PathBuf {
        self.root.join("cases").join(case.short_key())
    }

    /// The outputs of `case`.
    pub fn run_dir(&self, case: &CaseDef) -> PathBuf {
        self.entry(case).join("run")
    }

    /// How far a partial run of `case` got: its checkpoint's time (t*) and the wall seconds
    /// spent up to it ([`crate::scene::checkpoint_progress`]).
    pub fn checkpoint_progress(&self, case: &CaseDef) -> Option<(f64, f64)> {
        crate::scene::checkpoint_progress(&self.run_dir(case).join(crate::scene::CHECKPOINT_FILE))
    }

    /// What the cache holds for `case`, verifying a complete entry file by file.
    pub fn status(&self, case: &CaseDef) -> Status {
        let dir = self.entry(case);
        let mpath = dir.join(MANIFEST);
        if !mpath.exists() {
            return if dir.join("run").join(crate::scene::CHECKPOINT_FILE).exists() {
                Status::Partial { checkpoint: true }
            } else if dir.exists() {
                Status::Partial { checkpoint: false }
            } else {
                Status::Missing
            };
        }
        let m: Manifest = match std::fs::read_to_string(&mpath)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        {
            Ok(m) => m,
            Err(e) => {
                return Status::Corrupt(format!("{}: unreadable manifest ({e})", mpath.display()))
            }
        };
        if m.key != case.key {
            return Status::Corrupt(format!(
                "{}: stored key differs from the case's",
                mpath.display()
            ));
        }
        match std::fs::read_to_string(dir.join("case.json")) {
            Ok(t) => match serde_json::from_str::<serde_json::Value>(&t) {
                Ok(v) if v["key_text"].as_str() == Some(case.key_text.as_str()) => {}
                _ => {
                    return Status::Corrupt(format!(
                        "{}: case.json does not hold this case's key",
                        dir.display()
                    ))
                }
            },
            Err(e) => return Status::Corrupt(format!("{}: case.json: {e}", dir.display())),
        }
        for f in &m.files {
            let p = dir.join("run").join(&f.name);
            match hash_file(&p) {
                Ok((bytes, h)) if bytes == f.bytes && h == f.sha256 => {}
                Ok((bytes, _)) => {
                    return Status::Corrupt(format!(
                        "{}: {} bytes or content differ from the manifest ({} bytes)",
                        p.display(),
                        bytes,
                        f.bytes
                    ))
                }
                Err(e) => return Status::Corrupt(format!("{}: {e}", p.display())),
            }
        }
        Status::Complete(m)
    }

    /// Runs `f` under the lock of `case`'s entry (created if needed); `None` when another
    /// process holds the lock (it is computing the case).
    pub(super) fn with_entry_lock<T>(
        &self,
        case: &CaseDef,
        f: &mut dyn FnMut(&Cache) -> Result<T, CacheError>,
    ) -> Result<Option<T>, CacheError> {
        let dir = self.entry(case);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let Some(_lock) = lock_entry(&dir.join(LOCK), false)? else {
            return Ok(None);
        };
        f(self).map(Some)
    }

    /// Deletes what the entry of `case` holds but its lock file (which stays: another
    /// process may be waiting on it). Called under the entry's lock.
    fn clear(&self, case: &CaseDef) -> Result<(), CacheError> {
        let dir = self.entry(case);
        for e in std::fs::read_dir(&dir).map_err(io(&dir))? {
            let p = e.map_err(io(&dir))?.path();
            if p.file_name().is_some_and(|n| n == LOCK) {
                continue;
            }
            let r = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            r.map_err(io(&p))?;
        }
        Ok(())
    }

    /// Computes `case` into its entry (resuming from a checkpoint if one exists) under the
    /// entry's lock, and writes the manifest. A complete entry is returned as it is unless
    /// `force`; a corrupt one, and with `force` a complete or a partial one, is cleared
    /// first, so that a forced case runs from t = 0 and its recorded wall time is of that
    /// run alone (a partial entry's checkpoint carries the wall time of its earlier
    /// segments, pauses included). When
    /// another process holds the lock: with `wait`, waits for it (and then uses its result
    /// if complete); without, returns `Ok(None)` at once.
    pub fn compute(
        &self,
        case: &CaseDef,
        force: bool,
        wait: bool,
        log: &mut dyn FnMut(&Progress),
    ) -> Result<Option<Manifest>, CacheError> {
        let dir = self.entry(case);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let Some(_lock) = lock_entry(&dir.join(LOCK), wait)? else {
            return Ok(None);
        };
        match self.status(case) {
            Status::Complete(m) if !force => return Ok(Some(m)),
            Status::Complete(_) => self.clear(case)?,
            Status::Partial { .. } if force => self.clear(case)?,
            Status::Corrupt(why) => {
                eprintln!(
                    "warning: {}: cache entry not used ({why}); recomputing",
                    case.id()
                );
                self.clear(case)?;
            }
            Status::Partial { .. } | Status::Missing => {}
        }
        let record = serde_json::to_vec_pretty(case).expect("a case serialises");
        write_atomic(&dir.join("case.json"), &record)?;
        write_atomic(&dir.join("scene.toml"), case.scene_toml().as_bytes())?;
        let run = dir.join("run");
        let resumable = run.join(crate::scene::CHECKPOINT_FILE).exists();
        if run.exists() && !resumable {
            std::fs::remove_dir_all(&run).map_err(io(&run))?;
        }
        let outcome = if resumable {
            eprintln!(
                "note: {}: resuming from its checkpoint {}",
                case.id(),
                run.join(crate::scene::CHECKPOINT_FILE).display()
            );
            match crate::scene::resume(&case.resolved, &run, log) {
                Err(SceneError::Resume { path, why }) => {
                    eprintln!(
                        "note: {}: checkpoint {path} not usable ({why}); running from the start",
                        case.id()
                    );
                    std::fs::remove_dir_all(&run).map_err(io(&run))?;
                    crate::scene::run(&case.resolved, &run, log)
                }
                other => other,
            }
        } else {
            crate::scene::run(&case.resolved, &run, log)
        };
        let (status, error, wall_s, steps) = match outcome {
            Ok(s) => ("finished", None, s.wall_s, s.steps.accepted),
            // A numerical failure is a result (the summary records it); anything else (I/O,
            // a model that cannot be built) is not cached.
            Err(SceneError::Sim(e)) => {
                let summary = std::fs::read_to_string(run.join("summary.json")).unwrap_or_default();
                let v: serde_json::Value = serde_json::from_str(&summary).unwrap_or_default();
                (
                    "failed",
                    Some(e.to_string()),
                    v["wall_s"].as_f64().unwrap_or(f64::NAN),
                    v["steps"]["accepted"].as_u64().unwrap_or(0) as usize,
                )
            }
            Err(e) => {
                return Err(CacheError::Run {
                    case: case.id(),
                    source: e,
                })
            }
        };
        let m = self.seal(case, &dir, status, error, wall_s, steps)?;
        Ok(Some(m))
    }

    /// Writes the manifest of the outputs in `dir/run` (last, atomically).
    fn seal(
        &self,
        case: &CaseDef,
        dir: &Path,
        status: &str,
        error: Option<String>,
        wall_s: f64,
        steps: usize,
    ) -> Result<Manifest, CacheError> {
        let run = dir.join("run");
        let mut files = Vec::new();
        let mut names: Vec<String> = std::fs::read_dir(&run)
            .map_err(io(&run))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| !n.contains(".tmp"))
            .collect();
        names.sort();
        for name in names {
            let p = run.join(&name);
            let (bytes, sha256) = hash_file(&p).map_err(io(&p))?;
            files.push(FileEntry {
                name,
                bytes,
                sha256,
            });
        }
        let m = Manifest {
            key: case.key.clone(),
            case: case.id(),
            status: status.into(),
            error,
            wall_s,
            steps,
            files,
        };
        write_atomic(
            &dir.join(MANIFEST),
            &serde_json::to_vec_pretty(&m).expect("serialises"),
        )?;
        Ok(m)
    }
}

/// The name of an entry's lock file ([`crate::file_lock`]).
const LOCK: &str = "lock";

/// Takes the lock of an entry ([`FileLock::acquire`]), as a cache error.
fn lock_entry(path: &Path, wait: bool) -> Result<Option<FileLock>, CacheError> {
    FileLock::acquire(path, wait).map_err(|e| match e {
        LockError::Io(e) => io(path)(e),
        LockError::Interrupted(signal) => CacheError::Interrupted {
            signal: crate::interrupt::name(signal),
            path: path.display().to_string(),
        },
    })
}
