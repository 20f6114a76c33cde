//! The lateral tread (brush) of SPEC §13: tips laid on the road at the interpolated
//! entry edge and carried with the road through the patch, the base position of each
//! element on the belt, the node forces `f_j = k'_Y ds (1 + e_y) (y_tip - y_base)` and
//! the contact resultants on the belt about its centre.
//!
//! Tips are road points: each is kept at its road coordinate `w = sigma s - travel`
//! (`sigma` the sign of the spin, `s` the road arc of §4/§10, `travel` the road's
//! distance run since the start), so that carrying them with the road costs nothing
//! and never smears them. One tip is laid per time step at the entry edge; a node
//! between two tips takes the linear interpolant, exact for a base line that moves
//! linearly in time between steps.

use std::collections::VecDeque;

use nalgebra::{Matrix3, Vector3};

use super::patch::Patch;

/// The laid tips of the patch, newest (at the entry) first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tips {
    /// Road coordinate of each tip, increasing from the entry to the exit (m).
    w: VecDeque<f64>,
    /// Lateral position of each tip (ISO Y, m).
    y: VecDeque<f64>,
}

impl Tips {
    /// No tips.
    pub fn new() -> Self {
        Tips::default()
    }

    /// Number of tips held.
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// True when no tip is held.
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }

    /// Forget every tip.
    pub fn clear(&mut self) {
        self.w.clear();
        self.y.clear();
    }

    /// Lay a tip at road coordinate `w` (the entry edge; at or before every tip held)
    /// at lateral position `y`.
    pub fn lay(&mut self, w: f64, y: f64) {
        if let Some(&front) = self.w.front()
            && w > front
        {
            // the edge moved back against the road by more than the road ran: the
            // newest tip is replaced (it never entered the patch)
            self.w.pop_front();
            self.y.pop_front();
            return self.lay(w, y);
        }
        self.w.push_front(w);
        self.y.push_front(y);
    }

    /// Drop the tips beyond the road coordinate `w_exit`, keeping one beyond it for
    /// the interpolation up to the edge.
    pub fn trim(&mut self, w_exit: f64) {
        while self.w.len() > 2 && self.w[self.w.len() - 2] > w_exit {
            self.w.pop_back();
            self.y.pop_back();
        }
    }

    /// Lateral position at road coordinate `w`: the linear interpolant between the
    /// tips either side, the nearest tip beyond the held range.
    pub fn at(&self, w: f64) -> f64 {
        let n = self.w.len();
        if n == 0 {
            return 0.0;
        }
        if w <= self.w[0] {
            return self.y[0];
        }
        if w >= self.w[n - 1] {
            return self.y[n - 1];
        }
        // first index with w_k > w
        let k = self.w.partition_point(|&x| x <= w);
        let (w0, w1) = (self.w[k - 1], self.w[k]);
        let t = (w - w0) / (w1 - w0);
        self.y[k - 1] + t * (self.y[k] - self.y[k - 1])
    }
}

/// What the brush gives for one patch: the resultants on the belt and their
/// Jacobian with respect to the belt state `[y_b, gamma_b, psi_b]`, tips held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrushForce {
    /// `[F_cy, M_cx, M_cz]` on the belt about its centre (ISO; N, N m, N m).
    pub force: Vector3<f64>,
    /// `d force / d [y_b, gamma_b, psi_b]` with the tips held where they are.
    pub jacobian: Matrix3<f64>,
    /// max |f_j| / N_j over the patch (the sliding indicator, mu = 1).
    pub sliding: f64,
}

/// The lateral base position of one element (SPEC §13), ISO Y:
/// `y_b + h_c gamma_b + X psi_b - (gamma_b + camber) X^2 / (2 R0) + steer X`, with
/// `camber` and `steer` the pseudo-camber (conicity plus machine camber) and the
/// pseudo-steer (ply steer plus machine steer) at the element.
#[inline]
pub fn base_position(q: &Vector3<f64>, h_c: f64, x: f64, r0: f64, camber: f64, steer: f64) -> f64 {
    q[0] + h_c * q[1] + x * q[2] - (q[1] + camber) * x * x / (2.0 * r0) + steer * x
}

/// The brush of one patch: per node `j` the tip `tip[j]` (ISO Y; `None`: at its base,
/// the tread carries no lateral force), the spring `k[j] = k'_Y ds (1 + e_y)` (N/m)
/// and the pseudo-camber and pseudo-steer `camber[j]`, `steer[j]` at its material
/// angle. `M_cx = sum (y_tip - y_b) N_j - Z_j f_j` (the normal force acts at the tip),
/// `M_cz = sum X_j f_j`.
#[allow(clippy::too_many_arguments)]
pub fn brush_force(
    patch: &Patch,
    q: &Vector3<f64>,
    r0: f64,
    k: &[f64],
    camber: &[f64],
    steer: &[f64],
    tip: Option<&[f64]>,
) -> BrushForce {
    let h_c = patch.h_c;
    let mut force = Vector3::zeros();
    let mut jac = Matrix3::zeros();
    let mut sliding = 0.0_f64;
    for (j, node) in patch.nodes.iter().enumerate() {
        let x = node.x;
        let y_base = base_position(q, h_c, x, r0, camber[j], steer[j]);
        // d y_base / d q
        let a = Vector3::new(1.0, h_c - x * x / (2.0 * r0), x);
        match tip {
            Some(tips) => {
                let f = k[j] * (tips[j] - y_base);
                force += Vector3::new(f, (tips[j] - q[0]) * node.n - node.z * f, x * f);
                // df/dq = -k a; d(y_tip - y_b)/dq = (-1, 0, 0)
                let ka = a * k[j];
                for c in 0..3 {
                    jac[(0, c)] -= ka[c];
                    jac[(1, c)] += node.z * ka[c];
                    jac[(2, c)] -= x * ka[c];
                }
                jac[(1, 0)] -= node.n;
                if node.n > 0.0 {
                    sliding = sliding.max(f.abs() / node.n);
                }
            }
            None => {
                // no lateral tread force; the normal force acts at the base
                force[1] += (y_base - q[0]) * node.n;
                jac[(1, 1)] += a[1] * node.n;
                jac[(1, 2)] += a[2] * node.n;
            }
        }
    }
    BrushForce {
        force,
        jacobian: jac,
        sliding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lateral::patch::PatchNode;

    #[test]
    fn tips_interpolate_between_laid_points_and_trim_behind_the_exit() {
        let mut t = Tips::new();
        t.lay(0.3, 3.0);
        t.lay(0.2, 2.0);
        t.lay(0.0, 0.0);
        assert_eq!(t.len(), 3);
        assert_eq!(t.at(0.1), 1.0);
        assert!((t.at(0.25) - 2.5).abs() < 1e-15);
        assert_eq!(t.at(-1.0), 0.0);
        assert_eq!(t.at(1.0), 3.0);
        // the exit at 0.15: keep the one tip beyond it (0.2), drop 0.3
        t.trim(0.15);
        assert_eq!(t.len(), 2);
        assert!((t.at(0.1) - 1.0).abs() < 1e-15);
        // an edge that moved back past the newest tip replaces it
        t.lay(0.05, 9.0);
        assert_eq!(t.len(), 2);
        assert_eq!(t.at(0.05), 9.0);
    }

    /// A flat patch of `n` nodes from X = a to X = -a, each with vertical force `nz`.
    fn patch(n: usize, a: f64, h_c: f64, nz: f64) -> Patch {
        let nodes = (0..n)
            .map(|j| {
                let x = a - 2.0 * a * j as f64 / (n - 1) as f64;
                PatchNode {
                    node: j,
                    phi: 0.0,
                    arc: -x,
                    x,
                    z: -h_c,
                    n: nz,
                }
            })
            .collect();
        Patch {
            nodes,
            h_c,
            ..Patch::default()
        }
    }

    #[test]
    fn jacobian_is_the_derivative_of_the_resultant() {
        let p = patch(21, 0.06, 0.3, 150.0);
        let n = p.nodes.len();
        let k: Vec<f64> = (0..n).map(|j| 2e4 * (1.0 + 0.1 * j as f64)).collect();
        let camber: Vec<f64> = (0..n).map(|j| 1e-3 * j as f64).collect();
        let steer: Vec<f64> = (0..n).map(|j| -2e-3 + 1e-4 * j as f64).collect();
        let tips: Vec<f64> = (0..n).map(|j| 1e-4 * (j as f64).sin()).collect();
        let q = Vector3::new(2e-4, -3e-3, 1e-3);
        for tip in [Some(tips.as_slice()), None] {
            let b = brush_force(&p, &q, 0.33, &k, &camber, &steer, tip);
            for c in 0..3 {
                let mut dq = Vector3::zeros();
                dq[c] = 1e-6;
                let up = brush_force(&p, &(q + dq), 0.33, &k, &camber, &steer, tip).force;
                let dn = brush_force(&p, &(q - dq), 0.33, &k, &camber, &steer, tip).force;
                let fd = (up - dn) / 2e-6;
                for r in 0..3 {
                    let scale = 1.0 + b.jacobian[(r, c)].abs();
                    assert!(
                        (fd[r] - b.jacobian[(r, c)]).abs() < 1e-6 * scale,
                        "{r} {c}: {} {}",
                        fd[r],
                        b.jacobian[(r, c)]
                    );
                }
            }
        }
    }

    #[test]
    fn steady_ply_steer_brush_is_the_triangle() {
        // belt still, tips laid at the entry: f_j = k alpha (X_e - X_j)
        let (a, alpha, kj) = (0.05, 2e-3, 1e4);
        let p = patch(101, a, 0.3, 40.0);
        let n = p.nodes.len();
        let q = Vector3::zeros();
        let steer = vec![alpha; n];
        let zero = vec![0.0; n];
        let tip = vec![alpha * a; n];
        let b = brush_force(&p, &q, 0.33, &vec![kj; n], &zero, &steer, Some(&tip));
        let sum: f64 = p.nodes.iter().map(|nd| kj * alpha * (a - nd.x)).sum();
        assert!((b.force[0] - sum).abs() < 1e-12 * sum.abs());
        // Fy > 0 for a steer to the left; the trail: Mz = sum X f < 0 (behind the centre)
        assert!(b.force[0] > 0.0 && b.force[2] < 0.0);
        let mz: f64 = p
            .nodes
            .iter()
            .map(|nd| nd.x * kj * alpha * (a - nd.x))
            .sum();
        assert!((b.force[2] - mz).abs() < 1e-12 * mz.abs());
        // sliding indicator: the largest |f| / N at the exit
        assert!((b.sliding - kj * alpha * 2.0 * a / 40.0).abs() < 1e-12);
    }
}
