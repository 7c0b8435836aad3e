//! Compressed first-move tables (`.cpd` files, from `asad compress` or
//! `asad learn --compress`) in Python.

use std::path::PathBuf;

use asad::compress::CompressedTable as Cpd;
use asad::world::Model;
use pyo3::prelude::*;

use crate::table::Path;
use crate::to_py;
use crate::world::resolve_state;

/// A compressed first-move table, read in place from its memory-mapped
/// file: the best action from any state toward any goal, by a binary search
/// over the run-length-encoded row of the state. It keeps no distances: a
/// path's cost is the distance along it.
#[pyclass(name = "CompressedTable", module = "asad", frozen)]
pub struct CompressedTable {
    cpd: Cpd,
    world: Box<dyn Model + Send + Sync>,
}

#[pymethods]
impl CompressedTable {
    /// Number of states (rows).
    fn __len__(&self) -> usize {
        self.cpd.len()
    }

    /// The best action from `source` toward `goal` (ids or labels), or
    /// `None` where no path was known.
    fn best_action(&self, source: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
        let (f, g) = (
            resolve_state(&*self.world, source)?,
            resolve_state(&*self.world, goal)?,
        );
        self.cpd.next_action(f, g).map_err(to_py)
    }

    /// Follows best actions in the world from `source` to `goal`: the walk
    /// the uncompressed table takes.
    fn path(&self, source: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>) -> PyResult<Path> {
        let (f, g) = (
            resolve_state(&*self.world, source)?,
            resolve_state(&*self.world, goal)?,
        );
        let p = self.cpd.walk(&*self.world, f, g).map_err(to_py)?;
        Ok(Path {
            labels: p
                .states
                .iter()
                .map(|&s| self.world.state_label(s).into_owned())
                .collect(),
            states: p.states,
            actions: p.actions,
            cost: p.cost,
        })
    }

    /// Runs stored, over all rows.
    #[getter]
    fn runs(&self) -> u64 {
        self.cpd.runs()
    }

    /// Size of the file in bytes.
    #[getter]
    fn file_bytes(&self) -> usize {
        self.cpd.file_bytes()
    }

    fn __repr__(&self) -> String {
        format!(
            "asad.CompressedTable({} states, {} runs, {} bytes)",
            self.cpd.len(),
            self.cpd.runs(),
            self.cpd.file_bytes()
        )
    }
}

/// Opens a `.cpd` file (from `asad compress` or `asad learn --compress`),
/// checks its checksum, and rebuilds its world, checked against it.
#[pyfunction]
pub fn load_compressed(path: PathBuf) -> PyResult<CompressedTable> {
    let cpd = Cpd::open(&path, true).map_err(to_py)?;
    let world = cpd.world().map_err(to_py)?;
    Ok(CompressedTable { cpd, world })
}
