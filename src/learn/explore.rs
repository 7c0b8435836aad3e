//! Explorers: how the agent picks its next action while learning.

use crate::distance::Distance;
use crate::learn::Learner;
use crate::rng::SeededRng;
use crate::table::Row;
use crate::world::{ActionId, StateId};
use rand::RngExt;

/// What an explorer may look at: one agent's walk (where it is, what it
/// did and tried) and the table it learns. [`Learner`] is one. Rows are
/// table rows.
pub trait AgentView<D: Distance> {
    /// Number of actions of the world.
    fn action_count(&self) -> usize;
    /// Number of known states (table rows).
    fn rows(&self) -> usize;
    /// The current state's row, once a walk has begun.
    fn current_row(&self) -> Option<Row>;
    /// The world state the agent is in, once a walk has begun.
    fn current_state(&self) -> Option<StateId>;
    /// The action this agent last took in a row's state.
    fn last_action(&self, row: Row) -> Option<ActionId>;
    /// Times this agent has tried `action` in a row's state.
    fn tried(&self, row: Row, action: ActionId) -> u32;
    /// Fraction of (known state, action) pairs this agent has tried.
    fn fraction_tried(&self) -> f64;
    /// Transitions this agent has observed.
    fn steps(&self) -> u64;
    /// Whether a row is marked terminal ([`Learner::mark_terminal`]).
    fn is_terminal(&self, row: Row) -> bool;
    /// Whether a row has actions not yet tried (a row marked terminal has none).
    fn has_untried(&self, row: Row) -> bool {
        !self.is_terminal(row) && (0..self.action_count()).any(|a| self.tried(row, a) == 0)
    }
    /// The rows with untried actions ([`has_untried`](Self::has_untried)),
    /// in increasing order.
    fn untried_rows(&self) -> Box<dyn Iterator<Item = Row> + '_> {
        Box::new((0..self.rows()).filter(|&r| self.has_untried(r)))
    }
    /// The table's distance from row `from` to row `to` (`D::INFINITY` if unknown).
    fn distance(&self, from: Row, to: Row) -> D;
    /// The table's best action from row `from` toward row `to`.
    fn best(&self, from: Row, to: Row) -> Option<ActionId>;
    /// The row with untried actions that the table says is nearest from
    /// `from` (ties: the first row), if the table knows a way to any: where
    /// [`ExplorerKind::Frontier`] heads. Only rows with untried actions are
    /// looked at: each distance from `from` is in another goal row, a cache
    /// miss, and late in exploration few rows qualify.
    fn nearest_untried(&self, from: Row) -> Option<Row> {
        self.untried_rows()
            .map(|g| (self.distance(from, g), g))
            .filter(|(d, _)| d.is_finite())
            .min_by(|(a, _), (b, _)| a.partial_cmp(b).expect("finite distances"))
            .map(|(_, g)| g)
    }
}

impl<D: Distance> AgentView<D> for Learner<D> {
    fn action_count(&self) -> usize {
        self.table().action_count()
    }
    fn rows(&self) -> usize {
        self.table().len()
    }
    fn current_row(&self) -> Option<Row> {
        Learner::current_row(self)
    }
    fn current_state(&self) -> Option<StateId> {
        Learner::current_state(self)
    }
    fn last_action(&self, row: Row) -> Option<ActionId> {
        Learner::last_action(self, row)
    }
    fn tried(&self, row: Row, action: ActionId) -> u32 {
        Learner::tried(self, row, action)
    }
    fn fraction_tried(&self) -> f64 {
        Learner::fraction_tried(self)
    }
    fn steps(&self) -> u64 {
        Learner::steps(self)
    }
    fn is_terminal(&self, row: Row) -> bool {
        Learner::is_terminal(self, row)
    }
    fn has_untried(&self, row: Row) -> bool {
        let untried = self.derived.untried.contains(row);
        debug_assert_eq!(untried, {
            let a = self.table().action_count();
            !self.rows.terminal[row] && self.pairs.tried[row * a..(row + 1) * a].contains(&0)
        });
        untried
    }
    fn untried_rows(&self) -> Box<dyn Iterator<Item = Row> + '_> {
        Box::new(self.derived.untried.iter())
    }
    fn distance(&self, from: Row, to: Row) -> D {
        self.table().get(from, to)
    }
    fn best(&self, from: Row, to: Row) -> Option<ActionId> {
        self.table().best(from, to)
    }
    /// The same choice as the trait's, read 64 rows at a time: each
    /// distance lies in another goal row, a cache miss, so a word's rows are
    /// all asked for before any is compared.
    fn nearest_untried(&self, from: Row) -> Option<Row> {
        let (dist, _, stride) = self.table().storage();
        let mut nearest: Option<(D, Row)> = None;
        self.derived.untried.for_each_word(|rows| {
            #[cfg(target_arch = "x86_64")]
            for g in rows {
                crate::learn::kernels::prefetch(std::slice::from_ref(&dist[g * stride + from]));
            }
            for g in rows {
                let d = dist[g * stride + from];
                if d.is_finite() && nearest.is_none_or(|(best, _)| d < best) {
                    nearest = Some((d, g));
                }
            }
        });
        nearest.map(|(_, g)| g)
    }
}

/// Why an explorer's saved state ([`Explorer::state_words`]) cannot be
/// restored: what is wrong with the words.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadExplorerState(pub String);

/// Picks the next action during exploration. Every random choice must come
/// from the `rng` passed in, so that a seed reproduces a run.
pub trait Explorer<D: Distance> {
    /// The action to take in the agent's current state. A `&Learner<D>`
    /// coerces to the view.
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId;

    /// The explorer's internal state as words, for checkpoints
    /// ([`crate::train::checkpoint`]); empty for explorers without state.
    fn state_words(&self) -> Vec<u64> {
        Vec::new()
    }

    /// Restores what [`state_words`](Self::state_words) returned, for a
    /// learner whose table has `rows` rows.
    ///
    /// # Errors
    /// [`BadExplorerState`] saying what is wrong with the words.
    fn restore_words(&mut self, words: &[u64], rows: usize) -> Result<(), BadExplorerState> {
        let _ = rows;
        if words.is_empty() {
            Ok(())
        } else {
            Err(BadExplorerState(format!(
                "this explorer has no state, but {} words were given",
                words.len()
            )))
        }
    }
}

/// `None` as `u64::MAX`, for [`Explorer::state_words`].
fn row_word(row: Option<Row>) -> u64 {
    row.map_or(u64::MAX, |r| r as u64)
}

/// The inverse of [`row_word`], checking the row against the table's `rows`.
fn word_row(word: u64, rows: usize, what: &str) -> Result<Option<Row>, BadExplorerState> {
    match word {
        u64::MAX => Ok(None),
        w if w < rows as u64 => Ok(Some(w as Row)),
        w => Err(BadExplorerState(format!(
            "{what} row {w} is not below the table's {rows} rows"
        ))),
    }
}

/// The built-in explorers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum ExplorerKind {
    /// The paper's: an action other than the last one taken in this state,
    /// uniformly among the others (any action on a first visit). With two
    /// actions this strictly alternates per state, which can lock the walk
    /// into a cycle.
    Different,
    /// Uniformly random.
    Random,
    /// The action tried least often in this state, ties broken at random.
    LeastTried,
    /// The paper's simulated annealing (Section 3.3.1): with a probability
    /// that grows over time, follow the learned best action toward a goal
    /// picked at random; otherwise explore least-tried.
    Anneal,
    /// Ours: try an untried action here if there is one; otherwise head, by
    /// the learned best actions, for the nearest known state that still has
    /// untried actions (states marked [terminal](Learner::mark_terminal) have
    /// none); once every action everywhere has been tried, explore
    /// least-tried.
    Frontier,
    /// For worlds that change: [`Frontier`](ExplorerKind::Frontier) while
    /// some known action is untried, then in each state the action tried
    /// least recently there, in turn (a rotor-router walk: on a strongly
    /// connected world it settles into a tour that re-tries every
    /// (state, action) once per lap), so that changes, and openings above
    /// all, are found again.
    Recent,
}

impl ExplorerKind {
    /// A boxed explorer of this kind. It is `Send + Sync`, so that a learner
    /// and its explorer can be moved to another thread (the Python bindings
    /// run long walks with the interpreter released).
    pub fn build<D: Distance>(self) -> Box<dyn Explorer<D> + Send + Sync> {
        match self {
            ExplorerKind::Different => Box::new(Different),
            ExplorerKind::Random => Box::new(Uniform),
            ExplorerKind::LeastTried => Box::new(LeastTried),
            ExplorerKind::Anneal => Box::new(Anneal::default()),
            ExplorerKind::Frontier => Box::new(Frontier::default()),
            ExplorerKind::Recent => Box::new(Recent::default()),
        }
    }
}

named_enum!(ExplorerKind {
    Different => "different",
    Random => "random",
    LeastTried => "least-tried",
    Anneal => "anneal",
    Frontier => "frontier",
    Recent => "recent",
});

/// The paper's explorer; see [`ExplorerKind::Different`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Different;

/// Uniformly random actions; see [`ExplorerKind::Random`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Uniform;

/// An action other than `last`, uniformly among the rest; any action if
/// `last` is `None` or there is only one action.
pub fn different_from(last: Option<ActionId>, action_count: usize, rng: &mut SeededRng) -> ActionId {
    match last {
        Some(last) if action_count > 1 => {
            let a = rng.random_range(0..action_count - 1);
            if a >= last { a + 1 } else { a }
        }
        _ => rng.random_range(0..action_count),
    }
}

impl<D: Distance> Explorer<D> for Different {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        let row = learner.current_row().expect("walk has begun");
        different_from(learner.last_action(row), learner.action_count(), rng)
    }
}

impl<D: Distance> Explorer<D> for Uniform {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        rng.random_range(0..learner.action_count())
    }
}

/// See [`ExplorerKind::LeastTried`].
#[derive(Clone, Copy, Debug, Default)]
pub struct LeastTried;

/// The least-tried action in the learner's current state, ties at random.
fn least_tried<D: Distance>(learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
    let row = learner.current_row().expect("walk has begun");
    let a_count = learner.action_count();
    let fewest = (0..a_count).map(|a| learner.tried(row, a)).min().unwrap_or(0);
    let ties = (0..a_count).filter(|&a| learner.tried(row, a) == fewest).count();
    let pick = rng.random_range(0..ties);
    (0..a_count)
        .filter(|&a| learner.tried(row, a) == fewest)
        .nth(pick)
        .expect("pick < ties")
}

impl<D: Distance> Explorer<D> for LeastTried {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        least_tried(learner, rng)
    }
}

/// See [`ExplorerKind::Anneal`].
///
/// The probability of exploiting at step `t` is
/// `max_exploit · (1 − exp(−t / (tau_per_state · N)))`, with `N` the states
/// known so far: the temperature falls as the agent has seen more of its
/// world, and some exploration always remains.
#[derive(Clone, Copy, Debug)]
pub struct Anneal {
    /// Upper limit of the exploit probability.
    pub max_exploit: f64,
    /// Time constant of the schedule, in steps per known state.
    pub tau_per_state: f64,
    goal: Option<Row>,
}

impl Default for Anneal {
    fn default() -> Self {
        Anneal {
            max_exploit: 0.5,
            tau_per_state: 20.0,
            goal: None,
        }
    }
}

impl<D: Distance> Explorer<D> for Anneal {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        let row = learner.current_row().expect("walk has begun");
        let tau = self.tau_per_state * learner.rows() as f64;
        let p = self.max_exploit * (1.0 - (-(learner.steps() as f64) / tau).exp());
        if rng.random_bool(p.clamp(0.0, 1.0)) {
            if self.goal == Some(row) || self.goal.is_none_or(|g| learner.best(row, g).is_none()) {
                self.goal = Some(rng.random_range(0..learner.rows()));
            }
            if let Some(a) = self.goal.and_then(|g| learner.best(row, g)) {
                return a;
            }
        }
        least_tried(learner, rng)
    }

    fn state_words(&self) -> Vec<u64> {
        vec![
            self.max_exploit.to_bits(),
            self.tau_per_state.to_bits(),
            row_word(self.goal),
        ]
    }

    fn restore_words(&mut self, words: &[u64], rows: usize) -> Result<(), BadExplorerState> {
        let &[max_exploit, tau, goal] = words else {
            return Err(BadExplorerState(format!(
                "anneal keeps 3 words of state, not {}",
                words.len()
            )));
        };
        let (max_exploit, tau) = (f64::from_bits(max_exploit), f64::from_bits(tau));
        if !((0.0..=1.0).contains(&max_exploit) && tau.is_finite() && tau > 0.0) {
            return Err(BadExplorerState(format!(
                "anneal schedule max_exploit {max_exploit}, tau_per_state {tau}: expected a probability and a positive time"
            )));
        }
        *self = Anneal {
            max_exploit,
            tau_per_state: tau,
            goal: word_row(goal, rows, "anneal goal")?,
        };
        Ok(())
    }
}

/// See [`ExplorerKind::Frontier`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Frontier {
    target: Option<Row>,
}

impl Frontier {
    /// Whether a row has actions left to try; a row marked terminal has none.
    fn has_untried<D: Distance>(learner: &dyn AgentView<D>, row: Row) -> bool {
        learner.has_untried(row)
    }
}

impl<D: Distance> Explorer<D> for Frontier {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        let row = learner.current_row().expect("walk has begun");
        if Self::has_untried(learner, row) {
            self.target = None;
            return least_tried(learner, rng);
        }
        if learner.fraction_tried() >= 1.0 {
            // Nothing left to head for: don't rescan the table every step.
            return least_tried(learner, rng);
        }
        let stale = self
            .target
            .is_none_or(|t| t == row || !Self::has_untried(learner, t));
        if stale {
            self.target = learner.nearest_untried(row);
        }
        match self.target.and_then(|t| learner.best(row, t)) {
            Some(a) => a,
            None => {
                self.target = None;
                least_tried(learner, rng)
            }
        }
    }

    fn state_words(&self) -> Vec<u64> {
        vec![row_word(self.target)]
    }

    fn restore_words(&mut self, words: &[u64], rows: usize) -> Result<(), BadExplorerState> {
        let &[target] = words else {
            return Err(BadExplorerState(format!(
                "frontier keeps 1 word of state, not {}",
                words.len()
            )));
        };
        self.target = word_row(target, rows, "frontier target")?;
        Ok(())
    }
}

/// See [`ExplorerKind::Recent`].
#[derive(Clone, Debug, Default)]
pub struct Recent {
    frontier: Frontier,
    /// Per row, the action to take there next once everything is tried.
    rotor: Vec<u8>,
}

impl<D: Distance> Explorer<D> for Recent {
    fn choose(&mut self, learner: &dyn AgentView<D>, rng: &mut SeededRng) -> ActionId {
        if learner.fraction_tried() < 1.0 {
            return self.frontier.choose(learner, rng);
        }
        let row = learner.current_row().expect("walk has begun");
        if self.rotor.len() < learner.rows() {
            self.rotor.resize(learner.rows(), 0);
        }
        let a_count = learner.action_count();
        let a = self.rotor[row] as usize % a_count;
        self.rotor[row] = ((a + 1) % a_count) as u8;
        a
    }

    /// The frontier's target, the number of rotors, then the rotors, eight to a word.
    fn state_words(&self) -> Vec<u64> {
        let mut words = vec![row_word(self.frontier.target), self.rotor.len() as u64];
        words.extend(self.rotor.chunks(8).map(|c| {
            let mut b = [0u8; 8];
            b[..c.len()].copy_from_slice(c);
            u64::from_le_bytes(b)
        }));
        words
    }

    fn restore_words(&mut self, words: &[u64], rows: usize) -> Result<(), BadExplorerState> {
        let [target, len, packed @ ..] = words else {
            return Err(BadExplorerState(format!(
                "recent keeps at least 2 words of state, not {}",
                words.len()
            )));
        };
        let len = usize::try_from(*len)
            .ok()
            .filter(|&n| n <= rows && packed.len() == n.div_ceil(8))
            .ok_or_else(|| {
                BadExplorerState(format!(
                    "recent: {len} rotors in {} words, for a table of {rows} rows",
                    packed.len()
                ))
            })?;
        let mut rotor: Vec<u8> = packed.iter().flat_map(|w| w.to_le_bytes()).collect();
        rotor.truncate(len);
        if let Some(r) = rotor.iter().find(|&&r| r as usize >= crate::world::MAX_ACTIONS) {
            return Err(BadExplorerState(format!("recent: a rotor at action {r}")));
        }
        self.frontier.target = word_row(*target, rows, "recent's frontier target")?;
        self.rotor = rotor;
        Ok(())
    }
}
