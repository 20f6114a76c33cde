//! The fast paths of issue #8 against independent references: the bordered Newton
//! driver against the nested secant drivers, the implicit contact sensitivities
//! against central differences of contact solves, the periodic start of the time
//! stepping against the static start, the first-order expansion in tire fields
//! against fresh setups, and the mean of a run-out trace in both solvers.

use nalgebra::Complex;
use tirering_core::Tire;
use tirering_core::contact::{
    ContactOptions, ContactSolution, Control, RollingRadius, Speed, solve_contact,
    solve_contact_nested,
};
use tirering_core::linear::{Expansion, LinearModel, LinearResponse};
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{RollingOptions, Simulation, Start, simulate};
use tirering_core::setup::Setup;

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

fn same_contact(a: &ContactSolution, b: &ContactSolution) {
    assert!(close(a.fz, b.fz, 1e-9, 1e-9), "fz {} {}", a.fz, b.fz);
    assert!(close(a.fx, b.fx, 1e-7, 1e-6), "fx {} {}", a.fx, b.fx);
    assert!(close(a.my, b.my, 1e-7, 1e-7), "my {} {}", a.my, b.my);
    assert!((a.loaded_radius - b.loaded_radius).abs() < 1e-11);
    assert!((a.effective_radius - b.effective_radius).abs() < 1e-11);
    assert!((a.contact_length - b.contact_length).abs() < 1e-10);
    assert!((a.omega - b.omega).abs() <= 1e-11 * a.omega.max(1.0));
    assert_eq!(a.active, b.active);
    assert!(a.entry_shear.abs() < 1e-12 || b.entry_shear.abs() > 1e-9);
}

#[test]
fn bordered_contact_equals_nested_drivers() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let cases = [
        (
            Control::Load(4000.0),
            RollingRadius::Solve,
            Speed::Linear(120.0 / 3.6),
        ),
        (
            Control::Load(4000.0),
            RollingRadius::Solve,
            Speed::Omega(0.0),
        ),
        (
            Control::Load(2000.0),
            RollingRadius::Solve,
            Speed::Linear(60.0 / 3.6),
        ),
        (
            Control::Load(6000.0),
            RollingRadius::Solve,
            Speed::Linear(200.0 / 3.6),
        ),
        (
            Control::LoadedRadius(0.3165),
            RollingRadius::Solve,
            Speed::Linear(120.0 / 3.6),
        ),
        (
            Control::Load(4000.0),
            RollingRadius::Given(0.32),
            Speed::Omega(100.0),
        ),
    ];
    for (control, rolling, speed) in cases {
        let fast = solve_contact(&tire, control, rolling, speed, &opts).unwrap();
        let nested = solve_contact_nested(&tire, control, rolling, speed, &opts).unwrap();
        same_contact(&fast, &nested);
        if let Control::Load(l) = control {
            assert!((fast.fz - l).abs() < 1e-8 * l, "{} {l}", fast.fz);
        }
        if rolling == RollingRadius::Solve {
            assert!(fast.entry_shear.abs() < 1e-12, "{}", fast.entry_shear);
        }
        // fewer Newton iterations in all than the nested loops need
        assert!(fast.total_iterations < nested.total_iterations);
    }
}

#[test]
fn bordered_setup_equals_nested_setup_and_jacobian_is_the_derivative() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    for kmh in [0.0, 20.0, 120.0, 200.0] {
        let v = kmh / 3.6;
        let fast = Setup::new(&tire, 4000.0, v, &opts).unwrap();
        let nested = Setup::new_nested(&tire, 4000.0, v, &opts).unwrap();
        assert!((fast.loaded_radius - nested.loaded_radius).abs() < 1e-11);
        assert!((fast.effective_radius - nested.effective_radius).abs() < 1e-11);
        assert!((fast.omega - nested.omega).abs() <= 1e-11 * fast.omega.max(1.0));
        assert!((fast.q0 - nested.q0).norm() < 1e-11);
        // belt on its springs: s = -x_b - R theta_b
        let f = fast.contact_force;
        assert!((f[1] - 4000.0).abs() < 1e-7, "{}", f[1]);
        let cd = fast.jacobian_by_central_differences().unwrap();
        let scale = cd.abs().max();
        let err = (fast.jacobian - cd).abs().max();
        assert!(
            err < 1e-6 * scale,
            "v {kmh}: |J - J_cd| = {err:e} of {scale:e}"
        );
    }
}

#[test]
fn implicit_sensitivities_equal_central_differences() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    for kmh in [20.0, 120.0] {
        let setup = Setup::new(&tire, 4000.0, kmh / 3.6, &opts).unwrap();
        let a = LinearModel::new(&setup, 10).unwrap();
        let b = LinearModel::by_central_differences(&setup, 10).unwrap();
        for k in 0..=10 {
            for (x, y) in [
                (a.runout[k].0, b.runout[k].0),
                (a.runout[k].1, b.runout[k].1),
                (a.stiffness[k].0, b.stiffness[k].0),
                (a.stiffness[k].1, b.stiffness[k].1),
            ] {
                // relative to the size of this order's sensitivity (sin terms of order
                // 0 are zero on both sides)
                let scale = y.norm();
                assert!(
                    (x - y).norm() <= 1e-6 * scale + 1e-300,
                    "v {kmh} k {k}: {x:?} vs {y:?}"
                );
                assert!(x.iter().all(|v| v.is_finite()));
            }
            if k > 0 {
                assert!(b.runout[k].0.norm() > 0.0, "the reference is not empty");
            }
        }
    }
}

fn complex_harmonics(h: &[tirering_core::uniformity::Harmonic]) -> Vec<(f64, f64)> {
    h.iter()
        .map(|x| (x.amplitude * x.phase.cos(), x.amplitude * x.phase.sin()))
        .collect()
}

/// The steady criterion's scale of a run: the largest harmonic of Fz, Fx and My / R.
fn harmonic_scale(s: &Simulation, r: f64) -> f64 {
    [
        (&s.fz_harmonics.1, 1.0),
        (&s.fx_harmonics.1, 1.0),
        (&s.my_harmonics.1, 1.0 / r),
    ]
    .iter()
    .flat_map(|(h, w)| h.iter().map(move |x| x.amplitude * w))
    .fold(0.0, f64::max)
}

/// Largest difference of the complex harmonics (and the mean Fz) of Fz, Fx and My / R
/// of two runs.
fn harmonic_distance(a: &Simulation, b: &Simulation, r: f64) -> f64 {
    let mut d = (a.fz_harmonics.0 - b.fz_harmonics.0).abs();
    for (x, y, w) in [
        (&a.fz_harmonics.1, &b.fz_harmonics.1, 1.0),
        (&a.fx_harmonics.1, &b.fx_harmonics.1, 1.0),
        (&a.my_harmonics.1, &b.my_harmonics.1, 1.0 / r),
    ] {
        for ((xa, ya), (xb, yb)) in complex_harmonics(x).into_iter().zip(complex_harmonics(y)) {
            d = d.max(w * (xa - xb).hypot(ya - yb));
        }
    }
    assert!(d.is_finite());
    d
}

/// The periodic start with its shooting correction against the static start's
/// reference: within 2 x steady_tol x scale of it. The reference is the static start
/// run to a ten times tighter tolerance, so that its own distance from the steady
/// state (about steady_tol x scale x the decay per revolution over one minus it)
/// does not eat the bound. Returns (periodic run, static run at the default
/// tolerance).
fn periodic_against_static(
    setup: &Setup,
    nu: &NonUniformity,
    what: &str,
) -> (Simulation, Simulation) {
    let run = |start, steady_tol| {
        let ro = RollingOptions {
            start,
            steady_tol,
            ..RollingOptions::default()
        };
        simulate(setup, nu, &ro).unwrap()
    };
    let tol = RollingOptions::default().steady_tol;
    let per = run(Start::Periodic, tol);
    let stat = run(Start::Static, tol);
    let reference = run(Start::Static, 0.1 * tol);
    assert_eq!(stat.shooting_jumps, 0);
    assert_eq!(reference.shooting_jumps, 0);
    let r = setup.tire.r;
    let scale = harmonic_scale(&reference, r);
    assert!(scale > 1.0, "{what}: a case with forces ({scale} N)");
    let d = harmonic_distance(&per, &reference, r);
    eprintln!(
        "{what}: per {} revs {} jumps, stat {} revs, ref {} revs; per-ref {d:e} stat-ref {:e} per-stat {:e} scale {scale}",
        per.revolutions,
        per.shooting_jumps,
        stat.revolutions,
        reference.revolutions,
        harmonic_distance(&stat, &reference, r),
        harmonic_distance(&per, &stat, r)
    );
    assert!(
        d <= 2.0 * tol * scale,
        "{what}: periodic start differs by {d} of {scale}"
    );
    // the window: the last analysed revolutions, ending the run
    assert_eq!(per.first_analysed + 2, per.revolutions, "{what}");
    assert!(per.revolutions >= 3);
    assert_eq!(per.time.len(), 2 * per.steps_per_rev);
    (per, stat)
}

#[test]
fn periodic_start_reaches_the_same_harmonics_as_the_static_start() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    for kmh in [20.0, 120.0, 200.0] {
        let setup = Setup::new(&tire, 4000.0, kmh / 3.6, &opts).unwrap();
        // 0.2 mm: the contact nearly linear; 1 mm: its non-linearity matters (H2 of a
        // pure order-1 run-out is its signature)
        for (amplitude, angle) in [(0.2e-3, 0.0), (1e-3, 1.5)] {
            let nu = NonUniformity {
                runout: Fourier::harmonic(1, amplitude, angle),
                unbalance: Some(Unbalance {
                    mass: 0.015,
                    angle: 0.0,
                    radius: None,
                    lateral_offset: 0.0,
                }),
                ..NonUniformity::uniform()
            };
            let what = format!("{kmh} km/h, {amplitude} m");
            let (per, stat) = periodic_against_static(&setup, &nu, &what);
            assert!(per.revolutions <= stat.revolutions, "{what}");
            if kmh == 120.0 && amplitude < 0.5e-3 {
                assert!(
                    per.revolutions <= 4,
                    "{what}: {} revolutions",
                    per.revolutions
                );
            }
            if kmh == 200.0 {
                // the belt's transient decays slowly at high speed: the shooting
                // correction removes it
                assert!(per.shooting_jumps >= 1, "{what}");
                assert!(
                    2 * per.revolutions <= stat.revolutions,
                    "{what}: {} vs {} revolutions",
                    per.revolutions,
                    stat.revolutions
                );
            }
            if amplitude > 0.5e-3 {
                assert!(per.fz_harmonics.1[1].amplitude > 1e-3 * per.fz_harmonics.1[0].amplitude);
            }
        }
    }
}

#[test]
fn periodic_start_on_a_drum_in_reverse_and_with_stiffness_variation() {
    let tire = Tire::paper_205_55r16();
    let drum = ContactOptions {
        machine: Machine {
            drum_radius: Some(0.4267),
            direction: Direction::Reverse,
            steer: 0.0,
            camber: 0.0,
        },
        ..ContactOptions::default()
    };
    // (A long static-start run of 0.5 mm + 0.1 mm order-2 rim run-out at 160 km/h
    // moves to a second near-steady state, 3e-4 of the harmonics away, after about 35
    // revolutions: the bistable trailing-edge node of the band solver; the cases here
    // stay on one.)
    for (kmh, nu) in [
        (
            160.0,
            NonUniformity {
                runout: Fourier::harmonic(1, 0.3e-3, 0.7),
                unbalance: Some(Unbalance {
                    mass: 0.02,
                    angle: 1.0,
                    radius: None,
                    lateral_offset: 0.0,
                }),
                ..NonUniformity::uniform()
            },
        ),
        (
            120.0,
            NonUniformity {
                runout: Fourier::harmonic(1, 0.5e-3, 0.7),
                rim_runout: Fourier::harmonic(2, 0.1e-3, -0.3),
                mounting_angle: 0.4,
                unbalance: Some(Unbalance {
                    mass: 0.02,
                    angle: 1.0,
                    radius: None,
                    lateral_offset: 0.0,
                }),
                ..NonUniformity::uniform()
            },
        ),
    ] {
        let setup = Setup::new(&tire, 4000.0, kmh / 3.6, &drum).unwrap();
        assert!(setup.omega < 0.0);
        let what = format!("drum, reverse, {kmh} km/h");
        let (per, stat) = periodic_against_static(&setup, &nu, &what);
        assert!(2 * per.revolutions <= stat.revolutions, "{what}");
        assert!(per.shooting_jumps >= 1, "{what}");
    }

    let flat = Setup::new(&tire, 4000.0, 150.0 / 3.6, &ContactOptions::default()).unwrap();
    let mut stiffness = Fourier::harmonic(1, 0.03, 0.2);
    stiffness.cos.extend([0.0; 2]);
    stiffness.sin.extend([0.0; 2]);
    stiffness.cos[3] = 0.01;
    let nu = NonUniformity {
        stiffness,
        ..NonUniformity::uniform()
    };
    let (per, stat) = periodic_against_static(&flat, &nu, "stiffness variation, 150 km/h");
    assert!(per.revolutions <= stat.revolutions);
}

#[test]
fn one_shooting_jump_lands_a_linear_belt_on_its_periodic_orbit() {
    // contact=false: the belt on its rim springs under the unbalance alone is linear,
    // M q'' + C q' + K q = F, so one Newton step on the periodic orbit is exact (to
    // roundoff) for the Newmark map, and the orbit is the forced response
    // q = Re[X e^{i psi}], X = (K - w^2 M + i w C)^-1 F, up to the scheme's O(dt^2)
    let tire = Tire::paper_205_55r16();
    for (kmh, machine) in [
        (120.0, Machine::FLAT),
        (
            200.0,
            Machine {
                drum_radius: Some(0.4267),
                direction: Direction::Reverse,
                steer: 0.0,
                camber: 0.0,
            },
        ),
    ] {
        let opts = ContactOptions {
            machine,
            ..ContactOptions::default()
        };
        let setup = Setup::new(&tire, 4000.0, kmh / 3.6, &opts).unwrap();
        let (mass, angle) = (0.03, 0.8);
        let nu = NonUniformity {
            unbalance: Some(Unbalance {
                mass,
                angle,
                radius: None,
                lateral_offset: 0.0,
            }),
            ..NonUniformity::uniform()
        };
        let ro = RollingOptions {
            with_contact: false,
            ..RollingOptions::default()
        };
        let s = simulate(&setup, &nu, &ro).unwrap();
        assert_eq!(s.shooting_jumps, 1, "{kmh} km/h");
        // the jump at the end of revolution 1; the next ones compared and analysed
        assert_eq!(s.revolutions, 4);
        let n = s.steps_per_rev;
        // closed form, from the tire's fields alone
        let w = setup.omega.abs();
        let sigma = setup.omega.signum();
        let m = [tire.m_b + mass, tire.m_b + mass];
        let k = [tire.k_bx, tire.k_bz];
        let c = [
            2.0 * tire.zeta_bx * (tire.k_bx * tire.m_b).sqrt(),
            2.0 * tire.zeta_bz * (tire.k_bz * tire.m_b).sqrt(),
        ];
        let e = Complex::from_polar(mass * setup.effective_radius * w * w, sigma * angle);
        let f = [Complex::new(0.0, -sigma) * e, -e];
        let x: Vec<Complex<f64>> = (0..2)
            .map(|i| f[i] / Complex::new(k[i] - w * w * m[i], w * c[i]))
            .collect();
        let size = x[0].norm().max(x[1].norm());
        // every sample after the jump (revolutions 2..4) on the forced response
        let (mut err, mut rev_to_rev) = (0.0_f64, 0.0_f64);
        for j in n..=4 * n {
            let psi = w * s.history_time[j];
            let z = (x[1] * Complex::from_polar(1.0, psi)).re;
            let fz = (Complex::new(k[1], w * c[1]) * x[1] * Complex::from_polar(1.0, psi)).re;
            let fx = -(Complex::new(k[0], w * c[0]) * x[0] * Complex::from_polar(1.0, psi)).re;
            err = err.max(
                (s.history_fz[j] - fz)
                    .abs()
                    .max((s.history_fx[j] - fx).abs()),
            );
            if j >= 3 * n {
                rev_to_rev = rev_to_rev.max(
                    (s.history_fz[j] - s.history_fz[j - n])
                        .abs()
                        .max((s.history_fx[j] - s.history_fx[j - n]).abs()),
                );
            }
            if j >= 2 * n && j < 4 * n {
                let zb = s.z_b[j - 2 * n];
                assert!((zb - z).abs() < 1e-4 * size, "{kmh}: z_b {zb} vs {z}");
            }
        }
        let f_size = k[0] * x[0].norm() + k[1] * x[1].norm();
        assert!(err < 1e-4 * f_size, "{kmh} km/h: {err} of {f_size}");
        assert!(
            rev_to_rev < 1e-9 * f_size,
            "{kmh} km/h: {rev_to_rev} of {f_size}"
        );
        assert!(s.theta_b.iter().all(|t| *t == 0.0));

        // the static start (no shooting) of the same linear belt needs many revolutions
        let plain = simulate(
            &setup,
            &nu,
            &RollingOptions {
                start: Start::Static,
                ..ro
            },
        )
        .unwrap();
        assert_eq!(plain.shooting_jumps, 0);
        assert!(
            plain.revolutions > s.revolutions + 2,
            "{}",
            plain.revolutions
        );
    }
}

#[test]
fn mean_of_a_runout_trace_shifts_the_mean_force_in_both_solvers() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let setup = Setup::new(&tire, 4000.0, 120.0 / 3.6, &opts).unwrap();
    let model = LinearModel::new(&setup, 10).unwrap();
    let mut runout = Fourier::harmonic(1, 0.2e-3, 0.0);
    let base = NonUniformity {
        runout: runout.clone(),
        ..NonUniformity::uniform()
    };
    runout.cos[0] = 0.1e-3;
    let shifted = NonUniformity {
        runout,
        ..NonUniformity::uniform()
    };
    let fast0 = model.response(&base).unwrap();
    let fast1 = model.response(&shifted).unwrap();
    let ro = RollingOptions::default();
    let time0 = simulate(&setup, &base, &ro).unwrap();
    let time1 = simulate(&setup, &shifted, &ro).unwrap();
    let d_fast = fast1.fz.0 - fast0.fz.0;
    let d_time = time1.fz_harmonics.0 - time0.fz_harmonics.0;
    // a thicker tread under a fixed spindle pushes harder: ~ the tangent stiffness x 0.1 mm
    assert!(d_time > 20.0 && d_time < 40.0, "{d_time}");
    assert!(
        close(d_fast, d_time, 0.02, 0.0),
        "fast {d_fast} time {d_time}"
    );
    // and no harmonic moves
    for (a, b) in fast0.fz.1.iter().zip(&fast1.fz.1) {
        assert_eq!(a.amplitude, b.amplitude);
    }
    let h0 = time0.fz_harmonics.1[0].amplitude;
    let h1 = time1.fz_harmonics.1[0].amplitude;
    assert!(close(h0, h1, 0.01, 0.0), "{h0} {h1}");
}

/// 15 g of unbalance at the high point of a 0.2 mm first-order run-out.
fn unbalance_and_runout() -> NonUniformity {
    NonUniformity {
        runout: Fourier::harmonic(1, 0.2e-3, 0.0),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 0.0,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    }
}

/// The linear model's response of a fresh setup of `tire` at 4 kN (default options).
fn fresh_response(tire: &Tire, speed: f64, nu: &NonUniformity) -> LinearResponse {
    LinearModel::new(
        &Setup::new(tire, 4000.0, speed, &ContactOptions::default()).unwrap(),
        10,
    )
    .unwrap()
    .response(nu)
    .unwrap()
}

#[test]
fn first_order_expansion_in_tire_fields_matches_fresh_setups_to_second_order() {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let fields = vec![
        "k_u".to_string(),
        "k_tread_n".to_string(),
        "k_bz".to_string(),
    ];
    let speed = 120.0 / 3.6;
    let expansion = Expansion::new(&tire, 4000.0, speed, 10, &fields, &opts).unwrap();
    let nu = unbalance_and_runout();
    let mut errors = Vec::new();
    for f in [0.04, 0.02] {
        let rel = [f, -0.5 * f, 0.7 * f];
        let mut t = tire;
        for (name, x) in fields.iter().zip(&rel) {
            t.set(name, tire.get(name).unwrap() * (1.0 + x)).unwrap();
        }
        let fresh = fresh_response(&t, speed, &nu);
        let expanded = expansion.model(&rel).unwrap().response(&nu).unwrap();
        let base = fresh_response(&tire, speed, &nu);
        let change = (fresh.fz.1[0].amplitude - base.fz.1[0].amplitude).abs();
        let err = (fresh.fz.1[0].amplitude - expanded.fz.1[0].amplitude).abs();
        assert!(
            err < 0.05 * change,
            "f {f}: error {err} of a change {change}"
        );
        let err_fx = (fresh.fx.1[0].amplitude - expanded.fx.1[0].amplitude).abs();
        assert!(err_fx < 1e-3 * fresh.fx.1[0].amplitude, "{err_fx}");
        errors.push(err);
    }
    // second order: halving the scatter quarters the error
    let ratio = errors[0] / errors[1];
    assert!(ratio > 3.0 && ratio < 5.0, "{ratio}");
}

#[test]
fn expansion_in_the_radius_differentiates_the_tire_not_the_grid() {
    // The node count follows R (the coarsest spacing within `node_spacing`), and the
    // paper tire sits exactly on a change of it (2 x 0.4 rad x 0.32 m / 2 mm = 128
    // intervals): a central difference across it took the 0.5 % jump of the H1 for a
    // slope, 50x too large. The expansion keeps the base's node angles; its first
    // order then matches fresh setups on the base's side of the boundary.
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let nodes = |f: f64| {
        tirering_core::flexibility::Grid::window(opts.window, opts.node_spacing, tire.r * f)
            .unwrap()
            .len
    };
    assert_ne!(nodes(1.0 + 1e-4), nodes(1.0 - 1e-4));
    let speed = 60.0 / 3.6;
    let fields = vec!["R".to_string()];
    let expansion = Expansion::new(&tire, 4000.0, speed, 10, &fields, &opts).unwrap();
    let nu = unbalance_and_runout();
    let h1 = |t: &Tire| fresh_response(t, speed, &nu).fz.1[0].amplitude;
    let base = h1(&tire);
    // (within 0.25 % of R: further off, the answer of the exact path itself jumps by
    // ~0.7 % every 0.5 % of R, a bistable edge node landing on the other branch)
    for f in [-0.001, -0.002] {
        let mut t = tire;
        t.set("R", tire.r * (1.0 + f)).unwrap();
        assert_eq!(nodes(1.0 + f), nodes(1.0));
        let fresh = h1(&t);
        let expanded = expansion.model(&[f]).unwrap().response(&nu).unwrap().fz.1[0].amplitude;
        let change = (fresh - base).abs();
        assert!(change > 5e-4 * base, "{change}");
        assert!(
            (expanded - fresh).abs() < 0.05 * change,
            "f {f}: expanded {expanded} fresh {fresh} base {base}"
        );
    }
}
