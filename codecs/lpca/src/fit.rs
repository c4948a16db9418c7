//! The encoder's fit: the reduced space (a randomized range finder over all ABRDFs, streamed
//! over views), the clustering in it ([`crate::cluster`]), then one full-space PCA per cluster
//! by a subspace iteration warm-started from the reduced-space PCA, streamed over views.
//!
//! Passes over the data (each builds every view's `texels × (lights · 3)` rows once):
//!
//! 1. sketch `Y = Σ_v X̃_v Ω_v` (`X̃_v`: view v centered by its mean, `Ω_v` Gaussian,
//!    `l = r + OVERSAMPLING` columns), `Q = orth(Y)`;
//! 2. `Z = X̃ᵀ Q`; the reduced coordinates are `Q U S` from the eigenvectors of `ZᵀZ`
//!    (the randomized SVD `X̃ ≈ Q U S Wᵀ`, first r columns);
//! 3. per cluster c, `Z_c = A_cᵀ Y_c` with `Y_c` = the texels' reduced-space PCA weights plus
//!    [`OVERSAMPLING`] Gaussian columns (centered), and the cluster means; `V_c = orth(Z_c)`;
//! 4. `P_c = A_c V_c`; Rayleigh–Ritz on `P_cᵀ P_c` gives the basis `(V_c E)ᵀ` and the
//!    weights `P_c E` (`E`: its top k eigenvectors).
//!
//! `A_c` is the cluster's rows centered by its mean. Views are processed [`BATCH`] at a time in
//! parallel and summed in view order, so the result does not depend on the thread count.

use crate::cluster::{Clustering, cluster};
use crate::linalg::{
    LinalgError, all_finite, cholesky_solve, eigen_desc, gemm_f32, gemm_f64, orthonormalize, to_f32,
};
use crate::params::MaskMode;
use btf_codec::EncodeInput;
use btf_core::Storage;
use btf_core::rng::{GOLDEN_GAMMA, SplitMix64, mix64};
use codec_pca_view::LinearModel;
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

/// Views in flight at a time (each holds its `texels × lights · 3` rows).
pub const BATCH: usize = 4;
/// Extra random directions of both range finders.
pub const OVERSAMPLING: usize = 8;
/// Ridge of the least-squares weights of partly undefined texels.
pub const RIDGE: f64 = 1e-6;
/// Texels per block of the row transposition (keeps the written rows in cache).
const TRANSPOSE_BLOCK: usize = 64;

/// What the fit is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Clusters (≤ texels).
    pub clusters: usize,
    /// Components per cluster (≤ views · lights · 3).
    pub components: usize,
    /// Treatment of undefined texels.
    pub mask: MaskMode,
    /// Reduced-space dimension (capped at what the input allows).
    pub reduced_dims: usize,
    /// Lloyd iterations.
    pub kmeans_iterations: usize,
    /// Local-PCA iterations.
    pub iterations: usize,
    /// Seed of the random matrices and of the k-means++ seeding.
    pub seed: u64,
}

/// One cluster's PCA in the full space.
#[derive(Debug, Clone)]
pub struct ClusterModel {
    /// Member texels (`row · cols + col`), increasing.
    pub members: Vec<u32>,
    /// The cluster's mean ABRDF (`views · lights · 3`), components as rows and weights
    /// (`members × k`).
    pub linear: LinearModel,
}

/// The fitted local PCA.
#[derive(Debug, Clone)]
pub struct LocalModel {
    /// Cluster of every texel.
    pub assignment: Vec<u32>,
    /// One model per cluster.
    pub clusters: Vec<ClusterModel>,
    /// The reduced-space dimension used.
    pub reduced_dims: usize,
    /// Texels that changed cluster in each local-PCA iteration.
    pub moved: Vec<usize>,
    /// Wall-clock seconds of the phases: the sketch (pass 1), the reduced coordinates
    /// (pass 2), the clustering, the full-space fit (passes 3 and 4 and the weights).
    pub seconds: [f64; 4],
}

/// Per-view definedness of the texels (all true without a mask or in fill mode).
fn defined(input: &EncodeInput<'_>, v: usize, mask: MaskMode) -> Vec<bool> {
    match (input.mask, mask) {
        (Some(m), MaskMode::Weighted) => m.view_bools(v),
        _ => vec![true; input.shape().slice_texels()],
    }
}

/// The rows of view v (`order.len() × lights · 3`, row-major) for the texels `order`, read
/// straight from the storage; non-finite values (only at undefined texels) become 0.
fn view_rows(input: &EncodeInput<'_>, v: usize, order: &[u32], x: &mut Vec<f32>) {
    let s = input.shape();
    let (n, lights) = (s.slice_texels(), s.lights);
    let d = 3 * lights;
    let base = v * d * n;
    // Every entry is written below: only grow the buffer.
    x.resize(order.len() * d, 0.0);
    let fill = |x: &mut [f32], view: &[f32]| {
        for i0 in (0..order.len()).step_by(TRANSPOSE_BLOCK) {
            let i1 = (i0 + TRANSPOSE_BLOCK).min(order.len());
            for l in 0..d / 3 {
                let src = &view[3 * l * n..3 * (l + 1) * n];
                for i in i0..i1 {
                    let t = order[i] as usize;
                    let row = &mut x[i * d + 3 * l..i * d + 3 * l + 3];
                    for ch in 0..3 {
                        let y = src[3 * t + ch];
                        row[ch] = if y.is_finite() { y } else { 0.0 };
                    }
                }
            }
        }
    };
    match input.values.storage() {
        Storage::F32(data) => fill(x, &data[base..base + n * d]),
        // The view converted in bulk (F16C) first: `order` visits the texels in cluster order,
        // and the per-value `to_f32` dispatches on the CPU at every call.
        Storage::F16(_) => fill(x, &input.values.view_f32(v)),
    }
}

/// Subtracts `mean` (rounded to f32) from the rows of defined texels and zeroes the others.
fn center(x: &mut [f32], def: &[bool], mean: &[f64]) {
    let d = mean.len();
    let m: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
    for (row, &keep) in x.chunks_exact_mut(d).zip(def) {
        if keep {
            row.iter_mut().zip(&m).for_each(|(a, b)| *a -= b);
        } else {
            row.fill(0.0);
        }
    }
}

/// Runs `f` on every view, [`BATCH`] views in parallel, and hands the results to `reduce` in
/// view order. `f` gets a row buffer of its own, reused from batch to batch (no fresh pages
/// per view).
fn over_views<T: Send>(
    views: usize,
    f: impl Fn(usize, &mut Vec<f32>) -> Result<T, LinalgError> + Sync,
    mut reduce: impl FnMut(usize, T),
) -> Result<(), LinalgError> {
    let mut buffers: Vec<Vec<f32>> = (0..BATCH.min(views)).map(|_| Vec::new()).collect();
    for start in (0..views).step_by(BATCH) {
        let end = (start + BATCH).min(views);
        let parts: Vec<T> = buffers
            .par_iter_mut()
            .zip(start..end)
            .map(|(buf, v)| f(v, buf))
            .collect::<Result<_, _>>()?;
        for (i, p) in parts.into_iter().enumerate() {
            reduce(start + i, p);
        }
    }
    Ok(())
}

/// A Gaussian `rows × cols` f32 matrix from `key` (deterministic).
fn gaussian(rows: usize, cols: usize, key: u64) -> Mat<f32> {
    let mut rng = SplitMix64::new(mix64(key));
    Mat::from_fn(rows, cols, |_, _| rng.normal() as f32)
}

fn key(seed: u64, what: u64, i: usize) -> u64 {
    seed ^ mix64(what.wrapping_mul(GOLDEN_GAMMA) ^ (i as u64 + 1))
}

/// Fits the local PCA of `input` (see the module docs).
pub fn fit(input: &EncodeInput<'_>, st: FitSettings) -> Result<LocalModel, LinalgError> {
    let mut seconds = [0.0f64; 4];
    let mut clock = std::time::Instant::now();
    let mut lap = |phase: usize| {
        seconds[phase] = clock.elapsed().as_secs_f64();
        clock = std::time::Instant::now();
    };
    let s = input.shape();
    let (n, views, d) = (s.slice_texels(), s.views, 3 * s.lights);
    let cols = views * d;
    let k = st.components.min(cols);
    let natural: Vec<u32> = (0..n as u32).collect();

    // Pass 1: view means and the sketch.
    let l = (st.reduced_dims.max(1) + OVERSAMPLING)
        .min(n)
        .min(cols)
        .max(1);
    let mut view_mean = vec![0.0f64; cols];
    let mut y = Mat::<f64>::zeros(n, l);
    over_views(
        views,
        |v, x| {
            let def = defined(input, v, st.mask);
            view_rows(input, v, &natural, x);
            let mut mean = vec![0.0f64; d];
            let count = def.iter().filter(|&&b| b).count();
            if count > 0 {
                for (row, _) in x.chunks_exact(d).zip(&def).filter(|(_, b)| **b) {
                    mean.iter_mut()
                        .zip(row)
                        .for_each(|(a, &b)| *a += f64::from(b));
                }
                mean.iter_mut().for_each(|a| *a /= count as f64);
            }
            center(x, &def, &mean);
            let omega = gaussian(d, l, key(st.seed, 1, v));
            let mut yv = Mat::<f32>::zeros(n, l);
            gemm_f32(
                yv.as_mut(),
                false,
                MatRef::from_row_major_slice(x, n, d),
                omega.as_ref(),
            );
            Ok((mean, yv))
        },
        |v, (mean, yv)| {
            view_mean[v * d..(v + 1) * d].copy_from_slice(&mean);
            for j in 0..l {
                let (dst, src) = (y.col_as_slice_mut(j), yv.col_as_slice(j));
                dst.iter_mut()
                    .zip(src)
                    .for_each(|(a, &b)| *a += f64::from(b));
            }
        },
    )?;
    if !all_finite(y.as_ref()) {
        return Err(LinalgError::NonFinite {
            what: "range sketch",
        });
    }
    // Sequential: cheap next to the passes, and the bits never depend on the thread count.
    let q = orthonormalize(y.as_ref(), Par::Seq);
    drop(y);
    let q32 = to_f32(q.as_ref());

    lap(0);

    // Pass 2: Z = X̃ᵀ Q, reduced coordinates Q U S.
    let mut z = Mat::<f64>::zeros(cols, l);
    over_views(
        views,
        |v, x| {
            view_rows(input, v, &natural, x);
            center(
                x,
                &defined(input, v, st.mask),
                &view_mean[v * d..(v + 1) * d],
            );
            let mut zv = Mat::<f32>::zeros(d, l);
            gemm_f32(
                zv.as_mut(),
                false,
                MatRef::from_row_major_slice(x, n, d).transpose(),
                q32.as_ref(),
            );
            Ok(zv)
        },
        |v, zv| {
            for j in 0..l {
                for i in 0..d {
                    z[(v * d + i, j)] = f64::from(zv[(i, j)]);
                }
            }
        },
    )?;
    drop(q32);
    let ztz = gemm_f64(z.transpose(), z.as_ref(), Par::Seq);
    drop(z);
    let (sv2, u) = eigen_desc(ztz.as_ref(), "sketch Gram matrix")?;
    let r = st.reduced_dims.max(1).min(l);
    let us = Mat::<f64>::from_fn(l, r, |i, j| u[(i, j)] * sv2[j].sqrt());
    let coords = gemm_f64(q.as_ref(), us.as_ref(), Par::Seq);
    drop(q);
    let mut reduced = vec![0.0f64; n * r];
    for j in 0..r {
        for t in 0..n {
            reduced[t * r + j] = coords[(t, j)];
        }
    }
    drop(coords);

    lap(1);

    // Clustering in the reduced space.
    let Clustering {
        assignment,
        pcas,
        moved,
    } = cluster(
        &reduced,
        r,
        st.clusters,
        k,
        st.kmeans_iterations,
        st.iterations,
        st.seed,
    )?;
    let nc = st.clusters;
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (t, &c) in assignment.iter().enumerate() {
        members[c as usize].push(t as u32);
    }
    let order: Vec<u32> = members.iter().flatten().copied().collect();
    let offsets: Vec<usize> = members
        .iter()
        .scan(0, |o, m| {
            let at = *o;
            *o += m.len();
            Some(at)
        })
        .collect();

    lap(2);

    // Warm start: reduced-space PCA weights + Gaussian columns, centered per cluster.
    let lw = (k + OVERSAMPLING).min(cols);
    let warm: Vec<Mat<f32>> = (0..nc)
        .into_par_iter()
        .map(|c| {
            let (m, p) = (&members[c], &pcas[c]);
            let kw = p.basis.nrows().min(lw);
            let mut g = gaussian(m.len(), lw, key(st.seed, 2, c));
            for (i, &t) in m.iter().enumerate() {
                let x = &reduced[t as usize * r..(t as usize + 1) * r];
                for q in 0..kw {
                    g[(i, q)] = (0..r)
                        .map(|j| (x[j] - p.mean[j]) * p.basis[(q, j)])
                        .sum::<f64>() as f32;
                }
            }
            for j in 0..lw {
                let col = g.col_as_slice_mut(j);
                let mean = col.iter().map(|&a| f64::from(a)).sum::<f64>() / col.len().max(1) as f64;
                col.iter_mut().for_each(|a| *a -= mean as f32);
            }
            g
        })
        .collect();
    drop(reduced);

    // Pass 3: exact cluster means from the raw values of defined rows, then
    // Z_c = X̃_cᵀ Y_c − δ_c (Σ_defined y)ᵀ with X̃ centered by the view mean and δ_c the cluster
    // mean minus that.
    let mut zc: Vec<Mat<f64>> = (0..nc).map(|_| Mat::zeros(cols, lw)).collect();
    let mut cmean = vec![vec![0.0f64; cols]; nc];
    over_views(
        views,
        |v, x| {
            let def = defined(input, v, st.mask);
            view_rows(input, v, &order, x);
            let mu = &view_mean[v * d..(v + 1) * d];
            let mu32: Vec<f32> = mu.iter().map(|&a| a as f32).collect();
            let parts: Vec<(Mat<f32>, Vec<f64>, Vec<f64>)> = (0..nc)
                .map(|c| {
                    let (o, m) = (offsets[c], &members[c]);
                    let xc = &mut x[o * d..(o + m.len()) * d];
                    let mut sum = vec![0.0f64; d];
                    let mut count = 0usize;
                    let mut ys = vec![0.0f64; lw];
                    for (i, (row, &t)) in xc.chunks_exact_mut(d).zip(m).enumerate() {
                        if def[t as usize] {
                            count += 1;
                            sum.iter_mut()
                                .zip(row.iter())
                                .for_each(|(a, &b)| *a += f64::from(b));
                            row.iter_mut().zip(&mu32).for_each(|(a, b)| *a -= b);
                            ys.iter_mut()
                                .enumerate()
                                .for_each(|(j, a)| *a += f64::from(warm[c][(i, j)]));
                        } else {
                            row.fill(0.0);
                        }
                    }
                    let mut s = Mat::<f32>::zeros(d, lw);
                    gemm_f32(
                        s.as_mut(),
                        false,
                        MatRef::from_row_major_slice(xc, m.len(), d).transpose(),
                        warm[c].as_ref(),
                    );
                    let mean: Vec<f64> = if count > 0 {
                        sum.iter().map(|&a| a / count as f64).collect()
                    } else {
                        mu.to_vec()
                    };
                    (s, mean, ys)
                })
                .collect();
            Ok(parts)
        },
        |v, parts| {
            for (c, (s, mean, ys)) in parts.into_iter().enumerate() {
                for i in 0..d {
                    // What the centering subtracted, in f32 as it did.
                    let mu = f64::from(view_mean[v * d + i] as f32);
                    let delta = mean[i] - mu;
                    for j in 0..lw {
                        zc[c][(v * d + i, j)] = f64::from(s[(i, j)]) - delta * ys[j];
                    }
                    cmean[c][v * d + i] = mean[i];
                }
            }
        },
    )?;
    let vc: Vec<Mat<f64>> = zc
        .par_iter()
        .map(|z| {
            if all_finite(z.as_ref()) {
                Ok(orthonormalize(z.as_ref(), Par::Seq))
            } else {
                Err(LinalgError::NonFinite {
                    what: "cluster sketch",
                })
            }
        })
        .collect::<Result<_, _>>()?;
    drop(zc);
    let vc32: Vec<Mat<f32>> = vc.iter().map(|m| to_f32(m.as_ref())).collect();

    // Pass 4: P_c = A_c V_c.
    let mut pc: Vec<Mat<f64>> = members.iter().map(|m| Mat::zeros(m.len(), lw)).collect();
    over_views(
        views,
        |v, x| {
            let def = defined(input, v, st.mask);
            view_rows(input, v, &order, x);
            let parts: Vec<Mat<f32>> = (0..nc)
                .map(|c| {
                    let (o, m) = (offsets[c], &members[c]);
                    let xc = &mut x[o * d..(o + m.len()) * d];
                    let mu: Vec<f32> = cmean[c][v * d..(v + 1) * d]
                        .iter()
                        .map(|&a| a as f32)
                        .collect();
                    for (row, &t) in xc.chunks_exact_mut(d).zip(m) {
                        if def[t as usize] {
                            row.iter_mut().zip(&mu).for_each(|(a, b)| *a -= b);
                        } else {
                            row.fill(0.0);
                        }
                    }
                    let mut p = Mat::<f32>::zeros(m.len(), lw);
                    gemm_f32(
                        p.as_mut(),
                        false,
                        MatRef::from_row_major_slice(xc, m.len(), d),
                        vc32[c].as_ref().subrows(v * d, d),
                    );
                    p
                })
                .collect();
            Ok(parts)
        },
        |_, parts| {
            for (c, p) in parts.into_iter().enumerate() {
                for j in 0..lw {
                    let (dst, src) = (pc[c].col_as_slice_mut(j), p.col_as_slice(j));
                    dst.iter_mut()
                        .zip(src)
                        .for_each(|(a, &b)| *a += f64::from(b));
                }
            }
        },
    )?;
    drop(vc32);

    // Rayleigh–Ritz per cluster, then least-squares weights of partly undefined texels.
    let partial: Vec<Vec<usize>> = match (input.mask, st.mask) {
        (Some(mask), MaskMode::Weighted) => (0..n)
            .map(|t| {
                (0..views)
                    .filter(|&v| !mask.get(v, t / s.cols, t % s.cols))
                    .collect()
            })
            .collect(),
        _ => vec![Vec::new(); n],
    };
    let clusters: Vec<ClusterModel> = (0..nc)
        .into_par_iter()
        .map(|c| -> Result<ClusterModel, LinalgError> {
            let p = &pc[c];
            let h = gemm_f64(p.transpose(), p.as_ref(), Par::Seq);
            let (_, e) = eigen_desc(h.as_ref(), "cluster projection Gram")?;
            let ek = e.as_ref().subcols(0, k);
            let basis_t = gemm_f64(vc[c].as_ref(), ek, Par::Seq); // cols × k
            let mut w = gemm_f64(p.as_ref(), ek, Par::Seq); // n_c × k
            let basis = Mat::<f32>::from_fn(k, cols, |q, j| basis_t[(j, q)] as f32);
            let m = &members[c];
            if m.iter().any(|&t| !partial[t as usize].is_empty()) {
                // Per-view Gram blocks of the basis.
                let blocks: Vec<Mat<f64>> = (0..views)
                    .map(|v| {
                        let b = basis_t.as_ref().subrows(v * d, d);
                        gemm_f64(b.transpose(), b, Par::Seq)
                    })
                    .collect();
                let full = blocks.iter().fold(Mat::<f64>::zeros(k, k), |a, b| a + b);
                for (i, &t) in m.iter().enumerate() {
                    let undefined = &partial[t as usize];
                    if undefined.is_empty() {
                        continue;
                    }
                    let mut g = full.clone();
                    for &v in undefined {
                        g -= &blocks[v];
                    }
                    let mut a: Vec<f64> = (0..k * k)
                        .map(|ij| g[(ij / k, ij % k)] + if ij / k == ij % k { RIDGE } else { 0.0 })
                        .collect();
                    let mut b: Vec<f64> = (0..k).map(|q| w[(i, q)]).collect();
                    if !cholesky_solve(&mut a, &mut b, k) {
                        b.fill(0.0);
                    }
                    for q in 0..k {
                        w[(i, q)] = b[q];
                    }
                }
            }
            let linear = LinearModel {
                mean: cmean[c].iter().map(|&a| a as f32).collect(),
                basis,
                weights: to_f32(w.as_ref()),
            };
            Ok(ClusterModel {
                members: m.clone(),
                linear,
            })
        })
        .collect::<Result<_, _>>()?;
    lap(3);
    Ok(LocalModel {
        assignment,
        clusters,
        reduced_dims: r,
        moved,
        seconds,
    })
}
