//! `lpca`: local PCA of a BTF or Flat-BTF (Müller, Meseth and Klein 2003).
//!
//! Every texel's ABRDF (its `views · lights · 3` values, column `(v · lights + l) · 3 + ch`) is
//! assigned to one of `clusters` clusters, and each cluster stores its own PCA: a mean ABRDF
//! and `components` principal components, plus `k` weights per member texel. Decoding view v
//! of texel t in cluster c is `mean_c,v + w_t · basis_c,v` (`k · lights · 3` multiply-adds
//! per texel, in blocks of texels scattered into the view layout), so a view decodes without
//! touching the others.
//!
//! # Clustering
//!
//! As in the paper, texels are first clustered by k-means (k-means++ seeding, then
//! `kmeans_iterations` Lloyd steps), then `iterations` rounds of local PCA: every cluster's
//! PCA is refitted and every texel moves to the cluster whose PCA reconstructs it with the
//! least squared error (`‖x − m_c‖² − ‖B_c (x − m_c)‖²`), until no texel moves. An empty
//! cluster takes the worst-reconstructed texel of a cluster with two or more members.
//!
//! **Reassignment works in a reduced space, on every texel** (no subsample): at paper scale the
//! ABRDF matrix is 65536 × 19683 (5.2 GB as f32), and the errors of every texel under every
//! cluster in the full space would cost `texels · clusters · (k + 1) · views · lights · 3`
//! flops per round. The reduced space is the leading `reduced_dims` right singular subspace of
//! the centered ABRDF matrix, from a randomized SVD (Halko, Martinsson and Tropp 2011; one
//! range-finder pass, no power iteration, [`fit::OVERSAMPLING`] extra directions) streamed
//! over views; k-means, the reduced PCAs and every reassignment run on the texels' `r`
//! coordinates (f64). The distances there are the full-space ones minus what lies outside that
//! subspace, which the clustering ignores.
//!
//! Once the clusters are fixed, each cluster's PCA is fitted **in the full space** by one
//! step of subspace iteration, warm-started with the cluster's reduced-space PCA weights plus
//! [`fit::OVERSAMPLING`] Gaussian directions, and a Rayleigh–Ritz step (see [`fit`](mod@fit)):
//! two more passes over the data. It is the exact PCA whenever the warm start and the 8
//! Gaussian directions together span the range of a cluster's centered ABRDFs: one cluster on
//! a rank-≤k input (tested), any cluster of at most 9 texels, and a singleton cluster, which
//! is stored as its mean (so as many clusters as texels is lossless up to the precision).
//! Otherwise it is one step of subspace iteration from a good start (no further power
//! iterations; the reduced space already holds the dominant directions).
//!
//! Example: `examples/lpca_paper_scale.rs` times encode (wall and CPU seconds) and the decode
//! of one view at paper scale (81 × 81 × 256², 5.2 GB f32) on a synthetic low-rank BTF.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `clusters` | integer | 32 | 1..=65536 and ≤ texels | clusters of texels, one PCA each |
//! | `components` | integer | 8 | 1..=1024 and ≤ views · lights · 3 | principal components per cluster |
//! | `precision` | `"f16"` \| `"f32"` \| `"q8"` | `"f16"` | — | number format of stored means, bases and weights (f16: one f32 scale per stored vector, values in [−1, 1]; q8: 8-bit integers `round(127 · x / scale)` with one f32 scale per vector, half the bytes of f16; the means stay f16) |
//! | `mask` | `"weighted"` \| `"fill"` | `"weighted"` | — | weighted: each cluster's mean of view v from the texels defined in v (the view's mean over all defined texels when none is); undefined values are imputed by the mean (zero after centering) in the reduced space and the PCA fit; a texel with undefined views gets least-squares weights over its defined views, `(Σ_{v defined} B_c,v B_c,vᵀ + 1e-6 I) w = Σ_{v defined} B_c,v (x_v − m_c,v)`, and its undefined views decode to `mean + w · basis`. fill: every value enters as given (e.g. push-pull filled) |
//! | `reduced_dims` | integer | 32 | 1..=1024, capped at min(texels, views · lights · 3) | dimension r of the space the clustering runs in |
//! | `kmeans_iterations` | integer | 4 | 0..=64 | Lloyd steps after k-means++ seeding (stops early when nothing moves) |
//! | `iterations` | integer | 8 | 0..=64 | local-PCA rounds (refit + reassignment by reconstruction error; stops early when no texel moves) |
//! | `transform` | `"linear"` \| `"sqrt"` \| `"cbrt"` | `"linear"` | — | the values clusters and PCAs are fitted to: sqrt fits `sqrt(max(x, 0))` (one copy of the input during the encode) and decodes `max(y, 0)²` (cbrt: the cube root and the cube), so the least-squares error lands where CIELAB sees it (shadows); linear streams keep payload format 1, sqrt and cbrt write format 2 with a transform byte. Measured at 64² (Button, 81 × 81, 32 × 8): ΔE76 −40 % on BTF and −30 % on Flat-BTF input (BENCHMARKS.md, "Value transforms") |
//!
//! The seed of the random matrices and of the k-means++ seeding is
//! [`btf_codec::EncodeInput::seed`] (as for `pca-global`), so an encoding is deterministic;
//! it is byte-identical on any thread count (views are summed in view order).
//!
//! # Payload (format 1, or 2 with a transform; little endian)
//!
//! `u8` format, `u8` precision (0 = f32, 1 = f16, 2 = q8), in format 2 `u8` transform (1 = sqrt, 2 = cbrt),
//! `u32` clusters C, `u32` k; the cluster of every texel (row-major; u8 when C ≤ 256, else
//! u16); then per cluster: its mean per view
//! (`lights · 3` values each), its basis per (component, view) (`lights · 3` values each) and
//! its weights per component (one value per member texel, members in increasing texel order).
//! Every vector is f32 values, or an f32 scale followed by f16 values. The header bytes and
//! the vectors are written and read by `pca-view`'s [`store`](codec_pca_view::store) (this
//! crate depends on `codec-pca-view` for them, for [`Precision`] / [`MaskMode`] and for the
//! dense factorizations in [`linalg`]).
//!
//! # Invariants
//!
//! - Architecture invariant: the decoder checks the indices against C and the payload length
//!   against the shape, C, k and the cluster sizes before allocating the models.
//! - Architecture invariant: no pass holds more than [`fit::BATCH`] views' rows
//!   (`texels × lights · 3` f32 each); the encoder's memory is that plus
//!   `texels · (reduced_dims + 8)` f64 and `clusters · views · lights · 3 · (k + 8)` f64.
//! - Architecture invariant: a non-finite sketch or a failed eigendecomposition is a
//!   [`linalg::LinalgError`], the source of the codec's `CodecError::Backend`.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use codec_lpca::{Lpca, LpcaParams, Precision};
//! let f = fixtures::rank_k(btf_core::BtfShape::new(3, 3, 4, 4).unwrap(), 2, 1);
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let p = LpcaParams { clusters: 2, components: 2, precision: Precision::F32, ..Default::default() };
//! let decoded = Lpca::decode(&Lpca::new(p).unwrap().encode(&input).unwrap()).unwrap();
//! assert!(btf_codec::compare(&f.values, &decoded, None).max_abs < 1e-5);
//! ```

pub mod cluster;
pub mod codec;
pub mod fit;
pub mod linalg;
pub mod params;

pub use codec::{FORMAT, Lpca};
pub use fit::{ClusterModel, FitSettings, LocalModel};
pub use params::{LpcaParams, MaskMode, Precision};
