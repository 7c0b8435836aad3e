//! `asad.World`: any world the crate can load, with its source.

use std::sync::Arc;

use asad::SeededRng;
use asad::world::{self, CostKind, Layout, Model, StateId, WorldSource};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::{PyIndexError, PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;

use crate::to_py;

/// The next state and cost of every (state, action), as numpy arrays.
type TransitionArrays<'py> = (Bound<'py, PyArray2<StateId>>, Bound<'py, PyArray2<f64>>);

/// The world types tables are shared between: immutable, so sharing needs no lock.
pub(crate) type SharedWorld = Arc<dyn Model + Send + Sync>;

/// A deterministic world: states `0..state_count`, actions
/// `0..action_count`, each with a label.
///
/// Build one with `asad.world(spec)`, `asad.graph(...)`, `asad.grid(...)`,
/// `asad.movingai(...)` or `asad.arm(...)`; each remembers where it came
/// from, so that a table learned on it can be saved and used by the `asad`
/// command-line tool.
#[pyclass(name = "World", module = "asad", frozen)]
pub struct World {
    pub(crate) inner: SharedWorld,
    pub(crate) source: WorldSource,
}

impl World {
    /// A state given as an id (`int`) or a label (`str`), checked.
    pub(crate) fn state_arg(&self, state: &Bound<'_, PyAny>) -> PyResult<StateId> {
        resolve_state(&*self.inner, state)
    }
}

/// A state given as an id or a label, checked against `w`.
pub(crate) fn resolve_state(w: &dyn Model, state: &Bound<'_, PyAny>) -> PyResult<StateId> {
    if let Ok(label) = state.extract::<String>() {
        return w
            .state_by_label(&label)
            .ok_or_else(|| PyKeyError::new_err(format!("the world has no state labelled '{label}'")));
    }
    let n = w.state_count();
    let out_of_range = || {
        PyIndexError::new_err(format!(
            "state {state} out of range: the world has states 0 to {}",
            n - 1
        ))
    };
    let id = state_id(state).map_err(|e| e.unwrap_or_else(out_of_range))?;
    if id < 0 || id as u128 >= n as u128 {
        return Err(out_of_range());
    }
    Ok(id as StateId)
}

/// A state given as an id: the int, or `Err(None)` for an int beyond
/// 64 bits (out of range wherever it is used), or the `TypeError` for
/// anything but an int.
pub(crate) fn state_id(state: &Bound<'_, PyAny>) -> Result<i64, Option<PyErr>> {
    match state.extract::<i64>() {
        Ok(id) => Ok(id),
        Err(_) if state.is_instance_of::<pyo3::types::PyInt>() => Err(None),
        Err(_) => Err(Some(PyTypeError::new_err(format!(
            "a state is an int (its id) or a str (its label), not {}",
            state.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        )))),
    }
}

/// An action id, checked against `count`.
pub(crate) fn action_arg(action: i64, count: usize) -> PyResult<usize> {
    if action < 0 || action as u128 >= count as u128 {
        return Err(PyIndexError::new_err(format!(
            "action {action} out of range: there are actions 0 to {}",
            count - 1
        )));
    }
    Ok(action as usize)
}

#[pymethods]
impl World {
    /// Loads a world as the command line does: a built-in (`paper-graph`,
    /// `paper-arm[:R]`, `grid:WxH[:DENSITY[:SEED]][:wrap]`) or a file
    /// (`PATH.map[:4|:8]`, `PATH.toml`, any other path: a graph file).
    #[staticmethod]
    fn load(spec: &str) -> PyResult<Self> {
        let loaded = world::load(spec).map_err(to_py)?;
        Ok(World {
            inner: Arc::from(loaded.world),
            source: loaded.source,
        })
    }

    /// Builds a world from the text of a world file, without touching the
    /// file system. `name` decides the format as a file name would
    /// (`x.map`, `x.map:4`, `x.toml`, anything else: a graph) and names the
    /// world in errors and table files.
    #[staticmethod]
    fn from_text(text: String, name: String) -> PyResult<Self> {
        let source = WorldSource {
            spec: name,
            text: Some(text),
            changes: None,
        };
        let inner = world::from_source(&source).map_err(to_py)?;
        Ok(World {
            inner: Arc::from(inner),
            source,
        })
    }

    /// Number of states.
    #[getter]
    fn state_count(&self) -> usize {
        self.inner.state_count()
    }

    /// Number of actions.
    #[getter]
    fn action_count(&self) -> usize {
        self.inner.action_count()
    }

    fn __len__(&self) -> usize {
        self.inner.state_count()
    }

    /// The label of every action, in action order.
    #[getter]
    fn actions(&self) -> Vec<String> {
        (0..self.inner.action_count())
            .map(|a| self.inner.action_label(a).into_owned())
            .collect()
    }

    /// The label of every state, in id order.
    #[getter]
    fn labels(&self) -> Vec<String> {
        (0..self.inner.state_count() as StateId)
            .map(|s| self.inner.state_label(s).into_owned())
            .collect()
    }

    /// The label of a state.
    fn label(&self, state: &Bound<'_, PyAny>) -> PyResult<String> {
        Ok(self.inner.state_label(self.state_arg(state)?).into_owned())
    }

    /// The id of a state given by label (or id).
    fn state(&self, state: &Bound<'_, PyAny>) -> PyResult<StateId> {
        self.state_arg(state)
    }

    /// The id of an action given by label (or id).
    fn action(&self, action: &Bound<'_, PyAny>) -> PyResult<usize> {
        let count = self.inner.action_count();
        if let Ok(label) = action.extract::<String>() {
            return (0..count)
                .find(|&a| self.inner.action_label(a) == label.as_str())
                .ok_or_else(|| PyKeyError::new_err(format!("the world has no action labelled '{label}'")));
        }
        action_arg(action.extract()?, count)
    }

    /// Carries out `action` in `state`: `(next_state, cost)`.
    fn step(&self, state: &Bound<'_, PyAny>, action: &Bound<'_, PyAny>) -> PyResult<(StateId, f64)> {
        let s = self.state_arg(state)?;
        let a = self.action(action)?;
        let step = self.inner.step(s, a);
        Ok((step.to, step.cost))
    }

    /// Where a walk starts: the world's start, or one drawn from `seed`.
    #[pyo3(signature = (seed = asad::train::DEFAULT_SEED))]
    fn start_state(&self, seed: u64) -> StateId {
        self.inner.start_state(&mut SeededRng::seed_from_u64(seed))
    }

    /// Every transition as two `(state_count, action_count)` arrays:
    /// the next state (`uint32`) and the cost (`float64`). This is the
    /// world's model; learners never read it.
    fn transitions<'py>(&self, py: Python<'py>) -> PyResult<TransitionArrays<'py>> {
        let (n, a) = (self.inner.state_count(), self.inner.action_count());
        let mut next = Vec::with_capacity(n * a);
        let mut cost = Vec::with_capacity(n * a);
        for s in 0..n as StateId {
            for act in 0..a {
                let step = self.inner.step(s, act);
                next.push(step.to);
                cost.push(step.cost);
            }
        }
        let next = Array2::from_shape_vec((n, a), next).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let cost = Array2::from_shape_vec((n, a), cost).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((next.into_pyarray(py), cost.into_pyarray(py)))
    }

    /// `"unit"`, `"integer"` or `"real"`: what the action costs look like.
    #[getter]
    fn costs(&self) -> &'static str {
        match self.inner.cost_kind() {
            CostKind::Unit => "unit",
            CostKind::Integer { .. } => "integer",
            _ => "real",
        }
    }

    /// `"graph"`, `"grid"` or `"arm"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.layout() {
            Layout::Graph(_) => "graph",
            Layout::Grid(_) => "grid",
            Layout::Arm(_) => "arm",
            _ => "other",
        }
    }

    /// The spec it was loaded from (a built-in name or a file name).
    #[getter]
    fn spec(&self) -> &str {
        &self.source.spec
    }

    /// The world file's text, for worlds read from a file or text; `None`
    /// for built-ins.
    #[getter]
    fn text(&self) -> Option<&str> {
        self.source.text.as_deref()
    }

    /// Grids: the state of cell `(x, y)` (column, row from the top left),
    /// `None` if blocked. Arms: the state of joint cells `(i, j)`.
    fn state_at(&self, x: usize, y: usize) -> PyResult<Option<StateId>> {
        match self.inner.layout() {
            Layout::Grid(g) => Ok(g.state_at(x, y)),
            Layout::Arm(a) => Ok(a.state_at(x, y)),
            _ => Err(PyTypeError::new_err("state_at is for grid and arm worlds")),
        }
    }

    /// Grids: the cell `(x, y)` of a state. Arms: its joint cells `(i, j)`.
    fn cell_of(&self, state: &Bound<'_, PyAny>) -> PyResult<(usize, usize)> {
        let s = self.state_arg(state)?;
        match self.inner.layout() {
            Layout::Grid(g) => Ok(g.cell_of(s)),
            Layout::Arm(a) => Ok(a.config_of(s)),
            _ => Err(PyTypeError::new_err("cell_of is for grid and arm worlds")),
        }
    }

    /// The PNG Jupyter shows for the world: its cells (a grid, a map, an
    /// arm's configuration space) or a small graph; `None` for a world
    /// without a picture.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> Option<Bound<'py, pyo3::types::PyBytes>> {
        crate::render::png(py, &*self.inner, &self.source.spec, 480)
    }

    fn __repr__(&self) -> String {
        format!(
            "asad.World('{}': {}, {} states, {} actions)",
            self.source.spec,
            self.kind(),
            self.inner.state_count(),
            self.inner.action_count()
        )
    }
}
