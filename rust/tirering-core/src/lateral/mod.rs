//! The out-of-plane model (SPEC §13): lateral force variation, conicity, ply steer
//! and couple unbalance, on top of the in-plane model and coupled one way — the
//! in-plane contact gives the patch at every instant and never sees the lateral model.
//!
//! Rooms:
//! - [`patch`]: the patch the lateral model takes from the in-plane contact (active
//!   nodes, ISO X and Z of their tips, normal forces, the interpolated edges).
//! - [`brush`]: the lateral tread — tips laid at the entry edge and carried with the
//!   road, the base position of each element, node forces and contact resultants.
//! - [`belt`]: the belt out of plane (y_b, gamma_b, psi_b) on the rim springs with
//!   the gyroscopic coupling, and its Newmark stepper.
//!
//! [`LateralModel`] is the time-stepping state of one run; the spindle outputs are
//! reported in ISO 8855 axes about the wheel centre:
//! `Fy = k_by y_b + c_by y_b'`,
//! `Mx = k_bgamma gamma_b + c_bg gamma_b' + y_b F_sz - z_b F_sy`,
//! `Mz = k_bpsi psi_b + c_bp psi_b' + X_b F_sy - y_b F_sx` (X_b = -x_b, the ISO X of
//! the belt centre), plus the couple of two-plane rim masses.

pub mod belt;
pub mod brush;
pub mod patch;

use nalgebra::{Matrix3, Vector3};

use crate::contact::{BandNodes, Road};
use crate::flexibility::Grid;
use crate::machine::Machine;
use crate::nonuniformity::{
    Counterbalance, Fourier, NonUniformity, unbalance_couple, unbalance_force,
};
use crate::rigid_ring::RingState;
use crate::setup::Setup;
use belt::{LateralBelt, LateralNewmark};
use brush::{Tips, base_position, brush_force};
use patch::Patch;

/// True when `nu` on `machine` has an out-of-plane source: conicity, ply steer,
/// lateral stiffness variation, an unbalance off the centre plane, or a misaligned
/// spindle. Without one the lateral model is not run at all.
pub fn has_sources(nu: &NonUniformity, machine: &Machine) -> bool {
    !nu.lateral.is_zero()
        || nu
            .unbalance
            .is_some_and(|u| u.lateral_offset != 0.0 && u.mass != 0.0)
        || !machine.is_aligned()
}

/// The out-of-plane model of one time-stepped run.
#[derive(Debug, Clone)]
pub struct LateralModel {
    nm: LateralNewmark,
    /// Belt state `[y_b, gamma_b, psi_b]` (ISO) with its velocity and acceleration.
    pub state: RingState,
    tips: Tips,
    patch: Patch,
    /// Road run since t = 0 (m).
    travel: f64,
    /// Sign of the spin.
    sigma: f64,
    omega: f64,
    effective_radius: f64,
    dt: f64,
    /// k'_Y ds (N/m), zero without a lateral tread.
    k_node: f64,
    /// Free radius R0 = R + h0 (m).
    r0: f64,
    conicity: Fourier,
    ply_steer: Fourier,
    stiffness: Fourier,
    steer_m: f64,
    camber_m: f64,
    unbalance: (f64, f64, f64),
    offset: f64,
    two_plane: bool,
    /// Per patch node: spring, pseudo-camber, pseudo-steer, tip (scratch).
    k: Vec<f64>,
    camber: Vec<f64>,
    steer: Vec<f64>,
    tip: Vec<f64>,
    span: Vec<f64>,
    /// Patch nodes evaluated so far (the lateral model's work count).
    pub node_evaluations: usize,
    /// Largest sliding indicator max |f_j| / N_j of the last step.
    pub sliding: f64,
}

impl LateralModel {
    /// The lateral model of a run of `nu` on `setup` with step `dt`; `None` when
    /// `nu` has no out-of-plane source on the setup's machine.
    pub fn new(setup: &Setup, nu: &NonUniformity, dt: f64) -> Option<Self> {
        let machine = setup.prepared.machine;
        if !has_sources(nu, &machine) {
            return None;
        }
        let tire = &setup.tire;
        let omega = setup.omega;
        let (m_a, theta_a, r_ua) = nu.unbalance_terms(setup.effective_radius);
        Some(LateralModel {
            nm: LateralNewmark::new(LateralBelt::new(tire, omega), dt),
            state: RingState {
                q: Vector3::zeros(),
                v: Vector3::zeros(),
                a: Vector3::zeros(),
            },
            tips: Tips::new(),
            patch: Patch::default(),
            travel: 0.0,
            sigma: if omega < 0.0 { -1.0 } else { 1.0 },
            omega,
            effective_radius: setup.effective_radius,
            dt,
            k_node: tire.k_tread_y * tire.r * setup.prepared.grid.dphi,
            r0: tire.free_radius(),
            conicity: nu.lateral.effective_conicity(),
            ply_steer: nu.lateral.ply_steer.clone(),
            stiffness: nu.lateral.stiffness.clone(),
            steer_m: machine.steer,
            camber_m: machine.camber,
            unbalance: (m_a, theta_a, r_ua),
            offset: nu.unbalance.map_or(0.0, |u| u.lateral_offset),
            two_plane: nu.counterbalance == Counterbalance::TwoPlane,
            k: Vec::new(),
            camber: Vec::new(),
            steer: Vec::new(),
            tip: Vec::new(),
            span: Vec::new(),
            node_evaluations: 0,
            sliding: 0.0,
        })
    }

    /// The patch of the last step.
    pub fn patch(&self) -> &Patch {
        &self.patch
    }

    /// The source terms at material angle `theta`: (pseudo-camber, pseudo-steer,
    /// stiffness factor 1 + e_y), the machine's alignment included.
    fn sources_at(&self, theta: f64) -> (f64, f64, f64) {
        (
            self.conicity.eval(theta) + self.camber_m,
            self.ply_steer.eval(theta) + self.steer_m,
            1.0 + self.stiffness.eval(theta),
        )
    }

    /// Fill the per-node spring, pseudo-camber and pseudo-steer of the patch at time
    /// `t`, belt rotation `theta_b` (material angle theta_j = phi_j - omega t - theta_b).
    fn node_sources(&mut self, grid: &Grid, t: f64, theta_b: f64) {
        let n = self.patch.nodes.len();
        self.k.clear();
        self.k.resize(n, self.k_node);
        self.camber.clear();
        self.camber.resize(n, self.camber_m);
        self.steer.clear();
        self.steer.resize(n, self.steer_m);
        let (Some(first), Some(last)) = (self.patch.nodes.first(), self.patch.nodes.last()) else {
            return;
        };
        let (j0, len) = (first.node, last.node - first.node + 1);
        let theta0 = grid.phi(j0) - self.omega * t - theta_b;
        self.span.resize(len, 0.0);
        let nodes = &self.patch.nodes;
        for (series, out, scale) in [
            (&self.conicity, &mut self.camber, 1.0),
            (&self.ply_steer, &mut self.steer, 1.0),
            (&self.stiffness, &mut self.k, self.k_node),
        ] {
            if series.is_zero() {
                continue;
            }
            series.eval_grid(theta0, grid.dphi, &mut self.span);
            for (o, node) in out.iter_mut().zip(nodes) {
                *o += scale * self.span[node.node - j0];
            }
        }
    }

    /// The base position at the entry edge for the belt state `q` at time `t`.
    fn entry_base(&self, q: &Vector3<f64>, t: f64, theta_b: f64) -> f64 {
        let e = self.patch.entry;
        let (camber, steer, _) = self.sources_at(e.phi - self.omega * t - theta_b);
        base_position(q, self.patch.h_c, e.x, self.r0, camber, steer)
    }

    /// Road coordinate of a road arc (see [`brush`]).
    fn road_coordinate(&self, arc: f64) -> f64 {
        self.sigma * arc - self.travel
    }

    /// The couple of the unbalance on the belt `[0, M_u,x, M_u,z]` at time `t`, the
    /// belt turned by `theta_b` (the in-plane rotation).
    fn unbalance_couple(&self, t: f64, theta_b: f64) -> Vector3<f64> {
        if self.offset == 0.0 {
            return Vector3::zeros();
        }
        let (m_a, theta_a, r_ua) = self.unbalance;
        let f = unbalance_force(m_a, r_ua, self.omega, theta_a + self.omega * t + theta_b);
        let (mx, mz) = unbalance_couple(self.offset, &f);
        Vector3::new(0.0, mx, mz)
    }

    /// Brush resultants and Jacobian on the current patch with the tips laid so far.
    fn contact(
        &mut self,
        grid: &Grid,
        q: &Vector3<f64>,
        t: f64,
        theta_b: f64,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        self.node_sources(grid, t, theta_b);
        let with_tips = self.k_node > 0.0;
        if with_tips {
            self.tip.clear();
            for node in &self.patch.nodes {
                let w = self.sigma * node.arc - self.travel;
                self.tip.push(self.tips.at(w));
            }
        }
        self.node_evaluations += self.patch.nodes.len();
        let b = brush_force(
            &self.patch,
            q,
            self.r0,
            &self.k,
            &self.camber,
            &self.steer,
            with_tips.then_some(self.tip.as_slice()),
        );
        self.sliding = b.sliding;
        (b.force, b.jacobian)
    }

    /// Start at t = 0 from the patch of the in-plane start (`band` after its first
    /// solve on `road`; `None` without contact), the belt turned by `theta_b`: the
    /// belt at the quasi-static state of the sources at t = 0 (tips all laid with the
    /// belt at that state), at rest.
    pub fn start(
        &mut self,
        band: Option<BandNodes<'_>>,
        grid: &Grid,
        road: &Road,
        radius: f64,
        theta_b: f64,
    ) {
        if let Some(b) = band {
            self.patch.update(b, grid, road, radius, self.omega);
        }
        // the steady brush with the belt still: every tip at the entry base, affine in q
        let resultant = |m: &mut Self, q: &Vector3<f64>| -> Vector3<f64> {
            m.tips.clear();
            if !m.patch.nodes.is_empty() {
                let y = m.entry_base(q, 0.0, theta_b);
                let (we, wx) = (
                    m.road_coordinate(m.patch.entry.arc),
                    m.road_coordinate(m.patch.exit.arc),
                );
                m.tips.lay(wx.max(we), y);
                m.tips.lay(we.min(wx), y);
            }
            m.contact(grid, q, 0.0, theta_b).0
        };
        let zero = Vector3::zeros();
        let f0 = resultant(self, &zero);
        let mut a = Matrix3::zeros();
        for c in 0..3 {
            let mut e = Vector3::zeros();
            e[c] = 1.0;
            a.set_column(c, &(resultant(self, &e) - f0));
        }
        let k = Matrix3::from_diagonal(&self.nm.belt().stiffness) - a;
        let q = k.lu().solve(&f0).unwrap_or(zero);
        let f = resultant(self, &q) + self.unbalance_couple(0.0, theta_b);
        self.state = self.nm.initial(q, zero, f);
    }

    /// One step to the time `t` on the patch of the in-plane contact just solved
    /// (`band` on `road`, for the frozen in-plane belt state with rotation `theta_b`):
    /// the road runs on, a tip is laid at the entry edge with the belt frozen at its
    /// last state, the tips behind the exit are dropped, and the belt is advanced
    /// with the brush linearised about that state. `false` if the step matrix is
    /// singular.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        band: Option<BandNodes<'_>>,
        grid: &Grid,
        road: &Road,
        radius: f64,
        t: f64,
        theta_b: f64,
    ) -> bool {
        self.travel += (self.effective_radius * self.omega).abs() * self.dt;
        if let Some(b) = band {
            self.patch.update(b, grid, road, radius, self.omega);
        }
        let q = self.state.q;
        if self.k_node > 0.0 && !self.patch.nodes.is_empty() {
            let y = self.entry_base(&q, t, theta_b);
            let we = self.road_coordinate(self.patch.entry.arc);
            self.tips.lay(we, y);
            let wx = self.road_coordinate(self.patch.exit.arc);
            self.tips.trim(wx);
        }
        let (fc, jac) = self.contact(grid, &q, t, theta_b);
        let f = fc + self.unbalance_couple(t, theta_b);
        match self.nm.step(&self.state, &f, &jac) {
            Some(s) => {
                self.state = s;
                true
            }
            None => false,
        }
    }

    /// Spindle `[Fy, Mx, Mz]` (ISO, about the wheel centre) at time `t` for the
    /// in-plane spindle forces `fx`, `fz` (ISO) and belt displacement `x_b`, `z_b`
    /// (model axes: x rearward).
    pub fn spindle(&self, t: f64, fx: f64, fz: f64, x_b: f64, z_b: f64) -> Vector3<f64> {
        let s = &self.state;
        let r = self.nm.belt().rim_force(&s.q, &s.v);
        let (y_b, fy) = (s.q[0], r[0]);
        let mut mx = r[1] + y_b * fz - z_b * fy;
        let mut mz = r[2] + (-x_b) * fy - y_b * fx;
        if self.two_plane && self.offset != 0.0 {
            // the rim masses' couple cancels the unbalance's (rim angle, no belt turn)
            let (m_a, theta_a, r_ua) = self.unbalance;
            let f = unbalance_force(m_a, r_ua, self.omega, theta_a + self.omega * t);
            let (cx, cz) = unbalance_couple(self.offset, &f);
            mx -= cx;
            mz -= cz;
        }
        Vector3::new(fy, mx, mz)
    }
}
