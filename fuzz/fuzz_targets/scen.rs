#![no_main]
//! Moving AI .scen files, checked against a small map.
use asad::world::{grid::Moves, movingai};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let grid = movingai::parse_map(
        "type octile\nheight 3\nwidth 4\nmap\n..@.\n....\n.T..\n",
        "m.map",
        Moves::Octile,
    )
    .expect("the fixed map parses");
    if let Ok(scenarios) = movingai::parse_scen(&text, "fuzz.scen") {
        for sc in &scenarios {
            let _ = movingai::scenario_labels(&grid, sc);
        }
    }
});
