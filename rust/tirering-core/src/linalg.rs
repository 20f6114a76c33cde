//! Small dense kernel for the time loop: a column-major matrix–vector product with the
//! matrix stored in f32 (half the memory traffic; the product is memory bound) and
//! accumulated in f64, with run-time dispatch to AVX2 where the CPU has it.
//!
//! Both paths evaluate the same sums in the same order (Rust never fuses a multiply
//! and an add on its own), so results are bit-identical on every x86-64 CPU.

/// A column-major matrix stored in f32.
#[derive(Debug, Clone, Default)]
pub struct MatF32 {
    rows: usize,
    cols: usize,
    data: Vec<f32>,
}

impl MatF32 {
    /// Round a nalgebra matrix to f32.
    pub fn from_dmatrix(m: &nalgebra::DMatrix<f64>) -> Self {
        MatF32 {
            rows: m.nrows(),
            cols: m.ncols(),
            data: m.as_slice().iter().map(|&v| v as f32).collect(),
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
unsafe fn gemv_avx2(a: &[f32], ld: usize, rows: usize, x: &[f64], y: &mut [f64]) {
    gemv_generic(a, ld, rows, x, y)
}

#[inline(always)]
fn gemv_generic(a: &[f32], ld: usize, rows: usize, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for (col, &xj) in a.chunks_exact(ld).zip(x) {
        for (yi, &aij) in y.iter_mut().zip(&col[..rows]) {
            *yi += aij as f64 * xj;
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
