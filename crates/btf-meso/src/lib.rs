//! Meso-geometry tiles for flatbtf.
pub mod material;
pub mod mesh;
pub use material::{Albedo, Brdf, LafortuneLobe, Material, Rgb};
pub use mesh::Mesh;
