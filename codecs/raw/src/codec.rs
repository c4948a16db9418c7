//! The [`Raw`] codec: encoder and decoder.

use crate::maskbits::{self, MaskBits};
use crate::params::{Precision, RawParams};
use crate::srgb8::Srgb8;
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use half::f16;
use rayon::prelude::*;

/// Largest magnitude stored by `precision = "f16"` (larger values are clamped to it).
pub const F16_MAX: f32 = 65504.0;

/// The `raw` codec: every (defined) value as f16 or as 8-bit sRGB.
#[derive(Debug, Clone)]
pub struct Raw {
    params: RawParams,
}

/// The white of `precision = "u8"`: the largest defined value, 1 when no defined value is > 0.
pub fn white_of(input: &EncodeInput<'_>) -> f32 {
    let s = input.shape();
    let max = (0..s.views)
        .into_par_iter()
        .map(|v| {
            input
                .view_f32(v, Some(0.0))
                .into_iter()
                .fold(0.0f32, f32::max)
        })
        .reduce(|| 0.0, f32::max);
    if max > 0.0 { max } else { 1.0 }
}

/// Encodes one value as the bytes of `precision` (`bytes_per_value` bytes into `dst`).
struct ValueEncoder {
    precision: Precision,
    inv_white: f32,
    srgb: Srgb8,
}

impl ValueEncoder {
    fn put(&self, x: f32, dst: &mut [u8]) {
        match self.precision {
            Precision::F16 => {
                let h = f16::from_f32(x.clamp(-F16_MAX, F16_MAX)).to_bits();
                dst.copy_from_slice(&h.to_le_bytes());
            }
            Precision::U8 => dst[0] = self.srgb.quantize(x * self.inv_white),
        }
    }
}

impl Codec for Raw {
    type Params = RawParams;
    const NAME: &'static str = "raw";
    const DESCRIPTION: &'static str =
        "lossless baseline: every defined value as f16 or 8-bit sRGB (mask bits stored)";

    fn new(params: RawParams) -> Result<Self> {
        Ok(Raw { params })
    }

    fn params(&self) -> &RawParams {
        &self.params
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let n = s.slice_texels();
        let precision = self.params.precision;
        let bpv = precision.bytes_per_value();
        out.u8(precision.tag());
        out.u8(u8::from(input.mask.is_some()));
        let white = match precision {
            Precision::U8 => {
                let w = white_of(input);
                out.f32(w);
                w
            }
            Precision::F16 => 1.0,
        };
        let mask = input.mask.map(|m| {
            let bytes = maskbits::pack(m);
            out.bytes(&bytes);
            MaskBits::new(s, &bytes)
        });
        let mask = mask.transpose()?;
        let enc = ValueEncoder {
            precision,
            inv_white: 1.0 / white,
            srgb: Srgb8::new(),
        };
        for v in 0..s.views {
            let x = input.view_f32(v, Some(0.0));
            let chunk = match &mask {
                None => {
                    let mut chunk = vec![0u8; x.len() * bpv];
                    chunk
                        .par_chunks_mut(bpv * 4096)
                        .zip(x.par_chunks(4096))
                        .for_each(|(dst, src)| {
                            for (d, &x) in dst.chunks_exact_mut(bpv).zip(src) {
                                enc.put(x, d);
                            }
                        });
                    chunk
                }
                Some(m) => {
                    let list = m.defined(v);
                    let per_light = 3 * list.len() * bpv;
                    let mut chunk = vec![0u8; s.lights * per_light];
                    if per_light > 0 {
                        chunk
                            .par_chunks_mut(per_light)
                            .enumerate()
                            .for_each(|(l, dst)| {
                                for (d, &t) in dst.chunks_exact_mut(3 * bpv).zip(&list) {
                                    let at = 3 * (l * n + t as usize);
                                    for (k, d) in d.chunks_exact_mut(bpv).enumerate() {
                                        enc.put(x[at + k], d);
                                    }
                                }
                            });
                    }
                    chunk
                }
            };
            out.bytes(&chunk);
        }
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let tag = r.u8("raw precision tag")?;
        let precision = Precision::from_tag(tag)
            .ok_or_else(|| CodecError::corrupt("raw precision tag", tag, "0 (f16) or 1 (u8)"))?;
        let has_mask = match r.u8("raw mask flag")? {
            0 => false,
            1 => true,
            x => return Err(CodecError::corrupt("raw mask flag", x, "0 or 1")),
        };
        let white = match precision {
            Precision::U8 => {
                let w = r.f32("raw white")?;
                if w <= 0.0 {
                    return Err(CodecError::corrupt("raw white", w, "a positive number"));
                }
                w
            }
            Precision::F16 => 1.0,
        };
        let n = shape.slice_texels();
        let mask = if has_mask {
            let bits = shape.views.checked_mul(n).ok_or_else(too_large)?;
            Some(MaskBits::new(
                shape,
                r.take(bits.div_ceil(8), "raw mask bits")?,
            )?)
        } else {
            None
        };
        // Byte offset of each view's values, then the total.
        let per_texel = 3 * shape.lights * precision.bytes_per_value();
        let mut offsets = Vec::with_capacity(shape.views + 1);
        let mut total = 0usize;
        for v in 0..shape.views {
            offsets.push(total);
            let count = mask.as_ref().map_or(n, |m| m.count(v));
            total = count
                .checked_mul(per_texel)
                .and_then(|b| b.checked_add(total))
                .ok_or_else(too_large)?;
        }
        offsets.push(total);
        let data = r.take(total, "raw values")?;
        r.finish("raw payload")?;
        if precision == Precision::F16
            && let Some(i) = data
                .chunks_exact(2)
                .position(|c| u16::from_le_bytes([c[0], c[1]]) & 0x7C00 == 0x7C00)
        {
            return Err(CodecError::corrupt(
                "raw f16 value",
                format!("a non-finite f16 at value {i}"),
                "finite values",
            ));
        }
        let lut: Vec<f32> = match precision {
            Precision::F16 => (0..=u16::MAX)
                .map(|b| {
                    let x = f16::from_bits(b).to_f32();
                    if x.is_finite() { x } else { 0.0 }
                })
                .collect(),
            Precision::U8 => Srgb8::new().levels().iter().map(|&l| l * white).collect(),
        };
        Ok(Box::new(RawDecoded {
            shape,
            precision,
            mask,
            offsets,
            data: data.to_vec(),
            lut,
        }))
    }
}

fn too_large() -> CodecError {
    CodecError::corrupt(
        "raw value count",
        "an overflowing count",
        "a shape that fits memory",
    )
}

/// A parsed `raw` payload (keeps the stored bytes; a view decodes by table look-up).
struct RawDecoded {
    shape: BtfShape,
    precision: Precision,
    mask: Option<MaskBits>,
    offsets: Vec<usize>,
    data: Vec<u8>,
    lut: Vec<f32>,
}

impl RawDecoded {
    fn value(&self, src: &[u8], i: usize) -> f32 {
        match self.precision {
            Precision::F16 => self.lut[u16::from_le_bytes([src[2 * i], src[2 * i + 1]]) as usize],
            Precision::U8 => self.lut[src[i] as usize],
        }
    }
}

impl Decoded for RawDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        let src = &self.data[self.offsets[v]..self.offsets[v + 1]];
        let n = self.shape.slice_texels();
        match &self.mask {
            None => {
                out.par_chunks_mut(4096)
                    .enumerate()
                    .for_each(|(chunk, dst)| {
                        for (k, o) in dst.iter_mut().enumerate() {
                            *o = self.value(src, chunk * 4096 + k);
                        }
                    });
            }
            Some(m) => {
                out.fill(0.0);
                let list = m.defined(v);
                out.par_chunks_mut(3 * n).enumerate().for_each(|(l, dst)| {
                    let base = 3 * l * list.len();
                    for (j, &t) in list.iter().enumerate() {
                        for k in 0..3 {
                            dst[3 * t as usize + k] = self.value(src, base + 3 * j + k);
                        }
                    }
                });
            }
        }
        Ok(())
    }
}
