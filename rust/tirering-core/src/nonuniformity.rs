//! Non-uniformities of the tire–wheel assembly (SPEC §6, §13): mass unbalance (with
//! its lateral offset, the couple unbalance), radial run-out of the tread and of the
//! rim, radial tread-stiffness variation, and the out-of-plane sources — conicity,
//! ply steer and lateral tread-stiffness variation.
//!
//! Every circumferential variation is a real Fourier series in the material angle
//! theta (theta = 0 is the material point at the contact centre at t = 0),
//! `y(theta) = sum_k a_k cos(k theta) + b_k sin(k theta)`, k = 0..K. Measured samples
//! become the coefficients of their trigonometric interpolant.

use std::f64::consts::PI;

use nalgebra::{Complex, Vector3};

use crate::error::{Error, Result, finite, non_negative};
use crate::limits::{MAX_UNBALANCE_MASS, MAX_UNBALANCE_RADIUS};
use crate::params::Tire;

/// A real Fourier series `sum_k cos[k] cos(k x) + sin[k] sin(k x)`, k = 0..len.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Fourier {
    /// Cosine coefficients a_k (k = 0 is the mean).
    pub cos: Vec<f64>,
    /// Sine coefficients b_k (b_0 is ignored).
    pub sin: Vec<f64>,
}

impl Fourier {
    /// The zero series.
    pub fn zero() -> Self {
        Fourier::default()
    }

    /// One harmonic `amplitude cos(order (x - angle))`: high point at `angle`.
    pub fn harmonic(order: usize, amplitude: f64, angle: f64) -> Self {
        let mut f = Fourier {
            cos: vec![0.0; order + 1],
            sin: vec![0.0; order + 1],
        };
        let k = order as f64;
        f.cos[order] = amplitude * (k * angle).cos();
        f.sin[order] = amplitude * (k * angle).sin();
        f
    }

    /// Coefficients of the trigonometric interpolant of `values` sampled at
    /// `x_i = 2 pi i / M`, i = 0..M (increasing x). For even M the Nyquist term is
    /// `a_{M/2} cos(M x / 2)` with half the usual weight, so the interpolant passes
    /// through every sample.
    pub fn from_samples(values: &[f64]) -> Result<Self> {
        let m = values.len();
        if m < 3 {
            return Err(Error::invalid(
                "values",
                m as f64,
                "at least 3 samples over one revolution",
            ));
        }
        crate::error::size_in("values", m, 3, crate::limits::MAX_TRACE_SAMPLES)?;
        for &v in values {
            finite("values", v)?;
        }
        let kmax = m / 2;
        let mut f = Fourier {
            cos: vec![0.0; kmax + 1],
            sin: vec![0.0; kmax + 1],
        };
        let mf = m as f64;
        for k in 0..=kmax {
            let (mut a, mut b) = (0.0, 0.0);
            for (i, &v) in values.iter().enumerate() {
                let (s, c) = (2.0 * PI * (k * i) as f64 / mf).sin_cos();
                a += v * c;
                b += v * s;
            }
            let weight = if k == 0 || (m.is_multiple_of(2) && k == kmax) {
                1.0 / mf
            } else {
                2.0 / mf
            };
            f.cos[k] = a * weight;
            f.sin[k] = if k == 0 || (m.is_multiple_of(2) && k == kmax) {
                0.0
            } else {
                b * weight
            };
        }
        Ok(f)
    }

    /// Sum of two series.
    pub fn add(&self, other: &Fourier) -> Fourier {
        let n = self.cos.len().max(other.cos.len());
        let get = |v: &Vec<f64>, k: usize| v.get(k).copied().unwrap_or(0.0);
        Fourier {
            cos: (0..n)
                .map(|k| get(&self.cos, k) + get(&other.cos, k))
                .collect(),
            sin: (0..n)
                .map(|k| get(&self.sin, k) + get(&other.sin, k))
                .collect(),
        }
    }

    /// The series of `x -> y(x + shift)`.
    pub fn shifted(&self, shift: f64) -> Fourier {
        let mut out = self.clone();
        for k in 0..self.cos.len() {
            let (s, c) = (k as f64 * shift).sin_cos();
            let (a, b) = (self.cos[k], self.sin.get(k).copied().unwrap_or(0.0));
            // a cos k(x+d) + b sin k(x+d) = (a c + b s) cos kx + (b c - a s) sin kx
            out.cos[k] = a * c + b * s;
            out.sin[k] = b * c - a * s;
        }
        out
    }

    /// The series of `x -> y(-x)`.
    pub fn mirrored(&self) -> Fourier {
        Fourier {
            cos: self.cos.clone(),
            sin: self.sin.iter().map(|b| -b).collect(),
        }
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.cos.iter().chain(&self.sin).all(|&c| c == 0.0)
    }

    /// Value at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        let (s1, c1) = x.sin_cos();
        let (mut ck, mut sk) = (1.0, 0.0); // cos(kx), sin(kx) by recurrence
        let mut y = 0.0;
        for k in 0..self.cos.len() {
            y += self.cos[k] * ck + self.sin.get(k).copied().unwrap_or(0.0) * sk;
            let next_c = ck * c1 - sk * s1;
            sk = sk * c1 + ck * s1;
            ck = next_c;
        }
        y
    }

    /// Values at `x_j = x0 + j dx` for j = 0..out.len(), by rotation recurrences
    /// (re-anchored every 64 points), without a sine per point.
    pub fn eval_grid(&self, x0: f64, dx: f64, out: &mut [f64]) {
        let kmax = self.cos.len();
        // e^{i k x_j} for all k, advanced by e^{i k dx}
        let mut cur: Vec<(f64, f64)> = vec![(1.0, 0.0); kmax];
        let steps: Vec<(f64, f64)> = (0..kmax)
            .map(|k| {
                let (s, c) = (k as f64 * dx).sin_cos();
                (c, s)
            })
            .collect();
        for (j, o) in out.iter_mut().enumerate() {
            if j % 64 == 0 {
                let x = x0 + j as f64 * dx;
                for (k, ck) in cur.iter_mut().enumerate() {
                    let (s, c) = (k as f64 * x).sin_cos();
                    *ck = (c, s);
                }
            }
            let mut y = 0.0;
            for k in 0..kmax {
                let (c, s) = cur[k];
                y += self.cos[k] * c + self.sin[k] * s;
                let (dc, ds) = steps[k];
                cur[k] = (c * dc - s * ds, s * dc + c * ds);
            }
            *o = y;
        }
    }

    /// Check every coefficient is finite, and so their sum (a bound on |y - a_0| that
    /// keeps every value finite); `name` is reported on failure.
    pub fn validate(&self, name: &str) -> Result<()> {
        for &c in self.cos.iter().chain(&self.sin) {
            finite(name, c)?;
        }
        let bound = self.variation_bound();
        if !bound.is_finite() {
            return Err(Error::invalid(
                name,
                bound,
                "coefficients whose sum of magnitudes is finite",
            ));
        }
        Ok(())
    }

    /// `sum_{k>=1} |a_k| + |b_k|`: a bound on the deviation |y(x) - a_0| everywhere.
    pub fn variation_bound(&self) -> f64 {
        let (c, s) = (self.cos.iter().skip(1), self.sin.iter().skip(1));
        c.chain(s).map(|v| v.abs()).sum()
    }

    /// The smallest value of the series over a revolution: `a_0 - ` [`Self::variation_bound`]
    /// when that already clears `floor`, else the least of 720 equally spaced values
    /// (finer than any order below 360 needs to decide a sign with margin).
    fn least_value(&self, floor: f64) -> f64 {
        let mean = self.cos.first().copied().unwrap_or(0.0);
        let safe = mean - self.variation_bound();
        if safe > floor {
            return safe;
        }
        let mut values = [0.0; 720];
        self.eval_grid(0.0, 2.0 * PI / 720.0, &mut values);
        values.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Largest conicity or ply-steer angle (rad) accepted: a tire's pseudo-camber and
/// pseudo-slip are milliradians; above 0.1 rad (5.7 deg) the value is taken for a
/// unit mistake (degrees given as radians).
pub const MAX_LATERAL_ANGLE: f64 = 0.1;

/// A point mass on the tread.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Unbalance {
    /// Mass (kg, >= 0).
    pub mass: f64,
    /// Material angle theta_a (rad).
    pub angle: f64,
    /// Radius R_ua (m); `None`: the nominal effective rolling radius of the run.
    pub radius: Option<f64>,
    /// Lateral offset d of the mass from the centre plane, +Y (ISO, forward rolling)
    /// (m; SPEC §13): its centrifugal force adds the couple `(d F_Z, -d F_X)` about
    /// X and Z (the couple unbalance). |d| is at most the tire width b.
    pub lateral_offset: f64,
}

/// How the unbalance is balanced on the rim (SPEC §5, §13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Counterbalance {
    /// No counterbalance.
    #[default]
    None,
    /// One mass in the centre plane at theta_a + pi, m_c R_c = m_a R_ua: cancels the
    /// force (static balance), not the couple.
    SinglePlane,
    /// Two masses in the rim flange planes (+-`rim_half_width`) at theta_a + pi:
    /// cancel the force and the couple.
    TwoPlane,
}

impl Counterbalance {
    /// True for either kind of counterbalance.
    pub fn is_on(self) -> bool {
        self != Counterbalance::None
    }
}

impl From<bool> for Counterbalance {
    /// `true` is the single-plane counterbalance, `false` none.
    fn from(on: bool) -> Self {
        if on {
            Counterbalance::SinglePlane
        } else {
            Counterbalance::None
        }
    }
}

/// The out-of-plane sources of the tire (SPEC §13), each a Fourier series in the
/// material angle theta (a constant plus harmonics). All zero by default: a run
/// without them does no lateral work and leaves every in-plane answer as it is.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LateralSources {
    /// Conicity gamma_c(theta): a pseudo-camber of the tread base (rad, about +X, the
    /// top leaning to -Y for gamma_c > 0 pushes toward -Y). Its force keeps its sign in
    /// reverse and changes it when the tire is turned over on the rim.
    pub conicity: Fourier,
    /// The tire is turned over on the rim: the conicity acts as `-gamma_c(-theta)`
    /// (the rotation by pi about Z: X -> -X, Y -> -Y, theta -> -theta).
    pub conicity_flipped: bool,
    /// Ply steer alpha_ps(theta): a pseudo-steer of the tread base line (rad, about
    /// +Z; minus an ISO slip angle). Its force changes sign in reverse.
    pub ply_steer: Fourier,
    /// Relative lateral tread-stiffness variation e_y(theta): k'_Y (1 + e_y(theta)),
    /// 1 + e_y > 0 all round.
    pub stiffness: Fourier,
}

impl LateralSources {
    /// True when no lateral source acts.
    pub fn is_zero(&self) -> bool {
        self.conicity.is_zero() && self.ply_steer.is_zero() && self.stiffness.is_zero()
    }

    /// The conicity as it acts on the machine: `gamma_c(theta)`, or
    /// `-gamma_c(-theta)` when flipped.
    pub fn effective_conicity(&self) -> Fourier {
        if self.conicity_flipped {
            let mut f = self.conicity.mirrored();
            for c in f.cos.iter_mut().chain(f.sin.iter_mut()) {
                *c = -*c;
            }
            f
        } else {
            self.conicity.clone()
        }
    }

    /// Validate: every coefficient finite; the conicity and ply-steer angles within
    /// +-[`MAX_LATERAL_ANGLE`] all round (a larger one is refused with a "degrees?"
    /// hint); 1 + e_y > 0 all round.
    pub fn validate(&self) -> Result<()> {
        for (name, f) in [("conicity", &self.conicity), ("ply_steer", &self.ply_steer)] {
            f.validate(name)?;
            let mean = f.cos.first().copied().unwrap_or(0.0).abs();
            let worst = mean + f.variation_bound();
            if worst > MAX_LATERAL_ANGLE {
                return Err(Error::invalid(
                    name,
                    worst,
                    format!(
                        "|angle| <= {MAX_LATERAL_ANGLE} rad all round (degrees? {worst} rad is {:.1} deg; give radians)",
                        worst.to_degrees()
                    ),
                ));
            }
        }
        self.stiffness.validate("lateral_stiffness_variation")?;
        if !self.stiffness.is_zero() {
            let worst = self.stiffness.least_value(-1.0);
            if worst <= -1.0 {
                return Err(Error::invalid(
                    "lateral_stiffness_variation",
                    worst,
                    "1 + e_y(theta) > 0 all round (relative variation > -1; a lateral \
                     stiffness may not turn negative)",
                ));
            }
        }
        Ok(())
    }
}

/// Everything that makes one tire–wheel assembly non-uniform.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NonUniformity {
    /// Radial run-out of the tread as tread-thickness variation y(theta) (m).
    pub runout: Fourier,
    /// The rim's own radial run-out y_rim(theta_rim) (m).
    pub rim_runout: Fourier,
    /// Mounting angle theta_m: the rim angle at tire material angle 0.
    pub mounting_angle: f64,
    /// Relative tread-stiffness variation e(theta): k'_E (1 + e(theta)).
    pub stiffness: Fourier,
    /// Mass unbalance on the tread.
    pub unbalance: Option<Unbalance>,
    /// Counterbalance on the rim at theta_a + pi with m_c R_c = m_a R_ua.
    pub counterbalance: Counterbalance,
    /// The out-of-plane sources (SPEC §13).
    pub lateral: LateralSources,
}

impl NonUniformity {
    /// A uniform tire.
    pub fn uniform() -> Self {
        NonUniformity::default()
    }

    /// Validate every field.
    pub fn validate(&self) -> Result<()> {
        self.runout.validate("runout")?;
        self.rim_runout.validate("rim_runout")?;
        self.stiffness.validate("stiffness_variation")?;
        finite("mounting_angle", self.mounting_angle)?;
        if let Some(u) = &self.unbalance {
            non_negative("unbalance.mass", u.mass)?;
            if u.mass > MAX_UNBALANCE_MASS {
                return Err(Error::invalid(
                    "unbalance.mass",
                    u.mass,
                    format!("0 <= mass <= {MAX_UNBALANCE_MASS} kg"),
                ));
            }
            finite("unbalance.angle", u.angle)?;
            finite("unbalance.lateral_offset", u.lateral_offset)?;
            if let Some(r) = u.radius
                && !(r.is_finite() && r > 0.0 && r <= MAX_UNBALANCE_RADIUS)
            {
                return Err(Error::invalid(
                    "unbalance.radius",
                    r,
                    format!("finite, > 0 and <= {MAX_UNBALANCE_RADIUS} m"),
                ));
            }
        }
        self.lateral.validate()?;
        // The stiffness factor 1 + e(theta) must stay positive all round.
        if !self.stiffness.is_zero() {
            let worst = self.stiffness.least_value(-1.0);
            if worst <= -1.0 {
                return Err(Error::invalid(
                    "stiffness_variation",
                    worst,
                    "1 + e(theta) > 0 all round (relative variation > -1)",
                ));
            }
        }
        Ok(())
    }

    /// [`Self::validate`], the unbalance's lateral offset within the tire width, and
    /// the tread of `tire` keeps a positive thickness under the
    /// assembly run-out all round: `h0 + y(theta) + y_rim(theta + theta_m) > 0` (a
    /// run-out of the tread's own size is a unit mistake, not a tire).
    pub fn validate_on(&self, tire: &Tire) -> Result<()> {
        self.validate()?;
        if let Some(u) = &self.unbalance
            && u.lateral_offset.abs() > tire.b
        {
            return Err(Error::invalid(
                "unbalance.lateral_offset",
                u.lateral_offset,
                format!(
                    "|lateral_offset| <= the tire width b = {} m (values in m)",
                    tire.b
                ),
            ));
        }
        let runout = self.assembly_runout();
        if !runout.is_zero() {
            let worst = runout.least_value(-tire.h0);
            if worst <= -tire.h0 {
                let name = if self.rim_runout.is_zero() {
                    "runout"
                } else if self.runout.is_zero() {
                    "rim_runout"
                } else {
                    "runout + rim_runout"
                };
                return Err(Error::invalid(
                    name,
                    worst,
                    format!(
                        "a run-out that leaves the tread a positive thickness: y(theta) > -h0 = {} m \
                         all round (values in m)",
                        -tire.h0
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The unbalance as `(m_a, theta_a, R_ua)`, the radius defaulting to
    /// `effective_radius` (the nominal R_e of the run); no unbalance is a zero mass.
    pub fn unbalance_terms(&self, effective_radius: f64) -> (f64, f64, f64) {
        match &self.unbalance {
            Some(u) => (u.mass, u.angle, u.radius.unwrap_or(effective_radius)),
            None => (0.0, 0.0, effective_radius),
        }
    }

    /// The assembly run-out y(theta) + y_rim(theta + theta_m) as one series in theta.
    pub fn assembly_runout(&self) -> Fourier {
        self.runout
            .add(&self.rim_runout.shifted(self.mounting_angle))
    }
}

/// Local tread thickness over a run-out `y` (m) of the tread: `h_local = h0 + y`
/// (SPEC §6; the assembly run-out of tread and rim enters as tread thickness).
pub fn tread_thickness(h0: f64, y: f64) -> f64 {
    h0 + y
}

/// Normal tread spring of a node of arc length `ds` (m) over a relative stiffness
/// variation `e`: `k_n = k'_E ds (1 + e)` (SPEC §6), `k_tread_n` = k'_E (N/m^2).
pub fn tread_normal_spring(k_tread_n: f64, ds: f64, e: f64) -> f64 {
    k_tread_n * ds * (1.0 + e)
}

/// Couple of an unbalance force on the belt about X and Z (ISO, N m), `(d F_Z, -d F_X)`
/// for the mass `d` off the centre plane (+Y): from the model-axes force `f`
/// (`[x rearward, z up, _]`, [`unbalance_force`]), `F_X = -f_x`, `F_Z = f_z`.
pub fn unbalance_couple(lateral_offset: f64, f: &Vector3<f64>) -> (f64, f64) {
    (lateral_offset * f[1], lateral_offset * f[0])
}

/// Magnitude `m_a r omega^2` (N) of the centrifugal force of a mass `mass` (kg) at
/// radius `radius` (m) spinning at `omega` (rad/s, either sign).
pub fn unbalance_amplitude(mass: f64, radius: f64, omega: f64) -> f64 {
    mass * radius * omega * omega
}

/// Force of an unbalance mass on the belt, model axes `[x, z, theta]`, when its
/// material point has turned to the angle `angle` (rad; `theta_a + sigma psi` for a
/// mass at theta_a, sigma = -1 in reverse, with the belt rotation added in the time
/// loop): `m_a r omega^2 (sin angle, -cos angle, 0)` (SPEC §6). A counterbalance at
/// theta_a + pi with `m_c R_c = m_a R_ua` puts the opposite force on the rim.
pub fn unbalance_force(mass: f64, radius: f64, omega: f64, angle: f64) -> Vector3<f64> {
    let (s, c) = angle.sin_cos();
    let a = unbalance_amplitude(mass, radius, omega);
    Vector3::new(a * s, -a * c, 0.0)
}

/// [`unbalance_force`] as the order-1 phasor of the steady state (model axes): with
/// `psi = |omega| t` and `angle = theta_a + sigma psi`, the force is
/// `Re[F e^{i psi}]`, `F = (-i sigma E, -E, 0)`, `E = m_a r omega^2 e^{i sigma theta_a}`.
pub fn unbalance_phasor(mass: f64, radius: f64, omega: f64, theta_a: f64) -> Vector3<Complex<f64>> {
    let sigma = omega.signum();
    let e = Complex::from_polar(unbalance_amplitude(mass, radius, omega), sigma * theta_a);
    Vector3::new(Complex::new(0.0, -sigma) * e, -e, Complex::new(0.0, 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn harmonic_has_its_high_point_at_angle() {
        let f = Fourier::harmonic(3, 2e-4, 0.4);
        assert_relative_eq!(f.eval(0.4), 2e-4, epsilon = 1e-18);
        assert_relative_eq!(f.eval(0.4 + PI / 3.0), -2e-4, epsilon = 1e-18);
    }

    #[test]
    fn interpolant_passes_through_samples_odd_and_even() {
        for m in [7usize, 8] {
            let v: Vec<f64> = (0..m)
                .map(|i| ((i * i) as f64 * 0.37).sin() * 1e-4)
                .collect();
            let f = Fourier::from_samples(&v).unwrap();
            for (i, &vi) in v.iter().enumerate() {
                assert_relative_eq!(f.eval(2.0 * PI * i as f64 / m as f64), vi, epsilon = 1e-16);
            }
        }
    }

    #[test]
    fn grid_evaluation_matches_pointwise() {
        let f = Fourier::harmonic(1, 1e-4, 0.3).add(&Fourier::harmonic(5, 3e-5, -1.0));
        let mut out = vec![0.0; 200];
        f.eval_grid(-0.4, 0.00625, &mut out);
        for (j, v) in out.iter().enumerate() {
            assert_relative_eq!(*v, f.eval(-0.4 + j as f64 * 0.00625), epsilon = 1e-18);
        }
    }

    #[test]
    fn shift_is_a_shift() {
        let f = Fourier::harmonic(1, 1.0, 0.3).add(&Fourier::harmonic(2, 0.5, -1.0));
        let g = f.shifted(0.7);
        for x in [0.0, 1.0, 2.5] {
            assert_relative_eq!(g.eval(x), f.eval(x + 0.7), epsilon = 1e-14);
        }
    }

    #[test]
    fn unbalance_phasor_is_the_time_form() {
        for omega in [37.0, -52.0] {
            let sigma = f64::signum(omega);
            for psi in [0.0, 0.7, 2.9, 5.1] {
                let f = unbalance_force(0.03, 0.31, omega, 1.1 + sigma * psi);
                let p = unbalance_phasor(0.03, 0.31, omega, 1.1);
                let rot = Complex::from_polar(1.0, psi);
                for r in 0..3 {
                    assert_relative_eq!((p[r] * rot).re, f[r], epsilon = 1e-12);
                }
            }
        }
    }

    fn refused(r: Result<()>, name: &str) {
        match r {
            Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn physical_bounds_are_checked() {
        let tire = Tire::paper_205_55r16();
        let mass = |m: f64, radius: Option<f64>| NonUniformity {
            unbalance: Some(Unbalance {
                mass: m,
                angle: 0.0,
                radius,
                ..Unbalance::default()
            }),
            ..NonUniformity::uniform()
        };
        assert!(mass(1.0, Some(2.0)).validate().is_ok());
        refused(mass(1.0 + 1e-9, None).validate(), "unbalance.mass");
        refused(mass(f64::NAN, None).validate(), "unbalance.mass");
        refused(mass(0.01, Some(2.01)).validate(), "unbalance.radius");
        // a run-out of the tread's own size leaves no tread: refused, its sum too
        let runout = |a: f64| NonUniformity {
            runout: Fourier::harmonic(3, a, 0.2),
            ..NonUniformity::uniform()
        };
        assert!(runout(0.99 * tire.h0).validate_on(&tire).is_ok());
        refused(runout(1.01 * tire.h0).validate_on(&tire), "runout");
        let rim = NonUniformity {
            rim_runout: Fourier::harmonic(1, 0.6 * tire.h0, 0.0),
            runout: Fourier::harmonic(1, 0.6 * tire.h0, 0.5),
            mounting_angle: -0.5,
            ..NonUniformity::uniform()
        };
        refused(rim.validate_on(&tire), "runout + rim_runout");
        let huge = NonUniformity {
            runout: Fourier {
                cos: vec![0.0, 1e308, 1e308],
                sin: vec![0.0, 1e308, 0.0],
            },
            ..NonUniformity::uniform()
        };
        refused(huge.validate(), "runout");
    }

    #[test]
    fn lateral_sources_are_bounded_with_hints() {
        let tire = Tire::paper_205_55r16();
        let lateral = |l: LateralSources| NonUniformity {
            lateral: l,
            ..NonUniformity::uniform()
        };
        let ok = LateralSources {
            conicity: Fourier::harmonic(0, 2e-3, 0.0).add(&Fourier::harmonic(1, 1e-3, 0.4)),
            ply_steer: Fourier::harmonic(0, -0.05, 0.0),
            stiffness: Fourier::harmonic(2, 0.3, 0.1),
            conicity_flipped: true,
        };
        lateral(ok.clone()).validate_on(&tire).unwrap();
        assert!(!ok.is_zero() && LateralSources::default().is_zero());
        // 2 deg given as 2 rad: refused with the degrees hint
        let deg = LateralSources {
            ply_steer: Fourier::harmonic(0, 2.0, 0.0),
            ..LateralSources::default()
        };
        let err = lateral(deg).validate().unwrap_err();
        assert_eq!(err.parameter(), Some("ply_steer"));
        assert!(err.to_string().contains("degrees?"), "{err}");
        let cone = LateralSources {
            conicity: Fourier::harmonic(1, 0.08, 0.0).add(&Fourier::harmonic(0, 0.03, 0.0)),
            ..LateralSources::default()
        };
        refused(lateral(cone).validate(), "conicity");
        // a lateral stiffness that turns negative somewhere
        let soft = LateralSources {
            stiffness: Fourier::harmonic(1, 1.2, 0.0),
            ..LateralSources::default()
        };
        refused(lateral(soft).validate(), "lateral_stiffness_variation");
        // the couple unbalance's offset: within the tire width
        let offset = |d: f64| NonUniformity {
            unbalance: Some(Unbalance {
                mass: 0.015,
                lateral_offset: d,
                ..Unbalance::default()
            }),
            ..NonUniformity::uniform()
        };
        offset(-tire.b).validate_on(&tire).unwrap();
        refused(
            offset(1.01 * tire.b).validate_on(&tire),
            "unbalance.lateral_offset",
        );
        refused(offset(f64::NAN).validate(), "unbalance.lateral_offset");
    }

    #[test]
    fn flipped_conicity_is_the_negated_mirror() {
        let l = LateralSources {
            conicity: Fourier::harmonic(0, 1e-3, 0.0).add(&Fourier::harmonic(2, 5e-4, 0.3)),
            conicity_flipped: true,
            ..LateralSources::default()
        };
        let f = l.effective_conicity();
        for x in [0.0, 0.7, 2.0, -1.3] {
            assert_relative_eq!(f.eval(x), -l.conicity.eval(-x), epsilon = 1e-18);
        }
        let unflipped = LateralSources {
            conicity_flipped: false,
            ..l.clone()
        };
        assert_eq!(unflipped.effective_conicity(), l.conicity);
    }

    #[test]
    fn couple_of_an_offset_mass_is_r_cross_f() {
        // mass at ISO (X, Y, Z) = (-x, d, z); force (F_X, 0, F_Z) = (-f_x, 0, f_z):
        // r x F about X is Y F_Z - Z * 0, about Z is X * 0 - Y F_X
        let f = unbalance_force(0.02, 0.3, 80.0, 0.9);
        let d = 0.05;
        let (mx, mz) = unbalance_couple(d, &f);
        assert_relative_eq!(mx, d * f[1], epsilon = 1e-15);
        assert_relative_eq!(mz, -d * (-f[0]), epsilon = 1e-15);
        assert!(Counterbalance::from(true).is_on() && !Counterbalance::from(false).is_on());
    }
}
