#![no_main]
//! Table files and checkpoints, with the CRC recomputed on half of the
//! inputs so that the checks behind it are reached: the plain decoder, the
//! world-checked loader, the memory-mapped reader and checkpoint restore.
use std::path::Path;

use asad::train::checkpoint;
use asad::persist;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.to_vec();
    if bytes.len() > 4 && bytes[0] & 1 == 0 {
        let end = bytes.len() - 4;
        let crc = crc32fast::hash(&bytes[..end]);
        bytes[end..].copy_from_slice(&crc.to_le_bytes());
    }
    let path = Path::new("fuzz.tbl");
    if let Ok(file) = persist::decode(&bytes, path, 1 << 26) {
        let again = persist::encode(&file).expect("a decoded table encodes");
        assert_eq!(
            persist::decode(&again, path, 1 << 26).expect("and decodes").table,
            file.table
        );
    }
    if let Ok((file, Some(state), _world)) = persist::decode_with_world(&bytes, path, 1 << 26) {
        let persist::TableFile { meta, table } = file;
        match table {
            asad::table::AnyTable::U16(t) => drop(checkpoint::restore(meta, t, state, path)),
            asad::table::AnyTable::U32(t) => drop(checkpoint::restore(meta, t, state, path)),
            asad::table::AnyTable::F64(t) => drop(checkpoint::restore(meta, t, state, path)),
        }
    }
});
