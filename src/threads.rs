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

/// `work` of each contiguous run of `0..items`, in order, the runs done by
/// as many threads as the goals of a table of `items` rows get: one run, on
/// this thread, below 512 items; otherwise up to [`max_threads`], each
/// with at least 256 items. The caller combines what the runs give, so a
/// result that adds up exactly is the same for any number of threads.
///
/// # Examples
/// ```
/// let parts = asad::threads::map_runs(10_000, |run| run.map(|i| i as u64).sum::<u64>());
/// assert_eq!(parts.iter().sum::<u64>(), 9_999 * 10_000 / 2);
/// assert_eq!(asad::threads::map_runs(3, |run| run.len()), vec![3]); // small: one run
/// ```
///
/// # Panics
/// Passes on a panic of `work`.
pub fn map_runs<T: Send>(items: usize, work: impl Fn(std::ops::Range<usize>) -> T + Sync) -> Vec<T> {
    let threads = for_goals(items);
    if threads < 2 {
        return vec![work(0..items)];
    }
    let per = items.div_ceil(threads);
    let work = &work;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..items)
            .step_by(per)
            .map(|first| scope.spawn(move || work(first..(first + per).min(items))))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    })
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
