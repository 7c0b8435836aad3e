//! Ground floor: a walk through a world as a list of states and actions,
//! shared by the layers that produce walks ([`crate::baseline`],
//! [`crate::exploit`]) and those that draw or report them.
//! [`crate::exploit`] re-exports it, so `asad::exploit::Path` keeps working.

use crate::ids::{ActionId, StateId};

/// A walk produced by following best actions.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// States visited, from the start to the goal inclusive.
    pub states: Vec<StateId>,
    /// Actions taken; one fewer than `states`.
    pub actions: Vec<ActionId>,
    /// Summed cost of the actions.
    pub cost: f64,
}
