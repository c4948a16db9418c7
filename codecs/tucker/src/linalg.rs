//! The small dense numerics of the fit, all in f64 with an explicit [`Par`]: the symmetric
//! eigendecomposition of a mode Gram matrix and the thin Q of a QR factorization, both
//! `pca-view`'s ([`codec_pca_view::linalg`]) with f32 results.

use codec_pca_view::linalg::{all_finite, leading_eigen_rows, orthonormalize, to_f32, to_f64};
use faer::{Mat, MatRef, Par};
use std::fmt;

/// A failed factorization: a non-finite matrix (values too large for f32 products) or an
/// eigendecomposition that did not converge. Never a basis.
///
/// Kept instead of `pca-view`'s `LinalgError`, on purpose: its `NoConvergence` names the
/// matrix (`what`: "view-mode Gram", "texel-mode Gram", …), which `pca-view`'s does not.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinalgError {
    /// The named matrix holds a non-finite value.
    NonFinite {
        /// The matrix.
        what: &'static str,
    },
    /// The eigendecomposition of an `n × n` matrix did not converge.
    NoConvergence {
        /// The matrix.
        what: &'static str,
        /// Its order.
        n: usize,
    },
}

impl fmt::Display for LinalgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinalgError::NonFinite { what } => write!(
                f,
                "the {what} holds a non-finite value (input values too large for f32 products)"
            ),
            LinalgError::NoConvergence { what, n } => write!(
                f,
                "the eigendecomposition of the {n}×{n} {what} did not converge"
            ),
        }
    }
}

impl std::error::Error for LinalgError {}

/// The `r` leading eigenpairs of the symmetric `g` (`r` clamped to its order): eigenvalues
/// decreasing (negative rounding clamped to 0) and the eigenvectors as the columns of an f32
/// matrix, each signed so that its largest-magnitude entry is positive (first one on ties):
/// `pca-view`'s [`top_eigen`](codec_pca_view::linalg::top_eigen), transposed to columns,
/// rounded to f32 and with the matrix named in the errors.
pub fn top_eigen(
    g: MatRef<'_, f64>,
    r: usize,
    what: &'static str,
) -> Result<(Vec<f64>, Mat<f32>), LinalgError> {
    if !all_finite(g) {
        return Err(LinalgError::NonFinite { what });
    }
    let n = g.nrows();
    let r = r.min(n);
    let (values, rows) =
        leading_eigen_rows(g, r).map_err(|_| LinalgError::NoConvergence { what, n })?;
    let out = to_f32(rows.transpose());
    if !values.iter().all(|x| x.is_finite())
        || (0..r).any(|q| out.col_as_slice(q).iter().any(|x| !x.is_finite()))
    {
        return Err(LinalgError::NoConvergence { what, n });
    }
    Ok((values, out))
}

/// The thin Q (`m × min(m, n)`, orthonormal columns) of the QR factorization of `y` (f64
/// Householder QR): an orthonormal basis of the column space of `y`, completed arbitrarily
/// but deterministically where `y` is rank deficient (`pca-view`'s
/// [`orthonormalize`] of `y` in f64, rounded to f32).
pub fn orthonormal_columns(y: MatRef<'_, f32>, par: Par) -> Mat<f32> {
    to_f32(orthonormalize(to_f64(y).as_ref(), par).as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_and_qr_recover_known_bases() {
        let mut g = Mat::<f64>::zeros(3, 3);
        g[(0, 0)] = 1.0;
        g[(1, 1)] = 5.0;
        g[(2, 2)] = 3.0;
        let (vals, u) = top_eigen(g.as_ref(), 2, "test").unwrap();
        assert!((vals[0] - 5.0).abs() < 1e-12 && (vals[1] - 3.0).abs() < 1e-12);
        assert!((u[(1, 0)] - 1.0).abs() < 1e-6 && (u[(2, 1)] - 1.0).abs() < 1e-6);
        g[(0, 1)] = f64::NAN;
        assert!(top_eigen(g.as_ref(), 2, "test").is_err());
        let y = Mat::<f32>::from_fn(5, 2, |i, j| {
            (i + 2 * j) as f32 + if i == j { 1.0 } else { 0.0 }
        });
        let q = orthonormal_columns(y.as_ref(), Par::Seq);
        for a in 0..2 {
            for b in 0..2 {
                let dot: f32 = (0..5).map(|i| q[(i, a)] * q[(i, b)]).sum();
                assert!((dot - f32::from(u8::from(a == b))).abs() < 1e-6);
            }
        }
    }
}
