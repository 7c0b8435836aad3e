//! A run's files: never overwriting what another run (or the user) saved,
//! clearing the temporaries of killed writes, and a place for what cannot be
//! written where it was asked to go.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::config::Config;
use crate::atomic_file;
use crate::distance::DistanceKind;
use crate::error::{Error, Holding, Result};
use crate::persist::{MAGIC, TableMeta};
use crate::world::WorldSource;

/// What makes two checkpoints the same run: a run resumed from one writes
/// checkpoints of the same run.
pub(super) struct RunIdentity<'a> {
    pub(super) world: &'a WorldSource,
    pub(super) distance: DistanceKind,
}

/// Refuses (unless [`Config::overwrite`]) to start a run whose checkpoint
/// files, periodic or written on a stop, would replace a file that holds
/// anything but a checkpoint of this same run: another run's checkpoint, a
/// table, or a file that is not asad's. An empty file holds nothing.
///
/// # Errors
/// [`Error::WouldOverwrite`] saying what the file holds.
pub(super) fn guard_checkpoints(config: &Config, id: &RunIdentity<'_>) -> Result<()> {
    if config.overwrite {
        return Ok(());
    }
    let mut paths: Vec<PathBuf> = config.checkpoint.iter().cloned().collect();
    if config.checkpoint_on_stop && config.checkpoint.is_none() {
        paths.push(config.stop_checkpoint());
    }
    for path in paths {
        if let Some(holding) = holding(&path, config, id) {
            return Err(Error::WouldOverwrite { path, holding });
        }
    }
    Ok(())
}

/// What `path` holds that a checkpoint of this run must not replace
/// (`None`: nothing, or a checkpoint of this run).
fn holding(path: &Path, config: &Config, id: &RunIdentity<'_>) -> Option<Holding> {
    let meta = std::fs::metadata(path).ok()?;
    if !meta.is_file() || meta.len() == 0 {
        // Nothing there, or what atomic_file refuses anyway.
        return None;
    }
    let Some((meta, version)) = read_meta(path) else {
        return Some(Holding::Other);
    };
    if !crate::persist::has_state(version) {
        return Some(Holding::Table {
            world: meta.world.spec,
        });
    }
    let same = &meta.world == id.world
        && meta.distance == id.distance
        && meta.rule == Some(config.rule)
        && meta.explorer == Some(config.explorer)
        && meta.seed == Some(config.seed);
    (!same).then(|| Holding::Checkpoint {
        world: meta.world.spec,
        rule: meta.rule.map_or("?", |r| r.name()).to_string(),
        explorer: meta.explorer.map_or("?", |e| e.name()).to_string(),
        seed: meta.seed.unwrap_or(0),
        steps: meta.steps.unwrap_or(0),
    })
}

/// A table file's header and format version, read without the rest of the
/// file (`None`: not a table file, or damaged).
pub(super) fn read_meta(path: &Path) -> Option<(TableMeta, u32)> {
    let mut file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    let mut prefix = [0u8; 16];
    file.read_exact(&mut prefix).ok()?;
    if &prefix[..8] != MAGIC {
        return None;
    }
    let version = u32::from_le_bytes(prefix[8..12].try_into().ok()?);
    let header_len = u32::from_le_bytes(prefix[12..16].try_into().ok()?);
    if u64::from(header_len) > len.saturating_sub(16) {
        return None;
    }
    let mut header = vec![0u8; header_len as usize];
    file.read_exact(&mut header).ok()?;
    let meta = serde_json::from_slice(&header).ok()?;
    Some((meta, version))
}

/// Removes the temporaries that killed asad processes left beside the
/// run's checkpoint file and the file it resumed
/// ([`atomic_file::remove_stale_temporaries`]); a directory that cannot be
/// listed is left alone.
pub(super) fn clear_stale_temporaries(config: &Config, resumed: Option<&Path>) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = config
        .checkpoint
        .as_deref()
        .into_iter()
        .chain(resumed)
        .map(dir_of)
        .collect();
    dirs.dedup();
    dirs.iter()
        .filter_map(|d| atomic_file::remove_stale_temporaries(d).ok())
        .flatten()
        .collect()
}

fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Where to put what could not be written to `path`: a clearly named file,
/// `asad-rescued-<pid>-<name>`, in the working directory, else in the
/// system's temporary directory.
pub fn rescue_paths(path: &Path) -> [PathBuf; 2] {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let name = format!("asad-rescued-{}-{name}", std::process::id());
    [PathBuf::from(&name), std::env::temp_dir().join(name)]
}

/// Writes what `write` writes to the first of [`rescue_paths`] that takes
/// it; returns that path.
pub fn rescue(path: &Path, mut write: impl FnMut(&Path) -> Result<()>) -> Option<PathBuf> {
    rescue_paths(path).into_iter().find(|p| write(p).is_ok())
}
