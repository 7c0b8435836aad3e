//! Where the rows to compress come from ([`Rows`]): a table in memory, a
//! table file read through its memory map block by block, or a world
//! searched forward from each source's neighbours.

use std::collections::{BinaryHeap, HashMap, VecDeque};
use std::path::Path;

use super::FirstMoves;
use super::build::{Rows, check_slice};
use super::ties::Ties;
use crate::baseline::bfs::Entry;
use crate::distance::Distance;
use crate::error::Result;
use crate::persist::mapped::MappedTable;
use crate::table::{NO_ACTION, Row, Table};
use crate::world::transitions::NO_EDGE;

/// Memory a table file's block (or a world's cached searches) may take.
const BLOCK_BYTES: usize = 256 << 20;

/// A table in memory: a source's row is a strided read.
pub struct TableRows<'a, D: Distance> {
    pub table: &'a Table<D>,
    pub ties: Option<Ties<'a, D>>,
    /// Row transitions (with ties).
    pub succ: &'a [(u32, D)],
    pub actions: usize,
    /// A source's distances and those of where its actions lead.
    pub columns: Vec<Vec<D>>,
}

impl<D: Distance> Rows for TableRows<'_, D> {
    fn row(&mut self, s: Row, rank: &[u32], out: &mut [u8]) -> Result<()> {
        let (dist, best, stride) = self.table.storage();
        for (t, o) in out.iter_mut().enumerate() {
            *o = best[t * stride + s];
        }
        if let Some(ties) = &mut self.ties {
            let n = out.len();
            let a = self.actions;
            self.columns.resize(a + 1, Vec::new());
            let rows = std::iter::once(s as u32).chain(self.succ[s * a..(s + 1) * a].iter().map(|e| e.0));
            for (column, u) in self.columns.iter_mut().zip(rows) {
                column.clear();
                if u != NO_EDGE {
                    column.extend((0..n).map(|t| dist[t * stride + u as usize]));
                }
            }
            let (own, next) = self.columns.split_first().expect("a + 1 columns");
            let next: Vec<Option<&[D]>> = next.iter().map(|c| (!c.is_empty()).then_some(&c[..])).collect();
            ties.choose(s, out, own, &next, rank);
        }
        Ok(())
    }
}

/// A table file read in place: each block of sources is gathered in one
/// pass over the file's goal slices (which are contiguous), with, for any
/// optimal first moves, the distances of the rows their actions lead to.
pub struct MappedRows<'a, D: Distance> {
    pub table: &'a MappedTable,
    pub path: &'a Path,
    pub ties: Option<Ties<'a, D>>,
    /// Row transitions, for the neighbours of a block (with ties).
    pub succ: &'a [(u32, D)],
    pub actions: usize,
    /// The block's sources and their slots, the rows whose distances it
    /// holds and theirs.
    sources: HashMap<Row, usize>,
    dist_slots: HashMap<Row, usize>,
    best: Vec<u8>,
    dist: Vec<D>,
}

impl<'a, D: Distance> MappedRows<'a, D> {
    pub fn new(
        table: &'a MappedTable,
        path: &'a Path,
        ties: Option<Ties<'a, D>>,
        succ: &'a [(u32, D)],
        actions: usize,
    ) -> Self {
        MappedRows {
            table,
            path,
            ties,
            succ,
            actions,
            sources: HashMap::new(),
            dist_slots: HashMap::new(),
            best: Vec::new(),
            dist: Vec::new(),
        }
    }
}

impl<D: Distance> Rows for MappedRows<'_, D> {
    fn block(&self) -> usize {
        let n = self.table.len().max(1);
        let per_source = if self.ties.is_some() {
            n * (1 + D::BYTES * (1 + self.actions))
        } else {
            n
        };
        (BLOCK_BYTES / per_source).max(1)
    }

    fn prepare(&mut self, sources: &[Row]) -> Result<()> {
        let n = self.table.len();
        self.sources = sources.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        self.dist_slots.clear();
        if self.ties.is_some() {
            for &s in sources {
                let next = self.succ[s * self.actions..(s + 1) * self.actions]
                    .iter()
                    .map(|e| e.0);
                for u in std::iter::once(s as u32).chain(next).filter(|&u| u != NO_EDGE) {
                    let slots = self.dist_slots.len();
                    self.dist_slots.entry(u as usize).or_insert(slots);
                }
            }
        }
        self.best = vec![NO_ACTION; sources.len() * n];
        self.dist = vec![D::INFINITY; self.dist_slots.len() * n];
        for t in 0..n {
            let best = self.table.goal_actions(t)?;
            check_slice(best, self.table.meta().actions.len(), t, self.path)?;
            for (&s, &i) in &self.sources {
                self.best[i * n + t] = best[s];
            }
            if !self.dist_slots.is_empty() {
                let bytes = self.table.goal_distances(t)?;
                for (&u, &i) in &self.dist_slots {
                    self.dist[i * n + t] = D::read_le(&bytes[u * D::BYTES..(u + 1) * D::BYTES]);
                }
            }
        }
        Ok(())
    }

    fn row(&mut self, s: Row, rank: &[u32], out: &mut [u8]) -> Result<()> {
        if !self.sources.contains_key(&s) {
            let end = s.saturating_add(self.block()).min(self.table.len());
            self.prepare(&(s..end).collect::<Vec<_>>())?;
        }
        let n = self.table.len();
        let i = self.sources[&s];
        out.copy_from_slice(&self.best[i * n..(i + 1) * n]);
        if let Some(ties) = &mut self.ties {
            let column = |u: usize| {
                let i = self.dist_slots[&u];
                &self.dist[i * n..(i + 1) * n]
            };
            let next: Vec<Option<&[D]>> = self.succ[s * self.actions..(s + 1) * self.actions]
                .iter()
                .map(|e| (e.0 != NO_EDGE).then(|| column(e.0 as usize)))
                .collect();
            ties.choose(s, out, column(s), &next, rank);
        }
        Ok(())
    }
}

/// A world's exact table, one source row at a time: a forward search from
/// each row an action of the source leads to (cached, as neighbouring
/// sources share them), and the lowest-numbered action minimising cost plus
/// the distance from where it leads: the entries `all_pairs_bfs` computes.
pub struct WorldRows<'a, D: Distance> {
    succ: &'a [(u32, D)],
    actions: usize,
    unit: bool,
    moves: FirstMoves,
    ties: Ties<'a, D>,
    /// Forward distances from a row, the last time each was used.
    cache: HashMap<Row, (u64, Vec<D>)>,
    capacity: usize,
    clock: u64,
    dist: Vec<D>,
    queue: VecDeque<usize>,
    heap: BinaryHeap<Entry<D>>,
}

impl<'a, D: Distance> WorldRows<'a, D> {
    /// Over `succ` (`actions` per state); `unit`: every cost is 1; the
    /// cache takes at most `budget` bytes.
    pub fn new(succ: &'a [(u32, D)], actions: usize, unit: bool, moves: FirstMoves, budget: usize) -> Self {
        let n = succ.len() / actions.max(1);
        WorldRows {
            succ,
            actions,
            unit,
            moves,
            ties: Ties::new(succ, actions, n),
            cache: HashMap::new(),
            capacity: (budget / (n.max(1) * D::BYTES)).max(actions + 1),
            clock: 0,
            dist: vec![D::INFINITY; n],
            queue: VecDeque::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Makes the forward distances from `from` cached, evicting the least
    /// recently used when full.
    fn search(&mut self, from: Row) {
        self.clock += 1;
        if let Some(entry) = self.cache.get_mut(&from) {
            entry.0 = self.clock;
            return;
        }
        let mut d = if self.cache.len() >= self.capacity {
            let oldest = *self.cache.iter().min_by_key(|e| e.1.0).expect("a full cache").0;
            self.cache.remove(&oldest).expect("present").1
        } else {
            vec![D::INFINITY; self.dist.len()]
        };
        d.fill(D::INFINITY);
        d[from] = D::ZERO;
        let a = self.actions;
        if self.unit {
            let one = D::from_cost(1.0).expect("1 is a valid cost");
            self.queue.clear();
            self.queue.push_back(from);
            while let Some(u) = self.queue.pop_front() {
                let next_d = d[u].add(one);
                for &(v, _) in &self.succ[u * a..(u + 1) * a] {
                    if v != NO_EDGE && !d[v as usize].is_finite() {
                        d[v as usize] = next_d;
                        self.queue.push_back(v as usize);
                    }
                }
            }
        } else {
            self.heap.clear();
            self.heap.push(Entry(D::ZERO, from));
            while let Some(Entry(du, u)) = self.heap.pop() {
                if du > d[u] {
                    continue;
                }
                for &(v, cost) in &self.succ[u * a..(u + 1) * a] {
                    if v == NO_EDGE {
                        continue;
                    }
                    let cand = du.add(cost);
                    if cand < d[v as usize] {
                        d[v as usize] = cand;
                        self.heap.push(Entry(cand, v as usize));
                    }
                }
            }
        }
        self.cache.insert(from, (self.clock, d));
    }
}

impl<D: Distance> Rows for WorldRows<'_, D> {
    fn row(&mut self, s: Row, rank: &[u32], out: &mut [u8]) -> Result<()> {
        let a_count = self.actions;
        for a in 0..a_count {
            let next = self.succ[s * a_count + a].0;
            if next != NO_EDGE {
                self.search(next as usize);
            }
        }
        self.dist.fill(D::INFINITY);
        out.fill(NO_ACTION);
        for a in 0..a_count {
            let (next, cost) = self.succ[s * a_count + a];
            if next == NO_EDGE {
                continue;
            }
            let from_next = &self.cache[&(next as usize)].1;
            for ((best_d, best_a), &d) in self.dist.iter_mut().zip(out.iter_mut()).zip(from_next) {
                let d = cost.add(d);
                if d < *best_d {
                    *best_d = d;
                    *best_a = a as u8;
                }
            }
        }
        if self.moves == FirstMoves::AnyOptimal {
            let next: Vec<Option<&[D]>> = self.succ[s * a_count..(s + 1) * a_count]
                .iter()
                .map(|e| (e.0 != NO_EDGE).then(|| &self.cache[&(e.0 as usize)].1[..]))
                .collect();
            self.ties.choose(s, out, &self.dist, &next, rank);
        }
        Ok(())
    }
}
