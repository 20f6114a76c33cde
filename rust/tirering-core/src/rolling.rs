//! The rolling non-uniform tire on a uniformity machine (SPEC §5): the flexible ring's
//! contact (modes n >= 2) coupled "position frozen" to the rigid belt ring on the rim
//! springs, with the spindle held at a fixed height.
//!
//! [`Setup`] finds the coupled static state of the uniform tire at the test speed
//! (spindle height for the nominal load, nominal R_e with omega = V / R_e, the belt's
//! static deflection and the contact's stiffness seen by the belt). [`simulate`] then
//! steps the belt with Newmark while every step solves the contact for the frozen belt
//! state, the current run-out and stiffness under each node, and the current unbalance
//! force; it stops once the per-revolution harmonics are steady and analyses whole
//! revolutions of spindle force.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::contact::{
    ContactOptions, ContactProblem, ContactSolution, ContactState, Control, Prepared, Road,
    RollingRadius, Tread, node_resultant_at, solve_prepared,
};
use crate::error::{Error, Result, non_negative, positive};
use crate::linalg::MatF32;
use crate::nonuniformity::{Fourier, NonUniformity};
use crate::params::Tire;
use crate::rigid_ring::{Newmark, RigidRing, RingState};
use crate::uniformity::{Harmonic, harmonics, peak_to_peak};

/// Options of the rolling simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingOptions {
    /// Contact grid, modes and tolerances (the kernel uses modes 2..=n_max).
    pub contact: ContactOptions,
    /// Time step (s); `None`: min(1e-4 s, 1/360 revolution, a tenth of the highest
    /// coupled belt period). Rounded down to a whole number of steps per revolution.
    pub dt: Option<f64>,
    /// Steady revolutions analysed once steady state is detected.
    pub analyse_revolutions: usize,
    /// Steady when the complex harmonics 1..=10 of two consecutive revolutions differ
    /// by less than this fraction of the largest harmonic.
    pub steady_tol: f64,
    /// Give up (ConvergenceError) after this many revolutions.
    pub max_revolutions: usize,
    /// Harmonics reported.
    pub n_harmonics: usize,
    /// Couple the contact (false: the belt on its springs alone, for checks).
    pub with_contact: bool,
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
        }
    }
}

impl RollingOptions {
    fn validate(&self) -> Result<()> {
        self.contact.validate()?;
        if self.analyse_revolutions == 0 {
            return Err(Error::invalid("revolutions", 0.0, ">= 1"));
        }
        if !(self.steady_tol.is_finite() && self.steady_tol > 0.0 && self.steady_tol < 1.0) {
            return Err(Error::invalid(
                "steady_tol",
                self.steady_tol,
                "0 < steady_tol < 1",
            ));
        }
        if self.max_revolutions < 3 {
            return Err(Error::invalid(
                "max_revolutions",
                self.max_revolutions as f64,
                ">= 3",
            ));
        }
        if self.n_harmonics == 0 {
            return Err(Error::invalid("n_harmonics", 0.0, ">= 1"));
        }
        Ok(())
    }
}

/// The coupled static state of the uniform tire at the test speed.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The tire.
    pub tire: Tire,
    /// Nominal load (N).
    pub load: f64,
    /// Travel speed V (m/s).
    pub speed: f64,
    /// Spin speed omega = V / R_e (rad/s).
    pub omega: f64,
    /// Spindle height: rim centre to road (m), held during the run.
    pub loaded_radius: f64,
    /// Nominal effective rolling radius (m), held during the run.
    pub effective_radius: f64,
    /// Static belt displacement `[x_b, z_b, theta_b]`.
    pub q0: Vector3<f64>,
    /// Contact force on the belt at the static state, model axes `[F_x, F_z, M_y]`.
    pub contact_force: Vector3<f64>,
    /// `dF_c/dq` at the static state (central differences).
    pub jacobian: Matrix3<f64>,
    /// Grid, n >= 2 kernel and uniform tread.
    pub prepared: Prepared,
    /// Static contact state (warm start of every run).
    pub state: ContactState,
    /// Static contact solution.
    pub solution: ContactSolution,
    /// Options used.
    pub options: ContactOptions,
}

fn contact_force(sol: &ContactSolution) -> Vector3<f64> {
    Vector3::new(-sol.fx, sol.fz, sol.my)
}

impl Setup {
    /// Solve the coupled static state for `load` (N) at travel speed `speed` (m/s).
    pub fn new(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<Setup> {
        tire.validate()?;
        opts.validate()?;
        positive("load", load)?;
        non_negative("speed", speed)?;
        let mut omega = speed / tire.free_radius();
        let mut prepared = Prepared::new(tire, omega, 2, opts)?;
        let mut state = ContactState::undeformed(prepared.grid.len);
        let mut shift = 0.0;
        for _ in 0..30 {
            let sol = Self::static_shift(tire, &prepared, load, opts, &mut state, &mut shift)?;
            let new_omega = speed / sol.effective_radius;
            if (new_omega - omega).abs() <= 1e-12 * omega {
                let f = contact_force(&sol);
                let q0 = Vector3::new(f[0] / tire.k_bx, f[1] / tire.k_bz, f[2] / tire.k_bt);
                let mut setup = Setup {
                    tire: *tire,
                    load,
                    speed,
                    omega,
                    loaded_radius: sol.loaded_radius - q0[1],
                    effective_radius: sol.effective_radius,
                    q0,
                    contact_force: f,
                    jacobian: Matrix3::zeros(),
                    prepared,
                    state,
                    solution: sol,
                    options: *opts,
                };
                setup.jacobian = setup.contact_jacobian()?;
                return Ok(setup);
            }
            omega = new_omega;
            prepared = Prepared::new(tire, omega, 2, opts)?;
        }
        Err(Error::NoConvergence {
            what: "speed fixed point omega = V / R_e of the coupled static state".into(),
            iterations: 30,
            residual: f64::NAN,
        })
    }

    /// Load control with R_e solved, and a secant on the tip shift s so that
    /// `s = -x_b - R theta_b` with the belt in static equilibrium on its springs.
    fn static_shift(
        tire: &Tire,
        prepared: &Prepared,
        load: f64,
        opts: &ContactOptions,
        state: &mut ContactState,
        shift: &mut f64,
    ) -> Result<ContactSolution> {
        let mismatch = |s: f64, state: &mut ContactState| -> Result<(f64, ContactSolution)> {
            let sol = solve_prepared(
                prepared,
                tire,
                Control::Load(load),
                RollingRadius::Solve,
                s,
                opts,
                state,
            )?;
            let f = contact_force(&sol);
            Ok((s + f[0] / tire.k_bx + tire.r * f[2] / tire.k_bt, sol))
        };
        let mut s0 = *shift;
        let (mut f0, mut sol) = mismatch(s0, state)?;
        // Slope estimate: a longitudinal contact stiffness of ~2e6 N/m against the
        // rim springs referred to the tread; the secant corrects it.
        let mut s1 = s0 - f0 / (1.0 + 2e6 * (1.0 / tire.k_bx + tire.r * tire.r / tire.k_bt));
        for _ in 0..40 {
            if f0.abs() < 1e-14 {
                *shift = s0;
                return Ok(sol);
            }
            let (f1, sol1) = mismatch(s1, state)?;
            sol = sol1;
            let next = if f1 != f0 {
                s1 - f1 * (s1 - s0) / (f1 - f0)
            } else {
                s1
            };
            s0 = s1;
            f0 = f1;
            s1 = next;
            if (s1 - s0).abs() < 1e-15 {
                *shift = s0;
                return Ok(sol);
            }
        }
        Err(Error::NoConvergence {
            what: "static belt slip of the coupled setup".into(),
            iterations: 40,
            residual: f0.abs(),
        })
    }

    /// Contact force on the belt `[F_x, F_z, M_y]` (model axes) for a belt state q,
    /// with R_e and omega held, for the uniform tread (or `tread` if given).
    pub fn contact_at(&self, q: &Vector3<f64>, state: &mut ContactState) -> Result<Vector3<f64>> {
        self.contact_at_height(self.loaded_radius, q, state)
    }

    /// [`Setup::contact_at`] with the spindle at `loaded_radius` instead of the setup's.
    fn contact_at_height(
        &self,
        loaded_radius: f64,
        q: &Vector3<f64>,
        state: &mut ContactState,
    ) -> Result<Vector3<f64>> {
        let d = loaded_radius + q[1];
        let s = -q[0] - self.tire.r * q[2];
        let sol = solve_prepared(
            &self.prepared,
            &self.tire,
            Control::LoadedRadius(d),
            RollingRadius::Given(self.effective_radius),
            s,
            &self.options,
            state,
        )?;
        Ok(contact_force(&sol))
    }

    fn contact_jacobian(&self) -> Result<Matrix3<f64>> {
        let mut jac = Matrix3::zeros();
        let steps = [1e-6, 1e-6, 1e-6 / self.tire.r];
        for c in 0..3 {
            let mut qp = self.q0;
            let mut qm = self.q0;
            qp[c] += steps[c];
            qm[c] -= steps[c];
            let fp = self.contact_at(&qp, &mut self.state.clone())?;
            let fm = self.contact_at(&qm, &mut self.state.clone())?;
            jac.set_column(c, &((fp - fm) / (2.0 * steps[c])));
        }
        Ok(jac)
    }

    /// Coupled static equilibrium at spindle height `loaded_radius` (R_e, omega held):
    /// returns the belt state q with `F_c(q) = K q` (chord Newton with the setup's
    /// Jacobian). The static spindle load is `k_bz q[1]`.
    pub fn static_at_spindle(&self, loaded_radius: f64) -> Result<Vector3<f64>> {
        let k = Matrix3::from_diagonal(&Vector3::new(
            self.tire.k_bx,
            self.tire.k_bz,
            self.tire.k_bt,
        ));
        let chord = (self.jacobian - k)
            .try_inverse()
            .ok_or_else(|| Error::invalid("k_bz", self.tire.k_bz, "a regular coupled stiffness"))?;
        let mut q = self.q0;
        let mut state = self.state.clone();
        for it in 1..=100 {
            let g = self.contact_at_height(loaded_radius, &q, &mut state)? - k * q;
            let dq = chord * g;
            q -= dq;
            if dq[0]
                .abs()
                .max(dq[1].abs())
                .max((dq[2] * self.tire.r).abs())
                < 1e-13
            {
                return Ok(q);
            }
            if it == 100 {
                return Err(Error::NoConvergence {
                    what: "coupled static equilibrium".into(),
                    iterations: it,
                    residual: g.norm(),
                });
            }
        }
        unreachable!()
    }

    /// Tangent vertical stiffness of the coupled static state at the fixed spindle,
    /// -dF_z/dR_l by a central difference of [`Setup::static_at_spindle`] (N/m).
    pub fn tangent_vertical_stiffness(&self) -> Result<f64> {
        let h = 2e-6;
        let up = self.static_at_spindle(self.loaded_radius + h)?;
        let down = self.static_at_spindle(self.loaded_radius - h)?;
        Ok(self.tire.k_bz * (down[1] - up[1]) / (2.0 * h))
    }
}

/// Chord-Newton contact solver for the time loop: unknowns are the nodal forces on a
/// band of nodes around the contact; the inverse Jacobian is kept across steps and
/// refreshed only when the band moves or the chord iteration slows down. Steps are
/// warm-started by quadratic extrapolation of the last three solutions.
#[derive(Debug, Clone)]
pub struct BandSolver {
    lo: usize,
    hi: usize,
    t_bb: DMatrix<f64>,
    /// T of the band in f32 for `du = T dq` in the time loop: the error this leaves
    /// in `u = T q` is linear in the drift of q since the last rebuild (< 1e-11 m
    /// here), not cumulative, and far below the 1e-10 m tolerance.
    t_fast: MatF32,
    sin_cos_phi: Vec<(f64, f64)>,
    /// `J^-1` in f32: the chord iteration only needs an approximate inverse (the
    /// residual and `du = T dq` stay in f64, so `u = T q` holds to roundoff).
    pj: MatF32,
    j_active: Vec<bool>,
    force: Vector3<f64>,
    q: DVector<f64>,
    u: DVector<f64>,
    history: Vec<(DVector<f64>, DVector<f64>)>,
    r: DVector<f64>,
    dq: DVector<f64>,
    du: DVector<f64>,
    jacs: Vec<Matrix3<f64>>,
    active: Vec<bool>,
    /// Jacobian refreshes (inversions) so far.
    pub refreshes: usize,
    /// Chord iterations so far.
    pub iterations: usize,
}

const BAND_MARGIN: usize = 4;

impl BandSolver {
    /// Start from a converged contact state.
    pub fn new(problem: &ContactProblem, road: &Road, state: &ContactState) -> Result<BandSolver> {
        let n = problem.grid.len;
        let first = state
            .active
            .iter()
            .position(|&a| a)
            .ok_or_else(no_contact)?;
        let last = state
            .active
            .iter()
            .rposition(|&a| a)
            .ok_or_else(no_contact)?;
        let mut b = BandSolver {
            lo: 0,
            hi: 0,
            t_bb: DMatrix::zeros(0, 0),
            t_fast: MatF32::default(),
            sin_cos_phi: Vec::new(),
            pj: MatF32::default(),
            j_active: Vec::new(),
            force: Vector3::zeros(),
            q: DVector::zeros(0),
            u: DVector::zeros(0),
            history: Vec::new(),
            r: DVector::zeros(0),
            dq: DVector::zeros(0),
            du: DVector::zeros(0),
            jacs: Vec::new(),
            active: Vec::new(),
            refreshes: 0,
            iterations: 0,
        };
        let (lo, hi) = (
            first.saturating_sub(BAND_MARGIN),
            (last + BAND_MARGIN).min(n - 1),
        );
        b.rebuild(problem, lo, hi);
        let nb = hi - lo + 1;
        b.q = DVector::from_fn(3 * nb, |r, _| {
            let j = lo + r / 3;
            if state.active[j] {
                problem.forces(road, j, &state.u[j]).q[r % 3]
            } else {
                0.0
            }
        });
        b.u = &b.t_bb * &b.q;
        Ok(b)
    }

    fn rebuild(&mut self, problem: &ContactProblem, lo: usize, hi: usize) {
        let (old_lo, old_hi) = (self.lo, self.hi);
        let old_q = std::mem::replace(&mut self.q, DVector::zeros(0));
        self.lo = lo;
        self.hi = hi;
        let nb = hi - lo + 1;
        self.t_bb = DMatrix::from_fn(3 * nb, 3 * nb, |r, c| {
            problem.kernel.block(lo + r / 3, lo + c / 3)[(r % 3, c % 3)]
        });
        self.q = DVector::from_fn(3 * nb, |r, _| {
            let j = lo + r / 3;
            if !old_q.is_empty() && j >= old_lo && j <= old_hi {
                old_q[3 * (j - old_lo) + r % 3]
            } else {
                0.0
            }
        });
        self.u = &self.t_bb * &self.q;
        self.t_fast = MatF32::from_dmatrix(&self.t_bb);
        self.sin_cos_phi = (lo..=hi).map(|j| problem.grid.phi(j).sin_cos()).collect();
        self.pj = MatF32::default();
        self.history.clear();
        self.r = DVector::zeros(3 * nb);
        self.dq = DVector::zeros(3 * nb);
        self.du = DVector::zeros(3 * nb);
        self.jacs = vec![Matrix3::zeros(); nb];
        self.active = vec![false; nb];
    }

    /// Quadratic (early on linear) extrapolation of the last solutions; the history
    /// holds the last three converged solutions, the newest equal to (q, u).
    fn predict(&mut self) {
        let h = &self.history;
        // Quadratic at most. With a cubic predictor the run drifted slowly over many
        // revolutions even with two corrections per step: a trailing-edge node can be
        // bistable (its tangential force switches with it), and the predictor's
        // overshoot picked the branch. The quadratic one reproduces the linear one's
        // results to 1e-7 relative and needs about two corrections per step.
        match h.len().saturating_sub(1).min(2) {
            0 => {}
            1 => {
                let (q1, u1) = &h[h.len() - 2];
                self.q = &self.q * 2.0 - q1;
                self.u = &self.u * 2.0 - u1;
            }
            _ => {
                // q_{n+1} = 3 q_n - 3 q_{n-1} + q_{n-2}; u is linear in q, so the same
                let (q1, u1) = &h[h.len() - 2];
                let (q2, u2) = &h[h.len() - 3];
                self.q = &self.q * 3.0 - q1 * 3.0 + q2;
                self.u = &self.u * 3.0 - u1 * 3.0 + u2;
            }
        }
    }

    fn remember(&mut self) {
        if self.history.len() == 3 {
            self.history.remove(0);
        }
        self.history.push((self.q.clone(), self.u.clone()));
    }

    /// Forces, Jacobians and the residual `Q - Q(U)` on the band; returns the global
    /// indices of the first and last active node.
    fn evaluate(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        frozen: Option<&Vec<bool>>,
    ) -> Option<(usize, usize)> {
        let nb = self.hi - self.lo + 1;
        self.force = Vector3::zeros();
        for i in 0..nb {
            let j = self.lo + i;
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            let f = problem.forces(road, j, &u);
            let qi = self.q.fixed_rows::<3>(3 * i).into_owned();
            self.active[i] = match frozen {
                Some(set) => set[i],
                None => f.u_s < problem.tread.h_local[j],
            };
            if self.active[i] {
                self.r.fixed_rows_mut::<3>(3 * i).copy_from(&(qi - f.q));
                self.jacs[i] = f.jac;
                self.force += node_resultant_at(self.sin_cos_phi[i], problem.radius, &u, &f);
            } else {
                self.r.fixed_rows_mut::<3>(3 * i).copy_from(&qi);
            }
        }
        let first = self.active.iter().position(|&a| a)?;
        let last = self.active.iter().rposition(|&a| a)?;
        Some((self.lo + first, self.lo + last))
    }

    fn refresh(&mut self) -> Result<()> {
        let nb = self.hi - self.lo + 1;
        let mut jm = DMatrix::<f64>::identity(3 * nb, 3 * nb);
        for i in 0..nb {
            if self.active[i] {
                let ht = self.jacs[i] * self.t_bb.rows(3 * i, 3);
                let mut dst = jm.rows_mut(3 * i, 3);
                dst -= ht;
            }
        }
        let inv = jm.try_inverse().ok_or_else(|| Error::NoConvergence {
            what: "rolling contact (singular Jacobian)".into(),
            iterations: self.iterations,
            residual: f64::NAN,
        })?;
        self.pj = MatF32::from_dmatrix(&inv);
        self.j_active = self.active.clone();
        self.refreshes += 1;
        Ok(())
    }

    /// Contact force on the belt `[F_x, F_z, M_y]` (model axes) for this road and tread.
    ///
    /// Each pass evaluates the nodal forces at the current iterate and applies the
    /// chord-Newton correction. The iterate is accepted, with the forces evaluated at
    /// it, once the last correction was below `tol` and the active set did not change
    /// (the criterion of the standalone contact solve). The inverse Jacobian is rebuilt
    /// whenever the active set differs from the one it was built for, or when the
    /// iteration contracts slowly.
    pub fn solve(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        tol: f64,
        max_iterations: usize,
    ) -> Result<Vector3<f64>> {
        let n = problem.grid.len;
        self.predict();
        let mut it = 0;
        let mut last_du = f64::INFINITY;
        let mut rebuilds_here = 0;
        let mut changes = 0;
        let mut frozen: Option<Vec<bool>> = None;
        let mut prev_set: Option<Vec<bool>> = None;
        loop {
            let Some((gf, gl)) = self.evaluate(problem, road, frozen.as_ref()) else {
                return Err(no_contact());
            };
            if gf == 0 || gl == n - 1 {
                return Err(Error::WindowEdge {
                    name: "window".into(),
                    value: problem.grid.phi(n - 1),
                    allowed: "a contact that stays inside the window (raise `window`)".into(),
                });
            }
            let at_edge = gf == self.lo || gl == self.hi;
            let too_wide = gf - self.lo > 3 * BAND_MARGIN || self.hi - gl > 3 * BAND_MARGIN;
            if (at_edge || too_wide) && rebuilds_here < 10 {
                rebuilds_here += 1;
                let lo = gf.saturating_sub(BAND_MARGIN);
                let hi = (gl + BAND_MARGIN).min(n - 1);
                self.rebuild(problem, lo, hi);
                prev_set = None;
                last_du = f64::INFINITY;
                continue;
            }
            let same_set = prev_set.as_ref() == Some(&self.active);
            if last_du < tol && same_set {
                self.remember();
                return Ok(self.force);
            }
            if prev_set.is_some() && !same_set {
                changes += 1;
                if changes >= 4 && frozen.is_none() {
                    // Cycle guard: a node on the contact boundary (u_s ~ h_local, force
                    // ~ 0) flips in and out; freeze the set and converge on it.
                    frozen = Some(self.active.clone());
                }
            }
            if it >= max_iterations {
                return Err(Error::NoConvergence {
                    what: "rolling contact chord iteration".into(),
                    iterations: it,
                    residual: last_du,
                });
            }
            let m3 = 3 * (self.hi - self.lo + 1);
            if self.pj.is_empty() || self.active != self.j_active {
                self.refresh()?;
            }
            self.pj
                .gemv_top(m3, self.r.as_slice(), self.dq.as_mut_slice());
            self.t_fast
                .gemv_top(m3, self.dq.as_slice(), self.du.as_mut_slice());
            let mut m = max_scaled(self.du.as_slice(), problem.radius);
            if it >= 2 && m > 0.3 * last_du {
                self.refresh()?;
                self.pj
                    .gemv_top(m3, self.r.as_slice(), self.dq.as_mut_slice());
                self.t_fast
                    .gemv_top(m3, self.dq.as_slice(), self.du.as_mut_slice());
                m = max_scaled(self.du.as_slice(), problem.radius);
            }
            self.q -= &self.dq;
            self.u -= &self.du;
            it += 1;
            self.iterations += 1;
            if m < tol && same_set {
                // This correction is below tolerance and the active set held over two
                // evaluations: the forces evaluated just before it are converged to
                // within one sub-tolerance correction (~K * 1e-10 m); accept them
                // rather than paying for another evaluation.
                self.remember();
                return Ok(self.force);
            }
            last_du = m;
            prev_set = Some(self.active.clone());
        }
    }
}

/// max |v| with every third entry (rotations) weighted by the radius; infinite if
/// any entry is not finite.
fn max_scaled(v: &[f64], radius: f64) -> f64 {
    let mut m = 0.0_f64;
    for (k, x) in v.iter().enumerate() {
        let a = if k % 3 == 2 { x * radius } else { *x }.abs();
        if !a.is_finite() {
            return f64::INFINITY;
        }
        m = m.max(a);
    }
    m
}

fn no_contact() -> Error {
    Error::LiftOff {
        name: "load".into(),
        value: 0.0,
        allowed: "a load that keeps the tread on the road during the run".into(),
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

/// Simulate the rolling tire with the given non-uniformities until the spindle-force
/// harmonics are steady, then analyse `analyse_revolutions` whole revolutions.
pub fn simulate(setup: &Setup, nu: &NonUniformity, opts: &RollingOptions) -> Result<Simulation> {
    opts.validate()?;
    nu.validate()?;
    if setup.omega <= 0.0 {
        return Err(Error::invalid(
            "speed",
            setup.speed,
            "> 0 m/s for a rolling simulation",
        ));
    }
    let tire = &setup.tire;
    let omega = setup.omega;
    let (m_a, theta_a, r_ua) = match &nu.unbalance {
        Some(u) => (u.mass, u.angle, u.radius.unwrap_or(setup.effective_radius)),
        None => (0.0, 0.0, setup.effective_radius),
    };
    let ring = RigidRing::new(tire, m_a, r_ua);
    let jac = if opts.with_contact {
        setup.jacobian
    } else {
        Matrix3::zeros()
    };
    let w = ring.coupled_frequencies(&jac);
    let w_max = w[2];
    let dt_max = 2.0 * PI / w_max / 10.0;
    let t_rev = 2.0 * PI / omega;
    let dt_req = match opts.dt {
        Some(dt) => {
            if !(dt.is_finite() && dt > 0.0 && dt <= dt_max) {
                return Err(Error::invalid(
                    "dt",
                    dt,
                    format!(
                        "0 < dt <= {dt_max:.4e} s (a tenth of the period of the highest coupled belt mode, {:.1} Hz)",
                        w_max / (2.0 * PI)
                    ),
                ));
            }
            dt
        }
        None => 1e-4_f64.min(t_rev / 360.0).min(dt_max),
    };
    let per_rev = (t_rev / dt_req - 1e-9).ceil() as usize;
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
                *h = tire.h0 + y;
            }
        }
        if !stiff_zero {
            stiff.eval_grid(theta0, grid.dphi, &mut scratch);
            for (k, e) in tread.k_n.iter_mut().zip(&scratch) {
                *k = tire.k_tread_n * ds * (1.0 + e);
            }
        }
    };
    let f_unbalance = |t: f64, theta_b: f64| -> Vector3<f64> {
        let (s, c) = (theta_a + omega * t + theta_b).sin_cos();
        let a = m_a * r_ua * omega * omega;
        Vector3::new(a * s, -a * c, 0.0)
    };
    let f_counter = |t: f64| -> Vector3<f64> {
        if nu.counterbalance {
            let (s, c) = (theta_a + omega * t).sin_cos();
            let a = m_a * r_ua * omega * omega;
            Vector3::new(-a * s, a * c, 0.0)
        } else {
            Vector3::zeros()
        }
    };
    let road_for = |q: &Vector3<f64>| Road {
        distance: setup.loaded_radius + q[1],
        effective_radius: setup.effective_radius,
        tip_shift: -q[0] - tire.r * q[2],
    };
    let tol = opts.contact.tol;
    let max_it = opts.contact.max_iterations;

    let q0 = if opts.with_contact {
        setup.q0
    } else {
        Vector3::zeros()
    };
    update_tread(&mut tread, 0.0, q0[2]);
    let mut band = None;
    let contact =
        |tread: &Tread, q: &Vector3<f64>, band: &mut Option<BandSolver>| -> Result<Vector3<f64>> {
            if !opts.with_contact {
                return Ok(Vector3::zeros());
            }
            let problem = ContactProblem {
                kernel: &setup.prepared.kernel,
                grid: &grid,
                tread,
                radius: tire.r,
            };
            let road = road_for(q);
            if band.is_none() {
                *band = Some(BandSolver::new(&problem, &road, &setup.state)?);
            }
            band.as_mut()
                .expect("set above")
                .solve(&problem, &road, tol, max_it)
        };
    let clock = std::time::Instant::now();
    let f0 = contact(&tread, &q0, &mut band)? + f_unbalance(0.0, q0[2]);
    let mut st: RingState = nm.initial(q0, Vector3::zeros(), f0);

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
    let mut prev: Option<Vec<Vec<(f64, f64)>>> = None;
    let mut steady_at: Option<usize> = None;
    let mut rev = 0;
    let mut step = 0usize;
    while rev < opts.max_revolutions {
        for _ in 0..per_rev {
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
        if let Some(s) = steady_at {
            if rev >= s + opts.analyse_revolutions {
                break;
            }
            continue;
        }
        let start = (rev - 1) * per_rev;
        let cur: Vec<Vec<(f64, f64)>> = (0..3)
            .map(|c| complex_harmonics(&hist[c][start..start + per_rev], per_rev, nh))
            .collect();
        if let Some(p) = &prev {
            let mut diff = 0.0_f64;
            let mut scale = 0.0_f64;
            for c in 0..3 {
                // moments are compared as forces at the ring radius
                let w = if c == 2 { 1.0 / tire.r } else { 1.0 };
                for k in 0..nh {
                    let (a, b) = cur[c][k];
                    let (pa, pb) = p[c][k];
                    diff = diff.max(w * (a - pa).hypot(b - pb));
                    scale = scale.max(w * a.hypot(b));
                }
            }
            // absolute floor: 1e-8 of the load, the level of the contact tolerance
            // (1e-10 m against a contact stiffness of ~3e5 N/m)
            if rev >= 3 && diff <= opts.steady_tol * scale + 1e-8 * setup.load {
                steady_at = Some(rev);
            }
        }
        prev = Some(cur);
    }
    let Some(s) = steady_at.filter(|&s| rev >= s + opts.analyse_revolutions) else {
        return Err(Error::NoConvergence {
            what: "steady state of the rolling simulation".into(),
            iterations: rev,
            residual: f64::NAN,
        });
    };
    let a = s * per_rev;
    let b = a + opts.analyse_revolutions * per_rev;
    let window = |v: &Vec<f64>| v[a..b].to_vec();
    let fx = window(&hist[0]);
    let fz = window(&hist[1]);
    let my = window(&hist[2]);
    let (iterations, refreshes) = band
        .as_ref()
        .map_or((0, 0), |b| (b.iterations, b.refreshes));
    Ok(Simulation {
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
        iterations_per_step: iterations as f64 / step.max(1) as f64,
        refreshes,
        stepping_seconds: clock.elapsed().as_secs_f64(),
    })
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
