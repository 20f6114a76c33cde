//! The steady-state flexibility kernel of the rotating ring (SPEC §3, paper eqs. 5–7).
//!
//! For loads fixed in space at nodes `phi_k`, the ring displacement at node `phi_j`
//! is `U_j = sum_k T(phi_j - phi_k) Q_k` with `U = [u_b, v_b, beta]` and
//! `Q = [Q_u, Q_v, Q_beta] = [F_r/R, F_t/R, M/R^2]`. `T` depends on the node pair
//! only through `phi_j - phi_k`, so on a uniform grid it is block Toeplitz: the
//! [`Kernel`] stores the `2N - 1` distinct 3x3 blocks, built in O(N * modes).

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{Error, Result, finite, size_in};
use crate::limits::{MAX_N_MAX, MAX_NODE_SPACING, MIN_NODE_SPACING};
use crate::modal::{fixed_frame_stiffness, normalisation};
use crate::params::Tire;

pub use crate::limits::MIN_N_MAX;

/// A uniform grid of spatial angles `phi_j = phi0 + j * dphi`, j = 0..len.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// First node (rad).
    pub phi0: f64,
    /// Node spacing (rad).
    pub dphi: f64,
    /// Number of nodes.
    pub len: usize,
}

impl Grid {
    /// The symmetric window `[-half_width, +half_width]` with the coarsest uniform
    /// spacing whose arc length `R dphi` does not exceed `max_arc` (m).
    pub fn window(half_width: f64, max_arc: f64, radius: f64) -> Result<Grid> {
        if !(half_width.is_finite()
            && half_width > 0.0
            && half_width <= std::f64::consts::FRAC_PI_2)
        {
            return Err(Error::invalid(
                "window",
                half_width,
                "0 < window <= pi/2 rad",
            ));
        }
        if !(max_arc.is_finite() && (MIN_NODE_SPACING..=MAX_NODE_SPACING).contains(&max_arc)) {
            return Err(Error::invalid(
                "node_spacing",
                max_arc,
                format!("{MIN_NODE_SPACING} <= node_spacing <= {MAX_NODE_SPACING} m"),
            ));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::invalid("R", radius, "finite and > 0"));
        }
        let intervals = (2.0 * half_width * radius / max_arc - 1e-9).ceil().max(2.0) as usize;
        Ok(Grid {
            phi0: -half_width,
            dphi: 2.0 * half_width / intervals as f64,
            len: intervals + 1,
        })
    }

    /// Angle of node j (rad).
    pub fn phi(&self, j: usize) -> f64 {
        self.phi0 + j as f64 * self.dphi
    }

    /// All node angles.
    pub fn angles(&self) -> Vec<f64> {
        (0..self.len).map(|j| self.phi(j)).collect()
    }
}

/// Per-mode amplitude `A_n = 1/(eps_n pi |D_n|)` and phase `chi_n`, for n in a range.
#[derive(Debug, Clone)]
struct ModalFactors {
    n: Vec<f64>,
    amp: Vec<f64>,
    chi: Vec<f64>,
}

fn modal_factors(tire: &Tire, omega: f64, n_min: usize, n_max: usize) -> Result<ModalFactors> {
    size_in("n_max", n_max, MIN_N_MAX, MAX_N_MAX)?;
    if n_min > n_max {
        return Err(Error::invalid(
            "n_min",
            n_min as f64,
            format!("0 <= n_min <= n_max = {n_max}"),
        ));
    }
    // signed spin: omega < 0 turns in reverse (SPEC §10)
    if !omega.is_finite() {
        return Err(Error::invalid("omega", omega, "finite (rad/s)"));
    }
    let count = n_max - n_min + 1;
    let mut f = ModalFactors {
        n: Vec::with_capacity(count),
        amp: Vec::with_capacity(count),
        chi: Vec::with_capacity(count),
    };
    for n in n_min..=n_max {
        crate::interrupt::check()?;
        let (k, c) = fixed_frame_stiffness(tire, n, omega);
        if k.is_nan() || k <= 0.0 {
            let name = if n == 0 { "k_v" } else { "k_u" };
            let value = if n == 0 { tire.k_v } else { tire.k_u };
            return Err(Error::invalid(
                name,
                value,
                format!(
                    "values that keep mode n = {n} statically stable (k_n = {k:e} must be > 0)"
                ),
            ));
        }
        f.n.push(n as f64);
        f.amp.push(1.0 / (normalisation(n) * k.hypot(c)));
        f.chi.push(c.atan2(k));
    }
    Ok(f)
}

fn block_from_factors(f: &ModalFactors, radius: f64, delta: f64) -> Matrix3<f64> {
    let [mut nnc, mut ns, mut nps, mut c, mut pc, mut ppc] = [0.0; 6];
    for i in 0..f.n.len() {
        let n = f.n[i];
        let (s, co) = (-n * delta + f.chi[i]).sin_cos();
        let p = 1.0 - n * n;
        let (ac, as_) = (f.amp[i] * co, f.amp[i] * s);
        nnc += n * n * ac;
        ns += n * as_;
        nps += n * p * as_;
        c += ac;
        pc += p * ac;
        ppc += p * p * ac;
    }
    block_from_sums(nnc, ns, nps, c, pc, ppc, radius)
}

/// Lanes of the modal sums: the modes in groups of four, each sum accumulated on four
/// fused multiply-add chains (`f64::mul_add`, exactly rounded on every target, so the
/// AVX2 + FMA build and the portable one give the same bits).
const MODE_LANES: usize = 4;

/// The six modal sums of every block `T(d dphi)`, d = -(len-1)..=len-1, in the order of
/// [`block_from_sums`], indexed `len - 1 + d`.
///
/// With `a cos(chi -+ n delta) = ca cos(n delta) +- sa sin(n delta)` and
/// `a sin(chi -+ n delta) = sa cos(n delta) -+ ca sin(n delta)` (`ca = a cos chi`,
/// `sa = a sin chi`), each sum at `+-delta` is `C . w_c +- S . w_s`, where `C`, `S` are
/// `cos(n delta)`, `sin(n delta)` over the modes and `w_c`, `w_s` fixed weights per
/// mode: twelve dot products per distance instead of a pass over all the sums per mode
/// and distance. `cos(n d dphi)`, `sin(n d dphi)` come from the angle-addition
/// recurrence in d, lane-wise over the modes, re-seeded exactly every `RESEED` steps
/// (the rounding it accumulates stays ~1e-15). Checks for a stop request
/// ([`crate::interrupt`]) every 256 distances.
fn modal_sums(f: &ModalFactors, grid: &Grid) -> Result<Vec<[f64; 6]>> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { modal_sums_avx2(f, grid) };
        }
    }
    modal_sums_generic(f, grid)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn modal_sums_avx2(f: &ModalFactors, grid: &Grid) -> Result<Vec<[f64; 6]>> {
    modal_sums_generic(f, grid)
}

#[inline(always)]
fn modal_sums_generic(f: &ModalFactors, grid: &Grid) -> Result<Vec<[f64; 6]>> {
    const RESEED: usize = 32;
    let len = grid.len;
    let groups = f.n.len().div_ceil(MODE_LANES);
    let padded = groups * MODE_LANES;
    // weights per group of modes: [group][sum k][lane], cosine then sine parts; the
    // padding modes carry zero weight
    let mut wc = vec![[[0.0_f64; MODE_LANES]; 6]; groups];
    let mut ws = vec![[[0.0_f64; MODE_LANES]; 6]; groups];
    let mut step = vec![(0.0_f64, 1.0_f64); padded];
    for (i, (&n, st)) in f.n.iter().zip(step.iter_mut()).enumerate() {
        let (g, l) = (i / MODE_LANES, i % MODE_LANES);
        let p = 1.0 - n * n;
        let (sx, cx) = f.chi[i].sin_cos();
        let (ca, sa) = (f.amp[i] * cx, f.amp[i] * sx);
        // sums of a cos(psi): n^2, 1, p, p^2; sums of a sin(psi): n, n p
        for (k, x) in [(0, n * n), (3, 1.0), (4, p), (5, p * p)] {
            wc[g][k][l] = x * ca;
            ws[g][k][l] = x * sa;
        }
        for (k, x) in [(1, n), (2, n * p)] {
            wc[g][k][l] = x * sa;
            ws[g][k][l] = -x * ca;
        }
        *st = (n * grid.dphi).sin_cos();
    }
    let mut sin_n = vec![0.0_f64; padded];
    let mut cos_n = vec![1.0_f64; padded];
    let mut sums = vec![[0.0_f64; 6]; 2 * len - 1];
    for d in 0..len {
        if d % 256 == 0 {
            crate::interrupt::check()?;
        }
        if d % RESEED == 0 && d > 0 {
            for ((&n, sn), cn) in f.n.iter().zip(sin_n.iter_mut()).zip(cos_n.iter_mut()) {
                (*sn, *cn) = (n * d as f64 * grid.dphi).sin_cos();
            }
        }
        let mut acc_c = [[0.0_f64; MODE_LANES]; 6];
        let mut acc_s = [[0.0_f64; MODE_LANES]; 6];
        for g in 0..groups {
            let c = &cos_n[g * MODE_LANES..(g + 1) * MODE_LANES];
            let s = &sin_n[g * MODE_LANES..(g + 1) * MODE_LANES];
            for k in 0..6 {
                for l in 0..MODE_LANES {
                    acc_c[k][l] = c[l].mul_add(wc[g][k][l], acc_c[k][l]);
                    acc_s[k][l] = s[l].mul_add(ws[g][k][l], acc_s[k][l]);
                }
            }
        }
        let total = |a: &[f64; MODE_LANES]| (a[0] + a[1]) + (a[2] + a[3]);
        for k in 0..6 {
            let (c, s) = (total(&acc_c[k]), total(&acc_s[k]));
            sums[len - 1 + d][k] = c + s;
            if d > 0 {
                sums[len - 1 - d][k] = c - s;
            }
        }
        for ((&(s1, c1), sn), cn) in step.iter().zip(sin_n.iter_mut()).zip(cos_n.iter_mut()) {
            (*sn, *cn) = (*sn * c1 + *cn * s1, *cn * c1 - *sn * s1);
        }
    }
    Ok(sums)
}

/// Lanes of [`dot_lanes`].
const DOT_LANES: usize = 4;

/// `a . b` on [`DOT_LANES`] independent chains, summed pairwise.
#[inline(always)]
fn dot_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0_f64; DOT_LANES];
    let mut ac = a.chunks_exact(DOT_LANES);
    let mut bc = b.chunks_exact(DOT_LANES);
    for (r, v) in (&mut ac).zip(&mut bc) {
        for l in 0..DOT_LANES {
            acc[l] += r[l] * v[l];
        }
    }
    let mut tail = 0.0_f64;
    for (r, v) in ac.remainder().iter().zip(bc.remainder()) {
        tail += r * v;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The block from its modal sums: `sum A n^2 cos`, `sum A n sin`, `sum A n (1-n^2) sin`,
/// `sum A cos`, `sum A (1-n^2) cos`, `sum A (1-n^2)^2 cos` of `psi = chi_n - n delta`.
fn block_from_sums(
    nnc: f64,
    ns: f64,
    nps: f64,
    c: f64,
    pc: f64,
    ppc: f64,
    radius: f64,
) -> Matrix3<f64> {
    // beta = sum (1 - n^2) v_n / R: its row is the v row weighted by (1 - n^2)/R,
    // which for the u and v columns equals the v-row entries of the beta column.
    Matrix3::new(
        nnc,
        -ns,
        -nps,
        ns,
        c,
        pc,
        nps / radius, // sum A n (1-n^2) sin(psi) / R
        pc / radius,
        ppc / radius,
    )
}

/// The 3x3 flexibility block `T(delta)` by the direct modal sum over
/// `n_min..=n_max` (SPEC §3), `delta = phi_j - phi_k`.
pub fn modal_block(
    tire: &Tire,
    omega: f64,
    delta: f64,
    n_min: usize,
    n_max: usize,
) -> Result<Matrix3<f64>> {
    finite("delta", delta)?;
    let f = modal_factors(tire, omega, n_min, n_max)?;
    Ok(block_from_factors(&f, tire.r, delta))
}

/// The block-Toeplitz flexibility kernel of one (tire, omega, grid, mode range).
#[derive(Debug, Clone)]
pub struct Kernel {
    len: usize,
    blocks: Vec<Matrix3<f64>>,
    /// The blocks entry by entry, distances reversed: entry `(a, b)` of `T(j, k)` at
    /// `[(3 a + b) * (2 len - 1) + len - 1 - j + k]`, so that the loads of a run of
    /// consecutive nodes meet a contiguous slice ([`Kernel::displacements`]).
    planar: Vec<f64>,
    /// First mode included.
    pub n_min: usize,
    /// Last mode included.
    pub n_max: usize,
    /// Spin speed the kernel was built for (rad/s).
    pub omega: f64,
}

impl Kernel {
    /// Build the kernel: the `2 len - 1` blocks `T(d dphi)`, d = -(len-1)..=len-1.
    pub fn build(
        tire: &Tire,
        omega: f64,
        grid: &Grid,
        n_min: usize,
        n_max: usize,
    ) -> Result<Kernel> {
        let f = modal_factors(tire, omega, n_min, n_max)?;
        let len = grid.len;
        let sums = modal_sums(&f, grid)?;
        let blocks: Vec<Matrix3<f64>> = sums
            .iter()
            .map(|&[nnc, ns, nps, c, pc, ppc]| block_from_sums(nnc, ns, nps, c, pc, ppc, tire.r))
            .collect();
        let width = blocks.len();
        let mut planar = vec![0.0; 9 * width];
        for (i, blk) in blocks.iter().rev().enumerate() {
            for e in 0..9 {
                planar[e * width + i] = blk[(e / 3, e % 3)];
            }
        }
        Ok(Kernel {
            len,
            blocks,
            planar,
            n_min,
            n_max,
            omega,
        })
    }

    /// Number of grid nodes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for an empty grid (never, for a kernel built from a [`Grid`]).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The block coupling the load at node k to the displacement at node j.
    #[inline]
    pub fn block(&self, j: usize, k: usize) -> &Matrix3<f64> {
        &self.blocks[j + self.len - 1 - k]
    }

    /// `U_j = sum_k T(j, k) Q_k` at every node for loads `q` at `nodes` (in any order):
    /// per run of consecutive ascending nodes, nine contiguous dot products per output
    /// node.
    pub fn displacements(&self, nodes: &[usize], q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.displacements_avx2(nodes, q) };
            }
        }
        self.displacements_generic(nodes, q)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn displacements_avx2(&self, nodes: &[usize], q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.displacements_generic(nodes, q)
    }

    #[inline(always)]
    fn displacements_generic(&self, nodes: &[usize], q: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        assert_eq!(nodes.len(), q.len(), "kernel: one load per node");
        let len = self.len;
        let width = 2 * len - 1;
        let mut u = vec![Vector3::zeros(); len];
        // the loads component by component, each run of consecutive nodes contiguous
        let planar_q: [Vec<f64>; 3] = std::array::from_fn(|b| q.iter().map(|v| v[b]).collect());
        let mut start = 0;
        while start < nodes.len() {
            let mut end = start + 1;
            while end < nodes.len() && nodes[end] == nodes[end - 1] + 1 {
                end += 1;
            }
            let k0 = nodes[start];
            let count = end - start;
            for (j, uj) in u.iter_mut().enumerate() {
                let offset = len - 1 - j + k0;
                let mut sum = [0.0_f64; 3];
                for (e, s) in (0..9).map(|e| (e, e / 3)) {
                    let row = &self.planar[e * width + offset..e * width + offset + count];
                    sum[s] += dot_lanes(row, &planar_q[e % 3][start..end]);
                }
                *uj += Vector3::new(sum[0], sum[1], sum[2]);
            }
            start = end;
        }
        u
    }

    /// Check that the dense matrix of `grid` stays within
    /// [`crate::limits::MAX_DENSE_NODES`] nodes, before it is built.
    pub fn check_dense(grid: &Grid, node_spacing: f64) -> Result<()> {
        let most = crate::limits::MAX_DENSE_NODES;
        if grid.len > most {
            return Err(Error::invalid(
                "node_spacing",
                node_spacing,
                format!(
                    "a spacing that gives at most {most} nodes in the window for a dense matrix ({} here)",
                    grid.len
                ),
            ));
        }
        Ok(())
    }

    /// The full `3N x 3N` matrix T, node-major (`[u_0, v_0, beta_0, u_1, ...]`).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = self.len;
        DMatrix::from_fn(3 * n, 3 * n, |i, j| {
            self.block(i / 3, j / 3)[(i % 3, j % 3)]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn undamped_kernel_does_not_depend_on_speed() {
        let t = Tire {
            c_u: 0.0,
            c_v: 0.0,
            ..Tire::paper_205_55r16()
        };
        let g = Grid::window(0.4, 0.002, t.r).unwrap();
        let k0 = Kernel::build(&t, 0.0, &g, 0, 100).unwrap().to_dense();
        let k1 = Kernel::build(&t, 150.0, &g, 0, 100).unwrap().to_dense();
        let scale = k0.amax();
        assert!((k0 - k1).amax() < 1e-9 * scale);
    }

    #[test]
    fn damped_kernel_depends_on_speed() {
        let t = Tire::paper_205_55r16();
        let g = Grid::window(0.4, 0.002, t.r).unwrap();
        let k0 = Kernel::build(&t, 0.0, &g, 0, 100).unwrap().to_dense();
        let k1 = Kernel::build(&t, 100.0, &g, 0, 100).unwrap().to_dense();
        assert!((&k0 - &k1).amax() > 1e-4 * k0.amax());
    }

    #[test]
    fn at_rest_kernel_is_reciprocal() {
        // Without speed the ring is a conservative elastic body: Maxwell–Betti gives
        // G(delta) = G(-delta)^T for the flexibility G from (F_r, F_t, M) to
        // (u, v, beta), i.e. G = T diag(1/R, 1/R, 1/R^2); the common 1/R drops out.
        let t = Tire::paper_205_55r16();
        let s = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 1.0 / t.r));
        for delta in [0.0, 0.013, 0.21, 1.3] {
            let a = modal_block(&t, 0.0, delta, 0, 100).unwrap() * s;
            let b = modal_block(&t, 0.0, -delta, 0, 100).unwrap() * s;
            assert!((a - b.transpose()).amax() < 1e-12 * a.amax());
        }
    }

    #[test]
    fn kernel_blocks_equal_the_direct_modal_sum() {
        // the recurrence for cos(n delta), sin(n delta) against one sin_cos per mode
        // and block, every block of the default grid, both senses of rotation
        let t = Tire::paper_205_55r16();
        let g = Grid::window(0.4, 0.002, t.r).unwrap();
        for (omega, n_min, n_max) in [(0.0, 0, 100), (102.0, 2, 100), (-61.0, 0, 300)] {
            let k = Kernel::build(&t, omega, &g, n_min, n_max).unwrap();
            let scale = k.to_dense().amax();
            let mut worst = 0.0_f64;
            for j in 0..g.len {
                let direct = modal_block(&t, omega, g.phi(j) - g.phi(0), n_min, n_max).unwrap();
                worst = worst.max((k.block(j, 0) - direct).amax());
                let direct = modal_block(&t, omega, g.phi(0) - g.phi(j), n_min, n_max).unwrap();
                worst = worst.max((k.block(0, j) - direct).amax());
            }
            assert!(
                worst < 1e-13 * scale,
                "omega {omega}: {worst:e} of {scale:e}"
            );
        }
    }

    #[test]
    fn modal_sums_dispatch_paths_agree_bit_for_bit() {
        // the AVX2 + FMA build and the portable one, a mode count that is not a
        // multiple of the lanes and a grid longer than the re-seed interval
        let t = Tire::paper_205_55r16();
        let g = Grid::window(0.4, 0.0017, t.r).unwrap();
        for (omega, n_min, n_max) in [(0.0, 0, 100), (-61.0, 2, 141)] {
            let f = modal_factors(&t, omega, n_min, n_max).unwrap();
            assert_eq!(
                modal_sums(&f, &g).unwrap(),
                modal_sums_generic(&f, &g).unwrap()
            );
        }
    }

    #[test]
    fn displacements_equal_the_block_sums() {
        // runs of consecutive nodes, a single node and a gap, against the blocks one
        // by one; both dispatch paths give the same bits
        let t = Tire::paper_205_55r16();
        let g = Grid::window(0.4, 0.002, t.r).unwrap();
        let k = Kernel::build(&t, 80.0, &g, 0, 100).unwrap();
        let nodes: Vec<usize> = (30..70).chain([75]).chain(80..83).collect();
        let q: Vec<Vector3<f64>> = nodes
            .iter()
            .map(|&j| Vector3::new((j as f64).sin(), (0.3 * j as f64).cos(), 1e-2 * j as f64))
            .collect();
        let u = k.displacements(&nodes, &q);
        assert_eq!(u, k.displacements_generic(&nodes, &q));
        let scale = u.iter().map(|v| v.amax()).fold(0.0, f64::max);
        for (j, uj) in u.iter().enumerate() {
            let direct = nodes
                .iter()
                .zip(&q)
                .fold(Vector3::zeros(), |acc, (&n, qn)| acc + k.block(j, n) * qn);
            assert!((uj - direct).amax() < 1e-14 * scale, "node {j}");
        }
    }

    #[test]
    fn grid_default_spacing() {
        let g = Grid::window(0.4, 0.002, 0.32).unwrap();
        assert_eq!(g.len, 129);
        assert!(g.dphi * 0.32 <= 0.002 + 1e-15);
        assert_relative_eq!(g.phi(g.len - 1), 0.4, epsilon = 1e-14);
    }

    #[test]
    fn rejects_too_few_modes_and_coarse_grid() {
        let t = Tire::paper_205_55r16();
        assert_eq!(
            modal_block(&t, 0.0, 0.0, 0, 7).unwrap_err().parameter(),
            Some("n_max")
        );
        assert_eq!(
            Grid::window(0.4, 0.0051, t.r).unwrap_err().parameter(),
            Some("node_spacing")
        );
        assert_eq!(
            Grid::window(f64::NAN, 0.002, t.r).unwrap_err().parameter(),
            Some("window")
        );
    }

    #[test]
    fn point_load_radial_stiffness_converges_with_modes() {
        // R / T_uu(0) is the point-load radial stiffness of the ring; once bending
        // dominates the terms of T_uu decay like n^-4, so the truncation error falls
        // like n_max^-3 and is below 5e-4 at n_max = 100.
        let t = Tire::paper_205_55r16();
        let c = |n| modal_block(&t, 0.0, 0.0, 0, n).unwrap()[(0, 0)];
        let (c100, c200, c400) = (c(100), c(200), c(400));
        let ratio = (c200 - c100) / (c400 - c200);
        assert!(ratio > 6.0 && ratio < 9.0, "{ratio}");
        assert!(((c400 - c100) / c400).abs() < 5e-4);
    }
}
