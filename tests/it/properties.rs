//! Properties on small random graph worlds (1–8 states, 1–4 actions, random
//! successors; unit, integer 1..5 and real costs), each world written as
//! graph text and read back with `GraphWorld::parse`.
//!
//! - the baselines agree with each other and with a brute-force
//!   bounded-length relaxation, and their best actions are optimal;
//! - a learned table is never below the truth and has a best action for
//!   every finite entry;
//! - following a learned table's best actions is a Lyapunov descent that
//!   reaches the goal within the learned time;
//! - once the walk has taken every edge N times the Bellman, forward and
//!   both rules are exact, and once it has taken every edge once the model
//!   rule and consolidation are; at every such cover each entry is bounded by the cheapest walk of
//!   that many transitions.
//!
//! Every rule, every explorer, with and without consolidation, and every
//! distance type the costs fit (u16, u32, f64) are drawn.

// Distances are indexed by (source, goal) state pairs throughout.
#![allow(clippy::needless_range_loop)]

use asad::baseline::{all_pairs_bfs, floyd_warshall};
use asad::eval::{evaluate, same_distance};
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::GraphWorld;
use asad::{Distance, Model, SeededRng, Table, World, exploit};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rand::SeedableRng;

use crate::common::trained;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Costs {
    Unit,
    Integer,
    Real,
}

/// A random world: `succ[s * a + act]` and `cost[s * a + act]` for the
/// state written `s{s}`.
#[derive(Clone, Debug)]
struct Spec {
    n: usize,
    a: usize,
    succ: Vec<usize>,
    cost: Vec<f64>,
}

impl Spec {
    fn text(&self) -> String {
        let mut text = String::new();
        for s in 0..self.n {
            for act in 0..self.a {
                let i = s * self.a + act;
                // `{}` prints an f64 that parses back to the same value.
                text.push_str(&format!("s{s} a{act} s{} {}\n", self.succ[i], self.cost[i]));
            }
        }
        text
    }

    fn world(&self) -> GraphWorld {
        GraphWorld::parse(&self.text(), "proptest").expect("generated worlds are well formed")
    }
}

fn cost_strategy(costs: Costs) -> BoxedStrategy<f64> {
    match costs {
        Costs::Unit => Just(1.0).boxed(),
        Costs::Integer => (1u32..=5).prop_map(f64::from).boxed(),
        Costs::Real => (0.05f64..10.0).boxed(),
    }
}

fn any_costs() -> impl Strategy<Value = Costs> {
    prop_oneof![Just(Costs::Unit), Just(Costs::Integer), Just(Costs::Real)]
}

/// Any world of 1–8 states and 1–4 actions with the given costs.
fn spec(costs: Costs) -> impl Strategy<Value = Spec> {
    (1usize..=8, 1usize..=4).prop_flat_map(move |(n, a)| {
        (
            proptest::collection::vec(0..n, n * a),
            proptest::collection::vec(cost_strategy(costs), n * a),
        )
            .prop_map(move |(succ, cost)| Spec { n, a, succ, cost })
    })
}

/// A strongly connected world: a random Hamiltonian cycle, each of its edges
/// on a random action, is written over random successors.
fn strongly_connected_spec(costs: Costs) -> impl Strategy<Value = Spec> {
    spec(costs).prop_flat_map(|s| {
        let order = Just((0..s.n).collect::<Vec<usize>>()).prop_shuffle();
        let on_action = proptest::collection::vec(0..s.a, s.n);
        (Just(s), order, on_action).prop_map(|(mut s, order, on_action)| {
            for i in 0..s.n {
                s.succ[order[i] * s.a + on_action[i]] = order[(i + 1) % s.n];
            }
            s
        })
    })
}

/// Every rule: the model-free ones and the model-based oracle.
fn rule() -> impl Strategy<Value = Rule> {
    proptest::sample::select(Rule::ALL.to_vec())
}

/// Every built-in explorer: the paper's `Different`, uniform `Random`, and
/// the others, which read the table and so also test it under use.
fn explorer() -> impl Strategy<Value = ExplorerKind> {
    proptest::sample::select(ExplorerKind::ALL.to_vec())
}

/// `a <= b`, allowing for real costs summed in a different order.
fn le(a: f64, b: f64) -> bool {
    a <= b || same_distance(a, b)
}

/// `f[h][x][g]`: the cheapest walk of 1 to `h` transitions from `x` to `g`
/// (`h = 0..=n`; `f[0]` is all infinite). Brute force, independent of the
/// library. Positive costs make every optimal walk a simple path or simple
/// cycle, so `f[n]` is the truth, diagonal included.
fn bounded_walks(w: &GraphWorld) -> Vec<Vec<Vec<f64>>> {
    let n = w.state_count();
    let mut f = vec![vec![vec![f64::INFINITY; n]; n]];
    for _ in 0..n {
        let prev = f.last().unwrap();
        let mut next = prev.clone();
        for (x, row) in next.iter_mut().enumerate() {
            for act in 0..w.action_count() {
                let step = w.step(x as u32, act);
                let y = step.to as usize;
                row[y] = row[y].min(step.cost);
                for g in 0..n {
                    row[g] = row[g].min(step.cost + prev[y][g]);
                }
            }
        }
        f.push(next);
    }
    f
}

/// Checks that a baseline table (row `i` = state `i`) has the truth's
/// distances and only optimal best actions:
/// `cost(x, a) + d(next, g) == d(x, g)` with `d(g, g) = 0` in that formula.
fn check_baseline<D: Distance>(
    w: &GraphWorld,
    t: &Table<D>,
    truth: &[Vec<f64>],
    what: &str,
) -> Result<(), TestCaseError> {
    let n = w.state_count();
    for x in 0..n {
        for g in 0..n {
            let d = t.get(x, g).to_f64();
            prop_assert!(
                same_distance(d, truth[x][g]),
                "{what} {}: d({x},{g}) = {d}, truth {}",
                D::NAME,
                truth[x][g]
            );
            match t.best(x, g) {
                None => prop_assert!(!d.is_finite(), "{what}: no action for finite d({x},{g})"),
                Some(a) => {
                    prop_assert!(d.is_finite(), "{what}: action for infinite d({x},{g})");
                    let step = w.step(x as u32, a);
                    let rest = if step.to as usize == g {
                        0.0
                    } else {
                        truth[step.to as usize][g]
                    };
                    prop_assert!(
                        same_distance(step.cost + rest, truth[x][g]),
                        "{what}: action {a} from {x} toward {g} costs {} + {rest}, optimum {}",
                        step.cost,
                        truth[x][g]
                    );
                }
            }
        }
    }
    Ok(())
}

fn baselines_agree<D: Distance>(w: &GraphWorld, truth: &[Vec<f64>]) -> Result<(), TestCaseError> {
    let bfs = all_pairs_bfs::<D, _>(w, u128::MAX).unwrap();
    let fw = floyd_warshall::<D, _>(w, u128::MAX).unwrap();
    check_baseline(w, &bfs, truth, "BFS/Dijkstra")?;
    check_baseline(w, &fw, truth, "Floyd–Warshall")?;
    Ok(())
}

/// Learns for `steps` steps from `seed`, consolidating once every known
/// action has been tried if `consolidate`.
fn learn<D: Distance>(
    w: &GraphWorld,
    (rule, consolidate): (Rule, bool),
    explorer: ExplorerKind,
    seed: u64,
    steps: u64,
) -> Table<D> {
    let learner = Learner::<D>::new(rule, w.action_count()).with_consolidation(consolidate);
    trained(w, learner, explorer, seed, steps).into_table()
}

fn never_below_truth<D: Distance>(t: &Table<D>, truth: &[Vec<f64>]) -> Result<(), TestCaseError> {
    let mut known = 0;
    for (fr, gr, d, best) in t.known_pairs() {
        let (x, g) = (t.state(fr) as usize, t.state(gr) as usize);
        let d = d.to_f64();
        prop_assert!(
            le(truth[x][g], d),
            "{}: learned d({x},{g}) = {d} below truth {}",
            D::NAME,
            truth[x][g]
        );
        prop_assert!(best.is_some(), "{}: d({x},{g}) = {d} but no best action", D::NAME);
        known += 1;
    }
    // A walk of at least one step always teaches its first transition.
    prop_assert!(known > 0 || t.len() <= 1);
    Ok(())
}

/// For every learned pair: `exploit::walk`, and an independent step-by-step
/// walk, reach the goal within the learned time, and the learned time to go
/// strictly decreases at every step (by at least the step's cost).
fn lyapunov<D: Distance>(w: &GraphWorld, t: &Table<D>) -> Result<(), TestCaseError> {
    for (from_row, goal_row, d, _) in t.known_pairs() {
        let (x, g) = (t.state(from_row), t.state(goal_row));
        let path = exploit::walk(w, t, x, g);
        prop_assert!(path.is_ok(), "walk {x}->{g}: {:?}", path.err());
        let path = path.unwrap();
        prop_assert!(
            le(path.cost, d.to_f64()),
            "walk {x}->{g} costs {} > learned {:?}",
            path.cost,
            d
        );

        let (mut state, mut row, mut remaining) = (x, from_row, d);
        let mut states = vec![x];
        let mut total = 0.0;
        loop {
            prop_assert!(states.len() <= t.len() + 1, "no arrival {x}->{g}: {states:?}");
            let a = t.best(row, goal_row);
            prop_assert!(a.is_some(), "no best action at {state} toward {g}");
            let step = w.step(state, a.unwrap());
            total += step.cost;
            states.push(step.to);
            if step.to == g {
                prop_assert!(le(step.cost, remaining.to_f64()));
                break;
            }
            let next = t.row_of(step.to);
            prop_assert!(next.is_some(), "best action leads to unvisited {}", step.to);
            let next = next.unwrap();
            let to_go = t.get(next, goal_row);
            prop_assert!(
                to_go < remaining,
                "{x}->{g}: at {} {:?} is not below {:?}",
                step.to,
                to_go,
                remaining
            );
            prop_assert!(le(step.cost + to_go.to_f64(), remaining.to_f64()));
            (state, row, remaining) = (step.to, next, to_go);
        }
        prop_assert_eq!(&states, &path.states);
        prop_assert!(le(total, d.to_f64()));
    }
    Ok(())
}

/// Runs `check` with every distance type the costs fit.
macro_rules! for_each_distance {
    ($costs:expr, $d:ident => $body:block) => {{
        {
            type $d = f64;
            $body
        }
        if $costs != Costs::Real {
            {
                type $d = u16;
                $body
            }
            {
                type $d = u32;
                $body
            }
        }
    }};
}

fn costs_and_spec() -> impl Strategy<Value = (Costs, Spec)> {
    any_costs().prop_flat_map(|c| (Just(c), spec(c)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn floyd_warshall_equals_bfs_and_both_act_optimally((costs, s) in costs_and_spec()) {
        let w = s.world();
        let f = bounded_walks(&w);
        let truth = &f[w.state_count()];
        // An independent brute force agrees with BFS/Dijkstra; FW must too.
        for_each_distance!(costs, D => { baselines_agree::<D>(&w, truth)?; });
    }

    #[test]
    fn learned_distance_is_never_below_truth(
        (costs, s) in costs_and_spec(), rule in (rule(), any::<bool>()), explorer in explorer(),
        seed in any::<u64>(), steps in 0u64..600,
    ) {
        let w = s.world();
        let truth = bounded_walks(&w).pop().unwrap();
        for_each_distance!(costs, D => {
            never_below_truth(&learn::<D>(&w, rule, explorer, seed, steps), &truth)?;
        });
    }

    #[test]
    fn following_best_actions_is_a_lyapunov_descent(
        (costs, s) in costs_and_spec(), rule in (rule(), any::<bool>()), explorer in explorer(),
        seed in any::<u64>(), steps in 0u64..600,
    ) {
        let w = s.world();
        for_each_distance!(costs, D => { lyapunov(&w, &learn::<D>(&w, rule, explorer, seed, steps))?; });
    }
}

/// Steps allowed for a walk to cover every edge of a world N times. The
/// property does not depend on it: exactness is asserted at the step where
/// the deciding cover completes, whenever that is. It only bounds the running
/// time, and no fixed cap can be a theorem (a "combination lock" world needs
/// about A^N steps per cover under a uniform explorer). Measured by running
/// this test with 20,000 cases and printing the steps each case used: the
/// latest that any case which must finish completed was step 14,443 (uniform
/// explorer; 18,607 in an earlier 20,000-case run of the Bellman rule alone),
/// so the cap leaves a margin of more than 15.
const COVER_CAP: u64 = 300_000;

/// Which learners become exact after how many complete edge covers of a
/// strongly connected world (the walk split into consecutive segments that
/// each take every (state, action) edge at least once):
///
/// - `Rule::Bellman` after N covers. Claim: after `h` covers every entry is
///   at most `f_h`, the cheapest walk of at most `h` transitions. `h = 1`:
///   taking `x -a-> y` makes the paper rule record `d(x, y) <= cost(x, a)`.
///   `h -> h+1`: the cheapest walk of at most `h+1` transitions is one of at
///   most `h` (already bounded), or `x -a-> y` then one of at most `h` from
///   `y`; cover `h+1` takes `x -a-> y` after `d(y, ·) <= f_h(y, ·)` holds and
///   the backup gives `d(x, g) <= cost + d(y, g)`. Entries never increase.
///   With positive costs `f_N` is the truth, and learned is never below it.
/// - `Rule::Forward` and `Rule::Both` after N covers too, by the same
///   induction on a walk's *last* edge: cover `h+1` takes `y -a-> g` after
///   `d(·, y) <= f_h(·, y)` holds, and the forward relaxation gives
///   `d(x, g) <= d(x, y) + cost`.
/// - `Rule::Model` after 1 cover, once refreshed: it has then seen every edge.
/// - any rule with consolidation after 1 cover: the cover's last new edge
///   is the moment every known action has been tried, the table holds every
///   edge as a one-step bound, and its closure is the truth.
///
/// `Rule::Paper` alone has no such bound: it records only walked segments.
fn covers_needed(rule: Rule, consolidate: bool, n: usize) -> Option<usize> {
    match (rule, consolidate) {
        (_, true) | (Rule::Model, false) => Some(1),
        (Rule::Bellman | Rule::Forward | Rule::Both, false) => Some(n),
        _ => None,
    }
}

fn exact_after_covers<D: Distance>(
    w: &GraphWorld,
    (rule, consolidate): (Rule, bool),
    explorer: ExplorerKind,
    seed: u64,
    must_finish: bool,
) -> Result<u64, TestCaseError> {
    let n = w.state_count();
    let a_count = w.action_count();
    let needed = covers_needed(rule, consolidate, n).expect("a rule with a bound");
    let f = bounded_walks(w);
    let truth_table = all_pairs_bfs::<D, _>(w, u128::MAX).unwrap();
    let mut learner = Learner::<D>::new(rule, a_count).with_consolidation(consolidate);
    let mut ex = explorer.build::<D>();
    let mut rng = SeededRng::seed_from_u64(seed);
    learn::run(w, &mut learner, &mut *ex, &mut rng, 0, |_| {}).unwrap();
    let mut covered = vec![false; n * a_count];
    let mut left = n * a_count;
    let mut covers = 0;
    for step in 1..=COVER_CAP {
        let state = learner.current_state().unwrap();
        let action = ex.choose(&learner, &mut rng);
        learner.observe(action, w.step(state, action)).unwrap();
        let edge = state as usize * a_count + action;
        if !covered[edge] {
            covered[edge] = true;
            left -= 1;
        }
        if left > 0 {
            continue;
        }
        covers += 1;
        covered.fill(false);
        left = n * a_count;
        learner.refresh();
        let t = learner.table();
        prop_assert_eq!(t.len(), n);
        for x in 0..n {
            for g in 0..n {
                let d = t.distance(x as u32, g as u32).unwrap().to_f64();
                let bound = f[covers.min(n)][x][g];
                prop_assert!(
                    le(d, bound),
                    "after {covers} covers (step {step}): d({x},{g}) = {d} > {bound}"
                );
            }
        }
        if covers >= needed {
            // Exact from here on: entries never increase, nor fall below the truth.
            let ev = evaluate(w, t, &truth_table, false);
            prop_assert!(
                ev.is_exact(),
                "not exact after {covers} covers (step {step}): {ev:?}"
            );
        }
        if covers == needed.max(2) {
            return Ok(step);
        }
    }
    prop_assert!(
        !must_finish,
        "{needed} edge covers not completed in {COVER_CAP} steps"
    );
    Ok(COVER_CAP)
}

fn rule_with_a_cover_bound() -> impl Strategy<Value = (Rule, bool)> {
    (rule(), any::<bool>()).prop_filter("the paper rule alone has no cover bound", |&(r, c)| {
        covers_needed(r, c, 1).is_some()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn exact_after_enough_edge_covers(
        costs in any_costs().prop_flat_map(|c| (Just(c), strongly_connected_spec(c))),
        rule in rule_with_a_cover_bound(), explorer in explorer(), seed in any::<u64>(),
    ) {
        let (costs, s) = costs;
        let w = s.world();
        // With two actions the paper's explorer strictly alternates and may
        // lock into a cycle that misses a state, so its covers may never
        // complete; the bounds must still hold at every cover it completes.
        // Every other explorer takes every edge of a strongly connected world
        // again and again.
        let must_finish = !(explorer == ExplorerKind::Different && s.a == 2);
        for_each_distance!(costs, D => { exact_after_covers::<D>(&w, rule, explorer, seed, must_finish)?; });
    }
}
