//! Small dense kernels for the time loop: column-major matrix–vector products with
//! the matrix stored in f64, or in f32 (half the memory traffic; the product is memory
//! bound) and accumulated in f64, with run-time dispatch to AVX2 where the CPU has it.
//!
//! Both paths evaluate the same sums in the same order (Rust never fuses a multiply
//! and an add on its own), so results are bit-identical on every x86-64 CPU.

/// Storage element of a [`ColMajor`] matrix.
pub trait Element: Copy + Default {
    /// From f64 (rounding for f32).
    fn from_f64(v: f64) -> Self;
    /// To f64 (exact).
    fn to_f64(self) -> f64;
}

impl Element for f32 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Element for f64 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

/// A column-major matrix with elements of type `E`.
#[derive(Debug, Clone, Default)]
pub struct ColMajor<E: Element> {
    rows: usize,
    cols: usize,
    data: Vec<E>,
}

/// f32 storage.
pub type MatF32 = ColMajor<f32>;
/// f64 storage.
pub type MatF64 = ColMajor<f64>;

impl<E: Element> ColMajor<E> {
    /// Copy (and for f32 round) a nalgebra matrix.
    pub fn from_dmatrix(m: &nalgebra::DMatrix<f64>) -> Self {
        ColMajor {
            rows: m.nrows(),
            cols: m.ncols(),
            data: m.as_slice().iter().map(|&v| E::from_f64(v)).collect(),
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// `y = A[..rows] x` for the first `rows` rows (`rows <= self.rows()`).
    pub fn gemv_top(&self, rows: usize, x: &[f64], y: &mut [f64]) {
        assert!(
            rows <= self.rows && x.len() == self.cols && y.len() == rows,
            "gemv: shape mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { gemv_avx2(&self.data, self.rows, rows, x, y) };
                return;
            }
        }
        gemv_generic(&self.data, self.rows, rows, x, y)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gemv_avx2<E: Element>(a: &[E], ld: usize, rows: usize, x: &[f64], y: &mut [f64]) {
    gemv_generic(a, ld, rows, x, y)
}

#[inline(always)]
fn gemv_generic<E: Element>(a: &[E], ld: usize, rows: usize, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for (col, &xj) in a.chunks_exact(ld).zip(x) {
        for (yi, &aij) in y.iter_mut().zip(&col[..rows]) {
            *yi += aij.to_f64() * xj;
        }
    }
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
            let b = MatF64::from_dmatrix(&m);
            let mut yb = vec![0.0; rows];
            b.gemv_top(rows, &x, &mut yb);
            let exact = &m * nalgebra::DVector::from_column_slice(&x);
            for r in 0..rows {
                assert!((yb[r] - exact[r]).abs() < 1e-12 * (1.0 + exact[r].abs()));
            }
            for top in [rows, rows / 2] {
                let mut y = vec![0.0; top];
                a.gemv_top(top, &x, &mut y);
                for r in 0..top {
                    let naive: f64 = (0..cols).map(|c| m[(r, c)] as f32 as f64 * x[c]).sum();
                    assert!((y[r] - naive).abs() < 1e-12 * (1.0 + naive.abs()));
                }
                let mut y2 = vec![0.0; top];
                gemv_generic(&a.data, rows, top, &x, &mut y2);
                assert_eq!(y, y2, "dispatch paths must agree bit for bit");
            }
        }
    }
}
