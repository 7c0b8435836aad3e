//! The diameter of a world: an all-pairs search that keeps only the longest
//! shortest time.

use std::collections::{BinaryHeap, VecDeque};

use super::bfs::Entry;
use crate::world::transitions;
use crate::world::{CostKind, Model, StateId};

/// The longest shortest path between two different states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diameter {
    /// Its length (summed action costs).
    pub length: f64,
    /// Where it starts.
    pub from: StateId,
    /// Where it ends.
    pub to: StateId,
}

/// The diameter: the largest finite shortest time `d(s, t)` over pairs of
/// different states `s ≠ t` (pairs with no path are skipped). `None` when no
/// state reaches another. Of several longest pairs, the first in
/// (from, to) order is returned.
///
/// # Complexity
/// One forward search per state: O(N·(N·A)) time for unit costs and
/// O(N·(N·A)·log N) otherwise; O(N·A) memory.
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let d = asad::baseline::diameter(&*w).unwrap();
/// assert_eq!(d.length, 4.0);
/// ```
pub fn diameter<W: Model + ?Sized>(world: &W) -> Option<Diameter> {
    let n = world.state_count();
    let mut search = Forward {
        succ: transitions::successors(world),
        a_count: world.action_count(),
        unit: world.cost_kind() == CostKind::Unit,
        dist: vec![f64::INFINITY; n],
        queue: VecDeque::new(),
        heap: BinaryHeap::new(),
    };
    let mut best: Option<Diameter> = None;
    for from in 0..n {
        search.run(from);
        for (to, &d) in search.dist.iter().enumerate() {
            if to != from && d.is_finite() && best.is_none_or(|b| d > b.length) {
                best = Some(Diameter {
                    length: d,
                    from: from as StateId,
                    to: to as StateId,
                });
            }
        }
    }
    best
}

/// One forward search after another over the same successor list, reusing
/// its buffers.
struct Forward {
    succ: Vec<(StateId, f64)>,
    a_count: usize,
    unit: bool,
    /// Shortest times from the last search's source.
    dist: Vec<f64>,
    queue: VecDeque<usize>,
    heap: BinaryHeap<Entry<f64>>,
}

impl Forward {
    /// Fills `dist` with the shortest times from `from` (0 at `from`):
    /// BFS on unit costs, Dijkstra otherwise.
    fn run(&mut self, from: usize) {
        let (succ, a_count, dist) = (&self.succ, self.a_count, &mut self.dist);
        dist.fill(f64::INFINITY);
        dist[from] = 0.0;
        if self.unit {
            let queue = &mut self.queue;
            queue.clear();
            queue.push_back(from);
            while let Some(s) = queue.pop_front() {
                for &(t, _) in &succ[s * a_count..(s + 1) * a_count] {
                    if dist[t as usize].is_infinite() {
                        dist[t as usize] = dist[s] + 1.0;
                        queue.push_back(t as usize);
                    }
                }
            }
        } else {
            let heap = &mut self.heap;
            heap.clear();
            heap.push(Entry(0.0, from));
            while let Some(Entry(d, s)) = heap.pop() {
                if d > dist[s] {
                    continue;
                }
                for &(t, c) in &succ[s * a_count..(s + 1) * a_count] {
                    let cand = d + c;
                    if cand < dist[t as usize] {
                        dist[t as usize] = cand;
                        heap.push(Entry(cand, t as usize));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::GraphWorld;

    fn graph(text: &str) -> GraphWorld {
        GraphWorld::parse(text, "test").unwrap()
    }

    #[test]
    fn diameter_of_paper_graph_and_ring() {
        let w = crate::world::load("paper-graph").unwrap().world;
        let d = diameter(&*w).unwrap();
        // Table 3's largest off-diagonal entry: A -> B.
        assert_eq!(d.length, 4.0);
        assert_eq!((&*w.state_label(d.from), &*w.state_label(d.to)), ("A", "B"));
        // A ring of 7: one action forward, one back (staying put at 0).
        let ring: String = (0..7usize)
            .map(|s| format!("{s} f {}\n{s} b {}\n", (s + 1) % 7, s.saturating_sub(1)))
            .collect();
        assert_eq!(diameter(&graph(&ring)).unwrap().length, 6.0);
    }

    #[test]
    fn diameter_uses_costs_and_skips_unreachable_pairs() {
        let w = graph("A x B 2.5\nB x C 1\nC x C\nD x D\n");
        let d = diameter(&w).unwrap();
        assert_eq!(d.length, 3.5);
        assert_eq!(diameter(&graph("A x A\n")), None);
    }
}
