//! Where a command's tile comes from: a built-in model or an OBJ file.

use anyhow::{Result, bail};
use btf_meso::models::{Model, ModelParams, build};
use btf_meso::{Albedo, Brdf, Material, Mesh};
use std::path::PathBuf;

/// The tile options shared by `inspect` and `export`.
#[derive(clap::Args, Debug, Clone)]
pub struct TileArgs {
    /// A built-in model: button, isba, pulli or sponge.
    #[arg(long = "model", value_name = "MODEL")]
    pub model: Option<String>,
    /// An OBJ tile instead of a built-in model (DESIGN §3 exchange file; Lambert, albedo 0.8).
    #[arg(long, value_name = "FILE.obj", conflicts_with = "model")]
    pub mesh: Option<PathBuf>,
    /// Mesh resolution of a built-in model (grid cells per side, 8..=1024).
    #[arg(long = "mesh-resolution", value_name = "CELLS")]
    pub mesh_resolution: Option<usize>,
    /// Seed of a built-in model.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// A loaded tile.
pub struct Tile {
    /// Model name or file stem.
    pub name: String,
    /// The mesh.
    pub mesh: Mesh,
    /// Its material.
    pub material: Material,
}

impl TileArgs {
    /// Builds or reads the tile; `default_resolution` applies to built-in models.
    pub fn load(&self, default_resolution: usize) -> Result<Tile> {
        match (&self.model, &self.mesh) {
            (Some(name), None) => {
                let model: Model = name.parse()?;
                let resolution = self.mesh_resolution.unwrap_or(default_resolution);
                let tile = build(
                    model,
                    &ModelParams {
                        resolution,
                        seed: self.seed,
                    },
                )?;
                Ok(Tile {
                    name: tile.name,
                    mesh: tile.mesh,
                    material: tile.material,
                })
            }
            (None, Some(path)) => {
                let mesh = btf_meso::obj::read_obj(path)?;
                let material = Material {
                    albedo: Albedo::Constant(crate::runner::model_spec::OBJ_ALBEDO),
                    brdf: Brdf::Lambert,
                };
                let name = crate::runner::model_spec::file_stem(path).unwrap_or_default();
                Ok(Tile {
                    name,
                    mesh,
                    material,
                })
            }
            _ => bail!(
                "a tile is needed: --model MODEL (button, isba, pulli, sponge) or --mesh FILE.obj"
            ),
        }
    }
}

/// Parses `THETA,PHI` in degrees (θ in [0, 90), φ any).
pub fn parse_direction(text: &str) -> Result<btf_core::Direction, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || {
        format!(
            "invalid direction {text:?} (expected THETA,PHI in degrees with 0 <= THETA < 90, e.g. 45,90)"
        )
    };
    if parts.len() != 2 {
        return Err(bad());
    }
    let theta: f64 = parts[0].parse().map_err(|_| bad())?;
    let phi: f64 = parts[1].parse().map_err(|_| bad())?;
    if !(0.0..90.0).contains(&theta) || !phi.is_finite() {
        return Err(bad());
    }
    Ok(btf_core::Direction::from_degrees(theta, phi))
}
