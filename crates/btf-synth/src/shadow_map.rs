//! Fast approximate shadows: one orthographic depth map of the periodic tile per light.
//!
//! All shadow rays of a directional light are parallel, so a point `p` is lit when no surface
//! lies above it along `l`. The map is indexed by the foot `q = p_xy - (p_z / l_z) l_xy`
//! (mod 1) of the light line through `p` on the plane z = 0, and stores the height of the first
//! surface met by the light coming down that line, built by rasterizing the triangles projected along `l`
//! (equal to one exact reference ray per texel). Lookup: nearest texel, slope-scaled bias.
//!
//! Approximation (the FAST visibility mode, [`crate::reference::Visibility::ShadowMap`]):
//! a point is compared with the depth at the nearest texel of its foot, minus a bias of
//! `(1 + 2 tan θ_ng) / m` tile units, so shadow edges are blurred to about one map texel and
//! surfaces within the bias under an occluder count as lit (no acne on the lit side).
//!
//! Speed: besides the map, 16-bit conservative bounds of the depths of each 8 × 8 block of
//! texels (64 KiB a light at 1024², so the bounds of all 81 lights stay in cache) decide most
//! lookups of the block lookup (`lit_block`) without reading the map; only points within the bias
//! of a block's depth range read it. Architecture invariant: the bounds are conservative
//! (checked when built) and float subtraction is monotone, so every path gives the answer of
//! the plain per-texel test (tested).

use glam::DVec3;

use crate::direct::Sample;
use crate::parallel::fast_floor;
use crate::scene::{Scene, SurfacePoint};

/// The depth map of one light.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowMap {
    resolution: usize,
    light: DVec3,
    /// Height of the first surface per texel (row-major), `-inf` where the light ray misses.
    depth: Vec<f32>,
    /// Conservative bounds of the depths of each `BLOCK x BLOCK` block of texels.
    bounds: Bounds,
}

/// Side of the blocks of [`Bounds`] (texels).
const BLOCK: usize = 8;

/// Conservative 16-bit bounds `(lo, hi)` of the depths of each block of a map (row-major,
/// `ceil(m / BLOCK)` blocks a side): `decode(lo) <= depth <= decode(hi)` for every texel of
/// the block (checked when built), code 0 = `-inf`. A quarter of the memory of the map for
/// 1/16 of its texels: most lookups are decided from the bounds, in cache, without the map.
#[derive(Debug, Clone, PartialEq)]
struct Bounds {
    side: usize,
    zlo: f64,
    step: f64,
    codes: Vec<[u16; 2]>,
}

impl Bounds {
    fn new(depth: &[f32], m: usize) -> Self {
        let finite = depth
            .iter()
            .filter(|d| d.is_finite())
            .map(|&d| f64::from(d));
        let (zlo, zhi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
            (a.min(d), b.max(d))
        });
        let (zlo, step) = if zlo <= zhi {
            (zlo, ((zhi - zlo) / 65_000.0).max(1e-12))
        } else {
            (0.0, 1.0)
        };
        let side = m.div_ceil(BLOCK);
        let mut b = Bounds {
            side,
            zlo,
            step,
            codes: vec![[0, 0]; side * side],
        };
        for by in 0..side {
            for bx in 0..side {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for y in by * BLOCK..((by + 1) * BLOCK).min(m) {
                    for x in bx * BLOCK..((bx + 1) * BLOCK).min(m) {
                        let d = f64::from(depth[y * m + x]);
                        lo = lo.min(d);
                        hi = hi.max(d);
                    }
                }
                b.codes[by * side + bx] = [b.code_below(lo), b.code_above(hi)];
            }
        }
        b
    }

    #[inline(always)]
    fn decode(&self, c: u16) -> f64 {
        if c == 0 {
            f64::NEG_INFINITY
        } else {
            self.zlo + f64::from(c - 1) * self.step
        }
    }

    /// The largest code whose value is <= `d`.
    fn code_below(&self, d: f64) -> u16 {
        if !d.is_finite() {
            return 0;
        }
        let mut c = (((d - self.zlo) / self.step).floor() + 1.0).clamp(1.0, 65_535.0) as u16;
        while c > 0 && self.decode(c) > d {
            c -= 1;
        }
        c
    }

    /// The smallest code whose value is >= `d` (`-inf` gives 0).
    fn code_above(&self, d: f64) -> u16 {
        if !d.is_finite() {
            return 0;
        }
        let mut c = (((d - self.zlo) / self.step).ceil() + 1.0).clamp(1.0, 65_535.0) as u16;
        while c < u16::MAX && self.decode(c) < d {
            c += 1;
        }
        c
    }
}

impl ShadowMap {
    /// Builds the `resolution x resolution` map of light `l` (unit, z > 0) by rasterizing the
    /// triangles projected along `l` ([`crate::parallel::ParallelCaster::heights`]: the same heights as one
    /// exact reference ray per texel, at a fraction of the cost).
    pub fn new(scene: &Scene, l: DVec3, resolution: usize) -> Self {
        let m = resolution.max(1);
        let caster = scene.caster(l);
        let depth = caster.heights(scene.tracer(), m);
        let bounds = Bounds::new(&depth, m);
        Self {
            resolution: m,
            light: l,
            depth,
            bounds,
        }
    }

    /// Map resolution.
    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// Whether `p` is lit (the caller tests the facing of the normals separately).
    pub fn lit(&self, p: &SurfacePoint) -> bool {
        self.lit_at(p.position, p.geometric_normal.dot(self.light))
    }

    /// [`ShadowMap::lit`] from the point's position and `n_g . l` (the dot product of its
    /// geometric normal with the light): the same answer, with the slope-scaled bias computed
    /// only when the point lies within the largest bias of the stored depth.
    #[inline]
    pub fn lit_at(&self, position: DVec3, ng_dot_l: f64) -> bool {
        if ng_dot_l <= 0.0 {
            return false;
        }
        let depth = f64::from(self.depth[self.texel_of(position)]);
        // The bias (1 + 2 tan) / m lies in [1/m, 101/m] (tan <= 50); float division and
        // subtraction are monotone, so the two cheap tests of `test` give the full answer.
        self.test(position.z, depth, ng_dot_l)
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

    /// The depth test of [`ShadowMap::lit_at`] against the stored `depth`.
    #[inline(always)]
    fn test(&self, z: f64, depth: f64, ng_dot_l: f64) -> bool {
        let m = self.resolution as f64;
        if z >= depth - 1.0 / m {
            return true;
        }
        if z < depth - 101.0 / m {
            return false;
        }
        z >= depth - self.bias(ng_dot_l)
    }

    /// The slope-scaled bias `(1 + 2 tan θ) / m` of a point with `n_g . l = ng_dot_l`.
    #[inline(always)]
    fn bias(&self, ng_dot_l: f64) -> f64 {
        let cos = ng_dot_l.clamp(1e-3, 1.0);
        let tan = ((1.0 - cos * cos).sqrt() / cos).min(50.0);
        (1.0 + 2.0 * tan) / self.resolution as f64
    }

    /// [`ShadowMap::lit_at`] of a block: `lit[j]` for every `j` with `gl[j] > 0`. The texel
    /// indices are computed first and the depths gathered in a loop without branches, so
    /// the (cache-missing) loads overlap.
    pub(crate) fn lit_block(&self, samples: &[Sample], gl: &[f64], lit: &mut [bool]) {
        const CHUNK: usize = 64;
        let m = self.resolution as f64;
        let (near, far) = (1.0 / m, 101.0 / m);
        let side = self.bounds.side;
        let mut idx = [0usize; CHUNK];
        let mut block = [[0u16; 2]; CHUNK];
        for ((smp, g), out) in samples
            .chunks(CHUNK)
            .zip(gl.chunks(CHUNK))
            .zip(lit.chunks_mut(CHUNK))
        {
            let k = smp.len();
            for j in 0..k {
                let (a, b) = if g[j] > 0.0 {
                    self.texel_xy(smp[j].position)
                } else {
                    (0, 0)
                };
                idx[j] = b * self.resolution + a;
                block[j] = self.bounds.codes[(b / BLOCK) * side + a / BLOCK];
            }
            for j in 0..k {
                if g[j] <= 0.0 {
                    continue;
                }
                let z = smp[j].position.z;
                // Every depth d of the block lies in [lo, hi] and the bias in [1/m, 101/m]:
                // z >= hi - 1/m means lit, z < lo - 101/m shadowed, whatever the texel.
                let [lo, hi] = block[j];
                out[j] = if z >= self.bounds.decode(hi) - near {
                    true
                } else if z < self.bounds.decode(lo) - far {
                    false
                } else {
                    // The same bounds with this sample's bias before reading the map.
                    let bias = self.bias(g[j]);
                    if z >= self.bounds.decode(hi) - bias {
                        true
                    } else if z < self.bounds.decode(lo) - bias {
                        false
                    } else {
                        z >= f64::from(self.depth[idx[j]]) - bias
                    }
                };
            }
        }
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
        let cos = p.geometric_normal.dot(l).clamp(1e-3, 1.0);
        let tan = ((1.0 - cos * cos).sqrt() / cos).min(50.0);
        let bias = (1.0 + 2.0 * tan) / m;
        p.position.z >= f64::from(self.depth[b * self.resolution + a]) - bias
    }
}
