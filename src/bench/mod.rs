//! Measurements behind `rbcflow bench`: each returns plain records, the CLI prints them.

pub mod stokes;

/// Peak resident memory of this process in MiB (Linux `VmHWM`), if available.
pub fn peak_mem_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
