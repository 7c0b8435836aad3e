//! The evaluation's own tests: the fast ways against the slow ones.
use super::*;
use crate::baseline::all_pairs_bfs;
use crate::learn::{ExplorerKind, Learner, Rule, run};
use crate::rng::SeededRng;
use rand::SeedableRng;

/// The shared walks give what walking every pair does, on tables at
/// every stage of learning, with every rule (the paper rule's tables
/// break the Lyapunov property's strictness often, which is where
/// walks fail), on an arm, a grid with walls and a graph with costs.
#[test]
fn shared_walks_end_where_walking_ends() {
    let worlds = ["paper-arm:10", "grid:9x9:0.3:2", "grid:6x6:0.2:1:wrap"];
    for spec in worlds {
        let w = crate::world::load(spec).unwrap().world;
        let truth = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
        for rule in [Rule::Paper, Rule::Forward, Rule::Bellman] {
            let mut l = Learner::<u32>::new(rule, w.action_count());
            let mut rng = SeededRng::seed_from_u64(11);
            let mut explorer = ExplorerKind::Random.build();
            let mut checked = 0;
            for steps in [30, 200, 1_000, 4_000, 20_000] {
                run(&*w, &mut l, &mut *explorer, &mut rng, steps, |_| {}).unwrap();
                for walks in [u64::MAX, 37] {
                    let fast = evaluate_with(
                        &*w,
                        l.table(),
                        Truth::Table(&truth),
                        walks,
                        None,
                        WalkBy::Fastest,
                        None,
                    );
                    let slow = evaluate_with(
                        &*w,
                        l.table(),
                        Truth::Table(&truth),
                        walks,
                        None,
                        WalkBy::Walking,
                        None,
                    );
                    assert_eq!(fast, slow, "{spec} {} after {steps} more steps", rule.name());
                    checked += fast.unwrap().walks_checked;
                }
            }
            assert!(checked > 0);
        }
    }
    // A table of another world: walks fail on the way.
    let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
    let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
    let foreign = all_pairs_bfs::<u16, _>(&*b, u128::MAX).unwrap();
    let truth = all_pairs_bfs::<u16, _>(&*a, u128::MAX).unwrap();
    let fast = evaluate_with(
        &*a,
        &foreign,
        Truth::Table(&truth),
        u64::MAX,
        None,
        WalkBy::Fastest,
        None,
    )
    .unwrap();
    let slow = evaluate_with(
        &*a,
        &foreign,
        Truth::Table(&truth),
        u64::MAX,
        None,
        WalkBy::Walking,
        None,
    )
    .unwrap();
    assert_eq!(fast, slow);
    assert!(
        fast.walks_reached < fast.walks_checked,
        "some walks fail: {fast:?}"
    );
}

/// Hand-made tables where a step keeps the distance (the walk must
/// fail there), has no action, or leaves the table.
#[test]
fn shared_walks_fail_where_walking_fails() {
    use crate::world::World as _;
    let w = crate::world::GraphWorld::parse("a x b\nb x c\nc x d\nd x d\n", "line").unwrap();
    let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
    let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| w.state_by_label(s).unwrap());
    // (from, goal, distance, best action)
    type Entry = (StateId, StateId, u16, Option<usize>);
    let cases: [&[Entry]; 3] = [
        // a -> b keeps the distance 2: fails (and so does every walk through a).
        &[(a, d, 2, Some(0)), (b, d, 2, Some(0)), (c, d, 1, Some(0))],
        // b has a distance but no action.
        &[(a, d, 3, Some(0)), (b, d, 2, None), (c, d, 1, Some(0))],
        // Every step decreases: walks reach d, through the shared part.
        &[
            (a, d, 3, Some(0)),
            (b, d, 2, Some(0)),
            (c, d, 1, Some(0)),
            (d, d, 1, Some(0)),
        ],
    ];
    for (i, entries) in cases.iter().enumerate() {
        let mut t = Table::<u16>::with_states(1, &[a, b, c, d], u128::MAX).unwrap();
        for &(s, g, dist, action) in entries.iter() {
            let (rs, rg) = (t.row_of(s).unwrap(), t.row_of(g).unwrap());
            t.set(rs, rg, dist, action);
        }
        let fast = evaluate_with(
            &w,
            &t,
            Truth::Table(&truth),
            u64::MAX,
            None,
            WalkBy::Fastest,
            None,
        )
        .unwrap();
        let slow = evaluate_with(
            &w,
            &t,
            Truth::Table(&truth),
            u64::MAX,
            None,
            WalkBy::Walking,
            None,
        )
        .unwrap();
        assert_eq!(fast, slow, "case {i}");
    }
}

#[test]
fn a_stop_ends_an_evaluation_and_no_stop_changes_nothing() {
    let w = crate::world::load("paper-arm:12").unwrap().world;
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    let mut l = Learner::<u16>::new(Rule::Paper, w.action_count());
    let mut rng = SeededRng::seed_from_u64(3);
    run(
        &*w,
        &mut l,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        3_000,
        |_| {},
    )
    .unwrap();
    for walks in [0, 50, u64::MAX] {
        let want = evaluate_sampled(&*w, l.table(), &truth, walks);
        assert!(
            want.pairs > 0 && want.exact < want.pairs,
            "a partly learned table"
        );
        let flag = AtomicUsize::new(0);
        assert_eq!(
            evaluate_unless_stopped(&*w, l.table(), &truth, walks, Some(&flag)),
            Ok(want)
        );
    }
    let flag = AtomicUsize::new(15);
    assert_eq!(
        evaluate_unless_stopped(&*w, l.table(), &truth, 0, Some(&flag)),
        Err(15)
    );
}

/// Learned tables at every stage of learning, of every rule, in worlds
/// of unit, integer and real costs.
fn learning_stages(
    spec: &str,
    explorer: ExplorerKind,
    mut at: impl FnMut(&dyn Model, &Learner<u32>, &Learner<f64>),
) {
    let w = crate::world::load(spec).unwrap().world;
    for rule in [Rule::Paper, Rule::Forward, Rule::Model] {
        let mut a = Learner::<u32>::new(rule, w.action_count());
        let mut b = Learner::<f64>::new(rule, w.action_count());
        let (mut ra, mut rb) = (SeededRng::seed_from_u64(5), SeededRng::seed_from_u64(5));
        let (mut ea, mut eb) = (explorer.build(), explorer.build());
        for steps in [0, 1, 30, 300, 3_000, 30_000] {
            run(&*w, &mut a, &mut *ea, &mut ra, steps, |_| {}).unwrap();
            run(&*w, &mut b, &mut *eb, &mut rb, steps, |_| {}).unwrap();
            a.refresh();
            b.refresh();
            at(&*w, &a, &b);
        }
    }
}

/// Evaluating against the model (verifying rows, searching the rest, on
/// one thread or two) gives what evaluating against the whole truth
/// table gives, on learned tables, foreign tables and the truth itself.
#[test]
fn evaluating_against_the_model_equals_evaluating_against_the_truth() {
    for spec in [
        "paper-arm:10",
        "grid:9x9:0.3:2",
        "grid:6x6:0.2:1:wrap",
        "paper-graph",
    ] {
        let w = crate::world::load(spec).unwrap().world;
        let truth32 = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
        let truth64 = all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap();
        let model32 = verify::ModelRows::new(&*w).unwrap();
        let model64 = verify::ModelRows::new(&*w).unwrap();
        let mut exact_seen = false;
        learning_stages(spec, ExplorerKind::Random, |w, a, b| {
            for walks in [0, 37, u64::MAX] {
                let want = evaluate_sampled(w, a.table(), &truth32, walks);
                for threads in [1, 2] {
                    let got = evaluate_with(
                        w,
                        a.table(),
                        Truth::Model(&model32),
                        walks,
                        None,
                        WalkBy::Fastest,
                        Some(threads),
                    );
                    assert_eq!(got, Ok(want.clone()), "{spec} u32, {threads} threads");
                }
                let want = evaluate_sampled(w, b.table(), &truth64, walks);
                let got = evaluate_with(
                    w,
                    b.table(),
                    Truth::Model(&model64),
                    walks,
                    None,
                    WalkBy::Fastest,
                    Some(2),
                );
                assert_eq!(got, Ok(want), "{spec} f64");
            }
            exact_seen |= evaluate(w, a.table(), &truth32, false).is_exact();
        });
        assert!(exact_seen, "{spec}: some stage is exact");
        assert!(
            evaluate_world(&*w, &truth32, 0, None)
                .unwrap()
                .unwrap()
                .is_exact()
        );
    }
    // A table of another world: verification fails, the search decides.
    let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
    let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
    let foreign = all_pairs_bfs::<u16, _>(&*b, u128::MAX).unwrap();
    let truth = all_pairs_bfs::<u16, _>(&*a, u128::MAX).unwrap();
    let want = evaluate(&*a, &foreign, &truth, true);
    assert!(!want.is_exact() && want.below_truth > 0, "{want:?}");
    assert_eq!(evaluate_world(&*a, &foreign, u64::MAX, None).unwrap(), Some(want));
    // Exact distances with a best action that does not come down: the
    // walks through it are walked, and fail.
    let mut wrong = truth.clone();
    let (g, s) = (wrong.row_of(10).unwrap(), wrong.row_of(11).unwrap());
    let off = (0..a.action_count())
        .find(|&x| Some(x) != wrong.best(s, g))
        .unwrap();
    let d = wrong.get(s, g);
    wrong.set(s, g, d, Some(off));
    let want = evaluate(&*a, &wrong, &truth, true);
    assert!(
        want.is_exact() && want.walks_optimal < want.walks_checked,
        "{want:?}"
    );
    assert_eq!(evaluate_world(&*a, &wrong, u64::MAX, None).unwrap(), Some(want));
    // A stop is seen.
    let flag = AtomicUsize::new(2);
    assert_eq!(evaluate_world(&*a, &truth, 0, Some(&flag)).unwrap(), None);
}

/// The incremental check says "exact" exactly when the evaluation does,
/// checked after every stage of learning, whichever way it gets there.
#[test]
fn the_exactness_check_agrees_with_the_evaluation() {
    // (grid:24x24:0.1:1 has over 512 states: the check splits over threads.)
    for spec in [
        "paper-arm:10",
        "grid:9x9:0.3:2",
        "paper-graph",
        "grid:24x24:0.1:1",
    ] {
        let w = crate::world::load(spec).unwrap().world;
        let truth32 = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
        let truth64 = all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap();
        let mut checks: Option<(ExactnessCheck<u32>, ExactnessCheck<f64>)> = None;
        let mut last_rule_steps = 0;
        let mut verdicts = [0usize; 2];
        learning_stages(spec, ExplorerKind::Frontier, |w, a, b| {
            if a.steps() < last_rule_steps || checks.is_none() {
                // A new rule's learner: a new check.
                checks = Some((ExactnessCheck::new(w).unwrap(), ExactnessCheck::new(w).unwrap()));
            }
            last_rule_steps = a.steps();
            let (ca, cb) = checks.as_mut().unwrap();
            let want = evaluate(w, a.table(), &truth32, false).is_exact();
            assert_eq!(
                ca.check(w, a.table(), None).map(|e| e.is_some()),
                Ok(want),
                "{spec} u32 at {}",
                a.steps()
            );
            let want64 = evaluate(w, b.table(), &truth64, false).is_exact();
            assert_eq!(
                cb.check(w, b.table(), None).map(|e| e.is_some()),
                Ok(want64),
                "{spec} f64 at {}",
                b.steps()
            );
            if want {
                // Once exact, the check's evaluation is the evaluation's.
                assert_eq!(
                    ca.check(w, a.table(), None),
                    Ok(Some(evaluate(w, a.table(), &truth32, false)))
                );
                assert_eq!(
                    cb.check(w, b.table(), None),
                    Ok(Some(evaluate(w, b.table(), &truth64, false)))
                );
            }
            verdicts[usize::from(want)] += 1;
        });
        assert!(
            verdicts[0] > 0 && verdicts[1] > 0,
            "{spec}: both verdicts seen {verdicts:?}"
        );
    }
}

/// Evaluates `table` counting in row order and in the universe's order,
/// and asserts they agree, with and without walks, on one thread and two.
fn both_ways<D: Distance>(w: &dyn Model, table: &Table<D>, truth: Truth<'_, D>, what: &str) {
    for walks in [0, 37, u64::MAX] {
        for threads in [1, 2] {
            let in_order = |row_order| {
                evaluate_in_order(
                    w,
                    table,
                    truth,
                    walks,
                    None,
                    WalkBy::Fastest,
                    Some(threads),
                    row_order,
                )
            };
            assert_eq!(
                in_order(true),
                in_order(false),
                "{what} ({}), walks {walks}, {threads} threads",
                D::NAME
            );
        }
    }
}

/// Counting a goal's pairs in the learned row's order gives what counting
/// them in the universe's order gives, against a truth table and against
/// the model, with and without walks, on learned, foreign and wrong tables
/// (tables that know fewer states than the universe, and below the truth).
#[test]
fn counting_in_row_order_equals_counting_in_the_universes_order() {
    for spec in [
        "paper-arm:10",
        "grid:9x9:0.3:2",
        "grid:6x6:0.2:1:wrap",
        "paper-graph",
    ] {
        let w = crate::world::load(spec).unwrap().world;
        let truth = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
        let model = verify::ModelRows::new(&*w).unwrap();
        learning_stages(spec, ExplorerKind::Random, |w, a, _| {
            both_ways(w, a.table(), Truth::Table(&truth), spec);
            both_ways(w, a.table(), Truth::Model(&model), spec);
        });
        // 2-byte distances are counted in narrow integers.
        let truth16 = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        let model16 = verify::ModelRows::new(&*w).unwrap();
        for rule in [Rule::Paper, Rule::Forward] {
            let mut l = Learner::<u16>::new(rule, w.action_count());
            let mut rng = SeededRng::seed_from_u64(9);
            let mut explorer = ExplorerKind::Random.build();
            for steps in [0, 1, 30, 300, 3_000, 30_000] {
                run(&*w, &mut l, &mut *explorer, &mut rng, steps, |_| {}).unwrap();
                both_ways(&*w, l.table(), Truth::Table(&truth16), spec);
                both_ways(&*w, l.table(), Truth::Model(&model16), spec);
            }
        }
    }
    // States outside the universe with a way into it (x, y lead into the
    // start's cycle but nothing leads to them): their pairs are not counted.
    let text = "a go b\na back c\nb go c\nb back a\nc go a\nc back b\nx go a\nx back y\ny go x\ny back c\n";
    let w = crate::world::graph::GraphWorld::parse(text, "one-way").unwrap();
    let (truth16, truth32) = (
        all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap(),
        all_pairs_bfs::<u32, _>(&w, u128::MAX).unwrap(),
    );
    let (model16, model32) = (
        verify::ModelRows::new(&w).unwrap(),
        verify::ModelRows::new(&w).unwrap(),
    );
    use crate::world::World;
    let start = 0; // a, the first state named
    for steps in [0, 1, 2, 5, 50] {
        let mut l16 = Learner::<u16>::new(Rule::Paper, w.action_count());
        let mut l32 = Learner::<u32>::new(Rule::Paper, w.action_count());
        l16.begin_episode(start);
        l32.begin_episode(start);
        let mut rng = SeededRng::seed_from_u64(1);
        run(
            &w,
            &mut l16,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            steps,
            |_| {},
        )
        .unwrap();
        let mut rng = SeededRng::seed_from_u64(1);
        run(
            &w,
            &mut l32,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            steps,
            |_| {},
        )
        .unwrap();
        let ev = evaluate(&w, l16.table(), &truth16, false);
        assert_eq!(ev.states, 3, "a, b and c are reachable from a");
        assert_eq!(ev.pairs, 9, "{steps} steps: {ev:?}");
        both_ways(&w, l16.table(), Truth::Table(&truth16), "one-way");
        both_ways(&w, l16.table(), Truth::Model(&model16), "one-way");
        both_ways(&w, l32.table(), Truth::Table(&truth32), "one-way");
        both_ways(&w, l32.table(), Truth::Model(&model32), "one-way");
    }
    let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
    let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
    let foreign = all_pairs_bfs::<u32, _>(&*b, u128::MAX).unwrap();
    let truth = all_pairs_bfs::<u32, _>(&*a, u128::MAX).unwrap();
    assert!(evaluate(&*a, &foreign, &truth, false).below_truth > 0);
    both_ways(&*a, &foreign, Truth::Table(&truth), "foreign");
    both_ways(
        &*a,
        &foreign,
        Truth::Model(&verify::ModelRows::new(&*a).unwrap()),
        "foreign",
    );
}

/// An octile table's evaluation is the same on one thread and two: its
/// excesses (`a + b·√2`) are summed exactly, as two integers.
#[test]
fn octile_evaluations_do_not_depend_on_the_threads() {
    use crate::distance::Octile;
    let w = crate::world::load("tests/data/arena.map").unwrap().world;
    let truth = all_pairs_bfs::<Octile, _>(&*w, u128::MAX).unwrap();
    let model = verify::ModelRows::<Octile>::new(&*w).unwrap();
    let mut l = Learner::<Octile>::new(Rule::Paper, w.action_count());
    let mut rng = SeededRng::seed_from_u64(4);
    let mut explorer = ExplorerKind::Random.build();
    for steps in [300, 3_000, 20_000] {
        run(&*w, &mut l, &mut *explorer, &mut rng, steps, |_| {}).unwrap();
        for truth in [Truth::Table(&truth), Truth::Model(&model)] {
            let on = |threads| evaluate_with(&*w, l.table(), truth, 0, None, WalkBy::Fastest, Some(threads));
            let one = on(1).unwrap();
            assert!(one.mean_excess > 0.0 && one.exact < one.pairs, "{one:?}");
            assert_eq!(
                one.mean_excess.to_bits(),
                on(2).unwrap().mean_excess.to_bits(),
                "after {steps} more steps"
            );
        }
    }
}
