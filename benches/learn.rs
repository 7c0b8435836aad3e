//! Criterion benchmarks: learning steps and the baselines.
//!
//! `cargo bench --features bench --bench learn` — figures and machine in docs/benchmarks.md.

use asad::baseline::{all_pairs_bfs, floyd_warshall};
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::{self, Model};
use asad::{Distance, SeededRng};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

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

/// The paper's manipulator at the findings' resolution: 3333 states.
fn paper_arm() -> Box<dyn Model + Send + Sync> {
    world::load("paper-arm:64").expect("built-in world").world
}

/// A learner that has already walked `warm` steps, so that the timed steps
/// see a table of the world's full size.
fn warmed<D: Distance>(w: &dyn Model, rule: Rule, warm: u64) -> (Learner<D>, SeededRng) {
    let mut learner = Learner::<D>::new(rule, w.action_count());
    let mut rng = SeededRng::seed_from_u64(3);
    let mut explorer = ExplorerKind::Random.build::<D>();
    learn::run(w, &mut learner, &mut *explorer, &mut rng, warm, |_| {}).expect("learning runs");
    (learner, rng)
}

fn per_step(c: &mut Criterion) {
    let w = paper_arm();
    let mut g = c.benchmark_group("paper-arm-64");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    // The figure: 60,000 steps, on a table that knows every state.
    let steps = 60_000;
    g.throughput(Throughput::Elements(steps));
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both] {
        // One walk goes on from sample to sample (a clone would land in
        // fresh memory, without the table's huge pages).
        let (mut learner, mut rng) = warmed::<u16>(&*w, rule, 300_000);
        let mut ex = ExplorerKind::Random.build::<u16>();
        g.bench_function(BenchmarkId::new("60k-steps", rule.name()), |b| {
            b.iter(|| {
                learn::run(&*w, &mut learner, &mut *ex, &mut rng, steps, |_| {}).expect("learning runs");
            })
        });
    }
    g.finish();
}

/// The figure as `asad learn paper-arm:64 --steps 60000` would run it:
/// a new learner, nothing known, 60,000 steps of the random explorer, no
/// consolidation (so that the rule's own cost is timed). Includes allocating
/// the table for the world's 3333 states.
fn fresh(c: &mut Criterion) {
    let w = paper_arm();
    let mut g = c.benchmark_group("paper-arm-64-fresh");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    let steps = 60_000;
    g.throughput(Throughput::Elements(steps));
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both] {
        g.bench_function(BenchmarkId::new("60k-steps", rule.name()), |b| {
            b.iter(|| learn_steps::<u16>(&*w, rule, steps, 3))
        });
    }
    g.finish();
}

/// `--threads`: the parts of a run that split over the cores, with one
/// thread and with two: the exact solution (BFS per goal, as consolidation
/// runs it) and the evaluation against the model (a verifying pass per goal).
fn threads(c: &mut Criterion) {
    let w = paper_arm();
    let mut g = c.benchmark_group("threads-paper-arm-64");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let truth = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).expect("fits");
    for threads in [1, 2] {
        g.bench_function(BenchmarkId::new("bfs", threads), |b| {
            asad::threads::set_max_threads(threads);
            b.iter(|| asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).expect("fits"))
        });
        g.bench_function(BenchmarkId::new("evaluate-world", threads), |b| {
            asad::threads::set_max_threads(threads);
            b.iter(|| asad::eval::evaluate_world(&*w, &truth, 0, None).expect("fits"))
        });
    }
    asad::threads::set_max_threads(0);
    g.finish();
}

fn baselines(c: &mut Criterion) {
    let mut g = c.benchmark_group("baselines");
    g.sample_size(10);
    let w = paper_arm();
    g.bench_function("bfs/paper-arm-64", |b| {
        b.iter(|| all_pairs_bfs::<u16, _>(&*w, u128::MAX))
    });
    g.bench_function("floyd-warshall/paper-arm-64", |b| {
        b.iter(|| floyd_warshall::<u16, _>(&*w, u128::MAX))
    });
    let grid = world::load("grid:128x128:0.2:1").expect("grid spec").world;
    g.bench_function("bfs/grid-128x128", |b| {
        b.iter(|| all_pairs_bfs::<u16, _>(&*grid, u128::MAX))
    });
    g.finish();
}

criterion_group!(benches, paper_graph, per_step, fresh, threads, baselines);
criterion_main!(benches);
