//! The chord-Newton band solver of the time loop (SPEC §5): unknowns are the nodal
//! forces on a band of nodes around the contact, with the inverse Jacobian kept across
//! steps. Its active set moves by the same update and cycle guard as every contact
//! iteration ([`ActiveSetGuard`]).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::newton::{ActiveSetGuard, ContactProblem, ContactState};
use super::tread::{Road, node_resultant_at};
use crate::error::{Error, Result};
use crate::linalg::MatF32;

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
    /// here), not cumulative, and far below the 1e-10 m tolerance. (Its sums stay in
    /// f64: f32 sums would add up over the steps and moved the harmonics by 2e-6.)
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
    /// `r` in f32 for `J^-1 r`.
    r32: Vec<f32>,
    dq: DVector<f64>,
    du: DVector<f64>,
    jacs: Vec<Matrix3<f64>>,
    active: Vec<bool>,
    /// Jacobian refreshes (inversions) so far.
    pub refreshes: usize,
    /// Chord iterations so far.
    pub iterations: usize,
    /// Last measured contraction of the chord iteration (ratio of two successive
    /// corrections), `None` until measured.
    contraction: Option<f64>,
    /// Steps accepted on the contraction estimate since it was last measured.
    since_measured: usize,
}

/// Floor of the contraction estimate (measured: ~0.003 typical, 0.01 at the 99th
/// percentile for the paper's tire at 120 km/h).
const CONTRACTION_FLOOR: f64 = 0.05;
/// Measure the contraction again at least every this many steps.
const MEASURE_EVERY: usize = 8;

const BAND_MARGIN: usize = 4;

impl BandSolver {
    /// Start from a converged contact state.
    pub fn new(problem: &ContactProblem, road: &Road, state: &ContactState) -> Result<BandSolver> {
        let n = problem.grid.len;
        let first = state
            .active
            .iter()
            .position(|&a| a)
            .ok_or_else(|| no_contact(road))?;
        let last = state
            .active
            .iter()
            .rposition(|&a| a)
            .ok_or_else(|| no_contact(road))?;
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
            r32: Vec::new(),
            dq: DVector::zeros(0),
            du: DVector::zeros(0),
            jacs: Vec::new(),
            active: Vec::new(),
            refreshes: 0,
            iterations: 0,
            contraction: None,
            since_measured: 0,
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

    /// Forget the solutions the predictor extrapolates (after a jump of the belt
    /// state, which they know nothing of); the next step starts from the current
    /// iterate.
    pub fn forget_history(&mut self) {
        self.history.clear();
    }

    /// The current iterate as a full contact state: `U = T Q` at every node for the
    /// band's nodal forces, and the band's active set (a check against
    /// [`ContactProblem::solve`] from the same state).
    pub fn state(&self, problem: &ContactProblem) -> ContactState {
        let band: Vec<usize> = (self.lo..=self.hi).collect();
        let q: Vec<Vector3<f64>> = (0..band.len())
            .map(|i| self.q.fixed_rows::<3>(3 * i).into_owned())
            .collect();
        let mut active = vec![false; problem.grid.len];
        for (i, &a) in self.active.iter().enumerate() {
            active[self.lo + i] = a;
        }
        ContactState {
            u: problem.displacements(&band, &q),
            active,
        }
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
                for (x, x1) in self.q.iter_mut().zip(q1.iter()) {
                    *x = *x * 2.0 - x1;
                }
                for (x, x1) in self.u.iter_mut().zip(u1.iter()) {
                    *x = *x * 2.0 - x1;
                }
            }
            _ => {
                // q_{n+1} = 3 q_n - 3 q_{n-1} + q_{n-2}; u is linear in q, so the same
                let (q1, u1) = &h[h.len() - 2];
                let (q2, u2) = &h[h.len() - 3];
                for ((x, x1), x2) in self.q.iter_mut().zip(q1.iter()).zip(q2.iter()) {
                    *x = *x * 3.0 - x1 * 3.0 + x2;
                }
                for ((x, x1), x2) in self.u.iter_mut().zip(u1.iter()).zip(u2.iter()) {
                    *x = *x * 3.0 - x1 * 3.0 + x2;
                }
            }
        }
    }

    fn remember(&mut self) {
        if self.history.len() == 3 {
            // reuse the oldest entry's storage
            let mut oldest = self.history.remove(0);
            oldest.0.copy_from(&self.q);
            oldest.1.copy_from(&self.u);
            self.history.push(oldest);
        } else {
            self.history.push((self.q.clone(), self.u.clone()));
        }
    }

    /// Forces, Jacobians and the residual `Q - Q(U)` on the band, on the active set
    /// `guarded` when given (else the one the contact condition gives); returns the
    /// global indices of the first and last active node.
    fn evaluate(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        guarded: Option<&[bool]>,
    ) -> Option<(usize, usize)> {
        let nb = self.hi - self.lo + 1;
        self.force = Vector3::zeros();
        for i in 0..nb {
            let j = self.lo + i;
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            let f = problem.forces_at(road, j, self.sin_cos_phi[i], &u, false);
            let qi = self.q.fixed_rows::<3>(3 * i).into_owned();
            self.active[i] = match guarded {
                Some(set) => set[i],
                None => f.u_s < problem.tread.h_local[j],
            };
            if self.active[i] {
                self.r.fixed_rows_mut::<3>(3 * i).copy_from(&(qi - f.q));
                self.force += node_resultant_at(self.sin_cos_phi[i], problem.radius, &u, &f);
            } else {
                self.r.fixed_rows_mut::<3>(3 * i).copy_from(&qi);
            }
        }
        let first = self.active.iter().position(|&a| a)?;
        let last = self.active.iter().rposition(|&a| a)?;
        Some((self.lo + first, self.lo + last))
    }

    /// Rebuild `J^-1` at the iterate of the last evaluation, its active set held.
    fn refresh(&mut self, problem: &ContactProblem, road: &Road) -> Result<()> {
        let radius = problem.radius;
        let nb = self.hi - self.lo + 1;
        for i in (0..nb).filter(|&i| self.active[i]) {
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            self.jacs[i] = problem
                .forces_at(road, self.lo + i, self.sin_cos_phi[i], &u, true)
                .jac;
        }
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
            residual: max_scaled(self.r.as_slice(), radius),
        })?;
        self.pj = MatF32::from_dmatrix(&inv);
        self.j_active = self.active.clone();
        self.refreshes += 1;
        Ok(())
    }

    /// The chord correction `dq = J^-1 r` in f32 arithmetic (`J^-1` is approximate
    /// anyway: its rounding only changes the contraction of the iteration), and
    /// `du = T dq` with f64 sums (`u = T q` holds to roundoff).
    fn correction(&mut self, m3: usize) {
        self.r32.clear();
        self.r32.extend(self.r.iter().map(|&v| v as f32));
        self.pj.gemv_top_f32(m3, &self.r32, self.dq.as_mut_slice());
        self.t_fast
            .gemv_top(m3, self.dq.as_slice(), self.du.as_mut_slice());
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
        // the active set of the last accepted step (none right after a rebuild)
        let mut accepted_set = (!self.history.is_empty()).then(|| self.active.clone());
        self.predict();
        let mut it = 0;
        let mut last_du = f64::INFINITY;
        let mut rebuilds_here = 0;
        let mut guard: Option<ActiveSetGuard> = None;
        let mut prev_set: Option<Vec<bool>> = None;
        loop {
            let Some((mut gf, mut gl)) = self.evaluate(problem, road, None) else {
                return Err(no_contact(road));
            };
            if let Some(prev) = prev_set.as_ref()
                && *prev != self.active
            {
                // The active-set update and cycle guard of every contact iteration
                // (a node on the contact boundary, u_s ~ h_local with a vanishing
                // force, can flip in and out): evaluate again on the guarded set
                // when it differs from the proposed one.
                let proposed = self.active.clone();
                let (lo, u) = (self.lo, &self.u);
                let update = guard
                    .get_or_insert_with(|| ActiveSetGuard::new(prev))
                    .update(prev, proposed, |i| {
                        problem
                            .gap(road, lo + i, &u.fixed_rows::<3>(3 * i).into_owned())
                            .abs()
                    });
                if update.next != self.active {
                    let Some(ends) = self.evaluate(problem, road, Some(&update.next)) else {
                        return Err(no_contact(road));
                    };
                    (gf, gl) = ends;
                }
            }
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
                accepted_set = None;
                guard = None;
                last_du = f64::INFINITY;
                continue;
            }
            let same_set = prev_set.as_ref() == Some(&self.active);
            if last_du < tol && same_set {
                self.remember();
                return Ok(self.force);
            }
            // The chord iteration converges linearly: the next correction would be about
            // contraction x the last one. When that is well below the tolerance, the
            // forces just evaluated are converged; accept them without computing it
            // (the contraction is measured again every few steps).
            if same_set
                && self.since_measured < MEASURE_EVERY
                && self
                    .contraction
                    .is_some_and(|c| c.max(CONTRACTION_FLOOR) * last_du < 0.5 * tol)
            {
                self.since_measured += 1;
                self.remember();
                return Ok(self.force);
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
                self.refresh(problem, road)?;
            }
            self.correction(m3);
            let mut m = max_scaled(self.du.as_slice(), problem.radius);
            if it >= 2 && m > 0.3 * last_du {
                self.refresh(problem, road)?;
                self.correction(m3);
                m = max_scaled(self.du.as_slice(), problem.radius);
            }
            if same_set && last_du.is_finite() && last_du > 0.0 {
                self.contraction = Some(m / last_du);
                self.since_measured = 0;
            }
            self.q -= &self.dq;
            self.u -= &self.du;
            it += 1;
            self.iterations += 1;
            // at the first evaluation of a step: the set held since the last accepted step
            let held = same_set || (it == 1 && accepted_set.as_ref() == Some(&self.active));
            if m < tol && held {
                // This correction is below tolerance and the active set held over two
                // evaluations (or, at the predicted iterate, since the last accepted
                // step): the forces evaluated just before it are converged to within
                // one sub-tolerance correction (~K * 1e-10 m); accept them rather than
                // paying for another evaluation. (At low speed the predictor alone
                // is that close: one evaluation per step.)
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

fn no_contact(road: &Road) -> Error {
    Error::LiftOff {
        name: "loaded_radius".into(),
        value: road.distance,
        allowed: "a road close enough to keep the tread in contact".into(),
    }
}
