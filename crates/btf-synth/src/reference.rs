//! The reference BTF: orthographic rectified images of the periodic tile, S x S stratified
//! subsamples per texel, streamed view by view.
//!
//! Architecture invariant: primary hits depend only on the view; they are traced once per view
//! and reused for every light. Output block layout: light-major, then row, then column.

use btf_core::Direction;
use btf_core::Rgb;
use glam::DVec3;
use rayon::prelude::*;

use std::sync::Arc;

use crate::brdf::Shader;
use crate::direct::{self, Block, BlockVisibility, Sample};
use crate::error::{Result, SynthError, check_direction};
use crate::lanes::{BrdfLanes, Lanes};
use crate::parallel::ParallelCaster;
use crate::scene::{Scene, SurfacePoint};
use crate::shadow_map::ShadowMap;
use crate::vdim::VdimParams;

/// How cast shadows are decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Visibility {
    /// One exact shadow ray per shading point and light.
    #[default]
    Exact,
    /// The FAST mode: per-light orthographic depth maps of the periodic tile, built by
    /// rasterizing the projected triangles (about 23 ms of one core per 1024² map, a few ms
    /// at 256², Button) and looked up once per (point, light) with a slope-scaled bias
    /// ([`crate::shadow_map`]). Approximate within about one map texel of shadow edges. At
    /// paper scale (reference 256²), 256 is the fast setting and 1024 the accurate one: ΔE
    /// against exact shadows 0.010–0.65 and 0.014–0.22 over the four models (BENCHMARKS.md).
    ShadowMap {
        /// Map resolution (texels per side).
        resolution: usize,
    },
}

/// Parameters of the reference BTF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReferenceParams {
    /// N: images are N x N.
    pub resolution: usize,
    /// S: S x S subsamples per texel at the centres of a regular S x S grid (deterministic).
    pub samples_per_axis: usize,
    /// Shadow mode.
    pub visibility: Visibility,
}

impl Default for ReferenceParams {
    fn default() -> Self {
        Self {
            resolution: 64,
            samples_per_axis: 1,
            visibility: Visibility::Exact,
        }
    }
}

impl ReferenceParams {
    /// Checks the ranges: resolution 1..=8192, samples 1..=16, shadow-map resolution 1..=16384.
    pub fn validate(&self) -> Result<()> {
        // The same grid ranges as a VDIM's.
        VdimParams {
            resolution: self.resolution,
            samples_per_axis: self.samples_per_axis,
        }
        .validate()?;
        if let Visibility::ShadowMap { resolution } = self.visibility
            && !(1..=16384).contains(&resolution)
        {
            return Err(SynthError::Parameter {
                name: "shadow map resolution",
                value: resolution.to_string(),
                expected: "1..=16384",
            });
        }
        Ok(())
    }
}

/// One streamed view of a reference BTF.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceView<'a> {
    /// Index of the view in the view list.
    pub view: usize,
    /// The view direction.
    pub direction: Direction,
    /// N.
    pub resolution: usize,
    /// `lights * N * N` values, light-major, then row, then column.
    pub values: &'a [Rgb],
    /// Number of (sub)samples of this view whose primary ray missed the geometry or hit a
    /// back-facing point (they contribute 0).
    pub invisible_samples: usize,
}

/// A traced primary subsample: `None` = miss or back-facing.
type Primary = Option<SurfacePoint>;

/// The primary subsamples of one view as shading samples of the direct-light kernel (same
/// order and hits as [`primaries`]) and the number of invisible ones.
fn primary_samples(scene: &Scene, v: DVec3, n: usize, s: usize) -> (Vec<Sample>, usize) {
    let caster = ParallelCaster::new(scene.tracer(), v);
    let per_texel = s * s;
    let mut out = vec![Sample::NONE; n * n * per_texel];
    let invisible: usize = out
        .par_chunks_mut(n * per_texel)
        .enumerate()
        .map(|(row, chunk)| {
            let mut missed = 0;
            for col in 0..n {
                for b in 0..s {
                    for a in 0..s {
                        let x = (col as f64 + (a as f64 + 0.5) / s as f64) / n as f64;
                        let y = (row as f64 + (b as f64 + 0.5) / s as f64) / n as f64;
                        let p = caster
                            .first_hit(scene.tracer(), x, y)
                            .map(|h| scene.surface(&h))
                            .filter(|p| scene.faces(p, v));
                        missed += usize::from(p.is_none());
                        chunk[col * per_texel + b * s + a] = Sample::new(p.as_ref(), v);
                    }
                }
            }
            missed
        })
        .sum();
    (out, invisible)
}

/// Traces the primary subsamples of one view (texel-major, S*S per texel) with the exact
/// parallel-ray caster of the view.
pub(crate) fn primaries(scene: &Scene, v: DVec3, n: usize, s: usize) -> Vec<Primary> {
    let caster = ParallelCaster::new(scene.tracer(), v);
    let per_texel = s * s;
    let mut out = vec![None; n * n * per_texel];
    out.par_chunks_mut(n * per_texel)
        .enumerate()
        .for_each(|(row, chunk)| {
            for col in 0..n {
                for b in 0..s {
                    for a in 0..s {
                        let x = (col as f64 + (a as f64 + 0.5) / s as f64) / n as f64;
                        let y = (row as f64 + (b as f64 + 0.5) / s as f64) / n as f64;
                        chunk[col * per_texel + b * s + a] = caster
                            .first_hit(scene.tracer(), x, y)
                            .map(|h| scene.surface(&h))
                            .filter(|p| scene.faces(p, v));
                    }
                }
            }
        });
    out
}

/// One view of the reference BTF.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceData {
    /// `lights * N * N` values, light-major, then row, then column.
    pub values: Vec<Rgb>,
    /// Number of (sub)samples whose primary ray missed the geometry or hit a back-facing
    /// point (they contribute 0).
    pub invisible_samples: usize,
}

/// Per-light visibility oracles of a reference computation.
pub(crate) enum LightVisibility {
    Exact(Vec<Arc<ParallelCaster>>),
    Maps(Vec<Arc<ShadowMap>>),
}

impl LightVisibility {
    pub(crate) fn new(scene: &Scene, lights: &[DVec3], params: &ReferenceParams) -> Self {
        match params.visibility {
            Visibility::Exact => Self::Exact(scene.casters(lights)),
            Visibility::ShadowMap { resolution } => Self::Maps(
                lights
                    .par_iter()
                    .map(|&l| scene.shadow_map(l, resolution))
                    .collect(),
            ),
        }
    }

    #[inline]
    fn lit(&self, li: usize, p: &SurfacePoint) -> bool {
        match self {
            Self::Exact(c) => c[li].sees(p),
            Self::Maps(m) => m[li].lit(p),
        }
    }
}

/// Exact shadow rays as the kernel's visibility.
struct ExactVisibility<'a>(&'a [Arc<ParallelCaster>]);

impl BlockVisibility for ExactVisibility<'_> {
    fn lit_block(&self, li: usize, block: &Block<'_>, raw: &mut [f32], _: &mut Vec<u32>) {
        let c = &self.0[li];
        for ((s, g), out) in block.samples.iter().zip(block.gl).zip(raw) {
            if *g > 0.0 {
                *out = f32::from(u8::from(c.sees_at(s.position, s.ng, s.triangle)));
            }
        }
    }
}

/// Shadow maps as the kernel's visibility: depths gathered per block, tested per lane.
struct MapVisibility<'a>(&'a [Arc<ShadowMap>]);

impl BlockVisibility for MapVisibility<'_> {
    fn lit_block(&self, li: usize, block: &Block<'_>, raw: &mut [f32], scratch: &mut Vec<u32>) {
        self.0[li].code_lanes(block.lanes, scratch, raw);
    }

    fn light_param(&self, li: usize) -> [f32; 4] {
        self.0[li].lane_params()
    }

    #[inline(always)]
    fn lit(raw: f32, gl: f32, z: f32, ngz: f32, param: [f32; 4]) -> f32 {
        ShadowMap::lit_from_code(raw, gl, z, ngz, param)
    }
}

fn check_inputs(
    params: &ReferenceParams,
    views: &[Direction],
    lights: &[Direction],
) -> Result<Vec<DVec3>> {
    params.validate()?;
    for v in views {
        check_direction("view", *v)?;
    }
    for l in lights {
        check_direction("light", *l)?;
    }
    Ok(lights
        .iter()
        .map(|l| DVec3::from_array(l.to_vec()))
        .collect())
}

/// Computes one view of the reference BTF: `lights * N * N` values and the number of
/// invisible subsamples. Primary hits are traced once and reused for every light; the
/// per-light casters (exact) or shadow maps are cached in the scene, so calling this view
/// after view costs no per-light set-up after the first call.
pub fn reference_view(
    scene: &Scene,
    view: Direction,
    lights: &[Direction],
    params: &ReferenceParams,
) -> Result<ReferenceData> {
    let mut out = ReferenceData {
        values: Vec::new(),
        invisible_samples: 0,
    };
    reference_view_into(scene, view, lights, params, &mut out)?;
    Ok(out)
}

/// [`reference_view`] into `out`, reusing its buffer (no allocation of the `lights * N * N`
/// values after the first view of a run).
pub fn reference_view_into(
    scene: &Scene,
    view: Direction,
    lights: &[Direction],
    params: &ReferenceParams,
    out: &mut ReferenceData,
) -> Result<()> {
    let lvec = check_inputs(params, &[view], lights)?;
    let vis = LightVisibility::new(scene, &lvec, params);
    render_view_into(scene, view, &lvec, params, &vis, out);
    Ok(())
}

/// A deterministic per-view key of the indirect-light sample sequence.
pub(crate) fn view_key(view: Direction) -> u64 {
    btf_core::rng::SplitMix64::new(view.theta.to_bits() ^ view.phi.to_bits().rotate_left(29))
        .next_u64()
}

/// One view into `out`: the light-tiled kernel of [`crate::direct`] for direct light, the
/// per-pair loop [`render_view`] when indirect light is on.
fn render_view_into(
    scene: &Scene,
    view: Direction,
    lights: &[DVec3],
    params: &ReferenceParams,
    vis: &LightVisibility,
    out: &mut ReferenceData,
) {
    if scene.indirect().bounces > 0 {
        *out = render_view(scene, view, lights, params, vis);
        return;
    }
    let n = params.resolution;
    let s = params.samples_per_axis;
    let v = DVec3::from_array(view.to_vec());
    let (samples, invisible) = primary_samples(scene, v, n, s);
    let brdf = BrdfLanes::new(&scene.material().brdf);
    let len = lights.len() * n * n;
    // Every value is written by the kernel: only growth needs initializing.
    out.values.truncate(len);
    out.values.resize(len, [0.0; 3]);
    let mut lanes = Lanes::default();
    let values = &mut out.values;
    match vis {
        LightVisibility::Exact(c) => {
            let vis = ExactVisibility(c);
            direct::shade(&samples, &mut lanes, s * s, lights, v, &brdf, values, &vis);
        }
        LightVisibility::Maps(m) => {
            let vis = MapVisibility(m);
            direct::shade(&samples, &mut lanes, s * s, lights, v, &brdf, values, &vis);
        }
    }
    out.invisible_samples = invisible;
}

/// The per-(texel, light) loop over `Option<SurfacePoint>` primaries (indirect light; the
/// oracle of the direct-light kernel in the tests).
pub(crate) fn render_view(
    scene: &Scene,
    view: Direction,
    lights: &[DVec3],
    params: &ReferenceParams,
    vis: &LightVisibility,
) -> ReferenceData {
    let view_key = view_key(view);
    let n = params.resolution;
    let s = params.samples_per_axis;
    let v = DVec3::from_array(view.to_vec());
    let prim = primaries(scene, v, n, s);
    let invisible = prim.iter().filter(|p| p.is_none()).count();
    let per_texel = s * s;
    let inv = 1.0 / per_texel as f64;
    let indirect = scene.indirect().bounces > 0;
    // Per-view and per-light dot products, computed once (the BRDF needs only n.l, n.v, l.v).
    let shader = Shader::new(&scene.material().brdf);
    let lv: Vec<f64> = lights.iter().map(|l| l.dot(v)).collect();
    let nv: Vec<f64> = prim
        .iter()
        .map(|p| p.as_ref().map_or(0.0, |p| p.shading_normal.dot(v)))
        .collect();
    let mut values = vec![[0.0f32; 3]; lights.len() * n * n];
    direct::for_each_light_row(&mut values, n, |li, row, out_row| {
        let l = lights[li];
        for (col, out) in out_row.iter_mut().enumerate() {
            let texel = row * n + col;
            let mut acc = [0.0f64; 3];
            for k in 0..per_texel {
                let idx = texel * per_texel + k;
                let Some(p) = &prim[idx] else {
                    continue;
                };
                // Early-out: a point facing away from the light gets no ray
                // (the test of `Scene::faces`).
                let nl = p.shading_normal.dot(l);
                let lit = nl > 0.0 && p.geometric_normal.dot(l) > 0.0 && vis.lit(li, p);
                if lit {
                    let d = shader.value(p.albedo, nl, nv[idx], lv[li]);
                    for c in 0..3 {
                        acc[c] += f64::from(d[c]);
                    }
                }
                if indirect {
                    let key = (view_key ^ ((li as u64) << 24)) ^ (texel * per_texel + k) as u64;
                    let ind = scene.indirect_light(p, v, l, key);
                    for c in 0..3 {
                        acc[c] += f64::from(ind[c]);
                    }
                }
            }
            *out = acc.map(|c| (c * inv) as f32);
        }
    });
    ReferenceData {
        values,
        invisible_samples: invisible,
    }
}

/// Streams the reference BTF view by view to `consumer` (views in order), on top of the
/// same per-view computation as [`reference_view`]. A consumer error stops the computation
/// and is returned as [`SynthError::Consumer`].
pub fn reference_btf<F, E>(
    scene: &Scene,
    views: &[Direction],
    lights: &[Direction],
    params: &ReferenceParams,
    mut consumer: F,
) -> Result<()>
where
    F: FnMut(&ReferenceView<'_>) -> std::result::Result<(), E>,
    E: std::fmt::Display,
{
    let lvec = check_inputs(params, views, lights)?;
    let vis = LightVisibility::new(scene, &lvec, params);
    let mut data = ReferenceData {
        values: Vec::new(),
        invisible_samples: 0,
    };
    for (vi, view) in views.iter().enumerate() {
        render_view_into(scene, *view, &lvec, params, &vis, &mut data);
        let block = ReferenceView {
            view: vi,
            direction: *view,
            resolution: params.resolution,
            values: &data.values,
            invisible_samples: data.invisible_samples,
        };
        consumer(&block).map_err(|e| SynthError::Consumer {
            view: vi,
            message: e.to_string(),
        })?;
    }
    Ok(())
}

/// Convenience: the whole reference BTF in memory (`views * lights * N * N`, view-major).
pub fn reference_btf_all(
    scene: &Scene,
    views: &[Direction],
    lights: &[Direction],
    params: &ReferenceParams,
) -> Result<Vec<Rgb>> {
    let mut all =
        Vec::with_capacity(views.len() * lights.len() * params.resolution * params.resolution);
    reference_btf(scene, views, lights, params, |b| {
        all.extend_from_slice(b.values);
        Ok::<(), SynthError>(())
    })?;
    Ok(all)
}
