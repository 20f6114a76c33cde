//! Tire bindings: reading a `tirering.Tire` into the core type, validation, the
//! paper's tire.

use std::collections::HashMap;

use pyo3::prelude::*;

use crate::error::IntoPyResult;
use tirering_core::Tire;

/// Read a `tirering.Tire` (or any object with the same float attributes) into the core type.
pub fn tire_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Tire> {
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
pub fn validate_tire(tire: &Bound<'_, PyAny>) -> PyResult<()> {
    tire_from_py(tire)?.validate().py()
}

/// The paper's 205/55R16 tire as a dict of SPEC §2 field names to values.
#[pyfunction]
pub fn paper_tire() -> HashMap<&'static str, f64> {
    Tire::paper_205_55r16().fields().into_iter().collect()
}
