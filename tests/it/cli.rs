//! The `asad` binary, run as a user would: outputs, files, and bad input.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Stdio;

use serde_json::Value;

use crate::common::{
    ARENA_MAP, ARENA_SCEN, LABELS, TABLE3, TABLE4, asad, asad_command, fails, ok, s, stderr, stdout, write,
};

fn json(args: &[&str]) -> Value {
    let out = ok(args);
    assert_eq!(out.lines().count(), 1, "one JSON object on one line: {out}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("asad {args:?}: not JSON ({e}): {out}"))
}

/// A learned paper-graph table in `dir`.
fn learned_table(dir: &Path) -> PathBuf {
    let path = dir.join("paper.tbl");
    let out = ok(&[
        "learn",
        "paper-graph",
        "--seed",
        "1",
        "--steps",
        "5000",
        "-o",
        s(&path),
    ]);
    assert!(
        out.contains(&format!("table saved to {}", path.display())),
        "{out}"
    );
    path
}

#[test]
fn solve_gives_tables_3_and_4_by_both_methods() {
    for method in ["bfs", "floyd-warshall"] {
        let v = json(&["solve", "paper-graph", "--method", method, "--json"]);
        assert_eq!(v["schema"], "asad.solve.v1");
        assert_eq!(v["method"], method);
        let states: Vec<&str> = v["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect();
        let at = |l: &str| states.iter().position(|&x| x == l).unwrap();
        for (i, from) in LABELS.iter().enumerate() {
            for (j, to) in LABELS.iter().enumerate() {
                let (f, t) = (at(from), at(to));
                assert_eq!(
                    v["distances"][f][t],
                    u64::from(TABLE3[i][j]),
                    "{method}: distance {from}->{to}"
                );
                assert_eq!(
                    v["best_actions"][f][t], TABLE4[i][j],
                    "{method}: action {from}->{to}"
                );
            }
        }
        assert_eq!(v["pairs_with_path"], 25);
        assert_eq!(v["max_distance"], 4);
    }
}

#[test]
fn solve_prints_the_tables_like_the_paper() {
    let out = ok(&["solve", "paper-graph"]);
    let lines: Vec<String> = out
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect();
    let dist = lines.iter().position(|l| l.starts_with("shortest time")).unwrap();
    assert_eq!(lines[dist + 1], "A B C D E");
    for (i, row) in TABLE3.iter().enumerate() {
        let cells: Vec<String> = row.iter().map(u16::to_string).collect();
        assert_eq!(lines[dist + 2 + i], format!("{} {}", LABELS[i], cells.join(" ")));
    }
    let act = lines
        .iter()
        .position(|l| l.starts_with("best first action"))
        .unwrap();
    assert_eq!(lines[act + 1], "A B C D E");
    for (i, row) in TABLE4.iter().enumerate() {
        assert_eq!(lines[act + 2 + i], format!("{} {}", LABELS[i], row.join(" ")));
    }
}

#[test]
fn solve_marks_unknown_distances() {
    let dir = tempfile::tempdir().unwrap();
    // B never gets back to A.
    let g = write(dir.path(), "oneway.txt", "A x B\nB x B 2.5\n");
    let v = json(&["solve", s(&g), "--json"]);
    assert_eq!(v["distance_type"], "f64");
    assert_eq!(v["states"], serde_json::json!(["A", "B"]));
    assert_eq!(v["distances"], serde_json::json!([[null, 1.0], [null, 2.5]]));
    assert_eq!(v["best_actions"], serde_json::json!([[null, "x"], [null, "x"]]));
    let out = ok(&["solve", s(&g)]);
    assert!(out.contains('∞') && out.contains(" - "), "{out}");
}

/// A ring of `n` states with actions `f` (forward) and `s` (stay).
fn ring(n: usize) -> String {
    (0..n)
        .map(|i| format!("s{i} f s{}\ns{i} s s{i}\n", (i + 1) % n))
        .collect()
}

#[test]
fn large_worlds_get_a_summary_unless_full() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "ring.txt", &ring(40));
    let out = ok(&["solve", s(&g)]);
    assert!(out.contains("pass --full"), "{out}");
    assert!(!out.contains("shortest time"), "{out}");
    assert!(out.contains("longest entry      39 (s0 to s39)"), "{out}");
    let full = ok(&["solve", s(&g), "--full"]);
    assert!(full.contains("shortest time"), "{full}");
    // Labels sort with numbers as numbers: s0 s1 s2 ... s9 s10.
    let header = full.lines().find(|l| l.trim_start().starts_with("s0")).unwrap();
    assert!(header.contains("s8  s9  s10"), "{header}");
    let v = json(&["solve", s(&g), "--json"]);
    assert_eq!(v["distances"], Value::Null);
    assert_eq!(v["pairs_with_path"], 1600);
}

#[test]
fn learn_then_query_and_eval() {
    let dir = tempfile::tempdir().unwrap();
    let t = learned_table(dir.path());

    let q = json(&["query", s(&t), "A", "E", "--json"]);
    assert_eq!(q["schema"], "asad.query.v1");
    assert_eq!(q["distance"], 1);
    assert_eq!(q["best_action"], "2");
    assert_eq!(q["path"], serde_json::json!(["A", "E"]));
    let text = ok(&["query", s(&t), "A", "E"]);
    assert!(text.contains("distance     1"), "{text}");
    assert!(text.contains("path         A -> E"), "{text}");

    // From E to B: E -1-> D -1-> C -1-> B (Table 3: 3; Table 4: action 1).
    let q = json(&["query", s(&t), "E", "B", "--json"]);
    assert_eq!(q["distance"], 3);
    assert_eq!(q["path"], serde_json::json!(["E", "D", "C", "B"]));

    let e = json(&["eval", s(&t), "--json"]);
    assert_eq!(e["schema"], "asad.eval.v1");
    assert_eq!(e["method"], "learn");
    assert_eq!(e["rule"], "forward", "the default rule");
    assert_eq!(e["explorer"], "frontier", "the default explorer");
    assert_eq!(e["seed"], 1);
    let ev = &e["evaluation"];
    assert_eq!(
        (ev["pairs_exact"].as_u64(), ev["pairs"].as_u64()),
        (Some(25), Some(25))
    );
    assert_eq!(ev["walks_optimal"], 25);
    let e = json(&["eval", s(&t), "--json", "--no-walks"]);
    assert_eq!(e["evaluation"]["walks_optimal"], Value::Null);
    let text = ok(&["eval", s(&t)]);
    assert!(text.contains("pairs exact     25/25 (100.0%)"), "{text}");
}

#[test]
fn learn_reports_and_is_reproducible() {
    let out = ok(&["learn", "paper-graph", "--steps", "3000"]);
    assert!(out.contains("table not saved: pass -o FILE"), "{out}");
    assert!(out.contains("pairs exact"), "{out}");
    let run = |seed: &str, rule: &str| {
        let mut v = json(&[
            "learn",
            "paper-graph",
            "--steps",
            "40",
            "--seed",
            seed,
            "--rule",
            rule,
            "--json",
        ]);
        assert_eq!(v["schema"], "asad.learn.v1");
        assert!(v["seconds"].as_f64().unwrap() >= 0.0);
        v["seconds"] = Value::Null;
        v["steps_per_second"] = Value::Null;
        v["ns_per_state_step"] = Value::Null;
        v
    };
    assert_eq!(run("9", "paper"), run("9", "paper"));
    let v = run("9", "paper");
    assert_eq!(v["rule"], "paper");
    assert_eq!(v["evaluation"]["pairs"], 25);
    assert_eq!(v["saved_to"], Value::Null);
    // The paper explorer with an explicit start.
    let v = json(&[
        "learn",
        "paper-graph",
        "--explore",
        "different",
        "--start",
        "C",
        "--steps",
        "10",
        "--json",
    ]);
    assert_eq!(
        (v["start"].as_str(), v["explorer"].as_str()),
        (Some("C"), Some("different"))
    );
}

#[test]
fn tables_of_file_worlds_survive_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "ring.txt", &ring(6));
    let t = dir.path().join("ring.tbl");
    ok(&["learn", s(&g), "--steps", "2000", "-o", s(&t)]);
    std::fs::remove_file(&g).unwrap();
    let q = json(&["query", s(&t), "s1", "s0", "--json"]);
    assert_eq!(q["distance"], 5);
    assert_eq!(q["path"].as_array().unwrap().len(), 6);
}

#[test]
fn solve_tables_can_be_saved_and_queried() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("fw.tbl");
    ok(&["solve", "paper-graph", "--method", "floyd-warshall", "-o", s(&t)]);
    let e = json(&["eval", s(&t), "--json"]);
    assert_eq!(e["method"], "floyd-warshall");
    assert_eq!(e["evaluation"]["pairs_exact"], 25);
    // The diagonal is the shortest cycle (Table 3: 3; Table 4: action 2).
    let q = json(&["query", s(&t), "C", "C", "--json"]);
    assert_eq!(q["distance"], 3);
    assert_eq!(q["path"], serde_json::json!(["C", "E", "D", "C"]));
}

#[test]
fn world_describes_components_and_diameter() {
    let v = json(&["world", "paper-graph", "--json"]);
    assert_eq!(v["schema"], "asad.world.v1");
    assert_eq!(v["states"], 5);
    assert_eq!(v["actions"], serde_json::json!(["1", "2"]));
    assert_eq!(v["transitions_count"], 10);
    assert_eq!(v["components"]["count"], 1);
    assert_eq!(v["diameter"]["length"], 4.0);
    assert_eq!(v["cost_kind"], "unit");

    let dir = tempfile::tempdir().unwrap();
    // {A,B} -> {C}: two components, sizes 2 and 1.
    let g = write(
        dir.path(),
        "two.txt",
        "A x B\nB x A\nA y C 3\nB y B\nC x C\nC y C\n",
    );
    let v = json(&["world", s(&g), "--json"]);
    assert_eq!(v["components"]["sizes"], serde_json::json!([2, 1]));
    assert_eq!(v["components"]["strongly_connected"], false);
    assert_eq!(v["cost_kind"], "integer");
    assert_eq!(v["max_cost"], 3.0);
    assert_eq!(v["diameter"]["length"], 4.0); // B -> A -> C
    // The text listing is itself a graph file describing the same world.
    let out = ok(&["world", s(&g)]);
    let listing: String = out
        .lines()
        .skip_while(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let again = write(dir.path(), "again.txt", &listing);
    let w = json(&["world", s(&again), "--json"]);
    assert_eq!(w["transitions"], v["transitions"]);

    let big = write(dir.path(), "ring.txt", &ring(40));
    let out = ok(&["world", s(&big)]);
    assert!(out.contains("pass --transitions"), "{out}");
    let out = ok(&["world"]);
    assert!(out.contains("paper-graph"), "{out}");
}

#[test]
fn malformed_world_files_are_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "bad.txt", "# ok\nA x B\nB x\n");
    for cmd in ["learn", "solve", "world"] {
        let err = fails(&[cmd, s(&g)]);
        assert!(
            err.contains(&format!("{}:3: expected 'FROM ACTION TO [COST]'", g.display())),
            "{cmd}: {err}"
        );
    }
    let g = write(dir.path(), "cost.txt", "A x A -1\n");
    assert!(fails(&["learn", s(&g)]).contains("cost.txt:1: cost '-1'"));
    let g = write(dir.path(), "missing.txt", "A x B\n");
    assert!(fails(&["solve", s(&g)]).contains("state 'B' has no transition for action 'x'"));
    let err = fails(&["learn", "no-such-world"]);
    assert!(err.contains("unknown world 'no-such-world'"), "{err}");
    assert!(err.contains("paper-graph"), "{err}");
    // A spec that names a file (an extension, a directory) is a file that
    // is missing, as Python's FileNotFoundError says too, in every command
    // that loads a world.
    let gone = dir.path().join("gone");
    for spec in ["nope.map", "nope.map:4", "nope.toml", "nope.txt", s(&gone)] {
        let file = spec.trim_end_matches(":4");
        for cmd in ["learn", "solve", "world", "serve"] {
            let err = fails(&[cmd, spec]);
            assert!(
                err.contains(&format!("error: {file}: No such file or directory")),
                "{cmd} {spec}: {err}"
            );
            assert!(!err.contains("unknown world"), "{cmd} {spec}: {err}");
        }
    }
    let bin = write(dir.path(), "bin.txt", "");
    std::fs::write(&bin, [0xff, 0xfe, 0x00, 0x41]).unwrap();
    fails(&["world", s(&bin)]);
    fails(&["learn", s(dir.path())]);
}

fn assert_refused(table: &Path, what: &str) -> String {
    let mut last = String::new();
    for args in [
        vec!["eval", s(table)],
        vec!["query", s(table), "A", "E"],
        vec!["eval", s(table), "--json"],
    ] {
        let err = fails(&args);
        assert!(
            err.contains(&format!("{}: not a valid asad table file: ", table.display())),
            "{what}: {err}"
        );
        last = err;
    }
    last
}

#[test]
fn corrupted_tables_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let t = learned_table(dir.path());
    let good = std::fs::read(&t).unwrap();
    let bad = dir.path().join("bad.tbl");
    for i in 0..good.len() {
        let mut b = good.clone();
        b[i] ^= 1 << (i % 8);
        std::fs::write(&bad, &b).unwrap();
        let err = fails(&["eval", s(&bad)]);
        assert!(err.contains("not a valid asad table file"), "byte {i}: {err}");
    }
    let mut b = good.clone();
    b[good.len() / 2] ^= 0x10;
    std::fs::write(&bad, &b).unwrap();
    assert!(
        assert_refused(&bad, "bit flip").contains("checksum mismatch: the file is corrupted or truncated")
    );
}

#[test]
fn truncated_and_foreign_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let t = learned_table(dir.path());
    let good = std::fs::read(&t).unwrap();
    let bad = dir.path().join("short.tbl");
    for len in [
        0,
        1,
        8,
        19,
        20,
        40,
        good.len() / 2,
        good.len() - 4,
        good.len() - 1,
    ] {
        std::fs::write(&bad, &good[..len]).unwrap();
        let err = assert_refused(&bad, &format!("length {len}"));
        assert!(
            err.contains("truncated") || err.contains("not an asad table file"),
            "length {len}: {err}"
        );
    }
    // Version 2 is a checkpoint, 3 and 4 are of a changed world (a plain
    // table numbered 3 is refused), 5 is from the future.
    let mut v3 = good.clone();
    v3[8] = 3;
    std::fs::write(&bad, &v3).unwrap();
    assert_refused(&bad, "version 3");
    let mut v5 = good.clone();
    v5[8] = 5;
    std::fs::write(&bad, &v5).unwrap();
    assert!(assert_refused(&bad, "version 5").contains("format version 5, written by a newer asad"));
    let text = write(dir.path(), "graph.txt", "A x A\n");
    assert!(assert_refused(&text, "text").contains("not an asad table file"));
    let err = fails(&["eval", s(&dir.path().join("none.tbl"))]);
    assert!(err.contains("none.tbl") && err.contains("No such file"), "{err}");
}

#[test]
fn query_refuses_unknown_and_unlearned_states() {
    let dir = tempfile::tempdir().unwrap();
    let t = learned_table(dir.path());
    let err = fails(&["query", s(&t), "A", "Q"]);
    assert!(err.contains("unknown state 'Q'"), "{err}");
    assert!(err.contains("A, B, C, D, E"), "{err}");
    fails(&["query", s(&t), "nope", "A", "--json"]);

    // No steps at all: the table knows only its start, and no path.
    let empty = dir.path().join("empty.tbl");
    ok(&[
        "learn",
        "paper-graph",
        "--steps",
        "0",
        "--start",
        "A",
        "-o",
        s(&empty),
    ]);
    let err = fails(&["query", s(&empty), "A", "B"]);
    assert!(
        err.contains("state 'B' is in world 'paper-graph' but was never visited"),
        "{err}"
    );
    let err = fails(&["query", s(&empty), "A", "A"]);
    assert!(err.contains("no path from 'A' to 'A' has been learned"), "{err}");

    // A solved table is exact: no path there is none in the world, not one
    // still to learn (also through its compressed first-move table).
    let one_way = write(dir.path(), "one-way.txt", "a go b\nb go b\n");
    let solved = dir.path().join("solved.tbl");
    ok(&["solve", s(&one_way), "-o", s(&solved)]);
    let cpd = dir.path().join("solved.cpd");
    ok(&["compress", s(&solved), "-o", s(&cpd)]);
    for file in [&solved, &cpd] {
        let err = fails(&["query", s(file), "b", "a"]);
        assert!(
            err.contains("there is no path from 'b' to 'a'")
                && err.contains("is the exact solution of its world (bfs)"),
            "{err}"
        );
        assert!(!err.contains("learned"), "{err}");
    }
}

#[test]
fn usage_errors_exit_with_status_2() {
    for args in [
        vec!["learn", "paper-graph", "--rule", "foo"],
        vec!["learn"],
        vec!["learn", "paper-graph", "--steps", "-5"],
        vec!["solve", "paper-graph", "--method", "dijkstra"],
        vec!["query", "x.tbl", "A"],
        vec!["frobnicate"],
    ] {
        let o = asad(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    let dir = tempfile::tempdir().unwrap();
    let err = fails(&["learn", "paper-graph", "-o", s(dir.path())]);
    assert!(err.contains("is a directory"), "{err}");
    let err = fails(&["learn", "paper-graph", "-o", s(&dir.path().join("no/dir/t.tbl"))]);
    assert!(err.contains("does not exist"), "{err}");
    // A file where the directory should be is not called missing.
    std::fs::write(dir.path().join("f"), "x").unwrap();
    let err = fails(&["solve", "paper-graph", "-o", s(&dir.path().join("f/t.tbl"))]);
    assert!(err.ends_with("/f is not a directory\n"), "{err}");
    let err = fails(&["learn", "paper-graph", "--start", "Z"]);
    assert!(err.contains("unknown state 'Z'"), "{err}");
    let err = fails(&["solve", "paper-graph", "--memory-limit", "0"]);
    assert!(
        err.contains("more than the limit") && err.contains("--memory-limit"),
        "{err}"
    );
}

#[test]
fn a_closed_pipe_is_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "ring.txt", &ring(150));
    let mut child = asad_command()
        .args(["solve", s(&g), "--full"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The read end is dropped here, long before the ~200 kB of output is written.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn eval_checks_moving_ai_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("arena.tbl");
    let table = table.to_str().unwrap();
    ok(&["solve", ARENA_MAP, "-o", table]);
    let v = json(&["eval", table, "--no-walks", "--scen", ARENA_SCEN, "--json"]);
    assert_eq!(v["scenarios"]["total"], 160);
    assert_eq!(v["scenarios"]["matched"], 160);
    // The 4-connected reading of the same map makes most octile lengths wrong.
    let four = dir.path().join("arena4.tbl");
    let four = four.to_str().unwrap();
    ok(&["solve", &format!("{ARENA_MAP}:4"), "-o", four]);
    let v = json(&["eval", four, "--no-walks", "--scen", ARENA_SCEN, "--json"]);
    assert!(v["scenarios"]["matched"].as_u64().unwrap() < 160);
    // ...and the text says why, where the octile table's says nothing of it.
    let note = "the scenarios' lengths are for 8-connected moves on the map as it is; this table's world is 4-connected";
    let out = ok(&["eval", four, "--no-walks", "--scen", ARENA_SCEN]);
    assert!(out.contains(note), "{out}");
    assert!(!ok(&["eval", table, "--no-walks", "--scen", ARENA_SCEN]).contains("8-connected"));
    // A scenario file for a table that is not of a map is refused.
    let graph = dir.path().join("g.tbl");
    let graph = graph.to_str().unwrap();
    ok(&["solve", "paper-graph", "-o", graph]);
    let err = fails(&["eval", graph, "--scen", ARENA_SCEN]);
    assert!(err.contains("Moving AI map"), "{err}");
}

#[test]
fn compare_reports_steps_to_exact_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("cmp.png");
    let png = png.to_str().unwrap();
    let v = json(&[
        "compare",
        "paper-graph",
        "--rules",
        "paper,bellman,model",
        "--explore",
        "random,different",
        "--seeds",
        "3",
        "--max-steps",
        "20000",
        "-o",
        png,
        "--json",
    ]);
    assert_eq!(v["schema"], "asad.compare.v1");
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let row = |rule: &str, ex: &str| {
        rows.iter()
            .find(|r| r["rule"] == rule && r["explorer"] == ex)
            .unwrap()
            .clone()
    };
    // The paper's explorer locks the paper rule into a cycle on this graph.
    assert!(row("paper", "different")["median_steps_to_exact"].is_null());
    // The oracle is never later than a model-free learner on the same walk.
    let oracle = row("model", "random")["steps_to_exact"]
        .as_array()
        .unwrap()
        .clone();
    let bellman = row("bellman", "random")["steps_to_exact"]
        .as_array()
        .unwrap()
        .clone();
    for (o, b) in oracle.iter().zip(&bellman) {
        assert!(o.as_u64().unwrap() <= b.as_u64().unwrap());
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    assert!(info.width >= 400 && info.height >= 300);
}

/// Asking for an exact table with fewer steps than the world has (state,
/// action) pairs is said before the walk, not only in the report after it;
/// the run still goes as asked.
#[test]
fn until_exact_with_too_few_steps_says_so_before_walking() {
    let few = asad(&["learn", "grid:20x20:0.2:1", "--until-exact", "--steps", "300"]);
    assert!(few.status.success());
    assert!(
        stderr(&few).starts_with(
            "note: --until-exact with --steps 300: the table becomes exact (by consolidation) once the walk has tried each of up to 1280 (state, action) pairs"
        ),
        "{}",
        stderr(&few)
    );
    assert!(
        stdout(&few).contains("stopped at the --steps limit of 300"),
        "{}",
        stdout(&few)
    );
    // Enough steps, or no consolidation to wait for: nothing to say.
    for args in [
        vec!["learn", "grid:20x20:0.2:1", "--until-exact", "--steps", "5000"],
        vec![
            "learn",
            "grid:20x20:0.2:1",
            "--until-exact",
            "--steps",
            "300",
            "--rule",
            "paper",
        ],
        vec!["learn", "grid:20x20:0.2:1", "--steps", "300"],
    ] {
        let o = asad(&args);
        assert!(
            o.status.success() && !stderr(&o).contains("note:"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
}
