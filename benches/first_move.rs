//! Criterion benchmarks: first-move queries, a compressed first-move table
//! (`.cpd`, memory-mapped) against the uncompressed table (in memory, and
//! memory-mapped from its file), on 4,096 seeded random pairs.
//!
//! `cargo bench --features bench --bench first_move` — figures in
//! docs/benchmarks.md and docs/scale.md. `ASAD_BENCH_MAP=FILE.map` adds an
//! octile map of your own (the arena of tests/data is always measured).

use std::hint::black_box;
use std::time::Duration;

use asad::baseline::all_pairs_bfs;
use asad::compress::{self, CompressedTable, FirstMoves};
use asad::persist::mapped::MappedTable;
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::AnyTable;
use asad::world::{self, analysis::distance_kind_for};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};

const PAIRS: usize = 4096;

fn first_moves(c: &mut Criterion) {
    let mut specs = vec![
        "paper-arm:64".to_string(),
        "grid:128x128:0.2:1".to_string(),
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/arena.map").to_string(),
    ];
    if let Ok(map) = std::env::var("ASAD_BENCH_MAP") {
        specs.push(map);
    }
    let dir = tempfile::tempdir().unwrap();
    for spec in specs {
        let w = world::load(&spec).unwrap();
        let kind = distance_kind_for(&*w.world);
        let table: AnyTable =
            asad::with_distance!(kind, D => all_pairs_bfs::<D, _>(&*w.world, u128::MAX).unwrap().into());
        let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &table);
        let tbl = dir.path().join("t.tbl");
        persist::save(
            &tbl,
            &TableFile {
                meta: meta.clone(),
                table: table.clone(),
            },
        )
        .unwrap();
        let mapped = MappedTable::open(&tbl, false).unwrap();
        let n = table.len();
        let mut rng = asad::SeededRng::seed_from_u64(5);
        let pairs: Vec<(usize, usize)> = (0..PAIRS)
            .map(|_| (rng.random_range(0..n), rng.random_range(0..n)))
            .collect();
        let name = spec.rsplit('/').next().unwrap().to_string();
        let mut g = c.benchmark_group(format!("first-move/{name}"));
        g.throughput(Throughput::Elements(PAIRS as u64));
        g.sample_size(20).measurement_time(Duration::from_secs(3));
        g.bench_function("table-in-memory", |b| {
            b.iter(|| {
                pairs
                    .iter()
                    .map(|&(f, t)| table.best(f, t).map_or(0, |a| a + 1))
                    .sum::<usize>()
            })
        });
        g.bench_function("table-file-mapped", |b| {
            b.iter(|| {
                pairs
                    .iter()
                    .map(|&(f, t)| mapped.best(f, t).unwrap().map_or(0, |a| a + 1))
                    .sum::<usize>()
            })
        });
        for moves in [FirstMoves::Table, FirstMoves::AnyOptimal] {
            let cpd_path = dir.path().join("t.cpd");
            let c = compress::compress_table(&table, meta.clone(), &*w.world, moves).unwrap();
            c.save(&cpd_path).unwrap();
            let cpd = CompressedTable::open(&cpd_path, true).unwrap();
            eprintln!(
                "{name} {moves:?}: {n} states, {} runs, {} bytes, {:.4} bytes per pair (table file {} bytes)",
                cpd.runs(),
                cpd.file_bytes(),
                cpd.file_bytes() as f64 / (n as f64 * n as f64),
                std::fs::metadata(&tbl).unwrap().len()
            );
            let label = match moves {
                FirstMoves::Table => "cpd-mapped",
                _ => "cpd-any-optimal-mapped",
            };
            g.bench_function(label, |b| {
                b.iter(|| {
                    pairs
                        .iter()
                        .map(|&(f, t)| black_box(&cpd).first_move(f, t).unwrap().map_or(0, |a| a + 1))
                        .sum::<usize>()
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, first_moves);
criterion_main!(benches);
