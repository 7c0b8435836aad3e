//! Evaluation of a learned table against the world's ground truth, and of
//! Moving AI scenarios against a table ([`scen`]).

pub mod scen;

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::distance::Distance;
use crate::exploit;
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
    let stopped = || stop.map_or(0, |f| f.load(Ordering::SeqCst));
    let universe = match learned.states().first() {
        Some(&start) => reachable_from(world, start),
        None => Vec::new(),
    };
    let mut ev = Evaluation {
        states: universe.len(),
        states_visited: universe.iter().filter(|&&s| learned.row_of(s).is_some()).count(),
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
    let mut index = 0u64;
    let mut excess_sum = 0.0;
    for &goal in &universe {
        match stopped() {
            0 => {}
            why => return Err(why),
        }
        let tg = truth.row_of(goal).expect("truth covers every state");
        let lg = learned.row_of(goal);
        for &from in &universe {
            let t = truth
                .get(truth.row_of(from).expect("truth covers every state"), tg)
                .to_f64();
            index += 1;
            if !t.is_finite() {
                continue;
            }
            let walk = index.is_multiple_of(every);
            ev.walks_checked += u64::from(walk);
            ev.pairs += 1;
            let l = match (learned.row_of(from), lg) {
                (Some(lf), Some(lg)) => learned.get(lf, lg).to_f64(),
                _ => f64::INFINITY,
            };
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
            if walk && let Ok(path) = exploit::walk(world, learned, from, goal) {
                ev.walks_reached += 1;
                ev.walks_optimal += u64::from(same_distance(path.cost, t));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::learn::{ExplorerKind, Learner, Rule, run};
    use crate::rng::SeededRng;
    use rand::SeedableRng;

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
