//! Worlds that change: the change schedule's parser (bad input named by
//! line), repair after random changes on small random worlds (the table
//! equals BFS of the changed world once the agent has re-explored, and an
//! exploit walk that began on an exact table is optimal), and `asad live` /
//! `asad learn --changes` end to end.

use asad::learn::{ExplorerKind, Rule};
use asad::train::changing::{LiveConfig, live};
use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
use asad::world::{self, Model};
use proptest::prelude::*;

use crate::common::{fails, ok, write};

fn config(rule: Rule, explorer: ExplorerKind, steps: u64, drive: bool, seed: u64) -> LiveConfig {
    LiveConfig {
        rule,
        explorer,
        consolidate: rule != Rule::Paper,
        seed,
        steps,
        drive,
        warmup: steps / 4,
        explore_steps: 100,
        check_every: 100,
        strict: false,
        limit: u128::MAX,
    }
}

#[test]
fn bad_schedules_are_named_by_line() {
    let cases: &[(&str, &str)] = &[
        ("[[change]]\nat = 1\n", "c.toml:1: a change makes exactly one of"),
        (
            "[[change]]\nat = 1\nblock = [\"a,b\"]\n",
            "c.toml:1: cell 'a,b': expected \"x,y\"",
        ),
        (
            "\n\n[[change]]\nat = 1\nbloc = [\"1,1\"]\n",
            "c.toml:5: unknown field `bloc`",
        ),
        (
            "[[change]]\nat = 5\nblock = [\"1,1\"]\n[[change]]\nat = 2\nfree = [\"1,1\"]\n",
            "c.toml:4: change at step 2 comes after one at step 5",
        ),
        ("[[change]]\nat = -1\nblock = []\n", "c.toml:2:"),
        (
            "[[change]]\nat = 1\nmove_obstacle = 0\nby = [1, 1]\n",
            "obstacles are numbered from 1",
        ),
        (
            "[[change]]\nat = 1\nmove_obstacle = 1\n",
            "move_obstacle needs by",
        ),
        (
            "[[change]]\nat = 1\nremove_obstacle = 1\nby = [1, 1]\n",
            "'by' belongs to move_obstacle",
        ),
        (
            "[[change]]\nat = 1\nadd_circle = { center = [0, 0], radius = 0 }\n",
            "expected a finite centre and a positive radius",
        ),
        (
            "[[change]]\nat = 1\nadd_rectangle = { x = [1, 0], y = [0, 1] }\n",
            "expected [min, max]",
        ),
        (
            "[[change]]\nat = 1\nedge = { from = \"A\", action = \"1\" }\n",
            "edge changes nothing",
        ),
        (
            "[[change]]\nat = 1\nedge = { from = \"A\", action = \"1\", cost = -2 }\n",
            "cost -2: expected a positive number",
        ),
        (
            "[[change]]\nat = 1\nblock = [\"1,1\"]\nedge = { from = \"A\", action = \"1\", cost = 2 }\n",
            "this one makes 2",
        ),
        ("[[change]\n", "c.toml:1:"),
    ];
    for (text, expected) in cases {
        let e = Schedule::parse(text, "c.toml").unwrap_err().to_string();
        assert!(e.contains(expected), "{text:?}: {e}");
        assert!(e.starts_with("c.toml:"), "{text:?}: {e}");
    }
    let s = Schedule::parse("# nothing yet\n", "c.toml").unwrap();
    assert!(s.changes.is_empty());
}

#[test]
fn the_example_schedules_parse_and_fit_their_worlds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/");
    for (file, spec) in [
        ("changes-grid.toml", "grid:8x8:0.1:1"),
        ("changes-arm.toml", "paper-arm:16"),
        ("changes-graph.toml", "paper-graph"),
    ] {
        let text = std::fs::read_to_string(format!("{dir}{file}")).unwrap();
        let s = ScheduleSpec::Given(Schedule::parse(&text, file).unwrap());
        let w = world::load(spec).unwrap().world;
        let cw = ChangingWorld::new(&*w, spec, &s, 1000, file).unwrap();
        assert!(cw.change_count() >= 2, "{file}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// Random grids with random blockings and openings: after the last
    /// change and enough re-exploration the table is exactly BFS of the
    /// changed world (learned >= true everywhere), and every exploit walk
    /// that began on an exact table reached its goal optimally.
    #[test]
    fn repair_and_reexploration_restore_the_exact_table(
        w in 3usize..7, h in 3usize..7, density in 0u32..3, world_seed in 0u64..1000,
        k in 1usize..4, change_seed in 0u64..1000, seed in 0u64..1000,
        rule in prop::sample::select(vec![Rule::Forward, Rule::Bellman, Rule::Both]),
        explorer in prop::sample::select(vec![ExplorerKind::Frontier, ExplorerKind::LeastTried]),
        drive in any::<bool>(),
    ) {
        let spec = format!("grid:{w}x{h}:0.{density}:{world_seed}");
        let base = world::load(&spec).unwrap().world;
        let steps = 30_000 * (k as u64 + 1);
        let changes = ScheduleSpec::Random { count: k, seed: change_seed };
        let Ok(mut cw) = ChangingWorld::new(&*base, &spec, &changes, steps, "random") else {
            return Ok(()); // a change that blocked the last free cell
        };
        let (report, learner) = live::<u16>(&mut cw, &config(rule, explorer, steps, drive, seed)).unwrap();
        prop_assert!(report.exact_at_end, "{spec} {k} changes: {:?}", report.changes);
        // The check above is over states the agent can reach; it also
        // compares with a fresh BFS here, pair by pair.
        let truth = asad::baseline::all_pairs_bfs::<u16, _>(&cw, u128::MAX).unwrap();
        let here = learner.current_state().unwrap();
        for g in 0..cw.state_count() as u32 {
            for x in 0..cw.state_count() as u32 {
                let reach = |s: u32| s == here || truth.distance(here, s).is_some_and(|d| d != u16::MAX);
                if cw.is_present(x) && cw.is_present(g) && reach(x) && reach(g) {
                    let learned = learner.table().distance(x, g).unwrap_or(u16::MAX);
                    prop_assert_eq!(learned, truth.distance(x, g).unwrap(), "{} -> {}", x, g);
                }
            }
        }
        for goal in &report.goals {
            if goal.table_exact {
                prop_assert!(goal.reached && goal.excess == Some(0.0), "{:?}", goal);
            }
        }
        prop_assert_eq!(report.detections.nondeterministic_pairs, 0);
    }
}

#[test]
fn an_arm_obstacle_moves_and_the_agent_recovers() {
    let base = world::load("paper-arm:16").unwrap().world;
    let spec = ScheduleSpec::Given(
        Schedule::parse(
            "[[change]]\nat = 20000\nmove_obstacle = 1\nby = [0.6, 0.0]\n",
            "c.toml",
        )
        .unwrap(),
    );
    let mut cw = ChangingWorld::new(&*base, "paper-arm:16", &spec, 60_000, "c.toml").unwrap();
    let (report, _) = live::<u16>(
        &mut cw,
        &config(Rule::Forward, ExplorerKind::Frontier, 60_000, true, 3),
    )
    .unwrap();
    let change = &report.changes[0];
    assert!(
        change.transitions > 0 && change.below_truth_after > 0,
        "{change:?}"
    );
    assert!(change.steps_to_exact.is_some(), "{change:?}");
    assert!(report.detections.outcome > 0);
    assert!(report.exact_at_end);
}

#[test]
fn the_oracle_recovers_too() {
    let base = world::load("grid:6x6:0.2:4").unwrap().world;
    let mut cw = ChangingWorld::new(
        &*base,
        "g",
        &ScheduleSpec::Random { count: 2, seed: 1 },
        60_000,
        "random",
    )
    .unwrap();
    let (report, _) = live::<u16>(
        &mut cw,
        &config(Rule::Model, ExplorerKind::Frontier, 60_000, true, 1),
    )
    .unwrap();
    assert!(report.exact_at_end, "{:?}", report.changes);
}

#[test]
fn live_and_learn_changes_on_the_command_line() {
    let out = ok(&[
        "live",
        "grid:8x8:0.2:1",
        "--changes",
        "random:2:5",
        "--steps",
        "30000",
        "--warmup",
        "5000",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["schema"], "asad.live.v1");
    assert_eq!(v["changes"].as_array().unwrap().len(), 2);
    assert!(v["detections"]["outcome"].as_u64().unwrap() > 0, "{out}");
    assert!(!v["goals"].as_array().unwrap().is_empty());
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("c.csv");
    let png = dir.path().join("c.png");
    ok(&[
        "live",
        "grid:8x8:0.2:1",
        "--changes",
        "random:2:5",
        "--steps",
        "20000",
        "--warmup",
        "5000",
        "--curve",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("steps,fraction_exact,below_truth,goal_success,changes\n"));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let sched = write(
        dir.path(),
        "s.toml",
        "[[change]]\nat = 500\nedge = { from = \"A\", action = \"2\", to = \"B\" }\n",
    );
    let out = ok(&[
        "learn",
        "paper-graph",
        "--changes",
        sched.to_str().unwrap(),
        "--steps",
        "3000",
    ]);
    assert!(out.contains("detections: 1 (outcome 1"), "{out}");
    assert!(out.contains("table exact for the final world"), "{out}");
    let bad = write(dir.path(), "b.toml", "[[change]]\nat = 5\nblock = [\"1,1\"]\n");
    let e = fails(&["learn", "paper-graph", "--changes", bad.to_str().unwrap()]);
    assert!(
        e.contains("b.toml:1: 'block 1,1' does not apply to paper-graph"),
        "{e}"
    );
}

#[test]
fn a_life_is_reproducible_from_its_seed() {
    let base = world::load("paper-arm:12").unwrap().world;
    let spec = ScheduleSpec::Random { count: 3, seed: 4 };
    let run = |seed| {
        let mut cw = ChangingWorld::new(&*base, "paper-arm:12", &spec, 40_000, "random").unwrap();
        let (r, l) = live::<u16>(
            &mut cw,
            &config(Rule::Forward, ExplorerKind::Recent, 40_000, true, seed),
        )
        .unwrap();
        let goals: Vec<_> = r
            .goals
            .iter()
            .map(|g| (g.at, g.goal.clone(), g.reached, g.steps))
            .collect();
        let changes: Vec<_> = r
            .changes
            .iter()
            .map(|c| (c.steps_to_exact, c.detections, c.failed_walks))
            .collect();
        (goals, changes, r.detections, l.into_table())
    };
    let (a, b) = (run(7), run(7));
    assert!(a == b, "the same seed, the same life");
    assert!(run(8).0 != a.0, "another seed, other goals");
}
