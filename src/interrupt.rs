//! Stopping a run cleanly on SIGINT or SIGTERM (Ctrl-C, `kill`, Slurm's preemption and
//! time limit): the binary calls [`install`]; the scene runner polls [`requested`] after
//! every accepted step, writes its checkpoint and stops ([`crate::scene::SceneError::Interrupted`]);
//! the pipeline starts no further case. A second signal of the same kind ends the process
//! at once (exit 128 + signal). Library users that never call [`install`] see no change.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The signal received (0: none).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);
static INSTALLED: AtomicBool = AtomicBool::new(false);

/// The flag the handlers set, shared with signal-hook.
fn flag() -> &'static Arc<AtomicUsize> {
    static FLAG: std::sync::OnceLock<Arc<AtomicUsize>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicUsize::new(0)))
}

/// Installs the handlers of SIGINT and SIGTERM (idempotent).
pub fn install() -> std::io::Result<()> {
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    use signal_hook::consts::{SIGINT, SIGTERM};
    for sig in [SIGINT, SIGTERM] {
        // Order matters: the conditional shutdown sees the flag as it was before this
        // signal, so only a second signal ends the process.
        let armed = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))?;
        signal_hook::flag::register(sig, armed)?;
        signal_hook::flag::register_usize(sig, Arc::clone(flag()), sig as usize)?;
    }
    Ok(())
}

/// The signal that asked the process to stop, if any.
pub fn requested() -> Option<i32> {
    let s = flag()
        .load(Ordering::Relaxed)
        .max(SIGNAL.load(Ordering::Relaxed));
    (s != 0).then_some(s as i32)
}

/// Requests a stop as if `signal` had been received (tests; a caller's own stop button).
pub fn request(signal: i32) {
    SIGNAL.store(signal.max(1) as usize, Ordering::Relaxed);
}

/// The signal's name, for messages.
pub fn name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}
