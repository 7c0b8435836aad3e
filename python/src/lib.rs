//! `asad._asad`: the Python extension module over the asad crate.
//!
//! Thin by design: worlds, learners and tables are the crate's own, and this
//! module only converts arguments, errors and arrays. The Python package
//! (`python/asad/`) adds the world builders and the Gymnasium adapter on top.

mod compressed;
mod learner;
mod render;
mod table;
mod world;

use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyError, PyMemoryError, PyOSError, PyPermissionError, PyValueError,
};
use pyo3::prelude::*;

/// A crate error as the Python exception a Python user would expect: file
/// trouble is `OSError` (`FileNotFoundError` for a missing file,
/// `PermissionError` for one that may not be read or written), an unknown
/// state `KeyError`, a table too large for memory `MemoryError`, anything
/// else `ValueError`; always with the crate's message.
pub(crate) fn to_py(e: asad::Error) -> PyErr {
    let message = e.to_string();
    match e {
        asad::Error::Io { error, .. } => match error.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
            _ => PyOSError::new_err(message),
        },
        asad::Error::UnknownState(_) => PyKeyError::new_err(message),
        asad::Error::TooLarge { .. } | asad::Error::OutOfMemory { .. } => PyMemoryError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// The rule named `name`, or a `ValueError` listing the rules.
pub(crate) fn rule_named(name: &str) -> PyResult<asad::learn::Rule> {
    asad::learn::Rule::from_name(name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown rule '{name}': expected one of {}",
            asad::learn::Rule::names()
        ))
    })
}

/// The explorer named `name`, or a `ValueError` listing the explorers.
pub(crate) fn explorer_named(name: &str) -> PyResult<asad::learn::ExplorerKind> {
    asad::learn::ExplorerKind::from_name(name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown explorer '{name}': expected one of {}",
            asad::learn::ExplorerKind::names()
        ))
    })
}

/// The distance type named `name`, or a `ValueError` listing them.
pub(crate) fn distance_named(name: &str) -> PyResult<asad::DistanceKind> {
    asad::DistanceKind::from_name(name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown distance type '{name}': expected one of {}",
            asad::DistanceKind::names()
        ))
    })
}

#[pymodule]
fn _asad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "RULES",
        asad::learn::Rule::ALL
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>(),
    )?;
    m.add(
        "EXPLORERS",
        asad::learn::ExplorerKind::ALL
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>(),
    )?;
    // The defaults of asad.learn, asad.Learner and asad.gym.learn: the
    // command line's, from one place (asad::train).
    m.add("DEFAULT_RULE", asad::train::DEFAULT_RULE.name())?;
    m.add("DEFAULT_EXPLORER", asad::train::DEFAULT_EXPLORER.name())?;
    m.add("DEFAULT_SEED", asad::train::DEFAULT_SEED)?;
    m.add("DEFAULT_STEPS", asad::train::DEFAULT_STEPS)?;
    m.add_class::<world::World>()?;
    m.add_class::<learner::Learner>()?;
    m.add_class::<table::Table>()?;
    m.add_class::<table::Path>()?;
    m.add_function(wrap_pyfunction!(learner::learn, m)?)?;
    m.add_function(wrap_pyfunction!(table::load, m)?)?;
    m.add_class::<compressed::CompressedTable>()?;
    m.add_function(wrap_pyfunction!(compressed::load_compressed, m)?)?;
    Ok(())
}
