//! The framing of a table file: magic, version, header, payload, learner-state
//! section and CRC, checked before anything is read from them.

use std::path::Path;

use super::{
    CHANGED_CHECKPOINT_VERSION, CHANGED_FORMAT_VERSION, CHECKPOINT_VERSION, CPD_MAGIC, CRC_LEN,
    FORMAT_VERSION, MAGIC, PREFIX_LEN, SECTION_LEN_LEN, TableMeta, has_state,
};
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
use crate::world::MAX_ACTIONS;

/// Where the parts of a table file lie, once its framing has been checked.
pub(crate) struct Layout {
    /// The parsed header.
    pub meta: TableMeta,
    /// Byte range of the table payload: distances, best actions, row ids.
    pub payload: std::ops::Range<usize>,
    /// Byte range of a checkpoint's learner-state section.
    pub state: Option<std::ops::Range<usize>>,
}

/// The error constructor for damage found in the table file at `path`.
pub(crate) fn corrupt_in(path: &Path) -> impl Fn(String) -> Error + '_ {
    |message: String| Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    }
}

/// Checks a file's framing and parses its header: length, magic, version,
/// CRC (unless `verify_crc` is false), header length, JSON header, and the
/// exact payload length the header implies. Nothing is allocated from a
/// size field before it has been checked against the file's real length.
pub(crate) fn parse_layout(bytes: &[u8], path: &Path, verify_crc: bool) -> Result<Layout> {
    let corrupt = corrupt_in(path);
    let version = check_prefix(bytes, &corrupt)?;
    let body_end = bytes.len() - CRC_LEN;
    let stored_crc = read_u32(bytes, body_end);
    if verify_crc && crc32fast::hash(&bytes[..body_end]) != stored_crc {
        return Err(corrupt(
            "checksum mismatch: the file is corrupted or truncated".to_string(),
        ));
    }
    let (meta, header_end) = parse_header(bytes, version, body_end, &corrupt)?;
    let (payload_len, state) = payload_extent(bytes, &meta, version, header_end, body_end, &corrupt)?;
    let action_count = meta.actions.len();
    if action_count == 0 || action_count > MAX_ACTIONS {
        return Err(corrupt(format!(
            "the header lists {action_count} actions; a world has 1 to {MAX_ACTIONS}"
        )));
    }
    Ok(Layout {
        meta,
        payload: header_end..header_end + payload_len,
        state,
    })
}

/// Checks the length, the magic and the format version; returns the version.
/// Afterwards the file is known to hold at least the prefix and the CRC.
fn check_prefix(bytes: &[u8], corrupt: &impl Fn(String) -> Error) -> Result<u32> {
    if bytes.starts_with(CPD_MAGIC) {
        // Both are "tables" to a user; say which commands take this one.
        return Err(corrupt(
            "it is a compressed first-move table (.cpd), which only `asad query` and `asad render` read (in Python, `asad.load_compressed`)".to_string(),
        ));
    }
    let len = bytes.len();
    if len < PREFIX_LEN + CRC_LEN {
        return Err(corrupt(
            if bytes.starts_with(&MAGIC[..len.min(MAGIC.len())]) && len > 0 {
                format!(
                    "the file is only {len} bytes long, shorter than any table file ({} bytes at least): it is truncated",
                    PREFIX_LEN + CRC_LEN
                )
            } else {
                "not an asad table file (it does not start with the ASADTBL magic)".to_string()
            },
        ));
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(corrupt(
            "not an asad table file (it does not start with the ASADTBL magic)".to_string(),
        ));
    }
    let version = read_u32(bytes, 8);
    if !(FORMAT_VERSION..=CHANGED_CHECKPOINT_VERSION).contains(&version) {
        return Err(corrupt(if version > CHANGED_CHECKPOINT_VERSION {
            format!(
                "format version {version}, written by a newer asad; this asad reads versions {FORMAT_VERSION} (tables), {CHECKPOINT_VERSION} (checkpoints), {CHANGED_FORMAT_VERSION} and {CHANGED_CHECKPOINT_VERSION} (the same, of worlds that changed)"
            )
        } else {
            format!(
                "format version {version}; this asad reads versions {FORMAT_VERSION} (tables), {CHECKPOINT_VERSION} (checkpoints), {CHANGED_FORMAT_VERSION} and {CHANGED_CHECKPOINT_VERSION} (the same, of worlds that changed)"
            )
        }));
    }
    Ok(version)
}

/// Checks the header length against the `body_end` bytes before the CRC and
/// parses the JSON header, which must state the file's `version`; returns it
/// and where it ends.
fn parse_header(
    bytes: &[u8],
    version: u32,
    body_end: usize,
    corrupt: &impl Fn(String) -> Error,
) -> Result<(TableMeta, usize)> {
    let header_len = read_u32(bytes, 12) as usize;
    if header_len as u64 > crate::input::MAX_HEADER_BYTES {
        return Err(corrupt(format!(
            "header length {header_len} is more than the {} bytes asad reads as a header",
            crate::input::MAX_HEADER_BYTES
        )));
    }
    let available = body_end - PREFIX_LEN;
    if header_len > available {
        return Err(corrupt(format!(
            "header length {header_len} exceeds the {available} bytes that follow it"
        )));
    }
    let header_end = PREFIX_LEN + header_len;
    let meta: TableMeta = serde_json::from_slice(&bytes[PREFIX_LEN..header_end])
        .map_err(|e| corrupt(format!("the header is not valid table metadata: {e}")))?;
    if meta.format_version != version {
        return Err(corrupt(format!(
            "the header says format version {} but the file says {version}",
            meta.format_version
        )));
    }
    let changed = version >= CHANGED_FORMAT_VERSION;
    if meta.world.changes.is_some() != changed {
        return Err(corrupt(format!(
            "format version {version} is of {} world, but its header {} a change schedule",
            if changed { "a changed" } else { "an unchanged" },
            if changed { "holds no" } else { "holds" }
        )));
    }
    Ok((meta, header_end))
}

/// Checks that the bytes from `header_end` to the CRC at `body_end` are
/// exactly the payload `meta` implies, followed in a checkpoint by the
/// learner-state section and its length; returns the payload's length and
/// the section's byte range.
fn payload_extent(
    bytes: &[u8],
    meta: &TableMeta,
    version: u32,
    header_end: usize,
    body_end: usize,
    corrupt: &impl Fn(String) -> Error,
) -> Result<(usize, Option<std::ops::Range<usize>>)> {
    let n = meta.states.len();
    let width = distance_bytes(meta.distance);
    let expected = n
        .checked_mul(n)
        .and_then(|nn| nn.checked_mul(width + 1))
        .and_then(|p| p.checked_add(n.checked_mul(4)?));
    let after_header = body_end - header_end;
    // A checkpoint's payload is followed by the state section and its length.
    let (payload_len, state) = match expected {
        Some(e) if has_state(version) && e <= after_header.saturating_sub(SECTION_LEN_LEN) => {
            let at = header_end + e;
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[at..at + SECTION_LEN_LEN]);
            let stated = u64::from_le_bytes(b);
            let actual = (after_header - e - SECTION_LEN_LEN) as u64;
            if stated != actual {
                return Err(corrupt(format!(
                    "the learner-state section says it is {stated} bytes, but {actual} bytes follow the table"
                )));
            }
            (e, Some(at + SECTION_LEN_LEN..body_end))
        }
        _ if has_state(version) => (after_header.saturating_sub(SECTION_LEN_LEN), None),
        _ => (after_header, None),
    };
    if expected != Some(payload_len) || (has_state(version) && state.is_none()) {
        return Err(corrupt(format!(
            "the payload is {} bytes, but {n} states with {} distances need {}{}",
            payload_len,
            meta.distance.name(),
            expected.map_or_else(
                || "more than this machine can address".to_string(),
                |e| e.to_string()
            ),
            if has_state(version) {
                " and a checkpoint needs a learner-state section after them"
            } else {
                ""
            }
        )));
    }
    Ok((payload_len, state))
}

/// The little-endian `u32` at byte `at`.
pub(crate) fn read_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// Bytes of one distance of type `kind` in a table file.
pub(crate) fn distance_bytes(kind: DistanceKind) -> usize {
    crate::with_distance!(kind, D => D::BYTES)
}
