//! Table entries that threads share: a distance and a best action packed
//! into one atomic word, `(distance << 8) | action`, so that a reader always
//! sees a distance with the action that achieved it.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use crate::distance::Distance;
use crate::table::NO_ACTION;

/// A distance type whose table entries can be shared between threads: a
/// distance and a best action packed into one atomic word.
pub trait Packed: Distance {
    /// One table entry.
    type Cell: Send + Sync;
    /// A packed `(distance << 8) | action`, as a cell holds it.
    /// Words order as their distances do (ties by action).
    type Word: Copy + Default + Ord + Send + Sync + 'static;
    /// Packs a distance and an action.
    fn pack(distance: Self, action: u8) -> Self::Word;
    /// [`pack`](Self::pack) of a step of `cost` more than `word`'s
    /// distance (saturating at `INFINITY`), with `word`'s action.
    fn extend(word: Self::Word, cost: Self) -> Self::Word;
    /// The cell's word (relaxed).
    fn load(cell: &Self::Cell) -> Self::Word;
    /// Whether `new`'s distance is strictly below `old`'s.
    fn beats(new: Self::Word, old: Self::Word) -> bool;
    /// [`lower`](Self::lower) with a packed word.
    fn lower_word(cell: &Self::Cell, new: Self::Word) -> bool;
    /// Bytes of one [`Cell`](Self::Cell).
    const CELL_BYTES: usize;
    /// An unknown entry: distance `INFINITY`, no action.
    fn unknown() -> Self::Cell;
    /// The entry's distance and action, read together (relaxed).
    fn read(cell: &Self::Cell) -> (Self, u8);
    /// The entry's distance (relaxed).
    fn read_distance(cell: &Self::Cell) -> Self;
    /// A packed word's distance.
    fn distance_of(word: Self::Word) -> Self;
    /// Overwrites the entry (used only while no other agent runs).
    fn write(cell: &Self::Cell, distance: Self, action: u8);
    /// Lock-free minimum: stores `(distance, action)` if `distance` is
    /// strictly smaller than the entry's distance. Returns whether it did.
    fn lower(cell: &Self::Cell, distance: Self, action: u8) -> bool;
}

macro_rules! packed {
    ($d:ty, $atomic:ty, $word:ty) => {
        impl Packed for $d {
            type Cell = $atomic;
            type Word = $word;
            const CELL_BYTES: usize = std::mem::size_of::<$word>();
            #[inline(always)]
            fn pack(distance: $d, action: u8) -> $word {
                pack(distance as $word, action)
            }
            #[inline(always)]
            fn extend(word: $word, cost: $d) -> $word {
                pack(((word >> 8) as $d).add(cost) as $word, word as u8)
            }
            #[inline(always)]
            fn load(cell: &$atomic) -> $word {
                cell.load(Ordering::Relaxed)
            }
            #[inline(always)]
            fn beats(new: $word, old: $word) -> bool {
                // With the action bits of `new` all set, the words compare
                // as their distances do, strictly: an equal distance with a
                // smaller action does not win.
                (new | 0xFF) < old
            }
            #[inline]
            fn lower_word(cell: &$atomic, new: $word) -> bool {
                let mut old = cell.load(Ordering::Relaxed);
                while Self::beats(new, old) {
                    match cell.compare_exchange_weak(old, new, Ordering::Relaxed, Ordering::Relaxed) {
                        Ok(_) => return true,
                        Err(now) => old = now,
                    }
                }
                false
            }
            #[inline]
            fn unknown() -> $atomic {
                <$atomic>::new(pack(<$d>::INFINITY as $word, NO_ACTION))
            }
            #[inline]
            fn read(cell: &$atomic) -> ($d, u8) {
                let w = cell.load(Ordering::Relaxed);
                ((w >> 8) as $d, w as u8)
            }
            #[inline]
            fn read_distance(cell: &$atomic) -> $d {
                (cell.load(Ordering::Relaxed) >> 8) as $d
            }
            #[inline(always)]
            fn distance_of(word: $word) -> $d {
                (word >> 8) as $d
            }
            #[inline]
            fn write(cell: &$atomic, distance: $d, action: u8) {
                cell.store(pack(distance as $word, action), Ordering::Relaxed);
            }
            #[inline]
            fn lower(cell: &$atomic, distance: $d, action: u8) -> bool {
                Self::lower_word(cell, pack(distance as $word, action))
            }
        }
    };
}

#[inline(always)]
fn pack<W: std::ops::Shl<u32, Output = W> + std::ops::BitOr<Output = W> + From<u8>>(d: W, a: u8) -> W {
    (d << 8) | W::from(a)
}

packed!(u16, AtomicU32, u32);
packed!(u32, AtomicU64, u64);
