//! Contact solver properties checked from the core alone (no Python).

use approx::assert_relative_eq;
use tirering_core::Tire;
use tirering_core::contact::{
    ContactOptions, ContactSolution, Control, Method, RollingRadius, Speed, solve_contact,
    solve_contact_nested,
};
use tirering_core::linalg::factorisations;
use tirering_core::setup::Setup;

fn solve(tire: &Tire, control: Control, speed: Speed) -> ContactSolution {
    solve_contact(
        tire,
        control,
        RollingRadius::Solve,
        speed,
        &ContactOptions::default(),
    )
    .unwrap()
}

#[test]
fn load_control_reaches_the_load_and_line_load_sums_to_fz() {
    let t = Tire::paper_205_55r16();
    for load in [2000.0, 4000.0, 6000.0] {
        let s = solve(&t, Control::Load(load), Speed::Omega(0.0));
        assert_relative_eq!(s.fz, load, max_relative = 1e-9);
        let sum: f64 = s.line_load.iter().sum::<f64>() * s.ds;
        assert_relative_eq!(sum, s.fz, max_relative = 1e-12);
        assert!(s.entry_shear.abs() < 1e-12);
    }
}

#[test]
fn undamped_rolling_contact_is_symmetric_and_free_of_fx() {
    let t = Tire {
        c_u: 0.0,
        c_v: 0.0,
        ..Tire::paper_205_55r16()
    };
    let s = solve(&t, Control::Load(4000.0), Speed::Omega(100.0));
    assert!(s.fx.abs() < 1e-8 * s.fz);
    let n = s.line_load.len();
    let peak = s.line_load.iter().cloned().fold(0.0, f64::max);
    for j in 0..n {
        assert!((s.line_load[j] - s.line_load[n - 1 - j]).abs() < 1e-8 * peak);
    }
}

#[test]
fn damping_gives_rolling_resistance() {
    let t = Tire::paper_205_55r16();
    let s = solve(&t, Control::Load(4000.0), Speed::Linear(120.0 / 3.6));
    assert!(s.fx < 0.0, "ISO Fx must oppose rolling: {}", s.fx);
    assert!(
        s.phi_entry + s.phi_exit < 0.0,
        "contact shifts to the leading edge"
    );
    assert_relative_eq!(
        s.omega * s.effective_radius,
        120.0 / 3.6,
        max_relative = 1e-12
    );
}

#[test]
fn newton_from_cold_start_converges_quickly_and_substitution_diverges() {
    let t = Tire::paper_205_55r16();
    let nominal = solve(&t, Control::Load(4000.0), Speed::Omega(0.0));
    let given = RollingRadius::Given(nominal.effective_radius);
    let at = Control::LoadedRadius(nominal.loaded_radius);
    let mut opts = ContactOptions::default();
    let cold = solve_contact(&t, at, given, Speed::Omega(0.0), &opts).unwrap();
    assert!(cold.iterations <= 8, "{} iterations", cold.iterations);
    assert_relative_eq!(cold.fz, nominal.fz, max_relative = 1e-9);
    opts.method = Method::Substitution;
    let err = solve_contact(&t, at, given, Speed::Omega(0.0), &opts).unwrap_err();
    assert!(
        matches!(err, tirering_core::Error::NoConvergence { .. }),
        "{err}"
    );
}

#[test]
fn halving_the_node_spacing_changes_fz_by_less_than_half_a_percent() {
    let t = Tire::paper_205_55r16();
    let nominal = solve(&t, Control::Load(4000.0), Speed::Omega(0.0));
    let fine = ContactOptions {
        node_spacing: 1e-3,
        ..ContactOptions::default()
    };
    let at = Control::LoadedRadius(nominal.loaded_radius);
    let s = solve_contact(&t, at, RollingRadius::Solve, Speed::Omega(0.0), &fine).unwrap();
    assert!(((s.fz - nominal.fz) / nominal.fz).abs() < 5e-3);
}

#[test]
fn bad_inputs_name_their_parameter() {
    let t = Tire::paper_205_55r16();
    let o = ContactOptions::default();
    let rest = Speed::Omega(0.0);
    let e = solve_contact(&t, Control::Load(f64::NAN), RollingRadius::Solve, rest, &o).unwrap_err();
    assert_eq!(e.parameter(), Some("load"));
    let e = solve_contact(
        &t,
        Control::LoadedRadius(0.40),
        RollingRadius::Solve,
        rest,
        &o,
    )
    .unwrap_err();
    assert!(matches!(e, tirering_core::Error::LiftOff { .. }));
    let soft = Tire {
        k_tread_n: 2e5,
        ..t
    };
    let e =
        solve_contact(&soft, Control::Load(4000.0), RollingRadius::Solve, rest, &o).unwrap_err();
    assert!(matches!(e, tirering_core::Error::BottomOut { .. }), "{e}");
}

/// The band solver of the time loop (chord Newton, f32 inverse and f32 `T` for the
/// corrections) against the standalone Newton solve on the same states: along 300
/// steps of a road moving by up to 0.3 mm and a varying belt slip, the forces agree
/// to within what the 1e-10 m tolerance allows through the tread springs under the
/// patch (k'_E times the contact length), and the error does not grow with the
/// steps (the f32 drift claim in `contact/band.rs`).
#[test]
fn band_solver_matches_newton_along_a_moving_road_without_drift() {
    use tirering_core::contact::{BandSolver, ContactProblem, Road, node_resultant};
    use tirering_core::rolling::Setup;
    let t = Tire::paper_205_55r16();
    let setup = Setup::new(&t, 4000.0, 60.0 / 3.6, &ContactOptions::default()).unwrap();
    let problem = ContactProblem {
        kernel: &setup.prepared.kernel,
        grid: &setup.prepared.grid,
        tread: &setup.prepared.tread,
        radius: t.r,
        machine: setup.prepared.machine,
    };
    let road_at = |k: usize| {
        let s = k as f64 / 300.0 * 2.0 * std::f64::consts::PI;
        let q = setup.q0 + nalgebra::Vector3::new(0.05e-3 * (2.0 * s).cos(), 0.3e-3 * s.sin(), 0.0);
        Road::at_belt(setup.loaded_radius, setup.effective_radius, &q, t.r, None)
    };
    let mut band = BandSolver::new(&problem, &road_at(0), &setup.state).unwrap();
    let mut state = setup.state.clone();
    let opts = ContactOptions::default();
    let bound = t.k_tread_n * setup.solution.contact_length * opts.tol;
    let mut errors = Vec::new();
    for k in 1..=300 {
        let road = road_at(k);
        let f_band = band
            .solve(&problem, &road, opts.tol, opts.max_iterations)
            .unwrap();
        problem
            .solve(&road, &mut state, opts.method, 1e-13, 200)
            .unwrap();
        let mut f_newton = nalgebra::Vector3::zeros();
        for j in 0..problem.grid.len {
            if state.active[j] {
                let f = problem.forces(&road, j, &state.u[j]);
                f_newton += node_resultant(problem.grid.phi(j), t.r, &state.u[j], &f);
            }
        }
        let e = (f_band[0] - f_newton[0])
            .abs()
            .max((f_band[1] - f_newton[1]).abs());
        assert!(e.is_finite() && e < bound, "step {k}: {e} N >= {bound} N");
        errors.push(e);
    }
    let early = errors[..100].iter().cloned().fold(0.0, f64::max);
    let late = errors[200..].iter().cloned().fold(0.0, f64::max);
    assert!(
        late <= early.max(bound / 10.0),
        "drift: {early} N early, {late} N late"
    );
}

/// The band keeps `u = T q` over a long run: the time steps of 20 revolutions at
/// 120 km/h (616 per revolution), the belt moving about its static state and a 0.2 mm
/// order-1 run-out passing through the contact with the tread. Its displacements stay
/// within 1e-11 m of `T q` (in f64) for its nodal forces, the force still agrees with
/// the standalone Newton solve from the band's state, and the steps take about one
/// force evaluation each (the predictor's first correction is accepted).
#[test]
fn band_displacements_stay_t_q_over_twenty_revolutions() {
    use tirering_core::contact::{BandSolver, ContactProblem, Road, Tread, node_resultant};
    use tirering_core::rolling::Setup;
    let t = Tire::paper_205_55r16();
    let setup = Setup::new(&t, 4000.0, 120.0 / 3.6, &ContactOptions::default()).unwrap();
    let grid = setup.prepared.grid;
    let per_rev = 616;
    let (revolutions, steps) = (20, 20 * 616);
    let angle = |k: usize| k as f64 / per_rev as f64 * std::f64::consts::TAU;
    let road_at = |k: usize| {
        let s = angle(k);
        let q = setup.q0
            + nalgebra::Vector3::new(
                0.03e-3 * (s + 0.4).sin(),
                0.1e-3 * s.sin() + 0.01e-3 * (2.0 * s).cos(),
                1e-5 * (s - 1.0).cos(),
            );
        Road::at_belt(setup.loaded_radius, setup.effective_radius, &q, t.r, None)
    };
    let mut tread = setup.prepared.tread.clone();
    let mut tread_at = |k: usize| {
        for (j, h) in tread.h_local.iter_mut().enumerate() {
            *h = t.h0 + 0.2e-3 * (grid.phi(j) - angle(k)).cos();
        }
        tread.clone()
    };
    fn problem_with<'a>(setup: &'a Setup, tread: &'a Tread, radius: f64) -> ContactProblem<'a> {
        ContactProblem {
            kernel: &setup.prepared.kernel,
            grid: &setup.prepared.grid,
            tread,
            radius,
            machine: setup.prepared.machine,
        }
    }
    let uniform = problem_with(&setup, &setup.prepared.tread, t.r);
    let mut band = BandSolver::new(&uniform, &road_at(0), &setup.state).unwrap();
    let opts = ContactOptions::default();
    let mut worst = 0.0_f64;
    let mut f_band = nalgebra::Vector3::zeros();
    let mut last_tread = setup.prepared.tread.clone();
    for k in 1..=steps {
        last_tread = tread_at(k);
        let problem = problem_with(&setup, &last_tread, t.r);
        f_band = band
            .solve(&problem, &road_at(k), opts.tol, opts.max_iterations)
            .unwrap();
        if k % 97 == 0 || k > steps - per_rev {
            worst = worst.max(band.consistency(t.r));
        }
    }
    assert!(
        worst.is_finite() && worst < 1e-11,
        "u - T q up to {worst:e} m"
    );
    // the state the band ended in is the standalone problem's solution
    let problem = problem_with(&setup, &last_tread, t.r);
    let road = road_at(steps);
    let mut state = band.state(&problem);
    let band_set = state.active.clone();
    problem
        .solve(&road, &mut state, opts.method, 1e-13, 200)
        .unwrap();
    assert_eq!(state.active, band_set);
    let mut f_newton = nalgebra::Vector3::zeros();
    for j in 0..grid.len {
        if state.active[j] {
            let f = problem.forces(&road, j, &state.u[j]);
            f_newton += node_resultant(grid.phi(j), t.r, &state.u[j], &f);
        }
    }
    let bound = t.k_tread_n * setup.solution.contact_length * opts.tol;
    for c in 0..2 {
        let e = (f_band[c] - f_newton[c]).abs();
        assert!(
            e.is_finite() && e < bound,
            "component {c}: {e} N >= {bound} N"
        );
    }
    let per_step = band.evaluations as f64 / steps as f64;
    assert!(
        per_step < 1.3,
        "{per_step} evaluations per step over {revolutions} revolutions"
    );
}

#[test]
fn coarse_started_solve_equals_the_nested_drivers_on_other_grids() {
    // 1 mm: two coarser levels (4 mm, 8 mm); 3 mm: one (6 mm); 5 mm: none (the
    // undeformed start)
    let t = Tire::paper_205_55r16();
    for spacing in [1e-3, 3e-3, 5e-3] {
        let opts = ContactOptions {
            node_spacing: spacing,
            ..ContactOptions::default()
        };
        for (load, speed) in [(1500.0, 30.0), (5000.0, 160.0)] {
            let v = Speed::Linear(speed / 3.6);
            let fast = solve_contact(&t, Control::Load(load), RollingRadius::Solve, v, &opts);
            let nested =
                solve_contact_nested(&t, Control::Load(load), RollingRadius::Solve, v, &opts);
            let (fast, nested) = (fast.unwrap(), nested.unwrap());
            assert!((fast.fz - load).abs() < 1e-8 * load, "{spacing} {load}");
            assert!((fast.fx - nested.fx).abs() < 1e-7 * nested.fx.abs() + 1e-6);
            assert!((fast.loaded_radius - nested.loaded_radius).abs() < 1e-11);
            assert!((fast.effective_radius - nested.effective_radius).abs() < 1e-11);
            assert!((fast.contact_length - nested.contact_length).abs() < 1e-10);
            assert_eq!(fast.active, nested.active, "{spacing} {load}");
        }
    }
}

#[test]
fn solves_factorise_about_once_at_the_size_of_the_final_contact() {
    // From the undeformed ring the first factorisations are of every node the road
    // reaches (~twice the contact) while the active set shrinks: at 4 kN, 120 km/h
    // 311, 233, 188 and 170 unknowns, 11 times the work of one of 170. The coarse start
    // leaves one factorisation at the final size (plus the coarse grid's, 1/64 each);
    // the coupled setup adds one for its sensitivities.
    let t = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let (count0, work0) = factorisations();
    let s = solve(&t, Control::Load(4000.0), Speed::Linear(120.0 / 3.6));
    let (count1, work1) = factorisations();
    let m = (3 * s.active.iter().filter(|&&a| a).count() + 2) as f64;
    let fine = (work1 - work0) / m.powi(3);
    assert!(fine > 0.99 && fine < 1.2, "{fine} ({} LU)", count1 - count0);
    let setup = Setup::new(&t, 4000.0, 120.0 / 3.6, &opts).unwrap();
    let (_, work2) = factorisations();
    let m = (3 * setup.state.active.iter().filter(|&&a| a).count() + 3) as f64;
    let fine = (work2 - work1) / m.powi(3);
    assert!(fine > 1.9 && fine < 2.3, "{fine}");
}

#[test]
fn heavy_loads_stay_on_the_bordered_path() {
    // From ~6.1 kN on, the road's overlap with the undeformed ring covers the whole
    // window: the first iterate reaches the window's end nodes, which the bordered
    // solve used to take for the window edge and hand over to the nested drivers
    // (40-200x the time). It now keeps the end nodes out of the set on the way and
    // fails only for a converged contact that reaches them. The answers are the nested
    // drivers', at about one factorisation of the final size; an unreachable load is
    // still the window edge's ParameterError.
    let t = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    for (load, speed) in [(6500.0, 120.0), (9000.0, 0.0), (15000.0, 60.0)] {
        let v = if speed > 0.0 {
            Speed::Linear(speed / 3.6)
        } else {
            Speed::Omega(0.0)
        };
        let (_, work0) = factorisations();
        let fast = solve(&t, Control::Load(load), v);
        let (_, work1) = factorisations();
        let m = (3 * fast.active.iter().filter(|&&a| a).count() + 2) as f64;
        let fine = (work1 - work0) / m.powi(3);
        assert!(
            fine < 1.5,
            "{load} N: {fine} factorisations of the final size"
        );
        let nested =
            solve_contact_nested(&t, Control::Load(load), RollingRadius::Solve, v, &opts).unwrap();
        assert!((fast.fz - load).abs() < 1e-8 * load);
        assert!((fast.fz - nested.fz).abs() < 1e-9 * load);
        assert!((fast.fx - nested.fx).abs() < 1e-7 * nested.fx.abs() + 1e-6);
        assert!((fast.loaded_radius - nested.loaded_radius).abs() < 1e-11);
        assert!((fast.effective_radius - nested.effective_radius).abs() < 1e-11);
        assert_eq!(fast.active, nested.active, "{load} N");
    }
    // At the window's limit (window 0.3 rad, LSU drum, at rest) the cycle guard pinned
    // nodes out of the set while they penetrated by up to 0.46 mm, and that "solution"
    // (entry shear -1.9e-4 m, Fx -0.57 N at rest) was returned: a converged state must
    // agree with its set, at rest with zero Fx by symmetry and an unsheared entry.
    let narrow = ContactOptions {
        window: 0.3,
        machine: tirering_core::machine::Machine {
            drum_radius: Some(0.8534),
            direction: tirering_core::machine::Direction::Forward,
            steer: 0.0,
            camber: 0.0,
        },
        ..ContactOptions::default()
    };
    for load in [14800.0, 15000.0, 15200.0] {
        let s = solve_contact(
            &t,
            Control::Load(load),
            RollingRadius::Solve,
            Speed::Omega(0.0),
            &narrow,
        )
        .unwrap();
        assert!(s.entry_shear.abs() < 1e-12, "{load} N: {}", s.entry_shear);
        assert!(s.fx.abs() < 1e-6, "{load} N: Fx {}", s.fx);
    }
    // 30 kN: the contact would have to leave the window (the nested load control's
    // plain Newton cycled at 8.4 kN on its way and made this a ConvergenceError)
    let err = solve_contact(
        &t,
        Control::Load(30000.0),
        RollingRadius::Solve,
        Speed::Omega(0.0),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(&err, tirering_core::Error::WindowEdge { name, .. } if name == "load"),
        "{err:?}"
    );
}
