//! The streamed randomized PCA (Halko, Martinsson and Tropp 2011) of the
//! `texels × (views · lights · 3)` ABRDF matrix, one view block at a time.
//!
//! The full matrix is never formed, nor is a whole view block: every pass reads view v's
//! values in chunks of [`CHUNK`] texels, writes each chunk centered and column-major
//! (`CHUNK × lights·3`, f32, in cache) and multiplies it with the part of a small matrix that
//! belongs to view v. Passes: `Y = X Ω` together with the column sums (the mean enters `Y` as a
//! rank-one correction), `2 q` power iterations, `B = Qᵀ X`, weights; `3 + 2 q` in all.
//!
//! With a weighted mask, undefined entries are zero in the first fit; each EM round (Roweis
//! 1998) imputes them by the current reconstruction `mean + w_t · basis_v`, refits the mean and
//! the components and re-solves the weights by least squares over the defined views. The
//! imputed entries are never written: they are a rank-k term, so their part of every product is
//! added as small products of the weights with the basis (`W_U (B_v R_v)`, `B_vᵀ (W_Uᵀ Q_U)`
//! over the undefined texels U of view v), and the mean of the completed matrix follows from
//! the sums of the first pass. A round is warm started: its range is the previous round's
//! `k + p` right singular vectors (one subspace iteration of the completed matrix per round,
//! so rounds refine rather than restart), and its product with the data is the previous
//! weights pass (which multiplies by all `k + p` of them, not only the `k` components). Each
//! round costs 2 passes: `B = Qᵀ X` and the weights. Rounds stop after `em_iterations`, or
//! after a round that lowered the squared residual over the defined entries,
//! `‖C_def‖² − Σ_t r_t · w_t` (from the first pass's sums of squares and the least-squares
//! right-hand sides), by less than `em_tolerance` of its previous value.
//!
//! Why this and not the first version (a full randomized SVD per EM round, undefined entries
//! imputed one scalar `w_t · B_v[:, j]` at a time): on a 81 × 81 × 64² input with 20 % of the
//! texel-views undefined, that imputation loop was 65 % of the encode time (k d multiply-adds
//! per undefined entry and per pass, 24 passes at `em_iterations = 2`). Fit at k = 32, same
//! run: masked 32.3 s → 3.8 s, unmasked 2.1 s → 1.2 s, at a lower masked error (BENCHMARKS.md,
//! "pca-global on masked input and randomized_svd anchor").
//!
//! `X R` runs in parallel over spans of [`SPAN`] texels (one product per span and view, its rows
//! summed over the views in view order), `Xᵀ Q` over the views (each view's [`CHUNK`] products
//! summed in chunk order), so the
//! result is deterministic for a seed whatever the number of threads. Each pass converts and
//! transposes the stored values once ([`btf_codec::layout`], f16 converted in registers); its
//! light runs are 6 kB (f16 spans), which the hardware prefetcher follows: a software prefetch
//! 4 runs ahead, as in `tucker`, measured no gain at k = 32 (BENCHMARKS.md).

use btf_codec::EncodeInput;
use btf_codec::layout::{deinterleave_rgb, deinterleave_rgb_f16};
use btf_core::Storage;
use btf_core::rng::SplitMix64;
use codec_pca_view::linalg::{LinalgError, fix_signs, orthonormalize, thin_svd_u, to_f32};
use codec_pca_view::{LinearModel, MaskMode};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;
use std::time::Instant;

/// Views of an EM round's imputed-rows update handled in parallel per batch (bounds memory to
/// BATCH per-view products of `undefined texels × (k + p)` f32).
pub const BATCH: usize = 4;

/// Texels per chunk of a view block: the unit of `Xᵀ Q`'s products and of every partial sum
/// over texels (`CHUNK × lights · 3` f32: 249 kB at 81 lights).
pub const CHUNK: usize = 256;

/// Texels transposed at once (`X R` multiplies a span at once, `Xᵀ Q` its [`CHUNK`]s one by
/// one; a row of `X R` is the same arithmetic either way): per light a run of
/// `3 · SPAN` contiguous values, long enough for the hardware prefetchers (at 256 texels the
/// passes stalled on the first loads of each light's run: perf at 256², 81 × 81).
pub const SPAN: usize = 4 * CHUNK;

/// A fitted global PCA.
#[derive(Debug, Clone)]
pub struct GlobalModel {
    /// Mean ABRDF (`views · lights · 3`), orthonormal components as rows (`k × views · lights ·
    /// 3`) and weights (`texels × k`).
    pub linear: LinearModel,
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
    /// Most EM rounds after the first fit (weighted mode with a mask only): undefined entries
    /// are re-imputed by the current reconstruction and the PCA is refitted.
    pub em_iterations: usize,
    /// EM stops after a round that lowered the squared residual over the defined entries by
    /// less than this fraction of its previous value (0: run all `em_iterations` rounds).
    pub em_tolerance: f64,
    /// Seed of the Gaussian test matrix.
    pub seed: u64,
}

/// Where the time of one [`fit_profiled`] went (wall-clock seconds).
#[derive(Debug, Clone, Default)]
pub struct FitProfile {
    /// Passes over the data.
    pub passes: usize,
    /// Seconds in passes over the data (chunk transposition, products, imputed terms, sums).
    pub pass_s: f64,
    /// Seconds in the small dense factorizations (QR of the sketches, SVD of `Bᵀ`).
    pub factor_s: f64,
    /// Seconds in the per-texel least squares of masked texels and the EM mean updates.
    pub solve_s: f64,
    /// EM rounds run.
    pub em_rounds: usize,
    /// Squared residual over the defined entries after the first fit and after each EM round
    /// (weighted masks only).
    pub em_residuals: Vec<f64>,
}

/// Maps `f` over the views in batches of [`BATCH`] (in parallel inside a batch) and hands each
/// batch's results to `consume` in view order (first view of the batch, results).
fn for_views<T: Send>(
    views: usize,
    f: impl Fn(usize) -> T + Sync,
    mut consume: impl FnMut(usize, Vec<T>),
) {
    let mut start = 0;
    while start < views {
        let end = (start + BATCH).min(views);
        let out: Vec<T> = (start..end).into_par_iter().map(&f).collect();
        consume(start, out);
        start = end;
    }
}

/// The undefined texels of each view (weighted mode with a mask).
struct Holes {
    /// Undefined texel indices of each view, increasing.
    undefined: Vec<Vec<usize>>,
    /// Undefined views of each texel, increasing.
    views_of: Vec<Vec<u32>>,
}

impl Holes {
    fn of(input: &EncodeInput<'_>) -> Holes {
        let s = input.shape();
        let undefined: Vec<Vec<usize>> = (0..s.views)
            .map(|v| {
                (0..s.slice_texels())
                    .filter(|&t| !input.defined(v, t / s.cols, t % s.cols))
                    .collect()
            })
            .collect();
        let mut views_of: Vec<Vec<u32>> = vec![Vec::new(); s.slice_texels()];
        for (v, u) in undefined.iter().enumerate() {
            for &t in u {
                views_of[t].push(v as u32);
            }
        }
        Holes {
            undefined,
            views_of,
        }
    }

    /// Whether texel `t` is defined in view `v`.
    #[cfg(test)]
    fn defined(&self, v: usize, t: usize) -> bool {
        self.undefined[v].binary_search(&t).is_err()
    }

    fn any(&self) -> bool {
        self.undefined.iter().any(|u| !u.is_empty())
    }
}

/// The current imputation of the undefined entries, as centered values: entry (t, v·d + j) of
/// an undefined texel t of view v is `shift[v][j] + weights[t] · basis[v·d + j]`.
struct Imputation<'a> {
    shift: &'a [Vec<f32>],
    weights: &'a Mat<f32>,
    basis: &'a Mat<f32>,
}

/// The model of an EM round, which imputes the next one: weights, basis and the imputed
/// entries' shift (see [`Imputation`]).
struct Model {
    weights: Mat<f32>,
    basis: Mat<f32>,
    shift: Vec<Vec<f32>>,
}

/// The centered data matrix `C` (undefined texels of weighted input: zero, or imputed) as an
/// operator, one pass per product.
struct Data<'a> {
    input: &'a EncodeInput<'a>,
    /// Column means per view (f32, as subtracted).
    means: Vec<Vec<f32>>,
    holes: Option<&'a Holes>,
    imputed: Option<Imputation<'a>>,
}

impl Data<'_> {
    fn dims(&self) -> (usize, usize, usize) {
        let s = self.input.shape();
        (s.views, s.slice_texels(), 3 * s.lights)
    }

    /// Writes the centered rows `t0 .. t0 + rows` of view `v` into `buf`, column-major
    /// (`rows × d`, column stride `rows`); undefined rows (weighted) are zero, non-finite
    /// values `0 − mean`.
    fn chunk(&self, v: usize, t0: usize, rows: usize, buf: &mut [f32]) {
        let s = self.input.shape();
        let (n, lights) = (s.slice_texels(), s.lights);
        let d = 3 * lights;
        let m = &self.means[v];
        let base = v * d * n;
        // The undefined texels of these rows (increasing): zeroed by index, not by a test per
        // texel and light (that loop was 8 % of a masked paper-scale point in perf).
        let zero = self.holes.map_or(&[][..], |h| {
            let u = &h.undefined[v];
            &u[u.partition_point(|&t| t < t0)..u.partition_point(|&t| t < t0 + rows)]
        });
        let out = &mut buf[..rows * d];
        let r = base..base + n * d;
        // f16 is converted per light inside `deinterleave_rgb_f16` (in registers on AVX2).
        match self.input.values.storage() {
            Storage::F32(x) => transpose_chunk(&x[r], n, t0, m, zero, out, deinterleave_rgb),
            Storage::F16(x) => transpose_chunk(&x[r], n, t0, m, zero, out, deinterleave_rgb_f16),
        }
    }

    /// `Σ_v C_v R_v` (`n × m`, f64) for `r` (`cols × m`). With `defined_only`, undefined
    /// entries count as zero even when imputed.
    fn times(&self, r: MatRef<'_, f32>, defined_only: bool) -> Mat<f64> {
        self.times_and_sums(r, defined_only, false).0
    }

    /// [`Data::times`], and with `sums` the sum and sum of squares of every column of each
    /// view over its kept texels (of the chunks as multiplied: meant for zero means).
    ///
    /// Parallel over spans of [`SPAN`] texels, multiplied [`CHUNK`] texels at a time: a chunk's
    /// rows of the product are summed over the views in view order (f32 products added in
    /// f64), so no texels × m product per view is held and no threads wait on a batch. The
    /// per-view sums are summed over the chunks in chunk order. Both orders are fixed: the
    /// result does not depend on the threads.
    fn times_and_sums(
        &self,
        r: MatRef<'_, f32>,
        defined_only: bool,
        sums: bool,
    ) -> (Mat<f64>, Vec<ViewSums>) {
        let (views, n, d) = self.dims();
        let m = r.ncols();
        let imputed: Option<Vec<ImputedRows>> = match (&self.imputed, self.holes, defined_only) {
            (Some(imp), Some(h), false) => Some(
                (0..views)
                    .into_par_iter()
                    .map(|v| impute_times(imp, &h.undefined[v], (v, d), r.subrows(v * d, d)))
                    .collect(),
            ),
            _ => None,
        };
        // Per span: its rows of the product, and per chunk of it the per-view column sums.
        let parts: Vec<(Mat<f64>, Vec<ChunkSums>)> = (0..n.div_ceil(SPAN))
            .into_par_iter()
            .map(|c| {
                let (t0, rows) = (c * SPAN, SPAN.min(n - c * SPAN));
                let mut acc = Mat::<f64>::zeros(rows, m);
                let mut part = Mat::<f32>::zeros(rows, m);
                let mut buf = vec![0.0f32; rows * d];
                let blocks = rows.div_ceil(CHUNK);
                let mut span_sums = vec![Vec::with_capacity(if sums { views } else { 0 }); blocks];
                for v in 0..views {
                    self.chunk(v, t0, rows, &mut buf);
                    let x = MatRef::from_column_major_slice(&buf, rows, d);
                    if sums {
                        for (b, block_sums) in span_sums.iter_mut().enumerate() {
                            let (b0, rb) = (b * CHUNK, CHUNK.min(rows - b * CHUNK));
                            block_sums.push(column_sums(x.subrows(b0, rb)));
                        }
                    }
                    // One product for the span: each row's arithmetic is that of its own
                    // texel, whatever the rows multiplied with it.
                    let rv = r.subrows(v * d, d);
                    matmul(part.as_mut(), Accum::Replace, x, rv, 1.0f32, Par::Seq);
                    if let (Some(rows_v), Some(h)) = (&imputed, self.holes) {
                        rows_v[v].overwrite(&h.undefined[v], t0, part.as_mut());
                    }
                    add_f64(acc.as_mut(), part.as_ref());
                }
                (acc, span_sums)
            })
            .collect();
        let mut y = Mat::<f64>::zeros(n, m);
        let mut all_sums: Vec<ViewSums> = (0..if sums { views } else { 0 })
            .map(|v| ViewSums {
                sum: vec![0.0; d],
                squares: vec![0.0; d],
                count: self.holes.map_or(n, |h| n - h.undefined[v].len()),
            })
            .collect();
        for (c, (acc, span_sums)) in parts.iter().enumerate() {
            y.as_mut()
                .subrows_mut(c * SPAN, acc.nrows())
                .copy_from(acc.as_ref());
            for block_sums in span_sums {
                for (s, part) in all_sums.iter_mut().zip(block_sums) {
                    for (j, &[sum, sq]) in part.iter().enumerate() {
                        s.sum[j] += sum;
                        s.squares[j] += sq;
                    }
                }
            }
        }
        (y, all_sums)
    }

    /// `Σ_v C_vᵀ Q` stacked by view (`cols × m`, f64) for `q` (`n × m`).
    fn transpose_times(&self, q: MatRef<'_, f32>) -> Mat<f64> {
        let (views, n, d) = self.dims();
        let m = q.ncols();
        let parts: Vec<Mat<f64>> = (0..views)
            .into_par_iter()
            .map(|v| {
                let mut acc = Mat::<f64>::zeros(d, m);
                let mut part = Mat::<f32>::zeros(d, m);
                let mut buf = vec![0.0f32; SPAN.min(n) * d];
                for t0 in (0..n).step_by(SPAN) {
                    let rows = SPAN.min(n - t0);
                    self.chunk(v, t0, rows, &mut buf);
                    let x = MatRef::from_column_major_slice(&buf[..rows * d], rows, d);
                    for b0 in (0..rows).step_by(CHUNK) {
                        let rb = CHUNK.min(rows - b0);
                        matmul(
                            part.as_mut(),
                            Accum::Replace,
                            x.subrows(b0, rb).transpose(),
                            q.subrows(t0 + b0, rb),
                            1.0f32,
                            Par::Seq,
                        );
                        // Chunk sums added in f64: the rounding does not grow with the texels.
                        add_f64(acc.as_mut(), part.as_ref());
                    }
                }
                if let (Some(imp), Some(h)) = (&self.imputed, self.holes) {
                    impute_transpose_times(imp, &h.undefined[v], (v, d), q, &mut acc);
                }
                acc
            })
            .collect();
        let mut z = Mat::<f64>::zeros(views * d, m);
        for (v, p) in parts.iter().enumerate() {
            z.as_mut().subrows_mut(v * d, d).copy_from(p.as_ref());
        }
        z
    }
}

/// The sum and the sum of squares of each column of the chunk `x` (column-major): f32 partial
/// sums over 8 lanes, added in f64.
fn column_sums(x: MatRef<'_, f32>) -> Vec<[f64; 2]> {
    faer::traits::pulp::Arch::new().dispatch(
        #[inline(always)]
        || {
            (0..x.ncols())
                .map(|j| {
                    let col = x
                        .col(j)
                        .try_as_col_major()
                        .expect("column-major chunk")
                        .as_slice();
                    let (mut sum, mut sq) = ([0.0f32; 8], [0.0f32; 8]);
                    let lanes = col.chunks_exact(8);
                    let tail = lanes.remainder();
                    for c in lanes {
                        for i in 0..8 {
                            sum[i] += c[i];
                            sq[i] += c[i] * c[i];
                        }
                    }
                    for (i, &x) in tail.iter().enumerate() {
                        sum[i] += x;
                        sq[i] += x * x;
                    }
                    let total = |a: [f32; 8]| a.iter().map(|&x| f64::from(x)).sum::<f64>();
                    [total(sum), total(sq)]
                })
                .collect()
        },
    )
}

/// The transposition of `buf.len() / d` texels from `t0` of one view (`lights · texels · 3`)
/// into the column-major `rows × lights·3` chunk `buf`, centered by `m`: per light,
/// `deinterleave` writes the interleaved RGB of consecutive texels to three contiguous
/// columns (non-finite values become `0 − m`). The texels `zero` (indices of the view, in
/// `t0 ..`) are zero.
fn transpose_chunk<T: Copy>(
    view: &[T],
    n: usize,
    t0: usize,
    m: &[f32],
    zero: &[usize],
    buf: &mut [f32],
    deinterleave: impl Fn(&[T], [&mut [f32]; 3], [f32; 3]),
) {
    let d = m.len();
    let rows = buf.len() / d.max(1);
    for (l, cols) in buf.chunks_exact_mut(3 * rows).enumerate() {
        let src = &view[3 * (l * n + t0)..3 * (l * n + t0 + rows)];
        let (c0, rest) = cols.split_at_mut(rows);
        let (c1, c2) = rest.split_at_mut(rows);
        deinterleave(
            src,
            [&mut *c0, &mut *c1, &mut *c2],
            [m[3 * l], m[3 * l + 1], m[3 * l + 2]],
        );
        for &t in zero {
            let i = t - t0;
            c0[i] = 0.0;
            c1[i] = 0.0;
            c2[i] = 0.0;
        }
    }
}

/// `acc += part` in f64 (same shape).
fn add_f64(mut acc: MatMut<'_, f64>, part: MatRef<'_, f32>) {
    for j in 0..acc.ncols() {
        for (a, &p) in acc.as_mut().col_mut(j).iter_mut().zip(part.col(j).iter()) {
            *a += f64::from(p);
        }
    }
}

/// Gathers rows `idx` of `a` (`n × c`) into a `len × c` matrix.
fn gather_rows(a: MatRef<'_, f32>, idx: &[usize]) -> Mat<f32> {
    Mat::<f32>::from_fn(idx.len(), a.ncols(), |i, j| a[(idx[i], j)])
}

/// The imputed entries' rows of `C_v R_v` for the undefined texels `u` of view `v` (of `d`
/// columns): `shift_vᵀ R_v + W_U (B_v R_v)`, one row per texel of `u`.
fn impute_times(
    imp: &Imputation<'_>,
    u: &[usize],
    (v, d): (usize, usize),
    rv: MatRef<'_, f32>,
) -> ImputedRows {
    let m = rv.ncols();
    if u.is_empty() {
        return ImputedRows(Mat::zeros(0, m));
    }
    let bv = imp.basis.as_ref().subcols(v * d, d);
    let mut br = Mat::<f32>::zeros(bv.nrows(), m);
    matmul(br.as_mut(), Accum::Replace, bv, rv, 1.0f32, Par::Seq);
    let shift = MatRef::from_row_major_slice(&imp.shift[v], 1, d);
    let mut sr = Mat::<f32>::zeros(1, m);
    matmul(sr.as_mut(), Accum::Replace, shift, rv, 1.0f32, Par::Seq);
    let wu = gather_rows(imp.weights.as_ref(), u);
    let mut out = Mat::<f32>::zeros(u.len(), m);
    matmul(
        out.as_mut(),
        Accum::Replace,
        wu.as_ref(),
        br.as_ref(),
        1.0f32,
        Par::Seq,
    );
    for j in 0..m {
        for x in out.col_as_slice_mut(j) {
            *x += sr[(0, j)];
        }
    }
    ImputedRows(out)
}

/// One view's imputed rows of a product ([`impute_times`]), row i for its i-th undefined texel.
struct ImputedRows(Mat<f32>);

impl ImputedRows {
    /// Overwrites the rows of `part` (the product's rows `t0 ..`) that belong to the undefined
    /// texels `u` (increasing) by their imputed rows.
    fn overwrite(&self, u: &[usize], t0: usize, mut part: MatMut<'_, f32>) {
        let rows = part.nrows();
        let (a, b) = (
            u.partition_point(|&t| t < t0),
            u.partition_point(|&t| t < t0 + rows),
        );
        for j in 0..part.ncols() {
            let col = self.0.col_as_slice(j);
            for i in a..b {
                part[(u[i] - t0, j)] = col[i];
            }
        }
    }
}

/// Adds the imputed entries' part of `C_vᵀ Q`: `shift_v (Σ_U q_t)ᵀ + B_vᵀ (W_Uᵀ Q_U)` (view `v`
/// of `d` columns).
fn impute_transpose_times(
    imp: &Imputation<'_>,
    u: &[usize],
    (v, d): (usize, usize),
    q: MatRef<'_, f32>,
    acc: &mut Mat<f64>,
) {
    if u.is_empty() {
        return;
    }
    let m = q.ncols();
    let qu = gather_rows(q, u);
    let wu = gather_rows(imp.weights.as_ref(), u);
    let mut g = Mat::<f32>::zeros(wu.ncols(), m);
    matmul(
        g.as_mut(),
        Accum::Replace,
        wu.as_ref().transpose(),
        qu.as_ref(),
        1.0f32,
        Par::Seq,
    );
    let bv = imp.basis.as_ref().subcols(v * d, d);
    let mut part = Mat::<f32>::zeros(d, m);
    matmul(
        part.as_mut(),
        Accum::Replace,
        bv.transpose(),
        g.as_ref(),
        1.0f32,
        Par::Seq,
    );
    for j in 0..m {
        let sum: f64 = (0..u.len()).map(|i| f64::from(qu[(i, j)])).sum();
        for (i, a) in acc.col_as_slice_mut(j).iter_mut().enumerate() {
            *a += f64::from(part[(i, j)]) + f64::from(imp.shift[v][i]) * sum;
        }
    }
}

/// One chunk's `[sum, sum of squares]` of every column, per view (in view order).
type ChunkSums = Vec<Vec<[f64; 2]>>;

/// Column sums of one view over its defined texels.
struct ViewSums {
    /// Sum of each column.
    sum: Vec<f64>,
    /// Sum of the squares of each column.
    squares: Vec<f64>,
    /// Texels summed.
    count: usize,
}

/// Fits the global PCA of `input` (see the module docs). A range sketch that is not finite or
/// whose SVD fails is an error.
pub fn fit(input: &EncodeInput<'_>, st: FitSettings) -> Result<GlobalModel, LinalgError> {
    fit_profiled(input, st).map(|(m, _)| m)
}

/// [`fit`], with where its time went.
pub fn fit_profiled(
    input: &EncodeInput<'_>,
    st: FitSettings,
) -> Result<(GlobalModel, FitProfile), LinalgError> {
    let s = input.shape();
    let (views, n, d) = (s.views, s.slice_texels(), 3 * s.lights);
    let cols = views * d;
    let k = st.components.min(n).min(cols).max(1);
    let l = (st.components + st.oversampling).min(n).min(cols).max(k);
    let weighted = input.mask.is_some() && st.mask == MaskMode::Weighted;
    let holes = weighted.then(|| Holes::of(input));
    let holes = holes.as_ref();
    let em_rounds = if holes.is_some_and(Holes::any) {
        st.em_iterations
    } else {
        0
    };
    let mut prof = FitProfile::default();
    let timed = |prof: &mut FitProfile, what: usize, t: Instant| match what {
        0 => {
            prof.passes += 1;
            prof.pass_s += t.elapsed().as_secs_f64();
        }
        1 => prof.factor_s += t.elapsed().as_secs_f64(),
        _ => prof.solve_s += t.elapsed().as_secs_f64(),
    };

    let f32_means = |m: &[Vec<f64>]| -> Vec<Vec<f32>> {
        m.iter()
            .map(|v| v.iter().map(|&x| x as f32).collect())
            .collect()
    };

    let mut rng = SplitMix64::new(st.seed);
    let mut omega = Mat::<f32>::zeros(cols, l);
    for j in 0..l {
        for i in 0..cols {
            omega[(i, j)] = rng.normal() as f32;
        }
    }
    // The small factorizations run sequentially: the products around them are already
    // parallel over views.
    let orth = |y: Mat<f64>| to_f32(orthonormalize(y.as_ref(), Par::Seq).as_ref());

    // Pass 1: the range sketch of the uncentered data, Y = X Ω, and the column sums of every
    // view over its defined texels; then centering as a rank-one correction, Y −= Σ_v 1_v μ_vᵀ
    // Ω_v (1_v: the texels defined in view v). Y only seeds the range finder, so the f32
    // cancellation of the uncentered product (relative 1e-7 of the mean's part) is immaterial.
    let t = Instant::now();
    let raw = Data {
        input,
        means: vec![vec![0.0f32; d]; views],
        holes,
        imputed: None,
    };
    let (mut y, sums) = raw.times_and_sums(omega.as_ref(), false, true);
    drop(raw);
    let mut means: Vec<Vec<f64>> = sums
        .iter()
        .map(|s| s.sum.iter().map(|&x| x / s.count.max(1) as f64).collect())
        .collect();
    let mean_parts: Vec<Vec<f64>> = (0..views)
        .map(|v| {
            (0..l)
                .map(|j| {
                    (0..d)
                        .map(|i| means[v][i] * f64::from(omega[(v * d + i, j)]))
                        .sum()
                })
                .collect()
        })
        .collect();
    let mut total = vec![0.0f64; l];
    for part in &mean_parts {
        for (a, b) in total.iter_mut().zip(part) {
            *a += b;
        }
    }
    for (j, &c) in total.iter().enumerate() {
        for x in y.col_as_slice_mut(j) {
            *x -= c;
        }
    }
    if let Some(h) = holes {
        for (v, u) in h.undefined.iter().enumerate() {
            for (j, &c) in mean_parts[v].iter().enumerate() {
                let col = y.col_as_slice_mut(j);
                for &t in u {
                    col[t] += c;
                }
            }
        }
    }
    timed(&mut prof, 0, t);
    // The first fit: undefined entries zero (the defined mean imputed).
    let data = Data {
        input,
        means: f32_means(&means),
        holes,
        imputed: None,
    };
    let t = Instant::now();
    let mut q = orth(y);
    timed(&mut prof, 1, t);
    for _ in 0..st.power_iterations {
        let t = Instant::now();
        let zt = data.transpose_times(q.as_ref());
        timed(&mut prof, 0, t);
        let t = Instant::now();
        let z = orth(zt);
        timed(&mut prof, 1, t);
        let t = Instant::now();
        let y = data.times(z.as_ref(), false);
        timed(&mut prof, 0, t);
        let t = Instant::now();
        q = orth(y);
        timed(&mut prof, 1, t);
    }
    drop(data);
    // The model of the previous round (weights, basis, imputed shift): None in the first fit.
    let mut prev: Option<Model> = None;
    for round in 0..=em_rounds {
        let data = Data {
            input,
            means: f32_means(&means),
            holes,
            imputed: prev.as_ref().map(|m| Imputation {
                shift: &m.shift,
                weights: &m.weights,
                basis: &m.basis,
            }),
        };
        // B = Qᵀ C (l × cols) = (Cᵀ Q)ᵀ; its right singular vectors are the components.
        let t = Instant::now();
        let bt = data.transpose_times(q.as_ref());
        timed(&mut prof, 0, t);
        let t = Instant::now();
        let (range, sv) = right_singular_vectors(bt.as_ref(), k)?;
        timed(&mut prof, 1, t);
        let last = round == em_rounds;
        // Weights: projection, or per-texel least squares over the defined views (the
        // right-hand side then sums over defined entries only). Before an EM round the same
        // pass multiplies by all l singular vectors: the next round's range sketch.
        let t = Instant::now();
        let rhs = data.times(
            range.as_ref().subcols(0, if last { k } else { l }),
            weighted,
        );
        timed(&mut prof, 0, t);
        drop(data);
        let basis = range.as_ref().subcols(0, k).transpose().to_owned();
        let t = Instant::now();
        let weights = match holes {
            Some(h) => masked_least_squares(h, &basis, rhs.as_ref().subcols(0, k), d),
            None => to_f32(rhs.as_ref().subcols(0, k)),
        };
        // EM: the residual over the defined entries, ‖C_def‖² − Σ_t r_t · w_t (w_t solves the
        // normal equations G_t w_t = r_t), and the stopping rule on its relative decrease.
        let mut converged = false;
        if em_rounds > 0 {
            let centered: f64 = (0..views)
                .map(|v| {
                    let s = &sums[v];
                    (0..d)
                        .map(|j| {
                            let m = means[v][j];
                            s.squares[j] - 2.0 * m * s.sum[j] + s.count as f64 * m * m
                        })
                        .sum::<f64>()
                })
                .sum();
            let fitted: f64 = (0..k)
                .map(|q| {
                    rhs.col_as_slice(q)
                        .iter()
                        .zip(weights.col_as_slice(q))
                        .map(|(&r, &w)| r * f64::from(w))
                        .sum::<f64>()
                })
                .sum();
            let residual = (centered - fitted).max(0.0);
            if let Some(&before) = prof.em_residuals.last() {
                converged =
                    before - residual <= st.em_tolerance * before || residual <= 1e-12 * centered;
            }
            prof.em_residuals.push(residual);
            prof.em_rounds = round;
        }
        timed(&mut prof, 2, t);
        if last || converged {
            let model = GlobalModel {
                linear: LinearModel {
                    mean: means.iter().flatten().map(|&m| m as f32).collect(),
                    basis,
                    weights,
                },
                singular_values: sv,
            };
            return Ok((model, prof));
        }
        let h = holes.expect("EM rounds need holes");
        // EM: the mean of the completed matrix, from the defined sums and the imputed values
        // `mean_v + w_t · basis_v` at the undefined texels.
        let t = Instant::now();
        let new_means: Vec<Vec<f64>> = (0..views)
            .into_par_iter()
            .map(|v| {
                let u = &h.undefined[v];
                // Column by column (the weights are column-major): the same sums in the same
                // order as texel by texel, without a cache miss per weight.
                let wsum: Vec<f64> = (0..k)
                    .map(|q| {
                        let col = weights.col_as_slice(q);
                        u.iter().fold(0.0f64, |w, &t| w + f64::from(col[t]))
                    })
                    .collect();
                (0..d)
                    .map(|j| {
                        let bw: f64 = (0..k)
                            .map(|q| wsum[q] * f64::from(basis[(q, v * d + j)]))
                            .sum();
                        (sums[v].sum[j] + u.len() as f64 * means[v][j] + bw) / n as f64
                    })
                    .collect()
            })
            .collect();
        // The range sketch of the completed matrix centered by the new mean, from the
        // defined product P = C_def V: Y = P − 1 Δᵀ + Σ_{v undefined at t} w_t (B_v V_v), with
        // δ_v = new − old mean and Δ = Σ_v δ_vᵀ V_v.
        let mut y = rhs;
        let mut delta = vec![0.0f64; l];
        for v in 0..views {
            for (j, dl) in delta.iter_mut().enumerate() {
                *dl += (0..d)
                    .map(|i| (new_means[v][i] - means[v][i]) * f64::from(range[(v * d + i, j)]))
                    .sum::<f64>();
            }
        }
        for (j, dl) in delta.iter().enumerate() {
            for x in y.col_as_slice_mut(j) {
                *x -= dl;
            }
        }
        for_views(
            views,
            |v| {
                let u = &h.undefined[v];
                let mut bvv = Mat::<f32>::zeros(k, l);
                matmul(
                    bvv.as_mut(),
                    Accum::Replace,
                    basis.as_ref().subcols(v * d, d),
                    range.as_ref().subrows(v * d, d),
                    1.0f32,
                    Par::Seq,
                );
                let wu = gather_rows(weights.as_ref(), u);
                let mut out = Mat::<f32>::zeros(u.len(), l);
                matmul(
                    out.as_mut(),
                    Accum::Replace,
                    wu.as_ref(),
                    bvv.as_ref(),
                    1.0f32,
                    Par::Seq,
                );
                out
            },
            |start, parts| {
                // Columns in parallel; each entry still sums the views in view order.
                y.par_col_chunks_mut(1)
                    .enumerate()
                    .for_each(|(j, mut col)| {
                        let col = col.as_mut().col_mut(0);
                        let col = col.try_as_col_major_mut().expect("a column");
                        let col = col.as_slice_mut();
                        for (i, out) in parts.iter().enumerate() {
                            let o = out.col_as_slice(j);
                            for (r, &t) in h.undefined[start + i].iter().enumerate() {
                                col[t] += f64::from(o[r]);
                            }
                        }
                    });
            },
        );
        timed(&mut prof, 2, t);
        let t = Instant::now();
        q = orth(y);
        timed(&mut prof, 1, t);
        // The imputed entries relative to the new mean: old mean − new mean + w_t · basis_v.
        let shift: Vec<Vec<f32>> = (0..views)
            .map(|v| {
                (0..d)
                    .map(|j| (means[v][j] - new_means[v][j]) as f32)
                    .collect()
            })
            .collect();
        means = new_means;
        prev = Some(Model {
            weights,
            basis,
            shift,
        });
    }
    unreachable!("the last round returns")
}

/// The `l` leading right singular vectors of `B = btᵀ` as the columns of a `cols × l` matrix
/// (the first `k` with the sign convention of [`fix_signs`]) and the `k` leading singular
/// values. `bt` is `cols × l`, so these are its left singular vectors (thin SVD, sequential).
fn right_singular_vectors(
    bt: MatRef<'_, f64>,
    k: usize,
) -> Result<(Mat<f32>, Vec<f64>), LinalgError> {
    let (cols, l) = bt.shape();
    let (u, sv) = thin_svd_u(bt, Par::Seq)?;
    let mut rows = Mat::<f64>::from_fn(k, cols, |q, j| u[(j, q)]);
    if (0..k).any(|q| (0..cols).any(|j| !rows[(q, j)].is_finite())) {
        return Err(LinalgError::NoConvergence {
            what: "SVD",
            rows: cols,
            cols: l,
        });
    }
    fix_signs(&mut rows);
    let range = Mat::<f32>::from_fn(cols, u.ncols(), |j, q| {
        (if q < k { rows[(q, j)] } else { u[(j, q)] }) as f32
    });
    Ok((range, sv[..k].to_vec()))
}

/// Index of entry (i, j), j ≤ i, of a packed lower triangle.
fn tri(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// Per texel with undefined views: solves `(Σ_{v defined} B_v B_vᵀ + λ I) w = rhs`, where `rhs`
/// (the projection with undefined entries zero) already sums over defined views only.
/// λ = 1e-6. The Gram over the defined views is the Gram over all views minus those over the
/// undefined ones when these are fewer (most texels are defined in most views); Grams are
/// packed lower triangles.
fn masked_least_squares(
    holes: &Holes,
    basis: &Mat<f32>,
    rhs: MatRef<'_, f64>,
    d: usize,
) -> Mat<f32> {
    let k = basis.nrows();
    let views = holes.undefined.len();
    let n = rhs.nrows();
    let packed = k * (k + 1) / 2;
    // Gram of each view's slice of the basis (packed k × k).
    let grams: Vec<Vec<f64>> = (0..views)
        .into_par_iter()
        .map(|v| {
            let b = to_f64_rows(basis.as_ref().subcols(v * d, d));
            let mut g = vec![0.0f64; packed];
            for i in 0..k {
                for j in 0..=i {
                    g[tri(i, j)] = b[i].iter().zip(&b[j]).map(|(x, y)| x * y).sum();
                }
            }
            g
        })
        .collect();
    let mut all = vec![0.0f64; packed];
    for g in &grams {
        for (a, b) in all.iter_mut().zip(g) {
            *a += b;
        }
    }
    let undefined_views = &holes.views_of;
    // Texels in blocks; inside a block, one factorization per distinct set of undefined views
    // (texels that share one share the Gram), then one solve per texel.
    const BLOCK: usize = 2048;
    let mut out = vec![0.0f32; n * k];
    out.par_chunks_mut(BLOCK * k)
        .enumerate()
        .for_each(|(b, rows)| {
            let t0 = b * BLOCK;
            let len = rows.len() / k.max(1);
            let mut group_of: std::collections::HashMap<&[u32], usize> =
                std::collections::HashMap::new();
            let mut first: Vec<usize> = Vec::new();
            let group: Vec<usize> = (t0..t0 + len)
                .map(|t| {
                    let und = undefined_views[t].as_slice();
                    if und.is_empty() {
                        return usize::MAX;
                    }
                    *group_of.entry(und).or_insert_with(|| {
                        first.push(t);
                        first.len() - 1
                    })
                })
                .collect();
            let factors: Vec<Option<Vec<f64>>> = first
                .iter()
                .map(|&t| {
                    let mut g = vec![0.0f64; packed];
                    gram_of_defined(&mut g, &all, &grams, &undefined_views[t]);
                    for q in 0..k {
                        g[tri(q, q)] += 1e-6;
                    }
                    cholesky(&mut g, k).then_some(g)
                })
                .collect();
            let mut r = vec![0.0f64; k];
            for (i, w) in rows.chunks_exact_mut(k).enumerate() {
                let t = t0 + i;
                for (q, x) in r.iter_mut().enumerate() {
                    *x = rhs[(t, q)];
                }
                if group[i] != usize::MAX {
                    match &factors[group[i]] {
                        Some(l) => cholesky_solve(l, &mut r, k),
                        None => r.fill(0.0),
                    }
                }
                for (o, &x) in w.iter_mut().zip(&r) {
                    *o = x as f32;
                }
            }
        });
    Mat::<f32>::from_fn(n, k, |t, q| out[t * k + q])
}

/// The rows of `m` as f64 vectors.
fn to_f64_rows(m: MatRef<'_, f32>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| f64::from(m[(i, j)])).collect())
        .collect()
}

/// `g = Σ_{v ∉ undefined} grams[v]`: `all` minus the undefined views' Grams when they are
/// fewer than half, else the sum over the defined views (`undefined` increasing).
fn gram_of_defined(g: &mut [f64], all: &[f64], grams: &[Vec<f64>], undefined: &[u32]) {
    faer::traits::pulp::Arch::new().dispatch(
        #[inline(always)]
        || {
            if undefined.len() * 2 < grams.len() {
                g.copy_from_slice(all);
                for &v in undefined {
                    for (a, b) in g.iter_mut().zip(&grams[v as usize]) {
                        *a -= b;
                    }
                }
            } else {
                g.fill(0.0);
                let mut next = undefined.iter().peekable();
                for (v, gv) in grams.iter().enumerate() {
                    if next.next_if(|&&u| u as usize == v).is_some() {
                        continue;
                    }
                    for (a, b) in g.iter_mut().zip(gv) {
                        *a += b;
                    }
                }
            }
        },
    )
}

/// The Cholesky factor `L` (`g = L Lᵀ`) of a symmetric positive definite `k × k` `g`, in
/// place (packed lower triangles); false if a pivot is not positive.
fn cholesky(g: &mut [f64], k: usize) -> bool {
    faer::traits::pulp::Arch::new().dispatch(
        #[inline(always)]
        || {
            for j in 0..k {
                let (head, tail) = g.split_at_mut(tri(j, 0) + j);
                let row_j = &head[tri(j, 0)..];
                let diag = tail[0] - row_j.iter().map(|x| x * x).sum::<f64>();
                if diag.is_nan() || diag <= 0.0 {
                    return false;
                }
                let diag = diag.sqrt();
                tail[0] = diag;
                for i in j + 1..k {
                    let (upper, lower) = g.split_at_mut(tri(i, 0));
                    let row_j = &upper[tri(j, 0)..tri(j, 0) + j];
                    let row_i = &mut lower[..=j];
                    let dot: f64 = row_i[..j].iter().zip(row_j).map(|(x, y)| x * y).sum();
                    row_i[j] = (row_i[j] - dot) / diag;
                }
            }
            true
        },
    )
}

/// Solves `L Lᵀ x = b` in place for the packed Cholesky factor `l`; `b` becomes zeros if the
/// solution is not finite.
fn cholesky_solve(l: &[f64], b: &mut [f64], k: usize) {
    for i in 0..k {
        let row = &l[tri(i, 0)..tri(i, 0) + i + 1];
        let dot: f64 = row[..i].iter().zip(&b[..i]).map(|(x, y)| x * y).sum();
        b[i] = (b[i] - dot) / row[i];
    }
    for i in (0..k).rev() {
        let mut x = b[i];
        for p in i + 1..k {
            x -= l[tri(p, i)] * b[p];
        }
        b[i] = x / l[tri(i, i)];
    }
    if !b.iter().all(|x| x.is_finite()) {
        b.fill(0.0);
    }
}

/// Solves `g x = b` in place for a symmetric positive definite `k × k` `g` given as a packed
/// lower triangle (overwritten by its Cholesky factor); `b` becomes zeros if a pivot is not
/// positive or the solution is not finite.
#[cfg(test)]
fn solve_spd(g: &mut [f64], b: &mut [f64], k: usize) {
    if cholesky(g, k) {
        cholesky_solve(g, b, k);
    } else {
        b.fill(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_codec::fixtures;
    use btf_core::BtfShape;

    /// The dense centered matrix `C` of `data` (`n × cols`, f64), undefined entries imputed.
    fn dense(data: &Data<'_>) -> Mat<f64> {
        let (views, n, d) = data.dims();
        let s = data.input.shape();
        let mut c = Mat::<f64>::zeros(n, views * d);
        for v in 0..views {
            let x = data.input.view_f32(v, Some(0.0));
            for t in 0..n {
                let defined = data.holes.is_none_or(|h| h.defined(v, t));
                for j in 0..d {
                    let (l, ch) = (j / 3, j % 3);
                    c[(t, v * d + j)] = if defined {
                        f64::from(x[3 * (l * n + t) + ch] - data.means[v][j])
                    } else if let Some(imp) = &data.imputed {
                        f64::from(imp.shift[v][j])
                            + (0..imp.basis.nrows())
                                .map(|q| {
                                    f64::from(imp.weights[(t, q)])
                                        * f64::from(imp.basis[(q, v * d + j)])
                                })
                                .sum::<f64>()
                    } else {
                        0.0
                    };
                }
            }
        }
        assert_eq!(s.views, views);
        c
    }

    #[test]
    fn products_with_imputed_entries_match_the_dense_matrix() {
        // 600 texels: three chunks, the last one short.
        let shape = BtfShape::new(3, 2, 20, 30).unwrap();
        let mut f = fixtures::smooth(shape);
        f.mask_out(|v, r, c| (r * 7 + c * 3 + v * 5) % 4 == 0, 1e3);
        let input = f.input().unwrap();
        let holes = Holes::of(&input);
        let (views, n, d) = (3, 600, 6);
        let mut rng = SplitMix64::new(5);
        let mut gauss = |r: usize, c: usize| Mat::<f32>::from_fn(r, c, |_, _| rng.normal() as f32);
        let (weights, basis) = (gauss(n, 2), gauss(2, views * d));
        let (r, q) = (gauss(views * d, 4), gauss(n, 4));
        let shift: Vec<Vec<f32>> = (0..views)
            .map(|v| (0..d).map(|j| 0.1 * (v * d + j) as f32 - 0.5).collect())
            .collect();
        let means: Vec<Vec<f32>> = (0..views)
            .map(|v| (0..d).map(|j| 0.3 + 0.01 * (v + j) as f32).collect())
            .collect();
        let close = |a: MatRef<'_, f64>, b: MatRef<'_, f64>| {
            let scale = b.norm_max().max(1.0);
            (0..a.nrows())
                .all(|i| (0..a.ncols()).all(|j| (a[(i, j)] - b[(i, j)]).abs() < 1e-4 * scale))
        };
        let mut zero_imputed = None;
        for imputed in [false, true] {
            let data = Data {
                input: &input,
                means: means.clone(),
                holes: Some(&holes),
                imputed: imputed.then(|| Imputation {
                    shift: &shift,
                    weights: &weights,
                    basis: &basis,
                }),
            };
            let c = dense(&data);
            let y = data.times(r.as_ref(), false);
            let z = data.transpose_times(q.as_ref());
            assert!(
                close(y.as_ref(), (&c * to64(&r)).as_ref()),
                "times, imputed {imputed}"
            );
            let want_z = c.transpose() * to64(&q);
            assert!(
                close(z.as_ref(), want_z.as_ref()),
                "transpose, imputed {imputed}"
            );
            // defined_only: the imputed entries count as zero.
            match &zero_imputed {
                None => zero_imputed = Some(y),
                Some(y0) => assert!(close(data.times(r.as_ref(), true).as_ref(), y0.as_ref())),
            }
        }
        // The uncentered first pass: sums over the defined texels, as the dense means.
        let raw = Data {
            input: &input,
            means: vec![vec![0.0; d]; views],
            holes: Some(&holes),
            imputed: None,
        };
        let (_, sums) = raw.times_and_sums(r.as_ref(), false, true);
        for (v, sv) in sums.iter().enumerate() {
            let x = input.view_f32(v, Some(0.0));
            assert_eq!(sv.count, n - holes.undefined[v].len());
            for j in 0..d {
                let (l, ch) = (j / 3, j % 3);
                let (mut s, mut s2) = (0.0f64, 0.0f64);
                for t in (0..n).filter(|&t| holes.defined(v, t)) {
                    let y = f64::from(x[3 * (l * n + t) + ch]);
                    s += y;
                    s2 += y * y;
                }
                assert!((sv.sum[j] - s).abs() < 1e-4 * s.abs().max(1.0));
                assert!((sv.squares[j] - s2).abs() < 1e-4 * s2.max(1.0));
            }
        }
    }

    fn to64(m: &Mat<f32>) -> Mat<f64> {
        Mat::<f64>::from_fn(m.nrows(), m.ncols(), |i, j| f64::from(m[(i, j)]))
    }

    #[test]
    fn cholesky_solves_a_known_system() {
        // [[4, 2], [2, 3]] x = [2, 1] → x = [0.5, 0] (packed lower triangle 4; 2, 3).
        let (mut g, mut x) = (vec![4.0, 2.0, 3.0], vec![2.0, 1.0]);
        solve_spd(&mut g, &mut x, 2);
        assert!((x[0] - 0.5).abs() < 1e-12 && x[1].abs() < 1e-12);
        let (mut bad, mut y) = (vec![0.0; 3], vec![1.0, 1.0]);
        solve_spd(&mut bad, &mut y, 2);
        assert_eq!(y, vec![0.0, 0.0]);
        // A 3 × 3 system against its known solution.
        let (mut g, mut x) = (vec![4.0, 12.0, 37.0, -16.0, -43.0, 98.0], vec![0.0; 3]);
        let want = [1.0, -2.0, 0.5];
        let full = [
            [4.0, 12.0, -16.0],
            [12.0, 37.0, -43.0],
            [-16.0, -43.0, 98.0],
        ];
        for (i, row) in full.iter().enumerate() {
            x[i] = row.iter().zip(&want).map(|(a, b)| a * b).sum();
        }
        solve_spd(&mut g, &mut x, 3);
        assert!(
            x.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-10),
            "{x:?}"
        );
    }

    #[test]
    fn gram_of_defined_views_subtracts_or_sums() {
        let grams: Vec<Vec<f64>> = (0..5)
            .map(|v| vec![v as f64, 1.0, 2.0 * v as f64])
            .collect();
        let mut all = vec![0.0; 3];
        for g in &grams {
            for (a, b) in all.iter_mut().zip(g) {
                *a += b;
            }
        }
        let mut g = vec![0.0; 3];
        gram_of_defined(&mut g, &all, &grams, &[1]); // subtracts
        assert_eq!(g, vec![9.0, 4.0, 18.0]);
        gram_of_defined(&mut g, &all, &grams, &[0, 2, 3]); // sums views 1 and 4
        assert_eq!(g, vec![5.0, 2.0, 10.0]);
    }
}
