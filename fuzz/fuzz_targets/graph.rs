#![no_main]
//! Graph files: parse, then walk every transition of what parses.
use asad::world::{GraphWorld, Model, World};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(w) = GraphWorld::parse(&text, "fuzz.txt") {
        for s in 0..w.state_count() as u32 {
            assert_eq!(w.state_by_label(&w.state_label(s)), Some(s));
            for a in 0..w.action_count() {
                assert!((w.step(s, a).to as usize) < w.state_count());
            }
        }
    }
});
