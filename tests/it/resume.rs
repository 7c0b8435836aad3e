//! Long runs through the binary: checkpoints, SIGINT/SIGTERM, SIGKILL in the
//! middle of a checkpoint write, and `learn --resume`, which must give the
//! same table file, byte for byte, as a run that was never stopped.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use asad::train::checkpoint;

use crate::common::{asad_command, asad_in, ok_in, stderr};

/// Starts `asad args` in `dir`, stdout and stderr piped.
fn spawn(dir: &Path, args: &[&str]) -> Child {
    asad_command()
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the asad binary starts")
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) with the pid of a child we started and have not reaped.
    let r = unsafe { libc::kill(child.id() as libc::pid_t, sig) };
    assert_eq!(r, 0, "kill failed");
}

/// Waits until `path` exists (the run wrote its first checkpoint).
fn wait_for(path: &Path, child: &mut Child) {
    let t0 = Instant::now();
    while !path.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("asad exited ({status}) before writing {}", path.display());
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint after 2 minutes"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn temp_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(".asad-"))
        .collect()
}

/// A run interrupted by `sig` once its first checkpoint exists, then
/// resumed, against the same run uninterrupted: identical table files.
fn interrupted_equals_straight(learn: &[&str], sig: i32, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut straight = learn.to_vec();
    straight.extend(["-o", "straight.tbl"]);
    ok_in(d, &straight);

    let mut args = learn.to_vec();
    args.extend([
        "-o",
        "resumed.tbl",
        "--checkpoint",
        "run.ckpt",
        "--checkpoint-every",
        "4096",
    ]);
    let mut child = spawn(d, &args);
    wait_for(&d.join("run.ckpt"), &mut child);
    signal(&child, sig);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{learn:?}: {err}");
    assert!(err.contains("checkpoint saved to run.ckpt"), "{err}");
    assert!(err.contains("resume with: asad learn --resume run.ckpt"), "{err}");
    assert!(out.stdout.is_empty());
    assert!(
        !d.join("resumed.tbl").exists(),
        "an interrupted run writes no table"
    );
    let at: u64 = err
        .split("at step ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step in: {err}"));
    // At a tick, or at the exactness check the signal came in (which a
    // resumed run does first).
    let checks = learn.contains(&"--until-exact") || learn.contains(&"--curve");
    assert!(
        at > 0 && (at.is_multiple_of(asad::learn::TICK) || checks),
        "{err}"
    );

    // The checkpoint is itself a table that eval reads.
    ok_in(d, &["eval", "run.ckpt", "--no-walks"]);
    let json = ok_in(d, &["learn", "--resume", "run.ckpt", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["resumed_at"], at);
    assert_eq!(v["resumed_from"], "run.ckpt");
    let a = std::fs::read(d.join("straight.tbl")).unwrap();
    let b = std::fs::read(d.join("resumed.tbl")).unwrap();
    assert!(
        a == b,
        "{learn:?}: the resumed table differs from the straight one"
    );
    if let Some(i) = learn.iter().position(|&a| a == "--curve") {
        // The straight run's curve was overwritten by the resumed run: compare
        // the resumed curve with a third, straight run's.
        let resumed_curve = std::fs::read_to_string(d.join(learn[i + 1])).unwrap();
        ok_in(d, learn);
        assert_eq!(
            resumed_curve,
            std::fs::read_to_string(d.join(learn[i + 1])).unwrap()
        );
    }
}

#[test]
fn sigint_then_resume_is_bit_identical() {
    interrupted_equals_straight(
        &["learn", "paper-arm:20", "--steps", "200000", "--seed", "5"],
        libc::SIGINT,
        130,
    );
}

#[test]
fn sigterm_then_resume_is_bit_identical_for_stateful_explorers_and_the_model_rule() {
    interrupted_equals_straight(
        &[
            "learn",
            "paper-arm:16",
            "--steps",
            "150000",
            "--seed",
            "2",
            "--rule",
            "model",
            "--explore",
            "anneal",
            "--curve",
            "c.csv",
        ],
        libc::SIGTERM,
        143,
    );
    interrupted_equals_straight(
        &[
            "learn",
            "paper-arm:16",
            "--steps",
            "150000",
            "--seed",
            "3",
            "--rule",
            "both",
            "--explore",
            "frontier",
            "--until-stable",
            "100000",
        ],
        libc::SIGINT,
        130,
    );
}

#[test]
fn a_finished_run_extends_like_a_longer_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-arm:12",
            "--steps",
            "40000",
            "--explore",
            "anneal",
            "--rule",
            "model",
            "-o",
            "long.tbl",
        ],
    );
    ok_in(
        d,
        &[
            "learn",
            "paper-arm:12",
            "--steps",
            "16000",
            "--explore",
            "anneal",
            "--rule",
            "model",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let out = ok_in(
        d,
        &[
            "learn",
            "--resume",
            "c.ckpt",
            "--steps",
            "40000",
            "-o",
            "extended.tbl",
        ],
    );
    assert!(out.contains("resumed from c.ckpt at step 16000"), "{out}");
    assert!(std::fs::read(d.join("long.tbl")).unwrap() == std::fs::read(d.join("extended.tbl")).unwrap());
    // Resuming a finished run with no steps left only reports and saves.
    ok_in(d, &["learn", "--resume", "c.ckpt", "-o", "again.tbl"]);
    assert!(std::fs::read(d.join("long.tbl")).unwrap() == std::fs::read(d.join("again.tbl")).unwrap());
}

#[test]
fn resume_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "5000",
            "-o",
            "t.tbl",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let fails = |args: &[&str], code: i32| {
        let o = asad_in(d, args);
        assert_eq!(o.status.code(), Some(code), "{args:?}");
        stderr(&o)
    };
    let err = fails(&["learn", "--resume", "t.tbl"], 1);
    assert!(err.contains("not a checkpoint"), "{err}");
    let err = fails(&["learn", "--resume", "c.ckpt", "--steps", "10"], 1);
    assert!(err.contains("at step 5000 already"), "{err}");
    let err = fails(&["learn", "--resume", "c.ckpt", "--rule", "paper"], 2);
    assert!(err.contains("cannot be used with"), "{err}");
    let err = fails(&["learn", "--resume", "missing.ckpt"], 1);
    assert!(err.contains("missing.ckpt"), "{err}");
    let err = fails(&["learn", "paper-graph", "--checkpoint-every", "0"], 1);
    assert!(err.contains("--checkpoint-every 0"), "{err}");
    // A flipped bit anywhere in a checkpoint is caught before anything runs.
    let mut b = std::fs::read(d.join("c.ckpt")).unwrap();
    let i = b.len() - 100;
    b[i] ^= 4;
    std::fs::write(d.join("bad.ckpt"), b).unwrap();
    let err = fails(&["learn", "--resume", "bad.ckpt"], 1);
    assert!(err.contains("checksum mismatch"), "{err}");
}

/// SIGKILL at random moments of a run that checkpoints at every tick (most
/// of its time goes into writing them): each time, the checkpoint on disk
/// must load and pass every check, its step count never goes back, and
/// resuming it again and again still ends in the table of a run that was
/// never stopped.
#[test]
fn sigkill_during_checkpoint_writes_never_loses_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let learn = ["learn", "paper-arm:36", "--steps", "1000000", "--seed", "11"];
    let ckpt = d.join("run.ckpt");
    let mut first: Vec<&str> = learn.to_vec();
    first.extend([
        "--checkpoint",
        "run.ckpt",
        "--checkpoint-every",
        "1",
        "-o",
        "killed.tbl",
    ]);
    let resume = ["learn", "--resume", "run.ckpt"];

    // Deterministic "random" delays.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next_delay = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        Duration::from_millis(x % 1500)
    };
    let (mut kills, mut mid_write, mut last_step) = (0, 0, 0u64);
    let mut resumed = false;
    while kills < 40 && !(kills >= 12 && mid_write >= 3 && last_step > 2 * asad::learn::TICK) {
        let mut child = spawn(d, if resumed { &resume } else { &first });
        if !resumed {
            wait_for(&ckpt, &mut child);
        }
        if kills % 2 == 0 {
            std::thread::sleep(next_delay());
        } else {
            // Aim at a write: kill as soon as a temporary file appears.
            let t0 = Instant::now();
            while temp_files(d).is_empty() && t0.elapsed() < Duration::from_secs(20) {
                std::hint::spin_loop();
            }
        }
        if child.try_wait().unwrap().is_some() {
            break; // finished before the kill
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        resumed = true;
        // A kill during a write leaves the temporary file behind, never a
        // partial checkpoint.
        let temps = temp_files(d);
        if !temps.is_empty() {
            mid_write += 1;
        }
        for t in temps {
            std::fs::remove_file(t).unwrap();
        }
        let (c, _world) = checkpoint::load(&ckpt, u128::MAX)
            .unwrap_or_else(|e| panic!("after kill {kills}: the checkpoint does not load: {e}"));
        let step = c.meta().steps.unwrap();
        assert!(
            step >= last_step,
            "the checkpoint went back from step {last_step} to {step}"
        );
        last_step = step;
    }
    assert!(kills >= 5, "only {kills} kills landed before the run finished");
    assert!(
        mid_write >= 1,
        "no kill landed during a checkpoint write ({kills} kills)"
    );
    assert!(
        last_step > asad::learn::TICK,
        "no resumed run got as far as a checkpoint"
    );
    eprintln!("{kills} kills, {mid_write} during a checkpoint write, last checkpoint at step {last_step}");
    ok_in(d, &resume);
    let mut straight: Vec<&str> = learn.to_vec();
    straight.extend(["-o", "straight.tbl"]);
    ok_in(d, &straight);
    assert!(
        std::fs::read(d.join("straight.tbl")).unwrap() == std::fs::read(d.join("killed.tbl")).unwrap(),
        "after {kills} kills the resumed table differs from the straight one"
    );
}

#[test]
fn a_changing_world_interrupted_by_sigint_resumes_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let learn = [
        "learn",
        "grid:24x24:0.2:2",
        "--changes",
        "random:3:4",
        "--steps",
        "600000",
        "--explore",
        "recent",
        "--seed",
        "3",
    ];
    let mut straight = learn.to_vec();
    straight.extend(["-o", "straight.tbl", "--json"]);
    let straight_json = ok_in(d, &straight);
    let mut args = learn.to_vec();
    args.extend([
        "-o",
        "resumed.tbl",
        "--checkpoint",
        "run.ckpt",
        "--checkpoint-every",
        "2000",
    ]);
    let mut child = spawn(d, &args);
    wait_for(&d.join("run.ckpt"), &mut child);
    signal(&child, libc::SIGINT);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("checkpoint saved to run.ckpt"), "{err}");
    assert!(err.contains("resume with: asad learn --resume run.ckpt"), "{err}");
    assert!(
        !d.join("resumed.tbl").exists(),
        "an interrupted run writes no table"
    );
    // The checkpoint of a changed world is a table eval reads.
    ok_in(d, &["eval", "run.ckpt", "--no-walks"]);
    let resumed_json = ok_in(d, &["learn", "--resume", "run.ckpt", "--json"]);
    let a = std::fs::read(d.join("straight.tbl")).unwrap();
    let b = std::fs::read(d.join("resumed.tbl")).unwrap();
    assert!(a == b, "the resumed table differs from the straight one");
    let timeless = |s: &str| {
        let mut v: serde_json::Value = serde_json::from_str(s).unwrap();
        v["seconds"] = serde_json::Value::Null;
        v["checking_seconds"] = serde_json::Value::Null;
        v
    };
    assert!(
        timeless(&straight_json) == timeless(&resumed_json),
        "the reports differ"
    );
}
