//! `dfmf`: Bonn's decorrelated full matrix factorization (the UBO2014 DFMF `.btf` format) as a
//! flatbtf codec.
//!
//! The values are converted to three channels by a colour model (11 by default: log-luminance
//! and two chroma ratios, Bonn's choice; 0: linear RGB). Each channel forms the matrix of
//! `(views · lights) × (rows · cols)` (row `v · lights + l`, column `row · cols + col`), which
//! is factored by a truncated SVD into `U` (rows × k) and `S·Vᵀ` (columns × k), stored as f16
//! (balanced per component, so the larger of the two factors' entries match). A value is
//! `Σ_j U[row, j] · SVᵀ[column, j]`, then the colour model's inverse.
//!
//! The payload inside the flatbtf container is a complete UBO2014 `.btf` file
//! (`btf_measured::encode_dfmf`), so a converter can write it unwrapped
//! ([`btf_file_of_stream`]) and other tools (Bonn's btflib, btf-extractor) read it, and
//! `btf-measured` reads it as a `ubo2014:` model.
//!
//! Colour model 11 decodes clamped to [0, 1] (Bonn's decoder does so; values above 1 such
//! as highlights saturate): use `color_model = 0` for high-dynamic-range data.
//! Undefined texels of a Flat-BTF are replaced by the mean of the defined ones of the same
//! (view, light) before the factorization; they decode to finite values like every texel.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `components` | integer | 16 | 1..=65536 (capped at min(views · lights, rows · cols)) | SVD components per channel |
//! | `color_model` | integer | 11 | 0 \| 11 | 0: linear RGB channels; 11: ln(Y + 1e-5) and chroma ratios (U − ε)/Y, (V − ε)/Y, decoded clamped to [0, 1] |
//!
//! `components` is listed in [`btf_codec::Codec::MONOTONE_KNOBS`]: more components never raise
//! the error of a truncated SVD (beyond f16 rounding) and always raise the size.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use codec_dfmf::{Dfmf, DfmfParams, btf_file_of_stream};
//! let f = fixtures::smooth(btf_core::BtfShape::new(2, 3, 4, 4).unwrap());
//! let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
//! let codec = Dfmf::new(DfmfParams { components: 6, color_model: 0 }).unwrap();
//! let stream = codec.encode(&input).unwrap();
//! let decoded = Dfmf::decode(&stream).unwrap();
//! assert!(btf_codec::compare(&f.values, &decoded, None).max_abs < 3e-3); // full rank: f16 only
//! // The payload is a UBO2014 file: write it as is for other tools.
//! assert_eq!(&btf_file_of_stream(&stream).unwrap()[..9], b"!DFMF08FC");
//! ```
//!
//! # Payload
//!
//! The `.btf` file of `btf_measured::encode_dfmf`: `!DFMF08FC`, a version-1 common header
//! (264 bytes), the view and light directions, width and height, then the DFMF body (see
//! `btf_measured::ubo2014`). The decoder checks the file's views, lights, width and height
//! against the container's shape, every size field, that nothing follows, and that every
//! factor is finite.

use btf_codec::stream::ByteWriter;
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::{Btf, BtfShape};
use btf_measured::ubo2014::Body;
use btf_measured::{ColorModel, FactorOptions, Model, Region, ViewRead};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Parameters of `dfmf` (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DfmfParams {
    /// SVD components per channel (default 16).
    pub components: usize,
    /// Colour model code: 0 (RGB) or 11 (log-luminance + chroma, default).
    pub color_model: u32,
}

impl Default for DfmfParams {
    fn default() -> Self {
        DfmfParams {
            components: 16,
            color_model: 11,
        }
    }
}

impl DfmfParams {
    /// The colour model of `color_model` (checked by [`Dfmf::new`]).
    pub fn model(&self) -> ColorModel {
        if self.color_model == 0 {
            ColorModel::Rgb
        } else {
            ColorModel::LogLumaChroma
        }
    }
}

/// The DFMF codec.
#[derive(Debug, Clone)]
pub struct Dfmf(DfmfParams);

/// Largest `components`.
pub const MAX_COMPONENTS: usize = 1 << 16;

/// The `.btf` file inside a `dfmf` stream (the container's payload), for writing it
/// unwrapped: checks the container (magic, checksum) and that it is a `dfmf` stream.
pub fn btf_file_of_stream(stream: &[u8]) -> Result<&[u8]> {
    let (header, payload) = btf_codec::stream::read_container(stream)?;
    if header.codec != Dfmf::NAME {
        return Err(CodecError::WrongCodec {
            found: header.codec,
            expected: Dfmf::NAME.to_string(),
        });
    }
    Ok(payload)
}

/// The values to factor: a copy with undefined texels set to the mean of the defined ones of
/// their (view, light) slice (0 where a view has none).
fn filled_values(input: &EncodeInput<'_>) -> Result<Btf> {
    let s = input.shape();
    let n = s.slice_texels();
    let mut values = Vec::with_capacity(s.values());
    for v in 0..s.views {
        let view = input.view_f32(v, None);
        let Some(mask) = input.mask else {
            values.extend_from_slice(&view);
            continue;
        };
        let defined = mask.view_bools(v);
        let count = defined.iter().filter(|&&d| d).count();
        for l in 0..s.lights {
            let slice = &view[3 * l * n..3 * (l + 1) * n];
            let mut mean = [0.0f64; 3];
            for (t, px) in slice.chunks_exact(3).enumerate() {
                if defined[t] {
                    for ch in 0..3 {
                        mean[ch] += f64::from(px[ch]);
                    }
                }
            }
            let mean = mean.map(|m| {
                if count > 0 {
                    (m / count as f64) as f32
                } else {
                    0.0
                }
            });
            for (t, px) in slice.chunks_exact(3).enumerate() {
                values.extend_from_slice(if defined[t] { px } else { &mean });
            }
        }
    }
    Ok(Btf::from_f32(s, values)?)
}

impl Codec for Dfmf {
    type Params = DfmfParams;
    const NAME: &'static str = "dfmf";
    const DESCRIPTION: &'static str = "Bonn's DFMF: colour model, per-channel SVD of (views·lights) × texels, f16 factors; payload = a UBO2014 .btf file";
    const MONOTONE_KNOBS: &'static [&'static str] = &["components"];

    fn new(params: DfmfParams) -> Result<Self> {
        CodecError::check_range(
            Self::NAME,
            "components",
            params.components,
            1,
            MAX_COMPONENTS,
        )?;
        if ![0, 11].contains(&params.color_model) {
            return Err(CodecError::parameter(
                Self::NAME,
                "color_model",
                params.color_model,
                "0 (RGB) or 11 (log-luminance + chroma)",
            ));
        }
        Ok(Dfmf(params))
    }

    fn params(&self) -> &DfmfParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let values = filled_values(input)?;
        let opts = FactorOptions {
            components: self.0.components,
            color_model: self.0.model(),
            par: faer::Par::Seq,
        };
        let file = btf_measured::encode_dfmf(&values, input.views, input.lights, &opts)
            .map_err(|e| CodecError::backend(Self::NAME, "writing the DFMF file", e))?;
        out.bytes(&file);
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let model = Model::from_bytes(payload, Path::new("dfmf payload"))
            .map_err(|e| CodecError::corrupt("dfmf payload", e, "a DFMF .btf file"))?;
        let h = &model.header;
        let found = (h.body, h.views.len(), h.lights.len(), h.height, h.width);
        let expected = (
            Body::Dfmf,
            shape.views,
            shape.lights,
            shape.rows,
            shape.cols,
        );
        if found != expected {
            return Err(CodecError::corrupt(
                "dfmf file (body, views, lights, rows, cols)",
                format!("{found:?}"),
                format!("{expected:?} (the container's shape)"),
            ));
        }
        Ok(Box::new(DfmfDecoded { shape, model }))
    }
}

/// A parsed `dfmf` stream.
struct DfmfDecoded {
    shape: BtfShape,
    model: Model,
}

impl Decoded for DfmfDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        btf_codec::check_view_buffer(self.shape, v, out)?;
        let lights: Vec<usize> = (0..self.shape.lights).collect();
        let region = Region::full(self.shape.cols, self.shape.rows);
        self.model
            .decode_view(ViewRead::new(v, &lights, &region), out);
        Ok(())
    }
}
