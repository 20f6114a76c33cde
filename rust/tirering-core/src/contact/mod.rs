//! Contact of the flexible ring with the flat road or a drum (SPEC §4, §10, paper
//! eqs. 9–13).
//!
//! Massless tread springs sit on the ring at the grid nodes. A tip in contact sticks
//! to the road (full adhesion) at the arc `s = R_e phi` from the contact centre: on the
//! flat road at `x = s`, `z = -R_l`; on a drum of radius R_d at `x = R_d sin(s/R_d)`,
//! `z = -R_l - 2 R_d sin^2(s/(2 R_d))` ([`Road::tip`], shifted by the belt slip in the
//! rolling model). The ring displacements `U` and the nodal generalised forces `Q(U)`
//! satisfy `U = T Q(U)`.
//!
//! Rooms:
//! - [`tread`]: the tread law — where a stuck tip sits on the road or drum
//!   ([`Road::tip`]), its kinematics, node forces and their Jacobian, the resultant on
//!   the ring; the [`Tread`], [`Road`] and [`TipShift`] types.
//! - [`newton`]: the standalone re-linearised Newton / active-set solve of one
//!   contact problem ([`ContactProblem::solve`]), and the active-set update with its
//!   cycle guard that every contact iteration shares ([`ActiveSetGuard`]: Newton, the
//!   bordered solve, the band solver).
//! - [`band`]: the chord-Newton band solver of the time loop ([`BandSolver`]).
//! - [`bordered`]: Newton with the road distance, R_e and the belt slip as extra
//!   unknowns (load control, the R_e rule and the belt on its springs in one system),
//!   and the implicit sensitivities of a converged contact.
//! - [`driver`]: the loops around a solve — load control, the R_e rule, the speed
//!   fixed point — and the assembled [`ContactSolution`].
//!
//! All forces here are in the model axes (x toward +phi at the contact, i.e.
//! rearward; z up); [`ContactSolution`] converts its resultants to ISO 8855.

pub mod band;
pub mod bordered;
pub mod driver;
pub mod newton;
pub mod tread;

pub use band::{BandNodes, BandSolver};
pub use driver::{
    ContactSolution, Control, Prepared, RollingRadius, Speed, solve_contact, solve_contact_nested,
    solve_prepared,
};
pub use newton::{
    ActiveSetGuard, ActiveSetUpdate, ContactProblem, ContactState, SolveFailure, SolveReport,
};
pub use tread::{
    NodeForces, Road, TipShift, Tread, TreadSpring, node_forces, node_resultant, node_resultant_at,
    tread_kinematics,
};

use crate::error::{Error, Result};
use crate::machine::Machine;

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
    /// The machine: drum radius (or flat road) and direction of rotation (SPEC §10).
    pub machine: Machine,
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
            machine: Machine::FLAT,
        }
    }
}

impl ContactOptions {
    /// Validate the options that are not checked by [`Grid`] or [`Kernel`].
    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(Error::invalid("tol", self.tol, "finite and > 0"));
        }
        crate::error::size_in(
            "max_iterations",
            self.max_iterations,
            1,
            crate::limits::MAX_ITERATIONS,
        )?;
        Ok(())
    }
}
