//! Geometry images: per Flat-BTF texel, the surface point it stands for.
//!
//! Rasterization happens in parameter space: each (sub)sample of a texel is located among the
//! parameter-space triangles (bucket grid, barycentric test with [`crate::uv_locator::INSIDE_TOLERANCE`]), and
//! the vertex attributes are interpolated with its barycentrics. A sample that no triangle
//! contains (a gap) takes the nearest triangle in parameter space, so there are never holes.

use btf_meso::{Albedo, Mesh};
use rayon::prelude::*;

use crate::mesh_check::check_mesh;
use crate::uv_locator::{Located, UvLocator};
use crate::{ParamError, Parameterization};

/// Smallest accepted geometry image resolution.
pub const MIN_RESOLUTION: usize = 1;
/// Largest accepted geometry image resolution.
pub const MAX_RESOLUTION: usize = 16384;
/// Smallest accepted supersampling factor.
pub const MIN_SUPERSAMPLE: usize = 1;
/// Largest accepted supersampling factor (per axis).
pub const MAX_SUPERSAMPLE: usize = 16;

/// Per-texel maps in parameter space, `resolution x resolution`, index `row * resolution + col`,
/// texel centre at s = (col + 0.5) / N, t = (row + 0.5) / N.
///
/// Architecture invariant: every texel is defined (no holes): `position`, `normal` and `albedo`
/// are finite and `normal` has unit length; a texel whose centre no triangle contains takes
/// the nearest triangle (and lowers `coverage`).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryImage {
    /// N (the image is N x N).
    pub resolution: usize,
    /// 3D surface position per texel (mean over the subsamples).
    pub position: Vec<[f64; 3]>,
    /// Unit interpolated shading normal per texel (normalized mean of the subsamples' unit
    /// normals).
    pub normal: Vec<[f64; 3]>,
    /// Linear RGB albedo per texel (mean of the albedo at the subsamples' 3D positions).
    pub albedo: Vec<[f32; 3]>,
    /// Triangle id per texel: the triangle holding the texel centre.
    pub triangle: Vec<u32>,
    /// Barycentric coordinates of the texel centre in `triangle` (of the closest point of the
    /// triangle when the centre lies outside every triangle).
    pub bary: Vec<[f64; 3]>,
    /// Subsamples per texel and axis (`supersample^2` per texel).
    pub supersample: usize,
    /// Fraction of texels whose centre lies inside some triangle without the nearest-triangle
    /// fallback (1.0 for a parameterization that tiles the unit square).
    pub coverage: f64,
}

impl GeometryImage {
    /// Index of texel (col, row).
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.resolution + col
    }

    /// Parameter-space centre (s, t) of texel (col, row).
    pub fn texel_centre(&self, col: usize, row: usize) -> [f64; 2] {
        texel_centre(self.resolution, col, row)
    }

    /// Fraction of texels whose centre lies inside some triangle (the `coverage` field).
    pub fn coverage(&self) -> f64 {
        self.coverage
    }

    /// Number of texels whose centre needed the nearest-triangle fallback.
    pub fn fallback_texels(&self) -> usize {
        let n = (self.resolution * self.resolution) as f64;
        ((1.0 - self.coverage) * n).round() as usize
    }
}

/// Parameter-space centre (s, t) of texel (col, row) of an N x N image.
pub fn texel_centre(resolution: usize, col: usize, row: usize) -> [f64; 2] {
    let n = resolution as f64;
    [(col as f64 + 0.5) / n, (row as f64 + 0.5) / n]
}

fn normalize(v: [f64; 3]) -> Option<[f64; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l > 1e-300 && l.is_finite()).then(|| [v[0] / l, v[1] / l, v[2] / l])
}

/// Attributes interpolated at one sample.
struct Sample {
    position: [f64; 3],
    normal: [f64; 3],
}

fn interpolate(mesh: &Mesh, face_normal: &[[f64; 3]], loc: &Located) -> Sample {
    let t = mesh.triangles[loc.triangle as usize];
    let b = loc.bary;
    let mut p = [0.0; 3];
    let mut n = [0.0; 3];
    for k in 0..3 {
        let pv = mesh.positions[t[k] as usize];
        let nv = mesh.normals[t[k] as usize];
        for c in 0..3 {
            p[c] += b[k] * pv[c];
            n[c] += b[k] * nv[c];
        }
    }
    let normal = normalize(n).unwrap_or(face_normal[loc.triangle as usize]);
    Sample {
        position: p,
        normal,
    }
}

fn face_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    mesh.triangles
        .iter()
        .map(|t| {
            let p0 = mesh.positions[t[0] as usize];
            let p1 = mesh.positions[t[1] as usize];
            let p2 = mesh.positions[t[2] as usize];
            let c = crate::distortion::triangle_cross(p0, p1, p2);
            normalize(c.to_array()).unwrap_or([0.0, 0.0, 1.0])
        })
        .collect()
}

/// One rasterized texel.
struct Texel {
    position: [f64; 3],
    normal: [f64; 3],
    albedo: [f32; 3],
    triangle: u32,
    bary: [f64; 3],
    inside: bool,
}

/// Rasterizes the geometry image of `mesh` under `param` at `resolution` x `resolution`
/// texels with `supersample` x `supersample` regular subsamples per texel.
///
/// Subsample (a, b) of texel (col, row) sits at s = (col + (a + 0.5) / S) / N,
/// t = (row + (b + 0.5) / S) / N. Positions and albedos (evaluated at each subsample's 3D
/// position) are averaged, unit normals averaged and normalized. The triangle id and the
/// barycentrics are those of the texel centre. Cost: `N^2 (S^2 + 1)` point locations, in
/// parallel over rows.
///
/// Errors: resolution outside [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`], supersample outside
/// [`MIN_SUPERSAMPLE`]..=[`MAX_SUPERSAMPLE`], a structural mesh error, a normal count or uv
/// count mismatch, a non-finite uv, or no triangle with a non-zero parameter-space area.
pub fn geometry_image(
    mesh: &Mesh,
    param: &Parameterization,
    albedo: &Albedo,
    resolution: usize,
    supersample: usize,
) -> Result<GeometryImage, ParamError> {
    if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&resolution) {
        return Err(ParamError::InvalidResolution {
            value: resolution,
            min: MIN_RESOLUTION,
            max: MAX_RESOLUTION,
        });
    }
    if !(MIN_SUPERSAMPLE..=MAX_SUPERSAMPLE).contains(&supersample) {
        return Err(ParamError::InvalidSupersample {
            value: supersample,
            min: MIN_SUPERSAMPLE,
            max: MAX_SUPERSAMPLE,
        });
    }
    check_mesh(mesh, false)?;
    if mesh.normals.len() != mesh.positions.len() {
        return Err(ParamError::NormalCountMismatch {
            normals: mesh.normals.len(),
            positions: mesh.positions.len(),
        });
    }
    if param.uv.len() != mesh.positions.len() {
        return Err(ParamError::UvCountMismatch {
            uvs: param.uv.len(),
            vertices: mesh.positions.len(),
        });
    }
    if let Some(vertex) = param
        .uv
        .iter()
        .position(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(ParamError::NonFiniteUv {
            vertex,
            uv: param.uv[vertex],
        });
    }
    let locator = UvLocator::new(&param.uv, &mesh.triangles);
    if locator.valid_triangles() == 0 {
        return Err(ParamError::NoValidUvTriangle {
            triangles: mesh.triangles.len(),
        });
    }
    let faces = face_normals(mesh);
    let n = resolution;
    let s = supersample;
    let inv_n = 1.0 / n as f64;
    let rows: Vec<Vec<Texel>> = (0..n)
        .into_par_iter()
        .map(|row| {
            (0..n)
                .map(|col| {
                    let centre = texel_centre(n, col, row);
                    // `locate` only fails without valid triangles, checked above.
                    let c = locator.locate(centre).unwrap_or(Located {
                        triangle: 0,
                        bary: [1.0, 0.0, 0.0],
                        inside: false,
                    });
                    let centre_sample = interpolate(mesh, &faces, &c);
                    let (position, normal, alb) = if s == 1 {
                        let a = albedo.at(centre_sample.position);
                        (centre_sample.position, centre_sample.normal, a)
                    } else {
                        let mut p = [0.0f64; 3];
                        let mut nn = [0.0f64; 3];
                        let mut a = [0.0f64; 3];
                        for b in 0..s {
                            for a_ in 0..s {
                                let q = [
                                    (col as f64 + (a_ as f64 + 0.5) / s as f64) * inv_n,
                                    (row as f64 + (b as f64 + 0.5) / s as f64) * inv_n,
                                ];
                                let loc = locator.locate(q).unwrap_or(c);
                                let smp = interpolate(mesh, &faces, &loc);
                                let al = albedo.at(smp.position);
                                for k in 0..3 {
                                    p[k] += smp.position[k];
                                    nn[k] += smp.normal[k];
                                    a[k] += f64::from(al[k]);
                                }
                            }
                        }
                        let w = 1.0 / (s * s) as f64;
                        let p = [p[0] * w, p[1] * w, p[2] * w];
                        let nn = normalize(nn).unwrap_or(centre_sample.normal);
                        let a = [(a[0] * w) as f32, (a[1] * w) as f32, (a[2] * w) as f32];
                        (p, nn, a)
                    };
                    Texel {
                        position,
                        normal,
                        albedo: alb,
                        triangle: c.triangle,
                        bary: c.bary,
                        inside: c.inside,
                    }
                })
                .collect()
        })
        .collect();
    let total = n * n;
    let mut img = GeometryImage {
        resolution: n,
        position: Vec::with_capacity(total),
        normal: Vec::with_capacity(total),
        albedo: Vec::with_capacity(total),
        triangle: Vec::with_capacity(total),
        bary: Vec::with_capacity(total),
        supersample: s,
        coverage: 0.0,
    };
    let mut inside = 0usize;
    for t in rows.into_iter().flatten() {
        img.position.push(t.position);
        img.normal.push(t.normal);
        img.albedo.push(t.albedo);
        img.triangle.push(t.triangle);
        img.bary.push(t.bary);
        inside += usize::from(t.inside);
    }
    img.coverage = inside as f64 / total as f64;
    Ok(img)
}

/// The normal map as colours for pictures: `n * 0.5 + 0.5` per channel, same layout as the
/// image (row 0 at t ~ 0).
pub fn normal_map_rgb(image: &GeometryImage) -> Vec<[f32; 3]> {
    image
        .normal
        .iter()
        .map(|n| {
            [
                (n[0] * 0.5 + 0.5) as f32,
                (n[1] * 0.5 + 0.5) as f32,
                (n[2] * 0.5 + 0.5) as f32,
            ]
        })
        .collect()
}
