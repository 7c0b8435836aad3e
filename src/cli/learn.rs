//! `asad learn`: explore a world model-free and learn its table.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use asad::baseline::all_pairs_bfs;
use asad::eval::{Evaluation, evaluate, evaluate_sampled};
use asad::learn::until::{Checkpoints, CurvePoint};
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
    /// How the table is updated on each step: paper (the paper's rule
    /// exactly), bellman (plus the one-step backward Bellman backup), forward
    /// (plus the forward relaxation), both, or model (model-based oracle:
    /// stores every observed transition).
    #[arg(long, default_value = "forward", value_parser = parse_rule)]
    rule: Rule,
    /// How the next action is chosen: different (the paper's: not the last
    /// action taken here), random, least-tried, anneal, or frontier (head for
    /// the nearest state with untried actions).
    #[arg(long, default_value = "frontier", value_parser = parse_explorer)]
    explore: ExplorerKind,
    /// Number of exploration steps (the most, with --until-exact or --until-stable).
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    /// Stop as soon as the table equals the ground truth, checked at
    /// checkpoints 5% apart; report the step.
    #[arg(long)]
    until_exact: bool,
    /// Stop once the table has not improved for K steps (no ground truth needed).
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
        rule: args.rule,
        explorer: args.explore,
        steps: args.steps,
        until_exact: args.until_exact,
        until_stable: args.until_stable,
        consolidate: !args.no_consolidate && !matches!(args.rule, Rule::Paper | Rule::Model),
        curve: args.curve,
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
    let mut learner = Learner::<D>::new(plan.rule, w.action_count()).with_consolidation(plan.consolidate);
    let mut explorer = plan.explorer.build::<D>();
    let mut rng = SeededRng::seed_from_u64(plan.seed);
    if let Some(s) = plan.start {
        learner.reserve(w.state_count());
        learner.begin_episode(s);
    }

    // Ground truth, when a stopping rule or a curve needs it during the walk.
    let truth = if plan.until_exact || plan.curve.is_some() {
        Some(all_pairs_bfs::<D, _>(w, plan.limit).map_err(memory_hint)?)
    } else {
        None
    };
    let checkpoints = Checkpoints::default();
    let interactive = std::io::stderr().is_terminal();
    let began = Instant::now();
    let mut checking = Duration::ZERO;
    let mut bar: Option<ProgressBar> = None;
    let mut done = 0u64;
    let mut exact_at = None;
    let mut stable = false;
    let mut curve = Vec::new();
    while done < plan.steps {
        let target = match truth {
            Some(_) => checkpoints.next(done).min(plan.steps),
            None => plan.steps,
        };
        let offset = done;
        let taken = learn::run_while(w, &mut learner, &mut *explorer, &mut rng, target - done, |p| {
            // Short runs get no bar: it would only flicker.
            if bar.is_none() && interactive && began.elapsed() > Duration::from_millis(500) {
                bar = Some(progress_bar(plan.steps));
            }
            if let Some(b) = &bar {
                b.set_position(offset + p.steps);
                b.set_message(format!(
                    "{} states, {:.1}% of actions tried, {} steps since the table last improved",
                    p.states,
                    100.0 * p.fraction_tried,
                    p.steps_since_improvement
                ));
            }
            plan.until_stable.is_none_or(|k| p.steps_since_improvement < k)
        })?;
        done += taken;
        if plan
            .until_stable
            .is_some_and(|k| learner.steps_since_improvement() >= k)
        {
            stable = true;
        }
        if let Some(truth) = &truth {
            let t0 = Instant::now();
            let max_walks = if plan.curve.is_some() { 2_000 } else { 0 };
            let ev = evaluate_sampled(w, learner.table(), truth, max_walks);
            if ev.is_exact() && exact_at.is_none() {
                exact_at = Some(done);
            }
            curve.push(CurvePoint {
                steps: done,
                eval: ev,
            });
            checking += t0.elapsed();
        }
        if stable || (plan.until_exact && exact_at.is_some()) {
            break;
        }
    }
    // Learning time only: the checkpoint evaluations are not the learner's.
    let seconds = (began.elapsed() - checking).as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(path) = &plan.curve {
        write_curve(path, &curve)?;
    }

    let table = learner.table();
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
    let report = Report {
        schema: "asad.learn.v1",
        world: source.spec.clone(),
        world_states: w.state_count(),
        actions: w.action_count(),
        rule: plan.rule.name(),
        explorer: plan.explorer.name(),
        seed: plan.seed,
        steps: done,
        max_steps: plan.steps,
        stopped: if exact_at.is_some() && plan.until_exact {
            "exact"
        } else if stable {
            "stable"
        } else {
            "steps"
        },
        exact_at,
        consolidate: plan.consolidate,
        fraction_tried: learner.fraction_tried(),
        start: start.clone(),
        distance_type: D::NAME,
        states_discovered: table.len(),
        steps_since_improvement: learner.steps_since_improvement(),
        seconds,
        steps_per_second: done as f64 / seconds,
        ns_per_state_step: seconds * 1e9 / (done as f64 * table.len() as f64),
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
        meta.steps = Some(done);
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

/// The learning curve as CSV, written atomically.
fn write_curve(path: &Path, curve: &[CurvePoint]) -> Result<()> {
    let mut csv =
        String::from("steps,fraction_exact,fraction_walks_optimal,mean_excess,pairs_reached,pairs\n");
    for p in curve {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{}",
            p.steps,
            p.eval.fraction_exact(),
            p.eval.fraction_walks_optimal(),
            p.eval.mean_excess,
            p.eval.reached,
            p.eval.pairs
        );
    }
    asad::persist::write_atomically(path, csv.as_bytes())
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
