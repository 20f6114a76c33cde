//! The speed fixed point `omega = V / R_e`: the spin of the kernel and the effective
//! rolling radius of the contact solved at it agree. Every driver runs it: the
//! bordered solve of a contact at a travel speed and of the coupled static state, its
//! coarse start, and the nested drivers.

use super::super::ContactOptions;
use super::super::bordered::Free;
use super::super::newton::{ContactProblem, ContactState};
use super::super::prepared::Prepared;
use super::super::tread::Road;
use crate::error::Result;
use crate::params::Tire;

/// One round of the fixed point: what a solve at the current spin gave.
pub(super) enum Round {
    /// Converged, with this effective rolling radius R_e (m).
    Solved(f64),
    /// The solve moved something else (the drum's split of the belt slip): solve again
    /// at the same spin.
    Again,
    /// The solve failed (the caller knows why).
    Failed,
}

/// How the fixed point ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Settled {
    /// omega changed by at most 1e-12 of itself in the last round.
    Converged,
    /// A solve failed.
    Failed,
    /// Not settled within the rounds allowed: the rounds and the last change of omega.
    Exhausted { rounds: usize, change: f64 },
}

/// How the next spin is chosen from the last.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Step {
    /// `omega <- V / R_e`: linear convergence.
    Plain,
    /// A secant on the residual `V / R_e - omega` once two spins are known (R_e depends
    /// on omega only weakly and smoothly: superlinear), the plain step where the
    /// secant is not usable.
    Secant,
}

/// Solve at the spin of `prepared`'s kernel by `solve`, then, for a travel speed
/// `speed` (m/s), rebuild the kernel (modes `n_min..=n_max`) for the spin the solve's
/// R_e gives and solve again, warm, until omega changes by at most 1e-12 of itself;
/// at most `rounds` solves. Without a travel speed (the spin is given) one solve.
#[allow(clippy::too_many_arguments)]
pub(super) fn speed_fixed_point(
    prepared: &mut Prepared,
    tire: &Tire,
    speed: Option<f64>,
    n_min: usize,
    n_max: usize,
    rounds: usize,
    step: Step,
    mut solve: impl FnMut(&Prepared) -> Result<Round>,
) -> Result<Settled> {
    let mut omega = prepared.kernel.omega.abs();
    // the previous spin and its fixed-point residual V / R_e - omega, for the secant
    let mut previous: Option<(f64, f64)> = None;
    let mut change = f64::INFINITY;
    for round in 1..=rounds {
        let effective_radius = match solve(prepared)? {
            Round::Solved(re) => re,
            Round::Again => continue,
            Round::Failed => return Ok(Settled::Failed),
        };
        let Some(v) = speed else {
            return Ok(Settled::Converged);
        };
        let new_omega = v / effective_radius;
        let residual = new_omega - omega;
        change = residual.abs();
        if change <= 1e-12 * omega {
            return Ok(Settled::Converged);
        }
        if round == rounds {
            break;
        }
        let secant = previous
            .filter(|_| step == Step::Secant)
            .filter(|&(w0, r0)| r0 != residual && w0 != omega)
            .map(|(w0, r0)| omega - residual * (omega - w0) / (residual - r0))
            .filter(|w| w.is_finite() && *w > 0.0 && (w - new_omega).abs() <= residual.abs());
        previous = Some((omega, residual));
        omega = secant.unwrap_or(new_omega);
        prepared.set_speed(tire, omega, n_min, n_max)?;
    }
    Ok(Settled::Exhausted { rounds, change })
}

/// Bordered solves ([`ContactProblem::solve_bordered`], globals `free`) through the
/// speed fixed point, warm-started with the factorisation kept (chord steps) while
/// the active set holds; `adjust` may move the road after a solve (the drum's split of
/// the belt slip) and asks for another solve at the same spin by returning true. On
/// success `road` and `state` hold the solution and the Newton iterations
/// `(in all, of the last solve)` are returned; `None` when a solve did not converge
/// cleanly or the fixed point did not settle in `rounds` solves (the nested drivers
/// then solve and name the failure).
#[allow(clippy::too_many_arguments)]
pub(super) fn bordered_at_speed(
    prepared: &mut Prepared,
    tire: &Tire,
    speed: Option<f64>,
    n_min: usize,
    opts: &ContactOptions,
    road: &mut Road,
    state: &mut ContactState,
    free: Free,
    rounds: usize,
    mut adjust: impl FnMut(&ContactProblem, &mut Road, &ContactState) -> bool,
) -> Result<Option<(usize, usize)>> {
    let (mut total, mut last) = (0, 0);
    let mut cache = None;
    let settled = speed_fixed_point(
        prepared,
        tire,
        speed,
        n_min,
        opts.n_max,
        rounds,
        Step::Secant,
        |prepared| {
            let problem = prepared.problem(tire.r);
            let Ok(report) = problem.solve_bordered(
                road,
                state,
                free,
                opts.tol,
                opts.max_iterations,
                &mut cache,
            ) else {
                return Ok(Round::Failed);
            };
            total += report.iterations;
            last = report.iterations;
            if adjust(&problem, road, state) {
                return Ok(Round::Again);
            }
            Ok(Round::Solved(road.effective_radius))
        },
    )?;
    Ok((settled == Settled::Converged).then_some((total, last)))
}
