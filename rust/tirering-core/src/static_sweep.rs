//! The coupled static states of one tire at several (load, speed) points in one call
//! (SPEC §5, §11): the model side of a fit's spindle targets — deflection, tangent
//! vertical stiffness, contact length, R_e and the coupled rigid-ring frequencies — with
//! the points solved in parallel (rayon) on the current pool.

use rayon::prelude::*;

use crate::contact::ContactOptions;
use crate::error::{Error, Result};
use crate::limits::MAX_STATIC_POINTS;
use crate::params::Tire;
use crate::rigid_ring::RigidRing;
use crate::setup::Setup;

/// What a fit compares with the measurements at one (load, speed) point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPoint {
    /// Nominal load (N).
    pub load: f64,
    /// Travel speed (m/s).
    pub speed: f64,
    /// Spindle height: rim centre to road (m).
    pub loaded_radius: f64,
    /// Effective rolling radius R_e (m).
    pub effective_radius: f64,
    /// Contact length R_e (phi_exit - phi_entry) (m).
    pub contact_length: f64,
    /// Tangent vertical stiffness at the fixed spindle (N/m),
    /// [`Setup::tangent_vertical_stiffness`].
    pub tangent_vertical_stiffness: f64,
    /// Undamped coupled rigid-ring frequencies on the fixed spindle, ascending (Hz).
    pub coupled_frequencies_hz: [f64; 3],
}

impl StaticPoint {
    /// The point of one coupled static state.
    pub fn of(setup: &Setup) -> Result<StaticPoint> {
        let w = RigidRing::new(&setup.tire, 0.0, setup.effective_radius)
            .coupled_frequencies(&setup.jacobian);
        Ok(StaticPoint {
            load: setup.load,
            speed: setup.speed,
            loaded_radius: setup.loaded_radius,
            effective_radius: setup.effective_radius,
            contact_length: setup.solution.contact_length,
            tangent_vertical_stiffness: setup.tangent_vertical_stiffness()?,
            coupled_frequencies_hz: w.map(|x| x / (2.0 * std::f64::consts::PI)),
        })
    }
}

/// [`StaticPoint`]s of `tire` at each `(load, speed)` of `points` (N, m/s), in their
/// order, solved in parallel; each is [`Setup::new`] on its own, so the answer does not
/// depend on the thread count. The first failing point (in `points` order) is the error.
pub fn static_points(
    tire: &Tire,
    points: &[(f64, f64)],
    opts: &ContactOptions,
) -> Result<Vec<StaticPoint>> {
    if points.is_empty() || points.len() > MAX_STATIC_POINTS {
        return Err(Error::invalid(
            "loads",
            points.len() as f64,
            format!("1 to {MAX_STATIC_POINTS} (load, speed) points"),
        ));
    }
    tire.validate()?;
    opts.validate()?;
    let results: Vec<Result<StaticPoint>> = points
        .par_iter()
        .map(|&(load, speed)| {
            crate::interrupt::check()?;
            StaticPoint::of(&Setup::new(tire, load, speed, opts)?)
        })
        .collect();
    results.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implicit_tangent_stiffness_matches_two_coupled_equilibria() {
        let t = Tire::paper_205_55r16();
        let opts = ContactOptions::default();
        for load in [1500.0, 4000.0, 8000.0] {
            let s = Setup::new(&t, load, 0.0, &opts).unwrap();
            let implicit = s.tangent_vertical_stiffness().unwrap();
            let differences = s.tangent_vertical_stiffness_by_differences().unwrap();
            assert!(
                (implicit / differences - 1.0).abs() < 1e-6,
                "{load} N: {implicit} vs {differences}"
            );
            // the rim spring is in series: below k_bz, and positive
            assert!(implicit > 0.0 && implicit < t.k_bz);
        }
    }

    #[test]
    fn points_equal_one_setup_each_in_order() {
        let t = Tire::paper_205_55r16();
        let opts = ContactOptions::default();
        let points = [(5000.0, 0.0), (2000.0, 0.0), (4000.0, 20.0)];
        let batch = static_points(&t, &points, &opts).unwrap();
        for (p, &(load, speed)) in batch.iter().zip(&points) {
            let one = StaticPoint::of(&Setup::new(&t, load, speed, &opts).unwrap()).unwrap();
            assert_eq!(*p, one);
        }
        // deflection grows with load
        assert!(batch[1].loaded_radius > batch[0].loaded_radius);
    }

    #[test]
    fn bad_points_are_errors_naming_the_input() {
        let t = Tire::paper_205_55r16();
        let opts = ContactOptions::default();
        let err = static_points(&t, &[], &opts).unwrap_err();
        assert!(err.to_string().contains("loads"), "{err}");
        let err = static_points(&t, &[(4000.0, 0.0), (-1.0, 0.0)], &opts).unwrap_err();
        assert!(err.to_string().contains("load"), "{err}");
    }
}
