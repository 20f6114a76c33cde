//! The drivers around a contact solve: the R_e rule (zero shear at the leading edge),
//! load control (the loaded radius whose Fz matches the load) and the speed fixed
//! point omega = V / R_e, and the assembled [`ContactSolution`].

use super::newton::{ContactProblem, ContactState, SolveFailure};
use super::tread::{Road, TipShift, Tread, node_resultant};
use super::{ContactOptions, Method};
use crate::error::{Error, Result, finite, positive};
use crate::flexibility::{Grid, Kernel};
use crate::machine::{Direction, Machine};
use crate::params::Tire;

/// How the vertical position of the road is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Given loaded radius R_l (m): displacement control.
    LoadedRadius(f64),
    /// Given vertical load Fz (N): R_l is found so that Fz matches.
    Load(f64),
}

/// How the effective rolling radius is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RollingRadius {
    /// Solved so that the tread enters the contact unsheared (SPEC §4).
    Solve,
    /// Prescribed (m).
    Given(f64),
}

/// How the spin speed is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Spin speed omega (rad/s).
    Omega(f64),
    /// Travel speed V (m/s): omega = V / R_e as a fixed point.
    Linear(f64),
}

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

/// A prepared problem: grid, kernel and tread for one tire, speed and machine.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Grid of nodes.
    pub grid: Grid,
    /// Flexibility kernel (built for the signed spin: omega < 0 in reverse).
    pub kernel: Kernel,
    /// Tread per node.
    pub tread: Tread,
    /// The machine (drum radius, direction).
    pub machine: Machine,
}

impl Prepared {
    /// Build grid, kernel (modes `n_min..=n_max`) and uniform tread for the spin speed
    /// `omega >= 0` (rad/s) turning in the direction of `opts.machine`.
    pub fn new(tire: &Tire, omega: f64, n_min: usize, opts: &ContactOptions) -> Result<Prepared> {
        let (grid, tread) = Self::layout(tire, opts)?;
        Self::with_layout(tire, omega, n_min, opts, grid, tread)
    }

    /// Validate the tire and options and lay out the grid and the uniform tread (all of
    /// [`Prepared::new`] but the kernel).
    pub(crate) fn layout(tire: &Tire, opts: &ContactOptions) -> Result<(Grid, Tread)> {
        tire.validate()?;
        opts.validate()?;
        opts.machine.validate(tire, opts.window)?;
        let grid = Grid::window(opts.window, opts.node_spacing, tire.r)?;
        let tread = Tread::uniform(tire, &grid, opts.tread_moment);
        Ok((grid, tread))
    }

    /// [`Prepared::new`] on a laid-out grid and tread: the kernel for `omega >= 0`.
    pub(crate) fn with_layout(
        tire: &Tire,
        omega: f64,
        n_min: usize,
        opts: &ContactOptions,
        grid: Grid,
        tread: Tread,
    ) -> Result<Prepared> {
        let kernel = Kernel::build(
            tire,
            opts.machine.direction.sign() * omega,
            &grid,
            n_min,
            opts.n_max,
        )?;
        Ok(Prepared {
            grid,
            kernel,
            tread,
            machine: opts.machine,
        })
    }

    /// Rebuild the kernel for a new spin speed `omega >= 0` (same grid, machine).
    pub fn set_speed(&mut self, tire: &Tire, omega: f64, n_min: usize, n_max: usize) -> Result<()> {
        self.kernel = Kernel::build(
            tire,
            self.machine.direction.sign() * omega,
            &self.grid,
            n_min,
            n_max,
        )?;
        Ok(())
    }

    /// The problem view.
    pub fn problem(&self, radius: f64) -> ContactProblem<'_> {
        ContactProblem {
            kernel: &self.kernel,
            grid: &self.grid,
            tread: &self.tread,
            radius,
            machine: self.machine,
        }
    }
}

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
        let free = super::bordered::Free {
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

fn fz_of(problem: &ContactProblem, road: &Road, state: &ContactState) -> f64 {
    (0..problem.grid.len)
        .filter(|&j| state.active[j])
        .map(|j| {
            let f = problem.forces(road, j, &state.u[j]);
            let eta = problem.grid.phi(j) + state.u[j][2];
            -f.f_n * eta.cos() + f.f_t * eta.sin()
        })
        .sum()
}

/// Solve the standalone ring's contact (rim fixed, modes n >= 0) with the road or drum
/// of `opts.machine`, turning in its direction (SPEC §4, §10), for the given load or
/// loaded radius, rolling radius rule and speed (a magnitude; the direction gives the sign).
///
/// Newton (the default method) solves load control and the R_e rule as one bordered
/// system ([`super::bordered`]); should that not converge cleanly the nested drivers
/// ([`solve_contact_nested`]) solve and name any failure.
pub fn solve_contact(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    speed: Speed,
    opts: &ContactOptions,
) -> Result<ContactSolution> {
    solve_contact_with(
        tire,
        control,
        rolling,
        speed,
        opts,
        opts.method == Method::Newton,
    )
}

/// [`solve_contact`] by the nested drivers alone — a secant on R_e inside a safeguarded
/// secant on the deflection inside the speed fixed point, each round a full contact
/// solve: the fallback of the bordered solve and the reference it is tested against.
pub fn solve_contact_nested(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    speed: Speed,
    opts: &ContactOptions,
) -> Result<ContactSolution> {
    solve_contact_with(tire, control, rolling, speed, opts, false)
}

fn solve_contact_with(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    speed: Speed,
    opts: &ContactOptions,
    bordered: bool,
) -> Result<ContactSolution> {
    tire.validate()?;
    opts.validate()?;
    match control {
        Control::LoadedRadius(rl) => positive("loaded_radius", rl)?,
        Control::Load(fz) => positive("load", fz)?,
    }
    let free = tire.free_radius();
    if let RollingRadius::Given(re) = rolling {
        positive("effective_radius", re)?;
        if re >= free {
            return Err(Error::invalid(
                "effective_radius",
                re,
                format!("0 < effective_radius < R + h0 = {free} m (the free radius)"),
            ));
        }
    }
    if let Control::LoadedRadius(rl) = control
        && rl >= free
    {
        return Err(Error::LiftOff {
            name: "loaded_radius".into(),
            value: rl,
            allowed: format!("< R + h0 = {free} m"),
        });
    }
    let (mut omega, v_lin) = match speed {
        Speed::Omega(w) => {
            if !(w.is_finite() && w >= 0.0) {
                return Err(Error::invalid("omega", w, "finite and >= 0 rad/s"));
            }
            (w, None)
        }
        Speed::Linear(v) => {
            finite("speed", v)?;
            positive("speed", v)?;
            (v / tire.r, Some(v))
        }
    };
    if bordered
        && let Some(sol) =
            super::bordered::solve_contact_bordered(tire, control, rolling, omega, v_lin, opts)?
    {
        return Ok(sol);
    }
    let mut driver = Driver {
        tire,
        opts,
        shift: TipShift::ZERO,
        total_iterations: 0,
        last_iterations: 0,
        last_residual: 0.0,
    };
    let mut prepared = Prepared::new(tire, omega, 0, opts)?;
    let mut state = ContactState::undeformed(prepared.grid.len);
    let mut re_guess = match control {
        Control::LoadedRadius(rl) => rl,
        Control::Load(_) => free,
    };
    let mut result;
    let mut speed_iter = 0;
    loop {
        let problem = prepared.problem(tire.r);
        result = run_control(
            &mut driver,
            &problem,
            control,
            rolling,
            re_guess,
            &mut state,
        );
        let (road, _) = result.as_ref().map_err(Clone::clone)?;
        re_guess = road.effective_radius;
        let Some(v) = v_lin else { break };
        let new_omega = v / road.effective_radius;
        speed_iter += 1;
        if (new_omega - omega).abs() <= 1e-12 * omega {
            break;
        }
        if speed_iter > 30 {
            return Err(Error::NoConvergence {
                what: "speed fixed point omega = V / R_e".into(),
                iterations: speed_iter,
                residual: (new_omega - omega).abs(),
            });
        }
        omega = new_omega;
        prepared.set_speed(tire, omega, 0, opts.n_max)?;
    }
    let (road, rl) = result?;
    let problem = prepared.problem(tire.r);
    Ok(assemble(
        &problem,
        &road,
        &state,
        prepared.kernel.omega,
        rl,
        tire,
        &driver,
    ))
}

fn run_control(
    driver: &mut Driver,
    problem: &ContactProblem,
    control: Control,
    rolling: RollingRadius,
    re_guess: f64,
    state: &mut ContactState,
) -> Result<(Road, f64)> {
    match control {
        Control::LoadedRadius(rl) => driver
            .at_radius(problem, rl, rolling, re_guess, state)
            .map(|road| (road, rl))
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
    let mut driver = Driver {
        tire,
        opts,
        shift,
        total_iterations: 0,
        last_iterations: 0,
        last_residual: 0.0,
    };
    let problem = prepared.problem(tire.r);
    let re_guess = match (rolling, control) {
        (RollingRadius::Given(re), _) => re,
        (RollingRadius::Solve, Control::LoadedRadius(rl)) => rl,
        (RollingRadius::Solve, Control::Load(_)) => tire.free_radius(),
    };
    let (road, rl) = run_control(&mut driver, &problem, control, rolling, re_guess, state)?;
    Ok(assemble(
        &problem,
        &road,
        state,
        prepared.kernel.omega,
        rl,
        tire,
        &driver,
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
) -> Result<(Road, f64)> {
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
    let mut best: Option<(Road, f64, ContactState, f64)> = None;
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
                let fz = fz_of(problem, &road, &trial);
                re_guess = road.effective_radius;
                *state = trial.clone();
                let err = fz - load;
                if err.abs() <= 1e-10 * load {
                    return Ok((road, rl));
                }
                if best.as_ref().is_none_or(|b| (b.3 - load).abs() > err.abs()) {
                    best = Some((road, rl, trial, fz));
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
        residual: best.map_or(load, |b| (b.3 - load).abs()),
    })
}

/// The [`ContactSolution`] of a converged state: road distance, R_e and tip shift from
/// `road`; `total` and `last` the Newton iterations over all solves and of the last.
pub(crate) fn solution_of(
    problem: &ContactProblem,
    road: &Road,
    state: &ContactState,
    omega: f64,
    tire: &Tire,
    total: usize,
    last: usize,
) -> ContactSolution {
    let opts = ContactOptions::default();
    let driver = Driver {
        tire,
        opts: &opts,
        shift: road.shift,
        total_iterations: total,
        last_iterations: last,
        last_residual: problem.residual(road, state),
    };
    assemble(problem, road, state, omega, road.distance, tire, &driver)
}

fn assemble(
    problem: &ContactProblem,
    road: &Road,
    state: &ContactState,
    omega: f64,
    rl: f64,
    tire: &Tire,
    driver: &Driver,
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
        loaded_radius: rl,
        effective_radius: road.effective_radius,
        deflection: tire.free_radius() - rl,
        contact_length: 0.0,
        phi_entry: 0.0,
        phi_exit: 0.0,
        entry_shear: 0.0,
        iterations: driver.last_iterations,
        total_iterations: driver.total_iterations,
        residual: driver.last_residual,
    };
    let (mut fx_model, mut fz, mut my) = (0.0, 0.0, 0.0);
    for j in 0..n {
        let u = &state.u[j];
        let f = problem.forces(road, j, u);
        s.u_s[j] = f.u_s;
        s.v_s[j] = f.v_s;
        if !state.active[j] {
            continue;
        }
        s.f_n[j] = f.f_n;
        s.f_t[j] = f.f_t;
        let r = node_resultant(problem.grid.phi(j), tire.r, u, &f);
        s.line_load[j] = r[1] / ds;
        fx_model += r[0];
        fz += r[1];
        my += r[2];
    }
    s.fz = fz;
    s.fx = -fx_model;
    s.my = my;
    if let Some((pe, ve, px)) = problem.edges(road, state) {
        s.phi_entry = pe;
        s.phi_exit = px;
        s.entry_shear = ve;
        s.contact_length = road.effective_radius * (px - pe).abs();
    }
    s
}
