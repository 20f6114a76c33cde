//! The out-of-plane model in time stepping against the closed forms of SPEC §13 and
//! an independent frequency-domain computation: brush cornering stiffness and
//! trail, conicity, their load scaling, lateral stiffness variation, the couple
//! unbalance on the gyroscopic belt, relaxation, the mirror and flip rules, and the
//! one-way coupling (in-plane answers unchanged to the bit).

use nalgebra::{Complex, Matrix3, Vector3};
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::lateral::patch::Patch;
use tirering_core::machine::{Direction, Machine};
use tirering_core::nonuniformity::{
    Counterbalance, Fourier, LateralSources, NonUniformity, Unbalance,
};
use tirering_core::rolling::{LateralSimulation, RollingOptions, Setup, Simulation, simulate};
use tirering_core::uniformity::Harmonic;

type C = Complex<f64>;

/// The paper's tire with the belt held stiff out of plane (k_b* -> inf).
fn held() -> Tire {
    Tire {
        k_by: 1e12,
        k_bgamma: 1e12,
        k_bpsi: 1e12,
        ..Tire::paper_205_55r16()
    }
}

fn setup(tire: &Tire, load: f64, kmh: f64, direction: Direction) -> Setup {
    let opts = ContactOptions {
        machine: Machine {
            direction,
            ..Machine::FLAT
        },
        ..ContactOptions::default()
    };
    Setup::new(tire, load, kmh / 3.6, &opts).unwrap()
}

fn run(s: &Setup, nu: &NonUniformity) -> (Simulation, LateralSimulation) {
    let r = simulate(s, nu, &RollingOptions::default()).unwrap();
    let lat = r
        .lateral
        .clone()
        .expect("a lateral source runs the lateral model");
    (r, lat)
}

fn lateral(l: LateralSources) -> NonUniformity {
    NonUniformity {
        lateral: l,
        ..NonUniformity::uniform()
    }
}

fn constant(a: f64) -> Fourier {
    Fourier::harmonic(0, a, 0.0)
}

/// k_r = k'_Y R / R_e: the lateral stiffness per unit road length.
fn k_r(s: &Setup) -> f64 {
    s.tire.k_tread_y * s.tire.r / s.effective_radius
}

/// The mean of the spindle signal `c` (0 fy, 1 mx, 2 mz).
fn mean(l: &LateralSimulation, c: usize) -> f64 {
    [&l.fy_harmonics, &l.mx_harmonics, &l.mz_harmonics][c].0
}

fn first_harmonic(h: &(f64, Vec<Harmonic>)) -> C {
    C::from_polar(h.1[0].amplitude, h.1[0].phase)
}

fn mean_of(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn close(got: f64, expect: f64, rel: f64, what: &str) {
    eprintln!(
        "{what}: {:.2e} relative (allowed {rel:.0e})",
        (got / expect - 1.0).abs()
    );
    assert!(
        (got - expect).abs() <= rel * expect.abs(),
        "{what}: {got} vs {expect} ({:.2e} relative)",
        (got / expect - 1.0).abs()
    );
}

/// `int_{X_x}^{X_e} X^p (X_e - X) dX`, p = 0 or 1, over the patch's edges.
fn triangle_moment(p: &Patch, power: i32) -> f64 {
    let (e, x) = (p.entry.x, p.exit.x);
    // antiderivative of X^p (X_e - X)
    let f = |t: f64| match power {
        0 => e * t - t * t / 2.0,
        _ => e * t * t / 2.0 - t * t * t / 3.0,
    };
    f(e) - f(x)
}

#[test]
fn brush_cornering_stiffness_trail_and_their_load_scaling_with_the_belt_held() {
    let t = held();
    let alpha = 2e-3;
    let mut fy_at = Vec::new();
    for load in [3000.0, 6000.0] {
        let s = setup(&t, load, 20.0, Direction::Forward);
        let (r, l) = run(
            &s,
            &lateral(LateralSources {
                ply_steer: constant(alpha),
                ..LateralSources::default()
            }),
        );
        let p = &l.patch;
        // the model's own contact length: the static one of §4 and the patch's edges
        close(
            p.length(),
            s.solution.contact_length,
            2e-3,
            "contact length",
        );
        let fy = k_r(&s) * alpha * triangle_moment(p, 0);
        close(mean(&l, 0), fy, 2e-3, "Fy = k_r alpha L^2 / 2");
        close(
            fy,
            k_r(&s) * alpha * p.length().powi(2) / 2.0,
            1e-12,
            "triangle",
        );
        // Mz about the wheel centre: the trail moment plus the belt centre's lever
        // X_b Fy (X_b = -x_b)
        let mz = k_r(&s) * alpha * triangle_moment(p, 1) - mean_of(&r.x_b) * fy;
        close(mean(&l, 2), mz, 5e-3, "Mz = k_r alpha int X (X_e - X) dX");
        // the trail is about L/6 behind the patch centre (Mz < 0 for Fy > 0)
        assert!(mz < 0.0 && (-mz / fy / (p.length() / 6.0) - 1.0).abs() < 0.1);
        fy_at.push((fy, mean(&l, 0), p.length()));
        // reverse: Fy and Mx change sign, Mz does not (the trail follows the travel)
        let sr = setup(&t, load, 20.0, Direction::Reverse);
        let (_, lr) = run(
            &sr,
            &lateral(LateralSources {
                ply_steer: constant(alpha),
                ..LateralSources::default()
            }),
        );
        for (c, sign) in [(0, -1.0), (1, -1.0), (2, 1.0)] {
            close(
                mean(&lr, c),
                sign * mean(&l, c),
                1e-6,
                "ply steer in reverse",
            );
        }
    }
    // a^2: the ratio of the two loads' forces is that of their squared lengths
    let ratio = fy_at[1].1 / fy_at[0].1;
    close(
        ratio,
        (fy_at[1].2 / fy_at[0].2).powi(2),
        3e-3,
        "ply steer a^2 scaling",
    );
}

#[test]
fn conicity_force_its_direction_rules_and_a_cubed_scaling_with_the_belt_held() {
    let t = held();
    let gamma = 3e-3;
    let cone = |flipped: bool| {
        lateral(LateralSources {
            conicity: constant(gamma),
            conicity_flipped: flipped,
            ..LateralSources::default()
        })
    };
    let mut at = Vec::new();
    for load in [3000.0, 6000.0] {
        let s = setup(&t, load, 20.0, Direction::Forward);
        let (_, l) = run(&s, &cone(false));
        let p = &l.patch;
        let r0 = t.free_radius();
        // y_tip - y_base = -gamma (X_e^2 - X^2) / (2 R0) over the model's patch
        let (e, x) = (p.entry.x, p.exit.x);
        let integral = e * e * (e - x) - (e.powi(3) - x.powi(3)) / 3.0;
        let fy = -k_r(&s) * gamma * integral / (2.0 * r0);
        close(mean(&l, 0), fy, 3e-3, "conicity Fy");
        // the symmetric-patch closed form -(2/3) k_r gamma a^3 / R0
        let a = p.length() / 2.0;
        close(
            fy,
            -2.0 / 3.0 * k_r(&s) * gamma * a.powi(3) / r0,
            2e-2,
            "symmetric form",
        );
        assert!(fy < 0.0, "a top leaning to -Y pushes toward -Y");
        at.push((mean(&l, 0), p.length()));
        if load == 3000.0 {
            // the same sign in reverse (Fy, Mx keep; Mz changes sign) ...
            let sr = setup(&t, load, 20.0, Direction::Reverse);
            let (_, lr) = run(&sr, &cone(false));
            for (c, sign) in [(0, 1.0), (1, 1.0), (2, -1.0)] {
                close(
                    mean(&lr, c),
                    sign * mean(&l, c),
                    1e-6,
                    "conicity in reverse",
                );
            }
            // ... and every one of Fy, Mx, Mz changes sign turned over on the rim
            let (_, lf) = run(&s, &cone(true));
            for c in 0..3 {
                close(mean(&lf, c), -mean(&l, c), 1e-9, "conicity flipped");
            }
        }
    }
    close(
        at[1].0 / at[0].0,
        (at[1].1 / at[0].1).powi(3),
        6e-3,
        "conicity a^3 scaling",
    );
}

#[test]
fn lateral_stiffness_variation_under_ply_steer_is_the_patch_weighted_variation() {
    // belt held, 5 km/h: Fy(psi) = k_r alpha sum (X_e - X_j)(1 + e_y(theta_j)), with
    // theta_j = phi_j - psi - theta_b and the tip of node j at X = -(R_e phi + shift)
    let t = held();
    let (alpha, e1, theta1) = (2e-3, 0.2, 0.7);
    let s = setup(&t, 4000.0, 5.0, Direction::Forward);
    let (r, l) = run(
        &s,
        &lateral(LateralSources {
            ply_steer: constant(alpha),
            stiffness: Fourier::harmonic(1, e1, theta1),
            ..LateralSources::default()
        }),
    );
    let p = &l.patch;
    let theta_b = mean_of(&r.theta_b);
    // phi of the tip at X: X = -(R_e phi + c) with c from the patch's own nodes
    let n0 = p.nodes[0];
    let c = -n0.x - s.effective_radius * n0.phi;
    let m = 20000;
    let (e, x) = (p.entry.x, p.exit.x);
    let mut phasor = C::new(0.0, 0.0);
    for i in 0..m {
        let xx = x + (e - x) * (i as f64 + 0.5) / m as f64;
        let phi = -(xx + c) / s.effective_radius;
        // cos(psi - (phi - theta_b - theta1)) has the phasor e^{i (phi - theta_b - theta1)}
        phasor += C::from_polar((e - xx) * (e - x) / m as f64, phi - theta_b - theta1);
    }
    let expect = phasor * k_r(&s) * alpha * e1;
    let got = first_harmonic(&l.fy_harmonics);
    eprintln!(
        "LFV H1: {:.2e} relative",
        (got - expect).norm() / expect.norm()
    );
    assert!(
        (got - expect).norm() < 3e-3 * expect.norm(),
        "LFV H1 {got} vs {expect}"
    );
    // the weighting by X_e - X over the patch makes it ~0.997 of k_r alpha L^2/2 e_1
    let ratio = expect.norm() / (k_r(&s) * alpha * triangle_moment(p, 0) * e1);
    assert!(ratio > 0.99 && ratio < 1.0, "{ratio}");
}

/// The gyroscopic 2-DOF belt (tilt, yaw) driven by the couple `(mx, mz)` at the
/// frequency `w` (rad/s) of the running wheel angle, the tilt stiffness lowered by
/// `dk` and the normal load's lever on the yaw `nx` (sum N_j X_j): spindle phasors
/// `(k_g + i w c_g) Gamma`, `(k_p + i w c_p) Psi`.
fn gyroscopic_two_dof(t: &Tire, omega: f64, dk: f64, nx: f64, mx: C, mz: C) -> (C, C) {
    let w = omega.abs();
    let i = C::new(0.0, 1.0);
    let h = t.i_b * omega;
    let (cg, cp) = (t.c_bgamma(), t.c_bpsi());
    let a11 = C::new(t.k_bgamma - dk - w * w * t.i_bx, 0.0) + i * w * cg;
    let a12 = -i * w * h - nx;
    let a21 = i * w * h;
    let a22 = C::new(t.k_bpsi - w * w * t.i_bz, 0.0) + i * w * cp;
    let det = a11 * a22 - a12 * a21;
    let g = (mx * a22 - a12 * mz) / det;
    let p = (a11 * mz - a21 * mx) / det;
    ((t.k_bgamma + i * w * cg) * g, (t.k_bpsi + i * w * cp) * p)
}

#[test]
fn couple_unbalance_is_the_gyroscopic_two_dof_belt() {
    let t = Tire {
        k_tread_y: 0.0,
        ..Tire::paper_205_55r16()
    };
    let (mass, d, theta_a) = (0.02, 0.06, 0.5);
    for kmh in [60.0, 120.0, 200.0] {
        let s = setup(&t, 4000.0, kmh, Direction::Forward);
        let nu = NonUniformity {
            unbalance: Some(Unbalance {
                mass,
                angle: theta_a,
                radius: None,
                lateral_offset: d,
            }),
            ..NonUniformity::uniform()
        };
        let (r, l) = run(&s, &nu);
        let p = &l.patch;
        let r0 = t.free_radius();
        let dk =
            p.load() * p.h_c - p.nodes.iter().map(|n| n.n * n.x * n.x).sum::<f64>() / (2.0 * r0);
        let nx: f64 = p.nodes.iter().map(|n| n.n * n.x).sum();
        // the couple (d F_Z, -d F_X) of F = m_a R_ua w^2 (-sin a, 0, -cos a) (ISO),
        // a = theta_a + psi + theta_b: phasors -d A e^{i(theta_a + theta_b)}, -i d A ...
        let amp = mass * s.effective_radius * s.omega * s.omega;
        let e = C::from_polar(d * amp, theta_a + mean_of(&r.theta_b));
        let (mx, mz) = gyroscopic_two_dof(&t, s.omega, dk, nx, -e, C::new(0.0, -1.0) * e);
        // harmonics A cos(psi - p) are the phasors A e^{-i p} of e^{i psi}
        let (gx, gz) = (
            first_harmonic(&l.mx_harmonics).conj(),
            first_harmonic(&l.mz_harmonics).conj(),
        );
        for (got, expect, what) in [(gx, mx, "Mx"), (gz, mz, "Mz")] {
            eprintln!(
                "{kmh} km/h {what}: amplitude {:.2e} relative, phase {:.2e} rad",
                got.norm() / expect.norm() - 1.0,
                (got / expect).arg()
            );
            assert!(
                (got - expect).norm() < 5e-3 * expect.norm(),
                "{kmh} km/h {what}: {got} vs {expect} ({:.2e})",
                (got - expect).norm() / expect.norm()
            );
        }
        // no lateral force: y_b stays 0
        assert!(l.fy_harmonics.1[0].amplitude < 1e-9 * gx.norm());
        // two-plane rim masses take the couple itself off the spindle (rim angle
        // theta_a + psi): Mx gains +d A cos(psi + theta_a), the belt moving as before
        let two = NonUniformity {
            counterbalance: Counterbalance::TwoPlane,
            ..nu.clone()
        };
        let (_, l2) = run(&s, &two);
        let cancel = C::from_polar(d * amp, theta_a);
        let dx = first_harmonic(&l2.mx_harmonics).conj() - (gx + cancel);
        // (the two runs stop at their own steady revolutions: what is left of the
        // transient differs within the steady tolerance, 1e-4)
        assert!(dx.norm() < 2e-4 * gx.norm(), "{kmh}: two-plane Mx {dx}");
    }
}

#[test]
fn gyroscopic_splitting_keeps_the_product_of_the_squared_frequencies() {
    use tirering_core::lateral::belt::{LateralBelt, LateralNewmark};
    // the free belt, time-stepped: the eigenvalues e^{i theta} of one Newmark step
    // give the frequencies back through w = (2/dt) tan(theta/2) (trapezoidal rule)
    let t = Tire {
        zeta_by: 0.0,
        zeta_bgamma: 0.0,
        zeta_bpsi: 0.0,
        ..Tire::paper_205_55r16()
    };
    let dt = 1e-4;
    let product = t.k_bgamma * t.k_bpsi / (t.i_bx * t.i_bz);
    let mut split = Vec::new();
    for omega in [0.0, 60.0, 120.0, 180.0, -180.0] {
        let nm = LateralNewmark::new(LateralBelt::new(&t, omega), dt);
        // the 6x6 step map from unit initial states (q, v)
        let mut map = nalgebra::DMatrix::<f64>::zeros(6, 6);
        for c in 0..6 {
            let mut q = Vector3::zeros();
            let mut v = Vector3::zeros();
            if c < 3 {
                q[c] = 1.0
            } else {
                v[c - 3] = 1.0
            }
            let s = nm.initial(q, v, Vector3::zeros());
            let s1 = nm.step(&s, &Vector3::zeros(), &Matrix3::zeros()).unwrap();
            for r in 0..3 {
                map[(r, c)] = s1.q[r];
                map[(r + 3, c)] = s1.v[r];
            }
        }
        let mut w: Vec<f64> = map
            .complex_eigenvalues()
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| 2.0 / dt * (z.arg() / 2.0).tan())
            .collect();
        w.sort_by(f64::total_cmp);
        // translation, and the tilt/yaw pair: find the pair as the two not at sqrt(k_by/m_b)
        let wy = (t.k_by / t.m_b).sqrt();
        let pair: Vec<f64> = w
            .iter()
            .copied()
            .filter(|x| (x - wy).abs() > 1e-6 * wy)
            .collect();
        assert_eq!(pair.len(), 2, "{omega}: {w:?}");
        close(
            pair[0].powi(2) * pair[1].powi(2),
            product,
            1e-8,
            "product of squared frequencies",
        );
        split.push(pair[1] - pair[0]);
    }
    // the waves split apart as the spin grows, alike in both directions
    assert!(split[1] < split[2] && split[2] < split[3], "{split:?}");
    close(split[4], split[3], 1e-9, "reverse splits alike");
}

/// The quasi-static... the steady brush-and-belt response in the frequency domain,
/// computed independently of the time stepper: belt phasors Q at the frequency `w` of
/// the wheel angle, each element laid at the entry a transit time `(X_e - X)/V`
/// before, `(K - w^2 M + i w (C + G)) Q = F_c(Q) + F_s` with the ply steer phasor
/// `alpha_j` at each node. Returns the spindle Fy phasor.
fn frequency_domain_fy(t: &Tire, s: &Setup, p: &Patch, w: f64, alpha: &dyn Fn(f64) -> C) -> C {
    let i = C::new(0.0, 1.0);
    let r0 = t.free_radius();
    let v = (s.effective_radius * s.omega).abs();
    let dx = (p.nodes[1].x - p.nodes[0].x).abs();
    let n = p.nodes.len();
    let k_node = t.k_tread_y * t.r * s.prepared.grid.dphi;
    let (e, h) = (p.entry, p.h_c);
    let a = |x: f64| {
        [
            C::new(1.0, 0.0),
            C::new(h - x * x / (2.0 * r0), 0.0),
            C::new(x, 0.0),
        ]
    };
    // F = A Q + b, A (3x3 complex), b (3)
    let mut am = [[C::new(0.0, 0.0); 3]; 3];
    let mut b = [C::new(0.0, 0.0); 3];
    let ae = a(e.x);
    for (j, node) in p.nodes.iter().enumerate() {
        let x = node.x;
        // end cells as the model weights them
        let low_edge = if s.omega >= 0.0 { p.entry.x } else { p.exit.x };
        let high_edge = if s.omega >= 0.0 { p.exit.x } else { p.entry.x };
        let weight = if j == 0 {
            (0.5 * dx + (x - low_edge).abs()) / dx
        } else if j == n - 1 {
            (0.5 * dx + (x - high_edge).abs()) / dx
        } else {
            1.0
        };
        let k = k_node * weight;
        let delay = (-i * w * ((e.x - x).abs() / v)).exp();
        let aj = a(x);
        // deflection = (a(X_e) delay - a(X)) . Q + alpha (X_e - X)
        let dq: Vec<C> = (0..3).map(|c| ae[c] * delay - aj[c]).collect();
        let src = alpha(node.phi) * (e.x - x);
        // f = k deflection; F_cy += f; M_cz += X f;
        // M_cx += (y_tip - y_b) N - Z f, y_tip - y_b = a(X).Q - Q_y + alpha X + deflection
        for c in 0..3 {
            am[0][c] += k * dq[c];
            am[2][c] += k * dq[c] * x;
            let lever = if c == 0 { C::new(0.0, 0.0) } else { aj[c] };
            am[1][c] += (lever + dq[c]) * node.n - k * dq[c] * node.z;
        }
        b[0] += k * src;
        b[2] += k * src * x;
        b[1] += (alpha(node.phi) * x + src) * node.n - k * src * node.z;
    }
    let hgyro = t.i_b * s.omega;
    let mass = [t.m_b, t.i_bx, t.i_bz];
    let stiff = [t.k_by, t.k_bgamma, t.k_bpsi];
    let damp = [t.c_by(), t.c_bgamma(), t.c_bpsi()];
    let mut sys = nalgebra::Matrix3::<C>::zeros();
    for r in 0..3 {
        for c in 0..3 {
            sys[(r, c)] = -am[r][c];
        }
        sys[(r, r)] += C::new(stiff[r] - w * w * mass[r], 0.0) + i * w * damp[r];
    }
    sys[(1, 2)] += -i * w * hgyro;
    sys[(2, 1)] += i * w * hgyro;
    let q = sys
        .lu()
        .solve(&nalgebra::Vector3::new(b[0], b[1], b[2]))
        .unwrap();
    (t.k_by + i * w * t.c_by()) * q[0]
}

#[test]
fn the_belt_relaxes_a_first_order_ply_steer() {
    let t = Tire::paper_205_55r16();
    let alpha = 2e-3;
    let s = setup(&t, 4000.0, 5.0, Direction::Forward);
    let (_, lc) = run(
        &s,
        &lateral(LateralSources {
            ply_steer: constant(alpha),
            ..LateralSources::default()
        }),
    );
    let (r1, l1) = run(
        &s,
        &lateral(LateralSources {
            ply_steer: Fourier::harmonic(1, alpha, 0.0),
            ..LateralSources::default()
        }),
    );
    let theta_b = mean_of(&r1.theta_b);
    // the constant ply steer with the belt free: the frequency-domain model at w = 0
    let fd0 = frequency_domain_fy(&t, &s, &lc.patch, 0.0, &|_| C::new(alpha, 0.0));
    close(mean(&lc, 0), fd0.re, 3e-3, "belt-free cornering force");
    // first order: alpha cos(theta_j), theta_j = phi_j - psi - theta_b
    let fd1 = frequency_domain_fy(&t, &s, &l1.patch, s.omega, &|phi| {
        C::from_polar(alpha, -(phi - theta_b))
    });
    let got = first_harmonic(&l1.fy_harmonics);
    // harmonics F = A cos(psi - p): phasor A e^{-i p} in the e^{i psi} convention
    let got = got.conj();
    let relaxed = got.norm() / mean(&lc, 0);
    eprintln!(
        "relaxation: H1 vs frequency domain {:.2e} relative, ratio {relaxed:.4} (frequency domain {:.4})",
        (got - fd1).norm() / fd1.norm(),
        fd1.norm() / fd0.re
    );
    assert!((got - fd1).norm() < 1e-2 * fd1.norm(), "H1 {got} vs {fd1}");
    assert!(
        (0.65..0.78).contains(&relaxed),
        "relaxed to {relaxed} (SPEC: ~0.71)"
    );
    // with the belt held the first order keeps ~0.997 of the constant one's force
    let th = held();
    let sh = setup(&th, 4000.0, 5.0, Direction::Forward);
    let (_, hc) = run(
        &sh,
        &lateral(LateralSources {
            ply_steer: constant(alpha),
            ..LateralSources::default()
        }),
    );
    let (_, h1) = run(
        &sh,
        &lateral(LateralSources {
            ply_steer: Fourier::harmonic(1, alpha, 0.0),
            ..LateralSources::default()
        }),
    );
    let kept = h1.fy_harmonics.1[0].amplitude / mean(&hc, 0);
    eprintln!("belt held: first order keeps {kept:.5}");
    assert!((0.99..1.0).contains(&kept), "belt held: {kept}");
}

/// Every source at once, in-plane ones included, and its X-mirror image.
fn rich(mirror: bool) -> NonUniformity {
    let m = |f: Fourier| if mirror { f.mirrored() } else { f };
    let neg = |f: Fourier| Fourier {
        cos: f.cos.iter().map(|c| -c).collect(),
        sin: f.sin.iter().map(|c| -c).collect(),
    };
    let ply = Fourier::harmonic(0, 1e-3, 0.0).add(&Fourier::harmonic(1, 6e-4, 0.4));
    NonUniformity {
        runout: m(Fourier::harmonic(1, 2e-4, 0.3)),
        stiffness: m(Fourier::harmonic(2, 0.02, -0.5)),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: if mirror { -1.1 } else { 1.1 },
            radius: None,
            lateral_offset: 0.04,
        }),
        lateral: LateralSources {
            conicity: m(Fourier::harmonic(0, 2e-3, 0.0).add(&Fourier::harmonic(2, 5e-4, 0.9))),
            conicity_flipped: false,
            // a steer under the X-mirror changes sign
            ply_steer: if mirror { neg(ply.mirrored()) } else { ply },
            stiffness: m(Fourier::harmonic(1, 0.1, 1.3)),
        },
        ..NonUniformity::uniform()
    }
}

#[test]
fn reverse_is_the_mirrored_forward_run_per_quantity() {
    let t = Tire::paper_205_55r16();
    let s_rev = setup(&t, 4000.0, 60.0, Direction::Reverse);
    let s_fwd = setup(&t, 4000.0, 60.0, Direction::Forward);
    let (_, rev) = run(&s_rev, &rich(false));
    let (_, fwd) = run(&s_fwd, &rich(true));
    // Fy and Mx keep, Mz changes sign, harmonic by harmonic
    for (c, sign) in [(0, 1.0), (1, 1.0), (2, -1.0)] {
        let (hr, hf) = (
            [&rev.fy_harmonics, &rev.mx_harmonics, &rev.mz_harmonics][c],
            [&fwd.fy_harmonics, &fwd.mx_harmonics, &fwd.mz_harmonics][c],
        );
        let size = hr.1.iter().fold(hr.0.abs(), |m, h| m.max(h.amplitude));
        assert!(
            (hr.0 - sign * hf.0).abs() < 1e-6 * size,
            "{c}: mean {} {}",
            hr.0,
            hf.0
        );
        for (a, b) in hr.1.iter().zip(&hf.1) {
            let (za, zb) = (
                C::from_polar(a.amplitude, a.phase),
                C::from_polar(b.amplitude, b.phase),
            );
            assert!((za - sign * zb).norm() < 1e-6 * size, "{c}: {za} vs {zb}");
        }
    }
}

#[test]
fn in_plane_answers_do_not_change_by_a_bit_with_every_lateral_source_on() {
    let t = Tire::paper_205_55r16();
    let opts = ContactOptions {
        machine: Machine {
            steer: 1e-3,
            camber: -2e-3,
            ..Machine::FLAT
        },
        ..ContactOptions::default()
    };
    let with_alignment = Setup::new(&t, 4000.0, 120.0 / 3.6, &opts).unwrap();
    let aligned = Setup::new(&t, 4000.0, 120.0 / 3.6, &ContactOptions::default()).unwrap();
    let on = NonUniformity {
        counterbalance: Counterbalance::TwoPlane,
        ..rich(false)
    };
    let off = NonUniformity {
        unbalance: Some(Unbalance {
            lateral_offset: 0.0,
            ..on.unbalance.unwrap()
        }),
        lateral: LateralSources::default(),
        counterbalance: Counterbalance::SinglePlane,
        ..on.clone()
    };
    let ro = RollingOptions::default();
    let a = simulate(&with_alignment, &on, &ro).unwrap();
    let b = simulate(&aligned, &off, &ro).unwrap();
    assert!(a.lateral.is_some() && b.lateral.is_none());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    for (x, y) in [
        (&a.fx, &b.fx),
        (&a.fz, &b.fz),
        (&a.my, &b.my),
        (&a.x_b, &b.x_b),
        (&a.z_b, &b.z_b),
        (&a.theta_b, &b.theta_b),
        (&a.time, &b.time),
        (&a.history_fz, &b.history_fz),
        (&a.history_fx, &b.history_fx),
        (&a.history_time, &b.history_time),
    ] {
        assert_eq!(bits(x), bits(y));
    }
    for (x, y) in [
        (&a.fz_harmonics, &b.fz_harmonics),
        (&a.fx_harmonics, &b.fx_harmonics),
        (&a.my_harmonics, &b.my_harmonics),
    ] {
        assert_eq!(x.0.to_bits(), y.0.to_bits());
        assert_eq!(x.1, y.1);
    }
    assert_eq!(
        (
            a.revolutions,
            a.first_analysed,
            a.period,
            a.shooting_jumps,
            a.refreshes,
            a.dt.to_bits()
        ),
        (
            b.revolutions,
            b.first_analysed,
            b.period,
            b.shooting_jumps,
            b.refreshes,
            b.dt.to_bits()
        )
    );
    assert_eq!(
        a.iterations_per_step.to_bits(),
        b.iterations_per_step.to_bits()
    );
    assert_eq!(
        a.peak_to_peak.map(f64::to_bits),
        b.peak_to_peak.map(f64::to_bits)
    );
    // the lateral model's work per step: one brush evaluation per patch node, and
    // six more per node in the revolutions its shooting copies are stepped
    let l = a.lateral.unwrap();
    let per_step = l.node_evaluations as f64 / l.steps as f64;
    let nodes = l.patch.nodes.len() as f64;
    eprintln!("lateral node evaluations per step {per_step:.1} ({nodes} patch nodes)");
    assert!(
        per_step > 0.9 * nodes && per_step < 7.0 * nodes + 1.0,
        "{per_step}"
    );
}

#[test]
fn the_brush_force_does_not_depend_on_the_grid_on_a_drum_in_reverse() {
    // the tips are laid at the interpolated entry and the end cells weighted to the
    // edges: halving the node spacing moves the mean Fy and Mz of a ply steer and a
    // conicity by far less than the spacing over the contact length (~2 %)
    let t = held();
    let mut out = Vec::new();
    for spacing in [2e-3, 1e-3] {
        let opts = ContactOptions {
            node_spacing: spacing,
            machine: Machine {
                drum_radius: Some(0.4267),
                direction: Direction::Reverse,
                ..Machine::FLAT
            },
            ..ContactOptions::default()
        };
        let s = Setup::new(&t, 4000.0, 30.0 / 3.6, &opts).unwrap();
        let (_, l) = run(
            &s,
            &lateral(LateralSources {
                ply_steer: constant(2e-3),
                conicity: constant(-3e-3),
                ..LateralSources::default()
            }),
        );
        out.push((mean(&l, 0), mean(&l, 2), l.patch.length()));
    }
    close(out[1].0, out[0].0, 1e-3, "Fy, 2 mm vs 1 mm grid");
    close(out[1].1, out[0].1, 2e-3, "Mz, 2 mm vs 1 mm grid");
    close(
        out[1].2,
        out[0].2,
        1e-3,
        "contact length, 2 mm vs 1 mm grid",
    );
}
