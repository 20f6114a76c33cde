//! Contact binding: the standalone flat-road contact solve.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Options, detached};
use crate::error::{IntoPyResult, to_pyerr};
use crate::results::ContactSolution;
use crate::tire::tire_from_py;
use nalgebra::Vector3;
use tirering_core::Error;
use tirering_core::contact::{self, ContactOptions, Control, Road, RollingRadius, Speed};
use tirering_core::machine::Machine;

/// Solve the contact of the standalone ring (rim fixed, modes n >= 0) with the flat
/// road or a drum.
///
/// Exactly one of `load` (N) and `loaded_radius` (m); at most one of `omega` (rad/s)
/// and `speed` (m/s, omega = V/R_e as a fixed point). `effective_radius` prescribes
/// R_e instead of solving it. `**options` are the contact keywords of
/// `CONTACT_DEFAULTS` (a keyword set to None keeps its default). Returns a
/// `ContactSolution`.
#[pyfunction]
#[pyo3(signature = (tire, *, load=None, loaded_radius=None, omega=None, speed=None,
    effective_radius=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn solve_contact<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: Option<f64>,
    loaded_radius: Option<f64>,
    omega: Option<f64>,
    speed: Option<f64>,
    effective_radius: Option<f64>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<ContactSolution> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    kw.finish()?;
    let control = match (load, loaded_radius) {
        (Some(l), None) => Control::Load(l),
        (None, Some(r)) => Control::LoadedRadius(r),
        (l, r) => {
            return Err(to_pyerr(Error::choice(
                "load",
                if l.is_some() && r.is_some() {
                    "both `load` and `loaded_radius`"
                } else {
                    "neither `load` nor `loaded_radius`"
                },
                "exactly one of `load` (N) and `loaded_radius` (m)",
            )));
        }
    };
    let speed = match (omega, speed) {
        (Some(w), None) => Speed::Omega(w),
        (None, Some(v)) => Speed::Linear(v),
        (None, None) => Speed::Omega(0.0),
        _ => {
            return Err(to_pyerr(Error::choice(
                "speed",
                "both `omega` and `speed`",
                "at most one of `omega` (rad/s) and `speed` (m/s)",
            )));
        }
    };
    let rolling = effective_radius.map_or(RollingRadius::Solve, RollingRadius::Given);
    let s = detached(py, || {
        contact::solve_contact(&t, control, rolling, speed, &opts)
    })?;
    Ok(ContactSolution::from_core(py, s))
}

/// Type of a pair of numpy vectors.
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The tread law alone (SPEC §4, §10): tread height `u_s` and tip shear `v_s` at the
/// angles `phi` for tips stuck to the road (`drum_radius` None) or the drum at
/// `loaded_radius` below the ring centre with rolling radius `effective_radius`, for
/// ring displacements `u_b`, `v_b`, `beta` (zero if not given). Of the contact
/// keywords (`**options`) only `drum_radius` and `window` (which bounds the drum
/// radius) are read.
#[pyfunction]
#[pyo3(signature = (tire, phi, loaded_radius, effective_radius, *, u_b=None, v_b=None,
    beta=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn tread_kinematics<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    phi: PyReadonlyArray1<'py, f64>,
    loaded_radius: f64,
    effective_radius: f64,
    u_b: Option<PyReadonlyArray1<'py, f64>>,
    v_b: Option<PyReadonlyArray1<'py, f64>>,
    beta: Option<PyReadonlyArray1<'py, f64>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<ArrayPair<'py>> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact_only(&["drum_radius", "window"])?;
    kw.finish()?;
    let (window, drum_radius) = (opts.window, opts.machine.drum_radius);
    let phi = phi.as_slice()?;
    let n = phi.len();
    let column = |a: &Option<PyReadonlyArray1<'py, f64>>, name: &str| -> PyResult<Vec<f64>> {
        match a {
            None => Ok(vec![0.0; n]),
            Some(a) => {
                let v = a.as_slice()?.to_vec();
                if v.len() != n {
                    return Err(to_pyerr(Error::invalid(
                        name,
                        v.len() as f64,
                        format!("one value per angle ({n} values)"),
                    )));
                }
                Ok(v)
            }
        }
    };
    let (ub, vb, bt) = (
        column(&u_b, "u_b")?,
        column(&v_b, "v_b")?,
        column(&beta, "beta")?,
    );
    for (name, v) in [
        ("loaded_radius", loaded_radius),
        ("effective_radius", effective_radius),
    ] {
        tirering_core::error::positive(name, v).py()?;
    }
    let m = Machine {
        drum_radius,
        ..Machine::FLAT
    };
    m.validate(&t, window).py()?;
    let road = Road::new(loaded_radius, effective_radius, drum_radius);
    let (us, vs): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|j| {
            let (x, depth) = road.tip(phi[j]);
            let u = Vector3::new(ub[j], vb[j], bt[j]);
            contact::tread_kinematics(phi[j], x, depth, t.r, &u)
        })
        .unzip();
    Ok((us.into_pyarray(py), vs.into_pyarray(py)))
}

/// The smallest drum radius the model accepts for `tire` and the node window
/// half-width `window` (rad; None: the contact default): 2 (R + h0) window / pi (m).
#[pyfunction]
#[pyo3(signature = (tire, window=None))]
pub fn min_drum_radius(tire: &Bound<'_, PyAny>, window: Option<f64>) -> PyResult<f64> {
    let t = tire_from_py(tire)?;
    let window = window.unwrap_or(ContactOptions::default().window);
    Ok(Machine::min_drum_radius(&t, window))
}
