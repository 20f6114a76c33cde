//! The chord-Newton band solver of the time loop (SPEC §5): unknowns are the nodal
//! forces on a band of nodes around the contact, with the chord matrix kept across
//! steps. Its active set moves by the same update and cycle guard as every contact
//! iteration ([`ActiveSetGuard`]).
//!
//! One chord correction is one matrix–vector product. With `H` the block-diagonal
//! node Jacobians of the chord matrix (zero blocks for inactive nodes) and
//! `J = I - H T`, the correction `dq = J^-1 r` satisfies `dq = r + H (T dq)`: the band
//! keeps `K = T J^-1` (rebuilt at each refresh, which is rare) and computes
//! `du = K r`, then `dq = r + H du` node by node — the same correction as
//! `dq = J^-1 r`, `du = T dq`, for one product instead of two. Only the columns where
//! `r` is non-zero (the nodes in contact, and one that just left it) take part. The
//! f32 arithmetic of `K r` leaves `u` off `T q` by ~1e-6 of the corrections; every
//! few corrections `u` is set again from `q` by the f64 product with `T` in f32 (whose
//! error is linear in the drift of `q` since the band was built, not cumulative).
//!
//! A step is accepted after its first correction when the active set held and the
//! next correction is estimated (from the measured contraction) to be far below the
//! tolerance: the iterate after the correction is the solution to within that
//! estimate, and its contact force is the resultant of its nodal forces
//! ([`BandSolver::resultant`]), so one force evaluation per step suffices.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::newton::{ActiveSetGuard, ContactProblem, ContactState};
use super::tread::Road;
use crate::error::{Error, Result};
use crate::linalg::{Lu, MatF32};

/// Chord-Newton contact solver for the time loop: unknowns are the nodal forces on a
/// band of nodes around the contact; the chord matrix is kept across steps and
/// refreshed only when the active set changes or the chord iteration slows down.
/// Steps are warm-started by quadratic extrapolation of the last three solutions.
#[derive(Debug, Clone)]
pub struct BandSolver {
    lo: usize,
    hi: usize,
    t_bb: DMatrix<f64>,
    /// T of the band in f32, for setting `u = T q` again with f64 sums
    /// ([`BandSolver::sync`]): with `u_offset`, `u = T q_0 + T_f32 (q - q_0)` for the
    /// forces `q_0` at the last rebuild, whose error is linear in the drift of q since
    /// then (< 1e-11 m here), not cumulative, and far below the 1e-10 m tolerance.
    /// (Its sums stay in f64: f32 sums held over the steps moved the harmonics by 2e-6.)
    t_fast: MatF32,
    /// `(T - T_f32) q_0` at the last rebuild.
    u_offset: DVector<f64>,
    sin_cos_phi: Vec<(f64, f64)>,
    /// `K = T J^-1` in f32 at the last refresh: the chord iteration only needs an
    /// approximate Jacobian (the residual stays in f64, so it converges to the
    /// solution whatever the rounding of K).
    k_fast: MatF32,
    /// `K` in f64, for updating it when nodes enter or leave the active set.
    k_full: DMatrix<f64>,
    /// The node Jacobians (`H`) and active set K was built with.
    h_jacs: Vec<Matrix3<f64>>,
    j_active: Vec<bool>,
    q: DVector<f64>,
    u: DVector<f64>,
    /// The last (up to three) accepted solutions (q, u), the newest equal to the iterate.
    history: Vec<(DVector<f64>, DVector<f64>)>,
    r: DVector<f64>,
    /// `r` in f32, padded to the stride of `k_fast`, for `K r`.
    r32: Vec<f32>,
    dq: DVector<f64>,
    du: DVector<f64>,
    /// The gap `u_s - h_local` of each band node at the last evaluation.
    gaps: Vec<f64>,
    active: Vec<bool>,
    /// Jacobian refreshes (inversions) so far.
    pub refreshes: usize,
    /// Nodes that entered or left the chord matrix's active set by a rank-3 update
    /// of `K` (no inversion) so far.
    pub set_updates: usize,
    /// Chord iterations so far.
    pub iterations: usize,
    /// Force evaluations of the band so far.
    pub evaluations: usize,
    /// The last measured contractions of the chord iteration (ratios of two
    /// successive corrections within a step), newest last; empty until measured.
    contractions: Vec<f64>,
    /// Steps accepted on the contraction estimate since it was last measured.
    since_measured: usize,
    /// Corrections since `u` was last set from `q`, and the sum of their sizes (m).
    since_sync: usize,
    drift: f64,
}

/// A read-only view of the band's nodes ([`BandSolver::nodes`]).
#[derive(Debug, Clone, Copy)]
pub struct BandNodes<'a> {
    /// Global grid index of the band's first node.
    pub first: usize,
    /// Active (in contact) per band node.
    pub active: &'a [bool],
    /// Gap `u_s - h_local` per band node at the last evaluation (m; < 0 in contact).
    pub gaps: &'a [f64],
    /// Nodal generalised forces `[q_u, q_v, q_beta]` per band node (N/m).
    pub forces: &'a [f64],
}

/// Floor of the contraction estimate, the largest of the last [`CONTRACTIONS_KEPT`]
/// measured (for the paper's tire measured 0.002 typical, 0.009 at most at 120 and
/// 200 km/h; 0.013-0.014 at 10 km/h, where the measured value is the estimate).
/// Accepting a step when the estimate times its last correction is below `tol / 2`
/// keeps its iterate's error below the standalone criterion's (the iterate before a
/// correction below `tol`).
const CONTRACTION_FLOOR: f64 = 0.01;
const CONTRACTIONS_KEPT: usize = 4;
/// Measure the contraction again at least every this many steps.
const MEASURE_EVERY: usize = 8;
/// Set `u = T q` again after this many steps, or once the corrections since add up
/// to this much (m): each f32 correction `du = K r` leaves `u` off `T q` by ~1.5e-7
/// of its size (measured), and the quadratic predictor carries such an error on with
/// growth ~n^2/2 over n steps.
const SYNC_EVERY: usize = 32;
const SYNC_DRIFT: f64 = 1e-8;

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
            u_offset: DVector::zeros(0),
            sin_cos_phi: Vec::new(),
            k_fast: MatF32::default(),
            k_full: DMatrix::zeros(0, 0),
            h_jacs: Vec::new(),
            j_active: Vec::new(),
            q: DVector::zeros(0),
            u: DVector::zeros(0),
            history: Vec::new(),
            r: DVector::zeros(0),
            r32: Vec::new(),
            dq: DVector::zeros(0),
            du: DVector::zeros(0),
            gaps: Vec::new(),
            active: Vec::new(),
            refreshes: 0,
            set_updates: 0,
            iterations: 0,
            evaluations: 0,
            contractions: Vec::new(),
            since_measured: 0,
            since_sync: 0,
            drift: 0.0,
        };
        let (lo, hi) = (
            first.saturating_sub(BAND_MARGIN),
            (last + BAND_MARGIN).min(n - 1),
        );
        let nb = hi - lo + 1;
        let q = DVector::from_fn(3 * nb, |r, _| {
            let j = lo + r / 3;
            if state.active[j] {
                problem.forces(road, j, &state.u[j]).q[r % 3]
            } else {
                0.0
            }
        });
        b.lo = lo;
        b.hi = hi;
        b.q = q;
        b.rebuild(problem, lo, hi);
        Ok(b)
    }

    /// Forget the solutions the predictor extrapolates (after a jump of the belt
    /// state, which they know nothing of); the next step starts from the current
    /// iterate.
    pub fn forget_history(&mut self) {
        self.history.clear();
        self.sync();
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

    /// The band after the last solve, for the out-of-plane model (read only): the
    /// global index of its first node, each node's active flag, its gap
    /// `u_s - h_local` at the last evaluation (m) and its nodal generalised forces
    /// `[q_u, q_v, q_beta]` (N/m, three per node).
    pub fn nodes(&self) -> BandNodes<'_> {
        BandNodes {
            first: self.lo,
            active: &self.active,
            gaps: &self.gaps,
            forces: self.q.as_slice(),
        }
    }

    /// How far the band's displacements are off `T q` for its nodal forces, in f64
    /// (max over the band, rotations as R beta; m): the consistency the time loop keeps.
    pub fn consistency(&self, radius: f64) -> f64 {
        let exact = &self.t_bb * &self.q;
        max_scaled((&self.u - exact).as_slice(), radius)
    }

    /// Move the band to the nodes `lo..=hi` (the forces of nodes that stay are kept,
    /// new ones start at zero) and set `u = T q`.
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
        let mut fast = DVector::zeros(3 * nb);
        self.t_fast
            .gemv(0, 3 * nb, self.q.as_slice(), fast.as_mut_slice());
        self.u_offset = &self.u - fast;
        self.since_sync = 0;
        self.drift = 0.0;
        self.sin_cos_phi = (lo..=hi).map(|j| problem.grid.phi(j).sin_cos()).collect();
        self.k_fast = MatF32::default();
        self.history.clear();
        self.r = DVector::zeros(3 * nb);
        self.dq = DVector::zeros(3 * nb);
        self.du = DVector::zeros(3 * nb);
        self.gaps = vec![0.0; nb];
        self.active = vec![false; nb];
    }

    /// Set `u = T q` again from the nodal forces (f64 sums) in every kept solution and
    /// the iterate (the newest of them, if any), undoing the rounding the f32 corrections left.
    /// All of them: the predictor extrapolates the kept solutions, and the consistency
    /// `u - T q` with them (a correction changes `u` and `q` together and leaves it as
    /// it is), so that an error in one would grow over the steps.
    fn sync(&mut self) {
        let m3 = self.q.len();
        for (q, u) in &mut self.history {
            self.t_fast.gemv(0, m3, q.as_slice(), u.as_mut_slice());
            *u += &self.u_offset;
        }
        match self.history.last() {
            Some((_, u)) => self.u.copy_from(u),
            None => {
                self.t_fast
                    .gemv(0, m3, self.q.as_slice(), self.u.as_mut_slice());
                self.u += &self.u_offset;
            }
        }
        self.since_sync = 0;
        self.drift = 0.0;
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

    /// Accept the current iterate: keep it for the predictor, set `u = T q` again when due.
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
        self.since_sync += 1;
        if self.since_sync >= SYNC_EVERY || self.drift > SYNC_DRIFT {
            self.sync();
        }
    }

    /// Forces and the residual `Q - Q(U)` on the band, on the active set `guarded`
    /// when given (else the one the contact condition gives); returns the global
    /// indices of the first and last active node.
    fn evaluate(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        guarded: Option<&[bool]>,
    ) -> Option<(usize, usize)> {
        self.evaluations += 1;
        let nb = self.hi - self.lo + 1;
        for i in 0..nb {
            let j = self.lo + i;
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            let f = problem.forces_at(road, j, self.sin_cos_phi[i], &u, false);
            let qi = self.q.fixed_rows::<3>(3 * i).into_owned();
            self.gaps[i] = f.u_s - problem.tread.h_local[j];
            self.active[i] = match guarded {
                Some(set) => set[i],
                None => self.gaps[i] < 0.0,
            };
            let r = if self.active[i] { qi - f.q } else { qi };
            self.r.fixed_rows_mut::<3>(3 * i).copy_from(&r);
        }
        let first = self.active.iter().position(|&a| a)?;
        let last = self.active.iter().rposition(|&a| a)?;
        Some((self.lo + first, self.lo + last))
    }

    /// Contact force on the belt `[F_x, F_z, M_y]` (model axes) of the nodal forces
    /// of the iterate on the active set: those of the last evaluation (`Q(U) = q - r`)
    /// when `evaluated`, else the iterate's own `q`. The force of node j is
    /// `F_x = R (q_u sin phi + q_v cos phi)`, `F_z = R (q_v sin phi - q_u cos phi)`
    /// (the tread force `F_n`, `F_t` at eta = phi + beta, resolved at phi), with the
    /// moment `p_x F_z - p_z F_x + R^2 q_beta` about the ring centre: the same
    /// resultant as [`super::tread::node_resultant_at`] of the node's forces.
    fn resultant(&self, radius: f64, evaluated: bool) -> Vector3<f64> {
        let mut force = Vector3::zeros();
        for (i, &(sp, cp)) in self.sin_cos_phi.iter().enumerate() {
            if !self.active[i] {
                continue;
            }
            let mut q = self.q.fixed_rows::<3>(3 * i).into_owned();
            if evaluated {
                q -= self.r.fixed_rows::<3>(3 * i);
            }
            let u = self.u.fixed_rows::<3>(3 * i);
            let fx = radius * (q[0] * sp + q[1] * cp);
            let fz = radius * (q[1] * sp - q[0] * cp);
            let px = (radius + u[0]) * sp + u[1] * cp;
            let pz = -(radius + u[0]) * cp + u[1] * sp;
            force += Vector3::new(fx, fz, px * fz - pz * fx + q[2] * radius * radius);
        }
        force
    }

    /// Whether the contact condition at the corrected iterate proposes the set it did at
    /// the last evaluation: only nodes whose gap was within reach of their correction
    /// are evaluated again (the gap moves by at most |du| + |dv| + |v_s dbeta|).
    fn set_holds_after_correction(&self, problem: &ContactProblem, road: &Road) -> bool {
        (0..self.gaps.len()).all(|i| {
            let d = self.du.fixed_rows::<3>(3 * i);
            let reach = 2.0 * (d[0].abs() + d[1].abs() + problem.radius * d[2].abs());
            if self.gaps[i].abs() > reach {
                return true;
            }
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            (problem.gap(road, self.lo + i, &u) < 0.0) == (self.gaps[i] < 0.0)
        })
    }

    /// Rebuild the chord matrix `K = T J^-1` at the iterate of the last evaluation, its
    /// active set held.
    fn refresh(&mut self, problem: &ContactProblem, road: &Road) -> Result<()> {
        let radius = problem.radius;
        let nb = self.hi - self.lo + 1;
        self.h_jacs.clear();
        self.h_jacs.resize(nb, Matrix3::zeros());
        for i in (0..nb).filter(|&i| self.active[i]) {
            let u = self.u.fixed_rows::<3>(3 * i).into_owned();
            self.h_jacs[i] = problem
                .forces_at(road, self.lo + i, self.sin_cos_phi[i], &u, true)
                .jac;
        }
        let mut jm = DMatrix::<f64>::identity(3 * nb, 3 * nb);
        for i in (0..nb).filter(|&i| self.active[i]) {
            let ht = self.h_jacs[i] * self.t_bb.rows(3 * i, 3);
            let mut dst = jm.rows_mut(3 * i, 3);
            dst -= ht;
        }
        // K = T J^-1 from J^T K^T = T^T: one blocked LU and the substitutions, without
        // the inverse and the product (nalgebra's inverse was half the run time where
        // K is refreshed often: 9 kN with 3 mm of run-out)
        let singular = || Error::NoConvergence {
            what: "rolling contact (singular Jacobian)".into(),
            iterations: self.iterations,
            residual: max_scaled(self.r.as_slice(), radius),
        };
        let k_t = Lu::new_transposed(&jm)
            .solve_matrix(&self.t_bb.transpose())
            .ok_or_else(singular)?;
        self.k_full = k_t.transpose();
        self.k_fast = MatF32::from_dmatrix(&self.k_full);
        self.r32 = vec![0.0; self.k_fast.stride()];
        self.j_active.clone_from(&self.active);
        self.refreshes += 1;
        Ok(())
    }

    /// Move the chord matrix to the active set of the last evaluation when only a few
    /// nodes entered or left it (the usual change: one node at an edge of the contact):
    /// node c's block of `H` changes by `D` (its Jacobian at the iterate entering, minus
    /// the one K holds leaving), `J' = J - E_c D T_c` with `T_c` its rows of `T`, and by
    /// the Woodbury identity `K' = T J'^-1 = K + K_{:,c} D (I - K_cc D)^-1 K_{c,:}`:
    /// a rank-3 update of K in f64, O(n^2) instead of an inversion. The other nodes keep
    /// their blocks of `H` (a chord matrix; a slow contraction refreshes them all).
    /// Returns false, K untouched, when more nodes changed or a 3x3 factor is singular.
    fn update_set(&mut self, problem: &ContactProblem, road: &Road) -> bool {
        const MAX_CHANGED: usize = 3;
        let changed: Vec<usize> = (0..self.active.len())
            .filter(|&i| self.active[i] != self.j_active[i])
            .collect();
        if changed.is_empty() || changed.len() > MAX_CHANGED {
            return false;
        }
        for &c in &changed {
            let new_jac = if self.active[c] {
                let u = self.u.fixed_rows::<3>(3 * c).into_owned();
                problem
                    .forces_at(road, self.lo + c, self.sin_cos_phi[c], &u, true)
                    .jac
            } else {
                Matrix3::zeros()
            };
            let d = new_jac - self.h_jacs[c];
            let k_cc: Matrix3<f64> = self.k_full.fixed_view::<3, 3>(3 * c, 3 * c).into_owned();
            let Some(s_inv) = (Matrix3::identity() - k_cc * d).try_inverse() else {
                return false;
            };
            let left = self.k_full.columns(3 * c, 3) * (d * s_inv);
            let right = self.k_full.rows(3 * c, 3).into_owned();
            self.k_full.gemm(1.0, &left, &right, 1.0);
            self.h_jacs[c] = new_jac;
            self.j_active[c] = self.active[c];
            self.set_updates += 1;
        }
        self.k_fast = MatF32::from_dmatrix(&self.k_full);
        true
    }

    /// The chord correction: `du = K r` in f32 arithmetic over the columns where `r`
    /// is non-zero, then `dq = r + H du` node by node (f64).
    fn correction(&mut self) {
        let mut span: Option<(usize, usize)> = None;
        for (k, (x, &v)) in self.r32.iter_mut().zip(self.r.iter()).enumerate() {
            *x = v as f32;
            if *x != 0.0 {
                span = Some((span.map_or(k, |s| s.0), k + 1));
            }
        }
        let block = MatF32::BLOCK;
        let (c0, c1) = span.map_or((0, 0), |(a, b)| {
            (
                a / block * block,
                (b.div_ceil(block) * block).min(self.r32.len()),
            )
        });
        self.k_fast
            .gemv_span_f32(c0, c1, &self.r32, self.du.as_mut_slice());
        for (i, h) in self.h_jacs.iter().enumerate() {
            let r = self.r.fixed_rows::<3>(3 * i);
            let dq = if self.j_active[i] {
                r + h * self.du.fixed_rows::<3>(3 * i)
            } else {
                r.into_owned()
            };
            self.dq.fixed_rows_mut::<3>(3 * i).copy_from(&dq);
        }
    }

    /// Contact force on the belt `[F_x, F_z, M_y]` (model axes) for this road and tread.
    ///
    /// Each pass evaluates the nodal forces at the current iterate and applies the
    /// chord-Newton correction. The iterate is accepted, with the forces evaluated at
    /// it, once the last correction was below `tol` and the active set did not change
    /// (the criterion of the standalone contact solve) or once the next correction is
    /// estimated from the measured contraction to be below `tol / 2`. After a
    /// correction whose active set held (at the first evaluation of a step: since the
    /// last accepted step) and holds at the corrected iterate, the corrected iterate
    /// is accepted with the resultant of its nodal forces when that correction was
    /// below `tol`, or the next one is so estimated. The chord matrix is rebuilt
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
        let radius = problem.radius;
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
                let force = self.resultant(radius, true);
                self.remember();
                return Ok(force);
            }
            // The chord iteration converges linearly: the next correction would be about
            // contraction x the last one. When that is well below the tolerance, the
            // forces just evaluated are converged; accept them without computing it
            // (the contraction is measured again every few steps).
            if same_set && self.contraction_says_converged(last_du, tol) {
                self.since_measured += 1;
                let force = self.resultant(radius, true);
                self.remember();
                return Ok(force);
            }
            if it >= max_iterations {
                return Err(Error::NoConvergence {
                    what: "rolling contact chord iteration".into(),
                    iterations: it,
                    residual: last_du,
                });
            }
            if self.k_fast.is_empty()
                || (self.active != self.j_active && !self.update_set(problem, road))
            {
                self.refresh(problem, road)?;
            }
            self.correction();
            let mut m = max_scaled(self.du.as_slice(), radius);
            // A slow contraction (the node Jacobians K was built with have drifted:
            // large run-out moves the tread under a long contact) refreshes K, an
            // O(n^3) rebuild. Only a correction on the set of the one before measures
            // the contraction: after a node entered or left (K moved to the new set by
            // `update_set`) the residual is a new one, and refreshing then was 178 of
            // the 183 refreshes at 20 km/h, 9 kN, 3 mm of run-out. A long iteration
            // refreshes in any case.
            if it >= 2 && m > 0.3 * last_du && (same_set || it >= 6) {
                self.refresh(problem, road)?;
                self.correction();
                m = max_scaled(self.du.as_slice(), radius);
            }
            if same_set && last_du.is_finite() && last_du > 0.0 {
                if self.contractions.len() == CONTRACTIONS_KEPT {
                    self.contractions.remove(0);
                }
                self.contractions.push(m / last_du);
                self.since_measured = 0;
            }
            self.q -= &self.dq;
            self.u -= &self.du;
            self.drift += m;
            it += 1;
            self.iterations += 1;
            // at the first evaluation of a step: the set held since the last accepted step
            let held = same_set || (it == 1 && accepted_set.as_ref() == Some(&self.active));
            if held {
                // The set held over the evaluations, and this correction was below the
                // tolerance or the next one will be far below it: the corrected iterate
                // is the solution to within that next correction, and the resultant of
                // its nodal forces is its contact force (off the force at it by the
                // residual that next correction would remove). Accept it when the
                // contact condition there proposes the same set, without paying for
                // another evaluation. (At low speed the predictor alone is within
                // tolerance; at high speed the contraction, ~0.002, makes one
                // correction enough: one evaluation per step either way.)
                let below = m < tol;
                let estimated = !below && self.contraction_says_converged(m, tol);
                let holds = (below || estimated) && self.set_holds_after_correction(problem, road);
                if holds {
                    if estimated {
                        self.since_measured += 1;
                    }
                    let force = self.resultant(radius, false);
                    self.remember();
                    return Ok(force);
                }
            }
            last_du = m;
            prev_set = Some(self.active.clone());
        }
    }

    /// Whether the contraction estimate (the largest of the last few measured, the
    /// newest within the last few steps; floored) puts the correction after one of
    /// size `last` below `tol / 2`.
    fn contraction_says_converged(&self, last: f64, tol: f64) -> bool {
        let estimate = self
            .contractions
            .iter()
            .fold(CONTRACTION_FLOOR, |a, &c| a.max(c));
        self.since_measured < MEASURE_EVERY
            && !self.contractions.is_empty()
            && estimate * last < 0.5 * tol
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
