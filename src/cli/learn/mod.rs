//! `asad learn`: explore a world model-free and learn its table.

use std::cell::RefCell;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use asad::learn::Progress;
use asad::learn::{ExplorerKind, Rule};
use asad::table::{AnyTable, Table};
use asad::train::checkpoint::{self, AnyCheckpoint};
use asad::train::{self, Config, Outcome, Phase, ResumeOverrides, Session};
use asad::world::{self, analysis::distance_kind_for};
use asad::{Distance, DistanceKind, Model};
use indicatif::{ProgressBar, ProgressStyle};

mod report;

use report::{Ending, Walked, finish};

use super::{duration_text, memory_hint, rate_text, state_by_label};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(required_unless_present = "resume", help = super::WORLD_HELP, long_help = super::WORLD_LONG_HELP)]
    world: Option<String>,
    /// How the table is updated on each step: paper (the paper's rule
    /// exactly), bellman (plus the one-step backward Bellman backup), forward
    /// (plus the forward relaxation), both, or model (model-based oracle:
    /// stores every observed transition). [default: forward]
    #[arg(long, value_parser = parse_rule)]
    rule: Option<Rule>,
    /// How the next action is chosen: different (the paper's: not the last
    /// action taken here), random, least-tried, anneal, frontier (head for
    /// the nearest state with untried actions), or recent (frontier, then
    /// each state's least recently tried action: for worlds that change).
    /// [default: frontier]
    #[arg(long, value_parser = parse_explorer)]
    explore: Option<ExplorerKind>,
    /// A world that changes while it is explored: a change schedule (a TOML
    /// file, docs/changing-worlds.md) or random:K:SEED. The run notices the
    /// changes from what it observes, repairs the table and reports its
    /// detections; -o saves the table of the world as it is at the end,
    /// and checkpoints and --resume continue it bit for bit (no stopping
    /// rules, curve or --start).
    #[arg(long, value_name = "FILE|random:K:SEED", conflicts_with_all = ["resume", "compress", "until_exact", "until_stable", "curve", "start"])]
    changes: Option<String>,
    /// With --changes: a (state, action) that keeps leading to different
    /// places is an error instead of a warning.
    #[arg(long, requires = "changes")]
    strict: bool,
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
    /// Also write the learned table as a compressed first-move table
    /// (FILE.cpd, as `asad compress` writes it, atomically), straight from
    /// memory: `query` reads it.
    #[arg(long, value_name = "FILE.cpd")]
    compress: Option<PathBuf>,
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
        conflicts_with_all = ["world", "rule", "explore", "until_exact", "until_stable", "no_consolidate", "curve", "seed", "start"]
    )]
    resume: Option<PathBuf>,
    /// Use at most T threads for the parts of the run that split over the
    /// cores: consolidation, the exactness checks and the evaluation. The
    /// walk is one agent, so every result is the same for any T.
    /// [default: the number of cores]
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Let this run's checkpoints (--checkpoint, or the one an interrupt
    /// writes) replace a file that holds another run's checkpoint or a
    /// table. Without it such a run is refused before it starts.
    #[arg(long)]
    force: bool,
}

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
    Rule::from_name(name).ok_or_else(|| format!("unknown rule '{name}' (expected one of: {})", Rule::names()))
}

fn parse_explorer(name: &str) -> Result<ExplorerKind, String> {
    ExplorerKind::from_name(name).ok_or_else(|| {
        format!(
            "unknown explorer '{name}' (expected one of: {})",
            ExplorerKind::names()
        )
    })
}

/// The arguments, checked and turned into library types.
struct Plan {
    loaded: world::LoadedWorld,
    config: Config,
    kind: DistanceKind,
    json: bool,
    /// The checkpoint this run continues, and its file.
    resume: Option<(AnyCheckpoint, PathBuf)>,
    /// Threads of the parts that split over the cores.
    threads: usize,
    /// Where to write the compressed first-move table.
    compress: Option<PathBuf>,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    super::clash::Files::default()
        .world("world file", args.world.as_deref())
        .input("change schedule", args.changes.as_deref().map(Path::new))
        .input("checkpoint", args.resume.as_deref())
        .output("-o", args.output.as_deref())
        .output("--compress", args.compress.as_deref())
        .output("--checkpoint", args.checkpoint.as_deref())
        .output("--curve", args.curve.as_deref())
        .continuing("checkpoint", "--checkpoint")
        .check()?;
    if let (Some(changes), Some(world)) = (&args.changes, &args.world) {
        let rule = args.rule.unwrap_or(asad::train::DEFAULT_RULE);
        return super::live::learn_changes(
            super::live::LearnChanges {
                world,
                changes,
                rule,
                explorer: args.explore.unwrap_or(asad::train::DEFAULT_EXPLORER),
                consolidate: !args.no_consolidate && asad::train::default_consolidation(rule),
                seed: args.seed.unwrap_or(asad::train::DEFAULT_SEED),
                steps: args.steps.unwrap_or(asad::train::DEFAULT_STEPS),
                strict: args.strict,
                json: args.json,
                files: super::live::FileArgs {
                    output: args.output,
                    checkpoint: args.checkpoint,
                    checkpoint_every: args.checkpoint_every,
                    checkpoint_secs: args.checkpoint_secs,
                    force: args.force,
                },
            },
            limit,
        );
    }
    if let Some(path) = &args.resume
        && asad::train::changing::is_life_checkpoint(path)
    {
        let files = super::live::FileArgs {
            output: args.output,
            checkpoint: args.checkpoint,
            checkpoint_every: args.checkpoint_every,
            checkpoint_secs: args.checkpoint_secs,
            force: args.force,
        };
        return super::live::resume(path, args.steps, files, args.json, limit);
    }
    let plan = match &args.resume {
        Some(path) => resume_plan(path.clone(), args, limit)?,
        None => validate(args, limit)?,
    };
    asad::threads::set_max_threads(plan.threads);
    asad::with_distance!(plan.kind, D => learn_as::<D>(plan))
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
        check_file(
            c,
            "--checkpoint takes the path of the checkpoint file to write",
            "save checkpoints",
        )
        .context("--checkpoint")?;
    }
    if let Some(c) = &args.curve {
        check_file(
            c,
            "--curve takes the path of the CSV file to write",
            "save the curve",
        )
        .context("--curve")?;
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
    if let Some(out) = &args.compress {
        super::compress::check_output(out).context("--compress")?;
    }
    let kind = distance_kind_for(w);
    let mut config = Config::new(args.rule, limit);
    let truth = args.curve.is_some();
    train::check_memory(w, kind, config.rule, limit, truth).map_err(memory_hint)?;
    let threads = threads_of(&args)?;
    if let Some(explorer) = args.explore {
        config.explorer = explorer;
    }
    if let Some(steps) = args.steps {
        config.steps = steps;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(secs) = args.checkpoint_secs {
        config.checkpoint_secs = secs;
    }
    config.consolidate &= !args.no_consolidate;
    config.until_exact = args.until_exact;
    config.until_stable = args.until_stable;
    config.curve = args.curve;
    config.start = start;
    config.output = args.output;
    config.checkpoint = args.checkpoint;
    config.checkpoint_every = args.checkpoint_every;
    config.overwrite = args.force;
    if let Some(note) = too_few_steps_to_be_exact(&config, w) {
        eprintln!("note: {note}");
    }
    Ok(Plan {
        loaded,
        config,
        kind,
        json: args.json,
        resume: None,
        threads,
        compress: args.compress,
    })
}

/// Said before a run that asks for an exact table with fewer steps than the
/// world has (state, action) pairs: consolidation makes a table exact once
/// every pair the walk can reach has been tried, a step tries one, and on
/// all but the smallest worlds the rules alone never get there first. The
/// run goes on as asked (the pairs reachable from its start may be fewer);
/// the note saves waiting for the report to say "raise --steps".
fn too_few_steps_to_be_exact(config: &Config, w: &dyn asad::Model) -> Option<String> {
    let pairs = (w.state_count() as u64).saturating_mul(w.action_count() as u64);
    (config.until_exact && config.consolidate && config.steps < pairs).then(|| {
        format!(
            "--until-exact with --steps {}: the table becomes exact (by consolidation) once the walk has tried each of up to {pairs} (state, action) pairs, a step trying one; this run will likely stop at the step limit (raise --steps)",
            config.steps
        )
    })
}

/// The threads a run uses: `--threads`, or every core.
fn threads_of(args: &Args) -> Result<usize> {
    match args.threads {
        Some(0) => bail!("--threads 0: expected a number of threads, 1 or more"),
        Some(t) => Ok(t),
        None => Ok(asad::threads::cores()),
    }
}

/// The plan of a run resumed from a checkpoint: everything from the file,
/// except what the command line may change (total steps, output, JSON,
/// checkpoint file and cadence).
fn resume_plan(path: PathBuf, args: Args, limit: u128) -> Result<Plan> {
    check_checkpoint_args(&args)?;
    let threads = threads_of(&args)?;
    if let Some(out) = &args.compress {
        super::compress::check_output(out).context("--compress")?;
    }
    let compress = args.compress.clone();
    let (ckpt, world) = checkpoint::load(&path, limit).map_err(memory_hint)?;
    let overrides = ResumeOverrides {
        steps: args.steps,
        output: args.output,
        checkpoint: args.checkpoint,
        checkpoint_every: args.checkpoint_every,
        checkpoint_secs: args.checkpoint_secs,
    };
    let mut config = train::resume_config(&ckpt, &path, overrides, limit)?;
    config.overwrite = args.force;
    if let Some(out) = &config.output {
        check_output(out)?;
    }
    let kind = ckpt.meta().distance;
    let truth = config.needs_truth();
    train::check_memory(&*world, kind, config.rule, limit, truth).map_err(memory_hint)?;
    Ok(Plan {
        loaded: world::LoadedWorld {
            world,
            source: ckpt.meta().world.clone(),
        },
        config,
        kind,
        json: args.json,
        resume: Some((ckpt, path)),
        threads,
        compress,
    })
}

/// Writes the finished result of a long command (a solved or compressed
/// table) with `save` to `path`; when `path` will not take it (its
/// directory gone, the disk full), writes it where
/// [`asad::train::rescue`] can and fails saying where, as `learn` does: a
/// finished result is never lost.
pub(super) fn save_or_rescue<T>(
    what: &'static str,
    path: &Path,
    save: impl FnMut(&Path) -> asad::Result<T>,
) -> Result<T> {
    let mut unsaved = Vec::new();
    save_or_note(what, path, save, &mut unsaved).ok_or_else(|| report::unsaved_error(&unsaved))
}

/// [`save_or_rescue`] for one of several outputs: a failure, rescued, is
/// added to `unsaved` (for [`report::unsaved_error`] once every output is tried),
/// so that one output that fails keeps no other from being written.
pub(super) fn save_or_note<T>(
    what: &'static str,
    path: &Path,
    mut save: impl FnMut(&Path) -> asad::Result<T>,
    unsaved: &mut Vec<asad::train::Unsaved>,
) -> Option<T> {
    match save(path) {
        Ok(v) => Some(v),
        Err(error) => {
            let rescued = asad::train::rescue(path, |p| save(p).map(|_| ()));
            unsaved.push(asad::train::Unsaved {
                what,
                path: path.to_path_buf(),
                error,
                rescued,
            });
            None
        }
    }
}

pub(super) use report::output_or_unsaved;

/// Fails early, before any learning, when the table could not be saved.
pub(super) fn check_output(out: &Path) -> Result<()> {
    check_file(
        out,
        "-o takes the path of the table file to write",
        "save the table",
    )
}

/// Fails early, before any long work, when file `out` could not be written:
/// `usage` says what the option takes when `out` is a directory, `doing`
/// what a missing directory would prevent. Then a temporary file is created
/// in the target's directory and removed
/// ([`asad::atomic_file::check_writable`]), which also refuses devices,
/// FIFOs and sockets.
pub(super) fn check_file(out: &Path, usage: &str, doing: &str) -> Result<()> {
    if out.is_dir() {
        bail!("{}: is a directory; {usage}", out.display());
    }
    let parent = super::clash::directory_of(out);
    if !parent.is_dir() {
        let why = if parent.exists() {
            format!("{} is not a directory", parent.display())
        } else {
            format!("directory {} does not exist", parent.display())
        };
        bail!("{}: cannot {doing} there: {why}", out.display());
    }
    asad::atomic_file::check_writable(out)?;
    Ok(())
}

/// The signal that asked the run to stop (0: none yet). SIGINT and SIGTERM
/// set it; a second one ends the process at once with 128 + its number
/// (every checkpoint is written atomically, so the last one survives).
pub(super) fn stop_on_signals() -> Arc<AtomicUsize> {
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

pub(super) fn signal_name(sig: usize) -> &'static str {
    match sig as i32 {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// One run of a single learner: a [`Session`], with a progress bar on a
/// terminal and SIGINT/SIGTERM saving a checkpoint.
fn learn_as<D: Distance>(mut plan: Plan) -> Result<String>
where
    Table<D>: Into<AnyTable>,
{
    let w: &dyn Model = &*plan.loaded.world;
    let source = plan.loaded.source.clone();
    let config = plan.config.clone();
    let session = match plan.resume.take() {
        Some((any, path)) => {
            let c = any
                .into_typed::<D>()
                .with_context(|| format!("{}: distance type changed while loading", path.display()))?;
            Session::resume(w, source, c, &path, config)
        }
        None => Session::new(w, source, config),
    }
    .map_err(memory_hint)?;
    let stop = stop_on_signals();
    let status = RefCell::new(Status::new(plan.config.steps));
    let outcome = session
        .stop_on(Arc::clone(&stop))
        .on_phase(|p| status.borrow_mut().phase(&phase_text(p)))
        .run(|p| status.borrow_mut().tick(p));
    match outcome.map_err(memory_hint)? {
        Outcome::Finished(mut done) => {
            let mut walked = Walked::from(&done);
            walked.unsaved = std::mem::take(&mut done.unsaved);
            let ending = Ending {
                status: &|text| status.borrow_mut().phase(text),
                stop: &stop,
            };
            let out = finish(&plan, done.table, walked, (done.evaluation, done.truth), &ending);
            status.into_inner().clear();
            out
        }
        Outcome::Interrupted(i) => {
            status.into_inner().clear();
            let message = match i.checkpoint {
                Some((path, bytes)) => format!(
                    "interrupted by {} at step {} of {}: checkpoint saved to {} ({bytes} bytes)\nresume with: asad learn --resume {}",
                    signal_name(i.reason),
                    i.steps,
                    plan.config.steps,
                    path.display(),
                    path.display()
                ),
                // Stopped while computing the exact solution, before the first step.
                None => format!(
                    "interrupted by {} before the walk began: nothing was learned, nothing saved",
                    signal_name(i.reason)
                ),
            };
            Err(Interrupted {
                code: 128 + i.reason as u8,
                message,
            }
            .into())
        }
    }
}

/// What a phase after (or between) walks shows on the progress bar.
fn phase_text(p: Phase) -> String {
    match p {
        Phase::GroundTruth => "computing the exact solution".to_string(),
        Phase::Checking(step) => format!("checking the table against the exact solution at step {step}"),
        Phase::FinalCheckpoint => "writing the final checkpoint".to_string(),
        Phase::Curve => "writing the learning curve".to_string(),
        _ => "working".to_string(),
    }
}

/// The progress bar of a run on a terminal: shown once the run has taken
/// half a second, fitted to the terminal's width, with a rate (and an
/// estimate of the time left) only once a second of walking has measured
/// it, and the phases after the walk instead of a frozen last tick.
struct Status {
    interactive: bool,
    began: Instant,
    total: u64,
    bar: Option<ProgressBar>,
    /// When and at which step the first tick came: rates count from there.
    first: Option<(Instant, u64)>,
}

impl Status {
    fn new(total: u64) -> Self {
        Status {
            interactive: std::io::stderr().is_terminal(),
            began: Instant::now(),
            total,
            bar: None,
            first: None,
        }
    }

    /// The bar, once it is due (short runs get none: it would only flicker).
    fn bar(&mut self) -> Option<&ProgressBar> {
        if self.bar.is_none() && self.interactive && self.began.elapsed() > Duration::from_millis(500) {
            self.bar = Some(progress_bar(self.total));
        }
        self.bar.as_ref()
    }

    fn tick(&mut self, p: &Progress) {
        let (t0, s0) = *self.first.get_or_insert((Instant::now(), p.steps));
        let total = self.total;
        let Some(bar) = self.bar() else { return };
        bar.set_position(p.steps);
        let rate = rate_part(
            t0.elapsed().as_secs_f64(),
            p.steps - s0,
            total.saturating_sub(p.steps),
        );
        bar.set_message(format!(
            "{rate}{} states, {:.1}% of actions tried, {} steps since the table last improved",
            p.states,
            100.0 * p.fraction_tried,
            p.steps_since_improvement
        ));
    }

    fn phase(&mut self, text: &str) {
        if let Some(bar) = self.bar() {
            bar.set_message(format!("{text}…"));
        }
    }

    fn clear(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}

/// The rate and the time left, once `walked` steps in `secs` seconds
/// measure them (a second at least); empty before.
fn rate_part(secs: f64, walked: u64, left: u64) -> String {
    if secs < 1.0 || walked == 0 {
        return String::new();
    }
    let per_sec = walked as f64 / secs;
    format!(
        "{} steps/s, {} left; ",
        rate_text(per_sec),
        duration_text(left as f64 / per_sec)
    )
}

/// "step" or "steps".
fn unit(n: u64) -> &'static str {
    if n == 1 { "step" } else { "steps" }
}

fn progress_bar(len: u64) -> ProgressBar {
    let unit = unit(len);
    let style = ProgressStyle::with_template(&format!(
        "{{elapsed_precise}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} {{wide_msg}}"
    ))
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    let bar = ProgressBar::new(len);
    bar.set_style(style);
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_rate_before_a_second_of_walking_and_one_step_is_singular() {
        assert_eq!(rate_part(0.001, 4096, 100_000), "");
        assert_eq!(rate_part(2.0, 0, 100_000), "");
        assert_eq!(rate_part(2.0, 20_000, 40_000), "10.0 k steps/s, 4.00 s left; ");
        assert_eq!((unit(1), unit(0), unit(2)), ("step", "steps", "steps"));
    }
}
