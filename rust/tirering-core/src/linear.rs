//! The coupled model linearised about the static rolling state and solved per
//! harmonic in the frequency domain: the fast steady-state solver for studies.
//!
//! About the setup's static state (spindle height, R_e, omega held) the contact force
//! on the belt is `F_c ~ F_0 + J (q - q_0) + sum_j S_j dh_j + sum_j E_j de_j`, with `S_j`
//! and `E_j` its sensitivities to the tread thickness and relative tread stiffness at
//! node j. A circumferential variation of order k passes the contact as a pattern
//! turning with the wheel, so it excites the belt at `k omega` with an amplitude set by
//! `sum_j S_j e^{i k phi_j}` — obtained here by central differences of static contact
//! solves with the whole pattern imposed (the patch averaging comes out exactly, to
//! first order). The belt then answers each harmonic through
//! `(K - J - (k omega)^2 M + i k omega C) X_k = B_k`, and the spindle sees
//! `(K + i k omega C) X_k` plus the counterweight.
//!
//! Conventions: a signal is `Re[sum_k C_k e^{i k psi}]`, psi = omega t; the harmonic
//! amplitude is |C_k| and the phase `p_k = -arg C_k` (SPEC §7).

use std::f64::consts::PI;

use nalgebra::{Complex, Matrix3, Vector3};

use crate::contact::{ContactState, Control, Prepared, RollingRadius, solve_prepared};
use crate::error::{Error, Result};
use crate::nonuniformity::NonUniformity;
use crate::rigid_ring::RigidRing;
use crate::setup::Setup;
use crate::uniformity::Harmonic;

type C64 = Complex<f64>;

/// Sensitivities of the linearised contact for one (tire, load, speed).
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// Spin speed (rad/s).
    pub omega: f64,
    /// Nominal R_e (m); also the default unbalance radius.
    pub effective_radius: f64,
    /// Static contact force on the belt, model axes.
    pub mean_force: Vector3<f64>,
    /// Static belt state.
    pub q0: Vector3<f64>,
    /// Contact Jacobian dF_c/dq.
    pub jacobian: Matrix3<f64>,
    /// Per order k = 1..: contact-force amplitude per unit run-out `cos(k theta)`
    /// (`.0`) and `sin(k theta)` (`.1`) at psi = 0.
    pub runout: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The same per unit relative stiffness variation.
    pub stiffness: Vec<(Vector3<f64>, Vector3<f64>)>,
    tire: crate::params::Tire,
}

/// Spindle-force harmonics of one linear evaluation, ISO axes.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearResponse {
    /// Mean and harmonics 1..=K of Fx, Fz, My.
    pub fx: (f64, Vec<Harmonic>),
    /// Fz.
    pub fz: (f64, Vec<Harmonic>),
    /// My.
    pub my: (f64, Vec<Harmonic>),
    /// Overall peak-to-peak of fx, fz, my over one revolution (from the harmonics).
    pub peak_to_peak: [f64; 3],
}

impl LinearModel {
    /// Build the sensitivities for orders 1..=n_orders by central differences (step
    /// 1e-6 m for run-out, 1e-5 for relative stiffness) of static contact solves.
    pub fn new(setup: &Setup, n_orders: usize) -> Result<LinearModel> {
        if n_orders == 0 {
            return Err(Error::invalid("n_harmonics", 0.0, ">= 1"));
        }
        let tire = setup.tire;
        let grid = setup.prepared.grid;
        let d = setup.loaded_radius + setup.q0[1];
        let s = -setup.q0[0] - tire.r * setup.q0[2];
        let ds = tire.r * grid.dphi;
        let force = |prepared: &Prepared, state: &mut ContactState| -> Result<Vector3<f64>> {
            let sol = solve_prepared(
                prepared,
                &tire,
                Control::LoadedRadius(d),
                RollingRadius::Given(setup.effective_radius),
                s,
                &setup.options,
                state,
            )?;
            Ok(Vector3::new(-sol.fx, sol.fz, sol.my))
        };
        let mut runout = Vec::with_capacity(n_orders);
        let mut stiffness = Vec::with_capacity(n_orders);
        for k in 1..=n_orders {
            // [input][cos/sin]: input 0 = run-out (step 1e-6 m), 1 = relative stiffness
            let mut sens = [[Vector3::zeros(); 2]; 2];
            for (input, step) in [(0usize, 1e-6), (1usize, 1e-5)] {
                for (trig, slot) in sens[input].iter_mut().enumerate() {
                    let pattern: Vec<f64> = (0..grid.len)
                        .map(|j| {
                            let a = k as f64 * grid.phi(j);
                            if trig == 0 { a.cos() } else { a.sin() }
                        })
                        .collect();
                    let mut f = [Vector3::zeros(); 2];
                    for (i, sign) in [1.0, -1.0].into_iter().enumerate() {
                        let mut p = setup.prepared.clone();
                        for (j, v) in pattern.iter().enumerate() {
                            if input == 0 {
                                p.tread.h_local[j] = tire.h0 + sign * step * v;
                            } else {
                                p.tread.k_n[j] = tire.k_tread_n * ds * (1.0 + sign * step * v);
                            }
                        }
                        f[i] = force(&p, &mut setup.state.clone())?;
                    }
                    *slot = (f[0] - f[1]) / (2.0 * step);
                }
            }
            runout.push((sens[0][0], sens[0][1]));
            stiffness.push((sens[1][0], sens[1][1]));
        }
        Ok(LinearModel {
            omega: setup.omega,
            effective_radius: setup.effective_radius,
            mean_force: setup.contact_force,
            q0: setup.q0,
            jacobian: setup.jacobian,
            runout,
            stiffness,
            tire,
        })
    }

    /// Orders available.
    pub fn n_orders(&self) -> usize {
        self.runout.len()
    }

    /// Spindle-force harmonics for one set of non-uniformities (first order in them).
    pub fn response(&self, nu: &NonUniformity) -> Result<LinearResponse> {
        nu.validate()?;
        let w = self.omega;
        let (m_a, theta_a, r_ua) = match &nu.unbalance {
            Some(u) => (u.mass, u.angle, u.radius.unwrap_or(self.effective_radius)),
            None => (0.0, 0.0, self.effective_radius),
        };
        let ring = RigidRing::new(&self.tire, m_a, r_ua);
        let runout = nu.assembly_runout();
        let coeff = |f: &crate::nonuniformity::Fourier, k: usize| {
            (
                f.cos.get(k).copied().unwrap_or(0.0),
                f.sin.get(k).copied().unwrap_or(0.0),
            )
        };
        let kmat = Matrix3::from_diagonal(&ring.stiffness);
        let mut spindle: Vec<Vector3<C64>> = Vec::with_capacity(self.n_orders());
        for k in 1..=self.n_orders() {
            // A material pattern a cos(k theta) + b sin(k theta) sits at theta = phi - psi,
            // i.e. a cos(k phi - x) + b sin(k phi - x) with x = k psi; with c = sum_j S_j
            // cos(k phi_j) and s = sum_j S_j sin(k phi_j) the force is
            // (a c + b s) cos x + (a s - b c) sin x = Re[((a c + b s) + i (b c - a s)) e^{ix}].
            let (a, b) = coeff(&runout, k);
            let (ea, eb) = coeff(&nu.stiffness, k);
            let (cr, sr) = self.runout[k - 1];
            let (ce, se) = self.stiffness[k - 1];
            let drive = |c: &Vector3<f64>, s: &Vector3<f64>, a: f64, b: f64| -> Vector3<C64> {
                Vector3::from_fn(|r, _| C64::new(a * c[r] + b * s[r], b * c[r] - a * s[r]))
            };
            let mut f = drive(&cr, &sr, a, b) + drive(&ce, &se, ea, eb);
            if k == 1 && m_a > 0.0 {
                // m_a r w^2 (sin(theta_a + psi), -cos(theta_a + psi)) on the belt
                let amp = m_a * r_ua * w * w;
                let e = C64::from_polar(amp, theta_a);
                f[0] += C64::new(0.0, -1.0) * e;
                f[1] += -e;
            }
            let kw = k as f64 * w;
            let dyn_m = Matrix3::from_fn(|r, c| {
                let mut v = C64::new(kmat[(r, c)] - self.jacobian[(r, c)], 0.0);
                if r == c {
                    v += C64::new(-kw * kw * ring.mass[r], kw * ring.damping[r]);
                }
                v
            });
            let x = dyn_m.lu().solve(&f).ok_or_else(|| {
                Error::invalid("speed", w, "away from an undamped belt resonance")
            })?;
            let mut fs =
                Vector3::from_fn(|r, _| x[r] * C64::new(ring.stiffness[r], kw * ring.damping[r]));
            if k == 1 && m_a > 0.0 && nu.counterbalance {
                let amp = m_a * r_ua * w * w;
                let e = C64::from_polar(amp, theta_a);
                fs[0] -= C64::new(0.0, -1.0) * e;
                fs[1] -= -e;
            }
            spindle.push(fs);
        }
        // ISO: Fx = -model x; Fz = z; My = theta
        let signs = [-1.0, 1.0, 1.0];
        let mean = Vector3::new(
            -(self.tire.k_bx * self.q0[0]),
            self.tire.k_bz * self.q0[1],
            self.tire.k_bt * self.q0[2],
        );
        let harm = |c: usize| -> (f64, Vec<Harmonic>) {
            let h = spindle
                .iter()
                .enumerate()
                .map(|(i, fs)| {
                    let z = fs[c] * signs[c];
                    Harmonic {
                        order: i + 1,
                        amplitude: z.norm(),
                        phase: (-z.arg()).rem_euclid(2.0 * PI),
                    }
                })
                .collect();
            (mean[c], h)
        };
        let (fx, fz, my) = (harm(0), harm(1), harm(2));
        // overall peak-to-peak of the harmonic sum on 360 points (36 per period of
        // H10), by phasor rotation
        let pp = |h: &Vec<Harmonic>| {
            let n = 360;
            let mut z: Vec<C64> = h
                .iter()
                .map(|x| C64::from_polar(x.amplitude, -x.phase))
                .collect();
            let rot: Vec<C64> = h
                .iter()
                .map(|x| C64::from_polar(1.0, 2.0 * PI * x.order as f64 / n as f64))
                .collect();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for _ in 0..n {
                let v: f64 = z.iter().map(|c| c.re).sum();
                lo = lo.min(v);
                hi = hi.max(v);
                for (c, r) in z.iter_mut().zip(&rot) {
                    *c *= r;
                }
            }
            hi - lo
        };
        let peak_to_peak = [pp(&fx.1), pp(&fz.1), pp(&my.1)];
        Ok(LinearResponse {
            fx,
            fz,
            my,
            peak_to_peak,
        })
    }
}
