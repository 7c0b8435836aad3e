//! `asad compress`, `learn --compress` and `query` on a `.cpd`: the same
//! answers as the table, files refused cleanly when damaged.

use crate::common::{ARENA_MAP, fails, ok, s};

#[test]
fn query_on_a_compressed_table_answers_as_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let (tbl, cpd, direct, learned) = (
        dir.path().join("t.tbl"),
        dir.path().join("t.cpd"),
        dir.path().join("w.cpd"),
        dir.path().join("l.cpd"),
    );
    ok(&[
        "learn",
        "paper-arm:16",
        "--steps",
        "30000",
        "-o",
        s(&tbl),
        "--compress",
        s(&learned),
    ]);
    let out = ok(&["compress", s(&tbl), "-o", s(&cpd)]);
    assert!(
        out.contains("204 states") && out.contains("first moves: table"),
        "{out}"
    );
    // learn --compress writes the very file compress writes from the table.
    assert_eq!(std::fs::read(&cpd).unwrap(), std::fs::read(&learned).unwrap());
    for (from, to) in [("3,0", "12,9"), ("12,9", "3,0"), ("5,5", "5,5")] {
        let want = ok(&["query", s(&tbl), from, to]);
        assert_eq!(ok(&["query", s(&cpd), from, to]), want, "{from} -> {to}");
        assert_eq!(ok(&["query", s(&cpd), from, to, "--no-checksum"]), want);
    }
    // render draws the same walk from either.
    let png = dir.path().join("r.png");
    let render = |input: &std::path::Path| -> serde_json::Value {
        let args = [
            "render",
            s(input),
            "--from",
            "3,0",
            "--to",
            "12,9",
            "-o",
            s(&png),
            "--json",
        ];
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let (a, b) = (render(&tbl), render(&cpd));
    assert_eq!(b["input_kind"], "compressed table");
    assert_eq!(
        (&a["path_steps"], &a["path_cost"]),
        (&b["path_steps"], &b["path_cost"])
    );
    assert_eq!(a["path_found"], true);
    // A world compressed source by source equals its solved table compressed.
    let solved = dir.path().join("s.tbl");
    ok(&["solve", ARENA_MAP, "-o", s(&solved)]);
    ok(&["compress", s(&solved), "-o", s(&cpd)]);
    ok(&["compress", "--world", ARENA_MAP, "-o", s(&direct)]);
    assert_eq!(std::fs::read(&cpd).unwrap(), std::fs::read(&direct).unwrap());
    let json = ok(&[
        "compress",
        "--world",
        ARENA_MAP,
        "-o",
        s(&direct),
        "--any-optimal",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["schema"], "asad.compress.v1");
    assert_eq!(v["first_moves"], "any-optimal");
    assert!(v["bytes_per_pair"].as_f64().unwrap() < 0.1, "{v}");
    let (a, b) = ("3,3", "45,45");
    let want: serde_json::Value = serde_json::from_str(&ok(&["query", s(&solved), a, b, "--json"])).unwrap();
    let got: serde_json::Value = serde_json::from_str(&ok(&["query", s(&direct), a, b, "--json"])).unwrap();
    assert!((got["distance"].as_f64().unwrap() - want["distance"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn damaged_compressed_tables_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    let cpd = dir.path().join("g.cpd");
    ok(&["compress", "--world", "paper-graph", "-o", s(&cpd)]);
    let bytes = std::fs::read(&cpd).unwrap();
    let bad = dir.path().join("bad.cpd");
    std::fs::write(&bad, &bytes[..bytes.len() - 7]).unwrap();
    let err = fails(&["query", s(&bad), "A", "B"]);
    assert!(
        err.contains("bad.cpd") && err.contains("not a valid asad table file"),
        "{err}"
    );
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 4;
    std::fs::write(&bad, &flipped).unwrap();
    let err = fails(&["query", s(&bad), "A", "B"]);
    assert!(err.contains("checksum mismatch"), "{err}");
    let err = fails(&["compress", "--world", "paper-graph", "-o", s(dir.path())]);
    assert!(err.contains("is a directory"), "{err}");
}

#[test]
fn a_compressed_table_given_for_a_table_says_what_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let cpd = dir.path().join("g.cpd");
    ok(&["compress", "--world", "paper-graph", "-o", s(&cpd)]);
    let want = format!(
        "error: {}: not a valid asad table file: it is a compressed first-move table (.cpd), which only `asad query` and `asad render` read (in Python, `asad.load_compressed`)\n",
        s(&cpd)
    );
    let out = dir.path().join("out");
    for args in [
        vec!["eval", s(&cpd)],
        vec!["export", s(&cpd), "--format", "npy", "-o", s(&out)],
        vec!["learn", "--resume", s(&cpd)],
        vec!["serve", s(&cpd), "--port", "0"],
    ] {
        assert_eq!(fails(&args), want, "asad {args:?}");
    }
    // What the message says is so.
    ok(&["query", s(&cpd), "A", "B"]);
    let png = dir.path().join("g.png");
    ok(&["render", s(&cpd), "--from", "A", "--to", "B", "-o", s(&png)]);
}
