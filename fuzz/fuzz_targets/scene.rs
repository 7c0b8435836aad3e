#![no_main]
//! Arm scene TOML: parse and build the configuration-space world.
use asad::world::{ArmWorld, Model, World};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(w) = ArmWorld::from_toml(&text, "fuzz.toml") {
        for s in 0..w.state_count().min(1000) as u32 {
            for a in 0..w.action_count() {
                assert!((w.step(s, a).to as usize) < w.state_count());
            }
        }
    }
});
