//! Rolling bindings: non-uniformity cases from dicts, the coupled static setup, and
//! time-stepping simulations.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{Options, Out, detached, matrix3};
use crate::error::{self, IntoPyResult};
use crate::tire::tire_from_py;
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{self, Setup, Simulation};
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

/// One non-uniformity case from its dict (keys as `tirering.rolling` writes them).
pub fn case_from_dict(d: &Bound<'_, PyDict>) -> PyResult<NonUniformity> {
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
                lateral_offset: 0.0,
            })
        } else {
            None
        },
        counterbalance: match d.get_item("counterbalance")? {
            Some(v) => v.extract::<bool>()?,
            None => false,
        }
        .into(),
        lateral: Default::default(),
    })
}

/// The setup as a dict.
pub fn setup_dict<'py>(py: Python<'py>, s: &Setup) -> PyResult<Out<'py>> {
    let out = Out::new(py);
    out.scalars(&[
        ("load", s.load),
        ("speed", s.speed),
        ("omega", s.omega),
        ("loaded_radius", s.loaded_radius),
        ("effective_radius", s.effective_radius),
    ])?
    .array("q0", s.q0.iter().copied().collect())?
    .array("contact_force", s.contact_force.iter().copied().collect())?
    .set("jacobian", matrix3(py, &s.jacobian)?)?
    .set("contact_length", s.solution.contact_length)?
    .set("drum_radius", s.prepared.machine.drum_radius)?
    .set("direction", s.prepared.machine.direction.name())?;
    Ok(out)
}

fn simulation_dict<'py>(py: Python<'py>, r: Simulation) -> PyResult<Bound<'py, PyDict>> {
    let out = Out::new(py);
    out.set("ok", true)?
        .scalars(&[
            ("omega", r.omega),
            ("dt", r.dt),
            ("highest_mode_hz", r.highest_mode_hz),
            ("dt_max", r.dt_max),
            ("iterations_per_step", r.iterations_per_step),
            ("stepping_seconds", r.stepping_seconds),
        ])?
        .set("steps_per_rev", r.steps_per_rev)?
        .set("revolutions", r.revolutions)?
        .set("first_analysed", r.first_analysed)?
        .set("shooting_jumps", r.shooting_jumps)?
        .set("period", r.period)?
        .set("discarded_revolutions", r.discarded_revolutions)?
        .set("refreshes", r.refreshes)?
        .array("peak_to_peak", r.peak_to_peak.to_vec())?;
    for (name, (mean, h)) in [
        ("fz", &r.fz_harmonics),
        ("fx", &r.fx_harmonics),
        ("my", &r.my_harmonics),
    ] {
        out.harmonics(name, *mean, h)?;
    }
    out.array("time", r.time)?
        .array("fx", r.fx)?
        .array("fz", r.fz)?
        .array("my", r.my)?
        .array("x_b", r.x_b)?
        .array("z_b", r.z_b)?
        .array("theta_b", r.theta_b)?
        .array("history_time", r.history_time)?
        .array("history_fz", r.history_fz)?
        .array("history_fx", r.history_fx)?;
    Ok(out.into_dict())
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
) -> PyResult<Bound<'py, PyDict>> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    kw.finish()?;
    let (setup, kt) = detached(py, || -> tirering_core::Result<_> {
        let s = Setup::new(&t, load, speed, &opts)?;
        let kt = s.tangent_vertical_stiffness()?;
        Ok((s, kt))
    })?;
    let out = setup_dict(py, &setup)?;
    out.set("tangent_vertical_stiffness", kt)?;
    let w = tirering_core::rigid_ring::RigidRing::new(&t, 0.0, setup.effective_radius)
        .coupled_frequencies(&setup.jacobian);
    out.array(
        "coupled_frequencies_hz",
        w.iter().map(|x| x / (2.0 * std::f64::consts::PI)).collect(),
    )?;
    Ok(out.into_dict())
}

/// Coupled static states of `tire` at every (`loads[i]` N, `speeds[i]` m/s), solved in
/// parallel in one call with the GIL released (the model side of a fit's spindle
/// targets). Returns one dict per point, in order: load, speed, loaded_radius,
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
) -> PyResult<Bound<'py, PyList>> {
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
    let out = PyList::empty(py);
    for r in rows {
        let d = Out::new(py);
        d.scalars(&[
            ("load", r.load),
            ("speed", r.speed),
            ("loaded_radius", r.loaded_radius),
            ("effective_radius", r.effective_radius),
            ("contact_length", r.contact_length),
            ("tangent_vertical_stiffness", r.tangent_vertical_stiffness),
        ])?
        .array("coupled_frequencies_hz", r.coupled_frequencies_hz.to_vec())?;
        out.append(d.into_dict())?;
    }
    Ok(out)
}

/// Simulate non-uniformity cases (a list of dicts) on one coupled setup at `speed`
/// (m/s), in parallel. `**options` are the keywords of `CONTACT_DEFAULTS` and
/// `ROLLING_DEFAULTS` (a keyword set to None keeps its default). Returns (setup dict,
/// list of result dicts); a failed case is `{"ok": False, "error": class name,
/// "message": ...}` and the others are kept.
#[pyfunction]
#[pyo3(signature = (tire, load, speed, cases, **options))]
pub fn simulate_cases<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    cases: &Bound<'py, PyList>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyList>)> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.rolling()?;
    kw.finish()?;
    let nus = cases
        .iter()
        .map(|c| case_from_dict(c.cast::<PyDict>()?))
        .collect::<PyResult<Vec<_>>>()?;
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
            Ok(sim) => list.append(simulation_dict(py, sim)?)?,
            Err(e) => {
                let err = error::to_pyerr(e.clone());
                let out = Out::new(py);
                out.set("ok", false)?
                    .set("error", err.get_type(py).name()?)?
                    .set("kind", e.kind())?
                    .set("parameter", e.parameter())?
                    .set("message", e.to_string())?
                    .set("exception", err.value(py))?;
                list.append(out.into_dict())?;
            }
        }
    }
    Ok((setup_dict(py, &setup)?.into_dict(), list))
}
