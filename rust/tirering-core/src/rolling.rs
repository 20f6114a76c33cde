//! The rolling non-uniform tire on a uniformity machine (SPEC §5): the flexible ring's
//! contact (modes n >= 2) coupled "position frozen" to the rigid belt ring on the rim
//! springs, with the spindle held at a fixed height.
//!
//! [`Setup`] (in [`crate::setup`]) holds the coupled static state of the uniform tire
//! at the test speed. [`simulate`] steps the belt with Newmark while every step solves
//! the contact (the [`BandSolver`]) for the frozen belt state, the current run-out and
//! stiffness under each node, and the current unbalance force; it stops once the
//! per-revolution harmonics are steady and analyses whole revolutions of spindle force.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::contact::{BandSolver, ContactOptions, ContactProblem, Road, Tread};
use crate::error::{Error, Result, size_in};
use crate::limits::{MAX_HARMONICS, MAX_REVOLUTIONS, MAX_STEPS, MIN_DT};
use crate::nonuniformity::{
    Fourier, NonUniformity, tread_normal_spring, tread_thickness, unbalance_force,
};
use crate::rigid_ring::{Newmark, RigidRing, RingState};
pub use crate::setup::Setup;
use crate::uniformity::{Harmonic, harmonics, peak_to_peak};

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
}

fn complex_harmonics(samples: &[f64], per_rev: usize, n: usize) -> Vec<(f64, f64)> {
    harmonics(samples, per_rev, n)
        .1
        .iter()
        .map(|h| (h.amplitude * h.phase.cos(), h.amplitude * h.phase.sin()))
        .collect()
}

/// Belt position and velocity at t = 0 on the periodic motion the linear model
/// predicts for `nu` (all orders present in it, and the mean).
fn periodic_start(setup: &Setup, nu: &NonUniformity) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let runout = nu.assembly_runout();
    let orders = [
        runout.cos.len(),
        runout.sin.len(),
        nu.stiffness.cos.len(),
        nu.stiffness.sin.len(),
    ]
    .into_iter()
    .max()
    .unwrap_or(0)
    .saturating_sub(1)
    .max(1);
    let model = crate::linear::LinearModel::new(setup, orders)?;
    let belt = model.belt_response(nu)?;
    let mut q = belt.mean;
    let mut v = Vector3::zeros();
    // q(psi) = mean + Re[sum_k X_k e^{i k psi}], psi = |omega| t (the running direction)
    for (i, x) in belt.phasors.iter().enumerate() {
        let kw = (i + 1) as f64 * setup.omega.abs();
        for r in 0..3 {
            q[r] += x[r].re;
            v[r] -= kw * x[r].im;
        }
    }
    Ok((q, v))
}

/// The shooting correction of the periodic start: a Newton step on the periodic
/// orbit of the belt. The contact is quasi-static, so a revolution run from the belt
/// state `x0 = (q, v)` ending at `x1` is a map `x1 = P(x0)` whose fixed point is the
/// steady state; linearised about it, `P(x0 + d) ~ x1 + Phi d` with `Phi` the
/// one-revolution transition of the free linearised belt (Newmark with the setup's
/// contact Jacobian, [`Newmark::transition`]), so `x* = x0 + (I - Phi)^-1 (x1 - x0)`.
#[derive(Debug)]
struct Shooting<'a> {
    nm: &'a Newmark,
    per_rev: usize,
    /// `(I - Phi)`, LU-factorised; `None` if singular (an undamped belt turning at
    /// one of its own frequencies: no correction then).
    lu: Option<nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>>,
    /// Size (largest weighted harmonic) of the transient the last jump removed.
    last_removed: f64,
    /// Jumps made.
    jumps: usize,
}

impl<'a> Shooting<'a> {
    fn new(nm: &'a Newmark, per_rev: usize) -> Self {
        let lu = (Matrix6::identity() - nm.transition(per_rev)).lu();
        let lu = lu.is_invertible().then_some(lu);
        Shooting {
            nm,
            per_rev,
            lu,
            last_removed: f64::INFINITY,
            jumps: 0,
        }
    }

    /// Spindle Fx, Fz, My over one revolution (the `per_rev` samples of a history
    /// revolution, the start state first) of the free linearised belt started from
    /// the state `(dq, dv)`.
    fn transient(&self, dq: Vector3<f64>, dv: Vector3<f64>) -> [Vec<f64>; 3] {
        let ring = self.nm.ring();
        let mut out = [
            Vec::with_capacity(self.per_rev),
            Vec::with_capacity(self.per_rev),
            Vec::with_capacity(self.per_rev),
        ];
        let mut s = self.nm.free_state(dq, dv);
        for j in 0..self.per_rev {
            if j > 0 {
                s = self.nm.free_step(&s);
            }
            let f = ring.rim_force(&s.q, &s.v);
            out[0].push(-f[0]);
            out[1].push(f[1]);
            out[2].push(f[2]);
        }
        out
    }

    /// Largest weighted complex harmonic 1..=`nh` of three spindle-force signals (the
    /// steady criterion's measure: My as a force at the ring radius).
    fn harmonic_size(&self, f: &[Vec<f64>; 3], nh: usize, radius: f64) -> f64 {
        let w = [1.0, 1.0, 1.0 / radius];
        (0..3)
            .flat_map(|c| {
                complex_harmonics(&f[c], self.per_rev, nh)
                    .into_iter()
                    .map(move |(a, b)| w[c] * a.hypot(b))
            })
            .fold(0.0, f64::max)
    }

    /// The corrected state for a revolution run from `x0` to `x1`, or `None` when a
    /// jump is not worth it. With `x*` the corrected state, the revolution just run
    /// carried the transient of the error `x0 - x*` and the next one would carry that
    /// of `x1 - x*` (linearised); the jump is made when
    /// - without it, the next revolution is predicted to disagree with this one: the
    ///   harmonics of the difference of the two transients exceed a fifth of
    ///   `allowed` (otherwise the jump would cost a revolution: none is compared
    ///   across it; a fifth keeps what is left of the transient in the analysed
    ///   window to about a third of the steady tolerance),
    /// - the transient it removes is not negligible (its harmonics above 5 % of
    ///   `allowed`; at low speed the belt forgets its start within a revolution and
    ///   `x* ~ x1`), and
    /// - that transient is at most a fifth of the one the previous jump removed (the
    ///   Newton iteration converges). Otherwise shooting stops for the run and the
    ///   transient is left to decay: where the linearised `Phi` is poor (nodes leaving
    ///   the contact near lift-off: each jump shrank the transient by only 0.6-1.4x)
    ///   every jump would cost a revolution, none being compared across a jump, for
    ///   less than the plain decay gives.
    fn correction(
        &mut self,
        x0: (Vector3<f64>, Vector3<f64>),
        x1: (Vector3<f64>, Vector3<f64>),
        nh: usize,
        radius: f64,
        allowed: f64,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let lu = self.lu.as_ref()?;
        let r = Vector6::from_fn(|i, _| {
            if i < 3 {
                x1.0[i] - x0.0[i]
            } else {
                x1.1[i - 3] - x0.1[i - 3]
            }
        });
        let d = lu.solve(&r)?;
        let q = x0.0 + d.fixed_rows::<3>(0);
        let v = x0.1 + d.fixed_rows::<3>(3);
        let next = self.transient(x1.0 - q, x1.1 - v);
        let removed = self.harmonic_size(&next, nh, radius);
        if !removed.is_finite() || removed > 0.2 * self.last_removed {
            // the last jump did not converge the orbit (a Newton step on a good Phi
            // shrinks the transient 12-400x per jump on the paper tire): Phi is poor
            // here, so no more jumps; the transient decays by itself
            self.lu = None;
            return None;
        }
        if removed <= 0.05 * allowed {
            return None;
        }
        let last = self.transient(x0.0 - q, x0.1 - v);
        let change = [0, 1, 2].map(|c| {
            next[c]
                .iter()
                .zip(&last[c])
                .map(|(a, b)| a - b)
                .collect::<Vec<f64>>()
        });
        if self.harmonic_size(&change, nh, radius) <= 0.2 * allowed {
            return None;
        }
        self.last_removed = removed;
        Some((q, v))
    }
}

/// The error of a run whose tread really lifts off the road: it names what the user
/// set — the largest non-uniformity (run-out, rim run-out, unbalance) — with its
/// value and the load, rather than a made-up load.
fn lift_off_cause(setup: &Setup, nu: &NonUniformity) -> Error {
    let peak = |f: &Fourier| -> f64 {
        (1..f.cos.len())
            .map(|k| f.cos[k].hypot(f.sin.get(k).copied().unwrap_or(0.0)))
            .sum()
    };
    let allowed = |what: &str| {
        format!(
            "{what} that keeps the tread on the road at load {} N (the tread lifted off during the run)",
            setup.load
        )
    };
    let (tread, rim) = (peak(&nu.runout), peak(&nu.rim_runout));
    let unbalance = nu.unbalance.map_or(0.0, |u| u.mass);
    let (name, value, what) = if tread >= rim && tread > 0.0 {
        ("runout", tread, "a smaller run-out")
    } else if rim > 0.0 {
        ("rim_runout", rim, "a smaller rim run-out")
    } else if unbalance > 0.0 {
        ("unbalance_mass", unbalance, "a smaller unbalance")
    } else {
        ("load", setup.load, "a load")
    };
    Error::LiftOff {
        name: name.into(),
        value,
        allowed: allowed(what),
    }
}

/// Simulate the rolling tire with the given non-uniformities until the last
/// `analyse_revolutions` whole revolutions are steady (each agrees with the one
/// before it) and analyse those.
///
/// A periodic start whose revolutions stop converging after a shooting jump (the
/// change against the revolution 1 to [`MAX_PERIOD`] before falling at none of those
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

/// A periodic start whose shooting stalled after `revolutions` revolutions, the last
/// of them changing the harmonics by `change` (N).
struct Stalled {
    revolutions: usize,
    change: f64,
}

/// The factor by which a run's change must fall over four revolutions not to be
/// stalled (the plain decay at 120-200 km/h is ~0.6 per revolution, 0.13 over four).
const STALL_DECAY: f64 = 0.7;

/// The longest cycle (revolutions) accepted as a steady state, and how many steady
/// allowances a revolution may then differ from the one before it.
const MAX_PERIOD: usize = 4;
const CYCLE_CHANGE: f64 = 10.0;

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
    let (m_a, theta_a, r_ua) = nu.unbalance_terms(setup.effective_radius);
    let ring = RigidRing::new(tire, m_a, r_ua);
    let jac = if opts.with_contact {
        setup.jacobian
    } else {
        Matrix3::zeros()
    };
    let w = ring.coupled_frequencies(&jac);
    let w_max = w[2];
    let dt_max = 2.0 * PI / w_max / 10.0;
    // omega is signed (< 0 in reverse); time and the wheel angle psi = |omega| t count
    // rotation in the running direction
    let t_rev = 2.0 * PI / omega.abs();
    let dt_req = match opts.dt {
        Some(dt) => {
            if !(dt.is_finite() && dt >= MIN_DT && dt <= dt_max) {
                return Err(Error::invalid(
                    "dt",
                    dt,
                    format!(
                        "{MIN_DT:e} s <= dt <= {dt_max:.4e} s (a tenth of the period of the highest coupled belt mode, {:.1} Hz)",
                        w_max / (2.0 * PI)
                    ),
                ));
            }
            dt
        }
        None => 1e-4_f64.min(t_rev / 360.0).min(dt_max),
    };
    let per_rev_f = (t_rev / dt_req - 1e-9).ceil();
    // The fewest revolutions a steady answer takes (the analysed ones and the one
    // the first of them is compared with, three at least) must fit in the step
    // budget; checked before the histories grow.
    let least = (opts.analyse_revolutions + 1).max(3) as f64;
    if per_rev_f * least > MAX_STEPS as f64 {
        return Err(Error::invalid(
            "dt",
            dt_req,
            format!(
                "a step giving at most {MAX_STEPS} steps per call: >= {:.3e} s for {least} revolutions at this speed",
                t_rev * least / MAX_STEPS as f64
            ),
        ));
    }
    let per_rev = per_rev_f as usize;
    let dt = t_rev / per_rev as f64;
    let nm = Newmark::new(ring, jac, dt)?;

    let grid = setup.prepared.grid;
    let ds = tire.r * grid.dphi;
    let runout: Fourier = nu.assembly_runout();
    let stiff = &nu.stiffness;
    let mut tread: Tread = setup.prepared.tread.clone();
    let (runout_zero, stiff_zero) = (runout.is_zero(), stiff.is_zero());
    let mut scratch = vec![0.0; grid.len];
    let mut update_tread = |tread: &mut Tread, t: f64, theta_b: f64| {
        // material angle of node j: theta_j = phi_j - omega t - theta_b
        let theta0 = grid.phi0 - omega * t - theta_b;
        if !runout_zero {
            runout.eval_grid(theta0, grid.dphi, &mut scratch);
            for (h, y) in tread.h_local.iter_mut().zip(&scratch) {
                *h = tread_thickness(tire.h0, *y);
            }
        }
        if !stiff_zero {
            stiff.eval_grid(theta0, grid.dphi, &mut scratch);
            for (k, e) in tread.k_n.iter_mut().zip(&scratch) {
                *k = tread_normal_spring(tire.k_tread_n, ds, *e);
            }
        }
    };
    let f_unbalance = |t: f64, theta_b: f64| -> Vector3<f64> {
        unbalance_force(m_a, r_ua, omega, theta_a + omega * t + theta_b)
    };
    let f_counter = |t: f64| -> Vector3<f64> {
        if nu.counterbalance {
            -unbalance_force(m_a, r_ua, omega, theta_a + omega * t)
        } else {
            Vector3::zeros()
        }
    };
    let road_for = |q: &Vector3<f64>| {
        Road::at_belt(
            setup.loaded_radius,
            setup.effective_radius,
            q,
            tire.r,
            setup.prepared.machine.drum_radius,
        )
    };
    let tol = opts.contact.tol;
    let max_it = opts.contact.max_iterations;

    let (q0, v0) = if !opts.with_contact {
        (Vector3::zeros(), Vector3::zeros())
    } else if opts.start == Start::Periodic {
        periodic_start(setup, nu)?
    } else {
        (setup.q0, Vector3::zeros())
    };
    // The band solver starts from the static state of the uniform tire, with the
    // forces that state was solved for, on its road (so that `u = T q` holds at the
    // start, whichever belt start state is used); the first step then solves the
    // contact for the start belt state under the run-out and stiffness at t = 0.
    // (Evaluating the start forces under the non-uniform tread instead made them
    // inconsistent with `u`: 0.5 mm of run-out at the contact centre added the
    // tread's own stiffness times 0.5 mm, and `u = T q` lifted the ring off the road.)
    let mut band = if opts.with_contact {
        let uniform = ContactProblem {
            kernel: &setup.prepared.kernel,
            grid: &grid,
            tread: &setup.prepared.tread,
            radius: tire.r,
            machine: setup.prepared.machine,
        };
        Some(BandSolver::new(
            &uniform,
            &road_for(&setup.q0),
            &setup.state,
        )?)
    } else {
        None
    };
    update_tread(&mut tread, 0.0, q0[2]);
    let lift_off = |e: Error| -> Error {
        match e {
            Error::LiftOff { .. } => lift_off_cause(setup, nu),
            other => other,
        }
    };
    let contact =
        |tread: &Tread, q: &Vector3<f64>, band: &mut Option<BandSolver>| -> Result<Vector3<f64>> {
            let Some(band) = band.as_mut() else {
                return Ok(Vector3::zeros());
            };
            let problem = ContactProblem {
                kernel: &setup.prepared.kernel,
                grid: &grid,
                tread,
                radius: tire.r,
                machine: setup.prepared.machine,
            };
            band.solve(&problem, &road_for(q), tol, max_it)
                .map_err(lift_off)
        };
    let clock = std::time::Instant::now();
    let f0 = contact(&tread, &q0, &mut band)? + f_unbalance(0.0, q0[2]);
    let mut st: RingState = nm.initial(q0, v0, f0);

    let nh = opts.n_harmonics.max(10);
    let mut hist_t = Vec::new();
    let mut hist = [Vec::new(), Vec::new(), Vec::new()]; // fx, fz, my (ISO)
    let mut belt = [Vec::new(), Vec::new(), Vec::new()];
    // Sample i of the history is at t = i dt, so revolution r spans samples
    // [(r-1) N, r N) and psi_j = 2 pi j / N within it.
    let fs0 = nm.ring().rim_force(&st.q, &st.v) + f_counter(0.0);
    hist_t.push(0.0);
    hist[0].push(-fs0[0]);
    hist[1].push(fs0[1]);
    hist[2].push(fs0[2]);
    for (b, q) in belt.iter_mut().zip(st.q.iter()) {
        b.push(*q);
    }
    // The steady test of each revolution against the one before it, and the
    // shooting correction of the periodic start (see [`Shooting`]).
    let mut shooting = shoot.then(|| Shooting::new(&nm, per_rev));
    let mut rev_start = (st.q, st.v);
    // change of the harmonics between the last two compared revolutions (N), for the
    // report
    let mut last_change = f64::INFINITY;
    // revolutions in a row (the last one included) that agree with the one before
    let mut agreeing = 0usize;
    // the harmonics of the revolutions since the start or the last jump (the last one
    // is what the next is compared with), and the period (revolutions) of the steady
    // state found
    let mut cycle: Vec<Vec<Vec<(f64, f64)>>> = Vec::new();
    let mut period = 1;
    // the analysed window of a steady state of `p` revolutions: whole cycles
    let analysed = |p: usize| opts.analyse_revolutions.div_ceil(p) * p;
    let mut done = false;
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
            update_tread(&mut tread, t, st.q[2]);
            let f = contact(&tread, &st.q, &mut band)? + f_unbalance(t, st.q[2]);
            st = nm.step(&st, &f);
            let fs = nm.ring().rim_force(&st.q, &st.v) + f_counter(t);
            hist_t.push(t);
            hist[0].push(-fs[0]);
            hist[1].push(fs[1]);
            hist[2].push(fs[2]);
            for (b, q) in belt.iter_mut().zip(st.q.iter()) {
                b.push(*q);
            }
        }
        rev += 1;
        let start = (rev - 1) * per_rev;
        let cur: Vec<Vec<(f64, f64)>> = (0..3)
            .map(|c| complex_harmonics(&hist[c][start..start + per_rev], per_rev, nh))
            .collect();
        // the steady criterion's scale: the largest harmonic of Fz, Fx and My / R
        // (moments are compared as forces at the ring radius)
        let weight = |c: usize| if c == 2 { 1.0 / tire.r } else { 1.0 };
        let scale = (0..3)
            .flat_map(|c| cur[c].iter().map(move |(a, b)| weight(c) * a.hypot(*b)))
            .fold(0.0_f64, f64::max);
        // absolute floor: 1e-8 of the load, the level of the contact tolerance
        // (1e-10 m against a contact stiffness of ~3e5 N/m)
        let allowed = opts.steady_tol * scale + 1e-8 * setup.load;
        let change = |a: &[Vec<(f64, f64)>], b: &[Vec<(f64, f64)>]| {
            let mut diff = 0.0_f64;
            for c in 0..3 {
                for k in 0..nh {
                    let ((x, y), (px, py)) = (a[c][k], b[c][k]);
                    diff = diff.max(weight(c) * (x - px).hypot(y - py));
                }
            }
            diff
        };
        agreeing = match cycle.last() {
            Some(p) => {
                let diff = change(&cur, p);
                last_change = diff;
                if diff <= allowed { agreeing + 1 } else { 0 }
            }
            None => 0,
        };
        cycle.push(cur);
        if rev >= 3 && agreeing >= opts.analyse_revolutions {
            done = true;
            break;
        }
        // A cycle of `period` revolutions, each revolution within CYCLE_CHANGE allowances
        // of the one before (a marginal trailing-edge node switching at the 1e-4 level:
        // measured 1.1e-4 of the largest harmonic at 120 km/h, 6 kN, 2 mm, period 2;
        // 1.2-1.4e-4 at 8 kN, period 3): steady once the window (whole cycles) and one
        // cycle before it each agree with the revolution a period earlier.
        if agreeing == 0 && last_change <= CYCLE_CHANGE * allowed {
            let found = (2..=MAX_PERIOD).find(|&p| {
                let window = analysed(p);
                let n = cycle.len();
                n >= window + 2 * p
                    && (n - window - p..n).all(|i| change(&cycle[i], &cycle[i - p]) <= allowed)
            });
            if let Some(p) = found {
                period = p;
                done = true;
                break;
            }
        }
        // Stalled: after a jump, the change against the revolution 1, 2, .. MAX_PERIOD
        // before no longer falls for any of those lags (a run settling into a cycle
        // keeps its lag-p change falling, and the cycle test above takes it).
        let n = cycle.len();
        let flat = |p: usize| {
            change(&cycle[n - 1], &cycle[n - 1 - p])
                > STALL_DECAY * change(&cycle[n - 5], &cycle[n - 5 - p])
        };
        if agreeing == 0
            && shooting.as_ref().is_some_and(|sh| sh.jumps > 0)
            && n >= MAX_PERIOD + 5
            && (1..=MAX_PERIOD).all(flat)
            && opts.max_revolutions - rev >= 3
        {
            return Ok(Err(Stalled {
                revolutions: rev,
                change: last_change,
            }));
        }
        // A jump is tried only while no revolution agrees yet (else the agreeing
        // ones would be thrown away), and only when the revolutions a jump needs
        // after it (the window plus the one it is compared with) still fit.
        if agreeing == 0
            && rev + opts.analyse_revolutions < opts.max_revolutions
            && let Some(sh) = shooting.as_mut()
            && let Some((q, v)) = sh.correction(rev_start, (st.q, st.v), nh, tire.r, allowed)
        {
            // jump to the corrected state at this revolution boundary: the contact
            // solved afresh there (its predictor knows nothing of the jump), the
            // Newmark acceleration made consistent, the boundary sample replaced
            let t = step as f64 * dt;
            let mut trial = band.clone();
            if let Some(b) = trial.as_mut() {
                b.forget_history();
            }
            let mut trial_tread = tread.clone();
            update_tread(&mut trial_tread, t, q[2]);
            if let Ok(fc) = contact(&trial_tread, &q, &mut trial) {
                band = trial;
                tread = trial_tread;
                st = nm.initial(q, v, fc + f_unbalance(t, q[2]));
                let fs = nm.ring().rim_force(&st.q, &st.v) + f_counter(t);
                hist[0][step] = -fs[0];
                hist[1][step] = fs[1];
                hist[2][step] = fs[2];
                for (b, q) in belt.iter_mut().zip(st.q.iter()) {
                    b[step] = *q;
                }
                sh.jumps += 1;
                // never compare across the jump
                cycle.clear();
            }
        }
        rev_start = (st.q, st.v);
    }
    if !done {
        return Err(Error::NoConvergence {
            what: STEADY.into(),
            iterations: rev,
            residual: last_change,
        });
    }
    let s = rev - analysed(period);
    let a = s * per_rev;
    let b = a + analysed(period) * per_rev;
    let window = |v: &Vec<f64>| v[a..b].to_vec();
    let fx = window(&hist[0]);
    let fz = window(&hist[1]);
    let my = window(&hist[2]);
    let (iterations, refreshes) = band
        .as_ref()
        .map_or((0, 0), |b| (b.iterations, b.refreshes));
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
        iterations_per_step: iterations as f64 / step.max(1) as f64,
        refreshes,
        stepping_seconds: clock.elapsed().as_secs_f64(),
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
