//! The coupled static state of the uniform tire at the test speed (SPEC §5): spindle
//! height for the nominal load, nominal R_e with omega = V / R_e, the belt's static
//! deflection and the contact's stiffness seen by the belt. Both the time loop
//! ([`crate::rolling`]) and the linear model ([`crate::linear`]) start from it.

use nalgebra::{Matrix3, Vector3};

use crate::contact::{
    ContactOptions, ContactSolution, ContactState, Control, CoupledContact, Prepared,
    RollingRadius, TipShift, solve_coupled_static, solve_prepared,
};
use crate::error::{Error, Result, non_negative, positive};
use crate::params::Tire;

/// The coupled static state of the uniform tire at the test speed.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The tire.
    pub tire: Tire,
    /// Nominal load (N).
    pub load: f64,
    /// Travel speed V (m/s).
    pub speed: f64,
    /// Spin speed omega = V / R_e (rad/s), + in the +theta sense: < 0 in reverse.
    pub omega: f64,
    /// Spindle height: rim centre to road (m), held during the run.
    pub loaded_radius: f64,
    /// Nominal effective rolling radius (m), held during the run.
    pub effective_radius: f64,
    /// Static belt displacement `[x_b, z_b, theta_b]`.
    pub q0: Vector3<f64>,
    /// Contact force on the belt at the static state, model axes `[F_x, F_z, M_y]`.
    pub contact_force: Vector3<f64>,
    /// `dF_c/dq` at the static state (implicit differentiation of the converged contact;
    /// central differences on the nested path).
    pub jacobian: Matrix3<f64>,
    /// Grid, n >= 2 kernel and uniform tread.
    pub prepared: Prepared,
    /// Static contact state (warm start of every run).
    pub state: ContactState,
    /// Static contact solution.
    pub solution: ContactSolution,
    /// Options used.
    pub options: ContactOptions,
}

impl Setup {
    /// Solve the coupled static state for `load` (N) at travel speed `speed` (m/s, the
    /// drum surface speed on a drum) on the machine of `opts` (drum, direction).
    ///
    /// With Newton (the default method): road distance, R_e and the belt slip solved
    /// together with the contact as one bordered system per spin speed, the Jacobian by
    /// implicit differentiation; should that not converge cleanly, the nested drivers
    /// solve and name any failure, the Jacobian by central differences
    /// ([`solve_coupled_static`]).
    pub fn new(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<Setup> {
        Self::validate_inputs(tire, load, speed, opts)?;
        Self::of_contact(
            tire,
            load,
            speed,
            opts,
            solve_coupled_static(tire, load, speed, opts)?,
        )
    }

    /// [`Setup::new`] by the nested drivers alone (load control with the R_e rule inside
    /// a secant on the belt slip inside the speed fixed point, the Jacobian by central
    /// differences): the test reference of the bordered solve (a test oracle: built
    /// with the `test-oracles` feature).
    #[cfg(feature = "test-oracles")]
    pub fn new_nested(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<Setup> {
        Self::validate_inputs(tire, load, speed, opts)?;
        let coupled = crate::contact::solve_coupled_static_nested(tire, load, speed, opts)?;
        Self::of_contact(tire, load, speed, opts, coupled)
    }

    fn validate_inputs(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<()> {
        tire.validate()?;
        opts.validate()?;
        positive("load", load)?;
        non_negative("speed", speed)
    }

    /// The setup of a solved coupled contact: the belt's static state from the
    /// contact force, the Jacobian from the contact's sensitivities (q enters the
    /// contact as road distance R_l + z_b, the drum's translation -x_b and the arc
    /// shift -R theta_b, [`TipShift::of_belt`]) or, without them, by central
    /// differences.
    fn of_contact(
        tire: &Tire,
        load: f64,
        speed: f64,
        opts: &ContactOptions,
        coupled: CoupledContact,
    ) -> Result<Setup> {
        let CoupledContact {
            prepared,
            state,
            solution,
            sensitivities,
        } = coupled;
        let f = solution.model_force();
        let q0 = Vector3::new(f[0] / tire.k_bx, f[1] / tire.k_bz, f[2] / tire.k_bt);
        let mut setup = Setup {
            tire: *tire,
            load,
            speed,
            omega: prepared.kernel.omega,
            loaded_radius: solution.loaded_radius - q0[1],
            effective_radius: solution.effective_radius,
            q0,
            contact_force: f,
            jacobian: Matrix3::zeros(),
            prepared,
            state,
            solution,
            options: *opts,
        };
        setup.jacobian = match sensitivities {
            Some(sens) => {
                let mut jacobian = Matrix3::zeros();
                jacobian.set_column(0, &(-sens.tip_shift));
                jacobian.set_column(1, &sens.distance);
                jacobian.set_column(2, &(-tire.r * sens.arc_shift));
                jacobian
            }
            None => setup.jacobian_by_central_differences()?,
        };
        Ok(setup)
    }

    /// Contact force on the belt `[F_x, F_z, M_y]` (model axes) for a belt state q,
    /// with R_e and omega held, for the uniform tread (or `tread` if given).
    pub fn contact_at(&self, q: &Vector3<f64>, state: &mut ContactState) -> Result<Vector3<f64>> {
        self.contact_at_height(self.loaded_radius, q, state)
    }

    /// [`Setup::contact_at`] with the spindle at `loaded_radius` instead of the setup's.
    fn contact_at_height(
        &self,
        loaded_radius: f64,
        q: &Vector3<f64>,
        state: &mut ContactState,
    ) -> Result<Vector3<f64>> {
        let d = loaded_radius + q[1];
        let sol = solve_prepared(
            &self.prepared,
            &self.tire,
            Control::LoadedRadius(d),
            RollingRadius::Given(self.effective_radius),
            TipShift::of_belt(q, self.tire.r),
            &self.options,
            state,
        )?;
        Ok(sol.model_force())
    }

    /// `dF_c/dq` by central differences of contact solves (steps 1 um, 1 um / R): the
    /// Jacobian of the nested path and the independent check of the implicit one.
    pub fn jacobian_by_central_differences(&self) -> Result<Matrix3<f64>> {
        let mut jac = Matrix3::zeros();
        let steps = [1e-6, 1e-6, 1e-6 / self.tire.r];
        for c in 0..3 {
            let mut qp = self.q0;
            let mut qm = self.q0;
            qp[c] += steps[c];
            qm[c] -= steps[c];
            let fp = self.contact_at(&qp, &mut self.state.clone())?;
            let fm = self.contact_at(&qm, &mut self.state.clone())?;
            jac.set_column(c, &((fp - fm) / (2.0 * steps[c])));
        }
        Ok(jac)
    }

    /// Coupled static equilibrium at spindle height `loaded_radius` (R_e, omega held):
    /// returns the belt state q with `F_c(q) = K q` (chord Newton with the setup's
    /// Jacobian). The static spindle load is `k_bz q[1]`.
    pub fn static_at_spindle(&self, loaded_radius: f64) -> Result<Vector3<f64>> {
        let k = Matrix3::from_diagonal(&Vector3::new(
            self.tire.k_bx,
            self.tire.k_bz,
            self.tire.k_bt,
        ));
        let chord = (self.jacobian - k)
            .try_inverse()
            .ok_or_else(|| Error::invalid("k_bz", self.tire.k_bz, "a regular coupled stiffness"))?;
        let mut q = self.q0;
        let mut state = self.state.clone();
        for it in 1..=100 {
            let g = self.contact_at_height(loaded_radius, &q, &mut state)? - k * q;
            let dq = chord * g;
            q -= dq;
            if dq[0]
                .abs()
                .max(dq[1].abs())
                .max((dq[2] * self.tire.r).abs())
                < 1e-13
            {
                return Ok(q);
            }
            if it == 100 {
                return Err(Error::NoConvergence {
                    what: "coupled static equilibrium".into(),
                    iterations: it,
                    residual: g.norm(),
                });
            }
        }
        unreachable!()
    }

    /// Tangent vertical stiffness of the coupled static state at the fixed spindle,
    /// -dF_z/dR_l (N/m), by implicit differentiation of the equilibrium
    /// `F_c(R_l + z_b, x_b, theta_b) = K q` with R_e and omega held: the spindle height
    /// enters the contact as the road distance, like z_b, so
    /// `dq/dR_l = -(J - K)^-1 J e_z` and `k = -k_bz dz_b/dR_l`, with J the setup's
    /// contact Jacobian. [`Setup::tangent_vertical_stiffness_by_differences`] is the
    /// independent check (two coupled equilibria).
    pub fn tangent_vertical_stiffness(&self) -> Result<f64> {
        let k = Matrix3::from_diagonal(&Vector3::new(
            self.tire.k_bx,
            self.tire.k_bz,
            self.tire.k_bt,
        ));
        let column = self.jacobian.column(1).into_owned();
        let dq = (self.jacobian - k)
            .try_inverse()
            .map(|inv| inv * column)
            .filter(|dq| dq.iter().all(|v| v.is_finite()))
            .ok_or_else(|| Error::invalid("k_bz", self.tire.k_bz, "a regular coupled stiffness"))?;
        Ok(self.tire.k_bz * dq[1])
    }

    /// [`Setup::tangent_vertical_stiffness`] by a central difference of
    /// [`Setup::static_at_spindle`] (N/m): the test reference of the implicit form.
    pub fn tangent_vertical_stiffness_by_differences(&self) -> Result<f64> {
        let h = 2e-6;
        let up = self.static_at_spindle(self.loaded_radius + h)?;
        let down = self.static_at_spindle(self.loaded_radius - h)?;
        Ok(self.tire.k_bz * (down[1] - up[1]) / (2.0 * h))
    }
}
