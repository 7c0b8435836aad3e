//! Regression: `Table` equality compared spare capacity, so two tables with
//! the same states and entries were unequal when they had grown differently
//! (a learner that reserved room for the world's states vs one that did not,
//! or a table read back from a file).

use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::{SeededRng, Table, world};
use rand::SeedableRng;

#[test]
fn capacity_does_not_affect_equality() {
    let mut a: Table<u16> = Table::new(2);
    let mut b: Table<u16> = Table::new(2);
    b.reserve(100);
    for t in [&mut a, &mut b] {
        for s in [4, 0, 2] {
            t.insert(s);
        }
        t.set(0, 2, 3, Some(1));
    }
    assert_eq!(a, b);
    b.set(2, 0, 1, Some(0));
    assert_ne!(a, b);
    let mut c = a.clone();
    c.insert(7);
    assert_ne!(a, c, "a different set of states");
}

#[test]
fn a_learner_that_reserved_equals_one_that_did_not() {
    let w = world::load("paper-graph").unwrap().world;
    // `run` reserves room for the world's 5 states; a walk begun by hand
    // grows its table from nothing. Same start, same draws: same table.
    let mut reserved = Learner::<u16>::new(Rule::Bellman, w.action_count());
    let mut rng = SeededRng::seed_from_u64(4);
    learn::run(
        &*w,
        &mut reserved,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        0,
        |_| {},
    )
    .unwrap();
    let start = reserved.current_state().unwrap();
    learn::run(
        &*w,
        &mut reserved,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        300,
        |_| {},
    )
    .unwrap();

    let mut grown = Learner::<u16>::new(Rule::Bellman, w.action_count());
    grown.begin_episode(start);
    let mut rng = SeededRng::seed_from_u64(4);
    let _ = w.start_state(&mut rng); // the draw `run` made for the start
    learn::run(
        &*w,
        &mut grown,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        300,
        |_| {},
    )
    .unwrap();
    assert_eq!(reserved.table(), grown.table());
}
