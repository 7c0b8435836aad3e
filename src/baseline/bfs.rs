//! All-pairs shortest times by one backward search per goal: breadth-first
//! search on unit-cost worlds, Dijkstra otherwise.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};

use super::bit_bfs::{BitSearch, LANES, RowMut, goal_batches};
use super::{all_states, successors};
use crate::distance::Distance;
use crate::error::Result;
use crate::table::{Table, table_bytes};
use crate::world::transitions::Predecessors;
use crate::world::{CostKind, Model, StateId};

/// Exact shortest times and best actions between all pairs of states.
///
/// For each goal it searches backward from the goal, then sets each state's
/// entry to the best `cost(s, a) + d(next(s, a), goal)` over its actions, so
/// the diagonal is the shortest cycle and the best action is the lowest-numbered
/// optimal one.
///
/// # Complexity
/// O(N·(N·A)) time for unit costs, O(N·(N·A)·log N) otherwise; O(N·A) memory
/// besides the table.
///
/// # Errors
/// [`Error::TooLarge`](crate::Error::TooLarge) when the table exceeds `limit`
/// bytes; [`Error::OutOfMemory`](crate::Error::OutOfMemory) when the system
/// refuses its memory; [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable) when a cost does not fit `D`.
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let t = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
/// let (c, e) = (w.state_by_label("C").unwrap(), w.state_by_label("E").unwrap());
/// assert_eq!(t.distance(c, e), Some(1));
/// assert_eq!(t.distance(c, c), Some(3)); // shortest cycle through C
/// ```
pub fn all_pairs_bfs<D: Distance, W: Model + ?Sized>(world: &W, limit: u128) -> Result<Table<D>> {
    let never = AtomicUsize::new(0);
    Ok(all_pairs_bfs_unless_stopped(world, limit, &never)?.expect("nothing stops it"))
}

/// [`all_pairs_bfs`], giving up (`Ok(None)`) soon after `stop` becomes
/// non-zero: it is looked at before each goal's search, so a signal stops
/// even a search of hours within about one goal's time.
///
/// # Errors
/// As [`all_pairs_bfs`].
pub fn all_pairs_bfs_unless_stopped<D: Distance, W: Model + ?Sized>(
    world: &W,
    limit: u128,
    stop: &AtomicUsize,
) -> Result<Option<Table<D>>> {
    let n = world.state_count();
    let mut table = Table::<D>::with_states(world.action_count(), &all_states(n), limit)?;
    let succ = successors::<D, W>(world)?;
    let done = solve_unless_stopped(&mut table, &succ, world.cost_kind() == CostKind::Unit, stop);
    Ok(done.then_some(table))
}

/// Bytes [`all_pairs_bfs`] takes for a world of `states` states and
/// `actions` actions: its table ([`table_bytes`]) and the memory of its
/// searches (the successor list, its reverse, and per thread a distance
/// row and a queue).
pub fn all_pairs_bfs_bytes<D: Distance>(states: usize, actions: usize) -> u128 {
    let (n, edges) = (states as u128, states.saturating_mul(actions));
    let succ = edges as u128 * std::mem::size_of::<(u32, D)>() as u128;
    table_bytes::<D>(states)
        + succ
        + Predecessors::<D>::bytes(states, edges)
        + 8 * (n + 1)
        + GoalSearch::<D>::scratch_bytes(states).max(BitSearch::<D>::scratch_bytes(states))
            * search_threads(states) as u128
}

/// How many threads solve the goals of a table of `n` rows
/// ([`crate::threads`]).
pub(crate) fn search_threads(n: usize) -> usize {
    crate::threads::for_goals(n)
}

/// Marks an unobserved transition in a successor list (the learners' name
/// for it).
pub(crate) use crate::world::transitions::NO_EDGE;

/// Overwrites every entry of `table` with the exact shortest times over the
/// transitions `succ[row * A + action] = (next row, cost)`, where a next row
/// of [`NO_EDGE`] means the transition is unknown. Rows are the table's rows.
/// Returns whether any entry changed (found row by row, without a copy of
/// the table).
pub(crate) fn solve_from_successors<D: Distance>(
    table: &mut Table<D>,
    succ: &[(u32, D)],
    unit: bool,
) -> bool {
    let never = AtomicUsize::new(0);
    solve_goals_unless_stopped(table, succ, unit, &never, true).1
}

/// [`solve_from_successors`], stopping before the next goal once `stop` is
/// non-zero; returns whether every goal was solved.
fn solve_unless_stopped<D: Distance>(
    table: &mut Table<D>,
    succ: &[(u32, D)],
    unit: bool,
    stop: &AtomicUsize,
) -> bool {
    solve_goals_unless_stopped(table, succ, unit, stop, false).0
}

/// Solves every goal row of `table` (see [`solve_from_successors`]);
/// returns whether every goal was solved and, with `compare`, whether any
/// entry changed.
fn solve_goals_unless_stopped<D: Distance>(
    table: &mut Table<D>,
    succ: &[(u32, D)],
    unit: bool,
    stop: &AtomicUsize,
    compare: bool,
) -> (bool, bool) {
    let n = table.len();
    let a_count = table.action_count();
    debug_assert_eq!(succ.len(), n * a_count);
    let pred = Predecessors::new(succ, n, a_count);
    let stride = table.stride();
    let (dist, best) = table.raw_mut();
    let (dist, best) = (&mut dist[..n * stride], &mut best[..n * stride]);
    // Goals are independent: split them over the cores, in contiguous runs
    // of goal rows, each with its own search buffers. The result does not
    // depend on the split.
    if n == 0 || stride == 0 {
        return (true, false); // nothing to solve (and no rows to split)
    }
    let threads = search_threads(n);
    let per = n.div_ceil(threads).max(1);
    let solve_goals = |first: usize, dist: &mut [D], best: &mut [u8]| {
        if unit {
            return solve_goals_bitwise(succ, &pred, first, dist, best, stride, n, a_count, stop, compare);
        }
        let mut search = GoalSearch::new(succ, &pred, n, a_count, unit);
        let mut changed = false;
        // With `compare`, each row is solved beside the old one first.
        let (mut new_dist, mut new_best) = if compare {
            (vec![D::INFINITY; n], vec![0u8; n])
        } else {
            (Vec::new(), Vec::new())
        };
        for (i, (dist, best)) in dist.chunks_mut(stride).zip(best.chunks_mut(stride)).enumerate() {
            if stop.load(AtomicOrdering::Relaxed) != 0 {
                return (false, changed);
            }
            let (dist, best) = (&mut dist[..n], &mut best[..n]);
            if compare {
                search.goal_row(first + i, &mut new_dist, &mut new_best);
                if !changed && (new_dist[..] != dist[..] || new_best[..] != best[..]) {
                    changed = true;
                }
                dist.copy_from_slice(&new_dist);
                best.copy_from_slice(&new_best);
            } else {
                search.goal_row(first + i, dist, best);
            }
        }
        (true, changed)
    };
    if threads == 1 {
        return solve_goals(0, dist, best);
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = dist
            .chunks_mut(per * stride)
            .zip(best.chunks_mut(per * stride))
            .enumerate()
            .map(|(k, (dist, best))| {
                let solve_goals = &solve_goals;
                scope.spawn(move || solve_goals(k * per, dist, best))
            })
            .collect();
        // Every thread is joined, whatever the others found.
        let results: Vec<(bool, bool)> = handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect();
        (results.iter().all(|r| r.0), results.iter().any(|r| r.1))
    })
}

/// The goal rows `first..` held in `dist` and `best` (`stride` apart) of a
/// unit-cost world, solved [`LANES`] goals at a time by [`BitSearch`];
/// returns as the per-goal loop of [`solve_goals_unless_stopped`] does.
#[allow(clippy::too_many_arguments)]
fn solve_goals_bitwise<D: Distance>(
    succ: &[(StateId, D)],
    pred: &Predecessors<D>,
    first: usize,
    dist: &mut [D],
    best: &mut [u8],
    stride: usize,
    n: usize,
    a_count: usize,
    stop: &AtomicUsize,
    compare: bool,
) -> (bool, bool) {
    let mut rows: Vec<Option<RowMut<'_, D>>> = dist
        .chunks_mut(stride)
        .zip(best.chunks_mut(stride))
        .map(|(d, b)| Some((&mut d[..n], &mut b[..n])))
        .collect();
    let mut search = BitSearch::new(succ, pred, n, a_count);
    // With `compare`, a batch is solved beside its old rows first.
    let mut fresh: Vec<(Vec<D>, Vec<u8>)> = if compare {
        (0..LANES).map(|_| (vec![D::INFINITY; n], vec![0u8; n])).collect()
    } else {
        Vec::new()
    };
    let mut changed = false;
    let goals: Vec<StateId> = (first..first + rows.len()).map(|g| g as StateId).collect();
    for goals in goal_batches(succ, pred, a_count, &goals, n) {
        if stop.load(AtomicOrdering::Relaxed) != 0 {
            return (false, changed);
        }
        let mut batch: Vec<RowMut<'_, D>> = goals
            .iter()
            .map(|&g| {
                rows[g as usize - first]
                    .take()
                    .expect("each goal is in one batch")
            })
            .collect();
        if compare {
            let mut scratch: Vec<RowMut<'_, D>> = fresh[..goals.len()]
                .iter_mut()
                .map(|(d, b)| (&mut d[..], &mut b[..]))
                .collect();
            search.goal_rows(&goals, &mut scratch);
            for ((old_d, old_b), (new_d, new_b)) in batch.iter_mut().zip(scratch) {
                if !changed && (new_d[..] != old_d[..] || new_b[..] != old_b[..]) {
                    changed = true;
                }
                old_d.copy_from_slice(new_d);
                old_b.copy_from_slice(new_b);
            }
        } else {
            search.goal_rows(&goals, &mut batch);
        }
    }
    (true, changed)
}

/// One goal row of the exact table at a time, from a model's successor list
/// and its reverse: what [`all_pairs_bfs`] computes per goal, for those
/// (the evaluation) that need one goal's truth at a time instead of the
/// whole table in memory.
pub(crate) struct GoalSearch<'a, D: Distance> {
    succ: &'a [(u32, D)],
    pred: &'a Predecessors<D>,
    a_count: usize,
    unit: bool,
    queue: Vec<StateId>,
    heap: BinaryHeap<Entry<D>>,
}

impl<'a, D: Distance> GoalSearch<'a, D> {
    /// Searches over `succ[s * a_count + a] = (next, cost)` for `n` states,
    /// `pred` its reverse; `unit`: every cost is 1 (breadth-first search).
    pub(crate) fn new(
        succ: &'a [(u32, D)],
        pred: &'a Predecessors<D>,
        n: usize,
        a_count: usize,
        unit: bool,
    ) -> Self {
        debug_assert_eq!(succ.len(), n * a_count);
        GoalSearch {
            succ,
            pred,
            a_count,
            unit,
            queue: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Bytes one search holds besides the lists it reads and the row it
    /// writes, for `n` states (its queue, and a heap for Dijkstra).
    pub(crate) fn scratch_bytes(n: usize) -> u128 {
        n as u128 * (D::BYTES as u128 + 8)
    }

    /// Writes goal `goal`'s row of the exact table: `dist[s]` the shortest
    /// time from `s` to `goal` (the shortest cycle for `s == goal`) and
    /// `best[s]` the lowest-numbered optimal action, for every state `s`.
    ///
    /// The search runs in the row itself and picks each state's best action
    /// as it goes: every transition `s → t` is looked at once, when `t` is
    /// settled, and it is optimal exactly when `cost + d(t)` equals `d(s)`.
    /// This gives what a second pass over every state's actions would,
    /// without that pass.
    pub(crate) fn goal_row(&mut self, goal: usize, dist: &mut [D], best: &mut [u8]) {
        dist.fill(D::INFINITY);
        best.fill(crate::table::NO_ACTION);
        // During the search the goal is at 0; the table's diagonal is the
        // best cycle, set afterwards.
        dist[goal] = D::ZERO;
        if self.unit {
            backward_bfs(goal, self.pred, dist, best, &mut self.queue);
        } else {
            backward_dijkstra(goal, self.pred, dist, best, &mut self.heap);
        }
        let a_count = self.a_count;
        close_cycle(goal, &self.succ[goal * a_count..(goal + 1) * a_count], dist, best);
    }
}

/// Sets the diagonal of goal `goal`'s row, searched with the goal at 0, to
/// the shortest cycle through it: the best `cost + d(next)` over its
/// transitions `goal_succ`, the lowest-numbered action on ties.
pub(super) fn close_cycle<D: Distance>(
    goal: usize,
    goal_succ: &[(StateId, D)],
    dist: &mut [D],
    best: &mut [u8],
) {
    let mut best_d = D::INFINITY;
    let mut best_a = crate::table::NO_ACTION;
    for (a, &(next, cost)) in goal_succ.iter().enumerate() {
        if next == NO_EDGE {
            continue;
        }
        let d = cost.add(dist[next as usize]);
        if d < best_d {
            best_d = d;
            best_a = a as u8;
        }
    }
    dist[goal] = best_d;
    best[goal] = best_a;
}

/// Breadth-first search backward from `goal` (at distance 0 in `dist`),
/// setting `best[s]` to the lowest-numbered action of `s` that leads one
/// level closer.
fn backward_bfs<D: Distance>(
    goal: usize,
    pred: &Predecessors<D>,
    dist: &mut [D],
    best: &mut [u8],
    queue: &mut Vec<StateId>,
) {
    let one = D::from_cost(1.0).expect("1 is a valid cost");
    // Each state enters once, so the queue is a list read from the front.
    queue.clear();
    queue.push(goal as StateId);
    let mut head = 0;
    while let Some(&t) = queue.get(head) {
        head += 1;
        let t = t as usize;
        let next_d = dist[t].add(one);
        let (sources, actions) = pred.sources_of(t);
        for (&s, &a) in sources.iter().zip(actions) {
            let s = s as usize;
            let d = dist[s];
            if !d.is_finite() {
                dist[s] = next_d;
                best[s] = a;
                queue.push(s as StateId);
            } else if d == next_d && a < best[s] {
                best[s] = a;
            }
        }
    }
}

/// Min-heap entry for Dijkstra: (distance, state), smallest first.
pub(crate) struct Entry<D>(pub(crate) D, pub(crate) usize);
impl<D: PartialOrd> PartialEq for Entry<D> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<D: PartialOrd> Eq for Entry<D> {}
impl<D: PartialOrd> PartialOrd for Entry<D> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<D: PartialOrd> Ord for Entry<D> {
    // Reversed: BinaryHeap is a max-heap and we want the smallest distance.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .partial_cmp(&self.0)
            .unwrap_or(Ordering::Equal)
            .then(other.1.cmp(&self.1))
    }
}

/// Dijkstra backward from `goal` (at distance 0 in `dist`), setting
/// `best[s]` to the lowest-numbered action of `s` on a shortest path.
/// Costs are positive, so a state is final when it leaves the heap, and
/// every transition into it is looked at then, with its final distance.
fn backward_dijkstra<D: Distance>(
    goal: usize,
    pred: &Predecessors<D>,
    dist: &mut [D],
    best: &mut [u8],
    heap: &mut BinaryHeap<Entry<D>>,
) {
    heap.clear();
    heap.push(Entry(dist[goal], goal));
    while let Some(Entry(d, t)) = heap.pop() {
        if d > dist[t] {
            continue;
        }
        for (s, cost, a) in pred.of(t) {
            let s = s as usize;
            let cand = cost.add(d);
            if cand < dist[s] {
                dist[s] = cand;
                best[s] = a;
                heap.push(Entry(cand, s));
            } else if cand == dist[s] && a < best[s] {
                best[s] = a;
            }
        }
    }
}
