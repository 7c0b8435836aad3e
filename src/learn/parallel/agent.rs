//! One agent of a shared-table run: its own walk and memory (as a
//! [`Learner`](crate::learn::Learner) keeps them), the shared table.

use std::sync::atomic::{AtomicBool, Ordering};

use super::kernels::{GoalPass, update_goal_row};
use super::packed::Packed;
use super::shared::Shared;
use crate::error::{Error, Result};
use crate::learn::consolidate::consolidate_table;
use crate::learn::kernels::BLOCK;
use crate::learn::{AgentView, Explorer, Rule};
use crate::rng::SeededRng;
use crate::table::{NO_ACTION, Row};
use crate::world::{ActionId, StateId, Step, World};

/// One agent: its own walk and memory, the shared table.
pub(super) struct Agent<'s, D: Packed> {
    pub(super) shared: &'s Shared<D>,
    pub(super) rule: Rule,
    /// Time since each row's last visit (saturating), as in [`Learner`](crate::learn::Learner).
    pub(super) since: Vec<D>,
    /// The smallest of `since` in each block of [`BLOCK`] rows, kept exact:
    /// the paper update skips a block none of whose states is recent enough.
    pub(super) since_min: Vec<D>,
    /// Without the forward relaxation: per goal row and block of [`BLOCK`]
    /// source rows, a bound on the block's largest distance as this agent
    /// last read it (`INFINITY`: none). Entries only decrease, so a bound
    /// stays true however stale; it is taken only over whole blocks, whose
    /// rows are fixed.
    pub(super) bound: Vec<D>,
    /// Scratch: the paper update's packed candidates.
    pub(super) cand: Vec<D::Word>,
    /// Action this agent last took in each row (`NO_ACTION` if none).
    pub(super) last: Vec<u8>,
    /// Times this agent tried each (row, action), saturating.
    pub(super) tried: Vec<u32>,
    pub(super) pairs_tried: u64,
    /// Cost each (row, action) took when this agent tried it.
    pub(super) action_cost: Vec<D>,
    pub(super) all_unit_costs: bool,
    /// Backward rules: per (row, action), one past the successor row's
    /// version at this agent's last backup over it (0: never).
    pub(super) backed_up: Vec<u64>,
    pub(super) current: Row,
    pub(super) current_state: StateId,
    pub(super) steps: u64,
    pub(super) last_improvement: u64,
    /// Consolidate when the last pair is tried (one agent only).
    pub(super) consolidate_when_all_tried: bool,
    pub(super) consolidated: bool,
}

impl<'s, D: Packed> Agent<'s, D> {
    pub(super) fn new(shared: &'s Shared<D>, rule: Rule, consolidate_when_all_tried: bool) -> Self {
        let (cap, a) = (shared.cap, shared.actions);
        Agent {
            shared,
            rule,
            since: vec![D::INFINITY; cap],
            since_min: vec![D::INFINITY; cap.div_ceil(BLOCK)],
            bound: if rule.forward() {
                Vec::new()
            } else {
                vec![D::INFINITY; cap * cap.div_ceil(BLOCK)]
            },
            cand: vec![D::pack(D::INFINITY, NO_ACTION); cap],
            last: vec![NO_ACTION; cap],
            tried: vec![0; cap * a],
            pairs_tried: 0,
            action_cost: vec![D::INFINITY; cap * a],
            all_unit_costs: true,
            backed_up: if rule.backward() {
                vec![0; cap * a]
            } else {
                Vec::new()
            },
            current: 0,
            current_state: 0,
            steps: 0,
            last_improvement: 0,
            consolidate_when_all_tried,
            consolidated: false,
        }
    }

    pub(super) fn begin(&mut self, state: StateId) -> Result<()> {
        let row = self.shared.claim(state)?;
        self.since.fill(D::INFINITY);
        self.since_min.fill(D::INFINITY);
        self.since[row] = D::ZERO;
        self.since_min[row / BLOCK] = D::ZERO;
        self.current = row;
        self.current_state = state;
        Ok(())
    }

    pub(super) fn walk<W: World + ?Sized>(
        &mut self,
        world: &W,
        explorer: &mut dyn Explorer<D>,
        rng: &mut SeededRng,
        steps: u64,
        stop: &AtomicBool,
    ) -> Result<()> {
        for done in 0..steps {
            if done % 4096 == 0 && stop.load(Ordering::Relaxed) {
                break;
            }
            let action = explorer.choose(&*self, rng);
            let step = world.step(self.current_state, action);
            self.observe(action, step)?;
        }
        Ok(())
    }

    /// [`Learner::observe`], on the shared table.
    fn observe(&mut self, action: ActionId, step: Step) -> Result<()> {
        let a_count = self.shared.actions;
        if action >= a_count {
            return Err(Error::ActionOutOfRange {
                action,
                actions: a_count,
            });
        }
        let cost = D::from_cost(step.cost).ok_or(Error::CostNotStorable {
            cost: step.cost,
            distance: D::NAME,
        })?;
        let from = self.current;
        self.steps += 1;
        self.last[from] = action as u8;
        let to = self.shared.claim(step.to)?;
        let edge = from * a_count + action;
        let first_try = self.tried[edge] == 0;
        if first_try {
            self.pairs_tried += 1;
        }
        self.tried[edge] = self.tried[edge].saturating_add(1);
        self.action_cost[edge] = cost;
        self.all_unit_costs &= cost.to_f64() == 1.0;
        let forward = self.rule.forward() && from != to;
        let mut improved = match (self.rule.backward(), forward) {
            (false, false) => self.paper_update::<false, false>(from, to, cost),
            (true, false) => self.paper_update::<true, false>(from, to, cost),
            (false, true) => self.paper_update::<false, true>(from, to, cost),
            (true, true) => self.paper_update::<true, true>(from, to, cost),
        };
        self.since[to] = D::ZERO;
        self.since_min[to / BLOCK] = D::ZERO;
        if self.rule.backward() {
            improved |= self.bellman_backup(from, action, cost, to);
        }
        if improved {
            self.last_improvement = self.steps;
        }
        self.current = to;
        self.current_state = step.to;
        if first_try
            && self.consolidate_when_all_tried
            && self.pairs_tried == (self.shared.len() * a_count) as u64
        {
            self.consolidate_now()?;
        }
        Ok(())
    }

    /// The paper's update of goal row `goal` on arriving there from `from`,
    /// with the forward relaxation through `from` if `FORWARD`. `BACKWARD`:
    /// record improved source rows for the backups' skipping.
    #[inline]
    fn paper_update<const BACKWARD: bool, const FORWARD: bool>(
        &mut self,
        from: Row,
        goal: Row,
        cost: D,
    ) -> bool {
        let sh = self.shared;
        let n = sh.len();
        let cap = sh.cap;
        let goal_cells = &sh.cells[goal * cap..goal * cap + n];
        let via = if FORWARD {
            &sh.cells[from * cap..from * cap + n]
        } else {
            &sh.cells[..0]
        };
        let blocks = n.div_ceil(BLOCK);
        // Forward rules keep no bounds, also on a self-loop (no relaxation).
        let bound = if self.bound.is_empty() {
            &mut self.bound[..]
        } else {
            let at = goal * cap.div_ceil(BLOCK);
            &mut self.bound[at..at + blocks]
        };
        let pass = GoalPass {
            since: &mut self.since[..n],
            since_min: &mut self.since_min[..blocks],
            bound,
            last: &self.last[..n],
            cand: &mut self.cand[..n],
            goal,
            goal_cells,
            via,
            version: &sh.version,
        };
        update_goal_row::<D, BACKWARD, FORWARD>(pass, cost)
    }

    /// One-step backup `d[from][g] ← min(d[from][g], cost + d[to][g])` for
    /// every goal `g`, skipped when row `to` has not changed since this
    /// agent's last backup over the same edge (which would be a no-op).
    fn bellman_backup(&mut self, from: Row, action: ActionId, cost: D, to: Row) -> bool {
        let sh = self.shared;
        let edge = from * sh.actions + action;
        // Acquire: the entries written before the version was bumped are
        // visible to the reads below.
        let version = sh.version[to].load(Ordering::Acquire);
        if self.backed_up[edge] == version + 1 {
            return false;
        }
        let n = sh.len();
        let mut improved = false;
        for g in 0..n {
            let cand = cost.add(D::read_distance(sh.cell(to, g)));
            let cell = sh.cell(from, g);
            if cand < D::read_distance(cell) && D::lower(cell, cand, action as u8) {
                improved = true;
            }
        }
        if improved {
            sh.version[from].fetch_add(1, Ordering::Release);
        }
        self.backed_up[edge] = version + 1;
        improved
    }

    /// Consolidation on the shared table (only while this is the only agent).
    fn consolidate_now(&mut self) -> Result<()> {
        let mut table = self.shared.to_table(u128::MAX)?;
        let n = table.len();
        if consolidate_table(
            &mut table,
            &self.action_cost[..n * self.shared.actions],
            self.all_unit_costs,
        ) {
            self.shared.load_table(&table);
            // Consolidation makes entries exact, so it only lowers them; but
            // the bounds are cheap to forget and then certainly true.
            self.bound.fill(D::INFINITY);
            for v in &self.shared.version {
                v.fetch_add(1, Ordering::Release);
            }
            self.last_improvement = self.steps;
        }
        self.consolidated = true;
        Ok(())
    }
}

impl<D: Packed> AgentView<D> for Agent<'_, D> {
    fn action_count(&self) -> usize {
        self.shared.actions
    }
    fn rows(&self) -> usize {
        self.shared.len()
    }
    fn current_row(&self) -> Option<Row> {
        Some(self.current)
    }
    fn current_state(&self) -> Option<StateId> {
        Some(self.current_state)
    }
    fn last_action(&self, row: Row) -> Option<ActionId> {
        match self.last[row] {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }
    fn tried(&self, row: Row, action: ActionId) -> u32 {
        self.tried[row * self.shared.actions + action]
    }
    fn fraction_tried(&self) -> f64 {
        let total = (self.shared.len() * self.shared.actions) as u64;
        if total == 0 {
            0.0
        } else {
            self.pairs_tried as f64 / total as f64
        }
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn is_terminal(&self, _: Row) -> bool {
        false
    }
    fn distance(&self, from: Row, to: Row) -> D {
        D::read_distance(self.shared.cell(from, to))
    }
    fn best(&self, from: Row, to: Row) -> Option<ActionId> {
        match D::read(self.shared.cell(from, to)).1 {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }
}
