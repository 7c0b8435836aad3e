//! The row kernels behind every model-free rule: the paper's update of one
//! goal row (fused with the forward relaxation) and the backward Bellman
//! backup of one source row. Each is written once, as an `#[inline(always)]`
//! portable function over slices, and compiled twice by `avx2_dispatch!`:
//! for AVX2 where the processor has it, and as it is. They work in blocks of
//! [`BLOCK`] entries, and skip every block that cannot improve.

use crate::distance::Distance;
use crate::table::Row;

/// The backward rules' source-major copy of the distances
/// (`Learner`'s derived state), as the paper update of goal row `column` sees it:
/// each improved entry from source `s` is also written at
/// `rows[s * stride + column]`.
pub(super) struct Mirror<'a, D> {
    pub(super) rows: &'a mut [D],
    pub(super) stride: usize,
    pub(super) column: usize,
}

/// What the paper update of one goal row works on. `dirty` only with
/// `DIRTY` and `via_*` only with `VIA` (see [`update_row`]); the others are
/// cut to the row's length or its number of blocks.
pub(super) struct RowPass<'a, D> {
    pub(super) dist: &'a mut [D],
    pub(super) best: &'a mut [u8],
    pub(super) since: &'a mut [D],
    pub(super) last: &'a [u8],
    pub(super) dirty: &'a mut [u8],
    pub(super) via_d: &'a [D],
    pub(super) via_b: &'a [u8],
    /// The goal's own row (its column in `dist` is the cycle through it).
    pub(super) goal: Row,
    /// This goal row's block bounds (the learner's derived state).
    pub(super) block_max: &'a mut [D],
    pub(super) since_min: &'a mut [D],
    pub(super) mirror: Mirror<'a, D>,
    /// No entry can improve any more (an exact table of a fixed world):
    /// the counters advance, and no block is read.
    pub(super) settled: bool,
}

avx2_dispatch! {
    /// The paper's update of one goal row (see `Learner::paper_update`), using
    /// AVX2 where the processor has it: the same code, compiled twice.
    /// `DIRTY` (the backward rules): also flag improved source rows for the
    /// backup's skipping, and copy improvements into the mirror (the paper rule
    /// pays for neither). `VIA`: also relax through the row `via_*` (the forward
    /// backup).
    pub(super) fn update_row[D: Distance, const DIRTY: bool, const VIA: bool](pass: RowPass<'_, D>, cost: D) -> bool
        => update_row_portable::<D, DIRTY, VIA>;
}

/// Lanes per block of the row kernels: four AVX2 registers of u16, and
/// one bit each in a `u64` of improved lanes.
pub(crate) const BLOCK: usize = 64;

/// Runs `$body` once per block of `0..$n` with `$r` the block's range and
/// `$len` its length — a constant for full blocks, so that their loops
/// unroll into whole registers. (A macro, not a closure: closures do not
/// inherit `target_feature`, and would not be inlined into the AVX2 copies.)
macro_rules! for_blocks {
    ($n:expr, |$b:ident, $r:ident, $len:ident| $body:block) => {{
        let n = $n;
        let mut start = 0;
        let mut $b = 0;
        while start < n {
            if n - start >= BLOCK {
                let $len = BLOCK;
                let $r = start..start + BLOCK;
                $body
            } else {
                let $len = n - start;
                let $r = start..n;
                $body
            }
            start += BLOCK;
            $b += 1;
        }
    }};
}

/// Two passes. First every time-since counter advances (a contiguous pass
/// over a row that stays in L1), noting each block's smallest. Then, block
/// by block, [`relax_block`] — except where no entry can improve: without
/// the forward relaxation a candidate is a time-since, so a block whose
/// smallest time-since is at least its bound on the distances is skipped
/// without reading it. A block that does not improve stores nothing, so a
/// settled table is mostly not even read.
#[inline(always)]
fn update_row_portable<D: Distance, const DIRTY: bool, const VIA: bool>(
    pass: RowPass<'_, D>,
    cost: D,
) -> bool {
    let RowPass {
        dist,
        best,
        since,
        last,
        dirty,
        via_d,
        via_b,
        goal,
        block_max,
        since_min,
        mirror,
        settled,
    } = pass;
    let n = dist.len();
    let since = &mut since[..n];
    if settled {
        // Only the counters advance: one flat pass each, which the compiler
        // turns into whole registers, instead of the block loops below.
        for m in since_min[..n.div_ceil(BLOCK)].iter_mut() {
            *m = m.add(cost);
        }
        for e in since.iter_mut() {
            *e = e.add(cost);
        }
        return false;
    }
    // Only states visited since the goal's previous visit can improve: for
    // any other, that visit recorded a time shorter than today's by the
    // time since. So a block is read only if one of its states is that
    // recent (`<=`: the goal's own entry, the cycle, counts) and its
    // smallest time-since is below its bound on the distances.
    let recent = since[goal].add(cost);
    let full = n / BLOCK;
    macro_rules! wanted {
        ($b:expr) => {
            VIA || (since_min[$b] <= recent && ($b >= full || since_min[$b] < block_max[$b]))
        };
    }
    // Ask for every block that will be read before reading any, so that
    // the goal row's cache misses overlap with each other and with the
    // counters' pass.
    for_blocks!(n, |b, r, _len| {
        since_min[b] = since_min[b].add(cost);
        #[cfg(target_arch = "x86_64")]
        if wanted!(b) {
            prefetch(&dist[r]);
        }
    });
    for_blocks!(n, |_b, r, len| {
        advance_block(len, &mut since[r], cost);
    });
    let mut improved = false;
    for_blocks!(n, |b, r, len| {
        if wanted!(b) {
            let mut lanes = relax_block::<D, DIRTY, VIA>(
                len,
                &mut dist[r.clone()],
                &mut best[r.clone()],
                &since[r.clone()],
                &last[r.clone()],
                if DIRTY {
                    &mut dirty[r.clone()]
                } else {
                    &mut dirty[..0]
                },
                if VIA { &via_d[r.clone()] } else { &via_d[..0] },
                if VIA { &via_b[r.clone()] } else { &via_b[..0] },
                cost,
            );
            if lanes != 0 {
                improved = true;
                block_max[b] = max_of(&dist[r.clone()]);
                if DIRTY {
                    while lanes != 0 {
                        let s = r.start + lanes.trailing_zeros() as usize;
                        mirror.rows[s * mirror.stride + mirror.column] = dist[s];
                        lanes &= lanes - 1;
                    }
                }
            }
        }
    });
    improved
}

/// Starts loading `values` into cache.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn prefetch<T>(values: &[T]) {
    use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
    let bytes = std::mem::size_of_val(values);
    let base = values.as_ptr().cast::<i8>();
    for offset in (0..bytes).step_by(64) {
        // SAFETY: a prefetch only hints; the address lies within `values`.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(base.add(offset)) };
    }
}

/// Adds `cost` to each of a block's time-since counters.
#[inline(always)]
fn advance_block<D: Distance>(n: usize, since: &mut [D], cost: D) {
    for e in since[..n].iter_mut() {
        *e = e.add(cost);
    }
}

/// The smallest of some distances (`INFINITY` for none).
#[inline(always)]
pub(super) fn min_of<D: Distance>(values: &[D]) -> D {
    values.iter().fold(D::INFINITY, |m, &v| m.min_of(v))
}

/// The largest of some distances (`ZERO` for none).
#[inline(always)]
pub(super) fn max_of<D: Distance>(values: &[D]) -> D {
    values.iter().fold(D::ZERO, |m, &v| if v > m { v } else { m })
}

/// One block of [`update_row_portable`]: returns a bit per improved lane
/// (with `DIRTY`; otherwise just whether any improved).
/// Both passes are branch-free loops over slices all cut to one length, so
/// they vectorise without bounds checks. (Written as `if` selects, LLVM
/// emits per-lane conditional stores instead.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn relax_block<D: Distance, const DIRTY: bool, const VIA: bool>(
    n: usize,
    dist: &mut [D],
    best: &mut [u8],
    since: &[D],
    last: &[u8],
    dirty: &mut [u8],
    via_d: &[D],
    via_b: &[u8],
    cost: D,
) -> u64 {
    let dist = &mut dist[..n];
    let (best, since, last) = (&mut best[..n], &since[..n], &last[..n]);
    let dirty = if DIRTY { &mut dirty[..n] } else { &mut dirty[..0] };
    let (via_d, via_b) = if VIA {
        (&via_d[..n], &via_b[..n])
    } else {
        (&via_d[..0], &via_b[..0])
    };
    let mut short = D::ZERO;
    for i in 0..n {
        let e = since[i];
        let cand = if VIA { e.min_of(via_d[i].add(cost)) } else { e };
        short = short.either(dist[i].shortfall(cand));
    }
    if short == D::ZERO {
        return 0;
    }
    let mut before = [D::ZERO; BLOCK];
    before[..n].copy_from_slice(dist);
    for i in 0..n {
        let cand = if VIA {
            since[i].min_of(via_d[i].add(cost))
        } else {
            since[i]
        };
        dist[i] = cand.min_of(dist[i]);
    }
    let lanes = (0..n).fold(0, |lanes, i| lanes | (u64::from(dist[i] != before[i]) << i));
    if lanes.count_ones() as usize * 4 > n {
        // Dense, as while the table is being built: one vector blend.
        for i in 0..n {
            let better = dist[i] != before[i];
            let action = if VIA {
                crate::table::blend(via_d[i].add(cost) < since[i], via_b[i], last[i])
            } else {
                last[i]
            };
            best[i] = crate::table::blend(better, action, best[i]);
            if DIRTY {
                dirty[i] |= better as u8;
            }
        }
        return lanes;
    }
    // Sparse: actions lane by lane, only where the distance improved; a
    // vector blend would read the whole block's actions, a cache miss for a
    // few stores.
    let mut rest = lanes;
    while rest != 0 {
        let i = rest.trailing_zeros() as usize;
        // A walked segment wins ties: it is the paper's own record.
        best[i] = if VIA && via_d[i].add(cost) < since[i] {
            via_b[i]
        } else {
            last[i]
        };
        if DIRTY {
            dirty[i] = 1;
        }
        rest &= rest - 1;
    }
    lanes
}

avx2_dispatch! {
    /// The backward backup over the edge `from --action--> to` (see
    /// `Learner::bellman_backup`) on the mirror's contiguous source rows:
    /// `m_from[g] ← min(m_from[g], cost + m_to[g])` for every goal `g`, each
    /// improvement copied into the goal-major table at `(g, from)`. AVX2 where
    /// the processor has it.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn backup_row[D: Distance](
        m_from: &mut [D],
        m_to: &[D],
        dist: &mut [D],
        best: &mut [u8],
        stride: usize,
        from: Row,
        action: u8,
        cost: D,
    ) -> bool => backup_row_portable;
}

/// One block of [`backup_row_portable`]: a bit per improved lane.
#[inline(always)]
fn backup_block<D: Distance>(n: usize, m_from: &mut [D], m_to: &[D], cost: D) -> u64 {
    let (m_from, m_to) = (&mut m_from[..n], &m_to[..n]);
    let mut short = D::ZERO;
    for i in 0..n {
        short = short.either(m_from[i].shortfall(cost.add(m_to[i])));
    }
    if short == D::ZERO {
        return 0;
    }
    let mut lanes = 0;
    for i in 0..n {
        let cand = cost.add(m_to[i]);
        lanes |= u64::from(cand < m_from[i]) << i;
        m_from[i] = cand.min_of(m_from[i]);
    }
    lanes
}

/// Blocks as in [`update_row_portable`]: a block is stored only if a lane
/// improves, so a settled table is only read.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn backup_row_portable<D: Distance>(
    m_from: &mut [D],
    m_to: &[D],
    dist: &mut [D],
    best: &mut [u8],
    stride: usize,
    from: Row,
    action: u8,
    cost: D,
) -> bool {
    let n = m_from.len();
    let m_to = &m_to[..n];
    let mut improved = false;
    let mut start = 0;
    while start < n {
        let len = if n - start >= BLOCK { BLOCK } else { n - start };
        let r = start..start + len;
        let (f, t) = (&mut m_from[r.clone()], &m_to[r.clone()]);
        let mut lanes = if len == BLOCK {
            backup_block(BLOCK, f, t, cost)
        } else {
            backup_block(len, f, t, cost)
        };
        improved |= lanes != 0;
        while lanes != 0 {
            let g = start + lanes.trailing_zeros() as usize;
            dist[g * stride + from] = m_from[g];
            best[g * stride + from] = action;
            lanes &= lanes - 1;
        }
        start += len;
    }
    improved
}
