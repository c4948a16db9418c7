//! `pca-global`: one PCA over every ABRDF of a BTF or Flat-BTF.
//!
//! The matrix is `X` = `texels × (views · lights · 3)` (one row per texel: its whole ABRDF,
//! column `(v · lights + l) · 3 + ch`), mean row removed. At paper scale it is 65536 × 19683
//! (5.2 GB as f32), so it is never formed: a randomized SVD (Halko, Martinsson and Tropp 2011)
//! streams over view blocks `X_v`, [`fit::CHUNK`] texels at a time (see [`fit`](mod@fit)),
//! with a Gaussian test matrix drawn from [`btf_codec::EncodeInput::seed`] (SplitMix64), so encoding is deterministic. The basis is
//! the `k` leading right singular vectors of `B = Qᵀ X`; the weights are the projections
//! `(X − mean) basisᵀ`, recomputed in a last pass. Decoding view v is
//! `mean_v + weights · basis_v`, a `texels × k × lights·3` product.
//!
//! Numerics (f32 products, f64 factorizations, sign convention) come from
//! [`codec_pca_view::linalg`]: this crate depends on `codec-pca-view` for them (the one
//! allowed codec-to-codec dependency).
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `components` | integer | 16 | 1..=1024 and ≤ min(texels, views · lights · 3) | principal components k |
//! | `oversampling` | integer | 8 | 0..=256 | extra random directions p (the range finder uses k + p) |
//! | `power_iterations` | integer | 2 | 0..=16 | power iterations q (each costs two passes over the data) |
//! | `precision` | `"f16"` \| `"f32"` \| `"q8"` | `"f16"` | — | number format of stored mean, basis and weights (f16: one f32 scale per vector; q8: 8-bit integers `round(127 · x / scale)` with one f32 scale per vector, half the bytes of f16; the means stay f16) |
//! | `mask` | `"weighted"` \| `"fill"` | `"weighted"` | — | weighted: the mean of each column over the texels defined in that view; undefined entries are imputed by the mean (zero after centering) for the SVD, and a texel with undefined views gets least-squares weights over its defined views only, `(Σ_v B_v B_vᵀ + 1e-6 I) w = Σ_v B_v x_v`; its undefined views decode to `mean + w · basis`. fill: every value enters as given |
//! | `em_iterations` | integer | 8 | 0..=32 | most EM-PCA rounds (Roweis 1998) in weighted mode with a mask: undefined entries re-imputed by the current reconstruction, mean, components and weights refitted, warm started from the previous round's range; each round costs 2 more passes; no effect without a mask |
//! | `em_tolerance` | number | 0.001 | 0..=1 | EM stops after a round that lowered the squared residual over the defined entries by less than this fraction of its previous value (0: always `em_iterations` rounds). Measured (81 × 81 × 64², 20 % of the texel-views undefined): 2, 4, 7, 7 rounds at k = 1, 8, 16, 32, rmse within 0.2 % of 32 rounds; 0.01 stops after 1, 3, 6, 5 rounds at ≤ 0.3 % more rmse |
//! | `transform` | `"linear"` \| `"sqrt"` \| `"cbrt"` | `"linear"` | — | the values the PCA is fitted to: sqrt fits `sqrt(max(x, 0))` (one f16 copy of the input during the encode) and decodes `max(y, 0)²` (cbrt: the cube root and the cube), so the least-squares error lands where CIELAB sees it (shadows); linear streams keep payload format 1, sqrt and cbrt write format 2 with a transform byte. Measured at 64² (Button, 81 × 81): ΔE76 −4 to −26 % at k = 4..8 (most on Flat-BTF input), about −1 % at k = 1 (BENCHMARKS.md, "Value transforms") |
//!
//! # Payload (format 1, or 2 with a transform; little endian)
//!
//! `u8` format, `u8` precision (0 = f32, 1 = f16, 2 = q8), in format 2 `u8` transform (1 = sqrt, 2 = cbrt),
//! `u32` k; the mean per view (d values each); the basis per component and view (d values
//! each); the weights per component (texels values each). Every vector is f32 values, or an f32 scale followed by f16 values. d = lights · 3.
//!
//! # Invariants
//!
//! - Architecture invariant: no pass holds a view block, only per-thread spans of
//!   [`fit::SPAN`] texels transposed (`X R` multiplies a span at once, `Xᵀ Q` [`fit::CHUNK`]
//!   texels at a time); the memory of an encode is
//!   `O(threads · SPAN · lights · 3 + texels · (k + p) + views · lights · 3 · (k + p))`, plus,
//!   with a weighted mask, the undefined (texel, view) pairs listed twice (by view and by texel)
//!   and, in an EM round, their imputed rows (`k + p` f32 each).
//! - Architecture invariant: for one seed the stream is byte-identical on any thread count
//!   (views are summed in view order, chunks in chunk order; tested with 1 and 3 threads, masked
//!   and not).
//! - Architecture invariant: the basis rows are orthonormal and finite (a non-finite sketch or a
//!   failed SVD is an encode error); the decoder checks the payload length before allocating.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use codec_pca_global::{PcaGlobal, PcaGlobalParams};
//! use codec_pca_view::Precision;
//! let f = fixtures::rank_k(btf_core::BtfShape::new(3, 3, 4, 4).unwrap(), 2, 1);
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let p = PcaGlobalParams { components: 2, precision: Precision::F32, ..Default::default() };
//! let decoded = PcaGlobal::decode(&PcaGlobal::new(p).unwrap().encode(&input).unwrap()).unwrap();
//! assert!(btf_codec::compare(&f.values, &decoded, None).max_abs < 1e-5);
//! ```

pub mod codec;
pub mod fit;
pub mod params;

pub use codec::{FORMAT, PcaGlobal};
pub use fit::{FitSettings, GlobalModel};
pub use params::PcaGlobalParams;
