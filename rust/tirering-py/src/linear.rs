//! Fast-solver bindings: the per-process cache of linear models and the linear
//! (frequency-domain) response of one case.

use std::sync::{Arc, Mutex, OnceLock};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Options, detached};
use crate::results::{LinearResponse, NonUniformity};
use crate::tire::tire_from_py;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::LinearModel;
use tirering_core::rolling::Setup;

type ModelKey = (Vec<u64>, u64, u64, usize, [u64; 7]);

/// The cache's entries, least recently used first.
type Entries = Vec<(ModelKey, Arc<LinearModel>)>;

/// Most linear models kept per process (each a few kB of sensitivities plus its
/// setup's cost to rebuild, ~0.3-1 s): enough for a study's speeds times a handful
/// of tires. The least recently used model is dropped first.
pub const MODEL_CACHE_SIZE: usize = 64;

/// Linear models per (tire, load, speed, harmonics, options), least recently used
/// first, so that every batch of a study (and every Dask task on a worker) builds
/// them once.
fn model_cache() -> &'static Mutex<Entries> {
    static CACHE: OnceLock<Mutex<Entries>> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(Vec::new()))
}

/// Look `key` up and mark it most recently used.
fn cache_get(cache: &mut Entries, key: &ModelKey) -> Option<Arc<LinearModel>> {
    let i = cache.iter().position(|(k, _)| k == key)?;
    let entry = cache.remove(i);
    let model = entry.1.clone();
    cache.push(entry);
    Some(model)
}

/// Insert as most recently used, dropping the least recently used beyond the size.
fn cache_put(cache: &mut Entries, key: ModelKey, model: Arc<LinearModel>) {
    cache.retain(|(k, _)| *k != key);
    cache.push((key, model));
    if cache.len() > MODEL_CACHE_SIZE {
        let excess = cache.len() - MODEL_CACHE_SIZE;
        cache.drain(..excess);
    }
}

/// Number of models in the per-process cache (for the tests of its bound).
#[pyfunction]
pub fn _model_cache_len() -> usize {
    model_cache().lock().map_or(0, |c| c.len())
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
    let lock = || {
        model_cache()
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    };
    let mut found: Vec<Option<Arc<LinearModel>>> = {
        let mut cache = lock();
        speeds
            .iter()
            .map(|v| cache_get(&mut cache, &key(*v)))
            .collect()
    };
    let missing: Vec<f64> = speeds
        .iter()
        .zip(&found)
        .filter(|(_, m)| m.is_none())
        .map(|(v, _)| *v)
        .collect();
    let built: Vec<(f64, tirering_core::Result<LinearModel>)> = missing
        .par_iter()
        .map(|&v| {
            (
                v,
                Setup::new(tire, load, v, opts).and_then(|s| LinearModel::new(&s, n)),
            )
        })
        .collect();
    let mut cache = lock();
    for (v, m) in built {
        let model = Arc::new(m?);
        cache_put(&mut cache, key(v), model.clone());
        for (slot, w) in found.iter_mut().zip(speeds) {
            if slot.is_none() && w.to_bits() == v.to_bits() {
                *slot = Some(model.clone());
            }
        }
    }
    Ok(found.into_iter().flatten().collect())
}

/// Spindle-force harmonics of one case by the linearised frequency-domain model
/// (SPEC-consistent with `simulate_cases`): a `LinearResponse`. `**options` are the contact
/// keywords of `CONTACT_DEFAULTS` and `n_harmonics` of `ROLLING_DEFAULTS`.
#[pyfunction]
#[pyo3(signature = (tire, load, speed, case, **options))]
pub fn linear_response<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speed: f64,
    case: &NonUniformity,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<LinearResponse> {
    let t = tire_from_py(tire)?;
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    let n_harmonics = kw.n_harmonics()?;
    kw.finish()?;
    let nu = case.to_core();
    let r = detached(py, || -> tirering_core::Result<_> {
        t.validate()?;
        tirering_core::error::size_in(
            "n_harmonics",
            n_harmonics,
            1,
            tirering_core::limits::MAX_HARMONICS,
        )?;
        if !(speed.is_finite() && speed > 0.0) {
            return Err(tirering_core::Error::invalid(
                "speed",
                speed,
                "finite and > 0 m/s",
            ));
        }
        let models = linear_models(&t, load, &[speed], n_harmonics, &opts)?;
        models[0].response(&nu)
    })?;
    Ok(LinearResponse::from_core(py, &r))
}
