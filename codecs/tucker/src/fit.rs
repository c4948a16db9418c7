//! The streamed Tucker fit of the `texels × views × lights × colours` tensor.
//!
//! The tensor is never copied: every pass reads the input in chunks of [`CHUNK`] texels of all
//! views, rearranged into one buffer `[view][light][colour][texel]` (`V · L · 3 · CHUNK` f32,
//! 10 MB at 81 × 81), chunks in parallel in batches of [`BATCH_CHUNKS`] and their results
//! added in chunk order, so the result does not depend on the number of threads. Undefined
//! texel-views (a Flat-BTF's mask) are written into the buffer from the current imputation.
//! Each (view, light) run of a chunk is prefetched [`PREFETCH_RUNS`] runs ahead (the runs are
//! short and pages apart: 256², f16, fit 18.8–19.4 s → 14.8–16.3 s).
//!
//! - **Gram pass** (truncated HOSVD, De Lathauwer et al. 2000): the view Gram `X_(V) X_(V)ᵀ`
//!   (the buffer as a `V × (L · 3 · chunk)` matrix), the light Gram (each view of the buffer
//!   as `L × (3 · chunk)`) and the colour Gram, f32 products per chunk summed in f64; the
//!   factors of the three small modes are their leading eigenvectors.
//! - **Projection pass**: `Y = X ×_V U_Vᵀ ×_L U_Lᵀ ×_C U_Cᵀ`, the `texels × (r_v · r_l · r_c)`
//!   matrix (column `(a · r_l + j) · r_c + c`), plus `‖X‖²`. The texel mode is factored from
//!   the Gram of `Y` (`YᵀY` when `r_v r_l r_c ≤ texels`, else `YYᵀ`): with `YᵀY = V Λ Vᵀ`
//!   the stored weights are `W = Y V_r` and the core `V_rᵀ`; with `YYᵀ = U Λ Uᵀ`, `W = U_r`
//!   and the core `U_rᵀ Y`. Either way the model is the orthogonal projection of `X` on the
//!   four factor spaces, and `‖X̂‖² = Σ_{q < r_t} λ_q`.
//! - **HOOI** (De Lathauwer, De Moor and Vandewalle 2000), `iterations` sweeps: one pass
//!   computes `S = X ×_T U_Tᵀ` (`r_t × V × L × 3`, small; `U_T` the orthonormalized weights),
//!   from which the view, light and colour factors are updated in turn in memory (each the
//!   leading eigenvectors of the Gram of `S` projected on the latest other factors), then a
//!   projection pass refits the texel mode. A sweep costs 2 passes.
//! - **EM with a mask** (as in `pca-global`, after Roweis 1998): the first fit imputes
//!   undefined texel-views by the mean of their (view, light, colour) over the defined
//!   texels; each round imputes them by the current model (`W_t · E_v`, see
//!   [`TuckerModel::expand_view`]) and refits: with `iterations > 0` by that many HOOI sweeps
//!   warm started from the current model (2 passes per sweep, no HOSVD), else by a new
//!   truncated HOSVD (2 passes). The completed tensor's residual
//!   `‖Z‖² − ‖Ẑ‖²` (exact for an orthogonal projection, no extra pass) is non-increasing over
//!   rounds when each fit is the best projection (HOOI converged); EM stops after a round that
//!   lowered it by at most `em_tolerance` of its previous value, and a round that raised it
//!   (possible with a truncated HOSVD, which is not the best projection) is discarded and ends
//!   EM.
//! - **EM of the texel mode alone** ([`EmRefit::Texels`]): the small factors of the first fit
//!   are kept; one pass projects the defined values on them (undefined texel-views as zero),
//!   and every round adds the projection of the imputation, computed from the model
//!   (`imputed_projection`: `r_t + r_v` multiply-adds per undefined texel-view and core column, no
//!   read of the data), then refits the texel mode. One pass for all rounds instead of 2 per
//!   round; 256², 18.7 % holes, f16: fit 41 s against 116–124 s, at a lower error
//!   (BENCHMARKS.md, "tucker's masked encode").

use crate::linalg::{LinalgError, orthonormal_columns, top_eigen};
use crate::params::EmRefit;
use btf_codec::EncodeInput;
use btf_codec::layout::{deinterleave_rgb, deinterleave_rgb_f16, prefetch};
use btf_core::Storage;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;
use std::time::Instant;

/// Texels per chunk of a pass (`V · L · 3 · CHUNK` f32 per buffer: 10 MB at 81 × 81).
pub const CHUNK: usize = 128;

/// How many (view, light) runs ahead [`Source::fill_chunk`] prefetches. 256², 81 × 81, f16,
/// fit: 4 ahead 14.8–16.3 s against 18.8–19.4 s without (BENCHMARKS.md, "Prefetching the
/// runs"; no gain in `pca-global`, whose runs are 6 kB).
pub const PREFETCH_RUNS: usize = 4;

/// Chunks processed in parallel before their results are added (bounds the memory of the
/// partial results of a pass).
pub const BATCH_CHUNKS: usize = 16;

/// Rows per block of the texel-mode Gram and products.
const ROW_BLOCK: usize = 2048;

/// The ranks of the four modes, already clamped to the input's mode sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ranks {
    /// Texel rank r_t.
    pub texels: usize,
    /// View rank r_v.
    pub views: usize,
    /// Light rank r_l.
    pub lights: usize,
    /// Colour rank r_c.
    pub colours: usize,
}

impl Ranks {
    /// `r_v · r_l · r_c`: the columns of the core.
    pub fn core_columns(&self) -> usize {
        self.views * self.lights * self.colours
    }
}

/// Settings of [`fit`].
#[derive(Debug, Clone, Copy)]
pub struct FitSettings {
    /// The ranks (each at most its mode's size, texels at most `min(texels, core columns)`).
    pub ranks: Ranks,
    /// HOOI sweeps after the HOSVD.
    pub iterations: usize,
    /// Most EM rounds with a mask.
    pub em_iterations: usize,
    /// EM tolerance (fraction of the previous completed residual).
    pub em_tolerance: f64,
    /// Which factors an EM round refits.
    pub em_refit: EmRefit,
}

/// A Tucker model: `X[t, v, l, ch] ≈ Σ W[t, q] core[q, (a r_l + j) r_c + c] U_V[v, a]
/// U_L[l, j] U_C[ch, c]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TuckerModel {
    /// View factor `V × r_v` (orthonormal columns).
    pub views: Mat<f32>,
    /// Light factor `L × r_l` (orthonormal columns).
    pub lights: Mat<f32>,
    /// Colour factor `3 × r_c` (orthonormal columns).
    pub colours: Mat<f32>,
    /// Core `r_t × (r_v · r_l · r_c)`.
    pub core: Mat<f32>,
    /// Texel weights `texels × r_t` (the texel factor with its scale).
    pub weights: Mat<f32>,
}

/// What a [`fit`] did.
#[derive(Debug, Clone, Default)]
pub struct FitReport {
    /// Passes over the data.
    pub passes: usize,
    /// EM rounds run after the first fit.
    pub em_rounds: usize,
    /// Residual `‖Z − Ẑ‖²` of the completed tensor after the first fit and each EM round.
    pub residuals: Vec<f64>,
    /// `‖Z‖²` of the last completed tensor.
    pub energy: f64,
    /// Eigenvalues (decreasing) of the view, light and colour Grams of the last HOSVD, when
    /// one ran: the squared singular values of the mode unfoldings.
    pub spectra: Option<[Vec<f64>; 3]>,
    /// Wall-clock seconds in the Gram passes, the projection passes (with the texel-mode
    /// factorization) and the texel-contraction passes (with the small-mode updates).
    pub seconds: [f64; 3],
}

impl TuckerModel {
    /// The ranks of the model.
    pub fn ranks(&self) -> Ranks {
        Ranks {
            texels: self.weights.ncols(),
            views: self.views.ncols(),
            lights: self.lights.ncols(),
            colours: self.colours.ncols(),
        }
    }

    /// `E_v` (`r_t × 3L`, column `3 l + ch`): the core contracted with row v of the view
    /// factor and the light and colour factors, so that view v is `W E_v`.
    pub fn expand_view(&self, v: usize) -> Mat<f32> {
        let r = self.ranks();
        let (rt, rl, rc) = (r.texels, r.lights, r.colours);
        let lights = self.lights.nrows();
        let jc = rl * rc;
        // b[q, j, c] = Σ_a U_V[v, a] core[q, (a r_l + j) r_c + c]
        let mut b = vec![0.0f64; rt * jc];
        for a in 0..r.views {
            let w = f64::from(self.views[(v, a)]);
            for k in 0..jc {
                let col = self.core.col_as_slice(a * jc + k);
                for (q, &x) in col.iter().enumerate() {
                    b[q * jc + k] += w * f64::from(x);
                }
            }
        }
        // m[q, j, ch] = Σ_c b[q, j, c] U_C[ch, c]
        let mut m = vec![0.0f64; rt * rl * 3];
        for q in 0..rt {
            for j in 0..rl {
                for ch in 0..3 {
                    m[(q * rl + j) * 3 + ch] = (0..rc)
                        .map(|c| b[q * jc + j * rc + c] * f64::from(self.colours[(ch, c)]))
                        .sum();
                }
            }
        }
        // e[q, 3 l + ch] = Σ_j U_L[l, j] m[q, j, ch]
        Mat::<f32>::from_fn(rt, 3 * lights, |q, col| {
            let (l, ch) = (col / 3, col % 3);
            (0..rl)
                .map(|j| f64::from(self.lights[(l, j)]) * m[(q * rl + j) * 3 + ch])
                .sum::<f64>() as f32
        })
    }

    /// Writes view `v` (`lights · texels · 3`, DESIGN §3 order) into `out`.
    pub fn decode_view(&self, v: usize, out: &mut [f32]) {
        let e = self.expand_view(v);
        let n = self.weights.nrows();
        let d = e.ncols();
        let lights = d / 3;
        let block = ROW_BLOCK.min(n).max(1);
        let mut tmp = vec![0.0f32; block * d];
        for t0 in (0..n).step_by(block) {
            let len = block.min(n - t0);
            // tmp (3L × len, row-major) = E_vᵀ W_blockᵀ: row 3 l + ch holds the block's texels.
            let part = &mut tmp[..d * len];
            matmul(
                MatMut::from_row_major_slice_mut(part, d, len),
                Accum::Replace,
                e.as_ref().transpose(),
                self.weights.as_ref().subrows(t0, len).transpose(),
                1.0f32,
                Par::Seq,
            );
            for l in 0..lights {
                let rows = &part[3 * l * len..3 * (l + 1) * len];
                let (r0, rest) = rows.split_at(len);
                let (r1, r2) = rest.split_at(len);
                let dst = &mut out[3 * (l * n + t0)..3 * (l * n + t0 + len)];
                for (i, o) in dst.chunks_exact_mut(3).enumerate() {
                    o[0] = r0[i];
                    o[1] = r1[i];
                    o[2] = r2[i];
                }
            }
        }
    }

    fn all_finite(&self) -> bool {
        [
            &self.views,
            &self.lights,
            &self.colours,
            &self.core,
            &self.weights,
        ]
        .iter()
        .all(|m| (0..m.ncols()).all(|j| m.col_as_slice(j).iter().all(|x| x.is_finite())))
    }
}

/// How undefined texel-views are written into a chunk.
enum Fill {
    /// No mask (nothing undefined).
    None,
    /// Zero (the defined values alone, for [`EmRefit::Texels`]).
    Zero,
    /// The mean of each (view, light, colour) over its defined texels (`(v L + l) 3 + ch`).
    Mean(Vec<f32>),
    /// The current model: weights and the expansion of every view.
    Model {
        weights: Mat<f32>,
        expand: Vec<Mat<f32>>,
    },
}

/// The data as seen by the passes: the input, completed at undefined texel-views.
struct Source<'a> {
    input: &'a EncodeInput<'a>,
    /// Undefined texels of each view, increasing.
    undefined: Vec<Vec<usize>>,
    fill: Fill,
}

impl Source<'_> {
    fn dims(&self) -> (usize, usize, usize) {
        let s = self.input.shape();
        (s.views, s.lights, s.slice_texels())
    }

    /// Values per texel of a chunk buffer: `V · L · 3`.
    fn per_texel(&self) -> usize {
        let (views, lights, _) = self.dims();
        views * lights * 3
    }

    /// Prefetches the stored values `range` (a hint: [`prefetch`]).
    fn prefetch_values(&self, range: std::ops::Range<usize>) {
        match self.input.values.storage() {
            Storage::F32(d) => prefetch(&d[range]),
            Storage::F16(d) => prefetch(&d[range]),
        }
    }

    /// Writes texels `t0 .. t0 + len` of every view into `buf` (`[v][l][ch][t]`, `len`
    /// texels per row), undefined texel-views from the imputation.
    fn fill_chunk(&self, t0: usize, len: usize, buf: &mut [f32]) {
        let (views, lights, n) = self.dims();
        for v in 0..views {
            for l in 0..lights {
                let run = v * lights + l;
                let base = (run * n + t0) * 3;
                // The run PREFETCH_RUNS ahead (same chunk texels, a later light or view).
                if run + PREFETCH_RUNS < views * lights {
                    let a = ((run + PREFETCH_RUNS) * n + t0) * 3;
                    self.prefetch_values(a..a + 3 * len);
                }
                let dst = &mut buf[run * 3 * len..(run + 1) * 3 * len];
                let (c0, rest) = dst.split_at_mut(len);
                let (c1, c2) = rest.split_at_mut(len);
                match self.input.values.storage() {
                    Storage::F32(d) => {
                        deinterleave_rgb(&d[base..base + 3 * len], [c0, c1, c2], [0.0; 3])
                    }
                    Storage::F16(d) => {
                        deinterleave_rgb_f16(&d[base..base + 3 * len], [c0, c1, c2], [0.0; 3])
                    }
                }
            }
            let u = &self.undefined[v];
            let lo = u.partition_point(|&t| t < t0);
            let hi = u.partition_point(|&t| t < t0 + len);
            let holes = &u[lo..hi];
            if holes.is_empty() {
                continue;
            }
            match &self.fill {
                Fill::None => {}
                Fill::Zero => {
                    for k in 0..lights * 3 {
                        let row = &mut buf[(v * lights * 3 + k) * len..][..len];
                        for &t in holes {
                            row[t - t0] = 0.0;
                        }
                    }
                }
                Fill::Mean(m) => {
                    for &t in holes {
                        for k in 0..lights * 3 {
                            buf[(v * lights * 3 + k) * len + t - t0] = m[v * lights * 3 + k];
                        }
                    }
                }
                Fill::Model { weights, expand } => {
                    // The holes' rows of W times E_v, one product per chunk and view.
                    let wu = Mat::<f32>::from_fn(holes.len(), weights.ncols(), |i, q| {
                        weights[(holes[i], q)]
                    });
                    let mut x = Mat::<f32>::zeros(holes.len(), lights * 3);
                    matmul(
                        x.as_mut(),
                        Accum::Replace,
                        wu.as_ref(),
                        expand[v].as_ref(),
                        1.0f32,
                        Par::Seq,
                    );
                    for k in 0..lights * 3 {
                        let row =
                            &mut buf[(v * lights * 3 + k) * len..(v * lights * 3 + k + 1) * len];
                        for (&t, &y) in holes.iter().zip(x.col_as_slice(k)) {
                            row[t - t0] = y;
                        }
                    }
                }
            }
        }
    }

    /// Runs `f(t0, len, chunk)` over every chunk (in parallel within batches) and hands the
    /// results to `consume` in chunk order.
    fn for_chunks<T: Send>(
        &self,
        f: impl Fn(usize, usize, &[f32]) -> T + Sync,
        mut consume: impl FnMut(usize, usize, T),
    ) {
        let (_, _, n) = self.dims();
        let per = self.per_texel();
        let chunks: Vec<(usize, usize)> = (0..n)
            .step_by(CHUNK)
            .map(|t0| (t0, CHUNK.min(n - t0)))
            .collect();
        for batch in chunks.chunks(BATCH_CHUNKS) {
            let out: Vec<T> = batch
                .par_iter()
                .map_init(
                    || vec![0.0f32; per * CHUNK],
                    |buf, &(t0, len)| {
                        let b = &mut buf[..per * len];
                        self.fill_chunk(t0, len, b);
                        f(t0, len, b)
                    },
                )
                .collect();
            for (&(t0, len), r) in batch.iter().zip(out) {
                consume(t0, len, r);
            }
        }
    }

    /// The view, light and colour Grams (f64) and `‖Z‖²`.
    fn gram_pass(&self) -> ([Mat<f64>; 3], f64) {
        let (views, lights, _) = self.dims();
        let mut gv = Mat::<f64>::zeros(views, views);
        let mut gl = Mat::<f64>::zeros(lights, lights);
        let mut gc = Mat::<f64>::zeros(3, 3);
        self.for_chunks(
            |_, len, buf| {
                let d = 3 * len;
                let xv = MatRef::from_row_major_slice(buf, views, lights * d);
                let mut pv = Mat::<f32>::zeros(views, views);
                matmul(
                    pv.as_mut(),
                    Accum::Replace,
                    xv,
                    xv.transpose(),
                    1.0f32,
                    Par::Seq,
                );
                let mut pl = Mat::<f32>::zeros(lights, lights);
                for v in 0..views {
                    let x = MatRef::from_row_major_slice(
                        &buf[v * lights * d..(v + 1) * lights * d],
                        lights,
                        d,
                    );
                    matmul(pl.as_mut(), Accum::Add, x, x.transpose(), 1.0f32, Par::Seq);
                }
                let mut pc = [0.0f64; 9];
                for block in buf.chunks_exact(d) {
                    let rows = [&block[..len], &block[len..2 * len], &block[2 * len..]];
                    for a in 0..3 {
                        for b in 0..=a {
                            let dot: f32 = rows[a].iter().zip(rows[b]).map(|(x, y)| x * y).sum();
                            pc[3 * a + b] += f64::from(dot);
                        }
                    }
                }
                (pv, pl, pc)
            },
            |_, _, (pv, pl, pc)| {
                add_into(&mut gv, &pv);
                add_into(&mut gl, &pl);
                for a in 0..3 {
                    for b in 0..=a {
                        gc[(a, b)] += pc[3 * a + b];
                        if a != b {
                            gc[(b, a)] += pc[3 * a + b];
                        }
                    }
                }
            },
        );
        let energy = (0..3).map(|a| gc[(a, a)]).sum();
        ([gv, gl, gc], energy)
    }

    /// `Y = Z ×_V U_Vᵀ ×_L U_Lᵀ ×_C U_Cᵀ` (`texels × r_v r_l r_c`) and `‖Z‖²`.
    fn projection_pass(
        &self,
        uv: MatRef<'_, f32>,
        ul: MatRef<'_, f32>,
        uc: MatRef<'_, f32>,
    ) -> (Mat<f32>, f64) {
        let (views, lights, n) = self.dims();
        let (rv, rl, rc) = (uv.ncols(), ul.ncols(), uc.ncols());
        let cols = rv * rl * rc;
        let mut y = Mat::<f32>::zeros(n, cols);
        let mut energy = 0.0f64;
        self.for_chunks(
            |_, len, buf| {
                let d = 3 * len;
                let mut p = vec![0.0f32; views * rl * d];
                for v in 0..views {
                    let x = MatRef::from_row_major_slice(
                        &buf[v * lights * d..(v + 1) * lights * d],
                        lights,
                        d,
                    );
                    matmul(
                        MatMut::from_row_major_slice_mut(
                            &mut p[v * rl * d..(v + 1) * rl * d],
                            rl,
                            d,
                        ),
                        Accum::Replace,
                        ul.transpose(),
                        x,
                        1.0f32,
                        Par::Seq,
                    );
                }
                let mut q = vec![0.0f32; views * rl * rc * len];
                for (vj, src) in p.chunks_exact(d).enumerate() {
                    let (s0, rest) = src.split_at(len);
                    let (s1, s2) = rest.split_at(len);
                    for c in 0..rc {
                        let (a0, a1, a2) = (uc[(0, c)], uc[(1, c)], uc[(2, c)]);
                        let dst = &mut q[(vj * rc + c) * len..(vj * rc + c + 1) * len];
                        for i in 0..len {
                            dst[i] = a0 * s0[i] + a1 * s1[i] + a2 * s2[i];
                        }
                    }
                }
                let mut out = vec![0.0f32; cols * len];
                matmul(
                    MatMut::from_row_major_slice_mut(&mut out, rv, rl * rc * len),
                    Accum::Replace,
                    uv.transpose(),
                    MatRef::from_row_major_slice(&q, views, rl * rc * len),
                    1.0f32,
                    Par::Seq,
                );
                (out, sum_squares(buf))
            },
            |t0, len, (out, e)| {
                for (col, part) in out.chunks_exact(len).enumerate() {
                    y.col_as_slice_mut(col)[t0..t0 + len].copy_from_slice(part);
                }
                energy += e;
            },
        );
        (y, energy)
    }

    /// `S = Z ×_T U_Tᵀ` as a `[v][l][ch][q]` tensor (f64).
    fn texel_contraction(&self, ut: MatRef<'_, f32>) -> Vec<f64> {
        let per = self.per_texel();
        let rt = ut.ncols();
        let mut s = vec![0.0f64; per * rt];
        self.for_chunks(
            |t0, len, buf| {
                let mut part = Mat::<f32>::zeros(per, rt);
                matmul(
                    part.as_mut(),
                    Accum::Replace,
                    MatRef::from_row_major_slice(buf, per, len),
                    ut.subrows(t0, len),
                    1.0f32,
                    Par::Seq,
                );
                part
            },
            |_, _, part| {
                for q in 0..rt {
                    for (i, &x) in part.col_as_slice(q).iter().enumerate() {
                        s[i * rt + q] += f64::from(x);
                    }
                }
            },
        );
        s
    }
}

fn add_into(acc: &mut Mat<f64>, part: &Mat<f32>) {
    for j in 0..acc.ncols() {
        for (a, &p) in acc.col_as_slice_mut(j).iter_mut().zip(part.col_as_slice(j)) {
            *a += f64::from(p);
        }
    }
}

/// `Σ x²` in f32 blocks of 1024 values, added in f64.
fn sum_squares(x: &[f32]) -> f64 {
    x.chunks(1024)
        .map(|c| f64::from(c.iter().map(|a| a * a).sum::<f32>()))
        .sum()
}

/// The mode-`mode` product of the row-major tensor `t` of `dims` with `m`
/// (`dims[mode] × r`): `out[.., k, ..] = Σ_i t[.., i, ..] m[i, k]`.
fn mode_product(t: &[f64], dims: [usize; 4], mode: usize, m: MatRef<'_, f32>) -> Vec<f64> {
    let left: usize = dims[..mode].iter().product();
    let right: usize = dims[mode + 1..].iter().product();
    let (mid, r) = (dims[mode], m.ncols());
    let mut out = vec![0.0f64; left * r * right];
    for a in 0..left {
        for i in 0..mid {
            let src = &t[(a * mid + i) * right..(a * mid + i + 1) * right];
            for k in 0..r {
                let w = f64::from(m[(i, k)]);
                let dst = &mut out[(a * r + k) * right..(a * r + k + 1) * right];
                for (o, &x) in dst.iter_mut().zip(src) {
                    *o += w * x;
                }
            }
        }
    }
    out
}

/// The Gram of the mode-`mode` unfolding of the row-major tensor `t` of `dims`.
fn mode_gram(t: &[f64], dims: [usize; 4], mode: usize) -> Mat<f64> {
    let left: usize = dims[..mode].iter().product();
    let right: usize = dims[mode + 1..].iter().product();
    let mid = dims[mode];
    let mut g = Mat::<f64>::zeros(mid, mid);
    for a in 0..left {
        for i in 0..mid {
            let x = &t[(a * mid + i) * right..(a * mid + i + 1) * right];
            for k in 0..=i {
                let y = &t[(a * mid + k) * right..(a * mid + k + 1) * right];
                g[(i, k)] += x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
            }
        }
    }
    for i in 0..mid {
        for k in 0..i {
            g[(k, i)] = g[(i, k)];
        }
    }
    g
}

/// Factors the texel mode of `y` at rank `rt`: (weights, core, ‖Ŷ‖²).
fn texel_step(y: MatRef<'_, f32>, rt: usize) -> Result<(Mat<f32>, Mat<f32>, f64), LinalgError> {
    let (n, cols) = y.shape();
    let blocks: Vec<usize> = (0..n).step_by(ROW_BLOCK).collect();
    if cols <= n {
        // YᵀY, row blocks in parallel, added in block order.
        let parts: Vec<Mat<f32>> = blocks
            .par_iter()
            .map(|&t0| {
                let b = y.subrows(t0, ROW_BLOCK.min(n - t0));
                let mut g = Mat::<f32>::zeros(cols, cols);
                matmul(
                    g.as_mut(),
                    Accum::Replace,
                    b.transpose(),
                    b,
                    1.0f32,
                    Par::Seq,
                );
                g
            })
            .collect();
        let mut g = Mat::<f64>::zeros(cols, cols);
        for p in &parts {
            add_into(&mut g, p);
        }
        drop(parts);
        let (vals, vr) = top_eigen(g.as_ref(), rt, "texel-mode Gram")?;
        let parts: Vec<Mat<f32>> = blocks
            .par_iter()
            .map(|&t0| {
                let b = y.subrows(t0, ROW_BLOCK.min(n - t0));
                let mut w = Mat::<f32>::zeros(b.nrows(), rt);
                matmul(w.as_mut(), Accum::Replace, b, vr.as_ref(), 1.0f32, Par::Seq);
                w
            })
            .collect();
        let mut w = Mat::<f32>::zeros(n, rt);
        for (&t0, p) in blocks.iter().zip(&parts) {
            w.as_mut().subrows_mut(t0, p.nrows()).copy_from(p.as_ref());
        }
        let core = vr.as_ref().transpose().to_owned();
        Ok((w, core, vals.iter().sum()))
    } else {
        // YYᵀ (n < cols ≤ MAX_CORE_COLUMNS, so n is small).
        let mut g32 = Mat::<f32>::zeros(n, n);
        matmul(
            g32.as_mut(),
            Accum::Replace,
            y,
            y.transpose(),
            1.0f32,
            Par::Seq,
        );
        let mut g = Mat::<f64>::zeros(n, n);
        add_into(&mut g, &g32);
        let (vals, ur) = top_eigen(g.as_ref(), rt, "texel-mode Gram")?;
        let mut core = Mat::<f32>::zeros(rt, cols);
        matmul(
            core.as_mut(),
            Accum::Replace,
            ur.as_ref().transpose(),
            y,
            1.0f32,
            Par::Seq,
        );
        Ok((ur, core, vals.iter().sum()))
    }
}

/// The per-(view, light, colour) means over the defined texels (`(v L + l) 3 + ch`).
fn defined_means(input: &EncodeInput<'_>, undefined: &[Vec<usize>]) -> Vec<f32> {
    let s = input.shape();
    let (lights, n) = (s.lights, s.slice_texels());
    let per_view: Vec<Vec<f32>> = (0..s.views)
        .into_par_iter()
        .map(|v| {
            let mut keep = vec![true; n];
            for &t in &undefined[v] {
                keep[t] = false;
            }
            let count = (n - undefined[v].len()).max(1) as f64;
            let view = input.values.view_f32(v);
            (0..lights * 3)
                .map(|k| {
                    let (l, ch) = (k / 3, k % 3);
                    let src = &view[3 * l * n..3 * (l + 1) * n];
                    let sum: f64 = (0..n)
                        .filter(|&t| keep[t] && src[3 * t + ch].is_finite())
                        .map(|t| f64::from(src[3 * t + ch]))
                        .sum();
                    (sum / count) as f32
                })
                .collect()
        })
        .collect();
    per_view.concat()
}

/// Eigenvalues (decreasing) of the view, light and colour Gram matrices of `input`
/// (undefined texel-views imputed by their defined means): the squared singular values of
/// the three small mode unfoldings, from one pass.
pub fn mode_spectra(input: &EncodeInput<'_>) -> Result<[Vec<f64>; 3], LinalgError> {
    let src = source(input);
    let ([gv, gl, gc], _) = src.gram_pass();
    Ok([
        top_eigen(gv.as_ref(), gv.nrows(), "view-mode Gram")?.0,
        top_eigen(gl.as_ref(), gl.nrows(), "light-mode Gram")?.0,
        top_eigen(gc.as_ref(), 3, "colour-mode Gram")?.0,
    ])
}

fn source<'a>(input: &'a EncodeInput<'a>) -> Source<'a> {
    let s = input.shape();
    let n = s.slice_texels();
    let undefined: Vec<Vec<usize>> = (0..s.views)
        .map(|v| match input.mask {
            None => Vec::new(),
            Some(_) => (0..n)
                .filter(|&t| !input.defined(v, t / s.cols, t % s.cols))
                .collect(),
        })
        .collect();
    let fill = if undefined.iter().any(|u| !u.is_empty()) {
        Fill::Mean(defined_means(input, &undefined))
    } else {
        Fill::None
    };
    Source {
        input,
        undefined,
        fill,
    }
}

/// One fit of the completed tensor of `src`: HOSVD and `iterations` HOOI sweeps, or, warm
/// started from the previous model (EM rounds with `iterations > 0`), its `iterations` sweeps
/// alone (the first one contracts the texels with the previous model's texel factor). Returns
/// the model and the completed residual.
fn fit_once(
    src: &Source<'_>,
    st: &FitSettings,
    init: Option<TuckerModel>,
    report: &mut FitReport,
) -> Result<(TuckerModel, f64), LinalgError> {
    let r = st.ranks;
    let (mut uv, mut ul, mut uc, mut w, mut core, mut energy, mut kept);
    match init {
        Some(m) if st.iterations > 0 => {
            (uv, ul, uc, w, core) = (m.views, m.lights, m.colours, m.weights, m.core);
            // Overwritten by the sweeps' last texel step.
            (energy, kept) = (0.0, 0.0);
        }
        _ => {
            let t = Instant::now();
            let ([gv, gl, gc], _) = src.gram_pass();
            report.passes += 1;
            report.seconds[0] += t.elapsed().as_secs_f64();
            let (sv, v) = top_eigen(gv.as_ref(), r.views, "view-mode Gram")?;
            let (sl, l) = top_eigen(gl.as_ref(), r.lights, "light-mode Gram")?;
            let (sc, c) = top_eigen(gc.as_ref(), r.colours, "colour-mode Gram")?;
            report.spectra = Some([sv, sl, sc]);
            (uv, ul, uc) = (v, l, c);
            let t = Instant::now();
            let (y, e) = src.projection_pass(uv.as_ref(), ul.as_ref(), uc.as_ref());
            report.passes += 1;
            energy = e;
            (w, core, kept) = texel_step(y.as_ref(), r.texels)?;
            drop(y);
            report.seconds[1] += t.elapsed().as_secs_f64();
        }
    }
    let (views, lights, _) = src.dims();
    for _ in 0..st.iterations {
        let t = Instant::now();
        let ut = if core.ncols() <= w.nrows() {
            orthonormal_columns(w.as_ref(), Par::Seq)
        } else {
            w.clone()
        };
        let s = src.texel_contraction(ut.as_ref());
        report.passes += 1;
        let rt = ut.ncols();
        let dims = [views, lights, 3, rt];
        let a = mode_product(&s, dims, 1, ul.as_ref());
        let a = mode_product(&a, [views, r.lights, 3, rt], 2, uc.as_ref());
        uv = top_eigen(
            mode_gram(&a, [views, r.lights, r.colours, rt], 0).as_ref(),
            r.views,
            "view-mode Gram",
        )?
        .1;
        let b = mode_product(&s, dims, 0, uv.as_ref());
        let bl = mode_product(&b, [r.views, lights, 3, rt], 2, uc.as_ref());
        ul = top_eigen(
            mode_gram(&bl, [r.views, lights, r.colours, rt], 1).as_ref(),
            r.lights,
            "light-mode Gram",
        )?
        .1;
        let bc = mode_product(&b, [r.views, lights, 3, rt], 1, ul.as_ref());
        uc = top_eigen(
            mode_gram(&bc, [r.views, r.lights, 3, rt], 2).as_ref(),
            r.colours,
            "colour-mode Gram",
        )?
        .1;
        report.seconds[2] += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (y, e) = src.projection_pass(uv.as_ref(), ul.as_ref(), uc.as_ref());
        report.passes += 1;
        energy = e;
        (w, core, kept) = texel_step(y.as_ref(), r.texels)?;
        report.seconds[1] += t.elapsed().as_secs_f64();
    }
    report.energy = energy;
    let model = TuckerModel {
        views: uv,
        lights: ul,
        colours: uc,
        core,
        weights: w,
    };
    if !model.all_finite() {
        return Err(LinalgError::NonFinite {
            what: "Tucker model",
        });
    }
    Ok((model, (energy - kept).max(0.0)))
}

/// Fits the Tucker model of `input` (see the module docs).
pub fn fit(
    input: &EncodeInput<'_>,
    st: FitSettings,
) -> Result<(TuckerModel, FitReport), LinalgError> {
    let mut report = FitReport::default();
    let mut src = source(input);
    let masked = !matches!(src.fill, Fill::None);
    let (mut model, mut resid) = fit_once(&src, &st, None, &mut report)?;
    report.residuals.push(resid);
    if masked && st.em_refit == EmRefit::Texels && st.em_iterations > 0 {
        model = texel_em(&mut src, &st, model, resid, &mut report)?;
    } else if masked {
        for _ in 0..st.em_iterations {
            let expand = (0..src.dims().0).map(|v| model.expand_view(v)).collect();
            src.fill = Fill::Model {
                weights: model.weights.clone(),
                expand,
            };
            let init = (st.iterations > 0).then(|| model.clone());
            let (m, r) = fit_once(&src, &st, init, &mut report)?;
            report.em_rounds += 1;
            report.residuals.push(r);
            if r > resid {
                // A truncated HOSVD (or a short HOOI) is not the best projection, so a round
                // can lose a little: keep the better model and stop.
                break;
            }
            model = m;
            let stop = resid - r <= st.em_tolerance * resid;
            resid = r;
            if stop {
                break;
            }
        }
    }
    Ok((model, report))
}

/// EM with [`EmRefit::Texels`]: the view, light and colour factors of `model` are kept; one
/// pass projects the defined values on them (`Y_def`, undefined texel-views as zero), and each
/// round refits the texel mode from `Y_def` plus the projection of the current imputation
/// ([`imputed_projection`], no pass over the data). Each round is the best texel mode for its
/// completed tensor, so the completed residual never rises (EM for the model with those
/// factors); rounds stop as in [`fit`].
fn texel_em(
    src: &mut Source<'_>,
    st: &FitSettings,
    mut model: TuckerModel,
    mut resid: f64,
    report: &mut FitReport,
) -> Result<TuckerModel, LinalgError> {
    let t = Instant::now();
    src.fill = Fill::Zero;
    let (y_def, e_def) = src.projection_pass(
        model.views.as_ref(),
        model.lights.as_ref(),
        model.colours.as_ref(),
    );
    report.passes += 1;
    for _ in 0..st.em_iterations {
        let (y, e_imp) = imputed_projection(&model, &src.undefined, &y_def);
        let y = MatRef::from_column_major_slice(&y, y_def.nrows(), y_def.ncols());
        let (w, core, kept) = texel_step(y, st.ranks.texels)?;
        let r = (e_def + e_imp - kept).max(0.0);
        report.em_rounds += 1;
        report.residuals.push(r);
        report.energy = e_def + e_imp;
        if r > resid {
            break;
        }
        model = TuckerModel {
            core,
            weights: w,
            ..model
        };
        if !model.all_finite() {
            return Err(LinalgError::NonFinite {
                what: "Tucker model",
            });
        }
        let stop = resid - r <= st.em_tolerance * resid;
        resid = r;
        if stop {
            break;
        }
    }
    report.seconds[1] += t.elapsed().as_secs_f64();
    Ok(model)
}

/// The projection `P(I) = I ×_V U_Vᵀ ×_L U_Lᵀ ×_C U_Cᵀ` (`texels × r_v r_l r_c`, zero at
/// defined texel-views) of the imputation `I[t, v] = W_t E_v` of the undefined texel-views,
/// plus `y_def`, column-major, and `‖I‖²`, from the model alone: per view `T_v = E_v (U_L ⊗ U_C)` (`r_t × r_l r_c`) and
/// `Q_v = W_U T_v`, then `P(I)[t, (a r_l + j) r_c + c] = Σ_v U_V[v, a] Q_v[t, j r_c + c]`;
/// `‖I‖² = Σ_v Σ_{t ∈ U_v} w_t (E_v E_vᵀ) w_tᵀ`. Views in parallel, their parts added in view
/// order per column, so the result does not depend on the number of threads.
fn imputed_projection(
    model: &TuckerModel,
    undefined: &[Vec<usize>],
    y_def: &Mat<f32>,
) -> (Vec<f32>, f64) {
    let r = model.ranks();
    let (n, lights) = (model.weights.nrows(), model.lights.nrows());
    let (jc, cols) = (r.lights * r.colours, r.core_columns());
    // K[3 l + ch, j r_c + c] = U_L[l, j] U_C[ch, c].
    let k = Mat::<f32>::from_fn(3 * lights, jc, |i, q| {
        model.lights[(i / 3, q / r.colours)] * model.colours[(i % 3, q % r.colours)]
    });
    let parts: Vec<(Mat<f32>, f64)> = undefined
        .par_iter()
        .enumerate()
        .map(|(v, holes)| {
            if holes.is_empty() {
                return (Mat::<f32>::zeros(0, jc), 0.0);
            }
            let e = model.expand_view(v);
            let wu =
                Mat::<f32>::from_fn(holes.len(), r.texels, |i, q| model.weights[(holes[i], q)]);
            let mut tv = Mat::<f32>::zeros(r.texels, jc);
            matmul(
                tv.as_mut(),
                Accum::Replace,
                e.as_ref(),
                k.as_ref(),
                1.0f32,
                Par::Seq,
            );
            let mut q = Mat::<f32>::zeros(holes.len(), jc);
            matmul(
                q.as_mut(),
                Accum::Replace,
                wu.as_ref(),
                tv.as_ref(),
                1.0f32,
                Par::Seq,
            );
            // ‖W_U E_v‖² through the Gram E_v E_vᵀ (r_t × r_t).
            let mut g = Mat::<f32>::zeros(r.texels, r.texels);
            matmul(
                g.as_mut(),
                Accum::Replace,
                e.as_ref(),
                e.as_ref().transpose(),
                1.0f32,
                Par::Seq,
            );
            let mut wg = Mat::<f32>::zeros(holes.len(), r.texels);
            matmul(
                wg.as_mut(),
                Accum::Replace,
                wu.as_ref(),
                g.as_ref(),
                1.0f32,
                Par::Seq,
            );
            let energy: f64 = (0..r.texels)
                .map(|q| {
                    let dot: f32 = wu
                        .col_as_slice(q)
                        .iter()
                        .zip(wg.col_as_slice(q))
                        .map(|(a, b)| a * b)
                        .sum();
                    f64::from(dot)
                })
                .sum();
            (q, energy)
        })
        .collect();
    let energy = parts.iter().map(|p| p.1).sum();
    let uv = &model.views;
    // Column by column (in parallel), written straight into the column-major result: the
    // imputation's part summed in view order, then `Y_def` added.
    let mut y = vec![0.0f32; n * cols];
    y.par_chunks_mut(n.max(1))
        .enumerate()
        .for_each(|(col, out)| {
            let (a, q) = (col / jc, col % jc);
            for (v, (holes, (qv, _))) in undefined.iter().zip(&parts).enumerate() {
                let w = uv[(v, a)];
                for (&t, &x) in holes.iter().zip(qv.col_as_slice(q)) {
                    out[t] += w * x;
                }
            }
            for (o, &d) in out.iter_mut().zip(y_def.col_as_slice(col)) {
                *o += d;
            }
        });
    (y, energy)
}
