//! Any optimal first move ([`FirstMoves::AnyOptimal`](super::FirstMoves)):
//! where several actions are optimal toward a goal, the one that extends
//! the current run, chosen greedily along the order.

use std::collections::HashMap;

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row};
use crate::world::transitions::NO_EDGE;
use crate::world::{StateId, World};

/// The bit of "no action" in a set of actions; actions are bits 0 to 62.
const NONE_BIT: u64 = 1 << 63;

/// The most actions a world may have for any-optimal compression.
pub const MAX_TIE_ACTIONS: usize = 63;

/// Checks that a world's actions fit the sets.
pub fn check_actions(actions: usize) -> Result<()> {
    if actions > MAX_TIE_ACTIONS {
        return Err(Error::TooManyActionsForTies {
            actions,
            max: MAX_TIE_ACTIONS,
        });
    }
    Ok(())
}

/// The transitions between a table's rows: `succ[row * A + a] = (next row,
/// cost)`, [`NO_EDGE`] where the next state is not a row (or its cost does
/// not fit `D`).
pub fn row_successors<D: Distance, W: World + ?Sized>(world: &W, ids: &[StateId]) -> Vec<(u32, D)> {
    let rows: HashMap<StateId, Row> = ids.iter().enumerate().map(|(r, &s)| (s, r)).collect();
    let actions = world.action_count();
    let mut succ = Vec::with_capacity(ids.len() * actions);
    for &s in ids {
        for a in 0..actions {
            let step = world.step(s, a);
            succ.push(match (rows.get(&step.to), D::from_cost(step.cost)) {
                (Some(&r), Some(c)) => (r as u32, c),
                _ => (NO_EDGE, D::INFINITY),
            });
        }
    }
    succ
}

/// Chooses, for one source row `s`, an optimal action toward every row, so
/// that runs in the order `rank` are as few as possible, written over
/// `best` (the table's best action from `s` toward each row).
///
/// An action is optimal from `s` toward `t` when its cost plus the table's
/// distance from where it leads to `t` (0 when it leads to `t`) equals the
/// table's distance from `s` to `t`, compared exactly in `D`. The table's
/// own action is always one; where it does not meet that equality, it
/// stays the only choice. Greedy over the order: keep the actions common to
/// the run so far, and start a new run when none is left (which gives the
/// fewest runs for these sets).
pub struct Ties<'a, D> {
    succ: &'a [(u32, D)],
    actions: usize,
    sets: Vec<u64>,
    in_order: Vec<u64>,
    chosen: Vec<u8>,
}

impl<'a, D: Distance> Ties<'a, D> {
    /// Over the row transitions `succ` of a world of `actions` actions, for
    /// `n` rows.
    pub fn new(succ: &'a [(u32, D)], actions: usize, n: usize) -> Self {
        Ties {
            succ,
            actions,
            sets: vec![0; n],
            in_order: vec![0; n],
            chosen: vec![0; n],
        }
    }

    /// Replaces `best` (from row `s` toward every row) by the chosen
    /// optimal actions for the order `rank`; `own[t]` is the table's
    /// distance from `s` to `t`, and `next[a]` the distances from the row
    /// action `a` leads to (`None` where it leads to no row).
    pub fn choose(&mut self, s: Row, best: &mut [u8], own: &[D], next: &[Option<&[D]>], rank: &[u32]) {
        let moves = &self.succ[s * self.actions..(s + 1) * self.actions];
        self.sets.fill(0);
        for (t, set) in self.sets.iter_mut().enumerate() {
            if best[t] == NO_ACTION {
                *set = NONE_BIT;
            }
        }
        for (a, (&(to, cost), from_next)) in moves.iter().zip(next).enumerate() {
            let Some(from_next) = from_next else { continue };
            for (t, ((set, &d), &rest)) in self.sets.iter_mut().zip(own).zip(*from_next).enumerate() {
                let rest = if to as usize == t { D::ZERO } else { rest };
                if d != D::INFINITY && cost.add(rest) == d {
                    *set |= 1 << a;
                }
            }
        }
        for (set, &b) in self.sets.iter_mut().zip(best.iter()) {
            if b != NO_ACTION && *set & (1 << b) == 0 {
                *set = 1 << b;
            }
        }
        for (t, &r) in rank.iter().enumerate() {
            self.in_order[r as usize] = self.sets[t];
        }
        greedy(&self.in_order, &mut self.chosen);
        for (t, &r) in rank.iter().enumerate() {
            best[t] = self.chosen[r as usize];
        }
    }
}

/// One action from each set, keeping the run's action while it is in the
/// sets that follow.
fn greedy(sets: &[u64], chosen: &mut [u8]) {
    let action = |set: u64| {
        if set & NONE_BIT != 0 {
            NO_ACTION
        } else {
            set.trailing_zeros() as u8
        }
    };
    let mut start = 0;
    let mut common = u64::MAX;
    for (i, &set) in sets.iter().enumerate() {
        if common & set == 0 {
            chosen[start..i].fill(action(common));
            start = i;
            common = set;
        } else {
            common &= set;
        }
    }
    chosen[start..].fill(action(common));
}
