//! The Flat-BTF on a geometry image (report §3.3): per texel of the parameterization, the
//! appearance of its surface point, with a mask of the texels visible from each view.
//!
//! Architecture invariant: shadowing depends only on the light and is computed once per light
//! (then reused for every view); visibility depends only on the view. Values of texels not
//! visible from the view are 0 unless a hole filler is given; the mask says which are defined.

use btf_core::Direction;
use btf_core::PushPull;
use btf_core::Rgb;
use btf_core::fill::Filler;
use btf_core::tensor::ImageMask;
use btf_param::GeometryImage;
use glam::DVec3;
use rayon::prelude::*;

use crate::brdf::Shader;
use crate::direct::{self, Block, BlockVisibility, Sample};
use crate::error::{Result, SynthError, check_direction};
use crate::fill_view::PushPullPlan;
use crate::lanes::{BrdfLanes, Lanes};
use crate::parallel::ParallelCaster;
use crate::scene::{Scene, SurfacePoint};

/// A hole filler: fills `values` (M x M, row-major) where `defined` is false, in place,
/// treating the image as periodic. E.g. an adapter over btf-core's push-pull.
pub type HoleFiller<'a> = &'a (dyn Fn(&mut [Rgb], &[bool], usize) + Sync);

/// Fills one M x M image in place with a btf-core [`Filler`] (e.g. the periodic
/// `PushPull::default()`), for use as a [`HoleFiller`]:
/// `flat_btf(.., Some(&|v, d, m| fill_with(&PushPull::default(), v, d, m)), ..)`.
/// If the filler fails (e.g. no texel is defined) the image is left unchanged (holes stay 0).
pub fn fill_with(filler: &(dyn Filler + Sync), values: &mut [Rgb], defined: &[bool], m: usize) {
    let Ok(mask) = ImageMask::from_bools(m, m, defined) else {
        return;
    };
    if values.len() != m * m {
        return;
    }
    // On failure the slice may be partly written: restore it.
    let backup = values.to_vec();
    if filler.fill_slice(m, m, values, &mask).is_err() {
        values.copy_from_slice(&backup);
    }
}

/// One streamed view of a Flat-BTF.
#[derive(Debug, Clone, Copy)]
pub struct FlatView<'a> {
    /// Index of the view in the view list.
    pub view: usize,
    /// The view direction.
    pub direction: Direction,
    /// M: the parameter-space images are M x M.
    pub resolution: usize,
    /// `lights * M * M` values, light-major, then row (t), then column (s).
    pub values: &'a [Rgb],
    /// `M * M`: whether the texel's point is visible from the view (defined values).
    pub mask: &'a [bool],
    /// Whether holes were filled (values outside the mask are then extrapolated, not 0).
    pub filled: bool,
}

/// Per-texel shading points of a geometry image (`None` = texel not covered by the mesh).
fn texel_points(scene: &Scene, gi: &GeometryImage) -> Result<Vec<Option<SurfacePoint>>> {
    let m = gi.resolution;
    let count = m * m;
    for (what, len) in [
        ("geometry image positions", gi.position.len()),
        ("geometry image normals", gi.normal.len()),
        ("geometry image albedo", gi.albedo.len()),
        ("geometry image triangles", gi.triangle.len()),
    ] {
        if len != count {
            return Err(SynthError::Length {
                what,
                found: len,
                expected: count,
            });
        }
    }
    let ntri = scene.triangle_count();
    Ok((0..count)
        .map(|k| {
            let tri = gi.triangle[k];
            if tri as usize >= ntri {
                return None;
            }
            // The shading point lies exactly on its triangle (barycentrics of the texel
            // centre), so shadow-ray offsets along the geometric normal are reliable even
            // where the supersampled mean position of the geometry image is off the surface.
            let position = gi
                .bary
                .get(k)
                .filter(|b| b.iter().all(|c| c.is_finite()))
                .map_or(DVec3::from_array(gi.position[k]), |b| {
                    DVec3::from_array(scene.tracer().point_on(tri, *b))
                });
            let ng = DVec3::from_array(scene.tracer().geometric_normal(tri));
            if !position.is_finite() {
                return None;
            }
            let ns = DVec3::from_array(gi.normal[k])
                .try_normalize()
                .unwrap_or(ng);
            Some(SurfacePoint {
                position,
                shading_normal: ns,
                geometric_normal: ng,
                triangle: tri,
                albedo: gi.albedo[k],
            })
        })
        .collect())
}

/// Which texel points see the direction `d` (facing and unoccluded), with the exact
/// parallel-ray caster `caster` of `d`; rayon-parallel.
fn seen_mask(
    scene: &Scene,
    points: &[Option<SurfacePoint>],
    d: DVec3,
    caster: &ParallelCaster,
) -> Vec<bool> {
    points
        .par_iter()
        .map(|p| {
            p.as_ref()
                .is_some_and(|p| scene.faces(p, d) && caster.sees(p))
        })
        .collect()
}

/// The per-light shadow masks of the texel points as the kernel's visibility.
struct LitMasks<'a>(&'a [Vec<bool>]);

impl BlockVisibility for LitMasks<'_> {
    fn lit_block(&self, li: usize, block: &Block<'_>, vis: &mut [f32], _: &mut Vec<u32>) {
        let (first, n) = (block.first, vis.len());
        for (v, &lit) in vis.iter_mut().zip(&self.0[li][first..first + n]) {
            *v = f32::from(u8::from(lit));
        }
    }
}

/// One view of a Flat-BTF.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatViewData {
    /// The view direction.
    pub direction: Direction,
    /// `lights * M * M` values, light-major, then row (t), then column (s); 0 outside the mask.
    pub values: Vec<Rgb>,
    /// `M * M`: true where the texel's point is visible from the view (defined values).
    pub mask: Vec<bool>,
}

/// Computes Flat-BTF views of one geometry image under a fixed set of lights.
///
/// Architecture invariant: the texel points and the per-light shadow masks are computed once
/// in [`FlatBtfBuilder::new`]; a view costs one visibility mask plus the shading.
#[derive(Debug, Clone)]
pub struct FlatBtfBuilder<'a> {
    scene: &'a Scene,
    m: usize,
    points: Vec<Option<SurfacePoint>>,
    lights: Vec<DVec3>,
    /// Per light, per texel: lit (facing the light and unoccluded).
    lit: Vec<Vec<bool>>,
}

impl<'a> FlatBtfBuilder<'a> {
    /// Prepares the texel points of `gi` and the shadow mask of every light.
    pub fn new(scene: &'a Scene, gi: &GeometryImage, lights: &[Direction]) -> Result<Self> {
        if !(1..=8192).contains(&gi.resolution) {
            return Err(SynthError::Parameter {
                name: "geometry image resolution",
                value: gi.resolution.to_string(),
                expected: "1..=8192",
            });
        }
        for l in lights {
            check_direction("light", *l)?;
        }
        let points = texel_points(scene, gi)?;
        let lvec: Vec<DVec3> = lights
            .iter()
            .map(|l| DVec3::from_array(l.to_vec()))
            .collect();
        let casters = scene.casters(&lvec);
        let lit = lvec
            .iter()
            .zip(&casters)
            .map(|(&l, c)| seen_mask(scene, &points, l, c))
            .collect();
        Ok(Self {
            scene,
            m: gi.resolution,
            points,
            lights: lvec,
            lit,
        })
    }

    /// M: the parameter-space images are M x M.
    pub fn resolution(&self) -> usize {
        self.m
    }

    /// The texel points, the per-light shadow masks and the light vectors (for the geometric
    /// term of `crate::shading`).
    pub(crate) fn shading_parts(&self) -> (&[Option<SurfacePoint>], &[Vec<bool>], &[DVec3]) {
        (&self.points, &self.lit, &self.lights)
    }

    /// Number of lights.
    pub fn light_count(&self) -> usize {
        self.lights.len()
    }

    /// The Flat-BTF of one texel `k` (index `row * M + col`) in view `v`: whether its point is
    /// visible from `v` (defined), and its value under every light (0 when undefined). Costs
    /// one visibility ray plus one shading per light, instead of a whole view: for experiments
    /// that follow a few texels (report Table 3).
    pub fn texel(&self, v: Direction, k: usize) -> Result<(bool, Vec<Rgb>)> {
        check_direction("view", v)?;
        let lights = self.lights.len();
        let Some(Some(p)) = self.points.get(k) else {
            return Ok((false, vec![[0.0; 3]; lights]));
        };
        let vv = DVec3::from_array(v.to_vec());
        if !(self.scene.faces(p, vv) && self.scene.sees(p, vv)) {
            return Ok((false, vec![[0.0; 3]; lights]));
        }
        let vkey = crate::reference::view_key(v);
        let indirect = self.scene.indirect().bounces > 0;
        let values = self
            .lights
            .iter()
            .zip(&self.lit)
            .enumerate()
            .map(|(li, (&l, lit))| {
                let mut d = self.scene.direct(p, vv, l, lit[k]);
                if indirect {
                    // The same sample sequence as `view`, so both give identical values.
                    let key = (vkey ^ ((li as u64) << 24)) ^ k as u64;
                    let ind = self.scene.indirect_light(p, vv, l, key);
                    for c in 0..3 {
                        d[c] += ind[c];
                    }
                }
                d
            })
            .collect();
        Ok((true, values))
    }

    /// The undefined-texel mask of view `v` alone (true where the texel's point is visible
    /// from `v`): what [`FlatBtfBuilder::view`] returns as `mask`, without the shading.
    pub fn visibility(&self, v: Direction) -> Result<Vec<bool>> {
        check_direction("view", v)?;
        let d = DVec3::from_array(v.to_vec());
        let caster = ParallelCaster::new(self.scene.tracer(), d);
        Ok(seen_mask(self.scene, &self.points, d, &caster))
    }

    /// [`FlatBtfBuilder::visibility`] with the view's caster already built.
    pub(crate) fn visibility_with(&self, v: Direction, caster: &ParallelCaster) -> Vec<bool> {
        seen_mask(
            self.scene,
            &self.points,
            DVec3::from_array(v.to_vec()),
            caster,
        )
    }

    /// The Flat-BTF of view `v`: values (0 outside the mask) and the visibility mask.
    pub fn view(&self, v: Direction) -> Result<FlatViewData> {
        check_direction("view", v)?;
        Ok(self.view_keyed(v, crate::reference::view_key(v)))
    }

    /// [`FlatBtfBuilder::view`] into `out`, reusing its buffers (no allocation of the
    /// `lights * M * M` values after the first view of a run).
    pub fn view_into(&self, v: Direction, out: &mut FlatViewData) -> Result<()> {
        check_direction("view", v)?;
        self.view_keyed_into(v, crate::reference::view_key(v), out);
        Ok(())
    }

    fn view_keyed(&self, view: Direction, vkey: u64) -> FlatViewData {
        let mut out = FlatViewData {
            direction: view,
            values: Vec::new(),
            mask: Vec::new(),
        };
        self.view_keyed_into(view, vkey, &mut out);
        out
    }

    fn view_keyed_into(&self, view: Direction, vkey: u64, out: &mut FlatViewData) {
        if self.scene.indirect().bounces > 0 {
            *out = self.view_keyed_pairs(view, vkey);
            return;
        }
        let scene = self.scene;
        let m = self.m;
        let v = DVec3::from_array(view.to_vec());
        let caster = ParallelCaster::new(scene.tracer(), v);
        let mask = seen_mask(scene, &self.points, v, &caster);
        let brdf = BrdfLanes::new(&scene.material().brdf);
        // Texels outside the mask shade to 0 (zero normals), as the per-pair loop leaves them.
        let samples: Vec<Sample> = self
            .points
            .par_iter()
            .zip(mask.par_iter())
            .map(|(p, &seen)| Sample::new(p.as_ref().filter(|_| seen), v))
            .collect();
        // Every value is written by the kernel: only growth needs initializing.
        let len = self.lights.len() * m * m;
        out.values.truncate(len);
        out.values.resize(len, [0.0; 3]);
        // `lit` includes the facing test the kernel repeats.
        let mut lanes = Lanes::default();
        direct::shade(
            &samples,
            &mut lanes,
            1,
            &self.lights,
            v,
            &brdf,
            &mut out.values,
            &LitMasks(&self.lit),
        );
        out.direction = view;
        out.mask = mask;
    }

    /// The per-(texel, light) loop (indirect light; the oracle of the kernel in the tests).
    pub(crate) fn view_keyed_pairs(&self, view: Direction, vkey: u64) -> FlatViewData {
        let scene = self.scene;
        let m = self.m;
        let v = DVec3::from_array(view.to_vec());
        let caster = ParallelCaster::new(scene.tracer(), v);
        let mask = seen_mask(scene, &self.points, v, &caster);
        let indirect = scene.indirect().bounces > 0;
        let shader = Shader::new(&scene.material().brdf);
        let nv: Vec<f64> = self
            .points
            .iter()
            .map(|p| p.as_ref().map_or(0.0, |p| p.shading_normal.dot(v)))
            .collect();
        let mut values = vec![[0.0f32; 3]; self.lights.len() * m * m];
        direct::for_each_light_row(&mut values, m, |li, row, out_row| {
            let l = self.lights[li];
            let lv = l.dot(v);
            let lit = &self.lit[li];
            for (col, out) in out_row.iter_mut().enumerate() {
                let k = row * m + col;
                let (Some(p), true) = (&self.points[k], mask[k]) else {
                    continue;
                };
                let mut d = if lit[k] {
                    shader.value(p.albedo, p.shading_normal.dot(l), nv[k], lv)
                } else {
                    [0.0; 3]
                };
                if indirect {
                    let key = (vkey ^ ((li as u64) << 24)) ^ k as u64;
                    let ind = scene.indirect_light(p, v, l, key);
                    for c in 0..3 {
                        d[c] += ind[c];
                    }
                }
                *out = d;
            }
        });
        FlatViewData {
            direction: view,
            values,
            mask,
        }
    }

    /// A filled copy of `data.values`: every light image has its holes (outside `data.mask`)
    /// filled by `filler` (e.g. the periodic `btf_core::fill::PushPull::default()`), in
    /// parallel over lights. An image the filler rejects (e.g. no defined texel) keeps 0.
    pub fn fill<F: Filler + Sync + ?Sized>(&self, data: &FlatViewData, filler: &F) -> Vec<Rgb> {
        let m = self.m;
        let mut out = data.values.clone();
        if data.mask.len() != m * m || !out.len().is_multiple_of(m * m) {
            return out;
        }
        let mask = ImageMask::from_bools(m, m, &data.mask);
        let Ok(mask) = mask else {
            return out;
        };
        // Image by image, in place; an image the filler rejects gets its unfilled values back.
        out.par_chunks_mut(m * m)
            .zip(data.values.par_chunks(m * m))
            .for_each(|(image, original)| {
                if filler.fill_slice(m, m, image, &mask).is_err() {
                    image.copy_from_slice(original);
                }
            });
        out
    }
}

impl FlatBtfBuilder<'_> {
    /// [`FlatBtfBuilder::fill`] with btf-core's push-pull, the same values (within f32
    /// rounding of nothing: the same operations) at a fraction of the cost: the pyramid
    /// weights of the view's mask are computed once ([`PushPullPlan`]) and applied to every
    /// light image, in parallel over lights. An image with a non-finite defined value, or a
    /// view with no defined texel, keeps its unfilled values.
    pub fn fill_push_pull(&self, data: &FlatViewData, filler: &PushPull) -> Vec<Rgb> {
        let mut out = data.clone();
        self.fill_push_pull_in_place(&mut out, filler);
        out.values
    }

    /// [`FlatBtfBuilder::fill_push_pull`] in place: fills the holes of `data.values`
    /// (no copy of the view).
    pub fn fill_push_pull_in_place(&self, data: &mut FlatViewData, filler: &PushPull) {
        let m = self.m;
        if data.mask.len() != m * m || !data.values.len().is_multiple_of(m * m) {
            return;
        }
        if let Ok(plan) = PushPullPlan::new(filler, m, m, &data.mask) {
            // A failing slice is left unchanged by the plan (its unfilled values).
            let _ = plan.fill_slices(&mut data.values);
        }
    }
}

/// Streams the Flat-BTF of `gi` view by view to `consumer` (on top of [`FlatBtfBuilder`]).
/// `fill` (optional) fills the holes of every (view, light) image using the view's mask.
pub fn flat_btf<F, E>(
    scene: &Scene,
    gi: &GeometryImage,
    views: &[Direction],
    lights: &[Direction],
    fill: Option<HoleFiller<'_>>,
    mut consumer: F,
) -> Result<()>
where
    F: FnMut(&FlatView<'_>) -> std::result::Result<(), E>,
    E: std::fmt::Display,
{
    for v in views {
        check_direction("view", *v)?;
    }
    let builder = FlatBtfBuilder::new(scene, gi, lights)?;
    let m = builder.m;
    for (vi, view) in views.iter().enumerate() {
        let mut data = builder.view_keyed(*view, ((vi as u64) << 40) ^ 0x5EED);
        if let Some(f) = fill {
            let mask = &data.mask;
            data.values
                .par_chunks_mut(m * m)
                .for_each(|image| f(image, mask, m));
        }
        let block = FlatView {
            view: vi,
            direction: *view,
            resolution: m,
            values: &data.values,
            mask: &data.mask,
            filled: fill.is_some(),
        };
        consumer(&block).map_err(|e| SynthError::Consumer {
            view: vi,
            message: e.to_string(),
        })?;
    }
    Ok(())
}
