//! `experiments export`: everything about one (view, light) pair of one tile, as files another
//! renderer can be checked against (issue: synthesis, item 7).

use crate::staging::Staging;
use crate::tile::{TileArgs, parse_direction};
use anyhow::{Context, Result, bail};
use btf_core::io::{write_exr_rgb, write_png_gray};
use btf_core::tensor::Image;
use btf_core::{Direction, RunningStats, delta_e76, rgb_to_lab};
use btf_meso::Brdf;
use btf_param::geometry_image::geometry_image;
use btf_param::mvc::mean_value;
use btf_synth::Scene;
use btf_synth::flat_pipeline::FlatPipeline;
use btf_synth::reconstruct::reconstruct_view;
use btf_synth::reference::{ReferenceParams, reference_btf_all};
use btf_synth::vdim::VdimParams;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `experiments export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    #[command(flatten)]
    tile: TileArgs,
    /// View direction THETA,PHI in degrees.
    #[arg(long, value_parser = parse_direction, allow_hyphen_values = true)]
    view: Direction,
    /// Light direction THETA,PHI in degrees.
    #[arg(long, value_parser = parse_direction, allow_hyphen_values = true)]
    light: Direction,
    /// N: the reference, Flat-BTF and VDIM images are N x N.
    #[arg(long, default_value_t = 256)]
    resolution: usize,
    /// S: S x S samples per texel of the reference image and the VDIM.
    #[arg(long, default_value_t = 1)]
    spp: usize,
    /// Replace the model's BRDF: `lambert` (a Lambertian of the model's albedo) or `model`.
    #[arg(long, default_value = "model")]
    brdf: String,
    /// Resolution of albedo.exr (default 4 N): fine enough that another renderer's bilinear
    /// lookup of a fine procedural texture (Isba's wood) adds no visible resampling error.
    #[arg(long, value_name = "PIXELS")]
    albedo_resolution: Option<usize>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `experiments export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    crate::check_flag("resolution", args.resolution, 8..=4096)?;
    crate::check_flag("spp", args.spp, 1..=16)?;
    let albedo_resolution = args.albedo_resolution.unwrap_or(4 * args.resolution);
    crate::check_flag("albedo-resolution", albedo_resolution, 8..=8192)?;
    let mut tile = args.tile.load(96)?;
    match args.brdf.as_str() {
        "lambert" => tile.material.brdf = Brdf::Lambert,
        "model" => {}
        other => bail!("invalid --brdf {other:?} (expected lambert or model)"),
    }
    btf_meso::validate::validate(&tile.mesh)
        .with_context(|| format!("mesh of {} is not a valid tile", tile.name))?;
    let clock = Instant::now();
    let param =
        mean_value(&tile.mesh).with_context(|| format!("cannot parameterize {}", tile.name))?;
    let n = args.resolution;
    let gi = geometry_image(&tile.mesh, &param, &tile.material.albedo, n, 2)?;
    let scene = Scene::new(&tile.mesh, tile.material.clone())?;
    let setup = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let params = ReferenceParams {
        resolution: n,
        samples_per_axis: args.spp,
        ..Default::default()
    };
    let reference = reference_btf_all(&scene, &[args.view], &[args.light], &params)?;
    let t_reference = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let vparams = VdimParams {
        resolution: n,
        samples_per_axis: args.spp,
    };
    let pipeline = FlatPipeline::new(&scene, &gi, &param.uv, &[args.light], vparams)?;
    let (flat, filled) = pipeline.flat_view(args.view)?;
    let mask = flat.mask;
    let t_flat = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let vdim = pipeline.vdim_view(args.view)?;
    let t_vdim = clock.elapsed().as_secs_f64();
    let reconstructed = reconstruct_view(&filled, n, &vdim.coords, n)?;

    let mut de = RunningStats::new();
    for (a, b) in reference.iter().zip(&reconstructed) {
        de.push(delta_e76(rgb_to_lab(*a), rgb_to_lab(*b)));
    }

    let staging = Staging::new(&args.out)?;
    tile.mesh.uvs = Some(param.uv.clone());
    btf_meso::obj::write_obj(staging.path("mesh.obj"), &tile.mesh)?;
    let image = |data: Vec<[f32; 3]>| Image {
        width: n,
        height: n,
        data,
    };
    let albedo = if albedo_resolution == n {
        gi.albedo.clone()
    } else {
        geometry_image(
            &tile.mesh,
            &param,
            &tile.material.albedo,
            albedo_resolution,
            2,
        )?
        .albedo
    };
    write_exr_rgb(
        staging.path("albedo.exr"),
        &Image {
            width: albedo_resolution,
            height: albedo_resolution,
            data: albedo,
        },
    )?;
    write_exr_rgb(staging.path("reference.exr"), &image(reference))?;
    write_exr_rgb(staging.path("flat.exr"), &image(filled))?;
    let mask8: Vec<u8> = mask.iter().map(|&d| if d { 255 } else { 0 }).collect();
    write_png_gray(staging.path("flat_mask.png"), n, n, &mask8)?;
    write_exr_rgb(staging.path("reconstructed.exr"), &image(reconstructed))?;
    let vdim_rgb = vdim
        .coords
        .iter()
        .map(|c| [c[0] as f32, c[1] as f32, 0.0])
        .collect();
    write_exr_rgb(staging.path("vdim.exr"), &image(vdim_rgb))?;
    let (vt, vp) = args.view.to_degrees();
    let (lt, lp) = args.light.to_degrees();
    let stats = serde_json::json!({
        "tile": tile.name,
        "triangles": tile.mesh.triangles.len(),
        "view": [vt, vp],
        "light": [lt, lp],
        "resolution": n,
        "albedo_resolution": albedo_resolution,
        "spp": args.spp,
        "brdf": args.brdf,
        "de_mean": de.mean(),
        "de_max": de.max(),
        "de_var": de.variance(),
        "flat_defined_fraction": mask.iter().filter(|&&d| d).count() as f64 / mask.len() as f64,
        "seconds": { "setup": setup, "reference": t_reference, "flat": t_flat, "vdim": t_vdim },
    });
    std::fs::write(
        staging.path("stats.json"),
        serde_json::to_string_pretty(&stats)? + "\n",
    )?;
    let written = staging.commit()?;
    println!(
        "{}: view ({vt}, {vp}) light ({lt}, {lp}) at {n}x{n}, {} spp: de_mean {:.3} de_max {:.3}",
        tile.name,
        args.spp,
        de.mean(),
        de.max()
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
