//! The tread law (SPEC §4): a massless tread spring per node whose tip sticks to the
//! road; its kinematics, forces, Jacobian and resultant on the ring.

use nalgebra::{Matrix3, SMatrix, Vector3};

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
    /// Softening of the normal law, sigma = `tread_softening` / h0 (1/m; 0: linear).
    pub softening: f64,
}

impl Tread {
    /// Largest change of the ring state one Newton step of the contact solvers may
    /// make (m): a quarter of the softening length 1/sigma = h0 / s for a softening law, whose
    /// linearisation far from the solution overshoots (a concave law's tangent has a
    /// positive intercept); unlimited (infinite) for the linear law.
    pub fn step_limit(&self) -> f64 {
        if self.softening == 0.0 {
            f64::INFINITY
        } else {
            0.25 / self.softening
        }
    }

    /// A uniform tread (thickness h0, stiffness k'_E, k'_G) on `grid`.
    pub fn uniform(tire: &Tire, grid: &Grid, moment: bool) -> Tread {
        let ds = tire.r * grid.dphi;
        Tread {
            h_local: vec![tire.h0; grid.len],
            k_n: vec![tire.k_tread_n * ds; grid.len],
            k_t: vec![tire.k_tread_t * ds; grid.len],
            moment,
            softening: tire.tread_softening / tire.h0,
        }
    }
}

/// Shift of the stuck tips relative to the road at rest under the ring centre: the
/// belt slip of the coupled model (SPEC §5, §10).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TipShift {
    /// Translation of the road (drum centre) along x relative to the ring centre (m).
    pub x: f64,
    /// Shift of the stuck tips along the road surface (m).
    pub arc: f64,
}

impl TipShift {
    /// No shift: the standalone ring.
    pub const ZERO: TipShift = TipShift { x: 0.0, arc: 0.0 };

    /// Seen from the belt in state `q = [x_b, z_b, theta_b]`: the road translated by
    /// `-x_b`, the tips' arc by `-R theta_b`. On the flat road only the sum
    /// `-x_b - R theta_b` matters; on a drum the two differ.
    pub fn of_belt(q: &Vector3<f64>, radius: f64) -> TipShift {
        TipShift {
            x: -q[0],
            arc: -radius * q[2],
        }
    }
}

/// Position of the road (flat, or the drum's surface) relative to the ring centre, and
/// where the tread tips stuck to it sit (SPEC §4, §10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Distance from the ring centre down to the road along the line of centres (m):
    /// R_l for the standalone ring, R_l + z_b below the belt centre.
    pub distance: f64,
    /// Effective rolling radius R_e: the tip stuck at node phi has travelled the arc
    /// R_e phi (+ `shift.arc`) along the road from the contact centre.
    pub effective_radius: f64,
    /// Shift of the stuck tips (the belt slip).
    pub shift: TipShift,
    /// Drum radius R_d (m); `None` is the flat road.
    pub drum_radius: Option<f64>,
}

impl Road {
    /// The road (or drum) `distance` below the ring centre, rolling radius R_e, no shift.
    pub fn new(distance: f64, effective_radius: f64, drum_radius: Option<f64>) -> Road {
        Road {
            distance,
            effective_radius,
            shift: TipShift::ZERO,
            drum_radius,
        }
    }

    /// The road seen from the belt centre in state `q = [x_b, z_b, theta_b]` with the
    /// spindle (rim centre) at `loaded_radius` above the road (SPEC §5, §10).
    pub fn at_belt(
        loaded_radius: f64,
        effective_radius: f64,
        q: &Vector3<f64>,
        radius: f64,
        drum_radius: Option<f64>,
    ) -> Road {
        Road {
            distance: loaded_radius + q[1],
            effective_radius,
            shift: TipShift::of_belt(q, radius),
            drum_radius,
        }
    }

    /// `d(X, D)/ds` at node `phi`: how the stuck tip moves as the arc `s` grows —
    /// `(1, 0)` on the flat road, `(cos(s/R_d), sin(s/R_d))` on a drum. R_e and the arc
    /// shift act through `s`; the translation `shift.x` moves X alone, the distance D alone.
    #[inline]
    pub fn tip_slope(&self, phi: f64) -> (f64, f64) {
        match self.drum_radius {
            None => (1.0, 0.0),
            Some(rd) => {
                let s = self.effective_radius * phi + self.shift.arc;
                let (sa, ca) = (s / rd).sin_cos();
                (ca, sa)
            }
        }
    }

    /// Where the tip stuck at node `phi` sits: `(X, D)`, X along model x and D the depth
    /// below the ring centre (z = -D), with the arc `s = R_e phi + shift.arc`.
    /// Flat road: `X = R_e phi + (shift.x + shift.arc)`, `D = distance`. Drum (centre at `(shift.x,
    /// -(distance + R_d))`): `X = R_d sin(s/R_d) + shift.x`,
    /// `D = distance + 2 R_d sin^2(s/(2 R_d))` — `R_d (1 - cos)` without its
    /// cancellation, so that R_d -> inf recovers the flat road to rounding.
    #[inline]
    pub fn tip(&self, phi: f64) -> (f64, f64) {
        match self.drum_radius {
            None => (
                self.effective_radius * phi + (self.shift.x + self.shift.arc),
                self.distance,
            ),
            Some(rd) => {
                let s = self.effective_radius * phi + self.shift.arc;
                let h = (0.5 * s / rd).sin();
                (
                    rd * (s / rd).sin() + self.shift.x,
                    self.distance + 2.0 * rd * h * h,
                )
            }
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

/// Tread height and shear of a tip stuck at `(x_tip, -depth)` (ring-centred model
/// axes; from [`Road::tip`]).
#[inline]
pub fn tread_kinematics(
    phi: f64,
    x_tip: f64,
    depth: f64,
    radius: f64,
    u: &Vector3<f64>,
) -> (f64, f64) {
    let k = kinematics_full(phi, x_tip, depth, radius, u);
    (k.0, k.1)
}

/// `(u_s, v_s, (sin eta, cos eta), (sin beta, cos beta))`.
#[inline]
#[allow(clippy::type_complexity)]
fn kinematics_full(
    phi: f64,
    x_tip: f64,
    depth: f64,
    radius: f64,
    u: &Vector3<f64>,
) -> (f64, f64, (f64, f64), (f64, f64)) {
    kinematics_at(phi.sin_cos(), x_tip, depth, radius, u)
}

/// [`kinematics_full`] with `(sin phi, cos phi)` of the node given: eta = phi + beta
/// by angle addition, so that only the small rotation beta needs its sine and cosine.
#[inline]
#[allow(clippy::type_complexity)]
fn kinematics_at(
    (sp, cp): (f64, f64),
    x_tip: f64,
    depth: f64,
    radius: f64,
    u: &Vector3<f64>,
) -> (f64, f64, (f64, f64), (f64, f64)) {
    let (ub, vb, beta) = (u[0], u[1], u[2]);
    let (sb, cb) = small_sin_cos(beta);
    let (se, ce) = (sp * cb + cp * sb, cp * cb - sp * sb);
    let us = depth * ce + x_tip * se - (radius + ub) * cb - vb * sb;
    let vs = -depth * se + x_tip * ce + (radius + ub) * sb - vb * cb;
    (us, vs, (se, ce), (sb, cb))
}

/// `(sin x, cos x)`: for |x| <= 1/16 (a cross-section rotation is ~1e-3) by their
/// Taylor series to x^9 and x^10, whose remainders are below 1e-17 of the values
/// there (within half a unit in the last place), else by `sin_cos`.
#[inline]
pub fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > 0.0625 {
        return x.sin_cos();
    }
    let x2 = x * x;
    let s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
    let c = 1.0
        - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
    (s, c)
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
    /// Softening of the normal law sigma (1/m; 0: linear), see [`normal_law`].
    pub softening: f64,
}

/// The normal tread law of one node: `(F_n, dF_n/du_s)` for the gap `g = u_s - h_local`
/// (< 0 in compression, c = -g). Linear, `F_n = k_n g`, when `softening` sigma is 0
/// (SPEC §4); otherwise softening with compression (docs/model.md, "Tread softening"):
/// `F_n = k_n g / (1 + sigma c)`, `dF_n/du_s = k_n / (1 + sigma c)^2` — the initial
/// stiffness k_n, tending to the line load `k_n / sigma` at large compression; for
/// `g > 0` (a node held in the set while clear of the road) linear, C1 at g = 0.
#[inline]
pub fn normal_law(k_n: f64, gap: f64, softening: f64) -> (f64, f64) {
    if softening == 0.0 || gap >= 0.0 {
        return (k_n * gap, k_n);
    }
    let d = 1.0 - softening * gap;
    (k_n * gap / d, k_n / (d * d))
}

/// Forces of an active node and their Jacobian (SPEC §4).
#[inline]
pub fn node_forces(
    phi: f64,
    x_tip: f64,
    depth: f64,
    radius: f64,
    u: &Vector3<f64>,
    spring: &TreadSpring,
) -> NodeForces {
    node_forces_at(phi.sin_cos(), x_tip, depth, radius, u, spring, true)
}

/// The tread law at one node: spring forces `F_n` of [`normal_law`] (`k_n (u_s - h_local)`
/// for the linear law),
/// `F_t = k_t v_s`, on the ring `F_u = F_n cos beta - F_t sin beta`,
/// `F_v = F_n sin beta + F_t cos beta` and the tread moment `M = u_s F_t - v_s F_n`.
#[derive(Debug, Clone, Copy)]
struct Law {
    us: f64,
    vs: f64,
    f_n: f64,
    /// dF_n/du_s ([`normal_law`]; k_n for the linear law).
    k_n: f64,
    f_t: f64,
    k_t: f64,
    /// (sin beta, cos beta) of the cross-section rotation.
    sin_cos_beta: (f64, f64),
    moment: bool,
}

/// A derivative of the law's forces on the ring: `(dF_u, dF_v, dF_t, dM)`.
type LawDerivative = (f64, f64, f64, f64);

impl Law {
    fn new(us: f64, vs: f64, spring: &TreadSpring, sin_cos_beta: (f64, f64)) -> Law {
        let (f_n, k_n) = normal_law(spring.k_n, us - spring.h_local, spring.softening);
        Law {
            us,
            vs,
            f_n,
            k_n,
            f_t: spring.k_t * vs,
            k_t: spring.k_t,
            sin_cos_beta,
            moment: spring.moment,
        }
    }

    /// `(F_u, F_v, M)`.
    fn forces(&self) -> (f64, f64, f64) {
        let (sb, cb) = self.sin_cos_beta;
        let f_u = self.f_n * cb - self.f_t * sb;
        let f_v = self.f_n * sb + self.f_t * cb;
        let m = if self.moment {
            self.us * self.f_t - self.vs * self.f_n
        } else {
            0.0
        };
        (f_u, f_v, m)
    }

    /// The derivative of `(F_u, F_v, F_t, M)` along an input that moves u_s by `dus`,
    /// v_s by `dvs` and F_n by `dfn`; `rotation` when the input is the cross-section
    /// rotation beta, which also turns the spring forces on the ring.
    #[inline]
    fn derivative(&self, dus: f64, dvs: f64, dfn: f64, rotation: bool) -> LawDerivative {
        let (sb, cb) = self.sin_cos_beta;
        let (f_n, f_t) = (self.f_n, self.f_t);
        let dft = self.k_t * dvs;
        let mut dfu = dfn * cb - dft * sb;
        let mut dfv = dfn * sb + dft * cb;
        if rotation {
            dfu += -f_n * sb - f_t * cb;
            dfv += f_n * cb - f_t * sb;
        }
        let dm = if self.moment {
            dus * f_t + self.us * dft - dvs * f_n - self.vs * dfn
        } else {
            0.0
        };
        (dfu, dfv, dft, dm)
    }
}

/// `d(u_s)/d(u, v, beta)` and `d(v_s)/d(u, v, beta)`: `du_s/dbeta = v_s`,
/// `dv_s/dbeta = -u_s`.
#[inline]
fn ring_slopes((sb, cb): (f64, f64), us: f64, vs: f64) -> ([f64; 3], [f64; 3]) {
    ([-cb, -sb, vs], [sb, -cb, -us])
}

/// [`node_forces`] with `(sin phi, cos phi)` of the node given (precomputed per node:
/// the grid is fixed); without `jacobian` the returned `jac` is zero (not computed:
/// the time loop needs it only when it refreshes its chord matrix).
#[inline]
pub fn node_forces_at(
    sin_cos_phi: (f64, f64),
    x_tip: f64,
    depth: f64,
    radius: f64,
    u: &Vector3<f64>,
    spring: &TreadSpring,
    jacobian: bool,
) -> NodeForces {
    let (us, vs, sin_cos_eta, sin_cos_beta) = kinematics_at(sin_cos_phi, x_tip, depth, radius, u);
    let law = Law::new(us, vs, spring, sin_cos_beta);
    let (f_u, f_v, m) = law.forces();
    let (dus, dvs) = ring_slopes(sin_cos_beta, us, vs);
    let mut jac = Matrix3::zeros();
    for c in (0..3).filter(|_| jacobian) {
        let (dfu, dfv, _, dm) = law.derivative(dus[c], dvs[c], law.k_n * dus[c], c == 2);
        jac[(0, c)] = dfu / radius;
        jac[(1, c)] = dfv / radius;
        jac[(2, c)] = dm / (radius * radius);
    }
    NodeForces {
        u_s: us,
        v_s: vs,
        f_n: law.f_n,
        f_t: law.f_t,
        q: Vector3::new(f_u / radius, f_v / radius, m / (radius * radius)),
        jac,
        sin_cos_eta,
    }
}

/// Local inputs of a node: `[u_b, v_b, beta, d, x_tip, h_local, e]` (`d` the depth of
/// the stuck tip below the ring centre, `e` the relative change of the node's normal
/// tread stiffness).
pub const N_INPUTS: usize = 7;
/// Index of the depth `d` among the [`N_INPUTS`].
pub const IN_D: usize = 3;
/// Index of the tip position `x_tip`.
pub const IN_X: usize = 4;
/// Index of the local tread thickness `h_local`.
pub const IN_H: usize = 5;
/// Index of the relative normal tread stiffness `e`.
pub const IN_E: usize = 6;

/// One node's forces and their derivatives with respect to its local inputs.
#[derive(Debug, Clone, Copy)]
pub struct NodeLinearisation {
    /// Forces (the same as [`node_forces`]).
    pub forces: NodeForces,
    /// Force of the node on the ring, model axes `[F_x, F_z, M_y]` (as
    /// [`node_resultant_at`]).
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

/// Forces of a node and their analytic derivatives with respect to its
/// [`N_INPUTS`] local inputs (the tread law of [`node_forces`], differentiated).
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
    let sin_cos_beta = u[2].sin_cos();
    let law = Law::new(f.u_s, f.v_s, spring, sin_cos_beta);
    let (us, vs, f_n, f_t) = (f.u_s, f.v_s, f.f_n, f.f_t);
    let k_n = law.k_n;
    let (ring_us, ring_vs) = ring_slopes(sin_cos_beta, us, vs);
    let dus = [ring_us[0], ring_us[1], ring_us[2], ce, se, 0.0, 0.0];
    let dvs = [ring_vs[0], ring_vs[1], ring_vs[2], -se, ce, 0.0, 0.0];
    let (fx, fz) = tread_force(f_n, f_t, f.sin_cos_eta);
    let (px, pz) = belt_point(sin_cos_phi, radius, u);
    let (sp, cp) = sin_cos_phi;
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
        let rot = c == 2;
        let (dfu, dfv, dft, dm) = law.derivative(dus[c], dvs[c], dfn, rot);
        let mut dfx = dfn * se + dft * ce;
        let mut dfz = -dfn * ce + dft * se;
        if rot {
            dfx += f_n * ce - f_t * se;
            dfz += f_n * se + f_t * ce;
        }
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
        resultant: about_centre((px, pz), fx, fz, f.q[2], radius),
        d_q,
        d_resultant: d_res,
        d_gap,
        d_vs: dvs,
    }
}

/// The tread force `(F_x, F_z)` in model axes of the spring forces `F_n`, `F_t` along
/// the belt normal and tangent at eta: `F_x = F_n sin eta + F_t cos eta`,
/// `F_z = -F_n cos eta + F_t sin eta`.
#[inline]
fn tread_force(f_n: f64, f_t: f64, (se, ce): (f64, f64)) -> (f64, f64) {
    (f_n * se + f_t * ce, -f_n * ce + f_t * se)
}

/// The belt point `(p_x, p_z)` of the node at phi relative to the ring centre.
#[inline]
fn belt_point((sp, cp): (f64, f64), radius: f64, u: &Vector3<f64>) -> (f64, f64) {
    (
        (radius + u[0]) * sp + u[1] * cp,
        -(radius + u[0]) * cp + u[1] * sp,
    )
}

/// `[F_x, F_z, M_y]` of the force `(F_x, F_z)` at the belt point `(p_x, p_z)` with
/// the tread moment's generalised force `q_beta = M / R^2`: `tau = p_x F_z - p_z F_x + M`.
#[inline]
fn about_centre((px, pz): (f64, f64), fx: f64, fz: f64, q_beta: f64, radius: f64) -> Vector3<f64> {
    Vector3::new(fx, fz, px * fz - pz * fx + q_beta * radius * radius)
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
    let (fx, fz) = tread_force(f.f_n, f.f_t, f.sin_cos_eta);
    about_centre(belt_point(sin_cos_phi, radius, u), fx, fz, f.q[2], radius)
}

/// [`node_resultant_at`] of a node's generalised force `q = [F_u/R, F_v/R, M/R^2]`
/// (the unknowns of the band solver): the force on the ring resolved at phi,
/// `F_x = R (q_u sin phi + q_v cos phi)`, `F_z = R (q_v sin phi - q_u cos phi)`.
#[inline]
pub fn generalised_resultant(
    sin_cos_phi: (f64, f64),
    radius: f64,
    u: &Vector3<f64>,
    q: &Vector3<f64>,
) -> Vector3<f64> {
    let (sp, cp) = sin_cos_phi;
    let fx = radius * (q[0] * sp + q[1] * cp);
    let fz = radius * (q[1] * sp - q[0] * cp);
    about_centre(belt_point(sin_cos_phi, radius, u), fx, fz, q[2], radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drum(rd: Option<f64>, shift: TipShift) -> Road {
        Road {
            distance: 0.315,
            effective_radius: 0.326,
            shift,
            drum_radius: rd,
        }
    }

    #[test]
    fn drum_tip_lies_on_the_drum_circle_at_the_arc_travelled() {
        let shift = TipShift {
            x: 3e-4,
            arc: -2e-4,
        };
        let road = drum(Some(0.4267), shift);
        for k in -40..=40 {
            let phi = 0.01 * k as f64;
            let (x, d) = road.tip(phi);
            // drum centre at (shift.x, -(distance + R_d)); the tip at z = -d
            let (cx, cz) = (shift.x, -(road.distance + 0.4267));
            let r = (x - cx).hypot(-d - cz);
            assert!((r - 0.4267).abs() < 1e-15, "radius {r}");
            // the angle from the top of the drum is the arc over the radius
            let angle = (x - cx).atan2(-d - cz);
            let s = road.effective_radius * phi + shift.arc;
            assert!((angle - s / 0.4267).abs() < 1e-14, "angle {angle}");
        }
    }

    /// A compressed node of the softening law: its Jacobian is the central difference
    /// of its forces, its linearisation's d/d(h_local) and d/d(depth) those of its
    /// generalised force, and the law's tangent that of the force.
    #[test]
    fn softening_law_jacobian_is_the_derivative_of_its_forces() {
        for softening in [0.0, 40.0, 400.0] {
            let spring = TreadSpring {
                k_n: 5e4,
                k_t: 6e4,
                h_local: 0.0125,
                moment: true,
                softening,
            };
            let (phi, x_tip, depth, radius) = (0.05, 0.0165, 0.3185, 0.32);
            let u = Vector3::new(-3e-3, 1e-4, 2e-3);
            let f = node_forces(phi, x_tip, depth, radius, &u, &spring);
            assert!(f.u_s < spring.h_local, "compressed");
            let h = 1e-8;
            for c in 0..3 {
                let mut up = u;
                let mut dn = u;
                up[c] += h;
                dn[c] -= h;
                let qp = node_forces(phi, x_tip, depth, radius, &up, &spring).q;
                let qm = node_forces(phi, x_tip, depth, radius, &dn, &spring).q;
                let fd = (qp - qm) / (2.0 * h);
                let scale = f.jac.column(c).amax().max(1e-3);
                for r in 0..3 {
                    assert!(
                        (fd[r] - f.jac[(r, c)]).abs() < 1e-5 * scale,
                        "{softening} {r} {c}"
                    );
                }
            }
            let lin = node_linearisation(phi, phi.sin_cos(), x_tip, depth, radius, &u, &spring);
            let thicker = TreadSpring {
                h_local: spring.h_local + h,
                ..spring
            };
            let thinner = TreadSpring {
                h_local: spring.h_local - h,
                ..spring
            };
            let fd = (node_forces(phi, x_tip, depth, radius, &u, &thicker).q
                - node_forces(phi, x_tip, depth, radius, &u, &thinner).q)
                / (2.0 * h);
            let deeper = (node_forces(phi, x_tip, depth + h, radius, &u, &spring).q
                - node_forces(phi, x_tip, depth - h, radius, &u, &spring).q)
                / (2.0 * h);
            for r in 0..3 {
                let scale = lin.d_q.column(IN_H).amax();
                assert!(
                    (fd[r] - lin.d_q[(r, IN_H)]).abs() < 1e-5 * scale,
                    "h {softening} {r}"
                );
                let scale = lin.d_q.column(IN_D).amax();
                assert!(
                    (deeper[r] - lin.d_q[(r, IN_D)]).abs() < 1e-5 * scale,
                    "d {softening}"
                );
            }
            let g = f.u_s - spring.h_local;
            let (_, k) = normal_law(spring.k_n, g, softening);
            let fd = (normal_law(spring.k_n, g + 1e-9, softening).0
                - normal_law(spring.k_n, g - 1e-9, softening).0)
                / 2e-9;
            assert!((fd - k).abs() < 1e-6 * k);
        }
        // the default law is the linear one, bit for bit
        assert_eq!(normal_law(5e4, -3e-3, 0.0), (5e4 * -3e-3, 5e4));
    }

    #[test]
    fn small_angle_sine_and_cosine_are_those_of_libm() {
        for k in -2000..=2000 {
            let x = 0.0625 * k as f64 / 1000.0;
            let (s, c) = small_sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() <= 2.0 * f64::EPSILON * s0.abs(), "sin {x}");
            assert!((c - c0).abs() <= 2.0 * f64::EPSILON, "cos {x}");
        }
        assert_eq!(small_sin_cos(0.3), 0.3_f64.sin_cos());
    }

    #[test]
    fn huge_drum_is_the_flat_road() {
        let shift = TipShift { x: 1e-4, arc: 2e-4 };
        let flat = drum(None, shift);
        let big = drum(Some(1e9), shift);
        for k in -40..=40 {
            let phi = 0.01 * k as f64;
            let (xf, df) = flat.tip(phi);
            let (xb, db) = big.tip(phi);
            // first order in the curvature: s^2 / (2 R_d) ~ 1e-11 m at the window edge
            assert!((xf - xb).abs() < 1e-15 && (df - db).abs() < 1e-10);
        }
    }

    #[test]
    fn on_the_flat_road_only_the_sum_of_the_shifts_counts() {
        let a = drum(None, TipShift { x: 3e-4, arc: 1e-4 });
        let b = drum(None, TipShift { x: 1e-4, arc: 3e-4 });
        let c = drum(Some(0.4267), TipShift { x: 3e-4, arc: 1e-4 });
        let e = drum(Some(0.4267), TipShift { x: 1e-4, arc: 3e-4 });
        let phi = 0.15;
        assert_eq!(a.tip(phi), b.tip(phi));
        // on a drum translating the drum is not sliding along it
        assert!((c.tip(phi).1 - e.tip(phi).1).abs() > 1e-6);
    }
}
