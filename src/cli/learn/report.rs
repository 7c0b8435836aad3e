//! What `asad learn` reports when it is done: the evaluation, the saved
//! table, and the summary as text or JSON.

use std::fmt::Write as _;

use std::sync::atomic::AtomicUsize;

use anyhow::{Context, Result, anyhow};
use asad::eval::Evaluation;
use asad::eval::{evaluate_unless_stopped, evaluate_world, evaluate_world_bytes};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::{AnyTable, Table};
use asad::train::{Finished, Unsaved};
use asad::world::StateId;
use asad::{Distance, Model};

use super::{Interrupted, Plan, signal_name};
use crate::cli::{EvaluationJson, count_text, duration_text, evaluation_text, rate_text};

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
    /// A resumed run that had nothing left to do.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    already_finished: bool,
    consolidate: bool,
    fraction_tried: f64,
    /// `None` when no step was taken (`--steps 0`).
    start: Option<String>,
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
    /// Where the compressed first-move table was written (`--compress`).
    #[serde(skip_serializing_if = "Option::is_none")]
    compressed_to: Option<String>,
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
    /// The run had ended before this session: nothing walked.
    pub(super) already_finished: bool,
    /// Outputs the session could not write.
    pub(super) unsaved: Vec<Unsaved>,
}

/// How the end of a run shows what it does, and the stop request that cuts
/// the final evaluation short.
pub(super) struct Ending<'a> {
    pub(super) status: &'a dyn Fn(&str),
    pub(super) stop: &'a AtomicUsize,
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
            already_finished: f.already_finished,
            unsaved: Vec::new(),
        }
    }
}

/// Evaluates, reports and saves a learned table.
/// `done`: the evaluation of the table and the ground truth, if the walk
/// made them already.
pub(super) fn finish<D: Distance>(
    plan: &Plan,
    owned: Table<D>,
    mut walked: Walked,
    done: (Option<Evaluation>, Option<Table<D>>),
    ending: &Ending<'_>,
) -> Result<String>
where
    Table<D>: Into<AnyTable>,
{
    let w: &dyn Model = &*plan.loaded.world;
    let start = owned.states().first().map(|&s| w.state_label(s).into_owned());
    let mut meta = TableMeta::of_table(w, plan.loaded.source.clone(), Method::Learn, &owned);
    meta.rule = Some(plan.config.rule);
    meta.explorer = Some(plan.config.explorer);
    meta.seed = Some(plan.config.seed);
    meta.steps = Some(walked.steps);
    meta.start = start.clone();
    // The table is saved while it is evaluated: both only read it, the save
    // mostly waits for the disk, and a finished table is on disk however
    // the evaluation ends.
    let (evaluated, written) = std::thread::scope(|scope| {
        let save = plan.config.output.as_deref().map(|path| {
            (ending.status)("saving the table");
            let (meta, table) = (&meta, &owned);
            scope.spawn(move || persist::save_table(path, meta, table, None))
        });
        let evaluated = final_evaluation(w, &owned, done, plan, ending);
        if save.as_ref().is_some_and(|h| !h.is_finished()) {
            (ending.status)("saving the table");
        }
        let written = save.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        (evaluated, written)
    });
    let mut saved = None;
    if let (Some(path), Some(written)) = (&plan.config.output, written) {
        match written {
            Ok(bytes) => saved = Some(bytes),
            Err(error) => walked.unsaved.push(Unsaved {
                what: "table",
                path: path.clone(),
                error,
                rescued: asad::train::rescue(path, |p| {
                    persist::save_table(p, &meta, &owned, None).map(|_| ())
                }),
            }),
        }
    }
    let (evaluation, skipped, stopped_by) = evaluated?;
    let report = report(plan, &owned, &walked, evaluation.as_ref(), skipped, start);
    let file = TableFile {
        meta,
        table: owned.into(),
    };
    // After the table: a compression that fails loses no table.
    let mut compressed = None;
    if let Some(path) = &plan.compress {
        (ending.status)("compressing the table");
        let c = asad::compress::compress_table(
            &file.table,
            file.meta.clone(),
            w,
            asad::compress::FirstMoves::Table,
        );
        match c {
            Ok(c) => match c.save(path) {
                Ok(bytes) => compressed = Some((bytes, c.meta.runs)),
                Err(error) => walked.unsaved.push(Unsaved {
                    what: "compressed table",
                    path: path.clone(),
                    error,
                    rescued: asad::train::rescue(path, |p| c.save(p).map(|_| ())),
                }),
            },
            Err(error) => walked.unsaved.push(Unsaved {
                what: "compressed table",
                path: path.clone(),
                error,
                rescued: None,
            }),
        }
    }
    let out = if plan.json {
        crate::cli::to_json(&report)?
    } else {
        let mut s = text(&report, evaluation.as_ref(), plan, saved);
        if let (Some(path), Some((bytes, runs))) = (&plan.compress, compressed) {
            let _ = writeln!(
                s,
                "compressed first-move table saved to {} ({bytes} bytes, {runs} runs)",
                path.display()
            );
        }
        s
    };
    if walked.unsaved.is_empty() && stopped_by == 0 {
        return Ok(out);
    }
    // Something went wrong after the walk: the report first, then the error.
    print!("{out}");
    if !walked.unsaved.is_empty() {
        return Err(unsaved_error(&walked.unsaved));
    }
    Err(Interrupted {
        code: 128 + stopped_by as u8,
        message: format!(
            "interrupted by {} during the final evaluation, after the run had finished; everything is saved",
            signal_name(stopped_by)
        ),
    }
    .into())
}

/// The final evaluation: the one the run made when it stopped, or against
/// the truth the walk computed, or against the world's model goal by goal;
/// `None` with the reason when it is skipped (too large, or cut short by a
/// signal, whose number comes third).
#[allow(clippy::type_complexity)]
fn final_evaluation<D: Distance>(
    w: &dyn Model,
    table: &Table<D>,
    done: (Option<Evaluation>, Option<Table<D>>),
    plan: &Plan,
    ending: &Ending<'_>,
) -> Result<(Option<Evaluation>, Option<String>, usize)> {
    let interrupted = |sig: usize| (None, Some(format!("interrupted by {}", signal_name(sig))), sig);
    let (evaluation, truth) = done;
    if let Some(ev) = evaluation {
        return Ok((Some(ev), None, 0));
    }
    (ending.status)("evaluating the table against the exact solution");
    if let Some(truth) = truth {
        return Ok(
            match evaluate_unless_stopped(w, table, &truth, 0, Some(ending.stop)) {
                Ok(ev) => (Some(ev), None, 0),
                Err(sig) => interrupted(sig),
            },
        );
    }
    // The learned table is in memory: the evaluation gets the rest.
    let room = plan.config.limit.saturating_sub(table.memory_bytes() as u128);
    let needs = evaluate_world_bytes::<D>(w.state_count(), w.action_count());
    if needs > room {
        let e = asad::Error::TooLarge {
            states: w.state_count(),
            bytes: needs,
            limit: room,
        };
        // Too big to check: the learned table is kept and saved all the same.
        return Ok((None, Some(format!("{e}")), 0));
    }
    Ok(
        match evaluate_world(w, table, 0, Some(ending.stop)).context("evaluating the table")? {
            Some(ev) => (Some(ev), None, 0),
            None => interrupted(ending.stop.load(std::sync::atomic::Ordering::SeqCst)),
        },
    )
}

/// The output of a finished command, or, when some of its files went
/// elsewhere ([`super::save_or_note`]), the output printed first and then
/// the error saying where.
pub(in crate::cli) fn output_or_unsaved(out: String, unsaved: &[Unsaved]) -> anyhow::Result<String> {
    if unsaved.is_empty() {
        return Ok(out);
    }
    print!("{out}");
    Err(unsaved_error(unsaved))
}

/// The error of a run whose outputs were not all written, saying where
/// each went instead.
pub(in crate::cli) fn unsaved_error(unsaved: &[Unsaved]) -> anyhow::Error {
    let lines: Vec<String> = unsaved
        .iter()
        .map(|u| {
            let instead = match &u.rescued {
                Some(p) => format!("it was written to {} instead", p.display()),
                None => "and it could not be written anywhere else".to_string(),
            };
            format!("the {} could not be written: {}; {instead}", u.what, u.error)
        })
        .collect();
    anyhow!("{}", lines.join("\nerror: "))
}

/// The summary of a finished run.
fn report<D: Distance>(
    plan: &Plan,
    table: &Table<D>,
    walked: &Walked,
    evaluation: Option<&Evaluation>,
    skipped: Option<String>,
    start: Option<String>,
) -> Report {
    let w: &dyn Model = &*plan.loaded.world;
    let (session_steps, session_seconds) = (walked.session_steps, walked.session_seconds);
    Report {
        schema: "asad.learn.v1",
        world: plan.loaded.source.spec.clone(),
        threads: plan.threads,
        world_states: w.state_count(),
        actions: w.action_count(),
        rule: plan.config.rule.name(),
        explorer: plan.config.explorer.name(),
        seed: plan.config.seed,
        steps: walked.steps,
        max_steps: plan.config.steps,
        stopped: walked.stopped,
        exact_at: walked.exact_at,
        already_finished: walked.already_finished,
        consolidate: plan.config.consolidate,
        fraction_tried: walked.fraction_tried,
        start,
        distance_type: D::NAME,
        states_discovered: table.len(),
        steps_since_improvement: walked.steps_since_improvement,
        seconds: walked.seconds,
        steps_per_second: session_steps as f64 / session_seconds,
        ns_per_state_step: session_seconds * 1e9 / (session_steps as f64 * table.len() as f64),
        table_bytes: table.memory_bytes(),
        evaluation: evaluation.map(|e| EvaluationJson::new(e, false)),
        evaluation_skipped: skipped,
        saved_to: plan.config.output.as_ref().map(|p| p.display().to_string()),
        resumed_from: walked.resumed_from.clone(),
        resumed_at: walked.resumed_at,
        checkpoint: walked.checkpoint.clone(),
        compressed_to: plan.compress.as_ref().map(|p| p.display().to_string()),
    }
}

fn text(r: &Report, ev: Option<&Evaluation>, plan: &Plan, saved: Option<u64>) -> String {
    let mut s = walk_text(r, ev, plan);
    outcome_text(&mut s, r, ev, plan, saved);
    s
}

/// When a walk from `start` can leave, for good, the states strongly
/// connected to it (a transition leads out of its component), their number:
/// pairs it left unlearned stay so however long it walks.
fn one_way_out(plan: &Plan, start: &str) -> Option<usize> {
    let w: &dyn Model = &*plan.loaded.world;
    let start = asad::world::resolve_label(w, &plan.loaded.source.spec, start).ok()?;
    let c = asad::world::analysis::strongly_connected_components(w);
    let home = c.component[start as usize];
    let members = (0..w.state_count() as StateId).filter(|&s| c.component[s as usize] == home);
    let leaves = members
        .flat_map(|s| (0..w.action_count()).map(move |a| (s, a)))
        .any(|(s, a)| c.component[w.step(s, a).to as usize] != home);
    leaves.then(|| c.sizes[home as usize])
}

/// What was learned and how: the world, the walk and the table.
fn walk_text(r: &Report, ev: Option<&Evaluation>, plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "learned {} ({}, {}) with rule {}, explorer {}, seed {}, start {}",
        r.world,
        count_text(r.world_states as u64, "state", "states"),
        count_text(r.actions as u64, "action", "actions"),
        r.rule,
        r.explorer,
        r.seed,
        r.start.as_deref().unwrap_or("none (no step taken)")
    );
    let stop = match r.stopped {
        "exact" => " (stopped: exact)".to_string(),
        "stable" => " (stopped: stable)".to_string(),
        _ => String::new(),
    };
    let _ = writeln!(s, "  steps           {}{stop}", r.steps);
    if plan.config.until_exact || plan.config.curve.is_some() {
        match r.exact_at {
            Some(at) => {
                let _ = writeln!(s, "  exact at        step {at} (checked at checkpoints 5% apart)");
            }
            None if plan.config.until_exact && r.stopped == "steps" => {
                let _ = write!(
                    s,
                    "  exact at        not exact: stopped at the --steps limit of {}",
                    r.steps
                );
                if let Some(ev) = ev {
                    let _ = write!(s, " with {:.1}% of pairs exact", 100.0 * ev.fraction_exact());
                }
                match r.start.as_deref().and_then(|start| one_way_out(plan, start)) {
                    Some(around) => {
                        let _ = writeln!(
                            s,
                            "; more steps may not help: the walk can leave the {} strongly connected to its start and never come back (asad world lists the components)",
                            count_text(around as u64, "state", "states")
                        );
                    }
                    None => {
                        let _ = writeln!(s, "; raise --steps to learn longer");
                    }
                }
            }
            None => {
                let _ = writeln!(
                    s,
                    "  exact at        not within {}",
                    count_text(r.steps, "step", "steps")
                );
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
    if r.already_finished {
        let _ = writeln!(
            s,
            "  time            {} (no steps in this session)",
            duration_text(r.seconds)
        );
    } else {
        let _ = writeln!(
            s,
            "  time            {} ({} steps/s)",
            duration_text(r.seconds),
            rate_text(r.steps_per_second)
        );
    }
    let _ = writeln!(
        s,
        "  last improved   {} before the end",
        count_text(r.steps_since_improvement, "step", "steps")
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
    if let (true, Some(from)) = (r.already_finished, &r.resumed_from) {
        let _ = writeln!(
            s,
            "the run is finished (step {} of {}, stopped: {}); its checkpoint is left as it is. Extend it with: asad learn --resume {from} --steps N, N above {}",
            r.steps, r.max_steps, r.stopped, r.steps
        );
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
