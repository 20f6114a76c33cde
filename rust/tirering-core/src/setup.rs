//! The coupled static state of the uniform tire at the test speed (SPEC §5): spindle
//! height for the nominal load, nominal R_e with omega = V / R_e, the belt's static
//! deflection and the contact's stiffness seen by the belt. Both the time loop
//! ([`crate::rolling`]) and the linear model ([`crate::linear`]) start from it.

use nalgebra::{Matrix3, Vector3};

use crate::contact::bordered::{Free, point_stiffness, prepare_started, speed_fixed_point};
use crate::contact::driver::solution_of;
use crate::contact::{
    ContactOptions, ContactProblem, ContactSolution, ContactState, Control, Method, Prepared, Road,
    RollingRadius, TipShift, solve_prepared,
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

fn contact_force(sol: &ContactSolution) -> Vector3<f64> {
    Vector3::new(-sol.fx, sol.fz, sol.my)
}

impl Setup {
    /// Solve the coupled static state for `load` (N) at travel speed `speed` (m/s, the
    /// drum surface speed on a drum) on the machine of `opts` (drum, direction).
    ///
    /// With Newton (the default method): road distance, R_e and the belt slip solved
    /// together with the contact as one bordered system per spin speed, the Jacobian by
    /// implicit differentiation; should that not converge cleanly, the nested drivers
    /// ([`Setup::new_nested`]) solve and name any failure.
    pub fn new(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<Setup> {
        Self::validate_inputs(tire, load, speed, opts)?;
        if opts.method == Method::Newton
            && let Some(setup) = Self::new_bordered(tire, load, speed, opts)?
        {
            return Ok(setup);
        }
        Self::new_nested(tire, load, speed, opts)
    }

    fn validate_inputs(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<()> {
        tire.validate()?;
        opts.validate()?;
        positive("load", load)?;
        non_negative("speed", speed)
    }

    /// The fast path of [`Setup::new`]; `Ok(None)` when it does not converge cleanly.
    fn new_bordered(
        tire: &Tire,
        load: f64,
        speed: f64,
        opts: &ContactOptions,
    ) -> Result<Option<Setup>> {
        let free_radius = tire.free_radius();
        let omega = speed / free_radius;
        // first guess: the ring's point-load stiffness, as the nested load control
        let deflection = load / point_stiffness(tire, omega, 2, opts)?;
        let mut road = Road::new(
            free_radius - deflection,
            free_radius - deflection / 3.0,
            opts.machine.drum_radius,
        );
        let free = Free {
            load: Some(load),
            rolling_radius: true,
            belt: Some((tire.k_bx, tire.k_bt)),
        };
        let (mut prepared, mut state) =
            prepare_started(tire, omega, 2, opts, Some(speed), &mut road, free)?;
        // On a drum the slip s = shift.x + shift.arc splits into the drum's
        // translation -x_b and the arc shift -R theta_b: keep s, set x_b from each
        // solve's F_x (a fixed point contracting by ~(a/R_d)^2).
        let split_on_drum = |problem: &ContactProblem, road: &mut Road, state: &ContactState| {
            if road.drum_radius.is_none() {
                return false;
            }
            let omega = problem.kernel.omega;
            let x_b = -solution_of(problem, road, state, omega, tire, 0, 0).fx / tire.k_bx;
            let s = road.shift.x + road.shift.arc;
            if (road.shift.x + x_b).abs() > 1e-15 {
                road.shift = TipShift {
                    x: -x_b,
                    arc: s + x_b,
                };
                return true;
            }
            false
        };
        let Some((total, last)) = speed_fixed_point(
            &mut prepared,
            tire,
            speed,
            2,
            opts,
            &mut road,
            &mut state,
            free,
            60,
            split_on_drum,
        )?
        else {
            return Ok(None);
        };
        let problem = prepared.problem(tire.r);
        if !problem.is_clean(&road, &state) {
            return Ok(None);
        }
        let Some(sens) = problem.sensitivities(&road, &state) else {
            return Ok(None);
        };
        let omega = prepared.kernel.omega;
        let solution = solution_of(&problem, &road, &state, omega, tire, total, last);
        let f = contact_force(&solution);
        let q0 = Vector3::new(f[0] / tire.k_bx, f[1] / tire.k_bz, f[2] / tire.k_bt);
        // q enters the contact as road distance R_l + z_b, the drum's translation -x_b
        // and the arc shift -R theta_b (TipShift::of_belt)
        let mut jacobian = Matrix3::zeros();
        jacobian.set_column(0, &(-sens.tip_shift));
        jacobian.set_column(1, &sens.distance);
        jacobian.set_column(2, &(-tire.r * sens.arc_shift));
        Ok(Some(Setup {
            tire: *tire,
            load,
            speed,
            omega,
            loaded_radius: road.distance - q0[1],
            effective_radius: road.effective_radius,
            q0,
            contact_force: f,
            jacobian,
            prepared,
            state,
            solution,
            options: *opts,
        }))
    }

    /// [`Setup::new`] by the nested drivers alone (load control with the R_e rule inside
    /// a secant on the belt slip inside the speed fixed point, the Jacobian by central
    /// differences): the fallback of the bordered solve and its test reference.
    pub fn new_nested(tire: &Tire, load: f64, speed: f64, opts: &ContactOptions) -> Result<Setup> {
        Self::validate_inputs(tire, load, speed, opts)?;
        let mut omega = speed / tire.free_radius();
        let mut prepared = Prepared::new(tire, omega, 2, opts)?;
        let mut state = ContactState::undeformed(prepared.grid.len);
        let mut slip = (0.0, 0.0);
        let mut change = f64::INFINITY;
        for _ in 0..30 {
            let sol = Self::static_slip(tire, &prepared, load, opts, &mut state, &mut slip)?;
            let new_omega = speed / sol.effective_radius;
            if (new_omega - omega).abs() <= 1e-12 * omega {
                let omega = prepared.kernel.omega;
                let f = contact_force(&sol);
                let q0 = Vector3::new(f[0] / tire.k_bx, f[1] / tire.k_bz, f[2] / tire.k_bt);
                let mut setup = Setup {
                    tire: *tire,
                    load,
                    speed,
                    omega,
                    loaded_radius: sol.loaded_radius - q0[1],
                    effective_radius: sol.effective_radius,
                    q0,
                    contact_force: f,
                    jacobian: Matrix3::zeros(),
                    prepared,
                    state,
                    solution: sol,
                    options: *opts,
                };
                setup.jacobian = setup.contact_jacobian()?;
                return Ok(setup);
            }
            change = (new_omega - omega).abs();
            omega = new_omega;
            prepared.set_speed(tire, omega, 2, opts.n_max)?;
        }
        Err(Error::NoConvergence {
            what: "speed fixed point omega = V / R_e of the coupled static state (rad/s)".into(),
            iterations: 30,
            residual: change,
        })
    }

    /// Load control with R_e solved, and a secant on the belt slip
    /// `s = -x_b - R theta_b` so that the belt is in static equilibrium on its springs,
    /// `x_b = F_x / k_bx`, `theta_b = M_y / k_bt`. `slip` is `(s, x_b)`: the split of s
    /// into the translation `-x_b` and the arc shift `s + x_b` matters only on a drum, at
    /// second order, and follows the last evaluation's `F_x / k_bx` (a fixed point that
    /// contracts by ~(contact length / R_d)^2).
    fn static_slip(
        tire: &Tire,
        prepared: &Prepared,
        load: f64,
        opts: &ContactOptions,
        state: &mut ContactState,
        slip: &mut (f64, f64),
    ) -> Result<ContactSolution> {
        let drum = prepared.machine.drum_radius.is_some();
        let mut x_b = slip.1;
        let mut mismatch = |s: f64, state: &mut ContactState| -> Result<(f64, ContactSolution)> {
            // on the flat road only the sum counts: keep it exactly s
            let x = if drum { -x_b } else { 0.0 };
            let shift = TipShift { x, arc: s - x };
            let sol = solve_prepared(
                prepared,
                tire,
                Control::Load(load),
                RollingRadius::Solve,
                shift,
                opts,
                state,
            )?;
            let f = contact_force(&sol);
            x_b = f[0] / tire.k_bx;
            Ok((s + f[0] / tire.k_bx + tire.r * f[2] / tire.k_bt, sol))
        };
        let mut s0 = slip.0;
        let (mut f0, mut sol) = mismatch(s0, state)?;
        // Slope estimate: a longitudinal contact stiffness of ~2e6 N/m against the
        // rim springs referred to the tread; the secant corrects it.
        let mut s1 = s0 - f0 / (1.0 + 2e6 * (1.0 / tire.k_bx + tire.r * tire.r / tire.k_bt));
        for _ in 0..40 {
            if f0.abs() < 1e-14 {
                *slip = (s0, -sol.fx / tire.k_bx);
                return Ok(sol);
            }
            let (f1, sol1) = mismatch(s1, state)?;
            sol = sol1;
            let next = if f1 != f0 {
                s1 - f1 * (s1 - s0) / (f1 - f0)
            } else {
                s1
            };
            s0 = s1;
            f0 = f1;
            s1 = next;
            if (s1 - s0).abs() < 1e-15 {
                *slip = (s0, -sol.fx / tire.k_bx);
                return Ok(sol);
            }
        }
        Err(Error::NoConvergence {
            what: "static belt slip of the coupled setup".into(),
            iterations: 40,
            residual: f0.abs(),
        })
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
        Ok(contact_force(&sol))
    }

    /// `dF_c/dq` by central differences of contact solves (steps 1 um, 1 um / R): the
    /// independent check of the implicit Jacobian.
    pub fn jacobian_by_central_differences(&self) -> Result<Matrix3<f64>> {
        self.contact_jacobian()
    }

    fn contact_jacobian(&self) -> Result<Matrix3<f64>> {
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
