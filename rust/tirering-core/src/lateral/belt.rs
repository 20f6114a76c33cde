//! The belt out of plane (SPEC §13): three DOFs relative to the rim, ISO axes,
//! `q = [y_b, gamma_b, psi_b]` (lateral translation along +Y, tilt about +X, yaw
//! about +Z), on the rim springs, with the gyroscopic coupling of the spinning belt:
//!
//! ```text
//! m_b y_b'' + c_by y_b' + k_by y_b                              = F_y
//! I_bx gamma_b'' + c_bg gamma_b' + k_bgamma gamma_b - I_b omega psi_b' = M_x
//! I_bz psi_b'' + c_bp psi_b' + k_bpsi psi_b + I_b omega gamma_b'      = M_z
//! ```
//!
//! (omega > 0 forward, < 0 in reverse; the gyroscopic terms are dH/dt of
//! H = I_b omega (Y - psi_b X + gamma_b Z)). Advanced by implicit Newmark (average
//! acceleration) with the contact linearised about the frozen state of each step,
//! `F(q) ~ F(q_n) + J (q - q_n)`, J changing from step to step with the patch.

use nalgebra::{Matrix3, Vector3};

use crate::params::Tire;
use crate::rigid_ring::RingState;

/// Mass, damping, gyroscopic and stiffness matrices of the belt out of plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralBelt {
    /// Diagonal of M: m_b, I_bx, I_bz.
    pub mass: Vector3<f64>,
    /// Diagonal of the rim–belt damping: c_by, c_bgamma, c_bpsi.
    pub damping: Vector3<f64>,
    /// Diagonal of K: k_by, k_bgamma, k_bpsi.
    pub stiffness: Vector3<f64>,
    /// I_b omega (kg m^2/s): the gyroscopic coupling of tilt and yaw.
    pub spin_momentum: f64,
}

impl LateralBelt {
    /// The belt of `tire` spinning at `omega` (rad/s, signed).
    pub fn new(tire: &Tire, omega: f64) -> Self {
        LateralBelt {
            mass: Vector3::new(tire.m_b, tire.i_bx, tire.i_bz),
            damping: Vector3::new(tire.c_by(), tire.c_bgamma(), tire.c_bpsi()),
            stiffness: Vector3::new(tire.k_by, tire.k_bgamma, tire.k_bpsi),
            spin_momentum: tire.i_b * omega,
        }
    }

    /// Velocity matrix: the damping plus the gyroscopic coupling (skew).
    pub fn velocity_matrix(&self) -> Matrix3<f64> {
        let h = self.spin_momentum;
        let mut c = Matrix3::from_diagonal(&self.damping);
        c[(1, 2)] = -h;
        c[(2, 1)] = h;
        c
    }

    /// Spring plus damper load on the rim `K q + C v` (the gyroscopic terms are the
    /// belt's own): `[F_y, M_x, M_z]` at the belt centre.
    pub fn rim_force(&self, q: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        self.stiffness.component_mul(q) + self.damping.component_mul(v)
    }

    /// Squared angular frequencies of the undamped free belt with the added stiffness
    /// `-jac` (the contact), from `det(K - J - w^2 M + i w G) = 0` for the tilt–yaw
    /// pair and `k - J_yy` over m for the translation (the pair taken uncoupled from
    /// it): `(w_y^2, w_slow^2, w_fast^2)`.
    pub fn frequencies_squared(&self, jac: &Matrix3<f64>) -> (f64, f64, f64) {
        let k = Matrix3::from_diagonal(&self.stiffness) - jac;
        let (m1, m2) = (self.mass[1], self.mass[2]);
        let (k1, k2) = (k[(1, 1)], k[(2, 2)]);
        let h = self.spin_momentum;
        // (k1 - w^2 m1)(k2 - w^2 m2) - h^2 w^2 = 0, a quadratic in w^2
        let a = m1 * m2;
        let b = -(k1 * m2 + k2 * m1 + h * h);
        let c = k1 * k2;
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        (
            k[(0, 0)] / self.mass[0],
            (-b - disc) / (2.0 * a),
            (-b + disc) / (2.0 * a),
        )
    }
}

/// Newmark average-acceleration stepper of the belt out of plane with a fixed step.
#[derive(Debug, Clone)]
pub struct LateralNewmark {
    belt: LateralBelt,
    dt: f64,
    /// The velocity matrix (damping plus gyroscopic).
    c: Matrix3<f64>,
    /// `K + 2 C / dt + 4 M / dt^2`, to which `-J` is added each step.
    k_base: Matrix3<f64>,
}

impl LateralNewmark {
    /// A stepper with step `dt` (s).
    pub fn new(belt: LateralBelt, dt: f64) -> Self {
        let c = belt.velocity_matrix();
        let k_base = Matrix3::from_diagonal(&belt.stiffness)
            + c * (2.0 / dt)
            + Matrix3::from_diagonal(&(belt.mass * (4.0 / (dt * dt))));
        LateralNewmark {
            belt,
            dt,
            c,
            k_base,
        }
    }

    /// The belt.
    pub fn belt(&self) -> &LateralBelt {
        &self.belt
    }

    /// Consistent initial acceleration for the total force `f` at the state.
    pub fn initial(&self, q: Vector3<f64>, v: Vector3<f64>, f: Vector3<f64>) -> RingState {
        let r = f - Matrix3::from_diagonal(&self.belt.stiffness) * q - self.c * v;
        RingState {
            q,
            v,
            a: r.component_div(&self.belt.mass),
        }
    }

    /// Advance one step: `f_frozen` is the total force at t_{n+1} with the belt frozen
    /// at `s.q`, `jac` its derivative with respect to q (the linear correction
    /// `jac (q_{n+1} - q_n)` is taken implicitly). `None` if the step matrix is
    /// singular.
    pub fn step(
        &self,
        s: &RingState,
        f_frozen: &Vector3<f64>,
        jac: &Matrix3<f64>,
    ) -> Option<RingState> {
        let dt = self.dt;
        let m = &self.belt.mass;
        let rhs = f_frozen - jac * s.q
            + m.component_mul(&(s.q * (4.0 / (dt * dt)) + s.v * (4.0 / dt) + s.a))
            + self.c * (s.q * (2.0 / dt) + s.v);
        let q = (self.k_base - jac).lu().solve(&rhs)?;
        let v = (q - s.q) * (2.0 / dt) - s.v;
        let a = (q - s.q) * (4.0 / (dt * dt)) - s.v * (4.0 / dt) - s.a;
        Some(RingState { q, v, a })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn undamped(omega: f64) -> LateralBelt {
        let t = Tire {
            zeta_by: 0.0,
            zeta_bgamma: 0.0,
            zeta_bpsi: 0.0,
            ..Tire::paper_205_55r16()
        };
        LateralBelt::new(&t, omega)
    }

    #[test]
    fn gyroscopic_free_belt_conserves_energy() {
        // the gyroscopic forces do no work: kinetic plus spring energy is kept
        let belt = undamped(150.0);
        let nm = LateralNewmark::new(belt, 1e-4);
        let mut s = nm.initial(
            Vector3::new(1e-3, 2e-3, -1e-3),
            Vector3::new(0.0, 0.1, 0.3),
            Vector3::zeros(),
        );
        let energy = |s: &RingState| {
            0.5 * (belt.mass.component_mul(&s.v).dot(&s.v)
                + belt.stiffness.component_mul(&s.q).dot(&s.q))
        };
        let e0 = energy(&s);
        for _ in 0..20000 {
            s = nm.step(&s, &Vector3::zeros(), &Matrix3::zeros()).unwrap();
        }
        assert!(
            (energy(&s) / e0 - 1.0).abs() < 1e-9,
            "{} {}",
            energy(&s),
            e0
        );
    }

    #[test]
    fn split_frequencies_keep_their_product() {
        let b0 = undamped(0.0);
        let (_, s0, f0) = b0.frequencies_squared(&Matrix3::zeros());
        let product = b0.stiffness[1] * b0.stiffness[2] / (b0.mass[1] * b0.mass[2]);
        assert!((s0 * f0 / product - 1.0).abs() < 1e-12);
        for omega in [50.0, 120.0, -180.0] {
            let (wy, s, f) = undamped(omega).frequencies_squared(&Matrix3::zeros());
            assert!((s * f / product - 1.0).abs() < 1e-12);
            assert!(s < s0.min(f0) && f > s0.max(f0));
            assert_eq!(wy, b0.stiffness[0] / b0.mass[0]);
        }
    }

    #[test]
    fn a_static_load_gives_the_spring_deflection() {
        let belt = LateralBelt::new(&Tire::paper_205_55r16(), 100.0);
        let nm = LateralNewmark::new(belt, 1e-4);
        let f = Vector3::new(100.0, 5.0, -3.0);
        // with a contact stiffness J the static state solves (K - J) q = F - J q0 ...
        let jac = Matrix3::new(-1e5, 0.0, 0.0, 0.0, -2e4, 1e3, 0.0, 1e3, -3e4);
        let mut s = nm.initial(Vector3::zeros(), Vector3::zeros(), f);
        for _ in 0..40000 {
            // the force of a linear spring -J about 0: F + J q, frozen at q_n
            let fr = f + jac * s.q;
            s = nm.step(&s, &fr, &jac).unwrap();
        }
        let k = Matrix3::from_diagonal(&belt.stiffness) - jac;
        let expect = k.lu().solve(&f).unwrap();
        assert!(
            (s.q - expect).abs().max() < 1e-9 * expect.abs().max(),
            "{} {}",
            s.q,
            expect
        );
    }
}
