//! The periodic start and the shooting-jump policy of the time loop
//! ([`super::Start::Periodic`]): the belt starts on the periodic motion the linear
//! model predicts, and what is left of the transient is removed by Newton steps on
//! the belt's periodic orbit at revolution boundaries, taken only when they pay.

use nalgebra::{Matrix6, Vector3, Vector6};

use super::steady::complex_harmonics;
use crate::error::Result;
use crate::nonuniformity::NonUniformity;
use crate::rigid_ring::Newmark;
use crate::setup::Setup;

/// Belt position and velocity at t = 0 on the periodic motion the linear model
/// predicts for `nu` (all orders present in it, and the mean).
pub(super) fn periodic_start(
    setup: &Setup,
    nu: &NonUniformity,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let runout = nu.assembly_runout();
    let orders = [
        runout.cos.len(),
        runout.sin.len(),
        nu.stiffness.cos.len(),
        nu.stiffness.sin.len(),
    ]
    .into_iter()
    .max()
    .unwrap_or(0)
    .saturating_sub(1)
    .max(1);
    let model = crate::linear::LinearModel::new(setup, orders)?;
    let belt = model.belt_response(nu)?;
    let mut q = belt.mean;
    let mut v = Vector3::zeros();
    // q(psi) = mean + Re[sum_k X_k e^{i k psi}], psi = |omega| t (the running direction)
    for (i, x) in belt.phasors.iter().enumerate() {
        let kw = (i + 1) as f64 * setup.omega.abs();
        for r in 0..3 {
            q[r] += x[r].re;
            v[r] -= kw * x[r].im;
        }
    }
    Ok((q, v))
}

/// The shooting correction of the periodic start: a Newton step on the periodic
/// orbit of the belt. The contact is quasi-static, so a revolution run from the belt
/// state `x0 = (q, v)` ending at `x1` is a map `x1 = P(x0)` whose fixed point is the
/// steady state; linearised about it, `P(x0 + d) ~ x1 + Phi d` with `Phi` the
/// one-revolution transition of the free linearised belt (Newmark with the setup's
/// contact Jacobian, [`Newmark::transition`]), so `x* = x0 + (I - Phi)^-1 (x1 - x0)`.
#[derive(Debug)]
pub(super) struct Shooting<'a> {
    nm: &'a Newmark,
    per_rev: usize,
    /// `(I - Phi)`, LU-factorised; `None` if singular (an undamped belt turning at
    /// one of its own frequencies: no correction then).
    lu: Option<nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>>,
    /// Size (largest weighted harmonic) of the transient the last jump removed.
    last_removed: f64,
    /// Jumps made.
    pub(super) jumps: usize,
}

impl<'a> Shooting<'a> {
    pub(super) fn new(nm: &'a Newmark, per_rev: usize) -> Self {
        let lu = (Matrix6::identity() - nm.transition(per_rev)).lu();
        let lu = lu.is_invertible().then_some(lu);
        Shooting {
            nm,
            per_rev,
            lu,
            last_removed: f64::INFINITY,
            jumps: 0,
        }
    }

    /// Spindle Fx, Fz, My over one revolution (the `per_rev` samples of a history
    /// revolution, the start state first) of the free linearised belt started from
    /// the state `(dq, dv)`.
    fn transient(&self, dq: Vector3<f64>, dv: Vector3<f64>) -> [Vec<f64>; 3] {
        let ring = self.nm.ring();
        let mut out = [
            Vec::with_capacity(self.per_rev),
            Vec::with_capacity(self.per_rev),
            Vec::with_capacity(self.per_rev),
        ];
        let mut s = self.nm.free_state(dq, dv);
        for j in 0..self.per_rev {
            if j > 0 {
                s = self.nm.free_step(&s);
            }
            let f = ring.rim_force(&s.q, &s.v);
            out[0].push(-f[0]);
            out[1].push(f[1]);
            out[2].push(f[2]);
        }
        out
    }

    /// Largest weighted complex harmonic 1..=`nh` of three spindle-force signals (the
    /// steady criterion's measure: My as a force at the ring radius).
    fn harmonic_size(&self, f: &[Vec<f64>; 3], nh: usize, radius: f64) -> f64 {
        let w = [1.0, 1.0, 1.0 / radius];
        (0..3)
            .flat_map(|c| {
                complex_harmonics(&f[c], self.per_rev, nh)
                    .into_iter()
                    .map(move |(a, b)| w[c] * a.hypot(b))
            })
            .fold(0.0, f64::max)
    }

    /// The Newton step on the periodic orbit: `x* = x0 + (I - Phi)^-1 (x1 - x0)` for a
    /// revolution run from `x0` to `x1`; `None` when `I - Phi` is singular.
    fn fixed_point(
        &self,
        x0: (Vector3<f64>, Vector3<f64>),
        x1: (Vector3<f64>, Vector3<f64>),
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let lu = self.lu.as_ref()?;
        let r = Vector6::from_fn(|i, _| {
            if i < 3 {
                x1.0[i] - x0.0[i]
            } else {
                x1.1[i - 3] - x0.1[i - 3]
            }
        });
        let d = lu.solve(&r)?;
        let q = x0.0 + d.fixed_rows::<3>(0);
        let v = x0.1 + d.fixed_rows::<3>(3);
        Some((q, v))
    }

    /// The corrected state for a revolution run from `x0` to `x1`, or `None` when a
    /// jump is not worth it. With `x*` the corrected state, the revolution just run
    /// carried the transient of the error `x0 - x*` and the next one would carry that
    /// of `x1 - x*` (linearised); the jump is made when
    /// - without it, the next revolution is predicted to disagree with this one: the
    ///   harmonics of the difference of the two transients exceed a fifth of
    ///   `allowed` (otherwise the jump would cost a revolution: none is compared
    ///   across it; a fifth keeps what is left of the transient in the analysed
    ///   window to about a third of the steady tolerance),
    /// - the transient it removes is not negligible (its harmonics above 5 % of
    ///   `allowed`; at low speed the belt forgets its start within a revolution and
    ///   `x* ~ x1`), and
    /// - that transient is at most a fifth of the one the previous jump removed (the
    ///   Newton iteration converges). Otherwise shooting stops for the run and the
    ///   transient is left to decay: where the linearised `Phi` is poor (nodes leaving
    ///   the contact near lift-off: each jump shrank the transient by only 0.6-1.4x)
    ///   every jump would cost a revolution, none being compared across a jump, for
    ///   less than the plain decay gives.
    pub(super) fn correction(
        &mut self,
        x0: (Vector3<f64>, Vector3<f64>),
        x1: (Vector3<f64>, Vector3<f64>),
        nh: usize,
        radius: f64,
        allowed: f64,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (q, v) = self.fixed_point(x0, x1)?;
        let next = self.transient(x1.0 - q, x1.1 - v);
        let removed = self.harmonic_size(&next, nh, radius);
        if !removed.is_finite() || removed > 0.2 * self.last_removed {
            // the last jump did not converge the orbit (a Newton step on a good Phi
            // shrinks the transient 12-400x per jump on the paper tire): Phi is poor
            // here, so no more jumps; the transient decays by itself
            self.lu = None;
            return None;
        }
        if removed <= 0.05 * allowed {
            return None;
        }
        let last = self.transient(x0.0 - q, x0.1 - v);
        let change = [0, 1, 2].map(|c| {
            next[c]
                .iter()
                .zip(&last[c])
                .map(|(a, b)| a - b)
                .collect::<Vec<f64>>()
        });
        if self.harmonic_size(&change, nh, radius) <= 0.2 * allowed {
            return None;
        }
        self.last_removed = removed;
        Some((q, v))
    }
}

/// The error of a run whose tread really lifts off the road: it names what the user

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Tire;
    use crate::rigid_ring::{RigidRing, RingState};
    use nalgebra::Matrix3;

    /// A damped belt with a stiff contact coupling, forced by a force periodic over
    /// `per_rev` steps: one revolution of `Newmark::step` from `(q, v)`.
    /// The contact Jacobian of the belt (a made-up stiff coupling).
    fn jac() -> Matrix3<f64> {
        Matrix3::new(-3e4, 1e3, 2e3, 5e2, -2.5e5, -1e3, 4e3, 2e2, -6e3)
    }

    fn setup() -> (Newmark, usize, impl Fn(usize) -> Vector3<f64>) {
        let t = Tire::paper_205_55r16();
        let ring = RigidRing::new(&t, 0.0, 0.3);
        let per_rev = 400;
        let nm = Newmark::new(ring, jac(), 1e-4).unwrap();
        let w = 2.0 * std::f64::consts::PI / per_rev as f64;
        let force = move |j: usize| {
            let p = w * j as f64;
            Vector3::new(30.0 * p.cos(), 80.0 * (2.0 * p).sin(), 5.0 * p.sin())
        };
        (nm, per_rev, force)
    }

    fn revolution(
        nm: &Newmark,
        per_rev: usize,
        force: &impl Fn(usize) -> Vector3<f64>,
        q: Vector3<f64>,
        v: Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        // the linear contact force J q of the free belt plus the forcing
        let total = |s: &RingState, j: usize| jac() * s.q + force(j);
        let mut s = nm.initial(q, v, jac() * q + force(0));
        for j in 1..=per_rev {
            s = nm.step(&s, &total(&s, j));
        }
        (s.q, s.v)
    }

    #[test]
    fn one_newton_step_lands_on_the_periodic_orbit_of_a_linear_belt() {
        // the belt model is linear here, so the Newton step is exact: a revolution
        // from the corrected state ends where it started
        let (nm, per_rev, force) = setup();
        let sh = Shooting::new(&nm, per_rev);
        let x0 = (
            Vector3::new(1e-3, -2e-3, 0.01),
            Vector3::new(0.1, 0.0, -0.5),
        );
        let x1 = revolution(&nm, per_rev, &force, x0.0, x0.1);
        let (q, v) = sh.fixed_point(x0, x1).unwrap();
        let (q2, v2) = revolution(&nm, per_rev, &force, q, v);
        let moved = (q2 - q).abs().max() + 1e-3 * (v2 - v).abs().max();
        let start = (x1.0 - x0.0).abs().max() + 1e-3 * (x1.1 - x0.1).abs().max();
        assert!(start > 1e-5, "{start:e}");
        assert!(moved < 1e-9 * start, "{moved:e} vs {start:e}");
    }

    #[test]
    fn no_jump_on_the_orbit_and_a_jump_far_from_it() {
        let (nm, per_rev, force) = setup();
        let mut sh = Shooting::new(&nm, per_rev);
        let x0 = (
            Vector3::new(1e-3, -2e-3, 0.01),
            Vector3::new(0.1, 0.0, -0.5),
        );
        let x1 = revolution(&nm, per_rev, &force, x0.0, x0.1);
        let jump = sh.correction(x0, x1, 10, 0.32, 1e-3);
        assert!(jump.is_some());
        let (q, v) = jump.unwrap();
        let x2 = revolution(&nm, per_rev, &force, q, v);
        // started on the orbit: nothing is left to remove
        assert!(sh.correction((q, v), x2, 10, 0.32, 1e-3).is_none());
        assert!(sh.lu.is_some());
    }
}
