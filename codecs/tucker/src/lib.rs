//! `tucker`: a Tucker decomposition (N-mode SVD) of a BTF or Flat-BTF as the 4-way tensor
//! texels × views × lights × colours (Vasilescu and Terzopoulos 2004, "TensorTextures";
//! Wang, Wu, Shi and Hu 2005, out-of-core tensor approximation of BTFs), with one rank per
//! mode:
//!
//! `X[t, v, l, ch] ≈ Σ_{q,a,j,c} W[t, q] · G[q, a, j, c] · U_V[v, a] · U_L[l, j] · U_C[ch, c]`
//!
//! with orthonormal factors `U_V` (views × r_v), `U_L` (lights × r_l), `U_C` (3 × r_c), a core
//! `G` (r_t × r_v · r_l · r_c) and texel weights `W` (texels × r_t, the texel factor times
//! its singular values). No mean is removed: the leading component carries it.
//!
//! It is the codec the Flat-BTF is made for: a Flat-BTF texel is one surface point, so on
//! Lambertian regions its view mode has rank one (`examples/view_spectrum.rs` prints the
//! view-mode spectrum of a Flat-BTF against the BTF of a model).
//!
//! # Fit (see [`fit`](mod@fit))
//!
//! The tensor (65536 × 81 × 81 × 3 f32 = 5.2 GB at paper scale) is never copied: one pass
//! over texel chunks of all views sums the view, light and colour Gram matrices, whose leading
//! eigenvectors are the small factors (truncated HOSVD); a second pass projects the data on
//! them, `Y = X ×_V U_Vᵀ ×_L U_Lᵀ ×_C U_Cᵀ` (texels × r_v r_l r_c), and the texel mode is
//! factored from the Gram of `Y`. `iterations` HOOI sweeps (2 passes each) refine all four
//! factors. Masked (undefined) texel-views are imputed by EM as in `pca-global`: first by the
//! mean over the defined texels, then by the current model, refitting each round.
//!
//! Decoding view v: `E_v = G ×_V U_V[v] ×_L U_L ×_C U_C` (r_t × lights · 3, small), then
//! `W E_v` (a texels × r_t × lights · 3 product) scattered into the view layout.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `texels` | integer | 32 | 1..=4096 | texel rank r_t; clamped to `min(texels, r_v · r_l · r_c)` |
//! | `views` | integer | 8 | 1..=1024 | view rank r_v; clamped to the input's views |
//! | `lights` | integer | 16 | 1..=1024 | light rank r_l; clamped to the input's lights |
//! | `colours` | integer | 3 | 1..=3 | colour rank r_c |
//! | `precision` | `"f16"` \| `"f32"` \| `"q8"` | `"f16"` | — | number format of the stored factors, core and weights (f16: one f32 scale per stored vector, values in [−1, 1]; q8: 8-bit integers `round(127 · x / scale)` with one f32 scale per vector, half the bytes of f16) |
//! | `iterations` | integer | 1 | 0..=16 | HOOI sweeps after the truncated HOSVD (0: truncated HOSVD); each costs 2 passes over the data |
//! | `em_iterations` | integer | 8 | 0..=32 | most EM rounds with a mask: undefined texel-views re-imputed by the current model and the decomposition refitted: `iterations` HOOI sweeps warm started from the current model (a new HOSVD when `iterations = 0`), 2 passes over the data per sweep; no effect without a mask |
//! | `em_tolerance` | number | 0.001 | 0..=1 | EM stops after a round that lowered the residual `‖Z − Ẑ‖²` of the completed tensor by at most this fraction of its previous value (0: until a round no longer lowers it); a round that raised it is discarded |
//! | `em_refit` | `"all"` \| `"texels"` | `"all"` | — | which factors an EM round refits: `all` (`iterations` HOOI sweeps of the completed tensor, 2 passes over the data per sweep) or `texels` (the view, light and colour factors of the first fit kept; the texel mode and core refitted from one projection of the defined values plus the imputation's projection, computed from the model: 1 pass over the data for all rounds) |
//! | `transform` | `"linear"` \| `"sqrt"` \| `"cbrt"` | `"linear"` | — | the values the decomposition is fitted to: sqrt fits `sqrt(max(x, 0))` (one copy of the input during the encode) and decodes `max(y, 0)²` (cbrt: the cube root and the cube), so the least-squares error lands where CIELAB sees it (shadows); linear streams keep payload format 1, sqrt and cbrt write format 2 with a transform byte after the precision (BENCHMARKS.md, "Value transforms") |
//!
//! Ranks larger than their mode are **clamped** (so one setting fits any sampling); a clamped
//! product `r_v · r_l · r_c` above [`params::MAX_CORE_COLUMNS`] (4096) is rejected at encode
//! time with a [`btf_codec::CodecError::Parameter`] naming `views · lights · colours`, since
//! the projected matrix `Y` is texels × that.
//!
//! # Payload (format 1, or 2 with a transform; little endian)
//!
//! `u8` format, `u8` precision (0 = f32, 1 = f16, 2 = q8), in format 2 `u8` transform (1 = sqrt, 2 = cbrt),
//! `u32` r_v, r_l, r_c, r_t; the r_v columns of `U_V` (views values each), the r_l columns of
//! `U_L` (lights values), the r_c columns of `U_C` (3 values), the r_t rows of the core (r_v r_l r_c values, column `(a r_l + j) r_c +
//! c`), the r_t columns of `W` (texels values). Every vector is f32 values, or an f32 scale
//! followed by f16 values. The header bytes and the vectors are written
//! and read by `pca-view`'s [`store`](codec_pca_view::store) (this crate depends on
//! `codec-pca-view` for them, for [`Precision`] and for the dense factorizations in
//! [`linalg`]).
//!
//! # Invariants
//!
//! - Architecture invariant: no pass holds the tensor or a view of it: the memory of an
//!   encode is `O(BATCH_CHUNKS · CHUNK · views · lights · 3 + texels · r_v r_l r_c +
//!   (r_v r_l r_c)²)` plus one index per undefined texel-view (see [`fit`](mod@fit)).
//! - Architecture invariant: the stream is byte-identical on any thread count (chunks and
//!   row blocks are summed in order; every faer call inside them is `Par::Seq`).
//! - Architecture invariant: with full ranks the model is the orthogonal projection on
//!   complete bases, so it reproduces the input up to f32 rounding (tested within 1e-5); the
//!   decoder checks the ranks and the payload length before allocating.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use codec_tucker::{Precision, Tucker, TuckerParams};
//! let f = fixtures::smooth(btf_core::BtfShape::new(3, 4, 5, 5).unwrap());
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! // Full ranks (clamped to 3 views, 4 lights, 3 colours, min(25, 36) texels): lossless in f32.
//! let p = TuckerParams { texels: 64, precision: Precision::F32, ..Default::default() };
//! let decoded = Tucker::decode(&Tucker::new(p).unwrap().encode(&input).unwrap()).unwrap();
//! assert!(btf_codec::compare(&f.values, &decoded, None).max_abs < 1e-5);
//! ```

pub mod codec;
pub mod fit;
pub mod linalg;
pub mod params;

pub use codec::{FORMAT, Tucker};
pub use fit::{FitReport, FitSettings, Ranks, TuckerModel, mode_spectra};
pub use params::{EmRefit, Precision, TuckerParams};
