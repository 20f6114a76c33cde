//! `tirering._tirering`: thin pyo3 bindings of `tirering-core`.
//!
//! Each function extracts its inputs, releases the GIL around the Rust work
//! (`py.detach`) and returns numpy arrays or the typed result pyclasses of
//! [`results`] (frozen, typed getters); the public Python API in `python/tirering/`
//! shapes them into dataclasses and DataFrames. Errors go through
//! [`error::to_pyerr`] only.
//!
//! One file per domain: [`tire`], [`modal`], [`contact`], [`rolling`], [`linear`]
//! (the fast solver and its model cache), [`montecarlo`]; [`results`] the typed
//! case and results, [`convert`] the option readers and array helpers and [`error`] the one error map.

mod contact;
mod convert;
mod error;
mod linear;
mod modal;
mod montecarlo;
mod results;
mod rolling;
mod tire;

use pyo3::prelude::*;

use error::{ConvergenceError, ParameterError};

/// The compiled core of tirering.
#[pymodule]
fn _tirering(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add("CORE_ERROR_VARIANTS", error::VARIANTS)?;
    m.add_class::<results::NonUniformity>()?;
    m.add_class::<results::SignalHarmonics>()?;
    m.add_class::<results::ContactSolution>()?;
    m.add_class::<results::StaticSetup>()?;
    m.add_class::<results::Simulation>()?;
    m.add_class::<results::LinearResponse>()?;
    m.add_class::<results::StaticPoint>()?;
    m.add_class::<results::ModalTable>()?;
    m.add_class::<results::WaveTable>()?;
    m.add_class::<results::MonteCarloBatch>()?;
    m.add_function(wrap_pyfunction!(tire::validate_tire, m)?)?;
    m.add_function(wrap_pyfunction!(tire::paper_tire, m)?)?;
    m.add_function(wrap_pyfunction!(modal::modal_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(modal::wave_frequencies, m)?)?;
    m.add_function(wrap_pyfunction!(modal::modal_block, m)?)?;
    m.add_function(wrap_pyfunction!(modal::flexibility_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(contact::solve_contact, m)?)?;
    m.add_function(wrap_pyfunction!(contact::tread_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(contact::min_drum_radius, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::fourier_from_samples, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::rolling_setup, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::static_points, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::simulate_cases, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::montecarlo_batch, m)?)?;
    m.add_function(wrap_pyfunction!(linear::linear_response, m)?)?;
    m.add_function(wrap_pyfunction!(error::_raise_core_error, m)?)?;
    m.add_function(wrap_pyfunction!(linear::_model_cache_len, m)?)?;
    m.add("MODEL_CACHE_SIZE", linear::MODEL_CACHE_SIZE)?;
    m.add("TIRE_FIELDS", tire::field_table())?;
    m.add("CONTACT_DEFAULTS", convert::contact_defaults(py)?)?;
    m.add("ROLLING_DEFAULTS", convert::rolling_defaults(py)?)?;
    m.add("LIMITS", convert::limits(py)?)?;
    Ok(())
}
