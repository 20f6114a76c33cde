//! Small dense kernel for the time loop: a row-major matrix–vector product with the
//! matrix stored in f32 (half the memory traffic) and each row's dot product
//! accumulated in f64 on eight fused multiply-add lanes held in registers (no stores
//! in the inner loop), with run-time dispatch to AVX2 + FMA where the CPU has them.
//!
//! Both paths evaluate the same sums in the same order, and `f64::mul_add` is exactly
//! rounded on every target, so results are bit-identical on every x86-64 CPU.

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
            }
        }
    }
}
