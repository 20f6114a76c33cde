//! `tirering._tirering`: thin pyo3 bindings of `tirering-core`.
//!
//! Each function extracts its inputs, releases the GIL around the Rust work
//! (`py.detach`) and returns numpy arrays and plain dicts; the public Python API in
//! `python/tirering/` shapes them into dataclasses and DataFrames. Errors go through
//! [`error::to_pyerr`] only.

mod error;

use std::collections::HashMap;

use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use error::{ConvergenceError, IntoPyResult, ParameterError};
use std::sync::{Arc, Mutex, OnceLock};
use tirering_core::contact::{self, ContactOptions, Control, Method, RollingRadius, Speed};
use tirering_core::flexibility::{Grid, Kernel, modal_block as core_modal_block};

use tirering_core::linear::LinearModel;
use tirering_core::montecarlo::{self, Dist, HarmonicSpec, Study};
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{self, RollingOptions, Setup, Simulation};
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

/// Cosine and sine coefficient arrays.
type CosSin<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Coefficients (cos, sin) of the trigonometric interpolant of samples taken at
/// theta_i = 2 pi i / M; raises ParameterError for fewer than 3 or non-finite values.
#[pyfunction]
fn fourier_from_samples<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
) -> PyResult<CosSin<'py>> {
    let v = values.as_slice()?.to_vec();
    let f = py.detach(|| Fourier::from_samples(&v)).py()?;
    Ok((f.cos.into_pyarray(py), f.sin.into_pyarray(py)))
}

/// Contact options from keyword values (validated by the core).
fn contact_options(
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
) -> ContactOptions {
    ContactOptions {
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
        method: Method::Newton,
    }
}

fn series(d: &Bound<'_, PyDict>, cos: &str, sin: &str) -> PyResult<Fourier> {
    let get = |k: &str| -> PyResult<Vec<f64>> {
        match d.get_item(k)? {
            Some(v) if !v.is_none() => v.extract::<Vec<f64>>(),
            _ => Ok(Vec::new()),
        }
    };
    let (c, mut s) = (get(cos)?, get(sin)?);
    s.resize(c.len(), 0.0);
    Ok(Fourier { cos: c, sin: s })
}

fn case_from_dict(d: &Bound<'_, PyDict>) -> PyResult<NonUniformity> {
    let f = |k: &str, default: f64| -> PyResult<f64> {
        match d.get_item(k)? {
            Some(v) if !v.is_none() => v.extract::<f64>(),
            _ => Ok(default),
        }
    };
    let mass = f("unbalance_mass", 0.0)?;
    let radius = match d.get_item("unbalance_radius")? {
        Some(v) if !v.is_none() => Some(v.extract::<f64>()?),
        _ => None,
    };
    Ok(NonUniformity {
        runout: series(d, "runout_cos", "runout_sin")?,
        rim_runout: series(d, "rim_cos", "rim_sin")?,
        mounting_angle: f("mounting_angle", 0.0)?,
        stiffness: series(d, "stiffness_cos", "stiffness_sin")?,
        unbalance: if mass > 0.0 || radius.is_some() || mass.is_nan() || mass < 0.0 {
            Some(Unbalance {
                mass,
                angle: f("unbalance_angle", 0.0)?,
                radius,
            })
        } else {
            None
        },
        counterbalance: match d.get_item("counterbalance")? {
            Some(v) => v.extract::<bool>()?,
            None => false,
        },
    })
}

fn setup_dict<'py>(py: Python<'py>, s: &Setup) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("load", s.load)?;
    d.set_item("speed", s.speed)?;
    d.set_item("omega", s.omega)?;
    d.set_item("loaded_radius", s.loaded_radius)?;
    d.set_item("effective_radius", s.effective_radius)?;
    d.set_item(
        "q0",
        s.q0.iter().copied().collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item(
        "contact_force",
        s.contact_force
            .iter()
            .copied()
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| s.jacobian[(i, j)]).collect())
        .collect();
    d.set_item(
        "jacobian",
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))?,
    )?;
    d.set_item("contact_length", s.solution.contact_length)?;
    Ok(d)
}

/// `{name}_mean`, `{name}_amplitude`, `{name}_phase` of one signal's harmonics.
fn set_harmonics<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    name: &str,
    mean: f64,
    h: &[tirering_core::uniformity::Harmonic],
) -> PyResult<()> {
    d.set_item(format!("{name}_mean"), mean)?;
    let amp: Vec<f64> = h.iter().map(|x| x.amplitude).collect();
    let phase: Vec<f64> = h.iter().map(|x| x.phase).collect();
    d.set_item(format!("{name}_amplitude"), amp.into_pyarray(py))?;
    d.set_item(format!("{name}_phase"), phase.into_pyarray(py))?;
    Ok(())
}

fn simulation_dict<'py>(py: Python<'py>, r: Simulation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ok", true)?;
    for (k, v) in [
        ("omega", r.omega),
        ("dt", r.dt),
        ("highest_mode_hz", r.highest_mode_hz),
        ("dt_max", r.dt_max),
        ("iterations_per_step", r.iterations_per_step),
        ("stepping_seconds", r.stepping_seconds),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("steps_per_rev", r.steps_per_rev)?;
    d.set_item("revolutions", r.revolutions)?;
    d.set_item("first_analysed", r.first_analysed)?;
    d.set_item("refreshes", r.refreshes)?;
    d.set_item("peak_to_peak", r.peak_to_peak.to_vec().into_pyarray(py))?;
    for (name, (mean, h)) in [
        ("fz", &r.fz_harmonics),
        ("fx", &r.fx_harmonics),
        ("my", &r.my_harmonics),
    ] {
        set_harmonics(py, &d, name, *mean, h)?;
    }
    d.set_item("time", r.time.into_pyarray(py))?;
    d.set_item("fx", r.fx.into_pyarray(py))?;
    d.set_item("fz", r.fz.into_pyarray(py))?;
    d.set_item("my", r.my.into_pyarray(py))?;
    d.set_item("x_b", r.x_b.into_pyarray(py))?;
    d.set_item("z_b", r.z_b.into_pyarray(py))?;
    d.set_item("theta_b", r.theta_b.into_pyarray(py))?;
    d.set_item("history_time", r.history_time.into_pyarray(py))?;
    d.set_item("history_fz", r.history_fz.into_pyarray(py))?;
    d.set_item("history_fx", r.history_fx.into_pyarray(py))?;
    Ok(d)
}

/// Coupled static state of the uniform tire at speed `speed` (m/s, may be 0) for
/// `load` (N): spindle height, R_e, omega, static belt state, contact Jacobian, and the
/// tangent vertical stiffness at the fixed spindle (N/m).
#[pyfunction]
#[pyo3(signature = (tire, load, speed, *, window=0.4, node_spacing=0.002, n_max=100,
    tread_moment=true, tol=1e-10, max_iterations=50))]
#[allow(clippy::too_many_arguments)]
fn rolling_setup<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    let opts = contact_options(
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
    );
    let (setup, kt) = py
        .detach(|| -> tirering_core::Result<_> {
            let s = Setup::new(&t, load, speed, &opts)?;
            let kt = s.tangent_vertical_stiffness()?;
            Ok((s, kt))
        })
        .py()?;
    let d = setup_dict(py, &setup)?;
    d.set_item("tangent_vertical_stiffness", kt)?;
    let w = tirering_core::rigid_ring::RigidRing::new(&t, 0.0, setup.effective_radius)
        .coupled_frequencies(&setup.jacobian);
    d.set_item(
        "coupled_frequencies_hz",
        w.iter()
            .map(|x| x / (2.0 * std::f64::consts::PI))
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// Simulate non-uniformity cases (a list of dicts) on one coupled setup at `speed`
/// (m/s), in parallel. Returns (setup dict, list of result dicts); a failed case is
/// `{"ok": False, "error": class name, "message": ...}` and the others are kept.
#[pyfunction]
#[pyo3(signature = (tire, load, speed, cases, *, dt=None, revolutions=2, steady_tol=1e-4,
    max_revolutions=400, n_harmonics=10, with_contact=true, window=0.4, node_spacing=0.002,
    n_max=100, tread_moment=true, tol=1e-10, max_iterations=50))]
#[allow(clippy::too_many_arguments)]
fn simulate_cases<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    cases: &Bound<'py, PyList>,
    dt: Option<f64>,
    revolutions: usize,
    steady_tol: f64,
    max_revolutions: usize,
    n_harmonics: usize,
    with_contact: bool,
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyList>)> {
    let t = tire_from_py(tire)?;
    let nus = cases
        .iter()
        .map(|c| case_from_dict(c.cast::<PyDict>()?))
        .collect::<PyResult<Vec<_>>>()?;
    let opts = RollingOptions {
        contact: contact_options(
            window,
            node_spacing,
            n_max,
            tread_moment,
            tol,
            max_iterations,
        ),
        dt,
        analyse_revolutions: revolutions,
        steady_tol,
        max_revolutions,
        n_harmonics,
        with_contact,
    };
    let (setup, results) = py
        .detach(|| -> tirering_core::Result<_> {
            let s = Setup::new(&t, load, speed, &opts.contact)?;
            let r = rolling::simulate_cases(&s, &nus, &opts);
            Ok((s, r))
        })
        .py()?;
    let out = PyList::empty(py);
    for r in results {
        match r {
            Ok(sim) => out.append(simulation_dict(py, sim)?)?,
            Err(e) => {
                let d = PyDict::new(py);
                d.set_item("ok", false)?;
                let err = error::to_pyerr(e.clone());
                d.set_item("error", err.get_type(py).name()?)?;
                d.set_item("message", e.to_string())?;
                d.set_item("exception", err.value(py))?;
                out.append(d)?;
            }
        }
    }
    Ok((setup_dict(py, &setup)?, out))
}

type ModelKey = (Vec<u64>, u64, u64, usize, [u64; 5]);

/// Linear models per (tire, load, speed, harmonics, options), kept for the life of the
/// process so that every batch of a study (and every Dask task on a worker) builds them
/// once.
fn model_cache() -> &'static Mutex<HashMap<ModelKey, Arc<LinearModel>>> {
    static CACHE: OnceLock<Mutex<HashMap<ModelKey, Arc<LinearModel>>>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

fn linear_models(
    tire: &Tire,
    load: f64,
    speeds: &[f64],
    n: usize,
    opts: &ContactOptions,
) -> tirering_core::Result<Vec<Arc<LinearModel>>> {
    use rayon::prelude::*;
    let tire_bits: Vec<u64> = tire.fields().iter().map(|f| f.1.to_bits()).collect();
    let obits = [
        opts.window.to_bits(),
        opts.node_spacing.to_bits(),
        opts.n_max as u64,
        opts.tol.to_bits(),
        opts.tread_moment as u64,
    ];
    let key = |v: f64| (tire_bits.clone(), load.to_bits(), v.to_bits(), n, obits);
    let missing: Vec<f64> = {
        let cache = model_cache().lock().expect("model cache poisoned");
        speeds
            .iter()
            .copied()
            .filter(|v| !cache.contains_key(&key(*v)))
            .collect()
    };
    let built: Vec<(f64, tirering_core::Result<LinearModel>)> = missing
        .par_iter()
        .map(|&v| {
            (
                v,
                Setup::new(tire, load, v, opts).and_then(|s| LinearModel::new(&s, n)),
            )
        })
        .collect();
    let mut cache = model_cache().lock().expect("model cache poisoned");
    for (v, m) in built {
        cache.insert(key(v), Arc::new(m?));
    }
    Ok(speeds.iter().map(|v| cache[&key(*v)].clone()).collect())
}

fn dist_from(obj: &Bound<'_, PyAny>) -> PyResult<Dist> {
    let (kind, a, b): (String, f64, f64) = obj.extract()?;
    Ok(match kind.as_str() {
        "constant" => Dist::Constant(a),
        "normal" => Dist::Normal { mean: a, sd: b },
        "uniform" => Dist::Uniform { lo: a, hi: b },
        "rayleigh" => Dist::Rayleigh { scale: a },
        "lognormal" => Dist::LogNormal { mu: a, sigma: b },
        other => {
            return Err(ParameterError::new_err(format!(
                "unknown distribution {other:?}"
            )));
        }
    })
}

fn harmonics_from(d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<HarmonicSpec>> {
    let Some(list) = d.get_item(key)? else {
        return Ok(Vec::new());
    };
    list.cast::<PyList>()?
        .iter()
        .map(|h| {
            let (order, amp, ang): (usize, Bound<'_, PyAny>, Bound<'_, PyAny>) = h.extract()?;
            Ok(HarmonicSpec {
                order,
                amplitude: dist_from(&amp)?,
                angle: dist_from(&ang)?,
            })
        })
        .collect()
}

fn study_from(d: &Bound<'_, PyDict>) -> PyResult<Study> {
    let get = |k: &str| -> PyResult<Dist> {
        match d.get_item(k)? {
            Some(v) => dist_from(&v),
            None => Ok(Dist::Constant(0.0)),
        }
    };
    Ok(Study {
        unbalance_mass: get("unbalance_mass")?,
        unbalance_angle: get("unbalance_angle")?,
        counterbalance: match d.get_item("counterbalance")? {
            Some(v) => v.extract()?,
            None => false,
        },
        runout: harmonics_from(d, "runout")?,
        rim_runout: harmonics_from(d, "rim_runout")?,
        mounting_angle: get("mounting_angle")?,
        stiffness: harmonics_from(d, "stiffness_variation")?,
        tire_scatter: match d.get_item("tire_scatter")? {
            Some(list) => list
                .cast::<PyList>()?
                .iter()
                .map(|item| {
                    let (name, dist): (String, Bound<'_, PyAny>) = item.extract()?;
                    Ok((name, dist_from(&dist)?))
                })
                .collect::<PyResult<Vec<_>>>()?,
            None => Vec::new(),
        },
    })
}

/// One Monte-Carlo batch: samples `start..stop` of `study` (a dict of distribution
/// tuples) under `seed`, evaluated with the linearised model at each speed (m/s).
/// Runs in a rayon pool of `threads` threads (default: all cores), GIL released.
/// Returns a dict: index, inputs (n x m), input_names, and per speed s the arrays
/// fz_pp[s], fx_pp[s] (n x K, harmonic peak-to-peak), fz_total_pp[s], fx_total_pp[s]
/// (n) and error[s] (list of str or None).
#[pyfunction]
#[pyo3(signature = (tire, load, speeds, study, seed, start, stop, *, threads=None,
    n_harmonics=10, method="linear", window=0.4, node_spacing=0.002, n_max=100,
    tread_moment=true, tol=1e-10, max_iterations=50))]
#[allow(clippy::too_many_arguments)]
fn montecarlo_batch<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speeds: Vec<f64>,
    study: &Bound<'py, PyDict>,
    seed: u64,
    start: u64,
    stop: u64,
    threads: Option<usize>,
    n_harmonics: usize,
    method: &str,
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    let st = study_from(study)?;
    let time_stepping = match method {
        "linear" => false,
        "time" => true,
        other => {
            return Err(ParameterError::new_err(format!(
                "parameter `method` = {other:?} is invalid: allowed 'linear' or 'time'"
            )));
        }
    };
    if stop < start {
        return Err(ParameterError::new_err(format!(
            "stop = {stop} must be >= start = {start}"
        )));
    }
    if threads == Some(0) {
        return Err(ParameterError::new_err(
            "parameter `threads` = 0 is invalid: allowed >= 1",
        ));
    }
    let opts = contact_options(
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
    );
    let run = || -> tirering_core::Result<(Vec<String>, Vec<montecarlo::SampleResult>)> {
        t.validate()?;
        st.validate(n_harmonics)?;
        for &v in &speeds {
            if !(v.is_finite() && v > 0.0) {
                return Err(tirering_core::Error::invalid("speeds", v, "finite and > 0"));
            }
        }
        if time_stepping {
            if !st.tire_scatter.is_empty() {
                return Err(tirering_core::Error::invalid(
                    "method",
                    0.0,
                    "'linear' when tire parameters scatter",
                ));
            }
            let setups = speeds
                .iter()
                .map(|&v| Setup::new(&t, load, v, &opts))
                .collect::<tirering_core::Result<Vec<_>>>()?;
            let ro = RollingOptions {
                contact: opts,
                n_harmonics,
                ..RollingOptions::default()
            };
            return Ok((
                st.input_names(),
                montecarlo::run_batch_time(&st, &setups, &ro, seed, start, stop),
            ));
        }
        if !st.tire_scatter.is_empty() {
            let r = montecarlo::run_batch_scatter(
                &st,
                &t,
                load,
                &speeds,
                n_harmonics,
                &opts,
                seed,
                start,
                stop,
            );
            return Ok((st.input_names(), r));
        }
        let models = linear_models(&t, load, &speeds, n_harmonics, &opts)?;
        Ok((
            st.input_names(),
            montecarlo::run_batch(&st, &models, seed, start, stop),
        ))
    };
    let (names, results) = py
        .detach(|| -> tirering_core::Result<_> {
            match threads {
                Some(n) => rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| tirering_core::Error::invalid("threads", n as f64, e.to_string()))?
                    .install(run),
                None => run(),
            }
        })
        .py()?;
    let n = results.len();
    let m = names.len();
    let d = PyDict::new(py);
    d.set_item(
        "index",
        results
            .iter()
            .map(|r| r.index)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let inputs: Vec<Vec<f64>> = results.iter().map(|r| r.inputs.clone()).collect();
    d.set_item(
        "inputs",
        if n == 0 {
            numpy::PyArray2::<f64>::zeros(py, [0, m], false)
        } else {
            PyArray2::from_vec2(py, &inputs).map_err(|e| PyValueError::new_err(e.to_string()))?
        },
    )?;
    d.set_item("input_names", names)?;
    let k = n_harmonics;
    for s in 0..speeds.len() {
        let mut fz = vec![vec![f64::NAN; k]; n];
        let mut fx = vec![vec![f64::NAN; k]; n];
        let mut fzt = vec![f64::NAN; n];
        let mut fxt = vec![f64::NAN; n];
        let mut err: Vec<Option<String>> = vec![None; n];
        for (i, r) in results.iter().enumerate() {
            match &r.outputs[s] {
                Ok(o) => {
                    fz[i] = o.fz_pp.clone();
                    fx[i] = o.fx_pp.clone();
                    fzt[i] = o.fz_total_pp;
                    fxt[i] = o.fx_total_pp;
                }
                Err(e) => err[i] = Some(e.clone()),
            }
        }
        let arr2 = |v: Vec<Vec<f64>>| -> PyResult<Bound<'py, PyArray2<f64>>> {
            if v.is_empty() {
                Ok(numpy::PyArray2::<f64>::zeros(py, [0, k], false))
            } else {
                PyArray2::from_vec2(py, &v).map_err(|e| PyValueError::new_err(e.to_string()))
            }
        };
        d.set_item(format!("fz_pp[{s}]"), arr2(fz)?)?;
        d.set_item(format!("fx_pp[{s}]"), arr2(fx)?)?;
        d.set_item(format!("fz_total_pp[{s}]"), fzt.into_pyarray(py))?;
        d.set_item(format!("fx_total_pp[{s}]"), fxt.into_pyarray(py))?;
        d.set_item(format!("error[{s}]"), err)?;
    }
    Ok(d)
}

/// Spindle-force harmonics of one case by the linearised frequency-domain model
/// (SPEC-consistent with `simulate_cases`): returns (setup dict, result dict) with
/// fz/fx/my _mean, _amplitude, _phase and peak_to_peak [fx, fz, my].
#[pyfunction]
#[pyo3(signature = (tire, load, speed, case, *, n_harmonics=10, window=0.4,
    node_spacing=0.002, n_max=100, tread_moment=true, tol=1e-10, max_iterations=50))]
#[allow(clippy::too_many_arguments)]
fn linear_response<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    case: &Bound<'py, PyDict>,
    n_harmonics: usize,
    window: f64,
    node_spacing: f64,
    n_max: usize,
    tread_moment: bool,
    tol: f64,
    max_iterations: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    let nu = case_from_dict(case)?;
    let opts = contact_options(
        window,
        node_spacing,
        n_max,
        tread_moment,
        tol,
        max_iterations,
    );
    let r = py
        .detach(|| -> tirering_core::Result<_> {
            t.validate()?;
            if !(speed.is_finite() && speed > 0.0) {
                return Err(tirering_core::Error::invalid(
                    "speed",
                    speed,
                    "finite and > 0 m/s",
                ));
            }
            let models = linear_models(&t, load, &[speed], n_harmonics, &opts)?;
            models[0].response(&nu)
        })
        .py()?;
    let d = PyDict::new(py);
    for (name, (mean, h)) in [("fz", &r.fz), ("fx", &r.fx), ("my", &r.my)] {
        set_harmonics(py, &d, name, *mean, h)?;
    }
    d.set_item("peak_to_peak", r.peak_to_peak.to_vec().into_pyarray(py))?;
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
    m.add_function(wrap_pyfunction!(fourier_from_samples, m)?)?;
    m.add_function(wrap_pyfunction!(rolling_setup, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_cases, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo_batch, m)?)?;
    m.add_function(wrap_pyfunction!(linear_response, m)?)?;
    m.add_function(wrap_pyfunction!(_raise_core_error, m)?)?;
    Ok(())
}
