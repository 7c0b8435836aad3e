#![no_main]
//! Change schedules (TOML): parse, then compile onto a small grid.
use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(s) = Schedule::parse(&text, "fuzz.toml") {
        let w = asad::world::load("grid:8x8:0.2:1").unwrap().world;
        let _ = ChangingWorld::new(&*w, "grid", &ScheduleSpec::Given(s), 1000, "fuzz.toml");
    }
});
