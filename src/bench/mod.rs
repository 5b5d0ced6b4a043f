//! Benchmarks run by `rbcflow bench ...`: each returns one JSON record per measured part
//! (the command line prints them, one per line). Timings are medians over a few repeats of
//! one evaluation or solve; accuracy fields come from the same run.

pub mod membrane;

use std::time::Instant;

/// Median wall time (seconds) of `repeats` runs of `f` (its last result is returned).
pub(crate) fn median_time<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(repeats.max(1));
    let mut out = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        out = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(|a, b| a.total_cmp(b));
    (times[times.len() / 2], out.expect("at least one run"))
}
