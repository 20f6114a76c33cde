//! Flat-road contact of the flexible ring (SPEC §4, paper eqs. 9–13).
//!
//! Massless tread springs sit on the ring at the grid nodes. A tip in contact sticks
//! to the road (full adhesion) at `x = R_e phi + tip_shift`, `z = -R_l`. The ring
//! displacements `U` and the nodal generalised forces `Q(U)` satisfy `U = T Q(U)`;
//! this is solved by re-linearised Newton on the active nodes only,
//! `(I - H_A T_AA) Q_A = F_A` with `F = Q(U) - H U` and `H = dQ/dU`, updating the
//! active set each iteration (with a guard against cycling). Plain substitution
//! `U <- T Q(U)` is kept as a selectable method only to show that it diverges.
//!
//! All forces in this module are in the model axes (x toward +phi at the contact,
//! i.e. rearward; z up); [`ContactSolution`] converts its resultants to ISO 8855.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{Error, Result, finite, positive};
use crate::flexibility::{Grid, Kernel};
use crate::params::Tire;

/// Iterative method of the contact solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Re-linearised Newton (the default; SPEC §4).
    Newton,
    /// Plain substitution `U <- T Q(U)`; diverges for realistic tread stiffness.
    Substitution,
}

/// Numerical options of the contact solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactOptions {
    /// Half-width of the node window around the contact centre (rad).
    pub window: f64,
    /// Largest node spacing as arc length R dphi (m); at most 5 mm.
    pub node_spacing: f64,
    /// Highest ring mode in the kernel (>= 8).
    pub n_max: usize,
    /// Include the tread moment `M = u_s F_t - v_s F_n` on the ring.
    pub tread_moment: bool,
    /// Newton stops when max |dU| < tol (m; rotations counted as R dbeta).
    pub tol: f64,
    /// Iteration limit of one contact solve.
    pub max_iterations: usize,
    /// Newton (default) or plain substitution.
    pub method: Method,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions {
            window: 0.4,
            node_spacing: 2e-3,
            n_max: 100,
            tread_moment: true,
            tol: 1e-10,
            max_iterations: 50,
            method: Method::Newton,
        }
    }
}

impl ContactOptions {
    /// Validate the options that are not checked by [`Grid`] or [`Kernel`].
    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(Error::invalid("tol", self.tol, "finite and > 0"));
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", 0.0, ">= 1"));
        }
        Ok(())
    }
}

/// The tread around the window: local thickness and stiffness per node.
#[derive(Debug, Clone, PartialEq)]
pub struct Tread {
    /// Local tread thickness h_local at each node (m).
    pub h_local: Vec<f64>,
    /// Normal tread spring of each node, k'_E ds (N/m).
    pub k_n: Vec<f64>,
    /// Tangential tread spring of each node, k'_G ds (N/m).
    pub k_t: Vec<f64>,
    /// Apply the tread moment on the ring.
    pub moment: bool,
}

impl Tread {
    /// A uniform tread (thickness h0, stiffness k'_E, k'_G) on `grid`.
    pub fn uniform(tire: &Tire, grid: &Grid, moment: bool) -> Tread {
        let ds = tire.r * grid.dphi;
        Tread {
            h_local: vec![tire.h0; grid.len],
            k_n: vec![tire.k_tread_n * ds; grid.len],
            k_t: vec![tire.k_tread_t * ds; grid.len],
            moment,
        }
    }
}

/// Position of the road relative to the ring centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Distance from the ring centre down to the road (m).
    pub distance: f64,
    /// Effective rolling radius R_e: a stuck tip at node phi sits at x = R_e phi + shift.
    pub effective_radius: f64,
    /// Shift of every stuck tip along x (m); the rolling model uses the belt slip.
    pub tip_shift: f64,
}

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

/// Tread deformation and forces at one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeForces {
    /// Tread height along the belt normal u_s (m).
    pub u_s: f64,
    /// Tip shear offset v_s (m).
    pub v_s: f64,
    /// Normal tread force F_n (N, < 0 in compression).
    pub f_n: f64,
    /// Tangential tread force F_t (N).
    pub f_t: f64,
    /// Generalised force `[F_u/R, F_v/R, M/R^2]` (N/m).
    pub q: Vector3<f64>,
    /// Its Jacobian dQ/dU.
    pub jac: Matrix3<f64>,
    /// sin and cos of eta = phi + beta.
    pub sin_cos_eta: (f64, f64),
}

/// Tread height and shear of a tip stuck at `x_tip` on the road at `distance`.
#[inline]
pub fn tread_kinematics(
    phi: f64,
    x_tip: f64,
    distance: f64,
    radius: f64,
    u: &Vector3<f64>,
) -> (f64, f64) {
    let k = kinematics_full(phi, x_tip, distance, radius, u);
    (k.0, k.1)
}

/// `(u_s, v_s, (sin eta, cos eta), (sin beta, cos beta))`.
#[inline]
#[allow(clippy::type_complexity)]
fn kinematics_full(
    phi: f64,
    x_tip: f64,
    distance: f64,
    radius: f64,
    u: &Vector3<f64>,
) -> (f64, f64, (f64, f64), (f64, f64)) {
    let (ub, vb, beta) = (u[0], u[1], u[2]);
    let (se, ce) = (phi + beta).sin_cos();
    let (sb, cb) = beta.sin_cos();
    let us = distance * ce + x_tip * se - (radius + ub) * cb - vb * sb;
    let vs = -distance * se + x_tip * ce + (radius + ub) * sb - vb * cb;
    (us, vs, (se, ce), (sb, cb))
}

/// The tread spring of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreadSpring {
    /// Normal spring k'_E ds (N/m).
    pub k_n: f64,
    /// Tangential spring k'_G ds (N/m).
    pub k_t: f64,
    /// Local tread thickness (m).
    pub h_local: f64,
    /// Apply the tread moment on the ring.
    pub moment: bool,
}

/// Forces of an active node and their Jacobian (SPEC §4).
#[inline]
pub fn node_forces(
    phi: f64,
    x_tip: f64,
    distance: f64,
    radius: f64,
    u: &Vector3<f64>,
    spring: &TreadSpring,
) -> NodeForces {
    let (us, vs, sin_cos_eta, (sb, cb)) = kinematics_full(phi, x_tip, distance, radius, u);
    let TreadSpring {
        k_n,
        k_t,
        h_local,
        moment,
    } = *spring;
    let f_n = k_n * (us - h_local);
    let f_t = k_t * vs;
    let f_u = f_n * cb - f_t * sb;
    let f_v = f_n * sb + f_t * cb;
    let m = if moment { us * f_t - vs * f_n } else { 0.0 };
    // d(u_s)/d(u, v, beta) and d(v_s)/d(u, v, beta); note du_s/dbeta = v_s, dv_s/dbeta = -u_s.
    let dus = [-cb, -sb, vs];
    let dvs = [sb, -cb, -us];
    let mut jac = Matrix3::zeros();
    for c in 0..3 {
        let dfn = k_n * dus[c];
        let dft = k_t * dvs[c];
        let mut dfu = dfn * cb - dft * sb;
        let mut dfv = dfn * sb + dft * cb;
        if c == 2 {
            dfu += -f_n * sb - f_t * cb;
            dfv += f_n * cb - f_t * sb;
        }
        let dm = if moment {
            dus[c] * f_t + us * dft - dvs[c] * f_n - vs * dfn
        } else {
            0.0
        };
        jac[(0, c)] = dfu / radius;
        jac[(1, c)] = dfv / radius;
        jac[(2, c)] = dm / (radius * radius);
    }
    NodeForces {
        u_s: us,
        v_s: vs,
        f_n,
        f_t,
        q: Vector3::new(f_u / radius, f_v / radius, m / (radius * radius)),
        jac,
        sin_cos_eta,
    }
}

/// Force of one active node on the ring, model axes: `[F_x, F_z, M_y]` with
/// `F_x = F_n sin eta + F_t cos eta` (rearward +), `F_z = -F_n cos eta + F_t sin eta`
/// (up +) and `M_y` the moment about the ring centre in the +theta sense of the force
/// at the belt point plus the tread moment (`tau = p_x F_z - p_z F_x + M`).
#[inline]
pub fn node_resultant(phi: f64, radius: f64, u: &Vector3<f64>, f: &NodeForces) -> Vector3<f64> {
    node_resultant_at(phi.sin_cos(), radius, u, f)
}

/// [`node_resultant`] with `(sin phi, cos phi)` given (precomputed per node).
#[inline]
pub fn node_resultant_at(
    sin_cos_phi: (f64, f64),
    radius: f64,
    u: &Vector3<f64>,
    f: &NodeForces,
) -> Vector3<f64> {
    let (se, ce) = f.sin_cos_eta;
    let fz = -f.f_n * ce + f.f_t * se;
    let fx = f.f_n * se + f.f_t * ce;
    let (sp, cp) = sin_cos_phi;
    let px = (radius + u[0]) * sp + u[1] * cp;
    let pz = -(radius + u[0]) * cp + u[1] * sp;
    Vector3::new(fx, fz, px * fz - pz * fx + f.q[2] * radius * radius)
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
}

/// Why a single contact solve stopped without a solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolveFailure {
    /// No node touches the road.
    NoContact,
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

/// max over nodes of |a - b| (rotations counted as R dbeta); infinite if any entry
/// is not finite, so that a diverging iterate can never pass for a converged one.
fn max_change(a: &[Vector3<f64>], b: &[Vector3<f64>], radius: f64) -> f64 {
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

impl<'a> ContactProblem<'a> {
    fn x_tip(&self, road: &Road, j: usize) -> f64 {
        road.effective_radius * self.grid.phi(j) + road.tip_shift
    }

    /// Tread kinematics at node j for the iterate `u`.
    pub fn kinematics(&self, road: &Road, j: usize, u: &Vector3<f64>) -> (f64, f64) {
        tread_kinematics(
            self.grid.phi(j),
            self.x_tip(road, j),
            road.distance,
            self.radius,
            u,
        )
    }

    /// Forces at node j for the iterate `u` (whether or not it is active).
    pub fn forces(&self, road: &Road, j: usize, u: &Vector3<f64>) -> NodeForces {
        node_forces(
            self.grid.phi(j),
            self.x_tip(road, j),
            road.distance,
            self.radius,
            u,
            &TreadSpring {
                k_n: self.tread.k_n[j],
                k_t: self.tread.k_t[j],
                h_local: self.tread.h_local[j],
                moment: self.tread.moment,
            },
        )
    }

    fn active_set(&self, road: &Road, u: &[Vector3<f64>]) -> Vec<bool> {
        (0..self.grid.len)
            .map(|j| self.kinematics(road, j, &u[j]).0 < self.tread.h_local[j])
            .collect()
    }

    /// `U = T Q` for loads on the listed nodes.
    fn displacements(&self, nodes: &[usize], q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        (0..self.grid.len)
            .map(|j| {
                nodes.iter().zip(q).fold(Vector3::zeros(), |acc, (&k, qk)| {
                    acc + self.kernel.block(j, k) * qk
                })
            })
            .collect()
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
        let mut history: Vec<Vec<bool>> = vec![active.clone()];
        let mut cycling = false;
        let mut last_du = f64::INFINITY;
        let mut restarted = false;
        let mut flips = vec![0u8; n];
        let mut pinned = vec![false; n];
        for iteration in 1..=max_iterations {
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
            let u_new = self.displacements(&nodes, &q);
            let du = max_change(&u_new, &state.u, r);
            state.u = u_new;
            last_du = du;
            if !du.is_finite() {
                break;
            }
            let mut proposed = self.active_set(road, &state.u);
            // A node that keeps flipping has no consistent state in this model: in
            // contact its tangential (adhesion) force lifts it off, released it
            // penetrates. It sits at the contact boundary with a vanishing normal
            // force; release it for good (the penetration left is below its last flip).
            for j in 0..n {
                if proposed[j] != active[j] {
                    flips[j] += 1;
                    if flips[j] >= 3 {
                        pinned[j] = true;
                    }
                }
                if pinned[j] {
                    proposed[j] = false;
                }
            }
            if proposed == active && du < tol {
                state.active = active;
                let residual = self.residual(road, state);
                return Ok(SolveReport {
                    iterations: iteration,
                    residual,
                });
            }
            if !cycling && proposed != active && history.contains(&proposed) {
                cycling = true;
            }
            active = if cycling && proposed != active {
                // Cycle guard: change only the node whose contact condition is most
                // violated, so that the active set moves monotonically.
                let mut next = active.clone();
                let worst = (0..n)
                    .filter(|&j| proposed[j] != active[j])
                    .max_by(|&a, &b| {
                        let ga =
                            (self.kinematics(road, a, &state.u[a]).0 - self.tread.h_local[a]).abs();
                        let gb =
                            (self.kinematics(road, b, &state.u[b]).0 - self.tread.h_local[b]).abs();
                        ga.total_cmp(&gb)
                    })
                    .expect("sets differ");
                next[worst] = proposed[worst];
                next
            } else {
                proposed
            };
            history.push(active.clone());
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
    /// the entry. Returns `(phi_entry, v_s_entry, phi_exit)`, or `None` when the
    /// contact touches the window edge or is empty.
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
        let t = g0 / (g0 - g1);
        let phi_entry = self.grid.phi(first - 1) + t * self.grid.dphi;
        let v_entry = v0 + t * (v1 - v0);
        let (g2, _) = gap(last);
        let (g3, _) = gap(last + 1);
        let t = g2 / (g2 - g3);
        let phi_exit = self.grid.phi(last) + t * self.grid.dphi;
        Some((phi_entry, v_entry, phi_exit))
    }
}

/// How the vertical position of the road is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Given loaded radius R_l (m): displacement control.
    LoadedRadius(f64),
    /// Given vertical load Fz (N): R_l is found so that Fz matches.
    Load(f64),
}

/// How the effective rolling radius is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RollingRadius {
    /// Solved so that the tread enters the contact unsheared (SPEC §4).
    Solve,
    /// Prescribed (m).
    Given(f64),
}

/// How the spin speed is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Spin speed omega (rad/s).
    Omega(f64),
    /// Travel speed V (m/s): omega = V / R_e as a fixed point.
    Linear(f64),
}

/// A converged contact solution, resultants in ISO 8855 axes.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSolution {
    /// Node angles (rad).
    pub phi: Vec<f64>,
    /// Ring radial displacement at each node (m).
    pub u_b: Vec<f64>,
    /// Ring tangential displacement (m).
    pub v_b: Vec<f64>,
    /// Cross-section rotation (rad).
    pub beta: Vec<f64>,
    /// Tread height along the belt normal (m).
    pub u_s: Vec<f64>,
    /// Tip shear offset (m).
    pub v_s: Vec<f64>,
    /// Normal tread force per node (N; 0 where inactive).
    pub f_n: Vec<f64>,
    /// Tangential tread force per node (N; 0 where inactive).
    pub f_t: Vec<f64>,
    /// Vertical force per node divided by ds (N/m): sum(line_load * ds) = Fz.
    pub line_load: Vec<f64>,
    /// Contact flag per node.
    pub active: Vec<bool>,
    /// Node arc length ds = R dphi (m).
    pub ds: f64,
    /// Vertical load, up + (N).
    pub fz: f64,
    /// Longitudinal force, ISO X forward (N): rolling resistance gives fx < 0.
    pub fx: f64,
    /// Moment about +Y, the forward-spin sense (N m), about the ring centre.
    pub my: f64,
    /// Spin speed used (rad/s).
    pub omega: f64,
    /// Loaded radius R_l (m).
    pub loaded_radius: f64,
    /// Effective rolling radius R_e (m).
    pub effective_radius: f64,
    /// Deflection R + h0 - R_l (m).
    pub deflection: f64,
    /// Length of the contact on the road, R_e (phi_exit - phi_entry) (m).
    pub contact_length: f64,
    /// Interpolated leading edge (rad, < 0).
    pub phi_entry: f64,
    /// Interpolated trailing edge (rad).
    pub phi_exit: f64,
    /// Tip shear at the leading edge (m): 0 when R_e is solved.
    pub entry_shear: f64,
    /// Newton iterations of the final contact solve.
    pub iterations: usize,
    /// Newton iterations over all solves (R_e, load and speed loops).
    pub total_iterations: usize,
    /// Final residual max |U - T Q(U)| (m).
    pub residual: f64,
}

/// A prepared problem: grid, kernel and tread for one tire and speed.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Grid of nodes.
    pub grid: Grid,
    /// Flexibility kernel.
    pub kernel: Kernel,
    /// Tread per node.
    pub tread: Tread,
}

impl Prepared {
    /// Build grid, kernel (modes `n_min..=n_max`) and uniform tread.
    pub fn new(tire: &Tire, omega: f64, n_min: usize, opts: &ContactOptions) -> Result<Prepared> {
        tire.validate()?;
        opts.validate()?;
        let grid = Grid::window(opts.window, opts.node_spacing, tire.r)?;
        let kernel = Kernel::build(tire, omega, &grid, n_min, opts.n_max)?;
        let tread = Tread::uniform(tire, &grid, opts.tread_moment);
        Ok(Prepared {
            grid,
            kernel,
            tread,
        })
    }

    /// The problem view.
    pub fn problem(&self, radius: f64) -> ContactProblem<'_> {
        ContactProblem {
            kernel: &self.kernel,
            grid: &self.grid,
            tread: &self.tread,
            radius,
        }
    }
}

/// The solver driver: nested loops for R_e, load and speed around [`ContactProblem::solve`].
struct Driver<'a> {
    tire: &'a Tire,
    opts: &'a ContactOptions,
    tip_shift: f64,
    total_iterations: usize,
    last_iterations: usize,
    last_residual: f64,
}

/// Failure of one evaluation at a given loaded radius, before being named.
#[derive(Debug, Clone)]
enum EvalFailure {
    NoContact,
    Edge,
    BottomOut,
    Fatal(Error),
}

impl<'a> Driver<'a> {
    fn contact(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        state: &mut ContactState,
    ) -> std::result::Result<(), EvalFailure> {
        let report = problem
            .solve(
                road,
                state,
                self.opts.method,
                self.opts.tol,
                self.opts.max_iterations,
            )
            .map_err(|f| match f {
                SolveFailure::NoContact => EvalFailure::NoContact,
                SolveFailure::NoConvergence {
                    iterations,
                    residual,
                } => {
                    self.total_iterations += iterations;
                    EvalFailure::Fatal(Error::NoConvergence {
                        what: match self.opts.method {
                            Method::Newton => "contact Newton iteration".into(),
                            Method::Substitution => "contact plain substitution".into(),
                        },
                        iterations,
                        residual,
                    })
                }
            })?;
        self.total_iterations += report.iterations;
        self.last_iterations = report.iterations;
        self.last_residual = report.residual;
        Ok(())
    }

    /// Solve at a loaded radius, with R_e solved or given; returns the road used.
    fn at_radius(
        &mut self,
        problem: &ContactProblem,
        distance: f64,
        rolling: RollingRadius,
        re_guess: f64,
        state: &mut ContactState,
    ) -> std::result::Result<Road, EvalFailure> {
        let mut road = Road {
            distance,
            effective_radius: match rolling {
                RollingRadius::Given(re) => re,
                RollingRadius::Solve => re_guess,
            },
            tip_shift: self.tip_shift,
        };
        self.contact(problem, &road, state)?;
        let check = |state: &ContactState,
                     road: &Road|
         -> std::result::Result<(f64, f64), EvalFailure> {
            let (phi_entry, v_entry, _) = problem.edges(road, state).ok_or(EvalFailure::Edge)?;
            Ok((phi_entry, v_entry))
        };
        if let RollingRadius::Solve = rolling {
            // Secant on R_e for zero shear at the interpolated leading edge.
            let (phi_entry, mut f0) = check(state, &road)?;
            let mut re0 = road.effective_radius;
            let mut re1 = re0 - f0 / phi_entry;
            let mut converged = f0.abs() < 1e-13;
            let mut it = 0;
            while !converged {
                it += 1;
                if it > 40 {
                    return Err(EvalFailure::Fatal(Error::NoConvergence {
                        what: "effective rolling radius".into(),
                        iterations: it,
                        residual: f0.abs(),
                    }));
                }
                road.effective_radius = re1;
                self.contact(problem, &road, state)?;
                let (_, f1) = check(state, &road)?;
                let step = if f1 != f0 {
                    -f1 * (re1 - re0) / (f1 - f0)
                } else {
                    0.0
                };
                re0 = re1;
                f0 = f1;
                re1 += step;
                converged = f1.abs() < 1e-13 || step.abs() < 1e-13;
                if converged && step != 0.0 {
                    road.effective_radius = re1;
                    self.contact(problem, &road, state)?;
                }
            }
        }
        check(state, &road)?;
        // Bottoming out: compression reaches the local tread thickness.
        for j in 0..problem.grid.len {
            if state.active[j] && problem.kinematics(&road, j, &state.u[j]).0 <= 0.0 {
                return Err(EvalFailure::BottomOut);
            }
        }
        Ok(road)
    }
}

fn fz_of(problem: &ContactProblem, road: &Road, state: &ContactState) -> f64 {
    (0..problem.grid.len)
        .filter(|&j| state.active[j])
        .map(|j| {
            let f = problem.forces(road, j, &state.u[j]);
            let eta = problem.grid.phi(j) + state.u[j][2];
            -f.f_n * eta.cos() + f.f_t * eta.sin()
        })
        .sum()
}

/// Solve the standalone ring's contact with a flat road (rim fixed, modes n >= 0),
/// SPEC §4, for the given load or loaded radius, rolling radius rule and speed.
pub fn solve_contact(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    speed: Speed,
    opts: &ContactOptions,
) -> Result<ContactSolution> {
    tire.validate()?;
    opts.validate()?;
    match control {
        Control::LoadedRadius(rl) => positive("loaded_radius", rl)?,
        Control::Load(fz) => positive("load", fz)?,
    }
    if let RollingRadius::Given(re) = rolling {
        positive("effective_radius", re)?;
    }
    let free = tire.free_radius();
    if let Control::LoadedRadius(rl) = control
        && rl >= free
    {
        return Err(Error::LiftOff {
            name: "loaded_radius".into(),
            value: rl,
            allowed: format!("< R + h0 = {free} m"),
        });
    }
    let (mut omega, v_lin) = match speed {
        Speed::Omega(w) => {
            if !(w.is_finite() && w >= 0.0) {
                return Err(Error::invalid("omega", w, "finite and >= 0 rad/s"));
            }
            (w, None)
        }
        Speed::Linear(v) => {
            finite("speed", v)?;
            positive("speed", v)?;
            (v / tire.r, Some(v))
        }
    };
    let mut driver = Driver {
        tire,
        opts,
        tip_shift: 0.0,
        total_iterations: 0,
        last_iterations: 0,
        last_residual: 0.0,
    };
    let mut prepared = Prepared::new(tire, omega, 0, opts)?;
    let mut state = ContactState::undeformed(prepared.grid.len);
    let mut re_guess = match control {
        Control::LoadedRadius(rl) => rl,
        Control::Load(_) => free,
    };
    let mut result;
    let mut speed_iter = 0;
    loop {
        let problem = prepared.problem(tire.r);
        result = run_control(
            &mut driver,
            &problem,
            control,
            rolling,
            re_guess,
            &mut state,
        );
        let (road, _) = result.as_ref().map_err(Clone::clone)?;
        re_guess = road.effective_radius;
        let Some(v) = v_lin else { break };
        let new_omega = v / road.effective_radius;
        speed_iter += 1;
        if (new_omega - omega).abs() <= 1e-12 * omega {
            break;
        }
        if speed_iter > 30 {
            return Err(Error::NoConvergence {
                what: "speed fixed point omega = V / R_e".into(),
                iterations: speed_iter,
                residual: (new_omega - omega).abs(),
            });
        }
        omega = new_omega;
        prepared.kernel = Kernel::build(tire, omega, &prepared.grid, 0, opts.n_max)?;
    }
    let (road, rl) = result?;
    let problem = prepared.problem(tire.r);
    Ok(assemble(&problem, &road, &state, omega, rl, tire, &driver))
}

fn run_control(
    driver: &mut Driver,
    problem: &ContactProblem,
    control: Control,
    rolling: RollingRadius,
    re_guess: f64,
    state: &mut ContactState,
) -> Result<(Road, f64)> {
    match control {
        Control::LoadedRadius(rl) => driver
            .at_radius(problem, rl, rolling, re_guess, state)
            .map(|road| (road, rl))
            .map_err(|e| name_failure(e, "loaded_radius", rl, driver.tire.free_radius())),
        Control::Load(load) => load_control(driver, problem, load, rolling, state),
    }
}

/// One contact solve on a prepared problem at its fixed speed (any mode range), with
/// every stuck tip shifted by `tip_shift` along x (the belt slip of the rolling model).
/// `control` sets the road distance from the ring centre (`LoadedRadius`) or the load.
/// `state` is the warm start and receives the solution.
pub fn solve_prepared(
    prepared: &Prepared,
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    tip_shift: f64,
    opts: &ContactOptions,
    state: &mut ContactState,
) -> Result<ContactSolution> {
    let mut driver = Driver {
        tire,
        opts,
        tip_shift,
        total_iterations: 0,
        last_iterations: 0,
        last_residual: 0.0,
    };
    let problem = prepared.problem(tire.r);
    let re_guess = match (rolling, control) {
        (RollingRadius::Given(re), _) => re,
        (RollingRadius::Solve, Control::LoadedRadius(rl)) => rl,
        (RollingRadius::Solve, Control::Load(_)) => tire.free_radius(),
    };
    let (road, rl) = run_control(&mut driver, &problem, control, rolling, re_guess, state)?;
    Ok(assemble(
        &problem,
        &road,
        state,
        prepared.kernel.omega,
        rl,
        tire,
        &driver,
    ))
}

fn name_failure(e: EvalFailure, name: &str, value: f64, free: f64) -> Error {
    match e {
        EvalFailure::NoContact => Error::LiftOff {
            name: name.into(),
            value,
            allowed: if name == "load" {
                "> 0 N".into()
            } else {
                format!("< R + h0 = {free} m")
            },
        },
        EvalFailure::Edge => Error::WindowEdge {
            name: name.into(),
            value,
            allowed: "a contact that stays inside the window (raise `window` or lower the load)"
                .into(),
        },
        EvalFailure::BottomOut => Error::BottomOut {
            name: name.into(),
            value,
            allowed: "a smaller load (larger loaded radius) that keeps u_s > 0 at every node"
                .into(),
        },
        EvalFailure::Fatal(err) => err,
    }
}

/// Find the loaded radius whose Fz equals `load`: secant on the deflection,
/// safeguarded by a bracket. Evaluations that fail beyond the bracket (bottoming
/// out, window edge, a contact iteration that does not settle) shrink its upper end.
fn load_control(
    driver: &mut Driver,
    problem: &ContactProblem,
    load: f64,
    rolling: RollingRadius,
    state: &mut ContactState,
) -> Result<(Road, f64)> {
    let tire = driver.tire;
    let free = tire.free_radius();
    // First guess from the point-load stiffness of the ring, R / T_uu(0); the tread
    // in series softens and the growing contact stiffens, roughly in balance.
    let k_point = tire.r / problem.kernel.block(0, 0)[(0, 0)];
    let mut lo = (0.0_f64, 0.0_f64); // (deflection, fz) below the load; fz(0) = 0
    let mut hi: Option<(f64, f64)> = None; // evaluated, above the load
    let mut bad: Option<f64> = None; // smallest deflection whose evaluation failed
    let mut prev: Option<(f64, f64)> = None; // previous good evaluation
    let mut delta = load / k_point;
    let mut best: Option<(Road, f64, ContactState, f64)> = None;
    let mut re_guess = free - delta;
    let mut last_fail: Option<EvalFailure> = None;
    const MAX_EVALS: usize = 100;
    for _ in 0..MAX_EVALS {
        if let (None, Some(b), Some(f)) = (hi, bad, &last_fail)
            && b - lo.0 < 1e-12
        {
            // The load is out of reach: every deflection that would carry it fails.
            let reachable = best.as_ref().map_or(0.0, |b| b.3);
            let mut err = name_failure(f.clone(), "load", load, free);
            if let Error::BottomOut { allowed, .. } | Error::WindowEdge { allowed, .. } = &mut err {
                *allowed = format!("{allowed}; the largest load reached was {reachable:.1} N");
            }
            return Err(err);
        }
        let rl = free - delta;
        let mut trial = state.clone();
        match driver.at_radius(problem, rl, rolling, re_guess, &mut trial) {
            Ok(road) => {
                let fz = fz_of(problem, &road, &trial);
                re_guess = road.effective_radius;
                *state = trial.clone();
                let err = fz - load;
                if err.abs() <= 1e-10 * load {
                    return Ok((road, rl));
                }
                if best.as_ref().is_none_or(|b| (b.3 - load).abs() > err.abs()) {
                    best = Some((road, rl, trial, fz));
                }
                if err < 0.0 {
                    if delta > lo.0 {
                        lo = (delta, fz);
                    }
                } else if hi.is_none_or(|h| delta < h.0) {
                    hi = Some((delta, fz));
                }
                let secant = match prev {
                    Some((d0, f0)) if f0 != fz => delta - err * (delta - d0) / (fz - f0),
                    _ => {
                        if fz > 0.0 {
                            delta * load / fz
                        } else {
                            2.0 * delta
                        }
                    }
                };
                prev = Some((delta, fz));
                let upper = hi.map(|h| h.0).or(bad).unwrap_or(f64::INFINITY);
                delta = if secant > lo.0 && secant < upper {
                    secant
                } else if upper.is_finite() {
                    0.5 * (lo.0 + upper)
                } else {
                    2.0 * lo.0.max(delta)
                };
            }
            Err(EvalFailure::NoContact) => {
                if delta > lo.0 {
                    lo = (delta, 0.0);
                }
                let upper = hi.map(|h| h.0).or(bad).unwrap_or(4.0 * delta);
                delta = 0.5 * (lo.0 + upper);
            }
            Err(EvalFailure::Fatal(e)) if hi.is_some_and(|h| h.0 <= delta) => return Err(e),
            Err(f) => {
                bad = Some(bad.map_or(delta, |b| b.min(delta)));
                last_fail = Some(f);
                let upper = hi.map(|h| h.0).unwrap_or(delta);
                delta = 0.5 * (lo.0 + upper);
            }
        }
    }
    Err(Error::NoConvergence {
        what: "load control".into(),
        iterations: MAX_EVALS,
        residual: best.map_or(load, |b| (b.3 - load).abs()),
    })
}

fn assemble(
    problem: &ContactProblem,
    road: &Road,
    state: &ContactState,
    omega: f64,
    rl: f64,
    tire: &Tire,
    driver: &Driver,
) -> ContactSolution {
    let n = problem.grid.len;
    let ds = tire.r * problem.grid.dphi;
    let mut s = ContactSolution {
        phi: problem.grid.angles(),
        u_b: state.u.iter().map(|u| u[0]).collect(),
        v_b: state.u.iter().map(|u| u[1]).collect(),
        beta: state.u.iter().map(|u| u[2]).collect(),
        u_s: vec![0.0; n],
        v_s: vec![0.0; n],
        f_n: vec![0.0; n],
        f_t: vec![0.0; n],
        line_load: vec![0.0; n],
        active: state.active.clone(),
        ds,
        fz: 0.0,
        fx: 0.0,
        my: 0.0,
        omega,
        loaded_radius: rl,
        effective_radius: road.effective_radius,
        deflection: tire.free_radius() - rl,
        contact_length: 0.0,
        phi_entry: 0.0,
        phi_exit: 0.0,
        entry_shear: 0.0,
        iterations: driver.last_iterations,
        total_iterations: driver.total_iterations,
        residual: driver.last_residual,
    };
    let (mut fx_model, mut fz, mut my) = (0.0, 0.0, 0.0);
    for j in 0..n {
        let u = &state.u[j];
        let f = problem.forces(road, j, u);
        s.u_s[j] = f.u_s;
        s.v_s[j] = f.v_s;
        if !state.active[j] {
            continue;
        }
        s.f_n[j] = f.f_n;
        s.f_t[j] = f.f_t;
        let r = node_resultant(problem.grid.phi(j), tire.r, u, &f);
        s.line_load[j] = r[1] / ds;
        fx_model += r[0];
        fz += r[1];
        my += r[2];
    }
    s.fz = fz;
    s.fx = -fx_model;
    s.my = my;
    if let Some((pe, ve, px)) = problem.edges(road, state) {
        s.phi_entry = pe;
        s.phi_exit = px;
        s.entry_shear = ve;
        s.contact_length = road.effective_radius * (px - pe);
    }
    s
}
