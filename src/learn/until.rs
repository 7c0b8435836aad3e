//! Learning until a condition holds, checked at geometric checkpoints.

use crate::SeededRng;
use crate::distance::Distance;
use crate::error::Result;
use crate::eval::{Evaluation, evaluate};
use crate::learn::{Explorer, Learner, run};
use crate::table::Table;
use crate::world::Model;

/// Checkpoints at geometrically growing step counts: `first`, then each
/// `ratio` times the last (rounded up), so that a steps-to-exact figure is
/// resolved to within `ratio` at the cost of O(log steps) checks.
#[derive(Clone, Copy, Debug)]
pub struct Checkpoints {
    /// Step of the first check.
    pub first: u64,
    /// Growth factor between checks (> 1).
    pub ratio: f64,
}

impl Default for Checkpoints {
    fn default() -> Self {
        Checkpoints {
            first: 16,
            ratio: 1.05,
        }
    }
}

impl Checkpoints {
    /// The checkpoint after `step`.
    pub fn next(&self, step: u64) -> u64 {
        if step < self.first {
            self.first
        } else {
            ((step as f64 * self.ratio).ceil() as u64).max(step + 1)
        }
    }
}

/// One checkpoint of a run, for learning curves.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CurvePoint {
    /// Steps taken.
    pub steps: u64,
    /// The evaluation at that point.
    pub eval: Evaluation,
}

/// Learns until the table equals `truth` on every reachable pair, or until
/// `max_steps`. At each checkpoint the learner is refreshed (model rule) and,
/// if `consolidate`, consolidated before it is checked. Returns the step at
/// which it was first seen exact, and the curve of every checkpoint
/// (`walks`: include exploit-walk figures in the curve, which costs more).
///
/// # Errors
/// As [`Learner::observe`].
#[allow(clippy::too_many_arguments)]
pub fn run_until_exact<W, D>(
    world: &W,
    learner: &mut Learner<D>,
    explorer: &mut dyn Explorer<D>,
    rng: &mut SeededRng,
    truth: &Table<D>,
    max_steps: u64,
    checkpoints: Checkpoints,
    consolidate: bool,
    walks: bool,
) -> Result<(Option<u64>, Vec<CurvePoint>)>
where
    W: Model + ?Sized,
    D: Distance,
{
    let mut curve = Vec::new();
    let mut done = 0;
    while done < max_steps {
        let target = checkpoints.next(done).min(max_steps);
        run(world, learner, explorer, rng, target - done, |_| {})?;
        done = target;
        if consolidate {
            learner.consolidate();
        }
        let eval = evaluate(world, learner.table(), truth, walks);
        let exact = eval.is_exact();
        curve.push(CurvePoint { steps: done, eval });
        if exact {
            return Ok((Some(done), curve));
        }
    }
    Ok((None, curve))
}
