//! Times learning steps, per rule, in two regimes:
//! - `fresh`: a new learner explores from nothing for STEPS steps, as
//!   `asad learn WORLD --steps STEPS` does (the table is built as it goes);
//! - `settled`: a learner that has already explored for 400,000 steps (every
//!   state known, few entries still improving) takes STEPS more.
//!
//! `cargo run --release --example step_cost [WORLD] [STEPS] [REPEATS] [RULES] [EXPLORER]`
//!
//! Times are this thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), so that
//! other jobs on a shared machine inflate them less than wall-clock time.
//! Nanoseconds per state-step divide by STEPS × the world's states. RULES is
//! a comma-separated list (default `paper,bellman,forward,both`), EXPLORER
//! defaults to `random`. No consolidation: this times the update rules.
use asad::SeededRng;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spec = args.first().map_or("paper-arm:64", String::as_str);
    let steps: u64 = args.get(1).map_or(60_000, |s| s.parse().unwrap());
    let reps: u64 = args.get(2).map_or(5, |s| s.parse().unwrap());
    let rules: Vec<Rule> = args
        .get(3)
        .map_or("paper,bellman,forward,both", String::as_str)
        .split(',')
        .map(|r| Rule::from_name(r).expect("a rule name"))
        .collect();
    let explorer = args.get(4).map_or(ExplorerKind::Random, |e| {
        ExplorerKind::from_name(e).expect("an explorer name")
    });
    let loaded = asad::world::load(spec).unwrap();
    let w = &*loaded.world;
    let n = w.state_count() as f64;
    println!("{spec}: {n} states, {steps} steps, explorer {explorer:?}, medians of {reps} (min)");
    let ns = |t: f64| t * 1e9 / (steps as f64 * n);
    for rule in rules {
        let mut fresh = vec![];
        for seed in 0..reps {
            let mut learner = Learner::<u16>::new(rule, w.action_count());
            let mut rng = SeededRng::seed_from_u64(seed);
            let mut ex = explorer.build();
            let t = thread_cpu_seconds();
            learn::run(w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
            fresh.push(thread_cpu_seconds() - t);
        }
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(1);
        let mut ex = explorer.build();
        learn::run(w, &mut learner, &mut *ex, &mut rng, 400_000, |_| {}).unwrap();
        let mut settled = vec![];
        for _ in 0..reps {
            let t = thread_cpu_seconds();
            learn::run(w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
            settled.push(thread_cpu_seconds() - t);
        }
        let (f, s) = (median_min(&mut fresh), median_min(&mut settled));
        println!(
            "{:8} fresh {:7.2} ms {:.3} ns/state-step (min {:.3}) | settled {:7.2} ms {:.3} ns/state-step (min {:.3})",
            rule.name(),
            f.0 * 1e3,
            ns(f.0),
            ns(f.1),
            s.0 * 1e3,
            ns(s.0),
            ns(s.1)
        );
    }
}

fn median_min(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], times[0])
}

fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
