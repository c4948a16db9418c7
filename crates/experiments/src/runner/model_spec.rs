//! Model specs of experiment files (DESIGN §6): a built-in model name (`button`) or
//! `mesh:PATH`, an OBJ tile (DESIGN §3 exchange file) with the path relative to the file that
//! names it. An OBJ tile is read and validated when the plan is loaded, so a missing or bad
//! file is reported before any work; it is shaded as a Lambertian of albedo 0.8 (like
//! `experiments inspect --mesh`).

use btf_meso::models::{MesoTile, Model, ModelParams, build};
use btf_meso::{Albedo, Brdf, Material, Mesh};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Albedo of an OBJ tile.
pub const OBJ_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

/// One entry of `models`.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSpec {
    /// A procedural model of btf-meso.
    Builtin(Model),
    /// An OBJ tile.
    Mesh {
        /// The file (resolved against the experiment file's folder).
        path: PathBuf,
        /// Its stem: the CSV's model column.
        name: String,
        /// The validated mesh.
        mesh: Arc<Mesh>,
        /// FNV-1a 64 of the file's bytes (part of the plan's fingerprint).
        checksum: u64,
    },
}

impl ModelSpec {
    /// Parses `button` or `mesh:PATH` (PATH relative to `base`); the error names the spec and
    /// what was expected.
    pub fn parse(spec: &str, base: &Path) -> Result<Self, String> {
        let Some(rel) = spec.strip_prefix("mesh:") else {
            return spec
                .parse::<Model>()
                .map(ModelSpec::Builtin)
                .map_err(|e| format!("{e}, or mesh:PATH for an OBJ tile"));
        };
        let path = base.join(rel);
        let bytes = std::fs::read(&path).map_err(|e| {
            format!(
                "{spec}: cannot read {}: {e} (expected an OBJ tile)",
                path.display()
            )
        })?;
        let mesh = btf_meso::obj::read_obj(&path).map_err(|e| format!("{spec}: {e}"))?;
        btf_meso::validate::validate(&mesh)
            .map_err(|e| format!("{spec}: not a valid tile: {e}"))?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| rel.to_string());
        let checksum = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
        Ok(ModelSpec::Mesh {
            path,
            name,
            mesh: Arc::new(mesh),
            checksum,
        })
    }

    /// Whether the tile comes with its own texture coordinates (an OBJ with `vt`).
    pub fn has_uvs(&self) -> bool {
        matches!(self, ModelSpec::Mesh { mesh, .. } if mesh.uvs.is_some())
    }

    /// The name in the CSV's model column.
    pub fn name(&self) -> &str {
        match self {
            ModelSpec::Builtin(m) => m.name(),
            ModelSpec::Mesh { name, .. } => name,
        }
    }

    /// The tile: a built-in model at `params`, or the OBJ tile (params do not apply).
    pub fn tile(&self, params: &ModelParams) -> Result<MesoTile, btf_meso::MesoError> {
        match self {
            ModelSpec::Builtin(m) => build(*m, params),
            ModelSpec::Mesh { name, mesh, .. } => {
                let height = mesh.positions.iter().map(|p| p[2]).fold(0.0, f64::max);
                Ok(MesoTile {
                    name: name.clone(),
                    mesh: (**mesh).clone(),
                    material: Material {
                        albedo: Albedo::Constant(OBJ_ALBEDO),
                        brdf: Brdf::Lambert,
                    },
                    height,
                })
            }
        }
    }
}

impl fmt::Display for ModelSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for ModelSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ModelSpec::Builtin(m) => s.serialize_str(m.name()),
            ModelSpec::Mesh { name, checksum, .. } => {
                s.serialize_str(&format!("mesh:{name}#{checksum:016x}"))
            }
        }
    }
}
