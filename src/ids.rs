//! Ground floor: the ids every layer shares, with no dependency on any of
//! them. [`crate::world`] re-exports these, so `asad::world::StateId` and
//! the others keep working.

/// A world state. Worlds number their states densely from 0 where they can;
/// learners map these ids to their own table rows in discovery order.
pub type StateId = u32;

/// An action, numbered `0..World::action_count()`.
pub type ActionId = usize;

/// The most actions a world may have: best actions are stored in one byte,
/// with one value reserved for "none".
pub const MAX_ACTIONS: usize = 255;
