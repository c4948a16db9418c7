//! Fast approximate shadows: one orthographic depth map of the periodic tile per light.
//!
//! All shadow rays of a directional light are parallel, so a point `p` is lit when no surface
//! lies above it along `l`. The map is indexed by the foot `q = p_xy - (p_z / l_z) l_xy`
//! (mod 1) of the light line through `p` on the plane z = 0, and stores the height of the
//! first surface met by the light coming down that line, built by rasterizing the triangles
//! projected along `l` ([`crate::parallel::project_heights`]: one exact reference ray per
//! texel), as 16-bit codes rounded up over the map's height range. Lookup: nearest texel,
//! slope-scaled bias.
//!
//! Approximation (the FAST visibility mode, [`crate::reference::Visibility::ShadowMap`]):
//! a point is compared with the depth at the nearest texel of its foot, minus a bias of
//! `(0.5 + 0.75 s) / m` height units, `s` the slope of the map's height field at the point
//! (`|n_xy| l_z / (n . l)` for its geometric normal `n`: 0 on a floor whatever the light,
//! large on walls facing away from it). Shadow edges blur to about one map texel; surfaces
//! within the bias under an occluder count as lit (no acne on the lit side).
//!
//! Speed: the lookup of a block of samples (`ShadowMap::code_lanes`, then
//! `ShadowMap::lit_from_code` per lane) runs in f32 in three loops — texel indices
//! (vectorized), the code gather, the biased test (vectorized) — so the map's cache misses
//! overlap and no branch depends on the data.
//! Storage: 16-bit codes rounded up over the map's height range (half the memory of f32; the
//! step is about 3·10⁻⁶ tile units on Button), looked up per lane in f32. Resolution: paper
//! scale uses m = 256 for speed (one map texel per reference texel) and m = 1024 for accuracy
//! (BENCHMARKS.md has time and ΔE against exact shadows per model and resolution); the bias
//! constants (0.5, 0.75) come from a sweep on 40 views there. Phong lobes below
//! [`crate::brdf::LOBE_CUTOFF`] are skipped (values change ≤ 1e-8).
//!
//! Architecture invariant: it answers the f64 point test [`ShadowMap::lit_at`] except where
//! f32 rounding moves a foot across a texel edge or a depth across the bias (tested: at most
//! 1 in 1000 lookups on Button).

use glam::DVec3;

use crate::lanes::LanesRef;
use crate::parallel::fast_floor;
use crate::scene::{Scene, SurfacePoint};

/// The depth map of one light.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowMap {
    resolution: usize,
    light: DVec3,
    /// Height of the first surface per texel (row-major) as a 16-bit code ([`Depths`]).
    depth: Depths,
}

/// Depths quantized to 16 bits over the map's height range, rounded UP (so a stored depth is
/// never below the surface): code 0 = `-inf` (the light meets nothing), code `c >= 1` =
/// `zlo + (c - 1) step`, `step = (zhi - zlo) / 65534`. Half the memory of f32 depths, so
/// twice as many lookups hit the cache; the step (3e-6 tile units for a tile 0.2 high, at
/// most 1.5e-5 in the tile box) is far below the smallest bias `0.5 / m`.
#[derive(Debug, Clone, PartialEq)]
struct Depths {
    codes: Vec<u16>,
    zlo: f32,
    step: f32,
}

impl Depths {
    fn new(depth: &[f32]) -> Self {
        let (zlo, zhi) = depth
            .iter()
            .filter(|d| d.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &d| {
                (a.min(d), b.max(d))
            });
        let (zlo, step) = if zlo <= zhi {
            (zlo, ((zhi - zlo) / 65_534.0).max(f32::MIN_POSITIVE))
        } else {
            (0.0, 1.0)
        };
        let mut d = Depths {
            codes: vec![0; depth.len()],
            zlo,
            step,
        };
        // ceil((z - zlo) / step) + 1 in a vector loop (`floor_lanes`, no libm call), then
        // rounded up for sure: the decoded depth is never below `z`.
        let inv = 1.0 / step;
        for (c, &z) in d.codes.iter_mut().zip(depth) {
            let t = ((z - zlo) * inv).clamp(0.0, 65_534.0);
            let code = (1 - floor_lanes(-t)).clamp(1, 65_535) as u16;
            *c = if z.is_finite() { code } else { 0 };
        }
        let decode = |c: u16| zlo + f32::from(c - 1) * step;
        for (c, &z) in d.codes.iter_mut().zip(depth) {
            while *c != 0 && *c < u16::MAX && decode(*c) < z {
                *c += 1;
            }
        }
        d
    }

    #[inline(always)]
    fn decode(&self, c: u16) -> f32 {
        if c == 0 {
            f32::NEG_INFINITY
        } else {
            self.zlo + f32::from(c - 1) * self.step
        }
    }

    #[inline(always)]
    fn at(&self, texel: usize) -> f32 {
        self.decode(self.codes[texel])
    }
}

/// `floor(x)` as an integer for |x| < 2^22, exactly, in arithmetic that vectorizes on the
/// baseline x86-64 target: `x + 1.5 * 2^23` rounds x to the nearest integer `r` in the low
/// mantissa bits, and `r - 1` where `r > x`.
#[inline(always)]
fn floor_lanes(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
    let r = (x + MAGIC).to_bits() as i32 - MAGIC.to_bits() as i32;
    r - i32::from(r as f32 > x)
}

/// Largest height-field slope of the bias (grazing receivers).
const MAX_SLOPE: f64 = 50.0;

/// The bias is `(BIAS_CONST + BIAS_SLOPE * slope) / m` height units (`slope`:
/// [`height_slope`]): the slope term covers the nearest-texel error on a planar receiver
/// (at most the slope times half a texel diagonal, 0.71), the constant the 16-bit codes and
/// curvature. Chosen on Button and Sponge (BENCHMARKS.md): smaller values bring acne back,
/// larger ones leak light into Sponge's pits.
const BIAS_CONST: f64 = 0.5;
/// See [`BIAS_CONST`].
const BIAS_SLOPE: f64 = 0.75;

/// The slope of the map's height field at a receiver with unit geometric normal `n` (given
/// as `n.z` and `n . l`) under light `l` (given as `l.z`): heights change by
/// `|n_xy| l_z / (n . l)` per unit of foot displacement, so the nearest texel's depth is off
/// by at most that times half a texel diagonal. Flat floors have slope 0 whatever the light.
#[inline]
fn height_slope(nz: f64, nl: f64, lz: f64) -> f64 {
    let nxy = (1.0 - nz * nz).max(0.0).sqrt();
    (nxy * lz / nl.max(1e-6)).min(MAX_SLOPE)
}

impl ShadowMap {
    /// Builds the `resolution x resolution` map of light `l` (unit, z > 0) by rasterizing the
    /// triangles projected along `l` ([`crate::parallel::project_heights`]: the same heights as one
    /// exact reference ray per texel, at a fraction of the cost).
    pub fn new(scene: &Scene, l: DVec3, resolution: usize) -> Self {
        let m = resolution.max(1);
        let depth = Depths::new(&crate::parallel::project_heights(scene.tracer(), l, m));
        Self {
            resolution: m,
            light: l,
            depth,
        }
    }

    /// Map resolution.
    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// Whether `p` is lit (the caller tests the facing of the normals separately).
    pub fn lit(&self, p: &SurfacePoint) -> bool {
        self.lit_at(p.position, p.geometric_normal)
    }

    /// [`ShadowMap::lit`] from the point's position and unit geometric normal `ng`: lit when
    /// `n_g . l > 0` and `z >= depth - bias`, with the stored depth of the nearest texel of
    /// the point's foot and the slope-scaled bias of the module docs.
    #[inline]
    pub fn lit_at(&self, position: DVec3, ng: DVec3) -> bool {
        let gl = ng.dot(self.light);
        if gl <= 0.0 {
            return false;
        }
        let depth = f64::from(self.depth.at(self.texel_of(position)));
        let m = self.resolution as f64;
        // Cheap tests first: the bias lies in [BIAS_CONST, BIAS_CONST + BIAS_SLOPE MAX_SLOPE] / m.
        let z = position.z;
        if z >= depth - BIAS_CONST / m {
            return true;
        }
        if z < depth - (BIAS_CONST + BIAS_SLOPE * MAX_SLOPE) / m {
            return false;
        }
        let g = height_slope(ng.z, gl, self.light.z);
        z >= depth - (BIAS_CONST + BIAS_SLOPE * g) / m
    }

    /// The map texel of the foot of the light line through `position`.
    #[inline(always)]
    fn texel_of(&self, position: DVec3) -> usize {
        let (a, b) = self.texel_xy(position);
        b * self.resolution + a
    }

    /// Column and row of [`ShadowMap::texel_of`].
    #[inline(always)]
    fn texel_xy(&self, position: DVec3) -> (usize, usize) {
        let l = self.light;
        let m = self.resolution as f64;
        let s = position.z / l.z;
        let qx = position.x - s * l.x;
        let qy = position.y - s * l.y;
        let (qx, qy) = (qx - fast_floor(qx), qy - fast_floor(qy));
        let a = ((qx * m) as usize).min(self.resolution - 1);
        let b = ((qy * m) as usize).min(self.resolution - 1);
        (a, b)
    }

    /// The depth codes of a block of samples, the first step of [`ShadowMap::lit_at`] on
    /// lanes: `code[j]` = the map's 16-bit depth code at the foot of sample `j`, as f32;
    /// [`ShadowMap::lit_from_code`] completes the test. `idx` is scratch.
    pub(crate) fn code_lanes(&self, s: &LanesRef<'_>, idx: &mut Vec<u32>, code: &mut [f32]) {
        let n = code.len();
        let l = self.light;
        let slope = [(l.x / l.z) as f32, (l.y / l.z) as f32];
        let m = self.resolution;
        let (mf, last) = (m as f32, (m - 1) as i32);
        idx.resize(n, 0);
        // Texel of the foot q = p_xy - p_z l_xy / l_z (mod 1), in arithmetic that vectorizes:
        // `floor_lanes` instead of saturating float-to-int casts, integer clamps.
        for (((i, &x), &y), &z) in idx.iter_mut().zip(s.p[0]).zip(s.p[1]).zip(s.p[2]) {
            let qx = x - z * slope[0];
            let qy = y - z * slope[1];
            let a = floor_lanes((qx - floor_lanes(qx) as f32) * mf).clamp(0, last);
            let b = floor_lanes((qy - floor_lanes(qy) as f32) * mf).clamp(0, last);
            *i = (b * m as i32 + a) as u32;
        }
        // The plain gather (decoding happens in the vector loop of `lit_from_code`).
        let codes = &self.depth.codes;
        for (d, &i) in code.iter_mut().zip(idx.iter()) {
            *d = f32::from(codes[i as usize]);
        }
    }

    /// `[1 / resolution, zlo, step, l_z]`: the constants of [`ShadowMap::lit_from_code`].
    pub(crate) fn lane_params(&self) -> [f32; 4] {
        let d = &self.depth;
        [
            1.0 / self.resolution as f32,
            d.zlo,
            d.step,
            self.light.z as f32,
        ]
    }

    /// The biased depth test of [`ShadowMap::lit_at`] in f32 from a depth code (as f32), the
    /// sample's `n_g.l = gl`, height `z`, `n_g.z = ngz` and [`ShadowMap::lane_params`]: 1 when
    /// `z >= depth - bias` (code 0, nothing above, is lit), else 0. Plain selects, so the
    /// loop calling it vectorizes.
    #[inline(always)]
    pub(crate) fn lit_from_code(code: f32, gl: f32, z: f32, ngz: f32, param: [f32; 4]) -> f32 {
        let [inv_m, zlo, step, lz] = param;
        // Depths::decode in f32 (the same operations, so the same depth).
        let depth = zlo + (code - 1.0) * step;
        // height_slope in f32, as plain selects (f32::max and a branch around the division
        // kept this loop scalar).
        let t = 1.0 - ngz * ngz;
        let nxy = (if t > 0.0 { t } else { 0.0 }).sqrt();
        let den = if gl > 1e-6 { gl } else { 1e-6 };
        let g = nxy * lz / den;
        let g = if g > MAX_SLOPE as f32 {
            MAX_SLOPE as f32
        } else {
            g
        };
        let bias = (BIAS_CONST as f32 + BIAS_SLOPE as f32 * g) * inv_m;
        let lit = if z >= depth - bias { 1.0 } else { 0.0 };
        if code == 0.0 { 1.0 } else { lit }
    }

    /// The original test of [`ShadowMap::lit`], kept as the oracle of [`ShadowMap::lit_at`].
    #[cfg(test)]
    pub(crate) fn lit_full(&self, p: &SurfacePoint) -> bool {
        let l = self.light;
        if p.geometric_normal.dot(l) <= 0.0 {
            return false;
        }
        let m = self.resolution as f64;
        let s = p.position.z / l.z;
        let qx = p.position.x - s * l.x;
        let qy = p.position.y - s * l.y;
        let (qx, qy) = (qx - fast_floor(qx), qy - fast_floor(qy));
        let a = ((qx * m) as usize).min(self.resolution - 1);
        let b = ((qy * m) as usize).min(self.resolution - 1);
        let ng = p.geometric_normal;
        let g = height_slope(ng.z, ng.dot(l), l.z);
        let bias = (BIAS_CONST + BIAS_SLOPE * g) / m;
        p.position.z >= f64::from(self.depth.at(b * self.resolution + a)) - bias
    }
}

#[cfg(test)]
mod tests {
    use super::floor_lanes;

    #[test]
    fn floor_lanes_is_floor_at_integers_halves_and_between() {
        let mut x = -5000.0f32;
        let mut checked = 0;
        while x < 5000.0 {
            for y in [x, x + 0.5, x + 0.25, x.next_up(), x.next_down()] {
                assert_eq!(floor_lanes(y), y.floor() as i32, "x {y}");
                checked += 1;
            }
            x += 0.75;
        }
        assert!(checked > 60_000);
        for y in [0.0f32, -0.0, 1.0 - f32::EPSILON, 4_194_303.5, -4_194_303.5] {
            assert_eq!(floor_lanes(y), y.floor() as i32, "x {y}");
        }
    }
}
