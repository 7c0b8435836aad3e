//! How many threads the parts of a run that split over the cores may use:
//! the searches of the exact solution and of consolidation, the exactness
//! checks and the evaluation. (The walk is one agent; it never splits.)
//!
//! Every result is the same whatever the number: goals are split into
//! contiguous runs, and what the threads add up is added exactly. So the
//! setting is process-wide, like a thread pool's size, rather than an
//! argument threaded through every call; [`for_each_job`] narrows it for
//! the threads it runs whole jobs on.

use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// 0: every core the system gives the process.
static MAX_THREADS: AtomicUsize = AtomicUsize::new(0);

/// Uses at most `n` threads from now on; 0 means every core (the default).
pub fn set_max_threads(n: usize) {
    MAX_THREADS.store(n, Ordering::Relaxed);
}

thread_local! {
    /// This thread's own bound, set by [`for_each_job`] (0: none).
    static THREAD_MAX: Cell<usize> = const { Cell::new(0) };
}

/// The most threads a split part of a run uses: [`set_max_threads`]'s
/// number, or the cores the system gives the process; on a thread of
/// [`for_each_job`], that thread's share.
pub fn max_threads() -> usize {
    match THREAD_MAX.with(Cell::get) {
        0 => match MAX_THREADS.load(Ordering::Relaxed) {
            0 => cores(),
            n => n,
        },
        n => n,
    }
}

/// `job(i)` for each `i` in `0..jobs`, done by up to `workers` threads at
/// once (each takes the next job not yet started), with each thread's split
/// parts ([`max_threads`]) given its share of the threads; `each` is called
/// on this thread with every result, in job order, as soon as it and the
/// ones before it are done (so only the few finished out of order wait in
/// memory). When `each` returns `false`, no further job starts and no
/// further result is passed on. For independent jobs, such as whole
/// learning runs: a job's result does not depend on which thread ran it, so
/// neither does anything `each` makes of them.
///
/// # Examples
/// ```
/// let mut squares = Vec::new();
/// asad::threads::for_each_job(5, 2, |i| i * i, |s| {
///     squares.push(s);
///     true
/// });
/// assert_eq!(squares, vec![0, 1, 4, 9, 16]);
/// ```
///
/// # Panics
/// Passes on a panic of `job` (once the running jobs have finished).
pub fn for_each_job<T: Send>(
    jobs: usize,
    workers: usize,
    job: impl Fn(usize) -> T + Sync,
    mut each: impl FnMut(T) -> bool,
) {
    let threads = max_threads();
    let workers = workers.min(threads).min(jobs);
    if workers < 2 {
        for i in 0..jobs {
            if !each(job(i)) {
                return;
            }
        }
        return;
    }
    let share = (threads / workers).max(1);
    let next = AtomicUsize::new(0);
    let (job, next) = (&job, &next);
    std::thread::scope(|scope| {
        let (done, results) = std::sync::mpsc::channel();
        for _ in 0..workers {
            let done = done.clone();
            scope.spawn(move || {
                THREAD_MAX.with(|m| m.set(share));
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= jobs {
                        return;
                    }
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(i)));
                    let failed = result.is_err();
                    if done.send((i, result)).is_err() || failed {
                        return;
                    }
                }
            });
        }
        drop(done);
        let mut early = std::collections::BTreeMap::new();
        let (mut due, mut going) = (0, true);
        // Ends when every worker has returned.
        for (i, result) in results {
            early.insert(i, result);
            while let Some(result) = early.remove(&due) {
                due += 1;
                match result {
                    Ok(t) if going => going = each(t),
                    Ok(_) => {}
                    Err(panic) => {
                        next.store(jobs, Ordering::Relaxed);
                        std::panic::resume_unwind(panic);
                    }
                }
                if !going {
                    next.store(jobs, Ordering::Relaxed);
                }
            }
        }
    });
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

    /// Results come in order however long each job takes, and each
    /// worker's split parts get its share of the threads.
    #[test]
    fn jobs_come_back_in_order_with_each_thread_its_share() {
        // This thread's bound, not the process's: tests run side by side.
        THREAD_MAX.with(|m| m.set(4));
        let run = |workers: usize, stop_after: usize| {
            let mut out = Vec::new();
            for_each_job(
                9,
                workers,
                |i| {
                    std::thread::sleep(std::time::Duration::from_millis(((9 - i) % 3 * 5) as u64));
                    (i, max_threads())
                },
                |r| {
                    out.push(r);
                    out.len() < stop_after
                },
            );
            out
        };
        assert_eq!(run(2, 9), (0..9).map(|i| (i, 2)).collect::<Vec<_>>());
        // One worker: the jobs run here, with every thread for their parts.
        assert_eq!(run(1, 9), (0..9).map(|i| (i, 4)).collect::<Vec<_>>());
        // Stopped: nothing after the result that said so.
        assert_eq!(run(2, 4), (0..4).map(|i| (i, 2)).collect::<Vec<_>>());
        assert_eq!(run(1, 4), (0..4).map(|i| (i, 4)).collect::<Vec<_>>());
        THREAD_MAX.with(|m| m.set(0));
    }

    #[test]
    fn a_panicking_job_panics_the_caller() {
        let r = std::panic::catch_unwind(|| {
            for_each_job(6, 2, |i| assert!(i != 3, "job 3"), |()| true);
        });
        assert!(r.is_err());
    }
}
