//! Worlds: deterministic discrete systems the agent explores.
//!
//! A [`World`] is what the *learner* may touch: it can ask which actions
//! exist and carry one out. A [`Model`] additionally lists every state, which
//! only baselines and evaluation use; no learner in this crate reads it.

pub mod analysis;
pub mod graph;

use std::borrow::Cow;
use std::path::Path;

pub use graph::GraphWorld;

use crate::SeededRng;
use crate::error::{Error, Result};

/// A world state. Worlds number their states densely from 0 where they can;
/// learners map these ids to their own table rows in discovery order.
pub type StateId = u32;

/// An action, numbered `0..World::action_count()`.
pub type ActionId = usize;

/// The most actions a world may have: best actions are stored in one byte,
/// with one value reserved for "none".
pub const MAX_ACTIONS: usize = 255;

/// The outcome of carrying out one action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The state the action led to.
    pub to: StateId,
    /// The time the action took; always positive.
    pub cost: f64,
}

/// What a world's action costs look like; it picks the table's distance type.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CostKind {
    /// Every action takes one time step.
    Unit,
    /// Every cost is a positive integer no larger than `max`.
    Integer {
        /// The largest cost of any action.
        max: u64,
    },
    /// Costs are positive real numbers.
    Real,
}

/// A deterministic world as the learner experiences it.
///
/// Implementations must be deterministic: the same state and action always
/// give the same [`Step`].
pub trait World {
    /// Number of actions; every action is available in every state.
    fn action_count(&self) -> usize;
    /// Human-readable name of an action.
    fn action_label(&self, action: ActionId) -> Cow<'_, str>;
    /// Human-readable name of a state.
    fn state_label(&self, state: StateId) -> Cow<'_, str>;
    /// The state with this label, if any.
    fn state_by_label(&self, label: &str) -> Option<StateId>;
    /// Carries out `action` in `state`.
    fn step(&self, state: StateId, action: ActionId) -> Step;
    /// Where a walk starts; worlds without a natural start draw one from `rng`.
    fn start_state(&self, rng: &mut SeededRng) -> StateId;
    /// What the action costs look like.
    fn cost_kind(&self) -> CostKind {
        CostKind::Unit
    }
    /// An upper bound on the number of states, if the world knows one. The
    /// learner uses it only to choose a compact distance type.
    fn state_count_hint(&self) -> Option<usize> {
        None
    }
}

/// A world whose states can be listed: ids `0..state_count()`.
///
/// Baselines ([`crate::baseline`]) and evaluation use this; learners do not.
pub trait Model: World {
    /// Number of states.
    fn state_count(&self) -> usize;
}

/// Where a world came from, stored in table files so that `eval` and `query`
/// can rebuild it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WorldSource {
    /// A built-in name (`paper-graph`) or the path the world was read from.
    pub spec: String,
    /// The file's text, for worlds read from a file; `None` for built-ins.
    pub text: Option<String>,
}

/// A world loaded by [`load`].
pub struct LoadedWorld {
    /// The world itself.
    pub world: Box<dyn Model + Send + Sync>,
    /// How to load it again.
    pub source: WorldSource,
}

/// Names of the built-in worlds.
pub const BUILTIN_WORLDS: &[&str] = &["paper-graph"];

/// The paper's Figure 1 graph, as a graph-file text.
pub const PAPER_GRAPH: &str = include_str!("../../examples/paper-graph.txt");

/// Loads a world from a built-in name or a file path.
///
/// # Errors
/// [`Error::UnknownWorld`] when `spec` is neither a built-in nor a readable
/// file; [`Error::Io`] or [`Error::Parse`] when the file cannot be read or
/// parsed.
pub fn load(spec: &str) -> Result<LoadedWorld> {
    if let Some(world) = builtin(spec) {
        return Ok(LoadedWorld {
            world,
            source: WorldSource {
                spec: spec.to_string(),
                text: None,
            },
        });
    }
    let path = Path::new(spec);
    if !path.exists() {
        return Err(Error::UnknownWorld {
            spec: spec.to_string(),
            builtins: BUILTIN_WORLDS.join(", "),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let source = WorldSource {
        spec: spec.to_string(),
        text: Some(text),
    };
    let world = from_source(&source)?;
    Ok(LoadedWorld { world, source })
}

/// Rebuilds a world from a stored [`WorldSource`] (for example from a table
/// file), without touching the file system.
///
/// # Errors
/// As [`load`].
pub fn from_source(source: &WorldSource) -> Result<Box<dyn Model + Send + Sync>> {
    match &source.text {
        None => builtin(&source.spec).ok_or_else(|| Error::UnknownWorld {
            spec: source.spec.clone(),
            builtins: BUILTIN_WORLDS.join(", "),
        }),
        Some(text) => Ok(Box::new(GraphWorld::parse(text, &source.spec)?)),
    }
}

fn builtin(spec: &str) -> Option<Box<dyn Model + Send + Sync>> {
    match spec {
        "paper-graph" => Some(Box::new(
            GraphWorld::parse(PAPER_GRAPH, "paper-graph").expect("the built-in paper graph parses"),
        )),
        _ => None,
    }
}
