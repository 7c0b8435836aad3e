//! Noticing that the world changed, and repairing the table: a [`Watcher`]
//! sits between the walk and a [`Learner`], compares every outcome with what
//! the agent saw the last time it took the same action in the same state,
//! and when they differ raises every entry that relied on the old outcome.
//!
//! It costs O(1) per step (one comparison against a per-(state, action)
//! record of the last outcome) and nothing at all on runs that do not use
//! it: the learner's own step is unchanged. Its memory is the agent's own
//! one-step observations, O(N·A), the same transitions the table's
//! one-step entries hold (see [`Learner::consolidate`]), indexed so that
//! the check is O(1) instead of a scan of the state's column.
//!
//! # Repair
//!
//! When `(s, a)` no longer leads where it did, every entry `(x, g)` whose
//! best-action path from `x` toward `g` reaches `s` and takes `a` there was
//! computed through the old outcome and may be too short: it is raised to
//! "unknown". Those are found per goal `g` with `best[s][g] = a`: the
//! subtree of `s` in `g`'s tree of best actions, walked backwards from `s`
//! over the recorded outcomes (O(subtree) per such goal, after O(N·A) to
//! index the outcomes by target). The table is then refilled by learning and, when the learner
//! consolidates, by one consolidation from its one-step entries
//! ([`Watcher::settle`]). A Lyapunov failure while exploiting (the learned
//! distance did not fall by the step's cost) raises the same way for its one
//! goal.

mod saved;
mod suspects;

pub use saved::WatcherState;

use super::kernels::BLOCK;
use super::{Learner, Rule};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::Row;
use crate::world::{ActionId, StateId, Step};

/// No outcome recorded yet.
const NONE: u32 = u32::MAX;

/// Outcome changes of one pair, at least, before it may count as
/// non-deterministic...
const NONDETERMINISTIC_CHANGES: u8 = 3;

/// What a [`Watcher`] has noticed so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Detections {
    /// Steps whose outcome led somewhere other than the last time.
    pub outcome: u64,
    /// Steps whose outcome cost something other than the last time (same place).
    pub cost: u64,
    /// Exploit steps after which the learned distance did not fall by the cost.
    pub lyapunov: u64,
    /// Table entries raised by repairs.
    pub raised: u64,
    /// Consolidations run to refill the table after repairs.
    pub consolidations: u64,
    /// (state, action) pairs that keep leading to different places.
    pub nondeterministic_pairs: u64,
}

impl Detections {
    /// Every detection: outcome, cost and Lyapunov.
    pub fn total(&self) -> u64 {
        self.outcome + self.cost + self.lyapunov
    }
}

/// What one observed step showed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Noticed {
    /// Nothing new, or a first try.
    Nothing,
    /// The outcome differed from the last time (and entries were raised).
    Changed,
    /// The pair now counts as non-deterministic (first time only).
    NonDeterministic,
}

/// Watches a learner's walk for changes; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct Watcher {
    actions: usize,
    /// Last outcome of each (row, action): target row (`NONE` if untried).
    last_to: Vec<u32>,
    /// ...and its cost.
    last_cost: Vec<f64>,
    /// Outcome changes per pair, saturating.
    changes: Vec<u8>,
    /// Raises since the last [`settle`](Self::settle).
    pending: bool,
    detections: Detections,
    /// The first non-deterministic pair, as (state, action).
    first_nondeterministic: Option<(StateId, ActionId)>,
    /// Scratch: per row, the stamp of the goal it was last raised for.
    status: Vec<u8>,
    path: Vec<Row>,
    /// Scratch: the recorded outcomes indexed by target.
    pred_start: Vec<usize>,
    pred: Vec<(u32, u8)>,
    /// Scratch: the rows raised for one goal.
    subtree: Vec<Row>,
    /// Pairs to re-try soon ([`suspects`]): per pair, and how many.
    suspect: Vec<bool>,
    suspects: usize,
    /// The pair walked at the learner's latest step, that step, and
    /// whether the pair's outcome before it (the same place) ended an
    /// episode (`None`: no such outcome): the walk into a state that ends an
    /// episode (`mark_terminal`) is no sign that the state became a dead
    /// end, even when it left that state (a self-loop). Not saved: nothing
    /// marks a state terminal between a step and a checkpoint.
    walked: Option<(usize, u64, Option<bool>)>,
    /// Per pair: whether its last outcome ended an episode.
    ended: Vec<bool>,
    /// Per row: whether the walk has left it after arriving there by a step
    /// that did not end the episode (since it was last found a dead end).
    /// A state left only after resets there (an environment that may start
    /// where its episodes end) is no dead end when an episode ends there.
    passed: Vec<bool>,
    /// The row the latest step arrived at, until an episode ends there.
    arrived: Option<Row>,
    // (`ended`, `passed` and `arrived` are read by `mark_terminal` only,
    // which changing-world checkpoints never call: not saved either.)
}

/// A distance as a heap key (never NaN).
#[derive(Clone, Copy, Debug)]
struct Ordered(f64);

impl PartialEq for Ordered {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}

impl Eq for Ordered {}

impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl Watcher {
    /// A watcher for a world with `actions` actions.
    pub fn new(actions: usize) -> Self {
        Watcher {
            actions,
            last_to: Vec::new(),
            last_cost: Vec::new(),
            changes: Vec::new(),
            pending: false,
            detections: Detections::default(),
            first_nondeterministic: None,
            status: Vec::new(),
            path: Vec::new(),
            pred_start: Vec::new(),
            pred: Vec::new(),
            subtree: Vec::new(),
            suspect: Vec::new(),
            suspects: 0,
            walked: None,
            ended: Vec::new(),
            passed: Vec::new(),
            arrived: None,
        }
    }

    /// What it has noticed so far.
    pub fn detections(&self) -> Detections {
        self.detections
    }

    /// The first (state, action) found non-deterministic.
    pub fn first_nondeterministic(&self) -> Option<(StateId, ActionId)> {
        self.first_nondeterministic
    }

    /// Whether raises are waiting for [`settle`](Self::settle).
    pub fn pending(&self) -> bool {
        self.pending
    }

    fn grow(&mut self, rows: usize) {
        let pairs = rows * self.actions;
        if self.last_to.len() < pairs {
            self.last_to.resize(pairs, NONE);
            self.last_cost.resize(pairs, f64::NAN);
            self.changes.resize(pairs, 0);
            self.suspect.resize(pairs, false);
        }
        // Not saved (see `walked`): a watcher restored from a checkpoint
        // starts with none.
        if self.ended.len() < pairs {
            self.ended.resize(pairs, false);
        }
        if self.passed.len() < rows {
            self.passed.resize(rows, false);
        }
    }

    /// Feeds one step to `learner` ([`Learner::observe`]) after comparing
    /// its outcome with the last one of the same (state, action); a
    /// difference raises every entry that relied on the old outcome.
    ///
    /// # Errors
    /// As [`Learner::observe`].
    pub fn observe<D: Distance>(
        &mut self,
        learner: &mut Learner<D>,
        action: ActionId,
        step: Step,
    ) -> Result<Noticed> {
        let from = learner.current_row().ok_or(Error::NoWalk { call: "observe" })?;
        if action >= self.actions {
            return Err(Error::ActionOutOfRange {
                action,
                actions: self.actions,
            });
        }
        self.grow(learner.table().len());
        let edge = from * self.actions + action;
        let to_row = learner.table().row_of(step.to);
        let mut noticed = Noticed::Nothing;
        let last = self.last_to[edge];
        let ended_before = (last != NONE && to_row == Some(last as Row)).then(|| self.ended[edge]);
        if self.arrived == Some(from) {
            self.passed[from] = true;
        }
        if last != NONE {
            let moved = to_row != Some(last as Row);
            let recosted = !moved && self.last_cost[edge] != step.cost;
            if moved || recosted {
                if moved {
                    self.detections.outcome += 1;
                } else {
                    self.detections.cost += 1;
                }
                noticed = Noticed::Changed;
                // Even with nothing to raise (an opening), the table is
                // refilled: the new outcome may shorten many entries.
                self.pending = true;
                self.changes[edge] = self.changes[edge].saturating_add(1);
                // The other ways into where it led may have changed too.
                if moved && self.changes[edge] < NONDETERMINISTIC_CHANGES {
                    self.suspect_around(from, last as Row, learner.table().len());
                }
                // The old outcome is gone: the refill must not use it.
                self.last_to[edge] = NONE;
                self.raise_through(learner, from, action, None);
                let tries = learner.tried(from, action);
                if self.changes[edge] == NONDETERMINISTIC_CHANGES
                    && u32::from(self.changes[edge]) * 4 >= tries
                {
                    self.detections.nondeterministic_pairs += 1;
                    if self.first_nondeterministic.is_none() {
                        self.first_nondeterministic = Some((learner.table().state(from), action));
                        noticed = Noticed::NonDeterministic;
                    }
                }
            }
        }
        learner.observe(action, step)?;
        self.walked = Some((edge, learner.steps(), ended_before));
        self.grow(learner.table().len());
        self.tried_again(edge);
        let to = learner
            .table()
            .row_of(step.to)
            .expect("observe inserts the state");
        self.last_to[edge] = to as u32;
        self.last_cost[edge] = step.cost;
        self.ended[edge] = false;
        self.arrived = Some(to);
        if noticed != Noticed::Nothing {
            self.propagate_decreases(learner, from, action);
        }
        Ok(noticed)
    }

    /// The episode ended where the agent is ([`Learner::mark_terminal`],
    /// which this calls): no action can be taken there. If the state has
    /// become a dead end (a cell that turned into a hole), every entry
    /// whose path left it is raised; but not the one walked at the latest
    /// step, the walk that ended here (a self-loop into a state that ends
    /// the episode). It has become one when the step that arrived did not
    /// end the episode the last time it was taken, or, taken for the first
    /// time, when the walk has left the state after arriving by a step that
    /// did not end the episode. A state whose actions were only taken after
    /// resets there (an environment that may start where its episodes end)
    /// is no dead end, and neither is one entered again the way that ended
    /// an episode before.
    ///
    /// # Errors
    /// As [`Learner::mark_terminal`].
    pub fn mark_terminal<D: Distance>(&mut self, learner: &mut Learner<D>) -> Result<()> {
        learner.mark_terminal()?;
        let row = learner.current_row().expect("mark_terminal checked the walk");
        self.grow(learner.table().len());
        let latest = self.walked.filter(|&(_, at, _)| at == learner.steps());
        let just_walked = latest.map(|(e, _, _)| e);
        if self.arrived == Some(row) {
            self.arrived = None;
        }
        if let Some(e) = just_walked {
            self.ended[e] = true;
        }
        let dead_end = match latest {
            Some((_, _, Some(ended_before))) => !ended_before,
            _ => self.passed[row],
        };
        if !dead_end {
            return Ok(());
        }
        self.passed[row] = false;
        for b in 0..self.actions {
            let edge = row * self.actions + b;
            if self.last_to[edge] != NONE && Some(edge) != just_walked {
                self.detections.outcome += 1;
                self.last_to[edge] = NONE;
                self.pending = true;
                self.raise_through(learner, row, b, None);
            }
        }
        Ok(())
    }

    /// A Lyapunov failure seen while exploiting: from row `x` toward row
    /// `goal` the best action `action` was taken, and the learned distance
    /// did not fall by its cost. Raises every entry toward `goal` whose
    /// best-action path runs through (`x`, `action`).
    pub fn lyapunov_failure<D: Distance>(
        &mut self,
        learner: &mut Learner<D>,
        x: Row,
        goal: Row,
        action: ActionId,
    ) {
        self.grow(learner.table().len());
        self.detections.lyapunov += 1;
        self.pending = true;
        self.raise_through(learner, x, action, Some(goal));
    }

    /// After repairs: refills the table from what is left (one
    /// consolidation, for a learner that consolidates; a refresh for the
    /// model-based oracle). Returns whether anything was done.
    pub fn settle<D: Distance>(&mut self, learner: &mut Learner<D>) -> bool {
        if !self.pending {
            return false;
        }
        self.pending = false;
        if learner.rule() == Rule::Model {
            learner.refresh();
        } else if learner.consolidates() {
            learner.consolidate();
        } else {
            return false;
        }
        self.detections.consolidations += 1;
        true
    }

    /// Raises every entry `(x, g)` (for every goal, or `only`) whose
    /// best-action path reaches row `s` and takes `a` there: per goal, the
    /// subtree of `s` in the goal's tree of best actions, found backwards
    /// from `s` over the recorded outcomes (O(subtree) per goal, plus
    /// O(N·A) once to index the outcomes by target).
    fn raise_through<D: Distance>(
        &mut self,
        learner: &mut Learner<D>,
        s: Row,
        a: ActionId,
        only: Option<Row>,
    ) {
        let n = learner.table().len();
        let goals: Vec<Row> = match only {
            Some(g) => vec![g],
            None => (0..n)
                .filter(|&g| learner.table().best(s, g) == Some(a) && learner.table().get(s, g).is_finite())
                .collect(),
        };
        if goals.is_empty() {
            return;
        }
        self.index_predecessors(n);
        self.status.clear();
        self.status.resize(n, 0);
        let mut raised = 0;
        for (k, g) in goals.into_iter().enumerate() {
            // Marks are per goal: a goal's stamp is its position, plus 1, mod 255.
            let stamp = (k % 255) as u8 + 1;
            if stamp == 1 && k > 0 {
                self.status.fill(0);
            }
            self.path.clear();
            self.subtree.clear();
            self.path.push(s);
            self.status[s] = stamp;
            while let Some(cur) = self.path.pop() {
                self.subtree.push(cur);
                if cur == g {
                    continue;
                }
                for i in self.pred_start[cur]..self.pred_start[cur + 1] {
                    let (p, b) = self.pred[i];
                    let p = p as Row;
                    if self.status[p] != stamp && learner.table().best(p, g) == Some(b as ActionId) {
                        self.status[p] = stamp;
                        self.path.push(p);
                    }
                }
            }
            for &x in &self.subtree {
                learner.raise_entry(x, g);
            }
            raised += self.subtree.len() as u64;
            self.refill(learner, g, stamp);
        }
        learner.entries_raised();
        self.detections.raised += raised;
    }

    /// Refills the raised entries toward `g` (the rows of `subtree`, marked
    /// `stamp`) from the entries around them: a Dijkstra over the subtree
    /// seeded by the recorded outcomes that leave it. Each refilled entry is
    /// the length of a path of recorded outcomes, with its first action as
    /// the best action, so the table stays a Lyapunov function; what it
    /// cannot refill stays unknown until learnt again.
    fn refill<D: Distance>(&mut self, learner: &mut Learner<D>, g: Row, stamp: u8) {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let a_count = self.actions;
        let inside = |st: &[u8], y: Row| y != g && st[y] == stamp;
        let mut heap = BinaryHeap::new();
        for &x in &self.subtree {
            for b in 0..a_count {
                let y = self.last_to[x * a_count + b];
                if y == NONE || inside(&self.status, y as Row) {
                    continue;
                }
                let y = y as Row;
                let rest = if y == g {
                    D::ZERO
                } else {
                    learner.table().get(y, g)
                };
                let Some(c) = D::from_cost(self.last_cost[x * a_count + b]) else {
                    continue;
                };
                let cand = c.add(rest);
                if cand.is_finite() && cand < learner.table().get(x, g) {
                    learner.repair_entry(x, g, cand, b);
                    heap.push(Reverse((Ordered(cand.to_f64()), x)));
                }
            }
        }
        self.lower_backward(learner, g, &mut heap, |p| inside(&self.status, p) || p == g);
    }

    /// Dijkstra backward toward goal `g` over the recorded outcomes, from
    /// the entries already in `heap`: every entry `p → g` that a recorded
    /// outcome of `p` into a settled row makes shorter is lowered, with that
    /// outcome's action as its best, for the rows `admit` lets in.
    fn lower_backward<D: Distance>(
        &self,
        learner: &mut Learner<D>,
        g: Row,
        heap: &mut std::collections::BinaryHeap<std::cmp::Reverse<(Ordered, Row)>>,
        admit: impl Fn(Row) -> bool,
    ) {
        use std::cmp::Reverse;
        let a_count = self.actions;
        while let Some(Reverse((Ordered(d), x))) = heap.pop() {
            let dx = learner.table().get(x, g);
            if d > dx.to_f64() || x == g {
                continue;
            }
            for i in self.pred_start[x]..self.pred_start[x + 1] {
                let (p, b) = self.pred[i];
                let (p, b) = (p as Row, b as ActionId);
                if !admit(p) {
                    continue;
                }
                let Some(c) = D::from_cost(self.last_cost[p * a_count + b]) else {
                    continue;
                };
                let cand = c.add(dx);
                if cand.is_finite() && cand < learner.table().get(p, g) {
                    learner.repair_entry(p, g, cand, b);
                    heap.push(Reverse((Ordered(cand.to_f64()), p)));
                }
            }
        }
    }

    /// After a new outcome of (`s`, `a`): for every goal it now leads to
    /// sooner, lowers `s`'s entry and then, backwards over the recorded
    /// outcomes, every entry that can now go through it (a Dijkstra per
    /// goal over the entries that fall). An opening thus reaches the whole
    /// table at once, in time proportional to what it changes.
    fn propagate_decreases<D: Distance>(&mut self, learner: &mut Learner<D>, s: Row, a: ActionId) {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let a_count = self.actions;
        let n = learner.table().len();
        let t = self.last_to[s * a_count + a] as Row;
        let Some(c) = D::from_cost(self.last_cost[s * a_count + a]) else {
            return;
        };
        self.index_predecessors(n);
        let mut heap = BinaryHeap::new();
        let mut lowered = false;
        for g in 0..n {
            let rest = if t == g {
                D::ZERO
            } else {
                learner.table().get(t, g)
            };
            let cand = c.add(rest);
            if !(cand.is_finite() && cand < learner.table().get(s, g)) {
                continue;
            }
            learner.repair_entry(s, g, cand, a);
            lowered = true;
            heap.push(Reverse((Ordered(cand.to_f64()), s)));
            self.lower_backward(learner, g, &mut heap, |_| true);
        }
        if lowered {
            learner.entries_lowered();
        }
    }

    /// Indexes the recorded outcomes by target row: `pred[pred_start[t]..pred_start[t + 1]]`
    /// are the (row, action) pairs last seen to lead to `t`.
    fn index_predecessors(&mut self, n: usize) {
        self.pred_start.clear();
        self.pred_start.resize(n + 1, 0);
        let pairs = n * self.actions;
        for &t in &self.last_to[..pairs] {
            if t != NONE {
                self.pred_start[t as usize + 1] += 1;
            }
        }
        for i in 0..n {
            self.pred_start[i + 1] += self.pred_start[i];
        }
        let mut fill = self.pred_start.clone();
        self.pred.clear();
        self.pred.resize(self.pred_start[n], (0, 0));
        for (i, &t) in self.last_to[..pairs].iter().enumerate() {
            if t != NONE {
                self.pred[fill[t as usize]] = ((i / self.actions) as u32, (i % self.actions) as u8);
                fill[t as usize] += 1;
            }
        }
    }
}

impl<D: Distance> Learner<D> {
    /// Raises entry (`from` → `goal`) to unknown, keeping what the learner
    /// derives from the table valid (call [`entries_raised`](Self::entries_raised)
    /// after a batch).
    pub(crate) fn raise_entry(&mut self, from: Row, goal: Row) {
        self.table.set(from, goal, D::INFINITY, None);
        if self.rule.backward() {
            self.derived.mirror[from * self.derived.mirror_stride + goal] = D::INFINITY;
        }
        // Block bounds are upper bounds and assume entries only fall.
        let i = goal * self.derived.block_stride + from / BLOCK;
        if let Some(bound) = self.derived.block_max.get_mut(i) {
            *bound = D::INFINITY;
        }
    }

    /// Sets entry (`from` → `goal`) to `d` by `action`, lower than it is,
    /// keeping the mirror in step (the block bound was raised already).
    pub(crate) fn repair_entry(&mut self, from: Row, goal: Row, d: D, action: ActionId) {
        self.table.set(from, goal, d, Some(action));
        if self.rule.backward() {
            self.derived.mirror[from * self.derived.mirror_stride + goal] = d;
        }
    }

    /// After entries were lowered outside the rules' own updates (block
    /// bounds stay upper bounds): every row counts as changed, so that
    /// backups over it run again.
    pub(crate) fn entries_lowered(&mut self) {
        self.rows.row_changed.fill(self.counts.steps);
        self.counts.last_improvement = self.counts.steps;
    }

    /// After raises: a backup skipped because its successor row had not
    /// changed may now improve a raised entry, so every row counts as changed.
    pub(crate) fn entries_raised(&mut self) {
        self.rows.row_changed.fill(self.counts.steps);
        self.counts.last_improvement = self.counts.steps;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{self, World};

    #[test]
    fn a_changed_outcome_raises_what_relied_on_it() {
        // a -> b -> c -> d, then b's action is sent back to a.
        let w = world::GraphWorld::parse("a go b\nb go c\nc go d\nd go d\n", "line").unwrap();
        let mut l = Learner::<u16>::new(Rule::Bellman, 1);
        let mut watch = Watcher::new(1);
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| w.state_by_label(s).unwrap());
        l.begin_episode(a);
        for _ in 0..3 {
            let s = l.current_state().unwrap();
            assert_eq!(watch.observe(&mut l, 0, w.step(s, 0)).unwrap(), Noticed::Nothing);
        }
        assert_eq!(l.table().distance(a, d), Some(3));
        l.begin_episode(b);
        assert_eq!(
            watch.observe(&mut l, 0, Step { to: a, cost: 1.0 }).unwrap(),
            Noticed::Changed
        );
        let t = l.table();
        assert_eq!(
            t.distance(a, d),
            Some(u16::MAX),
            "a -> d went through b's old outcome"
        );
        assert_eq!(t.distance(b, c), Some(u16::MAX));
        assert_eq!(t.distance(c, d), Some(1), "c -> d did not use it");
        assert_eq!(t.distance(b, a), Some(1), "the new outcome is learned");
        assert_eq!(watch.detections().outcome, 1);
        assert!(watch.detections().raised >= 3);
    }

    #[test]
    fn the_walk_that_ends_an_episode_is_no_dead_end() {
        // One state whose one action stays put and ends the episode (a
        // Gymnasium environment with one observation), and a -> b, b -> b.
        let mut l = Learner::<u16>::new(Rule::Forward, 1);
        let mut watch = Watcher::new(1);
        l.begin_episode(0);
        watch.observe(&mut l, 0, Step { to: 0, cost: 1.0 }).unwrap();
        watch.mark_terminal(&mut l).unwrap();
        assert_eq!(l.table().distance(0, 0), Some(1), "the loop was walked");
        assert_eq!(watch.detections().outcome, 0);
        let mut l = Learner::<u16>::new(Rule::Forward, 1);
        let mut watch = Watcher::new(1);
        l.begin_episode(0);
        watch.observe(&mut l, 0, Step { to: 1, cost: 1.0 }).unwrap();
        watch.observe(&mut l, 0, Step { to: 1, cost: 1.0 }).unwrap();
        watch.mark_terminal(&mut l).unwrap();
        assert_eq!(l.table().distance(1, 1), Some(1));
        assert_eq!(watch.detections().outcome, 0);
        // A state left in an earlier episode that now ends one is a dead end.
        l.begin_episode(0);
        watch.observe(&mut l, 0, Step { to: 1, cost: 1.0 }).unwrap();
        watch.mark_terminal(&mut l).unwrap();
        assert_eq!(watch.detections().outcome, 1);
        assert_eq!(l.table().distance(1, 1), Some(u16::MAX));
    }

    #[test]
    fn a_state_where_episodes_start_and_end_is_no_dead_end() {
        // a <-> b by action 0; arriving at b ends the episode, and resets
        // may put the agent at b (a gridworld whose resets are uniform
        // over the cells, goal included). b is left only after resets.
        let (a, b) = (0, 1);
        let mut l = Learner::<u16>::new(Rule::Forward, 1);
        let mut watch = Watcher::new(1);
        for _ in 0..3 {
            l.begin_episode(b);
            watch.observe(&mut l, 0, Step { to: a, cost: 1.0 }).unwrap();
            watch.observe(&mut l, 0, Step { to: b, cost: 1.0 }).unwrap();
            watch.mark_terminal(&mut l).unwrap();
        }
        assert_eq!(watch.detections().outcome, 0);
        assert_eq!(
            l.table().distance(b, a),
            Some(1),
            "b -> a was walked after every reset"
        );
        assert_eq!(l.table().distance(b, b), Some(2));
        // A state whose episodes end only one way in, and that is left by a
        // self-loop that does not end them: the first end there looks like
        // a change, the ones after it no more.
        let mut l = Learner::<u16>::new(Rule::Forward, 2);
        let mut watch = Watcher::new(2);
        l.begin_episode(b);
        watch.observe(&mut l, 1, Step { to: b, cost: 1.0 }).unwrap();
        for _ in 0..3 {
            watch.observe(&mut l, 0, Step { to: a, cost: 1.0 }).unwrap();
            watch.observe(&mut l, 0, Step { to: b, cost: 1.0 }).unwrap();
            watch.mark_terminal(&mut l).unwrap();
            l.begin_episode(b);
            watch.observe(&mut l, 1, Step { to: b, cost: 1.0 }).unwrap();
        }
        assert_eq!(watch.detections().outcome, 2, "b's two actions, raised once");
        watch.settle(&mut l);
        assert_eq!(l.table().distance(b, a), Some(1));
    }

    #[test]
    fn a_saved_watcher_is_the_watcher() {
        let w = world::GraphWorld::parse("a go b\nb go c\nc go a\n", "ring").unwrap();
        let mut l = Learner::<u16>::new(Rule::Forward, 1);
        let mut watch = Watcher::new(1);
        l.begin_episode(0);
        for _ in 0..4 {
            let s = l.current_state().unwrap();
            watch.observe(&mut l, 0, w.step(s, 0)).unwrap();
        }
        // A change noticed and not yet settled: pending.
        l.begin_episode(1);
        watch.observe(&mut l, 0, Step { to: 0, cost: 2.0 }).unwrap();
        assert!(watch.pending());
        let rows = l.table().len();
        let mut back = Watcher::from_state(watch.state(), rows, 1).unwrap();
        assert_eq!(back.state(), watch.state());
        assert_eq!(
            format!("{:?}", (&back.last_to, back.pending, back.detections)),
            format!("{:?}", (&watch.last_to, watch.pending, watch.detections))
        );
        // ...and it goes on watching, as the one saved does.
        let mut again = l.clone();
        for (w, l) in [(&mut watch, &mut l), (&mut back, &mut again)] {
            w.observe(l, 0, Step { to: 1, cost: 1.0 }).unwrap();
            w.mark_terminal(l).unwrap();
        }
        assert_eq!(back.state(), watch.state());
        // What would index out of bounds is refused.
        let mut bad = watch.state();
        bad.last_to[0] = 99;
        assert!(
            Watcher::from_state(bad, rows, 1)
                .unwrap_err()
                .contains("beyond the table's")
        );
        assert!(
            Watcher::from_state(watch.state(), rows, 2)
                .unwrap_err()
                .contains("for 1 actions")
        );
        assert!(Watcher::from_state(watch.state(), 1, 1).is_err());
    }

    #[test]
    fn outcomes_that_keep_changing_are_called_non_deterministic() {
        let mut l = Learner::<u16>::new(Rule::Forward, 1);
        let mut watch = Watcher::new(1);
        l.begin_episode(0);
        let mut seen = Vec::new();
        for i in 0..12 {
            l.begin_episode(0);
            seen.push(
                watch
                    .observe(
                        &mut l,
                        0,
                        Step {
                            to: 1 + i % 2,
                            cost: 1.0,
                        },
                    )
                    .unwrap(),
            );
        }
        assert_eq!(
            seen.iter().filter(|&&n| n == Noticed::NonDeterministic).count(),
            1
        );
        assert_eq!(watch.first_nondeterministic(), Some((0, 0)));
    }
}
