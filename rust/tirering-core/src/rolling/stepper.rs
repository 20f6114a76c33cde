//! One step of the coupled model (SPEC §5): the time step chosen for the run, the
//! tread under each node modulated by the run-out and stiffness at its material
//! angle, the contact solved by the band solver for the frozen belt state, the
//! unbalance force, and the belt advanced by Newmark.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use super::RollingOptions;
use crate::contact::{BandSolver, ContactProblem, Road, Tread};
use crate::error::{Error, Result};
use crate::flexibility::Grid;
use crate::lateral::LateralModel;
use crate::limits::{MAX_STEPS, MIN_DT};
use crate::nonuniformity::{
    Fourier, NonUniformity, tread_normal_spring, tread_thickness, unbalance_force,
};
use crate::rigid_ring::{Newmark, RigidRing, RingState};
use crate::setup::Setup;

/// The time step of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Timing {
    /// Time step (s): a whole number of steps per revolution.
    pub dt: f64,
    /// Steps per revolution.
    pub per_rev: usize,
    /// Largest admissible time step (s): a tenth of the period of the highest
    /// coupled belt mode.
    pub dt_max: f64,
    /// Angular frequency of that mode (rad/s).
    pub w_max: f64,
}

/// The time step for the belt `ring` with the contact Jacobian `jac` at the spin
/// `omega` (signed): the one asked for in `opts` or min(1e-4 s, 1/360 revolution,
/// `dt_max`), rounded down to a whole number of steps per revolution; refused when
/// the fewest revolutions a steady answer takes would exceed the step budget.
pub(super) fn timing(
    ring: &RigidRing,
    jac: &Matrix3<f64>,
    omega: f64,
    opts: &RollingOptions,
) -> Result<Timing> {
    let w = ring.coupled_frequencies(jac);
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
    Ok(Timing {
        dt,
        per_rev,
        dt_max,
        w_max,
    })
}

/// The tread under the nodes of the window as the tire turns: the local thickness
/// over the assembly run-out and the normal spring over the stiffness variation at
/// each node's material angle `theta_j = phi_j - omega t - theta_b`.
#[derive(Debug, Clone)]
pub(super) struct TreadModulation<'a> {
    grid: Grid,
    ds: f64,
    h0: f64,
    k_tread_n: f64,
    omega: f64,
    runout: Fourier,
    stiff: &'a Fourier,
    runout_zero: bool,
    stiff_zero: bool,
}

impl<'a> TreadModulation<'a> {
    /// The modulation of the tread of `setup` by the sources of `nu`.
    pub(super) fn new(setup: &Setup, nu: &'a NonUniformity) -> Self {
        let grid = setup.prepared.grid;
        let runout: Fourier = nu.assembly_runout();
        let stiff = &nu.stiffness;
        TreadModulation {
            grid,
            ds: setup.tire.r * grid.dphi,
            h0: setup.tire.h0,
            k_tread_n: setup.tire.k_tread_n,
            omega: setup.omega,
            runout_zero: runout.is_zero(),
            stiff_zero: stiff.is_zero(),
            runout,
            stiff,
        }
    }

    /// Set `tread` for the time `t` and belt rotation `theta_b` (`scratch`: one value
    /// per node); a source that is zero leaves its part of the tread as it is.
    pub(super) fn apply(&self, tread: &mut Tread, scratch: &mut [f64], t: f64, theta_b: f64) {
        let grid = &self.grid;
        // material angle of node j: theta_j = phi_j - omega t - theta_b
        let theta0 = grid.phi0 - self.omega * t - theta_b;
        if !self.runout_zero {
            self.runout.eval_grid(theta0, grid.dphi, scratch);
            for (h, y) in tread.h_local.iter_mut().zip(scratch.iter()) {
                *h = tread_thickness(self.h0, *y);
            }
        }
        if !self.stiff_zero {
            self.stiff.eval_grid(theta0, grid.dphi, scratch);
            for (k, e) in tread.k_n.iter_mut().zip(scratch.iter()) {
                *k = tread_normal_spring(self.k_tread_n, self.ds, *e);
            }
        }
    }
}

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

/// The coupled model of one run between steps: the belt's stepper, the tread, the
/// band solver of the contact and the unbalance.
pub(super) struct Stepper<'a> {
    setup: &'a Setup,
    nu: &'a NonUniformity,
    /// The belt's Newmark stepper.
    pub nm: Newmark,
    modulation: TreadModulation<'a>,
    tread: Tread,
    scratch: Vec<f64>,
    /// The contact solver; `None` without contact.
    pub band: Option<BandSolver>,
    /// The out-of-plane model, stepped beside (`None` without lateral sources: then
    /// nothing lateral is computed).
    pub lateral: Option<LateralModel>,
    m_a: f64,
    theta_a: f64,
    r_ua: f64,
    tol: f64,
    max_it: usize,
}

impl<'a> Stepper<'a> {
    /// The stepper of a run of `nu` on `setup` with the belt stepper `nm` (for the
    /// unbalance of `nu`); the band solver starts from the static state of the
    /// uniform tire, the tread is set for the belt rotation `theta_b0` at t = 0.
    pub(super) fn new(
        setup: &'a Setup,
        nu: &'a NonUniformity,
        opts: &RollingOptions,
        nm: Newmark,
        dt: f64,
        theta_b0: f64,
    ) -> Result<Self> {
        let tire = &setup.tire;
        let (m_a, theta_a, r_ua) = nu.unbalance_terms(setup.effective_radius);
        let grid = setup.prepared.grid;
        // The band solver starts from the static state of the uniform tire, with the
        // forces that state was solved for, on its road (so that `u = T q` holds at the
        // start, whichever belt start state is used); the first step then solves the
        // contact for the start belt state under the run-out and stiffness at t = 0.
        // (Evaluating the start forces under the non-uniform tread instead made them
        // inconsistent with `u`: 0.5 mm of run-out at the contact centre added the
        // tread's own stiffness times 0.5 mm, and `u = T q` lifted the ring off the road.)
        let band = if opts.with_contact {
            let uniform = ContactProblem {
                kernel: &setup.prepared.kernel,
                grid: &grid,
                tread: &setup.prepared.tread,
                radius: tire.r,
                machine: setup.prepared.machine,
            };
            Some(BandSolver::new(
                &uniform,
                &road_for(setup, &setup.q0),
                &setup.state,
            )?)
        } else {
            None
        };
        let mut s = Stepper {
            setup,
            nu,
            nm,
            modulation: TreadModulation::new(setup, nu),
            tread: setup.prepared.tread.clone(),
            scratch: vec![0.0; grid.len],
            band,
            lateral: LateralModel::new(setup, nu, dt),
            m_a,
            theta_a,
            r_ua,
            tol: opts.contact.tol,
            max_it: opts.contact.max_iterations,
        };
        s.modulation
            .apply(&mut s.tread, &mut s.scratch, 0.0, theta_b0);
        Ok(s)
    }

    /// Force of the unbalance on the belt at time `t`, the belt turned by `theta_b`.
    fn unbalance(&self, t: f64, theta_b: f64) -> Vector3<f64> {
        let omega = self.setup.omega;
        unbalance_force(
            self.m_a,
            self.r_ua,
            omega,
            self.theta_a + omega * t + theta_b,
        )
    }

    /// Force of the counterbalance on the rim at time `t` (zero without one).
    fn counter(&self, t: f64) -> Vector3<f64> {
        if self.nu.counterbalance.is_on() {
            let omega = self.setup.omega;
            -unbalance_force(self.m_a, self.r_ua, omega, self.theta_a + omega * t)
        } else {
            Vector3::zeros()
        }
    }

    /// The contact force on the belt in state `q` over `tread`, solved by `band`.
    fn contact(
        &self,
        tread: &Tread,
        q: &Vector3<f64>,
        band: &mut Option<BandSolver>,
    ) -> Result<Vector3<f64>> {
        let Some(band) = band.as_mut() else {
            return Ok(Vector3::zeros());
        };
        let setup = self.setup;
        let problem = ContactProblem {
            kernel: &setup.prepared.kernel,
            grid: &setup.prepared.grid,
            tread,
            radius: setup.tire.r,
            machine: setup.prepared.machine,
        };
        band.solve(&problem, &road_for(setup, q), self.tol, self.max_it)
            .map_err(|e| match e {
                Error::LiftOff { .. } => lift_off_cause(setup, self.nu),
                other => other,
            })
    }

    /// The belt state at t = 0 from `(q0, v0)`, its acceleration consistent with the
    /// contact and unbalance forces there.
    pub(super) fn start(&mut self, q0: Vector3<f64>, v0: Vector3<f64>) -> Result<RingState> {
        let mut band = self.band.take();
        let fc = self.contact(&self.tread, &q0, &mut band);
        self.band = band;
        let f0 = fc? + self.unbalance(0.0, q0[2]);
        if let Some(lat) = self.lateral.as_mut() {
            let setup = self.setup;
            let nodes = self.band.as_ref().map(|b| b.nodes());
            let road = road_for(setup, &q0);
            lat.start(nodes, &setup.prepared.grid, &road, setup.tire.r, q0[2]);
        }
        Ok(self.nm.initial(q0, v0, f0))
    }

    /// One step from `st` to the time `t`: the tread at `t` under the frozen belt
    /// rotation, the contact for the frozen belt state, the unbalance at `t`, Newmark.
    pub(super) fn advance(&mut self, st: &RingState, t: f64) -> Result<RingState> {
        self.modulation
            .apply(&mut self.tread, &mut self.scratch, t, st.q[2]);
        let mut band = self.band.take();
        let fc = self.contact(&self.tread, &st.q, &mut band);
        self.band = band;
        let f = fc? + self.unbalance(t, st.q[2]);
        if let Some(lat) = self.lateral.as_mut() {
            // one way: the lateral model reads the patch just solved, for the same
            // frozen belt state, and changes nothing of the in-plane step
            let setup = self.setup;
            let nodes = self.band.as_ref().map(|b| b.nodes());
            let road = road_for(setup, &st.q);
            if !lat.step(nodes, &setup.prepared.grid, &road, setup.tire.r, t, st.q[2]) {
                return Err(Error::NoConvergence {
                    what: "lateral belt step (singular step matrix)".into(),
                    iterations: 0,
                    residual: f64::INFINITY,
                });
            }
        }
        Ok(self.nm.step(st, &f))
    }

    /// The lateral spindle `[Fy, Mx, Mz]` (ISO, about the wheel centre) with the
    /// in-plane spindle force `fs` (model axes) and belt state `st` at time `t`;
    /// `None` without the lateral model.
    pub(super) fn lateral_spindle(
        &self,
        st: &RingState,
        fs: &Vector3<f64>,
        t: f64,
    ) -> Option<Vector3<f64>> {
        self.lateral
            .as_ref()
            .map(|lat| lat.spindle(t, -fs[0], fs[1], st.q[0], st.q[1]))
    }

    /// Spindle force (model axes `[x, z, theta]`) of the belt state `st` at time `t`:
    /// the rim springs and dampers plus the counterbalance.
    pub(super) fn spindle(&self, st: &RingState, t: f64) -> Vector3<f64> {
        self.nm.ring().rim_force(&st.q, &st.v) + self.counter(t)
    }

    /// Jump to the belt state `(q, v)` at time `t` (a revolution boundary): the
    /// contact solved afresh there (its predictor knows nothing of the jump), the
    /// Newmark acceleration made consistent. `None`, nothing changed, when that
    /// contact does not solve.
    pub(super) fn jump(&mut self, q: Vector3<f64>, v: Vector3<f64>, t: f64) -> Option<RingState> {
        let mut trial = self.band.clone();
        if let Some(b) = trial.as_mut() {
            b.forget_history();
        }
        let mut trial_tread = self.tread.clone();
        self.modulation
            .apply(&mut trial_tread, &mut self.scratch, t, q[2]);
        let fc = self.contact(&trial_tread, &q, &mut trial).ok()?;
        self.band = trial;
        self.tread = trial_tread;
        Some(self.nm.initial(q, v, fc + self.unbalance(t, q[2])))
    }
}

/// The road seen from the belt in state `q` (SPEC §5, §10).
fn road_for(setup: &Setup, q: &Vector3<f64>) -> Road {
    Road::at_belt(
        setup.loaded_radius,
        setup.effective_radius,
        q,
        setup.tire.r,
        setup.prepared.machine.drum_radius,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactOptions;
    use crate::params::Tire;

    fn refused_as(r: Result<Timing>, name: &str) {
        match r {
            Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn time_step_is_a_whole_fraction_of_a_revolution_within_its_bounds() {
        let t = Tire::paper_205_55r16();
        let ring = RigidRing::new(&t, 0.0, 0.31);
        let jac = Matrix3::from_diagonal(&Vector3::new(-2e6, -3e5, -2e5));
        for omega in [20.0, -20.0, 180.0] {
            let t_rev = 2.0 * PI / f64::abs(omega);
            let tm = timing(&ring, &jac, omega, &RollingOptions::default()).unwrap();
            let w = ring.coupled_frequencies(&jac)[2];
            assert_eq!(tm.w_max, w);
            assert!((tm.dt_max - 2.0 * PI / w / 10.0).abs() < 1e-18);
            let bound = 1e-4_f64.min(t_rev / 360.0).min(tm.dt_max);
            assert!(tm.dt <= bound * (1.0 + 1e-12), "{omega}: {} {bound}", tm.dt);
            assert!(tm.dt > bound * (1.0 - 1.0 / tm.per_rev as f64) * (1.0 - 1e-12));
            assert!((tm.dt * tm.per_rev as f64 - t_rev).abs() < 1e-12 * t_rev);
        }
        let at = |dt: f64, omega: f64| {
            let o = RollingOptions {
                dt: Some(dt),
                ..RollingOptions::default()
            };
            timing(&ring, &jac, omega, &o)
        };
        let tm = at(5e-5, 50.0).unwrap();
        assert!(tm.dt <= 5e-5 && tm.dt > 4.99e-5);
        let dt_max = tm.dt_max;
        refused_as(at(1.01 * dt_max, 50.0), "dt");
        // a step so fine that three slow revolutions exceed the step budget
        assert!(2.0 * PI / 5.0 * 3.0 / (1.1 * MIN_DT) > MAX_STEPS as f64);
        refused_as(at(1.1 * MIN_DT, 5.0), "dt");
    }

    #[test]
    fn tread_follows_the_material_angle_of_each_node() {
        let tire = Tire::paper_205_55r16();
        let setup = Setup::new(&tire, 4000.0, 20.0, &ContactOptions::default()).unwrap();
        let nu = NonUniformity {
            runout: Fourier::harmonic(2, 3e-4, 0.4),
            stiffness: Fourier::harmonic(1, 0.05, -1.0),
            ..NonUniformity::uniform()
        };
        let m = TreadModulation::new(&setup, &nu);
        let mut tread = setup.prepared.tread.clone();
        let mut scratch = vec![0.0; tread.h_local.len()];
        let (t, theta_b) = (0.013, 2e-3);
        m.apply(&mut tread, &mut scratch, t, theta_b);
        let g = setup.prepared.grid;
        let ds = tire.r * g.dphi;
        for j in [0, g.len / 2, g.len - 1] {
            let theta = g.phi(j) - setup.omega * t - theta_b;
            let y = nu.runout.eval(theta);
            let e = nu.stiffness.eval(theta);
            assert!((tread.h_local[j] - (tire.h0 + y)).abs() < 1e-15);
            let k = tire.k_tread_n * ds * (1.0 + e);
            assert!((tread.k_n[j] - k).abs() < 1e-12 * k);
        }
        // a uniform tire leaves the tread as it is, bit for bit
        let uniform = NonUniformity::uniform();
        let m = TreadModulation::new(&setup, &uniform);
        let mut same = setup.prepared.tread.clone();
        m.apply(&mut same, &mut scratch, t, theta_b);
        assert_eq!(same, setup.prepared.tread);
    }
}
