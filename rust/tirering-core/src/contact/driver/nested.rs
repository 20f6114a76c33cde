//! The nested drivers around single contact solves ([`ContactProblem::solve`]): a
//! secant on R_e for the unsheared entry inside a safeguarded secant on the deflection
//! for the load, inside the speed fixed point; for the coupled static state a secant
//! on the belt slip around them. They are the fallback of the bordered solve (which
//! hands over whenever it does not converge cleanly) and name every failure: lift-off,
//! the window edge, bottoming out, a load out of reach.

use super::super::bordered::Free;
use super::super::newton::{ContactProblem, ContactState, SolveFailure};
use super::super::prepared::Prepared;
use super::super::solution::{ContactSolution, Iterations};
use super::super::tread::{Road, TipShift};
use super::super::{ContactOptions, Method};
use super::speed::{Round, Settled, Step, speed_fixed_point};
use super::{Control, RollingRadius};
use crate::error::{Error, Result};
use crate::params::Tire;

/// The solver driver: nested loops for R_e, load and speed around [`ContactProblem::solve`].
struct Driver<'a> {
    tire: &'a Tire,
    opts: &'a ContactOptions,
    shift: TipShift,
    total_iterations: usize,
    last_iterations: usize,
    last_residual: f64,
}

/// Failure of one evaluation at a given loaded radius, before being named.
/// A converged evaluation's road, or why its contact is not usable: at the window edge
/// or bottomed out.
fn usable(
    problem: &ContactProblem,
    road: Road,
    state: &ContactState,
) -> std::result::Result<Road, EvalFailure> {
    if problem.edges(&road, state).is_none() {
        Err(EvalFailure::Edge)
    } else if problem.bottomed(&road, state) {
        Err(EvalFailure::BottomOut)
    } else {
        Ok(road)
    }
}

#[derive(Debug, Clone)]
enum EvalFailure {
    NoContact,
    Edge,
    BottomOut,
    Fatal(Error),
}

impl<'a> Driver<'a> {
    fn new(tire: &'a Tire, opts: &'a ContactOptions, shift: TipShift) -> Driver<'a> {
        Driver {
            tire,
            opts,
            shift,
            total_iterations: 0,
            last_iterations: 0,
            last_residual: 0.0,
        }
    }

    /// The work done so far.
    fn work(&self) -> Iterations {
        Iterations {
            total: self.total_iterations,
            last: self.last_iterations,
            residual: self.last_residual,
        }
    }

    fn contact(
        &mut self,
        problem: &ContactProblem,
        road: &Road,
        state: &mut ContactState,
    ) -> std::result::Result<(), EvalFailure> {
        let report = problem
            .solve(
                road,
                state,
                self.opts.method,
                self.opts.tol,
                self.opts.max_iterations,
            )
            .map_err(|f| match f {
                SolveFailure::NoContact => EvalFailure::NoContact,
                SolveFailure::Interrupted => EvalFailure::Fatal(Error::Interrupted),
                SolveFailure::NoConvergence {
                    iterations,
                    residual,
                } => {
                    self.total_iterations += iterations;
                    EvalFailure::Fatal(Error::NoConvergence {
                        what: match self.opts.method {
                            Method::Newton => "contact Newton iteration".into(),
                            Method::Substitution => "contact plain substitution".into(),
                        },
                        iterations,
                        residual,
                    })
                }
            })?;
        self.total_iterations += report.iterations;
        self.last_iterations = report.iterations;
        self.last_residual = report.residual;
        Ok(())
    }

    /// The road at `distance` with the given R_e, or the guess of a solved one.
    fn road(
        &self,
        problem: &ContactProblem,
        distance: f64,
        rolling: RollingRadius,
        re_guess: f64,
    ) -> Road {
        Road {
            distance,
            effective_radius: match rolling {
                RollingRadius::Given(re) => re,
                RollingRadius::Solve => re_guess,
            },
            shift: self.shift,
            drum_radius: problem.machine.drum_radius,
        }
    }

    /// [`Driver::at_radius`] by one bordered solve (R_e an unknown beside the forces
    /// when it is solved); `None` when it does not converge.
    fn at_radius_bordered(
        &mut self,
        problem: &ContactProblem,
        distance: f64,
        rolling: RollingRadius,
        re_guess: f64,
        state: &mut ContactState,
    ) -> Option<std::result::Result<Road, EvalFailure>> {
        let mut road = self.road(problem, distance, rolling, re_guess);
        let free = Free {
            load: None,
            rolling_radius: rolling == RollingRadius::Solve,
            belt: None,
        };
        let report = problem
            .solve_bordered(
                &mut road,
                state,
                free,
                self.opts.tol,
                self.opts.max_iterations,
                &mut None,
            )
            .ok()?;
        self.total_iterations += report.iterations;
        self.last_iterations = report.iterations;
        self.last_residual = problem.residual(&road, state);
        Some(usable(problem, road, state))
    }

    /// Solve at a loaded radius, with R_e solved or given; returns the road used.
    fn at_radius(
        &mut self,
        problem: &ContactProblem,
        distance: f64,
        rolling: RollingRadius,
        re_guess: f64,
        state: &mut ContactState,
    ) -> std::result::Result<Road, EvalFailure> {
        let mut road = self.road(problem, distance, rolling, re_guess);
        self.contact(problem, &road, state)?;
        let check = |state: &ContactState,
                     road: &Road|
         -> std::result::Result<(f64, f64), EvalFailure> {
            let (phi_entry, v_entry, _) = problem.edges(road, state).ok_or(EvalFailure::Edge)?;
            Ok((phi_entry, v_entry))
        };
        if let RollingRadius::Solve = rolling {
            // Secant on R_e for zero shear at the interpolated leading edge.
            let (phi_entry, mut f0) = check(state, &road)?;
            let mut re0 = road.effective_radius;
            let mut re1 = re0 - f0 / phi_entry;
            let mut converged = f0.abs() < 1e-13;
            let mut it = 0;
            while !converged {
                it += 1;
                if it > 40 {
                    return Err(EvalFailure::Fatal(Error::NoConvergence {
                        what: "effective rolling radius".into(),
                        iterations: it,
                        residual: f0.abs(),
                    }));
                }
                road.effective_radius = re1;
                self.contact(problem, &road, state)?;
                let (_, f1) = check(state, &road)?;
                let step = if f1 != f0 {
                    -f1 * (re1 - re0) / (f1 - f0)
                } else {
                    0.0
                };
                re0 = re1;
                f0 = f1;
                re1 += step;
                converged = f1.abs() < 1e-13 || step.abs() < 1e-13;
                if converged && step != 0.0 {
                    road.effective_radius = re1;
                    self.contact(problem, &road, state)?;
                }
            }
        }
        usable(problem, road, state)
    }
}

fn run_control(
    driver: &mut Driver,
    problem: &ContactProblem,
    control: Control,
    rolling: RollingRadius,
    re_guess: f64,
    state: &mut ContactState,
) -> Result<Road> {
    match control {
        Control::LoadedRadius(rl) => driver
            .at_radius(problem, rl, rolling, re_guess, state)
            .map_err(|e| name_failure(e, "loaded_radius", rl, driver.tire.free_radius())),
        Control::Load(load) => load_control(driver, problem, load, rolling, state),
    }
}

/// One contact solve on a prepared problem at its fixed speed (any mode range), with
/// every stuck tip shifted by `shift` (the belt slip of the rolling model).
/// `control` sets the road distance from the ring centre (`LoadedRadius`) or the load.
/// `state` is the warm start and receives the solution.
pub fn solve_prepared(
    prepared: &Prepared,
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    shift: TipShift,
    opts: &ContactOptions,
    state: &mut ContactState,
) -> Result<ContactSolution> {
    let mut driver = Driver::new(tire, opts, shift);
    let problem = prepared.problem(tire.r);
    let re_guess = match (rolling, control) {
        (RollingRadius::Given(re), _) => re,
        (RollingRadius::Solve, Control::LoadedRadius(rl)) => rl,
        (RollingRadius::Solve, Control::Load(_)) => tire.free_radius(),
    };
    let road = run_control(&mut driver, &problem, control, rolling, re_guess, state)?;
    let omega = prepared.kernel.omega;
    Ok(ContactSolution::of(
        &problem,
        &road,
        state,
        omega,
        tire,
        driver.work(),
    ))
}

fn name_failure(e: EvalFailure, name: &str, value: f64, free: f64) -> Error {
    match e {
        EvalFailure::NoContact => Error::LiftOff {
            name: name.into(),
            value,
            allowed: if name == "load" {
                "> 0 N".into()
            } else {
                format!("< R + h0 = {free} m")
            },
        },
        EvalFailure::Edge => Error::WindowEdge {
            name: name.into(),
            value,
            allowed: "a contact that stays inside the window (raise `window` or lower the load)"
                .into(),
        },
        EvalFailure::BottomOut => Error::BottomOut {
            name: name.into(),
            value,
            allowed: "a smaller load (larger loaded radius) that keeps u_s > 0 at every node"
                .into(),
        },
        EvalFailure::Fatal(err) => err,
    }
}

/// The error of a load beyond what the tread carries: a ParameterError naming `load`
/// with the largest load carried (`largest`, N) and what limits it.
fn out_of_reach(failure: &EvalFailure, load: f64, largest: f64) -> Error {
    let allowed = |cause: &str| {
        format!("0 < load <= {largest:.1} N, the largest load carried before {cause}")
    };
    match failure {
        EvalFailure::Edge => Error::WindowEdge {
            name: "load".into(),
            value: load,
            allowed: allowed("the contact reaches the edge of the window (raise `window`)"),
        },
        EvalFailure::Fatal(Error::Interrupted) => Error::Interrupted,
        // The contact iteration ran out of iterations: that is the iteration cap (or
        // the method), not the load, so it stays a ConvergenceError.
        EvalFailure::Fatal(e @ Error::NoConvergence { .. }) => e.clone(),
        EvalFailure::BottomOut | EvalFailure::NoContact | EvalFailure::Fatal(_) => {
            Error::BottomOut {
                name: "load".into(),
                value: load,
                allowed: allowed("the tread bottoms out"),
            }
        }
    }
}

/// Find the loaded radius whose Fz equals `load`: secant on the deflection,
/// safeguarded by a bracket. Evaluations that fail beyond the bracket (bottoming
/// out, window edge, a contact iteration that does not settle) shrink its upper end.
fn load_control(
    driver: &mut Driver,
    problem: &ContactProblem,
    load: f64,
    rolling: RollingRadius,
    state: &mut ContactState,
) -> Result<Road> {
    let tire = driver.tire;
    let free = tire.free_radius();
    // First guess from the point-load stiffness of the ring, R / T_uu(0); the tread
    // in series softens and the growing contact stiffens, roughly in balance.
    let k_point = tire.r / problem.kernel.block(0, 0)[(0, 0)];
    let mut lo = (0.0_f64, 0.0_f64); // (deflection, fz) below the load; fz(0) = 0
    let mut hi: Option<(f64, f64)> = None; // evaluated, above the load
    let mut bad: Option<f64> = None; // smallest deflection whose evaluation failed
    let mut prev: Option<(f64, f64)> = None; // previous good evaluation
    // A deflection of half the free radius is far beyond any contact the window
    // holds (and keeps the road below the ring centre, where the kinematics hold).
    let max_delta = 0.5 * free;
    let mut delta = (load / k_point).min(max_delta);
    let mut best: Option<f64> = None; // the Fz nearest the load
    let mut re_guess = free - delta;
    let mut last_fail: Option<EvalFailure> = None;
    const MAX_EVALS: usize = 100;
    for _ in 0..MAX_EVALS {
        if let (None, Some(b), Some(f)) = (hi, bad, &last_fail)
            && b - lo.0 < 1e-12
        {
            // The load is out of reach: every deflection that would carry it fails.
            // The bracket has closed on the limit deflection (bisection on the
            // loaded radius), so `lo` holds the largest load carried.
            return Err(out_of_reach(f, load, lo.1));
        }
        delta = delta.min(max_delta);
        let rl = free - delta;
        let mut trial = state.clone();
        let mut evaluated = driver.at_radius(problem, rl, rolling, re_guess, &mut trial);
        if let Err(EvalFailure::Fatal(Error::NoConvergence { .. }) | EvalFailure::Edge) = evaluated
        {
            // The plain Newton's active set can cycle, or settle on a contact at the
            // window edge, where the bordered solve (R_e beside the forces) converges to
            // one inside it: measured at 8.4 kN, at rest (which left 30 kN a
            // ConvergenceError instead of the window edge's ParameterError) and at
            // 60 km/h (15 kN refused as beyond the "largest load" 8.4 kN).
            trial = ContactState::undeformed(problem.grid.len);
            if let Some(retried) =
                driver.at_radius_bordered(problem, rl, rolling, re_guess, &mut trial)
            {
                evaluated = retried;
            }
        }
        match evaluated {
            Ok(road) => {
                let fz = problem.resultant(&road, &trial)[1];
                re_guess = road.effective_radius;
                *state = trial;
                let err = fz - load;
                if err.abs() <= 1e-10 * load {
                    return Ok(road);
                }
                if best.is_none_or(|b| (b - load).abs() > err.abs()) {
                    best = Some(fz);
                }
                if err < 0.0 {
                    if delta > lo.0 {
                        lo = (delta, fz);
                    }
                } else if hi.is_none_or(|h| delta < h.0) {
                    hi = Some((delta, fz));
                }
                let secant = match prev {
                    Some((d0, f0)) if f0 != fz => delta - err * (delta - d0) / (fz - f0),
                    _ => {
                        if fz > 0.0 {
                            delta * load / fz
                        } else {
                            2.0 * delta
                        }
                    }
                };
                prev = Some((delta, fz));
                let upper = hi.map(|h| h.0).or(bad).unwrap_or(f64::INFINITY);
                delta = if secant > lo.0 && secant < upper {
                    secant
                } else if upper.is_finite() {
                    0.5 * (lo.0 + upper)
                } else {
                    2.0 * lo.0.max(delta)
                };
            }
            Err(EvalFailure::NoContact) => {
                if delta > lo.0 {
                    lo = (delta, 0.0);
                }
                let upper = hi.map(|h| h.0).or(bad).unwrap_or(4.0 * delta);
                delta = 0.5 * (lo.0 + upper);
            }
            Err(EvalFailure::Fatal(Error::Interrupted)) => return Err(Error::Interrupted),
            Err(EvalFailure::Fatal(e)) if hi.is_some_and(|h| h.0 <= delta) => return Err(e),
            Err(f) => {
                bad = Some(bad.map_or(delta, |b| b.min(delta)));
                last_fail = Some(f);
                let upper = hi.map(|h| h.0).unwrap_or(delta);
                delta = 0.5 * (lo.0 + upper);
            }
        }
    }
    Err(Error::NoConvergence {
        what: "load control".into(),
        iterations: MAX_EVALS,
        residual: best.map_or(load, |b| (b - load).abs()),
    })
}

/// [`super::solve_contact`] by the nested drivers on the undeformed ring at the spin
/// `omega` (rad/s), with the speed fixed point when the travel speed `v_lin` is given.
pub(super) fn solve_contact(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    omega: f64,
    v_lin: Option<f64>,
    opts: &ContactOptions,
) -> Result<ContactSolution> {
    let mut driver = Driver::new(tire, opts, TipShift::ZERO);
    let mut prepared = Prepared::new(tire, omega, 0, opts)?;
    let mut state = ContactState::undeformed(prepared.grid.len);
    let mut re_guess = match control {
        Control::LoadedRadius(rl) => rl,
        Control::Load(_) => tire.free_radius(),
    };
    let mut solved = None;
    let settled = speed_fixed_point(
        &mut prepared,
        tire,
        v_lin,
        0,
        opts.n_max,
        31,
        Step::Plain,
        |prepared| {
            let problem = prepared.problem(tire.r);
            let road = run_control(
                &mut driver,
                &problem,
                control,
                rolling,
                re_guess,
                &mut state,
            )?;
            re_guess = road.effective_radius;
            solved = Some(road);
            Ok(Round::Solved(road.effective_radius))
        },
    )?;
    if let Settled::Exhausted { rounds, change } = settled {
        return Err(Error::NoConvergence {
            what: "speed fixed point omega = V / R_e".into(),
            iterations: rounds,
            residual: change,
        });
    }
    let road = solved.expect("a settled fixed point has solved");
    let problem = prepared.problem(tire.r);
    let omega = prepared.kernel.omega;
    Ok(ContactSolution::of(
        &problem,
        &road,
        &state,
        omega,
        tire,
        driver.work(),
    ))
}

/// [`super::solve_coupled_static`] by the nested drivers: load control with the R_e
/// rule inside a secant on the belt slip ([`static_slip`]) inside the speed fixed
/// point, on the n >= 2 kernel; no sensitivities.
pub(super) fn solve_coupled_static(
    tire: &Tire,
    load: f64,
    speed: f64,
    opts: &ContactOptions,
) -> Result<super::CoupledContact> {
    let omega = speed / tire.free_radius();
    let mut prepared = Prepared::new(tire, omega, 2, opts)?;
    let mut state = ContactState::undeformed(prepared.grid.len);
    let mut slip = (0.0, 0.0);
    let mut solved = None;
    let settled = speed_fixed_point(
        &mut prepared,
        tire,
        Some(speed),
        2,
        opts.n_max,
        30,
        Step::Plain,
        |prepared| {
            let sol = static_slip(tire, prepared, load, opts, &mut state, &mut slip)?;
            let effective_radius = sol.effective_radius;
            solved = Some(sol);
            Ok(Round::Solved(effective_radius))
        },
    )?;
    if let Settled::Exhausted { rounds, change } = settled {
        return Err(Error::NoConvergence {
            what: "speed fixed point omega = V / R_e of the coupled static state (rad/s)".into(),
            iterations: rounds,
            residual: change,
        });
    }
    Ok(super::CoupledContact {
        prepared,
        state,
        solution: solved.expect("a settled fixed point has solved"),
        sensitivities: None,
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
        let f = sol.model_force();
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
