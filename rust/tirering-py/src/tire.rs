//! Tire bindings: reading a `tirering.Tire` into the core type, validation, the
//! paper's tire.

use std::collections::HashMap;

use pyo3::prelude::*;

use crate::error::IntoPyResult;
use tirering_core::Tire;

/// Read a `tirering.Tire` (or any object with the same float attributes) into the
/// core type, field by field from the core's one field table.
pub fn tire_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Tire> {
    let mut t = Tire::paper_205_55r16();
    for spec in Tire::FIELDS {
        let value = obj.getattr(spec.name)?.extract::<f64>()?;
        t.set(spec.name, value).py()?;
    }
    Ok(t)
}

/// The field table `(name, doc, unit, may_be_zero)` of the core, in order.
pub fn field_table() -> Vec<(&'static str, &'static str, &'static str, bool)> {
    Tire::FIELDS
        .iter()
        .map(|f| (f.name, f.doc, f.unit, f.may_be_zero))
        .collect()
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
