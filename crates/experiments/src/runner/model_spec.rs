//! Model specs of experiment files (DESIGN §6): a built-in model name (`button`),
//! `mesh:PATH`, an OBJ tile (DESIGN §3 exchange file), or a measured BTF (`ubo2014:PATH`,
//! `ubo2003:PATH`, `utia:PATH`), paths relative to the file that names them. An entry may be
//! a table, `{ model = "ubo2014:carpet.btf", crop = [x, y, w, h], directions = "ubo81" }`:
//! a square crop (texels, the project's frame) and the nearest file directions to a named
//! sampling for both views and lights (default: the whole image, every file direction).
//!
//! An OBJ tile is read and validated when the plan is loaded, so a missing or bad file is
//! reported before any work; it is shaded as a Lambertian of albedo 0.8 (like
//! `experiments inspect --mesh`). A measured file is opened (its header: size and
//! directions) and its reading plan checked against the 2 GiB memory limit when the plan is
//! loaded, too; its values are read by the experiment that uses it (only `rd` does: measured
//! BTFs have no meso-geometry for the other kinds).

use btf_core::{Direction, Sampling};
use btf_measured::{LoadOptions, Region, Selection};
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
    /// A measured BTF, its header read and its reading plan checked.
    Measured(Arc<MeasuredModel>),
}

/// A measured BTF of an experiment file.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredModel {
    /// The spec as written (`ubo2014:PATH`).
    pub spec: String,
    /// The file or folder (resolved against the experiment file's folder).
    pub path: PathBuf,
    /// The format family: `ubo2014`, `ubo2003` or `utia`.
    pub family: &'static str,
    /// Its stem: the CSV's model column.
    pub name: String,
    /// What is read: crop and direction selections.
    pub load: LoadOptions,
    /// The checked reading plan (memory within the limit).
    pub plan: btf_measured::Plan,
    /// FNV-1a 64 of the file's size and first and last MiB (a folder: of its entries' names
    /// and sizes), part of the plan's fingerprint.
    pub checksum: u64,
    /// `height_scale` (tile units per height code) when the file holds a height map (FMF of
    /// header version ≥ 2): the crop's codes, read when the plan loads.
    pub heights: Option<(f64, Vec<u16>)>,
}

impl MeasuredModel {
    /// The view and light directions read (file directions, output order).
    pub fn directions(&self) -> (Vec<Direction>, Vec<Direction>) {
        (
            self.plan.view_directions.clone(),
            self.plan.light_directions.clone(),
        )
    }

    /// N of the N × N texels read.
    pub fn resolution(&self) -> usize {
        self.plan.region.rows()
    }

    /// The crop's heights in tile units, the lowest on z = 0 (`None` without a height map).
    pub fn height_map(
        &self,
    ) -> Result<Option<btf_synth::from_data::HeightMap>, btf_synth::SynthError> {
        let Some((scale, codes)) = self.heights.as_ref() else {
            return Ok(None);
        };
        let low = codes.iter().copied().min().unwrap_or(0);
        let heights = codes.iter().map(|&c| f64::from(c - low) * scale).collect();
        btf_synth::from_data::HeightMap::new(self.resolution(), heights).map(Some)
    }

    /// Reads the values (f16, as rd's references) with a line on stderr.
    pub fn read(&self) -> Result<btf_core::Btf, String> {
        let mut src = btf_measured::open_family(self.family, &self.path)
            .map_err(|e| format!("{}: {e}", self.spec))?;
        let loaded = btf_measured::load(src.as_mut(), &self.plan)
            .map_err(|e| format!("{}: {e}", self.spec))?;
        Ok(loaded.btf.to_f16())
    }
}

/// Why a model spec has no tile.
#[derive(Debug, thiserror::Error)]
pub enum TileError {
    /// The procedural model failed.
    #[error(transparent)]
    Meso(#[from] btf_meso::MesoError),
    /// A measured BTF.
    #[error(
        "{0}: a measured BTF has no meso-geometry (expected a built-in model or mesh:PATH; only rd takes measured models)"
    )]
    Measured(String),
}

/// The families of measured specs and their prefixes.
const FAMILIES: [&str; 3] = ["ubo2014", "ubo2003", "utia"];

/// A model entry's options besides the spec (`crop`, `directions`): measured models only.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EntryOptions {
    /// `[x, y, w, h]`, w = h.
    pub crop: Option<[usize; 4]>,
    /// The sampling whose nearest file directions are read, for views and lights.
    pub directions: Option<Sampling>,
    /// Tile units per height code of the file's height map (the formats do not say).
    pub height_scale: Option<f64>,
}

impl ModelSpec {
    /// Parses `button`, `mesh:PATH` or a measured spec (PATH relative to `base`); the error
    /// names the spec and what was expected.
    pub fn parse(spec: &str, base: &Path) -> Result<Self, String> {
        Self::parse_entry(spec, &EntryOptions::default(), base)
    }

    /// [`ModelSpec::parse`] with a table entry's options (measured models only).
    pub fn parse_entry(spec: &str, options: &EntryOptions, base: &Path) -> Result<Self, String> {
        if let Some((family, rel)) = FAMILIES.iter().find_map(|f| {
            spec.strip_prefix(f)
                .and_then(|r| r.strip_prefix(':'))
                .map(|r| (*f, r))
        }) {
            return measured(spec, family, &base.join(rel), options)
                .map(|m| Self::Measured(Arc::new(m)));
        }
        if *options != EntryOptions::default() {
            return Err(format!(
                "{spec}: 'crop', 'directions' and 'height_scale' apply to measured models only (expected \
                 ubo2014:PATH, ubo2003:PATH or utia:PATH)"
            ));
        }
        let Some(rel) = spec.strip_prefix("mesh:") else {
            return spec
                .parse::<Model>()
                .map(ModelSpec::Builtin)
                .map_err(|e| {
                    format!("{e}, or mesh:PATH for an OBJ tile, or ubo2014:PATH, ubo2003:PATH, utia:PATH for a measured BTF")
                });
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
        let name = file_stem(&path).unwrap_or_else(|| rel.to_string());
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
            ModelSpec::Measured(m) => &m.name,
        }
    }

    /// The measured BTF, if this is one.
    pub fn measured(&self) -> Option<&MeasuredModel> {
        match self {
            ModelSpec::Measured(m) => Some(m),
            _ => None,
        }
    }

    /// The tile: a built-in model at `params`, or the OBJ tile (params do not apply).
    pub fn tile(&self, params: &ModelParams) -> Result<MesoTile, TileError> {
        match self {
            ModelSpec::Builtin(m) => Ok(build(*m, params)?),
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
            ModelSpec::Measured(m) => Err(TileError::Measured(m.spec.clone())),
        }
    }
}

/// Opens a measured BTF and checks its reading plan.
fn measured(
    spec: &str,
    family: &'static str,
    path: &Path,
    options: &EntryOptions,
) -> Result<MeasuredModel, String> {
    let src = btf_measured::open_family(family, path).map_err(|e| format!("{spec}: {e}"))?;
    let info = src.info();
    let region = match options.crop {
        Some([x, y, width, height]) => {
            if width != height {
                return Err(format!(
                    "{spec}: crop [{x}, {y}, {width}, {height}] is not square (expected w = h: \
                     rd compares N x N slices)"
                ));
            }
            Region {
                x,
                y,
                width,
                height,
                step: 1,
            }
        }
        None if info.width != info.height => {
            return Err(format!(
                "{spec}: the images are {} x {} texels (expected square ones, or a square \
                 crop = [x, y, w, w])",
                info.width, info.height
            ));
        }
        None => Region::full(info.width, info.height),
    };
    let selection = options
        .directions
        .clone()
        .map_or(Selection::All, Selection::Nearest);
    let load = LoadOptions {
        region: Some(region),
        views: selection.clone(),
        lights: selection,
        ..LoadOptions::default()
    };
    let plan = btf_measured::plan(info, &load).map_err(|e| format!("{spec}: {e}"))?;
    let heights = match options.height_scale {
        None => None,
        Some(scale) if !(scale.is_finite() && scale > 0.0) => {
            return Err(format!(
                "{spec}: height_scale {scale} (expected tile units per height code, > 0)"
            ));
        }
        Some(scale) => Some((scale, crop_heights(spec, path, info, &region)?)),
    };
    let name = file_stem(path).unwrap_or_else(|| spec.to_string());
    Ok(MeasuredModel {
        spec: spec.to_string(),
        path: path.to_path_buf(),
        family,
        name,
        load,
        plan,
        checksum: content_checksum(path)
            .map_err(|e| format!("{spec}: cannot read {}: {e}", path.display()))?,
        heights,
    })
}

/// The codes of the file's height map inside `region` (row-major, the project's frame).
fn crop_heights(
    spec: &str,
    path: &Path,
    info: &btf_measured::Info,
    region: &Region,
) -> Result<Vec<u16>, String> {
    let map = btf_measured::height_map(path).map_err(|e| format!("{spec}: {e}"))?;
    let Some((w, h, codes)) = map else {
        return Err(format!(
            "{spec}: height_scale given, but the file holds no height map (expected an FMF \
             file of header version 2)"
        ));
    };
    if (w, h) != (info.width, info.height) {
        return Err(format!(
            "{spec}: a {w} x {h} height map for {} x {} images (expected the same size)",
            info.width, info.height
        ));
    }
    Ok((0..region.rows())
        .flat_map(|r| (0..region.cols()).map(move |c| (region.row(r), region.col(c))))
        .map(|(r, c)| codes[r * w + c])
        .collect())
}

/// FNV-1a 64 over what identifies a measured input cheaply: a file's size, first and last
/// MiB; a folder's entry names and sizes (sorted, recursively).
fn content_checksum(path: &Path) -> std::io::Result<u64> {
    fn fnv(h: u64, bytes: &[u8]) -> u64 {
        bytes.iter().fold(h, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }
    fn walk(h: u64, path: &Path, rel: &str) -> std::io::Result<u64> {
        let meta = std::fs::metadata(path)?;
        if meta.is_file() {
            return Ok(fnv(fnv(h, rel.as_bytes()), &meta.len().to_le_bytes()));
        }
        let mut names: Vec<_> = std::fs::read_dir(path)?
            .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect::<Result<_, _>>()?;
        names.sort();
        names
            .iter()
            .try_fold(h, |h, n| walk(h, &path.join(n), &format!("{rel}/{n}")))
    }
    use std::io::{Read, Seek, SeekFrom};
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    if std::fs::metadata(path)?.is_dir() {
        return walk(OFFSET, path, "");
    }
    let mut f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    let mut h = fnv(OFFSET, &len.to_le_bytes());
    let mut buf = vec![0u8; (1 << 20).min(len as usize)];
    f.read_exact(&mut buf)?;
    h = fnv(h, &buf);
    f.seek(SeekFrom::Start(len - buf.len() as u64))?;
    f.read_exact(&mut buf)?;
    Ok(fnv(h, &buf))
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
            ModelSpec::Measured(m) => {
                let r = &m.plan.region;
                let directions = match &m.load.views {
                    Selection::Nearest(sampling) => sampling.to_string(),
                    _ => "all".to_string(),
                };
                let heights = m
                    .heights
                    .as_ref()
                    .map_or(String::new(), |(scale, _)| format!(":h{scale}"));
                s.serialize_str(&format!(
                    "{}:{}#{:016x}@{},{},{},{}:{directions}{heights}",
                    m.family, m.name, m.checksum, r.x, r.y, r.width, r.height
                ))
            }
        }
    }
}

/// A file's name without its extension (lossy UTF-8), the name a model or plan read from it
/// goes by; `None` for a path without a file name.
pub(crate) fn file_stem(path: &Path) -> Option<String> {
    path.file_stem().map(|s| s.to_string_lossy().into_owned())
}
