//! Uniformity outputs (SPEC §7): harmonics of a force over whole revolutions sampled
//! in wheel angle, `F(psi) = mean + sum_k A_k cos(k psi - p_k)`, and peak-to-peak values.

use std::f64::consts::PI;

/// One harmonic of a per-revolution signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Order k (per revolution).
    pub order: usize,
    /// Amplitude A_k >= 0.
    pub amplitude: f64,
    /// Phase p_k in [0, 2 pi).
    pub phase: f64,
}

impl Harmonic {
    /// The uniformity convention: peak-to-peak of harmonic k, 2 A_k.
    pub fn peak_to_peak(&self) -> f64 {
        2.0 * self.amplitude
    }
}

/// Mean and harmonics 1..=n_max of `samples`, taken at `psi_j = 2 pi j / per_rev`
/// over `samples.len() / per_rev` whole revolutions starting at psi = 0.
pub fn harmonics(samples: &[f64], per_rev: usize, n_max: usize) -> (f64, Vec<Harmonic>) {
    let n = samples.len();
    let mean = samples.iter().sum::<f64>() / n as f64;
    let out = (1..=n_max)
        .map(|k| {
            let dpsi = 2.0 * PI * k as f64 / per_rev as f64;
            let (ds, dc) = dpsi.sin_cos();
            let (mut c, mut s) = (1.0_f64, 0.0_f64);
            let (mut re, mut im) = (0.0, 0.0);
            for (j, &f) in samples.iter().enumerate() {
                if j % 1024 == 0 {
                    // re-anchor the rotation recurrence against drift
                    let (sj, cj) = (dpsi * j as f64).sin_cos();
                    c = cj;
                    s = sj;
                }
                re += f * c;
                im += f * s;
                let nc = c * dc - s * ds;
                s = s * dc + c * ds;
                c = nc;
            }
            // (2/N) sum F e^{-i k psi} = A e^{-i p}
            let (re, im) = (2.0 * re / n as f64, -2.0 * im / n as f64);
            let amplitude = re.hypot(im);
            let phase = (-im.atan2(re)).rem_euclid(2.0 * PI);
            Harmonic {
                order: k,
                amplitude,
                phase: if phase >= 2.0 * PI { 0.0 } else { phase },
            }
        })
        .collect();
    (mean, out)
}

/// Overall peak-to-peak, max - min.
pub fn peak_to_peak(samples: &[f64]) -> f64 {
    let (lo, hi) = samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    hi - lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn recovers_amplitudes_and_phases() {
        let per_rev = 360;
        let sig: Vec<f64> = (0..2 * per_rev)
            .map(|j| {
                let psi = 2.0 * PI * j as f64 / per_rev as f64;
                5.0 + 3.0 * (psi - 1.0).cos() + 0.5 * (4.0 * psi - 6.0).cos()
            })
            .collect();
        let (mean, h) = harmonics(&sig, per_rev, 5);
        assert_relative_eq!(mean, 5.0, epsilon = 1e-12);
        assert_relative_eq!(h[0].amplitude, 3.0, epsilon = 1e-12);
        assert_relative_eq!(h[0].phase, 1.0, epsilon = 1e-12);
        assert_relative_eq!(h[3].amplitude, 0.5, epsilon = 1e-12);
        assert_relative_eq!(h[3].phase, 6.0, epsilon = 1e-12);
        assert!(h[1].amplitude < 1e-12 && h[2].amplitude < 1e-12);
        assert_relative_eq!(h[0].peak_to_peak(), 6.0, epsilon = 1e-12);
    }
}
