//! Times learning steps on a world whose states are all known already.
//! `cargo run --release --example step_cost [WORLD] [STEPS] [REPEATS] [RULES]`
//!
//! Times are this thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), so that
//! other jobs on a shared machine inflate them less than wall-clock time;
//! RULES is a comma-separated list (default `paper,bellman,forward,both`).
use asad::SeededRng;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spec = args.first().map_or("paper-arm:64", String::as_str);
    let steps: u64 = args.get(1).map_or(60_000, |s| s.parse().unwrap());
    let reps: usize = args.get(2).map_or(5, |s| s.parse().unwrap());
    let rules: Vec<Rule> = args
        .get(3)
        .map_or("paper,bellman,forward,both", String::as_str)
        .split(',')
        .map(|r| Rule::from_name(r).expect("a rule name"))
        .collect();
    let loaded = asad::world::load(spec).unwrap();
    let w = &*loaded.world;
    eprintln!("world states {}", w.state_count());
    for rule in rules {
        // Warm: discover every state first so each timed step scans all N.
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(1);
        let mut ex = ExplorerKind::Random.build();
        learn::run(w, &mut learner, &mut *ex, &mut rng, 400_000, |_| {}).unwrap();
        let mut times = vec![];
        for _ in 0..reps {
            let t = thread_cpu_seconds();
            learn::run(w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
            times.push(thread_cpu_seconds() - t);
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let med = times[times.len() / 2];
        let states = learner.table().len();
        println!(
            "{:8} N={states} {steps} steps: median {:.2} ms, {:.3} ns per state-step",
            rule.name(),
            med * 1e3,
            med * 1e9 / (steps as f64 * states as f64)
        );
    }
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
