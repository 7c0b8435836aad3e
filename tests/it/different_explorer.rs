//! The paper's own explorer on the paper's own graph: "a different action
//! from the previous action" with two actions is strict alternation per
//! state, so the walk is fixed by the start state and the first action taken
//! at each state's first visit. All 5 × 2^5 = 160 such cases are enumerated:
//! each walk's memory (current state and every state's last action) repeats,
//! the paper rule's table then stops changing, and that fixed point is never
//! the exact table.

use std::collections::{BTreeSet, HashMap};

use asad::baseline::all_pairs_bfs;
use asad::eval::evaluate;
use asad::learn::explore::different_from;
use asad::learn::{self, AgentView, Explorer, ExplorerKind, Learner, Rule};
use asad::world::{ActionId, StateId};
use asad::{Distance, Model, SeededRng, Table};
use rand::SeedableRng;

use crate::common::paper_graph;

/// `Different`, with the first-visit draw replaced by a given choice per
/// world state. Later visits go through `different_from` exactly as
/// `Different` does.
struct Replay {
    first: Vec<ActionId>,
}

impl<D: Distance> Explorer<D> for Replay {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        let row = learner.current_row().expect("walk has begun");
        match learner.last_action(row) {
            None => self.first[learner.current_state().unwrap() as usize],
            last => different_from(last, learner.action_count(), rng),
        }
    }
}

/// What decides the rest of the walk: where the agent is and the last action
/// of every state (by world state id).
type Memory = (StateId, Vec<Option<ActionId>>);

fn memory(learner: &Learner<u16>, n: usize) -> Memory {
    let last = (0..n as StateId)
        .map(|s| learner.table().row_of(s).and_then(|r| learner.last_action(r)))
        .collect();
    (learner.current_state().unwrap(), last)
}

/// Whether every best action equals the truth's (Table 4); the truth's
/// optimal actions are unique on this graph (checked below).
fn has_table4(w: &dyn Model, t: &Table<u16>, truth: &Table<u16>) -> bool {
    let n = w.state_count() as StateId;
    (0..n).all(|x| {
        (0..n).all(|g| t.best_action(x, g).is_some() && t.best_action(x, g) == truth.best_action(x, g))
    })
}

#[derive(Debug)]
struct Case {
    /// Step at which the memory first repeated, and the memory's period.
    repeat_at: u64,
    period: u64,
    /// The memories on the cycle, and the states it passes through.
    cycle: BTreeSet<Memory>,
    cycle_states: BTreeSet<StateId>,
    /// First step at which the best actions were all Table 4's.
    table4_at: Option<u64>,
    table4_at_fixed_point: bool,
    exact_pairs_at_fixed_point: u64,
}

fn run_case(w: &dyn Model, truth: &Table<u16>, start: StateId, first: Vec<ActionId>) -> Case {
    let n = w.state_count();
    let mut learner = Learner::<u16>::new(Rule::Paper, w.action_count());
    learner.begin_episode(start);
    let mut explorer = Replay { first };
    let mut rng = SeededRng::seed_from_u64(0);
    let mut seen: HashMap<Memory, u64> = HashMap::new();
    let mut table4_at = None;
    let mut step = 0u64;
    let mut advance = |learner: &mut Learner<u16>, step: &mut u64, table4_at: &mut Option<u64>| {
        learn::run(w, learner, &mut explorer, &mut rng, 1, |_| {}).unwrap();
        *step += 1;
        let ev = evaluate(w, learner.table(), truth, false);
        assert!(!ev.is_exact(), "start {start}: exact at step {step}");
        if table4_at.is_none() && has_table4(w, learner.table(), truth) {
            *table4_at = Some(*step);
        }
    };
    // At most 5 × 3^5 memories exist, so a repeat comes within 1215 steps.
    let (first_seen, repeat_at) = loop {
        let m = memory(&learner, n);
        if let Some(&q) = seen.get(&m) {
            break (q, step);
        }
        seen.insert(m, step);
        assert!(step <= 1215, "no repeat within the number of memories");
        advance(&mut learner, &mut step, &mut table4_at);
    };
    let period = repeat_at - first_seen;
    let cycle: BTreeSet<Memory> = seen
        .into_iter()
        .filter(|&(_, t)| t >= first_seen)
        .map(|(m, _)| m)
        .collect();
    let cycle_states = cycle.iter().map(|m| m.0).collect();
    let at_repeat = memory(&learner, n);
    // From `first_seen` on the walk repeats every `period` steps. A state on
    // the cycle is then seen again within every period, so its time since
    // visited repeats too; one off the cycle only grows. Every update after
    // two periods therefore repeats one already made: the table is fixed.
    while step < first_seen + 3 * period {
        advance(&mut learner, &mut step, &mut table4_at);
    }
    let fixed = entries(learner.table());
    for k in 1..=3 * period {
        advance(&mut learner, &mut step, &mut table4_at);
        assert_eq!(
            entries(learner.table()),
            fixed,
            "start {start}: table changed at step {step}"
        );
        if k % period == 0 {
            assert_eq!(
                memory(&learner, n),
                at_repeat,
                "start {start}: memory not periodic"
            );
        }
    }
    let fixed = learner.table();
    Case {
        repeat_at,
        period,
        cycle,
        cycle_states,
        table4_at,
        table4_at_fixed_point: has_table4(w, fixed, truth),
        exact_pairs_at_fixed_point: evaluate(w, fixed, truth, false).exact,
    }
}

/// Every entry by row, independent of the table's allocated capacity.
fn entries(t: &Table<u16>) -> (Vec<StateId>, Vec<(u16, Option<ActionId>)>) {
    let n = t.len();
    let all = (0..n).flat_map(|f| (0..n).map(move |g| (t.get(f, g), t.best(f, g))));
    (t.states().to_vec(), all.collect())
}

/// The same walk under the Bellman rule: steps until exact, if within `cap`.
fn bellman_steps_to_exact(
    w: &dyn Model,
    truth: &Table<u16>,
    start: StateId,
    first: Vec<ActionId>,
    cap: u64,
) -> Option<u64> {
    let mut learner = Learner::<u16>::new(Rule::Bellman, w.action_count());
    learner.begin_episode(start);
    let mut explorer = Replay { first };
    let mut rng = SeededRng::seed_from_u64(0);
    (1..=cap).find(|_| {
        learn::run(w, &mut learner, &mut explorer, &mut rng, 1, |_| {}).unwrap();
        evaluate(w, learner.table(), truth, false).is_exact()
    })
}

#[test]
fn two_actions_make_different_strict_alternation() {
    let mut rng = SeededRng::seed_from_u64(9);
    for _ in 0..1000 {
        assert_eq!(different_from(Some(0), 2, &mut rng), 1);
        assert_eq!(different_from(Some(1), 2, &mut rng), 0);
    }
}

/// The enumeration covers what `Different` does: for any seed, replaying the
/// first-visit actions that `Different` drew gives the same walk and table.
#[test]
fn replay_reproduces_different() {
    let w = paper_graph();
    for seed in 0..50 {
        let mut learner = Learner::<u16>::new(Rule::Paper, 2);
        let mut rng = SeededRng::seed_from_u64(seed);
        let mut ex = ExplorerKind::Different.build::<u16>();
        learn::run(&*w, &mut learner, &mut *ex, &mut rng, 0, |_| {}).unwrap();
        let start = learner.current_state().unwrap();
        let mut first = vec![usize::MAX; 5];
        for _ in 0..300 {
            let s = learner.current_state().unwrap();
            let novel = learner.last_action(learner.current_row().unwrap()).is_none();
            let a = ex.choose(&learner, &mut rng);
            if novel {
                first[s as usize] = a;
            }
            learner.observe(a, w.step(s, a)).unwrap();
        }
        let mut replayed = Learner::<u16>::new(Rule::Paper, 2);
        replayed.begin_episode(start);
        let mut rng = SeededRng::seed_from_u64(12345);
        learn::run(&*w, &mut replayed, &mut Replay { first }, &mut rng, 300, |_| {}).unwrap();
        assert_eq!(entries(replayed.table()), entries(learner.table()), "seed {seed}");
    }
}

#[test]
fn different_locks_paper_graph_into_a_cycle_and_never_becomes_exact() {
    let w = paper_graph();
    let n = w.state_count();
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    // Table 4 is well defined: every pair has exactly one optimal action.
    for x in 0..n as StateId {
        for g in 0..n as StateId {
            let optimal = (0..2)
                .filter(|&a| {
                    let s = w.step(x, a);
                    let rest = if s.to == g {
                        0
                    } else {
                        truth.distance(s.to, g).unwrap()
                    };
                    1 + rest == truth.distance(x, g).unwrap()
                })
                .count();
            assert_eq!(optimal, 1, "{x}->{g}");
        }
    }
    let mut cases = Vec::new();
    let mut bellman = Vec::new();
    for start in 0..n as StateId {
        for choice in 0..1u32 << n {
            let first: Vec<ActionId> = (0..n).map(|s| ((choice >> s) & 1) as ActionId).collect();
            cases.push(run_case(&*w, &truth, start, first.clone()));
            bellman.push(bellman_steps_to_exact(&*w, &truth, start, first, 1000));
        }
    }
    let cycles: BTreeSet<&BTreeSet<Memory>> = cases.iter().map(|c| &c.cycle).collect();
    let all_states: BTreeSet<StateId> = (0..n as StateId).collect();
    let full = cases.iter().filter(|c| c.cycle_states == all_states).count();
    let mut bellman_exact: Vec<u64> = bellman.iter().flatten().copied().collect();
    bellman_exact.sort_unstable();
    let mut periods: HashMap<u64, usize> = HashMap::new();
    for c in &cases {
        *periods.entry(c.period).or_default() += 1;
    }
    let mut table4: Vec<u64> = cases.iter().filter_map(|c| c.table4_at).collect();
    table4.sort_unstable();
    let median = |v: &[u64]| if v.is_empty() { 0 } else { v[(v.len() - 1) / 2] };
    let exact_pairs: Vec<u64> = cases.iter().map(|c| c.exact_pairs_at_fixed_point).collect();
    let max_repeat = cases.iter().map(|c| c.repeat_at).max().unwrap();
    let table4_kept = cases.iter().filter(|c| c.table4_at_fixed_point).count();
    eprintln!(
        "{} cases: never exact; memory periods {periods:?}; memory repeats by step {max_repeat}; \
         exact pairs at the fixed point {}..={} of 25; Table 4 reached in {} (median step {}, \
         quartiles {} / {}, max {}), still held at the fixed point in {table4_kept}; \
         {} distinct cycles, {full} through every state; the Bellman rule on the same walks: \
         exact in {} (median step {}, max {})",
        cases.len(),
        exact_pairs.iter().min().unwrap(),
        exact_pairs.iter().max().unwrap(),
        table4.len(),
        median(&table4),
        table4.get(table4.len() / 4).copied().unwrap_or(0),
        table4.get(3 * table4.len() / 4).copied().unwrap_or(0),
        table4.last().copied().unwrap_or(0),
        cycles.len(),
        bellman_exact.len(),
        median(&bellman_exact),
        bellman_exact.last().copied().unwrap_or(0),
    );
    assert_eq!(cases.len(), 160);
    // The prototype's findings (an independent implementation): one
    // 18-step cycle; Table 4 in 149 of 160 cases, median 24 steps.
    assert_eq!(periods.keys().copied().collect::<Vec<_>>(), vec![18]);
    assert_eq!(table4.len(), 149);
    assert_eq!(median(&table4), 24);
    // Measured here: every case falls into the same cycle, through all five
    // states. A state's last action is part of the memory and flips at each
    // visit, so the cycle visits each of its states an even number of times
    // and takes every action there: it traverses every edge once per period,
    // which is what the Bellman rule needs to become exact (see
    // tests/it/properties.rs); the paper rule only records walked segments.
    assert_eq!(cycles.len(), 1);
    assert_eq!(full, 160);
    assert_eq!(bellman_exact.len(), 160);
}
