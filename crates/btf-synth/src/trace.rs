//! Rays over the periodic repetition of the tile: a 2D DDA over integer cells along the ray's
//! xy projection, within the slab of the geometry, testing the ray translated into each cell's
//! local frame against the single-tile [`TileBvh`].
//!
//! Architecture invariant: cells are visited in increasing ray parameter and a cell's geometry
//! lies inside the cell, so the first cell with a hit holds the closest hit.

use btf_meso::Mesh;
use glam::DVec3;
use obvhs::ray::Ray;
use rayon::prelude::*;

use crate::bvh::TileBvh;
use crate::error::Result;

/// Upper bound on the number of cells a ray may cross (near-horizontal rays).
const MAX_CELLS: usize = 1 << 16;

/// A hit of a ray with the periodic geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction from its origin.
    pub t: f64,
    /// Mesh triangle index.
    pub triangle: u32,
    /// Barycentric weights of the triangle's vertices 0, 1, 2 (non-negative, sum 1).
    pub bary: [f64; 3],
    /// Integer offset (ox, oy) of the tile copy that was hit.
    pub cell: [i32; 2],
    /// Hit point in the frame of the hit tile copy (i.e. a point of the mesh itself).
    pub local_position: [f64; 3],
}

impl Hit {
    /// Hit point in the global frame: the local position plus the cell offset.
    pub fn position(&self) -> [f64; 3] {
        let p = self.local_position;
        [p[0] + self.cell[0] as f64, p[1] + self.cell[1] as f64, p[2]]
    }
}

/// A ray for the batch APIs: origin, unit direction and maximum distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayQuery {
    /// Origin in the global frame.
    pub origin: [f64; 3],
    /// Unit direction.
    pub dir: [f64; 3],
    /// Maximum distance (use `f64::INFINITY` to stop at the slab).
    pub t_max: f64,
}

/// Ray caster over the periodic repetition of one tile.
#[derive(Debug, Clone)]
pub struct PeriodicTracer {
    bvh: TileBvh,
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// Scene-scaled epsilon (shadow-ray offsets, slab padding).
    eps: f64,
}

impl PeriodicTracer {
    /// Builds the tracer for `mesh` (validated: indices, finite values, tile box).
    pub fn new(mesh: &Mesh) -> Result<Self> {
        let bvh = TileBvh::new(mesh)?;
        let scale = 1.0f64
            .max(bvh.z_max - bvh.z_min)
            .max(bvh.z_max.abs())
            .max(bvh.z_min.abs());
        Ok(Self {
            positions: mesh
                .positions
                .iter()
                .map(|p| DVec3::from_array(*p))
                .collect(),
            triangles: mesh.triangles.clone(),
            eps: 2e-5 * scale,
            bvh,
        })
    }

    /// The scene epsilon used for shadow-ray offsets (2e-5 times the scene extent, at least 2e-5).
    pub fn epsilon(&self) -> f64 {
        self.eps
    }

    /// Mesh vertex positions and triangles (f64, tile copy (0, 0)).
    pub(crate) fn mesh_data(&self) -> (&[DVec3], &[[u32; 3]]) {
        (&self.positions, &self.triangles)
    }

    /// (z_min, z_max) of the geometry.
    pub fn z_range(&self) -> (f64, f64) {
        (self.bvh.z_min, self.bvh.z_max)
    }

    /// Unit geometric normal of a triangle (counter-clockwise orientation).
    pub fn geometric_normal(&self, triangle: u32) -> [f64; 3] {
        self.bvh.geometric_normals[triangle as usize].to_array()
    }

    /// The point of `triangle` with barycentric weights `bary` (of its vertices 0, 1, 2).
    pub fn point_on(&self, triangle: u32, bary: [f64; 3]) -> [f64; 3] {
        let [a, b, c] = self.triangles[triangle as usize].map(|i| self.positions[i as usize]);
        (a * bary[0] + b * bary[1] + c * bary[2]).to_array()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.bvh.triangle_count()
    }

    /// Closest hit of the ray `origin + t dir` (dir unit), `0 < t < t_max`.
    pub fn closest_hit(&self, origin: [f64; 3], dir: [f64; 3], t_max: f64) -> Option<Hit> {
        self.walk_from(origin, dir, t_max, None, true)
    }

    /// Whether the ray `origin + t dir`, `0 < t < t_max`, hits anything, ignoring triangle
    /// `ignore` of the tile copy (0, 0) if given.
    pub fn occluded(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        t_max: f64,
        ignore: Option<u32>,
    ) -> bool {
        self.walk_from(origin, dir, t_max, ignore, false).is_some()
    }

    /// [`PeriodicTracer::walk`] of the ray `origin + t dir` given as arrays.
    #[inline]
    fn walk_from(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        t_max: f64,
        ignore: Option<u32>,
        closest: bool,
    ) -> Option<Hit> {
        let (o, d) = (DVec3::from_array(origin), DVec3::from_array(dir));
        self.walk(o, d, t_max, ignore, closest)
    }

    /// The reference ray of DESIGN §3: the line through (x, y, 0) with direction -v, first hit
    /// coming from the viewer's side. `view` is the unit view vector (z > 0).
    pub fn reference_ray(&self, x: f64, y: f64, view: [f64; 3]) -> Option<Hit> {
        let v = DVec3::from_array(view);
        let top = self.bvh.z_max + 4.0 * self.eps;
        // Point of the line at height `top`: (x, y, 0) + v * top / v_z.
        let s = top / v.z;
        let origin = DVec3::new(x, y, 0.0) + v * s;
        self.walk(origin, -v, f64::INFINITY, None, true)
            .map(|mut h| {
                h.t -= s;
                h
            })
    }

    /// Whether a point of the mesh (`local_position` on `triangle`, tile copy (0, 0)) sees the
    /// direction `dir` (unit, away from the surface): the geometric normal must face `dir`, and
    /// a ray offset along the geometric normal by [`Self::epsilon`], ignoring the originating
    /// triangle, must escape the slab.
    pub fn sees(&self, local_position: [f64; 3], triangle: u32, dir: [f64; 3]) -> bool {
        let ng = self.bvh.geometric_normals[triangle as usize];
        let d = DVec3::from_array(dir);
        let c = ng.dot(d);
        if c <= 0.0 {
            return false;
        }
        let origin = DVec3::from_array(local_position) + ng * self.eps;
        self.walk(origin, d, f64::INFINITY, Some(triangle), false)
            .is_none()
    }

    /// Batch closest hits, rayon-parallel.
    pub fn closest_hits(&self, rays: &[RayQuery]) -> Vec<Option<Hit>> {
        rays.par_iter()
            .map(|r| self.closest_hit(r.origin, r.dir, r.t_max))
            .collect()
    }

    /// Batch occlusion queries, rayon-parallel (`true` = occluded).
    pub fn occluded_batch(&self, rays: &[RayQuery]) -> Vec<bool> {
        rays.par_iter()
            .map(|r| self.occluded(r.origin, r.dir, r.t_max, None))
            .collect()
    }

    /// Batch of [`Self::sees`] queries `(local_position, triangle, dir)`, rayon-parallel.
    pub fn sees_batch(&self, queries: &[([f64; 3], u32, [f64; 3])]) -> Vec<bool> {
        queries
            .par_iter()
            .map(|&(p, t, d)| self.sees(p, t, d))
            .collect()
    }

    /// The 2D DDA over cells. `closest`: find the closest hit; otherwise stop at any hit.
    fn walk(
        &self,
        o: DVec3,
        d: DVec3,
        t_max: f64,
        ignore: Option<u32>,
        closest: bool,
    ) -> Option<Hit> {
        let pad = 2.0 * self.eps;
        let (zlo, zhi) = (self.bvh.z_min - pad, self.bvh.z_max + pad);
        // Parameter interval inside the slab.
        let (mut t0, mut t1) = if d.z.abs() < 1e-300 {
            if o.z < zlo || o.z > zhi {
                return None;
            }
            (0.0, f64::INFINITY)
        } else {
            let ta = (zlo - o.z) / d.z;
            let tb = (zhi - o.z) / d.z;
            (ta.min(tb), ta.max(tb))
        };
        t0 = t0.max(0.0);
        t1 = t1.min(t_max);
        if t0 >= t1 {
            return None;
        }
        let start = o + d * t0;
        let mut cx = start.x.floor() as i64;
        let mut cy = start.y.floor() as i64;
        let (step_x, mut next_x, delta_x) = axis_setup(o.x, d.x, cx);
        let (step_y, mut next_y, delta_y) = axis_setup(o.y, d.y, cy);
        let dir32 = d.as_vec3a();
        let margin = pad;
        let mut t_enter = t0;
        for _ in 0..MAX_CELLS {
            let t_exit = next_x.min(next_y).min(t1);
            // Local ray: starts `margin` before the cell entry, in the cell's frame.
            let ts = t_enter - margin;
            let offset = DVec3::new(cx as f64, cy as f64, 0.0);
            let lo = o + d * ts - offset;
            let span = (t_exit - ts + margin) as f32;
            let tmin_local = ((t0 - ts).max(0.0)) as f32;
            let ray = Ray::new(lo.as_vec3a(), dir32, tmin_local, span);
            let ign = if cx == 0 && cy == 0 { ignore } else { None };
            if closest {
                if let Some(h) = self.bvh.closest(ray, ign) {
                    return Some(self.make_hit(
                        h.triangle,
                        h.uv,
                        [cx as i32, cy as i32],
                        ts + h.t as f64,
                    ));
                }
            } else if self.bvh.any(ray, ign) {
                return Some(Hit {
                    t: f64::NAN,
                    triangle: u32::MAX,
                    bary: [0.0; 3],
                    cell: [cx as i32, cy as i32],
                    local_position: [0.0; 3],
                });
            }
            if t_exit >= t1 {
                return None;
            }
            if next_x <= next_y {
                cx += step_x;
                next_x += delta_x;
            } else {
                cy += step_y;
                next_y += delta_y;
            }
            t_enter = t_exit;
        }
        None
    }

    fn make_hit(&self, triangle: u32, uv: [f32; 2], cell: [i32; 2], t: f64) -> Hit {
        let u = (uv[0] as f64).clamp(0.0, 1.0);
        let v = (uv[1] as f64).clamp(0.0, 1.0 - u);
        let w = 1.0 - u - v;
        let [a, b, c] = self.triangles[triangle as usize].map(|i| self.positions[i as usize]);
        let p = a * w + b * u + c * v;
        Hit {
            t,
            triangle,
            bary: [w, u, v],
            cell,
            local_position: p.to_array(),
        }
    }
}

/// DDA set-up along one axis: (step, parameter of the next boundary, parameter per cell).
fn axis_setup(o: f64, d: f64, cell: i64) -> (i64, f64, f64) {
    if d > 0.0 {
        (1, ((cell + 1) as f64 - o) / d, 1.0 / d)
    } else if d < 0.0 {
        (-1, (cell as f64 - o) / d, -1.0 / d)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    }
}
