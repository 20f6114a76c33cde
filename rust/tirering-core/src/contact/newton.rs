//! The standalone contact solve: `U = T Q(U)` by re-linearised Newton on the active
//! nodes, `(I - H_A T_AA) Q_A = F_A` with `F = Q(U) - H U` and `H = dQ/dU`, updating
//! the active set each iteration by [`ActiveSetGuard`] (with its guard against
//! cycling, shared with the bordered solve and the band solver). Plain substitution
//! `U <- T Q(U)` is kept as a selectable method only to show that it diverges.

use nalgebra::{DMatrix, DVector, Vector3};

use super::Method;
use super::tread::{
    NodeForces, NodeLinearisation, Road, Tread, TreadSpring, node_forces_at, node_linearisation,
    node_resultant, tread_kinematics,
};
use crate::flexibility::{Grid, Kernel};
use crate::machine::{Direction, Machine};

/// Iterate of a contact solve: ring displacements at every node and the active set.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactState {
    /// `[u_b, v_b, beta]` at every node.
    pub u: Vec<Vector3<f64>>,
    /// Whether each node is in contact.
    pub active: Vec<bool>,
}

impl ContactState {
    /// The undeformed ring, nothing active yet.
    pub fn undeformed(len: usize) -> Self {
        ContactState {
            u: vec![Vector3::zeros(); len],
            active: vec![false; len],
        }
    }
}

/// Everything one contact solve needs besides the iterate.
#[derive(Debug, Clone, Copy)]
pub struct ContactProblem<'a> {
    /// Flexibility kernel on the grid.
    pub kernel: &'a Kernel,
    /// The grid of the kernel.
    pub grid: &'a Grid,
    /// Tread per node.
    pub tread: &'a Tread,
    /// Ring radius R (m).
    pub radius: f64,
    /// The machine: its drum radius goes into every [`Road`] the drivers build, its
    /// direction decides which edge is the leading one.
    pub machine: Machine,
}

/// Why a single contact solve stopped without a solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolveFailure {
    /// No node touches the road.
    NoContact,
    /// A stop was requested ([`crate::interrupt`]).
    Interrupted,
    /// The iteration limit was reached or the linear system was singular.
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Last max |dU| (m).
        residual: f64,
    },
}

/// What a converged contact solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Iterations used.
    pub iterations: usize,
    /// max |U - T Q(U)| at the solution (m; rotations as R beta).
    pub residual: f64,
}

/// A change of the iterate above this (m) is divergence, not a contact state.
const DIVERGED: f64 = 1.0;

/// How far (m) a converged state may contradict its active set: the cycle guard can
/// leave an edge node whose two states are both inconsistent in the set its gap
/// disputes (measured in the band solver's property test: 62 nm to 1.7 um); a node
/// pinned out of the set while it penetrates by far more (measured: 0.15-0.46 mm) is a
/// wrong solution.
pub const DISPUTED_GAP: f64 = 1e-5;

/// max over nodes of |a - b| (rotations counted as R dbeta); infinite if any entry
/// is not finite, so that a diverging iterate can never pass for a converged one.
pub(super) fn max_change(a: &[Vector3<f64>], b: &[Vector3<f64>], radius: f64) -> f64 {
    let mut m = 0.0_f64;
    for (x, y) in a.iter().zip(b) {
        let d = x - y;
        for v in [d[0], d[1], d[2] * radius] {
            if !v.is_finite() {
                return f64::INFINITY;
            }
            m = m.max(v.abs());
        }
    }
    m
}

/// How many proposals of the other set make a node pinned out of contact.
pub const FLIPS_TO_PIN: u8 = 3;

/// The active-set update of a contact iteration with its cycle guard: the one rule the
/// standalone Newton solve, the bordered solve and the band chord solver share.
///
/// Each iteration the contact condition proposes a set for the new iterate.
/// - A node whose proposal keeps flipping has no consistent state in this model: in
///   contact its tangential (adhesion) force lifts it off, released it penetrates. It
///   sits at the contact boundary with a vanishing normal force; after
///   [`FLIPS_TO_PIN`] flips it is released for good (the penetration left is below
///   its last flip).
/// - Once a proposed set repeats an earlier one the iteration is cycling: from then on
///   only the node whose contact condition is most violated changes per iteration, so
///   that the set moves monotonically.
#[derive(Debug, Clone)]
pub struct ActiveSetGuard {
    history: Vec<Vec<bool>>,
    cycling: bool,
    flips: Vec<u8>,
    pinned: Vec<bool>,
}

/// One step of [`ActiveSetGuard::update`].
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveSetUpdate {
    /// The (guarded) proposal equals the current set: the set held.
    pub held: bool,
    /// The set for the next iteration.
    pub next: Vec<bool>,
}

impl ActiveSetGuard {
    /// A guard for an iteration starting with the set `initial`.
    pub fn new(initial: &[bool]) -> Self {
        ActiveSetGuard {
            history: vec![initial.to_vec()],
            cycling: false,
            flips: vec![0; initial.len()],
            pinned: vec![false; initial.len()],
        }
    }

    /// Whether the guard has seen the iteration cycle.
    pub fn cycling(&self) -> bool {
        self.cycling
    }

    /// The set after `active` when the contact condition proposes `proposed`;
    /// `violation(j)` is how far node j's contact condition is violated (|gap|).
    pub fn update(
        &mut self,
        active: &[bool],
        mut proposed: Vec<bool>,
        violation: impl Fn(usize) -> f64,
    ) -> ActiveSetUpdate {
        for (j, p) in proposed.iter_mut().enumerate() {
            if *p != active[j] {
                self.flips[j] = self.flips[j].saturating_add(1);
                if self.flips[j] >= FLIPS_TO_PIN {
                    self.pinned[j] = true;
                }
            }
            if self.pinned[j] {
                *p = false;
            }
        }
        let held = proposed == active;
        if !self.cycling && !held && self.history.contains(&proposed) {
            self.cycling = true;
        }
        let next = if self.cycling && !held {
            let mut next = active.to_vec();
            let worst = (0..active.len())
                .filter(|&j| proposed[j] != active[j])
                .max_by(|&a, &b| violation(a).total_cmp(&violation(b)))
                .expect("sets differ");
            next[worst] = proposed[worst];
            next
        } else {
            proposed
        };
        self.history.push(next.clone());
        ActiveSetUpdate { held, next }
    }
}

/// Where the gap `g` (u_s - h_local, >= 0 clear of the road, < 0 in contact) crosses
/// zero between a node with gap `clear` and its neighbour with gap `touching`, as a
/// fraction 0..=1 of the spacing from the first. A node released by the cycle guard
/// can sit in the set "clear" with a small penetration, and two equal gaps give no
/// crossing: both put the edge on the contact node (t = 1) instead of dividing by 0.
fn crossing(clear: f64, touching: f64) -> f64 {
    let d = clear - touching;
    if clear < 0.0 || d.is_nan() || d <= 0.0 {
        return 1.0;
    }
    (clear / d).clamp(0.0, 1.0)
}

impl<'a> ContactProblem<'a> {
    /// Tread kinematics at node j for the iterate `u`.
    pub fn kinematics(&self, road: &Road, j: usize, u: &Vector3<f64>) -> (f64, f64) {
        let phi = self.grid.phi(j);
        let (x, depth) = road.tip(phi);
        tread_kinematics(phi, x, depth, self.radius, u)
    }

    /// Forces at node j for the iterate `u` (whether or not it is active).
    pub fn forces(&self, road: &Road, j: usize, u: &Vector3<f64>) -> NodeForces {
        self.forces_at(road, j, self.grid.phi(j).sin_cos(), u, true)
    }

    /// [`ContactProblem::forces`] with `(sin phi_j, cos phi_j)` given (precomputed:
    /// the grid is fixed), with or without the Jacobian ([`node_forces_at`]).
    #[inline]
    pub fn forces_at(
        &self,
        road: &Road,
        j: usize,
        sin_cos_phi: (f64, f64),
        u: &Vector3<f64>,
        jacobian: bool,
    ) -> NodeForces {
        let (x, depth) = road.tip(self.grid.phi(j));
        node_forces_at(
            sin_cos_phi,
            x,
            depth,
            self.radius,
            u,
            &self.spring(j),
            jacobian,
        )
    }

    /// The tread spring of node j.
    pub fn spring(&self, j: usize) -> TreadSpring {
        TreadSpring {
            k_n: self.tread.k_n[j],
            k_t: self.tread.k_t[j],
            h_local: self.tread.h_local[j],
            moment: self.tread.moment,
            softening: self.tread.softening,
        }
    }

    /// The linearisation of node j for the iterate `u` ([`node_linearisation`]).
    pub fn linearisation(&self, road: &Road, j: usize, u: &Vector3<f64>) -> NodeLinearisation {
        let phi = self.grid.phi(j);
        let (x_tip, depth) = road.tip(phi);
        node_linearisation(
            phi,
            phi.sin_cos(),
            x_tip,
            depth,
            self.radius,
            u,
            &self.spring(j),
        )
    }

    /// The contact force on the ring `[F_x, F_z, M_y]` (model axes) of the state's
    /// active nodes: the sum of their [`node_resultant`].
    pub fn resultant(&self, road: &Road, state: &ContactState) -> Vector3<f64> {
        let mut total = Vector3::zeros();
        for j in (0..self.grid.len).filter(|&j| state.active[j]) {
            let u = &state.u[j];
            total += node_resultant(self.grid.phi(j), self.radius, u, &self.forces(road, j, u));
        }
        total
    }

    /// The gap `u_s - h_local` of node j for the iterate `u`: >= 0 clear of the road,
    /// < 0 in contact (its magnitude is how far the contact condition is violated
    /// when the node sits in the other set).
    pub fn gap(&self, road: &Road, j: usize, u: &Vector3<f64>) -> f64 {
        self.kinematics(road, j, u).0 - self.tread.h_local[j]
    }

    /// How far the iterate in `state` contradicts the set `active` (m): the deepest
    /// penetration of a node outside it, or the largest clearance of one inside.
    pub fn set_violation(&self, road: &Road, state: &ContactState, active: &[bool]) -> f64 {
        (0..self.grid.len)
            .map(|j| {
                let gap = self.gap(road, j, &state.u[j]);
                if active[j] { gap } else { -gap }
            })
            .fold(0.0, f64::max)
    }

    /// The nodes the contact condition puts in contact for the iterate `u`.
    pub(super) fn active_set(&self, road: &Road, u: &[Vector3<f64>]) -> Vec<bool> {
        (0..self.grid.len)
            .map(|j| self.kinematics(road, j, &u[j]).0 < self.tread.h_local[j])
            .collect()
    }

    /// Whether the tread bottoms out: an active spring compressed to zero height
    /// (u_s <= 0, the compression reaching the local tread thickness).
    pub fn bottomed(&self, road: &Road, state: &ContactState) -> bool {
        (0..self.grid.len)
            .any(|j| state.active[j] && self.kinematics(road, j, &state.u[j]).0 <= 0.0)
    }

    /// A converged contact is usable when the tread does not bottom out and both edges
    /// lie inside the window.
    pub fn is_clean(&self, road: &Road, state: &ContactState) -> bool {
        !self.bottomed(road, state) && self.edges(road, state).is_some()
    }

    /// `U = T Q` for loads on the listed nodes.
    pub(super) fn displacements(&self, nodes: &[usize], q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.kernel.displacements(nodes, q)
    }

    /// Solve `U = T Q(U)` from the iterate in `state` (a warm start, or
    /// [`ContactState::undeformed`]); on success `state` holds the solution.
    pub fn solve(
        &self,
        road: &Road,
        state: &mut ContactState,
        method: Method,
        tol: f64,
        max_iterations: usize,
    ) -> std::result::Result<SolveReport, SolveFailure> {
        let n = self.grid.len;
        let r = self.radius;
        let mut active = self.active_set(road, &state.u);
        let mut guard = ActiveSetGuard::new(&active);
        let mut last_du = f64::INFINITY;
        let mut restarted = false;
        for iteration in 1..=max_iterations {
            if crate::interrupt::requested() {
                return Err(SolveFailure::Interrupted);
            }
            let mut nodes: Vec<usize> = (0..n).filter(|&j| active[j]).collect();
            if nodes.is_empty() && !restarted {
                // A warm start from a deeper contact can leave the deflected ring
                // clear of a higher road: restart once from the undeformed ring.
                restarted = true;
                state.u.iter_mut().for_each(|u| *u = Vector3::zeros());
                active = self.active_set(road, &state.u);
                nodes = (0..n).filter(|&j| active[j]).collect();
            }
            if nodes.is_empty() {
                return Err(SolveFailure::NoContact);
            }
            let na = nodes.len();
            let forces: Vec<NodeForces> = nodes
                .iter()
                .map(|&j| self.forces(road, j, &state.u[j]))
                .collect();
            let q: Vec<Vector3<f64>> = match method {
                Method::Substitution => forces.iter().map(|f| f.q).collect(),
                Method::Newton => {
                    // (I - H_A T_AA) Q_A = F_A, F = Q(U) - H U.
                    let mut a = DMatrix::<f64>::identity(3 * na, 3 * na);
                    let mut rhs = DVector::<f64>::zeros(3 * na);
                    for (ia, (&ja, fa)) in nodes.iter().zip(&forces).enumerate() {
                        let fvec = fa.q - fa.jac * state.u[ja];
                        rhs.fixed_rows_mut::<3>(3 * ia).copy_from(&fvec);
                        for (ib, &jb) in nodes.iter().enumerate() {
                            let ht = fa.jac * self.kernel.block(ja, jb);
                            let mut blk = a.fixed_view_mut::<3, 3>(3 * ia, 3 * ib);
                            blk -= ht;
                        }
                    }
                    let Some(sol) = a.lu().solve(&rhs) else {
                        return Err(SolveFailure::NoConvergence {
                            iterations: iteration,
                            residual: last_du,
                        });
                    };
                    (0..na)
                        .map(|i| sol.fixed_rows::<3>(3 * i).into_owned())
                        .collect()
                }
            };
            let mut u_new = self.displacements(&nodes, &q);
            let mut du = max_change(&u_new, &state.u, r);
            let limit = self.tread.step_limit();
            if du > limit && du <= DIVERGED {
                // a softening law's Newton step from far overshoots: damp it
                for (un, uo) in u_new.iter_mut().zip(&state.u) {
                    *un = uo + (*un - uo) * (limit / du);
                }
                du = limit;
            }
            if du.is_nan() || du > DIVERGED {
                // Diverged (plain substitution): no contact state moves by metres. Stop
                // with a finite residual: this change, or at least DIVERGED once the
                // iterate is no longer finite.
                return Err(SolveFailure::NoConvergence {
                    iterations: iteration,
                    residual: if du.is_finite() {
                        du
                    } else {
                        last_du.max(DIVERGED)
                    },
                });
            }
            state.u = u_new;
            last_du = du;
            let update = guard.update(&active, self.active_set(road, &state.u), |j| {
                self.gap(road, j, &state.u[j]).abs()
            });
            if update.held && du < tol {
                state.active = active;
                let residual = self.residual(road, state);
                return Ok(SolveReport {
                    iterations: iteration,
                    residual,
                });
            }
            active = update.next;
        }
        Err(SolveFailure::NoConvergence {
            iterations: max_iterations,
            residual: last_du,
        })
    }

    /// max |U - T Q(U)| over all nodes for the state's active set.
    pub fn residual(&self, road: &Road, state: &ContactState) -> f64 {
        let nodes: Vec<usize> = (0..self.grid.len).filter(|&j| state.active[j]).collect();
        let q: Vec<Vector3<f64>> = nodes
            .iter()
            .map(|&j| self.forces(road, j, &state.u[j]).q)
            .collect();
        max_change(&self.displacements(&nodes, &q), &state.u, self.radius)
    }

    /// Leading (entry) and trailing (exit) edges of the contact, interpolated where
    /// `u_s` reaches `h_local` between nodes, with the tip shear `v_s` interpolated at
    /// the entry. The leading edge is at phi < 0 forward and at phi > 0 in reverse.
    /// Returns `(phi_entry, v_s_entry, phi_exit)`, or `None` when the contact touches
    /// the window edge or is empty.
    pub fn edges(&self, road: &Road, state: &ContactState) -> Option<(f64, f64, f64)> {
        let n = self.grid.len;
        let first = state.active.iter().position(|&a| a)?;
        let last = state.active.iter().rposition(|&a| a)?;
        if first == 0 || last == n - 1 {
            return None;
        }
        let gap = |j: usize| {
            let (us, vs) = self.kinematics(road, j, &state.u[j]);
            (us - self.tread.h_local[j], vs)
        };
        let (g0, v0) = gap(first - 1);
        let (g1, v1) = gap(first);
        let t = crossing(g0, g1);
        let low = (
            self.grid.phi(first - 1) + t * self.grid.dphi,
            v0 + t * (v1 - v0),
        );
        let (g2, v2) = gap(last);
        let (g3, v3) = gap(last + 1);
        let t = 1.0 - crossing(g3, g2);
        let high = (self.grid.phi(last) + t * self.grid.dphi, v2 + t * (v3 - v2));
        let ((phi_entry, v_entry), (phi_exit, _)) = match self.machine.direction {
            Direction::Forward => (low, high),
            Direction::Reverse => (high, low),
        };
        Some((phi_entry, v_entry, phi_exit))
    }
}
