use std::path::PathBuf;

use rand::SeedableRng;

use super::*;
use crate::baseline::all_pairs_bfs;
use crate::learn::{self, ExplorerKind, Learner, Rule};
use crate::persist::{TableFile, save};
use crate::world::analysis::distance_kind_for;
use crate::{Error, world};

const ARENA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/arena.map");

/// The exact table of a world spec, as `asad solve` makes it.
fn solved(spec: &str) -> (world::LoadedWorld, AnyTable, TableMeta) {
    let w = world::load(spec).unwrap();
    let kind = distance_kind_for(&*w.world);
    let any: AnyTable =
        crate::with_distance!(kind, D => all_pairs_bfs::<D, _>(&*w.world, u128::MAX).unwrap().into());
    let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &any);
    (w, any, meta)
}

fn saved(c: &Compressed, dir: &tempfile::TempDir, name: &str) -> PathBuf {
    let path = dir.path().join(name);
    let bytes = c.save(&path).unwrap();
    assert_eq!(bytes, c.file_bytes().unwrap());
    assert_eq!(std::fs::read(&path).unwrap(), c.to_bytes().unwrap());
    path
}

/// Every first move of the file equals the table's; walks (every pair when
/// `all_walks`, else a sample) equal the table's walks.
fn same_as_table(cpd: &CompressedTable, table: &AnyTable, w: &dyn Model, all_walks: bool) {
    let n = table.len();
    assert_eq!(cpd.len(), n);
    assert_eq!(cpd.states(), table.states());
    for g in 0..n {
        for f in 0..n {
            assert_eq!(
                cpd.first_move(f, g).unwrap(),
                table.best(f, g),
                "row {f} toward {g}"
            );
        }
    }
    let step = if all_walks { 1 } else { (n / 40).max(1) };
    for g in (0..n).step_by(step) {
        for f in (0..n).step_by(step) {
            let (a, b) = (table.states()[f], table.states()[g]);
            let expected = crate::with_table!(table, t => crate::exploit::walk(w, t, a, b));
            match (cpd.walk(w, a, b), expected) {
                (Ok(got), Ok(want)) => assert_eq!(got, want, "{f} -> {g}"),
                (Err(Error::NoPath { .. }), Err(Error::NoPath { .. })) => {}
                (got, want) => panic!("{f} -> {g}: {got:?} but the table walks {want:?}"),
            }
        }
    }
}

#[test]
fn exact_tables_give_the_same_first_moves_and_walks() {
    let dir = tempfile::tempdir().unwrap();
    for (spec, all_walks) in [
        ("paper-graph", true),
        ("paper-arm:16", true),
        ("grid:12x10:0.25:3", true),
        ("grid:9x9:0.2:1:wrap", true),
        (ARENA, false),
    ] {
        let (w, table, meta) = solved(spec);
        let c = compress_table(&table, meta.clone(), &*w.world, FirstMoves::Table).unwrap();
        // Solving goal by goal compresses to the very same file.
        let kind = distance_kind_for(&*w.world);
        assert_eq!(
            compress_world(&*w.world, w.source.clone(), kind, FirstMoves::Table).unwrap(),
            c,
            "{spec}"
        );
        let path = saved(&c, &dir, "t.cpd");
        assert!(is_cpd(&path));
        for verify in [true, false] {
            let cpd = CompressedTable::open(&path, verify).unwrap();
            assert_eq!(cpd.meta(), &c.meta);
            let world = cpd.world().unwrap();
            same_as_table(&cpd, &table, &*world, all_walks);
        }
        // From the table file through its memory map: the same again.
        let tbl = dir.path().join("t.tbl");
        save(&tbl, &TableFile { meta, table }).unwrap();
        assert!(!is_cpd(&tbl));
        let mapped = MappedTable::open(&tbl, true).unwrap();
        assert_eq!(
            compress_mapped(&mapped, &*w.world, &tbl, FirstMoves::Table).unwrap(),
            c,
            "{spec}"
        );
    }
}

#[test]
fn any_optimal_first_moves_walk_as_far_as_the_table_says_in_fewer_runs() {
    let dir = tempfile::tempdir().unwrap();
    for spec in ["paper-graph", "paper-arm:16", "grid:12x10:0.25:3", ARENA] {
        let (w, table, meta) = solved(spec);
        let exact = compress_table(&table, meta.clone(), &*w.world, FirstMoves::Table).unwrap();
        let c = compress_table(&table, meta.clone(), &*w.world, FirstMoves::AnyOptimal).unwrap();
        assert_eq!(c.meta.first_moves, FirstMoves::AnyOptimal);
        assert!(
            c.meta.runs <= exact.meta.runs,
            "{spec}: {} > {}",
            c.meta.runs,
            exact.meta.runs
        );
        let kind = distance_kind_for(&*w.world);
        assert_eq!(
            compress_world(&*w.world, w.source.clone(), kind, FirstMoves::AnyOptimal).unwrap(),
            c,
            "{spec}"
        );
        let tbl = dir.path().join("t.tbl");
        save(
            &tbl,
            &TableFile {
                meta,
                table: table.clone(),
            },
        )
        .unwrap();
        let mapped = MappedTable::open(&tbl, true).unwrap();
        assert_eq!(
            compress_mapped(&mapped, &*w.world, &tbl, FirstMoves::AnyOptimal).unwrap(),
            c,
            "{spec}"
        );
        let cpd = CompressedTable::from_vec(c.to_bytes().unwrap(), Path::new("t.cpd"), true).unwrap();
        let n = table.len();
        let step = if n > 1000 { 37 } else { 1 };
        for f in (0..n).step_by(step) {
            for g in 0..n {
                let (a, b) = (table.states()[f], table.states()[g]);
                let d = table.get_f64(f, g);
                match cpd.walk(&*w.world, a, b) {
                    Ok(p) => assert!((p.cost - d).abs() < 1e-9, "{spec} {f} -> {g}: {} vs {d}", p.cost),
                    Err(Error::NoPath { .. }) => assert!(d.is_infinite()),
                    Err(e) => panic!("{spec} {f} -> {g}: {e}"),
                }
            }
        }
    }
}

#[test]
fn a_learned_table_in_discovery_order_compresses_exactly() {
    // A learned table's rows are in the order the walk found them, and it
    // is not exact after a short walk: the file keeps its actions anyway.
    let w = world::load("paper-arm:16").unwrap();
    for steps in [300, 5_000, 60_000] {
        let mut learner = Learner::<u16>::new(Rule::Forward, w.world.action_count());
        let mut rng = crate::SeededRng::seed_from_u64(7);
        learn::run(
            &*w.world,
            &mut learner,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            steps,
            |_| {},
        )
        .unwrap();
        let table: AnyTable = learner.table().clone().into();
        let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Learn, &table);
        let c = compress_table(&table, meta, &*w.world, FirstMoves::Table).unwrap();
        let cpd = CompressedTable::from_vec(c.to_bytes().unwrap(), Path::new("l.cpd"), true).unwrap();
        let n = table.len();
        for g in 0..n {
            for f in 0..n {
                assert_eq!(cpd.first_move(f, g).unwrap(), table.best(f, g));
            }
        }
        // Where the table's walk succeeds, the compressed walk is the same.
        for (f, g) in (0..n).flat_map(|f| (0..n).map(move |g| (f, g))).step_by(7) {
            let (a, b) = (table.states()[f], table.states()[g]);
            let want = crate::with_table!(&table, t => crate::exploit::walk(&*w.world, t, a, b));
            if let Ok(want) = want {
                assert_eq!(cpd.walk(&*w.world, a, b).unwrap(), want);
            }
        }
    }
}

#[test]
fn dfs_order_shortens_the_runs_of_a_learned_table() {
    let w = world::load("paper-arm:32").unwrap();
    let (_, exact, _) = solved("paper-arm:32");
    // The exact table with its rows shuffled, as a walk would find them.
    let n = exact.len();
    let mut ids: Vec<StateId> = exact.states().to_vec();
    let mut rng = crate::SeededRng::seed_from_u64(3);
    rand::seq::SliceRandom::shuffle(&mut ids[..], &mut rng);
    let ranks_of = |order| build::ranks(order, &*w.world, &ids);
    let mut scratch = vec![0u8; n];
    let mut count = |rank: &[u32]| {
        let mut runs = Vec::new();
        let mut slice = vec![0u8; n];
        for g in 0..n {
            let goal = exact.row_of(ids[g]).unwrap();
            for (r, &s) in ids.iter().enumerate() {
                slice[r] = exact
                    .best(exact.row_of(s).unwrap(), goal)
                    .map_or(255, |a| a as u8);
            }
            build::push_runs(&slice, rank, &mut scratch, &mut runs);
        }
        runs.len()
    };
    let (dfs, rows) = (count(&ranks_of(Order::Dfs)), count(&ranks_of(Order::Rows)));
    assert!(dfs * 3 < rows, "dfs {dfs} runs, rows {rows}");
}

#[test]
fn truncated_or_flipped_files_are_refused() {
    let (w, table, meta) = solved("paper-graph");
    let bytes = compress_table(&table, meta, &*w.world, FirstMoves::Table)
        .unwrap()
        .to_bytes()
        .unwrap();
    let path = Path::new("x.cpd");
    assert!(CompressedTable::from_vec(bytes.clone(), path, true).is_ok());
    for len in 0..bytes.len() {
        let err = CompressedTable::from_vec(bytes[..len].to_vec(), path, true)
            .err()
            .unwrap();
        assert!(matches!(err, Error::CorruptTable { .. }), "{len}: {err}");
        assert!(err.to_string().contains("x.cpd"), "{err}");
    }
    for i in 0..bytes.len() {
        for bit in [0, 3, 7] {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            let err = CompressedTable::from_vec(b, path, true).err().unwrap();
            assert!(matches!(err, Error::CorruptTable { .. }), "byte {i}: {err}");
        }
    }
    let short = CompressedTable::from_vec(bytes[..10].to_vec(), path, true)
        .err()
        .unwrap();
    assert!(short.to_string().contains("truncated"), "{short}");
    let flipped = {
        let mut b = bytes.clone();
        let last = b.len() - 5;
        b[last] ^= 1;
        CompressedTable::from_vec(b, path, true).err().unwrap()
    };
    assert!(flipped.to_string().contains("checksum mismatch"), "{flipped}");
    let mut newer = bytes.clone();
    newer[8] = 2;
    let err = CompressedTable::from_vec(newer, path, false).err().unwrap();
    assert!(
        err.to_string().contains("version 2, written by a newer asad"),
        "{err}"
    );
    let err = CompressedTable::from_vec(b"ASADTBL\n\x01\0\0\0\0\0\0\0\0\0\0\0".to_vec(), path, true)
        .err()
        .unwrap();
    assert!(err.to_string().contains("ASADCPD magic"), "{err}");
}

#[test]
fn without_the_checksum_a_bad_action_is_an_error_not_a_crash() {
    let (w, table, meta) = solved("paper-arm:12");
    let c = compress_table(&table, meta, &*w.world, FirstMoves::Table).unwrap();
    let mut bytes = c.to_bytes().unwrap();
    let runs_at = bytes.len() - 4 - 4 * c.runs.runs.len();
    bytes[runs_at] = 200; // the action of goal 0's first run
    let err = CompressedTable::from_vec(bytes.clone(), Path::new("a.cpd"), true)
        .err()
        .unwrap();
    assert!(err.to_string().contains("checksum mismatch"), "{err}");
    let cpd = CompressedTable::from_vec(bytes, Path::new("a.cpd"), false).unwrap();
    let rank0 = c.rank.iter().position(|&r| r == 0).unwrap();
    let err = cpd.first_move(rank0, 0).unwrap_err();
    assert!(err.to_string().contains("best action 200"), "{err}");
    assert!(matches!(
        cpd.first_move(0, cpd.len()),
        Err(Error::RowOutOfRange { .. })
    ));
}

#[test]
fn a_table_beyond_the_rank_bits_is_refused() {
    let err = build::check_rows(MAX_ROWS + 1).unwrap_err();
    assert!(err.to_string().contains("at most 16777216 rows"), "{err}");
    assert!(build::check_rows(MAX_ROWS).is_ok());
}

/// The measurement docs/scale.md quotes (goal slices against source rows):
/// `cargo test --lib measure_source_major -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_source_major() {
    for spec in ["grid:64x64:0.2:1", "grid:64x64:0.05:1", ARENA, "paper-arm:64"] {
        let (w, table, _) = solved(spec);
        let n = table.len();
        let ids = table.states().to_vec();
        for order in build::candidates(&*w.world) {
            let rank = build::ranks(*order, &*w.world, &ids);
            let mut scratch = vec![0u8; n];
            let (mut goal_major, mut source_major) = (Vec::new(), Vec::new());
            let mut slice = vec![0u8; n];
            for g in 0..n {
                for (s, x) in slice.iter_mut().enumerate() {
                    *x = table.best(s, g).map_or(255, |a| a as u8);
                }
                build::push_runs(&slice, &rank, &mut scratch, &mut goal_major);
                for (t, x) in slice.iter_mut().enumerate() {
                    *x = table.best(g, t).map_or(255, |a| a as u8);
                }
                build::push_runs(&slice, &rank, &mut scratch, &mut source_major);
            }
            eprintln!(
                "{spec} {order:?}: goal-major {} source-major {} per row",
                goal_major.len() / n,
                source_major.len() / n
            );
        }
    }
}
