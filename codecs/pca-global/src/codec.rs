//! The `pca-global` codec.

use crate::fit::fit;
use crate::params::{
    MAX_COMPONENTS, MAX_EM_ITERATIONS, MAX_EM_TOLERANCE, MAX_OVERSAMPLING, MAX_POWER_ITERATIONS,
    PcaGlobalParams,
};
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::transform::Transform;
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use codec_pca_view::store::{
    check_payload_length, read_header, read_vector, write_header, write_view_blocks,
};
use codec_pca_view::{LinearModel, Precision};
use faer::Mat;

/// Payload format version written and accepted.
pub const FORMAT: u8 = 1;

/// One PCA over all ABRDFs (randomized SVD streamed over views).
#[derive(Debug, Clone)]
pub struct PcaGlobal(PcaGlobalParams);

impl Codec for PcaGlobal {
    type Params = PcaGlobalParams;
    const NAME: &'static str = "pca-global";
    const DESCRIPTION: &'static str =
        "one PCA of texels × (views·lights·3) by a randomized SVD streamed over views";
    const MONOTONE_KNOBS: &'static [&'static str] = &["components"];

    fn new(p: PcaGlobalParams) -> Result<Self> {
        let check = |name: &'static str, x: usize, lo: usize, hi: usize| {
            CodecError::check_range(Self::NAME, name, x, lo, hi)
        };
        check("components", p.components, 1, MAX_COMPONENTS)?;
        check("oversampling", p.oversampling, 0, MAX_OVERSAMPLING)?;
        check(
            "power_iterations",
            p.power_iterations,
            0,
            MAX_POWER_ITERATIONS,
        )?;
        check("em_iterations", p.em_iterations, 0, MAX_EM_ITERATIONS)?;
        CodecError::check_range(
            Self::NAME,
            "em_tolerance",
            p.em_tolerance,
            0.0,
            MAX_EM_TOLERANCE,
        )?;
        Ok(PcaGlobal(p))
    }

    fn params(&self) -> &PcaGlobalParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let (n, cols) = (s.slice_texels(), s.views * s.lights * 3);
        let k = self.0.components;
        if k > n.min(cols) {
            return Err(CodecError::parameter(
                Self::NAME,
                "components",
                k,
                format!(
                    "1..={} (min of texels {n} and views · lights · 3 = {cols})",
                    n.min(cols)
                ),
            ));
        }
        let settings = self.0.fit_settings(k, input.seed);
        let model = self
            .0
            .transform
            .fit_on(input, |input| fit(input, settings))
            .map_err(|e| e.into_codec_error(Self::NAME))?;
        write_model(out, &model.linear, s, self.0.precision, self.0.transform);
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let (p, transform, header) = read_header(
            &mut r,
            FORMAT,
            [
                "pca-global format",
                "pca-global precision",
                "pca-global transform",
            ],
        )?;
        let (n, d, views) = (shape.slice_texels(), 3 * shape.lights, shape.views);
        let cols = views.saturating_mul(d);
        let kmax = n.min(cols).min(MAX_COMPONENTS) as u32;
        let k = r.u32_in("pca-global components", 1..=kmax)? as usize;
        let expected = views
            .saturating_mul(p.vector_bytes(d))
            .saturating_mul(k)
            .saturating_add(views.saturating_mul(p.of_means().vector_bytes(d)))
            .saturating_add(k.saturating_mul(p.vector_bytes(n)));
        let detail = format_args!("for {shape:?} with {k} components");
        check_payload_length(
            &r,
            "pca-global payload length",
            header + 4,
            expected,
            detail,
        )?;
        let mut mean = Vec::with_capacity(cols);
        for _ in 0..views {
            mean.extend(read_vector(&mut r, d, p.of_means(), "pca-global mean")?);
        }
        let mut basis = Mat::<f32>::zeros(k, cols);
        for q in 0..k {
            for v in 0..views {
                let part = read_vector(&mut r, d, p, "pca-global basis")?;
                for (j, x) in part.into_iter().enumerate() {
                    basis[(q, v * d + j)] = x;
                }
            }
        }
        let mut weights = Mat::<f32>::zeros(n, k);
        for q in 0..k {
            let col = read_vector(&mut r, n, p, "pca-global weights")?;
            weights.col_as_slice_mut(q).copy_from_slice(&col);
        }
        r.finish("pca-global payload")?;
        let model = LinearModel {
            mean,
            basis,
            weights,
        };
        Ok(Box::new(PcaGlobalDecoded(shape, model, transform)))
    }
}

/// Writes a model: the header (`u8` format, `u8` precision, and the `u8` transform unless it is
/// linear), `u32` k, the mean per view, the basis per (component, view), the weights per
/// component.
fn write_model(out: &mut ByteWriter, m: &LinearModel, s: BtfShape, p: Precision, t: Transform) {
    write_header(out, FORMAT, p, t);
    out.u32(m.components() as u32);
    write_view_blocks(out, m, (s.views, 3 * s.lights), p);
}

/// A parsed `pca-global` stream: its shape, model and transform.
struct PcaGlobalDecoded(BtfShape, LinearModel, Transform);

impl Decoded for PcaGlobalDecoded {
    fn shape(&self) -> BtfShape {
        self.0
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        let PcaGlobalDecoded(s, model, transform) = self;
        btf_codec::check_view_buffer(*s, v, out)?;
        let d = 3 * s.lights;
        model.reconstruct_columns(v * d, d, out, &mut Vec::new());
        transform.inverse_in_place(out);
        Ok(())
    }
}
