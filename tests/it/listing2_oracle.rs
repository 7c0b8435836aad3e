//! The paper's Listing 2, transcribed literally, as the oracle for
//! `Rule::Paper`: for a fixed seed the library's table must be bit-identical
//! to the listing's arrays after every single step.
//!
//! The oracle is deliberately unoptimised and shares no code with the learner
//! beyond what makes the two walks the same walk: `World::start_state` for
//! `s = npr.randint(nStates)` and the explorers' random draws.

use asad::learn::{self, ExplorerKind, Learner, Rule, explore::different_from};
use asad::world::GraphWorld;
use asad::{Distance, Model, SeededRng, world};
use rand::{RngExt, SeedableRng};

use crate::common::learned;

/// `action(last_action)` of the listing: which explorer picks the next action.
#[derive(Clone, Copy, Debug)]
enum Pick {
    /// "a different action from the previous action" (Section 3.3.1).
    Different,
    /// Uniformly random.
    Random,
}

impl Pick {
    fn kind(self) -> ExplorerKind {
        match self {
            Pick::Different => ExplorerKind::Different,
            Pick::Random => ExplorerKind::Random,
        }
    }
}

/// Where step 2's reset of the arriving state's own counter goes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Order {
    /// The paper's text: step 1 (compare every earlier state) then step 2
    /// (reset the arriving state's counter). The diagonal then holds the
    /// shortest cycle, as in Table 3.
    Text,
    /// Listing 2 as printed: `time_since[s] = 0` (line 4) before the compare
    /// loop, which makes every visited state's distance to itself 0 and so
    /// contradicts the paper's own Table 3.
    Printed,
}

/// The listing's `memory` and `table`, indexed by world state id.
struct Listing2 {
    time_since: Vec<f64>,
    /// -1: no action taken yet in this state.
    last_action: Vec<i64>,
    /// `shortest_time[so][s]`: from `so` to `s`.
    shortest_time: Vec<Vec<f64>>,
    /// -1: no best action yet.
    action: Vec<Vec<i64>>,
}

/// Listing 2, line by line (numbers in the comments are its line numbers).
/// `check(t, s, arrays)` is called after the compare loop of iteration `t`,
/// that is after `t` transitions, in state `s`; it is not part of the listing.
fn explore(
    world: &dyn Model,
    steps: usize,
    pick: Pick,
    order: Order,
    rng: &mut SeededRng,
    mut check: impl FnMut(usize, usize, &Listing2),
) -> Listing2 {
    let n_states = world.state_count();
    let n_actions = world.action_count();
    let tt: Vec<Vec<usize>> = (0..n_states)
        .map(|s| {
            (0..n_actions)
                .map(|a| world.step(s as u32, a).to as usize)
                .collect()
        })
        .collect();
    let mut m = Listing2 {
        time_since: vec![f64::INFINITY; n_states],
        last_action: vec![-1; n_states],
        shortest_time: vec![vec![f64::INFINITY; n_states]; n_states],
        action: vec![vec![-1; n_states]; n_states],
    };
    let action = |last: i64, rng: &mut SeededRng| -> usize {
        match pick {
            Pick::Different => different_from((last >= 0).then_some(last as usize), n_actions, rng),
            Pick::Random => rng.random_range(0..n_actions),
        }
    };
    // 2: s = npr.randint(nStates)
    let mut s = world.start_state(rng) as usize;
    // 3: for _ in range(steps). One more iteration than transitions: the
    // first compare (at the start state, every counter infinite) changes
    // nothing, and the last iteration stops after its compare.
    for t in 0..=steps {
        // 4: memory.time_since[s] = 0   (printed position)
        if order == Order::Printed {
            m.time_since[s] = 0.0;
        }
        // 5-10: every state compares its time since visited with its shortest time to s
        for so in 0..n_states {
            if m.time_since[so] < m.shortest_time[so][s] {
                m.shortest_time[so][s] = m.time_since[so];
                m.action[so][s] = m.last_action[so];
            }
        }
        check(t, s, &m);
        if t == steps {
            break;
        }
        // 4: memory.time_since[s] = 0   (the text's position: after step 1)
        if order == Order::Text {
            m.time_since[s] = 0.0;
        }
        // 11-12: every counter ticks (INFINITY + 1 stays INFINITY)
        for so in 0..n_states {
            m.time_since[so] += 1.0;
        }
        // 13-15
        let a = action(m.last_action[s], rng);
        m.last_action[s] = a as i64;
        s = tt[s][a];
    }
    m
}

/// Runs the oracle and the library side by side from the same seed and
/// asserts, after every step, that every table entry and every last action
/// is identical.
fn assert_library_matches<D: Distance>(world: &dyn Model, pick: Pick, seed: u64, steps: usize, what: &str) {
    let n = world.state_count();
    let mut learner = Learner::<D>::new(Rule::Paper, world.action_count());
    let mut explorer = pick.kind().build::<D>();
    let mut lib_rng = SeededRng::seed_from_u64(seed);
    let mut oracle_rng = SeededRng::seed_from_u64(seed);
    let mut finite_seen = 0usize;
    explore(world, steps, pick, Order::Text, &mut oracle_rng, |t, s, m| {
        // t = 0: only begin the walk (draws the start state).
        learn::run(
            world,
            &mut learner,
            &mut *explorer,
            &mut lib_rng,
            (t > 0) as u64,
            |_| {},
        )
        .unwrap();
        let table = learner.table();
        assert_eq!(
            learner.current_state(),
            Some(s as u32),
            "{what} seed {seed} step {t}: state"
        );
        // Visited: a finite counter, or the state just arrived at for the
        // first time (its counter starts only when it is left).
        let visited = |x: usize| x == s || m.time_since[x].is_finite();
        let n_visited = (0..n).filter(|&x| visited(x)).count();
        assert_eq!(
            table.len(),
            n_visited,
            "{what} {} seed {seed} step {t}: states discovered",
            D::NAME
        );
        for x in 0..n {
            let rx = table.row_of(x as u32);
            assert_eq!(rx.is_some(), visited(x), "{what} step {t}: state {x} known");
            if let Some(rx) = rx {
                let la = learner.last_action(rx).map_or(-1, |a| a as i64);
                assert_eq!(
                    la, m.last_action[x],
                    "{what} seed {seed} step {t}: last action of {x}"
                );
            }
            for g in 0..n {
                let (d, a) = match (rx, table.row_of(g as u32)) {
                    (Some(rx), Some(rg)) => (
                        table.get(rx, rg).to_f64(),
                        table.best(rx, rg).map_or(-1, |a| a as i64),
                    ),
                    _ => (f64::INFINITY, -1),
                };
                assert_eq!(
                    d.to_bits(),
                    m.shortest_time[x][g].to_bits(),
                    "{what} {} {pick:?} seed {seed} step {t}: shortest time {x}->{g}: library {d}, listing {}",
                    D::NAME,
                    m.shortest_time[x][g]
                );
                assert_eq!(
                    a, m.action[x][g],
                    "{what} {pick:?} seed {seed} step {t}: action {x}->{g}"
                );
                finite_seen += d.is_finite() as usize;
            }
        }
    });
    // Guards against a vacuous comparison of two empty tables.
    assert!(finite_seen > 0, "{what}: nothing was learned");
}

/// A random unit-cost world: `n` states, `a` actions, random successors.
fn random_unit_world(n: usize, a: usize, seed: u64) -> GraphWorld {
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut text = String::new();
    for s in 0..n {
        for act in 0..a {
            text.push_str(&format!("s{s} a{act} s{}\n", rng.random_range(0..n)));
        }
    }
    GraphWorld::parse(&text, &format!("random-{n}x{a}-{seed}")).unwrap()
}

fn all_cases(world: &dyn Model, seeds: std::ops::Range<u64>, steps: usize, what: &str) {
    for pick in [Pick::Different, Pick::Random] {
        for seed in seeds.clone() {
            assert_library_matches::<u16>(world, pick, seed, steps, what);
            assert_library_matches::<u32>(world, pick, seed, steps, what);
            assert_library_matches::<f64>(world, pick, seed, steps, what);
        }
    }
}

#[test]
fn library_equals_listing2_on_paper_graph() {
    let w = world::load("paper-graph").unwrap().world;
    all_cases(&*w, 0..6, 3_000, "paper-graph");
}

#[test]
fn library_equals_listing2_on_random_unit_worlds() {
    // Sizes include one action (no choice), one state, and worlds whose
    // start may not reach every state.
    let shapes = [(1, 2), (3, 1), (4, 2), (7, 3), (10, 2), (12, 4), (16, 3)];
    for (i, &(n, a)) in shapes.iter().enumerate() {
        let w = random_unit_world(n, a, 1000 + i as u64);
        all_cases(&w, 0..3, 2_000, &format!("random {n} states {a} actions"));
    }
    // Rows longer than one SIMD register of every distance type, with a
    // ragged tail, so the vectorised update's main loop and tail both run.
    for (i, &(n, a, steps)) in [(37, 3, 2_000), (70, 2, 1_200)].iter().enumerate() {
        let w = random_unit_world(n, a, 2000 + i as u64);
        let learner = learned::<u16, _>(&w, Rule::Paper, ExplorerKind::Random, 0, steps as u64);
        // 256-bit registers hold 16 u16 distances: the rows must be longer.
        assert!(
            learner.table().len() > 32,
            "{n} states: {} discovered",
            learner.table().len()
        );
        all_cases(&w, 0..1, steps, &format!("random {n} states {a} actions"));
    }
}

/// The reason the oracle follows the text, not the printed listing: with the
/// reset first, the compare at `s` sees `time_since[s] == 0` and every visited
/// state's shortest time to itself becomes 0, whereas Table 3's diagonal is
/// the shortest cycle (A: 1, B: 1, C: 3, D: 2, E: 1).
#[test]
fn printed_order_would_zero_the_diagonal_text_order_gives_table3() {
    let w = world::load("paper-graph").unwrap().world;
    let label = |s: usize| w.state_label(s as u32).into_owned();
    let table3_diagonal = [("A", 1.0), ("B", 1.0), ("C", 3.0), ("D", 2.0), ("E", 1.0)];
    let printed = explore(
        &*w,
        5_000,
        Pick::Random,
        Order::Printed,
        &mut SeededRng::seed_from_u64(3),
        |_, _, _| {},
    );
    let text = explore(
        &*w,
        5_000,
        Pick::Random,
        Order::Text,
        &mut SeededRng::seed_from_u64(3),
        |_, _, _| {},
    );
    for s in 0..w.state_count() {
        assert_eq!(
            printed.shortest_time[s][s],
            0.0,
            "printed order, state {}",
            label(s)
        );
        let expected = table3_diagonal.iter().find(|(l, _)| *l == label(s)).unwrap().1;
        assert_eq!(
            text.shortest_time[s][s],
            expected,
            "text order, state {}",
            label(s)
        );
    }
}
