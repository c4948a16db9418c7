//! The direct-light kernel shared by the reference BTF and the Flat-BTF: the shading
//! samples of one view in one compact array (no `Option`: an invisible sample has zero
//! normals, so it faces no light and shades to 0), processed in blocks of texels × all
//! lights, so a block's samples stay in cache while every light is applied to them, and the
//! per-light terms (`l`, `l.v`) and per-sample terms (`n.v`) are computed once. The samples
//! are traced and kept in f64 ([`Sample`], for exact shadow rays); the light loop runs over
//! their f32 copy ([`Lanes`]) in vector loops: dot products, visibility, BRDF, one pass each.
//!
//! Architecture invariant: the kernel writes every output value (no zero-fill needed, so
//! output buffers are reused across views) and gives the values of the f64 per-pair loop
//! (kept for indirect light and as the test oracle) within f32 rounding (relative 1e-5).

use btf_core::Rgb;
use glam::DVec3;
use rayon::prelude::*;

use crate::lanes::{BrdfLanes, FusedBrdf, Lambert, LaneBrdf, Lanes, LanesRef, ShadeScratch};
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

/// Samples per parallel task (blocks of whole texels): the f32 lanes of 1024 samples and the
/// per-light scratch arrays take about 90 KiB, so a block stays in L2 while every light is
/// applied to it.
const BLOCK_SAMPLES: usize = 1024;

/// Runs `f(light, row, out_row)` in parallel over the rows of the light-major `n × n` images
/// in `values` (lights × n × n): one task per row of one light image, enough work per task
/// and many tasks.
pub(crate) fn for_each_light_row<T: Send>(
    values: &mut [T],
    n: usize,
    f: impl Fn(usize, usize, &mut [T]) + Sync + Send,
) {
    values
        .par_chunks_mut(n)
        .enumerate()
        .for_each(|(chunk, out_row)| f(chunk / n, chunk % n, out_row));
}

/// One block of samples, for one light, as [`BlockVisibility::lit_block`] reads it.
pub(crate) struct Block<'a> {
    /// Global index of `samples[0]`.
    pub first: usize,
    /// The samples.
    pub samples: &'a [Sample],
    /// The same samples as f32 arrays.
    pub lanes: &'a LanesRef<'a>,
    /// `n_g.l` of every sample where it faces the light, else `<= 0`.
    pub gl: &'a [f32],
}

/// Per-light visibility of a block of samples in two steps, so that a lookup table (a shadow
/// map) is gathered in one loop and tested inside the fused shading loop: `lit_block` writes
/// a raw value per sample, [`BlockVisibility::lit`] turns it into the lit factor per lane.
pub(crate) trait BlockVisibility: Sync {
    /// Writes the raw visibility value of every sample `j` of `block` with `block.gl[j] > 0`
    /// (the sample faces the light: `n_s.l > 0` and `n_g.l = gl[j] > 0`) of light `li` into
    /// `raw[j]`. Entries with `gl[j] <= 0` may hold anything finite. `scratch` is the task's
    /// integer scratch buffer.
    fn lit_block(&self, li: usize, block: &Block<'_>, raw: &mut [f32], scratch: &mut Vec<u32>);

    /// Per-light constants of [`BlockVisibility::lit`].
    fn light_param(&self, _li: usize) -> [f32; 4] {
        [0.0; 4]
    }

    /// The lit factor (1 lit, 0 shadowed) of a sample from its raw value, `n_g.l`, height
    /// `z` and `n_g.z`: by default the raw value is the factor.
    #[inline(always)]
    fn lit(raw: f32, _gl: f32, _z: f32, _ngz: f32, _param: [f32; 4]) -> f32 {
        raw
    }
}

/// `nl[j] = n_s.l` and `gl[j] = n_g.l` where both are positive (the sample faces the
/// light), else `gl[j] = -1` and `nl[j] = 0`: one vector loop.
fn facing_lanes(s: &LanesRef<'_>, l: [f32; 3], nl: &mut [f32], gl: &mut [f32]) {
    let n = nl.len();
    let (ns, ng) = (s.ns, s.ng);
    for j in 0..n.min(gl.len()).min(ns[0].len()).min(ng[0].len()) {
        let a = ns[0][j] * l[0] + ns[1][j] * l[1] + ns[2][j] * l[2];
        let g = ng[0][j] * l[0] + ng[1][j] * l[1] + ng[2][j] * l[2];
        let facing = (a > 0.0) & (g > 0.0);
        nl[j] = if facing { a } else { 0.0 };
        gl[j] = if facing { g } else { -1.0 };
    }
}

/// The lit factors in place of the raw visibility values (0 where not facing: `gl <= 0`).
/// The slices are separate arguments so the compiler knows they do not alias (and
/// vectorizes).
#[inline(always)]
fn lit_factors<V: BlockVisibility>(
    raw: &mut [f32],
    gl: &[f32],
    z: &[f32],
    ngz: &[f32],
    param: [f32; 4],
) {
    let n = raw.len().min(gl.len()).min(z.len()).min(ngz.len());
    for j in 0..n {
        let lit = V::lit(raw[j], gl[j], z[j], ngz[j], param);
        raw[j] = if gl[j] > 0.0 { lit } else { 0.0 };
    }
}

/// `out[j] = [r[j], g[j], b[j]]`.
#[inline(always)]
fn interleave(r: &[f32], g: &[f32], b: &[f32], out: &mut [Rgb]) {
    let n = out.len().min(r.len()).min(g.len()).min(b.len());
    for j in 0..n {
        out[j] = [r[j], g[j], b[j]];
    }
}

/// Per-task scratch of [`shade`].
#[derive(Default)]
struct Scratch {
    nl: Vec<f32>,
    gl: Vec<f32>,
    raw: Vec<f32>,
    idx: Vec<u32>,
    rgb: [Vec<f32>; 3],
    brdf: ShadeScratch,
}

/// The per-block slices of every light image of `out` (`images` images of `texels` values,
/// light-major), as disjoint mutable borrows: `result[b][li]` is block `b` of image `li`.
pub(crate) fn light_major_blocks(
    out: &mut [Rgb],
    texels: usize,
    block: usize,
) -> Vec<Vec<&mut [Rgb]>> {
    let images = out.len() / texels.max(1);
    let mut blocks: Vec<Vec<&mut [Rgb]>> = (0..texels.div_ceil(block.max(1)))
        .map(|_| Vec::with_capacity(images))
        .collect();
    for image in out.chunks_mut(texels.max(1)) {
        for (b, part) in image.chunks_mut(block.max(1)).enumerate() {
            blocks[b].push(part);
        }
    }
    blocks
}

/// Shades `samples` (texel-major, `per_texel` subsamples per texel) under every light of
/// `lights` into `out` (`lights.len()` images of `samples.len() / per_texel` texels,
/// light-major): the mean over subsamples of `pi f_r max(0, n.l)` where `n_s.l > 0`,
/// `n_g.l > 0` and `vis` says lit, else 0. Every value of `out` is written. The shading runs
/// in f32 over [`Lanes`] ([`BrdfLanes`]); `lanes` receives the f32 copy of `samples`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn shade<V: BlockVisibility>(
    samples: &[Sample],
    lanes: &mut Lanes,
    per_texel: usize,
    lights: &[DVec3],
    v: DVec3,
    brdf: &BrdfLanes,
    out: &mut [Rgb],
    vis: &V,
) {
    // The BRDF is dispatched once, so the fused loop is monomorphized per model.
    match brdf.fused() {
        Some(FusedBrdf::Lambert) => {
            shade_with(samples, lanes, per_texel, lights, v, &Lambert, out, vis)
        }
        Some(FusedBrdf::Phong(p)) => shade_with(samples, lanes, per_texel, lights, v, &p, out, vis),
        None => shade_with(samples, lanes, per_texel, lights, v, brdf, out, vis),
    }
}

/// [`shade`] with a BRDF evaluated per lane inside the fused loop (`B: LaneBrdf`).
#[allow(clippy::too_many_arguments)]
fn shade_with<V: BlockVisibility, B: LaneBrdf>(
    samples: &[Sample],
    lanes: &mut Lanes,
    per_texel: usize,
    lights: &[DVec3],
    v: DVec3,
    brdf: &B,
    out: &mut [Rgb],
    vis: &V,
) {
    let per_texel = per_texel.max(1);
    let texels = samples.len() / per_texel;
    if texels == 0 || lights.is_empty() {
        return;
    }
    debug_assert_eq!(out.len(), lights.len() * texels);
    lanes.fill_from(samples);
    let lanes = &*lanes;
    let l32: Vec<[f32; 3]> = lights
        .iter()
        .map(|l| [l.x as f32, l.y as f32, l.z as f32])
        .collect();
    let lv: Vec<f32> = lights.iter().map(|l| l.dot(v) as f32).collect();
    let block = (BLOCK_SAMPLES / per_texel).max(1);
    let blocks = light_major_blocks(out, texels, block);
    let inv = 1.0 / per_texel as f32;
    blocks
        .into_par_iter()
        .enumerate()
        .for_each_init(Scratch::default, |sc, (b, mut parts)| {
            let s0 = b * block * per_texel;
            let count = parts.first().map_or(0, |p| p.len()) * per_texel;
            let range = s0..s0 + count;
            let smp = &samples[range.clone()];
            let ln = lanes.slice(range);
            sc.nl.resize(count, 0.0);
            sc.gl.resize(count, 0.0);
            sc.raw.resize(count, 0.0);
            for c in &mut sc.rgb {
                c.resize(count, 0.0);
            }
            for (li, part) in parts.iter_mut().enumerate() {
                facing_lanes(&ln, l32[li], &mut sc.nl, &mut sc.gl);
                let block = Block {
                    first: s0,
                    samples: smp,
                    lanes: &ln,
                    gl: &sc.gl,
                };
                vis.lit_block(li, &block, &mut sc.raw, &mut sc.idx);
                lit_factors::<V>(&mut sc.raw, &sc.gl, ln.p[2], ln.ng[2], vis.light_param(li));
                let [r, g, bl] = &mut sc.rgb;
                brdf.shade_lanes(&ln, &sc.nl, lv[li], &sc.raw, &mut sc.brdf, [r, g, bl]);
                let [r, g, bl] = &sc.rgb;
                if per_texel == 1 {
                    interleave(r, g, bl, part);
                } else {
                    for (t, o) in part.iter_mut().enumerate() {
                        let k = t * per_texel..(t + 1) * per_texel;
                        let sum = |c: &[f32]| c[k.clone()].iter().sum::<f32>() * inv;
                        *o = [sum(r), sum(g), sum(bl)];
                    }
                }
            }
        });
}
