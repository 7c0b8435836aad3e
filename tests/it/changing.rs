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

use crate::common::{fails, ok, s, write};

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
            // A change made during the drive may break the path it began on.
            let changed_on_the_way =
                report.changes.iter().any(|c| c.at > goal.at && c.at <= goal.at + goal.steps);
            if goal.table_exact && !changed_on_the_way {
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

/// A change scheduled at or after a life's last step is not made: the user
/// is told before the life begins (it may take minutes), and the report
/// says "not made" instead of "not exact again" about a change that never
/// happened.
#[test]
fn a_change_after_the_end_of_a_life_is_said_not_to_be_made() {
    let dir = tempfile::tempdir().unwrap();
    let sched = write(
        dir.path(),
        "late.toml",
        "[[change]]\nat = 500\nedge = { from = \"A\", action = \"2\", to = \"B\" }\n\
         [[change]]\nat = 3000\nedge = { from = \"B\", action = \"1\", to = \"C\" }\n\
         [[change]]\nat = 9000\nedge = { from = \"C\", action = \"1\", to = \"A\" }\n",
    );
    let args = [
        "learn",
        "paper-graph",
        "--changes",
        sched.to_str().unwrap(),
        "--steps",
        "3000",
    ];
    let o = crate::common::asad(&args);
    assert!(o.status.success());
    let (out, err) = (crate::common::stdout(&o), crate::common::stderr(&o));
    assert!(
        err.contains("warning: change 2 of")
            && err.contains("is at step 3000, at the life's last step (3000)"),
        "{err}"
    );
    assert!(
        err.contains("warning: change 3 of")
            && err.contains("after the life's last step (3000): it will not be made"),
        "{err}"
    );
    assert!(!err.contains("change 1 of"), "{err}");
    assert!(out.contains("3 changes (2 made)"), "{out}");
    assert!(
        out.contains("made after the last step, none left to learn it"),
        "{out}"
    );
    assert!(
        out.contains(
            "change 3 at step 9000: edge C 1 -> A: not made, the life ended at step 3000 (raise --steps)"
        ),
        "{out}"
    );
    // Counts of one in the singular.
    assert!(out.contains("(1 transition, 6 entries below truth)"), "{out}");
    assert!(
        out.contains("detections: 1 (outcome 1") && out.contains("1 consolidation\n"),
        "{out}"
    );
    assert!(!out.contains("not exact again"), "{out}");
    let json = ok(&[&args[..], &["--json"]].concat());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let made: Vec<bool> = v["changes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["made"].as_bool().unwrap())
        .collect();
    assert_eq!(made, [true, true, false], "{json}");
}

#[test]
fn a_teleport_into_a_new_state_after_a_change_is_explored_from() {
    // Many random changes in few steps: the agent's cell is blocked and it
    // is put on a cell new to the learner, where the re-try of suspect
    // pairs indexed the watcher past its end (a panic in
    // Watcher::toward_suspect, 'the len is 20 but the index is 20').
    for (command, changes) in [
        ("live", "random:500:2"),
        ("live", "random:2000:1"),
        ("learn", "random:2000:1"),
    ] {
        let out = ok(&[command, "grid:8x8:0.1:1", "--changes", changes, "--steps", "300"]);
        assert!(
            out.contains("table exact for the final world") || out.contains("not exact"),
            "{out}"
        );
    }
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

/// A walk in a changing grid, step by step, exploring only (the loop of
/// `asad::train::changing`, written out so that every step can be checked).
/// Once every transition a change rewrote, and that the agent had tried
/// before, has been tried again ("repaired"), and at every step from then
/// until the next change: learned >= true on every pair of present states
/// the agent can reach, and the best action of every known entry, taken in
/// the world as it is, leads to a strictly smaller learned distance (an
/// exploit walk can neither loop nor stall). Returns the steps checked.
fn invariants_hold_at_every_step_after_repair(
    spec: &str,
    k: usize,
    change_seed: u64,
    seed: u64,
    rule: Rule,
    explorer: ExplorerKind,
) -> Result<u64, TestCaseError> {
    use asad::SeededRng;
    use asad::learn::{Learner, Watcher};
    use asad::world::World;
    use rand::SeedableRng;
    let base = world::load(spec).unwrap().world;
    let steps = 8_000 * (k as u64 + 1);
    let changes = ScheduleSpec::Random {
        count: k,
        seed: change_seed,
    };
    let Ok(mut cw) = ChangingWorld::new(&*base, spec, &changes, steps, "random") else {
        return Ok(0); // a change that blocked the last free cell
    };
    cw.apply_due(0);
    let (n, a_count) = (cw.state_count(), cw.action_count());
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut learner = Learner::<u16>::new(rule, a_count).with_consolidation(true);
    learner.reserve(n);
    learner.begin_episode(cw.start_state(&mut rng));
    let mut watcher = Watcher::new(a_count);
    let mut explore = explorer.build::<u16>();
    let mut truth = asad::baseline::all_pairs_bfs::<u16, _>(&cw, u128::MAX).unwrap();
    // Pairs a change rewrote that the agent had tried, not yet tried again.
    let mut unrepaired: std::collections::HashSet<(u32, usize)> = Default::default();
    let mut checked = 0;
    for t in 1..=steps {
        let s = learner.current_state().unwrap();
        let action = explore.choose(&learner, &mut rng);
        let step = cw.step(s, action);
        watcher.observe(&mut learner, action, step).unwrap();
        unrepaired.remove(&(s, action));
        if t.is_multiple_of(256.max(n as u64)) {
            watcher.settle(&mut learner);
        }
        let before: Vec<_> = (0..n as u32)
            .flat_map(|x| (0..a_count).map(move |b| (x, b)))
            .map(|(x, b)| cw.step(x, b))
            .collect();
        if !cw.apply_due(t).is_empty() {
            truth = asad::baseline::all_pairs_bfs::<u16, _>(&cw, u128::MAX).unwrap();
            for x in 0..n as u32 {
                for b in 0..a_count {
                    let row = learner.table().row_of(x);
                    let tried = row.is_some_and(|r| learner.tried(r, b) > 0);
                    if cw.is_present(x) && tried && before[x as usize * a_count + b] != cw.step(x, b) {
                        unrepaired.insert((x, b));
                    }
                }
            }
            let here = learner.current_state().unwrap();
            if !cw.is_present(here) {
                learner.begin_episode(cw.start_state(&mut rng));
            }
        }
        if !unrepaired.is_empty() || learner.fraction_tried() < 1.0 {
            continue;
        }
        checked += 1;
        let here = learner.current_state().unwrap();
        let reach = |x: u32| x == here || truth.distance(here, x).is_some_and(|d| d != u16::MAX);
        let table = learner.table();
        for g in (0..n as u32).filter(|&g| cw.is_present(g) && reach(g)) {
            for x in (0..n as u32).filter(|&x| x != g && cw.is_present(x) && reach(x)) {
                let learned = table.distance(x, g).unwrap_or(u16::MAX);
                let true_d = truth.distance(x, g).unwrap();
                prop_assert!(
                    learned >= true_d,
                    "step {t}: {x} -> {g} learned {learned} < true {true_d}"
                );
                if learned == u16::MAX {
                    continue;
                }
                let b = table.best_action(x, g).expect("a known entry has a best action");
                let y = cw.step(x, b).to;
                let after = if y == g {
                    0
                } else {
                    table.distance(y, g).unwrap_or(u16::MAX)
                };
                prop_assert!(
                    after < learned,
                    "step {t}: from {x} toward {g} (learned {learned}) the best action leads to {y} at {after}"
                );
            }
        }
    }
    Ok(checked)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10, ..ProptestConfig::default() })]

    #[test]
    fn the_invariants_hold_at_every_step_once_repaired(
        w in 3usize..6, h in 3usize..6, density in 0u32..3, world_seed in 0u64..1000,
        k in 1usize..4, change_seed in 0u64..1000, seed in 0u64..1000,
        rule in prop::sample::select(vec![Rule::Forward, Rule::Bellman, Rule::Both]),
        explorer in prop::sample::select(vec![ExplorerKind::Recent, ExplorerKind::Frontier]),
    ) {
        let spec = format!("grid:{w}x{h}:0.{density}:{world_seed}");
        invariants_hold_at_every_step_after_repair(&spec, k, change_seed, seed, rule, explorer)?;
    }
}

#[test]
fn the_every_step_check_checks_steps() {
    // The check above is not vacuous: on a world it can learn, most steps
    // after each change are checked.
    let checked = invariants_hold_at_every_step_after_repair(
        "grid:5x5:0.1:3",
        2,
        4,
        1,
        Rule::Forward,
        ExplorerKind::Recent,
    )
    .unwrap();
    assert!(checked > 10_000, "{checked} of 24000 steps checked");
}

#[test]
fn drives_back_to_back_that_know_no_path_still_make_steps() {
    // `--explore-steps 0 --warmup 0`: the first drive's look-up knows no
    // path and fails before a step; the next drive failed at the same
    // look-up, and so on forever, the report growing by a goal each time
    // (a hang that took all memory: live paper-graph --changes random:0:1
    // --steps 10 --warmup 0 --explore-steps 0).
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let base = world::load("paper-graph").unwrap().world;
        let mut results = Vec::new();
        for (rule, steps) in [(Rule::Forward, 10), (Rule::Paper, 200), (Rule::Model, 50)] {
            let spec = ScheduleSpec::Random { count: 3, seed: 1 };
            let mut cw = ChangingWorld::new(&*base, "paper-graph", &spec, steps, "random").unwrap();
            let mut c = config(rule, ExplorerKind::LeastTried, steps, true, 6);
            (c.warmup, c.explore_steps, c.check_every) = (0, 0, 1);
            let (r, _) = live::<u16>(&mut cw, &c).unwrap();
            results.push((steps, r.steps, r.goals.len(), r.explore_steps));
        }
        tx.send(results).unwrap();
    });
    let results = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("a life of a few steps ends");
    for (steps, taken, goals, explored) in results {
        assert_eq!(taken, steps);
        assert!(goals as u64 <= steps, "{goals} goals in {steps} steps");
        assert!(
            explored >= 1,
            "a drive that knew no path was followed by exploring"
        );
    }
    // And through the binary.
    let out = ok(&[
        "live",
        "paper-graph",
        "--changes",
        "random:0:1",
        "--steps",
        "10",
        "--warmup",
        "0",
        "--explore-steps",
        "0",
    ]);
    assert!(out.contains("paper-graph: 10 steps"), "{out}");
}

const STALE_SCHEDULE: &str = r#"[[change]]
at = 0
edge = { from = "D", action = "n", cost = 2 }
[[change]]
at = 0
edge = { from = "D", action = "s", to = "C", cost = 3 }
[[change]]
at = 0
edge = { from = "D", action = "n", to = "B", cost = 7 }
[[change]]
at = 0
edge = { from = "B", action = "n", to = "B" }
[[change]]
at = 0
edge = { from = "E", action = "n", to = "A" }
[[change]]
at = 1
edge = { from = "A", action = "s", cost = 3 }
[[change]]
at = 1
edge = { from = "A", action = "s", to = "B", cost = 3 }
[[change]]
at = 1
edge = { from = "D", action = "n", cost = 2 }
[[change]]
at = 2512
edge = { from = "C", action = "s", to = "B", cost = 3 }
[[change]]
at = 2999
edge = { from = "B", action = "s", to = "B", cost = 7 }
[[change]]
at = 2999
edge = { from = "D", action = "s", cost = 3 }
[[change]]
at = 3000
edge = { from = "E", action = "s", cost = 3 }
[[change]]
at = 3000
edge = { from = "E", action = "n", to = "D", cost = 3 }
[[change]]
at = 3005
edge = { from = "C", action = "s", to = "B", cost = 0.5 }
[[change]]
at = 3005
edge = { from = "B", action = "n", to = "B", cost = 0.5 }
"#;

#[test]
fn eval_counts_stale_entries_of_a_changed_world_instead_of_refusing_its_table() {
    // Found by a sweep: the agent is shut in a part of the world by a change
    // near the end and cannot go back to try again what it knew of the
    // rest. `learn --changes` called the table exact (over the pairs it can
    // reach), and `eval` of its own -o table failed: "2 of 12 pairs have a
    // distance below the exact one ...: the table does not describe this
    // world (was it made on another world, or edited?)".
    let dir = tempfile::tempdir().unwrap();
    let graph = write(
        dir.path(),
        "g.txt",
        "A n B 2\nA s C 1\nB n C 3\nB s A 1\nC n D 5\nC s A 2\nD n A 1\nD s B 4\nE n E 1\nE s A 7\n",
    );
    let changes = write(dir.path(), "c.toml", STALE_SCHEDULE);
    let table = dir.path().join("t.tbl");
    let out = ok(&[
        "learn",
        s(&graph),
        "--changes",
        s(&changes),
        "--steps",
        "3000",
        "--rule",
        "bellman",
        "--explore",
        "anneal",
        "--seed",
        "4",
        "--no-consolidate",
        "-o",
        s(&table),
    ]);
    assert!(out.contains("table exact for the final world"), "{out}");
    let text = ok(&["eval", s(&table)]);
    assert!(
        text.contains("BELOW TRUTH     2 pairs (stale: the world changed where the agent could not go back to try it again)"),
        "{text}"
    );
    let json: serde_json::Value = serde_json::from_str(&ok(&["eval", s(&table), "--json"])).unwrap();
    assert_eq!(json["evaluation"]["pairs_below_truth"], 2, "{json}");
    // (A table of a world that never changed is still refused: bounds.rs.)
}

#[test]
fn a_change_that_blocks_every_cell_is_named_by_line() {
    // The world such a change would make is refused; the error named the
    // grid only ("error: grid:2x2:0:0: every cell is blocked: ..."), not the
    // change that made it.
    let dir = tempfile::tempdir().unwrap();
    let changes = write(
        dir.path(),
        "c.toml",
        "[[change]]\nat = 0\nfree = [\"0,0\"]\n[[change]]\nat = 3\nblock = [\"0,0\", \"1,0\", \"0,1\", \"1,1\"]\n",
    );
    for command in ["live", "learn"] {
        let err = fails(&[command, "grid:2x2:0:0", "--changes", s(&changes), "--steps", "10"]);
        assert!(
            err.contains("c.toml:4: ") && err.contains("every cell is blocked"),
            "{err}"
        );
    }
}
