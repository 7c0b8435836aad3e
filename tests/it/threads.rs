//! `--threads` (and `asad::threads`) changes how fast a run goes, never
//! what it finds: the walk is one agent, and the parts that split over the
//! cores (consolidation, exactness checks, evaluation) split goals into
//! contiguous runs whose sums are exact.

use asad::learn::{ExplorerKind, Learner, Rule, run};
use asad::{SeededRng, Table, world};
use rand::SeedableRng;

use crate::common::{fails_in, ok_in};

/// JSON of a learn report without the fields that time the run or name the
/// thread count.
fn without_timings(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    let o = v.as_object_mut().unwrap();
    for k in [
        "seconds",
        "steps_per_second",
        "ns_per_state_step",
        "threads",
        "saved_to",
    ] {
        o.remove(k);
    }
    v
}

/// grid:40x40:0.2:3 has over 512 states: its goals do split.
#[test]
fn one_thread_and_two_write_the_same_table_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut reports = Vec::new();
    for t in ["1", "2"] {
        let out = format!("t{t}.tbl");
        let json = ok_in(
            d,
            &[
                "learn",
                "grid:40x40:0.2:3",
                "--until-exact",
                "--threads",
                t,
                "-o",
                &out,
                "--json",
            ],
        );
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["threads"], t.parse::<u64>().unwrap(), "{json}");
        assert_eq!(v["stopped"], "exact", "{json}");
        reports.push(without_timings(&json));
    }
    assert_eq!(reports[0], reports[1]);
    assert_eq!(
        std::fs::read(d.join("t1.tbl")).unwrap(),
        std::fs::read(d.join("t2.tbl")).unwrap()
    );
    // The default is every core, and resuming may choose again.
    let json = ok_in(
        d,
        &[
            "learn",
            "grid:40x40:0.2:3",
            "--steps",
            "500",
            "--json",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["threads"], asad::threads::cores() as u64);
    let json = ok_in(
        d,
        &[
            "learn",
            "--resume",
            "c.ckpt",
            "--steps",
            "900",
            "--threads",
            "1",
            "--json",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["threads"], 1);
    let err = fails_in(d, &["learn", "paper-graph", "--threads", "0"]);
    assert!(err.contains("--threads 0"), "{err}");
}

/// In the library: consolidation (every rule that consolidates) and the
/// exact solution give the same tables on one thread as on two.
#[test]
fn consolidation_and_the_exact_solution_do_not_depend_on_threads() {
    let w = world::load("grid:40x40:0.2:3").unwrap().world;
    let learn = |threads: usize, rule: Rule| -> Table<u16> {
        asad::threads::set_max_threads(threads);
        let mut l = Learner::<u16>::new(rule, w.action_count()).with_consolidation(true);
        let mut rng = SeededRng::seed_from_u64(4);
        run(
            &*w,
            &mut l,
            &mut *ExplorerKind::Frontier.build(),
            &mut rng,
            20_000,
            |_| {},
        )
        .unwrap();
        l.refresh();
        l.into_table()
    };
    for rule in [Rule::Forward, Rule::Paper, Rule::Model] {
        let one = learn(1, rule);
        let two = learn(2, rule);
        assert!(one == two, "rule {}", rule.name());
    }
    asad::threads::set_max_threads(1);
    let one = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    asad::threads::set_max_threads(2);
    let two = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    asad::threads::set_max_threads(0);
    assert!(one == two);
}

/// JSON of a compare report without the columns that time the runs.
fn compare_without_timings(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    for row in v["rows"].as_array_mut().unwrap() {
        let o = row.as_object_mut().unwrap();
        o.remove("median_seconds");
        o.remove("median_us_per_step");
    }
    v
}

/// `compare` runs its runs side by side on the threads: the report, the
/// CSV of every checkpoint and the plot are what one thread gives, for a
/// rule of each kind (the paper's, one that consolidates, the oracle) and
/// for more runs than threads.
#[test]
fn compare_finds_the_same_on_one_thread_as_on_three() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut reports = Vec::new();
    for t in ["1", "3"] {
        let json = ok_in(
            d,
            &[
                "compare",
                "grid:12x12:0.2:5",
                "--rules",
                "paper,forward,model",
                "--explore",
                "random,frontier",
                "--seeds",
                "3",
                "--max-steps",
                "20000",
                "--threads",
                t,
                "--csv",
                &format!("t{t}.csv"),
                "-o",
                &format!("t{t}.png"),
                "--json",
            ],
        );
        reports.push(compare_without_timings(&json));
    }
    assert_eq!(reports[0], reports[1]);
    assert_eq!(reports[0]["rows"].as_array().unwrap().len(), 6);
    for file in ["csv", "png"] {
        assert_eq!(
            std::fs::read(d.join(format!("t1.{file}"))).unwrap(),
            std::fs::read(d.join(format!("t3.{file}"))).unwrap(),
            "{file}"
        );
    }
    let err = fails_in(d, &["compare", "paper-graph", "--threads", "0"]);
    assert!(err.contains("--threads 0"), "{err}");
}
