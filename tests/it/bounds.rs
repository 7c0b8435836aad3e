//! Inputs and memory have bounds, and each bound is a clear error:
//!
//! - a device or directory given as a world, scenario or table file is
//!   refused at once (`asad learn /dev/zero` does not read it), a pipe is
//!   read with a bound, and a file over its kind's size limit is refused
//!   from its size;
//! - bytes that are not UTF-8 are named by file, line and column;
//! - the default `--memory-limit` is the memory the machine has, and the
//!   limit counts everything a command holds at once (`learn --until-exact`:
//!   learner and truth; `eval`: table and truth);
//! - memory the system refuses (`ulimit -v`) is a clean error, not an abort;
//! - a blocked cell or prohibited configuration given to `query` says so; a
//!   scenario outside the map or on a blocked cell says so; `eval` of a
//!   table below the truth fails.

use std::path::Path;

use crate::common::{fails_in, ok_in, reseal, s, write};

const PAPER: &str = asad::world::PAPER_GRAPH;

/// A tiny Moving AI map: 4×3, `@` at (1, 0), `T` at (2, 1), `W` at (3, 2).
const TINY_MAP: &str = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\n...W\n";

/// A sparse file of `len` bytes (no disk space taken).
fn sparse(dir: &Path, name: &str, len: u64) -> String {
    let path = dir.join(name);
    std::fs::File::create(&path).unwrap().set_len(len).unwrap();
    s(&path).to_string()
}

#[cfg(target_os = "linux")]
#[test]
fn devices_and_directories_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t0 = std::time::Instant::now();
    let err = fails_in(d, &["learn", "/dev/zero"]);
    assert_eq!(
        err,
        "error: /dev/zero: is a character device, not a regular file; a world file must be a file (or a pipe)\n"
    );
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(5),
        "{:?}",
        t0.elapsed()
    );
    ok_in(d, &["solve", "paper-graph", "-o", "t.tbl"]);
    for args in [
        &["eval", "/dev/zero"][..],
        &["query", "/dev/zero", "A", "B"],
        &["export", "/dev/zero", "-o", "npy"],
        &["learn", "--resume", "/dev/zero"],
    ] {
        let err = fails_in(d, args);
        assert!(
            err.contains("/dev/zero: is a character device, not a regular file; a table file"),
            "{args:?}: {err}"
        );
    }
    let err = fails_in(d, &["eval", "t.tbl", "--scen", "/dev/zero"]);
    assert!(
        err.contains("is a character device, not a regular file; a scenario file"),
        "{err}"
    );
    std::fs::create_dir(d.join("w.txt")).unwrap();
    let err = fails_in(d, &["learn", "w.txt"]);
    assert_eq!(
        err,
        "error: w.txt: is a directory, not a regular file; a world file must be a file (or a pipe)\n"
    );
}

#[cfg(target_os = "linux")]
#[test]
fn a_pipe_is_read_like_a_file() {
    use std::io::Write;
    let mut child = crate::common::asad_command()
        .args(["learn", "/dev/stdin", "--steps", "500"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(PAPER.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("pairs exact     25/25"));
}

#[test]
fn files_over_their_size_limit_are_refused_from_their_size() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let limit = asad::input::MAX_TEXT_BYTES;
    let big = sparse(d, "big.txt", limit + 1);
    let err = fails_in(d, &["learn", &big]);
    assert!(
        err.ends_with(&format!(
            "big.txt: {} bytes, more than the {limit} bytes asad reads from a world file\n",
            limit + 1
        )),
        "{err}"
    );
    let big_map = sparse(d, "big.map", limit + 1);
    let err = fails_in(d, &["world", &big_map]);
    assert!(err.contains("asad reads from a world file"), "{err}");
    write(d, "m.map", TINY_MAP);
    ok_in(d, &["solve", "m.map", "-o", "m.tbl"]);
    let big_scen = sparse(d, "big.scen", limit + 1);
    let err = fails_in(d, &["eval", "m.tbl", "--scen", &big_scen]);
    assert!(err.contains("asad reads from a scenario file"), "{err}");
    // A table file: at most three times the memory limit plus a header.
    let bound = 3 * (1u64 << 20) + asad::input::MAX_HEADER_BYTES;
    let big_tbl = sparse(d, "big.tbl", bound + 1);
    let err = fails_in(d, &["eval", &big_tbl, "--memory-limit", "1"]);
    assert!(
        err.contains(&format!(
            "more than the {bound} bytes asad reads from a table file"
        )),
        "{err}"
    );
}

#[test]
fn a_header_longer_than_the_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut b = asad::persist::MAGIC.to_vec();
    b.extend(1u32.to_le_bytes());
    b.extend(600_000_000u32.to_le_bytes());
    b.extend([b'{'; 64]);
    b.extend([0; 4]);
    std::fs::write(d.join("h.tbl"), reseal(b)).unwrap();
    let err = fails_in(d, &["eval", "h.tbl"]);
    assert!(
        err.contains("header length 600000000 is more than the 536870912 bytes asad reads as a header"),
        "{err}"
    );
}

#[test]
fn bytes_that_are_not_utf8_are_named_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&str, Vec<u8>, &str); 3] = [
        (
            "g.txt",
            b"A 1 B\n# caf\xe9\nB 1 A\n".to_vec(),
            "g.txt:2: byte 0xe9 at column 6",
        ),
        (
            "m.map",
            b"type octile\nheight 2\nwidth 2\nmap\n..\n.\xff\n".to_vec(),
            "m.map:6: byte 0xff at column 2",
        ),
        (
            "s.toml",
            [&include_bytes!("../data/tiny-arm.toml")[..2], b"\xc3("].concat(),
            "s.toml:1: byte 0xc3 at column 3",
        ),
    ];
    for (name, bytes, want) in cases {
        std::fs::write(d.join(name), bytes).unwrap();
        let err = fails_in(d, &["world", name]);
        assert_eq!(
            err,
            format!("error: {want} is not UTF-8: a world file must be UTF-8 text\n"),
            "{name}"
        );
    }
    write(d, "t.map", TINY_MAP);
    ok_in(d, &["solve", "t.map", "-o", "t.tbl"]);
    std::fs::write(
        d.join("t.scen"),
        b"version 1\n0\tt.map\t4\t3\t0\t0\t0\t1\t1\xff\n",
    )
    .unwrap();
    let err = fails_in(d, &["eval", "t.tbl", "--scen", "t.scen"]);
    assert_eq!(
        err,
        "error: t.scen:2: byte 0xff at column 22 is not UTF-8: a scenario file must be UTF-8 text\n"
    );
}

/// The limit an error message names: `... more than the limit of N bytes`.
fn named_limit(err: &str) -> u128 {
    let (_, rest) = err.split_once("more than the limit of ").expect(err);
    rest.split(' ').next().unwrap().parse().unwrap()
}

#[test]
fn the_default_memory_limit_is_what_the_machine_has() {
    let dir = tempfile::tempdir().unwrap();
    let err = fails_in(dir.path(), &["learn", "grid:1000x1000", "--steps", "10"]);
    let limit = named_limit(&err);
    let Some(available) = asad::memory::available_bytes() else {
        assert_eq!(limit, asad::memory::FALLBACK_LIMIT);
        return;
    };
    // MemAvailable moves a little between two readings.
    let (lo, hi) = (available - available / 4, available + available / 4);
    assert!((lo..=hi).contains(&limit), "limit {limit}, available {available}");
    // --memory-limit still overrides it.
    let err = fails_in(dir.path(), &["learn", "grid:1000x1000", "--memory-limit", "3"]);
    assert_eq!(named_limit(&err), 3 << 20);
    let help = ok_in(dir.path(), &["learn", "--help"]);
    assert!(help.contains("MemAvailable") && help.contains("cgroup"), "{help}");
}

#[test]
fn the_memory_limit_counts_the_truth_only_where_a_table_of_it_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // paper-arm:36 has 1064 states: a forward learner takes 3,396,288
    // bytes, the exact solution as much again and its searches some more.
    ok_in(
        d,
        &["learn", "paper-arm:36", "--steps", "10", "--memory-limit", "5"],
    );
    // --until-exact checks against the model, goal by goal: no second table.
    ok_in(
        d,
        &[
            "learn",
            "paper-arm:36",
            "--steps",
            "10",
            "--until-exact",
            "--memory-limit",
            "5",
        ],
    );
    // A learning curve counts every pair at every check: it keeps the truth.
    let err = fails_in(
        d,
        &[
            "learn",
            "paper-arm:36",
            "--steps",
            "10",
            "--curve",
            "c.csv",
            "--memory-limit",
            "5",
        ],
    );
    assert!(err.contains("a table for 1064 states needs"), "{err}");
    assert_eq!(named_limit(&err), 5 << 20);
    assert!(named_limit(&err) < 2 * 3_396_288);
    assert!(!d.join("c.csv").exists());
    ok_in(
        d,
        &[
            "learn",
            "paper-arm:36",
            "--steps",
            "10",
            "--curve",
            "c.csv",
            "--memory-limit",
            "8",
        ],
    );
    // eval holds the table (3.4 MB), the model's transitions and the truths
    // of 64 goals at a time (0.2 MB), not a second table (3.4 MB more).
    ok_in(d, &["solve", "paper-arm:36", "-o", "arm.tbl"]);
    let err = fails_in(d, &["eval", "arm.tbl", "--memory-limit", "3"]);
    assert!(err.contains("needs"), "{err}");
    ok_in(d, &["eval", "arm.tbl", "--memory-limit", "5", "--no-walks"]);
}

/// Runs asad under `ulimit -v KIB` (through `sh`), in `dir`.
#[cfg(target_os = "linux")]
fn under_ulimit(dir: &Path, kib: u64, args: &[&str]) -> std::process::Output {
    let exe = env!("CARGO_BIN_EXE_asad");
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
        .arg(exe)
        .args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap()
}

#[cfg(target_os = "linux")]
#[test]
fn memory_the_system_refuses_is_a_clean_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // grid:100x100 has 8000 free cells: a u16 learner needs 192,000,000 bytes.
    for limit in [&[][..], &["--memory-limit", "100000"]] {
        let args = [&["learn", "grid:100x100", "--steps", "10"][..], limit].concat();
        let o = under_ulimit(d, 100_000, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(
            err,
            "error: cannot allocate 192000000 bytes for the learner: the system refused the memory (is a ulimit, cgroup or overcommit limit in force?)\n"
        );
    }
    // eval: a table of few rows loads, and its evaluation needs no table of
    // the exact solution (which would not fit), only the model's transitions.
    ok_in(d, &["learn", "grid:60x60", "--steps", "10", "-o", "t.tbl"]);
    let o = under_ulimit(d, 20_000, &["eval", "t.tbl", "--memory-limit", "100000"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("exact"), "{out}");
}

#[test]
fn a_state_that_is_blocked_or_prohibited_says_so_in_query() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "m.map", TINY_MAP);
    ok_in(d, &["solve", "m.map", "-o", "m.tbl"]);
    let err = fails_in(d, &["query", "m.tbl", "1,0", "0,0"]);
    assert_eq!(
        err,
        "error: state '1,0' is a blocked cell of world 'm.map' (x 1, y 0): choose a free cell\n"
    );
    ok_in(d, &["solve", "paper-arm:20", "-o", "arm.tbl"]);
    let err = fails_in(d, &["query", "arm.tbl", "0,0", "0,0"]);
    assert_eq!(
        err,
        "error: state '0,0' is a prohibited configuration of world 'paper-arm:20' (the arm collides or leaves the workspace): choose a free one\n"
    );
    // Other unknown labels are listed as before.
    let err = fails_in(d, &["query", "m.tbl", "9,9", "0,0"]);
    assert!(
        err.starts_with("error: unknown state '9,9': world 'm.map' has no such state"),
        "{err}"
    );
}

#[test]
fn scenarios_outside_the_map_or_on_blocked_cells_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "m.map", TINY_MAP);
    ok_in(d, &["solve", "m.map", "-o", "m.tbl"]);
    write(
        d,
        "m.scen",
        "version 1\n0\tm.map\t4\t3\t0\t0\t0\t1\t1\n0\tm.map\t4\t3\t9\t0\t0\t1\t1\n0\tm.map\t4\t3\t0\t0\t1\t0\t1\n",
    );
    let out = ok_in(d, &["eval", "m.tbl", "--scen", "m.scen"]);
    assert!(out.contains("  scenarios       1/3 match (m.scen)\n"), "{out}");
    assert!(
        out.contains("    line 3: the start (9, 0) is outside the 4x3 map\n"),
        "{out}"
    );
    assert!(
        out.contains("    line 4: the goal (1, 0) is a blocked cell of the map\n"),
        "{out}"
    );
}

#[test]
fn eval_of_a_table_below_the_truth_fails() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "w.txt", "a go b 1\nb go a 1\n");
    ok_in(d, &["solve", "w.txt", "-o", "t.tbl"]);
    // The same table, its stored world now with dearer steps.
    let mut b = std::fs::read(d.join("t.tbl")).unwrap();
    let at = b.windows(8).position(|w| w == b"a go b 1").unwrap();
    b[at + 7] = b'5';
    std::fs::write(d.join("t.tbl"), reseal(b)).unwrap();
    let err = fails_in(d, &["eval", "t.tbl"]);
    assert_eq!(
        err,
        "error: t.tbl: 3 of 4 pairs have a distance below the exact one of world 'w.txt': the table does not describe this world (was it made on another world, or edited?)\n"
    );
}
