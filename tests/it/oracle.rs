//! The model-based oracle against consolidation, and both against the truth.
//!
//! Consolidating a learned table (its own Floyd–Warshall closure) must give
//! exactly what the oracle knows from the same walk: every walked transition
//! is in the table as a one-step upper bound, and every table entry is the
//! length of a real walk over observed transitions.

use asad::baseline::all_pairs_bfs;
use asad::learn::{ExplorerKind, Rule};
use asad::world::GraphWorld;
use asad::{Distance, Model, SeededRng, Table, World};
use rand::{RngExt, SeedableRng};

use crate::common::learned;

/// A random graph; action 0 steps around a ring, so it is strongly connected.
fn random_graph(n: usize, actions: usize, seed: u64, costs: bool) -> GraphWorld {
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut text = String::new();
    for s in 0..n {
        for a in 0..actions {
            let t = if a == 0 {
                (s + 1) % n
            } else {
                rng.random_range(0..n)
            };
            let c = if costs { rng.random_range(1..4) } else { 1 };
            text.push_str(&format!("s{s} a{a} s{t} {c}\n"));
        }
    }
    GraphWorld::parse(&text, "random").unwrap()
}

/// Distances by world state, for tables with different row orders.
fn by_state<D: Distance>(t: &Table<D>, w: &GraphWorld) -> Vec<Option<D>> {
    let n = w.state_count() as u32;
    (0..n)
        .flat_map(|f| (0..n).map(move |g| (f, g)))
        .map(|(f, g)| t.distance(f, g))
        .collect()
}

fn check_lyapunov<D: Distance>(t: &Table<D>, w: &GraphWorld) {
    for (f, g, d, best) in t.known_pairs() {
        let a = best.expect("a known distance has an action");
        let step = w.step(t.state(f), a);
        let c = D::from_cost(step.cost).unwrap();
        if step.to != t.state(g) {
            let next = t.get(t.row_of(step.to).unwrap(), g);
            assert!(c.add(next) <= d, "Lyapunov broken at ({f},{g})");
        } else {
            assert!(c <= d);
        }
    }
}

#[test]
fn consolidation_equals_the_model_oracle() {
    for seed in 0..30 {
        let costs = seed % 2 == 1;
        let w = random_graph(12, 3, seed, costs);
        for steps in [5, 40, 200] {
            let mut bellman = learned::<u32, _>(&w, Rule::Bellman, ExplorerKind::Random, seed, steps);
            bellman.consolidate();
            let model = learned::<u32, _>(&w, Rule::Model, ExplorerKind::Random, seed, steps);
            assert_eq!(
                bellman.table().states(),
                model.table().states(),
                "same walk, same discovery order"
            );
            assert_eq!(
                by_state(bellman.table(), &w),
                by_state(model.table(), &w),
                "seed {seed}, {steps} steps"
            );
            check_lyapunov(bellman.table(), &w);
            check_lyapunov(model.table(), &w);
        }
    }
}

#[test]
fn oracle_is_never_below_truth_and_is_exact_once_every_transition_is_seen() {
    for seed in 0..20 {
        let w = random_graph(10, 2, 100 + seed, false);
        let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
        let model = learned::<u16, _>(&w, Rule::Model, ExplorerKind::Random, seed, 5_000);
        let t = model.table();
        for f in 0..10 {
            for g in 0..10 {
                let learned = t.distance(f, g).unwrap();
                let true_d = truth.distance(f, g).unwrap();
                assert_eq!(
                    learned, true_d,
                    "5000 random steps see every transition of a 10-state world"
                );
            }
        }
    }
}
