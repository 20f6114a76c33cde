//! The assembled result of a converged contact: per-node kinematics and forces, the
//! resultants in ISO 8855 axes, the edges and the iteration counts.

use nalgebra::Vector3;

use super::newton::{ContactProblem, ContactState};
use super::tread::{Road, node_resultant};
use crate::machine::Direction;
use crate::params::Tire;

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
    /// Spin speed used (rad/s): + in the +theta sense, so < 0 in reverse.
    pub omega: f64,
    /// Drum radius (m); `None` for the flat road.
    pub drum_radius: Option<f64>,
    /// Direction of rotation.
    pub direction: Direction,
    /// Loaded radius R_l (m).
    pub loaded_radius: f64,
    /// Effective rolling radius R_e (m).
    pub effective_radius: f64,
    /// Deflection R + h0 - R_l (m).
    pub deflection: f64,
    /// Length of the contact on the road (the arc on a drum), R_e |phi_exit - phi_entry| (m).
    pub contact_length: f64,
    /// Interpolated leading edge (rad; < 0 forward, > 0 in reverse).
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

/// The work that produced a solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Iterations {
    /// Newton iterations over all solves.
    pub total: usize,
    /// Newton iterations of the final solve.
    pub last: usize,
    /// Final residual max |U - T Q(U)| (m).
    pub residual: f64,
}

impl ContactSolution {
    /// The contact force on the belt in model axes, `[F_x, F_z, M_y]` (x rearward).
    pub fn model_force(&self) -> Vector3<f64> {
        Vector3::new(-self.fx, self.fz, self.my)
    }

    /// The solution of the converged `state` on `problem` at the road `road` (the
    /// spin `omega`, signed; the loaded radius is the road's distance).
    pub(crate) fn of(
        problem: &ContactProblem,
        road: &Road,
        state: &ContactState,
        omega: f64,
        tire: &Tire,
        work: Iterations,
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
            drum_radius: road.drum_radius,
            direction: problem.machine.direction,
            loaded_radius: road.distance,
            effective_radius: road.effective_radius,
            deflection: tire.free_radius() - road.distance,
            contact_length: 0.0,
            phi_entry: 0.0,
            phi_exit: 0.0,
            entry_shear: 0.0,
            iterations: work.last,
            total_iterations: work.total,
            residual: work.residual,
        };
        for j in 0..n {
            let u = &state.u[j];
            let f = problem.forces(road, j, u);
            s.u_s[j] = f.u_s;
            s.v_s[j] = f.v_s;
            if state.active[j] {
                s.f_n[j] = f.f_n;
                s.f_t[j] = f.f_t;
                s.line_load[j] = node_resultant(problem.grid.phi(j), tire.r, u, &f)[1] / ds;
            }
        }
        // model axes, x rearward: ISO X is forward
        let force = problem.resultant(road, state);
        s.fz = force[1];
        s.fx = -force[0];
        s.my = force[2];
        if let Some((pe, ve, px)) = problem.edges(road, state) {
            s.phi_entry = pe;
            s.phi_exit = px;
            s.entry_shear = ve;
            s.contact_length = road.effective_radius * (px - pe).abs();
        }
        s
    }
}
