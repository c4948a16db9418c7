//! Codec `raw` of flatbtf: the lossless baseline. Every defined value is stored as an IEEE
//! binary16 (`precision = "f16"`) or as an 8-bit sRGB level (`precision = "u8"`, the
//! "raw 8-bit" reference of the runner's compression ratios).
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `precision` | string | `"f16"` | `"f16"` or `"u8"` | storage of each value |
//!
//! # Value mappings
//!
//! - **f16**: `f16::from_f32(clamp(x, −65504, 65504))`, round to nearest even. The error is
//!   at most half an f16 step: `|x̂ − x| ≤ 2⁻²⁵ + 2⁻¹¹·|x|` (the kit's promise is
//!   `Bounded { abs: 6e-8, rel: 2⁻¹¹ }`). Magnitudes above 65504 (f16's largest finite value)
//!   are **clamped** to ±65504, never turned into ∞; reflectance factors that large do not
//!   occur in practice (the kit's extreme fixture tops at 1e4).
//! - **u8**: per stream a white `w` = the largest defined value (1.0 when no defined value is
//!   positive), stored as f32. Level `q = nearest 8-bit level to srgb_encode(clamp(x / w, 0, 1))`
//!   (nearest in encoded space, found by comparing `x / w` with the 255 linear mid-points of
//!   the levels, so it is deterministic and needs no `powf`); decoded `x̂ = w · srgb_decode(q /
//!   255)`. Negative values become 0. The error is at most `w · 2.28 / 510 ≈ 4.5e-3 · w` near
//!   white and `w / (2 · 255 · 12.92) ≈ 1.5e-4 · w` in the dark linear segment: values below
//!   `1.5e-4 · w` decode as 0 (100 % relative error on the kit's 1e-6..1e4 fixture for the
//!   darkest texels; that is what 8 bits over four decades cost).
//!
//! # Masks
//!
//! When the input has a mask (a Flat-BTF), the mask bits are stored and only defined texels'
//! values are written; decode outputs 0 at undefined texels. Without a mask every value is
//! written.
//!
//! # Payload (little endian)
//!
//! | bytes | field |
//! | --- | --- |
//! | 1 | precision tag: 0 = f16, 1 = u8 |
//! | 1 | mask flag: 0 = every texel defined, 1 = mask stored |
//! | 4 | (u8 only) white, f32 > 0 |
//! | ⌈views·rows·cols / 8⌉ | (mask only) bit `(v·rows + r)·cols + c`, LSB first, zero padding |
//! | … | values, per view, per light, per defined texel (texel order), R G B: f16 bits (u16) or u8 |
//!
//! Architecture invariant: the payload length is fixed by the shape, the precision and the
//! mask; a payload of any other length is rejected, and an f16 bit pattern of ∞ or NaN is
//! rejected when the stream is opened.
//!
//! Memory: the decoder keeps the stored value bytes (2 or 1 byte per value: 2.6 GB or 1.3 GB
//! at paper scale, 81 × 81 × 256² texels) and decodes a view by table look-up.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use btf_core::BtfShape;
//! use codec_raw::{Precision, Raw, RawParams};
//!
//! let f = fixtures::smooth(BtfShape::new(2, 3, 4, 4).unwrap());
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let codec = Raw::new(RawParams { precision: Precision::F16 }).unwrap();
//! let stream = codec.encode(&input).unwrap();
//! let back = Raw::decode(&stream).unwrap();
//! let (a, b) = (f.values.get(1, 2, 3, 0)[0], back.get(1, 2, 3, 0)[0]);
//! assert!((a - b).abs() <= a.abs() / 2048.0);
//! ```

pub mod codec;
pub mod maskbits;
pub mod params;
pub mod srgb8;

pub use codec::{F16_MAX, Raw, white_of};
pub use params::{Precision, RawParams};
