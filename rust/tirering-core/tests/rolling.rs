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
