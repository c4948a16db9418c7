//! [`LafortuneDecoded`]: a parsed stream that evaluates the fitted lobes view by view.

use crate::model::{Lobe, PairGeometry, TexelModel, lobe_value};
use crate::params::FitMode;
use crate::payload::{Payload, values_per_unit};
use btf_codec::{Decoded, Result};
use btf_core::BtfShape;
use rayon::prelude::*;

/// A decoded `lafortune` stream: per-unit parameters with the scale multiplied in, evaluated
/// on demand.
#[derive(Debug, Clone)]
pub struct LafortuneDecoded {
    shape: BtfShape,
    lobes: usize,
    fit: FitMode,
    /// `(a, b, lz)` of each (view, light) pair, view-major.
    geometry: Vec<[f32; 3]>,
    /// Per unit: ρ_d RGB, then per lobe ρ RGB, Cxy, Cz, n (amplitudes in sample units).
    values: Vec<f32>,
}

impl LafortuneDecoded {
    /// Builds the decoder of a checked payload for values of `shape`.
    pub fn new(shape: BtfShape, p: Payload) -> Self {
        let geometry = p
            .views
            .iter()
            .flat_map(|&v| {
                p.lights.iter().map(move |&l| {
                    let g = PairGeometry::new(v, l);
                    [g.a as f32, g.b as f32, g.lz as f32]
                })
            })
            .collect();
        let stride = values_per_unit(p.lobes);
        let mut values = p.values;
        for (unit, &s) in values.chunks_exact_mut(stride).zip(&p.scales) {
            for x in &mut unit[..3] {
                *x *= s;
            }
            for lobe in unit[3..].chunks_exact_mut(6) {
                for x in &mut lobe[..3] {
                    *x *= s;
                }
            }
        }
        LafortuneDecoded {
            shape,
            lobes: p.lobes,
            fit: p.fit,
            geometry,
            values,
        }
    }

    /// Lobes per unit.
    pub fn lobes(&self) -> usize {
        self.lobes
    }

    /// The fit mode of the stream.
    pub fn fit(&self) -> FitMode {
        self.fit
    }

    fn unit(&self, v: usize, t: usize) -> usize {
        match self.fit {
            FitMode::All => t,
            FitMode::PerView => v * self.shape.slice_texels() + t,
        }
    }

    /// The model of texel `(r, c)` in view `v` (the same for every view in `all` mode), in
    /// sample units; `None` when out of range.
    pub fn texel_model(&self, v: usize, r: usize, c: usize) -> Option<TexelModel> {
        let s = self.shape;
        if v >= s.views || r >= s.rows || c >= s.cols {
            return None;
        }
        let p = values_per_unit(self.lobes);
        let u = self.unit(v, r * s.cols + c);
        let x = &self.values[u * p..(u + 1) * p];
        Some(TexelModel {
            diffuse: [x[0], x[1], x[2]],
            lobes: x[3..]
                .chunks_exact(6)
                .map(|l| Lobe {
                    rho: [l[0], l[1], l[2]],
                    cxy: l[3],
                    cz: l[4],
                    n: l[5],
                })
                .collect(),
        })
    }
}

impl Decoded for LafortuneDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        let s = self.shape;
        let n = s.slice_texels();
        let p = values_per_unit(self.lobes);
        let first = self.unit(v, 0) * p;
        let params = &self.values[first..first + n * p];
        out.par_chunks_mut(3 * n)
            .enumerate()
            .for_each(|(l, slice)| {
                let [a, b, lz] = self.geometry[v * s.lights + l];
                if lz <= 0.0 {
                    slice.fill(0.0);
                    return;
                }
                for (o, x) in slice.chunks_exact_mut(3).zip(params.chunks_exact(p)) {
                    let mut rgb = [x[0], x[1], x[2]];
                    for lobe in x[3..].chunks_exact(6) {
                        let q = lobe_value(lobe[3], lobe[4], lobe[5], a, b);
                        if q > 0.0 {
                            for c in 0..3 {
                                rgb[c] += lobe[c] * q;
                            }
                        }
                    }
                    for c in 0..3 {
                        o[c] = rgb[c] * lz;
                    }
                }
            });
        Ok(())
    }
}
