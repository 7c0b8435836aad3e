//! `asad compare`: several learners on one world, steps to exact side by side.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use asad::baseline::all_pairs_bfs;
use asad::learn::{ExplorerKind, Learner, Rule};
use asad::train::default_consolidation;
use asad::train::until::{Checkpoints, UntilExact, run_until_exact};
use asad::world::{self, analysis::distance_kind_for};
use asad::{Distance, Model, SeededRng};
use rand::SeedableRng;

use super::learn::check_file;
use super::{count_text, duration_text, memory_hint, to_json};

/// The most seeds a comparison runs.
const MAX_SEEDS: u64 = 100_000;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(help = super::WORLD_HELP, long_help = super::WORLD_LONG_HELP)]
    world: String,
    /// Rules to compare, comma-separated (paper, bellman, forward, both, model).
    #[arg(long, value_delimiter = ',', default_value = "paper,bellman,model")]
    rules: Vec<String>,
    /// Explorers to compare, comma-separated (different, random, least-tried,
    /// anneal, frontier, recent).
    #[arg(long, value_delimiter = ',', default_value = "random,least-tried,frontier")]
    explore: Vec<String>,
    /// Seeds per combination: 0..N.
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Give up on a run after this many steps.
    #[arg(long, default_value_t = 1_000_000)]
    max_steps: u64,
    /// Measure the model-free rules without consolidation (see `learn`).
    #[arg(long)]
    no_consolidate: bool,
    /// Write every checkpoint of every run as CSV.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Plot the fraction of pairs exact against steps (log axis), averaged
    /// over seeds, one line per rule and explorer, as a PNG.
    #[arg(short, long, value_name = "PLOT.png")]
    output: Option<PathBuf>,
    /// Print the results as one JSON object (schema asad.compare.v1).
    #[arg(long)]
    json: bool,
    /// Use at most T threads: runs go side by side, one a thread, as many
    /// at once as the memory limit allows (each is one seed of one rule
    /// and explorer, and does not depend on the others), so every result
    /// is the same for any T. [default: the number of cores]
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    world: String,
    states: usize,
    seeds: u64,
    max_steps: u64,
    consolidate: bool,
    rows: Vec<Row>,
}

#[derive(serde::Serialize)]
struct Row {
    rule: &'static str,
    model_based: bool,
    explorer: &'static str,
    /// Steps to exact per seed; `null` where not exact within `max_steps`.
    steps_to_exact: Vec<Option<u64>>,
    /// Median over seeds; `null` unless at least half the seeds became exact.
    median_steps_to_exact: Option<u64>,
    /// Median fraction of pairs exact at the end of each run.
    median_final_fraction_exact: f64,
    /// Median learning time per run in seconds (checkpoint checks excluded),
    /// each run on one thread.
    median_seconds: f64,
    /// Median learning time per step in microseconds.
    median_us_per_step: f64,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    super::clash::Files::default()
        .world("world file", Some(&args.world))
        .output("--csv", args.csv.as_deref())
        .output("-o", args.output.as_deref())
        .check()?;
    if let Some(path) = &args.csv {
        check_file(
            path,
            "--csv takes the path of the CSV file to write",
            "save the CSV",
        )
        .context("--csv")?;
    }
    if let Some(path) = &args.output {
        check_file(
            path,
            "-o takes the path of the PNG file to write",
            "save the plot",
        )?;
    }
    let mut rules = Vec::new();
    for r in &args.rules {
        match Rule::from_name(r) {
            // Twice would run, and report, the same runs twice.
            Some(rule) if rules.contains(&rule) => bail!("rule '{r}' is given twice in --rules"),
            Some(rule) => rules.push(rule),
            None => bail!("unknown rule '{r}' in --rules"),
        }
    }
    let mut explorers = Vec::new();
    for e in &args.explore {
        match ExplorerKind::from_name(e) {
            Some(ex) if explorers.contains(&ex) => bail!("explorer '{e}' is given twice in --explore"),
            Some(ex) => explorers.push(ex),
            None => bail!("unknown explorer '{e}' in --explore"),
        }
    }
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    match args.threads {
        Some(0) => bail!("--threads 0: expected a number of threads, 1 or more"),
        Some(t) => asad::threads::set_max_threads(t),
        None => asad::threads::set_max_threads(asad::threads::cores()),
    }
    // Each seed is a whole learning run per rule and explorer.
    if args.seeds > MAX_SEEDS {
        bail!(
            "--seeds {}: at most {MAX_SEEDS} (each seed is a whole run of every rule and explorer)",
            args.seeds
        );
    }
    let loaded = world::load(&args.world)?;
    let w: &(dyn Model + Sync) = &*loaded.world;
    asad::with_distance!(distance_kind_for(w), D => compare_as::<D>(&args, w, &rules, &explorers, limit))
}

fn compare_as<D: Distance>(
    args: &Args,
    w: &(dyn Model + Sync),
    rules: &[Rule],
    explorers: &[ExplorerKind],
    limit: u128,
) -> Result<String> {
    let truth = all_pairs_bfs::<D, _>(w, limit).map_err(memory_hint)?;
    let consolidate = !args.no_consolidate;
    let combinations: Vec<(Rule, ExplorerKind)> = rules
        .iter()
        .flat_map(|&r| explorers.iter().map(move |&e| (r, e)))
        .collect();
    let seeds = args.seeds as usize;
    let one_run = |job: usize| {
        let (rule, explorer) = combinations[job / seeds];
        let seed = (job % seeds) as u64;
        let mut learner = Learner::<D>::new(rule, w.action_count())
            .with_consolidation(consolidate && default_consolidation(rule));
        let mut ex = explorer.build::<D>();
        let mut rng = SeededRng::seed_from_u64(seed);
        run_until_exact(
            w,
            &mut learner,
            &mut *ex,
            &mut rng,
            &truth,
            args.max_steps,
            Checkpoints::default(),
            0,
        )
    };
    let workers = runs_at_once::<D>(w.state_count(), rules, truth.len(), limit);
    let mut rows = Vec::new();
    let mut csv = String::from("rule,explorer,seed,steps,fraction_exact,mean_excess\n");
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    // Runs come in order; a combination is summed up as its last seed
    // arrives, so only one combination's runs are held at a time.
    let mut runs: Vec<UntilExact> = Vec::new();
    let mut failed = None;
    asad::threads::for_each_job(combinations.len() * seeds, workers, one_run, |run| {
        let run = match run {
            Ok(run) => run,
            Err(e) => {
                failed = Some(e);
                return false;
            }
        };
        let (rule, explorer) = combinations[rows.len()];
        let seed = runs.len();
        for p in &run.curve {
            let _ = writeln!(
                csv,
                "{},{},{seed},{},{},{}",
                rule.name(),
                explorer.name(),
                p.steps,
                p.eval.fraction_exact(),
                p.eval.mean_excess
            );
        }
        runs.push(run);
        if runs.len() == seeds {
            series.push((
                format!("{} / {}", rule.name(), explorer.name()),
                mean_curve(&runs),
            ));
            rows.push(summarise(rule, explorer, &runs));
            runs.clear();
        }
        true
    });
    if let Some(e) = failed {
        return Err(e.into());
    }
    // The runs are done: an output that cannot be written where asked is
    // written elsewhere (and said so after the report), not lost with them.
    let mut unsaved = Vec::new();
    if let Some(path) = &args.csv {
        let write = |p: &std::path::Path| asad::atomic_file::write(p, csv.as_bytes());
        super::learn::save_or_note("curves", path, write, &mut unsaved);
    }
    if let Some(path) = &args.output {
        let title = format!(
            "{} ({}): fraction of pairs exact, mean of {}",
            args.world,
            count_text(w.state_count() as u64, "state", "states"),
            count_text(args.seeds, "seed", "seeds")
        );
        let plot = |p: &std::path::Path| {
            asad::render::plot::line_plot(p, &title, "steps", "fraction of pairs exact", &series, true)
        };
        super::learn::save_or_note("plot", path, plot, &mut unsaved);
    }
    let saved = |p: &std::path::Path| !unsaved.iter().any(|u| u.path == p);
    let report = Report {
        schema: "asad.compare.v1",
        world: args.world.clone(),
        states: w.state_count(),
        seeds: args.seeds,
        max_steps: args.max_steps,
        consolidate,
        rows,
    };
    let s = if args.json {
        to_json(&report)?
    } else {
        let mut s = text(&report);
        if let Some(path) = args.csv.as_deref().filter(|p| saved(p)) {
            let _ = writeln!(
                s,
                "curves saved to {} (CSV: every checkpoint of every run)",
                path.display()
            );
        }
        if let Some(path) = args.output.as_deref().filter(|p| saved(p)) {
            let _ = writeln!(s, "plot saved to {}", path.display());
        }
        s
    };
    super::learn::output_or_unsaved(s, &unsaved)
}

/// How many runs may go at once: as many as there are threads
/// ([`asad::threads::for_each_job`] takes the smaller), but no more than the
/// memory limit holds beside the exact solution (`truth_states` rows), each
/// run as large as the largest of the rules' learners
/// ([`learner_bytes`](asad::learn::learner_bytes)).
fn runs_at_once<D: Distance>(states: usize, rules: &[Rule], truth_states: usize, limit: u128) -> usize {
    let per_run = rules
        .iter()
        .map(|&r| asad::learn::learner_bytes::<D>(r, states))
        .max()
        .unwrap_or(0);
    let truth = asad::table::table_bytes::<D>(truth_states);
    match limit.saturating_sub(truth).checked_div(per_run) {
        Some(runs) => usize::try_from(runs).unwrap_or(usize::MAX).max(1),
        None => usize::MAX,
    }
}

/// Fraction exact at each checkpoint, averaged over runs. Checkpoints are
/// the same for every run; a run that stopped because it was exact counts
/// as exact afterwards (an exact table stays exact: entries only decrease and
/// never fall below the truth).
fn mean_curve(runs: &[UntilExact]) -> Vec<(f64, f64)> {
    let longest = runs.iter().map(|r| r.curve.len()).max().unwrap_or(0);
    (0..longest)
        .map(|i| {
            let steps = runs.iter().find_map(|r| r.curve.get(i)).map_or(0, |p| p.steps);
            let sum: f64 = runs
                .iter()
                .map(|r| match r.curve.get(i) {
                    Some(p) => p.eval.fraction_exact(),
                    None => r.curve.last().map_or(0.0, |p| p.eval.fraction_exact()),
                })
                .sum();
            (steps as f64, sum / runs.len() as f64)
        })
        .collect()
}

fn median_f64(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn summarise(rule: Rule, explorer: ExplorerKind, runs: &[UntilExact]) -> Row {
    let steps: Vec<Option<u64>> = runs.iter().map(|r| r.exact_at).collect();
    // Unfinished runs sort last, so the median is defined while at least
    // half of the seeds finished.
    let mut sorted: Vec<u64> = steps.iter().map(|s| s.unwrap_or(u64::MAX)).collect();
    sorted.sort_unstable();
    let median = Some(sorted[(sorted.len() - 1) / 2]).filter(|&m| m != u64::MAX);
    Row {
        rule: rule.name(),
        model_based: rule == Rule::Model,
        explorer: explorer.name(),
        median_steps_to_exact: median,
        steps_to_exact: steps,
        median_final_fraction_exact: median_f64(
            runs.iter()
                .map(|r| r.curve.last().map_or(0.0, |p| p.eval.fraction_exact()))
                .collect(),
        ),
        median_seconds: median_f64(runs.iter().map(|r| r.learn_seconds).collect()),
        median_us_per_step: median_f64(
            runs.iter()
                .map(|r| 1e6 * r.learn_seconds / r.steps as f64)
                .collect(),
        ),
    }
}

fn text(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({}): steps until the table is exact, checked at checkpoints 5% apart, {}, at most {}{}",
        r.world,
        count_text(r.states as u64, "state", "states"),
        count_text(r.seeds, "seed", "seeds"),
        count_text(r.max_steps, "step", "steps"),
        if r.consolidate { "" } else { ", no consolidation" }
    );
    let _ = writeln!(
        s,
        "{:<16} {:<12} {:>7} {:>12} {:>24} {:>10} {:>9}",
        "rule", "explorer", "exact", "median", "range", "time", "µs/step"
    );
    for row in &r.rows {
        let done: Vec<u64> = row.steps_to_exact.iter().flatten().copied().collect();
        let median = match row.median_steps_to_exact {
            Some(m) => m.to_string(),
            None => format!("> {}", r.max_steps),
        };
        let range = match (done.iter().min(), done.iter().max()) {
            (Some(lo), Some(hi)) => format!("{lo}–{hi}"),
            _ => format!("{:.1}% exact at end", 100.0 * row.median_final_fraction_exact),
        };
        let rule = if row.model_based {
            format!("{} (oracle)", row.rule)
        } else {
            row.rule.to_string()
        };
        // No step taken (--max-steps 0): no time per step to show.
        let per_step = if row.median_us_per_step.is_finite() {
            format!("{:.2}", row.median_us_per_step)
        } else {
            "no steps".to_string()
        };
        let _ = writeln!(
            s,
            "{:<16} {:<12} {:>7} {:>12} {:>24} {:>10} {:>9}",
            rule,
            row.explorer,
            format!("{}/{}", done.len(), r.seeds),
            median,
            range,
            duration_text(row.median_seconds),
            per_step
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_at_once_are_as_many_as_the_memory_limit_holds() {
        let truth = asad::table::table_bytes::<u16>(100);
        let run = asad::learn::learner_bytes::<u16>(Rule::Forward, 100);
        let at = |rules: &[Rule], limit| runs_at_once::<u16>(100, rules, 100, limit);
        assert_eq!(at(&[Rule::Forward], truth + 2 * run), 2);
        assert_eq!(at(&[Rule::Forward], truth + 2 * run - 1), 1);
        // The backward rules (the model rule among them) keep a mirror:
        // the largest learner of the rules sizes every run.
        let mirrored = asad::learn::learner_bytes::<u16>(Rule::Both, 100);
        assert!(mirrored > run);
        assert_eq!(at(&[Rule::Paper, Rule::Both], truth + 2 * mirrored), 2);
        assert_eq!(at(&[Rule::Paper, Rule::Both], truth + 2 * run), 1);
        assert_eq!(at(&[Rule::Forward, Rule::Model], truth + 2 * run), 1);
        // Even a limit that holds nothing runs one (the truth's own check
        // has already said whether it fits).
        assert_eq!(at(&[Rule::Forward], 0), 1);
        assert_eq!(at(&[Rule::Forward], u128::MAX), usize::MAX);
    }
}
