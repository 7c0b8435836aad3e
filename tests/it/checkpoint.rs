//! Checkpoints in-process: a run stopped at a tick, saved, loaded and
//! continued gives bit for bit the table (and the whole learner state) of
//! the run that was never stopped, for every rule, explorer and distance type.

use std::path::Path;

use asad::learn::TICK;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::AnyTable;
use asad::train::checkpoint::{self, AnyCheckpoint, Checkpoint, Run};
use asad::world::{self, LoadedWorld, WorldSource};
use asad::{Distance, Error, SeededRng, Table};
use rand::SeedableRng;

use crate::common::reseal;

/// A graph with fractional costs, so that tables use `f64`.
const REAL_GRAPH: &str = "\
A x B 1.5\nA y C 0.25\nB x C 2\nB y A 1\nC x D 0.5\nC y B 3\nD x A 1.25\nD y D 1\n";

fn real_graph() -> LoadedWorld {
    let source = WorldSource {
        spec: "real.txt".into(),
        text: Some(REAL_GRAPH.into()),
        changes: None,
    };
    LoadedWorld {
        world: world::from_source(&source).unwrap(),
        source,
    }
}

/// The whole learner state as bytes: the table file's payload and the
/// learner-state section (the plan is left out).
fn state_bytes<D: Distance>(
    l: &Learner<D>,
    kind: ExplorerKind,
    e: &dyn learn::Explorer<D>,
    rng: &SeededRng,
) -> Vec<u8>
where
    Table<D>: Into<AnyTable>,
{
    let run = Run {
        learner: l,
        explorer_kind: kind,
        explorer: e,
        rng,
    };
    checkpoint::encode_state(&run, &serde_json::Value::Null).unwrap()
}

fn payload<D: Distance>(w: &LoadedWorld, t: &Table<D>) -> Vec<u8>
where
    Table<D>: Into<AnyTable>,
{
    let any: AnyTable = t.clone().into();
    let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Learn, &any);
    persist::encode(&TableFile { meta, table: any }).unwrap()
}

fn unwrap<D: Distance + 'static>(c: AnyCheckpoint) -> Checkpoint<D> {
    let any: Box<dyn std::any::Any> = match c {
        AnyCheckpoint::U16(c) => Box::new(c),
        AnyCheckpoint::U32(c) => Box::new(c),
        AnyCheckpoint::F64(c) => Box::new(c),
        AnyCheckpoint::Octile(c) => Box::new(c),
        _ => unreachable!(),
    };
    *any.downcast::<Checkpoint<D>>()
        .expect("the expected distance type")
}

/// Runs `steps` straight, and again stopped after `stop_tick` ticks,
/// checkpointed to disk, loaded and continued; asserts that both end in the
/// same state. Returns the stopped run's step count.
fn straight_vs_resumed<D: Distance>(
    w: &LoadedWorld,
    rule: Rule,
    kind: ExplorerKind,
    seed: u64,
    steps: u64,
    stop_tick: u64,
) -> u64
where
    Table<D>: Into<AnyTable>,
{
    let consolidate = !matches!(rule, Rule::Paper | Rule::Model);
    let fresh = || Learner::<D>::new(rule, w.world.action_count()).with_consolidation(consolidate);

    let mut a = fresh();
    let mut ea = kind.build::<D>();
    let mut ra = SeededRng::seed_from_u64(seed);
    let taken = asad::learn::run_ticked(&*w.world, &mut a, &mut *ea, &mut ra, steps, |_| true).unwrap();
    assert_eq!(taken, steps);

    let mut b = fresh();
    let mut eb = kind.build::<D>();
    let mut rb = SeededRng::seed_from_u64(seed);
    let mut ticks = 0;
    let first = asad::learn::run_ticked(&*w.world, &mut b, &mut *eb, &mut rb, steps, |t| {
        ticks += 1;
        assert_eq!(t.learner.steps() % TICK, 0);
        ticks < stop_tick
    })
    .unwrap();
    assert_eq!(first, stop_tick * TICK, "stopped at the requested tick");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.ckpt");
    let plan = serde_json::json!({"steps_total": steps});
    let run = Run {
        learner: &b,
        explorer_kind: kind,
        explorer: &*eb,
        rng: &rb,
    };
    checkpoint::save(&path, &*w.world, w.source.clone(), run, seed, &plan).unwrap();
    drop((b, eb, rb));

    let (loaded, _world) = checkpoint::load(&path, u128::MAX).unwrap();
    let mut c = unwrap::<D>(loaded);
    assert_eq!(c.plan, plan);
    assert_eq!(c.meta.steps, Some(first));
    assert_eq!(c.meta.seed, Some(seed));
    let rest = asad::learn::run_ticked(
        &*w.world,
        &mut c.learner,
        &mut *c.explorer,
        &mut c.rng,
        steps - first,
        |_| true,
    )
    .unwrap();
    assert_eq!(first + rest, steps);

    let what = format!("{} {rule:?} {kind:?} seed {seed}", w.source.spec);
    assert_eq!(c.learner.steps(), a.steps(), "{what}");
    assert_eq!(
        state_bytes(&c.learner, kind, &*c.explorer, &c.rng),
        state_bytes(&a, kind, &*ea, &ra),
        "{what}: learner state"
    );
    a.refresh();
    c.learner.refresh();
    assert_eq!(
        payload(w, c.learner.table()),
        payload(w, a.table()),
        "{what}: table"
    );
    first
}

#[test]
fn every_rule_and_explorer_resumes_bit_identically() {
    let grid = world::load("grid:12x12:0.2:3").unwrap();
    for rule in Rule::ALL {
        for kind in ExplorerKind::ALL {
            for seed in [1, 2] {
                straight_vs_resumed::<u16>(&grid, rule, kind, seed, 5 * TICK + 77, 1 + seed);
            }
        }
    }
}

#[test]
fn every_distance_type_resumes_bit_identically() {
    let paper = world::load("paper-graph").unwrap();
    let real = real_graph();
    let source = WorldSource {
        spec: "small.map".into(),
        text: Some(crate::worlds::SMALL_OCTILE.into()),
        changes: None,
    };
    let octile = LoadedWorld {
        world: world::from_source(&source).unwrap(),
        source,
    };
    for rule in Rule::ALL {
        for kind in [
            ExplorerKind::Anneal,
            ExplorerKind::Frontier,
            ExplorerKind::Different,
        ] {
            straight_vs_resumed::<u16>(&paper, rule, kind, 3, 3 * TICK + 5, 2);
            straight_vs_resumed::<u32>(&paper, rule, kind, 4, 3 * TICK + 5, 1);
            straight_vs_resumed::<f64>(&real, rule, kind, 5, 3 * TICK + 5, 2);
            straight_vs_resumed::<asad::distance::Octile>(&octile, rule, kind, 6, 3 * TICK + 5, 2);
        }
    }
}

#[test]
fn run_ticked_walks_like_run() {
    // The same walk as learn::run, which refreshes once at the end.
    let w = world::load("paper-arm:10").unwrap();
    for rule in Rule::ALL {
        let mut a = Learner::<u16>::new(rule, 4);
        let mut b = a.clone();
        let (mut ra, mut rb) = (SeededRng::seed_from_u64(9), SeededRng::seed_from_u64(9));
        let mut ea = ExplorerKind::Anneal.build::<u16>();
        let mut eb = ExplorerKind::Anneal.build::<u16>();
        learn::run(&*w.world, &mut a, &mut *ea, &mut ra, 20_000, |_| {}).unwrap();
        asad::learn::run_ticked(&*w.world, &mut b, &mut *eb, &mut rb, 20_000, |_| true).unwrap();
        b.refresh();
        assert_eq!(a.table(), b.table(), "{rule:?}");
    }
}

#[test]
fn a_checkpoint_is_a_usable_table() {
    let w = world::load("paper-graph").unwrap();
    let mut l = Learner::<u16>::new(Rule::Model, 2);
    let mut e = ExplorerKind::Random.build::<u16>();
    let mut rng = SeededRng::seed_from_u64(1);
    asad::learn::run_ticked(&*w.world, &mut l, &mut *e, &mut rng, 300, |_| true).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.ckpt");
    let run = Run {
        learner: &l,
        explorer_kind: ExplorerKind::Random,
        explorer: &*e,
        rng: &rng,
    };
    checkpoint::save(
        &path,
        &*w.world,
        w.source.clone(),
        run,
        1,
        &serde_json::Value::Null,
    )
    .unwrap();
    // Loads as a plain table, the model learner's table refreshed.
    let (file, _) = persist::load_with_world(&path).unwrap();
    let mut refreshed = l.clone();
    refreshed.refresh();
    assert_eq!(file.table, AnyTable::U16(refreshed.table().clone()));
    assert_eq!(file.meta.format_version, persist::CHECKPOINT_VERSION);
    // ...while the checkpoint keeps the unrefreshed one to resume from.
    let c = unwrap::<u16>(checkpoint::load(&path, u128::MAX).unwrap().0);
    assert_eq!(c.learner.table(), l.table());
}

#[test]
fn a_plain_table_is_not_a_checkpoint() {
    let w = world::load("paper-graph").unwrap();
    let t = asad::baseline::all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.tbl");
    persist::save(
        &path,
        &TableFile {
            meta: TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &t.clone().into()),
            table: t.into(),
        },
    )
    .unwrap();
    let err = checkpoint::load(&path, u128::MAX).err().unwrap();
    assert!(err.to_string().contains("not a checkpoint"), "{err}");
}

fn small_checkpoint(dir: &Path, rule: Rule, kind: ExplorerKind) -> Vec<u8> {
    let w = world::load("paper-graph").unwrap();
    let mut l = Learner::<u16>::new(rule, 2);
    let mut e = kind.build::<u16>();
    let mut rng = SeededRng::seed_from_u64(1);
    asad::learn::run_ticked(&*w.world, &mut l, &mut *e, &mut rng, 2 * TICK, |_| true).unwrap();
    let path = dir.join("small.ckpt");
    let run = Run {
        learner: &l,
        explorer_kind: kind,
        explorer: &*e,
        rng: &rng,
    };
    checkpoint::save(
        &path,
        &*w.world,
        w.source.clone(),
        run,
        1,
        &serde_json::Value::Null,
    )
    .unwrap();
    std::fs::read(&path).unwrap()
}

/// Every single-byte change of the learner-state section, CRC resealed so
/// that the section's own checks are what is tested: refused with a clean
/// error or accepted, never a panic; and whatever is accepted can run on.
#[test]
fn a_tampered_learner_state_is_refused_or_harmless() {
    let dir = tempfile::tempdir().unwrap();
    let w = world::load("paper-graph").unwrap();
    for (rule, kind) in [
        (Rule::Model, ExplorerKind::Frontier),
        (Rule::Both, ExplorerKind::Anneal),
    ] {
        let good = small_checkpoint(dir.path(), rule, kind);
        let file = persist::decode_with_state(&good, Path::new("c"), u128::MAX).unwrap();
        let section_len = file.1.unwrap().len();
        let section_start = good.len() - 4 - section_len;
        let path = dir.path().join("bad.ckpt");
        let (mut refused, mut accepted) = (0, 0);
        for i in section_start..good.len() - 4 {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut b = good.clone();
                b[i] ^= flip;
                std::fs::write(&path, reseal(b)).unwrap();
                match checkpoint::load(&path, u128::MAX) {
                    Err(Error::CorruptTable { message, .. }) => {
                        assert!(message.starts_with("learner state: "), "{message}");
                        refused += 1;
                    }
                    Err(e) => panic!("byte {i}: wrong error kind {e}"),
                    Ok((c, _)) => {
                        accepted += 1;
                        let mut c = unwrap::<u16>(c);
                        asad::learn::run_ticked(
                            &*w.world,
                            &mut c.learner,
                            &mut *c.explorer,
                            &mut c.rng,
                            500,
                            |_| true,
                        )
                        .unwrap();
                        c.learner.refresh();
                        c.learner.consolidate();
                    }
                }
            }
        }
        assert!(
            refused > 0 && accepted > 0,
            "{refused} refused, {accepted} accepted"
        );
        // Cut short by one byte (length fields adjusted): refused.
        let mut b = good.clone();
        b.remove(good.len() - 5);
        let at = section_start - 8;
        b[at..at + 8].copy_from_slice(&(section_len as u64 - 1).to_le_bytes());
        std::fs::write(&path, reseal(b)).unwrap();
        let err = checkpoint::load(&path, u128::MAX).err().unwrap();
        assert!(err.to_string().contains("learner state"), "{err}");
    }
}
