//! Rolling bindings: the coupled static setup, static points and time-stepping
//! simulations of non-uniformity cases.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{Options, detached};
use crate::error::{self, IntoPyResult};
use crate::results::{NonUniformity, Simulation, StaticPoint, StaticSetup};
use crate::tire::tire_from_py;
use tirering_core::nonuniformity::Fourier;
use tirering_core::rolling::{self, Setup};
use tirering_core::static_sweep;

/// Cosine and sine coefficient arrays.
type CosSin<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Coefficients (cos, sin) of the trigonometric interpolant of samples taken at
/// theta_i = 2 pi i / M; raises ParameterError for fewer than 3 or non-finite values.
#[pyfunction]
pub fn fourier_from_samples<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
) -> PyResult<CosSin<'py>> {
    let v = values.as_slice()?.to_vec();
    let f = py.detach(|| Fourier::from_samples(&v)).py()?;
    Ok((f.cos.into_pyarray(py), f.sin.into_pyarray(py)))
}

/// Coupled static state of the uniform tire at speed `speed` (m/s, may be 0) for
/// `load` (N): spindle height, R_e, omega, static belt state, contact Jacobian, and the
/// tangent vertical stiffness at the fixed spindle (N/m).
/// `**options` are the contact keywords of `CONTACT_DEFAULTS`.
#[pyfunction]
#[pyo3(signature = (tire, load, speed, **options))]
pub fn rolling_setup<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<StaticSetup> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    kw.finish()?;
    let (setup, kt) = detached(py, || -> tirering_core::Result<_> {
        let s = Setup::new(&t, load, speed, &opts)?;
        let kt = s.tangent_vertical_stiffness()?;
        Ok((s, kt))
    })?;
    let w = tirering_core::rigid_ring::RigidRing::new(&t, 0.0, setup.effective_radius)
        .coupled_frequencies(&setup.jacobian);
    let hz = w.iter().map(|x| x / (2.0 * std::f64::consts::PI)).collect();
    StaticSetup::from_core(py, &setup, Some(kt), Some(hz))
}

/// Coupled static states of `tire` at every (`loads[i]` N, `speeds[i]` m/s), solved in
/// parallel in one call with the GIL released (the model side of a fit's spindle
/// targets). Returns one `StaticPoint` per point, in order: load, speed, loaded_radius,
/// effective_radius, contact_length, tangent_vertical_stiffness (N/m, as
/// `rolling_setup`) and coupled_frequencies_hz (ascending). The first failing point
/// raises. `**options` are the contact keywords of `CONTACT_DEFAULTS`.
#[pyfunction]
#[pyo3(signature = (tire, loads, speeds, **options))]
pub fn static_points<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    loads: Vec<f64>,
    speeds: Vec<f64>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<StaticPoint>> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    kw.finish()?;
    if speeds.len() != loads.len() {
        return Err(error::to_pyerr(tirering_core::Error::invalid(
            "speeds",
            speeds.len() as f64,
            format!("one speed per load ({} loads)", loads.len()),
        )));
    }
    let points: Vec<(f64, f64)> = loads.into_iter().zip(speeds).collect();
    let rows = detached(py, || static_sweep::static_points(&t, &points, &opts))?;
    Ok(rows.iter().map(|r| StaticPoint::from_core(py, r)).collect())
}

/// Simulate non-uniformity cases on one coupled setup at `speed` (m/s), in parallel.
/// `**options` are the keywords of `CONTACT_DEFAULTS` and `ROLLING_DEFAULTS` (a
/// keyword set to None keeps its default). Returns (the `StaticSetup`, one
/// `Simulation` per case); a failed case is its exception (ParameterError or
/// ConvergenceError) in its place, and the others are kept.
#[pyfunction]
#[pyo3(signature = (tire, load, speed, cases, **options))]
pub fn simulate_cases<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    cases: Vec<PyRef<'py, NonUniformity>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<(StaticSetup, Bound<'py, PyList>)> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.rolling()?;
    kw.finish()?;
    let nus: Vec<_> = cases.iter().map(|c| c.to_core()).collect();
    let (setup, results) = detached(py, || -> tirering_core::Result<_> {
        // options wrong for every case raise at once
        opts.validate()?;
        let s = Setup::new(&t, load, speed, &opts.contact)?;
        let r = rolling::simulate_cases(&s, &nus, &opts);
        if tirering_core::interrupt::requested() {
            return Err(tirering_core::Error::Interrupted);
        }
        Ok((s, r))
    })?;
    let list = PyList::empty(py);
    for r in results {
        match r {
            Ok(sim) => list.append(Simulation::from_core(py, sim))?,
            Err(e) => list.append(error::to_pyerr(e).value(py))?,
        }
    }
    Ok((StaticSetup::from_core(py, &setup, None, None)?, list))
}
