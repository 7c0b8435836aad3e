//! Steps until the learned table is exact on the paper's graph world, over
//! many seeds, with the uniform random explorer: the paper's rule, the
//! Bellman, forward and both rules, and the model-based oracle
//! (`Rule::Model`), which stores every transition the same walk has observed
//! and is exact as soon as those transitions contain every shortest path (the
//! best any learner can do from that walk). The oracle's figure is also computed here independently of
//! the library, and the two must agree for every seed.
//!
//! "Exact" means all 25 (source, goal) distances equal the BFS truth,
//! diagonal (shortest cycle) included, checked after every step.
//!
//! ```text
//! cargo run --release --example steps_to_exact -- [SEEDS] [MAX_STEPS]
//! ```
//! Seeds are `0..SEEDS` (default 1000); a seed not exact within `MAX_STEPS`
//! (default 1,000,000) is reported separately.

use asad::baseline::all_pairs_bfs;
use asad::eval::evaluate;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::{Model, SeededRng, Table, world};
use rand::SeedableRng;

/// An independent model-based oracle: the transitions seen so far, and all-pairs
/// shortest times over them (diagonal = shortest cycle, as in the table).
struct Oracle {
    n: usize,
    /// `known[s][a]`: where action `a` led from `s`, once observed.
    known: Vec<Vec<Option<usize>>>,
}

impl Oracle {
    fn new(n: usize, actions: usize) -> Self {
        Oracle {
            n,
            known: vec![vec![None; actions]; n],
        }
    }

    /// Records a transition; returns whether it was new.
    fn observe(&mut self, from: usize, action: usize, to: usize) -> bool {
        let new = self.known[from][action].is_none();
        self.known[from][action] = Some(to);
        new
    }

    /// Whether the known transitions give every true distance.
    fn is_exact(&self, truth: &Table<u16>) -> bool {
        let n = self.n;
        for goal in 0..n {
            // Backward BFS from `goal` over the known transitions (unit costs).
            let mut to_goal = vec![u16::MAX; n];
            to_goal[goal] = 0;
            let mut frontier = vec![goal];
            while !frontier.is_empty() {
                let mut next = Vec::new();
                for s in 0..n {
                    if to_goal[s] != u16::MAX {
                        continue;
                    }
                    if let Some(t) = self.known[s].iter().flatten().find(|&&t| frontier.contains(&t)) {
                        to_goal[s] = to_goal[*t] + 1;
                        next.push(s);
                    }
                }
                frontier = next;
            }
            for s in 0..n {
                let d = self.known[s]
                    .iter()
                    .flatten()
                    .map(|&t| to_goal[t].saturating_add(1))
                    .min()
                    .unwrap_or(u16::MAX);
                if d != truth.get(s, goal) {
                    return false;
                }
            }
        }
        true
    }
}

/// The learners compared; the model-based oracle comes last.
const RULES: [(Rule, &str); 5] = [
    (Rule::Paper, "paper rule"),
    (Rule::Bellman, "bellman rule"),
    (Rule::Forward, "forward rule"),
    (Rule::Both, "both rule"),
    (Rule::Model, "model-based oracle"),
];
const ORACLE: usize = RULES.len() - 1;

/// Steps until exact for one seed, per entry of [`RULES`].
fn one_seed(w: &dyn Model, truth: &Table<u16>, seed: u64, max: u64) -> [Option<u64>; RULES.len()] {
    // Same seed, same explorer: the learners walk the same walk (the uniform
    // explorer does not look at the table).
    let mut learners = RULES.map(|(rule, _)| {
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(seed);
        let mut explorer = ExplorerKind::Random.build::<u16>();
        learn::run(w, &mut learner, &mut *explorer, &mut rng, 0, |_| {}).unwrap();
        (learner, rng, explorer)
    });
    let mut oracle = Oracle::new(w.state_count(), w.action_count());
    let mut done = [None; RULES.len()];
    let mut independent = None;
    for step in 1..=max {
        let from = learners[0].0.current_state().unwrap();
        for (i, (learner, rng, explorer)) in learners.iter_mut().enumerate() {
            // `run` refreshes the model rule's table at its end.
            learn::run(w, learner, &mut **explorer, rng, 1, |_| {}).unwrap();
            if done[i].is_none() && evaluate(w, learner.table(), truth, false).is_exact() {
                done[i] = Some(step);
            }
        }
        let paper = &learners[0].0;
        let to = paper.current_state().unwrap();
        assert!(
            learners.iter().all(|l| l.0.current_state() == Some(to)),
            "the walks differ"
        );
        let action = paper.last_action(paper.table().row_of(from).unwrap()).unwrap();
        if oracle.observe(from as usize, action, to as usize)
            && independent.is_none()
            && oracle.is_exact(truth)
        {
            independent = Some(step);
        }
        if done.iter().all(Option::is_some) {
            break;
        }
    }
    assert_eq!(
        done[ORACLE], independent,
        "seed {seed}: Rule::Model and the independent oracle disagree"
    );
    done
}

/// Nearest-rank quantile of sorted data: the smallest value with at least
/// `q` of the data at or below it.
fn quantile(sorted: &[u64], q: f64) -> u64 {
    let rank = ((q * sorted.len() as f64).ceil() as usize).max(1);
    sorted[rank - 1]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args
        .next()
        .map_or(1000, |a| a.parse().expect("SEEDS is a number"));
    let max: u64 = args
        .next()
        .map_or(1_000_000, |a| a.parse().expect("MAX_STEPS is a number"));
    let w = world::load("paper-graph").unwrap().world;
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    let mut results: [Vec<u64>; RULES.len()] = Default::default();
    let mut missed = [0u64; RULES.len()];
    for seed in 0..seeds {
        let r = one_seed(&*w, &truth, seed, max);
        // A model-free table only holds times of walked transitions, so it
        // cannot be exact before the oracle that knows every one of them.
        for learned in r[..ORACLE].iter().flatten() {
            assert!(r[ORACLE].is_some_and(|o| o <= *learned), "seed {seed}: {r:?}");
        }
        for (i, r) in r.into_iter().enumerate() {
            match r {
                Some(s) => results[i].push(s),
                None => missed[i] += 1,
            }
        }
    }
    println!(
        "paper-graph, uniform random explorer, seeds 0..{seeds}, steps until exact (checked after every step)"
    );
    println!(
        "{:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {:>10}",
        "learner", "min", "q1", "median", "q3", "max", "not exact"
    );
    for (v, ((_, name), missed)) in results.iter_mut().zip(RULES.iter().zip(missed)) {
        v.sort_unstable();
        if v.is_empty() {
            println!("{name:<22} never exact within {max} steps");
            continue;
        }
        println!(
            "{name:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {missed:>10}",
            v[0],
            quantile(v, 0.25),
            quantile(v, 0.5),
            quantile(v, 0.75),
            v[v.len() - 1],
        );
    }
}
