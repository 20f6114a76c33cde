//! The rolling non-uniform tire on a uniformity machine (SPEC §5): the flexible ring's
//! contact (modes n >= 2) coupled "position frozen" to the rigid belt ring on the rim
//! springs, with the spindle held at a fixed height.
//!
//! [`Setup`] (in [`crate::setup`]) holds the coupled static state of the uniform tire
//! at the test speed. [`simulate`] steps the belt with Newmark while every step solves
//! the contact (the [`crate::contact::BandSolver`]) for the frozen belt state, the
//! current run-out and stiffness under each node, and the current unbalance force; it
//! stops once the per-revolution harmonics are steady and analyses whole revolutions
//! of spindle force.
//!
//! Rooms: `stepper` (the time step of a run and one step of the coupled model),
//! `steady` (the steady-state / cycle / stall detector and the analysed window),
//! `shooting` (the periodic start and the shooting-jump policy); this file holds the
//! options, the result and the loop that drives the three.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use crate::contact::ContactOptions;
use crate::error::{Error, Result, size_in};
use crate::limits::{MAX_HARMONICS, MAX_REVOLUTIONS, MAX_STEPS, MIN_DT};
use crate::nonuniformity::NonUniformity;
use crate::rigid_ring::{Newmark, RigidRing, RingState};
pub use crate::setup::Setup;
use crate::uniformity::{Harmonic, harmonics, peak_to_peak};

mod shooting;
mod steady;
mod stepper;

use shooting::{Shooting, periodic_start};
use steady::{Steady, Verdict};
use stepper::{Stepper, Timing};

/// Options of the rolling simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingOptions {
    /// Contact grid, modes and tolerances (the kernel uses modes 2..=n_max).
    pub contact: ContactOptions,
    /// Time step (s); `None`: min(1e-4 s, 1/360 revolution, a tenth of the highest
    /// coupled belt period). Rounded down to a whole number of steps per revolution.
    pub dt: Option<f64>,
    /// Revolutions analysed: the last ones of the run, each of which agrees with the
    /// revolution before it (see `steady_tol`); the run takes 3 revolutions at least.
    pub analyse_revolutions: usize,
    /// A revolution agrees with the one before it when their complex harmonics 1..=10
    /// of Fz, Fx and My / R differ by less than this fraction of its largest harmonic
    /// (plus 1e-8 of the load). Revolutions separated by a shooting jump
    /// ([`Start::Periodic`]) are never compared.
    pub steady_tol: f64,
    /// Give up (ConvergenceError) after this many revolutions.
    pub max_revolutions: usize,
    /// Harmonics reported.
    pub n_harmonics: usize,
    /// Couple the contact (false: the belt on its springs alone, for checks).
    pub with_contact: bool,
    /// Initial belt state of the time stepping.
    pub start: Start,
}

/// Where the time stepping starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// The belt at rest in the static state of the uniform tire.
    Static,
    /// The belt on the periodic motion the linear model predicts (its position and
    /// velocity at t = 0): only the non-linear remainder is left to decay (default).
    /// That remainder is then removed by shooting: after a revolution from `x0 = (q, v)`
    /// to `x1`, while no revolution agrees with its predecessor yet, the run jumps at the
    /// revolution boundary to `x0 + (I - Phi)^-1 (x1 - x0)` (`Phi` the one-revolution
    /// transition of the free linearised belt) when, linearised, the next revolution
    /// would otherwise disagree with this one, the transient the jump removes is not
    /// negligible and at most a fifth of the one the previous jump removed (else
    /// shooting stops for the run), and the analysed window still fits in
    /// `max_revolutions` (docs/model.md, steady state).
    Periodic,
}

impl Default for RollingOptions {
    fn default() -> Self {
        RollingOptions {
            contact: ContactOptions::default(),
            dt: None,
            analyse_revolutions: 2,
            steady_tol: 1e-4,
            max_revolutions: 400,
            n_harmonics: 10,
            with_contact: true,
            start: Start::Periodic,
        }
    }
}

impl RollingOptions {
    /// Validate the options that do not depend on the setup (the stability bound on
    /// `dt` is checked by [`simulate`]).
    pub fn validate(&self) -> Result<()> {
        self.contact.validate()?;
        if let Some(dt) = self.dt
            && !(dt.is_finite() && dt >= MIN_DT)
        {
            return Err(Error::invalid(
                "dt",
                dt,
                format!("finite and >= {MIN_DT:e} s"),
            ));
        }
        size_in("revolutions", self.analyse_revolutions, 1, MAX_REVOLUTIONS)?;
        if !(self.steady_tol.is_finite() && self.steady_tol > 0.0 && self.steady_tol < 1.0) {
            return Err(Error::invalid(
                "steady_tol",
                self.steady_tol,
                "0 < steady_tol < 1",
            ));
        }
        size_in("max_revolutions", self.max_revolutions, 3, MAX_REVOLUTIONS)?;
        size_in("n_harmonics", self.n_harmonics, 1, MAX_HARMONICS)?;
        Ok(())
    }
}

/// Result of one rolling simulation: spindle forces in ISO 8855 axes.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// Spin speed (rad/s).
    pub omega: f64,
    /// Time step used (s).
    pub dt: f64,
    /// Steps per revolution.
    pub steps_per_rev: usize,
    /// Revolutions simulated in all.
    pub revolutions: usize,
    /// First revolution of the analysed window.
    pub first_analysed: usize,
    /// Highest coupled belt-mode frequency (Hz) and the stability bound on dt (s).
    pub highest_mode_hz: f64,
    /// Largest admissible time step (s).
    pub dt_max: f64,
    /// Analysed window: time (s), starting at a whole revolution.
    pub time: Vec<f64>,
    /// Spindle Fx (ISO, forward +) (N).
    pub fx: Vec<f64>,
    /// Spindle Fz (up +) (N).
    pub fz: Vec<f64>,
    /// Spindle My (about +Y) (N m).
    pub my: Vec<f64>,
    /// Belt state over the window (model axes).
    pub x_b: Vec<f64>,
    /// Belt vertical displacement.
    pub z_b: Vec<f64>,
    /// Belt rotation.
    pub theta_b: Vec<f64>,
    /// Whole run: time and spindle Fz, Fx (for transients).
    pub history_time: Vec<f64>,
    /// Whole-run spindle Fz.
    pub history_fz: Vec<f64>,
    /// Whole-run spindle Fx.
    pub history_fx: Vec<f64>,
    /// Harmonics of fz, fx, my over the analysed window, with their means.
    pub fz_harmonics: (f64, Vec<Harmonic>),
    /// Harmonics of fx.
    pub fx_harmonics: (f64, Vec<Harmonic>),
    /// Harmonics of my.
    pub my_harmonics: (f64, Vec<Harmonic>),
    /// Overall peak-to-peak of fz, fx, my over the window.
    pub peak_to_peak: [f64; 3],
    /// Shooting corrections of the periodic start (jumps to the corrected
    /// revolution-boundary state, see [`RollingOptions`]); 0 from the static start.
    pub shooting_jumps: usize,
    /// Revolutions of a first run that stalled after a shooting jump and was thrown
    /// away (0 when none was): this run is the one after it, from the periodic start
    /// without jumps, and `revolutions` counts only it.
    pub discarded_revolutions: usize,
    /// Revolutions in one period of the steady state: 1, or 2-4 for a cycle of a
    /// marginal trailing-edge node (the analysed window is then whole cycles).
    pub period: usize,
    /// Chord iterations per step (mean).
    pub iterations_per_step: f64,
    /// Jacobian factorisations during the run.
    pub refreshes: usize,
    /// Wall time of the time stepping alone (s), setup excluded.
    pub stepping_seconds: f64,
    /// The out-of-plane outputs (SPEC §13); `None` when the case has no lateral
    /// source (the lateral model is then not run).
    pub lateral: Option<LateralSimulation>,
}

/// The out-of-plane outputs of a rolling simulation (SPEC §13), ISO 8855 axes about
/// the wheel centre. Their analysed window is whole revolutions like the in-plane
/// one, and the same window when the lateral signals were steady by then; otherwise
/// the run went on until they were, and the window is the last revolutions of it
/// (harmonics are over the wheel angle of whole revolutions, so they compare).
#[derive(Debug, Clone)]
pub struct LateralSimulation {
    /// Revolutions simulated in all (at least the in-plane `revolutions`).
    pub revolutions: usize,
    /// First revolution of the lateral window.
    pub first_analysed: usize,
    /// Revolutions in one period of the lateral steady state.
    pub period: usize,
    /// Time of the window (s).
    pub time: Vec<f64>,
    /// Spindle lateral force Fy (N, +Y left).
    pub fy: Vec<f64>,
    /// Spindle overturning moment Mx (N m, about +X).
    pub mx: Vec<f64>,
    /// Spindle aligning moment Mz (N m, about +Z).
    pub mz: Vec<f64>,
    /// Belt lateral displacement y_b (m, +Y).
    pub y_b: Vec<f64>,
    /// Belt tilt gamma_b (rad, about +X).
    pub gamma_b: Vec<f64>,
    /// Belt yaw psi_b (rad, about +Z).
    pub psi_b: Vec<f64>,
    /// Harmonics of fy over the window, with the mean.
    pub fy_harmonics: (f64, Vec<Harmonic>),
    /// Harmonics of mx.
    pub mx_harmonics: (f64, Vec<Harmonic>),
    /// Harmonics of mz.
    pub mz_harmonics: (f64, Vec<Harmonic>),
    /// Overall peak-to-peak of fy, mx, mz over the window.
    pub peak_to_peak: [f64; 3],
    /// Patch nodes the brush evaluated over the run (the lateral model's work).
    pub node_evaluations: usize,
    /// Time steps of the whole run.
    pub steps: usize,
}

/// Simulate the rolling tire with the given non-uniformities until the last
/// `analyse_revolutions` whole revolutions are steady (each agrees with the one
/// before it) and analyse those.
///
/// A periodic start whose revolutions stop converging after a shooting jump (the
/// change against the revolution 1 to 4 (`steady::MAX_PERIOD`) before falling at none of those
/// lags: the jump landed next to a motion that is neither steady nor a cycle) is run
/// again from the periodic start without jumps, within what is left of
/// `max_revolutions`; [`Simulation::discarded_revolutions`] counts the first run.
pub fn simulate(setup: &Setup, nu: &NonUniformity, opts: &RollingOptions) -> Result<Simulation> {
    let revolutions = match run(setup, nu, opts, opts.start == Start::Periodic)? {
        Ok(sim) => return Ok(sim),
        Err(stalled) => stalled.revolutions,
    };
    let rest = RollingOptions {
        max_revolutions: opts.max_revolutions - revolutions,
        ..*opts
    };
    // without jumps the run cannot stall
    match run(setup, nu, &rest, false) {
        Ok(Ok(sim)) => Ok(Simulation {
            discarded_revolutions: revolutions,
            ..sim
        }),
        Ok(Err(again)) => Err(Error::NoConvergence {
            what: STEADY.into(),
            iterations: revolutions + again.revolutions,
            residual: again.change,
        }),
        Err(Error::NoConvergence {
            what,
            iterations,
            residual,
        }) => Err(Error::NoConvergence {
            what,
            iterations: revolutions + iterations,
            residual,
        }),
        Err(e) => Err(e),
    }
}

/// The `what` of a steady state not reached: its iterations are revolutions.
const STEADY: &str = "steady state of the rolling simulation (iterations: revolutions; \
                      residual: the last revolution's change of the harmonics, N)";

/// The `what` of a lateral steady state not reached.
const LATERAL_STEADY: &str = "steady state of the lateral model (iterations: revolutions; \
                              residual: the last revolution's change of the Fy, Mx/R, Mz/R harmonics, N)";

/// A periodic start whose shooting stalled after `revolutions` revolutions, the last
/// of them changing the harmonics by `change` (N).
struct Stalled {
    revolutions: usize,
    change: f64,
}

/// [`simulate`] from the start `opts` asks for, with shooting jumps when `shoot`;
/// `Err(Stalled)` when the run stalls after a jump.
fn run(
    setup: &Setup,
    nu: &NonUniformity,
    opts: &RollingOptions,
    shoot: bool,
) -> Result<std::result::Result<Simulation, Stalled>> {
    opts.validate()?;
    nu.validate()?;
    if setup.omega == 0.0 {
        return Err(Error::invalid(
            "speed",
            setup.speed,
            "> 0 m/s for a rolling simulation",
        ));
    }
    let tire = &setup.tire;
    let omega = setup.omega;
    let (m_a, _, r_ua) = nu.unbalance_terms(setup.effective_radius);
    let ring = RigidRing::new(tire, m_a, r_ua);
    let jac = if opts.with_contact {
        setup.jacobian
    } else {
        Matrix3::zeros()
    };
    let Timing {
        dt,
        per_rev,
        dt_max,
        w_max,
    } = stepper::timing(&ring, &jac, omega, opts)?;
    let nm = Newmark::new(ring, jac, dt)?;

    let (q0, v0) = if !opts.with_contact {
        (Vector3::zeros(), Vector3::zeros())
    } else if opts.start == Start::Periodic {
        periodic_start(setup, nu)?
    } else {
        (setup.q0, Vector3::zeros())
    };
    let mut stepper = Stepper::new(setup, nu, opts, nm, dt, q0[2])?;
    let clock = std::time::Instant::now();
    let mut st: RingState = stepper.start(q0, v0)?;

    let nh = opts.n_harmonics.max(10);
    let mut hist_t = Vec::new();
    let mut hist = [Vec::new(), Vec::new(), Vec::new()]; // fx, fz, my (ISO)
    let mut belt = [Vec::new(), Vec::new(), Vec::new()];
    // the lateral model's spindle fy, mx, mz (ISO) and belt y_b, gamma_b, psi_b
    let mut lat_hist = [Vec::new(), Vec::new(), Vec::new()];
    let mut lat_belt = [Vec::new(), Vec::new(), Vec::new()];
    // Sample i of the history is at t = i dt, so revolution r spans samples
    // [(r-1) N, r N) and psi_j = 2 pi j / N within it.
    let record =
        |hist: &mut [Vec<f64>; 3], belt: &mut [Vec<f64>; 3], fs: Vector3<f64>, q: &Vector3<f64>| {
            hist[0].push(-fs[0]);
            hist[1].push(fs[1]);
            hist[2].push(fs[2]);
            for (b, q) in belt.iter_mut().zip(q.iter()) {
                b.push(*q);
            }
        };
    let record_lateral = |lat_hist: &mut [Vec<f64>; 3],
                          lat_belt: &mut [Vec<f64>; 3],
                          stepper: &Stepper,
                          st: &RingState,
                          fs: &Vector3<f64>,
                          t: f64| {
        if let (Some(out), Some(lat)) = (stepper.lateral_spindle(st, fs, t), &stepper.lateral) {
            for c in 0..3 {
                lat_hist[c].push(out[c]);
                lat_belt[c].push(lat.state.q[c]);
            }
        }
    };
    hist_t.push(0.0);
    let fs0 = stepper.spindle(&st, 0.0);
    record(&mut hist, &mut belt, fs0, &st.q);
    record_lateral(&mut lat_hist, &mut lat_belt, &stepper, &st, &fs0, 0.0);
    // The steady test of each revolution against the one before it, and the
    // shooting correction of the periodic start (see [`Shooting`]).
    let nm = stepper.nm.clone();
    let mut shooting = shoot.then(|| Shooting::new(&nm, per_rev));
    let mut rev_start = (st.q, st.v);
    let mut steady = Steady::new(
        opts.analyse_revolutions,
        nh,
        tire.r,
        opts.steady_tol,
        setup.load,
    );
    // the lateral signals have their own steady test (moments as forces at R); the
    // run goes on past the in-plane steady state, if need be, until they are steady
    // too, the in-plane answers staying those of the in-plane steady state
    let mut lat_steady = stepper.lateral.is_some().then(|| {
        Steady::new(
            opts.analyse_revolutions,
            nh,
            tire.r,
            opts.steady_tol,
            setup.load,
        )
        .with_weights([1.0, 1.0 / tire.r, 1.0 / tire.r])
    });
    let mut lat_period = None;
    // the in-plane steady state: (period, revolutions, steps, chord iterations,
    // refreshes) when it was reached
    let mut in_plane: Option<(usize, usize, usize, usize, usize)> = None;
    let mut rev = 0;
    let mut step = 0usize;
    while rev < opts.max_revolutions {
        if step + per_rev > MAX_STEPS {
            return Err(Error::invalid(
                "max_revolutions",
                opts.max_revolutions as f64,
                format!(
                    "at most {MAX_STEPS} time steps per call ({per_rev} per revolution): not steady after {rev} revolutions"
                ),
            ));
        }
        for _ in 0..per_rev {
            crate::interrupt::check()?;
            step += 1;
            let t = step as f64 * dt;
            st = stepper.advance(&st, t)?;
            let fs = stepper.spindle(&st, t);
            if in_plane.is_none() {
                hist_t.push(t);
                record(&mut hist, &mut belt, fs, &st.q);
            }
            record_lateral(&mut lat_hist, &mut lat_belt, &stepper, &st, &fs, t);
        }
        rev += 1;
        let start = (rev - 1) * per_rev;
        if let Some(ls) = lat_steady.as_mut() {
            let samples = [0, 1, 2].map(|c| &lat_hist[c][start..start + per_rev]);
            lat_period = match ls.push(samples, per_rev, rev) {
                Verdict::Steady(p) => Some(p),
                Verdict::Running => None,
            };
        }
        if in_plane.is_none() {
            let samples = [0, 1, 2].map(|c| &hist[c][start..start + per_rev]);
            if let Verdict::Steady(p) = steady.push(samples, per_rev, rev) {
                let (iterations, refreshes) = stepper
                    .band
                    .as_ref()
                    .map_or((0, 0), |b| (b.iterations, b.refreshes));
                in_plane = Some((p, rev, step, iterations, refreshes));
            }
        }
        if in_plane.is_some() {
            if lat_steady.is_none() || lat_period.is_some() {
                break;
            }
            continue;
        }
        if shooting.as_ref().is_some_and(|sh| sh.jumps > 0)
            && steady.stalled()
            && opts.max_revolutions - rev >= 3
        {
            return Ok(Err(Stalled {
                revolutions: rev,
                change: steady.last_change,
            }));
        }
        // A jump is tried only while no revolution agrees yet (else the agreeing
        // ones would be thrown away), and only when the revolutions a jump needs
        // after it (the window plus the one it is compared with) still fit.
        if steady.agreeing == 0
            && rev + opts.analyse_revolutions < opts.max_revolutions
            && let Some(sh) = shooting.as_mut()
            && let Some((q, v)) = sh.correction(rev_start, (st.q, st.v), nh, tire.r, steady.allowed)
        {
            // jump to the corrected state at this revolution boundary, the boundary
            // sample replaced
            let t = step as f64 * dt;
            if let Some(jumped) = stepper.jump(q, v, t) {
                st = jumped;
                let fs = stepper.spindle(&st, t);
                hist[0][step] = -fs[0];
                hist[1][step] = fs[1];
                hist[2][step] = fs[2];
                for (b, q) in belt.iter_mut().zip(st.q.iter()) {
                    b[step] = *q;
                }
                sh.jumps += 1;
                // never compare across the jump
                steady.clear();
                if let Some(ls) = lat_steady.as_mut() {
                    // the lateral signal jumps with the in-plane patch
                    ls.clear();
                    for c in 0..3 {
                        lat_hist[c].pop();
                        lat_belt[c].pop();
                    }
                    record_lateral(&mut lat_hist, &mut lat_belt, &stepper, &st, &fs, t);
                }
            }
        }
        rev_start = (st.q, st.v);
    }
    let Some((period, rev_ip, step_ip, iterations, refreshes)) = in_plane else {
        return Err(Error::NoConvergence {
            what: STEADY.into(),
            iterations: rev,
            residual: steady.last_change,
        });
    };
    let lateral = match (&stepper.lateral, &lat_steady) {
        (None, _) | (_, None) => None,
        (Some(lat), Some(ls)) => {
            let Some(p) = lat_period else {
                return Err(Error::NoConvergence {
                    what: LATERAL_STEADY.into(),
                    iterations: rev,
                    residual: ls.last_change,
                });
            };
            let s = rev - ls.analysed(p);
            let a = s * per_rev;
            let b = a + ls.analysed(p) * per_rev;
            let window = |v: &Vec<f64>| v[a..b].to_vec();
            let (fy, mx, mz) = (
                window(&lat_hist[0]),
                window(&lat_hist[1]),
                window(&lat_hist[2]),
            );
            Some(LateralSimulation {
                revolutions: rev,
                first_analysed: s,
                period: p,
                time: (a..b).map(|i| i as f64 * dt).collect(),
                fy_harmonics: harmonics(&fy, per_rev, opts.n_harmonics),
                mx_harmonics: harmonics(&mx, per_rev, opts.n_harmonics),
                mz_harmonics: harmonics(&mz, per_rev, opts.n_harmonics),
                peak_to_peak: [peak_to_peak(&fy), peak_to_peak(&mx), peak_to_peak(&mz)],
                fy,
                mx,
                mz,
                y_b: window(&lat_belt[0]),
                gamma_b: window(&lat_belt[1]),
                psi_b: window(&lat_belt[2]),
                node_evaluations: lat.node_evaluations,
                steps: step,
            })
        }
    };
    let rev = rev_ip;
    let s = rev - steady.analysed(period);
    let a = s * per_rev;
    let b = a + steady.analysed(period) * per_rev;
    let window = |v: &Vec<f64>| v[a..b].to_vec();
    let fx = window(&hist[0]);
    let fz = window(&hist[1]);
    let my = window(&hist[2]);
    Ok(Ok(Simulation {
        omega,
        dt,
        steps_per_rev: per_rev,
        revolutions: rev,
        first_analysed: s,
        highest_mode_hz: w_max / (2.0 * PI),
        dt_max,
        time: window(&hist_t),
        fz_harmonics: harmonics(&fz, per_rev, opts.n_harmonics),
        fx_harmonics: harmonics(&fx, per_rev, opts.n_harmonics),
        my_harmonics: harmonics(&my, per_rev, opts.n_harmonics),
        peak_to_peak: [peak_to_peak(&fx), peak_to_peak(&fz), peak_to_peak(&my)],
        fx,
        fz,
        my,
        x_b: window(&belt[0]),
        z_b: window(&belt[1]),
        theta_b: window(&belt[2]),
        history_fz: hist[1].clone(),
        history_fx: hist[0].clone(),
        history_time: hist_t,
        shooting_jumps: shooting.map_or(0, |sh| sh.jumps),
        discarded_revolutions: 0,
        period,
        iterations_per_step: iterations as f64 / step_ip.max(1) as f64,
        refreshes,
        stepping_seconds: clock.elapsed().as_secs_f64(),
        lateral,
    }))
}

/// Simulate several non-uniformity cases on one setup, in parallel (rayon). Each
/// case's result stands alone: a failed case does not affect the others.
pub fn simulate_cases(
    setup: &Setup,
    cases: &[NonUniformity],
    opts: &RollingOptions,
) -> Vec<Result<Simulation>> {
    use rayon::prelude::*;
    cases
        .par_iter()
        .map(|nu| simulate(setup, nu, opts))
        .collect()
}
