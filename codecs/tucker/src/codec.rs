//! The `tucker` codec: parameters checked, payload written and parsed.

use crate::fit::{FitSettings, Ranks, TuckerModel, fit};
use crate::params::{
    MAX_CORE_COLUMNS, MAX_EM_ITERATIONS, MAX_ITERATIONS, MAX_MODE_RANK, MAX_TEXEL_RANK, Precision,
    TuckerParams,
};
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::transform::Transform;
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use codec_pca_view::store::{
    check_payload_length, read_header, read_vector, write_header, write_vector,
};
use faer::Mat;

/// Payload format version written and accepted.
pub const FORMAT: u8 = 1;

/// Tucker decomposition of texels × views × lights × colours (see the crate docs).
#[derive(Debug, Clone)]
pub struct Tucker(TuckerParams);

impl Tucker {
    /// The ranks used for an input of `shape`: each rank clamped to its mode's size, the texel
    /// rank to `min(texels, r_v · r_l · r_c)`. A product `r_v · r_l · r_c` above
    /// [`MAX_CORE_COLUMNS`] is a [`CodecError::Parameter`].
    pub fn ranks_for(&self, shape: BtfShape) -> Result<Ranks> {
        let p = &self.0;
        let views = p.views.min(shape.views);
        let lights = p.lights.min(shape.lights);
        let colours = p.colours.min(3);
        let cols = views * lights * colours;
        if cols > MAX_CORE_COLUMNS {
            return Err(CodecError::parameter(
                Self::NAME,
                "views · lights · colours",
                format!("{views} · {lights} · {colours} = {cols} (ranks clamped to the input)"),
                format!("at most {MAX_CORE_COLUMNS} core columns"),
            ));
        }
        Ok(Ranks {
            texels: p.texels.min(shape.slice_texels()).min(cols),
            views,
            lights,
            colours,
        })
    }

    /// The fit settings for an input of `shape`.
    pub fn fit_settings(&self, shape: BtfShape) -> Result<FitSettings> {
        Ok(FitSettings {
            ranks: self.ranks_for(shape)?,
            iterations: self.0.iterations,
            em_iterations: self.0.em_iterations,
            em_tolerance: self.0.em_tolerance,
            em_refit: self.0.em_refit,
        })
    }
}

impl Codec for Tucker {
    type Params = TuckerParams;
    const NAME: &'static str = "tucker";
    const DESCRIPTION: &'static str =
        "Tucker / N-mode SVD of texels × views × lights × colours, rank per mode, streamed";
    /// A larger rank of one mode keeps the leading factors of a smaller one (HOSVD).
    const MONOTONE_KNOBS: &'static [&'static str] = &["texels", "views", "lights"];

    fn new(p: TuckerParams) -> Result<Self> {
        let check = |name: &'static str, x: usize, lo: usize, hi: usize| {
            CodecError::check_range(Self::NAME, name, x, lo, hi)
        };
        check("texels", p.texels, 1, MAX_TEXEL_RANK)?;
        check("views", p.views, 1, MAX_MODE_RANK)?;
        check("lights", p.lights, 1, MAX_MODE_RANK)?;
        check("colours", p.colours, 1, 3)?;
        check("iterations", p.iterations, 0, MAX_ITERATIONS)?;
        check("em_iterations", p.em_iterations, 0, MAX_EM_ITERATIONS)?;
        CodecError::check_range(Self::NAME, "em_tolerance", p.em_tolerance, 0.0, 1.0)?;
        Ok(Tucker(p))
    }

    fn params(&self) -> &TuckerParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let st = self.fit_settings(input.shape())?;
        let (model, _) = self
            .0
            .transform
            .fit_on(input, |input| fit(input, st))
            .map_err(|e| CodecError::backend(Self::NAME, "fitting the Tucker model", e))?;
        write_model(out, &model, self.0.precision, self.0.transform);
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let (p, transform, header) = read_header(
            &mut r,
            FORMAT,
            ["tucker format", "tucker precision", "tucker transform"],
        )?;
        let (n, views, lights) = (shape.slice_texels(), shape.views, shape.lights);
        let cap = |x: usize| x.min(u32::MAX as usize) as u32;
        let rv = r.u32_in("tucker view rank", 1..=cap(views.min(MAX_MODE_RANK)))? as usize;
        let rl = r.u32_in("tucker light rank", 1..=cap(lights.min(MAX_MODE_RANK)))? as usize;
        let rc = r.u32_in("tucker colour rank", 1..=3)? as usize;
        let cols = rv * rl * rc;
        if cols > MAX_CORE_COLUMNS {
            return Err(CodecError::corrupt(
                "tucker core columns",
                cols,
                format!("at most {MAX_CORE_COLUMNS}"),
            ));
        }
        let rt_max = cap(n.min(cols).min(MAX_TEXEL_RANK));
        let rt = r.u32_in("tucker texel rank", 1..=rt_max)? as usize;
        let expected = [(rv, views), (rl, lights), (rc, 3), (rt, cols), (rt, n)]
            .iter()
            .fold(0usize, |acc, &(k, len)| {
                acc.saturating_add(k.saturating_mul(p.vector_bytes(len)))
            });
        let detail = format_args!("for {shape:?} with ranks {rt} × {rv} × {rl} × {rc}");
        check_payload_length(&r, "tucker payload length", header + 16, expected, detail)?;
        let mut columns = |rows: usize, k: usize, what: &'static str| -> Result<Mat<f32>> {
            let mut m = Mat::<f32>::zeros(rows, k);
            for q in 0..k {
                let col = read_vector(&mut r, rows, p, what)?;
                m.col_as_slice_mut(q).copy_from_slice(&col);
            }
            Ok(m)
        };
        let uv = columns(views, rv, "tucker view factor")?;
        let ul = columns(lights, rl, "tucker light factor")?;
        let uc = columns(3, rc, "tucker colour factor")?;
        let core_t = columns(cols, rt, "tucker core")?;
        let weights = columns(n, rt, "tucker weights")?;
        r.finish("tucker payload")?;
        Ok(Box::new(TuckerDecoded {
            shape,
            model: TuckerModel {
                views: uv,
                lights: ul,
                colours: uc,
                core: core_t.as_ref().transpose().to_owned(),
                weights,
            },
            transform,
        }))
    }
}

/// Writes a model: the header (`u8` format, `u8` precision, and the `u8` transform unless it is
/// linear), `u32` r_v, r_l, r_c, r_t, then the columns of the view, light and colour factors,
/// the rows of the core and the columns of the weights.
fn write_model(out: &mut ByteWriter, m: &TuckerModel, p: Precision, t: Transform) {
    let r = m.ranks();
    write_header(out, FORMAT, p, t);
    for k in [r.views, r.lights, r.colours, r.texels] {
        out.u32(k as u32);
    }
    for f in [&m.views, &m.lights, &m.colours] {
        for q in 0..f.ncols() {
            write_vector(out, f.col_as_slice(q), p);
        }
    }
    let mut row = vec![0.0f32; m.core.ncols()];
    for q in 0..m.core.nrows() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m.core[(q, j)];
        }
        write_vector(out, &row, p);
    }
    for q in 0..m.weights.ncols() {
        write_vector(out, m.weights.col_as_slice(q), p);
    }
}

/// A parsed `tucker` stream.
struct TuckerDecoded {
    shape: BtfShape,
    model: TuckerModel,
    /// Undone on every decoded view.
    transform: Transform,
}

impl Decoded for TuckerDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        btf_codec::check_view_buffer(self.shape, v, out)?;
        self.model.decode_view(v, out);
        self.transform.inverse_in_place(out);
        Ok(())
    }
}
