//! The content-addressed cache of case results.
//!
//! ```text
//! <root>/cases/<key20>/case.json     the resolved case and the full key text (written first)
//!                      scene.toml    the scene as run (`rbcflow scene scene.toml` reruns it)
//!                      run/          the runner's outputs (timeseries.csv, markers.csv,
//!                                    summary.json, checkpoint.json, snapshots)
//!                      complete.json the manifest: every output file with its size and
//!                                    SHA-256; written last, atomically (temporary + rename)
//!                      lock          the pid of the process computing the case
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
use crate::scene::{Progress, SceneError};

/// The manifest of a complete entry.
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    #[error("cache {path}: {message}")]
    Io { path: String, message: String },
    #[error("case {case}: {source}")]
    Run {
        case: String,
        #[source]
        source: SceneError,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> CacheError + '_ {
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

const MANIFEST: &str = "complete.json";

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
    let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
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

    /// Deletes the entry of `case` (a corrupt one, or on `--force`).
    pub fn remove(&self, case: &CaseDef) -> Result<(), CacheError> {
        let dir = self.entry(case);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        Ok(())
    }

    /// Computes `case` into its entry (resuming from a checkpoint if one exists), under the
    /// entry's lock, and writes the manifest. Another process holding the lock is waited
    /// for; a lock whose process is gone is taken over.
    pub fn compute(
        &self,
        case: &CaseDef,
        log: &mut dyn FnMut(&Progress),
    ) -> Result<Manifest, CacheError> {
        let dir = self.entry(case);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let _lock = Lock::acquire(&dir.join("lock"))?;
        // The holder of a lock we waited for may have finished it.
        if let Status::Complete(m) = self.status(case) {
            return Ok(m);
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

/// An exclusive lock file holding the owner's pid; removed on drop.
struct Lock {
    path: PathBuf,
}

impl Lock {
    fn acquire(path: &Path) -> Result<Self, CacheError> {
        let mut announced = false;
        loop {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}", std::process::id()).map_err(io(path))?;
                    return Ok(Self {
                        path: path.to_path_buf(),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let owner = std::fs::read_to_string(path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    let alive = owner.is_some_and(|pid| {
                        pid != std::process::id() && Path::new(&format!("/proc/{pid}")).exists()
                    });
                    if !alive {
                        // The owner is gone (killed): its checkpoint is resumed.
                        eprintln!(
                            "note: {}: stale lock of pid {owner:?} removed",
                            path.display()
                        );
                        let _ = std::fs::remove_file(path);
                        continue;
                    }
                    if !announced {
                        eprintln!(
                            "note: {} is held by pid {}; waiting",
                            path.display(),
                            owner.unwrap_or(0)
                        );
                        announced = true;
                    }
                    std::thread::sleep(std::time::Duration::from_secs(2));
                }
                Err(e) => return Err(io(path)(e)),
            }
        }
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
