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

pub mod lateral;

use std::f64::consts::PI;

use nalgebra::{Complex, Matrix3, Vector3};

use crate::contact::{ContactState, Control, Prepared, RollingRadius, TipShift, solve_prepared};
use crate::error::{Error, Result};
use crate::nonuniformity::{NonUniformity, tread_normal_spring, tread_thickness, unbalance_phasor};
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
    /// Per order k = 0..: contact-force amplitude per unit run-out `cos(k theta)`
    /// (`.0`) and `sin(k theta)` (`.1`) at psi = 0 (order 0: a uniform change).
    pub runout: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The same per unit relative stiffness variation.
    pub stiffness: Vec<(Vector3<f64>, Vector3<f64>)>,
    tire: crate::params::Tire,
}

/// The belt's steady periodic motion from the linear model (model axes).
#[derive(Debug, Clone, PartialEq)]
pub struct BeltResponse {
    /// Mean belt state `[x_b, z_b, theta_b]` (the static state moved by the traces'
    /// means).
    pub mean: Vector3<f64>,
    /// Phasors `X_k`, k = 1..: `q(psi) = mean + Re[sum_k X_k e^{i k psi}]`.
    pub phasors: Vec<Vector3<C64>>,
}

fn coeff(f: &crate::nonuniformity::Fourier, k: usize) -> (f64, f64) {
    (
        f.cos.get(k).copied().unwrap_or(0.0),
        f.sin.get(k).copied().unwrap_or(0.0),
    )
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
    /// The model of `setup`'s static state with these per-order sensitivities.
    fn of_setup(
        setup: &Setup,
        runout: Vec<(Vector3<f64>, Vector3<f64>)>,
        stiffness: Vec<(Vector3<f64>, Vector3<f64>)>,
    ) -> LinearModel {
        LinearModel {
            omega: setup.omega,
            effective_radius: setup.effective_radius,
            mean_force: setup.contact_force,
            q0: setup.q0,
            jacobian: setup.jacobian,
            runout,
            stiffness,
            tire: setup.tire,
        }
    }

    /// Build the sensitivities for orders 0..=n_orders by implicit differentiation of
    /// the setup's converged contact: the derivative of the contact force with respect
    /// to the tread thickness and relative stiffness at every node (one factorisation,
    /// three adjoint right-hand sides), summed with each order's pattern
    /// `cos(k phi_j)`, `sin(k phi_j)` (order 0: the uniform change, for the mean).
    pub fn new(setup: &Setup, n_orders: usize) -> Result<LinearModel> {
        crate::error::size_in("n_harmonics", n_orders, 1, crate::limits::MAX_ORDERS)?;
        let tire = setup.tire;
        let grid = setup.prepared.grid;
        let road = crate::contact::Road::at_belt(
            setup.loaded_radius,
            setup.effective_radius,
            &setup.q0,
            tire.r,
            setup.prepared.machine.drum_radius,
        );
        let problem = setup.prepared.problem(tire.r);
        let sens =
            problem
                .sensitivities(&road, &setup.state)
                .ok_or_else(|| Error::NoConvergence {
                    what: "linear model (singular contact Jacobian)".into(),
                    iterations: 0,
                    residual: f64::INFINITY,
                })?;
        let pattern = |per_node: &[Vector3<f64>], k: usize| {
            let (mut c, mut s) = (Vector3::zeros(), Vector3::zeros());
            for (j, v) in per_node.iter().enumerate() {
                let (sn, cs) = (k as f64 * grid.phi(j)).sin_cos();
                c += v * cs;
                s += v * sn;
            }
            (c, s)
        };
        let runout = (0..=n_orders)
            .map(|k| pattern(&sens.thickness, k))
            .collect();
        let stiffness = (0..=n_orders)
            .map(|k| pattern(&sens.stiffness, k))
            .collect();
        Ok(LinearModel::of_setup(setup, runout, stiffness))
    }

    /// The same sensitivities by central differences (step 1e-6 m for run-out, 1e-5
    /// for relative stiffness) of static contact solves with each whole pattern
    /// imposed: the independent reference of [`LinearModel::new`] (tests).
    pub fn by_central_differences(setup: &Setup, n_orders: usize) -> Result<LinearModel> {
        crate::error::size_in("n_harmonics", n_orders, 1, crate::limits::MAX_ORDERS)?;
        let tire = setup.tire;
        let grid = setup.prepared.grid;
        let d = setup.loaded_radius + setup.q0[1];
        let s = TipShift::of_belt(&setup.q0, tire.r);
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
        let mut runout = Vec::with_capacity(n_orders + 1);
        let mut stiffness = Vec::with_capacity(n_orders + 1);
        for k in 0..=n_orders {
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
                                p.tread.h_local[j] = tread_thickness(tire.h0, sign * step * v);
                            } else {
                                p.tread.k_n[j] =
                                    tread_normal_spring(tire.k_tread_n, ds, sign * step * v);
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
        Ok(LinearModel::of_setup(setup, runout, stiffness))
    }

    /// `self + a * other` for every numeric sensitivity (omega, R_e, the static state,
    /// the Jacobian, every order), the tire kept: the building block of a first-order
    /// expansion in the tire fields.
    fn add_scaled(&mut self, a: f64, other: &LinearModel) {
        self.omega += a * other.omega;
        self.effective_radius += a * other.effective_radius;
        self.mean_force += other.mean_force * a;
        self.q0 += other.q0 * a;
        self.jacobian += other.jacobian * a;
        for (x, y) in self.runout.iter_mut().zip(&other.runout) {
            x.0 += y.0 * a;
            x.1 += y.1 * a;
        }
        for (x, y) in self.stiffness.iter_mut().zip(&other.stiffness) {
            x.0 += y.0 * a;
            x.1 += y.1 * a;
        }
    }

    /// Orders available (1..=n_orders; order 0, the mean, is always there).
    pub fn n_orders(&self) -> usize {
        self.runout.len() - 1
    }

    /// The unbalance force on the belt as phasors (order 1, model axes; sigma = -1 in
    /// reverse): [`unbalance_phasor`] at this model's spin speed.
    fn unbalance_phasor(&self, m_a: f64, theta_a: f64, r_ua: f64) -> Vector3<C64> {
        unbalance_phasor(m_a, r_ua, self.omega, theta_a)
    }

    /// The belt's steady periodic motion for one set of non-uniformities (first order
    /// in them): `q(psi) = mean + Re[sum_k X_k e^{i k psi}]`, psi = omega t, model axes.
    pub fn belt_response(&self, nu: &NonUniformity) -> Result<BeltResponse> {
        nu.validate_on(&self.tire)?;
        // signed spin: sigma = -1 in reverse, where a material pattern sits at
        // theta = phi + psi and the unbalance at theta_a - psi (psi = |omega| t)
        let sigma = self.omega.signum();
        let w = self.omega.abs();
        let (m_a, theta_a, r_ua) = nu.unbalance_terms(self.effective_radius);
        let ring = RigidRing::new(&self.tire, m_a, r_ua);
        let runout = nu.assembly_runout();
        let kmat = Matrix3::from_diagonal(&ring.stiffness);
        let unbalance = self.unbalance_phasor(m_a, theta_a, r_ua);
        let mut phasors: Vec<Vector3<C64>> = Vec::with_capacity(self.n_orders());
        for k in 1..=self.n_orders() {
            // A material pattern a cos(k theta) + b sin(k theta) sits at
            // theta = phi - sigma psi, i.e. a cos(k phi - sigma x) + b sin(k phi - sigma x)
            // with x = k psi; with c = sum_j S_j cos(k phi_j) and s = sum_j S_j sin(k phi_j)
            // the force is (a c + b s) cos x + sigma (a s - b c) sin x
            // = Re[((a c + b s) + i sigma (b c - a s)) e^{ix}].
            let (a, b) = coeff(&runout, k);
            let (ea, eb) = coeff(&nu.stiffness, k);
            let (cr, sr) = self.runout[k];
            let (ce, se) = self.stiffness[k];
            let drive = |c: &Vector3<f64>, s: &Vector3<f64>, a: f64, b: f64| -> Vector3<C64> {
                Vector3::from_fn(|r, _| {
                    C64::new(a * c[r] + b * s[r], sigma * (b * c[r] - a * s[r]))
                })
            };
            let mut f = drive(&cr, &sr, a, b) + drive(&ce, &se, ea, eb);
            if k == 1 && m_a > 0.0 {
                f += unbalance;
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
            phasors.push(x);
        }
        // The mean of the run-out and stiffness traces is a uniform change (SPEC §8):
        // it moves the static belt state by (K - J)^-1 (S_0 y_0 + E_0 e_0).
        let f0 = self.runout[0].0 * coeff(&runout, 0).0
            + self.stiffness[0].0 * coeff(&nu.stiffness, 0).0;
        let dq0 = (kmat - self.jacobian)
            .lu()
            .solve(&f0)
            .ok_or_else(|| Error::invalid("k_bz", self.tire.k_bz, "a regular coupled stiffness"))?;
        Ok(BeltResponse {
            mean: self.q0 + dq0,
            phasors,
        })
    }

    /// Spindle-force harmonics for one set of non-uniformities (first order in them).
    pub fn response(&self, nu: &NonUniformity) -> Result<LinearResponse> {
        let belt = self.belt_response(nu)?;
        self.response_of(&belt, nu)
    }

    /// [`LinearModel::response`] from the belt's motion `belt` (of
    /// [`LinearModel::belt_response`] for the same `nu`).
    pub fn response_of(&self, belt: &BeltResponse, nu: &NonUniformity) -> Result<LinearResponse> {
        let w = self.omega.abs();
        let (m_a, theta_a, r_ua) = nu.unbalance_terms(self.effective_radius);
        let ring = RigidRing::new(&self.tire, m_a, r_ua);
        let spindle: Vec<Vector3<C64>> = belt
            .phasors
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let kw = (i + 1) as f64 * w;
                let mut fs = Vector3::from_fn(|r, _| {
                    x[r] * C64::new(ring.stiffness[r], kw * ring.damping[r])
                });
                if i == 0 && m_a > 0.0 && nu.counterbalance.is_on() {
                    // the counterweight's force on the rim, opposite the unbalance's
                    fs -= self.unbalance_phasor(m_a, theta_a, r_ua);
                }
                fs
            })
            .collect();
        // ISO: Fx = -model x; Fz = z; My = theta
        let signs = [-1.0, 1.0, 1.0];
        let mean = Vector3::new(
            -(ring.stiffness[0] * belt.mean[0]),
            ring.stiffness[1] * belt.mean[1],
            ring.stiffness[2] * belt.mean[2],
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
        let peak_to_peak = [
            peak_to_peak(&fx.1),
            peak_to_peak(&fz.1),
            peak_to_peak(&my.1),
        ];
        Ok(LinearResponse {
            fx,
            fz,
            my,
            peak_to_peak,
        })
    }
}

/// Points per revolution of the overall peak-to-peak (36 per period of H10).
const PEAK_TO_PEAK_POINTS: usize = 360;

/// Overall peak-to-peak of a harmonic sum over one revolution, on
/// [`PEAK_TO_PEAK_POINTS`] points, by phasor rotation.
fn peak_to_peak(h: &[Harmonic]) -> f64 {
    let n = PEAK_TO_PEAK_POINTS;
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
}

/// The linear model as a first-order expansion in relative changes of some tire fields:
/// `M(tire (1 + f)) ~ M(tire) + sum_i f_i dM/df_i`, the derivatives by central
/// differences of fresh setups (relative step [`Expansion::STEP`]). The rigid-ring
/// fields (masses, rim springs, damping) enter the belt equations exactly; only the
/// contact's sensitivities are expanded. An opt-in for studies with tire-parameter
/// scatter: the exact path builds a setup per sample.
#[derive(Debug, Clone)]
pub struct Expansion {
    base: LinearModel,
    fields: Vec<String>,
    derivatives: Vec<LinearModel>,
}

impl Expansion {
    /// Relative step of the central differences.
    pub const STEP: f64 = 1e-4;

    /// Expand about `tire` at `load` (N), travel speed `speed` (m/s), in `fields`.
    pub fn new(
        tire: &crate::params::Tire,
        load: f64,
        speed: f64,
        n_orders: usize,
        fields: &[String],
        opts: &crate::contact::ContactOptions,
    ) -> Result<Expansion> {
        let (base, derivatives) = expand(
            tire,
            fields,
            |t| LinearModel::new(&expansion_setup(tire, t, load, speed, opts)?, n_orders),
            LinearModel::add_scaled,
        )?;
        Ok(Expansion {
            base,
            fields: fields.to_vec(),
            derivatives,
        })
    }

    /// The expanded model for relative changes `f` (one per field) of the tire.
    pub fn model(&self, f: &[f64]) -> Result<LinearModel> {
        let mut m = self.base.clone();
        for ((name, d), &fi) in self.fields.iter().zip(&self.derivatives).zip(f) {
            m.add_scaled(fi, d);
            let v = self.base.tire.get(name).ok_or_else(|| {
                Error::invalid(
                    &format!("tire_scatter.{name}"),
                    0.0,
                    "the name of a Tire field",
                )
            })?;
            m.tire.set(name, v * (1.0 + fi))?;
        }
        Ok(m)
    }
}

/// The setup of `t` for an expansion about `tire` at `load` (N), `speed` (m/s).
///
/// The perturbed setups keep the base's node angles: the node count follows R (the
/// coarsest spacing within `node_spacing`), and a central difference that straddles a
/// change of it differentiates the discretisation, not the tire (the paper tire sits
/// on one, 128 intervals exactly: the H1 of Fz jumps by 0.4 N, and the derivative in R
/// came out 10-15x too large). So the spacing is scaled with R.
fn expansion_setup(
    tire: &crate::params::Tire,
    t: &crate::params::Tire,
    load: f64,
    speed: f64,
    opts: &crate::contact::ContactOptions,
) -> Result<Setup> {
    let scaled = crate::contact::ContactOptions {
        node_spacing: opts.node_spacing * t.r / tire.r,
        ..*opts
    };
    let grid = |o: &crate::contact::ContactOptions, r: f64| {
        crate::flexibility::Grid::window(o.window, o.node_spacing, r).map(|g| g.len)
    };
    let same = grid(&scaled, t.r).ok() == Some(grid(opts, tire.r)?);
    Setup::new(t, load, speed, if same { &scaled } else { opts })
}

/// A model `model(tire)` and its derivatives in relative changes of `fields`, by
/// central differences (relative step [`Expansion::STEP`]); `add_scaled(m, a, other)`
/// is `m += a * other` over every expanded number.
fn expand<M: Clone>(
    tire: &crate::params::Tire,
    fields: &[String],
    model: impl Fn(&crate::params::Tire) -> Result<M>,
    add_scaled: impl Fn(&mut M, f64, &M),
) -> Result<(M, Vec<M>)> {
    let base = model(tire)?;
    let mut derivatives = Vec::with_capacity(fields.len());
    for name in fields {
        let v = tire.get(name).ok_or_else(|| {
            Error::invalid(
                "tire_scatter",
                f64::NAN,
                format!("a Tire field, not `{name}`"),
            )
        })?;
        let (mut up, mut down) = (*tire, *tire);
        up.set(name, v * (1.0 + Expansion::STEP))?;
        down.set(name, v * (1.0 - Expansion::STEP))?;
        let mut d = model(&up)?;
        add_scaled(&mut d, -1.0, &model(&down)?);
        let h = 2.0 * Expansion::STEP;
        let mut scaled = d.clone();
        add_scaled(&mut scaled, 1.0 / h - 1.0, &d);
        derivatives.push(scaled);
    }
    Ok((base, derivatives))
}
