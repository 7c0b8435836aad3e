#![no_main]
//! Compressed first-move tables (`.cpd`), with the CRC recomputed on half
//! of the inputs so that the checks behind it are reached: opening with and
//! without the full check, first moves, and walks on the rebuilt world.
use std::path::Path;

use asad::compress::CompressedTable;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.to_vec();
    if bytes.len() > 4 && bytes[0] & 1 == 0 {
        let end = bytes.len() - 4;
        let crc = crc32fast::hash(&bytes[..end]);
        bytes[end..].copy_from_slice(&crc.to_le_bytes());
    }
    let path = Path::new("fuzz.cpd");
    for verify in [true, false] {
        if let Ok(t) = CompressedTable::from_vec(bytes.clone(), path, verify) {
            let n = t.len();
            for f in 0..n.min(8) {
                for g in 0..n.min(8) {
                    let _ = t.first_move(f, g);
                }
            }
            if let Ok(world) = t.world() {
                let states = t.states().to_vec();
                for &a in states.iter().take(4) {
                    for &b in states.iter().take(4) {
                        let _ = t.walk(&*world, a, b);
                    }
                }
            }
        }
    }
});
