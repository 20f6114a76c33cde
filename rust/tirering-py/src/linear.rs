//! Fast-solver bindings: the per-process cache of linear models and the linear
//! (frequency-domain) response of one case.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Out, contact_options};
use crate::error::IntoPyResult;
use crate::rolling::case_from_dict;
use crate::tire::tire_from_py;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::LinearModel;
use tirering_core::rolling::Setup;

type ModelKey = (Vec<u64>, u64, u64, usize, [u64; 7]);

/// Linear models per (tire, load, speed, harmonics, options), kept for the life of the
/// process so that every batch of a study (and every Dask task on a worker) builds them
/// once.
fn model_cache() -> &'static Mutex<HashMap<ModelKey, Arc<LinearModel>>> {
    static CACHE: OnceLock<Mutex<HashMap<ModelKey, Arc<LinearModel>>>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The linear models at each speed, built (in parallel) where not cached.
pub fn linear_models(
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
        opts.machine.drum_radius.map_or(0, f64::to_bits),
        opts.machine.direction as u64,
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

/// Spindle-force harmonics of one case by the linearised frequency-domain model
/// (SPEC-consistent with `simulate_cases`): returns (setup dict, result dict) with
/// fz/fx/my _mean, _amplitude, _phase and peak_to_peak [fx, fz, my].
#[pyfunction]
#[pyo3(signature = (tire, load, speed, case, *, n_harmonics=10, window=0.4,
    node_spacing=0.002, n_max=100, tread_moment=true, tol=1e-10, max_iterations=50,
    drum_radius=None, direction="forward"))]
#[allow(clippy::too_many_arguments)]
pub fn linear_response<'py>(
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
    drum_radius: Option<f64>,
    direction: &str,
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
        drum_radius,
        direction,
    )?;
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
    let out = Out::new(py);
    for (name, (mean, h)) in [("fz", &r.fz), ("fx", &r.fx), ("my", &r.my)] {
        out.harmonics(name, *mean, h)?;
    }
    out.array("peak_to_peak", r.peak_to_peak.to_vec())?;
    Ok(out.into_dict())
}
