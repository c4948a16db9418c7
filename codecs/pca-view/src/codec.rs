//! The `pca-view` codec: one PCA per view of the `texels × (lights · 3)` matrix.

use crate::linalg::{LinalgError, centered_view_rows, gram, project, to_f32, top_eigen, view_mean};
use crate::model::LinearModel;
use crate::params::{MaskMode, PcaViewParams, Precision};
use crate::store::{check_payload_length, read_header, read_vector, write_header, write_vector};
use btf_codec::stream::{ByteReader, ByteWriter, MAX_DIM};
use btf_codec::transform::Transform;
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use faer::{Mat, Par};
use rayon::prelude::*;

/// Payload format version written and accepted.
pub const FORMAT: u8 = 1;

/// Per-view PCA (Sattler, Sarlette and Klein 2003).
#[derive(Debug, Clone)]
pub struct PcaView(PcaViewParams);

/// The PCA of one view: mean (`d = lights · 3`), orthonormal basis (`k × d`) and weights
/// (`texels × k`), f32.
#[derive(Debug, Clone)]
pub struct ViewModel {
    /// Mean, components and weights.
    pub linear: LinearModel,
    /// Eigenvalues of the centered Gram, decreasing (encode side only; empty when decoded).
    pub eigenvalues: Vec<f64>,
}

/// Computes the PCA of view `v` of `input` with `k` components (see the crate docs for the
/// treatment of undefined texels); inner products run with `par`. A Gram that is not finite
/// or whose eigendecomposition fails is an error.
pub fn fit_view(
    input: &EncodeInput<'_>,
    v: usize,
    k: usize,
    mask: MaskMode,
    par: Par,
) -> std::result::Result<ViewModel, LinalgError> {
    let s = input.shape();
    let (n, d) = (s.slice_texels(), 3 * s.lights);
    let defined: Vec<bool> = match (input.mask, mask) {
        (Some(m), MaskMode::Weighted) => m.view_bools(v),
        _ => vec![true; n],
    };
    let mean = view_mean(input, v, |t| defined[t]);
    let x = centered_view_rows(input, v, &mean, |t| defined[t]);
    let (eigenvalues, basis) = top_eigen(&gram(&x, d, par), k)?;
    let basis = to_f32(basis.as_ref());
    let weights = project(&x, d, basis.as_ref(), par);
    let mean = mean.iter().map(|&m| m as f32).collect();
    Ok(ViewModel {
        linear: LinearModel {
            mean,
            basis,
            weights,
        },
        eigenvalues,
    })
}

impl Codec for PcaView {
    type Params = PcaViewParams;
    const NAME: &'static str = "pca-view";
    const DESCRIPTION: &'static str =
        "per-view PCA of texels × (lights·3): mean, k components and weights per view";
    const MONOTONE_KNOBS: &'static [&'static str] = &["components"];

    fn new(params: PcaViewParams) -> Result<Self> {
        let max = 3 * MAX_DIM as usize;
        if !(1..=max).contains(&params.components) {
            return Err(CodecError::parameter(
                Self::NAME,
                "components",
                params.components,
                format!("1..={max} (and at most lights · 3 of the input)"),
            ));
        }
        Ok(PcaView(params))
    }

    fn params(&self) -> &PcaViewParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let d = 3 * s.lights;
        let k = self.0.components;
        if k > d {
            return Err(CodecError::parameter(
                Self::NAME,
                "components",
                k,
                format!("1..={d} (lights · 3 of the input)"),
            ));
        }
        let p = self.0.precision;
        write_header(out, FORMAT, p, self.0.transform);
        out.u32(k as u32);
        // Views in parallel (2 in flight at a time on 2 cores); products sequential inside.
        let models: Vec<ViewModel> = self
            .0
            .transform
            .fit_on(input, |input| {
                (0..s.views)
                    .into_par_iter()
                    .map(|v| fit_view(input, v, k, self.0.mask, Par::Seq))
                    .collect::<std::result::Result<_, _>>()
            })
            .map_err(|e| e.into_codec_error(Self::NAME))?;
        for m in &models {
            write_model(out, &m.linear, p);
        }
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let (p, transform, header) = read_header(
            &mut r,
            FORMAT,
            [
                "pca-view format",
                "pca-view precision",
                "pca-view transform",
            ],
        )?;
        let (n, d) = (shape.slice_texels(), 3 * shape.lights);
        let k = r.u32_in("pca-view components", 1..=d as u32)? as usize;
        let per_view = (p.of_means().vector_bytes(d))
            .saturating_add(k.saturating_mul(p.vector_bytes(d)))
            .saturating_add(k.saturating_mul(p.vector_bytes(n)));
        let expected = shape.views.saturating_mul(per_view);
        let detail = format_args!("for {shape:?} with {k} components");
        check_payload_length(&r, "pca-view payload length", header + 4, expected, detail)?;
        let mut views = Vec::with_capacity(shape.views);
        for _ in 0..shape.views {
            views.push(read_model(&mut r, n, d, k, p)?);
        }
        r.finish("pca-view payload")?;
        Ok(Box::new(PcaViewDecoded {
            shape,
            views,
            transform,
        }))
    }
}

/// Writes one view model: mean, basis rows, weight columns.
fn write_model(out: &mut ByteWriter, m: &LinearModel, p: Precision) {
    write_vector(out, &m.mean, p.of_means());
    let (k, d) = (m.basis.nrows(), m.basis.ncols());
    let mut row = vec![0.0f32; d];
    for q in 0..k {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m.basis[(q, j)];
        }
        write_vector(out, &row, p);
    }
    for q in 0..k {
        write_vector(out, m.weights.col_as_slice(q), p);
    }
}

fn read_model(
    r: &mut ByteReader<'_>,
    n: usize,
    d: usize,
    k: usize,
    p: Precision,
) -> Result<LinearModel> {
    let mean = read_vector(r, d, p.of_means(), "pca-view mean")?;
    let mut basis = Mat::<f32>::zeros(k, d);
    for q in 0..k {
        let row = read_vector(r, d, p, "pca-view basis")?;
        for (j, x) in row.into_iter().enumerate() {
            basis[(q, j)] = x;
        }
    }
    let mut weights = Mat::<f32>::zeros(n, k);
    for q in 0..k {
        let col = read_vector(r, n, p, "pca-view weights")?;
        weights.col_as_slice_mut(q).copy_from_slice(&col);
    }
    Ok(LinearModel {
        mean,
        basis,
        weights,
    })
}

/// A parsed `pca-view` stream.
struct PcaViewDecoded {
    shape: BtfShape,
    views: Vec<LinearModel>,
    /// Undone on every decoded view.
    transform: Transform,
}

impl Decoded for PcaViewDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        // One model per view of the shape (checked by the parser).
        btf_codec::check_view_buffer(self.shape, v, out)?;
        let m = &self.views[v];
        m.reconstruct_columns(0, m.mean.len(), out, &mut Vec::new());
        self.transform.inverse_in_place(out);
        Ok(())
    }
}
