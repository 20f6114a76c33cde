//! Monte-Carlo studies of non-uniformity populations: sampling with per-sample random
//! streams and the batch runner over the linearised model (rayon).
//!
//! Sample i of a study with seed s draws every random input from its own stream,
//! seeded from (s, i) by SplitMix64, in a fixed order; results are therefore
//! bit-identical whatever the thread count, the chunking or the machine.

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::error::{Error, Result, finite};
use crate::linear::LinearModel;
use crate::nonuniformity::{Fourier, NonUniformity, Unbalance};

/// A scalar distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dist {
    /// Always this value.
    Constant(f64),
    /// Normal(mean, sd).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
    /// Uniform on [lo, hi).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound (> lo).
        hi: f64,
    },
    /// Rayleigh(scale): the amplitude of a 2-D normal vector with per-axis sd `scale`.
    Rayleigh {
        /// Scale (>= 0).
        scale: f64,
    },
    /// LogNormal: exp(Normal(mu, sigma)).
    LogNormal {
        /// Mean of the log.
        mu: f64,
        /// Sd of the log (>= 0).
        sigma: f64,
    },
}

impl Dist {
    /// Check the parameters; `name` is reported.
    pub fn validate(&self, name: &str) -> Result<()> {
        let bad = |v: f64, allowed: &str| Err(Error::invalid(name, v, allowed));
        match *self {
            Dist::Constant(v) => finite(name, v),
            Dist::Normal { mean, sd } => {
                finite(name, mean)?;
                if !(sd.is_finite() && sd >= 0.0) {
                    bad(sd, "normal sd finite and >= 0")
                } else {
                    Ok(())
                }
            }
            Dist::Uniform { lo, hi } => {
                finite(name, lo)?;
                if !(hi.is_finite() && hi > lo) {
                    bad(hi, "uniform hi finite and > lo")
                } else {
                    Ok(())
                }
            }
            Dist::Rayleigh { scale } => {
                if !(scale.is_finite() && scale >= 0.0) {
                    bad(scale, "rayleigh scale finite and >= 0")
                } else {
                    Ok(())
                }
            }
            Dist::LogNormal { mu, sigma } => {
                finite(name, mu)?;
                if !(sigma.is_finite() && sigma >= 0.0) {
                    bad(sigma, "lognormal sigma finite and >= 0")
                } else {
                    Ok(())
                }
            }
        }
    }

    /// Draw one value.
    pub fn sample(&self, rng: &mut Stream) -> f64 {
        match *self {
            Dist::Constant(v) => v,
            Dist::Normal { mean, sd } => mean + sd * rng.normal(),
            Dist::Uniform { lo, hi } => lo + (hi - lo) * rng.uniform(),
            Dist::Rayleigh { scale } => scale * (-2.0 * (1.0 - rng.uniform()).ln()).sqrt(),
            Dist::LogNormal { mu, sigma } => (mu + sigma * rng.normal()).exp(),
        }
    }

    /// True if the value is random.
    pub fn is_random(&self) -> bool {
        !matches!(self, Dist::Constant(_))
    }
}

/// A SplitMix64 random stream (fast, statistically sound for this use, reproducible).
#[derive(Debug, Clone)]
pub struct Stream(u64);

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Stream {
    /// The stream of sample `index` under `seed`.
    pub fn new(seed: u64, index: u64) -> Self {
        Stream(mix(mix(seed) ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix(self.0)
    }

    /// Uniform on [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller, one value per call).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// A random circumferential harmonic: amplitude and high-point angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicSpec {
    /// Order k >= 1.
    pub order: usize,
    /// Amplitude (m for run-out, relative for stiffness).
    pub amplitude: Dist,
    /// High-point angle (rad).
    pub angle: Dist,
}

/// The random inputs of a study (tire parameters fixed: one linear model per speed).
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Unbalance mass (kg).
    pub unbalance_mass: Dist,
    /// Unbalance angle (rad).
    pub unbalance_angle: Dist,
    /// Counterbalance the unbalance on the rim.
    pub counterbalance: bool,
    /// Tread run-out harmonics.
    pub runout: Vec<HarmonicSpec>,
    /// Rim run-out harmonics.
    pub rim_runout: Vec<HarmonicSpec>,
    /// Mounting angle on the rim (rad).
    pub mounting_angle: Dist,
    /// Relative tread-stiffness variation harmonics.
    pub stiffness: Vec<HarmonicSpec>,
    /// Tire-parameter scatter: field name and a relative deviation (the field is
    /// multiplied by 1 + draw). Non-empty means one linear model per sample.
    pub tire_scatter: Vec<(String, Dist)>,
}

impl Study {
    /// Validate every distribution and order against the available `n_orders`.
    pub fn validate(&self, n_orders: usize) -> Result<()> {
        crate::error::size_in("n_harmonics", n_orders, 1, crate::limits::MAX_HARMONICS)?;
        self.unbalance_mass.validate("unbalance.mass")?;
        self.unbalance_angle.validate("unbalance.angle")?;
        self.mounting_angle.validate("mounting_angle")?;
        for (group, list) in [
            ("runout", &self.runout),
            ("rim_runout", &self.rim_runout),
            ("stiffness_variation", &self.stiffness),
        ] {
            for h in list {
                if h.order == 0 || h.order > n_orders {
                    return Err(Error::invalid(
                        &format!("{group}.order"),
                        h.order as f64,
                        format!("1 <= order <= {n_orders} (the harmonics computed)"),
                    ));
                }
                h.amplitude.validate(&format!("{group}.amplitude"))?;
                h.angle.validate(&format!("{group}.angle"))?;
            }
        }
        for (name, d) in &self.tire_scatter {
            if crate::params::Tire::paper_205_55r16().get(name).is_none() {
                return Err(Error::invalid(
                    &format!("tire_scatter.{name}"),
                    0.0,
                    "the name of a Tire field",
                ));
            }
            d.validate(&format!("tire_scatter.{name}"))?;
        }
        Ok(())
    }

    /// Names of the drawn inputs, in the order of [`Study::draw`]'s values.
    pub fn input_names(&self) -> Vec<String> {
        let mut v = vec![
            "unbalance_mass".to_string(),
            "unbalance_angle".to_string(),
            "mounting_angle".to_string(),
        ];
        for (group, list) in [
            ("runout", &self.runout),
            ("rim_runout", &self.rim_runout),
            ("stiffness_variation", &self.stiffness),
        ] {
            for h in list {
                v.push(format!("{group}_h{}_amplitude", h.order));
                v.push(format!("{group}_h{}_angle", h.order));
            }
        }
        for (name, _) in &self.tire_scatter {
            v.push(format!("tire_{name}"));
        }
        v
    }

    /// Draw sample `index` under `seed`: the non-uniformities and the drawn values
    /// (tire-scatter factors come last, so they do not change the other draws).
    pub fn draw(&self, seed: u64, index: u64) -> (NonUniformity, Vec<f64>) {
        let mut rng = Stream::new(seed, index);
        let mass = self.unbalance_mass.sample(&mut rng);
        let angle = self.unbalance_angle.sample(&mut rng);
        let mount = self.mounting_angle.sample(&mut rng);
        let mut values = vec![mass, angle, mount];
        let series = |list: &Vec<HarmonicSpec>, rng: &mut Stream, values: &mut Vec<f64>| {
            let mut f = Fourier::zero();
            for h in list {
                let a = h.amplitude.sample(rng);
                let t = h.angle.sample(rng);
                values.push(a);
                values.push(t);
                f = f.add(&Fourier::harmonic(h.order, a, t));
            }
            f
        };
        let runout = series(&self.runout, &mut rng, &mut values);
        let rim = series(&self.rim_runout, &mut rng, &mut values);
        let stiffness = series(&self.stiffness, &mut rng, &mut values);
        for (_, d) in &self.tire_scatter {
            values.push(d.sample(&mut rng));
        }
        let nu = NonUniformity {
            runout,
            rim_runout: rim,
            mounting_angle: mount,
            stiffness,
            unbalance: Some(Unbalance {
                mass,
                angle,
                radius: None,
                ..Unbalance::default()
            }),
            counterbalance: self.counterbalance.into(),
            ..NonUniformity::default()
        };
        (nu, values)
    }
}

/// One sample's outputs at one speed: peak-to-peak of harmonics 1..=K and overall
/// peak-to-peak of Fz and Fx (N).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleOutput {
    /// `2 A_k` of Fz, k = 1..=K.
    pub fz_pp: Vec<f64>,
    /// `2 A_k` of Fx.
    pub fx_pp: Vec<f64>,
    /// Overall peak-to-peak of Fz over a revolution.
    pub fz_total_pp: f64,
    /// Overall peak-to-peak of Fx.
    pub fx_total_pp: f64,
}

/// One sample: its drawn inputs and, per speed, its outputs or the reason it failed.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleResult {
    /// Sample index.
    pub index: u64,
    /// Drawn input values ([`Study::input_names`]).
    pub inputs: Vec<f64>,
    /// Per speed.
    pub outputs: Vec<Result<SampleOutput>>,
}

impl SampleOutput {
    /// From the harmonics of Fz and Fx and the overall peak-to-peak `[fx, fz, my]`.
    fn new(
        fz: &[crate::uniformity::Harmonic],
        fx: &[crate::uniformity::Harmonic],
        pp: [f64; 3],
    ) -> Self {
        SampleOutput {
            fz_pp: fz.iter().map(|h| h.peak_to_peak()).collect(),
            fx_pp: fx.iter().map(|h| h.peak_to_peak()).collect(),
            fz_total_pp: pp[1],
            fx_total_pp: pp[0],
        }
    }
}

fn output(m: &LinearModel, nu: &NonUniformity) -> Result<SampleOutput> {
    m.response(nu)
        .map(|r| SampleOutput::new(&r.fz.1, &r.fx.1, r.peak_to_peak))
}

/// Check the sizes of one batch (SPEC §8) before anything is allocated: samples
/// `start..stop` (at most [`crate::limits::MAX_BATCH_SAMPLES`]), 1 to
/// [`crate::limits::MAX_SPEEDS`] speeds, each finite and > 0 m/s, and a thread count
/// (when given) of 1 to [`crate::limits::MAX_THREADS`].
pub fn check_batch(start: u64, stop: u64, speeds: &[f64], threads: Option<usize>) -> Result<()> {
    use crate::limits::{MAX_BATCH_SAMPLES, MAX_SPEEDS, MAX_THREADS};
    if stop < start || stop - start > MAX_BATCH_SAMPLES {
        return Err(Error::invalid(
            "stop",
            stop as f64,
            format!("start = {start} <= stop <= start + {MAX_BATCH_SAMPLES}"),
        ));
    }
    crate::error::size_in("speeds", speeds.len(), 1, MAX_SPEEDS)?;
    for &v in speeds {
        crate::error::positive("speeds", v)?;
    }
    if let Some(n) = threads {
        crate::error::size_in("threads", n, 1, MAX_THREADS)?;
    }
    Ok(())
}

/// The one sample loop of every runner: draw sample i of `start..stop` from its own
/// stream and evaluate it at every speed with `eval`, in parallel (rayon).
fn map_samples<F>(
    study: &Study,
    seed: u64,
    (start, stop): (u64, u64),
    speeds: usize,
    eval: F,
) -> Vec<SampleResult>
where
    F: Fn(&NonUniformity, &[f64]) -> Vec<Result<SampleOutput>> + Sync,
{
    (start..stop)
        .into_par_iter()
        .map(|index| {
            let (nu, inputs) = study.draw(seed, index);
            // Ctrl-C: the samples not yet evaluated fail as interrupted (the binding
            // then raises KeyboardInterrupt for the whole batch).
            let outputs = match crate::interrupt::check() {
                Ok(()) => eval(&nu, &inputs),
                Err(e) => vec![Err(e); speeds],
            };
            SampleResult {
                index,
                inputs,
                outputs,
            }
        })
        .collect()
}

/// Evaluate samples `start..stop` on the linear models (one per speed, tire fixed), in
/// parallel over samples on the current rayon pool.
pub fn run_batch<M>(
    study: &Study,
    models: &[M],
    seed: u64,
    start: u64,
    stop: u64,
) -> Vec<SampleResult>
where
    M: std::ops::Deref<Target = LinearModel> + Sync,
{
    map_samples(study, seed, (start, stop), models.len(), |nu, _| {
        models.iter().map(|m| output(m, nu)).collect()
    })
}

/// Evaluate samples `start..stop` by time stepping (one coupled setup per speed, tire
/// fixed): slow, for checks of the fast solver on a study's own population.
pub fn run_batch_time(
    study: &Study,
    setups: &[crate::rolling::Setup],
    opts: &crate::rolling::RollingOptions,
    seed: u64,
    start: u64,
    stop: u64,
) -> Vec<SampleResult> {
    map_samples(study, seed, (start, stop), setups.len(), |nu, _| {
        setups
            .iter()
            .map(|s| {
                crate::rolling::simulate(s, nu, opts).map(|r| {
                    SampleOutput::new(&r.fz_harmonics.1, &r.fx_harmonics.1, r.peak_to_peak)
                })
            })
            .collect()
    })
}

/// Evaluate samples with tire-parameter scatter: each sample's tire gets its own
/// coupled setup and linear model at every speed (m/s); a tire that cannot be set up
/// fails that sample only.
#[allow(clippy::too_many_arguments)]
pub fn run_batch_scatter(
    study: &Study,
    base: &crate::params::Tire,
    load: f64,
    speeds: &[f64],
    n_orders: usize,
    opts: &crate::contact::ContactOptions,
    seed: u64,
    start: u64,
    stop: u64,
) -> Vec<SampleResult> {
    map_samples(study, seed, (start, stop), speeds.len(), |nu, inputs| {
        let k = inputs.len() - study.tire_scatter.len();
        let mut tire = *base;
        let mut bad = None;
        for ((name, _), f) in study.tire_scatter.iter().zip(&inputs[k..]) {
            // Study::validate accepted only Tire field names.
            let set = match base.get(name) {
                Some(v) => tire.set(name, v * (1.0 + f)),
                None => Err(Error::invalid(
                    &format!("tire_scatter.{name}"),
                    0.0,
                    "the name of a Tire field",
                )),
            };
            if let Err(e) = set.and_then(|_| tire.validate()) {
                bad.get_or_insert(e);
            }
        }
        speeds
            .iter()
            .map(|&v| {
                if let Some(e) = &bad {
                    return Err(e.clone());
                }
                let model = crate::setup::Setup::new(&tire, load, v, opts)
                    .and_then(|s| LinearModel::new(&s, n_orders))?;
                output(&model, nu)
            })
            .collect()
    })
}

/// Evaluate samples with tire-parameter scatter on first-order expansions of the
/// linear model in the scattered fields (one [`crate::linear::Expansion`] per speed,
/// over `study.tire_scatter`'s fields in their order): the opt-in fast path.
pub fn run_batch_scatter_first_order(
    study: &Study,
    expansions: &[crate::linear::Expansion],
    seed: u64,
    start: u64,
    stop: u64,
) -> Vec<SampleResult> {
    map_samples(
        study,
        seed,
        (start, stop),
        expansions.len(),
        |nu, inputs| {
            let k = inputs.len() - study.tire_scatter.len();
            expansions
                .iter()
                .map(|e| {
                    let model = e.model(&inputs[k..])?;
                    output(&model, nu)
                })
                .collect()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f64> = (0..5).map(|_| Stream::new(7, 3).uniform()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        let mut s = Stream::new(7, 3);
        let mut t = Stream::new(7, 4);
        assert_ne!(s.next_u64(), t.next_u64());
    }

    #[test]
    fn normal_and_rayleigh_moments() {
        let mut r = Stream::new(1, 0);
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
        let d = Dist::Rayleigh { scale: 2.0 };
        let y: Vec<f64> = (0..n).map(|_| d.sample(&mut r)).collect();
        let m = y.iter().sum::<f64>() / n as f64;
        assert!((m - 2.0 * (PI / 2.0).sqrt()).abs() < 0.02, "{m}");
    }
}
