//! The shared-table form of the paper update of one goal row: the agent's
//! private passes (counters, candidates) vectorise as in
//! [`crate::learn::Learner`]'s kernels, with the same blocks of [`BLOCK`]
//! rows and the same skipping; the shared words are read with one relaxed
//! load each and lowered by compare-and-swap, which is why this is a kernel
//! of its own rather than the learner's over split distance and action rows.

use std::sync::atomic::{AtomicU64, Ordering};

use super::packed::Packed;
use crate::learn::kernels::BLOCK;
#[cfg(target_arch = "x86_64")]
use crate::learn::kernels::prefetch;
use crate::table::Row;

/// What the paper update of one shared goal row works on: the agent's own
/// counters, their block minima, last actions and scratch row (cut to the
/// row count `goal_cells.len()`, or its number of blocks), and the shared
/// cells. `via` only with the forward relaxation, `version` only with the
/// backward rules.
pub(super) struct GoalPass<'a, D: Packed> {
    pub(super) since: &'a mut [D],
    pub(super) since_min: &'a mut [D],
    /// This goal row's block bounds (`Agent::bound`; empty for the
    /// forward rules).
    pub(super) bound: &'a mut [D],
    pub(super) last: &'a [u8],
    pub(super) cand: &'a mut [D::Word],
    /// The goal's own row (its column is the cycle through it).
    pub(super) goal: Row,
    pub(super) goal_cells: &'a [D::Cell],
    pub(super) via: &'a [D::Cell],
    pub(super) version: &'a [AtomicU64],
}

avx2_dispatch! {
    /// The paper update of one shared goal row (see `Agent::paper_update`),
    /// using AVX2 for the private passes where the processor has it.
    pub(super) fn update_goal_row[D: Packed, const BACKWARD: bool, const FORWARD: bool](pass: GoalPass<'_, D>, cost: D) -> bool
        => update_goal_row_portable::<D, BACKWARD, FORWARD>;
}

/// Entries compared, branch-free, before a block's improvements are stored.
const LANES: usize = 16;

/// Stores each of `cands` that beats its cell (the lock-free minimum);
/// `first` is the first cell's source row. Returns whether any was stored.
#[inline(always)]
fn store_block<D: Packed, const BACKWARD: bool>(
    cands: &[D::Word],
    cells: &[D::Cell],
    version: &[AtomicU64],
    first: Row,
) -> bool {
    let mut improved = false;
    for (j, (&c, cell)) in cands.iter().zip(cells).enumerate() {
        if D::lower_word(cell, c) {
            improved = true;
            if BACKWARD {
                version[first + j].fetch_add(1, Ordering::Release);
            }
        }
    }
    improved
}

/// Every counter advances (a pass over private memory, so it vectorises),
/// then block by block [`relax_span`] — except, without the forward
/// relaxation, where no entry can improve.
///
/// Only a state this agent visited since *its own* previous visit to the
/// goal can improve: for any other, this agent's update at that visit
/// already lowered the entry to at most the time-since of that moment,
/// which is shorter than today's by the time since; entries only ever
/// decrease (other agents, backups and consolidation only lower them). So
/// a block whose smallest counter exceeds the goal's own (which counts: it
/// is the cycle) is skipped without one atomic load. If the goal was not
/// visited before in this walk, its counter is `INFINITY` and nothing is
/// skipped. With the forward relaxation the candidate through the via row
/// can improve anywhere, so every block is read.
///
/// A candidate is a time-since, so also a block whose smallest counter is
/// at least its bound (`Agent::bound`) cannot improve (ties keep the stored
/// action) and is skipped. A settled table is then mostly not even read.
#[inline(always)]
fn update_goal_row_portable<D: Packed, const BACKWARD: bool, const FORWARD: bool>(
    pass: GoalPass<'_, D>,
    cost: D,
) -> bool {
    let GoalPass {
        since,
        since_min,
        bound,
        last,
        cand,
        goal,
        goal_cells,
        via,
        version,
    } = pass;
    let n = goal_cells.len();
    let (since, last, cand) = (&mut since[..n], &last[..n], &mut cand[..n]);
    let since_min = &mut since_min[..n.div_ceil(BLOCK)];
    // Saturating additions of one cost keep the minima exact.
    for m in since_min.iter_mut() {
        *m = m.add(cost);
    }
    for e in since.iter_mut() {
        *e = e.add(cost);
    }
    let recent = since[goal];
    let bounded = !FORWARD && !bound.is_empty();
    let bound = if bounded {
        &mut bound[..since_min.len()]
    } else {
        &mut bound[..0]
    };
    macro_rules! wanted {
        ($b:expr, $m:expr) => {
            FORWARD || ($m <= recent && (!bounded || $m < bound[$b]))
        };
    }
    // Ask for every block that will be read before reading any, so that
    // the goal row's cache misses overlap.
    #[cfg(target_arch = "x86_64")]
    if !FORWARD {
        for (b, &m) in since_min.iter().enumerate() {
            if wanted!(b, m) {
                prefetch(&goal_cells[b * BLOCK..n.min(b * BLOCK + BLOCK)]);
            }
        }
    }
    let mut improved = false;
    for (b, &m) in since_min.iter().enumerate() {
        if wanted!(b, m) {
            let r = b * BLOCK..n.min(b * BLOCK + BLOCK);
            let (better, top) = relax_span::<D, BACKWARD, FORWARD>(
                &since[r.clone()],
                &last[r.clone()],
                &mut cand[r.clone()],
                &goal_cells[r.clone()],
                if FORWARD { &via[r.clone()] } else { &via[..0] },
                version,
                r.start,
                cost,
            );
            improved |= better;
            if bounded && r.len() == BLOCK {
                bound[b] = D::distance_of(top);
            }
        }
    }
    improved
}

/// One block of [`update_goal_row_portable`], whose first row is `first`:
/// the walked segments become packed candidates, then, `LANES` at a time,
/// the shared words are copied with one relaxed load each (atomics do not
/// vectorise) and everything else runs on the private copies, so it does.
/// Most entries do not improve: only lanes with an improvement take the
/// compare-and-swap path, which reloads.
///
/// Also returns, without the forward relaxation and for a block of whole
/// groups, a word whose distance bounds every entry of the block from now
/// on: the largest over the lanes of the smaller of the candidate and the
/// word loaded (an entry only decreases, and one that the candidate beats
/// is lowered to it).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn relax_span<D: Packed, const BACKWARD: bool, const FORWARD: bool>(
    since: &[D],
    last: &[u8],
    cand: &mut [D::Word],
    goal_cells: &[D::Cell],
    via: &[D::Cell],
    version: &[AtomicU64],
    first: Row,
    cost: D,
) -> (bool, D::Word) {
    let n = goal_cells.len();
    let (since, last, cand) = (&since[..n], &last[..n], &mut cand[..n]);
    let mut top = D::Word::default();
    for i in 0..n {
        cand[i] = D::pack(since[i], last[i]);
    }
    let mut improved = false;
    let mut blocks = cand.chunks_exact_mut(LANES).zip(goal_cells.chunks_exact(LANES));
    for (b, (cands, cells)) in blocks.by_ref().enumerate() {
        let cands: &mut [D::Word; LANES] = cands.try_into().expect("a whole block");
        let mut any = false;
        if FORWARD {
            // Copied first, so that the relaxation vectorises.
            let mut cur = [D::Word::default(); LANES];
            for (w, cell) in cur.iter_mut().zip(cells) {
                *w = D::load(cell);
            }
            let mut vias = [D::Word::default(); LANES];
            for (w, cell) in vias.iter_mut().zip(&via[b * LANES..(b + 1) * LANES]) {
                *w = D::load(cell);
            }
            for ((c, &v), &w) in cands.iter_mut().zip(&vias).zip(&cur) {
                let f = D::extend(v, cost);
                // A walked segment wins ties: it is the paper's own record.
                *c = if D::beats(f, *c) { f } else { *c };
                any |= D::beats(*c, w);
            }
        } else {
            // Compared as loaded: a copy would only add stores.
            for (&c, cell) in cands.iter().zip(cells) {
                let w = D::load(cell);
                any |= D::beats(c, w);
                top = top.max(c.min(w));
            }
        }
        if any {
            improved |= store_block::<D, BACKWARD>(cands, cells, version, first + b * LANES);
        }
    }
    // The last, partial group, entry by entry.
    let done = n - n % LANES;
    for (j, c) in cand[done..].iter_mut().enumerate() {
        if FORWARD {
            let f = D::extend(D::load(&via[done + j]), cost);
            if D::beats(f, *c) {
                *c = f;
            }
        }
    }
    improved |= store_block::<D, BACKWARD>(&cand[done..], &goal_cells[done..], version, first + done);
    (improved, top)
}
