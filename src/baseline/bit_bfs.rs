//! Breadth-first search backward from 64 goals at once, one bit per goal
//! (multi-source BFS in the manner of Then et al., "The More the Merrier",
//! VLDB 2014).
//!
//! A search per goal looks at every transition once per goal. Here a state
//! holds a word whose bit `i` says that goal `i` has reached it, so one look
//! at a transition serves every goal whose search is at that state at that
//! level. Goals that lie close together reach a state at nearly the same
//! level, so the goals of a batch are chosen as a ball of neighbouring
//! states ([`goal_batches`]), and most looks serve many goals. What is
//! written is exactly what [`GoalSearch::goal_row`](super::bfs::GoalSearch)
//! writes, goal by goal: the level, and the lowest-numbered action leading
//! one level closer.

use crate::distance::Distance;
use crate::table::NO_ACTION;
use crate::world::StateId;
use crate::world::transitions::{NO_EDGE, Predecessors};

/// Goals one search serves: the bits of a word.
pub(crate) const LANES: usize = 64;

/// One goal's row to write: distances and best actions, one per state.
pub(crate) type RowMut<'r, D> = (&'r mut [D], &'r mut [u8]);

/// A breadth-first search of up to [`LANES`] goals at a time over a
/// unit-cost successor list and its reverse.
pub(crate) struct BitSearch<'a, D: Distance> {
    succ: &'a [(StateId, D)],
    pred: &'a Predecessors<D>,
    a_count: usize,
    /// Per state, three sets of goals, kept together because a look at a
    /// state reads them together: the goals whose search is at the state at
    /// this level, those that reach it at the next level, and every goal
    /// that has reached it. The first two swap places from level to level
    /// (see [`Level`]); both are zero for every state not in a list.
    words: Vec<[u64; 3]>,
    front_list: Vec<StateId>,
    next_list: Vec<StateId>,
}

/// Which of a state's [`BitSearch::words`] hold this level's front and the
/// next level's.
#[derive(Clone, Copy)]
struct Level {
    front: usize,
    next: usize,
}

const SEEN: usize = 2;

impl<'a, D: Distance> BitSearch<'a, D> {
    /// Searches over `succ[s * a_count + a] = (next, 1)` for `n` states,
    /// `pred` its reverse. Every cost must be 1.
    pub(crate) fn new(succ: &'a [(StateId, D)], pred: &'a Predecessors<D>, n: usize, a_count: usize) -> Self {
        debug_assert_eq!(succ.len(), n * a_count);
        BitSearch {
            succ,
            pred,
            a_count,
            words: vec![[0; 3]; n],
            front_list: Vec::new(),
            next_list: Vec::new(),
        }
    }

    /// Bytes one search holds besides the lists it reads and the rows it
    /// writes, for `n` states.
    pub(crate) fn scratch_bytes(n: usize) -> u128 {
        n as u128 * (3 * 8 + 2 * std::mem::size_of::<StateId>()) as u128
    }

    /// Writes the row of goal `goals[i]` into `rows[i]` for every `i`, as
    /// [`GoalSearch::goal_row`](super::bfs::GoalSearch::goal_row) would:
    /// the shortest time from each state to the goal (the shortest cycle on
    /// the diagonal) and the lowest-numbered optimal action.
    ///
    /// # Panics
    /// If there are more than [`LANES`] goals, or not one row per goal.
    pub(crate) fn goal_rows(&mut self, goals: &[StateId], rows: &mut [RowMut<'_, D>]) {
        assert!(
            goals.len() <= LANES && goals.len() == rows.len(),
            "one row per goal, at most {LANES}"
        );
        let mut level = Level { front: 0, next: 1 };
        for w in &mut self.words {
            w[SEEN] = 0;
        }
        self.front_list.clear();
        for (i, (&g, (dist, best))) in goals.iter().zip(rows.iter_mut()).enumerate() {
            dist.fill(D::INFINITY);
            best.fill(NO_ACTION);
            // During the search a goal is at 0; its diagonal is set last.
            let g = g as usize;
            dist[g] = D::ZERO;
            let w = &mut self.words[g];
            if w[level.front] == 0 {
                self.front_list.push(g as StateId);
            }
            w[level.front] |= 1 << i;
            w[SEEN] |= 1 << i;
        }
        let one = D::from_cost(1.0).expect("1 is a valid cost");
        let mut d = D::ZERO;
        while !self.front_list.is_empty() {
            d = d.add(one);
            self.spread(level);
            self.settle(level, d, rows);
            for &t in &self.front_list {
                self.words[t as usize][level.front] = 0;
            }
            level = Level {
                front: level.next,
                next: level.front,
            };
            std::mem::swap(&mut self.front_list, &mut self.next_list);
        }
        for (&g, (dist, best)) in goals.iter().zip(rows.iter_mut()) {
            let (g, a) = (g as usize, self.a_count);
            super::bfs::close_cycle(g, &self.succ[g * a..(g + 1) * a], dist, best);
        }
    }

    /// Marks, as the next level's front, every goal's search one step
    /// further back: each state with a transition into the front joins the
    /// goals there that have not reached it yet.
    fn spread(&mut self, level: Level) {
        // Without branches: whether a state gets new goals is a coin toss
        // to the branch predictor. Each state is written to the list, which
        // grows only when the state was not in it yet (so it needs room for
        // one more than every state).
        self.next_list.resize(self.words.len() + 1, 0);
        let mut len = 0;
        for &t in &self.front_list {
            let f = self.words[t as usize][level.front];
            for &s in self.pred.sources_of(t as usize).0 {
                let w = &mut self.words[s as usize];
                let add = f & !w[SEEN];
                let was = w[level.next];
                w[level.next] = was | add;
                w[SEEN] |= add;
                self.next_list[len] = s;
                len += usize::from(was == 0 && add != 0);
            }
        }
        self.next_list.truncate(len);
    }

    /// Writes distance `d` and the best action for every goal that reached
    /// a state at this level: the lowest-numbered action whose next state
    /// is in that goal's front.
    fn settle(&self, level: Level, d: D, rows: &mut [RowMut<'_, D>]) {
        let a_count = self.a_count;
        for &s in &self.next_list {
            let s = s as usize;
            let mut remaining = self.words[s][level.next];
            for (a, &(t, _)) in self.succ[s * a_count..(s + 1) * a_count].iter().enumerate() {
                if t == NO_EDGE {
                    continue;
                }
                let mut bits = self.words[t as usize][level.front] & remaining;
                if bits == 0 {
                    continue;
                }
                remaining &= !bits;
                while bits != 0 {
                    let (dist, best) = &mut rows[bits.trailing_zeros() as usize];
                    dist[s] = d;
                    best[s] = a as u8;
                    bits &= bits - 1;
                }
                if remaining == 0 {
                    break;
                }
            }
            debug_assert_eq!(
                remaining, 0,
                "every goal that reached a state came by one of its actions"
            );
        }
    }
}

/// The goals `goals` (distinct states of a world of `states` states) in
/// batches of at most [`LANES`], each batch a ball of neighbouring states
/// where the world allows it: grown breadth-first over transitions in either
/// direction, through goals only, from the first goal in `goals` not yet
/// taken, and seeded again from the next one when a ball runs out. The
/// batches only decide how the work is shared, never what is written.
pub(crate) fn goal_batches<D: Copy>(
    succ: &[(StateId, D)],
    pred: &Predecessors<D>,
    a_count: usize,
    goals: &[StateId],
    states: usize,
) -> Vec<Vec<StateId>> {
    const NOT_A_GOAL: u32 = u32::MAX;
    let mut local = vec![NOT_A_GOAL; states];
    for (k, &g) in goals.iter().enumerate() {
        local[g as usize] = k as u32;
    }
    let local = |s: StateId| local.get(s as usize).copied().filter(|&k| k != NOT_A_GOAL);
    let mut taken = vec![false; goals.len()];
    let mut batches = Vec::with_capacity(goals.len().div_ceil(LANES));
    let mut batch = Vec::with_capacity(LANES);
    let mut queue: Vec<StateId> = Vec::new();
    for (seed, &seed_state) in goals.iter().enumerate() {
        if taken[seed] {
            continue;
        }
        taken[seed] = true;
        queue.clear();
        queue.push(seed_state);
        let mut head = 0;
        while head < queue.len() && batch.len() < LANES {
            let g = queue[head];
            head += 1;
            batch.push(g);
            let g = g as usize;
            let out = succ[g * a_count..(g + 1) * a_count].iter().map(|&(t, _)| t);
            let into = pred.sources_of(g).0.iter().copied();
            for s in out.chain(into) {
                if let Some(k) = local(s).filter(|&k| !taken[k as usize]) {
                    taken[k as usize] = true;
                    queue.push(s);
                }
            }
        }
        // The ball is full: what it queued but did not take seeds later balls.
        for &s in &queue[head..] {
            if let Some(k) = local(s) {
                taken[k as usize] = false;
            }
        }
        if batch.len() == LANES {
            batches.push(std::mem::replace(&mut batch, Vec::with_capacity(LANES)));
        }
    }
    if !batch.is_empty() {
        batches.push(batch);
    }
    batches
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::bfs::GoalSearch;

    /// A random directed unit-cost world: `n` states, `a` actions, some
    /// transitions missing, some self-loops and repeated targets.
    fn world(n: usize, a: usize, seed: u64) -> Vec<(StateId, u16)> {
        let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        (0..n * a)
            .map(|i| match next() % 8 {
                0 => (NO_EDGE, 1),
                1 => ((i / a) as StateId, 1),
                // Mostly near neighbours, so that balls of goals matter.
                2..=5 => (((i / a + (next() % 5) as usize) % n) as StateId, 1),
                _ => ((next() % n as u64) as StateId, 1),
            })
            .collect()
    }

    fn check(n: usize, a: usize, seed: u64) {
        let succ = world(n, a, seed);
        let pred = Predecessors::new(&succ, n, a);
        let mut one = GoalSearch::new(&succ, &pred, n, a, true);
        let mut many = BitSearch::new(&succ, &pred, n, a);
        // Every goal, and every third goal (a subset, as the evaluation asks).
        let all: Vec<StateId> = (0..n as StateId).collect();
        let some: Vec<StateId> = all.iter().copied().filter(|g| g % 3 == 1).collect();
        let mut batches = goal_batches(&succ, &pred, a, &all, n);
        let mut covered: Vec<StateId> = batches.concat();
        covered.sort_unstable();
        assert_eq!(covered, all, "every goal in one batch");
        let subset = goal_batches(&succ, &pred, a, &some, n);
        let mut covered: Vec<StateId> = subset.concat();
        covered.sort_unstable();
        assert_eq!(
            covered, some,
            "every goal of the subset in one batch, and no other"
        );
        batches.extend(subset);
        let (mut want_d, mut want_b) = (vec![0u16; n], vec![0u8; n]);
        for goals in batches {
            assert!(!goals.is_empty() && goals.len() <= LANES);
            let mut store: Vec<(Vec<u16>, Vec<u8>)> =
                goals.iter().map(|_| (vec![7; n], vec![7; n])).collect();
            let mut rows: Vec<RowMut<'_, u16>> =
                store.iter_mut().map(|(d, b)| (&mut d[..], &mut b[..])).collect();
            many.goal_rows(&goals, &mut rows);
            for (&g, (d, b)) in goals.iter().zip(&store) {
                one.goal_row(g as usize, &mut want_d, &mut want_b);
                assert_eq!(
                    (d, b),
                    (&want_d, &want_b),
                    "goal {g} of {n} states, {a} actions, seed {seed}"
                );
            }
        }
    }

    #[test]
    fn rows_match_the_search_per_goal() {
        for seed in 0..40 {
            check(1 + (seed as usize * 37) % 300, 1 + seed as usize % 5, seed);
        }
        check(1, 1, 99);
        check(64, 2, 100);
        check(65, 3, 101);
    }
}
