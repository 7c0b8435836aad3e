//! Where to look again after a change: when (s, a) no longer leads to t,
//! the other ways into t are suspect too (a cell that was blocked has lost
//! every way in, an obstacle that moved has changed a whole border), and
//! so are the other actions of s, so
//! they are re-tried first ([`Watcher::toward_suspect`]), nearest first
//! over the recorded outcomes, before the explorer goes on. Each one that
//! turns out changed makes the ways into its old target suspect in turn,
//! so the re-tries follow the changed region's border. Model-free: the
//! suspects are the agent's own recorded outcomes.

use std::collections::VecDeque;

use super::{NONE, Watcher};
use crate::distance::Distance;
use crate::learn::Learner;
use crate::table::Row;
use crate::world::ActionId;

impl Watcher {
    /// After (`s`, a) stopped leading to row `t` (of `rows`): marks as
    /// suspect every recorded way into `t`, and every action of `s` (a
    /// change near `s` may have changed its other moves too: on a map, the
    /// diagonals that now cut a blocked corner).
    pub(super) fn suspect_around(&mut self, s: Row, t: Row, rows: usize) {
        self.index_predecessors(rows);
        for i in self.pred_start[t]..self.pred_start[t + 1] {
            let (p, b) = self.pred[i];
            self.mark_suspect(p as usize * self.actions + b as usize);
        }
        for b in 0..self.actions {
            if self.last_to[s * self.actions + b] != NONE {
                self.mark_suspect(s * self.actions + b);
            }
        }
    }

    fn mark_suspect(&mut self, edge: usize) {
        if !self.suspect[edge] {
            self.suspect[edge] = true;
            self.suspects += 1;
        }
    }

    /// Pair `edge` was tried: no longer suspect.
    pub(super) fn tried_again(&mut self, edge: usize) {
        if self.suspect[edge] {
            self.suspect[edge] = false;
            self.suspects -= 1;
        }
    }

    /// Suspect pairs waiting to be re-tried.
    pub fn suspects(&self) -> usize {
        self.suspects
    }

    /// The action that re-tries the nearest suspect pair: a suspect action
    /// where the agent is, else the first action of a shortest path of
    /// recorded outcomes to a row that has one. `None` when nothing is
    /// suspect; suspects no recorded path reaches are dropped.
    pub fn toward_suspect<D: Distance>(&mut self, learner: &Learner<D>) -> Option<ActionId> {
        if self.suspects == 0 {
            return None;
        }
        let here = learner.current_row()?;
        // The agent may stand where it has not stepped from yet (a teleport
        // into a state new to the learner, after a change removed the one
        // it was in): nothing recorded leads from there.
        self.grow(learner.table().len());
        let a_count = self.actions;
        let has_suspect =
            |w: &Watcher, r: Row| (0..a_count).find(|&b| w.suspect.get(r * a_count + b) == Some(&true));
        if let Some(b) = has_suspect(self, here) {
            return Some(b);
        }
        // Breadth first over recorded outcomes; `first[r]`: the first action
        // from `here` on the way to row r.
        let rows = self.last_to.len() / a_count.max(1);
        let mut first = vec![u8::MAX; rows];
        let mut queue = VecDeque::new();
        queue.push_back(here);
        let mut seen = vec![false; rows];
        seen[here] = true;
        while let Some(r) = queue.pop_front() {
            for b in 0..a_count {
                let to = self.last_to[r * a_count + b];
                if to == NONE || seen[to as usize] {
                    continue;
                }
                let to = to as Row;
                seen[to] = true;
                first[to] = if r == here { b as u8 } else { first[r] };
                if has_suspect(self, to).is_some() {
                    return Some(first[to] as ActionId);
                }
                queue.push_back(to);
            }
        }
        // Out of reach as far as the agent knows: left to the explorer.
        self.suspect.fill(false);
        self.suspects = 0;
        None
    }
}
