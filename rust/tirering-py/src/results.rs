//! The typed seam: the core's non-uniformity case and its results as frozen
//! pyclasses with typed getters (`get_all`; numpy arrays for array data, built once),
//! described in `python/tirering/_tirering.pyi` and checked by stubtest.
//!
//! Each class is built from its core struct in one `from_core` function; adding an
//! output is one field here, its line in `from_core` and its line in the `.pyi`
//! (docs/architecture.md, "Adding a field or option").

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

use tirering_core::contact::ContactSolution as CoreContact;
use tirering_core::linear::LinearResponse as CoreLinear;
use tirering_core::modal::{ModalCoefficients, WaveFrequencies};
use tirering_core::montecarlo::SampleResult;
use tirering_core::nonuniformity::{Fourier, NonUniformity as CoreCase, Unbalance};
use tirering_core::rolling::{Setup, Simulation as CoreSimulation};
use tirering_core::static_sweep::StaticPoint as CorePoint;
use tirering_core::uniformity::Harmonic;

use crate::convert::{matrix, matrix3};

/// A 1-D numpy array owned by a pyclass field.
type Array<T> = Py<PyArray1<T>>;

fn array<T: numpy::Element>(py: Python<'_>, v: Vec<T>) -> Array<T> {
    v.into_pyarray(py).unbind()
}

/// One non-uniformity case (SPEC §5) as the core reads it: Fourier coefficients of the
/// tread run-out, the rim run-out (at `mounting_angle`, rad) and the tread-stiffness
/// variation, the unbalance (`unbalance_mass` kg at `unbalance_angle` rad and
/// `unbalance_radius` m, None: the rim radius) and its counterweight. Built by
/// `tirering.Case`; bounds are the core's, checked when a solver reads it.
#[pyclass(frozen, get_all, module = "tirering._tirering")]
#[derive(Clone)]
pub struct NonUniformity {
    /// Tread run-out cosine coefficients (m), order 0.. .
    pub runout_cos: Vec<f64>,
    /// Tread run-out sine coefficients (m).
    pub runout_sin: Vec<f64>,
    /// Rim run-out cosine coefficients (m).
    pub rim_runout_cos: Vec<f64>,
    /// Rim run-out sine coefficients (m).
    pub rim_runout_sin: Vec<f64>,
    /// Rim angle at tire material angle 0 (rad).
    pub mounting_angle: f64,
    /// Relative tread-stiffness variation cosine coefficients.
    pub stiffness_cos: Vec<f64>,
    /// Relative tread-stiffness variation sine coefficients.
    pub stiffness_sin: Vec<f64>,
    /// Unbalance mass (kg; 0 with no `unbalance_radius`: no unbalance).
    pub unbalance_mass: f64,
    /// Material angle of the unbalance (rad).
    pub unbalance_angle: f64,
    /// Radius of the unbalance (m), None: the rim radius R_c.
    pub unbalance_radius: Option<f64>,
    /// A rim counterweight opposite the unbalance.
    pub counterbalance: bool,
}

#[pymethods]
impl NonUniformity {
    #[new]
    #[pyo3(signature = (*, runout_cos=vec![], runout_sin=vec![], rim_runout_cos=vec![],
        rim_runout_sin=vec![], mounting_angle=0.0, stiffness_cos=vec![], stiffness_sin=vec![],
        unbalance_mass=0.0, unbalance_angle=0.0, unbalance_radius=None, counterbalance=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        runout_cos: Vec<f64>,
        runout_sin: Vec<f64>,
        rim_runout_cos: Vec<f64>,
        rim_runout_sin: Vec<f64>,
        mounting_angle: f64,
        stiffness_cos: Vec<f64>,
        stiffness_sin: Vec<f64>,
        unbalance_mass: f64,
        unbalance_angle: f64,
        unbalance_radius: Option<f64>,
        counterbalance: bool,
    ) -> Self {
        NonUniformity {
            runout_cos,
            runout_sin,
            rim_runout_cos,
            rim_runout_sin,
            mounting_angle,
            stiffness_cos,
            stiffness_sin,
            unbalance_mass,
            unbalance_angle,
            unbalance_radius,
            counterbalance,
        }
    }
}

fn series(cos: &[f64], sin: &[f64]) -> Fourier {
    let mut s = sin.to_vec();
    s.resize(cos.len(), 0.0);
    Fourier {
        cos: cos.to_vec(),
        sin: s,
    }
}

impl NonUniformity {
    /// The core's case.
    pub fn to_core(&self) -> CoreCase {
        // a zero mass at the rim radius is no unbalance; anything else (also a bad
        // mass) goes to the core, which checks it
        let mass = self.unbalance_mass;
        let unbalance = (mass != 0.0 || self.unbalance_radius.is_some()).then_some(Unbalance {
            mass,
            angle: self.unbalance_angle,
            radius: self.unbalance_radius,
            lateral_offset: 0.0,
        });
        CoreCase {
            runout: series(&self.runout_cos, &self.runout_sin),
            rim_runout: series(&self.rim_runout_cos, &self.rim_runout_sin),
            mounting_angle: self.mounting_angle,
            stiffness: series(&self.stiffness_cos, &self.stiffness_sin),
            unbalance,
            counterbalance: self.counterbalance.into(),
            lateral: Default::default(),
        }
    }
}

/// Mean, harmonics 1..K and overall peak-to-peak of one spindle-force signal
/// (F = mean + sum_k amplitude_k cos(k psi - phase_k)).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct SignalHarmonics {
    /// Mean over the analysed revolutions (N or N m).
    pub mean: f64,
    /// A_k >= 0, k = 1..K.
    pub amplitude: Array<f64>,
    /// p_k in [0, 2 pi) (rad).
    pub phase: Array<f64>,
    /// max - min over the analysed revolutions.
    pub peak_to_peak: f64,
}

impl SignalHarmonics {
    fn new(py: Python<'_>, (mean, h): &(f64, Vec<Harmonic>), peak_to_peak: f64) -> Py<Self> {
        let s = SignalHarmonics {
            mean: *mean,
            amplitude: array(py, h.iter().map(|x| x.amplitude).collect()),
            phase: array(py, h.iter().map(|x| x.phase).collect()),
            peak_to_peak,
        };
        // a frozen pyclass of plain data: allocation is the only failure, as for any object
        Py::new(py, s).expect("allocating SignalHarmonics")
    }
}

/// A converged contact solution of the standalone ring (`solve_contact`).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct ContactSolution {
    pub phi: Array<f64>,
    pub u_b: Array<f64>,
    pub v_b: Array<f64>,
    pub beta: Array<f64>,
    pub u_s: Array<f64>,
    pub v_s: Array<f64>,
    pub f_n: Array<f64>,
    pub f_t: Array<f64>,
    pub line_load: Array<f64>,
    pub active: Array<bool>,
    pub ds: f64,
    pub fz: f64,
    pub fx: f64,
    pub my: f64,
    pub omega: f64,
    pub loaded_radius: f64,
    pub effective_radius: f64,
    pub deflection: f64,
    pub contact_length: f64,
    pub phi_entry: f64,
    pub phi_exit: f64,
    pub entry_shear: f64,
    pub residual: f64,
    pub drum_radius: Option<f64>,
    pub direction: String,
    pub iterations: usize,
    pub total_iterations: usize,
}

impl ContactSolution {
    /// The pyclass of a core solution (arrays moved, not copied).
    pub fn from_core(py: Python<'_>, s: CoreContact) -> Self {
        ContactSolution {
            phi: array(py, s.phi),
            u_b: array(py, s.u_b),
            v_b: array(py, s.v_b),
            beta: array(py, s.beta),
            u_s: array(py, s.u_s),
            v_s: array(py, s.v_s),
            f_n: array(py, s.f_n),
            f_t: array(py, s.f_t),
            line_load: array(py, s.line_load),
            active: array(py, s.active),
            ds: s.ds,
            fz: s.fz,
            fx: s.fx,
            my: s.my,
            omega: s.omega,
            loaded_radius: s.loaded_radius,
            effective_radius: s.effective_radius,
            deflection: s.deflection,
            contact_length: s.contact_length,
            phi_entry: s.phi_entry,
            phi_exit: s.phi_exit,
            entry_shear: s.entry_shear,
            residual: s.residual,
            drum_radius: s.drum_radius,
            direction: s.direction.name().to_string(),
            iterations: s.iterations,
            total_iterations: s.total_iterations,
        }
    }
}

/// The coupled static state of the uniform tire on the fixed spindle (SPEC §5 setup).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct StaticSetup {
    pub load: f64,
    /// m/s.
    pub speed: f64,
    pub omega: f64,
    pub loaded_radius: f64,
    pub effective_radius: f64,
    pub contact_length: f64,
    /// [x_b, z_b, theta_b].
    pub q0: Array<f64>,
    pub contact_force: Array<f64>,
    pub jacobian: Py<PyArray2<f64>>,
    pub drum_radius: Option<f64>,
    pub direction: String,
    /// N/m; None when not computed (the setup of a time-stepping call).
    pub tangent_vertical_stiffness: Option<f64>,
    /// Coupled belt frequencies (Hz), ascending; None when not computed.
    pub coupled_frequencies_hz: Option<Array<f64>>,
}

impl StaticSetup {
    /// The pyclass of a core setup, with the optional stiffness and frequencies.
    pub fn from_core(
        py: Python<'_>,
        s: &Setup,
        tangent_vertical_stiffness: Option<f64>,
        coupled_frequencies_hz: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        Ok(StaticSetup {
            load: s.load,
            speed: s.speed,
            omega: s.omega,
            loaded_radius: s.loaded_radius,
            effective_radius: s.effective_radius,
            contact_length: s.solution.contact_length,
            q0: array(py, s.q0.iter().copied().collect()),
            contact_force: array(py, s.contact_force.iter().copied().collect()),
            jacobian: matrix3(py, &s.jacobian)?.unbind(),
            drum_radius: s.prepared.machine.drum_radius,
            direction: s.prepared.machine.direction.name().to_string(),
            tangent_vertical_stiffness,
            coupled_frequencies_hz: coupled_frequencies_hz.map(|v| array(py, v)),
        })
    }
}

/// A steady time-stepping run of one case (`simulate_cases`).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct Simulation {
    pub omega: f64,
    pub dt: f64,
    pub steps_per_rev: usize,
    pub revolutions: usize,
    pub first_analysed: usize,
    pub shooting_jumps: usize,
    pub period: usize,
    pub discarded_revolutions: usize,
    pub highest_mode_hz: f64,
    pub dt_max: f64,
    pub iterations_per_step: f64,
    pub refreshes: usize,
    pub stepping_seconds: f64,
    pub time: Array<f64>,
    pub fx: Array<f64>,
    pub fz: Array<f64>,
    pub my: Array<f64>,
    pub x_b: Array<f64>,
    pub z_b: Array<f64>,
    pub theta_b: Array<f64>,
    pub history_time: Array<f64>,
    pub history_fz: Array<f64>,
    pub history_fx: Array<f64>,
    pub fz_harmonics: Py<SignalHarmonics>,
    pub fx_harmonics: Py<SignalHarmonics>,
    pub my_harmonics: Py<SignalHarmonics>,
}

impl Simulation {
    /// The pyclass of a core run (histories moved into numpy arrays once).
    pub fn from_core(py: Python<'_>, r: CoreSimulation) -> Self {
        let [pp_fx, pp_fz, pp_my] = r.peak_to_peak;
        Simulation {
            omega: r.omega,
            dt: r.dt,
            steps_per_rev: r.steps_per_rev,
            revolutions: r.revolutions,
            first_analysed: r.first_analysed,
            shooting_jumps: r.shooting_jumps,
            period: r.period,
            discarded_revolutions: r.discarded_revolutions,
            highest_mode_hz: r.highest_mode_hz,
            dt_max: r.dt_max,
            iterations_per_step: r.iterations_per_step,
            refreshes: r.refreshes,
            stepping_seconds: r.stepping_seconds,
            fz_harmonics: SignalHarmonics::new(py, &r.fz_harmonics, pp_fz),
            fx_harmonics: SignalHarmonics::new(py, &r.fx_harmonics, pp_fx),
            my_harmonics: SignalHarmonics::new(py, &r.my_harmonics, pp_my),
            time: array(py, r.time),
            fx: array(py, r.fx),
            fz: array(py, r.fz),
            my: array(py, r.my),
            x_b: array(py, r.x_b),
            z_b: array(py, r.z_b),
            theta_b: array(py, r.theta_b),
            history_time: array(py, r.history_time),
            history_fz: array(py, r.history_fz),
            history_fx: array(py, r.history_fx),
        }
    }
}

/// Steady spindle-force harmonics of the linearised model (`linear_response`).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct LinearResponse {
    pub fz_harmonics: Py<SignalHarmonics>,
    pub fx_harmonics: Py<SignalHarmonics>,
    pub my_harmonics: Py<SignalHarmonics>,
}

impl LinearResponse {
    /// The pyclass of a core response.
    pub fn from_core(py: Python<'_>, r: &CoreLinear) -> Self {
        let [pp_fx, pp_fz, pp_my] = r.peak_to_peak;
        LinearResponse {
            fz_harmonics: SignalHarmonics::new(py, &r.fz, pp_fz),
            fx_harmonics: SignalHarmonics::new(py, &r.fx, pp_fx),
            my_harmonics: SignalHarmonics::new(py, &r.my, pp_my),
        }
    }
}

/// A 2-D numpy array owned by a pyclass field.
type Matrix = Py<PyArray2<f64>>;

/// One coupled static state of a `static_points` call (the model side of a fit's
/// spindle targets; core `static_sweep::StaticPoint`).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct StaticPoint {
    /// N.
    pub load: f64,
    /// m/s.
    pub speed: f64,
    pub loaded_radius: f64,
    pub effective_radius: f64,
    pub contact_length: f64,
    /// N/m.
    pub tangent_vertical_stiffness: f64,
    /// Coupled belt frequencies (Hz), ascending.
    pub coupled_frequencies_hz: Array<f64>,
}

impl StaticPoint {
    /// The pyclass of a core static point.
    pub fn from_core(py: Python<'_>, p: &CorePoint) -> Self {
        StaticPoint {
            load: p.load,
            speed: p.speed,
            loaded_radius: p.loaded_radius,
            effective_radius: p.effective_radius,
            contact_length: p.contact_length,
            tangent_vertical_stiffness: p.tangent_vertical_stiffness,
            coupled_frequencies_hz: array(py, p.coupled_frequencies_hz.to_vec()),
        }
    }
}

/// Modal coefficients per unit circumferential length of modes n = 0..=n_max
/// (`modal_coefficients`), one array entry per mode.
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct ModalTable {
    pub n: Array<i64>,
    pub m: Array<f64>,
    pub g: Array<f64>,
    pub c: Array<f64>,
    pub k: Array<f64>,
}

impl ModalTable {
    /// The pyclass of the core's coefficient rows (modes 0, 1, ... in order).
    pub fn from_core(py: Python<'_>, rows: &[ModalCoefficients]) -> Self {
        let col = |f: fn(&ModalCoefficients) -> f64| array(py, rows.iter().map(f).collect());
        ModalTable {
            n: array(py, (0..rows.len()).map(|n| n as i64).collect()),
            m: col(|c| c.m),
            g: col(|c| c.g),
            c: col(|c| c.c),
            k: col(|c| c.k),
        }
    }
}

/// Free-wave angular frequencies (rad/s) of modes n = 0..=n_max (`wave_frequencies`):
/// rotating frame forward / backward and fixed frame forward / backward.
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct WaveTable {
    pub n: Array<i64>,
    pub rot_fwd: Array<f64>,
    pub rot_bwd: Array<f64>,
    pub fix_fwd: Array<f64>,
    pub fix_bwd: Array<f64>,
}

impl WaveTable {
    /// The pyclass of the core's wave rows.
    pub fn from_core(py: Python<'_>, rows: &[WaveFrequencies]) -> Self {
        let col = |f: fn(&WaveFrequencies) -> f64| array(py, rows.iter().map(f).collect());
        WaveTable {
            n: array(py, rows.iter().map(|w| w.n as i64).collect()),
            rot_fwd: col(|w| w.rot_fwd),
            rot_bwd: col(|w| w.rot_bwd),
            fix_fwd: col(|w| w.fix_fwd),
            fix_bwd: col(|w| w.fix_bwd),
        }
    }
}

/// One Monte-Carlo batch (`montecarlo_batch`): the sample indices, the drawn inputs
/// (one row per sample, columns `input_names`) and, per speed (outer list), each
/// sample's peak-to-peak harmonics (rows: samples, columns: orders 1..), overall
/// peak-to-peak and, for a failed sample (NaN outputs), its error message, core
/// error kind and parameter (None for a sample that succeeded).
#[pyclass(frozen, get_all, module = "tirering._tirering")]
pub struct MonteCarloBatch {
    pub index: Array<u64>,
    pub inputs: Matrix,
    pub input_names: Vec<String>,
    pub fz_pp: Vec<Matrix>,
    pub fx_pp: Vec<Matrix>,
    pub fz_total_pp: Vec<Array<f64>>,
    pub fx_total_pp: Vec<Array<f64>>,
    pub error: Vec<Vec<Option<String>>>,
    pub error_kind: Vec<Vec<Option<String>>>,
    pub error_parameter: Vec<Vec<Option<String>>>,
}

impl MonteCarloBatch {
    /// The pyclass of the core's sample results at `n_speeds` speeds with
    /// `n_harmonics` orders each.
    pub fn from_core(
        py: Python<'_>,
        input_names: Vec<String>,
        results: &[SampleResult],
        n_speeds: usize,
        n_harmonics: usize,
    ) -> PyResult<Self> {
        let n = results.len();
        let inputs: Vec<Vec<f64>> = results.iter().map(|r| r.inputs.clone()).collect();
        let mut b = MonteCarloBatch {
            index: array(py, results.iter().map(|r| r.index).collect()),
            inputs: matrix(py, &inputs, input_names.len())?.unbind(),
            input_names,
            fz_pp: Vec::new(),
            fx_pp: Vec::new(),
            fz_total_pp: Vec::new(),
            fx_total_pp: Vec::new(),
            error: Vec::new(),
            error_kind: Vec::new(),
            error_parameter: Vec::new(),
        };
        let k = n_harmonics;
        for s in 0..n_speeds {
            let mut fz = vec![vec![f64::NAN; k]; n];
            let mut fx = vec![vec![f64::NAN; k]; n];
            let mut fzt = vec![f64::NAN; n];
            let mut fxt = vec![f64::NAN; n];
            let mut err = vec![None; n];
            let mut kind = vec![None; n];
            let mut parameter = vec![None; n];
            for (i, r) in results.iter().enumerate() {
                match &r.outputs[s] {
                    Ok(o) => {
                        fz[i].clone_from(&o.fz_pp);
                        fx[i].clone_from(&o.fx_pp);
                        fzt[i] = o.fz_total_pp;
                        fxt[i] = o.fx_total_pp;
                    }
                    Err(e) => {
                        err[i] = Some(e.to_string());
                        kind[i] = Some(e.kind().to_string());
                        parameter[i] = e.parameter().map(str::to_string);
                    }
                }
            }
            b.fz_pp.push(matrix(py, &fz, k)?.unbind());
            b.fx_pp.push(matrix(py, &fx, k)?.unbind());
            b.fz_total_pp.push(array(py, fzt));
            b.fx_total_pp.push(array(py, fxt));
            b.error.push(err);
            b.error_kind.push(kind);
            b.error_parameter.push(parameter);
        }
        Ok(b)
    }
}
