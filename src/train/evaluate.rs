//! Evaluation that a stop request cuts short: [`crate::eval::evaluate_sampled`],
//! looking at a stop flag between goals, so that a signal during an
//! exactness check or a final evaluation of a big world ends it within a
//! fraction of a second.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::distance::Distance;
use crate::eval::{Evaluation, reachable_from, same_distance};
use crate::exploit;
use crate::table::Table;
use crate::world::Model;

/// [`evaluate_sampled`](crate::eval::evaluate_sampled), the same numbers,
/// unless `stop` becomes non-zero: then `Err` with its value, at the next
/// goal.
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
    use crate::eval::evaluate_sampled;
    use crate::learn::{ExplorerKind, Learner, Rule, run};
    use crate::rng::SeededRng;
    use rand::SeedableRng;

    #[test]
    fn the_same_numbers_as_evaluate_sampled_or_a_stop() {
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
