//! Monte-Carlo binding: a study from its dict of distribution tuples, and one batch
//! of samples evaluated by the linear model or by time stepping.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{Options, detached};
use crate::error::{IntoPyResult, to_pyerr};
use crate::linear::linear_models;
use crate::results::MonteCarloBatch;
use crate::tire::tire_from_py;
use tirering_core::Error;
use tirering_core::linear::Expansion;
use tirering_core::montecarlo::{self, Dist, HarmonicSpec, Study};
use tirering_core::rolling::{RollingOptions, Setup};

fn dist_from(obj: &Bound<'_, PyAny>) -> PyResult<Dist> {
    let (kind, a, b): (String, f64, f64) = obj.extract()?;
    Ok(match kind.as_str() {
        "constant" => Dist::Constant(a),
        "normal" => Dist::Normal { mean: a, sd: b },
        "uniform" => Dist::Uniform { lo: a, hi: b },
        "rayleigh" => Dist::Rayleigh { scale: a },
        "lognormal" => Dist::LogNormal { mu: a, sigma: b },
        other => {
            return Err(to_pyerr(Error::choice(
                "distribution",
                other,
                "'constant', 'normal', 'uniform', 'rayleigh' or 'lognormal'",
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
/// Returns a `MonteCarloBatch`: index, inputs (n x m), input_names, and per speed s
/// fz_pp[s], fx_pp[s] (n x K, harmonic peak-to-peak), fz_total_pp[s], fx_total_pp[s]
/// (n), error[s] (str or None per sample) and, for the failed samples, the structured
/// reason: error_kind[s] (core variant name) and error_parameter[s] (the parameter
/// at fault, where there is one).
/// `**options` are the contact keywords of `CONTACT_DEFAULTS` and `n_harmonics` of
/// `ROLLING_DEFAULTS`.
#[pyfunction]
#[pyo3(signature = (tire, load, speeds, study, seed, start, stop, *, threads=None,
    method="linear", **options))]
#[allow(clippy::too_many_arguments)]
pub fn montecarlo_batch<'py>(
    py: Python<'py>,
    tire: &Bound<'py, PyAny>,
    load: f64,
    speeds: Vec<f64>,
    study: &Bound<'py, PyDict>,
    seed: u64,
    start: u64,
    stop: u64,
    threads: Option<usize>,
    method: &str,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<MonteCarloBatch> {
    let kw = Options::new(py, options)?;
    let opts = kw.contact()?;
    let n_harmonics = kw.n_harmonics()?;
    kw.finish()?;
    let t = tire_from_py(tire)?;
    let st = study_from(study)?;
    let (time_stepping, first_order) = match method {
        "linear" => (false, false),
        "first_order" => (false, true),
        "time" => (true, false),
        other => {
            return Err(to_pyerr(Error::choice(
                "method",
                other,
                "'linear', 'first_order' or 'time'",
            )));
        }
    };
    montecarlo::check_batch(start, stop, &speeds, threads).py()?;
    let run = || -> tirering_core::Result<(Vec<String>, Vec<montecarlo::SampleResult>)> {
        t.validate()?;
        st.validate(n_harmonics)?;
        if time_stepping {
            if !st.tire_scatter.is_empty() {
                return Err(Error::choice(
                    "method",
                    "time",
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
        if !st.tire_scatter.is_empty() && first_order {
            let fields: Vec<String> = st.tire_scatter.iter().map(|(n, _)| n.clone()).collect();
            let expansions = speeds
                .iter()
                .map(|&v| Expansion::new(&t, load, v, n_harmonics, &fields, &opts))
                .collect::<tirering_core::Result<Vec<_>>>()?;
            return Ok((
                st.input_names(),
                montecarlo::run_batch_scatter_first_order(&st, &expansions, seed, start, stop),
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
    let (names, results) = detached(py, || -> tirering_core::Result<_> {
        let out = match threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::invalid("threads", n as f64, e.to_string()))?
                .install(run),
            None => run(),
        }?;
        tirering_core::interrupt::check()?;
        Ok(out)
    })?;
    MonteCarloBatch::from_core(py, names, &results, speeds.len(), n_harmonics)
}
