//! An exclusive advisory lock on a file (`flock`), shared by the pipeline's case entries
//! and the quasi-sphere cache: released by the kernel when the holder exits in any way
//! (SIGKILL included), so no lock is ever stale. The file holds the holder's host and pid,
//! for messages; it is never removed (removing a locked file would let a second process
//! lock a new one). On a shared file system the lock works where the file system supports
//! `flock` (NFS v4, Lustre mounted with `flock`, BeeGFS, GPFS).

use std::io::Write;
use std::path::Path;

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockError {
    Io(std::io::Error),
    /// A stop was requested ([`crate::interrupt`]) while waiting; the signal number.
    Interrupted(i32),
}

/// A held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct FileLock {
    _file: std::fs::File,
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "?".into())
}

impl FileLock {
    /// Takes the lock on `path` (created if missing), waiting for another holder when
    /// `wait` (polling every 0.5 s for a stop request, and saying once on stderr who holds
    /// it), else returning `None` when it is held.
    pub fn acquire(path: &Path, wait: bool) -> Result<Option<Self>, LockError> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(LockError::Io)?;
        let mut announced = false;
        loop {
            match file.try_lock() {
                Ok(()) => {
                    let mut f = &file;
                    let text = format!("{} {}\n", host_name(), std::process::id());
                    f.set_len(0)
                        .and_then(|_| f.write_all(text.as_bytes()))
                        .map_err(LockError::Io)?;
                    return Ok(Some(Self { _file: file }));
                }
                Err(std::fs::TryLockError::WouldBlock) => {
                    if !wait {
                        return Ok(None);
                    }
                    if let Some(signal) = crate::interrupt::requested() {
                        return Err(LockError::Interrupted(signal));
                    }
                    if !announced {
                        let owner = std::fs::read_to_string(path).unwrap_or_default();
                        eprintln!(
                            "note: {} is held by {} (host pid); waiting",
                            path.display(),
                            owner.trim()
                        );
                        announced = true;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(500));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(LockError::Io(e)),
            }
        }
    }
}
