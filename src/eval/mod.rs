//! Evaluation of a learned table against the world's ground truth, and of
//! Moving AI scenarios against a table ([`scen`]).

pub mod scen;

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::distance::Distance;
use crate::exploit;
use crate::table::Row;
use crate::table::Table;
use crate::world::{Model, StateId};

/// How close a learned table is to the truth, over every (source, goal) pair
/// of states reachable from the walk's start (the table's first row) whose
/// true distance is finite. The diagonal counts: it is the shortest cycle.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// States reachable from the start.
    pub states: usize,
    /// Of those, states the learner has visited.
    pub states_visited: usize,
    /// Pairs with a finite true distance.
    pub pairs: u64,
    /// Pairs whose learned distance equals the truth.
    pub exact: u64,
    /// Pairs with any learned distance.
    pub reached: u64,
    /// Pairs whose learned distance is below the truth: always 0 for a table
    /// learned on this world.
    pub below_truth: u64,
    /// Mean of (learned − true) over reached pairs.
    pub mean_excess: f64,
    /// Pairs whose exploit walk (following best actions) costs exactly the truth.
    pub walks_optimal: u64,
    /// Pairs whose exploit walk reaches the goal at all.
    pub walks_reached: u64,
    /// Pairs whose exploit walk was checked: all of them, a sample, or none.
    pub walks_checked: u64,
}

impl Evaluation {
    /// `exact / pairs` (1 for an empty world).
    pub fn fraction_exact(&self) -> f64 {
        ratio(self.exact, self.pairs)
    }
    /// `walks_optimal / walks_checked`.
    pub fn fraction_walks_optimal(&self) -> f64 {
        ratio(self.walks_optimal, self.walks_checked)
    }
    /// Whether every pair is exact.
    pub fn is_exact(&self) -> bool {
        self.exact == self.pairs
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// Whether two distances agree: exactly for integers, to a relative 1e-9
/// for real costs (sums taken in different orders may differ in the last bits).
pub fn same_distance(learned: f64, truth: f64) -> bool {
    learned == truth || (learned - truth).abs() <= 1e-9 * truth.abs().max(1.0)
}

/// States reachable from `start` in the world's model, in BFS order.
pub fn reachable_from<W: Model + ?Sized>(world: &W, start: StateId) -> Vec<StateId> {
    let mut seen = vec![false; world.state_count()];
    let mut order = vec![start];
    seen[start as usize] = true;
    let mut i = 0;
    while i < order.len() {
        let s = order[i];
        i += 1;
        for a in 0..world.action_count() {
            let t = world.step(s, a).to;
            if !seen[t as usize] {
                seen[t as usize] = true;
                order.push(t);
            }
        }
    }
    order
}

/// Bytes [`evaluate`] takes besides the two tables, for a world of `states`
/// states: the reachable set and its order.
pub fn scratch_bytes(states: usize) -> u128 {
    5 * states as u128
}

/// Compares `learned` with `truth` (a baseline table of the same world, rows
/// indexed by world state). Set `walks` to false to skip the exploit walks,
/// which cost O(pairs × path length).
pub fn evaluate<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    walks: bool,
) -> Evaluation {
    evaluate_sampled(world, learned, truth, if walks { u64::MAX } else { 0 })
}

/// [`evaluate`], walking at most about `max_walks` pairs: every k-th pair in
/// a fixed order, so that learning curves of big worlds stay affordable and
/// reproducible.
pub fn evaluate_sampled<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    max_walks: u64,
) -> Evaluation {
    evaluate_unless_stopped(world, learned, truth, max_walks, None).expect("nothing stops it")
}

/// [`evaluate_sampled`], unless `stop` becomes non-zero: it is looked at
/// before each goal, so that a signal during an exactness check or a final
/// evaluation of a big world ends it within a fraction of a second.
///
/// # Errors
/// The stop flag's value, if it was set.
pub fn evaluate_unless_stopped<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
) -> Result<Evaluation, usize> {
    evaluate_with(world, learned, truth, max_walks, stop, WalkBy::Fastest)
}

/// How [`evaluate_with`] finds out where an exploit walk ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WalkBy {
    /// By [`GoalWalks`] where its sums are exact (integer distance types),
    /// else by walking.
    Fastest,
    /// By [`exploit::walk`], pair by pair (what the fast way must equal).
    #[cfg(test)]
    Walking,
}

fn evaluate_with<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
    by: WalkBy,
) -> Result<Evaluation, usize> {
    let stopped = || stop.map_or(0, |f| f.load(Ordering::SeqCst));
    let universe = match learned.states().first() {
        Some(&start) => reachable_from(world, start),
        None => Vec::new(),
    };
    // Rows looked up once, not once per pair.
    let learned_rows: Vec<Option<Row>> = universe.iter().map(|&s| learned.row_of(s)).collect();
    let truth_rows: Vec<Row> = universe
        .iter()
        .map(|&s| truth.row_of(s).expect("truth covers every state"))
        .collect();
    let mut ev = Evaluation {
        states: universe.len(),
        states_visited: learned_rows.iter().filter(|r| r.is_some()).count(),
        pairs: 0,
        exact: 0,
        reached: 0,
        below_truth: 0,
        mean_excess: 0.0,
        walks_optimal: 0,
        walks_reached: 0,
        walks_checked: 0,
    };
    let universe_pairs = (ev.states as u64).pow(2);
    let every = if max_walks == 0 {
        u64::MAX
    } else {
        universe_pairs.div_ceil(max_walks).max(1)
    };
    // Integer costs add up exactly in any order, so a walk's cost can be
    // shared by every walk through the same state (one pass per goal).
    // Real costs are summed in walking order, as `exploit::walk` does.
    let share = by == WalkBy::Fastest && D::NAME != "f64";
    let mut walks = GoalWalks::new(learned.len());
    let mut index = 0u64;
    let mut excess_sum = 0.0;
    for (&goal, &tg) in universe.iter().zip(&truth_rows) {
        match stopped() {
            0 => {}
            why => return Err(why),
        }
        let lg = learned.row_of(goal);
        if let Some(lg) = lg {
            walks.reset(lg);
        }
        for ((&from, &lf), &tf) in universe.iter().zip(&learned_rows).zip(&truth_rows) {
            let t = truth.get(tf, tg).to_f64();
            index += 1;
            if !t.is_finite() {
                continue;
            }
            let walk = index.is_multiple_of(every);
            ev.walks_checked += u64::from(walk);
            ev.pairs += 1;
            let (Some(lf), Some(lg)) = (lf, lg) else {
                continue;
            };
            let l = learned.get(lf, lg).to_f64();
            if !l.is_finite() {
                continue;
            }
            ev.reached += 1;
            if same_distance(l, t) {
                ev.exact += 1;
            } else if l < t {
                ev.below_truth += 1;
            }
            excess_sum += l - t;
            if !walk {
                continue;
            }
            let cost = if share {
                walks.cost(world, learned, lf, goal)
            } else {
                exploit::walk(world, learned, from, goal).ok().map(|p| p.cost)
            };
            if let Some(cost) = cost {
                ev.walks_reached += 1;
                ev.walks_optimal += u64::from(same_distance(cost, t));
            }
        }
    }
    ev.mean_excess = if ev.reached == 0 {
        0.0
    } else {
        excess_sum / ev.reached as f64
    };
    Ok(ev)
}

/// Where the exploit walks toward one goal end, shared between the walks
/// that pass through the same state: each state's step is taken once per
/// goal, O(N) for all N walks instead of O(N · path length). It applies
/// [`exploit::walk`]'s rules step by step: a walk fails where a row has no
/// best action, leads to a state the table does not know, or does not bring
/// the learned distance down; it ends where it reaches the goal.
struct GoalWalks {
    goal_row: Row,
    /// Per learned row: not yet known, fails, or the cost to the goal.
    end: Vec<WalkEnd>,
    /// Rows whose end waits for the next row's (a walk being followed).
    trail: Vec<(Row, f64)>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum WalkEnd {
    Unknown,
    Fails,
    Reaches(f64),
}

impl GoalWalks {
    fn new(rows: usize) -> Self {
        GoalWalks {
            goal_row: 0,
            end: vec![WalkEnd::Unknown; rows],
            trail: Vec::new(),
        }
    }

    fn reset(&mut self, goal_row: Row) {
        self.goal_row = goal_row;
        self.end.fill(WalkEnd::Unknown);
    }

    /// The cost of the walk from row `from` to `goal` (whose row is the one
    /// given to [`reset`](Self::reset)), `None` if it fails.
    fn cost<W: Model + ?Sized, D: Distance>(
        &mut self,
        world: &W,
        table: &Table<D>,
        from: Row,
        goal: StateId,
    ) -> Option<f64> {
        if from != self.goal_row {
            // Its first step is checked as any later one would be.
            return self.follow(world, table, from, goal);
        }
        // From the goal itself the walk is a cycle: its first step starts
        // it, where a walk passing the goal would end.
        match self.step(world, table, from, goal) {
            Step::Fails => None,
            Step::Arrives(cost) => Some(cost),
            Step::To(next, cost) => self.follow(world, table, next, goal).map(|rest| cost + rest),
        }
    }

    /// The end of the walk from row `row` (not the goal's) onward.
    fn follow<W: Model + ?Sized, D: Distance>(
        &mut self,
        world: &W,
        table: &Table<D>,
        row: Row,
        goal: StateId,
    ) -> Option<f64> {
        self.trail.clear();
        let mut at = row;
        // Follow steps until a row whose end is known.
        let mut end = loop {
            match self.end[at] {
                WalkEnd::Reaches(c) => break Some(c),
                WalkEnd::Fails => break None,
                WalkEnd::Unknown => {}
            }
            match self.step(world, table, at, goal) {
                Step::Fails => {
                    self.end[at] = WalkEnd::Fails;
                    break None;
                }
                Step::Arrives(cost) => {
                    self.end[at] = WalkEnd::Reaches(cost);
                    break Some(cost);
                }
                Step::To(next, cost) => {
                    self.trail.push((at, cost));
                    at = next;
                }
            }
        };
        // Every row on the way ends where its successor does.
        while let Some((r, cost)) = self.trail.pop() {
            end = end.map(|rest| cost + rest);
            self.end[r] = match end {
                Some(c) => WalkEnd::Reaches(c),
                None => WalkEnd::Fails,
            };
        }
        end
    }

    /// One step of a walk toward `goal` from row `row`, checked as
    /// [`exploit::walk`] checks it.
    fn step<W: Model + ?Sized, D: Distance>(
        &self,
        world: &W,
        table: &Table<D>,
        row: Row,
        goal: StateId,
    ) -> Step {
        let g = self.goal_row;
        let Some(action) = table.best(row, g) else {
            return Step::Fails;
        };
        let to = world.step(table.state(row), action);
        if to.to == goal {
            return Step::Arrives(to.cost);
        }
        let Some(next) = table.row_of(to.to) else {
            return Step::Fails;
        };
        // Written so that an incomparable (NaN) distance fails too.
        let decreases = table.get(next, g).to_f64() < table.get(row, g).to_f64();
        if decreases {
            Step::To(next, to.cost)
        } else {
            Step::Fails
        }
    }
}

enum Step {
    Fails,
    Arrives(f64),
    To(Row, f64),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::learn::{ExplorerKind, Learner, Rule, run};
    use crate::rng::SeededRng;
    use rand::SeedableRng;

    /// The shared walks give what walking every pair does, on tables at
    /// every stage of learning, with every rule (the paper rule's tables
    /// break the Lyapunov property's strictness often, which is where
    /// walks fail), on an arm, a grid with walls and a graph with costs.
    #[test]
    fn shared_walks_end_where_walking_ends() {
        let worlds = ["paper-arm:10", "grid:9x9:0.3:2", "grid:6x6:0.2:1:wrap"];
        for spec in worlds {
            let w = crate::world::load(spec).unwrap().world;
            let truth = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
            for rule in [Rule::Paper, Rule::Forward, Rule::Bellman] {
                let mut l = Learner::<u32>::new(rule, w.action_count());
                let mut rng = SeededRng::seed_from_u64(11);
                let mut explorer = ExplorerKind::Random.build();
                let mut checked = 0;
                for steps in [30, 200, 1_000, 4_000, 20_000] {
                    run(&*w, &mut l, &mut *explorer, &mut rng, steps, |_| {}).unwrap();
                    for walks in [u64::MAX, 37] {
                        let fast = evaluate_with(&*w, l.table(), &truth, walks, None, WalkBy::Fastest);
                        let slow = evaluate_with(&*w, l.table(), &truth, walks, None, WalkBy::Walking);
                        assert_eq!(fast, slow, "{spec} {} after {steps} more steps", rule.name());
                        checked += fast.unwrap().walks_checked;
                    }
                }
                assert!(checked > 0);
            }
        }
        // A table of another world: walks fail on the way.
        let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
        let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
        let foreign = all_pairs_bfs::<u16, _>(&*b, u128::MAX).unwrap();
        let truth = all_pairs_bfs::<u16, _>(&*a, u128::MAX).unwrap();
        let fast = evaluate_with(&*a, &foreign, &truth, u64::MAX, None, WalkBy::Fastest).unwrap();
        let slow = evaluate_with(&*a, &foreign, &truth, u64::MAX, None, WalkBy::Walking).unwrap();
        assert_eq!(fast, slow);
        assert!(
            fast.walks_reached < fast.walks_checked,
            "some walks fail: {fast:?}"
        );
    }

    /// Hand-made tables where a step keeps the distance (the walk must
    /// fail there), has no action, or leaves the table.
    #[test]
    fn shared_walks_fail_where_walking_fails() {
        use crate::world::World as _;
        let w = crate::world::GraphWorld::parse("a x b\nb x c\nc x d\nd x d\n", "line").unwrap();
        let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| w.state_by_label(s).unwrap());
        // (from, goal, distance, best action)
        type Entry = (StateId, StateId, u16, Option<usize>);
        let cases: [&[Entry]; 3] = [
            // a -> b keeps the distance 2: fails (and so does every walk through a).
            &[(a, d, 2, Some(0)), (b, d, 2, Some(0)), (c, d, 1, Some(0))],
            // b has a distance but no action.
            &[(a, d, 3, Some(0)), (b, d, 2, None), (c, d, 1, Some(0))],
            // Every step decreases: walks reach d, through the shared part.
            &[
                (a, d, 3, Some(0)),
                (b, d, 2, Some(0)),
                (c, d, 1, Some(0)),
                (d, d, 1, Some(0)),
            ],
        ];
        for (i, entries) in cases.iter().enumerate() {
            let mut t = Table::<u16>::with_states(1, &[a, b, c, d], u128::MAX).unwrap();
            for &(s, g, dist, action) in entries.iter() {
                let (rs, rg) = (t.row_of(s).unwrap(), t.row_of(g).unwrap());
                t.set(rs, rg, dist, action);
            }
            let fast = evaluate_with(&w, &t, &truth, u64::MAX, None, WalkBy::Fastest).unwrap();
            let slow = evaluate_with(&w, &t, &truth, u64::MAX, None, WalkBy::Walking).unwrap();
            assert_eq!(fast, slow, "case {i}");
        }
    }

    #[test]
    fn a_stop_ends_an_evaluation_and_no_stop_changes_nothing() {
        let w = crate::world::load("paper-arm:12").unwrap().world;
        let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        let mut l = Learner::<u16>::new(Rule::Paper, w.action_count());
        let mut rng = SeededRng::seed_from_u64(3);
        run(
            &*w,
            &mut l,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            3_000,
            |_| {},
        )
        .unwrap();
        for walks in [0, 50, u64::MAX] {
            let want = evaluate_sampled(&*w, l.table(), &truth, walks);
            assert!(
                want.pairs > 0 && want.exact < want.pairs,
                "a partly learned table"
            );
            let flag = AtomicUsize::new(0);
            assert_eq!(
                evaluate_unless_stopped(&*w, l.table(), &truth, walks, Some(&flag)),
                Ok(want)
            );
        }
        let flag = AtomicUsize::new(15);
        assert_eq!(
            evaluate_unless_stopped(&*w, l.table(), &truth, 0, Some(&flag)),
            Err(15)
        );
    }
}
