use asad::SeededRng;
use asad::learn::{self, ExplorerKind, Learner, Rule};
use rand::SeedableRng;
fn main() {
    let rule = Rule::from_name(&std::env::args().nth(1).unwrap()).unwrap();
    let loaded = asad::world::load("paper-arm:64").unwrap();
    let w = &*loaded.world;
    for seed in 0..20 {
        let mut learner = Learner::<u16>::new(rule, w.action_count());
        let mut rng = SeededRng::seed_from_u64(seed);
        let mut ex = ExplorerKind::Random.build();
        learn::run(w, &mut learner, &mut *ex, &mut rng, 60_000, |_| {}).unwrap();
    }
}
