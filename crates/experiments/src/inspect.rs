//! `experiments inspect`: one tile's meso-geometry, parameterization and maps, as files and
//! pictures, with the time of each stage.

use crate::density;
use crate::preview::{IsoLineView, render_iso_lines, side_by_side};
use crate::staging::Staging;
use crate::tile::TileArgs;
use anyhow::{Context, Result};
use btf_core::Direction;
use btf_core::io::{write_exr_rgb, write_png_rgb8, write_png_srgb};
use btf_core::tensor::Image;
use btf_meso::models::SHIPPED_RESOLUTIONS;
use btf_param::distortion::distortion;
use btf_param::geometry_image::{geometry_image, normal_map_rgb};
use btf_param::mvc::mean_value;
use btf_param::{ParamMethod, StretchParams};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `experiments inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// The model: button, isba, pulli or sponge (same as --model).
    #[arg(value_name = "MODEL", conflicts_with_all = ["model", "mesh"])]
    positional: Option<String>,
    #[command(flatten)]
    tile: TileArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Size N of the parameter-space maps (N x N).
    #[arg(long, default_value_t = 256)]
    maps: usize,
    /// Supersampling of the parameter-space maps (S x S samples per texel).
    #[arg(long, default_value_t = 2)]
    supersample: usize,
    /// The parameterization the maps use: `mvc` or `stretch` (the distortion of both is
    /// printed either way).
    #[arg(long, default_value = "mvc")]
    parameterization: String,
    /// Reference resolution N of the sampling figures (Flat-BTF texels per reference texel
    /// of every view, at M = N, for both parameterizations).
    #[arg(long, default_value_t = 256)]
    reference: usize,
    /// Views of the sampling figures (a sampling: ubo81, grid:PxA@T, list:θ,φ;…).
    #[arg(long, default_value = "ubo81")]
    views: String,
    /// VDIM rays per texel of the sampling figures (S x S, as table1's vdim_spp).
    #[arg(long, default_value_t = 2)]
    vdim_spp: usize,
    /// Skips the sampling figures (their 2 x 81 VDIMs take most of the run) and
    /// texel_density.csv.
    #[arg(long)]
    no_sampling: bool,
}

/// Runs `experiments inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    crate::check_flag("maps", args.maps, 8..=4096)?;
    crate::check_flag("supersample", args.supersample, 1..=8)?;
    crate::check_flag("reference", args.reference, 8..=4096)?;
    crate::check_flag("vdim-spp", args.vdim_spp, 1..=8)?;
    let views = btf_core::Sampling::parse(&args.views)
        .map_err(|e| anyhow::anyhow!("invalid --views {:?}: {e}", args.views))?
        .directions();
    let mut stages: Vec<(&str, f64)> = Vec::new();
    let clock = Instant::now();
    let mut source = args.tile.clone();
    if args.positional.is_some() {
        source.model = args.positional.clone();
    }
    let mut tile = source.load(SHIPPED_RESOLUTIONS[SHIPPED_RESOLUTIONS.len() - 1])?;
    stages.push(("build or read mesh", clock.elapsed().as_secs_f64()));

    let clock = Instant::now();
    let report = btf_meso::validate::validate(&tile.mesh)
        .with_context(|| format!("mesh of {} is not a valid tile", tile.name))?;
    stages.push(("validate", clock.elapsed().as_secs_f64()));

    let chosen: ParamMethod = args.parameterization.parse().map_err(|_| {
        anyhow::anyhow!(
            "invalid --parameterization {:?} (expected mvc or stretch)",
            args.parameterization
        )
    })?;
    let clock = Instant::now();
    let mvc =
        mean_value(&tile.mesh).with_context(|| format!("cannot parameterize {}", tile.name))?;
    stages.push((
        "parameterize (mean value coordinates)",
        clock.elapsed().as_secs_f64(),
    ));
    let clock = Instant::now();
    let stretch = ParamMethod::Stretch(StretchParams::default())
        .parameterize(&tile.mesh)
        .with_context(|| format!("cannot parameterize {} (stretch)", tile.name))?;
    stages.push((
        "parameterize (stretch-minimizing)",
        clock.elapsed().as_secs_f64(),
    ));

    let clock = Instant::now();
    let distortions = [
        ("mvc", distortion(&tile.mesh, &mvc)),
        ("stretch", distortion(&tile.mesh, &stretch)),
    ];
    stages.push(("distortion reports", clock.elapsed().as_secs_f64()));

    let (n, spp) = (args.reference, args.vdim_spp);
    let mut densities = Vec::new();
    // The chosen parameterization's geometry image of the figures, when it is the one asked
    // for below (same size and supersampling).
    let mut reused_gi = None;
    if !args.no_sampling {
        let clock = Instant::now();
        for (name, p) in [("mvc", &mvc), ("stretch", &stretch)] {
            let sampled = btf_synth::parallax::DecodedTile {
                uv: p.uv.clone(),
                gi: geometry_image(&tile.mesh, p, &tile.material.albedo, n, args.supersample)?,
                scene: btf_synth::Scene::new(&tile.mesh, tile.material.clone())
                    .with_context(|| format!("cannot trace {}", tile.name))?,
            };
            densities.push(density::measure(&sampled, name, &views, spp)?);
            if name == chosen.name() && n == args.maps {
                reused_gi = Some(sampled.gi);
            }
        }
        stages.push(("sampling figures (VDIMs)", clock.elapsed().as_secs_f64()));
    }
    let param = match chosen {
        ParamMethod::Mvc => mvc,
        ParamMethod::Stretch(_) => stretch,
    };

    let clock = Instant::now();
    let gi = match reused_gi {
        Some(gi) => gi,
        None => geometry_image(
            &tile.mesh,
            &param,
            &tile.material.albedo,
            args.maps,
            args.supersample,
        )?,
    };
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
    if !densities.is_empty() {
        std::fs::write(
            staging.path("texel_density.csv"),
            density::csv_rows(&densities),
        )?;
    }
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
    for (name, d) in &distortions {
        let used = if *name == chosen.name() {
            ", used for the maps"
        } else {
            ""
        };
        println!("distortion ({name}{used}): {d}");
    }
    println!(
        "geometry images {n}x{n}, supersample {}: coverage {:.4}",
        args.supersample,
        gi.coverage()
    );
    if !densities.is_empty() {
        print!("{}", density::text(&densities, n));
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: InspectArgs,
    }

    fn args(out: &std::path::Path, extra: &[&str]) -> InspectArgs {
        let mut argv = vec![
            "inspect",
            "pulli",
            "--mesh-resolution",
            "16",
            "--maps",
            "16",
        ];
        argv.extend_from_slice(&["--reference", "16"]);
        if !extra.contains(&"--views") {
            argv.extend_from_slice(&["--views", "grid:2x3@60"]);
        }
        argv.extend_from_slice(extra);
        argv.push("--out");
        argv.push(out.to_str().unwrap());
        Cli::parse_from(argv).args
    }

    #[test]
    fn inspect_writes_the_sampling_figures_of_both_parameterizations() {
        let dir = std::env::temp_dir().join(format!("flatbtf-inspect-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        run(&args(&dir, &[])).unwrap();
        let csv = std::fs::read_to_string(dir.join("texel_density.csv")).unwrap();
        // grid:2x3@60 has rings θ = 15° and 45°: two rings and `all` per parameterization.
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 2 * 3, "{csv}");
        assert_eq!(lines[0], density::CSV_HEADER);
        for (line, name) in lines[1..].iter().zip(["mvc", "mvc", "mvc", "stretch"]) {
            assert!(line.starts_with(&format!("{name},")), "{line}");
        }
        // Every share is a fraction and M for 90 % is at least M for half.
        for line in &lines[1..] {
            let f: Vec<f64> = line
                .split(',')
                .skip(2)
                .map(|x| x.parse().unwrap())
                .collect();
            assert!(
                f[0] > 0.0 && (0.0..=1.0).contains(&f[3]) && f[4] <= f[3],
                "{line}"
            );
            assert!(f[6] >= f[5], "{line}");
        }
        assert!(dir.join("mesh.obj").exists());
        std::fs::remove_dir_all(&dir).unwrap();
        // Without the figures: the same files but texel_density.csv.
        run(&args(&dir, &["--no-sampling"])).unwrap();
        assert!(dir.join("mesh.obj").exists() && dir.join("albedo.png").exists());
        assert!(!dir.join("texel_density.csv").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_sampling_flags_name_the_flag_and_write_nothing() {
        let dir = std::env::temp_dir().join(format!("flatbtf-inspect-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let err = run(&args(&dir, &["--views", "grid:0x3"])).unwrap_err();
        assert!(
            format!("{err:#}").contains("invalid --views \"grid:0x3\""),
            "{err:#}"
        );
        let err = run(&args(&dir, &["--vdim-spp", "9"])).unwrap_err();
        assert_eq!(format!("{err:#}"), "invalid --vdim-spp 9 (expected 1..=8)");
        assert!(!dir.exists());
    }
}
