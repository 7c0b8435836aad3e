//! Floyd–Warshall with path reconstruction, as in the paper's Listing 1.

use super::{all_states, successors};
use crate::distance::Distance;
use crate::error::Result;
use crate::table::Table;
use crate::world::Model;

/// All-pairs shortest times and best actions by Floyd–Warshall.
///
/// Starts from the direct transitions (the cheapest action for each pair,
/// lowest-numbered on ties; no zero diagonal, so the diagonal ends as the
/// shortest cycle as in the paper's Table 3) and relaxes through every
/// intermediate state `k`, recording the first action of the path as Listing 1
/// does (`action[i][j] = action[i][k]`).
///
/// # Complexity
/// O(N³) time; no memory besides the table.
///
/// # Errors
/// As [`all_pairs_bfs`](super::all_pairs_bfs).
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let fw = asad::baseline::floyd_warshall::<u16, _>(&*w, u128::MAX).unwrap();
/// let bfs = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
/// assert_eq!(fw, bfs);
/// ```
pub fn floyd_warshall<D: Distance, W: Model + ?Sized>(world: &W, limit: u128) -> Result<Table<D>> {
    let n = world.state_count();
    let a_count = world.action_count();
    let mut table = Table::<D>::with_states(a_count, &all_states(n), limit)?;
    let succ = successors::<D, W>(world)?;
    for (i, &(to, cost)) in succ.iter().enumerate() {
        let (from, action) = (i / a_count, i % a_count);
        if cost < table.get(from, to as usize) {
            table.set(from, to as usize, cost, Some(action));
        }
    }
    close(&mut table);
    Ok(table)
}

/// Relaxes every entry through every intermediate state (Floyd–Warshall's
/// main loop) on a table's own entries, in place.
///
/// On a learned table this is *consolidation*: it uses nothing but the
/// table, and because every walked transition is in the table as a one-step
/// upper bound, the result equals all-pairs shortest paths over every
/// transition observed so far. The first action of each relaxed path is
/// kept, so a table with the Lyapunov property keeps it. Returns whether
/// any entry improved.
///
/// # Complexity
/// O(N³) time, no memory besides the table.
pub fn close<D: Distance>(table: &mut Table<D>) -> bool {
    let n = table.len();
    let stride = table.stride();
    let (dist, best) = table.raw_mut();
    let mut improved = false;
    // Goal-major storage: row j holds d(·, j). For a fixed k the relaxations
    // are independent (d(k, k) > 0, so row and column k do not change), so
    // looping j then i over contiguous rows gives Listing 1's result exactly.
    for k in 0..n {
        for j in 0..n {
            if j == k {
                continue;
            }
            let d_kj = dist[j * stride + k];
            if !d_kj.is_finite() {
                continue;
            }
            let (row_k, row_j) = two_rows(dist, k * stride, j * stride, n);
            let (act_k, act_j) = two_rows(best, k * stride, j * stride, n);
            improved |= relax_row(row_j, act_j, row_k, act_k, d_kj);
        }
    }
    improved
}

avx2_dispatch! {
    /// `d(i, j) ← min(d(i, j), d(i, k) + d(k, j))` over all `i` of one goal row,
    /// with AVX2 where the processor has it (the same code, compiled twice).
    fn relax_row[D: Distance](row_j: &mut [D], act_j: &mut [u8], row_k: &[D], act_k: &[u8], d_kj: D) -> bool
        => relax_row_portable;
}

/// Branch-free, so that it vectorises (see `learn::update_row_portable`).
#[inline(always)]
fn relax_row_portable<D: Distance>(
    row_j: &mut [D],
    act_j: &mut [u8],
    row_k: &[D],
    act_k: &[u8],
    d_kj: D,
) -> bool {
    let n = row_j.len();
    let (act_j, row_k, act_k) = (&mut act_j[..n], &row_k[..n], &act_k[..n]);
    let mut improved = false;
    for i in 0..n {
        let cand = row_k[i].add(d_kj);
        let better = cand < row_j[i];
        improved |= better;
        row_j[i] = cand.min_of(row_j[i]);
        act_j[i] = crate::table::blend(better, act_k[i], act_j[i]);
    }
    improved
}

/// Row `a` (shared) and row `b` (mutable) of length `n`; `a != b`.
fn two_rows<T>(data: &mut [T], a: usize, b: usize, n: usize) -> (&[T], &mut [T]) {
    if a < b {
        let (lo, hi) = data.split_at_mut(b);
        (&lo[a..a + n], &mut hi[..n])
    } else {
        let (lo, hi) = data.split_at_mut(a);
        (&hi[..n], &mut lo[b..b + n])
    }
}
