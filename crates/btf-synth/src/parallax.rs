//! Parallax side information coded by what the scene requires.
//!
//! A Flat-BTF decoder needs, besides the codec stream, each view's VDIM and the Flat-BTF's
//! undefined-texel mask. Both follow from the meso-geometry, which for the tiles of this
//! framework is far smaller than a sampled VDIM (it does not grow with N or with the number
//! of views). The modes ([`ParallaxMode`]):
//!
//! | mode | stored | decoder rebuilds |
//! | --- | --- | --- |
//! | `identity` | nothing (0 bytes) | VDIM = texel centres, every texel defined |
//! | `height-map` | header + heights and normals of a height-field grid tile | the tile, its MVC, VDIMs and mask |
//! | `mesh` | header + positions and normals of a grid tile | the tile, its MVC, VDIMs and mask |
//! | `sampled` | the stored VDIM (`vdim_store`) and the 1-bit mask | nothing |
//! | `auto` | the cheapest of the above whose VDIM meets the tolerance | |
//!
//! Geometry stream (`height-map`, `mesh`), little-endian: magic `FBPX`, u8 version (1), u8 kind
//! (1 height-map, 2 mesh), u32 n (grid cells per side: the periodic `(n + 1)²` vertex grid of
//! `btf_meso::grid`), u32 N
//! (BTF resolution), u32 M (Flat-BTF resolution), u32 VDIM subsamples per axis, u32 views +
//! views × (f64 θ, f64 φ) in radians, f32 z_max; mesh only: f32 a_x, f32 a_y (the largest
//! |x − i/n| and |y − j/n|); then length-prefixed 16-bit PNG planes of n × n codes: mesh only
//! dx, dy (code 32768 + round(32767 · d / a), so the grid position itself is exact), then z
//! (round(65535 · z / z_max), z = 0 exact) and the octahedral normal (two planes of 12-bit
//! codes; for a height map stored as the difference, mod 2¹², from the codes of the normals
//! the decoder predicts from the decoded heights by periodic central differences).
//!
//! Architecture invariant: the encoder builds its Flat-BTF, mask and VDIMs from the decoded
//! tile ([`decode_geometry`]) with the same code as the decoder ([`decode_tile`]), so both hold
//! bit-identical maps on the same build (tested). Quantization must not flip a triangle nor
//! break the tile's validity; [`encode_geometry`] refuses (returns why) when it would.

use std::fmt;
use std::str::FromStr;

use btf_core::Direction;
use btf_meso::{Albedo, Brdf, Material, Mesh};
use btf_param::geometry_image::geometry_image;
use btf_param::{ParamMethod, StretchParams};

use crate::error::{Result, SynthError};
use crate::flat::FlatBtfBuilder;
use crate::parallel::ParallelCaster;
use crate::scene::Scene;
use crate::vdim::{VdimParams, VdimView, vdim_view, vdim_with_caster};
use crate::vdim_store::{Reader, block, corrupt, png_plane, read_plane};
use glam::DVec3;

/// How the parallax side information of a Flat-BTF is coded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParallaxMode {
    /// The cheapest mode whose rebuilt VDIM matches the exact one within the tolerance.
    Auto,
    /// No side information: a flat tile (VDIM = texel centres, every texel defined).
    Identity,
    /// The heights (and normals) of a height-field grid tile.
    HeightMap,
    /// The positions (and normals) of a grid tile.
    Mesh,
    /// The sampled VDIM of every view and the mask.
    Sampled,
}

impl ParallaxMode {
    /// Every mode, `auto` first.
    pub const ALL: [ParallaxMode; 5] = [
        ParallaxMode::Auto,
        ParallaxMode::Identity,
        ParallaxMode::HeightMap,
        ParallaxMode::Mesh,
        ParallaxMode::Sampled,
    ];

    /// The name in experiment files and CSV.
    pub fn name(self) -> &'static str {
        match self {
            ParallaxMode::Auto => "auto",
            ParallaxMode::Identity => "identity",
            ParallaxMode::HeightMap => "height-map",
            ParallaxMode::Mesh => "mesh",
            ParallaxMode::Sampled => "sampled",
        }
    }
}

impl fmt::Display for ParallaxMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ParallaxMode {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown parallax mode {s:?} (expected one of auto, identity, height-map, mesh, sampled)"
                )
            })
    }
}

/// What a geometric side-information stream tells the decoder besides the tile.
#[derive(Debug, Clone, PartialEq)]
pub struct RebuildParams {
    /// The views, in order.
    pub views: Vec<Direction>,
    /// N (BTF resolution) and the VDIM subsamples per axis.
    pub vdim: VdimParams,
    /// M, the Flat-BTF resolution.
    pub flat_resolution: usize,
    /// How the decoder parameterizes the decoded tile (the encoder's method, so that both
    /// build the same Flat-BTF texels).
    pub parameterization: ParamMethod,
}

const MAGIC: &[u8; 4] = b"FBPX";
/// Version 2 added the parameterization method after the header's counts.
const VERSION: u8 = 2;
const KIND_HEIGHT_MAP: u8 = 1;
const KIND_MESH: u8 = 2;

/// Whether grid tile `mesh` (of grid size `n`) is a height field on its regular grid: every
/// vertex at x = i/n, y = j/n.
pub fn is_grid_height_field(mesh: &Mesh, n: usize) -> bool {
    let m = n + 1;
    (0..n).all(|j| {
        (0..n).all(|i| {
            let p = mesh.positions[j * m + i];
            p[0] == i as f64 / n as f64 && p[1] == j as f64 / n as f64
        })
    })
}

/// Bits of each octahedral normal coordinate: 12 bits, a step of 2/4095 in the octahedral
/// square (below 0.06° of normal direction), plenty for shading and visibility; 16 bits cost
/// 16 % more side bytes on the height fields at mesh resolution 96 (Pulli 54.2 kB against
/// 46.7 kB) and leave the VDIM error unchanged.
const NORMAL_BITS: u32 = 12;
const NORMAL_LEVELS: f64 = ((1u32 << NORMAL_BITS) - 1) as f64;
const NORMAL_MASK: u16 = ((1u32 << NORMAL_BITS) - 1) as u16;

fn octahedral(n: [f64; 3]) -> [u16; 2] {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    let (mut x, mut y) = (n[0] / l1, n[1] / l1);
    if n[2] < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * ox.signum();
        y = (1.0 - ox.abs()) * oy.signum();
    }
    let q = |t: f64| ((t.clamp(-1.0, 1.0) * 0.5 + 0.5) * NORMAL_LEVELS).round() as u16;
    [q(x), q(y)]
}

fn from_octahedral(c: [u16; 2]) -> [f64; 3] {
    let (x, y) = (
        f64::from(c[0] & NORMAL_MASK) / NORMAL_LEVELS * 2.0 - 1.0,
        f64::from(c[1] & NORMAL_MASK) / NORMAL_LEVELS * 2.0 - 1.0,
    );
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum())
    } else {
        (x, y)
    };
    let l = (x * x + y * y + z * z).sqrt();
    [x / l, y / l, z / l]
}

/// The octahedral codes the decoder predicts for the normals, subtracted (mod 2¹²) from the
/// stored codes: for a height map, the normals of the decoded heights by periodic central
/// differences (most residuals are then near 0 and deflate well); for a mesh, none (0).
fn predicted_normals(kind: u8, z: &[u16], z_max: f32, n: usize) -> Vec<[u16; 2]> {
    if kind != KIND_HEIGHT_MAP {
        return vec![[0, 0]; n * n];
    }
    let h = |i: usize, j: usize| f64::from(z[(j % n) * n + i % n]) / 65535.0 * f64::from(z_max);
    (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let dx = (h(i + 1, j) - h(i + n - 1, j)) * n as f64 / 2.0;
            let dy = (h(i, j + 1) - h(i, j + n - 1)) * n as f64 / 2.0;
            let l = (dx * dx + dy * dy + 1.0).sqrt();
            octahedral([-dx / l, -dy / l, 1.0 / l])
        })
        .collect()
}

/// Encodes the geometry of grid tile `mesh` as `mode` (`HeightMap` or `Mesh`) for the decoder
/// to rebuild with `params`. `Err(reason)` when the mode does not apply: not a grid tile, not
/// a height field, or a quantization that would flip a triangle or break the tile.
pub fn encode_geometry(
    mesh: &Mesh,
    mode: ParallaxMode,
    params: &RebuildParams,
) -> std::result::Result<Vec<u8>, String> {
    let kind = match mode {
        ParallaxMode::HeightMap => KIND_HEIGHT_MAP,
        ParallaxMode::Mesh => KIND_MESH,
        other => return Err(format!("{other} has no geometry stream")),
    };
    let n = btf_meso::grid::grid_size(mesh).ok_or("the tile is not a periodic vertex grid")?;
    if kind == KIND_HEIGHT_MAP && !is_grid_height_field(mesh, n) {
        return Err("the tile is not a height field on its vertex grid".into());
    }
    let m = n + 1;
    let canonical: Vec<usize> = (0..n * n).map(|k| (k / n) * m + k % n).collect();
    let grid = |k: usize| ((k % n) as f64 / n as f64, (k / n) as f64 / n as f64);
    let z_max = canonical
        .iter()
        .map(|&v| mesh.positions[v][2])
        .fold(0.0f64, f64::max) as f32;
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.push(VERSION);
    out.push(kind);
    for x in [
        n,
        params.vdim.resolution,
        params.flat_resolution,
        params.vdim.samples_per_axis,
        params.views.len(),
    ] {
        out.extend_from_slice(&(x as u32).to_le_bytes());
    }
    match params.parameterization {
        ParamMethod::Mvc => out.push(0),
        ParamMethod::Stretch(sp) => {
            out.push(1);
            out.extend_from_slice(&(sp.iterations as u32).to_le_bytes());
            out.extend_from_slice(&sp.exponent.to_le_bytes());
            out.extend_from_slice(&sp.min_improvement.to_le_bytes());
        }
    }
    for v in &params.views {
        out.extend_from_slice(&v.theta.to_le_bytes());
        out.extend_from_slice(&v.phi.to_le_bytes());
    }
    out.extend_from_slice(&z_max.to_le_bytes());
    if kind == KIND_MESH {
        let mut a = [0.0f32; 2];
        for (k, &v) in canonical.iter().enumerate() {
            let (u, w) = grid(k);
            let p = mesh.positions[v];
            a[0] = a[0].max((p[0] - u).abs() as f32);
            a[1] = a[1].max((p[1] - w).abs() as f32);
        }
        let a = a.map(|x| if x > 0.0 { x } else { 1.0 });
        for (axis, &ax) in a.iter().enumerate() {
            out.extend_from_slice(&ax.to_le_bytes());
            let codes: Vec<u16> = canonical
                .iter()
                .enumerate()
                .map(|(k, &v)| {
                    let g = if axis == 0 { grid(k).0 } else { grid(k).1 };
                    let d = (mesh.positions[v][axis] - g) / f64::from(ax);
                    (32768.0 + (d.clamp(-1.0, 1.0) * 32767.0).round()) as u16
                })
                .collect();
            block(&mut out, &png_plane(n, n, 16, &codes));
        }
    }
    let zq = |z: f64| {
        if z_max > 0.0 {
            (z / f64::from(z_max) * 65535.0).round().clamp(0.0, 65535.0) as u16
        } else {
            0
        }
    };
    let z: Vec<u16> = canonical
        .iter()
        .map(|&v| zq(mesh.positions[v][2]))
        .collect();
    block(&mut out, &png_plane(n, n, 16, &z));
    let predicted = predicted_normals(kind, &z, z_max, n);
    for c in 0..2 {
        let plane: Vec<u16> = canonical
            .iter()
            .zip(&predicted)
            .map(|(&v, p)| octahedral(mesh.normals[v])[c].wrapping_sub(p[c]) & NORMAL_MASK)
            .collect();
        block(&mut out, &png_plane(n, n, 16, &plane));
    }
    // The quantized tile must be the same tile: valid, and no triangle turned over.
    let (decoded, _) = decode_geometry(&out).map_err(|e| format!("cannot read back: {e}"))?;
    btf_meso::validate::validate(&decoded)
        .map_err(|e| format!("quantization breaks the tile: {e}"))?;
    for f in 0..mesh.triangles.len() {
        let (a, b) = (mesh.face_cross(f), decoded.face_cross(f));
        if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] <= 0.0 {
            return Err(format!("quantization flips triangle {f}"));
        }
    }
    Ok(out)
}

/// Reads a geometry stream back into the tile mesh and what the decoder rebuilds it with.
/// Errors (never a panic) on a truncated or corrupt stream.
pub fn decode_geometry(bytes: &[u8]) -> Result<(Mesh, RebuildParams)> {
    let mut r = Reader::new(bytes);
    if r.take(4, "parallax magic")? != MAGIC {
        return Err(corrupt("parallax magic", "other bytes", "b\"FBPX\""));
    }
    let head = r.take(2, "parallax version and kind")?;
    if head[0] != VERSION {
        return Err(corrupt("parallax version", head[0], VERSION));
    }
    let kind = head[1];
    if kind != KIND_HEIGHT_MAP && kind != KIND_MESH {
        return Err(corrupt("parallax kind", kind, "1 (height-map) or 2 (mesh)"));
    }
    let mut int = |what: &'static str, range: std::ops::RangeInclusive<u32>| -> Result<usize> {
        let x = r.u32(what)?;
        if range.contains(&x) {
            Ok(x as usize)
        } else {
            Err(corrupt(what, x, format!("{range:?}")))
        }
    };
    let n = int("grid cells", 1..=4096)?;
    let resolution = int("VDIM resolution", 1..=8192)?;
    let flat_resolution = int("Flat-BTF resolution", 1..=8192)?;
    let samples_per_axis = int("VDIM subsamples", 1..=16)?;
    let view_count = int("views", 1..=100_000)?;
    let parameterization = match r.take(1, "parameterization")?[0] {
        0 => ParamMethod::Mvc,
        1 => {
            let iterations = r.u32("stretch iterations")? as usize;
            let sp = StretchParams {
                iterations,
                exponent: r.f64("stretch exponent")?,
                min_improvement: r.f64("stretch improvement")?,
            };
            sp.validate()
                .map_err(|e| corrupt("stretch parameters", e, "valid StretchParams"))?;
            ParamMethod::Stretch(sp)
        }
        m => return Err(corrupt("parameterization", m, "0 (mvc) or 1 (stretch)")),
    };
    let mut views = Vec::with_capacity(view_count.min(bytes.len() / 16));
    for _ in 0..view_count {
        let (theta, phi) = (r.f64("view theta")?, r.f64("view phi")?);
        if !(0.0..std::f64::consts::FRAC_PI_2).contains(&theta) {
            return Err(corrupt("view theta", theta, "0 <= theta < pi/2"));
        }
        views.push(Direction { theta, phi });
    }
    let z_max = r.f32("z range")?;
    if z_max < 0.0 {
        return Err(corrupt("z range", z_max, "a number >= 0"));
    }
    let mut offsets: [Option<(f32, Vec<u16>)>; 2] = [None, None];
    if kind == KIND_MESH {
        for slot in &mut offsets {
            let a = r.f32("offset range")?;
            if a <= 0.0 {
                return Err(corrupt("offset range", a, "a number > 0"));
            }
            *slot = Some((
                a,
                read_plane(r.block("offset plane")?, n, n, 16, "offset plane")?,
            ));
        }
    }
    let z = read_plane(r.block("height plane")?, n, n, 16, "height plane")?;
    let ox = read_plane(r.block("normal plane")?, n, n, 16, "normal plane")?;
    let oy = read_plane(r.block("normal plane")?, n, n, 16, "normal plane")?;
    r.finish("parallax stream")?;
    let predicted = predicted_normals(kind, &z, z_max, n);

    let mut positions = Vec::with_capacity(n * n);
    let mut normals = Vec::with_capacity(n * n);
    for k in 0..n * n {
        let (i, j) = (k % n, k / n);
        let mut p = [
            i as f64 / n as f64,
            j as f64 / n as f64,
            f64::from(z[k]) / 65535.0 * f64::from(z_max),
        ];
        for (axis, o) in offsets.iter().enumerate() {
            if let Some((a, codes)) = o {
                p[axis] += (f64::from(codes[k]) - 32768.0) / 32767.0 * f64::from(*a);
            }
        }
        positions.push(p);
        let q = predicted[k];
        normals.push(from_octahedral([
            ox[k].wrapping_add(q[0]) & NORMAL_MASK,
            oy[k].wrapping_add(q[1]) & NORMAL_MASK,
        ]));
    }
    let mesh = btf_meso::grid::periodic_grid(n, &positions, &normals);
    Ok((
        mesh,
        RebuildParams {
            views,
            vdim: VdimParams {
                resolution,
                samples_per_axis,
            },
            flat_resolution,
            parameterization,
        },
    ))
}

/// Decodes a geometry stream into the tile the decoder works on: the mesh validated (a
/// damaged stream can hold a grid that is no tile: collapsed or folded cells), parameterized
/// by the stream's method, its geometry image at the stream's M and its scene (a grey
/// Lambertian). Its VDIMs and masks are [`DecodedTile::maps`] at the stream's views; its
/// geometric term is `crate::shading::GeometricTerm::of_side`'s.
pub fn decode_tile(bytes: &[u8]) -> Result<(DecodedTile, RebuildParams)> {
    let (mesh, params) = decode_geometry(bytes)?;
    btf_meso::validate::validate(&mesh).map_err(|e| SynthError::Corrupt {
        what: "decoded tile",
        found: e.to_string(),
        expected: "a valid tile".into(),
    })?;
    let tile = DecodedTile::new(&mesh, params.flat_resolution, None, params.parameterization)?;
    Ok((tile, params))
}

/// A decoded tile ready for synthesis: parameterization, geometry image and scene.
#[derive(Debug)]
pub struct DecodedTile {
    /// (s, t) of every vertex (mean value coordinates of the decoded mesh).
    pub uv: Vec<[f64; 2]>,
    /// The geometry image at M.
    pub gi: btf_param::GeometryImage,
    /// The ray-tracing scene.
    pub scene: Scene,
}

impl DecodedTile {
    /// Parameterizes `mesh` by `method` and builds its geometry image at `m` and its scene,
    /// with `material` (the decoder, which needs no appearance, passes `None`: a grey
    /// Lambertian).
    pub fn new(
        mesh: &Mesh,
        m: usize,
        material: Option<&Material>,
        method: ParamMethod,
    ) -> Result<Self> {
        let grey = Material {
            albedo: Albedo::Constant([0.5; 3]),
            brdf: Brdf::Lambert,
        };
        let material = material.unwrap_or(&grey);
        let param = method.parameterize(mesh).map_err(|e| SynthError::Corrupt {
            what: "decoded tile",
            found: e.to_string(),
            expected: format!("a tile the {method} parameterization can parameterize"),
        })?;
        let gi = geometry_image(mesh, &param, &material.albedo, m, 2).map_err(|e| {
            SynthError::Corrupt {
                what: "decoded tile",
                found: e.to_string(),
                expected: "a tile with a geometry image".into(),
            }
        })?;
        let scene = Scene::new(mesh, material.clone())?;
        Ok(Self {
            uv: param.uv,
            gi,
            scene,
        })
    }

    /// The VDIM and the Flat-BTF visibility mask of every view.
    pub fn maps(
        &self,
        views: &[Direction],
        vdim: VdimParams,
    ) -> Result<(Vec<VdimView>, Vec<Vec<bool>>)> {
        let builder = FlatBtfBuilder::new(&self.scene, &self.gi, &[])?;
        let mut maps = Vec::with_capacity(views.len());
        let mut masks = Vec::with_capacity(views.len());
        if let Some(&v) = views.first() {
            // Checks the arguments once (directions, parameters, uv).
            let _ = vdim_view(
                &self.scene,
                &self.uv,
                v,
                &VdimParams {
                    resolution: 1,
                    ..vdim
                },
            )?;
        }
        for &v in views {
            crate::error::check_direction("view", v)?;
            let caster = ParallelCaster::new(self.scene.tracer(), DVec3::from_array(v.to_vec()));
            maps.push(vdim_with_caster(&self.scene, &self.uv, v, &vdim, &caster));
            masks.push(builder.visibility_with(v, &caster));
        }
        Ok((maps, masks))
    }
}

/// The VDIM error of `rebuilt` against `exact` in texels of the N × N grid: (mean, p99) of
/// |Δ(s, t)| · N over every texel of every view.
pub fn vdim_error(exact: &[VdimView], rebuilt: &[&[[f64; 2]]]) -> (f64, f64) {
    let mut errors: Vec<f64> = Vec::new();
    for (e, r) in exact.iter().zip(rebuilt) {
        let n = e.resolution as f64;
        for (a, b) in e.coords.iter().zip(r.iter()) {
            errors.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() * n);
        }
    }
    if errors.is_empty() {
        return (0.0, 0.0);
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let k = ((errors.len() as f64 * 0.99).ceil() as usize).clamp(1, errors.len()) - 1;
    let (_, p99, _) = errors.select_nth_unstable_by(k, f64::total_cmp);
    (mean, *p99)
}
