//! The lateral fast solver (SPEC §13) against closed forms and independent
//! calculations.

use std::f64::consts::PI;

use nalgebra::Complex;
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::LinearModel;
use tirering_core::linear::lateral::{LateralBelt, LateralModel, LateralResponse, LateralSources};
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{Fourier, NonUniformity};
use tirering_core::setup::Setup;

type C64 = Complex<f64>;

struct Case {
    setup: Setup,
    inplane: LinearModel,
    lateral: LateralModel,
}

fn case(load: f64, kmh: f64, drum: Option<f64>, direction: Direction, spacing: f64, belt: &LateralBelt) -> Case {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions {
        node_spacing: spacing,
        machine: Machine {
            drum_radius: drum,
            direction,
        },
        ..ContactOptions::default()
    };
    let setup = Setup::new(&tire, load, kmh / 3.6, &opts).unwrap();
    let inplane = LinearModel::new(&setup, 3).unwrap();
    let lateral = LateralModel::new(&setup, 3, belt).unwrap();
    Case {
        setup,
        inplane,
        lateral,
    }
}

fn run(c: &Case, src: &LateralSources, held: bool) -> LateralResponse {
    c.lateral
        .response(&c.inplane, &NonUniformity::uniform(), src, held)
        .unwrap()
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

#[test]
fn explore() {
    let tire = Tire::paper_205_55r16();
    let belt = LateralBelt::defaults(&tire);
    for spacing in [2e-3, 1e-3, 5e-4] {
        let c = case(4000.0, 5.0, None, Direction::Forward, spacing, &belt);
        let sol = &c.setup.solution;
        let l = sol.contact_length;
        let re = sol.effective_radius;
        let kr = belt.k_tread_y * tire.r / re;
        let alpha = 0.01;
        let r = run(&c, &ply(alpha), true);
        let closed = kr * alpha * l * l / 2.0;
        println!("{spacing} L {l} fy {} closed {closed} rel {}", r.fy.0, r.fy.0 / closed - 1.0);
        let a = l / 2.0;
        let g = 0.01;
        let r = run(&c, &conicity(g), true);
        let closed = -2.0 / 3.0 * kr * g * a * a * a / tire.free_radius();
        println!("   con fy {} closed {closed} rel {}", r.fy.0, r.fy.0 / closed - 1.0);
        let free = run(&c, &ply(alpha), false);
        println!("   free fy {} ratio {}", free.fy.0, free.fy.0 / run(&c, &ply(alpha), true).fy.0);
    }
    let _ = (PI, C64::new(0.0, 0.0));
}

/// An independent reference: the lateral model stepped in time on the setup's static
/// patch (no in-plane variation). The step is the time a tip takes to pass one node,
/// so the laid tips move exactly one node per step; a tip entering is laid at the
/// leading edge at its entry instant (the belt state interpolated within the step,
/// implicit); the belt by Newmark average acceleration with the gyroscopic coupling.
/// Returns the spindle `[Fy, Mx, Mz]` over the last revolution, sampled per step.
fn stepped(c: &Case, belt: &LateralBelt, src: &LateralSources, nu: &NonUniformity, revolutions: usize) -> (usize, [Vec<f64>; 3]) {
    use nalgebra::{Matrix3, Vector3};
    use tirering_core::contact::Road;
    let s = &c.setup;
    let tire = s.tire;
    let grid = s.prepared.grid;
    let road = Road::at_belt(s.loaded_radius, s.effective_radius, &s.q0, tire.r, s.prepared.machine.drum_radius);
    let omega = s.omega;
    let sigma = omega.signum();
    let dphi = grid.dphi;
    let dt = dphi / omega.abs();
    let per_rev = (2.0 * PI / dphi).round() as usize;
    assert!((per_rev as f64 * dphi - 2.0 * PI).abs() < 1e-9, "whole steps per revolution");
    let r0 = tire.r + tire.h0;
    let h_c = road.distance;
    let ds = tire.r * dphi;
    let nodes: Vec<usize> = (0..grid.len).filter(|&j| s.state.active[j]).collect();
    let x: Vec<f64> = nodes.iter().map(|&j| -road.tip(grid.phi(j)).0).collect();
    let z: Vec<f64> = nodes.iter().map(|&j| -road.tip(grid.phi(j)).1).collect();
    let nf: Vec<f64> = nodes.iter().map(|&j| s.solution.line_load[j] * ds).collect();
    let phi_e = s.solution.phi_entry;
    let x_e = -road.tip(phi_e).0;
    // the entering node and the fraction of a step since its tip was laid
    let entry = if sigma > 0.0 { 0 } else { nodes.len() - 1 };
    let late = (grid.phi(nodes[entry]) - phi_e).abs() / dphi;
    assert!((0.0..=1.0).contains(&late));
    let lam = 1.0 - late;
    let b = |xx: f64| Vector3::new(1.0, h_c - xx * xx / (2.0 * r0), xx);
    let steer = |th: f64| src.ply_steer.eval(th) + src.machine_steer;
    let camber = |th: f64| src.conicity.eval(th) + src.machine_camber;
    let offset = |th: f64, xx: f64| steer(th) * xx - camber(th) * xx * xx / (2.0 * r0);
    let kap = |th: f64| belt.k_tread_y * ds * (1.0 + src.stiffness.eval(th));
    let (m_a, theta_a, r_ua) = nu.unbalance_terms(s.effective_radius);
    let mass = Matrix3::from_diagonal(&Vector3::new(belt.m_b + m_a, belt.i_bx, belt.i_bz));
    let kk = [belt.k_by, belt.k_bgamma, belt.k_bpsi];
    let mm = [belt.m_b, belt.i_bx, belt.i_bz];
    let cc: Vec<f64> = (0..3).map(|i| 2.0 * belt.zeta[i] * (kk[i] * mm[i]).sqrt()).collect();
    let stiff = Matrix3::from_diagonal(&Vector3::new(kk[0], kk[1], kk[2]));
    let mut damp = Matrix3::from_diagonal(&Vector3::new(cc[0], cc[1], cc[2]));
    damp[(1, 2)] -= belt.i_b * omega;
    damp[(2, 1)] += belt.i_b * omega;
    let f_n: f64 = nf.iter().sum();
    let theta = |j: usize, t: f64| grid.phi(nodes[j]) - omega * t;
    // tips laid at t = 0 with the belt at rest
    let mut tip: Vec<f64> = (0..nodes.len()).map(|j| offset(theta(j, 0.0), x_e)).collect();
    let (mut p, mut v, mut a) = (Vector3::<f64>::zeros(), Vector3::zeros(), Vector3::zeros());
    let couple = |t: f64| {
        let ang = theta_a + omega * t;
        let amp = m_a * r_ua * omega * omega;
        let d = src.lateral_offset;
        Vector3::new(0.0, -d * amp * ang.cos(), d * amp * ang.sin())
    };
    let total = revolutions * per_rev;
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for n in 1..=total {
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
                l[(1, 0)] -= 0.0;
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
        let rhs = f_ext + mass * (p * (4.0 / (dt * dt)) + v * (4.0 / dt) + a) + damp * (p * (2.0 / dt) + v);
        let pn = keff.lu().solve(&rhs).unwrap();
        let vn = (pn - p) * (2.0 / dt) - v;
        let an = (pn - p) * (4.0 / (dt * dt)) - v * (4.0 / dt) - a;
        tip[entry] = laid_old + b(x_e).dot(&pn) * lam;
        p = pn;
        v = vn;
        a = an;
        if n > total - per_rev {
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

fn window_case(load: f64, kmh: f64, direction: Direction, belt: &LateralBelt) -> Case {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions {
        window: PI / 8.0,
        machine: Machine {
            drum_radius: None,
            direction,
        },
        ..ContactOptions::default()
    };
    let setup = Setup::new(&tire, load, kmh / 3.6, &opts).unwrap();
    let inplane = LinearModel::new(&setup, 3).unwrap();
    let lateral = LateralModel::new(&setup, 3, belt).unwrap();
    Case {
        setup,
        inplane,
        lateral,
    }
}

#[test]
fn explore_stepped() {
    use tirering_core::nonuniformity::Unbalance;
    use tirering_core::uniformity::harmonics;
    let tire = Tire::paper_205_55r16();
    let belt = LateralBelt::defaults(&tire);
    let cases: Vec<(f64, Direction, LateralSources, NonUniformity)> = vec![
        (5.0, Direction::Forward, LateralSources { ply_steer: Fourier::harmonic(1, 0.01, 0.3), ..Default::default() }, NonUniformity::uniform()),
        (60.0, Direction::Reverse, LateralSources { ply_steer: Fourier::harmonic(0, 0.003, 0.0), conicity: Fourier::harmonic(2, 0.01, 0.7), ..Default::default() }, NonUniformity::uniform()),
        (120.0, Direction::Forward, LateralSources { ply_steer: Fourier::harmonic(0, 0.003, 0.0), stiffness: Fourier::harmonic(1, 0.1, -0.4), ..Default::default() }, NonUniformity::uniform()),
        (120.0, Direction::Forward, LateralSources { lateral_offset: 0.05, ..Default::default() }, NonUniformity { unbalance: Some(Unbalance { mass: 0.015, angle: 0.8, radius: None }), ..NonUniformity::uniform() }),
    ];
    for (kmh, dir, src, nu) in cases {
        let c = window_case(4000.0, kmh, dir, &belt);
        let fast = c.lateral.response(&c.inplane, &nu, &src, false).unwrap();
        let revs = 3 + (kmh / 5.0) as usize;
        let (per_rev, out) = stepped(&c, &belt, &src, &nu, revs);
        for (i, (name, f)) in [("fy", &fast.fy), ("mx", &fast.mx), ("mz", &fast.mz)].into_iter().enumerate() {
            let (mean, h) = harmonics(&out[i], per_rev, 3);
            println!("{kmh} {dir:?} {name}: mean {:.6} vs {:.6}; H1 {:.6} {:.5} vs {:.6} {:.5}; H2 {:.6} vs {:.6}", f.0, mean, f.1[0].amplitude, f.1[0].phase, h[0].amplitude, h[0].phase, f.1[1].amplitude, h[1].amplitude);
        }
    }
}
