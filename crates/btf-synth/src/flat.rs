//! The Flat-BTF on a geometry image (report §3.3): per texel of the parameterization, the
//! appearance of its surface point, with a mask of the texels visible from each view.
//!
//! Architecture invariant: shadowing depends only on the light and is computed once per light
//! (then reused for every view); visibility depends only on the view. Values of texels not
//! visible from the view are 0 unless a hole filler is given; the mask says which are defined.

use btf_core::Direction;
use btf_core::fill::Filler;
use btf_core::tensor::{Image, ImageMask};
use btf_meso::Rgb;
use btf_param::GeometryImage;
use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Result, SynthError, check_direction};
use crate::scene::{Scene, SurfacePoint};

/// A hole filler: fills `values` (M x M, row-major) where `defined` is false, in place,
/// treating the image as periodic. E.g. an adapter over btf-core's push-pull.
pub type HoleFiller<'a> = &'a (dyn Fn(&mut [Rgb], &[bool], usize) + Sync);

/// Fills one M x M image in place with a btf-core [`Filler`] (e.g. the periodic
/// `PushPull::default()`), for use as a [`HoleFiller`]:
/// `flat_btf(.., Some(&|v, d, m| fill_with(&PushPull::default(), v, d, m)), ..)`.
/// If the filler fails (e.g. no texel is defined) the image is left unchanged (holes stay 0).
pub fn fill_with(filler: &(dyn Filler + Sync), values: &mut [Rgb], defined: &[bool], m: usize) {
    let (Ok(mut img), Ok(mask)) = (
        Image::from_data(m, m, values.to_vec()),
        ImageMask::from_bools(m, m, defined),
    ) else {
        return;
    };
    if filler.fill(&mut img, &mask).is_ok() && img.data.len() == values.len() {
        values.copy_from_slice(&img.data);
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

/// Which texel points see the direction `d` (facing and unoccluded); rayon-parallel.
fn seen_mask(scene: &Scene, points: &[Option<SurfacePoint>], d: DVec3) -> Vec<bool> {
    points
        .par_iter()
        .map(|p| {
            p.as_ref()
                .is_some_and(|p| scene.faces(p, d) && scene.sees(p, d))
        })
        .collect()
}

/// Streams the Flat-BTF of `gi` view by view to `consumer`. `fill` (optional) fills the holes
/// of every (view, light) image using the view's mask.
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
    if !(1..=8192).contains(&gi.resolution) {
        return Err(SynthError::Parameter {
            name: "geometry image resolution",
            value: gi.resolution.to_string(),
            expected: "1..=8192",
        });
    }
    for v in views {
        check_direction("view", *v)?;
    }
    for l in lights {
        check_direction("light", *l)?;
    }
    let m = gi.resolution;
    let points = texel_points(scene, gi)?;
    let lvec: Vec<DVec3> = lights
        .iter()
        .map(|l| DVec3::from_array(l.to_vec()))
        .collect();
    // Shadowing: once per light, reused for all views.
    let lit: Vec<Vec<bool>> = lvec.iter().map(|&l| seen_mask(scene, &points, l)).collect();
    let mut values = vec![[0.0f32; 3]; lights.len() * m * m];
    for (vi, view) in views.iter().enumerate() {
        let v = DVec3::from_array(view.to_vec());
        let mask = seen_mask(scene, &points, v);
        values
            .par_chunks_mut(m * m)
            .enumerate()
            .for_each(|(li, image)| {
                let l = lvec[li];
                for (k, out) in image.iter_mut().enumerate() {
                    *out = match (&points[k], mask[k]) {
                        (Some(p), true) => {
                            let d = scene.direct(p, v, l, lit[li][k]);
                            let key = (((vi as u64) << 40) ^ ((li as u64) << 24)) ^ k as u64;
                            let ind = scene.indirect_light(p, v, l, key);
                            [d[0] + ind[0], d[1] + ind[1], d[2] + ind[2]]
                        }
                        _ => [0.0; 3],
                    };
                }
                if let Some(f) = fill {
                    f(image, &mask, m);
                }
            });
        let block = FlatView {
            view: vi,
            direction: *view,
            resolution: m,
            values: &values,
            mask: &mask,
            filled: fill.is_some(),
        };
        consumer(&block).map_err(|e| SynthError::Consumer {
            view: vi,
            message: e.to_string(),
        })?;
    }
    Ok(())
}
