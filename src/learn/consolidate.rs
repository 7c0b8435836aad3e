//! Consolidation: the table rewritten from itself as the shortest paths over
//! every transition observed so far.

use crate::baseline::bfs::{NO_EDGE, solve_from_successors};
use crate::distance::Distance;
use crate::table::{NO_ACTION, Table};

/// Rewrites `table` as the shortest paths over its one-step entries, with
/// `action_cost[row * actions + action]` the cost each (row, action) took
/// when tried (`INFINITY` if untried); `unit`: every cost is 1 (BFS instead
/// of Dijkstra). Returns whether anything improved.
///
/// Why it needs no stored transitions: an entry whose distance equals the
/// cost of its own best action, `d[x][y] == c(x, best[x][y])`, can only be
/// a one-step path, so it *is* an observed transition; and every transition
/// that lies on a shortest observed path shows up this way (a shorter way
/// round would contradict its being shortest). So one BFS/Dijkstra per goal
/// over those entries gives the closure that Floyd–Warshall over the whole
/// table would.
///
/// # Complexity
/// O(N²·A) time; O(N·A) memory besides the table.
pub(crate) fn consolidate_table<D: Distance>(table: &mut Table<D>, action_cost: &[D], unit: bool) -> bool {
    let n = table.len();
    let a_count = table.action_count();
    let one_steps = |goals: std::ops::Range<usize>| {
        let mut succ = vec![(NO_EDGE, D::INFINITY); n * a_count];
        for y in goals {
            let (dist, best) = table.goal_row(y);
            for (x, (&d, &b)) in dist.iter().zip(best).enumerate() {
                if b != NO_ACTION && d.is_finite() && d == action_cost[x * a_count + b as usize] {
                    succ[x * a_count + b as usize] = (y as u32, d);
                }
            }
        }
        succ
    };
    // The goal rows are read over the cores, each part finding its own
    // one-step entries; where two parts found one for the same (row,
    // action), the later goal's stands, as in one pass over the goals.
    let mut parts = crate::threads::map_runs(n, one_steps).into_iter();
    let mut succ = parts.next().unwrap_or_default();
    for part in parts {
        for (s, p) in succ.iter_mut().zip(part) {
            if p.0 != NO_EDGE {
                *s = p;
            }
        }
    }
    solve_from_successors(table, &succ, unit)
}
