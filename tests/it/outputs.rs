//! Nothing lost, nothing damaged: what asad does with the paths it writes
//! (devices, FIFOs, links, permissions), outputs checked before learning,
//! a table rescued when its file cannot be written at the end, checkpoints
//! of other runs never overwritten, stale temporaries cleared, and the
//! edges of `learn` (`--steps 0`, a finished resume, `--until-exact` at its
//! limit, a stop during an exactness check).

#![cfg(unix)]

use std::os::unix::fs::{PermissionsExt, symlink};
use std::path::Path;
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use asad::train::{Config, Outcome, Phase, Session};

use crate::common::{asad_command, fails_in, ok_in};

fn mode(p: &Path) -> u32 {
    std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn devices_and_fifos_are_refused_links_written_through_permissions_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let err = fails_in(d, &["learn", "paper-graph", "-o", "/dev/null"]);
    assert!(err.contains("/dev/null: is a character device"), "{err}");
    assert!(std::fs::metadata("/dev/null").unwrap().permissions().mode() & 0o170000 == 0o020000);
    assert_eq!(libc_mkfifo(&d.join("fifo")), 0);
    for args in [
        vec!["solve", "paper-graph", "-o", "fifo"],
        vec!["learn", "paper-graph", "--checkpoint", "fifo"],
        vec!["learn", "paper-graph", "--curve", "fifo"],
        vec!["render", "paper-graph", "-o", "fifo"],
    ] {
        let err = fails_in(d, &args);
        assert!(err.contains("fifo: is a FIFO"), "{args:?}: {err}");
    }
    // A link is written through: the target gets the table, the link stays.
    std::fs::create_dir(d.join("store")).unwrap();
    symlink("store/real.tbl", d.join("link.tbl")).unwrap();
    ok_in(d, &["solve", "paper-graph", "-o", "link.tbl"]);
    assert!(
        std::fs::symlink_metadata(d.join("link.tbl"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    ok_in(d, &["query", "store/real.tbl", "A", "B"]);
    // An existing file keeps its permission bits, through the link too.
    std::fs::set_permissions(d.join("store/real.tbl"), std::fs::Permissions::from_mode(0o640)).unwrap();
    ok_in(d, &["learn", "paper-graph", "-o", "link.tbl"]);
    assert_eq!(mode(&d.join("store/real.tbl")), 0o640);
    assert_eq!(names(&d.join("store")), ["real.tbl"]);
}

fn libc_mkfifo(p: &Path) -> i32 {
    let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    unsafe { libc::mkfifo(c.as_ptr(), 0o644) }
}

#[test]
fn new_files_get_0666_less_the_umask_npy_too() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(d, &["solve", "paper-graph", "-o", "t.tbl"]);
    // The test process's umask, as the child inherits it.
    // SAFETY: umask(2) only swaps the mask; it is put back at once.
    let umask = unsafe {
        let m = libc::umask(0o022);
        libc::umask(m);
        m
    } as u32;
    let want = 0o666 & !umask;
    ok_in(d, &["export", "t.tbl", "-o", "out"]);
    for f in ["distances.npy", "best_actions.npy", "labels.json"] {
        assert_eq!(mode(&d.join("out").join(f)), want, "{f}");
    }
    assert_eq!(mode(&d.join("t.tbl")), want);
}

#[test]
fn every_output_is_checked_before_learning() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("dir")).unwrap();
    for (flag, what) in [
        ("--checkpoint", "checkpoints"),
        ("--curve", "the curve"),
        ("-o", "the table"),
    ] {
        let t0 = Instant::now();
        let err = fails_in(
            d,
            &["learn", "paper-arm:64", "--steps", "50000000", flag, "missing/f"],
        );
        assert!(
            err.contains(&format!("missing/f: cannot save {what} there")),
            "{err}"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{flag}: refused only after learning"
        );
    }
    let err = fails_in(d, &["learn", "paper-graph", "--curve", "dir"]);
    assert!(err.contains("dir: is a directory"), "{err}");
    let err = fails_in(d, &["compare", "paper-graph", "--csv", "missing/c.csv"]);
    assert!(err.contains("missing/c.csv"), "{err}");
    // OS errors once, and never a temporary file's name.
    let err = fails_in(d, &["render", "paper-graph", "-o", "dir"]);
    assert!(err.contains("dir: is a directory"), "{err}");
    assert_eq!(names(d), ["dir"]);
}

/// Runs `asad ARGS` in `d`, calls `meanwhile` while it runs (to take its
/// output directory away), and returns its exit code, standard output and
/// standard error.
fn run_while(d: &Path, args: &[&str], meanwhile: impl FnOnce()) -> (Option<i32>, String, String) {
    let child = asad_command()
        .args(args)
        .current_dir(d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    meanwhile();
    let out = child.wait_with_output().unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code(), text(&out.stdout), text(&out.stderr))
}

/// Removes `d/gone` once a command has been walking for a while.
fn remove_gone_soon(d: &Path) -> impl FnOnce() + '_ {
    move || {
        std::thread::sleep(Duration::from_millis(700));
        std::fs::remove_dir(d.join("gone")).unwrap();
    }
}

#[test]
fn a_table_that_cannot_be_saved_at_the_end_is_rescued() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("gone")).unwrap();
    // Long enough (about 2.5 s) that the directory goes while it walks.
    let args = [
        "learn",
        "paper-arm:40",
        "--steps",
        "20000000",
        "-o",
        "gone/t.tbl",
        "--compress",
        "gone/t.cpd",
    ];
    let (code, _, err) = run_while(d, &args, remove_gone_soon(d));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("the table could not be written: gone/t.tbl"),
        "{err}"
    );
    // The compressed table too.
    let rescued = names(d);
    assert_eq!(rescued.len(), 2, "{rescued:?}");
    assert!(rescued[0].starts_with("asad-rescued-") && rescued[0].ends_with("-t.cpd"));
    assert!(rescued[1].starts_with("asad-rescued-") && rescued[1].ends_with("-t.tbl"));
    for r in &rescued {
        assert!(err.contains(&format!("written to {r} instead")), "{err}");
    }
    assert!(
        err.contains("the compressed table could not be written: gone/t.cpd"),
        "{err}"
    );
    ok_in(d, &["eval", &rescued[1], "--no-walks"]);
    ok_in(d, &["query", &rescued[0], "20,20", "39,39"]);
}

#[test]
fn checkpoints_of_other_runs_are_not_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "5000",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let before = std::fs::read(d.join("c.ckpt")).unwrap();
    let err = fails_in(
        d,
        &["learn", "paper-graph", "--seed", "3", "--checkpoint", "c.ckpt"],
    );
    assert!(
        err.contains(
            "c.ckpt: holds a checkpoint of another run (world paper-graph, rule forward, explorer frontier, seed 0, at step 5000)"
        ),
        "{err}"
    );
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(d.join("c.ckpt")).unwrap(), before);
    // The interrupt checkpoint beside -o is guarded the same way.
    std::fs::copy(d.join("c.ckpt"), d.join("t.tbl.ckpt")).unwrap();
    let err = fails_in(d, &["learn", "paper-graph", "--rule", "paper", "-o", "t.tbl"]);
    assert!(
        err.contains("t.tbl.ckpt: holds a checkpoint of another run"),
        "{err}"
    );
    // A table is not a checkpoint to overwrite either.
    ok_in(d, &["solve", "paper-graph", "-o", "s.tbl"]);
    let err = fails_in(d, &["learn", "paper-graph", "--checkpoint", "s.tbl"]);
    assert!(err.contains("s.tbl: holds a table of world paper-graph"), "{err}");
    // The same run resumed is fine, and --force overwrites.
    ok_in(d, &["learn", "--resume", "c.ckpt", "--steps", "6000"]);
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--seed",
            "3",
            "--checkpoint",
            "c.ckpt",
            "--force",
        ],
    );
}

#[test]
fn resume_clears_stale_temporaries_of_dead_processes_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "5000",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let dead = ".asad-99999999-abcdefgh.tmp";
    let live = format!(".asad-{}-abcdefgh.tmp", std::process::id());
    for f in [dead, &live, ".asad-oldname.tmp", "mine.tmp"] {
        std::fs::write(d.join(f), b"x").unwrap();
    }
    ok_in(d, &["learn", "--resume", "c.ckpt", "--steps", "6000"]);
    assert_eq!(
        names(d),
        [live.as_str(), ".asad-oldname.tmp", "c.ckpt", "mine.tmp"]
    );
}

#[test]
fn steps_0_and_a_finished_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "0",
            "--checkpoint",
            "z.ckpt",
            "-o",
            "z.tbl",
        ],
    );
    assert!(out.contains("steps           0"), "{out}");
    ok_in(d, &["learn", "paper-graph", "--steps", "0", "--json"]);
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "4096",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let before = std::fs::metadata(d.join("c.ckpt")).unwrap().modified().unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let out = ok_in(d, &["learn", "--resume", "c.ckpt"]);
    assert!(out.contains("the run is finished (step 4096 of 4096"), "{out}");
    assert!(
        out.contains("asad learn --resume c.ckpt --steps N, N above 4096"),
        "{out}"
    );
    assert!(!out.contains("steps/s"), "{out}");
    assert_eq!(
        std::fs::metadata(d.join("c.ckpt")).unwrap().modified().unwrap(),
        before
    );
}

#[test]
fn until_exact_at_the_step_limit_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok_in(
        dir.path(),
        &["learn", "paper-arm:20", "--until-exact", "--steps", "300"],
    );
    assert!(
        out.contains("not exact: stopped at the --steps limit of 300 with "),
        "{out}"
    );
    assert!(out.contains("% of pairs exact; raise --steps"), "{out}");
}

/// A stop requested while an exactness check runs ends the run at that
/// check, not at the next tick; resumed, the run still ends in the table
/// of a run never stopped.
#[test]
fn a_stop_during_a_check_ends_it_and_resumes_exactly() {
    let w = asad::world::load("paper-arm:20").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("run.ckpt");
    let mut config = Config::new(None, u128::MAX);
    config.until_exact = true;
    config.curve = Some(dir.path().join("curve.csv"));
    config.steps = 30_000;
    let straight = Session::<u16>::new(&*w.world, w.source.clone(), config.clone()).unwrap();
    let Outcome::Finished(straight) = straight.run(|_| {}).unwrap() else {
        panic!()
    };

    config.checkpoint = Some(ckpt.clone());
    let flag = Arc::new(AtomicUsize::new(0));
    let setter = Arc::clone(&flag);
    let at = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let seen = Arc::clone(&at);
    let session = Session::<u16>::new(&*w.world, w.source.clone(), config.clone())
        .unwrap()
        .stop_on(Arc::clone(&flag))
        .on_phase(move |p| {
            if let Phase::Checking(step) = p
                && step >= 200
                && seen.load(Ordering::SeqCst) == 0
            {
                seen.store(step, Ordering::SeqCst);
                setter.store(15, Ordering::SeqCst);
            }
        });
    let Outcome::Interrupted(i) = session.run(|_| {}).unwrap() else {
        panic!("not stopped")
    };
    let at = at.load(Ordering::SeqCst);
    assert!(at > 0 && !at.is_multiple_of(asad::learn::TICK), "{at}");
    assert_eq!(
        (i.reason, i.steps),
        (15, at),
        "stopped after the check, not in it"
    );

    let (any, _) = asad::train::checkpoint::load(&ckpt, u128::MAX).unwrap();
    let config = asad::train::resume_config(&any, &ckpt, Default::default(), u128::MAX).unwrap();
    let asad::train::checkpoint::AnyCheckpoint::U16(c) = any else {
        panic!("u16")
    };
    let resumed = Session::<u16>::resume(&*w.world, w.source.clone(), c, &ckpt, config).unwrap();
    let Outcome::Finished(resumed) = resumed.run(|_| {}).unwrap() else {
        panic!()
    };
    assert_eq!(resumed.exact_at, straight.exact_at);
    assert_eq!(resumed.steps, straight.steps);
    assert!(resumed.table == straight.table);
}

#[test]
fn a_stop_during_the_exact_solution_ends_the_search() {
    use std::sync::Arc;
    use std::sync::atomic::AtomicUsize;

    use asad::baseline::{all_pairs_bfs, all_pairs_bfs_unless_stopped};
    use asad::train::{Config, Outcome, Session};

    let w = asad::world::load("grid:30x30:0.2:4").unwrap();
    let go_on = AtomicUsize::new(0);
    let full = all_pairs_bfs_unless_stopped::<u16, _>(&*w.world, u128::MAX, &go_on).unwrap();
    assert_eq!(full, Some(all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap()));
    let stopped = AtomicUsize::new(15);
    assert_eq!(
        all_pairs_bfs_unless_stopped::<u16, _>(&*w.world, u128::MAX, &stopped).unwrap(),
        None
    );

    // A run stopped while it computes the truth for a learning curve ends
    // before its first step, and has nothing to checkpoint. (--until-exact
    // alone needs no truth table: it checks against the model.)
    let dir = tempfile::tempdir().unwrap();
    let mut config = Config::new(None, u128::MAX);
    config.until_exact = true;
    config.curve = Some(dir.path().join("c.csv"));
    config.checkpoint = Some(dir.path().join("c.ckpt"));
    let session = Session::<u16>::new(&*w.world, w.source.clone(), config).unwrap();
    let flag = Arc::new(AtomicUsize::new(15));
    let Outcome::Interrupted(i) = session.stop_on(flag).run(|_| {}).unwrap() else {
        panic!("a stop before the walk interrupts it");
    };
    assert_eq!((i.reason, i.steps, i.checkpoint), (15, 0, None));
    assert!(!dir.path().join("c.ckpt").exists());
}

/// Every command that both reads and writes files refuses, before doing
/// anything, an output that is one of its inputs (which the atomic write
/// would replace) or two outputs that are one file; what was there is
/// untouched, and the checkpoint a resumed run goes on writing is allowed.
#[test]
fn an_output_never_replaces_an_input_or_another_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(d, &["learn", "grid:8x8:0.1:1", "--steps", "3000", "-o", "t.tbl"]);
    std::fs::write(d.join("w.txt"), "a x b\nb x a\n").unwrap();
    ok_in(
        d,
        &[
            "learn",
            "grid:8x8:0.1:1",
            "--steps",
            "2000",
            "--checkpoint",
            "s.ckpt",
        ],
    );
    symlink("t.tbl", d.join("link.tbl")).unwrap();
    let kept: Vec<(&str, Vec<u8>)> = ["t.tbl", "w.txt", "s.ckpt"]
        .iter()
        .map(|f| (*f, std::fs::read(d.join(f)).unwrap()))
        .collect();
    for (args, says) in [
        (
            vec!["compress", "t.tbl", "-o", "t.tbl"],
            "t.tbl: is the table this command reads",
        ),
        (
            vec!["compress", "link.tbl", "-o", "./t.tbl"],
            "./t.tbl: is the table this command reads",
        ),
        (
            vec!["render", "t.tbl", "--from", "5,6", "--to", "5,3", "-o", "t.tbl"],
            "is the table or world",
        ),
        (
            vec!["solve", "w.txt", "-o", "w.txt"],
            "w.txt: is the world file this command reads, and -o would replace it",
        ),
        (vec!["learn", "w.txt", "-o", "w.txt"], "is the world file"),
        (
            vec!["learn", "--resume", "s.ckpt", "--steps", "4000", "-o", "s.ckpt"],
            "is the checkpoint this command reads",
        ),
        (
            vec![
                "learn",
                "grid:8x8:0.1:1",
                "--checkpoint",
                "c.ckpt",
                "-o",
                "c.ckpt",
            ],
            "c.ckpt: both -o and --checkpoint would write it",
        ),
        (
            vec!["learn", "grid:8x8:0.1:1", "-o", "g.tbl", "--compress", "g.tbl"],
            "both -o and --compress",
        ),
        (vec!["compare", "w.txt", "--csv", "w.txt"], "is the world file"),
    ] {
        let err = fails_in(d, &args);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // export writes its own file names into the directory: here, a table
    // that happens to be called labels.json.
    std::fs::create_dir(d.join("e")).unwrap();
    std::fs::copy(d.join("t.tbl"), d.join("e/labels.json")).unwrap();
    let err = fails_in(d, &["export", "e/labels.json", "-o", "e"]);
    assert!(
        err.contains("e/labels.json: is the table this command reads"),
        "{err}"
    );
    for (f, bytes) in &kept {
        assert_eq!(&std::fs::read(d.join(f)).unwrap(), bytes, "{f} changed");
    }
    assert!(!d.join("c.ckpt").exists() && !d.join("g.tbl").exists());
    // A resumed run goes on writing the checkpoint it read.
    ok_in(
        d,
        &[
            "learn",
            "--resume",
            "s.ckpt",
            "--steps",
            "4000",
            "--checkpoint",
            "s.ckpt",
        ],
    );
}

#[test]
fn a_file_size_limit_is_an_error_not_a_kill() {
    // Under `ulimit -f`, a write past the limit raised SIGXFSZ, which killed
    // the process: its temporary file left behind, no message, a learned
    // table lost. Ignored, the write fails with EFBIG like any other.
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(d, &["solve", "paper-arm:20", "-o", "in.tbl"]);
    std::fs::write(d.join("old"), b"the old file\n").unwrap();
    for args in [
        vec!["learn", "paper-arm:20", "--steps", "20000", "-o", "old"],
        vec!["solve", "paper-arm:20", "-o", "old"],
        vec!["compress", "in.tbl", "-o", "old"],
        vec!["render", "paper-arm:20", "-o", "old"],
        vec!["export", "in.tbl", "-o", "npy/new"],
        vec![
            "live",
            "grid:16x16:0.2:1",
            "--changes",
            "random:2:1",
            "--steps",
            "20000",
            "-o",
            "old",
        ],
        vec![
            "learn",
            "paper-arm:20",
            "--steps",
            "20000",
            "--checkpoint",
            "new.ckpt",
        ],
    ] {
        let mut c = asad_command();
        c.args(&args).current_dir(d);
        // SAFETY: setrlimit alone, in the child before exec.
        unsafe {
            c.pre_exec(|| {
                let limit = libc::rlimit {
                    rlim_cur: 4096,
                    rlim_max: 4096,
                };
                if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {:?} {err}", out.status);
        assert!(err.contains("File too large"), "{args:?}: {err}");
        assert_eq!(
            std::fs::read(d.join("old")).unwrap(),
            b"the old file\n",
            "{args:?}"
        );
        // No temporary file, no rescue that could not be whole, and no
        // directory made for an export that failed.
        assert_eq!(names(d), ["in.tbl", "old"], "{args:?}: {err}");
    }
}

/// Feeds `text` to the reader of FIFO `path` (made before the reader was
/// started) once it opens it, calling `meanwhile` first: the reader is then
/// held in its read. Fails, rather than waiting for ever, when no reader
/// comes in 20 s (a process that failed before reading it).
fn feed_fifo(path: &Path, text: &str, meanwhile: impl FnOnce()) {
    use std::os::unix::fs::OpenOptionsExt;
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut f = loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
        {
            Ok(f) => break f,
            Err(e) if e.raw_os_error() == Some(libc::ENXIO) && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => panic!("no reader opened {}: {e}", path.display()),
        }
    };
    meanwhile();
    std::thread::sleep(Duration::from_millis(100));
    // A few bytes: the pipe takes them at once.
    std::io::Write::write_all(&mut f, text.as_bytes()).unwrap();
}

#[test]
fn a_solved_compressed_or_lived_table_whose_file_cannot_be_written_is_rescued() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rescued_of = |err: &str, name: &str| -> String {
        let rescued: Vec<String> = names(d)
            .into_iter()
            .filter(|n| n.starts_with("asad-rescued-") && n.ends_with(&format!("-{name}")))
            .collect();
        assert_eq!(rescued.len(), 1, "{rescued:?}: {err}");
        assert!(
            err.contains(&format!("written to {} instead", rescued[0])),
            "{err}"
        );
        rescued[0].clone()
    };
    // solve and compress --world check -o, then read the world: from a
    // FIFO, which holds them there while the directory goes.
    let graph = "A x B\nB x C\nC x A\n";
    for (cmd, name, what) in [
        ("solve", "t.tbl", "table"),
        ("compress", "t.cpd", "compressed table"),
    ] {
        std::fs::create_dir(d.join("gone")).unwrap();
        let out_path = format!("gone/{name}");
        assert_eq!(libc_mkfifo(&d.join("w.txt")), 0);
        let args = match cmd {
            "solve" => ["solve", "w.txt", "-o", &out_path].to_vec(),
            _ => ["compress", "--world", "w.txt", "-o", &out_path].to_vec(),
        };
        let (code, _, err) = run_while(d, &args, || {
            feed_fifo(&d.join("w.txt"), graph, || {
                std::fs::remove_dir(d.join("gone")).unwrap()
            })
        });
        assert_eq!(code, Some(1), "{cmd}: {err}");
        assert!(
            err.contains(&format!(
                "the {what} could not be written: gone/{name}: No such file"
            )),
            "{cmd}: {err}"
        );
        let rescued = rescued_of(&err, name);
        ok_in(d, &["query", &rescued, "A", "C"]);
        std::fs::remove_file(d.join(&rescued)).unwrap();
        std::fs::remove_file(d.join("w.txt")).unwrap();
    }
    // compare: its curves and plot, rescued, after the report.
    std::fs::create_dir(d.join("gone")).unwrap();
    assert_eq!(libc_mkfifo(&d.join("w.txt")), 0);
    let args = [
        "compare",
        "w.txt",
        "--seeds",
        "2",
        "--csv",
        "gone/c.csv",
        "-o",
        "gone/c.png",
    ];
    let (code, out, err) = run_while(d, &args, || {
        feed_fifo(&d.join("w.txt"), graph, || {
            std::fs::remove_dir(d.join("gone")).unwrap()
        })
    });
    assert_eq!(code, Some(1), "{err}");
    assert!(out.contains("bellman"), "the report is printed");
    for (what, name) in [("curves", "c.csv"), ("plot", "c.png")] {
        assert!(
            err.contains(&format!(
                "the {what} could not be written: gone/{name}: No such file"
            )),
            "{err}"
        );
        let rescued = rescued_of(&err, name);
        assert!(std::fs::metadata(d.join(&rescued)).unwrap().len() > 0);
    }
    // live: the directory goes during the life (long enough, about 4 s).
    std::fs::create_dir(d.join("gone")).unwrap();
    let args = [
        "live",
        "grid:30x30:0.2:1",
        "--changes",
        "random:2:1",
        "--steps",
        "8000000",
        "-o",
        "gone/l.tbl",
        "--curve",
        "gone/l.csv",
        "--plot",
        "gone/l.png",
    ];
    let (code, _, err) = run_while(d, &args, remove_gone_soon(d));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("the table could not be written: gone/l.tbl: No such file"),
        "{err}"
    );
    let rescued = rescued_of(&err, "l.tbl");
    ok_in(d, &["eval", &rescued, "--no-walks"]);
    for (what, name) in [("curve", "l.csv"), ("plot", "l.png")] {
        assert!(
            err.contains(&format!(
                "the {what} could not be written: gone/{name}: No such file"
            )),
            "{err}"
        );
        rescued_of(&err, name);
    }
}
