//! Properties of the time-stepping rolling model on random cases: a uniform tire
//! gives constant spindle forces, a small run-out's Fz H1 doubles with it (first order),
//! and turning the run-out pattern by an angle turns the H1 phase by that angle.
//! Each case is a full simulation, so the case counts are small.

use std::f64::consts::PI;

use approx::relative_eq;
use nalgebra::Complex;
use proptest::prelude::*;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{Fourier, NonUniformity};
use tirering_core::rolling::{RollingOptions, Setup, Simulation, simulate_cases};
use tirering_core::uniformity::Harmonic;

fn setup(load: f64, kmh: f64, drum: bool, reverse: bool) -> Setup {
    let opts = ContactOptions {
        machine: Machine {
            drum_radius: drum.then_some(0.4267),
            direction: if reverse {
                Direction::Reverse
            } else {
                Direction::Forward
            },
            steer: 0.0,
            camber: 0.0,
        },
        ..ContactOptions::default()
    };
    Setup::new(&Tire::paper_205_55r16(), load, kmh / 3.6, &opts).unwrap()
}

fn runout(amplitude: f64, angle: f64) -> NonUniformity {
    NonUniformity {
        runout: Fourier::harmonic(1, amplitude, angle),
        ..NonUniformity::uniform()
    }
}

/// Time-stepping runs of two order-1 run-outs `(amplitude, angle)` on one setup.
fn pair(s: &Setup, a: (f64, f64), b: (f64, f64)) -> (Simulation, Simulation) {
    let mut runs = simulate_cases(
        s,
        &[runout(a.0, a.1), runout(b.0, b.1)],
        &RollingOptions::default(),
    )
    .into_iter()
    .map(|r| r.unwrap());
    let first = runs.next().unwrap();
    (first, runs.next().unwrap())
}

/// Phase difference wrapped to (-pi, pi].
fn wrap(d: f64) -> f64 {
    PI - (PI - d).rem_euclid(2.0 * PI)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3))]

    /// No non-uniformity: the spindle forces stay at their static values, Fz at the
    /// load, every harmonic nil (to the contact tolerance, ~1e-10 m x stiffness;
    /// measured <= 4e-9 of the load peak to peak).
    #[test]
    fn uniform_tire_gives_constant_forces(
        load in 2000.0..6000.0_f64,
        kmh in 20.0..160.0_f64,
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        let s = setup(load, kmh, drum, reverse);
        let run = simulate_cases(&s, &[NonUniformity::uniform()], &RollingOptions::default())
            .pop()
            .unwrap()
            .unwrap();
        for (name, trace) in [("fx", &run.fx), ("fz", &run.fz), ("my", &run.my)] {
            let lo = trace.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = trace.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(hi.is_finite() && lo.is_finite());
            prop_assert!(hi - lo <= 1e-7 * load, "{name}: {lo} .. {hi}");
        }
        prop_assert!(relative_eq!(run.fz_harmonics.0, load, max_relative = 1e-6));
        for h in run.fz_harmonics.1.iter().chain(&run.fx_harmonics.1) {
            prop_assert!(h.amplitude <= 1e-7 * load, "{h:?}");
        }
    }

    /// Twice a small run-out gives twice its Fz H1 (the RFV) with the same phase, to
    /// first order. The defect has an O(Y) part (1.2e-3 of the ratio at Y = 44 um) and
    /// a floor from the discrete contact (nodes entering and leaving the patch: 7.2e-3
    /// at Y = 10 um, 140 km/h on the drum; the phase 3.4e-3 rad), asserted with about
    /// twice that margin. (The Fx H1 of so small a run-out, ~0.08 N, is dominated by
    /// that floor: 9 % and 0.19 rad off doubling at 10 um, so it is not asserted.)
    #[test]
    fn doubling_a_small_runout_doubles_h1(
        amplitude in 10e-6..60e-6_f64,
        angle in -PI..PI,
        kmh in 20.0..140.0_f64,
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        let (one, two) = pair(
            &setup(4000.0, kmh, drum, reverse),
            (amplitude, angle),
            (2.0 * amplitude, angle),
        );
        let (h1, h2) = (&one.fz_harmonics.1[0], &two.fz_harmonics.1[0]);
        prop_assert!(h1.amplitude > 0.0);
        let ratio = h2.amplitude / h1.amplitude;
        // floor and slope (1/m) of the relative defect
        let bound = 0.015 + 100.0 * amplitude;
        prop_assert!(
            (ratio / 2.0 - 1.0).abs() < bound,
            "H1 {} -> {} (ratio {ratio})", h1.amplitude, h2.amplitude
        );
        prop_assert!(
            wrap(h2.phase - h1.phase).abs() < bound,
            "phase {} vs {}", h1.phase, h2.phase
        );
    }

    /// Turning the run-out pattern by `a` (high point at theta_1 + a) turns the H1 of
    /// Fz and Fx by a: its phase moves by -sigma a (sigma = -1 in reverse, SPEC §7),
    /// the amplitude unchanged. The time step samples the turned run at other wheel
    /// angles and the nodes see the pattern at other places: measured to 4e-4 N on an
    /// H1 of 35 N (Fz) and 1 N (Fx) at 130 km/h on the drum; asserted to 2e-4 of the
    /// Fz H1 for both.
    #[test]
    fn rotating_the_runout_turns_the_h1_phase(
        amplitude in 0.1e-3..0.5e-3_f64,
        angle in -PI..PI,
        turn in -PI..PI,
        kmh in 20.0..140.0_f64,
        drum in any::<bool>(),
        reverse in any::<bool>(),
    ) {
        let (base, turned) = pair(
            &setup(4000.0, kmh, drum, reverse),
            (amplitude, angle),
            (amplitude, angle + turn),
        );
        let sigma = if reverse { -1.0 } else { 1.0 };
        // C_k = A_k e^{-i p_k}; the turned run's H1 is the base one times e^{i sigma a}
        let c = |h: &Harmonic| Complex::from_polar(h.amplitude, -h.phase);
        let scale = base.fz_harmonics.1[0].amplitude;
        prop_assert!(scale > 0.0);
        for (name, h0, h1) in [
            ("fz", &base.fz_harmonics.1[0], &turned.fz_harmonics.1[0]),
            ("fx", &base.fx_harmonics.1[0], &turned.fx_harmonics.1[0]),
        ] {
            let expect = c(h0) * Complex::from_polar(1.0, sigma * turn);
            prop_assert!(
                (c(h1) - expect).norm() <= 2e-4 * scale,
                "{name}: {h0:?} -> {h1:?} for a turn of {turn}"
            );
        }
    }
}
