//! Bordered Newton: the contact solve with the road's position, the effective rolling
//! radius and the tip shift as extra unknowns, and the implicit sensitivities of the
//! converged contact.
//!
//! The nested drivers (a secant on R_e inside a secant on the loaded radius, each
//! round a full contact solve) become one Newton system per spin speed: the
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
//! derivatives (every derivative analytic, from the tread law's
//! [`node_linearisation`](super::tread::node_linearisation)). The same
//! factorisation, transposed, gives the derivatives of the contact force on the belt
//! with respect to the road, the tip shift and the tread thickness and stiffness at
//! every node ([`ContactProblem::sensitivities`]) — the linear model's inputs, by one
//! adjoint solve with three right-hand sides instead of forty perturbed contact
//! solves.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::linalg::Lu;
use crate::machine::Direction;

use super::newton::{ActiveSetGuard, ContactProblem, ContactState, DISPUTED_GAP, max_change};
use super::tread::{IN_D, IN_E, IN_H, IN_X, N_INPUTS, NodeLinearisation, Road};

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
            let refactor =
                self.tread.softening != 0.0 || cache.as_ref().is_none_or(|c| c.active != active);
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
            let mut u_new = self.displacements(&nodes, &q);
            let mut du = max_change(&u_new, &state.u, r).max(dg_max);
            let limit = self.tread.step_limit();
            if du > limit {
                // a softening law's Newton step from far overshoots: damp it
                let lambda = limit / du;
                for (ig, &g) in globals.iter().enumerate() {
                    let back = (1.0 - lambda) * sol[3 * na + ig];
                    match g {
                        Global::Distance => road.distance -= back,
                        Global::EffectiveRadius => road.effective_radius -= back,
                        Global::TipShift => road.shift.arc -= back,
                    }
                }
                for (un, uo) in u_new.iter_mut().zip(&state.u) {
                    *un = uo + (*un - uo) * lambda;
                }
                du = limit;
            }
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
