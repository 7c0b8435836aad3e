use asad::baseline::all_pairs_bfs;
use asad::learn::{
    ExplorerKind, Learner, Rule,
    until::{Checkpoints, run_until_exact},
};
use asad::world::GraphWorld;
use asad::{SeededRng, World};
use rand::{RngExt, SeedableRng};
use std::time::Instant;

fn torus(side: usize, density: f64, seed: u64) -> GraphWorld {
    let mut rng = SeededRng::seed_from_u64(seed);
    let blocked: Vec<bool> = (0..side * side).map(|_| rng.random_bool(density)).collect();
    let mut text = String::new();
    let id = |x: usize, y: usize| y * side + x;
    for y in 0..side {
        for x in 0..side {
            if blocked[id(x, y)] {
                continue;
            }
            for (a, (dx, dy)) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)].into_iter().enumerate() {
                let nx = (x as i64 + dx).rem_euclid(side as i64) as usize;
                let ny = (y as i64 + dy).rem_euclid(side as i64) as usize;
                let t = if blocked[id(nx, ny)] { id(x, y) } else { id(nx, ny) };
                text.push_str(&format!("{} {a} {}\n", id(x, y), t));
            }
        }
    }
    GraphWorld::parse(&text, "torus").unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let side: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(24);
    let w = torus(side, 0.15, 3);
    let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
    println!("states {}", asad::Model::state_count(&w));
    for (rule, cons) in [
        (Rule::Model, false),
        (Rule::Bellman, false),
        (Rule::Forward, false),
        (Rule::Both, false),
        (Rule::Bellman, true),
        (Rule::Forward, true),
    ] {
        for ex in [
            ExplorerKind::Random,
            ExplorerKind::LeastTried,
            ExplorerKind::Anneal,
            ExplorerKind::Frontier,
        ] {
            let mut res = vec![];
            let t0 = Instant::now();
            for seed in 0..3 {
                let mut l = Learner::<u16>::new(rule, w.action_count()).with_consolidation(cons);
                let mut e = ex.build();
                let mut rng = SeededRng::seed_from_u64(seed);
                let (s, _) = run_until_exact(
                    &w,
                    &mut l,
                    &mut *e,
                    &mut rng,
                    &truth,
                    20_000_000,
                    Checkpoints::default(),
                    false,
                    false,
                )
                .unwrap();
                res.push(s.unwrap_or(u64::MAX));
            }
            res.sort();
            println!(
                "{:8} cons={cons:5} {:12} median {:>10}  {:?}  {:.2}s",
                rule.name(),
                ex.name(),
                res[1],
                res,
                t0.elapsed().as_secs_f64()
            );
        }
    }
}
