//! `experiments inspect`: one tile's meso-geometry, parameterization and maps, as files and
//! pictures, with the time of each stage.

use crate::preview::{IsoLineView, render_iso_lines, side_by_side};
use crate::staging::Staging;
use anyhow::{Context, Result, bail};
use btf_core::Direction;
use btf_core::io::{write_exr_rgb, write_png_rgb8, write_png_srgb};
use btf_core::tensor::Image;
use btf_meso::models::{Model, ModelParams, SHIPPED_RESOLUTIONS, build};
use btf_meso::{Albedo, Brdf, Material, Mesh};
use btf_param::distortion::distortion;
use btf_param::geometry_image::{geometry_image, normal_map_rgb};
use btf_param::mvc::mean_value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `experiments inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// The model: button, isba, pulli or sponge.
    model: Option<String>,
    /// An OBJ tile to inspect instead of a built-in model.
    #[arg(long, conflicts_with = "model")]
    mesh: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Mesh resolution of a built-in model (grid cells per side); default: the finest shipped.
    #[arg(long)]
    resolution: Option<usize>,
    /// Seed of a built-in model.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Size N of the parameter-space maps (N x N).
    #[arg(long, default_value_t = 256)]
    maps: usize,
    /// Supersampling of the parameter-space maps (S x S samples per texel).
    #[arg(long, default_value_t = 2)]
    supersample: usize,
}

struct Tile {
    name: String,
    mesh: Mesh,
    material: Material,
}

fn load_tile(args: &InspectArgs) -> Result<Tile> {
    match (&args.model, &args.mesh) {
        (Some(name), None) => {
            let model: Model = name.parse()?;
            let resolution = args
                .resolution
                .unwrap_or(SHIPPED_RESOLUTIONS[SHIPPED_RESOLUTIONS.len() - 1]);
            let tile = build(
                model,
                &ModelParams {
                    resolution,
                    seed: args.seed,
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
                albedo: Albedo::Constant([0.8, 0.8, 0.8]),
                brdf: Brdf::Lambert,
            };
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok(Tile {
                name,
                mesh,
                material,
            })
        }
        _ => bail!("inspect needs a model (button, isba, pulli, sponge) or --mesh FILE.obj"),
    }
}

/// Runs `experiments inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    if !(8..=4096).contains(&args.maps) {
        bail!("invalid --maps {} (expected 8..=4096)", args.maps);
    }
    if !(1..=8).contains(&args.supersample) {
        bail!(
            "invalid --supersample {} (expected 1..=8)",
            args.supersample
        );
    }
    let mut stages: Vec<(&str, f64)> = Vec::new();
    let clock = Instant::now();
    let mut tile = load_tile(args)?;
    stages.push(("build or read mesh", clock.elapsed().as_secs_f64()));

    let clock = Instant::now();
    let report = btf_meso::validate::validate(&tile.mesh)
        .with_context(|| format!("mesh of {} is not a valid tile", tile.name))?;
    stages.push(("validate", clock.elapsed().as_secs_f64()));

    let clock = Instant::now();
    let param =
        mean_value(&tile.mesh).with_context(|| format!("cannot parameterize {}", tile.name))?;
    stages.push((
        "parameterize (mean value coordinates)",
        clock.elapsed().as_secs_f64(),
    ));

    let clock = Instant::now();
    let distortion = distortion(&tile.mesh, &param);
    stages.push(("distortion report", clock.elapsed().as_secs_f64()));

    let clock = Instant::now();
    let gi = geometry_image(
        &tile.mesh,
        &param,
        &tile.material.albedo,
        args.maps,
        args.supersample,
    )?;
    stages.push(("geometry images", clock.elapsed().as_secs_f64()));

    let staging = Staging::new(&args.out)?;
    let clock = Instant::now();
    tile.mesh.uvs = Some(param.uv.clone());
    btf_meso::obj::write_obj(staging.path("mesh.obj"), &tile.mesh)?;
    let scene = IsoLineView {
        positions: &tile.mesh.positions,
        normals: &tile.mesh.normals,
        uv: &param.uv,
        triangles: &tile.mesh.triangles,
        lines: 24.0,
    };
    let pictures: Vec<_> = [(50.0, 235.0), (50.0, 55.0), (80.0, 235.0)]
        .iter()
        .map(|&(t, p)| render_iso_lines(&scene, Direction::from_degrees(t, p), 640))
        .collect();
    let iso = side_by_side(&pictures);
    write_png_rgb8(
        staging.path("isolines.png"),
        iso.width,
        iso.height,
        &iso.pixels,
    )?;
    let n = gi.resolution;
    let normals = Image {
        width: n,
        height: n,
        data: normal_map_rgb(&gi),
    };
    write_png_rgb8(staging.path("normal_map.png"), n, n, &to_u8(&normals))?;
    write_exr_rgb(staging.path("normal_map.exr"), &normals)?;
    let albedo = Image {
        width: n,
        height: n,
        data: gi.albedo.clone(),
    };
    write_png_srgb(staging.path("albedo.png"), &albedo)?;
    write_exr_rgb(staging.path("albedo.exr"), &albedo)?;
    stages.push(("write files", clock.elapsed().as_secs_f64()));
    let written = staging.commit()?;

    println!(
        "{}: {} vertices, {} triangles, z in [{:.4}, {:.4}]",
        tile.name,
        tile.mesh.positions.len(),
        tile.mesh.triangles.len(),
        report.z_min,
        report.z_max
    );
    println!("distortion: {distortion}");
    println!(
        "geometry images {n}x{n}, supersample {}: coverage {:.4}",
        args.supersample,
        gi.coverage()
    );
    for (stage, seconds) in &stages {
        println!("  {stage:<40} {seconds:>9.3} s");
    }
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Converts [0, 1] RGB values (not colour-managed) to 8-bit.
fn to_u8(img: &Image) -> Vec<[u8; 3]> {
    img.data
        .iter()
        .map(|p| p.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8))
        .collect()
}

/// The interim `experiments run`: until the experiment runner lands, it checks the file and runs
/// the foundation stages (model, validation, parameterization) on the file's models.
pub fn run_foundation(file: &Path, _out: &Path) -> Result<()> {
    let path = if file.exists() || file.components().count() > 1 {
        file.to_path_buf()
    } else {
        Path::new("experiments").join(file)
    };
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read experiment file {}", path.display()))?;
    let plan: InterimPlan = toml::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.message()))?;
    println!(
        "{}: the experiment runner (issue 4) is not built yet; running the foundation stages on its models",
        path.display()
    );
    println!(
        "{:<8} {:>9} {:>9} {:>8} {:>8} {:>8} {:>7} {:>8}",
        "model", "vertices", "triangles", "stretch", "min", "max", "flips", "seconds"
    );
    for name in &plan.models {
        let model: Model = name.parse()?;
        let clock = Instant::now();
        let tile = build(
            model,
            &ModelParams {
                resolution: plan.mesh_resolution,
                seed: plan.seed,
            },
        )?;
        btf_meso::validate::validate(&tile.mesh)?;
        let param = mean_value(&tile.mesh)?;
        let d = distortion(&tile.mesh, &param);
        println!(
            "{:<8} {:>9} {:>9} {:>8.3} {:>8.3} {:>8.3} {:>7} {:>8.2}",
            tile.name,
            tile.mesh.positions.len(),
            tile.mesh.triangles.len(),
            d.area_stretch_mean,
            d.area_stretch_min,
            d.area_stretch_max,
            d.flipped,
            clock.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The keys the interim runner reads; the full schema arrives with the runner.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct InterimPlan {
    table: String,
    models: Vec<String>,
    #[serde(default = "default_mesh_resolution")]
    mesh_resolution: usize,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default)]
    resolution: Option<usize>,
    #[serde(default)]
    views: Option<String>,
    #[serde(default)]
    lights: Option<String>,
}

fn default_mesh_resolution() -> usize {
    SHIPPED_RESOLUTIONS[1]
}

fn default_seed() -> u64 {
    1
}
