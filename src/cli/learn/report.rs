//! What `asad learn` reports when it is done: the evaluation, the saved
//! table, and the summary as text or JSON.

use std::fmt::Write as _;

use anyhow::{Context, Result};
use asad::baseline::all_pairs_bfs;
use asad::eval::{Evaluation, evaluate};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::{AnyTable, Table};
use asad::train::Finished;
use asad::{Distance, Model};

use super::Plan;
use crate::cli::{EvaluationJson, duration_text, evaluation_text, rate_text, to_json};

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    world: String,
    /// Agents sharing the table; rates are of all of them together.
    threads: usize,
    world_states: usize,
    actions: usize,
    rule: &'static str,
    explorer: &'static str,
    seed: u64,
    steps: u64,
    max_steps: u64,
    stopped: &'static str,
    exact_at: Option<u64>,
    consolidate: bool,
    fraction_tried: f64,
    start: String,
    distance_type: &'static str,
    states_discovered: usize,
    steps_since_improvement: u64,
    seconds: f64,
    steps_per_second: f64,
    ns_per_state_step: f64,
    table_bytes: usize,
    evaluation: Option<EvaluationJson>,
    evaluation_skipped: Option<String>,
    saved_to: Option<String>,
    /// The checkpoint this run was resumed from, and its step.
    resumed_from: Option<String>,
    resumed_at: Option<u64>,
    /// Where the final checkpoint was written.
    checkpoint: Option<String>,
}

/// What a finished walk reports besides its table.
pub(super) struct Walked {
    pub(super) steps: u64,
    pub(super) stopped: &'static str,
    pub(super) exact_at: Option<u64>,
    pub(super) fraction_tried: f64,
    pub(super) steps_since_improvement: u64,
    /// Learning time in all, resumed sessions included.
    pub(super) seconds: f64,
    pub(super) session_steps: u64,
    pub(super) session_seconds: f64,
    pub(super) resumed_from: Option<String>,
    pub(super) resumed_at: Option<u64>,
    pub(super) checkpoint: Option<String>,
}

impl<D: Distance> From<&Finished<D>> for Walked {
    fn from(f: &Finished<D>) -> Self {
        Walked {
            steps: f.steps,
            stopped: f.stopped.name(),
            exact_at: f.exact_at,
            fraction_tried: f.fraction_tried,
            steps_since_improvement: f.steps_since_improvement,
            seconds: f.seconds,
            session_steps: f.session_steps,
            session_seconds: f.session_seconds,
            resumed_from: f.resumed.as_ref().map(|(p, _)| p.display().to_string()),
            resumed_at: f.resumed.as_ref().map(|(_, at)| *at),
            checkpoint: f.checkpoint.as_ref().map(|p| p.display().to_string()),
        }
    }
}

/// Evaluates, reports and saves a learned table.
/// `truth`: the ground truth, if the walk computed it already.
pub(super) fn finish<D: Distance>(
    plan: &Plan,
    owned: Table<D>,
    walked: Walked,
    truth: Option<Table<D>>,
) -> Result<String>
where
    Table<D>: Into<AnyTable>,
{
    let w: &dyn Model = &*plan.loaded.world;
    let done = walked.steps;
    let (resumed_from, resumed_at) = (walked.resumed_from.clone(), walked.resumed_at);
    let table = &owned;
    let (evaluation, skipped) = match &truth {
        Some(truth) => (Some(evaluate(w, table, truth, false)), None),
        None => match all_pairs_bfs::<D, _>(w, plan.config.limit) {
            Ok(truth) => (Some(evaluate(w, table, &truth, false)), None),
            Err(e @ asad::Error::TooLarge { .. }) => (None, Some(format!("{e}"))),
            Err(e) => return Err(e).context("computing the ground truth"),
        },
    };
    let start = w.state_label(table.states()[0]).into_owned();
    let source = plan.loaded.source.clone();
    let (session_steps, session_seconds) = (walked.session_steps, walked.session_seconds);
    let report = Report {
        schema: "asad.learn.v1",
        world: source.spec.clone(),
        threads: plan.threads,
        world_states: w.state_count(),
        actions: w.action_count(),
        rule: plan.config.rule.name(),
        explorer: plan.config.explorer.name(),
        seed: plan.config.seed,
        steps: done,
        max_steps: plan.config.steps,
        stopped: walked.stopped,
        exact_at: walked.exact_at,
        consolidate: plan.config.consolidate,
        fraction_tried: walked.fraction_tried,
        start: start.clone(),
        distance_type: D::NAME,
        states_discovered: table.len(),
        steps_since_improvement: walked.steps_since_improvement,
        seconds: walked.seconds,
        steps_per_second: session_steps as f64 / session_seconds,
        ns_per_state_step: session_seconds * 1e9 / (session_steps as f64 * table.len() as f64),
        table_bytes: table.memory_bytes(),
        evaluation: evaluation.as_ref().map(|e| EvaluationJson::new(e, false)),
        evaluation_skipped: skipped.clone(),
        saved_to: plan.config.output.as_ref().map(|p| p.display().to_string()),
        resumed_from,
        resumed_at,
        checkpoint: walked.checkpoint,
    };

    let mut saved = None;
    if let Some(path) = &plan.config.output {
        let any: AnyTable = owned.into();
        let mut meta = TableMeta::new(w, source, Method::Learn, &any);
        meta.rule = Some(plan.config.rule);
        meta.explorer = Some(plan.config.explorer);
        meta.seed = Some(plan.config.seed);
        meta.steps = Some(done);
        meta.start = Some(start);
        let file = TableFile { meta, table: any };
        persist::save(path, &file)?;
        saved = Some(std::fs::metadata(path).map(|m| m.len()).unwrap_or(0));
    }

    if plan.json {
        return to_json(&report);
    }
    Ok(text(&report, evaluation.as_ref(), plan, saved))
}

fn text(r: &Report, ev: Option<&Evaluation>, plan: &Plan, saved: Option<u64>) -> String {
    let mut s = walk_text(r, plan);
    outcome_text(&mut s, r, ev, plan, saved);
    s
}

/// What was learned and how: the world, the walk and the table.
fn walk_text(r: &Report, plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "learned {} ({} states, {} actions) with rule {}, explorer {}, seed {}, start {}",
        r.world, r.world_states, r.actions, r.rule, r.explorer, r.seed, r.start
    );
    let stop = match r.stopped {
        "exact" => " (stopped: exact)".to_string(),
        "stable" => " (stopped: stable)".to_string(),
        _ => String::new(),
    };
    let _ = writeln!(s, "  steps           {}{stop}", r.steps);
    if r.threads > 1 {
        let _ = writeln!(
            s,
            "  threads         {} threads sharing one table (steps and rates: all agents together)",
            r.threads
        );
    }
    if plan.config.until_exact || plan.config.curve.is_some() {
        match r.exact_at {
            Some(at) => {
                let _ = writeln!(s, "  exact at        step {at} (checked at checkpoints 5% apart)");
            }
            None => {
                let _ = writeln!(s, "  exact at        not within {} steps", r.steps);
            }
        }
    }
    let _ = writeln!(
        s,
        "  actions tried   {:.1}% of (known state, action) pairs",
        100.0 * r.fraction_tried
    );
    let _ = writeln!(
        s,
        "  states found    {} of {}",
        r.states_discovered, r.world_states
    );
    let _ = writeln!(
        s,
        "  time            {} ({} steps/s)",
        duration_text(r.seconds),
        rate_text(r.steps_per_second)
    );
    let _ = writeln!(
        s,
        "  last improved   {} steps before the end",
        r.steps_since_improvement
    );
    let _ = writeln!(
        s,
        "  table           {} distances, {} bytes in memory",
        r.distance_type, r.table_bytes
    );
    s
}

/// How good it is, and where everything went.
fn outcome_text(s: &mut String, r: &Report, ev: Option<&Evaluation>, plan: &Plan, saved: Option<u64>) {
    match (ev, &r.evaluation_skipped) {
        (Some(ev), _) => {
            let search = crate::cli::search_name(&*plan.loaded.world);
            let _ = writeln!(s, "against the exact solution ({search} over the world's model):");
            evaluation_text(s, ev, false);
        }
        (None, Some(why)) => {
            let _ = writeln!(s, "not evaluated: {why}");
        }
        (None, None) => {}
    }
    if let (Some(from), Some(at)) = (&r.resumed_from, r.resumed_at) {
        let _ = writeln!(s, "resumed from {from} at step {at}");
    }
    if let Some(c) = &r.checkpoint {
        let _ = writeln!(
            s,
            "checkpoint saved to {c} (continue with: asad learn --resume {c} --steps N)"
        );
    }
    match (&plan.config.output, saved) {
        (Some(p), Some(bytes)) => {
            let _ = writeln!(s, "table saved to {} ({bytes} bytes)", p.display());
        }
        _ => {
            let _ = writeln!(
                s,
                "table not saved: pass -o FILE to save it, e.g. asad learn {} -o table.tbl",
                r.world
            );
        }
    }
}
