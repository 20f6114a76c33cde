//! Contact binding: the standalone flat-road contact solve.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::Out;
use crate::error::{IntoPyResult, ParameterError};
use crate::tire::tire_from_py;
use tirering_core::contact::{self, ContactOptions, Control, Method, RollingRadius, Speed};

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
pub fn solve_contact<'py>(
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
    let out = Out::new(py);
    out.array("phi", s.phi)?
        .array("u_b", s.u_b)?
        .array("v_b", s.v_b)?
        .array("beta", s.beta)?
        .array("u_s", s.u_s)?
        .array("v_s", s.v_s)?
        .array("f_n", s.f_n)?
        .array("f_t", s.f_t)?
        .array("line_load", s.line_load)?
        .array("active", s.active)?
        .scalars(&[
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
        ])?
        .set("iterations", s.iterations)?
        .set("total_iterations", s.total_iterations)?;
    Ok(out.into_dict())
}
