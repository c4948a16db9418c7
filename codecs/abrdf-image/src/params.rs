//! [`AbrdfImageParams`]: the parameters of the `abrdf-image` codec.

use btf_codec::{CodecError, Result};
use serde::{Deserialize, Serialize};

/// Image file format of every ABRDF image.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// 8-bit RGB PNG (lossless after the 8-bit tone mapping).
    #[default]
    Png8,
    /// 16-bit RGB PNG (lossless after the 16-bit tone mapping).
    Png16,
    /// 8-bit RGB baseline JPEG at `quality`.
    Jpeg,
}

impl Format {
    /// Largest level of the tone mapping (255 or 65535).
    pub fn max_level(self) -> u32 {
        match self {
            Format::Png16 => 65535,
            Format::Png8 | Format::Jpeg => 255,
        }
    }

    pub(crate) fn tag(self) -> u8 {
        match self {
            Format::Png8 => 0,
            Format::Png16 => 1,
            Format::Jpeg => 2,
        }
    }

    pub(crate) fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Format::Png8),
            1 => Some(Format::Png16),
            2 => Some(Format::Jpeg),
            _ => None,
        }
    }
}

/// Which white the tone mapping divides by.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum White {
    /// One white per texel: the largest defined value of its ABRDF (4 bytes per texel).
    #[default]
    Texel,
    /// One white per stream: the largest defined value of the whole input.
    Stream,
}

/// zlib effort of the PNG encoder (ignored by JPEG).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PngCompression {
    /// Fastest, largest files.
    Fast,
    /// The `image` crate's default level.
    #[default]
    Default,
    /// Smallest files, slowest.
    Best,
}

/// JPEG chroma subsampling (ignored by PNG): how many luma samples share one Cb and Cr sample.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Chroma {
    /// 4:4:4, no subsampling (the default: an ABRDF's colour changes from one light column to
    /// the next as fast as its brightness does).
    #[default]
    #[serde(rename = "444")]
    Full,
    /// 4:2:2: chroma halved horizontally (along the lights).
    #[serde(rename = "422")]
    Half,
    /// 4:2:0: chroma halved in both directions.
    #[serde(rename = "420")]
    Quarter,
}

/// JPEG Huffman tables (ignored by PNG).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Huffman {
    /// The typical tables of the JPEG standard (Annex K.3).
    #[default]
    Standard,
    /// Tables built from each image's own symbol counts (a second pass), kept only where the
    /// decoder reads the image back exactly as with the standard tables (see the crate docs).
    Optimized,
}

/// Largest `texels_per_image` (k; a mosaic holds k × k texels).
pub const MAX_TEXELS_PER_IMAGE: u32 = 256;

/// Parameters of [`crate::AbrdfImage`] (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AbrdfImageParams {
    /// Image format: `"png8"` (default), `"png16"` or `"jpeg"`.
    pub format: Format,
    /// JPEG quality, 1..=100 (default 90); checked but unused for PNG.
    pub quality: u32,
    /// Mosaic side k: k × k texels' ABRDF images are tiled into one image (1..=256, default 16;
    /// 1 is one image per texel, as in the report).
    pub texels_per_image: u32,
    /// Tone-mapping white: `"texel"` (default) or `"stream"`.
    pub white: White,
    /// PNG zlib effort: `"fast"`, `"default"` (default) or `"best"`.
    pub png_compression: PngCompression,
    /// JPEG chroma subsampling: `"444"` (default), `"422"` or `"420"`.
    pub chroma: Chroma,
    /// JPEG Huffman tables: `"standard"` (default) or `"optimized"`.
    pub huffman: Huffman,
}

impl Default for AbrdfImageParams {
    fn default() -> Self {
        AbrdfImageParams {
            format: Format::Png8,
            quality: 90,
            texels_per_image: 16,
            white: White::Texel,
            png_compression: PngCompression::Default,
            chroma: Chroma::Full,
            huffman: Huffman::Standard,
        }
    }
}

impl AbrdfImageParams {
    /// Checks every range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &'static str, x: u32, hi: u32| {
            CodecError::check_range(crate::NAME, name, x, 1, hi)
        };
        check("quality", self.quality, 100)?;
        check(
            "texels_per_image",
            self.texels_per_image,
            MAX_TEXELS_PER_IMAGE,
        )
    }
}
