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
use asad::{Model, SeededRng, world};
use rand::{RngExt, SeedableRng};

const INF: u16 = u16::MAX;
const NONE: u8 = u8::MAX;

/// The rules' definitions, one loop each.
struct Reference {
    rule: Rule,
    since: Vec<u16>,
    last: Vec<u8>,
    /// `dist[from][to]`, by world state.
    dist: Vec<Vec<u16>>,
    best: Vec<Vec<u8>>,
}

impl Reference {
    fn new(rule: Rule, n: usize) -> Self {
        Reference {
            rule,
            since: vec![INF; n],
            last: vec![NONE; n],
            dist: vec![vec![INF; n]; n],
            best: vec![vec![NONE; n]; n],
        }
    }

    fn begin_episode(&mut self, s: usize) {
        self.since.fill(INF);
        self.since[s] = 0;
    }

    fn observe(&mut self, from: usize, action: u8, to: usize, cost: u16) {
        let n = self.since.len();
        self.last[from] = action;
        let forward = matches!(self.rule, Rule::Forward | Rule::Both) && from != to;
        // The paper's update (text order: compare, then reset), with the
        // forward relaxation through `from` where the rule has it.
        for s in 0..n {
            self.since[s] = self.since[s].saturating_add(cost);
            let walked = self.since[s];
            let (cand, action) = if forward && self.dist[s][from].saturating_add(cost) < walked {
                (self.dist[s][from].saturating_add(cost), self.best[s][from])
            } else {
                (walked, self.last[s])
            };
            if cand < self.dist[s][to] {
                self.dist[s][to] = cand;
                self.best[s][to] = action;
            }
        }
        self.since[to] = 0;
        // The backward backup over the edge just taken.
        if matches!(self.rule, Rule::Bellman | Rule::Both) {
            for g in 0..n {
                let cand = self.dist[to][g].saturating_add(cost);
                if cand < self.dist[from][g] {
                    self.dist[from][g] = cand;
                    self.best[from][g] = action;
                }
            }
        }
    }
}

/// A random unit-cost world: `n` states, `a` actions, random successors.
fn random_unit_world(n: usize, a: usize, seed: u64) -> GraphWorld {
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut text = String::new();
    for s in 0..n {
        for act in 0..a {
            text.push_str(&format!("s{s} a{act} s{}\n", rng.random_range(0..n)));
        }
    }
    GraphWorld::parse(&text, &format!("random-{n}x{a}-{seed}")).unwrap()
}

/// Walks `steps` random steps, restarting the episode at a random state
/// every `episode` steps, and compares the whole table after every step.
fn assert_rule_matches(w: &dyn Model, rule: Rule, seed: u64, steps: usize, episode: usize, what: &str) {
    let n = w.state_count();
    let a = w.action_count();
    let mut learner = Learner::<u16>::new(rule, a);
    let mut reference = Reference::new(rule, n);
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
        reference.observe(state as usize, action as u8, step.to as usize, step.cost as u16);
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
            .filter(|&(x, y)| reference.dist[x][y] != INF)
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
        let w = random_unit_world(n, a, 3000 + i as u64);
        for rule in RULES {
            assert_rule_matches(&w, rule, i as u64, 1_500, 400, &format!("random {n}x{a}"));
        }
    }
}

#[test]
fn rules_equal_their_definitions_on_a_grid_with_obstacles() {
    // Local moves: long stretches where few blocks hold recent states, so the
    // skipping matters; episodes restart the counters.
    let w = world::load("grid:14x14:0.2:5").unwrap().world;
    for rule in RULES {
        assert_rule_matches(&*w, rule, 7, 2_000, 700, "grid 14x14");
    }
}
