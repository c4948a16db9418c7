//! The BVH over ONE copy of the tile (obvhs BVH2) and the f32 ray/triangle test.
//!
//! Rays given to [`TileBvh`] are expressed in the frame of the tile copy being tested
//! (the periodic repetition is handled by [`crate::trace`]), so all f32 coordinates stay
//! within about [0, 1] and keep their precision.
//!
//! Decision: obvhs `Bvh2` with a PLOC build; obvhs 0.4's compressed CWBVH lost rays near flat
//! geometry in our tests. The BVH serves indirect bounces and is the oracle of the parallel
//! caster ([`crate::parallel`]), which answers the hot path's parallel rays.

use std::time::Duration;

use btf_meso::Mesh;
use glam::{DVec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    aabb::Aabb,
    bvh2::{Bvh2, builder::build_bvh2},
    ray::{Ray, RayHit},
    triangle::Triangle,
};

use crate::error::{Result, SynthError};

/// Barycentric slack of the ray/triangle test: edges shared by two triangles overlap by this
/// much, so rays through an edge never fall through a crack (watertightness).
const BARY_SLACK: f32 = 1e-6;

/// Padding of the triangle boxes given to the BVH builder.
const AABB_PAD: f32 = 1e-5;

/// Tolerance on the tile box when validating the mesh.
const TILE_TOLERANCE: f64 = 1e-6;

/// A triangle prepared for the f32 Möller–Trumbore test (stored in BVH order).
#[derive(Debug, Clone, Copy)]
struct PreparedTri {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl PreparedTri {
    /// Returns (t, u, v) of the hit or `None`; `u`, `v` weigh vertex 1 and 2.
    #[inline(always)]
    fn intersect(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> Option<(f32, f32, f32)> {
        let p = dir.cross(self.e2);
        let det = self.e1.dot(p);
        if det.abs() < 1e-20 {
            return None;
        }
        let inv = 1.0 / det;
        let s = origin - self.v0;
        let u = s.dot(p) * inv;
        if !(-BARY_SLACK..=1.0 + BARY_SLACK).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = dir.dot(q) * inv;
        if v < -BARY_SLACK || u + v > 1.0 + BARY_SLACK {
            return None;
        }
        let t = self.e2.dot(q) * inv;
        if t > tmin && t < tmax {
            Some((t, u, v))
        } else {
            None
        }
    }
}

/// A ray hit inside one tile copy, in that copy's local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalHit {
    /// Ray parameter (distance, the direction being unit) of the hit.
    pub t: f32,
    /// Index of the triangle in the mesh.
    pub triangle: u32,
    /// Barycentric weights of the hit triangle's vertices 1 and 2 (vertex 0 gets 1 - u - v).
    pub uv: [f32; 2],
}

/// BVH over one copy of the tile, plus per-triangle data in f64 for shading.
///
/// Architecture invariant: the mesh lies in the tile box x, y in [0, 1] (checked on build), so
/// the geometry of tile copy (ox, oy) lies in the cell [ox, ox + 1] x [oy, oy + 1].
#[derive(Clone)]
pub struct TileBvh {
    bvh: Bvh2,
    tris: Vec<PreparedTri>,
    /// Mesh triangle index of each BVH-ordered triangle.
    order: Vec<u32>,
    /// Unit geometric normal of each mesh triangle (counter-clockwise = outside / upper side).
    pub(crate) geometric_normals: Vec<DVec3>,
    /// Minimum z of the mesh.
    pub(crate) z_min: f64,
    /// Maximum z of the mesh.
    pub(crate) z_max: f64,
}

impl std::fmt::Debug for TileBvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TileBvh")
            .field("triangles", &self.tris.len())
            .field("nodes", &self.bvh.nodes.len())
            .field("z_min", &self.z_min)
            .field("z_max", &self.z_max)
            .finish()
    }
}

impl TileBvh {
    /// Builds the BVH of `mesh`, after checking indices, finiteness and the tile box.
    pub fn new(mesh: &Mesh) -> Result<Self> {
        if mesh.triangles.is_empty() {
            return Err(SynthError::EmptyMesh);
        }
        let nv = mesh.positions.len();
        let mut z_min = f64::INFINITY;
        let mut z_max = f64::NEG_INFINITY;
        // The first non-finite coordinate of `what` (position or normal) of vertex i.
        let finite = |i: usize, what: &'static str, value: &[f64; 3]| {
            if value.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(SynthError::NonFinite {
                    vertex: i,
                    what,
                    value: *value,
                })
            }
        };
        for (i, p) in mesh.positions.iter().enumerate() {
            finite(i, "position", p)?;
            let outside = |c: f64| !(-TILE_TOLERANCE..=1.0 + TILE_TOLERANCE).contains(&c);
            if outside(p[0]) || outside(p[1]) {
                return Err(SynthError::OutsideTile {
                    vertex: i,
                    x: p[0],
                    y: p[1],
                });
            }
            z_min = z_min.min(p[2]);
            z_max = z_max.max(p[2]);
        }
        if mesh.normals.len() != nv {
            return Err(SynthError::Length {
                what: "mesh normals",
                found: mesh.normals.len(),
                expected: nv,
            });
        }
        for (i, n) in mesh.normals.iter().enumerate() {
            finite(i, "normal", n)?;
        }
        let mut obvhs_tris = Vec::with_capacity(mesh.triangles.len());
        let mut geometric_normals = Vec::with_capacity(mesh.triangles.len());
        for (ti, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= nv {
                    return Err(SynthError::VertexIndex {
                        triangle: ti,
                        vertex: v,
                        vertex_count: nv,
                    });
                }
            }
            let [a, b, c] = tri.map(|v| DVec3::from_array(mesh.positions[v as usize]));
            geometric_normals.push((b - a).cross(c - a).normalize_or_zero());
            obvhs_tris.push(Triangle {
                v0: a.as_vec3a(),
                v1: b.as_vec3a(),
                v2: c.as_vec3a(),
            });
        }
        // Boxes padded by AABB_PAD: flat (zero-thickness) boxes such as those of a plane at
        // z = 0 would otherwise be missed by the ray/box test (the compressed CWBVH lost them).
        let boxes: Vec<Aabb> = obvhs_tris
            .iter()
            .map(|t| {
                let b = t.aabb();
                Aabb::new(
                    b.min - Vec3A::splat(AABB_PAD),
                    b.max + Vec3A::splat(AABB_PAD),
                )
            })
            .collect();
        let bvh = build_bvh2(
            &boxes,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let order = bvh.primitive_indices.clone();
        let tris = order
            .iter()
            .map(|&i| {
                let t = obvhs_tris[i as usize];
                PreparedTri {
                    v0: t.v0,
                    e1: t.v1 - t.v0,
                    e2: t.v2 - t.v0,
                }
            })
            .collect();
        Ok(Self {
            bvh,
            tris,
            order,
            geometric_normals,
            z_min,
            z_max,
        })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.geometric_normals.len()
    }

    /// Closest hit of `ray` (`origin + t direction`, `t` in (tmin, tmax), in the tile's local
    /// frame), skipping mesh triangle `ignore` if given.
    pub fn closest(&self, ray: Ray, ignore: Option<u32>) -> Option<LocalHit> {
        let mut hit = RayHit::none();
        let mut best_uv = [0.0f32; 2];
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            if ignore == Some(self.order[id]) {
                return f32::INFINITY;
            }
            match self.tris[id].intersect(r.origin, r.direction, r.tmin, r.tmax) {
                Some((t, u, v)) => {
                    best_uv = [u, v];
                    t
                }
                None => f32::INFINITY,
            }
        });
        // `best_uv` is written only when the closure's hit is closer than the current tmax,
        // which is exactly when `ray_traverse` records it.
        found.then(|| LocalHit {
            t: hit.t,
            triangle: self.order[hit.primitive_id as usize],
            uv: best_uv,
        })
    }

    /// Whether any triangle (other than `ignore`) is hit by `ray` for `t` in (tmin, tmax).
    pub fn any(&self, ray: Ray, ignore: Option<u32>) -> bool {
        !self.bvh.ray_traverse_miss(ray, |r, id| {
            if ignore == Some(self.order[id]) {
                return f32::INFINITY;
            }
            self.tris[id]
                .intersect(r.origin, r.direction, r.tmin, r.tmax)
                .map_or(f32::INFINITY, |h| h.0)
        })
    }
}
