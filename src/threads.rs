//! How many threads the parts of a run that split over the cores may use:
//! the searches of the exact solution and of consolidation, the exactness
//! checks and the evaluation. (The walk is one agent; it never splits.)
//!
//! Every result is the same whatever the number: goals are split into
//! contiguous runs, and what the threads add up is added exactly. So the
//! setting is process-wide, like a thread pool's size, rather than an
//! argument threaded through every call.

use std::sync::atomic::{AtomicUsize, Ordering};

/// 0: every core the system gives the process.
static MAX_THREADS: AtomicUsize = AtomicUsize::new(0);

/// Uses at most `n` threads from now on; 0 means every core (the default).
pub fn set_max_threads(n: usize) {
    MAX_THREADS.store(n, Ordering::Relaxed);
}

/// The most threads a split part of a run uses: [`set_max_threads`]'s
/// number, or the cores the system gives the process.
pub fn max_threads() -> usize {
    match MAX_THREADS.load(Ordering::Relaxed) {
        0 => cores(),
        n => n,
    }
}

/// The cores the system gives the process (1 if it cannot tell).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |t| t.get())
}

/// How many threads split `items` independent pieces of work (goals) of a
/// table: small tables stay on one thread (spawning costs more than they do).
pub(crate) fn for_goals(items: usize) -> usize {
    if items < 512 {
        1 // (and no system call to count the cores)
    } else {
        max_threads().min(items / 256).max(1)
    }
}
