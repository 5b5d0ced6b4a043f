//! A store of results beside the code: the cache entries of the pipeline's cases, copied
//! into a directory that is kept under version control (`results/` in the repository), so
//! that what a machine computed survives it.
//!
//! Why: the cache ([`super::cache`]) lives outside the work tree, on the machine. The
//! paper profile is days of runs on two cores, more than one working session on one
//! machine; a machine that is replaced takes its cache with it (that happened once, and
//! took ~30 h of runs with it). `rbcflow archive --to results` copies a profile's entries
//! here; `--store results` on `run`, `list`, `figures`, `check` and `case` brings the
//! missing ones back into the cache before anything else happens, where they are then
//! ordinary entries: verified, resumed, used.
//!
//! ```text
//! <store>/cases/<key20>/case.json     as in the cache
//!                       scene.toml
//!                       run/          the outputs, without the .vtu display copies of the
//!                                     snapshots (the snapshot_NNN.json hold the same state)
//!                                     and, for a complete entry, without checkpoint.json
//!                       complete.json a complete entry's manifest, listing the kept files
//! ```
//!
//! A partial entry (a case stopped before its end) keeps its checkpoint and no manifest:
//! imported, it resumes from where it stopped. The checkpoint is copied first, so the
//! other outputs copied after it are at least as far along (resuming cuts them back to the
//! checkpoint's time). Import never overwrites an entry of the cache that is complete; a
//! partial one with its own checkpoint (this machine's, and newer than a stored partial)
//! is replaced by a complete stored entry only.
//! Both directions take the cache entry's lock.

use std::path::{Path, PathBuf};

use super::cache::{io, write_atomic, Cache, CacheError, FileEntry, Manifest, Status, MANIFEST};
use super::case::CaseDef;

/// A directory of archived cache entries (module documentation).
#[derive(Clone, Debug)]
pub struct Store {
    pub root: PathBuf,
}

/// What [`Store::export`] or [`Store::import`] did with one case.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Transfer {
    /// A complete entry copied, with its bytes.
    Complete(u64),
    /// A partial entry (with its checkpoint) copied, with its bytes.
    Partial(u64),
    /// The destination already holds this (or a newer) state.
    Unchanged,
    /// The source has nothing for this case.
    Nothing,
}

/// Whether `name` (a file of `run/`) goes into the store for an entry that is `complete`.
fn kept(name: &str, complete: bool) -> bool {
    let display_copy = name.ends_with(".vtu");
    let temporary = name.contains(".tmp");
    let resume_only = complete && name == crate::scene::CHECKPOINT_FILE;
    !(display_copy || temporary || resume_only)
}

/// A complete entry's manifest as the store keeps it: cut to the kept files.
fn kept_manifest(m: &Manifest) -> Manifest {
    let files: Vec<FileEntry> = m
        .files
        .iter()
        .filter(|f| kept(&f.name, true))
        .cloned()
        .collect();
    Manifest { files, ..m.clone() }
}

/// Copies `from/name` to `to/name` atomically; returns the bytes.
fn copy(from: &Path, to: &Path, name: &str) -> Result<u64, CacheError> {
    let src = from.join(name);
    let bytes = std::fs::read(&src).map_err(io(&src))?;
    write_atomic(&to.join(name), &bytes)?;
    Ok(bytes.len() as u64)
}

/// Copies the entry directory `from` into `to` (created): `case.json`, `scene.toml`, the
/// files of `run/` that `keep` selects (the checkpoint first) and, when given, the
/// manifest (last). Returns the bytes copied.
fn copy_entry(
    from: &Path,
    to: &Path,
    keep: &dyn Fn(&str) -> bool,
    manifest: Option<&Manifest>,
) -> Result<u64, CacheError> {
    let (run_from, run_to) = (from.join("run"), to.join("run"));
    std::fs::create_dir_all(&run_to).map_err(io(&run_to))?;
    // What a previous copy left and this one does not bring is removed (a partial entry
    // superseded by a complete one loses its checkpoint).
    let mut names: Vec<String> = std::fs::read_dir(&run_from)
        .map_err(io(&run_from))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| keep(n))
        .collect();
    names.sort_by_key(|n| (n != crate::scene::CHECKPOINT_FILE, n.clone()));
    for e in std::fs::read_dir(&run_to).map_err(io(&run_to))? {
        let p = e.map_err(io(&run_to))?.path();
        let n = p
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        if !names.contains(&n) {
            std::fs::remove_file(&p).map_err(io(&p))?;
        }
    }
    let _ = std::fs::remove_file(to.join(MANIFEST));
    let mut bytes = copy(from, to, "case.json")? + copy(from, to, "scene.toml")?;
    for n in &names {
        bytes += copy(&run_from, &run_to, n)?;
    }
    if let Some(m) = manifest {
        let text = serde_json::to_vec_pretty(m).expect("a manifest serialises");
        write_atomic(&to.join(MANIFEST), &text)?;
    }
    Ok(bytes)
}

impl Store {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The store read as a cache (same layout; its manifests list only the kept files).
    fn as_cache(&self) -> Cache {
        Cache {
            root: self.root.clone(),
        }
    }

    /// Copies the cache's entry of `case` into the store: a complete entry without its
    /// checkpoint and display copies (its manifest cut to the kept files), a partial one
    /// with its checkpoint. A complete store entry is replaced only by a complete cache
    /// entry with another manifest: the case recomputed (`rbcflow case --force`, or
    /// `run --force`), whose results are the ones to keep; an entry imported from the
    /// store has the store's manifest and is left as it is.
    pub fn export(&self, cache: &Cache, case: &CaseDef) -> Result<Transfer, CacheError> {
        let to = self.as_cache().entry(case);
        let from = cache.entry(case);
        let current = cache.status(case);
        if let Status::Complete(stored) = self.as_cache().status(case) {
            match &current {
                Status::Complete(m) if kept_manifest(m) != stored => {}
                _ => return Ok(Transfer::Unchanged),
            }
        }
        // A running case holds its lock for hours: a partial entry is copied without it
        // (the runner renames each checkpoint into place, and the copy takes the
        // checkpoint first); a complete one no longer changes.
        match current {
            Status::Complete(m) => {
                let m = kept_manifest(&m);
                let bytes = copy_entry(&from, &to, &|n| kept(n, true), Some(&m))?;
                Ok(Transfer::Complete(bytes))
            }
            Status::Partial { checkpoint: true } => {
                let (src, dst) = (
                    from.join("run").join(crate::scene::CHECKPOINT_FILE),
                    to.join("run").join(crate::scene::CHECKPOINT_FILE),
                );
                if std::fs::read(&src)
                    .ok()
                    .is_some_and(|b| std::fs::read(&dst).ok() == Some(b))
                {
                    return Ok(Transfer::Unchanged);
                }
                let bytes = copy_entry(&from, &to, &|n| kept(n, false), None)?;
                Ok(Transfer::Partial(bytes))
            }
            Status::Partial { checkpoint: false } | Status::Missing | Status::Corrupt(_) => {
                Ok(Transfer::Nothing)
            }
        }
    }

    /// Brings the store's entry of `case` into the cache when the cache has no better one
    /// (module documentation), under the cache entry's lock. A store entry that does not
    /// verify is reported and not used.
    pub fn import(&self, cache: &Cache, case: &CaseDef) -> Result<Transfer, CacheError> {
        let stored = self.as_cache().status(case);
        let from = self.as_cache().entry(case);
        let partial = from
            .join("run")
            .join(crate::scene::CHECKPOINT_FILE)
            .exists();
        match &stored {
            Status::Complete(_) => {}
            Status::Partial { checkpoint: true } => {}
            Status::Corrupt(why) => {
                eprintln!("warning: {}: store entry not used ({why})", case.id());
                return Ok(Transfer::Nothing);
            }
            _ => return Ok(Transfer::Nothing),
        }
        let Some(done) = cache.with_entry_lock(case, &mut |cache| {
            let to = cache.entry(case);
            match (cache.status(case), &stored) {
                (Status::Complete(_), _) => Ok(Transfer::Unchanged),
                (_, Status::Complete(m)) => {
                    let bytes = copy_entry(&from, &to, &|n| kept(n, true), Some(m))?;
                    Ok(Transfer::Complete(bytes))
                }
                (Status::Partial { checkpoint: true }, _) => Ok(Transfer::Unchanged),
                (_, _) if partial => {
                    let bytes = copy_entry(&from, &to, &|n| kept(n, false), None)?;
                    Ok(Transfer::Partial(bytes))
                }
                _ => Ok(Transfer::Nothing),
            }
        })?
        else {
            // Another process computes the case in the cache now: its entry is newer.
            return Ok(Transfer::Unchanged);
        };
        Ok(done)
    }
}

/// What moved for a list of cases, for one summary line.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub complete: usize,
    pub partial: usize,
    pub unchanged: usize,
    pub bytes: u64,
}

impl Tally {
    pub fn add(&mut self, t: &Transfer) {
        match t {
            Transfer::Complete(b) => {
                self.complete += 1;
                self.bytes += b;
            }
            Transfer::Partial(b) => {
                self.partial += 1;
                self.bytes += b;
            }
            Transfer::Unchanged => self.unchanged += 1,
            Transfer::Nothing => {}
        }
    }

    /// "3 complete and 1 partial entries (1.2 MB) copied, 5 already there".
    pub fn summary(&self) -> String {
        format!(
            "{} complete and {} partial entr{} ({:.1} MB) copied, {} already there",
            self.complete,
            self.partial,
            if self.complete + self.partial == 1 {
                "y"
            } else {
                "ies"
            },
            self.bytes as f64 / 1e6,
            self.unchanged
        )
    }
}
