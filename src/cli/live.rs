//! `asad live`: the agent's life in a world that changes (and
//! `asad learn --changes`, which explores only).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use asad::Distance;
use asad::learn::{ExplorerKind, Rule};
use asad::table::{AnyTable, Table};
use asad::train::Unsaved;
use asad::train::changing::{
    LifeOutcome, LiveConfig, LiveFiles, LiveProgress, LiveReport, curve_csv, live_saved, load_life,
};
use asad::train::checkpoint::Checkpoint;
use asad::world::analysis::distance_kind_for;
use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
use asad::world::{self, ChangesSource, WorldSource};

use super::to_json;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(required_unless_present = "resume", help = super::WORLD_HELP, long_help = super::WORLD_LONG_HELP)]
    world: Option<String>,
    /// The change schedule: a TOML file (docs/changing-worlds.md) or
    /// random:K:SEED (K random changes spread over the run).
    #[arg(long, value_name = "FILE|random:K:SEED", required_unless_present = "resume")]
    changes: Option<String>,
    /// Steps in all (driving and exploring). With --resume: the new total,
    /// counted from the start of the life. [default: 200000]
    #[arg(long)]
    steps: Option<u64>,
    /// Steps of exploration before the first goal.
    #[arg(long, default_value_t = 50_000)]
    warmup: u64,
    /// Steps of exploration between two goals.
    #[arg(long, default_value_t = 200)]
    explore_steps: u64,
    /// Compare the table with the truth every this many steps while it is not exact.
    #[arg(long, default_value_t = 500)]
    check_every: u64,
    /// The update rule (paper, bellman, forward, both, model).
    #[arg(long, default_value = asad::train::DEFAULT_RULE.name())]
    rule: String,
    /// The explorer (different, random, least-tried, anneal, frontier, recent).
    #[arg(long, default_value = asad::train::DEFAULT_EXPLORER.name())]
    explore: String,
    /// Do not consolidate (after all pairs are tried, and after repairs).
    #[arg(long)]
    no_consolidate: bool,
    /// Seed of every random choice (start state, actions), as in `asad learn`.
    #[arg(long, default_value_t = asad::train::DEFAULT_SEED)]
    seed: u64,
    /// A (state, action) that keeps leading to different places is an error.
    #[arg(long)]
    strict: bool,
    /// Write the curve (fraction exact, goal success, changes) as CSV.
    #[arg(long, value_name = "FILE.csv")]
    curve: Option<PathBuf>,
    /// Plot the curve as a PNG, the changes marked.
    #[arg(long, value_name = "PLOT.png")]
    plot: Option<PathBuf>,
    /// Print the report as one JSON object (schema asad.live.v1).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    files: FileArgs,
    /// Continue the life saved in checkpoint FILE exactly where it stopped
    /// (world, changes, rule, explorer, seed and phases from the file):
    /// the report, curve and table are those of a life never stopped.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with_all = ["world", "changes", "warmup", "explore_steps", "check_every", "rule", "explore", "no_consolidate", "seed", "strict"]
    )]
    resume: Option<PathBuf>,
}

/// The files of a life in a changing world (`live`, `learn --changes`).
#[derive(Debug, Default, clap::Args)]
pub struct FileArgs {
    /// Save the table of the world as it is at the end to FILE (atomically).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Write checkpoints to FILE (atomically), every --checkpoint-secs
    /// seconds and, with --checkpoint-every, every K steps (between
    /// exploring steps), and once more at the end. Without it an
    /// interrupted life still saves one, to OUTPUT.ckpt (with -o) or
    /// asad-live.ckpt.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Also checkpoint every K steps.
    #[arg(long, value_name = "K")]
    pub checkpoint_every: Option<u64>,
    /// Checkpoint every this many seconds. [default: 60]
    #[arg(long, value_name = "SECONDS")]
    pub checkpoint_secs: Option<f64>,
    /// Let checkpoints replace a file that holds another run's checkpoint
    /// or a table.
    #[arg(long)]
    pub force: bool,
}

/// What `learn --changes` passes on.
pub struct LearnChanges<'a> {
    pub files: FileArgs,
    pub world: &'a str,
    pub changes: &'a str,
    pub rule: Rule,
    pub explorer: ExplorerKind,
    pub consolidate: bool,
    pub seed: u64,
    pub steps: u64,
    pub strict: bool,
    pub json: bool,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    super::clash::Files::default()
        .world("world file", args.world.as_deref())
        .input(
            "change schedule",
            args.changes.as_deref().map(std::path::Path::new),
        )
        .input("checkpoint", args.resume.as_deref())
        .output("-o", args.files.output.as_deref())
        .output("--checkpoint", args.files.checkpoint.as_deref())
        .output("--curve", args.curve.as_deref())
        .output("--plot", args.plot.as_deref())
        .continuing("checkpoint", "--checkpoint")
        .check()?;
    if let Some(path) = &args.resume {
        return resume(path, args.steps, args.files, args.json, limit);
    }
    let (Some(world), Some(changes)) = (&args.world, &args.changes) else {
        bail!("a world and --changes are needed (or --resume FILE)");
    };
    let rule = Rule::from_name(&args.rule).with_context(|| format!("unknown rule '{}'", args.rule))?;
    let explorer = ExplorerKind::from_name(&args.explore)
        .with_context(|| format!("unknown explorer '{}'", args.explore))?;
    let config = LiveConfig {
        rule,
        explorer,
        consolidate: !args.no_consolidate && asad::train::default_consolidation(rule),
        seed: args.seed,
        steps: args.steps.unwrap_or(asad::train::changing::DEFAULT_LIFE_STEPS),
        drive: true,
        warmup: args.warmup,
        explore_steps: args.explore_steps,
        check_every: args.check_every.max(1),
        strict: args.strict,
        limit,
    };
    for (path, usage, doing) in [
        (
            &args.curve,
            "--curve takes the path of the CSV file to write",
            "save the curve",
        ),
        (
            &args.plot,
            "--plot takes the path of the PNG file to write",
            "save the plot",
        ),
    ] {
        if let Some(p) = path {
            super::learn::check_file(p, usage, doing)?;
        }
    }
    let Some((report, mut unsaved)) = life(world, changes, &config, &args.files)? else {
        unreachable!("life() returns a report or an error")
    };
    // The life is lived: an output that cannot be written where asked is
    // written elsewhere (and said so after the report), not lost with it.
    if let Some(path) = &args.curve {
        let csv = curve_csv(&report.curve);
        let write = |p: &Path| asad::atomic_file::write(p, csv.as_bytes());
        super::learn::save_or_note("curve", path, write, &mut unsaved);
    }
    if let Some(path) = &args.plot {
        super::learn::save_or_note("plot", path, |p| plot(p, world, &report), &mut unsaved);
    }
    super::learn::output_or_unsaved(output(world, &report, args.json, "asad.live.v1")?, &unsaved)
}

/// `asad learn WORLD --changes S`: explores only, and reports detections
/// and the changes' recovery.
pub fn learn_changes(a: LearnChanges<'_>, limit: u128) -> Result<String> {
    let config = LiveConfig {
        rule: a.rule,
        explorer: a.explorer,
        consolidate: a.consolidate,
        seed: a.seed,
        steps: a.steps,
        drive: false,
        warmup: 0,
        explore_steps: 0,
        check_every: (a.steps / 1000).clamp(1, 1000),
        strict: a.strict,
        limit,
    };
    let (report, unsaved) = life(a.world, a.changes, &config, &a.files)?.expect("a report or an error");
    super::learn::output_or_unsaved(
        output(a.world, &report, a.json, "asad.learn-changes.v1")?,
        &unsaved,
    )
}

/// A life from its start, and its files that went elsewhere; `None` never
/// (the interrupt is an error).
fn life(
    world_spec: &str,
    changes: &str,
    config: &LiveConfig,
    files: &FileArgs,
) -> Result<Option<(LiveReport, Vec<Unsaved>)>> {
    let loaded = world::load(world_spec)?;
    let (spec, text) = match ScheduleSpec::parse_random(changes) {
        Some(r) => (r?, None),
        None => {
            let text =
                asad::input::read_text(changes.as_ref(), "change schedule", asad::input::MAX_TEXT_BYTES)?;
            (ScheduleSpec::Given(Schedule::parse(&text, changes)?), Some(text))
        }
    };
    let mut w = ChangingWorld::new(&*loaded.world, world_spec, &spec, config.steps, changes)?;
    // Said before the life, not after it: it may take minutes.
    for i in 0..w.change_count() {
        let (at, what) = w.change(i);
        if at >= config.steps {
            eprintln!(
                "warning: change {} of {changes} ({what}) is at step {at}, {} the life's last step ({}): it will {} (raise --steps)",
                i + 1,
                if at == config.steps { "at" } else { "after" },
                config.steps,
                if at == config.steps {
                    "be made with no step left to learn it"
                } else {
                    "not be made"
                },
            );
        }
    }
    let source = ChangesSource {
        spec: changes.to_string(),
        text,
        over: config.steps,
        at: 0,
    };
    let files = live_files(files, None)?;
    let lived = asad::with_distance!(distance_kind_for(&w), D => life_as::<D>(&mut w, config, &loaded.source, &source, &files, None)?);
    Ok(Some(lived))
}

/// The files of a life, checked before it begins (`resumed`: the saved
/// life's own, which the arguments override).
fn live_files(a: &FileArgs, resumed: Option<LiveFiles>) -> Result<LiveFiles> {
    if let Some(secs) = a.checkpoint_secs
        && !(secs.is_finite() && secs >= 0.0)
    {
        bail!("--checkpoint-secs {secs}: expected a number of seconds, 0 or more");
    }
    if a.checkpoint_every == Some(0) {
        bail!("--checkpoint-every 0: expected a number of steps, 1 or more");
    }
    let mut f = resumed.unwrap_or_default();
    f.output = a.output.clone().or(f.output);
    f.checkpoint = a.checkpoint.clone().or(f.checkpoint);
    f.checkpoint_every = a.checkpoint_every.or(f.checkpoint_every);
    f.checkpoint_secs = a.checkpoint_secs.unwrap_or(f.checkpoint_secs);
    f.overwrite = a.force;
    if let Some(out) = &f.output {
        super::learn::check_output(out)?;
    }
    if let Some(c) = &f.checkpoint {
        super::learn::check_file(
            c,
            "--checkpoint takes the path of the checkpoint file to write",
            "save checkpoints",
        )
        .context("--checkpoint")?;
    }
    Ok(f)
}

/// `live --resume FILE` and `learn --resume FILE` of a life's checkpoint.
pub fn resume(path: &Path, steps: Option<u64>, files: FileArgs, json: bool, limit: u128) -> Result<String> {
    let mut saved = load_life(path, limit).map_err(super::memory_hint)?;
    if let Some(s) = steps {
        saved.config.steps = s;
    }
    let files = live_files(&files, Some(saved.files.clone()))?;
    let name = saved.base.spec.clone();
    let kind = saved.distance();
    let ckpt = (saved.checkpoint, path);
    let (w, config) = (&mut saved.world, &saved.config);
    let (report, unsaved) = asad::with_distance!(kind, D => {
        let (c, p) = ckpt;
        let c = c.into_typed::<D>().context("distance type changed while loading")?;
        life_as::<D>(w, config, &saved.base, &saved.changes, &files, Some((c, p)))?
    });
    let schema = if saved.config.drive {
        "asad.live.v1"
    } else {
        "asad.learn-changes.v1"
    };
    super::learn::output_or_unsaved(output(&name, &report, json, schema)?, &unsaved)
}

fn life_as<D: Distance>(
    w: &mut ChangingWorld,
    config: &LiveConfig,
    base: &WorldSource,
    changes: &ChangesSource,
    files: &LiveFiles,
    resume: Option<(Checkpoint<D>, &Path)>,
) -> Result<(LiveReport, Vec<Unsaved>)>
where
    Table<D>: Into<AnyTable>,
{
    use std::io::{IsTerminal, Write};
    // A progress line on a terminal only: pipes and files get the report alone.
    let show = std::io::stderr().is_terminal();
    let total = config.steps;
    let mut shown = false;
    let progress = |p: &LiveProgress| {
        if show {
            let d = p.detections;
            eprint!(
                "\r{} of {total} steps, {} changes made, {} detections (outcome {}, cost {}, Lyapunov {}), {} of {} goals reached ",
                p.steps,
                p.changes,
                d.total(),
                d.outcome,
                d.cost,
                d.lyapunov,
                p.reached,
                p.goals
            );
            let _ = std::io::stderr().flush();
            shown = true;
        }
    };
    let stop = super::learn::stop_on_signals();
    let outcome = live_saved::<D>(w, config, base, changes, files, Some(stop), resume, progress)
        .map_err(super::memory_hint)?;
    if shown {
        eprintln!();
    }
    match outcome {
        LifeOutcome::Finished { report, unsaved, .. } => Ok((*report, unsaved)),
        LifeOutcome::Interrupted {
            reason,
            steps,
            checkpoint: (path, bytes),
        } => Err(super::learn::Interrupted {
            code: 128 + reason as u8,
            message: format!(
                "interrupted by {} at step {steps} of {}: checkpoint saved to {} ({bytes} bytes)\nresume with: asad {} --resume {}",
                super::learn::signal_name(reason),
                config.steps,
                path.display(),
                if config.drive { "live" } else { "learn" },
                path.display()
            ),
        }
        .into()),
    }
}

fn output(world: &str, r: &LiveReport, json: bool, schema: &str) -> Result<String> {
    if json {
        let mut v = serde_json::to_value(r)?;
        v["schema"] = serde_json::json!(schema);
        v["world"] = serde_json::json!(world);
        return to_json(&v);
    }
    let mut out = String::new();
    let reached = r.goals.iter().filter(|g| g.reached).count();
    let d = &r.detections;
    writeln!(
        out,
        "{world}: {} steps ({} exploring), {}, {} of {} goals reached",
        r.steps,
        r.explore_steps,
        match r.changes.iter().filter(|c| c.made).count() {
            made if made == r.changes.len() => super::count_text(made as u64, "change", "changes"),
            made => format!(
                "{} ({made} made)",
                super::count_text(r.changes.len() as u64, "change", "changes")
            ),
        },
        reached,
        r.goals.len()
    )?;
    writeln!(
        out,
        "detections: {} (outcome {}, cost {}, Lyapunov {}); {} raised, {}",
        d.total(),
        d.outcome,
        d.cost,
        d.lyapunov,
        super::count_text(d.raised, "entry", "entries"),
        super::count_text(d.consolidations, "consolidation", "consolidations"),
    )?;
    for (i, c) in r.changes.iter().enumerate() {
        if !c.made {
            writeln!(
                out,
                "change {} at step {}: {}: not made, the life ended at step {} (raise --steps)",
                i + 1,
                c.at,
                c.what,
                r.steps
            )?;
            continue;
        }
        let exact = match c.steps_to_exact {
            Some(s) => format!("exact again after {s} steps"),
            None if c.at >= r.steps => "made after the last step, none left to learn it".to_string(),
            None => "not exact again".to_string(),
        };
        writeln!(
            out,
            "change {} at step {}: {} ({}, {} below truth): {exact}; {}, {} of {} failed",
            i + 1,
            c.at,
            c.what,
            super::count_text(c.transitions as u64, "transition", "transitions"),
            super::count_text(c.below_truth_after, "entry", "entries"),
            super::count_text(c.detections, "detection", "detections"),
            c.failed_walks,
            super::count_text(c.goals, "walk", "walks"),
        )?;
    }
    if !r.goals.is_empty() {
        let excess: Vec<f64> = r.goals.iter().filter_map(|g| g.excess).collect();
        let mean = if excess.is_empty() {
            0.0
        } else {
            excess.iter().sum::<f64>() / excess.len() as f64
        };
        writeln!(out, "goals: mean excess over the true distance {mean:.3}")?;
    }
    for w in &r.warnings {
        writeln!(out, "warning: {w}")?;
    }
    writeln!(
        out,
        "table {} for the final world ({:.2} s learning, {:.2} s checking)",
        if r.exact_at_end { "exact" } else { "not exact" },
        r.seconds,
        r.checking_seconds
    )?;
    Ok(out)
}

fn plot(path: &std::path::Path, world: &str, r: &LiveReport) -> asad::Result<()> {
    let exact: Vec<(f64, f64)> = r
        .curve
        .iter()
        .map(|p| (p.steps as f64, p.fraction_exact))
        .collect();
    let success: Vec<(f64, f64)> = r
        .curve
        .iter()
        .filter_map(|p| p.goal_success.map(|g| (p.steps as f64, g)))
        .collect();
    // Each change as a vertical line from 0 to 1.
    let mut marks = Vec::new();
    for c in &r.changes {
        let x = c.at as f64;
        marks.extend([(x, 0.0), (x, 1.0), (x, 0.0)]);
    }
    let series = [
        ("fraction exact", exact),
        ("goal success", success),
        ("changes", marks),
    ];
    asad::render::plot::line_plot(
        path,
        &format!("{world}: life in a changing world"),
        "steps",
        "fraction",
        &series,
        false,
    )?;
    Ok(())
}
