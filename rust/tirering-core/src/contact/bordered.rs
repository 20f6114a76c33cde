//! Bordered Newton: the contact solve with the road's position, the effective rolling
//! radius and the tip shift as extra unknowns, and the implicit sensitivities of the
//! converged contact.
//!
//! The nested drivers (a secant on R_e inside a secant on the loaded radius inside the
//! speed fixed point, each round a full contact solve) become one Newton system: the
//! active-node forces `Q_A` bordered by up to three globals `g` — the road distance `d`
//! (closed by the load `Fz = L`), the effective rolling radius `R_e` (closed by the
//! unsheared entry `v_s(phi_entry) = 0`, interpolated as in
//! [`ContactProblem::edges`]) and the tip shift `s` (closed by the belt on its rim
//! springs, `s + F_x / k_bx + R M_y / k_bt = 0`; `s` is the total slip
//! `shift.x + shift.arc`, the global moving the arc shift). On a drum the tip
//! position depends on the globals through [`Road::tip`]; their columns are chained
//! through [`Road::tip_slope`]. Linearised about the iterate
//! `(U, g)` with `U = T Q`:
//!
//! ```text
//! [ I - H_A T_AA   -P_A ] [ Q_A' ]   [ Q(U, g) - H_A U_A ]
//! [ C_U T_.A        C_g ] [ dg   ] = [ -c(U, g) + C_U U  ]
//! ```
//!
//! with `H = dQ/dU`, `P = dQ/dg`, `c` the closing conditions and `C_U`, `C_g` their
//! derivatives (every derivative analytic, from [`node_linearisation`]). The same
//! factorisation, transposed, gives the derivatives of the contact force on the belt
//! with respect to the road, the tip shift and the tread thickness and stiffness at
//! every node ([`ContactProblem::sensitivities`]) — the linear model's inputs, by one
//! adjoint solve with three right-hand sides instead of forty perturbed contact
//! solves.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::error::Result;
use crate::flexibility::{Grid, Kernel};
use crate::linalg::Lu;
use crate::machine::Direction;
use crate::params::Tire;

use super::ContactOptions;
use super::driver::{ContactSolution, Control, Prepared, RollingRadius, solution_of};
use super::newton::{ActiveSetGuard, ContactProblem, ContactState, DISPUTED_GAP, max_change};
use super::tread::{NodeForces, Road, Tread, TreadSpring, node_forces, normal_law};

/// Local inputs of a node: `[u_b, v_b, beta, d, x_tip, h_local, e]` (`e` the relative
/// change of the node's normal tread stiffness).
pub const N_INPUTS: usize = 7;
const IN_D: usize = 3;
const IN_X: usize = 4;
const IN_H: usize = 5;
const IN_E: usize = 6;

/// One node's forces and their derivatives with respect to its local inputs.
#[derive(Debug, Clone, Copy)]
pub struct NodeLinearisation {
    /// Forces (the same as [`node_forces`]).
    pub forces: NodeForces,
    /// Force of the node on the ring, model axes `[F_x, F_z, M_y]` (as
    /// [`super::node_resultant_at`]).
    pub resultant: Vector3<f64>,
    /// d(generalised force Q)/d(inputs).
    pub d_q: SMatrix<f64, 3, N_INPUTS>,
    /// d(resultant)/d(inputs).
    pub d_resultant: SMatrix<f64, 3, N_INPUTS>,
    /// d(u_s - h_local)/d(inputs).
    pub d_gap: [f64; N_INPUTS],
    /// d(v_s)/d(inputs).
    pub d_vs: [f64; N_INPUTS],
}

/// Forces of a node and their analytic derivatives (SPEC §4 tread law).
#[allow(clippy::too_many_arguments)]
pub fn node_linearisation(
    phi: f64,
    sin_cos_phi: (f64, f64),
    x_tip: f64,
    distance: f64,
    radius: f64,
    u: &Vector3<f64>,
    spring: &TreadSpring,
) -> NodeLinearisation {
    let f = node_forces(phi, x_tip, distance, radius, u, spring);
    let (se, ce) = f.sin_cos_eta;
    let (sb, cb) = u[2].sin_cos();
    let (sp, cp) = sin_cos_phi;
    let (us, vs, f_n, f_t) = (f.u_s, f.v_s, f.f_n, f.f_t);
    let k_t = spring.k_t;
    let (_, k_n) = normal_law(spring.k_n, us - spring.h_local, spring.softening);
    let dus = [-cb, -sb, vs, ce, se, 0.0, 0.0];
    let dvs = [sb, -cb, -us, -se, ce, 0.0, 0.0];
    let fx = f_n * se + f_t * ce;
    let fz = -f_n * ce + f_t * se;
    let px = (radius + u[0]) * sp + u[1] * cp;
    let pz = -(radius + u[0]) * cp + u[1] * sp;
    let dpx = [sp, cp];
    let dpz = [-cp, sp];
    let mut d_q = SMatrix::<f64, 3, N_INPUTS>::zeros();
    let mut d_res = SMatrix::<f64, 3, N_INPUTS>::zeros();
    for c in 0..N_INPUTS {
        let dfn = match c {
            IN_H => -k_n,
            IN_E => f_n,
            _ => k_n * dus[c],
        };
        let dft = k_t * dvs[c];
        let rot = c == 2;
        let mut dfu = dfn * cb - dft * sb;
        let mut dfv = dfn * sb + dft * cb;
        let mut dfx = dfn * se + dft * ce;
        let mut dfz = -dfn * ce + dft * se;
        if rot {
            dfu += -f_n * sb - f_t * cb;
            dfv += f_n * cb - f_t * sb;
            dfx += f_n * ce - f_t * se;
            dfz += f_n * se + f_t * ce;
        }
        let dm = if spring.moment {
            dus[c] * f_t + us * dft - dvs[c] * f_n - vs * dfn
        } else {
            0.0
        };
        let (dpxc, dpzc) = if c < 2 { (dpx[c], dpz[c]) } else { (0.0, 0.0) };
        d_q[(0, c)] = dfu / radius;
        d_q[(1, c)] = dfv / radius;
        d_q[(2, c)] = dm / (radius * radius);
        d_res[(0, c)] = dfx;
        d_res[(1, c)] = dfz;
        d_res[(2, c)] = dpxc * fz + px * dfz - dpzc * fx - pz * dfx + dm;
    }
    let mut d_gap = dus;
    d_gap[IN_H] = -1.0;
    NodeLinearisation {
        forces: f,
        resultant: Vector3::new(fx, fz, px * fz - pz * fx + f.q[2] * radius * radius),
        d_q,
        d_resultant: d_res,
        d_gap,
        d_vs: dvs,
    }
}

/// Which globals are unknowns, each with the condition that closes it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Free {
    /// Solve the road distance for this vertical load Fz (N).
    pub load: Option<f64>,
    /// Solve R_e for an unsheared entry.
    pub rolling_radius: bool,
    /// Solve the tip shift for the belt on its rim springs `(k_bx, k_bt)`:
    /// `s = -F_x / k_bx - R M_y / k_bt`.
    pub belt: Option<(f64, f64)>,
}

impl Free {
    fn globals(&self) -> Vec<Global> {
        let mut g = Vec::with_capacity(3);
        if self.load.is_some() {
            g.push(Global::Distance);
        }
        if self.rolling_radius {
            g.push(Global::EffectiveRadius);
        }
        if self.belt.is_some() {
            g.push(Global::TipShift);
        }
        g
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Global {
    Distance,
    EffectiveRadius,
    TipShift,
}

/// Why a bordered solve stopped: the caller falls back to the nested drivers, which
/// name the failure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BorderedFailure;

/// A converged bordered solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BorderedReport {
    /// Newton iterations.
    pub iterations: usize,
    /// Factorisations of the bordered Jacobian (the other iterations were chord steps).
    pub factorisations: usize,
}

/// A factorised bordered Jacobian, kept for chord steps while the active set holds.
#[derive(Debug, Clone)]
pub struct Factorisation {
    active: Vec<bool>,
    globals: Vec<Global>,
    lu: Lu,
    h: Vec<Matrix3<f64>>,
    weights: Vec<Vec<(usize, Vector3<f64>)>>,
    /// Generalised forces of the active nodes at the last iterate (U = T Q).
    q: Vec<Vector3<f64>>,
}

/// Derivatives of the contact force on the ring `[F_x, F_z, M_y]` (model axes) at a
/// converged contact, active set held, everything else (road, R_e, tip shift) fixed.
#[derive(Debug, Clone)]
pub struct Sensitivities {
    /// d/d(road distance).
    pub distance: Vector3<f64>,
    /// d/d(translation of the road along x, `shift.x`).
    pub tip_shift: Vector3<f64>,
    /// d/d(shift of the tips along the road surface, `shift.arc`); equal to
    /// `tip_shift` on the flat road.
    pub arc_shift: Vector3<f64>,
    /// d/d(effective rolling radius).
    pub effective_radius: Vector3<f64>,
    /// d/d(h_local at node j), every node (zero off the contact).
    pub thickness: Vec<Vector3<f64>>,
    /// d/d(relative normal tread stiffness at node j), every node.
    pub stiffness: Vec<Vector3<f64>>,
}

impl<'a> ContactProblem<'a> {
    fn spring(&self, j: usize) -> TreadSpring {
        TreadSpring {
            k_n: self.tread.k_n[j],
            k_t: self.tread.k_t[j],
            h_local: self.tread.h_local[j],
            moment: self.tread.moment,
            softening: self.tread.softening,
        }
    }

    /// The linearisation of node j for the iterate `u`.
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

    /// `d(x_tip, depth)/d(global)` at node j (the chain through [`Road::tip`]).
    fn road_slope(&self, road: &Road, j: usize, g: Global) -> (f64, f64) {
        let phi = self.grid.phi(j);
        match g {
            Global::Distance => (0.0, 1.0),
            Global::EffectiveRadius => {
                let (dx, dd) = road.tip_slope(phi);
                (dx * phi, dd * phi)
            }
            Global::TipShift => road.tip_slope(phi),
        }
    }

    /// d(local inputs)/d(global) applied to `rows` (d(something)/d(inputs)) at node j.
    fn road_column(
        &self,
        road: &Road,
        j: usize,
        g: Global,
        rows: &SMatrix<f64, 3, N_INPUTS>,
    ) -> Vector3<f64> {
        let (dx, dd) = self.road_slope(road, j, g);
        rows.column(IN_X) * dx + rows.column(IN_D) * dd
    }

    fn road_scalar(&self, road: &Road, d: &[f64; N_INPUTS], j: usize, g: Global) -> f64 {
        let (dx, dd) = self.road_slope(road, j, g);
        d[IN_X] * dx + d[IN_D] * dd
    }

    /// The closing conditions at the iterate: value, d/dU at the nodes involved, d/dg.
    #[allow(clippy::type_complexity)]
    fn conditions(
        &self,
        road: &Road,
        state: &ContactState,
        nodes: &[usize],
        lin: &[NodeLinearisation],
        globals: &[Global],
        free: &Free,
    ) -> Vec<(f64, Vec<(usize, Vector3<f64>)>, Vec<f64>)> {
        let ng = globals.len();
        let resultant_condition = |weights: Vector3<f64>| {
            let mut value = 0.0;
            let mut du = Vec::with_capacity(nodes.len());
            let mut dg = vec![0.0; ng];
            for (&j, l) in nodes.iter().zip(lin) {
                value += weights.dot(&l.resultant);
                let wd = weights.transpose() * l.d_resultant;
                du.push((j, Vector3::new(wd[0], wd[1], wd[2])));
                let arr: [f64; N_INPUTS] = std::array::from_fn(|c| wd[c]);
                for (ig, &g) in globals.iter().enumerate() {
                    dg[ig] += self.road_scalar(road, &arr, j, g);
                }
            }
            (value, du, dg)
        };
        globals
            .iter()
            .map(|&g| match g {
                Global::Distance => {
                    let (v, du, dg) = resultant_condition(Vector3::new(0.0, 1.0, 0.0));
                    (v - free.load.unwrap_or(0.0), du, dg)
                }
                Global::EffectiveRadius => {
                    // the leading edge: between the first active node and the one
                    // before it forward, the last and the one after it in reverse
                    let (jb, ja, lb) = match self.machine.direction {
                        Direction::Forward => (nodes[0], nodes[0] - 1, &lin[0]),
                        Direction::Reverse => {
                            let last = nodes.len() - 1;
                            (nodes[last], nodes[last] + 1, &lin[last])
                        }
                    };
                    let la = self.linearisation(road, ja, &state.u[ja]);
                    let (g0, v0) = (la.forces.u_s - self.tread.h_local[ja], la.forces.v_s);
                    let (g1, v1) = (lb.forces.u_s - self.tread.h_local[jb], lb.forces.v_s);
                    let den = g0 - g1;
                    let t = g0 / den;
                    let value = v0 + t * (v1 - v0);
                    let dt0 = -g1 / (den * den);
                    let dt1 = g0 / (den * den);
                    let wa: [f64; N_INPUTS] = std::array::from_fn(|c| {
                        (1.0 - t) * la.d_vs[c] + (v1 - v0) * dt0 * la.d_gap[c]
                    });
                    let wb: [f64; N_INPUTS] =
                        std::array::from_fn(|c| t * lb.d_vs[c] + (v1 - v0) * dt1 * lb.d_gap[c]);
                    let du = vec![
                        (ja, Vector3::new(wa[0], wa[1], wa[2])),
                        (jb, Vector3::new(wb[0], wb[1], wb[2])),
                    ];
                    let dg = globals
                        .iter()
                        .map(|&g| {
                            self.road_scalar(road, &wa, ja, g) + self.road_scalar(road, &wb, jb, g)
                        })
                        .collect();
                    (value, du, dg)
                }
                Global::TipShift => {
                    let (k_bx, k_bt) = free.belt.unwrap_or((1.0, 1.0));
                    let (v, du, mut dg) =
                        resultant_condition(Vector3::new(1.0 / k_bx, 0.0, self.radius / k_bt));
                    for (ig, &g2) in globals.iter().enumerate() {
                        if g2 == Global::TipShift {
                            dg[ig] += 1.0;
                        }
                    }
                    (road.shift.x + road.shift.arc + v, du, dg)
                }
            })
            .collect()
    }

    /// Solve the contact with the globals in `free` as extra unknowns (starting from
    /// `road` and the iterate in `state`); on success `road` and `state` hold the
    /// solution. `cache` keeps the factorised Jacobian between calls (e.g. through a
    /// speed fixed point): while the active set holds and the iteration contracts fast,
    /// steps reuse it (chord Newton) instead of refactorising. Any failure (no
    /// contact, a contact at the window edge, no convergence) is reported without
    /// detail: the nested drivers name it.
    pub fn solve_bordered(
        &self,
        road: &mut Road,
        state: &mut ContactState,
        free: Free,
        tol: f64,
        max_iterations: usize,
        cache: &mut Option<Factorisation>,
    ) -> std::result::Result<BorderedReport, BorderedFailure> {
        let n = self.grid.len;
        let r = self.radius;
        let globals = free.globals();
        let ng = globals.len();
        let phi_span = self.grid.phi(0).abs().max(self.grid.phi(n - 1).abs());
        if cache
            .as_ref()
            .is_some_and(|c| c.globals != globals || c.active.len() != n)
        {
            *cache = None;
        }
        if let Some(c) = cache.as_ref() {
            // the kept forces are the unknowns: U follows from them with this kernel
            let nodes: Vec<usize> = (0..n).filter(|&j| c.active[j]).collect();
            state.u = self.displacements(&nodes, &c.q);
        }
        // The window's end nodes are kept out of the set: the R_e condition needs a
        // clear node before the entry. An iterate may reach them on its way (from the
        // undeformed ring the road's overlap is far wider than the loaded contact: the
        // whole window from ~6.1 kN on the paper tire); only a converged contact that
        // still reaches them is a failure (the window edge, named by the nested drivers).
        let within = |mut set: Vec<bool>| {
            let reached = set[0] || set[n - 1];
            set[0] = false;
            set[n - 1] = false;
            (set, reached)
        };
        let mut active = within(self.active_set(road, &state.u)).0;
        let mut guard = ActiveSetGuard::new(&active);
        let mut last_du = f64::INFINITY;
        let mut factorisations = 0;
        for iteration in 1..=max_iterations {
            let nodes: Vec<usize> = (0..n).filter(|&j| active[j]).collect();
            let na = nodes.len();
            if na == 0 {
                return Err(BorderedFailure);
            }
            let lin: Vec<NodeLinearisation> = nodes
                .iter()
                .map(|&j| self.linearisation(road, j, &state.u[j]))
                .collect();
            let conditions = self.conditions(road, state, &nodes, &lin, &globals, &free);
            // a softening tread law's H moves with the compression: no chord steps
            let refactor = self.tread.softening != 0.0
                || cache.as_ref().is_none_or(|c| c.active != active);
            let chord = !refactor;
            if refactor {
                let m = 3 * na + ng;
                let mut a = DMatrix::<f64>::zeros(m, m);
                for (ia, (&ja, la)) in nodes.iter().zip(&lin).enumerate() {
                    let h = la.d_q.fixed_columns::<3>(0).into_owned();
                    for (ib, &jb) in nodes.iter().enumerate() {
                        let mut blk = -h * self.kernel.block(ja, jb);
                        if ia == ib {
                            blk += Matrix3::identity();
                        }
                        a.fixed_view_mut::<3, 3>(3 * ia, 3 * ib).copy_from(&blk);
                    }
                    for (ig, &g) in globals.iter().enumerate() {
                        let col = self.road_column(road, ja, g, &la.d_q);
                        a.fixed_view_mut::<3, 1>(3 * ia, 3 * na + ig)
                            .copy_from(&(-col));
                    }
                }
                for (ic, (_, du, dg)) in conditions.iter().enumerate() {
                    let row = 3 * na + ic;
                    for (j, w) in du {
                        for (ib, &jb) in nodes.iter().enumerate() {
                            let t = w.transpose() * self.kernel.block(*j, jb);
                            let mut dst = a.fixed_view_mut::<1, 3>(row, 3 * ib);
                            dst += t;
                        }
                    }
                    for (ig, v) in dg.iter().enumerate() {
                        a[(row, 3 * na + ig)] = *v;
                    }
                }
                factorisations += 1;
                *cache = Some(Factorisation {
                    active: active.clone(),
                    globals: globals.clone(),
                    lu: Lu::new(&a),
                    h: lin
                        .iter()
                        .map(|l| l.d_q.fixed_columns::<3>(0).into_owned())
                        .collect(),
                    weights: conditions.iter().map(|c| c.1.clone()).collect(),
                    q: Vec::new(),
                });
            }
            let f = cache.as_mut().expect("factorised above");
            let mut rhs = DVector::<f64>::zeros(3 * na + ng);
            if chord {
                // chord step on the residual: r = [Q_A - Q(U, g); c], U = T Q
                for (ia, la) in lin.iter().enumerate() {
                    rhs.fixed_rows_mut::<3>(3 * ia)
                        .copy_from(&(la.forces.q - f.q[ia]));
                }
                for (ic, (value, _, _)) in conditions.iter().enumerate() {
                    rhs[3 * na + ic] = -value;
                }
            } else {
                // fresh Newton matrix: the linearised system for the new forces directly,
                // (I - H T) Q' - P dg = Q(U) - H U (valid for any U, also right after
                // the active set changed)
                for (ia, (&ja, la)) in nodes.iter().zip(&lin).enumerate() {
                    let fvec = la.forces.q - f.h[ia] * state.u[ja];
                    rhs.fixed_rows_mut::<3>(3 * ia).copy_from(&fvec);
                }
                for (ic, (value, _, _)) in conditions.iter().enumerate() {
                    let lin_u: f64 = f.weights[ic].iter().map(|(j, w)| w.dot(&state.u[*j])).sum();
                    rhs[3 * na + ic] = -value + lin_u;
                }
            }
            let Some(sol) = f.lu.solve(&rhs) else {
                *cache = None;
                return Err(BorderedFailure);
            };
            let q: Vec<Vector3<f64>> = (0..na)
                .map(|i| {
                    let x = sol.fixed_rows::<3>(3 * i).into_owned();
                    if chord { f.q[i] + x } else { x }
                })
                .collect();
            f.q = q.clone();
            let mut dg_max = 0.0_f64;
            for (ig, &g) in globals.iter().enumerate() {
                let dg = sol[3 * na + ig];
                if !dg.is_finite() {
                    *cache = None;
                    return Err(BorderedFailure);
                }
                match g {
                    Global::Distance => {
                        road.distance += dg;
                        dg_max = dg_max.max(dg.abs());
                    }
                    Global::EffectiveRadius => {
                        road.effective_radius += dg;
                        dg_max = dg_max.max(dg.abs() * phi_span);
                    }
                    Global::TipShift => {
                        road.shift.arc += dg;
                        dg_max = dg_max.max(dg.abs());
                    }
                }
            }
            let u_new = self.displacements(&nodes, &q);
            let du = max_change(&u_new, &state.u, r).max(dg_max);
            state.u = u_new;
            if !du.is_finite() {
                *cache = None;
                return Err(BorderedFailure);
            }
            // A chord step converges linearly: the error left after it is about
            // contraction x step, so it only ends the iteration when that is far below
            // the tolerance (a fresh Newton step leaves a quadratically small error).
            let settled = if chord {
                du * (du / last_du) < 1e-3 * tol
            } else {
                true
            };
            if chord && du > 0.25 * last_du {
                // the kept factorisation has gone stale: refactorise next iteration
                *cache = None;
            }
            last_du = du;
            let (proposed, reached) = within(self.active_set(road, &state.u));
            let update = guard.update(&active, proposed, |j| self.gap(road, j, &state.u[j]).abs());
            if update.held && du < tol && settled {
                // a converged contact reaching the window's end nodes is the window
                // edge; one whose set a node pinned by the cycle guard contradicts by
                // more than DISPUTED_GAP is not a solution (measured: 0.46 mm of
                // penetration outside the set on a drum at the window's limit)
                if reached || self.set_violation(road, state, &active) > DISPUTED_GAP {
                    return Err(BorderedFailure);
                }
                state.active = active;
                return Ok(BorderedReport {
                    iterations: iteration,
                    factorisations,
                });
            }
            active = update.next;
        }
        Err(BorderedFailure)
    }

    /// Derivatives of the contact force on the ring at the converged `state` (its
    /// active set held) with respect to the road distance, the tip shift, R_e and the
    /// tread thickness and relative normal stiffness at every node: one factorisation
    /// of `I - H_A T_AA`, three adjoint right-hand sides.
    pub fn sensitivities(&self, road: &Road, state: &ContactState) -> Option<Sensitivities> {
        let n = self.grid.len;
        let nodes: Vec<usize> = (0..n).filter(|&j| state.active[j]).collect();
        let na = nodes.len();
        let lin: Vec<NodeLinearisation> = nodes
            .iter()
            .map(|&j| self.linearisation(road, j, &state.u[j]))
            .collect();
        let mut a = DMatrix::<f64>::identity(3 * na, 3 * na);
        // G = dF/dQ_A = sum_j dF/dU_j T_jA (3 x 3na)
        let mut g = DMatrix::<f64>::zeros(3, 3 * na);
        for (ia, (&ja, la)) in nodes.iter().zip(&lin).enumerate() {
            let h = la.d_q.fixed_columns::<3>(0).into_owned();
            let dfu = la.d_resultant.fixed_columns::<3>(0).into_owned();
            for (ib, &jb) in nodes.iter().enumerate() {
                let t = self.kernel.block(ja, jb);
                let mut blk = a.fixed_view_mut::<3, 3>(3 * ia, 3 * ib);
                blk -= h * t;
                let mut gb = g.fixed_view_mut::<3, 3>(0, 3 * ib);
                gb += dfu * t;
            }
        }
        // adjoint: (I - H T)^T W = G^T, so that dF/dp = dF/dp|_direct + W^T dQ/dp
        let w = Lu::new_transposed(&a).solve_matrix(&g.transpose())?;
        let mut s = Sensitivities {
            distance: Vector3::zeros(),
            tip_shift: Vector3::zeros(),
            arc_shift: Vector3::zeros(),
            effective_radius: Vector3::zeros(),
            thickness: vec![Vector3::zeros(); n],
            stiffness: vec![Vector3::zeros(); n],
        };
        for (ia, (&j, l)) in nodes.iter().zip(&lin).enumerate() {
            let wj = w.fixed_view::<3, 3>(3 * ia, 0).transpose(); // 3 outputs x 3 q comps
            let total = l.d_resultant + wj * l.d_q;
            let phi = self.grid.phi(j);
            let (dx, dd) = road.tip_slope(phi);
            let along = total.column(IN_X) * dx + total.column(IN_D) * dd;
            s.distance += total.column(IN_D);
            s.tip_shift += total.column(IN_X);
            s.arc_shift += along;
            s.effective_radius += along * phi;
            s.thickness[j] = total.column(IN_H).into_owned();
            s.stiffness[j] = total.column(IN_E).into_owned();
        }
        Some(s)
    }
}

/// The fast path of [`super::solve_contact`]: one bordered Newton system (loaded radius
/// and R_e as unknowns beside the contact forces) per spin speed, warm-started (with
/// its factorisation kept) through the speed fixed point. `Ok(None)` when it does not
/// converge cleanly (no contact, the window edge, bottoming out, no convergence): the
/// nested drivers then solve and name the failure.
pub(super) fn solve_contact_bordered(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    omega: f64,
    v_lin: Option<f64>,
    opts: &ContactOptions,
) -> Result<Option<ContactSolution>> {
    let free_radius = tire.free_radius();
    let distance = match control {
        Control::LoadedRadius(rl) => rl,
        Control::Load(load) => free_radius - load / point_stiffness(tire, omega, 0, opts)?,
    };
    let mut road = Road::new(
        distance,
        match rolling {
            RollingRadius::Given(re) => re,
            RollingRadius::Solve => free_radius - (free_radius - distance) / 3.0,
        },
        opts.machine.drum_radius,
    );
    let free = Free {
        load: match control {
            Control::Load(load) => Some(load),
            Control::LoadedRadius(_) => None,
        },
        rolling_radius: rolling == RollingRadius::Solve,
        belt: None,
    };
    let (mut prepared, mut state) = prepare_started(tire, omega, 0, opts, v_lin, &mut road, free)?;
    let Some(v) = v_lin else {
        // the spin is given: one bordered solve
        let problem = prepared.problem(tire.r);
        let Ok(report) = problem.solve_bordered(
            &mut road,
            &mut state,
            free,
            opts.tol,
            opts.max_iterations,
            &mut None,
        ) else {
            return Ok(None);
        };
        let (it, spin) = (report.iterations, prepared.kernel.omega);
        return Ok(finish(&problem, &road, &state, spin, tire, it, it));
    };
    let Some((total, last)) = speed_fixed_point(
        &mut prepared,
        tire,
        v,
        0,
        opts,
        &mut road,
        &mut state,
        free,
        30,
        |_, _, _| false,
    )?
    else {
        return Ok(None);
    };
    let problem = prepared.problem(tire.r);
    let spin = prepared.kernel.omega;
    Ok(finish(&problem, &road, &state, spin, tire, total, last))
}

/// The speed fixed point `omega = V / R_e` around bordered solves (the solve of
/// [`super::solve_contact`] at a travel speed, and of the coupled setup): each round
/// rebuilds the kernel for the new spin and re-solves warm, the factorisation kept
/// (chord steps) while the active set holds, until omega changes by at most 1e-12 of
/// itself. `prepared` holds the kernel of the start spin; `adjust` may move the road
/// after a solve (the drum's split of the belt slip) and asks for another solve at the
/// same spin by returning true. Returns the Newton iterations `(in all, of the last
/// solve)`, or `None` when a solve did not converge cleanly or the fixed point did not
/// settle in `rounds` rounds (the nested drivers then solve and name the failure).
#[allow(clippy::too_many_arguments)]
pub(crate) fn speed_fixed_point(
    prepared: &mut Prepared,
    tire: &Tire,
    speed: f64,
    n_min: usize,
    opts: &ContactOptions,
    road: &mut Road,
    state: &mut ContactState,
    free: Free,
    rounds: usize,
    mut adjust: impl FnMut(&ContactProblem, &mut Road, &ContactState) -> bool,
) -> Result<Option<(usize, usize)>> {
    let mut omega = prepared.kernel.omega.abs();
    let mut total = 0;
    let mut cache = None;
    // the previous spin and its fixed-point residual V / R_e - omega, for the secant
    let mut previous: Option<(f64, f64)> = None;
    for _ in 0..=rounds {
        let problem = prepared.problem(tire.r);
        let Ok(report) =
            problem.solve_bordered(road, state, free, opts.tol, opts.max_iterations, &mut cache)
        else {
            return Ok(None);
        };
        total += report.iterations;
        if adjust(&problem, road, state) {
            continue;
        }
        let new_omega = speed / road.effective_radius;
        let residual = new_omega - omega;
        if residual.abs() <= 1e-12 * omega {
            return Ok(Some((total, report.iterations)));
        }
        // a secant on the residual once two spins are known (R_e depends on omega
        // only weakly and smoothly: superlinear instead of the plain iteration's
        // linear convergence); the plain step where the secant is not usable
        let secant = previous
            .filter(|&(w0, r0)| r0 != residual && w0 != omega)
            .map(|(w0, r0)| omega - residual * (omega - w0) / (residual - r0))
            .filter(|w| w.is_finite() && *w > 0.0 && (w - new_omega).abs() <= residual.abs());
        previous = Some((omega, residual));
        omega = secant.unwrap_or(new_omega);
        prepared.set_speed(tire, omega, n_min, opts.n_max)?;
    }
    Ok(None)
}

/// The solution of a converged bordered solve, or `None` when the contact bottoms out
/// or has no interior edges (the nested drivers then name it).
fn finish(
    problem: &ContactProblem,
    road: &Road,
    state: &ContactState,
    omega: f64,
    tire: &Tire,
    total: usize,
    last: usize,
) -> Option<ContactSolution> {
    if !problem.is_clean(road, state) {
        return None;
    }
    Some(solution_of(problem, road, state, omega, tire, total, last))
}

/// The point-load radial stiffness of the ring, `R / T_uu(0)` (N/m), for the first
/// guess of the deflection (as the nested load control starts).
pub(crate) fn point_stiffness(
    tire: &Tire,
    omega: f64,
    n_min: usize,
    opts: &ContactOptions,
) -> Result<f64> {
    opts.machine.validate(tire, opts.window)?;
    let signed = opts.machine.direction.sign() * omega;
    Ok(tire.r / crate::flexibility::modal_block(tire, signed, 0.0, n_min, opts.n_max)?[(0, 0)])
}

/// The prepared problem (`n_min..=n_max` modes) and the start of its bordered solve:
/// the spin `omega` (rad/s), or with a travel speed `speed` (m/s) the spin of the
/// coarse start's speed fixed point, so that the fine kernel is built once for the
/// spin it will start from; `road` (the guess) receives the coarse solution's road.
/// Without a coarse start (see [`coarse_solution`]) the undeformed ring.
#[allow(clippy::too_many_arguments)]
pub(crate) fn prepare_started(
    tire: &Tire,
    omega: f64,
    n_min: usize,
    opts: &ContactOptions,
    speed: Option<f64>,
    road: &mut Road,
    free: Free,
) -> Result<(Prepared, ContactState)> {
    let (grid, tread) = Prepared::layout(tire, opts)?;
    let signed = opts.machine.direction.sign() * omega;
    let coarse = coarse_solution(tire, &grid, &tread, opts, signed, n_min, speed, road, free)?;
    let omega = match (&coarse, speed) {
        (Some((c, _, _)), Some(_)) => c.kernel.omega.abs(),
        _ => omega,
    };
    let prepared = Prepared::with_layout(tire, omega, n_min, opts, grid, tread)?;
    let state = match coarse {
        Some((c, start, state)) => {
            *road = start;
            carry_over(&c, &start, &state, &prepared, tire)
        }
        None => ContactState::undeformed(prepared.grid.len),
    };
    Ok((prepared, state))
}

/// Arc length between nodes (m) that the coarse start aims at: about a sixth of a
/// small car tire's contact length, so that even a light load puts several nodes in
/// contact.
const COARSE_SPACING: f64 = 8e-3;

/// Largest coarsening of one level of the coarse start (a finer grid is started from
/// a start that is itself started coarser).
const COARSENING: usize = 4;

/// The bordered problem of the grid `fine` and tread `tread` (road guess `road`,
/// globals `free`, spin `omega` signed) solved on a grid about [`COARSENING`] times
/// coarser — itself started the same way — with the speed fixed point run there when
/// the travel speed `speed` is given (m/s): the start of the fine solve
/// ([`carry_over`]). From the undeformed ring every node the road reaches is active at
/// first (about twice the final contact), and the first factorisations, by far the
/// largest, are spent shrinking it; from the coarse solution the fine solve starts
/// next to its active set.
///
/// Returns the coarse problem, road (distance, R_e, tip shift) and state; `None` when
/// the grid is already coarse or the coarse solve does not converge cleanly (the fine
/// solve then starts from the undeformed ring).
#[allow(clippy::too_many_arguments)]
fn coarse_solution(
    tire: &Tire,
    fine: &Grid,
    tread: &Tread,
    opts: &ContactOptions,
    omega: f64,
    n_min: usize,
    speed: Option<f64>,
    road: &Road,
    free: Free,
) -> Result<Option<(Prepared, Road, ContactState)>> {
    let intervals = fine.len - 1;
    let factor = ((COARSE_SPACING / (tire.r * fine.dphi)) as usize).min(COARSENING);
    let coarse_intervals = intervals.div_ceil(factor.max(1));
    if factor < 2 || coarse_intervals < 8 {
        return Ok(None);
    }
    let grid = Grid {
        phi0: fine.phi0,
        dphi: fine.dphi * intervals as f64 / coarse_intervals as f64,
        len: coarse_intervals + 1,
    };
    // the tread of the nearest fine node, its springs for the coarse spacing
    let scale = grid.dphi / fine.dphi;
    let nearest: Vec<usize> = (0..grid.len)
        .map(|i| (((grid.phi(i) - fine.phi0) / fine.dphi).round() as usize).min(intervals))
        .collect();
    let coarse_tread = Tread {
        h_local: nearest.iter().map(|&j| tread.h_local[j]).collect(),
        k_n: nearest.iter().map(|&j| tread.k_n[j] * scale).collect(),
        k_t: nearest.iter().map(|&j| tread.k_t[j] * scale).collect(),
        moment: tread.moment,
        softening: tread.softening,
    };
    let start = coarse_solution(
        tire,
        &grid,
        &coarse_tread,
        opts,
        omega,
        n_min,
        speed,
        road,
        free,
    )?;
    let spin = match (&start, speed) {
        (Some((c, _, _)), Some(_)) => c.kernel.omega,
        _ => omega,
    };
    let kernel = Kernel::build(tire, spin, &grid, n_min, opts.n_max)?;
    let mut coarse = Prepared {
        grid,
        kernel,
        tread: coarse_tread,
        machine: opts.machine,
    };
    let (mut road, mut state) = match start {
        Some((c, start, state)) => {
            let state = carry_over(&c, &start, &state, &coarse, tire);
            (start, state)
        }
        None => (*road, ContactState::undeformed(coarse.grid.len)),
    };
    let solved = match speed {
        Some(v) => speed_fixed_point(
            &mut coarse,
            tire,
            v,
            n_min,
            opts,
            &mut road,
            &mut state,
            free,
            30,
            |_, _, _| false,
        )?
        .is_some(),
        None => coarse
            .problem(tire.r)
            .solve_bordered(
                &mut road,
                &mut state,
                free,
                opts.tol,
                opts.max_iterations,
                &mut None,
            )
            .is_ok(),
    };
    if !solved || !coarse.problem(tire.r).is_clean(&road, &state) {
        return Ok(None);
    }
    Ok(Some((coarse, road, state)))
}

/// The start on `fine` of the converged contact `state` on the coarser `coarse` (road
/// `road`): its nodal forces as a force density per radian, linear between the coarse
/// nodes, lumped at the fine nodes, and `U = T Q` there.
fn carry_over(
    coarse: &Prepared,
    road: &Road,
    state: &ContactState,
    fine: &Prepared,
    tire: &Tire,
) -> ContactState {
    let problem = coarse.problem(tire.r);
    let density: Vec<Vector3<f64>> = (0..coarse.grid.len)
        .map(|i| {
            if state.active[i] {
                problem.forces(road, i, &state.u[i]).q / coarse.grid.dphi
            } else {
                Vector3::zeros()
            }
        })
        .collect();
    let (mut nodes, mut q) = (Vec::new(), Vec::new());
    for j in 0..fine.grid.len {
        let at = (fine.grid.phi(j) - coarse.grid.phi0) / coarse.grid.dphi;
        let i = (at.floor().max(0.0) as usize).min(coarse.grid.len - 2);
        let t = at - i as f64;
        let value = (density[i] * (1.0 - t) + density[i + 1] * t) * fine.grid.dphi;
        if value != Vector3::zeros() {
            nodes.push(j);
            q.push(value);
        }
    }
    let fine_problem = fine.problem(tire.r);
    let u = fine_problem.displacements(&nodes, &q);
    let active = fine_problem.active_set(road, &u);
    ContactState { u, active }
}
