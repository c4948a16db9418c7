//! The CPU reference renderer: the same rasterization rule (pixel centres, perspective-correct
//! interpolation, nearest non-discarded fragment wins), the same formulas
//! ([`crate::shading`]), the same texel values (f16-rounded where the GPU stores f16) and
//! the same bilinear filters ([`btf_synth::packed::PackedVdim::footprint`] for the VDIM,
//! a periodic bilinear for the Flat-BTF maps). Rows are rendered in parallel with rayon.

use glam::Vec4;
use half::f16;
use rayon::prelude::*;

use crate::error::Result;
use crate::image::RgbaImage;
use crate::material::{FlatMaterial, Phong};
use crate::mesh::Mesh;
use crate::settings::{FrameUniform, MaterialParams, RenderSettings};
use crate::shading::{
    VdimParams, dot3, fract, indirection, normalize_or, shade, srgb8, tile_frame, to_tile,
    vdim_texture_coords, view_angles,
};
use crate::vdim_texture::VdimTexture;

/// A periodic M × M map of C channels with texel values as the GPU stores them
/// (f16-rounded).
#[derive(Debug, Clone)]
struct PeriodicMap<const C: usize = 3> {
    m: usize,
    data: Vec<[f32; C]>,
}

impl<const C: usize> PeriodicMap<C> {
    fn new(m: usize, data: &[[f32; C]]) -> Self {
        Self {
            m,
            data: data
                .iter()
                .map(|v| v.map(|c| f16::from_f32(c).to_f32()))
                .collect(),
        }
    }

    /// Bilinear, repeat addressing, texel k centred at (k + 0.5) / M.
    fn sample(&self, st: [f32; 2]) -> [f32; C] {
        let m = self.m as f32;
        let x = fract(st[0]) * m - 0.5;
        let y = fract(st[1]) * m - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |k: f32| (k as i64).rem_euclid(self.m as i64) as usize;
        let (xa, xb, ya, yb) = (wrap(x0), wrap(x0 + 1.0), wrap(y0), wrap(y0 + 1.0));
        let mut out = [0.0f32; C];
        for (xi, yi, w) in [
            (xa, ya, (1.0 - fx) * (1.0 - fy)),
            (xb, ya, fx * (1.0 - fy)),
            (xa, yb, (1.0 - fx) * fy),
            (xb, yb, fx * fy),
        ] {
            let t = self.data[yi * self.m + xi];
            for c in 0..C {
                out[c] += w * t[c];
            }
        }
        out
    }
}

/// A CPU-rendered frame.
#[derive(Debug, Clone)]
pub struct CpuFrame {
    /// The image (alpha = coverage).
    pub image: RgbaImage,
    /// `N_geom · l` (world frame) per pixel, 0 on the background.
    pub geometric_nl: Vec<f32>,
}

struct ScreenVertex {
    sx: f32,
    sy: f32,
    z: f32,
    inv_w: f32,
}

/// Renders `mesh` with `material` and `vdim` on the CPU.
pub fn render_cpu(
    mesh: &Mesh,
    material: &FlatMaterial,
    vdim: &VdimTexture,
    settings: &RenderSettings,
) -> Result<CpuFrame> {
    settings.validate()?;
    material.validate()?;
    let u = FrameUniform::new(settings, &MaterialParams::of(material, vdim), true);
    let (w, h) = (settings.width as usize, settings.height as usize);
    let vp = glam::Mat4::from_cols_array_2d(&u.view_proj);
    let sv: Vec<ScreenVertex> = mesh
        .vertices
        .iter()
        .map(|v| {
            let c: Vec4 = vp * Vec4::new(v.position[0], v.position[1], v.position[2], 1.0);
            let iw = 1.0 / c.w;
            ScreenVertex {
                sx: (c.x * iw + 1.0) * 0.5 * w as f32,
                sy: (1.0 - c.y * iw) * 0.5 * h as f32,
                z: c.z * iw,
                inv_w: if c.w > 1e-6 { iw } else { -1.0 },
            }
        })
        .collect();
    // bin triangles by pixel row
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); h];
    for (ti, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let vs = [0, 1, 2].map(|k| &sv[tri[k] as usize]);
        if vs.iter().any(|v| v.inv_w <= 0.0) {
            continue; // behind the eye (near-plane clipping is not supported)
        }
        let Some((r0, r1)) = pixel_span(vs.map(|v| v.sy), h) else {
            continue;
        };
        for bin in bins.iter_mut().take(r1).skip(r0) {
            bin.push(ti as u32);
        }
    }
    let cpu_normals = PeriodicMap::new(material.resolution, &material.normals);
    let cpu_diffuse = PeriodicMap::new(material.resolution, &material.diffuse);
    let (side, lobes) = material.specular.texels(material.resolution);
    let cpu_specular = PeriodicMap::new(side, &lobes);
    let bg = settings.background.map(srgb8);
    let light = [u.light[0], u.light[1], u.light[2]];
    let mut pixels = vec![[bg[0], bg[1], bg[2], 0u8]; w * h];
    let mut gnl = vec![0.0f32; w * h];
    pixels
        .par_chunks_mut(w)
        .zip(gnl.par_chunks_mut(w))
        .enumerate()
        .for_each(|(row, (prow, grow))| {
            let py = row as f32 + 0.5;
            let mut best: Vec<(f32, Option<Frag>)> = vec![(f32::INFINITY, None); w];
            for &ti in &bins[row] {
                let tri = &mesh.indices[ti as usize * 3..ti as usize * 3 + 3];
                let vs = [0, 1, 2].map(|k| &sv[tri[k] as usize]);
                let area = edge(vs[0], vs[1], vs[2].sx, vs[2].sy);
                if area == 0.0 || !area.is_finite() {
                    continue;
                }
                let Some((c0, c1)) = pixel_span(vs.map(|v| v.sx), w) else {
                    continue;
                };
                for (col, slot) in best.iter_mut().enumerate().take(c1).skip(c0) {
                    let px = col as f32 + 0.5;
                    let l0 = edge(vs[1], vs[2], px, py) / area;
                    let l1 = edge(vs[2], vs[0], px, py) / area;
                    let l2 = edge(vs[0], vs[1], px, py) / area;
                    if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                        continue;
                    }
                    let z = l0 * vs[0].z + l1 * vs[1].z + l2 * vs[2].z;
                    if !(0.0..=1.0).contains(&z) || z >= slot.0 {
                        continue;
                    }
                    // perspective-correct weights
                    let p = [l0 * vs[0].inv_w, l1 * vs[1].inv_w, l2 * vs[2].inv_w];
                    let s = p[0] + p[1] + p[2];
                    let b = [p[0] / s, p[1] / s, p[2] / s];
                    let f = Frag::interpolate(mesh, tri, b);
                    let n = normalize_or(f.normal, [0.0, 0.0, 1.0]);
                    let eye = [u.eye[0], u.eye[1], u.eye[2]];
                    let vw = normalize_or(
                        [
                            eye[0] - f.world[0],
                            eye[1] - f.world[1],
                            eye[2] - f.world[2],
                        ],
                        n,
                    );
                    if dot3(n, vw) <= 0.0 {
                        continue; // discard
                    }
                    *slot = (z, Some(f));
                }
            }
            for (col, (_, f)) in best.into_iter().enumerate() {
                if let Some(f) = f {
                    let maps = [&cpu_normals, &cpu_diffuse];
                    let rgb = fragment(&u, vdim, maps, &cpu_specular, &f);
                    prow[col] = [srgb8(rgb[0]), srgb8(rgb[1]), srgb8(rgb[2]), 255];
                    grow[col] = dot3(normalize_or(f.normal, [0.0, 0.0, 1.0]), light).max(0.0);
                }
            }
        });
    Ok(CpuFrame {
        image: RgbaImage {
            width: settings.width,
            height: settings.height,
            pixels,
        },
        geometric_nl: gnl,
    })
}

fn edge(a: &ScreenVertex, b: &ScreenVertex, px: f32, py: f32) -> f32 {
    (b.sx - a.sx) * (py - a.sy) - (b.sy - a.sy) * (px - a.sx)
}

/// Interpolated vertex attributes at a fragment.
#[derive(Debug, Clone, Copy)]
struct Frag {
    world: [f32; 3],
    normal: [f32; 3],
    tangent: [f32; 4],
    uv: [f32; 2],
}

impl Frag {
    fn interpolate(mesh: &Mesh, tri: &[u32], b: [f32; 3]) -> Self {
        let v = [0, 1, 2].map(|k| &mesh.vertices[tri[k] as usize]);
        let mix3 = |f: &dyn Fn(usize) -> [f32; 3]| {
            let (a, c, d) = (f(0), f(1), f(2));
            [0, 1, 2].map(|i| b[0] * a[i] + b[1] * c[i] + b[2] * d[i])
        };
        Self {
            world: mix3(&|k| v[k].position),
            normal: mix3(&|k| v[k].normal),
            tangent: [0, 1, 2, 3]
                .map(|i| b[0] * v[0].tangent[i] + b[1] * v[1].tangent[i] + b[2] * v[2].tangent[i]),
            uv: [0, 1].map(|i| b[0] * v[0].uv[i] + b[1] * v[1].uv[i] + b[2] * v[2].uv[i]),
        }
    }
}

/// The fragment stage of `flat_btf.wgsl` (`fs_main`): linear RGB clamped to [0, 1].
fn fragment(
    u: &FrameUniform,
    vdim: &VdimTexture,
    [normals, diffuse]: [&PeriodicMap; 2],
    specular: &PeriodicMap<4>,
    f: &Frag,
) -> [f32; 3] {
    let frame = tile_frame(f.normal, f.tangent);
    let n = frame[2];
    let eye = [u.eye[0], u.eye[1], u.eye[2]];
    let vw = normalize_or(
        [
            eye[0] - f.world[0],
            eye[1] - f.world[1],
            eye[2] - f.world[2],
        ],
        n,
    );
    let v = to_tile(&frame, vw);
    let l = to_tile(&frame, [u.light[0], u.light[1], u.light[2]]);
    let tile = [
        fract(f.uv[0] * u.tile[0] + u.tile[2]),
        fract(f.uv[1] * u.tile[1] + u.tile[3]),
    ];
    let mut st = tile;
    if u.flags[0] != 0 {
        let (theta, phi) = view_angles(v);
        let p = VdimParams {
            resolution: u.vdim_a[0],
            theta_max: u.vdim_a[1],
            alpha_beta: [u.vdim_a[2], u.vdim_a[3], u.vdim_b[0], u.vdim_b[1]],
        };
        let (tc, block) = vdim_texture_coords(tile, theta, phi, &p);
        let texel = vdim
            .packed
            .sample_bilinear(f64::from(tc[0]), f64::from(tc[1]));
        let nres = vdim.packed.resolution;
        let r = vdim.reference[block[1] as usize * nres + block[0] as usize];
        st = indirection(texel, r, block, tile, phi, p.resolution, u.flags[2] != 0);
    }
    let nt = normalize_or(normals.sample(st), [0.0, 0.0, 1.0]);
    let kd = diffuse.sample(st);
    let spec = (u.flags[1] != 0).then(|| {
        let p = specular.sample(st);
        Phong {
            ks: [p[0], p[1], p[2]],
            exponent: p[3],
        }
    });
    shade(nt, l, v, kd, spec, u.light[3]).map(|c| c.clamp(0.0, 1.0))
}

/// The pixels `first..end` whose centres (i + 0.5) lie between the least and the greatest of
/// `coords`, `end` clipped to `len` (empty when `first >= end`); `None` when all lie left of
/// the first centre.
fn pixel_span(coords: [f32; 3], len: usize) -> Option<(usize, usize)> {
    let lo = coords.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = coords.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let last = (hi - 0.5).floor();
    if last < 0.0 {
        return None;
    }
    Some((
        (lo - 0.5).ceil().max(0.0) as usize,
        (last as usize + 1).min(len),
    ))
}
