//! Rolling model checks from the core alone: closed forms and the quasi-static limit.

use approx::assert_relative_eq;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{RollingOptions, Setup, simulate};

#[test]
fn unbalance_without_contact_is_the_damped_sdof_response() {
    let t = Tire::paper_205_55r16();
    let s = Setup::new(&t, 4000.0, 100.0 / 3.6, &ContactOptions::default()).unwrap();
    let nu = NonUniformity {
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 0.0,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    let opts = RollingOptions {
        with_contact: false,
        steady_tol: 1e-9,
        ..RollingOptions::default()
    };
    let r = simulate(&s, &nu, &opts).unwrap();
    let w = r.omega;
    let force = 0.015 * s.effective_radius * w * w;
    let m = t.m_b + 0.015;
    for (k, zeta, h) in [
        (t.k_bz, t.zeta_bz, &r.fz_harmonics.1[0]),
        (t.k_bx, t.zeta_bx, &r.fx_harmonics.1[0]),
    ] {
        let c = 2.0 * zeta * (k * t.m_b).sqrt();
        let expect = force * (k * k + (c * w).powi(2)).sqrt()
            / ((k - m * w * w).powi(2) + (c * w).powi(2)).sqrt();
        assert_relative_eq!(h.amplitude, expect, max_relative = 1e-3);
    }
}

#[test]
fn quasi_static_runout_force_is_tangent_stiffness_times_amplitude() {
    let t = Tire::paper_205_55r16();
    let s = Setup::new(&t, 4000.0, 10.0 / 3.6, &ContactOptions::default()).unwrap();
    let kt = s.tangent_vertical_stiffness().unwrap();
    let y = 0.2e-3;
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, y, 0.0),
        ..NonUniformity::uniform()
    };
    let r = simulate(&s, &nu, &RollingOptions::default()).unwrap();
    let h1 = r.fz_harmonics.1[0].amplitude;
    assert!(
        (h1 / (kt * y) - 1.0).abs() < 0.03,
        "H1 {h1} vs k_t Y {}",
        kt * y
    );
    assert_relative_eq!(r.fz_harmonics.0, 4000.0, max_relative = 1e-4);
}

/// Defect #1 of issue 7: 0.3 mm and more of run-out with its high point near the
/// contact centre at the start made the first step "lift off". Time stepping must
/// carry 1 mm of tread or rim run-out from every start angle and agree with the
/// linear (fast) solver there.
#[test]
fn one_millimetre_of_runout_rolls_from_every_start_angle_like_the_fast_solver() {
    use tirering_core::linear::LinearModel;
    use tirering_core::rolling::simulate_cases;
    let t = Tire::paper_205_55r16();
    let s = Setup::new(&t, 4000.0, 60.0 / 3.6, &ContactOptions::default()).unwrap();
    let model = LinearModel::new(&s, 10).unwrap();
    let mut cases = Vec::new();
    for deg in [0.0_f64, 10.0, 30.0, 90.0, 180.0, 270.0, 330.0] {
        let f = Fourier::harmonic(1, 1e-3, deg.to_radians());
        cases.push(NonUniformity {
            runout: f,
            ..NonUniformity::uniform()
        });
    }
    for deg in [0.0_f64, 330.0] {
        let f = Fourier::harmonic(1, 1e-3, deg.to_radians());
        cases.push(NonUniformity {
            rim_runout: f,
            ..NonUniformity::uniform()
        });
    }
    let runs = simulate_cases(&s, &cases, &RollingOptions::default());
    for (nu, run) in cases.iter().zip(runs) {
        let r = run.unwrap_or_else(|e| panic!("{nu:?}: {e}"));
        let fast = model.response(nu).unwrap();
        let (h, l) = (&r.fz_harmonics.1[0], &fast.fz.1[0]);
        // the tangent stiffness (~2.9e5 N/m) times 1 mm
        assert!(
            l.amplitude > 250.0 && l.amplitude < 330.0,
            "{}",
            l.amplitude
        );
        assert_relative_eq!(h.amplitude, l.amplitude, max_relative = 0.01);
        let dphase = (h.phase - l.phase + std::f64::consts::PI)
            .rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        assert!(dphase.abs() < 0.01, "phase {} vs {}", h.phase, l.phase);
        assert_relative_eq!(r.fz_harmonics.0, 4000.0, max_relative = 1e-3);
    }
}
