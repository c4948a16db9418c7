//! The [`AbrdfImage`] codec: encoder and decoder.

use crate::mosaic::{self, Block, TexelLocation};
use crate::params::{
    AbrdfImageParams, Chroma, Format, Huffman, MAX_TEXELS_PER_IMAGE, PngCompression, White,
};
use crate::tone::Tone;
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ExtendedColorType, ImageEncoder, ImageFormat, ImageReader, Limits};
use rayon::prelude::*;
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The codec name.
pub const NAME: &str = "abrdf-image";

/// Largest JPEG side (baseline JPEG stores 16-bit sizes).
pub const JPEG_MAX_SIDE: usize = 65535;

/// The `abrdf-image` codec: each texel's ABRDF (rows = views, columns = lights) as an image,
/// k × k texels per PNG or JPEG file.
#[derive(Debug, Clone)]
pub struct AbrdfImage {
    params: AbrdfImageParams,
}

/// The ABRDF of texel (r, c) (`views · lights · 3`), undefined views replaced by the mean of
/// its defined views (per light and channel; 0 when no view is defined), and the largest
/// defined value (0 when none is > 0).
pub fn filled_abrdf(input: &EncodeInput<'_>, r: usize, c: usize) -> (Vec<f32>, f32) {
    let s = input.shape();
    let per_view = 3 * s.lights;
    let (mut x, defined) = input.abrdf(r, c);
    let mut white = 0.0f32;
    let mut mean = vec![0.0f64; per_view];
    let mut count = 0usize;
    for (v, &d) in defined.iter().enumerate() {
        if d {
            count += 1;
            for (m, &y) in mean.iter_mut().zip(&x[v * per_view..(v + 1) * per_view]) {
                *m += f64::from(y);
                white = white.max(y);
            }
        }
    }
    if count < s.views {
        let mean: Vec<f32> = mean
            .iter()
            .map(|&m| {
                if count > 0 {
                    (m / count as f64) as f32
                } else {
                    0.0
                }
            })
            .collect();
        for (v, &d) in defined.iter().enumerate() {
            if !d {
                x[v * per_view..(v + 1) * per_view].copy_from_slice(&mean);
            }
        }
    }
    (x, white)
}

/// The white of each texel as the stream stores it (`white = "texel"`: one per texel;
/// `"stream"`: one value).
pub fn whites(input: &EncodeInput<'_>, mode: White) -> Vec<f32> {
    let s = input.shape();
    let per_texel: Vec<f32> = (0..s.slice_texels())
        .into_par_iter()
        .map(|t| filled_abrdf(input, t / s.cols, t % s.cols).1)
        .collect();
    match mode {
        White::Texel => per_texel,
        White::Stream => vec![per_texel.iter().copied().fold(0.0, f32::max)],
    }
}

impl AbrdfImage {
    fn encode_block(
        &self,
        input: &EncodeInput<'_>,
        blk: &Block,
        white: &[f32],
        tone: &Tone,
    ) -> Result<Vec<u8>> {
        let s = input.shape();
        let stride = 3 * blk.width;
        let mut levels = vec![0u16; stride * blk.height];
        for tr in 0..blk.rows {
            for tc in 0..blk.cols {
                let (r, c) = (blk.row0 + tr, blk.col0 + tc);
                let w = if white.len() == 1 {
                    white[0]
                } else {
                    white[r * s.cols + c]
                };
                let inv = if w > 0.0 { 1.0 / w } else { 0.0 };
                let (x, _) = filled_abrdf(input, r, c);
                for v in 0..s.views {
                    let row = (tr * s.views + v) * stride + 3 * tc * s.lights;
                    let src = &x[3 * v * s.lights..3 * (v + 1) * s.lights];
                    for (d, &y) in levels[row..row + 3 * s.lights].iter_mut().zip(src) {
                        *d = tone.quantize(y * inv);
                    }
                }
            }
        }
        let (w, h) = (blk.width as u32, blk.height as u32);
        let mut out = Vec::new();
        let backend = |e: image::ImageError| {
            CodecError::backend(NAME, format!("encoding a {w} × {h} image"), e)
        };
        match self.params.format {
            Format::Png8 | Format::Png16 => {
                let compression = match self.params.png_compression {
                    PngCompression::Fast => CompressionType::Fast,
                    PngCompression::Default => CompressionType::Default,
                    PngCompression::Best => CompressionType::Best,
                };
                let enc = PngEncoder::new_with_quality(&mut out, compression, FilterType::Adaptive);
                if self.params.format == Format::Png8 {
                    let bytes: Vec<u8> = levels.iter().map(|&q| q as u8).collect();
                    enc.write_image(&bytes, w, h, ExtendedColorType::Rgb8)
                } else {
                    let bytes: Vec<u8> = levels.iter().flat_map(|&q| q.to_ne_bytes()).collect();
                    enc.write_image(&bytes, w, h, ExtendedColorType::Rgb16)
                }
                .map_err(backend)?;
            }
            Format::Jpeg => {
                let bytes: Vec<u8> = levels.iter().map(|&q| q as u8).collect();
                let p = &self.params;
                out = encode_jpeg(&bytes, w, h, p.quality as u8, p.chroma, p.huffman)?;
            }
        }
        Ok(out)
    }
}

/// The baseline JPEG (jpeg-encoder) of the 8-bit RGB `bytes` (`w × h`) at `quality` (1..=100)
/// with `chroma` subsampling and `huffman` tables: the optimized tables are kept only where
/// the `image` decoder reads the file back byte for byte as the standard-table file (see the
/// crate docs). Errors: a side over [`JPEG_MAX_SIDE`], or the encoder's.
pub fn encode_jpeg(
    bytes: &[u8],
    w: u32,
    h: u32,
    quality: u8,
    chroma: Chroma,
    huffman: Huffman,
) -> Result<Vec<u8>> {
    use jpeg_encoder::{ColorType as JpegColor, Encoder, SamplingFactor};
    let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(CodecError::parameter(
            NAME,
            "JPEG image size",
            format!("{w} × {h}"),
            format!("sides ≤ {JPEG_MAX_SIDE}"),
        ));
    };
    let encode = |optimized: bool| -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let mut enc = Encoder::new(&mut out, quality);
        enc.set_optimized_huffman_tables(optimized);
        enc.set_sampling_factor(match chroma {
            Chroma::Full => SamplingFactor::R_4_4_4,
            Chroma::Half => SamplingFactor::R_4_2_2,
            Chroma::Quarter => SamplingFactor::R_4_2_0,
        });
        enc.encode(bytes, w16, h16, JpegColor::Rgb)
            .map_err(|e| CodecError::backend(NAME, format!("encoding a {w} × {h} JPEG"), e))?;
        Ok(out)
    };
    let standard = encode(false)?;
    if huffman == Huffman::Standard {
        return Ok(standard);
    }
    let optimized = encode(true)?;
    // Same coefficients, another code: kept where our decoder agrees.
    let read = |f: &[u8]| image::load_from_memory_with_format(f, ImageFormat::Jpeg).ok();
    Ok(match (read(&optimized), read(&standard)) {
        (Some(a), Some(b)) if a.as_bytes() == b.as_bytes() => optimized,
        _ => standard,
    })
}

impl Codec for AbrdfImage {
    type Params = AbrdfImageParams;
    const NAME: &'static str = NAME;
    const DESCRIPTION: &'static str = "each texel's ABRDF (views × lights) as an 8/16-bit PNG or JPEG image, k × k texels per file";
    /// JPEG's quality (PNG ignores it, so the search ends at once there).
    const MONOTONE_KNOBS: &'static [&'static str] = &["quality"];

    fn new(params: AbrdfImageParams) -> Result<Self> {
        params.validate()?;
        Ok(AbrdfImage { params })
    }

    fn params(&self) -> &AbrdfImageParams {
        &self.params
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let k = self.params.texels_per_image as usize;
        let blocks = mosaic::blocks(s, k);
        let (max_w, max_h) = (k.min(s.cols) * s.lights, k.min(s.rows) * s.views);
        let limit = match self.params.format {
            Format::Jpeg => JPEG_MAX_SIDE,
            Format::Png8 | Format::Png16 => i32::MAX as usize,
        };
        if max_w > limit || max_h > limit {
            return Err(CodecError::Input {
                what: "ABRDF image size (texels_per_image · lights × texels_per_image · views)",
                found: format!("{max_w} × {max_h} pixels"),
                expected: format!(
                    "at most {limit} pixels a side for this format (lower texels_per_image)"
                ),
            });
        }
        let white = whites(input, self.params.white);
        let tone = Tone::new(self.params.format.max_level());
        let images: Vec<Vec<u8>> = blocks
            .par_iter()
            .map(|b| self.encode_block(input, b, &white, &tone))
            .collect::<Result<_>>()?;
        out.u8(self.params.format.tag());
        out.u32(self.params.texels_per_image);
        match self.params.white {
            White::Texel => out.u8(0),
            White::Stream => out.u8(1),
        }
        out.f32s(&white);
        for img in &images {
            out.block(img);
        }
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let tag = r.u8("abrdf-image format tag")?;
        let format = Format::from_tag(tag).ok_or_else(|| {
            CodecError::corrupt(
                "abrdf-image format tag",
                tag,
                "0 (png8), 1 (png16) or 2 (jpeg)",
            )
        })?;
        let k = r.u32_in("abrdf-image texels_per_image", 1..=MAX_TEXELS_PER_IMAGE)? as usize;
        let n = shape.slice_texels();
        let whites = match r.u8("abrdf-image white mode")? {
            0 => n,
            1 => 1,
            x => return Err(CodecError::corrupt("abrdf-image white mode", x, "0 or 1")),
        };
        let white = r.f32s(whites, "abrdf-image whites")?;
        if let Some(w) = white.iter().find(|&&w| w < 0.0) {
            return Err(CodecError::corrupt("abrdf-image white", w, "a number ≥ 0"));
        }
        let white = if whites == 1 {
            vec![white[0]; n]
        } else {
            white
        };
        let blocks = mosaic::blocks(shape, k);
        let mut files = Vec::new();
        for _ in &blocks {
            files.push(r.block("abrdf-image image file")?);
        }
        r.finish("abrdf-image payload")?;
        let pixels = match format {
            Format::Png16 => Pixels::U16(decode_files(&blocks, &files, format, |p| {
                p.into_rgb16().into_raw()
            })?),
            Format::Png8 | Format::Jpeg => {
                Pixels::U8(decode_files(&blocks, &files, format, |p| {
                    p.into_rgb8().into_raw()
                })?)
            }
        };
        Ok(Box::new(AbrdfDecoded {
            shape,
            white,
            locations: mosaic::locations(shape, k),
            levels: Tone::new(format.max_level()).levels().to_vec(),
            pixels,
        }))
    }
}

/// Decodes image `index` of a payload and checks its size and colour type.
/// Decodes the image files of `blocks` in parallel, each to its raw samples by `raw`.
fn decode_files<T: Send>(
    blocks: &[Block],
    files: &[&[u8]],
    format: Format,
    raw: fn(image::DynamicImage) -> Vec<T>,
) -> Result<Vec<Vec<T>>> {
    blocks
        .par_iter()
        .zip(files)
        .enumerate()
        .map(|(i, (b, f))| decode_file(i, b, f, format).map(raw))
        .collect()
}

fn decode_file(
    index: usize,
    blk: &Block,
    file: &[u8],
    format: Format,
) -> Result<image::DynamicImage> {
    let (fmt, color) = match format {
        Format::Png8 => (ImageFormat::Png, ColorType::Rgb8),
        Format::Png16 => (ImageFormat::Png, ColorType::Rgb16),
        Format::Jpeg => (ImageFormat::Jpeg, ColorType::Rgb8),
    };
    let corrupt = |found: String, expected: String| CodecError::Corrupt {
        what: "abrdf-image image file",
        found: format!("image #{index}: {found}"),
        expected,
    };
    let mut limits = Limits::default();
    limits.max_image_width = Some(blk.width as u32);
    limits.max_image_height = Some(blk.height as u32);
    limits.max_alloc = Some(16 * (blk.width * blk.height) as u64 + (1 << 20));
    let mut reader = ImageReader::with_format(Cursor::new(file), fmt);
    reader.limits(limits);
    // A panic inside the image library on hostile bytes is reported as a corrupt stream.
    let img = catch_unwind(AssertUnwindSafe(|| reader.decode()))
        .map_err(|_| {
            corrupt(
                "the image decoder panicked".into(),
                format!("a valid {fmt:?} file"),
            )
        })?
        .map_err(|e| corrupt(e.to_string(), format!("a valid {fmt:?} file")))?;
    if (img.width() as usize, img.height() as usize) != (blk.width, blk.height) {
        return Err(corrupt(
            format!("{} × {} pixels", img.width(), img.height()),
            format!("{} × {} pixels", blk.width, blk.height),
        ));
    }
    if img.color() != color {
        return Err(corrupt(
            format!("colour type {:?}", img.color()),
            format!("{color:?}"),
        ));
    }
    Ok(img)
}

/// Decoded pixels of every image (levels), kept for the life of the decoder.
enum Pixels {
    U8(Vec<Vec<u8>>),
    U16(Vec<Vec<u16>>),
}

/// A parsed `abrdf-image` payload: every image decoded once at open, kept as levels.
struct AbrdfDecoded {
    shape: BtfShape,
    white: Vec<f32>,
    locations: Vec<TexelLocation>,
    levels: Vec<f32>,
    pixels: Pixels,
}

impl AbrdfDecoded {
    fn fill<T: Copy + Into<usize> + Sync>(&self, images: &[Vec<T>], v: usize, out: &mut [f32]) {
        let n = self.shape.slice_texels();
        out.par_chunks_mut(3 * n).enumerate().for_each(|(l, dst)| {
            for (t, (d, loc)) in dst.chunks_exact_mut(3).zip(&self.locations).enumerate() {
                let img = &images[loc.image as usize];
                let at = loc.base + v * loc.stride + 3 * l;
                let w = self.white[t];
                for (k, d) in d.iter_mut().enumerate() {
                    *d = self.levels[img[at + k].into()] * w;
                }
            }
        });
    }
}

impl Decoded for AbrdfDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        match &self.pixels {
            Pixels::U8(p) => self.fill(p, v, out),
            Pixels::U16(p) => self.fill(p, v, out),
        }
        Ok(())
    }
}
