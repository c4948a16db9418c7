//! `texel-mean`: a codec that lives outside flatbtf's `codecs/` and is unknown to the
//! workspace's registry, to show (and test) that a user's own crate can register a codec and
//! run `experiments run` with it through [`experiments::main_with`].
//!
//! Model: each texel keeps one colour, the mean of its defined values over all views and
//! lights (the "flattest" ABRDF there is), quantized to `bits` bits over [0, max].
//!
//! | parameter | default | range | meaning |
//! | --- | --- | --- | --- |
//! | `bits` | 16 | 1..=16 | bits per channel of the stored means |
//!
//! Payload: f32 max, u8 bits, then rows · cols · 3 u16 codes (row-major, RGB).

use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use serde::{Deserialize, Serialize};

/// Parameters of [`TexelMean`].
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TexelMeanParams {
    /// Bits per channel (1..=16).
    pub bits: u32,
}

impl Default for TexelMeanParams {
    fn default() -> Self {
        Self { bits: 16 }
    }
}

/// The codec.
pub struct TexelMean(TexelMeanParams);

struct Means {
    shape: BtfShape,
    rgb: Vec<f32>,
}

impl Decoded for Means {
    fn shape(&self) -> BtfShape {
        self.shape
    }
    fn decode_view(&self, _v: usize, out: &mut [f32]) -> Result<()> {
        for slice in out.chunks_exact_mut(self.rgb.len()) {
            slice.copy_from_slice(&self.rgb);
        }
        Ok(())
    }
}

impl Codec for TexelMean {
    type Params = TexelMeanParams;
    const NAME: &'static str = "texel-mean";
    const DESCRIPTION: &'static str = "one mean colour per texel (an external example codec)";

    fn new(params: TexelMeanParams) -> Result<Self> {
        CodecError::check_range(Self::NAME, "bits", params.bits, 1, 16)?;
        Ok(Self(params))
    }

    fn params(&self) -> &TexelMeanParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let texels = s.rows * s.cols;
        let mut sum = vec![0.0f64; texels * 3];
        let mut count = vec![0usize; texels];
        for v in 0..s.views {
            let values = input.view_f32(v, None);
            for slice in values.chunks_exact(texels * 3) {
                for t in 0..texels {
                    if input.defined(v, t / s.cols, t % s.cols) {
                        count[t] += 1;
                        for k in 0..3 {
                            sum[3 * t + k] += f64::from(slice[3 * t + k]);
                        }
                    }
                }
            }
        }
        let means: Vec<f32> = sum
            .iter()
            .enumerate()
            .map(|(i, &x)| (x / count[i / 3].max(1) as f64).max(0.0) as f32)
            .collect();
        let max = means.iter().copied().fold(0.0f32, f32::max);
        let levels = ((1u32 << self.0.bits) - 1) as f32;
        out.f32(max);
        out.u8(self.0.bits as u8);
        for &m in &means {
            let code = if max > 0.0 {
                (m / max * levels).round()
            } else {
                0.0
            };
            out.u16(code as u16);
        }
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let max = r.f32("max")?;
        let bits = r.u8("bits")?;
        if !(1..=16).contains(&bits) || !max.is_finite() || max < 0.0 {
            return Err(CodecError::corrupt(
                "texel-mean header",
                format!("bits {bits}, max {max}"),
                "bits 1..=16 and a finite max >= 0",
            ));
        }
        let levels = ((1u32 << bits) - 1) as f32;
        let n = shape.rows * shape.cols * 3;
        let mut rgb = Vec::with_capacity(n.min(payload.len() / 2));
        for _ in 0..n {
            rgb.push(f32::from(r.u16("mean")?) / levels * max);
        }
        r.finish("texel-mean payload")?;
        Ok(Box::new(Means { shape, rgb }))
    }
}

/// The workspace's codecs plus `texel-mean`.
pub fn registry() -> btf_codec::Registry {
    let mut r = experiments::codecs::registry();
    r.register::<TexelMean>();
    r
}
