//! The portable copies of the vectorised kernels give what the AVX2 copies
//! give. On an AVX2 machine every other suite runs the AVX2 copies; this one
//! forces the portable ones (`asad::simd::set_portable_only`) and compares
//! every learner's table and the Floyd–Warshall table, entry for entry.

use asad::baseline::floyd_warshall::floyd_warshall;
use asad::learn::{ExplorerKind, Learner, Rule};
use asad::{Distance, simd, world};

use crate::common::learned;

/// `f` once with the kernels chosen by the processor and once portable.
fn both_ways<T>(f: impl Fn() -> T) -> (T, T) {
    let chosen = f();
    simd::set_portable_only(true);
    assert!(!simd::avx2_in_use(), "set_portable_only(true) turns AVX2 off");
    let portable = f();
    simd::set_portable_only(false);
    (chosen, portable)
}

fn same_learner<D: Distance>(a: &Learner<D>, b: &Learner<D>, what: &str) {
    assert_eq!(a.table(), b.table(), "{what}: tables");
    assert_eq!(
        a.steps_since_improvement(),
        b.steps_since_improvement(),
        "{what}: last improvement"
    );
    assert_eq!(a.current_state(), b.current_state(), "{what}: where the walk is");
}

#[test]
fn every_rule_learns_the_same_table_with_the_portable_kernels() {
    if !simd::avx2_in_use() {
        eprintln!("this machine has no AVX2: both runs use the portable kernels");
    }
    // 441 cells: several full blocks of 64 and a partial one.
    let grid = world::load("grid:21x21:0.2:3").unwrap().world;
    let weighted = world::GraphWorld::parse(
        "a x b 3\na y c 1\nb x c 2\nb y a 1\nc x a 5\nc y b 2\n",
        "weighted",
    )
    .unwrap();
    let octile = world::load(crate::common::ARENA_MAP).unwrap().world;
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both, Rule::Model] {
        for explorer in [ExplorerKind::Random, ExplorerKind::Frontier] {
            let what = format!("{} {}", rule.name(), explorer.name());
            let (a, b) = both_ways(|| learned::<u16, _>(&*grid, rule, explorer, 7, 6_000));
            same_learner(&a, &b, &what);
            let (a, b) = both_ways(|| learned::<u32, _>(&*grid, rule, explorer, 8, 3_000));
            same_learner(&a, &b, &format!("{what} u32"));
            let (a, b) = both_ways(|| learned::<f64, _>(&weighted, rule, explorer, 9, 400));
            same_learner(&a, &b, &format!("{what} f64"));
            let (a, b) =
                both_ways(|| learned::<asad::distance::Octile, _>(&*octile, rule, explorer, 10, 3_000));
            same_learner(&a, &b, &format!("{what} octile"));
        }
    }
}

#[test]
fn floyd_warshall_agrees_with_the_portable_kernels() {
    let grid = world::load("grid:21x21:0.2:5").unwrap().world;
    let (a, b) = both_ways(|| floyd_warshall::<u16, _>(&*grid, u128::MAX).unwrap());
    assert_eq!(a, b, "Floyd–Warshall");
}
