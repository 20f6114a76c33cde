//! The tread law (SPEC §4): a massless tread spring per node whose tip sticks to the
//! road; its kinematics, forces, Jacobian and resultant on the ring.

use nalgebra::{Matrix3, Vector3};

use crate::flexibility::Grid;
use crate::params::Tire;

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
