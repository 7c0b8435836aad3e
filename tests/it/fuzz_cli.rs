//! Fuzzing the command line: argument lists from `fuzz/corpus/cli/*.args`
//! (one argument per line; `@table` and `@checkpoint` stand for files made
//! here), mutated token by token, run through the binary. Every run must
//! exit with 0, 1 (a clean error) or 2 (a usage error), never panic, and
//! finish within a time limit. `ASAD_FUZZ_CLI_CASES` sets the number of
//! runs (default 150), `ASAD_FUZZ_SEED` the seed.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};

use crate::common::{asad_command, asad_in};

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Replacement tokens: malformed numbers and names, options out of place.
/// No large step counts: a run of 10^18 steps is a legitimate long run, not
/// a hang.
const TOKENS: &[&str] = &[
    "",
    "-",
    "--",
    "-o",
    "--json",
    "--steps",
    "--seed",
    "--rule",
    "--explore",
    "--memory-limit",
    "0",
    "-1",
    "1e3",
    "nan",
    "99999999999999999999999",
    "paper-graph",
    "paper-arm:0",
    "paper-arm:x",
    "grid:0x0",
    "grid:3x3:2",
    "grid:3x3:0.5:1:wrap",
    "grid:99999x99999",
    "no-such.map",
    "x.map:7",
    "x.scen",
    "/dev/null",
    "/",
    ".",
    "A",
    "Z",
    "é",
    "--resume",
    "--checkpoint",
    "--checkpoint-every",
    "--checkpoint-secs",
    "-5",
    "inf",
    "--until-stable",
    "--until-exact",
    "--start",
    "--format",
    "csv",
    "--no-checksum",
    "learn",
    "query",
    "eval",
    "solve",
    "world",
    "export",
    "@table",
    "@checkpoint",
];

#[test]
fn fuzz_command_lines() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let made = |args: &[&str]| {
        let o = asad_in(d, args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    made(&["learn", "paper-graph", "--steps", "2000", "-o", "t.tbl"]);
    made(&[
        "learn",
        "paper-graph",
        "--steps",
        "5000",
        "--checkpoint",
        "c.ckpt",
    ]);

    let corpus_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/cli");
    let mut seeds: Vec<Vec<String>> = std::fs::read_dir(&corpus_dir)
        .unwrap()
        .map(|e| {
            std::fs::read_to_string(e.unwrap().path())
                .unwrap()
                .lines()
                .map(str::to_string)
                .collect()
        })
        .collect();
    seeds.sort();
    let mut rng = asad::SeededRng::seed_from_u64(env_u64("ASAD_FUZZ_SEED", 1));
    let cases = env_u64("ASAD_FUZZ_CLI_CASES", 150) as usize;
    let limit = Duration::from_secs(env_u64("ASAD_FUZZ_SLOW_SECS", 60));
    let began = Instant::now();
    let mut codes = [0usize; 3];
    for case in 0..cases + seeds.len() {
        let mut args = seeds[case % seeds.len()].clone();
        if case >= seeds.len() {
            for _ in 0..rng.random_range(1..=2) {
                let n = args.len();
                match rng.random_range(0..5) {
                    0 if n > 0 => {
                        args.remove(rng.random_range(0..n));
                    }
                    1 => {
                        let t = TOKENS[rng.random_range(0..TOKENS.len())].to_string();
                        args.insert(rng.random_range(0..=n), t);
                    }
                    2 if n > 0 => {
                        let t = TOKENS[rng.random_range(0..TOKENS.len())].to_string();
                        args[rng.random_range(0..n)] = t;
                    }
                    3 if n > 1 => {
                        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
                        args.swap(i, j);
                    }
                    _ if n > 0 => {
                        // A byte of one argument, kept away from digits so that
                        // step counts do not grow.
                        let i = rng.random_range(0..n);
                        let mut b = args[i].clone().into_bytes();
                        if !b.is_empty() {
                            let k = rng.random_range(0..b.len());
                            b[k] = *[b':', b'-', b'x', b'\\', 0xc3, b' ', b'=', b'.']
                                .get(rng.random_range(0..8))
                                .unwrap();
                        }
                        args[i] = String::from_utf8_lossy(&b).into_owned();
                    }
                    _ => {}
                }
            }
        }
        let args: Vec<String> = args
            .into_iter()
            .map(|a| match a.as_str() {
                "@table" => "t.tbl".into(),
                "@checkpoint" => "c.ckpt".into(),
                _ => a,
            })
            .collect();
        let t0 = Instant::now();
        let mut child = asad_command()
            .args(&args)
            .current_dir(d)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > limit {
                child.kill().unwrap();
                panic!("case {case}: asad {args:?} ran longer than {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(
            !err.contains("panicked"),
            "case {case}: asad {args:?} panicked:\n{err}"
        );
        match status.code() {
            Some(c @ 0..=2) => codes[c as usize] += 1,
            other => panic!("case {case}: asad {args:?} exited with {other:?}:\n{err}"),
        }
        if status.code() == Some(1) {
            assert!(err.starts_with("error: "), "case {case}: asad {args:?}: {err}");
        }
        // The checkpoint may have been resumed into: keep the fixture.
        if !d.join("c.ckpt").exists() {
            made(&[
                "learn",
                "paper-graph",
                "--steps",
                "5000",
                "--checkpoint",
                "c.ckpt",
            ]);
        }
    }
    eprintln!(
        "{} command lines in {:?}: {} succeeded, {} clean errors, {} usage errors",
        cases + seeds.len(),
        began.elapsed(),
        codes[0],
        codes[1],
        codes[2]
    );
}
