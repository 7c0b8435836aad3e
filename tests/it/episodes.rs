//! Episode boundaries: `Learner::begin_episode` is a teleport, and no path
//! may be recorded across it.
//!
//! The world has two parts with no path between them, as Taxi's
//! destinations do: a one-way-forward line `l0 … l7` (with a slow way back)
//! and a ring `m0 m1 m2`. Episodes begin at `l0` or `m0`, as a Gymnasium
//! `reset` would put them, after a random number of steps. A reset from the
//! end of the line back to `l0` is a shortcut the world does not have, and a
//! reset from one part to the other joins parts that are disconnected; a
//! learner that recorded either would hold an entry below the truth, or a
//! finite one where the truth is infinite. The control test shows that a
//! learner that took the reset for a step does exactly that.
//!
//! Terminal states (`Learner::mark_terminal`) are the other half of
//! episodes: a state where the episode ends has no action to try, and must
//! not look unexplored forever.

use asad::baseline::all_pairs_bfs;
use asad::eval::same_distance;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::{GraphWorld, StateId, Step};
use asad::{Distance, Model, SeededRng, Table, World};
use rand::{RngExt, SeedableRng};

/// `f` moves along the line (or round the ring), `b` back one cell of the
/// line at cost 3 (or the other way round the ring).
fn world() -> GraphWorld {
    let mut text = String::new();
    for i in 0..8usize {
        text.push_str(&format!("l{i} f l{}\n", (i + 1).min(7)));
        text.push_str(&format!("l{i} b l{} 3\n", i.saturating_sub(1)));
    }
    for i in 0..3 {
        text.push_str(&format!("m{i} f m{}\n", (i + 1) % 3));
        text.push_str(&format!("m{i} b m{}\n", (i + 2) % 3));
    }
    GraphWorld::parse(&text, "episodes").unwrap()
}

/// Runs `episodes` episodes of 1 to 20 steps each, every one beginning at
/// `l0` or `m0`. With `reset_as_step`, the reset is fed to the learner as if
/// it were a transition (the bug the episode boundary prevents).
fn learn_in_episodes<D: Distance>(
    w: &GraphWorld,
    rule: Rule,
    explorer: ExplorerKind,
    seed: u64,
    episodes: usize,
    reset_as_step: bool,
) -> Learner<D> {
    let starts = [w.state_by_label("l0").unwrap(), w.state_by_label("m0").unwrap()];
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut learner = Learner::<D>::new(rule, w.action_count());
    let mut ex = explorer.build::<D>();
    for episode in 0..episodes {
        let start = starts[rng.random_range(0..2)];
        if reset_as_step && episode > 0 {
            learner.observe(0, Step { to: start, cost: 1.0 }).unwrap();
        } else {
            learner.begin_episode(start);
        }
        assert_eq!(learner.current_state(), Some(start));
        for _ in 0..rng.random_range(1..=20) {
            let state = learner.current_state().unwrap();
            let action = ex.choose(&learner, &mut rng);
            learner.observe(action, w.step(state, action)).unwrap();
        }
    }
    learner.refresh();
    learner
}

/// Entries of `learned` that no walk of the world supports: below the true
/// distance, or finite where the truth is infinite.
fn unsupported<D: Distance>(w: &GraphWorld, learned: &Table<D>, truth: &Table<D>) -> Vec<String> {
    let mut bad = Vec::new();
    for (f, t, d, _) in learned.known_pairs() {
        let (from, to) = (learned.state(f), learned.state(t));
        let truth_d = truth.distance(from, to).unwrap().to_f64();
        let d = d.to_f64();
        if !truth_d.is_finite() || (d < truth_d && !same_distance(d, truth_d)) {
            bad.push(format!(
                "{} -> {}: learned {d}, true {truth_d}",
                w.state_label(from),
                w.state_label(to)
            ));
        }
    }
    bad
}

/// Every pair of visited states: learned == truth, infinite ones included.
fn assert_exact<D: Distance>(w: &GraphWorld, learned: &Table<D>, truth: &Table<D>, what: &str) {
    for &from in learned.states() {
        for &to in learned.states() {
            let l = learned.distance(from, to).unwrap().to_f64();
            let t = truth.distance(from, to).unwrap().to_f64();
            assert!(
                same_distance(l, t),
                "{what}: {} -> {}: learned {l}, true {t}",
                w.state_label(from),
                w.state_label(to)
            );
        }
    }
}

fn check_rules<D: Distance>() {
    let w = world();
    let truth = all_pairs_bfs::<D, _>(&w, u128::MAX).unwrap();
    let (mut runs, mut covered) = (0, 0);
    for rule in Rule::ALL {
        for explorer in ExplorerKind::ALL {
            for seed in 0..12 {
                runs += 1;
                let what = format!("{} {} {} seed {seed}", D::NAME, rule.name(), explorer.name());
                let mut learner = learn_in_episodes::<D>(&w, rule, explorer, seed, 400, false);
                let bad = unsupported(&w, learner.table(), &truth);
                assert!(bad.is_empty(), "{what}: entries across a reset: {bad:?}");
                // Consolidation closes the table over what was walked: still
                // nothing across a reset, and exact once every edge was taken.
                learner.consolidate();
                assert!(unsupported(&w, learner.table(), &truth).is_empty(), "{what}");
                if learner.fraction_tried() == 1.0 && learner.table().len() == w.state_count() {
                    covered += 1;
                    assert_exact(&w, learner.table(), &truth, &format!("{what}, consolidated"));
                }
            }
        }
    }
    assert!(
        covered * 10 >= runs * 9,
        "only {covered} of {runs} walks took every edge"
    );
}

#[test]
fn no_rule_or_explorer_records_a_path_across_a_reset_u16() {
    check_rules::<u16>();
}

#[test]
fn no_rule_or_explorer_records_a_path_across_a_reset_f64() {
    check_rules::<f64>();
}

#[test]
fn rules_with_a_backup_become_exact_across_many_episodes() {
    let w = world();
    let truth = all_pairs_bfs::<u32, _>(&w, u128::MAX).unwrap();
    for rule in [Rule::Bellman, Rule::Both, Rule::Model] {
        for seed in 0..12 {
            let learner = learn_in_episodes::<u32>(&w, rule, ExplorerKind::Random, seed, 2_000, false);
            assert_exact(
                &w,
                learner.table(),
                &truth,
                &format!("{} seed {seed}", rule.name()),
            );
        }
    }
}

/// The control: the world does have shortcuts a reset could fake, so the
/// tests above can fail.
#[test]
fn a_reset_taken_for_a_step_would_record_false_paths() {
    let w = world();
    let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
    for rule in Rule::ALL {
        let learner = learn_in_episodes::<u16>(&w, rule, ExplorerKind::Random, 1, 300, true);
        let bad = unsupported(&w, learner.table(), &truth);
        assert!(!bad.is_empty(), "{}: expected false paths", rule.name());
    }
}

/// `learn::run` carries on from where `begin_episode` put the agent: it
/// begins a walk of its own only when none has begun.
#[test]
fn run_continues_the_episode_begun() {
    let w = world();
    let m0: StateId = w.state_by_label("m0").unwrap();
    let mut learner = Learner::<u16>::new(Rule::Bellman, w.action_count());
    let mut rng = SeededRng::seed_from_u64(5);
    learner.begin_episode(m0);
    learn::run(
        &w,
        &mut learner,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        200,
        |_| {},
    )
    .unwrap();
    let mut labels: Vec<_> = learner
        .table()
        .states()
        .iter()
        .map(|&s| w.state_label(s).into_owned())
        .collect();
    labels.sort();
    assert_eq!(labels, ["m0", "m1", "m2"]);

    // A new episode on the line: what was learned on the ring stays.
    let l0 = w.state_by_label("l0").unwrap();
    learner.begin_episode(l0);
    learn::run(
        &w,
        &mut learner,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        2_000,
        |_| {},
    )
    .unwrap();
    assert_eq!(learner.table().len(), w.state_count());
    let m1 = w.state_by_label("m1").unwrap();
    assert_eq!(learner.table().distance(m0, m1), Some(1));
    assert_eq!(learner.table().distance(m0, l0), Some(u16::INFINITY));
    assert_eq!(learner.table().distance(l0, m0), Some(u16::INFINITY));
}

/// A line `l0 … l5` (`f` forward, `b` back) where `d` dives, from anywhere,
/// into the hole `h`, which ends the episode, like FrozenLake's holes. The
/// world's model gives `h` self-loops (as Gymnasium's `P` does), but the
/// walk can never act there.
fn lake() -> GraphWorld {
    let mut text = String::new();
    for i in 0..6usize {
        text.push_str(&format!("l{i} f l{}\n", (i + 1).min(5)));
        text.push_str(&format!("l{i} b l{}\n", i.saturating_sub(1)));
        text.push_str(&format!("l{i} d h\n"));
    }
    text.push_str("h f h\nh b h\nh d h\n");
    GraphWorld::parse(&text, "lake").unwrap()
}

/// Episodes from `l0` that end in the hole (terminated) or after 20 steps
/// (truncated), as `asad.gym.learn` runs them; `mark`: tell the learner the
/// hole is terminal.
fn learn_lake(explorer: ExplorerKind, steps: u64, mark: bool, consolidate: bool) -> Learner<u16> {
    let w = lake();
    let (l0, h) = (w.state_by_label("l0").unwrap(), w.state_by_label("h").unwrap());
    let mut rng = SeededRng::seed_from_u64(3);
    let mut learner = Learner::<u16>::new(Rule::Bellman, w.action_count()).with_consolidation(consolidate);
    let mut ex = explorer.build::<u16>();
    learner.begin_episode(l0);
    let mut in_episode = 0;
    for _ in 0..steps {
        let state = learner.current_state().unwrap();
        let action = ex.choose(&learner, &mut rng);
        let step = w.step(state, action);
        learner.observe(action, step).unwrap();
        in_episode += 1;
        let terminated = step.to == h;
        if terminated && mark {
            learner.mark_terminal().unwrap();
        }
        if terminated || in_episode == 20 {
            learner.begin_episode(l0);
            in_episode = 0;
        }
    }
    learner
}

#[test]
fn terminal_states_are_not_explored_forever() {
    let w = lake();
    let h = w.state_by_label("h").unwrap();
    let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
    for explorer in ExplorerKind::ALL {
        let mut learner = learn_lake(explorer, 3_000, true, false);
        let what = explorer.name();
        assert_eq!(learner.table().len(), w.state_count(), "{what}");
        assert!(learner.is_terminal(learner.table().row_of(h).unwrap()), "{what}");
        // Every action of every other state was tried: the hole's do not count.
        assert_eq!(learner.fraction_tried(), 1.0, "{what}");
        learner.consolidate();
        for &from in learner.table().states() {
            for &to in learner.table().states() {
                let l = learner.table().distance(from, to).unwrap();
                let t = if from == h {
                    u16::INFINITY
                } else {
                    truth.distance(from, to).unwrap()
                };
                assert_eq!(l, t, "{what}: {} -> {}", w.state_label(from), w.state_label(to));
            }
        }
    }
}

/// The control: unmarked, the hole keeps untried actions forever, and the
/// frontier explorer dives into it again and again instead of exploring.
#[test]
fn an_unmarked_terminal_state_traps_the_frontier_explorer() {
    let w = lake();
    let learner = learn_lake(ExplorerKind::Frontier, 3_000, false, false);
    assert!(
        learner.table().len() < w.state_count(),
        "{}",
        learner.table().len()
    );
    assert!(learner.fraction_tried() < 1.0);
}

#[test]
fn consolidation_happens_once_the_last_non_terminal_pair_is_tried() {
    let w = lake();
    let h = w.state_by_label("h").unwrap();
    let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
    let exact = |l: &Learner<u16>| {
        let t = l.table();
        t.len() == w.state_count()
            && t.states().iter().filter(|&&s| s != h).all(|&f| {
                t.states()
                    .iter()
                    .all(|&g| t.distance(f, g) == truth.distance(f, g))
            })
    };
    // The first step count at which every pair but the hole's has been tried.
    let covered = (1..1_000)
        .find(|&k| learn_lake(ExplorerKind::Frontier, k, true, true).fraction_tried() == 1.0)
        .expect("the frontier explorer tries every pair");
    assert!(exact(&learn_lake(ExplorerKind::Frontier, covered, true, true)));
    // Not by luck: the same walk unconsolidated is not exact yet.
    assert!(!exact(&learn_lake(ExplorerKind::Frontier, covered, true, false)));
}

/// A state marked terminal that the walk leaves after all is unmarked.
#[test]
fn leaving_a_terminal_state_unmarks_it() {
    let mut learner = Learner::<u16>::new(Rule::Bellman, 1);
    learner.begin_episode(0);
    learner.observe(0, Step { to: 1, cost: 1.0 }).unwrap();
    learner.mark_terminal().unwrap();
    assert!(learner.is_terminal(1));
    assert_eq!(learner.fraction_tried(), 1.0);
    learner.observe(0, Step { to: 0, cost: 1.0 }).unwrap();
    assert!(!learner.is_terminal(1));
    assert_eq!(learner.fraction_tried(), 1.0);
    assert!(Learner::<u16>::new(Rule::Bellman, 1).mark_terminal().is_err());
}
