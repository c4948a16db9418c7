//! PCA numerics shared by `pca-view` with `pca-global`, `lpca` and `tucker` (the codecs that
//! depend on `codec-pca-view`, the only codec-to-codec dependency of the workspace): view
//! matrices, a blocked f32 Gram accumulated in f64, top-k symmetric eigen,
//! orthonormalization, the projection and the scatter back into the DESIGN §3 view layout.
//!
//! Precision policy: the big products (Gram, projections, reconstruction) run in f32 through
//! faer's matmul; every small dense factorization (eigen, QR, SVD) runs in f64. The Gram is
//! summed over blocks of [`GRAM_BLOCK`] rows in f32 and the blocks are added in f64, so its
//! rounding grows with `sqrt(GRAM_BLOCK)` rather than with the number of texels.

use btf_codec::{CodecError, EncodeInput};
use btf_core::Storage;
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::{Accum, Conj, Mat, MatRef, Par};

/// Rows per block of [`gram`].
pub const GRAM_BLOCK: usize = 4096;

/// Rearranges one view in DESIGN §3 order (`lights · texels · 3`) into the row-major matrix
/// `texels × (lights · 3)` (row = one texel's colours under every light, column `3 l + ch`).
pub fn view_rows(view: &[f32], lights: usize, texels: usize) -> Vec<f32> {
    let d = 3 * lights;
    let mut x = vec![0.0f32; texels * d];
    for l in 0..lights {
        let src = &view[3 * l * texels..3 * (l + 1) * texels];
        for (row, s) in x.chunks_exact_mut(d).zip(src.chunks_exact(3)) {
            row[3 * l..3 * l + 3].copy_from_slice(s);
        }
    }
    x
}

/// Texels per block of [`centered_view_rows`] (keeps the written rows in cache).
const TRANSPOSE_BLOCK: usize = 64;

/// [`view_rows`] of view `v` of `input` read straight from its storage, centered by `mean`
/// (`lights · 3`), in one blocked pass: rows where `keep` fails are zero, non-finite values
/// (possible only at undefined texels) become `0 − mean`.
pub fn centered_view_rows(
    input: &EncodeInput<'_>,
    v: usize,
    mean: &[f64],
    keep: impl Fn(usize) -> bool,
) -> Vec<f32> {
    let s = input.shape();
    let (n, lights) = (s.slice_texels(), s.lights);
    let d = 3 * lights;
    let m: Vec<f32> = mean.iter().map(|&x| x as f32).collect();
    let mut x = vec![0.0f32; n * d];
    let base = v * d * n;
    let kept: Vec<bool> = (0..n).map(&keep).collect();
    match input.values.storage() {
        Storage::F32(data) => fill_rows(&mut x, &data[base..base + n * d], &m, &kept, |s, f| f(s)),
        // Converted a block at a time in bulk (F16C): the per-value `to_f32` dispatches on the
        // CPU at every call.
        Storage::F16(data) => fill_rows(&mut x, &data[base..base + n * d], &m, &kept, |s, f| {
            let mut tmp = [0.0f32; 3 * TRANSPOSE_BLOCK];
            let tmp = &mut tmp[..s.len()];
            btf_core::f16_to_f32(s, tmp);
            f(tmp)
        }),
    }
    x
}

/// The blocked transposition of [`centered_view_rows`], generic over the stored number type:
/// `with_f32(block, f)` calls `f` with the block's values as f32.
fn fill_rows<T: Copy>(
    x: &mut [f32],
    view: &[T],
    m: &[f32],
    kept: &[bool],
    with_f32: impl Fn(&[T], &mut dyn FnMut(&[f32])),
) {
    let (n, d) = (kept.len(), m.len());
    let lights = d / 3;
    for t0 in (0..n).step_by(TRANSPOSE_BLOCK) {
        let t1 = (t0 + TRANSPOSE_BLOCK).min(n);
        for l in 0..lights {
            let ml = &m[3 * l..3 * l + 3];
            with_f32(&view[3 * l * n + 3 * t0..3 * l * n + 3 * t1], &mut |src| {
                for (i, s) in src.chunks_exact(3).enumerate() {
                    let t = t0 + i;
                    if !kept[t] {
                        continue;
                    }
                    let row = &mut x[t * d + 3 * l..t * d + 3 * l + 3];
                    for ch in 0..3 {
                        row[ch] = if s[ch].is_finite() { s[ch] } else { 0.0 } - ml[ch];
                    }
                }
            });
        }
    }
}

/// The mean row (`lights · 3`, f64) of view `v` of `input` over the texels where `keep` holds
/// (all-zero when none does), read straight from its storage; non-finite values count as 0.
pub fn view_mean(input: &EncodeInput<'_>, v: usize, keep: impl Fn(usize) -> bool) -> Vec<f64> {
    let s = input.shape();
    let (n, lights) = (s.slice_texels(), s.lights);
    let kept: Vec<usize> = (0..n).filter(|&t| keep(t)).collect();
    let mut mean = vec![0.0f64; 3 * lights];
    if kept.is_empty() {
        return mean;
    }
    let base = v * 3 * lights * n;
    // One light's row at a time, as f32 (converted in bulk for f16 storage).
    let mut row = vec![0.0f32; 3 * n];
    for l in 0..lights {
        input.values.read_f32(base + 3 * l * n, &mut row);
        let mut acc = [0.0f64; 3];
        for &t in &kept {
            for (ch, a) in acc.iter_mut().enumerate() {
                let y = row[3 * t + ch];
                if y.is_finite() {
                    *a += f64::from(y);
                }
            }
        }
        for ch in 0..3 {
            mean[3 * l + ch] = acc[ch] / kept.len() as f64;
        }
    }
    mean
}

/// Mean of the rows of the row-major `rows × d` matrix `x` over the rows where `keep` holds
/// (all-zero when no row is kept), in f64.
pub fn row_mean(x: &[f32], d: usize, keep: impl Fn(usize) -> bool) -> Vec<f64> {
    // f32 partial sums over blocks of rows (vectorized across columns), added in f64.
    const BLOCK: usize = 256;
    let mut sum = vec![0.0f64; d];
    let mut part = vec![0.0f32; d];
    let mut n = 0usize;
    for (b, rows) in x.chunks(BLOCK * d.max(1)).enumerate() {
        part.fill(0.0);
        for (i, row) in rows.chunks_exact(d).enumerate() {
            if keep(b * BLOCK + i) {
                n += 1;
                for (s, &v) in part.iter_mut().zip(row) {
                    *s += v;
                }
            }
        }
        for (s, &p) in sum.iter_mut().zip(&part) {
            *s += f64::from(p);
        }
    }
    if n > 0 {
        for s in &mut sum {
            *s /= n as f64;
        }
    }
    sum
}

/// Subtracts `mean` (rounded to f32) from every kept row of the row-major matrix `x` and
/// zeroes the other rows.
pub fn center_rows(x: &mut [f32], mean: &[f64], keep: impl Fn(usize) -> bool) {
    let d = mean.len();
    let m: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
    for (t, row) in x.chunks_exact_mut(d).enumerate() {
        if keep(t) {
            for (v, &m) in row.iter_mut().zip(&m) {
                *v -= m;
            }
        } else {
            row.fill(0.0);
        }
    }
}

/// Column bands of the Gram's lower-triangle blocking (4 bands: 10 of 16 block products; 3 and 6 bands measured slower).
const GRAM_SPLIT: usize = 4;

/// `xᵀ x` (`d × d`, f64) of the row-major `rows × d` matrix `x`: f32 products over blocks of
/// [`GRAM_BLOCK`] rows, summed in f64 (lower triangle), then symmetrized. Only the lower
/// triangle's column-band blocks are multiplied (full gemms on `GRAM_SPLIT` bands; faer's
/// full gemm measured 3× faster here than its triangular product).
pub fn gram(x: &[f32], d: usize, par: Par) -> Mat<f64> {
    let rows = x.len() / d.max(1);
    let blocks: Vec<usize> = (0..rows).step_by(GRAM_BLOCK).collect();
    let block_gram = |start: usize| {
        let len = GRAM_BLOCK.min(rows - start);
        let b = MatRef::from_row_major_slice(&x[start * d..(start + len) * d], len, d);
        let mut part = Mat::<f32>::zeros(d, d);
        // Only the lower triangle is used: split the columns into GRAM_SPLIT bands and compute
        // the band pairs (bi >= bj) only, c(c+1)/2 of the c² products of a full X_bᵀ X_b.
        let bands: Vec<(usize, usize)> = (0..GRAM_SPLIT)
            .map(|k| (k * d / GRAM_SPLIT, (k + 1) * d / GRAM_SPLIT))
            .filter(|(a, b)| b > a)
            .collect();
        for (bi, &(r0, r1)) in bands.iter().enumerate() {
            for &(c0, c1) in &bands[..=bi] {
                matmul(
                    part.as_mut().submatrix_mut(r0, c0, r1 - r0, c1 - c0),
                    Accum::Replace,
                    b.subcols(r0, r1 - r0).transpose(),
                    b.subcols(c0, c1 - c0),
                    1.0f32,
                    Par::Seq,
                );
            }
        }
        part
    };
    // With parallelism, blocks run on separate threads (each product sequential); the parts
    // are summed in block order either way, so the result does not depend on the thread count.
    let parts: Vec<Mat<f32>> = match par {
        Par::Seq => blocks.iter().map(|&s| block_gram(s)).collect(),
        _ => {
            use rayon::prelude::*;
            blocks.par_iter().map(|&s| block_gram(s)).collect()
        }
    };
    let mut g = Mat::<f64>::zeros(d, d);
    for part in &parts {
        for j in 0..d {
            for i in j..d {
                g[(i, j)] += f64::from(part[(i, j)]);
            }
        }
    }
    for j in 0..d {
        for i in j + 1..d {
            g[(j, i)] = g[(i, j)];
        }
    }
    g
}

/// Why a dense factorization of the PCA failed (the codecs report it as a
/// [`CodecError::Backend`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    /// The matrix to factor holds a non-finite value (f32 products overflowed: input values
    /// beyond about 1e17).
    #[error("the {what} holds a non-finite value (input values too large for f32 products)")]
    NonFinite {
        /// The matrix.
        what: &'static str,
    },
    /// faer's eigendecomposition or SVD did not converge.
    #[error("the {what} of a {rows}×{cols} matrix did not converge")]
    NoConvergence {
        /// "eigendecomposition" or "SVD".
        what: &'static str,
        /// Rows of the matrix.
        rows: usize,
        /// Columns of the matrix.
        cols: usize,
    },
}

impl LinalgError {
    fn no_convergence(what: &'static str, rows: usize, cols: usize) -> Self {
        LinalgError::NoConvergence { what, rows, cols }
    }

    /// The error as codec `codec`'s [`CodecError::Backend`] (this error as its source).
    pub fn into_codec_error(self, codec: &str) -> CodecError {
        CodecError::backend(codec, "fitting the PCA basis", self)
    }
}

/// Whether every entry of `m` is finite.
pub fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}

/// The eigendecomposition `g = U diag(s) Uᵀ` of the symmetric matrix `g` (lower triangle
/// read), eigenvalues in nondecreasing order, with faer's parallelism `par`.
pub fn self_adjoint_eigen(
    g: MatRef<'_, f64>,
    par: Par,
) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    use faer::linalg::evd::{self, ComputeEigenvectors};
    let n = g.nrows();
    assert_eq!(n, g.ncols(), "self_adjoint_eigen of a non-square matrix");
    if !all_finite(g) {
        return Err(LinalgError::NonFinite {
            what: "Gram matrix",
        });
    }
    let mut u = Mat::<f64>::zeros(n, n);
    let mut s = Diag::<f64>::zeros(n);
    let scratch =
        evd::self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, par, Default::default());
    evd::self_adjoint_evd(
        g,
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .map_err(|_| LinalgError::no_convergence("eigendecomposition", n, n))?;
    Ok((diagonal(&s), u))
}

/// The entries of a diagonal matrix, in order.
fn diagonal(s: &Diag<f64>) -> Vec<f64> {
    let s = s.column_vector();
    (0..s.nrows()).map(|i| s[i]).collect()
}

/// The thin SVD `a = U diag(s) Vᵀ` (`U`: `m × min(m, n)`), singular values nonincreasing,
/// with faer's parallelism `par`. Returns `(U, s)`.
pub fn thin_svd_u(a: MatRef<'_, f64>, par: Par) -> Result<(Mat<f64>, Vec<f64>), LinalgError> {
    use faer::linalg::svd::{self, ComputeSvdVectors};
    let (m, n) = a.shape();
    if !all_finite(a) {
        return Err(LinalgError::NonFinite {
            what: "range sketch",
        });
    }
    let size = m.min(n);
    let mut u = Mat::<f64>::zeros(m, size);
    let mut v = Mat::<f64>::zeros(n, size);
    let mut s = Diag::<f64>::zeros(size);
    let scratch = svd::svd_scratch::<f64>(
        m,
        n,
        ComputeSvdVectors::Thin,
        ComputeSvdVectors::Thin,
        par,
        Default::default(),
    );
    svd::svd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Some(v.as_mut()),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .map_err(|_| LinalgError::no_convergence("SVD", m, n))?;
    Ok((u, diagonal(&s)))
}

/// The `k` leading eigenpairs of the symmetric matrix `g`: eigenvalues in decreasing order and
/// the eigenvectors as the rows of a `k × d` matrix, each with its largest-magnitude entry
/// positive (a deterministic sign). Eigenvectors of (numerically) zero eigenvalues are an
/// orthonormal completion. A non-finite `g` or a failed decomposition is an error. The
/// decomposition is sequential (`Par::Seq`): these matrices are small and the codecs call this
/// inside their own rayon tasks.
pub fn top_eigen(g: &Mat<f64>, k: usize) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    let d = g.nrows();
    let (values, basis) = leading_eigen_rows(g.as_ref(), k.min(d))?;
    if !all_finite(basis.as_ref()) {
        return Err(LinalgError::NoConvergence {
            what: "eigendecomposition",
            rows: d,
            cols: d,
        });
    }
    Ok((values, basis))
}

/// The `r` (at most its order `n`) leading eigenpairs of the symmetric `g`, sequentially: the
/// eigenvalues decreasing (negative rounding clamped to 0) and the eigenvectors as the rows of
/// an `r × n` matrix, signed by [`fix_signs`]. The eigen step of [`top_eigen`] and of `lpca`'s
/// and `tucker`'s own eigen functions.
pub fn leading_eigen_rows(
    g: MatRef<'_, f64>,
    r: usize,
) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    let n = g.nrows();
    let (s, u) = self_adjoint_eigen(g, Par::Seq)?;
    // faer orders eigenvalues increasing; row q is the q-th largest pair's vector.
    let values: Vec<f64> = (0..r).map(|q| s[n - 1 - q].max(0.0)).collect();
    let mut rows = Mat::<f64>::from_fn(r, n, |q, i| u[(i, n - 1 - q)]);
    fix_signs(&mut rows);
    Ok((values, rows))
}

/// Flips each row of `m` so that its largest-magnitude entry is positive.
pub fn fix_signs(m: &mut Mat<f64>) {
    for q in 0..m.nrows() {
        let mut best = 0.0f64;
        for j in 0..m.ncols() {
            if m[(q, j)].abs() > best.abs() {
                best = m[(q, j)];
            }
        }
        if best < 0.0 {
            for j in 0..m.ncols() {
                m[(q, j)] = -m[(q, j)];
            }
        }
    }
}

/// An orthonormal basis (thin Q of a Householder QR) of the columns of `y` (`n × l`, `l ≤ n`),
/// with faer's parallelism `par`.
pub fn orthonormalize(y: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    use faer::linalg::householder;
    use faer::linalg::qr::no_pivoting::factor;
    let (m, n) = y.shape();
    let size = m.min(n);
    let block = factor::recommended_block_size::<f64>(m, n);
    let mut qr = y.to_owned();
    let mut coeff = Mat::<f64>::zeros(block, size);
    factor::qr_in_place(
        qr.as_mut(),
        coeff.as_mut(),
        par,
        MemStack::new(&mut MemBuffer::new(factor::qr_in_place_scratch::<f64>(
            m,
            n,
            block,
            par,
            Default::default(),
        ))),
        Default::default(),
    );
    // Q's Householder basis is the strictly lower part of `qr` (faer reads only that part).
    let mut q = Mat::<f64>::identity(m, size);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        qr.as_ref().subcols(0, size),
        coeff.as_ref(),
        Conj::No,
        q.as_mut(),
        par,
        MemStack::new(&mut MemBuffer::new(
            householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
                m, block, size,
            ),
        )),
    );
    q
}

/// Converts to f32.
pub fn to_f32(m: MatRef<'_, f64>) -> Mat<f32> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] as f32)
}

/// Converts to f64.
pub fn to_f64(m: MatRef<'_, f32>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| f64::from(m[(i, j)]))
}

/// The weights `x · basisᵀ` (`rows × k`, f32) of the row-major centered `rows × d` matrix `x`
/// on the `k × d` basis.
pub fn project(x: &[f32], d: usize, basis: MatRef<'_, f32>, par: Par) -> Mat<f32> {
    let rows = x.len() / d.max(1);
    let xm = MatRef::from_row_major_slice(x, rows, d);
    let mut w = Mat::<f32>::zeros(rows, basis.nrows());
    matmul(
        w.as_mut(),
        Accum::Replace,
        xm,
        basis.transpose(),
        1.0f32,
        par,
    );
    w
}

/// Texels per block of [`reconstruct_view`].
const RECONSTRUCT_BLOCK: usize = 512;

/// Writes `mean + weights · basis` (`texels × (lights · 3)`) into `out` in DESIGN §3 view order
/// (`lights · texels · 3`); `scratch` is reused between calls.
pub fn reconstruct_view(
    mean: &[f32],
    weights: MatRef<'_, f32>,
    basis: MatRef<'_, f32>,
    out: &mut [f32],
    scratch: &mut Vec<f32>,
) {
    let (n, d) = (weights.nrows(), basis.ncols());
    let lights = d / 3;
    // Blocks of texels, so the row-major product stays in cache while it is scattered.
    let block = RECONSTRUCT_BLOCK.min(n).max(1);
    scratch.clear();
    scratch.resize(block * d, 0.0);
    for t0 in (0..n).step_by(block) {
        let len = block.min(n - t0);
        let part = &mut scratch[..len * d];
        let r = faer::MatMut::from_row_major_slice_mut(part, len, d);
        matmul(
            r,
            Accum::Replace,
            weights.subrows(t0, len),
            basis,
            1.0f32,
            Par::Seq,
        );
        for l in 0..lights {
            let m = &mean[3 * l..3 * l + 3];
            let dst = &mut out[3 * (l * n + t0)..3 * (l * n + t0 + len)];
            for (o, row) in dst
                .chunks_exact_mut(3)
                .zip(scratch[..len * d].chunks_exact(d))
            {
                let s = &row[3 * l..3 * l + 3];
                o[0] = s[0] + m[0];
                o[1] = s[1] + m[1];
                o[2] = s[2] + m[2];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_matches_a_direct_sum_and_eigen_recovers_a_known_spectrum() {
        // x = rows of a 3-column matrix with orthogonal columns scaled 3, 2, 1.
        let rows = 5000; // spans two Gram blocks
        let mut x = vec![0.0f32; rows * 3];
        for t in 0..rows {
            let s = if t % 2 == 0 { 1.0 } else { -1.0 };
            let u = if (t / 2) % 2 == 0 { 1.0 } else { -1.0 };
            x[3 * t] = 3.0 * s;
            x[3 * t + 1] = 2.0 * u;
            x[3 * t + 2] = 1.0 * s * u;
        }
        let g = gram(&x, 3, Par::Seq);
        let n = rows as f64;
        assert!((g[(0, 0)] - 9.0 * n).abs() < 1e-6 * n);
        assert!((g[(1, 1)] - 4.0 * n).abs() < 1e-6 * n);
        assert!(g[(0, 1)].abs() < 1e-6 * n && g[(1, 0)] == g[(0, 1)]);
        let (vals, basis) = top_eigen(&g, 2).unwrap();
        assert!((vals[0] / n - 9.0).abs() < 1e-9 && (vals[1] / n - 4.0).abs() < 1e-9);
        assert!((basis[(0, 0)] - 1.0).abs() < 1e-12 && (basis[(1, 1)] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_non_finite_gram_is_an_error_not_a_basis() {
        let mut g = Mat::<f64>::identity(4, 4);
        assert!(top_eigen(&g, 2).is_ok());
        g[(2, 1)] = f64::INFINITY;
        assert_eq!(
            top_eigen(&g, 2).unwrap_err(),
            LinalgError::NonFinite {
                what: "Gram matrix"
            }
        );
        g[(2, 1)] = f64::NAN;
        assert!(top_eigen(&g, 2).is_err());
        let e = thin_svd_u(g.as_ref(), Par::Seq).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }

    #[test]
    fn explicit_par_factorizations_match_faer_s_defaults() {
        // The Par::Seq wrappers against faer's high-level API (global parallelism untouched:
        // its default is rayon, so this compares results, not bits).
        let a = Mat::<f64>::from_fn(9, 4, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * j as f64
        });
        let q = orthonormalize(a.as_ref(), Par::Seq);
        let want = a.qr().compute_thin_Q();
        let (u, s) = thin_svd_u(a.as_ref(), Par::Seq).unwrap();
        let svd = a.thin_svd().unwrap();
        let g = a.transpose() * &a;
        let (vals, vecs) = self_adjoint_eigen(g.as_ref(), Par::Seq).unwrap();
        let evd = g.self_adjoint_eigen(faer::Side::Lower).unwrap();
        for j in 0..4 {
            assert!((s[j] - svd.S().column_vector()[j]).abs() < 1e-12 * s[0]);
            assert!((vals[j] - evd.S().column_vector()[j]).abs() < 1e-9 * vals[3]);
            for i in 0..9 {
                assert!((q[(i, j)] - want[(i, j)]).abs() < 1e-12);
                assert!((u[(i, j)].abs() - svd.U()[(i, j)].abs()).abs() < 1e-9);
            }
            for i in 0..4 {
                assert!((vecs[(i, j)].abs() - evd.U()[(i, j)].abs()).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn centered_view_rows_matches_view_rows_then_center() {
        let f = btf_codec::fixtures::smooth(btf_core::BtfShape::new(2, 3, 9, 10).unwrap());
        let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
        let mean: Vec<f64> = (0..9).map(|j| 0.1 * j as f64).collect();
        let keep = |t: usize| t % 7 != 3;
        let mut a = view_rows(&input.view_f32(1, None), 3, 90);
        center_rows(&mut a, &mean, keep);
        let b = centered_view_rows(&input, 1, &mean, keep);
        assert!(a.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-6));
        let h = f.values.to_f16();
        let input = EncodeInput::new(&h, &f.views, &f.lights).unwrap();
        let c = centered_view_rows(&input, 1, &mean, keep);
        assert!(a.iter().zip(&c).all(|(a, c)| (a - c).abs() < 1e-3));
    }

    #[test]
    fn reconstruct_over_several_blocks_matches_a_direct_sum() {
        let (n, k, lights) = (2 * RECONSTRUCT_BLOCK + 37, 3, 2);
        let d = 3 * lights;
        let w = Mat::<f32>::from_fn(n, k, |t, q| ((t * 7 + q * 3) % 11) as f32 - 5.0);
        let b = Mat::<f32>::from_fn(k, d, |q, j| 0.1 * (q as f32 + 1.0) * (j as f32 - 2.0));
        let mean: Vec<f32> = (0..d).map(|j| j as f32).collect();
        let mut out = vec![0.0; 3 * lights * n];
        reconstruct_view(&mean, w.as_ref(), b.as_ref(), &mut out, &mut Vec::new());
        for t in [0, RECONSTRUCT_BLOCK - 1, RECONSTRUCT_BLOCK, n - 1] {
            for j in 0..d {
                let want = mean[j] + (0..k).map(|q| w[(t, q)] * b[(q, j)]).sum::<f32>();
                let got = out[3 * ((j / 3) * n + t) + j % 3];
                assert!(
                    (want - got).abs() < 1e-4,
                    "texel {t} column {j}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn view_rows_and_reconstruct_are_inverse_layouts() {
        let (lights, texels) = (3, 4);
        let view: Vec<f32> = (0..3 * lights * texels).map(|i| i as f32).collect();
        let x = view_rows(&view, lights, texels);
        // texel 1, light 2, channel 0 sits at (2·4 + 1)·3 in the view.
        assert_eq!(x[9 + 6], view[(2 * 4 + 1) * 3]);
        let d = 3 * lights;
        let id = Mat::<f32>::from_fn(d, d, |i, j| f32::from(i == j));
        let w = MatRef::from_row_major_slice(&x, texels, d);
        let mut out = vec![0.0; view.len()];
        reconstruct_view(&vec![0.5; d], w, id.as_ref(), &mut out, &mut Vec::new());
        assert!(
            out.iter()
                .zip(&view)
                .all(|(a, b)| (a - b - 0.5).abs() < 1e-6)
        );
    }
}
