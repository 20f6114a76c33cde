//! The steady-state detector of the time loop: each revolution's complex harmonics
//! of the spindle Fz, Fx and My / R are compared with the revolution before it; the
//! run is steady once enough revolutions in a row agree, or once it has settled into
//! a cycle of 2..=[`MAX_PERIOD`] revolutions; a run after a shooting jump whose change
//! stops falling at every lag is stalled. The analysed window is whole periods.

use crate::uniformity::harmonics;

/// The factor by which a run's change must fall over four revolutions not to be
/// stalled (the plain decay at 120-200 km/h is ~0.6 per revolution, 0.13 over four).
const STALL_DECAY: f64 = 0.7;

/// The longest cycle (revolutions) accepted as a steady state, and how many steady
/// allowances a revolution may then differ from the one before it.
pub(super) const MAX_PERIOD: usize = 4;
const CYCLE_CHANGE: f64 = 10.0;

/// Complex harmonics 1..=`n` `(A cos p, A sin p)` of one revolution of `per_rev` samples.
pub(super) fn complex_harmonics(samples: &[f64], per_rev: usize, n: usize) -> Vec<(f64, f64)> {
    harmonics(samples, per_rev, n)
        .1
        .iter()
        .map(|h| (h.amplitude * h.phase.cos(), h.amplitude * h.phase.sin()))
        .collect()
}

/// What the detector says after a revolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    /// Steady, with a period of this many revolutions.
    Steady(usize),
    /// Not yet.
    Running,
}

/// The steady test of each revolution against the one before it.
#[derive(Debug, Clone)]
pub(super) struct Steady {
    /// Revolutions analysed (the window is whole periods of at least this many).
    analyse: usize,
    /// Harmonics compared, 1..=nh.
    nh: usize,
    /// Weight of each signal's harmonics (moments as forces at the ring radius R).
    weights: [f64; 3],
    steady_tol: f64,
    /// Absolute floor of the allowed change (N).
    floor: f64,
    /// The harmonics (per signal) of the revolutions since the start or the last
    /// jump; the last one is what the next is compared with.
    cycle: Vec<Vec<Vec<(f64, f64)>>>,
    /// Change of the harmonics between the last two compared revolutions (N).
    pub(super) last_change: f64,
    /// Revolutions in a row (the last one included) that agree with the one before.
    pub(super) agreeing: usize,
    /// The allowed change of the last revolution (N).
    pub(super) allowed: f64,
}

impl Steady {
    /// A detector for `analyse` analysed revolutions, harmonics 1..=`nh` compared with
    /// the relative tolerance `steady_tol` plus 1e-8 of `load`, moments over `radius`.
    pub(super) fn new(analyse: usize, nh: usize, radius: f64, steady_tol: f64, load: f64) -> Self {
        Steady {
            analyse,
            nh,
            weights: [1.0, 1.0, 1.0 / radius],
            steady_tol,
            // absolute floor: 1e-8 of the load, the level of the contact tolerance
            // (1e-10 m against a contact stiffness of ~3e5 N/m)
            floor: 1e-8 * load,
            cycle: Vec::new(),
            last_change: f64::INFINITY,
            agreeing: 0,
            allowed: 0.0,
        }
    }

    /// The analysed window of a steady state of `p` revolutions: whole cycles.
    pub(super) fn analysed(&self, p: usize) -> usize {
        self.analyse.div_ceil(p) * p
    }

    /// The same detector with other weights of the three signals.
    pub(super) fn with_weights(self, weights: [f64; 3]) -> Self {
        Steady { weights, ..self }
    }

    fn weight(&self, c: usize) -> f64 {
        self.weights[c]
    }

    /// Largest weighted change between the harmonics of two revolutions (N).
    fn change(&self, a: &[Vec<(f64, f64)>], b: &[Vec<(f64, f64)>]) -> f64 {
        let mut diff = 0.0_f64;
        for c in 0..3 {
            for k in 0..self.nh {
                let ((x, y), (px, py)) = (a[c][k], b[c][k]);
                diff = diff.max(self.weight(c) * (x - px).hypot(y - py));
            }
        }
        diff
    }

    /// Take the revolution whose samples of spindle Fx, Fz, My are `rev` (`per_rev`
    /// each) as the newest, `count` the revolutions run so far; steady when the last
    /// `analyse` revolutions each agree with the one before (3 revolutions at least),
    /// or when the revolutions settled into a cycle.
    pub(super) fn push(&mut self, rev: [&[f64]; 3], per_rev: usize, count: usize) -> Verdict {
        let cur: Vec<Vec<(f64, f64)>> = rev
            .iter()
            .map(|s| complex_harmonics(s, per_rev, self.nh))
            .collect();
        // the steady criterion's scale: the largest harmonic of Fz, Fx and My / R
        // (moments are compared as forces at the ring radius)
        let scale = (0..3)
            .flat_map(|c| cur[c].iter().map(move |(a, b)| (c, a.hypot(*b))))
            .map(|(c, a)| self.weight(c) * a)
            .fold(0.0_f64, f64::max);
        self.allowed = self.steady_tol * scale + self.floor;
        self.agreeing = match self.cycle.last() {
            Some(p) => {
                let diff = self.change(&cur, p);
                self.last_change = diff;
                if diff <= self.allowed {
                    self.agreeing + 1
                } else {
                    0
                }
            }
            None => 0,
        };
        self.cycle.push(cur);
        if count >= 3 && self.agreeing >= self.analyse {
            return Verdict::Steady(1);
        }
        // A cycle of `period` revolutions, each revolution within CYCLE_CHANGE allowances
        // of the one before (a marginal trailing-edge node switching at the 1e-4 level:
        // measured 1.1e-4 of the largest harmonic at 120 km/h, 6 kN, 2 mm, period 2;
        // 1.2-1.4e-4 at 8 kN, period 3): steady once the window (whole cycles) and one
        // cycle before it each agree with the revolution a period earlier.
        if self.agreeing == 0 && self.last_change <= CYCLE_CHANGE * self.allowed {
            let found = (2..=MAX_PERIOD).find(|&p| {
                let window = self.analysed(p);
                let n = self.cycle.len();
                n >= window + 2 * p
                    && (n - window - p..n)
                        .all(|i| self.change(&self.cycle[i], &self.cycle[i - p]) <= self.allowed)
            });
            if let Some(p) = found {
                return Verdict::Steady(p);
            }
        }
        Verdict::Running
    }

    /// Stalled: no revolution agrees, and the change against the revolution 1, 2, ..
    /// [`MAX_PERIOD`] before no longer falls for any of those lags (a run settling
    /// into a cycle keeps its lag-p change falling, and the cycle test takes it).
    pub(super) fn stalled(&self) -> bool {
        let n = self.cycle.len();
        let flat = |p: usize| {
            self.change(&self.cycle[n - 1], &self.cycle[n - 1 - p])
                > STALL_DECAY * self.change(&self.cycle[n - 5], &self.cycle[n - 5 - p])
        };
        self.agreeing == 0 && n >= MAX_PERIOD + 5 && (1..=MAX_PERIOD).all(flat)
    }

    /// Forget the revolutions so far: never compare across a jump.
    pub(super) fn clear(&mut self) {
        self.cycle.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const N: usize = 64;

    /// One revolution of Fx, Fz, My: a first harmonic of `a` (N) and a second of `b`.
    fn revolution(a: f64, b: f64) -> [Vec<f64>; 3] {
        let s = |amp: f64, k: f64| -> Vec<f64> {
            (0..N)
                .map(|j| amp * (k * 2.0 * PI * j as f64 / N as f64 + 0.3).cos())
                .collect()
        };
        [s(a, 1.0), s(b, 2.0), s(0.1 * a, 1.0)]
    }

    fn push(st: &mut Steady, r: &[Vec<f64>; 3], count: usize) -> Verdict {
        st.push([&r[0], &r[1], &r[2]], N, count)
    }

    #[test]
    fn equal_revolutions_are_steady_after_the_window_and_one_more() {
        let mut st = Steady::new(2, 10, 0.32, 1e-4, 4000.0);
        let r = revolution(50.0, 20.0);
        assert_eq!(push(&mut st, &r, 1), Verdict::Running);
        assert_eq!(push(&mut st, &r, 2), Verdict::Running);
        assert_eq!(st.agreeing, 1);
        assert_eq!(push(&mut st, &r, 3), Verdict::Steady(1));
        assert_eq!(st.last_change, 0.0);
    }

    #[test]
    fn a_decaying_transient_is_steady_only_below_the_tolerance() {
        let mut st = Steady::new(2, 10, 0.32, 1e-4, 4000.0);
        let mut verdicts = Vec::new();
        for i in 0..20 {
            // the first harmonic's transient falls tenfold each revolution
            let r = revolution(50.0 + 10.0 * 0.1_f64.powi(i), 20.0);
            verdicts.push(push(&mut st, &r, i as usize + 1));
            if verdicts.last() != Some(&Verdict::Running) {
                break;
            }
        }
        // changes at revolutions 2.. are 9, 0.9, .09, .009 (above the 5.04e-3 allowed:
        // 1e-4 * 50 + 4e-5), then 9e-4 and 9e-5 agree: the window of two is steady
        // at the seventh revolution
        assert_eq!(verdicts.len(), 7, "{verdicts:?}");
        assert_eq!(verdicts.last(), Some(&Verdict::Steady(1)));
        assert!(st.allowed > 5e-3 && st.allowed < 5.1e-3);
    }

    #[test]
    fn a_two_revolution_cycle_is_steady_with_period_two_and_never_stalls() {
        let mut st = Steady::new(2, 10, 0.32, 1e-4, 4000.0);
        // alternating revolutions 3 allowances apart: no two neighbours agree
        let (a, b) = (revolution(50.0, 20.0), revolution(50.0 + 0.015, 20.0));
        let mut found = None;
        for i in 0..12 {
            let v = push(&mut st, if i % 2 == 0 { &a } else { &b }, i + 1);
            assert!(!st.stalled());
            if let Verdict::Steady(p) = v {
                found = Some((p, i + 1));
                break;
            }
        }
        // window 2 (one cycle) + 2 periods of history
        assert_eq!(found, Some((2, 6)));
        assert_eq!(st.analysed(2), 2);
        assert_eq!(st.analysed(3), 3);
    }

    #[test]
    fn a_change_that_stops_falling_is_stalled_and_clear_forgets() {
        let mut st = Steady::new(2, 10, 0.32, 1e-4, 4000.0);
        // a random walk of the first harmonic: the change does not fall at any lag
        let walk = [0.0, 1.0, 3.0, 2.0, 5.0, 4.0, 7.0, 6.0, 9.0, 8.0, 11.0, 10.0];
        let mut stalled_at = None;
        for (i, w) in walk.iter().enumerate() {
            let v = push(&mut st, &revolution(50.0 + w, 20.0), i + 1);
            assert_eq!(v, Verdict::Running);
            if st.stalled() {
                stalled_at = Some(i + 1);
                break;
            }
        }
        assert_eq!(stalled_at, Some(MAX_PERIOD + 5));
        st.clear();
        assert!(!st.stalled());
        let r = revolution(50.0, 20.0);
        assert_eq!(push(&mut st, &r, 20), Verdict::Running);
        assert_eq!(st.agreeing, 0);
    }
}
