//! View-dependent indirection maps (report §3.4, §4.2).
//!
//! `VDIM_v(i, j)` is the UNWRAPPED parameter position (s, t) of the first hit of the reference
//! ray of texel (i, j) for view v: the hit triangle's vertex (s, t) interpolated with the
//! barycentrics, plus the cell offset (ox, oy) of the hit tile copy (the reference point itself
//! always lies in copy (0, 0)). Encoding (report eq. 3): `VDIM_v = R + d_v δ_v` with
//! `R = VDIM_n` (view straight down), `d_v >= 0` and `δ_v` a unit 2D vector.
//!
//! Decision: where `d_v = 0` the direction `δ_v` is the normalized projection `v̄ = (cos φ, sin φ)`
//! of the view vector `+v` (for θ = 0, the azimuth the sample is filed under). A raised
//! surface is displaced along `+v̄` (towards the viewer), so this keeps `δ` continuous as
//! `d → 0` and makes the repeated pole row of a `grid:PxA` sampling meaningful.

use btf_core::Direction;
use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Result, SynthError, check_direction, check_param};
use crate::scene::Scene;

/// Distances below this (parameter units) count as zero: `δ` falls back to `v̄`.
pub const ZERO_DISTANCE: f64 = 1e-7;

/// Parameters of a VDIM computation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VdimParams {
    /// N: maps are N x N (reference texels).
    pub resolution: usize,
    /// S: S x S subsamples per texel, unwrapped coordinates averaged (1 = texel centre only).
    pub samples_per_axis: usize,
}

impl VdimParams {
    /// N × N maps of S × S subsamples per texel.
    pub const fn new(resolution: usize, samples_per_axis: usize) -> Self {
        VdimParams {
            resolution,
            samples_per_axis,
        }
    }

    /// Checks the ranges: resolution 1..=8192, samples 1..=16 (the reference BTF's too).
    pub fn validate(&self) -> Result<()> {
        let (n, s) = (self.resolution, self.samples_per_axis);
        check_param((1..=8192).contains(&n), "resolution", n, "1..=8192")?;
        check_param((1..=16).contains(&s), "samples per axis", s, "1..=16")
    }
}

/// The VDIM of one view.
#[derive(Debug, Clone, PartialEq)]
pub struct VdimView {
    /// The view direction.
    pub direction: Direction,
    /// N.
    pub resolution: usize,
    /// Unwrapped (s, t) per reference texel, row-major. Texels whose rays all missed hold
    /// the texel centre (x_i, y_j).
    pub coords: Vec<[f64; 2]>,
    /// Whether at least one subsample ray hit the geometry.
    pub hit: Vec<bool>,
}

/// Computes the VDIM of one view. `uv` holds the (s, t) of every mesh vertex.
pub fn vdim_view(
    scene: &Scene,
    uv: &[[f64; 2]],
    view: Direction,
    params: &VdimParams,
) -> Result<VdimView> {
    check_direction("view", view)?;
    check_uv(scene, uv)?;
    params.validate()?;
    let caster =
        crate::parallel::ParallelCaster::new(scene.tracer(), DVec3::from_array(view.to_vec()));
    Ok(vdim_with_caster(scene, uv, view, params, &caster))
}

/// [`vdim_view`] with the view's caster already built (checked arguments), for callers that
/// cast other rays along the same view (the decoder of geometric side information).
pub(crate) fn vdim_with_caster(
    scene: &Scene,
    uv: &[[f64; 2]],
    view: Direction,
    params: &VdimParams,
    caster: &crate::parallel::ParallelCaster,
) -> VdimView {
    let tris = scene.triangles();
    cast_view(caster, view, params, |tri, bary, cell| {
        let t = tris[tri as usize];
        [0, 1].map(|c| {
            bary[0] * uv[t[0] as usize][c]
                + bary[1] * uv[t[1] as usize][c]
                + bary[2] * uv[t[2] as usize][c]
                + cell[c] as f64
        })
    })
}

/// The VDIM of one view whose hits are filed under `file(triangle, barycentrics, tile
/// copy)`'s unwrapped (s, t): the S × S subsample rays of each texel cast by `caster` (along
/// `view`), the (s, t) of the rays that hit averaged; a texel none hit holds its centre and
/// `hit = false`.
pub(crate) fn cast_view<F>(
    caster: &crate::parallel::ParallelCaster,
    view: Direction,
    params: &VdimParams,
    file: F,
) -> VdimView
where
    F: Fn(u32, [f64; 3], [i32; 2]) -> [f64; 2] + Sync,
{
    let n = params.resolution;
    let s = params.samples_per_axis;
    let (coords, hit): (Vec<[f64; 2]>, Vec<bool>) = (0..n * n)
        .into_par_iter()
        .map(|k| {
            let (col, row) = (k % n, k / n);
            let mut acc = [0.0f64; 2];
            let mut hits = 0usize;
            for b in 0..s {
                for a in 0..s {
                    let x = (col as f64 + (a as f64 + 0.5) / s as f64) / n as f64;
                    let y = (row as f64 + (b as f64 + 0.5) / s as f64) / n as f64;
                    if let Some((tri, bary, cell)) = caster.first_hit_at(x, y) {
                        let st = file(tri, bary, cell);
                        acc[0] += st[0];
                        acc[1] += st[1];
                        hits += 1;
                    }
                }
            }
            if hits == 0 {
                (
                    [(col as f64 + 0.5) / n as f64, (row as f64 + 0.5) / n as f64],
                    false,
                )
            } else {
                (acc.map(|c| c / hits as f64), true)
            }
        })
        .unzip();
    VdimView {
        direction: view,
        resolution: n,
        coords,
        hit,
    }
}

/// VDIMs of several views, streamed to `consumer` in order.
pub fn vdim_views<F, E>(
    scene: &Scene,
    uv: &[[f64; 2]],
    views: &[Direction],
    params: &VdimParams,
    mut consumer: F,
) -> Result<()>
where
    F: FnMut(usize, &VdimView) -> std::result::Result<(), E>,
    E: std::fmt::Display,
{
    for (vi, v) in views.iter().enumerate() {
        let map = vdim_view(scene, uv, *v, params)?;
        consumer(vi, &map).map_err(|e| SynthError::Consumer {
            view: vi,
            message: e.to_string(),
        })?;
    }
    Ok(())
}

fn check_uv(scene: &Scene, uv: &[[f64; 2]]) -> Result<()> {
    for (i, p) in uv.iter().enumerate() {
        if !p[0].is_finite() || !p[1].is_finite() {
            return Err(SynthError::NonFinite {
                vertex: i,
                what: "uv",
                value: [p[0], p[1], 0.0],
            });
        }
    }
    for (ti, t) in scene.triangles().iter().enumerate() {
        for &v in t {
            if v as usize >= uv.len() {
                return Err(SynthError::VertexIndex {
                    triangle: ti,
                    vertex: v,
                    vertex_count: uv.len(),
                });
            }
        }
    }
    Ok(())
}

/// The `R + d δ` encoding of the VDIMs of a set of sampled views.
#[derive(Debug, Clone, PartialEq)]
pub struct VdimEncoding {
    /// N.
    pub resolution: usize,
    /// R = VDIM_n per texel (unwrapped (s, t)).
    pub reference: Vec<[f64; 2]>,
    /// The sampled view directions.
    pub directions: Vec<Direction>,
    /// d per (view, texel), view-major, `>= 0`.
    pub distance: Vec<f32>,
    /// δ per (view, texel), unit 2D vectors.
    pub delta: Vec<[f32; 2]>,
    rings: Vec<Ring>,
}

/// Directions of one polar angle, sorted by azimuth.
#[derive(Debug, Clone, PartialEq)]
struct Ring {
    theta: f64,
    /// (phi in [0, 2 pi), sample index).
    members: Vec<(f64, usize)>,
}

/// Shortest-arc difference b - a in (-pi, pi].
fn arc(a: f64, b: f64) -> f64 {
    let mut d = (b - a).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d -= std::f64::consts::TAU;
    }
    d
}

/// Interpolates (d, angle) pairs with weight `w` on the second: d linearly, the angle along
/// the shortest arc; an endpoint with d ~ 0 has no say in the angle.
fn blend(a: (f64, f64), b: (f64, f64), w: f64) -> (f64, f64) {
    let d = a.0 * (1.0 - w) + b.0 * w;
    let angle = if a.0 < ZERO_DISTANCE && b.0 >= ZERO_DISTANCE {
        b.1
    } else if b.0 < ZERO_DISTANCE && a.0 >= ZERO_DISTANCE {
        a.1
    } else {
        a.1 + w * arc(a.1, b.1)
    };
    (d, angle)
}

impl VdimEncoding {
    /// Encodes the VDIMs `views` relative to `reference` (which must be the view θ = 0).
    pub fn encode(reference: &VdimView, views: &[VdimView]) -> Result<Self> {
        if reference.direction.theta.abs() > 1e-12 {
            return Err(SynthError::Parameter {
                name: "VDIM reference view theta (deg)",
                value: reference.direction.theta.to_degrees().to_string(),
                expected: "0 (the view along the normal)",
            });
        }
        if views.is_empty() {
            return Err(SynthError::Parameter {
                name: "VDIM view count",
                value: "0".into(),
                expected: ">= 1",
            });
        }
        let n = reference.resolution;
        let count = n * n;
        let mut distance = Vec::with_capacity(views.len() * count);
        let mut delta = Vec::with_capacity(views.len() * count);
        for view in views {
            if view.resolution != n || view.coords.len() != count {
                return Err(SynthError::Length {
                    what: "VDIM view",
                    found: view.coords.len(),
                    expected: count,
                });
            }
            let fallback = [view.direction.phi.cos(), view.direction.phi.sin()];
            for (c, r) in view.coords.iter().zip(&reference.coords) {
                let dx = c[0] - r[0];
                let dy = c[1] - r[1];
                let d = (dx * dx + dy * dy).sqrt();
                distance.push(d as f32);
                if d < ZERO_DISTANCE {
                    delta.push([fallback[0] as f32, fallback[1] as f32]);
                } else {
                    delta.push([(dx / d) as f32, (dy / d) as f32]);
                }
            }
        }
        let directions: Vec<Direction> = views.iter().map(|v| v.direction).collect();
        Ok(Self {
            resolution: n,
            reference: reference.coords.clone(),
            rings: rings_of(&directions),
            directions,
            distance,
            delta,
        })
    }

    /// An encoding from its parts (e.g. read back from storage), checked: `reference` has N²
    /// entries, `distance` and `delta` `views · N²`, every value finite, `d >= 0`.
    pub fn from_parts(
        resolution: usize,
        reference: Vec<[f64; 2]>,
        directions: Vec<Direction>,
        distance: Vec<f32>,
        delta: Vec<[f32; 2]>,
    ) -> Result<Self> {
        let nn = resolution * resolution;
        if resolution == 0 || reference.len() != nn {
            return Err(SynthError::Length {
                what: "VDIM reference map",
                found: reference.len(),
                expected: nn,
            });
        }
        if directions.is_empty() {
            return Err(SynthError::Parameter {
                name: "VDIM view count",
                value: "0".into(),
                expected: ">= 1",
            });
        }
        for (what, len) in [
            ("VDIM distances", distance.len()),
            ("VDIM directions δ", delta.len()),
        ] {
            if len != directions.len() * nn {
                return Err(SynthError::Length {
                    what,
                    found: len,
                    expected: directions.len() * nn,
                });
            }
        }
        let finite = reference
            .iter()
            .all(|r| r[0].is_finite() && r[1].is_finite())
            && distance.iter().all(|d| d.is_finite() && *d >= 0.0)
            && delta.iter().all(|d| d[0].is_finite() && d[1].is_finite());
        if !finite {
            return Err(SynthError::Parameter {
                name: "VDIM values",
                value: "non-finite or negative distance".into(),
                expected: "finite values, d >= 0",
            });
        }
        Ok(Self {
            resolution,
            reference,
            rings: rings_of(&directions),
            directions,
            distance,
            delta,
        })
    }

    /// The stored sample of view `view` at `texel` (row-major index): `R + d δ`.
    pub fn sample(&self, view: usize, texel: usize) -> [f64; 2] {
        let k = view * self.resolution * self.resolution + texel;
        let d = f64::from(self.distance[k]);
        let r = self.reference[texel];
        [
            r[0] + d * f64::from(self.delta[k][0]),
            r[1] + d * f64::from(self.delta[k][1]),
        ]
    }

    /// (d, angle of δ) interpolated at `dir` for `texel`: linear in the polar angle, directional
    /// (shortest-arc angle of δ, linear d) over the azimuth (report §4.2). Directions outside
    /// the sampled polar range are clamped to the first / last ring.
    pub fn interpolate(&self, texel: usize, dir: Direction) -> (f64, f64) {
        let nn = self.resolution * self.resolution;
        let value = |idx: usize| {
            let k = idx * nn + texel;
            let d = &self.delta[k];
            (
                f64::from(self.distance[k]),
                f64::from(d[1]).atan2(f64::from(d[0])),
            )
        };
        let ring_value = |ring: &Ring| -> (f64, f64) {
            let m = &ring.members;
            if m.len() == 1 {
                return value(m[0].1);
            }
            let phi = dir.phi.rem_euclid(std::f64::consts::TAU);
            // Last member with phi_k <= phi (wrapping to the last one).
            let k0 = match m.iter().rposition(|&(p, _)| p <= phi) {
                Some(k) => k,
                None => m.len() - 1,
            };
            let k1 = (k0 + 1) % m.len();
            let span = (m[k1].0 - m[k0].0).rem_euclid(std::f64::consts::TAU);
            let off = (phi - m[k0].0).rem_euclid(std::f64::consts::TAU);
            let w = if span > 0.0 {
                (off / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            blend(value(m[k0].1), value(m[k1].1), w)
        };
        let rings = &self.rings;
        let theta = dir.theta;
        if theta <= rings[0].theta {
            return ring_value(&rings[0]);
        }
        let last = rings.len() - 1;
        if theta >= rings[last].theta {
            return ring_value(&rings[last]);
        }
        let r1 = rings.iter().position(|r| r.theta > theta).unwrap_or(last);
        let r0 = r1 - 1;
        let w = (theta - rings[r0].theta) / (rings[r1].theta - rings[r0].theta);
        blend(ring_value(&rings[r0]), ring_value(&rings[r1]), w)
    }

    /// The VDIM at any direction for `texel`: `R + d(dir) δ(dir)` by [`Self::interpolate`].
    pub fn evaluate(&self, texel: usize, dir: Direction) -> [f64; 2] {
        let (d, a) = self.interpolate(texel, dir);
        let r = self.reference[texel];
        [r[0] + d * a.cos(), r[1] + d * a.sin()]
    }

    /// The whole interpolated VDIM (N x N, row-major) at `dir`; rayon-parallel.
    pub fn evaluate_view(&self, dir: Direction) -> Vec<[f64; 2]> {
        (0..self.resolution * self.resolution)
            .into_par_iter()
            .map(|t| self.evaluate(t, dir))
            .collect()
    }
}

/// Groups directions into rings of equal polar angle (tolerance 1e-9 rad), sorted.
fn rings_of(dirs: &[Direction]) -> Vec<Ring> {
    let mut rings: Vec<Ring> = Vec::new();
    for (i, d) in dirs.iter().enumerate() {
        let phi = d.phi.rem_euclid(std::f64::consts::TAU);
        match rings.iter_mut().find(|r| (r.theta - d.theta).abs() < 1e-9) {
            Some(r) => r.members.push((phi, i)),
            None => rings.push(Ring {
                theta: d.theta,
                members: vec![(phi, i)],
            }),
        }
    }
    rings.sort_by(|a, b| a.theta.total_cmp(&b.theta));
    for r in &mut rings {
        r.members.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    rings
}

/// The projected view direction `v̄` of a view (unit 2D), used for `d = 0`.
pub fn projected_view(dir: Direction) -> [f64; 2] {
    let v = DVec3::from_array(dir.to_vec());
    let p = glam::DVec2::new(v.x, v.y);
    p.try_normalize()
        .map_or([dir.phi.cos(), dir.phi.sin()], |q| q.to_array())
}
