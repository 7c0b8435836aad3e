//! What a life reports: per goal, per change, the curve, and the whole.

#[cfg(doc)]
use super::LiveConfig;
use crate::learn::Detections;

/// One goal of a life.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GoalReport {
    /// The step at which the drive began.
    pub at: u64,
    /// Where it began.
    pub from: String,
    /// The goal.
    pub goal: String,
    /// Whether the goal was reached.
    pub reached: bool,
    /// Steps driven.
    pub steps: u64,
    /// The true distance when the drive began.
    pub true_distance: f64,
    /// What the drive cost less the true distance (reached goals only).
    pub excess: Option<f64>,
    /// Why it failed: "no path known", "too long".
    pub failure: Option<String>,
    /// Changes made before the drive began.
    pub changes_before: usize,
    /// Whether the table was exact when the drive began.
    pub table_exact: bool,
}

/// One change of a life.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChangeReport {
    /// The step after which it was made.
    pub at: u64,
    /// What it did.
    pub what: String,
    /// Transitions it rewrote.
    pub transitions: usize,
    /// Steps until the table was exact again (checked every
    /// [`LiveConfig::check_every`]); `None`: not before the next change or
    /// the end.
    pub steps_to_exact: Option<u64>,
    /// Detections (outcome, cost, Lyapunov) in the transient.
    pub detections: u64,
    /// Goals driven in the transient, and how many of them failed.
    pub goals: u64,
    /// ...failed.
    pub failed_walks: u64,
    /// Entries below the truth right after the change (what the change made wrong).
    pub below_truth_after: u64,
    /// Whether it was made: a change scheduled after the life's last step
    /// never is (one at the last step is made, with no step left to learn
    /// it). Reports saved before this field say true.
    #[serde(default = "made_by_default")]
    pub made: bool,
}

fn made_by_default() -> bool {
    true
}

/// One point of the curve.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurvePoint {
    /// Steps taken.
    pub steps: u64,
    /// Fraction of reachable pairs whose learned distance is the truth.
    pub fraction_exact: f64,
    /// Pairs below the truth.
    pub below_truth: u64,
    /// Goals reached of the goals begun since the last point (`None`: none begun).
    pub goal_success: Option<f64>,
    /// Changes made so far.
    pub changes: usize,
}

/// What a life did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LiveReport {
    /// Steps taken.
    pub steps: u64,
    /// Per goal.
    pub goals: Vec<GoalReport>,
    /// Per change.
    pub changes: Vec<ChangeReport>,
    /// Everything the watcher noticed.
    pub detections: Detections,
    /// The curve.
    pub curve: Vec<CurvePoint>,
    /// Warnings (a non-deterministic pair).
    pub warnings: Vec<String>,
    /// Whether the table was exact for the final world.
    pub exact_at_end: bool,
    /// Steps spent exploring (the rest were driven).
    pub explore_steps: u64,
    /// Wall time, seconds (less the truth and the checks).
    pub seconds: f64,
    /// Wall time of the truth and the checks, seconds.
    pub checking_seconds: f64,
}

/// The curve as CSV: `steps,fraction_exact,below_truth,goal_success,changes`.
pub fn curve_csv(curve: &[CurvePoint]) -> String {
    let mut csv = String::from("steps,fraction_exact,below_truth,goal_success,changes\n");
    for p in curve {
        let success = p.goal_success.map_or(String::new(), |g| g.to_string());
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            p.steps, p.fraction_exact, p.below_truth, success, p.changes
        ));
    }
    csv
}
