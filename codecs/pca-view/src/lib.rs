//! `pca-view`: per-view PCA of a BTF or Flat-BTF (Sattler, Sarlette and Klein 2003).
//!
//! For every view v the values form the matrix `X_v` of `texels × (lights · 3)` (one row per
//! texel: its RGB under every light, column `3 l + ch`). The codec stores the mean row, the `k`
//! leading principal components and the weights of every texel:
//! `X_v ≈ 1 · mean_vᵀ + W_v B_v`. The components come from the `(lights·3)²` Gram matrix
//! (faer matmul in f32 over blocks of rows, summed in f64) and a symmetric eigendecomposition
//! in f64; the weights are the projection `W_v = (X_v − mean_v) B_vᵀ`.
//!
//! The crate also exposes [`linalg`] (the PCA numerics), [`store`] (the stored vectors and the
//! payload header) and [`Precision`] / [`MaskMode`], which `pca-global`, `lpca` and `tucker`
//! reuse (the one allowed codec-to-codec dependency).
//!
//! Examples: `examples/throughput.rs` (encode / decode seconds on the smooth fixture) and
//! `examples/pca_bench.rs`, the Rust half of `scripts/pca_bench/run.sh`, which times the same
//! PCA (mean removal + Gram + symmetric eigen + projection) against numpy/LAPACK.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `components` | integer | 8 | 1..=lights · 3 | principal components per view |
//! | `precision` | `"f16"` \| `"f32"` \| `"q8"` | `"f16"` | — | number format of stored mean, basis and weights (f16: one f32 scale per vector, values in [−1, 1]; q8: 8-bit integers `round(127 · x / scale)` with one f32 scale per vector, half the bytes of f16; the means stay f16) |
//! | `mask` | `"weighted"` \| `"fill"` | `"weighted"` | — | weighted: mean and Gram from the defined texels of the view only; the weights of undefined texels are stored as 0, so they decode to the view's mean ABRDF. fill: every texel enters as given (e.g. push-pull filled) |
//! | `transform` | `"linear"` \| `"sqrt"` \| `"cbrt"` | `"linear"` | — | the values each view's PCA is fitted to: sqrt fits `sqrt(max(x, 0))` (one copy of the input during the encode) and decodes `max(y, 0)²` (cbrt: the cube root and the cube), so the least-squares error lands where CIELAB sees it (shadows); linear streams keep payload format 1, sqrt and cbrt write format 2 with a transform byte after the precision (BENCHMARKS.md, "Value transforms") |
//!
//! # Payload (format 1, or 2 with a transform; little endian)
//!
//! `u8` format, `u8` precision (0 = f32, 1 = f16, 2 = q8), in format 2 `u8` transform (1 = sqrt, 2 = cbrt),
//! `u32` k; then per view: the mean (d values), k basis rows (d values each), k weight columns
//! (texels values each), every vector stored as f32 values or as an f32 scale followed by f16
//! values. d = lights · 3.
//!
//! # Invariants
//!
//! - Architecture invariant: a texel is defined or undefined for a whole row of `X_v` (the mask
//!   is per view and texel), so "weighted" PCA is exact PCA over the defined rows.
//! - Architecture invariant: the basis rows are orthonormal and finite even when `k` exceeds the
//!   rank (zero eigenvalues give an orthonormal completion); decode is `mean + W B`, finite.
//! - Architecture invariant: the decoder checks the payload length against the shape and `k`
//!   before allocating anything.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use codec_pca_view::{PcaView, PcaViewParams, Precision};
//! let f = fixtures::rank_k(btf_core::BtfShape::new(2, 3, 4, 4).unwrap(), 2, 1);
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let codec = PcaView::new(PcaViewParams { components: 2, precision: Precision::F32, ..Default::default() }).unwrap();
//! let decoded = PcaView::decode(&codec.encode(&input).unwrap()).unwrap();
//! assert!(btf_codec::compare(&f.values, &decoded, None).max_abs < 1e-5);
//! ```

pub mod codec;
pub mod linalg;
pub mod model;
pub mod params;
pub mod store;

pub use codec::{FORMAT, PcaView, ViewModel, fit_view};
pub use model::LinearModel;
pub use params::{MaskMode, PcaViewParams, Precision};
