//! Ring-mode bindings: modal coefficients, free-wave frequencies, the flexibility
//! block and the dense flexibility matrix.

use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Options, detached, matrix, matrix3};
use crate::error::IntoPyResult;
use crate::results::{ModalTable, WaveTable};
use crate::tire::tire_from_py;
use tirering_core::flexibility::{Grid, Kernel, modal_block as core_modal_block};
use tirering_core::modal;

/// Modal coefficients m_n, g_n, c_n, k_n for n = 0..=n_max at spin speed omega (rad/s).
#[pyfunction]
#[pyo3(signature = (tire, n_max, omega))]
pub fn modal_coefficients(
    py: Python<'_>,
    tire: &Bound<'_, PyAny>,
    n_max: usize,
    omega: f64,
) -> PyResult<ModalTable> {
    let t = tire_from_py(tire)?;
    let rows = modal::coefficient_table(&t, n_max, omega).py()?;
    Ok(ModalTable::from_core(py, &rows))
}

/// Free-wave angular frequencies (rad/s) for n = 0..=n_max: n, rot_fwd, rot_bwd,
/// fix_fwd, fix_bwd.
#[pyfunction]
#[pyo3(signature = (tire, n_max, omega))]
pub fn wave_frequencies(
    py: Python<'_>,
    tire: &Bound<'_, PyAny>,
    n_max: usize,
    omega: f64,
) -> PyResult<WaveTable> {
    let t = tire_from_py(tire)?;
    let rows = modal::wave_table(&t, n_max, omega).py()?;
    Ok(WaveTable::from_core(py, &rows))
}

/// The 3x3 flexibility block T(delta) by the direct modal sum over n_min..=n_max.
#[pyfunction]
#[pyo3(signature = (tire, omega, delta, n_min, n_max))]
pub fn modal_block<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    omega: f64,
    delta: f64,
    n_min: usize,
    n_max: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let t = tire_from_py(tire)?;
    t.validate().py()?;
    let b = detached(py, || core_modal_block(&t, omega, delta, n_min, n_max))?;
    matrix3(py, &b)
}

/// Node angles and a dense matrix, as numpy arrays.
type AnglesAndMatrix<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// The dense 3N x 3N flexibility matrix on the window grid, node-major
/// ([u_0, v_0, beta_0, u_1, ...]) for modes n_min..=n_max; returns (phi, T). Of the
/// contact keywords (`**options`, defaults in `CONTACT_DEFAULTS`) `n_max`, `window`
/// and `node_spacing` are read.
#[pyfunction]
#[pyo3(signature = (tire, omega, n_min=0, **options))]
pub fn flexibility_matrix<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    omega: f64,
    n_min: usize,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<AnglesAndMatrix<'py>> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let o = kw.contact_only(&["n_max", "window", "node_spacing"])?;
    kw.finish()?;
    let (n_max, window, node_spacing) = (o.n_max, o.window, o.node_spacing);
    let (phi, dense) = detached(py, || -> tirering_core::Result<_> {
        t.validate()?;
        let grid = Grid::window(window, node_spacing, t.r)?;
        Kernel::check_dense(&grid, node_spacing)?;
        let k = Kernel::build(&t, omega, &grid, n_min, n_max)?;
        Ok((grid.angles(), k.to_dense()))
    })?;
    let n = dense.nrows();
    // nalgebra is column-major; build row vectors explicitly.
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| dense[(i, j)]).collect())
        .collect();
    Ok((phi.into_pyarray(py), matrix(py, &rows, n)?))
}
