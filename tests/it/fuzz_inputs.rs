//! Byte-mutation fuzzing of every parser, seeded from the committed corpus
//! in `fuzz/corpus/<target>/`: graph files, Moving AI `.map` and `.scen`,
//! arm scene TOML, table files and checkpoints, compressed first-move
//! tables. (CLI arguments: see
//! tests/it/fuzz_cli.rs.) Each case must return `Ok` or a clean error: no
//! panic, no case slower than a time limit, and no single allocation larger
//! than a bound proportional to the input (so no size field can make a
//! parser allocate what the input does not contain).
//!
//! Deterministic: the cases come from `ASAD_FUZZ_SEED` (default 1).
//! `ASAD_FUZZ_CASES` sets the cases per target (default 400) and
//! `ASAD_FUZZ_SECS` a time budget per target (default 60); a failing input
//! is written to `target/fuzz-failures/` and its bytes printed. See
//! docs/fuzzing.md.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use asad::persist;
use asad::train::checkpoint;
use asad::world::{self, WorldSource, grid::Moves, movingai};
use rand::{RngExt, SeedableRng};

use crate::common::{ARENA_MAP, reseal};

/// Records the largest single allocation made by the current thread.
struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the thread-local is const-
// initialised, so touching it never allocates.
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(layout.size())));
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(layout.size())));
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(new_size)));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Tracking = Tracking;

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let out: Vec<_> = files
        .into_iter()
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    assert!(!out.is_empty(), "empty corpus {}", dir.display());
    out
}

type Rng = asad::SeededRng;

/// Tokens worth splicing into text inputs: separators, numbers at the
/// edges of every type, and the words the formats use.
const TEXT_TOKENS: &[&str] = &[
    "\n",
    " ",
    "\t",
    "#",
    "\r\n",
    "0",
    "-1",
    "1",
    "65535",
    "65536",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "1e308",
    "1e309",
    "inf",
    "NaN",
    "0.5",
    "1e-320",
    "map",
    "type octile",
    "height 100000",
    "width 100000",
    "height 4096",
    "version 1",
    "version 2",
    "[[joint]]",
    "cells = 4096",
    "cells = 0",
    "[[obstacle]]",
    "type = \"polygon\"",
    "points = []",
    "=",
    "[",
    "]",
    "\"",
    "é",
    "\u{0}",
    "\u{FEFF}",
];

/// One input derived from a corpus entry by 1 to 8 random edits.
fn mutate(rng: &mut Rng, seeds: &[(String, Vec<u8>)], tokens: &[&str]) -> Vec<u8> {
    let mut b = seeds[rng.random_range(0..seeds.len())].1.clone();
    for _ in 0..rng.random_range(1..=8) {
        let len = b.len();
        match rng.random_range(0..9) {
            0 if len > 0 => {
                let i = rng.random_range(0..len);
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.random_range(0..len);
                b[i] = *[0u8, 0xff, b'\n', b' ', b'#', b'-', b'9', b'.', 0x80, 0x7f]
                    .get(rng.random_range(0..10))
                    .unwrap();
            }
            2 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=16).min(len - i);
                b.drain(i..i + n);
            }
            3 => {
                let i = rng.random_range(0..=len);
                let n = rng.random_range(1..=8);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random_range(0..=255u8)).collect();
                b.splice(i..i, bytes);
            }
            4 | 5 if !tokens.is_empty() => {
                let i = rng.random_range(0..=len);
                let t = tokens[rng.random_range(0..tokens.len())].as_bytes().to_vec();
                b.splice(i..i, t);
            }
            6 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=64).min(len - i);
                let chunk = b[i..i + n].to_vec();
                let at = rng.random_range(0..=len);
                b.splice(at..at, chunk);
            }
            7 => {
                let other = &seeds[rng.random_range(0..seeds.len())].1;
                let i = rng.random_range(0..=len);
                let j = rng.random_range(0..=other.len());
                b.truncate(i);
                b.extend_from_slice(&other[j..]);
            }
            _ if len > 0 => {
                b.truncate(rng.random_range(0..len));
            }
            _ => {}
        }
    }
    b
}

/// Runs `check` on many mutated inputs of `target`, and on every corpus
/// entry as it is; fails on a panic, a slow case or an oversized allocation.
fn fuzz(target: &str, tokens: &[&str], alloc_bound: impl Fn(usize) -> usize, check: impl Fn(&[u8])) {
    let seeds = corpus(target);
    let cases = env_u64("ASAD_FUZZ_CASES", 400);
    let budget = Duration::from_secs(env_u64("ASAD_FUZZ_SECS", 60));
    let slow = Duration::from_secs(env_u64("ASAD_FUZZ_SLOW_SECS", 10));
    let seed = env_u64("ASAD_FUZZ_SEED", 1);
    let mut rng = Rng::seed_from_u64(seed ^ target.len() as u64 ^ (target.as_bytes()[0] as u64) << 8);
    let began = Instant::now();
    let mut inputs: Vec<Vec<u8>> = seeds.iter().map(|s| s.1.clone()).collect();
    let mut done = 0;
    while (done as u64) < cases + seeds.len() as u64 && began.elapsed() < budget {
        let input = if done < inputs.len() {
            std::mem::take(&mut inputs[done])
        } else {
            mutate(&mut rng, &seeds, tokens)
        };
        done += 1;
        LARGEST.with(|l| l.set(0));
        let t0 = Instant::now();
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| check(&input)));
        let took = t0.elapsed();
        let largest = LARGEST.with(|l| l.get());
        let bound = alloc_bound(input.len());
        let failure = match outcome {
            Err(_) => Some("panicked".to_string()),
            Ok(()) if took > slow => Some(format!("took {took:?}")),
            Ok(()) if largest > bound => Some(format!(
                "allocated {largest} bytes at once for a {}-byte input (bound {bound})",
                input.len()
            )),
            Ok(()) => None,
        };
        if let Some(why) = failure {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join(format!("{target}-{seed}-{done}"));
            std::fs::write(&file, &input).unwrap();
            panic!(
                "{target} case {done} (seed {seed}) {why}; input saved to {}:\n{:?}",
                file.display(),
                String::from_utf8_lossy(&input)
            );
        }
    }
    eprintln!("{target}: {done} cases in {:?}", began.elapsed());
}

/// Input-proportional bound for text formats.
fn text_bound(len: usize) -> usize {
    (1 << 20) + 256 * len
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Exercises a parsed world: labels round-trip, steps stay in range.
fn exercise(w: &dyn asad::Model) {
    let n = w.state_count();
    assert!(n > 0);
    for s in (0..n as u32).take(50) {
        let label = w.state_label(s);
        assert_eq!(w.state_by_label(&label), Some(s), "label {label}");
        for a in 0..w.action_count() {
            let step = w.step(s, a);
            assert!((step.to as usize) < n && step.cost > 0.0 && step.cost.is_finite());
        }
    }
}

#[test]
fn fuzz_graph_files() {
    fuzz("graph", TEXT_TOKENS, text_bound, |b| {
        if let Ok(w) = world::GraphWorld::parse(&text(b), "fuzz.txt") {
            exercise(&w);
        }
    });
}

#[test]
fn fuzz_map_files() {
    fuzz("map", TEXT_TOKENS, text_bound, |b| {
        for moves in [Moves::Octile, Moves::Four] {
            if let Ok(w) = movingai::parse_map(&text(b), "fuzz.map", moves) {
                exercise(&w);
            }
        }
    });
}

#[test]
fn fuzz_scen_files() {
    let map = world::load(ARENA_MAP).unwrap();
    let asad::world::Layout::Grid(grid) = map.world.layout() else {
        panic!("a grid")
    };
    let grid = grid.clone();
    fuzz("scen", TEXT_TOKENS, text_bound, |b| {
        if let Ok(scenarios) = movingai::parse_scen(&text(b), "fuzz.scen") {
            for sc in &scenarios {
                let _ = movingai::scenario_labels(&grid, sc);
            }
        }
    });
}

#[test]
fn fuzz_scene_files() {
    // A scene's world is as large as its joints say (at most
    // MAX_CONFIGURATIONS): its size is what the file asks for, not a header
    // to distrust; the bound is per configuration.
    fuzz(
        "scene",
        TEXT_TOKENS,
        |len| (1 << 20) + 256 * len + 64 * (1 << 24),
        |b| {
            if let Ok(w) = world::ArmWorld::from_toml(&text(b), "fuzz.toml") {
                exercise(&w);
            }
            // The same text as an arm of any number of links.
            if let Ok(w) = world::arm::ChainArm::from_toml(&text(b), "fuzz.toml") {
                exercise(&w);
            }
        },
    );
}

#[test]
fn fuzz_change_schedules() {
    // Compiled onto an 8x8 grid and the paper's graph: the versions are
    // as large as the world, not as the file.
    let grid = world::load("grid:8x8:0.2:1").unwrap().world;
    let graph = world::load("paper-graph").unwrap().world;
    fuzz(
        "changes",
        TEXT_TOKENS,
        |len| (1 << 20) + 256 * len,
        |b| {
            use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
            if let Ok(s) = Schedule::parse(&text(b), "fuzz.toml") {
                let spec = ScheduleSpec::Given(s);
                for w in [&grid, &graph] {
                    if let Ok(mut cw) = ChangingWorld::new(&**w, "fuzz", &spec, 1000, "fuzz.toml") {
                        cw.apply_due(u64::MAX);
                        exercise(&cw);
                    }
                }
            }
        },
    );
}

/// Table inputs: raw mutations (caught by the CRC), resealed mutations, and
/// header edits with the header length and CRC fixed up, which reach every
/// check of the header and the learner state.
fn table_inputs(rng: &mut Rng, seeds: &[(String, Vec<u8>)]) -> Vec<u8> {
    match rng.random_range(0..3) {
        0 => mutate(rng, seeds, &[]),
        1 => reseal(mutate(
            rng,
            seeds,
            &["\u{0}\u{0}\u{0}\u{0}", "\u{ff}\u{ff}\u{ff}\u{ff}"],
        )),
        _ => {
            let b = &seeds[rng.random_range(0..seeds.len())].1;
            let h = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
            let mut header = b[16..16 + h].to_vec();
            let edits = [
                ("\"u16\"", "\"f64\""),
                ("\"u16\"", "\"u32\""),
                ("\"f64\"", "\"u16\""),
                ("\"format_version\":2", "\"format_version\":1"),
                ("\"format_version\":1", "\"format_version\":2"),
                ("\"states\":[", "\"states\":[\"A\","),
                ("\"actions\":[", "\"actions\":[\"9\","),
                ("\"bellman\"", "\"model\""),
                ("\"model\"", "\"paper\""),
                ("\"frontier\"", "\"anneal\""),
                ("\"steps\":", "\"steps\":1"),
                ("\"spec\":\"paper-graph\"", "\"spec\":\"paper-arm:3\""),
                ("\"text\":\"", "\"text\":\"A x A\\n"),
            ];
            let (from, to) = edits[rng.random_range(0..edits.len())];
            let s = String::from_utf8_lossy(&header).replacen(from, to, 1);
            header = s.into_bytes();
            let mut out = b[..12].to_vec();
            out.extend_from_slice(&(header.len() as u32).to_le_bytes());
            out.extend_from_slice(&header);
            out.extend_from_slice(&b[16 + h..]);
            if rng.random_bool(0.5) {
                // And a byte of the payload or state section.
                let i = rng.random_range(16 + header.len()..out.len());
                out[i] = rng.random_range(0..=255);
            }
            reseal(out)
        }
    }
}

#[test]
fn fuzz_table_files_and_checkpoints() {
    let seeds = corpus("table");
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join("fuzz.tbl");
    let cases = env_u64("ASAD_FUZZ_CASES", 400) * 3;
    let budget = Duration::from_secs(env_u64("ASAD_FUZZ_SECS", 60));
    let seed = env_u64("ASAD_FUZZ_SEED", 1);
    let mut rng = Rng::seed_from_u64(seed ^ 0x7461_626c);
    let began = Instant::now();
    let mut done = 0u64;
    let (mut accepted, mut refused) = (0, 0);
    while done < cases && began.elapsed() < budget {
        let input = if (done as usize) < seeds.len() {
            seeds[done as usize].1.clone()
        } else {
            table_inputs(&mut rng, &seeds)
        };
        done += 1;
        LARGEST.with(|l| l.set(0));
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| {
            // The plain decoder, under a memory limit...
            let plain = persist::decode(&input, Path::new("fuzz.tbl"), 1 << 24);
            if let Ok(file) = &plain {
                // ...round-trips what it accepts.
                // (as a plain table: a checkpoint's state section is not part of it)
                let again = persist::encode(file).unwrap();
                let back = persist::decode(&again, Path::new("again"), 1 << 24).unwrap();
                assert_eq!(back.table, file.table);
                assert_eq!(back.meta.states, file.meta.states);
            }
            // ...the mapped reader agrees with it...
            std::fs::write(&path, &input).unwrap();
            if let Ok(m) = persist::mapped::MappedTable::open(&path, true) {
                let file = plain.as_ref().ok();
                for f in 0..m.len().min(8) {
                    for g in 0..m.len().min(8) {
                        let d = m.get_f64(f, g);
                        if let Some(file) = file {
                            assert_eq!(d.unwrap(), file.table.get_f64(f, g));
                        }
                    }
                }
            }
            // ...and the full path, world and learner state included.
            match checkpoint::load(&path, 1 << 24) {
                Ok((c, _world)) => {
                    accepted += 1;
                    if let checkpoint::AnyCheckpoint::U16(mut c) = c {
                        let w = world::from_source(&c.meta.world).unwrap();
                        asad::learn::run_ticked(
                            &*w,
                            &mut c.learner,
                            &mut *c.explorer,
                            &mut c.rng,
                            300,
                            |_| true,
                        )
                        .unwrap();
                        c.learner.refresh();
                    }
                }
                Err(_) => refused += 1,
            }
            let _ = persist::load_with_world(&path);
        }));
        let largest = LARGEST.with(|l| l.get());
        let bound = (1 << 20) + 64 * input.len() + (1 << 24);
        let why = match outcome {
            Err(_) => Some("panicked".to_string()),
            Ok(()) if largest > bound => Some(format!("allocated {largest} bytes at once")),
            Ok(()) => None,
        };
        if let Some(why) = why {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join(format!("table-{seed}-{done}"));
            std::fs::write(&file, &input).unwrap();
            panic!(
                "table case {done} (seed {seed}) {why}; input saved to {}",
                file.display()
            );
        }
    }
    assert!(accepted >= 2, "the corpus checkpoints load");
    eprintln!(
        "table: {done} cases ({accepted} checkpoints accepted, {refused} refused) in {:?}",
        began.elapsed()
    );
}

/// Compressed first-move tables: raw mutations (stopped by the CRC) and the
/// same with the CRC recomputed, opened with and without the full check;
/// what opens answers first moves and walks on its rebuilt world.
#[test]
fn fuzz_compressed_tables() {
    use asad::compress::CompressedTable;
    fuzz(
        "cpd",
        &[
            "\u{0}\u{0}\u{0}\u{0}",
            "\u{ff}\u{ff}\u{ff}\u{ff}",
            "\"any-optimal\"",
            "\"hilbert\"",
        ],
        |len| (1 << 20) + 256 * len + (1 << 24),
        |b| {
            for bytes in [b.to_vec(), reseal(b.to_vec())] {
                for verify in [true, false] {
                    let Ok(t) = CompressedTable::from_vec(bytes.clone(), Path::new("fuzz.cpd"), verify)
                    else {
                        continue;
                    };
                    let n = t.len();
                    for f in 0..n.min(8) {
                        for g in 0..n.min(8) {
                            if let Ok(Some(a)) = t.first_move(f, g) {
                                assert!(a < t.meta().table.actions.len());
                            }
                        }
                    }
                    if let Ok(w) = t.world() {
                        for &a in t.states().iter().take(4) {
                            for &g in t.states().iter().take(4) {
                                if let Ok(p) = t.walk(&*w, a, g) {
                                    assert!(p.actions.len() <= n && p.states.last() == Some(&g));
                                }
                            }
                        }
                    }
                }
            }
        },
    );
}

/// A world stored in a table header is rebuilt from its text: the same
/// parsers, reached through `world::from_source` with every file kind.
#[test]
fn fuzz_world_sources() {
    fuzz("graph", TEXT_TOKENS, text_bound, |b| {
        for spec in ["w.txt", "w.map", "w.map:4", "w.toml", "w.scen", "w.map:x"] {
            let source = WorldSource {
                spec: spec.into(),
                text: Some(text(b)),
                changes: None,
            };
            if let Ok(w) = world::from_source(&source) {
                exercise(&*w);
            }
        }
    });
}

/// Largest single allocation made while running `f` on this thread.
fn largest_allocation(f: impl FnOnce()) -> usize {
    LARGEST.with(|l| l.set(0));
    f();
    LARGEST.with(|l| l.get())
}

/// What fuzzing found (see docs/fuzzing.md), kept as regression tests.
#[test]
fn regressions_size_fields_do_not_drive_allocation() {
    // A .map header announcing 4096 x 4096 cells over a 4-cell body
    // reserved 16 MiB before reading a row.
    let map = "type octile\nheight 4096\nwidth 4096\nmap\n....\n";
    let a = largest_allocation(|| {
        let err = movingai::parse_map(map, "huge.map", Moves::Octile).unwrap_err();
        assert!(
            err.to_string()
                .contains("huge.map:5: map row 0 has 4 cells, expected width 4096"),
            "{err}"
        );
    });
    assert!(a < 4096, "{a} bytes");

    // 3000 lines naming 6000 states and 255 actions allocated states x
    // actions (18 MiB) before finding the first missing transition.
    let graph: String = (0..3000).map(|i| format!("s{i} a{} t{i}\n", i % 255)).collect();
    let a = largest_allocation(|| {
        let err = world::GraphWorld::parse(&graph, "g.txt").unwrap_err();
        assert!(err.to_string().contains("has no transition for action"), "{err}");
    });
    assert!(a < 1 << 20, "{a} bytes");

    // A one-row table whose row is state id 1e9 sized the row index (4 GB)
    // by that id before checking it against the world.
    let w = world::load("paper-graph").unwrap();
    let t = asad::baseline::all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
    let any: asad::table::AnyTable = t.into();
    let meta = persist::TableMeta::new(&*w.world, w.source.clone(), persist::Method::Bfs, &any);
    let mut bytes = persist::encode(&persist::TableFile { meta, table: any }).unwrap();
    let ids = bytes.len() - 4 - 4 * 5;
    bytes[ids..ids + 4].copy_from_slice(&1_000_000_000u32.to_le_bytes());
    let bytes = reseal(bytes);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.tbl");
    std::fs::write(&path, &bytes).unwrap();
    let a = largest_allocation(|| {
        let err = persist::load_with_world(&path).err().unwrap();
        assert!(err.to_string().contains("row 0 is state id 1000000000"), "{err}");
    });
    assert!(a < 1 << 20, "{a} bytes");
}
