//! Every model-free rule against a plain nested-loop transcription of its
//! definition, entry by entry after every step, on worlds large enough that
//! the row kernels' blocks, their skipping (states not visited since the
//! goal's previous visit, distance bounds), the Bellman rule's source-major
//! mirror and the table's growth all come into play.
//!
//! The reference keeps a dense N×N array indexed by world state and shares
//! nothing with the learner: the two only see the same transitions.

use asad::learn::{Learner, Rule};
use asad::world::{GraphWorld, StateId};
use asad::{Distance, Model, SeededRng, world};
use rand::{RngExt, SeedableRng};

const NONE: u8 = u8::MAX;

/// The rules' definitions, one loop each.
struct Reference<D> {
    rule: Rule,
    since: Vec<D>,
    last: Vec<u8>,
    /// `dist[from][to]`, by world state.
    dist: Vec<Vec<D>>,
    best: Vec<Vec<u8>>,
}

impl<D: Distance> Reference<D> {
    fn new(rule: Rule, n: usize) -> Self {
        Reference {
            rule,
            since: vec![D::INFINITY; n],
            last: vec![NONE; n],
            dist: vec![vec![D::INFINITY; n]; n],
            best: vec![vec![NONE; n]; n],
        }
    }

    fn begin_episode(&mut self, s: usize) {
        self.since.fill(D::INFINITY);
        self.since[s] = D::ZERO;
    }

    fn observe(&mut self, from: usize, action: u8, to: usize, cost: D) {
        let n = self.since.len();
        self.last[from] = action;
        let forward = matches!(self.rule, Rule::Forward | Rule::Both) && from != to;
        // The paper's update (text order: compare, then reset), with the
        // forward relaxation through `from` where the rule has it.
        for s in 0..n {
            self.since[s] = self.since[s].add(cost);
            let walked = self.since[s];
            let (cand, action) = if forward && self.dist[s][from].add(cost) < walked {
                (self.dist[s][from].add(cost), self.best[s][from])
            } else {
                (walked, self.last[s])
            };
            if cand < self.dist[s][to] {
                self.dist[s][to] = cand;
                self.best[s][to] = action;
            }
        }
        self.since[to] = D::ZERO;
        // The backward backup over the edge just taken.
        if matches!(self.rule, Rule::Bellman | Rule::Both) {
            for g in 0..n {
                let cand = self.dist[to][g].add(cost);
                if cand < self.dist[from][g] {
                    self.dist[from][g] = cand;
                    self.best[from][g] = action;
                }
            }
        }
    }
}

/// A random world: `n` states, `a` actions, random successors; with
/// `costs`, each action costs one of them at random (else 1).
fn random_world(n: usize, a: usize, seed: u64, costs: &[f64]) -> GraphWorld {
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut text = String::new();
    for s in 0..n {
        for act in 0..a {
            let to = rng.random_range(0..n);
            match costs {
                [] => text.push_str(&format!("s{s} a{act} s{to}\n")),
                _ => text.push_str(&format!(
                    "s{s} a{act} s{to} {}\n",
                    costs[rng.random_range(0..costs.len())]
                )),
            }
        }
    }
    GraphWorld::parse(&text, &format!("random-{n}x{a}-{seed}")).unwrap()
}

/// Walks `steps` random steps, restarting the episode at a random state
/// every `episode` steps, and compares the whole table after every step.
fn assert_rule_matches<D: Distance>(
    w: &dyn Model,
    rule: Rule,
    seed: u64,
    steps: usize,
    episode: usize,
    what: &str,
) {
    let n = w.state_count();
    let a = w.action_count();
    let mut learner = Learner::<D>::new(rule, a);
    let mut reference = Reference::<D>::new(rule, n);
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut state = rng.random_range(0..n) as StateId;
    learner.begin_episode(state);
    reference.begin_episode(state as usize);
    for t in 1..=steps {
        if t % episode == 0 {
            state = rng.random_range(0..n) as StateId;
            learner.begin_episode(state);
            reference.begin_episode(state as usize);
        }
        let action = rng.random_range(0..a);
        let step = w.step(state, action);
        learner.observe(action, step).unwrap();
        let cost = D::from_cost(step.cost).expect("a cost the distance type holds");
        reference.observe(state as usize, action as u8, step.to as usize, cost);
        state = step.to;
        let table = learner.table();
        for &x in table.states() {
            for &y in table.states() {
                let (xi, yi) = (x as usize, y as usize);
                assert_eq!(
                    (table.distance(x, y), table.best_action(x, y)),
                    (
                        Some(reference.dist[xi][yi]),
                        (reference.best[xi][yi] != NONE).then_some(reference.best[xi][yi] as usize)
                    ),
                    "{what}, {} rule, seed {seed}, step {t}: entry {x} -> {y}",
                    rule.name()
                );
            }
        }
        // Entries of undiscovered states stay unknown in the reference too.
        let known = table.len();
        let finite = (0..n)
            .flat_map(|x| (0..n).map(move |y| (x, y)))
            .filter(|&(x, y)| reference.dist[x][y].is_finite())
            .count();
        let finite_in_table = table.known_pairs().count();
        assert_eq!(finite, finite_in_table, "{what} step {t}: {known} states known");
    }
}

const RULES: [Rule; 4] = [Rule::Paper, Rule::Forward, Rule::Bellman, Rule::Both];

#[test]
fn rules_equal_their_definitions_on_random_worlds() {
    // 150 states: two full blocks of 64 sources and a ragged one.
    for (i, &(n, a)) in [(150, 3), (97, 2)].iter().enumerate() {
        let w = random_world(n, a, 3000 + i as u64, &[]);
        for rule in RULES {
            assert_rule_matches::<u16>(&w, rule, i as u64, 1_500, 400, &format!("random {n}x{a}"));
        }
    }
}

#[test]
fn rules_equal_their_definitions_with_weighted_costs_and_every_distance_type() {
    // Integer costs in u16 and u32 tables; fractional ones in f64, whose
    // kernels take the generic (comparison) path of the block tests.
    let integer = random_world(130, 3, 4000, &[1.0, 2.0, 5.0]);
    let fractional = random_world(130, 3, 4001, &[0.5, 1.25, 3.0]);
    for rule in RULES {
        assert_rule_matches::<u16>(&integer, rule, 1, 1_200, 500, "weighted u16");
        assert_rule_matches::<u32>(&integer, rule, 1, 1_200, 500, "weighted u32");
        assert_rule_matches::<f64>(&fractional, rule, 1, 1_200, 500, "weighted f64");
    }
    // Costs 1 and √2 in exact octile distances (of a graph, not a grid:
    // any world whose costs are 1 and √2 may use them).
    let octile = random_world(130, 3, 4002, &[1.0, std::f64::consts::SQRT_2]);
    for rule in RULES {
        assert_rule_matches::<asad::distance::Octile>(&octile, rule, 1, 1_200, 500, "octile");
    }
}

#[test]
fn rules_equal_their_definitions_on_a_grid_with_obstacles() {
    // Local moves: long stretches where few blocks hold recent states, so the
    // skipping matters; episodes restart the counters.
    let w = world::load("grid:14x14:0.2:5").unwrap().world;
    for rule in RULES {
        assert_rule_matches::<u16>(&*w, rule, 7, 2_000, 700, "grid 14x14");
    }
}
