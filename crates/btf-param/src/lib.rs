//! Parameterization of a meso-geometry tile and its geometry images.
pub mod geometry_image;
pub mod mvc;
pub use geometry_image::GeometryImage;
pub use mvc::Parameterization;
