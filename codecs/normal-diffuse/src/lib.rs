//! The `normal-diffuse` codec of flatbtf: per texel a unit normal and a diffuse RGB albedo,
//! optionally a grey normalized Phong lobe, fitted by least squares to every defined
//! `(view, light)` value of the texel. It is the representation the GPU decoder (btf-gpu)
//! renders; [`maps`] hands it the decoded maps.
//!
//! # Model
//!
//! Per texel, in the tile frame (z up), values as reflectance factors (DESIGN §3), `l` and
//! `v` unit and pointing away from the surface ([`model::shade`] is the implementation):
//!
//! ```text
//! value_c(v, l) = (ρ_c + k_s · (e + 2)/2 · max(0, r·v)^e) · min(n·l, 1)   where n·l > 0
//! r = 2 (n·l) n − l            (r·v = 2 (n·l)(n·v) − l·v, clamped to [0, 1])
//! value = 0 when l.z ≤ 0 or n·l ≤ 0   (light below the macro-surface or the normal)
//! ```
//!
//! `n` the unit normal, `ρ` the RGB diffuse albedo, `k_s` a grey per-texel specular factor
//! in [0, 4] ([`fit::KS_MAX`]; only with `specular = "phong"`) and `e` the fixed exponent (a parameter, not fitted).
//! It is `π f_r max(0, n·l)` for the normalized Phong BRDF `f_r = ρ/π + k_s (e + 2)/(2π) (r·v)^e`.
//!
//! # Fit (per texel, rows in parallel)
//!
//! 1. Samples: every `(v, l)` where the texel is defined (the mask). Without specular the
//!    model ignores the view, so each light's samples are merged into their mean, weighted by
//!    the number of views (the same least-squares problem, 81 × cheaper).
//! 2. Initialization by photometric stereo: least squares `b·l ≈ Y` over the lights with
//!    `l.z > 0` and `Y > threshold · max Y`, `n = b/|b|`, where `Y` is the luminance R + G + B
//!    of the light: its mean over the defined views, or with specular its lowest over them
//!    (which leaves out most of a highlight: a mean-based start is off by 25–35° under strong
//!    sharp highlights, and the fit then stays in a wrong minimum with k_s = 0).
//! 3. `iterations` Levenberg–Marquardt steps on the joint problem (normal offset in its
//!    tangent plane, ρ, k_s), with the clamps; after each step ρ and k_s are re-solved
//!    linearly and non-negatively (exact NNLS) for the new normal, and the step is kept only
//!    if the cost decreases.
//! 4. Degenerate cases: no positive value (black, all shadowed, or never defined) → n = +z,
//!    ρ = 0, k_s = 0; photometric stereo degenerate (fewer than 3 independent lit lights) →
//!    start at n = +z; a texel defined in one view only is fitted from that view's lights.
//!    Every stored number is finite.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `specular` | string | `"none"` | `"none"`, `"phong"` | fit and store the grey normalized Phong lobe |
//! | `exponent` | float | 20 | 1..=1000 | Phong exponent e (fixed; stored in the stream) |
//! | `iterations` | integer | 10 | 0..=100 | LM steps on the normal (0: photometric stereo only) |
//! | `threshold` | float | 0.02 | [0, 1), fraction of the texel's largest mean luminance | lights darker than this are left out of photometric stereo |
//! | `precision` | string | `"f16"` | `"f16"`, `"srgb8"` | storage of ρ and k_s: IEEE half (clamped to [0, 65504]) or 8-bit sRGB codes of the value clamped to [0, 1] |
//!
//! Normals are always stored octahedral-encoded in 2 × u16 ([`octahedral`]): largest angular
//! quantization error < 0.003° (measured 0.0024° over 200 000 directions; +z and the axes are exact).
//!
//! # Payload (version 1, little endian)
//!
//! | bytes | field |
//! | --- | --- |
//! | 1 | payload version (1) |
//! | 1 | specular: 0 none, 1 phong |
//! | 1 | precision: 0 f16, 1 srgb8 |
//! | 4 | exponent e (f32; 0 without specular) |
//! | views × 2 × 4 | view directions θ, φ (f32 radians) |
//! | lights × 2 × 4 | light directions θ, φ (f32 radians) |
//! | texels × 4 | normals, octahedral 2 × u16 |
//! | texels × 3 × (2 or 1) | ρ, f16 or sRGB u8 |
//! | texels × (2 or 1) | k_s (phong only) |
//!
//! Texels are `r · cols + c`, row 0 first. Size per texel: 10 bytes (f16, diffuse),
//! 12 (f16, phong), 7 (srgb8), 8 (srgb8, phong), plus the directions.
//!
//! # Invariants
//!
//! - Architecture invariant: [`model::shade`] is the codec's only shading formula, a thin
//!   wrapper of btf-core's [`btf_core::brdf::phong`] (which btf-synth and btf-gpu's `shade`
//!   call too); the decoder calls it and the tests generate their data with it.
//! - Architecture invariant: the stream holds the view and light directions, so
//!   `decode_payload` needs nothing but the shape and the payload.
//! - Architecture invariant: decoded values are finite for every payload that parses (ρ,
//!   k_s ≤ 65504 in f16, e ≤ 1000, normals unit for every code).
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput};
//! use codec_normal_diffuse::{NormalDiffuse, NormalDiffuseParams, maps};
//!
//! let f = btf_codec::fixtures::smooth(btf_core::BtfShape::new(2, 6, 4, 4).unwrap());
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let codec = NormalDiffuse::new(NormalDiffuseParams::default()).unwrap();
//! let stream = codec.encode(&input).unwrap();
//! let decoded = NormalDiffuse::decode(&stream).unwrap();
//! assert_eq!(decoded.shape(), f.values.shape());
//! let m = maps(&stream).unwrap();
//! assert_eq!(m.normals.len(), 16);
//! assert!(m.specular.is_none());
//! ```

pub mod codec;
pub mod fit;
pub mod model;
pub mod octahedral;
pub mod params;
pub mod payload;

pub use codec::{NormalDiffuse, maps};
pub use model::{Lobe, shade};
pub use params::{NormalDiffuseParams, Precision, Specular};
pub use payload::{NormalDiffuseMaps, SpecularMap};

/// The registry name of the codec.
pub const NAME: &str = "normal-diffuse";
