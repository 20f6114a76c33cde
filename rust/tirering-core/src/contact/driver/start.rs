//! The start of a bordered solve from a coarser grid: the same problem solved on a
//! grid about [`COARSENING`] times coarser (itself started the same way), its nodal
//! forces carried over to the fine grid. From the undeformed ring every node the road
//! reaches is active at first (about twice the final contact), and the first
//! factorisations, by far the largest, are spent shrinking it; from the coarse solution
//! the fine solve starts next to its active set.

use nalgebra::Vector3;

use super::super::ContactOptions;
use super::super::bordered::Free;
use super::super::newton::ContactState;
use super::super::prepared::Prepared;
use super::super::tread::{Road, Tread};
use super::speed::bordered_at_speed;
use crate::error::Result;
use crate::flexibility::{Grid, Kernel};
use crate::params::Tire;

/// The prepared problem (`n_min..=n_max` modes) and the start of its bordered solve:
/// the spin `omega` (rad/s), or with a travel speed `speed` (m/s) the spin of the
/// coarse start's speed fixed point, so that the fine kernel is built once for the
/// spin it will start from; `road` (the guess) receives the coarse solution's road.
/// Without a coarse start (see [`coarse_solution`]) the undeformed ring.
#[allow(clippy::too_many_arguments)]
pub(crate) fn prepare_started(
    tire: &Tire,
    omega: f64,
    n_min: usize,
    opts: &ContactOptions,
    speed: Option<f64>,
    road: &mut Road,
    free: Free,
) -> Result<(Prepared, ContactState)> {
    let (grid, tread) = Prepared::layout(tire, opts)?;
    let signed = opts.machine.direction.sign() * omega;
    let coarse = coarse_solution(tire, &grid, &tread, opts, signed, n_min, speed, road, free)?;
    let omega = match (&coarse, speed) {
        (Some((c, _, _)), Some(_)) => c.kernel.omega.abs(),
        _ => omega,
    };
    let prepared = Prepared::with_layout(tire, omega, n_min, opts, grid, tread)?;
    let state = match coarse {
        Some((c, start, state)) => {
            *road = start;
            carry_over(&c, &start, &state, &prepared, tire)
        }
        None => ContactState::undeformed(prepared.grid.len),
    };
    Ok((prepared, state))
}

/// Arc length between nodes (m) that the coarse start aims at: about a sixth of a
/// small car tire's contact length, so that even a light load puts several nodes in
/// contact.
const COARSE_SPACING: f64 = 8e-3;

/// Largest coarsening of one level of the coarse start (a finer grid is started from
/// a start that is itself started coarser).
const COARSENING: usize = 4;

/// The bordered problem of the grid `fine` and tread `tread` (road guess `road`,
/// globals `free`, spin `omega` signed) solved on a grid about [`COARSENING`] times
/// coarser — itself started the same way — with the speed fixed point run there when
/// the travel speed `speed` is given (m/s): the start of the fine solve
/// ([`carry_over`]). From the undeformed ring every node the road reaches is active at
/// first (about twice the final contact), and the first factorisations, by far the
/// largest, are spent shrinking it; from the coarse solution the fine solve starts
/// next to its active set.
///
/// Returns the coarse problem, road (distance, R_e, tip shift) and state; `None` when
/// the grid is already coarse or the coarse solve does not converge cleanly (the fine
/// solve then starts from the undeformed ring).
#[allow(clippy::too_many_arguments)]
fn coarse_solution(
    tire: &Tire,
    fine: &Grid,
    tread: &Tread,
    opts: &ContactOptions,
    omega: f64,
    n_min: usize,
    speed: Option<f64>,
    road: &Road,
    free: Free,
) -> Result<Option<(Prepared, Road, ContactState)>> {
    let intervals = fine.len - 1;
    let factor = ((COARSE_SPACING / (tire.r * fine.dphi)) as usize).min(COARSENING);
    let coarse_intervals = intervals.div_ceil(factor.max(1));
    if factor < 2 || coarse_intervals < 8 {
        return Ok(None);
    }
    let grid = Grid {
        phi0: fine.phi0,
        dphi: fine.dphi * intervals as f64 / coarse_intervals as f64,
        len: coarse_intervals + 1,
    };
    // the tread of the nearest fine node, its springs for the coarse spacing
    let scale = grid.dphi / fine.dphi;
    let nearest: Vec<usize> = (0..grid.len)
        .map(|i| (((grid.phi(i) - fine.phi0) / fine.dphi).round() as usize).min(intervals))
        .collect();
    let coarse_tread = Tread {
        h_local: nearest.iter().map(|&j| tread.h_local[j]).collect(),
        k_n: nearest.iter().map(|&j| tread.k_n[j] * scale).collect(),
        k_t: nearest.iter().map(|&j| tread.k_t[j] * scale).collect(),
        moment: tread.moment,
        softening: tread.softening,
    };
    let start = coarse_solution(
        tire,
        &grid,
        &coarse_tread,
        opts,
        omega,
        n_min,
        speed,
        road,
        free,
    )?;
    let spin = match (&start, speed) {
        (Some((c, _, _)), Some(_)) => c.kernel.omega,
        _ => omega,
    };
    let kernel = Kernel::build(tire, spin, &grid, n_min, opts.n_max)?;
    let mut coarse = Prepared {
        grid,
        kernel,
        tread: coarse_tread,
        machine: opts.machine,
    };
    let (mut road, mut state) = match start {
        Some((c, start, state)) => {
            let state = carry_over(&c, &start, &state, &coarse, tire);
            (start, state)
        }
        None => (*road, ContactState::undeformed(coarse.grid.len)),
    };
    let solved = bordered_at_speed(
        &mut coarse,
        tire,
        speed,
        n_min,
        opts,
        &mut road,
        &mut state,
        free,
        31,
        |_, _, _| false,
    )?
    .is_some();
    if !solved || !coarse.problem(tire.r).is_clean(&road, &state) {
        return Ok(None);
    }
    Ok(Some((coarse, road, state)))
}

/// The start on `fine` of the converged contact `state` on the coarser `coarse` (road
/// `road`): its nodal forces as a force density per radian, linear between the coarse
/// nodes, lumped at the fine nodes, and `U = T Q` there.
fn carry_over(
    coarse: &Prepared,
    road: &Road,
    state: &ContactState,
    fine: &Prepared,
    tire: &Tire,
) -> ContactState {
    let problem = coarse.problem(tire.r);
    let density: Vec<Vector3<f64>> = (0..coarse.grid.len)
        .map(|i| {
            if state.active[i] {
                problem.forces(road, i, &state.u[i]).q / coarse.grid.dphi
            } else {
                Vector3::zeros()
            }
        })
        .collect();
    let (mut nodes, mut q) = (Vec::new(), Vec::new());
    for j in 0..fine.grid.len {
        let at = (fine.grid.phi(j) - coarse.grid.phi0) / coarse.grid.dphi;
        let i = (at.floor().max(0.0) as usize).min(coarse.grid.len - 2);
        let t = at - i as f64;
        let value = (density[i] * (1.0 - t) + density[i + 1] * t) * fine.grid.dphi;
        if value != Vector3::zeros() {
            nodes.push(j);
            q.push(value);
        }
    }
    let fine_problem = fine.problem(tire.r);
    let u = fine_problem.displacements(&nodes, &q);
    let active = fine_problem.active_set(road, &u);
    ContactState { u, active }
}
