//! The rigid belt ring on the rim springs (SPEC §5): three DOFs relative to the rim
//! in the fixed frame, `q = [x_b, z_b, theta_b]` (model axes: x rearward, z up,
//! theta in the spin sense), time-stepped by implicit Newmark (average acceleration).
//!
//! `M q'' + C q' + K q = F(t)` with `M = diag(m_b + m_a, m_b + m_a, I_b + m_a R_ua^2)`,
//! `C = diag(c_bx, c_bz, c_bt)`, `K = diag(k_bx, k_bz, k_bt)`. The contact force enters
//! linearised about the frozen state of each step, `F_c(q) ~ F_c(q_n) + J (q - q_n)`, so
//! the step matrix uses `K - J`; without contact the scheme conserves the energy of
//! the undamped ring exactly.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::params::Tire;

/// Mass, damping and stiffness of the belt on its rim springs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidRing {
    /// Diagonal of M: belt mass plus unbalance (x, z) and inertia (theta).
    pub mass: Vector3<f64>,
    /// Diagonal of C.
    pub damping: Vector3<f64>,
    /// Diagonal of K.
    pub stiffness: Vector3<f64>,
}

impl RigidRing {
    /// The belt of `tire`, carrying an unbalance mass `m_a` at radius `r_ua`. Damping
    /// `c = 2 zeta sqrt(k m)` uses the belt mass alone (a property of the tire).
    pub fn new(tire: &Tire, m_a: f64, r_ua: f64) -> Self {
        RigidRing {
            mass: Vector3::new(tire.m_b + m_a, tire.m_b + m_a, tire.i_b + m_a * r_ua * r_ua),
            damping: Vector3::new(tire.c_bx(), tire.c_bz(), tire.c_bt()),
            stiffness: Vector3::new(tire.k_bx, tire.k_bz, tire.k_bt),
        }
    }

    /// Spring plus damper force on the rim, `K q + C v` (model axes).
    pub fn rim_force(&self, q: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        self.stiffness.component_mul(q) + self.damping.component_mul(v)
    }

    /// Kinetic plus spring energy.
    pub fn energy(&self, q: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
        0.5 * (self.mass.component_mul(v).dot(v) + self.stiffness.component_mul(q).dot(q))
    }

    /// Angular frequencies (rad/s) of the undamped modes with an added stiffness
    /// `-jac` (the contact), sorted; complex roots are reported by modulus.
    pub fn coupled_frequencies(&self, jac: &Matrix3<f64>) -> [f64; 3] {
        let a = Matrix3::from_diagonal(&self.mass.map(|m| 1.0 / m))
            * (Matrix3::from_diagonal(&self.stiffness) - jac);
        let ev = a.complex_eigenvalues();
        let mut w = [
            ev[0].norm().sqrt(),
            ev[1].norm().sqrt(),
            ev[2].norm().sqrt(),
        ];
        w.sort_by(f64::total_cmp);
        w
    }
}

/// State of the belt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingState {
    /// Displacement q.
    pub q: Vector3<f64>,
    /// Velocity.
    pub v: Vector3<f64>,
    /// Acceleration.
    pub a: Vector3<f64>,
}

/// Newmark average-acceleration stepper for a fixed step and linearised contact.
#[derive(Debug, Clone)]
pub struct Newmark {
    ring: RigidRing,
    jac: Matrix3<f64>,
    dt: f64,
    k_eff_inv: Matrix3<f64>,
}

impl Newmark {
    /// A stepper with step `dt` (s) for `ring` plus the contact Jacobian `jac = dF_c/dq`.
    pub fn new(ring: RigidRing, jac: Matrix3<f64>, dt: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid("dt", dt, "finite and > 0 s"));
        }
        let k_eff = Matrix3::from_diagonal(&ring.stiffness) - jac
            + Matrix3::from_diagonal(&(ring.damping * (2.0 / dt) + ring.mass * (4.0 / (dt * dt))));
        let k_eff_inv = k_eff
            .try_inverse()
            .ok_or_else(|| Error::invalid("dt", dt, "a step whose Newmark matrix is regular"))?;
        Ok(Newmark {
            ring,
            jac,
            dt,
            k_eff_inv,
        })
    }

    /// The ring.
    pub fn ring(&self) -> &RigidRing {
        &self.ring
    }

    /// Consistent initial acceleration for force `f` (total, at the initial state).
    pub fn initial(&self, q: Vector3<f64>, v: Vector3<f64>, f: Vector3<f64>) -> RingState {
        let r = f - self.ring.rim_force(&q, &v);
        RingState {
            q,
            v,
            a: r.component_div(&self.ring.mass),
        }
    }

    /// Advance one step. `f_frozen` is the total external force at t_{n+1} evaluated
    /// with the ring frozen at `s.q` (contact at the old position plus unbalance at
    /// the new time); the linear correction `J (q_{n+1} - q_n)` is added implicitly.
    pub fn step(&self, s: &RingState, f_frozen: &Vector3<f64>) -> RingState {
        let dt = self.dt;
        let m = &self.ring.mass;
        let c = &self.ring.damping;
        let rhs = f_frozen - self.jac * s.q
            + m.component_mul(&(s.q * (4.0 / (dt * dt)) + s.v * (4.0 / dt) + s.a))
            + c.component_mul(&(s.q * (2.0 / dt) + s.v));
        let q = self.k_eff_inv * rhs;
        let v = (q - s.q) * (2.0 / dt) - s.v;
        let a = (q - s.q) * (4.0 / (dt * dt)) - s.v * (4.0 / dt) - s.a;
        RingState { q, v, a }
    }

    /// One step of the linearised belt without forcing: the contact force is `J q`
    /// (the contact's linear part about the static state), nothing else acts.
    pub fn free_step(&self, s: &RingState) -> RingState {
        self.step(s, &(self.jac * s.q))
    }

    /// The free linearised belt started from displacement `q` and velocity `v` (with
    /// its consistent acceleration).
    pub fn free_state(&self, q: Vector3<f64>, v: Vector3<f64>) -> RingState {
        self.initial(q, v, self.jac * q)
    }

    /// Transition matrix of `steps` [`Newmark::free_step`]s on the state `(q, v)`:
    /// column i is where the unit state e_i ends. Over one revolution this is the
    /// monodromy of the belt's transient about a periodic motion (the contact is
    /// quasi-static, so the belt's six states are all the memory the run has).
    pub fn transition(&self, steps: usize) -> Matrix6<f64> {
        let mut phi = Matrix6::zeros();
        for i in 0..6 {
            let e = Vector6::from_fn(|r, _| if r == i { 1.0 } else { 0.0 });
            let mut s = self.free_state(e.fixed_rows::<3>(0).into(), e.fixed_rows::<3>(3).into());
            for _ in 0..steps {
                s = self.free_step(&s);
            }
            phi.fixed_view_mut::<3, 1>(0, i).copy_from(&s.q);
            phi.fixed_view_mut::<3, 1>(3, i).copy_from(&s.v);
        }
        phi
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The paper tire's belt without damping or unbalance.
    fn undamped_ring() -> RigidRing {
        let t = Tire {
            zeta_bx: 0.0,
            zeta_bz: 0.0,
            zeta_bt: 0.0,
            ..Tire::paper_205_55r16()
        };
        RigidRing::new(&t, 0.0, 0.33)
    }

    #[test]
    fn undamped_free_vibration_conserves_energy() {
        let ring = undamped_ring();
        let nm = Newmark::new(ring, Matrix3::zeros(), 1e-4).unwrap();
        let mut s = nm.initial(
            Vector3::new(1e-3, -2e-3, 0.01),
            Vector3::new(0.1, 0.0, -1.0),
            Vector3::zeros(),
        );
        let e0 = ring.energy(&s.q, &s.v);
        for _ in 0..20000 {
            s = nm.step(&s, &Vector3::zeros());
        }
        assert_relative_eq!(ring.energy(&s.q, &s.v), e0, max_relative = 1e-10);
    }

    #[test]
    fn transition_of_the_undamped_ring_is_the_newmark_rotation() {
        // average-acceleration Newmark turns the undamped oscillator's phase by
        // 2 atan(w dt / 2) per step and keeps its amplitude: a closed form of the map
        let ring = undamped_ring();
        let (dt, steps) = (1.5e-4, 616);
        let phi = Newmark::new(ring, Matrix3::zeros(), dt)
            .unwrap()
            .transition(steps);
        for i in 0..3 {
            let w = (ring.stiffness[i] / ring.mass[i]).sqrt();
            let th = steps as f64 * 2.0 * (w * dt / 2.0).atan();
            let expect = [[th.cos(), th.sin() / w], [-w * th.sin(), th.cos()]];
            for (r, row) in expect.iter().enumerate() {
                for (c, x) in row.iter().enumerate() {
                    let got = phi[(i + 3 * r, i + 3 * c)];
                    assert!(
                        (got - x).abs() < 1e-9 * (1.0 + x.abs()),
                        "{i} {r} {c}: {got} {x}"
                    );
                }
            }
            // the DOFs are uncoupled without contact
            for j in (0..3).filter(|&j| j != i) {
                assert_eq!(phi[(i, j)], 0.0);
                assert_eq!(phi[(i + 3, j + 3)], 0.0);
            }
        }
    }

    #[test]
    fn transition_composes_over_revolutions() {
        // with contact coupling and damping: two revolutions are the first one squared
        let t = Tire::paper_205_55r16();
        let ring = RigidRing::new(&t, 0.01, 0.3);
        let jac = Matrix3::new(-3e4, 1e3, 2e3, 5e2, -2.5e5, -1e3, 4e3, 2e2, -6e3);
        let nm = Newmark::new(ring, jac, 1e-4).unwrap();
        let one = nm.transition(300);
        let two = nm.transition(600);
        let err = (two - one * one).abs().max();
        assert!(err < 1e-10 * (1.0 + two.abs().max()), "{err:e}");
        assert!(one.iter().all(|x| x.is_finite()) && one.abs().max() > 1e-3);
    }

    #[test]
    fn free_frequencies_without_contact_are_sqrt_k_over_m() {
        let t = Tire::paper_205_55r16();
        let ring = RigidRing::new(&t, 0.0, 0.33);
        let w = ring.coupled_frequencies(&Matrix3::zeros());
        let mut expect = [
            (t.k_bx / t.m_b).sqrt(),
            (t.k_bz / t.m_b).sqrt(),
            (t.k_bt / t.i_b).sqrt(),
        ];
        expect.sort_by(f64::total_cmp);
        for i in 0..3 {
            assert_relative_eq!(w[i], expect[i], max_relative = 1e-12);
        }
    }
}
