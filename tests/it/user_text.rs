//! The words a user reads: every command that takes a world lists every
//! world spec form in its help; the exact search is named for what it is
//! (BFS on unit costs, Dijkstra otherwise); counts of one are singular;
//! `compare` prints no NaN and says where its files went; `export` warns
//! about a table that cannot belong to its world.

use std::path::Path;

use crate::common::{ARENA_MAP, asad, fails, ok, reseal, s, stderr, stdout, write};

/// The spec forms of docs/worlds.md, as the help texts write them.
const FORMS: [&str; 7] = [
    "paper-graph",
    "paper-arm[:R]",
    "grid:WxH[:DENSITY[:SEED]][:wrap]",
    "PATH.map:8",
    "PATH.map:4",
    "PATH.toml",
    "graph file",
];

/// "Defaults must agree everywhere": a world learned by `learn`, `live`
/// or `serve` (and Python, `python/tests/test_learn.py`) without `--seed`
/// walks from the same seed.
#[test]
fn every_command_that_learns_has_the_same_default_seed() {
    let want = asad::train::DEFAULT_SEED;
    for command in ["learn", "live", "serve"] {
        let long = ok(&[command, "--help"]);
        let section = long
            .split("\n      --")
            .find(|option| option.starts_with("seed <SEED>"))
            .unwrap_or_else(|| panic!("`asad {command} --help` has no --seed:\n{long}"));
        assert!(
            section.contains(&format!("[default: {want}]")),
            "`asad {command} --help`: {section}"
        );
    }
    let report: serde_json::Value = serde_json::from_str(&ok(&["learn", "paper-graph", "--json"])).unwrap();
    assert_eq!(report["seed"], want);
}

/// The section of `asad COMMAND --help` on `--OPTION`.
fn help_section(command: &str, option: &str) -> String {
    let long = ok(&[command, "--help"]);
    long.split("\n      --")
        .find(|o| o.starts_with(option) && o[option.len()..].starts_with([' ', '\n']))
        .unwrap_or_else(|| panic!("`asad {command} --help` has no --{option}:\n{long}"))
        .to_string()
}

/// Every default that `learn` and `live` state in `--help` is the
/// library's (`asad::train`), whether clap prints it or the text says it.
#[test]
fn the_help_states_the_librarys_defaults() {
    use asad::train::{DEFAULT_CHECKPOINT_SECS, DEFAULT_EXPLORER, DEFAULT_RULE, DEFAULT_STEPS};
    let life_steps = asad::train::changing::DEFAULT_LIFE_STEPS;
    for (command, option, want) in [
        ("learn", "rule", DEFAULT_RULE.name().to_string()),
        ("learn", "explore", DEFAULT_EXPLORER.name().to_string()),
        ("learn", "steps", DEFAULT_STEPS.to_string()),
        ("learn", "checkpoint-secs", DEFAULT_CHECKPOINT_SECS.to_string()),
        ("live", "rule", DEFAULT_RULE.name().to_string()),
        ("live", "explore", DEFAULT_EXPLORER.name().to_string()),
        ("live", "steps", life_steps.to_string()),
        ("live", "checkpoint-secs", DEFAULT_CHECKPOINT_SECS.to_string()),
    ] {
        let section = help_section(command, option);
        let flat = section.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(
            flat.contains(&format!("[default: {want}]")),
            "`asad {command} --help`: {section}"
        );
    }
    // And the runs: learn reports its rule, explorer and steps.
    let report: serde_json::Value = serde_json::from_str(&ok(&["learn", "paper-graph", "--json"])).unwrap();
    assert_eq!(report["rule"], DEFAULT_RULE.name());
    assert_eq!(report["explorer"], DEFAULT_EXPLORER.name());
    assert_eq!(report["max_steps"], DEFAULT_STEPS);
}

/// `live` and `learn --changes` consolidate for the rules that `learn`
/// does (`asad::train::default_consolidation`): not the paper's, and not
/// the model-based oracle's (`live --rule model` consolidated).
#[test]
fn a_life_consolidates_by_the_rule_as_learn_does() {
    let dir = tempfile::tempdir().unwrap();
    let changes = format!("{}/examples/changes-graph.toml", env!("CARGO_MANIFEST_DIR"));
    for rule in ["paper", "bellman", "forward", "both", "model"] {
        let want = asad::train::default_consolidation(asad::learn::Rule::from_name(rule).unwrap());
        for command in ["live", "learn"] {
            let ckpt = dir.path().join(format!("{command}-{rule}.ckpt"));
            let mut args = vec![command, "paper-graph", "--changes", &changes, "--rule", rule];
            args.extend(["--steps", "3000", "--checkpoint", ckpt.to_str().unwrap()]);
            if command == "live" {
                args.extend(["--warmup", "500"]);
            }
            ok(&args);
            let life = asad::train::changing::load_life(&ckpt, 1 << 30).unwrap();
            assert_eq!(life.config.consolidate, want, "asad {command} --rule {rule}");
        }
    }
}

/// Every command that refuses a table over `--memory-limit` says how to
/// raise it, as docs/long-runs.md quotes the message (`live`, `export` and
/// `serve` did not).
#[test]
fn every_refusal_over_the_memory_limit_names_the_option() {
    let dir = tempfile::tempdir().unwrap();
    // 1024 states: 3 MiB of u16 table, over a limit of 1 MiB.
    let world = "grid:32x32:0:1";
    let table = dir.path().join("t.tbl");
    ok(&["solve", world, "-o", s(&table)]);
    let npy = dir.path().join("npy");
    for args in [
        vec!["learn", world],
        vec!["solve", world],
        vec!["eval", s(&table)],
        vec!["export", s(&table), "-o", s(&npy)],
        vec!["live", world, "--changes", "random:1:1"],
        vec!["learn", world, "--changes", "random:1:1"],
        vec!["serve", world, "--port", "0"],
    ] {
        let mut with_limit = vec!["--memory-limit", "1"];
        with_limit.extend(&args);
        let err = fails(&with_limit);
        assert!(
            err.contains("more than the limit of 1048576 bytes")
                && err.contains("(raise --memory-limit MIB if the machine has the memory)"),
            "asad {}: {err}",
            args.join(" ")
        );
    }
}

#[test]
fn every_command_that_takes_a_world_lists_every_spec_form() {
    for command in ["learn", "solve", "world", "compare", "render"] {
        let long = ok(&[command, "--help"]);
        for form in FORMS {
            assert!(
                long.contains(form),
                "`asad {command} --help` lacks {form}:\n{long}"
            );
        }
        // The short help names them too, if more briefly.
        let short = ok(&[command, "-h"]);
        for form in ["paper-graph", "paper-arm[:R]", "grid:WxH[:DENSITY[:SEED]][:wrap]"] {
            assert!(short.contains(form), "`asad {command} -h` lacks {form}:\n{short}");
        }
        assert!(
            short.contains("PATH.map[:4|:8]") && short.contains("PATH.toml") && short.contains("graph file"),
            "`asad {command} -h`:\n{short}"
        );
    }
}

#[test]
fn the_exact_search_is_named_for_what_it_runs() {
    // Octile maps have √2 diagonals: Dijkstra.
    let out = ok(&["learn", ARENA_MAP, "--steps", "2000"]);
    assert!(
        out.contains("\nagainst the exact solution (Dijkstra over the world's model):\n"),
        "{out}"
    );
    let out = ok(&["solve", ARENA_MAP]);
    assert!(out.contains(" solved by dijkstra in "), "{out}");
    // Unit costs: BFS, as before.
    let map4 = format!("{ARENA_MAP}:4");
    let out = ok(&["solve", &map4]);
    assert!(out.contains(" solved by bfs in "), "{out}");
    let out = ok(&["learn", "paper-graph", "--steps", "200"]);
    assert!(
        out.contains("\nagainst the exact solution (BFS over the world's model):\n"),
        "{out}"
    );
    // Floyd–Warshall is Floyd–Warshall whatever the costs.
    let out = ok(&["solve", ARENA_MAP, "--method", "floyd-warshall"]);
    assert!(out.contains(" solved by floyd-warshall in "), "{out}");
    // The JSON keeps the method's name.
    let json = ok(&["solve", ARENA_MAP, "--json"]);
    assert!(json.contains("\"method\":\"bfs\""), "{json}");
}

#[test]
fn an_exact_float_table_has_no_negative_zero_excess() {
    let out = ok(&["learn", ARENA_MAP, "--until-exact", "--steps", "3000000"]);
    assert!(out.contains("\n  mean excess     0 (learned minus true"), "{out}");
    assert!(!out.contains("-0"), "{out}");
    // Learned left to right, (0.3 + 0.2) + 0.1 is an ulp below the truth's
    // 0.3 + (0.2 + 0.1): the same distance, and no excess (the JSON said
    // -6.9e-18 for a table exact in all 16 pairs; `eval` too).
    let dir = tempfile::tempdir().unwrap();
    let ring = write(
        dir.path(),
        "ring.txt",
        "a go b 0.3\nb go c 0.2\nc go d 0.1\nd go a 1\n",
    );
    let table = dir.path().join("ring.tbl");
    let args = [
        "learn",
        s(&ring),
        "--until-exact",
        "--no-consolidate",
        "--json",
        "-o",
        s(&table),
    ];
    for out in [ok(&args), ok(&["eval", s(&table), "--json"])] {
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["evaluation"]["pairs_exact"], 16, "{out}");
        assert_eq!(v["evaluation"]["mean_excess"].as_f64(), Some(0.0), "{out}");
    }
}

#[test]
fn counts_of_one_are_singular() {
    let dir = tempfile::tempdir().unwrap();
    let one = write(dir.path(), "one.txt", "A stay A\n");
    let out = ok(&["solve", s(&one)]);
    assert!(
        out.contains("one.txt: 1 state, 1 action, solved by bfs in "),
        "{out}"
    );
    let out = ok(&[
        "compare",
        s(&one),
        "--seeds",
        "1",
        "--max-steps",
        "1",
        "--rules",
        "bellman",
    ]);
    assert!(
        out.starts_with(&format!(
            "{} (1 state): steps until the table is exact, checked at checkpoints 5% apart, 1 seed, at most 1 step\n",
            s(&one)
        )),
        "{out}"
    );
    let table = dir.path().join("one.tbl");
    let out = ok(&["learn", s(&one), "--steps", "1", "-o", s(&table)]);
    assert!(
        out.starts_with(&format!("learned {} (1 state, 1 action) with rule ", s(&one))),
        "{out}"
    );
    let out = ok(&["eval", s(&table)]);
    assert!(out.contains(", 1 step, start A)"), "{out}");
    let out = ok(&[
        "render",
        s(&table),
        "--from",
        "A",
        "--to",
        "A",
        "-o",
        s(&dir.path().join("a.png")),
    ]);
    assert!(out.contains("  path A -> A: 1 move, cost 1 ("), "{out}");
    let out = ok(&["export", s(&table), "-o", s(&dir.path().join("npy"))]);
    assert!(out.contains(" (1 state) to "), "{out}");
}

#[test]
fn compare_without_steps_prints_no_nan_and_says_where_its_files_went() {
    let dir = tempfile::tempdir().unwrap();
    let (png, csv) = (dir.path().join("cmp.png"), dir.path().join("cmp.csv"));
    let out = ok(&[
        "compare",
        "paper-graph",
        "--max-steps",
        "0",
        "--seeds",
        "1",
        "--rules",
        "bellman",
        "--explore",
        "random",
    ]);
    assert!(!out.contains("NaN"), "{out}");
    let row = out.lines().nth(2).unwrap();
    assert!(row.starts_with("bellman ") && row.ends_with(" no steps"), "{out}");
    // Its JSON is unchanged: no time per step is null.
    let json = ok(&[
        "compare",
        "paper-graph",
        "--max-steps",
        "0",
        "--seeds",
        "1",
        "--json",
    ]);
    assert!(json.contains("\"median_us_per_step\":null"), "{json}");

    let out = ok(&[
        "compare",
        "paper-graph",
        "--max-steps",
        "2000",
        "--seeds",
        "1",
        "-o",
        s(&png),
        "--csv",
        s(&csv),
    ]);
    assert!(png.is_file() && csv.is_file());
    assert!(
        out.ends_with(&format!(
            "curves saved to {} (CSV: every checkpoint of every run)\nplot saved to {}\n",
            s(&csv),
            s(&png)
        )),
        "{out}"
    );
    assert!(!out.contains("NaN"), "{out}");
}

/// `table`'s file with its stored world text `from` replaced by `to` (of
/// the same length), resealed.
fn swap_world(table: &Path, from: &str, to: &str, out: &Path) {
    assert_eq!(from.len(), to.len());
    let mut b = std::fs::read(table).unwrap();
    let (from, to) = (from.replace('\n', "\\n"), to.replace('\n', "\\n"));
    let at = b
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .expect("the stored world text");
    b[at..at + from.len()].copy_from_slice(to.as_bytes());
    std::fs::write(out, reseal(b)).unwrap();
}

#[test]
fn export_warns_about_a_table_of_another_world() {
    let dir = tempfile::tempdir().unwrap();
    // A cycle A → B → C → A; then the same states and actions, other arrows.
    let (cycle, other) = ("A 1 B\nB 1 C\nC 1 A\n", "A 1 A\nB 1 C\nC 1 B\n");
    let world = write(dir.path(), "w.txt", cycle);
    let table = dir.path().join("t.tbl");
    ok(&["learn", s(&world), "--steps", "50", "-o", s(&table)]);
    let foreign = dir.path().join("foreign.tbl");
    swap_world(&table, cycle, other, &foreign);

    let o = asad(&["export", s(&foreign), "-o", s(&dir.path().join("f"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("exported "), "{}", stdout(&o));
    assert_eq!(
        stderr(&o),
        format!(
            "warning: {}: the table breaks its Lyapunov property in 3 pairs (the first: from 'A' toward 'C', learned distance 2, the best action leads where it is 2); was it learned on another world? Its distances may be below the truth; exporting it as it is\n",
            s(&foreign)
        )
    );
    assert!(dir.path().join("f/distances.npy").is_file());

    // Its own table, and tables of every kind asad makes, export quietly.
    let arm = dir.path().join("arm.tbl");
    ok(&[
        "learn",
        "paper-arm:12",
        "--rule",
        "paper",
        "--steps",
        "20000",
        "-o",
        s(&arm),
    ]);
    let map = dir.path().join("map.tbl");
    ok(&["learn", ARENA_MAP, "--steps", "20000", "-o", s(&map)]);
    let solved = dir.path().join("solved.tbl");
    ok(&["solve", ARENA_MAP, "-o", s(&solved)]);
    for t in [&table, &arm, &map, &solved] {
        let o = asad(&["export", s(t), "-o", s(&dir.path().join("ok"))]);
        assert!(
            o.status.success() && stderr(&o).is_empty(),
            "{}: {}",
            s(t),
            stderr(&o)
        );
    }
}

#[test]
fn until_exact_says_when_more_steps_may_not_help() {
    // From A each action leaves for good, to B or to C: one of them is
    // never learned. It said to raise --steps.
    let dir = tempfile::tempdir().unwrap();
    let fork = write(
        dir.path(),
        "fork.txt",
        "A x B\nA y C\nB x B\nB y B\nC x C\nC y C\n",
    );
    let out = ok(&[
        "learn",
        s(&fork),
        "--start",
        "A",
        "--until-exact",
        "--steps",
        "100",
    ]);
    assert!(
        out.contains("; more steps may not help: the walk can leave the 1 state strongly connected to its start and never come back (asad world lists the components)\n"),
        "{out}"
    );
    // A strongly connected world still says to raise them.
    let out = ok(&["learn", "paper-graph", "--until-exact", "--steps", "3"]);
    assert!(out.contains("; raise --steps to learn longer\n"), "{out}");
}
