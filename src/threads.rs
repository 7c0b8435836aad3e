//! How many threads the parts of a run that split over the cores may use:
//! the searches of the exact solution and of consolidation, the exactness
//! checks and the evaluation. (The walk is one agent; it never splits.)
//!
//! Every result is the same whatever the number: goals are split into
//! contiguous runs, and what the threads add up is added exactly. So the
//! setting is process-wide, like a thread pool's size, rather than an
//! argument threaded through every call; [`map_jobs`] narrows it for the
//! threads it runs whole jobs on.

use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// 0: every core the system gives the process.
static MAX_THREADS: AtomicUsize = AtomicUsize::new(0);

/// Uses at most `n` threads from now on; 0 means every core (the default).
pub fn set_max_threads(n: usize) {
    MAX_THREADS.store(n, Ordering::Relaxed);
}

thread_local! {
    /// This thread's own bound, set by [`map_jobs`] (0: none).
    static THREAD_MAX: Cell<usize> = const { Cell::new(0) };
}

/// The most threads a split part of a run uses: [`set_max_threads`]'s
/// number, or the cores the system gives the process; on a thread of
/// [`map_jobs`], that thread's share.
pub fn max_threads() -> usize {
    match THREAD_MAX.with(Cell::get) {
        0 => match MAX_THREADS.load(Ordering::Relaxed) {
            0 => cores(),
            n => n,
        },
        n => n,
    }
}

/// `job(i)` for each `i` in `0..jobs`, in order, the jobs done by up to
/// `workers` threads at once (each takes the next job not yet started), and
/// each thread's split parts ([`max_threads`]) given its share of the
/// threads. For independent jobs, such as whole learning runs: a job's
/// result does not depend on which thread ran it, so neither does the
/// result.
///
/// # Examples
/// ```
/// let squares = asad::threads::map_jobs(5, 2, |i| i * i);
/// assert_eq!(squares, vec![0, 1, 4, 9, 16]);
/// ```
///
/// # Panics
/// Passes on a panic of `job`.
pub fn map_jobs<T: Send>(jobs: usize, workers: usize, job: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = max_threads();
    let workers = workers.min(threads).min(jobs);
    if workers < 2 {
        return (0..jobs).map(job).collect();
    }
    let share = (threads / workers).max(1);
    let next = AtomicUsize::new(0);
    let (job, next) = (&job, &next);
    let mut done: Vec<(usize, T)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(move || {
                    THREAD_MAX.with(|m| m.set(share));
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= jobs {
                            return mine;
                        }
                        mine.push((i, job(i)));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    done.sort_unstable_by_key(|&(i, _)| i);
    done.into_iter().map(|(_, t)| t).collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Jobs come back in order however long each takes, and each worker's
    /// split parts get its share of the threads.
    #[test]
    fn jobs_come_back_in_order_with_each_thread_its_share() {
        // This thread's bound, not the process's: tests run side by side.
        THREAD_MAX.with(|m| m.set(4));
        let out = map_jobs(9, 2, |i| {
            std::thread::sleep(std::time::Duration::from_millis(((9 - i) % 3 * 5) as u64));
            (i, max_threads())
        });
        assert_eq!(out, (0..9).map(|i| (i, 2)).collect::<Vec<_>>());
        // One worker: the jobs run here, with every thread for their parts.
        assert_eq!(
            map_jobs(3, 1, |i| (i, max_threads())),
            vec![(0, 4), (1, 4), (2, 4)]
        );
        THREAD_MAX.with(|m| m.set(0));
    }
}
