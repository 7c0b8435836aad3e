//! What several suites share: the paper's tables, the test data files,
//! running the `asad` binary, and building or training a learner.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::{Distance, Model, SeededRng, World, world};
use rand::SeedableRng;

// ---- the paper's graph world (Figure 1) ----

/// The paper graph's states, in the order of Tables 3 and 4.
pub const LABELS: [&str; 5] = ["A", "B", "C", "D", "E"];

/// Table 3 of the paper: rows are sources, columns goals.
pub const TABLE3: [[u16; 5]; 5] = [
    [1, 4, 3, 2, 1],
    [1, 1, 4, 3, 2],
    [2, 1, 3, 2, 1],
    [3, 2, 1, 2, 1],
    [4, 3, 2, 1, 1],
];

/// Table 4 of the paper: best action labels.
pub const TABLE4: [[&str; 5]; 5] = [
    ["1", "2", "2", "2", "2"],
    ["1", "2", "1", "1", "1"],
    ["1", "1", "2", "2", "2"],
    ["1", "1", "1", "2", "2"],
    ["1", "1", "1", "1", "2"],
];

/// The built-in `paper-graph` world.
pub fn paper_graph() -> Box<dyn Model + Send + Sync> {
    world::load("paper-graph").unwrap().world
}

// ---- test data (tests/data/), by absolute path, whatever the cwd ----

/// A Moving AI map (see tests/data/README.md).
pub const ARENA_MAP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/arena.map");
/// The benchmark scenarios of [`ARENA_MAP`].
pub const ARENA_SCEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/arena.map.scen");

// ---- the binary ----

/// The `asad` binary, stdin closed; for tests that set more (a working
/// directory, pipes) or spawn, signal and kill the child themselves.
pub fn asad_command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_asad"));
    c.stdin(Stdio::null());
    c
}

/// Runs `asad args` in the test's working directory (the package root).
pub fn asad(args: &[&str]) -> Output {
    asad_command().args(args).output().expect("the asad binary runs")
}

/// Runs `asad args` in `dir`, where relative file names then point.
pub fn asad_in(dir: &Path, args: &[&str]) -> Output {
    asad_command()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the asad binary runs")
}

/// What the run printed on stdout (which must be UTF-8).
pub fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// What the run printed on stderr (which must be UTF-8).
pub fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// Runs asad, expects success, returns stdout.
pub fn ok(args: &[&str]) -> String {
    expect_success(args, asad(args))
}

/// [`ok`] in `dir`.
pub fn ok_in(dir: &Path, args: &[&str]) -> String {
    expect_success(args, asad_in(dir, args))
}

fn expect_success(args: &[&str], o: Output) -> String {
    assert!(
        o.status.success(),
        "asad {args:?} failed ({:?}):\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    stdout(&o)
}

/// Runs asad, expects exit status 1 with a clean message (no panic, it
/// begins `error: `, nothing on stdout); returns stderr.
pub fn fails(args: &[&str]) -> String {
    expect_clean_error(args, asad(args))
}

/// [`fails`] in `dir`.
pub fn fails_in(dir: &Path, args: &[&str]) -> String {
    expect_clean_error(args, asad_in(dir, args))
}

fn expect_clean_error(args: &[&str], o: Output) -> String {
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "asad {args:?}: stdout {}\nstderr {err}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!err.contains("panicked"), "asad {args:?} panicked:\n{err}");
    assert!(err.starts_with("error: "), "asad {args:?}: {err}");
    assert!(
        o.stdout.is_empty(),
        "asad {args:?} printed on failure: {}",
        stdout(&o)
    );
    err
}

// ---- files ----

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes `text` to `dir/name`; returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A table file's or checkpoint's bytes with the trailing CRC recomputed
/// after an edit, so that the checks behind the CRC are what gets tested.
/// (Shorter than a CRC: returned as it is.)
pub fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    if b.len() >= 4 {
        let end = b.len() - 4;
        let crc = crc32fast::hash(&b[..end]);
        b[end..].copy_from_slice(&crc.to_le_bytes());
    }
    b
}

// ---- learners ----

/// `learner` after `steps` steps of a fresh `explorer` drawing from seed
/// `seed`, as `learn::run` walks them (from the world's start state unless
/// an episode has begun).
pub fn trained<D: Distance, W: World + ?Sized>(
    w: &W,
    mut learner: Learner<D>,
    explorer: ExplorerKind,
    seed: u64,
    steps: u64,
) -> Learner<D> {
    let mut rng = SeededRng::seed_from_u64(seed);
    learn::run(w, &mut learner, &mut *explorer.build(), &mut rng, steps, |_| {}).unwrap();
    learner
}

/// A fresh `rule` learner after `steps` steps of `explorer` from `seed`.
pub fn learned<D: Distance, W: World + ?Sized>(
    w: &W,
    rule: Rule,
    explorer: ExplorerKind,
    seed: u64,
    steps: u64,
) -> Learner<D> {
    trained(w, Learner::new(rule, w.action_count()), explorer, seed, steps)
}
