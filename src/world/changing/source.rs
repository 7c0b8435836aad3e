//! A changed world rebuilt from what a table file stores of it: the world's
//! own source, its change schedule (the text of the file, or
//! `random:K:SEED`) and the step the run had reached.

use super::{ChangingWorld, Schedule, ScheduleSpec};
use crate::error::{Error, Result};
use crate::world::{self, ChangesSource, WorldSource};

impl ChangingWorld {
    /// The world of `source` under its change schedule, with every change
    /// due by [`ChangesSource::at`] made; `None` if `source` has no
    /// changes. Reads no file: the schedule's text is in the source.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] for a source without changes; as
    /// [`world::from_source`] for the world itself, and as [`Schedule::parse`]
    /// and [`ChangingWorld::new`] for the schedule (naming its file and line).
    pub fn from_source(source: &WorldSource) -> Result<ChangingWorld> {
        let Some(changes) = &source.changes else {
            return Err(Error::InvalidWorld {
                file: source.spec.clone(),
                message: "it is not a changing world: it has no change schedule".into(),
            });
        };
        let base = WorldSource {
            changes: None,
            ..source.clone()
        };
        let world = world::from_source(&base)?;
        let spec = schedule_of(changes)?;
        let mut cw = ChangingWorld::new(&*world, &source.spec, &spec, changes.over, &changes.spec)?;
        cw.apply_due(changes.at);
        Ok(cw)
    }

    /// The source of this world as it is after `at` steps, for a table
    /// file: `base` (the world's own source) and `changes` (its schedule,
    /// with `at` set).
    pub fn source_at(base: &WorldSource, changes: &ChangesSource, at: u64) -> WorldSource {
        WorldSource {
            changes: Some(ChangesSource {
                at,
                ..changes.clone()
            }),
            ..base.clone()
        }
    }
}

/// The schedule a [`ChangesSource`] stores.
///
/// # Errors
/// As [`Schedule::parse`] and [`ScheduleSpec::parse_random`].
pub fn schedule_of(changes: &ChangesSource) -> Result<ScheduleSpec> {
    match &changes.text {
        Some(text) => Ok(ScheduleSpec::Given(Schedule::parse(text, &changes.spec)?)),
        None => ScheduleSpec::parse_random(&changes.spec).unwrap_or_else(|| {
            Err(Error::InvalidWorld {
                file: changes.spec.clone(),
                message: "a change schedule with no text must be random:K:SEED".into(),
            })
        }),
    }
}
