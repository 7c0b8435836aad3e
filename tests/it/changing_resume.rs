//! Checkpoint and resume of a life in a changing world (`asad live`,
//! `asad learn --changes`): a life stopped before a change, or after one,
//! and resumed from its checkpoint ends with the same report, the same
//! table file and the same final checkpoint as the life never stopped; the
//! table file is of the world as changed, and what cannot be resumed is
//! refused by name.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use asad::learn::{ExplorerKind, Rule};
use asad::train::changing::{LifeOutcome, LiveConfig, LiveFiles, LiveReport, live_saved, load_life};
use asad::train::checkpoint::{self, AnyCheckpoint};
use asad::world::changing::{ChangingWorld, ScheduleSpec};
use asad::world::{self, ChangesSource, Model, World};

use crate::common::{fails, ok_in};

const STEPS: u64 = 60_000;

fn config(rule: Rule, drive: bool) -> LiveConfig {
    LiveConfig {
        rule,
        explorer: ExplorerKind::Recent,
        consolidate: rule != Rule::Model,
        seed: 4,
        steps: STEPS,
        drive,
        warmup: 10_000,
        explore_steps: 150,
        check_every: 500,
        strict: false,
        limit: u128::MAX,
    }
}

/// The schedule: changes at 15 000, 30 000 and 45 000.
fn changes() -> ChangesSource {
    ChangesSource {
        spec: "random:3:7".into(),
        text: None,
        over: STEPS,
        at: 0,
    }
}

/// The report less its timings (the only thing that may differ).
fn timeless(mut r: LiveReport) -> LiveReport {
    r.seconds = 0.0;
    r.checking_seconds = 0.0;
    r
}

/// A life on `spec`, writing `out` and checkpoints to `ckpt`; stopped at
/// the first exploring step after `stop_at` (if given).
fn life(spec: &str, config: &LiveConfig, out: &Path, ckpt: &Path, stop_at: Option<u64>) -> LifeOutcome<u16> {
    let loaded = world::load(spec).unwrap();
    let schedule = ScheduleSpec::parse_random(&changes().spec).unwrap().unwrap();
    let mut w = ChangingWorld::new(&*loaded.world, spec, &schedule, STEPS, &changes().spec).unwrap();
    let files = LiveFiles {
        checkpoint: Some(ckpt.to_path_buf()),
        output: Some(out.to_path_buf()),
        ..LiveFiles::default()
    };
    let flag = Arc::new(AtomicUsize::new(0));
    let f = Arc::clone(&flag);
    live_saved::<u16>(
        &mut w,
        config,
        &loaded.source,
        &changes(),
        &files,
        Some(flag),
        None,
        move |p| {
            if stop_at.is_some_and(|s| p.steps >= s) {
                f.store(2, Ordering::SeqCst);
            }
        },
    )
    .unwrap()
}

/// The life saved in `ckpt`, resumed to its end, writing `out`.
fn resume(ckpt: &Path, out: &Path) -> LiveReport {
    let mut saved = load_life(ckpt, u128::MAX).unwrap();
    saved.files.output = Some(out.to_path_buf());
    let AnyCheckpoint::U16(c) = saved.checkpoint else {
        panic!("a grid's table is u16")
    };
    match live_saved::<u16>(
        &mut saved.world,
        &saved.config,
        &saved.base,
        &saved.changes,
        &saved.files,
        None,
        Some((c, ckpt)),
        |_| {},
    )
    .unwrap()
    {
        LifeOutcome::Finished { report, .. } => *report,
        LifeOutcome::Interrupted { .. } => panic!("nothing stops a resumed life"),
    }
}

/// A final checkpoint's content, timings left out.
fn checkpoint_content(path: &Path) -> (Vec<u8>, String) {
    let (c, _) = checkpoint::load(path, u128::MAX).unwrap();
    let AnyCheckpoint::U16(c) = c else { panic!() };
    let mut plan = c.plan.clone();
    // Timings, and the output path (each run here writes its own).
    plan["seconds"] = serde_json::Value::Null;
    plan["output"] = serde_json::Value::Null;
    plan["report"]["seconds"] = serde_json::Value::Null;
    plan["report"]["checking_seconds"] = serde_json::Value::Null;
    let table = format!("{:?}", (c.learner.table(), c.learner.steps(), &c.rng, &c.meta));
    (table.into_bytes(), plan.to_string())
}

fn stopped_and_resumed_equals_straight(spec: &str, config: &LiveConfig, stop_at: u64) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let LifeOutcome::Finished { report: straight, .. } = life(
        spec,
        config,
        &d.join("straight.tbl"),
        &d.join("straight.ckpt"),
        None,
    ) else {
        panic!("not stopped")
    };
    let LifeOutcome::Interrupted {
        steps, checkpoint, ..
    } = life(
        spec,
        config,
        &d.join("unused.tbl"),
        &d.join("run.ckpt"),
        Some(stop_at),
    )
    else {
        panic!("{spec}: the life was not stopped at {stop_at}")
    };
    assert!(steps >= stop_at && steps < STEPS, "{steps}");
    assert_eq!(checkpoint.0, d.join("run.ckpt"));
    assert!(!d.join("unused.tbl").exists(), "a stopped life writes no table");
    let applied_before = straight.changes.iter().filter(|c| c.at <= steps).count();
    let resumed = resume(&d.join("run.ckpt"), &d.join("resumed.tbl"));
    assert!(
        timeless(resumed.clone()) == timeless(*straight.clone()),
        "{spec}, stopped at {steps} after {applied_before} changes: the reports differ"
    );
    let (a, b) = (
        std::fs::read(d.join("straight.tbl")).unwrap(),
        std::fs::read(d.join("resumed.tbl")).unwrap(),
    );
    assert!(a == b, "{spec}, stopped at {steps}: the table files differ");
    let (a, b) = (
        checkpoint_content(&d.join("straight.ckpt")),
        checkpoint_content(&d.join("run.ckpt")),
    );
    assert!(
        a.0 == b.0,
        "{spec}, stopped at {steps}: the final checkpoints' learners differ"
    );
    assert!(
        a.1 == b.1,
        "{spec}, stopped at {steps}: the final checkpoints' plans differ"
    );
    assert!(straight.changes.iter().all(|c| c.transitions > 0));
}

#[test]
fn a_life_stopped_before_a_change_resumes_bit_identically() {
    stopped_and_resumed_equals_straight("grid:10x10:0.2:3", &config(Rule::Forward, true), 8_192);
}

#[test]
fn a_life_stopped_after_a_change_resumes_bit_identically() {
    // In the transient of the second change (at 30 000), and past all of
    // them, driving or exploring only, for a consolidating rule and the oracle.
    for (rule, drive, at) in [
        (Rule::Forward, true, 32_768),
        (Rule::Forward, false, 32_768),
        (Rule::Model, true, 49_152),
    ] {
        stopped_and_resumed_equals_straight("grid:10x10:0.2:3", &config(rule, drive), at);
    }
    stopped_and_resumed_equals_straight("paper-arm:12", &config(Rule::Both, true), 16_384);
}

#[test]
fn the_table_file_is_of_the_world_as_changed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("t.tbl");
    let LifeOutcome::Finished { report, learner, .. } = life(
        "grid:10x10:0.2:3",
        &config(Rule::Forward, false),
        &out,
        &d.join("c.ckpt"),
        None,
    ) else {
        panic!()
    };
    assert!(report.exact_at_end);
    let (file, w) = asad::persist::load_with_world(&out).unwrap();
    assert_eq!(file.meta.format_version, asad::persist::CHANGED_FORMAT_VERSION);
    let c = file.meta.world.changes.as_ref().expect("the schedule is kept");
    assert_eq!((c.at, c.over, c.spec.as_str()), (STEPS, STEPS, "random:3:7"));
    // The world rebuilt from the file is the world as the last change left it.
    let base = world::load("grid:10x10:0.2:3").unwrap().world;
    let schedule = ScheduleSpec::parse_random("random:3:7").unwrap().unwrap();
    let mut cw = ChangingWorld::new(&*base, "grid:10x10:0.2:3", &schedule, STEPS, "random:3:7").unwrap();
    cw.apply_due(STEPS);
    assert_eq!(w.state_count(), cw.state_count());
    for s in 0..cw.state_count() as u32 {
        for a in 0..cw.action_count() {
            assert_eq!(w.step(s, a), cw.step(s, a), "state {s} action {a}");
        }
    }
    let asad::table::AnyTable::U16(t) = file.table else {
        panic!()
    };
    assert_eq!(&t, learner.table());
    // query and eval read it, against the changed world.
    ok_in(d, &["query", "t.tbl", "0,0", "0,1"]);
    ok_in(d, &["eval", "c.ckpt", "--no-walks"]);
}

#[test]
fn what_cannot_be_resumed_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "5000",
            "--checkpoint",
            "static.ckpt",
        ],
    );
    let e = load_life(&d.join("static.ckpt"), u128::MAX)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("a world that does not change"), "{e}");
    let e = fails(&["live", "--resume", &p("static.ckpt")]);
    assert!(e.contains("a world that does not change"), "{e}");
    // Checkpoints of a life do not replace another run's.
    let e = fails(&[
        "learn",
        "paper-graph",
        "--changes",
        "random:2:1",
        "--steps",
        "3000",
        "--checkpoint",
        &p("static.ckpt"),
    ]);
    assert!(e.contains("static.ckpt") && e.contains("--force"), "{e}");
    // -o is checked before the life begins.
    let e = fails(&[
        "learn",
        "paper-graph",
        "--changes",
        "random:2:1",
        "--steps",
        "3000",
        "-o",
        &p("no/such/dir/t.tbl"),
    ]);
    assert!(e.contains("does not exist"), "{e}");
}
