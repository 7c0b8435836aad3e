//! `asad learn`: explore a world model-free and learn its table.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use asad::baseline::all_pairs_bfs;
use asad::eval::{Evaluation, evaluate};
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::{AnyTable, Table, check_size};
use asad::world::{self, StateId, analysis::distance_kind_for};
use asad::{Distance, DistanceKind, Model, SeededRng};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;

use super::{
    EvaluationJson, duration_text, evaluation_text, memory_hint, rate_text, state_by_label, to_json,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in world name (e.g. paper-graph) or the path of a graph file.
    world: String,
    /// How the table is updated on each step: the paper's rule, or the
    /// paper's rule plus a one-step Bellman backup (converges to exact).
    #[arg(long, value_enum, default_value_t = RuleArg::Bellman)]
    rule: RuleArg,
    /// How the next action is chosen: the paper's "different from the last
    /// action taken here", or uniformly at random.
    #[arg(long, value_enum, default_value_t = ExploreArg::Random)]
    explore: ExploreArg,
    /// Number of exploration steps.
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    /// Seed of every random choice (start state, actions).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// State label to start the walk in (default: drawn from the seed).
    #[arg(long, value_name = "STATE")]
    start: Option<String>,
    /// Save the learned table to FILE (atomically: the old file survives a crash).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Print the summary as one JSON object (schema asad.learn.v1).
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum RuleArg {
    Paper,
    Bellman,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum ExploreArg {
    Different,
    Random,
}

/// The arguments, checked and turned into library types.
struct Plan {
    loaded: world::LoadedWorld,
    rule: Rule,
    explorer: ExplorerKind,
    steps: u64,
    seed: u64,
    start: Option<StateId>,
    output: Option<PathBuf>,
    kind: DistanceKind,
    limit: u128,
    json: bool,
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    world: String,
    world_states: usize,
    actions: usize,
    rule: &'static str,
    explorer: &'static str,
    seed: u64,
    steps: u64,
    start: String,
    distance_type: &'static str,
    states_discovered: usize,
    steps_since_improvement: u64,
    seconds: f64,
    steps_per_second: f64,
    table_bytes: usize,
    evaluation: Option<EvaluationJson>,
    evaluation_skipped: Option<String>,
    saved_to: Option<String>,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    let plan = validate(args, limit)?;
    match plan.kind {
        DistanceKind::U16 => learn_as::<u16>(plan),
        DistanceKind::U32 => learn_as::<u32>(plan),
        DistanceKind::F64 => learn_as::<f64>(plan),
    }
}

fn validate(args: Args, limit: u128) -> Result<Plan> {
    let loaded = world::load(&args.world)?;
    let w = &*loaded.world;
    let start = match &args.start {
        Some(label) => Some(state_by_label(w, &loaded.source.spec, label)?),
        None => None,
    };
    if let Some(out) = &args.output {
        check_output(out)?;
    }
    let kind = distance_kind_for(w);
    // Refuse now rather than after a long walk that would outgrow memory.
    let n = w.state_count();
    match kind {
        DistanceKind::U16 => check_size::<u16>(n, limit),
        DistanceKind::U32 => check_size::<u32>(n, limit),
        DistanceKind::F64 => check_size::<f64>(n, limit),
    }
    .map_err(memory_hint)?;
    Ok(Plan {
        rule: match args.rule {
            RuleArg::Paper => Rule::Paper,
            RuleArg::Bellman => Rule::Bellman,
        },
        explorer: match args.explore {
            ExploreArg::Different => ExplorerKind::Different,
            ExploreArg::Random => ExplorerKind::Random,
        },
        steps: args.steps,
        seed: args.seed,
        start,
        output: args.output,
        kind,
        limit,
        json: args.json,
        loaded,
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

fn learn_as<D: Distance>(plan: Plan) -> Result<String>
where
    Table<D>: Into<AnyTable>,
{
    let w: &dyn Model = &*plan.loaded.world;
    let mut learner = Learner::<D>::new(plan.rule, w.action_count());
    let mut explorer = plan.explorer.build::<D>();
    let mut rng = SeededRng::seed_from_u64(plan.seed);
    if let Some(s) = plan.start {
        learner.reserve(w.state_count());
        learner.begin_episode(s);
    }

    let interactive = std::io::stderr().is_terminal();
    let began = Instant::now();
    let mut bar: Option<ProgressBar> = None;
    learn::run(w, &mut learner, &mut *explorer, &mut rng, plan.steps, |p| {
        // Short runs get no bar: it would only flicker.
        if bar.is_none()
            && interactive
            && p.steps < plan.steps
            && began.elapsed() > Duration::from_millis(500)
        {
            bar = Some(progress_bar(plan.steps));
        }
        if let Some(b) = &bar {
            b.set_position(p.steps);
            b.set_message(format!(
                "{} states, {} steps since the table last improved",
                p.states, p.steps_since_improvement
            ));
        }
    })?;
    let seconds = began.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let table = learner.table();
    let (evaluation, skipped) = match all_pairs_bfs::<D, _>(w, plan.limit) {
        Ok(truth) => (Some(evaluate(w, table, &truth, false)), None),
        Err(e @ asad::Error::TooLarge { .. }) => (None, Some(format!("{e}"))),
        Err(e) => return Err(e).context("computing the ground truth"),
    };
    let start = w.state_label(table.states()[0]).into_owned();
    let source = plan.loaded.source.clone();
    let report = Report {
        schema: "asad.learn.v1",
        world: source.spec.clone(),
        world_states: w.state_count(),
        actions: w.action_count(),
        rule: plan.rule.name(),
        explorer: plan.explorer.name(),
        seed: plan.seed,
        steps: plan.steps,
        start: start.clone(),
        distance_type: D::NAME,
        states_discovered: table.len(),
        steps_since_improvement: learner.steps_since_improvement(),
        seconds,
        steps_per_second: plan.steps as f64 / seconds,
        table_bytes: table.memory_bytes(),
        evaluation: evaluation.as_ref().map(|e| EvaluationJson::new(e, false)),
        evaluation_skipped: skipped.clone(),
        saved_to: plan.output.as_ref().map(|p| p.display().to_string()),
    };

    let mut saved = None;
    if let Some(path) = &plan.output {
        let any: AnyTable = learner.into_table().into();
        let mut meta = TableMeta::new(w, source, Method::Learn, &any);
        meta.rule = Some(plan.rule);
        meta.explorer = Some(plan.explorer);
        meta.seed = Some(plan.seed);
        meta.steps = Some(plan.steps);
        meta.start = Some(start);
        let file = TableFile { meta, table: any };
        persist::save(path, &file)?;
        saved = Some(std::fs::metadata(path).map(|m| m.len()).unwrap_or(0));
    }

    if plan.json {
        return to_json(&report);
    }
    Ok(text(&report, evaluation.as_ref(), &plan, saved))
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
    let _ = writeln!(s, "  steps           {}", r.steps);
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
