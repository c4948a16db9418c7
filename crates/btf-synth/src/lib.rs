//! Synthesis of BTFs, Flat-BTFs and view-dependent indirection maps (report §3.3–3.5).
//!
//! A meso-geometry tile ([`btf_meso::Mesh`], x, y in [0, 1), repeated with period 1, z up) and
//! its material become a [`Scene`]. Two exact ray casters trace the periodic repetition:
//!
//! - [`parallel::ParallelCaster`] (the hot path): all rays of ONE direction (a view's primary
//!   rays, a light's shadow rays) are parallel, so the triangles are projected along that
//!   direction onto z = 0 and binned into a periodic 2D grid; a ray is a 2D point location plus
//!   a height comparison. The scene caches one caster per light (built in parallel on first use).
//! - [`trace::PeriodicTracer`] (general rays: indirect bounces, tests): a BVH2 over ONE copy of
//!   the tile ([`bvh::TileBvh`], obvhs BVH2 with padded boxes; the compressed CWBVH lost rays
//!   on flat geometry) and a 2D DDA over tile cells, f32 ray tests in a cell's local frame.
//!
//! From them:
//!
//! - [`reference`](mod@reference): the reference BTF, orthographic images per (view, light), S x S
//!   subsamples per texel: [`reference::reference_view`] (one view) and the streaming
//!   [`reference::reference_btf`]; exact shadow rays or, the FAST mode, per-light
//!   [`shadow_map`]s rasterized from the projected triangles
//!   ([`parallel::project_heights`]), stored as 16-bit depths and looked up once per
//!   (point, light);
//! - [`flat`]: the Flat-BTF on a [`btf_param::GeometryImage`]: [`flat::FlatBtfBuilder`]
//!   (texel points and per-light shadows once, then one view at a time, push-pull fill), and
//!   the streaming [`flat::flat_btf`];
//! - [`vdim`]: the VDIM per view (unwrapped (s, t) of the first hit), its `R + d δ` encoding
//!   and its interpolation at any direction; [`packed`]: the GPU texture of Figure 7;
//! - [`reconstruct`]: `BTF = FBTF ∘ VDIM` with periodic bilinear filtering;
//! - [`shading`]: the geometric term `max(0, n·l) · lit` a decoder computes from geometric side
//!   information, by which the Flat-BTF a codec is given may be divided
//!   ([`flat_pipeline::Prepared::normalize_shading`]; rd's `flat_shading = "geometric"`);
//! - [`from_data`]: the same preconditioning from BTF data alone, for height-field samples:
//!   heights by photometric stereo on the top view and Frankot–Chellappa integration, their
//!   constant from the oblique views' parallax, `height-map` side information from them, and
//!   the Flat-BTF looked up in the BTF views ([`from_data::prepare_from_btf`]);
//! - [`pipeline`]: the per-view chain for the runner: [`pipeline::reconstruct`] and the CIELAB
//!   ΔE76 statistics [`pipeline::compare_view`] (mergeable over views), or
//!   [`pipeline::compare_lab`] against a reference converted once with [`pipeline::lab_view`].
//!
//! Shading evaluates the BRDF from the dot products `n.l`, `n.v`, `l.v` ([`brdf::Shader`]):
//! `l.v` once per (view, light), `n.v` once per (view, point); Phong lobes below
//! [`brdf::LOBE_CUTOFF`] skip `pow`, whole Phong exponents use repeated squaring. Direct
//! light of the reference and the Flat-BTF goes through one kernel (`direct`, private): the
//! view's samples traced in f64, copied once into f32 structure-of-arrays lanes, processed in
//! blocks of 1024 samples × all lights, each light a few vectorized loops (facing, shadow-map
//! gather or exact rays, lit factors, one fused BRDF loop for Lambert and whole-exponent
//! Phong). Output buffers are reused across views
//! ([`reference::reference_view_into`], [`flat::FlatBtfBuilder::view_into`]).
//!
//! Hole filling of a Flat-BTF view: [`fill_view::PushPullPlan`] computes the push-pull weights
//! of the view's mask once and fills all its light images with btf-core's
//! [`btf_core::PushPull`] semantics exactly ([`flat::FlatBtfBuilder::fill_push_pull`]).
//!
//! Values are `pi f_r max(0, n.l) visibility` ([`brdf`]): a white Lambertian lit from the
//! zenith is 1.0.
//!
//! Architecture invariant: the mesh lies inside the tile box (checked), so cells are visited
//! in ray order and the first cell with a hit holds the closest hit.
//! Architecture invariant: primary hits depend only on the view and are reused for all
//! lights; Flat-BTF shadowing depends only on the light and is computed once per light.
//! Architecture invariant: the parallel caster and the BVH tracer answer the same queries
//! (same first hit, same shadow-ray epsilon and ignored triangle), tested on a non-height-field
//! model; the caster's memory is O(triangles) per direction (about 12 grid entries per triangle).
//! Architecture invariant: every stage streams view by view; nothing holds the 6D tensor.
//! Architecture invariant: the direct-light kernel gives the values of the f64
//! per-(texel, light) loop (kept for indirect light and as the test oracle) within f32
//! rounding, and the shared-mask push-pull equals btf-core's per-image push-pull (tested).
//! Architecture invariant: undefined values are carried by masks, never NaN; every value
//! produced is finite (grazing directions included).
//!
//! ```
//! # // One view through the whole pipeline: see `examples/paper_scale.rs`.
//! use btf_core::Direction;
//! use btf_meso::{Albedo, Brdf, Material, Mesh};
//! use btf_synth::{Scene, reference::{ReferenceParams, reference_btf_all}};
//!
//! // A flat plane at z = 0 (two triangles).
//! let mesh = Mesh {
//!     positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     normals: vec![[0.0, 0.0, 1.0]; 4],
//!     uvs: None,
//!     triangles: vec![[0, 1, 2], [0, 2, 3]],
//! };
//! let material = Material { albedo: Albedo::Constant([0.5; 3]), brdf: Brdf::Lambert };
//! let scene = Scene::new(&mesh, material).unwrap();
//! let params = ReferenceParams { resolution: 4, ..Default::default() };
//! let btf = reference_btf_all(&scene, &[Direction::from_degrees(30.0, 0.0)],
//!     &[Direction::from_degrees(60.0, 0.0)], &params).unwrap();
//! assert!((btf[0][0] - 0.25).abs() < 1e-6); // albedo * cos 60°
//! ```

// Per-channel RGB loops index several arrays at once; iterator chains would be less clear.
#![allow(clippy::needless_range_loop)]

pub mod brdf;
pub mod bvh;
mod direct;
pub mod error;
pub mod fill_view;
pub mod flat;
pub mod flat_pipeline;
pub mod from_data;
mod lanes;
pub mod packed;
pub mod parallax;
pub mod parallel;
pub mod pipeline;
pub mod reconstruct;
pub mod reference;
pub mod scene;
pub mod shading;
pub mod shadow_map;
pub mod texel_density;
pub mod trace;
pub mod vdim;
pub mod vdim_store;

#[cfg(test)]
mod test_scenes;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_fast;
#[cfg(test)]
mod tests_from_data;
#[cfg(test)]
mod tests_parallax;
#[cfg(test)]
mod tests_pipeline;
#[cfg(test)]
mod tests_shading;
#[cfg(test)]
mod tests_speed;

pub use error::{Result, SynthError};
pub use scene::{Indirect, Scene, SurfacePoint};
pub use trace::{Hit, PeriodicTracer};
