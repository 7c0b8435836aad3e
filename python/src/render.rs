//! Pictures for Python: GIF animations of a table's walks
//! (`asad.render.animate`) and the PNG that Jupyter shows for a world or a
//! table (`_repr_png_`).

use asad::render::{self, Options, Route, View};
use asad::world::{Layout, Model, StateId};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::to_py;

/// The panels of an animation or a picture: an arm's workspace and
/// configuration space, or a world's cells.
fn views(w: &dyn Model) -> &'static [View] {
    match w.layout() {
        Layout::Arm(_) => &[View::Workspace, View::Cells],
        _ => &[View::Cells],
    }
}

/// Options naming the world, at `size` (checked by the drawing: 64 to 4096).
fn options(name: &str, size: u32) -> Options {
    let mut o = Options::new(name);
    o.size = size;
    o
}

/// The GIF of the agent walking `path` from `from` to `to` in `w`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn animate<'py>(
    py: Python<'py>,
    w: &(dyn Model + Send + Sync),
    name: &str,
    from: StateId,
    to: StateId,
    path: asad::exploit::Path,
    source: String,
    size: u32,
) -> PyResult<Bound<'py, PyBytes>> {
    let route = Route {
        from,
        to,
        path: Ok(path),
        source,
    };
    let anim = py
        .detach(|| render::animate::animate(w, views(w), &route, &options(name, size)))
        .map_err(to_py)?;
    Ok(PyBytes::new(py, &anim.bytes))
}

/// A PNG of world `w` (its cells; an arm's configuration space), or `None`
/// when it has no picture (a graph too big to draw, an unknown layout), as
/// Jupyter expects of `_repr_png_`.
pub(crate) fn png<'py>(
    py: Python<'py>,
    w: &(dyn Model + Send + Sync),
    name: &str,
    size: u32,
) -> Option<Bound<'py, PyBytes>> {
    let bytes = py
        .detach(|| {
            render::draw(w, View::Cells, None, &options(name, size)).and_then(|p| p.image.encode_png())
        })
        .ok()?;
    Some(PyBytes::new(py, &bytes))
}
