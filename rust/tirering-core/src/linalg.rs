//! Small dense kernels of the contact solves, with run-time dispatch to AVX2 + FMA
//! where the CPU has them:
//! - [`MatF32`]: the time loop's row-major matrix–vector product with the matrix stored
//!   in f32 (half the memory traffic) and each row's dot product accumulated in f64 on
//!   eight fused multiply-add lanes held in registers (no stores in the inner loop);
//! - [`Lu`]: LU factorisation with partial pivoting of the contact Newton matrices
//!   (row-major, right-looking: every update is a contiguous row operation), the
//!   solve with one or several right-hand sides.
//!
//! Both paths evaluate the same operations in the same order (`f64::mul_add` is
//! exactly rounded on every target; the LU uses no fused operations at all), so
//! results are bit-identical on every x86-64 CPU.

use std::sync::atomic::{AtomicUsize, Ordering};

/// LU factorisations since the process started (every [`Lu`] built, all threads): the
/// benchmarks' count of factorisations per call.
static FACTORISATIONS: AtomicUsize = AtomicUsize::new(0);

/// The number of [`Lu`] factorisations since the process started (all threads).
pub fn factorisations() -> usize {
    FACTORISATIONS.load(Ordering::Relaxed)
}

/// A row-major matrix stored in f32.
#[derive(Debug, Clone, Default)]
pub struct MatF32 {
    rows: usize,
    cols: usize,
    data: Vec<f32>,
}

impl MatF32 {
    /// Round a nalgebra matrix to f32.
    pub fn from_dmatrix(m: &nalgebra::DMatrix<f64>) -> Self {
        let mut data = Vec::with_capacity(m.nrows() * m.ncols());
        for r in 0..m.nrows() {
            data.extend(m.row(r).iter().map(|&v| v as f32));
        }
        MatF32 {
            rows: m.nrows(),
            cols: m.ncols(),
            data,
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// True for the empty (default) matrix.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// `y = A[..rows] x` for the first `rows` rows (`rows <= self.rows()`).
    pub fn gemv_top(&self, rows: usize, x: &[f64], y: &mut [f64]) {
        assert!(
            rows <= self.rows && x.len() == self.cols && y.len() == rows,
            "gemv: shape mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { gemv_avx2(&self.data, self.cols, x, y) };
                return;
            }
        }
        gemv_generic(&self.data, self.cols, x, y)
    }
}

impl MatF32 {
    /// `y = A[..rows] x` with `x` in f32 and each row's dot product accumulated in f32
    /// on sixteen fused lanes (twice the width of [`MatF32::gemv_top`]): for the
    /// approximate inverse of the chord iteration, whose entries are f32 roundings
    /// already (a relative error ~1e-6 in the correction only changes the contraction
    /// of the iteration, not the solution it converges to).
    pub fn gemv_top_f32(&self, rows: usize, x: &[f32], y: &mut [f64]) {
        assert!(
            rows <= self.rows && x.len() == self.cols && y.len() == rows,
            "gemv: shape mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { gemv_f32_avx2(&self.data, self.cols, x, y) };
                return;
            }
        }
        gemv_f32_generic(&self.data, self.cols, x, y)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemv_f32_avx2(a: &[f32], cols: usize, x: &[f32], y: &mut [f64]) {
    gemv_f32_generic(a, cols, x, y)
}

const LANES_F32: usize = 16;

#[inline(always)]
fn gemv_f32_generic(a: &[f32], cols: usize, x: &[f32], y: &mut [f64]) {
    for (yi, row) in y.iter_mut().zip(a.chunks_exact(cols)) {
        let mut acc = [0.0_f32; LANES_F32];
        let mut rc = row.chunks_exact(LANES_F32);
        let mut xc = x.chunks_exact(LANES_F32);
        for (r, v) in (&mut rc).zip(&mut xc) {
            for l in 0..LANES_F32 {
                acc[l] = r[l].mul_add(v[l], acc[l]);
            }
        }
        let mut tail = 0.0_f32;
        for (r, v) in rc.remainder().iter().zip(xc.remainder()) {
            tail = r.mul_add(*v, tail);
        }
        let mut half = [0.0_f32; LANES_F32 / 2];
        for l in 0..LANES_F32 / 2 {
            half[l] = acc[l] + acc[l + LANES_F32 / 2];
        }
        *yi = (((half[0] + half[4]) + (half[1] + half[5]))
            + ((half[2] + half[6]) + (half[3] + half[7]))
            + tail) as f64;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemv_avx2(a: &[f32], cols: usize, x: &[f64], y: &mut [f64]) {
    gemv_generic(a, cols, x, y)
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
fn gemv_generic(a: &[f32], cols: usize, x: &[f64], y: &mut [f64]) {
    for (yi, row) in y.iter_mut().zip(a.chunks_exact(cols)) {
        *yi = dot(row, x);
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
        FACTORISATIONS.fetch_add(1, Ordering::Relaxed);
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

    /// Solve `A X = B` for every column of `B`.
    pub fn solve_matrix(&self, b: &nalgebra::DMatrix<f64>) -> Option<nalgebra::DMatrix<f64>> {
        let mut x = b.clone();
        for mut col in x.column_iter_mut() {
            self.solve_in_place(col.as_mut_slice())?;
        }
        Some(x)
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
        for i in 0..n {
            let row = &self.lu[i * n..i * n + i];
            let s: f64 = row.iter().zip(&x[..i]).map(|(l, y)| l * y).sum();
            x[i] -= s;
        }
        for i in (0..n).rev() {
            let row = &self.lu[i * n + i + 1..(i + 1) * n];
            let s: f64 = row.iter().zip(&x[i + 1..]).map(|(u, y)| u * y).sum();
            x[i] = (x[i] - s) / self.lu[i * n + i];
        }
        x.iter().all(|v| v.is_finite()).then_some(())
    }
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
        for (rows, cols) in [(5, 3), (17, 19), (390, 195)] {
            let m = nalgebra::DMatrix::<f64>::from_fn(rows, cols, |r, c| {
                ((r * 37 + c * 11) % 101) as f64 * 0.01 - 0.5
            });
            let a = MatF32::from_dmatrix(&m);
            let x: Vec<f64> = (0..cols).map(|i| (i as f64).sin()).collect();
            for top in [rows, rows / 2] {
                let mut y = vec![0.0; top];
                a.gemv_top(top, &x, &mut y);
                for r in 0..top {
                    let naive: f64 = (0..cols).map(|c| m[(r, c)] as f32 as f64 * x[c]).sum();
                    assert!((y[r] - naive).abs() < 1e-12 * (1.0 + naive.abs()));
                }
                let mut y2 = vec![0.0; top];
                gemv_generic(&a.data, cols, &x, &mut y2);
                assert_eq!(y, y2, "dispatch paths must agree bit for bit");
                let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
                let mut y3 = vec![0.0; top];
                a.gemv_top_f32(top, &x32, &mut y3);
                let mut y4 = vec![0.0; top];
                gemv_f32_generic(&a.data, cols, &x32, &mut y4);
                assert_eq!(y3, y4, "dispatch paths must agree bit for bit");
                for r in 0..top {
                    let bound: f64 = (0..cols).map(|c| (m[(r, c)] * x[c]).abs()).sum();
                    assert!((y3[r] - y[r]).abs() <= 1e-5 * bound, "row {r}");
                }
            }
        }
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
