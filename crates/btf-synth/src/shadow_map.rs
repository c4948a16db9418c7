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

use glam::DVec3;

use crate::parallel::fast_floor;
use crate::scene::{Scene, SurfacePoint};

/// The depth map of one light.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowMap {
    resolution: usize,
    light: DVec3,
    /// Height of the first surface per texel (row-major), `-inf` where the light ray misses.
    depth: Vec<f32>,
}

impl ShadowMap {
    /// Builds the `resolution x resolution` map of light `l` (unit, z > 0) by rasterizing the
    /// triangles projected along `l` ([`crate::parallel::ParallelCaster::heights`]: the same heights as one
    /// exact reference ray per texel, at a fraction of the cost).
    pub fn new(scene: &Scene, l: DVec3, resolution: usize) -> Self {
        let m = resolution.max(1);
        let caster = scene.caster(l);
        let depth = caster.heights(scene.tracer(), m);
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
