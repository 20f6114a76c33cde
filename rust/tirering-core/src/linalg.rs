//! Small dense kernels of the contact solves, with run-time dispatch to AVX2 + FMA
//! where the CPU has them:
//! - [`MatF32`]: the time loop's row-major matrix–vector products with the matrix stored
//!   in f32 (half the memory traffic), each row padded with zeros to a whole number of
//!   sixteen-lane blocks: [`MatF32::gemv`] accumulates each row's dot product in
//!   f64 on eight fused multiply-add lanes held in registers (no stores in the inner
//!   loop), [`MatF32::gemv_span_f32`] in f32 on sixteen lanes, four rows at a time
//!   (each block of `x` loaded once for four rows); both over a span of columns only
//!   (the others' entries of `x` being zero);
//! - [`Lu`]: LU factorisation with partial pivoting of the contact Newton matrices
//!   (row-major, right-looking: every update is a contiguous row operation), the
//!   solve with one or several right-hand sides.
//!
//! Both paths evaluate the same operations in the same order (`f64::mul_add` and
//! `f32::mul_add` are exactly rounded on every target; the LU uses no fused operations
//! at all), so results are bit-identical on every x86-64 CPU.

use std::cell::Cell;

thread_local! {
    /// [`Lu`] factorisations on this thread: their number and the sum of `n^3`.
    static FACTORISED: Cell<(usize, f64)> = const { Cell::new((0, 0.0)) };
}

/// The [`Lu`] factorisations done on this thread so far: their number and their work,
/// the sum of `n^3` over them (the count per call of the benchmarks and of the tests
/// that a solve factorises only what it must).
pub fn factorisations() -> (usize, f64) {
    FACTORISED.with(Cell::get)
}

/// A row-major matrix stored in f32, each row padded with zeros to `stride` columns
/// (a multiple of [`MatF32::BLOCK`]).
#[derive(Debug, Clone, Default)]
pub struct MatF32 {
    rows: usize,
    cols: usize,
    stride: usize,
    data: Vec<f32>,
}

impl MatF32 {
    /// Columns per block of [`MatF32::gemv_span_f32`]: a span starts and ends on a
    /// multiple of this (the padded row length is one).
    pub const BLOCK: usize = LANES_F32;

    /// Round a nalgebra matrix to f32.
    pub fn from_dmatrix(m: &nalgebra::DMatrix<f64>) -> Self {
        let stride = m.ncols().div_ceil(Self::BLOCK) * Self::BLOCK;
        let mut data = Vec::with_capacity(m.nrows() * stride);
        for r in 0..m.nrows() {
            data.extend(m.row(r).iter().map(|&v| v as f32));
            data.resize((r + 1) * stride, 0.0);
        }
        MatF32 {
            rows: m.nrows(),
            cols: m.ncols(),
            stride,
            data,
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns of a padded row: the length of `x` in [`MatF32::gemv_span_f32`].
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// True for the empty (default) matrix.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// `y = A[.., c0..c1] x[c0..c1]` for every row, each dot product in f64, for a
    /// product whose entries of `x` outside `c0..c1` are zero (`x` of `cols` entries;
    /// `0..cols` for the whole product).
    pub fn gemv(&self, c0: usize, c1: usize, x: &[f64], y: &mut [f64]) {
        assert!(
            x.len() == self.cols && y.len() == self.rows && c0 <= c1 && c1 <= self.cols,
            "gemv: shape mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { gemv_avx2(&self.data, self.stride, c0, c1, x, y) };
                return;
            }
        }
        gemv_generic(&self.data, self.stride, c0, c1, x, y)
    }

    /// `y = A[.., c0..c1] x[c0..c1]` for every row, in f32 arithmetic on sixteen
    /// fused lanes per row, four rows at a time, for a product whose entries of `x`
    /// outside `c0..c1` are zero (`x` padded to [`MatF32::stride`]; `c0` and `c1`
    /// multiples of [`MatF32::BLOCK`]). For the chord corrections of the time loop,
    /// whose matrix entries are f32 roundings already (a relative error ~1e-6 in a
    /// correction only changes how fast the iteration contracts, and the consistency
    /// it leaves in `u = T q` is removed by the f64 product [`MatF32::gemv`]).
    pub fn gemv_span_f32(&self, c0: usize, c1: usize, x: &[f32], y: &mut [f64]) {
        assert!(
            x.len() == self.stride
                && y.len() == self.rows
                && c0 <= c1
                && c1 <= self.stride
                && c0.is_multiple_of(Self::BLOCK)
                && c1.is_multiple_of(Self::BLOCK),
            "gemv: shape mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { gemv_span_f32_avx2(&self.data, self.stride, c0, c1, x, y) };
                return;
            }
        }
        gemv_span_f32_generic(&self.data, self.stride, c0, c1, x, y)
    }
}

/// [`gemv_span_f32_generic`] in AVX2 registers: each row's sixteen lanes are two
/// registers of eight, the lanes combined in the same order as the portable code
/// (`f32::mul_add` is the fused operation `vfmadd` is), so both give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemv_span_f32_avx2(
    a: &[f32],
    stride: usize,
    c0: usize,
    c1: usize,
    x: &[f32],
    y: &mut [f64],
) {
    use std::arch::x86_64::*;
    let rows = y.len();
    assert!(a.len() >= rows * stride && x.len() >= c1 && c1 <= stride);
    let blocks = (c1 - c0) / LANES_F32;
    // half[l] = acc[l] + acc[l + 8]; then ((h0 + h4) + (h1 + h5)) + ((h2 + h6) + (h3 + h7))
    let reduce = |lo: __m256, hi: __m256| -> f64 {
        let h = _mm256_add_ps(lo, hi);
        let s = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps::<1>(h));
        let mut t = [0.0_f32; 4];
        // SAFETY: t holds four f32.
        unsafe { _mm_storeu_ps(t.as_mut_ptr(), s) };
        ((t[0] + t[1]) + (t[2] + t[3])) as f64
    };
    let xp = x.as_ptr().wrapping_add(c0);
    let mut i = 0;
    while i + ROWS_F32 <= rows {
        let base = a.as_ptr().wrapping_add(i * stride + c0);
        let mut acc = [_mm256_setzero_ps(); 2 * ROWS_F32];
        for b in 0..blocks {
            let o = b * LANES_F32;
            // SAFETY: o + 16 <= c1 - c0, within x and within each of the four rows.
            unsafe {
                let v0 = _mm256_loadu_ps(xp.add(o));
                let v1 = _mm256_loadu_ps(xp.add(o + 8));
                for k in 0..ROWS_F32 {
                    let r = base.add(k * stride + o);
                    acc[2 * k] = _mm256_fmadd_ps(_mm256_loadu_ps(r), v0, acc[2 * k]);
                    acc[2 * k + 1] = _mm256_fmadd_ps(_mm256_loadu_ps(r.add(8)), v1, acc[2 * k + 1]);
                }
            }
        }
        for k in 0..ROWS_F32 {
            y[i + k] = reduce(acc[2 * k], acc[2 * k + 1]);
        }
        i += ROWS_F32;
    }
    while i < rows {
        let base = a.as_ptr().wrapping_add(i * stride + c0);
        let (mut lo, mut hi) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        for b in 0..blocks {
            let o = b * LANES_F32;
            // SAFETY: as above, for one row.
            unsafe {
                lo = _mm256_fmadd_ps(_mm256_loadu_ps(base.add(o)), _mm256_loadu_ps(xp.add(o)), lo);
                hi = _mm256_fmadd_ps(
                    _mm256_loadu_ps(base.add(o + 8)),
                    _mm256_loadu_ps(xp.add(o + 8)),
                    hi,
                );
            }
        }
        y[i] = reduce(lo, hi);
        i += 1;
    }
}

const LANES_F32: usize = 16;
/// Rows per pass of [`gemv_span_f32_avx2`]: four rows share each load of `x`, and
/// their eight accumulator registers hide the latency of the fused operations.
const ROWS_F32: usize = 4;

#[inline(always)]
fn reduce_f32(acc: &[f32; LANES_F32]) -> f64 {
    let mut half = [0.0_f32; LANES_F32 / 2];
    for l in 0..LANES_F32 / 2 {
        half[l] = acc[l] + acc[l + LANES_F32 / 2];
    }
    (((half[0] + half[4]) + (half[1] + half[5])) + ((half[2] + half[6]) + (half[3] + half[7])))
        as f64
}

#[inline(always)]
fn gemv_span_f32_generic(a: &[f32], stride: usize, c0: usize, c1: usize, x: &[f32], y: &mut [f64]) {
    let xs = &x[c0..c1];
    for (yi, row) in y.iter_mut().zip(a.chunks_exact(stride)) {
        let mut acc = [0.0_f32; LANES_F32];
        for (r, v) in row[c0..c1]
            .chunks_exact(LANES_F32)
            .zip(xs.chunks_exact(LANES_F32))
        {
            fma_lanes(&mut acc, r, v);
        }
        *yi = reduce_f32(&acc);
    }
}

/// `acc += r * v` lane by lane (fused), on one block of sixteen.
#[inline(always)]
fn fma_lanes(acc: &mut [f32; LANES_F32], r: &[f32], v: &[f32]) {
    let (r, v): (&[f32; LANES_F32], &[f32; LANES_F32]) = (
        r.try_into().expect("a block"),
        v.try_into().expect("a block"),
    );
    for l in 0..LANES_F32 {
        acc[l] = r[l].mul_add(v[l], acc[l]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemv_avx2(a: &[f32], stride: usize, c0: usize, c1: usize, x: &[f64], y: &mut [f64]) {
    gemv_generic(a, stride, c0, c1, x, y)
}

/// Lanes of the row dot products: eight independent fused multiply-add chains, which
/// the AVX2 build keeps in two registers and the portable build in eight scalars; the
/// fused operation (`f64::mul_add`) is exactly rounded everywhere, so both give the
/// same bits.
const LANES: usize = 8;

#[inline(always)]
fn dot(row: &[f32], x: &[f64]) -> f64 {
    let mut acc = [0.0_f64; LANES];
    let mut rc = row.chunks_exact(LANES);
    let mut xc = x.chunks_exact(LANES);
    for (r, v) in (&mut rc).zip(&mut xc) {
        for l in 0..LANES {
            acc[l] = (r[l] as f64).mul_add(v[l], acc[l]);
        }
    }
    let mut tail = 0.0_f64;
    for (r, v) in rc.remainder().iter().zip(xc.remainder()) {
        tail = (*r as f64).mul_add(*v, tail);
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

#[inline(always)]
fn gemv_generic(a: &[f32], stride: usize, c0: usize, c1: usize, x: &[f64], y: &mut [f64]) {
    for (yi, row) in y.iter_mut().zip(a.chunks_exact(stride)) {
        *yi = dot(&row[c0..c1], &x[c0..c1]);
    }
}

/// LU factorisation `P A = L U` of a square matrix with partial pivoting (row-major;
/// `L` unit lower triangular, stored below the diagonal of `U`).
#[derive(Debug, Clone)]
pub struct Lu {
    n: usize,
    lu: Vec<f64>,
    /// Row swapped with row k at step k.
    piv: Vec<usize>,
    /// A zero pivot was met: the matrix is singular and [`Lu::solve`] gives `None`.
    singular: bool,
}

impl Lu {
    /// Factorise `a` (square).
    pub fn new(a: &nalgebra::DMatrix<f64>) -> Lu {
        assert!(a.is_square(), "lu: square matrix");
        // nalgebra stores columns: the row-major data of A is that of A^T
        Self::of_rows(a.nrows(), a.transpose().data.into())
    }

    /// Factorise the transpose of `a` (square): its column-major storage is the
    /// row-major storage of `a^T`.
    pub fn new_transposed(a: &nalgebra::DMatrix<f64>) -> Lu {
        assert!(a.is_square(), "lu: square matrix");
        Self::of_rows(a.nrows(), a.as_slice().to_vec())
    }

    fn of_rows(n: usize, mut lu: Vec<f64>) -> Lu {
        FACTORISED.with(|f| {
            let (count, work) = f.get();
            f.set((count + 1, work + (n as f64).powi(3)));
        });
        let mut piv = vec![0; n];
        let singular = factorise(n, &mut lu, &mut piv);
        Lu {
            n,
            lu,
            piv,
            singular,
        }
    }

    /// Solve `A x = b`; `None` if `A` is singular or the solution is not finite.
    pub fn solve(&self, b: &nalgebra::DVector<f64>) -> Option<nalgebra::DVector<f64>> {
        let mut x = b.clone();
        self.solve_in_place(x.as_mut_slice())?;
        Some(x)
    }

    /// Solve `A X = B` for every column of `B`: the substitutions run over all the
    /// right-hand sides at once, row by row of `X` (each factor entry read once, the
    /// rows of `X` contiguous), not column by column (which reads the whole factor
    /// per column: half the run time where the band solver's `K` is refreshed often).
    pub fn solve_matrix(&self, b: &nalgebra::DMatrix<f64>) -> Option<nalgebra::DMatrix<f64>> {
        let n = self.n;
        assert_eq!(b.nrows(), n, "lu: right-hand side rows");
        if self.singular {
            return None;
        }
        let m = b.ncols();
        // the column-major storage of B^T is the row-major storage of B
        let mut xt = b.transpose();
        let x = xt.as_mut_slice();
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                for c in 0..m {
                    x.swap(k * m + c, p * m + c);
                }
            }
        }
        substitute_rows(n, m, &self.lu, x);
        x.iter().all(|v| v.is_finite()).then(|| xt.transpose())
    }

    fn solve_in_place(&self, x: &mut [f64]) -> Option<()> {
        let n = self.n;
        assert_eq!(x.len(), n, "lu: right-hand side length");
        if self.singular {
            return None;
        }
        for k in 0..n {
            x.swap(k, self.piv[k]);
        }
        substitute(n, &self.lu, x);
        x.iter().all(|v| v.is_finite()).then_some(())
    }
}

/// Forward and back substitution with the packed factors (`x` already permuted).
fn substitute(n: usize, lu: &[f64], x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { substitute_avx2(n, lu, x) };
        }
    }
    substitute_generic(n, lu, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn substitute_avx2(n: usize, lu: &[f64], x: &mut [f64]) {
    substitute_generic(n, lu, x)
}

#[inline(always)]
fn substitute_generic(n: usize, lu: &[f64], x: &mut [f64]) {
    for i in 0..n {
        let s = dot_lanes(&lu[i * n..i * n + i], &x[..i]);
        x[i] -= s;
    }
    for i in (0..n).rev() {
        let s = dot_lanes(&lu[i * n + i + 1..(i + 1) * n], &x[i + 1..]);
        x[i] = (x[i] - s) / lu[i * n + i];
    }
}

/// Forward and back substitution for `m` right-hand sides at once, `x` row-major
/// (`n` rows of `m`, already permuted).
fn substitute_rows(n: usize, m: usize, lu: &[f64], x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { substitute_rows_avx2(n, m, lu, x) };
        }
    }
    substitute_rows_generic(n, m, lu, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn substitute_rows_avx2(n: usize, m: usize, lu: &[f64], x: &mut [f64]) {
    substitute_rows_generic(n, m, lu, x)
}

/// Row by row, `row_i -= f_ik row_k` for the rows k already solved (below the diagonal
/// forward, above it backward, then a division by the pivot): plain multiplies and
/// adds in a fixed order (no fused operation: the same bits on every path).
#[inline(always)]
fn substitute_rows_generic(n: usize, m: usize, lu: &[f64], x: &mut [f64]) {
    for i in 1..n {
        let (done, rest) = x.split_at_mut(i * m);
        let row = &mut rest[..m];
        for k in 0..i {
            let f = lu[i * n + k];
            if f != 0.0 {
                for (r, v) in row.iter_mut().zip(&done[k * m..(k + 1) * m]) {
                    *r -= f * v;
                }
            }
        }
    }
    for i in (0..n).rev() {
        let (head, below) = x.split_at_mut((i + 1) * m);
        let row = &mut head[i * m..];
        for k in i + 1..n {
            let f = lu[i * n + k];
            if f != 0.0 {
                for (r, v) in row.iter_mut().zip(&below[(k - i - 1) * m..(k - i) * m]) {
                    *r -= f * v;
                }
            }
        }
        let d = lu[i * n + i];
        for r in row.iter_mut() {
            *r /= d;
        }
    }
}

/// Lanes of the substitution's row dot products.
const SOLVE_LANES: usize = 8;

/// `a . b` on [`SOLVE_LANES`] independent chains, summed pairwise (no fused operation:
/// the same bits on every path).
#[inline(always)]
fn dot_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0_f64; SOLVE_LANES];
    let mut ac = a.chunks_exact(SOLVE_LANES);
    let mut bc = b.chunks_exact(SOLVE_LANES);
    for (r, v) in (&mut ac).zip(&mut bc) {
        for l in 0..SOLVE_LANES {
            acc[l] += r[l] * v[l];
        }
    }
    let mut tail = 0.0_f64;
    for (r, v) in ac.remainder().iter().zip(bc.remainder()) {
        tail += r * v;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Columns per panel of the blocked factorisation: the rows below are updated once per
/// panel (a rank-PANEL update, each row held in L1 while the panel's rows of U pass
/// over it) instead of once per column.
const PANEL: usize = 16;

/// Factorise the row-major `n x n` matrix in place; returns whether a zero pivot was met.
fn factorise(n: usize, a: &mut [f64], piv: &mut [usize]) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { factorise_avx2(n, a, piv) };
        }
    }
    factorise_generic(n, a, piv)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn factorise_avx2(n: usize, a: &mut [f64], piv: &mut [usize]) -> bool {
    factorise_generic(n, a, piv)
}

/// `x -= l u`, elementwise (no fused operation: the same bits on every path).
#[inline(always)]
fn axpy_sub(x: &mut [f64], l: f64, u: &[f64]) {
    for (x, u) in x.iter_mut().zip(u) {
        *x -= l * u;
    }
}

/// Blocked right-looking LU with partial pivoting (row interchanges): per panel of
/// columns `k0..kb`, factorise the panel (pivot search and elimination within its
/// columns), form `U12 = L11^-1 A12`, then `A22 -= L21 U12` row by row.
#[inline(always)]
fn factorise_generic(n: usize, a: &mut [f64], piv: &mut [usize]) -> bool {
    let mut singular = false;
    let mut k0 = 0;
    while k0 < n {
        let kb = (k0 + PANEL).min(n);
        for k in k0..kb {
            let p = (k..n)
                .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
                .expect("k < n");
            piv[k] = p;
            if p != k {
                for c in 0..n {
                    a.swap(k * n + c, p * n + c);
                }
            }
            let pivot = a[k * n + k];
            if pivot == 0.0 || !pivot.is_finite() {
                singular = true;
                continue;
            }
            let (top, rest) = a.split_at_mut((k + 1) * n);
            let row_k = &top[k * n + k + 1..k * n + kb];
            for row in rest.chunks_exact_mut(n) {
                let l = row[k] / pivot;
                row[k] = l;
                if l != 0.0 {
                    axpy_sub(&mut row[k + 1..kb], l, row_k);
                }
            }
        }
        if kb < n {
            for r in k0 + 1..kb {
                let (top, rest) = a.split_at_mut(r * n);
                let row = &mut rest[..n];
                for p in k0..r {
                    let l = row[p];
                    if l != 0.0 {
                        axpy_sub(&mut row[kb..], l, &top[p * n + kb..(p + 1) * n]);
                    }
                }
            }
            let (top, rest) = a.split_at_mut(kb * n);
            let u = |p: usize| &top[p * n + kb..(p + 1) * n];
            for row in rest.chunks_exact_mut(n) {
                let (l, x) = row.split_at_mut(kb);
                let mut p = k0;
                // four rows of U12 per pass over the row: 5 loads and 1 store per 8 flops
                while p + 4 <= kb {
                    let (l0, l1, l2, l3) = (l[p], l[p + 1], l[p + 2], l[p + 3]);
                    let (u0, u1, u2, u3) = (u(p), u(p + 1), u(p + 2), u(p + 3));
                    for j in 0..x.len() {
                        x[j] -= ((l0 * u0[j] + l1 * u1[j]) + l2 * u2[j]) + l3 * u3[j];
                    }
                    p += 4;
                }
                for (p, &lp) in l.iter().enumerate().take(kb).skip(p) {
                    axpy_sub(x, lp, u(p));
                }
            }
        }
        k0 = kb;
    }
    singular
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_naive_product() {
        for (rows, cols) in [(5, 3), (17, 19), (390, 195), (204, 204)] {
            let m = nalgebra::DMatrix::<f64>::from_fn(rows, cols, |r, c| {
                ((r * 37 + c * 11) % 101) as f64 * 0.01 - 0.5
            });
            let a = MatF32::from_dmatrix(&m);
            assert_eq!(a.stride() % MatF32::BLOCK, 0);
            assert!(a.stride() >= cols && a.stride() < cols + MatF32::BLOCK);
            let x: Vec<f64> = (0..cols).map(|i| (i as f64).sin()).collect();
            for (c0, c1) in [
                (0, cols),
                (cols / 3, cols - cols / 4),
                (cols - 1, cols),
                (0, 0),
            ] {
                let mut y = vec![f64::NAN; rows];
                a.gemv(c0, c1, &x, &mut y);
                for r in 0..rows {
                    let naive: f64 = (c0..c1).map(|c| m[(r, c)] as f32 as f64 * x[c]).sum();
                    assert!((y[r] - naive).abs() < 1e-12 * (1.0 + naive.abs()));
                }
                let mut y2 = vec![f64::NAN; rows];
                gemv_generic(&a.data, a.stride, c0, c1, &x, &mut y2);
                assert_eq!(y, y2, "dispatch paths must agree bit for bit");
            }
            // the f32 product over a span of columns, x zero outside it
            let nb = a.stride() / MatF32::BLOCK;
            for (b0, b1) in [(0, nb), (0, 0), (nb / 3, nb - nb / 4), (nb - 1, nb)] {
                let (c0, c1) = (b0 * MatF32::BLOCK, b1 * MatF32::BLOCK);
                let mut xp = vec![0.0_f32; a.stride()];
                let mut xs = vec![0.0_f64; cols];
                for c in c0..c1.min(cols) {
                    xp[c] = x[c] as f32;
                    xs[c] = xp[c] as f64;
                }
                let mut y3 = vec![f64::NAN; rows];
                a.gemv_span_f32(c0, c1, &xp, &mut y3);
                let mut y4 = vec![f64::NAN; rows];
                gemv_span_f32_generic(&a.data, a.stride, c0, c1, &xp, &mut y4);
                assert_eq!(y3, y4, "dispatch paths must agree bit for bit");
                let mut y5 = vec![0.0; rows];
                a.gemv(0, cols, &xs, &mut y5);
                for r in 0..rows {
                    let bound: f64 = (0..cols).map(|c| (m[(r, c)] * xs[c]).abs()).sum();
                    assert!((y3[r] - y5[r]).abs() <= 1e-5 * bound, "row {r}");
                }
            }
        }
    }

    #[test]
    fn many_right_hand_sides_solve_like_one_at_a_time() {
        let n = 70;
        let a = nalgebra::DMatrix::<f64>::from_fn(n, n, |r, c| {
            let v = ((r * 13 + c * 29) % 97) as f64 * 0.01 - 0.45;
            if r == c { 2.0 + v } else { v }
        });
        let b = nalgebra::DMatrix::<f64>::from_fn(n, 37, |r, c| ((r * 3 + c) as f64).sin());
        let lu = Lu::new(&a);
        let x = lu.solve_matrix(&b).unwrap();
        for c in 0..b.ncols() {
            let one = lu.solve(&b.column(c).into_owned()).unwrap();
            assert!(
                (x.column(c) - &one).amax() < 1e-13 * one.amax(),
                "column {c}"
            );
        }
        // the dispatched and the generic row substitutions agree bit for bit
        let mut rows = b.transpose().as_slice().to_vec();
        let mut generic = rows.clone();
        substitute_rows(n, b.ncols(), &lu.lu, &mut rows);
        substitute_rows_generic(n, b.ncols(), &lu.lu, &mut generic);
        assert_eq!(rows, generic);
    }

    #[test]
    fn lu_solves_like_nalgebra_and_reports_singular_matrices() {
        // a non-symmetric matrix that needs pivoting (small diagonal)
        let n = 45;
        let a = nalgebra::DMatrix::<f64>::from_fn(n, n, |r, c| {
            let v = ((r * 37 + c * 11) % 101) as f64 * 0.01 - 0.5;
            if r == c { 1e-3 * v } else { v }
        });
        let b = nalgebra::DMatrix::<f64>::from_fn(n, 3, |r, c| ((r + 7 * c) as f64).cos());
        let x = Lu::new(&a).solve_matrix(&b).unwrap();
        assert!((&a * &x - &b).amax() < 1e-12 * b.amax() * a.amax() * n as f64);
        let reference = a.clone().lu().solve(&b).unwrap();
        assert!((&x - &reference).amax() < 1e-10 * reference.amax());
        let xt = Lu::new_transposed(&a)
            .solve(&b.column(0).into_owned())
            .unwrap();
        assert!((a.transpose() * &xt - b.column(0)).amax() < 1e-12 * a.amax() * n as f64);
        let mut generic = a.transpose().as_slice().to_vec();
        let mut piv = vec![0; n];
        assert!(!factorise_generic(n, &mut generic, &mut piv));
        assert_eq!(
            generic,
            Lu::new(&a).lu,
            "dispatch paths must agree bit for bit"
        );
        let mut y = b.column(1).as_slice().to_vec();
        let mut y_generic = y.clone();
        substitute(n, &generic, &mut y);
        substitute_generic(n, &generic, &mut y_generic);
        assert_eq!(y, y_generic, "dispatch paths must agree bit for bit");
        // rank-deficient: a repeated row
        let mut s = a.clone();
        let r0 = s.row(3).into_owned();
        s.set_row(5, &r0);
        assert!(Lu::new(&s).solve(&b.column(0).into_owned()).is_none());
        assert!(
            Lu::new(&nalgebra::DMatrix::zeros(4, 4))
                .solve(&nalgebra::DVector::zeros(4))
                .is_none()
        );
    }
}
