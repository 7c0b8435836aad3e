//! Shared-table learning (`learn::parallel`, `asad learn --threads T`):
//!
//! - one agent gives bit for bit the table of a `Learner` with the same
//!   rule, explorer, seed, steps and consolidation setting;
//! - with 2 and 4 agents every table invariant holds: no distance below the
//!   truth, a best action for every finite entry, and following best actions
//!   is a strict Lyapunov descent that reaches the goal within the learned
//!   time (on random graphs, grids and the paper's arm);
//! - with enough steps and consolidation the table is exact;
//! - what cannot share a table is refused with a clear error.

use asad::baseline::all_pairs_bfs;
use asad::learn::parallel::{self, Config, Packed};
use asad::learn::{ExplorerKind, Learner, Rule};
use asad::world::{self, ActionId, GraphWorld, StateId, Step};
use asad::{Distance, DistanceKind, Model, SeededRng, Table, World, exploit};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rand::SeedableRng;

use crate::common::{asad, ok, s, stderr, trained, write};

const RULES: [Rule; 4] = [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both];

fn config(
    rule: Rule,
    explorer: ExplorerKind,
    threads: usize,
    steps: u64,
    seed: u64,
    consolidate: bool,
) -> Config {
    Config {
        rule,
        explorer,
        threads,
        steps,
        seed,
        consolidate,
        start: None,
        limit: u128::MAX,
    }
}

fn single<D: Distance, W: World + ?Sized>(w: &W, c: &Config) -> Table<D> {
    let learner = Learner::<D>::new(c.rule, w.action_count()).with_consolidation(c.consolidate);
    trained(w, learner, c.explorer, c.seed, c.steps).into_table()
}

/// A graph with integer costs and a dead end, so that not every pair is
/// reachable.
const WEIGHTED: &str =
    "a x b 2\na y c 1\nb x c 3\nb y a 1\nc x d 1\nc y a 4\nd x d 1\nd y b 2\ne x a 1\ne y e 5\n";

#[test]
fn one_thread_is_bit_identical_to_a_learner() {
    let grid = world::load("grid:7x6:0.2:3").unwrap().world;
    let arm = world::load("paper-arm:12").unwrap().world;
    let graph = world::load("paper-graph").unwrap().world;
    // More than three blocks of 64 rows, so that the paper update's gap
    // test (skipping blocks with no state visited since the goal's
    // previous visit) skips some blocks and reads others.
    let big_arm = world::load("paper-arm:16").unwrap().world;
    let weighted = GraphWorld::parse(WEIGHTED, "weighted").unwrap();
    let worlds: [(&str, &(dyn Model + Sync), u64); 5] = [
        ("grid", &*grid, 6_000),
        ("arm", &*arm, 9_000),
        ("big arm", &*big_arm, 12_000),
        ("graph", &*graph, 300),
        ("weighted", &weighted, 700),
    ];
    let mut consolidations = 0;
    for (name, w, steps) in worlds {
        for rule in RULES {
            for explorer in ExplorerKind::ALL {
                for consolidate in [false, true] {
                    for seed in [0, 7] {
                        let c = config(rule, explorer, 1, steps, seed, consolidate);
                        let shared = parallel::learn::<u16, _>(w, &c).unwrap();
                        let what =
                            format!("{name} {rule:?} {explorer:?} consolidate={consolidate} seed={seed}");
                        assert_eq!(shared.table, single::<u16, _>(w, &c), "{what}");
                        assert_eq!(shared.agent_steps, vec![steps], "{what}");
                        consolidations += usize::from(shared.consolidated);
                        if rule == Rule::Forward && consolidate {
                            let wide = parallel::learn::<u32, _>(w, &c).unwrap();
                            assert_eq!(wide.table, single::<u32, _>(w, &c), "u32 {what}");
                        }
                    }
                }
            }
        }
    }
    // Consolidation ran mid-run in some cases, and still matched.
    assert!(consolidations > 10, "only {consolidations} runs consolidated");
}

/// Each agent's generator, and so its walk, is fixed by the seed and its index.
#[test]
fn agent_zero_draws_what_a_single_run_draws() {
    use rand::RngExt;
    let mut a = parallel::agent_rng(42, 0);
    let mut b = SeededRng::seed_from_u64(42);
    assert_eq!(a.random::<u64>(), b.random::<u64>());
    let mut c = parallel::agent_rng(42, 1);
    assert_ne!(parallel::agent_rng(42, 0).random::<u64>(), c.random::<u64>());
}

/// `a <= b` up to rounding (the costs here are integers: exact).
fn check_invariants<D: Distance, W: Model + ?Sized>(
    w: &W,
    t: &Table<D>,
    truth: &Table<D>,
) -> Result<(), TestCaseError> {
    for (from_row, goal_row, d, best) in t.known_pairs() {
        let (x, g) = (t.state(from_row), t.state(goal_row));
        let true_d = truth.distance(x, g).unwrap();
        prop_assert!(true_d <= d, "learned d({x},{g}) = {d:?} below truth {true_d:?}");
        prop_assert!(best.is_some(), "d({x},{g}) = {d:?} but no best action");
        let path = exploit::walk(w, t, x, g);
        prop_assert!(path.is_ok(), "walk {x}->{g}: {:?}", path.err());
        prop_assert!(path.unwrap().cost <= d.to_f64());
        // Step by step: the learned time to go falls strictly.
        let (mut state, mut row, mut remaining) = (x, from_row, d);
        for hops in 0.. {
            prop_assert!(hops <= t.len(), "no arrival {x}->{g}");
            let a = t.best(row, goal_row);
            prop_assert!(a.is_some(), "no best action at {state} toward {g}");
            let step = w.step(state, a.unwrap());
            prop_assert!(step.cost <= remaining.to_f64());
            if step.to == g {
                break;
            }
            let next = t.row_of(step.to);
            prop_assert!(next.is_some(), "best action leads to unvisited {}", step.to);
            let to_go = t.get(next.unwrap(), goal_row);
            prop_assert!(
                to_go < remaining,
                "{x}->{g}: at {} {to_go:?} is not below {remaining:?}",
                step.to
            );
            prop_assert!(step.cost + to_go.to_f64() <= remaining.to_f64());
            (state, row, remaining) = (step.to, next.unwrap(), to_go);
        }
    }
    Ok(())
}

/// Exact from every state discovered: everything reachable from it is
/// known, at its true distance.
fn exact<D: Distance, W: Model + ?Sized>(w: &W, t: &Table<D>, truth: &Table<D>) {
    for &x in t.states() {
        for g in 0..w.state_count() as StateId {
            let true_d = truth.distance(x, g).unwrap();
            match t.distance(x, g) {
                Some(d) => assert_eq!(d, true_d, "d({x},{g})"),
                None => assert!(
                    !true_d.is_finite(),
                    "{g} is reachable from {x} but was not discovered"
                ),
            }
        }
    }
}

#[test]
fn several_threads_keep_every_invariant_on_grids_and_the_arm() {
    let worlds = ["grid:12x10:0.25:5", "grid:9x9:0.1:2:wrap", "paper-arm:20"];
    for spec in worlds {
        let w = world::load(spec).unwrap().world;
        let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        for rule in RULES {
            for (threads, explorer) in [
                (2, ExplorerKind::Random),
                (4, ExplorerKind::Frontier),
                (2, ExplorerKind::Different),
                (4, ExplorerKind::Anneal),
                (2, ExplorerKind::LeastTried),
            ] {
                let c = config(rule, explorer, threads, 60_000, 3, false);
                let out = parallel::learn::<u16, _>(&*w, &c).unwrap();
                assert_eq!(out.steps(), 60_000);
                assert_eq!(out.agent_steps.len(), threads);
                check_invariants(&*w, &out.table, &truth)
                    .unwrap_or_else(|e| panic!("{spec} {rule:?} {explorer:?} T={threads}: {e}"));
            }
        }
    }
}

#[test]
fn enough_steps_and_consolidation_make_several_threads_exact() {
    for spec in ["grid:10x10:0.2:1", "paper-arm:20"] {
        let w = world::load(spec).unwrap().world;
        let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        for rule in [Rule::Bellman, Rule::Forward, Rule::Both] {
            for threads in [2, 4] {
                let c = config(rule, ExplorerKind::Frontier, threads, 200_000, 11, true);
                let out = parallel::learn::<u16, _>(&*w, &c).unwrap();
                assert!(out.consolidated, "{spec} {rule:?} T={threads}");
                assert_eq!(out.fraction_tried, 1.0);
                exact(&*w, &out.table, &truth);
                check_invariants(&*w, &out.table, &truth).unwrap();
            }
        }
    }
    // Without consolidation, the forward rule gets there on its own too.
    let w = world::load("grid:8x8:0.1:4").unwrap().world;
    let truth = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
    let c = config(Rule::Both, ExplorerKind::Random, 2, 400_000, 5, false);
    let out = parallel::learn::<u32, _>(&*w, &c).unwrap();
    assert!(!out.consolidated);
    exact(&*w, &out.table, &truth);
}

/// A random graph world with unit or integer costs, as in tests/it/properties.rs.
fn graph_text() -> impl Strategy<Value = String> {
    (1usize..=8, 1usize..=4, any::<bool>()).prop_flat_map(|(n, a, unit)| {
        let cost = if unit {
            Just(1u32).boxed()
        } else {
            (1u32..=5).boxed()
        };
        (
            proptest::collection::vec(0..n, n * a),
            proptest::collection::vec(cost, n * a),
        )
            .prop_map(move |(succ, cost)| {
                let mut text = String::new();
                for s in 0..n {
                    for act in 0..a {
                        let i = s * a + act;
                        text.push_str(&format!("s{s} a{act} s{} {}\n", succ[i], cost[i]));
                    }
                }
                text
            })
    })
}

fn learned_invariants<D: Packed>(w: &GraphWorld, c: &Config) -> Result<(), TestCaseError> {
    let truth = all_pairs_bfs::<D, _>(w, u128::MAX).unwrap();
    let out = parallel::learn::<D, _>(w, c).unwrap();
    prop_assert_eq!(out.steps(), c.steps);
    check_invariants(w, &out.table, &truth)?;
    if out.consolidated {
        // Consolidated over every (state, action) of the states reached:
        // exact between them.
        for (f, g, d, _) in out.table.known_pairs() {
            let (x, y) = (out.table.state(f), out.table.state(g));
            prop_assert_eq!(Some(d), truth.distance(x, y));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_graphs_keep_every_invariant_with_several_threads(
        text in graph_text(),
        rule in proptest::sample::select(RULES.to_vec()),
        explorer in proptest::sample::select(ExplorerKind::ALL.to_vec()),
        threads in 2usize..=4,
        consolidate in any::<bool>(),
        seed in any::<u64>(),
        steps in 0u64..3_000,
        wide in any::<bool>(),
    ) {
        let w = GraphWorld::parse(&text, "proptest").unwrap();
        let c = config(rule, explorer, threads, steps, seed, consolidate);
        if wide {
            learned_invariants::<u32>(&w, &c)?;
        } else {
            learned_invariants::<u16>(&w, &c)?;
        }
    }
}

/// A world that does not say how many states it has.
struct Unbounded;
impl World for Unbounded {
    fn action_count(&self) -> usize {
        1
    }
    fn action_label(&self, _: ActionId) -> std::borrow::Cow<'_, str> {
        "go".into()
    }
    fn state_label(&self, s: StateId) -> std::borrow::Cow<'_, str> {
        s.to_string().into()
    }
    fn state_by_label(&self, label: &str) -> Option<StateId> {
        label.parse().ok()
    }
    fn step(&self, s: StateId, _: ActionId) -> Step {
        Step { to: s + 1, cost: 1.0 }
    }
    fn start_state(&self, _: &mut SeededRng) -> StateId {
        0
    }
}

#[test]
fn what_cannot_share_a_table_is_refused() {
    let w = world::load("grid:4x4").unwrap().world;
    let e = parallel::learn::<u16, _>(&*w, &config(Rule::Model, ExplorerKind::Random, 2, 10, 0, false))
        .unwrap_err();
    assert!(e.to_string().contains("rule model cannot share a table"), "{e}");
    let e = parallel::learn::<u16, _>(&*w, &config(Rule::Forward, ExplorerKind::Random, 0, 10, 0, false))
        .unwrap_err();
    assert!(e.to_string().contains("at least 1"), "{e}");
    let e = parallel::learn_any(
        &*w,
        DistanceKind::F64,
        &config(Rule::Forward, ExplorerKind::Random, 2, 10, 0, false),
    )
    .unwrap_err();
    assert!(matches!(e, asad::Error::SharedTable(_)));
    assert!(e.to_string().contains("integer distances"), "{e}");
    let e = parallel::learn::<u16, _>(
        &Unbounded,
        &config(Rule::Forward, ExplorerKind::Random, 2, 10, 0, false),
    )
    .unwrap_err();
    assert!(e.to_string().contains("does not say how many states"), "{e}");
    let mut c = config(Rule::Forward, ExplorerKind::Random, 2, 10, 0, false);
    c.limit = 1000;
    let e = parallel::learn::<u16, _>(&*w, &c).unwrap_err();
    assert!(matches!(e, asad::Error::TooLarge { states: 13, .. }), "{e}");
    // A world that leads beyond the bound it gave.
    let lying = GraphWorld::parse("a go b\nb go a\n", "g").unwrap();
    struct Lies<'a>(&'a GraphWorld);
    impl World for Lies<'_> {
        fn action_count(&self) -> usize {
            1
        }
        fn action_label(&self, a: ActionId) -> std::borrow::Cow<'_, str> {
            self.0.action_label(a)
        }
        fn state_label(&self, s: StateId) -> std::borrow::Cow<'_, str> {
            s.to_string().into()
        }
        fn state_by_label(&self, l: &str) -> Option<StateId> {
            self.0.state_by_label(l)
        }
        fn step(&self, s: StateId, _: ActionId) -> Step {
            Step { to: s + 5, cost: 1.0 }
        }
        fn start_state(&self, _: &mut SeededRng) -> StateId {
            0
        }
        fn state_count_hint(&self) -> Option<usize> {
            Some(2)
        }
    }
    let e = parallel::learn::<u16, _>(
        &Lies(&lying),
        &config(Rule::Forward, ExplorerKind::Random, 2, 10, 0, false),
    )
    .unwrap_err();
    assert!(e.to_string().contains("led to state 5"), "{e}");
}

#[test]
fn cli_learns_with_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.tbl");
    let j: serde_json::Value = serde_json::from_str(&ok(&[
        "learn",
        "grid:8x8:0.1:2",
        "--threads",
        "2",
        "--explore",
        "frontier",
        "--steps",
        "100000",
        "--json",
        "-o",
        s(&out),
    ]))
    .unwrap();
    assert_eq!(j["threads"], 2);
    assert_eq!(j["steps"], 100_000);
    assert_eq!(j["consolidate"], true);
    assert!(j["steps_per_second"].as_f64().unwrap() > 0.0);
    assert!(j["ns_per_state_step"].as_f64().unwrap() > 0.0);
    assert_eq!(j["evaluation"]["fraction_exact"], 1.0, "{j}");
    // The saved table is an ordinary table file.
    let start = j["start"].as_str().unwrap();
    ok(&["query", s(&out), start, start]);

    let text = ok(&["learn", "grid:5x5", "--threads", "2", "--steps", "20000"]);
    assert!(text.contains("2 threads"));
}

#[test]
fn cli_refuses_what_threads_do_not_support() {
    for (extra, says) in [
        (&["--checkpoint", "x.ckpt"][..], "--checkpoint"),
        (&["--until-exact"][..], "--until-exact"),
        (&["--until-stable", "1000"][..], "--until-stable"),
        (&["--curve", "c.csv"][..], "--curve"),
        (&["--rule", "model"][..], "rule model"),
        (&["--threads", "0"][..], "--threads 0"),
    ] {
        let mut args = vec!["learn", "grid:5x5", "--steps", "100"];
        args.extend_from_slice(extra);
        if !extra.contains(&"--threads") {
            args.extend(["--threads", "2"]);
        }
        let o = asad(&args);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // A weighted world with real costs: f64 distances cannot be shared.
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "real.graph", "a x b 0.5\nb x a 1.25\n");
    let o = asad(&["learn", s(&g), "--threads", "2", "--steps", "100"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("integer distances"));
}
