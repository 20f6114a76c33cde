//! The test machine (SPEC §10, §13): the road wheel the tire is pressed against — a
//! drum of radius R_d or the flat road — the direction of rotation, and the spindle's
//! alignment (steer and camber misalignment, fixed to the machine).
//!
//! The drum's geometry itself (where a stuck tread tip sits) lives in the tread law,
//! [`crate::contact::Road::tip`]; this module holds the machine's description, its
//! validation and the sign a direction gives the spin.
//!
//! Geometric bound on the drum radius [C]: a stuck tip of window node phi sits on the
//! drum at the arc s = R_e phi from the contact centre, drum angle s / R_d. The tread
//! law describes a contact only while that point lies on the half of the drum that
//! faces the wheel, |s| / R_d < pi/2: beyond it the drum surface turns away below its
//! equator (and past pi it comes back up behind, where the law would find a second,
//! spurious contact). Every node of the window is evaluated, so the bound is taken
//! over the whole window with the largest possible R_e, the free radius R + h0:
//! `R_d >= 2 (R + h0) window / pi` (0.0847 m for the paper's tire and the default
//! ±0.4 rad window; real machines use 0.4267 m and up).

use std::f64::consts::FRAC_PI_2;

use crate::error::{Error, Result};
use crate::nonuniformity::MAX_LATERAL_ANGLE;
use crate::params::Tire;

/// Direction of rotation on the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Direction {
    /// Spin in +theta: material moves toward +phi, the leading edge is at phi < 0.
    #[default]
    Forward,
    /// Spin in -theta: material moves toward -phi, the leading edge is at phi > 0.
    Reverse,
}

impl Direction {
    /// +1 forward, -1 reverse: the sign of the spin omega.
    pub fn sign(self) -> f64 {
        match self {
            Direction::Forward => 1.0,
            Direction::Reverse => -1.0,
        }
    }

    /// The direction of a signed spin (omega = 0 counts as forward).
    pub fn of_spin(omega: f64) -> Direction {
        if omega < 0.0 {
            Direction::Reverse
        } else {
            Direction::Forward
        }
    }

    /// Name used by the API: "forward" or "reverse".
    pub fn name(self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Reverse => "reverse",
        }
    }

    /// Parse "forward" / "reverse".
    pub fn parse(s: &str) -> Result<Direction> {
        match s {
            "forward" => Ok(Direction::Forward),
            "reverse" => Ok(Direction::Reverse),
            _ => Err(Error::invalid(
                "direction",
                f64::NAN,
                format!("'forward' or 'reverse' (got {s:?})"),
            )),
        }
    }
}

/// The machine: road wheel, direction of rotation and spindle alignment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Machine {
    /// Drum radius R_d (m); `None` is the flat road.
    pub drum_radius: Option<f64>,
    /// Direction of rotation.
    pub direction: Direction,
    /// Spindle steer misalignment alpha_m (rad, about +Z, a steer angle like ply
    /// steer's; SPEC §13): adds `alpha_m X` to every tread base position y_base.
    /// Fixed to the machine: it does not turn with the tire or flip with it.
    pub steer: f64,
    /// Spindle camber misalignment gamma_m (rad, about +X, like conicity's
    /// pseudo-camber): adds `-gamma_m X^2 / (2 R0)` to every y_base.
    pub camber: f64,
}

impl Machine {
    /// The flat road, forward, aligned.
    pub const FLAT: Machine = Machine {
        drum_radius: None,
        direction: Direction::Forward,
        steer: 0.0,
        camber: 0.0,
    };

    /// True when the spindle is aligned (no steer, no camber).
    pub fn is_aligned(&self) -> bool {
        self.steer == 0.0 && self.camber == 0.0
    }

    /// The smallest drum radius the tread law accepts for `tire` and a node window of
    /// half-width `window` (rad): `2 (R + h0) window / pi` (module docs).
    pub fn min_drum_radius(tire: &Tire, window: f64) -> f64 {
        tire.free_radius() * window / FRAC_PI_2
    }

    /// Check the drum radius: finite, > 0 and at least [`Machine::min_drum_radius`];
    /// the alignment angles finite and within +-[`MAX_LATERAL_ANGLE`] rad.
    pub fn validate(&self, tire: &Tire, window: f64) -> Result<()> {
        for (name, a) in [("steer", self.steer), ("camber", self.camber)] {
            if !(a.is_finite() && a.abs() <= MAX_LATERAL_ANGLE) {
                return Err(Error::invalid(
                    name,
                    a,
                    format!(
                        "|{name}| <= {MAX_LATERAL_ANGLE} rad (degrees? give radians: 0.2 deg is 3.5e-3 rad)"
                    ),
                ));
            }
        }
        let Some(rd) = self.drum_radius else {
            return Ok(());
        };
        let bound = Self::min_drum_radius(tire, window);
        if !(rd.is_finite() && rd >= bound) {
            return Err(Error::invalid(
                "drum_radius",
                rd,
                format!(
                    "finite and >= 2 (R + h0) window / pi = {bound:.4} m (the window's stuck \
                     tips must lie on the half of the drum facing the wheel), or None for the \
                     flat road"
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drum_radius_bound_and_validation() {
        let tire = Tire::paper_205_55r16();
        let bound = Machine::min_drum_radius(&tire, 0.4);
        assert!((bound - 2.0 * 0.3325 * 0.4 / std::f64::consts::PI).abs() < 1e-15);
        let m = |rd: f64| Machine {
            drum_radius: Some(rd),
            direction: Direction::Reverse,
            ..Machine::FLAT
        };
        assert!(m(0.4267).validate(&tire, 0.4).is_ok());
        assert!(m(1.001 * bound).validate(&tire, 0.4).is_ok());
        for bad in [0.999 * bound, 0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = m(bad).validate(&tire, 0.4).unwrap_err();
            assert!(err.to_string().contains("drum_radius"), "{err}");
        }
        assert!(Machine::FLAT.validate(&tire, 0.4).is_ok());
        assert!(Machine::FLAT.is_aligned());
        let aligned = |steer: f64, camber: f64| Machine {
            steer,
            camber,
            ..Machine::FLAT
        };
        assert!(aligned(-0.1, 0.05).validate(&tire, 0.4).is_ok());
        for (bad, name) in [
            ((0.2, 0.0), "steer"),
            ((0.0, -3.0), "camber"),
            ((f64::NAN, 0.0), "steer"),
        ] {
            let err = aligned(bad.0, bad.1).validate(&tire, 0.4).unwrap_err();
            assert_eq!(err.parameter(), Some(name));
            assert!(err.to_string().contains("degrees?"), "{err}");
        }
    }

    #[test]
    fn direction_names_and_signs() {
        for d in [Direction::Forward, Direction::Reverse] {
            assert_eq!(Direction::parse(d.name()).unwrap(), d);
            assert_eq!(Direction::of_spin(d.sign() * 3.0), d);
        }
        assert!(Direction::parse("backward").is_err());
    }
}
