//! Contact solver properties checked from the core alone (no Python).

use approx::assert_relative_eq;
use tirering_core::Tire;
use tirering_core::contact::{
    ContactOptions, ContactSolution, Control, Method, RollingRadius, Speed, solve_contact,
};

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
