//! `tirering._tirering`: thin pyo3 bindings of `tirering-core`.
//!
//! Each function extracts its inputs, releases the GIL around the Rust work
//! (`py.detach`) and returns numpy arrays and plain dicts; the public Python API in
//! `python/tirering/` shapes them into dataclasses and DataFrames. Errors go through
//! [`error::to_pyerr`] only.

mod error;

use std::collections::HashMap;

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use error::{ConvergenceError, IntoPyResult, ParameterError};
use tirering_core::contact::{self, ContactOptions, Control, Method, RollingRadius, Speed};
use tirering_core::flexibility::{Grid, Kernel, modal_block as core_modal_block};
use tirering_core::{Tire, modal};

/// Read a `tirering.Tire` (or any object with the same float attributes) into the core type.
fn tire_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Tire> {
    let mut t = Tire::paper_205_55r16();
    let get = |name: &str| -> PyResult<f64> { obj.getattr(name)?.extract::<f64>() };
    t.b = get("b")?;
    t.h = get("h")?;
    t.rho = get("rho")?;
    t.r = get("R")?;
    t.p0 = get("p0")?;
    t.ei = get("EI")?;
    t.k_u = get("k_u")?;
    t.k_v = get("k_v")?;
    t.c_u = get("c_u")?;
    t.c_v = get("c_v")?;
    t.h0 = get("h0")?;
    t.k_tread_n = get("k_tread_n")?;
    t.k_tread_t = get("k_tread_t")?;
    t.m_b = get("m_b")?;
    t.k_bx = get("k_bx")?;
    t.k_bz = get("k_bz")?;
    t.k_bt = get("k_bt")?;
    t.i_b = get("I_b")?;
    t.zeta_bx = get("zeta_bx")?;
    t.zeta_bz = get("zeta_bz")?;
    t.zeta_bt = get("zeta_bt")?;
    t.r_c = get("R_c")?;
    Ok(t)
}

/// Validate a tire's parameters; raises ParameterError naming the first bad field.
#[pyfunction]
fn validate_tire(tire: &Bound<'_, PyAny>) -> PyResult<()> {
    tire_from_py(tire)?.validate().py()
}

/// The paper's 205/55R16 tire as a dict of SPEC §2 field names to values.
#[pyfunction]
fn paper_tire() -> HashMap<&'static str, f64> {
    Tire::paper_205_55r16().fields().into_iter().collect()
}

/// Modal coefficients m_n, g_n, c_n, k_n for n = 0..=n_max at spin speed omega (rad/s).
#[pyfunction]
#[pyo3(signature = (tire, n_max, omega))]
fn modal_coefficients<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    n_max: usize,
    omega: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    t.validate().py()?;
    let rows: Vec<_> = (0..=n_max)
        .map(|n| modal::coefficients(&t, n, omega))
        .collect();
    let d = PyDict::new(py);
    d.set_item(
        "n",
        (0..=n_max)
            .map(|n| n as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "m",
        rows.iter()
            .map(|c| c.m)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "g",
        rows.iter()
            .map(|c| c.g)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "c",
        rows.iter()
            .map(|c| c.c)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "k",
        rows.iter()
            .map(|c| c.k)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// Free-wave angular frequencies (rad/s) for n = 0..=n_max: keys n, rot_fwd, rot_bwd,
/// fix_fwd, fix_bwd.
#[pyfunction]
#[pyo3(signature = (tire, n_max, omega))]
fn wave_frequencies<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    n_max: usize,
    omega: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    t.validate().py()?;
    if !(omega.is_finite() && omega >= 0.0) {
        return Err(error::to_pyerr(tirering_core::Error::invalid(
            "omega",
            omega,
            "finite and >= 0 rad/s",
        )));
    }
    let rows = (0..=n_max)
        .map(|n| modal::wave_frequencies(&t, n, omega))
        .collect::<Result<Vec<_>, _>>()
        .py()?;
    let d = PyDict::new(py);
    d.set_item(
        "n",
        rows.iter()
            .map(|w| w.n as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "rot_fwd",
        rows.iter()
            .map(|w| w.rot_fwd)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "rot_bwd",
        rows.iter()
            .map(|w| w.rot_bwd)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "fix_fwd",
        rows.iter()
            .map(|w| w.fix_fwd)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "fix_bwd",
        rows.iter()
            .map(|w| w.fix_bwd)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// The 3x3 flexibility block T(delta) by the direct modal sum over n_min..=n_max.
#[pyfunction]
#[pyo3(signature = (tire, omega, delta, n_min, n_max))]
fn modal_block<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    omega: f64,
    delta: f64,
    n_min: usize,
    n_max: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let t = tire_from_py(tire)?;
    t.validate().py()?;
    let b = core_modal_block(&t, omega, delta, n_min, n_max).py()?;
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| b[(i, j)]).collect())
        .collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Node angles and a dense matrix, as numpy arrays.
type AnglesAndMatrix<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// The dense 3N x 3N flexibility matrix on the default window grid, node-major
/// ([u_0, v_0, beta_0, u_1, ...]); returns (phi, T).
#[pyfunction]
#[pyo3(signature = (tire, omega, n_min=0, n_max=100, window=0.4, node_spacing=0.002))]
fn flexibility_matrix<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    omega: f64,
    n_min: usize,
    n_max: usize,
    window: f64,
    node_spacing: f64,
) -> PyResult<AnglesAndMatrix<'py>> {
    let t = tire_from_py(tire)?;
    let (phi, dense) = py
        .detach(|| -> tirering_core::Result<_> {
            t.validate()?;
            let grid = Grid::window(window, node_spacing, t.r)?;
            let k = Kernel::build(&t, omega, &grid, n_min, n_max)?;
            Ok((grid.angles(), k.to_dense()))
        })
        .py()?;
    let n = dense.nrows();
    // nalgebra is column-major; build row vectors explicitly.
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| dense[(i, j)]).collect())
        .collect();
    let arr = PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((phi.into_pyarray(py), arr))
}

/// Solve the flat-road contact of the standalone ring (rim fixed, modes n >= 0).
///
/// Exactly one of `load` (N) and `loaded_radius` (m); at most one of `omega` (rad/s)
/// and `speed` (m/s, omega = V/R_e as a fixed point). `effective_radius` prescribes
/// R_e instead of solving it. Returns a dict of numpy arrays and scalars.
#[pyfunction]
#[pyo3(signature = (tire, *, load=None, loaded_radius=None, omega=None, speed=None,
    effective_radius=None, window=0.4, node_spacing=0.002, n_max=100, tread_moment=true,
    tol=1e-10, max_iterations=50, method="newton"))]
#[allow(clippy::too_many_arguments)]
fn solve_contact<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: Option<f64>,
    loaded_radius: Option<f64>,
    omega: Option<f64>,
    speed: Option<f64>,
    effective_radius: Option<f64>,
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
    method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    let control = match (load, loaded_radius) {
        (Some(l), None) => Control::Load(l),
        (None, Some(r)) => Control::LoadedRadius(r),
        _ => {
            return Err(ParameterError::new_err(
                "give exactly one of `load` (N) and `loaded_radius` (m)",
            ));
        }
    };
    let speed = match (omega, speed) {
        (Some(w), None) => Speed::Omega(w),
        (None, Some(v)) => Speed::Linear(v),
        (None, None) => Speed::Omega(0.0),
        _ => {
            return Err(ParameterError::new_err(
                "give at most one of `omega` (rad/s) and `speed` (m/s)",
            ));
        }
    };
    let rolling = effective_radius.map_or(RollingRadius::Solve, RollingRadius::Given);
    let method = match method {
        "newton" => Method::Newton,
        "substitution" => Method::Substitution,
        other => {
            return Err(ParameterError::new_err(format!(
                "parameter `method` = {other:?} is invalid: allowed 'newton' or 'substitution'"
            )));
        }
    };
    let opts = ContactOptions {
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
        method,
    };
    let s = py
        .detach(|| contact::solve_contact(&t, control, rolling, speed, &opts))
        .py()?;
    let d = PyDict::new(py);
    d.set_item("phi", s.phi.into_pyarray(py))?;
    d.set_item("u_b", s.u_b.into_pyarray(py))?;
    d.set_item("v_b", s.v_b.into_pyarray(py))?;
    d.set_item("beta", s.beta.into_pyarray(py))?;
    d.set_item("u_s", s.u_s.into_pyarray(py))?;
    d.set_item("v_s", s.v_s.into_pyarray(py))?;
    d.set_item("f_n", s.f_n.into_pyarray(py))?;
    d.set_item("f_t", s.f_t.into_pyarray(py))?;
    d.set_item("line_load", s.line_load.into_pyarray(py))?;
    d.set_item("active", s.active.into_pyarray(py))?;
    for (k, v) in [
        ("ds", s.ds),
        ("fz", s.fz),
        ("fx", s.fx),
        ("my", s.my),
        ("omega", s.omega),
        ("loaded_radius", s.loaded_radius),
        ("effective_radius", s.effective_radius),
        ("deflection", s.deflection),
        ("contact_length", s.contact_length),
        ("phi_entry", s.phi_entry),
        ("phi_exit", s.phi_exit),
        ("entry_shear", s.entry_shear),
        ("residual", s.residual),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("iterations", s.iterations)?;
    d.set_item("total_iterations", s.total_iterations)?;
    Ok(d)
}

/// Raise the Python exception that the named core error variant maps to (for tests
/// of the error mapping).
#[pyfunction]
fn _raise_core_error(kind: &str) -> PyResult<()> {
    match error::sample(kind) {
        Some(e) => Err(error::to_pyerr(e)),
        None => Err(PyValueError::new_err(format!(
            "unknown core error variant {kind:?}"
        ))),
    }
}

/// The compiled core of tirering.
#[pymodule]
fn _tirering(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add(
        "CORE_ERROR_VARIANTS",
        [
            "InvalidParameter",
            "LiftOff",
            "BottomOut",
            "WindowEdge",
            "NoConvergence",
        ],
    )?;
    m.add_function(wrap_pyfunction!(validate_tire, m)?)?;
    m.add_function(wrap_pyfunction!(paper_tire, m)?)?;
    m.add_function(wrap_pyfunction!(modal_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(wave_frequencies, m)?)?;
    m.add_function(wrap_pyfunction!(modal_block, m)?)?;
    m.add_function(wrap_pyfunction!(flexibility_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(solve_contact, m)?)?;
    m.add_function(wrap_pyfunction!(_raise_core_error, m)?)?;
    Ok(())
}
