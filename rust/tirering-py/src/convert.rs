//! Conversion helpers shared by the binding files: building result dicts of numpy
//! arrays and scalars, dense matrices, harmonics, and the contact options every
//! solver call takes. No physics here.

use nalgebra::Matrix3;
use numpy::{Element, IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::IntoPyResult;

use tirering_core::contact::{ContactOptions, Method};
use tirering_core::machine::{Direction, Machine};
use tirering_core::uniformity::Harmonic;

/// A result dict under construction: `Out::new(py).array("phi", v)?.scalar("fz", x)?`.
pub struct Out<'py> {
    py: Python<'py>,
    dict: Bound<'py, PyDict>,
}

impl<'py> Out<'py> {
    /// An empty dict.
    pub fn new(py: Python<'py>) -> Self {
        Out {
            py,
            dict: PyDict::new(py),
        }
    }

    /// Any value Python can take (scalars, strings, lists, arrays).
    pub fn set<V: IntoPyObject<'py>>(&self, key: &str, value: V) -> PyResult<&Self> {
        self.dict.set_item(key, value)?;
        Ok(self)
    }

    /// Several float scalars.
    pub fn scalars(&self, items: &[(&str, f64)]) -> PyResult<&Self> {
        for (k, v) in items {
            self.dict.set_item(*k, *v)?;
        }
        Ok(self)
    }

    /// A vector as a 1-D numpy array.
    pub fn array<T: Element>(&self, key: &str, v: Vec<T>) -> PyResult<&Self> {
        self.dict.set_item(key, v.into_pyarray(self.py))?;
        Ok(self)
    }

    /// One field of every row as a 1-D numpy array.
    pub fn column<R, T: Element>(
        &self,
        key: &str,
        rows: &[R],
        f: impl Fn(&R) -> T,
    ) -> PyResult<&Self> {
        self.array(key, rows.iter().map(f).collect())
    }

    /// A dense row-major matrix of `ncols` columns (any number of rows, also none).
    pub fn matrix(&self, key: &str, rows: &[Vec<f64>], ncols: usize) -> PyResult<&Self> {
        self.dict.set_item(key, matrix(self.py, rows, ncols)?)?;
        Ok(self)
    }

    /// `{name}_mean`, `{name}_amplitude`, `{name}_phase` of one signal's harmonics.
    pub fn harmonics(&self, name: &str, mean: f64, h: &[Harmonic]) -> PyResult<&Self> {
        self.dict.set_item(format!("{name}_mean"), mean)?;
        self.array(
            &format!("{name}_amplitude"),
            h.iter().map(|x| x.amplitude).collect(),
        )?;
        self.array(
            &format!("{name}_phase"),
            h.iter().map(|x| x.phase).collect(),
        )
    }

    /// The finished dict.
    pub fn into_dict(self) -> Bound<'py, PyDict> {
        self.dict
    }
}

/// A row-major `rows.len() x ncols` numpy matrix.
pub fn matrix<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    ncols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), ncols])
}

/// A 3x3 nalgebra matrix as a numpy matrix.
pub fn matrix3<'py>(py: Python<'py>, m: &Matrix3<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect();
    matrix(py, &rows, 3)
}

/// The machine from the `drum_radius` (m, None = flat road) and `direction`
/// ("forward" | "reverse") keywords; the drum radius is validated by the core.
pub fn machine(drum_radius: Option<f64>, direction: &str) -> PyResult<Machine> {
    Ok(Machine {
        drum_radius,
        direction: Direction::parse(direction).py()?,
    })
}

/// Contact options from keyword values (Newton method; validated by the core).
#[allow(clippy::too_many_arguments)]
pub fn contact_options(
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
    drum_radius: Option<f64>,
    direction: &str,
) -> PyResult<ContactOptions> {
    Ok(ContactOptions {
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
        method: Method::Newton,
        machine: machine(drum_radius, direction)?,
    })
}

/// Run a long core call with the GIL released, answering Ctrl-C: the work runs on a
/// scoped thread while this (calling) thread waits in slices of 50 ms and, between
/// them, asks Python for pending signals (`Python::check_signals`). On a
/// KeyboardInterrupt the core is told to stop at its next safe point
/// ([`tirering_core::interrupt`]); once it has returned, the KeyboardInterrupt is
/// raised. Core errors go through the one error map.
pub fn detached<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> tirering_core::Result<T> + Send,
{
    use std::sync::mpsc;
    use std::time::Duration;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let rx = std::sync::Mutex::new(rx);
        scope.spawn(move || {
            // The receiver outlives the scope's threads; a failed send cannot happen.
            let _ = tx.send(work());
        });
        let mut interrupt: Option<PyErr> = None;
        loop {
            let got = py.detach(|| {
                let rx = rx.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                rx.recv_timeout(Duration::from_millis(50))
            });
            match got {
                Ok(result) => {
                    if let Some(err) = interrupt {
                        tirering_core::interrupt::clear();
                        return Err(err);
                    }
                    return result.map_err(crate::error::to_pyerr);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupt.is_none()
                        && let Err(err) = py.check_signals()
                    {
                        tirering_core::interrupt::request();
                        interrupt = Some(err);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    // The worker panicked (a bug): report it rather than abort.
                    tirering_core::interrupt::clear();
                    return Err(interrupt.unwrap_or_else(|| {
                        pyo3::exceptions::PyRuntimeError::new_err(
                            "internal error in the tirering core (please report)",
                        )
                    }));
                }
            }
        }
    })
}
