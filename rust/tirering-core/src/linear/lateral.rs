//! The out-of-plane half of the fast solver (SPEC §13): the lateral model linearised
//! about the coupled static state and solved per harmonic.
//!
//! One-way coupling: the in-plane linear model ([`super::LinearModel`]) gives the belt's
//! in-plane motion; the static contact of the [`Setup`] gives the patch — the active
//! nodes j with the ISO X_j of their tread tips, their heights Z_j below the belt
//! centre, their normal forces N_j and the interpolated edges X_e (leading) and X_x
//! (trailing). The lateral brush with laid tips then acts on the out-of-plane belt
//! `p = [y_b, gamma_b, psi_b]` (ISO: lateral translation, tilt about +X, yaw about +Z).
//!
//! **Laid tips per harmonic.** A tip at node j was laid at the leading edge when its
//! element entered, `|phi_j - phi_e| / |omega|` earlier, at the base position of that
//! instant: with the wheel angle `chi = |omega| t` every harmonic `e^{i k chi}` of the
//! belt motion reaches the tip through the delay factor
//! `D_j = e^{-i k |phi_j - phi_e|}` (independent of speed: the pattern turns with the
//! wheel). A material source `a cos(k theta) + b sin(k theta)` sits at node j as the
//! phasor `c_sigma e^{-i sigma k phi_j}`, `c_sigma = a + i sigma b` (sigma = -1 in
//! reverse; theta = phi - sigma chi); an element carries its own source value from
//! entry, so sources enter without delay.
//!
//! With the base path `B(X) = y_b + h_c gamma_b + X psi_b - (gamma_b + Gamma) X^2/(2 R0)
//! + A X` (A = ply steer + machine steer, Gamma = conicity + machine camber) a node's
//! tread deflection is `d_j = B(X_e at entry) - B(X_j now)` and its force
//! `f_j = k'_Y ds (1 + e_y) d_j`. The resultants on the belt are
//! `[F_cy, M_cx, M_cz] = sum_j [f_j, (y_tip,j - y_b) N_j - Z_j f_j, X_j f_j]`; without a
//! lateral tread (k'_Y = 0) no tip is laid and the normal force acts at the base,
//! `(y_base,j - y_b) N_j`.
//!
//! **Mean.** Constant sources and the belt's static state solve the 3 x 3 balance
//! `(K - L_0) p_0 = S_0 s_0` (the belt free; `L_0` the static lateral contact
//! stiffness, which does not see y_b).
//!
//! **Harmonics.** Per order k the belt answers
//! `(K - (k w)^2 M + i k w C + i k w G - L_k) P_k = drive_k` with the gyroscopic
//! coupling `G` (`-I_b omega` from yaw rate into tilt, `+I_b omega` from tilt rate into
//! yaw; omega signed), `L_k` the laid-tip contact matrix, and a drive from the
//! harmonic sources (ply steer, conicity, lateral stiffness variation under the static
//! deflection), the couple unbalance `(M_ux, M_uz) = (d F_uz, -d F_uX)` and the
//! **modulation** of the static lateral deflection by the in-plane variation: the patch
//! edges, the tip positions, h_c and N_j move with the in-plane belt motion and the
//! run-out and stiffness patterns (their derivatives by one direct solve of the
//! converged contact's linearisation, many right-hand sides), and the static lateral
//! deflection (`u1` = total static steer `psi_b0 + A_0`, `u2` = total static camber
//! `gamma_b0 + Gamma_0`, `u3 = gamma_b0`) turns that into lateral force: the way RFV
//! couples into LFV. The trailing edge's motion adds `sigma (k'_Y R (1 + e_0)) d(X_x)
//! dphi_x` (the leading edge adds nothing: a tip is laid undeflected).
//!
//! **Spindle** (ISO, about the wheel centre; the rim springs act at the belt centre):
//! `Fy = k_by y_b + c_by y_b'`, `Mx = k_bgamma gamma_b + c_bg gamma_b' + y_b F_sz - z_b F_sy`,
//! `Mz = k_bpsi psi_b + c_bp psi_b' + X_b F_sy - y_b F_sX` with the belt centre's ISO
//! `X_b = -x_b` and `F_sX = -F_sx` (model axes x_b, F_sx of §5), each product
//! linearised about the means; a two-plane counterbalance takes the couple unbalance's
//! moments off the spindle.
//!
//! **Order of the approximation.** Linear in the varying sources about the static
//! state with the constant ones on (so constant ply steer or conicity times an
//! in-plane harmonic is kept, a product of two harmonic sources is not: e.g. a 5 %
//! e_y under a belt answer of its own moves the mean by ~0.3 % of itself at 120 km/h).
//! Material angles are those of the in-plane fast solver (without the static windup
//! theta_b0 that the time stepping adds, a phase of k theta_b0 ~ 4e-3 rad on every
//! source alike).
//!
//! Every per-order quantity is built once per (setup, orders); a response is a 3 x 3
//! complex solve per order.

use std::f64::consts::PI;

use nalgebra::{Complex, DMatrix, Matrix3, RowVector3, SMatrix, Vector3};

use crate::contact::Road;
use crate::contact::tread::NodeLinearisation;
use crate::error::{Error, Result};
use crate::lateral::belt::LateralBelt;
use crate::linalg::Lu;
use crate::machine::Machine;
use crate::nonuniformity::{
    Counterbalance, Fourier, NonUniformity, unbalance_couple, unbalance_phasor,
};
use crate::params::Tire;
use crate::rigid_ring::RigidRing;
use crate::setup::Setup;
use crate::uniformity::Harmonic;

use super::{BeltResponse, Expansion, LinearModel, LinearResponse, expand, expansion_setup};

type C64 = Complex<f64>;

/// Local inputs of [`NodeLinearisation`] used here (see `contact::bordered`).
const IN_D: usize = 3;
const IN_X: usize = 4;
const IN_H: usize = 5;
const IN_E: usize = 6;

/// In-plane inputs of the modulation per order: the belt phasor `[x_b, z_b, theta_b]`
/// (model axes), the assembly run-out and the normal stiffness variation (per unit
/// `c_sigma`).
const N_MOD: usize = 5;

/// `K - nu^2 M + i nu (C + G)` of the free belt out of plane at angular frequency
/// `nu` (rad/s): the gyroscopic coupling `G` of `belt`'s spin.
pub fn dynamic_matrix(belt: &LateralBelt, nu: f64) -> Matrix3<C64> {
    let c = belt.velocity_matrix();
    Matrix3::from_fn(|r, col| {
        let k = if r == col {
            belt.stiffness[r] - nu * nu * belt.mass[r]
        } else {
            0.0
        };
        C64::new(k, nu * c[(r, col)])
    })
}

/// Spindle harmonics of the out-of-plane answer, ISO axes (SPEC §13).
#[derive(Debug, Clone, PartialEq)]
pub struct LateralResponse {
    /// Mean and harmonics 1..=K of Fy (N).
    pub fy: (f64, Vec<Harmonic>),
    /// Mx (N m) about the wheel centre.
    pub mx: (f64, Vec<Harmonic>),
    /// Mz (N m) about the wheel centre.
    pub mz: (f64, Vec<Harmonic>),
    /// Overall peak-to-peak of fy, mx, mz over one revolution (from the harmonics).
    pub peak_to_peak: [f64; 3],
    /// Mean belt state `[y_b, gamma_b, psi_b]`.
    pub belt_mean: Vector3<f64>,
    /// Belt phasors per order 1..=K.
    pub belt_phasors: Vec<Vector3<C64>>,
}

/// The static patch of the setup, ISO X and Z of the tips.
#[derive(Debug, Clone)]
struct Patch {
    /// Active nodes: (index, phi, X, Z, N).
    nodes: Vec<(usize, f64, f64, f64, f64)>,
    phi_e: f64,
    x_e: f64,
    x_x: f64,
    z_x: f64,
}

/// Per-order terms of the lateral model.
#[derive(Debug, Clone)]
struct OrderTerms {
    /// Contact force per unit belt phasor: the part proportional to `1 + e_0`.
    l_k: Matrix3<C64>,
    /// ... and the normal-load part, which acts on M_cx alone (N_j at the laid tip's
    /// offset): the M_cx row.
    l_n: RowVector3<C64>,
    /// Ply steer drive per unit c_sigma (the `1 + e_0` part) and its M_cx normal-load
    /// part.
    ply: Vector3<C64>,
    ply_n: C64,
    /// Conicity drive per unit c_sigma, likewise.
    con: Vector3<C64>,
    con_n: C64,
    /// Modulation per unit in-plane input, per static deflection u1, u2, u3: the
    /// `1 + e_0` part and the M_cx normal-load part.
    mod_k: [SMatrix<C64, 3, N_MOD>; 3],
    mod_n: [SMatrix<C64, 1, N_MOD>; 3],
}

impl OrderTerms {
    /// The laid-tip contact matrix for the lateral stiffness scale `1 + e_0`.
    fn contact_matrix(&self, scale: f64) -> Matrix3<C64> {
        let mut l = self.l_k * C64::new(scale, 0.0);
        for c in 0..3 {
            l[(1, c)] += self.l_n[c];
        }
        l
    }
}

/// The lateral fast model of one (tire, load, speed, machine).
#[derive(Debug, Clone)]
pub struct LateralLinearModel {
    /// Signed spin (rad/s).
    pub omega: f64,
    tire: Tire,
    /// The machine's steer and camber misalignment (rad).
    alignment: (f64, f64),
    orders: Vec<OrderTerms>,
    /// Nominal R_e (the unbalance radius by default).
    effective_radius: f64,
    /// The setup's static in-plane belt state.
    q0: Vector3<f64>,
}

/// Derivatives of the patch with respect to one real in-plane input.
#[derive(Debug, Clone, Default)]
struct PatchChange {
    /// dN_j per active node (the patch's order).
    n: Vec<f64>,
    /// dX_j, dZ_j per active node.
    x: Vec<f64>,
    z: Vec<f64>,
    /// dh_c.
    h_c: f64,
    /// dX_e and dphi_x.
    x_e: f64,
    phi_x: f64,
}

impl LateralLinearModel {
    /// Build the lateral model about `setup`'s static state for orders 0..=n_orders.
    pub fn new(setup: &Setup, n_orders: usize) -> Result<LateralLinearModel> {
        crate::error::size_in("n_harmonics", n_orders, 1, crate::limits::MAX_ORDERS)?;
        let tire = setup.tire;
        let grid = setup.prepared.grid;
        let road = Road::at_belt(
            setup.loaded_radius,
            setup.effective_radius,
            &setup.q0,
            tire.r,
            setup.prepared.machine.drum_radius,
        );
        let problem = setup.prepared.problem(tire.r);
        let state = &setup.state;
        let sigma = setup.omega.signum();
        let r0 = tire.free_radius();
        let h_c = road.distance;
        let kappa = tire.k_tread_y * tire.r * grid.dphi;
        let n = grid.len;
        let first = state.active.iter().position(|&a| a);
        let last = state.active.iter().rposition(|&a| a);
        let (Some(first), Some(last)) = (first, last) else {
            return Err(Error::invalid("load", setup.load, "a contact patch"));
        };
        if first == 0 || last == n - 1 {
            return Err(Error::invalid(
                "window",
                grid.phi(0),
                "a patch inside the window",
            ));
        }
        let lin: Vec<NodeLinearisation> = (0..n)
            .map(|j| problem.linearisation(&road, j, &state.u[j]))
            .collect();
        let tip = |phi: f64| {
            let (x, d) = road.tip(phi);
            (-x, -d)
        };
        let active: Vec<usize> = (first..=last).filter(|&j| state.active[j]).collect();
        let (phi_e, phi_x) = (setup.solution.phi_entry, setup.solution.phi_exit);
        let patch = Patch {
            nodes: active
                .iter()
                .map(|&j| {
                    let phi = grid.phi(j);
                    let (x, z) = tip(phi);
                    (j, phi, x, z, lin[j].resultant[1])
                })
                .collect(),
            phi_e,
            x_e: tip(phi_e).0,
            x_x: tip(phi_x).0,
            z_x: tip(phi_x).1,
        };

        // --- direct derivatives of the converged contact (active set held) ---
        let na = active.len();
        let mut a = DMatrix::<f64>::identity(3 * na, 3 * na);
        for (ia, &ja) in active.iter().enumerate() {
            let h = lin[ja].d_q.fixed_columns::<3>(0).into_owned();
            for (ib, &jb) in active.iter().enumerate() {
                let mut blk = a.fixed_view_mut::<3, 3>(3 * ia, 3 * ib);
                blk -= h * problem.kernel.block(ja, jb);
            }
        }
        let lu = Lu::new(&a);
        // columns: belt z_b, x_b, theta_b; then per order k: run-out cos, sin,
        // stiffness cos, sin
        let n_cols = 3 + 4 * (n_orders + 1);
        // local input change per node and column: (input index, value) pairs
        let local = |j: usize, col: usize| -> [(usize, f64); 2] {
            let phi = grid.phi(j);
            match col {
                0 => [(IN_D, 1.0), (IN_D, 0.0)],
                1 => [(IN_X, -1.0), (IN_X, 0.0)],
                2 => {
                    let (dx, dd) = road.tip_slope(phi);
                    [(IN_X, -tire.r * dx), (IN_D, -tire.r * dd)]
                }
                _ => {
                    let c = col - 3;
                    let (k, kind) = (c / 4, c % 4);
                    let (s, co) = (k as f64 * phi).sin_cos();
                    let v = if kind % 2 == 0 { co } else { s };
                    let input = if kind < 2 { IN_H } else { IN_E };
                    [(input, v), (input, 0.0)]
                }
            }
        };
        let mut rhs = DMatrix::<f64>::zeros(3 * na, n_cols);
        for (ia, &j) in active.iter().enumerate() {
            for col in 0..n_cols {
                for (input, v) in local(j, col) {
                    for r in 0..3 {
                        rhs[(3 * ia + r, col)] += lin[j].d_q[(r, input)] * v;
                    }
                }
            }
        }
        let dq = lu.solve_matrix(&rhs).ok_or_else(|| Error::NoConvergence {
            what: "lateral linear model (singular contact Jacobian)".into(),
            iterations: 0,
            residual: f64::INFINITY,
        })?;
        // displacement change at node j for column col
        let du = |j: usize, col: usize| -> Vector3<f64> {
            let mut u = Vector3::zeros();
            for (ib, &jb) in active.iter().enumerate() {
                let q = Vector3::new(
                    dq[(3 * ib, col)],
                    dq[(3 * ib + 1, col)],
                    dq[(3 * ib + 2, col)],
                );
                u += problem.kernel.block(j, jb) * q;
            }
            u
        };
        let gap0 = |j: usize| {
            let (us, _) = problem.kinematics(&road, j, &state.u[j]);
            us - problem.tread.h_local[j]
        };
        let d_gap = |j: usize, col: usize, u: &Vector3<f64>| -> f64 {
            let l = &lin[j];
            let mut g = l.d_gap[0] * u[0] + l.d_gap[1] * u[1] + l.d_gap[2] * u[2];
            for (input, v) in local(j, col) {
                g += l.d_gap[input] * v;
            }
            g
        };
        let forward = sigma > 0.0;
        let changes: Vec<PatchChange> = (0..n_cols)
            .map(|col| {
                let n_ch = active
                    .iter()
                    .map(|&j| {
                        let u = du(j, col);
                        let l = &lin[j];
                        let mut v = (0..3).map(|c| l.d_resultant[(1, c)] * u[c]).sum::<f64>();
                        for (input, x) in local(j, col) {
                            v += l.d_resultant[(1, input)] * x;
                        }
                        v
                    })
                    .collect();
                // interpolated edges: phi_lo = phi_{first-1} + t dphi, t = g0/(g0 - g1)
                let edge_change = |clear: usize, touching: usize| -> f64 {
                    let (g0, g1) = (gap0(clear), gap0(touching));
                    let dg0 = d_gap(clear, col, &du(clear, col));
                    let dg1 = d_gap(touching, col, &du(touching, col));
                    (g0 * dg1 - g1 * dg0) / ((g0 - g1) * (g0 - g1))
                };
                let dphi_lo = edge_change(first - 1, first) * grid.dphi;
                let dphi_hi = -edge_change(last + 1, last) * grid.dphi;
                let (dphi_e, dphi_x) = if forward {
                    (dphi_lo, dphi_hi)
                } else {
                    (dphi_hi, dphi_lo)
                };
                // tips: X = -x_tip, Z = -D; the belt columns move the road
                let tip_change = |phi: f64, dphi: f64| -> (f64, f64) {
                    let (dx, dd) = road.tip_slope(phi);
                    let ds = setup.effective_radius * dphi;
                    let (x, d) = match col {
                        0 => (dx * ds, 1.0 + dd * ds),
                        1 => (-1.0 + dx * ds, dd * ds),
                        2 => (dx * (ds - tire.r), dd * (ds - tire.r)),
                        _ => (dx * ds, dd * ds),
                    };
                    (-x, -d)
                };
                let (x, z): (Vec<f64>, Vec<f64>) =
                    active.iter().map(|&j| tip_change(grid.phi(j), 0.0)).unzip();
                PatchChange {
                    n: n_ch,
                    x,
                    z,
                    h_c: if col == 0 { 1.0 } else { 0.0 },
                    x_e: tip_change(phi_e, dphi_e).0,
                    phi_x: dphi_x,
                }
            })
            .collect();

        let orders = (0..=n_orders)
            .map(|k| {
                let laid = tire.k_tread_y > 0.0;
                order_terms(k, sigma, &patch, &changes, kappa, grid.dphi, h_c, r0, laid)
            })
            .collect();
        let machine = setup.prepared.machine;
        Ok(LateralLinearModel {
            omega: setup.omega,
            tire,
            alignment: (machine.steer, machine.camber),
            orders,
            effective_radius: setup.effective_radius,
            q0: setup.q0,
        })
    }

    /// Orders available (1..=n_orders).
    pub fn n_orders(&self) -> usize {
        self.orders.len() - 1
    }

    /// `self + a * other` for every number of the model (spin, R_e, the static state,
    /// every order's terms), the tire and belt kept: a first-order expansion's step.
    fn add_scaled(&mut self, a: f64, other: &LateralLinearModel) {
        let ac = C64::new(a, 0.0);
        self.omega += a * other.omega;
        self.effective_radius += a * other.effective_radius;
        self.q0 += other.q0 * a;
        for (x, y) in self.orders.iter_mut().zip(&other.orders) {
            x.l_k += y.l_k * ac;
            x.l_n += y.l_n * ac;
            x.ply += y.ply * ac;
            x.ply_n += y.ply_n * ac;
            x.con += y.con * ac;
            x.con_n += y.con_n * ac;
            for i in 0..3 {
                x.mod_k[i] += y.mod_k[i] * ac;
                x.mod_n[i] += y.mod_n[i] * ac;
            }
        }
    }

    /// The in-plane and out-of-plane answers of one assembly from one in-plane belt
    /// response.
    pub fn responses(
        &self,
        inplane: &LinearModel,
        nu: &NonUniformity,
    ) -> Result<(LinearResponse, LateralResponse)> {
        let belt = inplane.belt_response(nu)?;
        Ok((
            inplane.response_of(&belt, nu)?,
            self.response_to(&belt, nu, false)?,
        ))
    }

    /// The out-of-plane spindle answer for one assembly: the in-plane model `inplane`
    /// (built on the same setup) gives the in-plane belt motion that modulates the
    /// patch; `held`: the belt held stiff out of plane (p = 0; the answer is then the
    /// contact's resultants on the belt).
    pub fn response(
        &self,
        inplane: &LinearModel,
        nu: &NonUniformity,
        held: bool,
    ) -> Result<LateralResponse> {
        let ib = inplane.belt_response(nu)?;
        self.response_to(&ib, nu, held)
    }

    /// [`LateralLinearModel::response`] for a given in-plane belt response (of
    /// [`LinearModel::belt_response`] for the same `nu`).
    pub fn response_to(
        &self,
        ib: &BeltResponse,
        nu: &NonUniformity,
        held: bool,
    ) -> Result<LateralResponse> {
        nu.lateral.validate()?;
        let machine = Machine {
            steer: self.alignment.0,
            camber: self.alignment.1,
            ..Machine::FLAT
        };
        if !crate::lateral::has_sources(nu, &machine) {
            // nothing out of plane: no lateral work
            let zero = |k: usize| harmonic(k, C64::new(0.0, 0.0));
            let none = || (0.0, (1..=self.n_orders()).map(zero).collect::<Vec<_>>());
            return Ok(LateralResponse {
                fy: none(),
                mx: none(),
                mz: none(),
                peak_to_peak: [0.0; 3],
                belt_mean: Vector3::zeros(),
                belt_phasors: vec![Vector3::zeros(); self.n_orders()],
            });
        }
        let sigma = self.omega.signum();
        let w = self.omega.abs();
        let (m_a, theta_a, r_ua) = nu.unbalance_terms(self.effective_radius);
        let ring = RigidRing::new(&self.tire, m_a, r_ua);
        let runout = nu.assembly_runout();
        let cs = |f: &Fourier, k: usize| -> C64 {
            let a = f.cos.get(k).copied().unwrap_or(0.0);
            let b = if k == 0 {
                0.0
            } else {
                f.sin.get(k).copied().unwrap_or(0.0)
            };
            C64::new(a, sigma * b)
        };
        let lat = &nu.lateral;
        let conicity = lat.effective_conicity();
        let belt = LateralBelt::new(&self.tire, self.omega);
        let scale = 1.0 + cs(&lat.stiffness, 0).re;
        let a0 = cs(&lat.ply_steer, 0).re + self.alignment.0;
        let g0 = cs(&conicity, 0).re + self.alignment.1;
        let kmat = Matrix3::from_diagonal(&belt.stiffness);
        // --- mean ---
        let t0 = &self.orders[0];
        let l0 = t0.contact_matrix(scale).map(|z| z.re);
        let mut s0 =
            (t0.ply * C64::new(scale * a0, 0.0) + t0.con * C64::new(scale * g0, 0.0)).map(|z| z.re);
        s0[1] += (t0.ply_n * a0 + t0.con_n * g0).re;
        let p_static = if held {
            Vector3::zeros()
        } else {
            (kmat - l0).lu().solve(&s0).ok_or_else(|| {
                Error::invalid("k_by", self.tire.k_by, "a regular lateral belt stiffness")
            })?
        };
        let u = [p_static[2] + a0, p_static[1] + g0, p_static[1]];
        let modulate = |t: &OrderTerms, inputs: &SMatrix<C64, N_MOD, 1>| -> Vector3<C64> {
            let mut f = Vector3::zeros();
            for (i, &ui) in u.iter().enumerate() {
                if ui != 0.0 {
                    f += (t.mod_k[i] * inputs) * C64::new(scale * ui, 0.0);
                    f[1] += (t.mod_n[i] * inputs)[0] * ui;
                }
            }
            f
        };
        let dq_mean = ib.mean - self.q0;
        // the in-plane means move the static patch (order 0)
        let mean_inputs = SMatrix::<C64, N_MOD, 1>::from_column_slice(&[
            C64::new(dq_mean[0], 0.0),
            C64::new(dq_mean[1], 0.0),
            C64::new(dq_mean[2], 0.0),
            cs(&runout, 0),
            cs(&nu.stiffness, 0),
        ]);
        let f_mean = s0 + modulate(t0, &mean_inputs).map(|z| z.re);
        let p_mean = if held {
            Vector3::zeros()
        } else {
            (kmat - l0).lu().solve(&f_mean).ok_or_else(|| {
                Error::invalid("k_by", self.tire.k_by, "a regular lateral belt stiffness")
            })?
        };
        let contact_mean = f_mean + l0 * p_mean;
        // --- harmonics ---
        let unb = unbalance_phasor(m_a, r_ua, self.omega, theta_a);
        let d = nu.unbalance.map_or(0.0, |u| u.lateral_offset);
        // the couple (d F_Z, -d F_X) of the phasor's real and imaginary parts
        let (cx_re, cz_re) = unbalance_couple(d, &unb.map(|z| z.re));
        let (cx_im, cz_im) = unbalance_couple(d, &unb.map(|z| z.im));
        let couple = Vector3::new(
            C64::new(0.0, 0.0),
            C64::new(cx_re, cx_im),
            C64::new(cz_re, cz_im),
        );
        let mut phasors = Vec::with_capacity(self.n_orders());
        let mut contact = Vec::with_capacity(self.n_orders());
        for k in 1..=self.n_orders() {
            let t = &self.orders[k];
            let x = ib.phasors[k - 1];
            let inputs = SMatrix::<C64, N_MOD, 1>::from_column_slice(&[
                x[0],
                x[1],
                x[2],
                cs(&runout, k),
                cs(&nu.stiffness, k),
            ]);
            let (ca, cg, ce) = (
                cs(&lat.ply_steer, k),
                cs(&conicity, k),
                cs(&lat.stiffness, k),
            );
            let sc = C64::new(scale, 0.0);
            let mut f = (t.ply * sc) * ca
                + (t.con * sc) * cg
                + (t.ply * C64::new(u[0], 0.0) + t.con * C64::new(u[1], 0.0)) * ce
                + modulate(t, &inputs);
            f[1] += t.ply_n * ca + t.con_n * cg;
            let l = t.contact_matrix(scale);
            let p = if held {
                Vector3::zeros()
            } else {
                let nu_k = k as f64 * w;
                let mut rhs = f;
                if k == 1 {
                    rhs += couple;
                }
                (dynamic_matrix(&belt, nu_k) - l)
                    .lu()
                    .solve(&rhs)
                    .ok_or_else(|| {
                        Error::invalid("speed", w, "away from an undamped belt resonance")
                    })?
            };
            f += l * p;
            phasors.push(p);
            contact.push(f);
        }
        // --- spindle ---
        let (kb, cb) = (belt.stiffness, belt.damping);
        let fs_mean = ring.stiffness.component_mul(&ib.mean);
        let (fy0, mx0, mz0) = if held {
            (contact_mean[0], contact_mean[1], contact_mean[2])
        } else {
            let fy = kb[0] * p_mean[0];
            (
                fy,
                kb[1] * p_mean[1] + p_mean[0] * fs_mean[1] - ib.mean[1] * fy,
                kb[2] * p_mean[2] - ib.mean[0] * fy + p_mean[0] * fs_mean[0],
            )
        };
        let mut hy = Vec::with_capacity(self.n_orders());
        let mut hx = Vec::with_capacity(self.n_orders());
        let mut hz = Vec::with_capacity(self.n_orders());
        for k in 1..=self.n_orders() {
            let nu_k = k as f64 * w;
            let (fy, mx, mz) = if held {
                let f = contact[k - 1];
                (f[0], f[1], f[2])
            } else {
                let p = phasors[k - 1];
                let x = ib.phasors[k - 1];
                let mut fs = Vector3::from_fn(|r, _| {
                    x[r] * C64::new(ring.stiffness[r], nu_k * ring.damping[r])
                });
                if k == 1 && m_a > 0.0 && nu.counterbalance.is_on() {
                    fs -= unb;
                }
                let spring = |i: usize| p[i] * C64::new(kb[i], nu_k * cb[i]);
                let fy = spring(0);
                let mut mx = spring(1) + p[0] * fs_mean[1] + fs[1] * p_mean[0]
                    - x[1] * fy0
                    - fy * ib.mean[1];
                let mut mz = spring(2) - x[0] * fy0 - fy * ib.mean[0]
                    + p[0] * fs_mean[0]
                    + fs[0] * p_mean[0];
                if k == 1 && nu.counterbalance == Counterbalance::TwoPlane {
                    mx -= couple[1];
                    mz -= couple[2];
                }
                (fy, mx, mz)
            };
            hy.push(harmonic(k, fy));
            hx.push(harmonic(k, mx));
            hz.push(harmonic(k, mz));
        }
        let peak_to_peak = peak_to_peak_of([&hy, &hx, &hz]);
        Ok(LateralResponse {
            peak_to_peak,
            fy: (fy0, hy),
            mx: (mx0, hx),
            mz: (mz0, hz),
            belt_mean: p_mean,
            belt_phasors: phasors,
        })
    }
}

/// Overall peak-to-peak of three harmonic sums over one revolution on the in-plane
/// solver's [`super::PEAK_TO_PEAK_POINTS`] points, from one table of `cos`, `sin` at
/// those points (the orders' angles are multiples of the step): 4 flops per point,
/// order and signal.
fn peak_to_peak_of(signals: [&[Harmonic]; 3]) -> [f64; 3] {
    const N: usize = super::PEAK_TO_PEAK_POINTS;
    static TABLE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        (0..N)
            .map(|m| {
                let (s, c) = (2.0 * PI * m as f64 / N as f64).sin_cos();
                (c, s)
            })
            .collect()
    });
    // A cos(k chi - p) = (A cos p) cos k chi + (A sin p) sin k chi
    let terms: Vec<[(f64, f64); 3]> = (0..signals[0].len())
        .map(|i| {
            signals.map(|h| {
                let (s, c) = h[i].phase.sin_cos();
                (h[i].amplitude * c, h[i].amplitude * s)
            })
        })
        .collect();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for n in 0..N {
        let mut v = [0.0; 3];
        for (i, t) in terms.iter().enumerate() {
            let (c, s) = table[(n * signals[0][i].order) % N];
            for (vs, &(a, b)) in v.iter_mut().zip(t) {
                *vs += a * c + b * s;
            }
        }
        for s in 0..3 {
            lo[s] = lo[s].min(v[s]);
            hi[s] = hi[s].max(v[s]);
        }
    }
    [0, 1, 2].map(|s| hi[s] - lo[s])
}

/// The §7 harmonic of phasor `z` (`Re[z e^{i k chi}]`).
fn harmonic(k: usize, z: C64) -> Harmonic {
    Harmonic {
        order: k,
        amplitude: z.norm(),
        phase: (-z.arg()).rem_euclid(2.0 * PI),
    }
}

/// The per-order terms (module docs): order k's delay factors over the patch.
#[allow(clippy::too_many_arguments)]
fn order_terms(
    k: usize,
    sigma: f64,
    patch: &Patch,
    changes: &[PatchChange],
    kappa: f64,
    dphi: f64,
    h_c: f64,
    r0: f64,
    laid: bool,
) -> OrderTerms {
    let kf = k as f64;
    let x_e = patch.x_e;
    let b = |x: f64| Vector3::new(1.0, h_c - x * x / (2.0 * r0), x);
    let be = b(x_e);
    let mut l_k = Matrix3::<C64>::zeros();
    let mut l_n = RowVector3::<C64>::zeros();
    let mut ply = Vector3::<C64>::zeros();
    let mut con = Vector3::<C64>::zeros();
    let (mut ply_n, mut con_n) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
    let delays: Vec<C64> = patch
        .nodes
        .iter()
        .map(|&(_, phi, ..)| C64::from_polar(1.0, -kf * (phi - patch.phi_e).abs()))
        .collect();
    for (&(_, phi, x, z, n), &dj) in patch.nodes.iter().zip(&delays) {
        let w = Vector3::new(1.0, -z, x);
        let bj = b(x);
        // the normal force acts at the laid tip, or at the base without a tread
        let (dn_j, bn, xn) = if laid {
            (dj, be, x_e)
        } else {
            (C64::new(1.0, 0.0), bj, x)
        };
        for c in 0..3 {
            let dd = dj * be[c] - bj[c];
            for r in 0..3 {
                l_k[(r, c)] += dd * (kappa * w[r]);
            }
            let dn = dn_j * bn[c] - if c == 0 { 1.0 } else { 0.0 };
            l_n[c] += dn * n;
        }
        let m = C64::from_polar(1.0, -sigma * kf * phi);
        let (aj, bj2) = (x_e - x, (x_e * x_e - x * x) / (2.0 * r0));
        for r in 0..3 {
            ply[r] += m * (kappa * w[r] * aj);
            con[r] -= m * (kappa * w[r] * bj2);
        }
        ply_n += m * (n * xn);
        con_n -= m * (n * xn * xn / (2.0 * r0));
    }
    // modulation: the belt columns 0..3 at every order, the pattern columns of order k
    let mut mod_k = [SMatrix::<C64, 3, N_MOD>::zeros(); 3];
    let mut mod_n = [SMatrix::<C64, 1, N_MOD>::zeros(); 3];
    let mut column = |input: usize, ch: &PatchChange, weight: C64| {
        // [u][k/N] 3-vectors of this real column
        let mut out = [[Vector3::<C64>::zeros(); 2]; 3];
        for (i, (&(_, _phi, x, z, n), &dj)) in patch.nodes.iter().zip(&delays).enumerate() {
            let w = Vector3::new(1.0, -z, x);
            let (dx, dz, dn) = (ch.x[i], ch.z[i], ch.n[i]);
            // tread deflection change per u1, u2, u3
            let dd = [
                dj * ch.x_e - dx,
                -(dj * (x_e * ch.x_e) - x * dx) / r0,
                (dj - 1.0) * ch.h_c,
            ];
            for (u, d) in dd.iter().enumerate() {
                out[u][0] += w.map(|v| C64::new(v * kappa, 0.0)) * *d;
            }
            // the static force at moved tips: M_x -dZ f0, M_z dX f0
            let (aj, bj2) = (x_e - x, (x_e * x_e - x * x) / (2.0 * r0));
            let lever = Vector3::new(0.0, -dz, dx) * kappa;
            out[0][0] += lever.map(|v| C64::new(v * aj, 0.0));
            out[1][0] -= lever.map(|v| C64::new(v * bj2, 0.0));
            // normal-load part: the laid tip's (or the base's) offset changes, and
            // N_j changes
            let (dn_j, xn, dxn) = if laid {
                (dj, x_e, ch.x_e)
            } else {
                (C64::new(1.0, 0.0), x, dx)
            };
            out[0][1][1] += dn_j * (dxn * n) + xn * dn;
            out[1][1][1] += -(dn_j * (xn * dxn * n)) / r0 - xn * xn / (2.0 * r0) * dn;
            out[2][1][1] += dn_j * (ch.h_c * n) + h_c * dn;
        }
        // the trailing edge
        let edge = sigma * kappa / dphi * ch.phi_x;
        let we = Vector3::new(1.0, -patch.z_x, patch.x_x);
        let (ax, bx) = (
            x_e - patch.x_x,
            (x_e * x_e - patch.x_x * patch.x_x) / (2.0 * r0),
        );
        out[0][0] += we.map(|v| C64::new(v * edge * ax, 0.0));
        out[1][0] -= we.map(|v| C64::new(v * edge * bx, 0.0));
        for (u, per) in out.iter().enumerate() {
            for r in 0..3 {
                mod_k[u][(r, input)] += per[0][r] * weight;
            }
            mod_n[u][input] += per[1][1] * weight;
        }
    };
    for c in 0..3 {
        // belt columns: z_b, x_b, theta_b -> inputs [x_b, z_b, theta_b]
        let input = [1, 0, 2][c];
        column(input, &changes[c], C64::new(1.0, 0.0));
    }
    let base = 3 + 4 * k;
    // a pattern a cos + b sin enters as c_sigma (cos column - i sigma sin column)
    let along = C64::new(0.0, -sigma);
    column(3, &changes[base], C64::new(1.0, 0.0));
    column(3, &changes[base + 1], along);
    column(4, &changes[base + 2], C64::new(1.0, 0.0));
    column(4, &changes[base + 3], along);
    OrderTerms {
        l_k,
        l_n,
        ply,
        ply_n,
        con,
        con_n,
        mod_k,
        mod_n,
    }
}

/// The in-plane [`Expansion`] with the lateral model expanded beside it, from the same
/// setups: `(LinearModel, LateralLinearModel)` for relative changes of some tire fields.
#[derive(Debug, Clone)]
pub struct LateralExpansion {
    /// The in-plane expansion.
    pub inplane: Expansion,
    base: LateralLinearModel,
    derivatives: Vec<LateralLinearModel>,
}

impl LateralExpansion {
    /// Expand about `tire` at `load` (N), travel speed `speed` (m/s), in `fields`.
    pub fn new(
        tire: &Tire,
        load: f64,
        speed: f64,
        n_orders: usize,
        fields: &[String],
        opts: &crate::contact::ContactOptions,
    ) -> Result<LateralExpansion> {
        let (base, derivatives) = expand(
            tire,
            fields,
            |t| {
                let setup = expansion_setup(tire, t, load, speed, opts)?;
                Ok((
                    LinearModel::new(&setup, n_orders)?,
                    LateralLinearModel::new(&setup, n_orders)?,
                ))
            },
            |m: &mut (LinearModel, LateralLinearModel),
             a,
             o: &(LinearModel, LateralLinearModel)| {
                m.0.add_scaled(a, &o.0);
                m.1.add_scaled(a, &o.1);
            },
        )?;
        let (lat_derivatives, in_derivatives) =
            derivatives.into_iter().map(|(a, b)| (b, a)).unzip();
        Ok(LateralExpansion {
            inplane: Expansion {
                base: base.0,
                fields: fields.to_vec(),
                derivatives: in_derivatives,
            },
            base: base.1,
            derivatives: lat_derivatives,
        })
    }

    /// The expanded models for relative changes `f` (one per field) of the tire.
    pub fn model(&self, f: &[f64]) -> Result<(LinearModel, LateralLinearModel)> {
        let inplane = self.inplane.model(f)?;
        let mut lateral = self.base.clone();
        for (d, &fi) in self.derivatives.iter().zip(f) {
            lateral.add_scaled(fi, d);
        }
        lateral.tire = inplane.tire;
        Ok((inplane, lateral))
    }
}
