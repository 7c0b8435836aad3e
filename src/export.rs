//! Export of a table as NumPy `.npy` arrays and JSON labels.
//!
//! [`export_npy`] writes three files into a directory:
//!
//! - `distances.npy`: `float64`, shape `(N, N)`, C order, `dist[source,
//!   goal]` (source-major, as NumPy users index it); `inf` where no path is
//!   known. Every `u16` and `u32` distance is an integer below 2⁵³, so
//!   `float64` holds it exactly; an [`Octile`](crate::distance::Octile)
//!   `a + b·√2` is `a + b·SQRT_2` in `float64`, within 10⁻¹⁰.
//! - `best_actions.npy`: `int16`, shape `(N, N)`, `best[source, goal]`: the
//!   index of the best first action, `-1` where none is known.
//! - `labels.json`: `states` (the label of each row/column index, in the
//!   table's row order), `actions` (the label of each action index), and the
//!   table's provenance.
//!
//! The `.npy` files are format version 1.0
//! (<https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html>):
//! the magic `\x93NUMPY`, version bytes `1 0`, a little-endian `u16` header
//! length, an ASCII Python-dict header padded with spaces to a multiple of
//! 64 bytes and ending in a newline, then the raw little-endian data.
//!
//! ```python
//! import json, numpy as np
//! dist, best = np.load("out/distances.npy"), np.load("out/best_actions.npy")
//! s = json.load(open("out/labels.json"))["states"]; print(dist[s.index("A"), s.index("B")])
//! ```

use std::io::Write;
use std::path::Path;

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::persist::TableFile;
use crate::table::Table;
use crate::with_table;

/// The header of a 2-D C-order `.npy` v1.0 file holding `descr` values.
///
/// # Examples
/// ```
/// let h = asad::export::npy_header("<f8", 5, 5);
/// assert!(h.starts_with(b"\x93NUMPY\x01\x00"));
/// assert_eq!(h.len() % 64, 0);
/// assert!(h.ends_with(b"\n"));
/// ```
pub fn npy_header(descr: &str, rows: usize, cols: usize) -> Vec<u8> {
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Magic (6) + version (2) + length (2) + dict + padding + '\n', to a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let total = unpadded.div_ceil(64) * 64;
    let header_len = (total - 10) as u16;
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    h.extend_from_slice(&header_len.to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.resize(total - 1, b' ');
    h.push(b'\n');
    h
}

/// What [`export_npy`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// Number of states (each array is `states × states`).
    pub states: usize,
    /// Bytes of `distances.npy`.
    pub distance_bytes: u64,
    /// Bytes of `best_actions.npy`.
    pub action_bytes: u64,
}

/// Writes `file`'s table into directory `dir` as `distances.npy`,
/// `best_actions.npy` and `labels.json` (see the [module docs](self)). Each
/// file is written atomically, streamed without a second copy of the table.
///
/// # Errors
/// [`Error::Io`] naming the file that could not be written;
/// [`Error::NotADirectory`] if `dir` is not a directory.
///
/// # Complexity
/// O(N²) time; O(1) memory beyond the table.
pub fn export_npy(file: &TableFile, dir: &Path) -> Result<Exported> {
    if !dir.is_dir() {
        return Err(Error::NotADirectory {
            path: dir.to_path_buf(),
        });
    }
    check_outputs(dir)?;
    let n = file.table.len();
    let distance_bytes =
        with_table!(&file.table, t => write_streamed(&dir.join("distances.npy"), |w| write_distances(t, w)))?;
    let action_bytes = with_table!(&file.table, t => write_streamed(&dir.join("best_actions.npy"), |w| write_actions(t, w)))?;
    let meta = &file.meta;
    let labels = serde_json::json!({
        "schema": "asad.export.v1",
        "world": meta.world.spec,
        "method": meta.method.name(),
        "rule": meta.rule.map(|r| r.name()),
        "explorer": meta.explorer.map(|e| e.name()),
        "seed": meta.seed,
        "steps": meta.steps,
        "distance_type": meta.distance.name(),
        "layout": "dist[source, goal] and best[source, goal], indices as in 'states'",
        "unknown_distance": "inf",
        "no_action": -1,
        "states": meta.states,
        "actions": meta.actions,
    });
    let mut json = serde_json::to_vec_pretty(&labels).map_err(|e| Error::Encode {
        what: "labels",
        message: format!("as JSON: {e}"),
    })?;
    json.push(b'\n');
    crate::atomic_file::write(&dir.join("labels.json"), &json)?;
    Ok(Exported {
        states: n,
        distance_bytes,
        action_bytes,
    })
}

/// The files [`export_npy`] writes into a directory.
pub const FILES: [&str; 3] = ["distances.npy", "best_actions.npy", "labels.json"];

/// Checks, before a table is loaded or written, that [`export_npy`] could
/// write into `dir`: each of its [`FILES`] could be replaced
/// ([`atomic_file::check_writable`](crate::atomic_file::check_writable)),
/// or, if `dir` does not exist yet, that its first missing ancestor could
/// be created.
///
/// # Errors
/// As [`atomic_file::check_writable`](crate::atomic_file::check_writable).
pub fn check_outputs(dir: &Path) -> Result<()> {
    if !dir.exists() {
        let mut missing = dir;
        while let Some(parent) = missing
            .parent()
            .filter(|p| !p.as_os_str().is_empty() && !p.exists())
        {
            missing = parent;
        }
        return crate::atomic_file::check_writable(missing);
    }
    FILES
        .iter()
        .try_for_each(|f| crate::atomic_file::check_writable(&dir.join(f)))
}

fn write_distances<D: Distance>(t: &Table<D>, w: &mut dyn Write) -> std::io::Result<()> {
    let n = t.len();
    w.write_all(&npy_header("<f8", n, n))?;
    for source in 0..n {
        for goal in 0..n {
            w.write_all(&t.get(source, goal).to_f64().to_le_bytes())?;
        }
    }
    Ok(())
}

fn write_actions<D: Distance>(t: &Table<D>, w: &mut dyn Write) -> std::io::Result<()> {
    let n = t.len();
    w.write_all(&npy_header("<i2", n, n))?;
    for source in 0..n {
        for goal in 0..n {
            let a = t.best(source, goal).map_or(-1i16, |a| a as i16);
            w.write_all(&a.to_le_bytes())?;
        }
    }
    Ok(())
}

/// Streams `fill`'s output into `path` atomically
/// ([`atomic_file::write_with`](crate::atomic_file::write_with)); returns the
/// bytes written.
fn write_streamed(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<u64> {
    crate::atomic_file::write_with(path, fill)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::persist::{Method, TableMeta};
    use crate::world;

    /// Reads back what `write_*` wrote, as a minimal .npy reader would.
    fn read_npy(bytes: &[u8]) -> (String, Vec<u8>) {
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let header = String::from_utf8(bytes[10..10 + len].to_vec()).unwrap();
        assert_eq!((10 + len) % 64, 0);
        (header, bytes[10 + len..].to_vec())
    }

    #[test]
    fn paper_graph_exports_table_3_source_major() {
        let w = world::load("paper-graph").unwrap();
        let t = all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
        let any = t.clone().into();
        let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &any);
        let dir = tempfile::tempdir().unwrap();
        let out = export_npy(&TableFile { meta, table: any }, dir.path()).unwrap();
        assert_eq!(out.states, 5);
        let (h, data) = read_npy(&std::fs::read(dir.path().join("distances.npy")).unwrap());
        assert!(
            h.contains("'descr': '<f8'") && h.contains("'shape': (5, 5)"),
            "{h}"
        );
        assert_eq!(data.len(), 25 * 8);
        let (h, acts) = read_npy(&std::fs::read(dir.path().join("best_actions.npy")).unwrap());
        assert!(h.contains("'descr': '<i2'"), "{h}");
        let labels: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("labels.json")).unwrap()).unwrap();
        let states: Vec<String> = serde_json::from_value(labels["states"].clone()).unwrap();
        let idx = |l: &str| states.iter().position(|s| s == l).unwrap();
        let at = |s: usize, g: usize| f64::from_le_bytes(data[(s * 5 + g) * 8..][..8].try_into().unwrap());
        // Table 3: A to B is 4, B to A is 1, A's shortest cycle is 1.
        assert_eq!(at(idx("A"), idx("B")), 4.0);
        assert_eq!(at(idx("B"), idx("A")), 1.0);
        assert_eq!(at(idx("A"), idx("A")), 1.0);
        let act = |s: usize, g: usize| i16::from_le_bytes([acts[(s * 5 + g) * 2], acts[(s * 5 + g) * 2 + 1]]);
        assert_eq!(
            act(idx("A"), idx("B")),
            t.best(idx("A"), idx("B")).unwrap() as i16
        );
    }

    #[test]
    fn unknown_entries_are_inf_and_minus_one() {
        let mut t = Table::<u32>::new(2);
        t.insert(0);
        t.insert(1);
        t.set(0, 1, 7, Some(1));
        let mut d = Vec::new();
        write_distances(&t, &mut d).unwrap();
        let (_, d) = read_npy(&d);
        let v: Vec<f64> = d
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(v, vec![f64::INFINITY, 7.0, f64::INFINITY, f64::INFINITY]);
        let mut a = Vec::new();
        write_actions(&t, &mut a).unwrap();
        let (_, a) = read_npy(&a);
        let v: Vec<i16> = a.chunks(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect();
        assert_eq!(v, vec![-1, 1, -1, -1]);
    }
}
