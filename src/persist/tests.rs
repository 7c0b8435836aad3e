//! The file format as a whole: round trips, and every kind of damage refused.

use std::path::Path;

use super::layout::read_u32;
use super::*;
use crate::baseline::all_pairs_bfs;
use crate::distance::{Distance, DistanceKind};
use crate::error::Error;
use crate::learn::{self, Learner};
use crate::learn::{ExplorerKind, Rule};
use crate::table::{AnyTable, Table};
use crate::world;
use rand::SeedableRng;

fn paper() -> world::LoadedWorld {
    world::load("paper-graph").unwrap()
}

fn file_of(table: AnyTable, method: Method) -> TableFile {
    let w = paper();
    let meta = TableMeta::new(&*w.world, w.source, method, &table);
    TableFile { meta, table }
}

fn learned<D: Distance>(steps: u64) -> Table<D> {
    let w = paper().world;
    let mut l = Learner::<D>::new(Rule::Paper, w.action_count());
    let mut rng = crate::rng::SeededRng::seed_from_u64(3);
    learn::run(
        &*w,
        &mut l,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        steps,
        |_| {},
    )
    .unwrap();
    l.into_table()
}

fn small_file() -> Vec<u8> {
    // Few steps: some entries stay unknown, so both kinds of entry are stored.
    let t = learned::<u16>(6);
    assert!(t.known_pairs().count() < t.len() * t.len());
    encode(&file_of(t.into(), Method::Learn)).unwrap()
}

#[test]
fn round_trips_every_distance_type() {
    let w = paper().world;
    let tables: Vec<AnyTable> = vec![
        learned::<u16>(40).into(),
        learned::<u32>(40).into(),
        learned::<f64>(40).into(),
        all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap().into(),
        all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap().into(),
    ];
    for table in tables {
        let mut file = file_of(table, Method::Learn);
        file.meta.rule = Some(Rule::Paper);
        file.meta.seed = Some(3);
        let bytes = encode(&file).unwrap();
        let back = decode(&bytes, Path::new("t.tbl"), u128::MAX).unwrap();
        assert_eq!(back, file);
    }
}

#[test]
fn save_then_load_with_world() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.tbl");
    let file = file_of(learned::<u16>(500).into(), Method::Learn);
    save(&path, &file).unwrap();
    // Saving again replaces the file and leaves no temporary behind.
    save(&path, &file).unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("t.tbl")]);
    let (back, w) = load_with_world(&path).unwrap();
    assert_eq!(back, file);
    assert_eq!(w.state_count(), 5);
}

#[test]
fn save_into_missing_directory_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/t.tbl");
    let err = save(&path, &file_of(learned::<u16>(10).into(), Method::Learn)).unwrap_err();
    assert!(matches!(err, Error::Io { .. }), "{err}");
    assert!(err.to_string().contains("no/such/dir"), "{err}");
}

fn expect_corrupt(bytes: &[u8], what: &str) -> String {
    match decode(bytes, Path::new("t.tbl"), u128::MAX) {
        Err(Error::CorruptTable { message, .. }) => message,
        Err(e) => panic!("{what}: wrong error kind: {e}"),
        Ok(_) => panic!("{what}: accepted"),
    }
}

#[test]
fn every_single_bit_flip_is_detected() {
    let bytes = small_file();
    for bit in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        expect_corrupt(&b, &format!("bit {bit}"));
    }
}

#[test]
fn every_truncation_is_detected() {
    let bytes = small_file();
    for len in 0..bytes.len() {
        let m = expect_corrupt(&bytes[..len], &format!("length {len}"));
        if len >= PREFIX_LEN + CRC_LEN {
            assert_eq!(m, "checksum mismatch: the file is corrupted or truncated");
        }
    }
    let mut longer = bytes.clone();
    longer.push(0);
    expect_corrupt(&longer, "one byte appended");
}

/// Recomputes the CRC so that a test reaches the checks behind it.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let end = bytes.len() - CRC_LEN;
    let crc = crc32fast::hash(&bytes[..end]);
    bytes[end..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

#[test]
fn other_versions_and_files_are_refused() {
    let mut bytes = small_file();
    bytes[8..12].copy_from_slice(&5u32.to_le_bytes());
    assert_eq!(
        expect_corrupt(&reseal(bytes), "version 5"),
        "format version 5, written by a newer asad; this asad reads versions 1 (tables), 2 (checkpoints), 3 and 4 (the same, of worlds that changed)"
    );
    // A table of an unchanged world numbered as one of a changed world.
    let mut bytes = small_file();
    bytes[8..12].copy_from_slice(&3u32.to_le_bytes());
    assert!(
        expect_corrupt(&reseal(bytes), "version 3")
            .contains("the header says format version 1 but the file says 3")
    );
    assert!(expect_corrupt(b"A 1 A\nA 2 E\nB 1 A\n", "graph text").starts_with("not an asad table file"));
    assert!(expect_corrupt(b"", "empty").starts_with("not an asad table file"));
    assert!(expect_corrupt(b"ASADTBL\n\x01", "short").contains("truncated"));
}

#[test]
fn checks_behind_the_crc_hold() {
    let good = small_file();
    let header_len = read_u32(&good, 12) as usize;

    let mut b = good.clone();
    b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(expect_corrupt(&reseal(b), "header length").starts_with("header length"));

    let mut b = good.clone();
    b[PREFIX_LEN] = b'[';
    assert!(expect_corrupt(&reseal(b), "json").starts_with("the header is not valid"));

    // A header claiming a huge number of states is refused by length, before
    // anything is allocated.
    let file = decode(&good, Path::new("t"), u128::MAX).unwrap();
    let mut meta = file.meta.clone();
    meta.states = vec!["x".into(); 100_000];
    let header = serde_json::to_vec(&meta).unwrap();
    let mut b = good[..12].to_vec();
    b.extend_from_slice(&(header.len() as u32).to_le_bytes());
    b.extend_from_slice(&header);
    b.extend_from_slice(&good[PREFIX_LEN + header_len..]);
    assert!(expect_corrupt(&reseal(b), "states").starts_with("the payload is"));

    // A best action beyond the world's actions.
    let mut b = good.clone();
    let n = file.table.len();
    b[PREFIX_LEN + header_len + n * n * 2] = 7;
    assert!(expect_corrupt(&reseal(b), "action").starts_with("best action 7"));

    // A zero distance.
    let mut b = good.clone();
    b[PREFIX_LEN + header_len..PREFIX_LEN + header_len + 2].copy_from_slice(&[0, 0]);
    assert!(expect_corrupt(&reseal(b), "zero").contains("distances are positive"));

    // Two rows with the same state.
    let mut b = good.clone();
    let ids = b.len() - CRC_LEN - 4 * n;
    let first: [u8; 4] = b[ids..ids + 4].try_into().unwrap();
    b[ids + 4..ids + 8].copy_from_slice(&first);
    assert!(expect_corrupt(&reseal(b), "dup").contains("are both state id"));

    // A huge state id is refused by the memory limit, not allocated.
    let mut b = good.clone();
    b[ids..ids + 4].copy_from_slice(&(u32::MAX - 1).to_le_bytes());
    let err = decode(&reseal(b), Path::new("t"), DEFAULT_LOAD_LIMIT).unwrap_err();
    assert!(matches!(err, Error::TooLarge { .. }), "{err}");
}

#[test]
fn a_table_of_another_world_is_refused() {
    let good = small_file();
    let mut file = decode(&good, Path::new("t"), u128::MAX).unwrap();
    file.meta.states.swap(0, 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.tbl");
    save(&path, &file).unwrap();
    let err = load_with_world(&path).err().unwrap();
    assert!(err.to_string().contains("row 0 is labelled"), "{err}");

    file.meta.states.swap(0, 1);
    file.meta.actions = vec!["x".into(), "y".into()];
    save(&path, &file).unwrap();
    let err = load_with_world(&path).err().unwrap();
    assert!(err.to_string().contains("actions [x, y]"), "{err}");
}

#[test]
fn inconsistent_metadata_is_not_written() {
    let mut file = file_of(learned::<u16>(40).into(), Method::Learn);
    file.meta.distance = DistanceKind::F64;
    assert!(encode(&file).is_err());
}

/// Files of a megabyte and more are loaded from a map whose pages are let
/// go as they are decoded: the table comes back whole, and damage anywhere
/// is still refused, by every loader.
#[test]
fn mapped_loads_give_the_table_and_refuse_damage() {
    let w = world::load("grid:26x26:0:1").unwrap();
    let table = all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
    assert!(table.len() * table.len() * 3 > 1 << 20, "big enough to be mapped");
    let meta = TableMeta::new(&*w.world, w.source, Method::Bfs, &table.clone().into());
    let file = TableFile {
        meta,
        table: table.into(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.tbl");
    save(&path, &file).unwrap();
    assert_eq!(load(&path).unwrap(), file);
    let (back, _, world) = load_all(&path, DEFAULT_LOAD_LIMIT).unwrap();
    assert_eq!(back, file);
    assert_eq!(world.state_count(), 26 * 26);

    let good = std::fs::read(&path).unwrap();
    let damaged = dir.path().join("damaged.tbl");
    for at in [20, good.len() / 3, good.len() / 2, good.len() - 9] {
        let mut bytes = good.clone();
        bytes[at] ^= 0x10;
        std::fs::write(&damaged, &bytes).unwrap();
        for err in [load(&damaged).err(), load_with_world(&damaged).err()] {
            let err = err.expect("damage accepted");
            assert!(matches!(err, Error::CorruptTable { .. }), "byte {at}: {err}");
        }
    }
    std::fs::write(&damaged, &good[..good.len() - 1000]).unwrap();
    let err = load(&damaged).unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
}

/// A table written by several threads in place is byte for byte the file
/// written in one stream, checksum included, however the rows are split.
#[cfg(unix)]
#[test]
fn split_writes_are_the_streamed_bytes() {
    let w = world::load("grid:9x7:0.2:3").unwrap();
    let table = all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
    let meta = TableMeta::new(&*w.world, w.source, Method::Bfs, &table.clone().into());
    let state = [7u8, 1, 2, 3];
    for state in [None, Some(&state[..])] {
        let encoder = encoding::Encoder::new(&meta, &table, state).unwrap();
        let mut streamed = Vec::new();
        encoder.write_to(&mut streamed).unwrap();
        for threads in [1, 2, 3, 7, table.len()] {
            let file = tempfile::tempfile().unwrap();
            encoder.write_split(&file, threads).unwrap();
            let mut split = Vec::new();
            std::io::Read::read_to_end(&mut &file, &mut split).unwrap();
            assert_eq!(split, streamed, "{threads} threads");
        }
    }
}
