//! The drivers around contact solves, the one way into the contact for every caller:
//! load control (the road distance whose Fz matches the load), the R_e rule (zero
//! shear at the leading edge), the belt on its rim springs, and the speed fixed point
//! omega = V / R_e around them (`speed.rs`).
//!
//! Each solve is first tried as one bordered Newton system per spin speed
//! ([`super::bordered`]), started from a coarser grid (`start.rs`); should that not
//! converge cleanly the nested drivers (`nested.rs`) solve and name any failure. Data
//! flows one way: this module calls the solvers (newton, bordered) and assembles the
//! [`ContactSolution`]; nothing below it calls back.

mod nested;
mod speed;
mod start;

pub use nested::solve_prepared;

use super::bordered::{Free, Sensitivities};
use super::newton::{ContactProblem, ContactState};
use super::prepared::Prepared;
use super::solution::{ContactSolution, Iterations};
use super::tread::{Road, TipShift};
use super::{ContactOptions, Method};
use crate::error::{Error, Result, finite, positive};
use crate::params::Tire;
use speed::bordered_at_speed;
use start::prepare_started;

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

/// Solve the standalone ring's contact (rim fixed, modes n >= 0) with the road or drum
/// of `opts.machine`, turning in its direction (SPEC §4, §10), for the given load or
/// loaded radius, rolling radius rule and speed (a magnitude; the direction gives the sign).
///
/// Newton (the default method) solves load control and the R_e rule as one bordered
/// system ([`super::bordered`]) per spin speed, through the speed fixed point; should
/// that not converge cleanly the nested drivers solve and name any failure.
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
/// solve: the fallback of the bordered solve and the reference it is tested against
/// (a test oracle: built with the `test-oracles` feature).
#[cfg(feature = "test-oracles")]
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
    let (omega, v_lin) = match speed {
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
        && let Some(sol) = solve_contact_bordered(tire, control, rolling, omega, v_lin, opts)?
    {
        return Ok(sol);
    }
    nested::solve_contact(tire, control, rolling, omega, v_lin, opts)
}

/// The fast path of [`solve_contact`]: one bordered Newton system (loaded radius
/// and R_e as unknowns beside the contact forces) per spin speed, warm-started (with
/// its factorisation kept) through the speed fixed point. `Ok(None)` when it does not
/// converge cleanly (no contact, the window edge, bottoming out, no convergence): the
/// nested drivers then solve and name the failure.
fn solve_contact_bordered(
    tire: &Tire,
    control: Control,
    rolling: RollingRadius,
    omega: f64,
    v_lin: Option<f64>,
    opts: &ContactOptions,
) -> Result<Option<ContactSolution>> {
    let free_radius = tire.free_radius();
    let distance = match control {
        Control::LoadedRadius(rl) => rl,
        Control::Load(load) => free_radius - load / point_stiffness(tire, omega, 0, opts)?,
    };
    let mut road = Road::new(
        distance,
        match rolling {
            RollingRadius::Given(re) => re,
            RollingRadius::Solve => free_radius - (free_radius - distance) / 3.0,
        },
        opts.machine.drum_radius,
    );
    let free = Free {
        load: match control {
            Control::Load(load) => Some(load),
            Control::LoadedRadius(_) => None,
        },
        rolling_radius: rolling == RollingRadius::Solve,
        belt: None,
    };
    let (mut prepared, mut state) = prepare_started(tire, omega, 0, opts, v_lin, &mut road, free)?;
    let Some((total, last)) = bordered_at_speed(
        &mut prepared,
        tire,
        v_lin,
        0,
        opts,
        &mut road,
        &mut state,
        free,
        31,
        |_, _, _| false,
    )?
    else {
        return Ok(None);
    };
    Ok(clean_solution(&prepared, &road, &state, tire, total, last))
}

/// The solution of a converged bordered solve (`total` and `last` its Newton
/// iterations in all and of the last solve), or `None` when the contact bottoms out or
/// reaches the window edge (the nested drivers then name it).
fn clean_solution(
    prepared: &Prepared,
    road: &Road,
    state: &ContactState,
    tire: &Tire,
    total: usize,
    last: usize,
) -> Option<ContactSolution> {
    let problem = prepared.problem(tire.r);
    if !problem.is_clean(road, state) {
        return None;
    }
    let work = Iterations {
        total,
        last,
        residual: problem.residual(road, state),
    };
    let omega = prepared.kernel.omega;
    Some(ContactSolution::of(
        &problem, road, state, omega, tire, work,
    ))
}

/// The point-load radial stiffness of the ring, `R / T_uu(0)` (N/m), for the first
/// guess of the deflection (as the nested load control starts).
fn point_stiffness(tire: &Tire, omega: f64, n_min: usize, opts: &ContactOptions) -> Result<f64> {
    opts.machine.validate(tire, opts.window)?;
    let signed = opts.machine.direction.sign() * omega;
    Ok(tire.r / crate::flexibility::modal_block(tire, signed, 0.0, n_min, opts.n_max)?[(0, 0)])
}

/// The coupled static contact of the belt on its rim springs: the contact of the
/// uniform tire at the nominal load, R_e by the unsheared entry, the belt slip with the
/// belt in equilibrium on its springs, at omega = V / R_e (SPEC §5), on the n >= 2
/// kernel (the rigid-ring modes n < 2 are the belt's own motion).
#[derive(Debug, Clone)]
pub struct CoupledContact {
    /// Grid, n >= 2 kernel at the final spin and uniform tread.
    pub prepared: Prepared,
    /// The converged contact state.
    pub state: ContactState,
    /// Its solution; the road distance is the spindle height plus z_b.
    pub solution: ContactSolution,
    /// Its implicit sensitivities (the bordered path); `None` from the nested drivers.
    pub sensitivities: Option<Sensitivities>,
}

/// Solve the [`CoupledContact`] for `load` (N) at travel speed `speed` (m/s, the drum
/// surface speed on a drum) on the machine of `opts` (inputs validated by the caller).
///
/// With Newton (the default method): road distance, R_e and the belt slip solved
/// together with the contact as one bordered system per spin speed, with its
/// sensitivities; should that not converge cleanly, the nested drivers solve and name
/// any failure.
pub fn solve_coupled_static(
    tire: &Tire,
    load: f64,
    speed: f64,
    opts: &ContactOptions,
) -> Result<CoupledContact> {
    if opts.method == Method::Newton
        && let Some(coupled) = coupled_static_bordered(tire, load, speed, opts)?
    {
        return Ok(coupled);
    }
    nested::solve_coupled_static(tire, load, speed, opts)
}

/// [`solve_coupled_static`] by the nested drivers alone (load control with the R_e
/// rule inside a secant on the belt slip inside the speed fixed point): the fallback
/// of the bordered solve and its test reference (a test oracle: built with the
/// `test-oracles` feature).
#[cfg(feature = "test-oracles")]
pub fn solve_coupled_static_nested(
    tire: &Tire,
    load: f64,
    speed: f64,
    opts: &ContactOptions,
) -> Result<CoupledContact> {
    nested::solve_coupled_static(tire, load, speed, opts)
}

/// The fast path of [`solve_coupled_static`]; `Ok(None)` when it does not converge
/// cleanly.
fn coupled_static_bordered(
    tire: &Tire,
    load: f64,
    speed: f64,
    opts: &ContactOptions,
) -> Result<Option<CoupledContact>> {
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
        let x_b = problem.resultant(road, state)[0] / tire.k_bx;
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
    let Some((total, last)) = bordered_at_speed(
        &mut prepared,
        tire,
        Some(speed),
        2,
        opts,
        &mut road,
        &mut state,
        free,
        61,
        split_on_drum,
    )?
    else {
        return Ok(None);
    };
    let Some(solution) = clean_solution(&prepared, &road, &state, tire, total, last) else {
        return Ok(None);
    };
    let Some(sensitivities) = prepared.problem(tire.r).sensitivities(&road, &state) else {
        return Ok(None);
    };
    Ok(Some(CoupledContact {
        prepared,
        state,
        solution,
        sensitivities: Some(sensitivities),
    }))
}
