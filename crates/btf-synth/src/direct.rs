//! The direct-light kernel shared by the reference BTF and the Flat-BTF: the shading
//! samples of one view in one compact array (no `Option`: an invisible sample has zero
//! normals, so it faces no light and shades to 0), processed in blocks of texels × all
//! lights, so a block's samples stay in cache while every light is applied to them, and the
//! per-light terms (`l`, `l.v`) and per-sample terms (`n.v`) are computed once.
//!
//! Architecture invariant: the kernel writes every output value (no zero-fill needed, so
//! output buffers are reused across views) and gives the values of the per-pair loop it
//! replaced (same f64 dot products, same order of the subsample sums).

use btf_meso::Rgb;
use glam::DVec3;
use rayon::prelude::*;

use crate::brdf::Shader;
use crate::scene::SurfacePoint;

/// One shading sample: what the direct-light kernel needs of a surface point in a view.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    /// Unit shading normal (zero for an invisible sample).
    pub ns: DVec3,
    /// Unit geometric normal (zero for an invisible sample).
    pub ng: DVec3,
    /// Position (tile copy (0, 0)).
    pub position: DVec3,
    /// `n_s . v` of the view.
    pub nv: f64,
    /// Albedo.
    pub albedo: Rgb,
    /// Mesh triangle.
    pub triangle: u32,
}

impl Sample {
    /// The invisible sample: shades to 0 under every light.
    pub const NONE: Sample = Sample {
        ns: DVec3::ZERO,
        ng: DVec3::ZERO,
        position: DVec3::ZERO,
        nv: 0.0,
        albedo: [0.0; 3],
        triangle: u32::MAX,
    };

    /// The sample of `p` seen from `v`, or [`Sample::NONE`].
    #[inline]
    pub fn new(p: Option<&SurfacePoint>, v: DVec3) -> Self {
        p.map_or(Self::NONE, |p| Sample {
            ns: p.shading_normal,
            ng: p.geometric_normal,
            position: p.position,
            nv: p.shading_normal.dot(v),
            albedo: p.albedo,
            triangle: p.triangle,
        })
    }
}

/// Samples per parallel task (blocks of whole texels): 4096 samples are 384 KiB, in L2.
const BLOCK_SAMPLES: usize = 4096;

/// Per-light visibility of a block of samples, decided in one call so that a lookup table
/// (a shadow map) is gathered in a loop without branches (many loads in flight).
pub(crate) trait BlockVisibility: Sync {
    /// For every `j` with `gl[j] > 0` (the sample faces light `li`: `n_s.l > 0` and
    /// `n_g.l = gl[j] > 0`), sets `lit[j]` to whether `samples[j]` (global index `first + j`)
    /// is lit by light `li`; entries with `gl[j] <= 0` are ignored.
    fn lit_block(&self, li: usize, first: usize, samples: &[Sample], gl: &[f64], lit: &mut [bool]);
}

/// Per-task scratch of [`shade`].
struct Scratch {
    nl: Vec<f64>,
    gl: Vec<f64>,
    lit: Vec<bool>,
}

/// Shades `samples` (texel-major, `per_texel` subsamples per texel) under every light of
/// `lights` into `out` (`lights.len()` images of `samples.len() / per_texel` texels,
/// light-major): the mean over subsamples of `pi f_r max(0, n.l)` where `n_s.l > 0`,
/// `n_g.l > 0` and `vis` says lit, else 0. Every value of `out` is written.
pub(crate) fn shade<V: BlockVisibility>(
    samples: &[Sample],
    per_texel: usize,
    lights: &[DVec3],
    v: DVec3,
    shader: &Shader<'_>,
    out: &mut [Rgb],
    vis: &V,
) {
    let per_texel = per_texel.max(1);
    let texels = samples.len() / per_texel;
    if texels == 0 || lights.is_empty() {
        return;
    }
    debug_assert_eq!(out.len(), lights.len() * texels);
    let lv: Vec<f64> = lights.iter().map(|l| l.dot(v)).collect();
    let block = (BLOCK_SAMPLES / per_texel).max(1);
    // Per block of texels, the slices of every light image (safe disjoint borrows).
    let nblocks = texels.div_ceil(block);
    let mut blocks: Vec<Vec<&mut [Rgb]>> = (0..nblocks)
        .map(|_| Vec::with_capacity(lights.len()))
        .collect();
    for image in out.chunks_mut(texels) {
        for (b, part) in image.chunks_mut(block).enumerate() {
            blocks[b].push(part);
        }
    }
    let inv = 1.0 / per_texel as f64;
    blocks.into_par_iter().enumerate().for_each_init(
        || Scratch {
            nl: Vec::new(),
            gl: Vec::new(),
            lit: Vec::new(),
        },
        |scratch, (b, mut parts)| {
            let s0 = b * block * per_texel;
            let count = parts.first().map_or(0, |p| p.len()) * per_texel;
            let smp = &samples[s0..s0 + count];
            scratch.nl.resize(count, 0.0);
            scratch.gl.resize(count, 0.0);
            scratch.lit.resize(count, false);
            for (li, part) in parts.iter_mut().enumerate() {
                let l = lights[li];
                let lvl = lv[li];
                // Facing: gl > 0 marks the samples with n_s.l > 0 and n_g.l > 0.
                for ((s, nl), gl) in smp.iter().zip(&mut scratch.nl).zip(&mut scratch.gl) {
                    *nl = s.ns.dot(l);
                    let g = s.ng.dot(l);
                    *gl = if *nl > 0.0 && g > 0.0 { g } else { -1.0 };
                }
                vis.lit_block(li, s0, smp, &scratch.gl, &mut scratch.lit);
                let lit = |j: usize| scratch.gl[j] > 0.0 && scratch.lit[j];
                if per_texel == 1 {
                    for (j, o) in part.iter_mut().enumerate() {
                        *o = if lit(j) {
                            shader.value(smp[j].albedo, scratch.nl[j], smp[j].nv, lvl)
                        } else {
                            [0.0; 3]
                        };
                    }
                } else {
                    for (t, o) in part.iter_mut().enumerate() {
                        let mut acc = [0.0f64; 3];
                        for j in t * per_texel..(t + 1) * per_texel {
                            if lit(j) {
                                let d = shader.value(smp[j].albedo, scratch.nl[j], smp[j].nv, lvl);
                                for c in 0..3 {
                                    acc[c] += f64::from(d[c]);
                                }
                            }
                        }
                        *o = acc.map(|c| (c * inv) as f32);
                    }
                }
            }
        },
    );
}
