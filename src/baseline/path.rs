//! One exact shortest path, without an N×N table: for drawing a path in a
//! world too big for [`all_pairs_bfs`](super::all_pairs_bfs).

use std::collections::{BinaryHeap, VecDeque};

use super::bfs::Entry;
use crate::path::Path;
use crate::world::transitions::{self, Predecessors};
use crate::world::{CostKind, Model, StateId};

/// An exact shortest path from `from` to `goal` (the shortest cycle through
/// `from` when `from == goal`), or `None` when `goal` cannot be reached.
///
/// It searches backward from `goal` (BFS on unit-cost worlds, Dijkstra
/// otherwise), then walks forward taking in each state the lowest-numbered
/// action that is optimal: the same path as following
/// [`all_pairs_bfs`](super::all_pairs_bfs)'s best actions with
/// [`exploit::walk`](crate::exploit::walk).
///
/// # Complexity
/// O(N·A) time (times log N for Dijkstra) and O(N·A) memory, for N states
/// and A actions.
///
/// # Panics
/// If `from` or `goal` is not below `world.state_count()`.
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let (a, b) = (w.state_by_label("A").unwrap(), w.state_by_label("B").unwrap());
/// let p = asad::baseline::shortest_path(&*w, a, b).unwrap();
/// assert_eq!(p.cost, 4.0); // Table 3: A to B takes 4
/// assert_eq!(p.states.len(), 5);
/// ```
pub fn shortest_path<W: Model + ?Sized>(world: &W, from: StateId, goal: StateId) -> Option<Path> {
    let n = world.state_count();
    let a_count = world.action_count();
    assert!(
        (from as usize) < n && (goal as usize) < n,
        "state outside the world"
    );
    let succ = transitions::successors(world);
    let pred = Predecessors::new(&succ, n, a_count);
    let to_goal = times_to(goal, &pred, n, world.cost_kind() == CostKind::Unit);
    descend(&succ, a_count, &to_goal, from, goal)
}

/// Shortest time from every state to `goal` (0 at the goal itself;
/// infinity where it cannot be reached): a backward search over the
/// predecessors, BFS when `unit`, Dijkstra otherwise.
fn times_to(goal: StateId, pred: &Predecessors<f64>, n: usize, unit: bool) -> Vec<f64> {
    let mut to_goal = vec![f64::INFINITY; n];
    to_goal[goal as usize] = 0.0;
    if unit {
        let mut queue = VecDeque::from([goal as usize]);
        while let Some(t) = queue.pop_front() {
            for (s, _, _) in pred.of(t) {
                if to_goal[s as usize].is_infinite() {
                    to_goal[s as usize] = to_goal[t] + 1.0;
                    queue.push_back(s as usize);
                }
            }
        }
    } else {
        let mut heap = BinaryHeap::from([Entry(0.0, goal as usize)]);
        while let Some(Entry(d, t)) = heap.pop() {
            if d > to_goal[t] {
                continue;
            }
            for (s, cost, _) in pred.of(t) {
                let cand = cost + d;
                if cand < to_goal[s as usize] {
                    to_goal[s as usize] = cand;
                    heap.push(Entry(cand, s as usize));
                }
            }
        }
    }
    to_goal
}

/// Walks from `from` to `goal` down the times `to_goal`, taking in each
/// state the lowest-numbered action that is optimal; `None` when no action
/// leads closer (the goal cannot be reached).
fn descend(
    succ: &[(StateId, f64)],
    a_count: usize,
    to_goal: &[f64],
    from: StateId,
    goal: StateId,
) -> Option<Path> {
    let n = to_goal.len();
    let mut path = Path {
        states: vec![from],
        actions: Vec::new(),
        cost: 0.0,
    };
    let mut s = from as usize;
    loop {
        let (mut best, mut best_d) = (None, f64::INFINITY);
        for (a, &(next, cost)) in succ[s * a_count..(s + 1) * a_count].iter().enumerate() {
            let d = cost + to_goal[next as usize];
            if d < best_d {
                (best, best_d) = (Some((a, next, cost)), d);
            }
        }
        let (a, next, cost) = best?;
        path.actions.push(a);
        path.states.push(next);
        path.cost += cost;
        if next == goal {
            return Some(path);
        }
        // The distance to the goal falls at every step; this bound only
        // guards against a world whose steps are not deterministic.
        if path.actions.len() > n {
            return None;
        }
        s = next as usize;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world;

    /// Every pair agrees with walking the all-pairs table, state by state.
    fn agrees_with_all_pairs(spec: &str) {
        let w = world::load(spec).unwrap().world;
        let n = w.state_count() as StateId;
        let t = super::super::all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap();
        let mut reached = 0;
        for from in 0..n {
            for to in 0..n {
                let mine = shortest_path(&*w, from, to);
                match crate::exploit::walk(&*w, &t, from, to) {
                    Ok(walk) => {
                        let mine = mine.unwrap_or_else(|| panic!("{spec}: {from}->{to} missed"));
                        assert_eq!(mine.states, walk.states, "{spec}: {from}->{to}");
                        assert!((mine.cost - t.distance(from, to).unwrap()).abs() < 1e-9);
                        reached += 1;
                    }
                    Err(_) => assert!(
                        mine.is_none(),
                        "{spec}: {from}->{to} found a path the table lacks"
                    ),
                }
            }
        }
        assert!(reached > 0, "{spec}");
    }

    #[test]
    fn same_paths_as_the_all_pairs_table() {
        agrees_with_all_pairs("paper-graph");
        // Blocked cells cut this grid into parts: unreachable pairs too.
        agrees_with_all_pairs("grid:6x5:0.3:2");
        agrees_with_all_pairs("grid:5x4:0.2:1:wrap");
        agrees_with_all_pairs("paper-arm:10");
        let octile = std::env::temp_dir().join(format!("asad-path-{}.map", std::process::id()));
        std::fs::write(
            &octile,
            "type octile\nheight 4\nwidth 5\nmap\n.....\n.@@..\n...@.\n.....\n",
        )
        .unwrap();
        agrees_with_all_pairs(octile.to_str().unwrap());
        std::fs::remove_file(octile).unwrap();
    }
}
