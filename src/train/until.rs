//! Learning until a condition holds, checked at geometric checkpoints.

use crate::distance::Distance;
use crate::error::Result;
use crate::eval::{Evaluation, evaluate_sampled};
use crate::learn::{Explorer, Learner, run};
use crate::rng::SeededRng;
use crate::table::Table;
use crate::world::Model;
use std::time::Instant;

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
            first: 1,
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

/// What [`run_until_exact`] found.
#[derive(Clone, Debug)]
pub struct UntilExact {
    /// The checkpoint at which the table was first exact, if it was.
    pub exact_at: Option<u64>,
    /// Steps taken (the checkpoint where it stopped, or `max_steps`).
    pub steps: u64,
    /// Every checkpoint's evaluation.
    pub curve: Vec<CurvePoint>,
    /// Seconds spent learning, checkpoint evaluations excluded.
    pub learn_seconds: f64,
}

/// Learns until the table equals `truth` on every reachable pair, or until
/// `max_steps`, evaluating at each checkpoint (with up to `max_walks`
/// exploit walks, see [`evaluate_sampled`]).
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
    max_walks: u64,
) -> Result<UntilExact>
where
    W: Model + ?Sized,
    D: Distance,
{
    let mut out = UntilExact {
        exact_at: None,
        steps: 0,
        curve: Vec::new(),
        learn_seconds: 0.0,
    };
    while out.steps < max_steps {
        let target = checkpoints.next(out.steps).min(max_steps);
        let began = Instant::now();
        run(world, learner, explorer, rng, target - out.steps, |_| {})?;
        out.learn_seconds += began.elapsed().as_secs_f64();
        out.steps = target;
        let eval = evaluate_sampled(world, learner.table(), truth, max_walks);
        let exact = eval.is_exact();
        out.curve.push(CurvePoint { steps: target, eval });
        if exact {
            out.exact_at = Some(target);
            break;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_step_by_one_then_grow_five_percent() {
        let c = Checkpoints::default();
        let mut at = vec![0u64];
        while *at.last().unwrap() < 100 {
            at.push(c.next(*at.last().unwrap()));
        }
        assert_eq!(&at[..6], &[0, 1, 2, 3, 4, 5]);
        assert!(at.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(c.next(1000), 1050);
    }
}
