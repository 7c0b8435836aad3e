//! Limits: each either works or fails with a clear error.
//!
//! - a world too large for memory: refused before learning, with the bytes
//!   needed and the limit;
//! - costs that overflow the distance type: sums saturate to "unknown",
//!   never wrap; costs no type can hold are refused by the parser;
//! - walks longer than a `u16` holds: elapsed times beyond 65535 are
//!   unknown, not wrapped;
//! - more than 2^32 steps: step counters are `u64`; a run continued past
//!   2^32 steps keeps counting and learning.

use std::path::Path;

use asad::learn::{AgentView, Explorer, ExplorerKind, Learner, Rule};
use asad::train::checkpoint::{self, AnyCheckpoint, Run};
use asad::world::{self, ActionId, GraphWorld, World};
use asad::{Distance, SeededRng};
use rand::SeedableRng;

use crate::common::{fails_in, ok_in};

#[test]
fn a_world_too_large_for_memory_is_refused_before_learning() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 800,000 free cells: a u32 table needs 800000² · 5 bytes.
    let err = fails_in(d, &["learn", "grid:1000x1000", "--steps", "10"]);
    // The default limit is the machine's memory (tests/it/bounds.rs).
    assert!(
        err.contains("a table for 800000 states needs 3200000000000 bytes, more than the limit of "),
        "{err}"
    );
    assert!(err.contains("raise --memory-limit"), "{err}");
    // The limit is the option's: 1 MiB refuses paper-arm:36 (1064 states).
    let err = fails_in(d, &["learn", "paper-arm:36", "--memory-limit", "1"]);
    assert!(
        err.contains("1064 states needs 3396288 bytes, more than the limit of 1048576"),
        "{err}"
    );
    // ... and it is also checked when a run is resumed.
    ok_in(
        d,
        &[
            "learn",
            "paper-arm:36",
            "--steps",
            "5000",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let err = fails_in(d, &["learn", "--resume", "c.ckpt", "--memory-limit", "1"]);
    assert!(err.contains("more than the limit of 1048576"), "{err}");
    let err = fails_in(d, &["eval", "c.ckpt", "--memory-limit", "1"]);
    assert!(err.contains("more than the limit"), "{err}");
}

#[test]
fn costs_no_type_holds_are_refused_by_the_parser() {
    for cost in ["1e309", "inf", "NaN", "-1", "0"] {
        let err = GraphWorld::parse(&format!("A x B {cost}\nB x A\n"), "g.txt").unwrap_err();
        assert!(
            err.to_string()
                .starts_with(&format!("g.txt:1: cost '{cost}' is not a positive finite number")),
            "{err}"
        );
    }
}

#[test]
fn huge_costs_pick_f64_and_sums_that_could_overflow_are_refused() {
    use asad::world::analysis::distance_kind_for;
    // Integer costs beyond u32, and sums beyond u32: f64.
    let w = GraphWorld::parse("A x B 4294967295\nB x A 4294967295\n", "g").unwrap();
    assert_eq!(distance_kind_for(&w), asad::DistanceKind::F64);
    // Sums beyond f64::MAX would be infinite: the world says every state
    // reaches every other and the table that there is no path. Such a file
    // is refused, naming the line of the largest cost.
    let err = GraphWorld::parse("A x B 1e308\nB x A 1e308\nA y A 1\nB y B 1\n", "g").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("g:1: cost 1e308 is too large: with 2 states a path may sum past"),
        "{err}"
    );
    // A u16 table given a cost it cannot hold refuses it rather than store it.
    let w = GraphWorld::parse("A x B 100000\nB x A 100000\nA y A 100000\nB y B 100000\n", "g").unwrap();
    let a = w.state_by_label("A").unwrap();
    let mut l = Learner::<u16>::new(Rule::Bellman, 2);
    l.begin_episode(a);
    let err = l.observe(0, w.step(a, 0)).unwrap_err();
    assert!(
        err.to_string().contains("cannot be stored in a u16 table"),
        "{err}"
    );
}

/// Integer sums past the type's range saturate to unknown.
#[test]
fn integer_sums_saturate_to_unknown() {
    // Three states, each step 30000: two steps fit a u16 (60000), the
    // three-step cycle (90000) does not.
    let w = GraphWorld::parse("A x B 30000\nB x C 30000\nC x A 30000\n", "ring").unwrap();
    let mut l = Learner::<u16>::new(Rule::Both, 1);
    let mut rng = SeededRng::seed_from_u64(0);
    l.begin_episode(w.state_by_label("A").unwrap());
    asad::learn::run(
        &w,
        &mut l,
        &mut *ExplorerKind::Random.build(),
        &mut rng,
        100,
        |_| {},
    )
    .unwrap();
    let s = |x| w.state_by_label(x).unwrap();
    assert_eq!(l.table().distance(s("A"), s("B")), Some(30000));
    assert_eq!(l.table().distance(s("A"), s("C")), Some(60000));
    // 90000 mod 65536 would be 24464: it must be unknown instead.
    assert_eq!(l.table().distance(s("A"), s("A")), Some(u16::INFINITY));
    assert!(!l.table().get(0, 0).is_finite());
}

/// Takes the actions of a script, in order.
struct Script(Vec<ActionId>, usize);
impl<D: Distance> Explorer<D> for Script {
    fn choose(&mut self, _: &dyn AgentView<D>, _: &mut SeededRng) -> ActionId {
        self.1 += 1;
        self.0[self.1 - 1]
    }
}

/// A state left for more than 65535 steps: its elapsed time saturates to
/// unknown instead of wrapping to a short, wrong time.
#[test]
fn elapsed_times_beyond_u16_are_unknown_not_wrapped() {
    let w = GraphWorld::parse("A x B\nA y A\nB x B\nB y A\n", "g").unwrap();
    let (a, b) = (w.state_by_label("A").unwrap(), w.state_by_label("B").unwrap());
    for rule in [Rule::Paper, Rule::Bellman, Rule::Forward] {
        let mut l = Learner::<u16>::new(rule, 2);
        l.begin_episode(a);
        // A -x-> B, then 70,000 self-loops in B, then B -y-> A: A was last
        // seen 70,002 steps ago.
        let mut script = vec![0];
        script.extend(std::iter::repeat_n(0, 70_000));
        script.push(1);
        let steps = script.len() as u64;
        let mut rng = SeededRng::seed_from_u64(0);
        asad::learn::run(&w, &mut l, &mut Script(script, 0), &mut rng, steps, |_| {}).unwrap();
        let t = l.table();
        // Wrapped, A's cycle would read 70002 - 65536 = 4466. The walked
        // time is unknown; the forward rule instead relaxes A -x-> B -y-> A
        // (2), a real cycle.
        let cycle = if rule == Rule::Forward { 2 } else { u16::INFINITY };
        assert_eq!(t.distance(a, a), Some(cycle), "{rule:?}");
        assert_eq!(t.distance(b, a), Some(1), "{rule:?}");
        assert_eq!(t.distance(a, b), Some(1), "{rule:?}");
        assert_eq!(t.distance(b, b), Some(1), "{rule:?}");
        assert_eq!(l.steps(), 70_002);
    }
}

/// Sets the integer field `key` of a JSON object text to `f(old)`. Done on
/// the text, because the random generator's 128-bit words do not survive a
/// `serde_json::Value`.
fn edit_field(json: &[u8], key: &str, f: impl Fn(u64) -> u64) -> Vec<u8> {
    let s = String::from_utf8(json.to_vec()).unwrap();
    let pat = format!("\"{key}\":");
    let at = s.find(&pat).unwrap_or_else(|| panic!("no {key} in {s}")) + pat.len();
    let end = at + s[at..].find(|c: char| !c.is_ascii_digit()).unwrap();
    let old: u64 = s[at..end].parse().unwrap();
    format!("{}{}{}", &s[..at], f(old), &s[end..]).into_bytes()
}

/// Rewrites a checkpoint: `header` edits its JSON header, `state` the JSON
/// of its learner-state section; lengths and CRC are fixed up.
fn rewrite(bytes: &[u8], header: impl Fn(&[u8]) -> Vec<u8>, state: impl Fn(&[u8]) -> Vec<u8>) -> Vec<u8> {
    let h = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let new_header = header(&bytes[16..16 + h]);
    let section = asad::persist::decode_with_state(bytes, Path::new("c"), u128::MAX)
        .unwrap()
        .1
        .unwrap();
    let section_start = bytes.len() - 4 - section.len();
    let j = u32::from_le_bytes(section[..4].try_into().unwrap()) as usize;
    let new_state = state(&section[4..4 + j]);
    let mut new_section = (new_state.len() as u32).to_le_bytes().to_vec();
    new_section.extend_from_slice(&new_state);
    new_section.extend_from_slice(&section[4 + j..]);
    let mut out = bytes[..12].to_vec();
    out.extend_from_slice(&(new_header.len() as u32).to_le_bytes());
    out.extend_from_slice(&new_header);
    out.extend_from_slice(&bytes[16 + h..section_start - 8]);
    out.extend_from_slice(&(new_section.len() as u64).to_le_bytes());
    out.extend_from_slice(&new_section);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// A checkpoint's bytes moved forward to claim `steps` steps (every step
/// counter shifted alike, so that the learner state stays consistent).
fn with_steps(bytes: &[u8], steps: u64, plan_total: bool) -> Vec<u8> {
    let old = asad::persist::decode(bytes, Path::new("c"), u128::MAX)
        .unwrap()
        .meta
        .steps
        .unwrap();
    rewrite(
        bytes,
        |h| edit_field(h, "steps", |_| steps),
        |s| {
            let s = edit_field(s, "steps", |_| steps);
            let s = edit_field(&s, "last_improvement", |x| x + steps - old);
            if plan_total {
                edit_field(&s, "steps_total", |_| steps)
            } else {
                s
            }
        },
    )
}

/// A run continued past 2^32 steps: the counters are u64 and keep going,
/// ticks still fall on multiples of 4096, and the table still converges.
#[test]
fn runs_continue_past_two_to_the_32_steps() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let w = world::load("paper-arm:10").unwrap();
    let mut l = Learner::<u16>::new(Rule::Bellman, 4).with_consolidation(true);
    let mut e = ExplorerKind::Anneal.build::<u16>();
    let mut rng = SeededRng::seed_from_u64(3);
    asad::learn::run_ticked(&*w.world, &mut l, &mut *e, &mut rng, 4096, |_| true).unwrap();
    let path = d.join("c.ckpt");
    let run = Run {
        learner: &l,
        explorer_kind: ExplorerKind::Anneal,
        explorer: &*e,
        rng: &rng,
    };
    let plan = serde_json::json!({});
    checkpoint::save(&path, &*w.world, w.source.clone(), run, 3, &plan).unwrap();
    let near = (1u64 << 32) - 4096;
    std::fs::write(&path, with_steps(&std::fs::read(&path).unwrap(), near, false)).unwrap();
    let (c, _) = checkpoint::load(&path, u128::MAX).unwrap();
    let AnyCheckpoint::U16(mut c) = c else { panic!() };
    assert_eq!(c.learner.steps(), near);
    let mut ticks = Vec::new();
    asad::learn::run_ticked(
        &*w.world,
        &mut c.learner,
        &mut *c.explorer,
        &mut c.rng,
        3 * 4096 + 1,
        |t| {
            ticks.push(t.learner.steps());
            true
        },
    )
    .unwrap();
    assert_eq!(c.learner.steps(), (1 << 32) + 2 * 4096 + 1);
    assert_eq!(ticks, vec![1 << 32, (1 << 32) + 4096, (1 << 32) + 2 * 4096]);
    assert!(c.learner.steps_since_improvement() <= c.learner.steps());
    let truth = asad::baseline::all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
    let ev = asad::eval::evaluate(&*w.world, c.learner.table(), &truth, false);
    assert_eq!(ev.below_truth, 0);
    assert!(ev.fraction_exact() > 0.99, "{ev:?}");
}

/// The same through the binary: a checkpoint claiming nearly 2^32 steps
/// resumes to a total beyond 2^32 and reports it.
#[test]
fn the_cli_counts_past_two_to_the_32_steps() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        d,
        &[
            "learn",
            "paper-graph",
            "--steps",
            "8192",
            "--checkpoint",
            "c.ckpt",
        ],
    );
    let near = (1u64 << 32) - 100;
    let bytes = with_steps(&std::fs::read(d.join("c.ckpt")).unwrap(), near, true);
    std::fs::write(d.join("c.ckpt"), bytes).unwrap();

    let total = (1u64 << 32) + 5000;
    let out = ok_in(
        d,
        &[
            "learn",
            "--resume",
            "c.ckpt",
            "--steps",
            &total.to_string(),
            "--json",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["steps"], total);
    assert_eq!(v["resumed_at"], near);
    assert_eq!(v["evaluation"]["fraction_exact"], 1.0);
    let (c, _) = checkpoint::load(&d.join("c.ckpt"), u128::MAX).unwrap();
    assert_eq!(c.meta().steps, Some(total));
}
