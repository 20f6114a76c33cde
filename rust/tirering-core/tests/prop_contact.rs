//! Properties of the static contact (SPEC §4, §10), checked on random problems:
//! load control meets its load, the force grows monotonically as the road comes
//! closer, forward and reverse are mirror images, and the band chord solver of the
//! time loop agrees with the standalone Newton solve on the same state — also after
//! a long run of warm-started steps (the f32 inverse Jacobian must not drift).

use approx::relative_eq;
use nalgebra::Vector3;
use proptest::prelude::*;
use tirering_core::Tire;
use tirering_core::contact::newton::DISPUTED_GAP;
use tirering_core::contact::{
    BandSolver, ContactOptions, ContactState, Control, Method, Road, RollingRadius, Speed,
    node_resultant, solve_contact,
};
use tirering_core::machine::{Direction, Machine};
use tirering_core::rolling::Setup;

/// LSU drum (SPEC §10) or the flat road.
fn machine(drum: bool, reverse: bool) -> Machine {
    Machine {
        drum_radius: drum.then_some(0.4267),
        direction: if reverse {
            Direction::Reverse
        } else {
            Direction::Forward
        },
        steer: 0.0,
        camber: 0.0,
    }
}

fn options(drum: bool, reverse: bool) -> ContactOptions {
    ContactOptions {
        machine: machine(drum, reverse),
        ..ContactOptions::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Load control returns the load it was asked for (to the solver tolerance), on
    /// any machine, in either direction, at rest or at speed.
    #[test]
    fn load_control_meets_the_load(
        load in 500.0..8000.0_f64,
        kmh in prop_oneof![Just(0.0), 1.0..180.0_f64],
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        let tire = Tire::paper_205_55r16();
        let c = solve_contact(
            &tire,
            Control::Load(load),
            RollingRadius::Solve,
            // a travel speed of 0 has no spin to solve for: the tire at rest
            if kmh > 0.0 { Speed::Linear(kmh / 3.6) } else { Speed::Omega(0.0) },
            &options(drum, reverse),
        ).unwrap();
        prop_assert!(relative_eq!(c.fz, load, max_relative = 1e-8), "fz {} vs {load}", c.fz);
        prop_assert!(c.deflection > 0.0 && c.deflection < tire.h0 + tire.r);
        // the contact sits inside the window with its leading edge on the entry side
        let (entry, exit) = (c.phi_entry, c.phi_exit);
        prop_assert!(entry.is_finite() && exit.is_finite());
        let leading_first = if reverse { entry > exit } else { entry < exit };
        prop_assert!(leading_first, "entry {entry} exit {exit}");
    }

    /// The vertical force grows strictly as the road comes closer (smaller loaded
    /// radius), at a fixed rolling radius rule and spin.
    #[test]
    fn force_is_monotone_in_road_distance(
        d1 in 0.004..0.03_f64,
        step in 1e-5..4e-3_f64,
        omega in 0.0..120.0_f64,
        drum in any::<bool>(),
    ) {
        let tire = Tire::paper_205_55r16();
        let opts = options(drum, false);
        let fz = |deflection: f64| {
            solve_contact(
                &tire,
                Control::LoadedRadius(tire.free_radius() - deflection),
                RollingRadius::Solve,
                Speed::Omega(omega),
                &opts,
            )
            .unwrap()
            .fz
        };
        let (f1, f2) = (fz(d1), fz(d1 + step));
        prop_assert!(f1 > 0.0 && f2 > f1, "fz({d1}) = {f1}, fz({}) = {f2}", d1 + step);
    }

    /// SPEC §10: the reverse contact is the mirror image of the forward one: Fz, the
    /// deflection, R_e and the contact length equal; Fx, My and the entry angle of
    /// flipped sign; the line load mirrored node by node.
    #[test]
    fn reverse_contact_is_the_mirror_image(
        load in 1000.0..7000.0_f64,
        omega in 0.0..150.0_f64,
        drum in any::<bool>(),
    ) {
        let tire = Tire::paper_205_55r16();
        let solve = |reverse: bool| {
            solve_contact(
                &tire,
                Control::Load(load),
                RollingRadius::Solve,
                Speed::Omega(omega),
                &options(drum, reverse),
            )
            .unwrap()
        };
        let (fwd, rev) = (solve(false), solve(true));
        let tol = 1e-9;
        prop_assert!(relative_eq!(rev.fz, fwd.fz, max_relative = tol));
        prop_assert!(relative_eq!(rev.fx, -fwd.fx, max_relative = tol, epsilon = 1e-9));
        prop_assert!(relative_eq!(rev.my, -fwd.my, max_relative = tol, epsilon = 1e-9));
        prop_assert!(relative_eq!(rev.deflection, fwd.deflection, max_relative = tol));
        prop_assert!(relative_eq!(rev.effective_radius, fwd.effective_radius, max_relative = tol));
        prop_assert!(relative_eq!(rev.contact_length, fwd.contact_length, max_relative = tol));
        prop_assert!(relative_eq!(rev.phi_entry, -fwd.phi_entry, max_relative = tol));
        let scale = fwd.line_load.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        prop_assert!(scale > 0.0);
        for (a, b) in rev.line_load.iter().zip(fwd.line_load.iter().rev()) {
            prop_assert!((a - b).abs() <= tol * scale, "{a} vs {b}");
        }
        if omega > 0.0 {
            // rolling resistance, in the machine's axes: Fx > 0 in reverse
            prop_assert!(fwd.fx < 0.0 && rev.fx > 0.0);
        }
    }
}

/// Contact force on the belt (model axes) of a Newton solve from `state` on `road`,
/// and its iterations.
fn newton_force(setup: &Setup, road: &Road, state: &mut ContactState) -> (Vector3<f64>, usize) {
    let problem = setup.prepared.problem(setup.tire.r);
    let opts = &setup.options;
    let report = problem
        .solve(road, state, Method::Newton, opts.tol, opts.max_iterations)
        .unwrap();
    let force = (0..problem.grid.len)
        .filter(|&j| state.active[j])
        .map(|j| {
            let f = problem.forces(road, j, &state.u[j]);
            node_resultant(problem.grid.phi(j), problem.radius, &state.u[j], &f)
        })
        .sum();
    (force, report.iterations)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4))]

    /// The band chord solver (f32 inverse Jacobian, warm-started by extrapolation, the
    /// band moving with the contact) gives a solution of the standalone problem: along
    /// a random belt path of a few hundred steps, the Newton solve started from the
    /// band's state keeps its active set, converges at once and gives the band's force
    /// (no drift of the f32 factors, however long the run).
    ///
    /// A trailing-edge node can be left by the cycle guard in the set its gap
    /// disputes (by nanometres to microns); Newton, whose start set follows the gaps, then cycles
    /// for a few iterations back to the band's set (measured: 6 iterations, forces
    /// equal to 3e-10).
    ///
    /// (Newton may also find a second solution: a trailing-edge node can be bistable,
    /// in or out of contact with both states consistent — measured 18 N of Fx apart
    /// with 0.7 mm of x_b on the LSU drum in reverse. From the band's own state that
    /// happens only for a node within `DISPUTED_GAP` of the road, and then the sets
    /// are compared, not the forces: measured 14 N of Fx apart at 2.45 kN, 59 km/h on
    /// the drum.)
    #[test]
    fn band_solver_equals_newton_on_the_same_state(
        kmh in 20.0..150.0_f64,
        load in 2000.0..6000.0_f64,
        amplitude in (1e-5..8e-4_f64, 1e-6..2e-4_f64, 1e-5..2e-3_f64),
        steps in 100usize..400,
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        band_matches_newton(kmh, load, amplitude, steps, drum, reverse)?;
    }
}

/// The check of `band_solver_equals_newton_on_the_same_state` on one belt path.
fn band_matches_newton(
    kmh: f64,
    load: f64,
    amplitude: (f64, f64, f64),
    steps: usize,
    drum: bool,
    reverse: bool,
) -> Result<(), TestCaseError> {
    let tire = Tire::paper_205_55r16();
    let setup = Setup::new(&tire, load, kmh / 3.6, &options(drum, reverse)).unwrap();
    let road_at = |q: &Vector3<f64>| {
        Road::at_belt(
            setup.loaded_radius,
            setup.effective_radius,
            q,
            tire.r,
            setup.prepared.machine.drum_radius,
        )
    };
    let problem = setup.prepared.problem(tire.r);
    let mut band = BandSolver::new(&problem, &road_at(&setup.q0), &setup.state).unwrap();
    let (ax, az, at) = amplitude;
    for i in 0..=steps {
        let s = i as f64 / steps as f64;
        let w = std::f64::consts::TAU * s;
        // the belt moving about its static state: x_b, z_b (m), theta_b (rad)
        let q =
            setup.q0 + Vector3::new(ax * (3.0 * w).sin(), az * w.sin() * (2.0 * w).cos(), at * s);
        let road = road_at(&q);
        let fb = band
            .solve(
                &problem,
                &road,
                setup.options.tol,
                setup.options.max_iterations,
            )
            .unwrap();
        if i % 25 == 0 || i == steps {
            let mut state = band.state(&problem);
            let band_set = state.active.clone();
            let gaps: Vec<f64> = (0..problem.grid.len)
                .map(|j| problem.gap(&road, j, &state.u[j]))
                .collect();
            // an edge node within DISPUTED_GAP of the road: one the cycle guard left in
            // the set its gap disputes (neither state consistent), or one of a bistable
            // pair (both consistent)
            let marginal = |j: usize| {
                j > 0
                    && j + 1 < band_set.len()
                    && band_set[j - 1] != band_set[j + 1]
                    && gaps[j].abs() < DISPUTED_GAP
            };
            // nodes the contact condition would put in the other set at the band's iterate
            let disputed: Vec<usize> = (0..problem.grid.len)
                .filter(|&j| (gaps[j] < 0.0) != band_set[j])
                .collect();
            for &j in &disputed {
                prop_assert!(marginal(j), "step {i} node {j}: gap {:e}", gaps[j]);
            }
            let (fnewton, iterations) = newton_force(&setup, &road, &mut state);
            // Newton keeps the band's set but for marginal nodes
            let moved: Vec<usize> = (0..problem.grid.len)
                .filter(|&j| state.active[j] != band_set[j])
                .collect();
            for &j in &moved {
                prop_assert!(
                    marginal(j),
                    "step {i}: Newton moved node {j} (gap {:e})",
                    gaps[j]
                );
            }
            // from the band's own set Newton converges at once; from a disputed
            // node's other state it cycles back to the band's set
            prop_assert!(
                iterations <= 2 || !disputed.is_empty() || !moved.is_empty(),
                "step {i}: {iterations} Newton iterations"
            );
            let scale = fnewton[1].abs();
            prop_assert!(scale > 0.5 * load);
            if !moved.is_empty() {
                // a bistable trailing-edge node: Newton took the other branch, whose
                // stuck tip carries its own shear (measured 14 N of Fx at 2.45 kN on
                // the drum); the band follows the branch it is on
                continue;
            }
            for c in 0..3 {
                let lever = if c == 2 { tire.r } else { 1.0 };
                prop_assert!(
                    (fb[c] - fnewton[c]).abs() <= 1e-7 * scale * lever,
                    "step {i} component {c}: band {} vs Newton {}",
                    fb[c],
                    fnewton[c]
                );
            }
        }
    }
    Ok(())
}

/// The case proptest found with a disputed trailing-edge node: at step 150 node 90 is
/// clear in the band's set with a 62 nm penetration, and Newton from the gaps' set
/// cycles for 6 iterations back to it.
#[test]
fn band_state_with_a_disputed_edge_node_is_a_newton_solution() {
    band_matches_newton(
        139.216,
        3500.37,
        (6.66e-4, 3.94e-5, 1.735e-3),
        265,
        false,
        false,
    )
    .unwrap();
}
