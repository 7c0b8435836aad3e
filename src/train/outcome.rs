//! What a [`Session`](super::Session) run ends in, and the phases it
//! reports on the way.

use std::path::PathBuf;

#[cfg(doc)]
use super::{Config, Session};
use crate::distance::Distance;
use crate::error::Error;
use crate::learn::Learner;
#[cfg(doc)]
use crate::learn::Rule;
use crate::table::Table;

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Stopped {
    /// The table became exact (with [`Config::until_exact`]).
    Exact,
    /// The table stopped improving (with [`Config::until_stable`]).
    Stable,
    /// All the steps were taken.
    Steps,
}

impl Stopped {
    /// As in `asad learn --json`.
    pub fn name(self) -> &'static str {
        match self {
            Stopped::Exact => "exact",
            Stopped::Stable => "stable",
            Stopped::Steps => "steps",
        }
    }
}

/// A finished run.
pub struct Finished<D: Distance> {
    /// The learned table (refreshed, for [`Rule::Model`]).
    pub table: Table<D>,
    /// The ground truth, if the run computed it (for a learning curve).
    pub truth: Option<Table<D>>,
    /// The evaluation of [`table`](Self::table) (without walks), if the run
    /// made one at its last step: a run that stopped on being exact has.
    pub evaluation: Option<crate::eval::Evaluation>,
    /// Steps in all (resumed sessions included).
    pub steps: u64,
    /// Why it stopped.
    pub stopped: Stopped,
    /// The evaluation checkpoint at which the table was first exact.
    pub exact_at: Option<u64>,
    /// Fraction of (known state, action) pairs tried.
    pub fraction_tried: f64,
    /// Steps since the table last improved.
    pub steps_since_improvement: u64,
    /// Learning time in all, resumed sessions and evaluations excluded.
    pub seconds: f64,
    /// Steps taken in this session.
    pub session_steps: u64,
    /// Learning time of this session.
    pub session_seconds: f64,
    /// The checkpoint this session resumed, and its step.
    pub resumed: Option<(PathBuf, u64)>,
    /// Where the final checkpoint was written.
    pub checkpoint: Option<PathBuf>,
    /// The run had reached its end before this session (a resumed run with
    /// nothing left to do): nothing was walked, and no checkpoint written.
    pub already_finished: bool,
    /// Outputs that could not be written where asked (the run's table is
    /// still here, in [`table`](Self::table)).
    pub unsaved: Vec<Unsaved>,
}

/// An output of a finished run that could not be written.
#[derive(Debug)]
pub struct Unsaved {
    /// What it is: `"checkpoint"` or `"curve"`.
    pub what: &'static str,
    /// Where it should have gone.
    pub path: PathBuf,
    /// Why it could not.
    pub error: Error,
    /// Where it was written instead, if anywhere
    /// ([`rescue_paths`](super::rescue_paths)).
    pub rescued: Option<PathBuf>,
}

/// What a session is doing besides walking, for a progress display
/// ([`Session::on_phase`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Phase {
    /// Computing the ground truth (for a stopping rule or the curve).
    GroundTruth,
    /// Evaluating the table against the truth at this step.
    Checking(u64),
    /// Writing the final checkpoint.
    FinalCheckpoint,
    /// Writing the learning curve.
    Curve,
}

/// A run stopped by a request ([`Session::stop_on`]).
pub struct Interrupted<D: Distance> {
    /// What asked it to stop (for the command line, the signal number).
    pub reason: usize,
    /// Steps in all when it stopped.
    pub steps: u64,
    /// The checkpoint saved, and its size in bytes (with
    /// [`Config::checkpoint_on_stop`], once the walk has begun).
    pub checkpoint: Option<(PathBuf, u64)>,
    /// The learner as it was (refreshed, for [`Rule::Model`]).
    pub learner: Learner<D>,
}

/// How a [`Session::run`] ended.
pub enum Outcome<D: Distance> {
    /// It ran to its stopping rule or step count.
    Finished(Finished<D>),
    /// A stop was requested.
    Interrupted(Interrupted<D>),
}
