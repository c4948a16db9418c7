//! Codec `abrdf-image` of flatbtf (report §4.4, Table 3): each texel's apparent BRDF is a
//! views × lights RGB image (row = view, column = light), tone-mapped to 8 or 16 bits and
//! stored as a PNG or a JPEG; k × k texels' images are tiled into one file (a mosaic) to
//! amortize the container overhead (k = 1 is one file per texel, as in the report).
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `format` | string | `"png8"` | `"png8"`, `"png16"`, `"jpeg"` | image file format |
//! | `quality` | integer | 90 | 1..=100 | JPEG quality (checked, unused for PNG) |
//! | `texels_per_image` | integer | 16 | 1..=256 (texels per mosaic side) | k: k × k texels per file |
//! | `white` | string | `"texel"` | `"texel"`, `"stream"` | white of the tone mapping |
//! | `png_compression` | string | `"default"` | `"fast"`, `"default"`, `"best"` | zlib effort of PNG |
//! | `chroma` | string | `"444"` | `"444"`, `"422"`, `"420"` | JPEG chroma subsampling (unused for PNG) |
//!
//! | `huffman` | string | `"standard"` | `"standard"`, `"optimized"` | JPEG Huffman tables (unused for PNG) |
//!
//! JPEG goes through the `jpeg-encoder` crate (baseline). `huffman = "optimized"` builds each
//! image's tables from its own symbol counts (a second pass) and keeps them only when the
//! decoder (the `image` crate's) reads that file back byte for byte as the standard-table
//! file, else it stores the standard one: measured, `image` 0.25 misreads some optimized
//! tables of jpeg-encoder 0.7 (a constant white 16 × 12 image decodes to black rows; libjpeg
//! reads the same file right). The check costs one more encode and two decodes per image.
//!
//! JPEG stores at most 65535 pixels a side: `min(k, cols) · lights` and `min(k, rows) ·
//! views` must fit (at 81 × 81 directions, k ≤ 809); encode names the size otherwise.
//!
//! # Tone mapping
//!
//! Value x of a texel with white w (`white = "texel"`: the largest defined value of that
//! texel's ABRDF; `"stream"`: of the whole input; 0 when none is > 0, and then every level is 0)
//! becomes the level q ∈ 0..=M (M = 255, or 65535 for `png16`) nearest in sRGB-encoded space to
//! `srgb_encode(clamp(x / w, 0, 1)) · M`; it decodes to `w · srgb_decode(q / M)`. Negative
//! values become 0. The error of PNG (lossless after the mapping) is half a level in encoded
//! space: at most `w · 2.28 / (2M)` near white (4.5e-3 · w for 8 bits, 1.7e-5 · w for 16) and
//! `w / (2M · 12.92)` in the dark linear segment, where values below that decode as 0. With the
//! per-texel white the kit's 1e-6..1e4 fixture (a different decade per texel) keeps the
//! relative error of each texel's bright values; with `white = "stream"` every texel darker
//! than 1.5e-4 · max (8-bit) decodes as 0. JPEG adds its own loss on top of the 8-bit mapping.
//!
//! # Masks
//!
//! Undefined views of a texel (Flat-BTF holes) are filled, before tone mapping, with the mean
//! of the texel's defined views (per light and channel; 0 when no view is defined): a constant
//! row that PNG's filters and JPEG's DCT compress well, and a plausible value where a decoder
//! reads it. The white counts defined values only. The mask is not stored: undefined values are
//! "don't care" and decode to that mean (up to the codec's loss).
//!
//! # Payload (little endian)
//!
//! | bytes | field |
//! | --- | --- |
//! | 1 | format tag: 0 png8, 1 png16, 2 jpeg |
//! | 4 | k = texels_per_image (1..=256) |
//! | 1 | white mode: 0 per texel, 1 per stream |
//! | 4 · rows · cols, or 4 | whites (f32, finite, ≥ 0), texel order |
//! | per image | u32 length, then the PNG or JPEG file; images block-row-major ([`mosaic`]) |
//!
//! # Decoder and memory
//!
//! Opening a stream decodes every image once (in parallel) and keeps its levels: 1 byte per
//! value for png8/jpeg, 2 for png16, i.e. 1.29 GB (8-bit) or 2.58 GB (16-bit) at paper scale
//! (81 × 81 × 256² texels), what a renderer holding the ABRDF images would hold. A view then
//! decodes by table look-up (one row of every texel's tile). Each decoded image must have the
//! block's exact size and colour type (Rgb8 / Rgb16); the image library's errors, and a panic
//! inside it, are reported as a corrupt stream.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use btf_core::BtfShape;
//! use codec_abrdf_image::{AbrdfImage, AbrdfImageParams, Format};
//!
//! let f = fixtures::smooth(BtfShape::new(3, 4, 5, 5).unwrap());
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let codec = AbrdfImage::new(AbrdfImageParams { format: Format::Png16, ..Default::default() }).unwrap();
//! let back = AbrdfImage::decode(&codec.encode(&input).unwrap()).unwrap();
//! assert!((f.values.get(2, 3, 4, 4)[1] - back.get(2, 3, 4, 4)[1]).abs() < 1e-4);
//! ```

pub mod codec;
pub mod mosaic;
pub mod params;
pub mod tone;

pub use codec::{AbrdfImage, JPEG_MAX_SIDE, NAME, encode_jpeg, filled_abrdf, whites};
pub use params::{
    AbrdfImageParams, Chroma, Format, Huffman, MAX_TEXELS_PER_IMAGE, PngCompression, White,
};
