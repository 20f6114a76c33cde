//! The one place where core errors become Python exceptions, variant by variant.
//!
//! | core variant                  | Python class                 |
//! |-------------------------------|------------------------------|
//! | `InvalidParameter`            | `tirering.ParameterError`    |
//! | `LiftOff`                     | `tirering.ParameterError`    |
//! | `BottomOut`                   | `tirering.ParameterError`    |
//! | `WindowEdge`                  | `tirering.ParameterError`    |
//! | `InvalidChoice`               | `tirering.ParameterError`    |
//! | `Interrupted`                 | `KeyboardInterrupt`          |
//! | `NoConvergence`               | `tirering.ConvergenceError`  |
//!
//! `ParameterError` (a `ValueError`) carries `.parameter`, `.value`, `.allowed` and
//! `.reason`; `ConvergenceError` (a `RuntimeError`) carries `.iterations` and `.residual`.

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use tirering_core::Error;

create_exception!(
    _tirering,
    ParameterError,
    PyValueError,
    "A parameter is out of its allowed range; `.parameter` names it, `.allowed` gives the range."
);
create_exception!(
    _tirering,
    ConvergenceError,
    PyRuntimeError,
    "An iteration did not converge; `.iterations` and `.residual` say how far it got."
);

fn parameter_error<'py, V: IntoPyObject<'py>>(
    py: Python<'py>,
    e: &Error,
    name: &str,
    value: V,
    allowed: &str,
    reason: &str,
) -> PyErr {
    let err = ParameterError::new_err(e.to_string());
    let v = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail short of memory
    // exhaustion; if it does, the message alone still reaches the user.
    let _ = v.setattr("parameter", name);
    let _ = v.setattr("value", value);
    let _ = v.setattr("allowed", allowed);
    let _ = v.setattr("reason", reason);
    err
}

/// Convert a core error into the Python exception of its variant.
pub fn to_pyerr(e: Error) -> PyErr {
    Python::attach(|py| match &e {
        Error::InvalidParameter {
            name,
            value,
            allowed,
        } => parameter_error(py, &e, name, *value, allowed, "invalid"),
        Error::LiftOff {
            name,
            value,
            allowed,
        } => parameter_error(py, &e, name, *value, allowed, "lift_off"),
        Error::BottomOut {
            name,
            value,
            allowed,
        } => parameter_error(py, &e, name, *value, allowed, "bottom_out"),
        Error::WindowEdge {
            name,
            value,
            allowed,
        } => parameter_error(py, &e, name, *value, allowed, "window_edge"),
        Error::InvalidChoice {
            name,
            value,
            allowed,
        } => parameter_error(py, &e, name, value.as_str(), allowed, "invalid"),
        Error::Interrupted => PyKeyboardInterrupt::new_err(e.to_string()),
        Error::NoConvergence {
            iterations,
            residual,
            ..
        } => {
            let err = ConvergenceError::new_err(e.to_string());
            let v = err.value(py);
            let _ = v.setattr("iterations", *iterations);
            let _ = v.setattr("residual", *residual);
            err
        }
    })
}

/// Extension trait: `core_result.py()?`.
pub trait IntoPyResult<T> {
    /// Map the core error to its Python exception.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, Error> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_pyerr)
    }
}

/// Names of the core error variants.
pub const VARIANTS: [&str; 7] = Error::KINDS;

/// Raise the Python exception that the named core error variant maps to (for tests
/// of the error mapping).
#[pyfunction]
pub fn _raise_core_error(kind: &str) -> PyResult<()> {
    match sample(kind) {
        Some(e) => Err(to_pyerr(e)),
        None => Err(to_pyerr(Error::choice(
            "kind",
            kind,
            format!("one of {:?}", Error::KINDS),
        ))),
    }
}

/// Build one core error of the named variant (for the tests of this mapping).
pub fn sample(kind: &str) -> Option<Error> {
    let p = |name: &str| (name.to_string(), 1.5, "a range".to_string());
    Some(match kind {
        "InvalidParameter" => {
            let (name, value, allowed) = p("k_u");
            Error::InvalidParameter {
                name,
                value,
                allowed,
            }
        }
        "LiftOff" => {
            let (name, value, allowed) = p("loaded_radius");
            Error::LiftOff {
                name,
                value,
                allowed,
            }
        }
        "BottomOut" => {
            let (name, value, allowed) = p("load");
            Error::BottomOut {
                name,
                value,
                allowed,
            }
        }
        "WindowEdge" => {
            let (name, value, allowed) = p("window");
            Error::WindowEdge {
                name,
                value,
                allowed,
            }
        }
        "InvalidChoice" => Error::choice("method", "bisection", "'newton' or 'substitution'"),
        "Interrupted" => Error::Interrupted,
        "NoConvergence" => Error::NoConvergence {
            what: "test".into(),
            iterations: 7,
            residual: 0.25,
        },
        _ => return None,
    })
}
