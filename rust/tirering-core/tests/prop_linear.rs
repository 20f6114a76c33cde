//! Properties of the linear (fast) model, checked on random non-uniformities: it is
//! linear — the belt response to a sum is the sum of the responses and scales with
//! the sources — a rotation of a pattern or of the unbalance turns each harmonic's
//! phase by order x angle, and a reverse run is the forward run of the mirrored tire
//! (SPEC §10). The model is linear by construction, so each holds to rounding
//! (measured <= 1.4e-14 of the largest harmonic; asserted to 1e-12).

use std::f64::consts::PI;
use std::sync::OnceLock;

use approx::relative_eq;
use nalgebra::{Complex, Vector3};
use proptest::prelude::*;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::{BeltResponse, LinearModel, LinearResponse};
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::Setup;

const ORDERS: usize = 10;

/// The linear models of the paper's tire at 4 kN, 90 km/h: `[flat, LSU drum]` x
/// `[forward, reverse]` (built once; index `2 * drum + reverse`).
fn models() -> &'static [LinearModel] {
    static MODELS: OnceLock<Vec<LinearModel>> = OnceLock::new();
    MODELS.get_or_init(|| {
        let tire = Tire::paper_205_55r16();
        let mut out = Vec::new();
        for drum in [None, Some(0.4267)] {
            for direction in [Direction::Forward, Direction::Reverse] {
                let opts = ContactOptions {
                    machine: Machine {
                        drum_radius: drum,
                        direction,
                        steer: 0.0,
                        camber: 0.0,
                    },
                    ..ContactOptions::default()
                };
                let setup = Setup::new(&tire, 4000.0, 90.0 / 3.6, &opts).unwrap();
                out.push(LinearModel::new(&setup, ORDERS).unwrap());
            }
        }
        out
    })
}

fn model(drum: bool, reverse: bool) -> &'static LinearModel {
    &models()[2 * usize::from(drum) + usize::from(reverse)]
}

/// A random Fourier series of orders 0..=ORDERS, coefficients within `scale`.
fn fourier(scale: f64) -> impl Strategy<Value = Fourier> {
    (
        prop::collection::vec(-scale..scale, ORDERS + 1),
        prop::collection::vec(-scale..scale, ORDERS + 1),
    )
        .prop_map(|(cos, mut sin)| {
            sin[0] = 0.0;
            Fourier { cos, sin }
        })
}

/// Run-out, rim run-out (with its mounting angle) and stiffness variation; no mass.
fn geometric() -> impl Strategy<Value = NonUniformity> {
    (fourier(5e-5), fourier(5e-5), -PI..PI, fourier(2e-3)).prop_map(
        |(runout, rim_runout, mounting_angle, stiffness)| NonUniformity {
            runout,
            rim_runout,
            mounting_angle,
            stiffness,
            ..NonUniformity::uniform()
        },
    )
}

fn scaled(f: &Fourier, c: f64) -> Fourier {
    Fourier {
        cos: f.cos.iter().map(|v| v * c).collect(),
        sin: f.sin.iter().map(|v| v * c).collect(),
    }
}

/// The series of `theta -> y(-theta)`.
fn mirrored(f: &Fourier) -> Fourier {
    Fourier {
        cos: f.cos.clone(),
        sin: f.sin.iter().map(|v| -v).collect(),
    }
}

/// max |a - b| over the phasors and the mean of two belt responses, and the size of `b`.
fn distance(a: &BeltResponse, b: &BeltResponse, q0: &Vector3<f64>) -> (f64, f64) {
    let mut d = (a.mean - b.mean).amax();
    let mut size = (b.mean - q0).amax();
    for (x, y) in a.phasors.iter().zip(&b.phasors) {
        for r in 0..3 {
            d = d.max((x[r] - y[r]).norm());
            size = size.max(y[r].norm());
        }
    }
    (d, size)
}

/// Harmonics `C_k = A_k e^{-i p_k}` of one force (0 fx, 1 fz, 2 my) and its mean.
fn complex(r: &LinearResponse, c: usize) -> (f64, Vec<Complex<f64>>) {
    let (mean, h) = [&r.fx, &r.fz, &r.my][c];
    (
        *mean,
        h.iter()
            .map(|x| Complex::from_polar(x.amplitude, -x.phase))
            .collect(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// response(a + b) = response(a) + response(b) for the geometric sources (the mean
    /// as a shift of the static belt state).
    #[test]
    fn belt_response_superposes(a in geometric(), b in geometric(), drum in any::<bool>(), reverse in any::<bool>()) {
        let m = model(drum, reverse);
        let sum = NonUniformity {
            runout: a.runout.add(&b.runout),
            // one mounting angle for both rims: shift b's rim onto a's mounting
            rim_runout: a.rim_runout.add(&b.rim_runout.shifted(b.mounting_angle - a.mounting_angle)),
            mounting_angle: a.mounting_angle,
            stiffness: a.stiffness.add(&b.stiffness),
            ..NonUniformity::uniform()
        };
        let (ra, rb, rs) = (m.belt_response(&a).unwrap(), m.belt_response(&b).unwrap(), m.belt_response(&sum).unwrap());
        let added = BeltResponse {
            mean: ra.mean + rb.mean - m.q0,
            phasors: ra.phasors.iter().zip(&rb.phasors).map(|(x, y)| x + y).collect(),
        };
        let (d, size) = distance(&rs, &added, &m.q0);
        prop_assert!(size > 0.0);
        prop_assert!(d <= 1e-12 * size, "{d} vs {size}");
    }

    /// response(c a) = c response(a), c of either sign.
    #[test]
    fn belt_response_scales(a in geometric(), c in -4.0..4.0_f64, drum in any::<bool>(), reverse in any::<bool>()) {
        let m = model(drum, reverse);
        let ca = NonUniformity {
            runout: scaled(&a.runout, c),
            rim_runout: scaled(&a.rim_runout, c),
            stiffness: scaled(&a.stiffness, c),
            ..a.clone()
        };
        let (ra, rc) = (m.belt_response(&a).unwrap(), m.belt_response(&ca).unwrap());
        let expect = BeltResponse {
            mean: m.q0 + (ra.mean - m.q0) * c,
            phasors: ra.phasors.iter().map(|x| x * Complex::new(c, 0.0)).collect(),
        };
        let (d, size) = distance(&rc, &expect, &m.q0);
        prop_assert!(size > 0.0);
        prop_assert!(d <= 1e-12 * size, "{d} vs {size}");
        // and the spindle harmonics with it
        let (ha, hc) = (m.response(&a).unwrap(), m.response(&ca).unwrap());
        for (x, y) in ha.fz.1.iter().zip(&hc.fz.1) {
            prop_assert!(relative_eq!(y.amplitude, c.abs() * x.amplitude, max_relative = 1e-9, epsilon = 1e-12));
        }
    }

    /// Turning every pattern and the unbalance by `a` (high points at theta + a) turns
    /// harmonic k of every force by k a: its phase moves by -sigma k a (sigma = -1 in
    /// reverse, SPEC §7), amplitudes and means unchanged.
    #[test]
    fn rotating_the_sources_turns_the_phases(
        a in geometric(),
        mass in 0.0..0.05_f64,
        theta_a in -PI..PI,
        angle in -PI..PI,
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        let m = model(drum, reverse);
        let base = NonUniformity {
            unbalance: Some(Unbalance { mass, angle: theta_a, radius: None, lateral_offset: 0.0 }),
            counterbalance: (mass > 0.025).into(),
            ..a
        };
        // y'(theta) = y(theta - angle)
        let turned = NonUniformity {
            runout: base.runout.shifted(-angle),
            rim_runout: base.rim_runout.shifted(-angle),
            stiffness: base.stiffness.shifted(-angle),
            unbalance: Some(Unbalance { mass, angle: theta_a + angle, radius: None, lateral_offset: 0.0 }),
            ..base.clone()
        };
        let sigma = if reverse { -1.0 } else { 1.0 };
        let (r0, r1) = (m.response(&base).unwrap(), m.response(&turned).unwrap());
        for c in 0..3 {
            let ((m0, h0), (m1, h1)) = (complex(&r0, c), complex(&r1, c));
            prop_assert!(relative_eq!(m0, m1, max_relative = 1e-12, epsilon = 1e-9));
            let size = h0.iter().fold(0.0_f64, |s, z| s.max(z.norm()));
            for (k, (z0, z1)) in h0.iter().zip(&h1).enumerate() {
                let order = (k + 1) as f64;
                let expect = z0 * Complex::from_polar(1.0, sigma * order * angle);
                prop_assert!((z1 - expect).norm() <= 1e-12 * size, "force {c} order {order}: {z1} vs {expect}");
            }
        }
    }

    /// SPEC §10: a reverse run equals the forward run of the mirrored tire (every
    /// angle negated): Fz equal, Fx and My of flipped sign, harmonic by harmonic.
    #[test]
    fn reverse_is_the_forward_run_of_the_mirror_image(
        a in geometric(),
        mass in 0.0..0.05_f64,
        theta_a in -PI..PI,
        counterbalance in any::<bool>(),
        drum in any::<bool>(),
    ) {
        let nu = NonUniformity {
            unbalance: Some(Unbalance { mass, angle: theta_a, radius: None, lateral_offset: 0.0 }),
            counterbalance: counterbalance.into(),
            ..a
        };
        let mirror = NonUniformity {
            runout: mirrored(&nu.runout),
            rim_runout: mirrored(&nu.rim_runout),
            mounting_angle: -nu.mounting_angle,
            stiffness: mirrored(&nu.stiffness),
            unbalance: Some(Unbalance { mass, angle: -theta_a, radius: None, lateral_offset: 0.0 }),
            counterbalance: counterbalance.into(),
            lateral: Default::default(),
        };
        let rev = model(drum, true).response(&nu).unwrap();
        let fwd = model(drum, false).response(&mirror).unwrap();
        for (c, sign) in [(0, -1.0), (1, 1.0), (2, -1.0)] {
            let ((mr, hr), (mf, hf)) = (complex(&rev, c), complex(&fwd, c));
            prop_assert!(relative_eq!(mr, sign * mf, max_relative = 1e-12, epsilon = 1e-9), "mean {c}: {mr} vs {mf}");
            let size = hf.iter().fold(0.0_f64, |s, z| s.max(z.norm()));
            prop_assert!(size > 0.0);
            for (zr, zf) in hr.iter().zip(&hf) {
                prop_assert!((zr - zf * sign).norm() <= 1e-12 * size, "force {c}: {zr} vs {}", zf * sign);
            }
        }
    }
}
