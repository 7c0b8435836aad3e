#![no_main]
//! Moving AI .map files, both move sets.
use asad::world::{Model, World, grid::Moves, movingai};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for moves in [Moves::Octile, Moves::Four] {
        if let Ok(w) = movingai::parse_map(&text, "fuzz.map", moves) {
            for s in 0..w.state_count().min(1000) as u32 {
                assert_eq!(w.state_by_label(&w.state_label(s)), Some(s));
                for a in 0..w.action_count() {
                    assert!((w.step(s, a).to as usize) < w.state_count());
                }
            }
        }
    }
});
