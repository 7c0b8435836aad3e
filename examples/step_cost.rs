//! Times learning steps on a world whose states are all known already.
//! `cargo run --release --example step_cost [WORLD] [STEPS] [REPEATS]`
use asad::SeededRng;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use rand::SeedableRng;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spec = args.first().map_or("paper-arm:64", String::as_str);
    let steps: u64 = args.get(1).map_or(60_000, |s| s.parse().unwrap());
    let reps: usize = args.get(2).map_or(5, |s| s.parse().unwrap());
    let loaded = asad::world::load(spec).unwrap();
    let w = &*loaded.world;
    eprintln!("world states {}", w.state_count());
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both] {
        // Warm: discover every state first so each timed step scans all N.
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(1);
        let mut ex = ExplorerKind::Random.build();
        learn::run(w, &mut learner, &mut *ex, &mut rng, 400_000, |_| {}).unwrap();
        let mut times = vec![];
        for _ in 0..reps {
            let t = Instant::now();
            learn::run(w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
            times.push(t.elapsed().as_secs_f64());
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
