//! The four procedural tiles of the report's Figure 1: Button, Isba, Pulli and Sponge.
//!
//! Each model is a periodic parametric sheet triangulated on a `resolution` x `resolution`
//! grid of cells (two triangles per cell, `(resolution + 1)^2` vertices), plus a material.
//! A build is deterministic for its seed and is validated before it is returned.

pub mod button;
pub mod isba;
pub mod pulli;
pub mod sponge;

use crate::material::{Albedo, Brdf, Material, NoiseAlbedo, Rgb};
use crate::mesh::Mesh;
use crate::sheet::grid_mesh;
use crate::validate::{MeshError, validate};
use std::fmt;
use std::ops::RangeInclusive;
use std::str::FromStr;

pub(crate) const STREAM_BUTTON: u64 = 0xB077_0400;
pub(crate) const STREAM_ISBA: u64 = 0x15BA_0001;
pub(crate) const STREAM_PULLI: u64 = 0x9011_1000;
pub(crate) const STREAM_SPONGE: u64 = 0x5B0A_6E00;

/// A material with a [`NoiseAlbedo`] of mean colour `base` (Button's and Sponge's).
pub(crate) fn noise_material(
    base: Rgb,
    amplitude: f32,
    cells: u32,
    seed: u64,
    brdf: Brdf,
) -> Material {
    let albedo = Albedo::Noise(NoiseAlbedo {
        base,
        amplitude,
        cells,
        seed,
    });
    Material { albedo, brdf }
}

/// Accepted mesh resolutions (grid cells per tile side).
pub const RESOLUTION_RANGE: RangeInclusive<usize> = 8..=1024;

/// The resolutions the project ships and tests: coarse, medium and fine (the finest has
/// 2 * 230^2 = 105 800 triangles).
pub const SHIPPED_RESOLUTIONS: [usize; 3] = [32, 96, 230];

/// One of the procedural meso-geometry models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Model {
    /// One button with an overhanging rim (not a height field), Phong plastic.
    Button,
    /// Three stacked logs on narrow necks (not a height field), wood albedo.
    Isba,
    /// Knitted V stitches (height field), per-stitch yarn colour.
    Pulli,
    /// Porous pitted foam (height field), quasi-uniform diffuse.
    Sponge,
}

impl Model {
    /// All models, in the report's order.
    pub const ALL: [Model; 4] = [Model::Button, Model::Isba, Model::Pulli, Model::Sponge];

    /// The model's lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Button => "button",
            Model::Isba => "isba",
            Model::Pulli => "pulli",
            Model::Sponge => "sponge",
        }
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Model {
    type Err = MesoError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Model::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| MesoError::UnknownModel {
                name: s.to_string(),
            })
    }
}

/// Build parameters of a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelParams {
    /// Grid cells per tile side (see [`RESOLUTION_RANGE`]).
    pub resolution: usize,
    /// Seed of the random variations (dimensions, noise, colours).
    pub seed: u64,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            resolution: SHIPPED_RESOLUTIONS[1],
            seed: 1,
        }
    }
}

impl ModelParams {
    /// `resolution` grid cells per side, variations from `seed`.
    pub fn new(resolution: usize, seed: u64) -> Self {
        ModelParams { resolution, seed }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), MesoError> {
        if RESOLUTION_RANGE.contains(&self.resolution) {
            Ok(())
        } else {
            Err(MesoError::InvalidResolution {
                value: self.resolution,
            })
        }
    }
}

/// A built tile: its mesh, material and height.
#[derive(Debug, Clone, PartialEq)]
pub struct MesoTile {
    /// The model's name (`button`, ...).
    pub name: String,
    /// The validated tile mesh.
    pub mesh: Mesh,
    /// Its material.
    pub material: Material,
    /// The tile height H: the largest vertex z (the geometry lies in 0 <= z <= H).
    pub height: f64,
}

/// Errors of the model builders.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MesoError {
    /// A name that is not a model.
    #[error("unknown model `{name}` (expected one of: button, isba, pulli, sponge)")]
    UnknownModel {
        /// The name given.
        name: String,
    },
    /// A resolution outside [`RESOLUTION_RANGE`].
    #[error("invalid resolution {value} (expected 8..=1024 grid cells per side)")]
    InvalidResolution {
        /// The resolution given.
        value: usize,
    },
    /// A built mesh that failed validation (a bug in a model).
    #[error("the {model} model built an invalid mesh: {source}")]
    InvalidMesh {
        /// The model.
        model: Model,
        /// The validation error.
        source: MeshError,
    },
}

/// Builds `model` at `params` (validated: an invalid resolution is an error).
pub fn build(model: Model, params: &ModelParams) -> Result<MesoTile, MesoError> {
    params.validate()?;
    let n = params.resolution;
    let (mesh, material) = match model {
        Model::Button => (
            grid_mesh(&button::ButtonSheet::new(params), n),
            button::material(params),
        ),
        Model::Isba => {
            let layout = isba::IsbaLayout::new(params.seed);
            let material = isba::material(params, &layout);
            (grid_mesh(&isba::IsbaSheet::new(layout), n), material)
        }
        Model::Pulli => {
            let pattern = pulli::KnitPattern::new(params.seed ^ STREAM_PULLI);
            let material = pulli::material(&pattern);
            (grid_mesh(&pulli::PulliSheet { pattern }, n), material)
        }
        Model::Sponge => {
            let pattern = sponge::SpongePattern::new(params.seed);
            (
                grid_mesh(&sponge::SpongeSheet { pattern }, n),
                sponge::material(params),
            )
        }
    };
    let report = validate(&mesh).map_err(|source| MesoError::InvalidMesh { model, source })?;
    Ok(MesoTile {
        name: model.name().to_string(),
        mesh,
        material,
        height: report.z_max,
    })
}
