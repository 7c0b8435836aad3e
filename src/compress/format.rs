//! The bytes of a `.cpd` file: writing them (streamed, with the CRC
//! computed on the way) and checking their framing before anything is read.

use std::io::Write;
use std::path::Path;

use super::build::Runs;
use super::{CPD_MAGIC, CPD_VERSION, CpdMeta, MAX_ROWS};
use crate::error::{Error, Result};
use crate::world::{MAX_ACTIONS, StateId};

/// Magic, version and header length.
const PREFIX_LEN: usize = 16;
const CRC_LEN: usize = 4;

/// What a `.cpd` file holds: its header, the state id and rank of each
/// row, and the runs.
pub(crate) struct Parts<'a> {
    pub ids: &'a [StateId],
    pub rank: &'a [u32],
    pub runs: &'a Runs,
}

/// A writer that also computes the CRC of what passes through it.
struct Crc<'a> {
    inner: &'a mut dyn Write,
    hasher: crc32fast::Hasher,
}

impl Write for Crc<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The header `meta` as JSON, checked to fit its length field.
pub(crate) fn header(meta: &CpdMeta) -> Result<Vec<u8>> {
    let json = serde_json::to_vec(meta).map_err(|e| Error::Encode {
        what: "the compressed table's header",
        message: e.to_string(),
    })?;
    if json.len() as u64 > crate::input::MAX_HEADER_BYTES {
        return Err(Error::HeaderTooLarge {
            what: "the compressed table's header",
            bytes: json.len(),
        });
    }
    Ok(json)
}

/// Writes the file: prefix, `header` (from [`header`]), ids, ranks,
/// offsets, runs and the CRC of all of them.
pub(crate) fn write_to(parts: &Parts<'_>, header: &[u8], w: &mut dyn Write) -> std::io::Result<()> {
    let mut w = Crc {
        inner: w,
        hasher: crc32fast::Hasher::new(),
    };
    w.write_all(CPD_MAGIC)?;
    w.write_all(&CPD_VERSION.to_le_bytes())?;
    w.write_all(&(header.len() as u32).to_le_bytes())?;
    w.write_all(header)?;
    let mut buf = Vec::with_capacity(1 << 16);
    let mut put = |w: &mut Crc<'_>, bytes: &[u8], last: bool| -> std::io::Result<()> {
        buf.extend_from_slice(bytes);
        if last || buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
        Ok(())
    };
    for &id in parts.ids {
        put(&mut w, &id.to_le_bytes(), false)?;
    }
    for &r in parts.rank {
        put(&mut w, &r.to_le_bytes(), false)?;
    }
    for &o in &parts.runs.offsets {
        put(&mut w, &o.to_le_bytes(), false)?;
    }
    for &r in &parts.runs.runs {
        put(&mut w, &r.to_le_bytes(), false)?;
    }
    put(&mut w, &[], true)?;
    let crc = w.hasher.clone().finalize();
    w.inner.write_all(&crc.to_le_bytes())
}

/// Where the parts of a checked `.cpd` file lie.
pub(crate) struct Layout {
    pub meta: CpdMeta,
    pub ids_at: usize,
    pub rank_at: usize,
    pub offsets_at: usize,
    pub runs_at: usize,
}

/// The error for damage found in the `.cpd` file at `path`.
pub(crate) fn corrupt(path: &Path, message: String) -> Error {
    Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    }
}

/// Checks the framing of a `.cpd` file: length, magic, version, CRC (with
/// `verify_crc`), header, and the exact length the header implies. Nothing
/// is sized from a field before it is checked against the file's length.
pub(crate) fn parse(bytes: &[u8], path: &Path, verify_crc: bool) -> Result<Layout> {
    let bad = |m: String| corrupt(path, m);
    let len = bytes.len();
    let not_cpd =
        || bad("not a compressed first-move table (it does not start with the ASADCPD magic)".into());
    if len < PREFIX_LEN + CRC_LEN {
        if len > 0 && bytes.starts_with(&CPD_MAGIC[..len.min(8)]) {
            return Err(bad(format!(
                "the file is only {len} bytes long, shorter than any compressed table ({} bytes at least): it is truncated",
                PREFIX_LEN + CRC_LEN
            )));
        }
        return Err(not_cpd());
    }
    if &bytes[..8] != CPD_MAGIC {
        return Err(not_cpd());
    }
    let version = u32_at(bytes, 8);
    if version != CPD_VERSION {
        let newer = if version > CPD_VERSION {
            ", written by a newer asad"
        } else {
            ""
        };
        return Err(bad(format!(
            "compressed-table format version {version}{newer}; this asad reads version {CPD_VERSION}"
        )));
    }
    let body_end = len - CRC_LEN;
    if verify_crc && crc32fast::hash(&bytes[..body_end]) != u32_at(bytes, body_end) {
        return Err(bad("checksum mismatch: the file is corrupted or truncated".into()));
    }
    let header_len = u32_at(bytes, 12) as usize;
    if header_len > body_end - PREFIX_LEN {
        return Err(bad(format!(
            "header length {header_len} exceeds the {} bytes that follow it",
            body_end - PREFIX_LEN
        )));
    }
    let header_end = PREFIX_LEN + header_len;
    let meta: CpdMeta = serde_json::from_slice(&bytes[PREFIX_LEN..header_end])
        .map_err(|e| bad(format!("the header is not valid compressed-table metadata: {e}")))?;
    if meta.format_version != CPD_VERSION {
        return Err(bad(format!(
            "the header says format version {} but the file says {version}",
            meta.format_version
        )));
    }
    let n = meta.table.states.len();
    let actions = meta.table.actions.len();
    if n > MAX_ROWS {
        return Err(bad(format!(
            "the header lists {n} states; a compressed table holds at most {MAX_ROWS}"
        )));
    }
    if actions == 0 || actions > MAX_ACTIONS {
        return Err(bad(format!(
            "the header lists {actions} actions; a world has 1 to {MAX_ACTIONS}"
        )));
    }
    let expected = (meta.runs as u128) * 4 + 16 * n as u128 + 8;
    let actual = (body_end - header_end) as u128;
    if expected != actual {
        return Err(bad(format!(
            "{actual} bytes follow the header, but {n} states and {} runs need {expected}",
            meta.runs
        )));
    }
    let ids_at = header_end;
    let rank_at = ids_at + 4 * n;
    let offsets_at = rank_at + 4 * n;
    let runs_at = offsets_at + 8 * (n + 1);
    Ok(Layout {
        meta,
        ids_at,
        rank_at,
        offsets_at,
        runs_at,
    })
}

/// The little-endian `u32` at byte `at`.
pub(crate) fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// The little-endian `u64` at byte `at`.
pub(crate) fn u64_at(bytes: &[u8], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(b)
}
