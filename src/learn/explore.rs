//! Explorers: how the agent picks its next action while learning.

use crate::SeededRng;
use crate::distance::Distance;
use crate::learn::Learner;
use crate::world::ActionId;
use rand::RngExt;

/// Picks the next action during exploration. Every random choice must come
/// from the `rng` passed in, so that a seed reproduces a run.
pub trait Explorer<D: Distance> {
    /// The action to take in the learner's current state.
    fn choose(&mut self, learner: &Learner<D>, rng: &mut SeededRng) -> ActionId;
}

/// The built-in explorers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ExplorerKind {
    /// The paper's: an action other than the last one taken in this state,
    /// uniformly among the others (any action on a first visit). With two
    /// actions this strictly alternates per state, which can lock the walk
    /// into a cycle.
    Different,
    /// Uniformly random.
    Random,
}

impl ExplorerKind {
    /// Name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ExplorerKind::Different => "different",
            ExplorerKind::Random => "random",
        }
    }

    /// A boxed explorer of this kind.
    pub fn build<D: Distance>(self) -> Box<dyn Explorer<D>> {
        match self {
            ExplorerKind::Different => Box::new(Different),
            ExplorerKind::Random => Box::new(Uniform),
        }
    }
}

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
    fn choose(&mut self, learner: &Learner<D>, rng: &mut SeededRng) -> ActionId {
        let row = learner.current_row().expect("walk has begun");
        different_from(learner.last_action(row), learner.table().action_count(), rng)
    }
}

impl<D: Distance> Explorer<D> for Uniform {
    fn choose(&mut self, learner: &Learner<D>, rng: &mut SeededRng) -> ActionId {
        rng.random_range(0..learner.table().action_count())
    }
}
