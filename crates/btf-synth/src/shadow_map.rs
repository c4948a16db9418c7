//! Fast approximate shadows: one orthographic depth map of the periodic tile per light.
//!
//! All shadow rays of a directional light are parallel, so a point `p` is lit when no surface
//! lies above it along `l`. The map is indexed by the foot `q = p_xy - (p_z / l_z) l_xy`
//! (mod 1) of the light line through `p` on the plane z = 0, and stores the height of the first
//! surface met by the light coming down that line (one reference ray per map texel, traced with
//! the exact parallel caster). Lookup: nearest texel, slope-scaled bias.

use glam::DVec3;
use rayon::prelude::*;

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
    /// Builds the `resolution x resolution` map of light `l` (unit, z > 0).
    pub fn new(scene: &Scene, l: DVec3, resolution: usize) -> Self {
        let m = resolution.max(1);
        let caster = scene.caster(l);
        let tracer = scene.tracer();
        let depth = (0..m * m)
            .into_par_iter()
            .map(|k| {
                let (a, b) = (k % m, k / m);
                let qx = (a as f64 + 0.5) / m as f64;
                let qy = (b as f64 + 0.5) / m as f64;
                caster
                    .first_hit(tracer, qx, qy)
                    .map_or(f32::NEG_INFINITY, |h| h.local_position[2] as f32)
            })
            .collect();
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
        let qx = (p.position.x - s * l.x).rem_euclid(1.0);
        let qy = (p.position.y - s * l.y).rem_euclid(1.0);
        let a = ((qx * m) as usize).min(self.resolution - 1);
        let b = ((qy * m) as usize).min(self.resolution - 1);
        let cos = p.geometric_normal.dot(l).clamp(1e-3, 1.0);
        let tan = ((1.0 - cos * cos).sqrt() / cos).min(50.0);
        let bias = (1.0 + 2.0 * tan) / m;
        p.position.z >= f64::from(self.depth[b * self.resolution + a]) - bias
    }
}
