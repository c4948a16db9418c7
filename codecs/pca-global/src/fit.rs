//! The streamed randomized PCA (Halko, Martinsson and Tropp 2011) of the
//! `texels × (views · lights · 3)` ABRDF matrix, one view block at a time.
//!
//! The full matrix is never formed: every pass rebuilds the centered view block
//! `X_v` (`texels × lights·3`, f32) and multiplies it with the part of a small matrix that
//! belongs to view v. Passes: mean, `Y = X Ω`, `2 q` power iterations, `B = Qᵀ X`, weights;
//! `4 + 2 q` in all. With a weighted mask each EM round adds `4 + 2 q` passes (the mean of the
//! completed matrix, then the same SVD and weights, undefined entries imputed by the previous
//! reconstruction). Views are processed in fixed batches of [`BATCH`] in parallel and summed in
//! view order, so the result is deterministic for a seed whatever the number of threads.

use btf_codec::EncodeInput;
use btf_core::rng::SplitMix64;
use codec_pca_view::MaskMode;
use codec_pca_view::linalg::{
    LinalgError, center_rows, centered_view_rows, fix_signs, orthonormalize, row_mean, thin_svd_u,
    to_f32, view_mean,
};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use rayon::prelude::*;

/// Views multiplied in parallel per batch (bounds memory to BATCH view blocks).
pub const BATCH: usize = 4;

/// A fitted global PCA.
#[derive(Debug, Clone)]
pub struct GlobalModel {
    /// Mean ABRDF (`views · lights · 3`).
    pub mean: Vec<f32>,
    /// Components as rows (`k × views · lights · 3`), orthonormal.
    pub basis: Mat<f32>,
    /// Weights (`texels × k`).
    pub weights: Mat<f32>,
    /// Leading singular values of the centered matrix (estimates), decreasing.
    pub singular_values: Vec<f64>,
}

/// Settings of [`fit`].
#[derive(Debug, Clone, Copy)]
pub struct FitSettings {
    /// Components wanted (clamped to `min(texels, columns)`).
    pub components: usize,
    /// Oversampling p.
    pub oversampling: usize,
    /// Power iterations q.
    pub power_iterations: usize,
    /// Mask treatment.
    pub mask: MaskMode,
    /// EM rounds after the first fit (weighted mode with a mask only): undefined entries are
    /// re-imputed by the current reconstruction and the PCA is refitted.
    pub em_iterations: usize,
    /// Seed of the Gaussian test matrix.
    pub seed: u64,
}

/// Maps `f` over the views in batches of [`BATCH`] (in parallel inside a batch) and hands the
/// results to `consume` in view order.
fn for_views<T: Send>(
    views: usize,
    f: impl Fn(usize) -> T + Sync,
    mut consume: impl FnMut(usize, T),
) {
    let mut start = 0;
    while start < views {
        let end = (start + BATCH).min(views);
        let out: Vec<T> = (start..end).into_par_iter().map(&f).collect();
        for (i, t) in out.into_iter().enumerate() {
            consume(start + i, t);
        }
        start = end;
    }
}

fn add_into(acc: &mut Mat<f64>, part: &Mat<f32>) {
    for j in 0..acc.ncols() {
        let (a, p) = (acc.col_as_slice_mut(j), part.col_as_slice(j));
        for (a, &p) in a.iter_mut().zip(p) {
            *a += f64::from(p);
        }
    }
}

/// Fits the global PCA of `input` (see the module docs). A range sketch that is not finite or
/// whose SVD fails is an error.
pub fn fit(input: &EncodeInput<'_>, st: FitSettings) -> Result<GlobalModel, LinalgError> {
    let s = input.shape();
    let (views, n, d) = (s.views, s.slice_texels(), 3 * s.lights);
    let cols = views * d;
    let k = st.components.min(n).min(cols).max(1);
    let l = (st.components + st.oversampling).min(n).min(cols).max(k);
    let weighted = input.mask.is_some() && st.mask == MaskMode::Weighted;
    let keep = |v: usize, t: usize| !weighted || input.defined(v, t / s.cols, t % s.cols);

    // Pass 1: the mean of every column over the texels that count.
    let mut means: Vec<Vec<f64>> = Vec::with_capacity(views);
    for_views(
        views,
        |v| view_mean(input, v, |t| keep(v, t)),
        |_, m| means.push(m),
    );
    // The current model, used to impute undefined entries in EM iterations (None: the mean).
    let mut model: Option<(Mat<f32>, Mat<f32>)> = None;
    // The mean the imputed entries of `model` are relative to.
    let mut model_means = means.clone();
    let mut singular_values = Vec::new();
    let mut rng = SplitMix64::new(st.seed);
    let mut omega = Mat::<f32>::zeros(cols, l);
    for j in 0..l {
        for i in 0..cols {
            omega[(i, j)] = rng.normal() as f32;
        }
    }
    for round in 0..=st.em_iterations {
        let last = round == st.em_iterations;
        let imputed = model.as_ref();
        let block_with = |v: usize, means: &[Vec<f64>]| -> Vec<f32> {
            let mut x = centered_view_rows(input, v, &means[v], |t| keep(v, t));
            if let Some((w, b)) = imputed {
                let bv = b.as_ref().subcols(v * d, d);
                for (t, row) in x.chunks_exact_mut(d).enumerate() {
                    if !keep(v, t) {
                        for (j, o) in row.iter_mut().enumerate() {
                            let wb: f32 = (0..w.ncols()).map(|q| w[(t, q)] * bv[(q, j)]).sum();
                            *o = (model_means[v][j] - means[v][j]) as f32 + wb;
                        }
                    }
                }
            }
            x
        };
        if imputed.is_some() {
            // EM: the mean of the completed matrix.
            let mut shifted = Vec::with_capacity(views);
            for_views(
                views,
                |v| row_mean(&block_with(v, &means), d, |_| true),
                |v, shift| {
                    shifted.push(
                        means[v]
                            .iter()
                            .zip(&shift)
                            .map(|(m, s)| m + s)
                            .collect::<Vec<f64>>(),
                    );
                },
            );
            means = shifted;
        }
        let means_now = &means;
        let block = |v: usize| block_with(v, means_now);
        // Y = X Ω with a Gaussian Ω (cols × l), seeded.
        let times = |rhs: &Mat<f32>, zero_undefined: bool| -> Mat<f64> {
            let mut y = Mat::<f64>::zeros(n, rhs.ncols());
            for_views(
                views,
                |v| {
                    let mut x = block(v);
                    if zero_undefined {
                        center_rows(&mut x, &vec![0.0; d], |t| keep(v, t));
                    }
                    let mut p = Mat::<f32>::zeros(n, rhs.ncols());
                    let xm = MatRef::from_row_major_slice(&x, n, d);
                    matmul(
                        p.as_mut(),
                        Accum::Replace,
                        xm,
                        rhs.as_ref().subrows(v * d, d),
                        1.0f32,
                        Par::Seq,
                    );
                    p
                },
                |_, p| add_into(&mut y, &p),
            );
            y
        };
        let transpose_times = |q: &Mat<f32>| -> Mat<f64> {
            let mut z = Mat::<f64>::zeros(cols, q.ncols());
            for_views(
                views,
                |v| {
                    let x = block(v);
                    let mut p = Mat::<f32>::zeros(d, q.ncols());
                    let xm = MatRef::from_row_major_slice(&x, n, d);
                    matmul(
                        p.as_mut(),
                        Accum::Replace,
                        xm.transpose(),
                        q.as_ref(),
                        1.0f32,
                        Par::Seq,
                    );
                    p
                },
                |v, p| {
                    for j in 0..p.ncols() {
                        for i in 0..d {
                            z[(v * d + i, j)] = f64::from(p[(i, j)]);
                        }
                    }
                },
            );
            z
        };

        // The small factorizations run sequentially: the products around them are already
        // parallel over views.
        let orth = |y: Mat<f64>| to_f32(orthonormalize(y.as_ref(), Par::Seq).as_ref());
        let mut q = orth(times(&omega, false));
        for _ in 0..st.power_iterations {
            let z = orth(transpose_times(&q));
            q = orth(times(&z, false));
        }
        // B = Qᵀ X (l × cols) = (Xᵀ Q)ᵀ; its right singular vectors are the components.
        let bt = transpose_times(&q); // cols × l
        let (mut basis, sv) = right_singular_vectors(bt.as_ref(), k)?;
        singular_values = sv;
        fix_signs(&mut basis);
        let basis = to_f32(basis.as_ref());

        // Weights: projection, or per-texel least squares over the defined views (the
        // right-hand side then sums over defined rows only).
        let w = times(&basis.transpose().to_owned(), weighted);
        let weights = if weighted {
            masked_least_squares(input, &basis, w, views, d, n)
        } else {
            to_f32(w.as_ref())
        };
        model = Some((weights, basis));
        model_means = means.clone();
        if last || !weighted {
            break;
        }
    }
    let (weights, basis) = model.expect("at least one round");
    Ok(GlobalModel {
        mean: means.iter().flatten().map(|&m| m as f32).collect(),
        basis,
        weights,
        singular_values,
    })
}

/// The `k` leading right singular vectors of `B = btᵀ` as rows (`k × cols`) and the singular
/// values. `bt` is `cols × l`, so these are its left singular vectors (thin SVD, sequential).
fn right_singular_vectors(
    bt: MatRef<'_, f64>,
    k: usize,
) -> Result<(Mat<f64>, Vec<f64>), LinalgError> {
    let cols = bt.nrows();
    let (u, sv) = thin_svd_u(bt, Par::Seq)?;
    let basis = Mat::<f64>::from_fn(k, cols, |q, j| u[(j, q)]);
    if (0..k).any(|q| (0..cols).any(|j| !basis[(q, j)].is_finite())) {
        return Err(LinalgError::NoConvergence {
            what: "SVD",
            rows: cols,
            cols: bt.ncols(),
        });
    }
    Ok((basis, sv[..k].to_vec()))
}

/// Per texel with undefined views: solves `(Σ_{v defined} B_v B_vᵀ + λ I) w = rhs`, where `rhs`
/// (the projection with undefined rows zero) already sums over defined views only. λ = 1e-6.
fn masked_least_squares(
    input: &EncodeInput<'_>,
    basis: &Mat<f32>,
    rhs: Mat<f64>,
    views: usize,
    d: usize,
    n: usize,
) -> Mat<f32> {
    let s = input.shape();
    let k = basis.nrows();
    // Gram of each view's slice of the basis (k × k).
    let grams: Vec<Vec<f64>> = (0..views)
        .into_par_iter()
        .map(|v| {
            let mut g = vec![0.0f64; k * k];
            for a in 0..k {
                for b in 0..=a {
                    let mut sum = 0.0f64;
                    for j in v * d..(v + 1) * d {
                        sum += f64::from(basis[(a, j)]) * f64::from(basis[(b, j)]);
                    }
                    g[a * k + b] = sum;
                    g[b * k + a] = sum;
                }
            }
            g
        })
        .collect();
    let rows: Vec<Vec<f32>> = (0..n)
        .into_par_iter()
        .map(|t| {
            let r: Vec<f64> = (0..k).map(|q| rhs[(t, q)]).collect();
            let defined: Vec<usize> = (0..views)
                .filter(|&v| input.defined(v, t / s.cols, t % s.cols))
                .collect();
            if defined.len() == views {
                return r.iter().map(|&x| x as f32).collect();
            }
            let mut g = vec![0.0f64; k * k];
            for &v in &defined {
                for (a, b) in g.iter_mut().zip(&grams[v]) {
                    *a += b;
                }
            }
            for q in 0..k {
                g[q * k + q] += 1e-6;
            }
            solve_spd(&mut g, r, k)
                .into_iter()
                .map(|x| x as f32)
                .collect()
        })
        .collect();
    Mat::<f32>::from_fn(n, k, |t, q| rows[t][q])
}

/// Solves `g x = b` for a symmetric positive definite `k × k` row-major `g` (Cholesky, in
/// place); returns zeros if a pivot is not positive.
fn solve_spd(g: &mut [f64], mut b: Vec<f64>, k: usize) -> Vec<f64> {
    for j in 0..k {
        let mut diag = g[j * k + j];
        for p in 0..j {
            diag -= g[j * k + p] * g[j * k + p];
        }
        if diag.is_nan() || diag <= 0.0 {
            return vec![0.0; k];
        }
        let diag = diag.sqrt();
        g[j * k + j] = diag;
        for i in j + 1..k {
            let mut x = g[i * k + j];
            for p in 0..j {
                x -= g[i * k + p] * g[j * k + p];
            }
            g[i * k + j] = x / diag;
        }
    }
    for i in 0..k {
        let mut x = b[i];
        for p in 0..i {
            x -= g[i * k + p] * b[p];
        }
        b[i] = x / g[i * k + i];
    }
    for i in (0..k).rev() {
        let mut x = b[i];
        for p in i + 1..k {
            x -= g[p * k + i] * b[p];
        }
        b[i] = x / g[i * k + i];
    }
    if b.iter().all(|x| x.is_finite()) {
        b
    } else {
        vec![0.0; k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_known_system() {
        // [[4, 2], [2, 3]] x = [2, 1] → x = [0.5, 0].
        let mut g = vec![4.0, 2.0, 2.0, 3.0];
        let x = solve_spd(&mut g, vec![2.0, 1.0], 2);
        assert!((x[0] - 0.5).abs() < 1e-12 && x[1].abs() < 1e-12);
        let mut bad = vec![0.0, 0.0, 0.0, 0.0];
        assert_eq!(solve_spd(&mut bad, vec![1.0, 1.0], 2), vec![0.0, 0.0]);
    }
}
