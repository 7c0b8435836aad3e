//! Steps per second of a single `Learner` and of `learn::parallel` with 1, 2,
//! ... agents sharing one table, each timed over the walk only; and steps
//! per CPU-second of the process (the whole call: allocation and conversion
//! included), which shows whether the agents got a core each on a shared
//! machine.
//! `cargo run --release --example threads [WORLD] [RULE] [EXPLORER] [STEPS] [REPEATS] [MAX_THREADS]`
use asad::SeededRng;
use asad::learn::{self, ExplorerKind, Learner, Rule, parallel};
use rand::SeedableRng;
use std::time::Instant;

/// User + system CPU seconds of this process so far.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    xs[xs.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_string());
    let spec = arg(0, "paper-arm:64");
    let rule = Rule::from_name(&arg(1, "forward")).expect("a rule name");
    let explorer = ExplorerKind::from_name(&arg(2, "random")).expect("an explorer name");
    let steps: u64 = arg(3, "400000").parse().unwrap();
    let reps: usize = arg(4, "3").parse().unwrap();
    let max_threads: usize = arg(5, "2").parse().unwrap();
    let loaded = asad::world::load(&spec).unwrap();
    let w = &*loaded.world;
    println!(
        "{spec} ({} states), rule {}, explorer {}, {steps} steps, median of {reps}",
        w.state_count(),
        rule.name(),
        explorer.name()
    );
    let mut cpu = vec![];
    let single = median(
        (0..reps)
            .map(|_| {
                let mut learner = Learner::<u16>::new(rule, w.action_count());
                let mut rng = SeededRng::seed_from_u64(0);
                let mut ex = explorer.build();
                let (t, c) = (Instant::now(), cpu_seconds());
                learn::run(w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
                cpu.push(steps as f64 / (cpu_seconds() - c));
                steps as f64 / t.elapsed().as_secs_f64()
            })
            .collect(),
    );
    println!(
        "Learner          {:>12.0} steps/s, {:>9.0} steps per CPU-second",
        single,
        median(cpu)
    );
    let mut one = None;
    for threads in 1..=max_threads {
        let config = parallel::Config {
            rule,
            explorer,
            threads,
            steps,
            seed: 0,
            consolidate: false,
            start: None,
            limit: u128::MAX,
        };
        let mut cpu = vec![];
        let rate = median(
            (0..reps)
                .map(|_| {
                    let c = cpu_seconds();
                    let out = parallel::learn::<u16, _>(w, &config).unwrap();
                    cpu.push(out.steps() as f64 / (cpu_seconds() - c));
                    out.steps() as f64 / out.seconds
                })
                .collect(),
        );
        let base = *one.get_or_insert(rate);
        println!(
            "shared, {threads} agents {:>12.0} steps/s, {:>9.0} steps per CPU-second  ({:.2}x shared 1 agent, {:.2}x Learner)",
            rate,
            median(cpu),
            rate / base,
            rate / single
        );
    }
}
