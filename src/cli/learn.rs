//! `asad learn`: explore a world model-free and learn its table.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use asad::baseline::all_pairs_bfs;
use asad::eval::{Evaluation, evaluate, evaluate_sampled};
use asad::learn::checkpoint::{self, AnyCheckpoint, Checkpoint, Run};
use asad::learn::until::Checkpoints;
use asad::learn::{self, Explorer, ExplorerKind, Learner, Rule, parallel};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::{AnyTable, Table};
use asad::world::{self, StateId, analysis::distance_kind_for};
use asad::{Distance, DistanceKind, Model, SeededRng, with_table};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;

use super::{
    EvaluationJson, duration_text, evaluation_text, memory_hint, rate_text, state_by_label, to_json,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in world name (e.g. paper-graph) or the path of a graph file.
    #[arg(required_unless_present = "resume")]
    world: Option<String>,
    /// How the table is updated on each step: paper (the paper's rule
    /// exactly), bellman (plus the one-step backward Bellman backup), forward
    /// (plus the forward relaxation), both, or model (model-based oracle:
    /// stores every observed transition). [default: forward]
    #[arg(long, value_parser = parse_rule)]
    rule: Option<Rule>,
    /// How the next action is chosen: different (the paper's: not the last
    /// action taken here), random, least-tried, anneal, or frontier (head for
    /// the nearest state with untried actions). [default: frontier]
    #[arg(long, value_parser = parse_explorer)]
    explore: Option<ExplorerKind>,
    /// Number of exploration steps (the most, with --until-exact or
    /// --until-stable). With --resume: the new total, counted from the
    /// start of the original run. [default: 100000]
    #[arg(long)]
    steps: Option<u64>,
    /// Stop as soon as the table equals the ground truth, checked at
    /// checkpoints 5% apart; report the step.
    #[arg(long)]
    until_exact: bool,
    /// Stop once the table has not improved for K steps (no ground truth
    /// needed; checked every 4096 steps).
    #[arg(long, value_name = "K")]
    until_stable: Option<u64>,
    /// Do not consolidate. By default the model-free rules (all but paper and
    /// model) consolidate the table (its own Floyd–Warshall closure) once
    /// every known (state, action) pair has been tried.
    #[arg(long)]
    no_consolidate: bool,
    /// Write a learning curve (CSV: steps, fraction exact, fraction of
    /// exploit walks optimal, mean excess) at checkpoints 5% apart.
    #[arg(long, value_name = "FILE.csv")]
    curve: Option<PathBuf>,
    /// Seed of every random choice (start state, actions). [default: 0]
    #[arg(long)]
    seed: Option<u64>,
    /// State label to start the walk in (default: drawn from the seed).
    #[arg(long, value_name = "STATE")]
    start: Option<String>,
    /// Save the learned table to FILE (atomically: the old file survives a crash).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Print the summary as one JSON object (schema asad.learn.v1).
    #[arg(long)]
    json: bool,
    /// Write checkpoints to FILE while learning (atomically: a crash leaves
    /// the previous one intact), every --checkpoint-secs seconds and, with
    /// --checkpoint-every, every K steps, and once more at the end. A
    /// checkpoint is a table file that `query` and `eval` read, and that
    /// `learn --resume FILE` continues from. Without this option, an
    /// interrupted run still saves one, to OUTPUT.ckpt (with -o) or
    /// asad-learn.ckpt.
    #[arg(long, value_name = "FILE")]
    checkpoint: Option<PathBuf>,
    /// Also checkpoint every K steps (rounded up to a multiple of 4096).
    #[arg(long, value_name = "K")]
    checkpoint_every: Option<u64>,
    /// Checkpoint every this many seconds (checked every 4096 steps). [default: 60]
    #[arg(long, value_name = "SECONDS")]
    checkpoint_secs: Option<f64>,
    /// Continue the run saved in checkpoint FILE exactly where it stopped:
    /// same world, rule, explorer, seed and stopping rules, all read from the
    /// file. The result is bit for bit the table of a run that was never
    /// stopped. Further checkpoints go to FILE unless --checkpoint says
    /// otherwise.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with_all = ["world", "rule", "explore", "until_exact", "until_stable", "no_consolidate", "curve", "seed", "start", "threads"]
    )]
    resume: Option<PathBuf>,
    /// Run T agents at once, one thread each, sharing one table. --steps is
    /// then the total over all agents, split evenly; agent i's random
    /// choices derive from --seed and i. With T > 1 the result depends on
    /// how the threads interleave; --rule model, real-valued costs,
    /// checkpoints, --until-exact, --until-stable and --curve are not
    /// supported. [default: 1]
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
}

/// Exploration steps when --steps is not given.
const DEFAULT_STEPS: u64 = 100_000;
/// Seconds between checkpoints when --checkpoint-secs is not given.
const DEFAULT_CHECKPOINT_SECS: f64 = 60.0;

/// A run stopped by SIGINT or SIGTERM after saving a checkpoint: `main`
/// prints the message and exits with `code` (128 + the signal number).
#[derive(Debug)]
pub struct Interrupted {
    /// Exit status: 130 for SIGINT, 143 for SIGTERM.
    pub code: u8,
    /// What happened and how to resume.
    pub message: String,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}

fn parse_rule(name: &str) -> Result<Rule, String> {
    Rule::from_name(name).ok_or_else(|| {
        let names: Vec<_> = Rule::ALL.iter().map(|r| r.name()).collect();
        format!("unknown rule '{name}' (expected one of: {})", names.join(", "))
    })
}

fn parse_explorer(name: &str) -> Result<ExplorerKind, String> {
    ExplorerKind::from_name(name).ok_or_else(|| {
        let names: Vec<_> = ExplorerKind::ALL.iter().map(|e| e.name()).collect();
        format!(
            "unknown explorer '{name}' (expected one of: {})",
            names.join(", ")
        )
    })
}

/// The arguments, checked and turned into library types.
struct Plan {
    loaded: world::LoadedWorld,
    rule: Rule,
    explorer: ExplorerKind,
    steps: u64,
    until_exact: bool,
    until_stable: Option<u64>,
    consolidate: bool,
    curve: Option<PathBuf>,
    seed: u64,
    start: Option<StateId>,
    output: Option<PathBuf>,
    kind: DistanceKind,
    limit: u128,
    json: bool,
    /// Where periodic checkpoints go (`None`: only on interrupt).
    checkpoint: Option<PathBuf>,
    checkpoint_every: Option<u64>,
    checkpoint_secs: f64,
    /// The checkpoint this run continues, and its file.
    resume: Option<(AnyCheckpoint, PathBuf)>,
    /// Agents sharing one table (1: a single [`Learner`]).
    threads: usize,
}

/// What the CLI keeps in a checkpoint's plan, besides what the table
/// header and learner state hold already (world, rule, explorer, seed,
/// consolidation, steps done).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredPlan {
    schema: String,
    steps_total: u64,
    until_exact: bool,
    until_stable: Option<u64>,
    curve: Option<PathBuf>,
    /// The learning curve so far, as CSV lines.
    curve_rows: Vec<String>,
    exact_at: Option<u64>,
    output: Option<PathBuf>,
    checkpoint_every: Option<u64>,
    checkpoint_secs: f64,
    /// Learning time so far (not part of the result: timing only).
    seconds: f64,
}

const PLAN_SCHEMA: &str = "asad.learn-plan.v1";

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

pub fn run(args: Args, limit: u128) -> Result<String> {
    let plan = match &args.resume {
        Some(path) => resume_plan(path.clone(), args, limit)?,
        None => validate(args, limit)?,
    };
    if plan.threads > 1 {
        return learn_shared(plan);
    }
    match plan.kind {
        DistanceKind::U16 => learn_as::<u16>(plan),
        DistanceKind::U32 => learn_as::<u32>(plan),
        DistanceKind::F64 => learn_as::<f64>(plan),
    }
}

fn check_checkpoint_args(args: &Args) -> Result<()> {
    if let Some(secs) = args.checkpoint_secs
        && !(secs.is_finite() && secs >= 0.0)
    {
        bail!("--checkpoint-secs {secs}: expected a number of seconds, 0 or more");
    }
    if args.checkpoint_every == Some(0) {
        bail!("--checkpoint-every 0: expected a number of steps, 1 or more");
    }
    if let Some(c) = &args.checkpoint {
        check_output(c).context("--checkpoint")?;
    }
    Ok(())
}

fn validate(args: Args, limit: u128) -> Result<Plan> {
    check_checkpoint_args(&args)?;
    let spec = args
        .world
        .as_deref()
        .context("a world is needed (or --resume FILE)")?;
    let loaded = world::load(spec)?;
    let w = &*loaded.world;
    let start = match &args.start {
        Some(label) => Some(state_by_label(w, &loaded.source.spec, label)?),
        None => None,
    };
    if let Some(out) = &args.output {
        check_output(out)?;
    }
    let kind = distance_kind_for(w);
    let rule = args.rule.unwrap_or(Rule::Forward);
    check_memory(w, kind, rule, limit)?;
    let threads = args.threads.unwrap_or(1);
    check_threads(&args, threads, rule)?;
    Ok(Plan {
        threads,
        rule,
        explorer: args.explore.unwrap_or(ExplorerKind::Frontier),
        steps: args.steps.unwrap_or(DEFAULT_STEPS),
        until_exact: args.until_exact,
        until_stable: args.until_stable,
        consolidate: !args.no_consolidate && !matches!(rule, Rule::Paper | Rule::Model),
        curve: args.curve,
        seed: args.seed.unwrap_or(0),
        start,
        output: args.output,
        kind,
        limit,
        json: args.json,
        checkpoint: args.checkpoint,
        checkpoint_every: args.checkpoint_every,
        checkpoint_secs: args.checkpoint_secs.unwrap_or(DEFAULT_CHECKPOINT_SECS),
        resume: None,
        loaded,
    })
}

/// Refuses what a shared-table run does not support, naming the flag.
fn check_threads(args: &Args, threads: usize, rule: Rule) -> Result<()> {
    if threads == 0 {
        bail!("--threads 0: expected a number of agents, 1 or more");
    }
    if threads == 1 {
        return Ok(());
    }
    let unsupported = [
        (args.checkpoint.is_some(), "--checkpoint"),
        (args.checkpoint_every.is_some(), "--checkpoint-every"),
        (args.checkpoint_secs.is_some(), "--checkpoint-secs"),
        (args.until_exact, "--until-exact"),
        (args.until_stable.is_some(), "--until-stable"),
        (args.curve.is_some(), "--curve"),
    ];
    if let Some((_, flag)) = unsupported.iter().find(|(set, _)| *set) {
        bail!(
            "{flag} is not supported with --threads {threads}: the agents run without pausing until their steps are done (drop {flag}, or use --threads 1)"
        );
    }
    if rule == Rule::Model {
        bail!(
            "--threads {threads}: rule model cannot share a table (it keeps every observed transition per learner); use --threads 1"
        );
    }
    Ok(())
}

/// Refuses now, rather than after a long walk, a table that would outgrow
/// memory, counting the extra source-major copy the backward rules keep.
fn check_memory(w: &dyn Model, kind: DistanceKind, rule: Rule, limit: u128) -> Result<()> {
    let states = w.state_count();
    let bytes = match kind {
        DistanceKind::U16 => learn::learner_bytes::<u16>(rule, states),
        DistanceKind::U32 => learn::learner_bytes::<u32>(rule, states),
        DistanceKind::F64 => learn::learner_bytes::<f64>(rule, states),
    };
    if bytes > limit {
        return Err(memory_hint(asad::Error::TooLarge { states, bytes, limit }));
    }
    Ok(())
}

/// The plan of a run resumed from a checkpoint: everything from the file,
/// except what the command line may change (total steps, output, JSON,
/// checkpoint file and cadence).
fn resume_plan(path: PathBuf, args: Args, limit: u128) -> Result<Plan> {
    check_checkpoint_args(&args)?;
    let (ckpt, world) = checkpoint::load(&path, limit).map_err(memory_hint)?;
    let meta = ckpt.meta().clone();
    let bad = |what: &str| anyhow::anyhow!("{}: cannot resume: {what}", path.display());
    let (plan, consolidate) = match &ckpt {
        AnyCheckpoint::U16(c) => (&c.plan, c.learner.consolidates()),
        AnyCheckpoint::U32(c) => (&c.plan, c.learner.consolidates()),
        AnyCheckpoint::F64(c) => (&c.plan, c.learner.consolidates()),
        _ => return Err(bad("its distance type is not supported")),
    };
    let stored: StoredPlan = serde_json::from_value(plan.clone())
        .map_err(|e| bad(&format!("it holds no learn plan that this asad reads ({e})")))?;
    if stored.schema != PLAN_SCHEMA {
        return Err(bad(&format!(
            "plan schema '{}', expected '{PLAN_SCHEMA}'",
            stored.schema
        )));
    }
    let done = meta.steps.unwrap_or(0);
    let steps = args.steps.unwrap_or(stored.steps_total);
    if steps < done {
        bail!(
            "{}: the checkpoint is at step {done} already; --steps (the total, counted from the start of the run) must be at least {done}",
            path.display()
        );
    }
    let output = args.output.or(stored.output);
    if let Some(out) = &output {
        check_output(out)?;
    }
    let kind = meta.distance;
    let (Some(rule), Some(explorer), Some(seed)) = (meta.rule, meta.explorer, meta.seed) else {
        return Err(bad("its header has no rule, explorer or seed"));
    };
    check_memory(&*world, kind, rule, limit)?;
    Ok(Plan {
        loaded: world::LoadedWorld {
            world,
            source: meta.world.clone(),
        },
        rule,
        explorer,
        steps,
        until_exact: stored.until_exact,
        until_stable: stored.until_stable,
        consolidate,
        curve: stored.curve,
        seed,
        start: None,
        output,
        kind,
        limit,
        json: args.json,
        checkpoint: Some(args.checkpoint.unwrap_or_else(|| path.clone())),
        checkpoint_every: args.checkpoint_every.or(stored.checkpoint_every),
        checkpoint_secs: args.checkpoint_secs.unwrap_or(stored.checkpoint_secs),
        resume: Some((ckpt, path)),
        threads: 1,
    })
}

/// Fails early, before any learning, when the table could not be saved.
pub(super) fn check_output(out: &Path) -> Result<()> {
    if out.is_dir() {
        bail!(
            "{}: is a directory; -o takes the path of the table file to write",
            out.display()
        );
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        bail!(
            "{}: cannot save the table there: directory {} does not exist",
            out.display(),
            parent.display()
        );
    }
    Ok(())
}

/// The signal that asked the run to stop (0: none yet). SIGINT and SIGTERM
/// set it; a second one ends the process at once with 128 + its number
/// (every checkpoint is written atomically, so the last one survives).
fn stop_on_signals() -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let which = Arc::new(AtomicUsize::new(0));
    let armed = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // Registration order matters: the shutdown check must see the flag
        // as the previous signal left it.
        let ok = signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&armed)))
            .and_then(|_| signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize));
        if let Err(e) = ok {
            eprintln!(
                "warning: cannot catch signal {sig} ({e}): an interrupt will lose the work since the last checkpoint"
            );
        }
    }
    which
}

fn signal_name(sig: usize) -> &'static str {
    match sig as i32 {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// The end of the evaluation segment that contains step `done`: the first
/// geometric checkpoint after it. Computed from the start, so that a resumed
/// run evaluates (and refreshes a model learner) at exactly the steps the
/// uninterrupted run does.
fn segment_end(checkpoints: &Checkpoints, done: u64) -> u64 {
    let mut end = 0;
    while end <= done {
        end = checkpoints.next(end);
    }
    end
}

/// One line of the learning curve CSV.
fn curve_row(steps: u64, ev: &Evaluation) -> String {
    format!(
        "{},{},{},{},{},{}",
        steps,
        ev.fraction_exact(),
        ev.fraction_walks_optimal(),
        ev.mean_excess,
        ev.reached,
        ev.pairs
    )
}

/// Writes a checkpoint; `seconds` is the learning time so far.
#[allow(clippy::too_many_arguments)]
fn save_checkpoint<D: Distance>(
    path: &Path,
    plan: &Plan,
    learner: &Learner<D>,
    explorer: &dyn Explorer<D>,
    rng: &SeededRng,
    curve_rows: &[String],
    exact_at: Option<u64>,
    seconds: f64,
) -> Result<u64>
where
    Table<D>: Into<AnyTable>,
{
    let stored = StoredPlan {
        schema: PLAN_SCHEMA.to_string(),
        steps_total: plan.steps,
        until_exact: plan.until_exact,
        until_stable: plan.until_stable,
        curve: plan.curve.clone(),
        curve_rows: curve_rows.to_vec(),
        exact_at,
        output: plan.output.clone(),
        checkpoint_every: plan.checkpoint_every,
        checkpoint_secs: plan.checkpoint_secs,
        seconds,
    };
    let run = Run {
        learner,
        explorer_kind: plan.explorer,
        explorer,
        rng,
    };
    let w: &dyn Model = &*plan.loaded.world;
    checkpoint::save(
        path,
        w,
        plan.loaded.source.clone(),
        run,
        plan.seed,
        &serde_json::to_value(&stored)?,
    )
    .with_context(|| format!("writing the checkpoint {}", path.display()))
}

/// Where an interrupted run saves its final checkpoint when no
/// --checkpoint was given.
fn default_checkpoint(plan: &Plan) -> PathBuf {
    match &plan.output {
        Some(out) => {
            let mut s = out.clone().into_os_string();
            s.push(".ckpt");
            PathBuf::from(s)
        }
        None => PathBuf::from("asad-learn.ckpt"),
    }
}

fn learn_as<D: Distance>(mut plan: Plan) -> Result<String>
where
    Table<D>: Into<AnyTable>,
{
    let resume = plan.resume.take();
    let resumed_from = resume.as_ref().map(|(_, p)| p.display().to_string());
    let (mut learner, mut explorer, mut rng, stored) = match resume {
        Some((any, path)) => {
            let c: Checkpoint<D> = match any {
                AnyCheckpoint::U16(c) => checkpoint_as(c),
                AnyCheckpoint::U32(c) => checkpoint_as(c),
                AnyCheckpoint::F64(c) => checkpoint_as(c),
                _ => None,
            }
            .with_context(|| format!("{}: distance type changed while loading", path.display()))?;
            let stored: StoredPlan = serde_json::from_value(c.plan)?;
            let mut learner = c.learner;
            // Room for every state now, as a fresh run reserves it: only the
            // speed depends on it, never a result.
            learner.reserve(plan.loaded.world.state_count());
            (learner, c.explorer, c.rng, Some(stored))
        }
        None => {
            let learner = Learner::<D>::new(plan.rule, plan.loaded.world.action_count())
                .with_consolidation(plan.consolidate);
            let explorer: Box<dyn Explorer<D>> = plan.explorer.build::<D>();
            (learner, explorer, SeededRng::seed_from_u64(plan.seed), None)
        }
    };
    let w: &dyn Model = &*plan.loaded.world;
    if let Some(s) = plan.start {
        learner.reserve(w.state_count());
        learner.begin_episode(s);
    }
    let resumed_at = resumed_from.as_ref().map(|_| learner.steps());

    // Ground truth, when a stopping rule or a curve needs it during the walk.
    let truth = if plan.until_exact || plan.curve.is_some() {
        Some(all_pairs_bfs::<D, _>(w, plan.limit).map_err(memory_hint)?)
    } else {
        None
    };
    let stop = stop_on_signals();
    let checkpoints = Checkpoints::default();
    let interactive = std::io::stderr().is_terminal();
    let began = Instant::now();
    let earlier_seconds = stored.as_ref().map_or(0.0, |s| s.seconds);
    let mut checking = Duration::ZERO;
    let mut bar: Option<ProgressBar> = None;
    let mut done = learner.steps();
    let mut exact_at = stored.as_ref().and_then(|s| s.exact_at);
    let mut curve_rows = stored.map(|s| s.curve_rows).unwrap_or_default();
    let mut stable = false;
    let mut last_checkpoint = (Instant::now(), done);
    let every = plan.checkpoint_every;
    let secs = Duration::from_secs_f64(plan.checkpoint_secs);
    // A run that already reached its stopping rule before it was saved ends
    // at once; so does one resumed with no steps left.
    let finished_before = plan.until_exact && exact_at.is_some()
        || plan
            .until_stable
            .is_some_and(|k| learner.steps_since_improvement() >= k && done > 0);
    while done < plan.steps && !finished_before {
        let target = match truth {
            Some(_) => segment_end(&checkpoints, done).min(plan.steps),
            None => plan.steps,
        };
        let offset = done;
        let mut failed = None;
        let learning_so_far =
            |checking: Duration| earlier_seconds + (began.elapsed() - checking).as_secs_f64();
        let taken = checkpoint::run_ticked(w, &mut learner, &mut *explorer, &mut rng, target - done, |t| {
            // Short runs get no bar: it would only flicker.
            if bar.is_none() && interactive && began.elapsed() > Duration::from_millis(500) {
                bar = Some(progress_bar(plan.steps));
            }
            if let Some(b) = &bar {
                b.set_position(offset + t.steps);
                b.set_message(format!(
                    "{} states, {:.1}% of actions tried, {} steps since the table last improved",
                    t.learner.table().len(),
                    100.0 * t.learner.fraction_tried(),
                    t.learner.steps_since_improvement()
                ));
            }
            if stop.load(Ordering::SeqCst) != 0 {
                return false;
            }
            if let Some(path) = &plan.checkpoint {
                let steps = t.learner.steps();
                let due = every.is_some_and(|k| steps - last_checkpoint.1 >= k)
                    || last_checkpoint.0.elapsed() >= secs;
                if due {
                    let seconds = learning_so_far(checking);
                    let t0 = Instant::now();
                    if let Err(e) = save_checkpoint(
                        path,
                        &plan,
                        t.learner,
                        t.explorer,
                        t.rng,
                        &curve_rows,
                        exact_at,
                        seconds,
                    ) {
                        failed = Some(e);
                        return false;
                    }
                    // Writing is not learning.
                    checking += t0.elapsed();
                    last_checkpoint = (Instant::now(), steps);
                }
            }
            plan.until_stable
                .is_none_or(|k| t.learner.steps_since_improvement() < k)
        })?;
        done += taken;
        if let Some(e) = failed {
            return Err(e);
        }
        let sig = stop.load(Ordering::SeqCst);
        if sig != 0 && done < target {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            let seconds = learning_so_far(checking);
            let path = plan
                .checkpoint
                .clone()
                .unwrap_or_else(|| default_checkpoint(&plan));
            let bytes = save_checkpoint(
                &path,
                &plan,
                &learner,
                &*explorer,
                &rng,
                &curve_rows,
                exact_at,
                seconds,
            )
            .context("the run was interrupted, and its checkpoint could not be saved")?;
            return Err(Interrupted {
                code: 128 + sig as u8,
                message: format!(
                    "interrupted by {} at step {done} of {}: checkpoint saved to {} ({bytes} bytes)\nresume with: asad learn --resume {}",
                    signal_name(sig),
                    plan.steps,
                    path.display(),
                    path.display()
                ),
            }
            .into());
        }
        if plan
            .until_stable
            .is_some_and(|k| learner.steps_since_improvement() >= k)
        {
            stable = true;
        }
        if (done == target || stable)
            && let Some(truth) = &truth
        {
            let t0 = Instant::now();
            learner.refresh();
            let max_walks = if plan.curve.is_some() { 2_000 } else { 0 };
            let ev = evaluate_sampled(w, learner.table(), truth, max_walks);
            if ev.is_exact() && exact_at.is_none() {
                exact_at = Some(done);
            }
            curve_rows.push(curve_row(done, &ev));
            checking += t0.elapsed();
        }
        if stable || (plan.until_exact && exact_at.is_some()) {
            break;
        }
    }
    // Learning time only: the checkpoint evaluations are not the learner's.
    let seconds = earlier_seconds + (began.elapsed() - checking).as_secs_f64();
    let session_seconds = (began.elapsed() - checking).as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // The final checkpoint, so that the run can be extended with --steps:
    // taken before the final refresh, which a longer run would not do here.
    let final_checkpoint = match &plan.checkpoint {
        Some(path) => {
            save_checkpoint(
                path,
                &plan,
                &learner,
                &*explorer,
                &rng,
                &curve_rows,
                exact_at,
                seconds,
            )?;
            Some(path.display().to_string())
        }
        None => None,
    };
    learner.refresh();
    if let Some(path) = &plan.curve {
        write_curve(path, &curve_rows)?;
    }

    let stopped = if exact_at.is_some() && plan.until_exact {
        "exact"
    } else if stable || finished_before {
        "stable"
    } else {
        "steps"
    };
    let walked = Walked {
        steps: done,
        stopped,
        exact_at,
        fraction_tried: learner.fraction_tried(),
        steps_since_improvement: learner.steps_since_improvement(),
        seconds,
        // Rates are of this session's steps.
        session_steps: done - resumed_at.unwrap_or(0),
        session_seconds,
        resumed_from,
        resumed_at,
        checkpoint: final_checkpoint,
    };
    finish(&plan, learner.into_table(), walked, truth)
}

/// What a finished walk reports besides its table.
struct Walked {
    steps: u64,
    stopped: &'static str,
    exact_at: Option<u64>,
    fraction_tried: f64,
    steps_since_improvement: u64,
    /// Learning time in all, resumed sessions included.
    seconds: f64,
    session_steps: u64,
    session_seconds: f64,
    resumed_from: Option<String>,
    resumed_at: Option<u64>,
    checkpoint: Option<String>,
}

/// `asad learn --threads T` with T > 1: agents sharing one table
/// ([`asad::learn::parallel`]).
fn learn_shared(plan: Plan) -> Result<String> {
    let config = parallel::Config {
        rule: plan.rule,
        explorer: plan.explorer,
        threads: plan.threads,
        steps: plan.steps,
        seed: plan.seed,
        consolidate: plan.consolidate,
        start: plan.start,
        limit: plan.limit,
    };
    let out = parallel::learn_any(&*plan.loaded.world, plan.kind, &config).map_err(memory_hint)?;
    let steps = out.steps();
    let walked = Walked {
        steps,
        stopped: "steps",
        exact_at: None,
        fraction_tried: out.fraction_tried,
        steps_since_improvement: out.steps_since_improvement,
        seconds: out.seconds,
        session_steps: steps,
        session_seconds: out.seconds,
        resumed_from: None,
        resumed_at: None,
        checkpoint: None,
    };
    with_table!(out.table, t => finish(&plan, t, walked, None))
}

/// Evaluates, reports and saves a learned table.
/// `truth`: the ground truth, if the walk computed it already.
fn finish<D: Distance>(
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
        None => match all_pairs_bfs::<D, _>(w, plan.limit) {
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
        rule: plan.rule.name(),
        explorer: plan.explorer.name(),
        seed: plan.seed,
        steps: done,
        max_steps: plan.steps,
        stopped: walked.stopped,
        exact_at: walked.exact_at,
        consolidate: plan.consolidate,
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
        saved_to: plan.output.as_ref().map(|p| p.display().to_string()),
        resumed_from,
        resumed_at,
        checkpoint: walked.checkpoint,
    };

    let mut saved = None;
    if let Some(path) = &plan.output {
        let any: AnyTable = owned.into();
        let mut meta = TableMeta::new(w, source, Method::Learn, &any);
        meta.rule = Some(plan.rule);
        meta.explorer = Some(plan.explorer);
        meta.seed = Some(plan.seed);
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

/// The checkpoint as `Checkpoint<D>` when its type is `D`.
fn checkpoint_as<E: Distance, D: Distance>(c: Checkpoint<E>) -> Option<Checkpoint<D>> {
    let boxed: Box<dyn std::any::Any> = Box::new(c);
    boxed.downcast::<Checkpoint<D>>().ok().map(|b| *b)
}

/// The learning curve as CSV, written atomically.
fn write_curve(path: &Path, rows: &[String]) -> Result<()> {
    let mut csv =
        String::from("steps,fraction_exact,fraction_walks_optimal,mean_excess,pairs_reached,pairs\n");
    for row in rows {
        csv.push_str(row);
        csv.push('\n');
    }
    asad::atomic_file::write(path, csv.as_bytes())
        .with_context(|| format!("writing the curve to {}", path.display()))
}

fn progress_bar(len: u64) -> ProgressBar {
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {human_pos}/{human_len} steps ({per_sec:0}, eta {eta}) {msg}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    let bar = ProgressBar::new(len);
    bar.set_style(style);
    bar
}

fn text(r: &Report, ev: Option<&Evaluation>, plan: &Plan, saved: Option<u64>) -> String {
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
    if plan.until_exact || plan.curve.is_some() {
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
    match (ev, &r.evaluation_skipped) {
        (Some(ev), _) => {
            let _ = writeln!(s, "against the exact solution (BFS over the world's model):");
            evaluation_text(&mut s, ev, false);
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
    match (&plan.output, saved) {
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
    s
}
