//! The dense numerics of `lpca` on faer: symmetric eigen and thin QR in f64 with an explicit
//! [`Par`] (never faer's global setting), f32 matrix products, and the error type of a failed
//! or non-finite factorization. The eigendecomposition, the QR, the error type and the
//! conversions are `pca-view`'s ([`codec_pca_view::linalg`]); the products and the Cholesky
//! solve are `lpca`'s own.
//!
//! Precision policy (as in `pca-view`): the big products over texels run in f32 through faer's
//! matmul, per view, and are summed over views in f64; every small factorization runs in f64.

use codec_pca_view::linalg::leading_eigen_rows;
pub use codec_pca_view::linalg::{LinalgError, all_finite, orthonormalize, to_f32};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// The eigenpairs of the symmetric `g` (lower triangle read) in decreasing order of eigenvalue
/// (negative ones clamped to 0): `(values, vectors as columns)`, each column's largest-magnitude
/// entry positive. A non-finite `g` is [`LinalgError::NonFinite`] naming `what`. Sequential:
/// these matrices are small and called inside rayon tasks. (`pca-view`'s
/// [`top_eigen`](codec_pca_view::linalg::top_eigen) with every pair, as columns, and the
/// matrix named in the error.)
pub fn eigen_desc(
    g: MatRef<'_, f64>,
    what: &'static str,
) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    if !all_finite(g) {
        return Err(LinalgError::NonFinite { what });
    }
    let n = g.nrows();
    let (values, rows) = leading_eigen_rows(g, n)?;
    let vectors = rows.transpose().to_owned();
    if !all_finite(vectors.as_ref()) || values.iter().any(|v| !v.is_finite()) {
        return Err(LinalgError::NoConvergence {
            what: "eigendecomposition",
            rows: n,
            cols: n,
        });
    }
    Ok((values, vectors))
}

/// `dst (+)= alpha · a · b` in f32, sequential (`accumulate`: add to `dst` instead of
/// replacing it).
pub fn gemm_f32(dst: MatMut<'_, f32>, accumulate: bool, a: MatRef<'_, f32>, b: MatRef<'_, f32>) {
    let accum = if accumulate {
        Accum::Add
    } else {
        Accum::Replace
    };
    matmul(dst, accum, a, b, 1.0f32, Par::Seq);
}

/// `a · b` in f64 with faer's parallelism `par`.
pub fn gemm_f64(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0f64, par);
    c
}

/// Solves the symmetric positive definite `a x = b` (`k × k`, f64) by Cholesky in place of `b`;
/// `false` (and `b` untouched) when `a` is not numerically positive definite.
pub fn cholesky_solve(a: &mut [f64], b: &mut [f64], k: usize) -> bool {
    // a is row-major k × k; lower factor written into a.
    for j in 0..k {
        let mut d = a[j * k + j];
        for p in 0..j {
            d -= a[j * k + p] * a[j * k + p];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * k + j] = d;
        for i in j + 1..k {
            let mut s = a[i * k + j];
            for p in 0..j {
                s -= a[i * k + p] * a[j * k + p];
            }
            a[i * k + j] = s / d;
        }
    }
    let mut y = b.to_vec();
    for i in 0..k {
        let mut s = y[i];
        for p in 0..i {
            s -= a[i * k + p] * y[p];
        }
        y[i] = s / a[i * k + i];
    }
    for i in (0..k).rev() {
        let mut s = y[i];
        for p in i + 1..k {
            s -= a[p * k + i] * y[p];
        }
        y[i] = s / a[i * k + i];
    }
    if y.iter().all(|x| x.is_finite()) {
        b.copy_from_slice(&y);
        true
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_and_qr_and_cholesky_agree_with_direct_checks() {
        let a = Mat::<f64>::from_fn(9, 4, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * j as f64
        });
        let q = orthonormalize(a.as_ref(), Par::Seq);
        let qtq = q.transpose() * &q;
        for i in 0..4 {
            for j in 0..4 {
                assert!((qtq[(i, j)] - f64::from(i == j)).abs() < 1e-12);
            }
        }
        let g = a.transpose() * &a;
        let (vals, vecs) = eigen_desc(g.as_ref(), "test").unwrap();
        assert!(vals.windows(2).all(|w| w[0] >= w[1]));
        for q in 0..4 {
            let gv = &g * vecs.col(q);
            for i in 0..4 {
                assert!((gv[i] - vals[q] * vecs[(i, q)]).abs() < 1e-9 * vals[0]);
            }
        }
        let mut m: Vec<f64> = (0..16).map(|i| g[(i / 4, i % 4)]).collect();
        let mut b = vec![1.0, 2.0, 3.0, 4.0];
        assert!(cholesky_solve(&mut m, &mut b, 4));
        for i in 0..4 {
            let s: f64 = (0..4).map(|j| g[(i, j)] * b[j]).sum();
            assert!((s - (i + 1) as f64).abs() < 1e-8, "{s}");
        }
        let mut zero = vec![0.0; 4];
        assert!(!cholesky_solve(&mut zero, &mut [1.0, 1.0], 2));
        let mut bad = g.clone();
        bad[(1, 0)] = f64::NAN;
        assert!(eigen_desc(bad.as_ref(), "test").is_err());
    }
}
