//! The shading scene: the periodic tracer, shading normals and the material, lit by one
//! directional light with cast shadows, plus optional Monte-Carlo indirect bounces.
//!
//! Visibility rules: a point is visible from `v` only if both its shading and geometric
//! normals face `v` ([`Scene::faces`]); shadow rays start 2·10⁻⁵ × the scene extent along the
//! geometric normal and ignore the originating triangle; a point whose geometric normal faces
//! away from the light is in shadow without a ray. The scene caches one
//! [`crate::parallel::ParallelCaster`] per light and one shadow map per (light, resolution).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

use btf_core::Rgb;
use btf_core::rng::{GOLDEN_GAMMA, SplitMix64};
use btf_meso::{AlbedoSampler, Material, Mesh};
use glam::DVec3;
use rayon::prelude::*;

use crate::brdf;
use crate::error::{Result, check_param};
use crate::parallel::ParallelCaster;
use crate::shadow_map::ShadowMap;
use crate::trace::{Hit, PeriodicTracer};

/// Monte-Carlo indirect illumination settings. `bounces = 0` (the default) computes direct
/// light only and costs nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Indirect {
    /// Number of indirect bounces (0 = direct light only).
    pub bounces: u32,
    /// Cosine-weighted samples at the first bounce (deeper bounces use one sample each).
    pub samples: u32,
    /// Seed of the deterministic sample sequence.
    pub seed: u64,
}

/// A shading point of the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Position in the frame of the tile copy (0, 0), i.e. a point of the mesh.
    pub position: DVec3,
    /// Unit interpolated vertex normal.
    pub shading_normal: DVec3,
    /// Unit geometric normal of the triangle.
    pub geometric_normal: DVec3,
    /// Mesh triangle index.
    pub triangle: u32,
    /// Linear RGB albedo at the point.
    pub albedo: Rgb,
}

/// A tile ready to shade: tracer + normals + material + indirect settings.
#[derive(Debug, Clone)]
pub struct Scene {
    tracer: PeriodicTracer,
    normals: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    material: Material,
    /// The material's albedo prepared for the tile's z range (bit-identical to `at`).
    albedo: AlbedoSampler,
    indirect: Indirect,
    caches: Arc<Caches>,
}

/// Per-direction acceleration structures, built on first use and shared by clones.
#[derive(Debug, Default)]
struct Caches {
    casters: Mutex<HashMap<[u64; 3], Arc<ParallelCaster>>>,
    shadow_maps: Mutex<HashMap<MapKey, Arc<ShadowMap>>>,
}

/// Cache key of a shadow map: direction bits and resolution.
type MapKey = ([u64; 3], usize);

fn key(d: DVec3) -> [u64; 3] {
    [d.x.to_bits(), d.y.to_bits(), d.z.to_bits()]
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Scene {
    /// Builds the scene (validates the mesh and the BRDF parameters); indirect light off.
    pub fn new(mesh: &Mesh, material: Material) -> Result<Self> {
        brdf::validate(&material.brdf)?;
        let tracer = PeriodicTracer::new(mesh)?;
        let (zmin, zmax) = mesh
            .positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[2]), b.max(p[2]))
            });
        let albedo = AlbedoSampler::new(&material.albedo, zmin, zmax);
        Ok(Self {
            tracer,
            normals: mesh.normals.iter().map(|n| DVec3::from_array(*n)).collect(),
            triangles: mesh.triangles.clone(),
            albedo,
            material,
            indirect: Indirect::default(),
            caches: Arc::default(),
        })
    }

    /// Sets the indirect-illumination settings (`samples` must be >= 1 when `bounces` > 0).
    pub fn with_indirect(mut self, indirect: Indirect) -> Result<Self> {
        let (bounces, samples) = (indirect.bounces, indirect.samples);
        let ok = bounces == 0 || samples > 0;
        check_param(ok, "indirect samples", samples, ">= 1 when bounces > 0")?;
        check_param(bounces <= 16, "indirect bounces", bounces, "0..=16")?;
        self.indirect = indirect;
        Ok(self)
    }

    /// The ray caster.
    pub fn tracer(&self) -> &PeriodicTracer {
        &self.tracer
    }

    /// The exact parallel-ray caster of direction `dir` (unit, z > 0), built on first use
    /// and cached in the scene (a light's caster serves every view).
    pub fn caster(&self, dir: DVec3) -> Arc<ParallelCaster> {
        self.casters(&[dir]).remove(0)
    }

    /// The casters of several directions; missing ones are built in parallel and cached.
    pub fn casters(&self, dirs: &[DVec3]) -> Vec<Arc<ParallelCaster>> {
        let missing: Vec<DVec3> = {
            let map = lock(&self.caches.casters);
            dirs.iter()
                .filter(|d| !map.contains_key(&key(**d)))
                .copied()
                .collect()
        };
        let built: Vec<(DVec3, Arc<ParallelCaster>)> = missing
            .par_iter()
            .map(|&d| (d, Arc::new(ParallelCaster::new(&self.tracer, d))))
            .collect();
        let mut map = lock(&self.caches.casters);
        for (d, c) in built {
            map.entry(key(d)).or_insert(c);
        }
        dirs.iter().map(|d| Arc::clone(&map[&key(*d)])).collect()
    }

    /// The shadow map of light `l` at `resolution`, built on first use and cached.
    pub fn shadow_map(&self, l: DVec3, resolution: usize) -> Arc<ShadowMap> {
        if let Some(m) = lock(&self.caches.shadow_maps).get(&(key(l), resolution)) {
            return Arc::clone(m);
        }
        let map = Arc::new(ShadowMap::new(self, l, resolution));
        Arc::clone(
            lock(&self.caches.shadow_maps)
                .entry((key(l), resolution))
                .or_insert(map),
        )
    }

    /// Drops the cached casters and shadow maps (they are rebuilt on demand).
    pub fn clear_caches(&self) {
        lock(&self.caches.casters).clear();
        lock(&self.caches.shadow_maps).clear();
    }

    /// The material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// The indirect-illumination settings.
    pub fn indirect(&self) -> Indirect {
        self.indirect
    }

    /// The mesh triangles (vertex indices).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of mesh triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The shading point of a hit (normal interpolated with the barycentrics).
    pub fn surface(&self, hit: &Hit) -> SurfacePoint {
        let tri = self.triangles[hit.triangle as usize];
        let n = self.normals[tri[0] as usize] * hit.bary[0]
            + self.normals[tri[1] as usize] * hit.bary[1]
            + self.normals[tri[2] as usize] * hit.bary[2];
        let position = DVec3::from_array(hit.local_position);
        let geometric_normal = DVec3::from_array(self.tracer.geometric_normal(hit.triangle));
        SurfacePoint {
            position,
            shading_normal: n.try_normalize().unwrap_or(geometric_normal),
            geometric_normal,
            triangle: hit.triangle,
            albedo: self.albedo.at(hit.local_position),
        }
    }

    /// Whether a point faces the direction `dir`: both the shading and the geometric normal
    /// must have a positive dot product with it (DESIGN §3: back-facing shading normal = not visible).
    pub fn faces(&self, p: &SurfacePoint, dir: DVec3) -> bool {
        p.shading_normal.dot(dir) > 0.0 && p.geometric_normal.dot(dir) > 0.0
    }

    /// Exact visibility of the direction `dir` from a surface point (shadow ray).
    pub fn sees(&self, p: &SurfacePoint, dir: DVec3) -> bool {
        self.tracer
            .sees(p.position.to_array(), p.triangle, dir.to_array())
    }

    /// Direct light: `pi f_r(v, l) max(0, n.l)` if `lit`, else 0.
    pub fn direct(&self, p: &SurfacePoint, v: DVec3, l: DVec3, lit: bool) -> Rgb {
        if !lit {
            return [0.0; 3];
        }
        brdf::value(&self.material.brdf, p.albedo, p.shading_normal, v, l)
    }

    /// Indirect light at `p` seen from `v` under light `l` (0 when bounces = 0). `key` makes
    /// the sample sequence deterministic per (view, light, texel, subsample).
    pub fn indirect_light(&self, p: &SurfacePoint, v: DVec3, l: DVec3, key: u64) -> Rgb {
        if self.indirect.bounces == 0 {
            return [0.0; 3];
        }
        let mut rng = SplitMix64::new(self.indirect.seed ^ key.wrapping_mul(GOLDEN_GAMMA));
        let m = self.indirect.samples;
        let mut acc = [0.0f64; 3];
        for _ in 0..m {
            let c = self.bounce(p, v, l, self.indirect.bounces, &mut rng);
            for k in 0..3 {
                acc[k] += c[k];
            }
        }
        acc.map(|c| (c / f64::from(m)) as f32)
    }

    /// One path sample of the light reflected at `p` towards `v` after `depth` bounces.
    fn bounce(
        &self,
        p: &SurfacePoint,
        v: DVec3,
        l: DVec3,
        depth: u32,
        rng: &mut SplitMix64,
    ) -> [f64; 3] {
        let w = cosine_sample(p.shading_normal, rng.uniform(), rng.uniform());
        if p.geometric_normal.dot(w) <= 0.0 {
            return [0.0; 3];
        }
        let origin = p.position + p.geometric_normal * self.tracer.epsilon();
        let Some(hit) = self
            .tracer
            .closest_hit(origin.to_array(), w.to_array(), f64::INFINITY)
        else {
            return [0.0; 3];
        };
        let q = self.surface(&hit);
        let back = -w;
        if !self.faces(&q, back) {
            return [0.0; 3];
        }
        let lit = self.faces(&q, l) && self.sees(&q, l);
        let mut radiance = self.direct(&q, back, l, lit).map(f64::from);
        if depth > 1 {
            let more = self.bounce(&q, back, l, depth - 1, rng);
            for k in 0..3 {
                radiance[k] += more[k];
            }
        }
        // Estimator with pdf cos / pi: pi f_r(v, w) * value(q, -w).
        let f = brdf::pi_f(&self.material.brdf, p.albedo, p.shading_normal, v, w);
        [0, 1, 2].map(|k| f[k] * radiance[k])
    }
}

/// Cosine-weighted direction around unit `n`.
fn cosine_sample(n: DVec3, u1: f64, u2: f64) -> DVec3 {
    let r = u1.sqrt();
    let phi = std::f64::consts::TAU * u2;
    let (t, b) = n.any_orthonormal_pair();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}
