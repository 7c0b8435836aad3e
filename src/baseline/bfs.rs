//! All-pairs shortest times by one backward search per goal: breadth-first
//! search on unit-cost worlds, Dijkstra otherwise.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};

use super::{all_states, successors};
use crate::distance::Distance;
use crate::error::Result;
use crate::table::{Table, table_bytes};
use crate::world::transitions::Predecessors;
use crate::world::{CostKind, Model};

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
    let (done, _) = solve_unless_stopped(&mut table, &succ, world.cost_kind() == CostKind::Unit, stop);
    Ok(done.then_some(table))
}

/// Bytes [`all_pairs_bfs`] takes for a world of `states` states and
/// `actions` actions: its table ([`table_bytes`]) and the memory of its
/// searches (the successor list, its reverse, and per thread a distance
/// row and a queue).
pub fn all_pairs_bfs_bytes<D: Distance>(states: usize, actions: usize) -> u128 {
    let n = states as u128;
    let edge = std::mem::size_of::<(u32, D)>() as u128;
    let per_thread = n * (D::BYTES as u128 + 8);
    table_bytes::<D>(states)
        + 2 * n * actions as u128 * edge
        + 16 * (n + 1)
        + per_thread * search_threads(states) as u128
}

/// How many threads solve the goals of a table of `n` rows: small tables
/// stay on one thread (spawning costs more than they do).
pub(crate) fn search_threads(n: usize) -> usize {
    if n < 512 {
        1 // (and no system call to count the cores)
    } else {
        std::thread::available_parallelism()
            .map_or(1, |t| t.get())
            .min(n / 256)
    }
}

/// Marks an unobserved transition in a successor list (the learners' name
/// for it).
pub(crate) use crate::world::transitions::NO_EDGE;

/// Overwrites every entry of `table` with the exact shortest times over the
/// transitions `succ[row * A + action] = (next row, cost)`, where a next row
/// of [`NO_EDGE`] means the transition is unknown. Rows are the table's rows.
/// Returns whether any entry changed (so that consolidation need not keep
/// a copy of the table to find out).
pub(crate) fn solve_from_successors<D: Distance>(
    table: &mut Table<D>,
    succ: &[(u32, D)],
    unit: bool,
) -> bool {
    let never = AtomicUsize::new(0);
    solve_unless_stopped(table, succ, unit, &never).1
}

/// [`solve_from_successors`], stopping before the next goal once `stop` is
/// non-zero; returns whether every goal was solved, and whether any entry
/// changed.
fn solve_unless_stopped<D: Distance>(
    table: &mut Table<D>,
    succ: &[(u32, D)],
    unit: bool,
    stop: &AtomicUsize,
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
        let mut search = GoalSearch::new(succ, &pred, n, a_count, unit);
        let mut changed = false;
        for (i, (dist, best)) in dist.chunks_mut(stride).zip(best.chunks_mut(stride)).enumerate() {
            if stop.load(AtomicOrdering::Relaxed) != 0 {
                return (false, changed);
            }
            changed |= search.goal_row(first + i, &mut dist[..n], &mut best[..n]);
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
        results
            .into_iter()
            .fold((true, false), |(done, changed), (d, c)| (done && d, changed || c))
    })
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
    to_goal: Vec<D>,
    queue: VecDeque<usize>,
    heap: BinaryHeap<Entry<D>>,
}

impl<'a, D: Distance> GoalSearch<'a, D> {
    /// Searches over `succ[s * a_count + a] = (next, cost)` for `n` states,
    /// `pred` its reverse; `unit`: every cost is 1 (breadth-first search).
    pub(crate) fn new(succ: &'a [(u32, D)], pred: &'a Predecessors<D>, n: usize, a_count: usize, unit: bool) -> Self {
        GoalSearch {
            succ,
            pred,
            a_count,
            unit,
            to_goal: vec![D::INFINITY; n],
            queue: VecDeque::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Bytes one search holds besides the lists it reads, for `n` states.
    pub(crate) fn scratch_bytes(n: usize) -> u128 {
        n as u128 * (D::BYTES as u128 + 8)
    }

    /// Writes goal `goal`'s row of the exact table: `dist[s]` the shortest
    /// time from `s` to `goal` (the shortest cycle for `s == goal`) and
    /// `best[s]` the lowest-numbered optimal action, for every state `s`.
    /// Returns whether any entry of `dist` or `best` changed.
    pub(crate) fn goal_row(&mut self, goal: usize, dist: &mut [D], best: &mut [u8]) -> bool {
        let a_count = self.a_count;
        self.to_goal.fill(D::INFINITY);
        if self.unit {
            backward_bfs(goal, self.pred, &mut self.to_goal, &mut self.queue);
        } else {
            backward_dijkstra(goal, self.pred, &mut self.to_goal, &mut self.heap);
        }
        // d(goal, goal) = 0 here; the table's diagonal is the best cycle.
        let mut changed = false;
        for (s, (dist, best)) in dist.iter_mut().zip(best.iter_mut()).enumerate() {
            let mut best_d = D::INFINITY;
            let mut best_a = crate::table::NO_ACTION;
            for (a, &(next, cost)) in self.succ[s * a_count..(s + 1) * a_count].iter().enumerate() {
                if next == NO_EDGE {
                    continue;
                }
                let d = cost.add(self.to_goal[next as usize]);
                if d < best_d {
                    best_d = d;
                    best_a = a as u8;
                }
            }
            changed |= *dist != best_d || *best != best_a;
            *dist = best_d;
            *best = best_a;
        }
        changed
    }
}

fn backward_bfs<D: Distance>(
    goal: usize,
    pred: &Predecessors<D>,
    to_goal: &mut [D],
    queue: &mut VecDeque<usize>,
) {
    let one = D::from_cost(1.0).expect("1 is a valid cost");
    to_goal[goal] = D::ZERO;
    queue.clear();
    queue.push_back(goal);
    while let Some(t) = queue.pop_front() {
        let next_d = to_goal[t].add(one);
        for &(s, _) in pred.of(t) {
            if !to_goal[s as usize].is_finite() {
                to_goal[s as usize] = next_d;
                queue.push_back(s as usize);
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

fn backward_dijkstra<D: Distance>(
    goal: usize,
    pred: &Predecessors<D>,
    to_goal: &mut [D],
    heap: &mut BinaryHeap<Entry<D>>,
) {
    to_goal[goal] = D::ZERO;
    heap.clear();
    heap.push(Entry(to_goal[goal], goal));
    while let Some(Entry(d, t)) = heap.pop() {
        if d > to_goal[t] {
            continue;
        }
        for &(s, cost) in pred.of(t) {
            let cand = cost.add(d);
            if cand < to_goal[s as usize] {
                to_goal[s as usize] = cand;
                heap.push(Entry(cand, s as usize));
            }
        }
    }
}
