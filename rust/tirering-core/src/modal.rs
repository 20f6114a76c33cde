//! Modal coefficients of the rotating inextensible ring on the sidewall foundation
//! (SPEC §3) and its free-wave frequencies.
//!
//! Per mode n the ring obeys, for `v = a cos(n theta) + b sin(n theta)`,
//! `m_n a'' + c_n a' + g_n b' + k_n a = F_a` and `m_n b'' - g_n a' + c_n b' + k_n b = F_b`,
//! written in the rotating frame, per unit circumferential length. Mode 0 is the
//! rigid rotation of the ring on the rim (normalisation 2 pi R instead of pi R).

use crate::error::{Error, Result};
use crate::params::Tire;

/// Modal mass, gyroscopic, damping and stiffness coefficients of one mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalCoefficients {
    /// Mode number n >= 0.
    pub n: usize,
    /// m_n = rho A (1 + n^2).
    pub m: f64,
    /// g_n = -4 rho A n omega.
    pub g: f64,
    /// c_n = c_v + c_u n^2.
    pub c: f64,
    /// k_n at the given speed (pressure and centrifugal hoop tension included).
    pub k: f64,
}

/// Initial hoop tension sigma0 A = p0 b R + rho A R^2 omega^2 (N).
pub fn hoop_tension(tire: &Tire, omega: f64) -> f64 {
    tire.p0 * tire.b * tire.r + tire.rho_a() * tire.r * tire.r * omega * omega
}

/// The coefficients of mode `n` at spin speed `omega` (rad/s), exactly as SPEC §3
/// writes them. For n = 0 they reduce to m_0 = rho A, g_0 = 0, c_0 = c_v, k_0 = k_v.
pub fn coefficients(tire: &Tire, n: usize, omega: f64) -> ModalCoefficients {
    let nf = n as f64;
    let n2 = nf * nf;
    let rho_a = tire.rho_a();
    let r = tire.r;
    let one_m = 1.0 - n2;
    let k = (tire.ei * n2 / r.powi(4) + hoop_tension(tire, omega) / (r * r)) * one_m * one_m
        - (tire.p0 * tire.b / r) * one_m
        + tire.k_v
        + tire.k_u * n2
        - rho_a * (1.0 + n2) * omega * omega;
    ModalCoefficients {
        n,
        m: rho_a * (1.0 + n2),
        g: -4.0 * rho_a * nf * omega,
        c: tire.c_v + tire.c_u * n2,
        k,
    }
}

/// Fixed-frame dynamic stiffness of mode n under a load that is fixed in space:
/// returns `(K, C)` with `K = k_n - m_n n^2 omega^2 - g_n n omega` and `C = c_n n omega`,
/// so that `D_n = K + i C` in magnitude and `chi_n = atan2(C, K)`.
pub fn fixed_frame_stiffness(tire: &Tire, n: usize, omega: f64) -> (f64, f64) {
    let co = coefficients(tire, n, omega);
    let nw = n as f64 * omega;
    (co.k - co.m * nw * nw - co.g * nw, co.c * nw)
}

/// Modal normalisation factor: pi for n >= 1, 2 pi for the rigid rotation n = 0.
pub fn normalisation(n: usize) -> f64 {
    if n == 0 {
        2.0 * std::f64::consts::PI
    } else {
        std::f64::consts::PI
    }
}

/// Free-wave angular frequencies (rad/s) of one mode of the undamped ring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveFrequencies {
    /// Mode number.
    pub n: usize,
    /// Forward wave in the rotating frame, S_n - a_n.
    pub rot_fwd: f64,
    /// Backward wave in the rotating frame, S_n + a_n.
    pub rot_bwd: f64,
    /// Forward wave in the fixed frame, (S_n - a_n) + n omega.
    pub fix_fwd: f64,
    /// Backward wave in the fixed frame, (S_n + a_n) - n omega (may turn negative
    /// above the critical speed of that mode).
    pub fix_bwd: f64,
}

/// Free-wave frequencies of mode n at spin speed omega (rad/s), from the roots of
/// the undamped gyroscopic 2-DOF system: `lambda = a_n +/- S_n` with
/// `a_n = -g_n / (2 m_n)` and `S_n = sqrt(a_n^2 + k_n / m_n)`.
///
/// Fails when k_n(omega) / m_n + a_n^2 <= 0 (the mode is unstable: no real wave).
pub fn wave_frequencies(tire: &Tire, n: usize, omega: f64) -> Result<WaveFrequencies> {
    let co = coefficients(tire, n, omega);
    let a = -co.g / (2.0 * co.m);
    let s2 = a * a + co.k / co.m;
    if s2.is_nan() || s2 <= 0.0 {
        return Err(Error::invalid(
            "k_u",
            tire.k_u,
            format!("a ring whose mode n = {n} is stable (k_n > 0; check k_u, k_v, EI, p0)"),
        ));
    }
    let s = s2.sqrt();
    let nw = n as f64 * omega;
    Ok(WaveFrequencies {
        n,
        rot_fwd: s - a,
        rot_bwd: s + a,
        fix_fwd: s - a + nw,
        fix_bwd: s + a - nw,
    })
}

/// Check the arguments of a listing over n = 0..=n_max (SPEC §8: n_max 0..2000,
/// omega finite and >= 0) before anything is allocated.
fn check_listing(tire: &Tire, n_max: usize, omega: f64) -> Result<()> {
    tire.validate()?;
    crate::error::size_in("n_max", n_max, 0, crate::limits::MAX_N_LISTING)?;
    if !(omega.is_finite() && omega >= 0.0) {
        return Err(Error::invalid("omega", omega, "finite and >= 0 rad/s"));
    }
    Ok(())
}

/// [`coefficients`] for n = 0..=n_max.
pub fn coefficient_table(tire: &Tire, n_max: usize, omega: f64) -> Result<Vec<ModalCoefficients>> {
    check_listing(tire, n_max, omega)?;
    Ok((0..=n_max).map(|n| coefficients(tire, n, omega)).collect())
}

/// [`wave_frequencies`] for n = 0..=n_max.
pub fn wave_table(tire: &Tire, n_max: usize, omega: f64) -> Result<Vec<WaveFrequencies>> {
    check_listing(tire, n_max, omega)?;
    (0..=n_max)
        .map(|n| wave_frequencies(tire, n, omega))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn hz(w: f64) -> f64 {
        w / (2.0 * std::f64::consts::PI)
    }

    #[test]
    fn frequencies_at_rest_match_spec() {
        let t = Tire::paper_205_55r16();
        let expected = [31.09, 45.76, 66.04, 88.33];
        for (n, f) in expected.iter().enumerate() {
            let w = wave_frequencies(&t, n, 0.0).unwrap();
            assert!(
                (hz(w.rot_fwd) - f).abs() < 0.006,
                "n={n}: {}",
                hz(w.rot_fwd)
            );
            assert_relative_eq!(w.rot_fwd, w.rot_bwd);
        }
    }

    #[test]
    fn mode_zero_reduces_to_rigid_rotation() {
        let t = Tire::paper_205_55r16();
        let c = coefficients(&t, 0, 123.0);
        assert_relative_eq!(c.m, t.rho_a());
        assert_eq!(c.g, 0.0);
        assert_relative_eq!(c.c, t.c_v);
        assert_relative_eq!(c.k, t.k_v, max_relative = 1e-10);
    }

    proptest! {
        // SPEC §3: every omega^2 term cancels in k_n - m_n n^2 w^2 - g_n n w.
        #[test]
        fn omega_squared_cancels(n in 0usize..120, omega in 0.0f64..400.0) {
            let t = Tire::paper_205_55r16();
            let (k_w, _) = fixed_frame_stiffness(&t, n, omega);
            let k_0 = coefficients(&t, n, 0.0).k;
            prop_assert!(approx::relative_eq!(k_w, k_0, max_relative = 1e-11));
        }

        // SPEC §3: rotating-frame difference 4 n w/(n^2+1), fixed-frame product w0^2,
        // and S_n in closed form.
        #[test]
        fn wave_identities(n in 0usize..60, omega in 0.0f64..300.0) {
            let t = Tire::paper_205_55r16();
            let w = wave_frequencies(&t, n, omega).unwrap();
            let nf = n as f64;
            let n2 = nf * nf;
            let w0sq = coefficients(&t, n, 0.0).k / coefficients(&t, n, 0.0).m;
            let s = (w0sq + omega * omega * n2 * (n2 - 1.0).powi(2) / (n2 + 1.0).powi(2)).sqrt();
            let a = 2.0 * nf * omega / (n2 + 1.0);
            prop_assert!(approx::relative_eq!(w.rot_bwd - w.rot_fwd, 4.0 * nf * omega / (n2 + 1.0), epsilon = 1e-9, max_relative = 1e-9));
            prop_assert!(approx::relative_eq!(w.fix_fwd * w.fix_bwd, w0sq, max_relative = 1e-9));
            prop_assert!(approx::relative_eq!(w.rot_fwd, s - a, max_relative = 1e-9, epsilon = 1e-9));
        }
    }
}
