//! Every subcommand with boundary values (0, 1 and the largest `u64`, or a
//! huge number) of every numeric option and of the numbers inside world
//! specs: no case panics (exit 0, 1 or 2, never 101; no "panicked" on
//! standard error), and each ends within a time bound. None is ignored:
//! a case that panics is a defect to fix, not to set aside.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common::{asad_command, ok_in};

/// The largest `u64` (and `usize` on 64-bit machines).
const MAX: &str = "18446744073709551615";

/// The boundary values of an integer option.
const VALUES: [&str; 3] = ["0", "1", MAX];

/// How long one case may run.
const BOUND: Duration = Duration::from_secs(60);

/// Runs `asad args` in `dir` and checks that it ends within [`BOUND`] with
/// exit status 0, 1 or 2 and without a panic.
fn no_panic(dir: &Path, args: &[&str]) {
    let t0 = Instant::now();
    let mut child = asad_command()
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read stderr on a thread, so that a full pipe cannot stall the child.
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut err = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut err);
        err
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > BOUND {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("asad {args:?} ran longer than {BOUND:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let err = reader.join().unwrap();
    assert!(!err.contains("panicked"), "asad {args:?} panicked:\n{err}");
    assert!(
        matches!(status.code(), Some(0..=2)),
        "asad {args:?} exited with {status:?}:\n{err}"
    );
}

/// Each case once for every value in `values`, `{}` in the arguments
/// replaced by the value.
fn each(dir: &Path, values: &[&str], args: &[&str]) {
    for v in values {
        let args: Vec<String> = args.iter().map(|a| a.replace("{}", v)).collect();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        no_panic(dir, &args);
    }
}

/// A directory with a table file `t.tbl` of the paper graph.
fn with_table() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    ok_in(dir.path(), &["solve", "paper-graph", "-o", "t.tbl"]);
    dir
}

#[test]
fn learn_numeric_options() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // --steps 0 is ignored below; a huge step count ends by its stopping rule.
    each(
        d,
        &["1", MAX],
        &["learn", "paper-graph", "--steps", "{}", "--until-exact"],
    );
    each(d, &["1"], &["learn", "paper-graph", "--steps", "{}"]);
    each(
        d,
        &VALUES,
        &["learn", "paper-graph", "--steps", "3000", "--until-stable", "{}"],
    );
    each(
        d,
        &VALUES,
        &["learn", "paper-graph", "--steps", "100", "--seed", "{}"],
    );
    each(
        d,
        &VALUES,
        &["learn", "paper-graph", "--steps", "100", "--memory-limit", "{}"],
    );
    each(
        d,
        &VALUES,
        &["learn", "paper-graph", "--steps", "100", "--threads", "{}"],
    );
    each(
        d,
        &VALUES,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "100",
            "--checkpoint",
            "c.ckpt",
            "--checkpoint-every",
            "{}",
        ],
    );
    each(
        d,
        &["0", "1", "0.001", "inf", "NaN"],
        &[
            "learn",
            "paper-graph",
            "--steps",
            "100",
            "--checkpoint",
            "s.ckpt",
            "--checkpoint-secs",
            "{}",
        ],
    );
}

#[test]
fn learn_resume_numeric_options() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "5000",
            "--until-exact",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    // (The run stops when exact, so a huge new total ends too.)
    each(
        d,
        &VALUES,
        &[
            "learn",
            "--resume",
            "c.ckpt",
            "--steps",
            "{}",
            "--checkpoint",
            "r.ckpt",
        ],
    );
    each(
        d,
        &VALUES,
        &[
            "learn",
            "--resume",
            "c.ckpt",
            "--memory-limit",
            "{}",
            "--checkpoint",
            "r.ckpt",
        ],
    );
}

#[test]
fn learn_with_zero_steps() {
    let dir = tempfile::tempdir().unwrap();
    no_panic(dir.path(), &["learn", "paper-graph", "--steps", "0"]);
    no_panic(
        dir.path(),
        &["learn", "paper-graph", "--rule", "model", "--steps", "0"],
    );
}

#[test]
fn learn_with_huge_checkpoint_secs() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["learn", "paper-graph", "--steps", "100", "--checkpoint", "c.ckpt"];
    for secs in [MAX, "1e308"] {
        let mut a = args.to_vec();
        a.extend(["--checkpoint-secs", secs]);
        no_panic(dir.path(), &a);
    }
}

#[test]
fn a_model_learner_with_no_steps_refreshes_its_empty_table() {
    // Was a panic in src/baseline/bfs.rs (chunk size must be non-zero), where
    // `learn --rule model --steps 0` refreshed a learner that had seen
    // nothing. (The command still panics later, in its report: see
    // `learn_with_zero_steps`.)
    let mut learner = asad::learn::Learner::<u16>::new(asad::learn::Rule::Model, 2);
    learner.refresh();
    assert!(learner.table().is_empty());
}

#[test]
fn query_eval_export_and_render_of_a_table() {
    let dir = with_table();
    let d = dir.path();
    each(d, &VALUES, &["query", "t.tbl", "A", "E", "--memory-limit", "{}"]);
    each(d, &VALUES, &["eval", "t.tbl", "--memory-limit", "{}"]);
    each(
        d,
        &VALUES,
        &["export", "t.tbl", "-o", "npy", "--memory-limit", "{}"],
    );
    each(
        d,
        &VALUES,
        &["render", "t.tbl", "-o", "t.png", "--memory-limit", "{}"],
    );
    each(d, &VALUES, &["render", "t.tbl", "-o", "s.png", "--size", "{}"]);
}

#[test]
fn solve_world_and_render_of_a_world() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    each(d, &VALUES, &["solve", "paper-graph", "--memory-limit", "{}"]);
    each(
        d,
        &VALUES,
        &[
            "solve",
            "paper-graph",
            "--method",
            "floyd-warshall",
            "--memory-limit",
            "{}",
        ],
    );
    each(d, &VALUES, &["world", "paper-graph", "--memory-limit", "{}"]);
    each(
        d,
        &VALUES,
        &["render", "paper-graph", "-o", "g.png", "--size", "{}"],
    );
    each(
        d,
        &VALUES,
        &["render", "grid:4x4:0", "-o", "g.png", "--size", "{}"],
    );
}

#[test]
fn numbers_inside_world_specs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for spec in [
        "grid:{}x{}",
        "grid:{}x1",
        "grid:1x{}",
        "grid:3x3:0:{}",
        "paper-arm:{}",
    ] {
        each(d, &VALUES, &["world", spec]);
        each(d, &VALUES, &["solve", spec]);
        each(d, &VALUES, &["learn", spec, "--steps", "10"]);
    }
}

#[test]
fn compare_numeric_options() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "compare",
        "paper-graph",
        "--rules",
        "bellman",
        "--explore",
        "random",
    ];
    let with = |extra: &[&'static str]| [&base[..], extra].concat();
    each(d, &["0", "1"], &with(&["--seeds", "{}", "--max-steps", "1000"]));
    each(d, &VALUES, &with(&["--seeds", "1", "--max-steps", "{}"]));
    each(
        d,
        &VALUES,
        &with(&["--seeds", "1", "--max-steps", "100", "--memory-limit", "{}"]),
    );
}

/// A rule or explorer named twice would run, and report, the same runs
/// twice (and a table of them would list one row twice).
#[test]
fn compare_refuses_a_rule_or_explorer_given_twice() {
    let err = crate::common::fails(&["compare", "paper-graph", "--rules", "paper,bellman,paper"]);
    assert!(err.contains("rule 'paper' is given twice in --rules"), "{err}");
    let err = crate::common::fails(&["compare", "paper-graph", "--explore", "random,random"]);
    assert!(
        err.contains("explorer 'random' is given twice in --explore"),
        "{err}"
    );
}

#[test]
fn compare_with_a_huge_seed_count() {
    let dir = tempfile::tempdir().unwrap();
    no_panic(
        dir.path(),
        &[
            "compare",
            "paper-graph",
            "--rules",
            "bellman",
            "--explore",
            "random",
            "--seeds",
            MAX,
            "--max-steps",
            "10",
        ],
    );
}
