//! Criterion benchmarks: learning steps and the baselines.
//!
//! `cargo bench --bench learn` — figures and machine in docs/benchmarks.md.

use asad::baseline::{all_pairs_bfs, floyd_warshall};
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::{self, GraphWorld, Model};
use asad::{Distance, SeededRng};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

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

fn learn_steps<D: Distance>(world: &dyn Model, rule: Rule, steps: u64, seed: u64) -> Learner<D> {
    let mut learner = Learner::<D>::new(rule, world.action_count());
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut explorer = ExplorerKind::Random.build::<D>();
    learn::run(world, &mut learner, &mut *explorer, &mut rng, steps, |_| {}).expect("learning runs");
    learner
}

fn paper_graph(c: &mut Criterion) {
    let w = world::load("paper-graph").unwrap().world;
    let mut g = c.benchmark_group("paper-graph");
    for rule in [Rule::Paper, Rule::Bellman] {
        // The paper: "consistently found a solution after 25 exploring steps averaging 0.51 ms".
        g.bench_function(BenchmarkId::new("learn-25-steps", rule.name()), |b| {
            b.iter(|| learn_steps::<u16>(&*w, rule, black_box(25), 1))
        });
    }
    // The paper: Floyd–Warshall 0.22 ms.
    g.bench_function("floyd-warshall", |b| {
        b.iter(|| floyd_warshall::<u16, _>(black_box(&*w), u128::MAX))
    });
    g.bench_function("bfs", |b| {
        b.iter(|| all_pairs_bfs::<u16, _>(black_box(&*w), u128::MAX))
    });
    g.finish();
}

fn per_step(c: &mut Criterion) {
    let n = 3333; // the size of the paper-arm:64 C-space
    let w = local_graph(n, 7);
    let mut g = c.benchmark_group("per-step-n3333");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let steps = 60_000;
    g.throughput(Throughput::Elements(steps));
    for rule in [Rule::Paper, Rule::Bellman] {
        g.bench_function(BenchmarkId::new("learn-60k", rule.name()), |b| {
            b.iter(|| learn_steps::<u16>(&w, rule, steps, 3))
        });
    }
    g.finish();
}

fn baselines(c: &mut Criterion) {
    let mut g = c.benchmark_group("baselines");
    g.sample_size(10);
    for n in [400usize, 1000] {
        let w = local_graph(n, 11);
        g.bench_function(BenchmarkId::new("bfs", n), |b| {
            b.iter(|| all_pairs_bfs::<u16, _>(&w, u128::MAX))
        });
        g.bench_function(BenchmarkId::new("floyd-warshall", n), |b| {
            b.iter(|| floyd_warshall::<u16, _>(&w, u128::MAX))
        });
    }
    g.finish();
}

criterion_group!(benches, paper_graph, per_step, baselines);
criterion_main!(benches);
