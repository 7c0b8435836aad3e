//! Table files: a learned (or computed) table with everything needed to use
//! it again, in one checksummed file.
//!
//! # Layout (format version 1)
//!
//! All integers are little-endian.
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `ASADTBL\n` |
//! | 4 | format version, `u32` (1) |
//! | 4 | header length `H`, `u32` |
//! | `H` | header: [`TableMeta`] as JSON |
//! | `N·N·B` | distances, goal-major (`[goal][source]`), `B` bytes each ([`Distance::write_le`]) |
//! | `N·N` | best actions, same order, one byte each (255 = none) |
//! | `4·N` | world state id of each row, `u32` |
//! | 4 | CRC-32 of every preceding byte |
//!
//! `N` is the number of state labels in the header and `B` the width of its
//! distance type.
//!
//! # Format version 2: checkpoints
//!
//! A checkpoint ([`crate::learn::checkpoint`]) is a version-1 file with the
//! version field (and the header's `format_version`) set to 2 and one more
//! section between the row ids and the CRC:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | length `S` of the learner-state section, `u64` |
//! | `S` | the learner, explorer and random-generator state, and the run's plan |
//!
//! Everything before it is a complete table, so `query` and `eval` use a
//! checkpoint like any table file ([`load`] checks the whole CRC and ignores
//! the section). Plain tables are still written as version 1, which every
//! reader of this crate reads; a reader that knows only version 1 refuses a
//! checkpoint by its version number. The header carries the world itself ([`WorldSource`]: the
//! file's text for file worlds), so a table can be used after the world file
//! has moved or changed.
//!
//! Loading never trusts a field it has not checked: the checksum comes before
//! the header is parsed, and the payload length must equal exactly what the
//! header implies before anything is allocated from it.

pub mod mapped;

use std::path::Path;

use crate::atomic_file;
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
use crate::learn::{ExplorerKind, Rule};
use crate::table::{AnyTable, NO_ACTION, Table, check_size};
use crate::with_table;
use crate::world::{self, MAX_ACTIONS, Model, StateId, World, WorldSource};

/// The first 8 bytes of every table file.
pub const MAGIC: &[u8; 8] = b"ASADTBL\n";

/// The format version of plain table files: the version this crate writes
/// for tables, and the oldest it reads.
pub const FORMAT_VERSION: u32 = 1;

/// The format version of checkpoints: a table plus a learner-state section
/// (see the [module docs](self)). The newest version this crate reads.
pub const CHECKPOINT_VERSION: u32 = 2;

/// Bytes of the state-section length field in version-2 files.
const SECTION_LEN_LEN: usize = 8;

/// Memory [`load`] allows a table to take once loaded (8 GiB).
pub const DEFAULT_LOAD_LIMIT: u128 = 8 << 30;

/// Magic, version and header length.
const PREFIX_LEN: usize = 16;
const CRC_LEN: usize = 4;

/// How a table was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Method {
    /// Learned model-free by [`crate::learn`].
    Learn,
    /// Computed by [`crate::baseline::all_pairs_bfs()`].
    Bfs,
    /// Computed by [`crate::baseline::floyd_warshall()`].
    FloydWarshall,
}

impl Method {
    /// Name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Learn => "learn",
            Method::Bfs => "bfs",
            Method::FloydWarshall => "floyd-warshall",
        }
    }
}

/// Everything about a table except its numbers: stored as the JSON header.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableMeta {
    /// Always [`FORMAT_VERSION`] when written by this crate.
    pub format_version: u32,
    /// The world the table belongs to.
    pub world: WorldSource,
    /// How the table was made.
    pub method: Method,
    /// The update rule, for learned tables.
    pub rule: Option<Rule>,
    /// The explorer, for learned tables.
    pub explorer: Option<ExplorerKind>,
    /// The random seed, for learned tables.
    pub seed: Option<u64>,
    /// Exploration steps, for learned tables.
    pub steps: Option<u64>,
    /// Label of the state the walk began in, for learned tables.
    #[serde(default)]
    pub start: Option<String>,
    /// Version of asad that wrote the file.
    pub asad_version: String,
    /// Label of the world state of each table row, in row order.
    pub states: Vec<String>,
    /// Label of each action, in action order.
    pub actions: Vec<String>,
    /// The distance type of the payload.
    pub distance: DistanceKind,
}

impl TableMeta {
    /// Metadata describing `table`, made by `method` on `world` (loaded from
    /// `source`). The learning fields (`rule`, `explorer`, `seed`, `steps`,
    /// `start`) are left empty for the caller to fill in.
    pub fn new<W: World + ?Sized>(world: &W, source: WorldSource, method: Method, table: &AnyTable) -> Self {
        TableMeta {
            format_version: FORMAT_VERSION,
            world: source,
            method,
            rule: None,
            explorer: None,
            seed: None,
            steps: None,
            start: None,
            asad_version: env!("CARGO_PKG_VERSION").to_string(),
            states: table
                .states()
                .iter()
                .map(|&s| world.state_label(s).into_owned())
                .collect(),
            actions: (0..world.action_count())
                .map(|a| world.action_label(a).into_owned())
                .collect(),
            distance: table.kind(),
        }
    }
}

/// A table with its metadata: the content of a table file.
#[derive(Clone, Debug, PartialEq)]
pub struct TableFile {
    /// What the table is and where it came from.
    pub meta: TableMeta,
    /// The distances and best actions.
    pub table: AnyTable,
}

/// Serialises a table file to bytes (the layout in the [module docs](self)).
///
/// # Errors
/// [`Error::Invalid`] when the metadata does not describe the table (number
/// of states or actions, distance type).
pub fn encode(file: &TableFile) -> Result<Vec<u8>> {
    encode_parts(file, None)
}

/// Serialises a checkpoint: the table file and, after it, the opaque
/// learner-state section `state` (format version 2).
///
/// # Errors
/// As [`encode`].
pub fn encode_with_state(file: &TableFile, state: &[u8]) -> Result<Vec<u8>> {
    encode_parts(file, Some(state))
}

fn encode_parts(file: &TableFile, state: Option<&[u8]>) -> Result<Vec<u8>> {
    let version = if state.is_some() {
        CHECKPOINT_VERSION
    } else {
        FORMAT_VERSION
    };
    let meta = &file.meta;
    let n = file.table.len();
    let action_count = with_table!(&file.table, t => t.action_count());
    if meta.states.len() != n {
        return Err(Error::Invalid(format!(
            "table metadata lists {} states but the table has {n}",
            meta.states.len()
        )));
    }
    if meta.actions.len() != action_count {
        return Err(Error::Invalid(format!(
            "table metadata lists {} actions but the table has {action_count}",
            meta.actions.len()
        )));
    }
    if meta.distance != file.table.kind() {
        return Err(Error::Invalid(format!(
            "table metadata says distance type {} but the table is {}",
            meta.distance.name(),
            file.table.kind().name()
        )));
    }
    let mut header_meta = meta.clone();
    header_meta.format_version = version;
    let header = serde_json::to_vec(&header_meta)
        .map_err(|e| Error::Invalid(format!("table metadata cannot be written as JSON: {e}")))?;
    let header_len = u32::try_from(header.len())
        .map_err(|_| Error::Invalid(format!("table header of {} bytes exceeds 4 GiB", header.len())))?;
    let bytes = distance_bytes(meta.distance);
    let extra = state.map_or(0, |s| SECTION_LEN_LEN + s.len());
    let mut out =
        Vec::with_capacity(PREFIX_LEN + header.len() + n * n * (bytes + 1) + 4 * n + extra + CRC_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&header_len.to_le_bytes());
    out.extend_from_slice(&header);
    with_table!(&file.table, t => write_payload(t, &mut out));
    if let Some(state) = state {
        out.extend_from_slice(&(state.len() as u64).to_le_bytes());
        out.extend_from_slice(state);
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

fn write_payload<D: Distance>(t: &Table<D>, out: &mut Vec<u8>) {
    let n = t.len();
    for goal in 0..n {
        for source in 0..n {
            t.get(source, goal).write_le(out);
        }
    }
    for goal in 0..n {
        for source in 0..n {
            out.push(t.best(source, goal).map_or(NO_ACTION, |a| a as u8));
        }
    }
    for &s in t.states() {
        out.extend_from_slice(&s.to_le_bytes());
    }
}

fn distance_bytes(kind: DistanceKind) -> usize {
    match kind {
        DistanceKind::U16 => u16::BYTES,
        DistanceKind::U32 => u32::BYTES,
        DistanceKind::F64 => f64::BYTES,
    }
}

/// Writes a table file atomically: to a temporary file in the same
/// directory, flushed to disk, then renamed over `path`. A crash at any point
/// leaves either the previous file or the complete new one, never a partial
/// file.
///
/// # Errors
/// [`Error::Io`] naming the path; as [`encode`].
pub fn save(path: &Path, file: &TableFile) -> Result<()> {
    atomic_file::write(path, &encode(file)?)
}

/// [`save`] for a checkpoint: [`encode_with_state`], written atomically.
///
/// # Errors
/// As [`save`].
pub fn save_with_state(path: &Path, file: &TableFile, state: &[u8]) -> Result<()> {
    atomic_file::write(path, &encode_with_state(file, state)?)
}

/// Reads and checks a table file; see [`decode`]. Tables that would need more
/// than [`DEFAULT_LOAD_LIMIT`] bytes of memory are refused.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; otherwise as [`decode`].
pub fn load(path: &Path) -> Result<TableFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode(&bytes, path, DEFAULT_LOAD_LIMIT)
}

/// [`load`], also returning a checkpoint's learner-state section (`None`
/// for a plain version-1 table). `limit` caps the table's memory.
///
/// # Errors
/// As [`load`].
pub fn load_with_state(path: &Path, limit: u128) -> Result<(TableFile, Option<Vec<u8>>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (file, state) = decode_with_state(&bytes, path, limit)?;
    Ok((file, state.map(<[u8]>::to_vec)))
}

/// [`load_with_state`] and [`load_with_world`] in one: the table, a
/// checkpoint's learner-state section, and the world, checked against each
/// other before the table is allocated.
///
/// # Errors
/// As [`load_with_world`].
#[allow(clippy::type_complexity)]
pub fn load_all(
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<Vec<u8>>, Box<dyn Model + Send + Sync>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (file, state, world) = decode_with_world(&bytes, path, limit)?;
    Ok((file, state.map(<[u8]>::to_vec), world))
}

/// [`load`], then rebuilds the table's world from the source stored in it
/// and checks that the table belongs to it: the same action labels, and each
/// row's state id carrying the row's label.
///
/// # Errors
/// As [`load`]; [`Error::CorruptTable`] when the stored world does not load
/// or does not match the table; [`Error::ExternalWorld`] when the table was
/// learned on an external environment, which cannot be rebuilt
/// ([`WorldSource::external`]).
pub fn load_with_world(path: &Path) -> Result<(TableFile, Box<dyn Model + Send + Sync>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (file, _, world) = decode_with_world(&bytes, path, DEFAULT_LOAD_LIMIT)?;
    Ok((file, world))
}

/// [`decode_with_state`], but rebuilds the stored world and checks the row
/// ids against it *before* the table is allocated: the table's row index
/// takes memory in proportion to the largest state id, so an id must be
/// known to be one of the world's before anything is sized by it.
///
/// # Errors
/// As [`decode`] and [`check_world`].
#[allow(clippy::type_complexity)]
pub fn decode_with_world<'a>(
    bytes: &'a [u8],
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<&'a [u8]>, Box<dyn Model + Send + Sync>)> {
    let layout = parse_layout(bytes, path, true)?;
    let n = layout.meta.states.len();
    let ids: Vec<StateId> = bytes[layout.payload.end - 4 * n..layout.payload.end]
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let world = check_world_of(&layout.meta, &ids, path)?;
    let (file, state) = decode_with_state(bytes, path, limit)?;
    Ok((file, state, world))
}

/// Rebuilds the world stored in a table file and checks that the table
/// belongs to it (see [`load_with_world`]).
///
/// # Errors
/// [`Error::CorruptTable`] when the stored world does not load or does not
/// match the table.
pub fn check_world(file: &TableFile, path: &Path) -> Result<Box<dyn Model + Send + Sync>> {
    check_world_of(&file.meta, file.table.states(), path)
}

/// [`check_world`] from the metadata and the state id of each row.
pub(crate) fn check_world_of(
    meta: &TableMeta,
    ids: &[StateId],
    path: &Path,
) -> Result<Box<dyn Model + Send + Sync>> {
    let corrupt = |message: String| Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    };
    let world = world::from_source(&meta.world).map_err(|e| match e {
        // Not corruption: the file is fine, its world is just not ours to build.
        e @ Error::ExternalWorld { .. } => e,
        e => corrupt(format!(
            "the world stored in it ('{}') does not load: {e}",
            meta.world.spec
        )),
    })?;
    let actions: Vec<String> = (0..world.action_count())
        .map(|a| world.action_label(a).into_owned())
        .collect();
    if actions != meta.actions {
        return Err(corrupt(format!(
            "its actions [{}] are not those of world '{}' [{}]",
            meta.actions.join(", "),
            meta.world.spec,
            actions.join(", ")
        )));
    }
    let n = world.state_count();
    for (row, (&id, label)) in ids.iter().zip(&meta.states).enumerate() {
        if id as usize >= n {
            return Err(corrupt(format!(
                "row {row} is state id {id}, but world '{}' has only {n} states",
                meta.world.spec
            )));
        }
        let actual = world.state_label(id);
        if actual != label.as_str() {
            return Err(corrupt(format!(
                "row {row} is labelled '{label}', but state {id} of world '{}' is '{actual}'",
                meta.world.spec
            )));
        }
    }
    Ok(world)
}

/// Parses and checks the bytes of a table file. `path` is used in error
/// messages only; `limit` caps the memory the loaded table may take.
///
/// Checks, in order: the length, the magic, the format version, the CRC,
/// the header length, the JSON header, that the payload has exactly the
/// length the header implies, then every value (distances positive, actions
/// in range, state ids distinct). A checkpoint (version 2) loads as its
/// table; its learner-state section is checked by the CRC and then ignored.
///
/// # Errors
/// [`Error::CorruptTable`] saying which check failed; [`Error::TooLarge`]
/// when the table would need more than `limit` bytes. Never panics.
pub fn decode(bytes: &[u8], path: &Path, limit: u128) -> Result<TableFile> {
    decode_with_state(bytes, path, limit).map(|(file, _)| file)
}

/// [`decode`], also returning a checkpoint's learner-state section (`None`
/// for a version-1 file).
///
/// # Errors
/// As [`decode`].
pub fn decode_with_state<'a>(
    bytes: &'a [u8],
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<&'a [u8]>)> {
    let corrupt = |message: String| Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    };
    let layout = parse_layout(bytes, path, true)?;
    let meta = layout.meta;
    let payload = &bytes[layout.payload.clone()];
    let n = meta.states.len();
    let action_count = meta.actions.len();
    let table = match meta.distance {
        DistanceKind::U16 => AnyTable::U16(read_table(payload, n, action_count, limit, &corrupt)?),
        DistanceKind::U32 => AnyTable::U32(read_table(payload, n, action_count, limit, &corrupt)?),
        DistanceKind::F64 => AnyTable::F64(read_table(payload, n, action_count, limit, &corrupt)?),
    };
    let state = layout.state.map(|r| &bytes[r]);
    Ok((TableFile { meta, table }, state))
}

/// Where the parts of a table file lie, once its framing has been checked.
pub(crate) struct Layout {
    /// The parsed header.
    pub meta: TableMeta,
    /// Byte range of the table payload: distances, best actions, row ids.
    pub payload: std::ops::Range<usize>,
    /// Byte range of a checkpoint's learner-state section.
    pub state: Option<std::ops::Range<usize>>,
}

/// Checks a file's framing and parses its header: length, magic, version,
/// CRC (unless `verify_crc` is false), header length, JSON header, and the
/// exact payload length the header implies. Nothing is allocated from a
/// size field before it has been checked against the file's real length.
pub(crate) fn parse_layout(bytes: &[u8], path: &Path, verify_crc: bool) -> Result<Layout> {
    let corrupt = |message: String| Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    };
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
    if version != FORMAT_VERSION && version != CHECKPOINT_VERSION {
        return Err(corrupt(if version > CHECKPOINT_VERSION {
            format!(
                "format version {version}, written by a newer asad; this asad reads versions {FORMAT_VERSION} (tables) and {CHECKPOINT_VERSION} (checkpoints)"
            )
        } else {
            format!(
                "format version {version}; this asad reads versions {FORMAT_VERSION} (tables) and {CHECKPOINT_VERSION} (checkpoints)"
            )
        }));
    }
    let body_end = len - CRC_LEN;
    let stored_crc = read_u32(bytes, body_end);
    if verify_crc && crc32fast::hash(&bytes[..body_end]) != stored_crc {
        return Err(corrupt(
            "checksum mismatch: the file is corrupted or truncated".to_string(),
        ));
    }
    let header_len = read_u32(bytes, 12) as usize;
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
    let n = meta.states.len();
    let width = distance_bytes(meta.distance);
    let expected = n
        .checked_mul(n)
        .and_then(|nn| nn.checked_mul(width + 1))
        .and_then(|p| p.checked_add(n.checked_mul(4)?));
    let after_header = body_end - header_end;
    // A checkpoint's payload is followed by the state section and its length.
    let (payload_len, state) = match expected {
        Some(e) if version == CHECKPOINT_VERSION && e <= after_header.saturating_sub(SECTION_LEN_LEN) => {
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
        _ if version == CHECKPOINT_VERSION => (after_header.saturating_sub(SECTION_LEN_LEN), None),
        _ => (after_header, None),
    };
    if expected != Some(payload_len) || (version == CHECKPOINT_VERSION && state.is_none()) {
        return Err(corrupt(format!(
            "the payload is {} bytes, but {n} states with {} distances need {}{}",
            payload_len,
            meta.distance.name(),
            expected.map_or_else(
                || "more than this machine can address".to_string(),
                |e| e.to_string()
            ),
            if version == CHECKPOINT_VERSION {
                " and a checkpoint needs a learner-state section after them"
            } else {
                ""
            }
        )));
    }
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

fn read_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// Reads a payload whose length has been checked to be exactly
/// `n·n·(D::BYTES + 1) + 4·n`.
fn read_table<D: Distance>(
    payload: &[u8],
    n: usize,
    action_count: usize,
    limit: u128,
    corrupt: &dyn Fn(String) -> Error,
) -> Result<Table<D>> {
    let nn = n * n;
    let (dist, rest) = payload.split_at(nn * D::BYTES);
    let (best, ids) = rest.split_at(nn);
    let states: Vec<StateId> = ids
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    // The table indexes rows by state id, so its index takes 4 bytes per id
    // up to the largest one: bound that as well as the N×N storage.
    let max_id = states.iter().copied().max().unwrap_or(0);
    if max_id == StateId::MAX {
        return Err(corrupt(format!("state id {max_id} is reserved")));
    }
    let index_bytes = 4 * (max_id as u128 + 1);
    check_size::<D>(n, limit.saturating_sub(index_bytes)).map_err(|_| Error::TooLarge {
        states: n,
        bytes: crate::table::table_bytes::<D>(n) + index_bytes,
        limit,
    })?;
    let mut seen = std::collections::HashMap::with_capacity(n);
    for (row, &s) in states.iter().enumerate() {
        if let Some(first) = seen.insert(s, row) {
            return Err(corrupt(format!("rows {first} and {row} are both state id {s}")));
        }
    }
    let mut table = Table::<D>::with_states(action_count, &states, u128::MAX)?;
    for goal in 0..n {
        for source in 0..n {
            let i = goal * n + source;
            let d = D::read_le(&dist[i * D::BYTES..(i + 1) * D::BYTES]);
            let value = d.to_f64();
            if value.is_nan() || value <= 0.0 {
                return Err(corrupt(format!(
                    "distance {d:?} from row {source} to row {goal}: distances are positive"
                )));
            }
            let action = match best[i] {
                NO_ACTION => None,
                a if (a as usize) < action_count => Some(a as usize),
                a => {
                    return Err(corrupt(format!(
                        "best action {a} from row {source} to row {goal}: the world has {action_count} actions"
                    )));
                }
            };
            table.set(source, goal, d, action);
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::learn::{self, Learner};
    use rand::SeedableRng;

    fn paper() -> world::LoadedWorld {
        world::load("paper-graph").unwrap()
    }

    fn file_of(table: AnyTable, method: Method) -> TableFile {
        let w = paper();
        let meta = TableMeta::new(&*w.world, w.source, method, &table);
        TableFile { meta, table }
    }

    fn learned<D: Distance>(steps: u64) -> Table<D> {
        let w = paper().world;
        let mut l = Learner::<D>::new(Rule::Paper, w.action_count());
        let mut rng = crate::SeededRng::seed_from_u64(3);
        learn::run(
            &*w,
            &mut l,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            steps,
            |_| {},
        )
        .unwrap();
        l.into_table()
    }

    fn small_file() -> Vec<u8> {
        // Few steps: some entries stay unknown, so both kinds of entry are stored.
        let t = learned::<u16>(6);
        assert!(t.known_pairs().count() < t.len() * t.len());
        encode(&file_of(t.into(), Method::Learn)).unwrap()
    }

    #[test]
    fn round_trips_every_distance_type() {
        let w = paper().world;
        let tables: Vec<AnyTable> = vec![
            learned::<u16>(40).into(),
            learned::<u32>(40).into(),
            learned::<f64>(40).into(),
            all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap().into(),
            all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap().into(),
        ];
        for table in tables {
            let mut file = file_of(table, Method::Learn);
            file.meta.rule = Some(Rule::Paper);
            file.meta.seed = Some(3);
            let bytes = encode(&file).unwrap();
            let back = decode(&bytes, Path::new("t.tbl"), u128::MAX).unwrap();
            assert_eq!(back, file);
        }
    }

    #[test]
    fn save_then_load_with_world() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.tbl");
        let file = file_of(learned::<u16>(500).into(), Method::Learn);
        save(&path, &file).unwrap();
        // Saving again replaces the file and leaves no temporary behind.
        save(&path, &file).unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("t.tbl")]);
        let (back, w) = load_with_world(&path).unwrap();
        assert_eq!(back, file);
        assert_eq!(w.state_count(), 5);
    }

    #[test]
    fn save_into_missing_directory_names_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/t.tbl");
        let err = save(&path, &file_of(learned::<u16>(10).into(), Method::Learn)).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err}");
        assert!(err.to_string().contains("no/such/dir"), "{err}");
    }

    fn expect_corrupt(bytes: &[u8], what: &str) -> String {
        match decode(bytes, Path::new("t.tbl"), u128::MAX) {
            Err(Error::CorruptTable { message, .. }) => message,
            Err(e) => panic!("{what}: wrong error kind: {e}"),
            Ok(_) => panic!("{what}: accepted"),
        }
    }

    #[test]
    fn every_single_bit_flip_is_detected() {
        let bytes = small_file();
        for bit in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[bit / 8] ^= 1 << (bit % 8);
            expect_corrupt(&b, &format!("bit {bit}"));
        }
    }

    #[test]
    fn every_truncation_is_detected() {
        let bytes = small_file();
        for len in 0..bytes.len() {
            let m = expect_corrupt(&bytes[..len], &format!("length {len}"));
            if len >= PREFIX_LEN + CRC_LEN {
                assert_eq!(m, "checksum mismatch: the file is corrupted or truncated");
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        expect_corrupt(&longer, "one byte appended");
    }

    /// Recomputes the CRC so that a test reaches the checks behind it.
    fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
        let end = bytes.len() - CRC_LEN;
        let crc = crc32fast::hash(&bytes[..end]);
        bytes[end..].copy_from_slice(&crc.to_le_bytes());
        bytes
    }

    #[test]
    fn other_versions_and_files_are_refused() {
        let mut bytes = small_file();
        bytes[8..12].copy_from_slice(&3u32.to_le_bytes());
        assert_eq!(
            expect_corrupt(&reseal(bytes), "version 3"),
            "format version 3, written by a newer asad; this asad reads versions 1 (tables) and 2 (checkpoints)"
        );
        assert!(expect_corrupt(b"A 1 A\nA 2 E\nB 1 A\n", "graph text").starts_with("not an asad table file"));
        assert!(expect_corrupt(b"", "empty").starts_with("not an asad table file"));
        assert!(expect_corrupt(b"ASADTBL\n\x01", "short").contains("truncated"));
    }

    #[test]
    fn checks_behind_the_crc_hold() {
        let good = small_file();
        let header_len = read_u32(&good, 12) as usize;

        let mut b = good.clone();
        b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(expect_corrupt(&reseal(b), "header length").starts_with("header length"));

        let mut b = good.clone();
        b[PREFIX_LEN] = b'[';
        assert!(expect_corrupt(&reseal(b), "json").starts_with("the header is not valid"));

        // A header claiming a huge number of states is refused by length, before
        // anything is allocated.
        let file = decode(&good, Path::new("t"), u128::MAX).unwrap();
        let mut meta = file.meta.clone();
        meta.states = vec!["x".into(); 100_000];
        let header = serde_json::to_vec(&meta).unwrap();
        let mut b = good[..12].to_vec();
        b.extend_from_slice(&(header.len() as u32).to_le_bytes());
        b.extend_from_slice(&header);
        b.extend_from_slice(&good[PREFIX_LEN + header_len..]);
        assert!(expect_corrupt(&reseal(b), "states").starts_with("the payload is"));

        // A best action beyond the world's actions.
        let mut b = good.clone();
        let n = file.table.len();
        b[PREFIX_LEN + header_len + n * n * 2] = 7;
        assert!(expect_corrupt(&reseal(b), "action").starts_with("best action 7"));

        // A zero distance.
        let mut b = good.clone();
        b[PREFIX_LEN + header_len..PREFIX_LEN + header_len + 2].copy_from_slice(&[0, 0]);
        assert!(expect_corrupt(&reseal(b), "zero").contains("distances are positive"));

        // Two rows with the same state.
        let mut b = good.clone();
        let ids = b.len() - CRC_LEN - 4 * n;
        let first: [u8; 4] = b[ids..ids + 4].try_into().unwrap();
        b[ids + 4..ids + 8].copy_from_slice(&first);
        assert!(expect_corrupt(&reseal(b), "dup").contains("are both state id"));

        // A huge state id is refused by the memory limit, not allocated.
        let mut b = good.clone();
        b[ids..ids + 4].copy_from_slice(&(u32::MAX - 1).to_le_bytes());
        let err = decode(&reseal(b), Path::new("t"), DEFAULT_LOAD_LIMIT).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
    }

    #[test]
    fn a_table_of_another_world_is_refused() {
        let good = small_file();
        let mut file = decode(&good, Path::new("t"), u128::MAX).unwrap();
        file.meta.states.swap(0, 1);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.tbl");
        save(&path, &file).unwrap();
        let err = load_with_world(&path).err().unwrap();
        assert!(err.to_string().contains("row 0 is labelled"), "{err}");

        file.meta.states.swap(0, 1);
        file.meta.actions = vec!["x".into(), "y".into()];
        save(&path, &file).unwrap();
        let err = load_with_world(&path).err().unwrap();
        assert!(err.to_string().contains("actions [x, y]"), "{err}");
    }

    #[test]
    fn inconsistent_metadata_is_not_written() {
        let mut file = file_of(learned::<u16>(40).into(), Method::Learn);
        file.meta.distance = DistanceKind::F64;
        assert!(encode(&file).is_err());
    }
}
