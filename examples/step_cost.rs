//! Times learning steps on a 3333-state world (the size of paper-arm:64).
//! `cargo run --release --example step_cost [STATES] [STEPS] [REPEATS]`
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::GraphWorld;
use asad::{SeededRng, World};
use rand::SeedableRng;
use std::time::Instant;

fn local_graph(n: usize, _seed: u64) -> GraphWorld {
    // A torus of side ⌈√n⌉ with 4 moves: strongly connected, and walks
    // revisit states as in a grid or an arm's C-space.
    let side = (n as f64).sqrt().ceil() as i64;
    let mut text = String::new();
    for y in 0..side {
        for x in 0..side {
            for (a, (dx, dy)) in [(1, 0), (-1, 0), (0, 1), (0, -1)].into_iter().enumerate() {
                let (nx, ny) = ((x + dx).rem_euclid(side), (y + dy).rem_euclid(side));
                text.push_str(&format!("{x},{y} {a} {nx},{ny}\n"));
            }
        }
    }
    GraphWorld::parse(&text, "torus").expect("generated graph parses")
}

fn main() {
    let a: Vec<u64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (n, steps, reps) = (
        a.first().copied().unwrap_or(3333) as usize,
        a.get(1).copied().unwrap_or(60_000),
        a.get(2).copied().unwrap_or(5),
    );
    let w = local_graph(n, 7);
    eprintln!("world states {}", asad::Model::state_count(&w));
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both] {
        // Warm: discover every state first so each timed step scans all N.
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(1);
        let mut ex = ExplorerKind::Random.build();
        learn::run(&w, &mut learner, &mut *ex, &mut rng, 400_000, |_| {}).unwrap();
        let mut times = vec![];
        for _ in 0..reps {
            let t = Instant::now();
            learn::run(&w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).unwrap();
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
