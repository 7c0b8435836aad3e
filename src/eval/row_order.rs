//! Counting a goal's pairs in the learned row's order, for integer
//! distances: the truths lined up with the learned row, then two rows
//! compared front to back (in narrow integers, with an AVX2 copy, for
//! 2-byte distances). What it counts is what [`super::tally_pairs`] counts
//! pair by pair in the universe's order.

use super::walks::GoalWalks;
use super::{GoalPairs, Pairs, Tally, Truth, WalkCost, same_distance};
use crate::distance::Distance;
use crate::table::{Row, Table};
use crate::world::{Model, StateId};

/// Where the truths of a goal's pairs lie in its truth row, for counting
/// them in the learned row's order: the truth's index of each learned row,
/// and which indices are states of the universe. Indices are truth-table
/// rows (a truth table) or world states (a searched truth column).
pub(super) struct RowOrder {
    learned: Vec<u32>,
    /// The truth's index of each state of the universe the table does not
    /// know, when they are few; otherwise `in_universe` says which indices
    /// are states of the universe.
    unlearned: Option<Vec<u32>>,
    in_universe: Vec<bool>,
}

impl RowOrder {
    /// Where the truths lie for `learned` (every state of which is in
    /// `universe`; `learned_rows[i]` is the row of `universe[i]`).
    pub(super) fn new<W: Model + ?Sized, D: Distance>(
        world: &W,
        learned: &Table<D>,
        truth: Truth<'_, D>,
        universe: &[StateId],
        learned_rows: &[Option<Row>],
    ) -> Self {
        let (index, len): (&dyn Fn(StateId) -> u32, usize) = match truth {
            Truth::Table(t) => (&|s| truth_row_of(t, s), t.len()),
            Truth::Model(_) => (&|s| s, world.state_count()),
        };
        let unknown = universe.iter().zip(learned_rows).filter(|(_, r)| r.is_none());
        // Few unknown states are looked up one by one; many, by one pass
        // over each truth row.
        let few = universe.len() - learned.len() <= len / 8;
        let mut in_universe = Vec::new();
        if !few {
            in_universe = vec![false; len];
            for &s in universe {
                in_universe[index(s) as usize] = true;
            }
        }
        RowOrder {
            learned: learned.states().iter().map(|&s| index(s)).collect(),
            unlearned: few.then(|| unknown.map(|(&s, _)| index(s)).collect()),
            in_universe,
        }
    }
}

/// The truth table's row of state `s` (`u32::MAX` if it has none: that
/// truth is never read, as only states of the universe are).
fn truth_row_of<D: Distance>(t: &Table<D>, s: StateId) -> u32 {
    t.row_of(s).map_or(u32::MAX, |r| r as u32)
}

/// [`tally_pairs`](super::tally_pairs) for integer distances
/// ([`Distance::INTEGER`]), with every learned state in the universe: the
/// pairs counted in the order of the learned row, which is read front to
/// back (with the truth looked up by `order`) instead of entry by entry in
/// the universe's order, and the walked pairs (every `every`-th) visited
/// directly. Counts add up the same in any order, and so do the excesses,
/// which are summed exactly ([`Distance::parts`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn tally_in_row_order<D: Distance>(
    p: &Pairs<'_, D>,
    g: &GoalPairs,
    truth_row: &[D],
    order: &RowOrder,
    lined_up: &mut Vec<D>,
    truth_at: impl Fn(usize) -> D,
    walks: &mut GoalWalks,
    walk_cost: &mut WalkCost<'_>,
    tally: &mut Tally,
) {
    // Pairs with a finite truth: those of the known states (counted with
    // the learned row) and the few unknown ones, or one pass over the truth
    // row as it lies.
    let finite = |i: &u32| truth_row[*i as usize].is_finite();
    let known_sources = match &order.unlearned {
        Some(unlearned) => {
            tally.pairs += unlearned.iter().filter(|i| finite(i)).count() as u64;
            true
        }
        None => {
            tally.pairs += count_finite_in(truth_row, &order.in_universe);
            false
        }
    };
    if g.lg.is_none() && known_sources {
        tally.pairs += order.learned.iter().filter(|i| finite(i)).count() as u64;
    }
    if let Some(lg) = g.lg {
        // The truths lined up with the learned row first (the one pass that
        // looks entries up), so that the comparison reads two rows front to
        // back, which the compiler can vectorise.
        lined_up.clear();
        lined_up.extend(order.learned.iter().map(|&i| truth_row[i as usize]));
        let learned_row = p.learned.goal_row(lg).0;
        let c = match compare_rows(learned_row, lined_up) {
            Some(c) => c,
            None => compare_rows_near(learned_row, lined_up),
        };
        if known_sources {
            tally.pairs += c.known;
        }
        tally.reached += c.reached;
        tally.exact += c.exact;
        tally.below_truth += c.below;
        tally.excess_parts.0 += i128::from(c.excess);
    }
    if p.every == u64::MAX {
        return;
    }
    // The walked pairs, in the universe's order as `tally_pairs` walks them.
    let mut reset = false;
    for fi in g.walked(p) {
        let t = truth_at(fi).to_f64();
        if !t.is_finite() {
            continue;
        }
        tally.walks_checked += 1;
        let (Some(lf), Some(lg)) = (p.learned_rows[fi], g.lg) else {
            continue;
        };
        if !p.learned.get(lf, lg).is_finite() {
            continue;
        }
        if !reset {
            walks.reset(lg);
            reset = true;
        }
        if let Some(cost) = walk_cost(walks, lf, p.universe[fi], g.goal) {
            tally.walks_reached += 1;
            tally.walks_optimal += u64::from(same_distance(cost, t));
        }
    }
}

/// What [`compare_rows`] counts over a learned row and its truths.
#[derive(Default)]
struct RowCounts {
    known: u64,
    reached: u64,
    exact: u64,
    below: u64,
    excess: i64,
}

/// Counts, over a learned row and the truths lined up with it (integer
/// distances), the pairs with a finite truth, those reached (both finite),
/// exact and below the truth,
/// and sums their excesses; `None` if a truth is 10⁹ or more, where
/// [`same_distance`] is not equality ([`compare_rows_near`] counts those).
fn compare_rows<D: Distance>(learned: &[D], truth: &[D]) -> Option<RowCounts> {
    if D::BYTES == 2 {
        return Some(compare_short_rows(learned, truth));
    }
    let mut c = RowCounts::default();
    let mut big = false;
    for (&l, &t) in learned.iter().zip(truth) {
        let known = t.is_finite();
        let both = known & l.is_finite();
        let (l, t) = (l.integer(), t.integer());
        big |= both & (t >= 1_000_000_000);
        c.known += u64::from(known);
        c.reached += u64::from(both);
        c.exact += u64::from(both & (l == t));
        c.below += u64::from(both & (l < t));
        let e = if both { l - t } else { 0 };
        c.excess += e;
    }
    (!big).then_some(c)
}

avx2_dispatch! {
    /// [`compare_rows`] for 2-byte distances (below 10⁹, so `same_distance`
    /// is equality), counted a chunk at a time in narrow integers, which
    /// fill a vector register with more lanes.
    fn compare_short_rows[D: Distance](learned: &[D], truth: &[D]) -> RowCounts
        => compare_short_rows_portable::<D>;
}

/// Pairs counted in `u16` and `i32`/`u32` before they are added up: with
/// 2-byte distances neither overflows within a chunk.
const SHORT_CHUNK: usize = 4096;

#[inline(always)]
fn compare_short_rows_portable<D: Distance>(learned: &[D], truth: &[D]) -> RowCounts {
    let mut c = RowCounts::default();
    for (learned, truth) in learned.chunks(SHORT_CHUNK).zip(truth.chunks(SHORT_CHUNK)) {
        let (mut known, mut reached, mut exact, mut below) = (0u16, 0u16, 0u16, 0u16);
        let mut excess = 0i32;
        for (&l, &t) in learned.iter().zip(truth) {
            let k = t.is_finite();
            let both = k & l.is_finite();
            let (l, t) = (l.integer() as i32, t.integer() as i32);
            known += u16::from(k);
            reached += u16::from(both);
            exact += u16::from(both & (l == t));
            below += u16::from(both & (l < t));
            let e = if both { l - t } else { 0 };
            excess += e;
        }
        c.known += u64::from(known);
        c.reached += u64::from(reached);
        c.exact += u64::from(exact);
        c.below += u64::from(below);
        c.excess += i64::from(excess);
    }
    c
}

avx2_dispatch! {
    /// The finite entries of `row` where `mask` is set.
    fn count_finite_in[D: Distance](row: &[D], mask: &[bool]) -> u64 => count_finite_in_portable::<D>;
}

#[inline(always)]
fn count_finite_in_portable<D: Distance>(row: &[D], mask: &[bool]) -> u64 {
    let mut count = 0u64;
    // Counted in `u16` a chunk at a time, which fills a register with lanes.
    for (row, mask) in row.chunks(SHORT_CHUNK).zip(mask.chunks(SHORT_CHUNK)) {
        let mut c = 0u16;
        for (&d, &m) in row.iter().zip(mask) {
            c += u16::from(m & d.is_finite());
        }
        count += u64::from(c);
    }
    count
}

/// [`compare_rows`] with [`same_distance`] itself, for truths of 10⁹ and more.
fn compare_rows_near<D: Distance>(learned: &[D], truth: &[D]) -> RowCounts {
    let mut c = RowCounts::default();
    for (&l, &t) in learned.iter().zip(truth) {
        c.known += u64::from(t.is_finite());
        if !(t.is_finite() && l.is_finite()) {
            continue;
        }
        let (l, t) = (l.integer(), t.integer());
        let same = same_distance(l as f64, t as f64);
        c.reached += 1;
        c.exact += u64::from(same);
        c.below += u64::from(!same && l < t);
        c.excess += l - t;
    }
    c
}
