//! Meso-geometry tiles for flatbtf: triangle meshes of one periodic tile, the four procedural
//! models of the report's Figure 1, OBJ I/O, validation and height-field tests.
//!
//! # The tile
//!
//! A tile covers x, y in [0, 1], repeats with period 1 in x and y, has z up and its geometry
//! in 0 <= z <= H, with the reference plane z = 0. A tile mesh is a disk-topology sheet (one
//! connected, consistently oriented triangulated surface with one boundary loop) whose
//! boundary lies on the four sides of the tile box, with opposite sides matching: the x = 0
//! side is the x = 1 side translated by (-1, 0, 0), likewise for y, and the loop passes
//! through the four corners. Triangles are counter-clockwise seen from the viewer's side
//! (geometric normal +z on flat parts); shading normals are unit length.
//!
//! Architecture invariant: every mesh returned by [`models::build`] passes
//! [`validate::validate`]; the builder checks it before returning.
//!
//! Architecture invariant: this crate knows nothing of rays, BTFs or codecs. Materials only
//! hold parameters (BRDF evaluation lives in `btf-synth`); albedo fields are pure functions of
//! a 3D point, periodic in x and y.
//!
//! Architecture invariant: builds are deterministic: the same model, resolution and seed give
//! a bit-identical mesh and material (btf-core's `SplitMix64`, no global state).
//!
//! # The models
//!
//! Each model is a periodic parametric sheet P(u, v) sampled on an (n + 1) x (n + 1) grid,
//! n = `resolution` in 8..=1024 (shipped: 32, 96, 230; 2 n^2 triangles, 105 800 at 230). The
//! last grid row and column are exact translated copies of the first, and shading normals are
//! the exact normals of P (central differences), except where the grid does not resolve P (a
//! crease, a feature smaller than a cell): where the exact normal is more than 60 degrees from
//! the (periodic) area-weighted normal, the area-weighted one is used, so shading normals never
//! point against the triangles.
//!
//! | model | geometry | H | material |
//! | --- | --- | --- | --- |
//! | `button` | one button (centre jittered 0.01): base to rho = 0.46, stem rho ~ 0.16, rim underside z ~ 0.11 overhanging out to rho ~ 0.35, flat cap z ~ 0.20; not a height field | ~0.20 | Phong (ks 0.25, exponent 40), blue albedo +-4 % noise |
//! | `isba` | three logs along x, R = 0.115 +-8 % (and +-3 % along x), 300 deg visible arc on a 0.7 R wide neck, axis at 1.396 R; not a height field | ~0.25-0.31 | Lambert, wood albedo: per-log tint, grain streaks, dark gaps |
//! | `pulli` | knit height field: 6 x 8 V stitches (columns along y), yarn amplitude 0.09 +-10 %, back fabric 0.012 | ~0.11 | Lambert, red yarn with per-stitch colour (+-15 %) |
//! | `sponge` | porous height field: 280 random overlapping flat-bottomed pits (r 0.015-0.065, depth up to 0.1) in a top at z = 0.15 with roughness 0.015 | ~0.16 | Lambert, yellow albedo +-5 % noise |
//!
//! The module docs of [`models::button`], [`models::isba`], [`models::pulli`] and
//! [`models::sponge`] give every dimension.
//!
//! # Example
//!
//! ```
//! use btf_meso::models::{Model, ModelParams, build};
//! use btf_meso::{height_field, obj, validate};
//!
//! let tile = build("button".parse()?, &ModelParams::new(32, 7))?;
//! let report = validate::validate(&tile.mesh)?;
//! assert_eq!(report.faces, 2 * 32 * 32);
//! assert!(height_field::max_vertical_crossings(&tile.mesh, 64) >= 3);
//! let back = obj::parse_obj(&obj::to_obj_string(&tile.mesh))?;
//! assert_eq!(back.positions, tile.mesh.positions);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod embedding;
pub mod grid;
pub mod height_field;
pub mod material;
pub mod mesh;
pub mod models;
mod noise;
pub mod obj;
mod profile;
mod sheet;
pub mod validate;
mod vec3;

pub use material::{
    Albedo, AlbedoSampler, Brdf, KnitAlbedo, LafortuneLobe, Material, NoiseAlbedo, Rgb, WoodAlbedo,
};
pub use mesh::Mesh;
pub use models::{MesoError, MesoTile, Model, ModelParams};
pub use validate::{MeshError, MeshReport};
