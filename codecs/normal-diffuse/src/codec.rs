//! [`NormalDiffuse`]: the [`Codec`] implementation (row-parallel fit, view-by-view decode),
//! and [`maps`], the decoded maps of a stream for the GPU decoder.

use crate::NAME;
use crate::fit::{FitSettings, Geometry, Sample, TexelFit, fit_texel};
use crate::model::{Lobe, shade, unit};
use crate::octahedral;
use crate::params::{NormalDiffuseParams, Specular};
use crate::payload::{self, Encoded, NormalDiffuseMaps};
use btf_codec::stream::{ByteWriter, read_container};
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use rayon::prelude::*;

/// The `normal-diffuse` codec (see the crate docs).
#[derive(Debug, Clone)]
pub struct NormalDiffuse {
    params: NormalDiffuseParams,
}

impl NormalDiffuse {
    fn settings(&self) -> FitSettings {
        FitSettings {
            exponent: (self.params.specular == Specular::Phong)
                .then_some(f64::from(self.params.exponent)),
            iterations: self.params.iterations,
            threshold: f64::from(self.params.threshold),
        }
    }

    /// Fits every texel of `input` (rows in parallel), without quantizing.
    pub fn fit(&self, input: &EncodeInput<'_>) -> Vec<TexelFit> {
        let s = input.shape();
        let geo = Geometry::new(input.views, input.lights);
        let set = self.settings();
        let rows: Vec<Vec<TexelFit>> = (0..s.rows)
            .into_par_iter()
            .map(|r| fit_row(input, &geo, &set, r))
            .collect();
        rows.into_iter().flatten().collect()
    }
}

/// Copies the RGB values of row `r` of slice `(v, l)` into `buf` (`3 · cols` values).
fn row_segment(input: &EncodeInput<'_>, v: usize, l: usize, r: usize, buf: &mut Vec<f32>) {
    let s = input.shape();
    buf.resize(3 * s.cols, 0.0);
    input.values.read_f32(3 * s.index(v, l, r, 0), buf);
}

/// Fits the texels of row `r`: gathers each texel's samples from the `(v, l)` slices (merged
/// over views without specular), then fits each texel.
fn fit_row(input: &EncodeInput<'_>, geo: &Geometry, set: &FitSettings, r: usize) -> Vec<TexelFit> {
    let s = input.shape();
    let (nv, nl, nc) = (s.views, s.lights, s.cols);
    let defined: Vec<bool> = (0..nv)
        .flat_map(|v| (0..nc).map(move |c| (v, c)))
        .map(|(v, c)| input.defined(v, r, c))
        .collect();
    let mut buf = Vec::with_capacity(3 * nc);
    if set.exponent.is_none() {
        let mut sums = vec![[0.0f64; 3]; nc * nl];
        let mut counts = vec![0u32; nc];
        for v in 0..nv {
            let def = &defined[v * nc..(v + 1) * nc];
            if !def.iter().any(|&d| d) {
                continue;
            }
            for (c, count) in counts.iter_mut().enumerate() {
                *count += u32::from(def[c]);
            }
            for l in 0..nl {
                row_segment(input, v, l, r, &mut buf);
                for c in (0..nc).filter(|&c| def[c]) {
                    let acc = &mut sums[c * nl + l];
                    for k in 0..3 {
                        acc[k] += f64::from(buf[3 * c + k]);
                    }
                }
            }
        }
        let mut samples = Vec::with_capacity(nl);
        (0..nc)
            .map(|c| {
                samples.clear();
                if counts[c] > 0 {
                    let w = counts[c] as f64;
                    samples.extend((0..nl).map(|l| Sample {
                        l: l as u16,
                        v: 0,
                        w: w as f32,
                        y: sums[c * nl + l].map(|x| (x / w) as f32),
                    }));
                }
                fit_texel(geo, &samples, set)
            })
            .collect()
    } else {
        let mut samples: Vec<Vec<Sample>> = (0..nc).map(|_| Vec::new()).collect();
        for v in 0..nv {
            let def = &defined[v * nc..(v + 1) * nc];
            if !def.iter().any(|&d| d) {
                continue;
            }
            for l in 0..nl {
                row_segment(input, v, l, r, &mut buf);
                for c in (0..nc).filter(|&c| def[c]) {
                    samples[c].push(Sample {
                        l: l as u16,
                        v: v as u16,
                        w: 1.0,
                        y: [buf[3 * c], buf[3 * c + 1], buf[3 * c + 2]],
                    });
                }
            }
        }
        samples.iter().map(|x| fit_texel(geo, x, set)).collect()
    }
}

/// Largest view or light count: sample indices are u16.
const MAX_DIRECTIONS: usize = u16::MAX as usize;

impl Codec for NormalDiffuse {
    type Params = NormalDiffuseParams;
    const NAME: &'static str = NAME;
    const DESCRIPTION: &'static str =
        "per texel a normal and a diffuse albedo (optional grey normalized Phong), least squares";

    fn new(params: NormalDiffuseParams) -> Result<Self> {
        params.validate()?;
        Ok(NormalDiffuse { params })
    }

    fn params(&self) -> &NormalDiffuseParams {
        &self.params
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        for (what, n) in [("view directions", s.views), ("light directions", s.lights)] {
            if n > MAX_DIRECTIONS {
                return Err(CodecError::Input {
                    what,
                    found: n.to_string(),
                    expected: format!("at most {MAX_DIRECTIONS}"),
                });
            }
        }
        let fits = self.fit(input);
        let normals: Vec<[u16; 2]> = fits.iter().map(|f| octahedral::encode(f.normal)).collect();
        let albedo: Vec<[f32; 3]> = fits.iter().map(|f| f.albedo.map(|x| x as f32)).collect();
        let ks: Vec<f32> = fits.iter().map(|f| f.ks as f32).collect();
        let encoded = Encoded {
            normals: &normals,
            albedo: &albedo,
            specular: (self.params.specular == Specular::Phong)
                .then_some((ks.as_slice(), self.params.exponent)),
            precision: self.params.precision,
        };
        payload::write(out, input.views, input.lights, &encoded);
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let p = payload::parse(shape, payload)?;
        Ok(Box::new(NormalDiffuseDecoded {
            shape,
            views: p.views.iter().map(|&d| unit(d)).collect(),
            lights: p.lights.iter().map(|&d| unit(d)).collect(),
            maps: p.maps,
        }))
    }
}

/// A parsed stream: evaluates the model of every texel for the lights of one view.
struct NormalDiffuseDecoded {
    shape: BtfShape,
    views: Vec<[f32; 3]>,
    lights: Vec<[f32; 3]>,
    maps: NormalDiffuseMaps,
}

impl Decoded for NormalDiffuseDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        let n = self.shape.slice_texels();
        let view = self.views[v];
        let m = &self.maps;
        out.par_chunks_mut(3 * n)
            .enumerate()
            .for_each(|(l, slice)| {
                let light = self.lights[l];
                for (t, px) in slice.chunks_exact_mut(3).enumerate() {
                    let lobe = m.specular.as_ref().map(|s| Lobe {
                        ks: s.ks[t],
                        exponent: s.exponent,
                    });
                    px.copy_from_slice(&shade(m.normals[t], light, view, m.albedo[t], lobe));
                }
            });
        Ok(())
    }
}

/// The decoded maps (normals, albedo, k_s and exponent) of a `normal-diffuse` stream, for the
/// GPU decoder. Errors: a corrupt container, a stream of another codec, a corrupt payload.
pub fn maps(stream: &[u8]) -> Result<NormalDiffuseMaps> {
    let (header, payload) = read_container(stream)?;
    if header.codec != NAME {
        return Err(CodecError::WrongCodec {
            found: header.codec,
            expected: NAME.to_string(),
        });
    }
    Ok(payload::parse(header.shape, payload)?.maps)
}
