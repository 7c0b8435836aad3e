//! `asad live`: the agent's life in a world that changes (and
//! `asad learn --changes`, which explores only).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use asad::Distance;
use asad::learn::{ExplorerKind, Rule};
use asad::train::changing::{LiveConfig, LiveProgress, LiveReport, curve_csv, live_with_progress};
use asad::world::analysis::distance_kind_for;
use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
use asad::world::{self};

use super::to_json;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(help = super::WORLD_HELP, long_help = super::WORLD_LONG_HELP)]
    world: String,
    /// The change schedule: a TOML file (docs/changing-worlds.md) or
    /// random:K:SEED (K random changes spread over the run).
    #[arg(long, value_name = "FILE|random:K:SEED")]
    changes: String,
    /// Steps in all (driving and exploring).
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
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
    #[arg(long, default_value = "forward")]
    rule: String,
    /// The explorer (different, random, least-tried, anneal, frontier, recent).
    #[arg(long, default_value = "frontier")]
    explore: String,
    /// Do not consolidate (after all pairs are tried, and after repairs).
    #[arg(long)]
    no_consolidate: bool,
    #[arg(long, default_value_t = 0)]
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
}

/// What `learn --changes` passes on.
pub struct LearnChanges<'a> {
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
    let rule = Rule::from_name(&args.rule).with_context(|| format!("unknown rule '{}'", args.rule))?;
    let explorer = ExplorerKind::from_name(&args.explore)
        .with_context(|| format!("unknown explorer '{}'", args.explore))?;
    let config = LiveConfig {
        rule,
        explorer,
        consolidate: !args.no_consolidate && rule != Rule::Paper,
        seed: args.seed,
        steps: args.steps,
        drive: true,
        warmup: args.warmup,
        explore_steps: args.explore_steps,
        check_every: args.check_every.max(1),
        strict: args.strict,
        limit,
    };
    let report = life(&args.world, &args.changes, &config)?;
    if let Some(path) = &args.curve {
        asad::atomic_file::write(path, curve_csv(&report.curve).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        plot(path, &args.world, &report)?;
    }
    output(&args.world, &report, args.json, "asad.live.v1")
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
    let report = life(a.world, a.changes, &config)?;
    output(a.world, &report, a.json, "asad.learn-changes.v1")
}

fn life(world_spec: &str, changes: &str, config: &LiveConfig) -> Result<LiveReport> {
    let loaded = world::load(world_spec)?;
    let spec = match ScheduleSpec::parse_random(changes) {
        Some(r) => r?,
        None => {
            let text =
                asad::input::read_text(changes.as_ref(), "change schedule", asad::input::MAX_TEXT_BYTES)?;
            ScheduleSpec::Given(Schedule::parse(&text, changes)?)
        }
    };
    let mut w = ChangingWorld::new(&*loaded.world, world_spec, &spec, config.steps, changes)?;
    let report = asad::with_distance!(distance_kind_for(&w), D => life_as::<D>(&mut w, config)?);
    Ok(report)
}

fn life_as<D: Distance>(w: &mut ChangingWorld, config: &LiveConfig) -> Result<LiveReport> {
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
    let report = live_with_progress::<D>(w, config, progress)?.0;
    if shown {
        eprintln!();
    }
    Ok(report)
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
        "{world}: {} steps ({} exploring), {} changes, {} of {} goals reached",
        r.steps,
        r.explore_steps,
        r.changes.len(),
        reached,
        r.goals.len()
    )?;
    writeln!(
        out,
        "detections: {} (outcome {}, cost {}, Lyapunov {}); {} entries raised, {} consolidations",
        d.total(),
        d.outcome,
        d.cost,
        d.lyapunov,
        d.raised,
        d.consolidations
    )?;
    for (i, c) in r.changes.iter().enumerate() {
        let exact = c.steps_to_exact.map_or("not exact again".to_string(), |s| {
            format!("exact again after {s} steps")
        });
        writeln!(
            out,
            "change {} at step {}: {} ({} transitions, {} entries below truth): {exact}; {} detections, {} of {} walks failed",
            i + 1,
            c.at,
            c.what,
            c.transitions,
            c.below_truth_after,
            c.detections,
            c.failed_walks,
            c.goals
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

fn plot(path: &std::path::Path, world: &str, r: &LiveReport) -> Result<()> {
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
