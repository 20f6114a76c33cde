//! The contact patch as the out-of-plane model takes it from the in-plane contact
//! (SPEC §13, one-way coupling): the active nodes with the ISO position of their
//! stuck tips relative to the belt centre, their normal forces, and the interpolated
//! entry and exit edges (SPEC §4: where the gap `u_s - h_local` crosses zero between
//! nodes, so that nothing laid at the edge depends on the grid).

use crate::contact::{BandNodes, Road};
use crate::flexibility::Grid;

/// One active node of the patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchNode {
    /// Grid index j.
    pub node: usize,
    /// Spatial angle phi_j of the node (rad).
    pub phi: f64,
    /// Road arc s of the node's stuck tip (m, in the model's +phi sense, toward the
    /// rear): `R_e phi_j + shift.arc` (SPEC §4, §10).
    pub arc: f64,
    /// ISO X of the tip relative to the belt centre (m, forward +): `-x` of §4/§10.
    pub x: f64,
    /// ISO Z of the tip relative to the belt centre (m, < 0).
    pub z: f64,
    /// Vertical force of the node on the belt (N, up +; their sum is F_cz).
    pub n: f64,
}

/// An edge of the patch, interpolated between the nodes on either side of it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Edge {
    /// Spatial angle (rad).
    pub phi: f64,
    /// Road arc of the stuck tip there (m).
    pub arc: f64,
    /// ISO X relative to the belt centre (m).
    pub x: f64,
}

/// The patch of one instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Patch {
    /// The active nodes, in grid order.
    pub nodes: Vec<PatchNode>,
    /// The road's distance below the belt centre h_c = R_l + z_b (m), one lever for
    /// the whole patch (also on a drum).
    pub h_c: f64,
    /// The leading edge: X > 0 forward, X < 0 in reverse.
    pub entry: Edge,
    /// The trailing edge.
    pub exit: Edge,
}

impl Patch {
    /// Contact length on the road between the edges, |X_e - X_x| (m; on a drum the
    /// chord, within 1e-4 of the arc for the paper tire on 854 mm).
    pub fn length(&self) -> f64 {
        (self.entry.x - self.exit.x).abs()
    }

    /// Sum of the nodes' vertical forces (N).
    pub fn load(&self) -> f64 {
        self.nodes.iter().map(|n| n.n).sum()
    }

    /// Set the patch from the band solver's nodes after a solve on `road`, on `grid`,
    /// for a ring of radius `radius` spinning at `omega` (signed: the leading edge is
    /// at the low-phi end forward, the high-phi end in reverse). Empty when no node
    /// is active.
    pub fn update(
        &mut self,
        band: BandNodes<'_>,
        grid: &Grid,
        road: &Road,
        radius: f64,
        omega: f64,
    ) {
        self.nodes.clear();
        self.h_c = road.distance;
        let mut first = None;
        let mut last = None;
        for (i, &active) in band.active.iter().enumerate() {
            if !active {
                continue;
            }
            first.get_or_insert(i);
            last = Some(i);
            let j = band.first + i;
            let phi = grid.phi(j);
            let (sp, cp) = phi.sin_cos();
            let q = &band.forces[3 * i..3 * i + 3];
            let (x, depth) = road.tip(phi);
            self.nodes.push(PatchNode {
                node: j,
                phi,
                arc: road.effective_radius * phi + road.shift.arc,
                x: -x,
                z: -depth,
                // F_z of the node: R (q_v sin phi - q_u cos phi)
                n: radius * (q[1] * sp - q[0] * cp),
            });
        }
        let (Some(f), Some(l)) = (first, last) else {
            return;
        };
        let edge = |inside: usize, outside: Option<usize>| -> Edge {
            // the gap crosses zero between the last node in and the first out
            let phi_in = grid.phi(band.first + inside);
            let phi = match outside {
                Some(o) => {
                    let (gi, go) = (band.gaps[inside], band.gaps[o]);
                    let t = if go - gi != 0.0 {
                        (gi / (gi - go)).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    phi_in + t * (grid.phi(band.first + o) - phi_in)
                }
                None => phi_in,
            };
            Edge {
                phi,
                arc: road.effective_radius * phi + road.shift.arc,
                x: -road.tip(phi).0,
            }
        };
        let n = band.active.len();
        let low = edge(f, f.checked_sub(1));
        let high = edge(l, (l + 1 < n).then_some(l + 1));
        (self.entry, self.exit) = if omega >= 0.0 {
            (low, high)
        } else {
            (high, low)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            phi0: -0.4,
            dphi: 0.00625,
            len: 129,
        }
    }

    #[test]
    fn edges_interpolate_the_gap_and_follow_the_direction() {
        let g = grid();
        let road = Road::new(0.31, 0.32, None);
        // nodes 60..=68 active with a gap falling linearly through zero at 59.25 and
        // rising through zero at 68.5 (band from 56)
        let first = 56;
        let nb = 16;
        let gaps: Vec<f64> = (0..nb)
            .map(|i| {
                let j = (first + i) as f64;
                if j < 64.0 {
                    (59.25 - j) * 1e-4
                } else {
                    (j - 68.5) * 1e-4
                }
            })
            .collect();
        let active: Vec<bool> = gaps.iter().map(|&g| g < 0.0).collect();
        // q_u = -F/R at phi ~ 0 gives F_z = F
        let forces: Vec<f64> = (0..3 * nb)
            .map(|r| if r % 3 == 0 { -100.0 / 0.32 } else { 0.0 })
            .collect();
        let band = BandNodes {
            first,
            active: &active,
            gaps: &gaps,
            forces: &forces,
        };
        let mut p = Patch::default();
        p.update(band, &g, &road, 0.32, 50.0);
        assert_eq!(p.nodes.len(), 9);
        assert_eq!(p.nodes[0].node, 60);
        let phi_e = g.phi(59) + 0.25 * g.dphi;
        let phi_x = g.phi(68) + 0.5 * g.dphi;
        assert!((p.entry.phi - phi_e).abs() < 1e-15);
        assert!((p.exit.phi - phi_x).abs() < 1e-15);
        // forward: the leading edge at phi < 0 is at ISO X > 0
        assert!((p.entry.x + 0.32 * phi_e).abs() < 1e-15);
        assert!(p.length() > 0.0 && (p.length() - 0.32 * (phi_x - phi_e)).abs() < 1e-15);
        assert_eq!(p.h_c, 0.31);
        let n0 = &p.nodes[0];
        assert!((n0.n - 100.0 * n0.phi.cos()).abs() < 1e-9);
        assert_eq!(n0.z, -0.31);
        // reverse: the same patch, edges swapped
        let mut r = Patch::default();
        r.update(band, &g, &road, 0.32, -50.0);
        assert_eq!(r.entry, p.exit);
        assert_eq!(r.exit, p.entry);
    }
}
