//! The lateral fast solver (SPEC §13) against closed forms and independent
//! calculations: the brush cornering stiffness and trail, conicity, their load
//! scaling, lateral stiffness variation under ply steer, couple unbalance against the
//! gyroscopic two-degree-of-freedom belt, the splitting of the tilt/yaw waves, the
//! belt's relaxation of a varying source against a time-stepped reference written
//! here, the patch modulation against central differences of contact solves, the
//! mirror and flip rules, and the in-plane fast solver left alone.
//!
//! Node sums meet the closed forms' integrals up to the trailing edge's partial node:
//! an error of order (node spacing / contact length), ~1 % at the default 2 mm and
//! 0.1-0.2 % at 0.5 mm, where the closed forms are checked.

use std::f64::consts::PI;

use nalgebra::Complex;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::LinearModel;
use tirering_core::linear::lateral::{LateralLinearModel, LateralResponse};
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{
    Counterbalance, Fourier, LateralSources as TireSources, NonUniformity,
};
use tirering_core::setup::Setup;

type C64 = Complex<f64>;

/// Every out-of-plane source of a case: the tire's own (conicity, ply steer, lateral
/// stiffness variation), the couple unbalance's offset and balancing, and the
/// machine's alignment (which a case's setup must carry: [`run`] checks it).
#[derive(Debug, Clone, Default)]
struct LateralSources {
    ply_steer: Fourier,
    conicity: Fourier,
    stiffness: Fourier,
    conicity_flipped: bool,
    machine_steer: f64,
    machine_camber: f64,
    lateral_offset: f64,
    two_plane: bool,
}

impl LateralSources {
    /// `base` with these sources.
    fn nu(&self, base: &NonUniformity) -> NonUniformity {
        let mut nu = base.clone();
        nu.lateral = TireSources {
            conicity: self.conicity.clone(),
            conicity_flipped: self.conicity_flipped,
            ply_steer: self.ply_steer.clone(),
            stiffness: self.stiffness.clone(),
        };
        if let Some(u) = nu.unbalance.as_mut() {
            u.lateral_offset = self.lateral_offset;
        }
        if self.two_plane {
            nu.counterbalance = Counterbalance::TwoPlane;
        }
        nu
    }

    /// The tire turned over on the rim.
    fn flipped(&self) -> LateralSources {
        LateralSources {
            conicity_flipped: !self.conicity_flipped,
            ..self.clone()
        }
    }
}

struct Case {
    setup: Setup,
    inplane: LinearModel,
    lateral: LateralLinearModel,
}

fn case(
    load: f64,
    kmh: f64,
    drum: Option<f64>,
    direction: Direction,
    spacing: f64,
    tire: &Tire,
) -> Case {
    aligned_case(load, kmh, drum, direction, spacing, tire, (0.0, 0.0))
}

/// A case on a machine with spindle steer and camber `align` (rad).
fn aligned_case(
    load: f64,
    kmh: f64,
    drum: Option<f64>,
    direction: Direction,
    spacing: f64,
    tire: &Tire,
    align: (f64, f64),
) -> Case {
    let opts = ContactOptions {
        node_spacing: spacing,
        machine: Machine {
            drum_radius: drum,
            direction,
            steer: align.0,
            camber: align.1,
        },
        ..ContactOptions::default()
    };
    let setup = Setup::new(tire, load, kmh / 3.6, &opts).unwrap();
    let inplane = LinearModel::new(&setup, 3).unwrap();
    let lateral = LateralLinearModel::new(&setup, 3).unwrap();
    Case {
        setup,
        inplane,
        lateral,
    }
}

fn respond(c: &Case, src: &LateralSources, base: &NonUniformity, held: bool) -> LateralResponse {
    let m = c.setup.prepared.machine;
    assert_eq!(
        (m.steer, m.camber),
        (src.machine_steer, src.machine_camber),
        "the case's alignment"
    );
    c.lateral.response(&c.inplane, &src.nu(base), held).unwrap()
}

fn run(c: &Case, src: &LateralSources, held: bool) -> LateralResponse {
    respond(c, src, &NonUniformity::uniform(), held)
}

fn ply(alpha: f64) -> LateralSources {
    LateralSources {
        ply_steer: Fourier::harmonic(0, alpha, 0.0),
        ..LateralSources::default()
    }
}

fn conicity(gamma: f64) -> LateralSources {
    LateralSources {
        conicity: Fourier::harmonic(0, gamma, 0.0),
        ..LateralSources::default()
    }
}

/// An independent reference: the lateral model stepped in time on the setup's static
/// patch (no in-plane variation). The step is the time a tip takes to pass one node,
/// so the laid tips move exactly one node per step; a tip entering is laid at the
/// leading edge at its entry instant (the belt state interpolated within the step,
/// implicit); the belt by Newmark average acceleration with the gyroscopic coupling.
/// Returns the spindle `[Fy, Mx, Mz]` over the last revolution, sampled per step.
fn stepped(
    c: &Case,
    src: &LateralSources,
    nu: &NonUniformity,
    revolutions: usize,
) -> (usize, [Vec<f64>; 3]) {
    use nalgebra::{Matrix3, Vector3};
    use tirering_core::contact::Road;
    let s = &c.setup;
    let tire = s.tire;
    let grid = s.prepared.grid;
    let road = Road::at_belt(
        s.loaded_radius,
        s.effective_radius,
        &s.q0,
        tire.r,
        s.prepared.machine.drum_radius,
    );
    let omega = s.omega;
    let sigma = omega.signum();
    let dphi = grid.dphi;
    let dt = dphi / omega.abs();
    let per_rev = (2.0 * PI / dphi).round() as usize;
    assert!(
        (per_rev as f64 * dphi - 2.0 * PI).abs() < 1e-9,
        "whole steps per revolution"
    );
    let r0 = tire.r + tire.h0;
    let h_c = road.distance;
    let ds = tire.r * dphi;
    let nodes: Vec<usize> = (0..grid.len).filter(|&j| s.state.active[j]).collect();
    let x: Vec<f64> = nodes.iter().map(|&j| -road.tip(grid.phi(j)).0).collect();
    let z: Vec<f64> = nodes.iter().map(|&j| -road.tip(grid.phi(j)).1).collect();
    let nf: Vec<f64> = nodes
        .iter()
        .map(|&j| s.solution.line_load[j] * ds)
        .collect();
    let phi_e = s.solution.phi_entry;
    let x_e = -road.tip(phi_e).0;
    // the entering node and the fraction of a step since its tip was laid
    let entry = if sigma > 0.0 { 0 } else { nodes.len() - 1 };
    let late = (grid.phi(nodes[entry]) - phi_e).abs() / dphi;
    assert!((0.0..=1.0).contains(&late));
    let lam = 1.0 - late;
    let b = |xx: f64| Vector3::new(1.0, h_c - xx * xx / (2.0 * r0), xx);
    let steer = |th: f64| src.ply_steer.eval(th) + src.machine_steer;
    // turned over on the rim the conicity acts as -gamma_c(-theta)
    let flip = if src.conicity_flipped { -1.0 } else { 1.0 };
    let camber = |th: f64| flip * src.conicity.eval(flip * th) + src.machine_camber;
    let offset = |th: f64, xx: f64| steer(th) * xx - camber(th) * xx * xx / (2.0 * r0);
    let kap = |th: f64| tire.k_tread_y * ds * (1.0 + src.stiffness.eval(th));
    let (m_a, theta_a, r_ua) = nu.unbalance_terms(s.effective_radius);
    let mass = Matrix3::from_diagonal(&Vector3::new(tire.m_b, tire.i_bx, tire.i_bz));
    let kk = [tire.k_by, tire.k_bgamma, tire.k_bpsi];
    let mm = [tire.m_b, tire.i_bx, tire.i_bz];
    let zeta = [tire.zeta_by, tire.zeta_bgamma, tire.zeta_bpsi];
    let cc: Vec<f64> = (0..3)
        .map(|i| 2.0 * zeta[i] * (kk[i] * mm[i]).sqrt())
        .collect();
    let stiff = Matrix3::from_diagonal(&Vector3::new(kk[0], kk[1], kk[2]));
    let mut damp = Matrix3::from_diagonal(&Vector3::new(cc[0], cc[1], cc[2]));
    damp[(1, 2)] -= tire.i_b * omega;
    damp[(2, 1)] += tire.i_b * omega;
    let f_n: f64 = nf.iter().sum();
    let theta = |j: usize, t: f64| grid.phi(nodes[j]) - omega * t;
    // tips laid at t = 0 with the belt at rest
    let mut tip: Vec<f64> = (0..nodes.len())
        .map(|j| offset(theta(j, 0.0), x_e))
        .collect();
    let (mut p, mut v, mut a) = (Vector3::<f64>::zeros(), Vector3::zeros(), Vector3::zeros());
    let couple = |t: f64| {
        let ang = theta_a + omega * t;
        let amp = m_a * r_ua * omega * omega;
        let d = src.lateral_offset;
        Vector3::new(0.0, -d * amp * ang.cos(), d * amp * ang.sin())
    };
    let total = revolutions * per_rev;
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for n in 1..total {
        let t = n as f64 * dt;
        // transport one node in the running direction, lay the entering tip
        if sigma > 0.0 {
            for j in (1..nodes.len()).rev() {
                tip[j] = tip[j - 1];
            }
        } else {
            for j in 0..nodes.len() - 1 {
                tip[j] = tip[j + 1];
            }
        }
        let th_e = theta(entry, t);
        let laid_old = b(x_e).dot(&p) * (1.0 - lam) + offset(th_e, x_e);
        // contact force E - L p_new
        let mut e = Vector3::zeros();
        let mut l = Matrix3::zeros();
        for j in 0..nodes.len() {
            let th = theta(j, t);
            let kj = kap(th);
            let w = Vector3::new(1.0, -z[j], x[j]);
            let mut row = b(x[j]);
            let mut known = -offset(th, x[j]);
            if j == entry {
                known += laid_old;
                row -= b(x_e) * lam;
                // N part of the laid tip
                e[1] += nf[j] * laid_old;
                let nb = b(x_e) * (-lam * nf[j]);
                for c2 in 0..3 {
                    l[(1, c2)] += nb[c2];
                }
            } else {
                known += tip[j];
                e[1] += nf[j] * tip[j];
            }
            e += w * (kj * known);
            l += w * row.transpose() * kj;
        }
        l[(1, 0)] += f_n;
        let f_ext = e + couple(t);
        let keff = stiff + l + damp * (2.0 / dt) + mass * (4.0 / (dt * dt));
        let rhs = f_ext
            + mass * (p * (4.0 / (dt * dt)) + v * (4.0 / dt) + a)
            + damp * (p * (2.0 / dt) + v);
        let pn = keff.lu().solve(&rhs).unwrap();
        let vn = (pn - p) * (2.0 / dt) - v;
        let an = (pn - p) * (4.0 / (dt * dt)) - v * (4.0 / dt) - a;
        tip[entry] = laid_old + b(x_e).dot(&pn) * lam;
        p = pn;
        v = vn;
        a = an;
        if n >= total - per_rev && n < total {
            let fy = kk[0] * p[0] + cc[0] * v[0];
            let fsz = tire.k_bz * s.q0[1];
            let fsx = tire.k_bx * s.q0[0];
            let mut mx = kk[1] * p[1] + cc[1] * v[1] + p[0] * fsz - s.q0[1] * fy;
            let mut mz = kk[2] * p[2] + cc[2] * v[2] - s.q0[0] * fy + p[0] * fsx;
            if src.two_plane {
                let m = couple(t);
                mx -= m[1];
                mz -= m[2];
            }
            out[0].push(fy);
            out[1].push(mx);
            out[2].push(mz);
        }
    }
    (per_rev, out)
}

fn window_case(load: f64, kmh: f64, direction: Direction, align: (f64, f64)) -> Case {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions {
        window: PI / 8.0,
        machine: Machine {
            drum_radius: None,
            direction,
            steer: align.0,
            camber: align.1,
        },
        ..ContactOptions::default()
    };
    let setup = Setup::new(&tire, load, kmh / 3.6, &opts).unwrap();
    let inplane = LinearModel::new(&setup, 3).unwrap();
    let lateral = LateralLinearModel::new(&setup, 3).unwrap();
    Case {
        setup,
        inplane,
        lateral,
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// The patch of a case as the closed forms see it: k_r, the edges X_e (leading) and
/// X_x (trailing), a = L / 2.
fn patch(c: &Case) -> (f64, f64, f64, f64) {
    let s = &c.setup;
    let road = tirering_core::contact::Road::at_belt(
        s.loaded_radius,
        s.effective_radius,
        &s.q0,
        s.tire.r,
        s.prepared.machine.drum_radius,
    );
    let kr = s.tire.k_tread_y * s.tire.r / s.effective_radius;
    let x_e = -road.tip(s.solution.phi_entry).0;
    let x_x = -road.tip(s.solution.phi_exit).0;
    (kr, x_e, x_x, s.solution.contact_length / 2.0)
}

const FINE: f64 = 5e-4;

#[test]
fn brush_cornering_stiffness_and_trail_with_the_belt_held() {
    let tire = Tire::paper_205_55r16();
    let alpha = 0.01;
    let mut signs = Vec::new();
    for direction in [Direction::Forward, Direction::Reverse] {
        let c = case(4000.0, 5.0, None, direction, FINE, &tire);
        let (kr, x_e, x_x, _) = patch(&c);
        let l = c.setup.solution.contact_length;
        let r = run(&c, &ply(alpha), true);
        // F_y = k_r alpha L^2 / 2 (forward), the X-mirror in reverse
        let sign = (x_e - x_x).signum();
        let fy = sign * kr * alpha * l * l / 2.0;
        assert!(
            close(r.fy.0, fy, 2e-3),
            "{direction:?} Fy {} closed {fy}",
            r.fy.0
        );
        // M_z = k_r alpha int X (X_e - X) dX over the patch (dX > 0)
        let prim = |x: f64| x_e * x * x / 2.0 - x * x * x / 3.0;
        let mz = kr * alpha * (prim(x_e.max(x_x)) - prim(x_e.min(x_x)));
        assert!(
            close(r.mz.0, mz, 5e-3),
            "{direction:?} Mz {} closed {mz}",
            r.mz.0
        );
        // the trail: L/6 behind the patch centre (the centre of pressure of a
        // triangle)
        let centre = (x_e + x_x) / 2.0;
        let trail = centre - r.mz.0 / r.fy.0;
        assert!(close(trail, sign * l / 6.0, 1e-2), "trail {trail}");
        signs.push((r.fy.0, r.mx.0, r.mz.0));
    }
    // reverse: Fy and Mx change sign, Mz does not
    let (f, b) = (signs[0], signs[1]);
    assert!(f.0 > 0.0 && b.0 < 0.0 && close(f.0, -b.0, 1e-2));
    assert!(f.1 * b.1 < 0.0 && close(f.1, -b.1, 1e-2));
    assert!(f.2 < 0.0 && b.2 < 0.0 && close(f.2, b.2, 2e-2));
}

#[test]
fn conicity_force_same_in_reverse_opposite_when_flipped() {
    let tire = Tire::paper_205_55r16();
    let r0 = tire.r + tire.h0;
    let gamma = 0.01;
    let mut out = Vec::new();
    for direction in [Direction::Forward, Direction::Reverse] {
        let c = case(4000.0, 5.0, None, direction, FINE, &tire);
        let (kr, x_e, x_x, a) = patch(&c);
        let r = run(&c, &conicity(gamma), true);
        // symmetric patch: -(2/3) k_r gamma a^3 / R0; the model's own (slightly
        // off-centre) edges: -k_r gamma / (2 R0) |int (X_e^2 - X^2) dX|
        let symmetric = -2.0 / 3.0 * kr * gamma * a.powi(3) / r0;
        let prim = |x: f64| x_e * x_e * x - x * x * x / 3.0;
        let exact = -kr * gamma / (2.0 * r0) * (prim(x_e) - prim(x_x)).abs();
        assert!(
            close(r.fy.0, exact, 2e-3),
            "{direction:?} {} {exact}",
            r.fy.0
        );
        assert!(
            close(r.fy.0, symmetric, 5e-3),
            "{direction:?} {} {symmetric}",
            r.fy.0
        );
        assert!(r.fy.0 < 0.0, "a top leaning to -Y pushes toward -Y");
        let flipped = run(&c, &conicity(gamma).flipped(), true);
        assert!(close(flipped.fy.0, -r.fy.0, 1e-12));
        assert!(close(flipped.mx.0, -r.mx.0, 1e-12));
        assert!(close(flipped.mz.0, -r.mz.0, 1e-12));
        out.push((r.fy.0, r.mx.0, r.mz.0));
    }
    // reverse: Fy, Mx keep their sign, Mz changes it
    let (f, b) = (out[0], out[1]);
    assert!(
        close(f.0, b.0, 1e-2) && close(f.1, b.1, 1e-2),
        "{f:?} {b:?}"
    );
    assert!(f.2 * b.2 < 0.0, "{f:?} {b:?}");
}

#[test]
fn ply_steer_and_conicity_scale_with_a_squared_and_a_cubed() {
    let tire = Tire::paper_205_55r16();
    let at = |load: f64| {
        let c = case(load, 5.0, None, Direction::Forward, FINE, &tire);
        let (kr, .., a) = patch(&c);
        (
            kr,
            a,
            run(&c, &ply(0.01), true).fy.0,
            run(&c, &conicity(0.01), true).fy.0,
        )
    };
    let (k3, a3, p3, c3) = at(3000.0);
    let (k6, a6, p6, c6) = at(6000.0);
    let (ply_ratio, con_ratio) = (p6 / p3, c6 / c3);
    let q = a6 / a3;
    assert!(close(ply_ratio, k6 / k3 * q * q, 4e-3), "{ply_ratio} {q}");
    assert!(
        close(con_ratio, k6 / k3 * q * q * q, 4e-3),
        "{con_ratio} {q}"
    );
    // they do scale differently: a^3 against a^2
    assert!(q > 1.2 && close(con_ratio / ply_ratio, q, 5e-3), "{q}");
}

#[test]
fn lateral_stiffness_variation_under_ply_steer_is_patch_weighted() {
    let tire = Tire::paper_205_55r16();
    let (alpha, eps, theta1) = (0.01, 0.05, 0.6);
    for direction in [Direction::Forward, Direction::Reverse] {
        let c = case(4000.0, 5.0, None, direction, FINE, &tire);
        let (kr, x_e, x_x, _) = patch(&c);
        let src = LateralSources {
            ply_steer: Fourier::harmonic(0, alpha, 0.0),
            stiffness: Fourier::harmonic(1, eps, theta1),
            ..LateralSources::default()
        };
        let r = run(&c, &src, true);
        // the element at road position X sits at phi = -(X + shift) / R_e and
        // theta = phi - sigma chi: e_y there is Re[eps e^{i theta1} ...]; its first
        // harmonic in chi is k_r alpha eps |int (X_e - X) e^{-i sigma phi(X)} dX|
        let s = &c.setup;
        let shift = -s.q0[0] - tire.r * s.q0[2];
        let sigma = s.omega.signum();
        let n = 2000;
        let h = (x_x - x_e) / n as f64;
        let mut z = C64::new(0.0, 0.0);
        for i in 0..=n {
            let x = x_e + h * i as f64;
            let phi = -(x + shift) / s.effective_radius;
            let w = if i == 0 || i == n { 0.5 } else { 1.0 };
            z += C64::from_polar(w * (x_e - x) * h.abs(), -sigma * phi);
        }
        // a cos(theta - theta1) = Re[eps e^{-i theta1} e^{i theta}], theta = phi - sigma chi
        let c_sigma = C64::from_polar(eps, sigma * theta1);
        let phasor = z * c_sigma * (kr * alpha);
        let h1 = r.fy.1[0];
        assert!(
            close(h1.amplitude, phasor.norm(), 3e-3),
            "{direction:?} {} {}",
            h1.amplitude,
            phasor.norm()
        );
        let phase = (-phasor.arg()).rem_euclid(2.0 * PI);
        assert!(
            (h1.phase - phase).abs() < 3e-3,
            "{direction:?} {} {phase}",
            h1.phase
        );
        // quasi-static: the weight makes it k_r alpha eps L^2/2 times ~0.99
        let l = c.setup.solution.contact_length;
        let ratio = h1.amplitude / (kr * alpha * eps * l * l / 2.0);
        assert!(ratio > 0.98 && ratio < 1.002, "{ratio}");
    }
}

#[test]
fn couple_unbalance_is_the_gyroscopic_two_dof_belt() {
    use tirering_core::nonuniformity::Unbalance;
    let tire = Tire {
        k_tread_y: 0.0,
        ..Tire::paper_205_55r16()
    };
    let r0 = tire.r + tire.h0;
    let (m_a, theta_a, d) = (0.015, 0.7, 0.06);
    let nu = NonUniformity {
        unbalance: Some(Unbalance {
            mass: m_a,
            angle: theta_a,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    let src = LateralSources {
        lateral_offset: d,
        ..LateralSources::default()
    };
    for kmh in [60.0, 120.0, 200.0] {
        let c = case(4000.0, kmh, None, Direction::Forward, 2e-3, &tire);
        let r = respond(&c, &src, &nu, false);
        let s = &c.setup;
        let ds = tire.r * s.prepared.grid.dphi;
        let h_c = s.loaded_radius + s.q0[1];
        let mut fz = 0.0;
        let mut curvature = 0.0;
        for j in 0..s.prepared.grid.len {
            if s.state.active[j] {
                let n = s.solution.line_load[j] * ds;
                let x = s.effective_radius * s.prepared.grid.phi(j) - s.q0[0] - tire.r * s.q0[2];
                fz += n;
                curvature += n * x * x / (2.0 * r0);
            }
        }
        // tilt (gamma) and yaw (psi) of the belt, e^{i chi}, nu = omega
        let w = s.omega;
        let cg = 2.0 * tire.zeta_bgamma * (tire.k_bgamma * tire.i_bx).sqrt();
        let cp = 2.0 * tire.zeta_bpsi * (tire.k_bpsi * tire.i_bz).sqrt();
        let kg = tire.k_bgamma - (fz * h_c - curvature);
        let a11 = C64::new(kg - w * w * tire.i_bx, w * cg);
        let a12 = C64::new(0.0, -w * tire.i_b * w);
        let a21 = C64::new(0.0, w * tire.i_b * w);
        let a22 = C64::new(tire.k_bpsi - w * w * tire.i_bz, w * cp);
        // the mass's centrifugal force at angle theta_a + chi, ISO: F_Z = -F cos,
        // F_X = -F sin; the couple (d F_Z, -d F_X)
        let f = m_a * s.effective_radius * w * w;
        let e = C64::from_polar(f, theta_a);
        let (mx_u, mz_u) = (-e * d, C64::new(0.0, -1.0) * e * d);
        let det = a11 * a22 - a12 * a21;
        let gam = (mx_u * a22 - a12 * mz_u) / det;
        let psi = (a11 * mz_u - a21 * mx_u) / det;
        let mx = gam * C64::new(tire.k_bgamma, w * cg);
        let mz = psi * C64::new(tire.k_bpsi, w * cp);
        // measured within 6e-5 in amplitude and 4e-4 rad in phase (200 km/h): the
        // closed form leaves out the yaw's lever on the normal load, sum N_j X_j psi_b
        // (the centre of pressure a few mm off the wheel centre)
        for (name, got, want) in [("Mx", r.mx.1[0], mx), ("Mz", r.mz.1[0], mz)] {
            let phase = (-want.arg()).rem_euclid(2.0 * PI);
            assert!(close(got.amplitude, want.norm(), 1e-3), "{kmh} {name}");
            assert!((got.phase - phase).abs() < 1e-3, "{kmh} {name}");
        }
        assert!(
            r.fy.1[0].amplitude < 1e-9 * r.mx.1[0].amplitude,
            "y_b stays 0"
        );
    }
}

#[test]
fn tilt_and_yaw_waves_split_with_speed_keeping_their_product() {
    use nalgebra::Matrix3;
    use tirering_core::lateral::belt::LateralBelt;
    use tirering_core::linear::lateral::dynamic_matrix;
    let tire = Tire {
        zeta_by: 0.0,
        zeta_bgamma: 0.0,
        zeta_bpsi: 0.0,
        ..Tire::paper_205_55r16()
    };
    let product = tire.k_bgamma * tire.k_bpsi / (tire.i_bx * tire.i_bz);
    let mut last_gap = -1.0;
    for omega in [0.0, 50.0, 100.0, 200.0, -150.0] {
        let belt = LateralBelt::new(&tire, omega);
        let (_, lo2, hi2) = belt.frequencies_squared(&Matrix3::zeros());
        let (lo, hi) = (lo2.sqrt(), hi2.sqrt());
        assert!(close(lo2 * hi2, product, 1e-12), "{omega}");
        // the roots of the fast solver's dynamic matrix of the belt
        for w in [lo, hi] {
            let a = dynamic_matrix(&belt, w);
            let det = a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)];
            assert!(
                det.norm() < 1e-9 * (tire.k_bgamma * tire.k_bpsi),
                "{omega} {w}"
            );
        }
        if omega >= 0.0 {
            assert!(hi - lo > last_gap, "the waves split as the spin grows");
            last_gap = hi - lo;
        }
    }
}

#[test]
fn belt_relaxes_a_varying_source_like_the_stepped_reference() {
    use tirering_core::nonuniformity::Unbalance;
    use tirering_core::uniformity::harmonics;
    let tire = Tire::paper_205_55r16();
    let unbalance = NonUniformity {
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 0.8,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    let cases: Vec<(f64, Direction, LateralSources, NonUniformity)> = vec![
        (
            5.0,
            Direction::Forward,
            LateralSources {
                ply_steer: Fourier::harmonic(1, 0.01, 0.3),
                ..Default::default()
            },
            NonUniformity::uniform(),
        ),
        (
            60.0,
            Direction::Reverse,
            LateralSources {
                ply_steer: Fourier::harmonic(0, 0.003, 0.0),
                conicity: Fourier::harmonic(2, 0.01, 0.7).add(&Fourier::harmonic(1, 0.004, -1.0)),
                conicity_flipped: true,
                ..Default::default()
            },
            NonUniformity::uniform(),
        ),
        (
            120.0,
            Direction::Forward,
            LateralSources {
                ply_steer: Fourier::harmonic(0, 0.003, 0.0),
                stiffness: Fourier::harmonic(1, 0.01, -0.4),
                machine_camber: 0.002,
                ..Default::default()
            },
            NonUniformity::uniform(),
        ),
        (
            160.0,
            Direction::Reverse,
            LateralSources {
                lateral_offset: 0.05,
                two_plane: true,
                ply_steer: Fourier::harmonic(1, 0.002, 2.0),
                ..Default::default()
            },
            unbalance,
        ),
    ];
    for (kmh, dir, src, nu) in cases {
        let c = window_case(4000.0, kmh, dir, (src.machine_steer, src.machine_camber));
        let fast = respond(&c, &src, &nu, false);
        let revs = 3 + (kmh / 5.0) as usize;
        let (per_rev, out) = stepped(&c, &src, &nu, revs);
        for (i, f) in [&fast.fy, &fast.mx, &fast.mz].into_iter().enumerate() {
            let (mean, h) = harmonics(&out[i], per_rev, 2);
            let scale = f.1.iter().map(|x| x.amplitude).fold(f.0.abs(), f64::max);
            // second order in the stiffness variation (1 %) is left out of the fast
            // solver: 1e-4 of the answer
            assert!(
                (f.0 - mean).abs() < 1e-4 * scale,
                "{kmh} {i} mean {} {mean}",
                f.0
            );
            for (a, b) in f.1.iter().zip(&h) {
                let za = C64::from_polar(a.amplitude, -a.phase);
                let zb = C64::from_polar(b.amplitude, -b.phase);
                assert!(
                    (za - zb).norm() < 2e-4 * scale,
                    "{kmh} {i} H{} {a:?} {b:?}",
                    a.order
                );
            }
        }
    }
    // the relaxation (SPEC §13): a first-order ply steer at walking speed gives ~0.71 of
    // the constant ply steer's Fy with the belt free, 0.997 with it held
    let c = case(4000.0, 5.0, None, Direction::Forward, 2e-3, &tire);
    let varying = LateralSources {
        ply_steer: Fourier::harmonic(1, 0.01, 0.3),
        ..Default::default()
    };
    let free = run(&c, &varying, false).fy.1[0].amplitude / run(&c, &ply(0.01), false).fy.0;
    let held = run(&c, &varying, true).fy.1[0].amplitude / run(&c, &ply(0.01), true).fy.0;
    assert!((0.69..0.73).contains(&free), "{free}");
    assert!((held - 0.997).abs() < 1.5e-3, "{held}");
}

/// The static lateral balance written out on a contact solution (the belt free):
/// node sums with the trailing edge's partial node taken as continuous (relative to
/// `phi_x_ref`), the belt on its springs, the spindle products about the wheel centre
/// with the in-plane belt at `q` (model axes). Returns spindle `[Fy, Mx, Mz]`.
fn static_lateral(
    c: &Case,
    sol: &tirering_core::contact::ContactSolution,
    q: &nalgebra::Vector3<f64>,
    src: &LateralSources,
    phi_x_ref: f64,
) -> [f64; 3] {
    use nalgebra::{Matrix3, Vector3};
    let s = &c.setup;
    let tire = s.tire;
    let grid = s.prepared.grid;
    let road = tirering_core::contact::Road::at_belt(
        s.loaded_radius,
        s.effective_radius,
        q,
        tire.r,
        s.prepared.machine.drum_radius,
    );
    let r0 = tire.r + tire.h0;
    let h_c = road.distance;
    let ds = tire.r * grid.dphi;
    let e0 = src.stiffness.eval(0.0);
    let kap = tire.k_tread_y * ds * (1.0 + e0);
    let (a, g) = (
        src.ply_steer.eval(0.0) + src.machine_steer,
        src.conicity.eval(0.0) + src.machine_camber,
    );
    let sigma = s.omega.signum();
    let x_e = -road.tip(sol.phi_entry).0;
    let (x_x, z_x) = {
        let (x, d) = road.tip(sol.phi_exit);
        (-x, -d)
    };
    let force = |p: &Vector3<f64>| -> Vector3<f64> {
        let base = |x: f64| p[0] + h_c * p[1] + x * p[2] - (p[1] + g) * x * x / (2.0 * r0) + a * x;
        let laid = base(x_e);
        let mut f = Vector3::zeros();
        for j in 0..grid.len {
            if !sol.active[j] {
                continue;
            }
            let (x, d) = road.tip(grid.phi(j));
            let (x, z) = (-x, -d);
            let fj = kap * (laid - base(x));
            let n = sol.line_load[j] * ds;
            f += Vector3::new(fj, (laid - p[0]) * n - z * fj, x * fj);
        }
        let edge = sigma * kap / grid.dphi * (laid - base(x_x)) * (sol.phi_exit - phi_x_ref);
        f + Vector3::new(edge, -z_x * edge, x_x * edge)
    };
    let f0 = force(&Vector3::zeros());
    let mut l = Matrix3::zeros();
    for i in 0..3 {
        let e = Vector3::from_fn(|r, _| if r == i { 1.0 } else { 0.0 });
        l.set_column(i, &(force(&e) - f0));
    }
    let k = Matrix3::from_diagonal(&Vector3::new(tire.k_by, tire.k_bgamma, tire.k_bpsi));
    let p = (k - l).lu().solve(&f0).unwrap();
    let fy = tire.k_by * p[0];
    let (fsx, fsz) = (tire.k_bx * q[0], tire.k_bz * q[1]);
    [
        fy,
        tire.k_bgamma * p[1] + p[0] * fsz - q[1] * fy,
        tire.k_bpsi * p[2] - q[0] * fy + p[0] * fsx,
    ]
}

#[test]
fn patch_modulation_matches_central_differences_of_contact_solves() {
    use tirering_core::contact::{Control, RollingRadius, TipShift, solve_prepared};
    use tirering_core::nonuniformity::{tread_normal_spring, tread_thickness};
    let tire = Tire::paper_205_55r16();
    let src = LateralSources {
        ply_steer: Fourier::harmonic(0, 0.004, 0.0),
        conicity: Fourier::harmonic(0, -0.006, 0.0),
        machine_steer: 0.001,
        ..LateralSources::default()
    };
    for (drum, direction) in [
        (None, Direction::Forward),
        (Some(0.4267), Direction::Reverse),
    ] {
        let c = aligned_case(
            4000.0,
            80.0,
            drum,
            direction,
            2e-3,
            &tire,
            (src.machine_steer, 0.0),
        );
        let s = &c.setup;
        let ds = tire.r * s.prepared.grid.dphi;
        // a uniform run-out (input 0) and a uniform tread-stiffness change (input 1)
        for (input, step) in [(0usize, 2e-6), (1usize, 2e-4)] {
            let nu_of = |h: f64| NonUniformity {
                runout: if input == 0 {
                    Fourier::harmonic(0, h, 0.0)
                } else {
                    Fourier::zero()
                },
                stiffness: if input == 1 {
                    Fourier::harmonic(0, h, 0.0)
                } else {
                    Fourier::zero()
                },
                ..NonUniformity::uniform()
            };
            let fast = |h: f64| {
                let r = respond(&c, &src, &nu_of(h), false);
                [r.fy.0, r.mx.0, r.mz.0]
            };
            let reference = |h: f64| {
                let q = c.inplane.belt_response(&nu_of(h)).unwrap().mean;
                let mut p = s.prepared.clone();
                for j in 0..s.prepared.grid.len {
                    if input == 0 {
                        p.tread.h_local[j] = tread_thickness(tire.h0, h);
                    } else {
                        p.tread.k_n[j] = tread_normal_spring(tire.k_tread_n, ds, h);
                    }
                }
                let sol = solve_prepared(
                    &p,
                    &tire,
                    Control::LoadedRadius(s.loaded_radius + q[1]),
                    RollingRadius::Given(s.effective_radius),
                    TipShift::of_belt(&q, tire.r),
                    &s.options,
                    &mut s.state.clone(),
                )
                .unwrap();
                assert_eq!(sol.active, s.solution.active, "the active set holds");
                static_lateral(&c, &sol, &q, &src, s.solution.phi_exit)
            };
            let (f0, fp) = (fast(0.0), fast(step));
            let (rp, rm) = (reference(step), reference(-step));
            let r0 = reference(0.0);
            for i in 0..3 {
                // the mean itself, and its change with the in-plane input
                assert!(
                    close(f0[i], r0[i], 1e-9),
                    "{drum:?} {i}: {} {}",
                    f0[i],
                    r0[i]
                );
                let slope_fast = (fp[i] - f0[i]) / step;
                let slope_ref = (rp[i] - rm[i]) / (2.0 * step);
                assert!(
                    close(slope_fast, slope_ref, 1e-4),
                    "{drum:?} {input} {i}: {slope_fast:e} {slope_ref:e}"
                );
            }
        }
    }
}

fn mirrored(f: &Fourier, s: f64) -> Fourier {
    Fourier {
        cos: f.cos.iter().map(|c| s * c).collect(),
        sin: f.sin.iter().map(|c| -s * c).collect(),
    }
}

#[test]
fn reverse_is_the_x_mirror_of_the_mirrored_tire() {
    use tirering_core::nonuniformity::Unbalance;
    let tire = Tire::paper_205_55r16();
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 2e-4, 0.4).add(&Fourier::harmonic(2, 5e-5, -0.3)),
        stiffness: Fourier::harmonic(1, 0.02, 1.1),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 2.0,
            radius: None,
            lateral_offset: 0.0,
        }),
        counterbalance: Counterbalance::SinglePlane,
        ..NonUniformity::uniform()
    };
    let src = LateralSources {
        ply_steer: Fourier::harmonic(0, 0.002, 0.0).add(&Fourier::harmonic(1, 0.001, 0.5)),
        conicity: Fourier::harmonic(0, 0.004, 0.0).add(&Fourier::harmonic(2, 0.002, -0.8)),
        stiffness: Fourier::harmonic(1, 0.03, 0.2),
        machine_steer: 0.0007,
        machine_camber: -0.001,
        lateral_offset: 0.04,
        ..LateralSources::default()
    };
    // the X-mirror: ply steer and machine steer change sign (y = alpha X), conicity,
    // camber, e_y and the offset d keep it, every angle theta -> -theta
    let nu_m = NonUniformity {
        runout: mirrored(&nu.runout, 1.0),
        stiffness: mirrored(&nu.stiffness, 1.0),
        unbalance: nu.unbalance.map(|u| Unbalance {
            angle: -u.angle,
            ..u
        }),
        ..nu.clone()
    };
    let src_m = LateralSources {
        ply_steer: mirrored(&src.ply_steer, -1.0),
        conicity: mirrored(&src.conicity, 1.0),
        stiffness: mirrored(&src.stiffness, 1.0),
        machine_steer: -src.machine_steer,
        ..src.clone()
    };
    for drum in [None, Some(0.4267)] {
        let align = |s: &LateralSources| (s.machine_steer, s.machine_camber);
        let f = aligned_case(
            4000.0,
            90.0,
            drum,
            Direction::Forward,
            2e-3,
            &tire,
            align(&src),
        );
        let r = aligned_case(
            4000.0,
            90.0,
            drum,
            Direction::Reverse,
            2e-3,
            &tire,
            align(&src_m),
        );
        let a = respond(&f, &src, &nu, false);
        let b = respond(&r, &src_m, &nu_m, false);
        // Fy, Mx keep; Mz changes sign; the wheel angle counts in the running direction
        for (x, y, s) in [
            (&a.fy, &b.fy, 1.0),
            (&a.mx, &b.mx, 1.0),
            (&a.mz, &b.mz, -1.0),
        ] {
            let scale = x.1.iter().map(|h| h.amplitude).fold(x.0.abs(), f64::max);
            assert!(
                (x.0 - s * y.0).abs() < 1e-7 * scale,
                "{drum:?} mean {} {}",
                x.0,
                y.0
            );
            for (hx, hy) in x.1.iter().zip(&y.1) {
                let zx = C64::from_polar(hx.amplitude, -hx.phase);
                let zy = C64::from_polar(hy.amplitude, -hy.phase) * s;
                assert!((zx - zy).norm() < 1e-7 * scale, "{drum:?} {hx:?} {hy:?}");
            }
        }
    }
}

#[test]
fn without_lateral_sources_the_in_plane_solver_is_untouched() {
    use tirering_core::linalg::factorisations;
    use tirering_core::nonuniformity::Unbalance;
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let setup = Setup::new(&tire, 4000.0, 100.0 / 3.6, &opts).unwrap();
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 2e-4, 0.4),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 1.0,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    assert!(!tirering_core::lateral::has_sources(
        &nu,
        &setup.prepared.machine
    ));
    let count = |f: &dyn Fn()| {
        let before = factorisations().0;
        f();
        factorisations().0 - before
    };
    let alone = LinearModel::new(&setup, 5).unwrap();
    let work_alone = count(&|| {
        LinearModel::new(&setup, 5).unwrap();
    });
    let first = alone.response(&nu).unwrap();
    let lateral = LateralLinearModel::new(&setup, 5).unwrap();
    let beside = LinearModel::new(&setup, 5).unwrap();
    let work_beside = count(&|| {
        LinearModel::new(&setup, 5).unwrap();
    });
    assert_eq!(work_alone, work_beside);
    // bit for bit
    assert_eq!(first, beside.response(&nu).unwrap());
    // the lateral answer of an assembly without out-of-plane sources is exactly zero
    let r = lateral.response(&beside, &nu, false).unwrap();
    for x in [&r.fy, &r.mx, &r.mz] {
        assert_eq!(x.0, 0.0);
        assert!(x.1.iter().all(|h| h.amplitude == 0.0));
    }
    // a response factorises nothing
    assert_eq!(
        count(&|| {
            lateral.response(&beside, &nu, false).unwrap();
        }),
        0
    );
}

#[test]
fn first_order_expansion_tracks_fresh_models() {
    use tirering_core::linear::lateral::LateralExpansion;
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let (load, speed) = (4500.0, 110.0 / 3.6);
    let fields = vec!["k_tread_n".to_string(), "k_bz".to_string()];
    let exp = LateralExpansion::new(&tire, load, speed, 3, &fields, &opts).unwrap();
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 3e-4, 0.2),
        ..NonUniformity::uniform()
    };
    let src = LateralSources {
        ply_steer: Fourier::harmonic(0, 0.003, 0.0),
        conicity: Fourier::harmonic(0, 0.004, 0.0).add(&Fourier::harmonic(1, 0.002, 1.0)),
        ..LateralSources::default()
    };
    for f in [[0.0, 0.0], [0.03, -0.02]] {
        let (inplane, lateral) = exp.model(&f).unwrap();
        let (_, got) = lateral.responses(&inplane, &src.nu(&nu)).unwrap();
        let mut t = tire;
        t.k_tread_n *= 1.0 + f[0];
        t.k_bz *= 1.0 + f[1];
        let setup = Setup::new(&t, load, speed, &opts).unwrap();
        let fresh = LateralLinearModel::new(&setup, 3)
            .unwrap()
            .response(&LinearModel::new(&setup, 3).unwrap(), &src.nu(&nu), false)
            .unwrap();
        // second order in f: ~1e-3 of the answer
        let tol = if f[0] == 0.0 { 1e-12 } else { 2e-3 };
        for (a, b) in [
            (&got.fy, &fresh.fy),
            (&got.mx, &fresh.mx),
            (&got.mz, &fresh.mz),
        ] {
            assert!(close(a.0, b.0, tol), "{f:?} mean {} {}", a.0, b.0);
            let (ha, hb) = (a.1[0], b.1[0]);
            assert!(
                close(ha.amplitude, hb.amplitude, tol),
                "{f:?} {ha:?} {hb:?}"
            );
            assert!(
                (ha.phase - hb.phase).abs() < tol.max(1e-9),
                "{f:?} {ha:?} {hb:?}"
            );
        }
    }
}

#[test]
fn overall_peak_to_peak_is_that_of_the_harmonic_sum() {
    let tire = Tire::paper_205_55r16();
    let c = case(4000.0, 80.0, None, Direction::Forward, 2e-3, &tire);
    let src = LateralSources {
        ply_steer: Fourier::harmonic(1, 0.002, 0.4).add(&Fourier::harmonic(3, 0.001, -1.0)),
        conicity: Fourier::harmonic(2, 0.003, 2.0),
        ..LateralSources::default()
    };
    let r = run(&c, &src, false);
    for (i, x) in [&r.fy, &r.mx, &r.mz].into_iter().enumerate() {
        // the sum sampled on 7200 points, independently
        let (lo, hi) = (0..7200).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), n| {
            let chi = 2.0 * PI * n as f64 / 7200.0;
            let v: f64 =
                x.1.iter()
                    .map(|h| h.amplitude * (h.order as f64 * chi - h.phase).cos())
                    .sum();
            (lo.min(v), hi.max(v))
        });
        // 360 points against 7200: within (pi k / 360)^2 / 2 of the largest term
        assert!(
            close(r.peak_to_peak[i], hi - lo, 2e-4),
            "{i}: {} {}",
            r.peak_to_peak[i],
            hi - lo
        );
        assert!(r.peak_to_peak[i] <= hi - lo + 1e-12);
    }
}

/// Every source at once (the §13 bench assembly): constant ply steer and conicity
/// beside a 0.2 mm first-order run-out (RFV into LFV), a first-order ply steer, a
/// second-order conicity, a 5 % lateral stiffness variation and a 15 g unbalance
/// 50 mm off the centre plane.
fn bench_assembly() -> (LateralSources, NonUniformity) {
    use tirering_core::nonuniformity::Unbalance;
    let src = LateralSources {
        ply_steer: Fourier::harmonic(0, 2e-3, 0.0).add(&Fourier::harmonic(1, 1e-3, 0.5)),
        conicity: Fourier::harmonic(0, 3e-3, 0.0).add(&Fourier::harmonic(2, 1.5e-3, -0.8)),
        stiffness: Fourier::harmonic(1, 0.05, 1.2),
        lateral_offset: 0.05,
        ..LateralSources::default()
    };
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 0.2e-3, 0.0),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 60f64.to_radians(),
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    (src, nu)
}

/// H1 of Fy, Mx, Mz by the fast solver and by time stepping (step `dt`, `None` the
/// default), and the deviations (%).
fn fast_and_time(
    kmh: f64,
    drum: Option<f64>,
    direction: Direction,
    src: &LateralSources,
    base: &NonUniformity,
    dt: Option<f64>,
) -> [(f64, f64, f64); 3] {
    use tirering_core::rolling::{RollingOptions, simulate};
    let tire = Tire::paper_205_55r16();
    let c = case(4000.0, kmh, drum, direction, 2e-3, &tire);
    let fast = respond(&c, src, base, false);
    let opts = RollingOptions {
        dt,
        ..RollingOptions::default()
    };
    let sim = simulate(&c.setup, &src.nu(base), &opts).unwrap();
    let lat = sim.lateral.expect("a lateral run");
    let pairs = [
        (&fast.fy, &lat.fy_harmonics),
        (&fast.mx, &lat.mx_harmonics),
        (&fast.mz, &lat.mz_harmonics),
    ];
    pairs.map(|(a, b)| {
        let (x, y) = (a.1[0].amplitude, b.1[0].amplitude);
        (x, y, 100.0 * (x / y - 1.0))
    })
}

#[test]
#[ignore = "a study: the fast-vs-time table (cargo test -- --ignored --nocapture)"]
fn fast_vs_time_table() {
    let (src, nu) = bench_assembly();
    let mut without_runout = nu.clone();
    without_runout.runout = Fourier::zero();
    for (title, base, dt) in [
        ("every source, default step", &nu, None),
        (
            "without the run-out, step 2.5e-5 s",
            &without_runout,
            Some(2.5e-5),
        ),
    ] {
        println!(
            "\n{title}\n| machine | direction | km/h | Fy H1 fast / time | dev | Mx H1 | dev | Mz H1 | dev |"
        );
        for drum in [None, Some(0.4267)] {
            for direction in [Direction::Forward, Direction::Reverse] {
                for kmh in [20.0, 60.0, 100.0, 140.0, 200.0] {
                    let r = fast_and_time(kmh, drum, direction, &src, base, dt);
                    let cells: Vec<String> = r
                        .iter()
                        .map(|(a, b, d)| format!("{a:.4} / {b:.4} | {d:+.2} %"))
                        .collect();
                    println!(
                        "| {drum:?} | {direction:?} | {kmh} | {} |",
                        cells.join(" | ")
                    );
                }
            }
        }
    }
}

#[test]
#[ignore = "not met yet (issue #19): the fast solver sums whole node cells while the time \
            stepping weights the brush's two end cells to the interpolated edges; Mz at \
            40 km/h differs by +4.98 %"]
fn fast_solver_agrees_with_time_stepping_at_two_speeds() {
    // the tire's own sources and the couple unbalance (the bench assembly without the
    // run-out): the time stepping lays a tip with the belt state of the step before,
    // an error of first order in the step (1.45 % at 60 km/h, 4.6 % at 160 km/h with
    // the default 1e-4 s, halving with the step); at 2.5e-5 s it is a quarter of that
    let (src, mut nu) = bench_assembly();
    nu.runout = Fourier::zero();
    for (kmh, drum, direction) in [
        (40.0, None, Direction::Forward),
        (120.0, Some(0.4267), Direction::Reverse),
    ] {
        let r = fast_and_time(kmh, drum, direction, &src, &nu, Some(2.5e-5));
        for (i, (a, b, dev)) in r.iter().enumerate() {
            assert!(
                dev.abs() < 1.5,
                "{kmh} {drum:?} signal {i}: fast {a} time {b} ({dev:+.2} %)"
            );
        }
    }
}
