//! `asad.Table`: a learned (or loaded) table, with numpy views of it.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use asad::baseline::all_pairs_bfs;
use asad::distance::Octile;
use asad::eval::evaluate;
use asad::learn::{ExplorerKind, Rule};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::{AnyTable, NO_ACTION};
use asad::world::{StateId, WorldSource};
use asad::{Distance, with_table};
use numpy::ndarray::{Array1, Array2, ArrayView1, ArrayView2, ShapeBuilder};
use numpy::{Element, IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyKeyError, PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::to_py;
use crate::world::{SharedWorld, World};

/// How a learned table's states and actions are labelled.
pub(crate) enum Naming<'a> {
    /// By the world it was learned on.
    World(&'a World),
    /// An external environment: state `s` is `str(s + state_offset)`.
    External {
        name: String,
        state_offset: i64,
        action_labels: Option<Vec<String>>,
    },
}

/// Dense arrays larger than this many entries are refused (`MemoryError`)
/// rather than attempted: 2^31, 16 GiB of `float64`.
const MAX_DENSE_ENTRIES: u128 = 1 << 31;

/// Shortest known times and best actions between every pair of visited
/// states, with where they came from.
///
/// States are world state ids (`int`) or labels (`str`) everywhere. A
/// distance is `inf` when no path is known (or a state was never visited);
/// a best action is `None` then. The diagonal is the shortest known cycle.
#[pyclass(name = "Table", module = "asad", frozen)]
pub struct Table {
    file: TableFile,
    by_label: HashMap<String, StateId>,
    /// The world, when it is known or could be rebuilt; `None` for tables
    /// of external environments.
    world: Option<(SharedWorld, WorldSource)>,
}

impl Table {
    pub(crate) fn learned(
        table: AnyTable,
        naming: Naming<'_>,
        rule: Rule,
        explorer: ExplorerKind,
        seed: u64,
        steps: u64,
    ) -> PyResult<Self> {
        let (mut meta, world) = match naming {
            Naming::World(w) => (
                TableMeta::new(&*w.inner, w.source.clone(), Method::Learn, &table),
                Some((w.inner.clone(), w.source.clone())),
            ),
            Naming::External {
                name,
                state_offset,
                action_labels,
            } => {
                let action_count = with_table!(&table, t => t.action_count());
                let actions = match action_labels {
                    Some(labels) if labels.len() == action_count => {
                        // Two actions of one label: a best action named by
                        // it would be either.
                        for (a, l) in labels.iter().enumerate() {
                            if let Some(b) = labels[..a].iter().position(|m| m == l) {
                                return Err(PyValueError::new_err(format!(
                                    "action_labels: actions {b} and {a} are both labelled '{l}'"
                                )));
                            }
                        }
                        labels
                    }
                    Some(labels) => {
                        return Err(PyValueError::new_err(format!(
                            "{} action labels for {action_count} actions",
                            labels.len()
                        )));
                    }
                    None => (0..action_count).map(|a| a.to_string()).collect(),
                };
                let meta = TableMeta {
                    format_version: persist::FORMAT_VERSION,
                    world: WorldSource::external(&name),
                    method: Method::Learn,
                    rule: None,
                    explorer: None,
                    seed: None,
                    steps: None,
                    start: None,
                    asad_version: asad_version(),
                    states: table
                        .states()
                        .iter()
                        // In i128: an offset near i64::MAX wrapped to negative labels.
                        .map(|&s| (i128::from(s) + i128::from(state_offset)).to_string())
                        .collect(),
                    actions,
                    distance: table.kind(),
                };
                (meta, None)
            }
        };
        meta.rule = Some(rule);
        meta.explorer = Some(explorer);
        meta.seed = Some(seed);
        meta.steps = Some(steps);
        meta.start = meta.states.first().cloned();
        Ok(Self::new(TableFile { meta, table }, world))
    }

    fn new(file: TableFile, world: Option<(SharedWorld, WorldSource)>) -> Self {
        let by_label = file
            .meta
            .states
            .iter()
            .zip(file.table.states())
            .map(|(l, &s)| (l.clone(), s))
            .collect();
        Table {
            file,
            by_label,
            world,
        }
    }

    /// A state given as an id or a label. Ids are checked against the world
    /// when there is one; labels must be the world's or the table's.
    fn state_arg(&self, state: &Bound<'_, PyAny>) -> PyResult<StateId> {
        if let Some((w, _)) = &self.world {
            return crate::world::resolve_state(&**w, state);
        }
        if let Ok(label) = state.extract::<String>() {
            return self
                .by_label
                .get(&label)
                .copied()
                .ok_or_else(|| PyKeyError::new_err(format!("no state labelled '{label}' was visited")));
        }
        let out_of_range = || PyIndexError::new_err(format!("state {state} out of range"));
        let id = crate::world::state_id(state).map_err(|e| e.unwrap_or_else(out_of_range))?;
        if id < 0 || id >= StateId::MAX as i64 {
            return Err(out_of_range());
        }
        Ok(id as StateId)
    }

    fn world_or_err(&self) -> PyResult<&SharedWorld> {
        match &self.world {
            Some((w, _)) => Ok(w),
            None => Err(to_py(asad::Error::ExternalWorld {
                name: self
                    .file
                    .meta
                    .world
                    .external_name()
                    .unwrap_or(&self.file.meta.world.spec)
                    .to_string(),
            })),
        }
    }

    /// Side of the dense arrays: the world's state count, else one past the
    /// largest state id visited (or `size`, which must cover every id).
    fn dense_size(&self, size: Option<usize>) -> PyResult<usize> {
        let needed = self
            .file
            .table
            .states()
            .iter()
            .map(|&s| s as usize + 1)
            .max()
            .unwrap_or(0);
        let s = match (size, &self.world) {
            (Some(s), _) if s < needed => {
                return Err(PyValueError::new_err(format!(
                    "size {s} is too small: the table holds state {}",
                    needed - 1
                )));
            }
            (Some(s), _) => s,
            (None, Some((w, _))) => w.state_count(),
            (None, None) => needed,
        };
        if (s as u128) * (s as u128) > MAX_DENSE_ENTRIES {
            return Err(PyMemoryError::new_err(format!(
                "a dense {s}x{s} array is more than {MAX_DENSE_ENTRIES} entries; use raw_distances (rows in discovery order, no copy) or distances_to(goal)"
            )));
        }
        Ok(s)
    }
}

fn asad_version() -> String {
    // The crate's own version, as the CLI writes it.
    format!("{} (python)", env!("CARGO_PKG_VERSION"))
}

/// A read-only numpy view of `data` laid out by `view`, kept alive by `owner`.
///
/// # Safety
/// `view` must point into memory owned by `owner` that is never mutated
/// or reallocated while `owner` lives (true of a frozen `Table`).
unsafe fn borrowed<'py, T: Element, D: numpy::ndarray::Dimension>(
    view: numpy::ndarray::ArrayView<'_, T, D>,
    owner: &Bound<'py, Table>,
) -> Bound<'py, PyAny> {
    // SAFETY: as promised by the caller.
    let arr = unsafe { numpy::PyArray::<T, D>::borrow_from_array(&view, owner.clone().into_any()) };
    arr.readwrite().make_nonwriteable();
    arr.into_any()
}

fn raw_distances<'py, D: Distance + Element>(
    t: &asad::Table<D>,
    owner: &Bound<'py, Table>,
) -> Bound<'py, PyAny> {
    let (dist, _, stride) = t.storage();
    let n = t.len();
    // Entry (from, to) lives at to * stride + from: a transposed view.
    // SAFETY: every index (f, t) < (n, n) maps inside `dist`, which has
    // stride² ≥ n² entries; the table is frozen inside `owner`.
    unsafe {
        let view = ArrayView2::from_shape_ptr((n, n).strides((1, stride)), dist.as_ptr());
        borrowed(view, owner)
    }
}

/// An octile table's storage as `uint16` of shape `(n, n, 2)`: `[..., 0]`
/// the straight and `[..., 1]` the diagonal moves of `a + b·√2`.
fn raw_octile<'py>(t: &asad::Table<Octile>, owner: &Bound<'py, Table>) -> Bound<'py, PyAny> {
    let (dist, _, stride) = t.storage();
    let n = t.len();
    // SAFETY: `Octile` is `repr(C)` of two `u16`s, so `dist` is `2 · len`
    // `u16`s; entry (from, to) starts at u16 `2 · (to * stride + from)`,
    // inside `dist` for (f, t) < (n, n); the table is frozen inside `owner`.
    unsafe {
        let view = numpy::ndarray::ArrayView3::from_shape_ptr(
            (n, n, 2).strides((2, 2 * stride, 1)),
            dist.as_ptr().cast::<u16>(),
        );
        borrowed(view, owner)
    }
}

fn raw_best<'py, D: Distance>(t: &asad::Table<D>, owner: &Bound<'py, Table>) -> Bound<'py, PyAny> {
    let (_, best, stride) = t.storage();
    let n = t.len();
    // SAFETY: as in `raw_distances`.
    unsafe {
        let view = ArrayView2::from_shape_ptr((n, n).strides((1, stride)), best.as_ptr());
        borrowed(view, owner)
    }
}

fn dense_distances<D: Distance>(t: &asad::Table<D>, size: usize) -> Vec<f64> {
    let mut out = vec![f64::INFINITY; size * size];
    for (g, &goal) in t.states().iter().enumerate() {
        let (dist, _) = t.goal_row(g);
        for (d, &from) in dist.iter().zip(t.states()) {
            out[from as usize * size + goal as usize] = d.to_f64();
        }
    }
    out
}

fn dense_best<D: Distance>(t: &asad::Table<D>, size: usize) -> Vec<i16> {
    let mut out = vec![-1i16; size * size];
    for (g, &goal) in t.states().iter().enumerate() {
        let (_, best) = t.goal_row(g);
        for (&b, &from) in best.iter().zip(t.states()) {
            if b != NO_ACTION {
                out[from as usize * size + goal as usize] = b as i16;
            }
        }
    }
    out
}

fn column<D: Distance>(t: &asad::Table<D>, goal: StateId, size: usize) -> (Vec<f64>, Vec<i16>) {
    let mut dist = vec![f64::INFINITY; size];
    let mut best = vec![-1i16; size];
    if let Some(g) = t.row_of(goal) {
        let (d, b) = t.goal_row(g);
        for ((&d, &b), &from) in d.iter().zip(b).zip(t.states()) {
            dist[from as usize] = d.to_f64();
            if b != NO_ACTION {
                best[from as usize] = b as i16;
            }
        }
    }
    (dist, best)
}

fn square<T: Element>(py: Python<'_>, v: Vec<T>, size: usize) -> PyResult<Bound<'_, PyArray2<T>>> {
    Array2::from_shape_vec((size, size), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

#[pymethods]
impl Table {
    /// Number of states in the table (visited states, for learned tables).
    fn __len__(&self) -> usize {
        self.file.table.len()
    }

    /// Whether a state (id or label) is in the table.
    fn __contains__(&self, state: &Bound<'_, PyAny>) -> bool {
        self.state_arg(state)
            .ok()
            .is_some_and(|s| self.file.table.row_of(s).is_some())
    }

    /// Shortest known time from `source` to `goal`; `inf` if none is known.
    fn distance(&self, source: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (f, g) = (self.state_arg(source)?, self.state_arg(goal)?);
        let t = &self.file.table;
        Ok(match (t.row_of(f), t.row_of(g)) {
            (Some(f), Some(g)) => t.get_f64(f, g),
            _ => f64::INFINITY,
        })
    }

    /// The best known first action from `source` toward `goal` (reactive
    /// control: one look-up); `None` if no path is known.
    fn best_action(&self, source: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
        let (f, g) = (self.state_arg(source)?, self.state_arg(goal)?);
        let t = &self.file.table;
        Ok(match (t.row_of(f), t.row_of(g)) {
            (Some(f), Some(g)) => t.best(f, g),
            _ => None,
        })
    }

    /// Every distance as a `float64` array indexed `[source, goal]` by state
    /// id, `inf` where unknown: a copy, of side `size` (default: the
    /// world's state count, or one past the largest id visited).
    #[pyo3(signature = (size = None))]
    fn distances<'py>(&self, py: Python<'py>, size: Option<usize>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self.dense_size(size)?;
        let v = with_table!(&self.file.table, t => dense_distances(t, s));
        square(py, v, s)
    }

    /// Every best action as an `int16` array indexed `[source, goal]` by
    /// state id, `-1` where none is known (a copy; `size` as for `distances`).
    #[pyo3(signature = (size = None))]
    fn best_actions<'py>(&self, py: Python<'py>, size: Option<usize>) -> PyResult<Bound<'py, PyArray2<i16>>> {
        let s = self.dense_size(size)?;
        let v = with_table!(&self.file.table, t => dense_best(t, s));
        square(py, v, s)
    }

    /// Distances from every state to `goal` (`float64`, by state id, `inf`
    /// where unknown).
    #[pyo3(signature = (goal, size = None))]
    fn distances_to<'py>(
        &self,
        py: Python<'py>,
        goal: &Bound<'_, PyAny>,
        size: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self.state_arg(goal)?;
        let s = self.dense_size(size)?;
        let (d, _) = with_table!(&self.file.table, t => column(t, g, s));
        Ok(Array1::from(d).into_pyarray(py))
    }

    /// Best actions from every state toward `goal` (`int16`, by state id,
    /// `-1` where none): a whole policy for one goal.
    #[pyo3(signature = (goal, size = None))]
    fn best_actions_to<'py>(
        &self,
        py: Python<'py>,
        goal: &Bound<'_, PyAny>,
        size: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<i16>>> {
        let g = self.state_arg(goal)?;
        let s = self.dense_size(size)?;
        let (_, b) = with_table!(&self.file.table, t => column(t, g, s));
        Ok(Array1::from(b).into_pyarray(py))
    }

    /// The table's own storage, without a copy: a read-only `(n, n)` array
    /// indexed `[source_row, goal_row]` by row (discovery order; `states`
    /// gives each row's state id), in the table's distance type. Unknown
    /// distances are `raw_infinity`. An `"octile"` table's is `uint16` of
    /// shape `(n, n, 2)`: `a` and `b` of `a + b·√2`.
    #[getter]
    fn raw_distances<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyAny> {
        match &slf.get().file.table {
            AnyTable::U16(t) => raw_distances(t, slf),
            AnyTable::U32(t) => raw_distances(t, slf),
            AnyTable::F64(t) => raw_distances(t, slf),
            AnyTable::Octile(t) => raw_octile(t, slf),
        }
    }

    /// Best actions as `raw_distances` lays them out (`uint8`, 255 for none),
    /// without a copy.
    #[getter]
    fn raw_best_actions<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyAny> {
        with_table!(&slf.get().file.table, t => raw_best(t, slf))
    }

    /// The value `raw_distances` holds for "unknown" (for an octile table,
    /// both of its parts).
    #[getter]
    fn raw_infinity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.file.table {
            AnyTable::Octile(_) => Ok(u16::MAX.into_pyobject(py)?.into_any()),
            AnyTable::U16(_) => Ok(u16::INFINITY.into_pyobject(py)?.into_any()),
            AnyTable::U32(_) => Ok(u32::INFINITY.into_pyobject(py)?.into_any()),
            AnyTable::F64(_) => Ok(f64::INFINITY.into_pyobject(py)?.into_any()),
        }
    }

    /// The state id of each row (`uint32`), without a copy.
    #[getter]
    fn states<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyAny> {
        let states = slf.get().file.table.states();
        // SAFETY: the ids live in the frozen table inside `slf`.
        unsafe { borrowed(ArrayView1::from(states), slf) }
    }

    /// The row of a state, if it is in the table.
    fn row(&self, state: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
        Ok(self.file.table.row_of(self.state_arg(state)?))
    }

    /// The label of each row's state, in row order.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.file.meta.states.clone()
    }

    /// The label of each action.
    #[getter]
    fn actions(&self) -> Vec<String> {
        self.file.meta.actions.clone()
    }

    #[getter]
    fn action_count(&self) -> usize {
        self.file.meta.actions.len()
    }

    /// Follows best actions in the world from `source` to `goal` (the
    /// paper's Listing 3), checking that the learned distance falls at every
    /// step. For tables of an external environment, step it yourself with
    /// `best_action` (or `asad.gym.policy`).
    fn path(&self, source: &Bound<'_, PyAny>, goal: &Bound<'_, PyAny>) -> PyResult<Path> {
        let w = self.world_or_err()?;
        let (f, g) = (self.state_arg(source)?, self.state_arg(goal)?);
        let p = with_table!(&self.file.table, t => asad::exploit::walk(&**w, t, f, g)).map_err(to_py)?;
        Ok(Path {
            labels: p.states.iter().map(|&s| w.state_label(s).into_owned()).collect(),
            states: p.states,
            actions: p.actions,
            cost: p.cost,
        })
    }

    /// A GIF animation (bytes) of the agent following the table from
    /// `source` to `goal`: one frame per step; an arm's workspace and
    /// configuration space side by side, each `size` pixels (64 to 4096).
    /// See `asad.render.animate`.
    #[pyo3(signature = (source, goal, *, size = 360))]
    fn animate<'py>(
        &self,
        py: Python<'py>,
        source: &Bound<'py, PyAny>,
        goal: &Bound<'py, PyAny>,
        size: u32,
    ) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let w = self.world_or_err()?;
        let (f, g) = (self.state_arg(source)?, self.state_arg(goal)?);
        let p = with_table!(&self.file.table, t => asad::exploit::walk(&**w, t, f, g)).map_err(to_py)?;
        let source = format!("learned table ({})", self.method());
        crate::render::animate(py, &**w, &self.file.meta.world.spec, f, g, p, source, size)
    }

    /// The PNG Jupyter shows for the table: its world's picture (cells, or
    /// an arm's configuration space); `None` for an external environment.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> Option<Bound<'py, pyo3::types::PyBytes>> {
        let (w, _) = self.world.as_ref()?;
        crate::render::png(py, &**w, &self.file.meta.world.spec, 480)
    }

    /// Compares the table with the exact solution (BFS/Dijkstra over the
    /// world's model) on every pair reachable from the walk's start; see
    /// `asad eval`. `walks`: also follow best actions for every pair.
    /// `memory_limit`: bytes the truth and the evaluation may take (by
    /// default what the machine has, as for `asad eval`).
    #[pyo3(signature = (*, walks = true, memory_limit = None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        walks: bool,
        memory_limit: Option<u128>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let w = self.world_or_err()?.clone();
        let limit = memory_limit.unwrap_or_else(asad::memory::default_limit);
        let table = &self.file.table;
        let ev = py
            .detach(|| {
                with_table!(table, t => all_pairs_bfs(&*w, limit).map(|truth| evaluate(&*w, t, &truth, walks)))
            })
            .map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("states", ev.states)?;
        d.set_item("states_visited", ev.states_visited)?;
        d.set_item("pairs", ev.pairs)?;
        d.set_item("exact", ev.exact)?;
        d.set_item("reached", ev.reached)?;
        d.set_item("below_truth", ev.below_truth)?;
        d.set_item("mean_excess", ev.mean_excess)?;
        d.set_item("fraction_exact", ev.fraction_exact())?;
        d.set_item("is_exact", ev.is_exact())?;
        if walks {
            d.set_item("walks_optimal", ev.walks_optimal)?;
            d.set_item("walks_reached", ev.walks_reached)?;
        }
        Ok(d)
    }

    /// Saves the table file (atomically), in the format the `asad`
    /// command line reads.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        persist::save(&path, &self.file).map_err(to_py)
    }

    /// The world the table belongs to; `ValueError` for an external
    /// environment, which asad cannot rebuild.
    #[getter]
    fn world(&self) -> PyResult<World> {
        self.world_or_err()?;
        let (inner, source) = self.world.clone().expect("checked");
        Ok(World { inner, source })
    }

    /// The world spec stored in the table (`external:NAME` for an external
    /// environment).
    #[getter]
    fn spec(&self) -> &str {
        &self.file.meta.world.spec
    }

    /// The external environment's name, or `None` for a world of asad's.
    #[getter]
    fn external(&self) -> Option<&str> {
        self.file.meta.world.external_name()
    }

    #[getter]
    fn method(&self) -> &'static str {
        self.file.meta.method.name()
    }

    #[getter]
    fn rule(&self) -> Option<&'static str> {
        self.file.meta.rule.map(|r| r.name())
    }

    #[getter]
    fn explorer(&self) -> Option<&'static str> {
        self.file.meta.explorer.map(|e| e.name())
    }

    #[getter]
    fn seed(&self) -> Option<u64> {
        self.file.meta.seed
    }

    /// Exploration steps the table was learned in.
    #[getter]
    fn steps(&self) -> Option<u64> {
        self.file.meta.steps
    }

    /// Label of the state the walk began in.
    #[getter]
    fn start(&self) -> Option<&str> {
        self.file.meta.start.as_deref()
    }

    /// `"u16"`, `"u32"`, `"f64"` or `"octile"` (exact `a + b·√2`).
    #[getter]
    fn distance_type(&self) -> &'static str {
        self.file.table.kind().name()
    }

    fn __repr__(&self) -> String {
        format!(
            "asad.Table('{}': {} states, {} actions, {} distances)",
            self.file.meta.world.spec,
            self.file.table.len(),
            self.file.meta.actions.len(),
            self.file.table.kind().name()
        )
    }
}

/// A walk that follows best actions.
#[pyclass(name = "Path", module = "asad", frozen, get_all)]
pub struct Path {
    /// States visited, from the source to the goal inclusive.
    pub(crate) states: Vec<StateId>,
    /// Their labels.
    pub(crate) labels: Vec<String>,
    /// Actions taken; one fewer than `states`.
    pub(crate) actions: Vec<usize>,
    /// Summed cost of the actions.
    pub(crate) cost: f64,
}

#[pymethods]
impl Path {
    /// Number of steps.
    fn __len__(&self) -> usize {
        self.actions.len()
    }

    fn __repr__(&self) -> String {
        format!("asad.Path({}; cost {})", self.labels.join(" -> "), self.cost)
    }
}

/// Reads a table file written by `Table.save` or by the `asad` command line.
/// A table of one of asad's worlds comes back with its world (checked
/// against the table); a table of an external environment without one.
/// `memory_limit`: bytes the table may take once loaded (by default what
/// the machine has, as for the command line).
#[pyfunction]
#[pyo3(signature = (path, *, memory_limit = None))]
pub fn load(path: PathBuf, memory_limit: Option<u128>) -> PyResult<Table> {
    let limit = memory_limit.unwrap_or_else(asad::memory::default_limit);
    match persist::load_all(&path, limit) {
        Ok((file, _, world)) => {
            let source = file.meta.world.clone();
            Ok(Table::new(file, Some((Arc::from(world), source))))
        }
        Err(asad::Error::ExternalWorld { .. }) => Ok(Table::new(
            persist::load_with_state(&path, limit).map_err(to_py)?.0,
            None,
        )),
        Err(e) => Err(to_py(e)),
    }
}
