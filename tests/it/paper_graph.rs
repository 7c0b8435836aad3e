//! The paper's graph world (Figure 1): Tables 3 and 4 from every method.

use asad::baseline::{all_pairs_bfs, floyd_warshall};
use asad::eval::evaluate;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::{Distance, Model, SeededRng, Table};
use rand::SeedableRng;

use crate::common::{LABELS, TABLE3, TABLE4, learned, paper_graph};

/// The table laid out as the paper's Tables 3 and 4 (by state label).
fn as_paper_tables(w: &dyn Model, t: &Table<u16>) -> ([[u16; 5]; 5], [[String; 5]; 5]) {
    let mut d = [[0u16; 5]; 5];
    let mut a: [[String; 5]; 5] = Default::default();
    for (i, from) in LABELS.iter().enumerate() {
        for (j, to) in LABELS.iter().enumerate() {
            let (f, g) = (w.state_by_label(from).unwrap(), w.state_by_label(to).unwrap());
            d[i][j] = t.distance(f, g).unwrap_or(u16::INFINITY);
            a[i][j] = t
                .best_action(f, g)
                .map(|x| w.action_label(x).into_owned())
                .unwrap_or_default();
        }
    }
    (d, a)
}

fn assert_paper_tables(w: &dyn Model, t: &Table<u16>, what: &str) {
    let (d, a) = as_paper_tables(w, t);
    assert_eq!(d, TABLE3, "{what}: distances differ from Table 3");
    let a: Vec<Vec<&str>> = a.iter().map(|r| r.iter().map(String::as_str).collect()).collect();
    let expected: Vec<Vec<&str>> = TABLE4.iter().map(|r| r.to_vec()).collect();
    assert_eq!(a, expected, "{what}: actions differ from Table 4");
}

#[test]
fn bfs_gives_tables_3_and_4() {
    let w = paper_graph();
    assert_paper_tables(&*w, &all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap(), "BFS");
}

#[test]
fn floyd_warshall_gives_tables_3_and_4() {
    let w = paper_graph();
    assert_paper_tables(
        &*w,
        &floyd_warshall::<u16, _>(&*w, u128::MAX).unwrap(),
        "Floyd–Warshall",
    );
}

/// Steps until the table equals the truth, checking after every step.
fn steps_to_exact(rule: Rule, explorer: ExplorerKind, seed: u64, max: u64) -> Option<u64> {
    let w = paper_graph();
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    let mut learner = Learner::<u16>::new(rule, w.action_count());
    let mut ex = explorer.build();
    let mut rng = SeededRng::seed_from_u64(seed);
    for step in 1..=max {
        learn::run(&*w, &mut learner, &mut *ex, &mut rng, 1, |_| {}).unwrap();
        if evaluate(&*w, learner.table(), &truth, false).is_exact() {
            return Some(step);
        }
    }
    None
}

#[test]
fn every_rule_learns_tables_3_and_4_with_random_exploration() {
    for rule in [Rule::Paper, Rule::Bellman, Rule::Model] {
        let w = paper_graph();
        let learner = learned::<u16, _>(&*w, rule, ExplorerKind::Random, 42, 5_000);
        assert_paper_tables(&*w, learner.table(), rule.name());
    }
}

#[test]
fn bellman_needs_fewer_steps_than_the_paper_rule() {
    let mut paper = Vec::new();
    let mut bellman = Vec::new();
    for seed in 0..101 {
        paper.push(
            steps_to_exact(Rule::Paper, ExplorerKind::Random, seed, 100_000).expect("paper rule converges"),
        );
        bellman.push(
            steps_to_exact(Rule::Bellman, ExplorerKind::Random, seed, 100_000).expect("bellman converges"),
        );
    }
    paper.sort_unstable();
    bellman.sort_unstable();
    let (mp, mb) = (paper[50], bellman[50]);
    eprintln!("median steps to exact over 101 seeds: paper {mp}, bellman {mb}");
    assert!(mb < mp, "bellman median {mb} not below paper median {mp}");
}
